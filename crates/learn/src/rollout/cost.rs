//! The episode's cycle and the per-step lift cost, computed after the episode as on the rig.
//!
//! The cycle frequency `f*` of the episode's filtered `Fz` (its fundamental by default) gives
//! the cycle length `H = ⌊f_s/f*⌋` ([`safeswim_core::spectrum`]), and
//! `c_t = |Fz_t + Fz_{t−⌊H/2⌋}|`
//! ([`safeswim_core::cost`], zero-padded before the first half cycle).
//!
//! When no cycle can be detected (a limb standing still, an episode too short), the learner
//! still needs a cost: it falls back to `fallback_period_steps` (the demonstrations' gait
//! period, or 40 steps = 0.5 Hz at 20 Hz) and says so in [`EpisodeCost::detected`], which the
//! log carries. A still limb with a net lift `L` then costs `2|L|` per step, as it should.

use safeswim_core::cost::half_cycle_costs;
use safeswim_core::spectrum::{CycleDetectionConfig, CycleDetector};

/// Cycle and cost of one episode.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeCost {
    /// Cycle length `H` used (steps).
    pub period_steps: usize,
    /// Cycle frequency `f*` (Hz); `NaN`-free: the fallback's frequency when not detected.
    pub frequency_hz: f64,
    /// Whether `H` came from the spectrum (`false`: the fallback was used).
    pub detected: bool,
    /// `c_t` for every step (N).
    pub costs: Vec<f64>,
}

impl EpisodeCost {
    /// Mean cost per step (N), the quantity the constraint bounds.
    pub fn average(&self) -> f64 {
        if self.costs.is_empty() {
            0.0
        } else {
            self.costs.iter().sum::<f64>() / self.costs.len() as f64
        }
    }

    /// Sum of the costs over the episode (OmniSafe's `EpCost`).
    pub fn total(&self) -> f64 {
        self.costs.iter().sum()
    }
}

/// Detects the cycle of `fz` and computes its costs.
#[derive(Debug)]
pub struct CostModel {
    detector: CycleDetector,
    sample_rate_hz: f64,
    fallback_period_steps: usize,
}

impl CostModel {
    /// A cost model for signals sampled at `cfg.sample_rate_hz`, falling back to
    /// `fallback_period_steps` (≥ 2) when detection fails.
    pub fn new(cfg: CycleDetectionConfig, fallback_period_steps: usize) -> Self {
        CostModel {
            sample_rate_hz: cfg.sample_rate_hz,
            detector: CycleDetector::new(cfg),
            fallback_period_steps: fallback_period_steps.max(2),
        }
    }

    /// Cycle and costs of one episode's filtered lift.
    pub fn evaluate(&mut self, fz: &[f64]) -> EpisodeCost {
        let (period_steps, frequency_hz, detected) = match self.detector.detect(fz) {
            Ok(est) => (est.period_steps, est.frequency_hz, true),
            Err(_) => {
                let h = self.fallback_period_steps;
                (h, self.sample_rate_hz / h as f64, false)
            }
        };
        EpisodeCost { period_steps, frequency_hz, detected, costs: half_cycle_costs(fz, period_steps) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn a_pure_half_cycle_antisymmetric_lift_costs_nothing_after_the_first_half_cycle() {
        // 0.5 Hz at 20 Hz: H = 40 (or 39 on the floor's edge), lag 20 (or 19).
        let fz: Vec<f64> = (0..360).map(|t| (2.0 * PI * 0.5 * t as f64 / 20.0).sin()).collect();
        let mut m = CostModel::new(CycleDetectionConfig::default(), 40);
        let c = m.evaluate(&fz);
        assert!(c.detected);
        assert!((c.frequency_hz - 0.5).abs() < 1e-2);
        let lag = c.period_steps / 2;
        // Before the lag, c_t = |Fz_t|; after it the sinusoid cancels up to the floor's error.
        assert!((c.costs[5] - fz[5].abs()).abs() < 1e-12);
        let tail = c.costs[lag..].iter().cloned().fold(0.0, f64::max);
        assert!(tail < 0.2, "residual {tail}");
    }

    #[test]
    fn a_still_limb_falls_back_and_costs_twice_its_lift() {
        let fz = vec![0.3; 360];
        let mut m = CostModel::new(CycleDetectionConfig::default(), 40);
        let c = m.evaluate(&fz);
        assert!(!c.detected);
        assert_eq!(c.period_steps, 40);
        assert!((c.costs[100] - 0.6).abs() < 1e-12);
        assert!((c.average() - (20.0 * 0.3 + 340.0 * 0.6) / 360.0).abs() < 1e-12);
    }
}
