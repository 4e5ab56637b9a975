//! The gait's own cycle `H`: spectral candidates checked in the time domain, and a tracker that
//! keeps a run's cycle from jumping to a multiple of itself.
//!
//! One cycle length serves the lift cost and the PID's `J_C`, the cycle-loss segments, every
//! evaluation, `record-gait` and the quadruped's half-cycle offset, the Python envs' online cost
//! and the rig. [`GaitCycleDetector::detect`] finds it for one record:
//!
//! 1. **The signal.** The commanded joint set-points are the gait itself: they are what the
//!    policy chose and what `record-gait` hands to the quadruped, they are known exactly in
//!    simulation and on the rig alike (no sensor noise), and they carry none of the
//!    hydrodynamic lines of the lift (two lift pulses per stroke, stroke-to-stroke variation
//!    of the wake). With [`CycleSignal::Commands`] (the default) they are the primary signal
//!    whenever they oscillate by at least `min_command_amplitude_rad`; otherwise (a limb
//!    standing still, a record without commands) the lift `Fz` is analysed instead.
//! 2. **Spectral stage.** The dominant line of the signal's DFT ([`CycleDetector`], the joint
//!    with the larger line for commands) says whether the commands oscillate and gives the
//!    period `T_d` that stands when the record is too short to hold two cycles.
//! 3. **Time-domain check.** On the later `1 − settle_fraction` of the record, the normalised
//!    squared difference
//!    `D(τ) = Σ‖x_{t+τ} − x_t‖² / Σ(‖x_{t+τ}‖² + ‖x_t‖²)` (each term about its mean, so a
//!    linear drift drops out) is computed at every lag up to half the analysed part. It is 0
//!    for a record that repeats exactly at `τ`, about 1 for an unrelated shift and 2 for a
//!    sign flip: one minus the normalised square difference function of McLeod & Wyvill's
//!    pitch method ("A smarter way to find pitch", 2005). Every period of the record, the
//!    spectral line's and its multiples and sub-multiples among them, is a *key minimum* of
//!    `D`: the lowest point of a stretch of lags with `D < 1` after `D` first rose above 1.
//!    The period is the **shortest key minimum with `1 − D(τ) ≥ k·(1 − D_min)`**,
//!    `k = 1 − repeat_margin`: a longer period `m·T` wins over `T` only when the record
//!    repeats at `m·T` clearly better than at `T`. This is how pitch trackers avoid octave
//!    errors; see `docs/decisions.md`, "The gait's own cycle", for the margin and for why the
//!    loudest line alone does not choose (a chattering joint can own it).
//! 4. The chosen lag is refined by a parabola through `D` at its neighbours; `H = ⌊P⌋` of that
//!    period `P` (the paper's floor of `f_s/f*`).
//!
//! Each [`GaitCycle`] carries its confidence `1 − D(H)` on the primary signal and the joint
//! commands' closure error at `H`. The paper's spectral rules (`dominant`, and `fundamental`,
//! the default before this module) stay selectable through [`CycleMethod`]: they analyse the
//! lift alone and skip the time-domain check.
//!
//! Across the episodes of a run, [`CycleTracker`] accepts an estimate that jumps from the last
//! accepted period by an integer ratio only on clear evidence from the same record (twice the
//! margin above); otherwise it keeps the last period, re-measured on the record. Both the raw
//! and the accepted `H` are logged.
//!
//! ```
//! use safeswim_core::cycle::GaitCycleDetector;
//! use safeswim_core::spectrum::CycleDetectionConfig;
//! use safeswim_core::JointPair;
//! use std::f64::consts::PI;
//! // A 38-step stroke whose lift has two pulses per stroke and a slow 4-stroke beat.
//! let w = 2.0 * PI / 38.0;
//! let commands: Vec<JointPair> =
//!     (0..360).map(|t| JointPair::new(1.5 + 0.5 * (w * t as f64).sin(), 3.0 + 0.4 * (w * t as f64 + 1.0).sin())).collect();
//! let fz: Vec<f64> =
//!     (0..360).map(|t| { let t = t as f64; (1.0 + 0.15 * (w * t / 4.0).sin()) * (0.2 * (w * t).sin() + (2.0 * w * t).sin()) }).collect();
//! let mut det = GaitCycleDetector::new(CycleDetectionConfig::default());
//! let cycle = det.detect(&fz, &commands).unwrap();
//! assert_eq!(cycle.period_steps, 38);
//! assert!(cycle.confidence > 0.99 && cycle.closure_error_rad < 1e-9);
//! ```

