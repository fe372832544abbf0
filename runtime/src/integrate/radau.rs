//! Radau IIA of order 5 (three stages), adaptive, for stiff problems: [`Radau5`].
//!
//! Why Radau IIA rather than an ESDIRK or BDF: the scenes are stiff because of stretch
//! modes at 1e4–1e5 rad/s that carry almost no energy, beside the transverse modes that
//! matter. Radau IIA is L-stable (the unresolved stretch modes are damped, not left ringing
//! as with the trapezoidal rule or A-stable-only methods), one-step (restarts after the
//! spin-up ramp's kink cost nothing, unlike a BDF's order ramp-up), of order 5 with stage
//! order 3 (an ESDIRK of similar cost is order 3–4), and its linear algebra is two
//! factorizations per Jacobian, reused over many steps.
//!
//! The method follows Hairer & Wanner's `radau5` (*Solving ODEs II*, §IV.8): simplified
//! Newton on the stage increments transformed by T so that the 3-stage system splits into
//! one real and one complex linear system with matrices (γ/h) I − J and ((α + iβ)/h) I − J;
//! the embedded third-order error estimate filtered through ((γ/h) I − J)⁻¹; starting
//! values extrapolated from the last collocation polynomial; the Jacobian kept while Newton
//! converges fast (θ ≤ 0.001) and the factorizations kept while h changes by less than
//! 20 %. Hairer's tolerance transformation is
//! used: the error is measured against rtol' = 0.1 rtol^(2/3) (atol scaled alike), which
//! makes the achieved error follow the requested rtol.
//!
//! Two departures exploit the structure of M(t, q) u̇ = f, q̇ = u. The Jacobian of
//! y' = F(y) = (u, M⁻¹f) is J = [[0, I], [M⁻¹K, M⁻¹f_u]] with K = ∂f/∂q − ∂(M a)/∂q, so each
//! system σ I − J (σ = γ/h real or (α + iβ)/h complex) reduces exactly to the n × n system
//! (σ² M − σ f_u − K) x = M (r₂ + σ r₁) − f_u r₁, y = σ x − r₁ — half the dimension and no
//! M⁻¹ in the matrix (the structure of Hairer's `M1 = N/2` option). The step-size
//! controller is the one shared by every adaptive method ([`StepController`], in its
//! predictive mode after Gustafsson, and with Hairer's safety factor
//! 0.9 (1 + 2 NIT)/(newt + 2 NIT), lower after more Newton iterations). The dense output is
//! the quintic Hermite interpolant of q through (q, u, a) at both ends of the step (u its
//! derivative), of the method's order, rather than the collocation polynomial of stage
//! order 3. The small LU factorizations (real and complex) are plain loops, and the
//! right-hand sides of the reduced systems use only the nonzeros of M and f_u (a modal
//! mass is often diagonal).
//!
//! `fixed` mode (constant h, no error control) exists for convergence studies; Newton
//! failures are then errors rather than step reductions.
//!
//! When `info.linear && info.mass_constant` the stage equations are affine in the stages,
//! and when the Jacobian is also unchanged from the last step start (bitwise: a spin-up
//! past its ramp) one Newton iteration solves them exactly, so none is repeated and no
//! convergence test is made ("linear problems skip Newton").

use nalgebra::{Complex, ComplexField};

use super::controller::{StepController, StepDecision};
use super::radau_linalg::{DenseLu, Jacobian, reduced_solve};
use super::{
    FirstOrder, IntegrateError, Integrator, Settings, Stats, Track, check_dims, invalid,
    require_positive,
};
use crate::Model;

type C64 = Complex<f64>;

/// The Radau IIA (order 5) coefficients: nodes, the transformation T and its inverse
/// (T⁻¹ A⁻¹ T = diag(γ, [[α, −β], [β, α]])), the error-estimate weights.
// The digits as published with `radau5`, rounded by the compiler.
#[allow(clippy::excessive_precision)]
pub mod coefficients {
    /// √6.
    const SQ6: f64 = 2.449_489_742_783_178;
    /// Node c₁ = (4 − √6)/10.
    pub const C1: f64 = (4.0 - SQ6) / 10.0;
    /// Node c₂ = (4 + √6)/10.
    pub const C2: f64 = (4.0 + SQ6) / 10.0;
    /// The Butcher matrix A (row-major).
    pub const A: [[f64; 3]; 3] = [
        [
            (88.0 - 7.0 * SQ6) / 360.0,
            (296.0 - 169.0 * SQ6) / 1800.0,
            (-2.0 + 3.0 * SQ6) / 225.0,
        ],
        [
            (296.0 + 169.0 * SQ6) / 1800.0,
            (88.0 + 7.0 * SQ6) / 360.0,
            (-2.0 - 3.0 * SQ6) / 225.0,
        ],
        [(16.0 - SQ6) / 36.0, (16.0 + SQ6) / 36.0, 1.0 / 9.0],
    ];
    /// T (row-major), from Hairer's `radau5`.
    pub const T: [[f64; 3]; 3] = [
        [
            9.123_239_487_089_294_279_2e-2,
            -0.141_255_295_020_954_208_43,
            -3.002_919_410_514_742_449_2e-2,
        ],
        [
            0.241_717_932_707_107_018_96,
            0.204_129_352_293_799_931_99,
            0.382_942_112_757_261_937_79,
        ],
        [0.966_048_182_615_092_936_19, 1.0, 0.0],
    ];
    /// T⁻¹ (row-major), from Hairer's `radau5`.
    pub const TI: [[f64; 3]; 3] = [
        [
            4.325_579_890_063_155_351_0,
            0.339_199_251_815_809_869_54,
            0.541_770_539_935_874_871_19,
        ],
        [
            -4.178_718_591_551_904_727_3,
            -0.327_682_820_761_062_387_08,
            0.476_623_554_500_550_451_96,
        ],
        [
            -0.502_872_634_945_786_875_95,
            2.571_926_949_855_605_429_2,
            -0.596_039_204_828_224_924_97,
        ],
    ];
    /// Error-estimate weights d_i (Hairer's DD1–DD3).
    pub const DD: [f64; 3] = [
        -(13.0 + 7.0 * SQ6) / 3.0,
        (-13.0 + 7.0 * SQ6) / 3.0,
        -1.0 / 3.0,
    ];

