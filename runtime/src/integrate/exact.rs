//! `exact-linear`: [`Radau5`] through the spin-up ramp, then the exact solution of the
//! constant linear system that remains: [`ExactLinear`].
//!
//! Why a method and not an automatic phase of the driver: the switch changes the numbers
//! a run produces (to the better, but visibly: the post-ramp error drops to rounding), and
//! the work-precision and stability campaigns compare methods by name. Making it a method
//! keeps every existing method's output byte for byte, lets `kanegen simulate --integrator
//! exact-linear` and `work-precision --methods exact-linear` choose it, and puts it on the
//! diagrams beside the methods it competes with.
//!
//! A prescribed spin-up with `info.linear && info.mass_constant` (every prescribed first- or
//! zero-order scene) has, once the ramp ends at T, the time-invariant equations
//! M u̇ = f₀ + K q + C u (K = ∂f/∂q, C = ∂f/∂u at the steady rate), i.e. y' = A y + b with
//! y = (q, u), A = [[0, I], [M⁻¹K, M⁻¹C]], b = (0, M⁻¹f₀). Its solution is
//! y(t) = y_p + Re Σ_k w_k e^{λ_k (t − T)} with the static deflection y_p = (−K⁻¹f₀, 0),
//! λ_k the eigenvalues of A and w_k the eigenvectors scaled by the modal coordinates of
//! y(T) − y_p: exact to rounding at any t, so the dense output is the solution itself and
//! the steps after T are as long as the end time allows (a step only ends to let the driver
//! check for divergence: at most a doubling of the fastest-growing mode per step).
//!
//! The eigenvalues come from the real Schur form of A (nalgebra), the eigenvectors from two
//! steps of inverse iteration per eigenvalue on the n × n quadratic eigenproblem (should
//! their residuals not be at rounding level: from the complex Schur form by back
//! substitution, twice the work), after scaling u by 1/ω_s (ω_s² = max |diag M⁻¹K|) so
//! that ‖A‖ ~ ω_max rather than ω_max² (the eigenvalues of the slow transverse modes then
//! carry an absolute error ~ε ω_max, not ~ε ω_max²). The decomposition is accepted only if
//! every eigenpair's residual and the reconstruction of y(T) are at rounding level;
//! otherwise — a defective or nearly defective A, a singular K (a zero frequency), a model
//! whose equations still change after T, a free hub, a nonlinear or varying-mass model —
//! the run simply continues with `radau5`, whose results it then reproduces exactly.
//!
//! The samples after T cost one complex product per mode for the phasors e^{λ_k τ} at
//! equally spaced times (see [`Phasors`]) and one axpy per mode over y = (q, u).

use nalgebra::{Complex, DMatrix, DVector};

use super::{IntegrateError, Integrator, Radau5, Settings, Stats, check_dims, invalid};
use crate::{Model, Motion};

type C64 = Complex<f64>;

/// Samples between two direct evaluations of the phasors e^{λ τ} (see [`Phasors`]).
const REANCHOR: usize = 32;

/// The phasors e^{λ_k τ} of the last evaluation, reused for the next one.
///
/// Dense output asks for equally spaced times (t0 + j·dt, each rounded), so after two
/// gaps of (nearly) the same δ the next phasors are the last ones times e^{λ δ}: one
/// complex product per mode instead of an exp and a sin_cos of a large argument. A gap d
/// that differs from δ by rounding is taken exactly to first order, e^{λ d} =
/// e^{λ δ} (1 + λ (d − δ)), allowed only while max |λ (d − δ)| ≤ 1e-8, so the neglected
/// term is below 5e-17, under the rounding of the products. Every [`REANCHOR`] samples,
/// and on any other gap, the phasors are evaluated directly: the recurrence adds at most a
/// few ε per sample, ≤ ~100 ε relative over a run of [`REANCHOR`], against the ε|λ|τ
/// that rounding τ itself costs a direct evaluation.
#[derive(Default)]
struct Phasors {
    /// τ of `z`, or `None` before the first evaluation.
    tau: Option<f64>,
    /// e^{λ_k τ}.
    z: Vec<C64>,
    /// The gap of the last evaluation (τ minus the τ before it).
    gap: f64,
    /// δ and e^{λ_k δ} of the recurrence, once computed.
    step: Option<(f64, Vec<C64>)>,
    /// Samples since the last direct evaluation.
    since: usize,
    /// Scratch for y = (q, u).
    y: Vec<f64>,
}

