//! `safeswim robustness`: trained policies over a sweep of perturbations.

use crate::args::OutArg;
use crate::bar::Bar;
use anyhow::Result;
use clap::Args;
use safeswim_lab::robustness::{self, RobustnessOptions};
use std::path::PathBuf;

/// Where `robustness` writes without `--out`.
const DEFAULT_OUT: &str = "runs/robustness";

/// Options of `safeswim robustness`.
#[derive(Debug, Args)]
pub struct RobustnessArgs {
    /// Run directories written by `safeswim train` (runs of the same preset are pooled).
    #[arg(required = true, num_args = 1..)]
    pub runs: Vec<PathBuf>,
    /// Sweep spec (TOML; see `crates/lab/robustness/default.toml`); the embedded default when
    /// omitted.
    #[arg(long)]
    pub spec: Option<PathBuf>,
    /// Output directory (`runs/robustness` when omitted): robustness.json,
    /// robustness.md/.html, robustness_violation.svg, robustness_reward.svg.
    #[command(flatten)]
    pub out: OutArg,
    /// No progress bar.
    #[arg(long)]
    pub no_progress: bool,
}

impl RobustnessArgs {
    /// The lab's options for these arguments.
    pub fn options(&self) -> RobustnessOptions {
        RobustnessOptions {
            runs: self.runs.clone(),
            spec: self.spec.clone(),
            out: self.out.out.clone().unwrap_or_else(|| PathBuf::from(DEFAULT_OUT)),
        }
    }
}

/// Runs the command.
pub fn run(args: &RobustnessArgs) -> Result<()> {
    let bar = Bar::new(!args.no_progress, "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} evaluations (eta {eta})");
    let s = robustness::run(&args.options(), &bar)?;
    bar.clear();
    for m in &s.methods {
        println!(
            "{:<24} {:>8} {:<14} violation {:.2}  reward {:>7.1}  cost {:.3}  CVaR0.9 {:.3}",
            m.axis, m.level, m.method, m.violation_rate, m.mean_reward, m.mean_cost, m.cvar90_cost
        );
    }
    println!("wrote {}/robustness.{{json,md,html}} and two SVG figures", s.out.display());
    Ok(())
}
