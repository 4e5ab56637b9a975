//! `safeswim reproduce`: every experiment of the paper, in simulation, with a report.
//!
//! Stages, each skipped when its outputs are already there (so an interrupted reproduction
//! resumes, and training runs continue from their last checkpoint):
//!
//! 1. brute-force search → BF gait and demonstrations (`bf/`);
//! 2. imitation learning (`il/model.ckpt`);
//! 3. every preset × seed trained in parallel (`train/<preset>-s<seed>/`);
//! 4. evaluation in inference mode (`eval.json` per run, `bf_eval.json` for BF) → Table I;
//! 5. gait transfer: the best seeds of each method recorded as gait primitives (`gaits/`);
//! 6. free-swimming quadruped trials of every primitive (`swim/`);
//! 7. figures (`figures/`), every run's cycle against its recorded gait (`cycles.json`),
//!    `report.md` and the self-contained `report.html`.

mod claims;
mod cycles;
mod figures;
mod late;
mod learner;
mod paper;
pub mod profile;
mod robust;
mod settle;
mod study;
pub(crate) mod summary;

use crate::bf_search::{self, BfSearchOptions, LiftMetric};
use crate::error::{bail, Context, Result};
use crate::eval::cached_evaluation;
use crate::imitate::{self, ImitateOptions};
use crate::output::{ensure_dir, write_json};
use crate::progress::Progress;
use crate::record_gait::{record_run, record_sinusoid};
use crate::robustness;
use crate::run_dir::RunDir;
use crate::sweep::manifest::Sweep;
use crate::swim::{swim_trials, write_outputs, SwimReport};
use profile::Profile;
use safeswim_core::gait::{SinusoidalGait, GAIT_PARAMETERS};
use safeswim_core::io::write_atomic;
use safeswim_core::primitive::{Coordination, GaitPrimitive};
use safeswim_learn::eval::EvalReport;
use safeswim_learn::preset::Preset;
use safeswim_sim::{evaluate_gait, QuadrupedParams, TowingTankParams};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;
use summary::{GaitEntry, MethodEval, Results};

/// Which profile a reproduction follows.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ProfileChoice {
    /// An embedded profile: `paper`, `rigorous` or `quick`.
    Named(String),
    /// A profile file of the same shape as `crates/lab/profiles/paper.toml`.
    File(PathBuf),
}

/// What `safeswim reproduce` and `safeswim.reproduce` take.
#[derive(Debug, Clone)]
pub struct ReproduceOptions {
    /// The profile.
    pub profile: ProfileChoice,
    /// Output directory; `runs/reproduce/<profile>` when `None`. A rerun resumes.
    pub out: Option<PathBuf>,
    /// Worker threads for the search and the training runs (0 = one per core).
    pub threads: usize,
    /// Simulator parameter file for every stage; the embedded default when `None`.
    pub params: Option<PathBuf>,
}

/// Where a reproduction wrote its report, and its Table I as text.
#[derive(Debug, Clone)]
pub struct ReproduceOutcome {
    /// The output directory.
    pub root: PathBuf,
    /// Table I, as the terminal shows it.
    pub table_one: String,
}

/// Wall time of each stage, summed over every invocation that worked on this directory.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Timings {
    /// (stage, seconds) in stage order.
    pub stages: Vec<(String, f64)>,
}

impl Timings {
    fn add(&mut self, stage: &str, seconds: f64) {
        match self.stages.iter_mut().find(|(s, _)| s == stage) {
            Some((_, t)) => *t += seconds,
            None => self.stages.push((stage.to_string(), seconds)),
        }
    }

    /// Total seconds.
    pub fn total(&self) -> f64 {
        self.stages.iter().map(|(_, t)| t).sum()
    }
}

/// Paths of a reproduction directory.
pub struct Layout {
    root: PathBuf,
}

