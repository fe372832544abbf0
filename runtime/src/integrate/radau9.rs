//! Radau IIA of order 9 (five stages), adaptive, for stiff problems: [`Radau9`].
//!
//! The s = 5 member of Hairer & Wanner's variable-order `RADAU` code (*Solving ODEs II*,
//! §IV.8, and `radau.f`), beside [`Radau5`](super::Radau5) (s = 3) and built the same way:
//! simplified Newton on the stage increments Z transformed by T, W = T⁻¹ Z, with
//! T⁻¹ A⁻¹ T = blockdiag(γ, [[α₁, −β₁], [β₁, α₁]], [[α₂, −β₂], [β₂, α₂]]), so that the
//! 5-stage system splits into one real system with (γ/h) I − J and two complex ones with
//! ((αₖ + iβₖ)/h) I − J, each reduced exactly to the n × n matrix σ²M − σ f_u − K as in
//! `radau5` (see its module documentation); three factorizations per (h, Jacobian), kept
//! while h changes by less than 20 % and the Jacobian kept while Newton contracts fast
//! (θ ≤ 0.001).
//!
//! Why a higher order: on the stiff scenes the right-hand side (M(q) and the forcing)
//! dominates the cost, and at the tight tolerances of the validation runs an
//! order-9 method takes far longer steps. A step costs 5 right-hand sides per Newton
//! iteration (3 for `radau5`) and three factorizations instead of two.
//!
//! As `RADAU` does for s stages:
//! - the tolerances are transformed with the exponent (s + 1)/(2s) = 0.6:
//!   rtol' = 0.1 rtol^0.6, atol' = rtol' · atol/rtol (`radau5`'s 2/3 for s = 3);
//! - Newton stops at faccon·‖ΔW‖ ≤ max(10 u/rtol', min(0.03, rtol'^(1/0.6 − 1))), with at
//!   most NIT = 7 + ⌊2.5 (s − 3)⌋ = 12 iterations;
//! - the error estimate is the embedded one of order s, γ₀ h f(y₀) + Σ eᵢ Zᵢ with
//!   γ₀ = 1/γ, filtered through ((γ/h) I − J)⁻¹ and refined once more through f after a
//!   rejection or on the first step; the controller ([`StepController`], predictive, safety
//!   0.9 (1 + 2 NIT)/(newt + 2 NIT)) uses it with the exponent 1/(s + 1) = 1/6;
//! - Newton starts from the last step's collocation polynomial extrapolated to the new
//!   nodes.
//!
//! The `linear && mass_constant` shortcut of `radau5` is kept: with the Jacobian unchanged
//! since the last step start one Newton iteration solves the affine stage equations
//! exactly. `fixed` mode (constant h, no error control) is for convergence studies.
//!
//! One departure: a step ends on the end of a prescribed spin-up ramp (when the rate is
//! not zero), as on a model's breakpoints, without a restart. The ramp law is C² there (its
//! third derivative jumps, so q⁽⁴⁾ does): an order-9 step across it has a local error far
//! above what the smooth pieces make, which the embedded estimate does not see. On the
//! Kane 1987 beam (`kane1987_beam`, ramp end at 15 s) stepping across it set an error floor
//! of 4e-9 of the peak tip deflection at every rtol ≤ 1e-9; landing on it removes the
//! floor (4.1e-10 at rtol 1e-10, atol 5e-13) for +2 % evaluations.
//!
//! Dense output: the Hermite interpolant of degree 8 in q through (q, u, a) at the last
//! three step points (the last two steps), u its derivative: of order 9 in q (8 in u), as
//! the steps are, where any interpolant of one step's data is limited by the stage order
//! 5 to O(h⁶). The first step of a run, and the first after the ramp's end, use the
//! collocation polynomial of the step (degree 5 through y₀ and the five stages, for q and
//! u). Measured on the two-degree-of-freedom oscillator against its exact solution (tol =
//! rtol = atol, samples every 0.01 s between steps of 0.1–0.2 s, max errors over 20 s):
//!
//! | tol | q at the steps | two-step Hermite q (u) | collocation q (u) | quintic Hermite q (u) |
//! |---|---|---|---|---|
//! | 1e-8 | 5.9e-10 | 1.1e-9 (2.1e-8) | 5.5e-8 (1.7e-7) | 6.1e-7 (1.0e-5) |
//! | 1e-10 | 1.6e-11 | 2.9e-11 (8.5e-10) | 5.7e-9 (1.5e-8) | 6.5e-8 (1.5e-6) |
//!
//! (the quintic Hermite of (q, u, a) at the two ends of one step is `radau5`'s dense
//! output; the two-step Hermite column leaves out the first step). On the stiff
//! twelve-mode problem (1 to 1e4 rad/s) at rtol 1e-6 the two-step interpolant is within
//! 2.2× the error at the steps (the collocation polynomial 1.2×); on the beam the two are
//! equal and the quintic Hermite 1.6× larger.
//!
//! The coefficients were computed from first principles in 60-digit arithmetic by
//! `radau_coefficients.py` beside this file: the nodes are the roots of
//! d⁴/dx⁴ [x⁴ (x − 1)⁵], A follows from the collocation conditions C(5), T from the
//! eigenvectors of A⁻¹ normalised as Hairer does (the complex ones scaled to a last
//! component of 1, the real one to unit length), the error weights from the embedded
//! formula of order 5. All printed digits agree with those of Hairer's `radau.f` for
//! NS = 5 (as reproduced in OrdinaryDiffEq.jl's `RadauIIA9Tableau`), and the same script
//! gives `radau5`'s constants for s = 3. The unit tests check them independently: the
//! node polynomial, B(9) but not B(10), C(5), T⁻¹ T = I, T⁻¹ A T = Λ⁻¹, A T Λ T⁻¹ = I and
//! the order (5, not 6) of the embedded formula.

