//! Statistics for judging claims between RL methods over seeds.
//!
//! Follows Agarwal et al., "Deep Reinforcement Learning at the Edge of the Statistical
//! Precipice" (NeurIPS 2021) and its `rliable` library:
//!
//! - point estimates over runs: [`mean`], [`median`], [`iqm`] (interquartile mean), and the
//!   [`Aggregate`]s that apply them to several strata (tasks, environments, rollouts);
//! - [`bootstrap_ci`]: a stratified percentile bootstrap confidence interval of an aggregate —
//!   runs are resampled with replacement *within* each stratum, as rliable's
//!   `StratifiedBootstrap` does, so every stratum keeps its size and weight;
//! - [`bootstrap_diff_ci`] and [`compare`]: the interval of `agg(A) − agg(B)` (A and B resampled
//!   independently) and a [`Verdict`] on a [`Claim`];
//! - secondary: [`welch_t_test`] and [`probability_of_improvement`].
//!
//! Everything is deterministic bit for bit: the bootstrap draws from a `ChaCha8Rng` seeded from
//! [`BootstrapConfig::seed`]. Bad input (empty samples, NaN/Inf, a confidence outside (0, 1),
//! zero resamples) is a [`StatsError`], never a panic.
//!
//! Crate choices. The Student-t CDF comes from `statrs` (maintained; with default features off
//! it pulls neither `nalgebra` nor `rand`), which evaluates it through the regularized
//! incomplete beta function. The bootstrap is hand-written: no crate we know of resamples
//! *within strata* an arbitrary aggregate with a caller-seeded ChaCha RNG, the loop is twenty
//! lines, and owning it keeps every interval bit stable across dependency upgrades (the stats
//! entry of `docs/decisions.md` says more).
//!
//! ```
//! use safeswim_core::stats::{compare, Aggregate, BootstrapConfig, Claim, Verdict};
//! // Final returns of five seeds of two methods on one task.
//! let a = [10.2, 11.0, 9.8, 10.5, 10.9];
//! let b = [7.1, 6.5, 7.9, 7.2, 6.8];
//! let c = compare(&[&a[..]], &[&b[..]], Aggregate::Iqm, Claim::Greater, &BootstrapConfig::default()).unwrap();
//! assert_eq!(c.verdict, Verdict::Holds);
//! assert!(c.difference.lo > 0.0);
//! ```

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use statrs::distribution::{ContinuousCDF, StudentsT};
use thiserror::Error;

