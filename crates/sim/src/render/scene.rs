//! A small display list in world coordinates (metres), drawn either as SVG or, with
//! `tiny-skia`, as an RGB raster: one description, two outputs, so a frame of a video and a
//! figure of the report show the same thing.

use std::fmt::Write;

/// An opaque colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    /// `#rrggbb`.
    pub fn hex(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }
}

/// A point in world coordinates (m): x to the right, the second coordinate up.
pub type Point = [f64; 2];

/// What a scene is made of. Widths and text sizes are in pixels.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// An open polyline.
    Line {
        /// Vertices.
        points: Vec<Point>,
        /// Stroke width (px).
        width: f64,
        /// Colour.
        color: Rgb,
    },
    /// A closed, filled polygon, optionally outlined.
    Polygon {
        /// Vertices.
        points: Vec<Point>,
        /// Fill colour.
        fill: Rgb,
        /// Outline colour and width (px).
        stroke: Option<(Rgb, f64)>,
    },
    /// A filled disc.
    Disc {
        /// Centre.
        centre: Point,
        /// Radius (px).
        radius: f64,
        /// Colour.
        color: Rgb,
    },
    /// An arrow from `from` to `to` with a head at `to`.
    Arrow {
        /// Tail.
        from: Point,
        /// Head.
        to: Point,
        /// Stroke width (px).
        width: f64,
        /// Colour.
        color: Rgb,
    },
    /// A label, anchored at its left end (SVG only: the raster has no fonts).
    Text {
        /// Anchor.
        at: Point,
        /// Text.
        text: String,
        /// Size (px).
        size: f64,
        /// Colour.
        color: Rgb,
    },
}

/// The margin (px) the pictures of the rigs leave around their world box.
pub const MARGIN: f64 = 6.0;

/// Maps world coordinates onto a `width × height` pixel grid, the second coordinate up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// Pixels per metre.
    pub scale: f64,
    /// World point at the pixel origin's column and the grid's top row.
    pub origin: Point,
    /// Grid size (px).
    pub width: u32,
    /// Grid size (px).
    pub height: u32,
}

impl View {
    /// The largest scale that fits the world box `[lo, hi]` into the grid with `margin`
    /// pixels on every side, centred, the same scale on both axes.
    pub fn fit(lo: Point, hi: Point, width: u32, height: u32, margin: f64) -> Self {
        let (w, h) = (f64::from(width) - 2.0 * margin, f64::from(height) - 2.0 * margin);
        let scale = (w / (hi[0] - lo[0])).min(h / (hi[1] - lo[1]));
        // Centre the box: spare pixels split evenly.
        let spare_x = (w - scale * (hi[0] - lo[0])) / 2.0;
        let spare_y = (h - scale * (hi[1] - lo[1])) / 2.0;
        View { scale, origin: [lo[0] - (margin + spare_x) / scale, hi[1] + (margin + spare_y) / scale], width, height }
    }

    /// Pixel coordinates (column, row from the top) of the world point `p`.
    #[inline]
    pub fn px(&self, p: Point) -> [f64; 2] {
        [(p[0] - self.origin[0]) * self.scale, (self.origin[1] - p[1]) * self.scale]
    }
}

/// A picture: a view, a background and shapes drawn in order.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// The mapping to pixels.
    pub view: View,
    /// Background.
    pub background: Rgb,
    /// Shapes, back to front.
    pub shapes: Vec<Shape>,
}

