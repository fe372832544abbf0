//! Linear stability of explicit methods: where their stability polynomial leaves the unit
//! disc, and the largest step a linearized model allows.
//!
//! An explicit RK method applied to y' = λy multiplies y by R(hλ) per step, R the stability
//! polynomial ([`super::Tableau::stability_polynomial`]). For a model linearized at (t, q, u),
//! the eigenvalues λ of the companion matrix
//!
//! ```text
//! A = [ 0                       I      ]
//!     [ M⁻¹(∂f/∂q − ∂(M u̇)/∂q)   M⁻¹∂f/∂u ]
//! ```
//!
//! give the limit h_max = min over λ of r(λ/|λ|)/|λ|, r(d) the distance from 0 to the edge
//! of {|R| ≤ 1} along the ray d. Eigenvalues with Re λ > 0 (a physical instability, which no
//! step cures) and λ = 0 are skipped.
//!
//! Measured edges (tests/stability.rs): RK4 leaves the disc on the imaginary axis at
//! 2√2 ≈ 2.8284 and on the real axis at −2.7853. DOPRI5's 5th-order solution,
//! R(z) = Σ_{k≤5} z^k/k! + z⁶/600, is stable on the real axis down to −3.3066 (the
//! often-quoted "3.3"), but on the imaginary axis only up to ≈ 0.997: there
//! |R(iy)| − 1 turns positive, though it stays below 1e-2 up to y ≈ 1.7 (|R(2i)| = 1.032),
//! so undamped modes between 1/|λ| and ~2/|λ| grow slowly rather than explode.

use nalgebra::{Complex, DMatrix, Schur};

use super::{IntegrateError, linalg_error};
use crate::Model;
use crate::linalg::LinearSolver;

/// |R| may exceed 1 by this much before a point counts as unstable (rounding in R).
const SLACK: f64 = 1e-9;

fn modulus(poly: &[f64], z: Complex<f64>) -> f64 {
    poly.iter()
        .rev()
        .fold(Complex::new(0.0, 0.0), |acc, &c| acc * z + c)
        .norm()
}

/// Distance from 0 along the unit direction `d` to the first point where |R| > 1.
///
/// Returns +∞ if R stays bounded by 1 on the whole ray (only possible for R constant).
pub fn stability_radius(poly: &[f64], d: Complex<f64>) -> f64 {
    let d = d / d.norm();
    // Beyond this radius the leading term dominates: |R| > 1 everywhere.
    let Some((&lead, lower)) = poly
        .split_last()
        .filter(|(l, _)| **l != 0.0 && poly.len() > 1)
    else {
        return f64::INFINITY;
    };
    let mut r_max: f64 = 1.0;
    while lead.abs() * r_max.powi(lower.len() as i32)
        <= 1.0
            + lower
                .iter()
                .enumerate()
                .map(|(k, c)| c.abs() * r_max.powi(k as i32))
                .sum::<f64>()
    {
        r_max *= 2.0;
    }
    let unstable = |r: f64| modulus(poly, d * r) > 1.0 + SLACK;
    const SAMPLES: usize = 8192;
    let mut lo = 0.0;
    for i in 1..=SAMPLES {
        let r = r_max * i as f64 / SAMPLES as f64;
        if unstable(r) {
            let mut hi = r;
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if unstable(mid) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            return lo;
        }
        lo = r;
    }
    r_max
}

/// Half-length of the stability interval of `poly` on the imaginary axis.
pub fn imaginary_limit(poly: &[f64]) -> f64 {
    stability_radius(poly, Complex::new(0.0, 1.0))
}

/// Length of the stability interval of `poly` on the negative real axis.
pub fn real_limit(poly: &[f64]) -> f64 {
    stability_radius(poly, Complex::new(-1.0, 0.0))
}

/// Eigenvalues of the model linearized at (t, q, u) (the companion matrix of the module
/// documentation, 2n × 2n).
///
/// # Errors
/// A singular or non-finite mass matrix, or a Schur iteration that does not converge
/// ([`IntegrateError::NonFinite`] then).
pub fn linearized_eigenvalues(
    model: &dyn Model,
    t: f64,
    q: &[f64],
    u: &[f64],
) -> Result<Vec<Complex<f64>>, IntegrateError> {
    let info = model.info();
    let n = info.dof();
    let mut m = vec![0.0; n * n];
    let hub = info.hub_at(t);
    model.mass(hub, q, &mut m);
    let mut mass = LinearSolver::new(n, info.mass_symmetric);
    mass.factor(&m)
        .map_err(|e| linalg_error(t, "mass matrix", e))?;
    let solve = |b: &mut [f64]| {
        mass.solve_in_place(b)
            .map_err(|e| linalg_error(t, "mass matrix", e))
    };
    let mut accel = vec![0.0; n];
    model.forcing(hub, q, u, &mut accel);
    solve(&mut accel)?;
    let (mut fq, mut fu, mut mvq) = (vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n * n]);
    let (mut m_all, mut f_all) = (vec![0.0; n * n], vec![0.0; n]);
    model.evaluate_all(hub, q, u, &mut m_all, &mut f_all, &mut fq, &mut fu);
    if !info.mass_constant {
        model.mass_v_dq(hub, q, &accel, &mut mvq);
    }
    let mut a = DMatrix::<f64>::zeros(2 * n, 2 * n);
    for c in 0..n {
        a[(c, n + c)] = 1.0;
        let mut col_q: Vec<f64> = (0..n).map(|r| fq[r + c * n] - mvq[r + c * n]).collect();
        let mut col_u: Vec<f64> = fu[c * n..(c + 1) * n].to_vec();
        solve(&mut col_q)?;
        solve(&mut col_u)?;
        for r in 0..n {
            a[(n + r, c)] = col_q[r];
            a[(n + r, n + c)] = col_u[r];
        }
    }
    if a.iter().any(|x| !x.is_finite()) {
        return Err(IntegrateError::NonFinite { t });
    }
    let schur = Schur::try_new(a, f64::EPSILON, 10_000).ok_or(IntegrateError::NonFinite { t })?;
    Ok(schur.complex_eigenvalues().iter().copied().collect())
}

/// Largest step h with |R(hλ)| ≤ 1 for every eigenvalue λ that does not grow physically
/// (Re λ ≤ 1e-8 |λ|); `None` when no eigenvalue limits the step.
pub fn explicit_step_limit(poly: &[f64], eigenvalues: &[Complex<f64>]) -> Option<f64> {
    eigenvalues
        .iter()
        .filter(|l| l.norm() > 0.0 && l.re <= 1e-8 * l.norm())
        .map(|l| stability_radius(poly, *l) / l.norm())
        .filter(|h| h.is_finite())
        .min_by(f64::total_cmp)
}
