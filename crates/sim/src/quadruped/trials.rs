//! Whole-simulator checks of the quadruped against truths that do not come from the code:
//! hydrostatic equilibrium, righting of a tilt, mirror symmetry, forward swimming with a gait
//! that makes thrust on the towing tank, walls, determinism and error handling.

use super::{QuadError, QuadState, QuadStep, Quadruped, QuadrupedParams};
use crate::{evaluate_gait, TowingTankParams};
use safeswim_core::gait::SinusoidalGait;
use safeswim_core::JointPair;
use std::f64::consts::PI;

fn quad(body: QuadrupedParams) -> (TowingTankParams, Quadruped) {
    let limb = TowingTankParams::default();
    let q = Quadruped::new(&limb, body).unwrap();
    (limb, q)
}

/// Set-points at time t: `left` on P1 and P3, `right` on P2 and P4, with the diagonal pair
/// {P2, P3} `shift` seconds ahead of {P1, P4}.
fn setpoints(
    limb: &TowingTankParams,
    left: &SinusoidalGait,
    right: &SinusoidalGait,
    shift: f64,
    t: f64,
) -> [JointPair; 4] {
    let at = |g: &SinusoidalGait, t: f64| limb.limits.clamp(g.angles(t));
    [at(left, t), at(right, t + shift), at(left, t + shift), at(right, t)]
}

/// Runs `steps` control steps of the two gaits from `reset_exact`.
fn run(
    q: &mut Quadruped,
    limb: &TowingTankParams,
    left: &SinusoidalGait,
    right: &SinusoidalGait,
    shift: f64,
    steps: usize,
) -> Vec<QuadStep> {
    q.reset_exact(setpoints(limb, left, right, shift, 0.0)).unwrap();
    let rate = q.control_rate_hz();
    (1..=steps).map(|k| q.step(setpoints(limb, left, right, shift, k as f64 / rate)).unwrap()).collect()
}

#[test]
fn neutral_body_with_still_limbs_stays_exactly_where_it_was_put() {
    let (limb, mut q) = quad(QuadrupedParams::default());
    let pose = [limb.reset; 4];
    let s0 = q.reset_exact(pose).unwrap();
    for _ in 0..q.trial_steps() {
        let s = q.step(pose).unwrap();
        assert!(!s.wall_contact);
        for i in 0..6 {
            assert!((s.state.eta[i] - s0.eta[i]).abs() < 1e-9, "η[{i}] drifted: {:?}", s.state.eta);
        }
    }
    assert!((q.time() - 6.0).abs() < 1e-12);
}

/// With the CG below the CB, a released tilt swings back through level and dies out; it never
/// grows. (A CG above the CB, or a sign error in g(η), would capsize it.)
#[test]
fn a_small_roll_and_pitch_are_righted() {
    let (limb, mut q) = quad(QuadrupedParams::default());
    let pose = [limb.reset; 4];
    let mut s = q.reset_exact(pose).unwrap();
    let tilt = 0.1;
    s.eta[3] = tilt;
    s.eta[4] = -tilt;
    q.set_state(s);
    let (mut crossed_roll, mut crossed_pitch) = (false, false);
    let mut late: f64 = 0.0;
    for k in 0..600 {
        let st = q.step(pose).unwrap().state;
        let (roll, pitch) = (st.eta[3], st.eta[4]);
        assert!(roll.abs() <= 1.01 * tilt && pitch.abs() <= 1.01 * tilt, "step {k}: roll {roll}, pitch {pitch}");
        crossed_roll |= roll < 0.0;
        crossed_pitch |= pitch > 0.0;
        if k >= 500 {
            late = late.max(roll.abs()).max(pitch.abs());
        }
    }
    assert!(crossed_roll && crossed_pitch, "the tilt should swing back through level");
    assert!(late < 0.5 * tilt, "after 25 s the tilt should have decayed, still {late}");
}