/// Why a statistic could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StatsError {
    /// A sample (or a stratum of one) has no scores, or no strata were given.
    #[error("empty sample: {what}")]
    Empty {
        /// Which input was empty.
        what: &'static str,
    },
    /// A score is NaN or infinite; every estimator here would silently propagate it.
    #[error("non-finite score {value} at index {index}")]
    NonFinite {
        /// Position of the score in its sample.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// The confidence level is not strictly between 0 and 1.
    #[error("confidence {0} is not in (0, 1)")]
    Confidence(f64),
    /// Zero bootstrap resamples were asked for.
    #[error("zero bootstrap resamples")]
    ZeroReps,
    /// A test needs more scores per sample than were given (Welch needs two for a variance).
    #[error("need at least {need} scores per sample, got {got}")]
    TooFew {
        /// Minimum sample size.
        need: usize,
        /// Size that was given.
        got: usize,
    },
    /// Both samples have zero variance, so the t statistic is undefined.
    #[error("both samples have zero variance")]
    ZeroVariance,
    /// Per-task statistics need the same number of tasks (strata) for both methods.
    #[error("method A has {a} strata, method B has {b}")]
    StrataMismatch {
        /// Strata of A.
        a: usize,
        /// Strata of B.
        b: usize,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, StatsError>;

/// Rejects empty samples and non-finite scores.
fn check(x: &[f64], what: &'static str) -> Result<()> {
    if x.is_empty() {
        return Err(StatsError::Empty { what });
    }
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(StatsError::NonFinite { index, value: x[index] }),
        None => Ok(()),
    }
}

fn check_strata<S: AsRef<[f64]>>(strata: &[S], what: &'static str) -> Result<()> {
    if strata.is_empty() {
        return Err(StatsError::Empty { what });
    }
    strata.iter().try_for_each(|s| check(s.as_ref(), what))
}

// Unchecked kernels: callers validated the input, so the bootstrap loop does no re-checking.
fn mean_unchecked(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

fn sort(x: &mut [f64]) {
    // Input is finite, so total_cmp is the numeric order (and deterministic for ±0).
    x.sort_unstable_by(f64::total_cmp);
}

fn median_sorted(x: &[f64]) -> f64 {
    let n = x.len();
    if n % 2 == 1 {
        x[n / 2]
    } else {
        0.5 * (x[n / 2 - 1] + x[n / 2])
    }
}

fn iqm_sorted(x: &[f64]) -> f64 {
    // scipy.stats.trim_mean(x, 0.25): cut int(0.25·n) whole scores from each end, no fractions.
    let cut = x.len() / 4;
    mean_unchecked(&x[cut..x.len() - cut])
}

/// Arithmetic mean of the scores.
pub fn mean(x: &[f64]) -> Result<f64> {
    check(x, "scores")?;
    Ok(mean_unchecked(x))
}

/// Median of the scores (mean of the two middle scores for an even count, as numpy).
pub fn median(x: &[f64]) -> Result<f64> {
    check(x, "scores")?;
    let mut s = x.to_vec();
    sort(&mut s);
    Ok(median_sorted(&s))
}

/// Interquartile mean, exactly `scipy.stats.trim_mean(x, proportiontocut=0.25)`, which is what
/// rliable's `aggregate_iqm` calls.
///
/// scipy removes `k = floor(0.25·n)` *whole* scores from each end of the sorted sample and
/// averages the `n − 2k` that remain; it does **not** weight the scores at the 25 % / 75 % cut
/// points fractionally. So the IQM is the mean of exactly the middle half only when `n` is a
/// multiple of 4: `n = 10` averages the middle 6, and for `n ≤ 3` nothing is cut and the IQM
/// equals the mean.
///
/// ```
/// use safeswim_core::stats::iqm;
/// assert_eq!(iqm(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]).unwrap(), 4.5);
/// ```
pub fn iqm(x: &[f64]) -> Result<f64> {
    check(x, "scores")?;
    let mut s = x.to_vec();
    sort(&mut s);
    Ok(iqm_sorted(&s))
}

/// An aggregate of scores over strata (tasks, environments, rollouts), each stratum a sample
/// of runs (seeds).
///
/// With a single stratum `Mean`, `Median` and `Iqm` are the plain [`mean`], [`median`] and
/// [`iqm`] of the seeds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Aggregate {
    /// Mean over strata of the per-stratum means (rliable `aggregate_mean`); equal to the
    /// pooled mean when all strata have the same number of runs.
    Mean,
    /// Median of all scores pooled. Deliberately not rliable's `aggregate_median`, which is
    /// the median of per-task means and would collapse to the mean for one task; use
    /// [`Aggregate::MedianOfStratumMeans`] for that.
    Median,
    /// Median over strata of the per-stratum means (rliable `aggregate_median`).
    MedianOfStratumMeans,
    /// [`iqm`] of all scores pooled (rliable `aggregate_iqm`, `trim_mean(…, axis=None)`).
    Iqm,
}

impl Aggregate {
    /// Evaluates the aggregate on strata of scores.
    pub fn of<S: AsRef<[f64]>>(self, strata: &[S]) -> Result<f64> {
        check_strata(strata, "stratum")?;
        let mut scratch = Vec::new();
        Ok(self.eval(strata, &mut scratch))
    }

    /// Evaluates on validated strata; `scratch` is reused across bootstrap resamples.
    fn eval<S: AsRef<[f64]>>(self, strata: &[S], scratch: &mut Vec<f64>) -> f64 {
        scratch.clear();
        match self {
            Aggregate::Mean | Aggregate::MedianOfStratumMeans => {
                scratch.extend(strata.iter().map(|s| mean_unchecked(s.as_ref())));
            }
            Aggregate::Median | Aggregate::Iqm => {
                strata.iter().for_each(|s| scratch.extend_from_slice(s.as_ref()));
            }
        }
        match self {
            Aggregate::Mean => mean_unchecked(scratch),
            Aggregate::Median | Aggregate::MedianOfStratumMeans => {
                sort(scratch);
                median_sorted(scratch)
            }
            Aggregate::Iqm => {
                sort(scratch);
                iqm_sorted(scratch)
            }
        }
    }
}

/// Settings of the stratified percentile bootstrap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BootstrapConfig {
    /// Number of bootstrap resamples (rliable's examples use 2000 and more).
    pub reps: usize,
    /// Coverage of the interval, strictly in (0, 1).
    pub confidence: f64,
    /// Seed of the `ChaCha8Rng` that draws the resamples: same seed, same interval bits.
    pub seed: u64,
}

