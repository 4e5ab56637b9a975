//! `safeswim train`: one training run of a preset of the PPO family on the towing tank.
//!
//! After every episode the run writes its `progress.csv` row, TensorBoard scalars and then a
//! checkpoint (atomically). A run killed at any point resumes with `--resume RUN_DIR` from its
//! last checkpoint; rows written after that checkpoint are dropped and recomputed, and the
//! TensorBoard log gets a restart marker, so the resumed run is bit-identical to an
//! uninterrupted one (wall-time columns aside).

use crate::cmd::learning::{env_settings, load_config, load_demos, make_any_env, randomize};
use crate::inputs::load_params;
use crate::output::ensure_dir;
use crate::plot::{write_panels, Panel, Series, PALETTE};
use crate::progress_csv::ProgressLog;
use crate::rig_env::{load_rig, AnyEnv};
use crate::run_dir::{RunDir, RunInfo};
use crate::tensorboard::{list_event_files, wall_time_now, EventWriter};
use crate::error::{bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use safeswim_core::io::write_atomic;
use safeswim_learn::config::PpoConfig;
use safeswim_learn::log::EpisodeLog;
use safeswim_learn::model::ModelSnapshot;
use safeswim_learn::preset::Preset;
use safeswim_learn::trainer::{Initialization, Trainer};
use std::path::PathBuf;

/// Options of `safeswim train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Method preset: ppo, ppo-penalty, cppo-pid, cppo-pid-h, acppo-pid, acppo-pid-no-cycle,
    /// acppo-pid-no-asym, acppo-pid-no-il.
    #[arg(long, default_value = "acppo-pid")]
    pub algo: String,
    /// Master seed (weights, exploration noise, minibatch order, env noise).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Training episodes (one PPO update each); the config's value (400) when omitted.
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
    pub start: StartFiles,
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
    /// 0: one per core, up to 3.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

/// The files a training run starts from; shared by every command that trains.
#[derive(Debug, Clone, Args)]
pub struct StartFiles {
    /// Simulator parameter file (TOML); the embedded default when omitted.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Demonstrations (phase clock and start pose of the episodes).
    #[arg(long, default_value = "runs/bf-search/demonstrations.json")]
    pub demos: PathBuf,
    /// Imitation model every IL-initialised preset starts from (`safeswim imitate`).
    #[arg(long, default_value = "runs/il/model.ckpt")]
    pub il: PathBuf,
}

/// A training run in progress: its directory, env, trainer and logs.
pub struct Session {
    dir: RunDir,
    cfg: PpoConfig,
    env: AnyEnv,
    trainer: Trainer,
    progress: ProgressLog,
    tb: EventWriter,
}

impl Session {
    /// Starts the run `args` describes, or continues `args.resume`.
    pub fn open(args: &TrainArgs) -> Result<Self> {
        let mut s = match &args.resume {
            Some(root) => resume(root, args.rig.as_deref())?,
            None => start(args)?,
        };
        let threads = match args.threads {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()).min(3),
            n => n,
        };
        s.trainer.set_update_threads(threads);
        tracing::debug!(engine = s.trainer.update_engine(), threads, "PPO updates");
        Ok(s)
    }

    /// Episodes completed so far.
    pub fn episode(&self) -> u64 {
        self.trainer.episode()
    }

    /// Episodes the run is configured for.
    pub fn episodes(&self) -> u64 {
        self.cfg.episodes
    }

    /// Trains to the configured episode count: after every episode a log row, TensorBoard
    /// scalars and a checkpoint, then `on_episode`; at the end the learning-curve plot.
    pub fn run_to_end(&mut self, mut on_episode: impl FnMut(&EpisodeLog)) -> Result<()> {
        while !self.trainer.finished() {
            let log = match self.trainer.run_episode(&mut self.env) {
                Ok(log) => log,
                Err(e) => {
                    // A safe stop on the rig: keep its counters; the last checkpoint is untouched.
                    self.env.write_report(&self.dir.rig_report())?;
                    return Err(crate::error::LabError::from(e).context(format!("episode {}", self.trainer.episode())));
                }
            };
            let cols = log.columns();
            // Log first, checkpoint second: a kill in between leaves a row the checkpoint does
            // not cover, which the resume drops and recomputes identically.
            self.progress.push(cols.iter().map(|(_, v)| *v).collect())?;
            // Rows without a periodic evaluation carry NaN in its columns: no scalar there.
            let scalars: Vec<(&str, f32)> =
                cols.iter().filter(|(_, v)| v.is_finite()).map(|(k, v)| (k.as_str(), *v as f32)).collect();
            self.tb.add_scalars(log.episode as i64, wall_time_now(), &scalars)?;
            self.tb.flush()?;
            self.trainer.save_checkpoint(&self.dir.checkpoint()).context("writing the checkpoint")?;
            on_episode(&log);
        }
        self.env.write_report(&self.dir.rig_report())?;
        write_curve(&self.progress, self.cfg.cost_limit, &self.dir.curve())
    }
}

