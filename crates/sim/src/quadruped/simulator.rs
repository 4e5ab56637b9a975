//! The free-swimming quadruped: four limbs on a rigid body in a walled tank.
//!
//! One control step ([`Quadruped::step`], 1/control_rate_hz) takes a set-point per limb, limits
//! it (at most `action.max_step` from the previous set-point, then the joint limits) and runs
//! `physics_rate_hz / control_rate_hz` physics sub-steps, each in this order:
//! 1. **servos** of every limb track their set-point, ramped from the previous one as on the
//!    towing tank;
//! 0. **water** (with `[current]` on): the tank's current advances one step and the body takes
//!    the impulse of its change ([`RigidBody::follow_water`]);
//! 2. **limb loads**: each limb's servos move against the web's last load, then its kinematics
//!    and web load in the flow the body's motion relative to the water gives its hip
//!    ([`limb_flow`]), moment about its hip, plus the reaction of the thigh's inertia;
//! 3. **propulsor wrench**: the loads as body-frame wrenches about the CB, summed
//!    ([`net_wrench`]), plus optional process noise;
//! 4. **body**: the rigid body advances one RK4 step with that wrench held, in the water's
//!    frame when the current is on ([`RigidBody::step_in`]);
//! 5. **tank**: the walls and floor keep the body's box inside, and the surface keeps at least
//!    its lowest point in the water ([`Tank::constrain`]; with the free-surface model off the
//!    surface is a lid).
//!
//! The simulator reports the true state and loads (the paper's quadruped carries no
//! force/torque sensor). Runs are deterministic bit for bit given the reset seed; a non-finite
//! value ends the trial with [`QuadError::NonFinite`] instead of a panic.

use super::body::{BodyState, RigidBody};
use super::current::TankCurrent;
use super::limbs::{hip_positions, limb_flow, net_wrench, Limb, LimbLoad};
use super::math::{rotate, rotate_back, Vec3, Vec6};
use super::params::QuadrupedParams;
use super::tank::Tank;
use crate::noise::GaussianSampler;
use crate::params::{ParamsError, TowingTankParams};
use crate::towing_tank::SimRng;
use rand::{Rng, SeedableRng};
use safeswim_core::{EffortSum, JointEffort, JointPair, JointState, Wrench};

/// The body's position, attitude and velocity.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct QuadState {
    /// η = (x, y, z, roll, pitch, yaw): CB in the tank frame (m, z up) and ZYX Euler angles (rad).
    pub eta: [f64; 6],
    /// ν = (u, v, w, p, q, r): CB velocity and angular velocity in the body frame (m/s, rad/s).
    pub nu: [f64; 6],
}

/// What one control step produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadStep {
    /// Time at the end of the step (s).
    pub time: f64,
    /// Body state at the end of the step.
    pub state: QuadState,
    /// Net propulsor wrench in the body frame about the CB, averaged over the control step
    /// (N, N·m); process noise not included.
    pub propulsor: Wrench,
    /// Each limb's load (P1..P4), averaged over the control step; the `about_cb` wrenches sum to
    /// `propulsor`.
    pub limbs: [LimbLoad; 4],
    /// Set-points of P1..P4 in force during the step, after rate limiting and the joint limits.
    pub commands: [JointPair; 4],
    /// Measured servo angles and rates of P1..P4 at the end of the step.
    pub joints: [JointState; 4],
    /// Motor torque and electrical power of P1..P4's servos over the step.
    pub efforts: [JointEffort; 4],
    /// The water's velocity at the CB at the end of the step (m/s, tank frame; zero in still
    /// water).
    pub water: [f64; 3],
    /// True when the body touched a wall, the floor or the surface during the step.
    pub wall_contact: bool,
    /// True when the top of the body's box was at or above the water line after some physics
    /// step of this control step: the hull breached the surface (or, with the free-surface model
    /// off, pressed against the lid).
    pub at_surface: bool,
}

impl QuadState {
    /// The posture cost `pitch_excursion`: |pitch| of the body (rad), the ZYX Euler pitch θ of
    /// η, 0 when level, whichever way the nose points.
    pub fn pitch_excursion(&self) -> f64 {
        self.eta[4].abs()
    }
}

impl QuadStep {
    /// The posture cost `pitch_excursion` of the step: |pitch| at its end (rad).
    pub fn pitch_excursion(&self) -> f64 {
        self.state.pitch_excursion()
    }

    /// The posture cost `surface_contact` of the step: 1 when the hull reached the surface
    /// during it ([`Self::at_surface`]), else 0. Its mean over an episode is the fraction of
    /// steps spent breaching.
    pub fn surface_contact(&self) -> f64 {
        if self.at_surface {
            1.0
        } else {
            0.0
        }
    }
}