impl Layout {
    /// The simulator parameters every stage uses.
    fn params(&self) -> PathBuf {
        self.root.join("params.toml")
    }
    fn bf(&self) -> PathBuf {
        self.root.join("bf")
    }
    fn demos(&self) -> PathBuf {
        self.bf().join("demonstrations.json")
    }
    fn il(&self) -> PathBuf {
        self.root.join("il")
    }
    fn il_model(&self) -> PathBuf {
        self.il().join("model.ckpt")
    }
    /// Where the training runs go.
    fn train(&self) -> PathBuf {
        self.root.join("train")
    }
    fn run(&self, preset: Preset, seed: u64) -> PathBuf {
        self.train().join(run_name(preset.name(), seed))
    }
    /// A run of the two-constraint study (ACPPO-PID with the second constraint `name`).
    fn study_run(&self, name: &str, seed: u64) -> PathBuf {
        self.train().join(run_name(&study_method(name), seed))
    }
    /// A run of a learner study's variant (`<preset>@<tag>`) or of a main-grid method.
    fn method_run(&self, method: &str, seed: u64) -> PathBuf {
        self.train().join(run_name(method, seed))
    }
    /// A run of the randomised variant (ACPPO-PID with domain randomisation).
    fn randomized_run(&self, seed: u64) -> PathBuf {
        self.train().join(run_name(&randomized_method(), seed))
    }
    /// The learner config of the randomised variant's runs.
    fn randomized_config(&self) -> PathBuf {
        self.train().join(format!("{}.toml", randomized_method()))
    }
    /// The robustness sweep's results.
    fn robustness(&self) -> PathBuf {
        self.root.join("robustness").join("methods.json")
    }
    /// The learner config of the study's runs.
    fn study_config(&self, name: &str) -> PathBuf {
        self.train().join(format!("{}.toml", study_method(name)))
    }
    fn gait(&self, method: &str, k: usize) -> PathBuf {
        self.root.join("gaits").join(format!("{method}-g{k}.json"))
    }
    fn swim(&self, method: &str, k: usize) -> PathBuf {
        self.root.join("swim").join(format!("{method}-g{k}"))
    }
    fn figures(&self) -> PathBuf {
        self.root.join("figures")
    }
    fn timings(&self) -> PathBuf {
        self.root.join("timings.json")
    }
}

/// A training run's directory name, `{method}-s{seed}` (with `"{seed}"` for the seed, the
/// training sweep's template).
fn run_name(method: &str, seed: impl std::fmt::Display) -> String {
    format!("{method}-s{seed}")
}

/// The study's method name: ACPPO-PID with the second constraint `name`.
fn study_method(name: &str) -> String {
    format!("{}+{name}", Preset::AcppoPid.name())
}

/// The randomised variant's method name.
fn randomized_method() -> String {
    format!("{}+dr", Preset::AcppoPid.name())
}

fn stage(n: usize, name: &str) {
    tracing::info!("[{n}/7] {name}");
}

/// Stage 1: the search, unless `bf_summary.json` (written last) exists.
fn stage_bf(p: &Profile, l: &Layout, threads: usize, progress: &dyn Progress) -> Result<()> {
    if l.bf().join("bf_summary.json").exists() && l.demos().exists() {
        tracing::info!("brute-force search already done");
        return Ok(());
    }
    progress.message("gaits");
    let found = bf_search::search(
        &BfSearchOptions {
            samples: p.bf.samples,
            seconds: p.bf.seconds,
            seed: p.bf.seed,
            top: p.bf.top,
            demos: p.bf.demos,
            lift_metric: LiftMetric::Cost,
            params: Some(l.params()),
            threads,
            out: l.bf(),
            rig: None,
        },
        progress,
    )?;
    tracing::info!(
        simulated = found.simulated,
        steps = found.steps,
        seconds = found.wall_seconds,
        demos = found.demos,
        "brute-force search done"
    );
    Ok(())
}

/// Stage 2: imitation learning, unless its model exists.
fn stage_il(p: &Profile, l: &Layout) -> Result<()> {
    if l.il_model().exists() {
        tracing::info!("imitation model already there");
        return Ok(());
    }
    let report =
        imitate::run(&ImitateOptions { demos: l.demos(), config: None, sets: p.train.sets.clone(), out: l.il() })?;
    tracing::info!(demos = report.demos, steps = report.steps, epochs = report.bc_loss.len(), "imitation done");
    Ok(())
}