use crate::joint::JointPair;
use crate::spectrum::{
    CycleDetectionConfig, CycleDetector, CycleMethod, CycleSignal, SpectrumError, MIN_PERIOD_STEPS, MIN_SAMPLES,
};
use serde::{Deserialize, Serialize};

/// How far (relative) a candidate period is refined in the time domain: wider than the spectral
/// peak's error on an 18 s record, narrower than half the gap between neighbouring multiples.
const REFINE_SPAN: f64 = 0.07;

/// Two periods whose ratio is within this fraction of an integer `k ≥ 2` are taken as one
/// being `k` times the other (a harmonic or subharmonic lock).
const INTEGER_RATIO_TOLERANCE: f64 = 0.1;

/// The cycle of one record.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GaitCycle {
    /// Cycle length `H = ⌊period⌋` (control steps), at least 2.
    pub period_steps: usize,
    /// The refined period `P` (control steps, fractional).
    pub period: f64,
    /// Cycle frequency `f_s / P` (Hz).
    pub frequency_hz: f64,
    /// `1 − D(H)` on the signal the period was read from, clamped to `[0, 1]`: 1 for a record
    /// that repeats exactly every `H` steps.
    pub confidence: f64,
    /// RMS over the analysed part of `‖q_{t+H} − q_t‖` of the joint commands (rad); `NaN`
    /// without commands.
    pub closure_error_rad: f64,
    /// The signal the period was read from.
    pub signal: CycleSignal,
}

/// A record's channels over its analysed (settled) part, for `D(τ)`.
#[derive(Debug, Default, Clone)]
struct Record {
    channels: Vec<Vec<f64>>,
}

impl Record {
    /// Steps `start..n` of each of `channels` channels, `value(channel, step)`.
    fn fill(&mut self, channels: usize, start: usize, value: impl Fn(usize, usize) -> f64, n: usize) {
        self.channels.resize_with(channels, Vec::new);
        for (c, out) in self.channels.iter_mut().enumerate() {
            out.clear();
            out.extend((start..n).map(|t| value(c, t)));
        }
    }

    fn len(&self) -> usize {
        self.channels.first().map_or(0, Vec::len)
    }

    /// Longest lag analysed: the record must hold the cycle twice.
    fn max_lag(&self) -> usize {
        self.len() / 2
    }

