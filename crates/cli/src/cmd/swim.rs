//! `safeswim swim`, on the simulator or (`--rig FILE`) on the real quadruped.

use crate::args::ParamsArg;
use anyhow::Result;
use clap::Args;
use safeswim_core::primitive::Coordination;
use safeswim_lab::swim::rig::RigSwim;
use safeswim_lab::swim::{self, SwimOptions, SwimReport};
use std::path::{Path, PathBuf};

/// Options of `safeswim swim`.
#[derive(Debug, Args)]
pub struct SwimArgs {
    /// The gait: a gait primitive (`record-gait`), or a sinusoid (a gait file such as
    /// `bf_gait.json`, or an inline gait as `sim --gait` takes it), which is sampled over one
    /// period.
    #[arg(long)]
    pub gait: String,
    /// Free-swimming trials, each from a differently seeded start disturbance; 1 to 1 000 000.
    #[arg(long, default_value_t = 3)]
    pub trials: usize,
    /// Duration of each trial (s): more than 0, at most a day (86 400 s; the environment variable SAFESWIM_MAX_SECONDS sets the limit).
    #[arg(long, default_value_t = 6.0, allow_negative_numbers = true)]
    pub seconds: f64,
    /// Seed of trial 0; trial i uses seed + i (simulator only).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Swim on the real quadruped this rig file describes (`crates/rig/examples/quadruped.toml`)
    /// instead of the simulator: per trial the servos ramp to the primitive's start pose, hold,
    /// wait for the release, play the primitive and stop as the file says, every goal through
    /// the safety supervisor. The distance comes from the tracker feed or the operator.
    #[arg(long)]
    pub rig: Option<PathBuf>,
    /// Timing of the diagonal pairs: half-cycle (the paper's) or in-phase.
    #[arg(long, default_value = "half-cycle")]
    pub coordination: Coordination,
    // The limb's parameters: the towing tank's file.
    #[command(flatten)]
    pub params: ParamsArg,
    /// Quadruped body and tank parameters (TOML); the embedded default when omitted
    /// (simulator only).
    #[arg(long)]
    pub quad_params: Option<PathBuf>,
    /// Output directory (created if missing).
    #[arg(long, default_value = "runs/swim")]
    pub out: PathBuf,
}

impl SwimArgs {
    /// The lab's options for these arguments (`--rig` aside).
    pub fn options(&self) -> SwimOptions {
        SwimOptions {
            gait: self.gait.clone(),
            trials: self.trials,
            seconds: self.seconds,
            seed: self.seed,
            coordination: self.coordination,
            params: self.params.params.clone(),
            quad_params: self.quad_params.clone(),
            out: self.out.clone(),
        }
    }
}

/// Runs the command.
pub fn run(args: &SwimArgs) -> Result<()> {
    let o = args.options();
    match &args.rig {
        Some(path) => on_rig(&o, path),
        None => {
            let report = swim::run(&o)?;
            print_summary(&report, &o.out);
            Ok(())
        }
    }
}

/// The trials on hardware: the servos that answered, then the summary and each trial's loop
/// counters; a safe stop fails the command after everything is written and printed.
fn on_rig(o: &SwimOptions, path: &Path) -> Result<()> {
    let session = RigSwim::open(o, path)?;
    println!(
        "servos: {}",
        session.servos().iter().map(|s| format!("{} (model {})", s.id, s.model)).collect::<Vec<_>>().join(", ")
    );
    let done = session.run()?;
    print_summary(&done.report, &done.out);
    for r in &done.records {
        let t = &r.timing;
        println!(
            "trial {}: {} periods of {:.0} ms, deadline misses {}, jitter p99 {:.2} ms; bus retries {}; supervisor limited {} of {} goals",
            r.trial, t.periods, t.period_ms, t.deadline_misses, t.jitter_p99_ms, r.bus.retries, r.supervisor.limited, r.supervisor.commands
        );
    }
    done.stopped()?;
    Ok(())
}

/// One line per trial and the summary, as both the simulator and the rig print them.
fn print_summary(report: &SwimReport, out: &Path) {
    let opt = |v: Option<f64>, digits: usize, unit: &str| match v {
        Some(x) => format!("{x:.digits$} {unit}"),
        None => "—".into(),
    };
    for (i, t) in report.trials.iter().enumerate() {
        let mut line = format!("trial {i}: distance {}", opt(t.distance_m, 3, "m"));
        if t.mean_fx.is_some() {
            line += &format!(
                ", mean Fx {}, mean Fz {}, Fz var {}",
                opt(t.mean_fx, 3, "N"),
                opt(t.mean_fz, 3, "N"),
                opt(t.fz_variance, 4, "N²")
            );
        }
        if let Some([lo, hi]) = t.pitch_range_deg {
            line += &format!(", pitch {lo:.1}..{hi:.1}°");
        }
        if let Some(h) = t.heave_excursion_m {
            line += &format!(", heave {h:.3} m");
        }
        if let Some(y) = t.lateral_m {
            line += &format!(", drift {y:+.3} m");
        }
        if t.wall_contact == Some(true) {
            line += " (touched a wall)";
        }
        if let Some(why) = &t.stopped {
            line += &format!(" — stopped safely: {why}");
        }
        println!("{line}");
    }
    let d = match report.distance {
        Some([m, s]) => format!("distance {m:.3} ± {s:.3} m"),
        None => "distance not measured".into(),
    };
    println!(
        "{} ({:.2} s cycle, {:?}, {}): {d} in {} s",
        report.gait_source, report.period_s, report.coordination, report.source, report.seconds
    );
    println!("wrote {}/{{swim.json, trajectory.csv, joints.csv, trajectory.svg}}", out.display());
}
