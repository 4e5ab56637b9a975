//! `safeswim pid-plant`: measure how the episode cost answers λ and size the PID gains to it
//! ([`safeswim_learn::pid_design`] states the procedure).
//!
//! It trains the method with λ held fixed at two levels on the given seeds (as a local sweep
//! into `OUT/lambda-<λ>-s<seed>/`; finished runs are kept, so a rerun only analyses), then fits
//! the plant, measures the noise and prints the gains and the training margin, also written to
//! `OUT/plant.json`. On a rig, train the same runs there first (`safeswim train --rig RIG
//! --set pid.kp=0 --set pid.ki=0 --set pid.kd=0 --set pid.lambda_init=<λ> --out
//! OUT/lambda-<λ>-s<seed>`); the command then finds them finished and only analyses them.

use crate::error::{bail, Context, Result};
use crate::output::{ensure_dir, write_json};
use crate::progress::Progress;
use crate::run_dir::RunDir;
use crate::sweep::manifest::{Base, Group, ManifestFile, Sweep, SWEEP_DIR};
use crate::train::StartFiles;
use safeswim_learn::pid::PidConfig;
use safeswim_learn::pid_design::{design, fit_fopdt, pooled_sd, white_noise_sd, Design};
use safeswim_learn::preset::Preset;
use serde::Serialize;
use std::path::PathBuf;

/// Periodic evaluations at the end of each run whose spread sizes the margin.
pub const LAST_EVALS: usize = 5;

/// What a plant measurement trains and where.
#[derive(Debug, Clone)]
pub struct PidPlantOptions {
    /// Method whose plant is measured (a Lagrangian preset).
    pub preset: Preset,
    /// The two fixed multipliers λ_lo < λ_hi.
    pub lambdas: Vec<f64>,
    /// Training seeds; each is run at both levels.
    pub seeds: Vec<u64>,
    /// Episodes per run.
    pub episodes: u64,
    /// More learner overrides for every run, after the fixed λ.
    pub sets: Vec<String>,
    /// Simulator parameters, demonstrations and imitation model of every run.
    pub start: StartFiles,
    /// Output directory (runs and `plant.json`).
    pub out: PathBuf,
    /// Worker threads (0 = one per core).
    pub threads: usize,
}

/// What `plant.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct PlantReport {
    /// The method measured.
    pub algo: String,
    /// The two λ levels.
    pub lambdas: [f64; 2],
    /// The seeds run at each level.
    pub seeds: Vec<u64>,
    /// Episodes per run.
    pub episodes: u64,
    /// Mean training cost over the last quarter, per level (N).
    pub steady_cost: [f64; 2],
    /// The mean-action evaluation cost over each run's last evaluations, per level (N).
    pub steady_eval_cost: [f64; 2],
    /// The fitted plant and the gains sized to it.
    pub design: Design,
}

fn run_dir_name(lambda: f64, seed: impl std::fmt::Display) -> String {
    format!("lambda-{lambda}-s{seed}")
}

