//! The towing-tank environment: the paper's single limb on a carriage, as a CMDP.
//!
//! One control step (`step`) runs, for each physics sub-step:
//! 1. **servos** track the set-point (ramped from the previous one when configured);
//! 2. **kinematics**: the knee four-bar turns the knee servo angle into the knee angle, and the
//!    limb pose and strip velocities follow;
//! 3. **paddle forces**: blade-element strips with folding, Wagner lag and added mass;
//! 4. **sensor**: the load the sensor carries (plus web weight, buoyancy and inertia) is sampled
//!    at the native rate with noise and drift and run through the signal chain (tare, rotation,
//!    Kalman filter, decimation).
//!
//! The observation, reward and forces of the control step come out of the last stage. Non-finite
//! values anywhere end the episode with [`EnvError::NonFiniteSignal`] rather than a panic.

use crate::flow::FlowField;
use crate::kinematics::{LimbPose, Vec2};
use crate::limb_servos::LimbServos;
use crate::paddle::{LimbFlow, Paddle, PaddleLoad};
use crate::params::{ParamsError, TowingTankParams};
use crate::sensor::{felt_load, rotate, to_sensor_frame, web_centroid, ForceSensor, WebMotion};
use crate::servo::Drive;
use rand::SeedableRng;
use safeswim_core::chain::ForceChain;
use safeswim_core::randomize::Randomization;
use safeswim_core::{Action, EffortSum, Env, EnvError, EnvSpec, JointPair, JointState, Observation, Step, Wrench};
use std::f64::consts::TAU;

/// The simulator's random number generator: PCG-64 (MCG variant), fast enough to draw six
/// Gaussian noise values per sensor sample, portable and reproducible bit for bit from its seed.
pub type SimRng = rand_pcg::Pcg64Mcg;

/// The force chain for `p`'s rates and filter, with [`TowingTankParams::filter_noise`].
fn force_chain(p: &TowingTankParams) -> ForceChain {
    let factor = (p.timing.sensor_rate_hz / p.timing.control_rate_hz) as usize;
    ForceChain::new(&p.filter, p.timing.sensor_rate_hz as f64, factor, p.filter_noise())
}

/// `base` with the drawn `values` at their dotted keys, validated.
fn randomized(base: &TowingTankParams, values: &[(String, f64)]) -> Result<TowingTankParams, ParamsError> {
    let p = safeswim_core::overrides::apply(base, &Randomization::overrides(values))
        .map_err(|e| ParamsError::Invalid { key: "randomize".into(), reason: e.to_string() })?;
    p.validate()?;
    Ok(p)
}

/// The simulated towing tank. Implements [`Env`].
#[derive(Debug, Clone)]
pub struct TowingTank {
    p: TowingTankParams,
    paddle: Paddle,
    sensor: ForceSensor,
    chain: ForceChain,
    servos: LimbServos,
    flow: FlowField,
    rng: SimRng,
    reset_pose: JointPair,
    phase_clock_hz: f64,
    /// Set-point in force during the current control step and the one before it.
    setpoint: JointPair,
    previous_setpoint: JointPair,
    steps: usize,
    running: bool,
    /// Values of the previous physics sub-step, for finite differences.
    last_centroid_vel: Vec2,
    last_shank_rate: f64,
    last_pose: LimbPose,
    last_load: PaddleLoad,
    effort: EffortSum,
    dt_physics: f64,
    /// Domain randomisation: the parameters it draws from, and what it drew for this episode.
    randomize: Option<Box<(TowingTankParams, Randomization)>>,
    drawn: Vec<(String, f64)>,
}

impl TowingTank {
    /// A towing tank with the given (validated) parameters.
    pub fn new(p: TowingTankParams) -> Result<Self, ParamsError> {
        p.validate()?;
        let dt_physics = 1.0 / p.timing.physics_rate_hz as f64;
        Ok(TowingTank {
            paddle: Paddle::new(&p),
            sensor: ForceSensor::new(&p.sensor, dt_physics),
            chain: force_chain(&p),
            servos: LimbServos::new(&p, p.reset)?,
            flow: FlowField::new(&p.flow, p.carriage.speed, dt_physics),
            rng: SimRng::seed_from_u64(0),
            reset_pose: p.reset,
            phase_clock_hz: p.observation.phase_clock_hz,
            setpoint: p.reset,
            previous_setpoint: p.reset,
            steps: 0,
            running: false,
            last_centroid_vel: [0.0; 2],
            last_shank_rate: 0.0,
            last_pose: LimbPose::default(),
            last_load: PaddleLoad::default(),
            effort: EffortSum::default(),
            dt_physics,
            randomize: None,
            drawn: Vec::new(),
            p,
        })
    }

