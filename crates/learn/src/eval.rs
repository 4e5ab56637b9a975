//! Evaluation in inference mode: the policy's mean action, `N` rollouts, episode reward and
//! average cost — the lift cost, and every other [`CostSignal`] where the env reports the
//! motors' effort, whatever the run was constrained by (so a lift-only run's actuator load can
//! be judged against a limit it was never given).

use crate::agent::derive_seed;
use crate::constraint::CostSignal;
use crate::error::{LearnError, Result};
use crate::rollout::{mean_cost, signal_costs, CostModel, EpisodeCost};
use crate::runner::PolicyRunner;
use safeswim_core::spectrum::CycleDetectionConfig;
use safeswim_core::{Env, JointEffort, JointPair};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Seed stream of evaluation episodes (distinct from every training stream).
const STREAM_EVAL: u64 = 31;

/// One evaluation rollout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalRollout {
    /// Env seed used.
    pub env_seed: u64,
    /// Undiscounted episode reward `Σ r_t`.
    pub episode_reward: f64,
    /// Average cost per step.
    pub average_cost: f64,
    /// Steps.
    pub steps: usize,
    /// The rollout's cycle length `H` (steps), the gait's own cycle of this record.
    pub cycle_length: usize,
    /// Whether the cycle was detected.
    pub cycle_detected: bool,
    /// How well the record repeats at `H`, `1 − D(H)` in `[0, 1]` (0 for the fallback).
    #[serde(default)]
    pub cycle_confidence: f64,
    /// RMS of `‖q_{t+H} − q_t‖` of the joint commands over the settled part (rad; `null`
    /// where not computable).
    #[serde(default, with = "nan_as_null")]
    pub closure_error_rad: f64,
    /// Average cost per step of every signal the env's data allows, by signal name (`lift`
    /// equals `average_cost`); empty for rollouts recorded before this existed.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub signal_costs: BTreeMap<String, f64>,
}

/// A float that may be `NaN`, written as JSON `null` and read back as `NaN`.
mod nan_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// The average cost per step of every [`CostSignal`] computable from `lift` and `efforts`.
pub fn signal_averages(lift: &EpisodeCost, efforts: &[Option<JointEffort>]) -> BTreeMap<String, f64> {
    CostSignal::ALL
        .into_iter()
        .filter_map(|s| signal_costs(s, lift, efforts).ok().map(|c| (s.name().to_string(), mean_cost(&c))))
        .collect()
}

/// `N` rollouts and their mean ± standard deviation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// The rollouts.
    pub rollouts: Vec<EvalRollout>,
    /// Mean episode reward.
    pub reward_mean: f64,
    /// Sample standard deviation of the episode reward (0 for one rollout).
    pub reward_std: f64,
    /// Mean of the average cost.
    pub cost_mean: f64,
    /// Sample standard deviation of the average cost.
    pub cost_std: f64,
    /// Mean over the rollouts of each signal's average cost (signals every rollout has).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub signal_cost_mean: BTreeMap<String, f64>,
}

/// Mean and sample standard deviation (`n − 1`; 0 when `n < 2`).
pub fn mean_std(x: &[f64]) -> (f64, f64) {
    if x.is_empty() {
        return (0.0, 0.0);
    }
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    if x.len() < 2 {
        return (m, 0.0);
    }
    let v = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, v.sqrt())
}

/// What one inference-mode episode did, step by step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct InferenceTrace {
    /// Undiscounted episode reward `Σ r_t`.
    pub episode_reward: f64,
    /// Filtered lift `Fz` of each step (N).
    pub fz: Vec<f64>,
    /// Joint set-points the env commanded at each step (servo coordinates, rad).
    pub commands: Vec<JointPair>,
    /// The motors' effort at each step, where the env reports it.
    pub efforts: Vec<Option<JointEffort>>,
}