use nalgebra::{Complex, ComplexField};

use super::controller::{StepController, StepDecision};
use super::radau::{Contraction, NewtonOutcome, Stepping, THET, UROUND};
use super::radau_linalg::{DenseLu, Jacobian, reduced_solve};
use super::{
    FirstOrder, IntegrateError, Integrator, Settings, Stats, Track, check_dims, invalid,
    require_positive,
};
use crate::Model;

type C64 = Complex<f64>;

/// The Radau IIA (order 9, s = 5) coefficients: nodes, Butcher matrix, the transformation
/// T with T⁻¹ A⁻¹ T = blockdiag(γ, [[α₁, −β₁], [β₁, α₁]], [[α₂, −β₂], [β₂, α₂]]) and its
/// inverse, the error-estimate weights (see the module documentation for their origin).
#[allow(clippy::excessive_precision)]
pub mod coefficients {
    /// Number of stages.
    pub const S: usize = 5;
    /// The nodes c₁ … c₅ (c₅ = 1).
    pub const C: [f64; S] = [
        5.71041961145176821931e-2,
        2.7684301363812382768e-1,
        5.83590432368916820057e-1,
        8.60240135656219447848e-1,
        1.0,
    ];
    /// The Butcher matrix A (row-major); its last row is the weights b.
    pub const A: [[f64; S]; S] = [
        [
            7.29988643179033243056e-2,
            -2.67353311079455718777e-2,
            1.86769297639843544122e-2,
            -1.28791060933064398536e-2,
            5.04283923388201520665e-3,
        ],
        [
            1.53775231479182468668e-1,
            1.4621486784749350665e-1,
            -3.64445689051280895267e-2,
            2.12330631193047194215e-2,
            -7.93557990272877753262e-3,
        ],
        [
            1.40063045684809871514e-1,
            2.98967129491283479398e-1,
            1.67585070135248963442e-1,
            -3.39691016866177465719e-2,
            1.09442887441922522745e-2,
        ],
        [
            1.44894308109534757537e-1,
            2.76500068760159227556e-1,
            3.25797922910421029985e-1,
            1.28756753254909761158e-1,
            -1.57089173788053283878e-2,
        ],
        [
            1.43713560791225941323e-1,
            2.81356015149462060192e-1,
            3.11826522975741254082e-1,
            2.23103901083570744403e-1,
            4.0e-2,
        ],
    ];
    /// T (row-major).
    pub const T: [[f64; S]; S] = [
        [
            -1.25175862205010458901e-2,
            -1.02420478179088270701e-2,
            4.76738772902957238632e-2,
            -1.14785152552295147079e-2,
            -1.40198588928754102811e-2,
        ],
        [
            -1.491670151895382429e-3,
            5.0172864517371058163e-2,
            -9.43318191816114369807e-2,
            -7.66883074918016288516e-3,
            2.47085784265185268125e-2,
        ],
        [
            -7.29818763880871486227e-2,
            -2.30539534043417946721e-1,
            1.02703045380125899792e-1,
            1.93984639988289509112e-2,
            8.18003537037511708364e-2,
        ],
        [
            -3.80091440003568104126e-1,
            3.77893902248861249544e-1,
            4.6674413033249435929e-1,
            4.07601171280199066622e-1,
            1.99682427886802525937e-1,
        ],
        [-9.21978973681210488488e-1, 1.0, 0.0, 1.0, 0.0],
    ];
    /// T⁻¹ (row-major).
    pub const TI: [[f64; S]; S] = [
        [
            -3.00415677215444016277e+1,
            -1.38651078562714131652e+1,
            -3.48000277479518556183,
            1.03200879782526342277,
            -8.04303045073989917475e-1,
        ],
        [
            5.3441864378349115989,
            4.59361556775916100445,
            -3.03636032345942429865,
            1.05066019023145886386,
            -2.72778611864296270539e-1,
        ],
        [
            3.74805980743980486005,
            -3.98496573634388466725,
            -1.04441564160801879294,
            1.18409856813794848723,
            -4.49917770156780368899e-1,
        ],
        [
            -3.30418802135190000081e+1,
            -1.73769534790635670195e+1,
            -1.72129063254005561152e-1,
            -9.91697779825426425882e-2,
            5.31228115838306667185e-1,
        ],
        [
            -8.6114439798752919777,
            9.69999140952880823134,
            1.91472863969687428485,
            2.41869200608494002643,
            -1.04746348793533741869,
        ],
    ];
    /// The real eigenvalue γ of A⁻¹.
    pub const GAMMA: f64 = 6.28670475172927664517;
    /// Real parts α₁, α₂ of the complex eigenvalue pairs of A⁻¹.
    pub const ALPHA: [f64; 2] = [3.65569432546357225824, 5.70095329867178941917];
    /// Imaginary parts β₁ > β₂ > 0 of the complex eigenvalue pairs of A⁻¹.
    pub const BETA: [f64; 2] = [6.54373689936007729402, 3.21026560030854988843];
    /// Error-estimate weights dᵢ = γ eᵢ (Hairer's DD).
    pub const DD: [f64; S] = [
        -2.77809339440646373048e+1,
        3.64147849804921315271,
        -1.25254772116911872049,
        5.92003167184542872566e-1,
        -2.0e-1,
    ];
}