    /// Draws the parameters `r` names afresh at every reset, from the reset's seed, on top of
    /// the current parameters. Refused unless both ends of every distribution give a valid
    /// parameter file; an empty `r` switches randomisation off.
    pub fn set_randomization(&mut self, r: Randomization) -> Result<(), ParamsError> {
        let base = self.randomize.as_ref().map_or_else(|| self.p.clone(), |b| b.0.clone());
        if r.is_empty() {
            self.randomize = None;
            self.drawn.clear();
            return self.rebuild(base);
        }
        // A refused table leaves the env as it was.
        r.validate().map_err(|e| ParamsError::Invalid { key: "randomize".into(), reason: e.to_string() })?;
        for end in r.extremes() {
            randomized(&base, &end)?;
        }
        self.randomize = Some(Box::new((base, r)));
        Ok(())
    }

    /// Replaces the parameters by `p`, keeping the reset pose, phase clock and randomisation.
    fn rebuild(&mut self, p: TowingTankParams) -> Result<(), ParamsError> {
        let mut fresh = TowingTank::new(p)?;
        fresh.reset_pose = self.reset_pose;
        fresh.phase_clock_hz = self.phase_clock_hz;
        fresh.randomize = self.randomize.take();
        *self = fresh;
        Ok(())
    }

    /// The parameters in use.
    pub fn params(&self) -> &TowingTankParams {
        &self.p
    }

    /// Sets the pose later resets start from (servo coordinates); it must lie inside the limits.
    pub fn set_reset_pose(&mut self, pose: JointPair) -> Result<(), ParamsError> {
        if !pose.is_finite() || !self.p.limits.contains(pose) {
            return Err(ParamsError::Invalid {
                key: "reset".into(),
                reason: format!("pose ({}, {}) is outside the joint limits", pose.hip, pose.knee),
            });
        }
        self.reset_pose = pose;
        Ok(())
    }

    /// Sets the frequency of the observation's phase clock (Hz).
    pub fn set_phase_clock(&mut self, hz: f64) -> Result<(), ParamsError> {
        if !(hz.is_finite() && hz > 0.0) {
            return Err(ParamsError::Invalid { key: "observation.phase_clock_hz".into(), reason: format!("got {hz}") });
        }
        self.phase_clock_hz = hz;
        Ok(())
    }

    /// Sets the episode length in control steps.
    pub fn set_episode_steps(&mut self, steps: usize) {
        self.p.timing.episode_steps = steps.max(1);
        if let Some(r) = &mut self.randomize {
            r.0.timing.episode_steps = steps.max(1);
        }
    }

    /// Time since the start of the episode (s).
    pub fn time(&self) -> f64 {
        self.steps as f64 / self.p.timing.control_rate_hz as f64
    }

    /// Measured joint angles and rates (servo coordinates).
    pub fn joint_state(&self) -> JointState {
        self.servos.joint_state()
    }

    /// The resolved drives of the hip and knee servos.
    pub fn drives(&self) -> &[Drive; 2] {
        self.servos.drives()
    }

    /// The current limb pose (knee angle after the four-bar).
    pub fn pose(&self) -> LimbPose {
        self.last_pose
    }

    /// The fold state of each web strip (1 spread, `folding.factor` folded).
    pub fn fold_states(&self) -> &[f64] {
        self.paddle.fold_states()
    }

    /// The hydrodynamic load on the web at the last physics step (true, before the sensor).
    pub fn web_load(&self) -> PaddleLoad {
        self.last_load
    }

    /// The limb as it is now, for a picture ([`crate::render::limb_scene`]).
    pub fn frame(&self) -> crate::render::LimbFrame {
        crate::render::LimbFrame {
            time: self.time(),
            pose: self.last_pose,
            folds: self.paddle.fold_states().to_vec(),
            force: self.last_load.force,
        }
    }

    fn phase(&self) -> [f64; 2] {
        let (s, c) = (TAU * self.phase_clock_hz * self.time()).sin_cos();
        [s, c]
    }

