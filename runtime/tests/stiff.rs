//! The stiff pair (ω = 1 beside ω = 1e4): Wilson-θ far beyond the explicit limit, RK4 there.

use kanegen_runtime::Model;
use kanegen_runtime::integrate::stability::{explicit_step_limit, linearized_eigenvalues};
use kanegen_runtime::integrate::{DivergenceReason, Outcome, rk};
use kanegen_runtime::problems::StiffPair;
use kanegen_runtime::problems::{fixed, run_named};

/// RK4's limit for the fast mode: 2√2/ω.
fn rk4_limit() -> f64 {
    2.0 * 2f64.sqrt() / StiffPair::new().omega_fast
}

#[test]
fn linearized_limit_of_rk4_is_two_root_two_over_omega() {
    let model = StiffPair::new();
    let info = model.info();
    let eig = linearized_eigenvalues(&model, 0.0, info.initial_q, info.initial_u).unwrap();
    let mut mags: Vec<f64> = eig.iter().map(|l| l.norm()).collect();
    mags.sort_by(f64::total_cmp);
    assert!(
        (mags[3] - 1e4).abs() < 1e-6 && (mags[0] - 1.0).abs() < 1e-12,
        "{mags:?}"
    );
    let limit = explicit_step_limit(&rk::RK4.stability_polynomial(), &eig).unwrap();
    assert!((limit / rk4_limit() - 1.0).abs() < 1e-6, "limit {limit}");
}

#[test]
fn wilson_theta_stays_bounded_100_times_beyond_the_explicit_limit() {
    let model = StiffPair::new();
    let h = 100.0 * rk4_limit();
    let (report, samples) = run_named(&model, "wilson-theta", &fixed(h), 10.0);
    assert_eq!(report.outcome, Outcome::Completed);
    assert_eq!(
        report.stats.newton_iters, report.stats.steps,
        "linear: one iteration a step"
    );
    // Constant mass and Jacobians: one mass and one Newton factorization, plus one for the
    // shortened last step (10 s is not a multiple of h).
    assert_eq!(report.stats.factorizations, 3);
    // Wilson-θ overshoots on the first step when ωh ≫ 1 (Hilber & Hughes 1978): with
    // a_τ → 2ω²q0 and a_1 = a_0 + (a_τ − a_0)/θ, q_1 → q_0 (1 + (3/θ − 3) (ωh)²/6), here
    // 1 − 0.1429 · 282.8² ≈ −1.14e4: bounded by (ωh)², never growing after that.
    let wh = StiffPair::new().omega_fast * h;
    let overshoot = 1e-3 * (1.0 + (3.0 / 1.4 - 3.0) * wh * wh / 6.0);
    assert!(
        (samples[1].q[1] / overshoot - 1.0).abs() < 1e-3,
        "{}",
        samples[1].q[1]
    );
    let fast_max = samples.iter().map(|s| s.q[1].abs()).fold(0.0, f64::max);
    assert_eq!(
        fast_max,
        samples[1].q[1].abs(),
        "the first step is the largest"
    );
    // Algorithmic damping then removes the unresolved fast mode: the amplitude decays
    // geometrically (spectral radius < 1 as ωh → ∞).
    let window_max = |from: usize| {
        samples[from..from + 20]
            .iter()
            .map(|s| s.q[1].abs().max(s.u[1].abs() / 1e4))
            .fold(0.0, f64::max)
    };
    let rho = (window_max(40) / window_max(20)).powf(1.0 / 20.0);
    let fast_end = samples.last().unwrap().q[1].abs();
    eprintln!(
        "wilson fast mode: first step {:e}, decay per step {rho}",
        samples[1].q[1]
    );
    // The spectral radius of Wilson's amplification matrix at ωh = 282.8, θ = 1.4, is
    // 0.77810 (power iteration on the 3 × 3 matrix of (x, v, a)).
    assert!((rho - 0.7781).abs() < 1e-3, "decay per step {rho}");
    assert!(fast_end < 1e-12, "fast mode not damped: {fast_end}");
    // …while the slow mode is integrated to second order (ωh = 0.028).
    let slow_err = samples
        .iter()
        .map(|s| (s.q[0] - s.t.cos()).abs())
        .fold(0.0, f64::max);
    eprintln!("wilson h = {h:e}: end {fast_end:e}, slow error {slow_err:e}");
    assert!(slow_err < 2e-3, "slow error {slow_err}");
}

#[test]
fn rk4_at_that_step_diverges_with_the_limit_flagged() {
    let model = StiffPair::new();
    let h = 100.0 * rk4_limit();
    let (report, samples) = run_named(&model, "rk4", &fixed(h), 10.0);
    eprintln!("{}", report.outcome);
    let Outcome::Diverged {
        t,
        step,
        reason,
        growth_rate,
        explicit_step_limit_exceeded,
    } = report.outcome
    else {
        panic!("expected divergence, got {:?}", report.outcome);
    };
    assert_eq!(step, h);
    assert!(t < 0.2, "diverged late: t = {t}");
    assert!(
        matches!(reason, DivergenceReason::Bound { .. }),
        "{reason:?}"
    );
    let limit = explicit_step_limit_exceeded.expect("limit flagged");
    assert!((limit / rk4_limit() - 1.0).abs() < 1e-6, "limit {limit}");
    // Per step the fast mode is multiplied by |R(ihω)| = |R(282.8i)| ≈ 2.7e8, i.e. a rate
    // of ln(2.7e8)/h ≈ 690 1/s.
    let rate = growth_rate.expect("growth rate");
    assert!(rate > 100.0, "rate {rate}");
    // Nothing past the last healthy step reaches the observer.
    assert!(samples.iter().all(|s| s.q.iter().all(|x| x.abs() < 1e9)));
}

#[test]
fn rk4_just_inside_the_limit_is_stable() {
    let model = StiffPair::new();
    let (report, samples) = run_named(&model, "rk4", &fixed(0.99 * rk4_limit()), 0.5);
    assert_eq!(report.outcome, Outcome::Completed);
    // |R(ihω)| < 1: the (badly resolved) fast mode decays instead of growing.
    let fast_max = samples.iter().map(|s| s.q[1].abs()).fold(0.0, f64::max);
    assert!(
        fast_max <= 1e-3 * (1.0 + 1e-12),
        "fast mode grew to {fast_max}"
    );
    // The slow mode is fine.
    let slow_err = samples
        .iter()
        .map(|s| (s.q[0] - s.t.cos()).abs())
        .fold(0.0, f64::max);
    assert!(slow_err < 1e-12, "slow error {slow_err}");
}
