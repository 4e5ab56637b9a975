//! The water's own motion in the quadruped's tank: a current that meanders in time and varies
//! with position.
//!
//! **Field.** In the tank frame (x along the tank, y across, z up) the water velocity at a point
//! p is
//!
//! ```text
//! V_c(p, t) = s(p) · (c(t) + [γ·y, 0, 0])
//! ```
//!
//! - `c(t)`, the free stream: surge, sway and heave each a first-order Gauss–Markov process about
//!   its mean (Fossen 2011, *Handbook of Marine Craft Hydrodynamics and Motion Control*, §8.3,
//!   `V̇_c + V_c/τ = w`), stepped exactly by [`crate::flow::GaussMarkov`] so that its variance and
//!   autocorrelation do not depend on the physics rate, and started from its stationary law;
//! - `γ`, a cross-tank shear of the surge current about the centreline (1/s), as behind a
//!   pump inlet that feeds one side of a flume harder than the other;
//! - `s(p) = f(d_wall) · f(d_floor)`, the side walls' and the floor's turbulent boundary layers
//!   as Prandtl's one-seventh-power law `f(d) = min(d/δ, 1)^{1/7}` (Schlichting & Gersten,
//!   *Boundary-Layer Theory*, 2017, §17.2), d the distance to the nearer side wall or to the
//!   floor and δ the layer's thickness. The free surface is free of shear. The tank is treated
//!   as a flume: the water enters through the start wall and leaves through the far one.
//!
//! **How the robot feels it** (see [`super::body::RigidBody::acceleration_in`]): the body's
//! added mass, damping, lift damping, Munk moment and tether act on the velocity relative to the
//! water `ν_r = ν − [Rᵀ V_c(x); 0]` (Fossen 2011 §10.3), each limb's strips on its hip's velocity
//! relative to the water at the hip, and the water's acceleration pushes the body through the
//! Froude–Krylov force `ρ∇·a` of the pressure gradient that drives it (Morison's inertia term),
//! so that a neutrally buoyant body left at rest in the water drifts with it.
//!
//! The process is stepped once per physics step and held over the step; its change between
//! steps is applied to the body as the impulse a uniform sudden change of the water's velocity
//! gives ([`super::body::RigidBody::follow_water`]). It draws from its own random stream
//! (seeded from the trial's seed), so switching it on leaves the start disturbance and the
//! process noise as they were, and switched off the simulator is bit for bit the still-water one.

use super::math::{Mat3, Vec3};
use super::params::TankParams;
use crate::flow::{self, FlowRng, GaussMarkov};
use crate::noise::GaussianSampler;
use crate::params::ParamsError;
use serde::{Deserialize, Serialize};

/// The `[current]` table of the quadruped's parameter file. Absent from a file, the water is
/// still.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TankCurrentParams {
    /// Switch.
    pub enabled: bool,
    /// Mean free-stream velocity, tank frame `[x, y, z]` (m/s).
    pub mean: [f64; 3],
    /// Stationary standard deviation of each free-stream component (m/s).
    pub sigma: [f64; 3],
    /// Correlation time τ of the three components (s).
    pub time_constant: f64,
    /// Cross-tank shear γ = ∂u/∂y of the surge current about the centreline (1/s).
    pub shear: f64,
    /// Thickness δ of the side walls' and the floor's boundary layers (m); 0: none.
    pub wall_layer: f64,
}

impl Default for TankCurrentParams {
    fn default() -> Self {
        TankCurrentParams {
            enabled: false,
            mean: [0.0; 3],
            sigma: [0.0; 3],
            time_constant: 10.0,
            shear: 0.0,
            wall_layer: 0.0,
        }
    }
}

impl TankCurrentParams {
    /// Checks every value against the tank it flows in.
    pub fn validate(&self, tank: &TankParams) -> Result<(), ParamsError> {
        let bad = |key: &str, reason: String| Err(ParamsError::Invalid { key: format!("current.{key}"), reason });
        if !self.mean.iter().all(|v| v.is_finite()) {
            return bad("mean", format!("must be finite, got {:?}", self.mean));
        }
        if !self.sigma.iter().all(|v| v.is_finite() && *v >= 0.0) {
            return bad("sigma", format!("must be ≥ 0 and finite, got {:?}", self.sigma));
        }
        if !(self.time_constant.is_finite() && self.time_constant > 0.0) {
            return bad("time_constant", format!("must be > 0, got {}", self.time_constant));
        }
        if !self.shear.is_finite() {
            return bad("shear", format!("must be finite, got {}", self.shear));
        }
        let max = (0.5 * tank.width).min(tank.depth);
        if !(self.wall_layer.is_finite() && (0.0..=max).contains(&self.wall_layer)) {
            return bad(
                "wall_layer",
                format!("must lie in [0, {max}] m (half the width, at most the depth), got {}", self.wall_layer),
            );
        }
        Ok(())
    }
}

