//! The robot's body as a 6-DoF rigid body in Fossen's marine-vehicle form
//! (T. I. Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2011, ch. 2–8):
//!
//! ```text
//! ẋ = R(q) ν₁,   q̇ = ½ q ⊗ (0, ν₂)
//! M ν̇ + C(ν) ν + D(ν) ν + g(q) = τ,      M = M_RB + M_A,   C = C_RB + C_A
//! ```
//!
//! **Frames.** The body frame has its origin at the centre of buoyancy (CB), x forward, y left,
//! z up (right-handed; the limbs' x-z plane with moments about +y). The tank frame has z up too.
//! The state is the CB position x in the tank frame, the attitude as a unit quaternion q
//! (body → tank, Fossen 2.2.2) and ν = (u, v, w, p, q, r), the CB velocity and angular velocity
//! in the body frame ([`BodyState`]). η = (x, y, z, φ, θ, ψ) with ZYX Euler angles (roll φ about
//! x, pitch θ about y, yaw ψ about z; with z up a positive pitch puts the nose down) is only
//! what the body reports and accepts ([`BodyState::eta`], [`BodyState::from_eta`]): Fossen's
//! Euler kinematics `η̇ = J(η) ν` (2.40, [`euler_kinematics`]) is singular at θ = ±π/2, and
//! strong gaits pitch the robot to 87°, so attitude is integrated as a quaternion, which has no
//! singularity. Everything that needs the attitude (restoring forces, the tank's walls) uses
//! R(q) directly. Angles are extracted by the standard ZYX formulas ([`euler_from_quat`]), θ in
//! [−π/2, π/2]: a body pitched past 90° reads as θ = ±(π − pitch) with roll and yaw turned by π.
//!
//! **Terms.**
//! - `M_RB = [[m I, −m S(r_g)], [m S(r_g), I_o]]`, `I_o = I_g − m S(r_g)²`, with r_g the CG
//!   relative to the CB and I_g the inertia about the CG (Fossen 3.44). The limbs' own mass and
//!   inertia are part of m and I_g: the limbs are light next to the body and their inertia
//!   reactions on it are not modelled.
//! - `M_A`: diagonal (the envelope is symmetric about the CB), see [`super::estimates`].
//! - `C(ν)` from M by Fossen's Theorem 3.2, for any symmetric M:
//!   `C(ν) = [[0, −S(M₁₁ν₁ + M₁₂ν₂)], [−S(M₁₁ν₁ + M₁₂ν₂), −S(M₂₁ν₁ + M₂₂ν₂)]]`; it is linear in M,
//!   so one formula gives C_RB + C_A. It is skew-symmetric, so νᵀCν = 0: Coriolis and centripetal
//!   forces do no work, and without damping, restoring or thrust the kinetic energy ½νᵀMν is
//!   conserved (a test integrates a tumbling body and checks it).
//! - `D(ν) = diag(d_l) + diag(d_q ∘ |ν|)`: linear plus quadratic (½ρC_dA) damping.
//! - `g(q) = −[f_g + f_b; r_g × f_g]` with weight W = mg at the CG and buoyancy B = ρg∇ at the CB,
//!   `f_g = −W R(q)ᵀ e_z`, `f_b = B R(q)ᵀ e_z` (Fossen's g(η) written with R(q)). With the CG
//!   below the CB a tilt meets a righting moment W·|z_g|·sin(angle).
//!
//! - **Hull corrections** (each with a switch in `params/quadruped.toml`), forces on the body
//!   added to τ, see [`RigidBody::munk_correction`], [`RigidBody::lift_damping`],
//!   [`RigidBody::tether_force`]:
//!   - *viscous Munk moment*: the ideal C_A puts `−ν₁ × (M_A₁₁ν₁)` into the moment rows, in
//!     pitch `(Z_ẇ − X_u̇)·u·w` (destabilising: with ΔA = A_heave − A_surge it beats the righting
//!     W·BG·sin ε above `U_c = √(W·BG/(κ·ΔA))`). Flow separation over the aft body removes part
//!     of it: a share (1 − κ) of that coupling is given back in the pitch and yaw rows only.
//!     κ = 1 (or the switch off) leaves C exactly as before. With κ < 1 the moment does work,
//!     so ½νᵀMν is no longer conserved (the energy test runs with κ = 1).
//!   - *forward-speed lift damping*: `Z = −k_w|u|w`, `M = −k_q|u|q`, `Y = −k_v|u|v`,
//!     `N = −k_r|u|r` from strip theory on the plan form and the side
//!     ([`super::estimates::planform_lift_damping`]).
//!   - *stern tether*: drag of a cable attached at (−L/2, 0, 0), trailing along the tank's −x,
//!     normal `½ρC_dn d ℓ |v_n|v_n` and tangential `½ρC_dt π d ℓ |v_t|v_t` on the attachment
//!     point's velocity, with its moment about the CB.
//! - **Breaching**: with the free-surface model on, a body whose envelope reaches above z = 0
//!   gets the buoyancy `B·f` of the submerged fraction f of its envelope at that part's centroid
//!   ([`RigidBody::submerged`], [`RigidBody::restoring_at`]); the displaced volume is taken as
//!   spread evenly over the envelope. A fully submerged body takes the unchanged path.
//!
//! Integration is classical RK4 on (x, q, ν) with τ held over the step (the limbs' loads change
//! at the physics rate), then q is renormalised; the stages' quaternions are not unit, and R(q)
//! is evaluated as R(q/|q|). M is inverted once.

use super::current::TankCurrent;
use super::math::{
    cross, euler_from_quat, euler_rotation, invert, mat_vec, normalise, quat_from_euler, quat_rate, quat_rotation,
    rotate, rotate_back, skew, Mat3, Mat6, Quat, Vec3, Vec6, IDENTITY,
};
use super::params::QuadrupedParams;
use crate::params::Water;

/// The kinematics the body integrates: the tank-frame velocity of the CB, R(q) ν₁, and q̇.
#[inline]
pub fn kinematics(q: &Quat, nu: &Vec6) -> (Vec3, Quat) {
    let r = quat_rotation(q);
    let mut v = [0.0; 3];
    for (vi, row) in v.iter_mut().zip(&r) {
        *vi = row[0] * nu[0] + row[1] * nu[1] + row[2] * nu[2];
    }
    (v, quat_rate(q, [nu[3], nu[4], nu[5]]))
}

