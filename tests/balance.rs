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
