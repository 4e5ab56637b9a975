//! Gait primitives: one cycle of commanded joint set-points, and how the quadruped plays it.
//!
//! The paper transfers a learned gait by running the policy on the towing tank in inference
//! mode, recording one full cycle of the commanded joint trajectory and replaying that cycle on
//! all four limbs, the diagonal pairs {P1, P4} and {P2, P3} half a cycle apart.
//!
//! - [`GaitPrimitive`]: the cycle, sampled uniformly over its period, played back periodically
//!   with linear interpolation ([`GaitPrimitive::at`]); saved as JSON (format below).
//! - [`extract_cycle`]: finds the steady cycle in a recorded command trajectory — its period and
//!   the start where the trajectory repeats best.
//! - [`Coordination`] and [`limb_setpoints`]: the set-points of the four limbs at a time.
//!
//! ```
//! use safeswim_core::gait::SinusoidalGait;
//! use safeswim_core::primitive::{limb_setpoints, Coordination, GaitPrimitive};
//! let g: SinusoidalGait =
//!     "amp_hip=pi/4, amp_knee=pi/6, freq_hz=0.5, phase=1, offset_hip=pi/2, offset_knee=pi".parse().unwrap();
//! let p = GaitPrimitive::from_sinusoid(&g, 40, "example");
//! let [p1, p2, p3, p4] = limb_setpoints(&p, Coordination::HalfCycle, 0.3);
//! assert_eq!(p1, p4);
//! assert_eq!(p2, p3);
//! assert!((p2.hip - g.angles(0.3 + 1.0).hip).abs() < 1e-2); // half of the 2 s period later
//! ```
//!
//! File format (`format`, `version`, then the cycle; angles in servo coordinates, radians):
//!
//! ```json
//! {
//!   "format": "safeswim-gait-primitive",
//!   "version": 1,
//!   "source": "acppo-pid seed 0, runs/train/acppo-pid-s0",
//!   "period_s": 1.6667,
//!   "closure_error_rad": 0.004,
//!   "setpoints": [[1.2, 3.1], [1.3, 3.0], [1.4, 2.9]]
//! }
//! ```

use crate::cycle::GaitCycleDetector;
use crate::gait::SinusoidalGait;
use crate::io::write_atomic;
use crate::joint::JointPair;
use crate::spectrum::{CycleDetectionConfig, CycleSignal, SpectrumError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The `format` string of every gait-primitive file.
pub const FORMAT: &str = "safeswim-gait-primitive";

/// The format version this code writes and reads.
pub const VERSION: u32 = 1;

/// One cycle of joint set-points (servo coordinates), uniformly spaced over `period_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitPrimitive {
    /// Always [`FORMAT`].
    pub format: String,
    /// [`VERSION`].
    pub version: u32,
    /// Where the cycle came from (a run, a sinusoid), for people reading the file.
    pub source: String,
    /// Period of the cycle (s).
    pub period_s: f64,
    /// How far the recorded trajectory was from repeating itself over the chosen cycle: the
    /// RMS over the cycle of |q(t + T) − q(t)| (rad). 0 for a sinusoid.
    pub closure_error_rad: f64,
    /// Set-point `k` is the command at `k · period_s / len`.
    pub setpoints: Vec<[f64; 2]>,
}

/// How the two diagonal pairs are timed against each other.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Coordination {
    /// {P2, P3} run half a cycle after {P1, P4} (the paper's diagonal coordination).
    #[default]
    HalfCycle,
    /// All four limbs run the same phase.
    InPhase,
}

impl std::str::FromStr for Coordination {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "half-cycle" => Ok(Coordination::HalfCycle),
            "in-phase" => Ok(Coordination::InPhase),
            _ => Err(format!("unknown coordination {s:?}: expected half-cycle or in-phase")),
        }
    }
}

/// Why a primitive could not be made, read or trusted.
#[derive(Debug, thiserror::Error)]
pub enum PrimitiveError {
    /// The file could not be read or written.
    #[error("cannot {action} gait primitive {}: {source}", path.display())]
    Io {
        /// `"read"` or `"write"`.
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not valid JSON of this format.
    #[error("malformed gait primitive: {0}")]
    Malformed(String),
    /// The contents break an invariant.
    #[error("invalid gait primitive: {0}")]
    Invalid(String),
    /// The trajectory is too short to hold two cycles, or does not oscillate.
    #[error("no cycle found in the command trajectory: {0}")]
    NoCycle(String),
}

impl GaitPrimitive {
    /// A primitive from set-points spread over `period_s`.
    pub fn new(source: impl Into<String>, period_s: f64, closure_error_rad: f64, setpoints: Vec<JointPair>) -> Self {
        GaitPrimitive {
            format: FORMAT.into(),
            version: VERSION,
            source: source.into(),
            period_s,
            closure_error_rad,
            setpoints: setpoints.into_iter().map(JointPair::to_array).collect(),
        }
    }

