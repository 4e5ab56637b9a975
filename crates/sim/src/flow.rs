//! Flow disturbances: water that is not still.
//!
//! Every term is named, switchable and seeded, in the `[flow]` table of the parameter file. The
//! water velocity at the hip axis, `u_w = (u, w)` in the limb plane (x along the tow, z up), is
//! the sum of the switched-on terms, and the limb's mount moves relative to the water with
//! `V_rel = (U + δU(t) − u, −w)`, which is what every strip's relative velocity starts from
//! ([`crate::paddle::LimbFlow::base`]): thrust, lift, the Wagner lag's time scale and the
//! cycle detector all feel it. The terms:
//!
//! - **ambient current** ([`CurrentParams`]), surge and heave each a first-order Gauss–Markov
//!   process (Fossen 2011, *Handbook of Marine Craft Hydrodynamics and Motion Control*, §8.3:
//!   `V̇_c + V_c/τ = w`) about a mean, with stationary standard deviation σ;
//! - **carriage speed fluctuation** ([`CarriageFluctuation`]): the tow speed's deviation δU as
//!   the same process about 0;
//! - **turbulence** ([`TurbulenceParams`]) with the Dryden spectra (MIL-F-8785C form) for a
//!   mean flow speed `Ū`, intensity `I` and length scale `L`, `T = L/Ū`, `σ = I·Ū`:
//!   `Φ_u(ω) = σ² (2T/π) / (1 + T²ω²)` (longitudinal, a first-order process of time constant T)
//!   and `Φ_w(ω) = σ² (T/π) (1 + 3T²ω²) / (1 + T²ω²)²` (vertical, the shaping filter
//!   `(1 + √3 T s)/(1 + T s)²`), whose autocorrelations are `σ² e^{−τ/T}` and
//!   `σ² e^{−τ/T} (1 − τ/2T)`;
//! - **periodic wake** ([`WakeParams`]) of an upstream cylinder of diameter D: vortices shed at
//!   the Strouhal frequency `f = St·Ū/D` (St ≈ 0.2 for a circular cylinder at 10³ < Re < 10⁵)
//!   sway the flow transversally, `w = a·Ū sin(2π f t + φ₀)` with a random phase φ₀ per
//!   episode, and the wake's velocity deficit `u = d·Ū` moves with the cylinder.
//!
//! **Exact discretisation.** Each stochastic term is stepped with its exact transition over the
//! physics step Δt, `x_{k+1} = Φ x_k + L z_k` with `Φ = e^{AΔt}` and `L Lᵀ = P − Φ P Φᵀ` (P the
//! stationary covariance), and started from its stationary distribution, so its variance and
//! autocorrelation are the continuous process's at any physics rate — not, as with the
//! `x += −x/τ·dt + σ·w` update of common marine simulators, a function of the step.
//!
//! Disturbances draw from their own random stream, seeded from the episode's seed, so switching
//! one on leaves the sensor's noise unchanged, and a term with zero intensity leaves the
//! simulator bit for bit as it was.

use crate::noise::GaussianSampler;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// The ambient current: the water's own velocity, each of surge and heave a Gauss–Markov process.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurrentParams {
    /// Switch.
    pub enabled: bool,
    /// Mean water velocity (m/s), (surge along +x, heave along +z).
    pub mean: [f64; 2],
    /// Stationary standard deviation of each component (m/s).
    pub sigma: [f64; 2],
    /// Correlation time τ of both components (s).
    pub time_constant: f64,
}

/// The towing carriage's speed fluctuation δU, a Gauss–Markov process about 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CarriageFluctuation {
    /// Switch.
    pub enabled: bool,
    /// Stationary standard deviation of the tow speed (m/s).
    pub sigma: f64,
    /// Correlation time (s).
    pub time_constant: f64,
}

/// Dryden turbulence on the mean flow past the limb.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurbulenceParams {
    /// Switch.
    pub enabled: bool,
    /// Turbulence intensity I = σ/Ū of both components (dimensionless).
    pub intensity: f64,
    /// Integral length scale L (m).
    pub length_scale: f64,
}

/// The periodic wake of an upstream cylinder.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WakeParams {
    /// Switch.
    pub enabled: bool,
    /// Cylinder diameter D (m).
    pub cylinder_diameter: f64,
    /// Strouhal number St of the shedding.
    pub strouhal: f64,
    /// Transverse velocity amplitude as a fraction a of the mean flow speed.
    pub amplitude: f64,
    /// Streamwise velocity deficit as a fraction d of the mean flow speed.
    pub deficit: f64,
}

