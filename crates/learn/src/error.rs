//! Typed errors of the learning stack.
//!
//! Every fallible entry point returns [`LearnError`]. Bad data (a corrupt checkpoint, a
//! demonstration file whose shapes do not match, a config with a nonsensical value) is an error
//! with context, never a panic.

use safeswim_core::EnvError;
use std::path::PathBuf;

/// Why a learning operation failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LearnError {
    /// A configuration value is out of range or inconsistent with another one.
    #[error("invalid config: {field}: {reason}")]
    InvalidConfig {
        /// Dotted name of the offending field (e.g. `ppo.clip_eps`).
        field: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// A TOML config could not be parsed (the error names the file, line and key).
    #[error("malformed config {0}")]
    ConfigToml(safeswim_core::toml_text::TomlError),
    /// A config or checkpoint header could not be serialised.
    #[error("cannot serialise config: {0}")]
    ConfigParse(String),
    /// The environment failed to reset or step.
    #[error("environment error at episode {episode}, step {step}: {source}")]
    Env {
        /// Episode index (0-based) during which it failed.
        episode: u64,
        /// Control step within the episode.
        step: usize,
        /// What the environment reported.
        #[source]
        source: EnvError,
    },
    /// The environment's static description does not fit the learner.
    #[error("environment spec unsupported: {0}")]
    EnvSpec(String),
    /// A checkpoint file is unreadable, truncated, of another format, or does not match the
    /// networks it is loaded into.
    #[error("corrupt or incompatible checkpoint {path}: {reason}", path = .path.display())]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// What was wrong.
        reason: String,
    },
    /// Demonstration data are unusable for imitation learning.
    #[error("unusable demonstrations: {0}")]
    Demonstrations(String),
    /// A numerical quantity became NaN or infinite (loss, gradient norm, advantage, λ).
    #[error("non-finite {what} at episode {episode}")]
    NonFinite {
        /// Which quantity.
        what: &'static str,
        /// Episode during which it appeared.
        episode: u64,
    },
    /// An input tensor or buffer has the wrong length or shape.
    #[error("shape mismatch in {what}: expected {expected}, got {got}")]
    Shape {
        /// Which input.
        what: &'static str,
        /// Expected size.
        expected: usize,
        /// Size received.
        got: usize,
    },
    /// A tensor's values could not be read back from the backend.
    #[error("cannot read the values of {what}: {reason}")]
    TensorRead {
        /// Which tensor.
        what: &'static str,
        /// The backend's message.
        reason: String,
    },
    /// A file could not be read or written.
    #[error("I/O error on {path}: {source}", path = .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
}

/// Result alias of this crate.
pub type Result<T, E = LearnError> = std::result::Result<T, E>;
