//! Row-major matrix products on the `gemm` crate (the kernel burn's CPU backend uses too), and
//! the few fused row operations the hand-written passes need: bias, layer norm, GELU, dot
//! products written so the compiler can vectorise them.
//!
//! Every matrix here is a dense row-major `f32` slice. `gemm` takes explicit row and column
//! strides, so a transposed operand costs nothing: it is read with swapped strides.

/// `c ← [c +] op(a) · op(b)`, with `op(a)` of shape `m × k` and `op(b)` of shape `k × n`.
///
/// `ta`/`tb` say that `a`/`b` are stored transposed (`a` as `k × m`, `b` as `n × k`);
/// `accumulate` adds to `c` instead of overwriting it. Runs on the calling thread only.
///
/// # Panics
/// If a slice is shorter than its shape.
#[allow(clippy::too_many_arguments)]
pub fn matmul(c: &mut [f32], a: &[f32], b: &[f32], m: usize, k: usize, n: usize, ta: bool, tb: bool, accumulate: bool) {
    assert!(c.len() >= m * n && a.len() >= m * k && b.len() >= k * n, "matmul: operand shorter than its shape");
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            c[..m * n].fill(0.0);
        }
        return;
    }
    // Strides of element (row, col) of op(a) and op(b).
    let (a_rs, a_cs) = if ta { (1, m as isize) } else { (k as isize, 1) };
    let (b_rs, b_cs) = if tb { (1, k as isize) } else { (n as isize, 1) };
    // SAFETY: the asserts above keep every index of the three strided views inside its slice,
    // `c` is borrowed mutably and so aliases neither operand.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            c.as_mut_ptr(),
            1,
            n as isize,
            accumulate,
            a.as_ptr(),
            a_cs,
            a_rs,
            b.as_ptr(),
            b_cs,
            b_rs,
            1.0f32,
            1.0f32,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

/// `y ← x · w + b` for `rows` rows: `x` is `rows × i`, `w` is `i × o` (burn's `Linear` layout),
/// `b` has `o` entries.
#[inline(always)]
pub fn linear(y: &mut [f32], x: &[f32], w: &[f32], b: &[f32], rows: usize, i: usize, o: usize) {
    for row in y[..rows * o].chunks_exact_mut(o) {
        row.copy_from_slice(&b[..o]);
    }
    matmul(y, x, w, rows, i, o, false, false, true);
}

/// Gradients of [`linear`]: `dw += xᵀ·dy`, `db += Σ_rows dy`, and, when `dx` is given,
/// `dx ← dy · wᵀ` (or `+=` with `accumulate_dx`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn linear_backward(
    dy: &[f32],
    x: &[f32],
    w: &[f32],
    dw: &mut [f32],
    db: &mut [f32],
    dx: Option<(&mut [f32], bool)>,
    rows: usize,
    i: usize,
    o: usize,
) {
    matmul(dw, x, dy, i, rows, o, true, false, true);
    for row in dy[..rows * o].chunks_exact(o) {
        for (g, &d) in db.iter_mut().zip(row) {
            *g += d;
        }
    }
    if let Some((dx, acc)) = dx {
        matmul(dx, dy, w, rows, o, i, false, true, acc);
    }
}

/// Adds the eight partial sums pairwise.
#[inline(always)]
fn reduce8(acc: [f32; 8]) -> f32 {
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]))
}

/// `Σ a·b` with eight partial sums, which the compiler keeps in one vector register (a single
/// running sum must stay sequential: float addition is not associative).
#[inline(always)]
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    let n = a.len().min(b.len());
    let (ca, cb) = (a[..n].chunks_exact(8), b[..n].chunks_exact(8));
    let tail: f32 = ca.remainder().iter().zip(cb.remainder()).map(|(x, y)| x * y).sum();
    let mut acc = [0.0f32; 8];
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    reduce8(acc) + tail
}

/// `Σ a·b·c`, as [`dot`].
#[inline(always)]
pub fn dot3(a: &[f32], b: &[f32], c: &[f32]) -> f32 {
    let n = a.len().min(b.len()).min(c.len());
    let (ca, cb, cc) = (a[..n].chunks_exact(8), b[..n].chunks_exact(8), c[..n].chunks_exact(8));
    let tail: f32 = ca.remainder().iter().zip(cb.remainder()).zip(cc.remainder()).map(|((x, y), z)| x * y * z).sum();
    let mut acc = [0.0f32; 8];
    for ((x, y), z) in ca.zip(cb).zip(cc) {
        for k in 0..8 {
            acc[k] += x[k] * y[k] * z[k];
        }
    }
    reduce8(acc) + tail
}

