//! SVG line plots for run outputs (plotters, SVG backend: no system fonts needed).

use crate::error::{Context, LabError, Result};
use crate::method::Method;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use safeswim_core::io::write_atomic;
use safeswim_learn::preset::Preset;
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

/// The classic Tableau 10 qualitative palette (Maureen Stone, Tableau Software; also
/// matplotlib's `tab10` and d3's `schemeCategory10`): ten hues told apart on white. Paul Tol's
/// schemes and Okabe–Ito are safer for colour-blind readers but hold 7–9 colours, fewer than
/// the ten series a report's robustness curves draw (every preset and the randomised variant).
/// Its first six are this module's earlier six-colour cycle, in the same order, so figures that
/// pick a fixed slot (training curves, calibration) keep their colours. Per-method figures take
/// theirs from [`method_color`] and [`method_colors`].
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),  // blue
    RGBColor(214, 39, 40),   // red
    RGBColor(44, 160, 44),   // green
    RGBColor(255, 127, 14),  // orange
    RGBColor(148, 103, 189), // purple
    RGBColor(127, 127, 127), // grey
    RGBColor(140, 86, 75),   // brown
    RGBColor(227, 119, 194), // pink
    RGBColor(188, 189, 34),  // olive
    RGBColor(23, 190, 207),  // cyan
];

/// `m`'s slot in [`PALETTE`], one per method. An exhaustive match, so a new preset does not
/// compile until it is given a colour; the tests check that no two methods share one.
const fn slot(m: Method) -> usize {
    match m {
        Method::Trained(Preset::AcppoPid) => 0,
        Method::Trained(Preset::Ppo) => 1,
        Method::Trained(Preset::CppoPid) => 2,
        Method::Trained(Preset::PpoPenalty) => 3,
        Method::Trained(Preset::CppoPidH) => 4,
        // Grey for the one method that is not learned.
        Method::Bf => 5,
        Method::Trained(Preset::AcppoPidNoCycle) => 6,
        Method::Trained(Preset::AcppoPidNoAsym) => 7,
        Method::Trained(Preset::AcppoPidNoIl) => 8,
    }
}

// Every method's slot is in the palette: a palette cut shorter than the methods fails to
// compile instead of wrapping colours round.
const _: () = {
    let mut i = 0;
    while i < Preset::ALL.len() {
        assert!(slot(Method::Trained(Preset::ALL[i])) < PALETTE.len(), "a preset has no colour in PALETTE");
        i += 1;
    }
    assert!(slot(Method::Bf) < PALETTE.len(), "BF has no colour in PALETTE");
};

/// The colour of method `m` in every figure, so a method reads the same across a report.
pub fn method_color(m: Method) -> RGBColor {
    PALETTE[slot(m)]
}

/// A figure with more series than [`PALETTE`] has colours: drawing it would give two series
/// one colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("a figure of {series} series needs {series} distinct colours, but the palette has {colours}")]
pub struct TooManySeries {
    /// Series the figure would draw.
    pub series: usize,
    /// Colours in the palette.
    pub colours: usize,
}

impl From<TooManySeries> for LabError {
    fn from(e: TooManySeries) -> Self {
        LabError::invalid(e)
    }
}

/// One colour per series of a per-method figure, named by `names`, distinct names getting
/// distinct colours. A name that is a [`Method`] (`acppo-pid`, `bf`, …) gets its
/// [`method_color`]; any other (a caller's label, such as a variant of a method) gets the first
/// colour no method owns, then those of methods the figure does not show, so such a label keeps
/// its colour across figures that show the same methods. [`TooManySeries`] when the colours run
/// out.
pub fn method_colors<S: AsRef<str>>(names: &[S]) -> std::result::Result<Vec<RGBColor>, TooManySeries> {
    let methods: Vec<Option<Method>> = names.iter().map(|n| n.as_ref().parse().ok()).collect();
    let owned: Vec<usize> = Preset::ALL.into_iter().map(Method::Trained).chain([Method::Bf]).map(slot).collect();
    let shown: Vec<usize> = methods.iter().flatten().map(|&m| slot(m)).collect();
    let mut free = (0..PALETTE.len())
        .filter(|s| !owned.contains(s))
        .chain((0..PALETTE.len()).filter(|s| owned.contains(s) && !shown.contains(s)));
    let mut others: Vec<(&str, usize)> = Vec::new();
    let mut out = Vec::with_capacity(names.len());
    for (name, method) in names.iter().zip(&methods) {
        let s = match method {
            Some(m) => slot(*m),
            None => match others.iter().find(|(n, _)| *n == name.as_ref()) {
                Some(&(_, s)) => s,
                None => {
                    let s = free.next().ok_or_else(|| too_many(names))?;
                    others.push((name.as_ref(), s));
                    s
                }
            },
        };
        out.push(PALETTE[s]);
    }
    Ok(out)
}

