//! The one Radau IIA stepper behind [`Radau5`](super::Radau5) (s = 3) and
//! [`Radau9`](super::Radau9) (s = 5): [`RadauIIA`] runs any s-stage method given as
//! [`Tableau`] data, as `rk`'s `ExplicitRk` runs explicit tableaus.
//!
//! The engine is Hairer & Wanner's (*Solving ODEs II*, §IV.8; `radau5.f` and the
//! variable-order `radau.f`): simplified Newton on the stage increments Z transformed by T,
//! W = T⁻¹ Z, where T⁻¹ A⁻¹ T = blockdiag(γ, [[α₁, −β₁], [β₁, α₁]], …), so that the
//! s-stage system splits into one real system with (γ/h) I − J and (s − 1)/2 complex ones
//! with ((αₖ + iβₖ)/h) I − J, each reduced to the n × n matrix σ²M − σ f_u − K
//! ([`super::radau_linalg`]); the embedded error estimate of order s filtered through
//! ((γ/h) I − J)⁻¹; Hairer's step decisions ([`Stepping`]) and Newton watch
//! ([`Contraction`]). What a method adds is data: nodes, T and T⁻¹, the eigenvalues, the
//! error weights, NIT, the tolerance exponent, and three choices that differ between the
//! two methods because each was first written on its own and their results are kept bit
//! for bit: how Newton's starting values extrapolate the last collocation polynomial
//! ([`Extrapolation`]), the dense output ([`DenseOutput`]) and whether a step lands on the
//! end of a spin-up ramp.
//!
//! The stage count is a const parameter (S stages, P = (S − 1)/2 complex pairs) so that
//! the per-coordinate loops over the stages run on fixed-size arrays, unrolled, as the
//! hand-written ones did; every sum over the stages is a left-to-right fold, the order the
//! hand-written sums had.

use nalgebra::Complex;

use super::controller::{StepController, StepDecision};
use super::radau_linalg::{DenseLu, Jacobian, newton_matrix, reduced_solve};
use super::{
    FirstOrder, IntegrateError, Settings, Stats, Track, check_dims, invalid, require_positive,
};
use crate::Model;
use crate::lanes::LANES;

type C64 = Complex<f64>;

/// Keep the Jacobian while the Newton contraction θ stays below this (Hairer's THET).
const THET: f64 = 0.001;
/// Keep the factorizations while h_new/h ∈ [QUOT1, QUOT2].
const QUOT1: f64 = 1.0;
const QUOT2: f64 = 1.2;
const UROUND: f64 = 1e-16;

/// How Newton's starting values extrapolate the last step's collocation polynomial to the
/// new nodes. Both give the same polynomial; they round differently.
#[derive(Clone, Copy, Debug)]
pub(super) enum Extrapolation {
    /// Newton's divided differences on the nodes 1, c_{s−1}, …, c₁, 0, kept after each
    /// step, evaluated by Horner (Hairer's CONT, as `radau5.f` and `radau.f` do).
    DividedDifferences,
    /// The Lagrange basis through 0, c₁, …, c_s at the new nodes applied to the last
    /// step's stage increments.
    Lagrange,
}

/// The dense output between step points.
#[derive(Clone, Copy, Debug)]
pub(super) enum DenseOutput {
    /// The quintic Hermite interpolant of q through (q, u, a) at both ends of the last step
    /// (u its derivative): of order 5, where the collocation polynomial has the stage order
    /// 3 (`radau5`).
    QuinticHermite,
    /// The Hermite interpolant of degree 8 in q through (q, u, a) at the last three step
    /// points, u its derivative, and on the first step of a smooth piece the collocation
    /// polynomial (`radau9`; see its module documentation for the measurements).
    TwoStepHermite,
}

/// An s-stage Radau IIA method as data (S = s stages, P = (s − 1)/2 complex eigenvalue
/// pairs of A⁻¹).
#[derive(Clone, Debug)]
pub(super) struct Tableau<const S: usize, const P: usize> {
    /// The name [`super::by_name`] knows the method by.
    pub(super) name: &'static str,
    /// Nodes c₁ < … < c_s = 1.
    pub(super) c: [f64; S],
    /// T (row-major): T⁻¹ A⁻¹ T = blockdiag(γ, [[α₁, −β₁], [β₁, α₁]], …).
    pub(super) t: [[f64; S]; S],
    /// T⁻¹ (row-major).
    pub(super) ti: [[f64; S]; S],
    /// The real eigenvalue γ of A⁻¹.
    pub(super) gamma: f64,
    /// The complex pairs αₖ ± iβₖ of A⁻¹, in the order of T's column pairs.
    pub(super) pairs: [(f64, f64); P],
    /// Error-estimate weights dᵢ (Hairer's DD): err = ((γ/h) I − J)⁻¹ (F0 + Σ dᵢ Zᵢ / h).
    pub(super) dd: [f64; S],
    /// Newton iterations per step (Hairer's NIT: 7 + ⌊2.5 (s − 3)⌋ in `radau.f`).
    pub(super) nit: usize,
    /// The tolerance exponent (s + 1)/(2s): rtol' = 0.1 rtol^expm.
    pub(super) expm: f64,
    /// rtol' ↦ rtol'^(1/expm − 1), the power in Newton's stopping tolerance
    /// max(10 u/rtol', min(0.03, rtol'^(1/expm − 1))): `radau5.f` writes it as a square
    /// root, and a square root may round otherwise than `powf(0.5)`.
    pub(super) newton_power: fn(f64) -> f64,
    /// How Newton's starting values are extrapolated.
    pub(super) extrapolation: Extrapolation,
    /// The dense output.
    pub(super) dense: DenseOutput,
    /// A step ends on the end of a prescribed spin-up ramp (see `radau9`'s module
    /// documentation: at order 9 the ramp's C² corner sets an error floor).
    pub(super) lands_on_ramp_end: bool,
}

