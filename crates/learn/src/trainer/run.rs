//! The training loop: rollout → cost from `Fz` → λ → advantages → PPO update → checkpoint.
//!
//! [`Trainer`] is generic over nothing: each call of [`Trainer::run_episode`] takes the env
//! (`E: Env`), so the simulator and a real rig drive the same code. One episode is one update:
//!
//! 1. **rollout** with the current policy, actions `μ + σ·ε`, `ε` from the trainer's sampling
//!    RNG; the env seed of episode `k` is derived from the master seed and `k`;
//! 2. **cost**: the gait's cycle from the episode's joint commands and filtered `Fz`, held by
//!    the run's cycle tracker against unsupported jumps, and `c_t` ([`crate::rollout::cost`]),
//!    and each further constraint's per-step cost ([`crate::constraint`]);
//! 3. **λ**: one PID update per constraint from its episode's average cost (Lagrangian presets
//!    only; a constraint with an infinite limit keeps λ = 0), *before* the policy update, as
//!    OmniSafe's CPPOPID orders it;
//! 4. **values and old log-probabilities**: one banded pass of each network over the whole
//!    episode on the inference device;
//! 5. **advantages**, upper clip bounds and the **PPO update** ([`crate::ppo`]);
//! 6. the running normaliser folds in the episode's observations;
//! 7. every `eval_every` episodes, one mean-action episode of the updated policy on its own env
//!    seed stream ([`periodic_eval_env_seed`]), logged as `Eval/…`. The next training episode
//!    resets the env with its own seed, so the evaluation changes nothing that follows it.
//!
//! [`Trainer::save_checkpoint`] after an episode stores everything that determines the future —
//! weights, Adam moments, PID state, normaliser, both RNG positions, the episode counter — so
//! [`Trainer::resume`] continues bit for bit: all math is single-threaded `f32`/`f64` on the
//! CPU, and every random draw comes from a saved stream.

use crate::agent::{derive_seed, inference_device, training_device, Agent};
use crate::config::{AsymCondition, CostHandling, PpoConfig};
use crate::constraint::Constraint;
use crate::error::{LearnError, Result};
use crate::eval::inference_episode;
use crate::log::{ConstraintLog, EpisodeLog};
use crate::model::{ActionFrame, ModelSnapshot};
use crate::native::{select_engine, NativeEngine};
use crate::nets::params::{read_f32, read_f64};
use crate::nets::MaskCache;
use crate::normalize::ObsNormalizer;
use crate::pid::PidLagrangian;
use crate::ppo::loss::upper_bounds;
use crate::ppo::{ppo_update, EpisodeBatch, Optimizers, UpdateSettings, UpdateStats};
use crate::rollout::advantage::AdvantageSettings;
use crate::rollout::{
    combine_advantages, constraint_costs, mean_cost, AdvantageInputs, Advantages, CostModel, EpisodeCost, RolloutBuffer,
};
use crate::runner::PolicyRunner;
use burn::module::Module;
use burn::tensor::{Tensor, TensorData};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use safeswim_core::cycle::CycleTracker;
use safeswim_core::{Env, JointPair, ACT_DIM, OBS_DIM};
use std::path::Path;
use std::time::Instant;

const STREAM_SAMPLE: u64 = 21;
const STREAM_SHUFFLE: u64 = 22;
const STREAM_ENV: u64 = 23;
const STREAM_PERIODIC_EVAL: u64 = 24;

/// How training starts.
#[derive(Debug, Clone)]
pub enum Initialization {
    /// Seeded random weights and an identity normaliser (`il_init = false`).
    Scratch,
    /// The imitation-learned model (`il_init = true`); its architecture must match the config.
    Imitation(Box<ModelSnapshot>),
}

/// The env seed of episode `episode` of a run with master seed `seed`.
pub fn episode_env_seed(seed: u64, episode: u64) -> u64 {
    derive_seed(derive_seed(seed, STREAM_ENV), episode)
}

/// The env seed of the mean-action evaluation after episode `episode` (0-based) of a run with
/// master seed `seed`.
pub fn periodic_eval_env_seed(seed: u64, episode: u64) -> u64 {
    derive_seed(derive_seed(seed, STREAM_PERIODIC_EVAL), episode)
}

