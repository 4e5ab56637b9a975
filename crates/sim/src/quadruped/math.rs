//! The quadruped's small linear-algebra kit: fixed-size vectors and matrices as plain arrays,
//! and unit quaternions for the body's attitude with their ZYX Euler angles.
//!
//! The rigid body ([`super::body`]), the tank's current ([`super::current`]), the limbs, the
//! tank and the renderer all use it; it depends on nothing else in the crate, so none of them
//! has to import another for its arithmetic.

/// A 3-vector.
pub type Vec3 = [f64; 3];
/// A 6-vector: η, ν or a generalised force τ = (X, Y, Z, K, M, N).
pub type Vec6 = [f64; 6];
/// A 6 × 6 matrix, row-major.
pub type Mat6 = [[f64; 6]; 6];
/// A 3 × 3 matrix, row-major.
pub type Mat3 = [[f64; 3]; 3];

/// Cross product a × b.
#[inline]
pub fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// The skew-symmetric matrix S(a) with S(a) b = a × b.
pub fn skew(a: Vec3) -> Mat3 {
    [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]]
}

/// M x.
#[inline]
pub fn mat_vec(m: &Mat6, x: &Vec6) -> Vec6 {
    let mut out = [0.0; 6];
    for (o, row) in out.iter_mut().zip(m) {
        *o = row.iter().zip(x).map(|(a, b)| a * b).sum();
    }
    out
}

