//! Hub torque laws and structural damping (docs/physics.md §10–11), checked against
//! independent evidence: energy and momentum rates from exact graph derivatives of the
//! outputs, the closed-form rigid-body slew angle, brute-force differences of the
//! generated and wrapped right-hand sides, and exact breakpoint times.

use std::ops::ControlFlow;

use kanegen_codegen::internal::expr::Id;
use kanegen_codegen::internal::kane::EquationsOfMotion;
use kanegen_runtime::integrate::{OutputSpec, Run, Settings, by_method, simulate};
use kanegen_runtime::problems::Lcg;
use kanegen_runtime::torque::{
    HubTorque, NotFreeHub, TorqueError, TorqueJacobian, TorqueLaw, WithTorque, from_fn,
};
use kanegen_runtime::{Method, Model};

fn model(name: &str) -> &'static dyn Model {
    kanegen::find(name).unwrap_or_else(|| panic!("model {name} is not compiled"))
}

fn derive(name: &str) -> EquationsOfMotion {
    kanegen_codegen::internal::kane::derive(&kanegen_testkit::spec(name), Default::default())
}

fn random_state(rng: &mut Lcg, n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut q = vec![0.0; n];
    let mut u = vec![0.0; n];
    q[0] = rng.range(-1.0, 1.0);
    u[0] = rng.signed(0.2, 1.5);
    for i in 1..n {
        q[i] = rng.signed(0.01, 0.1);
        u[i] = rng.signed(0.05, 0.5);
    }
    (q, u)
}

/// (dX/dt, Σ|terms|) for X = the graph expression `x` along q̇ = u, u̇ given.
fn rate(eom: &mut EquationsOfMotion, x: Id, q: &[f64], u: &[f64], ud: &[f64]) -> (f64, f64) {
    let (qs, us) = (eom.q.clone(), eom.u.clone());
    let dq: Vec<Id> = qs.iter().map(|&s| eom.graph.diff(x, s)).collect();
    let du: Vec<Id> = us.iter().map(|&s| eom.graph.diff(x, s)).collect();
    let mut vals = vec![f64::NAN; eom.graph.symbol_count()];
    for i in 0..eom.dof {
        vals[eom.q[i] as usize] = q[i];
        vals[eom.u[i] as usize] = u[i];
    }
    let gq = eom.graph.eval(&dq, &vals);
    let gu = eom.graph.eval(&du, &vals);
    let terms: Vec<f64> = (0..eom.dof)
        .flat_map(|i| [gq[i] * u[i], gu[i] * ud[i]])
        .collect();
    (terms.iter().sum(), terms.iter().map(|t| t.abs()).sum())
}

#[test]
fn full_order_with_a_torque_law_has_de_dt_equal_tau_omega() {
    let gen_model = model("slew_pd");
    let driven = WithTorque::from_model_file(gen_model).expect("slew_pd has a torque law");
    let mut eom = derive("slew_pd");
    let (e, h) = (eom.energy, eom.momentum);
    let n = eom.dof;
    let mut rng = Lcg::new(10);
    let mut worst: f64 = 0.0;
    for _ in 0..20 {
        let (q, u) = random_state(&mut rng, n);
        let mut ud = vec![0.0; n];
        kanegen_runtime::acceleration(&driven, driven.info().hub_at(0.0), &q, &u, &mut ud);
        let tau = kanegen_testkit::applied_torque(&driven, 0.0, &q, &u).unwrap();
        let (de, de_scale) = rate(&mut eom, e, &q, &u, &ud);
        let (dh, dh_scale) = rate(&mut eom, h, &q, &u, &ud);
        let rel_e = (de - tau * u[0]).abs() / de_scale.max(tau.abs() * u[0].abs());
        let rel_h = (dh - tau).abs() / dh_scale.max(tau.abs());
        worst = worst.max(rel_e).max(rel_h);
        assert!(tau.abs() > 1e-3, "the state must load the hub");
    }
    println!("slew_pd: worst relative |dE/dt − τω|, |dH/dt − τ| = {worst:.3e}");
    assert!(worst < 1e-10, "worst {worst:e}");
}

