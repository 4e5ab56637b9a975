//! The rig configuration file (TOML): ports, servo IDs and directions, zero offsets, joint
//! limits, the sensor's address and calibration, the carriage, the loop and the safety limits.
//! See `crates/rig/examples/rig.toml` for a commented example.

use crate::carriage::Hook;
use crate::dxl::JointMap;
use crate::rdt::Calibration;
pub use safeswim_core::chain::FilterConfig;
use safeswim_core::{JointLimits, JointPair};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Why a rig configuration cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("reading rig config {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The TOML did not parse into a rig configuration (the error names the file, line and key).
    #[error("malformed rig config {0}")]
    Parse(safeswim_core::toml_text::TomlError),
    /// A value is out of range.
    #[error("rig config: {key}: {reason}")]
    Invalid {
        /// The key.
        key: String,
        /// What is wrong.
        reason: String,
    },
}

pub(crate) fn invalid(key: &str, reason: impl Into<String>) -> ConfigError {
    ConfigError::Invalid { key: key.into(), reason: reason.into() }
}

/// A rig file's TOML type: parsed, then validated.
pub(crate) trait RigFile: serde::de::DeserializeOwned + Serialize {
    /// Checks ranges and consistency.
    fn check(&self) -> Result<(), ConfigError>;

    /// Parses and validates TOML text.
    fn parse(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let c: Self = safeswim_core::toml_text::parse(text, origin).map_err(ConfigError::Parse)?;
        c.check()?;
        Ok(c)
    }

    /// Reads, parses and validates a file.
    fn read(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| ConfigError::Read { path: path.display().to_string(), source })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// The file as TOML.
    fn write(&self) -> String {
        toml::to_string_pretty(self).expect("a rig file always serialises")
    }
}

/// Checks one servo's mapping under `key`: its ID, its direction, and that both bounds of its
/// joint's limits land inside the X series' one-turn position range, 0..=4095 ticks.
pub(crate) fn check_joint_map(key: &str, map: JointMap, limits: safeswim_core::Interval) -> Result<(), ConfigError> {
    if map.id > 252 {
        return Err(invalid(key, format!("ID {} is not in 0..=252", map.id)));
    }
    if map.direction != 1 && map.direction != -1 {
        return Err(invalid(key, "direction must be 1 or -1"));
    }
    for a in [limits.min, limits.max] {
        let t = map.to_ticks(a);
        if !(0..=4095).contains(&t) {
            return Err(invalid(
                key,
                format!(
                    "limit {a} rad maps to {t} ticks, outside the servo's 0..=4095: adjust zero_offset or the limit"
                ),
            ));
        }
    }
    Ok(())
}

/// Checks a bus's baud rate under `key`: one the X series' Baud Rate (8) register can select
/// (9 600 … 4 500 000 bps); a servo at any other rate never hears the host.
pub(crate) fn check_baud(key: &str, baud: u32) -> Result<(), ConfigError> {
    if crate::dxl::control_table::baud_register_value(baud).is_some() {
        return Ok(());
    }
    let allowed: Vec<String> = crate::dxl::control_table::BAUD_RATES.iter().map(u32::to_string).collect();
    Err(invalid(key, format!("{baud} is not a Dynamixel X-series baud rate; use one of {}", allowed.join(", "))))
}

/// `[bus]`: the Dynamixel bus.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BusConfig {
    /// Serial device, e.g. `/dev/ttyUSB0` (U2D2) or the emulator's pseudo-terminal.
    pub port: String,
    /// Baud rate (default 1 000 000; the X-series factory default is 57 600): one of the X
    /// series' 9 600, 57 600, 115 200, 1 000 000, 2 000 000, 3 000 000, 4 000 000, 4 500 000.
    #[serde(default = "default_baud")]
    pub baud: u32,
    /// Time to wait for one status packet (ms, default 20).
    #[serde(default = "default_bus_timeout")]
    pub timeout_ms: u64,
    /// Retries of a failed transaction (default 2).
    #[serde(default = "default_retries")]
    pub retries: u32,
    /// The servos' own bus watchdog while an episode runs (ms, rounded up to 20 ms units;
    /// default 200, 0 = off): with no packet for this long the servos stop by themselves.
    #[serde(default = "default_watchdog")]
    pub watchdog_ms: u64,
    /// Read Present Current (register 126) with the positions (default true), from which each
    /// step's motor effort is computed. Set false for servos without a current sensor (the
    /// XL430 has Present Load there instead); steps then carry no effort.
    #[serde(default = "yes")]
    pub read_current: bool,
    /// The motors' rating, which turns current into torque and power (both servos alike).
    #[serde(default)]
    pub motor: MotorRating,
    /// The hip servo.
    pub hip: JointMap,
    /// The knee servo.
    pub knee: JointMap,
}

