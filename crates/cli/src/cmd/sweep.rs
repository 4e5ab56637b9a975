//! `safeswim sweep`: plan, run, follow, collect and cancel a grid of training runs.

use crate::bar::{Bar, SWEEP_EPISODES};
use anyhow::Result;
use clap::{Args, Subcommand, ValueEnum};
use safeswim_lab::sweep::manifest::Sweep;
use safeswim_lab::sweep::state::Status;
use safeswim_lab::sweep::{self as lab, collect, task, CancelOptions, RunOptions, Started, VariantState};
use std::path::PathBuf;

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

impl From<Backend> for lab::Backend {
    fn from(b: Backend) -> Self {
        match b {
            Backend::Local => lab::Backend::Local,
            Backend::Slurm => lab::Backend::Slurm,
            Backend::Ray => lab::Backend::Ray,
        }
    }
}

#[derive(Debug, Args)]
struct RunArgs {
    /// The sweep manifest (TOML).
    manifest: PathBuf,
    /// Where the tasks run.
    #[arg(long, value_enum, default_value_t = Backend::Local)]
    backend: Backend,
    /// Local: concurrent runs (0: one per core), at most 1024.
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Slurm: partition (else the manifest's `[slurm] partition`, else the cluster's default).
    #[arg(long)]
    partition: Option<String>,
    /// Slurm: time limit per task, e.g. 02:00:00.
    #[arg(long)]
    time: Option<String>,
    /// Slurm: CPUs per task (the update's networks use up to 3), 1 to 1024.
    #[arg(long)]
    cpus_per_task: Option<u32>,
    /// Slurm: at most this many array tasks at once, 1 to 1 000 000.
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
    /// Ray: CPUs reserved per task: more than 0, at most 1024.
    #[arg(long)]
    num_cpus: Option<f64>,
    /// Slurm and Ray: submit and return instead of following the jobs to the end.
    #[arg(long)]
    no_wait: bool,
    /// Slurm and Ray: seconds between polls of the queue, 0.1 to 3600.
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
    /// Evaluation rollouts per run; 1 to 1 000 000.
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
    /// Threads for each PPO update (0: one per core, up to 3), at most 1024.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Who runs this task, for `sweep status` (the backends set it).
    #[arg(long)]
    via: Option<String>,
}

impl RunArgs {
    fn options(&self) -> RunOptions {
        RunOptions {
            manifest: self.manifest.clone(),
            backend: self.backend.into(),
            jobs: self.jobs,
            partition: self.partition.clone(),
            time: self.time.clone(),
            cpus_per_task: self.cpus_per_task,
            max_parallel: self.max_parallel,
            address: self.address.clone(),
            token_file: self.token_file.clone(),
            num_cpus: self.num_cpus,
            no_wait: self.no_wait,
            poll: self.poll,
            exe: self.exe.clone(),
        }
    }
}

impl CancelArgs {
    fn options(&self) -> CancelOptions {
        CancelOptions {
            manifest: self.manifest.clone(),
            backend: self.backend.into(),
            indices: self.indices.clone(),
            address: self.address.clone(),
            token_file: self.token_file.clone(),
        }
    }
}

/// Runs the command.
pub fn run(args: &SweepArgs) -> Result<()> {
    match &args.command {
        SweepCommand::Plan(a) => {
            let sweep = Sweep::load(&a.manifest)?;
            print_plan(&sweep, &lab::states(&sweep));
        }
        SweepCommand::Run(a) => run_sweep(a)?,
        SweepCommand::Status(a) => {
            let sweep = Sweep::load(&a.manifest)?;
            print_status(&sweep, &lab::states(&sweep), a.json)?;
        }
        SweepCommand::Collect(a) => {
            let sweep = Sweep::load(&a.manifest)?;
            let (_, md) = collect::collect(&sweep, a.rollouts, a.eval_seed)?;
            print!("{md}");
            println!("\nwritten to {}/collect.{{md,csv,json}}", sweep.sweep_dir().display());
        }
        SweepCommand::Cancel(a) => {
            let n = lab::cancel(&a.options())?;
            println!("cancelled {n} task(s); `sweep run` resumes them");
        }
        SweepCommand::Task(a) => {
            let sweep = Sweep::load(&a.manifest)?;
            let v = task::run_task(&sweep, a.index, a.threads, a.via.as_deref())?;
            println!("variant {} ({}) done: {}", a.index, v.id, v.dir.display());
        }
    }
    Ok(())
}

fn run_sweep(a: &RunArgs) -> Result<()> {
    let launch = lab::launch(&a.options())?;
    let sweep = &launch.sweep;
    match &launch.started {
        Started::Nothing => {
            println!("sweep {}: nothing to run", sweep.name);
            return print_status(sweep, &lab::states(sweep), false);
        }
        Started::Local => {}
        Started::Slurm(job) => {
            if let Some(job) = job {
                println!("submitted Slurm job {} (array of {} tasks)", job.job_id, job.indices.len());
            }
        }
        Started::Ray { version, submitted } => {
            if !submitted.is_empty() {
                println!("submitted {} Ray jobs to Ray {version}", submitted.len());
            }
        }
    }
    if !launch.waits() {
        return Ok(());
    }
    let bar = Bar::new(!a.no_progress, SWEEP_EPISODES);
    launch.wait(&bar)?;
    bar.clear();
    print_status(sweep, &lab::states(sweep), false)?;
    Ok(lab::check_finished(sweep)?)
}

fn print_plan(sweep: &Sweep, states: &[VariantState]) {
    println!("sweep {}: {} variants under {}", sweep.name, sweep.variants.len(), sweep.out.display());
    println!("{:>5}  {:12}  {:11}  {:>8}  {:40}  settings", "index", "id", "state", "episodes", "run directory");
    for s in states {
        println!(
            "{:>5}  {:12}  {:11}  {:>8}  {:40}  {}",
            s.index,
            s.id,
            s.status.word(),
            s.episodes,
            s.dir.display().to_string(),
            s.label
        );
    }
}

fn print_status(sweep: &Sweep, states: &[VariantState], json: bool) -> Result<()> {
    if json {
        let out: Vec<serde_json::Value> = states
            .iter()
            .map(|s| -> Result<serde_json::Value> {
                let mut v = serde_json::to_value(&s.status)?;
                v["index"] = s.index.into();
                v["id"] = s.id.as_str().into();
                Ok(v)
            })
            .collect::<Result<_>>()?;
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    let count = |w: &str| states.iter().filter(|s| s.status.word() == w).count();
    println!(
        "sweep {}: {} done, {} running, {} failed, {} interrupted, {} pending (of {})",
        sweep.name,
        count("done"),
        count("running"),
        count("failed"),
        count("interrupted"),
        count("pending"),
        states.len()
    );
    for s in states {
        let n = s.episodes;
        let detail = match &s.status {
            Status::Done => format!("{n}/{n} episodes"),
            Status::Running { episodes, via } => format!("{episodes}/{n} episodes, {via}"),
            Status::Interrupted { episodes } | Status::Failed { episodes, .. } => format!("{episodes}/{n} episodes"),
            Status::Pending => String::new(),
        };
        println!("{:>5}  {}  {:11}  {:28}  {}", s.index, s.id, s.status.word(), detail, s.label);
        for line in s.failure.iter().flat_map(|t| t.lines()) {
            println!("         | {line}");
        }
    }
    Ok(())
}
