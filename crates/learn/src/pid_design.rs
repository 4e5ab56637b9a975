//! Sizing the PID multiplier's gains to the plant it controls, by a stated procedure.
//!
//! The plant is everything between λ and the next episode's average cost `J_C`: the advantage
//! `Ā^r − λĀ^c`, the PPO update and the rollout. It is measured, not assumed:
//!
//! 1. **Step response.** Train the same method from the same start with λ held fixed at two
//!    levels `λ_lo < λ_hi`, on the same seeds (so both runs of a seed share their start and
//!    their episodes' env seeds). The difference of their cost curves, averaged over the seeds,
//!    is the response to a step of `λ_hi − λ_lo` at episode 0, with the part both runs share
//!    (the reward's own pull) cancelled.
//! 2. **Model.** The steady difference (mean over the last quarter) over the step gives the
//!    gain `K` (N of cost per unit λ, negative); a least-squares fit of a first-order lag with
//!    dead time, `Δ(k) = ΔJ·(1 − exp(−(k − θ)/T))`, gives the lag `T` and the delay `θ`
//!    (episodes) ([`fit_fopdt`]).
//! 3. **Noise.** The episode-to-episode noise `σ` of `J_C` at fixed λ, from first differences
//!    over the second half of every run (`sd(ΔJ)/√2` is the white part, free of slow drift).
//! 4. **Gains** ([`design`]): Skogestad's SIMC rules for a PI controller on that model, with
//!    his recommended closed-loop time constant `τ_c = θ'` ("tight control with good
//!    robustness"), where the effective dead time `θ'` is the plant's plus the lag of the
//!    positional PID's error filter (an EMA of factor α_p lags by `−1/ln α_p` episodes). Then
//!    `K_P = T / (|K| (τ_c + θ'))`, `τ_I = min(T, 4(τ_c + θ'))`, `K_I = K_P / τ_I` per episode.
//!    SIMC gives a first-order plant no derivative; Stooke et al.'s one-sided derivative of the
//!    cost is kept as damping of cost rises, with `K_D` the largest gain whose answer to the
//!    measured noise is no larger than the proportional term's ([`noise_gains`]).
//! 5. **Margin.** A run that holds its cost at `d − δ` still shows `d` exceeded in a single
//!    evaluation whenever that evaluation's scatter reaches δ. With the spread `s` of the
//!    mean-action evaluations of a settled run, `δ = s` makes a final snapshot exceed `d` about
//!    one time in six ([`Design::margin`]).
//!
//! `safeswim pid-plant` runs the whole procedure (on the simulator, or on the runs a rig
//! produced) and prints the gains; docs/decisions.md records the measurement behind the
//! defaults.

use serde::{Deserialize, Serialize};

/// A first-order-plus-dead-time model of the cost's answer to λ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Fopdt {
    /// Steady change of the cost per unit λ (N per unit λ).
    pub gain: f64,
    /// Lag T (episodes).
    pub lag: f64,
    /// Dead time θ (episodes).
    pub delay: f64,
    /// RMS residual of the fit (N).
    pub rms_residual: f64,
}

/// The step response `Δ(k)` of a model with steady value `delta` (N) at episode `k`.
fn response(delta: f64, lag: f64, delay: f64, k: f64) -> f64 {
    if k <= delay {
        0.0
    } else {
        delta * (1.0 - (-(k - delay) / lag).exp())
    }
}

/// Fits [`Fopdt`] to the step response `diff` (cost difference per episode, N) of a step of
/// `step` in λ at episode 0: the steady value is the mean of the last quarter, the lag and the
/// delay minimise the squared error on a grid (delay 0 to an eighth of the record in steps of
/// 1, lag 1 to half the record in steps of 0.5). `None` for fewer than 8 episodes or a zero step.
pub fn fit_fopdt(diff: &[f64], step: f64) -> Option<Fopdt> {
    let n = diff.len();
    if n < 8 || step == 0.0 || !diff.iter().all(|v| v.is_finite()) {
        return None;
    }
    let tail = &diff[n - n / 4..];
    let delta = tail.iter().sum::<f64>() / tail.len() as f64;
    let sse = |lag: f64, delay: f64| -> f64 {
        diff.iter().enumerate().map(|(k, &y)| (y - response(delta, lag, delay, k as f64)).powi(2)).sum()
    };
    let mut best = (f64::INFINITY, 1.0, 0.0);
    for delay in 0..=n / 8 {
        let mut lag = 1.0;
        while lag <= (n / 2) as f64 {
            let e = sse(lag, delay as f64);
            if e < best.0 {
                best = (e, lag, delay as f64);
            }
            lag += 0.5;
        }
    }
    let (e, lag, delay) = best;
    Some(Fopdt { gain: delta / step, lag, delay, rms_residual: (e / n as f64).sqrt() })
}

