//! A hub torque τ(t, θ, ω, q, u) acting on a free hub: a controller in the loop, or one of
//! the built-in laws of a model file's `[hub.torque]` table (docs/physics.md §10).
//!
//! The generated equations M u̇ = f contain no torque. [`WithTorque`] wraps any free-hub
//! [`Model`] and adds τ to the hub equation (f₀ += τ, since ∂ω/∂u_r = δ_r0) and its
//! derivatives to ∂f/∂q and ∂f/∂u, so every integrator — explicit or implicit — runs the
//! controlled system. A torque is anything implementing [`HubTorque`]: a closure through
//! [`from_fn`] (Jacobian by finite differences, or analytic with
//! [`FnTorque::with_jacobian`]), a type of your own with an analytic
//! [`HubTorque::jacobian`], or a [`TorqueLaw`] (the file's `bang_bang`, `table`, `pd`).
//! Corners of τ(t) are [`HubTorque::breakpoints`]: [`simulate`](crate::integrate::simulate)
//! ends a step exactly on each and restarts the method there.
//!
//! # Example: a PD controller written as a closure
//! ```
//! use std::ops::ControlFlow;
//! use kanegen_runtime::integrate::{by_name, simulate, OutputSpec, Run, Settings};
//! use kanegen_runtime::problems::SpinningSpring;
//! use kanegen_runtime::torque::{from_fn, WithTorque};
//!
//! // A free hub carrying a mass on a radial spring, spinning at 2 rad/s.
//! let rotor = SpinningSpring::new();
//! // Slew to 1 rad and stop: PD on the hub angle plus feedback of the spring rate u[0].
//! let pd = from_fn(|_t, theta, omega, _q: &[f64], u: &[f64]| {
//!     -20.0 * (theta - 1.0) - 10.0 * omega - 0.5 * u[0]
//! });
//! let model = WithTorque::new(&rotor, &pd)?;
//! let mut integ = by_name("radau5", &Settings { rtol: 1e-8, atol: 1e-10, ..Settings::default() })?;
//! let mut theta = 0.0;
//! simulate(&model, integ.as_mut(), &Run::new(30.0, OutputSpec::Steps),
//!     &mut |_t, q, _u| { theta = q[0]; ControlFlow::Continue(()) }, None)?;
//! assert!((theta - 1.0).abs() < 1e-3);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};

pub use kanegen_core::TorqueLaw;

use crate::{AppliedTorque, Capabilities, HubState, Model, ModelInfo, Motion, Outputs};

/// ∂τ/∂(θ, ω, q, u) at one state (q, u: the deformation coordinates and speeds).
#[derive(Clone, Debug, PartialEq)]
pub struct TorqueJacobian {
    /// ∂τ/∂θ.
    pub d_theta: f64,
    /// ∂τ/∂ω.
    pub d_omega: f64,
    /// ∂τ/∂q_k, one per deformation coordinate.
    pub d_q: Vec<f64>,
    /// ∂τ/∂u_k, one per deformation speed.
    pub d_u: Vec<f64>,
}

/// A hub torque τ(t, θ, ω, q, u), N·m, on a free hub. `q` and `u` are the deformation
/// coordinates and speeds (the model's q\[1..\], u\[1..\]).
pub trait HubTorque: Sync {
    /// τ at one state.
    fn torque(&self, t: f64, theta: f64, omega: f64, q: &[f64], u: &[f64]) -> f64;
    /// ∂τ/∂(θ, ω, q, u), or `None` (the default): central finite differences are used.
    fn jacobian(
        &self,
        t: f64,
        theta: f64,
        omega: f64,
        q: &[f64],
        u: &[f64],
    ) -> Option<TorqueJacobian> {
        let _ = (t, theta, omega, q, u);
        None
    }
    /// Times where τ is not smooth in t. Default: none.
    fn breakpoints(&self) -> Vec<f64> {
        Vec::new()
    }
    /// τ on the smooth piece `(lo, hi)` between two breakpoints, continued to t at or
    /// beyond its ends. The default evaluates [`HubTorque::torque`] at t moved one ulp
    /// inside the piece when t is at or beyond an end.
    #[allow(clippy::too_many_arguments)]
    fn torque_on_piece(
        &self,
        (lo, hi): (f64, f64),
        t: f64,
        theta: f64,
        omega: f64,
        q: &[f64],
        u: &[f64],
    ) -> f64 {
        let t = if t >= hi {
            hi.next_down()
        } else if t <= lo {
            lo.next_up()
        } else {
            t
        };
        self.torque(t, theta, omega, q, u)
    }
    /// True when τ is affine in (θ, ω, q, u) on each piece (implicit methods may then keep
    /// one exact Newton iteration on linear models). Default: false.
    fn is_affine(&self) -> bool {
        false
    }
}

