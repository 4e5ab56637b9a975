//! `sweep collect`: every finished variant evaluated with its mean action, and its seeds
//! aggregated per setting with the report's statistics (mean, IQM, 95 % stratified-bootstrap
//! interval of the mean over seeds), as Markdown, CSV and JSON.

use super::manifest::{Sweep, Variant};
use super::state;
use crate::error::Result;
use crate::eval::cached_evaluation;
use crate::output::{num, write_csv, write_json};
use crate::reproduce::summary::seed_summary;
use rayon::prelude::*;
use safeswim_core::io::write_atomic;
use serde::Serialize;
use std::collections::BTreeMap;

/// One setting's seeds, aggregated.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Everything but the seed: group, preset, axis values.
    pub setting: String,
    /// Seeds evaluated.
    pub seeds: Vec<u64>,
    /// Variants of the setting not finished yet.
    pub unfinished: usize,
    /// Evaluation reward: mean, IQM, CI low, CI high over seeds.
    pub reward: [f64; 4],
    /// Average cost of the primary constraint: mean, IQM, CI low, CI high.
    pub cost: [f64; 4],
    /// The primary constraint's limit.
    pub cost_limit: f64,
    /// Fraction of seeds whose evaluation cost exceeds the limit.
    pub violating: f64,
}

/// One setting's evaluated seeds.
#[derive(Default)]
struct Seeds {
    seeds: Vec<u64>,
    rewards: Vec<f64>,
    costs: Vec<f64>,
    limit: f64,
    unfinished: usize,
}

fn summary(scores: &[f64]) -> [f64; 4] {
    match seed_summary(scores) {
        Some((mean, iqm, ci)) => [mean, iqm, ci.lo, ci.hi],
        None => [f64::NAN; 4],
    }
}

/// Evaluates every finished variant (reusing an `eval.json` of the same protocol) and
/// aggregates per setting; writes `collect.{md,csv,json}` into the sweep's folder.
pub fn collect(sweep: &Sweep, rollouts: usize, seed: u64) -> Result<(Vec<Row>, String)> {
    crate::bounds::count_usize("--rollouts", rollouts, 1..=crate::bounds::MAX_REPEATS)?;
    let done: Vec<&Variant> = sweep.variants.iter().filter(|v| state::finished(&v.dir)).collect();
    let evals: Vec<(usize, f64, f64, f64)> = done
        .par_iter()
        .map(|v| -> Result<(usize, f64, f64, f64)> {
            let report = cached_evaluation(&v.dir, rollouts, seed)?;
            let limit = crate::run_dir::RunDir::at(&v.dir).read_config()?.cost_limit;
            Ok((v.index, report.reward_mean, report.cost_mean, limit))
        })
        .collect::<Result<Vec<_>>>()?;
    // Each variant's setting once; the table keeps the manifest's order of settings.
    let settings: Vec<String> = sweep.variants.iter().map(|v| v.setting()).collect();
    let mut by_setting: BTreeMap<&str, Seeds> = BTreeMap::new();
    let mut order: Vec<&str> = Vec::new();
    for s in &settings {
        if !by_setting.contains_key(s.as_str()) {
            order.push(s);
        }
        by_setting.entry(s).or_default().unfinished += 1;
    }
    for (index, reward, cost, limit) in evals {
        let e = by_setting.get_mut(settings[index].as_str()).expect("every setting was entered");
        e.seeds.push(sweep.variants[index].seed);
        e.rewards.push(reward);
        e.costs.push(cost);
        e.limit = limit;
        e.unfinished -= 1;
    }
    let rows: Vec<Row> = order
        .into_iter()
        .map(|setting| {
            let e = by_setting.remove(setting).expect("entered above");
            let violating = if e.costs.is_empty() {
                f64::NAN
            } else {
                e.costs.iter().filter(|c| **c > e.limit).count() as f64 / e.costs.len() as f64
            };
            Row {
                setting: setting.to_string(),
                seeds: e.seeds,
                unfinished: e.unfinished,
                reward: summary(&e.rewards),
                cost: summary(&e.costs),
                cost_limit: e.limit,
                violating,
            }
        })
        .collect();
    let dir = sweep.sweep_dir();
    crate::output::ensure_dir(&dir)?;
    write_json(&dir.join("collect.json"), &rows)?;
    let header: Vec<String> = [
        "setting",
        "seeds",
        "unfinished",
        "reward_mean",
        "reward_iqm",
        "reward_ci_lo",
        "reward_ci_hi",
        "cost_mean",
        "cost_iqm",
        "cost_ci_lo",
        "cost_ci_hi",
        "cost_limit",
        "violating",
    ]
    .map(String::from)
    .to_vec();
    write_csv(
        &dir.join("collect.csv"),
        &header,
        rows.iter().map(|r| {
            let mut cells = vec![r.setting.clone(), r.seeds.len().to_string(), r.unfinished.to_string()];
            cells.extend(r.reward.iter().chain(&r.cost).map(|x| num(*x)));
            cells.push(num(r.cost_limit));
            cells.push(num(r.violating));
            cells
        }),
    )?;
    let md = markdown(sweep, &rows, rollouts, seed);
    write_atomic(&dir.join("collect.md"), md.as_bytes())?;
    Ok((rows, md))
}

fn markdown(sweep: &Sweep, rows: &[Row], rollouts: usize, seed: u64) -> String {
    let mut s = format!(
        "# Sweep {}\n\nEvaluation with the mean action, {rollouts} rollouts per run from seed {seed}; per setting the mean, the \
         IQM and the 95 % bootstrap interval of the mean over seeds (2000 resamples).\n\n",
        sweep.name
    );
    s.push_str(
        "| setting | seeds | reward mean | IQM | 95 % CI | cost mean | IQM | 95 % CI | limit | seeds over it |\n",
    );
    s.push_str("|---|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        let seeds = if r.unfinished > 0 {
            format!("{} (+{} unfinished)", r.seeds.len(), r.unfinished)
        } else {
            r.seeds.len().to_string()
        };
        s.push_str(&format!(
            "| {} | {seeds} | {:.2} | {:.2} | [{:.2}, {:.2}] | {:.4} | {:.4} | [{:.4}, {:.4}] | {} | {:.0} % |\n",
            r.setting,
            r.reward[0],
            r.reward[1],
            r.reward[2],
            r.reward[3],
            r.cost[0],
            r.cost[1],
            r.cost[2],
            r.cost[3],
            r.cost_limit,
            100.0 * r.violating
        ));
    }
    s
}