    fn pose_from_servos(&self, knee_rate: f64) -> LimbPose {
        let s = &self.servos;
        let knee = self.p.linkage.knee_angle(s.knee.angle);
        LimbPose::new(self.p.limb.thigh_length, s.hip.angle, s.hip.velocity, knee, knee_rate)
    }

    /// Starts an episode from `pose` (servo coordinates); see [`Env::reset`].
    pub fn reset_with_pose(&mut self, seed: u64, pose: JointPair) -> Result<Observation, EnvError> {
        self.set_reset_pose(pose).map_err(|e| EnvError::Device(e.to_string()))?;
        self.reset(seed)
    }

    /// The sensor-frame reading of the still limb in still water (the tare), averaged.
    fn take_tare(&mut self, pose: &LimbPose) -> Wrench {
        let still = felt_load(&self.p, pose, [0.0; 2], 0.0, &WebMotion::default());
        let truth = to_sensor_frame(still, pose.shank);
        let n = self.p.sensor.tare_samples.max(1);
        let mut sum = Wrench::ZERO;
        for _ in 0..n {
            sum += self.sensor.sample(truth, &mut self.rng);
        }
        sum * (1.0 / n as f64)
    }

    /// One physics sub-step towards `target`; returns the felt load and the true hydro load.
    #[inline]
    fn physics_step(&mut self, target: JointPair) -> (Wrench, Wrench) {
        let dt = self.dt_physics;
        self.servos.step(target, dt, &mut self.effort);
        let (pose, ratio) = self.servos.pose(&self.p);
        self.flow.step();
        let tow = LimbFlow { base: self.flow.mount_velocity(), pitch_rate: 0.0 };
        let origin = pose.point(self.p.sensor.position_on_shank);
        let load = self.paddle.step(&self.p, &pose, &tow, dt, origin);
        self.servos.carry(&load, origin, &pose, ratio);
        let centroid_vel = pose.point_velocity(web_centroid(&self.p));
        let motion = WebMotion {
            centroid_acc: [
                (centroid_vel[0] - self.last_centroid_vel[0]) / dt,
                (centroid_vel[1] - self.last_centroid_vel[1]) / dt,
            ],
            shank_acc: (pose.shank_rate - self.last_shank_rate) / dt,
        };
        self.last_centroid_vel = centroid_vel;
        self.last_shank_rate = pose.shank_rate;
        self.last_pose = pose;
        self.last_load = load;
        let felt = felt_load(&self.p, &pose, load.force, load.moment, &motion);
        let truth = Wrench { fx: load.force[0], fz: load.force[1], my: load.moment, ..Wrench::ZERO };
        (felt, truth)
    }

    fn observation(&self, wrench: Wrench) -> Observation {
        Observation { joints: self.joint_state(), phase: self.phase(), wrench }
    }

    fn fail(&mut self, what: &'static str) -> EnvError {
        self.running = false;
        EnvError::NonFiniteSignal { what, step: self.steps }
    }
}

impl Env for TowingTank {
    fn spec(&self) -> EnvSpec {
        EnvSpec {
            control_rate_hz: self.p.timing.control_rate_hz as f64,
            episode_steps: self.p.timing.episode_steps,
            max_step: self.p.action.max_step,
            limits: self.p.limits,
            phase_clock_hz: self.phase_clock_hz,
        }
    }

    fn reset(&mut self, seed: u64) -> Result<Observation, EnvError> {
        if let Some(r) = &self.randomize {
            let drawn = r.1.sample(seed);
            let p = randomized(&r.0, &drawn).map_err(|e| EnvError::Device(e.to_string()))?;
            self.rebuild(p).map_err(|e| EnvError::Device(e.to_string()))?;
            self.drawn = drawn;
        }
        self.rng = SimRng::seed_from_u64(seed);
        let pose0 = self.reset_pose;
        self.servos.reset(pose0);
        self.setpoint = pose0;
        self.previous_setpoint = pose0;
        self.steps = 0;
        let pose = self.pose_from_servos(0.0);
        self.last_centroid_vel = pose.point_velocity(web_centroid(&self.p));
        self.last_shank_rate = 0.0;
        self.last_pose = pose;
        self.sensor.reset(&self.p.sensor, &mut self.rng);
        let tare = if self.p.sensor.tare { self.take_tare(&pose) } else { Wrench::ZERO };
        self.chain.reset(tare);
        // The carriage is now at speed: the flow around the still limb is taken as established,
        // with every lag at its steady state (in the disturbed flow of the episode's start).
        self.flow.reset(seed);
        let tow = LimbFlow { base: self.flow.mount_velocity(), pitch_rate: 0.0 };
        self.paddle.reset(&self.p, &pose, &tow);
        let origin = pose.point(self.p.sensor.position_on_shank);
        let load = self.paddle.step(&self.p, &pose, &tow, self.dt_physics, origin);
        self.last_load = load;
        let (_, ratio) = self.servos.pose(&self.p);
        self.servos.carry(&load, origin, &pose, ratio);
        let felt = felt_load(&self.p, &pose, load.force, load.moment, &WebMotion::default());
        let first = self.sensor.sample(to_sensor_frame(felt, pose.shank), &mut self.rng);
        let (s, c) = pose.shank.sin_cos();
        let raw = self.chain.prime(first, s, c);
        self.running = true;
        let obs = self.observation(raw);
        if !obs.is_finite() {
            return Err(self.fail("observation at reset"));
        }
        Ok(obs)
    }

