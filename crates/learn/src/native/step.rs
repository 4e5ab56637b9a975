//! Incremental inference for the control loop: one new observation per call through every
//! block, with each block's keys and values of its last `band` inputs kept, as
//! [`crate::nets::SequenceEncoder::step`] does in burn. RoPE rotates the kept keys to positions
//! `0..n` and the query to `n − 1`, the offsets the banded pass has, so the output equals the
//! pass over the window ending at this observation.

use crate::native::kernels::{dot, gelu, layer_norm, linear, softmax, tanh};
use crate::native::level::{level, Level};
use crate::native::network::{NativeNet, NetDims};

/// Keys (unrotated) and values of one block's last inputs, oldest first.
#[derive(Debug, Clone, Default)]
struct BlockCache {
    keys: Vec<f32>,
    values: Vec<f32>,
}

/// The running episode's caches, plus scratch rows, so a step allocates nothing once warm.
#[derive(Debug, Clone, Default)]
pub struct StepState {
    blocks: Vec<BlockCache>,
    x: Vec<f32>,
    h: Vec<f32>,
    qkv: Vec<f32>,
    q: Vec<f32>,
    k: Vec<f32>,
    scores: Vec<f32>,
    ctx: Vec<f32>,
    tmp: Vec<f32>,
    ff: Vec<f32>,
    xhat: Vec<f32>,
    rstd: [f32; 1],
    hidden: Vec<f32>,
    out: Vec<f32>,
}

impl StepState {
    /// Forgets the episode (a new one starts with an empty window).
    pub fn clear(&mut self) {
        self.blocks.clear();
    }
}

#[inline(always)]
fn fit(v: &mut Vec<f32>, n: usize) -> &mut [f32] {
    v.resize(n, 0.0);
    v
}

impl NativeNet {
    /// The network's output for the window ending at the new observation `obs` (`d_input`
    /// values), given the earlier ones in `state`.
    pub fn step<'s>(&self, obs: &[f32], state: &'s mut StepState) -> &'s [f32] {
        match level() {
            // SAFETY: `level` returns only levels the CPU runs.
            #[cfg(target_arch = "x86_64")]
            Level::Avx512 => unsafe { self.step_avx512(obs, state) },
            // SAFETY: as above.
            #[cfg(target_arch = "x86_64")]
            Level::Avx2 => unsafe { self.step_avx2(obs, state) },
            _ => self.step_impl(obs, state),
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn step_avx2<'s>(&self, obs: &[f32], state: &'s mut StepState) -> &'s [f32] {
        self.step_impl(obs, state)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,avx512f,avx512bw,avx512dq,avx512vl")]
    fn step_avx512<'s>(&self, obs: &[f32], state: &'s mut StepState) -> &'s [f32] {
        self.step_impl(obs, state)
    }

    #[inline(always)]
    fn step_impl<'s>(&self, obs: &[f32], state: &'s mut StepState) -> &'s [f32] {
        let NetDims { d_input, d_model: d, n_heads: heads, d_ff, head_hidden: hh, d_output, .. } = self.layout.dims();
        let l = &self.layout;
        let p = &self.params;
        let hd = d / heads;
        let scale = 1.0 / (hd as f32).sqrt();
        state.blocks.resize_with(l.n_blocks(), BlockCache::default);
        let e = l.embed();
        linear(fit(&mut state.x, d), obs, &p[e.w..], &p[e.b..], 1, d_input, d);
        for bi in 0..l.n_blocks() {
            let (blk, band) = (l.block(bi), l.band(bi));
            let na = blk.norm_attn;
            let StepState { x, h, qkv, q, k, scores, ctx, tmp, ff, xhat, rstd, blocks, .. } = state;
            layer_norm(fit(h, d), fit(xhat, d), rstd, x, &p[na.g..na.g + d], &p[na.b..na.b + d], d);
            linear(fit(qkv, 3 * d), h, &p[blk.qkv.w..], &p[blk.qkv.b..], 1, d, 3 * d);
            let c = &mut blocks[bi];
            c.keys.extend_from_slice(&qkv[d..2 * d]);
            c.values.extend_from_slice(&qkv[2 * d..3 * d]);
            if c.keys.len() > band * d {
                c.keys.drain(..d);
                c.values.drain(..d);
            }
            let n = c.keys.len() / d;
            q.clear();
            q.extend_from_slice(&qkv[..d]);
            for hh_ in 0..heads {
                self.rope.rotate(&mut q[hh_ * hd..(hh_ + 1) * hd], n - 1);
            }
            k.clear();
            k.extend_from_slice(&c.keys);
            for j in 0..n {
                for hh_ in 0..heads {
                    self.rope.rotate(&mut k[j * d + hh_ * hd..j * d + (hh_ + 1) * hd], j);
                }
            }
            let ctx = fit(ctx, d);
            ctx.fill(0.0);
            let sc = fit(scores, n);
            for hh_ in 0..heads {
                let qv = &q[hh_ * hd..(hh_ + 1) * hd];
                for (j, v) in sc.iter_mut().enumerate() {
                    *v = dot(qv, &k[j * d + hh_ * hd..j * d + (hh_ + 1) * hd]) * scale;
                }
                softmax(sc);
                for (j, &w) in sc.iter().enumerate() {
                    for (cc, &v) in ctx[hh_ * hd..(hh_ + 1) * hd].iter_mut().zip(&c.values[j * d + hh_ * hd..]) {
                        *cc += w * v;
                    }
                }
            }
            linear(fit(tmp, d), ctx, &p[blk.out.w..], &p[blk.out.b..], 1, d, d);
            for (xv, &t) in x.iter_mut().zip(tmp.iter()) {
                *xv += t;
            }
            let nf = blk.norm_ff;
            layer_norm(fit(h, d), fit(xhat, d), rstd, x, &p[nf.g..nf.g + d], &p[nf.b..nf.b + d], d);
            linear(fit(ff, d_ff), h, &p[blk.ff_in.w..], &p[blk.ff_in.b..], 1, d, d_ff);
            for v in ff.iter_mut() {
                *v = gelu(*v);
            }
            linear(fit(tmp, d), ff, &p[blk.ff_out.w..], &p[blk.ff_out.b..], 1, d_ff, d);
            for (xv, &t) in x.iter_mut().zip(tmp.iter()) {
                *xv += t;
            }
        }
        let no = l.norm_out();
        let StepState { x, h, xhat, rstd, hidden, out, .. } = state;
        layer_norm(fit(h, d), fit(xhat, d), rstd, x, &p[no.g..no.g + d], &p[no.b..no.b + d], d);
        let (hid, o) = (l.head_hidden(), l.head_output());
        linear(fit(hidden, hh), h, &p[hid.w..], &p[hid.b..], 1, d, hh);
        hidden.iter_mut().for_each(|v| *v = tanh(*v));
        linear(fit(out, d_output), hidden, &p[o.w..], &p[o.b..], 1, hh, d_output);
        out
    }
}