/// Every flow disturbance. Absent from a parameter file, the water is still (all off).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowParams {
    /// Ambient current.
    pub current: CurrentParams,
    /// Tow speed fluctuation.
    pub carriage: CarriageFluctuation,
    /// Turbulence.
    pub turbulence: TurbulenceParams,
    /// Cylinder wake.
    pub wake: WakeParams,
}

impl Default for FlowParams {
    fn default() -> Self {
        FlowParams {
            current: CurrentParams { enabled: false, mean: [0.0; 2], sigma: [0.0; 2], time_constant: 10.0 },
            carriage: CarriageFluctuation { enabled: false, sigma: 0.0, time_constant: 1.0 },
            turbulence: TurbulenceParams { enabled: false, intensity: 0.0, length_scale: 0.1 },
            wake: WakeParams { enabled: false, cylinder_diameter: 0.05, strouhal: 0.2, amplitude: 0.0, deficit: 0.0 },
        }
    }
}

/// Why a `[flow]` table was refused: the dotted key under `flow` and the reason.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("flow.{key}: {reason}")]
pub struct FlowError {
    /// Key under `flow`.
    pub key: String,
    /// Why.
    pub reason: String,
}

fn check(ok: bool, key: &str, reason: &str) -> Result<(), FlowError> {
    if ok {
        Ok(())
    } else {
        Err(FlowError { key: key.into(), reason: reason.into() })
    }
}

impl FlowParams {
    /// Checks every value; `tow_speed` is the carriage's mean speed (m/s).
    pub fn validate(&self, tow_speed: f64) -> Result<(), FlowError> {
        let c = &self.current;
        check(c.mean.iter().all(|v| v.is_finite()), "current.mean", "must be finite")?;
        check(c.sigma.iter().all(|v| v.is_finite() && *v >= 0.0), "current.sigma", "must be ≥ 0 and finite")?;
        check(c.time_constant.is_finite() && c.time_constant > 0.0, "current.time_constant", "must be > 0")?;
        let k = &self.carriage;
        check(k.sigma.is_finite() && k.sigma >= 0.0, "carriage.sigma", "must be ≥ 0 and finite")?;
        check(k.time_constant.is_finite() && k.time_constant > 0.0, "carriage.time_constant", "must be > 0")?;
        let t = &self.turbulence;
        check(t.intensity.is_finite() && t.intensity >= 0.0, "turbulence.intensity", "must be ≥ 0 and finite")?;
        check(t.length_scale.is_finite() && t.length_scale > 0.0, "turbulence.length_scale", "must be > 0")?;
        let w = &self.wake;
        check(w.cylinder_diameter.is_finite() && w.cylinder_diameter > 0.0, "wake.cylinder_diameter", "must be > 0")?;
        check(w.strouhal.is_finite() && w.strouhal > 0.0, "wake.strouhal", "must be > 0")?;
        check(w.amplitude.is_finite() && w.amplitude >= 0.0, "wake.amplitude", "must be ≥ 0 and finite")?;
        check(w.deficit.is_finite() && (0.0..1.0).contains(&w.deficit), "wake.deficit", "must be in [0, 1)")?;
        if (t.enabled || w.enabled) && self.mean_speed(tow_speed) <= 0.0 {
            return Err(FlowError {
                key: if t.enabled { "turbulence" } else { "wake" }.into(),
                reason: "needs a mean flow past the limb (tow speed or current)".into(),
            });
        }
        Ok(())
    }

    /// Whether any term is switched on.
    pub fn any(&self) -> bool {
        self.current.enabled || self.carriage.enabled || self.turbulence.enabled || self.wake.enabled
    }

    /// The mean flow speed past the limb, Ū = |(U − ū, −w̄)| (m/s), with the mean current when on.
    pub fn mean_speed(&self, tow_speed: f64) -> f64 {
        let m = if self.current.enabled { self.current.mean } else { [0.0; 2] };
        (tow_speed - m[0]).hypot(m[1])
    }
}

/// A first-order Gauss–Markov (Ornstein–Uhlenbeck) process with mean μ, stationary standard
/// deviation σ and correlation time τ, stepped exactly:
/// `x_{k+1} = μ + (x_k − μ) e^{−Δt/τ} + σ √(1 − e^{−2Δt/τ}) z_k`, `z_k ~ N(0, 1)`, so that
/// `Var x = σ²` and `Corr(x_t, x_{t+s}) = e^{−s/τ}` at any Δt.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussMarkov {
    mean: f64,
    sigma: f64,
    decay: f64,
    kick: f64,
    x: f64,
}

