//! One PPO update on one episode: epochs over cycle-aligned minibatch segments, each trained
//! with one causal banded pass per network.
//!
//! Per segment `[s, e)` the pass runs over observations `[max(0, s − W + 1), e)`: the `W − 1`
//! steps before `s` are context only, so every step's output equals the single-window output
//! the rollout used (see [`crate::nets::mask`]). One backward pass of
//! `L_actor + L_Vr + Σ_i L_Vc_i` gives the gradients of the (disjoint) networks — the policy,
//! the reward critic and one cost critic per constraint; each is clipped to its own global norm
//! and stepped by its own Adam.

use crate::agent::Agent;
use crate::config::{CycleClip, KlStop, PolicyStd};
use crate::error::Result;
use crate::nets::params::read_f64;
use crate::nets::{collect_grads, MaskCache, NamedTensor};
use crate::optim::{clip_factor, global_grad_norm, Adam};
use crate::ppo::loss::{approx_kl, clip_fraction, constant, cycle_surrogate, step_surrogate};
use burn::optim::GradientsParams;
use burn::tensor::{Device, Tensor, TensorData};
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use safeswim_core::{ACT_DIM, OBS_DIM};
use std::collections::BTreeMap;
use std::ops::Range;

/// The numbers of the update that do not depend on the episode.
#[derive(Debug, Clone, Copy)]
pub struct UpdateSettings {
    /// Observation window `W`.
    pub window: usize,
    /// Epochs.
    pub epochs: usize,
    /// Target minibatch length (steps).
    pub minibatch_steps: usize,
    /// Lower clip ε.
    pub clip_eps: f64,
    /// Blend the cycle loss (`Some((ε_p, α))`) or not.
    pub cycle: Option<(f64, f64)>,
    /// The cycle loss's trust region.
    pub cycle_clip: CycleClip,
    /// Entropy bonus coefficient.
    pub entropy_coef: f64,
    /// Train the policy's log-std (else it keeps its value).
    pub learn_std: bool,
    /// Early stop on approximate KL.
    pub target_kl: Option<f64>,
    /// Where the KL stop looks.
    pub kl_stop: KlStop,
    /// Actor step size of this update.
    pub actor_lr: f64,
    /// Critic step size.
    pub critic_lr: f64,
    /// Global-norm gradient limit.
    pub max_grad_norm: Option<f64>,
}

impl UpdateSettings {
    /// The settings `cfg` asks for at its first update.
    pub fn from_config(cfg: &crate::config::PpoConfig) -> Self {
        Self::at_episode(cfg, 0)
    }

    /// The settings `cfg` asks for at the update of episode `episode` (0-based): those of the
    /// first update with the actor's learning rate at that point of its schedule.
    pub fn at_episode(cfg: &crate::config::PpoConfig, episode: u64) -> Self {
        UpdateSettings {
            window: cfg.network.window,
            epochs: cfg.epochs,
            minibatch_steps: cfg.minibatch_steps,
            clip_eps: cfg.clip_eps,
            cycle: cfg.cycle_loss.then_some((cfg.cycle_eps, cfg.cycle_alpha)),
            cycle_clip: cfg.cycle_clip,
            entropy_coef: cfg.entropy_coef,
            learn_std: cfg.policy_std == PolicyStd::Learned,
            target_kl: cfg.target_kl,
            kl_stop: cfg.kl_stop,
            actor_lr: cfg.actor_lr_at(episode),
            critic_lr: cfg.critic_lr,
            max_grad_norm: cfg.max_grad_norm,
        }
    }

    /// The KL above which a minibatch does not step the policy and ends the update:
    /// `1.5 × target_kl` with the per-minibatch stop (Stable-Baselines3's factor), else none.
    pub fn minibatch_kl_limit(&self) -> Option<f64> {
        match self.kl_stop {
            KlStop::Minibatch => self.target_kl.map(|k| 1.5 * k),
            KlStop::Epoch => None,
        }
    }

    /// Whether a minibatch whose KL from the old policy is `kl` is held: no policy step on it,
    /// and the update ends after it.
    pub fn holds_minibatch(&self, kl: f64) -> bool {
        self.minibatch_kl_limit().is_some_and(|limit| kl > limit)
    }

    /// The epoch-mean KL that ends the update after its epoch (the per-epoch stop), else none.
    fn epoch_kl_limit(&self) -> Option<f64> {
        match self.kl_stop {
            KlStop::Epoch => self.target_kl,
            KlStop::Minibatch => None,
        }
    }
}

