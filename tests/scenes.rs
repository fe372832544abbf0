//! The paper's scenes (docs/physics.md §8) end to end: what kanegen must show.
//!
//! Scene 2.1 (Fig. 4): prescribed spin-up; scene 2.2 (Fig. 5–7): free hub.

use kanegen_cli::simulate::{SimOptions, SimResult, run_scene};
use kanegen_codegen::model::Motion;
use kanegen_runtime::integrate::Outcome;

/// Published Southwell coefficient of the first mode of a uniform cantilever rotating
/// about its root (zero hub radius), e.g. Wright et al. (1982): 1.1933.
const SOUTHWELL_1: f64 = 1.1933;

/// An independent one-mode estimate of a spin-up scene, from Euler–Bernoulli beam theory
/// and the spin law of eq. 31 written here (nothing from the generator): the first
/// cantilever mode C1(ξ) (∫C1² = 1, C1(1) = 2, ∫ξ C1 = 2/β1²; the plate's mode (1,1) is
/// uniform across the width, so it is this beam mode with EI = D b), modal mass ρ a b,
/// ω0² = β1⁴ D/(ρ a⁴), loaded by the hub's angular acceleration (force −ρ ω̇ x per area in
/// the plane of rotation) and stiffened (first order) by (K_S − 1) ω², or softened (zero
/// order) by −ω²:  q̈ + (ω0² + c ω(t)²) q = −ω̇(t) a · 2/β1².  Integrated by RK4 at 1e-4 s.
/// Returns (peak |tip| = 2 max|q| for t ≤ t_peak_end, the first time max(|q|, |q̇|) > 1e3,
/// ω0).
fn one_mode_estimate(name: &str, first_order: bool, t_end: f64) -> (f64, Option<f64>, f64) {
    let spec = kanegen_testkit::spec(name);
    let Motion::SpinUp {
        steady_rate,
        ramp_time,
    } = spec.hub.motion
    else {
        panic!("{name} is a spin-up scene")
    };
    assert_eq!(spec.hub.radius, 0.0, "{name}: the estimate is for r0 = 0");
    let p = &spec.plate;
    let mut beta = 1.875f64;
    for _ in 0..50 {
        let g = beta.cos() * beta.cosh() + 1.0;
        let dg = -beta.sin() * beta.cosh() + beta.cos() * beta.sinh();
        beta -= g / dg;
    }
    let d = kanegen_core::plate::rigidity(p.youngs_modulus, p.thickness, p.poisson_ratio);
    let w0sq = beta.powi(4) * d / (p.areal_density * p.length.powi(4));
    let c = if first_order { SOUTHWELL_1 - 1.0 } else { -1.0 };
    let load = p.length * 2.0 / (beta * beta);
    let k = std::f64::consts::TAU / ramp_time;
    let spin = |t: f64| {
        if t < ramp_time {
            (
                steady_rate / ramp_time * (t - (k * t).sin() / k),
                steady_rate / ramp_time * (1.0 - (k * t).cos()),
            )
        } else {
            (steady_rate, 0.0)
        }
    };
    let rhs = |t: f64, q: f64, v: f64| {
        let (w, wd) = spin(t);
        (v, -(w0sq + c * w * w) * q - wd * load)
    };
    let h = 1e-4;
    let (mut t, mut q, mut v) = (0.0, 0.0, 0.0);
    let (mut peak, mut diverged) = (0.0f64, None);
    while t < t_end - 0.5 * h {
        let (k1q, k1v) = rhs(t, q, v);
        let (k2q, k2v) = rhs(t + 0.5 * h, q + 0.5 * h * k1q, v + 0.5 * h * k1v);
        let (k3q, k3v) = rhs(t + 0.5 * h, q + 0.5 * h * k2q, v + 0.5 * h * k2v);
        let (k4q, k4v) = rhs(t + h, q + h * k3q, v + h * k3v);
        q += h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
        v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        t += h;
        peak = peak.max(2.0 * q.abs());
        if q.abs().max(v.abs()) > 1e3 {
            diverged = Some(t);
            break;
        }
    }
    (peak, diverged, w0sq.sqrt())
}

