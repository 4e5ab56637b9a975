//! The towing-tank limb in side view: the carriage and its direction of travel, thigh, shank,
//! the web strip by strip with its fold state, and the web's hydrodynamic force.
//!
//! The limb plane is drawn as the simulator defines it: x along the tow, z up, the hip axis at
//! the origin. The web's plane contains the shank and the axis out of the picture, so seen from
//! the side it is edge-on; it is drawn as a band along the shank whose thickness on either side
//! is half the web's width times each strip's fold state φ (1 spread, `folding.factor`
//! folded), so folding shows as the band narrowing.

use super::scene::{Rgb, Scene, Shape, View, MARGIN};
use crate::kinematics::LimbPose;
use crate::params::TowingTankParams;

/// One instant of the limb.
#[derive(Debug, Clone, PartialEq)]
pub struct LimbFrame {
    /// Time since the reset (s).
    pub time: f64,
    /// Pose.
    pub pose: LimbPose,
    /// Fold state φ of each web strip.
    pub folds: Vec<f64>,
    /// Hydrodynamic force on the web (N, x and z of the limb plane).
    pub force: [f64; 2],
}

/// Colours shared by the limb and quadruped pictures.
pub mod palette {
    use super::Rgb;
    /// Background.
    pub const WATER: Rgb = Rgb(232, 242, 250);
    /// Thigh and shank.
    pub const BONE: Rgb = Rgb(60, 60, 70);
    /// The web.
    pub const WEB: Rgb = Rgb(31, 119, 180);
    /// Forces.
    pub const FORCE: Rgb = Rgb(214, 39, 40);
    /// Carriage, walls, labels.
    pub const FRAME: Rgb = Rgb(110, 110, 110);
    /// Body of the quadruped.
    pub const BODY: Rgb = Rgb(255, 187, 120);
    /// Trajectory.
    pub const TRAIL: Rgb = Rgb(44, 160, 44);
}

/// Metres of arrow per newton of web force.
pub const FORCE_SCALE: f64 = 0.1;

/// The world box of the side view: the limb's reach around the hip, and room above for the
/// carriage.
pub fn limb_box(p: &TowingTankParams) -> ([f64; 2], [f64; 2]) {
    let r = p.limb.thigh_length + p.limb.shank_length;
    ([-1.15 * r, -1.15 * r], [1.15 * r, 0.55 * r])
}

/// The view of a `width × height` picture of the limb of `p`.
pub fn limb_view(p: &TowingTankParams, width: u32, height: u32) -> View {
    let (lo, hi) = limb_box(p);
    View::fit(lo, hi, width, height, MARGIN)
}

