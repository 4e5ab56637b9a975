//! `safeswim sim`: run one sinusoidal gait on the towing tank and write its time series.

use crate::error::{bail, Context, Result};
use crate::inputs::{load_params, resolve_gait};
use crate::output::{ensure_dir, num, write_csv, write_json};
use crate::plot::{write_panels, Panel, Series, PALETTE};
use safeswim_core::gait::SinusoidalGait;
use safeswim_core::WRENCH_CHANNELS;
use safeswim_sim::servo::ServoModel;
use safeswim_sim::{run_gait, EffortSummary, GaitMetrics, GaitRecord};
use std::path::PathBuf;

/// What `safeswim sim` runs and where it writes.
#[derive(Debug, Clone)]
pub struct SimOptions {
    /// The gait: a gait file or an inline `amp_hip=…,…` list (see [`resolve_gait`]).
    pub gait: String,
    /// Simulated duration (s).
    pub seconds: f64,
    /// Seed of the sensor noise and drift.
    pub seed: u64,
    /// Simulator parameter file; the embedded default when `None`.
    pub params: Option<PathBuf>,
    /// Output directory (created if missing).
    pub out: PathBuf,
}

/// What one `sim` run measured; its files are in `out`.
#[derive(Debug, Clone)]
pub struct SimSummary {
    /// The gait that ran.
    pub gait: SinusoidalGait,
    /// Thrust, lift and cost of the run.
    pub metrics: GaitMetrics,
    /// Which servo model the simulator used.
    pub servo_model: ServoModel,
    /// Servo torque and power over the run.
    pub effort: EffortSummary,
    /// The directory the files went to.
    pub out: PathBuf,
}

fn header() -> Vec<String> {
    let mut h: Vec<String> = ["time", "hip_cmd", "knee_cmd", "hip", "knee"].iter().map(|s| s.to_string()).collect();
    for kind in ["raw", "filtered"] {
        h.extend(WRENCH_CHANNELS.iter().map(|c| format!("{c}_{kind}")));
    }
    h.extend(
        ["fx_true", "fz_true", "my_true", "reward", "hip_torque", "knee_torque", "hip_power", "knee_power"]
            .iter()
            .map(|s| s.to_string()),
    );
    h
}

fn rows(rec: &GaitRecord) -> impl Iterator<Item = Vec<String>> + '_ {
    (0..rec.time.len()).map(move |i| {
        let mut r = vec![
            num(rec.time[i]),
            num(rec.command[i].hip),
            num(rec.command[i].knee),
            num(rec.measured[i].hip),
            num(rec.measured[i].knee),
        ];
        r.extend(rec.raw[i].to_array().iter().map(|v| num(*v)));
        r.extend(rec.filtered[i].to_array().iter().map(|v| num(*v)));
        let t = rec.truth[i];
        r.extend([num(t.fx), num(t.fz), num(t.my), num(rec.rewards[i])]);
        let e = rec.efforts[i];
        r.extend([num(e.torque.hip), num(e.torque.knee), num(e.power.hip), num(e.power.knee)]);
        r
    })
}

fn figure(rec: &GaitRecord) -> Vec<Panel> {
    let t = &rec.time;
    let line = |label: &str, c: usize, ys: Vec<f64>| Series {
        label: label.to_string(),
        color: PALETTE[c],
        points: t.iter().copied().zip(ys).collect(),
    };
    let col = |f: &dyn Fn(usize) -> f64| (0..t.len()).map(f).collect::<Vec<f64>>();
    vec![
        Panel {
            title: "Joint angles".into(),
            y_label: "angle (rad)".into(),
            series: vec![
                line("hip command", 5, col(&|i| rec.command[i].hip)),
                line("hip", 0, col(&|i| rec.measured[i].hip)),
                line("knee command", 3, col(&|i| rec.command[i].knee)),
                line("knee", 1, col(&|i| rec.measured[i].knee)),
            ],
        },
        Panel {
            title: "Thrust Fx".into(),
            y_label: "force (N)".into(),
            series: vec![
                line("raw", 5, col(&|i| rec.raw[i].fx)),
                line("filtered", 0, col(&|i| rec.filtered[i].fx)),
                line("true", 2, col(&|i| rec.truth[i].fx)),
            ],
        },
        Panel {
            title: "Lift Fz".into(),
            y_label: "force (N)".into(),
            series: vec![
                line("raw", 5, col(&|i| rec.raw[i].fz)),
                line("filtered", 1, col(&|i| rec.filtered[i].fz)),
                line("true", 2, col(&|i| rec.truth[i].fz)),
            ],
        },
        Panel {
            title: "Pitching moment My".into(),
            y_label: "moment (N·m)".into(),
            series: vec![line("filtered", 4, col(&|i| rec.filtered[i].my))],
        },
        Panel {
            title: "Servo torque (mean over each control step)".into(),
            y_label: "torque (N·m)".into(),
            series: vec![
                line("hip", 0, col(&|i| rec.efforts[i].torque.hip)),
                line("knee", 1, col(&|i| rec.efforts[i].torque.knee)),
            ],
        },
    ]
}

/// Runs the gait of `o` on the towing tank and writes `timeseries.csv`, `timeseries.svg` and
/// `metrics.json` into `o.out`.
pub fn run(o: &SimOptions) -> Result<SimSummary> {
    crate::bounds::duration("--seconds", o.seconds)?;
    let params = load_params(o.params.as_deref())?;
    let gait = resolve_gait(&o.gait)?;
    let rate = params.timing.control_rate_hz as f64;
    if gait.freq_hz >= 0.5 * rate {
        bail!(
            "--gait frequency {} Hz is at or above the control rate's Nyquist limit ({} Hz): {} Hz set-points \
             could not represent it",
            gait.freq_hz,
            0.5 * rate,
            rate
        );
    }
    let steps = (o.seconds * rate).round().max(1.0) as usize;
    ensure_dir(&o.out)?;
    tracing::info!(?gait, steps, "simulating gait");
    let rec = run_gait(&params, &gait, steps, o.seed).context("simulation failed")?;
    let metrics = rec.metrics(rate, gait.freq_hz);
    let effort = rec.effort();
    write_csv(&o.out.join("timeseries.csv"), &header(), rows(&rec))?;
    write_panels(&o.out.join("timeseries.svg"), "time (s)", &figure(&rec))?;
    write_json(
        &o.out.join("metrics.json"),
        &serde_json::json!({
            "gait": gait, "seed": o.seed, "seconds": o.seconds, "metrics": metrics,
            "servo_model": params.servo.model, "effort": effort,
        }),
    )?;
    Ok(SimSummary { gait, metrics, servo_model: params.servo.model, effort, out: o.out.clone() })
}