/// A training run in progress.
#[derive(Debug)]
pub struct Trainer {
    pub(super) cfg: PpoConfig,
    pub(super) agent: Agent,
    pub(super) opt: Optimizers,
    /// One multiplier per constraint, in [`Self::constraints`] order.
    pub(super) pids: Vec<PidLagrangian>,
    pub(super) constraints: Vec<Constraint>,
    pub(super) normalizer: ObsNormalizer,
    pub(super) frame: Option<ActionFrame>,
    pub(super) rng_sample: ChaCha8Rng,
    pub(super) rng_shuffle: ChaCha8Rng,
    pub(super) episode: u64,
    pub(super) masks_train: MaskCache,
    pub(super) masks_infer: MaskCache,
    pub(super) cost_model: CostModel,
    /// The run's accepted cycle, which a training episode's estimate must convince to jump.
    pub(super) cycle_tracker: CycleTracker,
    pub(super) buffer: RolloutBuffer,
    /// The hand-written update engine, when the config selects it and it fits the networks.
    pub(super) native: Option<NativeEngine>,
}

impl Trainer {
    /// A run at episode 0.
    ///
    /// Fails when the config is invalid, when `il_init` and the initialisation disagree, or
    /// when the imitated model's architecture differs from `cfg.network`.
    pub fn new(cfg: PpoConfig, init: Initialization) -> Result<Self> {
        cfg.validate()?;
        let (agent, normalizer, frame) = match (cfg.il_init, init) {
            (false, Initialization::Scratch) => {
                (Agent::new(&cfg.network, cfg.seed, &training_device()), ObsNormalizer::identity(cfg.normalizer), None)
            }
            (true, Initialization::Imitation(m)) => {
                if m.network != cfg.network {
                    return Err(LearnError::InvalidConfig {
                        field: "network",
                        reason: "differs from the architecture of the imitation checkpoint".into(),
                    });
                }
                let mut n = m.normalizer.clone();
                n.mode = cfg.normalizer;
                (m.agent, n, m.frame)
            }
            (true, Initialization::Scratch) => {
                return Err(LearnError::InvalidConfig {
                    field: "il_init",
                    reason: "is true but no imitation checkpoint was given".into(),
                })
            }
            (false, Initialization::Imitation(_)) => {
                return Err(LearnError::InvalidConfig {
                    field: "il_init",
                    reason: "is false but an imitation checkpoint was given".into(),
                })
            }
        };
        let mut rng_sample = ChaCha8Rng::seed_from_u64(derive_seed(cfg.seed, STREAM_SAMPLE));
        rng_sample.set_stream(STREAM_SAMPLE);
        let mut rng_shuffle = ChaCha8Rng::seed_from_u64(derive_seed(cfg.seed, STREAM_SHUFFLE));
        rng_shuffle.set_stream(STREAM_SHUFFLE);
        let constraints = cfg.constraint_set();
        let agent = agent.with_cost_critics(&cfg.network, cfg.seed, constraints.len(), &training_device());
        let opt = Optimizers::new(cfg.adam, constraints.len());
        let pids = constraints.iter().map(|c| PidLagrangian::new(c.pid)).collect();
        Self::assemble(
            cfg.clone(),
            agent,
            opt,
            pids,
            normalizer,
            frame,
            rng_sample,
            rng_shuffle,
            0,
            CycleTracker::default(),
        )
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn assemble(
        cfg: PpoConfig,
        agent: Agent,
        opt: Optimizers,
        pids: Vec<PidLagrangian>,
        normalizer: ObsNormalizer,
        frame: Option<ActionFrame>,
        rng_sample: ChaCha8Rng,
        rng_shuffle: ChaCha8Rng,
        episode: u64,
        cycle_tracker: CycleTracker,
    ) -> Result<Self> {
        let bands = cfg.network.bands();
        let cost_model = CostModel::new(cfg.cycle_detection, cfg.fallback_period_steps);
        let native = select_engine(&cfg, &agent, "PPO update")?;
        let constraints = cfg.constraint_set();
        Ok(Trainer {
            constraints,
            native,
            masks_train: MaskCache::new(bands.clone(), &training_device()),
            masks_infer: MaskCache::new(bands, &inference_device()),
            cost_model,
            cycle_tracker,
            buffer: RolloutBuffer::with_capacity(512),
            cfg,
            agent,
            opt,
            pids,
            normalizer,
            frame,
            rng_sample,
            rng_shuffle,
            episode,
        })
    }

    /// Threads one update may use (the native engine runs the policy, the reward critic and
    /// the cost critics side by side; 1 by default). Results do not depend on it.
    pub fn set_update_threads(&mut self, threads: usize) {
        if let Some(e) = self.native.as_mut() {
            e.set_threads(threads);
        }
    }

    /// Which engine computes the updates: `"native"` or `"burn"`.
    pub fn update_engine(&self) -> &'static str {
        if self.native.is_some() {
            "native"
        } else {
            "burn"
        }
    }

