//! The slew figure of docs/guide.md: the bang-bang slew of `slew_bang_bang` (first order) and
//! `slew_bang_bang_zero` (zero order), θ, ω, tip deflection and hub torque against time.
//!
//! `cargo run --release --example slew_figure` writes `docs/slew.svg`.

use kanegen_cli::output::{Panel, Series, write_svg};
use kanegen_cli::simulate::{SimOptions, run_scene};

fn main() -> Result<(), String> {
    let opts = SimOptions {
        dt_out: Some(0.005),
        ..SimOptions::default()
    };
    let mut runs = Vec::new();
    for (name, label) in [
        ("slew_bang_bang", "first order"),
        ("slew_bang_bang_zero", "zero order"),
    ] {
        let model = kanegen::find(name).ok_or(format!("model {name} is not compiled"))?;
        runs.push((label, run_scene(model, &opts)?));
    }
    let panel = |column: &str, title: &str, y_label: &str| Panel {
        title: title.into(),
        x_label: "t [s]".into(),
        y_label: y_label.into(),
        series: runs
            .iter()
            .map(|(label, r)| {
                let t = r.table.column("t").unwrap_or_default();
                let v = r.table.column(column).unwrap_or_default();
                Series::line(label, t.into_iter().zip(v).collect(), 4000)
            })
            .collect(),
        log: (false, false),
    };
    let panels = [
        panel(
            "theta",
            "bang-bang slew, τ0 = 0.5 N m, s = 2 s: hub angle (first and zero order coincide at this slow rate)",
            "θ [rad]",
        ),
        panel("omega", "hub rate", "ω [rad/s]"),
        panel("tip", "tip deflection", "u3(a, b/2) [m]"),
        panel("torque", "hub torque", "τ [N m]"),
    ];
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/slew.svg");
    write_svg(&path, &panels)?;
    println!("wrote {}", path.display());
    Ok(())
}