/// C = α M0 + β K from the generated model itself: M0 its mass matrix at q = 0, K = −∂f/∂q
/// at rest (ω = 0, no spin terms), both deformation blocks.
fn damping_matrix(m: &dyn Model, alpha: f64, beta: f64) -> Vec<f64> {
    let n = m.info().dof();
    let nd = n - 1;
    let (z, mut mass, mut dq) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; n * n]);
    m.mass(m.info().hub_at(0.0), &z, &mut mass);
    kanegen_runtime::forcing_dq(m, m.info().hub_at(0.0), &z, &z, &mut dq);
    let mut c = vec![0.0; nd * nd];
    for r in 0..nd {
        for s in 0..nd {
            let k = (r + 1) + (s + 1) * n;
            c[r + s * nd] = alpha * mass[k] - beta * dq[k];
        }
    }
    c
}

#[test]
fn damping_keeps_momentum_and_dissipates_the_rayleigh_power() {
    let (alpha, beta) = (0.01, 1e-3);
    let m = model("damped_free_full");
    let mut eom = derive("damped_free_full");
    let (e, h) = (eom.energy, eom.momentum);
    let n = eom.dof;
    let nd = n - 1;
    let c = damping_matrix(m, alpha, beta);
    // The damping term itself, brute force: at rest in rotation and shape (ω = 0, q = 0),
    // ∂f/∂u of the deformation rows is exactly −C.
    let (z, mut du) = (vec![0.0; n], vec![0.0; n * n]);
    kanegen_runtime::forcing_du(m, m.info().hub_at(0.0), &z, &z, &mut du);
    for r in 0..nd {
        for s in 0..nd {
            let (got, want) = (du[(r + 1) + (s + 1) * n], -c[r + s * nd]);
            assert!(
                (got - want).abs() <= 1e-12 * want.abs().max(1e-300),
                "∂f/∂u[{r},{s}] = {got}, −C = {want}"
            );
        }
    }
    assert!(c.iter().any(|&v| v != 0.0));
    let mut rng = Lcg::new(11);
    let mut worst: f64 = 0.0;
    for _ in 0..20 {
        let (q, u) = random_state(&mut rng, n);
        let mut ud = vec![0.0; n];
        kanegen_runtime::acceleration(m, m.info().hub_at(0.0), &q, &u, &mut ud);
        let power: f64 = (0..nd)
            .flat_map(|r| (0..nd).map(move |s| (r, s)))
            .map(|(r, s)| u[r + 1] * c[r + s * nd] * u[s + 1])
            .sum();
        let (de, de_scale) = rate(&mut eom, e, &q, &u, &ud);
        let (dh, dh_scale) = rate(&mut eom, h, &q, &u, &ud);
        assert!(power > 0.0);
        worst = worst
            .max((de + power).abs() / de_scale)
            .max(dh.abs() / dh_scale);
    }
    println!("damped_free_full: worst relative |dE/dt + q̇ᵀCq̇|, |dH/dt| = {worst:.3e}");
    assert!(worst < 1e-10, "worst {worst:e}");
}

