//! Every hyperparameter of the learner, in one TOML-serialisable [`PpoConfig`].
//!
//! A method of the paper is four *knobs* on this one config ([`CostHandling`], [`StepClip`],
//! `cycle_loss`, `il_init`); [`crate::preset::Preset`] sets them and nothing else, so all
//! presets share every other number. Each field documents its meaning, unit and default; any
//! field may be omitted from a TOML file and takes its default.
//!
//! ```
//! use safeswim_learn::config::{PpoConfig, CostHandling};
//! let cfg: PpoConfig = toml::from_str("cost_handling = \"penalty\"\nepochs = 4").unwrap();
//! assert_eq!(cfg.cost_handling, CostHandling::Penalty);
//! assert_eq!(cfg.epochs, 4);
//! assert_eq!(cfg.clip_eps, 0.2);
//! cfg.validate().unwrap();
//! ```

use crate::constraint::{self, Constraint, ConstraintConfig};
use crate::error::{LearnError, Result};
use crate::imitation::ImitationConfig;
use crate::net_config::NetworkConfig;
use crate::normalize::NormalizerMode;
use crate::optim::AdamConfig;
use crate::pid::PidConfig;
use safeswim_core::randomize::Randomization;
use safeswim_core::spectrum::CycleDetectionConfig;
use serde::{Deserialize, Serialize};

/// Knob 1: what the learner does with the lift cost.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CostHandling {
    /// Plain PPO: the actor sees the reward advantage only (the cost critic is still trained
    /// and the cost still logged).
    Ignore,
    /// Reward shaping `r ← r − penalty_coef · c` (the paper's PPO-Penalty, coefficient 0.5).
    Penalty,
    /// PID Lagrangian: `A^λ = Ā^r − λ Ā^c` with λ from [`crate::pid::PidLagrangian`].
    Lagrangian,
}

/// Knob 2: the ratio clip of the step-wise surrogate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepClip {
    /// `[1 − ε, 1 + ε]` at every step.
    Symmetric,
    /// `[1 − ε, 1 + ε_hi]` at every step (CPPO-PID-H).
    FixedHigh,
    /// `[1 − ε, 1 + ε_hi]` where `A^r_t > 0 ∧ A^c_t ≤ 0 ∧ episode ≥ ep_warm`, else symmetric
    /// (ACPPO-PID).
    Conditional,
}

/// Which advantages decide the conditional clip's `A^r_t > 0 ∧ A^c_t ≤ 0`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AsymCondition {
    /// The GAE advantages before normalisation: whether a step was better than its critic
    /// expected, in absolute terms (default; the paper contrasts its "genuinely advantageous"
    /// selection with the batch-relative normalised advantages).
    Raw,
    /// The episode-normalised advantages `Ā^r`, `Ā^c`.
    Normalized,
}

/// The trust region of the cycle surrogate: which steps of a cycle stop pulling its geometric
/// ratio `ρ̃_p`. With `x_t = log ρ_t`, `s_t = sign(A_t)` and `S_p = sign(Ā_p)`, a step enters
/// `log ρ̃_p` as (see [`crate::ppo::loss`] and docs/decisions.md):
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CycleClip {
    /// `clip(x_t, −ε_p, ε_p)`: the paper's printed gradient, `1{|ι_t| ≤ ε_p}`. Every step is
    /// held once its log-ratio moved by more than ε_p either way (default).
    TwoSided,
    /// `S_p·min(S_p x_t, ε_p)`: GMPO's one sign per sequence, here per cycle. A step is held
    /// once it moved by ε_p in the direction the cycle's mean advantage pushes it.
    CycleSign,
    /// `s_t·min(s_t x_t, ε_p)`: the paper's formula for `ρ̃_p` read literally, with each step's
    /// own sign. A step whose sign differs from `Ā_p`'s is pushed away from its clip and is
    /// never held.
    Literal,
}

/// When the update's KL early stop looks at the approximate KL.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KlStop {
    /// Before every minibatch's step: a minibatch whose KL from the old policy exceeds
    /// `1.5 × target_kl` does not step the policy and ends the update (Stable-Baselines3's
    /// rule; default).
    Minibatch,
    /// After every epoch: the epoch's mean KL over its minibatches against `target_kl`
    /// (OmniSafe's rule); an epoch always runs to its end.
    Epoch,
}

/// Whether the policy's log-std is trained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PolicyStd {
    /// Held at `network.log_std_init` for the whole run (default; docs/decisions.md).
    Fixed,
    /// Trained by the actor's Adam like every other weight.
    Learned,
}