    /// `D(τ)`; `NaN` where the lag leaves nothing to compare or the record is flat.
    ///
    /// Each channel's differences `x_{t+τ} − x_t` are taken about their mean and each window
    /// about its own mean: a linear drift shifts every difference by the same amount and drops
    /// out, while a record periodic in `τ` still gives exactly 0 (detrending the record
    /// instead would fit a slope to a few cycles and pull the minimum to shorter lags).
    fn difference(&self, lag: usize) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for x in &self.channels {
            if lag == 0 || lag >= x.len() {
                return f64::NAN;
            }
            let (a, b) = (&x[..x.len() - lag], &x[lag..]);
            let len = a.len() as f64;
            let mean = |v: &[f64]| v.iter().sum::<f64>() / len;
            let (ma, mb) = (mean(a), mean(b));
            let md = mb - ma;
            for (&p, &q) in a.iter().zip(b) {
                num += (q - p - md).powi(2);
                den += (p - ma).powi(2) + (q - mb).powi(2);
            }
        }
        if den > 0.0 {
            num / den
        } else {
            f64::NAN
        }
    }

    /// The local minimum of `D` within ±[`REFINE_SPAN`] of `centre` (the lowest lag there,
    /// shorter on ties), refined: `(period, D)`. `None` when `centre` is outside
    /// `[min_lag, max_lag]` or the lowest point is at the window's edge (no minimum near it).
    fn best_near(&self, centre: f64, min_lag: usize) -> Option<(f64, f64)> {
        let max_lag = self.max_lag();
        if !(centre.is_finite() && centre >= min_lag as f64 - 0.5 && centre <= max_lag as f64 + 0.5) {
            return None;
        }
        let lo = ((centre * (1.0 - REFINE_SPAN)).floor() as usize).max(min_lag).max(1);
        let hi = ((centre * (1.0 + REFINE_SPAN)).ceil() as usize).min(max_lag);
        let mut best: Option<(usize, f64)> = None;
        for lag in lo..=hi {
            let d = self.difference(lag);
            if d.is_finite() && best.is_none_or(|(_, b)| d < b) {
                best = Some((lag, d));
            }
        }
        let (lag, d0) = best.filter(|&(lag, _)| lag > lo && lag < hi)?;
        Some((refine(lag, self.difference(lag - 1), d0, self.difference(lag + 1)), d0))
    }

    /// The key minima of `D` over lags `1..=max_lag`, shortest first, as refined `(period, D)`:
    /// in every stretch of lags where `D < 1` (the record correlates positively with its
    /// shift), its lowest point, except in the first stretch, which starts at lag 0 where every
    /// record matches itself. A stretch still open at `max_lag` counts only if its lowest point
    /// lies inside it. These are McLeod & Wyvill's key maxima of the NSDF `1 − D`.
    fn key_minima(&self, min_lag: usize) -> Vec<(f64, f64)> {
        let max_lag = self.max_lag();
        let d: Vec<f64> = (0..=max_lag).map(|lag| if lag == 0 { 0.0 } else { self.difference(lag) }).collect();
        let refined =
            |lag: usize| (refine(lag, d[lag - 1], d[lag], d.get(lag + 1).copied().unwrap_or(f64::NAN)), d[lag]);
        let (mut out, mut above, mut best) = (Vec::new(), false, None::<usize>);
        for lag in 1..=max_lag {
            let v = d[lag];
            if !v.is_finite() || v >= 1.0 {
                above |= v >= 1.0;
                if let Some(b) = best.take() {
                    out.push(refined(b));
                }
            } else if above && lag >= min_lag && best.is_none_or(|b| v < d[b]) {
                best = Some(lag);
            }
        }
        if let Some(b) = best.filter(|&b| b < max_lag) {
            out.push(refined(b));
        }
        out
    }
}

/// The lag of the vertex of the parabola through `D` at `lag − 1, lag, lag + 1`, within half a
/// step of `lag`; `lag` itself where the three do not curve upwards.
fn refine(lag: usize, dm: f64, d0: f64, dp: f64) -> f64 {
    let curvature = dm - 2.0 * d0 + dp;
    let offset = if curvature > 0.0 { (0.5 * (dm - dp) / curvature).clamp(-0.5, 0.5) } else { 0.0 };
    lag as f64 + offset
}

/// RMS over `t ∈ [start, n − h)` of `‖q_{t+h} − q_t‖` (rad). A record too short for that
/// range starts earlier, as late as it can; `NaN` when it does not hold `h + 1` commands.
pub fn closure_error(commands: &[JointPair], h: usize, start: usize) -> f64 {
    let n = commands.len();
    if h == 0 || h >= n {
        return f64::NAN;
    }
    let start = start.min(n - h - 1);
    let sum: f64 = (start..n - h)
        .map(|t| {
            let (a, b) = (commands[t], commands[t + h]);
            (b.hip - a.hip).powi(2) + (b.knee - a.knee).powi(2)
        })
        .sum();
    (sum / (n - h - start) as f64).sqrt()
}

/// `H = ⌊P⌋`, at least [`MIN_PERIOD_STEPS`]; the tiny allowance keeps an exact integer period
/// from flooring one step short through round-off.
pub fn steps_of(period: f64) -> usize {
    let h = (period + 1e-9).floor();
    if h.is_finite() && h >= MIN_PERIOD_STEPS as f64 {
        h as usize
    } else {
        MIN_PERIOD_STEPS
    }
}

/// The integer `k ≥ 2` with `longer ≈ k · shorter` (within 10 % of `k`), if the two periods are
/// so related: a harmonic or subharmonic lock of one onto the other.
pub fn integer_ratio(a: f64, b: f64) -> Option<f64> {
    let ratio = if a >= b { a / b } else { b / a };
    let k = ratio.round();
    (k >= 2.0 && (ratio - k).abs() <= INTEGER_RATIO_TOLERANCE * k).then_some(k)
}

