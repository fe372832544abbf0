//! [`simulate`]: run an integrator to the end time, feed an observer, detect divergence.

use std::collections::VecDeque;
use std::fmt;
use std::ops::ControlFlow;

use super::stability::{explicit_step_limit, linearized_eigenvalues};
use super::{IntegrateError, Integrator, Stats, check_dims, max_abs, require_positive};
use crate::{Model, ModelInfo, Motion};

/// A point of the trajectory.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    /// Time, s.
    pub t: f64,
    /// Generalized coordinates.
    pub q: Vec<f64>,
    /// Generalized speeds.
    pub u: Vec<f64>,
}

impl State {
    /// The model's initial state (`info.initial_q`, `info.initial_u`) at t = 0.
    pub fn initial(info: &ModelInfo) -> Self {
        State {
            t: 0.0,
            q: info.initial_q.to_vec(),
            u: info.initial_u.to_vec(),
        }
    }
}

/// When the observer is called.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OutputSpec {
    /// At the start and after every accepted step.
    Steps,
    /// At exactly t0 + k·dt, k = 0, 1, … while ≤ t_end (dense output of the method).
    Interval(f64),
}

/// When a run counts as diverged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DivergenceLimits {
    /// A coordinate or speed beyond max(`growth` × initial scale, `floor`) is divergence;
    /// the initial scale is max |q0|, |u0|.
    pub growth: f64,
    /// Absolute floor of the bound (for runs that start from rest).
    pub floor: f64,
    /// Steps kept for the growth-rate fit.
    pub history: usize,
}

impl Default for DivergenceLimits {
    fn default() -> Self {
        DivergenceLimits {
            growth: 1e6,
            floor: 1e3,
            history: 32,
        }
    }
}

/// What [`simulate`] is asked to do.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// End time, s.
    pub t_end: f64,
    /// Observer schedule.
    pub output: OutputSpec,
    /// Divergence criteria.
    pub divergence: DivergenceLimits,
    /// Start state; `None`: [`State::initial`].
    pub start: Option<State>,
}

impl Run {
    /// From the model's initial state at t = 0 to `t_end`, default divergence limits.
    pub fn new(t_end: f64, output: OutputSpec) -> Self {
        Run {
            t_end,
            output,
            divergence: DivergenceLimits::default(),
            start: None,
        }
    }
}

/// Why a run was declared diverged.
#[derive(Clone, Debug, PartialEq)]
pub enum DivergenceReason {
    /// A coordinate, speed or matrix became NaN or infinite.
    NonFinite,
    /// |state component| exceeded the bound.
    Bound {
        /// Index into (q, u) concatenated: below n it is `q[index]`, else `u[index − n]`.
        index: usize,
        /// Its value.
        value: f64,
        /// The bound.
        bound: f64,
    },
    /// The adaptive step fell below `min_step_rel`·t.
    StepCollapse {
        /// The step asked for.
        step: f64,
    },
    /// Newton's method failed after ‖q‖ had grown more than tenfold, and was still growing
    /// (a Newton failure on a solution that is not growing stays an error).
    NewtonFailure {
        /// Iterations done.
        iterations: usize,
        /// max|δa| of the last iteration.
        increment: f64,
        /// ‖q‖ at the failure over ‖q‖ at the start (∞ from rest).
        growth: f64,
    },
}

