//! Whole-environment tests of the towing tank against closed forms and invariants.
//!
//! A still limb in the tow flow is a plate held broadside in a uniform stream: with every lag at
//! steady state and nothing moving, the load is the quasi-steady drag ½ρC_N A U² (times the
//! folding factor, since the stream loads the web's back face), pointing downstream, with no
//! lift. Its scaling with ρ and U follows. The remaining tests pin the CMDP contract: limits,
//! determinism, errors instead of panics.

use approx::assert_relative_eq;
use safeswim_core::{Action, Env, EnvError, JointPair};
use safeswim_sim::{TowingTank, TowingTankParams};
use std::f64::consts::PI;

/// Parameters with every random effect off, so forces can be compared with closed forms.
fn quiet() -> TowingTankParams {
    TowingTankParams::default().without_sensor_noise()
}

fn hold(env: &mut TowingTank, steps: usize) -> safeswim_core::Step {
    let mut last = None;
    for _ in 0..steps {
        last = Some(env.step(Action::new(0.0, 0.0)).unwrap());
    }
    last.unwrap()
}

/// Broadside drag of the whole web in the tow stream: ½ ρ C_N(90°) A U², C_N(90°) = 2.4 (WBD).
fn broadside_drag(p: &TowingTankParams) -> f64 {
    let area = p.limb.web_length * p.limb.web_width;
    let fold = if p.hydro.folding.enabled { p.hydro.folding.factor } else { 1.0 };
    fold * 0.5 * p.water.density * 2.4 * area * p.carriage.speed.powi(2)
}

#[test]
fn still_limb_in_tow_flow_feels_only_drag() {
    let p = quiet();
    let mut env = TowingTank::new(p.clone()).unwrap();
    env.reset_with_pose(1, JointPair::new(PI / 2.0, PI)).unwrap();
    let s = hold(&mut env, 40);
    let truth = s.truth.unwrap();
    let drag = broadside_drag(&p);
    assert!(truth.fx < 0.0, "a still limb must be pushed downstream, got Fx = {}", truth.fx);
    assert_relative_eq!(truth.fx, -drag, max_relative = 1e-9);
    assert!(truth.fz.abs() < 1e-12, "a vertical plate in a horizontal stream has no lift: {}", truth.fz);
    // The tared, filtered sensor reading sees the same drag (tare removed weight and buoyancy).
    assert_relative_eq!(s.filtered.fx, -drag, max_relative = 1e-6);
    assert!(s.filtered.fz.abs() < 1e-9);
    assert!(s.reward < 0.0);
}

#[test]
fn still_limb_drag_without_folding_is_the_full_flat_plate_value() {
    let mut p = quiet();
    p.hydro.folding.enabled = false;
    let mut env = TowingTank::new(p.clone()).unwrap();
    env.reset(0).unwrap();
    let truth = hold(&mut env, 5).truth.unwrap();
    // ½·1000·2.4·(0.08·0.05)·0.15² = 0.108 N.
    assert_relative_eq!(truth.fx, -0.108, max_relative = 1e-9);
}

#[test]
fn drag_doubles_with_density_and_quadruples_with_speed() {
    let base = quiet();
    let fx = |p: TowingTankParams| {
        let mut env = TowingTank::new(p).unwrap();
        env.reset(3).unwrap();
        hold(&mut env, 10).truth.unwrap().fx
    };
    let f0 = fx(base.clone());
    let mut dense = base.clone();
    dense.water.density *= 2.0;
    let mut fast = base.clone();
    fast.carriage.speed *= 2.0;
    assert_relative_eq!(fx(dense) / f0, 2.0, max_relative = 1e-9);
    assert_relative_eq!(fx(fast) / f0, 4.0, max_relative = 1e-9);
}

