//! The safeswim experiment pipeline as a library.
//!
//! `safeswim-lab` sits between the engines (`safeswim-sim`, `safeswim-learn`, `safeswim-rig`)
//! and the front ends (the `safeswim` binary and the Python package). It owns what an
//! experiment leaves on disk and how it gets there. It prints nothing: stages return what they
//! found, report progress through [`progress::Progress`] and fail with a [`error::LabError`].
//!
//! - **On disk:** [`run_dir`] (a training run's directory and its done marker),
//!   [`progress_csv`], [`tensorboard`], [`plot`], [`report`], [`output`].
//! - **Inputs:** [`inputs`] (parameter files, gaits), [`learning`] (configs, demonstrations,
//!   the env), [`rig_env`] (the simulator or the rig behind one env), [`method`].
//! - **Stages**, each a plain options struct and a function: [`bf_search`], [`imitate`],
//!   [`train`], [`eval`], [`record_gait`], [`swim`], [`sim`], [`animate`], [`pid_plant`],
//!   [`calibrate`], [`robustness`], [`rig`].
//! - **Experiments over stages:** [`reproduce`] (the paper's protocol and its report) and
//!   [`sweep`] (manifests on the local, Slurm and Ray backends).

pub mod error;
pub mod progress;

pub mod inputs;
pub mod learning;
pub mod method;
pub mod output;
pub mod plot;
pub mod progress_csv;
pub mod report;
pub mod rig_env;
pub mod run_dir;
pub mod tensorboard;

pub mod animate;
pub mod bf_search;
pub mod bounds;
pub mod calibrate;
pub mod eval;
pub mod imitate;
pub mod pid_plant;
pub mod record_gait;
pub mod rig;
pub mod robustness;
pub mod sim;
pub mod swim;
pub mod train;

pub mod reproduce;
pub mod sweep;
