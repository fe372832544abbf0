//! The work–energy and momentum balances of a run: an accuracy figure for every run,
//! driven, damped or free (docs/physics.md §10, "The balances a run reports").
//!
//! Along an exact solution of the full-order equations
//!
//! - E(t) − E0 = ∫ τ ω dt − ∫ q̇ᵀ C q̇ dt (work of the hub torque minus structural dissipation),
//! - H(t) − H0 = ∫ τ dt,
//!
//! where τ is the applied torque of a free hub (0 without one) or the torque a prescribed
//! hub needs to follow its law (τ_req), and C = α M0 + β K the damping matrix of the
//! `[damping]` table. [`Balance`] accumulates the two integrals over every accepted step of
//! the integrator (not only the written rows) and reports the residuals
//!
//! - r_E = E − E0 − ∫ τ ω dt + ∫ q̇ᵀ C q̇ dt, relative to S_E = max(max |E|, ∫ |τ ω| dt, ∫ q̇ᵀ C q̇ dt),
//! - r_H = H − H0 − ∫ τ dt, relative to S_H = max(max |H|, ∫ |τ| dt),
//!
//! scales that are zero only for a run that never moves. Each step's integrals are
//! Gauss–Lobatto quadrature of the method's dense output over that step, whose end nodes
//! are the step's own ends: the value at the end of a step is the one the outputs need
//! there anyway, and it is the start value of the next step (evaluated again only when the
//! next step is taken on another smooth piece of a torque law, so the one-sided torque of
//! the piece the step was taken on is used at both ends, never the value across a corner).
//!
//! - For the second-order structural methods (Wilson-θ, Newmark, HHT-α, generalized-α),
//!   3-point Lobatto (Simpson: nodes 0, ½, 1, weights 1/6, 4/6, 1/6; exact for degree 3):
//!   one new evaluation inside the step. Its error is −h⁵ g⁗/2880 per step, O(h⁴) over a
//!   run, two orders below the methods' O(h²) error; their dense output is a cubic Hermite
//!   (O(h⁴) off the solution inside a step), so a higher rule would only integrate the
//!   interpolation error more exactly.
//! - For every other method, 4-point Lobatto (nodes 0, (1 ∓ 1/√5)/2, 1, weights 1/12,
//!   5/12, 5/12, 1/12; exact for degree 5, error O(h⁷) per step like the 3-point Gauss rule
//!   it replaces): two new evaluations inside the step.
//!
//! The residual measures the integration (and, at zero and first order, the truncation of
//! the equations, since E and H are computed with the exact kinematics).
//!
//! C is read from the model itself: the deformation rows' damping force is the only part
//! of f linear in u at q = 0, u = 0 with the hub at rest (the gyroscopic terms are
//! proportional to the spin or to products of speeds), so C = −∂f/∂u there, restricted to
//! the deformation block; zero for a model without `[damping]`.
//!
//! Cost per accepted step: one (structural methods) or two dense-output evaluations inside
//! the step and the step's end, each with the outputs, the torque (for a prescribed hub an
//! acceleration solve and τ_req) and one n × n product. (The 3-point Gauss rule used
//! before took three evaluations inside the step and the outputs at its end: an
//! every-step Wilson-θ run of `seed_spinup_omega10` spent more time in the balance than in
//! the integration; docs/performance.md, "Cost of the balance residuals in `simulate`".)

use crate::integrate::Integrator;
use crate::model::{forcing_du, outputs_and_torque_at};
use crate::{HubState, Model, Motion, Outputs};

/// Running work–energy and momentum balances of one run (see the module documentation).
#[derive(Clone, Debug)]
pub struct Balance {
    n: usize,
    /// Symmetric part of the damping matrix (n × n, column-major; zero hub row and column).
    damping: Vec<f64>,
    e0: f64,
    h0: f64,
    /// ∫ τ ω dt.
    work: f64,
    /// ∫ |τ ω| dt.
    work_abs: f64,
    /// ∫ q̇ᵀ C q̇ dt.
    dissipated: f64,
    /// ∫ τ dt.
    impulse: f64,
    /// ∫ |τ| dt.
    impulse_abs: f64,
    max_e: f64,
    max_h: f64,
    last_r_e: f64,
    last_r_h: f64,
    max_r_e: f64,
    max_r_h: f64,
    t: f64,
    steps: u64,
    q: Vec<f64>,
    u: Vec<f64>,
    /// The integrand at the end of the last step (the start of the next) and the address
    /// of the model (or piece) it was evaluated on: reused while the steps stay on it.
    /// The driver makes a piece's model before it drops the previous one, so consecutive
    /// pieces have distinct addresses.
    end: Option<(usize, Integrand)>,
}

