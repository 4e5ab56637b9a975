//! The PPO update of [`crate::ppo::ppo_update`] on the hand-written passes: same segments, same
//! shuffles, same losses, same clipping and Adam, with every network (policy, reward critic, one
//! cost critic per constraint) as a flat vector. Imitation's behaviour cloning and critic
//! pre-fit ([`crate::imitation`]) run on the same passes, clipping and Adam, one chunk at a time.

use crate::agent::{inference_device, Agent};
use crate::config::{PpoConfig, UpdateEngine};
use crate::error::LearnError;
use crate::imitation::{ImitationChunk, ImitationLosses};
use crate::native::level::{level, Level};
use crate::native::loss::{actor_loss, log_prob, mean_action_loss, value_loss, ActorTargets};
use crate::native::network::{Layout, NativeNet, NetDims, Tape};
use crate::net_config::NetworkConfig;
use crate::optim::{clip_factor, Adam, AdamConfig};
use crate::ppo::{
    approx_kl, plan_segments, EpisodeBatch, Optimizers, SegmentLosses, StatsTally, UpdateSettings, UpdateStats,
};
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use safeswim_core::{ACT_DIM, OBS_DIM};
use std::collections::BTreeMap;
use std::ops::Range;

/// Adam's moments of one network as flat vectors in its layout.
#[derive(Debug, Clone)]
struct FlatAdam {
    m: Vec<f32>,
    v: Vec<f32>,
    step: u64,
    config: AdamConfig,
}

impl FlatAdam {
    fn from_adam(adam: &Adam, layout: &Layout) -> Result<Self, String> {
        let (step, named) = adam.to_named().map_err(|e| e.to_string())?;
        let mut m = vec![0.0; layout.len()];
        let mut v = vec![0.0; layout.len()];
        for (name, at, shape) in layout.tensors() {
            let n: usize = shape.iter().product();
            // A parameter without moments yet starts from zero, as burn's first step does.
            if let (Some(mm), Some(vv)) = (named.get(&format!("m.{name}")), named.get(&format!("v.{name}"))) {
                if mm.data.len() == n && vv.data.len() == n {
                    m[at..at + n].copy_from_slice(&mm.data);
                    v[at..at + n].copy_from_slice(&vv.data);
                }
            }
        }
        Ok(FlatAdam { m, v, step, config: adam.config() })
    }

    fn to_adam(&self, layout: &Layout) -> Result<Adam, String> {
        let mut named = BTreeMap::new();
        for (kind, data) in [("m", &self.m), ("v", &self.v)] {
            for (name, t) in layout.unflatten(data) {
                let n = t.data.len();
                named.insert(format!("{kind}.{name}"), crate::nets::NamedTensor { shape: vec![n], data: t.data });
            }
        }
        Adam::from_named(self.config, self.step, &named, &inference_device())
    }

