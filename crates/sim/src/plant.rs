//! The towing-tank simulator as the rig emulators' [`Plant`].

use crate::{ParamsError, TowingTank, TowingTankParams};
use safeswim_core::plant::Plant;
use safeswim_core::{Action, Env, EnvError, JointPair, JointState, Wrench};

/// The simulator run at 1 kHz, one env step per emulated sensor sample, with the servos' goal
/// as its set-point: the unit action is made wide enough that the set-point jumps to the goal,
/// and the servo model then limits how fast the joints follow, as a real servo's profile does.
/// Its readings are carriage-frame samples already relative to the still limb in still water,
/// so the still reading is zero and an emulator config mounts the sensor in the carriage frame.
#[derive(Debug)]
pub struct TankPlant {
    env: TowingTank,
    setpoint: JointPair,
    joints: JointState,
    max_step: f64,
}

/// Why a plant could not be built.
#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    /// The parameters were refused.
    #[error(transparent)]
    Params(#[from] ParamsError),
    /// The simulator failed at reset.
    #[error("plant reset: {0}")]
    Reset(#[from] EnvError),
}

impl TankPlant {
    /// A plant from simulator parameters; their rates are replaced by 1 kHz throughout and the
    /// episode made unbounded.
    pub fn new(params: &TowingTankParams, seed: u64) -> Result<Self, PlantError> {
        let mut p = params.clone();
        p.timing.control_rate_hz = 1000;
        p.timing.physics_rate_hz = 1000;
        p.timing.sensor_rate_hz = 1000;
        p.timing.episode_steps = usize::MAX / 4;
        p.action.max_step = 10.0;
        p.servo.ramp_setpoints = false;
        let max_step = p.action.max_step;
        let mut env = TowingTank::new(p)?;
        let obs = env.reset(seed)?;
        Ok(TankPlant { setpoint: obs.joints.angle, joints: obs.joints, env, max_step })
    }
}

impl Plant for TankPlant {
    fn advance(&mut self, goal: JointPair) -> (JointState, Wrench) {
        let a = Action::new(
            (goal.hip - self.setpoint.hip) / self.max_step,
            (goal.knee - self.setpoint.knee) / self.max_step,
        );
        match self.env.step(a) {
            Ok(s) => {
                self.setpoint = s.command;
                self.joints = s.observation.joints;
                (self.joints, s.raw)
            }
            // A failed step reads as an invalid sample, which the emulated sensor flags.
            Err(_) => (self.joints, Wrench::from_array([f64::NAN; 6])),
        }
    }

    fn still_reading(&mut self) -> Wrench {
        Wrench::ZERO
    }

    fn joints(&self) -> JointState {
        self.joints
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_joints_move_to_a_held_goal_and_stop_there() {
        let mut plant = TankPlant::new(&TowingTankParams::default(), 1).unwrap();
        let start = plant.joints().angle;
        let goal = JointPair::new(start.hip + 0.2, start.knee - 0.1);
        for _ in 0..3000 {
            plant.advance(goal);
        }
        let end = plant.joints();
        assert!((end.angle.hip - goal.hip).abs() < 1e-2, "{end:?} vs {goal:?}");
        assert!((end.angle.knee - goal.knee).abs() < 1e-2, "{end:?} vs {goal:?}");
        assert!(end.velocity.hip.abs() < 1e-2 && end.velocity.knee.abs() < 1e-2, "{end:?}");
    }
}
