//! Tests of `safeswim_core::stats` against independent truths: hand computations, scipy's
//! definitions worked by hand, a published Welch example and normal theory.

use approx::assert_abs_diff_eq;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use safeswim_core::stats::{
    bootstrap_ci, bootstrap_diff_ci, compare, iqm, mean, median, probability_of_improvement,
    probability_of_improvement_strata, verdict, welch_t_test, Aggregate, BootstrapConfig, Claim, ConfidenceInterval,
    StatsError, Verdict,
};

fn one(x: &[f64]) -> [&[f64]; 1] {
    [x]
}

#[test]
fn iqm_of_one_to_eight_is_mean_of_middle_four() {
    // Order must not matter: shuffled 1..=8; middle half 3,4,5,6.
    assert_eq!(iqm(&[8.0, 1.0, 5.0, 3.0, 7.0, 2.0, 6.0, 4.0]).unwrap(), 4.5);
}

#[test]
fn iqm_n10_follows_scipy_whole_score_cut_not_fractional_weights() {
    // scipy trim_mean(x, 0.25), n = 10: int(2.5) = 2 cut from each end, mean of sorted[2..8]
    // = (2+4+8+16+32+64)/6 = 21. A fractional-weight IQM would give
    // (0.5·2 + 4+8+16+32 + 0.5·64)/5 = 18.6, so this separates the two definitions.
    let x = [1000.0, 0.0, 64.0, 1.0, 32.0, 2.0, 128.0, 16.0, 4.0, 8.0];
    assert_eq!(iqm(&x).unwrap(), 21.0);
}

#[test]
fn iqm_n7_cuts_one_each_end() {
    // sorted: -50 1 2 3 5 7 100; int(1.75) = 1 → mean(1,2,3,5,7) = 3.6.
    assert_abs_diff_eq!(iqm(&[7.0, 1.0, 100.0, 3.0, 5.0, -50.0, 2.0]).unwrap(), 3.6, epsilon = 1e-12);
}

#[test]
fn iqm_of_three_seeds_cuts_nothing() {
    // int(0.75) = 0: scipy's IQM of 3 scores is their mean.
    assert_abs_diff_eq!(iqm(&[1.0, 2.0, 10.0]).unwrap(), 13.0 / 3.0, epsilon = 1e-12);
}

#[test]
fn mean_and_median_by_hand() {
    assert_eq!(mean(&[1.0, 2.0, 6.0]).unwrap(), 3.0);
    assert_eq!(median(&[9.0, 1.0, 3.0]).unwrap(), 3.0);
    assert_eq!(median(&[9.0, 1.0, 3.0, 4.0]).unwrap(), 3.5);
}

#[test]
fn aggregates_over_strata_by_hand() {
    // Mean of stratum means (rliable), not pooled: (2 + 10)/2 = 6, pooled would be 4.
    let s: [&[f64]; 2] = [&[1.0, 2.0, 3.0], &[10.0]];
    assert_eq!(Aggregate::Mean.of(&s).unwrap(), 6.0);
    // Stratum means 2, 20, 3 → median 3; pooled 0 3 4 10 30 → median 4.
    let s: [&[f64]; 3] = [&[0.0, 4.0], &[10.0, 30.0], &[3.0]];
    assert_eq!(Aggregate::MedianOfStratumMeans.of(&s).unwrap(), 3.0);
    assert_eq!(Aggregate::Median.of(&s).unwrap(), 4.0);
    // Pooled IQM: 5 scores, cut 1 each end → mean(3, 4, 10).
    assert_abs_diff_eq!(Aggregate::Iqm.of(&s).unwrap(), 17.0 / 3.0, epsilon = 1e-12);
}

#[test]
fn bootstrap_ci_of_normal_mean_matches_normal_theory() {
    let mut rng = ChaCha8Rng::seed_from_u64(2021);
    let n = 400;
    let x: Vec<f64> = (0..n).map(|_| StandardNormal.sample(&mut rng)).collect();
    let ci = bootstrap_ci(&one(&x), Aggregate::Mean, &BootstrapConfig { seed: 7, ..Default::default() }).unwrap();
    assert!(ci.contains(0.0), "{ci:?} misses the true mean 0");
    // Normal theory with the true σ = 1, as asked: within 10 % (this seed gives +8 %, because
    // its sample standard deviation is 1.09).
    let theory = 2.0 * 1.96 / (n as f64).sqrt();
    assert!((ci.width() / theory - 1.0).abs() < 0.10, "width {} vs {theory}", ci.width());
    // With the sample's own standard deviation the bootstrap must agree more tightly: this
    // isolates the resampling from the luck of the draw.
    let m = x.iter().sum::<f64>() / n as f64;
    let s = (x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1) as f64).sqrt();
    let plug_in = 2.0 * 1.96 * s / (n as f64).sqrt();
    assert!((ci.width() / plug_in - 1.0).abs() < 0.05, "width {} vs {plug_in}", ci.width());
    assert!(ci.lo < ci.point && ci.point < ci.hi);
}

