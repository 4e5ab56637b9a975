//! The tank's walls, floor and free surface as inelastic, frictionless contacts for the body.
//!
//! Tank frame: x from the start wall (0) to the far wall (length), y from −width/2 to +width/2,
//! z from the floor (−depth) up to the free surface (0). The body is its envelope box, turned
//! by its attitude: along tank axis j the box reaches `e_j = Σ_k |R_jk| h_k` from the CB (h the
//! half-extents), so the test covers all eight corners at once. After each physics step, a
//! body that has gone past a boundary is moved back onto it and the tank-frame velocity of its
//! CB into that boundary is zeroed (an inelastic impact, no friction, no rebound); the angular
//! velocity is kept. At the free surface the body loses the buoyancy of the part of its box
//! above z = 0 ([`super::body::RigidBody::restoring_at`]), which brings a neutrally buoyant
//! body back down, so the surface is no longer a lid: it only stops the box leaving the water
//! entirely (its lowest point is kept at or below z = 0), a last resort that a neutral body does
//! not reach. With `free_surface.enabled = false` the surface is a lid again (whole buoyancy). The limbs are not checked: they
//! reach 0.22 m from their hips and would touch a wall only when the body does nearly so.
//! Wall hydrodynamics (blockage, ground effect) are not modelled.

use super::body::BodyState;
use super::math::{quat_rotation, Mat3, Quat};
use super::params::QuadrupedParams;

/// The tank's bounds and the body's half-extents.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tank {
    lower: [f64; 3],
    upper: [f64; 3],
    half: [f64; 3],
    /// True when the box may breach the surface (only its lowest point is kept below z = 0).
    breach: bool,
}

impl Tank {
    /// The tank and body of `p`.
    pub fn new(p: &QuadrupedParams) -> Self {
        let t = &p.tank;
        Tank {
            lower: [0.0, -0.5 * t.width, -t.depth],
            upper: [t.length, 0.5 * t.width, 0.0],
            half: p.body.half_extents(),
            breach: p.free_surface.enabled,
        }
    }

    /// How far the box turned by the attitude `q` reaches from the CB along each tank axis (m).
    #[inline]
    pub fn reach(&self, q: &Quat) -> [f64; 3] {
        self.reach_rotated(&quat_rotation(q))
    }

    /// How far above the CB the box must stay below the upper bound of axis `j`: its reach, or
    /// at the breachable surface minus its reach (only the lowest point must stay in the water).
    #[inline]
    fn top(&self, j: usize, e: f64) -> f64 {
        if j == 2 && self.breach {
            -e
        } else {
            e
        }
    }

    #[inline]
    fn reach_rotated(&self, r: &Mat3) -> [f64; 3] {
        let mut e = [0.0; 3];
        for (j, row) in r.iter().enumerate() {
            e[j] = row.iter().zip(&self.half).map(|(a, h)| a.abs() * h).sum();
        }
        e
    }

    /// Height of the box's highest point above the water line z = 0 (m; negative while the whole
    /// box is under water).
    #[inline]
    pub fn top_height(&self, s: &BodyState) -> f64 {
        s.position[2] + self.reach(&s.attitude)[2]
    }

    /// True when the box's top is at or above the water line: the hull breaches the surface, or
    /// presses against it where the surface is a lid (which holds the top at exactly z = 0).
    #[inline]
    pub fn at_surface(&self, s: &BodyState) -> bool {
        self.top_height(s) >= 0.0
    }

    /// True when the body's box lies inside the tank (within `tol`, m).
    pub fn contains(&self, s: &BodyState, tol: f64) -> bool {
        let (x, e) = (s.position, self.reach(&s.attitude));
        (0..3).all(|j| x[j] - e[j] >= self.lower[j] - tol && x[j] + self.top(j, e[j]) <= self.upper[j] + tol)
    }

