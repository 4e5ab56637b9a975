//! The quadruped's hull corrections against truths written out by hand here: the towed hull's
//! pitching moment and its static-divergence speed, the forward-speed lift damping, the stern
//! tether's drag and the buoyancy of a breaching box. Each check also shows that switching its
//! knob off changes the result, so none can pass with the effect missing.

use safeswim_core::gait::SinusoidalGait;
use safeswim_sim::params::Water;
use safeswim_sim::quadruped::body::{BodyState, RigidBody};
use safeswim_sim::quadruped::math::{euler_rotation, quat_from_euler, Vec6};
use safeswim_sim::{Quadruped, QuadrupedParams, TowingTankParams};
use std::f64::consts::PI;

const WATER: Water = Water { density: 1000.0, gravity: 9.81 };

/// CB depth used wherever the body must be fully submerged (m).
const DEEP: [f64; 3] = [2.0, 0.0, -0.5];

/// Defaults with every hull correction off.
fn bare() -> QuadrupedParams {
    let mut p = QuadrupedParams::default();
    p.munk_moment.enabled = false;
    p.lift_damping.enabled = false;
    p.tether.enabled = false;
    p.free_surface.enabled = false;
    p
}

/// Munk reduction κ on (or off for `None`), lift damping on (it adds no moment when q = 0), no
/// tether (its stern drag would add a moment of its own).
fn towed(kappa: Option<f64>) -> RigidBody {
    let mut p = bare();
    p.lift_damping.enabled = true;
    if let Some(k) = kappa {
        p.munk_moment.enabled = true;
        p.munk_moment.factor = k;
    }
    RigidBody::new(&p, &WATER)
}

/// The pitching moment on the hull towed along the tank's x at speed `u` with pitch `eps`
/// (positive nose down), attitude and velocity held: ν₁ = Rᵀ(U, 0, 0) = U (cos ε, 0, sin ε).
fn towed_moment(body: &RigidBody, u: f64, eps: f64) -> f64 {
    let q = quat_from_euler([0.0, eps, 0.0]);
    let nu = [u * eps.cos(), 0.0, u * eps.sin(), 0.0, 0.0, 0.0];
    body.generalised_force(&DEEP, &q, &nu)[4]
}

/// W·BG and ΔA = A_heave − A_surge of the default parameters.
fn statics() -> (f64, f64) {
    let p = QuadrupedParams::default();
    (p.body.mass * WATER.gravity * -p.body.centre_of_gravity[2], p.added_mass.heave - p.added_mass.surge)
}

#[test]
fn towed_hull_moment_is_the_reduced_munk_moment_plus_restoring() {
    let (wbg, da) = statics();
    for (kappa, body) in [(1.0, towed(None)), (1.0, towed(Some(1.0))), (0.6, towed(Some(0.6))), (0.3, towed(Some(0.3)))]
    {
        for u in [0.1, 0.3, 0.6] {
            for eps in [0.05f64, 0.2, -0.3, 1.0] {
                let want = kappa * da * u * u * eps.sin() * eps.cos() - wbg * eps.sin();
                let got = towed_moment(&body, u, eps);
                assert!((got - want).abs() < 1e-12 * (1.0 + want.abs()), "κ {kappa}, U {u}, ε {eps}: {got} vs {want}");
            }
        }
    }
    // κ = 1 with the switch on is the ideal fluid bit for bit; κ < 1 is not the ideal fluid.
    let nu: Vec6 = [0.3, -0.05, 0.04, 0.2, -0.4, 0.3];
    let q = quat_from_euler([0.1, -0.2, 0.3]);
    let (off, one, reduced) = (towed(None), towed(Some(1.0)), towed(Some(0.6)));
    assert_eq!(off.generalised_force(&DEEP, &q, &nu), one.generalised_force(&DEEP, &q, &nu));
    assert_eq!(off.coriolis(&nu), reduced.coriolis(&nu), "κ acts outside C");
    let (a, b) = (off.generalised_force(&DEEP, &q, &nu), reduced.generalised_force(&DEEP, &q, &nu));
    assert!((a[4] - b[4]).abs() > 1e-4 && (a[5] - b[5]).abs() > 1e-4, "{a:?} vs {b:?}");
    assert_eq!(a[..4], b[..4], "only pitch and yaw are reduced");
}

