//! The knee drive: a drag-link four-bar from the knee servo to the shank.
//!
//! The knee servo rides on the thigh. Its horn (the *input* crank, pivot `O2`) drives the
//! *output* crank, which is fixed to the shank and turns about the knee axis `O4`, through a
//! *coupler* link. The *ground* link `O2 → O4` is a stretch of the thigh itself. In the linkage's
//! own frame the ground link is the positive x axis and every angle is counter-clockwise from it:
//!
//! ```text
//!     A ───────── coupler b ───────── B
//!      ╲                              │
//!       ╲ input crank a               │ output crank c (fixed to the shank)
//!        ╲ (servo horn)               │
//!         O2 ──────── ground d ────── O4
//!     servo shaft                 knee axis
//!         └─► x: along the thigh, O2 → O4; angles counter-clockwise from it
//!     (not to scale: on a drag-link the ground link d is the shortest)
//! ```
//!
//! with `A = a·e(θ_in)`, `B = O4 + c·e(θ_out)`, `e(θ) = (cos θ, sin θ)`. Loop closure reads
//! `a·e(θ_in) + b·e(θ_cpl) = d·e_x + c·e(θ_out)`.
//!
//! **Why a drag-link.** The paper's knee command spans about 240° (θ_K ∈ [π/6, 3π/2]), more
//! than a crank-rocker's rocker can swing. A Grashof linkage whose ground link is the shortest
//! (a double crank or *drag-link*) turns its output fully, once per input turn, in the same
//! sense, so any command range is transmitted. Unlike a parallelogram, its input→output map is
//! not the identity: the output runs ahead of and behind the input during a turn. That
//! nonlinearity puts harmonics into the knee motion which the half-cycle lift cost sees, which
//! is why the simulator models the linkage at all: even harmonics of `Fz` do not cancel across
//! half a cycle (docs/decisions.md, "The knee four-bar is a drag-link").
//!
//! **Closed form.** Eliminating the coupler angle from loop closure gives Freudenstein's
//! equation, linear in `(cos θ_out, sin θ_out)`:
//!
//! ```text
//! P cos θ_out + Q sin θ_out = R,      P = d − a cos θ_in,   Q = −a sin θ_in,
//!                                     R = (b² − c² − P² − Q²) / (2c).
//! ```
//!
//! The half-angle substitution `t = tan(θ_out/2)` turns it into the quadratic
//! `(R + P) t² − 2Q t + (R − P) = 0` with roots `t = (Q + σ√Δ)/(R + P)`, `Δ = P² + Q² − R²`,
//! `σ = ±1`. The same root is evaluated here as
//! `θ_out = atan2(QR + σP√Δ, PR − σQ√Δ)`, which is algebraically identical but stays finite when
//! the root passes through `t = ∞` (`θ_out = π`, where `R + P = 0` and the textbook
//! `2·atan(t)` is 0/0). The inverse map is the same construction with the roles of the cranks
//! swapped.
//!
//! **Branch.** `σ = +1` everywhere: the coupler–output joint `B` lies to the left of the
//! directed line from `A` to `O4`. For a strict drag-link `Δ` never vanishes (neither
//! `A–B–O4` nor `O2–A–B` can become collinear), so each sign is one whole assembly circuit on
//! which the map is continuous and strictly increasing over any number of turns; `σ = +1` is the
//! circuit that reduces to the parallelogram `θ_out = θ_in` when `b = d`, `a = c` and the input
//! crank is in the upper half plane. The inverse uses the circuit-consistent sign, so
//! [`FourBar::input_angle`] undoes [`FourBar::output_angle`] exactly.

use std::f64::consts::{PI, TAU};

use serde::{Deserialize, Serialize};

