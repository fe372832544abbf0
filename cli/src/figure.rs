//! The one renderer behind every figure the project writes ([`crate::output::svg`] panels
//! and [`crate::plot::Chart`]): tick labels, sub-pixel drawing, the legend band and the
//! clipped axis for a runaway curve live here, so every plot gets them.
//!
//! - **Tick labels** are formatted from the ticks plotters actually draws, with the fewest
//!   decimals that represent every tick ([`linear_tick_labels`], [`log_tick_label`]): no float
//!   noise such as `0.30000000000000004`; the left label area is as wide as the widest label.
//! - **Sub-pixel drawing**: plotters' SVG backend writes integer coordinates, so the figure
//!   is drawn [`SCALE`] times larger and the SVG keeps its nominal size with a `viewBox`
//!   (coordinates at 1/`SCALE` px: smooth curves are not staircases).
//! - **Legends** sit in a band between the title and the plotting area, never on the data.
//! - **Runaway curves** ([`runaway`]): on a linear y axis, a curve that starts within the
//!   others' range and then leaves it by far (the zero-order divergence of Fig. 4) gets the
//!   y axis clipped to the others' range, and the legend band says so.

use plotters::coord::Shift;
use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Drawing scale: the SVG is drawn this many times larger than its nominal size and shown
/// at that size through its `viewBox`, so coordinates have 1/`SCALE` px resolution.
pub const SCALE: u32 = 4;

/// Tick labels per axis (plotters' bold key points).
const TICKS: usize = 11;

/// How a curve is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// Solid line, 2 px.
    Solid,
    /// Dashed line, 2 px.
    Dashed,
    /// Short dashes, 1 px.
    Dotted,
    /// Filled circles, no line.
    Markers,
    /// Larger filled circles ringed in black, no line: a point singled out.
    Highlight,
    /// A dashed vertical line across the whole plot at the x of the curve's first point
    /// (its y is ignored, e.g. NaN): an event such as the time a run diverged. Not data:
    /// it sets no range and is never the runaway curve.
    VerticalMarker,
}

/// One curve of a [`Spec`].
#[derive(Clone, Debug)]
pub struct Curve<'a> {
    /// Legend entry (`None`: not in the legend).
    pub label: Option<&'a str>,
    /// Points (x, y), drawn in order; non-finite points are skipped.
    pub points: &'a [(f64, f64)],
    /// Colour.
    pub color: RGBColor,
    /// Stroke.
    pub style: Style,
}

/// One plot: title, axes, curves and the data ranges.
#[derive(Clone, Debug)]
pub struct Spec<'a> {
    /// Title above the plot.
    pub title: &'a str,
    /// x-axis label.
    pub x_label: &'a str,
    /// y-axis label.
    pub y_label: &'a str,
    /// Curves.
    pub curves: Vec<Curve<'a>>,
    /// Logarithmic axes (x, y).
    pub log: (bool, bool),
    /// x range.
    pub x: (f64, f64),
    /// y range (narrowed by [`runaway`] clipping on a linear axis).
    pub y: (f64, f64),
}

/// Labels for the ticks `ticks` of a linear axis: the fewest decimals (at most 12) that
/// give every tick to within a thousandth of the tick spacing, in scientific notation
/// when the values are very large or very small.
pub fn linear_tick_labels(ticks: &[f64]) -> Vec<String> {
    let finite: Vec<f64> = ticks.iter().copied().filter(|v| v.is_finite()).collect();
    let step = finite
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .filter(|d| *d > 0.0)
        .fold(f64::INFINITY, f64::min);
    let max_abs = finite.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let step = if step.is_finite() {
        step
    } else {
        max_abs.max(1.0)
    };
    let scientific = max_abs >= 1e5 || (max_abs > 0.0 && max_abs < 1e-3);
    // One number of decimals for the whole axis: the fewest that give every tick.
    let d = (0..=12)
        .find(|&d| {
            let s = 10f64.powi(d);
            finite
                .iter()
                .all(|&t| ((t * s).round() / s - t).abs() < 1e-3 * step)
        })
        .unwrap_or(12) as usize;
    ticks
        .iter()
        .map(|&v| {
            if !v.is_finite() {
                return format!("{v}");
            }
            if v.abs() < 1e-6 * step {
                return "0".to_owned();
            }
            if scientific {
                let digits = (v.abs().log10().floor() - step.log10().floor()).clamp(0.0, 3.0);
                return format!("{v:.*e}", digits as usize);
            }
            let text = format!("{v:.d$}");
            if text
                .trim_start_matches('-')
                .chars()
                .all(|c| c == '0' || c == '.')
            {
                "0".to_owned()
            } else {
                text
            }
        })
        .collect()
}