/// The columns of `progress.csv` of a run with config `cfg` (one set per constraint when it
/// has several).
pub fn header(cfg: &PpoConfig) -> Vec<String> {
    let set = cfg.constraint_set();
    let randomized: Vec<&str> = cfg.randomize.0.keys().map(String::as_str).collect();
    EpisodeLog::header(&set.iter().map(|c| c.name.as_str()).collect::<Vec<_>>(), &randomized)
}

/// The preset and the learner configuration a new run of `args` trains with: the config file
/// (or the defaults), the seed and episode count, the preset, then the `--set` overrides.
pub fn resolve_config(args: &TrainArgs) -> Result<(Preset, PpoConfig)> {
    let preset: Preset = args.algo.parse().map_err(|e| crate::error::invalid!("{e}"))?;
    let mut base = load_config(args.config.as_deref(), &[])?;
    base.seed = args.seed;
    if let Some(n) = args.episodes {
        base.episodes = n;
    }
    let cfg = crate::cmd::learning::apply_sets(&preset.apply(base), &args.sets)?;
    cfg.validate().context("invalid learner configuration")?;
    Ok((preset, cfg))
}

fn start(args: &TrainArgs) -> Result<Session> {
    let (preset, cfg) = resolve_config(args)?;
    let params = load_params(args.start.params.as_deref())?;
    let demos = load_demos(&args.start.demos)?;
    let (phase_clock_hz, reset_pose) = env_settings(&demos, &params);
    let dir =
        RunDir::at(&args.out.clone().unwrap_or_else(|| format!("runs/train/{}-s{}", preset.name(), args.seed).into()));
    if dir.checkpoint().exists() {
        bail!("{} already holds a run; continue it with --resume {0} or choose another --out", dir.root().display());
    }
    let init = if cfg.il_init {
        let il = &args.start.il;
        if !il.exists() {
            bail!("imitation model {} not found: run `safeswim imitate` first (or pass --il FILE)", il.display());
        }
        Initialization::Imitation(Box::new(ModelSnapshot::load(il).context("loading the imitation model")?))
    } else {
        Initialization::Scratch
    };
    ensure_dir(dir.root())?;
    let info = RunInfo {
        algo: preset.name().to_string(),
        seed: args.seed,
        phase_clock_hz,
        reset_pose,
        il_model: cfg.il_init.then(|| args.start.il.clone()),
    };
    write_atomic(&dir.info(), serde_json::to_string_pretty(&info)?.as_bytes())?;
    write_atomic(&dir.config(), cfg.to_toml()?.as_bytes())?;
    write_atomic(&dir.params(), params.to_toml_string().as_bytes())?;
    let rig = args.rig.as_deref().map(load_rig).transpose()?;
    if let Some(r) = &rig {
        write_atomic(&dir.rig(), r.to_toml_string().as_bytes())?;
    }
    let mut env = make_any_env(&params, rig.as_ref(), phase_clock_hz, reset_pose, Some(&dir.rig_log()))?;
    randomize(&mut env, &cfg.randomize)?;
    let trainer = Trainer::new(cfg.clone(), init).context("setting up the trainer")?;
    let progress = ProgressLog::new(&dir.progress(), header(&cfg));
    let tb = EventWriter::create(&dir.tensorboard(), preset.name()).context("creating the TensorBoard log")?;
    Ok(Session { dir, cfg, env, trainer, progress, tb })
}

