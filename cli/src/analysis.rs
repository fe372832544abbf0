//! The analysis subcommands of the `kanegen` command line (`frequencies`, `campbell`,
//! `validate-frequencies`): each returns the text for stdout, or an error message.

use std::fmt::Write as _;
use std::path::Path;

use std::f64::consts::PI;

use kanegen_runtime::analysis::campbell::{Campbell, SpinRange, unstable};

use crate::output::write_atomic;
use crate::plot::{Chart, Series, Stroke};
use crate::validation::{StudyOptions, report};
use kanegen_runtime::analysis::frequencies::{self, Stability};
use kanegen_runtime::analysis::{AnalysisError, Truncation};
use kanegen_runtime::model::{Model, Motion, Order};

/// The spin rate of a model's own scene: Ω of a prescribed spin-up, ω(0) of a free hub.
pub fn default_spin(model: &dyn Model) -> f64 {
    let info = model.info();
    match info.motion {
        Motion::SpinUp { steady_rate, .. } => steady_rate,
        Motion::Free => info.initial_u.first().copied().unwrap_or(0.0),
    }
}

/// `kanegen frequencies <model> [--omega W] [--json]`.
///
/// # Errors
/// A non-finite spin or a failed linearisation / eigenproblem.
pub fn frequencies_command(
    model: &dyn Model,
    omega: Option<f64>,
    json: bool,
) -> Result<String, AnalysisError> {
    let info = model.info();
    let w = omega.unwrap_or_else(|| default_spin(model));
    let s = frequencies::spectrum(model, w)?;
    let lin = &s.linearization;
    // The jacobian linearisation must match the generator's spin matrices (zero and first
    // order, about the undeformed state).
    let check = match (info.order, model.capabilities().spin_matrices) {
        (Order::Zero, Some(sm)) => Some(lin.discrepancy(sm, Truncation::Zero)?),
        (Order::First, Some(sm)) => Some(lin.discrepancy(sm, Truncation::First)?),
        _ => None,
    };
    if json {
        let mut v = serde_json::json!({
            "model": info.name,
            "omega": w,
            "order": info.order.as_str(),
            "frequencies_hz": s.modes.iter().map(|m| m.frequency_hz).collect::<Vec<_>>(),
            "stability": s.modes.iter().map(|m| m.stability.as_str()).collect::<Vec<_>>(),
            "transverse_share": s.modes.iter().map(|m| m.transverse_share).collect::<Vec<_>>(),
        });
        if let (Some(free), Some(obj)) = (&s.free_hub, v.as_object_mut()) {
            let hz: Vec<f64> = free.unconstrained.iter().map(|m| m.frequency_hz).collect();
            obj.insert("unconstrained_hz".into(), serde_json::json!(hz));
            obj.insert(
                "participation".into(),
                serde_json::json!(free.participation),
            );
            obj.insert(
                "effective_inertia".into(),
                serde_json::json!(free.effective_inertia),
            );
            obj.insert("completeness".into(), serde_json::json!(free.completeness));
        }
        return Ok(format!("{v}\n"));
    }
    let mut out = String::new();
    let point = match info.order {
        o if o.is_nonlinear_in_state() => format!(
            "about the steady deformed state ({} Newton iteration(s))",
            lin.newton_iterations
        ),
        _ => "about the undeformed state".to_owned(),
    };
    let _ = writeln!(
        out,
        "{}: {} order, {} hub, constant spin Ω = {w} rad/s, linearised {point}",
        info.name,
        info.order.as_str(),
        info.motion.as_str()
    );
    let free = s.free_hub.as_ref();
    let note_of = |m: &frequencies::Mode| match m.stability {
        Stability::Stable => String::new(),
        Stability::Divergent => format!("DIVERGENT (σ = {:.6} 1/s)", m.growth_rate),
        Stability::Flutter => format!("FLUTTER (growth {:.6} 1/s)", m.growth_rate),
    };
    if free.is_some() {
        let _ = writeln!(
            out,
            "hub-held modes (hub locked at Ω) beside the unconstrained modes (hub free), each ascending"
        );
    }
    let _ = write!(
        out,
        "{:>4}  {:>14}  {:<10}  {:<24}  {:>10}",
        "#", "frequency_Hz", "kind", "dominant coordinate", "transverse"
    );
    if free.is_some() {
        let _ = write!(
            out,
            "  {:>13}  {:>17}  {:>16}",
            "participation", "eff_inertia_kgm2", "unconstrained_Hz"
        );
    }
    let _ = writeln!(out, "  note");
    for (k, m) in s.modes.iter().enumerate() {
        let mut note = note_of(m);
        let _ = write!(
            out,
            "{:>4}  {:>14.6}  {:<10}  {:<24}  {:>10.3}",
            k + 1,
            m.frequency_hz,
            if m.is_transverse() {
                "transverse"
            } else {
                "stretch"
            },
            lin.coordinates.get(m.dominant).map_or("?", String::as_str),
            m.transverse_share,
        );
        if let Some(f) = free {
            let (d, e) = (
                f.participation.get(k).copied().unwrap_or(f64::NAN),
                f.effective_inertia.get(k).copied().unwrap_or(f64::NAN),
            );
            let _ = write!(out, "  {d:>13.6e}  {e:>17.6e}");
            match f.unconstrained.get(k) {
                Some(u) => {
                    let _ = write!(out, "  {:>16.6}", u.frequency_hz);
                    let un = note_of(u);
                    if !un.is_empty() {
                        note = format!("{note} unconstrained {un}").trim().to_owned();
                    }
                }
                None => {
                    let _ = write!(out, "  {:>16}", "");
                }
            }
        }
        let _ = writeln!(out, "  {note}");
    }
    if let Some(f) = free {
        let _ = writeln!(
            out,
            "completeness Σδ²/(J_total − J) = {:.6} (J_total = {:.6} kg m², J = {} kg m²)",
            f.completeness, f.total_inertia, f.hub_inertia
        );
    }
    if s.modes.iter().any(|m| m.stability == Stability::Divergent) {
        let _ = writeln!(
            out,
            "divergent modes are reported as −σ/2π (the convention of the paper's Table 2)"
        );
    }
    if let Some(d) = check {
        let _ = writeln!(
            out,
            "jacobian linearisation vs generated spin matrices: max relative difference {d:.1e}"
        );
    }
    Ok(out)
}

