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
//! context, in an order drawn from the config's seed, through the same banded pass as PPO. Each
//! network's gradient is clipped to its own global norm `max_grad_norm`, then stepped by its own
//! Adam (fresh at the start, step size `lr`).
//!
//! **Engine.** `update_engine` picks it as for the PPO update: `auto` (the default) and
//! `native` run the hand-written passes of [`crate::native`] (the policy's forward and
//! backward with the mean-action MSE of [`crate::native::loss::mean_action_loss`], the critics'
//! with the value MSE, flat-vector Adam), `burn` runs burn's autodiff, the reference. The two
//! agree to floating-point reassociation: `tests/native_imitation.rs` holds one chunk's losses
//! and every parameter's gradient to burn's to 1e-5 relative, and checks that whole imitations
//! on either engine clone the demonstrations alike and that the native one is deterministic.
//! Their models are not bit-identical (the rounding differs), so neither is anything trained
//! from them.

use crate::agent::{derive_seed, training_device, Agent};
use crate::config::PpoConfig;
use crate::error::{LearnError, Result};
use crate::model::{ActionFrame, ModelSnapshot};
use crate::native::{select_engine, NativeEngine};
use crate::nets::{collect_grads, MaskCache, NamedTensor};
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
use std::collections::BTreeMap;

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

/// One minibatch of imitation: a chunk of one demonstration with the steps of context its
/// first window needs, in the networks' terms. Both engines take it:
/// [`chunk_gradients`] (burn) and [`crate::native::NativeEngine::imitation_step`].
#[derive(Debug, Clone, Copy)]
pub struct ImitationChunk<'a> {
    /// Normalised observations of the pass, row-major `(offset + steps) × OBS_DIM`: the
    /// context first, then the chunk's own steps.
    pub observations: &'a [f32],
    /// Position in the pass of the chunk's first step (`min(start, W − 1)`).
    pub offset: usize,
    /// Demonstrated actions of the chunk's steps, row-major `steps × ACT_DIM`.
    pub actions: &'a [f32],
    /// The critics' targets of the chunk's steps (reward return, cost return); `None` without
    /// the critic pre-fit.
    pub returns: Option<(&'a [f64], &'a [f64])>,
}

impl ImitationChunk<'_> {
    /// Steps whose losses count.
    pub fn steps(&self) -> usize {
        self.actions.len() / ACT_DIM
    }

    /// Positions of the pass (context and steps).
    pub fn positions(&self) -> usize {
        self.observations.len() / OBS_DIM
    }
}

/// The losses of one imitation chunk.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ImitationLosses {
    /// `L_BC`, the mean-action MSE.
    pub bc: f64,
    /// Reward-critic MSE (0 without pre-fit).
    pub vr: f64,
    /// Cost-critic MSE (0 without pre-fit).
    pub vc: f64,
}

struct DemoData {
    /// Normalised observations, row-major `steps × OBS_DIM`.
    obs: Vec<f32>,
    actions: Vec<f32>,
    ret_r: Vec<f64>,
    ret_c: Vec<f64>,
    steps: usize,
}

impl DemoData {
    /// Steps `s..e` with `W − 1` steps of context (fewer at the start).
    fn chunk(&self, s: usize, e: usize, window: usize, critics: bool) -> ImitationChunk<'_> {
        let ctx = s.saturating_sub(window - 1);
        ImitationChunk {
            observations: &self.obs[ctx * OBS_DIM..e * OBS_DIM],
            offset: s - ctx,
            actions: &self.actions[s * ACT_DIM..e * ACT_DIM],
            returns: critics.then(|| (&self.ret_r[s..e], &self.ret_c[s..e])),
        }
    }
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

/// burn's graph of one chunk's losses.
struct ChunkGraph {
    total: Tensor<1>,
    bc: Tensor<1>,
    critics: Option<(Tensor<1>, Tensor<1>)>,
}

fn chunk_graph(agent: &Agent, chunk: &ImitationChunk<'_>, masks: &mut MaskCache) -> ChunkGraph {
    let device = masks.device().clone();
    let (len, off) = (chunk.steps(), chunk.offset);
    let x =
        Tensor::<3>::from_data(TensorData::new(chunk.observations.to_vec(), [1, chunk.positions(), OBS_DIM]), &device);
    let mean = agent.policy.mean_sequence(x.clone(), masks).narrow(1, off, len).reshape([len, ACT_DIM]);
    let target = Tensor::<2>::from_data(TensorData::new(chunk.actions.to_vec(), [len, ACT_DIM]), &device);
    let bc = (mean - target).powi_scalar(2).mean();
    let Some((ret_r, ret_c)) = chunk.returns else {
        return ChunkGraph { total: bc.clone(), bc, critics: None };
    };
    let vr = agent.reward_critic.value_sequence(x.clone(), masks).narrow(1, off, len).reshape([len]);
    let vc = agent.cost_critic.value_sequence(x, masks).narrow(1, off, len).reshape([len]);
    let l_vr = (vr - constant(ret_r, &device)).powi_scalar(2).mean();
    let l_vc = (vc - constant(ret_c, &device)).powi_scalar(2).mean();
    ChunkGraph { total: bc.clone() + l_vr.clone() + l_vc.clone(), bc, critics: Some((l_vr, l_vc)) }
}

fn scalar(t: Tensor<1>) -> f64 {
    t.into_scalar::<f32>() as f64
}