/// The two barbs of an arrow head at `to`, in pixels, for a shaft from `from`.
fn barbs(from: [f64; 2], to: [f64; 2], width: f64) -> Option<[[f64; 2]; 2]> {
    let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
    let len = dx.hypot(dy);
    if len < 1e-9 {
        return None;
    }
    let size = (4.0 * width).max(6.0).min(0.5 * len);
    let (ux, uy) = (dx / len, dy / len);
    let back = [to[0] - size * ux, to[1] - size * uy];
    let side = 0.5 * size;
    Some([[back[0] - side * uy, back[1] + side * ux], [back[0] + side * uy, back[1] - side * ux]])
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

impl Scene {
    /// An empty scene.
    pub fn new(view: View, background: Rgb) -> Self {
        Scene { view, background, shapes: Vec::new() }
    }

    /// Adds a shape.
    pub fn push(&mut self, s: Shape) {
        self.shapes.push(s);
    }

    /// The SVG elements of the shapes (no `<svg>` wrapper), for composing animations.
    pub fn svg_body(&self) -> String {
        let v = &self.view;
        let pts = |ps: &[Point]| {
            ps.iter().map(|p| v.px(*p)).map(|[x, y]| format!("{x:.1},{y:.1}")).collect::<Vec<_>>().join(" ")
        };
        let mut out = String::new();
        for s in &self.shapes {
            match s {
                Shape::Line { points, width, color } => {
                    let _ = writeln!(
                        out,
                        r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="{width:.1}" stroke-linecap="round" stroke-linejoin="round"/>"#,
                        pts(points),
                        color.hex()
                    );
                }
                Shape::Polygon { points, fill, stroke } => {
                    let outline = match stroke {
                        Some((c, w)) => format!(r#" stroke="{}" stroke-width="{w:.1}""#, c.hex()),
                        None => String::new(),
                    };
                    let _ = writeln!(out, r#"<polygon points="{}" fill="{}"{outline}/>"#, pts(points), fill.hex());
                }
                Shape::Disc { centre, radius, color } => {
                    let [x, y] = v.px(*centre);
                    let _ =
                        writeln!(out, r#"<circle cx="{x:.1}" cy="{y:.1}" r="{radius:.1}" fill="{}"/>"#, color.hex());
                }
                Shape::Arrow { from, to, width, color } => {
                    let (a, b) = (v.px(*from), v.px(*to));
                    let c = color.hex();
                    let _ = writeln!(
                        out,
                        r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{c}" stroke-width="{width:.1}" stroke-linecap="round"/>"#,
                        a[0], a[1], b[0], b[1]
                    );
                    if let Some([l, r]) = barbs(a, b, *width) {
                        let _ = writeln!(
                            out,
                            r#"<polygon points="{:.1},{:.1} {:.1},{:.1} {:.1},{:.1}" fill="{c}"/>"#,
                            b[0], b[1], l[0], l[1], r[0], r[1]
                        );
                    }
                }
                Shape::Text { at, text, size, color } => {
                    let [x, y] = v.px(*at);
                    let _ = writeln!(
                        out,
                        r#"<text x="{x:.1}" y="{y:.1}" font-family="sans-serif" font-size="{size:.1}" fill="{}">{}</text>"#,
                        color.hex(),
                        escape(text)
                    );
                }
            }
        }
        out
    }

    /// The scene as a standalone SVG document.
    pub fn to_svg(&self) -> String {
        let (w, h) = (self.view.width, self.view.height);
        format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\">\n<rect width=\"{w}\" height=\"{h}\" fill=\"{}\"/>\n{}</svg>\n",
            self.background.hex(),
            self.svg_body()
        )
    }

    /// The scene rasterised, anti-aliased: `height × width × 3` bytes, row-major, RGB. Text is
    /// left out.
    pub fn to_rgb(&self) -> Vec<u8> {
        use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Stroke, Transform};
        let v = &self.view;
        let mut pix = Pixmap::new(v.width.max(1), v.height.max(1)).expect("a non-empty grid");
        let bg = self.background;
        pix.fill(Color::from_rgba8(bg.0, bg.1, bg.2, 255));
        let paint = |c: Rgb| {
            let mut p = Paint::default();
            p.set_color_rgba8(c.0, c.1, c.2, 255);
            p.anti_alias = true;
            p
        };
        let path = |ps: &[[f64; 2]], close: bool| {
            let mut pb = PathBuilder::new();
            let mut it = ps.iter();
            let first = it.next()?;
            pb.move_to(first[0] as f32, first[1] as f32);
            for p in it {
                pb.line_to(p[0] as f32, p[1] as f32);
            }
            if close {
                pb.close();
            }
            pb.finish()
        };
        let stroke = |w: f64| {
            let mut s = Stroke { width: w as f32, ..Stroke::default() };
            s.line_cap = tiny_skia::LineCap::Round;
            s.line_join = tiny_skia::LineJoin::Round;
            s
        };
        let t = Transform::identity();
        for s in &self.shapes {
            match s {
                Shape::Line { points, width, color } => {
                    let ps: Vec<[f64; 2]> = points.iter().map(|p| v.px(*p)).collect();
                    if let Some(p) = path(&ps, false) {
                        pix.stroke_path(&p, &paint(*color), &stroke(*width), t, None);
                    }
                }
                Shape::Polygon { points, fill, stroke: outline } => {
                    let ps: Vec<[f64; 2]> = points.iter().map(|p| v.px(*p)).collect();
                    if let Some(p) = path(&ps, true) {
                        pix.fill_path(&p, &paint(*fill), FillRule::Winding, t, None);
                        if let Some((c, w)) = outline {
                            pix.stroke_path(&p, &paint(*c), &stroke(*w), t, None);
                        }
                    }
                }
                Shape::Disc { centre, radius, color } => {
                    let [x, y] = v.px(*centre);
                    if let Some(p) = PathBuilder::from_circle(x as f32, y as f32, *radius as f32) {
                        pix.fill_path(&p, &paint(*color), FillRule::Winding, t, None);
                    }
                }
                Shape::Arrow { from, to, width, color } => {
                    let (a, b) = (v.px(*from), v.px(*to));
                    if let Some(p) = path(&[a, b], false) {
                        pix.stroke_path(&p, &paint(*color), &stroke(*width), t, None);
                    }
                    if let Some([l, r]) = barbs(a, b, *width) {
                        if let Some(p) = path(&[b, l, r], true) {
                            pix.fill_path(&p, &paint(*color), FillRule::Winding, t, None);
                        }
                    }
                }
                Shape::Text { .. } => {}
            }
        }
        // Opaque background: premultiplied RGBA is plain RGBA here.
        pix.data().chunks_exact(4).flat_map(|px| [px[0], px[1], px[2]]).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_view_fits_the_box_centred_with_the_second_axis_up() {
        let close = |a: [f64; 2], b: [f64; 2]| {
            assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9, "{a:?} vs {b:?}")
        };
        let v = View::fit([-1.0, -1.0], [1.0, 0.0], 220, 120, 10.0);
        // 200 px for 2 m across, 100 px for 1 m up: 100 px/m, no spare.
        assert_eq!(v.scale, 100.0);
        close(v.px([-1.0, 0.0]), [10.0, 10.0]);
        close(v.px([1.0, -1.0]), [210.0, 110.0]);
        // A wider grid centres the box horizontally.
        let w = View::fit([-1.0, -1.0], [1.0, 0.0], 420, 120, 10.0);
        close(w.px([0.0, -0.5]), [210.0, 60.0]);
    }

    #[test]
    fn a_disc_lands_on_its_pixel_in_both_outputs() {
        let view = View::fit([0.0, 0.0], [1.0, 1.0], 100, 100, 0.0);
        let mut s = Scene::new(view, Rgb(255, 255, 255));
        s.push(Shape::Disc { centre: [0.25, 0.75], radius: 3.0, color: Rgb(255, 0, 0) });
        let rgb = s.to_rgb();
        assert_eq!(rgb.len(), 100 * 100 * 3);
        // World (0.25, 0.75) is column 25, row 25 (0.25 m below the top).
        let at = |c: usize, r: usize| &rgb[(r * 100 + c) * 3..(r * 100 + c) * 3 + 3];
        assert_eq!(at(25, 25), [255, 0, 0]);
        assert_eq!(at(75, 75), [255, 255, 255]);
        assert!(s.to_svg().contains(r##"<circle cx="25.0" cy="25.0" r="3.0" fill="#ff0000"/>"##));
    }
}
