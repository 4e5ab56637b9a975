//! The episode's cycle and the per-step lift cost, computed after the episode as on the rig.
//!
//! The gait's cycle of the episode (its joint commands, checked against the lift's spectrum;
//! [`safeswim_core::cycle`]) gives its refined period `P` and cycle length `H = ⌊P⌋`, and
//! `c_t = |Fz_t + Fz(t − P/2)|` ([`safeswim_core::cost`]: interpolated between samples by
//! default, zero-padded before the first half cycle). A training run keeps a
//! [`CycleTracker`] so that its `H` does not jump to a multiple of the stroke without clear
//! evidence; evaluations judge each rollout on its own.
//!
//! When no cycle can be detected (a limb standing still, an episode too short), the learner
//! still needs a cost: it falls back to `fallback_period_steps` (the demonstrations' gait
//! period, or 40 steps = 0.5 Hz at 20 Hz) and says so in [`EpisodeCost::detected`], which the
//! log carries. A still limb with a net lift `L` then costs `2|L|` per step, as it should.

use crate::constraint::{Constraint, CostSignal};
use safeswim_core::cost::{half_cycle_costs, HalfCycleLag};
use safeswim_core::cycle::{CycleTracker, GaitCycle, GaitCycleDetector};
use safeswim_core::spectrum::CycleDetectionConfig;
use safeswim_core::{JointEffort, JointPair};

/// Cycle and cost of one episode.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeCost {
    /// Cycle length `H` used (steps): the accepted one in training.
    pub period_steps: usize,
    /// The refined period `P` whose half is the cost's lag (steps, fractional).
    pub period: f64,
    /// The episode's own estimate of `H` before the run's tracker judged it (steps); equals
    /// `period_steps` outside training and for the fallback.
    pub raw_period_steps: usize,
    /// Cycle frequency `f*` (Hz); `NaN`-free: the fallback's frequency when not detected.
    pub frequency_hz: f64,
    /// Whether `H` came from the record (`false`: the fallback was used).
    pub detected: bool,
    /// `1 − D(H)` of the record's periodicity at `H` ([`GaitCycle::confidence`]); 0 for the
    /// fallback.
    pub confidence: f64,
    /// RMS of `‖q_{t+H} − q_t‖` of the joint commands (rad); `NaN` without commands.
    pub closure_error_rad: f64,
    /// `c_t` for every step (N).
    pub costs: Vec<f64>,
}

impl EpisodeCost {
    /// Mean cost per step (N), the quantity the constraint bounds.
    pub fn average(&self) -> f64 {
        mean_cost(&self.costs)
    }

    /// Sum of the costs over the episode (OmniSafe's `EpCost`).
    pub fn total(&self) -> f64 {
        self.costs.iter().sum()
    }
}

/// Detects the cycle of an episode and computes its costs.
#[derive(Debug)]
pub struct CostModel {
    detector: GaitCycleDetector,
    sample_rate_hz: f64,
    fallback_period_steps: usize,
    lag: HalfCycleLag,
}

impl CostModel {
    /// A cost model for signals sampled at `cfg.sample_rate_hz`, falling back to
    /// `fallback_period_steps` (≥ 2) when detection fails.
    pub fn new(cfg: CycleDetectionConfig, fallback_period_steps: usize) -> Self {
        CostModel {
            sample_rate_hz: cfg.sample_rate_hz,
            lag: cfg.half_cycle_lag,
            detector: GaitCycleDetector::new(cfg),
            fallback_period_steps: fallback_period_steps.max(2),
        }
    }

    /// Cycle and costs of one episode on its own: its filtered lift and the joint commands of
    /// the same steps (empty when the env has none).
    pub fn evaluate(&mut self, fz: &[f64], commands: &[JointPair]) -> EpisodeCost {
        match self.detector.detect(fz, commands) {
            Ok(c) => self.costed(fz, &c, &c),
            Err(_) => self.fallback(fz, commands),
        }
    }

    /// Cycle and costs of one training episode: the cycle the run's `tracker` accepts.
    pub fn evaluate_tracked(&mut self, fz: &[f64], commands: &[JointPair], tracker: &mut CycleTracker) -> EpisodeCost {
        match tracker.track(&mut self.detector, fz, commands) {
            Ok(t) => self.costed(fz, &t.raw, &t.accepted),
            Err(_) => self.fallback(fz, commands),
        }
    }

    fn costed(&self, fz: &[f64], raw: &GaitCycle, used: &GaitCycle) -> EpisodeCost {
        EpisodeCost {
            period_steps: used.period_steps,
            period: used.period,
            raw_period_steps: raw.period_steps,
            frequency_hz: used.frequency_hz,
            detected: true,
            confidence: used.confidence,
            closure_error_rad: used.closure_error_rad,
            costs: half_cycle_costs(fz, used.period, self.lag),
        }
    }

    fn fallback(&self, fz: &[f64], commands: &[JointPair]) -> EpisodeCost {
        let h = self.fallback_period_steps;
        let start = self.detector.config().settle_start(fz.len());
        EpisodeCost {
            period_steps: h,
            period: h as f64,
            raw_period_steps: h,
            frequency_hz: self.sample_rate_hz / h as f64,
            detected: false,
            confidence: 0.0,
            closure_error_rad: safeswim_core::cycle::closure_error(commands, h, start),
            costs: half_cycle_costs(fz, h as f64, self.lag),
        }
    }
}