/// Why a quadruped call failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QuadError {
    /// A state or load became NaN or infinite; the trial is over.
    #[error("the quadruped simulation produced a non-finite {what} at control step {step}; the trial was stopped")]
    NonFinite {
        /// Which quantity.
        what: &'static str,
        /// Control step at which it was found.
        step: usize,
    },
    /// A set-point was NaN or infinite; nothing was stepped and the trial goes on.
    #[error("set-point of limb P{limb} is not finite (hip {hip}, knee {knee})")]
    NonFiniteSetpoint {
        /// Limb number, 1..=4.
        limb: usize,
        /// Hip set-point as given.
        hip: f64,
        /// Knee set-point as given.
        knee: f64,
    },
    /// A start pose lies outside the joint limits or is not finite.
    #[error("start pose of limb P{limb} (hip {hip}, knee {knee}) is outside the joint limits")]
    PoseOutsideLimits {
        /// Limb number, 1..=4.
        limb: usize,
        /// Hip angle as given.
        hip: f64,
        /// Knee angle as given.
        knee: f64,
    },
    /// `step` was called before a reset, or after a non-finite value ended the trial.
    #[error("the quadruped trial is not running: call reset first")]
    NotRunning,
}

/// The simulated free-swimming quadruped.
#[derive(Debug, Clone)]
pub struct Quadruped {
    limb_params: TowingTankParams,
    p: QuadrupedParams,
    body: RigidBody,
    tank: Tank,
    current: TankCurrent,
    limbs: [Limb; 4],
    state: BodyState,
    rng: SimRng,
    gauss: GaussianSampler,
    setpoints: [JointPair; 4],
    steps: usize,
    running: bool,
    dt: f64,
}

impl Quadruped {
    /// A quadruped whose limbs follow `limb` (geometry, servos, linkage, hydrodynamics, water,
    /// limits, timing, action scale; the carriage, sensor and filter sections do not apply) on
    /// the body and tank of `body`. Call [`Self::reset`] before stepping.
    pub fn new(limb: &TowingTankParams, body: QuadrupedParams) -> Result<Self, ParamsError> {
        limb.validate()?;
        body.validate()?;
        if limb.flow.any() {
            // Refused rather than ignored: the towing tank's terms live in the limb plane of a towed rig.
            return Err(ParamsError::Invalid {
                key: "flow".into(),
                reason: "the limb file's [flow] terms act on the towing tank; the quadruped's water moves with the [current] table of its body file".into(),
            });
        }
        let reach = limb.limb.thigh_length + limb.limb.shank_length;
        let hip_depth = body.tank.start[2] + body.hips.z;
        if hip_depth + reach > 0.0 || hip_depth - reach < -body.tank.depth {
            return Err(ParamsError::Invalid {
                key: "tank.start".into(),
                reason: format!(
                    "the limbs ({reach} m from hips at z = {hip_depth:.3} m) must stay between the floor and the surface at the start"
                ),
            });
        }
        let hips = hip_positions(&body.hips);
        let pose = limb.reset;
        let limbs = hips.map(|h| Limb::new(limb, h, pose));
        let dt = 1.0 / limb.timing.physics_rate_hz as f64;
        Ok(Quadruped {
            body: RigidBody::new(&body, &limb.water),
            tank: Tank::new(&body),
            current: TankCurrent::new(&body.current, &body.tank, dt),
            limbs,
            state: BodyState::default(),
            rng: SimRng::seed_from_u64(0),
            gauss: GaussianSampler::new(),
            setpoints: [pose; 4],
            steps: 0,
            running: false,
            dt,
            limb_params: limb.clone(),
            p: body,
        })
    }

    /// The body and tank parameters.
    pub fn params(&self) -> &QuadrupedParams {
        &self.p
    }

    /// The limb parameters.
    pub fn limb_params(&self) -> &TowingTankParams {
        &self.limb_params
    }

    /// The rigid body (mass, Coriolis, damping and restoring terms).
    pub fn body(&self) -> &RigidBody {
        &self.body
    }

    /// The limbs, P1..P4.
    pub fn limbs(&self) -> &[Limb; 4] {
        &self.limbs
    }

    /// The current body state.
    pub fn state(&self) -> QuadState {
        QuadState { eta: self.state.eta(), nu: self.state.nu }
    }

    /// Moves the body to `state` mid-trial (limbs and time unchanged), e.g. to start from a
    /// chosen attitude (ZYX Euler angles, turned into the quaternion the body integrates); a
    /// state outside the tank is put back on its walls at the next step.
    pub fn set_state(&mut self, state: QuadState) {
        self.state = BodyState::from_eta(&state.eta, &state.nu);
    }

