//! A small SVG line chart for the analyses, drawn by [`crate::figure`] like every plot.

use std::path::Path;

use plotters::style::RGBColor;

use crate::figure::{self, Curve, Spec, Style};
use crate::output::write_atomic;
use kanegen_runtime::analysis::AnalysisError;

/// How a series is stroked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stroke {
    /// Solid line.
    Solid,
    /// Dashed line.
    Dashed,
    /// Thin dotted-looking short dashes.
    Dotted,
}

/// One polyline of a chart.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend entry; `None` leaves it out of the legend (e.g. the 2nd…nth mode of a family).
    pub label: Option<String>,
    /// (x, y) points, drawn in order.
    pub points: Vec<(f64, f64)>,
    /// RGB colour.
    pub color: (u8, u8, u8),
    /// Stroke.
    pub stroke: Stroke,
}

/// A line chart.
#[derive(Clone, Debug, Default)]
pub struct Chart {
    /// Caption.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// The series, drawn in order.
    pub series: Vec<Series>,
}

fn err<E: std::fmt::Display>(e: E) -> AnalysisError {
    AnalysisError::Other(format!("cannot draw the chart: {e}"))
}

impl Chart {
    /// The chart as an SVG document.
    ///
    /// # Errors
    /// A chart without finite points, or a drawing error.
    pub fn to_svg(&self) -> Result<String, AnalysisError> {
        let pts = || {
            self.series
                .iter()
                .flat_map(|s| s.points.iter())
                .filter(|(x, y)| x.is_finite() && y.is_finite())
        };
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in pts() {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if x0 > x1 {
            return Err(AnalysisError::InvalidInput(
                "nothing to plot: no finite points".to_owned(),
            ));
        }
        if x1 - x0 <= 0.0 {
            x0 -= 0.5;
            x1 += 0.5;
        }
        // The legend sits in a band above the plot (crate::figure); a little headroom keeps
        // the top curve off the frame.
        let span = (y1 - y0).max(1e-12);
        let (y0, y1) = (y0 - 0.03 * span, y1 + 0.08 * span);
        let curves = self
            .series
            .iter()
            .map(|s| Curve {
                label: s.label.as_deref(),
                points: &s.points,
                color: RGBColor(s.color.0, s.color.1, s.color.2),
                style: match s.stroke {
                    Stroke::Solid => Style::Solid,
                    Stroke::Dashed => Style::Dashed,
                    Stroke::Dotted => Style::Dotted,
                },
            })
            .collect();
        let spec = Spec {
            title: &self.title,
            x_label: &self.x_label,
            y_label: &self.y_label,
            curves,
            log: (false, false),
            x: (x0, x1),
            y: (y0, y1),
        };
        let buf = figure::render(&[spec], 960, 640).map_err(err)?;
        Ok(buf)
    }

    /// Render and write atomically to `path`.
    ///
    /// # Errors
    /// As [`Chart::to_svg`] and [`write_atomic`].
    pub fn write_svg(&self, path: &Path) -> Result<(), AnalysisError> {
        let svg = self.to_svg()?;
        Ok(write_atomic(path, svg.as_bytes())?)
    }
}
