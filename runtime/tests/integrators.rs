//! Newmark, HHT-α, generalized-α, DOP853, Radau5 and Radau9: orders against exact
//! solutions, spectral radii, Newton skipped on linear problems, stiff efficiency, dense
//! output, conservation.

use kanegen_runtime::Model;
use kanegen_runtime::integrate::{
    AlphaParameters, ExplicitRk, GeneralizedAlpha, Integrator, Outcome, OutputSpec, Radau5, Radau9,
    Settings, by_name, rk,
};
use kanegen_runtime::problems;
use kanegen_runtime::problems::{
    DoublePendulum, ExactSolution, HarmonicOscillator, SpinningSpring, TwoDof,
};
use kanegen_runtime::problems::{ManyModes, fixed, max_error, orders, run, run_named};
use nalgebra::Matrix3;

const STRUCTURAL: [&str; 3] = ["newmark", "hht", "generalized-alpha"];

/// Errors of a fixed-step integrator (built by `make` for each step) on `model` to `t_end`.
fn ladder<M: ExactSolution>(
    model: &M,
    steps: &[f64],
    t_end: f64,
    make: impl Fn(f64) -> Box<dyn Integrator>,
) -> Vec<f64> {
    steps
        .iter()
        .map(|&h| {
            let mut integrator = make(h);
            let (report, samples) = run(model, integrator.as_mut(), t_end, OutputSpec::Steps);
            assert_eq!(report.outcome, Outcome::Completed);
            max_error(model, &samples)
        })
        .collect()
}

fn assert_orders(label: &str, errors: &[f64], order: f64) {
    let p = orders(errors);
    eprintln!("{label}: errors {errors:?} orders {p:.3?}");
    for o in p {
        assert!(
            (o - order).abs() < 0.2,
            "{label}: order {o}, expected {order}"
        );
    }
}

#[test]
fn newmark_hht_and_generalized_alpha_are_second_order() {
    let ho = HarmonicOscillator::new(1.0);
    let two = TwoDof::new();
    for name in STRUCTURAL {
        let make = |h| by_name(name, &fixed(h)).unwrap();
        let e = ladder(&ho, &[0.1, 0.05, 0.025, 0.0125], 10.0, make);
        assert_orders(&format!("{name} oscillator"), &e, 2.0);
        let e = ladder(&two, &[0.02, 0.01, 0.005], 20.0, make);
        assert_orders(&format!("{name} two-dof (damped)"), &e, 2.0);
    }
}

#[test]
fn dop853_is_eighth_order() {
    let ho = HarmonicOscillator::new(1.0);
    let make = |h| -> Box<dyn Integrator> { Box::new(ExplicitRk::fixed(&rk::DOP853, h).unwrap()) };
    let e = ladder(&ho, &[0.5, 0.25, 0.125], 10.0, make);
    assert_orders("dop853 oscillator", &e, 8.0);
    let e = ladder(&TwoDof::new(), &[0.4, 0.2, 0.1], 20.0, make);
    assert_orders("dop853 two-dof", &e, 8.0);
}

#[test]
fn radau5_is_fifth_order() {
    let make = |h| -> Box<dyn Integrator> {
        let settings = Settings {
            step: h,
            rtol: 1e-13,
            atol: 1e-13,
            ..Settings::default()
        };
        Box::new(Radau5::fixed(&settings).unwrap())
    };
    let e = ladder(
        &HarmonicOscillator::new(1.0),
        &[0.4, 0.2, 0.1, 0.05],
        10.0,
        make,
    );
    assert_orders("radau5 oscillator", &e, 5.0);
    let e = ladder(&TwoDof::new(), &[0.2, 0.1, 0.05], 20.0, make);
    assert_orders("radau5 two-dof", &e, 5.0);
}

