//! The training loop ([`Trainer`]) and its checkpoints.

mod persist;
mod run;

pub use run::{episode_env_seed, periodic_eval_env_seed, Initialization, Trainer};