    /// The configuration of the run.
    pub fn config(&self) -> &PpoConfig {
        &self.cfg
    }

    /// Episodes completed (the index of the next one).
    pub fn episode(&self) -> u64 {
        self.episode
    }

    /// True once `config().episodes` episodes are done.
    pub fn finished(&self) -> bool {
        self.episode >= self.cfg.episodes
    }

    /// The current multiplier λ of the first (lift) constraint.
    pub fn lambda(&self) -> f64 {
        self.pids[0].lambda()
    }

    /// Every constraint's current multiplier, in config order.
    pub fn lambdas(&self) -> Vec<f64> {
        self.pids.iter().map(PidLagrangian::lambda).collect()
    }

    /// The run's constraints, lift first.
    pub fn constraints(&self) -> &[Constraint] {
        &self.constraints
    }

    /// The current model (networks and normaliser).
    pub fn model(&self) -> ModelSnapshot {
        ModelSnapshot {
            network: self.cfg.network.clone(),
            normalizer: self.normalizer.clone(),
            frame: self.frame,
            agent: self.agent.clone(),
        }
    }

    fn check_env(&mut self, spec: &safeswim_core::EnvSpec) -> Result<()> {
        let frame = ActionFrame { max_step_rad: spec.max_step, control_rate_hz: spec.control_rate_hz };
        match &self.frame {
            Some(f) => f.check(&frame)?,
            None => self.frame = Some(frame),
        }
        if spec.episode_steps + 1 > self.cfg.network.max_seq_len {
            return Err(LearnError::EnvSpec(format!(
                "episodes of {} steps need network.max_seq_len ≥ {}",
                spec.episode_steps,
                spec.episode_steps + 1
            )));
        }
        if (spec.control_rate_hz - self.cfg.cycle_detection.sample_rate_hz).abs() > 1e-9 {
            return Err(LearnError::EnvSpec(format!(
                "control rate {} Hz differs from cycle_detection.sample_rate_hz {}",
                spec.control_rate_hz, self.cfg.cycle_detection.sample_rate_hz
            )));
        }
        Ok(())
    }

