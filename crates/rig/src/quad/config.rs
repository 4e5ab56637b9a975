//! The quadruped's rig file (TOML): its buses, which servo moves which limb's hip and knee, the
//! joint limits, the control rate, the start ramp, the trial's hooks, the tracker and the same
//! `[safety]` table as the limb rig. See `crates/rig/examples/quadruped.toml`.

use crate::carriage::Hook;
use crate::config::{
    check_joint_map, default_baud, default_bus_timeout, default_max_step, default_rate, default_retries,
    default_watchdog, invalid, one_f as one, yes, ConfigError, RigFile, SafetyConfig,
};
use crate::dxl::JointMap;
use safeswim_core::{JointLimits, JointPair};
use serde::{Deserialize, Serialize};
use std::net::SocketAddr;
use std::path::Path;

/// The limbs' names, in the order of every array of four in this crate: front left, front
/// right, rear left, rear right.
pub const LIMB_NAMES: [&str; 4] = ["P1", "P2", "P3", "P4"];

/// One `[[bus]]`: a serial port with some of the servos.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuadBusConfig {
    /// Name the limbs refer to (default `"main"`).
    #[serde(default = "main")]
    pub name: String,
    /// Serial device (`/dev/ttyUSB0`, `COM3`, the emulator's pseudo-terminal).
    pub port: String,
    /// Baud rate (default 1 000 000).
    #[serde(default = "default_baud")]
    pub baud: u32,
    /// Time to wait for one status packet (ms, default 20).
    #[serde(default = "default_bus_timeout")]
    pub timeout_ms: u64,
    /// Retries of a failed transaction (default 2).
    #[serde(default = "default_retries")]
    pub retries: u32,
    /// The servos' own bus watchdog while a trial plays (ms, 20 ms units; default 200, 0 = off).
    #[serde(default = "default_watchdog")]
    pub watchdog_ms: u64,
    /// Read Present Current (register 126) with the positions (default true). Set false for
    /// servos without a current sensor (the XL430 has Present Load there instead).
    #[serde(default = "yes")]
    pub read_current: bool,
}

/// `[limbs.P1]` … `[limbs.P4]`: one limb's two servos.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimbServos {
    /// The bus the limb's servos are on (may be omitted when there is only one).
    #[serde(default)]
    pub bus: Option<String>,
    /// The hip servo.
    pub hip: JointMap,
    /// The knee servo.
    pub knee: JointMap,
    /// This limb's joint limits (rad), when they differ from `[limits]`.
    #[serde(default)]
    pub limits: Option<JointLimits>,
}

/// `[limbs]`: all four must be present.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limbs {
    /// Front left.
    #[serde(rename = "P1", default, skip_serializing_if = "Option::is_none")]
    pub p1: Option<LimbServos>,
    /// Front right.
    #[serde(rename = "P2", default, skip_serializing_if = "Option::is_none")]
    pub p2: Option<LimbServos>,
    /// Rear left.
    #[serde(rename = "P3", default, skip_serializing_if = "Option::is_none")]
    pub p3: Option<LimbServos>,
    /// Rear right.
    #[serde(rename = "P4", default, skip_serializing_if = "Option::is_none")]
    pub p4: Option<LimbServos>,
}

impl Limbs {
    /// The four limbs in order, `None` where one is missing.
    pub fn each(&self) -> [Option<&LimbServos>; 4] {
        [self.p1.as_ref(), self.p2.as_ref(), self.p3.as_ref(), self.p4.as_ref()]
    }
}

/// `[control]`: the loop and the move to the start pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuadControlConfig {
    /// Control rate (Hz, default 20): one Sync Write and one Sync Read per period.
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
    /// Largest change of any joint's goal per period (deg, default 20).
    #[serde(default = "default_max_step")]
    pub max_step_deg: f64,
    /// Largest joint speed while ramping to the primitive's start pose (rad/s, default 1).
    #[serde(default = "one")]
    pub start_speed: f64,
    /// How close every joint must come to the start pose before the hold (rad, default 0.05).
    #[serde(default = "default_tolerance")]
    pub start_tolerance: f64,
    /// Time held at the start pose before the release (s, default 1).
    #[serde(default = "one")]
    pub hold_s: f64,
}

impl Default for QuadControlConfig {
    fn default() -> Self {
        QuadControlConfig { rate_hz: 20.0, max_step_deg: 20.0, start_speed: 1.0, start_tolerance: 0.05, hold_s: 1.0 }
    }
}

