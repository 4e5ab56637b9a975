//! Parameters of the free-swimming quadruped's body and tank, loaded from a versioned TOML file.
//!
//! The limbs are the towing tank's (their geometry, servos, linkage and hydrodynamics come from
//! [`TowingTankParams`](crate::TowingTankParams)); this file holds what the single-limb rig does
//! not have: the rigid body, its added mass and damping, the hull corrections (viscous Munk
//! moment, forward-speed lift damping, stern tether, buoyancy lost above the surface), where the hips sit, the tank, the start
//! disturbances and the trial length. The default file, `params/quadruped.toml`, is embedded and
//! documents each value's unit and source; as for the towing tank, every key must be given and
//! unknown keys are refused.

use super::current::TankCurrentParams;
use crate::params::{invalid, load_toml, parse_toml, ParamsError};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The embedded default parameter file.
pub const DEFAULT_QUADRUPED_TOML: &str = include_str!("../../params/quadruped.toml");

/// The quadruped parameter-file version this build understands.
pub const QUADRUPED_PARAMS_VERSION: u32 = 2;

/// One value per body degree of freedom, in Fossen's order (u, v, w, p, q, r).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dof6 {
    /// Along x (translation units).
    pub surge: f64,
    /// Along y.
    pub sway: f64,
    /// Along z.
    pub heave: f64,
    /// About x (rotation units).
    pub roll: f64,
    /// About y.
    pub pitch: f64,
    /// About z.
    pub yaw: f64,
}

impl Dof6 {
    /// `[surge, sway, heave, roll, pitch, yaw]`.
    pub const fn to_array(self) -> [f64; 6] {
        [self.surge, self.sway, self.heave, self.roll, self.pitch, self.yaw]
    }

    /// From `[surge, sway, heave, roll, pitch, yaw]`.
    pub const fn from_array(a: [f64; 6]) -> Self {
        Dof6 { surge: a[0], sway: a[1], heave: a[2], roll: a[3], pitch: a[4], yaw: a[5] }
    }
}

/// The rigid body: envelope, mass, buoyancy, inertia and centre of gravity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyParams {
    /// Envelope length along x (m). Default 0.48.
    pub length: f64,
    /// Envelope width along y (m). Default 0.25.
    pub width: f64,
    /// Envelope height along z (m). Default 0.088.
    pub height: f64,
    /// Mass m, limbs included (kg). Default 5.0.
    pub mass: f64,
    /// Displaced volume ∇ (m³). Default 0.005 (neutral buoyancy).
    pub displaced_volume: f64,
    /// Principal moments of inertia about the CG, `[I_xx, I_yy, I_zz]` (kg·m²). Default: the
    /// uniform box, `[0.029268, 0.099227, 0.122042]`.
    pub inertia: [f64; 3],
    /// Centre of gravity r_g relative to the CB, body frame (m). Default `[0, 0, −0.03]`.
    pub centre_of_gravity: [f64; 3],
}

impl BodyParams {
    /// Half of the envelope along each body axis (m).
    pub fn half_extents(&self) -> [f64; 3] {
        [0.5 * self.length, 0.5 * self.width, 0.5 * self.height]
    }
}

/// Linear and quadratic damping, diagonal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Damping {
    /// Linear coefficients (N·s/m, N·m·s). Default 0.1 per translation, 0.002 per rotation.
    pub linear: Dof6,
    /// Quadratic coefficients ½ρC_dA (kg/m) and their rotational integrals (kg·m²).
    pub quadratic: Dof6,
}

/// Where the hip axes sit relative to the CB: `(±x, ±y, z)`, the paper's `(L_x, L_y, h)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HipPlacement {
    /// L_x ≥ 0 (m). Default 0.18.
    pub x: f64,
    /// L_y ≥ 0 (m). Default 0.10.
    pub y: f64,
    /// h, negative below the CB (m). Default −0.03.
    pub z: f64,
}

/// The tank.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TankParams {
    /// Length along the tank frame's x, from the start wall (m). Default 4.0.
    pub length: f64,
    /// Width, centred on the tank frame's y = 0 (m). Default 1.5.
    pub width: f64,
    /// Water depth below the free surface z = 0 (m). Default 1.0.
    pub depth: f64,
    /// Start position of the CB, tank frame (m). Default `[0.5, 0, −0.5]`.
    pub start: [f64; 3],
}

/// Seeded start disturbances: each component is drawn uniformly in `[−value, value]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Disturbance {
    /// Switch. Default true.
    pub enabled: bool,
    /// Position offset per axis (m). Default 0.01.
    pub position: f64,
    /// Roll, pitch and yaw offset (rad). Default 0.02.
    pub attitude: f64,
    /// Linear velocity per axis (m/s). Default 0.005.
    pub linear_velocity: f64,
    /// Angular velocity per axis (rad/s). Default 0.01.
    pub angular_velocity: f64,
}

