//! What a calibration may move: named parameters ("knobs") with their bounds.
//!
//! A knob is either a number of the parameter file, by its dotted key, with the bounds of
//! [`CALIBRATION_BOUNDS`], or a scale factor that multiplies several keys at once where the
//! physics has one uncertain number behind them (a servo's stall torque for every joint that uses
//! the servo; the time scale of both Wagner exponentials). Every knob writes back into the file:
//! a calibrated parameter set is an ordinary parameter file.

use super::CalibrationError;
use crate::params::{TowingTankParams, CALIBRATION_BOUNDS};
use safeswim_core::overrides;

/// A scale factor: one uncertain number behind several keys of the file.
struct Scale {
    /// The knob's name.
    name: &'static str,
    /// The keys it multiplies; `{hip}`/`{knee}` stand for the joints' servo profile names.
    targets: &'static [&'static str],
    /// Each target is multiplied by `value^power`.
    power: f64,
    /// Bounds of the value.
    min: f64,
    max: f64,
    /// What it means, for reports.
    meaning: &'static str,
}

const SCALES: [Scale; 4] = [
    Scale {
        name: "hydro.wagner.time_scale",
        targets: &["hydro.wagner.b1", "hydro.wagner.b2"],
        power: -1.0,
        min: 0.5,
        max: 2.0,
        meaning: "time scale of the circulatory lag: both Wagner rates b₁, b₂ are divided by it",
    },
    Scale {
        name: "servo.stall_torque_scale",
        targets: &["servo.profiles.{hip}.stall_torque", "servo.profiles.{knee}.stall_torque"],
        power: 1.0,
        min: 0.6,
        max: 1.4,
        meaning: "stall torque of the servos, relative to the catalogue",
    },
    Scale {
        name: "servo.no_load_speed_scale",
        targets: &["servo.profiles.{hip}.no_load_speed", "servo.profiles.{knee}.no_load_speed"],
        power: 1.0,
        min: 0.6,
        max: 1.4,
        meaning: "no-load speed of the servos, relative to the catalogue",
    },
    Scale {
        name: "servo.position_gain_scale",
        targets: &[
            "servo.motor.hip.position_p_gain",
            "servo.motor.knee.position_p_gain",
            "servo.kinematic.hip.bandwidth_hz",
            "servo.kinematic.knee.bandwidth_hz",
        ],
        power: 1.0,
        min: 0.25,
        max: 4.0,
        meaning: "the servos' position-loop gain (their bandwidth): P gains and the follower's bandwidth",
    },
];

/// Keys the simulated forces are linear in, given the motion: the force coefficients and the
/// added-mass coefficient. The first stage of the fit solves for these by least squares.
const LINEAR: [&str; 5] = [
    "hydro.coefficients.lift_amplitude",
    "hydro.coefficients.drag_mean",
    "hydro.coefficients.normal_max",
    "hydro.coefficients.friction",
    "hydro.added_mass.coefficient",
];

/// The default fitted set, in the base file's coefficient model: the broadside normal-force
/// level, fold factor and time, added mass, Wagner time scale, servo stall torque, no-load speed
/// and loop gain.
pub fn default_keys(base: &TowingTankParams) -> Vec<String> {
    let normal = match base.hydro.coefficients {
        crate::hydro::ForceCoefficients::WangBirchDickinson { .. } => "hydro.coefficients.drag_mean",
        crate::hydro::ForceCoefficients::FlatPlate { .. } => "hydro.coefficients.normal_max",
    };
    [
        normal,
        "hydro.folding.factor",
        "hydro.folding.time_constant",
        "hydro.added_mass.coefficient",
        "hydro.wagner.time_scale",
        "servo.stall_torque_scale",
        "servo.no_load_speed_scale",
        "servo.position_gain_scale",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

/// Every knob name `--fit` accepts, for error messages and `--help`.
pub fn known_keys() -> Vec<&'static str> {
    CALIBRATION_BOUNDS.iter().map(|b| b.0).chain(SCALES.iter().map(|s| s.name)).collect()
}

/// One fitted parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Knob {
    /// Its name: a dotted key of the parameter file or a scale factor's name.
    pub key: String,
    /// Smallest value the fit may give it.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Its value in the base parameters (1 for a scale).
    pub base: f64,
    /// Whether the forces are linear in it (fitted first by least squares).
    pub linear: bool,
    /// For a scale: the keys it multiplies and the power; empty for a plain key.
    targets: Vec<String>,
    power: f64,
}

