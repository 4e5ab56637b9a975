//! `safeswim train`: one training run of a preset of the PPO family on the towing tank.
//!
//! After every episode the run writes its `progress.csv` row, TensorBoard scalars and then a
//! checkpoint (atomically). A run killed at any point resumes with `--resume RUN_DIR` from its
//! last checkpoint; rows written after that checkpoint are dropped and recomputed, and the
//! TensorBoard log gets a restart marker, so the resumed run is bit-identical to an
//! uninterrupted one (wall-time columns aside).

use crate::error::{bail, Context, Result};
use crate::inputs::load_params;
use crate::learning::{env_settings, load_config, load_demos, make_any_env, randomize};
use crate::output::ensure_dir;
use crate::plot::{write_panels, Panel, Series, PALETTE};
use crate::progress_csv::ProgressLog;
use crate::rig_env::{load_rig, AnyEnv};
use crate::run_dir::{RunDir, RunInfo};
use crate::tensorboard::{list_event_files, wall_time_now, EventWriter};
use safeswim_core::io::write_atomic;
use safeswim_core::JointPair;
use safeswim_learn::config::PpoConfig;
use safeswim_learn::log::EpisodeLog;
use safeswim_learn::model::ModelSnapshot;
use safeswim_learn::preset::Preset;
use safeswim_learn::trainer::{Initialization, Trainer};
use safeswim_rig::RigConfig;
use safeswim_sim::TowingTankParams;
use std::path::{Path, PathBuf};

/// The files a training run starts from; shared by every command that trains.
#[derive(Debug, Clone, PartialEq)]
pub struct StartFiles {
    /// Simulator parameter file (TOML); the embedded default when `None`.
    pub params: Option<PathBuf>,
    /// Demonstrations: the phase clock and the start pose of the episodes.
    pub demos: PathBuf,
    /// Imitation model every IL-initialised preset starts from.
    pub il: PathBuf,
}

impl Default for StartFiles {
    /// Where `bf-search` and `imitate` write by default.
    fn default() -> Self {
        StartFiles {
            params: None,
            demos: PathBuf::from("runs/bf-search/demonstrations.json"),
            il: PathBuf::from("runs/il/model.ckpt"),
        }
    }
}

/// A new training run as asked for, before any file is read: what `safeswim train` and
/// `safeswim.train` take.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainSpec {
    /// The method.
    pub preset: Preset,
    /// Master seed (weights, exploration noise, minibatch order, env noise).
    pub seed: u64,
    /// Training episodes; the configuration's value when `None`.
    pub episodes: Option<u64>,
    /// Learner configuration (TOML); the documented defaults when `None`.
    pub config: Option<PathBuf>,
    /// `KEY=VALUE` overrides applied after the preset.
    pub sets: Vec<String>,
    /// Parameters, demonstrations and imitation model.
    pub start: StartFiles,
    /// Run directory; `runs/train/<preset>-s<seed>` when `None`.
    pub out: Option<PathBuf>,
    /// A rig configuration to train on instead of the simulator.
    pub rig: Option<PathBuf>,
}

impl TrainSpec {
    /// A run of `preset` with seed 0 and every other input at its default.
    pub fn new(preset: Preset) -> Self {
        TrainSpec {
            preset,
            seed: 0,
            episodes: None,
            config: None,
            sets: Vec::new(),
            start: StartFiles::default(),
            out: None,
            rig: None,
        }
    }

    /// The learner configuration this run trains with: the config file (or the defaults), the
    /// seed and episode count, the preset, then the overrides; validated.
    pub fn resolve_config(&self) -> Result<PpoConfig> {
        let mut base = load_config(self.config.as_deref(), &[])?;
        base.seed = self.seed;
        if let Some(n) = self.episodes {
            crate::bounds::count("--episodes", n, 1..=safeswim_learn::config::MAX_EPISODES)?;
            base.episodes = n;
        }
        let cfg = crate::learning::apply_sets(&self.preset.apply(base), &self.sets)?;
        cfg.validate().context("invalid learner configuration")?;
        Ok(cfg)
    }

    /// The run directory.
    pub fn out_dir(&self) -> PathBuf {
        self.out.clone().unwrap_or_else(|| format!("runs/train/{}-s{}", self.preset.name(), self.seed).into())
    }
}

/// A new run resolved: every input read and checked, nothing written yet.
#[derive(Debug, Clone)]
pub struct TrainPlan {
    /// The method.
    pub preset: Preset,
    /// The resolved learner configuration (seed included).
    pub config: PpoConfig,
    /// The simulator parameters.
    pub params: TowingTankParams,
    /// Phase-clock frequency the demonstrations imply (Hz).
    pub phase_clock_hz: f64,
    /// Pose every episode starts from.
    pub reset_pose: JointPair,
    /// The imitation model the run starts from, when its preset uses one.
    pub il: Option<PathBuf>,
    /// The rig to train on, if any.
    pub rig: Option<RigConfig>,
    /// The run directory.
    pub out: PathBuf,
}

