//! Calibration round trips: logs simulated with known, perturbed parameters (sensor noise and
//! drift on, as a rig's), fitted from the nominal file, must give back the perturbation; logs of
//! pure noise, or a parameter with no effect, must be reported as unidentifiable.

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use safeswim_core::gait::SinusoidalGait;
use safeswim_sim::calibrate::log::Episode;
use safeswim_sim::calibrate::{calibrate, CalibrationConfig, CalibrationError};
use safeswim_sim::hydro::ForceCoefficients;
use safeswim_sim::{run_gait, TowingTankParams};
use std::f64::consts::PI;

/// A BF-style excitation: sinusoids across the paper's amplitude, frequency and offset ranges,
/// the fast ones close to the servos' speed limit so that the servo parameters show.
fn gaits() -> Vec<SinusoidalGait> {
    let g = |amp_hip: f64, amp_knee: f64, freq_hz: f64, phase: f64, offset_hip: f64, offset_knee: f64| SinusoidalGait {
        amp_hip,
        amp_knee,
        freq_hz,
        phase,
        offset_hip,
        offset_knee,
    };
    vec![
        g(PI / 3.0, PI / 4.0, 0.6, PI / 2.0, 0.75 * PI, 0.75 * PI),
        g(PI / 4.0, PI / 6.0, 0.45, PI / 2.0, 0.75 * PI, 0.75 * PI),
        g(PI / 6.0, PI / 4.0, 0.3, PI / 3.0, PI / 2.0, PI),
        g(PI / 3.0, PI / 6.0, 0.5, 0.0, PI, 0.75 * PI),
        g(PI / 5.0, PI / 5.0, 0.55, PI, 0.75 * PI, PI),
    ]
}

/// Two episodes of each gait (different noise seeds), `seconds` long, simulated with `params`.
fn episodes(params: &TowingTankParams, seconds: f64) -> Vec<Episode> {
    let rate = params.timing.control_rate_hz as f64;
    let steps = (seconds * rate) as usize;
    let mut out = Vec::new();
    for (i, gait) in gaits().iter().enumerate() {
        for s in 0..2 {
            let seed = (10 * i + s) as u64;
            let rec = run_gait(params, gait, steps, seed).unwrap();
            out.push(Episode::from_record(&format!("gait{i}-seed{seed}"), &rec, rate));
        }
    }
    out
}

/// The nominal parameters with every default knob moved, written field by field (not through the
/// calibration's own key machinery).
fn perturbed() -> TowingTankParams {
    let mut p = TowingTankParams::default();
    p.hydro.coefficients = ForceCoefficients::WangBirchDickinson { lift_amplitude: 1.2, drag_mean: 1.6 };
    p.hydro.folding.factor = 0.4;
    p.hydro.folding.time_constant = 0.10;
    p.hydro.added_mass.coefficient = 0.80;
    p.hydro.wagner.b1 /= 1.3;
    p.hydro.wagner.b2 /= 1.3;
    let servo = p.servo.profiles.get_mut("XM430-W350").unwrap();
    servo.stall_torque *= 0.9;
    servo.no_load_speed *= 0.9;
    p.servo.motor.hip.position_p_gain *= 1.5;
    p.servo.motor.knee.position_p_gain *= 1.5;
    p.validate().unwrap();
    p
}

fn quiet(_: safeswim_sim::calibrate::Stage, _: usize, _: usize) {}

#[test]
fn eight_perturbed_parameters_are_recovered_from_noisy_logs() {
    let truth = [
        ("hydro.coefficients.drag_mean", 1.6),
        ("hydro.folding.factor", 0.4),
        ("hydro.folding.time_constant", 0.10),
        ("hydro.added_mass.coefficient", 0.80),
        ("hydro.wagner.time_scale", 1.3),
        ("servo.stall_torque_scale", 0.9),
        ("servo.no_load_speed_scale", 0.9),
        ("servo.position_gain_scale", 1.5),
    ];
    let mut logs = episodes(&perturbed(), 18.0);
    // A stretch of lost sensor data in one episode is skipped and counted, not fatal.
    for m in &mut logs[0].measured[100..130] {
        *m = None;
    }
    logs[0].skipped_rows = 30;
    let fit = calibrate(&TowingTankParams::default(), &logs, &CalibrationConfig::default(), &quiet).unwrap();
    assert_eq!(fit.train.len(), 8);
    assert_eq!(fit.validation.len(), 2);
    assert_eq!(fit.train[0].skipped_rows, 30);
    assert!(fit.identifiable, "{:?}", fit.problems);
    // Tolerance: 5 % of each knob's range. Every perturbation is larger than that, so returning
    // the base values fails.
    for (key, want) in truth {
        let k = fit.knobs.iter().find(|k| k.key == key).unwrap();
        let tol = 0.05 * (k.max - k.min);
        assert!((k.base - want).abs() > tol, "{key}: the perturbation must exceed the tolerance");
        assert!((k.value - want).abs() <= tol, "{key}: fitted {} vs true {want} (tolerance {tol})", k.value);
        assert!(k.identified, "{key} not identified: {k:?}");
    }
    // The calibrated model predicts the held-out episodes better than the base, on every force
    // channel.
    for c in &fit.channels[2..] {
        assert!(c.validation.rmse < 0.5 * c.validation_base.rmse, "{}: {:?}", c.channel, c);
    }
    // The calibrated file is a full parameter file that loads again, with the fitted values.
    let text = fit.params.to_toml_string();
    let again = TowingTankParams::from_toml_str(&text, "calibrated").unwrap();
    assert_eq!(again, fit.params);
    assert_eq!(again.value("hydro.folding.factor"), Some(fit.knobs[1].value));
}

