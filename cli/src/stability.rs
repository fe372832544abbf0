//! `kanegen stability`: every integrator on stiff and extreme scenes.
//!
//! The scenes are models of `models/stab_*.toml` ([`SCENES`]): many modes (stretch modes
//! near 1e5 rad/s), a very thin plate, spin far above the first frequency, a hub far
//! lighter and far heavier than the panel, a long horizon, large deflections at first and
//! full order, and the zero-order model above its critical speed (the one scene whose
//! physics diverges). Each scene runs every method once: the fixed-step methods at the
//! scene's step (far beyond the explicit stability limit on purpose), the adaptive ones at
//! rtol 1e-6, atol 1e-9, with a step budget so that a stability-limited explicit method
//! cannot run for hours.
//!
//! For each (scene, method) the campaign reports whether the solution stayed bounded, the
//! work–energy and momentum balance residuals over every step
//! ([`kanegen_runtime::balance`]: E − E0 − ∫τω dt + ∫q̇ᵀCq̇ dt and H − H0 − ∫τ dt relative
//! to their scales, for driven, damped and free runs alike; at zero and first order they
//! also hold the truncation of the equations), steps, rejected steps, wall time and a verdict in words. An explicit method beyond its
//! stability limit is stopped by the driver's divergence detection, and the verdict quotes
//! the limit estimated from the linearization ([`kanegen_runtime::integrate::stability`]); no
//! non-finite number is ever printed (absent values are `—` in text, `null` in JSON).

use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::time::Instant;

use kanegen_runtime::Method;
use kanegen_runtime::balance::{Balance, damping_matrix};
use kanegen_runtime::integrate::stability::{explicit_step_limit, linearized_eigenvalues};
use kanegen_runtime::integrate::{
    self, DivergenceReason, Outcome, OutputSpec, Run, Settings, State,
};
use kanegen_runtime::model::{Model, Motion};

use crate::Registry;

/// One scene of the campaign.
#[derive(Clone, Copy, Debug)]
pub struct Scene {
    /// Model name (`models/<name>.toml`).
    pub model: &'static str,
    /// What is extreme about it.
    pub what: &'static str,
    /// Whether the exact solution of the model's equations stays bounded.
    pub physics_bounded: bool,
    /// Step of the fixed-step methods, s.
    pub step: f64,
    /// End time of `--quick` runs, s (the model's `t_end` in full runs).
    pub quick_t_end: f64,
}

/// The scenes, in the order they are reported.
pub const SCENES: [Scene; 9] = [
    Scene {
        model: "stab_many_modes",
        what: "27 modes, stretch up to 1.03e5 rad/s",
        physics_bounded: true,
        step: 1e-3,
        quick_t_end: 1.0,
    },
    Scene {
        model: "stab_thin_plate",
        what: "h = 1e-4 m: bending 0.5 rad/s beside stretch 2.4e4 rad/s",
        physics_bounded: true,
        step: 1e-3,
        quick_t_end: 1.0,
    },
    Scene {
        model: "stab_fast_spin",
        what: "spin-up to 100 rad/s (8× the first frequency), first order",
        physics_bounded: true,
        step: 1e-3,
        quick_t_end: 1.0,
    },
    Scene {
        model: "stab_zero_supercritical",
        what: "zero order at 20 rad/s > 12.57 rad/s: the physics diverges",
        physics_bounded: false,
        step: 1e-3,
        quick_t_end: 10.0,
    },
    Scene {
        model: "stab_light_hub",
        what: "free hub J = 1 kg m² (panel 259 kg m²), full order",
        physics_bounded: true,
        step: 1e-2,
        quick_t_end: 1.0,
    },
    Scene {
        model: "stab_heavy_hub",
        what: "free hub J = 1e6 kg m² at 1.6 rad/s, full order",
        physics_bounded: true,
        step: 1e-2,
        quick_t_end: 1.0,
    },
    Scene {
        model: "stab_long_horizon",
        what: "1000 s, free hub, full order",
        physics_bounded: true,
        step: 1e-2,
        quick_t_end: 1.0,
    },
    Scene {
        model: "stab_large_deflection",
        what: "2 m initial tip deflection, first order, free hub",
        physics_bounded: true,
        step: 1e-2,
        quick_t_end: 1.0,
    },
    Scene {
        model: "stab_full_large_deflection",
        what: "2 m initial tip deflection, full order, free hub",
        physics_bounded: true,
        step: 1e-2,
        quick_t_end: 1.0,
    },
];