/// What the robot does when a trial has played to its end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Finish {
    /// Hold the last pose with torque on until the next trial (or the end of the session).
    Hold,
    /// Hold the last pose for `safety.hold_s`, then turn torque off.
    #[default]
    TorqueOff,
    /// Move to `trial.park` at the start speed, then turn torque off.
    Park,
}

/// Where a trial's travelled distance comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DistanceSource {
    /// The tracker feed: x at the end minus x at the release.
    Tracker,
    /// The operator types it in after the trial.
    Operator,
    /// Not measured.
    None,
}

/// `[trial]`: what happens around the playback.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrialConfig {
    /// Lets the robot go once it holds the start pose: a prompt (Enter), a command, or none.
    #[serde(default = "default_release")]
    pub release: Hook,
    /// Brings the robot back once a trial has ended (or stopped).
    #[serde(default = "default_catch")]
    pub catch: Hook,
    /// What the servos do after a trial.
    #[serde(default)]
    pub finish: Finish,
    /// The pose `finish = "park"` moves to (the same for every limb, rad).
    #[serde(default)]
    pub park: Option<JointPair>,
    /// Where the distance comes from; default: the tracker when `[tracker]` is given, else the
    /// operator.
    #[serde(default)]
    pub distance: Option<DistanceSource>,
}

impl Default for TrialConfig {
    fn default() -> Self {
        TrialConfig {
            release: default_release(),
            catch: default_catch(),
            finish: Finish::default(),
            park: None,
            distance: None,
        }
    }
}

/// `[tracker]`: the pose feed (see [`crate::quad::tracker`] for the line format).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackerConfig {
    /// UDP address to listen on, e.g. `0.0.0.0:5600` for a tracker on the LAN.
    pub listen: String,
    /// Longest the feed may fall silent during a trial before it is stopped (ms, default 500).
    #[serde(default = "default_tracker_timeout")]
    pub timeout_ms: u64,
}

/// The whole quadruped rig file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuadRigConfig {
    /// The serial buses (one, or several ports).
    pub bus: Vec<QuadBusConfig>,
    /// Joint limits (rad) of every limb without its own.
    pub limits: JointLimits,
    /// The four limbs' servos.
    pub limbs: Limbs,
    /// The loop.
    #[serde(default)]
    pub control: QuadControlConfig,
    /// Around each trial.
    #[serde(default)]
    pub trial: TrialConfig,
    /// The pose feed, if there is one.
    #[serde(default)]
    pub tracker: Option<TrackerConfig>,
    /// Safe stops: as in the limb rig's file.
    #[serde(default)]
    pub safety: SafetyConfig,
}

fn main() -> String {
    "main".into()
}
fn default_tolerance() -> f64 {
    0.05
}
fn default_tracker_timeout() -> u64 {
    500
}
fn default_release() -> Hook {
    Hook::Prompt("the robot holds its start pose: let it go".into())
}
fn default_catch() -> Hook {
    Hook::Prompt("catch the robot and bring it back to the start".into())
}

/// One servo of the robot, resolved: which bus, which limb and joint, its map and limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoSlot {
    /// Index into `bus`.
    pub bus: usize,
    /// Limb 0..4 (P1..P4).
    pub limb: usize,
    /// 0 hip, 1 knee.
    pub joint: usize,
    /// The servo's mapping.
    pub map: JointMap,
}

impl RigFile for QuadRigConfig {
    fn check(&self) -> Result<(), ConfigError> {
        self.validate()
    }
}

impl QuadRigConfig {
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

    /// The four limbs; call on a validated configuration.
    pub fn limb(&self, i: usize) -> &LimbServos {
        self.limbs.each()[i].expect("a validated configuration has all four limbs")
    }

    /// The joint limits of limb `i` (0..4).
    pub fn limb_limits(&self, i: usize) -> JointLimits {
        self.limb(i).limits.unwrap_or(self.limits)
    }

    /// Largest goal change per period (rad).
    pub fn max_step(&self) -> f64 {
        self.control.max_step_deg.to_radians()
    }

    /// Where the distance comes from.
    pub fn distance_source(&self) -> DistanceSource {
        self.trial.distance.unwrap_or(if self.tracker.is_some() {
            DistanceSource::Tracker
        } else {
            DistanceSource::Operator
        })
    }

