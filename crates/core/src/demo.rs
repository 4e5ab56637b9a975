//! The demonstration file: brute-force gaits carried to imitation learning.
//!
//! `safeswim bf-search` rolls out the best sinusoidal gaits in the env and writes them, step by
//! step, to one JSON file; imitation learning reads it back. The file holds a
//! [`DemonstrationSet`]: a header saying how to read the numbers, then one [`Demonstration`] per
//! gait. [`DemonstrationSet::save`] refuses to write a set that [`DemonstrationSet::validate`]
//! rejects, and [`DemonstrationSet::load`] checks every file it reads the same way.
//!
//! # File format, version 1
//!
//! The top-level object:
//!
//! | key | JSON type | meaning |
//! |---|---|---|
//! | `format` | string | always `"safeswim-demonstrations"` |
//! | `version` | integer | format version, `1` |
//! | `control_rate_hz` | number | control rate `f_s` at which the steps were recorded (Hz), > 0 |
//! | `max_step_rad` | number | joint-angle change of a unit action (rad per step), > 0: an action `a` commanded `Δθ = a · max_step_rad` |
//! | `observation_channels` | array of strings | names of the observation entries, in order; must be `hip, knee, hip_vel, knee_vel, phase_sin, phase_cos, fx, fz, my` ([`OBS_CHANNELS`]) |
//! | `action_channels` | array of strings | names of the action entries; must be `hip, knee` |
//! | `demos` | array of objects | the demonstrations, at least one |
//!
//! Each element of `demos`:
//!
//! | key | JSON type | meaning |
//! |---|---|---|
//! | `gait` | object | the sinusoid that was played: `amp_hip`, `amp_knee` (rad, ≥ 0), `freq_hz` (Hz, > 0), `phase`, `offset_hip`, `offset_knee` (rad); see [`SinusoidalGait`] |
//! | `seed` | integer | env seed of the rollout (noise and disturbances) |
//! | `mean_thrust` | number | mean filtered thrust `Fx` over the rollout (N) |
//! | `mean_lift` | number | mean filtered lift `Fz` (N) |
//! | `lift_variance` | number | variance of the filtered `Fz` (N²), ≥ 0 |
//! | `average_cost` | number | mean half-cycle lift cost per step (N), ≥ 0; see [`crate::cost`] |
//! | `period_steps` | integer | cycle length `H` used for the cost (steps), ≥ 2 |
//! | `period` | number, optional | the refined period `P` whose half is the cost's lag (steps), with `⌊P⌋ = H`; files written before it existed read it as `H` |
//! | `observations` | array of `T` arrays of 9 numbers | observation `t`: what the policy saw *before* choosing action `t`, entries in `observation_channels` order (rad, rad, rad/s, rad/s, –, –, N, N, N·m) |
//! | `actions` | array of `T` arrays of 2 numbers | action `t`: the normalised joint-angle change, each in `[-1, 1]` |
//!
//! `observations` and `actions` have the same length `T ≥ 1`. Every number must be finite (JSON
//! has no NaN). Unknown keys are errors, so a misspelt key in a hand-edited file is caught. Numbers
//! are written in their shortest exact form and read back bit for bit. One step is one line, so
//! the file stays readable and diffable. An example with one demonstration of two steps:
//!
//! ```json
//! {
//!   "format": "safeswim-demonstrations",
//!   "version": 1,
//!   "control_rate_hz": 20.0,
//!   "max_step_rad": 0.3490658503988659,
//!   "observation_channels": ["hip", "knee", "hip_vel", "knee_vel", "phase_sin", "phase_cos", "fx", "fz", "my"],
//!   "action_channels": ["hip", "knee"],
//!   "demos": [
//!     {
//!       "gait": {
//!         "amp_hip": 1.0471975511965976,
//!         "amp_knee": 0.7853981633974483,
//!         "freq_hz": 0.6,
//!         "phase": 2.2,
//!         "offset_hip": 1.6,
//!         "offset_knee": 2.8
//!       },
//!       "seed": 7,
//!       "mean_thrust": 0.21,
//!       "mean_lift": -0.05,
//!       "lift_variance": 0.012,
//!       "average_cost": 0.31,
//!       "period_steps": 33,
//!       "period": 33.3,
//!       "observations": [
//!         [1.6, 3.4, 0.0, 0.0, 0.0, 1.0, 0.01, -0.02, 0.0],
//!         [1.79, 3.52, 3.9, 2.1, 0.187, 0.982, 0.05, -0.07, 0.001]
//!       ],
//!       "actions": [
//!         [0.56, 0.35],
//!         [0.54, 0.2]
//!       ]
//!     }
//!   ]
//! }
//! ```
//!
//! (A unit test reads this example out of the docs and checks that it loads.)

