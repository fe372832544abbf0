//! `kanegen demo`: the paper's scenes, run and written into one folder with a report.
//!
//! - Scene 2.1 (paper Fig. 4): prescribed spin-up to Ω = 10 and 15 rad/s, first order,
//!   and Ω = 15 rad/s zero order (above the first natural frequency: it diverges).
//! - Wilson-θ at the paper's step against Dormand–Prince at a tight tolerance.
//! - Scene 2.2 (Fig. 5–7): free hub, ω0 = 0.02 and 1.6 rad/s, first and zero order, and
//!   the full-order model's conservation of energy and angular momentum.

use std::fmt::Write as _;
use std::path::Path;

use crate::Registry;
use crate::output::{Panel, Series, write_atomic, write_svg};
use crate::simulate::{self, SimOptions, SimResult};
use kanegen_runtime::model::Motion;

fn run_scene(
    models: &Registry<'_>,
    dir: &Path,
    name: &str,
    opts: SimOptions,
    log: &mut String,
) -> Result<SimResult, String> {
    let m = models.find(name)?;
    eprintln!("running {name} …");
    let r = simulate::run_scene(m, &opts)?;
    let stem = format!("{name}_{}", r.integrator);
    r.table.write(&dir.join(format!("{stem}.csv")))?;
    let free = matches!(m.info().motion, Motion::Free);
    write_svg(&dir.join(format!("{stem}.svg")), &r.panels(free))?;
    eprintln!("{}", r.summary());
    let _ = writeln!(log, "```\n{}\n```\n", r.summary());
    Ok(r)
}

fn curve(r: &SimResult, column: &str, label: &str) -> Series {
    let t = r.table.column("t").unwrap_or_default();
    let v = r.table.column(column).unwrap_or_default();
    Series::line(label, t.into_iter().zip(v).collect(), 4000)
}

fn dashed(r: &SimResult, column: &str, label: &str) -> Series {
    Series {
        dashed: true,
        ..curve(r, column, label)
    }
}

fn outcome_word(r: &SimResult) -> String {
    if r.diverged() {
        match &r.report.outcome {
            kanegen_runtime::integrate::Outcome::Diverged { t, .. } => {
                format!("diverged at t = {t:.3} s")
            }
            _ => "diverged".into(),
        }
    } else {
        "bounded".into()
    }
}

/// max |a(t) − b(t)| / max |b| over the rows both tables share (same output times).
pub fn relative_difference(a: &SimResult, b: &SimResult, column: &str) -> f64 {
    let (ta, va) = (a.table.column("t"), a.table.column(column));
    let (tb, vb) = (b.table.column("t"), b.table.column(column));
    let (Some(ta), Some(va), Some(tb), Some(vb)) = (ta, va, tb, vb) else {
        return f64::NAN;
    };
    let n = ta.len().min(tb.len());
    let peak = vb[..n].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut diff = 0.0f64;
    for i in 0..n {
        if (ta[i] - tb[i]).abs() > 1e-9 * ta[i].abs().max(1.0) {
            return f64::NAN;
        }
        diff = diff.max((va[i] - vb[i]).abs());
    }
    diff / peak.max(f64::MIN_POSITIVE)
}

/// The summary table at the top of the report: one row per run, in run order.
struct RunTable(String);

impl RunTable {
    fn new() -> Self {
        RunTable(String::from(
            "| scene | model | order | integrator | steps | RHS evals | wall [s] | max abs(tip) [m] | work–energy balance residual (max, rel.) | result |\n|---|---|---|---|---:|---:|---:|---:|---:|---|\n",
        ))
    }

    /// Append the row of run `r` of `scene`.
    fn row(&mut self, scene: &str, r: &SimResult, models: &Registry<'_>) {
        let order = models
            .find(r.model)
            .map_or("?", |m| m.info().order.as_str());
        let _ = writeln!(
            self.0,
            "| {scene} | {} | {order} | {} ({}) | {} | {} | {:.2} | {:.4e} | {} | {} |",
            r.model,
            r.integrator,
            r.setting,
            r.report.stats.steps,
            r.report.stats.rhs_evals,
            r.wall.as_secs_f64(),
            r.max_tip(),
            {
                // The balance residual of every step (docs/physics.md §10): driven and
                // prescribed runs too; n/a without the model's required torque.
                let e = r.balance.energy_relative().1;
                if e.is_finite() {
                    format!("{e:.2e}")
                } else {
                    "n/a".into()
                }
            },
            outcome_word(r)
        );
    }
}

/// The first-order spin-up runs of scene 2.1 (Wilson-θ at the paper's step), which the
/// integrator comparison reuses.
struct SpinUp {
    s10: SimResult,
    s15: SimResult,
}