    /// (γ, α, β): the real eigenvalue γ of A⁻¹ and its complex pair α ± iβ.
    pub fn eigenvalues() -> (f64, f64, f64) {
        let (c81, c9) = (81f64.cbrt(), 9f64.cbrt());
        let u1 = (6.0 + c81 - c9) / 30.0;
        let alph = (12.0 - c81 + c9) / 60.0;
        let beta = (c81 + c9) * 3f64.sqrt() / 60.0;
        let cno = alph * alph + beta * beta;
        (1.0 / u1, alph / cno, beta / cno)
    }
}

use coefficients::{C1, C2, DD, T, TI};

/// Newton iterations per step (Hairer's NIT).
const NIT: usize = 7;
/// Keep the Jacobian while the Newton contraction θ stays below this (Hairer's THET).
pub(super) const THET: f64 = 0.001;
/// Keep the factorizations while h_new/h ∈ [QUOT1, QUOT2].
const QUOT1: f64 = 1.0;
const QUOT2: f64 = 1.2;
pub(super) const UROUND: f64 = 1e-16;

/// Fixed or adaptive stepping (shared with [`super::Radau9`]).
#[derive(Clone, Debug)]
pub(super) enum Stepping {
    Fixed {
        h: f64,
    },
    Adaptive {
        controller: StepController,
        initial_step: Option<f64>,
        max_step: f64,
        min_step_rel: f64,
        h: f64,
    },
}

/// Hairer's starting step heuristic for a method of order `order`: from ‖f(y0)‖ and a
/// difference quotient of f along one explicit Euler step (norms weighted by `scal`). Used
/// by [`Radau5`] and [`super::Radau9`]; `y_stage` is work space.
pub(super) fn initial_step(
    rhs: &mut FirstOrder,
    model: &dyn Model,
    (t0, y0, f0): (f64, &[f64], &[f64]),
    scal: &[f64],
    y_stage: &mut [f64],
    (order, max_step): (f64, f64),
) -> Result<f64, IntegrateError> {
    let norm2 = |v: &[f64]| -> f64 {
        (v.iter()
            .zip(scal)
            .map(|(v, s)| (v / s).powi(2))
            .sum::<f64>()
            / v.len() as f64)
            .sqrt()
    };
    let (dnf, dny) = (norm2(f0), norm2(y0));
    let h = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        0.01 * dny / dnf
    }
    .min(max_step);
    for (s, (y, f)) in y_stage.iter_mut().zip(y0.iter().zip(f0)) {
        *s = y + h * f;
    }
    let mut f1 = vec![0.0; y0.len()];
    match rhs.eval(model, t0 + h, y_stage, &mut f1) {
        Ok(()) => {}
        Err(IntegrateError::NonFinite { .. }) => return Ok(h * 1e-3),
        Err(e) => return Err(e),
    }
    let diff: Vec<f64> = f1.iter().zip(f0).map(|(a, b)| a - b).collect();
    let der2 = norm2(&diff) / h;
    let der12 = der2.max(dnf);
    let h1 = if der12 <= 1e-15 {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(1.0 / order)
    };
    Ok((100.0 * h).min(h1).min(max_step))
}

impl Stepping {
    /// Hairer's decision on a step of size h whose Newton iteration converged (with
    /// `newton` = (iterations taken, the method's NIT)) and whose error estimate is `err`:
    /// the controller with the safety factor 0.9 (1 + 2 NIT)/(newt + 2 NIT), lower after
    /// more Newton iterations, and a rejected first step retried ten times smaller. Fixed
    /// stepping accepts every step.
    pub(super) fn decide(
        &mut self,
        h: f64,
        err: f64,
        (newt, nit): (usize, usize),
        first: bool,
    ) -> StepDecision {
        match self {
            Stepping::Fixed { .. } => StepDecision::Accept { next: h },
            Stepping::Adaptive { controller, .. } => {
                let safety = 0.9 * (1.0 + 2.0 * nit as f64) / (newt as f64 + 2.0 * nit as f64);
                let d = controller.decide_with_safety(h, err, safety);
                if first && matches!(d, StepDecision::Reject { .. }) {
                    StepDecision::Reject { retry: 0.1 * h }
                } else {
                    d
                }
            }
        }
    }

    /// After an accepted step of size h for which the controller proposes `next`: h is kept
    /// while the Jacobian is and next/h ∈ [QUOT1, QUOT2] (the factorizations stay valid).
    pub(super) fn accepted(&mut self, h: f64, next: f64, keep_jacobian: bool) {
        if let Stepping::Adaptive { h: h_next, .. } = self {
            let qt = next / h;
            *h_next = if keep_jacobian && (QUOT1..=QUOT2).contains(&qt) {
                h
            } else {
                next
            };
        }
    }

