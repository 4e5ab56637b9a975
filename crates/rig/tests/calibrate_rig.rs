//! Calibration from real rig logs: the rig software drives the emulated servo bus
//! (pseudo-terminal) and force/torque sensor (loopback UDP), whose plant is the simulator with
//! perturbed coefficients; the episode CSVs the rig writes are calibrated from the nominal file
//! and must give the perturbation back.

mod support;

use safeswim_core::gait::SinusoidalGait;
use safeswim_rig::emulator::{Emulator, Faults};
use safeswim_rig::RigEnv;
use safeswim_sim::calibrate::log::read_episodes;
use safeswim_sim::calibrate::{calibrate, CalibrationConfig};
use safeswim_sim::hydro::ForceCoefficients;
use safeswim_sim::{play_gait, TankPlant, TowingTankParams};
use std::f64::consts::PI;
use std::sync::Arc;

#[test]
fn rig_episode_logs_calibrate_back_to_the_emulated_plant() {
    // The rig writes a goal position every period: the servo sees a step, not a ramp.
    let mut nominal = TowingTankParams::default();
    nominal.servo.ramp_setpoints = false;
    let mut truth = nominal.clone();
    truth.hydro.coefficients = ForceCoefficients::WangBirchDickinson { lift_amplitude: 1.2, drag_mean: 1.7 };
    truth.hydro.folding.factor = 0.45;

    let mut cfg = support::test_config();
    cfg.control.episode_steps = 120;
    let emu = Emulator::start(&cfg, Box::new(TankPlant::new(&truth, 3).unwrap()), Arc::new(Faults::default()))
        .expect("emulators start");
    let mut env = RigEnv::open(emu.rig_config()).expect("rig opens on the emulators");
    let dir = tempfile::tempdir().unwrap();
    env.set_log_dir(dir.path()).unwrap();
    let gaits = [
        SinusoidalGait {
            amp_hip: PI / 3.0,
            amp_knee: PI / 4.0,
            freq_hz: 0.6,
            phase: PI / 2.0,
            offset_hip: 2.36,
            offset_knee: 2.36,
        },
        SinusoidalGait {
            amp_hip: PI / 4.0,
            amp_knee: PI / 6.0,
            freq_hz: 0.45,
            phase: PI / 2.0,
            offset_hip: 2.36,
            offset_knee: 2.36,
        },
        SinusoidalGait {
            amp_hip: PI / 3.0,
            amp_knee: PI / 6.0,
            freq_hz: 0.5,
            phase: 0.0,
            offset_hip: PI,
            offset_knee: 2.36,
        },
        SinusoidalGait {
            amp_hip: PI / 5.0,
            amp_knee: PI / 5.0,
            freq_hz: 0.55,
            phase: PI,
            offset_hip: 2.36,
            offset_knee: PI,
        },
    ];
    let limits = safeswim_core::Env::spec(&env).limits;
    for (i, g) in gaits.iter().enumerate() {
        env.set_phase_clock(g.freq_hz).unwrap();
        env.set_reset_pose(limits.clamp(g.angles(0.0))).unwrap();
        play_gait(&mut env, g, i as u64).expect("the episode runs");
    }
    drop(env);

    let episodes = read_episodes(&[dir.path()]).expect("the rig's logs read");
    assert_eq!(episodes.len(), 4);
    let cfg = CalibrationConfig {
        keys: vec!["hydro.coefficients.drag_mean".into(), "hydro.folding.factor".into()],
        holdout_every: 4,
        max_evaluations: 200,
        ..CalibrationConfig::default()
    };
    let fit = calibrate(&nominal, &episodes, &cfg, &|_, _, _| {}).unwrap();
    assert!(fit.identifiable, "{:?}", fit.problems);
    // The emulated plant runs the simulator at 1 kHz behind a real bus and sensor stream, so it
    // is not the fitted model exactly: 10 % of each range.
    for (k, want) in fit.knobs.iter().zip([1.7, 0.45]) {
        eprintln!("{}: base {} fitted {:.4} {:?}, true {want}", k.key, k.base, k.value, k.ci95);
        let tol = 0.1 * (k.max - k.min);
        assert!((k.value - want).abs() <= tol, "{}: fitted {} vs true {want}", k.key, k.value);
        assert!((k.base - want).abs() > tol);
    }
}
