//! `safeswim swim --rig FILE`: the trials on the real quadruped.
//!
//! The primitive and the trial length are checked before any port opens; then the servos are
//! pinged, and each trial runs [`QuadRig::run_trial`]. A trial that ends in a safe stop ends the
//! session: what was recorded up to then is written, and the command fails naming the cause.

use super::{resolve_primitive, write_outputs, JointRow, Row, SwimOptions, SwimReport, Trajectories, TrialResult};
use crate::error::{bail, Context, Result};
use crate::inputs::load_params;
use crate::output::write_json;
use safeswim_core::primitive::GaitPrimitive;
use safeswim_rig::devices::ServoInfo;
use safeswim_rig::quad::{check_primitive, QuadRig, QuadRigConfig, TrialRecord};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// What `rig.json` holds: the rig file and each trial's counters.
#[derive(Debug, Serialize)]
struct RigSession<'a> {
    rig_file: String,
    trials: Vec<RigTrial<'a>>,
}

#[derive(Debug, Serialize)]
struct RigTrial<'a> {
    trial: usize,
    stopped: &'a Option<String>,
    distance_source: safeswim_rig::quad::DistanceSource,
    timing: &'a safeswim_rig::timing::LoopReport,
    bus: &'a safeswim_rig::dxl::BusStats,
    supervisor: &'a safeswim_rig::supervisor::SupervisorStats,
    tracker: &'a safeswim_rig::quad::tracker::TrackerStats,
    bus_failures_recovered: u64,
}

/// The simulator's trial record, filled with what the rig measured.
fn result(r: &TrialRecord) -> TrialResult {
    TrialResult {
        seed: r.trial as u64,
        distance_m: r.distance_m,
        mean_fx: None,
        mean_fz: None,
        fz_variance: None,
        pitch_range_deg: None,
        pitch_mean_deg: None,
        heave_excursion_m: None,
        lateral_m: r.lateral_m,
        final_yaw_deg: r.yaw_change_rad.map(f64::to_degrees),
        wall_contact: None,
        stopped: r.stopped.clone(),
    }
}

/// A quadruped rig opened for one `swim --rig` session, its servos pinged, no trial run yet.
pub struct RigSwim {
    rig: QuadRig,
    primitive: GaitPrimitive,
    options: SwimOptions,
    path: PathBuf,
    servos: Vec<ServoInfo>,
}

/// What a `swim --rig` session did; its files are in `out`.
#[derive(Debug, Clone)]
pub struct RigSwimReport {
    /// The trials, in the simulator's report format.
    pub report: SwimReport,
    /// What the rig recorded per trial (its timing and counters included).
    pub records: Vec<TrialRecord>,
    /// The directory the files went to.
    pub out: PathBuf,
}

impl RigSwim {
    /// Checks the gait and the trial settings of `o` against the rig file `path` before any
    /// port opens, then opens the robot and pings its servos.
    pub fn open(o: &SwimOptions, path: &Path) -> Result<Self> {
        let cfg = QuadRigConfig::load(path)?;
        let limb = load_params(o.params.as_deref())?;
        let primitive = resolve_primitive(&o.gait, &limb)?;
        check_primitive(&primitive, cfg.control.rate_hz).with_context(|| format!("gait {}", o.gait))?;
        let outside = (primitive.setpoints.iter())
            .filter(|&&[h, k]| (0..4).any(|i| !cfg.limb_limits(i).contains(safeswim_core::JointPair::new(h, k))))
            .count();
        if outside > 0 {
            tracing::warn!(
                outside,
                of = primitive.len(),
                "set-points of the primitive lie outside a limb's joint limits; the supervisor clamps them there"
            );
        }
        if o.trials == 0 {
            bail!("--trials must be at least 1");
        }
        if !(o.seconds.is_finite() && o.seconds > 0.0) {
            bail!("--seconds must be a positive number, got {}", o.seconds);
        }
        safeswim_rig::signal::install().context("installing the Ctrl-C handler")?;
        let mut rig = QuadRig::open(cfg).with_context(|| format!("opening the quadruped of {}", path.display()))?;
        rig.watch_sigint(true);
        let servos = rig.ping().context("pinging the eight servos")?;
        Ok(RigSwim { rig, primitive, options: o.clone(), path: path.to_path_buf(), servos })
    }

    /// The servos that answered the ping.
    pub fn servos(&self) -> &[ServoInfo] {
        &self.servos
    }

    /// Runs the trials until the first safe stop, closes the rig, and writes the simulator's
    /// files and `rig.json` into the output directory.
    pub fn run(self) -> Result<RigSwimReport> {
        let RigSwim { mut rig, primitive, options: o, path, .. } = self;
        let mut records = Vec::with_capacity(o.trials);
        for i in 0..o.trials {
            tracing::info!(trial = i, seconds = o.seconds, "trial");
            let rec = rig.run_trial(&primitive, o.coordination, o.seconds, i)?;
            let stopped = rec.stopped.is_some();
            records.push(rec);
            if stopped {
                break;
            }
        }
        drop(rig);
        let mut traj = Trajectories::default();
        for r in &records {
            traj.body.push(r.poses.iter().map(|p| Row::planar(p.t_s, p.x, p.y, p.yaw)).collect());
            traj.joints.push(
                r.rows
                    .iter()
                    .map(|row| JointRow {
                        t: row.t_s,
                        commands: row.commands,
                        measured: row.measured.map(|l| l.joints.angle),
                        current: row.measured.map(|l| l.current),
                    })
                    .collect(),
            );
        }
        let report = SwimReport::new(
            format!("rig {}", path.display()),
            &primitive,
            o.coordination,
            o.seconds,
            records.iter().map(result).collect(),
        );
        write_outputs(&o.out, &report, &traj)?;
        let session = RigSession {
            rig_file: path.display().to_string(),
            trials: records
                .iter()
                .map(|r| RigTrial {
                    trial: r.trial,
                    stopped: &r.stopped,
                    distance_source: r.distance_source,
                    timing: &r.timing,
                    bus: &r.bus,
                    supervisor: &r.supervisor,
                    tracker: &r.tracker,
                    bus_failures_recovered: r.bus_failures_recovered,
                })
                .collect(),
        };
        write_json(&o.out.join("rig.json"), &session)?;
        Ok(RigSwimReport { report, records, out: o.out })
    }
}

impl RigSwimReport {
    /// The safe stop that ended the session early, as the error the command fails with.
    pub fn stopped(&self) -> Result<()> {
        if let Some(r) = self.records.iter().find(|r| r.stopped.is_some()) {
            bail!(
                "trial {} ended in a safe stop: {} (what was recorded is in {})",
                r.trial,
                r.stopped.as_deref().unwrap_or_default(),
                self.out.display()
            );
        }
        Ok(())
    }
}
