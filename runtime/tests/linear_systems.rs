//! Linear systems: the 2-DOF system with known modes, and a linear problem whose Jacobian
//! depends on t (the situation of a linear scene under a prescribed spin-up).

use kanegen_runtime::Model;
use kanegen_runtime::integrate::Settings;
use kanegen_runtime::integrate::stability::linearized_eigenvalues;
use kanegen_runtime::problems;
use kanegen_runtime::problems::{Mathieu, TwoDof};
use kanegen_runtime::problems::{Sample, fixed, orders, run_named};

#[test]
fn two_dof_linearization_has_the_known_modes() {
    let model = TwoDof::new();
    let info = model.info();
    let mut eig = linearized_eigenvalues(&model, 0.0, info.initial_q, info.initial_u).unwrap();
    eig.sort_by(|a, b| a.norm().total_cmp(&b.norm()).then(a.im.total_cmp(&b.im)));
    let modes = model.modes();
    assert!((modes[0].omega - 1.0).abs() < 1e-15 && (modes[1].omega - 3.0).abs() < 1e-15);
    for (pair, mode) in eig.chunks(2).zip(modes) {
        for (l, sign) in pair.iter().zip([-1.0, 1.0]) {
            let wd = mode.omega * (1.0 - mode.zeta * mode.zeta).sqrt();
            assert!(
                (l.re + mode.zeta * mode.omega).abs() < 1e-12,
                "{l} vs {mode:?}"
            );
            assert!((l.im - sign * wd).abs() < 1e-12, "{l} vs {mode:?}");
        }
    }
}

#[test]
fn two_dof_modes_decouple_in_the_simulation() {
    // Projected on a mode shape, the simulated motion is a damped oscillator at that
    // mode's frequency: its energy decays as exp(−2ζωt) on average.
    let model = TwoDof::new();
    let settings = Settings {
        rtol: 1e-10,
        atol: 1e-12,
        ..Settings::default()
    };
    let (_, samples) = run_named(&model, "dopri5", &settings, 200.0);
    for mode in model.modes() {
        let energy = |s: &Sample| {
            let eta = mode.shape[0] * s.q[0] + mode.shape[1] * s.q[1];
            let deta = mode.shape[0] * s.u[0] + mode.shape[1] * s.u[1];
            // Over many periods this energy decays at the rate 2ζω (it oscillates about that
            // mean within a period, hence the long run).
            0.5 * (deta * deta + mode.omega * mode.omega * eta * eta)
        };
        let (first, last) = (energy(&samples[0]), energy(samples.last().unwrap()));
        let t = samples.last().unwrap().t;
        let rate = -(last / first).ln() / t;
        let expected = 2.0 * mode.zeta * mode.omega;
        eprintln!(
            "mode ω = {}: decay rate {rate:.5}, expected {expected:.5}",
            mode.omega
        );
        assert!(
            (rate - expected).abs() < 0.05 * expected,
            "{rate} vs {expected}"
        );
    }
}

fn reference(model: &Mathieu, t_end: f64) -> Vec<f64> {
    let settings = Settings {
        rtol: 1e-12,
        atol: 1e-14,
        ..Settings::default()
    };
    let mut integrator = kanegen_runtime::integrate::by_name("dopri5", &settings).unwrap();
    let (_, s) = problems::run(
        model,
        integrator.as_mut(),
        t_end,
        kanegen_runtime::integrate::OutputSpec::Interval(0.5),
    );
    s.iter().flat_map(|s| [s.q[0], s.u[0]]).collect()
}

#[test]
fn wilson_linear_path_handles_time_dependent_jacobians() {
    let model = Mathieu::new();
    let t_end = 10.0;
    let exact = reference(&model, t_end);
    let mut errors = Vec::new();
    for h in [0.02, 0.01, 0.005] {
        let mut integrator =
            kanegen_runtime::integrate::by_name("wilson-theta", &fixed(h)).unwrap();
        let (report, s) = problems::run(
            &model,
            integrator.as_mut(),
            t_end,
            kanegen_runtime::integrate::OutputSpec::Interval(0.5),
        );
        // One Newton iteration (linear), a refactorization every step (J depends on t).
        assert_eq!(report.stats.newton_iters, report.stats.steps);
        assert_eq!(report.stats.factorizations, report.stats.steps + 1);
        let got: Vec<f64> = s.iter().flat_map(|s| [s.q[0], s.u[0]]).collect();
        errors.push(
            got.iter()
                .zip(&exact)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max),
        );
    }
    let p = orders(&errors);
    eprintln!("wilson on Mathieu: {errors:?}, orders {p:?}");
    for o in p {
        assert!((o - 2.0).abs() < 0.1, "order {o}");
    }
}
