//! Imitation learning: behaviour cloning of the actor on the brute-force demonstrations, and an
//! optional pre-fit of both critics on the demonstrations' returns.
//!
//! **Loss.** For every demonstration step `t`, the policy sees the window of the last `W`
//! demonstration observations up to `o_t` (normalised with the statistics of all
//! demonstrations) and is trained to output the demonstrated action as its *mean*:
//!
//! ```text
//! L_BC = mean_{demos, t, k} (μ_θ(o_{t−W+1..t})_k − a_{t,k})²
//! ```
//!
//! Mean-squared error on the mean rather than the Gaussian likelihood: the likelihood would
//! also shrink the log-std towards the demonstrations' (zero) spread and leave RL nothing to
//! explore with. The log-std keeps its configured initial value.
//!
//! **Critic pre-fit** (`critic_prefit`, default on). The reward after step `t` is
//! `r_t = reward_gain · Fx_{t+1}` (the filtered thrust of the next observation) and the cost is
//! the half-cycle cost of the next observations' `Fz` with the demonstration's own period `P`. Targets
//! are discounted returns continued past the end of the recording by the demonstration's mean
//! per-step value, `G_t = Σ_{k=t}^{T−1} γ^{k−t} r_k + γ^{T−t} r̄/(1−γ)`, since the gait would go
//! on; this puts both critics at the right scale before RL starts.
//!
//! Minibatches are chunks of `chunk_steps` steps of one demonstration with `W − 1` steps of
//! context, in an order drawn from the config's seed, through the same banded pass as PPO.

use crate::agent::{derive_seed, training_device, Agent};
use crate::config::PpoConfig;
use crate::error::{LearnError, Result};
use crate::model::{ActionFrame, ModelSnapshot};
use crate::nets::MaskCache;
use crate::normalize::ObsNormalizer;
use crate::optim::{clip_factor, global_grad_norm, Adam};
use crate::ppo::loss::constant;
use burn::optim::GradientsParams;
use burn::tensor::{Tensor, TensorData};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use safeswim_core::cost::half_cycle_costs;
use safeswim_core::demo::DemonstrationSet;
use safeswim_core::{ACT_DIM, OBS_DIM};
use serde::{Deserialize, Serialize};

/// Behaviour-cloning settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImitationConfig {
    /// Passes over all demonstrations. Default: 40.
    pub epochs: usize,
    /// Adam step size for all networks. Default: 1e-3.
    pub lr: f64,
    /// Steps per minibatch chunk. Default: 64.
    pub chunk_steps: usize,
    /// Pre-fit the critics on demonstration returns. Default: `true`.
    pub critic_prefit: bool,
    /// `k_r` of the env's reward `k_r · Fx`, used for the critic targets. Default: 1.
    pub reward_gain: f64,
    /// Global gradient-norm limit; `None` disables. Default: 1.0.
    pub max_grad_norm: Option<f64>,
}

impl Default for ImitationConfig {
    fn default() -> Self {
        ImitationConfig {
            epochs: 40,
            lr: 1e-3,
            chunk_steps: 64,
            critic_prefit: true,
            reward_gain: 1.0,
            max_grad_norm: Some(1.0),
        }
    }
}

impl ImitationConfig {
    /// Checks ranges.
    pub fn validate(&self) -> Result<()> {
        let bad = |field, reason: &str| Err(LearnError::InvalidConfig { field, reason: reason.into() });
        if self.epochs == 0 {
            return bad("imitation.epochs", "must be ≥ 1");
        }
        if !(self.lr > 0.0 && self.lr.is_finite()) {
            return bad("imitation.lr", "must be > 0");
        }
        if self.chunk_steps == 0 {
            return bad("imitation.chunk_steps", "must be ≥ 1");
        }
        if !self.reward_gain.is_finite() || self.max_grad_norm.is_some_and(|c| c.is_nan() || c <= 0.0) {
            return bad("imitation.reward_gain", "reward_gain must be finite, max_grad_norm > 0");
        }
        Ok(())
    }
}

