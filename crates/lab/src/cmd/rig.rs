//! `safeswim rig`: check the devices of a rig, run the emulators, measure the loop.

use crate::inputs::load_params;
use crate::rig_env::{load_rig, open_rig};
use crate::error::{bail, Context, Result};
use clap::{Args, Subcommand};
use safeswim_core::{Action, Env};
use safeswim_rig::emulator::{Emulator, Faults};
use safeswim_sim::TankPlant;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

/// Options of `safeswim rig`.
#[derive(Debug, Args)]
pub struct RigArgs {
    #[command(subcommand)]
    command: RigCommand,
}

#[derive(Debug, Subcommand)]
enum RigCommand {
    /// Ping both servos, read their position, stream a few force/torque records; nothing moves.
    Check {
        /// Rig configuration (TOML).
        #[arg(long)]
        rig: PathBuf,
    },
    /// Start the emulators (servo bus on a pseudo-terminal, RDT sensor on loopback UDP) driven by
    /// the towing-tank simulator, print where they listen, and serve until Ctrl-C.
    Emulate(EmulateArgs),
    /// Start the whole-robot emulator: the quadruped's eight servos on a pseudo-terminal and a
    /// pose tracker streaming to the rig's tracker address, driven by the quadruped simulator in
    /// real time; write a rig file for `swim --rig` and serve until Ctrl-C.
    EmulateRobot(EmulateRobotArgs),
    /// Run the 20 Hz loop for a number of steps of a paddling sinusoid and print the timing
    /// (deadline misses, jitter) and the fault counters.
    Bench {
        /// Rig configuration (TOML).
        #[arg(long)]
        rig: PathBuf,
        /// Control steps to run (episodes of the rig's length follow one another).
        #[arg(long, default_value_t = 400)]
        steps: usize,
        /// Also write the report as JSON here.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// Options of `safeswim rig emulate`.
#[derive(Debug, Args)]
pub struct EmulateArgs {
    /// Rig configuration to emulate (`crates/rig/examples/emulator.toml`); its port and sensor
    /// address are replaced by the emulators'.
    #[arg(long)]
    config: PathBuf,
    /// Write the configuration with the emulators' port and address here, ready for `--rig`.
    #[arg(long)]
    write_config: Option<PathBuf>,
    /// Simulator parameters of the plant; the embedded default when omitted.
    #[arg(long)]
    params: Option<PathBuf>,
    /// Seed of the plant's sensor noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Fault: drop one RDT record in N.
    #[arg(long, default_value_t = 0)]
    drop_one_in: u32,
    /// Fault: reorder one RDT record in N.
    #[arg(long, default_value_t = 0)]
    swap_one_in: u32,
    /// Fault: corrupt the CRC of one servo status packet in N.
    #[arg(long, default_value_t = 0)]
    corrupt_one_in: u32,
    /// Stop by itself after this many seconds (0: run until Ctrl-C).
    #[arg(long, default_value_t = 0.0)]
    seconds: f64,
}

/// Options of `safeswim rig emulate-robot`.
#[derive(Debug, Args)]
pub struct EmulateRobotArgs {
    /// Quadruped rig file to emulate (`crates/rig/examples/quadruped-emulator.toml`); its port,
    /// tracker address and release/catch hooks are replaced by the emulator's.
    #[arg(long)]
    config: PathBuf,
    /// Write the rig file with the emulator's port, tracker and hooks here, ready for
    /// `swim --rig`.
    #[arg(long)]
    write_config: PathBuf,
    /// Limb parameters of the simulated robot; the embedded default when omitted.
    #[arg(long)]
    params: Option<PathBuf>,
    /// Body and tank parameters of the simulated robot; the embedded default when omitted.
    #[arg(long)]
    quad_params: Option<PathBuf>,
    /// Seed of the body's start disturbance.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Rate of the emulated tracker's pose lines (Hz).
    #[arg(long, default_value_t = 50.0)]
    tracker_hz: f64,
    /// Stop by itself after this many seconds (0: run until Ctrl-C).
    #[arg(long, default_value_t = 0.0)]
    seconds: f64,
}

fn emulate_robot(a: &EmulateRobotArgs) -> Result<()> {
    let cfg = safeswim_rig::quad::QuadRigConfig::load(&a.config)?;
    let limb = load_params(a.params.as_deref())?;
    let body = crate::cmd::swim::load_quad_params(a.quad_params.as_deref())?;
    let plant = safeswim_sim::QuadPlant::new(&limb, body, [limb.reset; 4], a.seed)?;
    safeswim_rig::signal::install().context("installing the Ctrl-C handler")?;
    let emu =
        safeswim_rig::emulator::RobotEmulator::start(&cfg, Box::new(plant), Arc::new(Faults::default()), a.tracker_hz)
            .context("starting the robot emulator")?;
    let text = format!(
        "# Written by `safeswim rig emulate-robot`; valid while that process runs.\n{}",
        emu.rig_config().to_toml_string()
    );
    safeswim_core::io::write_atomic(&a.write_config, text.as_bytes())
        .with_context(|| format!("writing {}", a.write_config.display()))?;
    println!("servo bus (Dynamixel 2.0, IDs {}): {}", ids(&cfg), emu.pty_path().display());
    println!("tracker: pose lines to udp://{} at {} Hz", emu.tracker_addr(), a.tracker_hz);
    println!("operator: the body is held until {} exists", emu.release_file().display());
    println!("rig file: {} (use it with swim --rig)", a.write_config.display());
    println!("serving; Ctrl-C to stop");
    serve(a.seconds);
    drop(emu);
    let _ = std::fs::remove_file(&a.write_config);
    Ok(())
}

fn ids(cfg: &safeswim_rig::quad::QuadRigConfig) -> String {
    cfg.slots().iter().map(|s| s.map.id.to_string()).collect::<Vec<_>>().join(", ")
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

fn emulate(a: &EmulateArgs) -> Result<()> {
    let cfg = load_rig(&a.config)?;
    let params = load_params(a.params.as_deref())?;
    let faults = Arc::new(Faults::default());
    faults.rdt_drop_one_in.store(a.drop_one_in, Ordering::SeqCst);
    faults.rdt_swap_one_in.store(a.swap_one_in, Ordering::SeqCst);
    faults.dxl_corrupt_one_in.store(a.corrupt_one_in, Ordering::SeqCst);
    let plant = TankPlant::new(&params, a.seed)?;
    safeswim_rig::signal::install().context("installing the Ctrl-C handler")?;
    let emu = Emulator::start(&cfg, Box::new(plant), faults).context("starting the emulators")?;
    let filled = emu.rig_config();
    if let Some(p) = &a.write_config {
        let text =
            format!("# Written by `safeswim rig emulate`; valid while that process runs.\n{}", filled.to_toml_string());
        safeswim_core::io::write_atomic(p, text.as_bytes()).with_context(|| format!("writing {}", p.display()))?;
    }
    println!("servo bus (Dynamixel 2.0, IDs {} and {}): {}", cfg.bus.hip.id, cfg.bus.knee.id, emu.pty_path().display());
    println!("force/torque sensor (RDT over UDP): {}", emu.rdt_addr());
    println!("calibration page: http://{}/netftapi2.xml", emu.http_addr());
    if let Some(p) = &a.write_config {
        println!("rig config: {} (use it with --rig)", p.display());
    }
    println!("serving; Ctrl-C to stop");
    serve(a.seconds);
    drop(emu);
    if let Some(p) = &a.write_config {
        let _ = std::fs::remove_file(p);
    }
    Ok(())
}

fn check(path: &std::path::Path) -> Result<()> {
    let cfg = load_rig(path)?;
    let r = safeswim_rig::check::check(&cfg, 200).context("opening the rig's devices")?;
    match &r.servos {
        Ok(s) => {
            for i in s {
                println!("servo {}: model {} firmware {}", i.id, i.model, i.firmware);
            }
        }
        Err(e) => println!("servos: {e}"),
    }
    match &r.joints {
        Ok(j) => println!(
            "joints: hip {:.4} rad, knee {:.4} rad (velocities {:.3}, {:.3} rad/s)",
            j.angle.hip, j.angle.knee, j.velocity.hip, j.velocity.knee
        ),
        Err(e) => println!("joints: {e}"),
    }
    match &r.sensor {
        Ok((n, w, stats)) => println!(
            "sensor {}: {n} records, mean Fx {:.4} Fy {:.4} Fz {:.4} N, Tx {:.5} Ty {:.5} Tz {:.5} N·m (unbiased); lost {}, reordered {}, invalid {}",
            cfg.sensor.address, w.fx, w.fy, w.fz, w.mx, w.my, w.mz, stats.lost, stats.reordered, stats.invalid
        ),
        Err(e) => println!("sensor: {e}"),
    }
    if !r.ok() {
        bail!("not every device answered");
    }
    println!("all devices answered");
    Ok(())
}

fn bench(path: &std::path::Path, steps: usize, out: Option<&std::path::Path>) -> Result<()> {
    let cfg = load_rig(path)?;
    let mut env = open_rig(&cfg, 0.5, cfg.control.reset, None)?;
    let rate = cfg.control.rate_hz;
    let mut done = 0;
    let mut episode = 0;
    while done < steps {
        env.reset(episode).context("reset")?;
        episode += 1;
        loop {
            let t = done as f64 / rate;
            let w = std::f64::consts::TAU * 0.5;
            let s = env.step(Action::new(0.6 * (w * t).cos(), 0.4 * (w * t + 1.0).cos())).context("step")?;
            done += 1;
            if s.truncated || done >= steps {
                break;
            }
        }
    }
    let r = env.report();
    let t = &r.timing;
    println!(
        "{} periods of {:.1} ms over {episode} episode(s): deadline misses {}, jitter p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        t.periods, t.period_ms, t.deadline_misses, t.jitter_p50_ms, t.jitter_p99_ms, t.jitter_max_ms
    );
    println!(
        "sensor: {} received, lost {}, reordered {}, late {}, invalid {}; bus: {} transactions, {} retries; catch-ups {}",
        r.sensor.received,
        r.sensor.lost,
        r.sensor.reordered,
        r.sensor.late,
        r.sensor.invalid,
        r.bus.transactions,
        r.bus.retries,
        r.catch_ups
    );
    if let Some(p) = out {
        crate::output::write_json(p, &r)?;
    }
    Ok(())
}

/// Runs the command.
pub fn run(args: &RigArgs) -> Result<()> {
    match &args.command {
        RigCommand::Check { rig } => check(rig),
        RigCommand::Emulate(a) => emulate(a),
        RigCommand::EmulateRobot(a) => emulate_robot(a),
        RigCommand::Bench { rig, steps, out } => bench(rig, *steps, out.as_deref()),
    }
}
