//! The actor's surrogate losses: the step-wise clipped surrogate with a per-step upper bound,
//! and the paper's cycle-wise geometric surrogate.
//!
//! **Step surrogate.** With `ρ_t = π_θ(a_t|s_t)/π_old(a_t|s_t)` and a per-step upper bound
//! `1 + ε⁺_t` ([`upper_bounds`]):
//! `L_step = −mean_t min(ρ_t A_t, clip(ρ_t, 1 − ε, 1 + ε⁺_t) A_t)`. With `ε⁺_t = ε` everywhere
//! this is PPO's clipped surrogate.
//!
//! **Cycle surrogate.** A cycle `p` of `H` steps has the geometric ratio
//! `ρ̃_p = exp(mean_{t∈p} k_t)` and `L_cyc = −mean_p(ρ̃_p · Ā_p)`, `Ā_p = mean_{t∈p} A_t`,
//! where `k_t` is the step's log-ratio `x_t = log ρ_t` inside the trust region
//! [`CycleClip`] names ([`kept_log_ratio`]):
//!
//! - `two_sided`: `k_t = clip(x_t, −ε_p, ε_p)`, whose gradient is the paper's printed one,
//!   `−E_p[Ā_p ρ̃_p (1/H) Σ_t 1{|ι_t| ≤ ε_p} ∇log π_t]` with `ι_t = sign(A_t) x_t`: a step
//!   stops pulling once it moved by more than `ε_p` either way. The value equals the paper's
//!   `ρ̃_p` while no step has `ι_t < −ε_p`.
//! - `cycle_sign`: `k_t = S_p·min(S_p x_t, ε_p)` with `S_p = sign(Ā_p)`, GMPO's token clip with
//!   one sign per sequence (its advantages are per sequence): a step is held once it moved by
//!   `ε_p` the way the cycle's advantage pushes it; moved the other way it still pulls back.
//! - `literal`: `k_t = s_t·min(s_t x_t, ε_p)` with `s_t = sign(A_t)`, the paper's formula for
//!   `ρ̃_p` as printed (`min(ι, clip(ι, −ε, ε))` is `min(ι, ε)`). The gradient pushes every step
//!   the way `Ā_p` says, but a step is held only by its *own* sign: one whose sign differs from
//!   `Ā_p`'s moves away from its clip and is never held.
//!
//! Whenever every `|x_t| < ε_p` the three agree: `ρ̃_p` is the geometric mean of the cycle's
//! ratios and `−∇L_cyc · Σ_t ∇log ρ_t = ρ̃_p Ā_p ‖Σ_t ∇log ρ_t‖²/H` has the sign of `Ā_p`.
//!
//! Cycles tile the sequence from its first step; a trailing partial cycle is left out of
//! `L_cyc` (it still enters `L_step`).

use crate::config::{CycleClip, StepClip};
use burn::tensor::{Device, Tensor, TensorData};

/// Per-step upper clip bounds `1 + ε⁺_t` for the step surrogate.
///
/// `conditional` widens to `1 + ε_hi` exactly where `adv_r[t] > 0`, `adv_c[i][t] ≤ 0` for
/// *every* constraint `i` given, and `episode ≥ ep_warm`: a step is let move further only when
/// it helps the reward and harms no constraint (the trainer passes the constraints whose limit
/// can bind; with the single lift constraint this is the paper's rule). `fixed_high` widens
/// everywhere; `symmetric` nowhere.
pub fn upper_bounds(
    clip: StepClip,
    eps: f64,
    eps_hi: f64,
    episode: u64,
    ep_warm: u64,
    adv_r: &[f64],
    adv_c: &[&[f64]],
) -> Vec<f64> {
    adv_r
        .iter()
        .enumerate()
        .map(|(t, &ar)| {
            let wide = match clip {
                StepClip::Symmetric => false,
                StepClip::FixedHigh => true,
                StepClip::Conditional => ar > 0.0 && adv_c.iter().all(|ac| ac[t] <= 0.0) && episode >= ep_warm,
            };
            1.0 + if wide { eps_hi } else { eps }
        })
        .collect()
}

/// A 1-D `f32` tensor of `values` on `device` (no gradient).
pub fn constant(values: &[f64], device: &Device) -> Tensor<1> {
    let v: Vec<f32> = values.iter().map(|&x| x as f32).collect();
    Tensor::from_data(TensorData::new(v, [values.len()]), device)
}