/// `Σ x` and `Σ (x − m)²` for the `m` the first gives, as [`dot`].
#[inline(always)]
fn mean_var(x: &[f32]) -> (f32, f32) {
    let c = x.chunks_exact(8);
    let tail: f32 = c.remainder().iter().sum();
    let mut acc = [0.0f32; 8];
    for v in c {
        for k in 0..8 {
            acc[k] += v[k];
        }
    }
    let mean = (reduce8(acc) + tail) / x.len() as f32;
    let c = x.chunks_exact(8);
    let tail: f32 = c.remainder().iter().map(|&v| (v - mean) * (v - mean)).sum();
    let mut acc = [0.0f32; 8];
    for v in c {
        for k in 0..8 {
            acc[k] += (v[k] - mean) * (v[k] - mean);
        }
    }
    (mean, (reduce8(acc) + tail) / x.len() as f32)
}

/// burn's `LayerNorm` epsilon.
pub const LN_EPS: f32 = 1e-5;

/// Layer normalisation of each `d`-wide row: `y = (x − μ)/sqrt(σ² + ε)·γ + β` with the biased
/// variance. Keeps `xhat` and `1/sqrt(σ² + ε)` for the backward pass.
#[inline(always)]
pub fn layer_norm(y: &mut [f32], xhat: &mut [f32], rstd: &mut [f32], x: &[f32], gamma: &[f32], beta: &[f32], d: usize) {
    let rows = rstd.len();
    for r in 0..rows {
        let xr = &x[r * d..(r + 1) * d];
        let (mean, var) = mean_var(xr);
        let rs = 1.0 / (var + LN_EPS).sqrt();
        rstd[r] = rs;
        let (hr, yr) = (&mut xhat[r * d..(r + 1) * d], &mut y[r * d..(r + 1) * d]);
        for e in 0..d {
            let h = (xr[e] - mean) * rs;
            hr[e] = h;
            yr[e] = h * gamma[e] + beta[e];
        }
    }
}

/// Gradient of [`layer_norm`]: `dgamma += Σ dy·x̂`, `dbeta += Σ dy`, and
/// `dx (+)= rstd·(g − mean(g) − x̂·mean(g·x̂))` with `g = dy·γ`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn layer_norm_backward(
    dx: &mut [f32],
    accumulate: bool,
    dy: &[f32],
    xhat: &[f32],
    rstd: &[f32],
    gamma: &[f32],
    dgamma: &mut [f32],
    dbeta: &mut [f32],
    d: usize,
) {
    for (r, &rs) in rstd.iter().enumerate() {
        let (dyr, hr) = (&dy[r * d..(r + 1) * d], &xhat[r * d..(r + 1) * d]);
        for e in 0..d {
            dgamma[e] += dyr[e] * hr[e];
            dbeta[e] += dyr[e];
        }
        let mean_g = dot(dyr, &gamma[..d]) / d as f32;
        let mean_gh = dot3(dyr, &gamma[..d], hr) / d as f32;
        let dxr = &mut dx[r * d..(r + 1) * d];
        for e in 0..d {
            let v = rs * (dyr[e] * gamma[e] - mean_g - hr[e] * mean_gh);
            if accumulate {
                dxr[e] += v;
            } else {
                dxr[e] = v;
            }
        }
    }
}

const FRAC_1_SQRT_2: f32 = std::f32::consts::FRAC_1_SQRT_2;
/// `1/sqrt(2π)`.
const INV_SQRT_2PI: f32 = 0.398_942_3;

/// `erf(x)` as the rational function `x·P(x²)/Q(x²)` on `[−4, 4]` (Eigen's
/// `generic_fast_erf_float`: 6.5e-8 from the true erf in exact arithmetic; evaluated in `f32`
/// it stays within 5e-7 of libm's `erff`, a few `f32` steps near ±1, tested below). Unlike a libm call it has no branches or table lookups, so a loop of it
/// vectorises.
#[inline(always)]
// The coefficients as published, although f32 holds fewer digits.
#[allow(clippy::excessive_precision)]
pub fn erf(x: f32) -> f32 {
    const A: [f32; 7] = [
        -2.726_142_2e-10,
        2.770_681_4e-8,
        -2.101_024e-6,
        -5.692_506_4e-5,
        -7.349_906_3e-4,
        -2.954_6e-3,
        -1.609_603_3e-2,
    ];
    const B: [f32; 5] = [-1.456_607_2e-5, -2.133_740_6e-4, -1.682_827e-3, -7.373_329e-3, -1.426_474e-2];
    let x = x.clamp(-4.0, 4.0);
    let x2 = x * x;
    x * horner(&A, x2) / horner(&B, x2)
}