/// How the actor's learning rate moves over a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LrSchedule {
    /// `actor_lr` for every update.
    Constant,
    /// From `actor_lr` at the first episode's update linearly towards zero:
    /// `actor_lr · (1 − k / episodes)` at episode `k` (OmniSafe's `linear_lr_decay`, its
    /// default for every on-policy algorithm; default here; docs/decisions.md).
    Linear,
}

/// Which implementation computes the PPO update and imitation ([`crate::imitation`]). Both give
/// the same gradients up to floating-point reassociation (the exactness tests hold them to
/// 1e-5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UpdateEngine {
    /// The native engine whenever it fits the networks (every architecture `network` can
    /// describe), else burn; the choice is logged.
    Auto,
    /// Hand-written forward and backward passes ([`crate::native`]); several times faster.
    Native,
    /// burn's autodiff ([`crate::ppo::ppo_update`], [`crate::imitation::chunk_gradients`]'s
    /// graph), the reference.
    Burn,
}

/// The whole learner configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PpoConfig {
    // ---- the four knobs -------------------------------------------------------------------
    /// Knob 1. Default: `lagrangian`.
    pub cost_handling: CostHandling,
    /// Knob 2. Default: `conditional`.
    pub step_clip: StepClip,
    /// Knob 3: blend the cycle-wise geometric surrogate into the actor loss. Default: `true`.
    pub cycle_loss: bool,
    /// Knob 4: start from the imitation-learned checkpoint (otherwise from seeded random
    /// weights). Default: `true`.
    pub il_init: bool,

    // ---- run --------------------------------------------------------------------------------
    /// Training episodes (one PPO update each). Default: 400 (the paper).
    pub episodes: u64,
    /// Master seed: weights, action noise, minibatch order and env seeds all derive from it.
    /// Default: 0.
    pub seed: u64,

    // ---- the constraint ---------------------------------------------------------------------
    /// Cost limit `d` on the average cost per step (N). Default: 0.28, by the rule of
    /// docs/decisions.md: the lower quintile of the cost among the default brute-force search's
    /// 50 highest-thrust sinusoids, so the constraint binds (the BF gait costs 0.74 N) yet a
    /// fifth of the good sinusoids already meet it.
    pub cost_limit: f64,
    /// Reward shaping coefficient of `cost_handling = "penalty"`. Default: 0.5 (the paper).
    pub penalty_coef: f64,
    /// PID Lagrangian settings.
    pub pid: PidConfig,
    /// Divide `A^λ` by `1 + Σ_i λ_i` (OmniSafe's `sum_norm`, over every constraint). Default:
    /// `false` (the paper's `A^λ`).
    pub sum_norm: bool,
    /// Constraints beyond the lift one ([`crate::constraint`]): `[[constraints]]` entries with
    /// a name, a cost signal, a limit and optional PID gains. Default: none.
    pub constraints: Vec<ConstraintConfig>,
    /// Domain randomisation ([`safeswim_core::randomize`]): simulator parameters by dotted key,
    /// each with a distribution, drawn afresh every episode from the episode's env seed (so a
    /// resumed run draws the same values). Default: none.
    #[serde(skip_serializing_if = "Randomization::is_empty")]
    pub randomize: Randomization,

    // ---- advantages -------------------------------------------------------------------------
    /// Discount γ of reward and cost. Default: 0.99 (the paper asks for γ close to 1).
    pub gamma: f64,
    /// GAE λ. Default: 0.95.
    pub gae_lambda: f64,

    // ---- the PPO update ---------------------------------------------------------------------
    /// Passes over the episode per update. Default: 10.
    pub epochs: usize,
    /// Target steps per minibatch. Minibatches are contiguous segments of whole detected
    /// cycles (`max(1, round(minibatch_steps / H))` cycles each) so the cycle loss always sees
    /// complete cycles; each is trained with `W − 1` steps of context before it. Default: 60
    /// (6 minibatches of a 360-step episode).
    pub minibatch_steps: usize,
    /// Lower clip `ε`: the ratio bound `1 − ε`, and `1 + ε` above unless widened. Default: 0.2.
    pub clip_eps: f64,
    /// Widened upper clip `ε_hi` of `fixed_high` and `conditional`. Default: 0.28.
    pub clip_eps_hi: f64,
    /// Episodes before the conditional clip may widen (`ep_warm`). Default: 10.
    pub ep_warm: u64,
    /// Which advantages the conditional clip tests. Default: `raw`.
    pub asym_condition: AsymCondition,
    /// Cycle-loss log-ratio clip `ε_p`. Default: 0.4.
    pub cycle_eps: f64,
    /// Weight `α` of the step surrogate in `α·L_step + (1−α)·L_cyc`. Default: 0.2.
    pub cycle_alpha: f64,
    /// The cycle surrogate's trust region. Default: `two_sided` (the paper's printed gradient).
    pub cycle_clip: CycleClip,
    /// Entropy bonus coefficient. Default: 0 (no bonus, as OmniSafe).
    pub entropy_coef: f64,
    /// Whether the policy's log-std is trained. Default: `fixed` (docs/decisions.md).
    pub policy_std: PolicyStd,
    /// Early stop of the update on the approximate KL from the old policy (Schulman's k3).
    /// Default: 0.02 (OmniSafe's `target_kl`). With the small exploration σ a policy step moves
    /// the log-probabilities a lot (KL ≈ Δμ²/2σ²), and without this stop ten epochs drove the
    /// KL to 0.2–0.9 and the clip fraction above 0.4 on the simulator.
    pub target_kl: Option<f64>,
    /// Where the KL stop looks. Default: `minibatch`.
    pub kl_stop: KlStop,
    /// Actor learning rate at the first update (`actor_lr_schedule` moves it from there).
    /// Default: 1e-4 (3e-4 gave first-epoch KLs of 0.04–0.15 at σ ≈ 0.03).
    pub actor_lr: f64,
    /// How the actor's learning rate moves over the run. Default: `linear`.
    pub actor_lr_schedule: LrSchedule,
    /// Learning rate of every critic (reward and costs). Default: 1e-3.
    pub critic_lr: f64,
    /// Global gradient-norm limit per network and step; `None` disables. Default: 0.5
    /// (CleanRL, SB3).
    pub max_grad_norm: Option<f64>,
    /// Adam settings shared by every network.
    pub adam: AdamConfig,
    /// Implementation of the update and of imitation. Default: `auto` (the native engine).
    pub update_engine: UpdateEngine,

    // ---- inputs and networks ----------------------------------------------------------------
    /// Observation normalisation mode. Default: `running`.
    pub normalizer: NormalizerMode,
    /// Network architecture, shared by policy and critics.
    pub network: NetworkConfig,
    /// Cycle search for the cost (defaults: the fundamental in the paper's 0.1–5 Hz at 20 Hz).
    pub cycle_detection: CycleDetectionConfig,
    /// Cycle length used when none is detected (steps). Default: 40 (0.5 Hz at 20 Hz).
    pub fallback_period_steps: usize,

    // ---- monitoring -------------------------------------------------------------------------
    /// After every `eval_every`-th training episode, one extra episode with the policy's mean
    /// action (no exploration noise, its own env seed stream), logged as `Eval/EpRet`,
    /// `Eval/EpCost` and `Eval/EpAvgCost` (NaN on the other rows): the quantity Table I reports,
    /// followed as training goes, so a reader sees whether the cost has settled. 0 disables it.
    /// On a rig each one is an extra carriage run. Default: 20.
    pub eval_every: u64,

    // ---- imitation ----------------------------------------------------------------------------
    /// Behaviour-cloning settings (used by [`crate::imitation`]).
    pub imitation: ImitationConfig,
}

