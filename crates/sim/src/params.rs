//! Parameters of the towing-tank simulator, loaded from a versioned TOML file.
//!
//! The default file, `params/towing_tank.toml`, is embedded in the binary and documents every
//! value with its unit and source; [`TowingTankParams::default`] parses it. A user's file must
//! name every key (there are no silent fallbacks) and unknown keys are rejected, so a typo
//! cannot go unnoticed.

use crate::fourbar::KneeLinkage;
use crate::hydro::added_mass::AddedMassParams;
use crate::hydro::wagner::WagnerParams;
use crate::hydro::ForceCoefficients;
use crate::servo::{Drive, Motor, MotorParams, ServoModel, ServoParams, ServoProfile};
use safeswim_core::chain::FilterConfig;
use safeswim_core::overrides;
use safeswim_core::{JointLimits, JointPair};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The embedded default parameter file.
pub const DEFAULT_TOML: &str = include_str!("../params/towing_tank.toml");

/// The parameter-file version this build understands.
pub const PARAMS_VERSION: u32 = 1;

/// Why a parameter file was refused.
#[derive(Debug, thiserror::Error)]
pub enum ParamsError {
    /// The file could not be read.
    #[error("cannot read parameter file {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The TOML did not parse into the parameter structure (the error names the file, line
    /// and key).
    #[error("malformed parameter file {0}")]
    Parse(safeswim_core::toml_text::TomlError),
    /// The file is of another version.
    #[error("parameter file version {found} is not supported (this build reads version {expected})")]
    Version {
        /// Version in the file.
        found: u32,
        /// Version this build reads.
        expected: u32,
    },
    /// A value is out of its physical range.
    #[error("invalid parameter `{key}`: {reason}")]
    Invalid {
        /// Dotted key, e.g. `limb.strips`.
        key: String,
        /// Why.
        reason: String,
    },
}

/// A [`ParamsError::Invalid`] for the dotted `key`.
pub(crate) fn invalid(key: &str, reason: impl Into<String>) -> ParamsError {
    ParamsError::Invalid { key: key.to_string(), reason: reason.into() }
}

/// Water properties.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Water {
    /// Density ρ (kg/m³). Default 1000.
    pub density: f64,
    /// Gravitational acceleration g (m/s²). Default 9.81.
    pub gravity: f64,
}

/// The towing carriage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Carriage {
    /// Tow speed U (m/s); the water streams past the limb at −U along x. Default 0.15.
    pub speed: f64,
    /// Depth of the hip axis below the free surface (m). Default 0.30.
    pub hip_depth: f64,
}

/// Limb and web geometry.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limb {
    /// Hip axis to knee axis (m). Default 0.10.
    pub thigh_length: f64,
    /// Knee axis to web tip (m). Default 0.12.
    pub shank_length: f64,
    /// Length of the web along the shank, ending at its tip (m). Default 0.08.
    pub web_length: f64,
    /// Width of the web across the shank (m). Default 0.05.
    pub web_width: f64,
    /// Number of blade-element strips along the web. Default 6.
    pub strips: usize,
}

/// Simulation, sensor and control rates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Timing {
    /// Physics integration rate (Hz). Default 200. Must divide the sensor rate.
    pub physics_rate_hz: u32,
    /// Native force/torque sensor rate (Hz). Default 1000.
    pub sensor_rate_hz: u32,
    /// Control rate f_s (Hz). Default 20. Must divide the physics rate.
    pub control_rate_hz: u32,
    /// Control steps per episode. Default 360.
    pub episode_steps: usize,
}

/// Action scaling.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionParams {
    /// Joint set-point change of a unit action (rad per control step). Default 20°.
    pub max_step: f64,
}

/// Observation settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationParams {
    /// Frequency of the phase clock (Hz). Default 0.5.
    pub phase_clock_hz: f64,
}

/// Reward settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardParams {
    /// k_r in r_t = k_r·Fx_t (1/N). Default 1.
    pub thrust_gain: f64,
}

/// One value per joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerJoint<T> {
    /// Hip joint.
    pub hip: T,
    /// Knee joint (the knee servo, before the four-bar).
    pub knee: T,
}

