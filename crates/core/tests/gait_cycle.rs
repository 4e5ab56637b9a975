//! The gait's cycle on synthetic records whose stroke period is known by construction.
//!
//! Each case builds 18 s at 20 Hz (360 steps) of joint commands and filtered lift around a
//! stroke of `T` steps and states the `H` it must give. The lift carries what makes a learned
//! gait's spectrum misleading: strong harmonics, stroke-to-stroke modulation, a start from rest,
//! drift and sensor noise. A period-doubled gait, whose commands alternate between two strokes,
//! must give `2T`.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use safeswim_core::cycle::{CycleTracker, GaitCycleDetector};
use safeswim_core::spectrum::{CycleDetectionConfig, CycleMethod, CycleSignal};
use safeswim_core::JointPair;
use std::f64::consts::PI;

const N: usize = 360;
/// The simulator's force noise per sample (towing_tank.toml, `force_noise_std`), applied here
/// at every control step, several times what survives its filter and decimation.
const SENSOR_NOISE_N: f64 = 0.02;

fn w(period: f64) -> f64 {
    2.0 * PI / period
}

/// A stroke of `period` steps: the hip a sinusoid, the knee with a second harmonic, as a
/// learned gait's commands look.
fn stroke(t: f64, period: f64) -> JointPair {
    let a = w(period) * t;
    JointPair::new(1.5 + 0.5 * a.sin(), 3.0 + 0.4 * (a + 1.2).sin() + 0.08 * (2.0 * a).sin())
}

fn commands(period: f64) -> Vec<JointPair> {
    (0..N).map(|t| stroke(t as f64, period)).collect()
}

/// Lift with fundamental `a1`, second harmonic `a2` and third `a3` (N).
fn harmonic_lift(period: f64, a1: f64, a2: f64, a3: f64) -> Vec<f64> {
    (0..N)
        .map(|t| {
            let a = w(period) * t as f64;
            0.05 + a1 * a.sin() + a2 * (2.0 * a + 0.7).sin() + a3 * (3.0 * a + 2.0).sin()
        })
        .collect()
}

fn with_noise(mut x: Vec<f64>, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::new(0.0, SENSOR_NOISE_N).unwrap();
    for v in &mut x {
        *v += normal.sample(&mut rng);
    }
    x
}

fn cfg(signal: CycleSignal) -> CycleDetectionConfig {
    CycleDetectionConfig { signal, ..CycleDetectionConfig::default() }
}

fn h_of(signal: CycleSignal, fz: &[f64], q: &[JointPair]) -> usize {
    GaitCycleDetector::new(cfg(signal)).detect(fz, q).unwrap().period_steps
}

/// `H` of a record whose true period is `period` steps: ⌊period⌋, or one less where the
/// refinement lands a hair below an integer.
fn assert_h(h: usize, period: f64, what: &str) {
    let expect = period.floor() as usize;
    assert!(h == expect || h + 1 == expect, "{what}: H = {h}, expected {expect}");
}

#[test]
fn harmonics_up_to_five_times_the_fundamental_give_the_stroke() {
    for period in [35.0, 38.0, 44.0] {
        for (a1, a2, a3) in [(0.2, 0.06, 0.02), (0.2, 0.2, 0.06), (0.2, 0.6, 0.1), (0.2, 1.0, 0.04), (0.2, 1.0, 0.3)] {
            let fz = with_noise(harmonic_lift(period, a1, a2, a3), 7);
            let what = format!("T = {period}, a = ({a1}, {a2}, {a3})");
            // Expected H = T from the commands, and from the lift alone.
            assert_h(h_of(CycleSignal::Commands, &fz, &commands(period)), period, &what);
            assert_h(h_of(CycleSignal::Lift, &fz, &[]), period, &format!("{what}, lift alone"));
        }
    }
}

/// Lift whose amplitude and phase wander by `m` (fraction) and `beta` (rad) over `k` strokes,
/// on two lift pulses per stroke.
fn modulated_lift(period: f64, m: f64, beta: f64, k: f64) -> Vec<f64> {
    (0..N)
        .map(|t| {
            let t = t as f64;
            let slow = w(period * k) * t;
            let a = w(period) * t + beta * (slow + 0.5).sin();
            (1.0 + m * slow.sin()) * (0.25 * a.sin() + 0.8 * (2.0 * a + 0.4).sin())
        })
        .collect()
}

