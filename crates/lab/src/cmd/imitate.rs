//! `safeswim imitate`: behaviour cloning of the policy from the BF demonstrations.

use crate::cmd::learning::{load_config, load_demos};
use crate::output::{ensure_dir, write_json};
use crate::error::{Context, Result};
use clap::Args;
use safeswim_learn::imitation::imitate;
use std::path::PathBuf;

/// Options of `safeswim imitate`.
#[derive(Debug, Args)]
pub struct ImitateArgs {
    /// Demonstration file written by `bf-search`.
    #[arg(long, default_value = "runs/bf-search/demonstrations.json")]
    pub demos: PathBuf,
    /// Learner configuration (TOML); the documented defaults when omitted. Its network, window,
    /// normaliser, seed and `[imitation]` table apply.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override a configuration value, e.g. `--set imitation.epochs=50` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Output directory: `model.ckpt` (the initial checkpoint of every IL-initialised preset)
    /// and `imitation.json`.
    #[arg(long, default_value = "runs/il")]
    pub out: PathBuf,
}

/// Runs the command.
pub fn run(args: &ImitateArgs) -> Result<()> {
    let cfg = load_config(args.config.as_deref(), &args.sets)?;
    let demos = load_demos(&args.demos)?;
    ensure_dir(&args.out)?;
    tracing::info!(demos = demos.demos.len(), steps = demos.total_steps(), "behaviour cloning");
    let (model, report) = imitate(&demos, &cfg).context("imitation learning failed")?;
    let path = args.out.join("model.ckpt");
    model.save(&path, serde_json::json!({ "imitation": report })).context("saving the imitation model")?;
    write_json(&args.out.join("imitation.json"), &report)?;
    let first = report.bc_loss.first().copied().unwrap_or(f64::NAN);
    let last = report.bc_loss.last().copied().unwrap_or(f64::NAN);
    println!("imitated {} demonstrations ({} steps)", report.demos, report.steps);
    println!("behaviour-cloning loss {first:.4} → {last:.4} over {} epochs", report.bc_loss.len());
    println!("wrote {} and imitation.json", path.display());
    Ok(())
}