/// Losses and burn-autodiff gradients of one chunk at `agent`'s weights, without a step: the
/// reference the native engine's exactness tests compare with. Gradients are by tensor name
/// (module path), for the policy and, when the chunk carries returns, the reward and cost
/// critic; the policy's `log_std` has none (the loss does not depend on it).
pub fn chunk_gradients(
    agent: &Agent,
    chunk: &ImitationChunk<'_>,
    masks: &mut MaskCache,
) -> (ImitationLosses, Vec<BTreeMap<String, NamedTensor>>) {
    let g = chunk_graph(agent, chunk, masks);
    let mut grads = g.total.backward();
    let g_pi = GradientsParams::from_module(&mut grads, &agent.policy);
    let mut out = vec![collect_grads(&agent.policy, &g_pi)];
    let mut losses = ImitationLosses { bc: scalar(g.bc), vr: 0.0, vc: 0.0 };
    if let Some((l_vr, l_vc)) = g.critics {
        for critic in [&agent.reward_critic, &agent.cost_critic] {
            let gc = GradientsParams::from_module(&mut grads, critic);
            out.push(collect_grads(critic, &gc));
        }
        (losses.vr, losses.vc) = (scalar(l_vr), scalar(l_vc));
    }
    (losses, out)
}

/// The engine imitation trains on, holding the networks between chunks.
enum Engine {
    /// The hand-written passes, with the burn modules the weights go back into at the end.
    Native(NativeEngine, Agent),
    /// burn's autodiff, the reference.
    Burn { agent: Agent, masks: MaskCache, opt: [Adam; 3] },
}

impl Engine {
    /// One step on `chunk`; the losses are those before it.
    fn step(self, chunk: &ImitationChunk<'_>, il: &ImitationConfig) -> Result<(Self, ImitationLosses)> {
        match self {
            Engine::Native(mut engine, agent) => {
                let l = engine
                    .imitation_step(chunk, il.lr, il.max_grad_norm)
                    .map_err(|reason| LearnError::InvalidConfig { field: "update_engine", reason })?;
                Ok((Engine::Native(engine, agent), l))
            }
            Engine::Burn { agent, mut masks, mut opt } => {
                let g = chunk_graph(&agent, chunk, &mut masks);
                let mut grads = g.total.backward();
                // Each network is clipped to its own global norm, as in the PPO update.
                let gp = GradientsParams::from_module(&mut grads, &agent.policy);
                let f = clip_factor(global_grad_norm(&agent.policy, &gp), il.max_grad_norm);
                let Agent { policy, mut reward_critic, mut cost_critic, extra_cost_critics } = agent;
                let policy = opt[0].step(policy, gp, f, il.lr);
                let mut l = ImitationLosses::default();
                if let Some((l_vr, l_vc)) = g.critics {
                    let g = GradientsParams::from_module(&mut grads, &reward_critic);
                    let f = clip_factor(global_grad_norm(&reward_critic, &g), il.max_grad_norm);
                    reward_critic = opt[1].step(reward_critic, g, f, il.lr);
                    let g = GradientsParams::from_module(&mut grads, &cost_critic);
                    let f = clip_factor(global_grad_norm(&cost_critic, &g), il.max_grad_norm);
                    cost_critic = opt[2].step(cost_critic, g, f, il.lr);
                    (l.vr, l.vc) = (scalar(l_vr), scalar(l_vc));
                }
                l.bc = scalar(g.bc);
                let agent = Agent { policy, reward_critic, cost_critic, extra_cost_critics };
                Ok((Engine::Burn { agent, masks, opt }, l))
            }
        }
    }

    /// The trained networks.
    fn finish(self) -> Result<Agent> {
        match self {
            Engine::Native(mut engine, agent) => engine
                .end_imitation(agent)
                .map_err(|reason| LearnError::InvalidConfig { field: "update_engine", reason }),
            Engine::Burn { agent, .. } => Ok(agent),
        }
    }
}

/// Behaviour cloning (and critic pre-fit) from `demos`, with networks, normaliser mode, window
/// and seed from `cfg`, on the engine `cfg.update_engine` picks (the native one by default).
/// Returns the model every IL-initialised preset starts from.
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
            obs: normalizer.normalize_all(&d.observations),
            actions,
            ret_r: continued_returns(&rewards, cfg.gamma),
            ret_c: continued_returns(&costs, cfg.gamma),
            steps,
        });
    }
    let agent = Agent::new(&cfg.network, cfg.seed, &device);
    let mut engine = match select_engine(cfg, &agent, "imitation")? {
        Some(mut native) => {
            native
                .begin_imitation(&agent, cfg.adam)
                .map_err(|reason| LearnError::InvalidConfig { field: "update_engine", reason })?;
            Engine::Native(native, agent)
        }
        None => Engine::Burn {
            agent,
            masks: MaskCache::new(cfg.network.bands(), &device),
            opt: [Adam::new(cfg.adam), Adam::new(cfg.adam), Adam::new(cfg.adam)],
        },
    };
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(cfg.seed, 11));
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
            let len = (e - s) as f64;
            let (next, l) = engine.step(&data[i].chunk(s, e, window, il.critic_prefit), il)?;
            engine = next;
            if !l.bc.is_finite() {
                return Err(LearnError::NonFinite { what: "behaviour-cloning loss", episode: 0 });
            }
            bc += l.bc * len;
            lr_sum += l.vr * len;
            lc_sum += l.vc * len;
            weight += len;
        }
        report.bc_loss.push(bc / weight);
        report.reward_critic_loss = lr_sum / weight;
        report.cost_critic_loss = lc_sum / weight;
    }
    let agent = engine.finish()?;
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
