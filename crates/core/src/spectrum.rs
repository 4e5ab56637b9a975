//! Paddling frequency and cycle length `H` of a signal, by DFT: the spectral stage of the
//! gait's cycle.
//!
//! [`crate::cycle::GaitCycleDetector`] is what the learner, the evaluation, `record-gait`, the
//! Python envs and the rig use: it takes this module's spectral candidates and checks them in
//! the time domain. [`CycleDetector::detect`] on its own analyses one signal and does, in order:
//!
//! 1. remove the mean and the least-squares straight line (sensor bias and its linear drift);
//! 2. multiply by a Hann window, so the leakage of whatever drift is left (and of the cut at the
//!    episode's ends) falls off fast instead of masking the gait's peak;
//! 3. zero-pad to `zero_pad_factor` × the length, rounded up to an even length with prime
//!    factors 2, 3 and 5 only (fast for `realfft`); padding interpolates the spectrum, it adds no
//!    resolution but makes the peak easy to locate;
//! 4. zero the bins below `drift_cutoff_hz` and pick the cycle's bin `k*` in
//!    `[min_hz, max_hz]` by the configured [`CycleMethod`]:
//!    - `dominant` (the paper read literally): the largest `|X_k|`; the `periodicity` method
//!      starts from it;
//!    - `fundamental`: the signal's own period, read from all of the signal's
//!      lines. A paddle's lift often peaks at the stroke's second harmonic (two lift pulses per
//!      stroke), so the dominant line can be `m·f` rather than `f`. A *line* is a local maximum
//!      of `|X|` at least `min_line_fraction` × the dominant peak and `min_line_snr` × the
//!      band's median `|X|` (the noise floor); Hann sidelobes (−31 dB, 2.8 %) stay below the
//!      default 5 %. The cycle frequency is `f_d / m` for the smallest `m ≤ harmonics` whose
//!      multiples explain the most line magnitude (a line within a quarter of an unpadded bin,
//!      `f_s / 4n`, of a multiple). A signal periodic in `T` is also periodic in `2T`, so the rule for real
//!      ties is the shortest period: a sub-multiple wins only if a line of its own, too weak to
//!      be noise or leakage, needs it. Lines closer to zero than the Hann main lobe's
//!      half-width (`2 f_s / n`) are not considered: there one line's shoulders could pass for
//!      another, and in a record of fewer than two cycles only the dominant line counts;
//! 5. refine the frequency by a parabola through the log magnitudes of the dominant peak and
//!    its two neighbours (exact for a Gaussian-shaped peak, nearly so for the Hann main lobe),
//!    then divide it by `m`;
//! 6. `H = ⌊f_s / f*⌋`, at least 2 ([`cycle_length`]).
//!
//! ```
//! use safeswim_core::spectrum::{CycleDetectionConfig, CycleDetector};
//! // 18 s of lift at 20 Hz: a 0.45 Hz paddling cycle on a 0.2 N mean lift.
//! let fz: Vec<f64> = (0..360)
//!     .map(|t| 0.2 + (2.0 * std::f64::consts::PI * 0.45 * t as f64 / 20.0).sin())
//!     .collect();
//! let mut det = CycleDetector::new(CycleDetectionConfig::default());
//! let est = det.detect(&fz).unwrap();
//! assert!((est.frequency_hz - 0.45).abs() < 1e-3);
//! assert_eq!(est.period_steps, 44); // ⌊20 / 0.45⌋
//! ```

use crate::cost::HalfCycleLag;
use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::fmt;
use std::sync::Arc;

/// Fewest samples [`CycleDetector::detect`] accepts.
pub const MIN_SAMPLES: usize = 8;

/// Smallest cycle length [`cycle_length`] returns (steps): a half cycle needs at least one step.
pub const MIN_PERIOD_STEPS: usize = 2;

/// How the gait's cycle is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CycleMethod {
    /// Spectral candidates checked in the time domain on the joint commands (or the lift):
    /// the shortest period at which the record repeats nearly as well as at any candidate
    /// ([`crate::cycle`]). [`CycleDetector`] alone gives only its spectral stage, the dominant
    /// line.
    #[default]
    Periodicity,
    /// The dominant line's lowest sub-multiple that every significant line of the lift needs
    /// (the lift's own period even where its second harmonic is the strongest line); spectral
    /// only, so a weak line of stroke-to-stroke variation can lock it onto a multiple of the
    /// stroke.
    Fundamental,
    /// The single largest spectral line of the lift, as the paper states its detector.
    Dominant,
}