/// A minibatch KL above this counts as a large step in [`UpdateStats::kl_over_share`]: a value
/// fixed apart from any stop's threshold, so learners with different stops compare.
pub const KL_LARGE: f64 = 0.05;

/// What one episode contributes to its update.
#[derive(Debug, Clone)]
pub struct EpisodeBatch {
    /// Normalised observations `o_0..o_T`, row-major `(T + 1) × OBS_DIM`.
    pub observations: Vec<f32>,
    /// Sampled actions, row-major `T × ACT_DIM`.
    pub actions: Vec<f32>,
    /// `log π_old(a_t | window_t)`.
    pub logp_old: Vec<f64>,
    /// Actor advantage (`Ā^r` or `A^λ`).
    pub advantages: Vec<f64>,
    /// Upper clip bound `1 + ε⁺_t` per step.
    pub upper: Vec<f64>,
    /// Reward-critic targets.
    pub returns_r: Vec<f64>,
    /// Each cost critic's targets, in constraint order.
    pub returns_c: Vec<Vec<f64>>,
    /// Detected cycle length `H`.
    pub period: usize,
}

impl EpisodeBatch {
    /// Number of transitions `T`.
    pub fn len(&self) -> usize {
        self.logp_old.len()
    }

    /// True for an episode without transitions.
    pub fn is_empty(&self) -> bool {
        self.logp_old.is_empty()
    }
}

/// Statistics of one update, averaged over the minibatches it ran.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct UpdateStats {
    /// Actor loss `α L_step + (1 − α) L_cyc − c_H·H`.
    pub loss_actor: f64,
    /// Step surrogate.
    pub loss_step: f64,
    /// Cycle surrogate (0 when off or no whole cycle).
    pub loss_cycle: f64,
    /// Reward-critic MSE.
    pub loss_vr: f64,
    /// Cost-critics' MSE, summed over the constraints.
    pub loss_vc: f64,
    /// Fraction of steps with a clipped ratio.
    pub clip_fraction: f64,
    /// Mean approximate KL of the last epoch run.
    pub approx_kl: f64,
    /// Largest minibatch KL of the update (each measured before that minibatch's step).
    pub kl_max: f64,
    /// Share of the update's minibatches whose KL exceeds [`KL_LARGE`].
    pub kl_over_share: f64,
    /// The KL stop ended the update before its last epoch.
    pub stopped_early: bool,
    /// Epochs run (fewer than configured after a KL early stop).
    pub epochs: usize,
    /// Mean actor gradient norm before clipping.
    pub grad_norm_actor: f64,
    /// Minibatch steps taken.
    pub minibatches: usize,
}

/// Contiguous minibatch segments: `max(1, round(target / H))` whole cycles each from the first
/// step; a remainder shorter than half a segment joins the last segment.
pub fn plan_segments(steps: usize, period: usize, target: usize) -> Vec<Range<usize>> {
    if steps == 0 {
        return Vec::new();
    }
    let period = period.max(1);
    let cycles = ((target as f64 / period as f64).round() as usize).max(1);
    let len = cycles * period;
    let mut out = Vec::new();
    let mut s = 0;
    while s < steps {
        let e = (s + len).min(steps);
        out.push(s..e);
        s = e;
    }
    if out.len() >= 2 && out.last().is_some_and(|r| 2 * r.len() < len) {
        let tail = out.pop().unwrap_or(0..0);
        if let Some(prev) = out.last_mut() {
            prev.end = tail.end;
        }
    }
    out
}

/// One optimiser per network.
#[derive(Debug, Clone)]
pub struct Optimizers {
    /// Policy.
    pub policy: Adam,
    /// Reward critic.
    pub reward_critic: Adam,
    /// Each cost critic, in constraint order.
    pub cost_critics: Vec<Adam>,
}

impl Optimizers {
    /// Fresh optimisers for a policy, a reward critic and `cost_critics` cost critics.
    pub fn new(cfg: crate::optim::AdamConfig, cost_critics: usize) -> Self {
        Optimizers {
            policy: Adam::new(cfg),
            reward_critic: Adam::new(cfg),
            cost_critics: (0..cost_critics).map(|_| Adam::new(cfg)).collect(),
        }
    }
}

