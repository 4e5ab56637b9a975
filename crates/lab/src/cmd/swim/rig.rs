//! `safeswim swim --rig FILE`: the trials on the real quadruped.
//!
//! The primitive and the trial length are checked before any port opens; then the servos are
//! pinged, and each trial runs [`QuadRig::run_trial`]. A trial that ends in a safe stop ends the
//! session: what was recorded up to then is written, and the command fails naming the cause.

use super::{
    print_summary, resolve_primitive, write_outputs, JointRow, Row, SwimArgs, SwimReport, Trajectories, TrialResult,
};
use crate::inputs::load_params;
use crate::output::write_json;
use crate::error::{bail, Context, Result};
use safeswim_rig::quad::{check_primitive, QuadRig, QuadRigConfig, TrialRecord};
use serde::Serialize;
use std::path::Path;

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

/// Runs the trials of `args` on the rig file `path`.
pub fn run(args: &SwimArgs, path: &Path) -> Result<()> {
    let cfg = QuadRigConfig::load(path)?;
    let limb = load_params(args.params.as_deref())?;
    let primitive = resolve_primitive(&args.gait, &limb)?;
    check_primitive(&primitive, cfg.control.rate_hz).with_context(|| format!("gait {}", args.gait))?;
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
    if args.trials == 0 {
        bail!("--trials must be at least 1");
    }
    if !(args.seconds.is_finite() && args.seconds > 0.0) {
        bail!("--seconds must be a positive number, got {}", args.seconds);
    }
    safeswim_rig::signal::install().context("installing the Ctrl-C handler")?;
    let mut rig = QuadRig::open(cfg).with_context(|| format!("opening the quadruped of {}", path.display()))?;
    rig.watch_sigint(true);
    let servos = rig.ping().context("pinging the eight servos")?;
    println!(
        "servos: {}",
        servos.iter().map(|s| format!("{} (model {})", s.id, s.model)).collect::<Vec<_>>().join(", ")
    );
    let mut records = Vec::with_capacity(args.trials);
    for i in 0..args.trials {
        tracing::info!(trial = i, seconds = args.seconds, "trial");
        let rec = rig.run_trial(&primitive, args.coordination, args.seconds, i)?;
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
        args.coordination,
        args.seconds,
        records.iter().map(result).collect(),
    );
    write_outputs(&args.out, &report, &traj)?;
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
    write_json(&args.out.join("rig.json"), &session)?;
    print_summary(&report, &args.out);
    for r in &records {
        let t = &r.timing;
        println!(
            "trial {}: {} periods of {:.0} ms, deadline misses {}, jitter p99 {:.2} ms; bus retries {}; supervisor limited {} of {} goals",
            r.trial, t.periods, t.period_ms, t.deadline_misses, t.jitter_p99_ms, r.bus.retries, r.supervisor.limited, r.supervisor.commands
        );
    }
    if let Some(r) = records.iter().find(|r| r.stopped.is_some()) {
        bail!(
            "trial {} ended in a safe stop: {} (what was recorded is in {})",
            r.trial,
            r.stopped.as_deref().unwrap_or_default(),
            args.out.display()
        );
    }
    Ok(())
}