    /// True when the body's box lies inside the tank (within `tol`, m).
    pub fn inside_tank(&self, tol: f64) -> bool {
        self.tank.contains(&self.state, tol)
    }

    /// Time since the reset (s).
    pub fn time(&self) -> f64 {
        self.steps as f64 / self.control_rate_hz()
    }

    /// Control steps per second (Hz).
    pub fn control_rate_hz(&self) -> f64 {
        self.limb_params.timing.control_rate_hz as f64
    }

    /// Control steps in a trial of `trial.duration`.
    pub fn trial_steps(&self) -> usize {
        self.p.trial_steps(self.control_rate_hz())
    }

    /// Starts a trial: the body at `tank.start`, level, heading +x and at rest, moved by the
    /// seeded start disturbances (when enabled; every seed, 0 included, disturbs), limbs at
    /// rest at `pose` (servo coordinates). The seed also drives the process noise and, on its
    /// own stream, the tank's current.
    pub fn reset(&mut self, seed: u64, pose: [JointPair; 4]) -> Result<QuadState, QuadError> {
        self.start(seed, pose, self.p.disturbance.enabled)
    }

    /// As [`Self::reset`] without start disturbances (process noise, if on, uses seed 0).
    pub fn reset_exact(&mut self, pose: [JointPair; 4]) -> Result<QuadState, QuadError> {
        self.start(0, pose, false)
    }

    /// Starts a trial with the body in `state` instead of at the start line (no start
    /// disturbance), limbs at rest at `pose` with the web's lags settled in the flow that state
    /// gives them; `seed` drives the process noise and the current. E.g. a body released
    /// drifting with the water: `nu` the current's velocity.
    pub fn reset_at(&mut self, seed: u64, state: QuadState, pose: [JointPair; 4]) -> Result<QuadState, QuadError> {
        self.check_pose(&pose)?;
        self.rng = SimRng::seed_from_u64(seed);
        self.begin(seed, pose, BodyState::from_eta(&state.eta, &state.nu))
    }

    fn check_pose(&self, pose: &[JointPair; 4]) -> Result<(), QuadError> {
        let limits = self.limb_params.limits;
        for (i, q) in pose.iter().enumerate() {
            if !q.is_finite() || !limits.contains(*q) {
                return Err(QuadError::PoseOutsideLimits { limb: i + 1, hip: q.hip, knee: q.knee });
            }
        }
        Ok(())
    }

    fn start(&mut self, seed: u64, pose: [JointPair; 4], disturb: bool) -> Result<QuadState, QuadError> {
        self.check_pose(&pose)?;
        self.rng = SimRng::seed_from_u64(seed);
        let start = self.p.tank.start;
        let (mut eta, mut nu) = ([start[0], start[1], start[2], 0.0, 0.0, 0.0], [0.0; 6]);
        if disturb {
            let d = self.p.disturbance;
            let amp = [
                d.position,
                d.position,
                d.position,
                d.attitude,
                d.attitude,
                d.attitude,
                d.linear_velocity,
                d.linear_velocity,
                d.linear_velocity,
                d.angular_velocity,
                d.angular_velocity,
                d.angular_velocity,
            ];
            for (k, a) in amp.iter().enumerate() {
                let x = a * (2.0 * self.rng.random::<f64>() - 1.0);
                if k < 6 {
                    eta[k] += x;
                } else {
                    nu[k - 6] += x;
                }
            }
        }
        self.begin(seed, pose, BodyState::from_eta(&eta, &nu))
    }

    fn begin(&mut self, seed: u64, pose: [JointPair; 4], s: BodyState) -> Result<QuadState, QuadError> {
        self.state = s;
        self.current.reset(seed);
        let waters = hip_waters(&self.current, &s, &self.limbs);
        for ((limb, q), water) in self.limbs.iter_mut().zip(pose).zip(waters) {
            let flow = limb_flow(limb.position(), &s.nu, water);
            limb.reset(&self.limb_params, q, &flow);
        }
        self.setpoints = pose;
        self.steps = 0;
        self.running = true;
        Ok(self.state())
    }