impl Default for PpoConfig {
    fn default() -> Self {
        PpoConfig {
            cost_handling: CostHandling::Lagrangian,
            step_clip: StepClip::Conditional,
            cycle_loss: true,
            il_init: true,
            episodes: 400,
            seed: 0,
            cost_limit: 0.28,
            penalty_coef: 0.5,
            pid: PidConfig::default(),
            sum_norm: false,
            constraints: Vec::new(),
            randomize: Randomization::default(),
            gamma: 0.99,
            gae_lambda: 0.95,
            epochs: 10,
            minibatch_steps: 60,
            clip_eps: 0.2,
            clip_eps_hi: 0.28,
            ep_warm: 10,
            asym_condition: AsymCondition::Raw,
            cycle_eps: 0.4,
            cycle_alpha: 0.2,
            cycle_clip: CycleClip::TwoSided,
            entropy_coef: 0.0,
            policy_std: PolicyStd::Fixed,
            target_kl: Some(0.02),
            kl_stop: KlStop::Minibatch,
            actor_lr: 1e-4,
            actor_lr_schedule: LrSchedule::Linear,
            critic_lr: 1e-3,
            max_grad_norm: Some(0.5),
            adam: AdamConfig::default(),
            update_engine: UpdateEngine::Auto,
            normalizer: NormalizerMode::Running,
            network: NetworkConfig::default(),
            cycle_detection: CycleDetectionConfig::default(),
            fallback_period_steps: 40,
            eval_every: 20,
            imitation: ImitationConfig::default(),
        }
    }
}

