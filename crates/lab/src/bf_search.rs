//! `safeswim bf-search`: the paper's brute-force search over sinusoidal gaits.
//!
//! Latin Hypercube Sampling over the paper's parameter ranges, every gait simulated on the
//! towing tank in parallel, gaits ranked by time-averaged thrust. The best is the **BF**
//! baseline; among the top gaits, the lowest-lift subset becomes the demonstration set for
//! imitation learning.

use crate::bounds;
use crate::error::{bail, Context, Result};
use crate::inputs::load_params;
use crate::output::{ensure_dir, num, write_csv, write_json};
use crate::progress::Progress;
use rayon::prelude::*;
use safeswim_core::demo::{Demonstration, DemonstrationSet};
use safeswim_core::gait::{GaitSpace, SinusoidalGait, GAIT_PARAMETERS};
use safeswim_core::{Env, EnvError};
use safeswim_rig::RigEnv;
use safeswim_sim::{evaluate_gait, play_gait, run_gait, GaitMetrics, GaitRecord, TowingTankParams};
use serde::Serialize;
use std::collections::HashMap;
use std::path::PathBuf;

/// Which lift statistic picks the demonstrations among the top-thrust gaits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LiftMetric {
    /// Average half-cycle cost |Fz_t + Fz(t − P/2)|: the quantity the constraint bounds.
    Cost,
    /// |mean Fz|.
    MeanLift,
    /// Variance of Fz.
    Variance,
}

/// What the search samples, simulates and keeps.
#[derive(Debug, Clone)]
pub struct BfSearchOptions {
    /// Number of gaits drawn by Latin Hypercube Sampling.
    pub samples: usize,
    /// Simulated duration of each gait (s).
    pub seconds: f64,
    /// Seed of the sampling; gait i also gets sensor-noise seed `seed + i`.
    pub seed: u64,
    /// How many of the highest-thrust gaits are candidates for the demonstration set.
    pub top: usize,
    /// How many of those candidates, lowest lift first, are kept as demonstrations.
    pub demos: usize,
    /// The lift statistic that ranks the candidates.
    pub lift_metric: LiftMetric,
    /// Simulator parameter file; the embedded default when `None`.
    pub params: Option<PathBuf>,
    /// A rig to play the gaits on instead of simulating them.
    pub rig: Option<PathBuf>,
    /// Worker threads (0 = one per core).
    pub threads: usize,
    /// Output directory (created if missing).
    pub out: PathBuf,
}

/// What a search found, beyond the files it wrote.
#[derive(Debug, Clone)]
pub struct BfOutcome {
    /// Gaits simulated (or played) successfully.
    pub simulated: usize,
    /// Control steps per gait.
    pub steps: usize,
    /// Wall time of the simulations (s).
    pub wall_seconds: f64,
    /// The best gait by thrust: the BF baseline.
    pub best: Evaluated,
    /// Demonstrations kept.
    pub demos: usize,
    /// `bf_summary.json` as written.
    pub summary: serde_json::Value,
}

/// One evaluated gait.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Evaluated {
    /// Position in the LHS draw.
    pub index: usize,
    /// Sensor-noise seed of its run.
    pub seed: u64,
    /// The gait.
    pub gait: SinusoidalGait,
    /// Its metrics.
    pub metrics: GaitMetrics,
}

impl LiftMetric {
    fn of(self, m: &GaitMetrics) -> f64 {
        match self {
            LiftMetric::Cost => m.average_cost,
            LiftMetric::MeanLift => m.mean_lift.abs(),
            LiftMetric::Variance => m.lift_variance,
        }
    }
}

/// Minimum, median and maximum of a statistic.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Spread {
    /// Smallest value.
    pub min: f64,
    /// Median.
    pub median: f64,
    /// Largest value.
    pub max: f64,
}

fn spread(mut xs: Vec<f64>) -> Spread {
    xs.sort_by(f64::total_cmp);
    let n = xs.len();
    let median = if n % 2 == 1 { xs[n / 2] } else { 0.5 * (xs[n / 2 - 1] + xs[n / 2]) };
    Spread { min: xs[0], median, max: xs[n - 1] }
}

/// The most gaits one search draws (the paper draws over five thousand).
pub const MAX_SAMPLES: u64 = 1_000_000;

/// Checks `args` before anything is simulated or written: each count and duration in its range,
/// `demos ≤ top ≤ samples`.
pub fn check(args: &BfSearchOptions) -> Result<()> {
    bounds::count_usize("--samples", args.samples, 1..=MAX_SAMPLES)?;
    bounds::duration("--seconds", args.seconds)?;
    bounds::threads("--threads", args.threads)?;
    // The demonstrations are the lowest-lift of the top gaits, which are some of the samples.
    if args.top == 0 || args.top > args.samples {
        bail!("--top must be between 1 and --samples ({}), got {}", args.samples, args.top);
    }
    if args.demos == 0 || args.demos > args.top {
        bail!("--demos must be between 1 and --top ({}), got {}", args.top, args.demos);
    }
    Ok(())
}