    /// One Adam step of `params` with `grad · scale`, in burn's `f32` arithmetic and order.
    fn step(&mut self, params: &mut [f32], grad: &[f32], scale: f64, lr: f64) {
        match level() {
            // SAFETY: `level` returns only levels the CPU runs.
            #[cfg(target_arch = "x86_64")]
            Level::Avx512 => unsafe { self.step_avx512(params, grad, scale, lr) },
            // SAFETY: as above.
            #[cfg(target_arch = "x86_64")]
            Level::Avx2 => unsafe { self.step_avx2(params, grad, scale, lr) },
            _ => self.step_impl(params, grad, scale, lr),
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn step_avx2(&mut self, params: &mut [f32], grad: &[f32], scale: f64, lr: f64) {
        self.step_impl(params, grad, scale, lr)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,avx512f,avx512bw,avx512dq,avx512vl")]
    fn step_avx512(&mut self, params: &mut [f32], grad: &[f32], scale: f64, lr: f64) {
        self.step_impl(params, grad, scale, lr)
    }

    #[inline(always)]
    fn step_impl(&mut self, params: &mut [f32], grad: &[f32], scale: f64, lr: f64) {
        self.step += 1;
        let c = self.config;
        let t = self.step as i32;
        let (b1, b2) = (c.beta1 as f32, c.beta2 as f32);
        let (ob1, ob2) = ((1.0 - c.beta1) as f32, (1.0 - c.beta2) as f32);
        let bc1 = (1.0 - c.beta1.powi(t)) as f32;
        let bc2 = (1.0 - c.beta2.powi(t)) as f32;
        let (eps, lr, scale) = (c.eps as f32, lr as f32, scale as f32);
        for i in 0..params.len() {
            let g = grad[i] * scale;
            let m = self.m[i] * b1 + g * ob1;
            let v = self.v[i] * b2 + g * g * ob2;
            self.m[i] = m;
            self.v[i] = v;
            let denom = (v / bc2).sqrt() + eps;
            params[i] -= m / bc1 / denom * lr;
        }
    }
}

/// What the pass over an episode gives the update.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodePass {
    /// `log π(a_t | window_t)`, `t < T`.
    pub logp: Vec<f64>,
    /// Reward-critic values, `t ≤ T`.
    pub values_r: Vec<f64>,
    /// Each cost critic's values, `t ≤ T`, in constraint order.
    pub values_c: Vec<Vec<f64>>,
}

/// One network with everything its part of a segment needs.
#[derive(Debug, Clone)]
struct Worker {
    net: NativeNet,
    tape: Tape,
    grad: Vec<f32>,
    d_out: Vec<f32>,
    adam: FlatAdam,
}

/// What a worker reports for a segment.
#[derive(Debug, Clone, Default)]
struct WorkerReport {
    loss: f64,
    step: f64,
    cycle: Option<f64>,
    log_ratio: Vec<f64>,
    grad_norm: f64,
    /// The policy's minibatch was over the KL limit and took no step.
    held: bool,
}

/// The hand-written update engine: layouts of the networks, their activation tapes and
/// gradient buffers, reused from update to update.
#[derive(Debug, Clone)]
pub struct NativeEngine {
    /// Sizes the configured policy and critics have, which the agent's must match.
    policy_dims: NetDims,
    critic_dims: NetDims,
    bands: Vec<usize>,
    threads: usize,
    /// Policy, reward critic, then the cost critics.
    workers: Option<Vec<Worker>>,
    eval_tape: Tape,
}

/// Which network a segment pass computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Policy,
    RewardCritic,
    /// The cost critic of constraint `i`.
    CostCritic(usize),
}

impl Role {
    /// The role of worker `k` (policy, reward critic, then the cost critics).
    fn of_worker(k: usize) -> Role {
        match k {
            0 => Role::Policy,
            1 => Role::RewardCritic,
            k => Role::CostCritic(k - 2),
        }
    }
}

impl NativeEngine {
    /// An engine for networks of `cfg`'s architecture, running the networks' passes on up to
    /// `threads` threads (results do not depend on it).
    pub fn new(cfg: &NetworkConfig, threads: usize) -> Self {
        let dims = |d_output, log_std| NetDims {
            d_input: OBS_DIM,
            d_model: cfg.d_model,
            n_heads: cfg.n_heads,
            d_ff: cfg.d_ff,
            head_hidden: cfg.head_hidden,
            d_output,
            log_std,
        };
        let bands = cfg.bands();
        NativeEngine {
            policy_dims: dims(ACT_DIM, true),
            critic_dims: dims(1, false),
            bands,
            threads: threads.max(1),
            workers: None,
            eval_tape: Tape::default(),
        }
    }

    /// Threads for one update (1–3 are used: the policy, the reward critic, the cost critics).
    pub fn set_threads(&mut self, threads: usize) {
        self.threads = threads.max(1);
    }

    /// Whether `agent`'s networks have exactly the tensors of this engine's layouts; the error
    /// says which tensor does not fit.
    pub fn check(&self, agent: &Agent) -> Result<(), String> {
        let mut nets = vec![
            (NativeNet::of_policy(&agent.policy, &self.bands)?, self.policy_dims),
            (NativeNet::of_critic(&agent.reward_critic, &self.bands)?, self.critic_dims),
        ];
        for critic in agent.cost_critics() {
            nets.push((NativeNet::of_critic(critic, &self.bands)?, self.critic_dims));
        }
        for (net, dims) in nets {
            if net.layout.dims() != dims {
                return Err(format!("network sizes {:?} differ from the configured {dims:?}", net.layout.dims()));
            }
        }
        Ok(())
    }

