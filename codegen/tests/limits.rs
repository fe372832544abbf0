//! The largest models `kanegen check` accepts generate within the limits docs/limits.md
//! promises (60 s, 4 GB on a 2-core machine). Ignored by default (minutes of work);
//! `.ci/run` runs it in release:
//!
//! `cargo test --release -p kanegen-codegen --test limits -- --ignored --nocapture`
//!
//! Each model is generated in a child process (this test binary re-run with
//! `KANEGEN_LIMITS_CASE`), so its peak memory (VmHWM) is its own.

use std::time::Instant;

use kanegen_codegen::model::limits;

/// The largest accepted model of an order: every family at its limit, a free hub.
fn largest(order: &str) -> String {
    let t = match order {
        "full" => limits::MAX_TRANSVERSE_FULL,
        "nonlinear" => limits::MAX_TRANSVERSE_NONLINEAR,
        _ => limits::MAX_TRANSVERSE,
    };
    // Near-square transverse counts (the shape the limit was measured with); at the
    // nonlinear order every mode across the width ([1, 8]: the most terms of A, B and the
    // membrane shear, measured the costliest of [4, 2], [2, 4], [1, 8]).
    let nx = (1..=t)
        .rev()
        .find(|n| t % n == 0 && n * n <= t)
        .unwrap_or(1);
    let (tx, ty) = if order == "nonlinear" {
        (1, t)
    } else {
        (t / nx, nx)
    };
    let s = limits::MAX_STRETCH / 2;
    format!(
        "order = \"{order}\"\n[hub]\nmotion = \"free\"\ninertia = 500.0\n[plate]\n\
         length = 4.0\nwidth = 1.5\nthickness = 0.003\nyoungs_modulus = 7.0e10\n\
         poisson_ratio = 0.3\nareal_density = 8.1\n[modes]\ntransverse = [{tx}, {ty}]\n\
         stretch_x = [{s}, 2]\nstretch_y = [{s}, 2]\n"
    )
}

/// The largest accepted `[[panel]]` model of an order (docs/physics.md §10b): 63 degrees
/// of freedom on a free hub (the most a panel model has), each panel at its order's
/// transverse limit where the total allows it. Full order: three wings of [5, 4] (the
/// order's 20 each) with tip masses and stretch_x [2, 1] on the first — measured the
/// costliest beside [4, 5] and [2, 10] wings; zero and first order: one wing of [62, 1]
/// (beside [8, 7] with stretch_x [6, 1], and three [5, 4] wings: all under 2 s).
fn largest_panels(order: &str) -> String {
    let wing = |k: usize, transverse: &str, stretch: &str| {
        format!(
            "[[panel]]\nname = \"w{k}\"\nmount_angle = {}\nlength = 4.0\nwidth = 1.5\n\
             thickness = 0.003\nyoungs_modulus = 7.0e10\npoisson_ratio = 0.3\n\
             areal_density = 8.1\n[panel.modes]\ntransverse = {transverse}\n{stretch}\
             [panel.tip_mass]\nmass = 2.0\n",
            0.7 * k as f64
        )
    };
    let panels = if order == "full" {
        let t = limits::MAX_TRANSVERSE_FULL;
        assert_eq!(t, 20, "restate the largest full-order panel model");
        (0..3)
            .map(|k| {
                wing(
                    k,
                    "[5, 4]",
                    if k == 0 { "stretch_x = [2, 1]\n" } else { "" },
                )
            })
            .collect::<String>()
    } else {
        wing(0, "[62, 1]", "")
    };
    format!(
        "order = \"{order}\"\n[hub]\nmotion = \"free\"\ninertia = 500.0\nradius = 1.0\n{panels}"
    )
}

/// The model text of a case: an order (`largest`) or `panels-<order>` (`largest_panels`).
fn case_text(case: &str) -> String {
    match case.strip_prefix("panels-") {
        Some(order) => largest_panels(order),
        None => largest(case),
    }
}

fn peak_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

#[test]
#[ignore = "minutes: run by .ci/run in release"]
fn largest_accepted_model_generates_within_limits() {
    if let Ok(case) = std::env::var("KANEGEN_LIMITS_CASE") {
        let text = case_text(&case);
        let start = Instant::now();
        let g = kanegen_codegen::generate("models/largest.toml", &text)
            .unwrap_or_else(|e| panic!("the largest accepted model must generate: {e}"));
        let secs = start.elapsed().as_secs_f64();
        println!(
            "RESULT {secs:.3} {} {}",
            peak_kib().unwrap_or(0),
            g.source.lines().count()
        );
        return;
    }
    for order in [
        "zero",
        "first",
        "full",
        "nonlinear",
        "panels-zero",
        "panels-first",
        "panels-full",
    ] {
        let text = case_text(order);
        let spec = kanegen_codegen::model::parse_model("models/largest.toml", &text)
            .unwrap_or_else(|e| panic!("{order}: the largest model must be accepted: {e:#?}"));
        if order.starts_with("panels-") {
            assert_eq!(spec.shape().dof, 63, "{order}: the most a panel model has");
        }
        let out = std::process::Command::new(std::env::current_exe().unwrap())
            .args([
                "--exact",
                "largest_accepted_model_generates_within_limits",
                "--ignored",
                "--nocapture",
            ])
            .env("KANEGEN_LIMITS_CASE", order)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{order}: {stdout}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let result: Vec<f64> = stdout
            .lines()
            .find_map(|l| l.strip_prefix("RESULT "))
            .unwrap_or_else(|| panic!("{order}: no result in {stdout}"))
            .split_whitespace()
            .map(|v| v.parse().unwrap())
            .collect();
        let (secs, peak_mib) = (result[0], result[1] / 1024.0);
        let modes = text
            .lines()
            .filter(|l| l.contains("= ["))
            .collect::<Vec<_>>()
            .join(", ");
        println!(
            "largest accepted model, case {order} ({modes}): generated in {secs:.1} s, \
             peak memory {peak_mib:.0} MiB, {} lines",
            result[2]
        );
        assert!(secs <= 60.0, "{order}: {secs} s > 60 s");
        assert!(peak_mib <= 4096.0, "{order}: {peak_mib} MiB > 4 GiB");
    }
}
