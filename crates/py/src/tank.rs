//! The towing tank as a per-step CMDP: [`TowingTank`] plus the online half-cycle cost.
//!
//! Every step computes each cost signal of [`CostSignal::ALL`] ([`TankStep::costs`], in that
//! order, named by [`tank_cost_names`]): the online half-cycle lift cost and the actuator-load
//! costs of the step's motor effort ([`CostSignal::of_effort`]). One of them, chosen in
//! [`TankConfig::cost_signal`] (the lift by default), is the step's [`TankStep::cost`].

use crate::error::CoreError;
use safeswim_core::cost::CostSignal;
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
    /// The chosen signal's cost ([`TankConfig::cost_signal`]): by default the online
    /// half-cycle cost `|Fz_t + Fz(t − P/2)|` (N).
    pub cost: f64,
    /// Every signal's cost, in [`CostSignal::ALL`] order: lift (N), torque RMS and peak
    /// (fractions of stall torque, the more loaded joint), electrical power (W).
    pub costs: [f64; TANK_COST_DIM],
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

/// Number of cost signals a towing-tank step computes.
pub const TANK_COST_DIM: usize = CostSignal::ALL.len();

/// The names of [`TankStep::costs`], in order: `lift`, `torque_rms`, `torque_peak`, `power`.
pub fn tank_cost_names() -> [&'static str; TANK_COST_DIM] {
    CostSignal::ALL.map(CostSignal::name)
}

/// The signal called `name`, or an error that lists the valid names.
pub fn tank_cost_signal(name: &str) -> Result<CostSignal, CoreError> {
    CostSignal::from_name(name).ok_or_else(|| CoreError::unknown_cost(name, &tank_cost_names()))
}

/// Settings of the environment beyond the simulator's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct TankConfig {
    /// Simulator parameters (episode length, phase clock and reset pose included).
    pub params: TowingTankParams,
    /// Online cost estimator; its fallback `H` is replaced by the phase clock's period.
    pub cost: OnlineCycleConfig,
    /// Which signal is the step's [`TankStep::cost`].
    pub cost_signal: CostSignal,
    /// Simulator parameters drawn afresh at every reset (domain randomisation); empty: none.
    pub randomize: safeswim_core::randomize::Randomization,
}

impl TankConfig {
    /// Default parameters and estimator; the cost is the lift.
    pub fn new(params: TowingTankParams) -> Self {
        TankConfig {
            params,
            cost: OnlineCycleConfig::default(),
            cost_signal: CostSignal::Lift,
            randomize: Default::default(),
        }
    }
}

/// One towing-tank environment with a per-step cost.
#[derive(Debug)]
pub struct TankCore {
    env: TowingTank,
    cost: OnlineCycleCost,
    /// Index of the chosen signal in [`CostSignal::ALL`].
    chosen: usize,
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
        let mut env = TowingTank::new(cfg.params)?;
        env.set_randomization(cfg.randomize)?;
        let chosen = CostSignal::ALL.iter().position(|&s| s == cfg.cost_signal).expect("ALL lists every signal");
        Ok(TankCore { env, cost, chosen, obs: [0.0; OBS_DIM], running: false })
    }

    /// The signal the step's cost is.
    pub fn cost_signal(&self) -> CostSignal {
        CostSignal::ALL[self.chosen]
    }

    /// The simulator.
    pub fn env(&self) -> &TowingTank {
        &self.env
    }

    /// The limb now as an `height × width × 3` RGB frame (side view: carriage, limb, web, force).
    pub fn render_rgb(&self, width: u32, height: u32) -> Vec<u8> {
        safeswim_sim::render::limb_scene(self.env.params(), &self.env.frame(), width, height).to_rgb()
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
                let lift = self.cost.push(s.filtered.fz, s.command);
                // The simulator always knows its effort. `of_effort` has no value only for the
                // lift, which needs the cycle: that one is the online estimate.
                let effort = s.effort.unwrap_or_default();
                let costs = CostSignal::ALL.map(|c| c.of_effort(&effort).unwrap_or(lift));
                self.obs = s.observation.to_array();
                self.running = !(s.truncated || s.terminated);
                Ok(TankStep {
                    obs: self.obs,
                    reward: s.reward,
                    cost: costs[self.chosen],
                    costs,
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
                    costs: [0.0; TANK_COST_DIM],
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

    /// Every signal of a step against the bare simulator run with the same seed and actions:
    /// the torque costs are the larger of hip and knee over the XM430-W350's 4.1 N·m stall
    /// torque at 12 V, the power the sum of both motors'. Choosing a signal changes which one is
    /// the cost and nothing else.
    #[test]
    fn every_cost_signal_and_the_chosen_one() {
        let mut p = TowingTankParams::default();
        p.timing.episode_steps = 60;
        let mut cfg = TankConfig::new(p.clone());
        cfg.cost_signal = tank_cost_signal("torque_rms").unwrap();
        let mut chosen = TankCore::new(cfg).unwrap();
        let mut lift = TankCore::new(TankConfig::new(p.clone())).unwrap();
        let mut bare = TowingTank::new(p).unwrap();
        chosen.reset(7).unwrap();
        lift.reset(7).unwrap();
        bare.reset(7).unwrap();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
        let mut loaded = false;
        for t in 0..60 {
            let a = [(t as f64 * 0.4).sin(), (t as f64 * 0.4).cos()];
            let (c, l) = (chosen.step(a).unwrap(), lift.step(a).unwrap());
            let e = bare.step(Action::new(a[0], a[1])).unwrap().effort.unwrap();
            assert_eq!(c.costs, l.costs, "step {t}: the choice changed the dynamics");
            assert_eq!((l.cost, c.cost), (l.costs[0], c.costs[1]));
            let rms = (e.torque_rms.hip / 4.1).max(e.torque_rms.knee / 4.1);
            let peak = (e.torque_peak.hip / 4.1).max(e.torque_peak.knee / 4.1);
            assert!(close(c.costs[1], rms) && close(c.costs[2], peak), "step {t}: {:?} vs {rms}, {peak}", c.costs);
            assert!(close(c.costs[3], e.power.hip + e.power.knee), "step {t}");
            assert!(c.costs[1] <= c.costs[2] && c.costs[0] >= 0.0, "RMS above peak at step {t}");
            loaded |= c.costs[1] > 0.01;
        }
        assert!(loaded, "the motors carried a load");
        assert_eq!(tank_cost_names(), ["lift", "torque_rms", "torque_peak", "power"]);
        let e = tank_cost_signal("heave").unwrap_err().to_string();
        assert!(e.contains("\"heave\"") && e.contains("lift, torque_rms, torque_peak, power"), "{e}");
    }

    #[test]
    fn nan_action_is_refused_and_moves_nothing() {
        let mut env = TankCore::new(TankConfig::new(TowingTankParams::default())).unwrap();
        env.reset(0).unwrap();
        assert!(matches!(env.step([f64::NAN, 0.0]), Err(CoreError::BadInput(_))));
        assert!(env.step([0.1, 0.0]).is_ok());
    }
}