    /// `log π(a_t | window_t)` for `t < T` and every critic's values for `t ≤ T`, from one
    /// pass of each network over the `T + 1` normalised observations: what the update needs
    /// before it starts (the forward-only counterpart of the trainer's burn pass).
    pub fn evaluate(
        &mut self,
        agent: &Agent,
        observations: &[f32],
        actions: &[f32],
        t_len: usize,
    ) -> Result<EpisodePass, String> {
        let s = t_len + 1;
        let policy = NativeNet::of_policy(&agent.policy, &self.bands)?;
        if s > policy.max_positions() {
            return Err(format!("an episode of {s} observations is longer than network.max_seq_len"));
        }
        let tape = &mut self.eval_tape;
        let mean = policy.forward(observations, s, 0, tape)[..t_len * ACT_DIM].to_vec();
        let ls = policy.layout.log_std().unwrap_or(0);
        let mut z = vec![0.0; mean.len()];
        let logp = log_prob(&mean, &policy.params[ls..ls + ACT_DIM], actions, &mut z);
        let mut values = |critic: &crate::nets::Critic| -> Result<Vec<f64>, String> {
            let net = NativeNet::of_critic(critic, &self.bands)?;
            Ok(net.forward(observations, s, 0, tape).iter().map(|&v| f64::from(v)).collect())
        };
        let vr = values(&agent.reward_critic)?;
        let vc = agent.cost_critics().map(&mut values).collect::<Result<Vec<_>, _>>()?;
        Ok(EpisodePass { logp: logp.into_iter().map(f64::from).collect(), values_r: vr, values_c: vc })
    }

    /// Loads the agent's weights and the optimisers' moments into the workers.
    fn load(&mut self, agent: &Agent, opt: &Optimizers) -> Result<(), String> {
        let mut old = self.workers.take();
        let mut make = |i: usize, net: NativeNet, adam: &Adam| -> Result<Worker, String> {
            let (tape, d_out) = match old.as_mut().and_then(|w| w.get_mut(i)) {
                Some(w) => (std::mem::take(&mut w.tape), std::mem::take(&mut w.d_out)),
                None => (Tape::default(), Vec::new()),
            };
            let (grad, adam) = (vec![0.0; net.layout.len()], FlatAdam::from_adam(adam, &net.layout)?);
            Ok(Worker { grad, adam, net, tape, d_out })
        };
        if opt.cost_critics.len() != agent.cost_critic_count() {
            return Err(format!(
                "{} cost-critic optimisers for {} cost critics",
                opt.cost_critics.len(),
                agent.cost_critic_count()
            ));
        }
        let mut workers = vec![
            make(0, NativeNet::of_policy(&agent.policy, &self.bands)?, &opt.policy)?,
            make(1, NativeNet::of_critic(&agent.reward_critic, &self.bands)?, &opt.reward_critic)?,
        ];
        for (i, (critic, adam)) in agent.cost_critics().zip(&opt.cost_critics).enumerate() {
            workers.push(make(2 + i, NativeNet::of_critic(critic, &self.bands)?, adam)?);
        }
        self.workers = Some(workers);
        Ok(())
    }

    /// Writes the workers' weights and moments back into `agent` and `opt`.
    fn store(&self, agent: Agent, opt: &mut Optimizers) -> Result<Agent, String> {
        let agent = self.store_weights(agent)?;
        let w = self.workers.as_ref().ok_or("native engine holds no networks")?;
        opt.policy = w[0].adam.to_adam(&w[0].net.layout)?;
        opt.reward_critic = w[1].adam.to_adam(&w[1].net.layout)?;
        opt.cost_critics = w[2..].iter().map(|w| w.adam.to_adam(&w.net.layout)).collect::<Result<_, _>>()?;
        Ok(agent)
    }

    /// Writes the workers' weights back into `agent`.
    fn store_weights(&self, agent: Agent) -> Result<Agent, String> {
        let w = self.workers.as_ref().ok_or("native engine holds no networks")?;
        let weights = |k: usize| w[k].net.layout.unflatten(&w[k].net.params);
        let Agent { policy, reward_critic, cost_critic, extra_cost_critics } = agent;
        let agent = Agent {
            policy: crate::nets::load_params(policy, &weights(0))?,
            reward_critic: crate::nets::load_params(reward_critic, &weights(1))?,
            cost_critic: crate::nets::load_params(cost_critic, &weights(2))?,
            extra_cost_critics: extra_cost_critics
                .into_iter()
                .enumerate()
                .map(|(i, c)| crate::nets::load_params(c, &weights(3 + i)))
                .collect::<Result<_, _>>()?,
        };
        Ok(agent)
    }

