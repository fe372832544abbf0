//! The example's printed numbers against the same slews run here, in process, through the
//! runtime's low-level driver (`integrate::simulate` with an observer of our own, not the
//! `Simulation` API the binary uses) on the same compiled model, with torques of our own:
//! the PD law and the PD + modal-rate law restated as closures with analytic Jacobians
//! (the binary runs the model file's `TorqueLaw` for the plain PD). Plus what the scene must
//! show: both slews reach the target, and the modal feedback leaves far less vibration.

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::process::Command;

use kanegen_runtime::integrate::{self, Outcome, OutputSpec, Run, Settings};
use kanegen_runtime::torque::{HubTorque, TorqueJacobian, TorqueLaw, WithTorque, from_fn};
use kanegen_runtime::{HubState, Model};

kanegen_runtime::include_models!(mod models);

/// The binary's `key = value` lines.
fn printed() -> BTreeMap<String, String> {
    let out = Command::new(env!("CARGO_BIN_EXE_spacecraft"))
        .output()
        .expect("the example binary runs");
    assert!(
        out.status.success(),
        "the example failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .expect("utf-8 output")
        .lines()
        .filter_map(|l| l.split_once(" = "))
        .map(|(k, v)| (k.to_owned(), v.to_owned()))
        .collect()
}

fn number(map: &BTreeMap<String, String>, key: &str) -> f64 {
    map.get(key)
        .unwrap_or_else(|| panic!("`{key}` not printed"))
        .parse()
        .unwrap_or_else(|e| panic!("`{key}`: {e}"))
}

/// The scene's numbers, restated from models/panel.toml (checked against the model).
const TARGET: f64 = 0.5;
const STIFFNESS: f64 = 60.0;
const DAMPING: f64 = 160.0;

/// (t, tip, theta, omega) every 0.01 s of `model` under its [simulation] defaults.
fn run(model: &dyn Model) -> Vec<(f64, f64, f64, f64)> {
    let info = model.info();
    let mut integ = integrate::by_method(
        info.simulation.integrator,
        &Settings::from_defaults(&info.simulation),
    )
    .unwrap();
    let mut rows = Vec::new();
    let report = integrate::simulate(
        model,
        integ.as_mut(),
        &Run::new(info.simulation.t_end, OutputSpec::Interval(0.01)),
        &mut |t, q, u| {
            let o = model.outputs(model.info().hub_at(t), q, u);
            rows.push((t, o.tip, o.theta, o.omega));
            ControlFlow::Continue(())
        },
        None,
    )
    .unwrap();
    assert_eq!(report.outcome, Outcome::Completed);
    rows
}

/// The printed numbers of one slew (`prefix`) equal those of `rows`.
fn check(printed: &BTreeMap<String, String>, prefix: &str, rows: &[(f64, f64, f64, f64)]) {
    let t_end = rows.last().unwrap().0;
    let residual = rows
        .iter()
        .filter(|r| r.0 >= 0.75 * t_end)
        .fold(0.0f64, |m, r| m.max(r.1.abs()));
    let max_tip = rows.iter().fold(0.0f64, |m, r| m.max(r.1.abs()));
    let last = rows.last().unwrap();
    assert_eq!(
        printed[&format!("{prefix}_samples")],
        rows.len().to_string()
    );
    // Same compiled model, τ and ∂τ the same numbers: equal to 1e-12 (in fact to the bit).
    for (key, ours) in [
        ("residual_max_tip_last_quarter_m", residual),
        ("max_tip_m", max_tip),
        ("final_theta_error_rad", last.2 - TARGET),
        ("final_omega_rad_s", last.3),
    ] {
        let key = format!("{prefix}_{key}");
        let theirs = number(printed, &key);
        assert!(
            (theirs - ours).abs() <= 1e-12 * ours.abs(),
            "{key}: printed {theirs:e}, in process {ours:e}"
        );
    }
}

/// PD on θ plus `gain` × the deformation speed `k` (of u[1..]), with its Jacobian.
fn controller(k: usize, gain: f64) -> impl HubTorque {
    from_fn(move |_t, theta, omega, _q: &[f64], u: &[f64]| {
        -STIFFNESS * (theta - TARGET) - DAMPING * omega + gain * u[k]
    })
    .with_jacobian(move |_t, _theta, _omega, q: &[f64], u: &[f64]| {
        let mut d_u = vec![0.0; u.len()];
        d_u[k] = gain;
        TorqueJacobian {
            d_theta: -STIFFNESS,
            d_omega: -DAMPING,
            d_q: vec![0.0; q.len()],
            d_u,
        }
    })
}

#[test]
fn printed_slews_equal_the_scene_run_in_process() {
    let printed = printed();
    let model: &dyn Model = &models::panel::Model;
    let info = model.info();
    assert_eq!(
        model.info().torque_law,
        Some(&TorqueLaw::Pd {
            target_angle: TARGET,
            stiffness: STIFFNESS,
            damping: DAMPING,
        })
    );
    assert_eq!(printed["model"], "panel");
    assert_eq!(number(&printed, "t_end_s"), info.simulation.t_end);
    assert_eq!(number(&printed, "target_angle_rad"), TARGET);

    // The modal gain, g = 2 ζ J √(k (m − c²/J)) / c with ζ = 0.1, from the model at rest.
    let n = info.dof();
    let i = info
        .coordinates
        .iter()
        .position(|c| *c == "q_transverse_1_1")
        .unwrap();
    let zero = vec![0.0; n];
    let (mut mass, mut dq) = (vec![0.0; n * n], vec![0.0; n * n]);
    let hub = HubState::free(0.0);
    model.mass(hub, &zero, &mut mass);
    kanegen_runtime::forcing_dq(model, hub, &zero, &zero, &mut dq);
    let (j, c, m, k) = (mass[0], mass[i * n], mass[i + i * n], -dq[i + i * n]);
    let gain = 2.0 * 0.1 * j * (k * (m - c * c / j)).sqrt() / c;
    assert_eq!(number(&printed, "modal_gain_n_m_s"), gain);

    let pd = controller(i - 1, 0.0);
    let pd_rows = run(&WithTorque::new(model, &pd).unwrap());
    check(&printed, "pd", &pd_rows);
    let modal = controller(i - 1, gain);
    let modal_rows = run(&WithTorque::new(model, &modal).unwrap());
    check(&printed, "pd_modal", &modal_rows);

    // What the scene must show. Both slews settle on the target (a rigid body under this
    // PD settles with time constant 2 J_total / c ≈ 3 s; 40 s is many of them).
    for rows in [&pd_rows, &modal_rows] {
        let last = rows.last().unwrap();
        assert!(
            (last.2 - TARGET).abs() < 1e-3,
            "θ − θ* = {:e}",
            last.2 - TARGET
        );
        assert!(last.3.abs() < 1e-2, "ω = {:e}", last.3);
    }
    // The slew bends the panel, and the modal feedback (a designed 10 % of critical damping
    // on the first mode) leaves a residual vibration an order of magnitude smaller.
    let residual = |rows: &[(f64, f64, f64, f64)]| {
        rows.iter()
            .filter(|r| r.0 >= 30.0)
            .fold(0.0f64, |m, r| m.max(r.1.abs()))
    };
    let (r_pd, r_modal) = (residual(&pd_rows), residual(&modal_rows));
    println!("residual max |tip|: PD {r_pd:e} m, PD + modal feedback {r_modal:e} m");
    assert!(
        r_pd > 1e-3,
        "the plain PD slew must excite the panel: {r_pd:e}"
    );
    assert!(r_modal < 0.1 * r_pd, "{r_modal:e} vs {r_pd:e}");
    assert_eq!(
        number(&printed, "residual_ratio_modal_over_pd"),
        r_modal / r_pd
    );
}
