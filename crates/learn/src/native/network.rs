//! One network (the policy or a critic) as a flat `f32` parameter vector, with a forward pass
//! that records what its backward pass needs and a backward pass that accumulates the gradient
//! into a vector of the same layout.
//!
//! The architecture is exactly [`crate::nets`]'s: `Linear` embedding, pre-norm blocks of RoPE
//! attention over a causal band and a GELU feed-forward, a final `LayerNorm`, and the
//! `Linear → tanh → Linear` head. The pass computes only what the loss positions depend on:
//! the last block computes the loss positions only, and each earlier block only the positions
//! the next block's band reaches, while burn's pass computes every position of every block and
//! discards the context afterwards. Positions keep their index in the pass, so RoPE sees the
//! same angles as in burn.

use crate::native::kernels::{
    dot, gelu_rows, layer_norm, layer_norm_backward, linear, linear_backward, matmul, softmax, tanh,
};
use crate::native::level::{level, Level};
use crate::nets::params::{collect_params, NamedTensor};
use crate::nets::{Critic, MlpHead, PolicyNet, SequenceEncoder};
use std::collections::BTreeMap;

/// Where a `Linear`'s weight (`i × o`) and bias start in the flat vector.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LinearAt {
    pub(crate) w: usize,
    pub(crate) b: usize,
}

/// Where a `LayerNorm`'s γ and β start.
#[derive(Debug, Clone, Copy)]
pub(crate) struct NormAt {
    pub(crate) g: usize,
    pub(crate) b: usize,
}

#[derive(Debug, Clone, Copy)]
pub(crate) struct BlockAt {
    pub(crate) norm_attn: NormAt,
    pub(crate) qkv: LinearAt,
    pub(crate) out: LinearAt,
    pub(crate) norm_ff: NormAt,
    pub(crate) ff_in: LinearAt,
    pub(crate) ff_out: LinearAt,
}

/// Sizes of one network.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NetDims {
    /// Scalars per observation.
    pub d_input: usize,
    /// Model width.
    pub d_model: usize,
    /// Attention heads.
    pub n_heads: usize,
    /// Feed-forward width.
    pub d_ff: usize,
    /// Hidden width of the head.
    pub head_hidden: usize,
    /// Outputs per position (action dimension or 1).
    pub d_output: usize,
    /// Whether the network has a learned `log_std` (the policy).
    pub log_std: bool,
}

/// The flat layout of a network's parameters, and burn's name and shape for each tensor.
#[derive(Debug, Clone)]
pub struct Layout {
    dims: NetDims,
    bands: Vec<usize>,
    embed: LinearAt,
    blocks: Vec<BlockAt>,
    norm_out: NormAt,
    head_hidden: LinearAt,
    head_output: LinearAt,
    log_std: Option<usize>,
    len: usize,
    tensors: Vec<(String, usize, Vec<usize>)>,
}

struct Builder {
    len: usize,
    tensors: Vec<(String, usize, Vec<usize>)>,
}

impl Builder {
    fn tensor(&mut self, name: String, shape: Vec<usize>) -> usize {
        let at = self.len;
        self.len += shape.iter().product::<usize>();
        self.tensors.push((name, at, shape));
        at
    }
    fn linear(&mut self, name: &str, i: usize, o: usize) -> LinearAt {
        let w = self.tensor(format!("{name}.weight"), vec![i, o]);
        let b = self.tensor(format!("{name}.bias"), vec![o]);
        LinearAt { w, b }
    }
    fn norm(&mut self, name: &str, d: usize) -> NormAt {
        let g = self.tensor(format!("{name}.gamma"), vec![d]);
        let b = self.tensor(format!("{name}.beta"), vec![d]);
        NormAt { g, b }
    }
}

