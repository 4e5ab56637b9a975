//! `safeswim sim`.

use crate::args::{ParamsArg, SeedArg};
use anyhow::Result;
use clap::Args;
use safeswim_lab::sim::{self, SimOptions, SimSummary};
use safeswim_sim::servo::ServoModel;
use std::path::PathBuf;

/// Options of `safeswim sim`.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// The gait: a file (JSON/TOML, e.g. the `bf_gait.json` of a search) or an inline list
    /// `amp_hip=…,amp_knee=…,freq_hz=…,phase=…,offset_hip=…,offset_knee=…`, or the values alone
    /// in that order, four (`A_H,A_K,f,phi`, both offsets 3pi/4) or six (radians, Hz; `pi`
    /// expressions such as `pi/3` are accepted).
    #[arg(
        long,
        default_value = "amp_hip=pi/4,amp_knee=pi/6,freq_hz=0.45,phase=pi/2,offset_hip=3pi/4,offset_knee=3pi/4"
    )]
    pub gait: String,
    /// Simulated duration (s): more than 0, at most a day (86 400 s; the environment variable SAFESWIM_MAX_SECONDS sets the limit).
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true)]
    pub seconds: f64,
    #[command(flatten)]
    pub seed: SeedArg,
    #[command(flatten)]
    pub params: ParamsArg,
    /// Output directory (created if missing).
    #[arg(long, default_value = "runs/sim")]
    pub out: PathBuf,
}

impl SimArgs {
    /// The lab's options for these arguments.
    pub fn options(&self) -> SimOptions {
        SimOptions {
            gait: self.gait.clone(),
            seconds: self.seconds,
            seed: self.seed.seed,
            params: self.params.params.clone(),
            out: self.out.clone(),
        }
    }
}

/// Runs the command.
pub fn run(args: &SimArgs) -> Result<()> {
    let s = sim::run(&args.options())?;
    print(&s)
}

fn print(s: &SimSummary) -> Result<()> {
    let (m, e) = (&s.metrics, &s.effort);
    println!("gait: {}", serde_json::to_string(&s.gait)?);
    println!("mean thrust         {:+.4} N", m.mean_thrust);
    println!("mean lift           {:+.4} N", m.mean_lift);
    println!("lift variance       {:.5} N²", m.lift_variance);
    println!(
        "average cost        {:.4} N  (|Fz_t + Fz(t-P/2)|, P = {:.2} steps, f* = {:.3} Hz)",
        m.average_cost, m.period, m.frequency_hz
    );
    println!("episode reward      {:.3}", m.episode_reward);
    let model = match s.servo_model {
        ServoModel::Motor => "motor",
        ServoModel::Kinematic => "kinematic (torque its motion needs)",
    };
    println!("servos ({model}):      peak torque   RMS torque   mean power");
    for (name, peak, rms, power) in [
        ("hip", e.peak_torque.hip, e.rms_torque.hip, e.mean_power.hip),
        ("knee", e.peak_torque.knee, e.rms_torque.knee, e.mean_power.knee),
    ] {
        println!("  {name:<4}               {peak:>7.3} N·m   {rms:>6.3} N·m   {power:>6.2} W");
    }
    println!("wrote {}/{{timeseries.csv, timeseries.svg, metrics.json}}", s.out.display());
    Ok(())
}