/// Which record the `periodicity` method reads the cycle from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CycleSignal {
    /// The commanded joint set-points, the gait itself, when they oscillate (by at least
    /// `min_command_amplitude_rad`); the lift otherwise.
    #[default]
    Commands,
    /// The filtered lift `Fz` alone.
    Lift,
}

/// Settings of the cycle search. Defaults search the paper's band for the fundamental.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CycleDetectionConfig {
    /// How the cycle is chosen. Default: `"periodicity"` (time-domain check of spectral
    /// candidates, [`crate::cycle`]); `"fundamental"` is the lift-only spectral rule used
    /// before it, `"dominant"` the paper's largest-peak rule.
    pub method: CycleMethod,
    /// The record the `periodicity` method analyses first. Default: `"commands"`.
    pub signal: CycleSignal,
    /// `periodicity`: a longer candidate wins over a shorter one only when
    /// `1 − D(short) < (1 − repeat_margin)·(1 − D(long))`, in `(0, 0.5)`. Default: `0.05`
    /// (McLeod & Wyvill's `k = 0.95`; docs/decisions.md, "The gait's own cycle").
    pub repeat_margin: f64,
    /// `periodicity`: the joint commands are the primary signal when one joint's dominant
    /// line is at least this large (rad, ≥ 0). Default: `0.01` (0.6°, seven steps of an
    /// XM430's encoder).
    pub min_command_amplitude_rad: f64,
    /// Fraction of the record at its start left out of the time-domain check and the closure
    /// error (a start from rest), in `[0, 0.75]`. Default: `0.25`.
    pub settle_fraction: f64,
    /// Highest harmonic order the `fundamental` method considers the dominant line to be
    /// (≥ 1; 1 makes it the `dominant` rule). Default: `5`.
    pub harmonics: usize,
    /// A spectral peak counts as a line for the `fundamental` method when it is at least this
    /// fraction of the dominant peak, in `(0, 1]`. Default: `0.05`, above the Hann window's
    /// first sidelobe (−31 dB ≈ 0.028).
    pub min_line_fraction: f64,
    /// … and at least this many times the band's median `|X|` (≥ 1). Default: `5.0`.
    pub min_line_snr: f64,
    /// Rate of the analysed signal, `f_s` (Hz). Default: `20.0` (the control rate).
    pub sample_rate_hz: f64,
    /// Lowest frequency searched (Hz). Default: `0.1`.
    pub min_hz: f64,
    /// Highest frequency searched (Hz); values above the Nyquist rate `f_s/2` search up to it.
    /// Default: `5.0`.
    pub max_hz: f64,
    /// Spectrum bins below this frequency are zeroed as drift (Hz). Default: `0.1`.
    pub drift_cutoff_hz: f64,
    /// The signal is zero-padded to at least this many times its length (≥ 1). More padding
    /// locates the peak more finely at a proportional cost. Default: `8`.
    pub zero_pad_factor: usize,
    /// How the lift cost's half-cycle lag is read from the period. Default: `"interpolated"`,
    /// `P/2` between samples, the quadruped pairs' own offset; `"floor"` is the integer
    /// `⌊⌊P⌋/2⌋` used before ([`crate::cost`]).
    pub half_cycle_lag: HalfCycleLag,
}

impl Default for CycleDetectionConfig {
    fn default() -> Self {
        CycleDetectionConfig {
            method: CycleMethod::Periodicity,
            signal: CycleSignal::Commands,
            repeat_margin: 0.05,
            min_command_amplitude_rad: 0.01,
            settle_fraction: 0.25,
            harmonics: 5,
            min_line_fraction: 0.05,
            min_line_snr: 5.0,
            sample_rate_hz: 20.0,
            min_hz: 0.1,
            max_hz: 5.0,
            drift_cutoff_hz: 0.1,
            zero_pad_factor: 8,
            half_cycle_lag: HalfCycleLag::Interpolated,
        }
    }
}

impl CycleDetectionConfig {
    /// The first step of a record of `n` steps that the time-domain check and the closure
    /// error look at: after the `settle_fraction` left for a start from rest.
    pub fn settle_start(&self, n: usize) -> usize {
        ((n as f64 * self.settle_fraction) as usize).min(n)
    }