#[test]
fn torque_terms_brute_force_at_random_states() {
    let inner = model("seed_free_slow");
    let n = inner.info().dof();
    let laws = [
        TorqueLaw::BangBang {
            magnitude: 3.0,
            switch_time: 1.5,
        },
        TorqueLaw::Table {
            times: vec![0.0, 1.0, 2.5].into(),
            values: vec![1.0, -2.0, 4.0].into(),
        },
        TorqueLaw::Pd {
            target_angle: 0.3,
            stiffness: 7.0,
            damping: 2.0,
        },
    ];
    let closure = from_fn(|_t, theta, omega, q: &[f64], u: &[f64]| {
        -7.0 * (theta - 0.3) - 2.0 * omega + 5.0 * q[3] * u[3]
    });
    let mut rng = Lcg::new(12);
    for (k, torque) in laws
        .iter()
        .map(|l| l as &dyn HubTorque)
        .chain([&closure as &dyn HubTorque])
        .enumerate()
    {
        let w = WithTorque::new(inner, torque).unwrap();
        for _ in 0..10 {
            let t = rng.range(0.0, 3.5);
            let (q, u) = random_state(&mut rng, n);
            // The independent value of τ, by hand from the law's definition.
            let tau = match k {
                0 => {
                    if t < 1.5 {
                        3.0
                    } else if t < 3.0 {
                        -3.0
                    } else {
                        0.0
                    }
                }
                1 => {
                    if t < 1.0 {
                        1.0 - 3.0 * t
                    } else if t < 2.5 {
                        -2.0 + 6.0 * (t - 1.0) / 1.5
                    } else {
                        0.0
                    }
                }
                2 => -7.0 * (q[0] - 0.3) - 2.0 * u[0],
                _ => -7.0 * (q[0] - 0.3) - 2.0 * u[0] + 5.0 * q[4] * u[4],
            };
            let (mut f0, mut f1) = (vec![0.0; n], vec![0.0; n]);
            inner.forcing(inner.info().hub_at(t), &q, &u, &mut f0);
            w.forcing(w.info().hub_at(t), &q, &u, &mut f1);
            assert!(
                (f1[0] - f0[0] - tau).abs() <= 1e-12 * (1.0 + f0[0].abs()),
                "law {k}"
            );
            assert!(f1[1..] == f0[1..], "τ enters the hub row only");
            // Jacobian rows against central differences of the wrapped forcing.
            let (mut j0, mut j1) = (vec![0.0; n * n], vec![0.0; n * n]);
            let (mut m, mut ff) = (vec![0.0; n * n], vec![0.0; n]);
            let mut ju = vec![0.0; n * n];
            w.evaluate_all(
                w.info().hub_at(t),
                &q,
                &u,
                &mut m,
                &mut ff,
                &mut j1,
                &mut ju,
            );
            kanegen_runtime::forcing_dq(inner, inner.info().hub_at(t), &q, &u, &mut j0);
            for c in 0..n {
                for (which, jac, base) in [(0, &j1, &j0), (1, &ju, &j0)] {
                    let (mut qp, mut up) = (q.clone(), u.clone());
                    let (mut qm, mut um) = (q.clone(), u.clone());
                    let h = 1e-6;
                    if which == 0 {
                        qp[c] += h;
                        qm[c] -= h;
                    } else {
                        up[c] += h;
                        um[c] -= h;
                    }
                    let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
                    w.forcing(w.info().hub_at(t), &qp, &up, &mut fp);
                    w.forcing(w.info().hub_at(t), &qm, &um, &mut fm);
                    let fd = (fp[0] - fm[0]) / (2.0 * h);
                    let _ = base;
                    let got = jac[c * n];
                    assert!(
                        (got - fd).abs() <= 1e-5 * (1.0 + fd.abs()),
                        "law {k}, ∂f0/∂{}[{c}]: {got} vs {fd}",
                        if which == 0 { "q" } else { "u" }
                    );
                }
            }
        }
    }
}

/// Run `m` with `method` and the given settings, every step observed.
fn run(
    m: &dyn Model,
    method: Method,
    settings: &Settings,
    t_end: f64,
) -> Vec<(f64, Vec<f64>, Vec<f64>)> {
    let mut integ = by_method(method, settings).unwrap();
    let mut rows = Vec::new();
    let report = simulate(
        m,
        integ.as_mut(),
        &Run::new(t_end, OutputSpec::Steps),
        &mut |t, q, u| {
            rows.push((t, q.to_vec(), u.to_vec()));
            ControlFlow::Continue(())
        },
        None,
    )
    .unwrap();
    assert_eq!(
        report.outcome,
        kanegen_runtime::integrate::Outcome::Completed
    );
    rows
}

#[test]
fn every_method_stops_exactly_on_the_breakpoints() {
    let law = model("slew_bang_bang");
    let w = WithTorque::from_model_file(law).unwrap();
    for &method in Method::ALL {
        let settings = Settings {
            step: 1e-4 * std::f64::consts::E, // off the grid of the corners
            rtol: 1e-6,
            atol: 1e-9,
            ..Settings::default()
        };
        let rows = run(&w, method, &settings, 4.5);
        for corner in [2.0, 4.0] {
            assert!(
                rows.iter().any(|r| r.0 == corner),
                "{method}: no step ends exactly at t = {corner}"
            );
        }
    }
}

#[test]
fn pd_slew_settles_on_the_target_angle() {
    let w = WithTorque::from_model_file(model("slew_pd")).unwrap();
    // The tolerances this test was written at (Settings::default's before it took the
    // model file's 1e-8 / 1e-10): the settling is physics, the loose run shows it.
    let settings = Settings {
        rtol: 1e-6,
        atol: 1e-9,
        ..Settings::default()
    };
    let rows = run(&w, Method::Radau5, &settings, 20.0);
    let (_, q, u) = rows.last().unwrap();
    println!(
        "slew_pd at t = 20 s: θ − target = {:.3e}, ω = {:.3e}",
        q[0] - 0.5,
        u[0]
    );
    assert!((q[0] - 0.5).abs() < 1e-3 && u[0].abs() < 1e-3);
}

