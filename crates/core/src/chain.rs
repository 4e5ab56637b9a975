//! The force chain: from raw sensor-frame samples to the control-rate wrench the learner sees.
//!
//! Each sample at the sensor's native rate goes through four stages: the tare is subtracted
//! (in the sensor frame), the result is rotated into the carriage frame by the angle of the
//! sensor's mount, the per-channel Kalman filter smooths it, and a block decimator reduces it
//! to one value per control period. The simulator and the rig both run this one type, so the
//! learner cannot tell them apart by the way their forces are processed; they differ only in
//! where the tare comes from (the simulator computes a still-water reading, the rig asks the
//! sensor for a software bias and passes a zero tare) and in how they know the mount angle
//! (the simulator's measured shank, the rig's joint readings or a fixed mount).

use crate::decimate::{DecimationMode, Decimator};
use crate::kalman::{KalmanConfig, WrenchKalman};
use crate::Wrench;
use serde::{Deserialize, Serialize};

/// `[filter]` of both the simulator's parameter file and the rig configuration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FilterConfig {
    /// Kalman filter switch; decimation always runs. Default true.
    pub enabled: bool,
    /// Low-pass cutoff the force channels' filter is tuned to (Hz). Default 5.
    pub force_cutoff_hz: f64,
    /// The same for the torque channels (Hz). Default 5.
    pub torque_cutoff_hz: f64,
    /// Measurement noise the force channels' filter assumes (N per sample). When absent, the
    /// simulator uses its sensor model's noise and the rig the Nano/Mini-class figure it
    /// documents.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_noise_std: Option<f64>,
    /// The same for the torque channels (N·m per sample).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_noise_std: Option<f64>,
    /// How sensor samples are reduced to the control rate. Default `mean`.
    pub decimation: DecimationMode,
}

impl Default for FilterConfig {
    fn default() -> Self {
        FilterConfig {
            enabled: true,
            force_cutoff_hz: 5.0,
            torque_cutoff_hz: 5.0,
            force_noise_std: None,
            torque_noise_std: None,
            decimation: DecimationMode::Mean,
        }
    }
}

/// Why a filter configuration was refused: the dotted key and the reason.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("filter.{key}: {reason}")]
pub struct FilterConfigError {
    /// The field of `[filter]`.
    pub key: &'static str,
    /// What is wrong with it.
    pub reason: String,
}

impl FilterConfig {
    /// Checks the cutoffs against the sensor's Nyquist frequency and the noise figures, if
    /// given, for positivity.
    pub fn validate(&self, sensor_rate_hz: f64) -> Result<(), FilterConfigError> {
        let nyquist = sensor_rate_hz / 2.0;
        for (key, fc) in [("force_cutoff_hz", self.force_cutoff_hz), ("torque_cutoff_hz", self.torque_cutoff_hz)] {
            if !(fc.is_finite() && fc > 0.0 && fc < nyquist) {
                return Err(FilterConfigError { key, reason: format!("must be in (0, {nyquist}) Hz, got {fc}") });
            }
        }
        for (key, v) in [("force_noise_std", self.force_noise_std), ("torque_noise_std", self.torque_noise_std)] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0) {
                    return Err(FilterConfigError { key, reason: format!("must be positive, got {v}") });
                }
            }
        }
        Ok(())
    }

    /// The (force, torque) measurement noise the filters assume: the configured figures, each
    /// falling back to the one in `otherwise`.
    pub fn noise_or(&self, otherwise: (f64, f64)) -> (f64, f64) {
        (self.force_noise_std.unwrap_or(otherwise.0), self.torque_noise_std.unwrap_or(otherwise.1))
    }
}

/// The processing state of one episode.
#[derive(Debug, Clone)]
pub struct ForceChain {
    tare: Wrench,
    filter: Option<WrenchKalman>,
    decimator: Decimator,
    started: bool,
}

impl ForceChain {
    /// A chain for `cfg` at the sensor's rate, with `factor` samples per control period and the
    /// given (force, torque) measurement noise (see [`FilterConfig::noise_or`]).
    pub fn new(cfg: &FilterConfig, sensor_rate_hz: f64, factor: usize, noise: (f64, f64)) -> Self {
        let filter = cfg.enabled.then(|| {
            WrenchKalman::new(
                KalmanConfig::from_cutoff(cfg.force_cutoff_hz, sensor_rate_hz, noise.0),
                KalmanConfig::from_cutoff(cfg.torque_cutoff_hz, sensor_rate_hz, noise.1),
            )
        });
        ForceChain { tare: Wrench::ZERO, filter, decimator: Decimator::new(factor, cfg.decimation), started: false }
    }

