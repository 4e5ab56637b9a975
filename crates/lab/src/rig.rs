//! `safeswim rig`: check the devices of a rig, run the emulators, measure the loop.

use crate::bounds;
use crate::error::{bail, Context, Result};
use crate::inputs::load_params;
use crate::rig_env::{load_rig, open_rig};
use safeswim_core::{Action, Env};
use safeswim_rig::check::CheckReport;
use safeswim_rig::emulator::{Emulator, Faults, RobotEmulator};
use safeswim_rig::quad::QuadRigConfig;
use safeswim_rig::{RigConfig, RigReport};
use safeswim_sim::TankPlant;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

/// The rarest fault a `--…-one-in` option injects: one in a million.
pub const MAX_ONE_IN: u32 = 1_000_000;

/// What `safeswim rig emulate` emulates and how.
#[derive(Debug, Clone)]
pub struct EmulateOptions {
    /// Rig file to emulate; its port and sensor address are replaced by the emulators'.
    pub config: PathBuf,
    /// Where to write the rig file with the emulators' port and address, if anywhere.
    pub write_config: Option<PathBuf>,
    /// Simulator parameter file of the plant; the embedded default when `None`.
    pub params: Option<PathBuf>,
    /// Seed of the plant's sensor noise.
    pub seed: u64,
    /// Drop one RDT record in this many (0: none).
    pub drop_one_in: u32,
    /// Reorder one RDT record in this many (0: none).
    pub swap_one_in: u32,
    /// Corrupt the CRC of one servo status packet in this many (0: none).
    pub corrupt_one_in: u32,
    /// Stop after this many seconds (0: at Ctrl-C only).
    pub seconds: f64,
}

/// What `safeswim rig emulate-robot` emulates and how.
#[derive(Debug, Clone)]
pub struct EmulateRobotOptions {
    /// Quadruped rig file to emulate; its port, tracker and hooks are replaced by the emulator's.
    pub config: PathBuf,
    /// Where to write the rig file with the emulator's port, tracker and hooks.
    pub write_config: PathBuf,
    /// Limb parameter file of the simulated robot; the embedded default when `None`.
    pub params: Option<PathBuf>,
    /// Body and tank parameter file; the embedded default when `None`.
    pub quad_params: Option<PathBuf>,
    /// Seed of the body's start disturbance.
    pub seed: u64,
    /// Rate of the emulated tracker's pose lines (Hz).
    pub tracker_hz: f64,
    /// Stop after this many seconds (0: at Ctrl-C only).
    pub seconds: f64,
}

/// What `safeswim rig bench` runs.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// Rig file.
    pub rig: PathBuf,
    /// Control steps to run, over as many episodes as that takes.
    pub steps: usize,
}

/// The towing-tank emulators, started and serving.
pub struct TankEmulation {
    emu: Emulator,
    cfg: RigConfig,
    write_config: Option<PathBuf>,
    seconds: f64,
}

impl TankEmulation {
    /// Starts the emulators `o` describes, driven by the towing-tank simulator, and writes the
    /// filled-in rig file when asked to.
    pub fn start(o: &EmulateOptions) -> Result<Self> {
        for (option, n) in
            [("--drop-one-in", o.drop_one_in), ("--swap-one-in", o.swap_one_in), ("--corrupt-one-in", o.corrupt_one_in)]
        {
            bounds::count(option, n, 0..=u64::from(MAX_ONE_IN))?;
        }
        bounds::duration_or_zero("--seconds", o.seconds)?;
        let cfg = load_rig(&o.config)?;
        let params = load_params(o.params.as_deref())?;
        let faults = Arc::new(Faults::default());
        faults.rdt_drop_one_in.store(o.drop_one_in, Ordering::SeqCst);
        faults.rdt_swap_one_in.store(o.swap_one_in, Ordering::SeqCst);
        faults.dxl_corrupt_one_in.store(o.corrupt_one_in, Ordering::SeqCst);
        let plant = TankPlant::new(&params, o.seed)?;
        safeswim_rig::signal::install().context("installing the Ctrl-C handler")?;
        let emu = Emulator::start(&cfg, Box::new(plant), faults).context("starting the emulators")?;
        let filled = emu.rig_config();
        if let Some(p) = &o.write_config {
            let text = format!(
                "# Written by `safeswim rig emulate`; valid while that process runs.\n{}",
                filled.to_toml_string()
            );
            safeswim_core::io::write_atomic(p, text.as_bytes()).with_context(|| format!("writing {}", p.display()))?;
        }
        Ok(TankEmulation { emu, cfg, write_config: o.write_config.clone(), seconds: o.seconds })
    }

    /// The running emulators (where they listen).
    pub fn emulator(&self) -> &Emulator {
        &self.emu
    }

    /// The rig file as it was read.
    pub fn config(&self) -> &RigConfig {
        &self.cfg
    }

    /// The rig file written for `--rig`, if one was asked for.
    pub fn written_config(&self) -> Option<&Path> {
        self.write_config.as_deref()
    }

