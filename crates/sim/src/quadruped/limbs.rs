//! The four limbs on the body: placement, the flow each one sees, and how their loads add up.
//!
//! Each limb is the towing tank's limb (two servos, knee four-bar, blade-element web with
//! folding, Wagner lag and added mass) in a plane parallel to the body's x-z plane through its
//! hip at `r_i = (±L_x, ±L_y, h)` from the CB:
//!
//! | limb | name        | r_i              | diagonal pair |
//! |------|-------------|------------------|---------------|
//! | P1   | front-left  | (+L_x, +L_y, h)  | {P1, P4}      |
//! | P2   | front-right | (+L_x, −L_y, h)  | {P2, P3}      |
//! | P3   | rear-left   | (−L_x, +L_y, h)  | {P2, P3}      |
//! | P4   | rear-right  | (−L_x, −L_y, h)  | {P1, P4}      |
//!
//! **Flow.** The limb's mount moves through the water with the hip's velocity `ν₁ + ω × r_i`
//! less the water's own velocity there (`Rᵀ V_c` at the hip, [`super::current`]; zero in still
//! water); its x and z components are the limb's [`LimbFlow::base`] and the body's pitch rate q
//! its [`LimbFlow::pitch_rate`]. The water's sway component runs out of the limb plane. Roll and yaw rates move the limb plane only
//! out of itself (ω × p has no in-plane part for p in the plane), and out-of-plane flow runs
//! along the web's span, which the planar strip model does not load.
//!
//! **Load.** A limb's in-plane force `F = (F_x, 0, F_z)` and moment `τ = (0, M_y, 0)` about its
//! hip act on the body as the wrench `(F, r_i × F + τ)` about the CB. The net propulsor wrench is
//! the sum over the limbs ([`net_wrench`]). For a diagonally symmetric gait (P1 ≡ P4, P2 ≡ P3)
//! this reduces to the paper's `F_total = 2(F₁ + F₂)`, `M_X = 2(τ₁ₓ + τ₂ₓ) − h f_Y`,
//! `M_Y = 2(τ₁ᵧ + τ₂ᵧ) + h f_X`, `M_Z = 2(τ₁z + τ₂z)`: the L_x and L_y lever arms cancel between
//! the two limbs of a pair (a test checks it).

use super::math::{cross, Vec3, Vec6};
use super::params::HipPlacement;
use crate::kinematics::LimbPose;
use crate::limb_servos::LimbServos;
use crate::paddle::{LimbFlow, Paddle, PaddleLoad};
use crate::params::TowingTankParams;
use safeswim_core::{EffortSum, JointPair, JointState, Wrench};

/// Names of the limbs in index order.
pub const LIMB_NAMES: [&str; 4] = ["P1 front-left", "P2 front-right", "P3 rear-left", "P4 rear-right"];

/// Signs of (x, y) of each hip, in [`LIMB_NAMES`] order.
pub const HIP_SIGNS: [[f64; 2]; 4] = [[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]];

/// Hip positions relative to the CB, body frame (m), in [`LIMB_NAMES`] order.
pub fn hip_positions(h: &HipPlacement) -> [Vec3; 4] {
    HIP_SIGNS.map(|[sx, sy]| [sx * h.x, sy * h.y, h.z])
}

/// The flow a limb with its hip at `hip` sees when the body moves with ν through water moving
/// with `water` at the hip (body frame; `[0; 3]` in still water).
#[inline]
pub fn limb_flow(hip: Vec3, nu: &Vec6, water: Vec3) -> LimbFlow {
    let w = cross([nu[3], nu[4], nu[5]], hip);
    LimbFlow { base: [nu[0] + w[0] - water[0], nu[2] + w[2] - water[2]], pitch_rate: nu[4] }
}

/// One limb's load on the body: in its own plane about its hip (the web's hydrodynamic load,
/// plus the reaction of the thigh's inertia in the moment), and as a body-frame wrench about
/// the CB.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LimbLoad {
    /// Force in the limb plane (N, (x, z)) and moment about the hip axis (+y, N·m).
    pub at_hip: PaddleLoad,
    /// The same load in the body frame about the CB (N, N·m).
    pub about_cb: Wrench,
}

impl LimbLoad {
    /// The wrench about the CB of a force `force` (N) and moment `moment` about the hip (N·m),
    /// both in the body frame, applied at the hip `hip` (m from the CB).
    #[inline]
    pub fn wrench_about_cb(hip: Vec3, force: Vec3, moment: Vec3) -> Wrench {
        let m = cross(hip, force);
        Wrench {
            fx: force[0],
            fy: force[1],
            fz: force[2],
            mx: m[0] + moment[0],
            my: m[1] + moment[1],
            mz: m[2] + moment[2],
        }
    }