    /// After a rejected or failed attempt: the step to try next (adaptive stepping).
    pub(super) fn retry(&mut self, h_new: f64) {
        if let Stepping::Adaptive { h, .. } = self {
            *h = h_new;
        }
    }
}

/// The two factorizations of the reduced systems for one (h, Jacobian version).
struct Factors {
    h: f64,
    version: u64,
    real: DenseLu<f64>,
    complex: DenseLu<C64>,
}

/// Why a Newton attempt gave up.
pub(super) enum NewtonOutcome {
    Converged,
    /// Converging too slowly for this h: retry with h × factor.
    Shrink(f64),
    /// Diverging or too many iterations: retry with h / 2.
    Failed {
        increment: f64,
    },
}

/// Hairer's watch over the simplified Newton iteration of a step (shared with
/// [`super::Radau9`]): the contraction θ of the last iterates, faccon = θ/(1 − θ) carried
/// from step to step, and the stopping tolerance fnewt.
#[derive(Clone, Debug)]
pub(super) struct Contraction {
    /// Stop when faccon·‖ΔW‖ ≤ fnewt.
    pub(super) fnewt: f64,
    faccon: f64,
    /// The last contraction estimate (the Jacobian is kept while it stays below THET).
    pub(super) theta: f64,
    dynold: f64,
    thqold: f64,
    /// Iterations allowed (Hairer's NIT).
    nit: usize,
}

impl Contraction {
    /// Before the first step.
    pub(super) fn new(fnewt: f64, nit: usize) -> Self {
        Contraction {
            fnewt,
            faccon: 1.0,
            theta: THET,
            dynold: 0.0,
            thqold: 0.0,
            nit,
        }
    }

    /// At the start of a step's iteration.
    pub(super) fn start(&mut self) {
        self.faccon = self.faccon.max(UROUND).powf(0.8);
        self.theta = THET;
        (self.dynold, self.thqold) = (0.0, 0.0);
    }

    /// After iterate `newt` (from 1), whose finite scaled increment norm is `dyno`, before
    /// the increment is applied: the outcome when the iteration stops there — diverging
    /// (θ ≥ 0.99), or (`adaptive`) converging too slowly for this h. `exact`: one exact
    /// iteration, nothing to estimate.
    pub(super) fn check(
        &mut self,
        newt: usize,
        dyno: f64,
        exact: bool,
        adaptive: bool,
    ) -> Option<NewtonOutcome> {
        if newt > 1 && !exact {
            let thq = dyno / self.dynold;
            self.theta = if newt == 2 {
                thq
            } else {
                (thq * self.thqold).sqrt()
            };
            self.thqold = thq;
            if self.theta < 0.99 {
                self.faccon = self.theta / (1.0 - self.theta);
                // Hairer's NIT − 1 − NEWT: −1 at the last iterate.
                let left = self.nit as i32 - 1 - newt as i32;
                let dyth = self.faccon * dyno * self.theta.powi(left) / self.fnewt;
                if dyth >= 1.0 && adaptive {
                    let qnewt = dyth.clamp(1e-4, 20.0);
                    let hhfac = 0.8 * qnewt.powf(-1.0 / (4.0 + f64::from(left)));
                    return Some(NewtonOutcome::Shrink(hhfac));
                }
            } else {
                return Some(NewtonOutcome::Failed { increment: dyno });
            }
        }
        self.dynold = dyno.max(UROUND);
        None
    }

    /// After the increment of iterate `newt` is applied: converged, or failed at the last
    /// allowed iterate, or `None` to go on.
    pub(super) fn settled(&self, newt: usize, dyno: f64, exact: bool) -> Option<NewtonOutcome> {
        if exact || self.faccon * dyno <= self.fnewt {
            Some(NewtonOutcome::Converged)
        } else if newt == self.nit {
            Some(NewtonOutcome::Failed { increment: dyno })
        } else {
            None
        }
    }
}

/// Radau IIA order 5 (see the module documentation).
pub struct Radau5 {
    stepping: Stepping,
    rtol: f64,
    atol: f64,
    newton: Contraction,
    gamma: f64,
    alpha: f64,
    beta: f64,
    n: usize,
    linear: bool,
    mass_constant: bool,
    rhs: Option<FirstOrder>,
    track: Track,
    /// F(t, y) at the current point and at the start of the last step.
    f0: Vec<f64>,
    f0_prev: Vec<f64>,
    jac: Jacobian,
    factors: Option<Factors>,
    /// Stage increments Z_i (2n each), transformed W_i = T⁻¹ Z, stage derivatives.
    z: [Vec<f64>; 3],
    w: [Vec<f64>; 3],
    fz: [Vec<f64>; 3],
    /// Coefficients of the collocation polynomial of the last step (Hairer's CONT).
    cont: [Vec<f64>; 4],
    scal: Vec<f64>,
    /// 1 / scal.
    inv_scal: Vec<f64>,
    y_stage: Vec<f64>,
    /// Work vectors: Newton right-hand sides, reduced solves, error estimate, Jacobian.
    g: [Vec<f64>; 3],
    rr: [Vec<f64>; 2],
    rc: [Vec<C64>; 2],
    wc: [Vec<C64>; 2],
    f1: Vec<f64>,
    f2: Vec<f64>,
    err_cont: Vec<f64>,
    y_new: Vec<f64>,
    /// Newton iterations of the last attempt.
    last_newton: usize,
    h_old: f64,
    first: bool,
    reject: bool,
    keep_jacobian: bool,
    singular: usize,
    stats: Stats,
}