/// Finds the gait's cycle in records of lift and joint commands; see the [module docs](self).
/// Keeps its FFT plans and buffers, so repeated records of one length allocate little.
#[derive(Debug)]
pub struct GaitCycleDetector {
    cfg: CycleDetectionConfig,
    spectral: CycleDetector,
    record: Record,
    /// Which signal `record` holds and the first analysed step, after the last detection.
    last: Option<(CycleSignal, usize)>,
    scratch: Vec<f64>,
}

impl GaitCycleDetector {
    /// A detector with settings `cfg` (checked on each detection).
    pub fn new(cfg: CycleDetectionConfig) -> Self {
        let spectral = CycleDetectionConfig { method: CycleMethod::Dominant, ..cfg };
        GaitCycleDetector {
            spectral: CycleDetector::new(if cfg.method == CycleMethod::Periodicity { spectral } else { cfg }),
            cfg,
            record: Record::default(),
            last: None,
            scratch: Vec::new(),
        }
    }

    /// The settings.
    pub fn config(&self) -> &CycleDetectionConfig {
        &self.cfg
    }

    /// The cycle of one record: its filtered lift `fz` and the joint commands of the same steps.
    /// Either may be empty when there is none (a lift-only log, a command trajectory); when
    /// both are given they must be equally long.
    pub fn detect(&mut self, fz: &[f64], commands: &[JointPair]) -> Result<GaitCycle, SpectrumError> {
        self.cfg.validate()?;
        self.last = None;
        if !commands.is_empty() && !fz.is_empty() && commands.len() != fz.len() {
            return Err(SpectrumError::LengthMismatch { signal: fz.len(), commands: commands.len() });
        }
        if let Some(index) = commands.iter().position(|c| !c.is_finite()) {
            return Err(SpectrumError::NonFinite { index, value: f64::NAN });
        }
        let n = fz.len().max(commands.len());
        if n < MIN_SAMPLES {
            return Err(SpectrumError::TooShort { len: n, min: MIN_SAMPLES });
        }
        let start = self.cfg.settle_start(n);
        if self.cfg.method != CycleMethod::Periodicity {
            // The paper's spectral rules, on the lift alone; the time-domain figures are reported.
            let est = self.spectral.detect(fz)?;
            self.record.fill(1, start, |_, t| fz[t], n);
            self.last = Some((CycleSignal::Lift, start));
            let h = est.period_steps;
            return Ok(GaitCycle {
                period_steps: h,
                period: self.cfg.sample_rate_hz / est.frequency_hz,
                frequency_hz: est.frequency_hz,
                confidence: confidence(self.record.difference(h)),
                closure_error_rad: closure_error(commands, h, start),
                signal: CycleSignal::Lift,
            });
        }
        let from_commands =
            if (self.cfg.signal == CycleSignal::Commands || fz.is_empty()) && commands.len() >= start + MIN_SAMPLES {
                self.command_line(commands, start)?
            } else {
                None
            };
        let (signal, dominant_hz) = match from_commands {
            Some(f) => {
                self.record.fill(2, start, |c, t| commands[t].to_array()[c], n);
                (CycleSignal::Commands, f)
            }
            None => {
                if fz.is_empty() {
                    return Err(SpectrumError::NoEnergy);
                }
                let tail = &fz[start..];
                if let Some(index) = fz.iter().position(|v| !v.is_finite()) {
                    return Err(SpectrumError::NonFinite { index, value: fz[index] });
                }
                let est = self.spectral.detect(tail)?;
                self.record.fill(1, start, |_, t| fz[t], n);
                (CycleSignal::Lift, est.frequency_hz)
            }
        };
        self.last = Some((signal, start));
        let t_d = self.cfg.sample_rate_hz / dominant_hz;
        let min_lag = ((self.cfg.sample_rate_hz / self.cfg.max_hz).ceil() as usize).max(MIN_PERIOD_STEPS);
        let minima = self.record.key_minima(min_lag);
        let Some(d_min) = minima.iter().map(|c| c.1).min_by(f64::total_cmp) else {
            // The record does not hold two cycles of anything (a short window, no steady
            // gait): the spectrum's period stands, with the confidence the record gives it.
            let h = steps_of(t_d);
            return Ok(self.cycle(t_d, self.record.difference(h), commands, signal, start, h));
        };
        // The shortest key minimum with `1 − D ≥ k·(1 − D_min)`, solved for D.
        let m = self.cfg.repeat_margin;
        let bar = m + (1.0 - m) * d_min;
        let (period, d) = minima.iter().copied().find(|&(_, d)| d <= bar).expect("the deepest minimum passes");
        let h = steps_of(period);
        let d_h = self.record.difference(h);
        Ok(self.cycle(period, if d_h.is_finite() { d_h } else { d }, commands, signal, start, h))
    }

