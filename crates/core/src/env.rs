//! The constrained MDP interface shared by the simulator and real hardware.
//!
//! One control step of the single-limb CMDP: the agent sends an [`Action`] (per-step joint-angle
//! change, normalised to `[-1, 1]` per joint), the environment moves the limb for one control
//! period and returns a [`Step`] with the next [`Observation`], the reward (thrust) and the
//! force/torque readings. The lift cost `c_t = |Fz_t + Fz(t − P/2)|` is *not* returned per step:
//! it needs the episode's cycle length `H`, so learners compute it from the recorded `Fz` with
//! [`crate::cost`] once the episode is over, exactly as on the rig.

use crate::joint::{JointLimits, JointPair, JointState};
use crate::wrench::Wrench;
use serde::{Deserialize, Serialize};

/// Number of scalars in [`Observation::to_array`].
pub const OBS_DIM: usize = 9;

/// Number of scalars in an [`Action`].
pub const ACT_DIM: usize = 2;

/// Names of the observation channels, in [`Observation::to_array`] order.
pub const OBS_CHANNELS: [&str; OBS_DIM] =
    ["hip", "knee", "hip_vel", "knee_vel", "phase_sin", "phase_cos", "fx", "fz", "my"];

/// What the agent sees after a control step: measured joints, a phase clock and the filtered
/// force channels that matter for swimming (thrust `fx`, lift `fz`, pitching moment `my`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Observation {
    /// Measured joint angles and rates.
    pub joints: JointState,
    /// `(sin, cos)` of the phase clock `2π f_clock t`.
    pub phase: [f64; 2],
    /// Kalman-filtered, decimated wrench at this control instant (carriage frame).
    pub wrench: Wrench,
}

impl Observation {
    /// The flat vector the policy consumes, in [`OBS_CHANNELS`] order.
    pub fn to_array(&self) -> [f64; OBS_DIM] {
        let j = &self.joints;
        [
            j.angle.hip,
            j.angle.knee,
            j.velocity.hip,
            j.velocity.knee,
            self.phase[0],
            self.phase[1],
            self.wrench.fx,
            self.wrench.fz,
            self.wrench.my,
        ]
    }

    /// True when every channel is finite.
    pub fn is_finite(&self) -> bool {
        self.to_array().iter().all(|v| v.is_finite())
    }
}

/// A normalised joint-angle change: each component in `[-1, 1]` is scaled by the env's
/// [`EnvSpec::max_step`] (rad per control step). Out-of-range values are clipped by the env;
/// non-finite values are rejected with [`EnvError::NonFiniteAction`].
pub type Action = JointPair;

/// Everything one control step produced.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Step {
    /// Observation after the step.
    pub observation: Observation,
    /// Reward `k_r · Fx` from the filtered thrust.
    pub reward: f64,
    /// Kalman-filtered, decimated wrench (carriage frame): what learning uses.
    pub filtered: Wrench,
    /// Last raw sensor sample of the control period, rotated into the carriage frame.
    pub raw: Wrench,
    /// The true hydrodynamic wrench on the web when a simulator knows it; `None` on hardware.
    /// For analysis only, never for learning.
    pub truth: Option<Wrench>,
    /// Joint set-points actually sent this step, after rate and position limits.
    pub command: JointPair,
    /// Motor torque and electrical power over the step, where the env knows them.
    pub effort: Option<JointEffort>,
    /// The episode ended for a reason inside the MDP (e.g. a safety stop).
    pub terminated: bool,
    /// The episode hit its time limit.
    pub truncated: bool,
}

/// What the joints' motors did over one control step, from the simulator's servo model (or a
/// rig that reads its servos' current).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct JointEffort {
    /// Mean motor torque over the step (N·m).
    pub torque: JointPair,
    /// Largest |motor torque| over the step (N·m).
    pub torque_peak: JointPair,
    /// Root-mean-square motor torque over the step (N·m).
    pub torque_rms: JointPair,
    /// Mean electrical power over the step, copper loss plus mechanical (W).
    pub power: JointPair,
    /// Each motor's stall torque at its supply voltage (N·m): the scale of the actuator-load
    /// costs (ROBOTIS rates a servo's continuous torque at a fifth of it).
    pub stall_torque: JointPair,
}