/// Simulates every gait in parallel, one `progress` unit each; failed runs are logged and
/// dropped.
pub fn evaluate_all(
    params: &TowingTankParams,
    gaits: &[SinusoidalGait],
    steps: usize,
    seed: u64,
    progress: &dyn Progress,
) -> Vec<Evaluated> {
    progress.start(gaits.len() as u64);
    let results: Vec<Option<Evaluated>> = gaits
        .par_iter()
        .enumerate()
        .map(|(index, gait)| {
            let s = seed.wrapping_add(index as u64);
            let out = match evaluate_gait(params, gait, steps, s) {
                Ok(metrics) => Some(Evaluated { index, seed: s, gait: *gait, metrics }),
                Err(e) => {
                    tracing::warn!(index, error = %e, "gait failed");
                    None
                }
            };
            progress.advance(1);
            out
        })
        .collect();
    progress.finish();
    results.into_iter().flatten().collect()
}

fn ranked_header() -> Vec<String> {
    let mut h: Vec<String> = ["rank", "index", "seed"].iter().map(|s| s.to_string()).collect();
    h.extend(GAIT_PARAMETERS.iter().map(|s| s.to_string()));
    h.extend(
        ["mean_thrust", "mean_lift", "lift_variance", "average_cost", "period_steps", "frequency_hz", "episode_reward"]
            .iter()
            .map(|s| s.to_string()),
    );
    h
}

fn ranked_row(rank: usize, e: &Evaluated) -> Vec<String> {
    let mut r = vec![rank.to_string(), e.index.to_string(), e.seed.to_string()];
    r.extend(e.gait.to_array().iter().map(|v| num(*v)));
    let m = &e.metrics;
    r.extend([
        num(m.mean_thrust),
        num(m.mean_lift),
        num(m.lift_variance),
        num(m.average_cost),
        m.period_steps.to_string(),
        num(m.frequency_hz),
        num(m.episode_reward),
    ]);
    r
}

/// Plays `gait` on the rig for `steps` control steps (fewer if the tank is shorter), through
/// the same player as `safeswim_sim::run_gait` on the simulator.
fn run_gait_on_rig(env: &mut RigEnv, gait: &SinusoidalGait, steps: usize, seed: u64) -> Result<GaitRecord, EnvError> {
    gait.validate().map_err(|e| EnvError::Device(e.to_string()))?;
    let spec = env.spec();
    let limits = spec.limits;
    env.set_episode_steps(steps);
    env.set_phase_clock(gait.freq_hz).map_err(|e| EnvError::Device(e.to_string()))?;
    env.set_reset_pose(limits.clamp(gait.angles(0.0))).map_err(|e| EnvError::Device(e.to_string()))?;
    play_gait(env, gait, seed)
}

/// What the search on the rig returns: the evaluated gaits, their records (kept for the
/// demonstrations), and the rig's control rate and action scale.
struct RigSearch {
    results: Vec<Evaluated>,
    records: HashMap<usize, GaitRecord>,
    rate: f64,
    max_step: f64,
}

/// The search on the rig: gaits in draw order, one carriage run each. A safe stop ends the
/// search with its error after the gaits already played are kept in `bf_rig_partial.csv`.
fn evaluate_on_rig(
    args: &BfSearchOptions,
    rig: &std::path::Path,
    gaits: &[SinusoidalGait],
    steps: usize,
) -> Result<RigSearch> {
    let cfg = crate::rig_env::load_rig(rig)?;
    let mut env =
        crate::rig_env::open_rig(&cfg, cfg.control.phase_clock_hz, cfg.control.reset, Some(&args.out.join("rig-log")))?;
    let (rate, max_step) = (cfg.control.rate_hz, cfg.max_step());
    let mut results = Vec::new();
    let mut records = HashMap::new();
    for (index, gait) in gaits.iter().enumerate() {
        let seed = args.seed.wrapping_add(index as u64);
        let rec = match run_gait_on_rig(&mut env, gait, steps, seed) {
            Ok(r) => r,
            Err(e) => {
                write_csv(
                    &args.out.join("bf_rig_partial.csv"),
                    &ranked_header(),
                    results.iter().enumerate().map(|(i, e)| ranked_row(i + 1, e)),
                )?;
                crate::output::write_json(&args.out.join("rig_report.json"), &env.report())?;
                return Err(crate::error::LabError::from(e).context(format!("gait {index} on the rig")));
            }
        };
        let metrics = rec.metrics(rate, gait.freq_hz);
        tracing::info!(index, thrust = metrics.mean_thrust, cost = metrics.average_cost, "gait played on the rig");
        results.push(Evaluated { index, seed, gait: *gait, metrics });
        records.insert(index, rec);
    }
    crate::output::write_json(&args.out.join("rig_report.json"), &env.report())?;
    Ok(RigSearch { results, records, rate, max_step })
}

