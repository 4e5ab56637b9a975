//! Added mass of the web: the force needed to change the momentum of the water that a plate
//! carries with it when it moves normal to itself.
//!
//! In potential flow a flat strip of chord `c` moving normal to itself with velocity `V_n`
//! carries a fluid impulse `m_a V_n`, with the 2-D added mass per unit length `ρπ(c/2)²`
//! (the mass of water in the circumscribing cylinder). Motion along the strip carries none.
//! Per strip the impulse vector is
//!
//! ```text
//! I = m_a (v·n) n,    m_a = coefficient · ρπ(c/2)² · L
//! ```
//!
//! with `v` the strip velocity relative to the far-field water and `n` its unit normal
//! (`I` is unchanged by flipping `n`). The force of the water on the strip is
//!
//! ```text
//! F = −dI/dt ≈ −(I_k − I_{k−1}) / dt        (backward difference)
//! ```
//!
//! **Why the momentum derivative.** `dI/dt = m_a[(a·n + v·ṅ) n + (v·n) ṅ]`. The common shortcut
//! `−m_a (a·n) n` drops the terms from the turning normal. `F` as written is a total time
//! derivative, so `Σ F·dt` telescopes to `−(I_end − I_start)`: over any closed cycle of the
//! limb the added mass exchanges momentum with the water and gives it back, with zero mean
//! force. The shortcut is not a derivative of anything and on a pitching and heaving paddle it
//! has a non-zero mean, i.e. a spurious thrust (an early quasi-steady prototype of this limb
//! that used it reported 0.152 N best thrust where the momentum form gave 0.062 N). The
//! discrete form keeps the telescoping exactly, so the cycle mean is zero to round-off, not
//! just to `O(dt)`.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

/// Why an [`AddedMassParams`] was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AddedMassError {
    /// The coefficient is negative or not finite.
    #[error("added-mass `coefficient` must be finite and non-negative, got {0}")]
    InvalidCoefficient(f64),
}

/// 2-D strip-theory added mass (kg) of a flat strip of chord `chord` (m) and length `length`
/// (m) moving normal to itself in water of density `rho` (kg/m³): `ρπ(c/2)²·L`.
#[inline]
pub fn strip_added_mass(rho: f64, chord: f64, length: f64) -> f64 {
    let b = 0.5 * chord;
    rho * PI * b * b * length
}

/// Added mass (kg) of a thin circular disc of radius `radius` (m) moving broadside in water of
/// density `rho` (kg/m³): `(8/3)ρa³`, the exact potential-flow result (Lamb, *Hydrodynamics*;
/// Newman, *Marine Hydrodynamics*, 1977, ch. 4).
#[inline]
pub fn disc_added_mass(rho: f64, radius: f64) -> f64 {
    8.0 / 3.0 * rho * radius * radius * radius
}

/// Added-mass coefficient C_A of a thin rectangular plate moving normal to itself, for the
/// side ratio `b/a ≥ 1` (long side over short side), such that the added mass is
/// `C_A·ρ(π/4)a²b`, i.e. relative to strip theory across the short side. Linear interpolation
/// in the table of DNV-RP-H103 (2011), App. A, Table A-2 (after Meyerhoff 1970), which tends
/// to 1 (strip theory) for a long plate; `b/a < 1` is read as its inverse, NaN gives NaN.
pub fn rectangular_plate_coefficient(side_ratio: f64) -> f64 {
    const TABLE: [(f64, f64); 11] = [
        (1.00, 0.579),
        (1.25, 0.642),
        (1.59, 0.704),
        (2.00, 0.757),
        (2.50, 0.801),
        (3.00, 0.830),
        (4.00, 0.871),
        (5.00, 0.897),
        (6.25, 0.918),
        (8.00, 0.934),
        (10.00, 0.947),
    ];
    let r = if side_ratio < 1.0 { 1.0 / side_ratio } else { side_ratio };
    if r.is_nan() {
        return f64::NAN;
    }
    for w in TABLE.windows(2) {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        if r <= x1 {
            return y0 + (y1 - y0) * (r - x0) / (x1 - x0);
        }
    }
    // Beyond the table: towards the 2-D strip value 1 as a/b → 0.
    let (x, y) = TABLE[TABLE.len() - 1];
    1.0 - (1.0 - y) * x / r
}

/// Added-mass model switches.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AddedMassParams {
    /// Apply the added-mass force (default `true`).
    pub enabled: bool,
    /// Factor on the strip-theory added mass (dimensionless, ≥ 0). The parameter file uses
    /// 0.705, the 3-D correction of a rectangular plate of the web's side ratio 1.6
    /// ([`rectangular_plate_coefficient`]); [`Default`] is pure strip theory, `1.0`. Strip
    /// theory ignores the flow around the plate's ends and so overestimates a stubby plate: for
    /// a disc the exact `(8/3)ρa³` is `2/π ≈ 0.64` of strip theory's `(4π/3)ρa³`.
    pub coefficient: f64,
}