/// Both servos and how set-points reach them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Servos {
    /// Which servo model moves the joints. Default `motor`.
    pub model: ServoModel,
    /// Feed each control-rate set-point as a linear ramp over the control period. Default true.
    pub ramp_setpoints: bool,
    /// The kinematic follower's limits (used by `model = "kinematic"`).
    pub kinematic: PerJoint<ServoParams>,
    /// Each joint's motor (used by `model = "motor"`, and by the kinematic model to report the
    /// torque its motion needs).
    pub motor: PerJoint<MotorParams>,
    /// The catalogue of servo types the joints may name.
    pub profiles: BTreeMap<String, ServoProfile>,
}

impl Servos {
    /// The resolved drives of the hip and knee.
    pub fn drives(&self) -> Result<[Drive; 2], ParamsError> {
        let drive = |key: &str, follower: &ServoParams, motor: &MotorParams| {
            follower.validate().map_err(|e| invalid(&format!("servo.kinematic.{key}"), e.to_string()))?;
            let motor = Motor::resolve(motor, &self.profiles)
                .map_err(|e| invalid(&format!("servo.motor.{key}"), e.to_string()))?;
            Ok(Drive { model: self.model, follower: *follower, motor })
        };
        Ok([
            drive("hip", &self.kinematic.hip, &self.motor.hip)?,
            drive("knee", &self.kinematic.knee, &self.motor.knee)?,
        ])
    }
}

/// Web compliance (passive folding on the recovery stroke).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Folding {
    /// Switch. Default true.
    pub enabled: bool,
    /// Scale of the quasi-steady force on a strip loaded on its back face, in (0, 1]. Default 0.3.
    pub factor: f64,
    /// Time constant (s) of each strip's fold state, which relaxes towards `factor` while the
    /// strip is loaded on its back face and towards 1 otherwise. Default 0.07; 0 folds and
    /// unfolds instantly.
    pub time_constant: f64,
}

/// Hydrodynamic model switches and coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hydro {
    /// Force coefficients versus angle of attack.
    pub coefficients: ForceCoefficients,
    /// Web folding.
    pub folding: Folding,
    /// Circulatory lag.
    pub wagner: WagnerParams,
    /// Added mass.
    pub added_mass: AddedMassParams,
}

/// The force/torque sensor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorParams {
    /// Sensor origin on the shank, measured from the knee (m). Default 0.04 (web root).
    pub position_on_shank: f64,
    /// Mass of the web and everything distal of the sensor (kg). Default 0.010.
    pub web_mass: f64,
    /// Displaced volume of the same (m³). Default 8e-6.
    pub web_volume: f64,
    /// Feel the web's inertia. Default true.
    pub inertia: bool,
    /// Feel the web's weight and buoyancy. Default true.
    pub buoyancy: bool,
    /// White measurement noise. Default true.
    pub noise: bool,
    /// Noise standard deviation of each force channel per sample (N). Default 0.02.
    pub force_noise_std: f64,
    /// Noise standard deviation of each torque channel per sample (N·m). Default 5e-4.
    pub torque_noise_std: f64,
    /// Random-walk bias drift. Default true.
    pub drift: bool,
    /// Force bias random walk (N/√s). Default 0.002.
    pub force_bias_walk: f64,
    /// Torque bias random walk (N·m/√s). Default 5e-5.
    pub torque_bias_walk: f64,
    /// Standard deviation of the force bias drawn at reset (N). Default 0.05.
    pub initial_force_bias_std: f64,
    /// Standard deviation of the torque bias drawn at reset (N·m). Default 0.001.
    pub initial_torque_bias_std: f64,
    /// Software tare in still water at reset. Default true.
    pub tare: bool,
    /// Samples averaged for the tare. Default 200.
    pub tare_samples: usize,
}

