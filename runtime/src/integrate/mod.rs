//! Time integration of M(t, q) u̇ = f(t, q, u), q̇ = u.
//!
//! Ten methods sit behind one object-safe [`Integrator`] trait, chosen by name at run time
//! with [`by_name`]:
//!
//! | name | method | step | dense output |
//! |---|---|---|---|
//! | `wilson-theta` | [`WilsonTheta`]: Wilson-θ (θ = 1.4), Newton on the acceleration | fixed | cubic Hermite |
//! | `newmark` | [`GeneralizedAlpha`]: Newmark average acceleration (β = ¼, γ = ½) | fixed | cubic Hermite |
//! | `hht` | [`GeneralizedAlpha`]: HHT-α (α = `hht_alpha`, default 0.05) | fixed | cubic Hermite |
//! | `generalized-alpha` | [`GeneralizedAlpha`]: Chung–Hulbert (ρ∞ = `rho_inf`, default 0.9) | fixed | cubic Hermite |
//! | `rk4` | [`ExplicitRk`] with [`rk::RK4`] | fixed | cubic Hermite |
//! | `dopri5` | [`ExplicitRk`] with [`rk::DOPRI5`], [`StepController`] | adaptive | 4th-order continuous extension |
//! | `dop853` | [`ExplicitRk`] with [`rk::DOP853`], [`StepController`] | adaptive | 7th-order continuous extension |
//! | `radau5` | [`Radau5`]: Radau IIA order 5, L-stable, [`StepController`] (predictive) | adaptive | quintic Hermite in q |
//! | `radau9` | [`Radau9`]: Radau IIA order 9 (5 stages), L-stable, [`StepController`] (predictive) | adaptive | degree-8 Hermite in q over the last two steps |
//! | `exact-linear` | [`ExactLinear`]: `radau5` through a spin-up ramp, then the exact modal solution of the constant linear system | adaptive, then exact | exact after the ramp |
//!
//! The four structural methods share one Newton machinery on the acceleration
//! ([`structural`]); every adaptive method uses the one [`StepController`]. On models with
//! `info.linear && info.mass_constant` the implicit methods take one exact Newton iteration.
//!
//! [`simulate`] drives any of them to `t_end`, hands the observer either every step or
//! samples at exact multiples of an output interval (through the method's dense output), and
//! turns a blow-up into [`Outcome::Diverged`], with a growth rate and, for explicit methods,
//! the stability step limit estimated from the linearization ([`stability`]).
//!
//! # Example
//! ```
//! use std::ops::ControlFlow;
//! use kanegen_runtime::integrate::{by_name, simulate, Outcome, OutputSpec, Run, Settings};
//! use kanegen_runtime::problems::HarmonicOscillator;
//!
//! let model = HarmonicOscillator::new(1.0);
//! let settings = Settings { rtol: 1e-9, atol: 1e-12, ..Settings::default() };
//! let mut integrator = by_name("dopri5", &settings)?;
//! let mut last = 0.0;
//! let report = simulate(
//!     &model,
//!     integrator.as_mut(),
//!     &Run::new(10.0, OutputSpec::Interval(0.5)),
//!     &mut |_t, q, _u| {
//!         last = q[0];
//!         ControlFlow::Continue(())
//!     },
//!     None,
//! )?;
//! assert_eq!(report.outcome, Outcome::Completed);
//! assert_eq!(report.samples, 21);
//! assert!((last - (10f64.cos() + 0.5 * 10f64.sin())).abs() < 1e-7);
//! # Ok::<(), kanegen_runtime::integrate::IntegrateError>(())
//! ```

pub mod controller;
mod driver;
pub mod exact;
pub mod newmark;
pub mod radau;
#[cfg(test)]
mod radau13;
pub mod radau9;
mod radau_iia;
mod radau_linalg;
pub mod rk;
pub mod stability;
pub mod structural;
pub mod wilson;

use std::fmt;

pub use controller::{ControllerSettings, StepController, StepDecision};
pub use driver::{
    DivergenceLimits, DivergenceReason, Observer, Outcome, OutputSpec, Report, Run, State,
    StepHook, simulate, simulate_at, simulate_observing_steps,
};
pub use exact::ExactLinear;
pub use newmark::{AlphaParameters, GeneralizedAlpha};
pub use radau::Radau5;
pub use radau9::Radau9;
pub use rk::{ExplicitRk, Tableau};
pub use wilson::WilsonTheta;