#[test]
fn radau9_is_ninth_order() {
    // Fixed steps (Newton to rounding level), step sizes above the rounding floor (the
    // finest errors are ~1e-11–1e-12): each halving must gain 2^9 ≈ 512, within ±0.7 in
    // the exponent (an order-8 method gains 256, a stage-order-5 one 64).
    let make = |h| -> Box<dyn Integrator> {
        let settings = Settings {
            step: h,
            rtol: 1e-14,
            atol: 1e-14,
            ..Settings::default()
        };
        Box::new(Radau9::fixed(&settings).unwrap())
    };
    let check = |label: &str, e: &[f64]| {
        let p = orders(e);
        eprintln!("{label}: errors {e:?} orders {p:.3?}; asserted 9 ± 0.7");
        for o in p {
            assert!((o - 9.0).abs() < 0.7, "{label}: order {o}, expected 9");
        }
    };
    let e = ladder(&HarmonicOscillator::new(1.0), &[2.0, 1.0, 0.5], 10.0, make);
    check("radau9 oscillator", &e);
    let e = ladder(&TwoDof::new(), &[0.8, 0.4, 0.2], 20.0, make);
    check("radau9 two-dof", &e);
}

#[test]
fn adaptive_errors_follow_the_tolerance() {
    let model = TwoDof::new();
    for name in ["dop853", "radau5", "radau9"] {
        let mut rows = Vec::new();
        for k in [4, 6, 8, 10] {
            let tol = 10f64.powi(-k);
            let settings = Settings {
                rtol: tol,
                atol: tol,
                ..Settings::default()
            };
            let (report, samples) = run_named(&model, name, &settings, 20.0);
            assert_eq!(report.outcome, Outcome::Completed);
            rows.push((tol, max_error(&model, &samples), report.stats.steps));
        }
        eprintln!("{name} (tol, error, steps): {rows:?}");
        for w in rows.windows(2) {
            assert!(w[1].2 > w[0].2, "{name}: tighter tolerance, more steps");
        }
        for &(tol, err, _) in &rows {
            assert!(err < 100.0 * tol, "{name} tol {tol}: error {err}");
        }
        let slope = (rows[3].1 / rows[0].1).log10() / (rows[3].0 / rows[0].0).log10();
        assert!((0.6..1.4).contains(&slope), "{name}: error slope {slope}");
    }
}

#[test]
fn dense_outputs_keep_the_accuracy_of_the_steps() {
    let model = TwoDof::new();
    for (name, tol, bound) in [("dop853", 1e-10, 1e-8), ("radau5", 1e-8, 1e-6)] {
        let settings = Settings {
            rtol: tol,
            atol: tol,
            ..Settings::default()
        };
        let mut integrator = by_name(name, &settings).unwrap();
        let (report, samples) = run(
            &model,
            integrator.as_mut(),
            20.0,
            OutputSpec::Interval(0.01),
        );
        assert_eq!(samples.len(), 2001);
        assert!(report.stats.steps < 1000);
        let dense = max_error(&model, &samples);
        let (_, at_steps) = run_named(&model, name, &settings, 20.0);
        let steps = max_error(&model, &at_steps);
        eprintln!("{name}: dense {dense:e}, at steps {steps:e}");
        assert!(dense < bound, "{name}: dense error {dense}");
        assert!(dense < 10.0 * steps.max(tol), "{name}: {dense} vs {steps}");
    }
}

/// Max over the samples of |q − q_exact| and of |u − u_exact|, separately.
fn q_and_u_errors<M: ExactSolution>(model: &M, samples: &[problems::Sample]) -> (f64, f64) {
    let n = model.info().dof();
    let (mut q, mut u) = (vec![0.0; n], vec![0.0; n]);
    let (mut eq, mut eu) = (0.0f64, 0.0f64);
    for s in samples {
        model.exact(s.t, &mut q, &mut u);
        for i in 0..n {
            eq = eq.max((s.q[i] - q[i]).abs());
            eu = eu.max((s.u[i] - u[i]).abs());
        }
    }
    (eq, eu)
}