    /// Runs one episode and its update; returns its log record.
    pub fn run_episode<E: Env>(&mut self, env: &mut E) -> Result<EpisodeLog> {
        let spec = env.spec();
        self.check_env(&spec)?;
        self.expect_phase_clock_cycle(&spec);
        let k = self.episode;
        let t0 = Instant::now();

        // 1. Rollout.
        let randomized = self.rollout(env, &spec, k)?;
        let t_len = self.buffer.len();
        let time_rollout_s = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();

        // 2. Cost.
        let costs = self.episode_costs()?;

        // 3. λ, one per constraint.
        let pid = self.update_multipliers(&costs.averages, k)?;

        // 4. Values and old log-probabilities in one pass per network.
        let old = self.old_pass(k)?;

        // 5. Advantages and update.
        let update = self.update_policy(old, &costs, &pid.lambdas, k)?;

        // 6. Normaliser, counter, log.
        self.normalizer.update(&self.buffer.observations);
        self.episode += 1;
        let (entropy, policy_std) = self.policy_spread()?;
        let time_update_s = t1.elapsed().as_secs_f64();

        // 7. Periodic deterministic evaluation.
        let eval = self.periodic_eval(env, k)?;
        let constraints = self.constraint_logs(&costs, &pid, &eval.avg_costs);
        let (cost, stats) = (&costs.lift, &update.stats);
        Ok(EpisodeLog {
            episode: k,
            ep_ret: self.buffer.episode_return(),
            ep_cost: cost.total(),
            ep_avg_cost: costs.averages[0], // the lift's, `cost.average()`
            ep_len: t_len,
            lagrange_multiplier: pid.lambdas[0],
            cycle_length: cost.period_steps,
            raw_cycle_length: cost.raw_period_steps,
            cycle_confidence: cost.confidence,
            cycle_closure_rad: cost.closure_error_rad,
            cycle_frequency_hz: cost.frequency_hz,
            cycle_detected: cost.detected,
            pid_error: pid.errors[0],
            pid_terms: pid.terms[0],
            eval_ep_ret: eval.ep_ret,
            eval_ep_cost: eval.ep_cost,
            eval_ep_avg_cost: eval.ep_avg_cost,
            eval_cycle_length: eval.cycle_length,
            loss_pi: stats.loss_actor,
            loss_step: stats.loss_step,
            loss_cycle: stats.loss_cycle,
            loss_reward_critic: stats.loss_vr,
            loss_cost_critic: stats.loss_vc,
            clip_fraction: stats.clip_fraction,
            high_clip_fraction: update.high_clip_fraction,
            approx_kl: stats.approx_kl,
            kl_max: stats.kl_max,
            kl_over_share: stats.kl_over_share,
            stopped_early: stats.stopped_early,
            epochs: stats.epochs,
            entropy,
            policy_std,
            grad_norm: stats.grad_norm_actor,
            actor_lr: update.actor_lr,
            time_rollout_s,
            time_update_s,
            constraints,
            randomized,
        })
    }

    /// Seeds the cycle tracker with the phase clock's period before the first episode, so a jump needs evidence.
    fn expect_phase_clock_cycle(&mut self, spec: &safeswim_core::EnvSpec) {
        if self.cycle_tracker.accepted.is_none() && spec.phase_clock_hz > 0.0 {
            self.cycle_tracker.accepted = Some(spec.control_rate_hz / spec.phase_clock_hz);
        }
    }

    /// Stage 1: plays episode `k` with actions `μ + σ·ε` into the buffer; returns what the env randomised.
    fn rollout<E: Env>(&mut self, env: &mut E, spec: &safeswim_core::EnvSpec, k: u64) -> Result<Vec<(String, f64)>> {
        let mut runner = PolicyRunner::new(&self.agent.policy, self.normalizer.clone(), self.cfg.network.bands())?;
        let std = runner.action_std();
        let env_err = |step, source| LearnError::Env { episode: k, step, source };
        let mut obs = env.reset(episode_env_seed(self.cfg.seed, k)).map_err(|e| env_err(0, e))?;
        let randomized = env.episode_params();
        self.buffer.start(obs.to_array());
        for step in 0..spec.episode_steps {
            let mean = runner
                .mean_action(&obs)
                .map_err(|_| LearnError::NonFinite { what: "policy mean action", episode: k })?;
            let mut a = [0.0; ACT_DIM];
            for i in 0..ACT_DIM {
                let eps: f64 = StandardNormal.sample(&mut self.rng_sample);
                a[i] = mean[i] + std[i] * eps;
            }
            let action = JointPair::new(a[0].clamp(-1.0, 1.0), a[1].clamp(-1.0, 1.0));
            let s = env.step(action).map_err(|e| env_err(step, e))?;
            self.buffer.push(a, &s);
            obs = s.observation;
            if s.terminated || s.truncated {
                break;
            }
        }
        let t_len = self.buffer.len();
        if t_len == 0 {
            return Err(LearnError::EnvSpec("the env ended the episode before its first step".into()));
        }
        Ok(randomized)
    }

    /// Stage 2: the lift's cost over the tracked cycle, and every constraint's per-step and average cost.
    fn episode_costs(&mut self) -> Result<EpisodeCosts> {
        let lift = self.cost_model.evaluate_tracked(&self.buffer.fz, &self.buffer.commands, &mut self.cycle_tracker);
        let per_step = constraint_costs(&self.constraints, &lift, &self.buffer.efforts).map_err(LearnError::EnvSpec)?;
        let averages: Vec<f64> = per_step.iter().map(|c| mean_cost(c)).collect();
        Ok(EpisodeCosts { lift, per_step, averages })
    }