    /// Checks that the rates and band make sense: positive finite `sample_rate_hz`,
    /// `0 ≤ min_hz < max_hz`, finite `drift_cutoff_hz ≥ 0`, `zero_pad_factor ≥ 1`,
    /// `harmonics ≥ 1`, `0 < min_line_fraction ≤ 1` and `min_line_snr ≥ 1`.
    pub fn validate(&self) -> Result<(), SpectrumError> {
        let bad = |field, value| Err(SpectrumError::InvalidConfig { field, value });
        if !(self.sample_rate_hz.is_finite() && self.sample_rate_hz > 0.0) {
            return bad("sample_rate_hz", self.sample_rate_hz);
        }
        if !(self.min_hz.is_finite() && self.min_hz >= 0.0) {
            return bad("min_hz", self.min_hz);
        }
        if !(self.max_hz.is_finite() && self.max_hz > self.min_hz) {
            return bad("max_hz", self.max_hz);
        }
        if !(self.drift_cutoff_hz.is_finite() && self.drift_cutoff_hz >= 0.0) {
            return bad("drift_cutoff_hz", self.drift_cutoff_hz);
        }
        if self.zero_pad_factor == 0 {
            return bad("zero_pad_factor", 0.0);
        }
        if self.harmonics == 0 {
            return bad("harmonics", 0.0);
        }
        if !(self.min_line_fraction > 0.0 && self.min_line_fraction <= 1.0) {
            return bad("min_line_fraction", self.min_line_fraction);
        }
        if !(self.min_line_snr >= 1.0 && self.min_line_snr.is_finite()) {
            return bad("min_line_snr", self.min_line_snr);
        }
        if !(self.repeat_margin > 0.0 && self.repeat_margin < 0.5) {
            return bad("repeat_margin", self.repeat_margin);
        }
        if !(self.min_command_amplitude_rad >= 0.0 && self.min_command_amplitude_rad.is_finite()) {
            return bad("min_command_amplitude_rad", self.min_command_amplitude_rad);
        }
        if !(0.0..=0.75).contains(&self.settle_fraction) {
            return bad("settle_fraction", self.settle_fraction);
        }
        Ok(())
    }
}

/// The cycle of a signal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CycleEstimate {
    /// Cycle frequency `f*` (Hz), inside `[min_hz, max_hz]`.
    pub frequency_hz: f64,
    /// Cycle length `H = ⌊f_s / f*⌋` (control steps), at least 2.
    pub period_steps: usize,
    /// Estimated amplitude of the component at `f*` (signal units, e.g. N): the spectrum's
    /// `|X|` there (interpolated at the refined peak for `dominant`) scaled by `2/Σw` of the
    /// Hann window, so a pure sinusoid of amplitude `A` gives ≈ `A`.
    pub peak_magnitude: f64,
}

/// Why no cycle could be detected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpectrumError {
    /// Fewer samples than [`MIN_SAMPLES`].
    #[error("signal too short for cycle detection: {len} samples, need at least {min}")]
    TooShort {
        /// Samples given.
        len: usize,
        /// Samples needed.
        min: usize,
    },
    /// A sample is NaN or infinite.
    #[error("non-finite sample {value} at index {index}")]
    NonFinite {
        /// Index of the first non-finite sample.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// After removing mean and trend nothing oscillates in the band (e.g. a constant signal).
    #[error("no oscillation in the searched band: the signal is flat after removing mean and trend")]
    NoEnergy,
    /// The band holds no spectrum bin at this length and padding.
    #[error("no spectrum bin in [{min_hz}, {max_hz}] Hz at a bin width of {bin_hz} Hz")]
    EmptyBand {
        /// Lower edge searched (Hz), after the drift cutoff.
        min_hz: f64,
        /// Upper edge searched (Hz), after the Nyquist limit.
        max_hz: f64,
        /// Bin width of the padded transform (Hz).
        bin_hz: f64,
    },
    /// The joint commands and the lift are records of different lengths.
    #[error("{commands} joint commands for {signal} lift samples: the records must cover the same steps")]
    LengthMismatch {
        /// Lift samples.
        signal: usize,
        /// Command samples.
        commands: usize,
    },
    /// A configuration value is out of range.
    #[error("invalid cycle-detection setting {field} = {value}")]
    InvalidConfig {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
}

/// The cycle length `H = ⌊sample_rate_hz / frequency_hz⌋` in steps, at least
/// [`MIN_PERIOD_STEPS`]. Non-positive or non-finite inputs give the minimum.
///
/// `H` is the paper's definition; note that it floors, so a frequency a hair above `f_s/n`
/// gives `n − 1`.
pub fn cycle_length(sample_rate_hz: f64, frequency_hz: f64) -> usize {
    let ratio = (sample_rate_hz / frequency_hz).floor();
    if ratio.is_finite() && ratio >= MIN_PERIOD_STEPS as f64 {
        ratio as usize
    } else {
        MIN_PERIOD_STEPS
    }
}

/// The smallest even length ≥ `min_len` whose only prime factors are 2, 3 and 5.
fn fft_friendly_len(min_len: usize) -> usize {
    let smooth = |mut n: usize| {
        for p in [2, 3, 5] {
            while n.is_multiple_of(p) {
                n /= p;
            }
        }
        n == 1
    };
    let mut n = min_len.max(2);
    n += n % 2;
    while !smooth(n) {
        n += 2;
    }
    n
}

/// Finds the dominant frequency of signals; keeps the FFT plan, window and buffers of the last
/// length it saw, so repeated calls with that length allocate nothing.
pub struct CycleDetector {
    cfg: CycleDetectionConfig,
    planner: RealFftPlanner<f64>,
    fft: Option<Arc<dyn RealToComplex<f64>>>,
    signal_len: usize,
    window: Vec<f64>,
    window_sum: f64,
    input: Vec<f64>,
    spectrum: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
    /// Band magnitudes (for the noise floor) and the lines of the `fundamental` method; kept so
    /// that repeated detections allocate nothing.
    band: Vec<f64>,
    lines: Vec<(f64, f64)>,
}

impl fmt::Debug for CycleDetector {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("CycleDetector")
            .field("cfg", &self.cfg)
            .field("signal_len", &self.signal_len)
            .field("fft_len", &self.input.len())
            .finish_non_exhaustive()
    }
}