/// Label of a tick on a logarithmic axis: three significant digits at most, trailing
/// zeros dropped, plain between 1e-3 and 1e4, else scientific (`2.5e-6`).
pub fn log_tick_label(v: f64) -> String {
    log_label(v, !(-3.0..4.0).contains(&v.log10().floor()))
}

/// True when a logarithmic axis over `range` has a decade outside 1e-3 … 1e3: then all its
/// labels are scientific, so one axis never mixes `0.01` with `1e-5`.
fn log_axis_scientific((lo, hi): (f64, f64)) -> bool {
    let (a, b) = (lo.log10().ceil(), hi.log10().floor());
    !(a.is_finite() && b.is_finite()) || a.min(b) < -3.0 || a.max(b) >= 4.0
}

/// [`log_tick_label`] with the notation chosen by the caller.
fn log_label(v: f64, scientific: bool) -> String {
    if !(v.is_finite() && v > 0.0) {
        return format!("{v}");
    }
    let e = v.log10().floor();
    if !scientific {
        let d = (2.0 - e).max(0.0) as usize;
        let text = format!("{v:.d$}");
        if text.contains('.') {
            text.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            text
        }
    } else {
        let text = format!("{v:.2e}");
        match text.split_once('e') {
            Some((m, x)) if m.contains('.') => {
                format!("{}e{x}", m.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => text,
        }
    }
}

/// A logarithmic axis range widened to whole decades, so that the lowest and highest
/// points lie inside the labelled range and every log axis has at least two labels.
pub fn decades((lo, hi): (f64, f64)) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi >= lo) {
        return (lo, hi);
    }
    // The decade of a bound within a hair of 10^k is k: a range this function returned
    // (its ends 1e-9 beyond whole decades) comes back unchanged rather than a decade wider.
    let (a, mut b) = ((lo.log10() + 1e-8).floor(), (hi.log10() - 1e-8).ceil());
    if b <= a {
        b = a + 1.0;
    }
    // A hair wider than the decades, so that the decade ticks themselves (computed by
    // plotters, not bit for bit 10^k) fall inside the range and are labelled.
    (10f64.powf(a) * (1.0 - 1e-9), 10f64.powf(b) * (1.0 + 1e-9))
}

/// The label of the tick `v` of a log axis over `range` (whole decades): the decades
/// only, and on an axis of at most two decades also 2× and 5×; empty for the other key
/// points plotters draws, so labels never crowd (`90 100`).
fn log_axis_label(v: f64, range: (f64, f64), scientific: bool) -> String {
    let m = v / 10f64.powf(v.log10().floor());
    let near = |x: f64| (m - x).abs() < 1e-6 * x;
    let span = (range.1 / range.0).log10();
    if near(1.0) || near(10.0) || (span <= 2.0 + 1e-9 && (near(2.0) || near(5.0))) {
        log_label(v, scientific)
    } else {
        String::new()
    }
}

/// The labels plotters will draw on a linear axis over `range`.
fn linear_axis(range: (f64, f64)) -> (Vec<f64>, Vec<String>) {
    let coord = RangedCoordf64::from(range.0..range.1);
    let ticks = coord.key_points(TICKS);
    let labels = linear_tick_labels(&ticks);
    (ticks, labels)
}

