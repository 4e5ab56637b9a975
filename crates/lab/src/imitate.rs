//! `safeswim imitate`: behaviour cloning of the policy from the BF demonstrations.

use crate::error::{Context, Result};
use crate::learning::{load_config, load_demos};
use crate::output::{ensure_dir, write_json};
use safeswim_learn::imitation::{imitate, ImitationReport};
use std::path::PathBuf;

/// What to imitate and where to write the model.
#[derive(Debug, Clone)]
pub struct ImitateOptions {
    /// Demonstration file written by `bf-search`.
    pub demos: PathBuf,
    /// Learner configuration (TOML); the documented defaults when `None`.
    pub config: Option<PathBuf>,
    /// `KEY=VALUE` overrides of the configuration.
    pub sets: Vec<String>,
    /// Output directory: `model.ckpt` and `imitation.json`.
    pub out: PathBuf,
}

/// Behaviour-clones the policy (and pre-fits the critics) on the demonstrations; writes
/// `OUT/model.ckpt` and `OUT/imitation.json` and returns the report.
pub fn run(args: &ImitateOptions) -> Result<ImitationReport> {
    let cfg = load_config(args.config.as_deref(), &args.sets)?;
    let demos = load_demos(&args.demos)?;
    ensure_dir(&args.out)?;
    tracing::info!(demos = demos.demos.len(), steps = demos.total_steps(), "behaviour cloning");
    let (model, report) = imitate(&demos, &cfg).context("imitation learning failed")?;
    let path = args.out.join("model.ckpt");
    model.save(&path, serde_json::json!({ "imitation": report })).context("saving the imitation model")?;
    write_json(&args.out.join("imitation.json"), &report)?;
    Ok(report)
}