/// Options of the campaign.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CampaignOptions {
    /// CI-sized: end times cut to each scene's `quick_t_end`, a smaller step budget.
    pub quick: bool,
}

/// Steps allowed per run of an explicit method (full campaign / quick): they are
/// stability-limited on these scenes and would otherwise run for hours.
pub const STEP_BUDGET: [usize; 2] = [2_000_000, 200_000];
/// Steps allowed per run of an implicit method (a safety net only).
pub const IMPLICIT_STEP_BUDGET: usize = 20_000_000;
/// Relative and absolute tolerance of the adaptive methods.
pub const TOLERANCE: (f64, f64) = (1e-6, 1e-9);

/// The result of one (scene, method).
#[derive(Clone, Debug)]
pub struct Case {
    /// Model name.
    pub scene: &'static str,
    /// Integrator name.
    pub method: Method,
    /// The setting, as text (`h = 1e-3 s` or `rtol 1e-6`).
    pub setting: String,
    /// End time asked for, s.
    pub t_end: f64,
    /// Time reached, s.
    pub t_reached: f64,
    /// The solution stayed bounded up to `t_reached` (no divergence, no failure).
    pub bounded: bool,
    /// The run reached `t_end`.
    pub completed: bool,
    /// max |r_E| / S_E, the work–energy balance residual over the steps taken (bounded
    /// runs whose model gives the torque the balance needs).
    pub energy_balance: Option<f64>,
    /// max |r_H| / S_H, the momentum balance residual (same).
    pub momentum_balance: Option<f64>,
    /// max |tip| over the samples, m (bounded runs).
    pub max_tip: Option<f64>,
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Wall time, s.
    pub time_s: f64,
    /// The explicit stability limit estimated at the start (explicit methods), s.
    pub explicit_limit: Option<f64>,
    /// The verdict in words.
    pub verdict: String,
}

fn settings(model: &dyn Model, scene: &Scene, method: Method) -> (Settings, String) {
    let mut s = Settings::from_defaults(&model.info().simulation);
    if method.is_adaptive() {
        (s.rtol, s.atol) = TOLERANCE;
        (s, format!("rtol {:e}", s.rtol))
    } else {
        s.step = scene.step;
        (s, format!("h = {:e} s", s.step))
    }
}

fn explicit_limit(model: &dyn Model, poly: &[f64]) -> Option<f64> {
    let start = State::initial(model.info());
    let eig = linearized_eigenvalues(model, start.t, &start.q, &start.u).ok()?;
    explicit_step_limit(poly, &eig)
}

