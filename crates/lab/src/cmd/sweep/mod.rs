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

use crate::error::{bail, Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use manifest::Sweep;
use state::{Status, STALE_AFTER};
use std::path::PathBuf;
use std::time::Duration;

/// Options of `safeswim sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    #[command(subcommand)]
    command: SweepCommand,
}

#[derive(Debug, Subcommand)]
enum SweepCommand {
    /// List the variants (index, id, run directory, settings) and what is already finished.
    Plan(ManifestArg),
    /// Train every variant that is not done: locally on all cores, as a Slurm job array or as
    /// Ray jobs. Finished variants are skipped, interrupted ones resume from their checkpoint.
    Run(RunArgs),
    /// Done / running / failed / interrupted / pending per variant, read from the run
    /// directories (whatever backend ran them), with the failures' log tails.
    Status(StatusArgs),
    /// Evaluate every finished variant and aggregate its seeds per setting (mean, IQM, 95 %
    /// bootstrap interval) into collect.md, collect.csv and collect.json.
    Collect(CollectArgs),
    /// Cancel the sweep's queued or running cluster tasks (Slurm: scancel; Ray: stop).
    Cancel(CancelArgs),
    /// Train variant INDEX of the manifest (what each backend's job runs).
    Task(TaskArgs),
}

#[derive(Debug, Args)]
struct ManifestArg {
    /// The sweep manifest (TOML).
    manifest: PathBuf,
}

/// Where the tasks run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Backend {
    /// This machine: a pool over its cores, one run per core.
    Local,
    /// A Slurm job array (`sbatch`, followed with `squeue`).
    Slurm,
    /// Ray jobs through the Jobs REST API of a Ray head.
    Ray,
}

#[derive(Debug, Args)]
struct RunArgs {
    /// The sweep manifest (TOML).
    manifest: PathBuf,
    /// Where the tasks run.
    #[arg(long, value_enum, default_value_t = Backend::Local)]
    backend: Backend,
    /// Local: concurrent runs (0: one per core).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Slurm: partition (else the manifest's `[slurm] partition`, else the cluster's default).
    #[arg(long)]
    partition: Option<String>,
    /// Slurm: time limit per task, e.g. 02:00:00.
    #[arg(long)]
    time: Option<String>,
    /// Slurm: CPUs per task (the update's networks use up to 3).
    #[arg(long)]
    cpus_per_task: Option<u32>,
    /// Slurm: at most this many array tasks at once.
    #[arg(long)]
    max_parallel: Option<u32>,
    /// Ray: the job server's address (else `[ray] address`, else RAY_API_SERVER_ADDRESS or
    /// RAY_ADDRESS), e.g. http://127.0.0.1:8265.
    #[arg(long)]
    address: Option<String>,
    /// Ray: file with the cluster's auth token (else `[ray] token_file`, else RAY_AUTH_TOKEN;
    /// without any, no Authorization header is sent).
    #[arg(long)]
    token_file: Option<PathBuf>,
    /// Ray: CPUs reserved per task.
    #[arg(long)]
    num_cpus: Option<f64>,
    /// Slurm and Ray: submit and return instead of following the jobs to the end.
    #[arg(long)]
    no_wait: bool,
    /// Slurm and Ray: seconds between polls of the queue.
    #[arg(long, default_value_t = 5.0)]
    poll: f64,
    /// Slurm and Ray: the safeswim binary the jobs run (default: this one).
    #[arg(long)]
    exe: Option<PathBuf>,
    /// Hide the progress bar.
    #[arg(long)]
    no_progress: bool,
}