/// The runaway curve of a linear-y plot, if any, and the y window it is clipped to: one
/// curve whose extent is more than 10× the extent of all the others together, while its
/// first tenth (by x) stays within 3× of it. Returns (curve index, clipped y range).
pub fn runaway(curves: &[Curve<'_>], log_y: bool) -> Option<(usize, (f64, f64))> {
    let data: Vec<usize> = (0..curves.len())
        .filter(|&i| curves[i].style != Style::VerticalMarker)
        .collect();
    if log_y || data.len() < 2 {
        return None;
    }
    let extent = |pts: &mut dyn Iterator<Item = f64>| {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in pts.filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        (lo, hi)
    };
    let spans: Vec<(usize, (f64, f64))> = data
        .iter()
        .map(|&i| (i, extent(&mut curves[i].points.iter().map(|p| p.1))))
        .collect();
    let &(k, (klo, khi)) = spans
        .iter()
        .filter(|(_, s)| s.0.is_finite())
        .max_by(|a, b| (a.1.1 - a.1.0).total_cmp(&(b.1.1 - b.1.0)))?;
    let (lo, hi) = extent(
        &mut data
            .iter()
            .filter(|&&i| i != k)
            .flat_map(|&i| curves[i].points.iter().map(|p| p.1)),
    );
    let others = hi - lo;
    if !(others.is_finite() && others > 0.0) || khi - klo <= 10.0 * others {
        return None;
    }
    let c = &curves[k];
    let (x0, x1) = extent(&mut c.points.iter().map(|p| p.0));
    let early_end = x0 + 0.1 * (x1 - x0);
    let (elo, ehi) = extent(&mut c.points.iter().filter(|p| p.0 <= early_end).map(|p| p.1));
    if !(elo.is_finite() && ehi - elo <= 3.0 * others) {
        return None;
    }
    let pad = 0.25 * others;
    Some((k, (lo - pad, hi + pad)))
}

/// Split a polyline into the pieces inside `lo ≤ y ≤ hi` (segments cut where they cross).
fn clip_y(points: &[(f64, f64)], (lo, hi): (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut piece: Vec<(f64, f64)> = Vec::new();
    let lerp = |p: (f64, f64), q: (f64, f64), t: f64| {
        let y = (p.1 + t * (q.1 - p.1)).clamp(lo, hi);
        (p.0 + t * (q.0 - p.0), y)
    };
    for w in points.windows(2) {
        let (p, q) = (w[0], w[1]);
        let dy = q.1 - p.1;
        let (t0, t1) = if dy == 0.0 {
            if (lo..=hi).contains(&p.1) {
                (0.0, 1.0)
            } else {
                (1.0, 0.0)
            }
        } else {
            let (ta, tb) = ((lo - p.1) / dy, (hi - p.1) / dy);
            (ta.min(tb).max(0.0), ta.max(tb).min(1.0))
        };
        if t0 > t1 {
            if !piece.is_empty() {
                out.push(std::mem::take(&mut piece));
            }
            continue;
        }
        let (a, b) = (lerp(p, q, t0), lerp(p, q, t1));
        if piece.last() != Some(&a) {
            if !piece.is_empty() {
                out.push(std::mem::take(&mut piece));
            }
            piece.push(a);
        }
        piece.push(b);
        if t1 < 1.0 {
            out.push(std::mem::take(&mut piece));
        }
    }
    if points.len() == 1 && (lo..=hi).contains(&points[0].1) {
        piece.push(points[0]);
    }
    if !piece.is_empty() {
        out.push(piece);
    }
    out
}

/// A rough width of `text` at `size` px in a sans-serif font (for layout only).
fn text_width(text: &str, size: f64) -> f64 {
    text.chars().count() as f64 * 0.58 * size
}

/// The y range drawn: the spec's, or the clipped one when a curve runs away.
fn drawn_y(spec: &Spec<'_>) -> (f64, f64) {
    if spec.log.1 {
        return decades(spec.y);
    }
    runaway(&spec.curves, spec.log.1).map_or(spec.y, |(_, y)| y)
}

/// Width in px of the left label area: the widest y tick label, the axis description and
/// a margin.
fn y_label_area(spec: &Spec<'_>, sci_all: bool) -> f64 {
    let (tick_size, desc_size) = (13.0, 14.0);
    let y = drawn_y(spec);
    let widest = if spec.log.1 {
        let (lo, hi) = y;
        let sci = sci_all || log_axis_scientific(y);
        let mut v = 10f64.powf(lo.max(1e-300).log10().floor());
        let mut wd: usize = 3;
        while v <= hi * 1.000_001 {
            for m in [1.0, 2.0, 5.0] {
                wd = wd.max(log_axis_label(m * v, y, sci).chars().count());
            }
            v *= 10.0;
        }
        wd
    } else {
        let (_, labels) = linear_axis(y);
        labels.iter().map(|l| l.chars().count()).max().unwrap_or(1)
    };
    text_width(&"0".repeat(widest), tick_size) + desc_size * 1.4 + 18.0
}

/// Draw one plot into `area` (of a backend drawn at [`SCALE`]), with a left label area of
/// at least `y_area` px (so stacked plots share their left edge); `sci_all`: every log
/// axis in scientific notation (one notation for the whole figure).
///
/// # Errors
/// A drawing failure, as text.
pub fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    spec: &Spec<'_>,
    y_area: f64,
    sci_all: bool,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let s = SCALE;
    let sf = f64::from(s);
    let px = |v: f64| (v * sf).round() as i32;
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();

    let mut spec = spec.clone();
    let clip = runaway(&spec.curves, spec.log.1);
    if let Some((_, y)) = clip {
        spec.y = y;
    }
    if spec.log.0 {
        spec.x = decades(spec.x);
    }
    if spec.log.1 {
        spec.y = decades(spec.y);
    }

    // The head: title, then the legend band (entries in rows), then the clipping note.
    let (w, _) = area.dim_in_pixel();
    let width = f64::from(w) / sf;
    let (title_size, legend_size) = (17.0, 13.0);
    let mut legend: Vec<&Curve<'_>> = spec.curves.iter().filter(|c| c.label.is_some()).collect();
    // One curve needs no legend: the title and the axis say what it is.
    if legend.len() == 1 {
        legend.clear();
    }
    let mut rows: Vec<Vec<(&Curve<'_>, f64)>> = Vec::new();
    let (left, avail) = (72.0, width - 84.0);
    let mut x = 0.0;
    for c in &legend {
        let wd = 30.0 + 0.9 * text_width(c.label.unwrap_or(""), legend_size) + 22.0;
        if rows.is_empty() || (x + wd > avail && x > 0.0) {
            rows.push(Vec::new());
            x = 0.0;
        }
        if let Some(r) = rows.last_mut() {
            r.push((c, x));
        }
        x += wd;
    }
    let note = clip.map(|(k, (lo, hi))| {
        let c = &spec.curves[k];
        let (mut a, mut b) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in c.points.iter().filter(|p| p.1.is_finite()) {
            a = a.min(p.1);
            b = b.max(p.1);
        }
        format!(
            "y axis clipped to [{}, {}] to show the other curves; “{}” runs off-scale (it spans {} to {})",
            significant(lo),
            significant(hi),
            c.label.unwrap_or("one curve"),
            significant(a),
            significant(b)
        )
    });
    let row_h = 20.0;
    let head = 10.0
        + title_size * 1.3
        + row_h * rows.len() as f64
        + if note.is_some() { row_h } else { 0.0 }
        + 4.0;
    let (top, body) = area.split_vertically(px(head));
    let title_style = TextStyle::from(("sans-serif", title_size * sf).into_font())
        .pos(Pos::new(HPos::Center, VPos::Top));
    top.draw(&Text::new(
        spec.title.to_owned(),
        (px(width / 2.0), px(8.0)),
        title_style,
    ))
    .map_err(e)?;
    let legend_font = ("sans-serif", legend_size * sf).into_font();
    let mut y = 10.0 + title_size * 1.3;
    for row in &rows {
        for (c, x) in row {
            let (x0, ym) = (left + x, y + row_h / 2.0);
            draw_sample(&top, c, (px(x0), px(ym)))?;
            top.draw(&Text::new(
                c.label.unwrap_or("").to_owned(),
                (px(x0 + 30.0), px(ym - legend_size * 0.55)),
                legend_font.clone(),
            ))
            .map_err(e)?;
        }
        y += row_h;
    }
    if let Some(n) = &note {
        top.draw(&Text::new(
            n.clone(),
            (px(left), px(y + row_h / 2.0 - legend_size * 0.55)),
            ("sans-serif", legend_size * sf)
                .into_font()
                .style(FontStyle::Italic)
                .color(&RGBColor(120, 40, 40)),
        ))
        .map_err(e)?;
    }

    // The plot: label areas sized to the labels.
    let (tick_size, desc_size) = (13.0, 14.0);
    let (xt, xl) = if spec.log.0 {
        (Vec::new(), Vec::new())
    } else {
        linear_axis(spec.x)
    };
    let (yt, yl) = if spec.log.1 {
        (Vec::new(), Vec::new())
    } else {
        linear_axis(spec.y)
    };
    let y_area = y_area.max(y_label_area(&spec, sci_all));
    let label_of = |ticks: Vec<f64>, labels: Vec<String>, log: Option<(bool, (f64, f64))>| {
        move |v: &f64| {
            if let Some((sci, range)) = log {
                return log_axis_label(*v, range, sci);
            }
            ticks
                .iter()
                .position(|t| t == v)
                .map_or_else(|| significant(*v), |i| labels[i].clone())
        }
    };
    let fx = label_of(
        xt,
        xl,
        spec.log
            .0
            .then(|| (sci_all || log_axis_scientific(spec.x), spec.x)),
    );
    let fy = label_of(
        yt,
        yl,
        spec.log
            .1
            .then(|| (sci_all || log_axis_scientific(spec.y), spec.y)),
    );
    let mut b = ChartBuilder::on(&body);
    b.margin_left(px(6.0))
        .margin_right(px(18.0))
        .margin_top(px(4.0))
        .margin_bottom(px(6.0))
        .x_label_area_size(px(tick_size * 1.4 + desc_size * 1.4 + 12.0))
        .y_label_area_size(px(y_area));
    let tick_font = ("sans-serif", tick_size * sf).into_font();
    let desc_font = ("sans-serif", desc_size * sf).into_font();
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(spec.x_label)
                .y_desc(spec.y_label)
                .x_labels(TICKS)
                .y_labels(TICKS)
                .x_label_formatter(&fx)
                .y_label_formatter(&fy)
                .label_style(tick_font.clone())
                .axis_desc_style(desc_font.clone())
                .set_all_tick_mark_size(px(5.0))
                .max_light_lines(4)
                .axis_style(BLACK.stroke_width(s))
                .bold_line_style(RGBColor(215, 215, 215).stroke_width(s))
                .light_line_style(RGBColor(240, 240, 240).stroke_width(s))
                .draw()
                .map_err(|x| x.to_string())?;
            for c in spec
                .curves
                .iter()
                .filter(|c| c.style == Style::VerticalMarker)
            {
                if let Some(&(x, _)) = c.points.first()
                    && x.is_finite()
                {
                    chart
                        .draw_series(DashedLineSeries::new(
                            [(x, spec.y.0), (x, spec.y.1)],
                            8 * s,
                            5 * s,
                            stroke(c),
                        ))
                        .map_err(|x| x.to_string())?;
                }
            }
            let keep = |q: &(f64, f64)| {
                q.0.is_finite()
                    && q.1.is_finite()
                    && (!spec.log.0 || q.0 > 0.0)
                    && (!spec.log.1 || q.1 > 0.0)
            };
            for c in &spec.curves {
                let pts: Vec<(f64, f64)> = c.points.iter().copied().filter(keep).collect();
                let pieces = if clip.is_some() {
                    clip_y(&pts, spec.y)
                } else {
                    vec![pts]
                };
                for piece in pieces {
                    match c.style {
                        Style::Markers => {
                            chart
                                .draw_series(
                                    piece
                                        .iter()
                                        .map(|&q| Circle::new(q, 4 * s, c.color.filled())),
                                )
                                .map_err(|x| x.to_string())?;
                        }
                        Style::Highlight => {
                            chart
                                .draw_series(piece.iter().flat_map(|&q| highlight(q, c.color)))
                                .map_err(|x| x.to_string())?;
                        }
                        Style::VerticalMarker => {}
                        Style::Solid => {
                            chart
                                .draw_series(LineSeries::new(piece, stroke(c)))
                                .map_err(|x| x.to_string())?;
                        }
                        Style::Dashed | Style::Dotted => {
                            let (on, off) = if c.style == Style::Dashed {
                                (8, 5)
                            } else {
                                (2, 4)
                            };
                            chart
                                .draw_series(DashedLineSeries::new(
                                    piece,
                                    on * s,
                                    off * s,
                                    stroke(c),
                                ))
                                .map_err(|x| x.to_string())?;
                        }
                    }
                }
            }
        }};
    }
    let (x0, x1) = spec.x;
    let (y0, y1) = spec.y;
    match spec.log {
        (false, false) => body!(
            b.build_cartesian_2d(x0..x1, y0..y1)
                .map_err(|x| x.to_string())?
        ),
        (true, true) => body!(
            b.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
                .map_err(|x| x.to_string())?
        ),
        (false, true) => body!(
            b.build_cartesian_2d(x0..x1, (y0..y1).log_scale())
                .map_err(|x| x.to_string())?
        ),
        (true, false) => body!(
            b.build_cartesian_2d((x0..x1).log_scale(), y0..y1)
                .map_err(|x| x.to_string())?
        ),
    }
    Ok(())
}