#[test]
fn radau9_dense_output_is_as_accurate_as_its_steps() {
    // Samples every 0.01 s between steps of ~0.1–0.2 s. From the second step on, the
    // dense output is the degree-8 Hermite interpolant in q over the last two steps: its q
    // must stay within 3× the error at the steps (the collocation polynomial, O(h⁶),
    // measured 5.5e-8 / 5.7e-9 against 1.8e-9 / 4.6e-11 at the steps, fails this). Its
    // u, the derivative, is O(h⁸) (measured 2.1e-8 and 8.5e-10: up to 18× the error of u
    // at the steps; the collocation polynomial's u is 150 tol at tol 1e-10); the first
    // step of a run interpolates with the collocation polynomial. Over the whole run q
    // within 3 tol, u within 10 tol.
    let model = TwoDof::new();
    for tol in [1e-8, 1e-10] {
        let settings = Settings {
            rtol: tol,
            atol: tol,
            ..Settings::default()
        };
        let mut integrator = by_name("radau9", &settings).unwrap();
        let (report, samples) = run(
            &model,
            integrator.as_mut(),
            20.0,
            OutputSpec::Interval(0.01),
        );
        assert_eq!(samples.len(), 2001);
        let (_, at_steps) = run_named(&model, "radau9", &settings, 20.0);
        let first_step = at_steps[1].t;
        let (steps_q, steps_u) = q_and_u_errors(&model, &at_steps);
        let later: Vec<_> = samples
            .iter()
            .filter(|s| s.t > first_step)
            .cloned()
            .collect();
        let (dense_q, dense_u) = q_and_u_errors(&model, &samples);
        let (later_q, _) = q_and_u_errors(&model, &later);
        eprintln!(
            "radau9 tol {tol:e}: {} steps (the first to {first_step:.3} s); dense q \
             {dense_q:.2e} (after the first step {later_q:.2e}), u {dense_u:.2e}; at the \
             steps q {steps_q:.2e}, u {steps_u:.2e}",
            report.stats.steps
        );
        assert!(report.stats.steps * 5 < samples.len(), "{:?}", report.stats);
        assert!(later_q < 3.0 * steps_q, "{later_q} vs {steps_q}");
        assert!(
            dense_q < 3.0 * tol && dense_u < 10.0 * tol,
            "{dense_q}, {dense_u}"
        );
    }
}

#[test]
fn linear_problems_skip_newton() {
    let model = TwoDof::new();
    for name in STRUCTURAL {
        let (report, _) = run_named(&model, name, &fixed(0.01), 20.0);
        let s = report.stats;
        assert_eq!(s.newton_iters, s.steps, "{name}: one iteration a step");
        // Constant Jacobians: the Newton matrix is factored once (plus the mass matrix, and
        // once more for the last step, which lands on t_end within rounding of h).
        assert!(s.factorizations <= 3, "{name}: {s:?}");
    }
    // Radau5: after the first step the Jacobian is seen to be constant, and each step is
    // one exact iteration.
    let settings = Settings {
        rtol: 1e-8,
        atol: 1e-8,
        ..Settings::default()
    };
    for (name, nit) in [("radau5", 7), ("radau9", 12)] {
        let (report, _) = run_named(&model, name, &settings, 20.0);
        let s = report.stats;
        eprintln!("{name} two-dof: {s:?}");
        assert!(
            s.newton_iters <= s.steps + s.rejected + nit,
            "{name} iterated on a linear problem: {s:?}"
        );
    }
}