/// Every parameter of the towing-tank simulator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TowingTankParams {
    /// File format version ([`PARAMS_VERSION`]).
    pub version: u32,
    /// Water.
    pub water: Water,
    /// Carriage.
    pub carriage: Carriage,
    /// Geometry.
    pub limb: Limb,
    /// Joint limits (servo coordinates).
    pub limits: JointLimits,
    /// Rates.
    pub timing: Timing,
    /// Action scaling.
    pub action: ActionParams,
    /// Pose at reset (servo coordinates, rad).
    pub reset: JointPair,
    /// Observation.
    pub observation: ObservationParams,
    /// Reward.
    pub reward: RewardParams,
    /// Servos.
    pub servo: Servos,
    /// Knee four-bar.
    pub linkage: KneeLinkage,
    /// Hydrodynamics.
    pub hydro: Hydro,
    /// Force/torque sensor.
    pub sensor: SensorParams,
    /// Filtering.
    pub filter: FilterConfig,
    /// Flow disturbances: current, tow speed fluctuation, turbulence, wake. A file without the
    /// table has still water (every term off), so files written before it existed still load.
    #[serde(default)]
    pub flow: crate::flow::FlowParams,
}

/// The coefficients that physics and published sources pin down least, with the range a
/// calibration against rig logs may move them in, `(dotted key, min, max)`. Validation refuses
/// values outside these ranges (a key absent from the file, e.g. another coefficient model's,
/// is skipped). The reasons for each range are in `docs/decisions.md`.
pub const CALIBRATION_BOUNDS: [(&str, f64, f64); 15] = [
    // Broadside C_N = drag_mean + 1: 2.0–2.8 for the revolving-wing fit; the towed 3-D plate
    // (≈ 1.2) is the `flat_plate` model's range.
    ("hydro.coefficients.lift_amplitude", 0.6, 1.8),
    ("hydro.coefficients.drag_mean", 1.0, 1.8),
    ("hydro.coefficients.normal_max", 1.0, 2.6),
    ("hydro.coefficients.friction", 0.0, 0.1),
    ("hydro.folding.factor", 0.05, 1.0),
    ("hydro.folding.time_constant", 0.0, 0.3),
    ("hydro.added_mass.coefficient", 0.4, 1.0),
    ("servo.motor.hip.link_inertia", 0.0, 0.02),
    ("servo.motor.knee.link_inertia", 0.0, 0.02),
    ("servo.motor.hip.coulomb_friction", 0.0, 0.5),
    ("servo.motor.knee.coulomb_friction", 0.0, 0.5),
    ("servo.motor.hip.viscous_friction", 0.0, 1.0),
    ("servo.motor.knee.viscous_friction", 0.0, 1.0),
    ("servo.motor.hip.position_p_gain", 50.0, 5000.0),
    ("servo.motor.knee.position_p_gain", 50.0, 5000.0),
];

/// Parses a parameter set from TOML text and checks it with `validate` (each set has its own
/// rules); `origin` names the source in errors. Shared by every parameter file's
/// `from_toml_str`.
pub(crate) fn parse_toml<T: DeserializeOwned>(
    text: &str,
    origin: &str,
    validate: impl FnOnce(&T) -> Result<(), ParamsError>,
) -> Result<T, ParamsError> {
    let p: T = safeswim_core::toml_text::parse(text, origin).map_err(ParamsError::Parse)?;
    validate(&p)?;
    Ok(p)
}

/// Reads, parses and validates a parameter file, naming it in errors: the one loader behind
/// every parameter file's `load`.
pub(crate) fn load_toml<T: DeserializeOwned>(
    path: &Path,
    validate: impl FnOnce(&T) -> Result<(), ParamsError>,
) -> Result<T, ParamsError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ParamsError::Read { path: origin.clone(), source })?;
    parse_toml(&text, &origin, validate)
}

impl Default for TowingTankParams {
    fn default() -> Self {
        Self::from_toml_str(DEFAULT_TOML, "embedded default")
            .expect("the embedded parameter file is valid (checked by a test)")
    }
}