/// Scene 2.1 (paper Fig. 4): first order stays bounded at Ω = 10 and 15 rad/s, zero
/// order diverges at 15 rad/s, above the first natural frequency.
fn scene_spinup(
    models: &Registry<'_>,
    dir: &Path,
    table: &mut RunTable,
    log: &mut String,
) -> Result<SpinUp, String> {
    let _ = writeln!(log, "## Scene 2.1: prescribed spin-up (paper Fig. 4)\n");
    let spin = |dt: f64| SimOptions {
        dt_out: Some(dt),
        ..SimOptions::default()
    };
    let s10 = run_scene(models, dir, "seed_spinup_omega10", spin(1e-3), log)?;
    let s15 = run_scene(models, dir, "seed_spinup_omega15", spin(1e-3), log)?;
    let s15z = run_scene(models, dir, "seed_spinup_omega15_zero", spin(1e-3), log)?;
    for r in [&s10, &s15, &s15z] {
        table.row("2.1", r, models);
    }
    write_svg(
        &dir.join("fig4_spinup.svg"),
        &[
            Panel {
                title: "Spin-up, first order: bounded with residual vibration (paper Fig. 4)"
                    .into(),
                x_label: "t [s]".into(),
                y_label: "tip deflection [m]".into(),
                series: vec![
                    curve(&s10, "tip", "Ω = 10 rad/s, first order"),
                    curve(&s15, "tip", "Ω = 15 rad/s, first order"),
                ],
                log: (false, false),
            },
            Panel {
                title: "Ω = 15 rad/s: the zero-order model diverges".into(),
                x_label: "t [s]".into(),
                y_label: "tip deflection [m]".into(),
                series: [
                    Some(curve(&s15z, "tip", "zero order")),
                    Some(curve(&s15, "tip", "first order")),
                    s15z.divergence_marker("zero order"),
                ]
                .into_iter()
                .flatten()
                .collect(),
                log: (false, false),
            },
        ],
    )?;
    Ok(SpinUp { s10, s15 })
}

/// Check the paper's fixed-step Wilson-θ against Dormand–Prince at a tight tolerance on
/// the first-order spin-up runs, so the scene results are not an integrator artefact.
fn wilson_against_dopri(
    models: &Registry<'_>,
    dir: &Path,
    spin: &SpinUp,
    log: &mut String,
) -> Result<(), String> {
    let _ = writeln!(
        log,
        "## Wilson-θ (h = 1e-4 s) against Dormand–Prince 5(4) (rtol 1e-10, atol 1e-12)\n"
    );
    let mut cmp = String::new();
    for (name, wil) in [
        ("seed_spinup_omega10", &spin.s10),
        ("seed_spinup_omega15", &spin.s15),
    ] {
        let d = run_scene(
            models,
            dir,
            name,
            SimOptions {
                integrator: Some("dopri5".into()),
                rtol: Some(1e-10),
                atol: Some(1e-12),
                dt_out: Some(1e-3),
                ..SimOptions::default()
            },
            log,
        )?;
        let diff = relative_difference(wil, &d, "tip");
        let _ = writeln!(
            cmp,
            "- {name}: max |tip_Wilson − tip_DOPRI5| / max |tip_DOPRI5| = {diff:.3e} over 0–{} s ({} vs {} steps)",
            wil.report.t_reached, wil.report.stats.steps, d.report.stats.steps
        );
    }
    log.push_str(&cmp);
    log.push('\n');
    Ok(())
}

/// The five free-hub runs of scene 2.2.
struct FreeHub {
    slow: SimResult,
    slow_z: SimResult,
    fast: SimResult,
    fast_z: SimResult,
    full: SimResult,
}

/// Scene 2.2 (paper Fig. 5–7): run the free hub at ω0 = 0.02 and 1.6 rad/s, first and
/// zero order, and the full-order model, and write what the runs show into the log.
fn scene_free_hub(
    models: &Registry<'_>,
    dir: &Path,
    table: &mut RunTable,
    log: &mut String,
) -> Result<FreeHub, String> {
    let _ = writeln!(log, "## Scene 2.2: free hub (paper Fig. 5–7)\n");
    let free = || SimOptions {
        dt_out: Some(0.01),
        ..SimOptions::default()
    };
    let h = FreeHub {
        slow: run_scene(models, dir, "seed_free_slow", free(), log)?,
        slow_z: run_scene(models, dir, "seed_free_slow_zero", free(), log)?,
        fast: run_scene(models, dir, "seed_free_fast", free(), log)?,
        fast_z: run_scene(models, dir, "seed_free_fast_zero", free(), log)?,
        full: run_scene(models, dir, "seed_free_full", free(), log)?,
    };
    for r in [&h.slow, &h.slow_z, &h.fast, &h.fast_z, &h.full] {
        table.row("2.2", r, models);
    }
    let slow_diff = relative_difference(&h.slow_z, &h.slow, "tip");
    let _ = writeln!(
        log,
        "- ω0 = 0.02 rad/s: zero and first order differ by {slow_diff:.3e} of the peak tip deflection\n- ω0 = 1.6 rad/s: zero order {}, first order {}\n- full order: work–energy balance residual (end, max) = ({:.3e}, {:.3e}), momentum balance residual (end, max) = ({:.3e}, {:.3e}), relative\n",
        outcome_word(&h.fast_z),
        outcome_word(&h.fast),
        h.full.balance.energy_relative().0,
        h.full.balance.energy_relative().1,
        h.full.balance.momentum_relative().0,
        h.full.balance.momentum_relative().1,
    );
    Ok(h)
}