/// The body, limbs and tank are symmetric about the x-z plane, so swapping the left and right
/// gaits mirrors the motion: y, roll and yaw change sign, x, z and pitch stay the same.
#[test]
fn mirrored_gaits_give_mirrored_motion() {
    let (limb, mut q) = quad(QuadrupedParams::default());
    let a = SinusoidalGait::strong_thrust();
    let b = SinusoidalGait { amp_hip: 0.6, phase: 2.2, ..a };
    let left_a = run(&mut q, &limb, &a, &b, 0.0, 120);
    let left_b = run(&mut q, &limb, &b, &a, 0.0, 120);
    let last = left_a.last().unwrap().state.eta;
    assert!(last[1].abs() > 1e-3 && last[5].abs() > 1e-2, "the asymmetric gait should turn the body: {last:?}");
    for (s, m) in left_a.iter().zip(&left_b) {
        let (e, f) = (s.state.eta, m.state.eta);
        for (i, sign) in [1.0, -1.0, 1.0, -1.0, 1.0, -1.0].iter().enumerate() {
            assert!((e[i] - sign * f[i]).abs() < 1e-9, "t = {}: η[{i}] {} vs mirrored {}", s.time, e[i], f[i]);
        }
    }
}

/// A gait that makes thrust on the towing tank, played on all four limbs with the diagonal
/// pairs half a cycle apart, swims the robot forward and stays inside the tank with bounded
/// attitude over a 6 s trial. It does not swim exactly straight: the diagonal gait is not
/// mirror-symmetric at the start, and the flat body's Munk moment amplifies the small yaw
/// this seeds (see docs/decisions.md).
#[test]
fn a_thrust_gait_swims_forward() {
    let g = SinusoidalGait::strong_thrust();
    let (limb, mut q) = quad(QuadrupedParams::default());
    let tank = evaluate_gait(&limb, &g, 400, 0).unwrap();
    assert!(tank.mean_thrust > 0.1, "the gait should make thrust on the tank: {tank:?}");
    let n = q.trial_steps();
    let steps = run(&mut q, &limb, &g, &g, 0.5 / g.freq_hz, n);
    let x0 = q.params().tank.start[0];
    let mut fx = 0.0;
    for s in &steps {
        let e = s.state.eta;
        assert!(
            e[3].abs() < 0.2 && e[4].abs() < 0.6 && e[5].abs() < 0.8,
            "attitude out of bounds at {} s: {e:?}",
            s.time
        );
        assert!(!s.wall_contact);
        fx += s.propulsor.fx / steps.len() as f64;
    }
    let end = steps.last().unwrap().state;
    assert!(end.eta[0] - x0 > 0.5, "swam only {} m in 6 s", end.eta[0] - x0);
    assert!(fx > 0.0);
    assert!(q.inside_tank(0.0));
}

/// Left to swim for a minute the robot reaches a boundary and is stopped on it: contact is
/// reported and the body's box never crosses a wall, the floor or the surface. With the diagonal
/// gait it turns into a side wall; with all four limbs in phase (left-right symmetric, so it
/// swims straight) it ends against the far wall.
#[test]
fn walls_stop_the_robot() {
    let g = SinusoidalGait::strong_thrust();
    for (shift, far_wall) in [(0.5 / g.freq_hz, false), (0.0, true)] {
        let (limb, mut q) = quad(QuadrupedParams::default());
        q.reset_exact(setpoints(&limb, &g, &g, shift, 0.0)).unwrap();
        let tank = super::tank::Tank::new(q.params());
        let (mut touched, mut front) = (false, f64::MIN);
        for k in 1..=1200 {
            let s = q.step(setpoints(&limb, &g, &g, shift, k as f64 / 20.0)).unwrap();
            touched |= s.wall_contact;
            assert!(q.inside_tank(1e-12), "beyond a wall at {} s: {:?}", s.time, s.state.eta);
            let e = s.state.eta;
            front = front.max(e[0] + tank.reach(&super::math::quat_from_euler([e[3], e[4], e[5]]))[0]);
        }
        let eta = q.state().eta;
        assert!(touched, "a minute of swimming should reach a wall: {eta:?}");
        if far_wall {
            assert!((front - q.params().tank.length).abs() < 1e-9, "never reached the far wall: {front}, {eta:?}");
        }
    }
}