#[test]
fn a_fit_to_pure_noise_reports_itself_unidentifiable() {
    let base = TowingTankParams::default();
    let mut logs = episodes(&base, 8.0);
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(5);
    let scale = [0.5, 0.5, 0.05, 0.05, 0.003];
    for e in &mut logs {
        for m in &mut e.measured {
            let noise: [f64; 5] = std::array::from_fn(|c| Normal::new(0.0, scale[c]).unwrap().sample(&mut rng));
            *m = Some(noise);
        }
    }
    let cfg = CalibrationConfig { max_evaluations: 60, bootstrap: 50, ..CalibrationConfig::default() };
    let fit = calibrate(&base, &logs, &cfg, &quiet).unwrap();
    assert!(!fit.identifiable);
    assert!(fit.problems[0].contains("explains"), "{:?}", fit.problems);
    assert!(fit.channels.iter().all(|c| c.validation.r2 < 0.1), "{:?}", fit.channels);
}

#[test]
fn a_parameter_without_effect_is_reported_unidentifiable() {
    // With folding off, the fold time changes nothing the logs could show.
    let mut base = TowingTankParams::default();
    base.hydro.folding.enabled = false;
    let logs = episodes(&base, 6.0);
    let cfg = CalibrationConfig {
        keys: vec!["hydro.coefficients.drag_mean".into(), "hydro.folding.time_constant".into()],
        max_evaluations: 40,
        bootstrap: 50,
        ..CalibrationConfig::default()
    };
    let fit = calibrate(&base, &logs, &cfg, &quiet).unwrap();
    assert!(!fit.identifiable);
    assert!(fit.problems.iter().any(|p| p.contains("not independent")), "{:?}", fit.problems);
    let fold = fit.knobs.iter().find(|k| k.key == "hydro.folding.time_constant").unwrap();
    assert!(!fold.identified);
    let drag = fit.knobs.iter().find(|k| k.key == "hydro.coefficients.drag_mean").unwrap();
    assert!((drag.value - 1.4).abs() < 0.02, "drag_mean {drag:?}");
}

#[test]
fn unusable_inputs_are_refused_before_any_fit() {
    let base = TowingTankParams::default();
    let logs = episodes(&base, 5.0);
    let fit = |keys: &[&str], logs: &[Episode], holdout: usize| {
        let cfg = CalibrationConfig {
            keys: keys.iter().map(|s| s.to_string()).collect(),
            holdout_every: holdout,
            ..CalibrationConfig::default()
        };
        calibrate(&base, logs, &cfg, &quiet).unwrap_err()
    };
    let msg = |e: CalibrationError| e.to_string();
    // A key that does not exist, one of another coefficient model, and one named twice.
    assert!(msg(fit(&["hydro.nonsense"], &logs, 5)).contains("fittable keys are"));
    assert!(msg(fit(&["hydro.coefficients.normal_max"], &logs, 5)).contains("another coefficient model"));
    assert!(msg(fit(&["hydro.folding.factor", "hydro.folding.factor"], &logs, 5)).contains("named twice"));
    // Episodes at another control rate than the file's, and at mixed rates.
    let mut other = logs.clone();
    for e in &mut other {
        e.rate_hz = 50.0;
    }
    assert!(msg(fit(&[], &other, 5)).contains("control rate is 20 Hz"));
    other[0].rate_hz = 20.0;
    assert!(msg(fit(&[], &other, 5)).contains("mixed control rates"));
    // An episode too short to identify anything (4 s of usable log after the 1 s warm-up).
    let mut short = logs.clone();
    short[3].command.truncate(90);
    short[3].measured.truncate(90);
    assert!(msg(fit(&[], &short, 5)).contains("too short"));
    // ... also when a NaN stretch leaves too little.
    let mut gappy = logs.clone();
    for m in &mut gappy[2].measured[30..] {
        *m = None;
    }
    assert!(msg(fit(&[], &gappy, 5)).contains("too short"));
    // Nothing to hold out.
    assert!(msg(fit(&[], &logs[..2], 5)).contains("none to hold out"));
}

#[test]
fn a_calibration_is_the_same_bit_for_bit_on_any_number_of_threads() {
    let logs = episodes(&perturbed(), 6.0);
    let cfg = CalibrationConfig {
        keys: vec!["hydro.folding.factor".into(), "servo.position_gain_scale".into()],
        max_evaluations: 30,
        bootstrap: 30,
        seed: 9,
        ..CalibrationConfig::default()
    };
    let base = TowingTankParams::default();
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| calibrate(&base, &logs, &cfg, &quiet).unwrap())
    };
    let one = on(1);
    assert_eq!(one, on(3));
    // Another seed moves CMA-ES and the bootstrap: the seed is what decides.
    let other = calibrate(&base, &logs, &CalibrationConfig { seed: 10, ..cfg.clone() }, &quiet).unwrap();
    assert_ne!(one.knobs[0].ci95, other.knobs[0].ci95);
}
