//! The learner studies of a reproduction: what each fix of the learner buys (`[fixes]`), and the
//! training margin δ (`[margin]`). Both train presets of the main grid again on the same seeds
//! with learner overrides, and both are judged on the final snapshot and over the end of
//! training.

use super::late::logged_evaluations;
use super::profile::Profile;
use super::settle::{self, Settling};
use crate::error::Result;
use crate::run_dir::RunDir;
use safeswim_learn::eval::{mean_std, EvalReport};
use safeswim_learn::ppo::update::KL_LARGE;
use safeswim_learn::preset::Preset;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One extra training variant: a preset with overrides.
#[derive(Debug, Clone, PartialEq)]
pub struct Variant {
    /// The method's name and run-directory stem, `<preset>@<tag>`.
    pub method: String,
    /// The preset.
    pub preset: Preset,
    /// Overrides after the profile's own.
    pub sets: Vec<String>,
    /// What the report calls it.
    pub label: String,
}

/// The fix study's variants: per preset the old learner (every applicable fix undone) and each
/// fix alone (the others undone). With all fixes the variant is the main grid's run.
pub fn fix_variants(p: &Profile) -> Result<Vec<Variant>> {
    let Some(f) = &p.fixes else { return Ok(Vec::new()) };
    let mut out = Vec::new();
    for name in &f.presets {
        let preset: Preset = name.parse().map_err(|e| crate::error::invalid!("{e}"))?;
        let applies = |x: &&super::profile::Fix| x.presets.as_ref().is_none_or(|ps| ps.iter().any(|q| q == name));
        let fixes: Vec<&super::profile::Fix> = f.fix.iter().filter(applies).collect();
        let undo = |skip: Option<&str>| -> Vec<String> {
            fixes.iter().filter(|x| Some(x.name.as_str()) != skip).flat_map(|x| x.old.iter().cloned()).collect()
        };
        out.push(Variant {
            method: format!("{}@old", preset.name()),
            preset,
            sets: undo(None),
            label: "old learner".into(),
        });
        if fixes.len() > 1 {
            for x in &fixes {
                out.push(Variant {
                    method: format!("{}@only-{}", preset.name(), x.name),
                    preset,
                    sets: undo(Some(&x.name)),
                    label: format!("{} alone", x.label),
                });
            }
        }
    }
    Ok(out)
}

/// The margin study's variants: per preset and δ, the PID regulating to `d − δ`.
pub fn margin_variants(p: &Profile) -> Result<Vec<Variant>> {
    let Some(m) = &p.margin else { return Ok(Vec::new()) };
    let mut out = Vec::new();
    for name in &m.presets {
        let preset: Preset = name.parse().map_err(|e| crate::error::invalid!("{e}"))?;
        for &delta in &m.margins {
            out.push(Variant {
                method: format!("{}@margin-{delta}", preset.name()),
                preset,
                sets: vec![format!("pid.margin={delta}")],
                label: format!("δ = {delta} N"),
            });
        }
    }
    Ok(out)
}

/// One run's figures for the studies.
#[derive(Debug, Clone, Serialize)]
pub struct RunFigures {
    /// Training seed.
    pub seed: u64,
    /// Final snapshot: mean reward and cost over the evaluation rollouts.
    pub reward: f64,
    /// See `reward`.
    pub cost: f64,
    /// Over the end of training: the last periodic evaluations' means.
    pub late_reward: f64,
    /// See `late_reward`.
    pub late_cost: f64,
    /// Settled by the report's rule.
    pub settled: bool,
    /// Share of the run's updates whose largest minibatch KL exceeds [`KL_LARGE`].
    pub large_kl_share: f64,
    /// λ after the last episode.
    pub final_lambda: f64,
}