/// What [`Balance::summary`] reports.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct BalanceSummary {
    /// r_E at the last step, J.
    pub energy_end: f64,
    /// max |r_E| over the steps, J.
    pub energy_max: f64,
    /// S_E, J.
    pub energy_scale: f64,
    /// r_H at the last step, kg m²/s.
    pub momentum_end: f64,
    /// max |r_H| over the steps, kg m²/s.
    pub momentum_max: f64,
    /// S_H, kg m²/s.
    pub momentum_scale: f64,
    /// ∫ τ ω dt, J.
    pub work: f64,
    /// ∫ q̇ᵀ C q̇ dt, J.
    pub dissipated: f64,
    /// ∫ τ dt, N m s.
    pub impulse: f64,
    /// Steps accumulated.
    pub steps: u64,
    /// Time reached, s.
    pub t: f64,
}

impl BalanceSummary {
    /// (end, max) of |r_E| / S_E (0 when the scale is 0: a run that never moves).
    pub fn energy_relative(&self) -> (f64, f64) {
        relative(self.energy_end, self.energy_max, self.energy_scale)
    }

    /// (end, max) of |r_H| / S_H.
    pub fn momentum_relative(&self) -> (f64, f64) {
        relative(self.momentum_end, self.momentum_max, self.momentum_scale)
    }
}

fn relative(end: f64, max: f64, scale: f64) -> (f64, f64) {
    if scale > 0.0 {
        (end / scale, max / scale)
    } else {
        (end, max)
    }
}

/// A Gauss–Lobatto rule on [0, 1]: the weight of each end node and the interior nodes
/// with their weights.
struct Lobatto {
    end: f64,
    interior: &'static [(f64, f64)],
}

/// 3-point Lobatto (Simpson), exact for degree 3.
const LOBATTO3: Lobatto = Lobatto {
    end: 1.0 / 6.0,
    interior: &[(0.5, 4.0 / 6.0)],
};

/// 4-point Lobatto, exact for degree 5: interior nodes (1 ∓ 1/√5)/2.
const LOBATTO4: Lobatto = Lobatto {
    end: 1.0 / 12.0,
    interior: &[
        (0.5 - 0.223_606_797_749_978_97, 5.0 / 12.0),
        (0.5 + 0.223_606_797_749_978_97, 5.0 / 12.0),
    ],
};

/// The rule for the method `name` (see the module documentation).
fn rule(name: &str) -> &'static Lobatto {
    match name {
        "wilson-theta" | "newmark" | "hht" | "generalized-alpha" => &LOBATTO3,
        _ => &LOBATTO4,
    }
}

/// (τ, τ ω, q̇ᵀ C q̇) at one node.
type Integrand = (f64, f64, f64);

/// The damping matrix of `model`'s deformation rows, C = −∂f/∂u at q = 0, u = 0 with the
/// hub at rest, symmetrised (n × n column-major; the hub row and column of a free hub
/// zero). Zero for an undamped model.
pub fn damping_matrix(model: &dyn Model) -> Vec<f64> {
    let info = model.info();
    let n = info.dof();
    let rest = HubState {
        t: 0.0,
        omega: 0.0,
        omega_dot: 0.0,
        theta: 0.0,
    };
    let (q, u) = (vec![0.0; n], vec![0.0; n]);
    let mut du = vec![0.0; n * n];
    forcing_du(model, rest, &q, &u, &mut du);
    let skip = usize::from(info.motion == Motion::Free);
    let mut c = vec![0.0; n * n];
    for j in skip..n {
        for i in skip..n {
            c[i + j * n] = -0.5 * (du[i + j * n] + du[j + i * n]);
        }
    }
    c
}

