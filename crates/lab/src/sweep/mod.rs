//! `safeswim sweep`: a grid of training runs from one manifest, run on this machine's cores, as a
//! Slurm job array or as Ray jobs, resumed where it stopped and collected into one table.
//!
//! - [`manifest`]: the manifest, its variants and their content-hash ids;
//! - [`state`]: each variant's state, read from its run directory, and the lease a task holds;
//! - [`task`]: training one variant, and the local backend;
//! - [`slurm`], [`ray`]: the cluster backends;
//! - [`collect`]: evaluation and the per-setting table.
//!
//! Every backend runs the same unit, `safeswim sweep task MANIFEST INDEX`, in-process or as a
//! job, and every backend is idempotent: variants that are done are skipped, interrupted ones
//! resume from their checkpoint, failed ones are tried again and reported with their log's tail.

pub mod collect;
pub mod manifest;
pub mod ray;
pub mod slurm;
pub mod state;
pub mod task;

use crate::bounds;
use crate::error::{bail, Context, Result};
use crate::progress::Progress;
use manifest::Sweep;
use state::{Status, STALE_AFTER};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Where the tasks run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// This machine: a pool over its cores, one run per core.
    Local,
    /// A Slurm job array (`sbatch`, followed with `squeue`).
    Slurm,
    /// Ray jobs through the Jobs REST API of a Ray head.
    Ray,
}

/// What `sweep run` starts and how.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The sweep manifest (TOML).
    pub manifest: PathBuf,
    /// Where the tasks run.
    pub backend: Backend,
    /// Local: concurrent runs (0: one per core).
    pub jobs: usize,
    /// Slurm: partition, over the manifest's.
    pub partition: Option<String>,
    /// Slurm: time limit per task, over the manifest's.
    pub time: Option<String>,
    /// Slurm: CPUs per task, over the manifest's.
    pub cpus_per_task: Option<u32>,
    /// Slurm: most array tasks at once, over the manifest's.
    pub max_parallel: Option<u32>,
    /// Ray: the job server's address, over the manifest's and the environment's.
    pub address: Option<String>,
    /// Ray: file with the auth token, over the manifest's and `RAY_AUTH_TOKEN`.
    pub token_file: Option<PathBuf>,
    /// Ray: CPUs reserved per task, over the manifest's (else 1).
    pub num_cpus: Option<f64>,
    /// Slurm and Ray: submit and return instead of following the jobs.
    pub no_wait: bool,
    /// Slurm and Ray: seconds between polls (at least 0.1).
    pub poll: f64,
    /// Slurm and Ray: the binary the jobs run (else this process's).
    pub exe: Option<PathBuf>,
}

impl RunOptions {
    /// Checks the options' ranges, before anything is written or submitted.
    pub fn check(&self) -> Result<()> {
        bounds::threads("--jobs", self.jobs)?;
        // Cluster limits: a thousand CPUs per task, a million tasks at once.
        if let Some(n) = self.cpus_per_task {
            bounds::count("--cpus-per-task", n, 1..=1024)?;
        }
        if let Some(n) = self.max_parallel {
            bounds::count("--max-parallel", n, 1..=1_000_000)?;
        }
        if let Some(x) = self.num_cpus {
            bounds::real("--num-cpus", x, 0.0, 1024.0, true)?;
        }
        // Faster than ten times a second loads the scheduler; slower than hourly loses track.
        bounds::real("--poll", self.poll, 0.1, 3600.0, false)
    }
}

/// What `sweep cancel` stops.
#[derive(Debug, Clone)]
pub struct CancelOptions {
    /// The sweep manifest (TOML).
    pub manifest: PathBuf,
    /// Which backend's jobs.
    pub backend: Backend,
    /// Only these variant indices; all when empty.
    pub indices: Vec<usize>,
    /// Ray: the job server's address.
    pub address: Option<String>,
    /// Ray: file with the auth token.
    pub token_file: Option<PathBuf>,
}

/// Where one variant stands, for `sweep plan` and `sweep status`.
#[derive(Debug, Clone)]
pub struct VariantState {
    /// Variant index.
    pub index: usize,
    /// Content-hash id.
    pub id: String,
    /// State read from its run directory.
    pub status: Status,
    /// Episodes the manifest asks for.
    pub episodes: u64,
    /// Run directory, relative to the sweep's `out` where it lies below it.
    pub dir: PathBuf,
    /// Group, preset, seed and axis values.
    pub label: String,
    /// A failed variant's log tail (its last lines, else the lease's error).
    pub failure: Option<String>,
}

