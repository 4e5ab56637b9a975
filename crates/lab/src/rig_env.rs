//! The environment a command runs on: the simulator, or the rig of a `--rig FILE`.

use crate::error::{Context, Result};
use safeswim_core::{Action, Env, EnvError, EnvSpec, JointPair, Observation, Step};
use safeswim_rig::{RigConfig, RigEnv};
use safeswim_sim::TowingTank;
use std::path::Path;

/// The simulator or the rig, behind one [`Env`].
pub enum AnyEnv {
    /// The towing-tank simulator.
    Sim(Box<TowingTank>),
    /// Real hardware (or its emulators).
    Rig(Box<RigEnv>),
}

impl AnyEnv {
    /// The rig, if this is one.
    pub fn rig(&self) -> Option<&RigEnv> {
        match self {
            AnyEnv::Rig(r) => Some(r),
            AnyEnv::Sim(_) => None,
        }
    }

    /// Writes the rig's counters (timing, faults) to `path`; nothing for the simulator.
    pub fn write_report(&self, path: &Path) -> Result<()> {
        if let Some(r) = self.rig() {
            crate::output::write_json(path, &r.report())?;
        }
        Ok(())
    }
}

impl Env for AnyEnv {
    fn spec(&self) -> EnvSpec {
        match self {
            AnyEnv::Sim(e) => e.spec(),
            AnyEnv::Rig(e) => e.spec(),
        }
    }

    fn reset(&mut self, seed: u64) -> Result<Observation, EnvError> {
        match self {
            AnyEnv::Sim(e) => e.reset(seed),
            AnyEnv::Rig(e) => e.reset(seed),
        }
    }

    fn step(&mut self, action: Action) -> Result<Step, EnvError> {
        match self {
            AnyEnv::Sim(e) => e.step(action),
            AnyEnv::Rig(e) => e.step(action),
        }
    }

    fn episode_params(&self) -> Vec<(String, f64)> {
        match self {
            AnyEnv::Sim(e) => e.episode_params(),
            AnyEnv::Rig(e) => e.episode_params(),
        }
    }
}

/// Loads a rig file.
pub fn load_rig(path: &Path) -> Result<RigConfig> {
    RigConfig::load(path).with_context(|| format!("loading rig config {}", path.display()))
}

/// Opens the rig with the run's phase clock and start pose (clamped into the rig's limits);
/// Ctrl-C becomes a safe stop; episode logs go to `log_dir` when given.
pub fn open_rig(cfg: &RigConfig, phase_clock_hz: f64, reset_pose: JointPair, log_dir: Option<&Path>) -> Result<RigEnv> {
    safeswim_rig::signal::install().context("installing the Ctrl-C handler")?;
    let mut env = RigEnv::open(cfg.clone()).context("opening the rig")?;
    env.watch_sigint(true);
    env.set_phase_clock(phase_clock_hz)?;
    env.set_reset_pose(cfg.limits.clamp(reset_pose))?;
    if let Some(d) = log_dir {
        env.set_log_dir(d)?;
    }
    tracing::info!(port = %cfg.bus.port, sensor = %cfg.sensor.address, steps = env_steps(&env), "rig open");
    Ok(env)
}

fn env_steps(e: &RigEnv) -> usize {
    e.spec().episode_steps
}
