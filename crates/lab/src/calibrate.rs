//! `safeswim calibrate`: fit the towing-tank simulator to recorded episodes.

use crate::bounds;
use crate::error::{bail, Context, Result};
use crate::inputs::load_params;
use crate::output::{ensure_dir, write_json};
use crate::plot::{write_panels, Panel, Series, PALETTE};
use crate::progress::Progress;
use crate::report::{Block, Document};
use safeswim_core::io::write_atomic;
use safeswim_sim::calibrate::log::{read_episodes, CHANNELS, FIRST_FORCE};
use safeswim_sim::calibrate::{self, Calibration, CalibrationConfig, Stage};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// What a calibration fits and where it writes.
#[derive(Debug, Clone)]
pub struct CalibrateOptions {
    /// Episode logs (rig CSVs or `sim` time series), or directories of them.
    pub logs: Vec<PathBuf>,
    /// Parameter file to start from; the embedded default when `None`.
    pub params: Option<PathBuf>,
    /// Knobs to fit (dotted keys or scale names); the default set when empty.
    pub fit: Vec<String>,
    /// Hold out every k-th episode for validation (0: none).
    pub holdout: usize,
    /// Replays of the training set CMA-ES may spend.
    pub max_evals: usize,
    /// Bootstrap resamples for the 95 % intervals.
    pub bootstrap: usize,
    /// Seconds left out at the start of each episode.
    pub warmup: f64,
    /// Seed of CMA-ES and the bootstrap.
    pub seed: u64,
    /// Output directory.
    pub out: PathBuf,
}

/// A finished fit whose report is written; [`Fitted::write_params`] writes its parameters.
#[derive(Debug, Clone)]
pub struct Fitted {
    /// The calibration.
    pub fit: Calibration,
    /// Wall time of the fit (s).
    pub seconds: f64,
    /// Output directory.
    pub out: PathBuf,
}

/// Fits the simulator to the logs of `opts` and writes `fit_report.{json,md,html}` and
/// `fit_traces.svg`; the fit's stages go to `progress`.
pub fn fit(opts: &CalibrateOptions, progress: &dyn Progress) -> Result<Fitted> {
    bounds::count_usize("--holdout", opts.holdout, 0..=1000)?;
    bounds::count_usize("--max-evals", opts.max_evals, 1..=1_000_000)?;
    bounds::count_usize("--bootstrap", opts.bootstrap, 0..=100_000)?;
    bounds::duration_or_zero("--warmup", opts.warmup)?;
    let base = load_params(opts.params.as_deref())?;
    let episodes = read_episodes(&opts.logs)?;
    let cfg = CalibrationConfig {
        keys: opts.fit.iter().map(|k| k.trim().to_string()).filter(|k| !k.is_empty()).collect(),
        holdout_every: opts.holdout,
        warmup_s: opts.warmup,
        max_evaluations: opts.max_evals,
        bootstrap: opts.bootstrap,
        seed: opts.seed,
        ..CalibrationConfig::default()
    };
    progress.start(0);
    let last = Mutex::new(None);
    let on_stage = |stage: Stage, done: usize, total: usize| {
        let mut last = last.lock().unwrap_or_else(|e| e.into_inner());
        if *last != Some(stage) {
            *last = Some(stage);
            progress.message(match stage {
                Stage::LeastSquares => "1/3 least squares",
                Stage::Cmaes => "2/3 CMA-ES evaluations",
                Stage::Polish => "3/3 Gauss–Newton polish",
            });
            progress.set_length(total as u64);
        }
        progress.set_position(done as u64);
    };
    let started = std::time::Instant::now();
    let fit = calibrate::calibrate(&base, &episodes, &cfg, &on_stage).context("calibration failed")?;
    progress.finish();
    let seconds = started.elapsed().as_secs_f64();

    ensure_dir(&opts.out)?;
    let mut json = serde_json::to_value(&fit)?;
    json["seconds"] = serde_json::json!(seconds);
    json["base_params"] = serde_json::json!(opts.params.as_ref().map(|p| p.display().to_string()));
    write_json(&opts.out.join("fit_report.json"), &json)?;
    write_traces(&opts.out.join("fit_traces.svg"), &fit)?;
    report(&fit, seconds).write(&opts.out, "fit_report")?;
    Ok(Fitted { fit, seconds, out: opts.out.clone() })
}

impl Fitted {
    /// Writes `calibrated.toml` when the fit is identifiable or `force` is set, and returns
    /// its path; otherwise removes a stale one and refuses with the fit's problems.
    pub fn write_params(&self, force: bool) -> Result<PathBuf> {
        let (fit, out) = (&self.fit, &self.out);
        let toml_path = out.join("calibrated.toml");
        if fit.identifiable || force {
            let text = format!(
                "# Calibrated by `safeswim calibrate` from {} episodes; see fit_report.json.\n{}",
                fit.train.len() + fit.validation.len(),
                fit.params.to_toml_string()
            );
            write_atomic(&toml_path, text.as_bytes()).with_context(|| format!("writing {}", toml_path.display()))?;
            Ok(toml_path)
        } else {
            // A stale calibrated.toml from an earlier run must not pass for this fit's result.
            let _ = std::fs::remove_file(&toml_path);
            bail!(
                "the fit is not identifiable, so no calibrated.toml was written (see {}/fit_report.html; \
                 --force writes it anyway):\n  - {}",
                out.display(),
                fit.problems.join("\n  - ")
            )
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