    /// Stage 3: each constraint's λ, a PID update in Lagrangian runs and 0 elsewhere or where it cannot bind.
    fn update_multipliers(&mut self, averages: &[f64], k: u64) -> Result<Multipliers> {
        let mut lambdas = Vec::with_capacity(averages.len());
        let mut errors = Vec::with_capacity(averages.len());
        let mut terms = Vec::with_capacity(averages.len());
        for ((pid, c), &avg) in self.pids.iter_mut().zip(&self.constraints).zip(averages) {
            let (lambda, error, contributions) = match self.cfg.cost_handling {
                _ if !c.is_active() => (0.0, f64::NAN, [f64::NAN; 3]),
                CostHandling::Lagrangian => {
                    let terms = pid
                        .update(avg, c.limit)
                        .map_err(|_| LearnError::NonFinite { what: "average cost", episode: k })?;
                    (terms.lambda, terms.error, terms.contributions)
                }
                _ => (0.0, avg - c.limit, [f64::NAN; 3]),
            };
            lambdas.push(lambda);
            errors.push(error);
            terms.push(contributions);
        }
        Ok(Multipliers { lambdas, errors, terms })
    }

    /// Stage 4: old log-probabilities and every critic's values, one pass per network; all must be finite.
    fn old_pass(&mut self, k: u64) -> Result<OldPass> {
        let t_len = self.buffer.len();
        let obs_norm = self.normalizer.normalize_all(&self.buffer.observations);
        let actions: Vec<f32> = self.buffer.actions.iter().flat_map(|a| a.iter().map(|&x| x as f32)).collect();
        let (logp, values_r, values_c) = match self.native.as_mut() {
            Some(engine) => {
                let pass = engine
                    .evaluate(&self.agent, &obs_norm, &actions, t_len)
                    .map_err(|reason| LearnError::InvalidConfig { field: "update_engine", reason })?;
                (pass.logp, pass.values_r, pass.values_c)
            }
            None => self.evaluate_episode(&obs_norm, &actions, t_len)?,
        };
        if !(logp.iter().chain(&values_r).chain(values_c.iter().flatten()).all(|v| v.is_finite())) {
            return Err(LearnError::NonFinite { what: "log-probability or value", episode: k });
        }
        Ok(OldPass { observations: obs_norm, actions, logp, values_r, values_c })
    }

    /// Stage 5: advantages, clip bounds and the PPO update of episode `k`, which replaces the agent.
    fn update_policy(&mut self, old: OldPass, costs: &EpisodeCosts, lambdas: &[f64], k: u64) -> Result<PolicyUpdate> {
        let adv = self.advantages(&costs.per_step, &old, lambdas);
        let (upper, high_clip_fraction) = self.clip_bounds(&adv, k);
        let batch = EpisodeBatch {
            observations: old.observations,
            actions: old.actions,
            logp_old: old.logp,
            advantages: adv.actor,
            upper,
            returns_r: adv.returns_r,
            returns_c: adv.returns_c,
            period: costs.lift.period_steps,
        };
        let settings = UpdateSettings::at_episode(&self.cfg, k);
        // A module clone shares its tensors: this costs nothing.
        let agent = self.agent.clone();
        let (agent, stats) = match self.native.as_mut() {
            Some(engine) => match engine.update(agent, &mut self.opt, &batch, &settings, &mut self.rng_shuffle) {
                Ok(done) => done,
                Err(reason) => return Err(LearnError::InvalidConfig { field: "update_engine", reason }),
            },
            None => ppo_update(agent, &mut self.opt, &batch, &settings, &mut self.masks_train, &mut self.rng_shuffle)?,
        };
        self.agent = agent;
        if !(stats.loss_actor.is_finite() && stats.loss_vr.is_finite() && stats.loss_vc.is_finite()) {
            return Err(LearnError::NonFinite { what: "loss", episode: k });
        }
        Ok(PolicyUpdate { stats, high_clip_fraction, actor_lr: settings.actor_lr })
    }

