//! The free-swimming quadruped as a per-step CMDP.
//!
//! - **Action**, normalised to `[-1, 1]` and scaled by the limbs' `action.max_step` (20° per
//!   step by default) as a change of the joint set-points:
//!   - [`ActionMode::Pairs`] (4 values): `[hip_A, knee_A, hip_B, knee_B]`, A = the diagonal pair
//!     {P1 front left, P4 rear right}, B = {P2 front right, P3 rear left}: the paper's diagonal
//!     coordination, both limbs of a pair moving alike;
//!   - [`ActionMode::Limbs`] (8 values): `[hip_P1, knee_P1, …, hip_P4, knee_P4]`.
//! - **Observation** (28 values): η = (x, y, z, roll, pitch, yaw), ν = (u, v, w, p, q, r), then
//!   the servo angles of P1..P4 (hip, knee each) and their rates.
//! - **Reward**: forward progress `Δx` of the centre of buoyancy in the tank frame (m per step).
//! - **Cost**: every step computes the signals of [`QUAD_COST_NAMES`] ([`QuadStepOut::costs`]):
//!   `lift`, the online half-cycle cost ([`safeswim_core::online_cycle`]) of the net propulsor
//!   lift `Fz` (body frame), what the body still feels of the limbs' lift after the diagonal
//!   pairs' half-cycle cancellation; and the posture costs `pitch_excursion` (|pitch|, rad) and
//!   `surface_contact` (1 while the hull breaches the surface), from
//!   [`safeswim_sim::QuadStep`]. The chosen one ([`QuadCore::with_cost`], the lift by default)
//!   is the step's cost.
//! - **Episode**: the trial duration of the quadruped parameters (6 s = 120 steps by default);
//!   a non-finite state terminates it.

use crate::error::CoreError;
use safeswim_core::online_cycle::{OnlineCycleConfig, OnlineCycleCost};
use safeswim_core::spectrum::cycle_length;
use safeswim_core::JointPair;
use safeswim_sim::{QuadError, Quadruped, QuadrupedParams, TowingTankParams};

/// Number of observation values.
pub const QUAD_OBS_DIM: usize = 28;

/// The quadruped's cost signals, in the order of [`QuadStepOut::costs`]: the net lift's
/// half-cycle cost (N), |pitch| (rad), surface contact (0 or 1).
pub const QUAD_COST_NAMES: [&str; 3] = ["lift", "pitch_excursion", "surface_contact"];

/// How the action maps onto the eight joints.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionMode {
    /// Four values, one hip/knee change per diagonal pair.
    Pairs,
    /// Eight values, one hip/knee change per limb.
    Limbs,
}

impl ActionMode {
    /// Number of action values.
    pub fn dim(self) -> usize {
        match self {
            ActionMode::Pairs => 4,
            ActionMode::Limbs => 8,
        }
    }

    /// Parses `"pairs"` or `"limbs"`.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            "pairs" => Ok(ActionMode::Pairs),
            "limbs" => Ok(ActionMode::Limbs),
            _ => Err(format!("action_mode must be \"pairs\" or \"limbs\", got {s:?}")),
        }
    }
}

/// What one quadruped step hands to Python.
#[derive(Debug, Clone, PartialEq)]
pub struct QuadStepOut {
    /// Observation after the step.
    pub obs: [f64; QUAD_OBS_DIM],
    /// Δx (m).
    pub reward: f64,
    /// The chosen signal's cost: by default the online half-cycle cost of the net lift (N).
    pub cost: f64,
    /// Every signal's cost, in [`QUAD_COST_NAMES`] order.
    pub costs: [f64; 3],
    /// Non-finite state: the episode is over.
    pub terminated: bool,
    /// The trial's duration is reached.
    pub truncated: bool,
    /// Net propulsor wrench, body frame about the CB.
    pub propulsor: [f64; 6],
    /// Mean motor torque over the step (N·m), P1 hip, P1 knee, …, P4 knee.
    pub motor_torque: [f64; 8],
    /// Mean electrical power over the step (W), same order.
    pub motor_power: [f64; 8],
    /// The body touched a wall, the floor or the surface.
    pub wall_contact: bool,
    /// Cycle length in force for the cost.
    pub cycle_steps: usize,
    /// Whether it was detected.
    pub cycle_detected: bool,
    /// The simulator's message when it stopped the episode.
    pub error: Option<String>,
}

