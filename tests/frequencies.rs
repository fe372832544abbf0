//! Frequencies of the compiled models: the generated Jacobians against the generated spin
//! matrices, the seed plate's known numbers, the full-order steady state, and the
//! `frequencies` / `campbell` commands end to end.

use std::f64::consts::PI;
use std::path::PathBuf;

use kanegen_cli::analysis as commands;
use kanegen_cli::validation::{Counts, Derived, TABLE1_PLATE};
use kanegen_runtime::analysis::Truncation;
use kanegen_runtime::analysis::frequencies::{self, Stability};
use kanegen_runtime::{Model, Order};

fn model(name: &str) -> &'static dyn Model {
    kanegen::find(name).unwrap_or_else(|| panic!("{name} is compiled"))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

mod common;
use common::kanegen;

fn scratch(name: &str) -> PathBuf {
    common::scratch("freq", name)
}

#[test]
fn generated_jacobians_agree_with_the_generated_spin_matrices() {
    // Zero and first order about the undeformed state; every compiled model, several spins
    // (a free hub held at u[0] = Ω).
    for m in kanegen::all() {
        let info = m.info();
        let truncation = match info.order {
            Order::Zero => Truncation::Zero,
            Order::First => Truncation::First,
            Order::Full | Order::Nonlinear => continue,
        };
        let view = m
            .capabilities()
            .spin_matrices
            .expect("generated models have them");
        for omega in [0.0, 0.7, commands::default_spin(*m), 13.0] {
            let lin = frequencies::linearize(*m, omega).unwrap();
            let d = lin.discrepancy(view, truncation).unwrap();
            assert!(d <= 1e-12, "{} at Ω = {omega}: {d}", info.name);
        }
    }
}

#[test]
fn seed_plate_first_mode_and_southwell_coefficient() {
    let m = model("seed_spinup_omega10");
    let s = frequencies::spectrum(m, 0.0).unwrap();
    let f0 = s.modes[0].frequency_hz;
    // Mode (1,1) is the first cantilever mode, uniform across the width: decoupled from
    // every other assumed mode at rest (orthogonality; ∫F2'' = 0), so its frequency is the
    // beam's closed form ω0² = β1⁴ D/(ρ a⁴), D = E h³/(12(1 − ν²)), to the quadrature.
    let spec = kanegen_testkit::spec("seed_spinup_omega10");
    let p = &spec.plate;
    let mut beta = 1.875f64;
    for _ in 0..50 {
        let g = beta.cos() * beta.cosh() + 1.0;
        let dg = -beta.sin() * beta.cosh() + beta.cos() * beta.sinh();
        beta -= g / dg;
    }
    let d = kanegen_core::plate::rigidity(p.youngs_modulus, p.thickness, p.poisson_ratio);
    let closed = (beta.powi(4) * d / (p.areal_density * p.length.powi(4))).sqrt() / (2.0 * PI);
    eprintln!(
        "f1 = {f0:.12} Hz, closed form {closed:.12} Hz: measured {:.1e}; asserted ≤ 1e-12",
        rel(f0, closed)
    );
    assert!(rel(f0, closed) <= 1e-12);
    assert!(rel(f0, 2.045) <= 1e-3);
    assert_eq!(
        s.linearization.coordinates[s.modes[0].dominant],
        "q_transverse_1_1"
    );
    // First order at small spin: Δω²/Ω² → K_S − 1 = 0.193, the in-plane Southwell
    // coefficient of the rotating cantilever (published 1.193; the runtime's series
    // solution of the rotating beam, independent of the generator, to 1e-4).
    let omega = 0.1;
    let f = frequencies::spectrum(m, omega).unwrap().modes[0].frequency_hz;
    let k = (2.0 * PI).powi(2) * (f * f - f0 * f0) / (omega * omega);
    assert!(rel(k, 0.193) <= 0.01, "Δω²/Ω² = {k}");
    let series = kanegen_runtime::analysis::beam::southwell(
        kanegen_runtime::analysis::beam::Plane::InPlane,
        1,
    );
    eprintln!(
        "Δω²/Ω² = {k:.7}, beam series {series:.7}: measured {:.1e}; asserted ≤ 1e-4",
        rel(k, series)
    );
    assert!(rel(k, series) <= 1e-4, "Δω²/Ω² = {k} vs series {series}");
    // Regression pin (a value this code produced, not evidence): 0.725_011_4/3.75.
    assert!(rel(k, 0.725_011_4 / 3.75) <= 1e-4, "Δω²/Ω² = {k}");
}