impl Layout {
    /// The layout of a network of these sizes with one block per band; tensor names are the
    /// module paths of [`crate::nets::PolicyNet`] / [`crate::nets::Critic`].
    pub fn new(dims: NetDims, bands: &[usize]) -> Self {
        let d = dims.d_model;
        let mut b = Builder { len: 0, tensors: Vec::new() };
        let embed = b.linear("encoder.embed", dims.d_input, d);
        let blocks = (0..bands.len())
            .map(|l| {
                let p = format!("encoder.blocks.{l}");
                BlockAt {
                    norm_attn: b.norm(&format!("{p}.norm_attn"), d),
                    qkv: b.linear(&format!("{p}.attn.qkv"), d, 3 * d),
                    out: b.linear(&format!("{p}.attn.out"), d, d),
                    norm_ff: b.norm(&format!("{p}.norm_ff"), d),
                    ff_in: b.linear(&format!("{p}.ff_in"), d, dims.d_ff),
                    ff_out: b.linear(&format!("{p}.ff_out"), dims.d_ff, d),
                }
            })
            .collect();
        let norm_out = b.norm("encoder.norm_out", d);
        let head_hidden = b.linear("head.hidden", d, dims.head_hidden);
        let head_output = b.linear("head.output", dims.head_hidden, dims.d_output);
        let log_std = dims.log_std.then(|| b.tensor("log_std".into(), vec![dims.d_output]));
        Layout {
            dims,
            bands: bands.to_vec(),
            embed,
            blocks,
            norm_out,
            head_hidden,
            head_output,
            log_std,
            len: b.len,
            tensors: b.tensors,
        }
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True for a network without parameters (never for a real layout).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Offset of the `log_std` vector, for the policy.
    pub fn log_std(&self) -> Option<usize> {
        self.log_std
    }

    /// Sizes.
    pub fn dims(&self) -> NetDims {
        self.dims
    }

    /// Number of encoder blocks.
    pub fn n_blocks(&self) -> usize {
        self.blocks.len()
    }

    /// Causal band of block `l`.
    pub fn band(&self, l: usize) -> usize {
        self.bands[l]
    }

    pub(crate) fn embed(&self) -> LinearAt {
        self.embed
    }

    pub(crate) fn block(&self, l: usize) -> BlockAt {
        self.blocks[l]
    }

    pub(crate) fn norm_out(&self) -> NormAt {
        self.norm_out
    }

    pub(crate) fn head_hidden(&self) -> LinearAt {
        self.head_hidden
    }

    pub(crate) fn head_output(&self) -> LinearAt {
        self.head_output
    }

    /// `(name, offset, shape)` of every tensor, in layout order.
    pub fn tensors(&self) -> impl Iterator<Item = (&str, usize, &[usize])> {
        self.tensors.iter().map(|(n, at, s)| (n.as_str(), *at, s.as_slice()))
    }

    /// The flat vector of `named` (burn's [`crate::nets::collect_params`] of the network).
    /// Fails, naming it, when a tensor is missing, has another shape, or is not in the layout.
    pub fn flatten(&self, named: &BTreeMap<String, NamedTensor>) -> Result<Vec<f32>, String> {
        let mut flat = vec![0.0; self.len];
        for (name, at, shape) in self.tensors() {
            let t = named.get(name).ok_or_else(|| format!("no tensor {name}"))?;
            if t.shape != shape || t.data.len() != shape.iter().product::<usize>() {
                return Err(format!("{name}: shape {:?}, the native layout has {shape:?}", t.shape));
            }
            flat[at..at + t.data.len()].copy_from_slice(&t.data);
        }
        if named.len() != self.tensors.len() {
            let extra: Vec<&String> = named.keys().filter(|k| !self.tensors.iter().any(|(n, ..)| n == *k)).collect();
            return Err(format!("tensors the native layout does not have: {extra:?}"));
        }
        Ok(flat)
    }

    /// `flat` as named tensors, the inverse of [`flatten`](Self::flatten).
    pub fn unflatten(&self, flat: &[f32]) -> BTreeMap<String, NamedTensor> {
        self.tensors()
            .map(|(name, at, shape)| {
                let n: usize = shape.iter().product();
                (name.to_string(), NamedTensor { shape: shape.to_vec(), data: flat[at..at + n].to_vec() })
            })
            .collect()
    }

    /// First input row and first query row of each block for a pass over `s` positions whose
    /// outputs are needed from position `first` on.
    fn rows(&self, s: usize, first: usize) -> Vec<(usize, usize)> {
        let n = self.blocks.len();
        let mut q = vec![0; n];
        let mut need = first;
        for l in (0..n).rev() {
            q[l] = need;
            need = need.saturating_sub(self.bands[l] - 1);
        }
        debug_assert!(first < s);
        (0..n).map(|l| (if l == 0 { 0 } else { q[l - 1] }, q[l])).collect()
    }
}

/// RoPE angles as burn's table holds them: `cos` and `sin` of position `p`, pair `i` at
/// `p · (head_dim / 2) + i`.
#[derive(Debug, Clone)]
pub struct RopeTable {
    /// Cosines.
    pub cos: Vec<f32>,
    /// Sines.
    pub sin: Vec<f32>,
    /// Pairs per head (`head_dim / 2`).
    pub pairs: usize,
}

impl RopeTable {
    /// From burn's `RotaryEncoding::freq_complex` (`[positions, head_dim, 2]`, each pair's
    /// `(cos, sin)` repeated for both of its components).
    pub fn from_burn(freq_complex: &[f32], head_dim: usize) -> Self {
        let pairs = head_dim / 2;
        let positions = freq_complex.len() / (2 * head_dim);
        let mut cos = Vec::with_capacity(positions * pairs);
        let mut sin = Vec::with_capacity(positions * pairs);
        for p in 0..positions {
            for i in 0..pairs {
                let at = (p * head_dim + 2 * i) * 2;
                cos.push(freq_complex[at]);
                sin.push(freq_complex[at + 1]);
            }
        }
        RopeTable { cos, sin, pairs }
    }

