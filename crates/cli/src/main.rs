//! `safeswim`: safe reinforcement learning of swimming gaits for paddling robots.
//!
//! The binary is a thin layer: it parses the command line, resolves files into run plans, and
//! calls the library crates (`safeswim-core`, `safeswim-sim`, `safeswim-learn`, `safeswim-rig`). See `safeswim --help`.

mod args;
mod bar;
mod cmd;

use clap::{Parser, Subcommand};
use std::process::ExitCode;
use tracing_subscriber::EnvFilter;

/// Safe RL of swimming gaits for paddling robots, simulated or on a real rig.
///
/// safeswim simulates the paper's two rigs — a two-joint paddling limb with a webbed foot on a
/// towing carriage (0.15 m/s, six-axis force/torque sensor) and the free-swimming quadruped — and
/// runs the paper's pipeline on them: brute-force search, imitation learning, ACPPO-PID with its
/// baselines and ablations, gait transfer to the quadruped. `safeswim reproduce` does all of it
/// and writes a report; `--rig FILE` runs the limb commands on hardware. Set RUST_LOG=debug for
/// more detail.
#[derive(Debug, Parser)]
#[command(name = "safeswim", version, about, long_about)]
struct Cli {
    /// Print less (warnings and errors only).
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one sinusoidal gait on the towing tank; write a CSV time series, an SVG plot and the
    /// metrics (mean thrust, mean lift, lift variance, average half-cycle cost).
    Sim(cmd::sim::SimArgs),
    /// Brute-force search: Latin Hypercube Sampling of sinusoidal gaits over the paper's ranges,
    /// simulated in parallel; writes the ranked table, the best gait (BF) and the demonstration
    /// set for imitation learning.
    BfSearch(cmd::bf_search::BfSearchArgs),
    /// Imitation learning: behaviour-clone the policy (and pre-fit the critics) on the BF
    /// demonstrations; writes the initial checkpoint of every IL-initialised preset.
    Imitate(cmd::imitate::ImitateArgs),
    /// Train one preset of the PPO family (ACPPO-PID, its baselines and ablations) on the towing
    /// tank, with a checkpoint after every episode; `--resume RUN_DIR` continues a run.
    Train(cmd::train::TrainArgs),
    /// Evaluate a trained run with the mean action: episode reward and average cost, mean ± std.
    Eval(cmd::eval::EvalArgs),
    /// Record one steady cycle of a trained policy's commanded joint trajectory (or of a
    /// sinusoid) as a gait primitive for the quadruped.
    RecordGait(cmd::record_gait::RecordGaitArgs),
    /// Free-swimming trials of the quadruped playing a gait primitive (or a sinusoid) on all
    /// four limbs, diagonal pairs half a cycle apart; distance, force statistics, trajectory.
    Swim(cmd::swim::SwimArgs),
    /// Animate a gait (a trained run's steady cycle, a gait primitive or a sinusoid) on the
    /// towing tank or the quadruped, as one self-contained looping SVG.
    Animate(cmd::animate::AnimateArgs),
    /// Reproduce the paper in simulation: BF search, IL, every method × seed, evaluation
    /// (Table I), learning curves (Fig. 2–3), gait transfer and quadruped trials (Fig. 4–6),
    /// and a report (report.md, report.html). Resumes where an interrupted run stopped.
    Reproduce(cmd::reproduce::ReproduceArgs),
    /// Fit the simulator's uncertain coefficients (force coefficients, web folding, added mass,
    /// Wagner lag, servos) to recorded rig episodes by replaying their joint commands; writes
    /// calibrated.toml (usable with --params everywhere) and a fit report with uncertainties.
    Calibrate(cmd::calibrate::CalibrateArgs),
    /// Evaluate trained runs over a sweep of perturbations (current, turbulence, coefficients,
    /// servo derating, sensor noise, delays, dropped observations): per method and level the
    /// reward, violation rate, mean cost and its CVaR 0.9, as JSON, a report and SVG curves.
    ///
    /// Writes robustness.json, robustness.md/.html, robustness_violation.svg and
    /// robustness_reward.svg into --out (runs/robustness when omitted).
    Robustness(cmd::robustness::RobustnessArgs),
    /// Experiment sweeps from one manifest (axes over presets, seeds, parameter files and any
    /// learner setting): plan, run locally, as a Slurm job array or as Ray jobs, status from the
    /// run directories, collect into one table. Idempotent: reruns resume.
    Sweep(cmd::sweep::SweepArgs),
    /// Size the PID multiplier's gains to the plant: train with λ held at two levels, fit the
    /// cost's answer (gain, lag, delay) and its noise, and print SIMC gains and the training
    /// margin (plant.json); on a rig, analyses the runs trained there.
    PidPlant(cmd::pid_plant::PidPlantArgs),
    /// Real hardware: `rig check` pings the devices of a rig file, `rig emulate` starts device
    /// emulators driven by the simulator, `rig bench` measures the 20 Hz loop.
    Rig(cmd::rig::RigArgs),
}

fn main() -> ExitCode {
    // Rust ignores SIGPIPE, which turns a closed pipe into a panic on the next print.
    #[cfg(unix)]
    // SAFETY: restoring a signal's default disposition before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let default = if cli.quiet { "warn" } else { "info" };
    tracing_subscriber::fmt()
        .with_env_filter(EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(default)))
        .with_writer(std::io::stderr)
        // Colour codes only for a terminal: task logs of cluster jobs are files.
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    let result: anyhow::Result<()> = match &cli.command {
        Command::Sim(a) => cmd::sim::run(a),
        Command::BfSearch(a) => cmd::bf_search::run(a),
        Command::Imitate(a) => cmd::imitate::run(a),
        Command::Train(a) => cmd::train::run(a),
        Command::Eval(a) => cmd::eval::run(a),
        Command::RecordGait(a) => cmd::record_gait::run(a),
        Command::Swim(a) => cmd::swim::run(a),
        Command::Reproduce(a) => cmd::reproduce::run(a),
        Command::Animate(a) => cmd::animate::run(a),
        Command::Calibrate(a) => cmd::calibrate::run(a),
        Command::Robustness(a) => cmd::robustness::run(a),
        Command::Sweep(a) => cmd::sweep::run(a),
        Command::PidPlant(a) => cmd::pid_plant::run(a),
        Command::Rig(a) => cmd::rig::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
