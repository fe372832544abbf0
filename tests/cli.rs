//! The `kanegen` binary end to end, as a user runs it.

use std::path::PathBuf;

mod common;
use common::kanegen;

fn scratch(name: &str) -> PathBuf {
    common::scratch("cli", name)
}

#[test]
fn list_shows_every_model_with_order_motion_dof() {
    let (code, out, _) = kanegen(&["list"]);
    assert_eq!(code, 0);
    let line = out
        .lines()
        .find(|l| l.starts_with("seed_spinup_omega10 "))
        .expect("seed listed");
    assert!(
        line.contains("order=first") && line.contains("motion=spin_up") && line.contains("dof=9")
    );
    let free = out
        .lines()
        .find(|l| l.starts_with("seed_free_full "))
        .unwrap();
    assert!(free.contains("order=full") && free.contains("motion=free") && free.contains("dof=10"));
    assert!(!free.contains("parameters="), "{free}");
    let param = out
        .lines()
        .find(|l| l.starts_with("param_free_fast "))
        .unwrap();
    assert!(
        param.ends_with(" parameters=plate.youngs_modulus,plate.areal_density,hub.inertia"),
        "{param}"
    );
    assert_eq!(out.lines().count(), kanegen::all().len());
}

#[test]
fn rhs_prints_udot_and_rejects_bad_input() {
    let (code, out, _) = kanegen(&[
        "rhs",
        "seed_spinup_omega10",
        "--t",
        "2",
        "--q",
        "0,0,0,0.1,0,0,0,0,0",
        "--u",
        "0,0,0,0,0,0,0,0,0",
    ]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    let udot = v["udot"].as_array().unwrap();
    assert_eq!(udot.len(), 9);
    // Cross-check one entry against the library: same solve.
    let m = kanegen::find("seed_spinup_omega10").unwrap();
    let want = kanegen_cli::app::rhs(
        m,
        2.0,
        &[0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0],
        &[0.0; 9],
    )
    .unwrap();
    let got = udot[3].as_f64().unwrap();
    assert!(
        (got - want[3]).abs() <= 1e-14 * want[3].abs(),
        "{got} vs {}",
        want[3]
    );

    let (code, _, err) = kanegen(&["rhs", "seed_free_fast", "--q", "1,2", "--u", "0"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("10 degrees of freedom") && err.contains("theta"),
        "{err}"
    );
    let (code, _, err) = kanegen(&["rhs", "no_such_model", "--q", "1", "--u", "1"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("unknown model") && err.contains("seed_spinup_omega10"),
        "{err}"
    );
}

#[test]
fn check_reports_located_errors() {
    let d = scratch("check");
    let bad = d.join("bad.toml");
    std::fs::write(
        &bad,
        "order = \"first\"\n[hub]\nmotion = \"free\"\n[plate]\nlength = -1.0\nwidth = 0.5\nthickness = 0.01\nyoungs_modulus = 7e10\npoisson_ratio = 0.3\nareal_density = 7.5\n[modes]\ntransverse = [3, 2]\n",
    )
    .unwrap();
    let (code, _, err) = kanegen(&["check", bad.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(
        err.contains("bad.toml:5:10") && err.contains("plate.length"),
        "{err}"
    );
    let seed = concat!(env!("CARGO_MANIFEST_DIR"), "/models/seed_free_full.toml");
    let (code, out, _) = kanegen(&["check", seed]);
    assert_eq!(code, 0, "{out}");
}

#[test]
fn simulate_writes_csv_and_plot_at_exact_output_times() {
    let d = scratch("sim");
    let csv = d.join("run.csv");
    let svg = d.join("run.svg");
    let (code, _, err) = kanegen(&[
        "simulate",
        "seed_free_fast",
        "--t-end",
        "0.5",
        "--step",
        "1e-3",
        "--dt-out",
        "0.1",
        "--out",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("steps 500") && err.contains("wall time"),
        "{err}"
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert!(
        header.starts_with("t,omega,tip,energy,momentum,torque,theta,q_stretch_x_1_1"),
        "{header}"
    );
    assert!(header.ends_with("q_transverse_3_2"));
    let times: Vec<f64> = lines
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(times.len(), 6);
    for (k, t) in times.iter().enumerate() {
        assert!((t - 0.1 * k as f64).abs() < 1e-12, "{t}");
    }
    let plot = std::fs::read_to_string(&svg).unwrap();
    assert!(plot.starts_with("<svg") && plot.contains("hub rate"));
    // No temporary files left behind.
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 2);
}

#[test]
fn divergence_is_a_result_with_its_own_exit_code() {
    let d = scratch("div");
    let csv = d.join("zero.csv");
    let (code, _, err) = kanegen(&[
        "simulate",
        "seed_spinup_omega15_zero",
        "--step",
        "1e-3",
        "--dt-out",
        "0.01",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("DIVERGED") && err.contains("growth rate"),
        "{err}"
    );
    // What was computed was written, up to the divergence (after the 5 s ramp starts).
    let rows = std::fs::read_to_string(&csv).unwrap().lines().count() - 1;
    assert!(rows > 300 && rows < 2000, "{rows}");
}

#[test]
fn explicit_method_beyond_its_limit_is_stopped_with_the_limit() {
    let (code, _, err) = kanegen(&[
        "simulate",
        "seed_spinup_omega10",
        "--integrator",
        "rk4",
        "--step",
        "1e-3",
        "--t-end",
        "1",
    ]);
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("exceeds the explicit stability limit"),
        "{err}"
    );
    assert!(!err.contains("NaN"), "{err}");
}

#[test]
fn inspect_counts_are_reported() {
    let (code, out, _) = kanegen(&["inspect", "seed_spinup_omega10", "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["dof"], 9);
    assert!(v["rhs"]["ratio"].as_f64().unwrap() > 1.0);
}

#[test]
fn structural_method_parameters_are_settable_and_checked() {
    let args = |rho: &str| {
        kanegen(&[
            "simulate",
            "seed_spinup_omega10",
            "--integrator",
            "generalized-alpha",
            "--rho-inf",
            rho,
            "--step",
            "1e-3",
            "--t-end",
            "0.2",
        ])
    };
    let (code, _, err) = args("0.5");
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = args("1.5");
    assert_eq!(code, 1);
    assert!(err.contains("rho_inf") && err.contains("[0, 1]"), "{err}");
}

/// Two identical wings deflected in mirror image, without torque: the angular momentum is
/// zero by symmetry, so the summary says it stays at rounding level instead of quoting a
/// residual "of" a scale of rounding noise (1e-14 kg m²/s: a relative residual of 1 before);
/// deflected alike, the hub turns and the residual is quoted as before.
#[test]
fn momentum_balance_of_a_symmetric_run_is_reported_as_rounding_level() {
    let out = scratch("mirrored").join("run.csv");
    let run = |right: &str| {
        let (code, _, e) = kanegen(&[
            "simulate",
            "two_wings",
            "--set",
            "hub.torque.magnitude=0",
            "--set",
            "panel.left.initial.transverse=[0.02,0,0,0,0,0]",
            "--set",
            &format!("panel.right.initial.transverse=[{right},0,0,0,0,0]"),
            "--t-end",
            "1",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{e}");
        e
    };
    let e = run("-0.02");
    assert!(
        e.contains("momentum balance: H and ∫τ dt stay at rounding level"),
        "{e}"
    );
    let e = run("0.02");
    assert!(e.contains("momentum balance residual (end, max)"), "{e}");
}