    /// Serves until Ctrl-C (or the options' seconds), stops the emulators and removes the
    /// written rig file.
    pub fn serve(self) {
        serve(self.seconds);
        drop(self.emu);
        if let Some(p) = &self.write_config {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// The whole-robot emulator, started and serving.
pub struct RobotEmulation {
    emu: RobotEmulator,
    cfg: QuadRigConfig,
    write_config: PathBuf,
    seconds: f64,
}

impl RobotEmulation {
    /// Starts the robot emulator `o` describes, driven by the quadruped simulator, and writes the
    /// filled-in rig file.
    pub fn start(o: &EmulateRobotOptions) -> Result<Self> {
        // A motion-capture system streams at tens to hundreds of hertz.
        bounds::real("--tracker-hz", o.tracker_hz, 0.0, 1000.0, true)?;
        bounds::duration_or_zero("--seconds", o.seconds)?;
        let cfg = QuadRigConfig::load(&o.config)?;
        let limb = load_params(o.params.as_deref())?;
        let body = crate::swim::load_quad_params(o.quad_params.as_deref())?;
        let plant = safeswim_sim::QuadPlant::new(&limb, body, [limb.reset; 4], o.seed)?;
        safeswim_rig::signal::install().context("installing the Ctrl-C handler")?;
        let emu = RobotEmulator::start(&cfg, Box::new(plant), Arc::new(Faults::default()), o.tracker_hz)
            .context("starting the robot emulator")?;
        let text = format!(
            "# Written by `safeswim rig emulate-robot`; valid while that process runs.\n{}",
            emu.rig_config().to_toml_string()
        );
        safeswim_core::io::write_atomic(&o.write_config, text.as_bytes())
            .with_context(|| format!("writing {}", o.write_config.display()))?;
        Ok(RobotEmulation { emu, cfg, write_config: o.write_config.clone(), seconds: o.seconds })
    }

    /// The running emulator (where it listens).
    pub fn emulator(&self) -> &RobotEmulator {
        &self.emu
    }

    /// The rig file as it was read.
    pub fn config(&self) -> &QuadRigConfig {
        &self.cfg
    }

    /// The rig file written for `swim --rig`.
    pub fn written_config(&self) -> &Path {
        &self.write_config
    }

    /// Serves until Ctrl-C (or the options' seconds), stops the emulator and removes the
    /// written rig file.
    pub fn serve(self) {
        serve(self.seconds);
        drop(self.emu);
        let _ = std::fs::remove_file(&self.write_config);
    }
}

/// Waits for Ctrl-C, or `seconds` when positive.
fn serve(seconds: f64) {
    let started = std::time::Instant::now();
    while !safeswim_rig::signal::interrupted() {
        if seconds > 0.0 && started.elapsed().as_secs_f64() >= seconds {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// What `rig check` found on the devices of one rig file.
#[derive(Debug, Clone)]
pub struct RigCheck {
    /// The rig file as it was read.
    pub config: RigConfig,
    /// What each device answered.
    pub report: CheckReport,
}

impl RigCheck {
    /// Fails unless every device answered.
    pub fn verdict(&self) -> Result<()> {
        if !self.report.ok() {
            bail!("not every device answered");
        }
        Ok(())
    }
}

/// Pings the devices of the rig file `path`; nothing moves.
pub fn check(path: &Path) -> Result<RigCheck> {
    let config = load_rig(path)?;
    let report = safeswim_rig::check::check(&config, 200).context("opening the rig's devices")?;
    Ok(RigCheck { config, report })
}

/// The loop timing and counters of `rig bench`.
#[derive(Debug, Clone)]
pub struct Bench {
    /// What the rig counted.
    pub report: RigReport,
    /// Episodes the steps took.
    pub episodes: u64,
}

impl Bench {
    /// Writes the report as JSON to `path`.
    pub fn write_json(&self, path: &Path) -> Result<()> {
        crate::output::write_json(path, &self.report)
    }
}

/// Runs a paddling sinusoid on the rig for the steps of `o` and returns what the loop counted.
pub fn bench(o: &BenchOptions) -> Result<Bench> {
    let cfg = load_rig(&o.rig)?;
    // The duration limit, in this rig's control steps.
    let most = (bounds::max_seconds()? * cfg.control.rate_hz).floor().max(1.0) as u64;
    bounds::count_usize("--steps", o.steps, 1..=most)?;
    let mut env = open_rig(&cfg, 0.5, cfg.control.reset, None)?;
    let rate = cfg.control.rate_hz;
    let mut done = 0;
    let mut episode = 0;
    while done < o.steps {
        env.reset(episode).context("reset")?;
        episode += 1;
        loop {
            let t = done as f64 / rate;
            let w = std::f64::consts::TAU * 0.5;
            let s = env.step(Action::new(0.6 * (w * t).cos(), 0.4 * (w * t + 1.0).cos())).context("step")?;
            done += 1;
            if s.truncated || done >= o.steps {
                break;
            }
        }
    }
    Ok(Bench { report: env.report(), episodes: episode })
}