impl GaussMarkov {
    /// The process for steps of `dt` (s).
    pub fn new(mean: f64, sigma: f64, tau: f64, dt: f64) -> Self {
        let decay = (-dt / tau).exp();
        GaussMarkov { mean, sigma, decay, kick: sigma * (1.0 - decay * decay).sqrt(), x: mean }
    }

    /// Starts from the stationary distribution.
    pub fn reset<R: Rng + ?Sized>(&mut self, rng: &mut R, gauss: &GaussianSampler) {
        self.x = self.mean + self.sigma * gauss.sample(rng);
    }

    /// One step; returns the new value.
    #[inline]
    pub fn step<R: Rng + ?Sized>(&mut self, rng: &mut R, gauss: &GaussianSampler) -> f64 {
        self.x = self.mean + (self.x - self.mean) * self.decay + self.kick * gauss.sample(rng);
        self.x
    }

    /// The current value.
    pub fn value(&self) -> f64 {
        self.x
    }
}

/// The Dryden vertical component: the shaping filter `(1 + √3 T s)/(1 + T s)²` on white noise,
/// scaled to variance σ², in the state `x = (y, ẏ)` of `(T²s² + 2Ts + 1) y = η`, output
/// `w = y + √3 T ẏ`, stepped exactly (`Φ = e^{AΔt}`, `LLᵀ = P − ΦPΦᵀ`, P = σ² diag(¼, 1/4T²)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrydenVertical {
    phi: [[f64; 2]; 2],
    /// Lower-triangular factor of the step's noise covariance.
    l: [[f64; 2]; 2],
    /// Stationary standard deviations of the two states.
    p_sd: [f64; 2],
    c: [f64; 2],
    x: [f64; 2],
}

impl DrydenVertical {
    /// The filter for standard deviation `sigma`, time scale `t = L/Ū` and steps of `dt`.
    pub fn new(sigma: f64, t: f64, dt: f64) -> Self {
        let e = (-dt / t).exp();
        let r = dt / t;
        // e^{AΔt} for the double pole at −1/T.
        let phi = [[e * (1.0 + r), e * dt], [-e * dt / (t * t), e * (1.0 - r)]];
        let p = [sigma * sigma / 4.0, sigma * sigma / (4.0 * t * t)];
        // Q = P − Φ P Φᵀ (P diagonal).
        let q11 = p[0] - (phi[0][0].powi(2) * p[0] + phi[0][1].powi(2) * p[1]);
        let q12 = -(phi[0][0] * phi[1][0] * p[0] + phi[0][1] * phi[1][1] * p[1]);
        let q22 = p[1] - (phi[1][0].powi(2) * p[0] + phi[1][1].powi(2) * p[1]);
        let l11 = q11.max(0.0).sqrt();
        let l21 = if l11 > 0.0 { q12 / l11 } else { 0.0 };
        let l22 = (q22 - l21 * l21).max(0.0).sqrt();
        DrydenVertical {
            phi,
            l: [[l11, 0.0], [l21, l22]],
            p_sd: [p[0].sqrt(), p[1].sqrt()],
            c: [1.0, 3f64.sqrt() * t],
            x: [0.0; 2],
        }
    }

    /// Starts from the stationary distribution (the states are uncorrelated there).
    pub fn reset<R: Rng + ?Sized>(&mut self, rng: &mut R, gauss: &GaussianSampler) {
        self.x = [self.p_sd[0] * gauss.sample(rng), self.p_sd[1] * gauss.sample(rng)];
    }

    /// One step; returns the new vertical velocity.
    #[inline]
    pub fn step<R: Rng + ?Sized>(&mut self, rng: &mut R, gauss: &GaussianSampler) -> f64 {
        let (z1, z2) = (gauss.sample(rng), gauss.sample(rng));
        let [x1, x2] = self.x;
        self.x = [
            self.phi[0][0] * x1 + self.phi[0][1] * x2 + self.l[0][0] * z1,
            self.phi[1][0] * x1 + self.phi[1][1] * x2 + self.l[1][0] * z1 + self.l[1][1] * z2,
        ];
        self.value()
    }

    /// The current output.
    pub fn value(&self) -> f64 {
        self.c[0] * self.x[0] + self.c[1] * self.x[1]
    }
}

/// The random stream of the disturbances, separate from the sensor's.
pub type FlowRng = rand_pcg::Pcg64Mcg;

/// Offset that separates the disturbances' stream from the sensor's for the same episode seed.
const STREAM: u64 = 0xF10E_D157_0000_0001;