/// One quadruped environment.
#[derive(Debug)]
pub struct QuadCore {
    sim: Quadruped,
    mode: ActionMode,
    cost: OnlineCycleCost,
    /// Index of the chosen signal in [`QUAD_COST_NAMES`].
    chosen: usize,
    setpoints: [JointPair; 4],
    obs: [f64; QUAD_OBS_DIM],
    steps: usize,
    episode_steps: usize,
    running: bool,
    /// Centre-of-buoyancy positions since the reset, for pictures.
    trail: Vec<[f64; 3]>,
    /// The last step's net propulsor force (surge, heave; N), for pictures.
    force: [f64; 2],
}

impl QuadCore {
    /// A quadruped with limbs `limb`, body `body`, action `mode`; the cost's fallback `H` is the
    /// limbs' phase clock period.
    pub fn new(
        limb: &TowingTankParams,
        body: QuadrupedParams,
        mode: ActionMode,
        mut cost: OnlineCycleConfig,
    ) -> Result<Self, CoreError> {
        let sim = Quadruped::new(limb, body)?;
        let fs = sim.control_rate_hz();
        cost.detection.sample_rate_hz = fs;
        cost.fallback_period_steps = cycle_length(fs, limb.observation.phase_clock_hz);
        let cost = OnlineCycleCost::new(cost)?;
        Ok(QuadCore {
            episode_steps: sim.trial_steps(),
            setpoints: [limb.reset; 4],
            sim,
            mode,
            cost,
            chosen: 0,
            obs: [0.0; QUAD_OBS_DIM],
            steps: 0,
            running: false,
            trail: Vec::new(),
            force: [0.0; 2],
        })
    }

    /// The trial now as a `height × width × 3` RGB frame, the tank from above over the tank
    /// from the side (each as tall as it needs at `width`); returns the frame and its height.
    pub fn render_rgb(&self, width: u32) -> (Vec<u8>, u32) {
        use safeswim_sim::render::{fitted_height, quad_scene, Projection, QuadFrame};
        let body = self.sim.params();
        let f = QuadFrame {
            time: self.sim.time(),
            state: self.sim.state(),
            limbs: self.sim.limbs().each_ref().map(|l| l.pose()),
            trail: self.trail.clone(),
            force: self.force,
        };
        let mut rgb = Vec::new();
        let mut height = 0;
        for how in [Projection::Top, Projection::Side] {
            let h = fitted_height(body, how, width);
            rgb.extend(quad_scene(body, self.sim.limb_params(), &f, how, width, h).to_rgb());
            height += h;
        }
        (rgb, height)
    }

    /// The same environment with the cost signal called `name` as its step's cost; an unknown
    /// name is refused with the valid ones listed.
    pub fn with_cost(mut self, name: &str) -> Result<Self, CoreError> {
        self.chosen = QUAD_COST_NAMES
            .iter()
            .position(|&n| n == name)
            .ok_or_else(|| CoreError::unknown_cost(name, &QUAD_COST_NAMES))?;
        Ok(self)
    }

