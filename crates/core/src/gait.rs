//! The paper's sinusoidal gait and the parameter space of its brute-force search.
//!
//! ```text
//! θ_H(t) = A_H sin(2π f t)     + θ_H0
//! θ_K(t) = A_K sin(2π f t + φ) + θ_K0
//! ```
//!
//! with angles in the convention of [`crate::joint`] (radians). A gait can be written as
//! `key=value` pairs, where a value is a number or a multiple of π:
//!
//! ```
//! use safeswim_core::gait::SinusoidalGait;
//! let g: SinusoidalGait =
//!     "amp_hip=pi/3, amp_knee=pi/4, freq_hz=0.6, phase=2.2, offset_hip=0.5pi, offset_knee=5pi/4"
//!         .parse()
//!         .unwrap();
//! assert_eq!(g.amp_hip, std::f64::consts::PI / 3.0);
//! assert_eq!(g.to_string().parse::<SinusoidalGait>().unwrap(), g); // exact round trip
//! ```

use crate::joint::{Interval, JointPair};
use crate::lhs::latin_hypercube_seeded;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

/// Names of the six gait parameters, in [`SinusoidalGait::to_array`] order; also the keys of the
/// text form.
pub const GAIT_PARAMETERS: [&str; 6] = ["amp_hip", "amp_knee", "freq_hz", "phase", "offset_hip", "offset_knee"];

/// A sinusoidal two-joint gait (Eq. `brute_force` of the paper).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SinusoidalGait {
    /// Hip amplitude `A_H` (rad), ≥ 0.
    pub amp_hip: f64,
    /// Knee amplitude `A_K` (rad), ≥ 0.
    pub amp_knee: f64,
    /// Gait frequency `f` (Hz), > 0.
    pub freq_hz: f64,
    /// Phase lead `φ` of the knee over the hip (rad).
    pub phase: f64,
    /// Hip offset `θ_H0`, the centre of the hip swing (rad).
    pub offset_hip: f64,
    /// Knee offset `θ_K0`, the centre of the knee swing (rad).
    pub offset_knee: f64,
}