/// White noise added to the body wrench at every physics step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcessNoise {
    /// Switch. Default false.
    pub enabled: bool,
    /// Standard deviation of each force component (N). Default 0.02.
    pub force_std: f64,
    /// Standard deviation of each moment component (N·m). Default 0.002.
    pub moment_std: f64,
}

/// Trial settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Trial {
    /// Length of a free-swimming trial (s). Default 6.0.
    pub duration: f64,
}

/// Viscous reduction of the potential-flow (Munk) moment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MunkMoment {
    /// Switch; off gives the ideal-fluid C_A (κ = 1). Default true.
    pub enabled: bool,
    /// κ ∈ [0, 1], the fraction of the ideal-fluid coupling `ν₁ × (M_A₁₁ ν₁)` kept in the pitch
    /// and yaw moments (dimensionless). Default 0.6.
    pub factor: f64,
}

/// Forward-speed (lifting-surface) damping: forces and moments `−k |u| (·)` in heave, pitch,
/// sway and yaw, see [`super::estimates::planform_lift_damping`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiftDamping {
    /// Switch. Default true.
    pub enabled: bool,
    /// Z = −heave·|u|·w (kg/m). Default 49.09.
    pub heave: f64,
    /// M = −pitch·|u|·q (kg·m). Default 0.9425.
    pub pitch: f64,
    /// Y = −sway·|u|·v (kg/m). Default 6.080.
    pub sway: f64,
    /// N = −yaw·|u|·r (kg·m). Default 0.1167.
    pub yaw: f64,
}

/// A power/data cable attached at the stern, trailing along the tank's −x.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tether {
    /// Switch. Default true.
    pub enabled: bool,
    /// Cable diameter d (m). Default 0.006.
    pub diameter: f64,
    /// Wetted length ℓ (m). Default 1.0.
    pub length: f64,
    /// Normal (cross-flow) drag coefficient C_dn on the projected area d·ℓ. Default 1.2.
    pub normal_drag: f64,
    /// Tangential (skin-friction) drag coefficient C_dt on the wetted area π·d·ℓ. Default 0.015.
    pub tangential_drag: f64,
}

/// Buoyancy of the part of the envelope below the free surface z = 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FreeSurface {
    /// Switch; off keeps the surface a lid and the buoyancy whole. Default true.
    pub enabled: bool,
    /// Columns along the body's x and y over which the submerged volume is summed (each
    /// column is cut exactly by the surface). Default `[24, 12]`.
    pub columns: [u32; 2],
}

/// Every parameter of the quadruped's body and tank.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuadrupedParams {
    /// File format version ([`QUADRUPED_PARAMS_VERSION`]).
    pub version: u32,
    /// Rigid body.
    pub body: BodyParams,
    /// Diagonal of the added-mass matrix M_A (kg, kg·m²).
    pub added_mass: Dof6,
    /// Damping D(ν).
    pub damping: Damping,
    /// Viscous reduction of the Munk moment.
    pub munk_moment: MunkMoment,
    /// Forward-speed lift damping.
    pub lift_damping: LiftDamping,
    /// Stern tether drag.
    pub tether: Tether,
    /// Buoyancy lost above the free surface.
    pub free_surface: FreeSurface,
    /// Hip placement.
    pub hips: HipPlacement,
    /// Tank.
    pub tank: TankParams,
    /// Start disturbances.
    pub disturbance: Disturbance,
    /// Process noise on the wrench.
    pub process_noise: ProcessNoise,
    /// Trial.
    pub trial: Trial,
    /// The tank's current; absent from a file, still water.
    #[serde(default)]
    pub current: TankCurrentParams,
}

impl Default for QuadrupedParams {
    fn default() -> Self {
        Self::from_toml_str(DEFAULT_QUADRUPED_TOML, "embedded default")
            .expect("the embedded quadruped parameter file is valid (checked by a test)")
    }
}

