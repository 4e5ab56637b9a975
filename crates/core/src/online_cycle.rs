//! A causal, per-step estimate of the cycle length `H` and of the half-cycle cost.
//!
//! The learner computes the cost after the episode ([`crate::spectrum`] over the whole episode's
//! `Fz`, then [`crate::cost`]). An environment that must hand out a cost at every step (the
//! Gymnasium and Safety-Gymnasium interface) cannot wait for the episode's end, so
//! [`OnlineCycleCost`] estimates `H` from the `Fz` and the joint commands seen so far:
//!
//! - until `warmup_steps` samples have arrived, `H` is the configured fallback (the phase clock's
//!   period, as the trainer's fallback);
//! - from then on, every `update_every` steps it runs the same detector as the trainer
//!   ([`GaitCycleDetector`], same settings: commands first, then the lift) over the last
//!   `window` steps (or all of them while fewer have arrived) and keeps the estimate; when
//!   detection fails it holds the last good `H`;
//! - the cost of step `t` is `|Fz_t + Fz(t − P_t/2)|` with the period `P_t` in force at `t`,
//!   read by the detection's [`crate::cost::HalfCycleLag`] (interpolated between samples by
//!   default), with zeros before the episode: the trainer's zero-padded start.
//!
//! How it relates to the episode-level cost: on a steady periodic gait the detector finds the
//! same cycle in any window of at least about two cycles, so after the warm-up the online `H`
//! equals the episode's `H`, and its refined period `P` differs from the episode's only by the
//! refinement's few hundredths of a step (each window is a different stretch of the record).
//! Each later per-step cost then differs from the trainer's by at most half that difference
//! times the largest step-to-step change of the lift, the interpolation's Lipschitz bound (a
//! test checks this; with the `floor` lag they are the very same number). The two differ more
//! where the gait is not steady: the online cost lags (it is causal, it uses the fallback at
//! first and then windows that mix the old and the new cycle), while the episode-level one uses
//! a single `P` for every step, chosen with hindsight. The sum of the per-step costs is
//! therefore an estimate of, not identical to, the trainer's episode cost.
//!
//! ```
//! use safeswim_core::online_cycle::{OnlineCycleConfig, OnlineCycleCost};
//! let mut online = OnlineCycleCost::new(OnlineCycleConfig::default()).unwrap();
//! for t in 0..360 {
//!     let phase = 2.0 * std::f64::consts::PI * 0.45 * t as f64 / 20.0;
//!     let command = safeswim_core::JointPair::new(1.5 + 0.5 * phase.sin(), 3.0 + 0.4 * phase.cos());
//!     online.push(phase.sin(), command);
//! }
//! assert_eq!(online.period_steps(), 44); // ⌊20 / 0.45⌋, as the episode-level detection gives
//! assert!(online.detected());
//! ```

use crate::cycle::GaitCycleDetector;
use crate::joint::JointPair;
use crate::spectrum::{CycleDetectionConfig, SpectrumError, MIN_SAMPLES};
use serde::{Deserialize, Serialize};

/// Settings of the online estimator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OnlineCycleConfig {
    /// The cycle search, as in the episode-level detection. Default: the fundamental in the paper's band.
    pub detection: CycleDetectionConfig,
    /// Cycle length used until the first detection and when there is no oscillation (steps, ≥ 2).
    /// Default: `40` (0.5 Hz at 20 Hz, the default phase clock).
    pub fallback_period_steps: usize,
    /// Most recent samples analysed (≥ 8). Longer windows resolve `f*` more finely and follow a
    /// change of gait more slowly. Default: `256` (12.8 s at 20 Hz, ≥ 2 cycles down to 0.16 Hz).
    pub window: usize,
    /// Samples needed before the first detection (≥ 8). Default: `80` (two fallback cycles).
    pub warmup_steps: usize,
    /// Steps between two detections (≥ 1); each costs one FFT of `zero_pad_factor × window`.
    /// Default: `10`.
    pub update_every: usize,
}