/// The modal form of the solution after the ramp (see the module documentation).
struct Modal {
    /// Time the modal coordinates refer to (the end of the ramp).
    t_start: f64,
    /// Eigenvalues λ_k of A, one of each conjugate pair.
    lambda: Vec<C64>,
    /// max_k |λ_k|.
    lambda_max: f64,
    /// Re and Im of w_ik = V_ik c_k (doubled for a pair), column-major 2n × (kept λ)
    /// (rows: q then u), stored apart so that a sample is two contiguous axpys per mode.
    wr: Vec<f64>,
    wi: Vec<f64>,
    /// Static solution y_p = (−K⁻¹f₀, 0).
    yp: Vec<f64>,
    /// Largest real part of the eigenvalues (growth of the fastest-growing mode).
    growth: f64,
    /// The phasors of the last sample (`eval` takes `&self`, as `interpolate` does).
    phasors: std::cell::RefCell<Phasors>,
}

/// y += Re Σ_k w_k z_k, w column-major m × K (Re and Im apart). A function of its own so
/// that the slices are noalias arguments (4 % fewer instructions per sample than inline).
#[inline(never)]
fn modal_sum(y: &mut [f64], z: &[C64], wr: &[f64], wi: &[f64]) {
    let m = y.len();
    for ((z, wr), wi) in z.iter().zip(wr.chunks_exact(m)).zip(wi.chunks_exact(m)) {
        let (er, ei) = (z.re, z.im);
        for ((y, a), b) in y.iter_mut().zip(wr).zip(wi) {
            *y += a * er - b * ei;
        }
    }
}

fn exp_all(lambda: &[C64], tau: f64, z: &mut Vec<C64>) {
    z.clear();
    z.extend(lambda.iter().map(|l| {
        let (s, c) = (l.im * tau).sin_cos();
        let r = (l.re * tau).exp();
        C64::new(r * c, r * s)
    }));
}

impl Modal {
    /// Bring the phasors to τ (see [`Phasors`]).
    fn advance(&self, p: &mut Phasors, tau: f64) {
        let Some(prev) = p.tau else {
            exp_all(&self.lambda, tau, &mut p.z);
            p.tau = Some(tau);
            return;
        };
        let d = tau - prev;
        let near = |a: f64, b: f64| self.lambda_max * (a - b).abs() <= 1e-8;
        let reuse = p.since + 1 < REANCHOR && d != 0.0;
        match &p.step {
            Some((delta, e)) if reuse && near(d, *delta) => {
                let dd = d - delta;
                for ((z, e), l) in p.z.iter_mut().zip(e).zip(&self.lambda) {
                    *z *= e * (C64::new(1.0, 0.0) + l * dd);
                }
                p.since += 1;
            }
            _ => {
                exp_all(&self.lambda, tau, &mut p.z);
                p.since = 0;
                if d != 0.0 && near(d, p.gap) {
                    let mut e = Vec::with_capacity(self.lambda.len());
                    exp_all(&self.lambda, d, &mut e);
                    p.step = Some((d, e));
                }
            }
        }
        p.gap = d;
        p.tau = Some(tau);
    }

    /// (q, u)(t) into `q` and `u` (length n each).
    fn eval(&self, t: f64, q: &mut [f64], u: &mut [f64]) {
        let n = q.len();
        let mut guard = self.phasors.borrow_mut();
        let p = &mut *guard;
        self.advance(p, t - self.t_start);
        let m = self.yp.len();
        p.y.clear();
        p.y.extend_from_slice(&self.yp);
        let y = &mut p.y[..m];
        modal_sum(y, &p.z, &self.wr, &self.wi);
        q.copy_from_slice(&y[..n]);
        u.copy_from_slice(&y[n..]);
    }
}

/// Radau5 on the ramp, exact propagation after it (see the module documentation).
pub struct ExactLinear {
    radau: Radau5,
    max_step: f64,
    n: usize,
    /// End of the ramp, when the scene qualifies (prescribed spin-up, linear, constant M).
    ramp_end: Option<f64>,
    modal: Option<Modal>,
    /// The decomposition was tried and refused: radau5 to the end.
    refused: bool,
    /// The last step was an exact one (interpolate with the modal form).
    exact_last: bool,
    t: f64,
    t_prev: f64,
    y: Vec<f64>,
    exact_steps: usize,
    extra: Stats,
}