/// Fossen's η̇ = J(η) ν in ZYX Euler angles (2.40): tank-frame velocity of the CB and Euler-angle
/// rates. Singular at θ = ±π/2; the integrator does not use it, the tests compare with it.
#[inline]
pub fn euler_kinematics(eta: &Vec6, nu: &Vec6) -> Vec6 {
    let r = euler_rotation(eta);
    let (sf, cf) = eta[3].sin_cos();
    let (st, ct) = eta[4].sin_cos();
    let (p, q, rr) = (nu[3], nu[4], nu[5]);
    let mut out = [0.0; 6];
    for i in 0..3 {
        out[i] = r[i][0] * nu[0] + r[i][1] * nu[1] + r[i][2] * nu[2];
    }
    out[3] = p + (sf * q + cf * rr) * st / ct;
    out[4] = cf * q - sf * rr;
    out[5] = (sf * q + cf * rr) / ct;
    out
}

/// Position, attitude and velocity of the body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// CB position in the tank frame (m).
    pub position: Vec3,
    /// Attitude, body → tank, a unit quaternion.
    pub attitude: Quat,
    /// ν = (u, v, w, p, q, r): body frame (m/s, rad/s).
    pub nu: Vec6,
}

impl Default for BodyState {
    /// At the tank origin, level, heading +x, at rest.
    fn default() -> Self {
        BodyState { position: [0.0; 3], attitude: IDENTITY, nu: [0.0; 6] }
    }
}

impl BodyState {
    /// The state of η = (x, y, z, φ, θ, ψ) (ZYX Euler angles) and ν.
    pub fn from_eta(eta: &Vec6, nu: &Vec6) -> Self {
        BodyState { position: [eta[0], eta[1], eta[2]], attitude: quat_from_euler([eta[3], eta[4], eta[5]]), nu: *nu }
    }

    /// η = (x, y, z, φ, θ, ψ), the attitude as ZYX Euler angles ([`euler_from_quat`]).
    pub fn eta(&self) -> Vec6 {
        let [x, y, z] = self.position;
        let [f, t, p] = euler_from_quat(&self.attitude);
        [x, y, z, f, t, p]
    }

    /// R(q), body → tank.
    #[inline]
    pub fn rotation(&self) -> Mat3 {
        quat_rotation(&self.attitude)
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.position.iter().chain(&self.attitude).chain(&self.nu).all(|v| v.is_finite())
    }
}

/// The body's matrices and coefficients (constant over a trial).
#[derive(Debug, Clone, PartialEq)]
pub struct RigidBody {
    m_rb: Mat6,
    m_a: Mat6,
    m: Mat6,
    m_inv: Mat6,
    linear: Vec6,
    quadratic: Vec6,
    weight: f64,
    buoyancy: f64,
    /// ρ∇, the mass of the displaced water (kg).
    fluid_mass: f64,
    r_g: Vec3,
    /// 1 − κ when the Munk reduction is on, else 0 (then the ideal C_A is used untouched).
    munk_loss: f64,
    /// `[heave, pitch, sway, yaw]` lift-damping coefficients, when on.
    lift: Option<[f64; 4]>,
    /// Stern tether, when on.
    tether: Option<TetherDrag>,
    /// Partial-submersion buoyancy, when on.
    surface: Option<Surface>,
}

/// The stern tether's drag constants.
#[derive(Debug, Clone, Copy, PartialEq)]
struct TetherDrag {
    /// Attachment point relative to the CB, body frame (m).
    at: Vec3,
    /// ½ρ·C_dn·d·ℓ (kg/m).
    normal: f64,
    /// ½ρ·C_dt·π·d·ℓ (kg/m).
    tangential: f64,
}

/// How the envelope is cut by the free surface.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Surface {
    half: Vec3,
    columns: [usize; 2],
}

/// The part of the envelope below the free surface z = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Submerged {
    /// Submerged volume over envelope volume, in [0, 1].
    pub fraction: f64,
    /// Centroid of the submerged part relative to the CB, body frame (m); zero when nothing is
    /// submerged.
    pub centroid: Vec3,
}

impl RigidBody {
    /// The body of `p` in water `water` (density for buoyancy, gravity for weight).
    pub fn new(p: &QuadrupedParams, water: &Water) -> Self {
        let b = &p.body;
        let m = b.mass;
        let r_g = b.centre_of_gravity;
        let s = skew(r_g);
        let mut m_rb = [[0.0; 6]; 6];
        for i in 0..3 {
            m_rb[i][i] = m;
            m_rb[3 + i][3 + i] = b.inertia[i];
            for j in 0..3 {
                m_rb[i][3 + j] = -m * s[i][j];
                m_rb[3 + i][j] = m * s[i][j];
                // I_o = I_g − m S(r_g)²
                let s2: f64 = (0..3).map(|k| s[i][k] * s[k][j]).sum();
                m_rb[3 + i][3 + j] -= m * s2;
            }
        }
        let mut m_a = [[0.0; 6]; 6];
        for (i, v) in p.added_mass.to_array().into_iter().enumerate() {
            m_a[i][i] = v;
        }
        let mut total = m_rb;
        for i in 0..6 {
            for j in 0..6 {
                total[i][j] += m_a[i][j];
            }
        }
        let m_inv = invert(&total).expect("validated mass and inertia make M positive definite");
        RigidBody {
            m_rb,
            m_a,
            m: total,
            m_inv,
            linear: p.damping.linear.to_array(),
            quadratic: p.damping.quadratic.to_array(),
            weight: m * water.gravity,
            buoyancy: water.density * water.gravity * b.displaced_volume,
            fluid_mass: water.density * b.displaced_volume,
            r_g,
            munk_loss: if p.munk_moment.enabled { 1.0 - p.munk_moment.factor } else { 0.0 },
            lift: p.lift_damping.enabled.then(|| {
                let l = &p.lift_damping;
                [l.heave, l.pitch, l.sway, l.yaw]
            }),
            tether: p.tether.enabled.then(|| {
                let t = &p.tether;
                let q = 0.5 * water.density * t.diameter * t.length;
                TetherDrag {
                    at: [-0.5 * b.length, 0.0, 0.0],
                    normal: q * t.normal_drag,
                    tangential: q * t.tangential_drag * std::f64::consts::PI,
                }
            }),
            surface: p
                .free_surface
                .enabled
                .then(|| Surface { half: b.half_extents(), columns: p.free_surface.columns.map(|n| n as usize) }),
        }
    }

    /// The rigid-body mass matrix M_RB about the CB.
    pub fn rigid_body_mass(&self) -> &Mat6 {
        &self.m_rb
    }