/// `kanegen campbell <model> --omega FROM:TO:STEP [--plot FILE.svg] [--out FILE.csv]`.
/// Without `--plot` and `--out` the CSV goes to stdout.
///
/// # Errors
/// A bad range, a failed eigenproblem, or an unwritable file.
pub fn campbell_command(
    model: &dyn Model,
    range: &str,
    plot: Option<&Path>,
    out: Option<&Path>,
    count: usize,
) -> Result<String, AnalysisError> {
    if count == 0 {
        return Err(AnalysisError::InvalidInput(
            "--modes must be at least 1".to_owned(),
        ));
    }
    let range: SpinRange = range.parse()?;
    let c = Campbell::of_model(model, &range)?;
    if plot.is_none() && out.is_none() {
        let csv = campbell_csv(&c, count)?;
        return String::from_utf8(csv)
            .map_err(|e| AnalysisError::Other(format!("the CSV is not UTF-8: {e}")));
    }
    let mut text = String::new();
    if let Some(p) = out {
        write_campbell_csv(&c, p, count)?;
        let _ = writeln!(text, "wrote {}", p.display());
    }
    if let Some(p) = plot {
        campbell_chart(&c, count).write_svg(p)?;
        let _ = writeln!(text, "wrote {}", p.display());
    }
    for b in &c.branches {
        let _ = match b.loss_of_stability {
            Some(w) => writeln!(
                text,
                "{} order: unstable from Ω = {w:.6} rad/s ({:.6} Hz)",
                b.name,
                w / (2.0 * std::f64::consts::PI)
            ),
            None => writeln!(
                text,
                "{} order: stable over {}..{} rad/s",
                b.name, range.from, range.to
            ),
        };
    }
    Ok(text)
}

/// `kanegen validate-frequencies [--quick] [--out FILE.md]`: the tables of docs/validation.md.
///
/// # Errors
/// A failed study or an unwritable file.
pub fn validate_command(quick: bool, out: Option<&Path>) -> Result<String, AnalysisError> {
    validate_command_with_plot(quick, out, None)
}

/// [`validate_command`], and with `plot` the convergence of the two transverse families
/// (largest relative error of the first five λ against degrees of freedom, log-log) as an
/// SVG.
///
/// # Errors
/// As [`validate_command`], and a plot that cannot be drawn or written.
pub fn validate_command_with_plot(
    quick: bool,
    out: Option<&Path>,
    plot: Option<&Path>,
) -> Result<String, AnalysisError> {
    let opts = if quick {
        StudyOptions::quick()
    } else {
        StudyOptions::full()
    };
    let md = report(&opts)?;
    if let Some(p) = plot {
        let (rows, _) = crate::validation::convergence_rows(&opts)?;
        crate::output::write_svg(p, &[convergence_panel(&rows)]).map_err(AnalysisError::Other)?;
    }
    match out {
        Some(p) => {
            write_atomic(p, md.as_bytes())?;
            Ok(format!("wrote {}\n", p.display()))
        }
        None => Ok(md),
    }
}