impl ExactLinear {
    /// From `settings`: `rtol`, `atol`, `controller`, `initial_step`, `max_step`,
    /// `min_step_rel` configure the `radau5` ramp phase; `max_step` also caps the exact steps.
    ///
    /// # Errors
    /// [`IntegrateError::InvalidSetting`] for an out-of-range setting.
    ///
    /// # Example
    /// ```
    /// use kanegen_runtime::integrate::{ExactLinear, Integrator, Settings};
    /// let e = ExactLinear::new(&Settings::default())?;
    /// assert_eq!(e.name(), "exact-linear");
    /// # Ok::<(), kanegen_runtime::integrate::IntegrateError>(())
    /// ```
    pub fn new(settings: &Settings) -> Result<Self, IntegrateError> {
        let radau = Radau5::adaptive(settings)?;
        let max_step = settings.max_step.unwrap_or(f64::INFINITY);
        if max_step.is_nan() || max_step <= 0.0 {
            return invalid("max_step", max_step, "> 0");
        }
        Ok(ExactLinear {
            radau,
            max_step,
            n: 0,
            ramp_end: None,
            modal: None,
            refused: false,
            exact_last: false,
            t: 0.0,
            t_prev: 0.0,
            y: Vec::new(),
            exact_steps: 0,
            extra: Stats::default(),
        })
    }

    /// True once the run propagates exactly (after the ramp, decomposition accepted).
    pub fn is_exact(&self) -> bool {
        self.modal.is_some()
    }

    /// Try to build the modal form at (t, y) = the radau state at the end of the ramp.
    fn switch(&mut self, model: &dyn Model, t_stop: f64) {
        let n = self.n;
        let (t, q, u) = (self.radau.t(), self.radau.q(), self.radau.u());
        let y0 = [q, u].concat();
        self.extra.jac_evals += 3;
        self.extra.rhs_evals += 3;
        self.extra.mass_evals += 3;
        self.extra.factorizations += 3;
        match decompose(model, n, t, &y0, t_stop) {
            Some(modal) => {
                self.t = t;
                self.t_prev = t;
                self.y = y0;
                self.modal = Some(modal);
            }
            None => self.refused = true,
        }
    }
}

/// The matrices (M, f₀, K, C) of the model at time t, evaluated at q = u = 0.
fn matrices(model: &dyn Model, n: usize, t: f64) -> [Vec<f64>; 4] {
    let z = vec![0.0; n];
    let (mut m, mut f, mut k, mut c) = (
        vec![0.0; n * n],
        vec![0.0; n],
        vec![0.0; n * n],
        vec![0.0; n * n],
    );
    model.evaluate_all(
        model.info().hub_at(t),
        &z,
        &z,
        &mut m,
        &mut f,
        &mut k,
        &mut c,
    );
    [m, f, k, c]
}

fn same(a: &[f64], b: &[f64]) -> bool {
    let scale = a.iter().fold(0.0f64, |s, x| s.max(x.abs())).max(1e-300);
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-13 * scale)
}

