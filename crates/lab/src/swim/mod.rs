//! `safeswim swim`: free-swimming trials of the quadruped playing a gait primitive.
//!
//! The primitive (one recorded cycle, `safeswim record-gait`) runs on all four limbs, the
//! diagonal pairs {P1, P4} and {P2, P3} half a cycle apart (or in phase). Each trial starts from
//! a differently seeded disturbance of the start state. Per trial: distance travelled along the
//! tank, mean Fx and Fz and the variance of Fz of the net propulsor force, pitch and heave
//! excursions; across trials their mean ± std, a trajectory CSV and plot. The CSV holds the
//! simulator's state as it is: position of the centre of buoyancy in the tank frame (z up) and
//! ZYX Euler angles (rad; a positive Euler pitch is nose down). Reports and plots give pitch
//! nose-up positive, in degrees.
//!
//! With `--rig FILE` the same trials run on the real robot ([`rig`]): the files are the same,
//! with what hardware cannot measure (forces, depth, pitch) left empty and the rig's counters
//! in `rig.json`, so simulated and hardware trials of one primitive can be set side by side.

pub mod rig;

use crate::error::{Context, Result};
use crate::inputs::{load_params, resolve_gait};
use crate::output::{ensure_dir, num, write_csv, write_json};
use crate::plot::{write_panels, Panel, Series, PALETTE};
use crate::record_gait::record_sinusoid;
use safeswim_core::primitive::{limb_setpoints, Coordination, GaitPrimitive, FORMAT as PRIMITIVE_FORMAT};
use safeswim_core::JointPair;
use safeswim_learn::eval::mean_std;
use safeswim_sim::{Quadruped, QuadrupedParams, TowingTankParams};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What `safeswim swim` plays, how often, and where it writes.
#[derive(Debug, Clone)]
pub struct SwimOptions {
    /// The gait: a gait primitive file, or a sinusoid (see [`resolve_primitive`]).
    pub gait: String,
    /// Number of trials.
    pub trials: usize,
    /// Duration of each trial (s).
    pub seconds: f64,
    /// Seed of trial 0; trial i uses `seed + i` (simulator only).
    pub seed: u64,
    /// Timing of the diagonal pairs.
    pub coordination: Coordination,
    /// Limb (towing-tank) parameter file; the embedded default when `None`.
    pub params: Option<PathBuf>,
    /// Quadruped body and tank parameter file; the embedded default when `None` (simulator only).
    pub quad_params: Option<PathBuf>,
    /// Output directory (created if missing).
    pub out: PathBuf,
}

/// What one trial did. Quantities a trial could not measure are `None` (the rig has no force
/// sensor on the robot and its tracker is planar; the simulator measures everything).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialResult {
    /// Seed of the trial (simulator), or its number in the session (rig).
    pub seed: u64,
    /// Forward distance travelled along the tank, x_end − x_start (m).
    pub distance_m: Option<f64>,
    /// Mean net propulsor force along the body x axis (N).
    pub mean_fx: Option<f64>,
    /// Mean net propulsor force along the body z axis (N).
    pub mean_fz: Option<f64>,
    /// Population variance of the net propulsor Fz (N²).
    pub fz_variance: Option<f64>,
    /// Smallest and largest pitch (deg, positive nose up).
    pub pitch_range_deg: Option<[f64; 2]>,
    /// Mean pitch (deg).
    pub pitch_mean_deg: Option<f64>,
    /// Largest minus smallest depth of the centre of buoyancy (m).
    pub heave_excursion_m: Option<f64>,
    /// Sideways drift, y_end − y_start (m).
    pub lateral_m: Option<f64>,
    /// Yaw at the end (deg); on the rig, the heading change since the release.
    pub final_yaw_deg: Option<f64>,
    /// Whether the body touched a tank wall.
    pub wall_contact: Option<bool>,
    /// Why a rig trial ended early (a safe stop).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stopped: Option<String>,
}

fn simulator() -> String {
    "simulator".into()
}