use crate::env::{ACT_DIM, OBS_CHANNELS, OBS_DIM};
use crate::gait::{GaitError, SinusoidalGait};
use crate::io::write_atomic;
use serde::{Deserialize, Serialize};
use std::io;
use std::path::{Path, PathBuf};

/// The `format` string of every demonstration file.
pub const FORMAT: &str = "safeswim-demonstrations";

/// The format version this code writes and reads.
pub const VERSION: u32 = 1;

/// Names of the action entries, in order.
pub const ACTION_CHANNELS: [&str; ACT_DIM] = ["hip", "knee"];

/// A set of demonstrations and how to read them (the whole file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemonstrationSet {
    /// Always [`FORMAT`].
    pub format: String,
    /// Format version, [`VERSION`].
    pub version: u32,
    /// Control rate of the recorded steps (Hz).
    pub control_rate_hz: f64,
    /// Joint-angle change of a unit action (rad per step).
    pub max_step_rad: f64,
    /// Observation entry names, [`OBS_CHANNELS`].
    pub observation_channels: Vec<String>,
    /// Action entry names, [`ACTION_CHANNELS`].
    pub action_channels: Vec<String>,
    /// The demonstrations.
    pub demos: Vec<Demonstration>,
}

/// One rollout of one gait.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Demonstration {
    /// The gait that was played.
    pub gait: SinusoidalGait,
    /// Env seed of the rollout.
    pub seed: u64,
    /// Mean filtered thrust `Fx` (N).
    pub mean_thrust: f64,
    /// Mean filtered lift `Fz` (N).
    pub mean_lift: f64,
    /// Variance of the filtered lift (N²).
    pub lift_variance: f64,
    /// Mean half-cycle lift cost per step (N).
    pub average_cost: f64,
    /// Cycle length `H` used for the cost (steps).
    pub period_steps: usize,
    /// The refined period `P` (steps, `⌊P⌋ = H`); `None` in files from before it was recorded,
    /// read as `H` ([`Demonstration::cycle_period`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub period: Option<f64>,
    /// Observation `t`: what the policy saw before choosing action `t`.
    pub observations: Vec<[f64; OBS_DIM]>,
    /// Action `t`: normalised joint-angle change, each entry in `[-1, 1]`.
    pub actions: Vec<[f64; ACT_DIM]>,
}

impl Demonstration {
    /// The period the cost's lag is half of (steps): `period`, or `H` for older files.
    pub fn cycle_period(&self) -> f64 {
        self.period.unwrap_or(self.period_steps as f64)
    }

    /// Number of steps (observation–action pairs).
    pub fn steps(&self) -> usize {
        self.actions.len()
    }
}