    /// The update of [`crate::ppo::ppo_update`], computed by the hand-written passes. On an
    /// error (weights that do not fit the layout) `opt` is left as it was.
    pub fn update(
        &mut self,
        agent: Agent,
        opt: &mut Optimizers,
        batch: &EpisodeBatch,
        s: &UpdateSettings,
        rng: &mut ChaCha8Rng,
    ) -> Result<(Agent, UpdateStats), String> {
        check_targets(&agent, batch)?;
        if batch.is_empty() {
            return Ok((agent, UpdateStats::default()));
        }
        self.load(&agent, opt)?;
        let mut segments = plan_segments(batch.len(), batch.period, s.minibatch_steps);
        let mut tally = StatsTally::default();
        for epoch in 0..s.epochs {
            segments.shuffle(rng);
            let mut held = false;
            for seg in &segments {
                let (losses, log_ratio, norm_pi, policy_held) = self.train_segment(batch, seg.clone(), s, true);
                tally.segment(&losses, norm_pi, &log_ratio, &batch.upper[seg.clone()], s.clip_eps);
                held = policy_held;
                if held {
                    break;
                }
            }
            if tally.end_epoch(s, held, epoch + 1 == s.epochs) {
                break;
            }
        }
        Ok((self.store(agent, opt)?, tally.finish()))
    }

    /// Losses and gradients of one segment at the current weights, without a step: what the
    /// exactness tests compare with burn's autodiff. Gradients are by tensor name, per network.
    pub fn segment_gradients(
        &mut self,
        agent: &Agent,
        opt: &Optimizers,
        batch: &EpisodeBatch,
        seg: Range<usize>,
        s: &UpdateSettings,
    ) -> Result<(SegmentLosses, Vec<BTreeMap<String, crate::nets::NamedTensor>>), String> {
        check_targets(agent, batch)?;
        self.load(agent, opt)?;
        let (losses, ..) = self.train_segment(batch, seg, s, false);
        let w = self.workers.as_ref().ok_or("no networks")?;
        Ok((losses, w.iter().map(|w| w.net.layout.unflatten(&w.grad)).collect()))
    }

    /// Forward, loss and backward of every network on one segment, then (with `step`)
    /// clipping and Adam. Returns the losses, the actor's log-ratios, its gradient norm and
    /// whether the KL stop held the policy on this segment.
    fn train_segment(
        &mut self,
        batch: &EpisodeBatch,
        seg: Range<usize>,
        s: &UpdateSettings,
        step: bool,
    ) -> (SegmentLosses, Vec<f64>, f64, bool) {
        let Some(workers) = self.workers.as_mut() else {
            return (SegmentLosses::default(), Vec::new(), 0.0, false);
        };
        let ctx = seg.start.saturating_sub(s.window - 1);
        let x = &batch.observations[ctx * OBS_DIM..seg.end * OBS_DIM];
        let pass = Pass { x, s_len: seg.end - ctx, off: seg.start - ctx, seg: seg.clone(), batch, settings: s, step };
        let (wp, critics) = workers.split_first_mut().expect("the engine holds a policy");
        let (wr, wc) = critics.split_first_mut().expect("the engine holds a reward critic");
        let costs = |wc: &mut [Worker]| -> Vec<WorkerReport> {
            wc.iter_mut().enumerate().map(|(i, w)| pass.run(w, Role::of_worker(2 + i))).collect()
        };
        let (rp, rr, rc) = match self.threads {
            1 => (pass.run(wp, Role::Policy), pass.run(wr, Role::RewardCritic), costs(wc)),
            2 => std::thread::scope(|sc| {
                let h = sc.spawn(|| (pass.run(wr, Role::RewardCritic), costs(wc)));
                let rp = pass.run(wp, Role::Policy);
                let (rr, rc) = joined(h);
                (rp, rr, rc)
            }),
            _ => std::thread::scope(|sc| {
                let hr = sc.spawn(|| pass.run(wr, Role::RewardCritic));
                let hc = sc.spawn(|| costs(wc));
                let rp = pass.run(wp, Role::Policy);
                (rp, joined(hr), joined(hc))
            }),
        };
        let vc = rc.iter().map(|r| r.loss).sum();
        let losses = SegmentLosses { actor: rp.loss, step: rp.step, cycle: rp.cycle, vr: rr.loss, vc };
        (losses, rp.log_ratio, rp.grad_norm, rp.held)
    }
}

/// Imitation ([`crate::imitation`]) on the hand-written passes: [`begin_imitation`] loads the
/// networks with fresh Adam states, [`imitation_step`] trains on one chunk,
/// [`end_imitation`] writes the weights back.
///
/// [`begin_imitation`]: NativeEngine::begin_imitation
/// [`imitation_step`]: NativeEngine::imitation_step
/// [`end_imitation`]: NativeEngine::end_imitation
impl NativeEngine {
    /// Loads `agent`'s networks for imitation, each with a fresh Adam state of `adam` (as
    /// imitation's burn path starts from [`Adam::new`]).
    pub fn begin_imitation(&mut self, agent: &Agent, adam: AdamConfig) -> Result<(), String> {
        self.load(agent, &Optimizers::new(adam, agent.cost_critic_count()))
    }

