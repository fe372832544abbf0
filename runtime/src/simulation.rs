//! The library entry points: run a model to a time and read its outputs
//! ([`Simulation`]), or its natural frequencies at a spin rate ([`frequencies`]).
//!
//! What `kanegen simulate` and `kanegen frequencies` do, without the command line. Any
//! [`Model`] can be run — a generated one, a hand-written one, or a wrapper that adds
//! something to another model's equations (a hub torque, say): the API takes
//! `&dyn Model` and nothing else.
//!
//! # Example: a free hub, sampled every 0.1 s
//! ```
//! use kanegen_runtime::simulation::{Sampling, Simulation};
//! use kanegen_runtime::problems::SpinningSpring;
//! use kanegen_runtime::Method;
//!
//! // A hub with a mass on a radial spring: energy and angular momentum are conserved.
//! let model = SpinningSpring::new();
//! let run = Simulation::new(&model)
//!     .method(Method::Dop853)
//!     .tolerances(1e-10, 1e-12)
//!     .t_end(5.0)
//!     .sampling(Sampling::Every(0.1))
//!     .run()?;
//! assert!(run.completed());
//! assert_eq!(run.samples.len(), 51);
//! let first = &run.samples[0];
//! let last = run.samples.last().unwrap();
//! assert_eq!((first.t, last.t), (0.0, 5.0));
//! // (J + m r²) ω at t = 0: J = 1, m = 1, r = 1.1, ω = 2.
//! assert!((first.momentum - (1.0 + 1.1 * 1.1) * 2.0).abs() < 1e-12);
//! assert!((last.momentum - first.momentum).abs() < 1e-8);
//! assert!(run.energy_drift().1 < 1e-8);
//! # Ok::<(), kanegen_runtime::integrate::IntegrateError>(())
//! ```
//!
//! # Example: a per-step callback that stops the run
//! ```
//! use std::ops::ControlFlow;
//! use kanegen_runtime::integrate::Outcome;
//! use kanegen_runtime::simulation::Simulation;
//! use kanegen_runtime::problems::SpinningSpring;
//!
//! let model = SpinningSpring::new();
//! let mut steps = 0;
//! // Default sampling: the start and every accepted step. Stop at the first step past 1 s.
//! let report = Simulation::new(&model).run_with(&mut |s| {
//!     steps += 1;
//!     if s.t > 1.0 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
//! })?;
//! assert!(matches!(report.outcome, Outcome::Stopped { t } if t > 1.0));
//! assert_eq!(report.samples, steps);
//! # Ok::<(), kanegen_runtime::integrate::IntegrateError>(())
//! ```
//!
//! # Example: divergence is a result
//! ```
//! use kanegen_runtime::simulation::Simulation;
//! use kanegen_runtime::problems::HarmonicOscillator;
//! use kanegen_runtime::Method;
//!
//! // ω h = 100 · 0.05 = 5 is far beyond RK4's stability limit (ω h ≈ 2.79).
//! let model = HarmonicOscillator::new(100.0);
//! let run = Simulation::new(&model).method(Method::Rk4).step(0.05).t_end(10.0).run()?;
//! assert!(run.diverged());
//! println!("{}", run.report.outcome); // when, why, growth rate, the stability limit
//! # Ok::<(), kanegen_runtime::integrate::IntegrateError>(())
//! ```

use std::ops::ControlFlow;

use crate::analysis::AnalysisError;
use crate::analysis::frequencies::{self as eigen, Spectrum};
use crate::integrate::{
    self, DivergenceLimits, IntegrateError, Outcome, OutputSpec, Report, Run, Settings, State,
};
use crate::{Method, Model, Outputs};

/// When a [`Simulation`] samples the trajectory.
#[derive(Clone, Debug, PartialEq)]
pub enum Sampling {
    /// At the start and after every accepted step.
    EveryStep,
    /// At exactly t0 + k·dt, k = 0, 1, … while ≤ t_end (dense output of the method).
    Every(f64),
    /// At these times only: ascending, within [t0, t_end] (dense output of the method).
    At(Vec<f64>),
}