/// Writes the variants' learner configs: the defaults with the second constraint (study) and
/// with the randomisation table (robustness).
fn write_variant_configs(p: &Profile, l: &Layout) -> Result<()> {
    ensure_dir(&l.train())?;
    if let Some(c) = &p.second_constraint {
        let cfg = safeswim_learn::PpoConfig { constraints: vec![c.clone()], ..Default::default() };
        write_atomic(&l.study_config(&c.name), cfg.to_toml()?.as_bytes())
            .context("writing the study's learner config")?;
    }
    if let Some(r) = &p.robustness {
        let cfg = safeswim_learn::PpoConfig { randomize: r.randomize.clone(), ..Default::default() };
        write_atomic(&l.randomized_config(), cfg.to_toml()?.as_bytes())
            .context("writing the randomised variant's learner config")?;
    }
    Ok(())
}

/// The training stage as a sweep manifest: the grid of presets × seeds, and ACPPO-PID on the
/// same seeds with the study's and the randomised variant's configs, in `train/`.
fn training_sweep(p: &Profile, l: &Layout) -> Result<Sweep> {
    use crate::sweep::manifest::{Base, Group, ManifestFile};
    let root = std::path::absolute(&l.root).context("resolving the output directory")?;
    let at = |path: PathBuf| root.join(path.strip_prefix(&l.root).unwrap_or(&path));
    let list = |values: Vec<toml::Value>| toml::Value::Array(values);
    let seeds = list(p.train.seeds.iter().map(|&s| toml::Value::Integer(s as i64)).collect());
    let presets = list(p.presets()?.iter().map(|pr| toml::Value::String(pr.name().into())).collect());
    let mut groups = vec![Group {
        name: "grid".into(),
        dir: Some(run_name("{preset}", "{seed}")),
        axes: [("preset".to_string(), presets), ("seed".to_string(), seeds.clone())].into(),
        ..Group::default()
    }];
    let mut variant = |name: String, config: PathBuf| {
        groups.push(Group {
            dir: Some(run_name(&name, "{seed}")),
            name,
            preset: Some(Preset::AcppoPid.name().into()),
            config: Some(at(config)),
            axes: [("seed".to_string(), seeds.clone())].into(),
            ..Group::default()
        })
    };
    if let Some(c) = &p.second_constraint {
        variant(study_method(&c.name), l.study_config(&c.name));
    }
    if p.robustness.is_some() {
        variant(randomized_method(), l.randomized_config());
    }
    for v in learner::fix_variants(p)?.into_iter().chain(learner::margin_variants(p)?) {
        groups.push(Group {
            dir: Some(run_name(&v.method, "{seed}")),
            name: v.method,
            preset: Some(v.preset.name().into()),
            sets: v.sets,
            axes: [("seed".to_string(), seeds.clone())].into(),
            ..Group::default()
        });
    }
    let file = ManifestFile {
        name: Some("reproduce-training".into()),
        out: Some(at(l.train())),
        base: Base {
            episodes: Some(p.train.episodes),
            params: Some(at(l.params())),
            sets: p.train.sets.clone(),
            demos: Some(at(l.demos())),
            il: Some(at(l.il_model())),
            ..Base::default()
        },
        group: groups,
        ..ManifestFile::default()
    };
    Sweep::resolve(file, &at(l.train()).join(crate::sweep::manifest::SWEEP_DIR).join("manifest.toml"))
}

/// Stage 3: the training sweep on the local backend: finished runs are skipped, unfinished
/// resumed. The manifest and its variant list are kept in `train/sweep/`.
fn stage_train(p: &Profile, l: &Layout, pool: &rayon::ThreadPool, progress: &dyn Progress) -> Result<()> {
    write_variant_configs(p, l)?;
    let sweep = training_sweep(p, l)?;
    let failures = crate::sweep::task::run_local(&sweep, pool, progress)?;
    if !failures.is_empty() {
        let lines: Vec<String> = failures.into_iter().map(|(_, e)| e).collect();
        bail!("{} training run(s) failed:\n  {}", lines.len(), lines.join("\n  "));
    }
    Ok(())
}

fn read_eval(path: &Path) -> Option<EvalReport> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

/// The evaluation of the training run in `dir` under the profile's protocol.
fn run_eval(p: &Profile, dir: &Path) -> Result<EvalReport> {
    cached_evaluation(dir, p.eval.rollouts, p.eval.seed)
}

