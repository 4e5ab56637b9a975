//! `safeswim animate`: a gait as one self-contained animated SVG, on the towing tank (the limb
//! in side view with its web and force) or on the quadruped (from above and from the side).
//!
//! The gait is a trained run's steady cycle (its gait primitive, recorded as `record-gait`
//! does), a gait primitive file, or a sinusoid; it is played from rest for `--cycles` cycles and
//! every frame of `--fps` is drawn by the renderer of `safeswim_sim::render`.

use crate::error::{bail, Context, Result};
use crate::inputs::load_params;
use crate::record_gait::record_run;
use crate::swim::{load_quad_params, resolve_primitive};
use safeswim_core::io::write_atomic;
use safeswim_core::primitive::{limb_setpoints, Coordination, GaitPrimitive};
use safeswim_sim::render::{animated_svg, fitted_height, limb_scene, quad_scene, Projection, QuadFrame, Sheet};
use safeswim_sim::{Quadruped, QuadrupedParams, TowingTank, TowingTankParams};
use std::path::{Path, PathBuf};

/// What `safeswim animate` plays and how it draws it.
#[derive(Debug, Clone)]
pub struct AnimateOptions {
    /// A trained run whose steady cycle is played (takes precedence over `gait`).
    pub run: Option<PathBuf>,
    /// A gait primitive file or a sinusoid (see [`resolve_primitive`]).
    pub gait: Option<String>,
    /// Play it on the quadruped instead of the towing tank.
    pub quadruped: bool,
    /// Gait cycles to play, in (0, 20].
    pub cycles: f64,
    /// Frames per second, at most the control rate.
    pub fps: f64,
    /// Width of each picture (px).
    pub width: u32,
    /// Height of the tank picture (px).
    pub height: u32,
    /// Seed of the sensor noise (tank) or the start disturbance (quadruped).
    pub seed: u64,
    /// Simulator parameter file, unused with `run`; the embedded default when `None`.
    pub params: Option<PathBuf>,
    /// Quadruped parameter file; the embedded default when `None`.
    pub quad_params: Option<PathBuf>,
    /// The `.svg` file to write.
    pub out: PathBuf,
}

/// Checks the options that do not need a simulation.
fn check(a: &AnimateOptions) -> Result<()> {
    if a.run.is_none() && a.gait.is_none() {
        bail!("give a run directory (--run) or a gait (--gait)");
    }
    crate::bounds::real("--cycles", a.cycles, 0.0, 20.0, true)?;
    // The control rate bounds it further once the parameters are read.
    crate::bounds::real("--fps", a.fps, 0.0, 1000.0, true)?;
    for (name, v) in [("--width", a.width), ("--height", a.height)] {
        if !(64..=4096).contains(&v) {
            bail!("{name} must be between 64 and 4096 px, got {v}");
        }
    }
    if a.out.extension().and_then(|e| e.to_str()) != Some("svg") {
        bail!("--out must name an .svg file, got {}", a.out.display());
    }
    Ok(())
}

/// The gait and the parameters it is played with.
fn gait_and_params(a: &AnimateOptions) -> Result<(GaitPrimitive, TowingTankParams)> {
    match (&a.run, &a.gait) {
        (Some(dir), _) => {
            let params = crate::run_dir::RunDir::at(dir).read_params()?;
            Ok((record_run(dir, a.seed)?, params))
        }
        (None, Some(g)) => {
            let params = load_params(a.params.as_deref())?;
            Ok((resolve_primitive(g, &params)?, params))
        }
        (None, None) => unreachable!("checked"),
    }
}

/// How many control steps apart the frames are at `fps` frames per second.
fn stride(control_hz: f64, fps: f64) -> Result<usize> {
    if fps > control_hz {
        bail!("--fps {fps:?} is above the control rate ({control_hz} Hz): there are no frames in between");
    }
    Ok((control_hz / fps).round().max(1.0) as usize)
}