/// `L_step` (a one-element tensor).
///
/// # Shapes
/// `logp_new` (tracked), `logp_old`, `adv`, `upper`: `[N]`.
pub fn step_surrogate(
    logp_new: Tensor<1>,
    logp_old: Tensor<1>,
    adv: Tensor<1>,
    eps: f64,
    upper: Tensor<1>,
) -> Tensor<1> {
    let ratio = (logp_new - logp_old).exp();
    let clipped = ratio.clone().clamp_min(1.0 - eps).min_pair(upper);
    let unclipped_obj = ratio * adv.clone();
    let clipped_obj = clipped * adv;
    unclipped_obj.min_pair(clipped_obj).mean().neg()
}

/// `L_cyc` over the whole cycles of the sequence, or `None` when it holds no whole cycle.
///
/// # Shapes
/// `logp_new` (tracked), `logp_old`: `[N]`; `adv`: `N` values; `period` = `H`.
pub fn cycle_surrogate(
    logp_new: Tensor<1>,
    logp_old: Tensor<1>,
    adv: &[f64],
    period: usize,
    eps_p: f64,
    form: CycleClip,
) -> Option<Tensor<1>> {
    let n = adv.len();
    if period == 0 || n < period {
        return None;
    }
    let cycles = n / period;
    let used = cycles * period;
    let device = logp_old.device();
    let log_ratio = (logp_new - logp_old).narrow(0, 0, used);
    let kept = match form {
        CycleClip::TwoSided => log_ratio.clamp(-eps_p, eps_p),
        CycleClip::CycleSign | CycleClip::Literal => {
            let sign = constant(&clip_signs(form, &adv[..used], period), &device);
            (log_ratio * sign.clone()).clamp_max(eps_p) * sign
        }
    };
    let rho = kept.reshape([cycles, period]).mean_dim(1).exp(); // [P, 1]
    let mean_adv: Vec<f64> = adv[..used].chunks(period).map(|c| c.iter().sum::<f64>() / period as f64).collect();
    let mean_adv = constant(&mean_adv, &device).reshape([cycles, 1]);
    Some((rho * mean_adv).mean().neg())
}

/// The sign each step's log-ratio is clipped with: `sign(A_t)` (`literal`) or the sign of its
/// cycle's mean advantage (`cycle_sign`); all ones for `two_sided`, which needs none.
pub fn clip_signs(form: CycleClip, adv: &[f64], period: usize) -> Vec<f64> {
    match form {
        CycleClip::TwoSided => vec![1.0; adv.len()],
        CycleClip::Literal => adv.iter().map(|&a| sign(a)).collect(),
        CycleClip::CycleSign => adv
            .chunks(period.max(1))
            .flat_map(|c| {
                let s = sign(c.iter().sum::<f64>() / c.len() as f64);
                std::iter::repeat_n(s, c.len())
            })
            .collect(),
    }
}

/// A step's log-ratio `x` inside the cycle trust region, `k(x)`, and whether it still pulls
/// (`dk/dx = 1`; else 0), for clip sign `s` from [`clip_signs`].
pub fn kept_log_ratio(form: CycleClip, x: f64, s: f64, eps_p: f64) -> (f64, bool) {
    match form {
        CycleClip::TwoSided => (x.clamp(-eps_p, eps_p), x.abs() <= eps_p),
        CycleClip::CycleSign | CycleClip::Literal => ((s * x).min(eps_p) * s, s != 0.0 && s * x < eps_p),
    }
}

/// `sign(a)` with `sign(0) = 0`: the advantage's direction in the cycle surrogate.
pub fn sign(a: f64) -> f64 {
    if a > 0.0 {
        1.0
    } else if a < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Fraction of steps whose ratio lies outside `[1 − ε, upper_t]` (clipped steps).
pub fn clip_fraction(ratio: &[f64], eps: f64, upper: &[f64]) -> f64 {
    if ratio.is_empty() {
        return 0.0;
    }
    let n = ratio.iter().zip(upper).filter(|(&r, &u)| r < 1.0 - eps || r > u).count();
    n as f64 / ratio.len() as f64
}

/// Mean of the low-variance KL estimator `(ρ − 1) − log ρ` (Schulman's `k3`).
pub fn approx_kl(log_ratio: &[f64]) -> f64 {
    if log_ratio.is_empty() {
        return 0.0;
    }
    log_ratio.iter().map(|&l| l.exp() - 1.0 - l).sum::<f64>() / log_ratio.len() as f64
}