impl CycleDetector {
    /// A detector with settings `cfg`; they are checked on each [`detect`](Self::detect).
    pub fn new(cfg: CycleDetectionConfig) -> Self {
        CycleDetector {
            cfg,
            planner: RealFftPlanner::new(),
            fft: None,
            signal_len: 0,
            window: Vec::new(),
            window_sum: 0.0,
            input: Vec::new(),
            spectrum: Vec::new(),
            scratch: Vec::new(),
            band: Vec::new(),
            lines: Vec::new(),
        }
    }

    /// The settings.
    pub fn config(&self) -> &CycleDetectionConfig {
        &self.cfg
    }

    /// Length of the padded transform used for the last signal (0 before the first call).
    pub fn fft_len(&self) -> usize {
        self.input.len()
    }

    /// The dominant frequency of `signal` (sampled at `sample_rate_hz`) and its cycle length.
    pub fn detect(&mut self, signal: &[f64]) -> Result<CycleEstimate, SpectrumError> {
        self.cfg.validate()?;
        let n = signal.len();
        if n < MIN_SAMPLES {
            return Err(SpectrumError::TooShort { len: n, min: MIN_SAMPLES });
        }
        if let Some(index) = signal.iter().position(|v| !v.is_finite()) {
            return Err(SpectrumError::NonFinite { index, value: signal[index] });
        }
        let fft = self.prepare(n);

        // Least-squares line through (t, x_t), centred at t̄ so the fit is two sums.
        let nf = n as f64;
        let t_mean = 0.5 * (nf - 1.0);
        let x_mean = signal.iter().sum::<f64>() / nf;
        let sxx = nf * (nf * nf - 1.0) / 12.0;
        let sxy: f64 = signal.iter().enumerate().map(|(t, &x)| (t as f64 - t_mean) * (x - x_mean)).sum();
        let slope = sxy / sxx;
        let scale: f64 = signal.iter().map(|x| x.abs()).sum();
        for (t, (&x, &w)) in signal.iter().zip(&self.window).enumerate() {
            self.input[t] = (x - x_mean - slope * (t as f64 - t_mean)) * w;
        }
        self.input[n..].fill(0.0);
        fft.process_with_scratch(&mut self.input, &mut self.spectrum, &mut self.scratch)
            .expect("buffers come from the plan and have its lengths");

        let m = self.input.len();
        let bin_hz = self.cfg.sample_rate_hz / m as f64;
        let last_bin = self.spectrum.len() - 1; // Nyquist
        let drift_bins = ((self.cfg.drift_cutoff_hz / bin_hz).ceil() as usize).min(last_bin + 1);
        self.spectrum[..drift_bins].fill(Complex::new(0.0, 0.0));
        let lo = ((self.cfg.min_hz / bin_hz).ceil() as usize).max(drift_bins);
        let hi = ((self.cfg.max_hz / bin_hz).floor() as usize).min(last_bin);
        if lo > hi {
            return Err(SpectrumError::EmptyBand { min_hz: lo as f64 * bin_hz, max_hz: hi as f64 * bin_hz, bin_hz });
        }
        let mut k = lo;
        for j in lo..=hi {
            if self.spectrum[j].norm_sqr() > self.spectrum[k].norm_sqr() {
                k = j;
            }
        }
        let peak = self.spectrum[k].norm();
        // Round-off after detrending a constant or a ramp is ~n·ε of the signal's size; a real
        // oscillation stands many orders of magnitude above that.
        if peak == 0.0 || peak <= 1e-12 * scale {
            return Err(SpectrumError::NoEnergy);
        }

        let nyquist_hz = 0.5 * self.cfg.sample_rate_hz;
        let (offset, log_peak) = self.refine(k);
        let dominant = k as f64 + offset;
        let (frequency_hz, peak_magnitude) = match self.cfg.method {
            CycleMethod::Dominant | CycleMethod::Periodicity => {
                (dominant * bin_hz, 2.0 * log_peak.exp() / self.window_sum)
            }
            CycleMethod::Fundamental => {
                // The Hann main lobe's half-width is 2 bins of the unpadded transform.
                let resolvable = (2 * m).div_ceil(n);
                // Harmonics of a periodic signal are exact multiples; a quarter of an unpadded
                // bin allows for the peak's location on the padded grid and for neighbouring
                // lines pulling it, not for leakage peaks that merely lie near a multiple.
                let tolerance = 0.25 * m as f64 / n as f64;
                let order = self.harmonic_order(dominant, lo.max(resolvable), hi, tolerance);
                let fundamental = dominant / order as f64;
                let bin = (fundamental.round() as usize).min(last_bin);
                (fundamental * bin_hz, 2.0 * self.spectrum[bin].norm() / self.window_sum)
            }
        };
        let frequency_hz = frequency_hz.clamp(self.cfg.min_hz, self.cfg.max_hz.min(nyquist_hz));
        Ok(CycleEstimate {
            frequency_hz,
            period_steps: cycle_length(self.cfg.sample_rate_hz, frequency_hz),
            peak_magnitude,
        })
    }