#[test]
fn same_seed_same_numbers_different_seed_different_noise() {
    let run = |seed: u64| {
        let mut env = TowingTank::new(TowingTankParams::default()).unwrap();
        env.reset(seed).unwrap();
        (0..50)
            .map(|k| {
                let a = Action::new((k as f64 * 0.3).sin(), (k as f64 * 0.2).cos());
                env.step(a).unwrap().filtered.to_array()
            })
            .collect::<Vec<_>>()
    };
    let a = run(11);
    let b = run(11);
    assert!(a.iter().flatten().zip(b.iter().flatten()).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert_ne!(a, run(12));
}

#[test]
fn commands_never_leave_the_joint_limits() {
    let p = TowingTankParams::default();
    let lim = p.limits;
    let mut env = TowingTank::new(p).unwrap();
    env.reset(5).unwrap();
    // Saturating and out-of-range actions, pushing into every corner.
    let pattern = [(1.0, 1.0), (7.0, -3.0), (-1.0, -1.0), (-50.0, 9.0), (0.3, -0.9)];
    for k in 0..360 {
        let (h, kn) = pattern[(k / 24) % pattern.len()];
        let s = env.step(Action::new(h, kn)).unwrap();
        assert!(lim.contains(s.command), "command {:?} outside limits", s.command);
        let q = s.observation.joints.angle;
        // Measured angles may overshoot a set-point by the servo's deceleration distance only.
        assert!(q.hip > lim.hip.min - 0.15 && q.hip < lim.hip.max + 0.15, "hip {q:?}");
        assert!(q.knee > lim.knee.min - 0.15 && q.knee < lim.knee.max + 0.15, "knee {q:?}");
    }
}

#[test]
fn per_step_command_change_is_bounded_by_the_action_scale() {
    let p = TowingTankParams::default();
    let max = p.action.max_step;
    let mut env = TowingTank::new(p).unwrap();
    let mut prev = env.reset(2).unwrap().joints.angle;
    for k in 0..100 {
        let s = env.step(Action::new(if k % 2 == 0 { 5.0 } else { -5.0 }, 1.0)).unwrap();
        assert!((s.command.hip - prev.hip).abs() <= max + 1e-12);
        assert!((s.command.knee - prev.knee).abs() <= max + 1e-12);
        prev = s.command;
    }
}

#[test]
fn non_finite_action_is_refused_and_the_episode_goes_on() {
    let mut env = TowingTank::new(TowingTankParams::default()).unwrap();
    env.reset(0).unwrap();
    let before = env.joint_state();
    let err = env.step(Action::new(f64::NAN, 0.0)).unwrap_err();
    assert!(matches!(err, EnvError::NonFiniteAction { .. }), "{err}");
    assert_eq!(env.joint_state(), before, "a refused action must not move the limb");
    assert!(env.step(Action::new(f64::INFINITY, 0.0)).is_err());
    env.step(Action::new(0.1, 0.1)).expect("a finite action after a refused one works");
}

#[test]
fn stepping_before_reset_or_after_truncation_is_an_error() {
    let mut p = TowingTankParams::default();
    p.timing.episode_steps = 3;
    let mut env = TowingTank::new(p).unwrap();
    assert!(matches!(env.step(Action::new(0.0, 0.0)), Err(EnvError::NotRunning)));
    env.reset(0).unwrap();
    assert!(!env.step(Action::new(0.0, 0.0)).unwrap().truncated);
    assert!(!env.step(Action::new(0.0, 0.0)).unwrap().truncated);
    assert!(env.step(Action::new(0.0, 0.0)).unwrap().truncated);
    assert!(matches!(env.step(Action::new(0.0, 0.0)), Err(EnvError::NotRunning)));
}

#[test]
fn default_parameter_file_parses_and_bad_files_are_refused() {
    let p = TowingTankParams::default();
    // Round trip through TOML keeps every value.
    let again = TowingTankParams::from_toml_str(&p.to_toml_string(), "round trip").unwrap();
    assert_eq!(p, again);
    let bad_key = safeswim_sim::params::DEFAULT_TOML.replace("density = 1000.0", "densty = 1000.0");
    let e = TowingTankParams::from_toml_str(&bad_key, "typo").unwrap_err().to_string();
    assert!(e.contains("densty") || e.contains("density"), "{e}");
    let nan = safeswim_sim::params::DEFAULT_TOML.replace("speed = 0.15", "speed = nan");
    assert!(TowingTankParams::from_toml_str(&nan, "nan").is_err());
    let bad_rate = safeswim_sim::params::DEFAULT_TOML.replace("physics_rate_hz = 200", "physics_rate_hz = 210");
    assert!(TowingTankParams::from_toml_str(&bad_rate, "rate").unwrap_err().to_string().contains("physics_rate_hz"));
    let version = safeswim_sim::params::DEFAULT_TOML.replace("version = 1", "version = 99");
    assert!(TowingTankParams::from_toml_str(&version, "v").unwrap_err().to_string().contains("version"));
}

#[test]
fn the_parameter_file_spells_out_the_default_linkage() {
    let l = TowingTankParams::default().linkage;
    let d = safeswim_sim::fourbar::KneeLinkage::default();
    assert_eq!(l.bar, d.bar);
    assert_relative_eq!(l.input_offset, d.input_offset, epsilon = 1e-15);
    // The offset written in the file is the one that puts a straight knee at servo angle π.
    assert_relative_eq!(l.knee_angle(PI), PI, epsilon = 1e-12);
}

#[test]
fn six_strips_resolve_the_web_to_within_a_few_percent_of_a_fine_discretisation() {
    // The blade-element sum converges as the strips shrink; the default count must be close to
    // the limit for a vigorous gait, or the thrust and lift figures depend on a numerical knob.
    let gait = safeswim_core::gait::SinusoidalGait {
        amp_hip: PI / 3.0,
        amp_knee: PI / 4.0,
        freq_hz: 0.6,
        phase: 1.0,
        offset_hip: 3.0 * PI / 4.0,
        offset_knee: PI,
    };
    let metrics = |strips: usize| {
        let mut p = quiet();
        p.limb.strips = strips;
        safeswim_sim::evaluate_gait(&p, &gait, 200, 0).unwrap()
    };
    let (coarse, fine) = (metrics(TowingTankParams::default().limb.strips), metrics(48));
    let scale = fine.mean_thrust.abs().max(fine.average_cost);
    assert!((coarse.mean_thrust - fine.mean_thrust).abs() < 0.03 * scale, "{coarse:?} vs {fine:?}");
    assert!((coarse.average_cost - fine.average_cost).abs() < 0.03 * fine.average_cost, "{coarse:?} vs {fine:?}");
}

/// The one override engine (CLI `--set`, Python `params`) on the real parameter file: nested
/// keys, an integer for a float, a bool, an absent optional field, and typos refused by name.
#[test]
fn dotted_overrides_reach_the_parameter_file() {
    use safeswim_core::overrides::{apply, parse_all, OverrideError};
    let base = TowingTankParams::default();
    let sets = parse_all(&["carriage.speed=1", "sensor.noise=false", "filter.force_noise_std=0.05"]).unwrap();
    let p: TowingTankParams = apply(&base, &sets).unwrap();
    assert_eq!(p.carriage.speed, 1.0);
    assert!(!p.sensor.noise);
    assert_eq!(p.filter.force_noise_std, Some(0.05));
    p.validate().unwrap();
    let e = apply(&base, &parse_all(&["carriage.sped=0.2"]).unwrap()).unwrap_err();
    assert_eq!(e, OverrideError::UnknownKey { key: "carriage.sped".into() });
    let e = apply(&base, &parse_all(&["sensor.noise=0.2"]).unwrap()).unwrap_err();
    assert!(matches!(e, OverrideError::WrongType { expected: "boolean", .. }), "{e}");
}