/// One sample of a running simulation, as a callback sees it (borrowed state).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct SampleRef<'a> {
    /// Time, s.
    pub t: f64,
    /// Hub rate ω, rad/s.
    pub omega: f64,
    /// Hub angle θ, rad.
    pub theta: f64,
    /// Transverse tip deflection u3(a, b/2), m.
    pub tip: f64,
    /// Energy T + U, J.
    pub energy: f64,
    /// Angular momentum about the spin axis, kg m²/s.
    pub momentum: f64,
    /// Generalized coordinates (free hub: θ first).
    pub q: &'a [f64],
    /// Generalized speeds (free hub: ω first).
    pub u: &'a [f64],
}

impl<'a> SampleRef<'a> {
    fn new(t: f64, out: Outputs, q: &'a [f64], u: &'a [f64]) -> Self {
        SampleRef {
            t,
            omega: out.omega,
            theta: out.theta,
            tip: out.tip,
            energy: out.energy,
            momentum: out.momentum,
            q,
            u,
        }
    }

    /// The outputs of this sample, as [`Model::outputs`] returns them.
    pub fn outputs(&self) -> Outputs {
        Outputs {
            omega: self.omega,
            theta: self.theta,
            tip: self.tip,
            energy: self.energy,
            momentum: self.momentum,
        }
    }

    /// An owned copy.
    pub fn to_sample(&self) -> Sample {
        Sample {
            t: self.t,
            omega: self.omega,
            theta: self.theta,
            tip: self.tip,
            energy: self.energy,
            momentum: self.momentum,
            q: self.q.to_vec(),
            u: self.u.to_vec(),
        }
    }
}

/// One sample of a finished simulation.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// Hub rate ω, rad/s.
    pub omega: f64,
    /// Hub angle θ, rad.
    pub theta: f64,
    /// Transverse tip deflection u3(a, b/2), m.
    pub tip: f64,
    /// Energy T + U, J.
    pub energy: f64,
    /// Angular momentum about the spin axis, kg m²/s.
    pub momentum: f64,
    /// Generalized coordinates (free hub: θ first).
    pub q: Vec<f64>,
    /// Generalized speeds (free hub: ω first).
    pub u: Vec<f64>,
}

/// The samples of a run and how it ended ([`Simulation::run`]).
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct Trajectory {
    /// Every sample, in time order (up to the last healthy step of a diverged run).
    pub samples: Vec<Sample>,
    /// Outcome (completed, stopped, diverged) and the integrator's work.
    pub report: Report,
    /// The method used.
    pub method: Method,
    /// The settings used.
    pub settings: Settings,
    /// The end time asked for, s.
    pub t_end: f64,
}

impl Trajectory {
    /// True when the run reached its end time.
    pub fn completed(&self) -> bool {
        self.report.outcome == Outcome::Completed
    }

    /// True when the run diverged ([`Outcome::Diverged`] in [`Trajectory::report`] says
    /// when and why).
    pub fn diverged(&self) -> bool {
        matches!(self.report.outcome, Outcome::Diverged { .. })
    }

    /// max |tip| over every sample (0 without samples).
    pub fn max_tip(&self) -> f64 {
        self.max_tip_from(f64::NEG_INFINITY)
    }

    /// max |tip| over the samples at t ≥ `t_from`: the residual vibration after a
    /// manoeuvre (0 without such samples).
    pub fn max_tip_from(&self, t_from: f64) -> f64 {
        self.samples
            .iter()
            .filter(|s| s.t >= t_from)
            .fold(0.0, |m, s| m.max(s.tip.abs()))
    }

