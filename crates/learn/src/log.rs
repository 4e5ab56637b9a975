//! The per-episode log record, with OmniSafe-style column names.
//!
//! The CLI writes [`EpisodeLog::columns`] as one `progress.csv` row and as TensorBoard
//! scalars. Everything but the `Time/…` columns is a deterministic function of seed and config.
//!
//! The unsuffixed cost columns (`Metrics/EpCost`, `Metrics/LagrangeMultiplier`, `PID/Error`,
//! `Eval/EpAvgCost`, …) are the first (lift) constraint's, as in OmniSafe. A run with several
//! constraints adds, for every constraint `<name>` (the lift's included), `Metrics/EpCost/<name>`,
//! `Metrics/EpAvgCost/<name>`, `Metrics/LagrangeMultiplier/<name>`, `PID/Error/<name>`,
//! `PID/P/<name>`, `PID/I/<name>`, `PID/D/<name>` and `Eval/EpAvgCost/<name>`.

use serde::{Deserialize, Serialize};

/// What one training episode did.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct EpisodeLog {
    /// 0-based episode index.
    pub episode: u64,
    /// Undiscounted episode return `Σ r_t` (`Metrics/EpRet`).
    pub ep_ret: f64,
    /// Episode cost `Σ c_t` (`Metrics/EpCost`).
    pub ep_cost: f64,
    /// Average cost per step, the constrained quantity (`Metrics/EpAvgCost`).
    pub ep_avg_cost: f64,
    /// Steps (`Metrics/EpLen`).
    pub ep_len: usize,
    /// λ used by this episode's update (0 unless Lagrangian) (`Metrics/LagrangeMultiplier`).
    pub lagrange_multiplier: f64,
    /// Cycle length `H` the episode's cost used: the run's accepted one (steps)
    /// (`Metrics/CycleLength`).
    pub cycle_length: usize,
    /// The episode's own estimate of `H` before the run's tracker judged it (steps)
    /// (`Metrics/CycleLengthRaw`).
    #[serde(default)]
    pub raw_cycle_length: usize,
    /// How well the record repeats at `H`, `1 − D(H)` (`Metrics/CycleConfidence`).
    #[serde(default)]
    pub cycle_confidence: f64,
    /// RMS of `‖q_{t+H} − q_t‖` of the joint commands, rad (`Metrics/CycleClosure`).
    #[serde(default)]
    pub cycle_closure_rad: f64,
    /// Cycle frequency `f_s / P` (Hz) (`Metrics/CycleFrequency`).
    pub cycle_frequency_hz: f64,
    /// Whether the cycle was detected rather than the fallback (`Metrics/CycleDetected`).
    pub cycle_detected: bool,
    /// PID error `J_C − (d − δ)` (`PID/Error`).
    pub pid_error: f64,
    /// What the PID's proportional, integral and derivative terms add to λ (`PID/P`, `PID/I`,
    /// `PID/D`; see [`crate::pid::PidTerms::contributions`]); NaN without a PID.
    #[serde(default)]
    pub pid_terms: [f64; 3],
    /// Actor loss (`Loss/Loss_pi`).
    pub loss_pi: f64,
    /// Step surrogate (`Loss/Loss_step`).
    pub loss_step: f64,
    /// Cycle surrogate (`Loss/Loss_cycle`).
    pub loss_cycle: f64,
    /// Reward-critic loss (`Loss/Loss_reward_critic`).
    pub loss_reward_critic: f64,
    /// Cost-critic loss (`Loss/Loss_cost_critic`).
    pub loss_cost_critic: f64,
    /// Return of the mean-action evaluation episode after this update (`Eval/EpRet`); NaN on
    /// episodes without one (see `PpoConfig::eval_every`).
    pub eval_ep_ret: f64,
    /// Its cost `Σ c_t` (`Eval/EpCost`); NaN without an evaluation.
    pub eval_ep_cost: f64,
    /// Its average cost per step (`Eval/EpAvgCost`); NaN without an evaluation.
    pub eval_ep_avg_cost: f64,
    /// Its cycle length `H`, the gait period of the policy as it stands (`Eval/CycleLength`);
    /// NaN without an evaluation.
    #[serde(default)]
    pub eval_cycle_length: f64,
    /// Fraction of clipped ratios (`Train/ClipFraction`).
    pub clip_fraction: f64,
    /// Fraction of steps whose upper bound was widened to `1 + ε_hi` (`Train/HighClipFraction`).
    pub high_clip_fraction: f64,
    /// Approximate KL of the last epoch (`Train/KL`).
    pub approx_kl: f64,
    /// Largest minibatch KL of the update (`Train/KLMax`).
    #[serde(default)]
    pub kl_max: f64,
    /// Share of the update's minibatches with a KL above 0.05 (`Train/LargeKLShare`).
    #[serde(default)]
    pub kl_over_share: f64,
    /// The KL stop ended the update early (`Train/StoppedEarly`, 0 or 1).
    #[serde(default)]
    pub stopped_early: bool,
    /// Epochs run (`Train/StopIter`).
    pub epochs: usize,
    /// Policy entropy (`Train/Entropy`).
    pub entropy: f64,
    /// Mean policy σ over action components (`Train/PolicyStd`).
    pub policy_std: f64,
    /// Mean actor gradient norm before clipping (`Train/GradNorm`).
    pub grad_norm: f64,
    /// The actor's learning rate of this update (`Train/LR`, as OmniSafe names it).
    #[serde(default)]
    pub actor_lr: f64,
    /// Wall time of the rollout, s (`Time/Rollout`); not deterministic.
    pub time_rollout_s: f64,
    /// Wall time of the update, s (`Time/Update`); not deterministic.
    pub time_update_s: f64,
    /// Every constraint's figures, in config order, when the run has more than one (empty
    /// otherwise: the unsuffixed columns say it all).
    pub constraints: Vec<ConstraintLog>,
    /// The parameters domain randomisation drew for the episode (`Randomize/<key>`).
    #[serde(default)]
    pub randomized: Vec<(String, f64)>,
}

