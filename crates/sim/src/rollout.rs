//! Playing a sinusoidal gait through the environment, and the metrics of the run.
//!
//! A gait is executed exactly as a policy would be: at every control step the action is the
//! change of set-point that brings the joints to the gait's angle at the next control instant,
//! normalised by the action scale (and clipped to [−1, 1], though every gait of the paper's
//! ranges stays inside: its largest per-step change is A·2πf/f_s ≈ 11° < 20°). The recorded
//! observations and actions are therefore valid demonstrations for imitation learning.

use crate::params::TowingTankParams;
use crate::towing_tank::TowingTank;
use safeswim_core::cost::average_cost;
use safeswim_core::cycle::GaitCycleDetector;
use safeswim_core::gait::SinusoidalGait;
use safeswim_core::spectrum::{cycle_length, CycleDetectionConfig};
use safeswim_core::{Action, Env, EnvError, JointEffort, JointPair, Wrench, ACT_DIM, OBS_DIM};

/// Everything recorded while a gait ran, one entry per control step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GaitRecord {
    /// Time at the end of each step (s).
    pub time: Vec<f64>,
    /// Observation before each action (what the policy would have seen).
    pub observations: Vec<[f64; OBS_DIM]>,
    /// Normalised action of each step.
    pub actions: Vec<[f64; ACT_DIM]>,
    /// Joint set-points sent during each step.
    pub command: Vec<JointPair>,
    /// Measured joint angles at the end of each step.
    pub measured: Vec<JointPair>,
    /// Last raw sample of each step (carriage frame).
    pub raw: Vec<Wrench>,
    /// Filtered, decimated wrench of each step.
    pub filtered: Vec<Wrench>,
    /// True hydrodynamic load at the end of each step.
    pub truth: Vec<Wrench>,
    /// Reward of each step.
    pub rewards: Vec<f64>,
    /// Motor torque and power of each step (zeros where the env does not report them).
    pub efforts: Vec<JointEffort>,
}

/// How hard the servos worked over a run, per joint.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct EffortSummary {
    /// Largest |motor torque| (N·m).
    pub peak_torque: JointPair,
    /// Root-mean-square motor torque (N·m).
    pub rms_torque: JointPair,
    /// Mean electrical power (W).
    pub mean_power: JointPair,
}

impl EffortSummary {
    /// Peak, RMS and mean over control steps that each summarise equally many physics steps.
    pub fn of(efforts: &[JointEffort]) -> Self {
        let n = efforts.len().max(1) as f64;
        let mut s = EffortSummary::default();
        for e in efforts {
            s.peak_torque.hip = s.peak_torque.hip.max(e.torque_peak.hip);
            s.peak_torque.knee = s.peak_torque.knee.max(e.torque_peak.knee);
            s.rms_torque.hip += e.torque_rms.hip * e.torque_rms.hip / n;
            s.rms_torque.knee += e.torque_rms.knee * e.torque_rms.knee / n;
            s.mean_power.hip += e.power.hip / n;
            s.mean_power.knee += e.power.knee / n;
        }
        s.rms_torque = s.rms_torque.map(f64::sqrt);
        s
    }
}

/// Summary of a gait run, all from the filtered 20 Hz signals the learner would see.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GaitMetrics {
    /// Time-averaged thrust, mean Fx (N).
    pub mean_thrust: f64,
    /// Time-averaged lift, mean Fz (N).
    pub mean_lift: f64,
    /// Population variance of Fz (N²).
    pub lift_variance: f64,
    /// Average half-cycle cost, mean of |Fz_t + Fz(t − P/2)| (N; [`safeswim_core::cost`]).
    pub average_cost: f64,
    /// Cycle length `H = ⌊P⌋` (control steps).
    pub period_steps: usize,
    /// The refined period `P` (control steps, fractional) the cost's lag is half of.
    pub period: f64,
    /// Cycle frequency (Hz, [`safeswim_core::cycle`]), or the gait frequency when nothing
    /// oscillated.
    pub frequency_hz: f64,
    /// How well the record repeats at `H`, `1 − D(H)` (0 for the fallback).
    pub cycle_confidence: f64,
    /// RMS of `‖q_{t+H} − q_t‖` of the joint commands (rad).
    pub closure_error_rad: f64,
    /// Undiscounted sum of rewards.
    pub episode_reward: f64,
}

/// Builds an environment that runs `gait` for `steps` control steps: episode length, phase
/// clock (the gait frequency) and reset pose (the gait's pose at t = 0, inside the limits).
pub fn gait_env(params: &TowingTankParams, gait: &SinusoidalGait, steps: usize) -> Result<TowingTank, EnvError> {
    let mut env = TowingTank::new(params.clone()).map_err(|e| EnvError::Device(e.to_string()))?;
    env.set_episode_steps(steps);
    env.set_phase_clock(gait.freq_hz).map_err(|e| EnvError::Device(e.to_string()))?;
    let start = params.limits.clamp(gait.angles(0.0));
    env.set_reset_pose(start).map_err(|e| EnvError::Device(e.to_string()))?;
    Ok(env)
}