/// The side view of frame `f` of the limb of `p`, `width × height` pixels.
pub fn limb_scene(p: &TowingTankParams, f: &LimbFrame, width: u32, height: u32) -> Scene {
    use palette::*;
    let view = limb_view(p, width, height);
    let px_per_m = view.scale;
    let mut s = Scene::new(view, WATER);
    let r = p.limb.thigh_length + p.limb.shank_length;
    // Carriage: a rail above the hip and the mount down to it, with the direction of travel.
    let rail = 0.3 * r;
    s.push(Shape::Polygon {
        points: vec![[-1.1 * r, rail], [1.1 * r, rail], [1.1 * r, rail + 0.06 * r], [-1.1 * r, rail + 0.06 * r]],
        fill: FRAME,
        stroke: None,
    });
    s.push(Shape::Line { points: vec![[0.0, 0.0], [0.0, rail]], width: 3.0, color: FRAME });
    s.push(Shape::Arrow { from: [0.55 * r, 0.45 * r], to: [1.0 * r, 0.45 * r], width: 2.0, color: FRAME });
    s.push(Shape::Text {
        at: [0.55 * r, 0.48 * r],
        text: format!("tow {:.2} m/s", p.carriage.speed),
        size: 11.0,
        color: FRAME,
    });
    let pose = &f.pose;
    let tip = pose.point(p.limb.shank_length);
    // Web strips along the distal shank.
    let strip = p.limb.web_length / f.folds.len().max(1) as f64;
    let root = p.limb.shank_length - p.limb.web_length;
    for (i, phi) in f.folds.iter().enumerate() {
        let (a, b) = (pose.point(root + i as f64 * strip), pose.point(root + (i + 1) as f64 * strip));
        let h = 0.5 * p.limb.web_width * phi.clamp(0.0, 1.0);
        let n = pose.normal;
        s.push(Shape::Polygon {
            points: vec![
                [a[0] + h * n[0], a[1] + h * n[1]],
                [b[0] + h * n[0], b[1] + h * n[1]],
                [b[0] - h * n[0], b[1] - h * n[1]],
                [a[0] - h * n[0], a[1] - h * n[1]],
            ],
            fill: WEB,
            stroke: None,
        });
    }
    s.push(Shape::Line { points: vec![[0.0, 0.0], pose.knee_pos], width: 6.0, color: BONE });
    s.push(Shape::Line { points: vec![pose.knee_pos, tip], width: 4.0, color: BONE });
    s.push(Shape::Disc { centre: [0.0, 0.0], radius: 5.0, color: BONE });
    s.push(Shape::Disc { centre: pose.knee_pos, radius: 4.0, color: BONE });
    // The web's force from the web's middle.
    let mid = pose.point(p.limb.shank_length - 0.5 * p.limb.web_length);
    let to = [mid[0] + FORCE_SCALE * f.force[0], mid[1] + FORCE_SCALE * f.force[1]];
    if (to[0] - mid[0]).hypot(to[1] - mid[1]) * px_per_m > 1.0 {
        s.push(Shape::Arrow { from: mid, to, width: 2.5, color: FORCE });
    }
    let (lo, _) = limb_box(p);
    let label = |k: f64| [lo[0] + 0.03 * r, lo[1] + k * r];
    s.push(Shape::Text { at: label(0.25), text: format!("t = {:.2} s", f.time), size: 12.0, color: BONE });
    s.push(Shape::Text {
        at: label(0.15),
        text: format!("hip {:.0}°  knee {:.0}°", pose.hip.to_degrees(), pose.knee.to_degrees()),
        size: 12.0,
        color: BONE,
    });
    s.push(Shape::Text {
        at: label(0.05),
        text: format!("Fx {:+.3} N  Fz {:+.3} N", f.force[0], f.force[1]),
        size: 12.0,
        color: FORCE,
    });
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// A straight limb at 45° below the horizontal, drawn at 400 × 300: the shank's tip, from
    /// the kinematics by hand, is where the picture has the shank's colour, and one pixel-length
    /// beyond it along the limb is water.
    #[test]
    fn a_known_pose_puts_the_web_tip_at_the_predicted_pixel() {
        let p = TowingTankParams::default();
        let (lt, ls) = (p.limb.thigh_length, p.limb.shank_length);
        let (hip, knee) = (PI / 4.0, PI);
        let pose = LimbPose::new(lt, hip, 0.0, knee, 0.0);
        let frame = LimbFrame { time: 0.0, pose, folds: vec![0.3; p.limb.strips], force: [0.0, 0.0] };
        let (w, h) = (400u32, 300u32);
        let img = limb_scene(&p, &frame, w, h).to_rgb();
        // Straight knee: the shank continues the thigh, tip at (lt + ls)(cos θ, −sin θ).
        let tip = [(lt + ls) * hip.cos(), -(lt + ls) * hip.sin()];
        // The view by hand: the box is ±1.15 r across and from −1.15 r to 0.55 r up, 6 px margin.
        let r = lt + ls;
        let scale = ((f64::from(w) - 12.0) / (2.3 * r)).min((f64::from(h) - 12.0) / (1.7 * r));
        let spare_x = (f64::from(w) - 12.0 - scale * 2.3 * r) / 2.0;
        let spare_y = (f64::from(h) - 12.0 - scale * 1.7 * r) / 2.0;
        let col = 6.0 + spare_x + (tip[0] + 1.15 * r) * scale;
        let row = 6.0 + spare_y + (0.55 * r - tip[1]) * scale;
        let at = |c: f64, r: f64| {
            let (c, r) = (c.floor() as usize, r.floor() as usize);
            let i = (r * w as usize + c) * 3;
            Rgb(img[i], img[i + 1], img[i + 2])
        };
        // Just inside the tip along the shank: bone or web; just beyond it: water.
        let inward = [-hip.cos(), hip.sin()];
        let inside = at(col + 2.0 * inward[0], row - 2.0 * inward[1]);
        assert!(inside == palette::BONE || inside == palette::WEB, "inside the tip: {inside:?}");
        let beyond = at(col - 5.0 * inward[0], row + 5.0 * inward[1]);
        assert_eq!(beyond, palette::WATER, "beyond the tip at ({col:.1}, {row:.1})");
    }

    #[test]
    fn folding_narrows_the_web() {
        let p = TowingTankParams::default();
        let pose = LimbPose::new(p.limb.thigh_length, PI / 3.0, 0.0, 2.5, 0.0);
        let blue = |phi: f64| {
            let f = LimbFrame { time: 0.0, pose, folds: vec![phi; p.limb.strips], force: [0.0, 0.0] };
            limb_scene(&p, &f, 300, 240)
                .to_rgb()
                .chunks_exact(3)
                .filter(|c| Rgb(c[0], c[1], c[2]) == palette::WEB)
                .count()
        };
        let (spread, folded) = (blue(1.0), blue(0.3));
        assert!(folded > 0 && (folded as f64) < 0.5 * spread as f64, "spread {spread} px, folded {folded} px");
    }
}
