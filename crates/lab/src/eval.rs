//! `safeswim eval`: a trained (or imitation) model in inference mode — the mean action — over
//! several rollouts; episode reward and average cost, mean ± std.

use crate::error::{Context, Result};
use crate::learning::make_any_env;
use crate::output::write_json;
use crate::rig_env::load_rig;
use crate::run_dir::{RunDir, RunInfo};
use safeswim_learn::config::PpoConfig;
use safeswim_learn::eval::{eval_env_seed, evaluate, EvalReport};
use safeswim_learn::model::ModelSnapshot;
use std::path::Path;

/// Evaluates the model in `run_dir` and writes its `eval.json`.
/// On a rig (`rig`: its configuration file) the rig's timing and fault report is written too.
pub fn evaluate_run(
    run_dir: &Path,
    rollouts: usize,
    seed: u64,
    rig: Option<&Path>,
) -> Result<(RunInfo, PpoConfig, EvalReport)> {
    crate::bounds::count_usize("--rollouts", rollouts, 1..=crate::bounds::MAX_REPEATS)?;
    let dir = RunDir::at(run_dir);
    let info = dir.read_info()?;
    let cfg = dir.read_config()?;
    let params = dir.read_params()?;
    let rig = rig.map(load_rig).transpose()?;
    let log_dir = dir.root().join("rig-eval-log");
    let mut env = make_any_env(&params, rig.as_ref(), info.phase_clock_hz, info.reset_pose, Some(&log_dir))?;
    let model = ModelSnapshot::load(&dir.checkpoint()).context("loading the checkpoint")?;
    let mut runner = model.runner()?;
    let report = evaluate(&mut runner, &mut env, rollouts, seed, cfg.cycle_detection, cfg.fallback_period_steps)
        .context("evaluation failed");
    env.write_report(&dir.root().join("rig_eval_report.json"))?;
    let report = report?;
    write_json(&dir.eval(), &report)?;
    Ok((info, cfg, report))
}

/// The evaluation of the run in `dir` with `rollouts` rollouts from `seed`: its `eval.json` when
/// that one was made so and has every cost signal (an older one lacks them), else a fresh
/// evaluation, which is written there.
pub fn cached_evaluation(dir: &Path, rollouts: usize, seed: u64) -> Result<EvalReport> {
    let stored: Option<EvalReport> =
        std::fs::read_to_string(RunDir::at(dir).eval()).ok().and_then(|t| serde_json::from_str(&t).ok());
    match stored {
        Some(r)
            if r.rollouts.len() == rollouts
                && !r.signal_cost_mean.is_empty()
                && r.rollouts.iter().enumerate().all(|(i, x)| x.env_seed == eval_env_seed(seed, i)) =>
        {
            Ok(r)
        }
        _ => Ok(evaluate_run(dir, rollouts, seed, None)?.2),
    }
}