impl TrainPlan {
    /// Reads and checks what `spec` names. Fails before anything is written.
    pub fn resolve(spec: &TrainSpec) -> Result<Self> {
        let config = spec.resolve_config()?;
        let params = load_params(spec.start.params.as_deref())?;
        let demos = load_demos(&spec.start.demos)?;
        let (phase_clock_hz, reset_pose) = env_settings(&demos, &params);
        let out = spec.out_dir();
        if RunDir::at(&out).checkpoint().exists() {
            bail!("{} already holds a run; continue it with --resume {0} or choose another --out", out.display());
        }
        let il = config.il_init.then(|| spec.start.il.clone());
        if let Some(il) = &il {
            if !il.exists() {
                bail!("imitation model {} not found: run `safeswim imitate` first (or pass --il FILE)", il.display());
            }
        }
        let rig = spec.rig.as_deref().map(load_rig).transpose()?;
        Ok(TrainPlan { preset: spec.preset, config, params, phase_clock_hz, reset_pose, il, rig, out })
    }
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
    /// Starts the run `plan` describes: writes its directory's set-up files.
    pub fn start(plan: &TrainPlan) -> Result<Self> {
        start(plan)
    }

    /// Continues the run in `root` from its last checkpoint; `rig` replaces the stored rig file.
    pub fn resume(root: &Path, rig: Option<&Path>) -> Result<Self> {
        resume(root, rig)
    }

    /// Threads for each PPO update (0: one per core, up to 3); results do not depend on it.
    /// Refuses more than [`crate::bounds::MAX_THREADS`].
    pub fn set_threads(&mut self, threads: usize) -> Result<()> {
        crate::bounds::threads("--threads", threads)?;
        let threads = match threads {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()).min(3),
            n => n,
        };
        self.trainer.set_update_threads(threads);
        tracing::debug!(engine = self.trainer.update_engine(), threads, "PPO updates");
        Ok(())
    }

    /// The run's directory.
    pub fn dir(&self) -> &RunDir {
        &self.dir
    }

    /// The learner configuration it trains with.
    pub fn config(&self) -> &PpoConfig {
        &self.cfg
    }

    /// The rows logged so far.
    pub fn progress(&self) -> &ProgressLog {
        &self.progress
    }

    /// Which engine runs the PPO updates.
    pub fn update_engine(&self) -> &'static str {
        self.trainer.update_engine()
    }

    /// The rig's loop timing and fault report, for a run on hardware.
    pub fn rig_report(&self) -> Option<safeswim_rig::RigReport> {
        self.env.rig().map(|r| r.report())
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
        write_curve(&self.progress, self.cfg.cost_limit, &self.dir.curve())?;
        self.dir.mark_done(self.trainer.episode())
    }
}

/// The columns of `progress.csv` of a run with config `cfg` (one set per constraint when it
/// has several).
pub fn header(cfg: &PpoConfig) -> Vec<String> {
    let set = cfg.constraint_set();
    let randomized: Vec<&str> = cfg.randomize.0.keys().map(String::as_str).collect();
    EpisodeLog::header(&set.iter().map(|c| c.name.as_str()).collect::<Vec<_>>(), &randomized)
}

fn start(plan: &TrainPlan) -> Result<Session> {
    let cfg = &plan.config;
    let dir = RunDir::at(&plan.out);
    let init = match &plan.il {
        Some(il) => {
            Initialization::Imitation(Box::new(ModelSnapshot::load(il).context("loading the imitation model")?))
        }
        None => Initialization::Scratch,
    };
    ensure_dir(dir.root())?;
    let info = RunInfo {
        algo: plan.preset.name().to_string(),
        seed: cfg.seed,
        phase_clock_hz: plan.phase_clock_hz,
        reset_pose: plan.reset_pose,
        il_model: plan.il.clone(),
    };
    write_atomic(&dir.info(), serde_json::to_string_pretty(&info)?.as_bytes())?;
    write_atomic(&dir.config(), cfg.to_toml()?.as_bytes())?;
    write_atomic(&dir.params(), plan.params.to_toml_string().as_bytes())?;
    if let Some(r) = &plan.rig {
        write_atomic(&dir.rig(), r.to_toml_string().as_bytes())?;
    }
    let mut env =
        make_any_env(&plan.params, plan.rig.as_ref(), plan.phase_clock_hz, plan.reset_pose, Some(&dir.rig_log()))?;
    randomize(&mut env, &cfg.randomize)?;
    let trainer = Trainer::new(cfg.clone(), init).context("setting up the trainer")?;
    let progress = ProgressLog::new(&dir.progress(), header(cfg));
    let tb = EventWriter::create(&dir.tensorboard(), plan.preset.name()).context("creating the TensorBoard log")?;
    Ok(Session { dir, cfg: cfg.clone(), env, trainer, progress, tb })
}

fn resume(root: &Path, rig_file: Option<&Path>) -> Result<Session> {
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