/// All trials of one gait and their mean ± std (over the trials that measured each quantity).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SwimReport {
    /// `"simulator"`, or `"rig FILE"` for hardware trials.
    #[serde(default = "simulator")]
    pub source: String,
    /// Where the gait came from.
    pub gait_source: String,
    /// Period of the gait (s).
    pub period_s: f64,
    /// Timing of the diagonal pairs.
    pub coordination: Coordination,
    /// Seconds per trial.
    pub seconds: f64,
    /// The trials.
    pub trials: Vec<TrialResult>,
    /// Distance mean and sample std over trials (m).
    pub distance: Option<[f64; 2]>,
    /// Mean Fx mean and std over trials (N).
    pub mean_fx: Option<[f64; 2]>,
    /// Mean Fz mean and std over trials (N).
    pub mean_fz: Option<[f64; 2]>,
    /// Fz variance mean and std over trials (N²).
    pub fz_variance: Option<[f64; 2]>,
}

fn or_nan(v: Option<[f64; 2]>) -> [f64; 2] {
    v.unwrap_or([f64::NAN; 2])
}

impl SwimReport {
    /// A report over `trials`, with the means ± std of what they measured.
    pub fn new(
        source: String,
        primitive: &GaitPrimitive,
        coordination: Coordination,
        seconds: f64,
        trials: Vec<TrialResult>,
    ) -> Self {
        let stat = |f: fn(&TrialResult) -> Option<f64>| {
            let v: Vec<f64> = trials.iter().filter_map(f).collect();
            (!v.is_empty()).then(|| pair(&v))
        };
        SwimReport {
            source,
            gait_source: primitive.source.clone(),
            period_s: primitive.period_s,
            coordination,
            seconds,
            distance: stat(|t| t.distance_m),
            mean_fx: stat(|t| t.mean_fx),
            mean_fz: stat(|t| t.mean_fz),
            fz_variance: stat(|t| t.fz_variance),
            trials,
        }
    }

    /// Distance mean and std (NaN when no trial measured it).
    pub fn distance(&self) -> [f64; 2] {
        or_nan(self.distance)
    }

    /// Mean Fx mean and std (NaN when not measured).
    pub fn mean_fx(&self) -> [f64; 2] {
        or_nan(self.mean_fx)
    }

    /// Mean Fz mean and std (NaN when not measured).
    pub fn mean_fz(&self) -> [f64; 2] {
        or_nan(self.mean_fz)
    }

    /// Fz variance mean and std (NaN when not measured).
    pub fn fz_variance(&self) -> [f64; 2] {
        or_nan(self.fz_variance)
    }
}

/// The body's state at one time, for the trajectory file; NaN where it was not measured.
#[derive(Debug, Clone, Copy)]
pub struct Row {
    t: f64,
    eta: [f64; 6],
    fx: f64,
    fz: f64,
    my: f64,
}

impl Row {
    /// A tracker's planar pose at `t`: x, y and yaw known, the rest not.
    pub fn planar(t: f64, x: f64, y: f64, yaw: f64) -> Self {
        let n = f64::NAN;
        Row { t, eta: [x, y, n, n, n, yaw], fx: n, fz: n, my: n }
    }
}

/// The joints of one control period: goals, measured angles and motor currents (A) of P1..P4.
#[derive(Debug, Clone, Copy)]
pub struct JointRow {
    /// Time (s).
    pub t: f64,
    /// Goals (rad).
    pub commands: [JointPair; 4],
    /// Measured angles (rad).
    pub measured: [JointPair; 4],
    /// Motor currents (A; NaN where not read).
    pub current: [JointPair; 4],
}

/// The trajectory and joints of every trial, for files and plots.
#[derive(Default)]
pub struct Trajectories {
    /// Body states per trial.
    pub body: Vec<Vec<Row>>,
    /// Joints per trial.
    pub joints: Vec<Vec<JointRow>>,
}

/// Resolves `--gait`: a primitive file, or anything `--gait` of `sim` accepts (a sinusoid).
pub fn resolve_primitive(arg: &str, params: &TowingTankParams) -> Result<GaitPrimitive> {
    let path = Path::new(arg);
    if path.is_file() {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading gait file {arg}"))?;
        if text.contains(PRIMITIVE_FORMAT) {
            return GaitPrimitive::from_json_str(&text).with_context(|| format!("gait primitive {arg}"));
        }
    }
    let gait = resolve_gait(arg)?;
    Ok(record_sinusoid(&gait, params, &format!("sinusoid {gait}")))
}