impl Knob {
    /// Resolves `key` against `base`: refuses a name that is neither a bounded key nor a scale,
    /// or a key the base file does not have (another coefficient model's, say).
    pub fn resolve(key: &str, base: &TowingTankParams) -> Result<Self, CalibrationError> {
        let unknown = |reason: String| CalibrationError::UnknownKey { key: key.to_string(), reason };
        if let Some(&(_, min, max)) = CALIBRATION_BOUNDS.iter().find(|b| b.0 == key) {
            let value = base.value(key).ok_or_else(|| {
                unknown("the base parameter file has no such number (another coefficient model's key?)".into())
            })?;
            return Ok(Knob {
                key: key.to_string(),
                min,
                max,
                base: value,
                linear: LINEAR.contains(&key),
                targets: Vec::new(),
                power: 1.0,
            });
        }
        let Some(scale) = SCALES.iter().find(|s| s.name == key) else {
            return Err(unknown(format!("fittable keys are: {}", known_keys().join(", "))));
        };
        let profile = |joint: &str| match joint {
            "hip" => base.servo.motor.hip.profile.clone(),
            _ => base.servo.motor.knee.profile.clone(),
        };
        let mut resolved: Vec<String> = Vec::new();
        for t in scale.targets {
            let t = t.replace("{hip}", &profile("hip")).replace("{knee}", &profile("knee"));
            if base.value(&t).is_none() {
                return Err(unknown(format!("the base parameter file has no `{t}`")));
            }
            if !resolved.contains(&t) {
                resolved.push(t);
            }
        }
        Ok(Knob {
            key: key.to_string(),
            min: scale.min,
            max: scale.max,
            base: 1.0,
            linear: false,
            targets: resolved,
            power: scale.power,
        })
    }

    /// What the knob means, for reports.
    pub fn meaning(&self) -> String {
        match SCALES.iter().find(|s| s.name == self.key) {
            Some(s) => s.meaning.to_string(),
            None => format!("`{}` of the parameter file", self.key),
        }
    }

    /// Width of the allowed range.
    pub fn range(&self) -> f64 {
        self.max - self.min
    }

    /// The value for a position `u ∈ [0, 1]` across the range.
    pub fn at(&self, u: f64) -> f64 {
        self.min + u.clamp(0.0, 1.0) * self.range()
    }

    /// The position of `value` across the range.
    pub fn position(&self, value: f64) -> f64 {
        (value - self.min) / self.range()
    }
}

/// Replaces the number at `key` by `f` of it, as a float; `None` when `key` names no number.
fn set_number(doc: &mut toml::Value, key: &str, f: impl FnOnce(f64) -> f64) -> Option<()> {
    let old = overrides::number(doc, key)?;
    overrides::set(doc, key, toml::Value::Float(f(old))).ok()
}

/// `base` with each knob at its value, validated.
pub fn apply(base: &TowingTankParams, knobs: &[Knob], values: &[f64]) -> Result<TowingTankParams, CalibrationError> {
    let mut doc = toml::Value::try_from(base).map_err(|e| CalibrationError::Params(e.to_string()))?;
    for (k, &v) in knobs.iter().zip(values) {
        if k.targets.is_empty() {
            set_number(&mut doc, &k.key, |_| v)
        } else {
            k.targets.iter().try_for_each(|t| set_number(&mut doc, t, |old| old * v.powf(k.power)))
        }
        .ok_or_else(|| CalibrationError::UnknownKey {
            key: k.key.clone(),
            reason: "not a number of the file".into(),
        })?;
    }
    let p: TowingTankParams = doc.try_into().map_err(|e: toml::de::Error| CalibrationError::Params(e.to_string()))?;
    p.validate().map_err(|e| CalibrationError::Params(e.to_string()))?;
    Ok(p)
}
