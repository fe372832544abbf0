//! Radau IIA of order 9 (five stages), adaptive, for stiff problems: [`Radau9`].
//!
//! The s = 5 member of Hairer & Wanner's variable-order `RADAU` code (*Solving ODEs II*,
//! §IV.8, and `radau.f`), run by the same Radau IIA engine (`radau_iia`) as
//! [`Radau5`](super::Radau5) (s = 3), this module giving its data:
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
//!   rtol' = 0.1 rtol^0.6 (`radau5`'s 2/3 for s = 3); atol' = 1e-3 · 0.1 (atol/1e-3)^0.6,
//!   where `RADAU` has rtol' · atol/rtol (the same at atol = 1e-3 rtol; Hairer's grows as
//!   rtol tightens at a fixed atol, and the error with it);
//! - Newton stops at faccon·‖ΔW‖ ≤ max(10 u/rtol', min(0.03, rtol'^(1/0.6 − 1))), with at
//!   most NIT = 7 + ⌊2.5 (s − 3)⌋ = 12 iterations;
//! - the error estimate is the embedded one of order s, γ₀ h f(y₀) + Σ eᵢ Zᵢ with
//!   γ₀ = 1/γ, filtered through ((γ/h) I − J)⁻¹ and refined once more through f after a
//!   rejection or on the first step; the controller ([`StepController`](super::StepController), predictive, safety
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

use super::radau_iia::{DenseOutput, Extrapolation, RadauIIA, Tableau, delegate_integrator};
use super::{IntegrateError, Settings};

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

/// Radau9 as data for the engine: `RADAU`'s s = 5 member with NIT = 7 + ⌊2.5 (s − 3)⌋ = 12
/// and the tolerance exponent (s + 1)/(2s) = 0.6, Newton's starting values from the
/// Lagrange basis, the two-step Hermite dense output, and a step ending on the end of a
/// spin-up ramp.
pub(super) fn tableau() -> Tableau<S, 2> {
    /// RADAU's tolerance exponent (s + 1)/(2s).
    const EXPM: f64 = 0.6;
    Tableau {
        name: "radau9",
        c: C,
        t: T,
        ti: TI,
        gamma: GAMMA,
        pairs: [(ALPHA[0], BETA[0]), (ALPHA[1], BETA[1])],
        dd: DD,
        nit: 12,
        expm: EXPM,
        newton_power: |rtol| rtol.powf(1.0 / EXPM - 1.0),
        extrapolation: Extrapolation::Lagrange,
        dense: DenseOutput::TwoStepHermite,
        lands_on_ramp_end: true,
    }
}

/// Radau IIA order 9 (see the module documentation).
pub struct Radau9(RadauIIA<S, 2>);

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
        RadauIIA::adaptive(tableau(), settings).map(Radau9)
    }

    /// Radau9 with the fixed step `settings.step` (Newton still to the tolerance that
    /// `rtol` sets), for convergence studies.
    ///
    /// # Errors
    /// [`IntegrateError::InvalidSetting`] for an out-of-range setting.
    pub fn fixed(settings: &Settings) -> Result<Self, IntegrateError> {
        RadauIIA::fixed(tableau(), settings).map(Radau9)
    }
}

delegate_integrator!(Radau9);

#[cfg(test)]
mod tests {
    use super::super::radau_iia::lagrange;
    use super::coefficients::*;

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
            let w = lagrange(&C, c);
            for (k, v) in w.iter().enumerate() {
                let e = if j == k { 1.0 } else { 0.0 };
                assert!((v - e).abs() < 1e-13, "ℓ_{k}(c_{j}) = {v}");
            }
        }
        assert!(lagrange(&C, 0.0).iter().all(|v| *v == 0.0));
        // Degree 5: reproduces θ ↦ θ⁵ (zero at node 0).
        let th = 0.37;
        let p: f64 = lagrange(&C, th)
            .iter()
            .zip(C)
            .map(|(w, c)| w * c.powi(5))
            .sum();
        assert!((p - th.powi(5)).abs() < 1e-14);
    }
}