/// A value with at most three significant digits (for the clipping note).
fn significant(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let e = v.abs().log10().floor();
    if (-3.0..5.0).contains(&e) {
        let d = (2.0 - e).max(0.0) as usize;
        format!("{v:.d$}")
    } else {
        format!("{v:.2e}")
    }
}

/// The line style of a curve at [`SCALE`].
fn stroke(c: &Curve<'_>) -> ShapeStyle {
    let w = if c.style == Style::Dotted { 1 } else { 2 };
    ShapeStyle {
        color: c.color.to_rgba(),
        filled: false,
        stroke_width: w * SCALE,
    }
}

/// A highlighted point at [`SCALE`]: a filled circle of radius 6 px ringed in black (it covers
/// the 4 px markers of a curve through the same point, and stays visible in its colour).
fn highlight<C: Copy>(at: C, color: RGBColor) -> [Circle<C, u32>; 2] {
    [
        Circle::new(at, 6 * SCALE, color.filled()),
        Circle::new(at, 6 * SCALE, BLACK.stroke_width(SCALE + SCALE / 2)),
    ]
}

/// The legend sample of a curve, starting at `at` (left end, vertical middle).
fn draw_sample<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    c: &Curve<'_>,
    (x, y): (i32, i32),
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let s = SCALE as i32;
    let r = match c.style {
        Style::Markers => area.draw(&Circle::new((x + 12 * s, y), 4 * SCALE, c.color.filled())),
        Style::Highlight => highlight((x + 12 * s, y), c.color)
            .into_iter()
            .try_for_each(|e| area.draw(&e)),
        Style::Solid => area.draw(&PathElement::new(vec![(x, y), (x + 24 * s, y)], stroke(c))),
        Style::Dashed | Style::Dotted | Style::VerticalMarker => {
            let (on, off) = if c.style != Style::Dotted {
                (8, 5)
            } else {
                (2, 4)
            };
            let mut r = Ok(());
            let mut a = 0;
            while a < 24 && r.is_ok() {
                let b = (a + on).min(24);
                r = area.draw(&PathElement::new(
                    vec![(x + a * s, y), (x + b * s, y)],
                    stroke(c),
                ));
                a = b + off;
            }
            r
        }
    };
    r.map_err(|e| e.to_string())
}

