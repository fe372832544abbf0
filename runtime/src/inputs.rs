//! Run-time inputs of a compiled model (docs/physics.md, run-time parameters): the prescribed
//! spin-up law and the initial state are not folded into the equations, so a run can
//! change them without regenerating code.
//!
//! [`Configured`] wraps any [`Model`] and answers with its own [`ModelInfo`] (motion and
//! initial state) and its own spin law: it evaluates the wrapped model's `*_at_spin`
//! methods (and [`Model::outputs_at_spin`]) at (ω, ω̇) of [`SpinUp`]. With the wrapped
//! model's own law the results are bit-identical to the wrapped model's.

use std::fmt;

use crate::{Model, ModelInfo, Motion, Outputs, SpinMatrices, TorqueLaw};

/// The prescribed spin-up law of the paper (eq. 31): ω rises smoothly from 0 to Ω over
/// the ramp time T, then stays at Ω.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpinUp {
    /// Ω, rad/s.
    pub steady_rate: f64,
    /// T, s.
    pub ramp_time: f64,
}

impl SpinUp {
    /// The law of a prescribed [`Motion`]; `None` for a free hub.
    pub fn of(motion: Motion) -> Option<SpinUp> {
        match motion {
            Motion::SpinUp {
                steady_rate,
                ramp_time,
            } => Some(SpinUp {
                steady_rate,
                ramp_time,
            }),
            Motion::Free => None,
        }
    }

    /// (ω, ω̇) at time t (the same arithmetic as the generated `spin_law`).
    pub fn rate(&self, t: f64) -> (f64, f64) {
        let (w, tt) = (self.steady_rate, self.ramp_time);
        if t <= 0.0 {
            (0.0, 0.0)
        } else if t < tt {
            let k = core::f64::consts::TAU / tt;
            let r = w / tt;
            (r * (t - (k * t).sin() / k), r * (1.0 - (k * t).cos()))
        } else {
            (w, 0.0)
        }
    }

    /// The hub angle ∫₀ᵗ ω dt (the same arithmetic as the generated `spin_angle`).
    pub fn angle(&self, t: f64) -> f64 {
        let (w, tt) = (self.steady_rate, self.ramp_time);
        if t <= 0.0 {
            0.0
        } else if t < tt {
            let k = core::f64::consts::TAU / tt;
            w / tt * (0.5 * t * t + ((k * t).cos() - 1.0) / (k * k))
        } else {
            w * (t - 0.5 * tt)
        }
    }
}

/// Why a model cannot be configured with given inputs.
#[derive(Clone, Debug, PartialEq)]
pub enum InputsError {
    /// The new description does not describe the same equations (degrees of freedom,
    /// coordinates, order or hub kind differ).
    Mismatch {
        /// The wrapped model.
        model: String,
        /// What differs.
        what: String,
    },
    /// A prescribed model that cannot evaluate its outputs at a given spin (generated
    /// before [`Model::outputs_at_spin`] existed, or hand-written without it).
    NoOutputsAtSpin {
        /// The wrapped model.
        model: String,
    },
}

impl fmt::Display for InputsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InputsError::Mismatch { model, what } => {
                write!(f, "model `{model}`: the new inputs change {what}")
            }
            InputsError::NoOutputsAtSpin { model } => write!(
                f,
                "model `{model}` cannot evaluate its outputs at a given spin; regenerate it to set its spin law at run time"
            ),
        }
    }
}

impl std::error::Error for InputsError {}

/// A model with its run-time inputs replaced: `info` gives the motion (spin law) and the
/// initial state; everything else is the wrapped model's.
pub struct Configured<'a> {
    base: Base<'a>,
    info: ModelInfo,
    law: Option<SpinUp>,
    torque: Option<&'static TorqueLaw>,
}

