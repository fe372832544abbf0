//! Orders of convergence and work counts against exact solutions.

use kanegen_runtime::integrate::{Outcome, Settings};
use kanegen_runtime::problems::{HarmonicOscillator, TwoDof};
use kanegen_runtime::problems::{fixed, max_error, orders, run_named};

const T_END: f64 = 10.0;

fn fixed_errors(name: &str, steps: &[f64]) -> Vec<f64> {
    let model = HarmonicOscillator::new(1.0);
    steps
        .iter()
        .map(|&h| {
            let (report, samples) = run_named(&model, name, &fixed(h), T_END);
            assert_eq!(report.outcome, Outcome::Completed);
            let n = (T_END / h).round() as usize;
            assert_eq!(report.stats.steps, n, "{name} h = {h}");
            let per_step = if name == "rk4" { 4 } else { 1 };
            assert_eq!(report.stats.rhs_evals, per_step * n + 1, "{name} h = {h}");
            assert_eq!(samples.len(), n + 1);
            max_error(&model, &samples)
        })
        .collect()
}

/// The measured orders at steps 0.1, 0.05, 0.025, 0.0125 are within 0.15 of `order`.
fn assert_order(name: &str, order: f64) {
    let errors = fixed_errors(name, &[0.1, 0.05, 0.025, 0.0125]);
    let p = orders(&errors);
    eprintln!("{name}: errors {errors:?} orders {p:?}");
    for o in p {
        assert!((o - order).abs() < 0.15, "{name}: order {o}");
    }
}

#[test]
fn rk4_is_fourth_order_on_the_harmonic_oscillator() {
    assert_order("rk4", 4.0);
}

#[test]
fn wilson_theta_is_second_order_on_the_harmonic_oscillator() {
    assert_order("wilson-theta", 2.0);
}

#[test]
fn dopri5_error_follows_the_tolerance() {
    let model = HarmonicOscillator::new(1.0);
    let mut last_steps = 0;
    let mut rows = Vec::new();
    for k in 3..=10 {
        let tol = 10f64.powi(-k);
        let settings = Settings {
            rtol: tol,
            atol: tol,
            ..Settings::default()
        };
        let (report, samples) = run_named(&model, "dopri5", &settings, T_END);
        assert_eq!(report.outcome, Outcome::Completed);
        let s = report.stats;
        // hinit costs one evaluation beyond the first; six per attempted step (FSAL).
        assert_eq!(s.rhs_evals, 2 + 6 * (s.steps + s.rejected), "tol {tol}");
        assert!(s.steps > last_steps, "tighter tolerance, more steps");
        last_steps = s.steps;
        let err = max_error(&model, &samples);
        rows.push((tol, err, s.steps, s.rejected));
    }
    eprintln!("dopri5 (tol, error, steps, rejected): {rows:?}");
    // REGRESSION PIN, not evidence: step counts this controller (Hairer's PI, β = 0.04)
    // and hinit produced; a change flags a controller change. The validation is the
    // error bounds and slopes below.
    let steps: Vec<usize> = rows.iter().map(|r| r.2).collect();
    assert_eq!(steps, [12, 18, 27, 42, 65, 102, 161, 254]);
    for &(tol, err, _, _) in &rows {
        assert!(
            err < 30.0 * tol && err > 0.01 * tol,
            "tol {tol}: error {err}"
        );
    }
    // Steps grow like tol^(-1/5): ten thousand times tighter, ~6.3× the steps.
    let ratio = rows[7].2 as f64 / rows[3].2 as f64;
    assert!((4.0..9.0).contains(&ratio), "step ratio {ratio}");
    // Error is proportional to the tolerance: slope of log error vs log tol near 1.
    let slope = (rows[7].1 / rows[1].1).log10() / (rows[7].0 / rows[1].0).log10();
    assert!((0.8..1.2).contains(&slope), "slope {slope}");
}

#[test]
fn two_dof_converges_for_every_method() {
    let model = TwoDof::new();
    for (name, h, order) in [("rk4", 0.02, 4.0), ("wilson-theta", 0.01, 2.0)] {
        let errs: Vec<f64> = [h, h / 2.0, h / 4.0]
            .iter()
            .map(|&h| max_error(&model, &run_named(&model, name, &fixed(h), 20.0).1))
            .collect();
        let p = orders(&errs);
        eprintln!("two-dof {name}: {errs:?} orders {p:?}");
        for o in p {
            assert!((o - order).abs() < 0.2, "{name}: order {o}");
        }
    }
    let settings = Settings {
        rtol: 1e-9,
        atol: 1e-9,
        ..Settings::default()
    };
    let (_, samples) = run_named(&model, "dopri5", &settings, 20.0);
    let err = max_error(&model, &samples);
    assert!(err < 1e-7, "dopri5 two-dof error {err}");
}
