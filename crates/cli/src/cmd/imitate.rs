//! `safeswim imitate`: behaviour cloning of the policy from the BF demonstrations.

use anyhow::Result;
use clap::Args;
use safeswim_lab::imitate::ImitateOptions;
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
    let options = ImitateOptions {
        demos: args.demos.clone(),
        config: args.config.clone(),
        sets: args.sets.clone(),
        out: args.out.clone(),
    };
    let report = safeswim_lab::imitate::run(&options)?;
    let first = report.bc_loss.first().copied().unwrap_or(f64::NAN);
    let last = report.bc_loss.last().copied().unwrap_or(f64::NAN);
    println!("imitated {} demonstrations ({} steps)", report.demos, report.steps);
    println!("behaviour-cloning loss {first:.4} → {last:.4} over {} epochs", report.bc_loss.len());
    println!("wrote {} and imitation.json", args.out.join("model.ckpt").display());
    Ok(())
}