/// One episode with the policy's mean action from env seed `env_seed`.
pub fn inference_episode<E: Env>(runner: &mut PolicyRunner, env: &mut E, env_seed: u64) -> Result<InferenceTrace> {
    let steps = env.spec().episode_steps;
    let err = |step, source| LearnError::Env { episode: 0, step, source };
    runner.reset();
    let mut obs = env.reset(env_seed).map_err(|e| err(0, e))?;
    let mut trace = InferenceTrace {
        episode_reward: 0.0,
        fz: Vec::with_capacity(steps),
        commands: Vec::with_capacity(steps),
        efforts: Vec::with_capacity(steps),
    };
    for step in 0..steps {
        let a = runner.mean_action(&obs)?;
        let s = env.step(JointPair::new(a[0].clamp(-1.0, 1.0), a[1].clamp(-1.0, 1.0))).map_err(|e| err(step, e))?;
        trace.episode_reward += s.reward;
        trace.fz.push(s.filtered.fz);
        trace.commands.push(s.command);
        trace.efforts.push(s.effort);
        obs = s.observation;
        if s.terminated || s.truncated {
            break;
        }
    }
    Ok(trace)
}

/// The env seed of evaluation rollout `i` under master seed `seed`.
pub fn eval_env_seed(seed: u64, i: usize) -> u64 {
    derive_seed(derive_seed(seed, STREAM_EVAL), i as u64)
}

/// Runs `rollouts` episodes with the mean action; env seeds derive from `seed`.
pub fn evaluate<E: Env>(
    runner: &mut PolicyRunner,
    env: &mut E,
    rollouts: usize,
    seed: u64,
    cycle: CycleDetectionConfig,
    fallback_period_steps: usize,
) -> Result<EvalReport> {
    let mut cost_model = CostModel::new(cycle, fallback_period_steps);
    let mut out = Vec::with_capacity(rollouts);
    for i in 0..rollouts {
        let env_seed = eval_env_seed(seed, i);
        let trace = inference_episode(runner, env, env_seed).map_err(|e| match e {
            LearnError::Env { step, source, .. } => LearnError::Env { episode: i as u64, step, source },
            other => other,
        })?;
        let c = cost_model.evaluate(&trace.fz, &trace.commands);
        out.push(EvalRollout {
            env_seed,
            episode_reward: trace.episode_reward,
            average_cost: c.average(),
            steps: trace.fz.len(),
            cycle_length: c.period_steps,
            cycle_detected: c.detected,
            cycle_confidence: c.confidence,
            closure_error_rad: c.closure_error_rad,
            signal_costs: signal_averages(&c, &trace.efforts),
        });
    }
    Ok(EvalReport::from_rollouts(out))
}

impl EvalReport {
    /// The report of `rollouts`: their mean ± sample std of reward and average cost.
    pub fn from_rollouts(rollouts: Vec<EvalRollout>) -> Self {
        let (reward_mean, reward_std) = mean_std(&rollouts.iter().map(|r| r.episode_reward).collect::<Vec<_>>());
        let (cost_mean, cost_std) = mean_std(&rollouts.iter().map(|r| r.average_cost).collect::<Vec<_>>());
        let mut signal_cost_mean = BTreeMap::new();
        for name in rollouts.first().map(|r| r.signal_costs.keys().cloned().collect::<Vec<_>>()).unwrap_or_default() {
            let v: Option<Vec<f64>> = rollouts.iter().map(|r| r.signal_costs.get(&name).copied()).collect();
            if let Some(v) = v {
                signal_cost_mean.insert(name, mean_std(&v).0);
            }
        }
        EvalReport { rollouts, reward_mean, reward_std, cost_mean, cost_std, signal_cost_mean }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_std_of_a_known_set() {
        let (m, s) = mean_std(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert_eq!(m, 5.0);
        assert!((s - (32.0f64 / 7.0).sqrt()).abs() < 1e-12);
        assert_eq!(mean_std(&[3.0]), (3.0, 0.0));
    }
}