fn scalar(t: Tensor<1>) -> f64 {
    t.into_scalar::<f32>() as f64
}

/// Loss values of one segment (the terms of [`UpdateStats`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SegmentLosses {
    /// `α L_step + (1 − α) L_cyc − c_H·H` (just `L_step − c_H·H` without a whole cycle).
    pub actor: f64,
    /// Step surrogate.
    pub step: f64,
    /// Cycle surrogate, when the segment holds a whole cycle and the loss is on.
    pub cycle: Option<f64>,
    /// Reward-critic MSE.
    pub vr: f64,
    /// Cost-critics' MSE, summed over the constraints.
    pub vc: f64,
}

/// The running sums of an update, segment by segment and epoch by epoch; both engines keep
/// their statistics with it.
#[derive(Debug, Clone, Default)]
pub struct StatsTally {
    stats: UpdateStats,
    clipped_steps: f64,
    steps: f64,
    kl_sum: f64,
    epoch_segments: usize,
    kl_over: usize,
}

impl StatsTally {
    /// Adds one trained segment: its losses, the actor's gradient norm and its log-ratios with
    /// their upper clip bounds. Returns the segment's approximate KL.
    pub fn segment(
        &mut self,
        losses: &SegmentLosses,
        grad_norm_actor: f64,
        log_ratio: &[f64],
        upper: &[f64],
        eps: f64,
    ) -> f64 {
        let ratio: Vec<f64> = log_ratio.iter().map(|l| l.exp()).collect();
        self.clipped_steps += clip_fraction(&ratio, eps, upper) * ratio.len() as f64;
        self.steps += ratio.len() as f64;
        let kl = approx_kl(log_ratio);
        self.kl_sum += kl;
        self.epoch_segments += 1;
        self.kl_over += usize::from(kl > KL_LARGE);
        let st = &mut self.stats;
        st.kl_max = st.kl_max.max(kl);
        st.loss_actor += losses.actor;
        st.loss_step += losses.step;
        st.loss_cycle += losses.cycle.unwrap_or(0.0);
        st.loss_vr += losses.vr;
        st.loss_vc += losses.vc;
        st.grad_norm_actor += grad_norm_actor;
        st.minibatches += 1;
        kl
    }

    /// Closes an epoch; true when the update stops here: the minibatch stop fired during it
    /// (`held`), or its mean approximate KL exceeds the per-epoch limit. `last`: the epoch was
    /// the configured last one anyway.
    pub fn end_epoch(&mut self, s: &UpdateSettings, held: bool, last: bool) -> bool {
        self.stats.epochs += 1;
        self.stats.approx_kl = self.kl_sum / self.epoch_segments.max(1) as f64;
        self.kl_sum = 0.0;
        self.epoch_segments = 0;
        let stop = held || s.epoch_kl_limit().is_some_and(|k| self.stats.approx_kl > k);
        self.stats.stopped_early = stop && (held || !last);
        stop
    }

    /// The statistics: sums over minibatches turned into means.
    pub fn finish(self) -> UpdateStats {
        let mut st = self.stats;
        let m = st.minibatches.max(1) as f64;
        for v in [
            &mut st.loss_actor,
            &mut st.loss_step,
            &mut st.loss_cycle,
            &mut st.loss_vr,
            &mut st.loss_vc,
            &mut st.grad_norm_actor,
        ] {
            *v /= m;
        }
        st.clip_fraction = if self.steps > 0.0 { self.clipped_steps / self.steps } else { 0.0 };
        st.kl_over_share = self.kl_over as f64 / st.minibatches.max(1) as f64;
        st
    }
}

/// The loss tensors of one segment, still attached to the graph.
struct SegmentGraph {
    total: Tensor<1>,
    actor: Tensor<1>,
    step: Tensor<1>,
    cycle: Option<Tensor<1>>,
    vr: Tensor<1>,
    vc: Vec<Tensor<1>>,
    log_ratio: Vec<f64>,
}

impl SegmentGraph {
    fn losses(&self) -> SegmentLosses {
        SegmentLosses {
            actor: scalar(self.actor.clone().detach()),
            step: scalar(self.step.clone().detach()),
            cycle: self.cycle.clone().map(|l| scalar(l.detach())),
            vr: scalar(self.vr.clone().detach()),
            vc: self.vc.iter().map(|l| scalar(l.clone().detach())).sum(),
        }
    }
}