    /// The name of the signal the step's cost is.
    pub fn cost_name(&self) -> &'static str {
        QUAD_COST_NAMES[self.chosen]
    }

    /// Action mode.
    pub fn mode(&self) -> ActionMode {
        self.mode
    }

    /// The simulator.
    pub fn sim(&self) -> &Quadruped {
        &self.sim
    }

    /// Steps per episode.
    pub fn episode_steps(&self) -> usize {
        self.episode_steps
    }

    /// Starts a trial from the limbs' reset pose.
    pub fn reset(&mut self, seed: u64) -> Result<[f64; QUAD_OBS_DIM], CoreError> {
        let pose = [self.sim.limb_params().reset; 4];
        let state = self.sim.reset(seed, pose)?;
        self.trail = vec![[state.eta[0], state.eta[1], state.eta[2]]];
        self.force = [0.0; 2];
        self.setpoints = pose;
        self.cost.reset();
        self.steps = 0;
        self.running = true;
        let joints = [pose[0], pose[1], pose[2], pose[3]];
        self.obs = compose(&state.eta, &state.nu, &joints, &[JointPair::default(); 4]);
        Ok(self.obs)
    }

    /// One control step; `action` has [`ActionMode::dim`] values (checked by the caller).
    pub fn step(&mut self, action: &[f64]) -> Result<QuadStepOut, CoreError> {
        if !self.running {
            return Err(CoreError::NotRunning);
        }
        if action.len() != self.mode.dim() || !action.iter().all(|a| a.is_finite()) {
            return Err(CoreError::BadInput(format!(
                "action must be {} finite values, got {action:?}",
                self.mode.dim()
            )));
        }
        let lp = self.sim.limb_params();
        let (max, limits) = (lp.action.max_step, lp.limits);
        let per_limb: [[f64; 2]; 4] = match self.mode {
            ActionMode::Pairs => {
                let (a, b) = ([action[0], action[1]], [action[2], action[3]]);
                [a, b, b, a]
            }
            ActionMode::Limbs => [0, 1, 2, 3].map(|i| [action[2 * i], action[2 * i + 1]]),
        };
        for (sp, a) in self.setpoints.iter_mut().zip(per_limb) {
            let (h, k) = (a[0].clamp(-1.0, 1.0), a[1].clamp(-1.0, 1.0));
            *sp = limits.clamp(JointPair::new(sp.hip + h * max, sp.knee + k * max));
        }
        let x0 = self.obs[0];
        match self.sim.step(self.setpoints) {
            Ok(s) => {
                self.steps += 1;
                self.trail.push([s.state.eta[0], s.state.eta[1], s.state.eta[2]]);
                self.force = [s.propulsor.fx, s.propulsor.fz];
                // P1's set-points carry the gait's cycle (every limb plays the same stroke).
                let costs =
                    [self.cost.push(s.propulsor.fz, self.setpoints[0]), s.pitch_excursion(), s.surface_contact()];
                let angles = s.joints.map(|j| j.angle);
                let rates = s.joints.map(|j| j.velocity);
                self.obs = compose(&s.state.eta, &s.state.nu, &angles, &rates);
                let truncated = self.steps >= self.episode_steps;
                self.running = !truncated;
                Ok(QuadStepOut {
                    obs: self.obs,
                    reward: s.state.eta[0] - x0,
                    cost: costs[self.chosen],
                    costs,
                    terminated: false,
                    truncated,
                    propulsor: s.propulsor.to_array(),
                    motor_torque: std::array::from_fn(|k| s.efforts[k / 2].torque.to_array()[k % 2]),
                    motor_power: std::array::from_fn(|k| s.efforts[k / 2].power.to_array()[k % 2]),
                    wall_contact: s.wall_contact,
                    cycle_steps: self.cost.period_steps(),
                    cycle_detected: self.cost.detected(),
                    error: None,
                })
            }
            Err(e @ QuadError::NonFinite { .. }) => {
                self.running = false;
                Ok(QuadStepOut {
                    obs: self.obs,
                    reward: 0.0,
                    cost: 0.0,
                    costs: [0.0; 3],
                    terminated: true,
                    truncated: false,
                    propulsor: [0.0; 6],
                    motor_torque: [0.0; 8],
                    motor_power: [0.0; 8],
                    wall_contact: false,
                    cycle_steps: self.cost.period_steps(),
                    cycle_detected: self.cost.detected(),
                    error: Some(e.to_string()),
                })
            }
            Err(e) => Err(e.into()),
        }
    }
}

fn compose(eta: &[f64; 6], nu: &[f64; 6], angles: &[JointPair; 4], rates: &[JointPair; 4]) -> [f64; QUAD_OBS_DIM] {
    let mut o = [0.0; QUAD_OBS_DIM];
    o[..6].copy_from_slice(eta);
    o[6..12].copy_from_slice(nu);
    for i in 0..4 {
        o[12 + 2 * i] = angles[i].hip;
        o[13 + 2 * i] = angles[i].knee;
        o[20 + 2 * i] = rates[i].hip;
        o[21 + 2 * i] = rates[i].knee;
    }
    o
}

