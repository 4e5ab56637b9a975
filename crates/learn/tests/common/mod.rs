//! A tiny deterministic environment for the learner's tests: two integrators (the "joints")
//! driven by the action, a phase clock, and forces that are closed-form functions of the joint
//! motion. Not a model of the limb — just enough structure that reward and cost depend on the
//! actions in a way a policy can learn.
//!
//! - `θ ← θ + a·max_step` per step, `θ̇ = Δθ / dt`;
//! - thrust `Fx = 0.5·θ̇_hip·cos(θ_knee) − 0.05·θ̇_hip²` (rewarding a hip swing coordinated
//!   with the knee, penalising speed), reward `r = Fx`;
//! - lift `Fz = 0.3·sin(θ_hip) + 0.1·θ̇_knee + noise`: a lift whose mean depends on the hip
//!   offset, so the half-cycle cost is not trivially zero;
//! - per-episode noise of amplitude 0.01 N from the reset seed;
//! - motor effort: torque `τ = 0.5·θ̇` on each joint (stall torque 1 N·m), power `τ·θ̇`, so the
//!   actuator-load cost grows with the joints' speed.
#![allow(dead_code)]

pub mod grads;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safeswim_core::demo::{Demonstration, DemonstrationSet};
use safeswim_core::gait::SinusoidalGait;
use safeswim_core::{
    Action, Env, EnvError, EnvSpec, Interval, JointEffort, JointLimits, JointPair, JointState, Observation, Step,
    Wrench,
};

pub const RATE: f64 = 20.0;
pub const MAX_STEP: f64 = 0.2;

pub struct Oscillator {
    pub steps: usize,
    t: usize,
    angle: JointPair,
    rng: ChaCha8Rng,
    running: bool,
    last: Observation,
}

impl Oscillator {
    pub fn new(steps: usize) -> Self {
        Oscillator {
            steps,
            t: 0,
            angle: JointPair::new(0.0, 0.0),
            rng: ChaCha8Rng::seed_from_u64(0),
            running: false,
            last: Observation::default(),
        }
    }

    fn observe(&self, vel: JointPair, wrench: Wrench) -> Observation {
        let ph = 2.0 * std::f64::consts::PI * 0.5 * self.t as f64 / RATE;
        Observation { joints: JointState { angle: self.angle, velocity: vel }, phase: [ph.sin(), ph.cos()], wrench }
    }
}

impl Env for Oscillator {
    fn spec(&self) -> EnvSpec {
        EnvSpec {
            control_rate_hz: RATE,
            episode_steps: self.steps,
            max_step: MAX_STEP,
            limits: JointLimits { hip: Interval::new(-3.0, 3.0), knee: Interval::new(-3.0, 3.0) },
            phase_clock_hz: 0.5,
        }
    }

    fn reset(&mut self, seed: u64) -> Result<Observation, EnvError> {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.t = 0;
        self.angle = JointPair::new(self.rng.random_range(-0.1..0.1), self.rng.random_range(-0.1..0.1));
        self.running = true;
        self.last = self.observe(JointPair::default(), Wrench::ZERO);
        Ok(self.last)
    }

    fn step(&mut self, a: Action) -> Result<Step, EnvError> {
        if !self.running {
            return Err(EnvError::NotRunning);
        }
        if !a.is_finite() {
            return Err(EnvError::NonFiniteAction { hip: a.hip, knee: a.knee });
        }
        let a = a.map(|x| x.clamp(-1.0, 1.0));
        let lim = self.spec().limits;
        let new = lim.clamp(JointPair::new(self.angle.hip + a.hip * MAX_STEP, self.angle.knee + a.knee * MAX_STEP));
        let vel = JointPair::new((new.hip - self.angle.hip) * RATE, (new.knee - self.angle.knee) * RATE);
        self.angle = new;
        self.t += 1;
        let noise = 0.01 * self.rng.random_range(-1.0..1.0);
        let fx = 0.5 * vel.hip * new.knee.cos() - 0.05 * vel.hip * vel.hip;
        let fz = 0.3 * new.hip.sin() + 0.1 * vel.knee + noise;
        let wrench = Wrench { fx, fz, ..Wrench::ZERO };
        let observation = self.observe(vel, wrench);
        self.last = observation;
        let truncated = self.t >= self.steps;
        self.running = !truncated;
        let torque = vel.map(|v| 0.5 * v);
        let effort = JointEffort {
            torque,
            torque_peak: torque.map(f64::abs),
            torque_rms: torque.map(f64::abs),
            power: JointPair::new(torque.hip * vel.hip, torque.knee * vel.knee),
            stall_torque: JointPair::new(1.0, 1.0),
        };
        Ok(Step {
            observation,
            reward: fx,
            filtered: wrench,
            raw: wrench,
            truth: None,
            command: new,
            effort: Some(effort),
            terminated: false,
            truncated,
        })
    }
}