/// `[bus.motor]`: a servo's datasheet figures at the supply voltage it runs on. Defaults: the
/// XM430-W350 at 12 V (ROBOTIS e-Manual: 4.1 N·m and 2.3 A at stall), the simulator's figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorRating {
    /// Stall torque at the output (N·m).
    #[serde(default = "default_stall_torque")]
    pub stall_torque_nm: f64,
    /// Stall current (A).
    #[serde(default = "default_stall_current")]
    pub stall_current_a: f64,
    /// Supply voltage the two figures are given at (V).
    #[serde(default = "default_supply_voltage")]
    pub supply_voltage: f64,
}

impl Default for MotorRating {
    fn default() -> Self {
        MotorRating {
            stall_torque_nm: default_stall_torque(),
            stall_current_a: default_stall_current(),
            supply_voltage: default_supply_voltage(),
        }
    }
}

impl MotorRating {
    /// Torque per ampere at the output, stall torque over stall current (N·m/A).
    pub fn torque_constant(&self) -> f64 {
        self.stall_torque_nm / self.stall_current_a
    }

    /// Winding resistance, supply voltage over stall current (Ω): at stall the whole supply
    /// drops across the winding.
    pub fn resistance(&self) -> f64 {
        self.supply_voltage / self.stall_current_a
    }

    /// Checks every figure is positive and finite, naming the key under `bus.motor`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (key, v) in [
            ("bus.motor.stall_torque_nm", self.stall_torque_nm),
            ("bus.motor.stall_current_a", self.stall_current_a),
            ("bus.motor.supply_voltage", self.supply_voltage),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(key, format!("must be positive and finite, got {v}")));
            }
        }
        Ok(())
    }
}

/// Where the sensor frame sits relative to the carriage frame (x forward, z up).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mount {
    /// Fixed to the carriage, rotated by `mount_angle_deg` about y.
    #[default]
    Carriage,
    /// On the shank: rotated by the measured shank angle `hip + π − knee` (direct-drive knee).
    Shank,
}

/// `[sensor]`: the force/torque sensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// `host:port` of the RDT server (Net F/T: port 49152).
    pub address: String,
    /// Counts per N and per N·m; when omitted they are read from the sensor's
    /// `http://host:http_port/netftapi2.xml`.
    pub calibration: Option<Calibration>,
    /// Port of the sensor's web server (default 80).
    #[serde(default = "default_http_port")]
    pub http_port: u16,
    /// Native streaming rate (Hz, default 1000); must be a whole multiple of the control rate.
    #[serde(default = "default_sensor_rate")]
    pub rate_hz: f64,
    /// Reorder window (records, default 8).
    #[serde(default = "default_window")]
    pub reorder_window: usize,
    /// |counts| at or above which a channel counts as saturated (default 2³¹ − 1 000).
    #[serde(default = "default_saturation")]
    pub saturation_counts: i32,
    /// Longest the stream may fall silent before the sensor watchdog fires (ms, default 200).
    #[serde(default = "default_sensor_timeout")]
    pub timeout_ms: u64,
    /// Sensor frame relative to the carriage.
    #[serde(default)]
    pub mount: Mount,
    /// Fixed rotation about y (deg) for `mount = "carriage"`.
    #[serde(default)]
    pub mount_angle_deg: f64,
    /// Samples discarded after the bias before the episode starts (default 50).
    #[serde(default = "default_settle_samples")]
    pub settle_samples: usize,
}