    /// The actor's and the clip's advantages and the critics' targets, under the run's cost handling.
    fn advantages(&self, costs: &[Vec<f64>], old: &OldPass, lambdas: &[f64]) -> Advantages {
        combine_advantages(
            AdvantageInputs {
                rewards: &self.buffer.rewards,
                costs,
                values_r: &old.values_r,
                values_c: &old.values_c,
                terminated: self.buffer.terminated,
            },
            AdvantageSettings {
                cost_handling: self.cfg.cost_handling,
                penalty_coef: self.cfg.penalty_coef,
                gamma: self.cfg.gamma,
                gae_lambda: self.cfg.gae_lambda,
                sum_norm: self.cfg.sum_norm,
            },
            lambdas,
        )
    }

    /// Each step's upper ratio bound at episode `k`, and the share of steps above `1 + ε`.
    fn clip_bounds(&self, adv: &Advantages, k: u64) -> (Vec<f64>, f64) {
        let (cond_r, cond_c) = match self.cfg.asym_condition {
            AsymCondition::Raw => (&adv.reward_raw, &adv.cost_raw),
            AsymCondition::Normalized => (&adv.reward_norm, &adv.cost_norm),
        };
        // The clip widens only where no constraint that can bind is harmed.
        let cond_c: Vec<&[f64]> =
            cond_c.iter().zip(&self.constraints).filter(|(_, c)| c.is_active()).map(|(a, _)| &a[..]).collect();
        let c = &self.cfg;
        let upper = upper_bounds(c.step_clip, c.clip_eps, c.clip_eps_hi, k, c.ep_warm, cond_r, &cond_c);
        let high = upper.iter().filter(|&&u| u > 1.0 + c.clip_eps).count() as f64 / self.buffer.len() as f64;
        (upper, high)
    }

    /// The policy's entropy and mean action std, from its log-std.
    fn policy_spread(&self) -> Result<(f64, f64)> {
        let log_std = read_f32(self.agent.policy.log_std.val(), "the policy's log-std")?;
        let entropy = log_std.iter().map(|&l| l as f64 + 0.5 * (crate::nets::policy::LN_2PI + 1.0)).sum();
        let policy_std = log_std.iter().map(|&l| (l as f64).exp()).sum::<f64>() / log_std.len().max(1) as f64;
        Ok((entropy, policy_std))
    }

    /// Stage 7: every `eval_every` episodes, a mean-action episode on its own env seed; NaN otherwise.
    fn periodic_eval<E: Env>(&mut self, env: &mut E, k: u64) -> Result<PeriodicEval> {
        if self.cfg.eval_every > 0 && self.episode.is_multiple_of(self.cfg.eval_every) {
            let mut runner = PolicyRunner::new(&self.agent.policy, self.normalizer.clone(), self.cfg.network.bands())?;
            let trace =
                inference_episode(&mut runner, env, periodic_eval_env_seed(self.cfg.seed, k)).map_err(|e| match e {
                    LearnError::Env { step, source, .. } => LearnError::Env { episode: k, step, source },
                    other => other,
                })?;
            let c = self.cost_model.evaluate(&trace.fz, &trace.commands);
            let all = constraint_costs(&self.constraints, &c, &trace.efforts).map_err(LearnError::EnvSpec)?;
            let averages: Vec<f64> = all.iter().map(|c| mean_cost(c)).collect();
            Ok(PeriodicEval {
                ep_ret: trace.episode_reward,
                ep_cost: c.total(),
                ep_avg_cost: averages[0],
                cycle_length: c.period_steps as f64,
                avg_costs: averages,
            })
        } else {
            Ok(PeriodicEval {
                ep_ret: f64::NAN,
                ep_cost: f64::NAN,
                ep_avg_cost: f64::NAN,
                cycle_length: f64::NAN,
                avg_costs: vec![f64::NAN; self.constraints.len()],
            })
        }
    }

    /// One log entry per constraint, when the run has more than the lift.
    fn constraint_logs(&self, costs: &EpisodeCosts, pid: &Multipliers, eval_avg_costs: &[f64]) -> Vec<ConstraintLog> {
        if self.constraints.len() > 1 {
            (0..self.constraints.len())
                .map(|i| ConstraintLog {
                    name: self.constraints[i].name.clone(),
                    ep_cost: costs.per_step[i].iter().sum(),
                    ep_avg_cost: costs.averages[i],
                    lagrange_multiplier: pid.lambdas[i],
                    pid_error: pid.errors[i],
                    pid_terms: pid.terms[i],
                    eval_ep_avg_cost: eval_avg_costs[i],
                })
                .collect()
        } else {
            Vec::new()
        }
    }

