//! `safeswim animate`.

use crate::args::{ParamsArg, SeedArg};
use anyhow::Result;
use clap::Args;
use safeswim_lab::animate::{animate, AnimateOptions};
use std::path::PathBuf;

/// Options of `safeswim animate`.
#[derive(Debug, Args)]
pub struct AnimateArgs {
    /// A trained run: its steady cycle under the mean action (like `record-gait RUN_DIR`), with
    /// the run's own simulator parameters (`--params` is ignored).
    #[arg(long, value_name = "RUN_DIR", conflicts_with = "gait")]
    pub run: Option<PathBuf>,
    /// A gait primitive file, or a sinusoid: its file, `A_H,A_K,f,phi[,offset_hip,offset_knee]`
    /// (offsets 3pi/4 when left out) or `amp_hip=…,amp_knee=…,…` as `sim --gait` takes it.
    #[arg(long)]
    pub gait: Option<String>,
    /// Swim it on the quadruped (diagonal pairs half a cycle apart) instead of the towing tank.
    #[arg(long)]
    pub quadruped: bool,
    /// Gait cycles to play: more than 0, at most 20.
    #[arg(long, default_value_t = 2.0)]
    pub cycles: f64,
    /// Frames per second of the animation: more than 0, at most the control rate.
    #[arg(long, default_value_t = 10.0)]
    pub fps: f64,
    /// Width of each picture (px), 64 to 4096.
    #[arg(long, default_value_t = 480)]
    pub width: u32,
    /// Height of the picture (px, 64 to 4096; the quadruped's two views, stacked, take the
    /// heights that fit the tank at this width).
    #[arg(long, default_value_t = 320)]
    pub height: u32,
    #[command(flatten)]
    pub seed: SeedArg,
    #[command(flatten)]
    pub params: ParamsArg,
    /// Quadruped body and tank parameters.
    #[arg(long)]
    pub quad_params: Option<PathBuf>,
    /// Output file (.svg).
    #[arg(long, default_value = "animation.svg")]
    pub out: PathBuf,
}

impl AnimateArgs {
    /// The lab's options for these arguments.
    pub fn options(&self) -> AnimateOptions {
        AnimateOptions {
            run: self.run.clone(),
            gait: self.gait.clone(),
            quadruped: self.quadruped,
            cycles: self.cycles,
            fps: self.fps,
            width: self.width,
            height: self.height,
            seed: self.seed.seed,
            params: self.params.params.clone(),
            quad_params: self.quad_params.clone(),
            out: self.out.clone(),
        }
    }
}

/// Runs the command.
pub fn run(args: &AnimateArgs) -> Result<()> {
    let n = animate(&args.options())?;
    println!("{}: {n} frames, looping", args.out.display());
    Ok(())
}