impl SensorConfig {
    /// Sine and cosine of the angle from the carriage x axis to the sensor's x axis (about y)
    /// at the joint angles `joints`: the shank angle `hip + π − knee` for a shank mount, the
    /// fixed `mount_angle_deg` for a carriage mount.
    pub fn mount_rotation(&self, joints: JointPair) -> (f64, f64) {
        match self.mount {
            Mount::Carriage => self.mount_angle_deg.to_radians().sin_cos(),
            Mount::Shank => (joints.hip + std::f64::consts::PI - joints.knee).sin_cos(),
        }
    }
}

/// The filter's measurement noise when `[filter]` does not give it: the per-sample noise of a
/// Nano17/Mini40-class sensor (N, N·m), the simulator's default sensor model.
pub const DEFAULT_FILTER_NOISE: (f64, f64) = (0.02, 0.0005);

/// `[carriage]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CarriageConfig {
    /// Tow speed (m/s, default 0.15).
    #[serde(default = "default_speed")]
    pub tow_speed: f64,
    /// Usable run length of the tank (m).
    pub tank_length: f64,
    /// Time to reach tow speed after the start hook (s, default 0).
    #[serde(default)]
    pub spin_up_s: f64,
    /// Start hook.
    #[serde(default)]
    pub start: Hook,
    /// Stop hook.
    #[serde(default)]
    pub stop: Hook,
    /// Return-to-start hook.
    #[serde(default, rename = "return")]
    pub return_to_start: Hook,
}

/// `[control]`: the loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlConfig {
    /// Control rate (Hz, default 20).
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
    /// Steps per episode (default 360); cut to what the tank allows.
    #[serde(default = "default_steps")]
    pub episode_steps: usize,
    /// Largest change of a joint set-point per step (deg, default 20).
    #[serde(default = "default_max_step")]
    pub max_step_deg: f64,
    /// Default start pose (rad); training overrides it with the demonstrations' start.
    #[serde(default = "default_reset")]
    pub reset: JointPair,
    /// Largest joint speed while moving to the reset pose (rad/s, default 1).
    #[serde(default = "one_f")]
    pub reset_speed: f64,
    /// Stillness wait at the reset pose before the bias (s, default 0.5).
    #[serde(default = "half")]
    pub settle_s: f64,
    /// Phase-clock frequency (Hz, default 0.5); training sets the demonstrations' frequency.
    #[serde(default = "half")]
    pub phase_clock_hz: f64,
    /// Reward gain k_r in r = k_r · Fx (default 1).
    #[serde(default = "one_f")]
    pub thrust_gain: f64,
}

impl Default for ControlConfig {
    fn default() -> Self {
        ControlConfig {
            rate_hz: 20.0,
            episode_steps: 360,
            max_step_deg: 20.0,
            reset: default_reset(),
            reset_speed: 1.0,
            settle_s: 0.5,
            phase_clock_hz: 0.5,
            thrust_gain: 1.0,
        }
    }
}

/// `[safety]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyConfig {
    /// How long the limb is held at its last command before torque goes off in a safe stop (s,
    /// default 0.5).
    #[serde(default = "half")]
    pub hold_s: f64,
    /// Turn torque off at the end of a safe stop (default true). Off leaves the limb holding.
    #[serde(default = "yes")]
    pub torque_off: bool,
    /// How long the servo bus may keep failing before a safe stop (ms, default 150); the last
    /// command is held meanwhile.
    #[serde(default = "default_bus_grace")]
    pub bus_timeout_ms: u64,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        SafetyConfig { hold_s: 0.5, torque_off: true, bus_timeout_ms: 150 }
    }
}

/// The whole rig file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigConfig {
    /// Joint limits (rad) the supervisor enforces.
    pub limits: JointLimits,
    /// Servo bus.
    pub bus: BusConfig,
    /// Force/torque sensor.
    pub sensor: SensorConfig,
    /// Filtering and decimation.
    #[serde(default)]
    pub filter: FilterConfig,
    /// Carriage.
    pub carriage: CarriageConfig,
    /// Control loop.
    #[serde(default)]
    pub control: ControlConfig,
    /// Safety limits.
    #[serde(default)]
    pub safety: SafetyConfig,
}