/// The amplification matrix of one step of the family on ẍ = −ω²x at ωh = `wh` (h = 1),
/// built column by column from basis states, in the balanced variables (x, u/ω, a/ω²) (a
/// similarity transform of (x, hu, h²a): same eigenvalues, entries of order one).
fn amplification(p: AlphaParameters, wh: f64) -> Matrix3<f64> {
    let model = HarmonicOscillator::new(wh);
    let mut g = GeneralizedAlpha::new("generalized-alpha", p, &fixed(1.0)).unwrap();
    let scale = [1.0, wh, wh * wh];
    let mut a = Matrix3::zeros();
    for c in 0..3 {
        let mut e = [0.0; 3];
        e[c] = scale[c];
        g.restart(&model, 0.0, &[e[0]], &[e[1]], &[e[2]]).unwrap();
        g.step(&model, 1.0).unwrap();
        a[(0, c)] = g.q()[0] / scale[0];
        a[(1, c)] = g.u()[0] / scale[1];
        a[(2, c)] = g.aux()[0] / scale[2];
    }
    a
}

fn spectral_radius(a: &Matrix3<f64>) -> f64 {
    a.complex_eigenvalues()
        .iter()
        .map(|l| l.norm())
        .fold(0.0, f64::max)
}

#[test]
fn generalized_alpha_spectral_radius_at_infinity_is_the_requested_rho() {
    for rho in [0.0, 0.25, 0.5, 0.8, 0.9, 1.0] {
        let p = AlphaParameters::generalized_alpha(rho).unwrap();
        let radii: Vec<f64> = [1e2, 1e4, 1e6]
            .iter()
            .map(|&wh| spectral_radius(&amplification(p, wh)))
            .collect();
        eprintln!("ρ∞ = {rho}: spectral radius at ωh = 1e2, 1e4, 1e6: {radii:.6?}");
        // Triple eigenvalue −ρ∞ at infinity: the radius approaches it like (ωh)^(−2/3).
        assert!((radii[2] - rho).abs() < 1e-3, "ρ∞ = {rho}: {}", radii[2]);
        assert!((radii[2] - rho).abs() <= (radii[0] - rho).abs() + 1e-9);
        // Low frequency: no damping of the resolved modes (second order).
        let low = spectral_radius(&amplification(p, 1e-2));
        assert!((1.0 - low).abs() < 1e-5, "ρ(ωh = 0.01) = {low}");
    }
    // HHT-α: ρ∞ = (1 − α)/(1 + α); Newmark: 1.
    for alpha in [0.0, 0.05, 0.1, 1.0 / 3.0] {
        let r = spectral_radius(&amplification(AlphaParameters::hht(alpha).unwrap(), 1e6));
        let expect = (1.0 - alpha) / (1.0 + alpha);
        assert!(
            (r - expect).abs() < 1e-3,
            "hht α = {alpha}: {r} vs {expect}"
        );
    }
    let r = spectral_radius(&amplification(AlphaParameters::newmark(), 1e6));
    assert!((r - 1.0).abs() < 1e-9, "newmark: {r}");
}

#[test]
fn radau5_takes_orders_of_magnitude_fewer_steps_than_explicit_methods_on_many_modes() {
    let model = ManyModes::new();
    let settings = Settings {
        rtol: 1e-6,
        atol: 1e-9,
        ..Settings::default()
    };
    let mut results = Vec::new();
    for name in ["radau5", "dopri5", "dop853"] {
        let (report, samples) = run_named(&model, name, &settings, 10.0);
        assert_eq!(report.outcome, Outcome::Completed, "{name}");
        let err = displacement_error(&model, &samples);
        eprintln!(
            "{name}: {:?}, max displacement error {err:.3e}",
            report.stats
        );
        assert!(err < 1e-5, "{name}: error {err}");
        results.push(report.stats);
    }
    let (radau, dopri, dop853) = (results[0], results[1], results[2]);
    assert!(
        100 * radau.steps < dopri.steps && 100 * radau.steps < dop853.steps,
        "radau5 {} steps against dopri5 {} and dop853 {}",
        radau.steps,
        dopri.steps,
        dop853.steps
    );
    assert!(100 * radau.rhs_evals < dopri.rhs_evals);
    // Two matrices (real and complex) per factorization, reused across steps.
    assert!(radau.factorizations < 2 * radau.steps, "{radau:?}");
}