impl fmt::Display for DivergenceReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DivergenceReason::NonFinite => f.write_str("state became non-finite"),
            DivergenceReason::Bound {
                index,
                value,
                bound,
            } => write!(f, "state component {index} = {value:e} exceeds {bound:e}"),
            DivergenceReason::StepCollapse { step } => {
                write!(f, "adaptive step collapsed to {step:e}")
            }
            DivergenceReason::NewtonFailure {
                iterations,
                increment,
                growth,
            } => write!(
                f,
                "Newton did not converge in {iterations} iterations (last increment \
                 {increment:e}) after ‖q‖ grew {growth:.3e}×"
            ),
        }
    }
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Reached `t_end`.
    Completed,
    /// The observer returned `ControlFlow::Break` at `t`.
    Stopped {
        /// Time of the sample that stopped it.
        t: f64,
    },
    /// The solution blew up.
    Diverged {
        /// Time at which divergence was detected.
        t: f64,
        /// Size of the last step tried or taken.
        step: f64,
        /// What was detected.
        reason: DivergenceReason,
        /// Slope of ln‖q‖₂ against t over the last steps (1/s), when it can be fitted
        /// (θ of a free hub left out).
        growth_rate: Option<f64>,
        /// For explicit methods whose step exceeded it: the stability step limit estimated
        /// from the linearization at the last state within 1e-3 of the bound.
        explicit_step_limit_exceeded: Option<f64>,
    },
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Outcome::Completed => f.write_str("completed"),
            Outcome::Stopped { t } => write!(f, "stopped by the observer at t = {t}"),
            Outcome::Diverged {
                t,
                step,
                reason,
                growth_rate,
                explicit_step_limit_exceeded,
            } => {
                write!(f, "diverged at t = {t}: {reason}")?;
                if let Some(rate) = growth_rate {
                    write!(f, "; growth rate {rate:.4e} 1/s")?;
                }
                if let Some(limit) = explicit_step_limit_exceeded {
                    write!(
                        f,
                        "; step {step:e} exceeds the explicit stability limit ≈ {limit:e}"
                    )?;
                }
                Ok(())
            }
        }
    }
}

/// Result of [`simulate`].
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// How it ended.
    pub outcome: Outcome,
    /// The integrator's work.
    pub stats: Stats,
    /// Time of the last accepted step.
    pub t_reached: f64,
    /// Number of observer calls.
    pub samples: usize,
}

/// The observer of [`simulate`]: `(t, q, u)`, `Break` to stop the run.
pub type Observer<'a> = dyn FnMut(f64, &[f64], &[f64]) -> ControlFlow<()> + 'a;

/// Called after every accepted, healthy step with the model (or the smooth piece between
/// two torque breakpoints) the step was taken on and the integrator (its state, last step
/// and dense output): see [`simulate_observing_steps`].
pub type StepHook<'a> = dyn FnMut(&dyn Model, &dyn Integrator) + 'a;

/// [`simulate`], with `on_step` called after every accepted step that did not diverge
/// (before the observer's samples of that step), whatever `run.output` says — for
/// quantities accumulated over every step, such as the balances of
/// [`crate::balance::Balance`].
///
/// # Errors
/// As [`simulate`].
pub fn simulate_observing_steps(
    model: &dyn Model,
    integrator: &mut dyn Integrator,
    run: &Run,
    observer: &mut Observer<'_>,
    on_step: &mut StepHook<'_>,
    progress: Option<&mut dyn FnMut(f64)>,
) -> Result<Report, IntegrateError> {
    drive(
        model,
        integrator,
        run,
        Schedule::Spec(run.output),
        observer,
        Some(on_step),
        progress,
    )
}

/// Integrate `model` with `integrator` as `run` says.
///
/// `observer(t, q, u)` is called at the start and then per [`OutputSpec`]; returning
/// `ControlFlow::Break(())` ends the run with [`Outcome::Stopped`]. `progress`, if given,
/// receives the fraction of [t0, t_end] done, at most about once per 1/1000 and finally 1.0
/// on completion.
///
/// Divergence (non-finite state, a component past the bound, a collapsed adaptive step, a
/// Newton failure once ‖q‖ has grown tenfold and is still growing) is an
/// [`Outcome::Diverged`], not an error; samples after the last healthy step are not emitted.
/// Breakpoints of an applied torque ([`AppliedTorque::breakpoints`](crate::AppliedTorque))
/// in (t0, t_end) are hit exactly: a step ends on each, and the method restarts there on
/// the next smooth piece ([`AppliedTorque::piece`](crate::AppliedTorque)); the statistics
/// add up over the pieces.
/// A free hub's angle θ = q\[0\] grows in healthy runs and is left out of the bound, the
/// growth measures and the initial scale.
///
/// # Errors
/// Invalid run parameters or start state, and integrator failures other than divergence
/// (Newton not converging on a solution that is not growing, a singular finite matrix).
pub fn simulate(
    model: &dyn Model,
    integrator: &mut dyn Integrator,
    run: &Run,
    observer: &mut Observer<'_>,
    progress: Option<&mut dyn FnMut(f64)>,
) -> Result<Report, IntegrateError> {
    drive(
        model,
        integrator,
        run,
        Schedule::Spec(run.output),
        observer,
        None,
        progress,
    )
}

