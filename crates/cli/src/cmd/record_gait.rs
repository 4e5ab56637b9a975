//! `safeswim record-gait`: turn a trained policy (or a sinusoid) into a gait primitive.

use anyhow::Result;
use clap::Args;
use safeswim_lab::record_gait::{record, RecordSource};
use std::path::PathBuf;

/// Options of `safeswim record-gait`.
#[derive(Debug, Args)]
pub struct RecordGaitArgs {
    /// Run directory of `safeswim train` whose policy is recorded.
    #[arg(required_unless_present = "gait", conflicts_with = "gait")]
    pub run_dir: Option<PathBuf>,
    /// Record a sinusoid instead: a gait file (e.g. `bf_gait.json`) or an inline gait as `sim
    /// --gait` takes it.
    #[arg(long)]
    pub gait: Option<String>,
    /// Seed of the recording episode's sensor noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Simulator parameters for `--gait` (their joint limits clamp the sinusoid).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Output file; `RUN_DIR/gait_primitive.json` or `gait_primitive.json` when omitted.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs the command.
pub fn run(args: &RecordGaitArgs) -> Result<()> {
    let source = match (&args.run_dir, &args.gait) {
        (Some(dir), None) => RecordSource::Run { dir: dir.clone(), seed: args.seed },
        (None, Some(g)) => RecordSource::Sinusoid { gait: g.clone(), params: args.params.clone() },
        _ => anyhow::bail!("give either a run directory or --gait"),
    };
    let (primitive, out) = record(&source, args.out.as_deref())?;
    println!(
        "cycle of {:.3} s ({} set-points, closure error {:.4} rad) from {}",
        primitive.period_s,
        primitive.len(),
        primitive.closure_error_rad,
        primitive.source
    );
    println!("wrote {}", out.display());
    Ok(())
}
