//! Flat-plate force coefficients and the strip force: acceptance tests of the paddle's
//! quasi-steady hydrodynamics against closed forms. Broadside the normal force must be
//! `½ρC_N A U²`, edgewise a frictionless thin plate must feel nothing, the force must scale
//! with ρ and U², oppose the plate's motion and flip with the flow. The Wang–Birch–Dickinson
//! fit must come back unchanged when the normal/tangential split is rotated back to lift and
//! drag. A sign slip in the resolution, a missing `sign(w·n)` or a |w| instead of |w|² fails
//! one of these.

use std::f64::consts::{FRAC_PI_2, PI};

use approx::assert_relative_eq;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safeswim_sim::hydro::coefficients::{strip_force, ForceCoefficients, StripForce};

const RHO: f64 = 1000.0;
/// One web strip's worth of area: 80 mm × 50 mm web, the whole web as one strip (m²).
const AREA: f64 = 0.004;
/// Carriage speed (m/s).
const TOW: f64 = 0.15;

fn models() -> [ForceCoefficients; 3] {
    [
        ForceCoefficients::WBD_2004,
        ForceCoefficients::HOERNER_2D_PLATE,
        ForceCoefficients::FlatPlate { normal_max: 1.2, friction: 0.0 },
    ]
}

/// Broadside coefficient of each model, from its definition.
fn broadside_cn(m: &ForceCoefficients) -> f64 {
    match *m {
        // C_L(90°) = 0, C_D(90°) = 1.4 − cos π = 2.4.
        ForceCoefficients::WangBirchDickinson { .. } => 2.4,
        ForceCoefficients::FlatPlate { normal_max, .. } => normal_max,
    }
}

/// Plate axes with the tangent at `angle` from +x and the normal 90° to its left.
fn axes(angle: f64) -> ([f64; 2], [f64; 2]) {
    let (s, c) = angle.sin_cos();
    ([c, s], [-s, c])
}

fn scale(v: [f64; 2], k: f64) -> [f64; 2] {
    [v[0] * k, v[1] * k]
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

#[test]
fn acceptance_broadside_normal_force_is_half_rho_cn_area_u_squared() {
    for m in models() {
        for plate in [0.0, 0.3, FRAC_PI_2, 2.0, -1.1] {
            let (t, n) = axes(plate);
            for w in [scale(n, TOW), scale(n, -TOW), scale(n, 0.7)] {
                let u2 = dot(w, w);
                let f = strip_force(&m, RHO, AREA, w, t, n);
                let want = 0.5 * RHO * broadside_cn(&m) * AREA * u2 * dot(w, n).signum();
                assert_relative_eq!(f.normal, want, max_relative = 1e-12);
                assert!(f.tangential.abs() < 1e-15 * f.normal.abs());
            }
        }
    }
    // The simulator's reference figure: a still broadside web at tow speed, ½ρC_D U²A ≈ 0.108 N.
    let (t, n) = axes(0.0);
    let f = strip_force(&ForceCoefficients::WBD_2004, RHO, AREA, scale(n, TOW), t, n);
    assert_relative_eq!(f.normal, 0.108, max_relative = 1e-12);
}

#[test]
fn acceptance_edgewise_flow_gives_no_normal_force_and_a_frictionless_plate_feels_nothing() {
    // Rotated axes leave w·n at round-off (~1e-17 of |w|), hence a tolerance relative to the
    // dynamic pressure force instead of exact zeros, which hold for the axis-aligned plate.
    for m in models() {
        for plate in [0.0, 0.7, -2.5] {
            let (t, n) = axes(plate);
            for u in [TOW, -2.0] {
                let q = 0.5 * RHO * AREA * u * u;
                let f = strip_force(&m, RHO, AREA, scale(t, u), t, n);
                assert!(f.normal.abs() <= 1e-15 * q, "{m:?}: {f:?}");
            }
        }
        let f = strip_force(&m, RHO, AREA, [TOW, 0.0], [1.0, 0.0], [0.0, 1.0]);
        assert_eq!(f.normal, 0.0);
    }
    let thin = ForceCoefficients::FlatPlate { normal_max: 1.98, friction: 0.0 };
    for plate in [0.0, 0.4, 3.0] {
        let (t, n) = axes(plate);
        let f = strip_force(&thin, RHO, AREA, scale(t, TOW), t, n);
        assert!(f.normal.abs() <= 1e-15 * RHO * AREA * TOW * TOW);
        assert_eq!(f.tangential, 0.0);
    }
    assert_eq!(strip_force(&thin, RHO, AREA, [-TOW, 0.0], [1.0, 0.0], [0.0, 1.0]), StripForce::ZERO);
    // The WBD fit keeps its edgewise drag C_D(0) = 0.4 as tangential force.
    let (t, n) = axes(0.4);
    let f = strip_force(&ForceCoefficients::WBD_2004, RHO, AREA, scale(t, TOW), t, n);
    assert_relative_eq!(f.tangential, 0.5 * RHO * 0.4 * AREA * TOW * TOW, max_relative = 1e-12);
}

#[test]
fn acceptance_force_is_proportional_to_density() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for m in models() {
        for _ in 0..200 {
            let (t, n) = axes(rng.random_range(-PI..PI));
            let w = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
            let f1 = strip_force(&m, RHO, AREA, w, t, n);
            let f2 = strip_force(&m, 2.0 * RHO, AREA, w, t, n);
            assert_relative_eq!(f2.normal, 2.0 * f1.normal, max_relative = 1e-14);
            assert_relative_eq!(f2.tangential, 2.0 * f1.tangential, max_relative = 1e-14);
        }
    }
}