#[test]
fn radau9_meets_the_tolerance_on_a_stiff_problem_with_fewer_evaluations_than_radau5() {
    // Twelve modes from 1 to 1e4 rad/s (stiffness ratio 1e4), exact solution: the error
    // must be within 10 rtol (atol = 1e-3 rtol, the displacements are ≲ 1), the fast modes
    // must not limit the step, and at the tight tolerance the order-9 method must need
    // fewer right-hand sides than radau5 for an error no larger.
    let model = ManyModes::new();
    for rtol in [1e-6, 1e-9] {
        let settings = Settings {
            rtol,
            atol: 1e-3 * rtol,
            ..Settings::default()
        };
        let mut row = Vec::new();
        for name in ["radau9", "radau5"] {
            let (report, samples) = run_named(&model, name, &settings, 10.0);
            assert_eq!(report.outcome, Outcome::Completed, "{name}");
            let err = displacement_error(&model, &samples);
            eprintln!("{name} rtol {rtol:e}: error {err:.2e}, {:?}", report.stats);
            row.push((err, report.stats));
        }
        let [(e9, s9), (e5, s5)] = [row[0], row[1]];
        assert!(e9 < 10.0 * rtol, "radau9 rtol {rtol}: error {e9}");
        assert!(s9.steps < 1000, "radau9 limited by the fast modes: {s9:?}");
        // Three matrices (one real, two complex) per factorization, reused across steps.
        assert!(s9.factorizations < 3 * s9.steps, "{s9:?}");
        if rtol < 1e-8 {
            assert!(
                s9.rhs_evals < s5.rhs_evals && e9 <= e5,
                "radau9 {e9:.2e} with {s9:?} against radau5 {e5:.2e} with {s5:?}"
            );
        }
    }
}

/// Max over the samples of |q − q_exact| (displacements only: at the stability boundary the
/// explicit methods carry rounding-level noise in the fast modes whose velocities, ω = 1e4
/// times larger, dominate a velocity error: dop853 at rtol 1e-6 shows 2.6e-7 in q but
/// 2.6e-3 in u).
fn displacement_error(model: &ManyModes, samples: &[problems::Sample]) -> f64 {
    let (mut q, mut u) = (vec![0.0; 12], vec![0.0; 12]);
    let mut err: f64 = 0.0;
    for s in samples {
        model.exact(s.t, &mut q, &mut u);
        for (a, b) in s.q.iter().zip(&q) {
            err = err.max((a - b).abs());
        }
    }
    err
}

#[test]
fn implicit_methods_converge_on_nonlinear_problems() {
    let pendulum = DoublePendulum::new();
    let spring = SpinningSpring::new();
    let tight = Settings {
        rtol: 1e-9,
        atol: 1e-11,
        ..Settings::default()
    };
    for (model, t_end) in [
        (&pendulum as &dyn Model, 5.0),
        (&spring as &dyn Model, 10.0),
    ] {
        for (name, settings, tol) in [
            ("newmark", fixed(1e-3), 1e-4),
            ("hht", fixed(1e-3), 1e-4),
            ("generalized-alpha", fixed(1e-3), 1e-4),
            ("radau5", tight, 1e-7),
            ("radau9", tight, 1e-7),
            ("dop853", tight, 1e-7),
        ] {
            let (report, samples) = run_named(model, name, &settings, t_end);
            assert_eq!(report.outcome, Outcome::Completed, "{name}");
            let s = report.stats;
            let e0 = model
                .outputs(model.info().hub_at(0.0), &samples[0].q, &samples[0].u)
                .energy;
            let drift = samples
                .iter()
                .map(|x| {
                    (model.outputs(model.info().hub_at(x.t), &x.q, &x.u).energy - e0).abs()
                        / e0.abs()
                })
                .fold(0.0, f64::max);
            eprintln!(
                "{} {name}: energy drift {drift:.3e}, {s:?}",
                model.info().name
            );
            assert!(drift < tol, "{name}: energy drift {drift}");
            if name != "dop853" {
                assert!(s.newton_iters >= s.steps, "{name}: Newton must iterate");
            }
        }
    }
}