use coefficients::{ALPHA, BETA, C, DD, GAMMA, S, T, TI};

/// Newton iterations per step: `RADAU`'s 7 + ⌊2.5 (s − 3)⌋.
const NIT: usize = 12;
/// RADAU's tolerance exponent (s + 1)/(2s).
const EXPM: f64 = 0.6;

/// The step point (0: t₋₁, 1: t₀, 2: t₁) of each node of the two-step Hermite
/// interpolant: every point is a triple node (q, u, a).
const HERMITE_NODE: [usize; 9] = [0, 0, 0, 1, 1, 1, 2, 2, 2];

/// Lagrange basis at θ (in units of the step, from its start) of the collocation
/// polynomial through the nodes 0, c₁, …, c₅: the polynomial is y₀ + Σ ℓⱼ(θ) Zⱼ (the
/// basis function of node 0 multiplies Z = 0 and is left out). Newton's starting values
/// extrapolate it (θ > 1); the first step of a smooth piece interpolates with it.
fn lagrange(theta: f64) -> [f64; S] {
    std::array::from_fn(|j| {
        let mut l = theta / C[j];
        for (k, ck) in C.iter().enumerate() {
            if k != j {
                l *= (theta - ck) / (C[j] - ck);
            }
        }
        l
    })
}

/// The three factorizations of the reduced systems for one (h, Jacobian version).
struct Factors {
    h: f64,
    version: u64,
    real: DenseLu<f64>,
    complex: [DenseLu<C64>; 2],
}

/// σ²M − σ f_u − K (column-major), the reduced Newton matrix for the shift σ.
fn newton_matrix<F: ComplexField<RealField = f64> + Copy>(sigma: F, j: &Jacobian) -> Vec<F> {
    let s2 = sigma * sigma;
    j.m.iter()
        .zip(&j.fu)
        .zip(&j.k)
        .map(|((m, fu), k)| s2.scale(*m) - sigma.scale(*fu) - F::from_real(*k))
        .collect()
}

/// out_r = Σ_k m[r][k] in_k for the 5 × 5 matrix m (T or T⁻¹).
fn transform(m: &[[f64; S]; S], input: &[Vec<f64>; S], out: &mut [Vec<f64>; S]) {
    let len = input[0].len();
    for i in 0..len {
        let x: [f64; S] = std::array::from_fn(|k| input[k][i]);
        for (row, o) in m.iter().zip(out.iter_mut()) {
            o[i] = row[0] * x[0] + row[1] * x[1] + row[2] * x[2] + row[3] * x[3] + row[4] * x[4];
        }
    }
}

