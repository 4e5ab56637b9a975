//! `safeswim bf-search`: the paper's brute-force search over sinusoidal gaits.

use crate::bar::Bar;
use anyhow::Result;
use clap::{Args, ValueEnum};
use safeswim_lab::bf_search::{search, BfSearchOptions, LiftMetric};
use std::path::PathBuf;

/// Which lift statistic picks the demonstrations among the top-thrust gaits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LiftArg {
    /// Average half-cycle cost |Fz_t + Fz(t − P/2)|: the quantity the constraint bounds.
    Cost,
    /// |mean Fz|.
    MeanLift,
    /// Variance of Fz.
    Variance,
}

impl From<LiftArg> for LiftMetric {
    fn from(a: LiftArg) -> Self {
        match a {
            LiftArg::Cost => LiftMetric::Cost,
            LiftArg::MeanLift => LiftMetric::MeanLift,
            LiftArg::Variance => LiftMetric::Variance,
        }
    }
}

/// Options of `safeswim bf-search`.
#[derive(Debug, Args)]
pub struct BfSearchArgs {
    /// Number of gaits drawn by Latin Hypercube Sampling (the paper: over five thousand); 1 to
    /// 1 000 000.
    #[arg(long, default_value_t = 5000)]
    pub samples: usize,
    /// Simulated duration of each gait (s): more than 0, at most a day (86 400 s; the environment variable SAFESWIM_MAX_SECONDS sets the limit).
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true)]
    pub seconds: f64,
    /// Seed of the sampling; gait i also gets sensor-noise seed `seed + i`.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// How many of the highest-thrust gaits are candidates for the demonstration set; 1 to
    /// `--samples`.
    #[arg(long, default_value_t = 50)]
    pub top: usize,
    /// How many of those candidates, lowest lift first, are kept as demonstrations; 1 to `--top`.
    #[arg(long, default_value_t = 10)]
    pub demos: usize,
    /// The lift statistic that ranks the candidates.
    #[arg(long, value_enum, default_value_t = LiftArg::Cost)]
    pub lift_metric: LiftArg,
    #[command(flatten)]
    pub params: crate::args::ParamsArg,
    /// Play the gaits on the rig this configuration describes, one after another in real time,
    /// instead of simulating them (each gait is one carriage run; `--seconds` is cut to the tank).
    #[arg(long, value_name = "FILE")]
    pub rig: Option<PathBuf>,
    /// Worker threads (0 = one per core), at most 1024.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Output directory (created if missing).
    #[arg(long, default_value = "runs/bf-search")]
    pub out: PathBuf,
}

/// Runs the command.
pub fn run(args: &BfSearchArgs) -> Result<()> {
    let options = BfSearchOptions {
        samples: args.samples,
        seconds: args.seconds,
        seed: args.seed,
        top: args.top,
        demos: args.demos,
        lift_metric: args.lift_metric.into(),
        params: args.params.params.clone(),
        rig: args.rig.clone(),
        threads: args.threads,
        out: args.out.clone(),
    };
    let bar = Bar::new(true, "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} gaits ({per_sec}, eta {eta})");
    let found = search(&options, &bar)?;
    bar.clear();
    println!(
        "simulated {} gaits × {} steps in {:.1} s ({:.0} control steps/s)",
        found.simulated,
        found.steps,
        found.wall_seconds,
        (found.simulated * found.steps) as f64 / found.wall_seconds
    );
    println!("{:<16} {:>10} {:>10} {:>10}", "", "min", "median", "max");
    for (name, key) in
        [("mean thrust (N)", "mean_thrust"), ("avg cost (N)", "average_cost"), ("lift var (N²)", "lift_variance")]
    {
        let s = &found.summary[key];
        println!(
            "{name:<16} {:>10.4} {:>10.4} {:>10.4}",
            s["min"].as_f64().unwrap_or(f64::NAN),
            s["median"].as_f64().unwrap_or(f64::NAN),
            s["max"].as_f64().unwrap_or(f64::NAN)
        );
    }
    let m = &found.best.metrics;
    println!(
        "BF gait (rank 1): thrust {:.4} N, cost {:.4} N, lift var {:.5} N², reward {:.2}",
        m.mean_thrust, m.average_cost, m.lift_variance, m.episode_reward
    );
    println!("  {}", serde_json::to_string(&found.best.gait)?);
    println!("demonstrations: {} of the top {} by {:?}", found.demos, args.top, options.lift_metric);
    println!("wrote {}/{{bf_ranked.csv, bf_gait.json, demonstrations.json, bf_summary.json}}", args.out.display());
    Ok(())
}