/// Why a linkage was rejected by `validate()`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FourBarError {
    /// A link length is zero, negative or not finite.
    #[error("four-bar link `{field}` must be a positive finite length in metres, got {value}")]
    InvalidLength {
        /// Field name (`ground`, `input`, `coupler` or `output`).
        field: &'static str,
        /// Value as configured.
        value: f64,
    },
    /// The lengths do not form a strict drag-link, so the output cannot follow a full turn.
    #[error(
        "four-bar (ground {ground} m, input {input} m, coupler {coupler} m, output {output} m) \
         is not a drag-link: need ground + x < sum of the other two for x = input, coupler, \
         output (strict Grashof with the ground link shortest)"
    )]
    NotDragLink {
        /// Ground link length (m).
        ground: f64,
        /// Input crank length (m).
        input: f64,
        /// Coupler length (m).
        coupler: f64,
        /// Output crank length (m).
        output: f64,
    },
    /// An angle offset of the knee linkage is not finite.
    #[error("knee linkage `{field}` must be a finite angle in radians, got {value}")]
    InvalidOffset {
        /// Field name (`input_offset` or `output_offset`).
        field: &'static str,
        /// Value as configured.
        value: f64,
    },
    /// The offsets put the knee angle half a turn or more away from the servo angle somewhere,
    /// so the knee angle could not be unwrapped continuously.
    #[error(
        "knee linkage offsets give a knee − servo deviation range [{min}, {max}] rad that leaves \
         (−π, π); choose output_offset so the knee stays within half a turn of the servo"
    )]
    DeviationTooLarge {
        /// Smallest knee − servo angle over a turn (rad).
        min: f64,
        /// Largest knee − servo angle over a turn (rad).
        max: f64,
    },
}

/// Link lengths of a planar four-bar (m); see the [module docs](self) for the frame.
///
/// Default: the knee drive, ground 10 mm, input crank 48 mm, coupler 40 mm, output crank
/// 48 mm (see [`KneeLinkage`] for why these numbers).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FourBar {
    /// Ground link `d = |O2 O4|`, servo shaft to knee axis along the thigh (m). Default `0.010`.
    pub ground: f64,
    /// Input crank `a` on the servo horn (m). Default `0.048`.
    pub input: f64,
    /// Coupler `b` from the horn tip to the shank crank tip (m). Default `0.040`.
    pub coupler: f64,
    /// Output crank `c`, fixed to the shank (m). Default `0.048`.
    pub output: f64,
}

impl Default for FourBar {
    fn default() -> Self {
        Self { ground: 0.010, input: 0.048, coupler: 0.040, output: 0.048 }
    }
}

/// Wraps an angle into `[−π, π]` without trigonometry.
#[inline]
fn wrap_pi(x: f64) -> f64 {
    x - TAU * (x / TAU).round()
}

/// z component of the 2-D cross product `u × v`.
#[inline]
fn cross(u: [f64; 2], v: [f64; 2]) -> f64 {
    u[0] * v[1] - u[1] * v[0]
}

impl FourBar {
    /// `(P² + Q²)·(cos θ_out, sin θ_out)` and `P² + Q²` for an input crank at
    /// `(cos θ_in, sin θ_in)`: Freudenstein's equation solved on the `σ = +1` circuit, left
    /// unnormalised because `atan2` does not need the scale.
    #[inline]
    fn output_direction_scaled(&self, cos_in: f64, sin_in: f64) -> ([f64; 2], f64) {
        let p = self.ground - self.input * cos_in;
        let q = -self.input * sin_in;
        let pq2 = p * p + q * q;
        let r = (self.coupler * self.coupler - self.output * self.output - pq2) / (2.0 * self.output);
        // Δ > 0 on a strict drag-link; `max` only absorbs round-off at a toggle of a linkage that
        // failed validation, where it returns the toggle configuration instead of NaN.
        let s = (pq2 - r * r).max(0.0).sqrt();
        ([p * r - q * s, q * r + p * s], pq2)
    }

    /// Cosine and sine of the output angle (unit vector), see [`Self::output_direction_scaled`].
    #[inline]
    fn output_direction(&self, cos_in: f64, sin_in: f64) -> [f64; 2] {
        let ([x, y], scale) = self.output_direction_scaled(cos_in, sin_in);
        let inv = 1.0 / scale;
        [x * inv, y * inv]
    }