/// What imitation achieved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImitationReport {
    /// Demonstrations used.
    pub demos: usize,
    /// Steps over all demonstrations.
    pub steps: usize,
    /// Mean `L_BC` of each epoch.
    pub bc_loss: Vec<f64>,
    /// Mean reward-critic MSE of the last epoch (0 without pre-fit).
    pub reward_critic_loss: f64,
    /// Mean cost-critic MSE of the last epoch (0 without pre-fit).
    pub cost_critic_loss: f64,
}

struct DemoData {
    obs: Tensor<3>,
    actions: Vec<f32>,
    ret_r: Vec<f64>,
    ret_c: Vec<f64>,
    steps: usize,
}

fn continued_returns(x: &[f64], gamma: f64) -> Vec<f64> {
    let mean = if x.is_empty() { 0.0 } else { x.iter().sum::<f64>() / x.len() as f64 };
    let mut acc = if gamma < 1.0 { mean / (1.0 - gamma) } else { 0.0 };
    let mut out = vec![0.0; x.len()];
    for t in (0..x.len()).rev() {
        acc = x[t] + gamma * acc;
        out[t] = acc;
    }
    out
}

/// Behaviour cloning (and critic pre-fit) from `demos`, with networks, normaliser mode, window
/// and seed from `cfg`. Returns the model every IL-initialised preset starts from.
pub fn imitate(demos: &DemonstrationSet, cfg: &PpoConfig) -> Result<(ModelSnapshot, ImitationReport)> {
    cfg.validate()?;
    demos.validate().map_err(|e| LearnError::Demonstrations(e.to_string()))?;
    let il = &cfg.imitation;
    let device = training_device();
    let window = cfg.network.window;
    let all_obs = demos.demos.iter().flat_map(|d| d.observations.iter());
    let normalizer = ObsNormalizer::from_observations(cfg.normalizer, all_obs);
    let mut data = Vec::with_capacity(demos.demos.len());
    for d in &demos.demos {
        let steps = d.steps();
        if steps > cfg.network.max_seq_len {
            return Err(LearnError::Demonstrations(format!(
                "a demonstration of {steps} steps exceeds network.max_seq_len {}",
                cfg.network.max_seq_len
            )));
        }
        let obs = Tensor::<3>::from_data(
            TensorData::new(normalizer.normalize_all(&d.observations), [1, steps, OBS_DIM]),
            &device,
        );
        let actions = d.actions.iter().flat_map(|a| a.iter().map(|&x| x as f32)).collect();
        let next = |k: usize| -> Vec<f64> {
            let mut v: Vec<f64> = d.observations.iter().skip(1).map(|o| o[k]).collect();
            let last = v.last().copied().unwrap_or(d.observations[0][k]);
            v.push(last);
            v
        };
        let rewards: Vec<f64> = next(6).iter().map(|fx| il.reward_gain * fx).collect();
        let costs = half_cycle_costs(&next(7), d.cycle_period(), cfg.cycle_detection.half_cycle_lag);
        data.push(DemoData {
            obs,
            actions,
            ret_r: continued_returns(&rewards, cfg.gamma),
            ret_c: continued_returns(&costs, cfg.gamma),
            steps,
        });
    }
    let mut agent = Agent::new(&cfg.network, cfg.seed, &device);
    let mut masks = MaskCache::new(cfg.network.bands(), &device);
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(cfg.seed, 11));
    let mut opt = [Adam::new(cfg.adam), Adam::new(cfg.adam), Adam::new(cfg.adam)];
    let mut chunks: Vec<(usize, usize, usize)> = Vec::new();
    for (i, d) in data.iter().enumerate() {
        let mut s = 0;
        while s < d.steps {
            let e = (s + il.chunk_steps).min(d.steps);
            chunks.push((i, s, e));
            s = e;
        }
    }
    let mut report = ImitationReport {
        demos: data.len(),
        steps: data.iter().map(|d| d.steps).sum(),
        bc_loss: Vec::with_capacity(il.epochs),
        reward_critic_loss: 0.0,
        cost_critic_loss: 0.0,
    };
    for _ in 0..il.epochs {
        chunks.shuffle(&mut rng);
        let (mut bc, mut lr_sum, mut lc_sum, mut weight) = (0.0, 0.0, 0.0, 0.0);
        for &(i, s, e) in &chunks {
            let d = &data[i];
            let len = e - s;
            let ctx = s.saturating_sub(window - 1);
            let x = d.obs.clone().narrow(1, ctx, e - ctx);
            let off = s - ctx;
            let mean = agent.policy.mean_sequence(x.clone(), &mut masks).narrow(1, off, len).reshape([len, ACT_DIM]);
            let target = Tensor::<2>::from_data(
                TensorData::new(d.actions[s * ACT_DIM..e * ACT_DIM].to_vec(), [len, ACT_DIM]),
                &device,
            );
            let l_bc = (mean - target).powi_scalar(2).mean();
            let mut total = l_bc.clone();
            let mut critic_losses = None;
            if il.critic_prefit {
                let vr = agent.reward_critic.value_sequence(x.clone(), &mut masks).narrow(1, off, len).reshape([len]);
                let vc = agent.cost_critic.value_sequence(x, &mut masks).narrow(1, off, len).reshape([len]);
                let l_vr = (vr - constant(&d.ret_r[s..e], &device)).powi_scalar(2).mean();
                let l_vc = (vc - constant(&d.ret_c[s..e], &device)).powi_scalar(2).mean();
                total = total + l_vr.clone() + l_vc.clone();
                critic_losses = Some((l_vr, l_vc));
            }
            let mut grads = total.backward();
            let g = GradientsParams::from_module(&mut grads, &agent.policy);
            let f = clip_factor(global_grad_norm(&agent.policy, &g), il.max_grad_norm);
            let Agent { policy, mut reward_critic, mut cost_critic, extra_cost_critics } = agent;
            let policy = opt[0].step(policy, g, f, il.lr);
            if let Some((l_vr, l_vc)) = critic_losses {
                let g = GradientsParams::from_module(&mut grads, &reward_critic);
                let f = clip_factor(global_grad_norm(&reward_critic, &g), il.max_grad_norm);
                reward_critic = opt[1].step(reward_critic, g, f, il.lr);
                let g = GradientsParams::from_module(&mut grads, &cost_critic);
                let f = clip_factor(global_grad_norm(&cost_critic, &g), il.max_grad_norm);
                cost_critic = opt[2].step(cost_critic, g, f, il.lr);
                lr_sum += l_vr.into_scalar::<f32>() as f64 * len as f64;
                lc_sum += l_vc.into_scalar::<f32>() as f64 * len as f64;
            }
            agent = Agent { policy, reward_critic, cost_critic, extra_cost_critics };
            let l = l_bc.into_scalar::<f32>() as f64;
            if !l.is_finite() {
                return Err(LearnError::NonFinite { what: "behaviour-cloning loss", episode: 0 });
            }
            bc += l * len as f64;
            weight += len as f64;
        }
        report.bc_loss.push(bc / weight);
        report.reward_critic_loss = lr_sum / weight;
        report.cost_critic_loss = lc_sum / weight;
    }
    let frame = ActionFrame { max_step_rad: demos.max_step_rad, control_rate_hz: demos.control_rate_hz };
    Ok((ModelSnapshot { network: cfg.network.clone(), normalizer, frame: Some(frame), agent }, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn continued_returns_of_a_constant_are_its_infinite_discounted_sum() {
        let g = continued_returns(&[0.2; 50], 0.9);
        for v in g {
            assert!((v - 2.0).abs() < 1e-12, "{v}");
        }
    }
}