pub(crate) fn default_baud() -> u32 {
    1_000_000
}
pub(crate) fn default_bus_timeout() -> u64 {
    20
}
pub(crate) fn default_retries() -> u32 {
    2
}
pub(crate) fn default_watchdog() -> u64 {
    200
}
fn default_stall_torque() -> f64 {
    4.1
}
fn default_stall_current() -> f64 {
    2.3
}
fn default_supply_voltage() -> f64 {
    12.0
}
fn default_http_port() -> u16 {
    80
}
fn default_sensor_rate() -> f64 {
    1000.0
}
fn default_window() -> usize {
    8
}
fn default_saturation() -> i32 {
    i32::MAX - 1000
}
fn default_sensor_timeout() -> u64 {
    200
}
fn default_settle_samples() -> usize {
    50
}
fn default_speed() -> f64 {
    0.15
}
pub(crate) fn default_rate() -> f64 {
    20.0
}
fn default_steps() -> usize {
    360
}
pub(crate) fn default_max_step() -> f64 {
    20.0
}
fn default_reset() -> JointPair {
    JointPair::new(std::f64::consts::FRAC_PI_2, std::f64::consts::PI)
}
pub(crate) fn one_f() -> f64 {
    1.0
}
fn half() -> f64 {
    0.5
}
pub(crate) fn yes() -> bool {
    true
}
fn default_bus_grace() -> u64 {
    150
}

impl RigFile for RigConfig {
    fn check(&self) -> Result<(), ConfigError> {
        self.validate()
    }
}