/// Why a gait or a gait space is not usable, or why gait text did not parse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GaitError {
    /// A parameter is NaN or infinite.
    #[error("gait parameter {field} is not finite ({value})")]
    NonFinite {
        /// The parameter.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// The frequency is zero or negative.
    #[error("gait parameter freq_hz must be positive, got {value}")]
    NonPositiveFrequency {
        /// The frequency (Hz).
        value: f64,
    },
    /// An amplitude is negative.
    #[error("gait parameter {field} must not be negative, got {value}")]
    NegativeAmplitude {
        /// `amp_hip` or `amp_knee`.
        field: &'static str,
        /// Its value (rad).
        value: f64,
    },
    /// A key of the text form is not a gait parameter.
    #[error("unknown gait parameter `{key}` (expected one of {})", GAIT_PARAMETERS.join(", "))]
    UnknownKey {
        /// The key as written.
        key: String,
    },
    /// The values-only form has neither four nor six values.
    #[error("a gait of values alone takes four (A_H,A_K,f,phi) or six (…,offset_hip,offset_knee), got {count}")]
    Positional {
        /// How many values were given.
        count: usize,
    },
    /// A parameter appeared twice in the text form.
    #[error("gait parameter {key} given twice")]
    DuplicateKey {
        /// The key.
        key: &'static str,
    },
    /// A key of the text form is missing.
    #[error("gait parameter {key} missing (all six of {} are required)", GAIT_PARAMETERS.join(", "))]
    MissingKey {
        /// The first missing key.
        key: &'static str,
    },
    /// A piece of the text form is not `key=value`.
    #[error("expected key=value, got `{pair}`")]
    NotAPair {
        /// The piece as written.
        pair: String,
    },
    /// A value of the text form did not parse.
    #[error("gait parameter {key}: cannot read `{value}`: {reason}")]
    BadValue {
        /// The key.
        key: &'static str,
        /// The value as written.
        value: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A range of a [`GaitSpace`] is unusable.
    #[error("gait space range for {field} [{min}, {max}] is invalid: {reason}")]
    InvalidRange {
        /// The parameter.
        field: &'static str,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
        /// What is wrong.
        reason: &'static str,
    },
}

impl SinusoidalGait {
    /// Joint angles at time `t` (s) after the gait's start (rad).
    pub fn angles(&self, t: f64) -> JointPair {
        let wt = 2.0 * PI * self.freq_hz * t;
        JointPair::new(
            self.amp_hip * wt.sin() + self.offset_hip,
            self.amp_knee * (wt + self.phase).sin() + self.offset_knee,
        )
    }

    /// Joint angular velocities at time `t` (s): the exact derivative of [`angles`](Self::angles)
    /// (rad/s).
    pub fn rates(&self, t: f64) -> JointPair {
        let w = 2.0 * PI * self.freq_hz;
        let wt = w * t;
        JointPair::new(self.amp_hip * w * wt.cos(), self.amp_knee * w * (wt + self.phase).cos())
    }

    /// The cycle duration `1/f` (s).
    pub fn period(&self) -> f64 {
        1.0 / self.freq_hz
    }

    /// Checks that every parameter is finite, the frequency positive and the amplitudes
    /// non-negative; the error names the first offending parameter.
    pub fn validate(&self) -> Result<(), GaitError> {
        for (field, value) in GAIT_PARAMETERS.into_iter().zip(self.to_array()) {
            if !value.is_finite() {
                return Err(GaitError::NonFinite { field, value });
            }
        }
        for (field, value) in [("amp_hip", self.amp_hip), ("amp_knee", self.amp_knee)] {
            if value < 0.0 {
                return Err(GaitError::NegativeAmplitude { field, value });
            }
        }
        if self.freq_hz <= 0.0 {
            return Err(GaitError::NonPositiveFrequency { value: self.freq_hz });
        }
        Ok(())
    }

    /// A gait known to make strong thrust on the towing tank (a mean of about 0.29 N at the
    /// default tow speed of 0.15 m/s), shared as a fixture by tests, benches and examples:
    /// A_H = π/3, A_K = π/4, f = 0.6 Hz, φ = π, θ_H0 = π/4, θ_K0 = π.
    ///
    /// It lies in [`GaitSpace::paper`], on the upper bounds of both amplitudes, the frequency
    /// and the phase and on the lower bound of the hip offset; the knee swings about π, a
    /// straight knee.
    pub const fn strong_thrust() -> Self {
        SinusoidalGait {
            amp_hip: PI / 3.0,
            amp_knee: PI / 4.0,
            freq_hz: 0.6,
            phase: PI,
            offset_hip: PI / 4.0,
            offset_knee: PI,
        }
    }

    /// The parameters in [`GAIT_PARAMETERS`] order.
    pub const fn to_array(&self) -> [f64; 6] {
        [self.amp_hip, self.amp_knee, self.freq_hz, self.phase, self.offset_hip, self.offset_knee]
    }

    /// A gait from its parameters in [`GAIT_PARAMETERS`] order (not validated).
    pub const fn from_array(a: [f64; 6]) -> Self {
        SinusoidalGait {
            amp_hip: a[0],
            amp_knee: a[1],
            freq_hz: a[2],
            phase: a[3],
            offset_hip: a[4],
            offset_knee: a[5],
        }
    }
}

/// The text form `amp_hip=…,amp_knee=…,freq_hz=…,phase=…,offset_hip=…,offset_knee=…`, with each
/// number in its shortest exact form, so that parsing it gives the same gait bit for bit.
impl fmt::Display for SinusoidalGait {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, (key, value)) in GAIT_PARAMETERS.iter().zip(self.to_array()).enumerate() {
            let sep = if i == 0 { "" } else { "," };
            write!(f, "{sep}{key}={value}")?;
        }
        Ok(())
    }
}

/// Parses comma-separated `key=value` pairs: all six [`GAIT_PARAMETERS`] exactly once, in any
/// order, whitespace ignored; or the values alone in [`GAIT_PARAMETERS`] order, four of them
/// (`A_H,A_K,f,phi`, both offsets then [`DEFAULT_OFFSET`]) or all six. A value is a number
/// (`0.6`, `1e-1`) or a multiple of π: `[c][*]pi[/d]` (`pi`, `-pi/2`, `5pi/4`, `2*pi/3`,
/// `0.25pi`; `π` works too), or `number/d`. The parsed gait is validated.
impl FromStr for SinusoidalGait {
    type Err = GaitError;