    /// The added-mass matrix M_A.
    pub fn added_mass(&self) -> &Mat6 {
        &self.m_a
    }

    /// M = M_RB + M_A.
    pub fn mass_matrix(&self) -> &Mat6 {
        &self.m
    }

    /// Kinetic energy ½νᵀMν of body and entrained water (J).
    pub fn kinetic_energy(&self, nu: &Vec6) -> f64 {
        0.5 * nu.iter().zip(mat_vec(&self.m, nu)).map(|(a, b)| a * b).sum::<f64>()
    }

    /// The two block products `a = M₁₁ν₁ + M₁₂ν₂`, `b = M₂₁ν₁ + M₂₂ν₂` of Fossen's C(ν).
    #[inline]
    fn momenta(&self, nu: &Vec6) -> (Vec3, Vec3) {
        let mnu = mat_vec(&self.m, nu);
        ([mnu[0], mnu[1], mnu[2]], [mnu[3], mnu[4], mnu[5]])
    }

    /// The Coriolis–centripetal matrix C(ν) = C_RB(ν) + C_A(ν).
    pub fn coriolis(&self, nu: &Vec6) -> Mat6 {
        let (a, b) = self.momenta(nu);
        let (sa, sb) = (skew(a), skew(b));
        let mut c = [[0.0; 6]; 6];
        for i in 0..3 {
            for j in 0..3 {
                c[i][3 + j] = -sa[i][j];
                c[3 + i][j] = -sa[i][j];
                c[3 + i][3 + j] = -sb[i][j];
            }
        }
        c
    }

    /// C(ν)ν without forming the matrix: `[ν₂ × a; ν₁ × a + ν₂ × b]`.
    #[inline]
    pub fn coriolis_force(&self, nu: &Vec6) -> Vec6 {
        let (a, b) = self.momenta(nu);
        let v = [nu[0], nu[1], nu[2]];
        let w = [nu[3], nu[4], nu[5]];
        let f = cross(w, a);
        let (m1, m2) = (cross(v, a), cross(w, b));
        [f[0], f[1], f[2], m1[0] + m2[0], m1[1] + m2[1], m1[2] + m2[2]]
    }

    /// The diagonal of D(ν): `d_l + d_q |ν|`.
    #[inline]
    pub fn damping(&self, nu: &Vec6) -> Vec6 {
        let mut d = [0.0; 6];
        for i in 0..6 {
            d[i] = self.linear[i] + self.quadratic[i] * nu[i].abs();
        }
        d
    }

    /// The restoring forces g at attitude `q` (the left-hand-side term; −g acts on the body).
    #[inline]
    pub fn restoring(&self, q: &Quat) -> Vec6 {
        self.restoring_rotated(&quat_rotation(q))
    }

    /// [`Self::restoring`] of the body fully submerged, from R(q).
    #[inline]
    fn restoring_rotated(&self, r: &Mat3) -> Vec6 {
        // Rᵀ e_z, the tank's up direction in body coordinates: the last row of R(q).
        let k = r[2];
        let net = self.weight - self.buoyancy;
        let m = cross(self.r_g, k);
        [net * k[0], net * k[1], net * k[2], self.weight * m[0], self.weight * m[1], self.weight * m[2]]
    }

    /// The restoring forces g with the CB at tank height `z` (m) and attitude `q`: with the
    /// free-surface model on, the buoyancy is `B·fraction` at the submerged part's centroid r_b,
    /// `g = [(W − B f) k; W r_g × k − B f r_b × k]`; a fully submerged body (or the model off)
    /// gets exactly [`Self::restoring`].
    pub fn restoring_at(&self, z: f64, q: &Quat) -> Vec6 {
        self.restoring_at_rotated(z, &quat_rotation(q))
    }

    #[inline]
    fn restoring_at_rotated(&self, z: f64, r: &Mat3) -> Vec6 {
        let Some(surface) = self.surface else { return self.restoring_rotated(r) };
        let k = r[2];
        let h = surface.half;
        // The envelope's highest point; below the surface, the unchanged whole-buoyancy path.
        if z + k[0].abs() * h[0] + k[1].abs() * h[1] + k[2].abs() * h[2] <= 0.0 {
            return self.restoring_rotated(r);
        }
        let sub = self.submerged_rotated(z, r);
        let (b, m_g, m_b) = (self.buoyancy * sub.fraction, cross(self.r_g, k), cross(sub.centroid, k));
        let net = self.weight - b;
        let w = self.weight;
        [net * k[0], net * k[1], net * k[2], w * m_g[0] - b * m_b[0], w * m_g[1] - b * m_b[1], w * m_g[2] - b * m_b[2]]
    }

    /// The part of the envelope below z = 0 with the CB at tank height `z` (m) and attitude `q`
    /// (the displaced volume is taken as spread evenly over the envelope). Without the
    /// free-surface model the body is always whole: fraction 1 at the CB.
    pub fn submerged(&self, z: f64, q: &Quat) -> Submerged {
        if self.surface.is_none() {
            return Submerged { fraction: 1.0, centroid: [0.0; 3] };
        }
        self.submerged_rotated(z, &quat_rotation(q))
    }

    /// Sums columns along the body's z over an nx × ny grid of the body's x-y section; the plane
    /// cuts each column (a segment) exactly, so a level body is exact for any grid.
    fn submerged_rotated(&self, z: f64, r: &Mat3) -> Submerged {
        let Some(Surface { half: h, columns: [nx, ny] }) = self.surface else {
            return Submerged { fraction: 1.0, centroid: [0.0; 3] };
        };
        let k = r[2];
        // The envelope's vertical half-extent in the tank: wholly under or wholly out is exact.
        let e = k[0].abs() * h[0] + k[1].abs() * h[1] + k[2].abs() * h[2];
        if z + e <= 0.0 {
            return Submerged { fraction: 1.0, centroid: [0.0; 3] };
        }
        if z - e >= 0.0 {
            return Submerged { fraction: 0.0, centroid: [0.0; 3] };
        }
        let (dx, dy) = (2.0 * h[0] / nx as f64, 2.0 * h[1] / ny as f64);
        let (mut len_sum, mut mx, mut my, mut mz) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..nx {
            let x = -h[0] + (i as f64 + 0.5) * dx;
            for j in 0..ny {
                let y = -h[1] + (j as f64 + 0.5) * dy;
                // Tank height along the column: a + k_z s for body z = s ∈ [−h_z, h_z].
                let a = z + k[0] * x + k[1] * y;
                let (lo, hi) = if k[2] > 1e-12 {
                    (-h[2], h[2].min(-a / k[2]))
                } else if k[2] < -1e-12 {
                    ((-h[2]).max(-a / k[2]), h[2])
                } else if a <= 0.0 {
                    (-h[2], h[2])
                } else {
                    (0.0, 0.0)
                };
                let len = (hi - lo).max(0.0);
                if len > 0.0 {
                    len_sum += len;
                    mx += len * x;
                    my += len * y;
                    mz += len * 0.5 * (lo + hi);
                }
            }
        }
        if len_sum == 0.0 {
            return Submerged { fraction: 0.0, centroid: [0.0; 3] };
        }
        // Rounding can put a nearly whole body a hair over 1.
        let fraction = (len_sum / (2.0 * h[2] * (nx * ny) as f64)).min(1.0);
        Submerged { fraction, centroid: [mx / len_sum, my / len_sum, mz / len_sum] }
    }