impl Radau5 {
    /// Adaptive Radau5 from `settings` (`rtol`, `atol`, `controller`, `initial_step`,
    /// `max_step`, `min_step_rel`).
    ///
    /// # Errors
    /// [`IntegrateError::InvalidSetting`] for an out-of-range setting.
    ///
    /// # Example
    /// ```
    /// use kanegen_runtime::integrate::{Integrator, Radau5, Settings};
    /// let r = Radau5::adaptive(&Settings { rtol: 1e-8, atol: 1e-10, ..Settings::default() })?;
    /// assert_eq!(r.name(), "radau5");
    /// # Ok::<(), kanegen_runtime::integrate::IntegrateError>(())
    /// ```
    pub fn adaptive(settings: &Settings) -> Result<Self, IntegrateError> {
        require_positive("min_step_rel", settings.min_step_rel)?;
        if let Some(h) = settings.initial_step {
            require_positive("initial_step", h)?;
        }
        let max_step = settings.max_step.unwrap_or(f64::INFINITY);
        if max_step.is_nan() || max_step <= 0.0 {
            return invalid("max_step", max_step, "> 0");
        }
        let controller = StepController::new(settings.controller, 3)?.predictive();
        Self::with(
            settings,
            Stepping::Adaptive {
                controller,
                initial_step: settings.initial_step,
                max_step,
                min_step_rel: settings.min_step_rel,
                h: 0.0,
            },
        )
    }

    /// Radau5 with the fixed step `settings.step` (Newton still to the tolerance that
    /// `rtol` sets), for convergence studies.
    ///
    /// # Errors
    /// [`IntegrateError::InvalidSetting`] for an out-of-range setting.
    pub fn fixed(settings: &Settings) -> Result<Self, IntegrateError> {
        require_positive("step", settings.step)?;
        Self::with(settings, Stepping::Fixed { h: settings.step })
    }

    fn with(settings: &Settings, stepping: Stepping) -> Result<Self, IntegrateError> {
        require_positive("rtol", settings.rtol)?;
        require_positive("atol", settings.atol)?;
        // Hairer's transformation of the tolerances.
        let quot = settings.atol / settings.rtol;
        let rtol = 0.1 * settings.rtol.powf(2.0 / 3.0);
        let atol = rtol * quot;
        let fnewt = (10.0 * UROUND / rtol).max(0.03f64.min(rtol.sqrt()));
        let (gamma, alpha, beta) = coefficients::eigenvalues();
        Ok(Radau5 {
            stepping,
            rtol,
            atol,
            newton: Contraction::new(fnewt, NIT),
            gamma,
            alpha,
            beta,
            n: 0,
            linear: false,
            mass_constant: false,
            rhs: None,
            track: Track::default(),
            f0: Vec::new(),
            f0_prev: Vec::new(),
            jac: Jacobian::default(),
            factors: None,
            z: Default::default(),
            w: Default::default(),
            fz: Default::default(),
            cont: Default::default(),
            scal: Vec::new(),
            inv_scal: Vec::new(),
            y_stage: Vec::new(),
            g: Default::default(),
            rr: Default::default(),
            rc: Default::default(),
            wc: Default::default(),
            f1: Vec::new(),
            f2: Vec::new(),
            err_cont: Vec::new(),
            y_new: Vec::new(),
            last_newton: 0,
            h_old: 0.0,
            first: true,
            reject: false,
            keep_jacobian: false,
            singular: 0,
            stats: Stats::default(),
        })
    }

    fn update_scale(&mut self) {
        for ((s, i), y) in self
            .scal
            .iter_mut()
            .zip(&mut self.inv_scal)
            .zip(&self.track.y)
        {
            *s = self.atol + self.rtol * y.abs();
            *i = 1.0 / *s;
        }
    }

    /// Hairer's starting step heuristic (as for the explicit methods), order 5.
    fn initial_step(&mut self, model: &dyn Model, max_step: f64) -> Result<f64, IntegrateError> {
        let rhs = self.rhs.as_mut().ok_or(IntegrateError::NotInitialized)?;
        let (t, y0, f0) = (self.track.t, &self.track.y, &self.f0);
        initial_step(
            rhs,
            model,
            (t, y0, f0),
            &self.scal,
            &mut self.y_stage,
            (5.0, max_step),
        )
    }

    /// Evaluate the Jacobian pieces at the current point.
    fn evaluate_jacobian(&mut self, model: &dyn Model) {
        let n = self.n;
        self.jac.evaluate(
            model,
            (self.track.t, &self.track.y, &self.f0[n..]),
            self.linear,
            self.mass_constant,
            &mut self.stats,
        );
    }