/// [`simulate`] with the observer called at the chosen `times` only (ascending, within
/// [t0, t_end]; through the method's dense output), instead of `run.output`.
///
/// # Errors
/// As [`simulate`], and [`IntegrateError::InvalidSetting`] for a sample time that is not
/// finite, out of [t0, t_end] or out of order.
pub fn simulate_at(
    model: &dyn Model,
    integrator: &mut dyn Integrator,
    run: &Run,
    times: &[f64],
    observer: &mut Observer<'_>,
    progress: Option<&mut dyn FnMut(f64)>,
) -> Result<Report, IntegrateError> {
    drive(
        model,
        integrator,
        run,
        Schedule::Times(times),
        observer,
        None,
        progress,
    )
}

/// When the observer is called: as an [`OutputSpec`] says, or at chosen times.
#[derive(Clone, Copy)]
enum Schedule<'a> {
    Spec(OutputSpec),
    Times(&'a [f64]),
}

fn drive(
    model: &dyn Model,
    integrator: &mut dyn Integrator,
    run: &Run,
    schedule: Schedule<'_>,
    observer: &mut Observer<'_>,
    mut on_step: Option<&mut StepHook<'_>>,
    mut progress: Option<&mut dyn FnMut(f64)>,
) -> Result<Report, IntegrateError> {
    let info = model.info();
    let n = info.dof();
    let start = run.start.clone().unwrap_or_else(|| State::initial(info));
    check_dims(info, &start.q, &start.u)?;
    let (t0, t_end) = (start.t, run.t_end);
    if !(t0.is_finite() && t_end.is_finite() && t_end >= t0) {
        return Err(IntegrateError::InvalidSetting {
            name: "t_end",
            value: t_end,
            requirement: "finite and ≥ the start time",
        });
    }
    match schedule {
        Schedule::Spec(OutputSpec::Interval(dt)) => require_positive("output interval", dt)?,
        Schedule::Spec(OutputSpec::Steps) => {}
        Schedule::Times(times) => {
            let mut previous = t0;
            for &ts in times {
                if !(ts.is_finite() && ts >= previous && ts <= t_end) {
                    return Err(IntegrateError::InvalidSetting {
                        name: "sample time",
                        value: ts,
                        requirement: "finite, ascending and within [t0, t_end]",
                    });
                }
                previous = ts;
            }
        }
    }
    integrator.init(model, t0, &start.q, &start.u)?;

    let limits = run.divergence;
    let skip = usize::from(info.motion == Motion::Free);
    let scale = max_abs(&start.q[skip..]).max(max_abs(&start.u));
    let bound = (limits.growth * scale).max(limits.floor);
    let norm0 = norm(&start.q[skip..]);
    let mut reference = start.clone();
    let mut history: VecDeque<(f64, f64)> = VecDeque::with_capacity(limits.history + 1);
    record(&mut history, limits.history, t0, &start.q[skip..]);
    let mut samples = 0;
    let mut emit = |t: f64, q: &[f64], u: &[f64]| {
        samples += 1;
        observer(t, q, u)
    };

    // Chosen times: the next one not yet sampled; those at t0 are the start state.
    let mut next_time = 0;
    let start_samples = match schedule {
        Schedule::Spec(_) => 1,
        Schedule::Times(times) => times.iter().take_while(|&&ts| ts <= t0).count(),
    };
    for _ in 0..start_samples {
        next_time += 1;
        if emit(t0, &start.q, &start.u).is_break() {
            return Ok(report(
                Outcome::Stopped { t: t0 },
                &*integrator,
                &Stats::default(),
                samples,
            ));
        }
    }
    let (mut qs, mut us) = (vec![0.0; n], vec![0.0; n]);
    let mut next_sample = 1u64;
    let mut reported = 0.0;
    let span = t_end - t0;

    // Corners of the right-hand side in (t0, t_end): every step ends on them, and the
    // method restarts there on the next smooth piece (its history belongs to the last).
    let torque = model.capabilities().applied_torque;
    // The pieces are bounded by every breakpoint, also those at or beyond t_end and at or
    // before t0: a piece (−∞, ∞) would leave the law to guess which piece a run between two
    // breakpoints lies on (a bang-bang run ending before its switch got no torque at all).
    let mut breakpoints: Vec<f64> = torque
        .map(|a| a.breakpoints())
        .unwrap_or_default()
        .into_iter()
        .filter(|b| b.is_finite())
        .collect();
    breakpoints.sort_by(f64::total_cmp);
    breakpoints.dedup();
    let before = breakpoints.iter().rev().find(|&&b| b <= t0).copied();
    let mut corners = breakpoints
        .into_iter()
        .filter(|&b| b > t0)
        .collect::<Vec<_>>()
        .into_iter()
        .peekable();
    let mut piece_lo = before.unwrap_or(f64::NEG_INFINITY);
    let mut piece_hi = corners.peek().copied().unwrap_or(f64::INFINITY);
    let mut piece_model = torque.map(|a| a.piece(piece_lo, piece_hi));
    let mut done = Stats::default();
    if let Some(m) = piece_model.as_deref() {
        integrator.init(m, t0, &start.q, &start.u)?;
    }

    while integrator.t() < t_end {
        if integrator.t() >= piece_hi {
            // On a corner: restart on the next piece.
            corners.next();
            piece_lo = piece_hi;
            piece_hi = corners.peek().copied().unwrap_or(f64::INFINITY);
            add_stats(&mut done, &integrator.stats());
            let (t, q, u) = (
                integrator.t(),
                integrator.q().to_vec(),
                integrator.u().to_vec(),
            );
            piece_model = torque.map(|a| a.piece(piece_lo, piece_hi));
            integrator.init(piece_model.as_deref().unwrap_or(model), t, &q, &u)?;
        }
        let model: &dyn Model = piece_model.as_deref().unwrap_or(model);
        let t_stop = piece_hi.min(t_end);
        let reason = match integrator.step(model, t_stop) {
            Ok(()) => {
                let (q, u) = (integrator.q(), integrator.u());
                record(&mut history, limits.history, integrator.t(), &q[skip..]);
                check_state(q, u, skip, bound)
            }
            Err(IntegrateError::NonFinite { .. }) => Some(DivergenceReason::NonFinite),
            Err(IntegrateError::StepCollapse { step, .. }) => {
                Some(DivergenceReason::StepCollapse { step })
            }
            Err(e) => {
                let growth = norm(&integrator.q()[skip..]) / norm0;
                match newton_divergence(&e, growth, &history) {
                    Some(reason) => Some(reason),
                    None => return Err(e),
                }
            }
        };
        let t = integrator.t();
        if let Some(reason) = reason {
            let step = integrator.last_step();
            let explicit_step_limit_exceeded = integrator.stability_polynomial().and_then(|p| {
                let eig = linearized_eigenvalues(model, reference.t, &reference.q, &reference.u);
                explicit_step_limit(p, &eig.ok()?).filter(|&limit| step > limit)
            });
            let outcome = Outcome::Diverged {
                t,
                step,
                reason,
                growth_rate: fit_slope(&history),
                explicit_step_limit_exceeded,
            };
            return Ok(report(outcome, &*integrator, &done, samples));
        }
        if let Some(hook) = on_step.as_mut() {
            hook(model, &*integrator);
        }
        let (t, q, u) = (integrator.t(), integrator.q(), integrator.u());
        if max_abs(&q[skip..]).max(max_abs(u)) <= 1e-3 * bound {
            reference.t = t;
            reference.q.copy_from_slice(q);
            reference.u.copy_from_slice(u);
        }
        let stop = match schedule {
            Schedule::Spec(OutputSpec::Steps) => emit(t, q, u).is_break(),
            Schedule::Times(times) => {
                let mut stop = false;
                while let Some(&ts) = times.get(next_time) {
                    if ts > t {
                        break;
                    }
                    integrator.interpolate(ts, &mut qs, &mut us);
                    next_time += 1;
                    if emit(ts, &qs, &us).is_break() {
                        stop = true;
                        break;
                    }
                }
                stop
            }
            Schedule::Spec(OutputSpec::Interval(dt)) => {
                let mut stop = false;
                let slack = 1e-9 * dt;
                loop {
                    let ts = t0 + next_sample as f64 * dt;
                    if ts > t + slack || ts > t_end + slack {
                        break;
                    }
                    integrator.interpolate(ts.min(t), &mut qs, &mut us);
                    next_sample += 1;
                    if emit(ts, &qs, &us).is_break() {
                        stop = true;
                        break;
                    }
                }
                stop
            }
        };
        if stop {
            return Ok(report(Outcome::Stopped { t }, &*integrator, &done, samples));
        }
        if let Some(p) = progress.as_mut() {
            let fraction = if span > 0.0 { (t - t0) / span } else { 1.0 };
            if fraction - reported >= 1e-3 && fraction < 1.0 {
                reported = fraction;
                p(fraction);
            }
        }
    }
    if let Some(p) = progress.as_mut() {
        p(1.0);
    }
    Ok(report(Outcome::Completed, &*integrator, &done, samples))
}