impl Balance {
    /// Start at (t0, q0, u0) of `model` (the model integrated: with its hub torque), with
    /// the damping matrix `damping` ([`damping_matrix`] of the model without the torque).
    pub fn new(model: &dyn Model, damping: Vec<f64>, t0: f64, q0: &[f64], u0: &[f64]) -> Self {
        let n = q0.len();
        assert_eq!(damping.len(), n * n, "the damping matrix is n × n");
        let out = model.outputs(model.info().hub_at(t0), q0, u0);
        Balance {
            n,
            damping,
            e0: out.energy,
            h0: out.momentum,
            work: 0.0,
            work_abs: 0.0,
            dissipated: 0.0,
            impulse: 0.0,
            impulse_abs: 0.0,
            max_e: out.energy.abs(),
            max_h: out.momentum.abs(),
            last_r_e: 0.0,
            last_r_h: 0.0,
            max_r_e: 0.0,
            max_r_h: 0.0,
            t: t0,
            steps: 0,
            q: vec![0.0; n],
            u: vec![0.0; n],
            end: None,
        }
    }

    /// The damping matrix used.
    pub fn damping(&self) -> &[f64] {
        &self.damping
    }

    /// The outputs and (τ, τ ω, q̇ᵀ C q̇) at (t, q, u).
    fn integrand(&self, model: &dyn Model, t: f64, q: &[f64], u: &[f64]) -> (Outputs, Integrand) {
        let (out, tau) = outputs_and_torque_at(model, model.info().hub_at(t), q, u);
        let n = self.n;
        let mut p = 0.0;
        for j in 0..n {
            let col = &self.damping[j * n..(j + 1) * n];
            let cu: f64 = col.iter().zip(u).map(|(c, u)| c * u).sum();
            p += cu * u[j];
        }
        (out, (tau, tau * out.omega, p))
    }

    /// The integrand at the dense output's time t.
    fn integrand_at(
        &mut self,
        model: &dyn Model,
        integrator: &dyn Integrator,
        t: f64,
    ) -> Integrand {
        let (mut q, mut u) = (std::mem::take(&mut self.q), std::mem::take(&mut self.u));
        integrator.interpolate(t, &mut q, &mut u);
        let value = self.integrand(model, t, &q, &u).1;
        (self.q, self.u) = (q, u);
        value
    }

    fn add(&mut self, w: f64, (tau, power, dissipation): Integrand) {
        self.work += w * power;
        self.work_abs += w * power.abs();
        self.dissipated += w * dissipation;
        self.impulse += w * tau;
        self.impulse_abs += w * tau.abs();
    }

    /// Add the step the integrator has just taken (from the time of the previous call, or
    /// t0, to `integrator.t()`), `model` the model (or piece) it was taken on.
    pub fn step(&mut self, model: &dyn Model, integrator: &dyn Integrator) {
        let (a, b) = (self.t, integrator.t());
        let h = b - a;
        let key = std::ptr::from_ref(model).cast::<()>() as usize;
        let (out, end) = self.integrand(model, b, integrator.q(), integrator.u());
        if h > 0.0 {
            let rule = rule(integrator.name());
            let start = match self.end {
                Some((k, value)) if k == key => value,
                _ => self.integrand_at(model, integrator, a),
            };
            self.add(rule.end * h, start);
            for &(x, w) in rule.interior {
                let value = self.integrand_at(model, integrator, a + x * h);
                self.add(w * h, value);
            }
            self.add(rule.end * h, end);
        }
        self.end = Some((key, end));
        self.t = b;
        self.steps += 1;
        self.max_e = self.max_e.max(out.energy.abs());
        self.max_h = self.max_h.max(out.momentum.abs());
        self.last_r_e = out.energy - self.e0 - self.work + self.dissipated;
        self.last_r_h = out.momentum - self.h0 - self.impulse;
        // NaN (a model without τ_req) propagates instead of being dropped by max.
        self.max_r_e = if self.last_r_e.is_nan() || self.max_r_e.is_nan() {
            f64::NAN
        } else {
            self.max_r_e.max(self.last_r_e.abs())
        };
        self.max_r_h = if self.last_r_h.is_nan() || self.max_r_h.is_nan() {
            f64::NAN
        } else {
            self.max_r_h.max(self.last_r_h.abs())
        };
    }

    /// The residuals so far.
    pub fn summary(&self) -> BalanceSummary {
        BalanceSummary {
            energy_end: self.last_r_e,
            energy_max: self.max_r_e,
            energy_scale: self.max_e.max(self.work_abs).max(self.dissipated),
            momentum_end: self.last_r_h,
            momentum_max: self.max_r_h,
            momentum_scale: self.max_h.max(self.impulse_abs),
            work: self.work,
            dissipated: self.dissipated,
            impulse: self.impulse,
            steps: self.steps,
            t: self.t,
        }
    }
}