#[test]
fn stroke_to_stroke_modulation_of_the_lift_keeps_the_stroke() {
    let period = 38.0;
    for k in [2.0, 3.0, 4.0] {
        for (m, beta) in [(0.05, 0.05), (0.15, 0.15), (0.3, 0.3), (0.3, 0.0), (0.0, 0.3)] {
            let fz = with_noise(modulated_lift(period, m, beta, k), 11);
            // Expected H = T: the commands stroke every T steps whatever the wake does.
            let what = format!("m = {m}, beta = {beta}, over {k} strokes");
            assert_h(h_of(CycleSignal::Commands, &fz, &commands(period)), period, &what);
            // The lift alone repeats at T to within the margin while the modulation is mild. A
            // phase swing of β over k strokes moves the dominant second harmonic by up to
            // 4β·sin(π/k) from one stroke to the next, D(T) ≈ (that)²/4: at β = 0.15 and k ≤ 4
            // that is 0.05–0.09, past the margin, and the wake is honestly k strokes long.
            if m <= 0.15 && beta <= 0.05 {
                assert_h(h_of(CycleSignal::Lift, &fz, &[]), period, &format!("{what}, lift alone"));
            }
        }
    }
}

#[test]
fn a_start_from_rest_and_slow_drift_keep_the_stroke() {
    let period = 36.0;
    let ramp = |t: f64| 1.0 - (-t / 30.0).exp(); // 1.5 s to settle
    let q: Vec<JointPair> = (0..N)
        .map(|t| {
            let t = t as f64;
            let s = stroke(t, period);
            // Out of the rest pose (1.5, 3.0), with the offsets creeping 0.15 rad per episode.
            JointPair::new(1.5 + ramp(t) * (s.hip - 1.5) + 0.15 * t / N as f64, 3.0 + ramp(t) * (s.knee - 3.0))
        })
        .collect();
    let fz: Vec<f64> = harmonic_lift(period, 0.2, 0.6, 0.1)
        .iter()
        .enumerate()
        .map(|(t, v)| {
            let s = t as f64 / 20.0;
            ramp(t as f64) * v + 0.2 * s / 18.0 + 0.1 * (2.0 * PI * 0.03 * s).sin()
        })
        .collect();
    let fz = with_noise(fz, 3);
    // Expected H = T = 36.
    assert_h(h_of(CycleSignal::Commands, &fz, &q), period, "commands");
    assert_h(h_of(CycleSignal::Lift, &fz, &[]), period, "lift alone");
}

/// A gait whose commands alternate between two strokes: a subharmonic of `b` on the hip and the
/// knee, and the lift with it.
fn doubled(period: f64, b: f64) -> (Vec<f64>, Vec<JointPair>) {
    let q = (0..N)
        .map(|t| {
            let t = t as f64;
            let s = stroke(t, period);
            let half = w(2.0 * period) * t;
            JointPair::new(s.hip + b * 0.5 * half.sin(), s.knee + b * 0.4 * (half + 0.3).cos())
        })
        .collect();
    let fz = (0..N)
        .map(|t| {
            let a = w(period) * t as f64;
            0.2 * a.sin() + 0.6 * (2.0 * a).sin() + b * 0.3 * (0.5 * a).sin()
        })
        .collect();
    (with_noise(fz, 5), q)
}

#[test]
fn a_period_doubled_gait_is_found_at_twice_the_stroke() {
    for period in [34.0, 38.0] {
        for b in [0.5, 1.0] {
            let (fz, q) = doubled(period, b);
            // Expected H = 2T: the gait repeats only every other stroke.
            let what = format!("T = {period}, b = {b}");
            assert_h(h_of(CycleSignal::Commands, &fz, &q), 2.0 * period, &what);
            assert_h(h_of(CycleSignal::Lift, &fz, &[]), 2.0 * period, &format!("{what}, lift alone"));
        }
    }
}

#[test]
fn confidence_and_closure_are_reported_at_h() {
    let period = 40.0;
    let fz = harmonic_lift(period, 0.2, 0.6, 0.1);
    let c = GaitCycleDetector::new(CycleDetectionConfig::default()).detect(&fz, &commands(period)).unwrap();
    assert_eq!(c.period_steps, 40);
    assert_eq!(c.signal, CycleSignal::Commands);
    // Only the detrending of 6.75 strokes leaves a trace.
    assert!(c.confidence > 0.999, "{c:?}");
    assert!(c.closure_error_rad < 1e-12, "{c:?}");
    // Half a cycle off, the commands are as far from closing as they can be: hand-computed RMS
    // of q(t + T/2) − q(t) for the stroke, 2·(0.5, 0.4) in amplitude (the knee's small second
    // harmonic closes at T/2), over a sine → √(2·(0.5² + 0.4²)).
    let off = safeswim_core::cycle::closure_error(&commands(period), 20, 90);
    assert!((off - (2.0 * (0.25 + 0.16_f64)).sqrt()).abs() < 0.01, "{off}");
    // A limb standing still leaves the lift to decide.
    let still = vec![JointPair::new(1.5, 3.0); N];
    let c = GaitCycleDetector::new(CycleDetectionConfig::default()).detect(&fz, &still).unwrap();
    assert_eq!((c.signal, c.period_steps), (CycleSignal::Lift, 40));
    assert!(c.closure_error_rad < 1e-12);
}