    /// Keeps the body inside the tank; returns true when it touched a boundary.
    #[inline]
    pub fn constrain(&self, s: &mut BodyState) -> bool {
        let r = s.rotation();
        let e = self.reach_rotated(&r);
        // Tank-frame velocity of the CB.
        let mut v = [0.0; 3];
        for (j, row) in r.iter().enumerate() {
            v[j] = row[0] * s.nu[0] + row[1] * s.nu[1] + row[2] * s.nu[2];
        }
        let mut contact = false;
        for j in 0..3 {
            let (lo, hi) = (self.lower[j] + e[j], self.upper[j] - self.top(j, e[j]));
            if s.position[j] < lo {
                s.position[j] = lo;
                v[j] = v[j].max(0.0);
                contact = true;
            } else if s.position[j] > hi {
                s.position[j] = hi;
                v[j] = v[j].min(0.0);
                contact = true;
            }
        }
        if contact {
            // Back to the body frame: ν₁ = Rᵀ v.
            for (i, n) in s.nu.iter_mut().take(3).enumerate() {
                *n = r[0][i] * v[0] + r[1][i] * v[1] + r[2][i] * v[2];
            }
        }
        contact
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn a_body_driven_into_the_far_wall_stops_on_it() {
        let p = QuadrupedParams::default();
        let tank = Tank::new(&p);
        let mut s = BodyState::from_eta(&[3.9, 0.0, -0.5, 0.0, 0.0, 0.3], &[0.2, 0.05, 0.0, 0.0, 0.0, 0.1]);
        assert!(!tank.contains(&s, 0.0));
        assert!(tank.constrain(&mut s));
        assert!(tank.contains(&s, 1e-12));
        // The box touches the wall, and the CB no longer moves into it.
        let e = tank.reach(&s.attitude);
        assert_relative_eq!(s.position[0] + e[0], p.tank.length, epsilon = 1e-12);
        let r = s.rotation();
        let vx = r[0][0] * s.nu[0] + r[0][1] * s.nu[1] + r[0][2] * s.nu[2];
        assert!(vx.abs() < 1e-15, "vx = {vx}");
        assert_eq!(s.nu[5], 0.1);
        // A body well inside is left alone.
        let mut inside = BodyState::from_eta(&[2.0, 0.0, -0.5, 0.0, 0.0, 0.0], &[0.1; 6]);
        let before = inside;
        assert!(!tank.constrain(&mut inside));
        assert_eq!(inside, before);
    }

    /// The default box (0.48 × 0.25 × 0.088 m): level, its top is half the height above the CB;
    /// pitched by θ it reaches `h_x sin θ + h_z cos θ` = 0.24·0.29552 + 0.044·0.95534 = 0.11296 m
    /// at θ = 0.3, so a CB 0.1 m deep breaches nose up but not level.
    #[test]
    fn the_top_of_the_box_by_hand() {
        let mut p = QuadrupedParams::default();
        let tank = Tank::new(&p);
        let level = BodyState::from_eta(&[2.0, 0.0, -0.1, 0.0, 0.0, 0.0], &[0.0; 6]);
        assert_relative_eq!(tank.top_height(&level), -0.056, epsilon = 1e-12);
        assert!(!tank.at_surface(&level));
        let pitched = BodyState::from_eta(&[2.0, 0.0, -0.1, 0.0, 0.3, 0.0], &[0.0; 6]);
        assert_relative_eq!(tank.top_height(&pitched), 0.012_960, epsilon = 1e-5);
        assert!(tank.at_surface(&pitched));
        // Pitched the other way (nose down, tail up) the box reaches as high.
        let down = BodyState::from_eta(&[2.0, 0.0, -0.1, 0.0, -0.3, 0.0], &[0.0; 6]);
        assert_relative_eq!(tank.top_height(&down), tank.top_height(&pitched), epsilon = 1e-12);
        // Under a lid, a body pushed up is held with its top exactly at the surface: in contact.
        p.free_surface.enabled = false;
        let lid = Tank::new(&p);
        let mut pushed = BodyState::from_eta(&[2.0, 0.0, 0.0, 0.0, 0.0, 0.0], &[0.0, 0.0, 0.1, 0.0, 0.0, 0.0]);
        assert!(lid.constrain(&mut pushed));
        assert_eq!(lid.top_height(&pushed), 0.0);
        assert!(lid.at_surface(&pushed));
    }

    /// With the free-surface model the box may breach: half out is left alone, wholly out is put
    /// back with its lowest point at the surface. Without it the surface is a lid.
    #[test]
    fn the_surface_is_a_lid_only_without_the_free_surface_model() {
        let mut p = QuadrupedParams::default();
        let half_out = BodyState::from_eta(&[2.0, 0.0, 0.0, 0.0, 0.0, 0.0], &[0.0, 0.0, 0.1, 0.0, 0.0, 0.0]);
        let mut s = half_out;
        assert!(!Tank::new(&p).constrain(&mut s));
        assert_eq!(s, half_out);
        let mut out = BodyState::from_eta(&[2.0, 0.0, 0.1, 0.0, 0.0, 0.0], &[0.0, 0.0, 0.1, 0.0, 0.0, 0.0]);
        assert!(Tank::new(&p).constrain(&mut out));
        assert_relative_eq!(out.position[2], 0.5 * p.body.height, epsilon = 1e-15);
        assert!(out.nu[2] <= 0.0);
        p.free_surface.enabled = false;
        let mut lid = half_out;
        assert!(Tank::new(&p).constrain(&mut lid));
        assert_relative_eq!(lid.position[2], -0.5 * p.body.height, epsilon = 1e-15);
    }
}