fn invalid(field: &'static str, reason: impl Into<String>) -> LearnError {
    LearnError::InvalidConfig { field, reason: reason.into() }
}

fn check(ok: bool, field: &'static str, reason: &str) -> Result<()> {
    if ok {
        Ok(())
    } else {
        Err(invalid(field, reason))
    }
}

/// The most episodes a run trains for: a million updates, ten thousand times the paper's run.
pub const MAX_EPISODES: u64 = 1_000_000;

impl PpoConfig {
    /// Parses a TOML document; omitted fields take their defaults, unknown ones are errors.
    pub fn from_toml(text: &str) -> Result<Self> {
        Self::parse(text, "text")
    }

    /// [`Self::from_toml`] for the text of the file `origin`, which errors name.
    pub fn parse(text: &str, origin: &str) -> Result<Self> {
        let cfg: PpoConfig = safeswim_core::toml_text::parse(text, origin).map_err(LearnError::ConfigToml)?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// The config as TOML (every field, resolved).
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string_pretty(self).map_err(|e| LearnError::ConfigParse(e.to_string()))
    }

    /// The actor's learning rate for the update of episode `episode` (0-based), per
    /// [`Self::actor_lr_schedule`]: a function of the episode alone, so a resumed run steps
    /// exactly as an uninterrupted one.
    pub fn actor_lr_at(&self, episode: u64) -> f64 {
        match self.actor_lr_schedule {
            LrSchedule::Constant => self.actor_lr,
            LrSchedule::Linear => {
                let left = self.episodes.saturating_sub(episode) as f64 / self.episodes as f64;
                self.actor_lr * left
            }
        }
    }

    /// Every constraint of the run, lift first, defaults resolved.
    pub fn constraint_set(&self) -> Vec<Constraint> {
        constraint::resolve(self.cost_limit, self.pid, &self.constraints)
    }

