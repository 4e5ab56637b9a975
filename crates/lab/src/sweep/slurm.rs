//! The Slurm backend: one job array whose task `SLURM_ARRAY_TASK_ID` is a variant's index.
//!
//! `submit` writes `out/sweep/slurm/array.sbatch` (the `[slurm]` settings as `#SBATCH` lines,
//! the task's log `out/sweep/logs/<index>.log` appended to across attempts) and hands it to
//! `sbatch --parsable`; the job is recorded in `out/sweep/slurm/jobs.json`. `follow` polls
//! `squeue` until the array has left the queue, then reads each task's final state from
//! `scontrol show job` (Slurm keeps finished jobs for `MinJobAge`; `sacct` needs accounting,
//! which many clusters have and a one-node test cluster does not). What a variant ended as is
//! read from its run directory either way.

use super::manifest::{SlurmSettings, Sweep};
use super::task::{episodes_done, start_episodes};
use crate::error::{bail, Context, Result};
use crate::progress::Progress;
use safeswim_core::io::write_atomic;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// One submitted array job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SlurmJob {
    /// The job id `sbatch --parsable` printed (without a cluster suffix).
    pub job_id: String,
    /// Variant indices of its array.
    pub indices: Vec<usize>,
    /// Unix time of the submission.
    pub submitted: f64,
}

fn jobs_path(sweep: &Sweep) -> PathBuf {
    sweep.sweep_dir().join("slurm").join("jobs.json")
}

/// The jobs submitted for this sweep so far, oldest first.
pub fn jobs(sweep: &Sweep) -> Result<Vec<SlurmJob>> {
    crate::output::read_json_or_default(&jobs_path(sweep))
}

/// Single-quotes `s` for bash.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// `0-3,5,7-9` for the sorted indices.
pub fn array_spec(indices: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < indices.len() {
        let start = indices[i];
        let mut end = start;
        while i + 1 < indices.len() && indices[i + 1] == end + 1 {
            i += 1;
            end = indices[i];
        }
        parts.push(if end == start { start.to_string() } else { format!("{start}-{end}") });
        i += 1;
    }
    parts.join(",")
}

/// The batch script for `indices` of `sweep`, running `exe`.
pub fn script(sweep: &Sweep, s: &SlurmSettings, indices: &[usize], exe: &Path) -> String {
    let cpus = s.cpus_per_task.unwrap_or(1);
    let mut array = array_spec(indices);
    if let Some(p) = s.max_parallel {
        array.push_str(&format!("%{p}"));
    }
    let logs = sweep.sweep_dir().join("logs");
    let mut lines = vec![
        "#!/bin/bash".to_string(),
        format!("#SBATCH --job-name=safeswim-{}", sweep.name),
        format!("#SBATCH --array={array}"),
        format!("#SBATCH --output={}/%a.log", logs.display()),
        "#SBATCH --open-mode=append".to_string(),
        format!("#SBATCH --cpus-per-task={cpus}"),
    ];
    for (flag, value) in [("partition", &s.partition), ("time", &s.time), ("mem", &s.mem), ("account", &s.account)] {
        if let Some(v) = value {
            lines.push(format!("#SBATCH --{flag}={v}"));
        }
    }
    lines.extend(s.extra.iter().map(|e| format!("#SBATCH {e}")));
    lines.push("set -euo pipefail".into());
    lines.extend(s.setup.iter().cloned());
    lines.push(format!(
        "exec {} sweep task {} \"$SLURM_ARRAY_TASK_ID\" --threads {cpus} --via \"slurm ${{SLURM_ARRAY_JOB_ID}}_${{SLURM_ARRAY_TASK_ID}}\"",
        quote(&exe.display().to_string()),
        quote(&sweep.manifest.display().to_string()),
    ));
    lines.join("\n") + "\n"
}

