//! The PPO family: losses and the per-episode update.

pub mod loss;
pub mod update;

pub use loss::{approx_kl, clip_fraction, cycle_surrogate, sign, step_surrogate, upper_bounds};
pub use update::{
    plan_segments, ppo_update, segment_gradients, EpisodeBatch, Optimizers, SegmentLosses, StatsTally, UpdateSettings,
    UpdateStats,
};