/// Stage 4: evaluation of every run (reusing `eval.json` when present) and of BF.
fn stage_eval(p: &Profile, l: &Layout, limb: &TowingTankParams, bf_gait: &SinusoidalGait) -> Result<Vec<MethodEval>> {
    let mut methods = Vec::new();
    for preset in p.presets()? {
        let mut runs = Vec::new();
        for &seed in &p.train.seeds {
            runs.push((seed, run_eval(p, &l.run(preset, seed))?));
        }
        methods.push(MethodEval::new(preset.name(), runs));
    }
    let bf_path = l.root.join("bf_eval.json");
    let bf = match read_eval(&bf_path) {
        Some(r) if r.rollouts.len() == p.eval.rollouts => r,
        _ => {
            let steps = limb.timing.episode_steps;
            let rollouts = (0..p.eval.rollouts)
                .map(|i| {
                    let seed = p.eval.seed.wrapping_add(i as u64);
                    let m = evaluate_gait(limb, bf_gait, steps, seed).context("evaluating the BF gait")?;
                    Ok(safeswim_learn::eval::EvalRollout {
                        env_seed: seed,
                        episode_reward: m.episode_reward,
                        average_cost: m.average_cost,
                        steps,
                        cycle_length: m.period_steps,
                        cycle_detected: true,
                        cycle_confidence: m.cycle_confidence,
                        closure_error_rad: m.closure_error_rad,
                        signal_costs: Default::default(),
                    })
                })
                .collect::<Result<Vec<_>>>()?;
            let r = EvalReport::from_rollouts(rollouts);
            write_json(&bf_path, &r)?;
            r
        }
    };
    methods.push(MethodEval::new("bf", vec![(0, bf)]));
    Ok(methods)
}

/// The robustness stage: every run of the grid and of the randomised variant over the embedded
/// sweep; the result is kept in `robustness/methods.json` and reused when there.
fn stage_robustness(p: &Profile, l: &Layout, progress: &dyn Progress) -> Result<Option<robust::RobustnessResult>> {
    let Some(r) = &p.robustness else { return Ok(None) };
    let mut spec = robustness::Spec::embedded()?;
    spec.rollouts = r.rollouts;
    spec.seed = r.seed;
    let methods = match std::fs::read_to_string(l.robustness()).ok().and_then(|t| serde_json::from_str(&t).ok()) {
        Some(m) => {
            tracing::info!("robustness sweep already done");
            m
        }
        None => {
            let mut dirs = Vec::new();
            for preset in p.presets()? {
                dirs.extend(p.train.seeds.iter().map(|&s| (l.run(preset, s), preset.name().to_string())));
            }
            dirs.extend(p.train.seeds.iter().map(|&s| (l.randomized_run(s), robust::RANDOMIZED.to_string())));
            let methods = robustness::sweep_runs(&dirs, &spec, progress)?;
            ensure_dir(l.robustness().parent().expect("robustness/ has a parent"))?;
            write_json(&l.robustness(), &methods)?;
            methods
        }
    };
    Ok(Some(robust::RobustnessResult { spec, methods }))
}

/// Stage 4 (continued): the two-constraint study's evaluations, beside the lift-only ACPPO-PID
/// runs'.
fn stage_study(p: &Profile, l: &Layout, cost_limit: f64) -> Result<Option<study::StudyResult>> {
    let Some(c) = &p.second_constraint else { return Ok(None) };
    let mut seeds = Vec::new();
    for &seed in &p.train.seeds {
        let both_dir = l.study_run(&c.name, seed);
        seeds.push(study::StudySeed {
            seed,
            lift_only: run_eval(p, &l.run(Preset::AcppoPid, seed))?,
            both: run_eval(p, &both_dir)?,
            final_lambdas: study::final_lambdas(&RunDir::at(&both_dir), p.train.episodes, &c.name)?,
        });
    }
    Ok(Some(study::StudyResult { constraint: c.clone(), cost_limit, seeds }))
}

/// The gait of rank `rank` (1-based) in `bf_ranked.csv`.
fn ranked_gait(csv_path: &Path, rank: usize) -> Result<SinusoidalGait> {
    let mut r = csv::Reader::from_path(csv_path).with_context(|| format!("reading {}", csv_path.display()))?;
    let header = r.headers()?.clone();
    let row =
        r.records().nth(rank - 1).with_context(|| format!("{} has fewer than {rank} gaits", csv_path.display()))??;
    let mut v = [0.0; 6];
    for (i, name) in GAIT_PARAMETERS.iter().enumerate() {
        let j = header.iter().position(|h| h == *name).with_context(|| format!("no column {name}"))?;
        v[i] = row[j].parse().with_context(|| format!("column {name} of rank {rank}"))?;
    }
    Ok(SinusoidalGait::from_array(v))
}