    fn from_str(s: &str) -> Result<Self, GaitError> {
        if !s.contains('=') {
            return positional(s);
        }
        let mut values: [Option<f64>; 6] = [None; 6];
        for pair in s.split(',').filter(|p| !p.trim().is_empty()) {
            let (key, text) = pair.split_once('=').ok_or_else(|| GaitError::NotAPair { pair: pair.trim().into() })?;
            let key = key.trim();
            let index = GAIT_PARAMETERS
                .iter()
                .position(|&k| k == key)
                .ok_or_else(|| GaitError::UnknownKey { key: key.into() })?;
            let name = GAIT_PARAMETERS[index];
            if values[index].is_some() {
                return Err(GaitError::DuplicateKey { key: name });
            }
            let value = parse_value(text).map_err(|reason| GaitError::BadValue {
                key: name,
                value: text.trim().into(),
                reason,
            })?;
            values[index] = Some(value);
        }
        let mut a = [0.0; 6];
        for (i, v) in values.into_iter().enumerate() {
            a[i] = v.ok_or(GaitError::MissingKey { key: GAIT_PARAMETERS[i] })?;
        }
        let gait = SinusoidalGait::from_array(a);
        gait.validate()?;
        Ok(gait)
    }
}

/// The joint offset of the four-value form: the middle of the paper's offset range
/// [π/4, 5π/4] ([`GaitSpace::paper`]), a swing about the horizontal.
pub const DEFAULT_OFFSET: f64 = 3.0 * PI / 4.0;

/// The values-only form of [`SinusoidalGait`]'s `FromStr`.
fn positional(s: &str) -> Result<SinusoidalGait, GaitError> {
    let texts: Vec<&str> = s.split(',').map(str::trim).collect();
    if texts.len() != 4 && texts.len() != 6 {
        return Err(GaitError::Positional { count: texts.len() });
    }
    let mut a = [DEFAULT_OFFSET; 6];
    for (i, text) in texts.iter().enumerate() {
        let key = GAIT_PARAMETERS[i];
        a[i] = parse_value(text).map_err(|reason| GaitError::BadValue { key, value: (*text).into(), reason })?;
    }
    let gait = SinusoidalGait::from_array(a);
    gait.validate()?;
    Ok(gait)
}

/// A number or a multiple of π, see [`SinusoidalGait`]'s `FromStr`.
fn parse_value(text: &str) -> Result<f64, String> {
    let s: String = text.chars().filter(|c| !c.is_whitespace()).collect::<String>().replace('π', "pi");
    if s.is_empty() {
        return Err("empty value".into());
    }
    let (num, den) = match s.split_once('/') {
        Some((n, d)) => (n, Some(d)),
        None => (s.as_str(), None),
    };
    let numerator = match num.to_ascii_lowercase().split_once("pi") {
        Some((coef, rest)) => {
            if !rest.is_empty() {
                return Err(format!("unexpected `{rest}` after pi"));
            }
            let coef = coef.strip_suffix('*').unwrap_or(coef);
            let c = match coef {
                "" | "+" => 1.0,
                "-" => -1.0,
                c => parse_number(c)?,
            };
            c * PI
        }
        None => parse_number(num)?,
    };
    let value = match den {
        Some(d) => {
            let d = parse_number(d)?;
            if d == 0.0 {
                return Err("division by zero".into());
            }
            numerator / d
        }
        None => numerator,
    };
    if value.is_finite() {
        Ok(value)
    } else {
        Err("not a finite number".into())
    }
}

fn parse_number(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!("`{s}` is not a finite number")),
        Err(_) => Err(format!("`{s}` is not a number")),
    }
}

/// Ranges of the six gait parameters: the box searched by brute force.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitSpace {
    /// Range of `A_H` (rad). Paper: `[π/6, π/3]`.
    pub amp_hip: Interval,
    /// Range of `A_K` (rad). Paper: `[π/12, π/4]`.
    pub amp_knee: Interval,
    /// Range of `f` (Hz). Paper: `[0.3, 0.6]`.
    pub freq_hz: Interval,
    /// Range of `φ` (rad). Paper: `[0, π]`.
    pub phase: Interval,
    /// Range of `θ_H0` (rad). Paper: `[π/4, 5π/4]`.
    pub offset_hip: Interval,
    /// Range of `θ_K0` (rad). Paper: `[π/4, 5π/4]`.
    pub offset_knee: Interval,
}

impl Default for GaitSpace {
    fn default() -> Self {
        GaitSpace::paper()
    }
}

impl GaitSpace {
    /// The ranges of the paper's Table "Experimental Parameter Ranges".
    pub fn paper() -> Self {
        let offsets = Interval::new(PI / 4.0, 5.0 * PI / 4.0);
        GaitSpace {
            amp_hip: Interval::new(PI / 6.0, PI / 3.0),
            amp_knee: Interval::new(PI / 12.0, PI / 4.0),
            freq_hz: Interval::new(0.3, 0.6),
            phase: Interval::new(0.0, PI),
            offset_hip: offsets,
            offset_knee: offsets,
        }
    }