/// The modal form of y' = A y + b from (t, y0), or `None` when it is not trustworthy.
fn decompose(model: &dyn Model, n: usize, t: f64, y0: &[f64], t_stop: f64) -> Option<Modal> {
    let mats = matrices(model, n, t);
    // The equations must not change after t (checked at the end and half-way).
    for later in [t + 0.5 * (t_stop - t), t_stop] {
        let other = matrices(model, n, later);
        if !mats.iter().zip(&other).all(|(a, b)| same(a, b)) {
            return None;
        }
    }
    let [m, f0, k, c] = mats;
    let m = DMatrix::from_column_slice(n, n, &m);
    let k = DMatrix::from_column_slice(n, n, &k);
    let c = DMatrix::from_column_slice(n, n, &c);
    let f0 = DVector::from_column_slice(&f0);
    let lu = m.lu();
    let mk = lu.solve(&k)?;
    let mc = lu.solve(&c)?;
    let qp = -k.lu().solve(&f0)?;
    if !qp.iter().all(|x| x.is_finite()) {
        return None;
    }
    // Balanced first-order matrix: x = (q, u/ω_s).
    let ws = (0..n)
        .map(|i| mk[(i, i)].abs())
        .fold(0.0f64, f64::max)
        .sqrt()
        .max(1e-300);
    let n2 = 2 * n;
    let mut a = DMatrix::<f64>::zeros(n2, n2);
    for i in 0..n {
        a[(i, n + i)] = ws;
        for j in 0..n {
            a[(n + i, j)] = mk[(i, j)] / ws;
            a[(n + i, n + j)] = mc[(i, j)];
        }
    }
    let norm = a.iter().fold(0.0f64, |s, x| s.max(x.abs()));
    if !norm.is_finite() || norm == 0.0 {
        return None;
    }
    let ac = a.map(|x| C64::new(x, 0.0));
    // Eigenpairs at rounding level: the fast way (real Schur, inverse iteration), else the
    // complex Schur form.
    let residuals_ok = |(lambda, v): &(Vec<C64>, DMatrix<C64>)| {
        let av = &ac * v;
        lambda.iter().enumerate().all(|(kk, l)| {
            let r = (av.column(kk) - v.column(kk) * *l).norm();
            r <= 1e-10 * norm
        })
    };
    let (lambda, v) = eigen_real_schur(&a, &mk, &mc, ws)
        .filter(residuals_ok)
        .or_else(|| eigen_complex_schur(&ac, norm).filter(residuals_ok))?;
    // Modal coordinates of x(t) − x_p.
    let mut d0 = DVector::<C64>::zeros(n2);
    for i in 0..n {
        d0[i] = C64::new(y0[i] - qp[i], 0.0);
        d0[n + i] = C64::new(y0[n + i] / ws, 0.0);
    }
    let coeffs = v.clone().lu().solve(&d0)?;
    let back = &v * &coeffs;
    let scale = d0.camax().max(f64::MIN_POSITIVE);
    let miss = (back - &d0).camax();
    if miss.is_nan() || miss > 1e-9 * scale || !coeffs.iter().all(|z| z.re.is_finite()) {
        return None;
    }
    // A is real: its eigenvalues come in conjugate pairs whose terms are conjugate, so
    // keep one of each pair, doubled (the real eigenvalues once); half the work per sample.
    let thr = 1e-9 * norm;
    let upper = lambda.iter().filter(|l| l.im > thr).count();
    let lower = lambda.iter().filter(|l| l.im < -thr).count();
    if upper != lower {
        return None;
    }
    let (mut kept, mut wr, mut wi) = (Vec::new(), Vec::new(), Vec::new());
    for (kk, l) in lambda.iter().enumerate() {
        let weight = if l.im > thr {
            2.0
        } else if l.im < -thr {
            continue;
        } else {
            1.0
        };
        kept.push(*l);
        for i in 0..n2 {
            let unscale = if i < n { 1.0 } else { ws };
            let w = v[(i, kk)] * coeffs[kk] * (weight * unscale);
            wr.push(w.re);
            wi.push(w.im);
        }
    }
    let mut yp = vec![0.0; n2];
    yp[..n].copy_from_slice(qp.as_slice());
    let lambda = kept;
    let growth = lambda.iter().fold(f64::NEG_INFINITY, |g, l| g.max(l.re));
    let lambda_max = lambda.iter().fold(0.0f64, |s, l| s.max(l.norm()));
    let modal = Modal {
        t_start: t,
        lambda,
        lambda_max,
        wr,
        wi,
        yp,
        growth,
        phasors: Default::default(),
    };
    // The paired form must give back y(t).
    let (mut q, mut u) = (vec![0.0; n], vec![0.0; n]);
    modal.eval(t, &mut q, &mut u);
    let y_scale = y0.iter().fold(f64::MIN_POSITIVE, |s, x| s.max(x.abs()));
    let ok = q
        .iter()
        .chain(&u)
        .zip(y0)
        .all(|(a, b)| (a - b).abs() <= 1e-9 * y_scale);
    ok.then_some(modal)
}

/// Unit eigenvectors of the balanced A (columns) and its eigenvalues, from the complex Schur
/// form: eigenvectors of the triangular T by back substitution, then V = Q X.
fn eigen_complex_schur(ac: &DMatrix<C64>, norm: f64) -> Option<(Vec<C64>, DMatrix<C64>)> {
    let n2 = ac.nrows();
    let (qs, ts) = nalgebra::Schur::try_new(ac.clone(), 1e-15, 10_000)?.unpack();
    let mut x = DMatrix::<C64>::zeros(n2, n2);
    let tiny = f64::EPSILON * norm;
    for kk in 0..n2 {
        let lk = ts[(kk, kk)];
        x[(kk, kk)] = C64::new(1.0, 0.0);
        for j in (0..kk).rev() {
            let mut s = C64::new(0.0, 0.0);
            for l in j + 1..=kk {
                s += ts[(j, l)] * x[(l, kk)];
            }
            let mut d = ts[(j, j)] - lk;
            if d.norm() < tiny {
                d = C64::new(tiny, 0.0);
            }
            x[(j, kk)] = -s / d;
        }
    }
    let mut v = qs * x;
    normalize_columns(&mut v)?;
    Some(((0..n2).map(|i| ts[(i, i)]).collect(), v))
}

