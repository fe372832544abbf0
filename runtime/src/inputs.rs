//! Run-time inputs of a compiled model (docs/physics.md, run-time parameters): the prescribed
//! spin-up law, the initial state and the hub torque law are not folded into the
//! equations, so a run can change them without regenerating code.
//!
//! [`Configured`] wraps any [`Model`] and answers with its own [`ModelInfo`] (motion,
//! initial state, torque law). The equations take the hub state as an argument, and the
//! runtime maps time to it through the motion of `info` ([`ModelInfo::hub_at`]): the
//! wrapped model is then evaluated at this model's (ω, ω̇, θ), and with the wrapped model's
//! own law the results are its own, bit for bit.

use std::fmt;

use crate::{Capabilities, HubState, Model, ModelInfo, Outputs, TorqueLaw};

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
}

impl fmt::Display for InputsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InputsError::Mismatch { model, what } => {
                write!(f, "model `{model}`: the new inputs change {what}")
            }
        }
    }
}

impl std::error::Error for InputsError {}

/// A model with its run-time inputs replaced: `info` gives the motion (spin law), the
/// initial state and the torque law; the equations are the wrapped model's.
pub struct Configured<'a> {
    base: Base<'a>,
    info: ModelInfo,
}

/// The wrapped model: borrowed, or owned (a model instantiated with other run-time
/// parameter values for this run).
enum Base<'a> {
    Borrowed(&'a dyn Model),
    Owned(Box<dyn Model + Send + 'a>),
}

impl<'a> Configured<'a> {
    /// `base` with the motion, initial state and torque law of `info`.
    ///
    /// # Errors
    /// [`InputsError`] when `info` does not describe `base`'s equations (other degrees of
    /// freedom, coordinates, order or hub kind).
    pub fn new(base: &'a dyn Model, info: ModelInfo) -> Result<Self, InputsError> {
        Self::with_base(Base::Borrowed(base), info)
    }

    /// [`Configured::new`] owning its model (e.g. one from
    /// [`with_parameters`](crate::with_parameters)).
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
        if info.motion.is_free() != b.motion.is_free() {
            return Err(mismatch("the hub motion (free or prescribed)"));
        }
        Ok(Configured { base, info })
    }

    /// The same with the hub torque law `torque` instead of the base model's (a free hub's
    /// `[hub.torque]` with values set per run); `None` removes the law.
    pub fn with_torque_law(mut self, torque: Option<&'static TorqueLaw>) -> Self {
        self.info.torque_law = torque;
        self
    }

    /// The wrapped model.
    pub fn base(&self) -> &dyn Model {
        match &self.base {
            Base::Borrowed(m) => *m,
            Base::Owned(m) => m.as_ref(),
        }
    }
}

impl Model for Configured<'_> {
    fn info(&self) -> &ModelInfo {
        &self.info
    }
    fn mass(&self, hub: HubState, q: &[f64], m: &mut [f64]) {
        self.base().mass(hub, q, m);
    }
    fn forcing(&self, hub: HubState, q: &[f64], u: &[f64], f: &mut [f64]) {
        self.base().forcing(hub, q, u, f);
    }
    fn evaluate_all(
        &self,
        hub: HubState,
        q: &[f64],
        u: &[f64],
        m: &mut [f64],
        f: &mut [f64],
        dq: &mut [f64],
        du: &mut [f64],
    ) {
        self.base().evaluate_all(hub, q, u, m, f, dq, du);
    }
    fn mass_v_dq(&self, hub: HubState, q: &[f64], v: &[f64], out: &mut [f64]) {
        self.base().mass_v_dq(hub, q, v, out);
    }
    fn outputs(&self, hub: HubState, q: &[f64], u: &[f64]) -> Outputs {
        self.base().outputs(hub, q, u)
    }
    fn capabilities(&self) -> Capabilities<'_> {
        self.base().capabilities()
    }
}