/// Radau5 with a state-dependent M (the reduced systems, the fixed-size solves): fifth
/// order on the double pendulum, whose M(q) varies with cos(θ₁ − θ₂), against a DOP853
/// reference at 1e-13.
#[test]
fn radau5_is_fifth_order_with_a_state_dependent_mass() {
    let model = DoublePendulum::new();
    assert!(!model.info().mass_constant);
    let t_end = 2.0;
    let tight = Settings {
        rtol: 1e-13,
        atol: 1e-13,
        ..Settings::default()
    };
    let (_, reference) = run_named(&model, "dop853", &tight, t_end);
    let exact = reference.last().unwrap();
    assert_eq!(exact.t, t_end);
    let errors: Vec<f64> = [0.02, 0.01, 0.005]
        .iter()
        .map(|&h| {
            let settings = Settings {
                step: h,
                rtol: 1e-13,
                atol: 1e-13,
                ..Settings::default()
            };
            let mut radau = Radau5::fixed(&settings).unwrap();
            let (report, samples) = run(&model, &mut radau, t_end, OutputSpec::Steps);
            assert_eq!(report.outcome, Outcome::Completed);
            eprintln!("h = {h}: {:?}", report.stats);
            let last = samples.last().unwrap();
            assert_eq!(last.t, t_end);
            last.q
                .iter()
                .zip(&exact.q)
                .chain(last.u.iter().zip(&exact.u))
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        })
        .collect();
    let p = orders(&errors);
    eprintln!("radau5 double pendulum: errors {errors:?} orders {p:.3?}");
    for o in p {
        assert!((o - 5.0).abs() < 0.5, "order {o}: {errors:?}");
    }
}

#[test]
fn radau9_conserves_energy_and_momentum_of_the_spinning_spring() {
    // A free hub with a sliding mass on a spring (q-dependent mass matrix, Coriolis terms):
    // energy and angular momentum are invariants of the equations, not of the method, so
    // their drift over 50 s measures the accumulated error; it must shrink with the
    // tolerance and stay below 1e-7 at rtol 1e-9.
    let model = SpinningSpring::new();
    let mut drifts = Vec::new();
    for rtol in [1e-6, 1e-9] {
        let settings = Settings {
            rtol,
            atol: 1e-2 * rtol,
            ..Settings::default()
        };
        let (report, samples) = run_named(&model, "radau9", &settings, 50.0);
        assert_eq!(report.outcome, Outcome::Completed);
        let o0 = model.outputs(model.info().hub_at(0.0), &samples[0].q, &samples[0].u);
        let (mut de, mut dm) = (0.0f64, 0.0f64);
        for x in &samples {
            let o = model.outputs(model.info().hub_at(x.t), &x.q, &x.u);
            de = de.max((o.energy - o0.energy).abs() / o0.energy.abs());
            dm = dm.max((o.momentum - o0.momentum).abs() / o0.momentum.abs());
        }
        eprintln!(
            "radau9 spinning spring rtol {rtol:e}: energy drift {de:.2e}, momentum drift \
             {dm:.2e}, {:?}",
            report.stats
        );
        drifts.push((de, dm));
    }
    let [(e6, m6), (e9, m9)] = [drifts[0], drifts[1]];
    assert!(e9 < 1e-7 && m9 < 1e-7, "rtol 1e-9: {e9:e}, {m9:e}");
    assert!(
        e9 < 0.1 * e6 && m9 < 0.1 * m6,
        "drift not shrinking: {drifts:?}"
    );
}