/// Running sums of physics-step torque and power, summarised into a [`JointEffort`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EffortSum {
    n: usize,
    sum: JointEffort,
}

impl EffortSum {
    /// Adds one sample of motor torque (N·m) and electrical power (W).
    #[inline]
    pub fn push(&mut self, torque: JointPair, power: JointPair) {
        let e = &mut self.sum;
        self.n += 1;
        e.torque.hip += torque.hip;
        e.torque.knee += torque.knee;
        e.torque_peak.hip = e.torque_peak.hip.max(torque.hip.abs());
        e.torque_peak.knee = e.torque_peak.knee.max(torque.knee.abs());
        e.torque_rms.hip += torque.hip * torque.hip;
        e.torque_rms.knee += torque.knee * torque.knee;
        e.power.hip += power.hip;
        e.power.knee += power.knee;
    }

    /// Mean torque, peak |torque|, RMS torque and mean power of the samples so far (zeros when
    /// there are none), for motors of stall torque `stall_torque` (N·m).
    pub fn finish(&self, stall_torque: JointPair) -> JointEffort {
        if self.n == 0 {
            return JointEffort { stall_torque, ..JointEffort::default() };
        }
        let k = 1.0 / self.n as f64;
        let e = self.sum;
        JointEffort {
            torque: e.torque.map(|x| x * k),
            torque_peak: e.torque_peak,
            torque_rms: e.torque_rms.map(|x| (x * k).sqrt()),
            power: e.power.map(|x| x * k),
            stall_torque,
        }
    }
}

/// Static facts about an environment that a learner needs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EnvSpec {
    /// Control rate f_s (Hz).
    pub control_rate_hz: f64,
    /// Control steps per episode before truncation.
    pub episode_steps: usize,
    /// Largest joint-angle change per control step (rad), the scale of a unit action.
    pub max_step: f64,
    /// Joint position limits.
    pub limits: JointLimits,
    /// Frequency of the observation's phase clock (Hz).
    pub phase_clock_hz: f64,
}

/// Why an environment could not step.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EnvError {
    /// The action contained NaN or infinity; the limb did not move.
    #[error("non-finite action (hip {hip}, knee {knee}); the limb was not moved")]
    NonFiniteAction {
        /// Hip component as received.
        hip: f64,
        /// Knee component as received.
        knee: f64,
    },
    /// A signal inside the environment became non-finite (simulator blow-up, corrupt sensor data).
    #[error("non-finite {what} at step {step}; the episode was stopped")]
    NonFiniteSignal {
        /// Which signal.
        what: &'static str,
        /// Control step at which it was seen.
        step: usize,
    },
    /// `step` was called before `reset` or after the episode ended.
    #[error("step called on an episode that is not running; call reset first")]
    NotRunning,
    /// A hardware device failed or timed out.
    #[error("device error: {0}")]
    Device(String),
}

/// A constrained MDP over the single limb, served by the simulator or by a real rig.
pub trait Env {
    /// Static facts: control rate, episode length, action scale, limits.
    fn spec(&self) -> EnvSpec;

    /// Starts an episode. `seed` fixes every random draw of the episode (noise, disturbances),
    /// so the same seed and actions give the same numbers.
    fn reset(&mut self, seed: u64) -> Result<Observation, EnvError>;

    /// Applies one action for one control period.
    fn step(&mut self, action: Action) -> Result<Step, EnvError>;

    /// The parameters drawn for the current episode by domain randomisation, `(dotted key,
    /// value)` in key order; empty for an env that randomises nothing (the default).
    fn episode_params(&self) -> Vec<(String, f64)> {
        Vec::new()
    }
}