#[test]
fn study_plate_is_the_seed_model() {
    // The validation study derives the Table 1 plate from its own description; with the
    // seed counts it must be exactly models/seed_spinup_omega10.toml.
    let compiled = model("seed_spinup_omega10")
        .capabilities()
        .spin_matrices
        .unwrap();
    let derived = Derived::new(&TABLE1_PLATE, Counts::seed([3, 2])).unwrap();
    assert_eq!(derived.spin.nd, compiled.nd);
    for (a, b) in [
        (&derived.spin.mass[..], &compiled.mass[..]),
        (&derived.spin.gyroscopic[..], &compiled.gyroscopic[..]),
        (&derived.spin.stiffness[..], &compiled.stiffness[..]),
        (&derived.spin.spin_zero[..], &compiled.spin_zero[..]),
        (&derived.spin.spin_first[..], &compiled.spin_first[..]),
    ] {
        let scale = b.iter().fold(0.0f64, |s, x| s.max(x.abs()));
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= 1e-12 * scale, "{x} vs {y}");
        }
    }
}

#[test]
fn zero_order_seed_diverges_above_its_first_frequency() {
    let m = model("seed_spinup_omega15_zero");
    let f0 = frequencies::spectrum(m, 0.0).unwrap().modes[0].frequency_hz;
    let s = frequencies::spectrum(m, 15.0).unwrap();
    let first = &s.modes[0];
    assert_eq!(first.stability, Stability::Divergent);
    let expected = -((15.0 / (2.0 * PI)).powi(2) - f0 * f0).sqrt();
    // Up to the weak Coriolis coupling to the stretch modes.
    assert!(
        rel(first.frequency_hz, expected) <= 1e-4,
        "{} vs {expected}",
        first.frequency_hz
    );
    assert!(
        s.modes[1..]
            .iter()
            .all(|m| m.stability == Stability::Stable)
    );
    // The first-order model at the same spin is stable and stiffer.
    let p = frequencies::spectrum(model("seed_spinup_omega15"), 15.0).unwrap();
    assert!(p.modes.iter().all(|m| m.stability == Stability::Stable));
    assert!(p.modes[0].frequency_hz > f0);
}

#[test]
fn full_order_free_hub_about_its_steady_state() {
    let full = frequencies::spectrum(model("seed_free_full"), 1.6).unwrap();
    assert!(full.linearization.newton_iterations >= 1);
    assert!(full.linearization.equilibrium.iter().any(|x| *x != 0.0));
    let first = frequencies::spectrum(model("seed_free_fast"), 1.6).unwrap();
    assert_eq!(full.modes.len(), first.modes.len());
    for (a, b) in full.modes.iter().zip(&first.modes) {
        assert!(
            rel(a.frequency_hz, b.frequency_hz) <= 1e-4,
            "{a:?} vs {b:?}"
        );
    }
}