    /// The order `m` of the dominant line (at fractional bin `dominant`) as a harmonic of the
    /// cycle: the smallest `m ≤ harmonics` whose multiples of `dominant / m` explain the most
    /// line magnitude among the lines in `lo..=hi` (see the [module docs](self)); a line is
    /// explained when it lies within `tolerance` bins of a multiple. Candidates below bin `lo`
    /// are not tried.
    fn harmonic_order(&mut self, dominant: f64, lo: usize, hi: usize, tolerance: f64) -> usize {
        let spectrum = &self.spectrum;
        let last = spectrum.len() - 1;
        let mag = |j: usize| spectrum[j].norm();
        if lo > hi {
            return 1;
        }
        let band = &mut self.band;
        band.clear();
        band.extend((lo..=hi).map(mag));
        let mid = band.len() / 2;
        let floor = *band.select_nth_unstable_by(mid, f64::total_cmp).1;
        let threshold =
            (self.cfg.min_line_fraction * mag(dominant.round() as usize)).max(self.cfg.min_line_snr * floor);
        let lines = &mut self.lines;
        lines.clear();
        lines.extend(
            (lo.max(1)..=hi.min(last - 1))
                .filter(|&j| mag(j) > mag(j - 1) && mag(j) >= mag(j + 1) && mag(j) >= threshold)
                .map(|j| (j as f64, mag(j))),
        );
        let lines = &*lines;
        let explained = |spacing: f64| -> f64 {
            lines
                .iter()
                .filter(|(j, _)| {
                    let h = (j / spacing).round();
                    h >= 1.0 && (j - h * spacing).abs() <= tolerance
                })
                .map(|(_, a)| a)
                .sum()
        };
        let mut best = (1, explained(dominant));
        for order in 2..=self.cfg.harmonics {
            let spacing = dominant / order as f64;
            if spacing < lo as f64 {
                break;
            }
            let e = explained(spacing);
            // Strictly more, by more than round-off: ties keep the shorter period.
            if e > best.1 * (1.0 + 1e-9) {
                best = (order, e);
            }
        }
        best.0
    }