/// The disturbances' random stream for an episode's `seed`: apart from the stream the same
/// seed gives the sensor (or the quadruped's start disturbance), so switching a flow term on
/// reshuffles nothing else.
pub fn stream(seed: u64) -> FlowRng {
    FlowRng::seed_from_u64(seed ^ STREAM)
}

/// The disturbances of one episode, stepped once per physics step.
#[derive(Debug, Clone)]
pub struct FlowField {
    p: FlowParams,
    tow: f64,
    mean_speed: f64,
    dt: f64,
    rng: FlowRng,
    gauss: GaussianSampler,
    current: [GaussMarkov; 2],
    carriage: GaussMarkov,
    turb_u: GaussMarkov,
    turb_w: DrydenVertical,
    wake_phase: f64,
    time: f64,
}

impl FlowField {
    /// The field for `p` (validated against `tow_speed`), stepped every `dt` seconds.
    pub fn new(p: &FlowParams, tow_speed: f64, dt: f64) -> Self {
        let c = &p.current;
        let mean_speed = p.mean_speed(tow_speed);
        let turb_sigma = p.turbulence.intensity * mean_speed;
        let turb_t = if mean_speed > 0.0 { p.turbulence.length_scale / mean_speed } else { 1.0 };
        FlowField {
            p: *p,
            tow: tow_speed,
            mean_speed,
            dt,
            rng: stream(0),
            gauss: GaussianSampler::new(),
            current: [
                GaussMarkov::new(c.mean[0], c.sigma[0], c.time_constant, dt),
                GaussMarkov::new(c.mean[1], c.sigma[1], c.time_constant, dt),
            ],
            carriage: GaussMarkov::new(0.0, p.carriage.sigma, p.carriage.time_constant, dt),
            turb_u: GaussMarkov::new(0.0, turb_sigma, turb_t, dt),
            turb_w: DrydenVertical::new(turb_sigma, turb_t, dt),
            wake_phase: 0.0,
            time: 0.0,
        }
    }

    /// Whether any term is switched on.
    pub fn any(&self) -> bool {
        self.p.any()
    }

    /// Starts an episode: every process from its stationary distribution, the wake at a random
    /// phase, all drawn from the disturbances' own stream for `seed`.
    pub fn reset(&mut self, seed: u64) {
        self.rng = stream(seed);
        self.time = 0.0;
        let (rng, g) = (&mut self.rng, &self.gauss);
        for c in &mut self.current {
            c.reset(rng, g);
        }
        self.carriage.reset(rng, g);
        self.turb_u.reset(rng, g);
        self.turb_w.reset(rng, g);
        self.wake_phase = TAU * rng.random::<f64>();
    }

    /// Advances every switched-on term by one step.
    #[inline]
    pub fn step(&mut self) {
        if !self.any() {
            return;
        }
        self.time += self.dt;
        let (rng, g) = (&mut self.rng, &self.gauss);
        if self.p.current.enabled {
            for c in &mut self.current {
                c.step(rng, g);
            }
        }
        if self.p.carriage.enabled {
            self.carriage.step(rng, g);
        }
        if self.p.turbulence.enabled {
            self.turb_u.step(rng, g);
            self.turb_w.step(rng, g);
        }
    }

    /// The water velocity at the limb (m/s), (surge, heave), and the tow speed now.
    pub fn water(&self) -> ([f64; 2], f64) {
        let p = &self.p;
        let mut u = [0.0, 0.0];
        if p.current.enabled {
            u = [self.current[0].value(), self.current[1].value()];
        }
        if p.turbulence.enabled {
            u[0] += self.turb_u.value();
            u[1] += self.turb_w.value();
        }
        if p.wake.enabled {
            let f = p.wake.strouhal * self.mean_speed / p.wake.cylinder_diameter;
            u[0] += p.wake.deficit * self.mean_speed;
            u[1] += p.wake.amplitude * self.mean_speed * (TAU * f * self.time + self.wake_phase).sin();
        }
        let tow = if p.carriage.enabled { self.tow + self.carriage.value() } else { self.tow };
        (u, tow)
    }