/// Smallest wall distance, as a fraction of δ, at which the boundary layer's gradient is taken
/// (the 1/7 law's slope is infinite at the wall, which the body's box never reaches).
const WALL_FLOOR: f64 = 1e-6;

/// The tank's current over one trial.
#[derive(Debug, Clone)]
pub struct TankCurrent {
    p: TankCurrentParams,
    half_width: f64,
    depth: f64,
    free_stream: [GaussMarkov; 3],
    rng: FlowRng,
    gauss: GaussianSampler,
}

impl TankCurrent {
    /// The current of `p` (validated) in `tank`, stepped every `dt` seconds.
    pub fn new(p: &TankCurrentParams, tank: &TankParams, dt: f64) -> Self {
        TankCurrent {
            p: *p,
            half_width: 0.5 * tank.width,
            depth: tank.depth,
            free_stream: [0, 1, 2].map(|i| GaussMarkov::new(p.mean[i], p.sigma[i], p.time_constant, dt)),
            rng: flow::stream(0),
            gauss: GaussianSampler::new(),
        }
    }

    /// Whether the water moves at all.
    #[inline]
    pub fn enabled(&self) -> bool {
        self.p.enabled
    }

    /// Starts a trial: each component from its stationary distribution, drawn from the current's
    /// own stream for `seed`.
    pub fn reset(&mut self, seed: u64) {
        self.rng = flow::stream(seed);
        for c in &mut self.free_stream {
            c.reset(&mut self.rng, &self.gauss);
        }
    }

    /// Advances the free stream by one physics step; returns its change (m/s, tank frame).
    pub fn step(&mut self) -> Vec3 {
        let before = self.free_stream_now();
        for c in &mut self.free_stream {
            c.step(&mut self.rng, &self.gauss);
        }
        let after = self.free_stream_now();
        [after[0] - before[0], after[1] - before[1], after[2] - before[2]]
    }

    /// The free-stream velocity c(t) (m/s, tank frame).
    pub fn free_stream_now(&self) -> Vec3 {
        self.free_stream.map(|c| c.value())
    }

    /// The boundary layers' factor s(p) and its gradient ∇s at tank point `p`.
    pub fn profile(&self, p: &Vec3) -> (f64, Vec3) {
        let delta = self.p.wall_layer;
        if delta == 0.0 {
            return (1.0, [0.0; 3]);
        }
        // f(d) = min(d/δ, 1)^{1/7} and f'(d) = f(d) / (7d) inside the layer.
        let layer = |d: f64| {
            let r = d / delta;
            if r >= 1.0 {
                (1.0, 0.0)
            } else if r <= 0.0 {
                (0.0, 0.0)
            } else {
                let f = r.powf(1.0 / 7.0);
                (f, f / (7.0 * r.max(WALL_FLOOR) * delta))
            }
        };
        let (fy, dfy) = layer(self.half_width - p[1].abs());
        let (fz, dfz) = layer(p[2] + self.depth);
        // d_wall = W/2 − |y| falls as |y| grows.
        (fy * fz, [0.0, -p[1].signum() * dfy * fz, fy * dfz])
    }

    /// The shear-tilted free stream `c(t) + [γy, 0, 0]` at tank point `p`, before the walls.
    #[inline]
    fn stream_at(&self, p: &Vec3) -> Vec3 {
        let c = self.free_stream_now();
        [c[0] + self.p.shear * p[1], c[1], c[2]]
    }

    /// The water velocity V_c at tank point `p` (m/s, tank frame).
    pub fn velocity(&self, p: &Vec3) -> Vec3 {
        let (s, _) = self.profile(p);
        self.stream_at(p).map(|w| s * w)
    }

    /// The change of the water velocity at `p` when the free stream changes by `dc`.
    pub fn velocity_change(&self, p: &Vec3, dc: &Vec3) -> Vec3 {
        let (s, _) = self.profile(p);
        [s * dc[0], s * dc[1], s * dc[2]]
    }

