//! # safeswim-core
//!
//! The shared vocabulary of safeswim. Every other crate speaks these types; this crate depends
//! on no other crate of ours and on no ML framework.
//!
//! - [`Wrench`]: six-axis force/torque; [`JointPair`], [`JointState`], [`JointLimits`].
//! - [`Env`]: the constrained MDP of the single limb, implemented by the simulator (`sim`) and by
//!   real hardware (`rig`), consumed by the learner (`learn`).
//! - Signal processing on the force channels: the [`chain`] (tare, rotation, [`kalman`]
//!   filtering at the sensor rate, [`decimate`] to the control rate) that both the simulator
//!   and the rig run, [`spectrum`] (paddling frequency and cycle
//!   length `H` by DFT) and the half-cycle lift [`cost`] `c_t = |Fz_t + Fz(t − P/2)|`.
//!   [`online_cycle`] estimates `H` and that cost causally, step by step, for per-step interfaces.
//! - Gaits: the paper's [`gait::SinusoidalGait`], the parameter space of its brute-force search
//!   and Latin Hypercube Sampling ([`lhs`]); the [`demo`] file format that carries BF
//!   demonstrations to imitation learning; [`primitive`]: one recorded gait cycle and its
//!   diagonal replay on the quadruped.
//! - [`stats`]: IQM, stratified bootstrap intervals and verdicts for claims between methods over seeds.
//! - [`overrides`]: dotted-key `KEY=VALUE` overrides on any configuration (CLI `--set`, Python `params`).
//! - [`plant::Plant`]: the physical system behind emulated rig devices.
//! - [`io::write_atomic`]: every file safeswim writes goes through temp + rename.
//!
//! ```
//! use safeswim_core::{cost, Wrench};
//! // A lift signal that cancels perfectly across half a cycle costs nothing.
//! let h = 20;
//! let fz: Vec<f64> = (0..200).map(|t| (2.0 * std::f64::consts::PI * t as f64 / h as f64).sin()).collect();
//! let c = cost::half_cycle_costs(&fz, h as f64, cost::HalfCycleLag::Interpolated);
//! assert!(c[h..].iter().all(|&x| x < 1e-9));
//! let w = Wrench { fx: 0.2, ..Wrench::ZERO };
//! assert_eq!(w.to_array()[0], 0.2);
//! ```
#![deny(missing_docs)]

pub mod chain;
pub mod cost;
pub mod cycle;
pub mod decimate;
pub mod demo;
pub mod env;
pub mod gait;
pub mod io;
pub mod joint;
pub mod kalman;
pub mod lhs;
pub mod online_cycle;
pub mod overrides;
pub mod perturb;
pub mod plant;
pub mod primitive;
pub mod randomize;
pub mod spectrum;
pub mod stats;
pub mod toml_text;
pub mod wrench;

pub use env::{
    Action, EffortSum, Env, EnvError, EnvSpec, JointEffort, Observation, Step, ACT_DIM, OBS_CHANNELS, OBS_DIM,
};
pub use joint::{Interval, JointCommand, JointLimits, JointPair, JointState};
pub use wrench::{Wrench, WRENCH_CHANNELS};