fn run(name: &str, opts: SimOptions) -> SimResult {
    let m = kanegen::find(name).unwrap_or_else(|| panic!("model {name} compiled"));
    run_scene(m, &opts).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn opts(integrator: &str, step: Option<f64>, dt_out: f64) -> SimOptions {
    SimOptions {
        integrator: Some(integrator.into()),
        step,
        dt_out: Some(dt_out),
        ..SimOptions::default()
    }
}

/// max |tip| over rows with t in [t0, t1].
fn max_tip_in(r: &SimResult, t0: f64, t1: f64) -> f64 {
    let t = r.table.column("t").unwrap();
    let tip = r.table.column("tip").unwrap();
    t.iter()
        .zip(&tip)
        .filter(|(t, _)| **t >= t0 && **t <= t1)
        .fold(0.0f64, |m, (_, v)| m.max(v.abs()))
}

#[test]
fn spin_up_first_order_stays_bounded_with_residual_vibration() {
    for (name, peak_max) in [("seed_spinup_omega10", 0.05), ("seed_spinup_omega15", 0.08)] {
        let r = run(name, opts("wilson-theta", Some(1e-4), 1e-3));
        assert!(
            matches!(r.report.outcome, Outcome::Completed),
            "{name}: {}",
            r.report.outcome
        );
        let peak = max_tip_in(&r, 0.0, 5.0);
        assert!(peak > 1e-3 && peak < peak_max, "{name}: ramp peak {peak}");
        // Against the one-mode beam estimate: the higher modes and the plate's stretch
        // coupling are left out of it (the static tip of a cantilever under a linear load
        // is 11/120 p a⁴/EI, the first mode alone gives 0.4 % more), and K_S − 1 carries
        // the 3×2 basis' 0.185 vs 0.193 (a 0.2 % effect at ω ≤ 7.5 rad/s): 2 %.
        let (estimate, _, _) = one_mode_estimate(name, true, 5.0);
        let rel = (peak - estimate).abs() / estimate;
        eprintln!(
            "{name}: ramp peak tip {peak:.5e} m, one-mode beam estimate {estimate:.5e} m: \
             measured difference {rel:.2e}; asserted ≤ 2e-2"
        );
        assert!(rel <= 2e-2, "{name}: peak {peak} vs estimate {estimate}");
        // After the ramp (T = 5 s): a small residual vibration that neither grows nor
        // vanishes (Wilson-θ's numerical damping is slight at this step).
        let early = max_tip_in(&r, 6.0, 13.0);
        let late = max_tip_in(&r, 13.0, 20.0);
        assert!(
            early > 1e-6 && early < 0.1 * peak,
            "{name}: residual {early}"
        );
        assert!(
            late < 1.5 * early && late > 0.3 * early,
            "{name}: {early} then {late}"
        );
    }
}

#[test]
fn spin_up_zero_order_diverges_above_the_first_frequency() {
    let r = run(
        "seed_spinup_omega15_zero",
        opts("wilson-theta", Some(1e-4), 1e-3),
    );
    let Outcome::Diverged { t, growth_rate, .. } = r.report.outcome else {
        panic!("zero order at 15 rad/s must diverge: {}", r.report.outcome);
    };
    // ω(t) passes the first natural frequency (≈ 12.85 rad/s) during the ramp; the
    // divergence needs some e-folding times after that.
    assert!(t > 2.5 && t < 20.0, "diverged at {t}");
    // Against the one-mode beam estimate of the same criterion (|q| or |q̇| > 1e3, the
    // driver's floor from rest). Near the end the amplitude grows as e^{σt} with
    // σ = √(Ω² − ω0²) ≈ 7.7 1/s: a factor 2 in the amplitude the estimate misses (higher
    // modes, stretch coupling) moves the time by ln 2/σ = 0.09 s; 0.1 s is asserted.
    let (_, estimate, w0) = one_mode_estimate("seed_spinup_omega15_zero", false, 20.0);
    let estimate = estimate.expect("the one-mode zero-order estimate diverges");
    eprintln!(
        "zero order at 15 rad/s: diverged at {t:.3} s, one-mode estimate {estimate:.3} s: \
         measured difference {:.3} s; asserted ≤ 0.1 s",
        (t - estimate).abs()
    );
    assert!(
        (t - estimate).abs() <= 0.1,
        "diverged at {t}, estimate {estimate}"
    );
    // The fitted growth rate against the linearised σ = √(ω² − ω0²) at ω = Ω = 15.
    let sigma = (15.0f64 * 15.0 - w0 * w0).sqrt();
    let g = growth_rate.expect("growth rate fitted");
    eprintln!(
        "zero order at 15 rad/s: growth rate {g:.3} 1/s, linearised σ {sigma:.3} 1/s; asserted within 10 %"
    );
    assert!(
        (g - sigma).abs() <= 0.1 * sigma,
        "growth rate {g} vs σ {sigma}"
    );
    // The same spin rate in first order stays bounded: the dynamic stiffening.
    let first = run(
        "seed_spinup_omega15",
        opts("wilson-theta", Some(1e-4), 1e-3),
    );
    assert!(matches!(first.report.outcome, Outcome::Completed));
    assert!(first.max_tip() < 0.1);
}

#[test]
fn wilson_at_the_paper_step_agrees_with_tight_dormand_prince() {
    let w = run(
        "seed_spinup_omega10",
        opts("wilson-theta", Some(1e-4), 1e-2),
    );
    let d = run(
        "seed_spinup_omega10",
        SimOptions {
            integrator: Some("dopri5".into()),
            rtol: Some(1e-10),
            atol: Some(1e-12),
            dt_out: Some(1e-2),
            ..SimOptions::default()
        },
    );
    assert!(
        matches!(w.report.outcome, Outcome::Completed),
        "{}",
        w.report.outcome
    );
    assert!(
        matches!(d.report.outcome, Outcome::Completed),
        "{}",
        d.report.outcome
    );
    let diff = kanegen_cli::demo::relative_difference(&w, &d, "tip");
    // Wilson-θ is second order: at h = 1e-4 its error is far below the physics. The bound
    // is 3× the measured difference (DOPRI5 at rtol 1e-10 is the reference); a
    // first-order error, or a step 2× larger, exceeds it.
    eprintln!(
        "Wilson-θ h = 1e-4 vs DOPRI5 rtol 1e-10: measured {diff:.2e} of the peak tip; asserted ≤ 2e-6"
    );
    assert!(diff < 2e-6, "relative difference {diff}");
    assert!(diff > 0.0);
}

#[test]
fn free_hub_slow_first_and_zero_order_are_close() {
    let first = run("seed_free_slow", opts("wilson-theta", Some(1e-3), 0.05));
    let zero = run(
        "seed_free_slow_zero",
        opts("wilson-theta", Some(1e-3), 0.05),
    );
    assert!(!first.diverged() && !zero.diverged());
    assert!(matches!(first.report.outcome, Outcome::Completed));
    assert!(matches!(zero.report.outcome, Outcome::Completed));
    let tip = kanegen_cli::demo::relative_difference(&zero, &first, "tip");
    let omega = kanegen_cli::demo::relative_difference(&zero, &first, "omega");
    eprintln!(
        "free hub ω0 = 0.02: zero vs first order, measured tip {tip:.2e}, ω {omega:.2e} of the peak; \
         asserted tip ≤ 8e-2, ω ≤ 5e-2"
    );
    assert!(tip < 0.08, "tip differs by {tip} of its peak");
    assert!(omega < 0.05, "ω differs by {omega} of its peak");
}

#[test]
fn free_hub_fast_zero_order_diverges_first_order_bounded() {
    let first = run("seed_free_fast", opts("wilson-theta", Some(1e-3), 0.05));
    let zero = run(
        "seed_free_fast_zero",
        opts("wilson-theta", Some(1e-3), 0.05),
    );
    assert!(matches!(first.report.outcome, Outcome::Completed));
    assert!(first.max_tip() < 0.6, "{}", first.max_tip());
    assert!(zero.diverged(), "{}", zero.report.outcome);
}

#[test]
fn full_order_conserves_energy_and_momentum_to_the_integrators_accuracy() {
    // Wilson-θ is second order: the drift must fall about 4× per halving of the step,
    // i.e. it is the integrator's error, not the model's.
    // Over the 100 s of the paper's scene 2.2 (docs/validation.md).
    let drift = |h: f64| {
        let mut o = opts("wilson-theta", Some(h), 0.05);
        o.t_end = Some(100.0);
        let r = run("seed_free_full", o);
        assert!(matches!(r.report.outcome, Outcome::Completed));
        (r.energy_drift().1, r.momentum_drift().1)
    };
    let (e1, h1) = drift(2e-3);
    let (e2, h2) = drift(1e-3);
    eprintln!(
        "full order, 100 s: drift at h = 2e-3: E {e1:.2e}, H {h1:.2e}; at h = 1e-3: E {e2:.2e}, \
         H {h2:.2e}; falls E {:.2}×, H {:.2}×; asserted drift at 1e-3 ≤ 2e-6, falls ≥ 3.5×",
        e1 / e2,
        h1 / h2
    );
    assert!(e2 < 2e-6 && h2 < 2e-6, "drift {e2} {h2}");
    assert!(e2 < e1 / 3.5, "energy drift {e1} → {e2}");
    assert!(h2 < h1 / 3.5, "momentum drift {h1} → {h2}");
}