    /// The viscous correction of the Munk moment, a generalised force on the body:
    /// `+(1 − κ)·(ν₁ × M_A₁₁ν₁)` in pitch and yaw, which removes that share of the ideal C_A
    /// coupling (C(ν)ν sits on the left-hand side). Zero with κ = 1 or the switch off.
    pub fn munk_correction(&self, nu: &Vec6) -> Vec6 {
        let (u, v, w) = (nu[0], nu[1], nu[2]);
        let (ax, ay, az) = (self.m_a[0][0], self.m_a[1][1], self.m_a[2][2]);
        let l = self.munk_loss;
        // The y and z components of ν₁ × (A ν₁), as in `coriolis_force`.
        [0.0, 0.0, 0.0, 0.0, l * (w * (ax * u) - u * (az * w)), l * (u * (ay * v) - v * (ax * u))]
    }

    /// The forward-speed lift damping on the body: `Z = −k_w|u|w`, `M = −k_q|u|q`,
    /// `Y = −k_v|u|v`, `N = −k_r|u|r` ([`super::estimates::planform_lift_damping`]); zero when off.
    pub fn lift_damping(&self, nu: &Vec6) -> Vec6 {
        let Some([kw, kq, kv, kr]) = self.lift else { return [0.0; 6] };
        let s = nu[0].abs();
        [0.0, -kv * s * nu[1], -kw * s * nu[2], 0.0, -kq * s * nu[4], -kr * s * nu[5]]
    }

    /// The stern tether's drag on the body at attitude `q`, as a generalised force about the CB:
    /// with v the attachment point's velocity ν₁ + ω × r_t and t the trailing direction (the
    /// tank's −x in body coordinates), `F = −½ρC_dn d ℓ |v_n| v_n − ½ρC_dt π d ℓ |v_t| v_t`,
    /// v_t = (v·t) t, v_n = v − v_t, moment r_t × F; zero when off.
    pub fn tether_force(&self, q: &Quat, nu: &Vec6) -> Vec6 {
        self.tether_rotated(&quat_rotation(q), nu)
    }

    #[inline]
    fn tether_rotated(&self, r: &Mat3, nu: &Vec6) -> Vec6 {
        let Some(t) = self.tether else { return [0.0; 6] };
        let om = cross([nu[3], nu[4], nu[5]], t.at);
        let v = [nu[0] + om[0], nu[1] + om[1], nu[2] + om[2]];
        // Rᵀ(−e_x): minus the first row of R.
        let dir = [-r[0][0], -r[0][1], -r[0][2]];
        let vt = v[0] * dir[0] + v[1] * dir[1] + v[2] * dir[2];
        let vn = [v[0] - vt * dir[0], v[1] - vt * dir[1], v[2] - vt * dir[2]];
        let n = (vn[0] * vn[0] + vn[1] * vn[1] + vn[2] * vn[2]).sqrt();
        let f = [0, 1, 2].map(|i| -t.normal * n * vn[i] - t.tangential * vt.abs() * vt * dir[i]);
        let m = cross(t.at, f);
        [f[0], f[1], f[2], m[0], m[1], m[2]]
    }

    /// True when any hull correction (Munk reduction, lift damping, tether) is on.
    #[inline]
    fn hull_active(&self) -> bool {
        self.munk_loss != 0.0 || self.lift.is_some() || self.tether.is_some()
    }

    /// The generalised force on the body apart from τ, with the CB at `position` (tank frame),
    /// attitude `q` and velocity `nu`: `−C(ν)ν − D(ν)ν − g + τ_hull`, τ_hull the Munk correction,
    /// lift damping and tether; M ν̇ = τ + this.
    pub fn generalised_force(&self, position: &Vec3, q: &Quat, nu: &Vec6) -> Vec6 {
        self.rhs(position, q, nu, &[0.0; 6])
    }

    /// ν̇ = M⁻¹(τ − C(ν)ν − D(ν)ν − g + τ_hull) with the CB at `position` (tank frame; only its
    /// height matters, and only while the envelope breaches the surface), attitude `q`.
    #[inline]
    pub fn acceleration(&self, position: &Vec3, q: &Quat, nu: &Vec6, tau: &Vec6) -> Vec6 {
        mat_vec(&self.m_inv, &self.rhs(position, q, nu, tau))
    }

    /// τ − C(ν)ν − D(ν)ν − g + τ_hull, summed in the order the body always used (bit-identical
    /// results with the hull corrections off).
    #[inline]
    fn rhs(&self, position: &Vec3, q: &Quat, nu: &Vec6, tau: &Vec6) -> Vec6 {
        self.rhs_rotated(position, &quat_rotation(q), nu, tau)
    }

    /// [`Self::rhs`] from R(q), for callers that have it already.
    #[inline]
    fn rhs_rotated(&self, position: &Vec3, r: &Mat3, nu: &Vec6, tau: &Vec6) -> Vec6 {
        let c = self.coriolis_force(nu);
        let d = self.damping(nu);
        let g = self.restoring_at_rotated(position[2], r);
        let mut rhs = [0.0; 6];
        for i in 0..6 {
            rhs[i] = tau[i] - c[i] - d[i] * nu[i] - g[i];
        }
        if self.hull_active() {
            let (mu, l, t) = (self.munk_correction(nu), self.lift_damping(nu), self.tether_rotated(r, nu));
            for i in 0..6 {
                rhs[i] += mu[i] + l[i] + t[i];
            }
        }
        rhs
    }