use crate::lanes::{LANES, Lanes};
use crate::linalg::{LinalgError, MassSolver};
use crate::{Method, Model, ModelInfo, SimulationDefaults};
use kanegen_core::schema;

/// Work counters of an integrator since its last [`Integrator::init`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub steps: usize,
    /// Evaluations of the forcing f (one per right-hand side or Newton residual).
    pub rhs_evals: usize,
    /// Jacobian evaluations (one = ∂f/∂q, ∂f/∂u and, unless M is constant, ∂(Mv)/∂q).
    pub jac_evals: usize,
    /// Rejected steps (adaptive methods).
    pub rejected: usize,
    /// Newton iterations, summed over all steps (implicit methods).
    pub newton_iters: usize,
    /// Evaluations of the mass matrix.
    pub mass_evals: usize,
    /// Matrix factorizations (mass matrix and Newton matrix; reuses not counted).
    pub factorizations: usize,
}

/// Everything [`by_name`] may need; each method reads only its own fields.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Fixed step, s (`wilson-theta`, `newmark`, `hht`, `generalized-alpha`, `rk4`).
    pub step: f64,
    /// Relative tolerance (adaptive methods; `radau5` and `radau9` in fixed-step mode use it
    /// for Newton).
    pub rtol: f64,
    /// Absolute tolerance (adaptive methods).
    pub atol: f64,
    /// Wilson's θ (≥ 1.37 for unconditional stability on linear problems).
    pub theta: f64,
    /// Spectral radius ρ∞ ∈ [0, 1] of `generalized-alpha` as ωh → ∞.
    pub rho_inf: f64,
    /// α ∈ [0, ⅓] of `hht` (ρ∞ = (1 − α)/(1 + α)).
    pub hht_alpha: f64,
    /// Newton stops when max|δa| ≤ `newton_rtol`·max|a| + `newton_atol` (a: acceleration).
    pub newton_rtol: f64,
    /// Absolute part of the Newton test, in units of generalized acceleration.
    pub newton_atol: f64,
    /// Newton iterations allowed per step before [`IntegrateError::NewtonNotConverged`].
    pub newton_max_iter: usize,
    /// Step-size controller (adaptive methods).
    pub controller: ControllerSettings,
    /// First step of an adaptive method; `None`: Hairer's starting-step heuristic.
    pub initial_step: Option<f64>,
    /// Largest step of an adaptive method; `None`: unbounded (the end time still clamps it).
    pub max_step: Option<f64>,
    /// An adaptive step below `min_step_rel`·max(|t|, |t_stop|) is a collapse (divergence).
    pub min_step_rel: f64,
}

/// The step and tolerances are those of a model file that leaves them out
/// (`[simulation] step`, `rtol`, `atol` in [`kanegen_core::schema`]): one set of defaults,
/// whether a run starts from a model or from `Settings::default()`.
impl Default for Settings {
    fn default() -> Self {
        Settings {
            step: const { schema::default_number("simulation.step") },
            rtol: const { schema::default_number("simulation.rtol") },
            atol: const { schema::default_number("simulation.atol") },
            theta: 1.4,
            rho_inf: 0.9,
            hht_alpha: 0.05,
            newton_rtol: 1e-10,
            newton_atol: 1e-12,
            newton_max_iter: 20,
            controller: ControllerSettings::default(),
            initial_step: None,
            max_step: None,
            min_step_rel: 1e-14,
        }
    }
}

impl Settings {
    /// Defaults with `step`, `rtol` and `atol` taken from a model's `[simulation]` table.
    pub fn from_defaults(sim: &SimulationDefaults) -> Self {
        Settings {
            step: sim.step,
            rtol: sim.rtol,
            atol: sim.atol,
            ..Settings::default()
        }
    }
}