impl TowingTankParams {
    /// Parses and validates parameters from TOML text; `origin` names the source in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ParamsError> {
        parse_toml(text, origin, Self::validate)
    }

    /// Reads, parses and validates a parameter file.
    pub fn load(path: &Path) -> Result<Self, ParamsError> {
        load_toml(path, Self::validate)
    }

    /// The parameters as TOML (for run directories).
    pub fn to_toml_string(&self) -> String {
        toml::to_string_pretty(self).expect("parameters always serialise")
    }

    /// The same parameters with every random sensor effect off (noise, drift, the bias left at
    /// reset), so the readings can be compared with closed forms.
    pub fn without_sensor_noise(mut self) -> Self {
        self.sensor.noise = false;
        self.sensor.drift = false;
        self.sensor.initial_force_bias_std = 0.0;
        self.sensor.initial_torque_bias_std = 0.0;
        self
    }

    /// The numeric value at a dotted key (`hydro.folding.factor`), if the key names a number.
    pub fn value(&self, key: &str) -> Option<f64> {
        overrides::number(&toml::Value::try_from(self).ok()?, key)
    }

    /// Largest added moment of inertia of the web about the hip (straight limb) and the knee
    /// (kg·m²): `Σ m_a,i r_i²` over the strips, with the added-mass coefficient.
    pub fn web_added_inertia(&self) -> JointPair {
        let strips = crate::kinematics::WebStrips::new(&self.limb);
        let m = self.hydro.added_mass.coefficient
            * crate::hydro::added_mass::strip_added_mass(self.water.density, self.limb.web_width, strips.length);
        let sum = |offset: f64| strips.centres.iter().map(|s| m * (offset + s).powi(2)).sum::<f64>();
        JointPair::new(sum(self.limb.thigh_length), sum(0.0))
    }

    /// The measurement noise the Kalman filter assumes (force N, torque N·m per sample): the
    /// `[filter]` figures, or the sensor model's, kept positive so the gain stays defined when
    /// noise is switched off.
    pub fn filter_noise(&self) -> (f64, f64) {
        self.filter.noise_or((self.sensor.force_noise_std.max(1e-6), self.sensor.torque_noise_std.max(1e-8)))
    }

    /// Physics steps per control step.
    pub fn physics_per_control(&self) -> usize {
        (self.timing.physics_rate_hz / self.timing.control_rate_hz) as usize
    }

    /// Sensor samples per physics step.
    pub fn sensor_per_physics(&self) -> usize {
        (self.timing.sensor_rate_hz / self.timing.physics_rate_hz) as usize
    }

    /// Checks every value for its physical range and the rates for divisibility.
    pub fn validate(&self) -> Result<(), ParamsError> {
        if self.version != PARAMS_VERSION {
            return Err(ParamsError::Version { found: self.version, expected: PARAMS_VERSION });
        }
        let positive = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(key, format!("must be positive and finite, got {v}")))
            }
        };
        let non_negative = |key: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(invalid(key, format!("must be non-negative and finite, got {v}")))
            }
        };
        positive("water.density", self.water.density)?;
        non_negative("water.gravity", self.water.gravity)?;
        non_negative("carriage.speed", self.carriage.speed)?;
        positive("carriage.hip_depth", self.carriage.hip_depth)?;
        let l = &self.limb;
        positive("limb.thigh_length", l.thigh_length)?;
        positive("limb.shank_length", l.shank_length)?;
        positive("limb.web_length", l.web_length)?;
        positive("limb.web_width", l.web_width)?;
        if l.web_length > l.shank_length {
            return Err(invalid("limb.web_length", "the web cannot be longer than the shank"));
        }
        if l.thigh_length + l.shank_length >= self.carriage.hip_depth {
            return Err(invalid(
                "carriage.hip_depth",
                "must exceed thigh + shank so the limb stays submerged in every pose",
            ));
        }
        if !(1..=64).contains(&l.strips) {
            return Err(invalid("limb.strips", format!("must be in 1..=64, got {}", l.strips)));
        }
        for (key, iv) in [("limits.hip", self.limits.hip), ("limits.knee", self.limits.knee)] {
            if !iv.is_valid() {
                return Err(invalid(key, "needs finite bounds with min < max"));
            }
        }
        let t = &self.timing;
        if t.control_rate_hz == 0 || t.physics_rate_hz == 0 || t.sensor_rate_hz == 0 {
            return Err(invalid("timing", "rates must be positive"));
        }
        if !t.physics_rate_hz.is_multiple_of(t.control_rate_hz) {
            return Err(invalid("timing.physics_rate_hz", "must be a multiple of control_rate_hz"));
        }
        if !t.sensor_rate_hz.is_multiple_of(t.physics_rate_hz) {
            return Err(invalid("timing.sensor_rate_hz", "must be a multiple of physics_rate_hz"));
        }
        if t.episode_steps == 0 {
            return Err(invalid("timing.episode_steps", "must be at least 1"));
        }
        positive("action.max_step", self.action.max_step)?;
        if !self.limits.contains(self.reset) {
            return Err(invalid("reset", "the reset pose must lie inside the joint limits"));
        }
        positive("observation.phase_clock_hz", self.observation.phase_clock_hz)?;
        if !self.reward.thrust_gain.is_finite() {
            return Err(invalid("reward.thrust_gain", "must be finite"));
        }
        let drives = self.servo.drives()?;
        if self.servo.model == ServoModel::Motor {
            // The water's load reaches the servos one physics step late; that explicit coupling
            // is stable only while the joint's own inertia exceeds the water it accelerates.
            let added = self.web_added_inertia();
            for (key, drive, water) in
                [("servo.motor.hip", &drives[0], added.hip), ("servo.motor.knee", &drives[1], added.knee)]
            {
                if drive.motor.inertia() <= water {
                    return Err(invalid(
                        key,
                        format!(
                            "armature + link_inertia = {} kg·m² must exceed the web's added moment of inertia about the joint ({water:.4} kg·m²)",
                            drive.motor.inertia()
                        ),
                    ));
                }
            }
        }
        self.linkage.validate().map_err(|e| invalid("linkage", e.to_string()))?;
        self.hydro.coefficients.validate().map_err(|e| invalid("hydro.coefficients", e.to_string()))?;
        let f = self.hydro.folding.factor;
        if !(f > 0.0 && f <= 1.0) {
            return Err(invalid("hydro.folding.factor", format!("must be in (0, 1], got {f}")));
        }
        non_negative("hydro.folding.time_constant", self.hydro.folding.time_constant)?;
        // One serialisation for every key: validation runs on each environment built.
        let doc = toml::Value::try_from(self).map_err(|e| invalid("parameters", e.to_string()))?;
        for (key, lo, hi) in CALIBRATION_BOUNDS {
            let Some(v) = overrides::number(&doc, key) else { continue };
            if !(lo..=hi).contains(&v) {
                return Err(invalid(
                    key,
                    format!("{v} is outside its plausible range [{lo}, {hi}] (see CALIBRATION_BOUNDS)"),
                ));
            }
        }
        self.hydro.wagner.validate().map_err(|e| invalid("hydro.wagner", e.to_string()))?;
        self.hydro.added_mass.validate().map_err(|e| invalid("hydro.added_mass", e.to_string()))?;
        let s = &self.sensor;
        let web_root = l.shank_length - l.web_length;
        if !(s.position_on_shank.is_finite() && (0.0..=web_root + 1e-12).contains(&s.position_on_shank)) {
            return Err(invalid(
                "sensor.position_on_shank",
                format!("must lie on the shank between the knee and the web root ({web_root} m)"),
            ));
        }
        non_negative("sensor.web_mass", s.web_mass)?;
        non_negative("sensor.web_volume", s.web_volume)?;
        non_negative("sensor.force_noise_std", s.force_noise_std)?;
        non_negative("sensor.torque_noise_std", s.torque_noise_std)?;
        non_negative("sensor.force_bias_walk", s.force_bias_walk)?;
        non_negative("sensor.torque_bias_walk", s.torque_bias_walk)?;
        non_negative("sensor.initial_force_bias_std", s.initial_force_bias_std)?;
        non_negative("sensor.initial_torque_bias_std", s.initial_torque_bias_std)?;
        if s.tare && s.tare_samples == 0 {
            return Err(invalid("sensor.tare_samples", "must be at least 1 when tare is on"));
        }
        self.filter
            .validate(self.timing.sensor_rate_hz as f64)
            .map_err(|e| invalid(&format!("filter.{}", e.key), e.reason))?;
        self.flow.validate(self.carriage.speed).map_err(|e| invalid(&format!("flow.{}", e.key), e.reason))?;
        Ok(())
    }
}