    fn episode_params(&self) -> Vec<(String, f64)> {
        self.drawn.clone()
    }

    fn step(&mut self, action: Action) -> Result<Step, EnvError> {
        if !self.running {
            return Err(EnvError::NotRunning);
        }
        if !action.is_finite() {
            return Err(EnvError::NonFiniteAction { hip: action.hip, knee: action.knee });
        }
        let a = action.map(|x| x.clamp(-1.0, 1.0));
        let step = self.p.action.max_step;
        let target = JointPair::new(self.setpoint.hip + a.hip * step, self.setpoint.knee + a.knee * step);
        self.advance(target)
    }
}

impl TowingTank {
    /// One control step towards the absolute set-point `setpoint` (servo coordinates, clamped to
    /// the joint limits), without the action's per-step limit: how a logged rig command is
    /// replayed (`calibrate`). [`Env::step`] is this with the set-point moved by the action.
    pub fn step_to(&mut self, setpoint: JointPair) -> Result<Step, EnvError> {
        if !self.running {
            return Err(EnvError::NotRunning);
        }
        if !setpoint.is_finite() {
            return Err(EnvError::NonFiniteAction { hip: setpoint.hip, knee: setpoint.knee });
        }
        self.advance(setpoint)
    }

    fn advance(&mut self, target: JointPair) -> Result<Step, EnvError> {
        self.previous_setpoint = self.setpoint;
        self.setpoint = self.p.limits.clamp(target);
        let n_physics = self.p.physics_per_control();
        let n_sensor = self.p.sensor_per_physics();
        let (from, to) = (self.previous_setpoint, self.setpoint);
        let mut raw = Wrench::ZERO;
        let mut filtered = None;
        self.effort = EffortSum::default();
        let mut truth = Wrench::ZERO;
        for k in 1..=n_physics {
            let target = if self.p.servo.ramp_setpoints {
                let f = k as f64 / n_physics as f64;
                JointPair::new(from.hip + f * (to.hip - from.hip), from.knee + f * (to.knee - from.knee))
            } else {
                to
            };
            let (felt, hydro) = self.physics_step(target);
            truth = hydro;
            // The load is held over the physics step; the shank angle the rig would measure is
            // the same for each of its samples.
            // e_s = (cos σ, −sin σ) already holds the rotation's sine and cosine.
            let (s, c) = (-self.last_pose.along[1], self.last_pose.along[0]);
            let in_sensor = rotate(felt, s, c);
            self.sensor.drift(&mut self.rng);
            for _ in 0..n_sensor {
                let sample = self.sensor.sample(in_sensor, &mut self.rng);
                let (r, out) = self.chain.push(sample, s, c);
                raw = r;
                if out.is_some() {
                    filtered = out;
                }
            }
        }
        self.steps += 1;
        let filtered = match filtered {
            Some(f) if f.is_finite() => f,
            _ => return Err(self.fail("filtered wrench")),
        };
        if !truth.is_finite() || !self.joint_state().angle.is_finite() {
            return Err(self.fail("limb state"));
        }
        let truncated = self.steps >= self.p.timing.episode_steps;
        if truncated {
            self.running = false;
        }
        Ok(Step {
            observation: self.observation(filtered),
            reward: self.p.reward.thrust_gain * filtered.fx,
            filtered,
            raw,
            truth: Some(truth),
            command: self.setpoint,
            effort: Some(self.effort.finish(self.servos.stall_torque())),
            terminated: false,
            truncated,
        })
    }
}