impl RigConfig {
    /// Parses and validates TOML text.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        Self::parse(text, origin)
    }

    /// Reads, parses and validates a file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        Self::read(path)
    }

    /// The configuration as TOML.
    pub fn to_toml_string(&self) -> String {
        self.write()
    }

    /// Largest set-point change per step (rad).
    pub fn max_step(&self) -> f64 {
        self.control.max_step_deg.to_radians()
    }

    /// Sensor samples per control period.
    pub fn decimation_factor(&self) -> usize {
        (self.sensor.rate_hz / self.control.rate_hz).round() as usize
    }

    /// Steps per episode after the tank bound.
    pub fn episode_steps(&self) -> usize {
        let c = &self.carriage;
        let bound = crate::carriage::steps_in_tank(c.tank_length, c.tow_speed, c.spin_up_s, self.control.rate_hz);
        self.control.episode_steps.min(bound)
    }

    /// Checks ranges and consistency.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (key, iv) in [("limits.hip", self.limits.hip), ("limits.knee", self.limits.knee)] {
            if !iv.is_valid() {
                return Err(invalid(key, "needs finite bounds with min < max"));
            }
        }
        let b = &self.bus;
        if b.hip.id == b.knee.id {
            return Err(invalid("bus", "hip and knee need different IDs"));
        }
        for (key, j, lim) in [("bus.hip", b.hip, self.limits.hip), ("bus.knee", b.knee, self.limits.knee)] {
            check_joint_map(key, j, lim)?;
        }
        check_baud("bus.baud", b.baud)?;
        if b.timeout_ms == 0 {
            return Err(invalid("bus.timeout_ms", "must be at least 1"));
        }
        b.motor.validate()?;
        let s = &self.sensor;
        if let Some(c) = &s.calibration {
            c.validate().map_err(|e| invalid("sensor.calibration", e.to_string()))?;
        }
        safeswim_core::decimate::factor_for(s.rate_hz, self.control.rate_hz)
            .map_err(|e| invalid("sensor.rate_hz", e.to_string()))?;
        if s.saturation_counts <= 0 {
            return Err(invalid("sensor.saturation_counts", "must be positive"));
        }
        if !s.mount_angle_deg.is_finite() {
            return Err(invalid("sensor.mount_angle_deg", "must be finite"));
        }
        self.filter.validate(s.rate_hz).map_err(|e| invalid(&format!("filter.{}", e.key), e.reason))?;
        let c = &self.carriage;
        if !(c.tow_speed.is_finite() && c.tow_speed >= 0.0) {
            return Err(invalid("carriage.tow_speed", "must be non-negative"));
        }
        if !(c.tank_length.is_finite() && c.tank_length > 0.0) {
            return Err(invalid("carriage.tank_length", "must be positive"));
        }
        if !(c.spin_up_s.is_finite() && c.spin_up_s >= 0.0) {
            return Err(invalid("carriage.spin_up_s", "must be non-negative"));
        }
        let k = &self.control;
        if !(k.rate_hz.is_finite() && k.rate_hz > 0.0) {
            return Err(invalid("control.rate_hz", "must be positive"));
        }
        if !(k.max_step_deg.is_finite() && k.max_step_deg > 0.0) {
            return Err(invalid("control.max_step_deg", "must be positive"));
        }
        if !self.limits.contains(k.reset) {
            return Err(invalid("control.reset", "the reset pose must lie inside the joint limits"));
        }
        for (key, v) in [
            ("control.reset_speed", k.reset_speed),
            ("control.phase_clock_hz", k.phase_clock_hz),
            ("control.settle_s", k.settle_s + 1.0),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(key, "must be positive"));
            }
        }
        if self.episode_steps() == 0 {
            return Err(invalid("carriage.tank_length", "the tank is too short for a single control step"));
        }
        if !(self.safety.hold_s.is_finite() && self.safety.hold_s >= 0.0) {
            return Err(invalid("safety.hold_s", "must be non-negative"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = include_str!("../examples/rig.toml");

    #[test]
    fn the_example_file_is_valid() {
        let c = RigConfig::from_toml_str(EXAMPLE, "example").unwrap();
        assert_eq!(c.decimation_factor(), 50);
        assert_eq!(c.bus.hip.id, 1);
        let back = RigConfig::from_toml_str(&c.to_toml_string(), "round trip").unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn limits_outside_one_turn_are_refused() {
        let mut c = RigConfig::from_toml_str(EXAMPLE, "example").unwrap();
        c.bus.hip.zero_offset = 3900;
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("bus.hip") && e.contains("zero_offset"), "{e}");
    }

    #[test]
    fn the_motor_rating_defaults_to_the_xm430_at_12_v_and_bad_figures_are_named() {
        let c = RigConfig::from_toml_str(EXAMPLE, "example").unwrap();
        assert!(c.bus.read_current);
        let m = MotorRating::default();
        assert_eq!((m.stall_torque_nm, m.stall_current_a, m.supply_voltage), (4.1, 2.3, 12.0));
        assert_eq!(c.bus.motor, m);
        // 4.1 N·m / 2.3 A and 12 V / 2.3 A, by hand.
        assert!((m.torque_constant() - 1.782_608_695_652_174).abs() < 1e-12);
        assert!((m.resistance() - 5.217_391_304_347_826).abs() < 1e-12);
        // Without the keys: reading current, with the default rating.
        let bare: String = EXAMPLE
            .lines()
            .filter(|l| !(l.starts_with("read_current") || l.starts_with("stall_") || l.starts_with("supply_voltage")))
            .map(|l| format!("{l}\n"))
            .collect();
        let c = RigConfig::from_toml_str(&bare, "no current keys").unwrap();
        assert!(c.bus.read_current);
        assert_eq!(c.bus.motor, m);
        for (line, bad) in [
            ("stall_torque_nm = 4.1", "stall_torque_nm = 0.0"),
            ("stall_current_a = 2.3", "stall_current_a = -2.3"),
            ("supply_voltage = 12.0", "supply_voltage = nan"),
            ("supply_voltage = 12.0", "supply_voltage = inf"),
        ] {
            assert!(EXAMPLE.contains(line), "{line}");
            let e = RigConfig::from_toml_str(&EXAMPLE.replace(line, bad), "bad motor").unwrap_err().to_string();
            let key = bad.split(' ').next().unwrap();
            assert!(e.contains(&format!("bus.motor.{key}")), "{e}");
        }
        let typo = EXAMPLE.replace("stall_torque_nm = 4.1", "stall_torque = 4.1");
        assert!(RigConfig::from_toml_str(&typo, "unknown key").is_err());
    }

    #[test]
    fn the_tank_length_cuts_long_episodes() {
        let mut c = RigConfig::from_toml_str(EXAMPLE, "example").unwrap();
        c.carriage.tank_length = 3.0; // 20 s at 0.15 m/s
        c.carriage.spin_up_s = 0.0;
        c.control.episode_steps = 1000;
        assert_eq!(c.episode_steps(), 400);
    }
}