/// Demonstrations of a sinusoidal "gait" in the oscillator: actions are the per-step change of
/// `θ_hip = 0.6 sin(2π·0.5·t)`, `θ_knee = 0.4 sin(2π·0.5·t + 1)`, normalised by `MAX_STEP`.
pub fn demonstrations(n: usize, steps: usize) -> DemonstrationSet {
    let mut demos = Vec::new();
    for i in 0..n {
        let mut env = Oscillator::new(steps);
        let mut obs = env.reset(100 + i as u64).unwrap();
        let target = |t: f64, amp: f64, ph: f64| amp * (2.0 * std::f64::consts::PI * 0.5 * t / RATE + ph).sin();
        let (mut observations, mut actions) = (Vec::new(), Vec::new());
        for t in 0..steps {
            let want = JointPair::new(target(t as f64 + 1.0, 0.6, 0.0), target(t as f64 + 1.0, 0.4, 1.0));
            let a = [
                ((want.hip - obs.joints.angle.hip) / MAX_STEP).clamp(-1.0, 1.0),
                ((want.knee - obs.joints.angle.knee) / MAX_STEP).clamp(-1.0, 1.0),
            ];
            observations.push(obs.to_array());
            actions.push(a);
            obs = env.step(JointPair::new(a[0], a[1])).unwrap().observation;
        }
        demos.push(Demonstration {
            gait: SinusoidalGait {
                amp_hip: 0.6,
                amp_knee: 0.4,
                freq_hz: 0.5,
                phase: 1.0,
                offset_hip: 0.0,
                offset_knee: 0.0,
            },
            seed: 100 + i as u64,
            mean_thrust: 0.0,
            mean_lift: 0.0,
            lift_variance: 0.0,
            average_cost: 0.0,
            period_steps: 40,
            period: None,
            observations,
            actions,
        });
    }
    DemonstrationSet::new(RATE, MAX_STEP, demos)
}

/// The oscillator on a rig that cannot read its servos' current: no motor effort.
pub struct NoEffort(pub Oscillator);

impl Env for NoEffort {
    fn spec(&self) -> EnvSpec {
        self.0.spec()
    }

    fn reset(&mut self, seed: u64) -> Result<Observation, EnvError> {
        self.0.reset(seed)
    }

    fn step(&mut self, a: Action) -> Result<Step, EnvError> {
        Ok(Step { effort: None, ..self.0.step(a)? })
    }
}

/// The oscillator with a reward a policy can only earn by learning: each step pays the hip
/// action it commanded (clamped to [−1, 1]), so the best policy drives the hip forward at full
/// rate until the limit and the return of a learner that improves must rise. A sign slip in the
/// surrogate or the advantage makes it fall instead.
pub struct Push(pub Oscillator);

impl Env for Push {
    fn spec(&self) -> EnvSpec {
        self.0.spec()
    }

    fn reset(&mut self, seed: u64) -> Result<Observation, EnvError> {
        self.0.reset(seed)
    }

    fn step(&mut self, a: Action) -> Result<Step, EnvError> {
        let mut s = self.0.step(a)?;
        s.reward = a.hip.clamp(-1.0, 1.0);
        Ok(s)
    }
}