    /// Rotates the head-width vector `x` (interleaved pairs) to position `pos`.
    #[inline(always)]
    pub(crate) fn rotate(&self, x: &mut [f32], pos: usize) {
        let (c, s) = (&self.cos[pos * self.pairs..], &self.sin[pos * self.pairs..]);
        for i in 0..self.pairs {
            let (x0, x1) = (x[2 * i], x[2 * i + 1]);
            x[2 * i] = x0 * c[i] - x1 * s[i];
            x[2 * i + 1] = x1 * c[i] + x0 * s[i];
        }
    }

    /// The transpose of [`rotate`](Self::rotate), for gradients.
    #[inline(always)]
    fn rotate_back(&self, g: &[f32], out: &mut [f32], pos: usize) {
        let (c, s) = (&self.cos[pos * self.pairs..], &self.sin[pos * self.pairs..]);
        for i in 0..self.pairs {
            let (g0, g1) = (g[2 * i], g[2 * i + 1]);
            out[2 * i] = g0 * c[i] + g1 * s[i];
            out[2 * i + 1] = g1 * c[i] - g0 * s[i];
        }
    }
}

/// What one block's forward pass keeps for its backward pass. Rows are relative to the
/// block's first input row `a`; queries are rows `q − a ..`.
#[derive(Debug, Default, Clone)]
struct BlockTape {
    a: usize,
    q: usize,
    xhat1: Vec<f32>,
    rstd1: Vec<f32>,
    h1: Vec<f32>,
    qkv: Vec<f32>,
    q_rot: Vec<f32>,
    k_rot: Vec<f32>,
    probs: Vec<f32>,
    ctx: Vec<f32>,
    xhat2: Vec<f32>,
    rstd2: Vec<f32>,
    h2: Vec<f32>,
    ff_pre: Vec<f32>,
    ff_act: Vec<f32>,
    ff_dact: Vec<f32>,
}

/// The activations of one pass, reused from pass to pass so a training run allocates them
/// once per sequence length seen.
#[derive(Debug, Default, Clone)]
pub struct Tape {
    s: usize,
    input: Vec<f32>,
    /// `xs[l]`: block `l`'s input (rows from its `a`); `xs[n]`: the last block's output.
    xs: Vec<Vec<f32>>,
    blocks: Vec<BlockTape>,
    xhat_out: Vec<f32>,
    rstd_out: Vec<f32>,
    y: Vec<f32>,
    hidden: Vec<f32>,
    out: Vec<f32>,
    // Backward scratch.
    g_a: Vec<f32>,
    g_b: Vec<f32>,
    g_c: Vec<f32>,
    g_qkv: Vec<f32>,
    g_qrot: Vec<f32>,
    g_krot: Vec<f32>,
    g_dp: Vec<f32>,
}

/// `v` as `n` zeros, for buffers that are accumulated into.
#[inline(always)]
fn sized(v: &mut Vec<f32>, n: usize) -> &mut [f32] {
    v.clear();
    v.resize(n, 0.0);
    v
}

/// `v` with `n` entries of any value, for buffers that are overwritten whole.
#[inline(always)]
fn fit(v: &mut Vec<f32>, n: usize) -> &mut [f32] {
    v.resize(n, 0.0);
    v
}

/// A network's parameters with its layout and RoPE table.
#[derive(Debug, Clone)]
pub struct NativeNet {
    /// Layout of `params`.
    pub layout: Layout,
    /// The parameters.
    pub params: Vec<f32>,
    /// RoPE angles.
    pub rope: RopeTable,
}

impl NativeNet {
    /// The policy's weights, with its sizes read from the module; `bands` are its layers'.
    /// Fails when the module has tensors the native layout does not (or the reverse).
    pub fn of_policy(policy: &PolicyNet, bands: &[usize]) -> Result<Self, String> {
        let d_output = policy.log_std.val().dims()[0];
        Self::of(&policy.encoder, &policy.head, d_output, true, collect_params(policy), bands)
    }

