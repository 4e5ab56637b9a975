//! The safeswim experiment pipeline as a library.
//!
//! `safeswim-lab` sits between the engines (`safeswim-sim`, `safeswim-learn`, `safeswim-rig`)
//! and the front ends (the `safeswim` binary and the Python package). It owns what an
//! experiment leaves on disk and how it gets there: run directories with their logs and
//! checkpoints, the pipeline's stages, the reproduction of the paper with its report,
//! robustness sweeps, experiment sweeps on Slurm and Ray, and calibration reports.

pub mod cmd;
pub mod error;
pub mod inputs;
pub mod method;
pub mod output;
pub mod plot;
pub mod progress;
pub mod progress_csv;
pub mod report;
pub mod rig_env;
pub mod run_dir;
pub mod tensorboard;