    /// One control step: set-points for P1..P4 (servo coordinates) move at most
    /// `action.max_step` from the previous ones and are clamped to the joint limits; the servos
    /// are fed them ramped over the step when `servo.ramp_setpoints` is on, as on the towing tank.
    pub fn step(&mut self, setpoints: [JointPair; 4]) -> Result<QuadStep, QuadError> {
        if !self.running {
            return Err(QuadError::NotRunning);
        }
        for (i, q) in setpoints.iter().enumerate() {
            if !q.is_finite() {
                return Err(QuadError::NonFiniteSetpoint { limb: i + 1, hip: q.hip, knee: q.knee });
            }
        }
        let lp = &self.limb_params;
        let max = lp.action.max_step;
        let from = self.setpoints;
        let mut to = from;
        for ((t, f), q) in to.iter_mut().zip(&from).zip(&setpoints) {
            let limited =
                JointPair::new(f.hip + (q.hip - f.hip).clamp(-max, max), f.knee + (q.knee - f.knee).clamp(-max, max));
            *t = lp.limits.clamp(limited);
        }
        self.setpoints = to;
        let n = lp.physics_per_control();
        let ramp = lp.servo.ramp_setpoints;
        let mut sum = [LimbLoad::default(); 4];
        let mut efforts = [EffortSum::default(); 4];
        let mut contact = false;
        let mut at_surface = false;
        let moving = self.current.enabled();
        for k in 1..=n {
            let f = k as f64 / n as f64;
            if moving {
                let change = self.current.step();
                let dv = self.current.velocity_change(&self.state.position, &change);
                self.body.follow_water(&mut self.state, dv);
            }
            let waters = hip_waters(&self.current, &self.state, &self.limbs);
            let mut loads = [LimbLoad::default(); 4];
            for (i, limb) in self.limbs.iter_mut().enumerate() {
                let target = if ramp {
                    JointPair::new(
                        from[i].hip + f * (to[i].hip - from[i].hip),
                        from[i].knee + f * (to[i].knee - from[i].knee),
                    )
                } else {
                    to[i]
                };
                let flow = limb_flow(limb.position(), &self.state.nu, waters[i]);
                let mut at_hip = limb.step(&self.limb_params, target, &flow, self.dt, &mut efforts[i]);
                at_hip.moment += limb.inertial_moment();
                loads[i] = LimbLoad::new(limb.position(), at_hip);
            }
            let w = net_wrench(&loads).to_array();
            let mut tau: Vec6 = w;
            let noise = self.p.process_noise;
            if noise.enabled {
                for (j, t) in tau.iter_mut().enumerate() {
                    let std = if j < 3 { noise.force_std } else { noise.moment_std };
                    *t += std * self.gauss.sample(&mut self.rng);
                }
            }
            if moving {
                self.body.step_in(&mut self.state, &tau, self.dt, &self.current);
            } else {
                self.body.step(&mut self.state, &tau, self.dt);
            }
            contact |= self.tank.constrain(&mut self.state);
            at_surface |= self.tank.at_surface(&self.state);
            for (acc, l) in sum.iter_mut().zip(&loads) {
                acc.at_hip.force[0] += l.at_hip.force[0];
                acc.at_hip.force[1] += l.at_hip.force[1];
                acc.at_hip.moment += l.at_hip.moment;
                acc.about_cb += l.about_cb;
            }
        }
        self.steps += 1;
        let inv = 1.0 / n as f64;
        let limbs = sum.map(|l| LimbLoad {
            at_hip: crate::paddle::PaddleLoad {
                force: [l.at_hip.force[0] * inv, l.at_hip.force[1] * inv],
                moment: l.at_hip.moment * inv,
            },
            about_cb: l.about_cb * inv,
        });
        let propulsor = net_wrench(&limbs);
        if !propulsor.is_finite() {
            return Err(self.fail("propulsor wrench"));
        }
        if !self.state.is_finite() {
            return Err(self.fail("body state"));
        }
        let joints = [0, 1, 2, 3].map(|i| self.limbs[i].joint_state());
        if !joints.iter().all(|j| j.angle.is_finite() && j.velocity.is_finite()) {
            return Err(self.fail("joint state"));
        }
        Ok(QuadStep {
            time: self.time(),
            state: self.state(),
            propulsor,
            limbs,
            commands: to,
            joints,
            efforts: std::array::from_fn(|i| efforts[i].finish(self.limbs[i].stall_torque())),
            water: if moving { self.current.velocity(&self.state.position) } else { [0.0; 3] },
            wall_contact: contact,
            at_surface,
        })
    }

    /// The tank's current and its stream.
    pub fn current(&self) -> &TankCurrent {
        &self.current
    }

    fn fail(&mut self, what: &'static str) -> QuadError {
        self.running = false;
        QuadError::NonFinite { what, step: self.steps }
    }
}

/// The water's velocity at each limb's hip of a body in state `s`, in body coordinates; exactly
/// zero in still water.
#[inline]
fn hip_waters(current: &TankCurrent, s: &BodyState, limbs: &[Limb; 4]) -> [Vec3; 4] {
    if !current.enabled() {
        return [[0.0; 3]; 4];
    }
    let r = s.rotation();
    limbs.each_ref().map(|limb| {
        let offset = rotate(&r, limb.position());
        let at: Vec3 = [0, 1, 2].map(|i| s.position[i] + offset[i]);
        rotate_back(&r, current.velocity(&at))
    })
}