/// The white part of a record's episode-to-episode noise: `sd(x_k − x_{k−1}) / √2` (a slow
/// drift barely moves it). NaN for fewer than 3 values.
pub fn white_noise_sd(x: &[f64]) -> f64 {
    if x.len() < 3 {
        return f64::NAN;
    }
    let d: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let var = d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (d.len() - 1) as f64;
    (var / 2.0).sqrt()
}

/// How much of a white noise of unit sd reaches λ through each term before its gain, for the
/// positional form's filters: `(P, D)` with `P` the EMA of factor `alpha_p`,
/// `sd = √((1 − α)/(1 + α))`, and `D = max(0, C_k − C_{k−m})` of the cost EMA `C` (factor
/// `alpha_d`, delay `m`), `sd = sd(C_k − C_{k−m}) · √(1/2 − 1/(2π))` (the sd of a half-normal
/// variable's positive part) with `var(C_k − C_{k−m}) = 2 var(C)(1 − α_d^m)`.
pub fn noise_gains(alpha_p: f64, alpha_d: f64, d_delay: usize) -> (f64, f64) {
    let ema_sd = |a: f64| ((1.0 - a) / (1.0 + a)).sqrt();
    let p = ema_sd(alpha_p);
    let diff_sd = (2.0 * ema_sd(alpha_d).powi(2) * (1.0 - alpha_d.powi(d_delay as i32))).sqrt();
    let d = diff_sd * (0.5 - 0.5 / std::f64::consts::PI).sqrt();
    (p, d)
}

/// What the procedure measured and the gains it gives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Design {
    /// The plant model.
    pub plant: Fopdt,
    /// White episode-to-episode noise of the training cost at fixed λ (N).
    pub noise_sd: f64,
    /// Pooled spread of the mean-action evaluations over the last evaluations of each run (N).
    pub eval_spread: f64,
    /// The EMA lag added to the dead time (episodes).
    pub filter_lag: f64,
    /// Closed-loop time constant τ_c (episodes).
    pub tau_c: f64,
    /// Integral time τ_I (episodes).
    pub tau_i: f64,
    /// Proportional gain.
    pub kp: f64,
    /// Integral gain per episode.
    pub ki: f64,
    /// Derivative gain.
    pub kd: f64,
    /// λ's jitter from the noise through the P term, `K_P·σ·P-filter`.
    pub lambda_jitter: f64,
    /// The training margin δ of the rule (N).
    pub margin: f64,
}

/// The gains of the procedure for the model `plant`, noise `noise_sd` and evaluation spread
/// `eval_spread`, for the positional form's filters `alpha_p`, `alpha_d`, `d_delay`. `None`
/// for a plant that does not answer λ the way a controller can use (gain ≥ 0).
pub fn design(
    plant: Fopdt,
    noise_sd: f64,
    eval_spread: f64,
    alpha_p: f64,
    alpha_d: f64,
    d_delay: usize,
) -> Option<Design> {
    if !(plant.gain < 0.0 && plant.lag > 0.0) {
        return None;
    }
    let filter_lag = if alpha_p > 0.0 { -1.0 / alpha_p.ln() } else { 0.0 };
    let delay = plant.delay + filter_lag;
    // SIMC's recommended tuning; a plant with no dead time at all gets one episode, the
    // sampling interval of a controller that acts once per episode.
    let tau_c = delay.max(1.0);
    let kp = plant.lag / (plant.gain.abs() * (tau_c + delay));
    let tau_i = plant.lag.min(4.0 * (tau_c + delay));
    let ki = kp / tau_i;
    let (np, nd) = noise_gains(alpha_p, alpha_d, d_delay);
    let kd = if nd > 0.0 { kp * np / nd } else { 0.0 };
    Some(Design {
        plant,
        noise_sd,
        eval_spread,
        filter_lag,
        tau_c,
        tau_i,
        kp,
        ki,
        kd,
        lambda_jitter: kp * noise_sd * np,
        margin: eval_spread,
    })
}

