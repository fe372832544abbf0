//! Tightening rtol never costs radau5 or radau9 accuracy at a fixed atol (issue 23,
//! defect 5): over rtol 1e-4 … 1e-12 in half decades, at the default atol, the tip error
//! against a dop853 reference at rtol 1e-13 never exceeds ×3 the error at any looser rtol,
//! on a prescribed spin-up and on a free hub (errors below [`FLOOR`] count as converged),
//! and the steps taken never fall below 0.9× those at a looser rtol.
//!
//! Hairer's transform atol' = 0.1 rtol^expm · atol/rtol loosened atol' as rtol tightened:
//! on the spin-up (everything below atol/rtol) the error grew ×60 from rtol 1e-5 to 1e-12
//! and the steps fell from 13 to 7; on the free hub (tip converged, the stretch
//! coordinates below atol/rtol) the radau5 steps fell from 43 920 to 15 604.

use std::ops::ControlFlow;

use kanegen_runtime::integrate::{Outcome, OutputSpec, Run, Settings, by_name, simulate};
use kanegen_runtime::model::Model;

/// rtol 1e-4 … 1e-12, half decades.
const LADDER: [f64; 17] = [
    1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 3e-9, 1e-9, 3e-10, 1e-10, 3e-11, 1e-11,
    3e-12, 1e-12,
];
/// The slack allowed over the smallest error at a looser rtol.
const SLACK: f64 = 3.0;
/// Errors below this (relative to the peak tip) count as converged: the free hub's tip is
/// there at every rung, where single rungs land on 1e-12 or 1e-14 by chance.
const FLOOR: f64 = 1e-9;

/// The tip at `samples` equal intervals up to `t_end`, and the steps taken.
fn tips(model: &dyn Model, method: &str, settings: &Settings, t_end: f64) -> (Vec<f64>, usize) {
    let mut integ = by_name(method, settings).expect("method");
    let mut tip = Vec::new();
    let report = simulate(
        model,
        integ.as_mut(),
        &Run::new(t_end, OutputSpec::Interval(t_end / 20.0)),
        &mut |t, q, u| {
            tip.push(model.outputs(model.info().hub_at(t), q, u).tip);
            ControlFlow::Continue(())
        },
        None,
    )
    .expect("run");
    assert_eq!(report.outcome, Outcome::Completed, "{method}");
    (tip, report.stats.steps)
}

/// max |tip − tip_ref| / max |tip_ref| over the samples.
fn error(tip: &[f64], reference: &[f64]) -> f64 {
    let scale = reference.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    tip.iter()
        .zip(reference)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
        / scale
}

fn check(name: &str, t_end: f64) {
    let model = kanegen::find(name).expect("compiled in");
    let defaults = Settings::default();
    let (reference, _) = tips(
        model,
        "dop853",
        &Settings {
            rtol: 1e-13,
            atol: 1e-16,
            ..defaults
        },
        t_end,
    );
    let mut failures = Vec::new();
    for method in ["radau5", "radau9"] {
        // The smallest error so far, and its rtol.
        let mut best: Option<(f64, f64)> = None;
        let mut most_steps = 0;
        for rtol in LADDER {
            let settings = Settings { rtol, ..defaults };
            let (tip, steps) = tips(model, method, &settings, t_end);
            let e = error(&tip, &reference);
            eprintln!(
                "{name} {method} rtol {rtol:.0e} atol {:.0e}: error {e:.2e}, {steps} steps",
                settings.atol
            );
            match best {
                Some((r0, e0)) if e > SLACK * e0.max(FLOOR) => failures.push(format!(
                    "{name} {method}: rtol {r0:.0e} → {rtol:.0e}: error {e0:.2e} → {e:.2e}"
                )),
                Some((_, e0)) if e0 <= e => {}
                _ => best = Some((rtol, e)),
            }
            if 10 * steps < 9 * most_steps {
                failures.push(format!(
                    "{name} {method}: rtol {rtol:.0e}: {steps} steps, {most_steps} at a looser rtol"
                ));
            }
            most_steps = most_steps.max(steps);
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn tightening_rtol_never_loses_accuracy_on_the_spin_up() {
    check("seed_spinup_omega10", 0.1);
}

#[test]
fn tightening_rtol_never_loses_accuracy_on_a_free_hub() {
    check("seed_free_fast", 2.0);
}