#[test]
fn bang_bang_slew_ends_at_rest_turned_by_the_rigid_body_angle() {
    let spec = kanegen_testkit::spec("slew_bang_bang");
    let (tau0, s) = (0.5, 2.0);
    let p = &spec.plate;
    let j_total = spec.hub.inertia + p.areal_density * p.width * (p.length.powi(3)) / 3.0;
    let expected = tau0 * s * s / j_total;
    let w = WithTorque::from_model_file(model("slew_bang_bang")).unwrap();
    let settings = Settings {
        step: 1e-3,
        ..Settings::default()
    };
    let rows = run(&w, Method::WilsonTheta, &settings, 8.0);
    let after: Vec<_> = rows.iter().filter(|r| r.0 >= 2.0 * s).collect();
    let mut worst_angle: f64 = 0.0;
    let mut worst_rate: f64 = 0.0;
    let mut residual_tip: f64 = 0.0;
    let mut residual_tip_rate: f64 = 0.0;
    let mut worst_momentum: f64 = 0.0;
    let mut last: Option<(f64, f64)> = None;
    for (t, q, u) in &after {
        worst_angle = worst_angle.max((q[0] - expected).abs());
        worst_rate = worst_rate.max(u[0].abs());
        let out = w.outputs(w.info().hub_at(*t), q, u);
        residual_tip = residual_tip.max(out.tip.abs());
        worst_momentum = worst_momentum.max(out.momentum.abs());
        if let Some((t0, tip0)) = last {
            residual_tip_rate = residual_tip_rate.max(((out.tip - tip0) / (t - t0)).abs());
        }
        last = Some((*t, out.tip));
    }
    // The hub angle differs from the rigid-body angle by ∫∫ρ x u3 dA / J_total, at most
    // m_plate · a · max|u3| / J_total with the residual vibration's tip amplitude.
    let m_plate = p.areal_density * p.width * p.length;
    let bound = m_plate * p.length * residual_tip / j_total;
    println!(
        "bang-bang: expected turn {expected:.6} rad, worst |θ − τ0 s²/J_total| after 2s = \
         {worst_angle:.3e} rad, bound from residual tip {residual_tip:.3e} m: {bound:.3e} rad; \
         worst |ω| = {worst_rate:.3e} rad/s (peak τ0 s/J_total = {:.3e})",
        tau0 * s / j_total
    );
    // ∫τ dt = 0: no momentum is left (dH/dt = τ), and the hub rate is the vibration's.
    let rate_bound = m_plate * p.length * residual_tip_rate / j_total;
    println!(
        "  |H| after 2s ≤ {worst_momentum:.3e} kg m²/s; |ω| bound from the tip rate \
         {residual_tip_rate:.3e} m/s: {rate_bound:.3e} rad/s"
    );
    assert!(worst_angle <= bound, "{worst_angle:e} > {bound:e}");
    assert!(worst_rate <= rate_bound, "{worst_rate:e} > {rate_bound:e}");
    assert!(worst_momentum < 1e-8, "{worst_momentum:e}");
}

