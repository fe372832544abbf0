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

fn peak_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

#[test]
#[ignore = "minutes: run by .ci/run in release"]
fn largest_accepted_model_generates_within_limits() {
    if let Ok(order) = std::env::var("KANEGEN_LIMITS_CASE") {
        let text = largest(&order);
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
    for order in ["zero", "first", "full", "nonlinear"] {
        let text = largest(order);
        assert!(
            kanegen_codegen::model::parse_model("models/largest.toml", &text).is_ok(),
            "{order}: the largest model must be accepted"
        );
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
            "largest accepted {order}-order model ({modes}): generated in {secs:.1} s, \
             peak memory {peak_mib:.0} MiB, {} lines",
            result[2]
        );
        assert!(secs <= 60.0, "{order}: {secs} s > 60 s");
        assert!(peak_mib <= 4096.0, "{order}: {peak_mib} MiB > 4 GiB");
    }
}