    /// `(P'² + Q'²)·(cos θ_in, sin θ_in)` for an output crank at `(cos θ_out, sin θ_out)`,
    /// on the same assembly circuit as [`Self::output_direction_scaled`].
    #[inline]
    fn input_direction_scaled(&self, cos_out: f64, sin_out: f64) -> [f64; 2] {
        // Now B is known and A = a·e(θ_in) must lie at distance b from it:
        // P' cos θ_in + Q' sin θ_in = R' with (P', Q') = B − O2.
        let p = self.ground + self.output * cos_out;
        let q = self.output * sin_out;
        let pq2 = p * p + q * q;
        let r = (pq2 + self.input * self.input - self.coupler * self.coupler) / (2.0 * self.input);
        let s = (pq2 - r * r).max(0.0).sqrt();
        [p * r - q * s, q * r + p * s]
    }

    /// Output crank angle θ_out (rad, in `(−π, π]`) for an input crank angle θ_in (rad), both
    /// counter-clockwise from the ground link `O2 → O4`.
    ///
    /// Closed-form Freudenstein solution on the `σ = +1` circuit (module docs). Cost: one
    /// `sin_cos`, one `sqrt`, one `atan2`.
    #[inline]
    pub fn output_angle(&self, input_angle: f64) -> f64 {
        let (s, c) = input_angle.sin_cos();
        let ([co, so], _) = self.output_direction_scaled(c, s);
        so.atan2(co)
    }

    /// Input crank angle θ_in (rad, in `(−π, π]`) that puts the output crank at
    /// `output_angle`: the exact inverse of [`Self::output_angle`] (same circuit), from the same
    /// loop-closure equation solved for the input crank.
    #[inline]
    pub fn input_angle(&self, output_angle: f64) -> f64 {
        let (s, c) = output_angle.sin_cos();
        let [ci, si] = self.input_direction_scaled(c, s);
        si.atan2(ci)
    }

    /// Output-to-input angular velocity ratio `dθ_out/dθ_in` at `input_angle`.
    ///
    /// Differentiating loop closure and dotting with the coupler direction removes the coupler
    /// rate: `ω_out/ω_in = (A × u)/(C × u)`, with `A = a·e(θ_in)`, `C = c·e(θ_out)` and
    /// `u = B − A` the coupler vector. On a drag-link it is positive and finite everywhere
    /// (neither crank is ever collinear with the coupler).
    #[inline]
    pub fn velocity_ratio(&self, input_angle: f64) -> f64 {
        let (s, c) = input_angle.sin_cos();
        self.velocity_ratio_at(c, s, self.output_direction(c, s))
    }

    #[inline]
    fn velocity_ratio_at(&self, cos_in: f64, sin_in: f64, out_dir: [f64; 2]) -> f64 {
        let a = [self.input * cos_in, self.input * sin_in];
        let crank = [self.output * out_dir[0], self.output * out_dir[1]];
        let u = [self.ground + crank[0] - a[0], crank[1] - a[1]];
        cross(a, u) / cross(crank, u)
    }

    /// Loop-closure error (m) of a configuration: `| |d·e_x + c·e(θ_out) − a·e(θ_in)| − b |`.
    ///
    /// This is the norm of the vector loop error
    /// `‖d·e_x + c·e(θ_out) − a·e(θ_in) − b·e(θ_cpl)‖` minimised over the coupler angle, so it
    /// is zero exactly when the two crank angles are compatible with the coupler length.
    pub fn loop_closure_residual(&self, input_angle: f64, output_angle: f64) -> f64 {
        let (si, ci) = input_angle.sin_cos();
        let (so, co) = output_angle.sin_cos();
        let x = self.ground + self.output * co - self.input * ci;
        let z = self.output * so - self.input * si;
        (x.hypot(z) - self.coupler).abs()
    }