    /// The six ranges in [`GAIT_PARAMETERS`] order.
    pub fn intervals(&self) -> [Interval; 6] {
        [self.amp_hip, self.amp_knee, self.freq_hz, self.phase, self.offset_hip, self.offset_knee]
    }

    /// Checks that every range is finite with `min ≤ max` (equal bounds pin a parameter), that
    /// amplitudes cannot go negative and that frequencies stay positive.
    pub fn validate(&self) -> Result<(), GaitError> {
        for (field, iv) in GAIT_PARAMETERS.into_iter().zip(self.intervals()) {
            let bad = |reason| Err(GaitError::InvalidRange { field, min: iv.min, max: iv.max, reason });
            if !(iv.min.is_finite() && iv.max.is_finite()) {
                return bad("bounds must be finite");
            }
            if iv.min > iv.max {
                return bad("min exceeds max");
            }
            if field.starts_with("amp_") && iv.min < 0.0 {
                return bad("amplitudes must not be negative");
            }
            if field == "freq_hz" && iv.min <= 0.0 {
                return bad("frequencies must be positive");
            }
        }
        Ok(())
    }

    /// True when every parameter of `gait` lies in its range.
    pub fn contains(&self, gait: &SinusoidalGait) -> bool {
        self.intervals().iter().zip(gait.to_array()).all(|(iv, v)| iv.contains(v))
    }