/// Run one (scene, method); `model` must be the scene's model.
pub fn run_one(model: &dyn Model, scene: &Scene, method: Method, quick: bool) -> Case {
    let info = model.info();
    let t_end = if quick {
        info.simulation.t_end.min(scene.quick_t_end)
    } else {
        info.simulation.t_end
    };
    let budget = if method.is_explicit() {
        STEP_BUDGET[usize::from(quick)]
    } else {
        IMPLICIT_STEP_BUDGET
    };
    let (settings, setting) = settings(model, scene, method);
    let mut case = Case {
        scene: scene.model,
        method,
        setting,
        t_end,
        t_reached: 0.0,
        bounded: false,
        completed: false,
        energy_balance: None,
        momentum_balance: None,
        max_tip: None,
        steps: 0,
        rejected: 0,
        time_s: 0.0,
        explicit_limit: None,
        verdict: String::new(),
    };
    let mut integrator = match integrate::by_method(method, &settings) {
        Ok(i) => i,
        Err(e) => {
            case.verdict = format!("not run: {e}");
            return case;
        }
    };
    case.explicit_limit = integrator
        .stability_polynomial()
        .and_then(|p| explicit_limit(model, p));
    let dt_sample = t_end / 1000.0;
    let (mut next_sample, mut steps) = (0.0, 0usize);
    let mut tip = 0.0f64;
    // The balance of a prescribed hub needs the model's required torque; without it the
    // residual is n/a and not computed (its evaluations would only cost time).
    let balanced = info.motion == Motion::Free || model.capabilities().required_torque.is_some();
    let mut balance = Balance::new(
        model,
        damping_matrix(model),
        0.0,
        info.initial_q,
        info.initial_u,
    );
    let start = Instant::now();
    let result = integrate::simulate_observing_steps(
        model,
        integrator.as_mut(),
        &Run::new(t_end, OutputSpec::Steps),
        &mut |t, q, u| {
            if t >= next_sample || t >= t_end {
                next_sample = t + dt_sample;
                let o = model.outputs(model.info().hub_at(t), q, u);
                tip = tip.max(o.tip.abs());
            }
            steps += 1;
            if steps > budget {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        },
        &mut |m, i| {
            if balanced {
                balance.step(m, i);
            }
        },
        None,
    );
    case.time_s = start.elapsed().as_secs_f64();
    let residuals = balance.summary();
    let (r_e, r_h) = if balanced {
        (
            residuals.energy_relative().1,
            residuals.momentum_relative().1,
        )
    } else {
        (f64::NAN, f64::NAN)
    };
    let report = match result {
        Ok(r) => r,
        Err(e) => {
            case.t_reached = integrator.t();
            let s = integrator.stats();
            (case.steps, case.rejected) = (s.steps, s.rejected);
            case.verdict = format!("FAILED at t = {:.4} s: {e}", case.t_reached);
            return case;
        }
    };
    case.t_reached = report.t_reached;
    case.steps = report.stats.steps;
    case.rejected = report.stats.rejected;
    let limit_text = case
        .explicit_limit
        .map(|l| format!("; explicit stability limit ≈ {l:.2e} s"))
        .unwrap_or_default();
    let mean_step = case.t_reached / case.steps.max(1) as f64;
    let healthy = |case: &mut Case| {
        case.bounded = true;
        case.max_tip = tip.is_finite().then_some(tip);
        case.energy_balance = r_e.is_finite().then_some(r_e);
        case.momentum_balance = r_h.is_finite().then_some(r_h);
    };
    case.verdict = match (&report.outcome, scene.physics_bounded) {
        (Outcome::Completed, bounded) => {
            healthy(&mut case);
            case.completed = true;
            let mut v = if bounded {
                "bounded".to_string()
            } else {
                "DID NOT DIVERGE where the physics does: numerical damping hid the \
                 instability"
                    .to_string()
            };
            if let Some(d) = case.energy_balance {
                let _ = write!(v, "; energy balance residual {d:.1e}");
            }
            if method.is_adaptive() {
                let _ = write!(v, "; mean step {mean_step:.2e} s");
            }
            if let Some(l) = case.explicit_limit
                && mean_step > 0.3 * l
            {
                let _ = write!(v, ", stability-limited (limit ≈ {l:.2e} s)");
            }
            v
        }
        (Outcome::Stopped { t }, _) => {
            healthy(&mut case);
            format!(
                "bounded, but stopped by the step budget ({budget} steps) at t = {t:.3} of \
                 {t_end} s: mean step {mean_step:.2e} s{limit_text}"
            )
        }
        (
            Outcome::Diverged {
                t,
                step,
                reason,
                growth_rate,
                explicit_step_limit_exceeded,
            },
            bounded,
        ) => {
            let rate = growth_rate
                .filter(|r| r.is_finite())
                .map(|r| format!(", growth rate {r:.3e} 1/s"))
                .unwrap_or_default();
            let what = describe(reason, info.dof());
            // An adaptive method's step sits near the limit by design; its error control
            // sees a numerical instability, so its divergence is the physics' when the
            // physics diverges. A fixed step beyond the limit is the method's instability.
            let limit = explicit_step_limit_exceeded
                .or(case.explicit_limit.filter(|l| *step > *l))
                .filter(|_| bounded || !method.is_adaptive());
            match (limit, bounded) {
                (Some(l), _) => format!(
                    "UNSTABLE, stopped at t = {t:.4} s ({what}{rate}): step {step:.2e} s \
                     exceeds the explicit stability limit ≈ {l:.2e} s"
                ),
                (None, true) => format!("UNSTABLE: diverged at t = {t:.4} s ({what}{rate})"),
                (None, false) => {
                    format!("diverged at t = {t:.4} s ({what}{rate}), as the physics does")
                }
            }
        }
    };
    case
}

/// A divergence reason in a few words, numbers to 3 digits.
fn describe(reason: &DivergenceReason, n: usize) -> String {
    match reason {
        DivergenceReason::Bound {
            index,
            value,
            bound,
        } => {
            let name = if *index < n {
                format!("q[{index}]")
            } else {
                format!("u[{}]", index - n)
            };
            format!("{name} = {value:.3e} beyond {bound:.1e}")
        }
        DivergenceReason::NonFinite => "state became non-finite".into(),
        DivergenceReason::StepCollapse { step } => format!("step collapsed to {step:.2e} s"),
        DivergenceReason::NewtonFailure {
            iterations, growth, ..
        } => format!("Newton failed after {iterations} iterations once ‖q‖ grew {growth:.1e}×"),
    }
}

/// Run the campaign over `models` (the compiled ones).
///
/// # Errors
/// A scene's model is not compiled in.
pub fn run(models: &Registry<'_>, o: CampaignOptions) -> Result<Vec<Case>, String> {
    let mut cases = Vec::new();
    for scene in &SCENES {
        let model = models.find(scene.model)?;
        // `exact-linear` is `radau5` on every stiff stretch it could fail on (the ramp, or
        // the whole run off the linear prescribed scenes): the campaign runs the others.
        for &method in Method::ALL.iter().filter(|&&m| m != Method::ExactLinear) {
            cases.push(run_one(model, scene, method, o.quick));
        }
    }
    Ok(cases)
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| "—".to_string(), |x| format!("{x:.1e}"))
}

