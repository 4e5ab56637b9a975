//! `safeswim robustness`: trained policies over a sweep of perturbations.
//!
//! A spec (TOML, [`DEFAULT_SPEC`] embedded) lists axes, each a kind of perturbation with its
//! levels. Every run is evaluated with its mean action, `rollouts` episodes per level, on its own
//! simulator parameters perturbed one axis at a time; per method (runs grouped by preset) and
//! level the report gives the mean reward, the constraint-violation rate (a rollout violates when
//! any active constraint's average cost exceeds its limit), the mean lift cost and its CVaR₀.₉.

use crate::error::{bail, Context, Result};
use crate::learning::make_env;
use crate::output::{ensure_dir, write_json};
use crate::plot::{method_colors, write_panels, Panel, Series};
use crate::progress::Progress;
use crate::report::{Block, Document};
use crate::run_dir::{RunDir, RunInfo};
use rayon::prelude::*;
use safeswim_core::perturb::{Perturbation, Perturbed};
use safeswim_core::stats::cvar;
use safeswim_core::toml_text;
use safeswim_learn::config::PpoConfig;
use safeswim_learn::eval::{evaluate, EvalReport};
use safeswim_learn::model::ModelSnapshot;
use safeswim_sim::calibrate::knob::{self, Knob};
use safeswim_sim::TowingTankParams;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The embedded default sweep.
pub const DEFAULT_SPEC: &str = include_str!("../robustness/default.toml");

/// Which runs a robustness sweep evaluates, over which spec, and where it writes.
#[derive(Debug, Clone)]
pub struct RobustnessOptions {
    /// Run directories (runs of the same preset are pooled).
    pub runs: Vec<PathBuf>,
    /// Sweep spec (TOML); the embedded default when `None`.
    pub spec: Option<PathBuf>,
    /// Output directory.
    pub out: PathBuf,
}

/// What a robustness sweep found.
#[derive(Debug, Clone)]
pub struct RobustnessSummary {
    /// Per method and level of every axis, in (axis, level, method) order.
    pub methods: Vec<MethodLevel>,
    /// Output directory.
    pub out: PathBuf,
}

/// The kinds of perturbation an axis can sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// Ambient current along the tow (m/s), switched on at the level's mean.
    Current,
    /// Dryden turbulence intensity σ/Ū.
    Turbulence,
    /// A `safeswim calibrate` knob (`key`) at the level's value.
    Knob,
    /// Sensor noise × the level (the filter keeps the noise figures it was tuned for).
    SensorNoise,
    /// Observation delay (control steps).
    ObservationDelay,
    /// Action delay (control steps).
    ActionDelay,
    /// Probability that an observation is lost.
    DroppedObservations,
    /// Every knob of a calibration's `fit_report.json` (`report`) at its value and at both ends
    /// of its 95 % interval: one axis per knob.
    Calibration,
}

/// One axis as written in a spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisSpec {
    /// Axis name for tables and plots.
    pub name: String,
    /// What it perturbs.
    pub kind: Kind,
    /// The knob (kind `knob`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub key: Option<String>,
    /// The calibration report (kind `calibration`), relative to the spec file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub report: Option<PathBuf>,
    /// The levels (the first is the reference); `calibration` axes take theirs from the report.
    #[serde(default)]
    pub levels: Vec<f64>,
}

/// A sweep spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// Mean-action rollouts per level and run.
    pub rollouts: usize,
    /// Seed of the evaluation episodes.
    pub seed: u64,
    /// The axes.
    #[serde(rename = "axis")]
    pub axes: Vec<AxisSpec>,
}

/// The part of a calibration report a `calibration` axis reads.
#[derive(Debug, Deserialize)]
struct FitReport {
    knobs: Vec<FitKnob>,
}

#[derive(Debug, Deserialize)]
struct FitKnob {
    key: String,
    value: f64,
    ci95: [f64; 2],
}

impl Spec {
    /// The embedded default sweep ([`DEFAULT_SPEC`]).
    pub fn embedded() -> Result<Spec> {
        Spec::parse(DEFAULT_SPEC, "(embedded default)", Path::new("."))
    }

