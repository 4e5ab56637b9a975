//! The free-swimming quadruped from above (x–y) and from the side (x–z): the tank's walls (and
//! in side view its floor and free surface), the path of the centre of buoyancy, the body's
//! outline and the four limbs.
//!
//! The body is its envelope box turned by its attitude; what is drawn is the outline of the
//! box's eight corners projected onto the view's plane (their convex hull), so a pitched or
//! rolled body looks as it would to a camera far away. Each limb is its thigh and shank in its
//! plane through the hip, carried into the tank frame by the body's attitude.

use super::limb::palette;
use super::scene::{Point, Rgb, Scene, Shape, View, MARGIN};
use crate::kinematics::LimbPose;
use crate::params::TowingTankParams;
use crate::quadruped::math::{quat_from_euler, quat_rotation, rotate, Vec3};
use crate::quadruped::{QuadState, QuadrupedParams};

/// Which projection.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Projection {
    /// Looking down: x to the right, y up the picture.
    Top,
    /// Looking at the robot's left side: x to the right, z up.
    Side,
}

/// One instant of a quadruped trial.
#[derive(Debug, Clone, PartialEq)]
pub struct QuadFrame {
    /// Time since the reset (s).
    pub time: f64,
    /// Body state.
    pub state: QuadState,
    /// Limb poses, P1..P4.
    pub limbs: [LimbPose; 4],
    /// Positions of the centre of buoyancy so far (tank frame, m).
    pub trail: Vec<Vec3>,
    /// The net propulsor force of the last step, body frame (N, surge and heave).
    pub force: [f64; 2],
}

fn project(p: Vec3, how: Projection) -> Point {
    match how {
        Projection::Top => [p[0], p[1]],
        Projection::Side => [p[0], p[2]],
    }
}

/// Convex hull (Andrew's monotone chain), counter-clockwise.
fn hull(mut pts: Vec<Point>) -> Vec<Point> {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: Point, a: Point, b: Point| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let mut out: Vec<Point> = Vec::new();
    // The lower hull left to right, then the upper hull right to left.
    let n = pts.len();
    for upper in [false, true] {
        let start = out.len();
        for k in 0..n {
            let p = pts[if upper { n - 1 - k } else { k }];
            while out.len() >= start + 2 && cross(out[out.len() - 2], out[out.len() - 1], p) <= 0.0 {
                out.pop();
            }
            out.push(p);
        }
        out.pop();
    }
    out
}

/// The world box of a view of the tank of `body`.
pub fn quad_box(body: &QuadrupedParams, how: Projection) -> ([f64; 2], [f64; 2]) {
    let t = &body.tank;
    match how {
        Projection::Top => ([0.0, -0.5 * t.width], [t.length, 0.5 * t.width]),
        Projection::Side => ([0.0, -t.depth], [t.length, 0.1 * t.depth]),
    }
}

/// The height (px) at which a picture `width` pixels wide shows the `how` view of the tank
/// without spare rows.
pub fn fitted_height(body: &QuadrupedParams, how: Projection, width: u32) -> u32 {
    let (lo, hi) = quad_box(body, how);
    let inner = (f64::from(width) - 2.0 * MARGIN) * (hi[1] - lo[1]) / (hi[0] - lo[0]);
    (inner + 2.0 * MARGIN).ceil() as u32
}

/// The view of a `width × height` picture of the tank of `body`.
pub fn quad_view(body: &QuadrupedParams, how: Projection, width: u32, height: u32) -> View {
    let (lo, hi) = quad_box(body, how);
    View::fit(lo, hi, width, height, MARGIN)
}