/// The same from the real Schur form (eigenvalues only, a third of the complex form's
/// work) and, per eigenvalue λ, two steps of inverse iteration on the n × n quadratic
/// (λ² I − λ M⁻¹C − M⁻¹K) x = 0 that the eigenvectors (x, λ x / ω_s) of the balanced A
/// satisfy. `None` when a solve fails; the caller checks the residuals either way.
fn eigen_real_schur(
    a: &DMatrix<f64>,
    mk: &DMatrix<f64>,
    mc: &DMatrix<f64>,
    ws: f64,
) -> Option<(Vec<C64>, DMatrix<C64>)> {
    let (n, n2) = (mk.nrows(), a.nrows());
    let lambda: Vec<C64> = nalgebra::Schur::try_new(a.clone(), 1e-15, 10_000)?
        .complex_eigenvalues()
        .iter()
        .copied()
        .collect();
    let mut v = DMatrix::<C64>::zeros(n2, n2);
    for (kk, &l) in lambda.iter().enumerate() {
        let p = DMatrix::<C64>::from_fn(n, n, |i, j| {
            let diag = if i == j { l * l } else { C64::new(0.0, 0.0) };
            diag - l * mc[(i, j)] - C64::new(mk[(i, j)], 0.0)
        });
        let lu = p.lu();
        // A start with no special direction, then two inverse-iteration steps.
        let mut x = DVector::<C64>::from_fn(n, |i, _| C64::new(1.0 + 0.3 * (i as f64).sin(), 0.0));
        for _ in 0..2 {
            x = lu.solve(&x)?;
            let nrm = x.norm();
            if !(nrm.is_finite() && nrm > 0.0) {
                return None;
            }
            x /= C64::new(nrm, 0.0);
        }
        for i in 0..n {
            v[(i, kk)] = x[i];
            v[(n + i, kk)] = l * x[i] / ws;
        }
    }
    normalize_columns(&mut v)?;
    Some((lambda, v))
}

fn normalize_columns(v: &mut DMatrix<C64>) -> Option<()> {
    for mut col in v.column_iter_mut() {
        let nrm = col.norm();
        if !(nrm.is_finite() && nrm > 0.0) {
            return None;
        }
        col /= C64::new(nrm, 0.0);
    }
    Some(())
}