    /// ν̇ of the body in the tank's moving water `current` (held at its present free stream),
    /// with the CB at `position`, attitude `q`, velocity over ground `nu` and the propulsors'
    /// `tau`. With `v_c = Rᵀ V_c(x)` the water's velocity at the CB in body coordinates and
    /// `ν_r = ν − [v_c; 0]` the velocity relative to it (Fossen 2011 §10.3):
    ///
    /// ```text
    /// M ν̇_r = τ − C(ν_r)ν_r − D(ν_r)ν_r − g + τ_hull(ν_r) + [(ρ∇ − m) a; −m r_g × a]
    /// ν̇ = ν̇_r + [−ω × v_c + a; 0],     a = Rᵀ G(x) R ν₁
    /// ```
    ///
    /// G the current's velocity gradient: `a` is the water's acceleration along the body's path
    /// in body coordinates. Fossen's `M_RB ν̇ + C_RB(ν)ν` equals `M_RB ν̇_r + C_RB(ν_r)ν_r` when
    /// `ν̇_c = [−ω × v_c; 0]` (his Property 10.1, an identity of the Coriolis force vector);
    /// the water's own acceleration `a` adds `−M_RB [a; 0]`, and the pressure gradient that
    /// accelerates the water adds the Froude–Krylov force `ρ∇ a` at the CB. In a uniform steady
    /// current the motion relative to the water is therefore exactly the still-water motion, and a
    /// neutrally buoyant body with its CG at the CB is carried along without slip.
    pub fn acceleration_in(&self, position: &Vec3, q: &Quat, nu: &Vec6, tau: &Vec6, current: &TankCurrent) -> Vec6 {
        let r = quat_rotation(q);
        let (water, g) = current.velocity_and_gradient(position);
        let vc = rotate_back(&r, water);
        let nu_r = [nu[0] - vc[0], nu[1] - vc[1], nu[2] - vc[2], nu[3], nu[4], nu[5]];
        let over_ground = rotate(&r, [nu[0], nu[1], nu[2]]);
        // G is a 3 × 3 matrix like R: the water's acceleration along the path is G ẋ.
        let a = rotate_back(&r, rotate(&g, over_ground));
        let mut rhs = self.rhs_rotated(position, &r, &nu_r, tau);
        let m = self.m_rb[0][0];
        let lag = cross(self.r_g, a);
        for i in 0..3 {
            rhs[i] += (self.fluid_mass - m) * a[i];
            rhs[3 + i] -= m * lag[i];
        }
        let mut acc = mat_vec(&self.m_inv, &rhs);
        let turn = cross([nu[3], nu[4], nu[5]], vc);
        for i in 0..3 {
            acc[i] += a[i] - turn[i];
        }
        acc
    }

    /// The body's response to a sudden change `dv` (m/s, tank frame) of the water's velocity
    /// around it: the impulse of the pressure gradient that changed it (Froude–Krylov, `ρ∇ Δv`
    /// at the CB) and of the entrained water (`M_A Δν_c`), `M Δν = [ρ∇ Δv_b; 0] + M_A [Δv_b; 0]`,
    /// `Δv_b = Rᵀ dv`. A neutrally buoyant body with its CG at the CB takes exactly the water's
    /// change, so its velocity relative to the water does not jump.
    pub fn follow_water(&self, s: &mut BodyState, dv: Vec3) {
        let d = rotate_back(&s.rotation(), dv);
        let change = [d[0], d[1], d[2], 0.0, 0.0, 0.0];
        let mut impulse = mat_vec(&self.m_a, &change);
        for i in 0..3 {
            impulse[i] += self.fluid_mass * d[i];
        }
        let dnu = mat_vec(&self.m_inv, &impulse);
        for (n, d) in s.nu.iter_mut().zip(dnu) {
            *n += d;
        }
    }

    /// Advances `s` by `dt` (s) with the generalised force `tau` held: classical RK4 on
    /// (position, quaternion, ν), then the quaternion is renormalised.
    #[inline]
    pub fn step(&self, s: &mut BodyState, tau: &Vec6, dt: f64) {
        rk4(s, dt, |x, q, nu| {
            let (v, qd) = kinematics(q, nu);
            (v, qd, self.acceleration(x, q, nu, tau))
        });
    }

    /// As [`Self::step`] in the moving water `current` ([`Self::acceleration_in`]), the current
    /// held at its present free stream over the step.
    pub fn step_in(&self, s: &mut BodyState, tau: &Vec6, dt: f64, current: &TankCurrent) {
        rk4(s, dt, |x, q, nu| {
            let (v, qd) = kinematics(q, nu);
            (v, qd, self.acceleration_in(x, q, nu, tau, current))
        });
    }
}

/// One classical RK4 step of (position, quaternion, ν) under the rates `f`, then the quaternion
/// renormalised.
#[inline]
fn rk4(s: &mut BodyState, dt: f64, f: impl Fn(&Vec3, &Quat, &Vec6) -> (Vec3, Quat, Vec6)) {
    fn add<const N: usize>(x: &[f64; N], k: &[f64; N], h: f64) -> [f64; N] {
        let mut out = *x;
        for i in 0..N {
            out[i] += h * k[i];
        }
        out
    }
    let h = 0.5 * dt;
    let x = &s.position;
    let (k1x, k1q, k1n) = f(x, &s.attitude, &s.nu);
    let (k2x, k2q, k2n) = f(&add(x, &k1x, h), &add(&s.attitude, &k1q, h), &add(&s.nu, &k1n, h));
    let (k3x, k3q, k3n) = f(&add(x, &k2x, h), &add(&s.attitude, &k2q, h), &add(&s.nu, &k2n, h));
    let (k4x, k4q, k4n) = f(&add(x, &k3x, dt), &add(&s.attitude, &k3q, dt), &add(&s.nu, &k3n, dt));
    let w = dt / 6.0;
    for i in 0..3 {
        s.position[i] += w * (k1x[i] + 2.0 * k2x[i] + 2.0 * k3x[i] + k4x[i]);
    }
    for i in 0..4 {
        s.attitude[i] += w * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i]);
    }
    for i in 0..6 {
        s.nu[i] += w * (k1n[i] + 2.0 * k2n[i] + 2.0 * k3n[i] + k4n[i]);
    }
    s.attitude = normalise(&s.attitude);
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // matrix entries by index read like the algebra they check
mod tests {
    //! The body's matrices have the structure the theory demands (M symmetric positive
    //! definite, C skew-symmetric, D positive definite), and the integrator reproduces what
    //! follows from it: energy conservation, closed-form coast-downs, hydrostatic equilibrium.
    use super::*;
    use crate::quadruped::current::TankCurrentParams;
    use approx::assert_relative_eq;