/// Runs the search and writes `bf_ranked.csv`, `bf_gait.json`, `demonstrations.json` and
/// `bf_summary.json` into `args.out`; `progress` counts simulated gaits.
pub fn search(args: &BfSearchOptions, progress: &dyn Progress) -> Result<BfOutcome> {
    check(args)?;
    let params = load_params(args.params.as_deref())?;
    let mut rate = params.timing.control_rate_hz as f64;
    let mut max_step = params.action.max_step;
    ensure_dir(&args.out)?;
    let space = GaitSpace::paper();
    let gaits = space.sample_lhs(args.samples, args.seed);
    let started = std::time::Instant::now();
    let mut rig_records = None;
    let mut results = match &args.rig {
        Some(rig) => {
            let steps = (args.seconds * crate::rig_env::load_rig(rig)?.control.rate_hz).round().max(1.0) as usize;
            tracing::info!(samples = args.samples, steps, "brute-force search on the rig");
            let found = evaluate_on_rig(args, rig, &gaits, steps)?;
            (rate, max_step) = (found.rate, found.max_step);
            rig_records = Some(found.records);
            found.results
        }
        None => {
            let steps = (args.seconds * rate).round().max(1.0) as usize;
            let pool =
                rayon::ThreadPoolBuilder::new().num_threads(args.threads).build().context("starting worker threads")?;
            tracing::info!(samples = args.samples, steps, threads = pool.current_num_threads(), "brute-force search");
            pool.install(|| evaluate_all(&params, &gaits, steps, args.seed, progress))
        }
    };
    let steps = (args.seconds * rate).round().max(1.0) as usize;
    let elapsed = started.elapsed().as_secs_f64();
    if results.is_empty() {
        bail!("every gait failed to simulate; see the warnings above");
    }
    // Highest thrust first; ties broken by draw order so the ranking is deterministic.
    results.sort_by(|a, b| b.metrics.mean_thrust.total_cmp(&a.metrics.mean_thrust).then(a.index.cmp(&b.index)));

    write_csv(
        &args.out.join("bf_ranked.csv"),
        &ranked_header(),
        results.iter().enumerate().map(|(i, e)| ranked_row(i + 1, e)),
    )?;
    let best = &results[0];
    write_json(
        &args.out.join("bf_gait.json"),
        &serde_json::json!({ "name": "BF", "rank": 1, "index": best.index, "seed": best.seed,
            "seconds": args.seconds, "samples": args.samples, "gait": best.gait, "metrics": best.metrics }),
    )?;

    let mut candidates: Vec<&Evaluated> = results.iter().take(args.top).collect();
    candidates.sort_by(|a, b| {
        args.lift_metric.of(&a.metrics).total_cmp(&args.lift_metric.of(&b.metrics)).then(a.index.cmp(&b.index))
    });
    let chosen: Vec<&Evaluated> = candidates.into_iter().take(args.demos).collect();
    let demos = chosen
        .iter()
        .map(|e| {
            // On the rig the record of the first run is kept: replaying costs a carriage run.
            let rec = match rig_records.as_mut().and_then(|r| r.remove(&e.index)) {
                Some(r) => r,
                None => run_gait(&params, &e.gait, steps, e.seed)
                    .with_context(|| format!("re-running demonstration gait {}", e.index))?,
            };
            Ok(Demonstration {
                gait: e.gait,
                seed: e.seed,
                mean_thrust: e.metrics.mean_thrust,
                mean_lift: e.metrics.mean_lift,
                lift_variance: e.metrics.lift_variance,
                average_cost: e.metrics.average_cost,
                period_steps: e.metrics.period_steps,
                period: Some(e.metrics.period),
                observations: rec.observations,
                actions: rec.actions,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let set = DemonstrationSet::new(rate, max_step, demos);
    set.save(&args.out.join("demonstrations.json")).context("writing demonstrations")?;

    let summary = serde_json::json!({
        "samples": args.samples, "simulated": results.len(), "failed": args.samples - results.len(),
        "seconds": args.seconds, "seed": args.seed, "wall_seconds": elapsed,
        "space": space, "top": args.top, "demos": args.demos, "lift_metric": args.lift_metric,
        "mean_thrust": spread(results.iter().map(|e| e.metrics.mean_thrust).collect()),
        "average_cost": spread(results.iter().map(|e| e.metrics.average_cost).collect()),
        "lift_variance": spread(results.iter().map(|e| e.metrics.lift_variance).collect()),
        "mean_lift": spread(results.iter().map(|e| e.metrics.mean_lift).collect()),
        "demonstration_indices": chosen.iter().map(|e| e.index).collect::<Vec<_>>(),
    });
    write_json(&args.out.join("bf_summary.json"), &summary)?;

    Ok(BfOutcome {
        simulated: results.len(),
        steps,
        wall_seconds: elapsed,
        best: *best,
        demos: set.demos.len(),
        summary,
    })
}