impl Default for BootstrapConfig {
    /// 2000 resamples, 95 % confidence, seed 0.
    fn default() -> Self {
        BootstrapConfig { reps: 2000, confidence: 0.95, seed: 0 }
    }
}

impl BootstrapConfig {
    fn validate(&self) -> Result<()> {
        // Written so that NaN fails too.
        if !(self.confidence > 0.0 && self.confidence < 1.0) {
            return Err(StatsError::Confidence(self.confidence));
        }
        if self.reps == 0 {
            return Err(StatsError::ZeroReps);
        }
        Ok(())
    }
}

/// A point estimate with its bootstrap confidence interval `[lo, hi]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConfidenceInterval {
    /// The aggregate of the original (not resampled) scores.
    pub point: f64,
    /// Lower end: the `(1 − confidence)/2` quantile of the bootstrap distribution.
    pub lo: f64,
    /// Upper end: the `(1 + confidence)/2` quantile of the bootstrap distribution.
    pub hi: f64,
    /// Coverage the interval was computed for.
    pub confidence: f64,
}

impl ConfidenceInterval {
    /// Whether `x` lies in the closed interval.
    pub fn contains(&self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }

    /// `hi − lo`.
    pub fn width(&self) -> f64 {
        self.hi - self.lo
    }
}