    /// Factor σ²M − σ f_u − K for σ = γ/h and (α + iβ)/h, unless already done for (h, J).
    #[inline(never)]
    fn factor(&mut self, h: f64) -> Result<(), IntegrateError> {
        if self
            .factors
            .as_ref()
            .is_some_and(|f| f.h == h && f.version == self.jac.version)
        {
            return Ok(());
        }
        self.factors = None;
        let n = self.n;
        let j = &self.jac;
        let sr = self.gamma / h;
        let sc = C64::new(self.alpha / h, self.beta / h);
        let mut real = vec![0.0; n * n];
        let mut complex = vec![C64::new(0.0, 0.0); n * n];
        for k in 0..n * n {
            real[k] = sr * sr * j.m[k] - sr * j.fu[k] - j.k[k];
            complex[k] = sc * sc * j.m[k] - sc * j.fu[k] - j.k[k];
        }
        if real.iter().any(|x| !x.is_finite()) {
            return Err(IntegrateError::NonFinite { t: self.track.t });
        }
        self.stats.factorizations += 2;
        let (Some(real), Some(complex)) = (DenseLu::new(n, real), DenseLu::new(n, complex)) else {
            return Err(IntegrateError::Linalg {
                t: self.track.t,
                matrix: "Radau Newton matrix",
                error: crate::linalg::LinalgError::Singular,
            });
        };
        self.factors = Some(Factors {
            h,
            version: self.jac.version,
            real,
            complex,
        });
        Ok(())
    }

    /// The step to try now towards `t_stop` and the time it ends at.
    fn next_step(&self, t_stop: f64) -> Result<(f64, f64), IntegrateError> {
        match self.stepping {
            Stepping::Fixed { h } => self.track.fixed_step(h, t_stop),
            Stepping::Adaptive {
                h,
                max_step,
                min_step_rel,
                ..
            } => self
                .track
                .adaptive_step(h, (max_step, min_step_rel), 1.0001, t_stop),
        }
    }

    /// Simplified Newton for the stages of a step of size h (factorizations ready).
    #[inline(never)]
    fn newton(&mut self, model: &dyn Model, h: f64) -> Result<NewtonOutcome, IntegrateError> {
        let n2 = 2 * self.n;
        let t = self.track.t;
        let exact = self.linear && self.jac.constant;
        // Starting values: extrapolate the last collocation polynomial, or zero (also when
        // one exact iteration follows, from any start).
        if exact || self.first || self.h_old == 0.0 {
            for z in self.z.iter_mut().chain(self.w.iter_mut()) {
                z.fill(0.0);
            }
        } else {
            let c3q = h / self.h_old;
            let (c1q, c2q) = (C1 * c3q, C2 * c3q);
            let (c1m1, c2m1) = (C1 - 1.0, C2 - 1.0);
            for i in 0..n2 {
                let (a1, a2, a3) = (self.cont[1][i], self.cont[2][i], self.cont[3][i]);
                for (z, cq) in self.z.iter_mut().zip([c1q, c2q, c3q]) {
                    z[i] = cq * (a1 + (cq - c2m1) * (a2 + (cq - c1m1) * a3));
                }
            }
            transform(&TI, &self.z, &mut self.w);
        }
        self.newton.start();
        for newt in 1..=NIT {
            let rhs = self.rhs.as_mut().ok_or(IntegrateError::NotInitialized)?;
            for (s, c) in [C1, C2, 1.0].into_iter().enumerate() {
                for ((ys, y), z) in self.y_stage.iter_mut().zip(&self.track.y).zip(&self.z[s]) {
                    *ys = y + z;
                }
                match rhs.eval(model, t + c * h, &self.y_stage, &mut self.fz[s]) {
                    Ok(()) => {}
                    Err(IntegrateError::NonFinite { .. }) => {
                        return Ok(NewtonOutcome::Failed {
                            increment: f64::INFINITY,
                        });
                    }
                    Err(e) => return Err(e),
                }
            }
            // Right-hand sides T⁻¹F − (Λ/h) W, then the increments, in g.
            let mut g = std::mem::take(&mut self.g);
            transform(&TI, &self.fz, &mut g);
            let (sr, a, b) = (self.gamma / h, self.alpha / h, self.beta / h);
            let [g0, g1, g2] = &mut g;
            let w = &self.w;
            for (i, ((g0, g1), g2)) in g0.iter_mut().zip(g1.iter_mut()).zip(g2).enumerate() {
                let (w1, w2, w3) = (w[0][i], w[1][i], w[2][i]);
                *g0 -= sr * w1;
                *g1 -= a * w2 - b * w3;
                *g2 -= b * w2 + a * w3;
            }
            self.solve_stages(h, &mut g);
            let mut dyno = 0.0;
            for gs in &g {
                for (d, s) in gs.iter().zip(&self.inv_scal) {
                    dyno += (d * s).powi(2);
                }
            }
            let dyno = (dyno / (3 * n2) as f64).sqrt();
            if !dyno.is_finite() {
                self.g = g;
                return Ok(NewtonOutcome::Failed { increment: dyno });
            }
            self.stats.newton_iters += 1;
            self.last_newton = newt;
            let adaptive = matches!(self.stepping, Stepping::Adaptive { .. });
            if let Some(outcome) = self.newton.check(newt, dyno, exact, adaptive) {
                self.g = g;
                return Ok(outcome);
            }
            for (ws, gs) in self.w.iter_mut().zip(&g) {
                for (w, d) in ws.iter_mut().zip(gs) {
                    *w += d;
                }
            }
            transform(&T, &self.w, &mut self.z);
            self.g = g;
            if let Some(outcome) = self.newton.settled(newt, dyno, exact) {
                return Ok(outcome);
            }
        }
        Ok(NewtonOutcome::Failed {
            increment: f64::INFINITY,
        })
    }

