//! The example's printed numbers against the same scene run here, in process, through the
//! runtime's low-level driver (`integrate::simulate` with an observer of our own, not the
//! `Simulation` API the binary uses), on the same compiled model; plus the physics the
//! scene must respect (a free hub conserves angular momentum).

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::process::Command;

use kanegen_runtime::Model;
use kanegen_runtime::integrate::{self, Outcome, OutputSpec, Run, Settings};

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

#[test]
fn printed_residual_vibration_equals_the_scene_run_in_process() {
    let printed = printed();
    let model: &dyn Model = &models::panel::Model;
    let info = model.info();
    // The scene, stated independently: the model's [simulation] defaults, samples every
    // 0.01 s, residual over the last quarter.
    let t_end = info.simulation.t_end;
    let mut integ = integrate::by_method(
        info.simulation.integrator,
        &Settings::from_defaults(&info.simulation),
    )
    .unwrap();
    let mut rows: Vec<(f64, f64, f64, f64)> = Vec::new(); // t, tip, omega, momentum
    let report = integrate::simulate(
        model,
        integ.as_mut(),
        &Run::new(t_end, OutputSpec::Interval(0.01)),
        &mut |t, q, u| {
            let o = model.outputs(t, q, u);
            rows.push((t, o.tip, o.omega, o.momentum));
            ControlFlow::Continue(())
        },
        None,
    )
    .unwrap();
    assert_eq!(report.outcome, Outcome::Completed);

    let residual = rows
        .iter()
        .filter(|r| r.0 >= 0.75 * t_end)
        .fold(0.0f64, |m, r| m.max(r.1.abs()));
    let max_tip = rows.iter().fold(0.0f64, |m, r| m.max(r.1.abs()));
    let last = rows.last().unwrap();

    assert_eq!(printed["model"], "panel");
    assert_eq!(printed["samples"], rows.len().to_string());
    assert_eq!(number(&printed, "t_end_s"), t_end);
    // Same computation, same compiled code: equal to the last bit (1e-12 asked for).
    for (key, ours) in [
        ("residual_max_tip_last_quarter_m", residual),
        ("max_tip_m", max_tip),
        ("initial_tip_m", rows[0].1),
        ("final_omega_rad_s", last.2),
    ] {
        let theirs = number(&printed, key);
        assert!(
            (theirs - ours).abs() <= 1e-12 * ours.abs(),
            "{key}: printed {theirs:e}, in process {ours:e}"
        );
    }

    // Physics: a free hub with no torque conserves angular momentum; the output uses the
    // exact kinematics and the equations are first order, so the reported momentum drifts
    // by the truncation, O((tip/length)²) = (0.1/2)² here, not by more.
    let h0 = rows[0].3;
    let drift = rows
        .iter()
        .fold(0.0f64, |m, r| m.max((r.3 - h0).abs() / h0.abs()));
    assert!(drift < 2.5e-3, "momentum drift {drift:e}");
    let printed_drift = number(&printed, "momentum_drift_max_rel");
    assert!(
        (printed_drift - drift).abs() <= 1e-12 * drift,
        "{printed_drift:e} vs {drift:e}"
    );
    // The vibration is bounded by its start: no energy comes in.
    assert!(residual > 0.0 && residual <= max_tip);
}