#[test]
fn required_torque_of_a_prescribed_hub_is_the_momentum_rate() {
    let m = model("seed_spinup_omega10");
    let mut eom = derive("seed_spinup_omega10");
    let n = eom.dof;
    let h = eom.momentum;
    let (qs, us, w) = (eom.q.clone(), eom.u.clone(), eom.omega);
    let dq: Vec<Id> = qs.iter().map(|&s| eom.graph.diff(h, s)).collect();
    let du: Vec<Id> = us.iter().map(|&s| eom.graph.diff(h, s)).collect();
    let dw = eom.graph.diff(h, w);
    let mut rng = Lcg::new(13);
    let mut worst: f64 = 0.0;
    for _ in 0..20 {
        let t = rng.range(0.5, 8.0);
        let q: Vec<f64> = (0..n).map(|_| rng.signed(0.001, 0.05)).collect();
        let u: Vec<f64> = (0..n).map(|_| rng.signed(0.01, 0.5)).collect();
        let ud: Vec<f64> = (0..n).map(|_| rng.signed(0.1, 5.0)).collect();
        let (omega, omega_dot) = kanegen_testkit::spin(m, t).unwrap();
        let mut vals = vec![f64::NAN; eom.graph.symbol_count()];
        for i in 0..n {
            vals[eom.q[i] as usize] = q[i];
            vals[eom.u[i] as usize] = u[i];
        }
        vals[w as usize] = omega;
        let gq = eom.graph.eval(&dq, &vals);
        let gu = eom.graph.eval(&du, &vals);
        let gw = eom.graph.eval(&[dw], &vals)[0];
        let terms: Vec<f64> = (0..n)
            .flat_map(|i| [gq[i] * u[i], gu[i] * ud[i]])
            .chain([gw * omega_dot])
            .collect();
        let dh: f64 = terms.iter().sum();
        let scale: f64 = terms.iter().map(|x| x.abs()).sum();
        let tau = kanegen_testkit::required_torque(m, t, &q, &u, &ud).unwrap();
        worst = worst.max((tau - dh).abs() / scale);
    }
    println!("seed_spinup_omega10: worst relative |τ_req − dH/dt| = {worst:.3e}");
    assert!(worst < 1e-10, "worst {worst:e}");
    let free = model("seed_free_slow");
    assert_eq!(
        kanegen_testkit::required_torque(free, 0.0, &[0.0; 10], &[0.0; 10], &[0.0; 10]),
        None
    );
}

#[test]
fn a_torque_on_a_prescribed_hub_is_refused_by_the_wrapper() {
    let law = TorqueLaw::Pd {
        target_angle: 0.0,
        stiffness: 1.0,
        damping: 1.0,
    };
    let err = WithTorque::new(model("seed_spinup_omega10"), &law)
        .err()
        .unwrap();
    assert!(err.to_string().contains("free hub"));
}

/// A closure torque τ = −θ − ω with an analytic Jacobian whose `d_q`, `d_u` have
/// `n + dq`, `n + du` entries for `n` deformation coordinates.
fn torque_with_lengths(dq: isize, du: isize) -> impl HubTorque {
    from_fn(|_t, theta, omega, _q: &[f64], _u: &[f64]| -theta - omega).with_jacobian(
        move |_t, _theta, _omega, q: &[f64], _u: &[f64]| TorqueJacobian {
            d_theta: -1.0,
            d_omega: -1.0,
            d_q: vec![0.0; q.len().saturating_add_signed(dq)],
            d_u: vec![0.0; q.len().saturating_add_signed(du)],
        },
    )
}

#[test]
fn a_torque_jacobian_of_the_wrong_length_is_a_typed_error_naming_the_lengths() {
    let m = model("seed_free_slow");
    let n = m.info().dof() - 1;
    for (dq, du, field, given) in [
        (1, 0, "d_q", n + 1),
        (-1, 0, "d_q", n - 1),
        (0, 2, "d_u", n + 2),
        (0, -(n as isize), "d_u", 0),
    ] {
        let torque = torque_with_lengths(dq, du);
        let err = WithTorque::new(m, &torque).err().expect("refused");
        assert_eq!(
            err,
            TorqueError::JacobianLength {
                model: "seed_free_slow",
                field,
                expected: n,
                given,
            }
        );
        let text = err.to_string();
        assert!(
            text.contains(&format!("{field} of length {given}, expected {n}")),
            "{text}"
        );
    }
    // The right lengths are accepted, and NotFreeHub is a variant of the same error type.
    assert!(WithTorque::new(m, &torque_with_lengths(0, 0)).is_ok());
    let law = TorqueLaw::Pd {
        target_angle: 0.0,
        stiffness: 1.0,
        damping: 1.0,
    };
    let err = WithTorque::new(model("seed_spinup_omega10"), &law)
        .err()
        .unwrap();
    assert!(matches!(err, TorqueError::NotFreeHub(NotFreeHub { .. })));
}

