//! # safeswim-sim
//!
//! A fast reduced-order simulator of the paper's two rigs: the towing tank, a two-joint limb (hip
//! and knee servos, knee driven through a four-bar) carrying a webbed paddle on a carriage towed
//! at 0.15 m/s, with a six-axis force/torque sensor between shank and web; and the free-swimming
//! quadruped that carries four such limbs.
//!
//! - [`TowingTank`]: the environment, implementing [`safeswim_core::Env`]; one control step
//!   runs servos → kinematics → paddle forces → sensor → signal chain (see [`towing_tank`]).
//! - [`TowingTankParams`]: every parameter, loaded from a versioned TOML file whose embedded
//!   default documents each value's unit and source.
//! - Physical terms, each named and switchable: [`fourbar`] (knee linkage, Freudenstein),
//!   [`servo`] (bandwidth, rate and acceleration limits), [`hydro`] (force coefficients,
//!   Wagner lag, added mass), [`paddle`] (blade-element strips and web folding), [`sensor`]
//!   (frame, web inertia and buoyancy, noise, drift); the force chain from tare to decimation is
//!   `core`'s [`safeswim_core::chain`], the one the rig runs.
//! - [`Quadruped`]: the free-swimming robot, a 6-DoF rigid body in Fossen's form (rigid-body and
//!   added mass, Coriolis, linear + quadratic damping, CG below CB) with four limbs P1..P4 in a
//!   walled tank; [`QuadrupedParams`] its body and tank parameters (see [`quadruped`]).
//! - [`flow`]: flow disturbances (Gauss–Markov current, tow speed fluctuation, Dryden
//!   turbulence, cylinder wake), each exactly discretised and seeded.
//! - [`calibrate`]: fitting the uncertain coefficients to recorded rig episodes (linear least
//!   squares, CMA-ES, Gauss–Newton polish), with held-out validation and bootstrap intervals.
//! - [`rollout`]: playing a sinusoidal gait through the env and its metrics (mean thrust, lift,
//!   lift variance, half-cycle cost), as the brute-force search needs.
//!
//! ```
//! use safeswim_core::Env;
//! use safeswim_sim::{TowingTank, TowingTankParams};
//! let mut env = TowingTank::new(TowingTankParams::default()).unwrap();
//! let obs = env.reset(7).unwrap();
//! let step = env.step(safeswim_core::Action::new(0.5, 0.0)).unwrap();
//! assert!(step.observation.joints.angle.hip > obs.joints.angle.hip);
//! ```
#![deny(missing_docs)]

pub mod calibrate;
pub mod flow;
pub mod fourbar;
pub mod hydro;
pub mod kinematics;
pub mod limb_servos;
pub mod noise;
pub mod paddle;
pub mod params;
pub mod plant;
pub mod quadruped;
pub mod render;
pub mod rollout;
pub mod sensor;
pub mod servo;
pub mod towing_tank;

pub use params::{ParamsError, TowingTankParams};
pub use plant::{PlantError, QuadPlant, TankPlant};
pub use quadruped::{QuadError, QuadState, QuadStep, Quadruped, QuadrupedParams};
pub use rollout::{evaluate_gait, play_gait, run_gait, EffortSummary, GaitMetrics, GaitRecord};
pub use towing_tank::TowingTank;
