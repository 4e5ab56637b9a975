//! `safeswim eval`: a trained model's mean action over several rollouts.

use anyhow::Result;
use clap::Args;
use safeswim_lab::eval::evaluate_run;
use safeswim_learn::constraint::CostSignal;
use std::path::PathBuf;

/// Options of `safeswim eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Run directory written by `safeswim train`.
    pub run_dir: PathBuf,
    /// Evaluation rollouts; 1 to 1 000 000.
    #[arg(long, default_value_t = 3)]
    pub rollouts: usize,
    /// Seed of the evaluation episodes' sensor noise (independent of the training seeds).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Evaluate on the rig this configuration describes instead of the simulator.
    #[arg(long, value_name = "FILE")]
    pub rig: Option<PathBuf>,
}

/// Runs the command.
pub fn run(args: &EvalArgs) -> Result<()> {
    let (info, cfg, report) = evaluate_run(&args.run_dir, args.rollouts, args.seed, args.rig.as_deref())?;
    for (i, r) in report.rollouts.iter().enumerate() {
        println!(
            "rollout {i}: reward {:.3}, average cost {:.4} (H = {})",
            r.episode_reward, r.average_cost, r.cycle_length
        );
    }
    println!(
        "{} ({} seed {}): episode reward {:.2} ± {:.2}, average cost {:.4} ± {:.4}  [cost limit {}]",
        args.run_dir.display(),
        info.algo,
        info.seed,
        report.reward_mean,
        report.reward_std,
        report.cost_mean,
        report.cost_std,
        cfg.cost_limit
    );
    if !report.signal_cost_mean.is_empty() {
        let limits: Vec<(String, f64)> =
            cfg.constraint_set().into_iter().map(|c| (c.signal.name().to_string(), c.limit)).collect();
        let each: Vec<String> = report
            .signal_cost_mean
            .iter()
            .map(|(name, v)| {
                let unit = CostSignal::from_name(name).map_or("", |s| s.unit());
                match limits.iter().find(|(n, _)| n == name) {
                    Some((_, limit)) => format!("{name} {v:.4} {unit} (limit {limit})"),
                    None => format!("{name} {v:.4} {unit}"),
                }
            })
            .collect();
        println!("average cost by signal: {}", each.join(", "));
    }
    Ok(())
}
