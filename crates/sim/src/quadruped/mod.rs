//! The free-swimming quadruped of the paper: a 6-DoF rigid body in Fossen's form carrying four
//! copies of the towing tank's limb, in a 4.0 m × 1.5 m tank with walls.
//!
//! - [`Quadruped`]: the simulator (reset, control step, true state and loads), see [`simulator`];
//!   each [`QuadStep`] also gives the per-step posture costs [`QuadStep::pitch_excursion`]
//!   (|pitch|, rad) and [`QuadStep::surface_contact`] (1 while the hull breaches the surface);
//! - [`QuadrupedParams`]: body, added mass, damping, hull corrections, hip placement, tank,
//!   disturbances, loaded from `params/quadruped.toml` ([`params`]); the limbs use
//!   [`crate::TowingTankParams`];
//! - [`body`]: M_RB + M_A, C(ν), D(ν), g and the RK4 step (quaternion attitude), and the hull
//!   corrections: the viscous reduction κ of the Munk moment, forward-speed lift damping in
//!   pitch and yaw, the stern tether's drag, and the buoyancy lost while the envelope breaches
//!   the surface; [`estimates`]: where the body's default added mass, inertia, damping and lift
//!   damping come from; [`limbs`]: placement, flow and net wrench of the four limbs; [`tank`]:
//!   walls and floor as inelastic contacts, the surface only as a last resort; [`current`]: the
//!   tank's water moving in time and with position, which body and limbs feel relative to it;
//!   [`math`]: the 3-, 6-vector, matrix and quaternion kit they share.
//!
//! ```
//! use safeswim_core::JointPair;
//! use safeswim_sim::{Quadruped, QuadrupedParams, TowingTankParams};
//! let limb = TowingTankParams::default();
//! let mut quad = Quadruped::new(&limb, QuadrupedParams::default()).unwrap();
//! let pose = [limb.reset; 4];
//! let start = quad.reset(3, pose).unwrap();
//! let step = quad.step([JointPair::new(1.7, 3.0); 4]).unwrap();
//! assert!((step.time - 0.05).abs() < 1e-12);
//! assert!(step.state.eta[0] > 0.0 && start.eta[0] > 0.0);
//! ```

pub mod body;
pub mod current;
pub mod estimates;
pub mod limbs;
pub mod math;
pub mod params;
pub mod simulator;
pub mod tank;
#[cfg(test)]
mod trials;

pub use current::{TankCurrent, TankCurrentParams};
pub use limbs::{LimbLoad, LIMB_NAMES};
pub use params::QuadrupedParams;
pub use simulator::{QuadError, QuadState, QuadStep, Quadruped};
