//! The policy and critics without an autodiff engine: hand-written forward and backward passes
//! ([`network`]), the losses differentiated by hand ([`loss`]), the PPO update loop on flat
//! parameter vectors ([`update`], which also runs imitation's behaviour cloning and critic
//! pre-fit) and incremental control-step inference ([`step`]), on the `gemm` kernels
//! ([`kernels`]).
//!
//! burn's autodiff path ([`crate::ppo::ppo_update`], and [`crate::imitation`]'s) stays the
//! reference: the exactness tests compare this engine's losses and gradients with it on the
//! same weights and batch, and `update_engine = "burn"` selects it for both. Why a hand-written pass at all, and what it costs to
//! keep, is in `docs/decisions.md` ("The native update engine").

pub mod kernels;
pub mod level;
pub mod loss;
pub mod network;
pub mod step;
pub mod update;

pub use level::{available_levels, level, set_level, Level};
pub use network::NativeNet;
pub use step::StepState;
pub use update::{select_engine, EpisodePass, NativeEngine};