/// Why integration could not go on.
#[derive(Clone, Debug, PartialEq)]
pub enum IntegrateError {
    /// [`by_name`] got a name outside [`Method::NAMES`].
    UnknownIntegrator {
        /// The name asked for.
        name: String,
    },
    /// A setting is out of range.
    InvalidSetting {
        /// Field of [`Settings`] (or run parameter).
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// A state vector has the wrong length.
    DimensionMismatch {
        /// Which vector.
        what: &'static str,
        /// The model's number of degrees of freedom.
        expected: usize,
        /// The length passed.
        found: usize,
    },
    /// A finite matrix could not be factored or solved.
    Linalg {
        /// Time of the failing evaluation.
        t: f64,
        /// Which matrix (`mass matrix`, `Newton matrix`, …).
        matrix: &'static str,
        /// The failure.
        error: LinalgError,
    },
    /// Newton's method did not meet its tolerance within `newton_max_iter` iterations.
    NewtonNotConverged {
        /// Time at which the implicit equation was solved.
        t: f64,
        /// Iterations done.
        iterations: usize,
        /// max|δa| of the last iteration.
        increment: f64,
        /// The tolerance it had to meet.
        tolerance: f64,
    },
    /// The adaptive step fell below `min_step_rel`·t ([`simulate`] reports it as divergence).
    StepCollapse {
        /// Time reached.
        t: f64,
        /// The step the controller asked for.
        step: f64,
    },
    /// The state or a matrix became NaN or infinite ([`simulate`] reports it as divergence).
    NonFinite {
        /// Time of the evaluation.
        t: f64,
    },
    /// [`Integrator::step`] before [`Integrator::init`].
    NotInitialized,
}

impl fmt::Display for IntegrateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IntegrateError::UnknownIntegrator { name } => write!(
                f,
                "unknown integrator `{name}`; valid names: {}",
                Method::NAMES.join(", ")
            ),
            IntegrateError::InvalidSetting {
                name,
                value,
                requirement,
            } => write!(f, "invalid setting {name} = {value}: must be {requirement}"),
            IntegrateError::DimensionMismatch {
                what,
                expected,
                found,
            } => write!(f, "{what} has length {found}, the model has {expected} dof"),
            IntegrateError::Linalg { t, matrix, error } => {
                write!(f, "at t = {t}: {matrix}: {error}")
            }
            IntegrateError::NewtonNotConverged {
                t,
                iterations,
                increment,
                tolerance,
            } => write!(
                f,
                "at t = {t}: Newton did not converge in {iterations} iterations \
                 (last increment {increment:e}, tolerance {tolerance:e}); reduce the step"
            ),
            IntegrateError::StepCollapse { t, step } => {
                write!(f, "at t = {t}: step size collapsed to {step:e}")
            }
            IntegrateError::NonFinite { t } => write!(f, "at t = {t}: state is not finite"),
            IntegrateError::NotInitialized => f.write_str("integrator used before init"),
        }
    }
}

impl std::error::Error for IntegrateError {}

/// A one-step method for M(t, q) u̇ = f(t, q, u), q̇ = u, used through `&mut dyn Integrator`.
///
/// Protocol: [`init`](Integrator::init) once, then [`step`](Integrator::step) until
/// [`t`](Integrator::t) reaches the end; after each step, [`interpolate`](Integrator::interpolate)
/// gives the solution anywhere in the step just taken. Pass the same model every time.
pub trait Integrator: Send {
    /// The name [`by_name`] knows it by.
    fn name(&self) -> &'static str;
    /// Start at (t0, q0, u0), resetting the statistics.
    ///
    /// # Errors
    /// Wrong lengths, or the initial acceleration cannot be computed.
    fn init(
        &mut self,
        model: &dyn Model,
        t0: f64,
        q0: &[f64],
        u0: &[f64],
    ) -> Result<(), IntegrateError>;
    /// Take one accepted step, never past `t_stop` (the last step is shortened to land on it).
    ///
    /// # Errors
    /// [`IntegrateError::NonFinite`] and [`IntegrateError::StepCollapse`] signal divergence;
    /// the others are failures (Newton, singular matrices).
    fn step(&mut self, model: &dyn Model, t_stop: f64) -> Result<(), IntegrateError>;
    /// Current time.
    fn t(&self) -> f64;
    /// Current generalized coordinates.
    fn q(&self) -> &[f64];
    /// Current generalized speeds.
    fn u(&self) -> &[f64];
    /// Size of the last accepted step (0 before the first).
    fn last_step(&self) -> f64;
    /// The solution at `t` within the last step (dense output; `t` is not range-checked).
    fn interpolate(&self, t: f64, q: &mut [f64], u: &mut [f64]);
    /// Work done since `init`.
    fn stats(&self) -> Stats;
    /// Coefficients c_k of the stability polynomial R(z) = Σ c_k z^k (explicit methods);
    /// `None` for implicit methods.
    fn stability_polynomial(&self) -> Option<&[f64]>;
}