/// `eˣ` by Cephes' `expf` (S. L. Moshier, Cephes Math Library, `expf.c`; the form Eigen's
/// `pexp_float` and the `sse_mathfun` SIMD ports use): `x = n·ln2 + r` with `n` rounded to
/// nearest (an add and subtract of 1.5·2²³, no `floor` call), `ln2` split in two so `r` is
/// exact, `|r| ≤ ln2/2`, then `eʳ ≈ 1 + r + r²·P(r)` with a degree-5 `P`, scaled by `2ⁿ` built in
/// the exponent bits. No branch or table, so a loop of it vectorises, and plain `f32` `·`/`+`
/// only (no `mul_add`), so every vector width rounds it alike.
///
/// Bounds (tested densely in this module): relative error against libm's `expf` at most
/// 2.5e-7 (about two `f32` steps) on `[−87.33, 88.37]`. Below `ln(f32::MIN_POSITIVE) = −87.3365`
/// it returns exactly 0 (libm goes on into subnormals, below 1.2e-38 in absolute value), above
/// `88.376` it returns `e^88.376` (finite, where libm overflows to ∞; no caller passes a
/// positive argument: softmax's are `≤ 0`, GELU's and tanh's too). NaN in gives NaN out.
#[inline(always)]
#[allow(clippy::excessive_precision)]
pub fn exp(x: f32) -> f32 {
    const LO: f32 = -87.336_54;
    const HI: f32 = 88.376_26;
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const C1: f32 = 0.693_359_375;
    const C2: f32 = -2.121_944_4e-4;
    const ROUND: f32 = 12_582_912.0; // 1.5·2²³: adding and subtracting it rounds to an integer
    const P: [f32; 6] = [
        1.987_569_15e-4,
        1.398_199_950_7e-3,
        8.333_451_907_3e-3,
        4.166_579_589_4e-2,
        1.666_666_545_9e-1,
        5.000_000_120_1e-1,
    ];
    let xc = x.clamp(LO, HI);
    let n = (xc * LOG2E + ROUND) - ROUND;
    let r = xc - n * C1 - n * C2;
    let e = horner(&P, r) * (r * r) + r + 1.0;
    let scale = f32::from_bits(((n as i32 + 127) as u32) << 23);
    let y = e * scale;
    if x < LO {
        0.0
    } else {
        y
    }
}

/// `tanh(x)` as Eigen's `generic_fast_tanh_float`: `x·P(x²)/Q(x²)` (degree 13/6 rational,
/// the coefficients also in ONNX Runtime's MLAS `tanh.cpp`), the input clamped to
/// `±7.905311`, where the rational rounds to `±1`. Odd bit for bit, no branch or table, plain
/// `f32` `·`/`+`/`÷` (no `mul_add`), so it vectorises and rounds alike at every vector width.
///
/// Bounds (tested below): within 6e-7 of libm's `tanhf` on all of `f32` (a few `f32` steps near
/// ±1; relative error at most 5e-7, 4.2e-7 measured), `|tanh(x)| ≤ 1`, and exactly `±1` from `|x| ≥ 7.905311` on
/// (for ±∞ too). NaN in gives NaN out.
#[inline(always)]
#[allow(clippy::excessive_precision)]
pub fn tanh(x: f32) -> f32 {
    const CLAMP: f32 = 7.905_311_107_635_498_05;
    const A: [f32; 7] = [
        -2.760_768_477_423_55e-16,
        2.000_187_904_824_77e-13,
        -8.604_671_522_137_35e-11,
        5.122_297_090_371_14e-8,
        1.485_722_357_179_79e-5,
        6.372_619_288_754_36e-4,
        4.893_524_558_917_86e-3,
    ];
    const B: [f32; 4] =
        [1.198_258_394_667_02e-6, 1.185_347_056_866_54e-4, 2.268_434_632_439_00e-3, 4.893_525_185_543_85e-3];
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    (x * horner(&A, x2) / horner(&B, x2)).clamp(-1.0, 1.0)
}

/// The polynomial with coefficients `c` (highest degree first) at `x`, by Horner's rule in plain
/// `f32` (no fused multiply-add), so every vector width rounds it alike.
#[inline(always)]
fn horner(c: &[f32], x: f32) -> f32 {
    c[1..].iter().fold(c[0], |p, &k| p * x + k)
}