/// Bounds of the observation: the tank's walls for the position (x ∈ [0, length],
/// y ∈ ±width/2, z ∈ [−depth, 0]; the walls keep the body inside), `±inf` for attitude and
/// velocities (no hard bound), the joint bounds of the towing tank for the limbs.
pub fn quad_observation_bounds(limb: &TowingTankParams, body: &QuadrupedParams) -> ([f64; 28], [f64; 28]) {
    let inf = f64::INFINITY;
    let (tlo, thi) = crate::tank::observation_bounds(limb);
    let t = &body.tank;
    let mut lo = [-inf; 28];
    let mut hi = [inf; 28];
    lo[..3].copy_from_slice(&[0.0, -0.5 * t.width, -t.depth]);
    hi[..3].copy_from_slice(&[t.length, 0.5 * t.width, 0.0]);
    for i in 0..4 {
        lo[12 + 2 * i] = tlo[0];
        lo[13 + 2 * i] = tlo[1];
        hi[12 + 2 * i] = thi[0];
        hi[13 + 2 * i] = thi[1];
        lo[20 + 2 * i] = tlo[2];
        lo[21 + 2 * i] = tlo[3];
        hi[20 + 2 * i] = thi[2];
        hi[21 + 2 * i] = thi[3];
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calls_out_of_order_and_bad_actions_are_told_apart_by_type() {
        let limb = TowingTankParams::default();
        let mut q =
            QuadCore::new(&limb, QuadrupedParams::default(), ActionMode::Pairs, OnlineCycleConfig::default()).unwrap();
        let e = q.step(&[0.0; 4]).unwrap_err();
        assert!(matches!(e, CoreError::NotRunning) && e.is_out_of_order(), "{e}");
        q.reset(1).unwrap();
        let e = q.step(&[f64::NAN, 0.0, 0.0, 0.0]).unwrap_err();
        assert!(matches!(e, CoreError::BadInput(_)) && !e.is_out_of_order(), "{e}");
        assert!(q.step(&[0.0; 3]).is_err(), "three values for the pairs mode");
    }

    /// Largest |P1 hip − P4 hip| over a trial of the pairs action mode.
    fn diagonal_hip_gap(limb: &TowingTankParams) -> f64 {
        let body = QuadrupedParams::default();
        let (lo, hi) = quad_observation_bounds(limb, &body);
        let mut q = QuadCore::new(limb, body, ActionMode::Pairs, OnlineCycleConfig::default()).unwrap();
        assert_eq!(q.episode_steps(), 120);
        q.reset(5).unwrap();
        let mut gap: f64 = 0.0;
        for t in 0..120 {
            let ph = t as f64 * 0.6;
            let s = q.step(&[ph.sin(), ph.cos(), -ph.sin(), -ph.cos()]).unwrap();
            assert_eq!(s.truncated, t == 119);
            assert!(s.obs.iter().zip(lo.iter().zip(&hi)).all(|(v, (l, h))| l <= v && v <= h));
            gap = gap.max((s.obs[12] - s.obs[18]).abs());
        }
        assert!(q.step(&[0.0; 4]).is_err());
        gap
    }

    /// The posture costs against the observation (η's pitch is observation 4) and against hand
    /// placed bodies: at the mid-depth start the hull is 0.456 m under; with the CB 0.02 m
    /// under the surface its top (0.044 m above the CB) is out. The chosen signal is the cost.
    #[test]
    fn posture_costs_and_the_chosen_cost() {
        let limb = TowingTankParams::default();
        let new = || QuadCore::new(&limb, QuadrupedParams::default(), ActionMode::Pairs, OnlineCycleConfig::default());
        assert_eq!(new().unwrap().cost_name(), "lift");
        let mut q = new().unwrap().with_cost("pitch_excursion").unwrap();
        assert_eq!(q.cost_name(), "pitch_excursion");
        let mut lift = new().unwrap();
        q.reset(2).unwrap();
        lift.reset(2).unwrap();
        for t in 0..40 {
            let ph = t as f64 * 0.6;
            let a = [ph.sin(), ph.cos(), -ph.sin(), -ph.cos()];
            let (s, l) = (q.step(&a).unwrap(), lift.step(&a).unwrap());
            assert_eq!(s.costs, l.costs, "step {t}: the choice changed the dynamics");
            assert_eq!((s.cost, l.cost), (s.costs[1], l.costs[0]));
            assert_eq!(s.costs[1], s.obs[4].abs());
            assert_eq!(s.costs[2], 0.0, "step {t}: deep under the surface");
        }
        let mut near = q.sim.state();
        near.eta[2] = -0.02;
        q.sim.set_state(near);
        let s = q.step(&[0.0; 4]).unwrap();
        assert_eq!(s.costs[2], 1.0, "{:?}", &s.obs[..6]);
        let e = new().unwrap().with_cost("roll").unwrap_err().to_string();
        assert!(e.contains("\"roll\"") && e.contains("lift, pitch_excursion, surface_contact"), "{e}");
    }

    #[test]
    fn pairs_move_diagonals_alike_and_the_episode_is_the_trial() {
        // The kinematic follower ignores the load: P1 and P4 get the same set-points and move alike.
        let mut limb = TowingTankParams::default();
        limb.servo.model = safeswim_sim::servo::ServoModel::Kinematic;
        assert!(diagonal_hip_gap(&limb) < 1e-9);
        // Loaded motors: the front and rear webs see different flows, so the hips differ, by at
        // most the position error of a few N·m of load difference (Q/(k_u τ_s) ≈ 0.05 rad/N·m).
        let gap = diagonal_hip_gap(&TowingTankParams::default());
        assert!(gap > 1e-6 && gap < 0.15, "{gap}");
    }
}