fn resume(root: &std::path::Path, rig_file: Option<&std::path::Path>) -> Result<Session> {
    let dir = RunDir::at(root);
    // A run killed mid-write leaves the temporary of its last atomic write behind.
    let stale = safeswim_core::io::remove_stale_temporaries(dir.root())
        .with_context(|| format!("tidying {}", dir.root().display()))?;
    if stale > 0 {
        tracing::debug!(stale, "removed the temporaries of an interrupted write");
    }
    let info = dir.read_info()?;
    let cfg = dir.read_config()?;
    let params = dir.read_params()?;
    let rig = match rig_file {
        Some(p) => {
            let r = load_rig(p)?;
            write_atomic(&dir.rig(), r.to_toml_string().as_bytes())?;
            Some(r)
        }
        None if dir.rig().exists() => Some(load_rig(&dir.rig())?),
        None => None,
    };
    let mut env = make_any_env(&params, rig.as_ref(), info.phase_clock_hz, info.reset_pose, Some(&dir.rig_log()))?;
    randomize(&mut env, &cfg.randomize)?;
    let trainer = Trainer::resume(&dir.checkpoint()).context("loading the checkpoint")?;
    let done = trainer.episode();
    let progress = ProgressLog::resume(&dir.progress(), header(&cfg), done as usize)?;
    progress.write()?;
    let tb = match list_event_files(&dir.tensorboard())?.last() {
        Some(p) => EventWriter::open_append(p).with_context(|| format!("reopening {}", p.display()))?,
        None => EventWriter::create(&dir.tensorboard(), &info.algo)?,
    };
    let mut s = Session { dir, cfg, env, trainer, progress, tb };
    s.tb.add_session_start(done as i64, wall_time_now())?;
    tracing::info!(
        episode = done,
        events = %s.tb.path().display(),
        dropped_tail_bytes = s.tb.dropped_tail_bytes(),
        "resuming {}",
        root.display()
    );
    Ok(s)
}

/// Reward, average cost (with the cost limit) and λ per episode.
pub fn write_curve(progress: &ProgressLog, cost_limit: f64, path: &std::path::Path) -> Result<()> {
    let col = |name: &str| progress.column(name).unwrap_or_default();
    let ep = col("Train/Episode");
    let line = |label: &str, c: usize, ys: Vec<f64>| Series {
        label: label.into(),
        color: PALETTE[c],
        points: ep.iter().copied().zip(ys).collect(),
    };
    let limit = vec![cost_limit; ep.len()];
    write_panels(
        path,
        "episode",
        &[
            Panel {
                title: "Episode reward".into(),
                y_label: "Σ r".into(),
                series: vec![line("EpRet", 0, col("Metrics/EpRet"))],
            },
            Panel {
                title: "Average cost per step".into(),
                y_label: "N".into(),
                series: vec![line("EpAvgCost", 1, col("Metrics/EpAvgCost")), line("cost limit d", 5, limit)],
            },
            Panel {
                title: "Lagrange multiplier".into(),
                y_label: "λ".into(),
                series: vec![line("λ", 2, col("Metrics/LagrangeMultiplier"))],
            },
        ],
    )
}

/// Runs the command.
pub fn run(args: &TrainArgs) -> Result<()> {
    let mut s = Session::open(args)?;
    tracing::info!("PPO updates on the {} engine", s.trainer.update_engine());
    let bar = if args.no_progress { ProgressBar::hidden() } else { ProgressBar::new(s.episodes()) };
    bar.set_style(
        ProgressStyle::with_template("[{elapsed_precise}] {bar:30} {pos}/{len} episodes {msg}")
            .expect("valid template"),
    );
    bar.set_position(s.episode());
    s.run_to_end(|log| {
        bar.set_position(log.episode + 1);
        bar.set_message(format!(
            "reward {:.2}  cost {:.3}  λ {:.3}",
            log.ep_ret, log.ep_avg_cost, log.lagrange_multiplier
        ));
    })?;
    bar.finish_and_clear();
    if let Some(r) = s.env.rig() {
        let t = r.report().timing;
        println!(
            "rig loop: {} periods, {} deadline misses, jitter p99 {:.3} ms (report: {})",
            t.periods,
            t.deadline_misses,
            t.jitter_p99_ms,
            s.dir.rig_report().display()
        );
    }
    let ret = s.progress.column("Metrics/EpRet").unwrap_or_default();
    let cost = s.progress.column("Metrics/EpAvgCost").unwrap_or_default();
    if let (Some(r), Some(c)) = (ret.last(), cost.last()) {
        println!(
            "episode {}: reward {r:.3}, average cost {c:.4} (limit {})",
            s.progress.rows().len(),
            s.cfg.cost_limit
        );
    }
    println!("run directory: {}", s.dir.root().display());
    Ok(())
}