/// `row ← softmax(row)` in three passes over the contiguous row: the maximum, `exp(v − max)`
/// with its sum, the division. The max and the sum each run in eight partial lanes added in a
/// fixed order (as [`dot`]), so they vectorise and give the same bits at every vector width.
#[inline(always)]
pub fn softmax(row: &mut [f32]) {
    let c = row.chunks_exact(8);
    let mut mx = c.remainder().iter().fold(f32::NEG_INFINITY, |m, &v| m.max(v));
    let mut lanes = [f32::NEG_INFINITY; 8];
    for v in c {
        for k in 0..8 {
            lanes[k] = lanes[k].max(v[k]);
        }
    }
    for l in lanes {
        mx = mx.max(l);
    }
    let mut acc = [0.0f32; 8];
    let mut c = row.chunks_exact_mut(8);
    for v in &mut c {
        for k in 0..8 {
            v[k] = exp(v[k] - mx);
            acc[k] += v[k];
        }
    }
    let mut tail = 0.0f32;
    for v in c.into_remainder() {
        *v = exp(*v - mx);
        tail += *v;
    }
    let sum = reduce8(acc) + tail;
    for v in row.iter_mut() {
        *v /= sum;
    }
}

/// Exact-form GELU `x·Φ(x)`, `Φ(x) = (1 + erf(x/√2))/2`, as burn's (which calls libm's `erf`).
#[inline(always)]
pub fn gelu(x: f32) -> f32 {
    x * 0.5 * (1.0 + erf(x * FRAC_1_SQRT_2))
}