impl Default for AddedMassParams {
    fn default() -> Self {
        Self { enabled: true, coefficient: 1.0 }
    }
}

impl AddedMassParams {
    /// Checks the coefficient is finite and non-negative.
    pub fn validate(&self) -> Result<(), AddedMassError> {
        if self.coefficient.is_finite() && self.coefficient >= 0.0 {
            Ok(())
        } else {
            Err(AddedMassError::InvalidCoefficient(self.coefficient))
        }
    }
}

/// Added-mass state of one strip: the fluid impulse at the previous step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AddedMass {
    /// `I_{k−1}` (N·s), `None` right after a reset.
    impulse: Option<[f64; 2]>,
}

impl AddedMass {
    /// A strip with no impulse history.
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets the impulse history: the next [`Self::force`] returns zero and starts the
    /// backward difference.
    pub fn reset(&mut self) {
        self.impulse = None;
    }

    /// The fluid impulse stored at the last step (N·s), if any.
    pub fn impulse(&self) -> Option<[f64; 2]> {
        self.impulse
    }

    /// Added-mass force on the strip (N, (x, z)) over the step that just ended:
    /// `F = −(I_k − I_{k−1})/dt`, `I_k = coefficient·mass·(v·n) n`.
    ///
    /// `mass`: strip-theory added mass ([`strip_added_mass`], kg); `v`: strip velocity
    /// relative to the far-field water (m/s); `normal`: unit normal of the strip; `dt` (s).
    /// Returns zero on the first call after [`Self::reset`]; a non-positive `dt` returns zero
    /// and keeps the old impulse, so the momentum change is charged to the next step and the
    /// sum `Σ F·dt` still telescopes. Disabled: zero, and the history is cleared.
    #[inline]
    pub fn force(&mut self, p: &AddedMassParams, mass: f64, v: [f64; 2], normal: [f64; 2], dt: f64) -> [f64; 2] {
        if !p.enabled {
            self.impulse = None;
            return [0.0; 2];
        }
        if dt.is_nan() || dt <= 0.0 {
            return [0.0; 2];
        }
        let m_vn = p.coefficient * mass * (v[0] * normal[0] + v[1] * normal[1]);
        let now = [m_vn * normal[0], m_vn * normal[1]];
        let f = match self.impulse {
            Some(prev) => {
                let inv_dt = 1.0 / dt;
                [(prev[0] - now[0]) * inv_dt, (prev[1] - now[1]) * inv_dt]
            }
            None => [0.0; 2],
        };
        self.impulse = Some(now);
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plate_coefficient_follows_the_dnv_table_and_its_limits() {
        assert!((rectangular_plate_coefficient(1.0) - 0.579).abs() < 1e-12);
        assert!((rectangular_plate_coefficient(2.0) - 0.757).abs() < 1e-12);
        // The web: 80 mm × 50 mm.
        assert!((rectangular_plate_coefficient(1.6) - 0.7053).abs() < 1e-3);
        assert_eq!(rectangular_plate_coefficient(1.6), rectangular_plate_coefficient(1.0 / 1.6));
        // A long plate tends to strip theory; the curve rises monotonically.
        assert!((rectangular_plate_coefficient(1e6) - 1.0).abs() < 1e-4);
        let mut last = 0.0;
        for i in 0..200 {
            let c = rectangular_plate_coefficient(1.0 + 0.1 * i as f64);
            assert!(c > last && c < 1.0);
            last = c;
        }
    }

    #[test]
    fn validate_and_toml() {
        AddedMassParams::default().validate().unwrap();
        let p = AddedMassParams { coefficient: -1.0, ..AddedMassParams::default() };
        assert_eq!(p.validate(), Err(AddedMassError::InvalidCoefficient(-1.0)));
        let text = toml::to_string(&AddedMassParams::default()).unwrap();
        assert_eq!(toml::from_str::<AddedMassParams>(&text).unwrap(), AddedMassParams::default());
        assert!(toml::from_str::<AddedMassParams>(&format!("{text}mass = 1.0\n")).is_err());
    }

    #[test]
    fn first_call_after_reset_is_zero_and_disabled_clears_history() {
        let p = AddedMassParams::default();
        let mut am = AddedMass::new();
        assert_eq!(am.force(&p, 1.0, [0.0, 2.0], [0.0, 1.0], 1e-3), [0.0, 0.0]);
        assert_eq!(am.impulse(), Some([0.0, 2.0]));
        am.reset();
        assert_eq!(am.impulse(), None);
        let off = AddedMassParams { enabled: false, ..p };
        am.force(&p, 1.0, [0.0, 2.0], [0.0, 1.0], 1e-3);
        assert_eq!(am.force(&off, 1.0, [0.0, 3.0], [0.0, 1.0], 1e-3), [0.0, 0.0]);
        assert_eq!(am.impulse(), None);
    }
}