/// The campaign as JSON: an array of objects with `scene, method, bounded,
/// energy_balance, steps, rejected, time_s, verdict` and more (`null` where a value does
/// not apply).
pub fn json(cases: &[Case]) -> serde_json::Value {
    let finite = |v: Option<f64>| v.filter(|x| x.is_finite());
    serde_json::Value::Array(
        cases
            .iter()
            .map(|c| {
                serde_json::json!({
                    "scene": c.scene,
                    "method": c.method.as_str(),
                    "setting": c.setting,
                    "bounded": c.bounded,
                    "completed": c.completed,
                    "t_end": c.t_end,
                    "t_reached": c.t_reached,
                    "energy_balance": finite(c.energy_balance),
                    "momentum_balance": finite(c.momentum_balance),
                    "max_tip": finite(c.max_tip),
                    "steps": c.steps,
                    "rejected": c.rejected,
                    "time_s": c.time_s,
                    "explicit_limit": finite(c.explicit_limit),
                    "verdict": c.verdict,
                })
            })
            .collect(),
    )
}

/// Whether `method` is implicit (the methods that must stay bounded on every bounded scene).
pub fn is_implicit(method: Method) -> bool {
    !method.is_explicit()
}

/// The cases of one scene, in the order they were run.
fn scene_cases<'a>(cases: &'a [Case], scene: &Scene) -> Vec<&'a Case> {
    cases.iter().filter(|c| c.scene == scene.model).collect()
}