/// One constraint's figures of one episode.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ConstraintLog {
    /// The constraint's name.
    pub name: String,
    /// Episode cost `Σ c_t`.
    pub ep_cost: f64,
    /// Average cost per step, the constrained quantity.
    pub ep_avg_cost: f64,
    /// Its multiplier λ_i used by the update.
    pub lagrange_multiplier: f64,
    /// `J_C,i − (d_i − δ_i)` (NaN for a constraint that only monitors).
    pub pid_error: f64,
    /// Its PID's P, I and D contributions to λ_i (NaN without a PID).
    #[serde(default)]
    pub pid_terms: [f64; 3],
    /// Average cost of the mean-action evaluation episode (NaN without one).
    pub eval_ep_avg_cost: f64,
}

impl EpisodeLog {
    /// `(column, value)` pairs in a fixed order: the `progress.csv` header and row.
    pub fn columns(&self) -> Vec<(String, f64)> {
        let fixed: Vec<(&'static str, f64)> = vec![
            ("Train/Episode", self.episode as f64),
            ("Metrics/EpRet", self.ep_ret),
            ("Metrics/EpCost", self.ep_cost),
            ("Metrics/EpAvgCost", self.ep_avg_cost),
            ("Metrics/EpLen", self.ep_len as f64),
            ("Metrics/LagrangeMultiplier", self.lagrange_multiplier),
            ("Metrics/CycleLength", self.cycle_length as f64),
            ("Metrics/CycleFrequency", self.cycle_frequency_hz),
            ("Metrics/CycleDetected", if self.cycle_detected { 1.0 } else { 0.0 }),
            ("Metrics/CycleLengthRaw", self.raw_cycle_length as f64),
            ("Metrics/CycleConfidence", self.cycle_confidence),
            ("Metrics/CycleClosure", self.cycle_closure_rad),
            ("PID/Error", self.pid_error),
            ("PID/P", self.pid_terms[0]),
            ("PID/I", self.pid_terms[1]),
            ("PID/D", self.pid_terms[2]),
            ("Eval/EpRet", self.eval_ep_ret),
            ("Eval/EpCost", self.eval_ep_cost),
            ("Eval/EpAvgCost", self.eval_ep_avg_cost),
            ("Eval/CycleLength", self.eval_cycle_length),
            ("Loss/Loss_pi", self.loss_pi),
            ("Loss/Loss_step", self.loss_step),
            ("Loss/Loss_cycle", self.loss_cycle),
            ("Loss/Loss_reward_critic", self.loss_reward_critic),
            ("Loss/Loss_cost_critic", self.loss_cost_critic),
            ("Train/ClipFraction", self.clip_fraction),
            ("Train/HighClipFraction", self.high_clip_fraction),
            ("Train/KL", self.approx_kl),
            ("Train/KLMax", self.kl_max),
            ("Train/LargeKLShare", self.kl_over_share),
            ("Train/StoppedEarly", if self.stopped_early { 1.0 } else { 0.0 }),
            ("Train/StopIter", self.epochs as f64),
            ("Train/Entropy", self.entropy),
            ("Train/PolicyStd", self.policy_std),
            ("Train/GradNorm", self.grad_norm),
            ("Train/LR", self.actor_lr),
            ("Time/Rollout", self.time_rollout_s),
            ("Time/Update", self.time_update_s),
        ];
        let mut out: Vec<(String, f64)> = fixed.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
        for c in &self.constraints {
            let n = &c.name;
            out.extend([
                (format!("Metrics/EpCost/{n}"), c.ep_cost),
                (format!("Metrics/EpAvgCost/{n}"), c.ep_avg_cost),
                (format!("Metrics/LagrangeMultiplier/{n}"), c.lagrange_multiplier),
                (format!("PID/Error/{n}"), c.pid_error),
                (format!("PID/P/{n}"), c.pid_terms[0]),
                (format!("PID/I/{n}"), c.pid_terms[1]),
                (format!("PID/D/{n}"), c.pid_terms[2]),
                (format!("Eval/EpAvgCost/{n}"), c.eval_ep_avg_cost),
            ]);
        }
        out.extend(self.randomized.iter().map(|(k, v)| (format!("Randomize/{k}"), *v)));
        out
    }