    fn water() -> Water {
        Water { density: 1000.0, gravity: 9.81 }
    }

    /// The default body with the hull corrections off (ideal-fluid C_A, no lift, no tether, the
    /// surface a lid): the body these tests were written for.
    fn ideal() -> QuadrupedParams {
        let mut p = QuadrupedParams::default();
        p.munk_moment.enabled = false;
        p.lift_damping.enabled = false;
        p.tether.enabled = false;
        p.free_surface.enabled = false;
        p
    }

    /// Cholesky succeeds exactly when a symmetric matrix is positive definite.
    fn is_positive_definite(m: &Mat6) -> bool {
        let mut l = [[0.0; 6]; 6];
        for i in 0..6 {
            for j in 0..=i {
                let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
                if i == j {
                    let d = m[i][i] - s;
                    if d <= 0.0 {
                        return false;
                    }
                    l[i][i] = d.sqrt();
                } else {
                    l[i][j] = (m[i][j] - s) / l[j][j];
                }
            }
        }
        true
    }

    fn assert_symmetric(m: &Mat6) {
        for i in 0..6 {
            for j in 0..6 {
                assert_eq!(m[i][j], m[j][i], "entry ({i}, {j})");
            }
        }
    }

    const SAMPLES: [Vec6; 3] =
        [[0.2, -0.05, 0.03, 0.4, -0.3, 0.8], [-0.1, 0.3, -0.2, -1.0, 0.5, 0.1], [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]];