/// The failure of [`method_colors`] for `names`, counting each name once.
fn too_many<S: AsRef<str>>(names: &[S]) -> TooManySeries {
    let mut distinct: Vec<&str> = names.iter().map(AsRef::as_ref).collect();
    distinct.sort_unstable();
    distinct.dedup();
    TooManySeries { series: distinct.len(), colours: PALETTE.len() }
}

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
    /// Legend text; empty for no legend entry (bars told apart by their category alone).
    pub label: String,
    /// Bar colour, and the legend's swatch.
    pub color: RGBColor,
    /// Per category, that bar's colour in place of `color`, such as the method the category
    /// is; empty for every bar in `color`.
    pub bar_colors: Vec<RGBColor>,
    /// Fill opacity in (0, 1]: series that share their bars' colours tell apart by it.
    pub opacity: f64,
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
            let (color, opacity) = (s.color, s.opacity);
            // (centre, value, error, colour) per bar.
            let bars: Vec<(f64, f64, f64, RGBColor)> = s
                .values
                .iter()
                .enumerate()
                .filter_map(|(i, v)| {
                    let c = s.bar_colors.get(i).copied().unwrap_or(color);
                    v.map(|(v, e)| (i as f64 - 0.4 + (j as f64 + 0.5) * width, v, e.abs(), c))
                })
                .collect();
            let rect = |&(c, v, _, _): &(f64, f64, f64, RGBColor)| [(c - 0.45 * width, 0.0), (c + 0.45 * width, v)];
            let drawn = chart
                .draw_series(bars.iter().map(|b| Rectangle::new(rect(b), b.3.mix(opacity).filled())))
                .map_err(drawing)?;
            if !s.label.is_empty() {
                drawn
                    .label(s.label.as_str())
                    .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], color.mix(opacity).filled()));
            }
            // A full-colour outline keeps a light fill readable on white.
            chart.draw_series(bars.iter().map(|b| Rectangle::new(rect(b), b.3.stroke_width(1)))).map_err(drawing)?;
            chart
                .draw_series(
                    bars.iter()
                        .filter(|b| b.2 > 0.0)
                        .map(|&(c, v, e, _)| PathElement::new(vec![(c, v - e), (c, v + e)], BLACK.stroke_width(1))),
                )
                .map_err(drawing)?;
        }
        if panel.series.iter().any(|s| !s.label.is_empty()) {
            draw_legend(&mut chart)?;
        }
        Ok(())
    })
}