/// Radau IIA order 9 (see the module documentation).
pub struct Radau9 {
    stepping: Stepping,
    rtol: f64,
    atol: f64,
    newton: Contraction,
    n: usize,
    linear: bool,
    mass_constant: bool,
    rhs: Option<FirstOrder>,
    track: Track,
    /// F(t, y) at the current point.
    f0: Vec<f64>,
    /// F at the start of the last step, and (t, y, F) at the start of the one before.
    f0_prev: Vec<f64>,
    f0_prev2: Vec<f64>,
    y_prev2: Vec<f64>,
    t_prev2: f64,
    /// Steps accepted since `init`.
    history: usize,
    /// Start of the smooth piece being integrated (t0, or the corner last landed on).
    smooth_since: f64,
    /// The divided differences of the two-step Hermite interpolant (9 per coordinate), its
    /// nodes in units of the last step, and whether it applies to the last step.
    hermite: Vec<f64>,
    hermite_nodes: [f64; 3],
    hermite_valid: bool,
    /// The end of a prescribed spin-up ramp still ahead: a step ends on it.
    corner: Option<f64>,
    jac: Jacobian,
    factors: Option<Factors>,
    /// Stage increments Z_i (2n each), transformed W = T⁻¹ Z, stage derivatives.
    z: [Vec<f64>; S],
    w: [Vec<f64>; S],
    fz: [Vec<f64>; S],
    /// The stage increments of the last accepted step: its collocation polynomial.
    zc: [Vec<f64>; S],
    scal: Vec<f64>,
    /// 1 / scal.
    inv_scal: Vec<f64>,
    y_stage: Vec<f64>,
    /// The five stage values of a Newton iterate (four evaluated at once, see
    /// `FirstOrder::eval_lanes`).
    y_stages: [Vec<f64>; S],
    /// Work vectors: Newton right-hand sides, reduced solves, error estimate.
    g: [Vec<f64>; S],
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

impl Radau9 {
    /// Adaptive Radau9 from `settings` (`rtol`, `atol`, `controller`, `initial_step`,
    /// `max_step`, `min_step_rel`).
    ///
    /// # Errors
    /// [`IntegrateError::InvalidSetting`] for an out-of-range setting.
    ///
    /// # Example
    /// ```
    /// use kanegen_runtime::integrate::{Integrator, Radau9, Settings};
    /// let r = Radau9::adaptive(&Settings { rtol: 1e-10, atol: 1e-12, ..Settings::default() })?;
    /// assert_eq!(r.name(), "radau9");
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
        // The embedded estimate is of order s = 5: err ∝ h⁶.
        let controller = StepController::new(settings.controller, S as u32)?.predictive();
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