/// Forward pass and losses of every network on segment `seg`.
fn segment_graph(
    agent: &Agent,
    obs_all: &Tensor<3>,
    batch: &EpisodeBatch,
    seg: &Range<usize>,
    s: &UpdateSettings,
    masks: &mut MaskCache,
) -> Result<SegmentGraph> {
    let device = obs_all.device();
    let (start, len) = (seg.start, seg.len());
    let ctx = start.saturating_sub(s.window - 1);
    let x = obs_all.clone().narrow(1, ctx, seg.end - ctx);
    let off = start - ctx;
    let c = |v: &[f64]| constant(&v[seg.clone()], &device);

    // Actor.
    let mean = agent.policy.mean_sequence(x.clone(), masks).narrow(1, off, len).reshape([len, ACT_DIM]);
    let actions = Tensor::<2>::from_data(
        TensorData::new(batch.actions[start * ACT_DIM..seg.end * ACT_DIM].to_vec(), [len, ACT_DIM]),
        &device,
    );
    let logp = agent.policy.log_prob(mean, actions);
    let logp_old = c(&batch.logp_old);
    let l_step = step_surrogate(logp.clone(), logp_old.clone(), c(&batch.advantages), s.clip_eps, c(&batch.upper));
    let log_ratio = read_f64(logp.clone().detach() - logp_old.clone(), "log-ratios")?;
    let (l_actor, l_cyc) = match s.cycle {
        Some((eps_p, alpha)) => {
            match cycle_surrogate(logp, logp_old, &batch.advantages[seg.clone()], batch.period, eps_p, s.cycle_clip) {
                Some(l_cyc) => (l_step.clone().mul_scalar(alpha) + l_cyc.clone().mul_scalar(1.0 - alpha), Some(l_cyc)),
                None => (l_step.clone(), None),
            }
        }
        None => (l_step.clone(), None),
    };
    let l_actor =
        if s.entropy_coef != 0.0 { l_actor - agent.policy.entropy().mul_scalar(s.entropy_coef) } else { l_actor };

    // Critics.
    let vr = agent.reward_critic.value_sequence(x.clone(), masks).narrow(1, off, len).reshape([len]);
    let l_vr = (vr - c(&batch.returns_r)).powi_scalar(2).mean();
    let mut l_vc = Vec::with_capacity(batch.returns_c.len());
    for (critic, returns) in agent.cost_critics().zip(&batch.returns_c) {
        let vc = critic.value_sequence(x.clone(), masks).narrow(1, off, len).reshape([len]);
        l_vc.push((vc - c(returns)).powi_scalar(2).mean());
    }
    let total = l_vc.iter().fold(l_actor.clone() + l_vr.clone(), |t, l| t + l.clone());
    Ok(SegmentGraph { total, actor: l_actor, step: l_step, cycle: l_cyc, vr: l_vr, vc: l_vc, log_ratio })
}

fn episode_observations(batch: &EpisodeBatch, device: &Device) -> Tensor<3> {
    Tensor::<3>::from_data(TensorData::new(batch.observations.clone(), [1, batch.len() + 1, OBS_DIM]), device)
}

/// Losses and burn-autodiff gradients of one segment at `agent`'s weights, without a step: the
/// reference the native engine's exactness tests compare with. Gradients are by tensor name
/// (module path), for the policy, the reward critic and each cost critic, in that order.
pub fn segment_gradients(
    agent: &Agent,
    batch: &EpisodeBatch,
    seg: Range<usize>,
    s: &UpdateSettings,
    masks: &mut MaskCache,
) -> Result<(SegmentLosses, Vec<BTreeMap<String, NamedTensor>>)> {
    let device: Device = masks.device().clone();
    let g = segment_graph(agent, &episode_observations(batch, &device), batch, &seg, s, masks)?;
    let losses = g.losses();
    let mut grads = g.total.backward();
    let g_pi = GradientsParams::from_module(&mut grads, &agent.policy);
    let g_vr = GradientsParams::from_module(&mut grads, &agent.reward_critic);
    let mut out = vec![collect_grads(&agent.policy, &g_pi), collect_grads(&agent.reward_critic, &g_vr)];
    for critic in agent.cost_critics() {
        let g_vc = GradientsParams::from_module(&mut grads, critic);
        out.push(collect_grads(critic, &g_vc));
    }
    Ok((losses, out))
}