impl Default for OnlineCycleConfig {
    fn default() -> Self {
        OnlineCycleConfig {
            detection: CycleDetectionConfig::default(),
            fallback_period_steps: 40,
            window: 256,
            warmup_steps: 80,
            update_every: 10,
        }
    }
}

impl OnlineCycleConfig {
    /// Checks the detection settings and the sizes.
    pub fn validate(&self) -> Result<(), SpectrumError> {
        self.detection.validate()?;
        let bad = |field, value: usize| Err(SpectrumError::InvalidConfig { field, value: value as f64 });
        if self.fallback_period_steps < 2 {
            return bad("fallback_period_steps", self.fallback_period_steps);
        }
        if self.window < MIN_SAMPLES {
            return bad("window", self.window);
        }
        if self.warmup_steps < MIN_SAMPLES {
            return bad("warmup_steps", self.warmup_steps);
        }
        if self.update_every == 0 {
            return bad("update_every", 0);
        }
        Ok(())
    }
}

/// The online cycle estimator and per-step cost; see the [module docs](self).
///
/// Memory is bounded: it keeps the last `max(window, 2·max lag)` samples in a ring buffer, and
/// after the first full window a detection allocates nothing.
#[derive(Debug)]
pub struct OnlineCycleCost {
    cfg: OnlineCycleConfig,
    detector: GaitCycleDetector,
    /// Ring buffer of the most recent lift samples and commands; `head` is where the next one
    /// goes.
    ring: Vec<f64>,
    commands: Vec<JointPair>,
    filled: usize,
    head: usize,
    scratch: Vec<f64>,
    scratch_commands: Vec<JointPair>,
    steps: usize,
    /// The period in force (steps, fractional).
    period: f64,
    detected: bool,
}

impl OnlineCycleCost {
    /// An estimator with settings `cfg` (validated).
    pub fn new(cfg: OnlineCycleConfig) -> Result<Self, SpectrumError> {
        cfg.validate()?;
        // The lag never exceeds half the longest cycle the band allows (or the fallback's).
        let longest = (cfg.detection.sample_rate_hz / cfg.detection.min_hz.max(1e-9)).ceil();
        let max_lag = (longest.min(1e7) as usize).max(cfg.fallback_period_steps) / 2 + 1;
        let cap = cfg.window.max(max_lag + 1);
        Ok(OnlineCycleCost {
            detector: GaitCycleDetector::new(cfg.detection),
            ring: vec![0.0; cap],
            commands: vec![JointPair::new(0.0, 0.0); cap],
            scratch_commands: Vec::with_capacity(cfg.window),
            filled: 0,
            head: 0,
            scratch: Vec::with_capacity(cfg.window),
            steps: 0,
            period: cfg.fallback_period_steps as f64,
            detected: false,
            cfg,
        })
    }

    /// The settings.
    pub fn config(&self) -> &OnlineCycleConfig {
        &self.cfg
    }

    /// Forgets the episode: no samples, the fallback `H`.
    pub fn reset(&mut self) {
        self.filled = 0;
        self.head = 0;
        self.steps = 0;
        self.period = self.cfg.fallback_period_steps as f64;
        self.detected = false;
    }

    /// Cycle length in force, `H = ⌊P⌋` (steps).
    pub fn period_steps(&self) -> usize {
        crate::cycle::steps_of(self.period)
    }

    /// The refined period `P` in force (steps, fractional).
    pub fn period(&self) -> f64 {
        self.period
    }

    /// Whether the current `H` came from a detection (`false`: the fallback).
    pub fn detected(&self) -> bool {
        self.detected
    }

    /// Samples pushed since the last reset.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The sample pushed `back` steps ago (0: the latest), if still held.
    fn past(&self, back: usize) -> Option<f64> {
        if back >= self.filled {
            return None;
        }
        let cap = self.ring.len();
        Some(self.ring[(self.head + cap - 1 - back) % cap])
    }