/// A failure of the SVG backend: the file could not be drawn or written.
fn drawing(e: impl std::fmt::Display) -> LabError {
    LabError::Io(std::io::Error::other(format!("drawing the plot: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::ErrorKind;
    use std::collections::BTreeSet;

    /// Every method a report can hold: the learner's presets and BF.
    fn every_method() -> Vec<Method> {
        Preset::ALL.into_iter().map(Method::Trained).chain([Method::Bf]).collect()
    }

    /// Every method's name and a label that is none (the reproduction's randomised variant).
    fn fullest_figure() -> Vec<String> {
        every_method().iter().map(|m| m.name().to_string()).chain(["acppo-pid+dr".to_string()]).collect()
    }

    fn hex(c: RGBColor) -> String {
        format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
    }

    /// The values of `attr` on every `<tag …>` element of `svg` whose attributes hold `with`
    /// (series lines are 2 px wide, the axes 1 px).
    fn attrs(svg: &str, tag: &str, attr: &str, with: &str) -> BTreeSet<String> {
        let key = format!(" {attr}=\"");
        svg.split(&format!("<{tag} "))
            .skip(1)
            .filter_map(|el| {
                let el = format!(" {}", &el[..el.find('>').unwrap_or(el.len())]);
                if !el.contains(with) {
                    return None;
                }
                let at = el.find(&key)? + key.len();
                Some(el[at..at + el[at..].find('"')?].to_string())
            })
            .collect()
    }

    #[test]
    fn methods_keep_their_colour_and_other_labels_take_free_ones() {
        let names = fullest_figure();
        let colors = method_colors(&names).unwrap();
        let distinct: BTreeSet<String> = colors.iter().map(|&c| hex(c)).collect();
        assert_eq!(distinct.len(), names.len());
        let own: Vec<RGBColor> = every_method().into_iter().map(method_color).collect();
        assert_eq!(colors[..own.len()], own[..]);
        // The label takes the colour no method owns, so it never looks like a method.
        assert!(!own.contains(&colors[own.len()]));
        // A method's colour does not depend on what else the figure shows, or in what order.
        let (bf, ppo) = (Method::Bf, Method::Trained(Preset::Ppo));
        assert_eq!(method_colors(&["bf", "ppo"]).unwrap(), [method_color(bf), method_color(ppo)]);
        assert_eq!(method_colors(&["ppo", "bf"]).unwrap(), [method_color(ppo), method_color(bf)]);
        // Past the free colours, labels take those of methods the figure does not show; a
        // repeated label keeps its colour.
        let c = method_colors(&["ppo", "a", "b", "a"]).unwrap();
        assert_eq!((c[0], c[1], c[3]), (method_color(ppo), colors[own.len()], c[1]));
        assert!(c[2] != c[0] && c[2] != c[1] && own.contains(&c[2]));
    }

    #[test]
    fn a_figure_with_more_series_than_colours_is_refused() {
        let mut names = fullest_figure();
        names.push("another".into());
        assert_eq!(method_colors(&names), Err(TooManySeries { series: 11, colours: PALETTE.len() }));
        let labels: Vec<String> = (0..=PALETTE.len()).map(|i| format!("run {i}")).collect();
        assert!(method_colors(&labels[..PALETTE.len()]).is_ok());
        let e = method_colors(&labels).unwrap_err();
        assert_eq!(e.series, PALETTE.len() + 1);
        assert_eq!(LabError::from(e).kind(), ErrorKind::Invalid);
    }

    #[test]
    fn the_svg_draws_each_series_in_its_own_colour() {
        const WIDE: &str = "stroke-width=\"2\"";
        let dir = tempfile::tempdir().unwrap();
        let names = fullest_figure();
        let colors = method_colors(&names).unwrap();
        let want: BTreeSet<String> = colors.iter().map(|&c| hex(c)).collect();
        let grey = hex(RGBColor(110, 110, 110));
        let line = |i: usize| (0..5).map(|x| (x as f64, (i * x) as f64)).collect::<Vec<_>>();

        let series: Vec<Series> = names
            .iter()
            .zip(&colors)
            .enumerate()
            .map(|(i, (n, &color))| Series { label: n.clone(), color, points: line(i) })
            .collect();
        let path = dir.path().join("lines.svg");
        write_panels(&path, "x", &[Panel { title: "t".into(), y_label: "y".into(), series }]).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        assert_eq!(attrs(&svg, "polyline", "stroke", WIDE), want);

        let series: Vec<BandSeries> = names
            .iter()
            .zip(&colors)
            .enumerate()
            .map(|(i, (n, &color))| BandSeries {
                label: n.clone(),
                color,
                points: line(i).into_iter().map(|(x, y)| (x, y, y - 1.0, y + 1.0)).collect(),
            })
            .collect();
        let path = dir.path().join("bands.svg");
        let panel = BandPanel { title: "t".into(), y_label: "y".into(), series, references: vec![("d".into(), 2.0)] };
        write_band_panels(&path, "x", &[panel]).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        let mut with_reference = want.clone();
        with_reference.insert(grey.clone());
        assert_eq!(attrs(&svg, "polyline", "stroke", WIDE), with_reference);
        assert_eq!(attrs(&svg, "polygon", "fill", ""), want);

        let series: Vec<Series> = names
            .iter()
            .zip(&colors)
            .enumerate()
            .map(|(i, (n, &color))| Series { label: n.clone(), color, points: vec![(i as f64, 1.0), (i as f64, 2.0)] })
            .collect();
        let path = dir.path().join("scatter.svg");
        write_scatter(&path, "t", "x", "y", &series, Some(("d", 0.5))).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        assert_eq!(attrs(&svg, "circle", "fill", ""), want);
        assert_eq!(attrs(&svg, "polyline", "stroke", WIDE), BTreeSet::from([grey]));

        let bars = |label: &str, opacity: f64| BarSeries {
            label: label.into(),
            color: RGBColor(64, 64, 64),
            bar_colors: colors.clone(),
            opacity,
            values: (0..names.len()).map(|i| Some((1.0 + i as f64, 0.2))).collect(),
        };
        let path = dir.path().join("bars.svg");
        let panel = BarPanel {
            title: "t".into(),
            y_label: "y".into(),
            categories: names.clone(),
            series: vec![bars("gait 1", 0.9), bars("gait 2", 0.3)],
        };
        write_bar_panels(&path, &[panel]).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        let mut with_swatch = want.clone();
        with_swatch.insert(hex(RGBColor(64, 64, 64)));
        let fills = attrs(&svg, "rect", "fill", "");
        assert!(with_swatch.is_subset(&fills), "{fills:?}");
        assert!(want.is_subset(&attrs(&svg, "rect", "stroke", "")));
    }
}
