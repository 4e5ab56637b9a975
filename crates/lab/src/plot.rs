//! SVG line plots for run outputs (plotters, SVG backend: no system fonts needed).

use crate::error::{Context, LabError, Result};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use safeswim_core::io::write_atomic;
use std::ops::Range;
use std::path::Path;

/// One line of a panel.
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Line colour.
    pub color: RGBColor,
    /// (x, y) points in order.
    pub points: Vec<(f64, f64)>,
}

/// One stacked panel of a figure.
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// Y axis label.
    pub y_label: String,
    /// Lines drawn in this panel.
    pub series: Vec<Series>,
}

/// A colour cycle that reads well on white.
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(127, 127, 127),
];

fn bounds(points: impl Iterator<Item = (f64, f64)>) -> Option<((f64, f64), (f64, f64))> {
    let mut b: Option<((f64, f64), (f64, f64))> = None;
    for (x, y) in points.filter(|(x, y)| x.is_finite() && y.is_finite()) {
        b = Some(match b {
            None => ((x, x), (y, y)),
            Some(((x0, x1), (y0, y1))) => ((x0.min(x), x1.max(x)), (y0.min(y), y1.max(y))),
        });
    }
    b
}

fn padded(lo: f64, hi: f64) -> (f64, f64) {
    let span = (hi - lo).abs().max(1e-9);
    (lo - 0.05 * span, hi + 0.05 * span)
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;
type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draws one panel per item into an SVG of stacked `panel_height`-pixel panels and writes it
/// atomically.
fn render<P>(
    path: &Path,
    panels: &[P],
    panel_height: u32,
    mut draw: impl FnMut(&Area, &P) -> Result<()>,
) -> Result<()> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1000, panel_height * panels.len() as u32)).into_drawing_area();
        root.fill(&WHITE).map_err(drawing)?;
        for (area, panel) in root.split_evenly((panels.len(), 1)).iter().zip(panels) {
            draw(area, panel)?;
        }
        root.present().map_err(drawing)?;
    }
    write_atomic(path, svg.as_bytes()).with_context(|| format!("writing plot {}", path.display()))
}

/// A captioned panel with room for axis labels, over `x` × `y`.
fn panel_chart<'a, 'b: 'a>(area: &'a Area<'b>, title: &str, x: Range<f64>, y: Range<f64>) -> Result<Chart<'a, 'b>> {
    ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(x, y)
        .map_err(drawing)
}

/// The legend box, upper right.
fn draw_legend<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>) -> Result<()> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(drawing)
}