/// The towing-tank animation's frames: the primitive played through `step_to` from rest.
pub fn tank_frames(
    p: &TowingTankParams,
    g: &GaitPrimitive,
    cycles: f64,
    fps: f64,
    seed: u64,
    size: (u32, u32),
) -> Result<(Vec<Sheet>, f64)> {
    g.validate()?;
    let rate = p.timing.control_rate_hz as f64;
    let every = stride(rate, fps)?;
    let steps = (cycles * g.period_s * rate).round().max(1.0) as usize;
    let mut env = TowingTank::new(p.clone())?;
    env.set_episode_steps(steps + 1);
    env.reset_with_pose(seed, p.limits.clamp(g.at(0.0))).context("starting the towing tank")?;
    let mut frames = vec![vec![limb_scene(p, &env.frame(), size.0, size.1)]];
    for k in 1..=steps {
        env.step_to(p.limits.clamp(g.at(k as f64 / rate))).with_context(|| format!("step {k}"))?;
        if k % every == 0 {
            frames.push(vec![limb_scene(p, &env.frame(), size.0, size.1)]);
        }
    }
    Ok((frames, rate / every as f64))
}

/// The quadruped animation's frames: top view above side view, each as tall as it needs at
/// `width` pixels wide.
pub fn quad_frames(
    limb: &TowingTankParams,
    body: &QuadrupedParams,
    g: &GaitPrimitive,
    cycles: f64,
    fps: f64,
    seed: u64,
    width: u32,
) -> Result<(Vec<Sheet>, f64)> {
    g.validate()?;
    let mut quad = Quadruped::new(limb, body.clone()).context("building the quadruped")?;
    let rate = quad.control_rate_hz();
    let every = stride(rate, fps)?;
    let steps = (cycles * g.period_s * rate).round().max(1.0) as usize;
    let coordination = Coordination::HalfCycle;
    let start = quad.reset(seed, limb_setpoints(g, coordination, 0.0)).context("resetting the quadruped")?;
    let mut trail = vec![[start.eta[0], start.eta[1], start.eta[2]]];
    let (top, side) = (fitted_height(body, Projection::Top, width), fitted_height(body, Projection::Side, width));
    let frame = |quad: &Quadruped, trail: &[[f64; 3]], force: [f64; 2]| {
        let f = QuadFrame {
            time: quad.time(),
            state: quad.state(),
            limbs: quad.limbs().each_ref().map(|l| l.pose()),
            trail: trail.to_vec(),
            force,
        };
        vec![
            quad_scene(body, limb, &f, Projection::Top, width, top),
            quad_scene(body, limb, &f, Projection::Side, width, side),
        ]
    };
    let mut frames = vec![frame(&quad, &trail, [0.0; 2])];
    for k in 1..=steps {
        let s = quad.step(limb_setpoints(g, coordination, k as f64 / rate)).with_context(|| format!("step {k}"))?;
        trail.push([s.state.eta[0], s.state.eta[1], s.state.eta[2]]);
        if k % every == 0 {
            frames.push(frame(&quad, &trail, [s.propulsor.fx, s.propulsor.fz]));
        }
    }
    Ok((frames, rate / every as f64))
}

/// Writes the animation `a` describes; returns the frame count.
pub fn animate(a: &AnimateOptions) -> Result<usize> {
    check(a)?;
    let (g, params) = gait_and_params(a)?;
    let size = (a.width, a.height);
    let (frames, fps) = if a.quadruped {
        let body = load_quad_params(a.quad_params.as_deref())?;
        quad_frames(&params, &body, &g, a.cycles, a.fps, a.seed, a.width)?
    } else {
        tank_frames(&params, &g, a.cycles, a.fps, a.seed, size)?
    };
    write_svg(&a.out, &animated_svg(&frames, fps))?;
    Ok(frames.len())
}

fn write_svg(path: &Path, svg: &str) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        crate::output::ensure_dir(dir)?;
    }
    write_atomic(path, svg.as_bytes()).with_context(|| format!("writing {}", path.display()))
}