/// Runs the update with burn's autodiff; returns the trained agent and its statistics.
///
/// `agent` lives on the training (autodiff) device; `rng` orders the minibatches.
pub fn ppo_update(
    mut agent: Agent,
    opt: &mut Optimizers,
    batch: &EpisodeBatch,
    s: &UpdateSettings,
    masks: &mut MaskCache,
    rng: &mut ChaCha8Rng,
) -> Result<(Agent, UpdateStats)> {
    let device: Device = masks.device().clone();
    if opt.cost_critics.len() != agent.cost_critic_count() || batch.returns_c.len() != agent.cost_critic_count() {
        return Err(crate::LearnError::InvalidConfig {
            field: "constraints",
            reason: format!(
                "{} cost critics, {} cost-critic optimisers and {} cost targets",
                agent.cost_critic_count(),
                opt.cost_critics.len(),
                batch.returns_c.len()
            ),
        });
    }
    if batch.is_empty() {
        return Ok((agent, UpdateStats::default()));
    }
    let obs_all = episode_observations(batch, &device);
    let mut segments = plan_segments(batch.len(), batch.period, s.minibatch_steps);
    let mut tally = StatsTally::default();
    for epoch in 0..s.epochs {
        segments.shuffle(rng);
        let mut held = false;
        for seg in &segments {
            let g = segment_graph(&agent, &obs_all, batch, seg, s, masks)?;
            let losses = g.losses();
            let mut grads = g.total.backward();
            let mut g_pi = GradientsParams::from_module(&mut grads, &agent.policy);
            if !s.learn_std {
                // No gradient: Adam leaves the parameter as it is.
                g_pi.remove::<1>(agent.policy.log_std.id);
            }
            let g_vr = GradientsParams::from_module(&mut grads, &agent.reward_critic);
            let g_vc: Vec<_> = agent.cost_critics().map(|c| GradientsParams::from_module(&mut grads, c)).collect();
            let norm_pi = global_grad_norm(&agent.policy, &g_pi);
            let norm_vr = global_grad_norm(&agent.reward_critic, &g_vr);
            let norm_vc: Vec<f64> = agent.cost_critics().zip(&g_vc).map(|(c, g)| global_grad_norm(c, g)).collect();
            let kl = tally.segment(&losses, norm_pi, &g.log_ratio, &batch.upper[seg.clone()], s.clip_eps);
            held = s.holds_minibatch(kl);
            let Agent { policy, reward_critic, cost_critic, extra_cost_critics } = agent;
            let clip = |n| clip_factor(n, s.max_grad_norm);
            // One optimiser per cost critic, checked above.
            let mut steps = opt.cost_critics.iter_mut().zip(g_vc).zip(norm_vc);
            let mut step_cost = |critic| match steps.next() {
                Some(((adam, g), n)) => adam.step(critic, g, clip(n), s.critic_lr),
                None => critic,
            };
            let cost_critic = step_cost(cost_critic);
            let extra_cost_critics = extra_cost_critics.into_iter().map(&mut step_cost).collect();
            // Past the KL limit the critics still learn from the minibatch; the policy does not.
            let policy = if held { policy } else { opt.policy.step(policy, g_pi, clip(norm_pi), s.actor_lr) };
            agent = Agent {
                policy,
                reward_critic: opt.reward_critic.step(reward_critic, g_vr, clip(norm_vr), s.critic_lr),
                cost_critic,
                extra_cost_critics,
            };
            if held {
                break;
            }
        }
        if tally.end_epoch(s, held, epoch + 1 == s.epochs) {
            break;
        }
    }
    Ok((agent, tally.finish()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_are_whole_cycles_from_the_start_and_cover_the_episode() {
        // H = 40, target 60 → 2 cycles (80 steps) per segment: 4×80 + 40 → 40 ≥ 80/2 stays.
        let s = plan_segments(360, 40, 60);
        assert_eq!(s, vec![0..80, 80..160, 160..240, 240..320, 320..360]);
        // H = 33 → 66-step segments; the 30-step remainder joins the last one.
        let s = plan_segments(360, 33, 60);
        assert_eq!(s.len(), 5);
        assert_eq!(s.last().unwrap().clone(), 264..360);
        assert!(s.iter().all(|r| r.start % 66 == 0));
        // A cycle longer than the episode: one segment.
        assert_eq!(plan_segments(50, 80, 60), vec![0..50]);
    }
}
