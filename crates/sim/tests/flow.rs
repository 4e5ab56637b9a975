//! Flow disturbances in the towing tank: off or at zero intensity nothing changes, bit for bit;
//! on, the forces feel them the way the physics says.

use safeswim_core::{Action, Env, Step};
use safeswim_sim::{TowingTank, TowingTankParams};

/// `steps` control steps of a fixed paddling pattern (or of a still limb) from seed `seed`.
fn run(p: &TowingTankParams, steps: usize, seed: u64, still: bool) -> Vec<Step> {
    let mut env = TowingTank::new(p.clone()).unwrap();
    env.set_episode_steps(steps);
    env.reset(seed).unwrap();
    (0..steps)
        .map(|k| {
            let t = k as f64 / 20.0;
            let w = std::f64::consts::TAU * 0.5;
            let a =
                if still { Action::new(0.0, 0.0) } else { Action::new(0.6 * (w * t).cos(), 0.4 * (w * t + 1.0).cos()) };
            env.step(a).unwrap()
        })
        .collect()
}

fn mean(x: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = x.collect();
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn zero_intensity_disturbances_reproduce_the_still_water_simulator_bit_for_bit() {
    let still = TowingTankParams::default();
    let mut zero = still.clone();
    zero.flow.current.enabled = true;
    zero.flow.carriage.enabled = true;
    zero.flow.turbulence.enabled = true;
    zero.flow.wake.enabled = true;
    assert_eq!(run(&still, 200, 4, false), run(&zero, 200, 4, false));
}

#[test]
fn a_head_current_lowers_thrust_and_a_following_one_raises_it() {
    // Thrust is the web's drag balance: a faster relative flow drags the limb back harder.
    let thrust = |u: f64| {
        let mut p = TowingTankParams::default().without_sensor_noise();
        p.flow.current.enabled = true;
        p.flow.current.mean = [u, 0.0];
        mean(run(&p, 240, 1, false)[40..].iter().map(|s| s.filtered.fx))
    };
    let (head, none, following) = (thrust(-0.05), thrust(0.0), thrust(0.05));
    assert!(head < none - 0.005 && none < following - 0.005, "head {head}, none {none}, following {following}");
}

#[test]
fn a_cylinder_wake_sways_the_still_limb_at_the_strouhal_frequency() {
    let mut p = TowingTankParams::default().without_sensor_noise();
    p.flow.wake.enabled = true;
    p.flow.wake.amplitude = 0.3;
    // f = St·U/D = 0.2 × 0.15 / 0.05 = 0.6 Hz.
    let fz: Vec<f64> = run(&p, 400, 2, true)[40..].iter().map(|s| s.filtered.fz).collect();
    let m = mean(fz.iter().copied());
    let power = |f: f64| {
        let (mut c, mut s) = (0.0, 0.0);
        for (k, v) in fz.iter().enumerate() {
            let ph = std::f64::consts::TAU * f * k as f64 / 20.0;
            c += (v - m) * ph.cos();
            s += (v - m) * ph.sin();
        }
        c * c + s * s
    };
    let at = power(0.6);
    for other in [0.2, 0.4, 0.9, 1.2, 2.0] {
        assert!(at > 20.0 * power(other), "power at 0.6 Hz {at}, at {other} Hz {}", power(other));
    }
    // Without the wake the still limb's lift does not oscillate.
    let calm = run(&TowingTankParams::default().without_sensor_noise(), 400, 2, true);
    let spread = calm[40..].iter().map(|s| s.filtered.fz).fold(0.0f64, |a, v| a.max((v - calm[40].filtered.fz).abs()));
    assert!(spread < 1e-9, "still water moved the still limb's lift by {spread} N");
}

#[test]
fn turbulence_is_seeded_and_shakes_the_lift() {
    let mut p = TowingTankParams::default().without_sensor_noise();
    p.flow.turbulence.enabled = true;
    p.flow.turbulence.intensity = 0.2;
    let a = run(&p, 200, 5, true);
    assert_eq!(a, run(&p, 200, 5, true), "same seed, same episode");
    assert_ne!(a, run(&p, 200, 6, true), "another seed, other turbulence");
    let spread = |steps: &[Step]| {
        let fz: Vec<f64> = steps[40..].iter().map(|s| s.filtered.fz).collect();
        let m = mean(fz.iter().copied());
        mean(fz.iter().map(|v| (v - m).powi(2))).sqrt()
    };
    let calm = run(&TowingTankParams::default().without_sensor_noise(), 200, 5, true);
    assert!(spread(&a) > 100.0 * spread(&calm).max(1e-9), "turbulent {} vs calm {}", spread(&a), spread(&calm));
}

#[test]
fn a_file_without_the_flow_table_has_still_water() {
    let text = safeswim_sim::params::DEFAULT_TOML;
    let start = text.find("\n# Flow disturbances").expect("the default file documents [flow]");
    let without = TowingTankParams::from_toml_str(&text[..start], "no flow").unwrap();
    assert_eq!(without, TowingTankParams::default());
    assert!(!without.flow.any());
}

#[test]
fn the_quadruped_refuses_the_towing_tanks_flow_terms_and_points_at_its_own_current() {
    let mut limb = TowingTankParams::default();
    limb.flow.current.enabled = true;
    let err = safeswim_sim::Quadruped::new(&limb, safeswim_sim::QuadrupedParams::default()).unwrap_err();
    assert!(err.to_string().contains("[current]"), "{err}");
}