fn report(outcome: Outcome, integrator: &dyn Integrator, done: &Stats, samples: usize) -> Report {
    let mut stats = *done;
    add_stats(&mut stats, &integrator.stats());
    Report {
        outcome,
        stats,
        t_reached: integrator.t(),
        samples,
    }
}

/// The first non-finite or out-of-bound component of (q, u); the first `skip` are only
/// checked for finiteness.
fn check_state(q: &[f64], u: &[f64], skip: usize, bound: f64) -> Option<DivergenceReason> {
    q.iter().chain(u).enumerate().find_map(|(index, &value)| {
        if !value.is_finite() {
            Some(DivergenceReason::NonFinite)
        } else if index >= skip && value.abs() > bound {
            Some(DivergenceReason::Bound {
                index,
                value,
                bound,
            })
        } else {
            None
        }
    })
}

/// A Newton failure once ‖q‖ has grown tenfold (`growth`) and is still growing is taken
/// for divergence of the equations, not for a step too large for a healthy solution.
fn newton_divergence(
    e: &IntegrateError,
    growth: f64,
    history: &VecDeque<(f64, f64)>,
) -> Option<DivergenceReason> {
    let IntegrateError::NewtonNotConverged {
        iterations,
        increment,
        ..
    } = *e
    else {
        return None;
    };
    (growth > 10.0 && fit_slope(history).is_some_and(|rate| rate > 0.0)).then_some(
        DivergenceReason::NewtonFailure {
            iterations,
            increment,
            growth,
        },
    )
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Keep (t, ln‖q‖₂) of the last `capacity` steps for the growth-rate fit.
fn record(history: &mut VecDeque<(f64, f64)>, capacity: usize, t: f64, q: &[f64]) {
    let norm = norm(q);
    if norm.is_finite() && norm > 0.0 && capacity > 0 {
        if history.len() == capacity {
            history.pop_front();
        }
        history.push_back((t, norm.ln()));
    }
}

/// Least-squares slope of y against t.
fn fit_slope(points: &VecDeque<(f64, f64)>) -> Option<f64> {
    if points.len() < 2 {
        return None;
    }
    let k = points.len() as f64;
    let (mt, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), (t, y)| (a + t / k, b + y / k));
    let (sty, stt) = points.iter().fold((0.0, 0.0), |(a, b), (t, y)| {
        (a + (t - mt) * (y - my), b + (t - mt) * (t - mt))
    });
    (stt > 0.0).then(|| sty / stt)
}

/// `acc += s`, counter by counter (work done on earlier smooth pieces).
fn add_stats(acc: &mut Stats, s: &Stats) {
    acc.steps += s.steps;
    acc.rhs_evals += s.rhs_evals;
    acc.jac_evals += s.jac_evals;
    acc.rejected += s.rejected;
    acc.newton_iters += s.newton_iters;
    acc.mass_evals += s.mass_evals;
    acc.factorizations += s.factorizations;
}