    /// Transmission angle μ ∈ [0, π] (rad) at `input_angle`: the angle between coupler and
    /// output crank at their joint `B`, from the law of cosines in triangle `A B O4`:
    /// `cos μ = (b² + c² − |A O4|²)/(2bc)`, `|A O4|² = a² + d² − 2ad cos θ_in`.
    ///
    /// Force transmission to the shank degrades as μ approaches 0 or π; the usual design rule
    /// keeps `min(μ, π − μ)` above about 30–40°.
    pub fn transmission_angle(&self, input_angle: f64) -> f64 {
        let (a, b, c, d) = (self.input, self.coupler, self.output, self.ground);
        let diag2 = a * a + d * d - 2.0 * a * d * input_angle.cos();
        ((b * b + c * c - diag2) / (2.0 * b * c)).clamp(-1.0, 1.0).acos()
    }

    /// Grashof's condition `s + l ≤ p + q` (shortest + longest ≤ sum of the other two): at
    /// least one link turns fully relative to the others.
    pub fn is_grashof(&self) -> bool {
        let mut l = [self.ground, self.input, self.coupler, self.output];
        l.sort_by(f64::total_cmp);
        l[0] + l[3] <= l[1] + l[2]
    }

    /// Strict drag-link (Grashof double crank with the ground link shortest):
    /// `d + x < sum of the other two` for each of `x = a, b, c`. These three inequalities imply
    /// `d < a, b, c` and `s + l < p + q`, and conversely.
    pub fn is_drag_link(&self) -> bool {
        let (a, b, c, d) = (self.input, self.coupler, self.output, self.ground);
        d + a < b + c && d + b < a + c && d + c < a + b
    }

    /// Range `(min, max)` (rad) of the output lead `ψ = θ_out − θ_in` over a full turn.
    ///
    /// Rotating the loop by `−θ_in` shows that `|c·e(ψ) − a·e_x|` must lie within `b ± d`, so
    /// `cos ψ ∈ [(a² + c² − (b+d)²)/(2ac), (a² + c² − (b−d)²)/(2ac)]`; both ends are reached
    /// once per turn. On a drag-link the interval lies strictly inside `(0, π)` or `(−π, 0)`
    /// (the circuit decides which), so its width is below π. Meaningful only for a drag-link.
    pub fn output_lead_range(&self) -> (f64, f64) {
        let (a, b, c, d) = (self.input, self.coupler, self.output, self.ground);
        let cos_hi = ((a * a + c * c - (b - d) * (b - d)) / (2.0 * a * c)).clamp(-1.0, 1.0);
        let cos_lo = ((a * a + c * c - (b + d) * (b + d)) / (2.0 * a * c)).clamp(-1.0, 1.0);
        let (lo, hi) = (cos_hi.acos(), cos_lo.acos());
        // The lead keeps one sign on a circuit; read it off one configuration.
        if wrap_pi(self.output_angle(0.0)) >= 0.0 {
            (lo, hi)
        } else {
            (-hi, -lo)
        }
    }

    /// Checks that all lengths are positive and finite and that they form a strict drag-link.
    pub fn validate(&self) -> Result<(), FourBarError> {
        for (field, value) in
            [("ground", self.ground), ("input", self.input), ("coupler", self.coupler), ("output", self.output)]
        {
            if !(value.is_finite() && value > 0.0) {
                return Err(FourBarError::InvalidLength { field, value });
            }
        }
        if !self.is_drag_link() {
            return Err(FourBarError::NotDragLink {
                ground: self.ground,
                input: self.input,
                coupler: self.coupler,
                output: self.output,
            });
        }
        Ok(())
    }
}

