//! `safeswim sim`: run one sinusoidal gait on the towing tank and write its time series.

use crate::inputs::{load_params, resolve_gait};
use crate::output::{ensure_dir, num, write_csv, write_json};
use crate::plot::{write_panels, Panel, Series, PALETTE};
use crate::error::{bail, Context, Result};
use clap::Args;
use safeswim_core::WRENCH_CHANNELS;
use safeswim_sim::{run_gait, GaitRecord};
use std::path::PathBuf;

/// Options of `safeswim sim`.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// The gait: a file (JSON/TOML, e.g. the `bf_gait.json` of a search) or an inline list
    /// `amp_hip=…,amp_knee=…,freq_hz=…,phase=…,offset_hip=…,offset_knee=…` (radians, Hz;
    /// `pi` expressions such as `pi/3` are accepted).
    #[arg(
        long,
        default_value = "amp_hip=pi/4,amp_knee=pi/6,freq_hz=0.45,phase=pi/2,offset_hip=3pi/4,offset_knee=3pi/4"
    )]
    pub gait: String,
    /// Simulated duration (s).
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true)]
    pub seconds: f64,
    /// Seed of the sensor noise and drift.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Simulator parameter file (TOML); the embedded default when omitted.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Output directory (created if missing).
    #[arg(long, default_value = "runs/sim")]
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

/// Runs the command.
pub fn run(args: &SimArgs) -> Result<()> {
    if !(args.seconds.is_finite() && args.seconds > 0.0) {
        bail!("--seconds must be a positive number, got {}", args.seconds);
    }
    let params = load_params(args.params.as_deref())?;
    let gait = resolve_gait(&args.gait)?;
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
    let steps = (args.seconds * rate).round().max(1.0) as usize;
    ensure_dir(&args.out)?;
    tracing::info!(?gait, steps, "simulating gait");
    let rec = run_gait(&params, &gait, steps, args.seed).context("simulation failed")?;
    let metrics = rec.metrics(rate, gait.freq_hz);
    let effort = rec.effort();
    write_csv(&args.out.join("timeseries.csv"), &header(), rows(&rec))?;
    write_panels(&args.out.join("timeseries.svg"), "time (s)", &figure(&rec))?;
    write_json(
        &args.out.join("metrics.json"),
        &serde_json::json!({
            "gait": gait, "seed": args.seed, "seconds": args.seconds, "metrics": metrics,
            "servo_model": params.servo.model, "effort": effort,
        }),
    )?;
    println!("gait: {}", serde_json::to_string(&gait)?);
    println!("mean thrust         {:+.4} N", metrics.mean_thrust);
    println!("mean lift           {:+.4} N", metrics.mean_lift);
    println!("lift variance       {:.5} N²", metrics.lift_variance);
    println!(
        "average cost        {:.4} N  (|Fz_t + Fz(t-P/2)|, P = {:.2} steps, f* = {:.3} Hz)",
        metrics.average_cost, metrics.period, metrics.frequency_hz
    );
    println!("episode reward      {:.3}", metrics.episode_reward);
    let model = match params.servo.model {
        safeswim_sim::servo::ServoModel::Motor => "motor",
        safeswim_sim::servo::ServoModel::Kinematic => "kinematic (torque its motion needs)",
    };
    println!("servos ({model}):      peak torque   RMS torque   mean power");
    for (name, peak, rms, power) in [
        ("hip", effort.peak_torque.hip, effort.rms_torque.hip, effort.mean_power.hip),
        ("knee", effort.peak_torque.knee, effort.rms_torque.knee, effort.mean_power.knee),
    ] {
        println!("  {name:<4}               {peak:>7.3} N·m   {rms:>6.3} N·m   {power:>6.2} W");
    }
    println!("wrote {}/{{timeseries.csv, timeseries.svg, metrics.json}}", args.out.display());
    Ok(())
}