/// The integrator called `name` (one of [`Method::NAMES`]), configured from `settings`.
///
/// # Errors
/// [`IntegrateError::UnknownIntegrator`] (its message lists the valid names), or
/// [`IntegrateError::InvalidSetting`] for a setting the method uses.
///
/// # Example
/// ```
/// use kanegen_runtime::integrate::{by_name, Settings};
/// let rk4 = by_name("rk4", &Settings { step: 1e-3, ..Settings::default() })?;
/// assert_eq!(rk4.name(), "rk4");
/// let err = by_name("euler", &Settings::default()).err().unwrap();
/// assert!(err.to_string().contains("wilson-theta, newmark, hht, generalized-alpha, rk4"));
/// # Ok::<(), kanegen_runtime::integrate::IntegrateError>(())
/// ```
pub fn by_name(name: &str, settings: &Settings) -> Result<Box<dyn Integrator>, IntegrateError> {
    let method = name
        .parse::<Method>()
        .map_err(|_| IntegrateError::UnknownIntegrator {
            name: name.to_owned(),
        })?;
    by_method(method, settings)
}

/// The integrator of `method`, configured from `settings`.
///
/// # Errors
/// [`IntegrateError::InvalidSetting`] for a setting the method uses.
///
/// # Example
/// ```
/// use kanegen_runtime::integrate::{by_method, Settings};
/// use kanegen_runtime::Method;
/// let radau = by_method(Method::Radau5, &Settings::default())?;
/// assert_eq!(radau.name(), Method::Radau5.as_str());
/// # Ok::<(), kanegen_runtime::integrate::IntegrateError>(())
/// ```
pub fn by_method(
    method: Method,
    settings: &Settings,
) -> Result<Box<dyn Integrator>, IntegrateError> {
    match method {
        Method::WilsonTheta => Ok(Box::new(WilsonTheta::new(settings)?)),
        Method::Newmark => Ok(Box::new(GeneralizedAlpha::new(
            "newmark",
            AlphaParameters::newmark(),
            settings,
        )?)),
        Method::Hht => Ok(Box::new(GeneralizedAlpha::new(
            "hht",
            AlphaParameters::hht(settings.hht_alpha)?,
            settings,
        )?)),
        Method::GeneralizedAlpha => Ok(Box::new(GeneralizedAlpha::new(
            "generalized-alpha",
            AlphaParameters::generalized_alpha(settings.rho_inf)?,
            settings,
        )?)),
        Method::Rk4 => Ok(Box::new(ExplicitRk::fixed(&rk::RK4, settings.step)?)),
        Method::Dopri5 => Ok(Box::new(ExplicitRk::adaptive(&rk::DOPRI5, settings)?)),
        Method::Dop853 => Ok(Box::new(ExplicitRk::adaptive(&rk::DOP853, settings)?)),
        Method::Radau5 => Ok(Box::new(Radau5::adaptive(settings)?)),
        Method::Radau9 => Ok(Box::new(Radau9::adaptive(settings)?)),
        Method::ExactLinear => Ok(Box::new(ExactLinear::new(settings)?)),
    }
}

/// An [`IntegrateError::InvalidSetting`].
pub(crate) fn invalid<T>(
    name: &'static str,
    value: f64,
    requirement: &'static str,
) -> Result<T, IntegrateError> {
    Err(IntegrateError::InvalidSetting {
        name,
        value,
        requirement,
    })
}

/// `value` must be finite and > 0.
pub(crate) fn require_positive(name: &'static str, value: f64) -> Result<(), IntegrateError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        invalid(name, value, "finite and > 0")
    }
}