#[test]
fn bootstrap_ci_of_constant_sample_is_a_point() {
    let x = [0.1; 7];
    for agg in [Aggregate::Mean, Aggregate::Median, Aggregate::MedianOfStratumMeans, Aggregate::Iqm] {
        let ci = bootstrap_ci(&one(&x), agg, &BootstrapConfig::default()).unwrap();
        assert_eq!(ci.lo, ci.hi, "{agg:?}");
        assert_eq!(ci.lo, ci.point, "{agg:?}");
        assert_abs_diff_eq!(ci.point, 0.1, epsilon = 1e-15);
    }
}

#[test]
fn bootstrap_resamples_within_strata_only() {
    // Two constant strata: resampling within each keeps every resample at (0 + 100)/2 = 50,
    // whereas pooling the strata would spread the resampled means over [0, 100].
    let s: [&[f64]; 2] = [&[0.0, 0.0, 0.0], &[100.0, 100.0, 100.0]];
    for agg in [Aggregate::Mean, Aggregate::Iqm] {
        let ci = bootstrap_ci(&s, agg, &BootstrapConfig::default()).unwrap();
        assert_eq!((ci.lo, ci.hi), (50.0, 50.0), "{agg:?}");
    }
}

#[test]
fn higher_confidence_gives_a_wider_interval() {
    let x = [1.0, 4.0, 2.0, 8.0, 5.0, 7.0, 3.0, 6.0];
    let w = |confidence| {
        bootstrap_ci(&one(&x), Aggregate::Mean, &BootstrapConfig { confidence, ..Default::default() }).unwrap().width()
    };
    assert!(w(0.5) < w(0.9) && w(0.9) < w(0.99));
}

#[test]
fn overlapping_seeds_are_inconclusive() {
    let a = [1.0, 2.0, 3.0];
    let b = [1.5, 2.5, 2.0];
    let cfg = BootstrapConfig::default();
    for agg in [Aggregate::Mean, Aggregate::Median, Aggregate::Iqm] {
        for claim in [Claim::Greater, Claim::Less] {
            let c = compare(&one(&a), &one(&b), agg, claim, &cfg).unwrap();
            assert_eq!(c.verdict, Verdict::Inconclusive, "{agg:?} {claim:?} {:?}", c.difference);
        }
    }
}

#[test]
fn separated_seeds_hold_and_reversed_differ() {
    // Every resampled aggregate of A is ≥ 10 and of B ≤ 3, so the difference is ≥ 7 in every
    // resample: the verdict is certain whatever the seed.
    let hi = [10.0, 11.0, 12.0];
    let lo = [1.0, 2.0, 3.0];
    let cfg = BootstrapConfig::default();
    for agg in [Aggregate::Mean, Aggregate::Median, Aggregate::Iqm] {
        let c = compare(&one(&hi), &one(&lo), agg, Claim::Greater, &cfg).unwrap();
        assert_eq!(c.verdict, Verdict::Holds, "{agg:?}");
        assert!(c.difference.lo >= 7.0);
        assert_eq!(compare(&one(&lo), &one(&hi), agg, Claim::Greater, &cfg).unwrap().verdict, Verdict::Differs);
        assert_eq!(compare(&one(&lo), &one(&hi), agg, Claim::Less, &cfg).unwrap().verdict, Verdict::Holds);
        assert_eq!(compare(&one(&hi), &one(&lo), agg, Claim::Less, &cfg).unwrap().verdict, Verdict::Differs);
    }
}

