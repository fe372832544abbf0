//! Sampling at exact output times through each method's dense output.

use kanegen_runtime::integrate::{OutputSpec, Settings, by_name};
use kanegen_runtime::problems;
use kanegen_runtime::problems::{ExactSolution, HarmonicOscillator, TwoDof};
use kanegen_runtime::problems::{fixed, max_error, run};

#[test]
fn dopri5_dense_output_matches_the_exact_solution_at_exact_times() {
    let model = TwoDof::new();
    let settings = Settings {
        rtol: 1e-8,
        atol: 1e-10,
        ..Settings::default()
    };
    let dt = 0.01;
    let mut integrator = by_name("dopri5", &settings).unwrap();
    let (report, samples) = run(&model, integrator.as_mut(), 20.0, OutputSpec::Interval(dt));
    // Far fewer steps than samples: the samples come from the continuous extension.
    assert_eq!(samples.len(), 2001);
    assert!(report.stats.steps < 1000, "steps {}", report.stats.steps);
    for (k, s) in samples.iter().enumerate() {
        assert_eq!(s.t, k as f64 * dt, "sample {k} is not at k·dt");
    }
    let err = max_error(&model, &samples);
    eprintln!(
        "dopri5 dense: {} steps, max error {err:e}",
        report.stats.steps
    );
    assert!(err < 1e-7, "dense output error {err}");

    // The same tolerance sampled at the steps themselves is no more accurate: the
    // continuous extension does not degrade the solution.
    let mut integrator = by_name("dopri5", &settings).unwrap();
    let (_, at_steps) = run(&model, integrator.as_mut(), 20.0, OutputSpec::Steps);
    let err_steps = max_error(&model, &at_steps);
    assert!(err < 3.0 * err_steps, "dense {err} vs steps {err_steps}");
}

#[test]
fn dense_output_is_fourth_order_between_steps() {
    // One DOPRI5 step of fixed size h, sampled mid-step: error O(h^5) locally.
    let model = HarmonicOscillator::new(1.0);
    let mut errs = Vec::new();
    for h in [0.4, 0.2, 0.1] {
        let settings = Settings {
            initial_step: Some(h),
            max_step: Some(h),
            rtol: 1.0,
            atol: 1.0,
            ..Settings::default()
        };
        let mut integrator = by_name("dopri5", &settings).unwrap();
        let (report, samples) = run(
            &model,
            integrator.as_mut(),
            h,
            OutputSpec::Interval(h / 3.0),
        );
        assert_eq!(report.stats.steps, 1);
        errs.push(max_error(&model, &samples[1..3]));
    }
    let p: Vec<f64> = problems::orders(&errs);
    eprintln!("dopri5 mid-step errors {errs:?}, local orders {p:?}");
    for o in p {
        assert!(o > 4.7, "local order {o}");
    }
}

#[test]
fn fixed_step_methods_sample_between_steps_with_hermite() {
    let model = HarmonicOscillator::new(1.0);
    for (name, h, tol) in [("rk4", 0.03, 1e-5), ("wilson-theta", 0.003, 1e-4)] {
        let mut integrator = by_name(name, &fixed(h)).unwrap();
        let (_, samples) = run(&model, integrator.as_mut(), 10.0, OutputSpec::Interval(0.1));
        assert_eq!(samples.len(), 101, "{name}");
        assert!(
            samples
                .iter()
                .enumerate()
                .all(|(k, s)| s.t == k as f64 * 0.1)
        );
        let err = max_error(&model, &samples);
        eprintln!("{name} h = {h}: sampled error {err:e}");
        assert!(err < tol, "{name}: {err}");
    }
}

#[test]
fn samples_land_on_step_ends_exactly() {
    // h divides the output interval: the samples are the step values themselves.
    let model = HarmonicOscillator::new(1.0);
    let mut a = by_name("rk4", &fixed(0.125)).unwrap();
    let (_, every) = run(&model, a.as_mut(), 4.0, OutputSpec::Steps);
    let mut b = by_name("rk4", &fixed(0.125)).unwrap();
    let (_, sampled) = run(&model, b.as_mut(), 4.0, OutputSpec::Interval(0.5));
    assert_eq!(sampled.len(), 9);
    for s in &sampled {
        let step = every
            .iter()
            .find(|e| e.t == s.t)
            .expect("a step at the sample time");
        assert_eq!((step.q.clone(), step.u.clone()), (s.q.clone(), s.u.clone()));
    }
    let (mut q, mut u) = ([0.0], [0.0]);
    model.exact(4.0, &mut q, &mut u);
    assert!((sampled[8].q[0] - q[0]).abs() < 1e-5);
}