    /// Solve the real system for g[0] and the complex one for g[1] + i g[2], in place.
    #[inline(never)]
    fn solve_stages(&mut self, h: f64, g: &mut [Vec<f64>; 3]) {
        let n = self.n;
        let Some(f) = &self.factors else { return };
        let j = &self.jac;
        let sr = self.gamma / h;
        let (x, y) = g[0].split_at_mut(n);
        reduced_solve(&f.real, sr, j, x, y, &mut self.rr);
        let sc = C64::new(self.alpha / h, self.beta / h);
        let [r1, r2] = &mut self.rc;
        for i in 0..n {
            r1[i] = C64::new(g[1][i], g[2][i]);
            r2[i] = C64::new(g[1][n + i], g[2][n + i]);
        }
        reduced_solve(&f.complex, sc, j, r1, r2, &mut self.wc);
        for i in 0..n {
            (g[1][i], g[2][i]) = (r1[i].re, r1[i].im);
            (g[1][n + i], g[2][n + i]) = (r2[i].re, r2[i].im);
        }
    }

    /// Hairer's error estimate (ESTRAD): ((γ/h) I − J)⁻¹ (F0 + Σ dᵢ Zᵢ / h), once more
    /// through F after a rejection or on the first step.
    #[inline(never)]
    fn error_estimate(&mut self, model: &dyn Model, h: f64) -> Result<f64, IntegrateError> {
        let (n, n2) = (self.n, 2 * self.n);
        for (i, v) in self.f2.iter_mut().enumerate() {
            *v = (DD[0] * self.z[0][i] + DD[1] * self.z[1][i] + DD[2] * self.z[2][i]) / h;
        }
        for ((c, a), b) in self.err_cont.iter_mut().zip(&self.f2).zip(&self.f0) {
            *c = a + b;
        }
        let sr = self.gamma / h;
        let solve = |cont: &mut [f64], rr: &mut [Vec<f64>; 2], fac: &Option<Factors>| {
            if let Some(f) = fac {
                let (x, y) = cont.split_at_mut(n);
                reduced_solve(&f.real, sr, &self.jac, x, y, rr);
            }
        };
        solve(&mut self.err_cont, &mut self.rr, &self.factors);
        let norm = |v: &[f64]| {
            (v.iter()
                .zip(&self.inv_scal)
                .map(|(v, s)| (v * s).powi(2))
                .sum::<f64>()
                / n2 as f64)
                .sqrt()
                .max(1e-10)
        };
        let mut err = norm(&self.err_cont);
        if err >= 1.0 && (self.first || self.reject) {
            let rhs = self.rhs.as_mut().ok_or(IntegrateError::NotInitialized)?;
            for ((ys, y), c) in self
                .y_stage
                .iter_mut()
                .zip(&self.track.y)
                .zip(&self.err_cont)
            {
                *ys = y + c;
            }
            match rhs.eval(model, self.track.t, &self.y_stage, &mut self.f1) {
                Ok(()) => {}
                Err(IntegrateError::NonFinite { .. }) => return Ok(f64::INFINITY),
                Err(e) => return Err(e),
            }
            for ((c, a), b) in self.err_cont.iter_mut().zip(&self.f1).zip(&self.f2) {
                *c = a + b;
            }
            solve(&mut self.err_cont, &mut self.rr, &self.factors);
            err = norm(&self.err_cont);
        }
        Ok(if err.is_finite() { err } else { f64::INFINITY })
    }

    /// Accept the step of size h ending at t_new: new state, collocation polynomial, F0.
    #[inline(never)]
    fn accept(&mut self, model: &dyn Model, h: f64, t_new: f64) -> Result<(), IntegrateError> {
        let (i_c1m1, i_c2m1, i_c1mc2) = (1.0 / (C1 - 1.0), 1.0 / (C2 - 1.0), 1.0 / (C1 - C2));
        let (i_c1, i_c2) = (1.0 / C1, 1.0 / C2);
        let mut y_new = std::mem::take(&mut self.y_new);
        y_new.copy_from_slice(&self.track.y);
        for (i, y) in y_new.iter_mut().enumerate() {
            let (z1, z2, z3) = (self.z[0][i], self.z[1][i], self.z[2][i]);
            *y += z3;
            let c1 = (z2 - z3) * i_c2m1;
            let ak = (z1 - z2) * i_c1mc2;
            let acont3 = (ak - z1 * i_c1) * i_c2;
            let c2 = (ak - c1) * i_c1m1;
            self.cont[1][i] = c1;
            self.cont[2][i] = c2;
            self.cont[3][i] = c2 - acont3;
        }
        self.cont[0].copy_from_slice(&y_new);
        self.track.accept(h, t_new, &mut y_new);
        self.y_new = y_new;
        self.h_old = h;
        self.first = false;
        self.stats.steps += 1;
        self.update_scale();
        let rhs = self.rhs.as_mut().ok_or(IntegrateError::NotInitialized)?;
        std::mem::swap(&mut self.f0, &mut self.f0_prev);
        rhs.eval(model, t_new, &self.track.y, &mut self.f0)?;
        self.keep_jacobian = self.newton.theta <= THET;
        self.jac.fresh = false;
        Ok(())
    }
}

/// out_s = Σ_j m[s][j] in_j for the 3 × 3 matrix m (T or T⁻¹).
fn transform(m: &[[f64; 3]; 3], input: &[Vec<f64>; 3], out: &mut [Vec<f64>; 3]) {
    let [a, b, c] = input;
    for (row, o) in m.iter().zip(out.iter_mut()) {
        for (((v, x), y), z) in o.iter_mut().zip(a).zip(b).zip(c) {
            *v = row[0] * x + row[1] * y + row[2] * z;
        }
    }
}