    /// Parses `text` (from `origin`, whose directory `calibration` reports are relative to) and
    /// expands `calibration` axes; refuses anything malformed.
    pub fn parse(text: &str, origin: &str, dir: &Path) -> Result<Spec> {
        let mut spec: Spec = toml_text::parse(text, origin).context("malformed robustness spec")?;
        if spec.rollouts == 0 {
            bail!("robustness spec {origin}: rollouts must be at least 1");
        }
        if spec.axes.is_empty() {
            bail!("robustness spec {origin}: no [[axis]]");
        }
        let mut axes = Vec::new();
        for a in spec.axes.drain(..) {
            let bad = |reason: String| crate::error::invalid!("robustness spec {origin}, axis {:?}: {reason}", a.name);
            if a.kind == Kind::Calibration {
                let path = dir.join(a.report.as_ref().ok_or_else(|| bad("needs `report`, a fit_report.json".into()))?);
                let text =
                    std::fs::read_to_string(&path).map_err(|e| bad(format!("reading {}: {e}", path.display())))?;
                let fit: FitReport = serde_json::from_str(&text)
                    .map_err(|e| bad(format!("{} is not a fit report: {e}", path.display())))?;
                for k in fit.knobs {
                    axes.push(AxisSpec {
                        name: format!("{} (calibrated ± 95 %)", k.key),
                        kind: Kind::Knob,
                        key: Some(k.key),
                        report: None,
                        levels: vec![k.value, k.ci95[0], k.ci95[1]],
                    });
                }
                continue;
            }
            if a.levels.is_empty() {
                return Err(bad("needs at least one level".into()));
            }
            if let Some(v) = a.levels.iter().find(|v| !v.is_finite()) {
                return Err(bad(format!("level {v} is not a finite number")));
            }
            let whole = a.levels.iter().all(|v| *v >= 0.0 && v.fract() == 0.0);
            match a.kind {
                Kind::ObservationDelay | Kind::ActionDelay if !whole => {
                    return Err(bad("delays are whole numbers of control steps ≥ 0".into()))
                }
                Kind::DroppedObservations if a.levels.iter().any(|p| !(0.0..=1.0).contains(p)) => {
                    return Err(bad("drop probabilities lie in [0, 1]".into()))
                }
                Kind::SensorNoise | Kind::Turbulence if a.levels.iter().any(|v| *v < 0.0) => {
                    return Err(bad("levels must be ≥ 0".into()))
                }
                Kind::Knob if a.key.is_none() => return Err(bad("a knob axis needs `key`".into())),
                _ => {}
            }
            axes.push(a);
        }
        spec.axes = axes;
        Ok(spec)
    }
}

/// The simulator parameters and policy-side perturbation of `axis` at `level`, from `base`.
fn perturbation(base: &TowingTankParams, axis: &AxisSpec, level: f64) -> Result<(TowingTankParams, Perturbation)> {
    let mut p = base.clone();
    let mut q = Perturbation::default();
    match axis.kind {
        Kind::Current => {
            p.flow.current.enabled = true;
            p.flow.current.mean = [level, 0.0];
        }
        Kind::Turbulence => {
            p.flow.turbulence.enabled = true;
            p.flow.turbulence.intensity = level;
        }
        Kind::Knob | Kind::Calibration => {
            let key = axis.key.as_deref().unwrap_or_default();
            let k = Knob::resolve(key, base)?;
            p = knob::apply(base, &[k], &[level])?;
        }
        Kind::SensorNoise => {
            // The filter keeps the noise figures it was tuned with.
            let (filter_f, filter_t) = base.filter_noise();
            p.filter.force_noise_std = Some(filter_f);
            p.filter.torque_noise_std = Some(filter_t);
            p.sensor.force_noise_std = base.sensor.force_noise_std * level;
            p.sensor.torque_noise_std = base.sensor.torque_noise_std * level;
        }
        Kind::ObservationDelay => q.observation_delay = level as usize,
        Kind::ActionDelay => q.action_delay = level as usize,
        Kind::DroppedObservations => q.drop_probability = level,
    }
    p.validate().with_context(|| format!("axis {:?} at level {level}", axis.name))?;
    Ok((p, q))
}

/// One run as the sweep needs it.
struct Run {
    dir: PathBuf,
    /// The method it counts for (its preset unless the caller names another).
    method: String,
    info: RunInfo,
    cfg: PpoConfig,
    params: TowingTankParams,
    model: ModelSnapshot,
}

/// What one run (or, pooled, one method) did at one level of one axis.
#[derive(Debug, Clone, Default, Serialize)]
struct RunLevel {
    #[serde(skip)]
    axis: usize,
    #[serde(skip)]
    level: usize,
    run: String,
    rewards: Vec<f64>,
    costs: Vec<f64>,
    violations: Vec<bool>,
}

/// One method at one level of one axis, pooled over its runs' rollouts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodLevel {
    /// Method (preset, or the caller's label).
    pub method: String,
    /// Axis name.
    pub axis: String,
    /// Level value.
    pub level: f64,
    /// Mean episode reward.
    pub mean_reward: f64,
    /// Fraction of rollouts that broke a constraint.
    pub violation_rate: f64,
    /// Mean average lift cost (N).
    pub mean_cost: f64,
    /// CVaR₀.₉ of the average lift cost (N).
    pub cvar90_cost: f64,
    /// Rollouts pooled.
    pub rollouts: usize,
}