#[test]
fn a_torque_jacobian_whose_length_changes_in_a_run_falls_back_to_differences() {
    // Right at the initial state (probed by `new`), wrong elsewhere: θ ≠ θ0 gives a
    // shorter d_q, d_u. Before the check, forcing_du indexed out of bounds (a panic) or
    // added the row with the wrong stride.
    let m = model("seed_free_slow");
    let n = m.info().dof();
    let theta0 = m.info().initial_q[0];
    let torque = from_fn(|_t, theta, omega, _q: &[f64], _u: &[f64]| -theta - omega).with_jacobian(
        move |_t, theta, _omega, q: &[f64], _u: &[f64]| {
            let len = if theta == theta0 { q.len() } else { 1 };
            TorqueJacobian {
                d_theta: -1.0,
                d_omega: -1.0,
                d_q: vec![0.0; len],
                d_u: vec![0.0; len],
            }
        },
    );
    let w = WithTorque::new(m, &torque).expect("right at the initial state");
    assert_eq!(w.bad_jacobians(), 0);
    let mut q = m.info().initial_q.to_vec();
    let u = m.info().initial_u.to_vec();
    q[0] = theta0 + 0.5;
    let mut du = vec![0.0; n * n];
    kanegen_runtime::forcing_du(&w, w.info().hub_at(0.0), &q, &u, &mut du);
    let mut du0 = vec![0.0; n * n];
    kanegen_runtime::forcing_du(m, m.info().hub_at(0.0), &q, &u, &mut du0);
    // Central differences of τ = −θ − ω: ∂τ/∂ω = −1, the rest 0.
    assert!((du[0] - du0[0] + 1.0).abs() < 1e-8, "{} {}", du[0], du0[0]);
    for c in 1..n {
        assert!((du[c * n] - du0[c * n]).abs() < 1e-8);
    }
    // forcing_du evaluates both gradients (∂τ/∂q and ∂τ/∂u): both fell back.
    assert_eq!(w.bad_jacobians(), 2);
    // A whole implicit run completes (counting the fallbacks) instead of panicking.
    let mut integ = by_method(Method::Radau5, &Settings::default()).unwrap();
    let report = simulate(
        &w,
        integ.as_mut(),
        &Run::new(0.5, OutputSpec::Steps),
        &mut |_, _, _| ControlFlow::Continue(()),
        None,
    )
    .unwrap();
    assert_eq!(
        report.outcome,
        kanegen_runtime::integrate::Outcome::Completed
    );
    assert!(w.bad_jacobians() > 1);
}

// ---------------------------------------------------------------------------------------
// Bad input: located errors naming the key.
// ---------------------------------------------------------------------------------------

const BASE: &str = r#"
order = "first"

[plate]
length = 1.0
width = 0.5
thickness = 0.0025
youngs_modulus = 7.0e10
poisson_ratio = 0.3
areal_density = 7.5

[modes]
transverse = [2, 1]
"#;

fn errors(extra: &str) -> String {
    let text = format!("{BASE}\n{extra}");
    match kanegen_codegen::model::parse_model("models/bad.toml", &text) {
        Ok(_) => panic!("accepted:\n{extra}"),
        Err(errs) => errs
            .iter()
            .map(|e| e.to_string())
            .collect::<Vec<_>>()
            .join("\n"),
    }
}

fn assert_located(extra: &str, key: &str, words: &str) {
    let msg = errors(extra);
    assert!(msg.contains("models/bad.toml:"), "no file/line in: {msg}");
    assert!(msg.contains(key), "key {key} not named in: {msg}");
    assert!(msg.contains(words), "`{words}` not in: {msg}");
}

const FREE: &str = "[hub]\nmotion = \"free\"\ninertia = 2.0\n";