    /// A critic's weights, as [`of_policy`](Self::of_policy).
    pub fn of_critic(critic: &Critic, bands: &[usize]) -> Result<Self, String> {
        Self::of(&critic.encoder, &critic.head, 1, false, collect_params(critic), bands)
    }

    fn of(
        enc: &SequenceEncoder,
        head: &MlpHead,
        d_output: usize,
        log_std: bool,
        named: BTreeMap<String, NamedTensor>,
        bands: &[usize],
    ) -> Result<Self, String> {
        let [d_input, d_model] = enc.embed.weight.val().dims();
        let first = enc.blocks.first().ok_or("an encoder without blocks")?;
        if enc.blocks.len() != bands.len() {
            return Err(format!("{} blocks but {} bands", enc.blocks.len(), bands.len()));
        }
        let dims = NetDims {
            d_input,
            d_model,
            n_heads: first.attn.n_heads(),
            d_ff: first.ff_in.weight.val().dims()[1],
            head_hidden: head.hidden.weight.val().dims()[1],
            d_output,
            log_std,
        };
        let layout = Layout::new(dims, bands);
        let params = layout.flatten(&named)?;
        let freq = enc
            .rope
            .freq_complex
            .to_data()
            .convert::<f32>()
            .try_to_vec::<f32>()
            .map_err(|e| format!("rope table: {e:?}"))?;
        Ok(NativeNet { layout, params, rope: RopeTable::from_burn(&freq, d_model / dims.n_heads) })
    }

    /// Positions the RoPE table covers (the longest pass).
    pub fn max_positions(&self) -> usize {
        self.rope.cos.len() / self.rope.pairs.max(1)
    }