impl HubTorque for TorqueLaw {
    fn torque(&self, t: f64, theta: f64, omega: f64, _q: &[f64], _u: &[f64]) -> f64 {
        self.value(t, theta, omega)
    }
    fn jacobian(
        &self,
        _t: f64,
        _theta: f64,
        _omega: f64,
        q: &[f64],
        u: &[f64],
    ) -> Option<TorqueJacobian> {
        let (d_theta, d_omega) = self.gradient();
        Some(TorqueJacobian {
            d_theta,
            d_omega,
            d_q: vec![0.0; q.len()],
            d_u: vec![0.0; u.len()],
        })
    }
    fn breakpoints(&self) -> Vec<f64> {
        TorqueLaw::breakpoints(self)
    }
    fn torque_on_piece(
        &self,
        (lo, hi): (f64, f64),
        t: f64,
        theta: f64,
        omega: f64,
        _q: &[f64],
        _u: &[f64],
    ) -> f64 {
        let inside = if hi.is_finite() && lo.is_finite() {
            0.5 * (lo + hi)
        } else if lo.is_finite() {
            lo + 1.0
        } else {
            hi - 1.0
        };
        self.value_on_piece(inside, t, theta, omega)
    }
    fn is_affine(&self) -> bool {
        true
    }
}

/// An analytic Jacobian of a closure torque: `|t, theta, omega, q, u| -> TorqueJacobian`
/// (see [`FnTorque::with_jacobian`]).
pub type JacobianFn = dyn Fn(f64, f64, f64, &[f64], &[f64]) -> TorqueJacobian + Send + Sync;

/// A closure `|t, theta, omega, q, u| -> τ` as a [`HubTorque`] (see [`from_fn`]).
#[derive(Clone)]
pub struct FnTorque<F> {
    f: F,
    breakpoints: Vec<f64>,
    jacobian: Option<std::sync::Arc<JacobianFn>>,
}

impl<F> fmt::Debug for FnTorque<F> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("FnTorque")
            .field("breakpoints", &self.breakpoints)
            .field("analytic_jacobian", &self.jacobian.is_some())
            .finish_non_exhaustive()
    }
}