/// Renders stacked panels sharing the x axis into an SVG file, written atomically.
pub fn write_panels(path: &Path, x_label: &str, panels: &[Panel]) -> Result<()> {
    render(path, panels, 300, |area, panel| {
        let Some(((x0, x1), (y0, y1))) = bounds(panel.series.iter().flat_map(|s| s.points.iter().copied())) else {
            return Ok(());
        };
        let (y0, y1) = padded(y0, y1);
        let mut chart = panel_chart(area, &panel.title, x0..x1.max(x0 + 1e-9), y0..y1)?;
        chart.configure_mesh().x_desc(x_label).y_desc(panel.y_label.as_str()).draw().map_err(drawing)?;
        for s in &panel.series {
            let color = s.color;
            chart
                .draw_series(LineSeries::new(s.points.iter().copied(), color.stroke_width(2)))
                .map_err(drawing)?
                .label(s.label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        }
        draw_legend(&mut chart)?;
        Ok(())
    })
}

/// A line with a shaded band, e.g. the mean of a metric over seeds and its confidence interval.
pub struct BandSeries {
    /// Legend text.
    pub label: String,
    /// Line and band colour.
    pub color: RGBColor,
    /// (x, centre, band low, band high) in order of x.
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// A panel of banded lines, with optional horizontal reference lines (label, y).
pub struct BandPanel {
    /// Panel title.
    pub title: String,
    /// Y axis label.
    pub y_label: String,
    /// The banded lines.
    pub series: Vec<BandSeries>,
    /// Reference lines drawn dashed in grey, such as the cost limit.
    pub references: Vec<(String, f64)>,
}

/// Renders stacked panels of lines with shaded bands into an SVG file, written atomically.
pub fn write_band_panels(path: &Path, x_label: &str, panels: &[BandPanel]) -> Result<()> {
    render(path, panels, 320, |area, panel| {
        let band_points = panel
            .series
            .iter()
            .flat_map(|s| s.points.iter().flat_map(|&(x, _, lo, hi)| [(x, lo), (x, hi)]).collect::<Vec<_>>());
        let Some(((x0, x1), (mut y0, mut y1))) = bounds(band_points) else {
            return Ok(());
        };
        for &(_, r) in &panel.references {
            y0 = y0.min(r);
            y1 = y1.max(r);
        }
        let (y0, y1) = padded(y0, y1);
        let mut chart = panel_chart(area, &panel.title, x0..x1.max(x0 + 1e-9), y0..y1)?;
        chart.configure_mesh().x_desc(x_label).y_desc(panel.y_label.as_str()).draw().map_err(drawing)?;
        for s in &panel.series {
            let mut outline: Vec<(f64, f64)> = s.points.iter().map(|&(x, _, _, hi)| (x, hi)).collect();
            outline.extend(s.points.iter().rev().map(|&(x, _, lo, _)| (x, lo)));
            chart.draw_series(std::iter::once(Polygon::new(outline, s.color.mix(0.18).filled()))).map_err(drawing)?;
        }
        for s in &panel.series {
            let color = s.color;
            chart
                .draw_series(LineSeries::new(s.points.iter().map(|&(x, y, _, _)| (x, y)), color.stroke_width(2)))
                .map_err(drawing)?
                .label(s.label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        }
        for (label, r) in &panel.references {
            let grey = RGBColor(110, 110, 110);
            let dashes = dashed(x0, x1, *r, 60);
            chart
                .draw_series(dashes.into_iter().map(|seg| PathElement::new(seg, grey.stroke_width(2))))
                .map_err(drawing)?
                .label(label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], grey.stroke_width(2)));
        }
        draw_legend(&mut chart)?;
        Ok(())
    })
}

/// Renders one scatter panel (a marker per point, a colour per series) with an optional
/// dashed vertical reference line (label, x), such as the cost limit, into an SVG file.
pub fn write_scatter(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    vertical: Option<(&str, f64)>,
) -> Result<()> {
    render(path, &[()], 520, |area, _| {
        let Some(((mut x0, mut x1), (y0, y1))) = bounds(series.iter().flat_map(|s| s.points.iter().copied())) else {
            return Ok(());
        };
        if let Some((_, x)) = vertical {
            x0 = x0.min(x);
            x1 = x1.max(x);
        }
        let ((x0, x1), (y0, y1)) = (padded(x0, x1), padded(y0, y1));
        let mut chart = panel_chart(area, title, x0..x1, y0..y1)?;
        chart.configure_mesh().x_desc(x_label).y_desc(y_label).draw().map_err(drawing)?;
        for s in series {
            let color = s.color;
            chart
                .draw_series(s.points.iter().map(|&p| Circle::new(p, 5, color.filled())))
                .map_err(drawing)?
                .label(s.label.as_str())
                .legend(move |(x, y)| Circle::new((x + 10, y), 5, color.filled()));
        }
        if let Some((label, x)) = vertical {
            let grey = RGBColor(110, 110, 110);
            let n = 40;
            let step = (y1 - y0) / (2 * n) as f64;
            let dashes: Vec<Vec<(f64, f64)>> = (0..n)
                .map(|i| vec![(x, y0 + 2.0 * i as f64 * step), (x, y0 + (2.0 * i as f64 + 1.0) * step)])
                .collect();
            chart
                .draw_series(dashes.into_iter().map(|seg| PathElement::new(seg, grey.stroke_width(2))))
                .map_err(drawing)?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], grey.stroke_width(2)));
        }
        draw_legend(&mut chart)?;
        Ok(())
    })
}

