//! The towing tank as a per-step CMDP: [`TowingTank`] plus the online half-cycle cost.

use crate::error::CoreError;
use safeswim_core::online_cycle::{OnlineCycleConfig, OnlineCycleCost};
use safeswim_core::spectrum::cycle_length;
use safeswim_core::{Action, Env, EnvError, Observation, OBS_DIM};
use safeswim_sim::{TowingTank, TowingTankParams};

/// Everything one step hands to Python.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TankStep {
    /// Observation after the step ([`Observation::to_array`] order).
    pub obs: [f64; OBS_DIM],
    /// `k_r · Fx` (filtered).
    pub reward: f64,
    /// Online half-cycle cost `|Fz_t + Fz_{t−H/2}|` (N).
    pub cost: f64,
    /// The simulation became non-finite: the episode is over ([`Self::error`] says why).
    pub terminated: bool,
    /// The episode reached its length.
    pub truncated: bool,
    /// Filtered wrench (Fx, Fy, Fz, Mx, My, Mz).
    pub filtered: [f64; 6],
    /// Last raw sensor sample, carriage frame.
    pub raw: [f64; 6],
    /// True hydrodynamic wrench on the web.
    pub truth: [f64; 6],
    /// Joint set-points sent (hip, knee).
    pub command: [f64; 2],
    /// Mean motor torque of the hip and knee servos over the step (N·m).
    pub motor_torque: [f64; 2],
    /// Mean electrical power of the hip and knee servos over the step (W).
    pub motor_power: [f64; 2],
    /// Cycle length `H` in force for this step's cost.
    pub cycle_steps: usize,
    /// Whether `H` was detected (`false`: the fallback).
    pub cycle_detected: bool,
    /// The simulator's message when it stopped the episode.
    pub error: Option<&'static str>,
}

/// Settings of the environment beyond the simulator's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct TankConfig {
    /// Simulator parameters (episode length, phase clock and reset pose included).
    pub params: TowingTankParams,
    /// Online cost estimator; its fallback `H` is replaced by the phase clock's period.
    pub cost: OnlineCycleConfig,
}

impl TankConfig {
    /// Default parameters and estimator.
    pub fn new(params: TowingTankParams) -> Self {
        TankConfig { params, cost: OnlineCycleConfig::default() }
    }
}

/// One towing-tank environment with a per-step cost.
#[derive(Debug)]
pub struct TankCore {
    env: TowingTank,
    cost: OnlineCycleCost,
    obs: [f64; OBS_DIM],
    running: bool,
}

impl TankCore {
    /// Builds the simulator and the estimator. The estimator's fallback `H` is `⌊f_s / f_clock⌋`,
    /// the phase clock's period, as the trainer falls back to the demonstrations' period.
    pub fn new(cfg: TankConfig) -> Result<Self, CoreError> {
        let mut cost_cfg = cfg.cost;
        let fs = cfg.params.timing.control_rate_hz as f64;
        cost_cfg.detection.sample_rate_hz = fs;
        cost_cfg.fallback_period_steps = cycle_length(fs, cfg.params.observation.phase_clock_hz);
        let cost = OnlineCycleCost::new(cost_cfg)?;
        let env = TowingTank::new(cfg.params)?;
        Ok(TankCore { env, cost, obs: [0.0; OBS_DIM], running: false })
    }

    /// The simulator.
    pub fn env(&self) -> &TowingTank {
        &self.env
    }

    /// Starts an episode with `seed`.
    pub fn reset(&mut self, seed: u64) -> Result<[f64; OBS_DIM], CoreError> {
        self.cost.reset();
        let obs = self.env.reset(seed)?;
        self.obs = obs.to_array();
        self.running = true;
        Ok(self.obs)
    }

    /// Whether an episode is running.
    pub fn running(&self) -> bool {
        self.running
    }

    /// One control step with the normalised action (hip, knee).
    pub fn step(&mut self, action: [f64; 2]) -> Result<TankStep, CoreError> {
        if !self.running {
            return Err(CoreError::NotRunning);
        }
        match self.env.step(Action::new(action[0], action[1])) {
            Ok(s) => {
                let cost = self.cost.push(s.filtered.fz);
                self.obs = s.observation.to_array();
                self.running = !(s.truncated || s.terminated);
                Ok(TankStep {
                    obs: self.obs,
                    reward: s.reward,
                    cost,
                    terminated: s.terminated,
                    truncated: s.truncated,
                    filtered: s.filtered.to_array(),
                    raw: s.raw.to_array(),
                    truth: s.truth.unwrap_or_default().to_array(),
                    command: s.command.to_array(),
                    motor_torque: s.effort.unwrap_or_default().torque.to_array(),
                    motor_power: s.effort.unwrap_or_default().power.to_array(),
                    cycle_steps: self.cost.period_steps(),
                    cycle_detected: self.cost.detected(),
                    error: None,
                })
            }
            Err(EnvError::NonFiniteAction { hip, knee }) => {
                Err(CoreError::BadInput(format!("action must be finite, got [{hip}, {knee}]")))
            }
            Err(EnvError::NotRunning) => Err(CoreError::NotRunning),
            Err(_) => {
                // A blow-up inside the simulator ends the episode as a terminal state; the last
                // finite observation is returned with zero reward and cost.
                self.running = false;
                Ok(TankStep {
                    obs: self.obs,
                    reward: 0.0,
                    cost: 0.0,
                    terminated: true,
                    truncated: false,
                    filtered: [0.0; 6],
                    raw: [0.0; 6],
                    truth: [0.0; 6],
                    command: [0.0; 2],
                    motor_torque: [0.0; 2],
                    motor_power: [0.0; 2],
                    cycle_steps: self.cost.period_steps(),
                    cycle_detected: self.cost.detected(),
                    error: Some("the simulation became non-finite; the episode was stopped"),
                })
            }
        }
    }
}