impl QuadrupedParams {
    /// Parses and validates parameters from TOML text; `origin` names the source in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ParamsError> {
        parse_toml(text, origin, Self::validate)
    }

    /// Reads, parses and validates a parameter file.
    pub fn load(path: &Path) -> Result<Self, ParamsError> {
        load_toml(path, Self::validate)
    }

    /// The parameters as TOML (for run directories).
    pub fn to_toml_string(&self) -> String {
        toml::to_string_pretty(self).expect("parameters always serialise")
    }

    /// Control steps in a trial at `control_rate_hz` (rounded to the nearest step, at least 1).
    pub fn trial_steps(&self, control_rate_hz: f64) -> usize {
        ((self.trial.duration * control_rate_hz).round() as usize).max(1)
    }

    /// Checks every value for its physical range and that the body starts inside the tank.
    pub fn validate(&self) -> Result<(), ParamsError> {
        if self.version != QUADRUPED_PARAMS_VERSION {
            return Err(ParamsError::Version { found: self.version, expected: QUADRUPED_PARAMS_VERSION });
        }
        let positive = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(key, format!("must be positive and finite, got {v}")))
            }
        };
        let non_negative = |key: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(invalid(key, format!("must be non-negative and finite, got {v}")))
            }
        };
        let b = &self.body;
        positive("body.length", b.length)?;
        positive("body.width", b.width)?;
        positive("body.height", b.height)?;
        positive("body.mass", b.mass)?;
        non_negative("body.displaced_volume", b.displaced_volume)?;
        for (i, axis) in ["xx", "yy", "zz"].iter().enumerate() {
            positive(&format!("body.inertia[{i}] (I_{axis})"), b.inertia[i])?;
        }
        let [ix, iy, iz] = b.inertia;
        if ix + iy < iz || iy + iz < ix || iz + ix < iy {
            return Err(invalid(
                "body.inertia",
                "principal moments must satisfy the triangle inequality (no real body has them otherwise)",
            ));
        }
        let half = b.half_extents();
        for (i, &c) in b.centre_of_gravity.iter().enumerate() {
            if !(c.is_finite() && c.abs() <= half[i]) {
                return Err(invalid(
                    &format!("body.centre_of_gravity[{i}]"),
                    format!("must lie inside the envelope (|·| ≤ {} m), got {c}", half[i]),
                ));
            }
        }
        let names = ["surge", "sway", "heave", "roll", "pitch", "yaw"];
        for (section, values) in [
            ("added_mass", self.added_mass),
            ("damping.linear", self.damping.linear),
            ("damping.quadratic", self.damping.quadratic),
        ] {
            for (name, v) in names.iter().zip(values.to_array()) {
                non_negative(&format!("{section}.{name}"), v)?;
            }
        }
        let k = self.munk_moment.factor;
        if !(k.is_finite() && (0.0..=1.0).contains(&k)) {
            return Err(invalid("munk_moment.factor", format!("must lie in [0, 1], got {k}")));
        }
        let l = &self.lift_damping;
        for (name, v) in [("heave", l.heave), ("pitch", l.pitch), ("sway", l.sway), ("yaw", l.yaw)] {
            non_negative(&format!("lift_damping.{name}"), v)?;
        }
        let t = &self.tether;
        positive("tether.diameter", t.diameter)?;
        non_negative("tether.length", t.length)?;
        non_negative("tether.normal_drag", t.normal_drag)?;
        non_negative("tether.tangential_drag", t.tangential_drag)?;
        for (i, &n) in self.free_surface.columns.iter().enumerate() {
            if !(1..=1000).contains(&n) {
                return Err(invalid(&format!("free_surface.columns[{i}]"), format!("must lie in [1, 1000], got {n}")));
            }
        }
        let h = &self.hips;
        non_negative("hips.x", h.x)?;
        non_negative("hips.y", h.y)?;
        if !h.z.is_finite() {
            return Err(invalid("hips.z", format!("must be finite, got {}", h.z)));
        }
        let t = &self.tank;
        positive("tank.length", t.length)?;
        positive("tank.width", t.width)?;
        positive("tank.depth", t.depth)?;
        // The body must start inside the tank whatever its start attitude (half-diagonal margin).
        let reach = (half[0] * half[0] + half[1] * half[1] + half[2] * half[2]).sqrt() + self.disturbance.position;
        let bounds = [(0.0, t.length), (-0.5 * t.width, 0.5 * t.width), (-t.depth, 0.0)];
        for (i, (lo, hi)) in bounds.iter().enumerate() {
            let s = t.start[i];
            if !(s.is_finite() && s - reach >= *lo && s + reach <= *hi) {
                return Err(invalid(
                    &format!("tank.start[{i}]"),
                    format!("the body ({reach:.3} m from its CB to a corner, disturbance included) must start inside [{lo}, {hi}] m, got {s}"),
                ));
            }
        }
        let d = &self.disturbance;
        non_negative("disturbance.position", d.position)?;
        non_negative("disturbance.attitude", d.attitude)?;
        non_negative("disturbance.linear_velocity", d.linear_velocity)?;
        non_negative("disturbance.angular_velocity", d.angular_velocity)?;
        if d.attitude > 0.5 {
            return Err(invalid(
                "disturbance.attitude",
                format!("must be a small angle (≤ 0.5 rad), got {}", d.attitude),
            ));
        }
        non_negative("process_noise.force_std", self.process_noise.force_std)?;
        non_negative("process_noise.moment_std", self.process_noise.moment_std)?;
        positive("trial.duration", self.trial.duration)?;
        self.current.validate(&self.tank)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_file_parses_round_trips_and_typos_are_refused() {
        let p = QuadrupedParams::default();
        let again = QuadrupedParams::from_toml_str(&p.to_toml_string(), "round trip").unwrap();
        assert_eq!(again, p);
        let typo = DEFAULT_QUADRUPED_TOML.replace("[trial]", "[trial]\ndurration = 1.0");
        assert!(matches!(QuadrupedParams::from_toml_str(&typo, "typo"), Err(ParamsError::Parse(_))));
        let v1 = DEFAULT_QUADRUPED_TOML.replace("version = 2", "version = 1");
        assert!(matches!(QuadrupedParams::from_toml_str(&v1, "v1"), Err(ParamsError::Version { found: 1, .. })));
        assert_eq!(p.trial_steps(20.0), 120);
    }

    /// Both parameter files go through the one loader: a good file loads, and a missing,
    /// malformed or invalid one is refused with the same errors, naming the file.
    #[test]
    fn both_loaders_read_files_and_name_them_in_errors() {
        let dir = tempfile::tempdir().unwrap();
        let file = |name: &str, text: &str| {
            let path = dir.path().join(name);
            std::fs::write(&path, text).unwrap();
            path
        };
        let quad = file("quadruped.toml", DEFAULT_QUADRUPED_TOML);
        assert_eq!(QuadrupedParams::load(&quad).unwrap(), QuadrupedParams::default());
        let tank = file("towing_tank.toml", crate::params::DEFAULT_TOML);
        assert_eq!(crate::TowingTankParams::load(&tank).unwrap(), crate::TowingTankParams::default());

        let missing = dir.path().join("missing.toml");
        for err in [QuadrupedParams::load(&missing).unwrap_err(), crate::TowingTankParams::load(&missing).unwrap_err()]
        {
            assert!(matches!(err, ParamsError::Read { .. }), "{err:?}");
            assert!(err.to_string().starts_with(&format!("cannot read parameter file {}: ", missing.display())));
        }
        let broken = file("broken.toml", "version = ");
        for err in [QuadrupedParams::load(&broken).unwrap_err(), crate::TowingTankParams::load(&broken).unwrap_err()] {
            assert!(matches!(err, ParamsError::Parse(_)), "{err:?}");
            let shown = err.to_string();
            assert!(shown.starts_with(&format!("malformed parameter file {}, line 1", broken.display())), "{shown}");
            assert!(!shown.contains('\n'), "{shown}");
        }
        let v1 = file("v1.toml", &DEFAULT_QUADRUPED_TOML.replace("version = 2", "version = 1"));
        assert!(matches!(QuadrupedParams::load(&v1), Err(ParamsError::Version { found: 1, .. })));
    }

    #[test]
    fn out_of_range_values_name_their_key() {
        let key_of = |p: &QuadrupedParams| match p.validate() {
            Err(ParamsError::Invalid { key, .. }) => key,
            other => panic!("expected an invalid key, got {other:?}"),
        };
        let mut p = QuadrupedParams::default();
        p.body.mass = -1.0;
        assert_eq!(key_of(&p), "body.mass");
        let mut p = QuadrupedParams::default();
        p.damping.quadratic.yaw = f64::NAN;
        assert_eq!(key_of(&p), "damping.quadratic.yaw");
        let mut p = QuadrupedParams::default();
        p.tank.start[0] = 0.1;
        assert_eq!(key_of(&p), "tank.start[0]");
        let mut p = QuadrupedParams::default();
        p.body.inertia = [1.0, 0.1, 0.1];
        assert_eq!(key_of(&p), "body.inertia");
        let mut p = QuadrupedParams::default();
        p.body.centre_of_gravity[2] = -0.1;
        assert_eq!(key_of(&p), "body.centre_of_gravity[2]");
        let mut p = QuadrupedParams::default();
        p.munk_moment.factor = 1.5;
        assert_eq!(key_of(&p), "munk_moment.factor");
        let mut p = QuadrupedParams::default();
        p.lift_damping.yaw = -1.0;
        assert_eq!(key_of(&p), "lift_damping.yaw");
        let mut p = QuadrupedParams::default();
        p.tether.diameter = 0.0;
        assert_eq!(key_of(&p), "tether.diameter");
        let mut p = QuadrupedParams::default();
        p.free_surface.columns[1] = 0;
        assert_eq!(key_of(&p), "free_surface.columns[1]");
    }
}
