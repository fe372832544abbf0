//! The library API `kanegen_runtime::simulation`: sampling schedules against closed-form
//! solutions, the callback's control, divergence as a result, invalid sample times.

use std::ops::ControlFlow;

use kanegen_runtime::Method;
use kanegen_runtime::integrate::{IntegrateError, Outcome, State};
use kanegen_runtime::problems::{HarmonicOscillator, SpinningSpring};
use kanegen_runtime::simulation::{Sampling, Simulation, frequencies};

/// m ẍ = −m ω² x, x(0) = 1, ẋ(0) = 0.5 (the problem's documented start).
fn exact(omega: f64, t: f64) -> (f64, f64) {
    let (s, c) = (omega * t).sin_cos();
    (c + 0.5 / omega * s, -omega * s + 0.5 * c)
}

#[test]
fn chosen_sample_times_follow_the_exact_solution() {
    let model = HarmonicOscillator::new(3.0);
    let times = vec![0.0, 0.0, 0.123, 1.0, 2.5, 2.5000001, 7.0, 10.0];
    for method in [Method::Dop853, Method::Dopri5, Method::Radau5] {
        let run = Simulation::new(&model)
            .method(method)
            .tolerances(1e-11, 1e-13)
            .t_end(10.0)
            .sampling(Sampling::At(times.clone()))
            .run()
            .unwrap();
        assert!(run.completed());
        let got: Vec<f64> = run.samples.iter().map(|s| s.t).collect();
        assert_eq!(got, times, "{method}: one sample per time asked, in order");
        for s in &run.samples {
            let (x, v) = exact(3.0, s.t);
            assert!(
                (s.q[0] - x).abs() < 1e-6,
                "{method} t={}: {} vs {x}",
                s.t,
                s.q[0]
            );
            assert!(
                (s.u[0] - v).abs() < 1e-5,
                "{method} t={}: {} vs {v}",
                s.t,
                s.u[0]
            );
            // E = ½ m v² + ½ m ω² x², m = 2.
            let e = v * v + 9.0 * x * x;
            assert!((s.energy - e).abs() < 1e-5 * e, "{method}: energy");
        }
    }
}

#[test]
fn interval_and_chosen_times_sample_the_same_steps() {
    // Sampling never changes the steps: an interval and the same times listed agree.
    let model = SpinningSpring::new();
    let base = Simulation::new(&model)
        .method(Method::Dopri5)
        .tolerances(1e-8, 1e-10)
        .t_end(2.0);
    let every = base.clone().sampling(Sampling::Every(0.25)).run().unwrap();
    let times: Vec<f64> = (0..=8).map(|k| k as f64 * 0.25).collect();
    let at = base.sampling(Sampling::At(times)).run().unwrap();
    assert_eq!(every.samples, at.samples);
    assert_eq!(every.report.stats, at.report.stats);
}

#[test]
fn free_hub_outputs_are_the_state_and_conserve_momentum() {
    let model = SpinningSpring::new();
    let run = Simulation::new(&model)
        .method(Method::Dop853)
        .tolerances(1e-11, 1e-13)
        .t_end(3.0)
        .run()
        .unwrap();
    assert!(run.completed() && !run.diverged());
    assert_eq!(run.report.samples, run.samples.len());
    for s in &run.samples {
        assert_eq!((s.theta, s.omega), (s.q[0], s.u[0]));
        // (J + m r²) ω with J = m = 1, from the state, not the model's output.
        let h = (1.0 + s.q[1] * s.q[1]) * s.u[0];
        assert!((s.momentum - h).abs() < 1e-12 * h.abs());
    }
    let (end, max) = run.momentum_drift();
    assert!(end.abs() <= max && max < 1e-9, "momentum drift {max:e}");
    // max_tip_from: the largest |r| over the second half, against the samples directly.
    let direct = run
        .samples
        .iter()
        .filter(|s| s.t >= 1.5)
        .map(|s| s.q[1].abs())
        .fold(0.0, f64::max);
    assert_eq!(run.max_tip_from(1.5), direct);
    assert!(run.max_tip() >= direct);
}