#[derive(Debug, Args)]
struct StatusArgs {
    /// The sweep manifest (TOML).
    manifest: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct CollectArgs {
    /// The sweep manifest (TOML).
    manifest: PathBuf,
    /// Evaluation rollouts per run.
    #[arg(long, default_value_t = 3)]
    rollouts: usize,
    /// Seed of the evaluation episodes.
    #[arg(long, default_value_t = 1000)]
    eval_seed: u64,
}

#[derive(Debug, Args)]
struct CancelArgs {
    /// The sweep manifest (TOML).
    manifest: PathBuf,
    /// Which backend's jobs.
    #[arg(long, value_enum)]
    backend: Backend,
    /// Only these variant indices (repeatable); all when omitted.
    #[arg(long = "index")]
    indices: Vec<usize>,
    /// Ray: the job server's address.
    #[arg(long)]
    address: Option<String>,
    /// Ray: file with the auth token.
    #[arg(long)]
    token_file: Option<PathBuf>,
}

#[derive(Debug, Args)]
struct TaskArgs {
    /// The sweep manifest (TOML).
    manifest: PathBuf,
    /// Variant index (`sweep plan` lists them).
    index: usize,
    /// Threads for each PPO update (0: one per core, up to 3).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Who runs this task, for `sweep status` (the backends set it).
    #[arg(long)]
    via: Option<String>,
}

/// Runs the command.
pub fn run(args: &SweepArgs) -> Result<()> {
    match &args.command {
        SweepCommand::Plan(a) => plan(&Sweep::load(&a.manifest)?),
        SweepCommand::Run(a) => run_sweep(a),
        SweepCommand::Status(a) => status(&Sweep::load(&a.manifest)?, a.json),
        SweepCommand::Collect(a) => {
            let sweep = Sweep::load(&a.manifest)?;
            let (_, md) = collect::collect(&sweep, a.rollouts, a.eval_seed)?;
            print!("{md}");
            println!("\nwritten to {}/collect.{{md,csv,json}}", sweep.sweep_dir().display());
            Ok(())
        }
        SweepCommand::Cancel(a) => cancel(a),
        SweepCommand::Task(a) => task::run_task(&Sweep::load(&a.manifest)?, a.index, a.threads, a.via.as_deref()),
    }
}

fn plan(sweep: &Sweep) -> Result<()> {
    println!("sweep {}: {} variants under {}", sweep.name, sweep.variants.len(), sweep.out.display());
    println!("{:>5}  {:12}  {:11}  {:>8}  {:40}  settings", "index", "id", "state", "episodes", "run directory");
    for v in &sweep.variants {
        let st = state::status(&v.dir, STALE_AFTER);
        let dir = v.dir.strip_prefix(&sweep.out).unwrap_or(&v.dir).display().to_string();
        println!("{:>5}  {:12}  {:11}  {:>8}  {:40}  {}", v.index, v.id, st.word(), v.episodes, dir, v.label());
    }
    Ok(())
}

fn status(sweep: &Sweep, json: bool) -> Result<()> {
    let rows: Vec<(usize, &str, Status)> =
        sweep.variants.iter().map(|v| (v.index, v.id.as_str(), state::status(&v.dir, STALE_AFTER))).collect();
    if json {
        let out: Vec<serde_json::Value> = rows
            .iter()
            .map(|(i, id, st)| {
                let mut v = serde_json::to_value(st).expect("statuses serialise");
                v["index"] = (*i).into();
                v["id"] = (*id).into();
                v
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    let count = |w: &str| rows.iter().filter(|(_, _, s)| s.word() == w).count();
    println!(
        "sweep {}: {} done, {} running, {} failed, {} interrupted, {} pending (of {})",
        sweep.name,
        count("done"),
        count("running"),
        count("failed"),
        count("interrupted"),
        count("pending"),
        rows.len()
    );
    for ((i, id, st), v) in rows.iter().zip(&sweep.variants) {
        let detail = match st {
            Status::Done => format!("{}/{} episodes", v.episodes, v.episodes),
            Status::Running { episodes, via } => format!("{episodes}/{} episodes, {via}", v.episodes),
            Status::Interrupted { episodes } | Status::Failed { episodes, .. } => {
                format!("{episodes}/{} episodes", v.episodes)
            }
            Status::Pending => String::new(),
        };
        println!("{i:>5}  {id}  {:11}  {:28}  {}", st.word(), detail, v.label());
        if let Status::Failed { error, .. } = st {
            let tail = state::tail(&sweep.log(*i), 8).unwrap_or_else(|| error.clone());
            for line in tail.lines() {
                println!("         | {line}");
            }
        }
    }
    Ok(())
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

fn ray_client(sweep: &Sweep, address: Option<&str>, token_file: Option<&std::path::Path>) -> Result<ray::RayClient> {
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
            sweep.manifest.parent().unwrap_or(std::path::Path::new(".")).join(f)
        }
    }));
    ray::RayClient::new(&address, ray::token(token_file.as_deref())?)
}

fn run_sweep(a: &RunArgs) -> Result<()> {
    let sweep = Sweep::load(&a.manifest)?;
    sweep.write_record()?;
    let show = !a.no_progress;
    let exe = match &a.exe {
        Some(p) => std::path::absolute(p)?,
        None => std::env::current_exe().context("locating this binary")?,
    };
    let poll = Duration::from_secs_f64(a.poll.max(0.1));
    let todo = wanted(&sweep);
    match a.backend {
        Backend::Local => {
            if todo.is_empty() {
                println!("sweep {}: nothing to run", sweep.name);
                return status(&sweep, false);
            }
            let jobs = if a.jobs == 0 { std::thread::available_parallelism().map_or(1, |n| n.get()) } else { a.jobs };
            let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build()?;
            let failures = task::run_local(&sweep, &pool, &crate::progress::Silent)?; // TODO(sweep→cli): the bar
            for (i, e) in &failures {
                tracing::error!("variant {i}: {e}");
            }
        }
        Backend::Slurm => {
            // Tasks still queued from an earlier submission are followed, not submitted again.
            let (mut live, queued) = slurm::live(&sweep)?;
            let todo = not_queued(todo, &queued);
            if todo.is_empty() && live.is_empty() {
                println!("sweep {}: nothing to run", sweep.name);
                return status(&sweep, false);
            }
            if !todo.is_empty() {
                let mut s = sweep.file.slurm.clone();
                s.partition = a.partition.clone().or(s.partition);
                s.time = a.time.clone().or(s.time);
                s.cpus_per_task = a.cpus_per_task.or(s.cpus_per_task);
                s.max_parallel = a.max_parallel.or(s.max_parallel);
                let job = slurm::submit(&sweep, &s, &todo, &exe)?;
                println!("submitted Slurm job {} (array of {} tasks)", job.job_id, todo.len());
                live.push(job);
            }
            if a.no_wait {
                return Ok(());
            }
            slurm::follow(&sweep, &live, poll, show)?;
        }
        Backend::Ray => {
            let client = ray_client(&sweep, a.address.as_deref(), a.token_file.as_deref())?;
            let version = client.version().context("reaching the Ray job server")?;
            let mut open = ray::open(&sweep, &client)?;
            let queued: Vec<usize> = open.iter().map(|s| s.index).collect();
            let todo = not_queued(todo, &queued);
            if todo.is_empty() && open.is_empty() {
                println!("sweep {}: nothing to run", sweep.name);
                return status(&sweep, false);
            }
            if !todo.is_empty() {
                let cpus = a.num_cpus.or(sweep.file.ray.num_cpus).unwrap_or(1.0);
                let subs = ray::submit(&sweep, &client, &todo, cpus, &exe)?;
                println!("submitted {} Ray jobs to Ray {version}", subs.len());
                open.extend(subs);
            }
            if a.no_wait {
                return Ok(());
            }
            for (i, st, msg) in ray::follow(&sweep, &client, &open, poll, show)? {
                tracing::warn!("variant {i}: Ray job ended {st}: {msg}");
            }
        }
    }
    status(&sweep, false)?;
    let unfinished = sweep.variants.iter().filter(|v| !state::finished(&v.dir)).count();
    if unfinished > 0 {
        bail!("{unfinished} variant(s) not finished; run the sweep again to resume them (failures above)");
    }
    Ok(())
}

fn cancel(a: &CancelArgs) -> Result<()> {
    let sweep = Sweep::load(&a.manifest)?;
    let n = match a.backend {
        Backend::Local => bail!("local runs are this machine's processes: stop them with Ctrl-C (they resume)"),
        Backend::Slurm => slurm::cancel(&sweep, &a.indices)?,
        Backend::Ray => {
            ray::cancel(&sweep, &ray_client(&sweep, a.address.as_deref(), a.token_file.as_deref())?, &a.indices)?
        }
    };
    println!("cancelled {n} task(s); `sweep run` resumes them");
    Ok(())
}