/// Why a demonstration file could not be written, read or trusted.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    /// The file could not be read or written.
    #[error("cannot {action} demonstration file {}: {source}", path.display())]
    Io {
        /// `"read"` or `"write"`.
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: io::Error,
    },
    /// The text is not JSON of the expected shape (truncated, misspelt key, wrong type…).
    #[error("{origin} is not a valid demonstration file: {source}")]
    Parse {
        /// The file's path, or a description of the text.
        origin: String,
        /// Where and what serde found (line and column).
        source: serde_json::Error,
    },
    /// The set could not be turned into JSON.
    #[error("cannot serialise demonstrations: {0}")]
    Serialize(serde_json::Error),
    /// The `format` string is not [`FORMAT`].
    #[error("not a safeswim demonstration file: format is `{found}`, expected `{FORMAT}`")]
    WrongFormat {
        /// The `format` found.
        found: String,
    },
    /// The `version` is not one this code reads.
    #[error("demonstration file version {found} is not supported (this build reads version {supported})")]
    UnsupportedVersion {
        /// The version found.
        found: u32,
        /// The version supported.
        supported: u32,
    },
    /// The channel names differ from the current observation or action layout.
    #[error("{which} channels {found:?} differ from the current layout {expected:?}")]
    ChannelMismatch {
        /// `"observation"` or `"action"`.
        which: &'static str,
        /// The current layout.
        expected: Vec<String>,
        /// The file's names.
        found: Vec<String>,
    },
    /// A header number is not positive and finite.
    #[error("{field} must be positive and finite, got {value}")]
    InvalidHeader {
        /// `control_rate_hz` or `max_step_rad`.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// The set holds no demonstration.
    #[error("the demonstration set is empty")]
    NoDemonstrations,
    /// A demonstration has no steps.
    #[error("demo {demo} has no steps")]
    EmptyDemonstration {
        /// Index of the demonstration.
        demo: usize,
    },
    /// Observations and actions differ in number.
    #[error("demo {demo} has {observations} observations but {actions} actions")]
    LengthMismatch {
        /// Index of the demonstration.
        demo: usize,
        /// Number of observations.
        observations: usize,
        /// Number of actions.
        actions: usize,
    },
    /// A number is NaN or infinite.
    #[error("demo {demo}{}: {field} is not finite ({value})", at_step(*.step))]
    NonFinite {
        /// Index of the demonstration.
        demo: usize,
        /// Step index, for per-step values.
        step: Option<usize>,
        /// What it is, e.g. `observation fz` or `mean_lift`.
        field: String,
        /// The value.
        value: f64,
    },
    /// An action entry lies outside `[-1, 1]`.
    #[error("demo {demo}, step {step}: {channel} action {value} is outside [-1, 1]")]
    ActionOutOfRange {
        /// Index of the demonstration.
        demo: usize,
        /// Step index.
        step: usize,
        /// `hip` or `knee`.
        channel: &'static str,
        /// The value.
        value: f64,
    },
    /// The gait of a demonstration is invalid.
    #[error("demo {demo}: {source}")]
    InvalidGait {
        /// Index of the demonstration.
        demo: usize,
        /// What is wrong with the gait.
        source: GaitError,
    },
    /// A summary statistic is out of its range.
    #[error("demo {demo}: {field} = {value} is invalid: {reason}")]
    InvalidStatistic {
        /// Index of the demonstration.
        demo: usize,
        /// The statistic.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The rule it breaks.
        reason: &'static str,
    },
}

fn at_step(step: Option<usize>) -> String {
    step.map(|s| format!(", step {s}")).unwrap_or_default()
}

/// Just enough of a file to decide whether the rest can be read, so that a file of another
/// format or a newer version is reported as such rather than as a field this version lacks.
#[derive(Deserialize)]
struct Header {
    format: String,
    version: u32,
}

impl DemonstrationSet {
    /// A set in the current format, with the current channel layout.
    pub fn new(control_rate_hz: f64, max_step_rad: f64, demos: Vec<Demonstration>) -> Self {
        DemonstrationSet {
            format: FORMAT.into(),
            version: VERSION,
            control_rate_hz,
            max_step_rad,
            observation_channels: OBS_CHANNELS.iter().map(|s| s.to_string()).collect(),
            action_channels: ACTION_CHANNELS.iter().map(|s| s.to_string()).collect(),
            demos,
        }
    }

    /// Steps over all demonstrations.
    pub fn total_steps(&self) -> usize {
        self.demos.iter().map(Demonstration::steps).sum()
    }