    /// Sub-bin offset of the peak at bin `k` in `[−½, ½]` and the log magnitude at the vertex,
    /// from a parabola through `ln|X|` at `k − 1, k, k + 1`. Falls back to the bin itself at the
    /// spectrum's ends or next to zeroed drift bins.
    fn refine(&self, k: usize) -> (f64, f64) {
        let beta = self.spectrum[k].norm().ln();
        if k == 0 || k + 1 >= self.spectrum.len() {
            return (0.0, beta);
        }
        let alpha = self.spectrum[k - 1].norm().ln();
        let gamma = self.spectrum[k + 1].norm().ln();
        let curvature = alpha - 2.0 * beta + gamma;
        if !(alpha.is_finite() && gamma.is_finite() && curvature < 0.0) {
            return (0.0, beta);
        }
        let p = (0.5 * (alpha - gamma) / curvature).clamp(-0.5, 0.5);
        (p, beta - 0.25 * (alpha - gamma) * p)
    }

    /// The transform for signals of length `n`; plans it and builds the window and buffers
    /// unless the last signal had the same length.
    fn prepare(&mut self, n: usize) -> Arc<dyn RealToComplex<f64>> {
        if let Some(fft) = &self.fft {
            if self.signal_len == n {
                return Arc::clone(fft);
            }
        }
        let m = fft_friendly_len(n.saturating_mul(self.cfg.zero_pad_factor));
        let fft = self.planner.plan_fft_forward(m);
        self.input = fft.make_input_vec();
        self.spectrum = fft.make_output_vec();
        self.scratch = fft.make_scratch_vec();
        // Symmetric Hann: zero at both ends, where the episode is cut.
        let d = (n - 1) as f64;
        self.window = (0..n).map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / d).cos()).collect();
        self.window_sum = self.window.iter().sum();
        self.signal_len = n;
        self.fft = Some(Arc::clone(&fft));
        fft
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    const FS: f64 = 20.0;

    fn tone(n: usize, f: f64, amp: f64, phase: f64) -> Vec<f64> {
        (0..n).map(|t| amp * (2.0 * PI * f * t as f64 / FS + phase).sin()).collect()
    }

    fn detect(x: &[f64]) -> Result<CycleEstimate, SpectrumError> {
        CycleDetector::new(CycleDetectionConfig { method: CycleMethod::Fundamental, ..Default::default() }).detect(x)
    }

    #[test]
    fn paddling_lift_with_drift_noise_and_harmonic() {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let noise = Normal::new(0.0, 0.1).unwrap();
        let f0 = 0.45;
        let x: Vec<f64> = (0..360)
            .map(|t| {
                let s = t as f64 / FS;
                0.3 + 0.02 * s // bias and linear drift
                    + 0.1 * (2.0 * PI * 0.03 * s).sin() // slow wander
                    + (2.0 * PI * f0 * s).sin()
                    + 0.4 * (2.0 * PI * 2.0 * f0 * s + 1.0).sin()
                    + noise.sample(&mut rng)
            })
            .collect();
        let est = detect(&x).unwrap();
        assert!((est.frequency_hz - f0).abs() < 0.01, "{est:?}");
        assert_eq!(est.period_steps, 44); // ⌊20/0.45⌋
        assert_relative_eq!(est.peak_magnitude, 1.0, max_relative = 0.05);
    }

    fn detect_with(method: CycleMethod, x: &[f64]) -> CycleEstimate {
        CycleDetector::new(CycleDetectionConfig { method, ..Default::default() }).detect(x).unwrap()
    }

    /// Fundamental `a1` and second harmonic `a2` of a `f0` stroke, 18 s at 20 Hz.
    fn two_harmonics(f0: f64, a1: f64, a2: f64) -> Vec<f64> {
        (0..360)
            .map(|t| {
                let s = t as f64 / FS;
                0.1 + a1 * (2.0 * PI * f0 * s).sin() + a2 * (2.0 * PI * 2.0 * f0 * s + 0.7).sin()
            })
            .collect()
    }

    #[test]
    fn second_harmonic_three_times_the_fundamental_still_gives_the_gait_period() {
        // Two lift pulses per stroke: the 1.16 Hz line is 3× the 0.58 Hz one.
        let x = two_harmonics(0.58, 0.1, 0.3);
        let fund = detect_with(CycleMethod::Fundamental, &x);
        assert!((fund.frequency_hz - 0.58).abs() < 2e-3, "{fund:?}");
        assert_eq!(fund.period_steps, 34); // ⌊20 / 0.58⌋ = ⌊34.48⌋
        assert_relative_eq!(fund.peak_magnitude, 0.1, max_relative = 0.05);
        // The paper's literal rule halves the cycle.
        let dom = detect_with(CycleMethod::Dominant, &x);
        assert!((dom.frequency_hz - 1.16).abs() < 2e-3, "{dom:?}");
        assert_eq!(dom.period_steps, 17);
        assert_relative_eq!(dom.peak_magnitude, 0.3, max_relative = 0.05);
    }

    #[test]
    fn a_fundamental_counts_once_it_is_a_line_of_its_own() {
        // The fundamental needs `min_line_fraction` (5 %) of the dominant peak to count.
        let below = detect_with(CycleMethod::Fundamental, &two_harmonics(0.5, 0.03, 1.0));
        assert!((below.frequency_hz - 1.0).abs() < 2e-3, "{below:?}");
        let above = detect_with(CycleMethod::Fundamental, &two_harmonics(0.5, 0.08, 1.0));
        assert!((above.frequency_hz - 0.5).abs() < 2e-3, "{above:?}");
        assert_eq!(above.period_steps, 40);
        // The knob moves the line: at 10 % the 8 % fundamental is leakage again.
        let cfg =
            CycleDetectionConfig { min_line_fraction: 0.10, method: CycleMethod::Fundamental, ..Default::default() };
        let strict = CycleDetector::new(cfg).detect(&two_harmonics(0.5, 0.08, 1.0)).unwrap();
        assert!((strict.frequency_hz - 1.0).abs() < 2e-3, "{strict:?}");
        // A weak fundamental in sensor noise louder than it is not a line either.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let noise = Normal::new(0.0, 0.5).unwrap();
        let noisy: Vec<f64> = two_harmonics(0.5, 0.08, 1.0).iter().map(|x| x + noise.sample(&mut rng)).collect();
        assert!((detect_with(CycleMethod::Fundamental, &noisy).frequency_hz - 1.0).abs() < 5e-3);
    }

    #[test]
    fn only_even_harmonics_means_the_shorter_period() {
        // Lift with no odd harmonics at all repeats every half stroke: that is its cycle.
        let x: Vec<f64> = (0..360)
            .map(|t| {
                let s = t as f64 / FS;
                (2.0 * PI * 1.0 * s).sin() + 0.5 * (2.0 * PI * 2.0 * s).sin() + 0.25 * (2.0 * PI * 3.0 * s).sin()
            })
            .collect();
        let est = detect_with(CycleMethod::Fundamental, &x);
        assert!((est.frequency_hz - 1.0).abs() < 2e-3, "{est:?}");
        // 20 steps, or 19 where the estimate lands a hair above 1 Hz (H floors); never 40.
        assert!((19..=20).contains(&est.period_steps), "{est:?}");
    }

    #[test]
    fn a_pure_tone_gives_the_same_cycle_by_either_method() {
        for f in [0.2, 0.45, 0.9, 1.7, 3.3] {
            let x = tone(360, f, 1.0, 0.3);
            let (a, b) = (detect_with(CycleMethod::Fundamental, &x), detect_with(CycleMethod::Dominant, &x));
            assert_eq!(a.period_steps, b.period_steps, "f = {f}");
            assert!((a.frequency_hz - b.frequency_hz).abs() < 1e-3, "f = {f}: {a:?} vs {b:?}");
        }
    }

    #[test]
    fn clean_tones_across_the_band() {
        let mut f = 0.15;
        while f <= 4.5 + 1e-9 {
            for phase in [0.0, 1.1, 2.5] {
                let est = detect(&tone(360, f, 0.7, phase)).unwrap();
                // Bin width of the padded transform is 20/2880 ≈ 0.007 Hz; the refinement
                // is far finer than that.
                assert!((est.frequency_hz - f).abs() < 2e-3, "f = {f}, phase {phase}: {est:?}");
                let h = est.period_steps as f64;
                assert!((h - (FS / f)).abs() <= 1.0, "f = {f}: H = {h}");
                assert_relative_eq!(est.peak_magnitude, 0.7, max_relative = 0.02);
            }
            f += 0.15;
        }
    }

    #[test]
    fn slow_drift_stronger_than_the_tone_is_ignored() {
        // Sensor drift: a large quadratic creep plus a 0.03 Hz wander, both several times the
        // 1 Hz paddling tone.
        let x: Vec<f64> = (0..360)
            .map(|t| {
                let s = t as f64 / FS;
                2.0 * (s / 18.0).powi(2) + 1.5 * (2.0 * PI * 0.03 * s).sin() + 0.3 * (2.0 * PI * 1.0 * s).sin()
            })
            .collect();
        let est = detect(&x).unwrap();
        assert!((est.frequency_hz - 1.0).abs() < 0.01, "{est:?}");
        assert_eq!(est.period_steps, cycle_length(FS, est.frequency_hz));
    }

    #[test]
    fn bad_signals_are_errors() {
        let mut x = tone(100, 0.5, 1.0, 0.0);
        x[37] = f64::NAN;
        let err = detect(&x).unwrap_err();
        assert!(matches!(err, SpectrumError::NonFinite { index: 37, .. }), "{err}");
        assert!(err.to_string().contains("37"));
        assert_eq!(detect(&x[..7]), Err(SpectrumError::TooShort { len: 7, min: 8 }));
        assert_eq!(detect(&[0.0; 200]), Err(SpectrumError::NoEnergy));
        assert_eq!(detect(&[1234.5; 200]), Err(SpectrumError::NoEnergy));
        let ramp: Vec<f64> = (0..200).map(|t| 0.3 - 0.01 * t as f64).collect();
        assert_eq!(detect(&ramp), Err(SpectrumError::NoEnergy));
        x[37] = f64::NEG_INFINITY;
        assert!(matches!(detect(&x), Err(SpectrumError::NonFinite { index: 37, .. })));
    }

    #[test]
    fn bad_config_is_an_error() {
        let cfg = CycleDetectionConfig { max_hz: 0.05, ..Default::default() };
        assert!(matches!(
            CycleDetector::new(cfg).detect(&tone(100, 0.5, 1.0, 0.0)),
            Err(SpectrumError::InvalidConfig { field: "max_hz", .. })
        ));
        let cfg = CycleDetectionConfig { zero_pad_factor: 0, ..Default::default() };
        assert!(cfg.validate().is_err());
        for fraction in [0.0, -0.5, 1.5, f64::NAN] {
            let cfg = CycleDetectionConfig { min_line_fraction: fraction, ..Default::default() };
            assert!(matches!(cfg.validate(), Err(SpectrumError::InvalidConfig { field: "min_line_fraction", .. })));
        }
        let cfg = CycleDetectionConfig { min_line_snr: 0.5, ..Default::default() };
        assert!(matches!(cfg.validate(), Err(SpectrumError::InvalidConfig { field: "min_line_snr", .. })));
        let cfg = CycleDetectionConfig { harmonics: 0, ..Default::default() };
        assert!(matches!(cfg.validate(), Err(SpectrumError::InvalidConfig { field: "harmonics", .. })));
        let parsed: CycleDetectionConfig = serde_json::from_str(r#"{"method": "dominant"}"#).unwrap();
        assert_eq!(parsed.method, CycleMethod::Dominant);
        assert!(serde_json::from_str::<CycleDetectionConfig>(r#"{"method": "loudest"}"#).is_err());
        CycleDetectionConfig::default().validate().unwrap();
    }

    #[test]
    fn repeated_calls_reuse_the_plan_and_buffers() {
        let mut det =
            CycleDetector::new(CycleDetectionConfig { method: CycleMethod::Fundamental, ..Default::default() });
        let a = det.detect(&tone(360, 0.45, 1.0, 0.0)).unwrap();
        let (p_in, p_out) = (det.input.as_ptr(), det.spectrum.as_ptr());
        assert_eq!(det.fft_len(), 2880);
        let b = det.detect(&tone(360, 0.45, 1.0, 0.0)).unwrap();
        assert_eq!(a, b);
        assert_eq!((p_in, p_out), (det.input.as_ptr(), det.spectrum.as_ptr()));
        // A new length re-plans and still detects.
        let c = det.detect(&tone(301, 0.45, 1.0, 0.0)).unwrap();
        assert!((c.frequency_hz - 0.45).abs() < 2e-3);
        assert_eq!(det.fft_len(), fft_friendly_len(301 * 8));
    }

    #[test]
    fn fft_lengths_are_even_and_5_smooth() {
        assert_eq!(fft_friendly_len(2880), 2880);
        assert_eq!(fft_friendly_len(2881), 2916); // 2²·3⁶
        assert_eq!(fft_friendly_len(7), 8);
        assert_eq!(fft_friendly_len(0), 2);
        for n in 1..3000 {
            let m = fft_friendly_len(n);
            assert!(m >= n && m.is_multiple_of(2));
        }
    }

    #[test]
    fn cycle_length_floors_and_has_a_minimum() {
        assert_eq!(cycle_length(20.0, 0.45), 44);
        assert_eq!(cycle_length(20.0, 0.5), 40);
        assert_eq!(cycle_length(20.0, 0.5000001), 39);
        assert_eq!(cycle_length(20.0, 15.0), 2);
        assert_eq!(cycle_length(20.0, 0.0), 2);
        assert_eq!(cycle_length(20.0, f64::NAN), 2);
        assert_eq!(cycle_length(20.0, -1.0), 2);
    }
}
