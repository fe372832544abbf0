//! The summary's accuracy figure (issue 23, defect 7): the work–energy balance
//! E − E0 − ∫τω dt + ∫q̇ᵀCq̇ dt and the momentum balance H − H0 − ∫τ dt over every step,
//! relative to scales that are never 0, for a slew from rest, a damped model, a free
//! undamped model and a prescribed hub — and a wrong integral (the dissipation dropped)
//! fails the check.

use std::ops::ControlFlow;

use kanegen_cli::simulate::{SimOptions, run_scene};
use kanegen_runtime::Model;
use kanegen_runtime::balance::{Balance, damping_matrix};
use kanegen_runtime::integrate::{OutputSpec, Run, Settings, by_method, simulate_observing_steps};

fn model(name: &str) -> &'static dyn Model {
    kanegen::find(name).unwrap_or_else(|| panic!("model {name} is not compiled"))
}

fn run(name: &str, t_end: f64) -> kanegen_cli::simulate::SimResult {
    run_with(
        name,
        SimOptions {
            t_end: Some(t_end),
            dt_out: Some(0.05),
            ..SimOptions::default()
        },
    )
}

fn run_with(name: &str, opts: SimOptions) -> kanegen_cli::simulate::SimResult {
    run_scene(model(name), &opts).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn the_balances_close_at_the_default_tolerances() {
    // (model, end time, what the run has)
    for (name, t_end) in [
        ("slew_bang_bang", 20.0),
        ("slew_pd", 10.0),
        ("damped_free_full", 10.0),
        ("seed_free_full", 10.0),
        ("seed_spinup_omega10", 5.0),
    ] {
        let r = run(name, t_end);
        let b = r.balance;
        let (e_end, e_max) = b.energy_relative();
        let (h_end, h_max) = b.momentum_relative();
        println!(
            "{name}: E residual ({e_end:.2e}, {e_max:.2e}) of {:.3e} J, work {:.3e}, dissipated {:.3e}; H residual ({h_end:.2e}, {h_max:.2e}) of {:.3e}; {} steps",
            b.energy_scale, b.work, b.dissipated, b.momentum_scale, b.steps
        );
        assert!(b.energy_scale > 0.0 && b.momentum_scale > 0.0, "{name}");
        // The defaults are fixed steps of Wilson-θ (second order, numerically dissipative)
        // or tolerances of 1e-8 and tighter: about 1e-6 of the scale.
        assert!(e_max <= 1e-5, "{name}: energy balance {e_max:e}");
        assert!(h_max <= 1e-5, "{name}: momentum balance {h_max:e}");
        // The residual is the integration error: tight tolerances close it further.
        let tight = run_with(
            name,
            SimOptions {
                t_end: Some(1.0),
                integrator: Some("dop853".into()),
                rtol: Some(1e-11),
                atol: Some(1e-12),
                ..SimOptions::default()
            },
        )
        .balance;
        let (e_tight, h_tight) = (tight.energy_relative().1, tight.momentum_relative().1);
        println!("{name}, dop853 rtol 1e-11 to 1 s: E {e_tight:.2e}, H {h_tight:.2e}");
        // First-order models: the energy is computed with the exact kinematics, so their
        // residual also holds the truncation of the equations (docs/physics.md §6).
        let first = model(name).info().order == kanegen_runtime::Order::First;
        let bound = if first { 1e-5 } else { 1e-8 };
        assert!(
            e_tight <= bound && h_tight <= bound,
            "{name}: {e_tight:e}, {h_tight:e}"
        );
        if name.starts_with("slew") {
            // A run that ends before the torque's first breakpoint is driven too (it got
            // no torque before the driver bounded its pieces by every breakpoint).
            assert!(tight.work > 0.0 && tight.impulse > 0.0, "{name}: {tight:?}");
        }
        let text = r.summary();
        assert!(text.contains("work–energy balance residual"), "{text}");
        assert!(!text.contains("drift"), "{text}");
        assert!(!text.contains("e30"), "{text}");
    }
}

#[test]
fn a_slew_from_rest_does_work_and_the_damped_run_dissipates() {
    let slew = run("slew_bang_bang", 20.0).balance;
    assert!(slew.work.abs() > 0.0 && slew.impulse.abs() > 0.0);
    assert_eq!(slew.dissipated, 0.0);
    let damped = run("damped_free_full", 10.0).balance;
    assert!(damped.dissipated > 50.0 * damped.energy_max, "{damped:?}");
    assert_eq!(damped.work, 0.0);
}

#[test]
fn dropping_the_dissipation_fails_the_check() {
    let m = model("damped_free_full");
    let info = m.info();
    let c = damping_matrix(m);
    assert!(
        c.iter().any(|&x| x != 0.0),
        "the damped model has a damping matrix"
    );
    assert!(
        damping_matrix(model("seed_free_full"))
            .iter()
            .all(|&x| x == 0.0)
    );
    let settings = Settings::from_defaults(&info.simulation);
    let residual = |c: Vec<f64>| {
        let mut integ = by_method(info.simulation.integrator, &settings).unwrap();
        let mut b = Balance::new(m, c, 0.0, info.initial_q, info.initial_u);
        simulate_observing_steps(
            m,
            integ.as_mut(),
            &Run::new(10.0, OutputSpec::Steps),
            &mut |_, _, _| ControlFlow::Continue(()),
            &mut |model, i| b.step(model, i),
            None,
        )
        .unwrap();
        b.summary().energy_relative().1
    };
    let right = residual(c.clone());
    let wrong = residual(vec![0.0; c.len()]);
    println!("with the dissipation {right:e}, without {wrong:e}");
    assert!(right <= 1e-5, "{right:e}");
    assert!(wrong > 1e-4 && wrong > 50.0 * right, "{wrong:e}");
}

/// Balance's integrals of one run of `name` by `method` (step or rtol `tol`, atol 1e-3 tol)
/// to `t_end`, beside the same integrals by 5-point Gauss–Legendre quadrature of the dense
/// output over every step, or every millisecond of a longer step (exact for degree 9),
/// computed here from the public API:
/// (summary, [∫τω, ∫q̇ᵀCq̇, ∫τ] of the reference).
fn with_reference(
    name: &str,
    method: &str,
    tol: f64,
    t_end: f64,
) -> (kanegen_runtime::balance::BalanceSummary, [f64; 3]) {
    const X: [f64; 5] = [
        -0.906_179_845_938_664,
        -0.538_469_310_105_683_1,
        0.0,
        0.538_469_310_105_683_1,
        0.906_179_845_938_664,
    ];
    const W: [f64; 5] = [
        0.236_926_885_056_189_1,
        0.478_628_670_499_366_5,
        0.568_888_888_888_888_9,
        0.478_628_670_499_366_5,
        0.236_926_885_056_189_1,
    ];
    let bare = model(name);
    let c = damping_matrix(bare);
    let driven = kanegen_runtime::torque::WithTorque::from_model_file(bare);
    let m: &dyn Model = match &driven {
        Some(d) => d,
        None => bare,
    };
    let info = m.info();
    let n = info.dof();
    let mut settings = Settings::from_defaults(&info.simulation);
    settings.step = tol;
    settings.rtol = tol;
    settings.atol = 1e-3 * tol;
    let mut integ = kanegen_runtime::integrate::by_name(method, &settings).unwrap();
    let mut b = Balance::new(m, c.clone(), 0.0, info.initial_q, info.initial_u);
    let mut reference = [0.0; 3];
    let mut t_last = 0.0;
    let (mut q, mut u) = (vec![0.0; n], vec![0.0; n]);
    simulate_observing_steps(
        m,
        integ.as_mut(),
        &Run::new(t_end, OutputSpec::Steps),
        &mut |_, _, _| ControlFlow::Continue(()),
        &mut |piece, i| {
            b.step(piece, i);
            // Composite over pieces of at most 1 ms (exact-linear's exact steps span the
            // rest of the run).
            let pieces = ((i.t() - t_last) / 1e-3).ceil().max(1.0);
            let h = (i.t() - t_last) / pieces;
            let nodes = (0..pieces as usize).flat_map(|k| {
                let t0 = t_last + k as f64 * h;
                X.iter()
                    .zip(W)
                    .map(move |(x, w)| (t0 + 0.5 * h * (1.0 + x), w))
            });
            for (t, w) in nodes {
                i.interpolate(t, &mut q, &mut u);
                let (out, tau) =
                    kanegen_runtime::outputs_and_torque_at(piece, piece.info().hub_at(t), &q, &u);
                let cu = (0..n).map(|r| (0..n).map(|k| c[r + k * n] * u[k]).sum::<f64>());
                let dissipation: f64 = cu.zip(&u).map(|(cu, u)| cu * u).sum();
                reference[0] += 0.5 * h * w * tau * out.omega;
                reference[1] += 0.5 * h * w * dissipation;
                reference[2] += 0.5 * h * w * tau;
            }
            t_last = i.t();
        },
        None,
    )
    .unwrap();
    (b.summary(), reference)
}

#[test]
fn the_quadrature_is_far_below_the_residual_it_reports() {
    // (model, method, step or rtol, end time): the rule without nodes inside the step
    // (second-order structural methods), with pieces of a torque law (slew_bang_bang), a
    // damped model, and the 4-point Lobatto rule (radau5, radau9, dop853).
    for (name, method, tol, t_end) in [
        ("damped_free_full", "wilson-theta", 1e-4, 5.0),
        ("damped_free_full", "newmark", 2e-4, 5.0),
        ("slew_bang_bang", "wilson-theta", 1e-4, 20.0),
        ("slew_bang_bang", "radau5", 1e-8, 20.0),
        ("seed_spinup_omega10", "hht", 1e-4, 5.0),
        ("seed_spinup_omega10", "radau9", 1e-8, 5.0),
        ("kane1987_beam", "radau9", 1e-8, 30.0),
        ("slew_pd", "dop853", 1e-9, 10.0),
        ("slew_pd", "dopri5", 1e-8, 10.0),
        ("seed_spinup_omega10", "exact-linear", 1e-8, 20.0),
        ("damped_free_full", "rk4", 1e-4, 2.0),
    ] {
        let (s, reference) = with_reference(name, method, tol, t_end);
        let d_energy = (s.work - reference[0]).abs() + (s.dissipated - reference[1]).abs();
        let d_momentum = (s.impulse - reference[2]).abs();
        println!(
            "{name} {method} {tol:e}: |Δ∫τω| + |Δ∫q̇ᵀCq̇| = {d_energy:.2e} J against max |r_E| {:.2e} J; |Δ∫τ| = {d_momentum:.2e} against max |r_H| {:.2e}",
            s.energy_max, s.momentum_max
        );
        // The quadrature's error is at most a tenth of the residual the run reports, so
        // the residual measures the integration, not the quadrature (or both are at the
        // rounding of sums over the scale: slew_pd by dop853).
        let floor = |scale: f64| 1e-13 * scale;
        assert!(
            d_energy <= 0.1 * s.energy_max + floor(s.energy_scale),
            "{name} {method}"
        );
        assert!(
            d_momentum <= 0.1 * s.momentum_max + floor(s.momentum_scale),
            "{name} {method}"
        );
    }
}

#[test]
fn the_structural_residual_falls_as_the_methods_error() {
    // Wilson-θ is second order: halving its step divides the residual by about 4. Were the
    // balance's quadrature (O(h³) over a run for these methods) to dominate, by about 8.
    let residuals: Vec<f64> = [4e-4, 2e-4, 1e-4, 5e-5]
        .iter()
        .map(|&h| {
            with_reference("damped_free_full", "wilson-theta", h, 5.0)
                .0
                .energy_max
        })
        .collect();
    let text: Vec<String> = residuals.iter().map(|r| format!("{r:.3e}")).collect();
    println!("damped_free_full, Wilson-θ h = 4e-4 … 5e-5: max |r_E| {text:?} J");
    for w in residuals.windows(2) {
        let ratio = w[0] / w[1];
        assert!((3.5..4.6).contains(&ratio), "ratio {ratio}");
    }
}
