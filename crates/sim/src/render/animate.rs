//! Frames as one self-contained animated SVG: every frame is a group shown for its time slot by
//! a discrete SMIL animation of its visibility, looping, which browsers play without plugins or
//! scripts, inline in a page as well as in an `<img>`.

use super::scene::Scene;
use std::fmt::Write;

/// One frame of a sheet: pictures stacked top to bottom (e.g. the quadruped from above and from
/// the side), each with its own view.
pub type Sheet = Vec<Scene>;

/// The animation of `frames` at `fps` frames per second. Every frame must have the same
/// pictures in the same sizes (the first frame's sizes are used).
pub fn animated_svg(frames: &[Sheet], fps: f64) -> String {
    let first = frames.first().map(Vec::as_slice).unwrap_or(&[]);
    let width = first.iter().map(|s| s.view.width).max().unwrap_or(1);
    let height: u32 = first.iter().map(|s| s.view.height).sum::<u32>().max(1);
    let n = frames.len().max(1);
    let dur = n as f64 / fps;
    let mut out = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" viewBox=\"0 0 {width} {height}\">\n"
    );
    let _ = writeln!(out, "<title>safeswim animation: {n} frames at {fps} frames/s, {dur:.2} s, looping</title>");
    for (i, sheet) in frames.iter().enumerate() {
        // Visible from i/n to (i+1)/n of the loop.
        let (a, b) = (i as f64 / n as f64, (i + 1) as f64 / n as f64);
        let (values, times) = match (i, i + 1 == n) {
            (0, true) => ("visible".to_string(), "0".to_string()),
            (0, false) => ("visible;hidden".to_string(), format!("0;{b:.6}")),
            (_, true) => ("hidden;visible".to_string(), format!("0;{a:.6}")),
            _ => ("hidden;visible;hidden".to_string(), format!("0;{a:.6};{b:.6}")),
        };
        let _ = writeln!(out, "<g visibility=\"{}\">", if i == 0 { "visible" } else { "hidden" });
        let _ = writeln!(
            out,
            "<animate attributeName=\"visibility\" values=\"{values}\" keyTimes=\"{times}\" dur=\"{dur:.4}s\" calcMode=\"discrete\" repeatCount=\"indefinite\"/>"
        );
        let mut y = 0;
        for scene in sheet {
            let (w, h) = (scene.view.width, scene.view.height);
            let _ = writeln!(out, "<g transform=\"translate(0,{y})\">");
            let _ = writeln!(out, "<rect width=\"{w}\" height=\"{h}\" fill=\"{}\"/>", scene.background.hex());
            out.push_str(&scene.svg_body());
            out.push_str("</g>\n");
            y += h;
        }
        out.push_str("</g>\n");
    }
    out.push_str("</svg>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::scene::{Rgb, Shape, View};

    fn frame(k: usize) -> Sheet {
        let v = View::fit([0.0, 0.0], [1.0, 1.0], 50, 40, 0.0);
        let mut s = Scene::new(v, Rgb(255, 255, 255));
        s.push(Shape::Disc { centre: [0.1 * k as f64, 0.5], radius: 2.0, color: Rgb(0, 0, 0) });
        vec![s.clone(), s]
    }

    #[test]
    fn every_frame_is_shown_for_its_own_slot_of_the_loop() {
        let frames: Vec<Sheet> = (0..4).map(frame).collect();
        let svg = animated_svg(&frames, 8.0);
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        // Two stacked 50 × 40 pictures.
        assert!(svg.contains("width=\"50\" height=\"80\""));
        assert_eq!(svg.matches("<animate ").count(), 4);
        // 4 frames at 8 frames/s: a 0.5 s loop, frame 2 visible from 0.5 to 0.75 of it.
        assert_eq!(svg.matches("dur=\"0.5000s\"").count(), 4);
        assert!(svg.contains("values=\"hidden;visible;hidden\" keyTimes=\"0;0.500000;0.750000\""));
        assert!(svg.contains("values=\"visible;hidden\" keyTimes=\"0;0.250000\""));
        assert!(svg.contains("values=\"hidden;visible\" keyTimes=\"0;0.750000\""));
        assert_eq!(svg.matches("translate(0,40)").count(), 4);
    }
}
