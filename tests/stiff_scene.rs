//! The stiff solver on the many-mode scene orders of magnitude fewer steps than
//! an explicit method at the same tolerance, through the stability campaign's code path.

use kanegen_cli::stability::{SCENES, TOLERANCE, run_one};
use kanegen_runtime::Method;

#[test]
fn radau5_takes_orders_of_magnitude_fewer_steps_than_dopri5_on_many_modes() {
    let scene = SCENES
        .iter()
        .find(|s| s.model == "stab_many_modes")
        .expect("scene");
    let model = kanegen::find(scene.model).expect("stab_many_modes is compiled in");
    // --quick: 1 s of the spin-up ramp, both at rtol 1e-6, atol 1e-9.
    let radau = run_one(model, scene, Method::Radau5, true);
    let dopri = run_one(model, scene, Method::Dopri5, true);
    eprintln!("radau5: {radau:?}\ndopri5: {dopri:?}");
    assert_eq!(TOLERANCE, (1e-6, 1e-9));
    for c in [&radau, &dopri] {
        assert!(c.bounded && c.completed, "{}: {}", c.method, c.verdict);
    }
    assert!(
        100 * radau.steps < dopri.steps,
        "radau5 {} steps, dopri5 {}",
        radau.steps,
        dopri.steps
    );
    // The explicit method sits at its stability limit, which the campaign estimates.
    let limit = dopri.explicit_limit.expect("explicit limit");
    let mean = dopri.t_reached / dopri.steps as f64;
    assert!(
        mean < 3.0 * limit && mean > 0.3 * limit,
        "{mean} vs {limit}"
    );
    assert!(
        dopri.verdict.contains("stability-limited"),
        "{}",
        dopri.verdict
    );
}

#[test]
fn explicit_method_beyond_its_limit_is_stopped_with_the_limit_in_the_verdict() {
    let scene = SCENES
        .iter()
        .find(|s| s.model == "stab_thin_plate")
        .expect("scene");
    let model = kanegen::find(scene.model).expect("compiled in");
    let rk4 = run_one(model, scene, Method::Rk4, true);
    assert!(!rk4.bounded, "{rk4:?}");
    let limit = rk4.explicit_limit.expect("limit");
    assert!(limit < scene.step, "limit {limit}");
    assert!(
        rk4.verdict.contains("exceeds the explicit stability limit")
            && rk4.verdict.contains(&format!("{limit:.2e}")),
        "{}",
        rk4.verdict
    );
    assert!(!rk4.verdict.contains("NaN") && !rk4.verdict.contains("inf"));
    // An implicit method at the same step is bounded.
    let newmark = run_one(model, scene, Method::Newmark, true);
    assert!(newmark.bounded && newmark.completed, "{}", newmark.verdict);
}