/// Conditional value at risk CVaR_α of costs `x`: the mean of the worst `1 − α` fraction (the
/// ⌈(1 − α)·n⌉ largest values, at least one), as risk-averse RL reports the tail of the cost
/// distribution. `α ∈ [0, 1)`; NaN for no values.
pub fn cvar(x: &[f64], alpha: f64) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    let mut v = x.to_vec();
    v.sort_by(|a, b| b.total_cmp(a));
    let k = (((1.0 - alpha) * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[..k].iter().sum::<f64>() / k as f64
}

/// Quantile `q ∈ [0, 1]` of sorted values with numpy's default linear interpolation ("type 7").
/// `x` must not be empty.
pub fn quantile_sorted(x: &[f64], q: f64) -> f64 {
    let h = (x.len() - 1) as f64 * q;
    let i = h.floor() as usize;
    if i + 1 >= x.len() {
        return x[x.len() - 1];
    }
    x[i] + (h - i as f64) * (x[i + 1] - x[i])
}

/// Percentile interval of bootstrap replicates (rliable's default method).
fn percentile_interval(mut reps: Vec<f64>, point: f64, confidence: f64) -> ConfidenceInterval {
    sort(&mut reps);
    let alpha = 1.0 - confidence;
    ConfidenceInterval {
        point,
        lo: quantile_sorted(&reps, alpha / 2.0),
        hi: quantile_sorted(&reps, 1.0 - alpha / 2.0),
        confidence,
    }
}

/// Draws one stratified resample of `strata` into `out` (runs with replacement within each
/// stratum, each stratum keeping its size).
fn resample_into<S: AsRef<[f64]>>(strata: &[S], out: &mut [Vec<f64>], rng: &mut ChaCha8Rng) {
    for (s, o) in strata.iter().zip(out.iter_mut()) {
        let s = s.as_ref();
        o.clear();
        o.extend((0..s.len()).map(|_| s[rng.random_range(0..s.len())]));
    }
}

/// Stratified percentile bootstrap confidence interval of `agg` over `strata`.
///
/// Each of `cfg.reps` resamples draws, in every stratum independently, as many runs as the
/// stratum has, with replacement; the interval is the central `cfg.confidence` of the
/// resampled aggregates. `strata` is one slice per task (a single `&[seeds]` for one task).
pub fn bootstrap_ci<S: AsRef<[f64]>>(
    strata: &[S],
    agg: Aggregate,
    cfg: &BootstrapConfig,
) -> Result<ConfidenceInterval> {
    cfg.validate()?;
    check_strata(strata, "stratum")?;
    let mut scratch = Vec::new();
    let point = agg.eval(strata, &mut scratch);
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut sample: Vec<Vec<f64>> = strata.iter().map(|s| Vec::with_capacity(s.as_ref().len())).collect();
    let mut reps = Vec::with_capacity(cfg.reps);
    for _ in 0..cfg.reps {
        resample_into(strata, &mut sample, &mut rng);
        reps.push(agg.eval(&sample, &mut scratch));
    }
    Ok(percentile_interval(reps, point, cfg.confidence))
}

/// Stratified percentile bootstrap confidence interval of `agg(a) − agg(b)`.
///
/// Methods A and B are independent experiments, so each resample draws A's and B's runs
/// independently (both from the one seeded stream, A first). `a` and `b` may have different
/// numbers of runs per stratum, and even different strata.
pub fn bootstrap_diff_ci<S: AsRef<[f64]>, T: AsRef<[f64]>>(
    a: &[S],
    b: &[T],
    agg: Aggregate,
    cfg: &BootstrapConfig,
) -> Result<ConfidenceInterval> {
    cfg.validate()?;
    check_strata(a, "stratum of A")?;
    check_strata(b, "stratum of B")?;
    let mut scratch = Vec::new();
    let point = agg.eval(a, &mut scratch) - agg.eval(b, &mut scratch);
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut sa: Vec<Vec<f64>> = a.iter().map(|s| Vec::with_capacity(s.as_ref().len())).collect();
    let mut sb: Vec<Vec<f64>> = b.iter().map(|s| Vec::with_capacity(s.as_ref().len())).collect();
    let mut reps = Vec::with_capacity(cfg.reps);
    for _ in 0..cfg.reps {
        resample_into(a, &mut sa, &mut rng);
        resample_into(b, &mut sb, &mut rng);
        reps.push(agg.eval(&sa, &mut scratch) - agg.eval(&sb, &mut scratch));
    }
    Ok(percentile_interval(reps, point, cfg.confidence))
}

/// The direction of a claim about methods A and B.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Claim {
    /// "A > B": A's aggregate is larger.
    Greater,
    /// "A < B": A's aggregate is smaller (e.g. a cost or a violation rate).
    Less,
}

/// What a confidence interval of `agg(A) − agg(B)` says about a [`Claim`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Verdict {
    /// The whole interval lies strictly on the claimed side of 0.
    Holds,
    /// The whole interval lies strictly on the other side of 0: the opposite is supported.
    Differs,
    /// The interval contains 0 (endpoints included): the data cannot tell.
    Inconclusive,
}

/// Judges `claim` from a confidence interval of the difference A − B.
pub fn verdict(difference: &ConfidenceInterval, claim: Claim) -> Verdict {
    let (above, below) = (difference.lo > 0.0, difference.hi < 0.0);
    match (claim, above, below) {
        (Claim::Greater, true, _) | (Claim::Less, _, true) => Verdict::Holds,
        (Claim::Greater, _, true) | (Claim::Less, true, _) => Verdict::Differs,
        _ => Verdict::Inconclusive,
    }
}

/// A claim judged by the bootstrap interval of the difference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Comparison {
    /// Bootstrap interval of `agg(A) − agg(B)`.
    pub difference: ConfidenceInterval,
    /// The claim that was judged.
    pub claim: Claim,
    /// What the interval says about it.
    pub verdict: Verdict,
}