/// A method's runs for the studies.
#[derive(Debug, Clone, Serialize)]
pub struct MethodFigures {
    /// Method name (`<preset>` for the main grid, `<preset>@<tag>` for a variant).
    pub method: String,
    /// What the report calls it.
    pub label: String,
    /// The preset.
    pub preset: String,
    /// Per seed.
    pub runs: Vec<RunFigures>,
}

/// Figures of the run in `dir` with its final evaluation `eval`.
pub fn run_figures(p: &Profile, dir: &Path, seed: u64, eval: &EvalReport, cost_limit: f64) -> Result<RunFigures> {
    let log = RunDir::at(dir).read_progress(p.train.episodes as usize)?;
    let late = logged_evaluations(&log, p.eval.last_evals)?;
    let kl = log.require("Train/KLMax")?;
    let lambda = log.require("Metrics/LagrangeMultiplier")?;
    let s: Settling = settle::assess_log(&log, cost_limit);
    Ok(RunFigures {
        seed,
        reward: eval.reward_mean,
        cost: eval.cost_mean,
        late_reward: late.reward_mean,
        late_cost: late.cost_mean,
        settled: s.settled(),
        large_kl_share: kl.iter().filter(|&&v| v > KL_LARGE).count() as f64 / kl.len().max(1) as f64,
        final_lambda: lambda.last().copied().unwrap_or(f64::NAN),
    })
}

/// Figures of `method` (runs in `dir_of(seed)`, evaluated by `eval_of`) on every seed.
pub fn method_figures(
    p: &Profile,
    method: &str,
    label: &str,
    preset: Preset,
    cost_limit: f64,
    dir_of: impl Fn(u64) -> PathBuf,
    eval_of: impl Fn(&Path) -> Result<EvalReport>,
) -> Result<MethodFigures> {
    let runs = p
        .train
        .seeds
        .iter()
        .map(|&seed| {
            let dir = dir_of(seed);
            run_figures(p, &dir, seed, &eval_of(&dir)?, cost_limit)
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(MethodFigures { method: method.into(), label: label.into(), preset: preset.name().into(), runs })
}

impl MethodFigures {
    /// Mean and sample standard deviation of `f` over the seeds.
    fn stats(&self, f: impl Fn(&RunFigures) -> f64) -> (f64, f64) {
        mean_std(&self.runs.iter().map(f).collect::<Vec<_>>())
    }

    fn pm(&self, f: impl Fn(&RunFigures) -> f64, digits: usize) -> String {
        let (m, s) = self.stats(f);
        format!("{:.*} ± {:.*}", digits, m, digits, s)
    }

    /// The report row: reward, cost, end-of-training cost, settled runs, violation rates,
    /// share of large-KL updates, largest final λ.
    pub fn row(&self, cost_limit: f64) -> Vec<String> {
        let n = self.runs.len();
        let count = |f: &dyn Fn(&RunFigures) -> bool| self.runs.iter().filter(|r| f(r)).count();
        vec![
            super::summary::label(&self.preset).to_string(),
            self.label.clone(),
            self.pm(|r| r.reward, 1),
            self.pm(|r| r.cost, 3),
            self.pm(|r| r.late_reward, 1),
            self.pm(|r| r.late_cost, 3),
            format!("{}/{n}", count(&|r| r.settled)),
            format!("{}/{n}", count(&|r| r.cost > cost_limit)),
            format!("{}/{n}", count(&|r| r.late_cost > cost_limit)),
            format!("{:.1} %", 100.0 * self.stats(|r| r.large_kl_share).0),
            format!("{:.2}", self.runs.iter().map(|r| r.final_lambda).fold(f64::NEG_INFINITY, f64::max)),
        ]
    }
}

/// The header of [`MethodFigures::row`].
pub fn header() -> Vec<String> {
    [
        "method",
        "learner",
        "reward (final)",
        "cost (final, N)",
        "reward (last evaluations)",
        "cost (last evaluations, N)",
        "settled",
        "over d (final)",
        "over d (last evaluations)",
        "updates with KL > 0.05",
        "largest final λ",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}