    /// The load of a limb with its hip at `hip` carrying the in-plane `at_hip`.
    #[inline]
    pub fn new(hip: Vec3, at_hip: PaddleLoad) -> Self {
        let about_cb = Self::wrench_about_cb(hip, [at_hip.force[0], 0.0, at_hip.force[1]], [0.0, at_hip.moment, 0.0]);
        LimbLoad { at_hip, about_cb }
    }
}

/// The net propulsor wrench about the CB: the sum of the limbs' wrenches.
#[inline]
pub fn net_wrench(loads: &[LimbLoad; 4]) -> Wrench {
    let mut w = Wrench::ZERO;
    for l in loads {
        w += l.about_cb;
    }
    w
}

/// One limb: its servos, web and hip position.
#[derive(Debug, Clone)]
pub struct Limb {
    servos: LimbServos,
    paddle: Paddle,
    position: Vec3,
    pose: LimbPose,
    /// Reaction moment of the limb's link inertia on the body about the hip axis (N·m).
    inertial_moment: f64,
}

impl Limb {
    /// A limb of `p`'s geometry with its hip at `position` (m from the CB), at `pose` (servo
    /// coordinates) and at rest.
    ///
    /// `p` must have been validated (its servo profiles resolve); otherwise this panics.
    pub fn new(p: &TowingTankParams, position: Vec3, pose: JointPair) -> Self {
        let servos = LimbServos::new(p, pose).expect("validated limb parameters resolve their servos");
        Limb { pose: servos.pose(p).0, servos, paddle: Paddle::new(p), position, inertial_moment: 0.0 }
    }

    /// The hip and knee motors' stall torques (N·m).
    pub fn stall_torque(&self) -> JointPair {
        self.servos.stall_torque()
    }

    /// Puts the servos at rest at `pose` and the web's lags at their steady state in `flow`.
    pub fn reset(&mut self, p: &TowingTankParams, pose: JointPair, flow: &LimbFlow) {
        self.servos.reset(pose);
        self.pose = self.servos.pose(p).0;
        self.paddle.reset(p, &self.pose, flow);
        self.inertial_moment = 0.0;
    }

    /// One physics step: servos towards `target` against the web's last load, then the web's
    /// load in `flow`, with the moment about the hip axis. The servos' torque and power are
    /// added to `effort`.
    #[inline]
    pub fn step(
        &mut self,
        p: &TowingTankParams,
        target: JointPair,
        flow: &LimbFlow,
        dt: f64,
        effort: &mut EffortSum,
    ) -> PaddleLoad {
        let hip_rate = self.servos.hip.velocity;
        self.servos.step(target, dt, effort);
        // The body carries the hip servo's stator: it feels −τ_link, the torque that turns the
        // link, which is the water's moment less the link's own inertia (the rotor's reaction,
        // armature·θ̈/N, is negligible behind a 350:1 gearbox).
        self.inertial_moment = -self.servos.drives()[0].motor.link_inertia * (self.servos.hip.velocity - hip_rate) / dt;
        let ratio;
        (self.pose, ratio) = self.servos.pose(p);
        let load = self.paddle.step(p, &self.pose, flow, dt, [0.0, 0.0]);
        self.servos.carry(&load, [0.0, 0.0], &self.pose, ratio);
        load
    }

    /// Reaction moment of the thigh's link inertia on the body about the hip axis over the
    /// last step (N·m, +y): `−J_link θ̈_H`.
    pub fn inertial_moment(&self) -> f64 {
        self.inertial_moment
    }

    /// Hip position relative to the CB (m).
    pub fn position(&self) -> Vec3 {
        self.position
    }

    /// The current pose (knee angle after the four-bar).
    pub fn pose(&self) -> LimbPose {
        self.pose
    }

    /// Measured servo angles and rates.
    pub fn joint_state(&self) -> JointState {
        self.servos.joint_state()
    }
}

#[cfg(test)]
mod tests {
    //! The net wrench of the sim equals the paper's closed-form sums for diagonally symmetric
    //! loads, both for arbitrary 3-D limb loads and for loads from the real limb model.
    use super::*;
    use crate::quadruped::QuadrupedParams;
    use safeswim_core::gait::SinusoidalGait;