    /// The eight servos in bus order: for each bus, its servos in limb order, hip before knee.
    pub fn slots(&self) -> Vec<ServoSlot> {
        let mut out = Vec::with_capacity(8);
        for b in 0..self.bus.len() {
            for (limb, l) in self.limbs.each().iter().enumerate() {
                let Some(l) = l else { continue };
                if self.bus_index(l) == Some(b) {
                    out.push(ServoSlot { bus: b, limb, joint: 0, map: l.hip });
                    out.push(ServoSlot { bus: b, limb, joint: 1, map: l.knee });
                }
            }
        }
        out
    }

    fn bus_index(&self, l: &LimbServos) -> Option<usize> {
        match &l.bus {
            None if self.bus.len() == 1 => Some(0),
            None => None,
            Some(name) => self.bus.iter().position(|b| &b.name == name),
        }
    }

    /// Checks ranges and consistency: every limb present, IDs distinct on each bus, each limit
    /// inside the servo's one-turn position range, rates and speeds positive.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.bus.is_empty() {
            return Err(invalid("bus", "needs at least one [[bus]]"));
        }
        for (i, b) in self.bus.iter().enumerate() {
            if self.bus[..i].iter().any(|o| o.name == b.name) {
                return Err(invalid("bus", format!("two buses are named {:?}", b.name)));
            }
            if b.timeout_ms == 0 {
                return Err(invalid(&format!("bus.{}.timeout_ms", b.name), "must be at least 1"));
            }
            crate::config::check_baud(&format!("bus.{}.baud", b.name), b.baud)?;
        }
        if !(self.limits.hip.is_valid() && self.limits.knee.is_valid()) {
            return Err(invalid("limits", "needs finite bounds with min < max"));
        }
        for (i, name) in LIMB_NAMES.iter().enumerate() {
            let Some(l) = self.limbs.each()[i] else {
                return Err(invalid(
                    &format!("limbs.{name}"),
                    "is missing: the quadruped needs the hip and knee servos of all four limbs P1..P4",
                ));
            };
            self.bus_index(l).ok_or_else(|| match &l.bus {
                Some(n) => invalid(&format!("limbs.{name}.bus"), format!("no [[bus]] is named {n:?}")),
                None => invalid(&format!("limbs.{name}.bus"), "with several buses every limb must name its bus"),
            })?;
            let limits = l.limits.unwrap_or(self.limits);
            for (joint, map, iv) in [("hip", l.hip, limits.hip), ("knee", l.knee, limits.knee)] {
                let key = format!("limbs.{name}.{joint}");
                if !iv.is_valid() {
                    return Err(invalid(&format!("limbs.{name}.limits.{joint}"), "needs finite bounds with min < max"));
                }
                check_joint_map(&key, map, iv)?;
            }
        }
        // The same ID twice on one bus would make two servos answer one packet.
        let slots = self.slots();
        for (n, a) in slots.iter().enumerate() {
            if let Some(b) = slots[..n].iter().find(|b| b.bus == a.bus && b.map.id == a.map.id) {
                let name = |s: &ServoSlot| format!("limbs.{}.{}", LIMB_NAMES[s.limb], ["hip", "knee"][s.joint]);
                return Err(invalid(
                    &name(a),
                    format!(
                        "ID {} is also {}'s on bus {:?}: IDs must not repeat on a bus",
                        a.map.id,
                        name(b),
                        self.bus[a.bus].name
                    ),
                ));
            }
        }
        let k = &self.control;
        for (key, v) in [
            ("control.rate_hz", k.rate_hz),
            ("control.max_step_deg", k.max_step_deg),
            ("control.start_speed", k.start_speed),
            ("control.start_tolerance", k.start_tolerance),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(key, format!("must be positive, got {v}")));
            }
        }
        if !(k.hold_s.is_finite() && k.hold_s >= 0.0) {
            return Err(invalid("control.hold_s", "must be non-negative"));
        }
        if self.trial.finish == Finish::Park {
            let Some(p) = self.trial.park else {
                return Err(invalid("trial.park", "finish = \"park\" needs a park pose"));
            };
            for (i, name) in LIMB_NAMES.iter().enumerate() {
                if !(p.is_finite() && self.limb_limits(i).contains(p)) {
                    return Err(invalid("trial.park", format!("the park pose is outside limb {name}'s joint limits")));
                }
            }
        }
        if let Some(t) = &self.tracker {
            t.listen
                .parse::<SocketAddr>()
                .map_err(|e| invalid("tracker.listen", format!("{:?} is not an address (host:port): {e}", t.listen)))?;
            if t.timeout_ms == 0 {
                return Err(invalid("tracker.timeout_ms", "must be at least 1"));
            }
        } else if self.trial.distance == Some(DistanceSource::Tracker) {
            return Err(invalid("trial.distance", "\"tracker\" needs a [tracker] table"));
        }
        let s = &self.safety;
        if !(s.hold_s.is_finite() && s.hold_s >= 0.0) {
            return Err(invalid("safety.hold_s", "must be non-negative"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = include_str!("../../examples/quadruped.toml");

    fn example() -> QuadRigConfig {
        QuadRigConfig::from_toml_str(EXAMPLE, "example").unwrap()
    }

    #[test]
    fn the_example_file_is_valid_and_round_trips() {
        let c = example();
        assert_eq!(c.slots().len(), 8);
        let ids: Vec<u8> = c.slots().iter().map(|s| s.map.id).collect();
        assert_eq!(ids, [1, 2, 3, 4, 5, 6, 7, 8]);
        let back = QuadRigConfig::from_toml_str(&c.to_toml_string(), "round trip").unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn a_baud_rate_outside_the_x_series_table_is_refused_by_key() {
        let text = EXAMPLE.replacen("baud = 1000000", "baud = 12345", 1);
        assert_ne!(text, EXAMPLE, "the example sets the baud rate");
        let e = QuadRigConfig::from_toml_str(&text, "t").unwrap_err().to_string();
        assert!(e.contains("bus.") && e.contains(".baud") && e.contains("12345") && e.contains("4500000"), "{e}");
    }

    #[test]
    fn a_repeated_id_is_refused_by_name() {
        let text = EXAMPLE.replacen("id = 6", "id = 3", 1);
        let e = QuadRigConfig::from_toml_str(&text, "t").unwrap_err().to_string();
        assert!(e.contains("limbs.P3.knee") || e.contains("limbs.P2"), "{e}");
        assert!(e.contains("ID 3") && e.contains("must not repeat"), "{e}");
        // The same ID on two different ports is fine.
        let mut c = example();
        c.bus.push(QuadBusConfig { name: "rear".into(), ..c.bus[0].clone() });
        c.limbs.p3.as_mut().unwrap().bus = Some("rear".into());
        c.limbs.p4.as_mut().unwrap().bus = Some("rear".into());
        for l in [&mut c.limbs.p1, &mut c.limbs.p2] {
            l.as_mut().unwrap().bus = Some("main".into());
        }
        c.limbs.p3.as_mut().unwrap().hip.id = 1;
        c.validate().unwrap();
    }

    #[test]
    fn a_limit_outside_the_servo_range_is_refused() {
        let mut c = example();
        c.limbs.p2.as_mut().unwrap().knee.zero_offset = 3000;
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("limbs.P2.knee") && e.contains("0..=4095"), "{e}");
    }

    #[test]
    fn a_missing_limb_is_refused() {
        let mut c = example();
        c.limbs.p3 = None;
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("limbs.P3") && e.contains("missing"), "{e}");
        let start = EXAMPLE.find("[limbs.P4]").unwrap();
        let e = QuadRigConfig::from_toml_str(&EXAMPLE[..start], "t").unwrap_err().to_string();
        assert!(e.contains("limbs.P4") && e.contains("missing"), "{e}");
    }

    #[test]
    fn other_mistakes_are_refused_by_key() {
        let mut c = example();
        c.control.rate_hz = 0.0;
        assert!(c.validate().unwrap_err().to_string().contains("control.rate_hz"));
        let mut c = example();
        c.trial.finish = Finish::Park;
        c.trial.park = None;
        assert!(c.validate().unwrap_err().to_string().contains("trial.park"));
        let mut c = example();
        c.tracker = None;
        c.trial.distance = Some(DistanceSource::Tracker);
        assert!(c.validate().unwrap_err().to_string().contains("trial.distance"));
        let mut c = example();
        c.limbs.p1.as_mut().unwrap().bus = Some("nowhere".into());
        assert!(c.validate().unwrap_err().to_string().contains("nowhere"));
        let e = QuadRigConfig::from_toml_str(&EXAMPLE.replace("[control]", "[control]\nrate = 3"), "t").unwrap_err();
        assert!(e.to_string().contains("rate"), "{e}");
    }
}