/// Judges `claim` about `agg(a)` versus `agg(b)` by [`bootstrap_diff_ci`] and [`verdict`].
pub fn compare<S: AsRef<[f64]>, T: AsRef<[f64]>>(
    a: &[S],
    b: &[T],
    agg: Aggregate,
    claim: Claim,
    cfg: &BootstrapConfig,
) -> Result<Comparison> {
    let difference = bootstrap_diff_ci(a, b, agg, cfg)?;
    Ok(Comparison { difference, claim, verdict: verdict(&difference, claim) })
}

/// Result of Welch's unequal-variance t-test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WelchTest {
    /// `(mean(a) − mean(b)) / sqrt(s_a²/n_a + s_b²/n_b)`.
    pub t: f64,
    /// Welch–Satterthwaite degrees of freedom (not an integer in general).
    pub df: f64,
    /// Two-sided p-value `2·P(T_df ≤ −|t|)`.
    pub p_value: f64,
}

/// Welch's two-sample t-test (unequal variances), two-sided.
///
/// A secondary test: it assumes near-normal means, which a handful of RL seeds rarely justify;
/// the bootstrap [`compare`] is the primary judgement. Needs two finite scores per sample and
/// a non-zero variance in at least one.
pub fn welch_t_test(a: &[f64], b: &[f64]) -> Result<WelchTest> {
    check(a, "sample A")?;
    check(b, "sample B")?;
    let n = a.len().min(b.len());
    if n < 2 {
        return Err(StatsError::TooFew { need: 2, got: n });
    }
    // Unbiased sample variance divided by n: the squared standard error of each mean.
    let se2 = |x: &[f64]| {
        let m = mean_unchecked(x);
        let nx = x.len() as f64;
        (m, x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (nx - 1.0) / nx)
    };
    let (ma, qa) = se2(a);
    let (mb, qb) = se2(b);
    let q = qa + qb;
    if q <= 0.0 {
        return Err(StatsError::ZeroVariance);
    }
    let t = (ma - mb) / q.sqrt();
    let df = q * q / (qa * qa / (a.len() as f64 - 1.0) + qb * qb / (b.len() as f64 - 1.0));
    // df > 0 and finite here (q > 0, n ≥ 2), so construction cannot fail.
    let dist = StudentsT::new(0.0, 1.0, df).map_err(|_| StatsError::ZeroVariance)?;
    // The lower tail, not 1 − cdf, keeps small p-values accurate.
    let p_value = (2.0 * dist.cdf(-t.abs())).min(1.0);
    Ok(WelchTest { t, df, p_value })
}

/// Probability of improvement `P(A > B)` on one task: the fraction of pairs `(a_i, b_j)` with
/// `a_i > b_j`, ties counting ½ — the Mann–Whitney `U` of A divided by `n_a·n_b`, as rliable's
/// `probability_of_improvement` computes per task.
pub fn probability_of_improvement(a: &[f64], b: &[f64]) -> Result<f64> {
    check(a, "sample A")?;
    check(b, "sample B")?;
    let u: f64 = a
        .iter()
        .flat_map(|&x| {
            b.iter().map(move |&y| {
                if x > y {
                    1.0
                } else if x == y {
                    0.5
                } else {
                    0.0
                }
            })
        })
        .sum();
    Ok(u / (a.len() * b.len()) as f64)
}

/// Probability of improvement over several tasks: [`probability_of_improvement`] per task,
/// averaged over tasks, as rliable does. `a[m]` and `b[m]` are the runs of task `m`.
pub fn probability_of_improvement_strata<S: AsRef<[f64]>, T: AsRef<[f64]>>(a: &[S], b: &[T]) -> Result<f64> {
    check_strata(a, "stratum of A")?;
    check_strata(b, "stratum of B")?;
    if a.len() != b.len() {
        return Err(StatsError::StrataMismatch { a: a.len(), b: b.len() });
    }
    let mut sum = 0.0;
    for (x, y) in a.iter().zip(b) {
        sum += probability_of_improvement(x.as_ref(), y.as_ref())?;
    }
    Ok(sum / a.len() as f64)
}