    #[test]
    fn mass_matrices_are_symmetric_positive_definite() {
        let body = RigidBody::new(&QuadrupedParams::default(), &water());
        for m in [body.rigid_body_mass(), body.added_mass(), body.mass_matrix()] {
            assert_symmetric(m);
            assert!(is_positive_definite(m), "{m:?}");
        }
        // The CG offset couples surge and pitch: M_RB[0][4] = −m S(r_g)[0][1] = m z_g.
        let p = QuadrupedParams::default();
        assert_relative_eq!(body.rigid_body_mass()[0][4], p.body.mass * p.body.centre_of_gravity[2]);
        // M⁻¹ is the inverse.
        let id = {
            let mut out = [[0.0; 6]; 6];
            for i in 0..6 {
                for j in 0..6 {
                    out[i][j] = (0..6).map(|k| body.mass_matrix()[i][k] * body.m_inv[k][j]).sum();
                }
            }
            out
        };
        for (i, row) in id.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                assert!((v - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn coriolis_is_skew_symmetric_and_damping_positive_definite() {
        let body = RigidBody::new(&QuadrupedParams::default(), &water());
        for nu in SAMPLES {
            let c = body.coriolis(&nu);
            for i in 0..6 {
                for j in 0..6 {
                    assert_eq!(c[i][j], -c[j][i], "C({nu:?}) entry ({i}, {j})");
                }
            }
            let direct = mat_vec(&c, &nu);
            for (a, b) in direct.iter().zip(body.coriolis_force(&nu)) {
                assert_relative_eq!(*a, b, epsilon = 1e-14);
            }
            let d = body.damping(&nu);
            let mut dm = [[0.0; 6]; 6];
            for i in 0..6 {
                dm[i][i] = d[i];
            }
            assert!(is_positive_definite(&dm));
        }
    }

    /// With no damping, no restoring and no thrust, ½νᵀMν is an invariant; a tumbling body
    /// integrated for 10 s at the physics rate keeps it to 1e-8. A sign error in C or a
    /// non-skew term would make it drift by orders of magnitude more.
    #[test]
    fn kinetic_energy_of_a_free_tumbling_body_is_conserved() {
        let mut p = ideal();
        p.damping.linear = super::super::params::Dof6::from_array([0.0; 6]);
        p.damping.quadratic = p.damping.linear;
        let body = RigidBody::new(&p, &Water { density: 1000.0, gravity: 0.0 });
        let mut s = BodyState { nu: [0.1, -0.05, 0.02, 0.8, -0.5, 1.2], ..BodyState::default() };
        let e0 = body.kinetic_energy(&s.nu);
        let mut worst: f64 = 0.0;
        for _ in 0..2000 {
            body.step(&mut s, &[0.0; 6], 0.005);
            worst = worst.max((body.kinetic_energy(&s.nu) / e0 - 1.0).abs());
        }
        assert!(worst < 1e-8, "relative energy error {worst:e}");
        // It really tumbled: the angular velocity changed direction.
        assert!((s.nu[3] - 0.8).abs() > 0.05, "{:?}", s.nu);
    }

    fn surge_only(linear: f64, quadratic: f64) -> (RigidBody, f64) {
        let mut p = ideal();
        p.body.centre_of_gravity = [0.0; 3];
        p.damping.linear.surge = linear;
        p.damping.quadratic.surge = quadratic;
        let m_eff = p.body.mass + p.added_mass.surge;
        (RigidBody::new(&p, &water()), m_eff)
    }

    /// A pure surge coast-down obeys m_eff u̇ = −d_l u − d_q u², with the closed forms
    /// u = u₀/(1 + d_q u₀ t/m_eff) (quadratic only) and
    /// u = d_l u₀ e^{−d_l t/m} / (d_l + d_q u₀ (1 − e^{−d_l t/m})) (both).
    #[test]
    fn surge_coast_down_matches_the_closed_forms() {
        let u0 = 0.3;
        for (dl, dq) in [(0.0, 11.0), (2.0, 11.0)] {
            let (body, m) = surge_only(dl, dq);
            let mut s = BodyState::from_eta(&[0.5, 0.0, -0.5, 0.0, 0.0, 0.0], &[u0, 0.0, 0.0, 0.0, 0.0, 0.0]);
            let dt = 0.005;
            for k in 1..=1200 {
                body.step(&mut s, &[0.0; 6], dt);
                let t = k as f64 * dt;
                let want = if dl == 0.0 {
                    u0 / (1.0 + dq * u0 * t / m)
                } else {
                    let e = (-dl * t / m).exp();
                    dl * u0 * e / (dl + dq * u0 * (1.0 - e))
                };
                assert_relative_eq!(s.nu[0], want, max_relative = 1e-6);
            }
            assert!(s.nu[1..].iter().all(|v| v.abs() < 1e-12), "{:?}", s.nu);
        }
    }

    #[test]
    fn neutral_and_level_is_an_equilibrium_and_tilts_are_righted() {
        let body = RigidBody::new(&QuadrupedParams::default(), &water());
        let g = body.restoring(&quat_from_euler([0.0, 0.0, 0.7]));
        assert!(g.iter().all(|v| v.abs() < 1e-12), "{g:?}");
        // A positive roll or pitch is met by a positive g (a negative moment on the body).
        assert!(body.restoring(&quat_from_euler([0.1, 0.0, 0.0]))[3] > 0.0);
        assert!(body.restoring(&quat_from_euler([0.0, 0.1, 0.0]))[4] > 0.0);
    }

    #[test]
    fn kinematics_is_the_rotation_of_the_body_velocity() {
        let eta = [0.0, 0.0, 0.0, 0.1, -0.2, 0.5];
        let q = quat_from_euler([0.1, -0.2, 0.5]);
        let r = quat_rotation(&q);
        // R is orthonormal with determinant +1, and it is Fossen's R(Θ) of the same angles.
        let re = euler_rotation(&eta);
        for i in 0..3 {
            for j in 0..3 {
                let d: f64 = (0..3).map(|k| r[i][k] * r[j][k]).sum();
                assert_relative_eq!(d, if i == j { 1.0 } else { 0.0 }, epsilon = 1e-15);
                assert_relative_eq!(r[i][j], re[i][j], epsilon = 1e-15);
            }
        }
        let c = cross(r[0], r[1]);
        for k in 0..3 {
            assert_relative_eq!(c[k], r[2][k], epsilon = 1e-15);
        }
        // A non-unit quaternion gives the rotation of its direction.
        let scaled = quat_rotation(&[2.0 * q[0], 2.0 * q[1], 2.0 * q[2], 2.0 * q[3]]);
        for i in 0..3 {
            for j in 0..3 {
                assert_relative_eq!(scaled[i][j], r[i][j], epsilon = 1e-15);
            }
        }
        // Pure yaw rate turns only about z; heading +y, a forward speed moves along +y.
        let (_, yaw) = kinematics(&IDENTITY, &[0.0, 0.0, 0.0, 0.0, 0.0, 0.3]);
        assert_eq!(yaw, [0.0, 0.0, 0.0, 0.15]);
        let (fwd, _) =
            kinematics(&quat_from_euler([0.0, 0.0, std::f64::consts::FRAC_PI_2]), &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_relative_eq!(fwd[1], 1.0, epsilon = 1e-15);
        assert!(fwd[0].abs() < 1e-15 && fwd[2] == 0.0, "{fwd:?}");
    }

    /// At a generic attitude the quaternion kinematics give Fossen's J(η)ν: the Euler angles of
    /// q ± h q̇ (central difference, h = 1e-6 s) change at the rates J(η) gives, to 1e-7, and the
    /// CB velocity is R(Θ) ν₁.
    #[test]
    fn quaternion_kinematics_agree_with_euler_kinematics() {
        let nu = [0.2, -0.1, 0.05, 0.7, -1.3, 0.4];
        for angles in [[0.3, -0.7, 1.1], [-1.2, 1.3, -2.5], [2.8, 0.2, 0.1]] {
            let eta = [0.0, 0.0, 0.0, angles[0], angles[1], angles[2]];
            let want = euler_kinematics(&eta, &nu);
            let q = quat_from_euler(angles);
            let (v, qd) = kinematics(&q, &nu);
            for i in 0..3 {
                assert!((v[i] - want[i]).abs() < 1e-15, "{angles:?}: {v:?} vs {want:?}");
            }
            let h = 1e-6;
            let at = |t: f64| euler_from_quat(&normalise(&[0, 1, 2, 3].map(|i| q[i] + t * qd[i])));
            let (plus, minus) = (at(h), at(-h));
            for i in 0..3 {
                let rate = (plus[i] - minus[i]) / (2.0 * h);
                assert!((rate - want[3 + i]).abs() < 1e-7, "{angles:?}: rate {i} {rate} vs J(η)ν {}", want[3 + i]);
            }
        }
    }

    /// A free body spun at 3 rad/s in pitch (no damping, gravity or thrust) tumbles through ±90°
    /// pitch and past it, which J(η) cannot integrate: the state stays finite, |q| = 1 to 1e-12,
    /// ½νᵀMν is kept to 1e-8, and the tank-frame linear and angular impulses of Kirchhoff's
    /// equations, P = R(q) (M ν)₁ and L = R(q) (M ν)₂ + x × P, which only hold when the attitude
    /// and position are integrated consistently with ν, to 1e-7 of their size (RK4's truncation
    /// at ω dt = 0.015 rad leaves about 1e-8; a wrong sign or order in q̇ gives order one). Two starts: a pitch-only
    /// spin (motion in the x-z plane, the nose passes exactly through vertical) and a 3-D tumble.
    #[test]
    fn a_body_tumbling_through_vertical_pitch_stays_well_behaved() {
        let mut p = ideal();
        p.damping.linear = super::super::params::Dof6::from_array([0.0; 6]);
        p.damping.quadratic = p.damping.linear;
        let body = RigidBody::new(&p, &Water { density: 1000.0, gravity: 0.0 });
        let starts = [
            ([1.0, 0.2, -0.5, 0.0, 0.3, 0.5], [0.05, 0.0, -0.02, 0.0, 3.0, 0.0], 0.9999),
            ([1.0, 0.2, -0.5, 0.02, 0.3, -0.2], [0.05, 0.01, -0.02, 0.03, 3.0, -0.05], 0.99),
        ];
        for (eta, nu, vertical) in starts {
            let mut s = BodyState::from_eta(&eta, &nu);
            let impulses = |s: &BodyState| {
                let mnu = mat_vec(body.mass_matrix(), &s.nu);
                let r = s.rotation();
                let big_p = rotate(&r, [mnu[0], mnu[1], mnu[2]]);
                let xp = cross(s.position, big_p);
                let l = rotate(&r, [mnu[3], mnu[4], mnu[5]]);
                (big_p, [l[0] + xp[0], l[1] + xp[1], l[2] + xp[2]])
            };
            let norm = |a: [f64; 3]| a.iter().map(|v| v * v).sum::<f64>().sqrt();
            let e0 = body.kinetic_energy(&s.nu);
            let (p0, l0) = impulses(&s);
            let (mut worst_e, mut worst_p, mut worst_l, mut worst_q): (f64, f64, f64, f64) = (0.0, 0.0, 0.0, 0.0);
            let (mut nose_min, mut nose_max, mut fwd_min, mut fwd_max) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            for _ in 0..2000 {
                body.step(&mut s, &[0.0; 6], 0.005);
                assert!(s.is_finite() && s.eta().iter().all(|v| v.is_finite()), "{s:?}");
                worst_q = worst_q.max((s.attitude.iter().map(|v| v * v).sum::<f64>().sqrt() - 1.0).abs());
                worst_e = worst_e.max((body.kinetic_energy(&s.nu) / e0 - 1.0).abs());
                let (pp, ll) = impulses(&s);
                worst_p = worst_p.max(norm([0, 1, 2].map(|i| pp[i] - p0[i])) / norm(p0));
                worst_l = worst_l.max(norm([0, 1, 2].map(|i| ll[i] - l0[i])) / norm(l0));
                // The nose direction R e_x: its z component is −sin θ; `fwd` its component
                // along the start heading.
                let r = s.rotation();
                let fwd = r[0][0] * eta[5].cos() + r[1][0] * eta[5].sin();
                nose_min = nose_min.min(r[2][0]);
                nose_max = nose_max.max(r[2][0]);
                fwd_min = fwd_min.min(fwd);
                fwd_max = fwd_max.max(fwd);
            }
            assert!(worst_q < 1e-12, "|q| − 1 = {worst_q:e}");
            assert!(worst_e < 1e-8, "relative energy error {worst_e:e}");
            assert!(worst_p < 1e-7 && worst_l < 1e-7, "impulse errors {worst_p:e}, {worst_l:e}");
            // It went nose up and nose down, and over the top (the nose turned back).
            assert!(nose_min < -vertical && nose_max > vertical, "{nose_min}, {nose_max}");
            assert!(fwd_min < -0.9 && fwd_max > 0.9, "{fwd_min}, {fwd_max}");
        }
    }

    fn current_in(p: &QuadrupedParams, c: TankCurrentParams, dt: f64) -> TankCurrent {
        c.validate(&p.tank).unwrap();
        let mut current = TankCurrent::new(&c, &p.tank, dt);
        current.reset(7);
        current
    }

    /// Galilean invariance: in water moving uniformly and steadily with V, a body moving with
    /// ν = ν_still + [RᵀV; 0] moves exactly as in still water, shifted by V·t, with every hull
    /// correction (Munk reduction, lift damping, tether, partial buoyancy) on.
    #[test]
    fn a_uniform_steady_current_only_carries_the_motion_along() {
        let p = QuadrupedParams::default();
        let body = RigidBody::new(&p, &water());
        let (v, dt) = ([0.06, -0.025, 0.0], 1e-3);
        let current = current_in(
            &p,
            TankCurrentParams {
                enabled: true,
                mean: v,
                sigma: [0.0; 3],
                time_constant: 5.0,
                shear: 0.0,
                wall_layer: 0.0,
            },
            dt,
        );
        let tau = [0.3, 0.05, -0.1, 0.01, -0.02, 0.015];
        let mut still = BodyState::from_eta(&[1.0, 0.1, -0.5, 0.05, -0.1, 0.3], &[0.1, 0.0, 0.02, 0.1, -0.05, 0.2]);
        let mut moving = still;
        let carried = |s: &BodyState| rotate_back(&s.rotation(), v);
        let vb = carried(&still);
        for i in 0..3 {
            moving.nu[i] += vb[i];
        }
        for k in 1..=3000 {
            body.step(&mut still, &tau, dt);
            body.step_in(&mut moving, &tau, dt, &current);
            let t = k as f64 * dt;
            let vb = carried(&moving);
            for i in 0..3 {
                assert!((moving.position[i] - v[i] * t - still.position[i]).abs() < 1e-10, "x[{i}] at {t} s");
                assert!((moving.nu[i] - vb[i] - still.nu[i]).abs() < 1e-10, "ν_r[{i}] at {t} s");
                assert!((moving.nu[3 + i] - still.nu[3 + i]).abs() < 1e-10, "ω[{i}] at {t} s");
            }
        }
        // The still-water motion is not trivial: the comparison would catch a current ignored.
        assert!(still.nu.iter().any(|v| v.abs() > 0.05));
    }

    /// A neutrally buoyant body with its CG at the CB, left at rest in the water, is carried
    /// along without slip (Morison: the pressure gradient that accelerates the water accelerates
    /// the displaced mass with it), here through a meandering, sheared current inside the
    /// side wall's and the floor's boundary layers.
    #[test]
    fn a_neutral_body_drifts_with_the_water_through_shear_and_boundary_layers() {
        let mut p = QuadrupedParams::default();
        p.body.centre_of_gravity = [0.0; 3];
        let body = RigidBody::new(&p, &water());
        let dt = 1e-3;
        let mut current = current_in(
            &p,
            TankCurrentParams {
                enabled: true,
                mean: [0.05, 0.01, 0.004],
                sigma: [0.01, 0.01, 0.005],
                time_constant: 0.5,
                shear: 0.04,
                wall_layer: 0.3,
            },
            dt,
        );
        let mut s = BodyState::from_eta(&[1.0, 0.5, -0.8, 0.0, 0.0, 0.4], &[0.0; 6]);
        let relative = |s: &BodyState, c: &TankCurrent| {
            let vb = rotate_back(&s.rotation(), c.velocity(&s.position));
            [s.nu[0] - vb[0], s.nu[1] - vb[1], s.nu[2] - vb[2], s.nu[3], s.nu[4], s.nu[5]]
        };
        let vb = rotate_back(&s.rotation(), current.velocity(&s.position));
        s.nu[..3].copy_from_slice(&vb);
        let start = s.position;
        for _ in 0..3000 {
            let change = current.step();
            let dv = current.velocity_change(&s.position, &change);
            body.follow_water(&mut s, dv);
            body.step_in(&mut s, &[0.0; 6], dt, &current);
            let r = relative(&s, &current);
            assert!(r.iter().all(|v| v.abs() < 1e-9), "slips through the water: ν_r = {r:?}");
        }
        // It moved with the water and stayed inside the layers, where the water is slower.
        let moved: f64 = (0..3).map(|i| (s.position[i] - start[i]).powi(2)).sum::<f64>().sqrt();
        assert!(moved > 0.05, "moved {moved} m");
        assert!(current.profile(&s.position).0 < 1.0);
    }
}