    fn paper_net(h: f64, f1: Vec3, t1: Vec3, f2: Vec3, t2: Vec3) -> Wrench {
        let f = [2.0 * (f1[0] + f2[0]), 2.0 * (f1[1] + f2[1]), 2.0 * (f1[2] + f2[2])];
        Wrench {
            fx: f[0],
            fy: f[1],
            fz: f[2],
            mx: 2.0 * (t1[0] + t2[0]) - h * f[1],
            my: 2.0 * (t1[1] + t2[1]) + h * f[0],
            mz: 2.0 * (t1[2] + t2[2]),
        }
    }

    fn assert_close(a: Wrench, b: Wrench) {
        for (x, y) in a.to_array().iter().zip(b.to_array()) {
            assert!((x - y).abs() <= 1e-12, "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn diagonal_pairs_give_the_papers_net_wrench_for_any_limb_load() {
        let h = QuadrupedParams::default().hips;
        let hips = hip_positions(&h);
        let (f1, t1) = ([0.31, -0.07, 0.42], [0.011, -0.023, 0.005]);
        let (f2, t2) = ([-0.12, 0.05, -0.27], [-0.004, 0.017, -0.009]);
        let w = |i: usize, f: Vec3, t: Vec3| LimbLoad::wrench_about_cb(hips[i], f, t);
        let net = w(0, f1, t1) + w(3, f1, t1) + w(1, f2, t2) + w(2, f2, t2);
        assert_close(net, paper_net(h.z, f1, t1, f2, t2));
    }

    /// Loads of the real limb model, body held still, for a gait on {P1, P4} and the same gait
    /// half a cycle later on {P2, P3}, at every physics step of two cycles.
    #[test]
    fn real_limb_loads_sum_to_the_papers_net_wrench() {
        let p = TowingTankParams::default();
        let h = QuadrupedParams::default().hips;
        let hips = hip_positions(&h);
        let gait =
            SinusoidalGait { amp_hip: 1.0, amp_knee: 0.7, freq_hz: 0.6, phase: 1.2, offset_hip: 2.3, offset_knee: 3.1 };
        let half = 0.5 / gait.freq_hz;
        let still = limb_flow(hips[0], &[0.0; 6], [0.0; 3]);
        let mut a = Limb::new(&p, hips[0], gait.angles(0.0));
        let mut b = Limb::new(&p, hips[1], gait.angles(half));
        a.reset(&p, gait.angles(0.0), &still);
        b.reset(&p, gait.angles(half), &still);
        let dt = 1.0 / p.timing.physics_rate_hz as f64;
        for k in 1..=(2.0 * gait.period() / dt) as usize {
            let t = k as f64 * dt;
            let mut effort = EffortSum::default();
            let la = a.step(&p, gait.angles(t), &still, dt, &mut effort);
            let lb = b.step(&p, gait.angles(t + half), &still, dt, &mut effort);
            let loads = [
                LimbLoad::new(hips[0], la),
                LimbLoad::new(hips[1], lb),
                LimbLoad::new(hips[2], lb),
                LimbLoad::new(hips[3], la),
            ];
            let planar = |l: PaddleLoad| ([l.force[0], 0.0, l.force[1]], [0.0, l.moment, 0.0]);
            let ((f1, t1), (f2, t2)) = (planar(la), planar(lb));
            let net = net_wrench(&loads);
            assert_close(net, paper_net(h.z, f1, t1, f2, t2));
            // Diagonal symmetry: no roll or yaw moment, no side force.
            assert!(net.mx.abs() < 1e-12 && net.mz.abs() < 1e-12 && net.fy == 0.0);
        }
    }

    #[test]
    fn hip_flow_includes_the_rotation_of_the_body() {
        let hip = [0.18, 0.1, -0.03];
        // Pure yaw: ω × r = (0,0,r) × (x,y,z) = (−r y, r x, 0); only the x part is in the limb plane.
        let f = limb_flow(hip, &[0.0, 0.0, 0.0, 0.0, 0.0, 0.5], [0.0; 3]);
        assert_eq!(f.base, [-0.5 * 0.1, 0.0]);
        // Pure pitch: (0,q,0) × (x,y,z) = (q z, 0, −q x), and the pitch rate is passed on.
        let f = limb_flow(hip, &[0.1, 0.0, 0.0, 0.0, 0.2, 0.0], [0.0; 3]);
        assert_eq!(f.base, [0.1 + 0.2 * -0.03, -0.2 * 0.18]);
        assert_eq!(f.pitch_rate, 0.2);
        // A hip moving with the water feels no flow; the water's sway is out of the limb plane.
        let f = limb_flow(hip, &[0.05, 0.0, -0.01, 0.0, 0.0, 0.0], [0.05, 0.3, -0.01]);
        assert_eq!(f.base, [0.0, 0.0]);
    }
}