/// The knee drive as the rest of the simulator sees it: servo (motor) angle ↔ interior knee
/// angle (π = straight leg), both in radians.
///
/// `θ_in = servo − input_offset`, `knee = θ_out(θ_in) + output_offset`, unwrapped so that the
/// knee angle stays continuous and within half a turn of the servo angle for any number of
/// turns: `knee = servo + wrap_π(θ_out + output_offset − servo)`.
///
/// **Default geometry** (limb with thigh 0.10 m, shank 0.12 m): ground 10 mm, input and output
/// cranks 48 mm, coupler 40 mm; `input_offset = −35°`, `output_offset` chosen by
/// [`KneeLinkage::aligned`] so that the knee is straight (π) when the servo is at π. Over the
/// paper's command range servo ∈ [π/6, 3π/2] this gives a strictly increasing map whose
/// deviation `knee − servo` runs from −12.9° to +13.5° (both full-turn extremes, which
/// [`KneeLinkage::deviation_range`] gives in closed form, fall inside that range; the command
/// range maps to knee angles 40.7°…257.2°), a velocity ratio `d knee/d servo` between 0.79 and
/// 1.14, and a transmission angle μ between 57.7° and 81.9° (never below 50.2° over a full
/// turn). The deviation is mostly a once-per-turn swing, so a sinusoidal servo command comes out
/// of the linkage with added harmonics (a servo sinusoid over the whole command range becomes a
/// knee motion with a 1.84 rad fundamental plus 0.061 rad 2nd and 0.044 rad 3rd harmonics).
///
/// The input offset was chosen by sweeping it in 1° steps for the least peak deviation over the
/// command range. The ground link is shorter than a first sketch (≈ 20 mm with 40–45 mm cranks)
/// because the peak-to-peak deviation of a drag-link grows like `2d/a` rad: 20 mm with 42 mm
/// cranks swings the knee ±30–40° away from the command and would fold a π/6 knee command
/// onto the thigh.
///
/// In a parameter file every field may be omitted and takes its default, so `[linkage]` with
/// just `enabled = true` is the default drive. `output_offset` belongs to the default bar: with
/// other link lengths give it too (from [`KneeLinkage::aligned`]), or `validate()` may refuse
/// the pair or the straight knee moves away from a servo angle of π.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KneeLinkage {
    /// Model the linkage (default `true`). `false`: the knee angle equals the servo angle (a
    /// direct drive, or a paper reading where θ_K is already the joint angle).
    pub enabled: bool,
    /// Link lengths. Default [`FourBar::default`].
    pub bar: FourBar,
    /// Servo angle at which the input crank lies along the ground link (rad):
    /// `θ_in = servo − input_offset`. Default `−35°` (−0.6109 rad).
    pub input_offset: f64,
    /// Knee angle at which the output crank lies along the ground link (rad):
    /// `knee = θ_out + output_offset`. Default from [`KneeLinkage::aligned`], ≈ 0.2604 rad.
    pub output_offset: f64,
}

impl Default for KneeLinkage {
    fn default() -> Self {
        Self::aligned(FourBar::default(), (-35.0f64).to_radians())
    }
}

impl KneeLinkage {
    /// An enabled linkage with the given geometry and input offset, and the output offset that
    /// makes a straight knee (π) correspond to a servo angle of π:
    /// `output_offset = π − θ_out(π − input_offset)`.
    pub fn aligned(bar: FourBar, input_offset: f64) -> Self {
        Self { enabled: true, bar, input_offset, output_offset: PI - bar.output_angle(PI - input_offset) }
    }

    /// Interior knee angle (rad) for a servo angle (rad). Identity when disabled.
    #[inline]
    pub fn knee_angle(&self, servo_angle: f64) -> f64 {
        if !self.enabled {
            return servo_angle;
        }
        let out = self.bar.output_angle(servo_angle - self.input_offset) + self.output_offset;
        servo_angle + wrap_pi(out - servo_angle)
    }

    /// Servo angle (rad) that produces an interior knee angle (rad): the exact inverse of
    /// [`Self::knee_angle`]. Identity when disabled.
    #[inline]
    pub fn servo_angle(&self, knee_angle: f64) -> f64 {
        if !self.enabled {
            return knee_angle;
        }
        let inp = self.bar.input_angle(knee_angle - self.output_offset) + self.input_offset;
        knee_angle + wrap_pi(inp - knee_angle)
    }

    /// Knee angle (rad) and knee angular velocity (rad/s) for a servo angle (rad) and servo
    /// velocity (rad/s), sharing one linkage solution:
    /// `knee_rate = (dθ_out/dθ_in) · servo_rate` ([`FourBar::velocity_ratio`]).
    #[inline]
    pub fn knee_motion(&self, servo_angle: f64, servo_velocity: f64) -> (f64, f64) {
        if !self.enabled {
            return (servo_angle, servo_velocity);
        }
        let (s, c) = (servo_angle - self.input_offset).sin_cos();
        let dir = self.bar.output_direction(c, s);
        let out = dir[1].atan2(dir[0]) + self.output_offset;
        let knee = servo_angle + wrap_pi(out - servo_angle);
        (knee, self.bar.velocity_ratio_at(c, s, dir) * servo_velocity)
    }