/// R v.
#[inline]
pub fn rotate(r: &Mat3, v: Vec3) -> Vec3 {
    [0, 1, 2].map(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
}

/// Rᵀ v: a tank-frame vector in body coordinates when R is the body's attitude.
#[inline]
pub fn rotate_back(r: &Mat3, v: Vec3) -> Vec3 {
    [0, 1, 2].map(|i| r[0][i] * v[0] + r[1][i] * v[1] + r[2][i] * v[2])
}

/// A quaternion (w, x, y, z) = w + x i + y j + z k; as an attitude, the unit quaternion that
/// turns body-frame vectors into tank-frame ones (v_tank = q ⊗ v_body ⊗ q*).
pub type Quat = [f64; 4];

/// The identity attitude: level, heading +x.
pub const IDENTITY: Quat = [1.0, 0.0, 0.0, 0.0];

/// Hamilton product a ⊗ b.
#[inline]
pub fn quat_mul(a: &Quat, b: &Quat) -> Quat {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// q / |q|.
#[inline]
pub fn normalise(q: &Quat) -> Quat {
    let n = 1.0 / (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    [q[0] * n, q[1] * n, q[2] * n, q[3] * n]
}

/// The attitude of ZYX Euler angles (φ, θ, ψ): q = q_z(ψ) ⊗ q_y(θ) ⊗ q_x(φ), so that
/// [`quat_rotation`] of it is [`euler_rotation`] of them.
pub fn quat_from_euler(angles: Vec3) -> Quat {
    let (sf, cf) = (0.5 * angles[0]).sin_cos();
    let (st, ct) = (0.5 * angles[1]).sin_cos();
    let (sp, cp) = (0.5 * angles[2]).sin_cos();
    [cp * ct * cf + sp * st * sf, cp * ct * sf - sp * st * cf, cp * st * cf + sp * ct * sf, sp * ct * cf - cp * st * sf]
}

/// |cos θ| below which [`euler_from_quat`] treats the attitude as gimbal-locked.
pub const GIMBAL_LOCK: f64 = 1e-9;

/// ZYX Euler angles (φ, θ, ψ) of a unit quaternion, by the standard extraction from R:
/// `φ = atan2(R₃₂, R₃₃)`, `θ = asin(−R₃₁)`, `ψ = atan2(R₂₁, R₁₁)`, so φ, ψ ∈ [−π, π] and
/// θ ∈ [−π/2, π/2]. θ is evaluated as `atan2(−R₃₁, √(R₃₂² + R₃₃²))`, the same angle as the
/// clamped asin but accurate next to ±90°, where asin loses half the digits. A body pitched past ±90° reports θ = ±(π − pitch)
/// with φ and ψ turned by π, the same attitude. Within [`GIMBAL_LOCK`] of ±90° only ψ ∓ φ
/// (θ = ±π/2) is defined: φ is set to 0 and ψ = atan2(−R₁₂, R₂₂).
pub fn euler_from_quat(q: &Quat) -> Vec3 {
    let [w, x, y, z] = *q;
    let (r31, r32, r33) = (2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y));
    let cos_theta = r32.hypot(r33);
    let theta = (-r31).atan2(cos_theta);
    if cos_theta < GIMBAL_LOCK {
        let (r12, r22) = (2.0 * (x * y - w * z), 1.0 - 2.0 * (x * x + z * z));
        return [0.0, theta, (-r12).atan2(r22)];
    }
    let (r21, r11) = (2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z));
    [r32.atan2(r33), theta, r21.atan2(r11)]
}

/// The rotation R(q) from body to tank frame. It is computed as R(q/|q|), so it is a rotation for
/// any non-zero q, as RK4's intermediate stages give.
#[inline]
pub fn quat_rotation(q: &Quat) -> Mat3 {
    let [w, x, y, z] = *q;
    let s = 2.0 / (w * w + x * x + y * y + z * z);
    let (xx, yy, zz) = (s * x * x, s * y * y, s * z * z);
    let (xy, xz, yz) = (s * x * y, s * x * z, s * y * z);
    let (wx, wy, wz) = (s * w * x, s * w * y, s * w * z);
    [[1.0 - yy - zz, xy - wz, xz + wy], [xy + wz, 1.0 - xx - zz, yz - wx], [xz - wy, yz + wx, 1.0 - xx - yy]]
}

/// The attitude rate q̇ = ½ q ⊗ (0, ω) for the body-frame angular velocity ω = (p, q, r).
#[inline]
pub fn quat_rate(q: &Quat, omega: Vec3) -> Quat {
    let [w, x, y, z] = *q;
    let [p, qq, r] = omega;
    [
        0.5 * (-x * p - y * qq - z * r),
        0.5 * (w * p + y * r - z * qq),
        0.5 * (w * qq - x * r + z * p),
        0.5 * (w * r + x * qq - y * p),
    ]
}

/// Fossen's R(Θ) from body to tank frame for ZYX Euler angles (φ, θ, ψ) = (η₄, η₅, η₆); the
/// integrator does not use it (it is [`quat_rotation`] of [`quat_from_euler`]).
#[inline]
pub fn euler_rotation(eta: &Vec6) -> Mat3 {
    let (sf, cf) = eta[3].sin_cos();
    let (st, ct) = eta[4].sin_cos();
    let (sp, cp) = eta[5].sin_cos();
    [
        [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
        [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
        [-st, ct * sf, ct * cf],
    ]
}

/// Inverse of a symmetric positive definite 6 × 6 matrix by Gauss–Jordan with partial pivoting;
/// `None` when it is singular.
pub fn invert(m: &Mat6) -> Option<Mat6> {
    let mut a = *m;
    let mut inv = [[0.0; 6]; 6];
    for (i, row) in inv.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for col in 0..6 {
        let pivot = (col..6).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col].abs() < 1e-300 {
            return None;
        }
        a.swap(col, pivot);
        inv.swap(col, pivot);
        let d = 1.0 / a[col][col];
        for k in 0..6 {
            a[col][k] *= d;
            inv[col][k] *= d;
        }
        for row in 0..6 {
            if row != col {
                let f = a[row][col];
                for k in 0..6 {
                    a[row][k] -= f * a[col][k];
                    inv[row][k] -= f * inv[col][k];
                }
            }
        }
    }
    Some(inv)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Euler angles → quaternion → Euler angles returns the angles to 1e-12 over a grid away from
    /// the ±90° pitch singularity (|θ| ≤ 1.5), and the rotation matrices agree.
    #[test]
    fn quaternion_euler_round_trip() {
        let n = 13;
        let grid = |k: usize, lim: f64| -lim + 2.0 * lim * k as f64 / (n - 1) as f64;
        let mut worst: f64 = 0.0;
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    // φ, ψ on (−π, π) (the ends excluded, where ±π are the same angle).
                    let a = [grid(i, 3.1), grid(j, 1.5), grid(k, 3.1)];
                    let q = quat_from_euler(a);
                    assert!((q.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-15);
                    let b = euler_from_quat(&q);
                    for m in 0..3 {
                        worst = worst.max((a[m] - b[m]).abs());
                    }
                    let (r, re) = (quat_rotation(&q), euler_rotation(&[0.0, 0.0, 0.0, a[0], a[1], a[2]]));
                    for (x, y) in r.iter().flatten().zip(re.iter().flatten()) {
                        assert!((x - y).abs() < 1e-15, "{a:?}");
                    }
                }
            }
        }
        assert!(worst < 1e-12, "round-trip error {worst:e}");
        // At and over 90°: θ stays in [−π/2, π/2] and the reported angles give the same rotation.
        for a in [[0.3, std::f64::consts::FRAC_PI_2, 0.7], [0.3, -std::f64::consts::FRAC_PI_2, 0.7], [0.3, 2.0, 0.7]] {
            let q = quat_from_euler(a);
            let b = euler_from_quat(&q);
            assert!(b.iter().all(|v| v.is_finite()) && b[1].abs() <= std::f64::consts::FRAC_PI_2, "{b:?}");
            let (r, rb) = (quat_rotation(&q), quat_rotation(&quat_from_euler(b)));
            for (x, y) in r.iter().flatten().zip(rb.iter().flatten()) {
                assert!((x - y).abs() < 1e-12, "{a:?} -> {b:?}");
            }
        }
        // Past 90°: pitch 2 rad reads as π − 2 with roll and yaw turned by π.
        let b = euler_from_quat(&quat_from_euler([0.3, 2.0, 0.7]));
        assert_relative_eq!(b[1], std::f64::consts::PI - 2.0, epsilon = 1e-12);
        assert_relative_eq!(b[0], 0.3 - std::f64::consts::PI, epsilon = 1e-12);
        assert_relative_eq!(b[2], 0.7 - std::f64::consts::PI, epsilon = 1e-12);
    }
}