/// Pooled within-run standard deviation of groups of values (each run's last evaluations):
/// `√(Σ (n_i − 1) s_i² / Σ (n_i − 1))`. NaN without two values in any group.
pub fn pooled_sd(groups: &[Vec<f64>]) -> f64 {
    let (mut ss, mut dof) = (0.0, 0usize);
    for g in groups.iter().filter(|g| g.len() >= 2) {
        let m = g.iter().sum::<f64>() / g.len() as f64;
        ss += g.iter().map(|v| (v - m).powi(2)).sum::<f64>();
        dof += g.len() - 1;
    }
    if dof == 0 {
        f64::NAN
    } else {
        (ss / dof as f64).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_recovers_a_known_first_order_lag_with_dead_time() {
        // ΔJ = −0.12 N for a step of 1.0 in λ, T = 23.5, θ = 3; small alternating noise.
        let diff: Vec<f64> =
            (0..400).map(|k| response(-0.12, 23.5, 3.0, k as f64) + if k % 2 == 0 { 0.004 } else { -0.004 }).collect();
        let f = fit_fopdt(&diff, 1.0).unwrap();
        assert!((f.gain + 0.12).abs() < 1e-3, "{f:?}");
        assert!((f.lag - 23.5).abs() <= 1.0, "{f:?}");
        assert!((f.delay - 3.0).abs() <= 1.0, "{f:?}");
        assert!(fit_fopdt(&diff[..5], 1.0).is_none());
    }

    #[test]
    fn simc_gains_by_hand() {
        // K = −0.1 N per unit λ, T = 30, θ = 4; α_p = 0 (no filter lag): τ_c = θ = 4,
        // K_P = 30 / (0.1 · 8) = 37.5, τ_I = min(30, 32) = 30, K_I = 1.25.
        let plant = Fopdt { gain: -0.1, lag: 30.0, delay: 4.0, rms_residual: 0.0 };
        let d = design(plant, 0.05, 0.03, 0.0, 0.0, 1).unwrap();
        assert!((d.kp - 37.5).abs() < 1e-9 && (d.ki - 1.25).abs() < 1e-9 && d.tau_c == 4.0, "{d:?}");
        // A long dead time: τ_I = 4(τ_c + θ) once that is shorter than T. θ = 2, T = 100:
        // K_P = 100 / (0.1 · 4) = 250, τ_I = min(100, 16) = 16.
        let slow = design(Fopdt { lag: 100.0, delay: 2.0, ..plant }, 0.05, 0.03, 0.0, 0.0, 1).unwrap();
        assert!((slow.kp - 250.0).abs() < 1e-9 && (slow.tau_i - 16.0).abs() < 1e-9, "{slow:?}");
        // The EMA's lag joins the dead time: α_p = 0.8 adds −1/ln 0.8 = 4.48 episodes.
        let filtered = design(plant, 0.05, 0.03, 0.8, 0.0, 1).unwrap();
        assert!((filtered.tau_c - (4.0 - 1.0 / 0.8f64.ln())).abs() < 1e-12, "{filtered:?}");
        // Without filters the P term passes the noise whole (sd 1) and D = max(0, Δ) of white
        // noise has sd √2·√(1/2 − 1/2π) = 0.8525: K_D = K_P / 0.8525.
        assert!((d.kd - d.kp / (2.0f64.sqrt() * (0.5 - 0.5 / std::f64::consts::PI).sqrt())).abs() < 1e-9);
        assert_eq!(d.margin, 0.03);
        // A plant whose cost rises with λ cannot be regulated by it.
        assert!(design(Fopdt { gain: 0.1, ..plant }, 0.05, 0.03, 0.8, 0.8, 5).is_none());
    }

    #[test]
    fn noise_through_the_filters_matches_a_long_simulated_record() {
        // White noise through the positional form's filters, against the closed forms.
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (ap, ad, m) = (0.8, 0.8, 5usize);
        let (mut p, mut c) = (0.0, 0.0);
        let mut hist = std::collections::VecDeque::from(vec![0.0; m]);
        let (mut ps, mut ds) = (Vec::new(), Vec::new());
        for k in 0..200_000 {
            let x: f64 = StandardNormal.sample(&mut rng);
            p = ap * p + (1.0 - ap) * x;
            c = ad * c + (1.0 - ad) * x;
            let d = (c - hist.pop_front().unwrap()).max(0.0);
            hist.push_back(c);
            if k > 100 {
                ps.push(p);
                ds.push(d);
            }
        }
        let sd = |v: &[f64]| {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
        };
        let (np, nd) = noise_gains(ap, ad, m);
        assert!((sd(&ps) - np).abs() < 0.01 * np, "P: {} vs {np}", sd(&ps));
        assert!((sd(&ds) - nd).abs() < 0.02 * nd, "D: {} vs {nd}", sd(&ds));
    }

    #[test]
    fn white_noise_sd_ignores_a_slow_drift_and_pooling_is_within_groups() {
        let x: Vec<f64> = (0..1000).map(|k| 0.001 * k as f64 + if k % 2 == 0 { 0.05 } else { -0.05 }).collect();
        // Differences alternate ±0.1 (+0.001): sd 0.1, over √2.
        assert!((white_noise_sd(&x) - 0.1 / 2.0f64.sqrt()).abs() < 1e-3);
        // Two groups with the same within-group spread but different means.
        let g = vec![vec![1.0, 2.0, 3.0], vec![11.0, 12.0, 13.0]];
        assert!((pooled_sd(&g) - 1.0).abs() < 1e-12);
    }
}