    /// The water velocity V_c at tank point `p` (m/s) and its gradient `G_ij = ∂V_i/∂x_j`
    /// (1/s), from one evaluation of the boundary layers.
    pub fn velocity_and_gradient(&self, p: &Vec3) -> (Vec3, Mat3) {
        let (s, ds) = self.profile(p);
        let w = self.stream_at(p);
        let mut g = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                g[i][j] = ds[j] * w[i];
            }
        }
        g[0][1] += s * self.p.shear;
        (w.map(|x| s * x), g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::QuadrupedParams;

    fn field(p: TankCurrentParams) -> TankCurrent {
        let tank = QuadrupedParams::default().tank;
        p.validate(&tank).unwrap();
        let mut c = TankCurrent::new(&p, &tank, 1e-3);
        c.reset(4);
        c
    }

    fn steady(mean: [f64; 3], shear: f64, wall_layer: f64) -> TankCurrentParams {
        TankCurrentParams { enabled: true, mean, sigma: [0.0; 3], time_constant: 5.0, shear, wall_layer }
    }

    #[test]
    fn boundary_layers_follow_the_seventh_power_law() {
        let c = field(steady([0.05, 0.0, 0.0], 0.0, 0.2));
        // Tank 1.5 m wide and 1.0 m deep: the centre of the tank is outside both layers.
        assert_eq!(c.velocity(&[1.0, 0.0, -0.5]), [0.05, 0.0, 0.0]);
        // Half the layer's thickness from a side wall: 2^{-1/7} of the free stream.
        let near_wall = c.velocity(&[1.0, 0.75 - 0.1, -0.5]);
        assert!((near_wall[0] - 0.05 * 0.5f64.powf(1.0 / 7.0)).abs() < 1e-15);
        // A quarter of it from the floor and the wall at once: the two factors multiply.
        let corner = c.velocity(&[1.0, -0.75 + 0.05, -1.0 + 0.05]);
        assert!((corner[0] - 0.05 * 0.25f64.powf(2.0 / 7.0)).abs() < 1e-15);
        // The free surface is shear-free: just below it the free stream is whole.
        assert_eq!(c.velocity(&[1.0, 0.0, -1e-3])[0], 0.05);
    }

    #[test]
    fn the_gradient_is_the_derivative_of_the_velocity() {
        let c = field(steady([0.04, -0.01, 0.005], 0.03, 0.25));
        let h = 1e-6;
        for p in [[1.0, 0.6, -0.9], [2.0, -0.55, -0.85], [0.5, 0.2, -0.4], [3.0, -0.7, -0.3]] {
            let (v, g) = c.velocity_and_gradient(&p);
            assert_eq!(v, c.velocity(&p));
            for j in 0..3 {
                let (mut a, mut b) = (p, p);
                a[j] += h;
                b[j] -= h;
                let (va, vb) = (c.velocity(&a), c.velocity(&b));
                for i in 0..3 {
                    let fd = (va[i] - vb[i]) / (2.0 * h);
                    assert!(
                        (g[i][j] - fd).abs() < 1e-6 * (1.0 + fd.abs()),
                        "G[{i}][{j}] at {p:?}: {} vs {fd}",
                        g[i][j]
                    );
                }
            }
        }
    }

    #[test]
    fn shear_tilts_the_surge_profile_across_the_tank() {
        let c = field(steady([0.05, 0.0, 0.0], 0.02, 0.0));
        assert!((c.velocity(&[1.0, 0.5, -0.5])[0] - (0.05 + 0.01)).abs() < 1e-15);
        assert!((c.velocity(&[1.0, -0.5, -0.5])[0] - (0.05 - 0.01)).abs() < 1e-15);
    }

    #[test]
    fn the_free_stream_meanders_about_its_mean_with_the_stated_spread() {
        let p = TankCurrentParams {
            enabled: true,
            mean: [0.05, 0.0, 0.01],
            sigma: [0.01, 0.02, 0.005],
            time_constant: 0.5,
            shear: 0.0,
            wall_layer: 0.0,
        };
        let mut c = field(p);
        let n = 2_000_000;
        let (mut sum, mut sq) = ([0.0; 3], [0.0; 3]);
        let mut walked = [0.0; 3];
        let start = c.free_stream_now();
        for _ in 0..n {
            let d = c.step();
            let v = c.free_stream_now();
            for i in 0..3 {
                walked[i] += d[i];
                sum[i] += v[i];
                sq[i] += v[i] * v[i];
            }
        }
        let end = c.free_stream_now();
        for i in 0..3 {
            let mean = sum[i] / n as f64;
            let sd = (sq[i] / n as f64 - mean * mean).sqrt();
            assert!((mean - p.mean[i]).abs() < 0.1 * p.sigma[i], "component {i}: mean {mean}");
            assert!((sd / p.sigma[i] - 1.0).abs() < 0.08, "component {i}: sd {sd}");
            // The changes step() returns add up to the change of the free stream.
            assert!((start[i] + walked[i] - end[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn bad_values_are_refused_by_key() {
        let tank = QuadrupedParams::default().tank;
        let key = |p: TankCurrentParams| match p.validate(&tank) {
            Err(ParamsError::Invalid { key, .. }) => key,
            other => panic!("expected a refusal, got {other:?}"),
        };
        let ok = steady([0.05, 0.0, 0.0], 0.0, 0.1);
        assert!(ok.validate(&tank).is_ok());
        assert_eq!(key(TankCurrentParams { sigma: [0.0, -0.1, 0.0], ..ok }), "current.sigma");
        assert_eq!(key(TankCurrentParams { wall_layer: 0.8, ..ok }), "current.wall_layer");
        assert_eq!(key(TankCurrentParams { time_constant: 0.0, ..ok }), "current.time_constant");
        assert_eq!(key(TankCurrentParams { mean: [f64::NAN, 0.0, 0.0], ..ok }), "current.mean");
    }
}