    /// Exact range `(min, max)` (rad) of `knee − servo` over a full servo turn (zeros when
    /// disabled): [`FourBar::output_lead_range`] shifted by `output_offset − input_offset`.
    pub fn deviation_range(&self) -> (f64, f64) {
        if !self.enabled {
            return (0.0, 0.0);
        }
        let (lo, hi) = self.bar.output_lead_range();
        let shift = self.output_offset - self.input_offset;
        let mid = wrap_pi(0.5 * (lo + hi) + shift);
        let half = 0.5 * (hi - lo);
        (mid - half, mid + half)
    }

    /// Checks the offsets are finite, the bar is a drag-link, and the knee stays within half a
    /// turn of the servo (so [`Self::knee_angle`] is continuous). The bar is checked even when
    /// the linkage is disabled, so that a typo in a parameter file does not wait to be found.
    pub fn validate(&self) -> Result<(), FourBarError> {
        for (field, value) in [("input_offset", self.input_offset), ("output_offset", self.output_offset)] {
            if !value.is_finite() {
                return Err(FourBarError::InvalidOffset { field, value });
            }
        }
        self.bar.validate()?;
        let (min, max) = self.deviation_range();
        if self.enabled && !(min > -PI && max < PI) {
            return Err(FourBarError::DeviationTooLarge { min, max });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_pi_maps_into_half_turn() {
        for k in -5..=5 {
            let x = 0.3 + TAU * k as f64;
            assert!((wrap_pi(x) - 0.3).abs() < 1e-12);
        }
    }

    #[test]
    fn default_knee_linkage_validates_and_is_straight_at_pi() {
        let k = KneeLinkage::default();
        k.validate().unwrap();
        assert!((k.knee_angle(PI) - PI).abs() < 1e-12);
    }

    #[test]
    fn validate_names_the_bad_field() {
        let bar = FourBar { coupler: -0.01, ..FourBar::default() };
        assert_eq!(bar.validate(), Err(FourBarError::InvalidLength { field: "coupler", value: -0.01 }));
        let bar = FourBar { ground: f64::NAN, ..FourBar::default() };
        assert!(matches!(bar.validate(), Err(FourBarError::InvalidLength { field: "ground", .. })));
        // Crank-rocker: the input crank is the shortest link, not the ground.
        let rocker = FourBar { ground: 0.05, input: 0.02, coupler: 0.05, output: 0.04 };
        assert!(rocker.is_grashof());
        assert!(matches!(rocker.validate(), Err(FourBarError::NotDragLink { .. })));
        let k = KneeLinkage { input_offset: f64::INFINITY, ..KneeLinkage::default() };
        assert!(matches!(k.validate(), Err(FourBarError::InvalidOffset { field: "input_offset", .. })));
        let k = KneeLinkage { output_offset: KneeLinkage::default().output_offset + PI, ..KneeLinkage::default() };
        assert!(matches!(k.validate(), Err(FourBarError::DeviationTooLarge { .. })));
    }

    #[test]
    fn toml_round_trip_and_unknown_fields_rejected() {
        let k = KneeLinkage::default();
        let text = toml::to_string(&k).unwrap();
        let back: KneeLinkage = toml::from_str(&text).unwrap();
        assert_eq!(back, k);
        let bad = format!("extra = 1\n{text}");
        assert!(toml::from_str::<KneeLinkage>(&bad).is_err());
        // Omitted fields take their defaults.
        assert_eq!(toml::from_str::<KneeLinkage>("enabled = true").unwrap(), k);
        let off: KneeLinkage = toml::from_str("enabled = false").unwrap();
        assert!(!off.enabled && off.bar == k.bar);
    }
}