    /// One period of `gait` sampled at `samples` points.
    pub fn from_sinusoid(gait: &SinusoidalGait, samples: usize, source: impl Into<String>) -> Self {
        let n = samples.max(2);
        let period = gait.period();
        let setpoints = (0..n).map(|k| gait.angles(k as f64 * period / n as f64)).collect();
        GaitPrimitive::new(source, period, 0.0, setpoints)
    }

    /// Number of set-points in the cycle.
    pub fn len(&self) -> usize {
        self.setpoints.len()
    }

    /// Whether the cycle has no set-points (never true of a validated primitive).
    pub fn is_empty(&self) -> bool {
        self.setpoints.is_empty()
    }

    /// The set-point `k` as a joint pair.
    pub fn setpoint(&self, k: usize) -> JointPair {
        let [h, k_] = self.setpoints[k];
        JointPair::new(h, k_)
    }

    /// The command at time `t` (s), periodic in `period_s`, linearly interpolated between
    /// set-points (the last one wraps to the first).
    pub fn at(&self, t: f64) -> JointPair {
        let n = self.setpoints.len();
        let u = (t / self.period_s).rem_euclid(1.0) * n as f64;
        let i = (u.floor() as usize).min(n - 1);
        let f = u - i as f64;
        let (a, b) = (self.setpoints[i], self.setpoints[(i + 1) % n]);
        JointPair::new(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]))
    }

    /// Checks the format tag, version, period and set-points.
    pub fn validate(&self) -> Result<(), PrimitiveError> {
        let bad = |m: String| Err(PrimitiveError::Invalid(m));
        if self.format != FORMAT {
            return bad(format!("format is {:?}, expected {FORMAT:?}", self.format));
        }
        if self.version != VERSION {
            return bad(format!("version {} is not supported (this build reads {VERSION})", self.version));
        }
        if !(self.period_s.is_finite() && self.period_s > 0.0) {
            return bad(format!("period_s must be positive and finite, got {}", self.period_s));
        }
        if self.setpoints.len() < 2 {
            return bad(format!("a cycle needs at least 2 set-points, got {}", self.setpoints.len()));
        }
        if let Some(k) = self.setpoints.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
            return bad(format!("set-point {k} is not finite: {:?}", self.setpoints[k]));
        }
        Ok(())
    }

    /// The file contents.
    pub fn to_json(&self) -> Result<String, PrimitiveError> {
        self.validate()?;
        serde_json::to_string_pretty(self).map_err(|e| PrimitiveError::Malformed(e.to_string()))
    }

    /// Parses and validates file contents. A set-point with other than two values (a file made
    /// for another robot, a hip-only trace) is named with its index.
    pub fn from_json_str(text: &str) -> Result<Self, PrimitiveError> {
        let p: GaitPrimitive = serde_json::from_str(text).map_err(|e| {
            let wrong_width = serde_json::from_str::<serde_json::Value>(text).ok().and_then(|v| {
                let points = v.get("setpoints")?.as_array()?;
                points.iter().enumerate().find_map(|(k, q)| {
                    let n = q.as_array()?.len();
                    (n != 2).then(|| format!("set-point {k} has {n} values; each needs 2 values (hip, knee)"))
                })
            });
            PrimitiveError::Malformed(wrong_width.unwrap_or_else(|| e.to_string()))
        })?;
        p.validate()?;
        Ok(p)
    }

    /// Writes the primitive atomically.
    pub fn save(&self, path: &Path) -> Result<(), PrimitiveError> {
        let text = self.to_json()?;
        write_atomic(path, text.as_bytes()).map_err(|source| PrimitiveError::Io {
            action: "write",
            path: path.into(),
            source,
        })
    }

    /// Reads and validates a primitive file.
    pub fn load(path: &Path) -> Result<Self, PrimitiveError> {
        let text = std::fs::read_to_string(path).map_err(|source| PrimitiveError::Io {
            action: "read",
            path: path.into(),
            source,
        })?;
        Self::from_json_str(&text)
    }
}

/// The set-points of the four limbs P1 (front left), P2 (front right), P3 (rear left) and
/// P4 (rear right) at time `t`: {P1, P4} play the primitive at `t`, {P2, P3} at `t` or half a
/// period later.
pub fn limb_setpoints(p: &GaitPrimitive, coordination: Coordination, t: f64) -> [JointPair; 4] {
    let a = p.at(t);
    let b = match coordination {
        Coordination::HalfCycle => p.at(t + 0.5 * p.period_s),
        Coordination::InPhase => a,
    };
    [a, b, b, a]
}

