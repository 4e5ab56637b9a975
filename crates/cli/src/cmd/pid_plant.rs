//! `safeswim pid-plant`: measure how the episode cost answers λ and size the PID gains to it.

use crate::bar::Bar;
use crate::cmd::train::StartArgs;
use anyhow::Result;
use clap::Args;
use safeswim_lab::pid_plant::{measure, PidPlantOptions, LAST_EVALS};
use safeswim_learn::preset::Preset;
use std::path::PathBuf;

/// Options of `safeswim pid-plant`.
#[derive(Debug, Args)]
pub struct PidPlantArgs {
    /// Method whose plant is measured (a Lagrangian preset).
    #[arg(long, value_enum, default_value_t = Preset::CppoPid)]
    pub algo: Preset,
    /// The two fixed multipliers λ_lo, λ_hi (comma-separated): a small step around the λ the
    /// controller works at, so that the response is the plant's small-signal one.
    #[arg(long, value_delimiter = ',', default_values_t = vec![1.0, 1.5])]
    pub lambdas: Vec<f64>,
    /// Training seeds; each is run at both levels. Ten by default: two three-seed measurements
    /// of nearly the same plant gave gains 3.5 times apart (docs/decisions.md, "PID gains sized
    /// to the plant"), so three seeds do not pin the fit down.
    #[arg(long, value_delimiter = ',', default_values_t = vec![0, 1, 2, 3, 4, 5, 6, 7, 8, 9])]
    pub seeds: Vec<u64>,
    /// Episodes per run; 16 (the fit's shortest record) to 1 000 000.
    #[arg(long, default_value_t = 400)]
    pub episodes: u64,
    /// More learner overrides (`--set` syntax) for every run, after the fixed λ.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Simulator parameters, demonstrations and imitation model of every run.
    #[command(flatten)]
    pub start: StartArgs,
    /// Output directory (runs and `plant.json`).
    #[arg(long, default_value = "runs/pid-plant")]
    pub out: PathBuf,
    /// Worker threads (0 = one per core), at most 1024.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Hide progress bars.
    #[arg(long)]
    pub no_progress: bool,
}

/// Runs the command.
pub fn run(args: &PidPlantArgs) -> Result<()> {
    let options = PidPlantOptions {
        preset: args.algo,
        lambdas: args.lambdas.clone(),
        seeds: args.seeds.clone(),
        episodes: args.episodes,
        sets: args.sets.clone(),
        start: args.start.files(),
        out: args.out.clone(),
        threads: args.threads,
    };
    let bar = Bar::new(!args.no_progress, crate::bar::SWEEP_EPISODES);
    let report = measure(&options, &bar)?;
    bar.clear();
    let (gains, p, [lo, hi]) = (&report.design, &report.design.plant, report.lambdas);
    println!(
        "plant of {} between λ = {lo} and {hi} ({} seeds, {} episodes):",
        report.algo,
        args.seeds.len(),
        args.episodes
    );
    println!(
        "  steady training cost {:.4} / {:.4} N; gain K = {:+.4} N per unit λ, lag T = {:.1}, delay θ = {:.0} episodes (RMS residual {:.4} N)",
        report.steady_cost[0], report.steady_cost[1], p.gain, p.lag, p.delay, p.rms_residual
    );
    println!(
        "  noise: σ = {:.4} N episode to episode; spread of the last {LAST_EVALS} evaluations s = {:.4} N",
        gains.noise_sd, gains.eval_spread
    );
    println!(
        "gains (SIMC, τ_c = θ' = {:.1} with the EMA's lag {:.1}, τ_I = {:.1}): λ jitter from the noise ≈ {:.3}",
        gains.tau_c, gains.filter_lag, gains.tau_i, gains.lambda_jitter
    );
    println!(
        "[pid]\nkp = {:.3}\nki = {:.4}\nkd = {:.3}\n# training margin δ = s\nmargin = {:.4}",
        gains.kp, gains.ki, gains.kd, gains.margin
    );
    println!("written: {}", std::path::absolute(&args.out)?.join("plant.json").display());
    Ok(())
}
