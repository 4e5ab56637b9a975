//! `safeswim record-gait`: turn a trained policy (or a sinusoid) into a gait primitive.
//!
//! The policy runs one episode on the towing tank in inference mode (its mean action); the
//! commanded joint set-points are recorded and the steady cycle is cut out of them
//! ([`safeswim_core::primitive::extract_cycle`]). A sinusoid, such as the BF gait, is sampled
//! over one period. Either way the primitive is what `safeswim swim` plays on the quadruped.

use crate::cmd::learning::make_env;
use crate::inputs::{load_params, resolve_gait};
use crate::run_dir::RunDir;
use crate::error::{bail, Context, Result};
use clap::Args;
use safeswim_core::gait::SinusoidalGait;
use safeswim_core::primitive::{extract_cycle, GaitPrimitive};
use safeswim_learn::eval::{eval_env_seed, inference_episode};
use safeswim_learn::model::ModelSnapshot;
use safeswim_sim::TowingTankParams;
use std::path::{Path, PathBuf};

/// Options of `safeswim record-gait`.
#[derive(Debug, Args)]
pub struct RecordGaitArgs {
    /// Run directory of `safeswim train` whose policy is recorded.
    #[arg(required_unless_present = "gait", conflicts_with = "gait")]
    pub run_dir: Option<PathBuf>,
    /// Record a sinusoid instead: a gait file (e.g. `bf_gait.json`) or an inline list.
    #[arg(long)]
    pub gait: Option<String>,
    /// Seed of the recording episode's sensor noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Simulator parameters for `--gait` (their joint limits clamp the sinusoid).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Output file; `RUN_DIR/gait_primitive.json` or `gait_primitive.json` when omitted.
    #[arg(long)]
    pub out: Option<PathBuf>,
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

/// Runs the command.
pub fn run(args: &RecordGaitArgs) -> Result<()> {
    let (primitive, default_out) = match (&args.run_dir, &args.gait) {
        (Some(dir), None) => (record_run(dir, args.seed)?, RunDir::at(dir).primitive()),
        (None, Some(g)) => {
            let gait = resolve_gait(g)?;
            let params = load_params(args.params.as_deref())?;
            (record_sinusoid(&gait, &params, &format!("sinusoid {gait}")), PathBuf::from("gait_primitive.json"))
        }
        _ => bail!("give either a run directory or --gait"),
    };
    let out = args.out.clone().unwrap_or(default_out);
    primitive.save(&out).with_context(|| format!("writing {}", out.display()))?;
    println!(
        "cycle of {:.3} s ({} set-points, closure error {:.4} rad) from {}",
        primitive.period_s,
        primitive.len(),
        primitive.closure_error_rad,
        primitive.source
    );
    println!("wrote {}", out.display());
    Ok(())
}