/// The diagram as CSV: `omega_rad_s, spin_hz` (the line f = Ω/2π), then for each branch
/// the frequencies (Hz, negative when divergent) of its first `count`
/// transverse-dominated modes and a column `<branch>_unstable` (0/1).
///
/// # Errors
/// A CSV encoding error.
pub fn campbell_csv(c: &Campbell, count: usize) -> Result<Vec<u8>, AnalysisError> {
    let e = |e: csv::Error| AnalysisError::Other(format!("cannot encode the CSV: {e}"));
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["omega_rad_s".to_owned(), "spin_hz".to_owned()];
    for b in &c.branches {
        header.extend((1..=count).map(|k| format!("{}_{k}_hz", b.name)));
        header.push(format!("{}_unstable", b.name));
    }
    w.write_record(&header).map_err(e)?;
    for (i, &omega) in c.omegas.iter().enumerate() {
        let mut row = vec![format!("{omega}"), format!("{}", omega / (2.0 * PI))];
        for b in &c.branches {
            let t = Campbell::transverse(&b.modes[i], count);
            for k in 0..count {
                row.push(
                    t.get(k)
                        .map_or(String::new(), |m| format!("{}", m.frequency_hz)),
                );
            }
            row.push(if unstable(&b.modes[i]) { "1" } else { "0" }.to_owned());
        }
        w.write_record(&row).map_err(e)?;
    }
    w.into_inner()
        .map_err(|e| AnalysisError::Other(format!("cannot encode the CSV: {e}")))
}

/// Write [`campbell_csv`] atomically.
///
/// # Errors
/// As [`campbell_csv`] and [`write_atomic`].
pub fn write_campbell_csv(c: &Campbell, path: &Path, count: usize) -> Result<(), AnalysisError> {
    Ok(write_atomic(path, &campbell_csv(c, count)?)?)
}

/// The chart: each branch's first `count` transverse-dominated modes (zero order red
/// dashed, first order blue, full order green dotted), the line f = Ω/2π, and a
/// vertical line where the zero-order model loses stability.
pub fn campbell_chart(c: &Campbell, count: usize) -> Chart {
    let mut series = Vec::new();
    let (w0, w1) = (
        c.omegas.first().copied().unwrap_or(0.0),
        c.omegas.last().copied().unwrap_or(0.0),
    );
    series.push(Series {
        label: Some("f = Ω/2π".to_owned()),
        points: vec![(w0, w0 / (2.0 * PI)), (w1, w1 / (2.0 * PI))],
        color: (120, 120, 120),
        stroke: Stroke::Dotted,
    });
    for b in &c.branches {
        let (color, stroke) = match b.name {
            "zero" => ((200, 30, 30), Stroke::Dashed),
            "first" => ((20, 60, 200), Stroke::Solid),
            _ => ((20, 150, 60), Stroke::Dotted),
        };
        for k in 0..count {
            let points: Vec<(f64, f64)> = c
                .omegas
                .iter()
                .zip(&b.modes)
                .filter_map(|(&w, m)| {
                    Campbell::transverse(m, count)
                        .get(k)
                        .map(|m| (w, m.frequency_hz))
                })
                .collect();
            if points.is_empty() {
                continue;
            }
            series.push(Series {
                label: (k == 0).then(|| format!("{} order", b.name)),
                points,
                color,
                stroke,
            });
        }
    }
    if let Some(zero) = c.branches.iter().find(|b| b.name == "zero")
        && let Some(wc) = zero.loss_of_stability
    {
        let (lo, hi) = series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.1))
            .fold((f64::MAX, f64::MIN), |(lo, hi), y| (lo.min(y), hi.max(y)));
        series.push(Series {
            label: Some(format!("zero order loses stability, Ω = {wc:.4} rad/s")),
            points: vec![(wc, lo), (wc, hi)],
            color: (200, 30, 30),
            stroke: Stroke::Dotted,
        });
    }
    Chart {
        title: format!(
            "Campbell diagram of {} (first {count} transverse modes; divergent modes plotted as −σ/2π)",
            c.model
        ),
        x_label: "spin rate Ω [rad/s]".to_owned(),
        y_label: "frequency [Hz]".to_owned(),
        series,
    }
}

/// The convergence of the two transverse families as one log-log panel.
pub fn convergence_panel(rows: &[crate::validation::ConvergenceRow]) -> crate::output::Panel {
    let series = |label: &str, pick: fn(&crate::validation::ConvergenceRow) -> f64| {
        crate::output::Series::line(
            label,
            rows.iter().map(|r| (r.1 as f64, pick(r))).collect(),
            rows.len().max(2),
        )
    };
    crate::output::Panel {
        title: "Convergence of the first five natural frequencies, Table 1 plate at rest"
            .to_owned(),
        x_label: "transverse degrees of freedom".to_owned(),
        y_label: "largest relative error of λ1…λ5".to_owned(),
        series: vec![
            series("beam functions (default)", |r| r.2),
            series("polynomial (transverse_family = \"polynomial\")", |r| r.3),
        ],
        log: (true, true),
    }
}
