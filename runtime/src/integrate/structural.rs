//! What the implicit structural-dynamics methods (Wilson-θ, Newmark, HHT-α,
//! generalized-α) share: the Newton machinery and the bookkeeping of a fixed-step
//! method whose state is (q, u) with the acceleration q̈ known at each step end.
//!
//! Each of them advances M(t, q) q̈ = f(t, q, q̇) by solving, once per step, for one
//! unknown acceleration x on which the new state depends affinely,
//!
//! q(x) = q̂ + c_q x,  u(x) = û + c_u x,  R(x) = M(t, q(x)) x − f(t, q(x), u(x)) = 0,
//!
//! the predictors q̂, û and the coefficients c_q, c_u being the method's. Newton's method on
//! R uses the Jacobian
//!
//! J = M + c_q (∂(M x)/∂q − ∂f/∂q) − c_u ∂f/∂u,
//!
//! rebuilt at every iterate from one [`Model::evaluate_all`] call (M, f and both Jacobians
//! with shared subexpressions) plus ∂(M x)/∂q unless M is constant. The factorization is
//! kept when J does not change (the [`LinearSolver`] compares the matrix), so a linear
//! model whose Jacobians stop changing costs one back-substitution a step.
//!
//! When `info.linear && info.mass_constant`, R is affine in x and J exact: one iteration
//! from any start solves it, and no convergence test is made ("linear problems skip
//! Newton").

use super::{
    IntegrateError, Settings, Stats, Track, check_dims, hermite, invalid, linalg_error, max_abs,
    require_positive,
};
use crate::linalg::LinearSolver;
use crate::{Model, ModelInfo};

/// Newton on R(x) = M(q(x)) x − f(t, q(x), u(x)) (see the module documentation).
pub(crate) struct AccelerationNewton {
    rtol: f64,
    atol: f64,
    max_iter: usize,
    linear: bool,
    mass_constant: bool,
    solver: LinearSolver,
    m: Vec<f64>,
    q: Vec<f64>,
    u: Vec<f64>,
    r: Vec<f64>,
    fq: Vec<f64>,
    fu: Vec<f64>,
    mvq: Vec<f64>,
    jac: Vec<f64>,
}

impl AccelerationNewton {
    /// Newton with `settings.newton_rtol`, `newton_atol` and `newton_max_iter`.
    ///
    /// # Errors
    /// [`IntegrateError::InvalidSetting`] unless the tolerances are ≥ 0 (not both 0) and
    /// `newton_max_iter` ≥ 1.
    pub(crate) fn new(settings: &Settings) -> Result<Self, IntegrateError> {
        if !(settings.newton_rtol >= 0.0 && settings.newton_atol >= 0.0)
            || settings.newton_rtol + settings.newton_atol == 0.0
        {
            return invalid(
                "newton_rtol",
                settings.newton_rtol,
                "≥ 0, with newton_atol ≥ 0, not both 0",
            );
        }
        if settings.newton_max_iter == 0 {
            return invalid("newton_max_iter", 0.0, "≥ 1");
        }
        Ok(AccelerationNewton {
            rtol: settings.newton_rtol,
            atol: settings.newton_atol,
            max_iter: settings.newton_max_iter,
            linear: false,
            mass_constant: false,
            solver: LinearSolver::new(0, false),
            m: Vec::new(),
            q: Vec::new(),
            u: Vec::new(),
            r: Vec::new(),
            fq: Vec::new(),
            fu: Vec::new(),
            mvq: Vec::new(),
            jac: Vec::new(),
        })
    }

    /// Size the work space for `info`'s model and forget earlier factorizations.
    pub(crate) fn init(&mut self, info: &ModelInfo) {
        let n = info.dof();
        self.linear = info.linear && info.mass_constant;
        self.mass_constant = info.mass_constant;
        self.solver = LinearSolver::new(n, false);
        for v in [&mut self.q, &mut self.u, &mut self.r] {
            *v = vec![0.0; n];
        }
        for v in [
            &mut self.m,
            &mut self.fq,
            &mut self.fu,
            &mut self.mvq,
            &mut self.jac,
        ] {
            *v = vec![0.0; n * n];
        }
    }

