//! Run directories of `train`: what a run leaves on disk, and how a resume finds it.
//!
//! ```text
//! RUN_DIR/
//!   run.json            how the run was set up (preset, seed, env settings, files used)
//!   config.toml         the resolved learner configuration
//!   params.toml         the resolved simulator parameters
//!   checkpoint.ckpt     weights, optimiser, λ/PID and RNG state after the last episode (atomic)
//!   progress.csv        one row per episode, OmniSafe-style columns
//!   tb/                 TensorBoard event files
//!   learning_curve.svg  reward, average cost (with the cost limit) and λ per episode
//!   done.json           written last, when every configured episode is trained
//!   eval.json           written by `safeswim eval`
//!   gait_primitive.json one steady cycle of the policy's commands (`safeswim record-gait`)
//!   rig.toml            the rig configuration (runs on hardware with `--rig` only)
//!   rig-log/            one CSV per rig episode, flushed at every episode end and safe stop
//!   rig_report.json     loop timing and fault counters of the rig
//! ```

use crate::error::{Context, Result};
use safeswim_core::JointPair;
use safeswim_learn::config::PpoConfig;
use safeswim_sim::TowingTankParams;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// How a run was set up: enough to rebuild its environment on resume or evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// Preset name (`acppo-pid`, …).
    pub algo: String,
    /// Master seed.
    pub seed: u64,
    /// Phase-clock frequency of the observation (Hz): the demonstrations' gait frequency.
    pub phase_clock_hz: f64,
    /// Pose every episode starts from (servo coordinates): the first demonstration's start.
    pub reset_pose: JointPair,
    /// Imitation model the run started from, if any.
    pub il_model: Option<PathBuf>,
}

/// The paths of one run directory.
#[derive(Debug, Clone)]
pub struct RunDir {
    root: PathBuf,
}

impl RunDir {
    /// The run directory at `root` (not created).
    pub fn at(root: &Path) -> Self {
        RunDir { root: root.to_path_buf() }
    }

    /// Its root.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `run.json`.
    pub fn info(&self) -> PathBuf {
        self.root.join("run.json")
    }
    /// `config.toml`.
    pub fn config(&self) -> PathBuf {
        self.root.join("config.toml")
    }
    /// `params.toml`.
    pub fn params(&self) -> PathBuf {
        self.root.join("params.toml")
    }
    /// `checkpoint.ckpt`.
    pub fn checkpoint(&self) -> PathBuf {
        self.root.join("checkpoint.ckpt")
    }
    /// `progress.csv`.
    pub fn progress(&self) -> PathBuf {
        self.root.join("progress.csv")
    }
    /// `tb/`.
    pub fn tensorboard(&self) -> PathBuf {
        self.root.join("tb")
    }
    /// `learning_curve.svg`.
    pub fn curve(&self) -> PathBuf {
        self.root.join("learning_curve.svg")
    }
    /// `done.json`: the marker that the run trained to its end.
    pub fn done_marker(&self) -> PathBuf {
        self.root.join("done.json")
    }

    /// Whether the run trained every configured episode and wrote its outputs.
    pub fn is_done(&self) -> bool {
        self.done_marker().exists() && self.checkpoint().exists()
    }

    /// Marks the run as trained to its end after `episodes` episodes (written atomically, last).
    pub fn mark_done(&self, episodes: u64) -> Result<()> {
        crate::output::write_json(&self.done_marker(), &serde_json::json!({ "episodes": episodes }))
    }

    /// `eval.json`.
    pub fn eval(&self) -> PathBuf {
        self.root.join("eval.json")
    }

    /// `gait_primitive.json`.
    pub fn primitive(&self) -> PathBuf {
        self.root.join("gait_primitive.json")
    }

    /// `rig.toml`.
    pub fn rig(&self) -> PathBuf {
        self.root.join("rig.toml")
    }
    /// `rig-log/`.
    pub fn rig_log(&self) -> PathBuf {
        self.root.join("rig-log")
    }
    /// `rig_report.json`.
    pub fn rig_report(&self) -> PathBuf {
        self.root.join("rig_report.json")
    }

    /// Reads the resolved learner configuration.
    pub fn read_config(&self) -> Result<PpoConfig> {
        crate::learning::read_config_file(&self.config())
    }

    /// Reads the first `episodes` rows of `progress.csv`, whose columns must be the ones this
    /// build writes for the run's configuration.
    pub fn read_progress(&self, episodes: usize) -> Result<crate::progress_csv::ProgressLog> {
        crate::progress_csv::ProgressLog::resume(&self.progress(), crate::train::header(&self.read_config()?), episodes)
    }

    /// Reads the resolved simulator parameters.
    pub fn read_params(&self) -> Result<TowingTankParams> {
        Ok(TowingTankParams::load(&self.params())?)
    }

    /// Reads `run.json`.
    pub fn read_info(&self) -> Result<RunInfo> {
        let p = self.info();
        let text = std::fs::read_to_string(&p)
            .with_context(|| format!("{} is not a run directory (no readable run.json)", self.root.display()))?;
        serde_json::from_str(&text).with_context(|| format!("{} is malformed", p.display()))
    }
}