/// Tank-frame positions of the hip, knee and shank tip of every limb in frame `f`.
pub fn limb_points(body: &QuadrupedParams, limb: &TowingTankParams, f: &QuadFrame) -> [[Vec3; 3]; 4] {
    let r = quat_rotation(&quat_from_euler([f.state.eta[3], f.state.eta[4], f.state.eta[5]]));
    let cb = [f.state.eta[0], f.state.eta[1], f.state.eta[2]];
    let hips = crate::quadruped::limbs::hip_positions(&body.hips);
    std::array::from_fn(|i| {
        let h = hips[i];
        let pose = &f.limbs[i];
        let tip = pose.point(limb.limb.shank_length);
        // The limb plane is parallel to the body's x–z plane through the hip.
        let to_tank = |q: [f64; 2]| {
            let b = rotate(&r, [h[0] + q[0], h[1], h[2] + q[1]]);
            [cb[0] + b[0], cb[1] + b[1], cb[2] + b[2]]
        };
        [to_tank([0.0, 0.0]), to_tank(pose.knee_pos), to_tank(tip)]
    })
}

/// The `how` view of frame `f`, `width × height` pixels.
pub fn quad_scene(
    body: &QuadrupedParams,
    limb: &TowingTankParams,
    f: &QuadFrame,
    how: Projection,
    width: u32,
    height: u32,
) -> Scene {
    use palette::*;
    let view = quad_view(body, how, width, height);
    let mut s = Scene::new(view, WATER);
    let t = &body.tank;
    let (lo, hi) = quad_box(body, how);
    match how {
        Projection::Top => s.push(Shape::Line {
            points: vec![[0.0, lo[1]], [t.length, lo[1]], [t.length, hi[1]], [0.0, hi[1]], [0.0, lo[1]]],
            width: 3.0,
            color: FRAME,
        }),
        Projection::Side => {
            s.push(Shape::Line {
                points: vec![[0.0, 0.0], [0.0, -t.depth], [t.length, -t.depth], [t.length, 0.0]],
                width: 3.0,
                color: FRAME,
            });
            s.push(Shape::Line { points: vec![[0.0, 0.0], [t.length, 0.0]], width: 1.5, color: Rgb(31, 119, 180) });
        }
    }
    if f.trail.len() >= 2 {
        s.push(Shape::Line { points: f.trail.iter().map(|p| project(*p, how)).collect(), width: 1.5, color: TRAIL });
    }
    let r = quat_rotation(&quat_from_euler([f.state.eta[3], f.state.eta[4], f.state.eta[5]]));
    let cb = [f.state.eta[0], f.state.eta[1], f.state.eta[2]];
    let e = body.body.half_extents();
    let mut corners = Vec::with_capacity(8);
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                let b = rotate(&r, [sx * e[0], sy * e[1], sz * e[2]]);
                corners.push(project([cb[0] + b[0], cb[1] + b[1], cb[2] + b[2]], how));
            }
        }
    }
    let limbs = limb_points(body, limb, f);
    // The far limbs behind the body, the near ones in front (side view: the left, +y, is near).
    let near = |i: usize| match how {
        Projection::Top => true,
        Projection::Side => crate::quadruped::limbs::HIP_SIGNS[i][1] > 0.0,
    };
    let draw_limb = |s: &mut Scene, i: usize| {
        let [hip, knee, tip] = limbs[i];
        s.push(Shape::Line {
            points: vec![project(hip, how), project(knee, how), project(tip, how)],
            width: 3.0,
            color: BONE,
        });
        s.push(Shape::Disc { centre: project(tip, how), radius: 3.0, color: WEB });
    };
    for i in (0..4).filter(|&i| !near(i)) {
        draw_limb(&mut s, i);
    }
    s.push(Shape::Polygon { points: hull(corners), fill: BODY, stroke: Some((BONE, 1.5)) });
    // The heading: an arrow along the body's x from the centre to the nose.
    let nose = rotate(&r, [e[0], 0.0, 0.0]);
    s.push(Shape::Arrow {
        from: project(cb, how),
        to: project([cb[0] + nose[0], cb[1] + nose[1], cb[2] + nose[2]], how),
        width: 2.0,
        color: BONE,
    });
    for i in (0..4).filter(|&i| near(i)) {
        draw_limb(&mut s, i);
    }
    let [roll, pitch, yaw] = [f.state.eta[3], f.state.eta[4], f.state.eta[5]].map(f64::to_degrees);
    let text = match how {
        Projection::Top => format!("t = {:.2} s  x {:.2} m  y {:+.2} m  yaw {yaw:+.0}°", f.time, cb[0], cb[1]),
        Projection::Side => format!(
            "t = {:.2} s  z {:+.2} m  pitch {pitch:+.0}°  roll {roll:+.0}°  Fx {:+.2} N  Fz {:+.2} N",
            f.time, cb[2], f.force[0], f.force[1]
        ),
    };
    s.push(Shape::Text {
        at: [lo[0] + 0.02 * (hi[0] - lo[0]), hi[1] - 0.1 * (hi[1] - lo[1])],
        text,
        size: 12.0,
        color: BONE,
    });
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn the_hull_of_a_square_and_its_centre_is_the_square() {
        let h = hull(vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5]]);
        assert_eq!(h, vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
    }

    /// A level body heading +x with straight limbs hanging at 90°: from above, each shank tip
    /// lies under its hip, at the hip's (x, y) plus the CB's, which is the pixel the view maps it
    /// to; from the side, the tip is a thigh plus a shank below the hip.
    #[test]
    fn a_known_pose_puts_the_limb_tips_where_the_geometry_says() {
        let body = QuadrupedParams::default();
        let limb = TowingTankParams::default();
        let pose = LimbPose::new(limb.limb.thigh_length, PI / 2.0, 0.0, PI, 0.0);
        let cb = [2.0, 0.1, -0.5];
        let f = QuadFrame {
            time: 0.0,
            state: QuadState { eta: [cb[0], cb[1], cb[2], 0.0, 0.0, 0.0], nu: [0.0; 6] },
            limbs: [pose; 4],
            trail: vec![],
            force: [0.0; 2],
        };
        let pts = limb_points(&body, &limb, &f);
        let reach = limb.limb.thigh_length + limb.limb.shank_length;
        for (i, [hip, _, tip]) in pts.iter().enumerate() {
            let [sx, sy] = crate::quadruped::limbs::HIP_SIGNS[i];
            let want_hip = [cb[0] + sx * body.hips.x, cb[1] + sy * body.hips.y, cb[2] + body.hips.z];
            for k in 0..3 {
                assert!((hip[k] - want_hip[k]).abs() < 1e-12);
            }
            let want_tip = [want_hip[0], want_hip[1], want_hip[2] - reach];
            for k in 0..3 {
                assert!((tip[k] - want_tip[k]).abs() < 1e-12, "limb {i}: {tip:?} vs {want_tip:?}");
            }
        }
        // In the side picture the tip of the near front limb (P1) is drawn in the web colour at
        // the pixel of (x_tip, z_tip) by the view's formula.
        let (w, h) = (800u32, 240u32);
        let img = quad_scene(&body, &limb, &f, Projection::Side, w, h).to_rgb();
        let v = quad_view(&body, Projection::Side, w, h);
        let [c, r] = v.px([pts[0][2][0], pts[0][2][2]]);
        let i = ((r.floor() as usize) * w as usize + c.floor() as usize) * 3;
        assert_eq!(Rgb(img[i], img[i + 1], img[i + 2]), palette::WEB, "at ({c:.1}, {r:.1})");
    }

    /// A roll of 0.5 rad raises the box's height seen from the side from H to
    /// H cos φ + W sin φ, more than twice as much for this flat body.
    #[test]
    fn a_rolled_body_shows_more_of_itself_from_the_side() {
        let body = QuadrupedParams::default();
        let limb = TowingTankParams::default();
        let pose = LimbPose::new(limb.limb.thigh_length, 0.3, 0.0, 2.6, 0.0);
        let orange = |roll: f64| {
            let f = QuadFrame {
                time: 0.0,
                state: QuadState { eta: [2.0, 0.0, -0.5, roll, 0.0, 0.0], nu: [0.0; 6] },
                limbs: [pose; 4],
                trail: vec![],
                force: [0.0; 2],
            };
            quad_scene(&body, &limb, &f, Projection::Side, 800, 240)
                .to_rgb()
                .chunks_exact(3)
                .filter(|c| Rgb(c[0], c[1], c[2]) == palette::BODY)
                .count()
        };
        let (level, rolled) = (orange(0.0), orange(0.5));
        assert!(rolled as f64 > 1.5 * level as f64, "level {level} px, rolled {rolled} px");
    }
}
