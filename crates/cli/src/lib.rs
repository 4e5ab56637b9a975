//! The `safeswim` command line: clap options per command, a call into `safeswim_lab`, what it
//! prints, and the exit code of each kind of failure. The binary's `main` is [`main`]; the
//! command tree is public so that tests can walk it (`Cli::command()`).

pub mod args;
pub mod bar;
pub mod cmd;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use safeswim_lab::error::{kind_of, one_line, ErrorKind};
use std::process::ExitCode;
use tracing_subscriber::EnvFilter;

/// Exit status of a success.
pub const EXIT_OK: u8 = 0;
/// Exit status of a failure no other status describes.
pub const EXIT_FAILURE: u8 = 1;
/// Exit status of a refused command line or setting: an unknown option, a value out of its
/// range, options that contradict each other, a setting of a configuration file outside its
/// range.
pub const EXIT_USAGE: u8 = 2;
/// Exit status of unusable input data: a file that is missing, unreadable or malformed (a
/// configuration, a parameter file, a manifest, a checkpoint, a log, a recording).
pub const EXIT_INPUT: u8 = 3;
/// Exit status of a failure of a device (servo bus, sensor, tracker), a job engine (Slurm,
/// Ray) or an engine of the lab (the simulator or the learner refusing its inputs).
pub const EXIT_DEVICE: u8 = 4;
/// Exit status after Ctrl-C or SIGTERM stopped the command (128 + SIGINT, the shell's
/// convention).
pub const EXIT_INTERRUPTED: u8 = 130;

/// The exit status of a failure of `kind` (see the `EXIT_*` constants).
pub fn exit_status(kind: Option<ErrorKind>) -> u8 {
    match kind {
        Some(ErrorKind::Invalid) => EXIT_USAGE,
        Some(ErrorKind::Io | ErrorKind::Format) => EXIT_INPUT,
        Some(ErrorKind::Device | ErrorKind::Engine) => EXIT_DEVICE,
        None => EXIT_FAILURE,
    }
}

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
pub struct Cli {
    /// Print less (warnings and errors only).
    #[arg(long, short, global = true)]
    pub quiet: bool,
    /// The command.
    #[command(subcommand)]
    pub command: Command,
}

/// The commands.
#[derive(Debug, Subcommand)]
pub enum Command {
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

/// The command tree, as the binary parses it: every option that takes a value takes `-1` as a
/// value (for its range check to refuse by name) rather than as an unknown flag `-1`.
pub fn command() -> clap::Command {
    fn negative_numbers_are_values(c: clap::Command) -> clap::Command {
        c.mut_args(|a| if a.get_action().takes_values() { a.allow_negative_numbers(true) } else { a })
            .mut_subcommands(negative_numbers_are_values)
    }
    negative_numbers_are_values(Cli::command())
}

/// Runs the command line of this process and returns its exit status; errors are printed to
/// stderr as one line each.
pub fn main() -> ExitCode {
    // Rust ignores SIGPIPE, which turns a closed pipe into a panic on the next print.
    #[cfg(unix)]
    // SAFETY: restoring a signal's default disposition before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = match command().try_get_matches().and_then(|m| Cli::from_arg_matches(&m)) {
        Ok(cli) => cli,
        Err(e) => return usage_error(&e),
    };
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
    let status = match result {
        Ok(()) => EXIT_OK,
        Err(e) => {
            let cause: &(dyn std::error::Error + 'static) = e.as_ref();
            eprintln!("error: {}", one_line(cause));
            exit_status(kind_of(cause))
        }
    };
    // A command that stopped on Ctrl-C stopped safely, but did not finish.
    if safeswim_rig::signal::interrupted() {
        return ExitCode::from(EXIT_INTERRUPTED);
    }
    ExitCode::from(status)
}

/// Prints a clap failure: `--help` and `--version` as clap writes them, a refused command line
/// as one line (clap's first paragraph, which names the option and the value) and where to read
/// more.
fn usage_error(e: &clap::Error) -> ExitCode {
    use clap::error::ErrorKind as Clap;
    if matches!(e.kind(), Clap::DisplayHelp | Clap::DisplayVersion | Clap::DisplayHelpOnMissingArgumentOrSubcommand) {
        let _ = e.print();
        let code = if e.kind() == Clap::DisplayHelpOnMissingArgumentOrSubcommand { EXIT_USAGE } else { EXIT_OK };
        return ExitCode::from(code);
    }
    let rendered = e.render().to_string();
    let first: Vec<&str> =
        rendered.lines().map(str::trim).skip_while(|l| l.is_empty()).take_while(|l| !l.is_empty()).collect();
    let first = if first.is_empty() { "error: invalid command line".to_string() } else { first.join(" ") };
    let name = Cli::command().get_name().to_string();
    eprintln!("{first} (see `{name} --help`)");
    ExitCode::from(EXIT_USAGE)
}