/// First against zero order on one quantity.
fn pair(title: &str, a: &SimResult, b: &SimResult, col: &str, y: &str) -> Panel {
    Panel {
        title: title.into(),
        x_label: "t [s]".into(),
        y_label: y.into(),
        // Zero order dashed over the solid first order: where the two coincide (the slow
        // free hub, Fig. 5) both stay visible.
        series: [
            Some(curve(a, col, "first order")),
            Some(dashed(b, col, "zero order")),
            a.divergence_marker("first order"),
            b.divergence_marker("zero order"),
        ]
        .into_iter()
        .flatten()
        .collect(),
        log: (false, false),
    }
}

/// Fig. 5 and 6: first against zero order, hub rate and tip, at the slow and the fast
/// initial rate (zero and first order agree when slow and part when fast).
fn write_free_hub_figures(dir: &Path, h: &FreeHub) -> Result<(), String> {
    write_svg(
        &dir.join("fig5_free_slow.svg"),
        &[
            pair(
                "ω0 = 0.02 rad/s: hub rate",
                &h.slow,
                &h.slow_z,
                "omega",
                "ω [rad/s]",
            ),
            pair(
                "ω0 = 0.02 rad/s: tip",
                &h.slow,
                &h.slow_z,
                "tip",
                "tip deflection [m]",
            ),
        ],
    )?;
    write_svg(
        &dir.join("fig6_free_fast.svg"),
        &[
            pair(
                "ω0 = 1.6 rad/s: hub rate",
                &h.fast,
                &h.fast_z,
                "omega",
                "ω [rad/s]",
            ),
            pair(
                "ω0 = 1.6 rad/s: tip",
                &h.fast,
                &h.fast_z,
                "tip",
                "tip deflection [m]",
            ),
        ],
    )
}

/// Fig. 7, the drift study: the full-order model against first order, and its energy and
/// angular momentum, which exact kinematics must conserve (a check on the integrator).
fn write_drift_figure(dir: &Path, h: &FreeHub) -> Result<(), String> {
    write_svg(
        &dir.join("fig7_free_full.svg"),
        &[
            Panel {
                title: "ω0 = 1.6 rad/s: full and first order".into(),
                x_label: "t [s]".into(),
                y_label: "tip deflection [m]".into(),
                series: vec![
                    curve(&h.full, "tip", "full order"),
                    curve(&h.fast, "tip", "first order"),
                ],
                log: (false, false),
            },
            Panel {
                title: "full order: energy and angular momentum (exact kinematics)".into(),
                x_label: "t [s]".into(),
                y_label: "relative change".into(),
                series: vec![
                    relative_series(&h.full, "energy"),
                    relative_series(&h.full, "momentum"),
                ],
                log: (false, false),
            },
        ],
    )
}

/// Assemble `report.md` from the run table and the scene log, and write it atomically so
/// a failed demo never leaves a half-written report.
fn write_report(dir: &Path, table: &RunTable, log: &str) -> Result<String, String> {
    let table = &table.0;
    let report = format!(
        "# kanegen demo: the paper's scenes\n\n{table}\n{log}Files: one CSV and one SVG per run (`<model>_<integrator>.*`), and fig4_spinup.svg, fig5_free_slow.svg, fig6_free_fast.svg, fig7_free_full.svg.\n"
    );
    write_atomic(&dir.join("report.md"), report.as_bytes())?;
    Ok(report)
}

/// Run the demo into `dir`. Returns the report text (also written to `dir/report.md`).
///
/// # Errors
/// A missing seed model, an integration failure that is not divergence, or a file error.
pub fn run_demo(models: &Registry<'_>, dir: &Path) -> Result<String, String> {
    let mut log = String::new();
    let mut table = RunTable::new();
    let spin = scene_spinup(models, dir, &mut table, &mut log)?;
    wilson_against_dopri(models, dir, &spin, &mut log)?;
    let free = scene_free_hub(models, dir, &mut table, &mut log)?;
    write_free_hub_figures(dir, &free)?;
    write_drift_figure(dir, &free)?;
    write_report(dir, &table, &log)
}

fn relative_series(r: &SimResult, column: &str) -> Series {
    let t = r.table.column("t").unwrap_or_default();
    let v = r.table.column(column).unwrap_or_default();
    let v0 = v.first().copied().unwrap_or(1.0);
    let s = v0.abs().max(f64::MIN_POSITIVE);
    Series::line(
        &format!("({column} − {column}(0)) / |{column}(0)|"),
        t.into_iter().zip(v.iter().map(|x| (x - v0) / s)).collect(),
        4000,
    )
}