#[test]
fn verdict_rules_on_hand_intervals() {
    let ci = |lo, hi| ConfidenceInterval { point: 0.5 * (lo + hi), lo, hi, confidence: 0.95 };
    assert_eq!(verdict(&ci(0.1, 2.0), Claim::Greater), Verdict::Holds);
    assert_eq!(verdict(&ci(-2.0, -0.1), Claim::Greater), Verdict::Differs);
    assert_eq!(verdict(&ci(-2.0, -0.1), Claim::Less), Verdict::Holds);
    // An endpoint at 0 means 0 is in the interval.
    assert_eq!(verdict(&ci(0.0, 2.0), Claim::Greater), Verdict::Inconclusive);
    assert_eq!(verdict(&ci(-1.0, 0.0), Claim::Less), Verdict::Inconclusive);
}

#[test]
fn diff_ci_point_is_difference_of_aggregates() {
    let a = [3.0, 9.0, 4.0, 1.0];
    let b = [2.0, 2.0, 5.0];
    let ci = bootstrap_diff_ci(&one(&a), &one(&b), Aggregate::Median, &BootstrapConfig::default()).unwrap();
    assert_eq!(ci.point, 3.5 - 2.0);
}

#[test]
fn welch_matches_published_example() {
    // Wikipedia, "Welch's t-test", example 1: t = −2.46, ν = 24.99, p = 0.021.
    let a = [27.5, 21.0, 19.0, 23.6, 17.0, 17.9, 16.9, 20.1, 21.9, 22.6, 23.1, 19.6, 19.0, 21.7, 21.4];
    let b = [27.1, 22.0, 20.8, 23.4, 23.4, 23.5, 25.8, 22.0, 24.8, 20.2, 21.9, 22.1, 22.9, 20.5, 24.4];
    let w = welch_t_test(&a, &b).unwrap();
    assert_abs_diff_eq!(w.t, -2.46, epsilon = 0.005);
    assert_abs_diff_eq!(w.df, 24.99, epsilon = 0.005);
    assert_abs_diff_eq!(w.p_value, 0.021, epsilon = 0.0005);
    // Third digit from an independent Simpson integration of the t density (ν = 24.9885,
    // |t| = 2.45536): p = 0.021378.
    assert_abs_diff_eq!(w.p_value, 0.02138, epsilon = 0.00001);
    // Symmetric in the order of the samples, up to the sign of t.
    let r = welch_t_test(&b, &a).unwrap();
    assert_eq!((r.t, r.p_value), (-w.t, w.p_value));
}

#[test]
fn welch_df_one_has_closed_form_p() {
    // n = 2 each with one variance zero: ν = 1 (Cauchy), whose CDF is ½ + atan(t)/π.
    // a = [0, 2]: mean 1, s² = 2, s²/n = 1; b = [0, 0]: t = 1/1 = 1, p = 2·(½ − atan(1)/π) = ½.
    let w = welch_t_test(&[0.0, 2.0], &[0.0, 0.0]).unwrap();
    assert_eq!(w.t, 1.0);
    assert_abs_diff_eq!(w.df, 1.0, epsilon = 1e-12);
    assert_abs_diff_eq!(w.p_value, 0.5, epsilon = 1e-9);
}

#[test]
fn probability_of_improvement_by_hand() {
    // a = [3, 5], b = [1, 3, 4]: 3 beats 1, ties 3 (½), loses to 4; 5 beats all.
    // (1 + ½ + 0 + 3)/6 = 0.75.
    assert_eq!(probability_of_improvement(&[3.0, 5.0], &[1.0, 3.0, 4.0]).unwrap(), 0.75);
    assert_eq!(probability_of_improvement(&[1.0, 3.0, 4.0], &[3.0, 5.0]).unwrap(), 0.25);
    assert_eq!(probability_of_improvement(&[2.0, 2.0], &[2.0, 2.0]).unwrap(), 0.5);
    // Averaged over tasks: (0.75 + 0)/2.
    let a: [&[f64]; 2] = [&[3.0, 5.0], &[0.0]];
    let b: [&[f64]; 2] = [&[1.0, 3.0, 4.0], &[1.0]];
    assert_eq!(probability_of_improvement_strata(&a, &b).unwrap(), 0.375);
}