/// Lift whose fundamental dominates, with an amplitude beat of `m` over `k` strokes.
fn beat_lift(period: f64, m: f64, k: f64) -> Vec<f64> {
    (0..N)
        .map(|t| {
            let t = t as f64;
            let a = w(period) * t;
            (1.0 + m * (w(period * k) * t).sin()) * (a.sin() + 0.3 * (2.0 * a + 0.4).sin())
        })
        .collect()
}

/// The case the spectral rule gets wrong: a 20 % amplitude beat over three strokes puts lines at
/// 2/3 and 4/3 of the stroke frequency, and `fundamental` explains them with a period of three
/// strokes. The time-domain check keeps the stroke; switched off, the record locks onto 3T.
#[test]
fn without_the_time_domain_check_a_subharmonic_locks() {
    let period = 38.0;
    let fz = with_noise(beat_lift(period, 0.2, 3.0), 2);
    let checked = h_of(CycleSignal::Lift, &fz, &[]);
    assert_h(checked, period, "periodicity on the lift");
    let spectral =
        GaitCycleDetector::new(CycleDetectionConfig { method: CycleMethod::Fundamental, ..cfg(CycleSignal::Lift) })
            .detect(&fz, &[])
            .unwrap()
            .period_steps;
    assert!(spectral >= 3 * checked - 1, "the spectral rule should lock onto a multiple here: H = {spectral}");
}

#[test]
fn the_tracker_holds_a_jump_without_evidence_and_follows_one_with_it() {
    let period = 38.0;
    let lift = CycleDetectionConfig { signal: CycleSignal::Lift, ..CycleDetectionConfig::default() };
    let mut det = GaitCycleDetector::new(lift);
    let mut tracker = CycleTracker::default();
    let steady = with_noise(harmonic_lift(period, 0.2, 0.6, 0.1), 1);
    let first = tracker.track(&mut det, &steady, &[]).unwrap();
    assert_eq!((first.raw.period_steps, first.accepted.period_steps, first.held), (38, 38, false));
    // A strong beat over two strokes (28 %): on its own the record repeats better over two
    // strokes and the raw estimate says so, but not by twice the margin, so H stays.
    let beat = with_noise(beat_lift(period, 0.28, 2.0), 2);
    let alone = GaitCycleDetector::new(lift).detect(&beat, &[]).unwrap();
    assert!(alone.period_steps >= 74, "the beat alone should look like 2T: {alone:?}");
    let t = tracker.track(&mut det, &beat, &[]).unwrap();
    assert_eq!(t.raw.period_steps, alone.period_steps);
    assert!(t.held, "{t:?}");
    assert_h(t.accepted.period_steps, period, "held");
    // A genuinely period-doubled gait is clear evidence: the tracker follows.
    let (fz, _) = doubled(period, 1.0);
    let t = tracker.track(&mut det, &fz, &[]).unwrap();
    assert!(!t.held, "{t:?}");
    assert_h(t.accepted.period_steps, 2.0 * period, "doubled");
    // A gradual change of stroke is no jump: accepted as it comes.
    let faster = with_noise(harmonic_lift(33.0, 0.2, 0.6, 0.1), 4);
    let mut tracker = CycleTracker { accepted: Some(period) };
    let t = tracker.track(&mut det, &faster, &[]).unwrap();
    assert!(!t.held);
    assert_h(t.accepted.period_steps, 33.0, "faster");
    // The spectral rules are not tracked: the same unsupported jump is taken as it comes.
    let spectral = CycleDetectionConfig { method: CycleMethod::Fundamental, ..lift };
    let mut det = GaitCycleDetector::new(spectral);
    let mut tracker = CycleTracker { accepted: Some(period / 2.0) };
    let t = tracker.track(&mut det, &steady, &[]).unwrap();
    assert!(!t.held && t.accepted.period == t.raw.period, "{t:?}");
    assert_h(t.accepted.period_steps, period, "fundamental");
}

#[test]
fn the_paper_rules_stay_selectable() {
    // Two lift pulses per stroke 3× the fundamental: `dominant` halves the stroke, as the
    // paper's rule does, `fundamental` and `periodicity` keep it.
    let period = 40.0;
    let fz = harmonic_lift(period, 0.2, 0.6, 0.0);
    let with = |method| {
        GaitCycleDetector::new(CycleDetectionConfig { method, ..CycleDetectionConfig::default() })
            .detect(&fz, &commands(period))
            .unwrap()
    };
    assert_eq!(with(CycleMethod::Dominant).period_steps, 20);
    assert_eq!(with(CycleMethod::Fundamental).period_steps, 40);
    assert_eq!(with(CycleMethod::Periodicity).period_steps, 40);
    // The spectral rules read the lift even with commands present, and still report closure.
    let d = with(CycleMethod::Dominant);
    assert_eq!(d.signal, CycleSignal::Lift);
    assert!(d.closure_error_rad > 0.1, "half a stroke does not close: {d:?}");
}
