//! Results judged over the end of training, beside the paper's final snapshot.
//!
//! While the multiplier holds a run's average cost at d, the mean-action cost of one
//! evaluation scatters around it, so a final snapshot lands above d about half the time however
//! well the run is controlled. Each run's last `K` periodic mean-action evaluations
//! (`Eval/EpRet`, `Eval/EpAvgCost` of `progress.csv`, every `eval_every` episodes) are
//! averaged instead: the run's score over the end of its training. The report gives Table I,
//! feasibility and the towing-tank claims on both, and says which is which.

use super::summary::MethodEval;
use crate::error::{bail, Result};
use crate::progress_csv::ProgressLog;
use crate::run_dir::RunDir;
use safeswim_learn::eval::{EvalReport, EvalRollout};
use std::path::Path;

/// The last `k` periodic evaluations of the run in `dir` (of `episodes` episodes) as an
/// [`EvalReport`] with one "rollout" per evaluation, so that its means are the run's
/// end-of-training scores. An error when the run logged fewer than `k`.
pub fn last_evaluations(dir: &Path, episodes: u64, k: usize) -> Result<EvalReport> {
    logged_evaluations(&RunDir::at(dir).read_progress(episodes as usize)?, k)
}

/// [`last_evaluations`] of a `progress.csv` already read.
pub fn logged_evaluations(log: &ProgressLog, k: usize) -> Result<EvalReport> {
    let col = |name: &str| log.require(name);
    let (ret, cost, ep, h) =
        (col("Eval/EpRet")?, col("Eval/EpAvgCost")?, col("Train/Episode")?, col("Eval/CycleLength")?);
    let rows: Vec<usize> = (0..ret.len()).filter(|&i| ret[i].is_finite() && cost[i].is_finite()).collect();
    if rows.len() < k {
        bail!(
            "{}: {} periodic evaluations, the end-of-training score needs the last {k} (eval_every too large?)",
            log.path().display(),
            rows.len()
        );
    }
    let rollouts = rows[rows.len() - k..]
        .iter()
        // progress.csv keeps an evaluation's reward, cost and H, not its seed, length or
        // confidence: the episode index stands in for the seed, the rest is left empty.
        .map(|&i| EvalRollout {
            env_seed: ep[i] as u64,
            episode_reward: ret[i],
            average_cost: cost[i],
            steps: 0,
            cycle_length: if h[i].is_finite() { h[i] as usize } else { 0 },
            cycle_detected: h[i].is_finite(),
            cycle_confidence: f64::NAN,
            closure_error_rad: f64::NAN,
            signal_costs: Default::default(),
        })
        .collect();
    Ok(EvalReport::from_rollouts(rollouts))
}

/// Every method of `finals` (BF included, whose gait does not train: its snapshot is its score)
/// scored over the end of training; `run_dir(method, seed)` finds a run.
pub fn late_methods(
    finals: &[MethodEval],
    episodes: u64,
    k: usize,
    run_dir: impl Fn(&str, u64) -> std::path::PathBuf,
) -> Result<Vec<MethodEval>> {
    finals
        .iter()
        .map(|m| {
            if m.method == "bf" {
                return Ok(m.clone());
            }
            let runs = m
                .runs
                .iter()
                .map(|(seed, _)| Ok((*seed, last_evaluations(&run_dir(&m.method, *seed), episodes, k)?)))
                .collect::<Result<Vec<_>>>()?;
            Ok(MethodEval::new(&m.method, runs))
        })
        .collect()
}