    /// `n` gaits by Latin Hypercube Sampling of this box (see [`crate::lhs`]), mapped affinely
    /// from the unit cube; the same `seed` gives the same gaits. Each parameter's range, cut into
    /// `n` equal strata, has exactly one gait per stratum. Check the space with
    /// [`validate`](Self::validate) first: an invalid space yields invalid gaits.
    pub fn sample_lhs(&self, n: usize, seed: u64) -> Vec<SinusoidalGait> {
        let intervals = self.intervals();
        latin_hypercube_seeded(n, 6, seed)
            .into_iter()
            .map(|u| {
                // `min` keeps round-off of min + u·width from stepping past max.
                SinusoidalGait::from_array(std::array::from_fn(|d| {
                    let iv = intervals[d];
                    (iv.min + u[d] * iv.width()).min(iv.max)
                }))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    const EXAMPLE: &str = "amp_hip=0.9,amp_knee=0.6,freq_hz=0.5,phase=2.2,offset_hip=1.6,offset_knee=2.8";

    fn example() -> SinusoidalGait {
        SinusoidalGait::from_array([0.9, 0.6, 0.5, 2.2, 1.6, 2.8])
    }

    #[test]
    fn the_values_alone_parse_in_parameter_order() {
        let four: SinusoidalGait = "0.7, 0.5, 0.45, 1.57".parse().unwrap();
        assert_eq!(four.to_array(), [0.7, 0.5, 0.45, 1.57, 3.0 * PI / 4.0, 3.0 * PI / 4.0]);
        let six: SinusoidalGait = "0.9,0.6,0.5,2.2,1.6,2.8".parse().unwrap();
        assert_eq!(six, example());
        assert_eq!("pi/3,pi/4,0.6,pi,pi/4,pi".parse::<SinusoidalGait>().unwrap(), SinusoidalGait::strong_thrust());
        assert!(matches!("0.7,0.5,0.45".parse::<SinusoidalGait>(), Err(GaitError::Positional { count: 3 })));
        assert!(matches!("0.7,0.5,x,1".parse::<SinusoidalGait>(), Err(GaitError::BadValue { key: "freq_hz", .. })));
        assert!(matches!("0.7,0.5,0,1".parse::<SinusoidalGait>(), Err(GaitError::NonPositiveFrequency { .. })));
    }

    #[test]
    fn angles_follow_the_closed_form() {
        let g = example();
        assert_eq!(g.angles(0.0), JointPair::new(1.6, 0.6 * 2.2f64.sin() + 2.8));
        // A quarter period in: the hip is at its top, the knee a quarter turn further.
        let q = g.angles(0.5);
        assert_relative_eq!(q.hip, 0.9 + 1.6, max_relative = 1e-15);
        assert_relative_eq!(q.knee, 0.6 * 2.2f64.cos() + 2.8, max_relative = 1e-14);
        assert_eq!(g.period(), 2.0);
        let later = g.angles(7.3 + g.period());
        assert_relative_eq!(later.hip, g.angles(7.3).hip, max_relative = 1e-12);
        assert_relative_eq!(later.knee, g.angles(7.3).knee, max_relative = 1e-12);
    }

    #[test]
    fn rates_are_the_derivative_of_angles() {
        let g = SinusoidalGait::from_array([PI / 3.0, PI / 4.0, 0.6, 1.3, 0.8, 2.0]);
        let h = 1e-6;
        for i in 0..50 {
            let t = 0.037 * i as f64;
            let (a, b) = (g.angles(t + h), g.angles(t - h));
            let r = g.rates(t);
            assert_relative_eq!(r.hip, (a.hip - b.hip) / (2.0 * h), epsilon = 1e-7);
            assert_relative_eq!(r.knee, (a.knee - b.knee) / (2.0 * h), epsilon = 1e-7);
        }
    }

    #[test]
    fn parses_the_documented_form_in_any_order_with_spaces() {
        let g: SinusoidalGait = EXAMPLE.parse().unwrap();
        assert_eq!(g, example());
        assert_eq!(g.to_array(), [0.9, 0.6, 0.5, 2.2, 1.6, 2.8]);
        let shuffled = " offset_knee = 2.8 , phase=2.2,freq_hz=0.5, amp_knee=0.6,\
                        offset_hip=1.6 ,amp_hip=0.9 ,";
        assert_eq!(shuffled.parse::<SinusoidalGait>().unwrap(), g);
        assert_eq!(SinusoidalGait::from_array(g.to_array()), g);
    }

    #[test]
    fn parses_multiples_of_pi() {
        for (text, want) in [
            ("pi/3", PI / 3.0),
            ("5pi/4", 5.0 * PI / 4.0),
            ("0.25pi", 0.25 * PI),
            ("2*pi/3", 2.0 * PI / 3.0),
            ("-pi/2", -PI / 2.0),
            ("PI", PI),
            ("π/6", PI / 6.0),
            ("1/8", 0.125),
            (" 1e-1 ", 0.1),
        ] {
            assert_eq!(parse_value(text), Ok(want), "{text}");
        }
        for bad in ["", "pi2", "2pie", "x", "pi/0", "pi/", "1/pi", "nan", "inf", "1e400"] {
            assert!(parse_value(bad).is_err(), "{bad} parsed");
        }
    }

    #[test]
    fn display_round_trips_exactly() {
        let g = SinusoidalGait::from_array([PI / 6.0, 0.1 + 0.2, 1.0 / 3.0, 3e-17, 1.25, 2.0]);
        assert_eq!(g.to_string().parse::<SinusoidalGait>().unwrap(), g);
        assert!(g.to_string().starts_with("amp_hip=0.5235987755982988,amp_knee="));
    }

    #[test]
    fn parse_errors_name_the_key() {
        let cases = [
            (EXAMPLE.replace("phase", "phaze"), "phaze"),
            (format!("{EXAMPLE},freq_hz=0.4"), "freq_hz"),
            (EXAMPLE.replace(",offset_knee=2.8", ""), "offset_knee"),
            (EXAMPLE.replace("0.5", "NaN"), "freq_hz"),
            (EXAMPLE.replace("0.5", "fast"), "freq_hz"),
            (EXAMPLE.replace("0.5", "0"), "freq_hz"),
            (EXAMPLE.replace("amp_knee=0.6", "amp_knee=-0.6"), "amp_knee"),
            (EXAMPLE.replace("phase=2.2", "phase"), "phase"),
        ];
        for (text, key) in cases {
            let err = text.parse::<SinusoidalGait>().unwrap_err();
            assert!(err.to_string().contains(key), "`{text}` → {err}");
        }
        assert!(matches!(
            format!("{EXAMPLE},amp_hip=1").parse::<SinusoidalGait>(),
            Err(GaitError::DuplicateKey { key: "amp_hip" })
        ));
        assert!(matches!("amp_hip=1".parse::<SinusoidalGait>(), Err(GaitError::MissingKey { key: "amp_knee" })));
    }

    #[test]
    fn validate_rejects_each_bad_parameter() {
        for (i, key) in GAIT_PARAMETERS.iter().enumerate() {
            let mut a = example().to_array();
            a[i] = f64::INFINITY;
            let err = SinusoidalGait::from_array(a).validate().unwrap_err();
            assert_eq!(err, GaitError::NonFinite { field: key, value: f64::INFINITY });
        }
        let g = SinusoidalGait { freq_hz: -0.1, ..example() };
        assert_eq!(g.validate(), Err(GaitError::NonPositiveFrequency { value: -0.1 }));
        assert!(SinusoidalGait { amp_hip: 0.0, ..example() }.validate().is_ok());
    }

    #[test]
    fn paper_space_matches_the_table() {
        let s = GaitSpace::paper();
        assert_eq!(s, GaitSpace::default());
        s.validate().unwrap();
        assert_eq!(s.amp_hip, Interval::new(PI / 6.0, PI / 3.0));
        assert_eq!(s.amp_knee, Interval::new(PI / 12.0, PI / 4.0));
        assert_eq!(s.freq_hz, Interval::new(0.3, 0.6));
        assert_eq!(s.phase, Interval::new(0.0, PI));
        assert_eq!(s.offset_hip, Interval::new(PI / 4.0, 5.0 * PI / 4.0));
        assert_eq!(s.offset_knee, s.offset_hip);
        let bad = GaitSpace { freq_hz: Interval::new(0.0, 0.6), ..s };
        assert!(matches!(bad.validate(), Err(GaitError::InvalidRange { field: "freq_hz", .. })));
        let bad = GaitSpace { phase: Interval::new(1.0, 0.5), ..s };
        assert!(matches!(bad.validate(), Err(GaitError::InvalidRange { field: "phase", .. })));
        let bad = GaitSpace { amp_knee: Interval::new(-0.1, 0.5), ..s };
        assert!(matches!(bad.validate(), Err(GaitError::InvalidRange { field: "amp_knee", .. })));
    }

    #[test]
    fn lhs_gaits_are_valid_inside_the_space_and_stratified() {
        let space = GaitSpace::paper();
        let n = 500;
        let gaits = space.sample_lhs(n, 17);
        assert_eq!(gaits.len(), n);
        for g in &gaits {
            assert!(space.contains(g), "{g}");
            g.validate().unwrap();
        }
        for (d, iv) in space.intervals().iter().enumerate() {
            let mut hit = vec![false; n];
            for g in &gaits {
                let u = (g.to_array()[d] - iv.min) / iv.width();
                let k = ((u * n as f64).floor() as usize).min(n - 1);
                assert!(!hit[k], "{} stratum {k} hit twice", GAIT_PARAMETERS[d]);
                hit[k] = true;
            }
        }
        assert_eq!(gaits, space.sample_lhs(n, 17));
        assert_ne!(gaits, space.sample_lhs(n, 18));
        // A pinned parameter stays pinned.
        let pinned = GaitSpace { freq_hz: Interval::new(0.5, 0.5), ..space };
        pinned.validate().unwrap();
        assert!(pinned.sample_lhs(20, 1).iter().all(|g| g.freq_hz == 0.5));
    }

    #[test]
    fn the_strong_thrust_gait_lies_in_the_paper_space_and_validates() {
        let g = SinusoidalGait::strong_thrust();
        g.validate().unwrap();
        let space = GaitSpace::paper();
        assert!(space.contains(&g));
        // Amplitudes, frequency and phase on their upper bounds, the hip offset on its lower.
        let top = |iv: Interval| iv.max;
        assert_eq!(
            [g.amp_hip, g.amp_knee, g.freq_hz, g.phase],
            [space.amp_hip, space.amp_knee, space.freq_hz, space.phase].map(top)
        );
        assert_eq!(g.offset_hip, space.offset_hip.min);
    }

    #[test]
    fn contains_checks_every_parameter() {
        let space = GaitSpace::paper();
        let inside = SinusoidalGait::from_array([0.8, 0.5, 0.45, 2.2, 1.6, 2.8]);
        assert!(space.contains(&inside));
        for d in 0..6 {
            let mut a = inside.to_array();
            a[d] = space.intervals()[d].max + 1e-9;
            assert!(!space.contains(&SinusoidalGait::from_array(a)), "{}", GAIT_PARAMETERS[d]);
        }
    }

    #[test]
    fn serde_round_trip_and_unknown_fields() {
        let g = example();
        let json = serde_json::to_string(&g).unwrap();
        assert_eq!(serde_json::from_str::<SinusoidalGait>(&json).unwrap(), g);
        let extra = json.replace('}', ",\"amp\":1.0}");
        assert!(serde_json::from_str::<SinusoidalGait>(&extra).is_err());
        let s = GaitSpace::paper();
        let json = serde_json::to_string(&s).unwrap();
        assert_eq!(serde_json::from_str::<GaitSpace>(&json).unwrap(), s);
    }
}