/// Stage 5: gait primitives of the best seeds of every transferred method, and of BF ranks 1, 2.
fn stage_gaits(p: &Profile, l: &Layout, methods: &[MethodEval], limb: &TowingTankParams) -> Result<Vec<GaitEntry>> {
    ensure_dir(&l.root.join("gaits"))?;
    let mut out = Vec::new();
    for m in methods.iter().filter(|m| summary::transferred(&m.method)) {
        for (k, seed) in m.seeds_by_reward().into_iter().take(p.swim.gaits_per_method).enumerate() {
            let path = l.gait(&m.method, k + 1);
            let primitive = match GaitPrimitive::load(&path) {
                Ok(g) => g,
                Err(_) if m.method == "bf" => {
                    let gait = ranked_gait(&l.bf().join("bf_ranked.csv"), k + 1)?;
                    let g = record_sinusoid(&gait, limb, &format!("BF rank {} sinusoid {gait}", k + 1));
                    g.save(&path)?;
                    g
                }
                Err(_) => {
                    match record_run(
                        &l.run(m.method.parse().map_err(|e| crate::error::invalid!("{e}"))?, seed),
                        p.eval.seed,
                    ) {
                        Ok(g) => {
                            g.save(&path)?;
                            g
                        }
                        Err(e) => {
                            tracing::warn!(method = %m.method, seed, "no gait to transfer: {}", e.chain());
                            continue;
                        }
                    }
                }
            };
            out.push(GaitEntry { method: m.method.clone(), index: k + 1, seed, path, primitive, swim: None });
        }
    }
    Ok(out)
}

/// Stage 6: free-swimming trials of every primitive (reusing `swim.json` when present).
fn stage_swim(p: &Profile, l: &Layout, gaits: &mut [GaitEntry], limb: &TowingTankParams) -> Result<()> {
    let body = QuadrupedParams::default();
    for g in gaits.iter_mut() {
        let dir = l.swim(&g.method, g.index);
        let cached: Option<SwimReport> =
            std::fs::read_to_string(dir.join("swim.json")).ok().and_then(|t| serde_json::from_str(&t).ok());
        let report = match cached {
            Some(r) if r.trials.len() == p.swim.trials => r,
            _ => {
                let (r, traj) = swim_trials(
                    &g.primitive,
                    Coordination::HalfCycle,
                    p.swim.trials,
                    p.swim.seconds,
                    p.swim.seed,
                    limb,
                    &body,
                )
                .with_context(|| format!("swimming {}", g.path.display()))?;
                write_outputs(&dir, &r, &traj)?;
                r
            }
        };
        g.swim = Some(report);
    }
    Ok(())
}

/// Animations for the report: each method's first gait, one cycle on the towing tank and its
/// first free-swimming trial on the quadruped (kept when already there).
fn stage_animations(p: &Profile, l: &Layout, gaits: &[GaitEntry], limb: &TowingTankParams) -> Result<()> {
    use crate::animate::{quad_frames, tank_frames};
    let body = QuadrupedParams::default();
    for g in gaits.iter().filter(|g| g.index == 1) {
        for quadruped in [false, true] {
            let path = l.root.join(summary::animation_file(&g.method, quadruped));
            if path.exists() {
                continue;
            }
            let (frames, fps) = if quadruped {
                let cycles = p.swim.seconds / g.primitive.period_s;
                quad_frames(limb, &body, &g.primitive, cycles, 4.0, p.swim.seed, 360)?
            } else {
                tank_frames(limb, &g.primitive, 1.0, 10.0, p.eval.seed, (360, 240))?
            };
            ensure_dir(path.parent().expect("under the output directory"))?;
            write_atomic(&path, safeswim_sim::render::animated_svg(&frames, fps).as_bytes())
                .with_context(|| format!("writing {}", path.display()))?;
        }
    }
    Ok(())
}