    /// One imitation step on `chunk`: forward, loss and backward of the policy and, when the
    /// chunk carries returns, of the reward and (first) cost critic; then each network's own
    /// gradient-norm clip to `max_grad_norm` and Adam step of size `lr`, as in burn's path.
    /// Returns the losses at the weights before the step.
    pub fn imitation_step(
        &mut self,
        chunk: &ImitationChunk<'_>,
        lr: f64,
        max_grad_norm: Option<f64>,
    ) -> Result<ImitationLosses, String> {
        self.imitation_chunk(chunk, Some((lr, max_grad_norm)))
    }

    /// The networks after imitation, written back into `agent` (the one
    /// [`begin_imitation`](Self::begin_imitation) loaded).
    pub fn end_imitation(&mut self, agent: Agent) -> Result<Agent, String> {
        self.store_weights(agent)
    }

    /// Losses and gradients of one imitation chunk at `agent`'s weights, without a step: what
    /// the exactness tests compare with [`crate::imitation::chunk_gradients`]. Gradients are by
    /// tensor name, for the policy and, when the chunk carries returns, the reward and cost
    /// critic. The policy's `log_std` is in its set with a zero gradient (it is no input of the
    /// loss; burn's set leaves it out).
    pub fn imitation_gradients(
        &mut self,
        agent: &Agent,
        chunk: &ImitationChunk<'_>,
    ) -> Result<(ImitationLosses, Vec<BTreeMap<String, crate::nets::NamedTensor>>), String> {
        self.load(agent, &Optimizers::new(AdamConfig::default(), agent.cost_critic_count()))?;
        let losses = self.imitation_chunk(chunk, None)?;
        let w = self.workers.as_ref().ok_or("no networks")?;
        let trained = if chunk.returns.is_some() { 3 } else { 1 };
        Ok((losses, w[..trained].iter().map(|w| w.net.layout.unflatten(&w.grad)).collect()))
    }

    /// Forward, loss and backward of the networks `chunk` trains, then (with `step`: the
    /// learning rate and the clip) clipping and Adam.
    fn imitation_chunk(
        &mut self,
        chunk: &ImitationChunk<'_>,
        step: Option<(f64, Option<f64>)>,
    ) -> Result<ImitationLosses, String> {
        let workers = self.workers.as_mut().ok_or("native engine holds no networks")?;
        let (len, s_len) = (chunk.steps(), chunk.positions());
        if chunk.observations.len() != s_len * OBS_DIM || chunk.actions.len() != len * ACT_DIM || s_len < len {
            return Err(format!(
                "an imitation chunk of {} observation and {} action values with offset {}",
                chunk.observations.len(),
                chunk.actions.len(),
                chunk.offset
            ));
        }
        if s_len > workers[0].net.max_positions() {
            return Err(format!("a pass of {s_len} observations is longer than network.max_seq_len"));
        }
        let pass = |w: &mut Worker, target: Target<'_>| -> f64 {
            w.grad.iter_mut().for_each(|g| *g = 0.0);
            let out = w.net.forward(chunk.observations, s_len, chunk.offset, &mut w.tape);
            w.d_out.clear();
            w.d_out.resize(out.len(), 0.0);
            let loss = match target {
                Target::Actions(a) => mean_action_loss(out, a, &mut w.d_out),
                Target::Returns(r) => value_loss(out, r, &mut w.d_out),
            };
            // The policy's log-std is no input of the loss, so its gradient stays zero; Adam's
            // moments of it stay zero and its step is exactly 0, as burn's step without a
            // gradient leaves it.
            w.net.backward(&mut w.tape, &w.d_out, &mut w.grad);
            if let Some((lr, max_grad_norm)) = step {
                let norm = grad_norm(&w.grad);
                let Worker { net, grad, adam, .. } = w;
                adam.step(&mut net.params, grad, clip_factor(norm, max_grad_norm), lr);
            }
            loss
        };
        let mut losses =
            ImitationLosses { bc: pass(&mut workers[0], Target::Actions(chunk.actions)), vr: 0.0, vc: 0.0 };
        if let Some((returns_r, returns_c)) = chunk.returns {
            if returns_r.len() != len || returns_c.len() != len {
                return Err(format!("{} and {} returns for a chunk of {len} steps", returns_r.len(), returns_c.len()));
            }
            losses.vr = pass(&mut workers[1], Target::Returns(returns_r));
            losses.vc = pass(&mut workers[2], Target::Returns(returns_c));
        }
        Ok(losses)
    }
}