/// The wrapped model: borrowed, or owned (a model instantiated with other run-time
/// parameter values for this run).
enum Base<'a> {
    Borrowed(&'a dyn Model),
    Owned(Box<dyn Model + Send + 'a>),
}

impl<'a> Configured<'a> {
    /// `base` with the motion and initial state of `info`.
    ///
    /// # Errors
    /// [`InputsError`] when `info` does not describe `base`'s equations (other degrees of
    /// freedom, coordinates, order or hub kind), or a prescribed `base` cannot evaluate
    /// its outputs at a given spin.
    pub fn new(base: &'a dyn Model, info: ModelInfo) -> Result<Self, InputsError> {
        Self::with_base(Base::Borrowed(base), info)
    }

    /// [`Configured::new`] owning its model (e.g. one from [`Model::with_parameters`]).
    ///
    /// # Errors
    /// As [`Configured::new`].
    pub fn owning(base: Box<dyn Model + Send + 'a>, info: ModelInfo) -> Result<Self, InputsError> {
        Self::with_base(Base::Owned(base), info)
    }

    fn with_base(base: Base<'a>, info: ModelInfo) -> Result<Self, InputsError> {
        let m: &dyn Model = match &base {
            Base::Borrowed(m) => *m,
            Base::Owned(m) => m.as_ref(),
        };
        let b = m.info();
        let mismatch = |what: &str| InputsError::Mismatch {
            model: b.name.to_owned(),
            what: what.to_owned(),
        };
        if b.coordinates != info.coordinates {
            return Err(mismatch("the coordinates"));
        }
        if info.initial_q.len() != b.dof() || info.initial_u.len() != b.dof() {
            return Err(mismatch("the length of the initial state"));
        }
        if b.order != info.order || b.hub_inertia != info.hub_inertia {
            return Err(mismatch("the derived equations"));
        }
        let law = SpinUp::of(info.motion);
        if law.is_some() != SpinUp::of(b.motion).is_some() {
            return Err(mismatch("the hub motion (free or prescribed)"));
        }
        if law.is_some() {
            let z = vec![0.0; b.dof()];
            if m.outputs_at_spin((0.0, 0.0), 0.0, &z, &z).is_none() {
                return Err(InputsError::NoOutputsAtSpin {
                    model: b.name.to_owned(),
                });
            }
        }
        let torque = m.torque_law();
        Ok(Configured {
            base,
            info,
            law,
            torque,
        })
    }

    /// The same with the hub torque law `torque` instead of the base model's (a free hub's
    /// `[hub.torque]` with values set per run); `None` removes the law.
    pub fn with_torque_law(mut self, torque: Option<&'static TorqueLaw>) -> Self {
        self.torque = torque;
        self
    }

    /// The wrapped model.
    pub fn base(&self) -> &dyn Model {
        match &self.base {
            Base::Borrowed(m) => *m,
            Base::Owned(m) => m.as_ref(),
        }
    }

    /// (ω, ω̇) at t of this model's law, `None` for a free hub.
    fn at(&self, t: f64) -> Option<(f64, f64)> {
        self.law.map(|l| l.rate(t))
    }
}

impl Model for Configured<'_> {
    fn info(&self) -> &ModelInfo {
        &self.info
    }
    fn spin(&self, t: f64) -> Option<(f64, f64)> {
        self.at(t)
    }
    fn mass(&self, t: f64, q: &[f64], m: &mut [f64]) {
        self.base().mass(t, q, m);
    }
    fn forcing(&self, t: f64, q: &[f64], u: &[f64], f: &mut [f64]) {
        match self.at(t) {
            Some(s) => self.base().forcing_at_spin(s, q, u, f),
            None => self.base().forcing(t, q, u, f),
        }
    }
    fn forcing_dq(&self, t: f64, q: &[f64], u: &[f64], out: &mut [f64]) {
        match self.at(t) {
            Some(s) => self.base().forcing_dq_at_spin(s, q, u, out),
            None => self.base().forcing_dq(t, q, u, out),
        }
    }
    fn forcing_du(&self, t: f64, q: &[f64], u: &[f64], out: &mut [f64]) {
        match self.at(t) {
            Some(s) => self.base().forcing_du_at_spin(s, q, u, out),
            None => self.base().forcing_du(t, q, u, out),
        }
    }
    fn mass_v_dq(&self, t: f64, q: &[f64], v: &[f64], out: &mut [f64]) {
        self.base().mass_v_dq(t, q, v, out);
    }
    fn forcing_at_spin(&self, spin: (f64, f64), q: &[f64], u: &[f64], f: &mut [f64]) {
        self.base().forcing_at_spin(spin, q, u, f);
    }
    fn forcing_dq_at_spin(&self, spin: (f64, f64), q: &[f64], u: &[f64], out: &mut [f64]) {
        self.base().forcing_dq_at_spin(spin, q, u, out);
    }
    fn forcing_du_at_spin(&self, spin: (f64, f64), q: &[f64], u: &[f64], out: &mut [f64]) {
        self.base().forcing_du_at_spin(spin, q, u, out);
    }
    fn acceleration(&self, t: f64, q: &[f64], u: &[f64], out: &mut [f64]) {
        match self.at(t) {
            // A constant M is folded into the generated `acceleration_at_spin`.
            Some(s) if self.info.mass_constant => self.base().acceleration_at_spin(s, q, u, out),
            Some(_) => crate::model::solve_acceleration(self, t, q, u, out),
            None => self.base().acceleration(t, q, u, out),
        }
    }
    fn acceleration_at_spin(&self, spin: (f64, f64), q: &[f64], u: &[f64], out: &mut [f64]) {
        self.base().acceleration_at_spin(spin, q, u, out);
    }
    fn evaluate_all(
        &self,
        t: f64,
        q: &[f64],
        u: &[f64],
        m: &mut [f64],
        f: &mut [f64],
        dq: &mut [f64],
        du: &mut [f64],
    ) {
        if self.law.is_some() {
            // The wrapped model's shared program reads its own law: evaluate piecewise.
            self.mass(t, q, m);
            self.forcing(t, q, u, f);
            self.forcing_dq(t, q, u, dq);
            self.forcing_du(t, q, u, du);
        } else {
            self.base().evaluate_all(t, q, u, m, f, dq, du);
        }
    }
    fn source(&self) -> Option<(&'static str, &'static str)> {
        self.base().source()
    }
    fn spin_matrices(&self) -> Option<&SpinMatrices> {
        self.base().spin_matrices()
    }
    fn runtime_parameters(&self) -> &'static [&'static str] {
        self.base().runtime_parameters()
    }
    fn parameter_values(&self) -> &[f64] {
        self.base().parameter_values()
    }
    fn torque_law(&self) -> Option<&'static TorqueLaw> {
        self.torque
    }
    fn required_torque(&self, t: f64, q: &[f64], u: &[f64], u_dot: &[f64]) -> Option<f64> {
        // With the base's own spin law, the base's value (bit-identical); with another,
        // the base's hub row at this model's (ω, ω̇).
        match self.law {
            Some(l) if self.law != SpinUp::of(self.base().info().motion) => {
                self.base().required_torque_at_spin(l.rate(t), q, u, u_dot)
            }
            _ => self.base().required_torque(t, q, u, u_dot),
        }
    }
    fn required_torque_at_spin(
        &self,
        spin: (f64, f64),
        q: &[f64],
        u: &[f64],
        u_dot: &[f64],
    ) -> Option<f64> {
        self.base().required_torque_at_spin(spin, q, u, u_dot)
    }
    fn outputs_at_spin(
        &self,
        spin: (f64, f64),
        theta: f64,
        q: &[f64],
        u: &[f64],
    ) -> Option<Outputs> {
        self.base().outputs_at_spin(spin, theta, q, u)
    }
    fn outputs(&self, t: f64, q: &[f64], u: &[f64]) -> Outputs {
        match self.law {
            Some(l) => self
                .base()
                .outputs_at_spin(l.rate(t), l.angle(t), q, u)
                .unwrap_or_else(|| self.base().outputs(t, q, u)),
            None => self.base().outputs(t, q, u),
        }
    }
}