impl Integrator for ExactLinear {
    fn name(&self) -> &'static str {
        "exact-linear"
    }

    fn init(
        &mut self,
        model: &dyn Model,
        t0: f64,
        q0: &[f64],
        u0: &[f64],
    ) -> Result<(), IntegrateError> {
        let info = model.info();
        check_dims(info, q0, u0)?;
        self.n = info.dof();
        self.radau.init(model, t0, q0, u0)?;
        self.ramp_end = match info.motion {
            Motion::SpinUp { ramp_time, .. } if info.linear && info.mass_constant => {
                Some(ramp_time)
            }
            _ => None,
        };
        self.modal = None;
        self.refused = false;
        self.exact_last = false;
        self.t = t0;
        self.t_prev = t0;
        self.y = [q0, u0].concat();
        self.exact_steps = 0;
        self.extra = Stats::default();
        Ok(())
    }

    fn step(&mut self, model: &dyn Model, t_stop: f64) -> Result<(), IntegrateError> {
        if let Some(ramp) = self.ramp_end
            && self.modal.is_none()
            && !self.refused
            && self.radau.t() >= ramp
            && t_stop > self.radau.t()
        {
            self.switch(model, t_stop);
        }
        let Some(modal) = &self.modal else {
            let stop = match self.ramp_end {
                Some(ramp) if !self.refused && self.radau.t() < ramp => t_stop.min(ramp),
                _ => t_stop,
            };
            self.exact_last = false;
            return self.radau.step(model, stop);
        };
        if t_stop <= self.t {
            return Err(IntegrateError::InvalidSetting {
                name: "t_stop",
                value: t_stop,
                requirement: "beyond the current time",
            });
        }
        let mut h = (t_stop - self.t).min(self.max_step);
        if modal.growth > 0.0 {
            h = h.min(std::f64::consts::LN_2 / modal.growth);
        }
        let t_new = if h >= t_stop - self.t {
            t_stop
        } else {
            self.t + h
        };
        let (q, u) = self.y.split_at_mut(self.n);
        modal.eval(t_new, q, u);
        if !self.y.iter().all(|x| x.is_finite()) {
            return Err(IntegrateError::NonFinite { t: t_new });
        }
        self.t_prev = self.t;
        self.t = t_new;
        self.exact_steps += 1;
        self.exact_last = true;
        Ok(())
    }

    fn t(&self) -> f64 {
        if self.modal.is_some() {
            self.t
        } else {
            self.radau.t()
        }
    }

    fn q(&self) -> &[f64] {
        if self.modal.is_some() {
            &self.y[..self.n]
        } else {
            self.radau.q()
        }
    }

    fn u(&self) -> &[f64] {
        if self.modal.is_some() {
            &self.y[self.n..]
        } else {
            self.radau.u()
        }
    }

    fn last_step(&self) -> f64 {
        if self.exact_last {
            self.t - self.t_prev
        } else {
            self.radau.last_step()
        }
    }

    fn interpolate(&self, t: f64, q: &mut [f64], u: &mut [f64]) {
        match &self.modal {
            Some(modal) if self.exact_last => modal.eval(t, q, u),
            _ => self.radau.interpolate(t, q, u),
        }
    }

    fn stats(&self) -> Stats {
        let mut s = self.radau.stats();
        s.steps += self.exact_steps;
        s.rhs_evals += self.extra.rhs_evals;
        s.jac_evals += self.extra.jac_evals;
        s.mass_evals += self.extra.mass_evals;
        s.factorizations += self.extra.factorizations;
        s
    }

    fn stability_polynomial(&self) -> Option<&[f64]> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A modal form with a slow, a stiff, a growing and a real mode (n = 2, m = 4).
    fn modal(stiff: f64) -> Modal {
        let lambda = vec![
            C64::new(-0.01, 3.0),
            C64::new(0.0, stiff),
            C64::new(0.02, 40.0),
            C64::new(-5.0, 0.0),
        ];
        let m = 4;
        let wr: Vec<f64> = (0..m * lambda.len())
            .map(|i| (i as f64 * 0.37).sin())
            .collect();
        let wi: Vec<f64> = (0..m * lambda.len())
            .map(|i| (i as f64 * 0.91).cos())
            .collect();
        Modal {
            t_start: 5.0,
            lambda_max: stiff.max(40.0),
            lambda,
            wr,
            wi,
            yp: vec![0.1, -0.2, 0.0, 0.0],
            growth: 0.02,
            phasors: Default::default(),
        }
    }

    /// The recurrence over equally spaced (rounded) times, with re-anchoring, a jump back
    /// and an irregular gap, agrees with a direct evaluation at every sample to rounding:
    /// that of the direct evaluation's phase argument, ε |λ| τ (τ ≤ 15 here).
    #[test]
    fn phasor_recurrence_matches_direct_evaluation() {
        for stiff in [60.0, 2.4e4] {
            let worst = recurrence_against_direct(stiff);
            assert!(
                worst < 4.0 * f64::EPSILON * stiff * 15.0,
                "{stiff}: {worst:e}"
            );
        }
    }

    fn recurrence_against_direct(stiff: f64) -> f64 {
        let (a, direct) = (modal(stiff), modal(stiff));
        let (mut q, mut u, mut qd, mut ud) = ([0.0; 2], [0.0; 2], [0.0; 2], [0.0; 2]);
        let mut times: Vec<f64> = (500..=2000).map(|k| k as f64 * 0.01).collect();
        times.extend([7.3, 7.31, 7.3137, 19.0]);
        let mut worst = 0.0f64;
        for t in times {
            a.eval(t, &mut q, &mut u);
            *direct.phasors.borrow_mut() = Phasors::default();
            direct.eval(t, &mut qd, &mut ud);
            let scale = qd.iter().chain(&ud).fold(1.0f64, |s, x| s.max(x.abs()));
            for (x, y) in q.iter().chain(&u).zip(qd.iter().chain(&ud)) {
                worst = worst.max((x - y).abs() / scale);
            }
        }
        assert!(a.phasors.borrow().step.is_some());
        eprintln!("|λ| ≤ {stiff}: {worst:e}");
        worst
    }
}