/// Render plots stacked vertically into an SVG document of `width` × `height` px per plot
/// (drawn at [`SCALE`], shown at the nominal size through the `viewBox`).
///
/// # Errors
/// A drawing failure, as text.
pub fn render(specs: &[Spec<'_>], width: u32, height: u32) -> Result<String, String> {
    let n = specs.len().max(1) as u32;
    let (w, h) = (width * SCALE, height * n * SCALE);
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let areas = root.split_evenly((specs.len().max(1), 1));
        // One left edge for stacked plots: the widest label area of them all.
        // One notation for the whole figure: scientific on every log axis when any of
        // them needs it (work-precision: `1e-13` on x and `0.001` on y otherwise).
        let sci_all = specs.iter().any(|s| {
            (s.log.0 && log_axis_scientific(decades(s.x)))
                || (s.log.1 && log_axis_scientific(decades(s.y)))
        });
        let y_area = specs
            .iter()
            .map(|s| y_label_area(s, sci_all))
            .fold(0.0, f64::max);
        for (a, s) in areas.iter().zip(specs) {
            draw(a, s, y_area, sci_all)?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    let scaled = format!(r#"<svg width="{w}" height="{h}" viewBox="0 0 {w} {h}""#);
    let nominal = format!(
        r#"<svg width="{width}" height="{}" viewBox="0 0 {w} {h}""#,
        height * n
    );
    if !text.starts_with(&scaled) {
        return Err("unexpected SVG header from the plotting backend".to_owned());
    }
    Ok(text.replacen(&scaled, &nominal, 1))
}

#[cfg(test)]
mod tests {
    #[test]
    fn decades_widen_to_whole_decades_once() {
        for (lo, hi) in [
            (0.3, 7.0),
            (1.0, 10.0),
            (2e-7, 3e-3),
            (5.0, 5.0),
            (0.999, 1001.0),
        ] {
            let d = super::decades((lo, hi));
            assert!(d.0 <= lo && d.1 >= hi, "{d:?} must hold ({lo}, {hi})");
            let (a, b) = (d.0.log10(), d.1.log10());
            assert!(
                (a - a.round()).abs() < 1e-8 && (b - b.round()).abs() < 1e-8,
                "{d:?}"
            );
            assert!(b - a >= 1.0 - 1e-8, "{d:?}: at least one decade");
            assert_eq!(super::decades(d), d, "({lo}, {hi}): applied twice");
        }
        assert_eq!(super::decades((0.3, 7.0)).0.log10().round(), -1.0);
        assert_eq!(super::decades((0.999, 1001.0)).1.log10().round(), 4.0);
    }

    use super::*;

    /// Significant digits of a label: digits between the first and last non-zero digit of
    /// the mantissa.
    fn significant_digits(label: &str) -> usize {
        let mantissa = label.split(['e', 'E']).next().unwrap_or("");
        let digits: String = mantissa.chars().filter(char::is_ascii_digit).collect();
        let digits = digits.trim_start_matches('0').trim_end_matches('0');
        digits.len()
    }

    const AWKWARD: [(f64, f64); 10] = [
        (0.0, 0.030000000002),
        (0.1, 0.30000000000000004),
        (-0.49999999998, 0.49999999998),
        (-1.3e-7, 2.9e-7),
        (0.0, 1.0),
        (-0.0123, 0.0377),
        (9.87, 10.53),
        (-1234.5, 98765.4),
        (1.0e5, 3.3e6),
        (-2.4e-3, 3.6e-3),
    ];

    #[test]
    fn linear_tick_labels_have_no_float_noise() {
        for (lo, hi) in AWKWARD {
            let (ticks, labels) = linear_axis((lo, hi));
            assert!(ticks.len() >= 3, "{lo}..{hi}: {ticks:?}");
            for l in &labels {
                assert!(significant_digits(l) <= 4, "{lo}..{hi}: {l} in {labels:?}");
            }
            let mut distinct = labels.clone();
            distinct.dedup();
            assert_eq!(distinct.len(), labels.len(), "{lo}..{hi}: {labels:?}");
            // Each label is the tick to within a hundredth of the spacing.
            let step = ticks[1] - ticks[0];
            for (t, l) in ticks.iter().zip(&labels) {
                let v: f64 = l.parse().unwrap();
                assert!((v - t).abs() < 1e-2 * step, "{t} shown as {l}");
            }
        }
        // The check bites: plain `{}` formatting of these ticks prints float noise.
        let noisy = AWKWARD.iter().any(|&(lo, hi)| {
            linear_axis((lo, hi))
                .0
                .iter()
                .any(|t| significant_digits(&format!("{t}")) > 4)
        });
        assert!(noisy, "the awkward ranges should include noisy ticks");
    }

    #[test]
    fn log_tick_labels_are_short() {
        for v in [
            1e-9,
            2e-6,
            3.0000000000000004e-3,
            0.5,
            1.0,
            20.0,
            1e3,
            5e4,
            1e12,
        ] {
            let l = log_tick_label(v);
            assert!(significant_digits(&l) <= 3, "{v}: {l}");
            assert!(
                (l.parse::<f64>().unwrap() / v - 1.0).abs() < 1e-2,
                "{v}: {l}"
            );
        }
        assert_eq!(log_tick_label(1e-6), "1e-6");
        assert_eq!(log_tick_label(2.5e-6), "2.5e-6");
        assert_eq!(log_tick_label(0.1), "0.1");
        assert_eq!(log_tick_label(100.0), "100");
        assert_eq!(log_label(0.01, true), "1e-2");
        assert!(log_axis_scientific((3e-6, 0.05)));
        assert!(!log_axis_scientific((6e-4, 1.6)));
    }

    #[test]
    fn log_axes_span_whole_decades_and_label_at_least_two() {
        // The work-precision wall times reached 2.6 s above the last label, 1.
        let close = |(a, b): (f64, f64), (c, d): (f64, f64)| {
            (
                (a / c - 1.0).abs() < 1e-8 && (b / d - 1.0).abs() < 1e-8,
                (a, b),
            )
        };
        assert!(close(decades((4e-4, 2.6)), (1e-4, 10.0)).0);
        // Within one decade (validate-frequencies' 4 … 12 degrees of freedom): two.
        assert!(close(decades((4.0, 9.0)), (1.0, 10.0)).0);
        assert!(close(decades((3.0, 80.0)), (1.0, 100.0)).0);
        let (lo, hi) = decades((3.0, 80.0));
        assert!(lo < 1.0 && hi > 100.0, "the decade ticks lie inside");
        for range in [(1.0, 10.0), (1.0, 100.0), (1e-13, 1e-2)] {
            let (lo, hi) = range;
            let mut labelled = Vec::new();
            let mut v = lo;
            while v <= hi * 1.000_001 {
                for m in 1..10 {
                    let t = v * f64::from(m);
                    if t <= hi * 1.000_001 && !log_axis_label(t, range, false).is_empty() {
                        labelled.push(t);
                    }
                }
                v *= 10.0;
            }
            assert!(labelled.len() >= 2, "{range:?}: {labelled:?}");
            // No crowding: 2× and 5× only on axes of at most two decades.
            let wide = (hi / lo).log10() > 2.0;
            assert_eq!(
                labelled.len(),
                if wide {
                    (hi / lo).log10().round() as usize + 1
                } else {
                    3 * (hi / lo).log10().round() as usize + 1
                },
                "{range:?}: {labelled:?}"
            );
        }
    }

    #[test]
    fn runaway_curve_is_clipped_and_noted() {
        let bounded: Vec<(f64, f64)> = (0..200)
            .map(|i| (f64::from(i), (f64::from(i) * 0.3).sin()))
            .collect();
        let diverging: Vec<(f64, f64)> = (0..200)
            .map(|i| {
                let t = f64::from(i);
                (t, (t * 0.3).sin() * (t / 20.0).exp())
            })
            .collect();
        let curves = vec![
            Curve {
                label: Some("zero order"),
                points: &diverging,
                color: RGBColor(0, 0, 0),
                style: Style::Solid,
            },
            Curve {
                label: Some("first order"),
                points: &bounded,
                color: RGBColor(0, 0, 0),
                style: Style::Solid,
            },
        ];
        let (k, (lo, hi)) = runaway(&curves, false).unwrap();
        assert_eq!(k, 0);
        assert!(lo < -0.99 && hi > 0.99 && hi < 2.0, "{lo} {hi}");
        assert!(runaway(&curves, true).is_none());
        assert!(runaway(&curves[1..], false).is_none());
        // Pieces stay in the window and end on its edges where they leave it.
        for piece in clip_y(&diverging, (lo, hi)) {
            assert!(piece.iter().all(|p| p.1 >= lo && p.1 <= hi));
        }
        let spec = Spec {
            title: "t",
            x_label: "x",
            y_label: "y",
            curves,
            log: (false, false),
            x: (0.0, 199.0),
            y: (-1e4, 1e4),
        };
        let svg = render(&[spec], 600, 300).unwrap();
        assert!(svg.contains("clipped"), "the plot says it is clipped");
        assert!(svg.starts_with(r#"<svg width="600" height="300" viewBox="0 0 2400 1200""#));
    }

    #[test]
    fn clipping_a_line_keeps_the_inside() {
        let pts = [(0.0, 0.0), (1.0, 2.0), (2.0, 0.0)];
        let pieces = clip_y(&pts, (-1.0, 1.0));
        assert_eq!(
            pieces,
            vec![vec![(0.0, 0.0), (0.5, 1.0)], vec![(1.5, 1.0), (2.0, 0.0)]]
        );
    }
}