    /// Solve R(x) = 0 at time `t`, starting from the guess in `x`, which receives the
    /// solution. `pred` = (q̂, û), `coef` = (c_q, c_u). Counts go to `stats`.
    ///
    /// # Errors
    /// [`IntegrateError::NonFinite`] on a non-finite iterate, a failed factorization, or
    /// [`IntegrateError::NewtonNotConverged`] after `newton_max_iter` iterations.
    pub(crate) fn solve(
        &mut self,
        model: &dyn Model,
        t: f64,
        (q_pred, u_pred): (&[f64], &[f64]),
        (cq, cu): (f64, f64),
        x: &mut [f64],
        stats: &mut Stats,
    ) -> Result<(), IntegrateError> {
        let n = x.len();
        let hub = model.info().hub_at(t);
        for iteration in 1..=self.max_iter {
            for i in 0..n {
                self.q[i] = q_pred[i] + cq * x[i];
                self.u[i] = u_pred[i] + cu * x[i];
            }
            // One fused evaluation of M, f, ∂f/∂q, ∂f/∂u (shared subexpressions).
            model.evaluate_all(
                hub,
                &self.q,
                &self.u,
                &mut self.m,
                &mut self.r,
                &mut self.fq,
                &mut self.fu,
            );
            if !self.mass_constant {
                model.mass_v_dq(hub, &self.q, x, &mut self.mvq);
            }
            stats.rhs_evals += 1;
            stats.mass_evals += 1;
            stats.jac_evals += 1;
            let m = &self.m;
            // r ← f − M x = −R(x).
            for (c, xc) in x.iter().enumerate() {
                for (r, rr) in self.r.iter_mut().enumerate() {
                    *rr -= m[r + c * n] * xc;
                }
            }
            for (k, j) in self.jac.iter_mut().enumerate() {
                *j = m[k] + cq * (self.mvq[k] - self.fq[k]) - cu * self.fu[k];
            }
            self.solver
                .factor(&self.jac)
                .map_err(|e| linalg_error(t, "Newton matrix", e))?;
            self.solver
                .solve_in_place(&mut self.r)
                .map_err(|e| linalg_error(t, "Newton matrix", e))?;
            for (a, d) in x.iter_mut().zip(&self.r) {
                *a += d;
            }
            stats.newton_iters += 1;
            if self.r.iter().any(|d| !d.is_finite()) {
                return Err(IntegrateError::NonFinite { t });
            }
            if self.linear {
                return Ok(());
            }
            let increment = max_abs(&self.r);
            let tolerance = self.rtol * max_abs(x) + self.atol;
            if increment <= tolerance {
                return Ok(());
            }
            if iteration == self.max_iter {
                return Err(IntegrateError::NewtonNotConverged {
                    t,
                    iterations: iteration,
                    increment,
                    tolerance,
                });
            }
        }
        unreachable!("max_iter ≥ 1 is checked in AccelerationNewton::new")
    }

    /// Factorizations of the Newton matrix done (reuses not counted).
    pub(crate) fn factorizations(&self) -> usize {
        self.solver.factorizations()
    }
}

/// The true acceleration M(t, q)⁻¹ f(t, q, u) at a start state, its counts added to `stats`.
///
/// # Errors
/// A singular or non-finite mass matrix.
pub(crate) fn initial_acceleration(
    model: &dyn Model,
    t: f64,
    q: &[f64],
    u: &[f64],
    stats: &mut Stats,
) -> Result<Vec<f64>, IntegrateError> {
    let info = model.info();
    let mut a = vec![0.0; info.dof()];
    model.forcing(info.hub_at(t), q, u, &mut a);
    stats.rhs_evals += 1;
    let mut mass = crate::linalg::MassSolver::new(info);
    mass.solve(model, t, q, &mut a)
        .map_err(|e| linalg_error(t, "mass matrix", e))?;
    stats.mass_evals += mass.evaluations();
    stats.factorizations += mass.factorizations();
    Ok(a)
}

/// State and work of a fixed-step structural method: t, (q, u) and (u, q̈) at the current
/// step end and at the start of the last step (cubic Hermite dense output), the Newton
/// solver, the predictor buffers and the counters.
pub(crate) struct StructuralCore {
    /// Nominal step, s.
    pub(crate) h: f64,
    pub(crate) newton: AccelerationNewton,
    pub(crate) track: Track,
    /// (u, q̈) now and at the start of the last step.
    pub(crate) dy: Vec<f64>,
    dy_prev: Vec<f64>,
    /// The next (q, u) and (u, q̈), filled by the method before [`StructuralCore::accept`].
    pub(crate) y_new: Vec<f64>,
    pub(crate) dy_new: Vec<f64>,
    /// Predictors q̂, û and the unknown x of [`AccelerationNewton::solve`].
    pub(crate) q_pred: Vec<f64>,
    pub(crate) u_pred: Vec<f64>,
    pub(crate) x: Vec<f64>,
    pub(crate) stats: Stats,
}