/// Wrap a closure τ(t, θ, ω, q, u) (q, u: deformation coordinates and speeds) as a
/// [`HubTorque`] without breakpoints, its Jacobian by finite differences (or analytic,
/// with [`FnTorque::with_jacobian`]).
///
/// # Example: PD on θ plus modal-rate feedback, with its analytic Jacobian
/// ```
/// use kanegen_runtime::torque::{from_fn, HubTorque, TorqueJacobian};
///
/// // τ = −k (θ − θ*) − c ω − g u₁ (u₁: the first deformation speed).
/// let (k, c, g, target) = (20.0, 10.0, 0.5, 1.0);
/// let law = from_fn(move |_t, theta, omega, _q: &[f64], u: &[f64]| {
///     -k * (theta - target) - c * omega - g * u[0]
/// })
/// .with_jacobian(move |_t, _theta, _omega, q: &[f64], u: &[f64]| {
///     let mut d_u = vec![0.0; u.len()];
///     d_u[0] = -g;
///     TorqueJacobian { d_theta: -k, d_omega: -c, d_q: vec![0.0; q.len()], d_u }
/// });
/// let (q, u) = ([0.01, 0.0], [0.2, 0.0]);
/// assert_eq!(law.torque(0.0, 0.5, 0.1, &q, &u), -20.0 * (0.5 - 1.0) - 10.0 * 0.1 - 0.5 * 0.2);
/// let j = law.jacobian(0.0, 0.5, 0.1, &q, &u).expect("analytic");
/// assert_eq!((j.d_theta, j.d_omega, j.d_u[0]), (-20.0, -10.0, -0.5));
/// // Without `with_jacobian`, `jacobian` is `None` and the wrapper differentiates numerically.
/// assert!(from_fn(|_t, theta, _w, _q: &[f64], _u: &[f64]| -theta)
///     .jacobian(0.0, 0.0, 0.0, &q, &u)
///     .is_none());
/// ```
pub fn from_fn<F>(f: F) -> FnTorque<F>
where
    F: Fn(f64, f64, f64, &[f64], &[f64]) -> f64 + Sync,
{
    FnTorque {
        f,
        breakpoints: Vec::new(),
        jacobian: None,
    }
}

impl<F> FnTorque<F> {
    /// The same closure with the times where it is not smooth in t.
    pub fn with_breakpoints(mut self, breakpoints: Vec<f64>) -> Self {
        self.breakpoints = breakpoints;
        self
    }

    /// The same closure with its analytic Jacobian ∂τ/∂(θ, ω, q, u), returned by
    /// [`HubTorque::jacobian`] instead of `None` (the implicit methods then use it instead
    /// of central differences). `d_q` and `d_u` must have the lengths of `q` and `u`.
    pub fn with_jacobian<J>(mut self, jacobian: J) -> Self
    where
        J: Fn(f64, f64, f64, &[f64], &[f64]) -> TorqueJacobian + Send + Sync + 'static,
    {
        self.jacobian = Some(std::sync::Arc::new(jacobian));
        self
    }
}

impl<F> HubTorque for FnTorque<F>
where
    F: Fn(f64, f64, f64, &[f64], &[f64]) -> f64 + Sync,
{
    fn torque(&self, t: f64, theta: f64, omega: f64, q: &[f64], u: &[f64]) -> f64 {
        (self.f)(t, theta, omega, q, u)
    }
    fn jacobian(
        &self,
        t: f64,
        theta: f64,
        omega: f64,
        q: &[f64],
        u: &[f64],
    ) -> Option<TorqueJacobian> {
        self.jacobian.as_ref().map(|j| j(t, theta, omega, q, u))
    }
    fn breakpoints(&self) -> Vec<f64> {
        self.breakpoints.clone()
    }
}

/// [`WithTorque::new`] was given a model whose hub is not free.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NotFreeHub {
    /// The model's name.
    pub model: &'static str,
}

impl fmt::Display for NotFreeHub {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "model {}: a hub torque needs a free hub (motion = \"free\"); a prescribed hub's \
             torque is an output (Model::required_torque)",
            self.model
        )
    }
}

impl std::error::Error for NotFreeHub {}

/// Why [`WithTorque::new`] refused a model and torque.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum TorqueError {
    /// The model's hub is prescribed.
    NotFreeHub(NotFreeHub),
    /// The torque's analytic Jacobian ([`HubTorque::jacobian`]), probed at the model's
    /// initial state, has a `d_q` or `d_u` whose length is not the number of deformation
    /// coordinates.
    JacobianLength {
        /// The model's name.
        model: &'static str,
        /// `"d_q"` or `"d_u"`.
        field: &'static str,
        /// The number of deformation coordinates (the model's dof − 1).
        expected: usize,
        /// The length given.
        given: usize,
    },
}