/// Check the lengths of an initial state.
pub(crate) fn check_dims(info: &ModelInfo, q: &[f64], u: &[f64]) -> Result<(), IntegrateError> {
    let n = info.dof();
    for (what, v) in [("q", q), ("u", u)] {
        if v.len() != n {
            return Err(IntegrateError::DimensionMismatch {
                what,
                expected: n,
                found: v.len(),
            });
        }
    }
    Ok(())
}

/// Time and state of a one-step method: y = (q, u) now and at the start of the last step,
/// and the clock that keeps fixed steps on t0 + k·h (no drift from summing h).
#[derive(Default)]
pub(crate) struct Track {
    pub(crate) n: usize,
    t0: f64,
    steps: u64,
    pub(crate) t: f64,
    pub(crate) t_prev: f64,
    /// Size of the last accepted step; 0 before the first.
    pub(crate) h_last: f64,
    pub(crate) y: Vec<f64>,
    pub(crate) y_prev: Vec<f64>,
}

impl Track {
    /// Start at (t0, q0, u0).
    pub(crate) fn start(t0: f64, q0: &[f64], u0: &[f64]) -> Self {
        let y = [q0, u0].concat();
        Track {
            n: q0.len(),
            t0,
            steps: 0,
            t: t0,
            t_prev: t0,
            h_last: 0.0,
            y_prev: y.clone(),
            y,
        }
    }

    pub(crate) fn q(&self) -> &[f64] {
        &self.y[..self.n]
    }

    pub(crate) fn u(&self) -> &[f64] {
        &self.y[self.n..]
    }

    /// The next fixed step of nominal size h towards `t_stop`: (step, new time). Within
    /// h (1 + 1e-9) of `t_stop` the step is what remains and lands on `t_stop` exactly.
    ///
    /// # Errors
    /// [`IntegrateError::InvalidSetting`] unless `t_stop` is beyond the current time.
    pub(crate) fn fixed_step(&self, h: f64, t_stop: f64) -> Result<(f64, f64), IntegrateError> {
        self.check_stop(t_stop)?;
        Ok(if t_stop - self.t <= h * (1.0 + 1e-9) {
            (t_stop - self.t, t_stop)
        } else {
            (h, self.t0 + (self.steps + 1) as f64 * h)
        })
    }

    /// The next adaptive step of proposed size h towards `t_stop`: (step, new time). The
    /// step is clamped to `max_step`; one within `stretch`·h of `t_stop` is stretched to
    /// land on it (no sliver left, as `dopri5` and `radau5` do).
    ///
    /// # Errors
    /// [`IntegrateError::StepCollapse`] below `min_step_rel`·max(|t|, |t_stop|), or
    /// [`IntegrateError::InvalidSetting`] unless `t_stop` is beyond the current time.
    pub(crate) fn adaptive_step(
        &self,
        h: f64,
        (max_step, min_step_rel): (f64, f64),
        stretch: f64,
        t_stop: f64,
    ) -> Result<(f64, f64), IntegrateError> {
        self.check_stop(t_stop)?;
        let t = self.t;
        if h < min_step_rel * t.abs().max(t_stop.abs()) {
            return Err(IntegrateError::StepCollapse { t, step: h });
        }
        let h = h.min(max_step);
        Ok(if t + stretch * h >= t_stop {
            (t_stop - t, t_stop)
        } else {
            (h, t + h)
        })
    }

    /// `t_stop` must be beyond the current time.
    pub(crate) fn check_stop(&self, t_stop: f64) -> Result<(), IntegrateError> {
        if t_stop > self.t {
            Ok(())
        } else {
            invalid("t_stop", t_stop, "greater than the current time")
        }
    }

    /// Make `y_new` current after an accepted step of size h ending at `t_new`; `y_new`
    /// gets the buffer of the state before last.
    pub(crate) fn accept(&mut self, h: f64, t_new: f64, y_new: &mut Vec<f64>) {
        std::mem::swap(&mut self.y_prev, &mut self.y);
        std::mem::swap(&mut self.y, y_new);
        self.t_prev = self.t;
        self.t = t_new;
        self.h_last = h;
        self.steps += 1;
    }
}

/// Map a failed solve: a non-finite matrix means divergence, anything else is an error.
pub(crate) fn linalg_error(t: f64, matrix: &'static str, error: LinalgError) -> IntegrateError {
    match error {
        LinalgError::NonFinite => IntegrateError::NonFinite { t },
        error => IntegrateError::Linalg { t, matrix, error },
    }
}