    /// Checks ranges and consistency; the error names the field.
    pub fn validate(&self) -> Result<()> {
        let unit = |x: f64| (0.0..=1.0).contains(&x);
        check((1..=MAX_EPISODES).contains(&self.episodes), "episodes", "must be between 1 and 1 000 000")?;
        self.randomize.validate().map_err(|e| invalid("randomize", e.to_string()))?;
        check(self.cost_limit.is_finite() && self.cost_limit >= 0.0, "cost_limit", "must be finite and ≥ 0")?;
        check(self.penalty_coef.is_finite() && self.penalty_coef >= 0.0, "penalty_coef", "must be ≥ 0")?;
        check(self.gamma > 0.0 && self.gamma <= 1.0, "gamma", "must lie in (0, 1]")?;
        check(unit(self.gae_lambda), "gae_lambda", "must lie in [0, 1]")?;
        check(self.epochs > 0, "epochs", "must be ≥ 1")?;
        check(self.minibatch_steps > 0, "minibatch_steps", "must be ≥ 1")?;
        check(self.clip_eps > 0.0 && self.clip_eps < 1.0, "clip_eps", "must lie in (0, 1)")?;
        check(self.clip_eps_hi >= self.clip_eps, "clip_eps_hi", "must be ≥ clip_eps")?;
        check(self.cycle_eps > 0.0 && self.cycle_eps.is_finite(), "cycle_eps", "must be > 0")?;
        check(unit(self.cycle_alpha), "cycle_alpha", "must lie in [0, 1]")?;
        check(self.entropy_coef.is_finite(), "entropy_coef", "must be finite")?;
        check(self.target_kl.is_none_or(|k| k > 0.0), "target_kl", "must be > 0")?;
        check(self.actor_lr > 0.0 && self.actor_lr.is_finite(), "actor_lr", "must be > 0")?;
        check(self.critic_lr > 0.0 && self.critic_lr.is_finite(), "critic_lr", "must be > 0")?;
        check(self.max_grad_norm.is_none_or(|c| c > 0.0), "max_grad_norm", "must be > 0")?;
        check(unit(self.adam.beta1) && self.adam.beta1 < 1.0, "adam.beta1", "must lie in [0, 1)")?;
        check(unit(self.adam.beta2) && self.adam.beta2 < 1.0, "adam.beta2", "must lie in [0, 1)")?;
        check(self.adam.eps > 0.0, "adam.eps", "must be > 0")?;
        check(self.fallback_period_steps >= 2, "fallback_period_steps", "must be ≥ 2")?;
        self.cycle_detection.validate().map_err(|e| invalid("cycle_detection", e.to_string()))?;
        self.pid.validate()?;
        check(self.pid.margin <= self.cost_limit, "pid.margin", "must not exceed cost_limit")?;
        constraint::validate(&self.constraints)?;
        self.network.validate()?;
        self.imitation.validate()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_round_trips_through_toml() {
        let cfg = PpoConfig::default();
        let text = cfg.to_toml().unwrap();
        assert_eq!(PpoConfig::from_toml(&text).unwrap(), cfg);
    }

    #[test]
    fn the_linear_schedule_is_torchs_linear_lr_to_zero_and_constant_is_flat() {
        // torch's LinearLR(start 1, end 0, total_iters E), stepped once per epoch as OmniSafe
        // does: the update of epoch k uses lr · (1 − k/E); by hand for E = 4.
        let cfg = PpoConfig { episodes: 4, actor_lr: 2e-4, ..PpoConfig::default() };
        for (k, want) in [2e-4, 1.5e-4, 1e-4, 0.5e-4, 0.0].into_iter().enumerate() {
            assert!((cfg.actor_lr_at(k as u64) - want).abs() < 1e-18, "episode {k}");
        }
        let flat = PpoConfig { actor_lr_schedule: LrSchedule::Constant, ..cfg };
        assert!((0..6).all(|k| flat.actor_lr_at(k) == 2e-4));
        assert!(PpoConfig::from_toml("actor_lr_schedule = \"cosine\"").is_err());
    }

    #[test]
    fn unknown_keys_and_bad_values_are_errors() {
        assert!(PpoConfig::from_toml("clip_epsilon = 0.3").is_err());
        let e = PpoConfig::from_toml("clip_eps = 0.3\nclip_eps_hi = 0.25").unwrap_err();
        assert!(e.to_string().contains("clip_eps_hi"), "{e}");
        assert!(PpoConfig::from_toml("gamma = 1.5").is_err());
    }

    fn constraint_error(text: &str) -> String {
        PpoConfig::from_toml(text).unwrap_err().to_string()
    }

    #[test]
    fn constraints_resolve_lift_first_and_bad_entries_are_refused_by_name() {
        let cfg = PpoConfig::from_toml(
            "cost_limit = 0.3\n[[constraints]]\nname = \"load\"\nsignal = \"torque_rms\"\nlimit = 0.2\n\
             [[constraints]]\nname = \"watts\"\nsignal = \"power\"\nlimit = inf\n[constraints.pid]\nkp = 2.0\n",
        )
        .unwrap();
        let set = cfg.constraint_set();
        let names: Vec<&str> = set.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["lift", "load", "watts"]);
        assert_eq!((set[0].signal, set[0].limit), (constraint::CostSignal::Lift, 0.3));
        assert_eq!(set[1].pid, cfg.pid, "omitted gains are the top-level ones");
        assert_eq!(set[2].pid.kp, 2.0);
        assert!(set[1].is_active() && !set[2].is_active());
        assert_eq!(PpoConfig::from_toml(&cfg.to_toml().unwrap()).unwrap(), cfg);

        let entry = |name: &str, signal: &str, limit: &str| {
            format!("[[constraints]]\nname = \"{name}\"\nsignal = \"{signal}\"\nlimit = {limit}\n")
        };
        let dup = format!("{}{}", entry("load", "torque_rms", "0.2"), entry("load", "power", "3.0"));
        assert!(constraint_error(&dup).contains("duplicate name \"load\""), "{}", constraint_error(&dup));
        let e = constraint_error(&entry("load", "heave", "0.2"));
        assert!(e.contains("unknown variant `heave`") && e.contains("torque_rms"), "{e}");
        let e = constraint_error(&entry("load", "torque_rms", "-0.1"));
        assert!(e.contains("constraints") && e.contains("must be ≥ 0"), "{e}");
        assert!(constraint_error(&entry("load", "torque_rms", "nan")).contains("must be ≥ 0"));
        assert!(constraint_error(&entry("lift", "lift", "0.2")).contains("built-in first constraint"));
        assert!(constraint_error(&entry("", "power", "1")).contains("non-empty"));
    }
}