fn bits(s: &QuadStep) -> Vec<u64> {
    let mut v: Vec<u64> = s.state.eta.iter().chain(&s.state.nu).map(|x| x.to_bits()).collect();
    v.extend(s.propulsor.to_array().map(f64::to_bits));
    v
}

fn seeded_run(q: &mut Quadruped, limb: &TowingTankParams, seed: u64) -> (QuadState, Vec<Vec<u64>>) {
    let g = SinusoidalGait::strong_thrust();
    let shift = 0.5 / g.freq_hz;
    let start = q.reset(seed, setpoints(limb, &g, &g, shift, 0.0)).unwrap();
    let traj = (1..=60).map(|k| bits(&q.step(setpoints(limb, &g, &g, shift, k as f64 / 20.0)).unwrap())).collect();
    (start, traj)
}

#[test]
fn same_seed_same_bits_different_seed_different_start() {
    for noise in [false, true] {
        let mut p = QuadrupedParams::default();
        p.process_noise.enabled = noise;
        let (limb, mut q) = quad(p);
        let (s1, t1) = seeded_run(&mut q, &limb, 11);
        let (s2, t2) = seeded_run(&mut q, &limb, 11);
        let (s3, t3) = seeded_run(&mut q, &limb, 12);
        assert_eq!(s1, s2);
        assert_eq!(t1, t2, "noise {noise}");
        assert_ne!(s1, s3);
        assert_ne!(t1, t3);
        // Seed 0 disturbs too; only reset_exact starts exactly on the start position.
        let s0 = q.reset(0, [limb.reset; 4]).unwrap();
        assert_ne!(s0.eta[..3], q.params().tank.start[..]);
        let exact = q.reset_exact([limb.reset; 4]).unwrap();
        assert_eq!(exact.eta[..3], q.params().tank.start[..]);
        assert_eq!(exact.nu, [0.0; 6]);
    }
}

#[test]
fn bad_calls_are_errors_not_panics() {
    let (limb, mut q) = quad(QuadrupedParams::default());
    let pose = [limb.reset; 4];
    assert_eq!(q.step(pose).unwrap_err(), QuadError::NotRunning);
    let mut outside = pose;
    outside[2] = JointPair::new(limb.limits.hip.max + 0.1, limb.reset.knee);
    assert!(matches!(q.reset_exact(outside), Err(QuadError::PoseOutsideLimits { limb: 3, .. })));
    q.reset(1, pose).unwrap();
    let mut nan = pose;
    nan[1].knee = f64::NAN;
    let err = q.step(nan).unwrap_err();
    assert!(matches!(err, QuadError::NonFiniteSetpoint { limb: 2, .. }), "{err}");
    assert!(err.to_string().contains("P2"));
    // The trial goes on, and set-points far outside the limits are limited, not refused.
    let far = [JointPair::new(100.0, -100.0); 4];
    let s = q.step(far).unwrap();
    let max = limb.action.max_step;
    for c in s.commands {
        assert!(limb.limits.contains(c));
        assert!(
            (c.hip - limb.reset.hip - max).abs() < 1e-12 && (c.knee - limb.reset.knee + max).abs() < 1e-12,
            "{c:?}"
        );
    }
    assert_eq!(s.time, 0.05);
}

