//! # safeswim-learn
//!
//! The learning stack of safeswim: the Transformer policy and critics, the PPO family with the
//! PID Lagrangian (ACPPO-PID and every baseline and ablation of the paper as a preset),
//! imitation learning, training and evaluation loops, and crash-safe checkpoints. It sees the
//! world only through [`safeswim_core::Env`]; the simulator and a real rig are interchangeable.
//!
//! Main types:
//!
//! - [`config::PpoConfig`]: every hyperparameter, TOML-serialisable, documented defaults;
//!   [`preset::Preset`] sets its four knobs (cost handling, step clip, cycle loss, IL init).
//! - [`nets::PolicyNet`] and [`nets::Critic`]: RoPE Transformer encoders over the last `W`
//!   observations with per-layer causal bands, so one pass over an episode chunk equals
//!   single-window inference ([`nets::mask`]); grouped as [`agent::Agent`].
//! - [`imitation::imitate`]: behaviour cloning on a [`safeswim_core::demo::DemonstrationSet`],
//!   giving the [`model::ModelSnapshot`] the IL-initialised presets start from.
//! - [`trainer::Trainer`]: rollout → cost from `Fz` → PID λ → GAE → PPO update, one
//!   [`log::EpisodeLog`] per episode, [`trainer::Trainer::save_checkpoint`] /
//!   [`trainer::Trainer::resume`] bit for bit.
//! - [`eval::evaluate`]: mean-action rollouts; [`runner::PolicyRunner`]: per-step inference.
//! - Building blocks: [`rollout`] (buffer, cycle and cost, GAE, `A^λ`), [`pid`], [`ppo`]
//!   (step and cycle surrogates, the update), [`optim`] (Adam with checkpointable state,
//!   global-norm clipping), [`normalize`], [`checkpoint`].
//!
//! The networks are burn modules on its pure-Rust `flex` CPU backend ([`agent::inference_device`],
//! [`agent::training_device`]); the control steps, the PPO update and imitation run on the
//! hand-written [`native`] engine over the same weights (burn's autodiff stays the reference,
//! `update_engine = "burn"`). Every random draw comes from a seeded ChaCha stream, and the
//! native engine gives the same bits at every vector width: same seed and config, same numbers.
//!
//! ```
//! use safeswim_core::{Env, EnvError, EnvSpec, Interval, JointLimits, JointPair, Observation, Step, Wrench};
//! use safeswim_learn::config::PpoConfig;
//! use safeswim_learn::net_config::NetworkConfig;
//! use safeswim_learn::preset::Preset;
//! use safeswim_learn::trainer::{Initialization, Trainer};
//!
//! /// A joint that integrates its action and feels a lift proportional to its angle.
//! struct Joint { angle: f64, t: usize }
//! impl Env for Joint {
//!     fn spec(&self) -> EnvSpec {
//!         let lim = Interval::new(-1.0, 1.0);
//!         EnvSpec { control_rate_hz: 20.0, episode_steps: 40, max_step: 0.1,
//!                   limits: JointLimits { hip: lim, knee: lim }, phase_clock_hz: 0.5 }
//!     }
//!     fn reset(&mut self, _seed: u64) -> Result<Observation, EnvError> {
//!         (self.angle, self.t) = (0.0, 0);
//!         Ok(Observation::default())
//!     }
//!     fn step(&mut self, a: JointPair) -> Result<Step, EnvError> {
//!         self.angle = (self.angle + 0.1 * a.hip).clamp(-1.0, 1.0);
//!         self.t += 1;
//!         let w = Wrench { fx: -self.angle.abs(), fz: self.angle, ..Wrench::ZERO };
//!         let mut o = Observation::default();
//!         o.joints.angle.hip = self.angle;
//!         o.wrench = w;
//!         Ok(Step { observation: o, reward: w.fx, filtered: w, raw: w, truth: None,
//!                   command: JointPair::new(self.angle, 0.0), effort: None, terminated: false,
//!                   truncated: self.t == 40 })
//!     }
//! }
//!
//! let mut cfg = Preset::AcppoPidNoIl.apply(PpoConfig::default());
//! cfg.episodes = 2;
//! cfg.epochs = 1;
//! cfg.network = NetworkConfig { window: 8, d_model: 16, n_heads: 2, d_ff: 32, head_hidden: 16,
//!                               max_seq_len: 64, ..NetworkConfig::default() };
//! let mut trainer = Trainer::new(cfg, Initialization::Scratch).unwrap();
//! let mut logs = Vec::new();
//! trainer.train(&mut Joint { angle: 0.0, t: 0 }, None, |log| logs.push(log.clone())).unwrap();
//! assert_eq!(logs.len(), 2);
//! assert!(logs.iter().all(|l| l.ep_len == 40 && l.ep_ret <= 0.0));
//! ```
#![deny(missing_docs)]

pub mod agent;
pub mod checkpoint;
pub mod config;
pub mod constraint;
pub mod error;
pub mod eval;
pub mod imitation;
pub mod log;
pub mod model;
pub mod native;
pub mod net_config;
pub mod nets;
pub mod normalize;
pub mod optim;
pub mod pid;
pub mod pid_design;
pub mod ppo;
pub mod preset;
pub mod rng;
pub mod rollout;
pub mod runner;
pub mod trainer;

pub use config::PpoConfig;
pub use error::{LearnError, Result};
pub use eval::{evaluate, EvalReport};
pub use imitation::{imitate, ImitationReport};
pub use log::EpisodeLog;
pub use model::ModelSnapshot;
pub use preset::Preset;
pub use trainer::{Initialization, Trainer};