#[test]
fn same_seed_same_bits_other_seed_other_interval() {
    // Continuous samples large enough that two seeds sharing both quantiles is negligible (with
    // a handful of discrete scores, a different seed may legitimately give the same interval).
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let x: Vec<f64> = (0..50).map(|_| StandardNormal.sample(&mut rng)).collect();
    let y: Vec<f64> = (0..40).map(|_| StandardNormal.sample(&mut rng)).collect();
    let cfg = BootstrapConfig { seed: 42, ..Default::default() };
    let bits = |c: ConfidenceInterval| (c.point.to_bits(), c.lo.to_bits(), c.hi.to_bits());
    for agg in [Aggregate::Mean, Aggregate::Iqm] {
        let c1 = bootstrap_ci(&one(&x), agg, &cfg).unwrap();
        let c2 = bootstrap_ci(&one(&x), agg, &cfg).unwrap();
        assert_eq!(bits(c1), bits(c2));
        let c3 = bootstrap_ci(&one(&x), agg, &BootstrapConfig { seed: 43, ..cfg }).unwrap();
        assert_ne!((c1.lo.to_bits(), c1.hi.to_bits()), (c3.lo.to_bits(), c3.hi.to_bits()), "{agg:?}");
        let d1 = bootstrap_diff_ci(&one(&x), &one(&y), agg, &cfg).unwrap();
        let d2 = bootstrap_diff_ci(&one(&x), &one(&y), agg, &cfg).unwrap();
        assert_eq!(bits(d1), bits(d2));
        let d3 = bootstrap_diff_ci(&one(&x), &one(&y), agg, &BootstrapConfig { seed: 43, ..cfg }).unwrap();
        assert_ne!((d1.lo.to_bits(), d1.hi.to_bits()), (d3.lo.to_bits(), d3.hi.to_bits()), "{agg:?}");
    }
}

#[test]
fn bad_input_is_a_typed_error() {
    let ok = [1.0, 2.0, 3.0];
    let cfg = BootstrapConfig::default();
    assert!(matches!(mean(&[]), Err(StatsError::Empty { .. })));
    assert!(matches!(iqm(&[]), Err(StatsError::Empty { .. })));
    assert!(matches!(median(&[1.0, f64::NAN]), Err(StatsError::NonFinite { index: 1, .. })));
    assert!(matches!(iqm(&[f64::INFINITY]), Err(StatsError::NonFinite { index: 0, .. })));
    let no_strata: [&[f64]; 0] = [];
    assert!(matches!(bootstrap_ci(&no_strata, Aggregate::Mean, &cfg), Err(StatsError::Empty { .. })));
    let empty_stratum: [&[f64]; 2] = [&ok, &[]];
    assert!(matches!(bootstrap_ci(&empty_stratum, Aggregate::Mean, &cfg), Err(StatsError::Empty { .. })));
    for confidence in [0.0, 1.0, -0.5, 1.5, f64::NAN] {
        let c = BootstrapConfig { confidence, ..cfg };
        assert!(matches!(bootstrap_ci(&one(&ok), Aggregate::Mean, &c), Err(StatsError::Confidence(_))), "{confidence}");
    }
    let c = BootstrapConfig { reps: 0, ..cfg };
    assert_eq!(bootstrap_ci(&one(&ok), Aggregate::Mean, &c), Err(StatsError::ZeroReps));
    assert_eq!(bootstrap_diff_ci(&one(&ok), &one(&ok), Aggregate::Mean, &c), Err(StatsError::ZeroReps));
    assert!(matches!(
        bootstrap_diff_ci(&one(&ok), &one(&[f64::NEG_INFINITY]), Aggregate::Mean, &cfg),
        Err(StatsError::NonFinite { .. })
    ));
    assert_eq!(welch_t_test(&ok, &[1.0]), Err(StatsError::TooFew { need: 2, got: 1 }));
    assert_eq!(welch_t_test(&[2.0, 2.0], &[1.0, 1.0]), Err(StatsError::ZeroVariance));
    assert!(matches!(probability_of_improvement(&[], &ok), Err(StatsError::Empty { .. })));
    let a: [&[f64]; 2] = [&ok, &ok];
    assert_eq!(probability_of_improvement_strata(&a, &one(&ok)), Err(StatsError::StrataMismatch { a: 2, b: 1 }));
}

#[test]
fn cvar_is_the_mean_of_the_worst_tail() {
    use safeswim_core::stats::cvar;
    let ten: Vec<f64> = (1..=10).map(f64::from).collect();
    assert_eq!(cvar(&ten, 0.9), 10.0, "the worst 10 % of ten values is the largest");
    let twenty: Vec<f64> = (1..=20).rev().map(f64::from).collect();
    assert_eq!(cvar(&twenty, 0.9), 19.5);
    assert_eq!(cvar(&ten, 0.0), 5.5, "CVaR_0 is the mean");
    assert_eq!(cvar(&[3.0, 1.0, 2.0], 0.9), 3.0, "at least one value");
    assert!(cvar(&[], 0.9).is_nan());
}