#[test]
fn bad_torque_and_damping_input_gives_located_errors() {
    assert_located(
        &format!("{FREE}[hub.torque]\nlaw = \"sine\"\n"),
        "hub.torque.law",
        "\"bang_bang\", \"table\", \"pd\"",
    );
    assert_located(
        &format!(
            "{FREE}[hub.torque]\nlaw = \"table\"\ntimes = [0.0, 2.0, 1.0]\nvalues = [0.0, 1.0, 0.0]\n"
        ),
        "hub.torque.times",
        "strictly increasing",
    );
    assert_located(
        &format!("{FREE}[hub.torque]\nlaw = \"table\"\ntimes = [0.0]\nvalues = [0.0]\n"),
        "hub.torque.times",
        "at least 2",
    );
    assert_located(
        &format!(
            "{FREE}[hub.torque]\nlaw = \"table\"\ntimes = [0.0, 1.0]\nvalues = [0.0, 1.0, 2.0]\n"
        ),
        "hub.torque.values",
        "as many entries as times",
    );
    assert_located(
        &format!(
            "{FREE}[hub.torque]\nlaw = \"pd\"\ntarget_angle = 1.0\nstiffness = -1.0\ndamping = 1.0\n"
        ),
        "hub.torque.stiffness",
        ">= 0",
    );
    assert_located(
        &format!(
            "{FREE}[hub.torque]\nlaw = \"pd\"\ntarget_angle = 1.0\nstiffness = 1.0\ndamping = -2.0\n"
        ),
        "hub.torque.damping",
        ">= 0",
    );
    assert_located(
        &format!("{FREE}[hub.torque]\nlaw = \"bang_bang\"\nmagnitude = 1.0\nswitch_time = 0.0\n"),
        "hub.torque.switch_time",
        "> 0",
    );
    assert_located(
        "[hub]\nmotion = \"spin_up\"\nsteady_rate = 10.0\nramp_time = 5.0\n[hub.torque]\nlaw = \"pd\"\ntarget_angle = 1.0\nstiffness = 1.0\ndamping = 1.0\n",
        "hub.torque",
        "motion = \"free\"",
    );
    assert_located(
        &format!("{FREE}[damping]\nmass_proportional = -0.1\n"),
        "damping.mass_proportional",
        ">= 0",
    );
    assert_located(
        &format!("{FREE}[damping]\nstiffness_proportional = -1e-3\n"),
        "damping.stiffness_proportional",
        ">= 0",
    );
    assert_located(
        &format!("{FREE}[damping]\nmass_proportionl = 0.1\n"),
        "damping.mass_proportionl",
        "did you mean `mass_proportional`",
    );
    // Good input is accepted.
    let ok = format!(
        "{BASE}\n{FREE}[hub.torque]\nlaw = \"table\"\ntimes = [0.0, 1.0]\nvalues = [1.0, 0.0]\n[damping]\nmass_proportional = 0.1\n"
    );
    let spec = kanegen_codegen::model::parse_model("models/ok.toml", &ok).unwrap();
    assert_eq!(spec.damping.mass_proportional, 0.1);
    assert!(matches!(spec.torque, Some(TorqueLaw::Table { .. })));
}

/// `work-precision` drives a free hub by its model file's torque law, as `simulate` does: the
/// reference of the bang-bang slew moves (it stayed at rest, every error zero, before), and
/// its tip matches `simulate`'s at the same times.
#[test]
fn work_precision_applies_the_model_files_torque_law() {
    use kanegen_cli::simulate::{SimOptions, run_scene};
    use kanegen_cli::workprecision::{WpOptions, run};
    let m = model("slew_bang_bang");
    let opts = WpOptions {
        methods: vec![kanegen_runtime::Method::Radau5],
        t_end: Some(4.0),
        intervals: 40,
        run_budget: 0.2,
        rtols: Some(vec![1e-6]),
    };
    let wp = run(m, &opts).unwrap();
    assert!(
        wp.reference.tip_scale > 1e-4,
        "tip scale {}",
        wp.reference.tip_scale
    );
    let sim = run_scene(
        m,
        &SimOptions {
            t_end: Some(4.0),
            dt_out: Some(0.1),
            integrator: Some("dop853".into()),
            rtol: Some(1e-12),
            atol: Some(1e-12),
            ..SimOptions::default()
        },
    )
    .unwrap();
    let tip = sim.table.column("tip").unwrap();
    assert_eq!(tip.len(), wp.reference.tip.len());
    for (a, b) in tip.iter().zip(&wp.reference.tip) {
        assert!((a - b).abs() <= 1e-8 * wp.reference.tip_scale, "{a} vs {b}");
    }
}