/// A body started exactly at 90° pitch (the ZYX Euler singularity) and spun over it keeps
/// stepping with finite state, reports pitch within ±90° (over the top it reads 180° − pitch with
/// roll and yaw turned by 180°), and a reported state set back is the same attitude.
#[test]
fn a_body_pitched_through_vertical_keeps_stepping() {
    let (limb, mut q) = quad(QuadrupedParams::default());
    let pose = [limb.reset; 4];
    let mut s = q.reset_exact(pose).unwrap();
    s.eta[4] = PI / 2.0;
    s.nu[4] = 2.0;
    q.set_state(s);
    let mut over = false;
    for _ in 0..20 {
        let st = q.step(pose).unwrap().state;
        assert!(st.eta.iter().chain(&st.nu).all(|v| v.is_finite()), "{st:?}");
        assert!(st.eta[4].abs() <= PI / 2.0, "{st:?}");
        over |= st.eta[3].abs() > 3.0 && st.eta[5].abs() > 3.0;
        // Setting the reported state back changes nothing but rounding.
        let mut again = q.clone();
        again.set_state(st);
        let back = again.state();
        for i in 0..6 {
            let d = (back.eta[i] - st.eta[i]).abs();
            assert!(d < 1e-9 || (d - 2.0 * PI).abs() < 1e-9, "{st:?} vs {back:?}");
        }
    }
    assert!(over, "the pitch rate should have carried the body over the top");
}

/// The posture costs of a step against states whose answer is known by hand. The default body
/// at its mid-depth start has its top 0.5 − 0.044 = 0.456 m under the surface: no contact, and
/// level it stays level (pitch cost 0). With its CB 0.02 m under the surface its top is 0.024 m
/// out: it loses 0.024/0.088 of its buoyancy, which sinks it by ≈ ½·0.27 g/(1 + added mass)·t²,
/// a few mm in the 50 ms step, so it is in contact throughout. Pitched nose down by 0.3 rad at
/// depth, the cost is |pitch|, positive, and the 50 ms step leaves it near 0.3 rad.
#[test]
fn posture_costs_of_hand_placed_bodies() {
    let (limb, mut q) = quad(QuadrupedParams::default());
    let pose = [limb.reset; 4];
    let start = q.reset_exact(pose).unwrap();
    let deep = q.step(pose).unwrap();
    assert!(!deep.at_surface && deep.surface_contact() == 0.0);
    assert!(deep.pitch_excursion() < 1e-9, "{:?}", deep.state.eta);

    let mut near = start;
    near.eta[2] = -0.02;
    q.set_state(near);
    let s = q.step(pose).unwrap();
    assert!(s.at_surface && s.surface_contact() == 1.0, "{:?}", s.state.eta);
    assert!(s.state.eta[2] < -0.02 && s.state.eta[2] > -0.03, "sank {:?}", s.state.eta);

    let mut pitched = start;
    pitched.eta[4] = -0.3;
    q.set_state(pitched);
    let s = q.step(pose).unwrap();
    assert_eq!(s.pitch_excursion(), s.state.eta[4].abs());
    assert_eq!(s.state.pitch_excursion(), s.pitch_excursion());
    assert!(s.state.eta[4] < 0.0 && (s.pitch_excursion() - 0.3).abs() < 0.05, "{:?}", s.state.eta);
    assert_eq!(s.surface_contact(), 0.0, "0.5 m deep, pitched: top at −0.5 + 0.113 m");
}

fn with_current(current: super::TankCurrentParams) -> (TowingTankParams, Quadruped) {
    quad(QuadrupedParams { current, ..QuadrupedParams::default() })
}

fn steady_current(mean: [f64; 3]) -> super::TankCurrentParams {
    super::TankCurrentParams { enabled: true, mean, sigma: [0.0; 3], time_constant: 5.0, shear: 0.0, wall_layer: 0.0 }
}

