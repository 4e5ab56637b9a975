//! The physical system behind a rig's devices, as the device emulators see it.
//!
//! A real rig's servos and sensor sit on a real limb in real water. The emulators in
//! `safeswim_rig::emulator` serve the same wire protocols over real transports and ask a
//! [`Plant`] what the servos and the sensor would report; `safeswim_sim::TankPlant` is the
//! towing-tank simulator behind this trait. Keeping the trait here lets the rig crate drive a
//! simulator without depending on one.

use crate::{JointPair, JointState, Wrench};

/// What emulated servos move and an emulated force/torque sensor measures.
pub trait Plant: Send {
    /// Advances one sensor period with the servo goals `goal` (joint coordinates, rad); returns
    /// the joints afterwards and the sensor's reading (sensor frame, N and N·m, with the
    /// carriage running).
    fn advance(&mut self, goal: JointPair) -> (JointState, Wrench);
    /// What the sensor would read now with the limb still and the carriage stopped: the load a
    /// software bias, taken at that moment on the rig, removes.
    fn still_reading(&mut self) -> Wrench;
    /// The joints now.
    fn joints(&self) -> JointState;
}
