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
//! used for rtol: the error is measured against rtol' = 0.1 rtol^(2/3), which makes the
//! achieved error follow the requested rtol; atol is transformed the same way on a
//! component of size 1e-3, atol' = 1e-3 · 0.1 (atol/1e-3)^(2/3), not Hairer's
//! rtol'·atol/rtol, which loosens atol' as rtol tightens (see `transform_tolerances` in
//! the engine; the two agree at atol = 1e-3 rtol). rtol must lie in 1e-15 ..= 1.
//!
//! Two departures exploit the structure of M(t, q) u̇ = f, q̇ = u. The Jacobian of
//! y' = F(y) = (u, M⁻¹f) is J = [[0, I], [M⁻¹K, M⁻¹f_u]] with K = ∂f/∂q − ∂(M a)/∂q, so each
//! system σ I − J (σ = γ/h real or (α + iβ)/h complex) reduces exactly to the n × n system
//! (σ² M − σ f_u − K) x = M (r₂ + σ r₁) − f_u r₁, y = σ x − r₁ — half the dimension and no
//! M⁻¹ in the matrix (the structure of Hairer's `M1 = N/2` option). The step-size
//! controller is the one shared by every adaptive method ([`StepController`](super::StepController), in its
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
//!
//! The stepping is the Radau IIA engine that [`Radau9`](super::Radau9) runs too
//! (`radau_iia`); this module gives its data: the coefficients below, NIT = 7, the
//! tolerance exponent 2/3 with Newton's tolerance from √rtol', Newton's starting values
//! from the divided differences of the last collocation polynomial (Hairer's CONT), and
//! the quintic Hermite dense output.

use super::radau_iia::{DenseOutput, Extrapolation, RadauIIA, Tableau, delegate_integrator};
use super::{IntegrateError, Settings};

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

/// Radau5 as data for the engine: Hairer's `radau5` with NIT = 7, the tolerance exponent
/// 2/3 and Newton's tolerance with √rtol', the collocation polynomial kept as its divided
/// differences, the quintic Hermite dense output.
pub(super) fn tableau() -> Tableau<3, 1> {
    let (gamma, alpha, beta) = coefficients::eigenvalues();
    Tableau {
        name: "radau5",
        c: [C1, C2, 1.0],
        t: T,
        ti: TI,
        gamma,
        pairs: [(alpha, beta)],
        dd: DD,
        nit: 7,
        expm: 2.0 / 3.0,
        newton_power: f64::sqrt,
        extrapolation: Extrapolation::DividedDifferences,
        dense: DenseOutput::QuinticHermite,
        lands_on_ramp_end: false,
    }
}

/// Radau IIA order 5 (see the module documentation).
pub struct Radau5(RadauIIA<3, 1>);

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
        RadauIIA::adaptive(tableau(), settings).map(Radau5)
    }

    /// Radau5 with the fixed step `settings.step` (Newton still to the tolerance that
    /// `rtol` sets), for convergence studies.
    ///
    /// # Errors
    /// [`IntegrateError::InvalidSetting`] for an out-of-range setting.
    pub fn fixed(settings: &Settings) -> Result<Self, IntegrateError> {
        RadauIIA::fixed(tableau(), settings).map(Radau5)
    }
}

delegate_integrator!(Radau5);

#[cfg(test)]
mod tests {
    use super::coefficients::*;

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