/// Linear interpolation of a trajectory sampled at unit spacing, at fractional index `x`
/// (`0 ≤ x ≤ len − 1`).
fn sample(q: &[JointPair], x: f64) -> JointPair {
    let i = (x.floor() as usize).min(q.len() - 2);
    let f = x - i as f64;
    JointPair::new(q[i].hip + f * (q[i + 1].hip - q[i].hip), q[i].knee + f * (q[i + 1].knee - q[i].knee))
}

/// RMS over one cycle of |q(s + k + T) − q(s + k)|, with `T` in samples.
fn periodicity_error(q: &[JointPair], start: f64, period: f64) -> f64 {
    let n = period.ceil() as usize;
    let mut sum = 0.0;
    for k in 0..n {
        let (a, b) = (sample(q, start + k as f64), sample(q, start + k as f64 + period));
        sum += (b.hip - a.hip).powi(2) + (b.knee - a.knee).powi(2);
    }
    (sum / n as f64).sqrt()
}

/// Finds the steady cycle of a command trajectory and returns it as a primitive.
///
/// 1. The period `T` is the gait's cycle by the same rule the cost uses ([`GaitCycleDetector`]
///    with `detection`, on the commands alone): its refined period, so the quadruped's
///    half-cycle offset and the lift cost's `H` come from one number for one record.
/// 2. The cycle start `s` (in the later half, where a policy that starts from rest has settled)
///    is chosen to minimise the periodicity error RMS|q(s + τ + T) − q(s + τ)| over the cycle:
///    the cycle that repeats best, so the replayed loop closes.
/// 3. The cycle is resampled at `⌈T · f_s⌉` points by linear interpolation.
pub fn extract_cycle(
    commands: &[JointPair],
    detection: CycleDetectionConfig,
    source: impl Into<String>,
) -> Result<GaitPrimitive, PrimitiveError> {
    if let Some(k) = commands.iter().position(|c| !c.is_finite()) {
        return Err(PrimitiveError::NoCycle(format!("command {k} is not finite")));
    }
    let n = commands.len();
    let rate_hz = detection.sample_rate_hz;
    let cycle = GaitCycleDetector::new(detection).detect(&[], commands).map_err(|e| match e {
        SpectrumError::InvalidConfig { .. } => PrimitiveError::Invalid(e.to_string()),
        e => PrimitiveError::NoCycle(e.to_string()),
    })?;
    if cycle.signal != CycleSignal::Commands {
        return Err(PrimitiveError::NoCycle(format!(
            "the commands oscillate by less than {} rad",
            detection.min_command_amplitude_rad
        )));
    }
    let period = cycle.period; // samples
    if (n as f64) < 2.0 * period + 2.0 {
        return Err(PrimitiveError::NoCycle(format!(
            "{n} commands hold fewer than two cycles of {:.2} s",
            period / rate_hz
        )));
    }
    let last_start = (n - 1) as f64 - 2.0 * period;
    let first_start = ((n / 2) as f64).min(last_start).max(0.0);
    let mut choice = (f64::INFINITY, first_start);
    let mut s = first_start;
    while s <= last_start {
        let e = periodicity_error(commands, s, period);
        // Later starts win ties: the policy has had longer to settle.
        if e <= choice.0 {
            choice = (e, s);
        }
        s += 1.0;
    }
    let (error, start) = choice;
    let samples = period.ceil() as usize;
    let setpoints = (0..samples).map(|k| sample(commands, start + k as f64 * period / samples as f64)).collect();
    Ok(GaitPrimitive::new(source, period / rate_hz, error, setpoints))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn detection(rate: f64) -> CycleDetectionConfig {
        CycleDetectionConfig { sample_rate_hz: rate, ..CycleDetectionConfig::default() }
    }

    fn gait() -> SinusoidalGait {
        "amp_hip=pi/3, amp_knee=pi/4, freq_hz=0.6, phase=2.2, offset_hip=pi/2, offset_knee=pi".parse().unwrap()
    }

    #[test]
    fn sinusoid_primitive_reproduces_the_sinusoid() {
        let g = gait();
        let p = GaitPrimitive::from_sinusoid(&g, 400, "test");
        for k in 0..97 {
            let t = 0.0371 * k as f64;
            let (a, b) = (p.at(t), g.angles(t));
            // Linear interpolation error of a sinusoid: A (ω Δt)² / 8.
            let bound = (PI / 3.0) * (2.0 * PI * 0.6 * p.period_s / 400.0).powi(2) / 8.0 + 1e-12;
            assert!((a.hip - b.hip).abs() <= bound, "t = {t}");
            assert!((a.knee - b.knee).abs() <= bound, "t = {t}");
        }
    }

    #[test]
    fn extraction_finds_the_period_and_the_steady_cycle() {
        let g = gait();
        let rate = 20.0;
        // A policy that starts somewhere else and converges onto the gait over the first 4 s.
        let q: Vec<JointPair> = (0..360)
            .map(|k| {
                let t = k as f64 / rate;
                let settle = (-t / 1.0).exp();
                let target = g.angles(t);
                JointPair::new(target.hip + settle * 0.8, target.knee - settle * 0.5)
            })
            .collect();
        let p = extract_cycle(&q, detection(rate), "test").unwrap();
        assert!((p.period_s - 1.0 / 0.6).abs() < 0.002 / 0.6, "period {}", p.period_s);
        assert!(p.closure_error_rad < 5e-3, "closure {}", p.closure_error_rad);
        // Playing the primitive from its start reproduces the gait up to a constant time shift.
        let shift = (0..2000)
            .map(|i| i as f64 * p.period_s / 2000.0)
            .min_by(|a, b| {
                let e = |s: f64| (p.at(0.0).hip - g.angles(s).hip).abs() + (p.at(0.0).knee - g.angles(s).knee).abs();
                e(*a).total_cmp(&e(*b))
            })
            .unwrap();
        for k in 0..50 {
            let t = k as f64 * 0.05;
            let (a, b) = (p.at(t), g.angles(t + shift));
            assert!((a.hip - b.hip).abs() < 0.02 && (a.knee - b.knee).abs() < 0.02, "t = {t}: {a:?} vs {b:?}");
        }
    }

    #[test]
    fn diagonal_pairs_are_half_a_cycle_apart() {
        let p = GaitPrimitive::from_sinusoid(&gait(), 64, "test");
        let t = 0.41;
        let [p1, p2, p3, p4] = limb_setpoints(&p, Coordination::HalfCycle, t);
        assert_eq!(p1, p4);
        assert_eq!(p2, p3);
        assert_eq!(p2, p.at(t + 0.5 * p.period_s));
        // Half a cycle later the pairs have swapped.
        let [q1, q2, ..] = limb_setpoints(&p, Coordination::HalfCycle, t + 0.5 * p.period_s);
        assert!((q2.hip - p1.hip).abs() < 1e-12 && (q1.hip - p2.hip).abs() < 1e-12);
        let all = limb_setpoints(&p, Coordination::InPhase, t);
        assert!(all.iter().all(|c| *c == p1));
    }

    #[test]
    fn flat_or_short_trajectories_have_no_cycle() {
        let still = vec![JointPair::new(1.0, 3.0); 360];
        assert!(matches!(extract_cycle(&still, detection(20.0), "x"), Err(PrimitiveError::NoCycle(_))));
        let g = gait();
        let short: Vec<_> = (0..40).map(|k| g.angles(k as f64 / 20.0)).collect();
        assert!(matches!(extract_cycle(&short, detection(20.0), "x"), Err(PrimitiveError::NoCycle(_))));
        let mut nan: Vec<_> = (0..360).map(|k| g.angles(k as f64 / 20.0)).collect();
        nan[100].hip = f64::NAN;
        assert!(matches!(extract_cycle(&nan, detection(20.0), "x"), Err(PrimitiveError::NoCycle(_))));
    }

    #[test]
    fn file_round_trip_and_bad_files() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("gait.json");
        let p = GaitPrimitive::from_sinusoid(&gait(), 33, "round trip");
        p.save(&path).unwrap();
        assert_eq!(GaitPrimitive::load(&path).unwrap(), p);
        let text = std::fs::read_to_string(&path).unwrap();
        let bad = text.replace(FORMAT, "something-else");
        assert!(matches!(GaitPrimitive::from_json_str(&bad), Err(PrimitiveError::Invalid(_))));
        assert!(matches!(GaitPrimitive::from_json_str(&text[..text.len() / 2]), Err(PrimitiveError::Malformed(_))));
        let mut nan = p.clone();
        nan.setpoints[3][1] = f64::NAN;
        assert!(nan.save(&path).is_err());
        assert_eq!(GaitPrimitive::load(&path).unwrap(), p, "a failed save leaves the old file");
        assert!(matches!(GaitPrimitive::load(&dir.path().join("none.json")), Err(PrimitiveError::Io { .. })));
    }
}