/// A model file run by path (derived and interpreted) applies its `[hub.torque]` like the
/// compiled model of the same file: the same slew, θ and tip to 1e-9 of their peaks. (The
/// interpreter once left the law out, and a file's slew ran torque-free: zero work.)
#[test]
fn a_model_file_run_by_path_applies_its_torque_law() {
    use kanegen_cli::registry::Registry;
    use kanegen_cli::scene::Loaded;
    use kanegen_cli::simulate::{SimOptions, run_scene};
    let compiled = model("slew_bang_bang");
    let (_, text) = compiled.info().source.expect("a model file");
    let text = text.replace(
        "name = \"slew_bang_bang\"",
        "name = \"slew_bang_bang_by_path\"",
    );
    let dir = std::env::temp_dir().join(format!("kanegen-torque-path-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("slew_bang_bang_by_path.toml");
    std::fs::write(&path, &text).unwrap();
    let registry = Registry::new(kanegen::all());
    let loaded = Loaded::open(&registry, &path.to_string_lossy()).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        loaded.interpreted(),
        "a renamed file is derived, not the compiled model"
    );
    assert!(
        loaded.model().info().torque_law.is_some(),
        "the file's law is carried"
    );
    let opts = SimOptions {
        t_end: Some(8.0),
        dt_out: Some(0.1),
        integrator: Some("radau5".into()),
        rtol: Some(1e-11),
        atol: Some(1e-12),
        ..SimOptions::default()
    };
    let by_path = run_scene(loaded.model(), &opts).unwrap();
    let reference = run_scene(compiled, &opts).unwrap();
    for column in ["theta", "tip", "torque"] {
        let a = by_path.table.column(column).unwrap();
        let b = reference.table.column(column).unwrap();
        let peak = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(peak > 1e-6, "{column}: the compiled slew moves ({peak:e})");
        let worst = a
            .iter()
            .zip(&b)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(worst <= 1e-9 * peak, "{column}: {worst:e} of {peak:e}");
    }
}

/// The nonlinear order (docs/physics.md §10c) with a torque law and damping: its reported
/// energy and momentum (T₄ + U₄, H₄) are those its equations conserve, so the work–energy
/// and momentum balances of a bang-bang slew of a damped free plate with width modes close
/// to the integration's accuracy — the torque's work and the damping's dissipation enter
/// exactly as the energy says. A first-order run of the same file, whose equations are
/// truncated below its exact-kinematics energy, does not close them (negative control).
#[test]
fn nonlinear_order_slew_with_damping_balances_its_energy() {
    use kanegen_cli::registry::Registry;
    use kanegen_cli::scene::Loaded;
    use kanegen_cli::simulate::{SimOptions, run_scene};
    let text = |order: &str| {
        format!(
            "name = \"nl_slew_{order}\"\norder = \"{order}\"\n[hub]\nmotion = \"free\"\n\
             inertia = 500.0\nradius = 0.3\n[hub.torque]\nlaw = \"bang_bang\"\n\
             magnitude = 20.0\nswitch_time = 10.0\n[plate]\nlength = 4.0\nwidth = 1.5\n\
             thickness = 0.003\nyoungs_modulus = 7.0e10\npoisson_ratio = 0.3\n\
             areal_density = 8.1\n[modes]\ntransverse = [3, 2]\nstretch_x = [2, 1]\n\
             stretch_y = [1, 1]\n[damping]\nstiffness_proportional = 1.0e-3\n[initial]\n\
             omega = 0.5\ntransverse = [0.25, 0.0, 0.0, 0.0, 0.0, 0.0]\n"
        )
    };
    let dir = std::env::temp_dir().join(format!("kanegen-nl-slew-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let registry = Registry::new(kanegen::all());
    let mut relative = Vec::new();
    for order in ["nonlinear", "first"] {
        let path = dir.join(format!("nl_slew_{order}.toml"));
        std::fs::write(&path, text(order)).unwrap();
        let loaded = Loaded::open(&registry, &path.to_string_lossy()).unwrap();
        let run = run_scene(
            loaded.model(),
            &SimOptions {
                t_end: Some(20.0),
                integrator: Some("radau5".into()),
                rtol: Some(1e-9),
                atol: Some(1e-12),
                ..SimOptions::default()
            },
        )
        .unwrap();
        let b = run.balance;
        assert!(
            b.work.abs() > 1e-2,
            "{order}: the torque does work ({})",
            b.work
        );
        assert!(
            b.dissipated > 1e-3,
            "{order}: the damping dissipates ({})",
            b.dissipated
        );
        let (e, h) = (b.energy_relative().1, b.momentum_relative().1);
        println!("{order}: max relative residuals energy {e:.2e}, momentum {h:.2e}");
        relative.push((e, h));
    }
    let _ = std::fs::remove_dir_all(&dir);
    let (nl, first) = (relative[0], relative[1]);
    assert!(nl.0 <= 1e-8 && nl.1 <= 1e-8, "nonlinear: {nl:?}");
    assert!(
        first.0 > 1e3 * nl.0,
        "first order closes too: {first:?} vs {nl:?}"
    );
}
