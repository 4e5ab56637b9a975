//! One episode of experience, as the trainer records it and the update consumes it.
//!
//! `observations[t]` is what the policy saw before choosing `actions[t]`; the buffer also keeps
//! the observation after the last step (`observations[T]`), which the critics need to bootstrap a
//! truncated episode. Forces are the Kalman-filtered, decimated wrench of each step — exactly what
//! the rig's learner would have — and the simulator's true forces are never stored.

use safeswim_core::{JointEffort, JointPair, Step, ACT_DIM, OBS_DIM};

/// The record of one episode.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RolloutBuffer {
    /// `T + 1` raw (unnormalised) observations.
    pub observations: Vec<[f64; OBS_DIM]>,
    /// `T` sampled actions, before the env clips them to `[-1, 1]`; the log-probabilities refer
    /// to these.
    pub actions: Vec<[f64; ACT_DIM]>,
    /// `T` rewards `k_r · Fx` as returned by the env.
    pub rewards: Vec<f64>,
    /// `T` filtered lift values `Fz` (N), the input of cycle detection and of the cost.
    pub fz: Vec<f64>,
    /// `T` joint set-points the env commanded (rad): the gait, the primary input of the cycle.
    pub commands: Vec<JointPair>,
    /// `T` motor efforts, where the env reports them: the input of the actuator-load costs.
    pub efforts: Vec<Option<JointEffort>>,
    /// Whether the episode ended by termination (not by the time limit) after its last step.
    pub terminated: bool,
}

impl RolloutBuffer {
    /// An empty buffer with room for `steps` transitions.
    pub fn with_capacity(steps: usize) -> Self {
        RolloutBuffer {
            observations: Vec::with_capacity(steps + 1),
            actions: Vec::with_capacity(steps),
            rewards: Vec::with_capacity(steps),
            fz: Vec::with_capacity(steps),
            commands: Vec::with_capacity(steps),
            efforts: Vec::with_capacity(steps),
            terminated: false,
        }
    }

    /// Clears the buffer and records the first observation of a new episode.
    pub fn start(&mut self, first: [f64; OBS_DIM]) {
        self.observations.clear();
        self.actions.clear();
        self.rewards.clear();
        self.fz.clear();
        self.commands.clear();
        self.efforts.clear();
        self.terminated = false;
        self.observations.push(first);
    }

    /// Records one transition: the action that was sampled and what the env returned.
    pub fn push(&mut self, action: [f64; ACT_DIM], step: &Step) {
        self.actions.push(action);
        self.rewards.push(step.reward);
        self.fz.push(step.filtered.fz);
        self.commands.push(step.command);
        self.efforts.push(step.effort);
        self.observations.push(step.observation.to_array());
        self.terminated = step.terminated;
    }

    /// Number of transitions `T`.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// True before the first transition.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// Undiscounted episode return `Σ r_t`.
    pub fn episode_return(&self) -> f64 {
        self.rewards.iter().sum()
    }
}