    /// `log π(a_t | window_t)` for `t < T` and every critic's values for `t ≤ T`, from one pass
    /// of each network over the episode.
    #[allow(clippy::type_complexity)]
    fn evaluate_episode(
        &mut self,
        obs_norm: &[f32],
        actions: &[f32],
        t_len: usize,
    ) -> Result<(Vec<f64>, Vec<f64>, Vec<Vec<f64>>)> {
        let dev = inference_device();
        let x = Tensor::<3>::from_data(TensorData::new(obs_norm.to_vec(), [1, t_len + 1, OBS_DIM]), &dev);
        let policy = self.agent.policy.valid();
        let mean = policy.mean_sequence(x.clone(), &mut self.masks_infer).narrow(1, 0, t_len).reshape([t_len, ACT_DIM]);
        let a = Tensor::<2>::from_data(TensorData::new(actions.to_vec(), [t_len, ACT_DIM]), &dev);
        let logp = read_f64(policy.log_prob(mean, a), "log-probabilities")?;
        let vr = self.agent.reward_critic.valid().value_sequence(x.clone(), &mut self.masks_infer).reshape([t_len + 1]);
        let mut vc = Vec::with_capacity(self.agent.cost_critic_count());
        for critic in self.agent.cost_critics() {
            let v = critic.valid().value_sequence(x.clone(), &mut self.masks_infer).reshape([t_len + 1]);
            vc.push(read_f64(v, "cost values")?);
        }
        Ok((logp, read_f64(vr, "reward values")?, vc))
    }

    /// Runs episodes until `config().episodes` are done, writing a checkpoint to `checkpoint`
    /// (if given) after every episode and handing each log record to `on_episode`.
    pub fn train<E: Env>(
        &mut self,
        env: &mut E,
        checkpoint: Option<&Path>,
        mut on_episode: impl FnMut(&EpisodeLog),
    ) -> Result<()> {
        while !self.finished() {
            let log = self.run_episode(env)?;
            if let Some(p) = checkpoint {
                self.save_checkpoint(p)?;
            }
            on_episode(&log);
        }
        Ok(())
    }
}

/// Every constraint's costs of one episode, lift first.
struct EpisodeCosts {
    /// The lift's half-cycle cost and the cycle it was computed over.
    lift: EpisodeCost,
    /// Each constraint's cost per step.
    per_step: Vec<Vec<f64>>,
    /// Each constraint's average cost per step.
    averages: Vec<f64>,
}

/// The λ stage's outcome, one entry per constraint.
struct Multipliers {
    lambdas: Vec<f64>,
    /// The PID's error (NaN for a constraint that cannot bind).
    errors: Vec<f64>,
    /// The PID's P, I and D contributions (NaN where no PID runs).
    terms: Vec<[f64; 3]>,
}

/// One episode in the networks' terms, and the pre-update networks' pass over it.
struct OldPass {
    /// Normalised observations, row-major `(T + 1) × OBS_DIM`.
    observations: Vec<f32>,
    /// Sampled actions, row-major `T × ACT_DIM`.
    actions: Vec<f32>,
    /// `log π_old(a_t | window_t)` for `t < T`.
    logp: Vec<f64>,
    /// Reward critic values for `t ≤ T`.
    values_r: Vec<f64>,
    /// Each cost critic's values for `t ≤ T`.
    values_c: Vec<Vec<f64>>,
}

/// What one PPO update reports.
struct PolicyUpdate {
    stats: UpdateStats,
    /// Share of steps whose upper clip bound was widened.
    high_clip_fraction: f64,
    /// The actor's learning rate of the update.
    actor_lr: f64,
}

/// The periodic mean-action evaluation after an episode; NaN where none ran.
struct PeriodicEval {
    ep_ret: f64,
    ep_cost: f64,
    ep_avg_cost: f64,
    cycle_length: f64,
    /// Each constraint's average cost.
    avg_costs: Vec<f64>,
}
