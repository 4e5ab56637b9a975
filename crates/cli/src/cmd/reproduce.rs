//! `safeswim reproduce`: every experiment of the paper, in simulation, with a report.

use crate::bar::Bar;
use anyhow::Result;
use clap::Args;
use safeswim_lab::reproduce::{reproduce, ProfileChoice, ReproduceOptions};
use std::path::PathBuf;

/// Options of `safeswim reproduce`.
#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Embedded profile: `paper` (the paper's protocol: 5000 BF gaits, 8 methods × 3 seeds ×
    /// 400 episodes, 3 evaluation rollouts, 2 gaits × 3 quadruped trials per method),
    /// `rigorous` (the same with 10 seeds per method, for confidence intervals that decide) or
    /// `quick` (every stage, a few minutes).
    #[arg(long, default_value = "paper")]
    pub profile: String,
    /// A custom profile (TOML of the same shape as `crates/lab/profiles/paper.toml`); overrides
    /// `--profile`.
    #[arg(long)]
    pub profile_file: Option<PathBuf>,
    /// Output directory; `runs/reproduce/<profile>` when omitted. Re-running into the same
    /// directory skips what is done and resumes what is not.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads for the search and the training runs (0 = one per core), at most 1024.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Simulator parameter file (e.g. the `calibrated.toml` of `safeswim calibrate`) for every
    /// stage that builds a simulator: the search, training, evaluation, gait recording and the
    /// quadruped's limbs. The embedded default when omitted. A copy is kept as `params.toml` in
    /// the output directory, which then refuses other parameters.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Hide progress bars.
    #[arg(long)]
    pub no_progress: bool,
}

/// Runs the command.
pub fn run(args: &ReproduceArgs) -> Result<()> {
    let options = ReproduceOptions {
        profile: match &args.profile_file {
            Some(f) => ProfileChoice::File(f.clone()),
            None => ProfileChoice::Named(args.profile.clone()),
        },
        out: args.out.clone(),
        threads: args.threads,
        params: args.params.clone(),
    };
    let bar = Bar::new(!args.no_progress, "[{elapsed_precise}] {bar:40} {pos}/{len} {msg} (eta {eta})");
    let done = reproduce(&options, &bar)?;
    bar.clear();
    println!("{}", done.table_one);
    println!("report: {}", done.root.join("report.md").display());
    println!("        {}", done.root.join("report.html").display());
    Ok(())
}