/// Trains the runs (skipping finished ones), fits the plant and sizes the gains; writes
/// `OUT/plant.json` and returns it. `progress` counts the episodes trained.
pub fn measure(args: &PidPlantOptions, progress: &dyn Progress) -> Result<PlantReport> {
    let preset = args.preset;
    // Fewer episodes leave too short a record for the step response's fit.
    crate::bounds::count("--episodes", args.episodes, 16..=safeswim_learn::config::MAX_EPISODES)?;
    crate::bounds::threads("--threads", args.threads)?;
    let &[lo, hi] = args.lambdas.as_slice() else {
        bail!("--lambdas takes exactly two values, λ_lo,λ_hi (got {})", args.lambdas.len());
    };
    if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo < hi && hi <= 100.0) {
        bail!("--lambdas: need 0 ≤ λ_lo < λ_hi ≤ 100 (got {lo}, {hi})");
    }
    if args.seeds.is_empty() {
        bail!("--seeds: give at least one seed");
    }
    ensure_dir(&args.out)?;
    let root = std::path::absolute(&args.out).context("resolving the output directory")?;
    let abs = |p: &PathBuf| std::path::absolute(p).with_context(|| format!("resolving {}", p.display()));
    let seeds = toml::Value::Array(args.seeds.iter().map(|&s| toml::Value::Integer(s as i64)).collect());
    let groups = [lo, hi]
        .iter()
        .map(|&l| Group {
            name: format!("lambda-{l}"),
            dir: Some(run_dir_name(l, "{seed}")),
            sets: [
                "pid.kp=0".to_string(),
                "pid.ki=0".into(),
                "pid.kd=0".into(),
                format!("pid.lambda_init={l}"),
                format!("pid.lambda_max={}", l.max(PidConfig::default().lambda_max.unwrap_or(l))),
            ]
            .into_iter()
            .chain(args.sets.iter().cloned())
            .collect(),
            axes: [("seed".to_string(), seeds.clone())].into(),
            ..Group::default()
        })
        .collect();
    let file = ManifestFile {
        name: Some("pid-plant".into()),
        out: Some(root.clone()),
        base: Base {
            preset: Some(preset.name().into()),
            episodes: Some(args.episodes),
            params: args.start.params.as_ref().map(abs).transpose()?,
            demos: Some(abs(&args.start.demos)?),
            il: Some(abs(&args.start.il)?),
            ..Base::default()
        },
        group: groups,
        ..ManifestFile::default()
    };
    let sweep = Sweep::resolve(file, &root.join(SWEEP_DIR).join("manifest.toml"))?;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(args.threads).build().context("starting worker threads")?;
    let failures = crate::sweep::task::run_local(&sweep, &pool, progress)?;
    if !failures.is_empty() {
        let lines: Vec<String> = failures.into_iter().map(|(_, e)| e).collect();
        bail!("{} run(s) failed:\n  {}", lines.len(), lines.join("\n  "));
    }

    // Per level and seed: the training cost and the periodic evaluations' costs.
    let n = args.episodes as usize;
    let mut costs = [Vec::new(), Vec::new()];
    let mut evals = [Vec::new(), Vec::new()];
    for (i, &l) in [lo, hi].iter().enumerate() {
        for &seed in &args.seeds {
            let dir = RunDir::at(&root.join(run_dir_name(l, seed)));
            let log = dir.read_progress(n)?;
            let cost = log.require("Metrics/EpAvgCost")?;
            if cost.len() < n {
                bail!("{}: {} of {n} episodes logged", dir.root().display(), cost.len());
            }
            let ev: Vec<f64> = log.require("Eval/EpAvgCost")?.into_iter().filter(|v| v.is_finite()).collect();
            costs[i].push(cost);
            evals[i].push(ev[ev.len().saturating_sub(LAST_EVALS)..].to_vec());
        }
    }
    let mean_over_seeds = |runs: &[Vec<f64>], k: usize| runs.iter().map(|r| r[k]).sum::<f64>() / runs.len() as f64;
    let diff: Vec<f64> = (0..n).map(|k| mean_over_seeds(&costs[1], k) - mean_over_seeds(&costs[0], k)).collect();
    let plant = fit_fopdt(&diff, hi - lo).context("the cost difference is too short to fit")?;
    let second_halves: Vec<f64> =
        costs.iter().flatten().map(|c| white_noise_sd(&c[n / 2..])).filter(|v| v.is_finite()).collect();
    let noise_sd = (second_halves.iter().map(|s| s * s).sum::<f64>() / second_halves.len().max(1) as f64).sqrt();
    let all_evals: Vec<Vec<f64>> = evals.iter().flatten().cloned().collect();
    let eval_spread = pooled_sd(&all_evals);
    let d = PidConfig::default();
    let Some(gains) = design(plant, noise_sd, eval_spread, d.alpha_p, d.alpha_d, d.d_delay) else {
        bail!(
            "the cost does not fall as λ rises (gain {:+.4} N per unit λ): no PID can hold it at a limit; \
             check the levels or the runs",
            plant.gain
        );
    };
    let quarter = |runs: &[Vec<f64>]| {
        let v: Vec<f64> = runs.iter().flat_map(|r| r[n - n / 4..].to_vec()).collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let mean_eval = |runs: &[Vec<f64>]| {
        let v: Vec<f64> = runs.iter().flatten().copied().collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let report = PlantReport {
        algo: preset.name().into(),
        lambdas: [lo, hi],
        seeds: args.seeds.clone(),
        episodes: args.episodes,
        steady_cost: [quarter(&costs[0]), quarter(&costs[1])],
        steady_eval_cost: [mean_eval(&evals[0]), mean_eval(&evals[1])],
        design: gains.clone(),
    };
    write_json(&root.join("plant.json"), &report)?;
    Ok(report)
}