#[test]
fn acceptance_force_is_proportional_to_speed_squared() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for m in models() {
        for _ in 0..200 {
            let (t, n) = axes(rng.random_range(-PI..PI));
            let w = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
            let f1 = strip_force(&m, RHO, AREA, w, t, n);
            let f2 = strip_force(&m, RHO, AREA, scale(w, 2.0), t, n);
            assert_relative_eq!(f2.normal, 4.0 * f1.normal, max_relative = 1e-14);
            assert_relative_eq!(f2.tangential, 4.0 * f1.tangential, max_relative = 1e-14);
        }
    }
}

#[test]
fn acceptance_force_follows_the_normal_flow_and_opposes_the_plates_motion() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for m in models() {
        for _ in 0..500 {
            let (t, n) = axes(rng.random_range(-PI..PI));
            // Plate moving at v through still water: the water moves at w = −v relative to it.
            let v = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
            let w = scale(v, -1.0);
            let f = strip_force(&m, RHO, AREA, w, t, n);
            let fv = f.vector(t, n);
            // The normal (pressure) force points with the flow's normal component ...
            assert!(f.normal * dot(w, n) >= 0.0);
            assert!(f.tangential * dot(w, t) >= 0.0);
            // ... so the force does negative work on the plate: drag opposes the motion.
            assert!(dot(fv, v) <= 0.0, "{m:?}: F·v = {}", dot(fv, v));
        }
    }
}

#[test]
fn acceptance_force_is_odd_in_the_relative_flow() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for m in models() {
        for _ in 0..200 {
            let (t, n) = axes(rng.random_range(-PI..PI));
            let w = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
            let f = strip_force(&m, RHO, AREA, w, t, n);
            let g = strip_force(&m, RHO, AREA, scale(w, -1.0), t, n);
            assert_eq!(g.normal, -f.normal);
            assert_eq!(g.tangential, -f.tangential);
            // Flipping the plate axes changes nothing physical.
            let h = strip_force(&m, RHO, AREA, w, scale(t, -1.0), scale(n, -1.0));
            assert_eq!(h.vector(scale(t, -1.0), scale(n, -1.0)), f.vector(t, n));
        }
    }
}

#[test]
fn zero_relative_flow_gives_zero_force_without_nan() {
    let (t, n) = axes(0.3);
    for m in models() {
        assert_eq!(strip_force(&m, RHO, AREA, [0.0, 0.0], t, n), StripForce::ZERO);
    }
}

#[test]
fn wbd_resolution_returns_the_published_lift_and_drag_fits() {
    for i in 0..=900 {
        let a = (i as f64 / 10.0).to_radians();
        let (s, c) = a.sin_cos();
        let (cn, ct) = ForceCoefficients::WBD_2004.coefficients(s, c);
        assert_relative_eq!(cn * c - ct * s, 1.2 * (2.0 * a).sin(), epsilon = 1e-14);
        assert_relative_eq!(cn * s + ct * c, 1.4 - (2.0 * a).cos(), epsilon = 1e-14);
    }
    // Broadside and edgewise values.
    assert_eq!(ForceCoefficients::WBD_2004.coefficients(1.0, 0.0), (2.4, 0.0));
    let (cn0, ct0) = ForceCoefficients::WBD_2004.coefficients(0.0, 1.0);
    assert_eq!(cn0, 0.0);
    assert_relative_eq!(ct0, 0.4, epsilon = 1e-15);
}

#[test]
fn wbd_strip_force_equals_lift_perpendicular_plus_drag_along_the_flow() {
    // Independent assembly: drag along ŵ, lift perpendicular to ŵ on the side of the
    // plate normal that faces the flow, with the published C_L, C_D at α from trigonometry.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..500 {
        let (t, n) = axes(rng.random_range(-PI..PI));
        let w = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        let u = dot(w, w).sqrt();
        let w_hat = scale(w, 1.0 / u);
        let alpha = (dot(w, n).abs() / u).asin();
        let (c_l, c_d) = (1.2 * (2.0 * alpha).sin(), 1.4 - (2.0 * alpha).cos());
        let n_side = scale(n, dot(w, n).signum());
        let along = dot(n_side, w_hat);
        let l = [n_side[0] - along * w_hat[0], n_side[1] - along * w_hat[1]];
        let l_norm = dot(l, l).sqrt();
        let l_hat = if l_norm > 0.0 { scale(l, 1.0 / l_norm) } else { [0.0, 0.0] };
        let q = 0.5 * RHO * AREA * u * u;
        let want = [q * (c_d * w_hat[0] + c_l * l_hat[0]), q * (c_d * w_hat[1] + c_l * l_hat[1])];
        let got = strip_force(&ForceCoefficients::WBD_2004, RHO, AREA, w, t, n).vector(t, n);
        assert_relative_eq!(got[0], want[0], epsilon = 1e-12 * q.max(1e-3));
        assert_relative_eq!(got[1], want[1], epsilon = 1e-12 * q.max(1e-3));
    }
}