/// Runs `gait` on a fresh environment for `steps` control steps with noise seed `seed`.
pub fn run_gait(
    params: &TowingTankParams,
    gait: &SinusoidalGait,
    steps: usize,
    seed: u64,
) -> Result<GaitRecord, EnvError> {
    gait.validate().map_err(|e| EnvError::Device(e.to_string()))?;
    let mut env = gait_env(params, gait, steps)?;
    play_gait(&mut env, gait, seed)
}

/// Plays `gait` for one episode on any env already set up for it (episode length, phase clock
/// at the gait frequency, reset pose at the gait's start): each step's action moves the
/// set-point towards the gait's angle at the end of the step, as far as the action scale allows.
/// The simulator and a rig record the same way.
pub fn play_gait<E: Env>(env: &mut E, gait: &SinusoidalGait, seed: u64) -> Result<GaitRecord, EnvError> {
    let spec = env.spec();
    let (rate, max_step, limits) = (spec.control_rate_hz, spec.max_step, spec.limits);
    let mut obs = env.reset(seed)?;
    let mut setpoint = limits.clamp(gait.angles(0.0));
    let mut rec = GaitRecord::default();
    for k in 0..spec.episode_steps {
        let goal = limits.clamp(gait.angles((k + 1) as f64 / rate));
        let action = Action::new(
            ((goal.hip - setpoint.hip) / max_step).clamp(-1.0, 1.0),
            ((goal.knee - setpoint.knee) / max_step).clamp(-1.0, 1.0),
        );
        let step = env.step(action)?;
        setpoint = step.command;
        rec.time.push((k + 1) as f64 / rate);
        rec.observations.push(obs.to_array());
        rec.actions.push(action.to_array());
        rec.command.push(step.command);
        rec.measured.push(step.observation.joints.angle);
        rec.raw.push(step.raw);
        rec.filtered.push(step.filtered);
        rec.truth.push(step.truth.unwrap_or_default());
        rec.rewards.push(step.reward);
        rec.efforts.push(step.effort.unwrap_or_default());
        obs = step.observation;
        if step.terminated || step.truncated {
            break;
        }
    }
    Ok(rec)
}

fn mean(xs: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for x in xs {
        s += x;
        n += 1;
    }
    if n == 0 {
        0.0
    } else {
        s / n as f64
    }
}

impl GaitRecord {
    /// Peak and RMS motor torque and mean electrical power of the run.
    pub fn effort(&self) -> EffortSummary {
        EffortSummary::of(&self.efforts)
    }

    /// Metrics of the run. The cycle length is the gait's cycle of the joint commands and the
    /// filtered Fz, as the learner computes it; `fallback_hz` (the gait frequency) is used when
    /// neither oscillates.
    pub fn metrics(&self, control_rate_hz: f64, fallback_hz: f64) -> GaitMetrics {
        let fz: Vec<f64> = self.filtered.iter().map(|w| w.fz).collect();
        let mean_thrust = mean(self.filtered.iter().map(|w| w.fx));
        let mean_lift = mean(fz.iter().copied());
        let lift_variance = mean(fz.iter().map(|z| (z - mean_lift).powi(2)));
        let cfg = CycleDetectionConfig { sample_rate_hz: control_rate_hz, ..CycleDetectionConfig::default() };
        let (frequency_hz, period_steps, period, cycle_confidence, closure_error_rad) =
            match GaitCycleDetector::new(cfg).detect(&fz, &self.command) {
                Ok(c) => (c.frequency_hz, c.period_steps, c.period, c.confidence, c.closure_error_rad),
                Err(_) => {
                    let h = cycle_length(control_rate_hz, fallback_hz);
                    let start = cfg.settle_start(fz.len());
                    let closure = safeswim_core::cycle::closure_error(&self.command, h, start);
                    (fallback_hz, h, control_rate_hz / fallback_hz, 0.0, closure)
                }
            };
        let average_cost = average_cost(&fz, period, cfg.half_cycle_lag);
        GaitMetrics {
            mean_thrust,
            mean_lift,
            lift_variance,
            average_cost,
            period_steps,
            period,
            frequency_hz,
            cycle_confidence,
            closure_error_rad,
            episode_reward: self.rewards.iter().sum(),
        }
    }
}

/// Runs `gait` and returns its metrics only (what the brute-force search needs).
pub fn evaluate_gait(
    params: &TowingTankParams,
    gait: &SinusoidalGait,
    steps: usize,
    seed: u64,
) -> Result<GaitMetrics, EnvError> {
    let rec = run_gait(params, gait, steps, seed)?;
    Ok(rec.metrics(params.timing.control_rate_hz as f64, gait.freq_hz))
}