impl StructuralCore {
    /// A core with `settings.step` and the Newton settings.
    ///
    /// # Errors
    /// [`IntegrateError::InvalidSetting`] for a step that is not finite and > 0, or bad
    /// Newton settings ([`AccelerationNewton::new`]).
    pub(crate) fn new(settings: &Settings) -> Result<Self, IntegrateError> {
        require_positive("step", settings.step)?;
        Ok(StructuralCore {
            h: settings.step,
            newton: AccelerationNewton::new(settings)?,
            track: Track::default(),
            dy: Vec::new(),
            dy_prev: Vec::new(),
            y_new: Vec::new(),
            dy_new: Vec::new(),
            q_pred: Vec::new(),
            u_pred: Vec::new(),
            x: Vec::new(),
            stats: Stats::default(),
        })
    }

    /// Start at (t0, q0, u0): q̈0 from M q̈0 = f, statistics reset.
    ///
    /// # Errors
    /// Wrong lengths, or a singular mass matrix.
    pub(crate) fn init(
        &mut self,
        model: &dyn Model,
        t0: f64,
        q0: &[f64],
        u0: &[f64],
    ) -> Result<(), IntegrateError> {
        let info = model.info();
        check_dims(info, q0, u0)?;
        let n = info.dof();
        self.newton.init(info);
        self.track = Track::start(t0, q0, u0);
        self.stats = Stats::default();
        let a0 = initial_acceleration(model, t0, q0, u0, &mut self.stats)?;
        self.dy = [u0, &a0].concat();
        self.dy_prev = self.dy.clone();
        self.dy_new = self.dy.clone();
        self.y_new = self.track.y.clone();
        self.q_pred = vec![0.0; n];
        self.u_pred = vec![0.0; n];
        self.x = vec![0.0; n];
        Ok(())
    }

    /// Solve for x (guess already in `self.x`) at time t with the predictors in
    /// `q_pred`, `u_pred` and coefficients (c_q, c_u).
    ///
    /// # Errors
    /// See [`AccelerationNewton::solve`].
    pub(crate) fn solve(
        &mut self,
        model: &dyn Model,
        t: f64,
        coef: (f64, f64),
    ) -> Result<(), IntegrateError> {
        self.newton.solve(
            model,
            t,
            (&self.q_pred, &self.u_pred),
            coef,
            &mut self.x,
            &mut self.stats,
        )
    }

    /// Make `y_new`, `dy_new` current after a step of size h ending at `t_new`.
    pub(crate) fn accept(&mut self, h: f64, t_new: f64) {
        let n = self.track.n;
        let (u, du) = (&self.y_new[n..], &mut self.dy_new[..n]);
        du.copy_from_slice(u);
        self.track.accept(h, t_new, &mut self.y_new);
        std::mem::swap(&mut self.dy_prev, &mut self.dy);
        std::mem::swap(&mut self.dy, &mut self.dy_new);
        self.stats.steps += 1;
    }

    /// Cubic Hermite dense output over the last step.
    pub(crate) fn interpolate(&self, t: f64, q: &mut [f64], u: &mut [f64]) {
        hermite(
            t,
            self.track.t_prev,
            self.track.h_last,
            [&self.track.y_prev, &self.track.y],
            [&self.dy_prev, &self.dy],
            q,
            u,
        );
    }

    /// The counters, Newton factorizations included.
    pub(crate) fn stats(&self) -> Stats {
        let mut stats = self.stats;
        stats.factorizations += self.newton.factorizations();
        stats
    }
}

/// The [`super::Integrator`] methods that a structural method delegates to its
/// [`StructuralCore`] field `core` (all but `name`, `init` and `step`).
macro_rules! delegate_to_core {
    () => {
        fn t(&self) -> f64 {
            self.core.track.t
        }

        fn q(&self) -> &[f64] {
            self.core.track.q()
        }

        fn u(&self) -> &[f64] {
            self.core.track.u()
        }

        fn last_step(&self) -> f64 {
            self.core.track.h_last
        }

        fn interpolate(&self, t: f64, q: &mut [f64], u: &mut [f64]) {
            self.core.interpolate(t, q, u);
        }

        fn stats(&self) -> $crate::integrate::Stats {
            self.core.stats()
        }

        fn stability_polynomial(&self) -> Option<&[f64]> {
            None
        }
    };
}
pub(crate) use delegate_to_core;
