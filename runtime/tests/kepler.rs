//! Orders of every integrator on a NONLINEAR problem with an exact solution: the Kepler
//! orbit of `problems::Kepler` (e = ½, one period), exact through Kepler's equation.
//! The linear problems of `integrators.rs` cannot tell a method that is of full order
//! only on linear right-hand sides (e.g. a stage or Newton update that is wrong in the
//! Jacobian's state dependence) from a correct one; this problem can.

use std::f64::consts::TAU;

use kanegen_runtime::Model;
use kanegen_runtime::integrate::{
    ExplicitRk, Integrator, Outcome, OutputSpec, Radau5, Radau9, Settings, by_name, rk,
};
use kanegen_runtime::problems::{ExactSolution, Kepler, fixed, max_error, orders, run, run_named};

/// Max error over one period for each number of steps per period.
fn ladder(steps_per_period: &[u32], make: impl Fn(f64) -> Box<dyn Integrator>) -> Vec<f64> {
    let model = Kepler::new();
    steps_per_period
        .iter()
        .map(|&n| {
            let mut integrator = make(TAU / f64::from(n));
            let (report, samples) = run(&model, integrator.as_mut(), TAU, OutputSpec::Steps);
            assert_eq!(report.outcome, Outcome::Completed);
            let last = samples.last().expect("samples");
            assert!((last.t - TAU).abs() <= 1e-9, "ended at {}", last.t);
            max_error(&model, &samples)
        })
        .collect()
}

/// Every observed order within 0.3 of `order` (printed next to the bound), for step
/// counts doubling along the ladder.
fn assert_orders(label: &str, errors: &[f64], order: f64) {
    let p = orders(errors);
    eprintln!("kepler {label}: errors {errors:?}; measured orders {p:.3?}; asserted {order} ± 0.3");
    for o in p {
        assert!(
            (o - order).abs() < 0.3,
            "{label}: order {o}, expected {order}"
        );
    }
}

#[test]
fn exact_solution_satisfies_the_equations() {
    // Independent of every integrator: the closed form conserves energy −1/2 and momentum
    // √(1 − e²), and its second derivative (central difference) is −q/|q|³.
    let m = Kepler::new();
    let (mut q, mut u) = ([0.0; 2], [0.0; 2]);
    for k in 0..50 {
        let t = 0.1 + 0.12 * f64::from(k);
        m.exact(t, &mut q, &mut u);
        let o = m.outputs(m.info().hub_at(t), &q, &u);
        assert!((o.energy + 0.5).abs() < 1e-14, "energy {}", o.energy);
        assert!(
            (o.momentum - 0.75f64.sqrt()).abs() < 1e-14,
            "momentum {}",
            o.momentum
        );
        let h = 1e-4;
        let (mut qp, mut qm, mut up) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        m.exact(t + h, &mut qp, &mut up);
        m.exact(t - h, &mut qm, &mut up);
        let mut f = [0.0; 2];
        m.forcing(m.info().hub_at(t), &q, &u, &mut f);
        for i in 0..2 {
            let acc = (qp[i] - 2.0 * q[i] + qm[i]) / (h * h);
            assert!((acc - f[i]).abs() < 1e-6, "t {t}: q̈ {acc} vs {}", f[i]);
            let vel = (qp[i] - qm[i]) / (2.0 * h);
            assert!((vel - u[i]).abs() < 1e-7, "t {t}: q̇ {vel} vs {}", u[i]);
        }
    }
    m.exact(TAU, &mut q, &mut u);
    assert!(
        (q[0] - 0.5).abs() < 1e-14 && q[1].abs() < 1e-14,
        "periodic: {q:?}"
    );
}

#[test]
fn structural_methods_are_second_order() {
    for name in ["wilson-theta", "newmark", "hht", "generalized-alpha"] {
        let e = ladder(&[400, 800, 1600], |h| {
            let settings = Settings {
                newton_rtol: 1e-13,
                ..fixed(h)
            };
            by_name(name, &settings).unwrap()
        });
        assert_orders(name, &e, 2.0);
    }
}