    /// Velocity of the hip axis relative to the water (m/s), limb plane: `(U + δU − u, −w)`.
    #[inline]
    pub fn mount_velocity(&self) -> [f64; 2] {
        if !self.any() {
            return [self.tow, 0.0];
        }
        let (u, tow) = self.water();
        // `+ 0.0` turns a −0.0 into +0.0, so that zero-intensity terms change no bit downstream.
        [tow - u[0] + 0.0, -u[1] + 0.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sample variance and autocorrelation at `lag` steps of a long run of `next`.
    fn moments(n: usize, lag: usize, mut next: impl FnMut() -> f64) -> (f64, f64, f64) {
        let xs: Vec<f64> = (0..n).map(|_| next()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        let cov = xs.windows(lag + 1).map(|w| (w[0] - mean) * (w[lag] - mean)).sum::<f64>() / (n - lag) as f64;
        (mean, var, cov / var)
    }

    // 4000 correlation times per run: the estimates' relative standard errors are about 2 %.
    #[test]
    fn gauss_markov_statistics_match_the_closed_form_at_two_rates() {
        let (mean, sigma, tau) = (0.03, 0.02, 0.5);
        for rate in [200.0, 1000.0] {
            let dt = 1.0 / rate;
            let mut p = GaussMarkov::new(mean, sigma, tau, dt);
            let mut rng = FlowRng::seed_from_u64(11);
            let g = GaussianSampler::new();
            p.reset(&mut rng, &g);
            let lag_s = 0.25;
            let lag = (lag_s * rate) as usize;
            let (m, v, r) = moments((4000.0 * tau * rate) as usize, lag, || p.step(&mut rng, &g));
            assert!((m - mean).abs() < 0.1 * sigma, "{rate} Hz: mean {m}");
            assert!((v / (sigma * sigma) - 1.0).abs() < 0.08, "{rate} Hz: variance {v}");
            let want = (-lag_s / tau).exp();
            assert!((r - want).abs() < 0.04, "{rate} Hz: autocorrelation {r} vs {want}");
        }
    }

    #[test]
    fn the_naive_euler_update_would_depend_on_the_rate() {
        // The update x += −x/τ·dt + σ·z, which steps a current without √dt scaling, has the
        // stationary variance σ²/(1 − (1 − dt/τ)²) ≈ σ²τ/(2dt): five times more at 1 kHz than at
        // 200 Hz. The exact update's does not move.
        let (sigma, tau) = (1.0, 0.5);
        let exact_var = |rate: f64| {
            let mut p = GaussMarkov::new(0.0, sigma, tau, 1.0 / rate);
            let mut rng = FlowRng::seed_from_u64(3);
            let g = GaussianSampler::new();
            p.reset(&mut rng, &g);
            moments((2000.0 * tau * rate) as usize, 1, || p.step(&mut rng, &g)).1
        };
        let naive_var = |rate: f64| {
            let dt = 1.0 / rate;
            let (mut x, mut rng, g) = (0.0, FlowRng::seed_from_u64(3), GaussianSampler::new());
            moments((2000.0 * tau * rate) as usize, 1, || {
                x += -x / tau * dt + sigma * g.sample(&mut rng);
                x
            })
            .1
        };
        assert!((exact_var(200.0) / exact_var(1000.0) - 1.0).abs() < 0.1);
        assert!(naive_var(1000.0) / naive_var(200.0) > 4.0);
    }

    #[test]
    fn dryden_vertical_statistics_match_the_closed_form_at_two_rates() {
        let (sigma, t) = (0.01, 0.4);
        for rate in [200.0, 1000.0] {
            let mut w = DrydenVertical::new(sigma, t, 1.0 / rate);
            let mut rng = FlowRng::seed_from_u64(21);
            let g = GaussianSampler::new();
            w.reset(&mut rng, &g);
            for lag_s in [0.2, 0.6] {
                let lag = (lag_s * rate) as usize;
                let (m, v, r) = moments((4000.0 * t * rate) as usize, lag, || w.step(&mut rng, &g));
                assert!(m.abs() < 0.1 * sigma, "{rate} Hz: mean {m}");
                assert!((v / (sigma * sigma) - 1.0).abs() < 0.08, "{rate} Hz: variance {v}");
                let want = (-lag_s / t).exp() * (1.0 - lag_s / (2.0 * t));
                assert!((r - want).abs() < 0.04, "{rate} Hz, lag {lag_s} s: autocorrelation {r} vs {want}");
            }
        }
    }

    #[test]
    fn bad_flow_values_are_refused_by_key() {
        let mut p = FlowParams::default();
        p.current.sigma = [-0.1, 0.0];
        assert_eq!(p.validate(0.15).unwrap_err().key, "current.sigma");
        let mut p = FlowParams::default();
        p.turbulence.enabled = true;
        p.turbulence.intensity = 0.1;
        assert!(p.validate(0.15).is_ok());
        assert_eq!(p.validate(0.0).unwrap_err().key, "turbulence", "turbulence needs a mean flow");
        let mut p = FlowParams::default();
        p.wake.deficit = 1.0;
        assert_eq!(p.validate(0.15).unwrap_err().key, "wake.deficit");
    }
}