/// Whether a rollout broke any constraint that binds (limit finite), from its signal costs.
fn violates(cfg: &PpoConfig, report: &EvalReport, i: usize) -> bool {
    let r = &report.rollouts[i];
    cfg.constraint_set().iter().filter(|c| c.limit.is_finite()).any(|c| {
        let cost = r.signal_costs.get(c.signal.name()).copied().unwrap_or(r.average_cost);
        cost > c.limit
    })
}

fn load_run(dir: &Path, method: Option<&str>) -> Result<Run> {
    let d = RunDir::at(dir);
    let ctx = || format!("run directory {}", dir.display());
    let info = d.read_info().with_context(ctx)?;
    Ok(Run {
        dir: dir.to_path_buf(),
        method: method.map_or_else(|| info.algo.clone(), str::to_string),
        info,
        cfg: d.read_config().with_context(ctx)?,
        params: d.read_params().with_context(ctx)?,
        model: ModelSnapshot::load(&d.checkpoint()).with_context(|| format!("loading {}", d.checkpoint().display()))?,
    })
}

/// Evaluates `runs` over `spec`, one unit of `progress` per run and level; returns the per-run
/// and per-method results.
fn sweep(runs: &[Run], spec: &Spec, progress: &dyn Progress) -> Result<(Vec<RunLevel>, Vec<MethodLevel>)> {
    // Every level of every axis must make a valid parameter set for every run before anything runs.
    let mut jobs = Vec::new();
    for (ai, axis) in spec.axes.iter().enumerate() {
        for (li, &level) in axis.levels.iter().enumerate() {
            for (ri, run) in runs.iter().enumerate() {
                let (p, q) =
                    perturbation(&run.params, axis, level).with_context(|| format!("run {}", run.dir.display()))?;
                jobs.push((ai, li, ri, p, q));
            }
        }
    }
    progress.start(jobs.len() as u64);
    let results: Vec<RunLevel> = jobs
        .par_iter()
        .map(|(ai, li, ri, p, q)| -> Result<RunLevel> {
            let run = &runs[*ri];
            let env = make_env(p, run.info.phase_clock_hz, run.info.reset_pose)?;
            let mut env = Perturbed::new(env, *q);
            let mut runner = run.model.runner()?;
            let report = evaluate(
                &mut runner,
                &mut env,
                spec.rollouts,
                spec.seed,
                run.cfg.cycle_detection,
                run.cfg.fallback_period_steps,
            )
            .with_context(|| format!("evaluating {} on axis {:?}", run.dir.display(), spec.axes[*ai].name))?;
            progress.advance(1);
            Ok(RunLevel {
                axis: *ai,
                level: *li,
                run: run.dir.display().to_string(),
                rewards: report.rollouts.iter().map(|r| r.episode_reward).collect(),
                costs: report.rollouts.iter().map(|r| r.average_cost).collect(),
                violations: (0..report.rollouts.len()).map(|i| violates(&run.cfg, &report, i)).collect(),
            })
        })
        .collect::<Result<_>>()?;
    progress.finish();
    // Runs of one preset pooled, in (axis, level, method) order.
    let mut pooled: BTreeMap<(usize, usize, String), RunLevel> = BTreeMap::new();
    for (r, job) in results.iter().zip(&jobs) {
        let e = pooled.entry((r.axis, r.level, runs[job.2].method.clone())).or_default();
        e.rewards.extend(&r.rewards);
        e.costs.extend(&r.costs);
        e.violations.extend(&r.violations);
    }
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len().max(1) as f64;
    let methods = pooled
        .into_iter()
        .map(|((ai, li, method), p)| MethodLevel {
            method,
            axis: spec.axes[ai].name.clone(),
            level: spec.axes[ai].levels[li],
            mean_reward: mean(&p.rewards),
            violation_rate: p.violations.iter().filter(|v| **v).count() as f64 / p.violations.len().max(1) as f64,
            mean_cost: mean(&p.costs),
            cvar90_cost: cvar(&p.costs, 0.9),
            rollouts: p.costs.len(),
        })
        .collect();
    Ok((results, methods))
}

/// Sweeps the runs in `dirs`, each counted for the method named beside it, with the
/// evaluations on `progress`; for `reproduce`.
pub fn sweep_runs(dirs: &[(PathBuf, String)], spec: &Spec, progress: &dyn Progress) -> Result<Vec<MethodLevel>> {
    let runs: Vec<Run> = dirs.iter().map(|(d, m)| load_run(d, Some(m))).collect::<Result<_>>()?;
    let (_, methods) = sweep(&runs, spec, progress)?;
    Ok(methods)
}