#[test]
fn frequencies_command_prints_json_and_text() {
    let (code, out, err) = kanegen(&[
        "frequencies",
        "seed_spinup_omega10",
        "--omega",
        "10",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["model"], "seed_spinup_omega10");
    assert_eq!(v["omega"], 10.0);
    let f: Vec<f64> = v["frequencies_hz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(f.len(), 9);
    assert!(f.windows(2).all(|w| w[0] <= w[1]), "ascending: {f:?}");
    // A regression pin, not independent evidence: 2.1567 Hz is what kanegen printed when
    // this test was written. The first-order frequencies are checked against independent
    // values by `validate-frequencies` (Wright et al. 1982, the power-series beam) and
    // tests/linear.rs (poles of the exact plant).
    assert!(rel(f[0], 2.1567) <= 1e-4, "{}", f[0]);

    let (code, out, _) = kanegen(&["frequencies", "seed_spinup_omega15_zero", "--omega", "15"]);
    assert_eq!(code, 0);
    assert!(out.contains("DIVERGENT"), "{out}");
    assert!(out.contains("−σ/2π"), "{out}");

    let (code, _, err) = kanegen(&["frequencies", "no_such_model"]);
    assert_eq!(code, 1);
    assert!(err.contains("unknown model"), "{err}");
    let (code, _, err) = kanegen(&["frequencies", "seed_spinup_omega10", "--omega", "inf"]);
    assert_eq!(code, 1);
    assert!(err.contains("not finite"), "{err}");
}

#[test]
fn campbell_command_writes_csv_and_svg() {
    let dir = scratch("campbell");
    let csv = dir.join("campbell.csv");
    let svg = dir.join("campbell.svg");
    let (code, out, err) = kanegen(&[
        "campbell",
        "seed_spinup_omega10",
        "--omega",
        "0:20:0.5",
        "--plot",
        svg.to_str().unwrap(),
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("zero order: unstable from Ω = 12.84"), "{out}");
    // Independent evidence for the 12.84: the zero order has no stiffening, so it diverges
    // where the spin reaches the first non-rotating bending frequency, which for this
    // cantilever (a = 1 m, h = 2.5 mm, E = 7e10 Pa, ν = 0.3, ρ = 7.5 kg/m²) is the beam's
    // 3.5160 √(D / (ρ a⁴)) up to the plate's small Poisson effect (Leissa 1973: within
    // 0.5 %).
    let d = 7.0e10 * 0.0025f64.powi(3) / (12.0 * (1.0 - 0.3f64.powi(2)));
    let beam = 3.5160 * (d / 7.5f64).sqrt();
    let printed: f64 = out
        .split("unstable from Ω = ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|w| {
            w.trim_end_matches(|c: char| !c.is_ascii_digit())
                .parse()
                .ok()
        })
        .expect("the critical spin in the output");
    assert!(
        rel(printed, beam) <= 5e-3,
        "critical spin {printed} vs beam {beam}"
    );
    assert!(out.contains("first order: stable"), "{out}");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 42);
    assert!(text.starts_with("omega_rad_s,spin_hz,zero_1_hz"));
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));

    let (code, out, _) = kanegen(&["campbell", "seed_free_full", "--omega", "0:2:1"]);
    assert_eq!(code, 0);
    assert!(out.lines().next().unwrap().contains("full_1_hz"), "{out}");

    let (code, _, err) = kanegen(&["campbell", "seed_spinup_omega10", "--omega", "0:20"]);
    assert_eq!(code, 1);
    assert!(err.contains("FROM:TO:STEP"), "{err}");
    let blocker = dir.join("plain");
    std::fs::write(&blocker, b"x").unwrap();
    let bad = blocker.join("c.svg");
    let (code, _, err) = kanegen(&[
        "campbell",
        "seed_spinup_omega10",
        "--omega",
        "0:1:1",
        "--plot",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    // Refused before computing, the message naming the flag and what is wrong.
    assert!(
        err.contains("error: --plot") && err.contains("cannot write into"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The nonlinear order's new terms are of degree ≥ 3 in the beam's equations (no membrane
/// shear without width modes), so about the spinning equilibrium (undeflected, stretched)
/// its frequencies are the full order's exactly; a plate with width modes adds the degree-2
/// coupling β2 (s_y + r_x) N, which vanishes at rest and shifts them under spin.
#[test]
fn nonlinear_frequencies_about_the_spinning_equilibrium() {
    let full = model("kane1987_beam");
    let nl = model("kane1987_beam_nonlinear");
    assert_eq!(nl.info().order, Order::Nonlinear);
    for omega in [0.0, 3.0, 6.0] {
        let a = frequencies::spectrum(full, omega).unwrap().modes;
        let b = frequencies::spectrum(nl, omega).unwrap().modes;
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(&b) {
            assert!(
                rel(x.frequency_hz, y.frequency_hz) <= 1e-9,
                "beam at Ω = {omega}: {} vs {} Hz",
                x.frequency_hz,
                y.frequency_hz
            );
        }
    }
    // The seed-size plate with width modes: equal at rest, apart under spin.
    let text = |order: &str| {
        format!(
            "name = \"nl_plate_{order}\"\norder = \"{order}\"\n[hub]\nmotion = \"spin_up\"\n\
             inertia = 0.0\nsteady_rate = 15.0\nramp_time = 1.0\n[plate]\nlength = 1.0\n\
             width = 0.5\nthickness = 0.0025\nyoungs_modulus = 7.0e10\npoisson_ratio = 0.3\n\
             areal_density = 7.5\n[modes]\ntransverse = [2, 4]\nstretch_x = [2, 2]\n\
             stretch_y = [1, 2]\n"
        )
    };
    let derive = |order: &str| -> &'static dyn Model {
        let t = text(order);
        let spec = kanegen_codegen::model::parse_model("plate.toml", &t).unwrap();
        Box::leak(Box::new(kanegen_cli::interpreted::Interpreted::derive(
            &spec,
            "plate.toml",
            &t,
        )))
    };
    let (full, nl) = (derive("full"), derive("nonlinear"));
    let modes = |m: &dyn Model, w: f64| frequencies::spectrum(m, w).unwrap().modes;
    let (a, b) = (modes(full, 0.0), modes(nl, 0.0));
    for (x, y) in a.iter().zip(&b) {
        assert!(rel(x.frequency_hz, y.frequency_hz) <= 1e-9, "plate at rest");
    }
    let (a, b) = (modes(full, 15.0), modes(nl, 15.0));
    let shift = a
        .iter()
        .zip(&b)
        .map(|(x, y)| rel(x.frequency_hz, y.frequency_hz))
        .fold(0.0f64, f64::max);
    println!("plate at Ω = 15: largest relative shift nonlinear vs full {shift:e}");
    assert!(
        shift > 1e-5,
        "the membrane-shear coupling shifts the spinning plate's modes"
    );
}