impl fmt::Display for TorqueError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TorqueError::NotFreeHub(e) => e.fmt(f),
            TorqueError::JacobianLength {
                model,
                field,
                expected,
                given,
            } => write!(
                f,
                "model {model}: the hub torque's Jacobian has {field} of length {given}, \
                 expected {expected} (one per deformation coordinate, the model's q[1..])"
            ),
        }
    }
}

impl std::error::Error for TorqueError {}

impl From<NotFreeHub> for TorqueError {
    fn from(e: NotFreeHub) -> Self {
        TorqueError::NotFreeHub(e)
    }
}

/// A free-hub [`Model`] with a hub torque added to its hub equation.
pub struct WithTorque<'a> {
    model: &'a dyn Model,
    torque: &'a dyn HubTorque,
    info: ModelInfo,
    piece: Option<(f64, f64)>,
    /// Jacobians of the wrong length met at run time (shared with the pieces).
    bad_jacobians: std::sync::Arc<AtomicU64>,
}

impl<'a> WithTorque<'a> {
    /// `model` driven by `torque`.
    ///
    /// The torque's analytic Jacobian, if it has one, is probed once at the model's initial
    /// state (t = 0): its `d_q` and `d_u` must have one entry per deformation coordinate.
    /// A Jacobian of the wrong length met later in a run (one whose length depends on the
    /// state) never panics: that evaluation uses central differences instead, and
    /// [`WithTorque::bad_jacobians`] counts it.
    ///
    /// # Errors
    /// [`TorqueError::NotFreeHub`] when the model's hub motion is prescribed;
    /// [`TorqueError::JacobianLength`] naming the field and the expected and given lengths.
    pub fn new(model: &'a dyn Model, torque: &'a dyn HubTorque) -> Result<Self, TorqueError> {
        let inner = model.info();
        if inner.motion != Motion::Free {
            return Err(NotFreeHub { model: inner.name }.into());
        }
        let (q0, u0) = (inner.initial_q, inner.initial_u);
        if let (Some(&theta), Some(&omega)) = (q0.first(), u0.first())
            && let Some(j) = torque.jacobian(0.0, theta, omega, &q0[1..], &u0[1..])
        {
            let expected = inner.dof() - 1;
            for (field, given) in [("d_q", j.d_q.len()), ("d_u", j.d_u.len())] {
                if given != expected {
                    return Err(TorqueError::JacobianLength {
                        model: inner.name,
                        field,
                        expected,
                        given,
                    });
                }
            }
        }
        // A torque that is not affine makes the equations non-linear; the integrators
        // read that from `info`.
        let info = ModelInfo {
            linear: inner.linear && torque.is_affine(),
            ..*inner
        };
        Ok(WithTorque {
            model,
            torque,
            info,
            piece: None,
            bad_jacobians: Default::default(),
        })
    }

    /// How many evaluations of the torque's analytic Jacobian had a `d_q` or `d_u` of the
    /// wrong length (each replaced by central differences), over this wrapper and its
    /// pieces.
    pub fn bad_jacobians(&self) -> u64 {
        self.bad_jacobians.load(Ordering::Relaxed)
    }

    /// `model` driven by the torque law of its model file ([`ModelInfo::torque_law`]);
    /// `None` when the file has none.
    pub fn from_model_file(model: &'a dyn Model) -> Option<Self> {
        let law: &'static TorqueLaw = model.info().torque_law?;
        WithTorque::new(model, law).ok()
    }

    /// τ at (t, q, u), q and u the model's full vectors (θ, ω first).
    pub fn torque_at(&self, t: f64, q: &[f64], u: &[f64]) -> f64 {
        let (theta, omega) = (q[0], u[0]);
        match self.piece {
            Some(p) => self
                .torque
                .torque_on_piece(p, t, theta, omega, &q[1..], &u[1..]),
            None => self.torque.torque(t, theta, omega, &q[1..], &u[1..]),
        }
    }

