//! The paper's scenes (docs/physics.md §8) end to end: what kanegen must show.
//!
//! Scene 2.1 (Fig. 4): prescribed spin-up; scene 2.2 (Fig. 5–7): free hub.

use kanegen_cli::simulate::{SimOptions, SimResult, simulate};
use kanegen_runtime::integrate::Outcome;

fn run(name: &str, opts: SimOptions) -> SimResult {
    let m = kanegen::find(name).unwrap_or_else(|| panic!("model {name} compiled"));
    simulate(m, &opts).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn opts(integrator: &str, step: Option<f64>, dt_out: f64) -> SimOptions {
    SimOptions {
        integrator: Some(integrator.into()),
        step,
        dt_out: Some(dt_out),
        ..SimOptions::default()
    }
}

/// max |tip| over rows with t in [t0, t1].
fn max_tip_in(r: &SimResult, t0: f64, t1: f64) -> f64 {
    let t = r.table.column("t").unwrap();
    let tip = r.table.column("tip").unwrap();
    t.iter()
        .zip(&tip)
        .filter(|(t, _)| **t >= t0 && **t <= t1)
        .fold(0.0f64, |m, (_, v)| m.max(v.abs()))
}

#[test]
fn spin_up_first_order_stays_bounded_with_residual_vibration() {
    for (name, peak_max) in [("seed_spinup_omega10", 0.05), ("seed_spinup_omega15", 0.08)] {
        let r = run(name, opts("wilson-theta", Some(1e-4), 1e-3));
        assert!(
            matches!(r.report.outcome, Outcome::Completed),
            "{name}: {}",
            r.report.outcome
        );
        let peak = max_tip_in(&r, 0.0, 5.0);
        assert!(peak > 1e-3 && peak < peak_max, "{name}: ramp peak {peak}");
        // After the ramp (T = 5 s): a small residual vibration that neither grows nor
        // vanishes (Wilson-θ's numerical damping is slight at this step).
        let early = max_tip_in(&r, 6.0, 13.0);
        let late = max_tip_in(&r, 13.0, 20.0);
        assert!(
            early > 1e-6 && early < 0.1 * peak,
            "{name}: residual {early}"
        );
        assert!(
            late < 1.5 * early && late > 0.3 * early,
            "{name}: {early} then {late}"
        );
    }
}

#[test]
fn spin_up_zero_order_diverges_above_the_first_frequency() {
    let r = run(
        "seed_spinup_omega15_zero",
        opts("wilson-theta", Some(1e-4), 1e-3),
    );
    let Outcome::Diverged { t, growth_rate, .. } = r.report.outcome else {
        panic!("zero order at 15 rad/s must diverge: {}", r.report.outcome);
    };
    // ω(t) passes the first natural frequency (≈ 12.9 rad/s) during the ramp; the
    // divergence needs some e-folding times after that.
    assert!(t > 2.5 && t < 20.0, "diverged at {t}");
    assert!(growth_rate.is_some_and(|g| g > 0.0));
    // The same spin rate in first order stays bounded: the dynamic stiffening.
    let first = run(
        "seed_spinup_omega15",
        opts("wilson-theta", Some(1e-4), 1e-3),
    );
    assert!(first.max_tip() < 0.1);
}

#[test]
fn wilson_at_the_paper_step_agrees_with_tight_dormand_prince() {
    let w = run(
        "seed_spinup_omega10",
        opts("wilson-theta", Some(1e-4), 1e-2),
    );
    let d = run(
        "seed_spinup_omega10",
        SimOptions {
            integrator: Some("dopri5".into()),
            rtol: Some(1e-10),
            atol: Some(1e-12),
            dt_out: Some(1e-2),
            ..SimOptions::default()
        },
    );
    let diff = kanegen_cli::demo::relative_difference(&w, &d, "tip");
    // Wilson-θ is second order: at h = 1e-4 its error is far below the physics.
    assert!(diff < 1e-5, "relative difference {diff}");
    assert!(diff > 0.0);
}

#[test]
fn free_hub_slow_first_and_zero_order_are_close() {
    let first = run("seed_free_slow", opts("wilson-theta", Some(1e-3), 0.05));
    let zero = run(
        "seed_free_slow_zero",
        opts("wilson-theta", Some(1e-3), 0.05),
    );
    assert!(!first.diverged() && !zero.diverged());
    let tip = kanegen_cli::demo::relative_difference(&zero, &first, "tip");
    let omega = kanegen_cli::demo::relative_difference(&zero, &first, "omega");
    assert!(tip < 0.1, "tip differs by {tip} of its peak");
    assert!(omega < 0.05, "ω differs by {omega} of its peak");
}

#[test]
fn free_hub_fast_zero_order_diverges_first_order_bounded() {
    let first = run("seed_free_fast", opts("wilson-theta", Some(1e-3), 0.05));
    let zero = run(
        "seed_free_fast_zero",
        opts("wilson-theta", Some(1e-3), 0.05),
    );
    assert!(matches!(first.report.outcome, Outcome::Completed));
    assert!(first.max_tip() < 0.6, "{}", first.max_tip());
    assert!(zero.diverged(), "{}", zero.report.outcome);
}

#[test]
fn full_order_conserves_energy_and_momentum_to_the_integrators_accuracy() {
    // Wilson-θ is second order: the drift must fall about 4× per halving of the step,
    // i.e. it is the integrator's error, not the model's.
    let drift = |h: f64| {
        let mut o = opts("wilson-theta", Some(h), 0.01);
        o.t_end = Some(20.0);
        let r = run("seed_free_full", o);
        assert!(matches!(r.report.outcome, Outcome::Completed));
        (r.energy_drift().1, r.momentum_drift().1)
    };
    let (e1, h1) = drift(2e-3);
    let (e2, h2) = drift(1e-3);
    assert!(e1 < 1e-4 && h1 < 1e-4, "drift {e1} {h1}");
    assert!(e2 < e1 / 3.0, "energy drift {e1} → {e2}");
    assert!(h2 < h1 / 3.0, "momentum drift {h1} → {h2}");
}
