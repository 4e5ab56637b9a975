//! The losses of one minibatch segment and their gradients with respect to the networks'
//! outputs, on plain slices: the same formulas as [`crate::ppo::loss`],
//! [`crate::nets::PolicyNet::log_prob`] and [`crate::imitation`]'s behaviour cloning,
//! differentiated by hand.

use crate::config::CycleClip;
use crate::nets::policy::LN_2PI;
use crate::ppo::loss::{clip_signs, kept_log_ratio};

/// The actor's part of a segment: its inputs, borrowed from the episode.
#[derive(Debug, Clone, Copy)]
pub struct ActorTargets<'a> {
    /// Sampled actions, `len × d_action`.
    pub actions: &'a [f32],
    /// `log π_old`.
    pub logp_old: &'a [f64],
    /// Actor advantages.
    pub adv: &'a [f64],
    /// Upper clip bounds `1 + ε⁺_t`.
    pub upper: &'a [f64],
    /// Lower clip ε.
    pub clip_eps: f64,
    /// Cycle loss `(ε_p, α)` with the cycle length, when on.
    pub cycle: Option<(f64, f64, usize)>,
    /// The cycle loss's trust region.
    pub cycle_clip: CycleClip,
    /// Entropy bonus coefficient.
    pub entropy_coef: f64,
}

/// What the actor's loss gives back.
#[derive(Debug, Clone, Default)]
pub struct ActorOutcome {
    /// Loss values.
    pub actor: f64,
    /// Step surrogate.
    pub step: f64,
    /// Cycle surrogate.
    pub cycle: Option<f64>,
    /// `log ρ_t` as the f32 pass computed it, widened.
    pub log_ratio: Vec<f64>,
}

/// `log N(a; μ, σ²)` summed over the `k = log_std.len()` components of each row, in `f32` and in
/// the order [`crate::nets::PolicyNet::log_prob`] evaluates it; `z` receives `(a − μ)/σ`.
pub fn log_prob(mean: &[f32], log_std: &[f32], actions: &[f32], z: &mut [f32]) -> Vec<f32> {
    let k = log_std.len();
    let half_ln_2pi = (0.5 * LN_2PI) as f32;
    (0..mean.len() / k)
        .map(|i| {
            let mut lp = 0.0f32;
            for c in 0..k {
                let zz = (actions[i * k + c] - mean[i * k + c]) / log_std[c].exp();
                z[i * k + c] = zz;
                lp += zz * zz * -0.5 - log_std[c] - half_ln_2pi;
            }
            lp
        })
        .collect()
}

/// Gaussian log-densities, the actor loss, and its gradients: `d_mean` (`len × k`, overwritten)
/// with respect to the means and `d_log_std` (`k`, accumulated) with respect to `log σ`.
pub fn actor_loss(
    mean: &[f32],
    log_std: &[f32],
    t: &ActorTargets<'_>,
    d_mean: &mut [f32],
    d_log_std: &mut [f32],
) -> ActorOutcome {
    let k = log_std.len();
    let n = t.logp_old.len();
    let mut z = vec![0.0f32; n * k];
    let logp = log_prob(mean, log_std, t.actions, &mut z);
    let log_ratio: Vec<f64> = logp.iter().zip(t.logp_old).map(|(&lp, &old)| f64::from(lp - old as f32)).collect();
    // dL/dlogp_t of the step surrogate, −mean_t min(ρA, clip(ρ)A).
    let lo = 1.0 - t.clip_eps;
    let mut step = 0.0;
    let mut g = vec![0.0f64; n];
    for i in 0..n {
        let rho = f64::from((log_ratio[i] as f32).exp());
        let (a, up) = (t.adv[i], f64::from(t.upper[i] as f32));
        let clipped = rho.max(f64::from(lo as f32)).min(up);
        step += (rho * a).min(clipped * a);
        let held = (a > 0.0 && rho > up) || (a < 0.0 && rho < f64::from(lo as f32));
        if !held {
            g[i] = -a * rho / n as f64;
        }
    }
    let step = -step / n as f64;
    let (mut actor, cycle) = match t.cycle {
        Some((eps_p, alpha, period)) if period > 0 && n >= period => {
            for v in &mut g {
                *v *= alpha;
            }
            let cycles = n / period;
            let signs = clip_signs(t.cycle_clip, &t.adv[..cycles * period], period);
            let mut l_cyc = 0.0;
            for p in 0..cycles {
                let range = p * period..(p + 1) * period;
                let mean_adv = t.adv[range.clone()].iter().sum::<f64>() / period as f64;
                let kept: Vec<(f64, bool)> =
                    range.clone().map(|i| kept_log_ratio(t.cycle_clip, log_ratio[i], signs[i], eps_p)).collect();
                let rho = (kept.iter().map(|k| k.0).sum::<f64>() / period as f64).exp();
                l_cyc += rho * mean_adv;
                for (i, &(_, pulls)) in range.zip(&kept) {
                    if pulls {
                        g[i] -= (1.0 - alpha) * mean_adv * rho / (period * cycles) as f64;
                    }
                }
            }
            let l_cyc = -l_cyc / cycles as f64;
            (alpha * step + (1.0 - alpha) * l_cyc, Some(l_cyc))
        }
        _ => (step, None),
    };
    if t.entropy_coef != 0.0 {
        let entropy: f64 = log_std.iter().map(|&l| f64::from(l) + 0.5 * (LN_2PI + 1.0)).sum();
        actor -= t.entropy_coef * entropy;
        for d in d_log_std.iter_mut() {
            *d -= t.entropy_coef as f32;
        }
    }
    // Through log π: ∂logp/∂μ = z/σ, ∂logp/∂log σ = z² − 1.
    for i in 0..n {
        for c in 0..k {
            let zz = z[i * k + c];
            d_mean[i * k + c] = (g[i] * f64::from(zz / log_std[c].exp())) as f32;
            d_log_std[c] += (g[i] * f64::from(zz * zz - 1.0)) as f32;
        }
    }
    ActorOutcome { actor, step, cycle, log_ratio }
}

/// `mean((v − R)²)` and its gradient `2(v − R)/n` into `d_value`.
pub fn value_loss(value: &[f32], returns: &[f64], d_value: &mut [f32]) -> f64 {
    let n = returns.len();
    let mut l = 0.0;
    for i in 0..n {
        let e = value[i] - returns[i] as f32;
        l += f64::from(e * e);
        d_value[i] = 2.0 * e / n as f32;
    }
    l / n as f64
}

/// `mean((μ − a)²)` over every component of every row, the behaviour-cloning loss of
/// [`crate::imitation`], and its gradient `2(μ − a)/n` (`n = mean.len()`) into `d_mean`. The
/// mean action alone: the log-std is no input, so it gets no gradient and keeps its value.
pub fn mean_action_loss(mean: &[f32], actions: &[f32], d_mean: &mut [f32]) -> f64 {
    let n = actions.len();
    let mut l = 0.0;
    for i in 0..n {
        let e = mean[i] - actions[i];
        l += f64::from(e * e);
        d_mean[i] = 2.0 * e / n as f32;
    }
    l / n as f64
}