    /// Starts an episode with `tare` (sensor frame), subtracted from every sample after.
    pub fn reset(&mut self, tare: Wrench) {
        self.tare = tare;
        self.decimator.reset();
        self.started = false;
    }

    /// Starts the filter at the episode's first sample without feeding the decimator, so each
    /// control period that follows averages exactly its own samples. `(sin, cos)` is the
    /// mount's angle (sensor x from carriage x, about y). Returns the sample in the carriage
    /// frame.
    pub fn prime(&mut self, sample: Wrench, sin: f64, cos: f64) -> Wrench {
        let raw = self.to_carriage(sample, sin, cos);
        if let Some(k) = &mut self.filter {
            k.reset(raw);
        }
        self.decimator.reset();
        self.started = true;
        raw
    }

    /// One sample: the carriage-frame raw value and, once per control period, the filtered and
    /// decimated wrench.
    #[inline]
    pub fn push(&mut self, sample: Wrench, sin: f64, cos: f64) -> (Wrench, Option<Wrench>) {
        let raw = self.to_carriage(sample, sin, cos);
        let smooth = match &mut self.filter {
            Some(k) => {
                if !self.started {
                    k.reset(raw);
                }
                k.update(raw)
            }
            None => raw,
        };
        self.started = true;
        (raw, self.decimator.push(smooth))
    }

    /// Samples per control period.
    pub fn factor(&self) -> usize {
        self.decimator.factor()
    }

    #[inline]
    fn to_carriage(&self, sample: Wrench, sin: f64, cos: f64) -> Wrench {
        (sample - self.tare).rotated_about_y(-sin, cos)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn w(fx: f64, fz: f64) -> Wrench {
        Wrench { fx, fz, ..Wrench::ZERO }
    }

    #[test]
    fn a_constant_load_passes_unchanged_after_tare_and_rotation() {
        // Sensor x tilted 30° from the carriage x, and a tare on top: a carriage-frame load
        // (1, 0) read in the sensor frame must come back as (1, 0), filtered or not.
        let (s, c) = 30f64.to_radians().sin_cos();
        let tare = w(0.3, -0.1);
        let load = w(1.0, 0.0).rotated_about_y(s, c) + tare;
        let mut chain = ForceChain::new(&FilterConfig::default(), 1000.0, 50, (0.02, 0.0005));
        chain.reset(tare);
        let first = chain.prime(load, s, c);
        assert!((first.fx - 1.0).abs() < 1e-12 && first.fz.abs() < 1e-12, "{first:?}");
        let mut outs = Vec::new();
        for _ in 0..150 {
            if let (_, Some(o)) = chain.push(load, s, c) {
                outs.push(o);
            }
        }
        assert_eq!(outs.len(), 3, "one output per 50 samples");
        for o in outs {
            assert!((o.fx - 1.0).abs() < 1e-12 && o.fz.abs() < 1e-12, "{o:?}");
        }
    }

    #[test]
    fn without_the_filter_a_step_shows_at_once() {
        let cfg = FilterConfig { enabled: false, ..FilterConfig::default() };
        let mut chain = ForceChain::new(&cfg, 1000.0, 2, (0.02, 0.0005));
        chain.reset(Wrench::ZERO);
        chain.prime(Wrench::ZERO, 0.0, 1.0);
        assert_eq!(chain.push(w(2.0, 0.0), 0.0, 1.0).1, None);
        // Block mean of the two samples, both at the step: no lag.
        assert_eq!(chain.push(w(2.0, 0.0), 0.0, 1.0).1.map(|o| o.fx), Some(2.0));
    }

    #[test]
    fn cutoffs_beyond_nyquist_and_non_positive_noise_are_refused() {
        let ok = FilterConfig::default();
        assert!(ok.validate(1000.0).is_ok());
        let e = FilterConfig { torque_cutoff_hz: 600.0, ..ok }.validate(1000.0).unwrap_err();
        assert_eq!(e.key, "torque_cutoff_hz");
        let e = FilterConfig { force_noise_std: Some(0.0), ..ok }.validate(1000.0).unwrap_err();
        assert_eq!(e.key, "force_noise_std");
        assert_eq!(ok.noise_or((0.1, 0.2)), (0.1, 0.2));
        assert_eq!(FilterConfig { force_noise_std: Some(0.5), ..ok }.noise_or((0.1, 0.2)), (0.5, 0.2));
    }
}
