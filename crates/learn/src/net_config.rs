//! The architecture shared by the policy and every critic, as a TOML section.
//!
//! [`NetworkConfig`] is the user-facing side (every field optional in TOML); it builds the
//! burn-style module configs [`PolicyNetConfig`] and [`CriticConfig`].

use crate::error::{LearnError, Result};
use crate::nets::{layer_bands, CriticConfig, EncoderConfig, PolicyNetConfig};
use safeswim_core::OBS_DIM;
use serde::{Deserialize, Serialize};

/// Transformer and head sizes. Defaults are the 74k-parameter model whose cost was measured
/// when the banded pass was designed (docs/decisions.md, "One banded pass per network").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NetworkConfig {
    /// Observation window `W` (steps) the policy and critics see. Default: 32.
    pub window: usize,
    /// Model width. Default: 64.
    pub d_model: usize,
    /// Encoder blocks. Default: 2 (bands 16 and 17 for `W = 32`).
    pub n_layers: usize,
    /// Attention heads. Default: 4 (head width 16).
    pub n_heads: usize,
    /// Feed-forward width. Default: 128.
    pub d_ff: usize,
    /// Hidden width of the MLP decoders. Default: 64.
    pub head_hidden: usize,
    /// Initial policy log-std (normalised action units); with `policy_std = "fixed"` (the
    /// default) also its value for the whole run. Default: −3.5 (σ ≈ 0.03, ≈ 0.6° per step at
    /// the 20° action scale). Per-step white action noise accelerates the web, and its added
    /// mass turns that into high-frequency lift: measured on the towing-tank simulator around an
    /// imitated gait, σ = 0.15 raised the average cost from 0.02 to 0.29 N and made the dominant
    /// `Fz` frequency the noise's (H = 6 steps instead of 28), and σ = 0.05 still gave 0.14 N;
    /// at σ = 0.03 the trained policies' stochastic and mean-action costs differ little
    /// (docs/decisions.md, "A small, fixed σ").
    pub log_std_init: f64,
    /// Longest sequence of one forward pass (RoPE table). Must cover an episode plus one
    /// observation, since the critics evaluate whole episodes. Default: 512.
    pub max_seq_len: usize,
    /// RoPE base θ. Default: 10000.
    pub rope_theta: f64,
}

impl Default for NetworkConfig {
    fn default() -> Self {
        NetworkConfig {
            window: 32,
            d_model: 64,
            n_layers: 2,
            n_heads: 4,
            d_ff: 128,
            head_hidden: 64,
            log_std_init: -3.5,
            max_seq_len: 512,
            rope_theta: 10000.0,
        }
    }
}

impl NetworkConfig {
    /// Checks sizes; the error names the field.
    pub fn validate(&self) -> Result<()> {
        let bad = |field, reason: &str| Err(LearnError::InvalidConfig { field, reason: reason.into() });
        if self.window == 0 {
            return bad("network.window", "must be ≥ 1");
        }
        if self.n_layers == 0 {
            return bad("network.n_layers", "must be ≥ 1");
        }
        if self.n_heads == 0 || !self.d_model.is_multiple_of(self.n_heads) {
            return bad("network.n_heads", "must divide d_model");
        }
        if !(self.d_model / self.n_heads).is_multiple_of(2) {
            return bad("network.n_heads", "head width d_model / n_heads must be even (RoPE)");
        }
        if self.d_ff == 0 || self.head_hidden == 0 {
            return bad("network.d_ff", "widths must be ≥ 1");
        }
        if self.max_seq_len < self.window {
            return bad("network.max_seq_len", "must be ≥ window");
        }
        if !self.log_std_init.is_finite() || self.rope_theta.is_nan() || self.rope_theta <= 0.0 {
            return bad("network.log_std_init", "log_std_init and rope_theta must be finite, theta > 0");
        }
        Ok(())
    }

    /// Per-layer band widths for the window ([`layer_bands`]).
    pub fn bands(&self) -> Vec<usize> {
        layer_bands(self.window, self.n_layers).unwrap_or_else(|| vec![1; self.n_layers.max(1)])
    }

    fn encoder(&self) -> EncoderConfig {
        EncoderConfig::new(OBS_DIM)
            .with_d_model(self.d_model)
            .with_n_layers(self.n_layers)
            .with_n_heads(self.n_heads)
            .with_d_ff(self.d_ff)
            .with_max_seq_len(self.max_seq_len)
            .with_rope_theta(self.rope_theta as f32)
    }

    /// The actor's module config.
    pub fn policy(&self) -> PolicyNetConfig {
        PolicyNetConfig::new(self.encoder()).with_head_hidden(self.head_hidden).with_log_std_init(self.log_std_init)
    }

    /// A critic's module config.
    pub fn critic(&self) -> CriticConfig {
        CriticConfig::new(self.encoder()).with_head_hidden(self.head_hidden)
    }
}