#[test]
fn explicit_runge_kutta_methods_reach_their_orders() {
    for (label, tableau, steps, order) in [
        ("rk4", &rk::RK4, [200, 400, 800], 4.0),
        ("dopri5", &rk::DOPRI5, [200, 400, 800], 5.0),
    ] {
        let e = ladder(&steps, |h| -> Box<dyn Integrator> {
            Box::new(ExplicitRk::fixed(tableau, h).unwrap())
        });
        assert_orders(label, &e, order);
    }
    // DOP853 approaches its order 8 from below on this orbit (the pericentre passage
    // is pre-asymptotic at coarse steps) and meets the rounding floor (~1e-13) beyond
    // 240 steps: the observed order must rise towards 8 and be within 0.7 of it at the
    // finest pair (measured 6.7 then 7.6); a seventh-order or lower method fails this.
    let e = ladder(&[60, 120, 240], |h| -> Box<dyn Integrator> {
        Box::new(ExplicitRk::fixed(&rk::DOP853, h).unwrap())
    });
    let p = orders(&e);
    eprintln!(
        "kepler dop853: errors {e:?}; measured orders {p:.3?}; asserted rising, last in [7.3, 8.5]"
    );
    assert!(
        p[1] > p[0] && (7.3..8.5).contains(&p[1]),
        "dop853 orders {p:?}"
    );
}

#[test]
fn radau5_is_fifth_order() {
    let e = ladder(&[100, 200, 400], |h| -> Box<dyn Integrator> {
        let settings = Settings {
            step: h,
            rtol: 1e-14,
            atol: 1e-14,
            ..Settings::default()
        };
        Box::new(Radau5::fixed(&settings).unwrap())
    });
    assert_orders("radau5", &e, 5.0);
}

#[test]
fn radau9_is_ninth_order() {
    // Nonlinear, state-dependent Jacobian: the transformed Newton iteration and the
    // five-stage coefficients must give order 9 here too (±0.7; measured 8.85, 8.6: at 30
    // steps per period the pericentre is pre-asymptotic, beyond 160 rounding sets in).
    let e = ladder(&[40, 80, 160], |h| -> Box<dyn Integrator> {
        let settings = Settings {
            step: h,
            rtol: 1e-14,
            atol: 1e-14,
            ..Settings::default()
        };
        Box::new(Radau9::fixed(&settings).unwrap())
    });
    let p = orders(&e);
    eprintln!("kepler radau9: errors {e:?}; measured orders {p:.3?}; asserted 9 ± 0.7");
    for o in p {
        assert!((o - 9.0).abs() < 0.7, "radau9: order {o}, expected 9");
    }
}

#[test]
fn adaptive_errors_follow_the_tolerance() {
    let model = Kepler::new();
    for name in ["dopri5", "dop853", "radau5", "radau9"] {
        let mut rows = Vec::new();
        // Half decades 1e-5 ..= 1e-11.
        for k in 10..=22 {
            let tol = 10f64.powf(-f64::from(k) / 2.0);
            let settings = Settings {
                rtol: tol,
                atol: tol,
                ..Settings::default()
            };
            let (report, samples) = run_named(&model, name, &settings, TAU);
            assert_eq!(report.outcome, Outcome::Completed, "{name}");
            rows.push((tol, max_error(&model, &samples), report.stats.steps));
        }
        // The least-squares slope of log error on log tol over the 13 points, not the
        // slope between the two ends: at 1e-5 radau9 takes 18 steps an orbit and its error
        // is off the trend (1.2e-3, against 2.7e-5 at 3e-6 and 1.5e-5 at 1e-6), and one
        // such point set the end-to-end slope to 1.48.
        let (x, y): (Vec<f64>, Vec<f64>) = rows
            .iter()
            .map(|&(tol, err, _)| (tol.log10(), err.log10()))
            .unzip();
        let (mx, my) = (mean(&x), mean(&y));
        let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
        let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
        let slope = sxy / sxx;
        eprintln!(
            "kepler {name} (tol, error, steps): {rows:?}; fitted slope {slope:.2}; \
             asserted error < 1000 tol, slope in [0.6, 1.4]"
        );
        for w in rows.windows(2) {
            assert!(w[1].2 > w[0].2, "{name}: tighter tolerance, more steps");
        }
        // The orbit's phase error grows along the period (the pericentre passage
        // dominates), so the global error is a few hundred local tolerances.
        for &(tol, err, _) in &rows {
            assert!(err < 1000.0 * tol, "{name} tol {tol}: error {err}");
        }
        assert!((0.6..1.4).contains(&slope), "{name}: error slope {slope}");
    }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}