/// Every variant's state, in index order.
pub fn states(sweep: &Sweep) -> Vec<VariantState> {
    sweep
        .variants
        .iter()
        .map(|v| {
            let status = state::status(&v.dir, STALE_AFTER);
            let failure = match &status {
                Status::Failed { error, .. } => {
                    Some(state::tail(&sweep.log(v.index), 8).unwrap_or_else(|| error.clone()))
                }
                _ => None,
            };
            VariantState {
                index: v.index,
                id: v.id.clone(),
                status,
                episodes: v.episodes,
                dir: v.dir.strip_prefix(&sweep.out).unwrap_or(&v.dir).to_path_buf(),
                label: v.label(),
                failure,
            }
        })
        .collect()
}

/// The variants a run should start tasks for, with their states; running ones are reported.
fn wanted(sweep: &Sweep) -> Vec<(usize, Status)> {
    let mut todo = Vec::new();
    for v in &sweep.variants {
        match state::status(&v.dir, STALE_AFTER) {
            Status::Running { via, .. } => tracing::info!("variant {} is running ({via}): left to it", v.index),
            s if s.wants_task() => todo.push((v.index, s)),
            _ => {}
        }
    }
    todo
}

/// `todo` without the variants an engine still has queued and that have not started: a task
/// that started and died (its lease dead, the engine not yet told) is submitted again.
fn not_queued(todo: Vec<(usize, Status)>, queued: &[usize]) -> Vec<usize> {
    todo.into_iter().filter(|(i, st)| !(queued.contains(i) && *st == Status::Pending)).map(|(i, _)| i).collect()
}

fn ray_client(sweep: &Sweep, address: Option<&str>, token_file: Option<&Path>) -> Result<ray::RayClient> {
    let address = address
        .map(str::to_string)
        .or(sweep.file.ray.address.clone())
        .or(std::env::var("RAY_API_SERVER_ADDRESS").ok())
        .or(std::env::var("RAY_ADDRESS").ok())
        .context("no Ray address: pass --address, set [ray] address or RAY_API_SERVER_ADDRESS")?;
    let token_file = token_file.map(PathBuf::from).or(sweep.file.ray.token_file.clone().map(|f| {
        if f.is_absolute() {
            f
        } else {
            sweep.manifest.parent().unwrap_or(Path::new(".")).join(f)
        }
    }));
    ray::RayClient::new(&address, ray::token(token_file.as_deref())?)
}

/// What [`launch`] started.
#[derive(Debug, Clone)]
pub enum Started {
    /// Every variant is done or running elsewhere, and no cluster task of the sweep is queued.
    Nothing,
    /// The variants left are trained on this machine by [`Launch::wait`].
    Local,
    /// Slurm: the array submitted now, if any (tasks queued earlier are followed too).
    Slurm(Option<slurm::SlurmJob>),
    /// Ray: the jobs submitted now (maybe none: open ones are followed too) to a cluster running
    /// Ray `version`.
    Ray {
        /// The cluster's Ray version.
        version: String,
        /// The new submissions.
        submitted: Vec<ray::Submission>,
    },
}

/// What [`Launch::wait`] follows.
enum Work {
    None,
    Local { jobs: usize },
    Slurm(Vec<slurm::SlurmJob>),
    Ray(ray::RayClient, Vec<ray::Submission>),
}

/// A `sweep run` with its tasks submitted (or found queued), not yet waited for.
pub struct Launch {
    /// The resolved manifest.
    pub sweep: Sweep,
    /// What was started.
    pub started: Started,
    work: Work,
    poll: Duration,
    no_wait: bool,
}