#[test]
fn callback_stops_the_run_and_sees_every_step() {
    let model = HarmonicOscillator::new(1.0);
    let mut seen = Vec::new();
    let report = Simulation::new(&model)
        .method(Method::Rk4)
        .step(0.01)
        .t_end(5.0)
        .run_with(&mut |s| {
            seen.push(s.t);
            if s.t >= 1.0 - 1e-9 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .unwrap();
    assert!(matches!(report.outcome, Outcome::Stopped { t } if (t - 1.0).abs() < 1e-9));
    // t = 0 and 100 steps of 0.01.
    assert_eq!(seen.len(), 101);
    assert_eq!(report.samples, 101);
}

#[test]
fn divergence_is_a_result_with_the_healthy_samples() {
    // RK4's stability limit on the imaginary axis is ω h = 2√2; ω h = 5 diverges.
    let model = HarmonicOscillator::new(100.0);
    let run = Simulation::new(&model)
        .method(Method::Rk4)
        .step(0.05)
        .t_end(10.0)
        .sampling(Sampling::Every(0.05))
        .run()
        .unwrap();
    assert!(run.diverged() && !run.completed());
    let Outcome::Diverged {
        t,
        explicit_step_limit_exceeded,
        ..
    } = run.report.outcome
    else {
        unreachable!()
    };
    assert!(t < 10.0);
    let limit = explicit_step_limit_exceeded.expect("the step exceeds RK4's limit");
    assert!((limit - 2.0 * 2f64.sqrt() / 100.0).abs() < 1e-3 * limit);
    assert!(!run.samples.is_empty());
    assert!(run.samples.iter().all(|s| s.q[0].is_finite() && s.t <= t));
}

#[test]
fn invalid_sample_times_and_settings_are_errors() {
    let model = HarmonicOscillator::new(1.0);
    for times in [vec![1.0, 0.5], vec![0.0, 11.0], vec![f64::NAN], vec![-1.0]] {
        let err = Simulation::new(&model)
            .t_end(10.0)
            .sampling(Sampling::At(times.clone()))
            .run()
            .err()
            .unwrap_or_else(|| panic!("{times:?} accepted"));
        assert!(
            matches!(
                err,
                IntegrateError::InvalidSetting {
                    name: "sample time",
                    ..
                }
            ),
            "{times:?}: {err}"
        );
    }
    let err = Simulation::new(&model)
        .method(Method::Rk4)
        .step(-1.0)
        .run()
        .expect_err("negative step");
    assert!(
        matches!(err, IntegrateError::InvalidSetting { name: "step", .. }),
        "{err}"
    );
    let err = Simulation::new(&model)
        .sampling(Sampling::Every(0.0))
        .run()
        .expect_err("zero interval");
    assert!(
        matches!(err, IntegrateError::InvalidSetting { .. }),
        "{err}"
    );
}

#[test]
fn a_start_state_replaces_the_initial_one() {
    let model = HarmonicOscillator::new(2.0);
    let start = State {
        t: 1.0,
        q: vec![0.0],
        u: vec![2.0],
    };
    let run = Simulation::new(&model)
        .method(Method::Dop853)
        .tolerances(1e-11, 1e-13)
        .start(start)
        .t_end(2.0)
        .sampling(Sampling::At(vec![1.0, 2.0]))
        .run()
        .unwrap();
    // x(t) = sin(2 (t − 1)) from x(1) = 0, ẋ(1) = 2.
    assert_eq!(run.samples[0].q[0], 0.0);
    assert!((run.samples[1].q[0] - 2f64.sin()).abs() < 1e-8);
}

#[test]
fn frequencies_of_a_spinning_spring_match_the_closed_form() {
    // m r̈ = m r Ω² − k (r − r0): f = √(k/m − Ω²)/2π, k = 50, m = 1.
    for omega in [0.0, 2.0, 6.0] {
        let s = frequencies(&SpinningSpring::new(), omega).unwrap();
        assert_eq!(s.modes.len(), 1);
        let f = (50.0f64 - omega * omega).sqrt() / (2.0 * std::f64::consts::PI);
        assert!(
            (s.modes[0].frequency_hz - f).abs() < 1e-9 * f,
            "Ω = {omega}"
        );
    }
    assert!(frequencies(&SpinningSpring::new(), f64::NAN).is_err());
}