    /// (E_end − E_0)/|E_0| and max |E − E_0|/|E_0| over the samples (zeros without any).
    pub fn energy_drift(&self) -> (f64, f64) {
        drift(self.samples.iter().map(|s| s.energy))
    }

    /// As [`Trajectory::energy_drift`], for the angular momentum.
    pub fn momentum_drift(&self) -> (f64, f64) {
        drift(self.samples.iter().map(|s| s.momentum))
    }
}

fn drift(mut values: impl Iterator<Item = f64>) -> (f64, f64) {
    let Some(v0) = values.next() else {
        return (0.0, 0.0);
    };
    let scale = v0.abs().max(f64::MIN_POSITIVE);
    let (last, max) = values.fold((v0, 0.0f64), |(_, m), v| (v, m.max((v - v0).abs())));
    ((last - v0) / scale, max / scale)
}

/// A run of one model: integrator, settings, end time, sampling, start state.
///
/// [`Simulation::new`] takes them from the model's `[simulation]` table and `[initial]`
/// state; the builder methods override them. [`Simulation::run`] keeps every sample;
/// [`Simulation::run_with`] hands each to a callback instead (which may stop the run).
/// Divergence — a non-finite state, a state component beyond the bound, a collapsed
/// adaptive step, Newton failing on a growing solution — ends the run with
/// [`Outcome::Diverged`] in the report: a result, not an error.
#[derive(Clone)]
pub struct Simulation<'m> {
    model: &'m dyn Model,
    method: Method,
    settings: Settings,
    t_end: f64,
    sampling: Sampling,
    start: Option<State>,
    divergence: DivergenceLimits,
}

impl<'m> Simulation<'m> {
    /// The model's defaults: its `[simulation]` integrator, step, tolerances and end time,
    /// its initial state at t = 0, a sample at every step, the default divergence limits.
    pub fn new(model: &'m dyn Model) -> Self {
        let sim = &model.info().simulation;
        Simulation {
            model,
            method: sim.integrator,
            settings: Settings::from_defaults(sim),
            t_end: sim.t_end,
            sampling: Sampling::EveryStep,
            start: None,
            divergence: DivergenceLimits::default(),
        }
    }

    /// The integration method.
    pub fn method(mut self, method: Method) -> Self {
        self.method = method;
        self
    }

    /// Every integrator setting at once (replaces step and tolerances too).
    pub fn settings(mut self, settings: Settings) -> Self {
        self.settings = settings;
        self
    }

    /// The fixed step, s (fixed-step methods).
    pub fn step(mut self, step: f64) -> Self {
        self.settings.step = step;
        self
    }

    /// Relative and absolute tolerances (adaptive methods).
    pub fn tolerances(mut self, rtol: f64, atol: f64) -> Self {
        self.settings.rtol = rtol;
        self.settings.atol = atol;
        self
    }

    /// The end time, s.
    pub fn t_end(mut self, t_end: f64) -> Self {
        self.t_end = t_end;
        self
    }

    /// When to sample (default [`Sampling::EveryStep`]).
    pub fn sampling(mut self, sampling: Sampling) -> Self {
        self.sampling = sampling;
        self
    }

    /// Start from `state` instead of the model's initial state at t = 0.
    pub fn start(mut self, state: State) -> Self {
        self.start = Some(state);
        self
    }

    /// When the run counts as diverged.
    pub fn divergence(mut self, limits: DivergenceLimits) -> Self {
        self.divergence = limits;
        self
    }

    /// The settings the run will use.
    pub fn current_settings(&self) -> &Settings {
        &self.settings
    }

    /// The method the run will use.
    pub fn current_method(&self) -> Method {
        self.method
    }

    /// Run and keep every sample.
    ///
    /// # Errors
    /// Invalid settings, end time, sample times or start state, and integrator failures
    /// other than divergence (see [`integrate::simulate`]).
    pub fn run(&self) -> Result<Trajectory, IntegrateError> {
        let mut samples = Vec::new();
        let report = self.run_with(&mut |s| {
            samples.push(s.to_sample());
            ControlFlow::Continue(())
        })?;
        Ok(Trajectory {
            samples,
            report,
            method: self.method,
            settings: self.settings,
            t_end: self.t_end,
        })
    }