    /// Radau9 with the fixed step `settings.step` (Newton still to the tolerance that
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
        // RADAU's transformation of the tolerances for s stages.
        let quot = settings.atol / settings.rtol;
        let rtol = 0.1 * settings.rtol.powf(EXPM);
        let atol = rtol * quot;
        let fnewt = (10.0 * UROUND / rtol).max(0.03f64.min(rtol.powf(1.0 / EXPM - 1.0)));
        Ok(Radau9 {
            stepping,
            rtol,
            atol,
            newton: Contraction::new(fnewt, NIT),
            n: 0,
            linear: false,
            mass_constant: false,
            rhs: None,
            track: Track::default(),
            f0: Vec::new(),
            f0_prev: Vec::new(),
            f0_prev2: Vec::new(),
            y_prev2: Vec::new(),
            t_prev2: 0.0,
            history: 0,
            corner: None,
            smooth_since: 0.0,
            hermite: Vec::new(),
            hermite_nodes: [0.0; 3],
            hermite_valid: false,
            jac: Jacobian::default(),
            factors: None,
            z: Default::default(),
            w: Default::default(),
            fz: Default::default(),
            zc: Default::default(),
            scal: Vec::new(),
            inv_scal: Vec::new(),
            y_stage: Vec::new(),
            y_stages: Default::default(),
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

    /// Hairer's starting step heuristic (as `radau5`), for order 9.
    fn initial_step(&mut self, model: &dyn Model, max_step: f64) -> Result<f64, IntegrateError> {
        let rhs = self.rhs.as_mut().ok_or(IntegrateError::NotInitialized)?;
        let (t, y0, f0) = (self.track.t, &self.track.y, &self.f0);
        super::radau::initial_step(
            rhs,
            model,
            (t, y0, f0),
            &self.scal,
            &mut self.y_stage,
            (9.0, max_step),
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

    /// Factor σ²M − σ f_u − K for σ = γ/h and (αₖ + iβₖ)/h, unless already done for (h, J).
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
        let real = newton_matrix(GAMMA / h, j);
        if real.iter().any(|x| !x.is_finite()) {
            return Err(IntegrateError::NonFinite { t: self.track.t });
        }
        let complex =
            [0, 1].map(|k| DenseLu::new(n, newton_matrix(C64::new(ALPHA[k], BETA[k]) / h, j)));
        self.stats.factorizations += 3;
        let (Some(real), [Some(c1), Some(c2)]) = (DenseLu::new(n, real), complex) else {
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
            complex: [c1, c2],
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

    /// Newton's starting values: the last collocation polynomial at the new nodes, or zero.
    #[inline(never)]
    fn starting_values(&mut self, h: f64, zero: bool) {
        if zero {
            for z in self.z.iter_mut().chain(self.w.iter_mut()) {
                z.fill(0.0);
            }
            return;
        }
        let r = h / self.h_old;
        // Z_s = p(1 + c_s r) − y_new, with y_new = y₀ + Z₅ of the last step.
        let weights: [[f64; S]; S] = std::array::from_fn(|s| lagrange(1.0 + C[s] * r));
        let zc = &self.zc;
        for i in 0..zc[0].len() {
            let old: [f64; S] = std::array::from_fn(|j| zc[j][i]);
            for (z, w) in self.z.iter_mut().zip(&weights) {
                z[i] =
                    w[0] * old[0] + w[1] * old[1] + w[2] * old[2] + w[3] * old[3] + w[4] * old[4]
                        - old[4];
            }
        }
        transform(&TI, &self.z, &mut self.w);
    }

    /// Simplified Newton for the stages of a step of size h (factorizations ready).
    #[inline(never)]
    fn newton(&mut self, model: &dyn Model, h: f64) -> Result<NewtonOutcome, IntegrateError> {
        let n2 = 2 * self.n;
        let t = self.track.t;
        let exact = self.linear && self.jac.constant;
        // Extrapolate the last collocation polynomial, or start from zero (also when one
        // exact iteration follows, from any start).
        self.starting_values(h, exact || self.first || self.h_old == 0.0);
        self.newton.start();
        for newt in 1..=NIT {
            let rhs = self.rhs.as_mut().ok_or(IntegrateError::NotInitialized)?;
            for (ys, z) in self.y_stages.iter_mut().zip(&self.z) {
                for ((ys, y), z) in ys.iter_mut().zip(&self.track.y).zip(z) {
                    *ys = y + z;
                }
            }
            // Stages 1–4 at once, then stage 5.
            let [y0, y1, y2, y3, y4] = &self.y_stages;
            let [f0, f1, f2, f3, f4] = &mut self.fz;
            let ts = C.map(|c| t + c * h);
            let evaluated = rhs
                .eval_lanes(
                    model,
                    [ts[0], ts[1], ts[2], ts[3]],
                    [y0, y1, y2, y3],
                    [f0, f1, f2, f3],
                )
                .and_then(|()| rhs.eval(model, ts[4], y4, f4));
            match evaluated {
                Ok(()) => {}
                Err(IntegrateError::NonFinite { .. }) => {
                    return Ok(NewtonOutcome::Failed {
                        increment: f64::INFINITY,
                    });
                }
                Err(e) => return Err(e),
            }
            // Right-hand sides T⁻¹F − (Λ/h) W, then the increments, in g.
            let mut g = std::mem::take(&mut self.g);
            transform(&TI, &self.fz, &mut g);
            let sr = GAMMA / h;
            let (a1, b1, a2, b2) = (ALPHA[0] / h, BETA[0] / h, ALPHA[1] / h, BETA[1] / h);
            let w = &self.w;
            let [g0, g1, g2, g3, g4] = &mut g;
            for i in 0..n2 {
                g0[i] -= sr * w[0][i];
                g1[i] -= a1 * w[1][i] - b1 * w[2][i];
                g2[i] -= b1 * w[1][i] + a1 * w[2][i];
                g3[i] -= a2 * w[3][i] - b2 * w[4][i];
                g4[i] -= b2 * w[3][i] + a2 * w[4][i];
            }
            self.solve_stages(h, &mut g);
            let mut dyno = 0.0;
            for gs in &g {
                for (d, s) in gs.iter().zip(&self.inv_scal) {
                    dyno += (d * s).powi(2);
                }
            }
            let dyno = (dyno / (S * n2) as f64).sqrt();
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

    /// Solve the real system for g[0] and the complex ones for g[1] + i g[2] and
    /// g[3] + i g[4], in place.
    #[inline(never)]
    fn solve_stages(&mut self, h: f64, g: &mut [Vec<f64>; S]) {
        let n = self.n;
        let Some(f) = &self.factors else { return };
        let j = &self.jac;
        let (x, y) = g[0].split_at_mut(n);
        reduced_solve(&f.real, GAMMA / h, j, x, y, &mut self.rr);
        for k in 0..2 {
            let sc = C64::new(ALPHA[k], BETA[k]) / h;
            let [r1, r2] = &mut self.rc;
            let (re, im) = (&g[1 + 2 * k], &g[2 + 2 * k]);
            for i in 0..n {
                r1[i] = C64::new(re[i], im[i]);
                r2[i] = C64::new(re[n + i], im[n + i]);
            }
            reduced_solve(&f.complex[k], sc, j, r1, r2, &mut self.wc);
            for i in 0..n {
                (g[1 + 2 * k][i], g[2 + 2 * k][i]) = (r1[i].re, r1[i].im);
                (g[1 + 2 * k][n + i], g[2 + 2 * k][n + i]) = (r2[i].re, r2[i].im);
            }
        }
    }

    /// RADAU's error estimate (ESTRAV): ((γ/h) I − J)⁻¹ (F0 + Σ dᵢ Zᵢ / h), once more
    /// through F after a rejection or on the first step.
    #[inline(never)]
    fn error_estimate(&mut self, model: &dyn Model, h: f64) -> Result<f64, IntegrateError> {
        let (n, n2) = (self.n, 2 * self.n);
        let z = &self.z;
        for (i, v) in self.f2.iter_mut().enumerate() {
            *v = (DD[0] * z[0][i]
                + DD[1] * z[1][i]
                + DD[2] * z[2][i]
                + DD[3] * z[3][i]
                + DD[4] * z[4][i])
                / h;
        }
        for ((c, a), b) in self.err_cont.iter_mut().zip(&self.f2).zip(&self.f0) {
            *c = a + b;
        }
        let sr = GAMMA / h;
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

    /// Dense output over the last two steps: the Hermite interpolant of degree 8 in q
    /// through (q, u, a) at the three step points t₋₁ < t₀ < t₁ (see the module
    /// documentation), in Newton's form on the nodes (−r, −r, −r, 0, 0, 0, 1, 1, 1) in
    /// units of the last step h (r = h₋₁/h) with the data (q, h u, h² a/2): its divided
    /// differences, computed once per step into `hermite` (9 per coordinate).
    #[inline(never)]
    fn update_hermite(&mut self) {
        let (n, h) = (self.n, self.track.h_last);
        self.hermite_valid = self.history >= 2 && self.t_prev2 >= self.smooth_since;
        if !self.hermite_valid {
            return;
        }
        let x = [(self.t_prev2 - self.track.t_prev) / h, 0.0, 1.0];
        self.hermite_nodes = x;
        // 1/(z_j − z_{j−k}) for the pairs of distinct nodes (the same for every coordinate).
        let mut inv = [[0.0; 9]; 9];
        for (k, row) in inv.iter_mut().enumerate().skip(1) {
            for j in k..9 {
                if HERMITE_NODE[j] != HERMITE_NODE[j - k] {
                    row[j] = 1.0 / (x[HERMITE_NODE[j]] - x[HERMITE_NODE[j - k]]);
                }
            }
        }
        let ys = [&self.y_prev2, &self.track.y_prev, &self.track.y];
        let fs = [&self.f0_prev2, &self.f0_prev, &self.f0];
        let h2 = 0.5 * h * h;
        for (i, d) in self.hermite.chunks_exact_mut(9).enumerate().take(n) {
            for (j, dj) in d.iter_mut().enumerate() {
                *dj = ys[HERMITE_NODE[j]][i];
            }
            for k in 1..9 {
                for j in (k..9).rev() {
                    let node = HERMITE_NODE[j];
                    d[j] = if node != HERMITE_NODE[j - k] {
                        (d[j] - d[j - 1]) * inv[k][j]
                    } else if k == 1 {
                        h * ys[node][n + i]
                    } else {
                        h2 * fs[node][n + i]
                    };
                }
            }
        }
    }

    /// Accept the step of size h ending at t_new: new state, collocation polynomial, F0.
    #[inline(never)]
    fn accept(&mut self, model: &dyn Model, h: f64, t_new: f64) -> Result<(), IntegrateError> {
        let mut y_new = std::mem::take(&mut self.y_new);
        self.y_prev2.copy_from_slice(&self.track.y_prev);
        self.t_prev2 = self.track.t_prev;
        std::mem::swap(&mut self.f0_prev2, &mut self.f0_prev);
        std::mem::swap(&mut self.f0_prev, &mut self.f0);
        self.history += 1;
        // A step from the ramp's end on: the smooth piece starts there (the step that
        // landed on it still interpolates with the data before it).
        if let Some(c) = self.corner.filter(|&c| self.track.t >= c) {
            self.corner = None;
            self.smooth_since = c;
        }
        for ((yn, y), z) in y_new.iter_mut().zip(&self.track.y).zip(&self.z[S - 1]) {
            *yn = y + z;
        }
        std::mem::swap(&mut self.zc, &mut self.z);
        self.track.accept(h, t_new, &mut y_new);
        self.y_new = y_new;
        self.h_old = h;
        self.first = false;
        self.stats.steps += 1;
        self.update_scale();
        let rhs = self.rhs.as_mut().ok_or(IntegrateError::NotInitialized)?;
        rhs.eval(model, t_new, &self.track.y, &mut self.f0)?;
        self.update_hermite();
        self.keep_jacobian = self.newton.theta <= THET;
        self.jac.fresh = false;
        Ok(())
    }
}

impl Integrator for Radau9 {
    fn name(&self) -> &'static str {
        "radau9"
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
        self.f0_prev2 = vec![0.0; 2 * n];
        self.y_prev2 = vec![0.0; 2 * n];
        self.history = 0;
        self.smooth_since = t0;
        self.hermite = vec![0.0; 9 * n];
        self.hermite_valid = false;
        self.corner = match info.motion {
            crate::Motion::SpinUp {
                steady_rate,
                ramp_time,
            } if steady_rate != 0.0 && ramp_time > t0 => Some(ramp_time),
            _ => None,
        };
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
            .chain(self.zc.iter_mut())
            .chain(self.g.iter_mut())
        {
            *v = vec![0.0; 2 * n];
        }
        self.scal = vec![0.0; 2 * n];
        self.inv_scal = vec![0.0; 2 * n];
        self.update_scale();
        self.y_stage = vec![0.0; 2 * n];
        self.y_stages = std::array::from_fn(|_| vec![0.0; 2 * n]);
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
        // A step ends on the end of a spin-up ramp (a corner of the hub law: its third
        // derivative jumps), as on a model's breakpoints.
        let t_stop = match self.corner {
            Some(c) if c > self.track.t && c < t_stop => c,
            _ => t_stop,
        };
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
        if self.hermite_valid {
            // The two-step Hermite interpolant (Newton's form, Horner with the derivative).
            let theta = (t - self.track.t_prev) / h;
            let s: [f64; 9] = std::array::from_fn(|j| theta - self.hermite_nodes[HERMITE_NODE[j]]);
            for ((qi, ui), d) in q
                .iter_mut()
                .zip(u.iter_mut())
                .zip(self.hermite.chunks_exact(9))
            {
                let (mut p, mut dp) = (d[8], 0.0);
                for j in (0..8).rev() {
                    dp = dp * s[j] + p;
                    p = p * s[j] + d[j];
                }
                *qi = p;
                *ui = dp / h;
            }
            return;
        }
        // The first step of a smooth piece: the collocation polynomial y₀ + Σ ℓⱼ(θ) Zⱼ.
        let w = lagrange((t - self.track.t_prev) / h);
        let (y0, zc) = (&self.track.y_prev, &self.zc);
        for (i, out) in q.iter_mut().chain(u.iter_mut()).enumerate().take(2 * n) {
            *out = y0[i]
                + (w[0] * zc[0][i]
                    + w[1] * zc[1][i]
                    + w[2] * zc[2][i]
                    + w[3] * zc[3][i]
                    + w[4] * zc[4][i]);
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
    use super::lagrange;

    type M = [[f64; S]; S];

    fn mul(a: &M, b: &M) -> M {
        std::array::from_fn(|i| std::array::from_fn(|j| (0..S).map(|k| a[i][k] * b[k][j]).sum()))
    }

    #[test]
    fn nodes_are_the_radau_right_points() {
        // Roots of d⁴/dx⁴ [x⁴ (x − 1)⁵] / 3024 = x⁵ − 25/9 x⁴ + 25/9 x³ − 25/21 x² + 25/126 x
        // − 1/126, ascending in (0, 1], the last one 1.
        let p = |x: f64| {
            ((((x - 25.0 / 9.0) * x + 25.0 / 9.0) * x - 25.0 / 21.0) * x + 25.0 / 126.0) * x
                - 1.0 / 126.0
        };
        for c in C {
            assert!(p(c).abs() < 1e-16, "p({c}) = {}", p(c));
        }
        assert!(C.windows(2).all(|w| w[0] < w[1]) && C[0] > 0.0 && C[S - 1] == 1.0);
        assert!((C.iter().sum::<f64>() - 25.0 / 9.0).abs() < 1e-15);
    }

    #[test]
    fn butcher_matrix_satisfies_b9_and_c5() {
        // C(5): Σⱼ aᵢⱼ cⱼ^(k−1) = cᵢ^k / k, k = 1..5.
        for i in 0..S {
            for k in 1..=5 {
                let lhs: f64 = (0..S).map(|j| A[i][j] * C[j].powi(k - 1)).sum();
                let rhs = C[i].powi(k) / f64::from(k);
                assert!((lhs - rhs).abs() < 1e-15, "C({k}) row {i}: {lhs} vs {rhs}");
            }
        }
        // B(9) with b = the last row (stiffly accurate): Σ bᵢ cᵢ^(k−1) = 1/k, k = 1..9,
        // and not B(10) (order exactly 9).
        let b = A[S - 1];
        for k in 1..=10 {
            let lhs: f64 = (0..S).map(|j| b[j] * C[j].powi(k - 1)).sum();
            let d = (lhs - 1.0 / f64::from(k)).abs();
            if k <= 9 {
                assert!(d < 1e-15, "B({k}): {lhs}");
            } else {
                assert!(d > 1e-6, "B(10) holds too: {lhs}");
            }
        }
    }

    #[test]
    fn transformation_block_diagonalises_the_inverse_butcher_matrix() {
        let id = mul(&TI, &T);
        for (i, row) in id.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                let e = if i == j { 1.0 } else { 0.0 };
                assert!((v - e).abs() < 1e-13, "TI T [{i}][{j}] = {v}");
            }
        }
        // T⁻¹ A⁻¹ T = Λ ⇔ T⁻¹ A T = Λ⁻¹ = blockdiag(1/γ, [[α, −β], [β, α]]⁻¹, …) with
        // [[α, −β], [β, α]]⁻¹ = [[α, β], [−β, α]] / (α² + β²).
        let m = mul(&mul(&TI, &A), &T);
        let mut expect = [[0.0; S]; S];
        expect[0][0] = 1.0 / GAMMA;
        for k in 0..2 {
            let (a, b) = (ALPHA[k], BETA[k]);
            let d = a * a + b * b;
            let o = 1 + 2 * k;
            expect[o][o] = a / d;
            expect[o][o + 1] = b / d;
            expect[o + 1][o] = -b / d;
            expect[o + 1][o + 1] = a / d;
        }
        for i in 0..S {
            for j in 0..S {
                assert!(
                    (m[i][j] - expect[i][j]).abs() < 1e-13,
                    "TI A T [{i}][{j}] = {} vs {}",
                    m[i][j],
                    expect[i][j]
                );
            }
        }
        // The eigenvalues are those of A⁻¹: det(A⁻¹) = γ (α₁² + β₁²)(α₂² + β₂²) = 1/det A,
        // and tr(A⁻¹) = γ + 2α₁ + 2α₂ = tr Λ (computed from T Λ T⁻¹ = A⁻¹ via A (T Λ T⁻¹)
        // = I below).
        let mut lambda = [[0.0; S]; S];
        lambda[0][0] = GAMMA;
        for k in 0..2 {
            let o = 1 + 2 * k;
            lambda[o][o] = ALPHA[k];
            lambda[o][o + 1] = -BETA[k];
            lambda[o + 1][o] = BETA[k];
            lambda[o + 1][o + 1] = ALPHA[k];
        }
        let a_inv = mul(&mul(&T, &lambda), &TI);
        let id = mul(&A, &a_inv);
        for (i, row) in id.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                let e = if i == j { 1.0 } else { 0.0 };
                assert!((v - e).abs() < 1e-13, "A T Λ T⁻¹ [{i}][{j}] = {v}");
            }
        }
    }

    #[test]
    fn error_weights_give_an_embedded_formula_of_order_five() {
        // ŷ₁ − y₁ = γ₀ h f₀ + Σ eⱼ Zⱼ with e = d/γ and Zⱼ = h Σₖ aⱼₖ f(Yₖ): the embedded
        // weights are b̂ = b + Aᵀ e, with γ₀ = 1/γ; order 5: γ₀ + Σ b̂ = 1, Σ b̂ c^(k−1) = 1/k
        // for k = 2..5, and not for k = 6.
        let b = A[S - 1];
        let bhat: [f64; S] =
            std::array::from_fn(|k| b[k] + (0..S).map(|j| A[j][k] * DD[j] / GAMMA).sum::<f64>());
        let g0 = 1.0 / GAMMA;
        assert!((g0 + bhat.iter().sum::<f64>() - 1.0).abs() < 1e-14);
        for k in 2..=6 {
            let lhs: f64 = (0..S).map(|j| bhat[j] * C[j].powi(k - 1)).sum();
            let d = (lhs - 1.0 / f64::from(k)).abs();
            if k <= 5 {
                assert!(d < 1e-14, "order condition {k}: {lhs}");
            } else {
                assert!(d > 1e-6, "the embedded formula is of order 6: {lhs}");
            }
        }
    }

    #[test]
    fn lagrange_basis_interpolates_the_nodes() {
        for (j, c) in C.into_iter().enumerate() {
            let w = lagrange(c);
            for (k, v) in w.iter().enumerate() {
                let e = if j == k { 1.0 } else { 0.0 };
                assert!((v - e).abs() < 1e-13, "ℓ_{k}(c_{j}) = {v}");
            }
        }
        assert!(lagrange(0.0).iter().all(|v| *v == 0.0));
        // Degree 5: reproduces θ ↦ θ⁵ (zero at node 0).
        let th = 0.37;
        let p: f64 = lagrange(th).iter().zip(C).map(|(w, c)| w * c.powi(5)).sum();
        assert!((p - th.powi(5)).abs() < 1e-14);
    }
}
