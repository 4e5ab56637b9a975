//! Multi-head self-attention with rotary position encoding (RoPE).
//!
//! burn's `MultiHeadAttention` applies no rotary encoding to queries and keys, so this block is
//! our own: one fused `Linear` projects to Q, K and V, queries and keys of every head are rotated
//! by [`RotaryEncoding`] at their sequence positions, and burn's fused
//! [`burn::tensor::module::attention`] (which returns 0, not NaN, on a fully masked
//! row) mixes the values. With RoPE the score of query `i` and key `j` depends on `i − j` only,
//! which is what lets a pass over a long chunk reproduce a pass over one short window.

use burn::config::Config;
use burn::module::Module;
use burn::nn::{Initializer, Linear, LinearConfig, RotaryEncoding};
use burn::tensor::module::attention;
use burn::tensor::ops::AttentionModuleOptions;
use burn::tensor::{Bool, Device, Tensor};

/// Configuration of a [`RopeAttention`] block.
#[derive(Config, Debug)]
pub struct RopeAttentionConfig {
    /// Model width (default 64 in the policy); must be divisible by `n_heads`.
    pub d_model: usize,
    /// Number of heads (4 in the policy); `d_model / n_heads` must be even for RoPE.
    pub n_heads: usize,
}

impl RopeAttentionConfig {
    /// Builds the block with zero weights; [`crate::nets::init`] fills them from a seeded RNG.
    ///
    /// # Panics
    /// If `d_model` is not a multiple of `n_heads` or the head width is odd (checked first by
    /// [`crate::net_config::NetworkConfig::validate`]).
    pub fn init(&self, device: &Device) -> RopeAttention {
        assert!(self.n_heads > 0 && self.d_model.is_multiple_of(self.n_heads), "d_model % n_heads != 0");
        assert!((self.d_model / self.n_heads).is_multiple_of(2), "RoPE needs an even head width");
        let lin = |i, o| LinearConfig::new(i, o).with_initializer(Initializer::Zeros).init(device);
        RopeAttention {
            qkv: lin(self.d_model, 3 * self.d_model),
            out: lin(self.d_model, self.d_model),
            n_heads: self.n_heads,
        }
    }
}

/// Causal self-attention with RoPE; the mask decides which keys each query sees.
#[derive(Module, Debug)]
pub struct RopeAttention {
    /// Fused projection `d_model → 3·d_model` to queries, keys and values.
    pub qkv: Linear,
    /// Output projection `d_model → d_model`.
    pub out: Linear,
    #[module(skip)]
    n_heads: usize,
}

impl RopeAttention {
    /// Number of heads.
    pub fn n_heads(&self) -> usize {
        self.n_heads
    }

    /// Attends from the positions `q_start..S` of `x` to all positions of `x`.
    ///
    /// # Shapes
    /// - `x`: `[B, S, d_model]`
    /// - `mask`: `[1, 1, S, S]`, `true` = key hidden from query (rows `q_start..S` are used)
    /// - `rope`: encodes head-width vectors, at least `S` positions
    /// - output: `[B, S − q_start, d_model]`
    pub fn forward(&self, x: Tensor<3>, mask: &Tensor<4, Bool>, rope: &RotaryEncoding, q_start: usize) -> Tensor<3> {
        let [b, s, d] = x.dims();
        let h = self.n_heads;
        let hd = d / h;
        let sq = s - q_start;
        // [B, S, 3d] → three [B, H, S, hd] tensors.
        let qkv = self.qkv.forward(x).reshape([b, s, 3, h, hd]);
        let split = |i: usize| -> Tensor<4> { qkv.clone().narrow(2, i, 1).reshape([b, s, h, hd]).swap_dims(1, 2) };
        let (q, k, v) = (split(0), split(1), split(2));
        let q = if q_start > 0 { q.narrow(2, q_start, sq) } else { q };
        // Absolute positions in the sequence; only their differences reach the scores.
        let q = rope.apply(q, q_start);
        let k = rope.apply(k, 0);
        let mask = mask.clone().narrow(2, q_start, sq).expand([b, h, sq, s]);
        let ctx = attention(q, k, v, Some(mask), None, AttentionModuleOptions::default());
        // [B, H, Sq, hd] → [B, Sq, d]
        self.out.forward(ctx.swap_dims(1, 2).reshape([b, sq, d]))
    }

    /// Incremental attention for one new position: its key and value join `cache` (which keeps
    /// the last `band` of them, unrotated), and its query attends to all of them.
    ///
    /// RoPE is applied with the cached keys at positions `0..n` and the query at `n − 1`: the
    /// same offsets as in [`forward`](Self::forward), so the result is the banded pass's.
    ///
    /// # Shapes
    /// `h`: `[B, 1, d_model]` → `[B, 1, d_model]`; cache tensors `[B, H, n ≤ band, hd]`.
    pub fn step(
        &self,
        h: Tensor<3>,
        cache: &mut Option<(Tensor<4>, Tensor<4>)>,
        band: usize,
        rope: &RotaryEncoding,
    ) -> Tensor<3> {
        let [b, _, d] = h.dims();
        let heads = self.n_heads;
        let hd = d / heads;
        let qkv = self.qkv.forward(h).reshape([b, 1, 3, heads, hd]);
        let split = |i: usize| -> Tensor<4> { qkv.clone().narrow(2, i, 1).reshape([b, 1, heads, hd]).swap_dims(1, 2) };
        let (q, k, v) = (split(0), split(1), split(2));
        let (k, v) = match cache.take() {
            Some((kc, vc)) => {
                let (k, v) = (Tensor::cat(vec![kc, k], 2), Tensor::cat(vec![vc, v], 2));
                let n = k.dims()[2];
                if n > band {
                    (k.narrow(2, n - band, band), v.narrow(2, n - band, band))
                } else {
                    (k, v)
                }
            }
            None => (k, v),
        };
        *cache = Some((k.clone(), v.clone()));
        let n = k.dims()[2];
        let ctx = attention(rope.apply(q, n - 1), rope.apply(k, 0), v, None, None, AttentionModuleOptions::default());
        self.out.forward(ctx.swap_dims(1, 2).reshape([b, 1, d]))
    }
}
