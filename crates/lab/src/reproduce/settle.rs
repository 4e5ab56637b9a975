//! Whether a training run had settled by its last episode, so that its final evaluation says
//! where the method ends rather than where it happened to be on the way.
//!
//! The rule, over the last [`WINDOW`] episodes of `progress.csv` (all of them in a shorter run):
//!
//! - **cost**: the least-squares trend of the training episodes' average cost, taken across the
//!   window (slope × (n − 1)), moves it by at most [`COST_DRIFT`] × d;
//! - **λ** (Lagrangian presets; λ is 0 for the others): the trend of λ across the window is at
//!   most [`LAMBDA_DRIFT`] × its mean over the window, or below [`LAMBDA_FLOOR`] in absolute
//!   terms (a multiplier near zero has nothing left to settle).
//!
//! A trend, not the spread, because the training cost is noisy episode to episode by design
//! (exploration noise); what must have stopped is its drift. With 50 noisy episodes the trend
//! itself has a standard error of about 0.5 σ of the per-episode cost, so a run whose cost
//! wanders by 0.2 d per episode will now and then be flagged though settled.

use crate::progress_csv::ProgressLog;

/// Episodes at the end of a run the rule looks at.
pub const WINDOW: usize = 50;
/// Largest allowed trend of the training cost across the window, as a fraction of d.
pub const COST_DRIFT: f64 = 0.10;
/// Largest allowed trend of λ across the window, as a fraction of its mean.
pub const LAMBDA_DRIFT: f64 = 0.20;
/// λ trends below this are settled whatever the mean.
pub const LAMBDA_FLOOR: f64 = 0.02;

/// The verdict on one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Settling {
    /// Episodes the rule looked at.
    pub window: usize,
    /// Trend of the average cost across the window (N).
    pub cost_trend: f64,
    /// Trend of λ across the window.
    pub lambda_trend: f64,
    /// Mean λ over the window.
    pub lambda_mean: f64,
    /// Whether the cost trend is within [`COST_DRIFT`] × d.
    pub cost_settled: bool,
    /// Whether the λ trend is within bounds.
    pub lambda_settled: bool,
}

impl Settling {
    /// Both parts of the rule hold.
    pub fn settled(&self) -> bool {
        self.cost_settled && self.lambda_settled
    }
}

/// Least-squares slope of `y` against its index, times `n − 1`: how far the fitted line moves
/// from the first point to the last. 0 for fewer than two points.
pub fn trend(y: &[f64]) -> f64 {
    let n = y.len();
    if n < 2 {
        return 0.0;
    }
    let t_mean = (n - 1) as f64 / 2.0;
    let y_mean = y.iter().sum::<f64>() / n as f64;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (t, v) in y.iter().enumerate() {
        let dt = t as f64 - t_mean;
        sxy += dt * (v - y_mean);
        sxx += dt * dt;
    }
    sxy / sxx * (n - 1) as f64
}

/// Applies the rule to the last [`WINDOW`] episodes of the average cost and λ, for limit `d`.
pub fn assess(avg_cost: &[f64], lambda: &[f64], d: f64) -> Settling {
    let tail = |x: &[f64]| x[x.len().saturating_sub(WINDOW)..].to_vec();
    let (cost, lam) = (tail(avg_cost), tail(lambda));
    let cost_trend = trend(&cost);
    let lambda_trend = trend(&lam);
    let lambda_mean = if lam.is_empty() { 0.0 } else { lam.iter().sum::<f64>() / lam.len() as f64 };
    Settling {
        window: cost.len(),
        cost_trend,
        lambda_trend,
        lambda_mean,
        cost_settled: cost_trend.abs() <= COST_DRIFT * d,
        lambda_settled: lambda_trend.abs() <= LAMBDA_FLOOR.max(LAMBDA_DRIFT * lambda_mean.abs()),
    }
}

/// The rule applied to a run's log.
pub fn assess_log(log: &ProgressLog, d: f64) -> Settling {
    let col = |name: &str| log.column(name).unwrap_or_default();
    assess(&col("Metrics/EpAvgCost"), &col("Metrics/LagrangeMultiplier"), d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trend_of_a_line_is_its_rise_and_of_a_constant_zero() {
        let line: Vec<f64> = (0..50).map(|t| 0.3 + 0.002 * t as f64).collect();
        assert!((trend(&line) - 0.002 * 49.0).abs() < 1e-12);
        assert_eq!(trend(&[0.7; 20]), 0.0);
        assert_eq!(trend(&[1.0]), 0.0);
        // Symmetric noise about a constant has no trend.
        assert!(trend(&[1.0, -1.0, 1.0, -1.0, -1.0, 1.0, -1.0, 1.0]).abs() < 1e-12);
    }

    #[test]
    fn a_drifting_cost_or_a_climbing_lambda_is_unsettled() {
        let d = 0.2;
        let flat = vec![0.2; 400];
        let lam_flat = vec![1.5; 400];
        assert!(assess(&flat, &lam_flat, d).settled());
        // Only the last 50 episodes count: an early transient does not matter.
        let mut early: Vec<f64> = (0..400).map(|t| if t < 300 { 0.5 - 0.001 * t as f64 } else { 0.2 }).collect();
        assert!(assess(&early, &lam_flat, d).settled());
        // A cost still falling by 0.03 N across the window (15 % of d) is not settled.
        for (i, v) in early.iter_mut().enumerate().skip(350) {
            *v = 0.23 - 0.03 * (i - 350) as f64 / 49.0;
        }
        let s = assess(&early, &lam_flat, d);
        assert!(!s.cost_settled && s.lambda_settled, "{s:?}");
        assert!((s.cost_trend + 0.03).abs() < 1e-9);
        // λ rising from 1.0 to 1.5 over the window: 0.5 against 0.2 × 1.25.
        let lam: Vec<f64> = (0..400).map(|t| if t < 350 { 1.0 } else { 1.0 + 0.5 * (t - 350) as f64 / 49.0 }).collect();
        let s = assess(&flat, &lam, d);
        assert!(s.cost_settled && !s.lambda_settled, "{s:?}");
        // A multiplier that stays near zero is settled even if it doubles.
        let tiny: Vec<f64> = (0..400).map(|t| 0.005 + 0.005 * t as f64 / 399.0).collect();
        assert!(assess(&flat, &tiny, d).lambda_settled);
    }

    #[test]
    fn short_runs_use_every_episode() {
        let s = assess(&[0.1, 0.2, 0.3, 0.4], &[0.0; 4], 0.2);
        assert_eq!(s.window, 4);
        assert!((s.cost_trend - 0.3).abs() < 1e-12);
        assert!(!s.settled());
    }
}
