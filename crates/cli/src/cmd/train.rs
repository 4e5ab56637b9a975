//! `safeswim train`: one training run of a preset, with a checkpoint after every episode.

use crate::bar::Bar;
use anyhow::Result;
use clap::Args;
use safeswim_lab::progress::Progress;
use safeswim_lab::train::{Session, StartFiles, TrainPlan, TrainSpec};
use safeswim_learn::preset::Preset;
use std::path::PathBuf;

/// Options of `safeswim train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Method preset.
    #[arg(long, value_enum, default_value_t = Preset::AcppoPid)]
    pub algo: Preset,
    /// Master seed (weights, exploration noise, minibatch order, env noise).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Training episodes (one PPO update each), 1 to 1 000 000; the config's value (400) when
    /// omitted.
    #[arg(long)]
    pub episodes: Option<u64>,
    /// Learner configuration (TOML); the documented defaults when omitted.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override a configuration value after the preset, e.g. `--set pid.kp=0.5` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Simulator parameters, demonstrations and imitation model.
    #[command(flatten)]
    pub start: StartArgs,
    /// Run directory; `runs/train/<algo>-s<seed>` when omitted.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Train on the rig this configuration describes (servo bus, force/torque sensor,
    /// carriage) instead of the simulator. With `--resume` it replaces the run's stored rig file
    /// (ports may change between sessions); without it a resumed rig run uses the stored file.
    #[arg(long, value_name = "FILE")]
    pub rig: Option<PathBuf>,
    /// Continue the run in RUN_DIR from its last checkpoint (all other options but `--rig` are
    /// ignored).
    #[arg(long, value_name = "RUN_DIR")]
    pub resume: Option<PathBuf>,
    /// Hide the progress bar.
    #[arg(long)]
    pub no_progress: bool,
    /// Threads for each PPO update: the native engine runs the policy, the reward critic and
    /// the cost critics side by side (at most 3 are used). Results are the same for any value.
    /// 0: one per core, up to 3; at most 1024.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

/// The files a training run starts from; shared by every command that trains.
#[derive(Debug, Clone, Args)]
pub struct StartArgs {
    #[command(flatten)]
    pub params: crate::args::ParamsArg,
    /// Demonstrations (phase clock and start pose of the episodes).
    #[arg(long, default_value = "runs/bf-search/demonstrations.json")]
    pub demos: PathBuf,
    /// Imitation model every IL-initialised preset starts from (`safeswim imitate`).
    #[arg(long, default_value = "runs/il/model.ckpt")]
    pub il: PathBuf,
}

impl StartArgs {
    /// The lab's form.
    pub fn files(&self) -> StartFiles {
        StartFiles { params: self.params.params.clone(), demos: self.demos.clone(), il: self.il.clone() }
    }
}

impl TrainArgs {
    /// The run these options ask for.
    pub fn spec(&self) -> TrainSpec {
        TrainSpec {
            preset: self.algo,
            seed: self.seed,
            episodes: self.episodes,
            config: self.config.clone(),
            sets: self.sets.clone(),
            start: self.start.files(),
            out: self.out.clone(),
            rig: self.rig.clone(),
        }
    }
}

/// Runs the command.
pub fn run(args: &TrainArgs) -> Result<()> {
    // Before the run directory is made.
    safeswim_lab::bounds::threads("--threads", args.threads)?;
    let mut s = match &args.resume {
        Some(root) => Session::resume(root, args.rig.as_deref())?,
        None => Session::start(&TrainPlan::resolve(&args.spec())?)?,
    };
    s.set_threads(args.threads)?;
    tracing::info!("PPO updates on the {} engine", s.update_engine());
    let bar = Bar::new(!args.no_progress, "[{elapsed_precise}] {bar:30} {pos}/{len} episodes {msg}");
    bar.start(s.episodes());
    bar.set_position(s.episode());
    s.run_to_end(|log| {
        bar.set_position(log.episode + 1);
        bar.message(&format!(
            "reward {:.2}  cost {:.3}  λ {:.3}",
            log.ep_ret, log.ep_avg_cost, log.lagrange_multiplier
        ));
    })?;
    bar.clear();
    if let Some(r) = s.rig_report() {
        let t = r.timing;
        println!(
            "rig loop: {} periods, {} deadline misses, jitter p99 {:.3} ms (report: {})",
            t.periods,
            t.deadline_misses,
            t.jitter_p99_ms,
            s.dir().rig_report().display()
        );
    }
    let ret = s.progress().column("Metrics/EpRet").unwrap_or_default();
    let cost = s.progress().column("Metrics/EpAvgCost").unwrap_or_default();
    if let (Some(r), Some(c)) = (ret.last(), cost.last()) {
        println!(
            "episode {}: reward {r:.3}, average cost {c:.4} (limit {})",
            s.progress().rows().len(),
            s.config().cost_limit
        );
    }
    println!("run directory: {}", s.dir().root().display());
    Ok(())
}