/// Lower and upper bounds of every observation channel (`OBS_CHANNELS` order).
///
/// - joint angles and rates under the default `servo.model = "motor"`: `±inf`. A loaded motor
///   has no hard bound on either: the water's load can carry a joint past its set-point and a
///   large enough load backdrives it (`servo.rs`);
/// - under `servo.model = "kinematic"`: the joint limits widened by the follower's largest
///   overshoot, `max_rate²/(2 max_accel)` plus two physics steps at `max_rate`, and `±max_rate`
///   for the rates (`±inf` for an ideal, disabled follower);
/// - phase clock: `±1`;
/// - filtered forces and moment: `±inf`: the hydrodynamic load has no hard bound (it grows with
///   the square of the web's speed) and the sensor adds Gaussian noise.
pub fn observation_bounds(p: &TowingTankParams) -> ([f64; OBS_DIM], [f64; OBS_DIM]) {
    let dt = 1.0 / p.timing.physics_rate_hz as f64;
    let kinematic = p.servo.model == safeswim_sim::servo::ServoModel::Kinematic;
    let margin = |s: &safeswim_sim::servo::ServoParams| {
        if kinematic && s.enabled && s.max_rate.is_finite() {
            s.max_rate * s.max_rate / (2.0 * s.max_accel) + 2.0 * s.max_rate * dt
        } else {
            f64::INFINITY
        }
    };
    let rate = |s: &safeswim_sim::servo::ServoParams| if kinematic && s.enabled { s.max_rate } else { f64::INFINITY };
    let (h, k) = (p.limits.hip, p.limits.knee);
    let follower = &p.servo.kinematic;
    let (mh, mk) = (margin(&follower.hip), margin(&follower.knee));
    let (rh, rk) = (rate(&follower.hip), rate(&follower.knee));
    let inf = f64::INFINITY;
    (
        [h.min - mh, k.min - mk, -rh, -rk, -1.0, -1.0, -inf, -inf, -inf],
        [h.max + mh, k.max + mk, rh, rk, 1.0, 1.0, inf, inf, inf],
    )
}

/// The observation of a still limb at the reset pose (used before the first reset).
pub fn zero_observation() -> [f64; OBS_DIM] {
    Observation::default().to_array()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_trajectory_and_episode_truncates() {
        let mut p = TowingTankParams::default();
        p.timing.episode_steps = 50;
        let run = |seed| {
            let mut env = TankCore::new(TankConfig::new(p.clone())).unwrap();
            let mut out = vec![env.reset(seed).unwrap().to_vec()];
            for t in 0..50 {
                let s = env.step([(t as f64 * 0.3).sin(), 0.5]).unwrap();
                out.push(s.obs.to_vec());
                assert_eq!(s.truncated, t == 49);
            }
            assert!(matches!(env.step([0.0, 0.0]), Err(CoreError::NotRunning)));
            out
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
    }

    #[test]
    fn random_actions_stay_inside_the_bounds() {
        let p = TowingTankParams::default();
        let (lo, hi) = observation_bounds(&p);
        let mut env = TankCore::new(TankConfig::new(p)).unwrap();
        env.reset(1).unwrap();
        let mut x = 0.7_f64;
        for _ in 0..360 {
            // A chaotic sequence of extreme actions drives the joints into their limits.
            x = 3.9 * x * (1.0 - x);
            let a = if x > 0.5 { 1.0 } else { -1.0 };
            let s = env.step([a, -a]).unwrap();
            for i in 0..OBS_DIM {
                assert!(
                    lo[i] <= s.obs[i] && s.obs[i] <= hi[i],
                    "channel {i}: {} not in [{}, {}]",
                    s.obs[i],
                    lo[i],
                    hi[i]
                );
            }
        }
    }

    #[test]
    fn nan_action_is_refused_and_moves_nothing() {
        let mut env = TankCore::new(TankConfig::new(TowingTankParams::default())).unwrap();
        env.reset(0).unwrap();
        assert!(matches!(env.step([f64::NAN, 0.0]), Err(CoreError::BadInput(_))));
        assert!(env.step([0.1, 0.0]).is_ok());
    }
}