/// Pitch with nose up positive (deg). The simulator's ZYX Euler pitch is about +y with z up,
/// so a positive Euler pitch puts the nose down.
fn nose_up_deg(eta: &[f64; 6]) -> f64 {
    -eta[4].to_degrees()
}

fn variance(x: &[f64]) -> f64 {
    let n = x.len().max(1) as f64;
    let m = x.iter().sum::<f64>() / n;
    x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n
}

fn pair(x: &[f64]) -> [f64; 2] {
    let (m, s) = mean_std(x);
    [m, s]
}

/// Runs `trials` free-swimming trials of `primitive`.
pub fn swim_trials(
    primitive: &GaitPrimitive,
    coordination: Coordination,
    trials: usize,
    seconds: f64,
    seed: u64,
    limb: &TowingTankParams,
    body: &QuadrupedParams,
) -> Result<(SwimReport, Trajectories)> {
    crate::bounds::count_usize("--trials", trials, 1..=crate::bounds::MAX_REPEATS)?;
    crate::bounds::duration("--seconds", seconds)?;
    primitive.validate()?;
    let mut quad = Quadruped::new(limb, body.clone()).context("building the quadruped")?;
    let [hip, knee] = limb.servo.drives().context("the limb's servo parameters")?;
    let kt = JointPair::new(hip.motor.torque_constant, knee.motor.torque_constant);
    let rate = quad.control_rate_hz();
    let steps = (seconds * rate).round().max(1.0) as usize;
    let mut results = Vec::with_capacity(trials);
    let mut trajectories = Trajectories::default();
    for i in 0..trials {
        let s = seed.wrapping_add(i as u64);
        let start = quad.reset(s, limb_setpoints(primitive, coordination, 0.0)).context("resetting the quadruped")?;
        let mut rows = Vec::with_capacity(steps + 1);
        let mut joints = Vec::with_capacity(steps);
        rows.push(Row { t: 0.0, eta: start.eta, fx: 0.0, fz: 0.0, my: 0.0 });
        let (mut fx, mut fz) = (Vec::with_capacity(steps), Vec::with_capacity(steps));
        let mut wall = false;
        for k in 0..steps {
            let t = (k + 1) as f64 / rate;
            let step = quad
                .step(limb_setpoints(primitive, coordination, t))
                .with_context(|| format!("trial {i}, step {k}"))?;
            wall |= step.wall_contact;
            fx.push(step.propulsor.fx);
            fz.push(step.propulsor.fz);
            joints.push(JointRow {
                t: step.time,
                commands: step.commands,
                measured: step.joints.map(|j| j.angle),
                current: step.efforts.map(|e| JointPair::new(e.torque.hip / kt.hip, e.torque.knee / kt.knee)),
            });
            rows.push(Row {
                t: step.time,
                eta: step.state.eta,
                fx: step.propulsor.fx,
                fz: step.propulsor.fz,
                my: step.propulsor.my,
            });
        }
        let pitch: Vec<f64> = rows.iter().map(|r| nose_up_deg(&r.eta)).collect();
        let depth: Vec<f64> = rows.iter().map(|r| r.eta[2]).collect();
        let (first, last) = (rows[0].eta, rows[rows.len() - 1].eta);
        let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
        let max = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        results.push(TrialResult {
            seed: s,
            distance_m: Some(last[0] - first[0]),
            mean_fx: Some(fx.iter().sum::<f64>() / fx.len() as f64),
            mean_fz: Some(fz.iter().sum::<f64>() / fz.len() as f64),
            fz_variance: Some(variance(&fz)),
            pitch_range_deg: Some([min(&pitch), max(&pitch)]),
            pitch_mean_deg: Some(pitch.iter().sum::<f64>() / pitch.len() as f64),
            heave_excursion_m: Some(max(&depth) - min(&depth)),
            lateral_m: Some(last[1] - first[1]),
            final_yaw_deg: Some(last[5].to_degrees()),
            wall_contact: Some(wall),
            stopped: None,
        });
        trajectories.body.push(rows);
        trajectories.joints.push(joints);
    }
    let report = SwimReport::new(simulator(), primitive, coordination, seconds, results);
    Ok((report, trajectories))
}