/// Loads the manifest, records it, and submits every variant that wants a task to a cluster
/// backend (the local backend trains them in [`Launch::wait`]).
pub fn launch(opts: &RunOptions) -> Result<Launch> {
    opts.check()?;
    let sweep = Sweep::load(&opts.manifest)?;
    sweep.write_record()?;
    let exe = match &opts.exe {
        Some(p) => std::path::absolute(p)?,
        None => std::env::current_exe().context("locating this binary")?,
    };
    let poll = Duration::from_secs_f64(opts.poll);
    let todo = wanted(&sweep);
    let (started, work) = match opts.backend {
        Backend::Local if todo.is_empty() => (Started::Nothing, Work::None),
        Backend::Local => {
            let jobs =
                if opts.jobs == 0 { std::thread::available_parallelism().map_or(1, |n| n.get()) } else { opts.jobs };
            (Started::Local, Work::Local { jobs })
        }
        Backend::Slurm => {
            // Tasks still queued from an earlier submission are followed, not submitted again.
            let (mut live, queued) = slurm::live(&sweep)?;
            let todo = not_queued(todo, &queued);
            if todo.is_empty() && live.is_empty() {
                (Started::Nothing, Work::None)
            } else {
                let mut job = None;
                if !todo.is_empty() {
                    let mut s = sweep.file.slurm.clone();
                    s.partition = opts.partition.clone().or(s.partition);
                    s.time = opts.time.clone().or(s.time);
                    s.cpus_per_task = opts.cpus_per_task.or(s.cpus_per_task);
                    s.max_parallel = opts.max_parallel.or(s.max_parallel);
                    let j = slurm::submit(&sweep, &s, &todo, &exe)?;
                    live.push(j.clone());
                    job = Some(j);
                }
                (Started::Slurm(job), Work::Slurm(live))
            }
        }
        Backend::Ray => {
            let client = ray_client(&sweep, opts.address.as_deref(), opts.token_file.as_deref())?;
            let version = client.version().context("reaching the Ray job server")?;
            let mut open = ray::open(&sweep, &client)?;
            let queued: Vec<usize> = open.iter().map(|s| s.index).collect();
            let todo = not_queued(todo, &queued);
            if todo.is_empty() && open.is_empty() {
                (Started::Nothing, Work::None)
            } else {
                let mut submitted = Vec::new();
                if !todo.is_empty() {
                    let cpus = opts.num_cpus.or(sweep.file.ray.num_cpus).unwrap_or(1.0);
                    submitted = ray::submit(&sweep, &client, &todo, cpus, &exe)?;
                    open.extend(submitted.iter().cloned());
                }
                (Started::Ray { version, submitted }, Work::Ray(client, open))
            }
        }
    };
    Ok(Launch { sweep, started, work, poll, no_wait: opts.no_wait })
}

impl Launch {
    /// Whether [`Launch::wait`] has anything to do: not when nothing was started, nor for
    /// cluster jobs submitted with `no_wait`.
    pub fn waits(&self) -> bool {
        match self.work {
            Work::None => false,
            Work::Local { .. } => true,
            Work::Slurm(_) | Work::Ray(..) => !self.no_wait,
        }
    }

    /// Trains the variants left on this machine, or follows the cluster's tasks to their end,
    /// with the sweep's episodes on `progress`. Failures are logged; [`check_finished`] says
    /// whether every variant got done.
    pub fn wait(&self, progress: &dyn Progress) -> Result<()> {
        match &self.work {
            Work::None => {}
            Work::Local { jobs } => {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(*jobs).build()?;
                let failures = task::run_local(&self.sweep, &pool, progress)?;
                for (i, e) in &failures {
                    tracing::error!("variant {i}: {e}");
                }
            }
            Work::Slurm(live) => slurm::follow(&self.sweep, live, self.poll, progress)?,
            Work::Ray(client, open) => {
                for (i, st, msg) in ray::follow(&self.sweep, client, open, self.poll, progress)? {
                    tracing::warn!("variant {i}: Ray job ended {st}: {msg}");
                }
            }
        }
        Ok(())
    }
}

/// Refuses a sweep with variants left unfinished (after a run: the failures were logged).
pub fn check_finished(sweep: &Sweep) -> Result<()> {
    let unfinished = sweep.variants.iter().filter(|v| !state::finished(&v.dir)).count();
    if unfinished > 0 {
        bail!("{unfinished} variant(s) not finished; run the sweep again to resume them (failures above)");
    }
    Ok(())
}

/// Cancels the sweep's queued or running cluster tasks; returns how many.
pub fn cancel(opts: &CancelOptions) -> Result<usize> {
    let sweep = Sweep::load(&opts.manifest)?;
    if let Some(i) = opts.indices.iter().find(|&&i| i >= sweep.variants.len()) {
        bail!(
            "--index {i}: the manifest has {} variants (0 to {})",
            sweep.variants.len(),
            sweep.variants.len().saturating_sub(1)
        );
    }
    match opts.backend {
        Backend::Local => bail!("local runs are this machine's processes: stop them with Ctrl-C (they resume)"),
        Backend::Slurm => slurm::cancel(&sweep, &opts.indices),
        Backend::Ray => ray::cancel(
            &sweep,
            &ray_client(&sweep, opts.address.as_deref(), opts.token_file.as_deref())?,
            &opts.indices,
        ),
    }
}
