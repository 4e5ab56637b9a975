//! `safeswim calibrate`: fit the towing-tank simulator to recorded episodes.

use crate::inputs::load_params;
use crate::output::{ensure_dir, write_json};
use crate::plot::{write_panels, Panel, Series, PALETTE};
use crate::report::{Block, Document};
use crate::error::{bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use safeswim_core::io::write_atomic;
use safeswim_sim::calibrate::log::{read_episodes, CHANNELS, FIRST_FORCE};
use safeswim_sim::calibrate::{self, Calibration, CalibrationConfig, Stage};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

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
    /// training episodes).
    #[arg(long, default_value_t = 5)]
    pub holdout: usize,
    /// Replays of the training set CMA-ES may spend.
    #[arg(long, default_value_t = 1000)]
    pub max_evals: usize,
    /// Bootstrap resamples of the training episodes for the 95 % intervals.
    #[arg(long, default_value_t = 200)]
    pub bootstrap: usize,
    /// Seconds at the start of each episode left out while the replay settles.
    #[arg(long, default_value_t = 1.0)]
    pub warmup: f64,
    /// Seed of CMA-ES and the bootstrap.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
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

/// Runs the command.
pub fn run(args: &CalibrateArgs) -> Result<()> {
    if !(args.warmup.is_finite() && args.warmup >= 0.0) {
        bail!("--warmup must be a non-negative number of seconds, got {}", args.warmup);
    }
    let base = load_params(args.params.as_deref())?;
    let episodes = read_episodes(&args.logs)?;
    let cfg = CalibrationConfig {
        keys: args.fit.iter().map(|k| k.trim().to_string()).filter(|k| !k.is_empty()).collect(),
        holdout_every: args.holdout,
        warmup_s: args.warmup,
        max_evaluations: args.max_evals,
        bootstrap: args.bootstrap,
        seed: args.seed,
        ..CalibrationConfig::default()
    };
    let bar = if args.no_progress { ProgressBar::hidden() } else { ProgressBar::new(1) };
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {msg:<24} {bar:40} {pos}/{len}")
            .expect("valid template"),
    );
    let last = Mutex::new(None);
    let progress = |stage: Stage, done: usize, total: usize| {
        let mut last = last.lock().expect("progress lock");
        if *last != Some(stage) {
            *last = Some(stage);
            bar.set_message(match stage {
                Stage::LeastSquares => "1/3 least squares",
                Stage::Cmaes => "2/3 CMA-ES evaluations",
                Stage::Polish => "3/3 Gauss–Newton polish",
            });
            bar.set_length(total as u64);
        }
        bar.set_position(done as u64);
    };
    let started = std::time::Instant::now();
    let fit = calibrate::calibrate(&base, &episodes, &cfg, &progress).context("calibration failed")?;
    bar.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();

    ensure_dir(&args.out)?;
    let mut json = serde_json::to_value(&fit)?;
    json["seconds"] = serde_json::json!(seconds);
    json["base_params"] = serde_json::json!(args.params.as_ref().map(|p| p.display().to_string()));
    write_json(&args.out.join("fit_report.json"), &json)?;
    write_traces(&args.out.join("fit_traces.svg"), &fit)?;
    report(&fit, seconds).write(&args.out, "fit_report")?;
    print_summary(&fit, seconds);
    let toml_path = args.out.join("calibrated.toml");
    if fit.identifiable || args.force {
        let text = format!(
            "# Calibrated by `safeswim calibrate` from {} episodes; see fit_report.json.\n{}",
            fit.train.len() + fit.validation.len(),
            fit.params.to_toml_string()
        );
        write_atomic(&toml_path, text.as_bytes()).with_context(|| format!("writing {}", toml_path.display()))?;
        println!(
            "wrote {}/{{calibrated.toml, fit_report.json, fit_report.md, fit_report.html, fit_traces.svg}}",
            args.out.display()
        );
        Ok(())
    } else {
        // A stale calibrated.toml from an earlier run must not pass for this fit's result.
        let _ = std::fs::remove_file(&toml_path);
        bail!(
            "the fit is not identifiable, so no calibrated.toml was written (see {}/fit_report.html; \
             --force writes it anyway):\n  - {}",
            args.out.display(),
            fit.problems.join("\n  - ")
        )
    }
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

/// Measured vs simulated (base and calibrated) for each channel of one held-out episode, and the
/// calibrated residuals of the force channels.
fn write_traces(path: &Path, fit: &Calibration) -> Result<()> {
    let t = &fit.trace;
    let units = ["rad", "rad", "N", "N", "N·m"];
    let measured = |c: usize| -> Vec<(f64, f64)> {
        t.time.iter().zip(&t.measured).filter_map(|(x, m)| m.map(|m| (*x, m[c]))).collect()
    };
    let sim =
        |c: usize, rows: &[[f64; 5]]| -> Vec<(f64, f64)> { t.time.iter().zip(rows).map(|(x, r)| (*x, r[c])).collect() };
    let mut panels: Vec<Panel> = (0..CHANNELS.len())
        .map(|c| Panel {
            title: format!("{} — {}", CHANNELS[c], t.episode),
            y_label: units[c].to_string(),
            series: vec![
                Series { label: "measured".into(), color: PALETTE[5], points: measured(c) },
                Series { label: "base".into(), color: PALETTE[1], points: sim(c, &t.base) },
                Series { label: "calibrated".into(), color: PALETTE[0], points: sim(c, &t.calibrated) },
            ],
        })
        .collect();
    panels.push(Panel {
        title: "Residuals of the calibrated model (simulated − measured), force channels".into(),
        y_label: "N, N·m".into(),
        series: (FIRST_FORCE..CHANNELS.len())
            .map(|c| Series {
                label: CHANNELS[c].into(),
                color: PALETTE[c - FIRST_FORCE + 2],
                points: t
                    .time
                    .iter()
                    .zip(&t.measured)
                    .zip(&t.calibrated)
                    .filter_map(|((x, m), s)| m.map(|m| (*x, s[c] - m[c])))
                    .collect(),
            })
            .collect(),
    });
    write_panels(path, "time (s)", &panels)
}

fn report(fit: &Calibration, seconds: f64) -> Document {
    let mut d = Document::new("Calibration of the towing-tank simulator");
    d.push(Block::Para(format!(
        "Fitted on {} episodes, checked on {} held out; {} replays of the training set in {seconds:.1} s. \
         Objective (mean squared residual, each channel divided by its spread): base {:.4}, after least squares {:.4}, \
         after CMA-ES {:.4}, after the Gauss–Newton polish {:.4}.",
        fit.train.len(),
        fit.validation.len(),
        fit.evaluations,
        fit.cost.base,
        fit.cost.least_squares,
        fit.cost.cmaes,
        fit.cost.polish
    )));
    if fit.identifiable {
        d.push(Block::Para(
            "**Identifiable**: the model explains the held-out logs and every fitted parameter is pinned down.".into(),
        ));
    } else {
        d.push(Block::Para("**Not identifiable** — the numbers below are not a calibration:".into()));
        d.push(Block::List(fit.problems.clone()));
    }
    d.push(Block::Heading(2, "Parameters".into()));
    d.push(Block::Table {
        header: ["parameter", "base", "fitted", "GN s.e.", "bootstrap 95 %", "bounds", "status"]
            .map(String::from)
            .to_vec(),
        rows: fit
            .knobs
            .iter()
            .map(|k| {
                vec![
                    format!("`{}`", k.key),
                    format!("{:.4}", k.base),
                    format!("{:.4}", k.value),
                    format!("{:.2e}", k.se_gauss_newton),
                    format!("[{:.4}, {:.4}]", k.ci95[0], k.ci95[1]),
                    format!("[{}, {}]", k.min, k.max),
                    (if k.identified {
                        "identified"
                    } else if k.at_bound {
                        "at bound"
                    } else {
                        "poorly determined"
                    })
                    .into(),
                ]
            })
            .chain(fit.bias.iter().map(|b| {
                vec![
                    format!("sensor bias `{}`", b.channel),
                    "—".into(),
                    format!("{:.4}", b.value),
                    format!("{:.2e}", b.se_gauss_newton),
                    format!("[{:.4}, {:.4}]", b.ci95[0], b.ci95[1]),
                    "—".into(),
                    "nuisance (not in the file)".into(),
                ]
            }))
            .collect(),
    });
    d.push(Block::Heading(2, "Fit per channel".into()));
    d.push(Block::Table {
        header: [
            "channel",
            "RMSE base (held out)",
            "RMSE calibrated (held out)",
            "R² base",
            "R² calibrated",
            "R² calibrated (training)",
        ]
        .map(String::from)
        .to_vec(),
        rows: fit
            .channels
            .iter()
            .map(|c| {
                vec![
                    c.channel.clone(),
                    format!("{:.4}", c.validation_base.rmse),
                    format!("{:.4}", c.validation.rmse),
                    format!("{:.3}", c.validation_base.r2),
                    format!("{:.3}", c.validation.r2),
                    format!("{:.3}", c.train.r2),
                ]
            })
            .collect(),
    });
    d.push(Block::Figure {
        file: "fit_traces.svg".into(),
        caption: format!(
            "Episode {}: measured, base and calibrated traces per channel, and the calibrated residuals.",
            fit.trace.episode
        ),
    });
    d
}
