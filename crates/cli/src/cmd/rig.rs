//! `safeswim rig`: its subcommands, and what each prints.

use crate::args::{ParamsArg, SeedArg};
use anyhow::Result;
use clap::{Args, Subcommand};
use safeswim_lab::rig::{
    self, BenchOptions, EmulateOptions, EmulateRobotOptions, RigCheck, RobotEmulation, TankEmulation,
};
use std::path::{Path, PathBuf};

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
        /// Control steps to run (episodes of the rig's length follow one another): at least 1, at
        /// most a day of the rig's control steps (SAFESWIM_MAX_SECONDS sets the limit).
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
    // The plant's simulator parameters.
    #[command(flatten)]
    params: ParamsArg,
    // The plant's sensor noise.
    #[command(flatten)]
    seed: SeedArg,
    /// Fault: drop one RDT record in N (0: never; at most 1 000 000).
    #[arg(long, default_value_t = 0)]
    drop_one_in: u32,
    /// Fault: reorder one RDT record in N (0: never; at most 1 000 000).
    #[arg(long, default_value_t = 0)]
    swap_one_in: u32,
    /// Fault: corrupt the CRC of one servo status packet in N (0: never; at most 1 000 000).
    #[arg(long, default_value_t = 0)]
    corrupt_one_in: u32,
    /// Stop by itself after this many seconds (0: run until Ctrl-C; at most a day).
    #[arg(long, default_value_t = 0.0)]
    seconds: f64,
}

impl EmulateArgs {
    /// The lab's options for these arguments.
    pub fn options(&self) -> EmulateOptions {
        EmulateOptions {
            config: self.config.clone(),
            write_config: self.write_config.clone(),
            params: self.params.params.clone(),
            seed: self.seed.seed,
            drop_one_in: self.drop_one_in,
            swap_one_in: self.swap_one_in,
            corrupt_one_in: self.corrupt_one_in,
            seconds: self.seconds,
        }
    }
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
    // The simulated robot's limb parameters.
    #[command(flatten)]
    params: ParamsArg,
    /// Body and tank parameters of the simulated robot; the embedded default when omitted.
    #[arg(long)]
    quad_params: Option<PathBuf>,
    // The body's start disturbance.
    #[command(flatten)]
    seed: SeedArg,
    /// Rate of the emulated tracker's pose lines (Hz): more than 0, at most 1000.
    #[arg(long, default_value_t = 50.0)]
    tracker_hz: f64,
    /// Stop by itself after this many seconds (0: run until Ctrl-C; at most a day).
    #[arg(long, default_value_t = 0.0)]
    seconds: f64,
}

impl EmulateRobotArgs {
    /// The lab's options for these arguments.
    pub fn options(&self) -> EmulateRobotOptions {
        EmulateRobotOptions {
            config: self.config.clone(),
            write_config: self.write_config.clone(),
            params: self.params.params.clone(),
            quad_params: self.quad_params.clone(),
            seed: self.seed.seed,
            tracker_hz: self.tracker_hz,
            seconds: self.seconds,
        }
    }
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

fn emulate(a: &EmulateArgs) -> Result<()> {
    let e = TankEmulation::start(&a.options())?;
    let (cfg, emu) = (e.config(), e.emulator());
    println!("servo bus (Dynamixel 2.0, IDs {} and {}): {}", cfg.bus.hip.id, cfg.bus.knee.id, emu.pty_path().display());
    println!("force/torque sensor (RDT over UDP): {}", emu.rdt_addr());
    println!("calibration page: http://{}/netftapi2.xml", emu.http_addr());
    if let Some(p) = e.written_config() {
        println!("rig config: {} (use it with --rig)", p.display());
    }
    println!("serving; Ctrl-C to stop");
    e.serve();
    Ok(())
}

fn emulate_robot(a: &EmulateRobotArgs) -> Result<()> {
    let e = RobotEmulation::start(&a.options())?;
    let emu = e.emulator();
    let ids = e.config().slots().iter().map(|s| s.map.id.to_string()).collect::<Vec<_>>().join(", ");
    println!("servo bus (Dynamixel 2.0, IDs {ids}): {}", emu.pty_path().display());
    println!("tracker: pose lines to udp://{} at {} Hz", emu.tracker_addr(), a.tracker_hz);
    println!("operator: the body is held until {} exists", emu.release_file().display());
    println!("rig file: {} (use it with swim --rig)", e.written_config().display());
    println!("serving; Ctrl-C to stop");
    e.serve();
    Ok(())
}

fn check(path: &Path) -> Result<()> {
    let c = rig::check(path)?;
    print_check(&c);
    c.verdict()?;
    println!("all devices answered");
    Ok(())
}

fn print_check(c: &RigCheck) {
    let r = &c.report;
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
            c.config.sensor.address, w.fx, w.fy, w.fz, w.mx, w.my, w.mz, stats.lost, stats.reordered, stats.invalid
        ),
        Err(e) => println!("sensor: {e}"),
    }
}

fn bench(path: &Path, steps: usize, out: Option<&Path>) -> Result<()> {
    let b = rig::bench(&BenchOptions { rig: path.to_path_buf(), steps })?;
    let (r, t) = (&b.report, &b.report.timing);
    println!(
        "{} periods of {:.1} ms over {} episode(s): deadline misses {}, jitter p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        t.periods, t.period_ms, b.episodes, t.deadline_misses, t.jitter_p50_ms, t.jitter_p99_ms, t.jitter_max_ms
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
        b.write_json(p)?;
    }
    Ok(())
}