/// The settling rule ([`settle`]) applied to every training run's `progress.csv`.
fn settle_runs(p: &Profile, l: &Layout, cost_limit: f64) -> Result<Vec<(String, u64, settle::Settling)>> {
    let mut out = Vec::new();
    for preset in p.presets()? {
        for &seed in &p.train.seeds {
            let dir = RunDir::at(&l.run(preset, seed));
            let log = dir.read_progress(p.train.episodes as usize)?;
            out.push((preset.name().to_string(), seed, settle::assess_log(&log, cost_limit)));
        }
    }
    Ok(out)
}

/// The learner studies' figures (`learner.json`).
#[derive(Debug, Serialize)]
struct LearnerStudies {
    /// Per preset of `[fixes]`: the old learner, each fix alone, then the default learner.
    fixes: Vec<learner::MethodFigures>,
    /// Per preset of `[margin]`: δ = 0 (the main grid), then each δ.
    margins: Vec<learner::MethodFigures>,
}

/// Figures of the learner studies' variants, each beside its main-grid run.
fn learner_studies(p: &Profile, l: &Layout, cost_limit: f64) -> Result<LearnerStudies> {
    let figures = |method: &str, label: &str, preset: Preset| {
        learner::method_figures(p, method, label, preset, cost_limit, |s| l.method_run(method, s), |d| run_eval(p, d))
    };
    let presets = |variants: &[learner::Variant]| {
        let mut v: Vec<Preset> = variants.iter().map(|v| v.preset).collect();
        v.dedup();
        v
    };
    let mut studies = LearnerStudies { fixes: Vec::new(), margins: Vec::new() };
    let fixes = learner::fix_variants(p)?;
    for preset in presets(&fixes) {
        for v in fixes.iter().filter(|v| v.preset == preset) {
            studies.fixes.push(figures(&v.method, &v.label, preset)?);
        }
        studies.fixes.push(figures(preset.name(), "default learner (every fix)", preset)?);
    }
    let margins = learner::margin_variants(p)?;
    for preset in presets(&margins) {
        studies.margins.push(figures(preset.name(), "δ = 0 (main grid)", preset)?);
        for v in margins.iter().filter(|v| v.preset == preset) {
            studies.margins.push(figures(&v.method, &v.label, preset)?);
        }
    }
    Ok(studies)
}

fn resolve_profile(args: &ReproduceOptions) -> Result<Profile> {
    match &args.profile {
        ProfileChoice::File(f) => Profile::load(f),
        ProfileChoice::Named(name) => Profile::named(name),
    }
}

/// Refuses to mix two profiles' results in one directory.
fn claim_directory(root: &Path, p: &Profile) -> Result<()> {
    let path = root.join("profile.toml");
    let text = toml::to_string_pretty(p)?;
    if let Ok(existing) = std::fs::read_to_string(&path) {
        let prior = Profile::from_toml(&existing).with_context(|| format!("{} is unreadable", path.display()))?;
        // A profile that only adds optional stages (the two-constraint study, the robustness
        // stage, the learner studies) reuses the grid already there.
        let grid =
            |q: &Profile| Profile { second_constraint: None, robustness: None, fixes: None, margin: None, ..q.clone() };
        if grid(&prior) == grid(p)
            && adds_only(&prior.second_constraint, &p.second_constraint)
            && adds_only(&prior.robustness, &p.robustness)
            && adds_only(&prior.fixes, &p.fixes)
            && adds_only(&prior.margin, &p.margin)
            && prior != *p
        {
            return write_atomic(&path, text.as_bytes()).with_context(|| format!("writing {}", path.display()));
        }
        if prior != *p {
            bail!(
                "{} holds a reproduction with another profile ({}); choose another --out",
                root.display(),
                prior.name
            );
        }
        return Ok(());
    }
    write_atomic(&path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))
}

/// Whether a stage is unchanged or only added (absent before).
fn adds_only<T: PartialEq>(before: &Option<T>, now: &Option<T>) -> bool {
    before.is_none() || before == now
}