/// The whole robot, limbs swimming, in a uniform steady current, released drifting with the
/// water: every limb load and every motion relative to the water is the still-water run's, and
/// the positions are shifted by V·t (Galilean invariance).
#[test]
fn swimming_in_a_uniform_current_is_swimming_in_still_water_carried_along() {
    let g = SinusoidalGait::strong_thrust();
    let shift = 0.5 / g.freq_hz;
    let v = [0.05, 0.02, 0.0];
    let (limb, mut still) = quad(QuadrupedParams::default());
    let (_, mut moving) = with_current(steady_current(v));
    let at = |k: usize| setpoints(&limb, &g, &g, shift, k as f64 / 20.0);
    let start = QuadState { eta: [0.5, 0.0, -0.5, 0.0, 0.0, 0.0], nu: [0.0; 6] };
    still.reset_at(0, start, at(0)).unwrap();
    moving.reset_at(0, QuadState { nu: [v[0], v[1], v[2], 0.0, 0.0, 0.0], ..start }, at(0)).unwrap();
    for k in 1..=80 {
        let (a, b) = (still.step(at(k)).unwrap(), moving.step(at(k)).unwrap());
        let t = a.time;
        for (i, vi) in v.iter().enumerate() {
            assert!((b.state.eta[i] - vi * t - a.state.eta[i]).abs() < 1e-9, "x[{i}] at {t} s");
            assert!((b.state.eta[3 + i] - a.state.eta[3 + i]).abs() < 1e-9, "angle {i} at {t} s");
        }
        assert_eq!(b.water, v);
        for (x, y) in a.propulsor.to_array().iter().zip(b.propulsor.to_array()) {
            assert!((x - y).abs() < 1e-9, "propulsor at {t} s: {:?} vs {:?}", a.propulsor, b.propulsor);
        }
        assert!(!a.wall_contact && !b.wall_contact);
    }
    // A robot released at rest over ground instead is pushed downstream by the water.
    let (_, mut released) = with_current(steady_current(v));
    released.reset_at(0, start, at(0)).unwrap();
    still.reset_at(0, start, at(0)).unwrap();
    let (mut a, mut b) = (start, start);
    for k in 1..=80 {
        a = still.step(at(k)).unwrap().state;
        b = released.step(at(k)).unwrap().state;
    }
    assert!(b.eta[1] - a.eta[1] > 0.005, "no lateral drift: {} vs {}", b.eta[1], a.eta[1]);
}

/// A current switched on with zero speed, spread and shear leaves every value of a trial as in
/// still water.
#[test]
fn a_current_of_zero_speed_changes_nothing() {
    let (limb, mut still) = quad(QuadrupedParams::default());
    let (_, mut zero) = with_current(super::TankCurrentParams { wall_layer: 0.11, ..steady_current([0.0; 3]) });
    let (a, ta) = seeded_run(&mut still, &limb, 5);
    let (b, tb) = seeded_run(&mut zero, &limb, 5);
    assert_eq!(a, b);
    assert_eq!(ta, tb);
}

/// The cross-tank shear is felt through the limbs' positions: a left-right symmetric robot
/// turns in it, and the mirrored shear turns it the mirrored way.
#[test]
fn a_sheared_current_turns_the_robot_and_its_mirror_the_other_way() {
    let g = SinusoidalGait::strong_thrust();
    let sheared = |shear: f64| super::TankCurrentParams {
        enabled: true,
        mean: [0.05, 0.0, 0.0],
        sigma: [0.01, 0.0, 0.004],
        time_constant: 2.0,
        shear,
        wall_layer: 0.11,
    };
    let (limb, mut plus) = with_current(sheared(0.1));
    let (_, mut minus) = with_current(sheared(-0.1));
    let a = run(&mut plus, &limb, &g, &g, 0.0, 120);
    let b = run(&mut minus, &limb, &g, &g, 0.0, 120);
    let last = a.last().unwrap().state.eta;
    assert!(last[5].abs() > 1e-3, "the shear should turn the body: {last:?}");
    for (s, m) in a.iter().zip(&b) {
        let (e, f) = (s.state.eta, m.state.eta);
        for (i, sign) in [1.0, -1.0, 1.0, -1.0, 1.0, -1.0].iter().enumerate() {
            assert!((e[i] - sign * f[i]).abs() < 1e-9, "t = {}: η[{i}] {} vs mirrored {}", s.time, e[i], f[i]);
        }
    }
    // Without the shear the symmetric robot does not turn.
    let (_, mut none) = with_current(sheared(0.0));
    let c = run(&mut none, &limb, &g, &g, 0.0, 120);
    assert!(c.last().unwrap().state.eta[5].abs() < 1e-9);
}
