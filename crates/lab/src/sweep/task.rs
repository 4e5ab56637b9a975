//! Training one variant (what every backend runs), and the local backend: a pool over the cores.

use super::manifest::{Sweep, Variant};
use super::state::{self, Claim, Status, STALE_AFTER};
use crate::error::{bail, Context, Result};
use crate::progress::Progress;
use rayon::prelude::*;
use std::io::Write;
use std::time::{Duration, Instant};

/// Trains `v` to its last episode (resuming its checkpoint), holding its lease meanwhile; a
/// finished variant is left alone. `via` says who runs it; `on_episode` is called after every
/// episode. An error is written to the lease and appended to the variant's log.
pub fn train_variant(
    sweep: &Sweep,
    v: &Variant,
    via: &str,
    threads: usize,
    mut on_episode: impl FnMut(),
) -> Result<()> {
    if state::finished(&v.dir) {
        return Ok(());
    }
    let mut claim = Claim::take(&v.dir, via, STALE_AFTER)?;
    let mut last = Instant::now();
    let result = (|| -> Result<()> {
        let mut s = v.open_session(threads)?;
        if s.episodes() != v.episodes {
            bail!(
                "the run in {} was configured for {} episodes, the manifest asks {}",
                v.dir.display(),
                s.episodes(),
                v.episodes
            );
        }
        s.run_to_end(|_| {
            // A refresh per second is plenty for a lease that goes stale after minutes.
            if last.elapsed() >= Duration::from_secs(1) {
                last = Instant::now();
                if let Err(e) = claim.refresh() {
                    tracing::warn!("{}", e.chain());
                }
            }
            on_episode();
        })
    })();
    match result {
        Ok(()) => claim.release(),
        Err(e) => {
            let text = e.chain();
            append_log(&sweep.log(v.index), &format!("variant {} ({}) failed: {text}", v.index, v.id));
            claim.fail(&text)?;
            Err(e)
        }
    }
}

/// Appends a line to a variant's task log (best effort: the lease keeps any error too).
pub fn append_log(path: &std::path::Path, line: &str) {
    let _ = crate::output::ensure_dir(path.parent().unwrap_or(std::path::Path::new(".")));
    if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(path) {
        let _ = writeln!(f, "{line}");
    }
}

/// Starts `progress` on a sweep: its length is every variant's episodes, its position the
/// episodes already trained, its message the number of runs.
pub fn start_episodes(sweep: &Sweep, progress: &dyn Progress) {
    progress.start(sweep.variants.iter().map(|v| v.episodes).sum());
    progress.message(&format!("episodes of {} runs", sweep.variants.len()));
    progress.set_position(episodes_done(sweep));
}

/// Episodes trained so far over the sweep, read from the run directories.
pub fn episodes_done(sweep: &Sweep) -> u64 {
    sweep
        .variants
        .iter()
        .map(|v| if state::finished(&v.dir) { v.episodes } else { state::episodes_logged(&v.dir).min(v.episodes) })
        .sum()
}

/// The local backend: every variant that is not done or running elsewhere, on `pool`, one
/// single-threaded run per worker (the runs, not the networks of one update, share the cores).
/// Returns the failures as `(index, error)`.
pub fn run_local(sweep: &Sweep, pool: &rayon::ThreadPool, progress: &dyn Progress) -> Result<Vec<(usize, String)>> {
    sweep.write_record()?;
    let todo: Vec<&Variant> =
        sweep.variants.iter().filter(|v| state::status(&v.dir, STALE_AFTER).wants_task()).collect();
    let skipped = sweep.variants.len() - todo.len();
    if skipped > 0 {
        tracing::info!("{skipped} of {} variants already done or running elsewhere", sweep.variants.len());
    }
    start_episodes(sweep, progress);
    let failures = pool.install(|| {
        todo.par_iter()
            .filter_map(|v| {
                train_variant(sweep, v, "local", 1, || progress.advance(1))
                    .err()
                    .map(|e| (v.index, format!("{}: {}", v.label(), e.chain())))
            })
            .collect::<Vec<_>>()
    });
    progress.finish();
    Ok(failures)
}

/// `sweep task MANIFEST INDEX`: the unit a cluster job runs; `via` names the job (else Slurm's
/// job id when there is one). Returns the variant, done.
pub fn run_task<'a>(sweep: &'a Sweep, index: usize, threads: usize, via: Option<&str>) -> Result<&'a Variant> {
    crate::bounds::threads("--threads", threads)?;
    let n = sweep.variants.len();
    let v = sweep
        .variants
        .get(index)
        .with_context(|| format!("INDEX {index}: the manifest has {n} variants (0 to {})", n.saturating_sub(1)))?;
    let via = match (via, std::env::var("SLURM_JOB_ID")) {
        (Some(v), _) => v.to_string(),
        (None, Ok(job)) => format!("slurm {job}"),
        (None, Err(_)) => "task".to_string(),
    };
    // 0 (one per core, up to 3) is resolved where the session sets its threads.
    tracing::info!(index, id = %v.id, dir = %v.dir.display(), "training {}", v.label());
    train_variant(sweep, v, &via, threads, || {})?;
    match state::status(&v.dir, STALE_AFTER) {
        Status::Done => Ok(v),
        other => bail!("variant {index} ended {} instead of done", other.word()),
    }
}
