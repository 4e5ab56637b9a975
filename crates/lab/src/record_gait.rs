//! `safeswim record-gait`: turn a trained policy (or a sinusoid) into a gait primitive.
//!
//! The policy runs one episode on the towing tank in inference mode (its mean action); the
//! commanded joint set-points are recorded and the steady cycle is cut out of them
//! ([`safeswim_core::primitive::extract_cycle`]). A sinusoid, such as the BF gait, is sampled
//! over one period. Either way the primitive is what `safeswim swim` plays on the quadruped.

use crate::error::{Context, Result};
use crate::inputs::{load_params, resolve_gait};
use crate::learning::make_env;
use crate::run_dir::RunDir;
use safeswim_core::gait::SinusoidalGait;
use safeswim_core::primitive::{extract_cycle, GaitPrimitive};
use safeswim_learn::eval::{eval_env_seed, inference_episode};
use safeswim_learn::model::ModelSnapshot;
use safeswim_sim::TowingTankParams;
use std::path::{Path, PathBuf};

/// What to record: a trained run's policy or a sinusoid.
#[derive(Debug, Clone)]
pub enum RecordSource {
    /// The policy of a `train` run directory, with the recording episode's noise seed.
    Run {
        /// The run directory.
        dir: PathBuf,
        /// Seed of the recording episode's sensor noise.
        seed: u64,
    },
    /// A sinusoid (a gait file or an inline list), clamped by the parameters' joint limits.
    Sinusoid {
        /// The gait as the user gave it.
        gait: String,
        /// Simulator parameter file; the embedded default when `None`.
        params: Option<PathBuf>,
    },
}

/// Records `source` as a gait primitive and writes it to `out` (default:
/// `RUN_DIR/gait_primitive.json`, or `gait_primitive.json` for a sinusoid). Returns the
/// primitive and where it was written.
pub fn record(source: &RecordSource, out: Option<&Path>) -> Result<(GaitPrimitive, PathBuf)> {
    let (primitive, default_out) = match source {
        RecordSource::Run { dir, seed } => (record_run(dir, *seed)?, RunDir::at(dir).primitive()),
        RecordSource::Sinusoid { gait, params } => {
            let gait = resolve_gait(gait)?;
            let params = load_params(params.as_deref())?;
            (record_sinusoid(&gait, &params, &format!("sinusoid {gait}")), PathBuf::from("gait_primitive.json"))
        }
    };
    let out = out.map_or(default_out, Path::to_path_buf);
    primitive.save(&out).with_context(|| format!("writing {}", out.display()))?;
    Ok((primitive, out))
}

/// Set-points per second of a sampled sinusoid: fine enough that linear playback is within
/// 1e-4 rad of the sinusoid at the paper's amplitudes and frequencies.
const SINUSOID_SAMPLES_PER_SECOND: f64 = 200.0;

/// The policy of `run_dir`, one inference episode, its steady cycle.
pub fn record_run(run_dir: &Path, seed: u64) -> Result<GaitPrimitive> {
    let dir = RunDir::at(run_dir);
    let info = dir.read_info()?;
    let params = dir.read_params()?;
    let mut env = make_env(&params, info.phase_clock_hz, info.reset_pose)?;
    let model = ModelSnapshot::load(&dir.checkpoint()).context("loading the checkpoint")?;
    let mut runner = model.runner()?;
    let trace = inference_episode(&mut runner, &mut env, eval_env_seed(seed, 0)).context("recording episode")?;
    let source = format!("{} seed {} ({})", info.algo, info.seed, run_dir.display());
    let detection = dir.read_config()?.cycle_detection;
    extract_cycle(&trace.commands, detection, source)
        .with_context(|| format!("the policy of {} does not settle into a cycle", run_dir.display()))
}

/// One period of `gait`, clamped to the joint limits as the env would clamp its commands.
pub fn record_sinusoid(gait: &SinusoidalGait, params: &TowingTankParams, source: &str) -> GaitPrimitive {
    let n = (gait.period() * SINUSOID_SAMPLES_PER_SECOND).ceil() as usize;
    let mut p = GaitPrimitive::from_sinusoid(gait, n, source);
    for s in &mut p.setpoints {
        let c = params.limits.clamp(safeswim_core::JointPair::new(s[0], s[1]));
        *s = c.to_array();
    }
    p
}
