//! Nonlinear mass matrices: Newton inside Wilson-θ, conservation laws.

use kanegen_runtime::Model;
use kanegen_runtime::integrate::{
    IntegrateError, Outcome, OutputSpec, Run, Settings, by_name, simulate,
};
use kanegen_runtime::problems;
use kanegen_runtime::problems::{DoublePendulum, SpinningSpring};
use kanegen_runtime::problems::{fixed, run_named};

fn energy_drift(model: &dyn Model, samples: &[problems::Sample]) -> f64 {
    let e0 = model
        .outputs(model.info().hub_at(0.0), &samples[0].q, &samples[0].u)
        .energy;
    samples
        .iter()
        .map(|s| (model.outputs(model.info().hub_at(s.t), &s.q, &s.u).energy - e0).abs() / e0.abs())
        .fold(0.0, f64::max)
}

#[test]
fn newton_converges_on_the_double_pendulum_and_conserves_energy() {
    let model = DoublePendulum::new();
    let mut drifts = Vec::new();
    for h in [4e-3, 2e-3, 1e-3] {
        let (report, samples) = run_named(&model, "wilson-theta", &fixed(h), 5.0);
        assert_eq!(report.outcome, Outcome::Completed);
        let s = report.stats;
        let per_step = s.newton_iters as f64 / s.steps as f64;
        eprintln!("h = {h}: {per_step:.2} Newton iterations a step, {s:?}");
        assert!(s.newton_iters > s.steps, "Newton must iterate");
        assert!(per_step <= 4.0, "{per_step} iterations a step");
        // Full Newton: one residual, one Jacobian, one factorization per iteration.
        assert_eq!(s.jac_evals, s.newton_iters);
        assert_eq!(s.rhs_evals, s.newton_iters + 1);
        drifts.push(energy_drift(&model, &samples));
    }
    eprintln!("wilson energy drift {drifts:?}");
    assert!(drifts[2] < 1e-4, "drift {}", drifts[2]);
    // Wilson-θ is second order: the energy error falls 4× per halving of h.
    for w in drifts.windows(2) {
        assert!(
            (3.5..4.5).contains(&(w[0] / w[1])),
            "drift ratios: {drifts:?}"
        );
    }
}

#[test]
fn explicit_methods_conserve_the_double_pendulum_energy() {
    let model = DoublePendulum::new();
    let (_, rk4) = run_named(&model, "rk4", &fixed(1e-3), 5.0);
    let tight = Settings {
        rtol: 1e-10,
        atol: 1e-10,
        ..Settings::default()
    };
    let (_, dopri) = run_named(&model, "dopri5", &tight, 5.0);
    let (d_rk4, d_dopri) = (energy_drift(&model, &rk4), energy_drift(&model, &dopri));
    eprintln!("energy drift: rk4 {d_rk4:e}, dopri5 {d_dopri:e}");
    assert!(d_rk4 < 1e-9 && d_dopri < 1e-8);
}

#[test]
fn free_hub_with_spring_conserves_energy_and_momentum() {
    let model = SpinningSpring::new();
    for (name, settings, tol) in [
        ("wilson-theta", fixed(1e-3), 1e-4),
        ("rk4", fixed(1e-3), 1e-10),
        (
            "dopri5",
            Settings {
                rtol: 1e-10,
                atol: 1e-10,
                ..Settings::default()
            },
            1e-8,
        ),
    ] {
        let (report, samples) = run_named(&model, name, &settings, 10.0);
        assert_eq!(report.outcome, Outcome::Completed);
        let o0 = model.outputs(model.info().hub_at(0.0), &samples[0].q, &samples[0].u);
        let (mut de, mut dh): (f64, f64) = (0.0, 0.0);
        for s in &samples {
            let o = model.outputs(model.info().hub_at(s.t), &s.q, &s.u);
            de = de.max((o.energy - o0.energy).abs() / o0.energy);
            dh = dh.max((o.momentum - o0.momentum).abs() / o0.momentum);
        }
        eprintln!(
            "{name}: energy drift {de:e}, momentum drift {dh:e}, {:?}",
            report.stats
        );
        assert!(de < tol && dh < tol, "{name}: {de} {dh}");
    }
}

#[test]
fn newton_failure_is_an_error_not_a_panic() {
    let model = DoublePendulum::new();
    let settings = Settings {
        step: 0.5,
        newton_max_iter: 2,
        ..Settings::default()
    };
    let mut integrator = by_name("wilson-theta", &settings).unwrap();
    let err = simulate(
        &model,
        integrator.as_mut(),
        &Run::new(5.0, OutputSpec::Steps),
        &mut |_, _, _| std::ops::ControlFlow::Continue(()),
        None,
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            IntegrateError::NewtonNotConverged { iterations: 2, .. }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("Newton did not converge"));
}