/// Runs a Slurm client command, with its stderr in the error.
fn slurm(cmd: &str, args: &[&str]) -> Result<String> {
    let out = Command::new(cmd)
        .args(args)
        .output()
        .with_context(|| format!("running {cmd} (is the Slurm client installed and SLURM_CONF set?)"))?;
    if !out.status.success() {
        bail!("{cmd} {} failed ({}): {}", args.join(" "), out.status, String::from_utf8_lossy(&out.stderr).trim());
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Writes the script for `indices` and submits it; returns the job.
pub fn submit(sweep: &Sweep, s: &SlurmSettings, indices: &[usize], exe: &Path) -> Result<SlurmJob> {
    let dir = sweep.sweep_dir().join("slurm");
    crate::output::ensure_dir(&dir)?;
    crate::output::ensure_dir(&sweep.sweep_dir().join("logs"))?;
    let path = dir.join("array.sbatch");
    write_atomic(&path, script(sweep, s, indices, exe).as_bytes())?;
    let out = slurm("sbatch", &["--parsable", &path.display().to_string()])?;
    let job_id = out.trim().split(';').next().unwrap_or("").to_string();
    if job_id.is_empty() || !job_id.chars().all(|c| c.is_ascii_digit()) {
        bail!("sbatch printed {out:?} instead of a job id");
    }
    let job = SlurmJob { job_id, indices: indices.to_vec(), submitted: super::state::unix_now() };
    let mut all = jobs(sweep)?;
    all.push(job.clone());
    crate::output::write_json(&jobs_path(sweep), &all)?;
    Ok(job)
}

/// The array's tasks still in the queue, as `(task id, state)` (`123_4`, `RUNNING`); empty once
/// the job has left it.
pub fn queued(job: &SlurmJob) -> Result<Vec<(String, String)>> {
    match slurm("squeue", &["-h", "-j", &job.job_id, "-o", "%i|%T"]) {
        Ok(text) => Ok(text
            .lines()
            .filter_map(|l| l.split_once('|'))
            .map(|(id, st)| (id.trim().to_string(), st.trim().to_string()))
            .collect()),
        // A job that has left the controller's memory is unknown to squeue.
        Err(e) if format!("{e}").contains("Invalid job id") => Ok(Vec::new()),
        Err(e) => Err(e),
    }
}

/// Each finished array task's `(index, state, exit code)` from `scontrol show job`, when Slurm
/// still has them.
pub fn final_states(job: &SlurmJob) -> Vec<(usize, String, String)> {
    let Ok(text) = slurm("scontrol", &["-o", "show", "job", &job.job_id]) else { return Vec::new() };
    text.lines()
        .filter_map(|line| {
            let field = |k: &str| line.split_whitespace().find_map(|w| w.strip_prefix(k)).map(str::to_string);
            Some((field("ArrayTaskId=")?.parse().ok()?, field("JobState=")?, field("ExitCode=").unwrap_or_default()))
        })
        .collect()
}

/// The sweep's recorded jobs that still have tasks in the queue, and the variant indices those
/// tasks stand for (queued or running).
pub fn live(sweep: &Sweep) -> Result<(Vec<SlurmJob>, Vec<usize>)> {
    let mut jobs_left = Vec::new();
    let mut indices = Vec::new();
    for job in jobs(sweep)? {
        let q = queued(&job)?;
        if !q.is_empty() {
            // A task being torn down (COMPLETING, e.g. just cancelled) will not train any more.
            let alive =
                q.iter().filter(|(_, st)| !matches!(st.as_str(), "COMPLETING" | "CANCELLED" | "COMPLETED" | "FAILED"));
            indices.extend(alive.flat_map(|(task, _)| entry_indices(task)));
            jobs_left.push(job);
        }
    }
    indices.sort_unstable();
    indices.dedup();
    Ok((jobs_left, indices))
}

/// Polls the queue every `poll` until every job of `jobs` has left it, with a progress bar of
/// the sweep's episodes. A queue that cannot be read for ten polls in a row is an error (the
/// tasks go on).
pub fn follow(sweep: &Sweep, jobs: &[SlurmJob], poll: Duration, progress: &dyn Progress) -> Result<()> {
    start_episodes(sweep, progress);
    let mut misses = 0;
    let mut open: Vec<&SlurmJob> = jobs.iter().collect();
    while !open.is_empty() {
        progress.set_position(episodes_done(sweep));
        let mut still = Vec::new();
        let (mut running, mut waiting) = (0, 0);
        for job in open {
            match queued(job) {
                Ok(q) if q.is_empty() => {
                    misses = 0;
                    for (index, st, code) in final_states(job) {
                        if st != "COMPLETED" {
                            tracing::warn!("array task {}_{index} ended {st} (exit code {code})", job.job_id);
                        }
                    }
                }
                Ok(q) => {
                    misses = 0;
                    running += q.iter().filter(|(_, s)| s == "RUNNING").count();
                    waiting += q.iter().filter(|(_, s)| s != "RUNNING").count();
                    still.push(job);
                }
                Err(e) => {
                    misses += 1;
                    if misses >= 10 {
                        progress.finish();
                        return Err(e.context(format!(
                            "lost track of job {}; its tasks go on: check with `sweep status`",
                            job.job_id
                        )));
                    }
                    still.push(job);
                }
            }
        }
        open = still;
        progress
            .message(&format!("episodes of {} runs; Slurm: {running} running, {waiting} queued", sweep.variants.len()));
        if !open.is_empty() {
            std::thread::sleep(poll);
        }
    }
    progress.set_position(episodes_done(sweep));
    progress.finish();
    Ok(())
}

/// The variant indices a queue entry stands for: `123_4` is task 4, `123_[4-7,9%2]` the
/// pending tasks 4 to 7 and 9.
pub fn entry_indices(task: &str) -> Vec<usize> {
    let Some((_, rest)) = task.split_once('_') else { return Vec::new() };
    let inner = rest.trim_start_matches('[').trim_end_matches(']');
    let inner = inner.split('%').next().unwrap_or("");
    let mut out = Vec::new();
    for part in inner.split(',') {
        match part.split_once('-') {
            Some((a, b)) => {
                if let (Ok(a), Ok(b)) = (a.parse::<usize>(), b.parse::<usize>()) {
                    out.extend(a..=b);
                }
            }
            None => out.extend(part.parse::<usize>().ok()),
        }
    }
    out
}

/// Cancels the queued or running array tasks of `indices` (every task of the sweep's jobs when
/// empty); returns how many were cancelled.
pub fn cancel(sweep: &Sweep, indices: &[usize]) -> Result<usize> {
    let mut n = 0;
    for job in jobs(sweep)? {
        for (task, _) in queued(&job)? {
            for i in entry_indices(&task) {
                if indices.is_empty() || indices.contains(&i) {
                    slurm("scancel", &[&format!("{}_{i}", job.job_id)])?;
                    n += 1;
                }
            }
        }
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn array_specs_compress_runs_of_indices() {
        assert_eq!(array_spec(&[0, 1, 2, 3]), "0-3");
        assert_eq!(array_spec(&[0, 2, 3, 4, 7]), "0,2-4,7");
        assert_eq!(array_spec(&[5]), "5");
    }

    #[test]
    fn queue_entries_name_their_tasks() {
        assert_eq!(entry_indices("123_4"), vec![4]);
        assert_eq!(entry_indices("123_[4-7,9%2]"), vec![4, 5, 6, 7, 9]);
        assert_eq!(entry_indices("123"), Vec::<usize>::new());
    }

    #[test]
    fn quotes_survive_single_quotes() {
        assert_eq!(quote("/tmp/it's here"), r"'/tmp/it'\''s here'");
    }
}
