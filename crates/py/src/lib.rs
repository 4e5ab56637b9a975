//! # safeswim-py
//!
//! Python bindings of safeswim's simulators. The Rust side here is the environments' per-step
//! logic, independent of Python, so it is tested and benchmarked with plain `cargo`:
//!
//! - [`tank::TankCore`]: the towing tank ([`safeswim_sim::TowingTank`]) with the online
//!   half-cycle cost of [`safeswim_core::online_cycle`], and the observation's bounds;
//! - [`batch::TankBatch`]: `n` of them stepped in one call, with next-step autoreset;
//! - [`quad::QuadCore`]: the free-swimming quadruped as a CMDP (actions per limb or per diagonal
//!   pair, reward = forward progress, cost on the net lift);
//! - [`lab::TrainedPolicy`] and [`lab::run_session`]: a trained run's policy stepped one
//!   control step at a time, and training runs on [`safeswim_lab`], the library the `safeswim`
//!   binary drives (`safeswim.train`, `safeswim.evaluate`, `safeswim.Policy`);
//! - parameters from a TOML text plus dotted-key overrides, through `core`'s
//!   [`safeswim_core::overrides`] (the engine behind the CLI's `--set`).
//!
//! With the `extension-module` feature (set by maturin, see `pyproject.toml`) the crate also
//! builds the `safeswim._native` module that the Python package `safeswim` wraps into
//! Gymnasium environments.
//!
//! ```
//! use safeswim_py::tank::{TankConfig, TankCore};
//! let mut env = TankCore::new(TankConfig::new(safeswim_sim::TowingTankParams::default())).unwrap();
//! env.reset(1).unwrap();
//! let s = env.step([0.5, 0.0]).unwrap();
//! assert!(s.cost >= 0.0 && !s.truncated);
//! ```
#![deny(missing_docs)]

pub mod batch;
pub mod error;
pub mod lab;
pub mod quad;
pub mod tank;

#[cfg(feature = "extension-module")]
mod bindings;
#[cfg(feature = "extension-module")]
mod lab_bindings;