    fn cycle(
        &self,
        period: f64,
        d: f64,
        commands: &[JointPair],
        signal: CycleSignal,
        start: usize,
        h: usize,
    ) -> GaitCycle {
        GaitCycle {
            period_steps: h,
            period,
            frequency_hz: self.cfg.sample_rate_hz / period,
            confidence: confidence(d),
            closure_error_rad: closure_error(commands, h, start),
            signal,
        }
    }

    /// The dominant frequency of the joint with the larger command oscillation, or `None`
    /// when neither oscillates by `min_command_amplitude_rad`.
    fn command_line(&mut self, commands: &[JointPair], start: usize) -> Result<Option<f64>, SpectrumError> {
        let mut best: Option<(f64, f64)> = None; // (amplitude, frequency)
        for joint in 0..2 {
            self.scratch.clear();
            self.scratch.extend(commands[start..].iter().map(|c| c.to_array()[joint]));
            match self.spectral.detect(&self.scratch) {
                Ok(e) if best.is_none_or(|(a, _)| e.peak_magnitude > a) => {
                    best = Some((e.peak_magnitude, e.frequency_hz))
                }
                Ok(_)
                | Err(SpectrumError::NoEnergy | SpectrumError::EmptyBand { .. } | SpectrumError::TooShort { .. }) => {}
                Err(e) => return Err(e),
            }
        }
        Ok(best.filter(|&(a, _)| a >= self.cfg.min_command_amplitude_rad).map(|(_, f)| f))
    }

    /// `H` and its cycle for this record when the run's last accepted period was `previous`:
    /// the raw estimate unless it jumped by an integer ratio without clear evidence (see
    /// [`CycleTracker`]). Call right after [`detect`](Self::detect) on the same record.
    fn reconcile(&self, raw: &GaitCycle, previous: f64, commands: &[JointPair]) -> (GaitCycle, bool) {
        let Some((signal, start)) = self.last else { return (*raw, false) };
        if signal != raw.signal || integer_ratio(raw.period, previous).is_none() {
            return (*raw, false);
        }
        let min_lag = MIN_PERIOD_STEPS;
        let Some((p_prev, d_prev)) = self.record.best_near(previous, min_lag) else { return (*raw, false) };
        let d_raw = 1.0 - raw.confidence;
        let m = self.cfg.repeat_margin;
        // Twice the evidence the within-record choice needs.
        let clear = if raw.period > previous {
            1.0 - d_raw >= (1.0 - d_prev) / (1.0 - 2.0 * m).max(f64::MIN_POSITIVE)
        } else {
            1.0 - d_raw >= (1.0 - m / 2.0) * (1.0 - d_prev)
        };
        if clear {
            return (*raw, false);
        }
        let h = steps_of(p_prev);
        let d_h = self.record.difference(h);
        (self.cycle(p_prev, if d_h.is_finite() { d_h } else { d_prev }, commands, signal, start, h), true)
    }
}

fn confidence(d: f64) -> f64 {
    if d.is_finite() {
        (1.0 - d).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// The cycle a run has accepted so far; one per run, saved with its checkpoint.
///
/// An estimate whose period is an integer ratio `k ≥ 2` away from the last accepted one (a
/// harmonic or subharmonic jump) is accepted only when the same record shows it clearly: a
/// longer period must pass the within-record rule with twice the margin (`1 − D` at the new
/// period at least `1/(1 − 2·margin)` times that at the old one), a shorter one must repeat
/// within half the margin of the old. Otherwise the old period, re-measured on the record,
/// stays. Gradual changes and jumps by other ratios are accepted as they come. With the
/// spectral rules (`dominant`, `fundamental`) every estimate is accepted, as before the tracker.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct CycleTracker {
    /// The last accepted period (steps, fractional); `None` before the first detection.
    pub accepted: Option<f64>,
}

/// One record's raw and accepted cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedCycle {
    /// The record's own estimate.
    pub raw: GaitCycle,
    /// What the run uses: `raw`, or the earlier period where a jump lacked evidence.
    pub accepted: GaitCycle,
    /// Whether `accepted` is the earlier period held against the raw estimate.
    pub held: bool,
}

