//! `safeswim calibrate`: fit the towing-tank simulator to recorded episodes.

use crate::args::SeedArg;
use crate::bar::Bar;
use anyhow::Result;
use clap::Args;
use safeswim_lab::calibrate::{fit, CalibrateOptions};
use safeswim_sim::calibrate::Calibration;
use std::path::PathBuf;

/// Options of `safeswim calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Episode logs: rig CSVs (`RUN_DIR/rig-log/`) or `safeswim sim` `timeseries.csv` files, or
    /// directories of them (every `*.csv`, in name order). The logged joint commands are replayed
    /// through the simulator and its joint angles and filtered fx, fz, my fitted to the logged ones.
    #[arg(long, required = true, num_args = 1..)]
    pub logs: Vec<PathBuf>,
    /// Parameter file to start from (and whose other values the calibrated file keeps); the
    /// embedded default when omitted.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Comma-separated knobs to fit: dotted keys of the parameter file that have calibration
    /// bounds (e.g. `hydro.folding.factor`) or the scale factors `hydro.wagner.time_scale`,
    /// `servo.stall_torque_scale`, `servo.no_load_speed_scale`, `servo.position_gain_scale`.
    /// Default (8): the normal-force level (`hydro.coefficients.drag_mean`, or `normal_max` for a
    /// flat plate), `hydro.folding.factor`, `hydro.folding.time_constant`,
    /// `hydro.added_mass.coefficient` and the four scale factors.
    #[arg(long, value_delimiter = ',')]
    pub fit: Vec<String>,
    /// Hold out every k-th episode for validation (0: none; the fit is then checked on its own
    /// training episodes); 0 to 1000.
    #[arg(long, default_value_t = 5)]
    pub holdout: usize,
    /// Replays of the training set CMA-ES may spend; 1 to 1 000 000.
    #[arg(long, default_value_t = 1000)]
    pub max_evals: usize,
    /// Bootstrap resamples of the training episodes for the 95 % intervals; 0 (none) to 100 000.
    #[arg(long, default_value_t = 200)]
    pub bootstrap: usize,
    /// Seconds at the start of each episode left out while the replay settles; 0 to a day.
    #[arg(long, default_value_t = 1.0)]
    pub warmup: f64,
    /// Seed of CMA-ES and the bootstrap.
    #[command(flatten)]
    pub seed: SeedArg,
    /// Write calibrated.toml even when the fit reports itself unidentifiable.
    #[arg(long)]
    pub force: bool,
    /// No progress bar.
    #[arg(long)]
    pub no_progress: bool,
    /// Output directory: calibrated.toml, fit_report.{json,md,html}, fit_traces.svg.
    #[arg(long)]
    pub out: PathBuf,
}

impl CalibrateArgs {
    /// The lab's options for these arguments.
    pub fn options(&self) -> CalibrateOptions {
        CalibrateOptions {
            logs: self.logs.clone(),
            params: self.params.clone(),
            fit: self.fit.clone(),
            holdout: self.holdout,
            max_evals: self.max_evals,
            bootstrap: self.bootstrap,
            warmup: self.warmup,
            seed: self.seed.seed,
            out: self.out.clone(),
        }
    }
}

/// Runs the command.
pub fn run(args: &CalibrateArgs) -> Result<()> {
    let bar = Bar::new(!args.no_progress, "{spinner} [{elapsed_precise}] {msg:<24} {bar:40} {pos}/{len}");
    let fitted = fit(&args.options(), &bar)?;
    bar.clear();
    print_summary(&fitted.fit, fitted.seconds);
    fitted.write_params(args.force)?;
    println!(
        "wrote {}/{{calibrated.toml, fit_report.json, fit_report.md, fit_report.html, fit_traces.svg}}",
        args.out.display()
    );
    Ok(())
}

fn print_summary(fit: &Calibration, seconds: f64) {
    println!(
        "calibrated on {} episodes, validated on {} ({} replays of the training set, {seconds:.1} s)",
        fit.train.len(),
        fit.validation.len(),
        fit.evaluations
    );
    println!("{:<36} {:>10} {:>10} {:>23}  status", "parameter", "base", "fitted", "95 % interval");
    for k in &fit.knobs {
        let status = if k.identified {
            "ok"
        } else if k.at_bound {
            "AT BOUND"
        } else {
            "POORLY DETERMINED"
        };
        println!(
            "{:<36} {:>10.4} {:>10.4} [{:>10.4}, {:>10.4}]  {status}",
            k.key, k.base, k.value, k.ci95[0], k.ci95[1]
        );
    }
    for b in &fit.bias {
        println!(
            "{:<36} {:>10} {:>10.4} [{:>10.4}, {:>10.4}]",
            format!("sensor bias {}", b.channel),
            "",
            b.value,
            b.ci95[0],
            b.ci95[1]
        );
    }
    println!("{:<8} {:>14} {:>14}", "channel", "held-out R² base", "calibrated");
    for c in &fit.channels {
        println!("{:<8} {:>14.3} {:>14.3}", c.channel, c.validation_base.r2, c.validation.r2);
    }
    if !fit.identifiable {
        println!("NOT IDENTIFIABLE:");
        for p in &fit.problems {
            println!("  - {p}");
        }
    }
}