    /// Run, calling `observer` at every sample; `ControlFlow::Break(())` stops the run
    /// ([`Outcome::Stopped`]).
    ///
    /// # Errors
    /// As [`Simulation::run`].
    pub fn run_with(
        &self,
        observer: &mut dyn FnMut(&SampleRef<'_>) -> ControlFlow<()>,
    ) -> Result<Report, IntegrateError> {
        self.drive(observer, None)
    }

    /// As [`Simulation::run_with`], with `progress` receiving the fraction of the time span
    /// done (about every 1/1000, and 1.0 on completion).
    ///
    /// # Errors
    /// As [`Simulation::run`].
    pub fn run_with_progress(
        &self,
        observer: &mut dyn FnMut(&SampleRef<'_>) -> ControlFlow<()>,
        progress: &mut dyn FnMut(f64),
    ) -> Result<Report, IntegrateError> {
        self.drive(observer, Some(progress))
    }

    fn drive(
        &self,
        observer: &mut dyn FnMut(&SampleRef<'_>) -> ControlFlow<()>,
        progress: Option<&mut dyn FnMut(f64)>,
    ) -> Result<Report, IntegrateError> {
        let model = self.model;
        let mut integrator = integrate::by_method(self.method, &self.settings)?;
        let output = match self.sampling {
            Sampling::Every(dt) => OutputSpec::Interval(dt),
            Sampling::EveryStep | Sampling::At(_) => OutputSpec::Steps,
        };
        let run = Run {
            divergence: self.divergence,
            start: self.start.clone(),
            ..Run::new(self.t_end, output)
        };
        let mut observe = |t: f64, q: &[f64], u: &[f64]| {
            observer(&SampleRef::new(
                t,
                model.outputs(model.info().hub_at(t), q, u),
                q,
                u,
            ))
        };
        match &self.sampling {
            Sampling::At(times) => integrate::simulate_at(
                model,
                integrator.as_mut(),
                &run,
                times,
                &mut observe,
                progress,
            ),
            _ => integrate::simulate(model, integrator.as_mut(), &run, &mut observe, progress),
        }
    }
}

/// Every mode of `model` at the constant spin rate `omega` (rad/s), ascending: the
/// gyroscopic eigenproblem of its deformation equations, linearised about the undeformed
/// state (zero and first order) or the steady deformed state (full order); a free hub is
/// held at ω = `omega`. What `kanegen frequencies` prints; the same as
/// [`spectrum`](eigen::spectrum).
///
/// ```
/// use kanegen_runtime::simulation::frequencies;
/// use kanegen_runtime::problems::SpinningSpring;
///
/// // A mass m on a radial spring k, spinning at Ω: m r̈ = m r Ω² − k (r − r0), so
/// // f = √(k/m − Ω²)/2π about the steady radius r* = k r0/(k − m Ω²). Here k = 50,
/// // m = 1, r0 = 1, Ω = 5: f = 5/2π Hz, r* = 2 m.
/// let spectrum = frequencies(&SpinningSpring::new(), 5.0)?;
/// let mode = &spectrum.modes[0];
/// assert!((mode.frequency_hz - 5.0 / (2.0 * std::f64::consts::PI)).abs() < 1e-9);
/// assert!((spectrum.linearization.equilibrium[0] - 2.0).abs() < 1e-9);
/// # Ok::<(), kanegen_runtime::analysis::AnalysisError>(())
/// ```
///
/// # Errors
/// A non-finite spin, no steady state (full order), or an eigenproblem that fails.
pub fn frequencies(model: &dyn Model, omega: f64) -> Result<Spectrum, AnalysisError> {
    eigen::spectrum(model, omega)
}