impl CycleTracker {
    /// Detects the record's cycle with `detector` and accepts it or holds the earlier one.
    pub fn track(
        &mut self,
        detector: &mut GaitCycleDetector,
        fz: &[f64],
        commands: &[JointPair],
    ) -> Result<TrackedCycle, SpectrumError> {
        let raw = detector.detect(fz, commands)?;
        // The paper's spectral rules stay what they were, episode by episode, for comparison.
        let tracks = detector.cfg.method == CycleMethod::Periodicity;
        let (accepted, held) = match self.accepted {
            Some(previous) if tracks => detector.reconcile(&raw, previous, commands),
            _ => (raw, false),
        };
        self.accepted = Some(accepted.period);
        Ok(TrackedCycle { raw, accepted, held })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const N: usize = 360;

    #[test]
    fn difference_is_zero_at_the_period_and_two_at_a_sign_flip() {
        let mut r = Record::default();
        let x: Vec<f64> = (0..200).map(|t| (2.0 * PI * t as f64 / 20.0).sin()).collect();
        r.fill(1, 0, |_, t| x[t], 200);
        assert!(r.difference(20) < 1e-20, "{}", r.difference(20));
        assert!((r.difference(10) - 2.0).abs() < 0.02, "{}", r.difference(10));
        // A quarter period: sin against cos, uncorrelated.
        assert!((r.difference(5) - 1.0).abs() < 0.02, "{}", r.difference(5));
        let (p, d) = r.best_near(20.0, 2).unwrap();
        // The parabola through the neighbours may lean a little: the two windows differ in length.
        assert!((p - 20.0).abs() < 1e-2 && d < 1e-20, "{p} {d}");
        assert!(r.best_near(150.0, 2).is_none(), "beyond half the record");
    }

    #[test]
    fn the_period_of_a_non_integer_cycle_is_refined_between_steps() {
        let mut r = Record::default();
        let x: Vec<f64> = (0..300).map(|t| (2.0 * PI * t as f64 / 37.6).sin()).collect();
        r.fill(1, 0, |_, t| x[t], 300);
        let (p, _) = r.best_near(37.0, 2).unwrap();
        assert!((p - 37.6).abs() < 0.1, "{p}");
        assert_eq!(steps_of(p), 37);
    }

    #[test]
    fn integer_ratios() {
        assert_eq!(integer_ratio(152.0, 38.0), Some(4.0));
        assert_eq!(integer_ratio(19.0, 38.0), Some(2.0));
        assert_eq!(integer_ratio(115.0, 38.0), Some(3.0));
        assert_eq!(integer_ratio(40.0, 38.0), None);
        assert_eq!(integer_ratio(57.0, 38.0), None); // 1.5
        assert_eq!(steps_of(38.0 - 1e-12), 38);
        assert_eq!(steps_of(0.5), MIN_PERIOD_STEPS);
    }

    #[test]
    fn closure_error_of_a_hand_made_case() {
        // Hip steps by 0.1 rad every step, knee still: every pair H apart differs by 0.1·H.
        let q: Vec<JointPair> = (0..10).map(|t| JointPair::new(0.1 * t as f64, 3.0)).collect();
        assert!((closure_error(&q, 3, 0) - 0.3).abs() < 1e-12);
        assert!(closure_error(&q, 10, 0).is_nan());
        // Too late a start moves back to hold one pair.
        assert!((closure_error(&q, 3, 8) - 0.3).abs() < 1e-12);
        assert!(closure_error(&[], 3, 0).is_nan());
    }

    #[test]
    fn mismatched_or_bad_commands_are_errors() {
        let mut det = GaitCycleDetector::new(CycleDetectionConfig::default());
        let fz: Vec<f64> = (0..N).map(|t| (t as f64 * 0.3).sin()).collect();
        let q = vec![JointPair::new(1.0, 3.0); N - 1];
        assert!(matches!(det.detect(&fz, &q), Err(SpectrumError::LengthMismatch { .. })));
        let mut q = vec![JointPair::new(1.0, 3.0); N];
        q[5].knee = f64::INFINITY;
        assert!(matches!(det.detect(&fz, &q), Err(SpectrumError::NonFinite { index: 5, .. })));
    }
}