    /// The lift `back` steps before the latest sample, 0 before the episode (the ring holds every
    /// lag the band allows).
    fn lagged(&self, back: usize) -> f64 {
        if back < self.steps {
            self.past(back).unwrap_or(0.0)
        } else {
            0.0
        }
    }

    /// Adds the lift (N) and the joint command (rad) of the step just taken and returns its
    /// cost `c_t` (N).
    ///
    /// A non-finite sample is stored as given and makes that step's cost non-finite; the
    /// detector then holds its last `H` until the sample has left the window.
    pub fn push(&mut self, fz: f64, command: JointPair) -> f64 {
        let cap = self.ring.len();
        self.ring[self.head] = fz;
        self.commands[self.head] = command;
        self.head = (self.head + 1) % cap;
        self.filled = (self.filled + 1).min(cap);
        self.steps += 1;
        if self.steps >= self.cfg.warmup_steps
            && (self.steps - self.cfg.warmup_steps).is_multiple_of(self.cfg.update_every)
        {
            self.update();
        }
        let lag = crate::cost::Lag::new(self.cfg.detection.half_cycle_lag.of(self.period));
        lag.cost(fz, |back| self.lagged(back))
    }

    fn update(&mut self) {
        let n = self.filled.min(self.cfg.window);
        self.scratch.clear();
        self.scratch_commands.clear();
        let cap = self.ring.len();
        for back in (0..n).rev() {
            let v = self.past(back).expect("back < filled");
            self.scratch.push(v);
            self.scratch_commands.push(self.commands[(self.head + cap - 1 - back) % cap]);
        }
        if let Ok(est) = self.detector.detect(&self.scratch, &self.scratch_commands) {
            self.period = est.period;
            self.detected = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cost::{half_cycle_costs, HalfCycleLag};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};
    use std::f64::consts::PI;

    /// Joint commands of a stroke at `f0` Hz, step `t` at 20 Hz.
    fn stroke(f0: f64, t: usize) -> JointPair {
        let a = 2.0 * PI * f0 * t as f64 / 20.0;
        JointPair::new(1.5 + 0.5 * a.sin(), 3.0 + 0.4 * (a + 1.0).sin())
    }

    /// A steady paddling lift: fundamental, two harmonics (the second of amplitude `a2`), a bias
    /// and sensor noise.
    fn paddling_lift(n: usize, f0: f64, a2: f64, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let noise = Normal::new(0.0, 0.05).unwrap();
        (0..n)
            .map(|t| {
                let s = t as f64 / 20.0;
                0.1 + 0.8 * (2.0 * PI * f0 * s).sin()
                    + a2 * (2.0 * PI * 2.0 * f0 * s + 0.7).sin()
                    + 0.1 * (2.0 * PI * 3.0 * f0 * s + 2.0).sin()
                    + noise.sample(&mut rng)
            })
            .collect()
    }

    /// The invariant the Python environments document: after the warm-up, the online `H`
    /// equals the episode-level `H`, and each per-step cost is the trainer's within the
    /// interpolation's Lipschitz bound `|ΔP|/2 · max|Fz_k − Fz_{k−1}|`; with the `floor` lag
    /// it is the trainer's exactly. Fails if the online window or the lag indexing disagrees
    /// with `cycle` + `cost`.
    #[test]
    fn online_cost_agrees_with_the_episode_level_cost_on_a_steady_gait() {
        // The second harmonic weaker than the fundamental, and 3× stronger (two lift pulses per
        // stroke): both estimators must find the stroke's own period.
        for (f0, a2, seed) in
            [(0.45, 0.3, 1), (0.33, 0.3, 2), (0.6, 0.3, 3), (0.52, 0.3, 4), (0.58, 2.4, 5), (0.41, 2.4, 6)]
        {
            let fz = paddling_lift(360, f0, a2, seed);
            let q: Vec<JointPair> = (0..360).map(|t| stroke(f0, t)).collect();
            let slope = fz.windows(2).map(|w| (w[1] - w[0]).abs()).fold(0.0, f64::max);
            for rule in [HalfCycleLag::Interpolated, HalfCycleLag::Floor] {
                let detection = CycleDetectionConfig { half_cycle_lag: rule, ..Default::default() };
                let cycle = GaitCycleDetector::new(detection).detect(&fz, &q).unwrap();
                let h = cycle.period_steps;
                assert!((h as f64 - 20.0 / f0).abs() <= 1.0, "f0 = {f0}, a2 = {a2}: H = {h}");
                let offline = half_cycle_costs(&fz, cycle.period, rule);
                let cfg = OnlineCycleConfig { detection, ..Default::default() };
                let mut online = OnlineCycleCost::new(cfg).unwrap();
                let (mut hs, mut ps, mut costs) = (Vec::new(), Vec::new(), Vec::new());
                for (&x, &c) in fz.iter().zip(&q) {
                    costs.push(online.push(x, c));
                    hs.push(online.period_steps());
                    ps.push(online.period());
                }
                // Warm-up ends at the first step after which H stays at the episode's value.
                let settled = hs.iter().rposition(|&x| x != h).map_or(0, |i| i + 1);
                // The window needs about two cycles before the estimate stops moving.
                assert!(settled <= 3 * h, "f0 = {f0}: H settled only at step {settled}: {hs:?}");
                for t in settled..360 {
                    let dp = (ps[t] - cycle.period).abs();
                    assert!(dp < 0.25, "f0 = {f0}, t = {t}: P {} against {}", ps[t], cycle.period);
                    let bound = match rule {
                        HalfCycleLag::Interpolated => 0.5 * dp * slope + 1e-12,
                        HalfCycleLag::Floor => 0.0,
                    };
                    assert!((costs[t] - offline[t]).abs() <= bound, "f0 = {f0}, t = {t}, {rule:?}");
                }
            }
        }
    }

    #[test]
    fn fallback_before_warmup_and_for_a_still_limb() {
        let cfg = OnlineCycleConfig { fallback_period_steps: 30, ..Default::default() };
        let mut online = OnlineCycleCost::new(cfg).unwrap();
        for t in 0..200 {
            let c = online.push(0.25, JointPair::new(1.5, 3.0));
            assert_eq!(online.period_steps(), 30);
            assert!(!online.detected());
            // Zero-padded start, then twice the constant lift.
            let want = if t < 15 { 0.25 } else { 0.5 };
            assert_eq!(c, want, "t = {t}");
        }
        online.reset();
        assert_eq!(online.steps(), 0);
        assert_eq!(online.push(-0.1, JointPair::new(1.5, 3.0)), 0.1);
    }

    #[test]
    fn follows_a_change_of_gait_with_a_lag() {
        let mut online = OnlineCycleCost::new(OnlineCycleConfig::default()).unwrap();
        let tone = |f: f64, t: usize| (2.0 * PI * f * t as f64 / 20.0).sin();
        for t in 0..300 {
            online.push(tone(0.45, t), stroke(0.45, t));
        }
        assert_eq!(online.period_steps(), 44);
        for t in 300..900 {
            online.push(tone(0.22, t), stroke(0.22, t));
        }
        assert_eq!(online.period_steps(), 90); // ⌊20 / 0.22⌋
    }

    #[test]
    fn bad_settings_are_refused() {
        for cfg in [
            OnlineCycleConfig { window: 4, ..Default::default() },
            OnlineCycleConfig { update_every: 0, ..Default::default() },
            OnlineCycleConfig { fallback_period_steps: 1, ..Default::default() },
            OnlineCycleConfig { warmup_steps: 2, ..Default::default() },
        ] {
            assert!(OnlineCycleCost::new(cfg).is_err(), "{cfg:?}");
        }
    }
}