/// The coordinate size on which the absolute tolerance is transformed as a relative one
/// (see [`transform_tolerances`]): the generalized coordinates of the scenes are of order
/// 1e-3–1, and the work-precision ladders and stability campaign run at atol = 1e-3 rtol,
/// where the transform is Hairer's.
pub(super) const ATOL_SCALE: f64 = 1e-3;

/// The smallest rtol the transform honours: Hairer refuses RTOL ≤ 10 UROUND.
pub(super) const MIN_RTOL: f64 = 10.0 * UROUND;

/// The tolerances (rtol', atol') the embedded error estimate (of order s, where the
/// solution is of order 2s − 1) is held to, for the user's (rtol, atol) and the exponent
/// expm = (s + 1)/(2s).
///
/// The relative part is Hairer's, rtol' = 0.1 rtol^expm. Hairer's `radau5.f`/`radau.f`
/// then set atol' = rtol'·atol/rtol, which treats atol as a relative tolerance on a
/// component of size atol/rtol: at a fixed atol, atol' = 0.1 atol rtol^(expm − 1) *grows*
/// as rtol tightens, and where the absolute part dominates the error grows with it (issue
/// 23: seed_spinup_omega10, atol 1e-10, radau5 error ×60 and fewer steps from rtol 1e-5 to
/// 1e-12). Here atol is transformed the way rtol is, on a component of the fixed size
/// [`ATOL_SCALE`]: atol' = Y·0.1·(atol/Y)^expm with Y = [`ATOL_SCALE`], independent of
/// rtol and monotone in atol. It equals Hairer's where atol = Y·rtol.
///
/// rtol must lie in [`MIN_RTOL`] ..= 1 (the model files and the CLI accept 1e-12 ..= 1).
pub(super) fn transform_tolerances(
    rtol: f64,
    atol: f64,
    expm: f64,
) -> Result<(f64, f64), IntegrateError> {
    if rtol.is_nan() || !(MIN_RTOL..=1.0).contains(&rtol) {
        return invalid(
            "rtol",
            rtol,
            "in 1e-15 ..= 1 (Hairer's transform: rtol > 10 u)",
        );
    }
    let rtol_t = 0.1 * rtol.powf(expm);
    let atol_t = ATOL_SCALE * 0.1 * (atol / ATOL_SCALE).powf(expm);
    Ok((rtol_t, atol_t))
}