    /// Checks everything the file format promises (see the module docs); the error names the
    /// first problem found, with its demonstration and step.
    pub fn validate(&self) -> Result<(), DemoError> {
        check_header(&self.format, self.version)?;
        check_channels("observation", &OBS_CHANNELS, &self.observation_channels)?;
        check_channels("action", &ACTION_CHANNELS, &self.action_channels)?;
        for (field, value) in [("control_rate_hz", self.control_rate_hz), ("max_step_rad", self.max_step_rad)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(DemoError::InvalidHeader { field, value });
            }
        }
        if self.demos.is_empty() {
            return Err(DemoError::NoDemonstrations);
        }
        self.demos.iter().enumerate().try_for_each(|(i, d)| validate_demo(i, d))
    }

    /// The set as JSON text, laid out as described in the module docs. Fails if the set is
    /// invalid.
    pub fn to_json(&self) -> Result<String, DemoError> {
        self.validate()?;
        let mut bytes = Vec::new();
        let mut ser = serde_json::Serializer::with_formatter(&mut bytes, StepPerLine::default());
        self.serialize(&mut ser).map_err(DemoError::Serialize)?;
        bytes.push(b'\n');
        Ok(String::from_utf8(bytes).expect("serde_json writes UTF-8"))
    }

    /// Reads and validates a set from JSON text.
    pub fn from_json_str(text: &str) -> Result<Self, DemoError> {
        Self::parse(text, "JSON text")
    }

    /// Writes the set to `path` atomically (temporary file + rename). An invalid set is refused
    /// and nothing is written.
    pub fn save(&self, path: &Path) -> Result<(), DemoError> {
        let text = self.to_json()?;
        write_atomic(path, text.as_bytes()).map_err(|source| DemoError::Io {
            action: "write",
            path: path.to_path_buf(),
            source,
        })
    }

    /// Reads and validates the set stored at `path`.
    pub fn load(path: &Path) -> Result<Self, DemoError> {
        let text = std::fs::read_to_string(path).map_err(|source| DemoError::Io {
            action: "read",
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    fn parse(text: &str, origin: &str) -> Result<Self, DemoError> {
        let parse_err = |source| DemoError::Parse { origin: origin.to_string(), source };
        let header: Header = serde_json::from_str(text).map_err(parse_err)?;
        check_header(&header.format, header.version)?;
        let set: DemonstrationSet = serde_json::from_str(text).map_err(parse_err)?;
        set.validate()?;
        Ok(set)
    }
}

fn check_header(format: &str, version: u32) -> Result<(), DemoError> {
    if format != FORMAT {
        return Err(DemoError::WrongFormat { found: format.to_string() });
    }
    if version != VERSION {
        return Err(DemoError::UnsupportedVersion { found: version, supported: VERSION });
    }
    Ok(())
}

fn check_channels(which: &'static str, expected: &[&str], found: &[String]) -> Result<(), DemoError> {
    if expected.iter().eq(found.iter()) {
        return Ok(());
    }
    Err(DemoError::ChannelMismatch {
        which,
        expected: expected.iter().map(|s| s.to_string()).collect(),
        found: found.to_vec(),
    })
}

fn validate_demo(demo: usize, d: &Demonstration) -> Result<(), DemoError> {
    d.gait.validate().map_err(|source| DemoError::InvalidGait { demo, source })?;
    let stats = [
        ("mean_thrust", d.mean_thrust),
        ("mean_lift", d.mean_lift),
        ("lift_variance", d.lift_variance),
        ("average_cost", d.average_cost),
    ];
    for (field, value) in stats {
        if !value.is_finite() {
            return Err(DemoError::NonFinite { demo, step: None, field: field.into(), value });
        }
    }
    let bad = |field, value, reason| Err(DemoError::InvalidStatistic { demo, field, value, reason });
    if d.lift_variance < 0.0 {
        return bad("lift_variance", d.lift_variance, "a variance cannot be negative");
    }
    if d.average_cost < 0.0 {
        return bad("average_cost", d.average_cost, "a cost cannot be negative");
    }
    if d.period_steps < crate::spectrum::MIN_PERIOD_STEPS {
        return bad("period_steps", d.period_steps as f64, "a cycle needs at least 2 steps");
    }
    if let Some(p) = d.period {
        if !(p.is_finite() && crate::cycle::steps_of(p) == d.period_steps) {
            return bad("period", p, "the refined period must be finite and floor to period_steps");
        }
    }
    if d.observations.len() != d.actions.len() {
        return Err(DemoError::LengthMismatch { demo, observations: d.observations.len(), actions: d.actions.len() });
    }
    if d.actions.is_empty() {
        return Err(DemoError::EmptyDemonstration { demo });
    }
    for (step, (obs, act)) in d.observations.iter().zip(&d.actions).enumerate() {
        for (name, &value) in OBS_CHANNELS.iter().zip(obs) {
            if !value.is_finite() {
                let field = format!("observation {name}");
                return Err(DemoError::NonFinite { demo, step: Some(step), field, value });
            }
        }
        for (&channel, &value) in ACTION_CHANNELS.iter().zip(act) {
            if !value.is_finite() {
                let field = format!("action {channel}");
                return Err(DemoError::NonFinite { demo, step: Some(step), field, value });
            }
            if !(-1.0..=1.0).contains(&value) {
                return Err(DemoError::ActionOutOfRange { demo, step, channel, value });
            }
        }
    }
    Ok(())
}

/// serde_json formatter for the layout of the module docs: object members one per line
/// (two-space indent), arrays of plain values on one line, arrays of arrays or objects one
/// element per line. serde_json's pretty printer would put each of the 11 numbers of a step on
/// its own line.
#[derive(Default)]
struct StepPerLine {
    depth: usize,
    frames: Vec<Frame>,
}

enum Frame {
    Object { empty: bool },
    Array { layout: Layout, pending_first: Option<bool> },
}

#[derive(Clone, Copy, PartialEq)]
enum Layout {
    Undecided,
    Inline,
    Block,
}

use serde_json::ser::{CompactFormatter, Formatter};

impl StepPerLine {
    fn newline<W: ?Sized + io::Write>(&self, w: &mut W) -> io::Result<()> {
        w.write_all(b"\n")?;
        for _ in 0..self.depth {
            w.write_all(b"  ")?;
        }
        Ok(())
    }

    /// Writes the whitespace before an array element, which depends on the element: the first
    /// element of an array decides whether the array is inline or one element per line.
    fn before_value<W: ?Sized + io::Write>(&mut self, w: &mut W, container: bool) -> io::Result<()> {
        let Some(Frame::Array { layout, pending_first }) = self.frames.last_mut() else {
            return Ok(());
        };
        let Some(first) = pending_first.take() else {
            return Ok(());
        };
        if *layout == Layout::Undecided {
            *layout = if container { Layout::Block } else { Layout::Inline };
        }
        match (*layout, first) {
            (Layout::Block, _) => self.newline(w),
            (Layout::Inline, false) => w.write_all(b" "),
            _ => Ok(()),
        }
    }
}

macro_rules! scalar_writers {
    ($($name:ident: $t:ty),* $(,)?) => {$(
        fn $name<W: ?Sized + io::Write>(&mut self, w: &mut W, v: $t) -> io::Result<()> {
            self.before_value(w, false)?;
            CompactFormatter.$name(w, v)
        }
    )*};
}

impl Formatter for StepPerLine {
    scalar_writers!(
        write_bool: bool, write_i8: i8, write_i16: i16, write_i32: i32, write_i64: i64,
        write_i128: i128, write_u8: u8, write_u16: u16, write_u32: u32, write_u64: u64,
        write_u128: u128, write_f32: f32, write_f64: f64, write_number_str: &str,
        write_raw_fragment: &str,
    );

    fn write_null<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.before_value(w, false)?;
        w.write_all(b"null")
    }

    fn begin_string<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.before_value(w, false)?;
        w.write_all(b"\"")
    }

    fn begin_array<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.before_value(w, true)?;
        self.depth += 1;
        self.frames.push(Frame::Array { layout: Layout::Undecided, pending_first: None });
        w.write_all(b"[")
    }

    fn end_array<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.depth -= 1;
        if let Some(Frame::Array { layout: Layout::Block, .. }) = self.frames.pop() {
            self.newline(w)?;
        }
        w.write_all(b"]")
    }

    fn begin_array_value<W: ?Sized + io::Write>(&mut self, w: &mut W, first: bool) -> io::Result<()> {
        if let Some(Frame::Array { pending_first, .. }) = self.frames.last_mut() {
            *pending_first = Some(first);
        }
        if first {
            Ok(())
        } else {
            w.write_all(b",")
        }
    }

    fn begin_object<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.before_value(w, true)?;
        self.depth += 1;
        self.frames.push(Frame::Object { empty: true });
        w.write_all(b"{")
    }

    fn end_object<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.depth -= 1;
        if let Some(Frame::Object { empty: false }) = self.frames.pop() {
            self.newline(w)?;
        }
        w.write_all(b"}")
    }

    fn begin_object_key<W: ?Sized + io::Write>(&mut self, w: &mut W, first: bool) -> io::Result<()> {
        if let Some(Frame::Object { empty }) = self.frames.last_mut() {
            *empty = false;
        }
        if !first {
            w.write_all(b",")?;
        }
        self.newline(w)
    }

    fn begin_object_value<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        w.write_all(b": ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn demo(steps: usize, seed: u64) -> Demonstration {
        let gait = SinusoidalGait::from_array([1.0, 0.5, 0.45, 2.2, 1.6, 2.8]);
        let observations = (0..steps)
            .map(|t| {
                let a = gait.angles(t as f64 / 20.0);
                let r = gait.rates(t as f64 / 20.0);
                let p = 2.0 * std::f64::consts::PI * 0.45 * t as f64 / 20.0;
                // Awkward values on purpose: they only survive a round trip if it is exact.
                [a.hip, a.knee, r.hip, r.knee, p.sin(), p.cos(), 0.1 + 0.2, 1.0 / 3.0, -1e-300]
            })
            .collect();
        let actions = (0..steps).map(|t| [(t as f64 * 0.7).sin(), -1.0]).collect();
        Demonstration {
            gait,
            seed,
            mean_thrust: 0.2123456789,
            mean_lift: -0.05,
            lift_variance: 0.0123,
            average_cost: 0.31,
            period_steps: 44,
            period: Some(44.44),
            observations,
            actions,
        }
    }

    fn set() -> DemonstrationSet {
        DemonstrationSet::new(20.0, 20f64.to_radians(), vec![demo(30, 1), demo(12, u64::MAX)])
    }

    /// The JSON example of the module docs, so the documentation cannot drift from the code.
    #[test]
    fn documented_example_is_a_valid_file() {
        let src = include_str!("demo.rs");
        let block = src.split("//! ```json\n").nth(1).unwrap().split("//! ```").next().unwrap();
        let text: String = block.lines().map(|l| l.strip_prefix("//! ").unwrap_or("")).collect::<Vec<_>>().join("\n");
        let set = DemonstrationSet::from_json_str(&text).unwrap();
        assert_eq!(set.total_steps(), 2);
        assert_eq!(set.demos[0].period_steps, 33);
        // It is also exactly what `to_json` writes for that set.
        assert_eq!(set.to_json().unwrap(), text + "\n");
    }

    #[test]
    fn save_load_round_trip_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("demos.json");
        let s = set();
        s.save(&path).unwrap();
        let back = DemonstrationSet::load(&path).unwrap();
        assert_eq!(back, s);
        for (a, b) in back.demos[0].observations.iter().zip(&s.demos[0].observations) {
            assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
        }
        assert_eq!(back.total_steps(), 42);
    }

    #[test]
    fn one_step_per_line() {
        let text = set().to_json().unwrap();
        let lines: Vec<&str> = text.lines().collect();
        // Each step's observation and action rows are single lines.
        let rows =
            lines.iter().filter(|l| l.trim_start().starts_with('[') && l.trim_end_matches(',').ends_with(']')).count();
        assert_eq!(rows, 2 * 42);
        assert!(text.contains("\"action_channels\": [\"hip\", \"knee\"],"), "{text}");
        assert!(text.contains("\n  \"version\": 1,\n"));
        assert!(text.ends_with("}\n"));
        assert_eq!(serde_json::from_str::<DemonstrationSet>(&text).unwrap(), set());
    }

    fn expect_invalid(s: &DemonstrationSet, check: impl Fn(&DemoError) -> bool) {
        let err = s.validate().unwrap_err();
        assert!(check(&err), "unexpected error: {err}");
        assert!(s.to_json().is_err());
    }

    #[test]
    fn each_validation_rule_fires() {
        set().validate().unwrap();
        let mut s = set();
        s.format = "csv".into();
        expect_invalid(&s, |e| matches!(e, DemoError::WrongFormat { found } if found == "csv"));
        let mut s = set();
        s.version = 2;
        expect_invalid(&s, |e| matches!(e, DemoError::UnsupportedVersion { found: 2, .. }));
        let mut s = set();
        s.observation_channels.swap(6, 7);
        expect_invalid(&s, |e| matches!(e, DemoError::ChannelMismatch { which: "observation", .. }));
        let mut s = set();
        s.action_channels.pop();
        expect_invalid(&s, |e| matches!(e, DemoError::ChannelMismatch { which: "action", .. }));
        let mut s = set();
        s.max_step_rad = 0.0;
        expect_invalid(&s, |e| matches!(e, DemoError::InvalidHeader { field: "max_step_rad", .. }));
        let mut s = set();
        s.demos.clear();
        expect_invalid(&s, |e| matches!(e, DemoError::NoDemonstrations));
        let mut s = set();
        s.demos[1].actions.pop();
        expect_invalid(&s, |e| matches!(e, DemoError::LengthMismatch { demo: 1, observations: 12, actions: 11 }));
        let mut s = set();
        s.demos[1].actions.clear();
        s.demos[1].observations.clear();
        expect_invalid(&s, |e| matches!(e, DemoError::EmptyDemonstration { demo: 1 }));
        let mut s = set();
        s.demos[1].observations[3][7] = f64::NAN;
        expect_invalid(
            &s,
            |e| matches!(e, DemoError::NonFinite { demo: 1, step: Some(3), field, .. } if field == "observation fz"),
        );
        assert!(s.validate().unwrap_err().to_string().contains("demo 1, step 3: observation fz"));
        let mut s = set();
        s.demos[0].actions[5][1] = f64::INFINITY;
        expect_invalid(&s, |e| matches!(e, DemoError::NonFinite { demo: 0, step: Some(5), .. }));
        let mut s = set();
        s.demos[0].actions[29][0] = 1.0000001;
        expect_invalid(&s, |e| matches!(e, DemoError::ActionOutOfRange { demo: 0, step: 29, channel: "hip", .. }));
        let mut s = set();
        s.demos[1].mean_lift = f64::NAN;
        expect_invalid(&s, |e| matches!(e, DemoError::NonFinite { demo: 1, step: None, .. }));
        let mut s = set();
        s.demos[0].gait.freq_hz = 0.0;
        expect_invalid(&s, |e| matches!(e, DemoError::InvalidGait { demo: 0, .. }));
        let mut s = set();
        s.demos[0].lift_variance = -1e-3;
        expect_invalid(&s, |e| matches!(e, DemoError::InvalidStatistic { field: "lift_variance", .. }));
        let mut s = set();
        s.demos[1].period_steps = 1;
        expect_invalid(&s, |e| matches!(e, DemoError::InvalidStatistic { field: "period_steps", .. }));
        let mut s = set();
        s.demos[1].period = Some(45.2);
        expect_invalid(&s, |e| matches!(e, DemoError::InvalidStatistic { field: "period", .. }));
        s.demos[1].period = Some(f64::NAN);
        expect_invalid(&s, |e| matches!(e, DemoError::InvalidStatistic { field: "period", .. }));
    }

    #[test]
    fn invalid_sets_are_not_written() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("demos.json");
        let mut s = set();
        s.demos[0].observations[0][0] = f64::NAN;
        assert!(matches!(s.save(&path), Err(DemoError::NonFinite { .. })));
        assert!(!path.exists());
    }

    #[test]
    fn broken_files_are_errors_that_name_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("demos.json");
        let text = set().to_json().unwrap();
        for cut in [0, 1, text.len() / 3, text.len() / 2, text.len() - 3] {
            std::fs::write(&path, &text[..cut]).unwrap();
            let err = DemonstrationSet::load(&path).unwrap_err();
            assert!(matches!(err, DemoError::Parse { .. }), "cut {cut}: {err}");
            assert!(err.to_string().contains(&path.display().to_string()), "{err}");
        }
        let err = DemonstrationSet::load(&dir.path().join("missing.json")).unwrap_err();
        assert!(matches!(err, DemoError::Io { action: "read", .. }));
        assert!(err.to_string().contains("missing.json"));
        // A misspelt key is caught, not silently dropped.
        std::fs::write(&path, text.replace("\"seed\"", "\"sead\"")).unwrap();
        assert!(matches!(DemonstrationSet::load(&path), Err(DemoError::Parse { .. })));
        // A file that is valid JSON but breaks a rule is checked on load.
        std::fs::write(&path, text.replacen("-1.0]", "-1.5]", 1)).unwrap();
        assert!(matches!(DemonstrationSet::load(&path), Err(DemoError::ActionOutOfRange { .. })));
    }

    #[test]
    fn other_formats_and_versions_are_named_as_such() {
        let text = set().to_json().unwrap();
        // A newer version with a field this build does not know: the version is the news.
        let newer = text.replace("\"version\": 1,", "\"version\": 2,\n  \"units\": \"si\",");
        let err = DemonstrationSet::from_json_str(&newer).unwrap_err();
        assert!(matches!(err, DemoError::UnsupportedVersion { found: 2, supported: 1 }), "{err}");
        let other = r#"{"format": "safeswim-checkpoint", "version": 1, "weights": []}"#;
        let err = DemonstrationSet::from_json_str(other).unwrap_err();
        assert!(matches!(err, DemoError::WrongFormat { .. }), "{err}");
    }
}