/// The campaign as text: one table per scene, then the summary.
pub fn text(cases: &[Case]) -> String {
    let mut s = String::new();
    for scene in &SCENES {
        let rows = scene_cases(cases, scene);
        if rows.is_empty() {
            continue;
        }
        let _ = writeln!(
            s,
            "\n{} — {} (t_end = {} s)",
            scene.model, scene.what, rows[0].t_end
        );
        let _ = writeln!(
            s,
            "  {:<18} {:<15} {:<8} {:>8} {:>8} {:>9} {:>7} {:>8}  verdict",
            "method", "setting", "bounded", "r_E", "r_H", "steps", "rejected", "time [s]"
        );
        for c in rows {
            let _ = writeln!(
                s,
                "  {:<18} {:<15} {:<8} {:>8} {:>8} {:>9} {:>7} {:>8.3}  {}",
                c.method,
                c.setting,
                if c.bounded { "yes" } else { "no" },
                opt(c.energy_balance),
                opt(c.momentum_balance),
                c.steps,
                c.rejected,
                c.time_s,
                c.verdict
            );
        }
    }
    let _ = write!(s, "\n{}", summary(cases));
    s
}

/// The conclusions: implicit methods on bounded scenes, explicit methods beyond their
/// limit, the scene whose physics diverges.
pub fn summary(cases: &[Case]) -> String {
    let mut s = String::new();
    let bounded_scene = |c: &Case| {
        SCENES
            .iter()
            .any(|sc| sc.model == c.scene && sc.physics_bounded)
    };
    let implicit: Vec<&Case> = cases
        .iter()
        .filter(|c| is_implicit(c.method) && bounded_scene(c))
        .collect();
    let ok = implicit.iter().filter(|c| c.bounded && c.completed).count();
    let _ = writeln!(
        s,
        "implicit methods on scenes whose physics is bounded: {ok} of {} runs completed bounded",
        implicit.len()
    );
    for c in implicit.iter().filter(|c| !(c.bounded && c.completed)) {
        let _ = writeln!(s, "  {} {}: {}", c.scene, c.method, c.verdict);
    }
    let stopped: Vec<&Case> = cases
        .iter()
        .filter(|c| c.method.is_explicit() && bounded_scene(c) && !c.bounded)
        .collect();
    let _ = writeln!(
        s,
        "explicit runs stopped beyond their stability limit: {} (each verdict gives the limit)",
        stopped.len()
    );
    let budget: Vec<String> = cases
        .iter()
        .filter(|c| c.bounded && !c.completed)
        .map(|c| format!("{} {}", c.scene, c.method))
        .collect();
    if !budget.is_empty() {
        let _ = writeln!(
            s,
            "stopped by the step budget (stability-limited explicit runs): {}",
            budget.join(", ")
        );
    }
    for sc in SCENES.iter().filter(|sc| !sc.physics_bounded) {
        let rows = scene_cases(cases, sc);
        let physical = rows
            .iter()
            .filter(|c| c.verdict.ends_with("as the physics does"))
            .count();
        let unstable = rows
            .iter()
            .filter(|c| c.verdict.starts_with("UNSTABLE"))
            .count();
        let _ = writeln!(
            s,
            "{} (physics diverges): {physical} of {} methods report the divergence of the \
             physics{}",
            sc.model,
            rows.len(),
            if unstable > 0 {
                format!(", {unstable} stopped earlier by their own instability")
            } else {
                String::new()
            }
        );
    }
    let radau = cases
        .iter()
        .find(|c| c.scene == "stab_many_modes" && c.method == Method::Radau5);
    let dopri = cases
        .iter()
        .find(|c| c.scene == "stab_many_modes" && c.method == Method::Dopri5);
    if let (Some(r), Some(d)) = (radau, dopri)
        && r.steps > 0
    {
        let (ratio, note) = if d.completed {
            (d.steps as f64 / r.steps as f64, "")
        } else {
            let full = d.steps as f64 * d.t_end / d.t_reached.max(f64::MIN_POSITIVE);
            (full / r.steps as f64, ", extrapolated to the full horizon")
        };
        let _ = writeln!(
            s,
            "stab_many_modes at rtol {:e}: radau5 {} steps, dopri5 {} steps in {:.3} of {} s \
             ({ratio:.0}× more{note})",
            TOLERANCE.0, r.steps, d.steps, d.t_reached, d.t_end
        );
    }
    s
}