    /// The column names of a run whose constraints are named `constraints` (in order; one name
    /// gives the single-constraint columns) and which randomises the parameters `randomized`
    /// (dotted keys, in key order).
    pub fn header(constraints: &[&str], randomized: &[&str]) -> Vec<String> {
        let named = if constraints.len() > 1 { constraints } else { &[] };
        let log = EpisodeLog {
            constraints: named
                .iter()
                .map(|n| ConstraintLog { name: n.to_string(), ..ConstraintLog::default() })
                .collect(),
            randomized: randomized.iter().map(|k| (k.to_string(), 0.0)).collect(),
            ..EpisodeLog::default()
        };
        log.columns().into_iter().map(|(k, _)| k).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_names_are_unique_and_include_omnisafe_metrics() {
        for names in [&["lift"][..], &["lift", "load"]] {
            let h = EpisodeLog::header(names, &[]);
            let mut sorted = h.clone();
            sorted.sort();
            sorted.dedup();
            assert_eq!(sorted.len(), h.len());
            for k in ["Metrics/EpRet", "Metrics/EpCost", "Metrics/LagrangeMultiplier", "Metrics/CycleLength"] {
                assert!(h.iter().any(|c| c == k), "{k}");
            }
        }
        assert!(!EpisodeLog::header(&["lift"], &[]).iter().any(|c| c.contains("/lift")));
        let two = EpisodeLog::header(&["lift", "load"], &["carriage.speed"]);
        for k in [
            "Metrics/EpCost/load",
            "Metrics/LagrangeMultiplier/lift",
            "Metrics/LagrangeMultiplier/load",
            "Randomize/carriage.speed",
        ] {
            assert!(two.iter().any(|c| c == k), "{k}");
        }
    }
}
