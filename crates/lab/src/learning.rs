//! What `imitate`, `train` and `eval` share: configs, demonstrations and the environment.

use crate::error::{Context, LabError, Result};
use safeswim_core::demo::DemonstrationSet;
use safeswim_core::overrides;
use safeswim_core::JointPair;
use safeswim_learn::config::PpoConfig;
use safeswim_sim::{TowingTank, TowingTankParams};
use std::path::Path;

/// Reads and checks a learner configuration file. A parse error names the file, line and key
/// itself; any other refusal gets the file as context.
pub fn read_config_file(path: &Path) -> Result<PpoConfig> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading config {}", path.display()))?;
    PpoConfig::parse(&text, &path.display().to_string()).map_err(|e| match e {
        safeswim_learn::LearnError::ConfigToml(_) => e.into(),
        other => LabError::from(other).context(format!("in {}", path.display())),
    })
}

/// The learner configuration: a TOML file or the defaults, then `--set` overrides.
pub fn load_config(path: Option<&Path>, sets: &[String]) -> Result<PpoConfig> {
    let base = match path {
        None => PpoConfig::default(),
        Some(p) => read_config_file(p)?,
    };
    let cfg = apply_sets(&base, sets)?;
    cfg.validate().context("invalid learner configuration")?;
    Ok(cfg)
}

/// `value` with the `--set KEY=VALUE` overrides applied.
pub fn apply_sets<T: serde::Serialize + serde::de::DeserializeOwned>(value: &T, sets: &[String]) -> Result<T> {
    let parsed = overrides::parse_all(sets).context("--set")?;
    overrides::apply(value, &parsed).context("--set")
}

/// Loads the demonstration set, with a hint when it is missing.
pub fn load_demos(path: &Path) -> Result<DemonstrationSet> {
    if !path.exists() {
        crate::error::bail!(
            "demonstrations {} not found: run `safeswim bf-search` first (or pass --demos FILE)",
            path.display()
        );
    }
    DemonstrationSet::load(path).with_context(|| format!("loading demonstrations {}", path.display()))
}

/// The environment settings the demonstrations imply: the phase clock runs at their median gait
/// frequency and episodes start where the first demonstration started.
pub fn env_settings(demos: &DemonstrationSet, params: &TowingTankParams) -> (f64, JointPair) {
    let mut f: Vec<f64> = demos.demos.iter().map(|d| d.gait.freq_hz).collect();
    f.sort_by(f64::total_cmp);
    let clock = f.get(f.len() / 2).copied().unwrap_or(params.observation.phase_clock_hz);
    let pose = demos.demos.first().map(|d| params.limits.clamp(d.gait.angles(0.0))).unwrap_or(params.reset);
    (clock, pose)
}

/// The run's environment: the rig when a rig configuration is given (episode logs in
/// `log_dir`), the towing tank otherwise.
pub fn make_any_env(
    params: &TowingTankParams,
    rig: Option<&safeswim_rig::RigConfig>,
    phase_clock_hz: f64,
    reset_pose: JointPair,
    log_dir: Option<&Path>,
) -> Result<crate::rig_env::AnyEnv> {
    use crate::rig_env::{open_rig, AnyEnv};
    Ok(match rig {
        Some(cfg) => AnyEnv::Rig(Box::new(open_rig(cfg, phase_clock_hz, reset_pose, log_dir)?)),
        None => AnyEnv::Sim(Box::new(make_env(params, phase_clock_hz, reset_pose)?)),
    })
}

/// Switches on the learner config's domain randomisation (`[randomize]`); refused on a rig,
/// whose physics cannot be drawn.
pub fn randomize(env: &mut crate::rig_env::AnyEnv, r: &safeswim_core::randomize::Randomization) -> Result<()> {
    use crate::rig_env::AnyEnv;
    match env {
        _ if r.is_empty() => Ok(()),
        AnyEnv::Sim(t) => t.set_randomization(r.clone()).context("the config's [randomize] table"),
        AnyEnv::Rig(_) => crate::error::bail!("[randomize] draws simulator parameters; a run on the rig cannot use it"),
    }
}

/// A towing tank with the run's phase clock and reset pose.
pub fn make_env(params: &TowingTankParams, phase_clock_hz: f64, reset_pose: JointPair) -> Result<TowingTank> {
    let mut env = TowingTank::new(params.clone())?;
    env.set_phase_clock(phase_clock_hz)?;
    env.set_reset_pose(reset_pose)?;
    Ok(env)
}