/// `‖g‖₂` in `f64` with eight partial sums, so that it vectorises: a single running sum is a
/// chain of dependent additions, which on imitation's many small steps cost about as much as
/// Adam. Both builds add in the same order, so the result does not depend on the CPU's vector
/// width. (The PPO update keeps its single sum, which its bit-exact histories were taken with.)
fn grad_norm(g: &[f32]) -> f64 {
    match level() {
        // SAFETY: `level` returns only levels the CPU runs.
        #[cfg(target_arch = "x86_64")]
        Level::Avx512 => unsafe { grad_norm_avx512(g) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Level::Avx2 => unsafe { grad_norm_avx2(g) },
        _ => grad_norm_impl(g),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn grad_norm_avx2(g: &[f32]) -> f64 {
    grad_norm_impl(g)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,avx512f,avx512bw,avx512dq,avx512vl")]
fn grad_norm_avx512(g: &[f32]) -> f64 {
    grad_norm_impl(g)
}

#[inline(always)]
fn grad_norm_impl(g: &[f32]) -> f64 {
    let mut lanes = [0.0f64; 8];
    let rows = g.chunks_exact(8);
    let rest = rows.remainder();
    for row in rows {
        for (acc, &x) in lanes.iter_mut().zip(row) {
            *acc += f64::from(x) * f64::from(x);
        }
    }
    let tail: f64 = rest.iter().map(|&x| f64::from(x) * f64::from(x)).sum();
    (lanes.iter().sum::<f64>() + tail).sqrt()
}

/// What an imitation pass fits its network's outputs to.
#[derive(Clone, Copy)]
enum Target<'a> {
    /// The demonstrated actions (behaviour cloning of the mean).
    Actions(&'a [f32]),
    /// Discounted returns (a critic's pre-fit).
    Returns(&'a [f64]),
}

/// The native engine when `cfg.update_engine` allows it and it fits `agent`'s networks, for
/// `what` (the PPO update, imitation); the choice and, for a fallback, its reason are logged.
/// Asking for `native` where it does not fit is an error.
pub fn select_engine(cfg: &PpoConfig, agent: &Agent, what: &str) -> crate::Result<Option<NativeEngine>> {
    if cfg.update_engine == UpdateEngine::Burn {
        tracing::info!("{what} engine: burn autodiff (update_engine = \"burn\")");
        return Ok(None);
    }
    let engine = NativeEngine::new(&cfg.network, 1);
    match engine.check(agent) {
        Ok(()) => {
            tracing::debug!("{what} engine: native (hand-written forward and backward passes)");
            Ok(Some(engine))
        }
        Err(reason) if cfg.update_engine == UpdateEngine::Native => {
            Err(LearnError::InvalidConfig { field: "update_engine", reason: format!("native does not fit: {reason}") })
        }
        Err(reason) => {
            tracing::warn!("{what} engine: burn autodiff, the native engine does not fit the networks: {reason}");
            Ok(None)
        }
    }
}

/// One cost target per cost critic, or an error saying what disagrees.
fn check_targets(agent: &Agent, batch: &EpisodeBatch) -> Result<(), String> {
    if batch.returns_c.len() == agent.cost_critic_count() {
        Ok(())
    } else {
        Err(format!("{} cost critics but {} cost targets", agent.cost_critic_count(), batch.returns_c.len()))
    }
}

/// A scoped thread's result, its panic carried on.
fn joined<T>(h: std::thread::ScopedJoinHandle<'_, T>) -> T {
    h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))
}

/// One segment's shared, read-only inputs.
struct Pass<'a> {
    x: &'a [f32],
    s_len: usize,
    off: usize,
    seg: Range<usize>,
    batch: &'a EpisodeBatch,
    settings: &'a UpdateSettings,
    step: bool,
}

impl Pass<'_> {
    fn run(&self, w: &mut Worker, role: Role) -> WorkerReport {
        let (b, s, seg) = (self.batch, self.settings, self.seg.clone());
        let len = seg.len();
        w.grad.iter_mut().for_each(|g| *g = 0.0);
        let out = w.net.forward(self.x, self.s_len, self.off, &mut w.tape);
        w.d_out.clear();
        w.d_out.resize(out.len(), 0.0);
        let mut report = WorkerReport::default();
        match role {
            Role::Policy => {
                let ls_at = w.net.layout.log_std().unwrap_or(0);
                let log_std = &w.net.params[ls_at..ls_at + ACT_DIM];
                let targets = ActorTargets {
                    actions: &b.actions[seg.start * ACT_DIM..seg.end * ACT_DIM],
                    logp_old: &b.logp_old[seg.clone()],
                    adv: &b.advantages[seg.clone()],
                    upper: &b.upper[seg.clone()],
                    clip_eps: s.clip_eps,
                    cycle: s.cycle.map(|(eps_p, alpha)| (eps_p, alpha, b.period)),
                    cycle_clip: s.cycle_clip,
                    entropy_coef: s.entropy_coef,
                };
                let o = actor_loss(out, log_std, &targets, &mut w.d_out, &mut w.grad[ls_at..ls_at + ACT_DIM]);
                // Past the KL limit the critics still learn from the minibatch; the policy does not.
                report.held = s.holds_minibatch(approx_kl(&o.log_ratio));
                report.loss = o.actor;
                report.step = o.step;
                report.cycle = o.cycle;
                report.log_ratio = o.log_ratio;
            }
            Role::RewardCritic | Role::CostCritic(_) => {
                let ret = match role {
                    Role::CostCritic(i) => &b.returns_c[i],
                    _ => &b.returns_r,
                };
                report.loss = value_loss(out, &ret[seg.clone()], &mut w.d_out);
            }
        }
        debug_assert_eq!(w.d_out.len(), len * if role == Role::Policy { ACT_DIM } else { 1 });
        w.net.backward(&mut w.tape, &w.d_out, &mut w.grad);
        if self.step && role == Role::Policy && !s.learn_std {
            // A zero gradient from the first step on: Adam's moments stay zero and the log-std
            // keeps its value, as burn's step without a gradient does. (Without a step the
            // gradient stays whole: it is what the exactness tests compare.)
            let ls_at = w.net.layout.log_std().unwrap_or(0);
            w.grad[ls_at..ls_at + ACT_DIM].iter_mut().for_each(|g| *g = 0.0);
        }
        report.grad_norm = w.grad.iter().map(|&g| f64::from(g) * f64::from(g)).sum::<f64>().sqrt();
        if self.step && !report.held {
            let lr = if role == Role::Policy { s.actor_lr } else { s.critic_lr };
            let factor = clip_factor(report.grad_norm, s.max_grad_norm);
            let Worker { net, grad, adam, .. } = w;
            adam.step(&mut net.params, grad, factor, lr);
        }
        report
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lane_split_gradient_norm_is_the_norm() {
        for n in [0usize, 1, 7, 8, 9, 100, 74_001] {
            let g: Vec<f32> = (0..n).map(|i| ((i * 37 % 101) as f32 - 50.0) * 1e-3).collect();
            let want = g.iter().map(|&x| f64::from(x) * f64::from(x)).sum::<f64>().sqrt();
            let got = grad_norm(&g);
            assert!((got - want).abs() <= 1e-12 * want.max(1e-300), "n = {n}: {got} vs {want}");
            assert_eq!(grad_norm_impl(&g), got, "n = {n}: the builds differ");
        }
    }
}