/// Writes the violation-rate and the reward curves of `methods` to the two files named.
pub fn write_curves(violation: &Path, reward: &Path, spec: &Spec, methods: &[MethodLevel]) -> Result<()> {
    write_panels(violation, "level", &panels(spec, methods, |m| m.violation_rate, "violation rate")?)?;
    write_panels(reward, "level", &panels(spec, methods, |m| m.mean_reward, "reward")?)
}

/// One panel per axis: `metric` against the level, one line per method, each method in its
/// report colour ([`method_colors`]); fails when the methods outnumber the palette.
pub(crate) fn panels(
    spec: &Spec,
    methods: &[MethodLevel],
    metric: fn(&MethodLevel) -> f64,
    y: &str,
) -> Result<Vec<Panel>> {
    let names: Vec<String> = {
        let mut n: Vec<String> = methods.iter().map(|m| m.method.clone()).collect();
        n.sort();
        n.dedup();
        n
    };
    let colors = method_colors(&names).context("robustness curves: one line per method")?;
    Ok(spec
        .axes
        .iter()
        .map(|axis| Panel {
            title: axis.name.clone(),
            y_label: y.to_string(),
            series: names
                .iter()
                .zip(&colors)
                .map(|(name, &color)| {
                    let mut points: Vec<(f64, f64)> = methods
                        .iter()
                        .filter(|m| &m.method == name && m.axis == axis.name)
                        .map(|m| (m.level, metric(m)))
                        .collect();
                    points.sort_by(|a, b| a.0.total_cmp(&b.0));
                    Series { label: name.clone(), color, points }
                })
                .collect(),
        })
        .collect())
}

/// The Markdown/HTML table of the sweep.
pub fn table_blocks(methods: &[serde_json::Value]) -> Vec<Block> {
    let header = ["axis", "level", "method", "violation rate", "mean reward", "mean cost (N)", "CVaR₀.₉ cost (N)"];
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    vec![Block::Table {
        header: header.map(String::from).to_vec(),
        rows: methods
            .iter()
            .map(|m| {
                vec![
                    m["axis"].as_str().unwrap_or_default().to_string(),
                    format!("{}", f(m, "level")),
                    m["method"].as_str().unwrap_or_default().to_string(),
                    format!("{:.2}", f(m, "violation_rate")),
                    format!("{:.1}", f(m, "mean_reward")),
                    format!("{:.3}", f(m, "mean_cost")),
                    format!("{:.3}", f(m, "cvar90_cost")),
                ]
            })
            .collect(),
    }]
}

/// Evaluates the runs of `opts` over its spec, with the evaluations on `progress`, and writes
/// `robustness.{json,md,html}` and the two SVG curves.
pub fn run(opts: &RobustnessOptions, progress: &dyn Progress) -> Result<RobustnessSummary> {
    let spec = match &opts.spec {
        None => Spec::embedded()?,
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            Spec::parse(&text, &p.display().to_string(), p.parent().unwrap_or(Path::new(".")))?
        }
    };
    let runs: Vec<Run> = opts.runs.iter().map(|d| load_run(d, None)).collect::<Result<_>>()?;
    let (per_run, methods) = sweep(&runs, &spec, progress)?;

    ensure_dir(&opts.out)?;
    let per_run: Vec<serde_json::Value> = per_run
        .into_iter()
        .map(|r| {
            serde_json::json!({ "axis": spec.axes[r.axis].name, "level": spec.axes[r.axis].levels[r.level], "run": r.run,
                "rewards": r.rewards, "costs": r.costs, "violations": r.violations })
        })
        .collect();
    let methods_json: Vec<serde_json::Value> =
        methods.iter().map(|m| serde_json::to_value(m).expect("plain data")).collect();
    write_json(
        &opts.out.join("robustness.json"),
        &serde_json::json!({ "spec": spec, "methods": methods_json, "runs": per_run }),
    )?;
    write_curves(&opts.out.join("robustness_violation.svg"), &opts.out.join("robustness_reward.svg"), &spec, &methods)?;
    let mut doc = Document::new("Robustness of the trained policies");
    doc.push(Block::Para(format!(
        "{} runs, {} mean-action rollouts per level; a rollout violates when any constraint's average cost exceeds its limit.",
        runs.len(),
        spec.rollouts
    )));
    for b in table_blocks(&methods_json) {
        doc.push(b);
    }
    doc.push(Block::Figure {
        file: "robustness_violation.svg".into(),
        caption: "Violation rate per axis and level.".into(),
    });
    doc.push(Block::Figure {
        file: "robustness_reward.svg".into(),
        caption: "Mean episode reward per axis and level.".into(),
    });
    doc.write(&opts.out, "robustness")?;
    Ok(RobustnessSummary { methods, out: opts.out.clone() })
}
