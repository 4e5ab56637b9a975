//! Checkpointing a run and resuming it bit for bit.
//!
//! A training checkpoint ([`crate::checkpoint`]) holds the networks (`agent.…`: policy, reward
//! critic, one cost critic per constraint), their Adam states (`opt.<net>.m|v.<path>`) and, as
//! JSON, the [`TrainerState`]: config, normaliser, action frame, episode counter, each
//! constraint's PID controller state, the accepted cycle, both RNG positions and the Adam step counts. Nothing else influences the next episode, so a resumed run continues
//! exactly as the uninterrupted one would have.

use super::run::Trainer;
use crate::agent::{cost_critic_path, inference_device};
use crate::checkpoint::{self, add_prefixed, strip_prefix, CheckpointKind, RawCheckpoint};
use crate::config::PpoConfig;
use crate::error::{LearnError, Result};
use crate::model::{ActionFrame, ModelSnapshot};
use crate::net_config::NetworkConfig;
use crate::normalize::ObsNormalizer;
use crate::optim::Adam;
use crate::pid::PidLagrangian;
use crate::ppo::Optimizers;
use crate::rng::RngState;
use safeswim_core::cycle::CycleTracker;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Everything but the tensors that a resume needs (the `state` JSON of a training checkpoint).
#[derive(Debug, Clone, Serialize, Deserialize)]
struct TrainerState {
    network: NetworkConfig,
    normalizer: ObsNormalizer,
    frame: Option<ActionFrame>,
    config: PpoConfig,
    episode: u64,
    /// The lift constraint's controller.
    pid: PidLagrangian,
    /// The further constraints' controllers, in config order (absent before several
    /// constraints existed).
    #[serde(default)]
    extra_pids: Vec<PidLagrangian>,
    rng_sample: RngState,
    rng_shuffle: RngState,
    /// Adam steps of the policy, the reward critic and the lift cost critic.
    adam_steps: [u64; 3],
    /// Adam steps of the further cost critics.
    #[serde(default)]
    extra_adam_steps: Vec<u64>,
    /// The run's accepted cycle (absent before the tracker existed: none accepted yet).
    #[serde(default)]
    cycle_tracker: CycleTracker,
}

impl Trainer {
    /// Writes the full training state atomically.
    pub fn save_checkpoint(&self, path: &Path) -> Result<()> {
        let mut tensors = Default::default();
        add_prefixed(&mut tensors, "agent", self.agent.to_named());
        let (s0, m0) = self.opt.policy.to_named()?;
        let (s1, m1) = self.opt.reward_critic.to_named()?;
        add_prefixed(&mut tensors, "opt.policy", m0);
        add_prefixed(&mut tensors, "opt.reward_critic", m1);
        let mut cost_steps = Vec::with_capacity(self.opt.cost_critics.len());
        for (i, adam) in self.opt.cost_critics.iter().enumerate() {
            let (steps, moments) = adam.to_named()?;
            add_prefixed(&mut tensors, &format!("opt.{}", cost_critic_path(i)), moments);
            cost_steps.push(steps);
        }
        let (pid, extra_pids) = self.pids.split_first().expect("a run has at least the lift constraint");
        let state = TrainerState {
            network: self.cfg.network.clone(),
            normalizer: self.normalizer.clone(),
            frame: self.frame,
            config: self.cfg.clone(),
            episode: self.episode,
            pid: pid.clone(),
            extra_pids: extra_pids.to_vec(),
            rng_sample: RngState::capture(&self.rng_sample),
            rng_shuffle: RngState::capture(&self.rng_shuffle),
            adam_steps: [s0, s1, cost_steps[0]],
            extra_adam_steps: cost_steps[1..].to_vec(),
            cycle_tracker: self.cycle_tracker,
        };
        let state = serde_json::to_string(&state)
            .map_err(|e| LearnError::Checkpoint { path: path.to_path_buf(), reason: e.to_string() })?;
        checkpoint::write(path, &RawCheckpoint { kind: CheckpointKind::Training, tensors, state })
    }

    /// Continues a run from a training checkpoint, with the config stored in it.
    pub fn resume(path: &Path) -> Result<Self> {
        let raw = checkpoint::read(path)?;
        let bad = |reason: String| LearnError::Checkpoint { path: path.to_path_buf(), reason };
        if raw.kind != CheckpointKind::Training {
            return Err(bad("an imitation checkpoint cannot be resumed; start training from it".into()));
        }
        let state: TrainerState = serde_json::from_str(&raw.state).map_err(|e| bad(format!("state: {e}")))?;
        state.config.validate().map_err(|e| bad(e.to_string()))?;
        if state.network != state.config.network {
            return Err(bad("network section disagrees with the stored config".into()));
        }
        let model = ModelSnapshot::from_raw(&raw, path)?;
        let dev = inference_device();
        let adam = |prefix: &str, steps: u64| {
            Adam::from_named(state.config.adam, steps, &strip_prefix(&raw.tensors, prefix), &dev)
                .map_err(|e| bad(format!("{prefix}: {e}")))
        };
        let constraints = state.config.constraint_set();
        if model.agent.cost_critic_count() != constraints.len()
            || state.extra_adam_steps.len() + 1 != constraints.len()
            || state.extra_pids.len() + 1 != constraints.len()
        {
            return Err(bad(format!(
                "the config has {} constraints but the checkpoint holds {} cost critics, {} optimiser states and {} multipliers",
                constraints.len(),
                model.agent.cost_critic_count(),
                state.extra_adam_steps.len() + 1,
                state.extra_pids.len() + 1
            )));
        }
        let cost_steps = std::iter::once(state.adam_steps[2]).chain(state.extra_adam_steps.iter().copied());
        let opt = Optimizers {
            policy: adam("opt.policy", state.adam_steps[0])?,
            reward_critic: adam("opt.reward_critic", state.adam_steps[1])?,
            cost_critics: cost_steps
                .enumerate()
                .map(|(i, steps)| adam(&format!("opt.{}", cost_critic_path(i)), steps))
                .collect::<Result<_>>()?,
        };
        let known = raw.tensors.keys().filter(|k| !(k.starts_with("agent.") || k.starts_with("opt."))).count();
        if known != 0 {
            return Err(bad(format!("{known} tensors of unknown purpose")));
        }
        let rng_sample = state.rng_sample.restore().ok_or_else(|| bad("rng_sample".into()))?;
        let rng_shuffle = state.rng_shuffle.restore().ok_or_else(|| bad("rng_shuffle".into()))?;
        let pids: Vec<PidLagrangian> = std::iter::once(state.pid).chain(state.extra_pids).collect();
        if pids.iter().zip(&constraints).any(|(p, c)| p.config != c.pid) {
            return Err(bad("PID state disagrees with the stored config".into()));
        }
        Self::assemble(
            state.config,
            model.agent,
            opt,
            pids,
            state.normalizer,
            state.frame,
            rng_sample,
            rng_shuffle,
            state.episode,
            state.cycle_tracker,
        )
    }
}
