//! The figure of docs/physics.md §10c: the nonlinear order against Exudyn's geometrically
//! exact solution of the Kane 1987 spin-up, and a large-deflection spin-up of the seed plate
//! at the first, full and nonlinear orders.
//!
//! `cargo run --release --example nonlinear_figure` writes `docs/nonlinear.svg` and prints
//! the differences it draws.

use kanegen_cli::output::{Panel, Series, write_svg};
use kanegen_cli::registry::Registry;
use kanegen_cli::scene::{Loaded, Setting};
use kanegen_cli::simulate::{SimOptions, run_scene};

/// The seed plate (Table 1), spun up to Ω = 15 rad/s (above its first frequency, 12.57
/// rad/s) in 1 s: the tip reaches a quarter of the length. Width functions F_1…F_4, so the
/// plate terms of the nonlinear order (A, B, N, κ_yy, κ_xy) all take part.
const PLATE: &str = r#"
name = "seed_fast_spinup_ORDER"
order = "ORDER"
[hub]
motion = "spin_up"
inertia = 0.0
radius = 0.0
steady_rate = 15.0
ramp_time = 1.0
[plate]
length = 1.0
width = 0.5
thickness = 0.0025
youngs_modulus = 7.0e10
poisson_ratio = 0.3
areal_density = 7.5
[modes]
transverse = [2, 4]
stretch_x = [2, 2]
stretch_y = [1, 2]
[simulation]
t_end = 4.0
integrator = "radau5"
rtol = 1.0e-8
atol = 1.0e-10
"#;

/// (t, tip) of a model (a compiled name or a file path) on a grid of `dt`.
fn tip(reg: &Registry<'_>, arg: &str, t_end: f64, dt: f64) -> Result<Vec<(f64, f64)>, String> {
    let loaded = Loaded::open(reg, arg)?;
    let none: [Setting; 0] = [];
    let scene = loaded.with_sets(&none)?;
    let opts = SimOptions {
        t_end: Some(t_end),
        dt_out: Some(dt),
        ..SimOptions::default()
    };
    let r = run_scene(scene.model(), &opts)?;
    let t = r.table.column("t").unwrap_or_default();
    let v = r.table.column("tip").unwrap_or_default();
    Ok(t.into_iter().zip(v).collect())
}

/// The Exudyn reference (t, tip) committed in benches/exudyn/.
fn reference() -> Result<Vec<(f64, f64)>, String> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("benches/exudyn/kane1987_reference.csv");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with('t'))
        .map(|l| {
            let (t, v) = l.split_once(',').ok_or("two columns")?;
            Ok((
                t.parse().map_err(|e| format!("{e}"))?,
                v.parse().map_err(|e| format!("{e}"))?,
            ))
        })
        .collect()
}

fn peak(s: &[(f64, f64)]) -> f64 {
    s.iter().fold(0.0f64, |m, p| m.max(p.1.abs()))
}

/// |a − b| / scale along a common grid, floored at 1e-9 for the log axis.
fn gap(a: &[(f64, f64)], b: &[(f64, f64)], scale: f64) -> Vec<(f64, f64)> {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p.0, ((p.1 - q.1).abs() / scale).max(1e-9)))
        .collect()
}

fn worst(s: &[(f64, f64)]) -> f64 {
    s.iter().fold(0.0f64, |m, p| m.max(p.1))
}

fn main() -> Result<(), String> {
    let reg = Registry::new(kanegen::all());
    let exudyn = reference()?;
    let full = tip(&reg, "kane1987_beam", 30.0, 0.01)?;
    let nonlinear = tip(&reg, "kane1987_beam_nonlinear", 30.0, 0.01)?;
    let p = peak(&exudyn);
    let (g_full, g_nl) = (gap(&full, &exudyn, p), gap(&nonlinear, &exudyn, p));
    println!(
        "Kane 1987 beam: largest gap to Exudyn, full {:.3e}, nonlinear {:.3e} of the peak {p:.4} m",
        worst(&g_full),
        worst(&g_nl)
    );

    let dir = std::env::temp_dir().join(format!("kanegen-nonlinear-figure-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut plate = Vec::new();
    for order in ["first", "full", "nonlinear"] {
        let path = dir.join(format!("seed_fast_spinup_{order}.toml"));
        std::fs::write(&path, PLATE.replace("ORDER", order))
            .map_err(|e| format!("{}: {e}", path.display()))?;
        plate.push(tip(&reg, &path.to_string_lossy(), 4.0, 0.002)?);
    }
    let _ = std::fs::remove_dir_all(&dir);
    let pp = peak(&plate[2]);
    let (d_first, d_full) = (gap(&plate[0], &plate[2], pp), gap(&plate[1], &plate[2], pp));
    println!(
        "seed plate, Ω = 15 rad/s in 1 s: peaks first {:.4}, full {:.4}, nonlinear {pp:.4} m; \
         largest difference to the nonlinear order: first {:.3e}, full {:.3e} of its peak",
        peak(&plate[0]),
        peak(&plate[1]),
        worst(&d_first),
        worst(&d_full)
    );

    let line = |label: &str, s: Vec<(f64, f64)>| Series::line(label, s, 4000);
    let panels = [
        Panel {
            title: "Kane 1987 beam (8 m, Ω = 6 rad/s, T = 15 s): |tip − Exudyn| / peak".into(),
            x_label: "t [s]".into(),
            y_label: "gap / peak".into(),
            series: vec![
                line("full order (second-order geometry)", g_full),
                line("nonlinear order", g_nl),
            ],
            log: (false, true),
        },
        Panel {
            title: "Seed plate spun up to Ω = 15 rad/s in 1 s: tip deflection".into(),
            x_label: "t [s]".into(),
            y_label: "tip [m]".into(),
            series: vec![
                line("first order", plate[0].clone()),
                line("full order", plate[1].clone()),
                line("nonlinear order", plate[2].clone()),
            ],
            log: (false, false),
        },
        Panel {
            title: "Seed plate: |tip − nonlinear| / its peak".into(),
            x_label: "t [s]".into(),
            y_label: "difference / peak".into(),
            series: vec![line("first order", d_first), line("full order", d_full)],
            log: (false, true),
        },
    ];
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/nonlinear.svg");
    write_svg(&path, &panels)?;
    println!("wrote {}", path.display());
    Ok(())
}