/// One cell of [`markdown`]: the outcome of a (scene, method) in a few deterministic
/// words (no wall time).
fn cell(c: &Case) -> String {
    let residual = c.energy_balance.map(|d| format!("r_E {d:.1e}"));
    let steps = c.method.is_adaptive().then(|| format!("{} steps", c.steps));
    if c.verdict.starts_with("not run") || c.verdict.starts_with("FAILED") {
        return format!("FAILED at t = {:.3} s", c.t_reached);
    }
    if c.bounded && c.completed {
        let note = if c.verdict.starts_with("DID NOT DIVERGE") {
            Some("did not diverge".to_string())
        } else {
            match (residual, steps) {
                (Some(r), Some(n)) => Some(format!("{r}, {n}")),
                (r, n) => r.or(n),
            }
        };
        return note.map_or_else(|| "✓".to_string(), |n| format!("✓ {n}"));
    }
    if c.bounded {
        let mut s = format!("step budget at t = {:.1} s", c.t_reached);
        if let Some(r) = residual {
            let _ = write!(s, ", {r}");
        }
        return s;
    }
    if c.verdict.ends_with("as the physics does") {
        return format!("↗ t = {:.3} s", c.t_reached);
    }
    // The limit the verdict names (the driver's estimate when it stopped the run, else the
    // one at the start), as `run_one` wrote it.
    match c
        .verdict
        .split_once("exceeds the explicit stability limit ≈ ")
    {
        Some((_, limit)) => format!("✗ limit {limit}"),
        None => format!("✗ diverged at t = {:.3} s", c.t_reached),
    }
}

/// The campaign as Markdown (`kanegen stability --markdown`): one row per scene, one
/// column per method, a legend and the summary. Only deterministic quantities (verdicts,
/// steps, balance residuals, limits, times reached), no wall time, so that the documentation's copy
/// can be compared with a fresh run.
pub fn markdown(cases: &[Case], o: CampaignOptions) -> String {
    let mut methods: Vec<Method> = Vec::new();
    for c in cases {
        if !methods.contains(&c.method) {
            methods.push(c.method);
        }
    }
    let mut s = String::new();
    let _ = write!(s, "| scene | what is extreme | fixed step |");
    for m in &methods {
        let _ = write!(s, " {m} |");
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "|---|---|---|{}", "---|".repeat(methods.len()));
    for scene in &SCENES {
        let rows = scene_cases(cases, scene);
        if rows.is_empty() {
            continue;
        }
        let _ = write!(
            s,
            "| `{}` | {} (t_end = {} s) | {:e} s |",
            scene.model, scene.what, rows[0].t_end, scene.step
        );
        for m in &methods {
            let text = rows
                .iter()
                .find(|c| c.method == *m)
                .map_or_else(|| "—".to_string(), |c| cell(c));
            let _ = write!(s, " {text} |");
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(
        s,
        "\nFixed-step methods at the scene's step, adaptive ones at rtol {:e}, atol {:e}; \
         explicit runs capped at {} steps. ✓ bounded to the end (r_E: the work–energy \
         balance residual, max over the steps of |E − E0 − ∫τω dt + ∫q̇ᵀCq̇ dt| relative to \
         max(max |E|, ∫|τω| dt, ∫q̇ᵀCq̇ dt), docs/physics.md §10; at zero and first order it \
         also holds the truncation of the equations, the same for every method; the adaptive \
         methods' accepted steps); ✗ stopped by the driver because the \
         step exceeds the explicit stability limit estimated from the linearization (the \
         limit shown); ↗ diverged where the physics diverges, at the time shown; step budget: \
         bounded, but stopped by the step budget at the time shown.\n",
        TOLERANCE.0,
        TOLERANCE.1,
        STEP_BUDGET[usize::from(o.quick)]
    );
    let _ = writeln!(s, "```text\n{}```", summary(cases));
    s
}