/// GELU of every element of `x` into `act`, and its derivative `Φ(x) + x·φ(x)` into `dact`.
/// Three passes, each of which vectorises (no libm call: [`erf`] and [`exp`] are polynomials).
#[inline(always)]
pub fn gelu_rows(x: &[f32], act: &mut [f32], dact: &mut [f32]) {
    for (a, &v) in act.iter_mut().zip(x) {
        *a = 0.5 * (1.0 + erf(v * FRAC_1_SQRT_2));
    }
    for ((d, &a), &v) in dact.iter_mut().zip(act.iter()).zip(x) {
        *d = a + v * INV_SQRT_2PI * exp(-0.5 * v * v);
    }
    for (a, &v) in act.iter_mut().zip(x) {
        *a *= v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(a: &[f32], b: &[f32], m: usize, k: usize, n: usize) -> Vec<f32> {
        let mut c = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                c[i * n + j] = (0..k).map(|p| a[i * k + p] * b[p * n + j]).sum();
            }
        }
        c
    }

    fn transpose(a: &[f32], rows: usize, cols: usize) -> Vec<f32> {
        let mut t = vec![0.0; a.len()];
        for r in 0..rows {
            for c in 0..cols {
                t[c * rows + r] = a[r * cols + c];
            }
        }
        t
    }

    #[test]
    fn matmul_matches_the_triple_loop_for_every_transpose() {
        let (m, k, n) = (7, 5, 3);
        let a: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.91).cos()).collect();
        let want = naive(&a, &b, m, k, n);
        let at = transpose(&a, m, k);
        let bt = transpose(&b, k, n);
        for (ta, tb) in [(false, false), (true, false), (false, true), (true, true)] {
            let mut c = vec![1.0; m * n];
            let (aa, bb) = (if ta { &at } else { &a }, if tb { &bt } else { &b });
            matmul(&mut c, aa, bb, m, k, n, ta, tb, false);
            for (x, y) in c.iter().zip(&want) {
                assert!((x - y).abs() < 1e-5, "ta {ta} tb {tb}: {x} vs {y}");
            }
            matmul(&mut c, aa, bb, m, k, n, ta, tb, true);
            for (x, y) in c.iter().zip(&want) {
                assert!((x - 2.0 * y).abs() < 2e-5);
            }
        }
    }

    #[test]
    fn erf_matches_libm_to_f32_rounding() {
        let mut worst = 0.0f32;
        for i in -60_000..=60_000 {
            let x = i as f32 * 1e-4;
            worst = worst.max((erf(x) - libm::erff(x)).abs());
        }
        assert!(worst <= 5e-7, "erf differs from libm by {worst:e}");
        assert_eq!(erf(9.0), erf(4.0));
        assert!((erf(4.0) - 1.0).abs() <= 5e-7);
        assert_eq!(erf(-1.3), -erf(1.3), "erf is odd");
    }

    #[test]
    fn gelu_rows_give_gelu_and_its_derivative() {
        let x: Vec<f32> = (-40..40).map(|i| i as f32 * 0.1).collect();
        let (mut act, mut dact) = (vec![0.0; x.len()], vec![0.0; x.len()]);
        gelu_rows(&x, &mut act, &mut dact);
        for (i, &v) in x.iter().enumerate() {
            assert!((act[i] - gelu(v)).abs() < 1e-6);
            let h = 1e-2f32;
            let fd = (gelu(v + h) - gelu(v - h)) / (2.0 * h);
            assert!((fd - dact[i]).abs() < 2e-3, "x {v}: {fd} vs {}", dact[i]);
        }
        assert_eq!(gelu(0.0), 0.0);
        assert!((gelu(3.0) - 3.0 * 0.998_650_1).abs() < 1e-5);
    }

    #[test]
    fn exp_matches_libm_within_its_bound() {
        let mut worst = 0.0f64;
        let mut at = 0.0f32;
        let (lo, hi) = (-87.33f32, 88.37f32);
        let n = 2_000_000;
        for i in 0..=n {
            let x = lo + (hi - lo) * (i as f32 / n as f32);
            let (got, want) = (exp(x) as f64, libm::expf(x) as f64);
            let rel = ((got - want) / want).abs();
            if rel > worst {
                (worst, at) = (rel, x);
            }
        }
        // The range softmax and GELU use, finely.
        for i in 0..=1_000_000 {
            let x = -(i as f32) * 2e-5;
            let (got, want) = (exp(x) as f64, libm::expf(x) as f64);
            worst = worst.max(((got - want) / want).abs());
        }
        assert!(worst <= 2.5e-7, "exp: relative error {worst:e} at {at}");
        assert_eq!(exp(0.0), 1.0);
        for x in [-87.34f32, -88.0, -88.7, -103.0, -1e4, -1e30, f32::NEG_INFINITY, f32::MIN] {
            assert_eq!(exp(x), 0.0, "exp({x}) underflows to 0");
        }
        assert!(exp(-87.33) > 0.0 && exp(-87.33).is_normal());
        for x in [88.37f32, 88.5, 100.0, 1e30, f32::INFINITY, f32::MAX] {
            let y = exp(x);
            assert!(y.is_finite() && y > 1e38, "exp({x}) = {y}");
        }
        assert!(exp(f32::NAN).is_nan());
    }

    #[test]
    fn tanh_matches_libm_within_its_bound() {
        let mut worst = 0.0f32;
        let mut worst_rel = 0.0f64;
        for i in -2_000_000..=2_000_000 {
            let x = i as f32 * 5e-6;
            let (got, want) = (tanh(x), libm::tanhf(x));
            worst = worst.max((got - want).abs());
            if x != 0.0 {
                worst_rel = worst_rel.max(((got as f64 - want as f64) / want as f64).abs());
            }
            assert!(got.abs() <= 1.0);
        }
        for i in -1_000_000..=1_000_000 {
            let x = i as f32 * 2e-5;
            worst = worst.max((tanh(x) - libm::tanhf(x)).abs());
        }
        assert!(worst <= 6e-7, "tanh differs from libm by {worst:e}");
        assert!(worst_rel <= 5e-7, "tanh: relative error {worst_rel:e}");
        for x in [7.905_312f32, 8.0, 9.0, 20.0, 1e4, 1e30, f32::MAX, f32::INFINITY] {
            assert_eq!(tanh(x), 1.0, "tanh({x}) saturates");
            assert_eq!(tanh(-x), -1.0, "tanh(-{x}) saturates");
        }
        assert_eq!(tanh(0.0), 0.0);
        assert_eq!(tanh(-0.7), -tanh(0.7), "tanh is odd");
        assert!(tanh(f32::NAN).is_nan());
    }

    #[test]
    fn softmax_sums_to_one_and_matches_the_libm_form() {
        for n in [1usize, 3, 8, 9, 16, 17, 33] {
            let mut row: Vec<f32> = (0..n).map(|i| ((i * 7) as f32 * 0.61).sin() * 6.0).collect();
            row[n / 2] = -200.0;
            let mx = row.iter().fold(f32::NEG_INFINITY, |m, &v| m.max(v));
            let e: Vec<f64> = row.iter().map(|&v| ((v - mx) as f64).exp()).collect();
            let sum: f64 = e.iter().sum();
            softmax(&mut row);
            for (p, w) in row.iter().zip(&e) {
                assert!((*p as f64 - w / sum).abs() < 1e-6, "n {n}: {p} vs {}", w / sum);
            }
            assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-5);
        }
    }
}