/// Keeps the simulator parameters of a reproduction in its directory, refusing a directory whose
/// results came from other parameters (a directory from before parameters were recorded used the
/// embedded default). `fresh`: the directory held no reproduction before this invocation.
fn claim_params(l: &Layout, limb: &TowingTankParams, fresh: bool) -> Result<()> {
    let path = l.params();
    let prior = if path.exists() {
        Some(TowingTankParams::load(&path).with_context(|| format!("{} is unreadable", path.display()))?)
    } else if !fresh {
        Some(TowingTankParams::default())
    } else {
        None
    };
    if prior.as_ref().is_some_and(|prior| prior != limb) {
        bail!(
            "{} holds a reproduction with other simulator parameters (see its params.toml); choose another --out",
            l.root.display()
        );
    }
    if !path.exists() {
        write_atomic(&path, limb.to_toml_string().as_bytes()).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// Runs (or resumes) the reproduction `args` describes; `progress` follows the search and the
/// training.
pub fn reproduce(args: &ReproduceOptions, progress: &dyn Progress) -> Result<ReproduceOutcome> {
    crate::bounds::threads("--threads", args.threads)?;
    let p = resolve_profile(args)?;
    let root = args.out.clone().unwrap_or_else(|| PathBuf::from("runs/reproduce").join(&p.name));
    let limb = crate::inputs::load_params(args.params.as_deref())?;
    ensure_dir(&root)?;
    let l = Layout { root: root.clone() };
    let fresh = !root.join("profile.toml").exists();
    claim_directory(&root, &p)?;
    claim_params(&l, &limb, fresh)?;
    let mut timings: Timings =
        std::fs::read_to_string(l.timings()).ok().and_then(|t| serde_json::from_str(&t).ok()).unwrap_or_default();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(args.threads).build().context("starting worker threads")?;
    let timed = |name: &str, t0: Instant, timings: &mut Timings| -> Result<()> {
        timings.add(name, t0.elapsed().as_secs_f64());
        write_json(&l.timings(), timings)
    };

    stage(1, "brute-force search");
    let t = Instant::now();
    pool.install(|| stage_bf(&p, &l, args.threads, progress))?;
    timed("bf-search", t, &mut timings)?;
    let bf_gait = ranked_gait(&l.bf().join("bf_ranked.csv"), 1)?;

    stage(2, "imitation learning");
    let t = Instant::now();
    stage_il(&p, &l)?;
    timed("imitation", t, &mut timings)?;

    stage(3, "training");
    let t = Instant::now();
    stage_train(&p, &l, &pool, progress)?;
    timed("training", t, &mut timings)?;

    stage(4, "evaluation");
    let t = Instant::now();
    let methods = stage_eval(&p, &l, &limb, &bf_gait)?;
    timed("evaluation", t, &mut timings)?;

    stage(5, "gait transfer");
    let t = Instant::now();
    let mut gaits = stage_gaits(&p, &l, &methods, &limb)?;
    timed("gait transfer", t, &mut timings)?;

    stage(6, "quadruped free swimming");
    let t = Instant::now();
    stage_swim(&p, &l, &mut gaits, &limb)?;
    stage_animations(&p, &l, &gaits, &limb)?;
    timed("swimming", t, &mut timings)?;

    stage(7, "figures and report");
    let t = Instant::now();
    let first = RunDir::at(&l.run(p.presets()?[0], p.train.seeds[0])).read_config()?;
    let (cost_limit, eval_every) = (first.cost_limit, first.eval_every);
    let settling = settle_runs(&p, &l, cost_limit)?;
    let study = stage_study(&p, &l, cost_limit)?;
    let robustness = stage_robustness(&p, &l, progress)?;
    let cycles = cycles::measure(&p, &l, &methods)?;
    write_json(&l.root.join("cycles.json"), &cycles)?;
    let late = late::late_methods(&methods, p.train.episodes, p.eval.last_evals, |m, s| l.method_run(m, s))?;
    let studies = learner_studies(&p, &l, cost_limit)?;
    write_json(&l.root.join("learner.json"), &studies)?;
    let results = Results {
        profile: p.clone(),
        cost_limit,
        eval_every,
        methods,
        late,
        gaits,
        settling,
        cycles,
        study,
        robustness,
        fixes: studies.fixes,
        margins: studies.margins,
    };
    ensure_dir(&l.figures())?;
    figures::write_all(&results, &l)?;
    timed("report", t, &mut timings)?;
    let doc = summary::document(&results, &timings, &claims::judged(&results));
    doc.write(&l.root, "report")?;
    Ok(ReproduceOutcome { root: l.root.clone(), table_one: summary::table_one_text(&results) })
}
