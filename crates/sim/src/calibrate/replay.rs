//! Replaying a recorded episode's joint commands through the simulator.

use super::log::{Episode, N_CHANNELS};
use super::CalibrationError;
use crate::params::TowingTankParams;
use crate::towing_tank::TowingTank;

/// What the simulator measured while replaying an episode, one entry per step.
#[derive(Debug, Clone, PartialEq)]
pub struct Replay {
    /// The simulated channels ([`super::log::CHANNELS`]).
    pub channels: Vec<[f64; N_CHANNELS]>,
    /// Sine and cosine of the rotation from the sensor frame into the carriage frame at the end
    /// of each step: a constant sensor-frame bias `b` reads `(c·bx − s·bz, s·bx + c·bz)` in
    /// `(fx, fz)` and `b_my` in `my`.
    pub rotation: Vec<(f64, f64)>,
}

/// Replays `episode`'s commands on a towing tank with `params`, sensor noise and drift off (the
/// fit compares expected readings), from the episode's first measured pose.
pub fn replay(params: &TowingTankParams, episode: &Episode) -> Result<Replay, CalibrationError> {
    let mut p = params.clone().without_sensor_noise();
    p.timing.episode_steps = episode.len();
    let pose = p.limits.clamp(episode.start_pose());
    let sim = |e: String| CalibrationError::Simulation { episode: episode.name.clone(), reason: e };
    let mut tank = TowingTank::new(p).map_err(|e| sim(e.to_string()))?;
    tank.reset_with_pose(0, pose).map_err(|e| sim(e.to_string()))?;
    let mut out = Replay { channels: Vec::with_capacity(episode.len()), rotation: Vec::with_capacity(episode.len()) };
    for &cmd in &episode.command {
        let step = tank.step_to(cmd).map_err(|e| sim(e.to_string()))?;
        let (a, f) = (step.observation.joints.angle, step.filtered);
        out.channels.push([a.hip, a.knee, f.fx, f.fz, f.my]);
        // The chain turns sensor readings into the carriage frame by the shank's direction
        // e_s = (cos σ, −sin σ): `rotated_about_y(−sin σ, cos σ)` with sin σ = −e_s,z.
        let along = tank.pose().along;
        out.rotation.push((along[1], along[0]));
    }
    Ok(out)
}