    /// ∂τ/∂q (`wrt_q`) or ∂τ/∂u over the model's full vectors: analytic when the torque
    /// gives them, else central differences of that one argument only (`forcing_dq` and
    /// `forcing_du` each need one of the two).
    fn gradient(&self, t: f64, q: &[f64], u: &[f64], wrt_q: bool) -> Vec<f64> {
        let t_eval = match self.piece {
            Some((_, hi)) if t >= hi => hi.next_down(),
            Some((lo, _)) if t <= lo => lo.next_up(),
            _ => t,
        };
        if let Some(j) = self.torque.jacobian(t_eval, q[0], u[0], &q[1..], &u[1..]) {
            let (d0, rest) = if wrt_q {
                (j.d_theta, j.d_q)
            } else {
                (j.d_omega, j.d_u)
            };
            if rest.len() + 1 == q.len() {
                return std::iter::once(d0).chain(rest).collect();
            }
            // A wrong length: central differences instead, counted.
            self.bad_jacobians.fetch_add(1, Ordering::Relaxed);
        }
        let x = if wrt_q { q } else { u };
        let mut xx = x.to_vec();
        let mut g = vec![0.0; x.len()];
        let eps = f64::EPSILON.cbrt();
        let at = |xx: &[f64]| {
            if wrt_q {
                self.torque_at(t, xx, u)
            } else {
                self.torque_at(t, q, xx)
            }
        };
        for i in 0..x.len() {
            let h = eps * x[i].abs().max(1.0);
            xx[i] = x[i] + h;
            let plus = at(&xx);
            xx[i] = x[i] - h;
            let minus = at(&xx);
            xx[i] = x[i];
            g[i] = (plus - minus) / (2.0 * h);
        }
        g
    }

    /// Add row 0 of a torque gradient to a column-major n × n Jacobian.
    fn add_row(out: &mut [f64], g: &[f64]) {
        let n = g.len();
        for (c, v) in g.iter().enumerate() {
            out[c * n] += v;
        }
    }
}

impl Model for WithTorque<'_> {
    fn info(&self) -> &ModelInfo {
        &self.info
    }
    fn mass(&self, hub: HubState, q: &[f64], m: &mut [f64]) {
        self.model.mass(hub, q, m);
    }
    fn forcing(&self, hub: HubState, q: &[f64], u: &[f64], f: &mut [f64]) {
        self.model.forcing(hub, q, u, f);
        f[0] += self.torque_at(hub.t, q, u);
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
        self.model.evaluate_all(hub, q, u, m, f, dq, du);
        f[0] += self.torque_at(hub.t, q, u);
        Self::add_row(dq, &self.gradient(hub.t, q, u, true));
        Self::add_row(du, &self.gradient(hub.t, q, u, false));
    }
    fn mass_v_dq(&self, hub: HubState, q: &[f64], v: &[f64], out: &mut [f64]) {
        self.model.mass_v_dq(hub, q, v, out);
    }
    fn outputs(&self, hub: HubState, q: &[f64], u: &[f64]) -> Outputs {
        self.model.outputs(hub, q, u)
    }
    fn capabilities(&self) -> Capabilities<'_> {
        // The torque changes f: the wrapped model's u̇ and lane programs no longer hold,
        // nor do its run-time parameters (an instance with other values has no torque).
        Capabilities {
            spin_matrices: self.model.capabilities().spin_matrices,
            applied_torque: Some(self),
            ..Capabilities::default()
        }
    }
}

impl AppliedTorque for WithTorque<'_> {
    fn torque(&self, t: f64, q: &[f64], u: &[f64]) -> f64 {
        self.torque_at(t, q, u)
    }
    fn breakpoints(&self) -> Vec<f64> {
        let mut b = self.torque.breakpoints();
        if let Some(inner) = self.model.capabilities().applied_torque {
            b.extend(inner.breakpoints());
        }
        b
    }
    fn piece(&self, lo: f64, hi: f64) -> Box<dyn Model + '_> {
        Box::new(WithTorque {
            model: self.model,
            torque: self.torque,
            info: self.info,
            piece: Some((lo, hi)),
            bad_jacobians: self.bad_jacobians.clone(),
        })
    }
}
