//! A small SVG line chart (plotters, SVG backend) for the analyses.

use std::path::Path;

use plotters::prelude::*;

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
        // Headroom above the data for the legend (drawn in the upper left corner).
        let span = (y1 - y0).max(1e-12);
        let rows = self.series.iter().filter(|s| s.label.is_some()).count();
        let p = (0.04 * (rows as f64 + 1.0)).min(0.5);
        let (y0, y1) = (y0 - 0.03 * span, y1 + span * p / (1.0 - p));

        let mut buf = String::new();
        {
            let root = SVGBackend::with_string(&mut buf, (960, 640)).into_drawing_area();
            root.fill(&WHITE).map_err(err)?;
            let mut chart = ChartBuilder::on(&root)
                .caption(&self.title, ("sans-serif", 20))
                .margin(16)
                .x_label_area_size(48)
                .y_label_area_size(64)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc(self.x_label.as_str())
                .y_desc(self.y_label.as_str())
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(err)?;
            for s in &self.series {
                let color = RGBColor(s.color.0, s.color.1, s.color.2);
                let style = ShapeStyle {
                    color: color.to_rgba(),
                    filled: false,
                    stroke_width: if s.stroke == Stroke::Dotted { 1 } else { 2 },
                };
                let points: Vec<(f64, f64)> = s
                    .points
                    .iter()
                    .copied()
                    .filter(|(x, y)| x.is_finite() && y.is_finite())
                    .collect();
                let anno = match s.stroke {
                    Stroke::Solid => chart
                        .draw_series(LineSeries::new(points, style))
                        .map_err(err)?,
                    Stroke::Dashed => chart
                        .draw_series(DashedLineSeries::new(points, 8, 5, style))
                        .map_err(err)?,
                    Stroke::Dotted => chart
                        .draw_series(DashedLineSeries::new(points, 2, 4, style))
                        .map_err(err)?,
                };
                if let Some(label) = &s.label {
                    anno.label(label.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
                }
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()
                .map_err(err)?;
            root.present().map_err(err)?;
        }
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