    /// Outputs at positions `first..s` of a pass over the `s × d_input` observations `x`
    /// (row-major `(s − first) × d_output`); `tape` keeps what [`backward`](Self::backward)
    /// needs.
    pub fn forward<'t>(&self, x: &[f32], s: usize, first: usize, tape: &'t mut Tape) -> &'t [f32] {
        match level() {
            // SAFETY: `level` returns only levels the CPU runs.
            #[cfg(target_arch = "x86_64")]
            Level::Avx512 => unsafe { self.forward_avx512(x, s, first, tape) },
            // SAFETY: as above.
            #[cfg(target_arch = "x86_64")]
            Level::Avx2 => unsafe { self.forward_avx2(x, s, first, tape) },
            _ => self.forward_impl(x, s, first, tape),
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn forward_avx2<'t>(&self, x: &[f32], s: usize, first: usize, tape: &'t mut Tape) -> &'t [f32] {
        self.forward_impl(x, s, first, tape)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,avx512f,avx512bw,avx512dq,avx512vl")]
    fn forward_avx512<'t>(&self, x: &[f32], s: usize, first: usize, tape: &'t mut Tape) -> &'t [f32] {
        self.forward_impl(x, s, first, tape)
    }

    #[inline(always)]
    fn forward_impl<'t>(&self, x: &[f32], s: usize, first: usize, tape: &'t mut Tape) -> &'t [f32] {
        let l = &self.layout;
        let NetDims { d_input, d_model: d, head_hidden: hh, d_output, .. } = l.dims;
        let p = &self.params;
        let rows = l.rows(s, first);
        tape.s = s;
        tape.input.clear();
        tape.input.extend_from_slice(&x[..s * d_input]);
        tape.xs.resize_with(l.blocks.len() + 1, Vec::new);
        tape.blocks.resize_with(l.blocks.len(), BlockTape::default);
        let e = l.embed;
        linear(fit(&mut tape.xs[0], s * d), &tape.input, &p[e.w..], &p[e.b..], s, d_input, d);
        for (bi, (blk, &(a, q))) in l.blocks.iter().zip(&rows).enumerate() {
            let (before, after) = tape.xs.split_at_mut(bi + 1);
            self.block_forward(blk, l.bands[bi], a, q, s, &before[bi], &mut after[0], &mut tape.blocks[bi]);
        }
        let n = s - first;
        let x_last = &tape.xs[l.blocks.len()];
        let no = l.norm_out;
        layer_norm(
            fit(&mut tape.y, n * d),
            fit(&mut tape.xhat_out, n * d),
            fit(&mut tape.rstd_out, n),
            x_last,
            &p[no.g..no.g + d],
            &p[no.b..no.b + d],
            d,
        );
        let (hid, out) = (l.head_hidden, l.head_output);
        linear(fit(&mut tape.hidden, n * hh), &tape.y, &p[hid.w..], &p[hid.b..], n, d, hh);
        tape.hidden.iter_mut().for_each(|v| *v = tanh(*v));
        linear(fit(&mut tape.out, n * d_output), &tape.hidden, &p[out.w..], &p[out.b..], n, hh, d_output);
        &tape.out
    }

    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn block_forward(
        &self,
        blk: &BlockAt,
        band: usize,
        a: usize,
        q: usize,
        s: usize,
        x_in: &[f32],
        x_out: &mut Vec<f32>,
        t: &mut BlockTape,
    ) {
        let NetDims { d_model: d, n_heads: heads, d_ff, .. } = self.layout.dims;
        let p = &self.params;
        let hd = d / heads;
        let (n_in, nq) = (s - a, s - q);
        let q0 = q - a;
        t.a = a;
        t.q = q;
        let na = blk.norm_attn;
        layer_norm(
            fit(&mut t.h1, n_in * d),
            fit(&mut t.xhat1, n_in * d),
            fit(&mut t.rstd1, n_in),
            x_in,
            &p[na.g..na.g + d],
            &p[na.b..na.b + d],
            d,
        );
        linear(fit(&mut t.qkv, n_in * 3 * d), &t.h1, &p[blk.qkv.w..], &p[blk.qkv.b..], n_in, d, 3 * d);
        // Rotated queries (query rows) and keys (all rows), at their positions in the pass.
        let q_rot = fit(&mut t.q_rot, nq * d);
        for r in 0..nq {
            q_rot[r * d..(r + 1) * d].copy_from_slice(&t.qkv[(q0 + r) * 3 * d..(q0 + r) * 3 * d + d]);
            for h in 0..heads {
                self.rope.rotate(&mut q_rot[r * d + h * hd..r * d + (h + 1) * hd], q + r);
            }
        }
        let k_rot = fit(&mut t.k_rot, n_in * d);
        for r in 0..n_in {
            k_rot[r * d..(r + 1) * d].copy_from_slice(&t.qkv[r * 3 * d + d..r * 3 * d + 2 * d]);
            for h in 0..heads {
                self.rope.rotate(&mut k_rot[r * d + h * hd..r * d + (h + 1) * hd], a + r);
            }
        }
        // Banded softmax attention; probs[(r·H + h)·band + t] for key row j = lo + t.
        let scale = 1.0 / (hd as f32).sqrt();
        let probs = fit(&mut t.probs, nq * heads * band);
        let ctx = sized(&mut t.ctx, nq * d);
        for r in 0..nq {
            let i = q0 + r;
            let lo = (i + 1).saturating_sub(band);
            for h in 0..heads {
                let qv = &t.q_rot[r * d + h * hd..r * d + (h + 1) * hd];
                let pr = &mut probs[(r * heads + h) * band..(r * heads + h + 1) * band];
                for (tt, j) in (lo..=i).enumerate() {
                    let kv = &t.k_rot[j * d + h * hd..j * d + (h + 1) * hd];
                    pr[tt] = dot(qv, kv) * scale;
                }
                let nk = i + 1 - lo;
                softmax(&mut pr[..nk]);
                let c = &mut ctx[r * d + h * hd..r * d + (h + 1) * hd];
                for (tt, j) in (lo..=i).enumerate() {
                    let w = pr[tt];
                    let vv = &t.qkv[j * 3 * d + 2 * d + h * hd..j * 3 * d + 2 * d + (h + 1) * hd];
                    for (cc, &x) in c.iter_mut().zip(vv) {
                        *cc += w * x;
                    }
                }
            }
        }
        // x_mid = x_in[queries] + out(ctx), kept in x_out until the feed-forward adds to it.
        let x_mid = fit(x_out, nq * d);
        linear(x_mid, &t.ctx, &p[blk.out.w..], &p[blk.out.b..], nq, d, d);
        for (m, &xi) in x_mid.iter_mut().zip(&x_in[q0 * d..]) {
            *m += xi;
        }
        let nf = blk.norm_ff;
        layer_norm(
            fit(&mut t.h2, nq * d),
            fit(&mut t.xhat2, nq * d),
            fit(&mut t.rstd2, nq),
            x_mid,
            &p[nf.g..nf.g + d],
            &p[nf.b..nf.b + d],
            d,
        );
        linear(fit(&mut t.ff_pre, nq * d_ff), &t.h2, &p[blk.ff_in.w..], &p[blk.ff_in.b..], nq, d, d_ff);
        let act = fit(&mut t.ff_act, nq * d_ff);
        let dact = fit(&mut t.ff_dact, nq * d_ff);
        gelu_rows(&t.ff_pre, act, dact);
        // x_out = x_mid + ff_out(act): accumulate onto x_mid with the bias added first.
        let fo = blk.ff_out;
        for row in x_mid.chunks_exact_mut(d) {
            for (v, &bb) in row.iter_mut().zip(&p[fo.b..fo.b + d]) {
                *v += bb;
            }
        }
        matmul(x_mid, &t.ff_act, &p[fo.w..], nq, d_ff, d, false, false, true);
    }

    /// Adds to `grad` (same layout as the parameters) the gradient of `Σ d_out · outputs`,
    /// for the pass last recorded in `tape`. `log_std` is not touched: it is not part of the
    /// pass.
    pub fn backward(&self, tape: &mut Tape, d_out: &[f32], grad: &mut [f32]) {
        match level() {
            // SAFETY: `level` returns only levels the CPU runs.
            #[cfg(target_arch = "x86_64")]
            Level::Avx512 => unsafe { self.backward_avx512(tape, d_out, grad) },
            // SAFETY: as above.
            #[cfg(target_arch = "x86_64")]
            Level::Avx2 => unsafe { self.backward_avx2(tape, d_out, grad) },
            _ => self.backward_impl(tape, d_out, grad),
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn backward_avx2(&self, tape: &mut Tape, d_out: &[f32], grad: &mut [f32]) {
        self.backward_impl(tape, d_out, grad)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,avx512f,avx512bw,avx512dq,avx512vl")]
    fn backward_avx512(&self, tape: &mut Tape, d_out: &[f32], grad: &mut [f32]) {
        self.backward_impl(tape, d_out, grad)
    }

    #[inline(always)]
    fn backward_impl(&self, tape: &mut Tape, d_out: &[f32], grad: &mut [f32]) {
        let l = &self.layout;
        let NetDims { d_input, d_model: d, head_hidden: hh, d_output, .. } = l.dims;
        let p = &self.params;
        let s = tape.s;
        let n = tape.out.len() / d_output;
        let (hid, out) = (l.head_hidden, l.head_output);
        // Head: output linear, tanh, hidden linear.
        let g_hidden = fit(&mut tape.g_a, n * hh);
        {
            let (dw, rest) = grad[out.w..].split_at_mut(out.b - out.w);
            linear_backward(
                d_out,
                &tape.hidden,
                &p[out.w..],
                dw,
                &mut rest[..d_output],
                Some((g_hidden, false)),
                n,
                hh,
                d_output,
            );
        }
        for (g, &t) in g_hidden.iter_mut().zip(&tape.hidden) {
            *g *= 1.0 - t * t;
        }
        let g_y = fit(&mut tape.g_b, n * d);
        {
            let (dw, rest) = grad[hid.w..].split_at_mut(hid.b - hid.w);
            linear_backward(&tape.g_a, &tape.y, &p[hid.w..], dw, &mut rest[..hh], Some((g_y, false)), n, d, hh);
        }
        // Final norm → gradient at the last block's output.
        let no = l.norm_out;
        let mut g_x = std::mem::take(&mut tape.g_c);
        {
            let (dg, db) = grad[no.g..no.g + 2 * d].split_at_mut(d);
            layer_norm_backward(
                fit(&mut g_x, n * d),
                false,
                &tape.g_b,
                &tape.xhat_out,
                &tape.rstd_out,
                &p[no.g..no.g + d],
                dg,
                db,
                d,
            );
        }
        for bi in (0..l.blocks.len()).rev() {
            g_x = self.block_backward(bi, tape, g_x, grad);
        }
        // Embedding.
        let e = l.embed;
        let (dw, rest) = grad[e.w..].split_at_mut(e.b - e.w);
        linear_backward(&g_x, &tape.input, &p[e.w..], dw, &mut rest[..d], None, s, d_input, d);
        tape.g_c = g_x;
    }

    /// Gradient through block `bi`: takes the gradient at its output rows, returns the one at
    /// its input rows.
    #[inline(always)]
    fn block_backward(&self, bi: usize, tape: &mut Tape, g_out: Vec<f32>, grad: &mut [f32]) -> Vec<f32> {
        let l = &self.layout;
        let blk = l.blocks[bi];
        let band = l.bands[bi];
        let NetDims { d_model: d, n_heads: heads, d_ff, .. } = l.dims;
        let hd = d / heads;
        let p = &self.params;
        let s = tape.s;
        let t = std::mem::take(&mut tape.blocks[bi]);
        let (a, q) = (t.a, t.q);
        let (n_in, nq, q0) = (s - a, s - q, q - a);
        // Feed-forward: out = x_mid + ff_out(gelu(ff_in(LN2(x_mid)))).
        let g_act = fit(&mut tape.g_a, nq * d_ff);
        {
            let fo = blk.ff_out;
            let (dw, rest) = grad[fo.w..].split_at_mut(fo.b - fo.w);
            linear_backward(&g_out, &t.ff_act, &p[fo.w..], dw, &mut rest[..d], Some((g_act, false)), nq, d_ff, d);
        }
        for (g, &dy) in g_act.iter_mut().zip(&t.ff_dact) {
            *g *= dy;
        }
        let g_h2 = fit(&mut tape.g_b, nq * d);
        {
            let fi = blk.ff_in;
            let (dw, rest) = grad[fi.w..].split_at_mut(fi.b - fi.w);
            linear_backward(&tape.g_a, &t.h2, &p[fi.w..], dw, &mut rest[..d_ff], Some((g_h2, false)), nq, d, d_ff);
        }
        // g_mid = g_out + LN2ᵀ(g_h2); reuse g_out's buffer.
        let mut g_mid = g_out;
        {
            let nf = blk.norm_ff;
            let (dg, db) = grad[nf.g..nf.g + 2 * d].split_at_mut(d);
            layer_norm_backward(&mut g_mid, true, &tape.g_b, &t.xhat2, &t.rstd2, &p[nf.g..nf.g + d], dg, db, d);
        }
        debug_assert_eq!(g_mid.len(), nq * d);
        // Attention output projection.
        let g_ctx = fit(&mut tape.g_a, nq * d);
        {
            let o = blk.out;
            let (dw, rest) = grad[o.w..].split_at_mut(o.b - o.w);
            linear_backward(&g_mid, &t.ctx, &p[o.w..], dw, &mut rest[..d], Some((g_ctx, false)), nq, d, d);
        }
        // Attention core.
        let scale = 1.0 / (hd as f32).sqrt();
        let g_qkv = sized(&mut tape.g_qkv, n_in * 3 * d);
        let g_qrot = sized(&mut tape.g_qrot, nq * d);
        let g_krot = sized(&mut tape.g_krot, n_in * d);
        let dp = fit(&mut tape.g_dp, band);
        for r in 0..nq {
            let i = q0 + r;
            let lo = (i + 1).saturating_sub(band);
            let nk = i + 1 - lo;
            for h in 0..heads {
                let gc = &g_ctx[r * d + h * hd..r * d + (h + 1) * hd];
                let pr = &t.probs[(r * heads + h) * band..(r * heads + h) * band + nk];
                let mut p_dp = 0.0f32;
                for (tt, j) in (lo..=i).enumerate() {
                    let vrow = j * 3 * d + 2 * d + h * hd;
                    let vv = &t.qkv[vrow..vrow + hd];
                    dp[tt] = dot(gc, vv);
                    p_dp += pr[tt] * dp[tt];
                    for (gv, &g) in g_qkv[vrow..vrow + hd].iter_mut().zip(gc) {
                        *gv += pr[tt] * g;
                    }
                }
                let qv = &t.q_rot[r * d + h * hd..r * d + (h + 1) * hd];
                for (tt, j) in (lo..=i).enumerate() {
                    let ds = pr[tt] * (dp[tt] - p_dp) * scale;
                    let kv = &t.k_rot[j * d + h * hd..j * d + (h + 1) * hd];
                    for (gq, &k) in g_qrot[r * d + h * hd..r * d + (h + 1) * hd].iter_mut().zip(kv) {
                        *gq += ds * k;
                    }
                    for (gk, &qq) in g_krot[j * d + h * hd..j * d + (h + 1) * hd].iter_mut().zip(qv) {
                        *gk += ds * qq;
                    }
                }
            }
        }
        // Undo the rotations into the q and k columns of g_qkv.
        for r in 0..nq {
            let row = (q0 + r) * 3 * d;
            for h in 0..heads {
                self.rope.rotate_back(
                    &g_qrot[r * d + h * hd..r * d + (h + 1) * hd],
                    &mut g_qkv[row + h * hd..row + (h + 1) * hd],
                    q + r,
                );
            }
        }
        for r in 0..n_in {
            let row = r * 3 * d + d;
            for h in 0..heads {
                self.rope.rotate_back(
                    &g_krot[r * d + h * hd..r * d + (h + 1) * hd],
                    &mut g_qkv[row + h * hd..row + (h + 1) * hd],
                    a + r,
                );
            }
        }
        let g_h1 = fit(&mut tape.g_b, n_in * d);
        {
            let qk = blk.qkv;
            let (dw, rest) = grad[qk.w..].split_at_mut(qk.b - qk.w);
            linear_backward(
                &tape.g_qkv,
                &t.h1,
                &p[qk.w..],
                dw,
                &mut rest[..3 * d],
                Some((g_h1, false)),
                n_in,
                d,
                3 * d,
            );
        }
        // g_in = LN1ᵀ(g_h1) + residual g_mid at the query rows.
        let mut g_in = std::mem::take(&mut tape.g_c);
        {
            let na = blk.norm_attn;
            let (dg, db) = grad[na.g..na.g + 2 * d].split_at_mut(d);
            layer_norm_backward(
                fit(&mut g_in, n_in * d),
                false,
                &tape.g_b,
                &t.xhat1,
                &t.rstd1,
                &p[na.g..na.g + d],
                dg,
                db,
                d,
            );
        }
        for (gi, &gm) in g_in[q0 * d..].iter_mut().zip(&g_mid) {
            *gi += gm;
        }
        tape.g_c = g_mid;
        tape.blocks[bi] = t;
        g_in
    }
}