/// Fixed or adaptive stepping.
#[derive(Clone, Debug)]
enum Stepping {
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
/// difference quotient of f along one explicit Euler step (norms weighted by `scal`);
/// `y_stage` is work space.
fn initial_step(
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
    fn decide(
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
    fn accepted(&mut self, h: f64, next: f64, keep_jacobian: bool) {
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
    fn retry(&mut self, h_new: f64) {
        if let Stepping::Adaptive { h, .. } = self {
            *h = h_new;
        }
    }
}

/// Why a Newton attempt gave up.
enum NewtonOutcome {
    Converged,
    /// Converging too slowly for this h: retry with h × factor.
    Shrink(f64),
    /// Diverging or too many iterations: retry with h / 2.
    Failed {
        increment: f64,
    },
}

/// Hairer's watch over the simplified Newton iteration of a step: the contraction θ of the
/// last iterates, faccon = θ/(1 − θ) carried from step to step, and the stopping tolerance
/// fnewt.
#[derive(Clone, Debug)]
struct Contraction {
    /// Stop when faccon·‖ΔW‖ ≤ fnewt.
    fnewt: f64,
    faccon: f64,
    /// The last contraction estimate (the Jacobian is kept while it stays below THET).
    theta: f64,
    dynold: f64,
    thqold: f64,
    /// Iterations allowed (Hairer's NIT).
    nit: usize,
}

impl Contraction {
    /// Before the first step.
    fn new(fnewt: f64, nit: usize) -> Self {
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
    fn start(&mut self) {
        self.faccon = self.faccon.max(UROUND).powf(0.8);
        self.theta = THET;
        (self.dynold, self.thqold) = (0.0, 0.0);
    }

    /// After iterate `newt` (from 1), whose finite scaled increment norm is `dyno`, before
    /// the increment is applied: the outcome when the iteration stops there — diverging
    /// (θ ≥ 0.99), or (`adaptive`) converging too slowly for this h. `exact`: one exact
    /// iteration, nothing to estimate.
    fn check(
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
    fn settled(&self, newt: usize, dyno: f64, exact: bool) -> Option<NewtonOutcome> {
        if exact || self.faccon * dyno <= self.fnewt {
            Some(NewtonOutcome::Converged)
        } else if newt == self.nit {
            Some(NewtonOutcome::Failed { increment: dyno })
        } else {
            None
        }
    }
}

/// Lagrange basis at θ (in units of the step, from its start) of the collocation
/// polynomial through the nodes 0, c₁, …, c_s: the polynomial is y₀ + Σ ℓⱼ(θ) Zⱼ (the
/// basis function of node 0 multiplies Z = 0 and is left out).
pub(super) fn lagrange<const S: usize>(c: &[f64; S], theta: f64) -> [f64; S] {
    lagrange_over(c, &node_differences(c), theta)
}

/// cⱼ − cₖ (row j, column k).
fn node_differences<const S: usize>(c: &[f64; S]) -> [[f64; S]; S] {
    std::array::from_fn(|j| std::array::from_fn(|k| c[j] - c[k]))
}

/// [`lagrange`] with the node differences `den` ([`node_differences`]) computed once: the
/// starting values take S bases a step.
fn lagrange_over<const S: usize>(c: &[f64; S], den: &[[f64; S]; S], theta: f64) -> [f64; S] {
    std::array::from_fn(|j| {
        let mut l = theta / c[j];
        for (k, (ck, d)) in c.iter().zip(&den[j]).enumerate() {
            if k != j {
                l *= (theta - ck) / d;
            }
        }
        l
    })
}

/// The reciprocals of the node differences of [`Extrapolation::DividedDifferences`] on the
/// nodes x = (1, c_{s−1}, …, c₁, 0): row k − 1 for the differences of order k, entry j for
/// the one over x_j … x_{j+k}, 1/(x_{j+k} − x_j), or 1/x_j where x_{j+k} is the node 0.
fn difference_reciprocals<const S: usize>(c: &[f64; S]) -> [[f64; S]; S] {
    let x: [f64; S] = std::array::from_fn(|j| c[S - 1 - j]);
    std::array::from_fn(|k| {
        let k = k + 1;
        std::array::from_fn(|j| {
            if j + k == S {
                1.0 / x[j]
            } else if j + k < S {
                1.0 / (x[j + k] - x[j])
            } else {
                0.0
            }
        })
    })
}

/// The divided differences of the collocation polynomial (minus y₀) of one coordinate with
/// the stage increments `z` (Zⱼ at cⱼ, 0 at 0): the leading one of each order 1 … s, the
/// Newton form on the nodes (1, c_{s−1}, …, c₁, 0) (Hairer's CONT). At the node 0 the
/// difference is taken the other way round, (dⱼ − dⱼ₊₁)/xⱼ, as `radau5.f` writes it (z₁/c₁
/// rather than (0 − z₁)/(0 − c₁)): the same value with the same bits, zeros' signs included.
fn divided_differences<const S: usize>(inv: &[[f64; S]; S], z: [f64; S]) -> [f64; S] {
    // Level 0: the values at x_j = c_{s−j}; the one at x_s = 0 is 0.
    let mut d: [f64; S] = std::array::from_fn(|j| z[S - 1 - j]);
    let mut lead = [0.0; S];
    // Plain ranges of constant length, so that the loops unroll (with inclusive ranges
    // they stayed rolled, bounds checks and all: 4x the instructions).
    for k in 1..=S {
        let last = S - k;
        for j in 0..last {
            d[j] = (d[j + 1] - d[j]) * inv[k - 1][j];
        }
        let next = if k == 1 { 0.0 } else { d[last + 1] };
        d[last] = (d[last] - next) * inv[k - 1][last];
        lead[k - 1] = d[0];
    }
    lead
}

/// The collocation polynomial's increment over y_new = y₀ + Z_s at `cq` (in units of its
/// step, from the step's end) from its divided differences `a` ([`divided_differences`];
/// `shift`[k] = x_k − 1, the nodes relative to the step's end): Horner, innermost first.
fn extrapolate_differences<const S: usize>(a: &[f64; S], shift: &[f64; S], cq: f64) -> f64 {
    let mut acc = a[S - 1];
    for k in (1..S).rev() {
        acc = a[k - 1] + (cq - shift[k]) * acc;
    }
    cq * acc
}

/// Σₖ w[k] x[k], left to right.
#[inline(always)]
fn dot<const S: usize>(w: &[f64; S], x: &[f64; S]) -> f64 {
    let mut acc = w[0] * x[0];
    for k in 1..S {
        acc += w[k] * x[k];
    }
    acc
}

/// The vectors as slices of `len` entries (the loops over them then drop their bounds
/// checks); in a loop rather than an array map, which ran out of line.
fn slices_mut<const S: usize>(v: &mut [Vec<f64>; S], len: usize) -> [&mut [f64]; S] {
    let mut out: [&mut [f64]; S] = std::array::from_fn(|_| <&mut [f64]>::default());
    for (o, v) in out.iter_mut().zip(v.iter_mut()) {
        *o = &mut v[..len];
    }
    out
}

/// out_r = Σ_k m[r][k] in_k for the s × s matrix m (T or T⁻¹).
fn transform<const S: usize>(m: &[[f64; S]; S], input: &[Vec<f64>; S], out: &mut [Vec<f64>; S]) {
    let len = input[0].len();
    // Slices of one length: no bounds checks in the loop.
    let x: [&[f64]; S] = std::array::from_fn(|k| &input[k][..len]);
    let mut out = slices_mut(out, len);
    for i in 0..len {
        let xi: [f64; S] = std::array::from_fn(|k| x[k][i]);
        for (row, o) in m.iter().zip(out.iter_mut()) {
            o[i] = dot(row, &xi);
        }
    }
}

/// `y` (and `f`) in groups of [`LANES`] stages through [`FirstOrder::eval_lanes`] (the same
/// results and counts as state by state), the remaining stages one by one.
fn evaluate_stages<const S: usize>(
    rhs: &mut FirstOrder,
    model: &dyn Model,
    ts: &[f64; S],
    y: &[Vec<f64>; S],
    f: &mut [Vec<f64>; S],
) -> Result<(), IntegrateError> {
    let full = S / LANES * LANES;
    for ((t, y), f) in ts[..full]
        .chunks_exact(LANES)
        .zip(y[..full].chunks_exact(LANES))
        .zip(f[..full].chunks_exact_mut(LANES))
    {
        if let ([t0, t1, t2, t3], [y0, y1, y2, y3], [f0, f1, f2, f3]) = (t, y, f) {
            rhs.eval_lanes(
                model,
                [*t0, *t1, *t2, *t3],
                [y0, y1, y2, y3],
                [f0, f1, f2, f3],
            )?;
        }
    }
    for ((t, y), f) in ts.iter().zip(y).zip(f.iter_mut()).skip(full) {
        rhs.eval(model, *t, y, f)?;
    }
    Ok(())
}

/// The factorizations of the reduced systems for one (h, Jacobian version): the real one
/// and one per complex pair.
struct Factors<const P: usize> {
    h: f64,
    version: u64,
    real: DenseLu<f64>,
    /// Every entry is `Some` (the factorization fails otherwise).
    complex: [Option<DenseLu<C64>>; P],
}

/// The step point (0: t₋₁, 1: t₀, 2: t₁) of each node of the two-step Hermite
/// interpolant: every point is a triple node (q, u, a).
const HERMITE_NODE: [usize; 9] = [0, 0, 0, 1, 1, 1, 2, 2, 2];

/// An s-stage Radau IIA method run adaptively or with a fixed step (see the module
/// documentation).
pub(super) struct RadauIIA<const S: usize, const P: usize> {
    tab: Tableau<S, P>,
    /// [`difference_reciprocals`] and [`node_differences`] of the nodes.
    diff_inv: [[f64; S]; S],
    node_diff: [[f64; S]; S],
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
    /// F at the start of the last step, and (t, y, F) at the start of the one before (the
    /// latter for [`DenseOutput::TwoStepHermite`]).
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
    factors: Option<Factors<P>>,
    /// Stage increments Z_i (2n each), transformed W = T⁻¹ Z, stage derivatives.
    z: [Vec<f64>; S],
    w: [Vec<f64>; S],
    fz: [Vec<f64>; S],
    /// The stage increments of the last accepted step: its collocation polynomial.
    zc: [Vec<f64>; S],
    /// Its divided differences ([`Extrapolation::DividedDifferences`]).
    cont: [Vec<f64>; S],
    scal: Vec<f64>,
    /// 1 / scal.
    inv_scal: Vec<f64>,
    y_stage: Vec<f64>,
    /// The stage values of a Newton iterate.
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

impl<const S: usize, const P: usize> RadauIIA<S, P> {
    /// The method `tab`, adaptive, from `settings` (`rtol`, `atol`, `controller`,
    /// `initial_step`, `max_step`, `min_step_rel`).
    pub(super) fn adaptive(
        tab: Tableau<S, P>,
        settings: &Settings,
    ) -> Result<Self, IntegrateError> {
        require_positive("min_step_rel", settings.min_step_rel)?;
        if let Some(h) = settings.initial_step {
            require_positive("initial_step", h)?;
        }
        let max_step = settings.max_step.unwrap_or(f64::INFINITY);
        if max_step.is_nan() || max_step <= 0.0 {
            return invalid("max_step", max_step, "> 0");
        }
        // The embedded estimate is of order s: err ∝ h^(s+1).
        let controller = StepController::new(settings.controller, S as u32)?.predictive();
        Self::with(
            tab,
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

    /// The method `tab` with the fixed step `settings.step` (Newton still to the tolerance
    /// that `rtol` sets).
    pub(super) fn fixed(tab: Tableau<S, P>, settings: &Settings) -> Result<Self, IntegrateError> {
        require_positive("step", settings.step)?;
        Self::with(tab, settings, Stepping::Fixed { h: settings.step })
    }

    fn with(
        tab: Tableau<S, P>,
        settings: &Settings,
        stepping: Stepping,
    ) -> Result<Self, IntegrateError> {
        const {
            assert!(
                S == 2 * P + 1,
                "s stages: one real eigenvalue and (s − 1)/2 pairs"
            )
        };
        require_positive("atol", settings.atol)?;
        let (rtol, atol) = transform_tolerances(settings.rtol, settings.atol, tab.expm)?;
        let fnewt = (10.0 * UROUND / rtol).max(0.03f64.min((tab.newton_power)(rtol)));
        Ok(RadauIIA {
            diff_inv: difference_reciprocals(&tab.c),
            node_diff: node_differences(&tab.c),
            newton: Contraction::new(fnewt, tab.nit),
            tab,
            stepping,
            rtol,
            atol,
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
            z: std::array::from_fn(|_| Vec::new()),
            w: std::array::from_fn(|_| Vec::new()),
            fz: std::array::from_fn(|_| Vec::new()),
            zc: std::array::from_fn(|_| Vec::new()),
            cont: std::array::from_fn(|_| Vec::new()),
            scal: Vec::new(),
            inv_scal: Vec::new(),
            y_stage: Vec::new(),
            y_stages: std::array::from_fn(|_| Vec::new()),
            g: std::array::from_fn(|_| Vec::new()),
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

    /// Hairer's starting step heuristic (as for the explicit methods), for the order 2s − 1.
    fn initial_step(&mut self, model: &dyn Model, max_step: f64) -> Result<f64, IntegrateError> {
        let rhs = self.rhs.as_mut().ok_or(IntegrateError::NotInitialized)?;
        let (t, y0, f0) = (self.track.t, &self.track.y, &self.f0);
        initial_step(
            rhs,
            model,
            (t, y0, f0),
            &self.scal,
            &mut self.y_stage,
            ((2 * S - 1) as f64, max_step),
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
    // This and the step's other parts are kept out of line: inlined into the one large
    // `Integrator::step` they ran ~6 % more instructions (callgrind, spin-up ramp).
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
        let real = newton_matrix(self.tab.gamma / h, j);
        if real.iter().any(|x| !x.is_finite()) {
            return Err(IntegrateError::NonFinite { t: self.track.t });
        }
        // A loop rather than an array map: the map ran out of line (~0.7 % of a radau9
        // run's instructions).
        let mut complex = [const { None }; P];
        for (lu, (a, b)) in complex.iter_mut().zip(self.tab.pairs) {
            *lu = DenseLu::new(n, newton_matrix(C64::new(a / h, b / h), j));
        }
        self.stats.factorizations += 1 + P;
        let (Some(real), true) = (DenseLu::new(n, real), complex.iter().all(Option::is_some))
        else {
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
        let c = &self.tab.c;
        match self.tab.extrapolation {
            Extrapolation::DividedDifferences => {
                // Z_s = p(1 + c_s r) − y_new in the Newton form about the step's end.
                let cq = c.map(|c| c * r);
                let shift: [f64; S] = std::array::from_fn(|k| c[S - 1 - k] - 1.0);
                let cont = &self.cont;
                for i in 0..cont[0].len() {
                    let a: [f64; S] = std::array::from_fn(|k| cont[k][i]);
                    for (z, cq) in self.z.iter_mut().zip(cq) {
                        z[i] = extrapolate_differences(&a, &shift, cq);
                    }
                }
            }
            Extrapolation::Lagrange => {
                // Z_s = p(1 + c_s r) − y_new, with y_new = y₀ + Z_s of the last step.
                let den = &self.node_diff;
                let weights: [[f64; S]; S] =
                    std::array::from_fn(|s| lagrange_over(c, den, 1.0 + c[s] * r));
                let zc = &self.zc;
                for i in 0..zc[0].len() {
                    let old: [f64; S] = std::array::from_fn(|j| zc[j][i]);
                    for (z, w) in self.z.iter_mut().zip(&weights) {
                        z[i] = dot(w, &old) - old[S - 1];
                    }
                }
            }
        }
        transform(&self.tab.ti, &self.z, &mut self.w);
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
        let ts = self.tab.c.map(|c| t + c * h);
        for newt in 1..=self.tab.nit {
            let rhs = self.rhs.as_mut().ok_or(IntegrateError::NotInitialized)?;
            for (ys, z) in self.y_stages.iter_mut().zip(&self.z) {
                for ((ys, y), z) in ys.iter_mut().zip(&self.track.y).zip(z) {
                    *ys = y + z;
                }
            }
            match evaluate_stages(rhs, model, &ts, &self.y_stages, &mut self.fz) {
                Ok(()) => {}
                Err(IntegrateError::NonFinite { .. }) => {
                    return Ok(NewtonOutcome::Failed {
                        increment: f64::INFINITY,
                    });
                }
                Err(e) => return Err(e),
            }
            // Right-hand sides T⁻¹F − (Λ/h) W, then the increments, in g.
            // (Empty vectors in its place: no allocation.)
            let mut g = std::mem::replace(&mut self.g, std::array::from_fn(|_| Vec::new()));
            transform(&self.tab.ti, &self.fz, &mut g);
            let sr = self.tab.gamma / h;
            let ab = self.tab.pairs.map(|(a, b)| (a / h, b / h));
            let w = &self.w;
            for i in 0..n2 {
                g[0][i] -= sr * w[0][i];
                for (k, (a, b)) in ab.iter().enumerate() {
                    let (re, im) = (1 + 2 * k, 2 + 2 * k);
                    let (w1, w2) = (w[re][i], w[im][i]);
                    g[re][i] -= a * w1 - b * w2;
                    g[im][i] -= b * w1 + a * w2;
                }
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
            transform(&self.tab.t, &self.w, &mut self.z);
            self.g = g;
            if let Some(outcome) = self.newton.settled(newt, dyno, exact) {
                return Ok(outcome);
            }
        }
        Ok(NewtonOutcome::Failed {
            increment: f64::INFINITY,
        })
    }

    /// Solve the real system for g[0] and the complex one of pair k for
    /// g[1 + 2k] + i g[2 + 2k], in place.
    #[inline(never)]
    fn solve_stages(&mut self, h: f64, g: &mut [Vec<f64>; S]) {
        let n = self.n;
        let Some(f) = &self.factors else { return };
        let j = &self.jac;
        let (x, y) = g[0].split_at_mut(n);
        reduced_solve(&f.real, self.tab.gamma / h, j, x, y, &mut self.rr);
        for (k, (&(a, b), lu)) in self.tab.pairs.iter().zip(&f.complex).enumerate() {
            let Some(lu) = lu else { continue };
            let sc = C64::new(a / h, b / h);
            let [r1, r2] = &mut self.rc;
            let (re, im) = (&g[1 + 2 * k], &g[2 + 2 * k]);
            for i in 0..n {
                r1[i] = C64::new(re[i], im[i]);
                r2[i] = C64::new(re[n + i], im[n + i]);
            }
            reduced_solve(lu, sc, j, r1, r2, &mut self.wc);
            for i in 0..n {
                (g[1 + 2 * k][i], g[2 + 2 * k][i]) = (r1[i].re, r1[i].im);
                (g[1 + 2 * k][n + i], g[2 + 2 * k][n + i]) = (r2[i].re, r2[i].im);
            }
        }
    }

    /// Hairer's error estimate (ESTRAD, ESTRAV): ((γ/h) I − J)⁻¹ (F0 + Σ dᵢ Zᵢ / h), once
    /// more through F after a rejection or on the first step.
    #[inline(never)]
    fn error_estimate(&mut self, model: &dyn Model, h: f64) -> Result<f64, IntegrateError> {
        let (n, n2) = (self.n, 2 * self.n);
        let z = &self.z;
        for (i, v) in self.f2.iter_mut().enumerate() {
            let zi: [f64; S] = std::array::from_fn(|k| z[k][i]);
            *v = dot(&self.tab.dd, &zi) / h;
        }
        for ((c, a), b) in self.err_cont.iter_mut().zip(&self.f2).zip(&self.f0) {
            *c = a + b;
        }
        let sr = self.tab.gamma / h;
        let solve = |cont: &mut [f64], rr: &mut [Vec<f64>; 2], fac: &Option<Factors<P>>| {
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

    /// The divided differences of the accepted step's collocation polynomial, from Z.
    #[inline(never)]
    fn store_differences(&mut self) {
        let len = self.z[0].len();
        // Slices of one length: no bounds checks in the loop.
        let z: [&[f64]; S] = std::array::from_fn(|k| &self.z[k][..len]);
        let mut cont = slices_mut(&mut self.cont, len);
        for i in 0..len {
            let lead = divided_differences(&self.diff_inv, std::array::from_fn(|k| z[k][i]));
            for (c, d) in cont.iter_mut().zip(lead) {
                c[i] = d;
            }
        }
    }

    /// Dense output over the last two steps: the Hermite interpolant of degree 8 in q
    /// through (q, u, a) at the three step points t₋₁ < t₀ < t₁ (see `radau9`'s module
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
        let two_step = matches!(self.tab.dense, DenseOutput::TwoStepHermite);
        let mut y_new = std::mem::take(&mut self.y_new);
        if two_step {
            self.y_prev2.copy_from_slice(&self.track.y_prev);
            self.t_prev2 = self.track.t_prev;
            std::mem::swap(&mut self.f0_prev2, &mut self.f0_prev);
        }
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
        if let Extrapolation::DividedDifferences = self.tab.extrapolation {
            self.store_differences();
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
        if two_step {
            self.update_hermite();
        }
        self.keep_jacobian = self.newton.theta <= THET;
        self.jac.fresh = false;
        Ok(())
    }

    /// The quintic Hermite interpolant of q through (q, u, a) at both ends of the last
    /// step, u its derivative ([`DenseOutput::QuinticHermite`]).
    fn interpolate_quintic(&self, t: f64, q: &mut [f64], u: &mut [f64]) {
        let (h, n) = (self.track.h_last, self.n);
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
            *qi = dot(&b, &data);
            *ui = dot(&d, &data);
        }
    }

    /// The two-step Hermite interpolant, or on the first step of a smooth piece the
    /// collocation polynomial ([`DenseOutput::TwoStepHermite`]).
    fn interpolate_two_step(&self, t: f64, q: &mut [f64], u: &mut [f64]) {
        let (h, n) = (self.track.h_last, self.n);
        if self.hermite_valid {
            // Newton's form, Horner with the derivative.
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
        // The collocation polynomial y₀ + Σ ℓⱼ(θ) Zⱼ.
        let w = lagrange(&self.tab.c, (t - self.track.t_prev) / h);
        let (y0, zc) = (&self.track.y_prev, &self.zc);
        for (i, out) in q.iter_mut().chain(u.iter_mut()).enumerate().take(2 * n) {
            let zi: [f64; S] = std::array::from_fn(|k| zc[k][i]);
            *out = y0[i] + dot(&w, &zi);
        }
    }
}

impl<const S: usize, const P: usize> super::Integrator for RadauIIA<S, P> {
    fn name(&self) -> &'static str {
        self.tab.name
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
        self.hermite = match self.tab.dense {
            DenseOutput::TwoStepHermite => vec![0.0; 9 * n],
            DenseOutput::QuinticHermite => Vec::new(),
        };
        self.hermite_valid = false;
        self.corner = match info.motion {
            crate::Motion::SpinUp {
                steady_rate,
                ramp_time,
            } if self.tab.lands_on_ramp_end && steady_rate != 0.0 && ramp_time > t0 => {
                Some(ramp_time)
            }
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
            .chain(self.cont.iter_mut())
            .chain(self.g.iter_mut())
            .chain(self.y_stages.iter_mut())
        {
            *v = vec![0.0; 2 * n];
        }
        self.scal = vec![0.0; 2 * n];
        self.inv_scal = vec![0.0; 2 * n];
        self.update_scale();
        self.y_stage = vec![0.0; 2 * n];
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
        self.newton = Contraction::new(self.newton.fnewt, self.tab.nit);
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
        let nit = self.tab.nit;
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
                            .decide(h, err, (self.last_newton, nit), self.first);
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
                            iterations: nit,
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
        if self.track.h_last == 0.0 {
            q.copy_from_slice(self.track.q());
            u.copy_from_slice(self.track.u());
            return;
        }
        match self.tab.dense {
            DenseOutput::QuinticHermite => self.interpolate_quintic(t, q, u),
            DenseOutput::TwoStepHermite => self.interpolate_two_step(t, q, u),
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

/// [`super::Integrator`] for a method that is a newtype over [`RadauIIA`]: every call the
/// engine's.
macro_rules! delegate_integrator {
    ($method:ty) => {
        impl $crate::integrate::Integrator for $method {
            #[inline]
            fn name(&self) -> &'static str {
                $crate::integrate::Integrator::name(&self.0)
            }

            #[inline]
            fn init(
                &mut self,
                model: &dyn $crate::Model,
                t0: f64,
                q0: &[f64],
                u0: &[f64],
            ) -> Result<(), $crate::integrate::IntegrateError> {
                $crate::integrate::Integrator::init(&mut self.0, model, t0, q0, u0)
            }

            #[inline]
            fn step(
                &mut self,
                model: &dyn $crate::Model,
                t_stop: f64,
            ) -> Result<(), $crate::integrate::IntegrateError> {
                $crate::integrate::Integrator::step(&mut self.0, model, t_stop)
            }

            #[inline]
            fn t(&self) -> f64 {
                $crate::integrate::Integrator::t(&self.0)
            }

            #[inline]
            fn q(&self) -> &[f64] {
                $crate::integrate::Integrator::q(&self.0)
            }

            #[inline]
            fn u(&self) -> &[f64] {
                $crate::integrate::Integrator::u(&self.0)
            }

            #[inline]
            fn last_step(&self) -> f64 {
                $crate::integrate::Integrator::last_step(&self.0)
            }

            #[inline]
            fn interpolate(&self, t: f64, q: &mut [f64], u: &mut [f64]) {
                $crate::integrate::Integrator::interpolate(&self.0, t, q, u)
            }

            #[inline]
            fn stats(&self) -> $crate::integrate::Stats {
                $crate::integrate::Integrator::stats(&self.0)
            }

            #[inline]
            fn stability_polynomial(&self) -> Option<&[f64]> {
                $crate::integrate::Integrator::stability_polynomial(&self.0)
            }
        }
    };
}
pub(super) use delegate_integrator;

#[cfg(test)]
pub(super) mod tests {
    use super::{
        Contraction, NewtonOutcome, Tableau, difference_reciprocals, divided_differences,
        extrapolate_differences, lagrange,
    };

    fn mul<const S: usize>(a: &[[f64; S]; S], b: &[[f64; S]; S]) -> [[f64; S]; S] {
        std::array::from_fn(|i| std::array::from_fn(|j| (0..S).map(|k| a[i][k] * b[k][j]).sum()))
    }

    /// Max |m − I|.
    fn off_identity<const S: usize>(m: &[[f64; S]; S]) -> f64 {
        let mut d: f64 = 0.0;
        for (i, row) in m.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                d = d.max((v - if i == j { 1.0 } else { 0.0 }).abs());
            }
        }
        d
    }

    /// That `tab` is the s-stage Radau IIA method with Butcher matrix `a`, as the engine
    /// reads it: nodes ascending to 1, C(s), B(2s − 1) but not B(2s), T⁻¹ T = I and
    /// A T Λ T⁻¹ = I with Λ = blockdiag(γ, [[αₖ, −βₖ], [βₖ, αₖ]]) from `gamma` and `pairs`,
    /// error weights of an embedded formula of order s (not s + 1), and `radau.f`'s NIT and
    /// tolerance exponent. `tol` bounds the rounding of the sums (larger for larger s).
    pub(in crate::integrate) fn assert_radau_iia<const S: usize, const P: usize>(
        tab: &Tableau<S, P>,
        a: &[[f64; S]; S],
        tol: f64,
    ) {
        let (c, s) = (&tab.c, S as i32);
        assert!(c.windows(2).all(|w| w[0] < w[1]) && c[0] > 0.0 && c[S - 1] == 1.0);
        for (i, row) in a.iter().enumerate() {
            for k in 1..=s {
                let lhs: f64 = row.iter().zip(c).map(|(a, c)| a * c.powi(k - 1)).sum();
                let d = lhs - c[i].powi(k) / f64::from(k);
                assert!(d.abs() < tol, "{}: C({k}) row {i} off by {d:e}", tab.name);
            }
        }
        let order = |w: &[f64; S], k: i32| {
            w.iter().zip(c).map(|(w, c)| w * c.powi(k - 1)).sum::<f64>() - 1.0 / f64::from(k)
        };
        for k in 1..=2 * s {
            let d = order(&a[S - 1], k).abs();
            assert!(
                (k < 2 * s) == (d < tol),
                "{}: B({k}) off by {d:e}",
                tab.name
            );
        }
        let id = off_identity(&mul(&tab.ti, &tab.t));
        assert!(id < tol * 100.0, "{}: T⁻¹ T off by {id:e}", tab.name);
        let mut lambda = [[0.0; S]; S];
        lambda[0][0] = tab.gamma;
        for (k, (al, be)) in tab.pairs.iter().enumerate() {
            let o = 1 + 2 * k;
            (lambda[o][o], lambda[o][o + 1]) = (*al, -be);
            (lambda[o + 1][o], lambda[o + 1][o + 1]) = (*be, *al);
        }
        let id = off_identity(&mul(a, &mul(&mul(&tab.t, &lambda), &tab.ti)));
        assert!(id < tol * 1000.0, "{}: A T Λ T⁻¹ off by {id:e}", tab.name);
        // b̂ = b + Aᵀ d/γ with γ₀ = 1/γ: γ₀ + Σ b̂ = 1 and Σ b̂ c^(k−1) = 1/k, k = 2..s.
        let bhat: [f64; S] = std::array::from_fn(|k| {
            a[S - 1][k] + (0..S).map(|j| a[j][k] * tab.dd[j] / tab.gamma).sum::<f64>()
        });
        let d = (1.0 / tab.gamma + bhat.iter().sum::<f64>() - 1.0).abs();
        assert!(
            d < tol * 100.0,
            "{}: embedded weights sum off by {d:e}",
            tab.name
        );
        for k in 2..=s + 1 {
            let d = order(&bhat, k).abs();
            assert!(
                (k <= s) == (d < tol * 100.0),
                "{}: embedded order condition {k} off by {d:e}",
                tab.name
            );
        }
        assert_eq!(tab.nit, 7 + (5 * (S - 3)) / 2, "{}: NIT", tab.name);
        assert_eq!(
            tab.expm,
            (S + 1) as f64 / (2 * S) as f64,
            "{}: EXPM",
            tab.name
        );
    }

    #[test]
    fn radau5_and_radau9_tableaus_are_their_radau_iia_methods() {
        use crate::integrate::{radau, radau9};
        assert_radau_iia(&radau::tableau(), &radau::coefficients::A, 1e-15);
        assert_radau_iia(&radau9::tableau(), &radau9::coefficients::A, 1e-15);
    }

    /// A few values with the awkward cases: zeros of both signs, equal neighbours.
    fn samples() -> Vec<[f64; 3]> {
        let mut v = vec![
            [0.0, 0.0, 0.0],
            [-0.0, 0.0, -0.0],
            [1.0, 1.0, 1.0],
            [0.0, 1e-300, -0.0],
            [3.0, -2.0, 5.0e-17],
        ];
        let mut x = 0.123_456_789f64;
        for _ in 0..200 {
            let z = std::array::from_fn(|_| {
                x = (x * 3.987_654_321 + 0.271_828).fract();
                (x - 0.5) * 10f64.powi((x * 20.0) as i32 - 10)
            });
            v.push(z);
        }
        v
    }

    #[test]
    fn divided_differences_are_radau5s_formulas_bit_for_bit() {
        use crate::integrate::radau::coefficients::{C1, C2};
        let c = [C1, C2, 1.0];
        let inv = difference_reciprocals(&c);
        let shift: [f64; 3] = std::array::from_fn(|k| c[2 - k] - 1.0);
        for z in samples() {
            // radau5.f's CONT after a step and its starting values (as `radau5` wrote them).
            let (z1, z2, z3) = (z[0], z[1], z[2]);
            let c1 = (z2 - z3) * (1.0 / (C2 - 1.0));
            let ak = (z1 - z2) * (1.0 / (C1 - C2));
            let acont3 = (ak - z1 * (1.0 / C1)) * (1.0 / C2);
            let c2 = (ak - c1) * (1.0 / (C1 - 1.0));
            let want = [c1, c2, c2 - acont3];
            let got = divided_differences(&inv, z);
            assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "{z:?}");
            for r in [0.5, 1.0, 1.7] {
                let (c1q, c2q, c3q) = (C1 * r, C2 * r, r);
                let (a1, a2, a3) = (want[0], want[1], want[2]);
                for cq in [c1q, c2q, c3q] {
                    let old = cq * (a1 + (cq - (C2 - 1.0)) * (a2 + (cq - (C1 - 1.0)) * a3));
                    let new = extrapolate_differences(&got, &shift, cq);
                    assert_eq!(new.to_bits(), old.to_bits(), "{z:?} at {cq}");
                }
            }
        }
    }

    #[test]
    fn both_extrapolations_are_the_collocation_polynomial() {
        // radau9's nodes: the divided differences and the Lagrange basis extrapolate the
        // same polynomial (to rounding), and both interpolate Z at the nodes.
        use crate::integrate::radau9::coefficients::{C, S};
        let inv = difference_reciprocals(&C);
        let shift: [f64; S] = std::array::from_fn(|k| C[S - 1 - k] - 1.0);
        let z = [0.3, -1.2, 0.7, 2.5, -0.4];
        let d = divided_differences(&inv, z);
        for theta in [0.2, 1.0, 1.3, 2.0] {
            let w = lagrange(&C, theta);
            let by_lagrange = w.iter().zip(z).map(|(w, z)| w * z).sum::<f64>() - z[S - 1];
            let by_differences = extrapolate_differences(&d, &shift, theta - 1.0);
            assert!(
                (by_lagrange - by_differences).abs() < 1e-12,
                "θ = {theta}: {by_lagrange} vs {by_differences}"
            );
        }
        for (j, c) in C.into_iter().enumerate() {
            let p = extrapolate_differences(&d, &shift, c - 1.0) + z[S - 1];
            assert!((p - z[j]).abs() < 1e-13, "p(c_{j}) = {p} vs {}", z[j]);
        }
    }

    #[test]
    fn newton_watch_shrinks_h_by_hairers_factor_also_at_the_last_iterate() {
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
}