/// The speed where the small-angle pitching stiffness −∂M/∂ε vanishes, by bisection on the
/// sign of the simulator's moment at ε = 1e-4.
fn divergence_speed(body: &RigidBody) -> f64 {
    let (mut lo, mut hi) = (0.01, 10.0);
    assert!(towed_moment(body, lo, 1e-4) < 0.0 && towed_moment(body, hi, 1e-4) > 0.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if towed_moment(body, mid, 1e-4) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn critical_pitch_divergence_speed_moves_with_kappa() {
    let (wbg, da) = statics();
    let ideal = divergence_speed(&towed(None));
    assert!((ideal - (wbg / da).sqrt()).abs() < 1e-6, "ideal U_c {ideal}");
    for kappa in [0.9, 0.6, 0.3] {
        let uc = divergence_speed(&towed(Some(kappa)));
        let want = (wbg / (kappa * da)).sqrt();
        assert!((uc - want).abs() < 1e-6 * want, "κ {kappa}: U_c {uc} vs {want}");
        assert!((uc / ideal - kappa.powf(-0.5)).abs() < 1e-6, "κ {kappa}");
    }
    // The default κ raises U_c above the ideal fluid's.
    // The default κ alone (the default tether adds a stern moment of its own).
    let mut p = bare();
    p.munk_moment.enabled = true;
    let uc = divergence_speed(&RigidBody::new(&p, &WATER));
    assert!(uc > 1.1 * ideal, "default κ {} gives U_c {uc} vs ideal {ideal}", p.munk_moment.factor);
}

/// The lift-damping share of the generalised force: with lift on minus with it off.
fn lift_share(nu: &Vec6) -> Vec6 {
    let mut p = bare();
    let off = RigidBody::new(&p, &WATER).generalised_force(&DEEP, &quat_from_euler([0.0; 3]), nu);
    p.lift_damping.enabled = true;
    let on = RigidBody::new(&p, &WATER).generalised_force(&DEEP, &quat_from_euler([0.0; 3]), nu);
    [0, 1, 2, 3, 4, 5].map(|i| on[i] - off[i])
}

#[test]
fn lift_damping_is_linear_in_speed_and_rate_and_zero_at_rest() {
    let p = QuadrupedParams::default();
    let (l, b, h) = (p.body.length, p.body.width, p.body.height);
    // Jones: ½ρ S (π AR / 2) = πρ·span²/4; strip moment arm² L²/12.
    let (kz, ky) = (PI * WATER.density * b * b / 4.0, PI * WATER.density * h * h / 4.0);
    let pitch = |u: f64, q: f64| lift_share(&[u, 0.0, 0.0, 0.0, q, 0.0])[4];
    let yaw = |u: f64, r: f64| lift_share(&[u, 0.0, 0.0, 0.0, 0.0, r])[5];
    let m = pitch(0.2, 0.5);
    assert!((m + kz * l * l / 12.0 * 0.2 * 0.5).abs() < 1e-3 * m.abs(), "M {m}");
    assert!((pitch(0.4, 0.5) / m - 2.0).abs() < 1e-9);
    assert!((pitch(0.2, 1.0) / m - 2.0).abs() < 1e-9);
    assert!((pitch(-0.2, 0.5) / m - 1.0).abs() < 1e-9, "backwards the planform damps the same");
    assert_eq!(pitch(0.0, 0.5), 0.0);
    let n = yaw(0.2, 0.5);
    assert!((n + ky * l * l / 12.0 * 0.2 * 0.5).abs() < 1e-3 * n.abs(), "N {n}");
    assert!((yaw(0.4, 0.5) / n - 2.0).abs() < 1e-9 && (yaw(0.2, -1.0) / n + 2.0).abs() < 1e-9);
    assert_eq!(yaw(0.0, 0.5), 0.0);
    // Heave and sway forces: Z = −k_z|u|w, Y = −k_y|u|v.
    let f = lift_share(&[0.3, 0.02, -0.04, 0.0, 0.0, 0.0]);
    assert!((f[2] - kz * 0.3 * 0.04).abs() < 1e-3 * f[2].abs(), "Z {}", f[2]);
    assert!((f[1] + ky * 0.3 * 0.02).abs() < 1e-3 * f[1].abs(), "Y {}", f[1]);
}

#[test]
fn tether_force_is_the_cable_drag_closed_form() {
    let p = QuadrupedParams::default();
    let t = p.tether;
    let (rho, d, len) = (WATER.density, t.diameter, t.length);
    let (kn, kt) = (0.5 * rho * t.normal_drag * d * len, 0.5 * rho * t.tangential_drag * PI * d * len);
    let mut q = bare();
    q.tether.enabled = true;
    let on = RigidBody::new(&q, &WATER);
    let off = RigidBody::new(&bare(), &WATER);
    let l = p.body.length;
    // Level and pure sway: all normal, F_y = −k_n|v|v at the stern, yaw moment (−L/2)·F_y.
    let level = quat_from_euler([0.0; 3]);
    let f = on.tether_force(&level, &[0.0, 0.1, 0.0, 0.0, 0.0, 0.0]);
    assert!((f[1] + kn * 0.01).abs() < 1e-15 && (f[5] - (-0.5 * l) * f[1]).abs() < 1e-15, "{f:?}");
    // Pure surge: all tangential, F_x = −k_t u².
    let f = on.tether_force(&level, &[0.2, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert!((f[0] + kt * 0.04).abs() < 1e-15 && f[1..].iter().all(|v| v.abs() < 1e-15), "{f:?}");
    // A general attitude and velocity, by Fossen's R(Θ) and the vector algebra written out.
    let eta = [0.0, 0.0, 0.0, 0.1, -0.2, 0.4];
    let nu: Vec6 = [0.2, 0.05, -0.03, 0.1, -0.2, 0.3];
    let r = euler_rotation(&eta);
    let dir = [-r[0][0], -r[0][1], -r[0][2]];
    let at = [-0.5 * l, 0.0, 0.0];
    // v = ν₁ + ω × r_t with r_t = (x_t, 0, 0): ω × r_t = (0, r x_t, −q x_t).
    let v = [nu[0], nu[1] + nu[5] * at[0], nu[2] - nu[4] * at[0]];
    let vt: f64 = (0..3).map(|i| v[i] * dir[i]).sum();
    let vn: Vec<f64> = (0..3).map(|i| v[i] - vt * dir[i]).collect();
    let nn = vn.iter().map(|x| x * x).sum::<f64>().sqrt();
    let want: Vec<f64> = (0..3).map(|i| -kn * nn * vn[i] - kt * vt.abs() * vt * dir[i]).collect();
    // r_t × F with r_t on the x axis: (0, −x_t F_z, x_t F_y).
    let want_m = [0.0, -at[0] * want[2], at[0] * want[1]];
    let att = quat_from_euler([eta[3], eta[4], eta[5]]);
    let got = on.tether_force(&att, &nu);
    let share: Vec<f64> = {
        let (a, b) = (on.generalised_force(&DEEP, &att, &nu), off.generalised_force(&DEEP, &att, &nu));
        (0..6).map(|i| a[i] - b[i]).collect()
    };
    for i in 0..3 {
        assert!((got[i] - want[i]).abs() < 1e-14, "F[{i}] {got:?} vs {want:?}");
        assert!((got[3 + i] - want_m[i]).abs() < 1e-14, "M[{i}] {got:?} vs {want_m:?}");
    }
    for i in 0..6 {
        assert!((share[i] - got[i]).abs() < 1e-12, "the tether enters the dynamics: {share:?}");
    }
    assert!(got.iter().any(|v| v.abs() > 1e-4), "{got:?}");
    assert_eq!(off.tether_force(&att, &nu), [0.0; 6]);
}

#[test]
fn submerged_fraction_whole_none_and_half() {
    let p = QuadrupedParams::default();
    let body = RigidBody::new(&p, &WATER);
    let (l, h) = (p.body.length, p.body.height);
    let level = quat_from_euler([0.0; 3]);
    let s = body.submerged(-0.5, &level);
    assert_eq!((s.fraction, s.centroid), (1.0, [0.0; 3]));
    assert_eq!(body.submerged(0.5, &level).fraction, 0.0);
    // CB at the surface, level: the lower half, centroid h/4 below the CB.
    let s = body.submerged(0.0, &level);
    assert!((s.fraction - 0.5).abs() < 1e-15 && (s.centroid[2] + h / 4.0).abs() < 1e-15, "{s:?}");
    // A quarter out: three quarters in.
    assert!((body.submerged(-h / 4.0, &level).fraction - 0.75).abs() < 1e-12);
    // Pitched nose down by θ with the CB at the surface (the plane stays within the end faces):
    // half in, centroid forward by tanθ·L²/(6h) (the wedge's first moment).
    let theta: f64 = 0.1;
    let s = body.submerged(0.0, &quat_from_euler([0.0, theta, 0.0]));
    let want = theta.tan() * l * l / (6.0 * h);
    assert!((s.fraction - 0.5).abs() < 1e-12, "{s:?}");
    assert!((s.centroid[0] - want).abs() < 5e-3 * want, "{s:?} vs x {want}");
    // Without the model the body is always whole.
    let lid = RigidBody::new(&bare(), &WATER);
    assert_eq!(lid.submerged(0.0, &level).fraction, 1.0);
}

#[test]
fn a_breached_hull_is_righted_harder_and_a_submerged_one_exactly_as_before() {
    let p = QuadrupedParams::default();
    let (on, lid) = (RigidBody::new(&p, &WATER), RigidBody::new(&bare(), &WATER));
    for theta in [0.05, 0.1, -0.1] {
        let q = quat_from_euler([0.0, theta, 0.0]);
        // Fully submerged: the same numbers, bit for bit.
        assert_eq!(on.restoring_at(-0.5, &q), lid.restoring_at(-0.5, &q));
        assert_eq!(on.restoring_at(-0.5, &q), on.restoring(&q));
        // CB at the surface: the submerged half's buoyancy shifts to the low end and rights the
        // tilt (g₅ has the sign of θ, the moment on the body the opposite), more than the lid's
        // whole buoyancy at the CB does; and the body is heavy (half the buoyancy is gone).
        let (g, g_lid) = (on.restoring_at(0.0, &q), lid.restoring_at(0.0, &q));
        assert!(g[4] * theta > 0.0 && g[4].abs() > 2.0 * g_lid[4].abs(), "θ {theta}: {g:?} vs {g_lid:?}");
        assert!(g[2] > 0.4 * p.body.mass * WATER.gravity, "{g:?}");
    }
    // Released at rest half out of the water, the neutral body sinks until it is under.
    let mut s = BodyState { position: [2.0, 0.0, 0.0], ..BodyState::default() };
    let mut lowest = 0.0f64;
    for _ in 0..2000 {
        on.step(&mut s, &[0.0; 6], 0.005);
        lowest = lowest.min(s.position[2]);
    }
    assert!(lowest < -0.5 * p.body.height, "never fully submerged: lowest CB height {lowest}");
    let mut held = BodyState { position: [2.0, 0.0, 0.0], ..BodyState::default() };
    lid.step(&mut held, &[0.0; 6], 0.005);
    assert_eq!(held.position[2], 0.0, "the lid model keeps the whole buoyancy");
}

/// ½νᵀMν of a free tumbling body is kept with κ = 1 (and no damping, restoring or tether),
/// and is not with κ < 1: the reduced Munk moment does work.
#[test]
fn ideal_fluid_keeps_kinetic_energy_and_the_reduced_munk_moment_does_not() {
    let drift = |kappa: Option<f64>| {
        let mut p = bare();
        p.damping.linear = safeswim_sim::quadruped::params::Dof6::from_array([0.0; 6]);
        p.damping.quadratic = p.damping.linear;
        if let Some(k) = kappa {
            p.munk_moment.enabled = true;
            p.munk_moment.factor = k;
        }
        let body = RigidBody::new(&p, &Water { density: 1000.0, gravity: 0.0 });
        let mut s = BodyState { position: DEEP, nu: [0.1, -0.05, 0.02, 0.8, -0.5, 1.2], ..BodyState::default() };
        let e0 = body.kinetic_energy(&s.nu);
        let mut worst: f64 = 0.0;
        for _ in 0..2000 {
            body.step(&mut s, &[0.0; 6], 0.005);
            worst = worst.max((body.kinetic_energy(&s.nu) / e0 - 1.0).abs());
        }
        worst
    };
    assert!(drift(None) < 1e-8 && drift(Some(1.0)) < 1e-8);
    assert!(drift(Some(0.6)) > 1e-4, "{}", drift(Some(0.6)));
}

/// Whole trials with a thrust gait, state bits per step.
fn trial_bits(p: QuadrupedParams) -> Vec<Vec<u64>> {
    let limb = TowingTankParams::default();
    let g = SinusoidalGait::strong_thrust();
    let half = 0.5 / g.freq_hz;
    let set = |t: f64| {
        let (a, b) = (limb.limits.clamp(g.angles(t)), limb.limits.clamp(g.angles(t + half)));
        [a, b, b, a]
    };
    let mut q = Quadruped::new(&limb, p).unwrap();
    q.reset(1, set(0.0)).unwrap();
    let n = q.trial_steps();
    (1..=n)
        .map(|k| {
            let s = q.step(set(k as f64 / q.control_rate_hz())).unwrap().state;
            s.eta.iter().chain(&s.nu).map(|v| v.to_bits()).collect()
        })
        .collect()
}

/// The switches that must not change a submerged trial do not, bit for bit: κ = 1 with the
/// Munk reduction on, and the free-surface model while the body stays under. The default κ does
/// change it.
#[test]
fn neutral_switches_leave_a_submerged_trial_bit_identical() {
    let base = trial_bits(bare());
    let mut p = bare();
    p.munk_moment.enabled = true;
    p.munk_moment.factor = 1.0;
    assert_eq!(trial_bits(p), base);
    let mut p = bare();
    p.free_surface.enabled = true;
    assert_eq!(trial_bits(p), base);
    let mut p = bare();
    p.munk_moment.enabled = true;
    assert_ne!(trial_bits(p), base);
}