/// The first-order right-hand side y' = F(t, y) with y = (q, u), F = (u, M⁻¹ f).
///
/// A constant mass matrix is factored once and inverted once (n solves): every later
/// evaluation multiplies by M⁻¹ instead of back-substituting, which costs the same flops
/// but a fraction of the time at the sizes of the scenes (n ≤ 30); a diagonal M⁻¹ is kept
/// as its diagonal (n products).
pub(crate) struct FirstOrder {
    n: usize,
    /// The model's hub law, its constants computed once.
    law: crate::HubLaw,
    mass: MassSolver,
    constant: bool,
    /// M⁻¹ of a constant mass matrix, once known: its diagonal, or all of it
    /// (column-major).
    inverse: Option<Inverse>,
    tmp: Vec<f64>,
    forcing_evals: usize,
    /// [`FirstOrder::eval_lanes`]: whether the model has lane programs (until it says
    /// not), the packed states, f and M, and the M solves done there.
    lanes: bool,
    lane_q: Vec<Lanes>,
    lane_u: Vec<Lanes>,
    lane_f: Vec<Lanes>,
    lane_m: Vec<Lanes>,
    lane_solves: usize,
}

enum Inverse {
    Diagonal(Vec<f64>),
    Dense(Vec<f64>),
}

impl FirstOrder {
    pub(crate) fn new(info: &ModelInfo) -> Self {
        FirstOrder {
            n: info.dof(),
            law: info.motion.law(),
            mass: MassSolver::new(info),
            constant: info.mass_constant,
            inverse: None,
            tmp: vec![0.0; info.dof()],
            forcing_evals: 0,
            lanes: !info.mass_constant && info.mass_symmetric,
            lane_q: vec![Lanes::ZERO; info.dof()],
            lane_u: vec![Lanes::ZERO; info.dof()],
            lane_f: vec![Lanes::ZERO; info.dof()],
            lane_m: vec![Lanes::ZERO; info.dof() * info.dof()],
            lane_solves: 0,
        }
    }

    /// [`FirstOrder::eval`] at [`LANES`] states at once (state l at time `t[l]`): f and M
    /// from the model's lane programs and one Cholesky pass for all lanes, where the model
    /// has them (a state-dependent symmetric M, the prescribed full-order scenes); else,
    /// and in any lane the mass solver would treat otherwise (M not finite, diagonal or
    /// not positive definite), `eval` state by state. The results and the counts are bit
    /// for bit and one for one those of `eval` at each state.
    pub(crate) fn eval_lanes(
        &mut self,
        model: &dyn Model,
        t: [f64; LANES],
        y: [&[f64]; LANES],
        dy: [&mut [f64]; LANES],
    ) -> Result<(), IntegrateError> {
        let n = self.n;
        let stages = if self.lanes {
            model.capabilities().stage_lanes
        } else {
            None
        };
        self.lanes = stages.is_some();
        if let Some(stages) = stages {
            for k in 0..n {
                self.lane_q[k] = Lanes::gather(y, k);
                self.lane_u[k] = Lanes::gather(y, n + k);
            }
            let hub = t.map(|t| self.law.at(t));
            stages.forcing(&hub, &self.lane_q, &self.lane_u, &mut self.lane_f);
            stages.mass(&hub, &self.lane_q, &mut self.lane_m);
        }
        if !self.lanes {
            for ((t, y), dy) in t.into_iter().zip(y).zip(dy) {
                self.eval(model, t, y, dy)?;
            }
            return Ok(());
        }
        // What `MassSolver` does otherwise: an error for a non-finite M, the diagonal
        // shortcut for a diagonal one (other rounding than Cholesky's).
        // (x · 0 is 0 for a finite x, NaN otherwise: one pass for all lanes.)
        let probe = self
            .lane_m
            .iter()
            .fold(Lanes::ZERO, |acc, &x| acc + x * 0.0);
        let plain: [bool; LANES] = std::array::from_fn(|l| {
            let m = &self.lane_m;
            probe.0[l] == 0.0 && !crate::linalg::is_diagonal(n, |k| m[k].0[l])
        });
        let solved = crate::lanes::cholesky_solve_n(&mut self.lane_m, n, &mut self.lane_f);
        for (l, ((t, y), dy)) in t.into_iter().zip(y).zip(dy).enumerate() {
            if plain[l] && solved[l] {
                let (dq, du) = dy.split_at_mut(n);
                dq.copy_from_slice(&y[n..2 * n]);
                du.iter_mut()
                    .zip(&self.lane_f)
                    .for_each(|(d, f)| *d = f.0[l]);
                self.forcing_evals += 1;
                self.lane_solves += 1;
            } else {
                self.eval(model, t, y, dy)?;
            }
        }
        Ok(())
    }