/// A CSV cell: empty for a quantity that was not measured.
fn cell(x: f64) -> String {
    if x.is_nan() {
        String::new()
    } else {
        num(x)
    }
}

/// Writes `swim.json`, `trajectory.csv`, `joints.csv` and `trajectory.svg` into `dir`.
pub fn write_outputs(dir: &Path, report: &SwimReport, traj: &Trajectories) -> Result<()> {
    ensure_dir(dir)?;
    write_json(&dir.join("swim.json"), report)?;
    let header: Vec<String> = ["trial", "time", "x", "y", "z", "roll", "pitch", "yaw", "fx", "fz", "my"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let rows = traj.body.iter().enumerate().flat_map(|(i, rows)| {
        rows.iter().map(move |r| {
            let mut v = vec![i.to_string(), num(r.t)];
            v.extend(r.eta.iter().map(|x| cell(*x)));
            v.extend([cell(r.fx), cell(r.fz), cell(r.my)]);
            v
        })
    });
    write_csv(&dir.join("trajectory.csv"), &header, rows)?;
    let mut header = vec!["trial".to_string(), "time".to_string()];
    for what in ["cmd", "meas", "current"] {
        for limb in safeswim_rig::quad::LIMB_NAMES {
            for joint in ["hip", "knee"] {
                header.push(format!("{what}_{}_{joint}", limb.to_lowercase()));
            }
        }
    }
    let rows = traj.joints.iter().enumerate().flat_map(|(i, rows)| {
        rows.iter().map(move |r| {
            let mut v = vec![i.to_string(), num(r.t)];
            for set in [&r.commands, &r.measured, &r.current] {
                v.extend(set.iter().flat_map(|p| [cell(p.hip), cell(p.knee)]));
            }
            v
        })
    });
    write_csv(&dir.join("joints.csv"), &header, rows)?;
    let series = |f: fn(&Row) -> f64| -> Vec<Series> {
        traj.body
            .iter()
            .enumerate()
            .map(|(i, rows)| Series {
                label: format!("trial {i}"),
                color: PALETTE[i % PALETTE.len()],
                points: rows.iter().map(|r| (r.t, f(r))).filter(|p| p.1.is_finite()).collect(),
            })
            .collect()
    };
    let candidates = [
        Panel { title: "Distance along the tank".into(), y_label: "x (m)".into(), series: series(|r| r.eta[0]) },
        Panel { title: "Drift across the tank".into(), y_label: "y (m)".into(), series: series(|r| r.eta[1]) },
        Panel {
            title: "Heave (depth of the centre of buoyancy)".into(),
            y_label: "z (m)".into(),
            series: series(|r| r.eta[2]),
        },
        Panel { title: "Pitch (nose up > 0)".into(), y_label: "deg".into(), series: series(|r| nose_up_deg(&r.eta)) },
        Panel { title: "Yaw".into(), y_label: "deg".into(), series: series(|r| r.eta[5].to_degrees()) },
        Panel { title: "Net propulsor lift".into(), y_label: "Fz (N)".into(), series: series(|r| r.fz) },
    ];
    let panels: Vec<Panel> = candidates.into_iter().filter(|p| p.series.iter().any(|s| s.points.len() > 1)).collect();
    write_panels(&dir.join("trajectory.svg"), "time (s)", &panels)
}

/// The quadruped parameters: the embedded default, or the TOML file the user named.
pub fn load_quad_params(path: Option<&Path>) -> Result<QuadrupedParams> {
    match path {
        None => Ok(QuadrupedParams::default()),
        Some(p) => QuadrupedParams::load(p).map_err(crate::error::LabError::from),
    }
}

/// Runs the trials of `o` on the simulator and writes their files into `o.out` (see
/// [`write_outputs`]); [`rig::RigSwim`] runs them on hardware.
pub fn run(o: &SwimOptions) -> Result<SwimReport> {
    let limb = load_params(o.params.as_deref())?;
    let body = load_quad_params(o.quad_params.as_deref())?;
    let primitive = resolve_primitive(&o.gait, &limb)?;
    let (report, traj) = swim_trials(&primitive, o.coordination, o.trials, o.seconds, o.seed, &limb, &body)?;
    write_outputs(&o.out, &report, &traj)?;
    Ok(report)
}