impl Integrator for Radau5 {
    fn name(&self) -> &'static str {
        "radau5"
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
        let n = info.dof();
        self.n = n;
        self.linear = info.linear && info.mass_constant;
        self.mass_constant = info.mass_constant;
        self.track = Track::start(t0, q0, u0);
        self.stats = Stats::default();
        self.f0 = vec![0.0; 2 * n];
        self.f0_prev = vec![0.0; 2 * n];
        let mut rhs = FirstOrder::new(info);
        rhs.eval(model, t0, &self.track.y, &mut self.f0)?;
        self.rhs = Some(rhs);
        self.jac = Jacobian::new(n);
        self.factors = None;
        for v in self
            .z
            .iter_mut()
            .chain(self.w.iter_mut())
            .chain(self.fz.iter_mut())
            .chain(self.cont.iter_mut())
        {
            *v = vec![0.0; 2 * n];
        }
        self.cont[0].copy_from_slice(&self.track.y);
        self.scal = vec![0.0; 2 * n];
        self.inv_scal = vec![0.0; 2 * n];
        self.update_scale();
        self.y_stage = vec![0.0; 2 * n];
        self.g = [vec![0.0; 2 * n], vec![0.0; 2 * n], vec![0.0; 2 * n]];
        self.rr = [vec![0.0; n], vec![0.0; n]];
        self.rc = [vec![C64::new(0.0, 0.0); n], vec![C64::new(0.0, 0.0); n]];
        self.wc = [vec![C64::new(0.0, 0.0); n], vec![C64::new(0.0, 0.0); n]];
        for v in [
            &mut self.f1,
            &mut self.f2,
            &mut self.err_cont,
            &mut self.y_new,
        ] {
            *v = vec![0.0; 2 * n];
        }
        self.newton = Contraction::new(self.newton.fnewt, NIT);
        self.h_old = 0.0;
        self.first = true;
        self.reject = false;
        self.keep_jacobian = false;
        self.singular = 0;
        if let Stepping::Adaptive {
            initial_step,
            max_step,
            ..
        } = self.stepping
        {
            let h0 = match initial_step {
                Some(h) => h.min(max_step),
                None => self.initial_step(model, max_step)?,
            };
            if let Stepping::Adaptive { h, controller, .. } = &mut self.stepping {
                *h = h0;
                controller.reset();
            }
        }
        Ok(())
    }

    fn step(&mut self, model: &dyn Model, t_stop: f64) -> Result<(), IntegrateError> {
        if self.rhs.is_none() {
            return Err(IntegrateError::NotInitialized);
        }
        let adaptive = matches!(self.stepping, Stepping::Adaptive { .. });
        loop {
            let (h, t_new) = self.next_step(t_stop)?;
            if !self.jac.fresh && (!self.keep_jacobian || self.linear) {
                self.evaluate_jacobian(model);
            }
            let outcome = match self.factor(h) {
                Ok(()) => {
                    self.singular = 0;
                    self.newton(model, h)?
                }
                Err(IntegrateError::Linalg { .. }) if adaptive && self.singular < 5 => {
                    self.singular += 1;
                    NewtonOutcome::Failed {
                        increment: f64::NAN,
                    }
                }
                Err(e) => return Err(e),
            };
            let retry_factor = match outcome {
                NewtonOutcome::Converged => {
                    let err = match &self.stepping {
                        Stepping::Fixed { .. } => 0.0,
                        Stepping::Adaptive { .. } => self.error_estimate(model, h)?,
                    };
                    let decision =
                        self.stepping
                            .decide(h, err, (self.last_newton, NIT), self.first);
                    match decision {
                        StepDecision::Accept { next } => {
                            self.accept(model, h, t_new)?;
                            self.reject = false;
                            self.stepping.accepted(h, next, self.keep_jacobian);
                            return Ok(());
                        }
                        StepDecision::Reject { retry } => retry / h,
                    }
                }
                NewtonOutcome::Shrink(factor) => factor,
                NewtonOutcome::Failed { increment } => {
                    if !adaptive {
                        return Err(IntegrateError::NewtonNotConverged {
                            t: self.track.t,
                            iterations: NIT,
                            increment,
                            tolerance: self.newton.fnewt,
                        });
                    }
                    0.5
                }
            };
            self.reject = true;
            self.stats.rejected += 1;
            self.stepping.retry(h * retry_factor);
            // Hairer: after a rejection the Jacobian is re-evaluated unless it is fresh.
            self.keep_jacobian = false;
        }
    }

    fn t(&self) -> f64 {
        self.track.t
    }

    fn q(&self) -> &[f64] {
        self.track.q()
    }

    fn u(&self) -> &[f64] {
        self.track.u()
    }

    fn last_step(&self) -> f64 {
        self.track.h_last
    }

    fn interpolate(&self, t: f64, q: &mut [f64], u: &mut [f64]) {
        let h = self.track.h_last;
        let n = self.n;
        if h == 0.0 {
            q.copy_from_slice(self.track.q());
            u.copy_from_slice(self.track.u());
            return;
        }
        // Quintic Hermite in q through (q, u, a) at both ends of the step (all of the
        // method's order 5), u its derivative: the collocation polynomial (Hairer's
        // CONTR5) is only of the stage order 3 and would dominate errors sampled between
        // steps.
        let th = (t - self.track.t_prev) / h;
        let (t2, t3) = (th * th, th * th * th);
        let (t4, t5) = (t3 * th, t3 * t2);
        let basis = [
            1.0 - 10.0 * t3 + 15.0 * t4 - 6.0 * t5,
            th - 6.0 * t3 + 8.0 * t4 - 3.0 * t5,
            0.5 * t2 - 1.5 * t3 + 1.5 * t4 - 0.5 * t5,
            10.0 * t3 - 15.0 * t4 + 6.0 * t5,
            -4.0 * t3 + 7.0 * t4 - 3.0 * t5,
            0.5 * t3 - t4 + 0.5 * t5,
        ];
        let slope = [
            -30.0 * t2 + 60.0 * t3 - 30.0 * t4,
            1.0 - 18.0 * t2 + 32.0 * t3 - 15.0 * t4,
            th - 4.5 * t2 + 6.0 * t3 - 2.5 * t4,
            30.0 * t2 - 60.0 * t3 + 30.0 * t4,
            -12.0 * t2 + 28.0 * t3 - 15.0 * t4,
            1.5 * t2 - 4.0 * t3 + 2.5 * t4,
        ];
        let (y0, y1) = (&self.track.y_prev, &self.track.y);
        let (f0, f1) = (&self.f0_prev, &self.f0);
        let (b, d) = (basis, slope.map(|x| x / h));
        let (hh, h2) = (h, h * h);
        let ends = y0[..n]
            .iter()
            .zip(&y0[n..])
            .zip(&f0[n..])
            .zip(&y1[..n])
            .zip(&y1[n..])
            .zip(&f1[n..]);
        for ((qi, ui), (((((q0, u0), a0), q1), u1), a1)) in q.iter_mut().zip(u.iter_mut()).zip(ends)
        {
            let data = [*q0, hh * u0, h2 * a0, *q1, hh * u1, h2 * a1];
            *qi = b[0] * data[0]
                + b[1] * data[1]
                + b[2] * data[2]
                + b[3] * data[3]
                + b[4] * data[4]
                + b[5] * data[5];
            *ui = d[0] * data[0]
                + d[1] * data[1]
                + d[2] * data[2]
                + d[3] * data[3]
                + d[4] * data[4]
                + d[5] * data[5];
        }
    }

    fn stats(&self) -> Stats {
        let mut stats = self.stats;
        if let Some(rhs) = &self.rhs {
            rhs.add_to(&mut stats);
        }
        stats
    }

    fn stability_polynomial(&self) -> Option<&[f64]> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::coefficients::*;

    #[test]
    fn newton_watch_shrinks_h_by_hairers_factor_also_at_the_last_iterate() {
        use super::{Contraction, NewtonOutcome};
        // Hairer (radau5.f): THETA = THQ at the 2nd iterate, else √(THQ·THQOLD); FACCON =
        // THETA/(1−THETA); DYTH = FACCON·DYNO·THETA^(NIT−1−NEWT)/FNEWT and, for DYTH ≥ 1,
        // HHFAC = 0.8·QNEWT^(−1/(4+NIT−1−NEWT)) with QNEWT = min(20, max(1e-4, DYTH)).
        let (fnewt, nit) = (0.3, 4);
        let mut c = Contraction::new(fnewt, nit);
        c.start();
        // Iterates 1–3 go on: θ = 0.5, DYTH = 0.25/0.3 < 1 at the 2nd and the 3rd.
        for (newt, dyno) in [(1, 1.0), (2, 0.5), (3, 0.25)] {
            assert!(c.check(newt, dyno, false, true).is_none(), "iterate {newt}");
        }
        // The 4th (= NIT, NIT − 1 − NEWT = −1): THQ = 0.8, θ = √(0.8·0.5).
        let theta = (0.8f64 * 0.5).sqrt();
        let dyth = theta / (1.0 - theta) * 0.2 * theta.powi(-1) / fnewt;
        assert!(dyth > 1.0);
        let want = 0.8 * dyth.clamp(1e-4, 20.0).powf(-1.0 / 3.0);
        match c.check(4, 0.2, false, true) {
            Some(NewtonOutcome::Shrink(f)) => assert!((f - want).abs() < 1e-15, "{f} vs {want}"),
            _ => panic!("expected a shrink at the last iterate"),
        }
    }

    fn mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
        std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
    }

    #[test]
    fn transformation_diagonalises_the_inverse_butcher_matrix() {
        // Row sums of A are the nodes; T⁻¹ T = I; T⁻¹ A⁻¹ T = [[γ,0,0],[0,α,−β],[0,β,α]],
        // checked as A T = T Λ⁻¹ with Λ⁻¹ written out.
        for (i, c) in [C1, C2, 1.0].into_iter().enumerate() {
            assert!((A[i].iter().sum::<f64>() - c).abs() < 1e-15);
        }
        let id = mul(&TI, &T);
        for (i, row) in id.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                let e = if i == j { 1.0 } else { 0.0 };
                assert!((v - e).abs() < 1e-14, "TI T [{i}][{j}] = {v}");
            }
        }
        let (g, a, b) = eigenvalues();
        // TI A T = Λ⁻¹ = diag(1/γ, [[α, −β], [β, α]]⁻¹).
        let m = mul(&mul(&TI, &A), &T);
        let d = a * a + b * b;
        let expect = [
            [1.0 / g, 0.0, 0.0],
            [0.0, a / d, b / d],
            [0.0, -b / d, a / d],
        ];
        for i in 0..3 {
            for j in 0..3 {
                assert!(
                    (m[i][j] - expect[i][j]).abs() < 1e-13,
                    "TI A T [{i}][{j}] = {} vs {}",
                    m[i][j],
                    expect[i][j]
                );
            }
        }
    }
}