    pub(crate) fn eval(
        &mut self,
        model: &dyn Model,
        t: f64,
        y: &[f64],
        dy: &mut [f64],
    ) -> Result<(), IntegrateError> {
        let n = self.n;
        let (q, u) = y.split_at(n);
        let (dq, du) = dy.split_at_mut(n);
        dq.copy_from_slice(u);
        model.forcing(self.law.at(t), q, u, du);
        self.forcing_evals += 1;
        if self.constant && self.inverse.is_none() {
            let mut inv = vec![0.0; n * n];
            for (c, col) in inv.chunks_mut(n).enumerate() {
                col[c] = 1.0;
                self.mass
                    .solve(model, t, q, col)
                    .map_err(|e| linalg_error(t, "mass matrix", e))?;
            }
            let diagonal = (0..n).all(|c| (0..n).all(|r| r == c || inv[r + c * n] == 0.0));
            self.inverse = Some(if diagonal {
                Inverse::Diagonal((0..n).map(|i| inv[i * (n + 1)]).collect())
            } else {
                Inverse::Dense(inv)
            });
        }
        match &self.inverse {
            Some(inverse) => {
                match inverse {
                    Inverse::Diagonal(d) => du.iter_mut().zip(d).for_each(|(x, d)| *x *= d),
                    Inverse::Dense(inv) => {
                        self.tmp.copy_from_slice(du);
                        du.fill(0.0);
                        for (c, fc) in self.tmp.iter().enumerate() {
                            for (d, m) in du.iter_mut().zip(&inv[c * n..(c + 1) * n]) {
                                *d += m * fc;
                            }
                        }
                    }
                }
                if du.iter().any(|x| !x.is_finite()) {
                    return Err(IntegrateError::NonFinite { t });
                }
                Ok(())
            }
            None => self
                .mass
                .solve(model, t, q, du)
                .map_err(|e| linalg_error(t, "mass matrix", e)),
        }
    }

    /// Add this evaluator's counters to `stats`.
    pub(crate) fn add_to(&self, stats: &mut Stats) {
        stats.rhs_evals += self.forcing_evals;
        stats.mass_evals += self.mass.evaluations() + self.lane_solves;
        stats.factorizations += self.mass.factorizations() + self.lane_solves;
    }
}

/// Cubic Hermite interpolation at `t` in the step of size `h` from (t_prev, y0, f0) to
/// (t_prev + h, y1, f1), f the derivative of y, written to `q` (first half of y) and `u`
/// (second half). Every method's dense output: for a second-order system it interpolates q
/// from q, u and u from u, u̇ at the step ends. Returns θ = (t − t_prev)/h, or `None`
/// (copying y1) before any step (h = 0).
pub(crate) fn hermite(
    t: f64,
    t_prev: f64,
    h: f64,
    [y0, y1]: [&[f64]; 2],
    [f0, f1]: [&[f64]; 2],
    q: &mut [f64],
    u: &mut [f64],
) -> Option<f64> {
    let out = q.iter_mut().chain(u.iter_mut());
    if h == 0.0 {
        out.zip(y1).for_each(|(o, y)| *o = *y);
        return None;
    }
    let theta = (t - t_prev) / h;
    for (i, o) in out.enumerate() {
        let dy = y1[i] - y0[i];
        *o = (1.0 - theta) * y0[i]
            + theta * y1[i]
            + theta
                * (theta - 1.0)
                * ((1.0 - 2.0 * theta) * dy + (theta - 1.0) * h * f0[i] + theta * h * f1[i]);
    }
    Some(theta)
}

/// max_i |v_i|.
pub(crate) fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m: f64, x| m.max(x.abs()))
}