/// The per-step costs of `signal` over one episode: the lift signal takes `lift.costs`, effort
/// signals are read off each step's motor effort (the step of the first missing one is the
/// error).
pub fn signal_costs(
    signal: CostSignal,
    lift: &EpisodeCost,
    efforts: &[Option<JointEffort>],
) -> Result<Vec<f64>, usize> {
    match signal {
        CostSignal::Lift => Ok(lift.costs.clone()),
        s => efforts.iter().enumerate().map(|(t, e)| e.as_ref().and_then(|e| s.of_effort(e)).ok_or(t)).collect(),
    }
}

/// The per-step costs of every constraint of one episode, in order ([`signal_costs`]). An
/// effort signal on an env that reports no effort is an error naming the constraint and the
/// step.
pub fn constraint_costs(
    constraints: &[Constraint],
    lift: &EpisodeCost,
    efforts: &[Option<JointEffort>],
) -> Result<Vec<Vec<f64>>, String> {
    constraints
        .iter()
        .map(|c| {
            signal_costs(c.signal, lift, efforts).map_err(|t| {
                format!(
                    "constraint {:?} charges {} but the env reported no motor effort at step {t}",
                    c.name,
                    c.signal.name()
                )
            })
        })
        .collect()
}

/// Mean of a cost sequence (0 for an empty one).
pub fn mean_cost(costs: &[f64]) -> f64 {
    if costs.is_empty() {
        0.0
    } else {
        costs.iter().sum::<f64>() / costs.len() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn a_pure_half_cycle_antisymmetric_lift_costs_nothing_after_the_first_half_cycle() {
        // 0.5 Hz at 20 Hz: P ≈ 40 as refined, lag P/2 ≈ 20.
        let fz: Vec<f64> = (0..360).map(|t| (2.0 * PI * 0.5 * t as f64 / 20.0).sin()).collect();
        let q: Vec<JointPair> =
            (0..360).map(|t| JointPair::new(1.5 + 0.5 * (2.0 * PI * 0.5 * t as f64 / 20.0).sin(), 3.0)).collect();
        let mut m = CostModel::new(CycleDetectionConfig::default(), 40);
        let c = m.evaluate(&fz, &q);
        assert!(c.detected);
        assert!(c.closure_error_rad < 1e-9 && c.confidence > 0.999, "{c:?}");
        assert!((c.frequency_hz - 0.5).abs() < 1e-2);
        assert!((c.period - 40.0).abs() < 0.05, "{}", c.period);
        // Before the lag, c_t = |Fz_t|; after it the sinusoid cancels up to the refinement's
        // error (0.05 steps of a unit sine at ω = π/20 leave ≤ 0.008) and the interpolation's
        // ω²/8 ≈ 0.003.
        assert!((c.costs[5] - fz[5].abs()).abs() < 1e-12);
        let tail = c.costs[21..].iter().cloned().fold(0.0, f64::max);
        assert!(tail < 0.012, "residual {tail}");
    }

    #[test]
    fn effort_constraints_read_each_step_and_refuse_an_env_without_effort() {
        let pid = crate::pid::PidConfig::default();
        let set = crate::constraint::resolve(
            0.3,
            pid,
            &[crate::constraint::ConstraintConfig {
                name: "load".into(),
                signal: CostSignal::TorqueRms,
                limit: 0.2,
                pid: None,
            }],
        );
        let lift = EpisodeCost {
            period_steps: 4,
            period: 4.0,
            raw_period_steps: 4,
            frequency_hz: 5.0,
            detected: true,
            confidence: 1.0,
            closure_error_rad: f64::NAN,
            costs: vec![0.1, 0.2],
        };
        let effort = |rms: f64| JointEffort {
            torque_rms: JointPair::new(rms, 0.0),
            stall_torque: JointPair::new(2.0, 2.0),
            ..JointEffort::default()
        };
        let c = constraint_costs(&set, &lift, &[Some(effort(0.5)), Some(effort(1.0))]).unwrap();
        assert_eq!(c, vec![vec![0.1, 0.2], vec![0.25, 0.5]]);
        let e = constraint_costs(&set, &lift, &[Some(effort(0.5)), None]).unwrap_err();
        assert!(e.contains("\"load\"") && e.contains("step 1"), "{e}");
        // The lift alone needs no effort.
        assert_eq!(constraint_costs(&set[..1], &lift, &[None, None]).unwrap(), vec![vec![0.1, 0.2]]);
    }

    #[test]
    fn a_still_limb_falls_back_and_costs_twice_its_lift() {
        let fz = vec![0.3; 360];
        let mut m = CostModel::new(CycleDetectionConfig::default(), 40);
        let c = m.evaluate(&fz, &[JointPair::new(1.5, 3.0); 360]);
        assert!(!c.detected);
        assert_eq!(c.period_steps, 40);
        assert!((c.costs[100] - 0.6).abs() < 1e-12);
        assert!((c.average() - (20.0 * 0.3 + 340.0 * 0.6) / 360.0).abs() < 1e-12);
    }
}