/// `n` dash segments of a horizontal line at `y` from `x0` to `x1`.
fn dashed(x0: f64, x1: f64, y: f64, n: usize) -> Vec<Vec<(f64, f64)>> {
    let step = (x1 - x0) / (2 * n) as f64;
    (0..n).map(|i| vec![(x0 + 2.0 * i as f64 * step, y), (x0 + (2.0 * i as f64 + 1.0) * step, y)]).collect()
}

/// One group of bars per category: a bar per series, each with an error bar.
pub struct BarSeries {
    /// Legend text.
    pub label: String,
    /// Bar colour.
    pub color: RGBColor,
    /// (value, error half-width) per category; `None` leaves the slot empty.
    pub values: Vec<Option<(f64, f64)>>,
}

/// A panel of grouped bars.
pub struct BarPanel {
    /// Panel title.
    pub title: String,
    /// Y axis label.
    pub y_label: String,
    /// Category names along x.
    pub categories: Vec<String>,
    /// One bar per category per series.
    pub series: Vec<BarSeries>,
}

/// Renders stacked panels of grouped bars with error bars into an SVG file, written atomically.
pub fn write_bar_panels(path: &Path, panels: &[BarPanel]) -> Result<()> {
    render(path, panels, 320, |area, panel| {
        let n = panel.categories.len();
        let tops = panel.series.iter().flat_map(|s| s.values.iter().flatten().map(|&(v, e)| (0.0, v + e.abs())));
        let lows = panel.series.iter().flat_map(|s| s.values.iter().flatten().map(|&(v, e)| (0.0, v - e.abs())));
        let Some((_, (y0, y1))) = bounds(tops.chain(lows).chain(std::iter::once((0.0, 0.0)))) else {
            return Ok(());
        };
        let (y0, y1) = padded(y0, y1);
        let names = panel.categories.clone();
        let label_of = move |x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < names.len() {
                names[i as usize].clone()
            } else {
                String::new()
            }
        };
        let mut chart = panel_chart(area, &panel.title, -0.5..(n as f64 - 0.5), y0..y1)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n.max(1))
            .x_label_formatter(&label_of)
            .y_desc(panel.y_label.as_str())
            .draw()
            .map_err(drawing)?;
        let k = panel.series.len().max(1) as f64;
        let width = 0.8 / k;
        for (j, s) in panel.series.iter().enumerate() {
            let color = s.color;
            let bars: Vec<(f64, f64, f64)> = s
                .values
                .iter()
                .enumerate()
                .filter_map(|(i, v)| v.map(|(v, e)| (i as f64 - 0.4 + (j as f64 + 0.5) * width, v, e.abs())))
                .collect();
            chart
                .draw_series(bars.iter().map(|&(c, v, _)| {
                    Rectangle::new([(c - 0.45 * width, 0.0), (c + 0.45 * width, v)], color.mix(0.85).filled())
                }))
                .map_err(drawing)?
                .label(s.label.as_str())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], color.filled()));
            chart
                .draw_series(
                    bars.iter()
                        .filter(|b| b.2 > 0.0)
                        .map(|&(c, v, e)| PathElement::new(vec![(c, v - e), (c, v + e)], BLACK.stroke_width(1))),
                )
                .map_err(drawing)?;
        }
        draw_legend(&mut chart)?;
        Ok(())
    })
}

/// A failure of the SVG backend: the file could not be drawn or written.
fn drawing(e: impl std::fmt::Display) -> LabError {
    LabError::Io(std::io::Error::other(format!("drawing the plot: {e}")))
}
