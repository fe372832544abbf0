//! Dense linear solves for the integrators: M x = b and Newton systems J δ = −R.
//!
//! Matrices arrive as column-major slices (the layout of [`crate::Model`]). A
//! [`LinearSolver`] factors with Cholesky when the caller declares the matrix symmetric
//! (falling back to LU when Cholesky fails, i.e. the matrix is symmetric but not positive
//! definite) and with partially pivoted LU otherwise. It keeps a copy of the matrix it
//! factored and skips the factorization when asked to factor the same matrix again, so a
//! matrix that stops changing (constant mass, a linear model after spin-up) is factored once.
//! [`MassSolver`] adds the model's mass-matrix evaluation, skipped entirely for
//! `info.mass_constant` models after the first call.

use std::fmt;

use nalgebra::{DMatrix, DVectorViewMut, Dyn, LU};

use crate::{Model, ModelInfo};

/// Why a dense solve failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LinalgError {
    /// The matrix has a NaN or infinite entry (usually: the state has diverged).
    NonFinite,
    /// The matrix is singular (a zero pivot in LU).
    Singular,
    /// `solve_in_place` was called before a successful `factor`.
    NotFactored,
}

impl fmt::Display for LinalgError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            LinalgError::NonFinite => "matrix has a non-finite entry",
            LinalgError::Singular => "matrix is singular",
            LinalgError::NotFactored => "matrix was not factored",
        })
    }
}

impl std::error::Error for LinalgError {}

enum Factorization {
    /// A diagonal matrix (modal masses of orthogonal modes): the reciprocals.
    Diagonal(Vec<f64>),
    /// The Cholesky factor of [`cholesky_into`], in a buffer the solver keeps: a
    /// state-dependent mass matrix is factored at every right-hand side, and nalgebra's
    /// `Cholesky::new` (a fresh `DMatrix`, strided column solves) was a fifth of a
    /// kane1987_beam run.
    Cholesky(Vec<f64>),
    Lu(LU<f64, Dyn, Dyn>),
}

/// A factored n × n matrix, refactored only when the matrix changes.
pub struct LinearSolver {
    n: usize,
    symmetric: bool,
    factorization: Option<Factorization>,
    factored: Vec<f64>,
    factorizations: usize,
}

impl LinearSolver {
    /// A solver for n × n matrices; `symmetric` selects Cholesky (only the lower triangle is
    /// read then).
    pub fn new(n: usize, symmetric: bool) -> Self {
        LinearSolver {
            n,
            symmetric,
            factorization: None,
            factored: Vec::with_capacity(n * n),
            factorizations: 0,
        }
    }

    /// Factor `a` (column-major, n × n), unless it equals the matrix factored last.
    ///
    /// # Errors
    /// [`LinalgError::NonFinite`] or [`LinalgError::Singular`]; the solver is then left
    /// unfactored.
    ///
    /// # Panics
    /// If `a.len() != n * n`.
    pub fn factor(&mut self, a: &[f64]) -> Result<(), LinalgError> {
        if self.factorization.is_some() && self.factored == a {
            return Ok(());
        }
        self.factor_new(a)?;
        self.factored.clear();
        self.factored.extend_from_slice(a);
        Ok(())
    }

    /// Factor `a` without looking for reuse: for matrices that change at every call (a
    /// state-dependent mass matrix), where comparing with and copying the last matrix is
    /// pure overhead. A later [`LinearSolver::factor`] will not reuse this factorization.
    ///
    /// # Errors
    /// As [`LinearSolver::factor`].
    ///
    /// # Panics
    /// If `a.len() != n * n`.
    pub fn factor_new(&mut self, a: &[f64]) -> Result<(), LinalgError> {
        let n = self.n;
        assert_eq!(
            a.len(),
            n * n,
            "LinearSolver::factor: matrix has the wrong size"
        );
        let spare = match self.factorization.take() {
            Some(Factorization::Cholesky(buffer)) => buffer,
            _ => Vec::new(),
        };
        self.factored.clear();
        if !all_finite(a) {
            return Err(LinalgError::NonFinite);
        }
        let factorization = if is_diagonal(n, |k| a[k]) {
            let d: Vec<f64> = (0..n).map(|i| a[i + i * n]).collect();
            if d.contains(&0.0) {
                return Err(LinalgError::Singular);
            }
            Factorization::Diagonal(d.iter().map(|x| 1.0 / x).collect())
        } else {
            let cholesky = if self.symmetric {
                let mut l = spare;
                cholesky_into(a, n, &mut l).then_some(Factorization::Cholesky(l))
            } else {
                None
            };
            match cholesky {
                Some(c) => c,
                None => {
                    let lu = LU::new(DMatrix::from_column_slice(n, n, a));
                    if !lu.is_invertible() {
                        return Err(LinalgError::Singular);
                    }
                    Factorization::Lu(lu)
                }
            }
        };
        self.factorization = Some(factorization);
        self.factorizations += 1;
        Ok(())
    }

    /// Overwrite `b` with the solution x of A x = b for the last factored A.
    ///
    /// # Errors
    /// [`LinalgError::NotFactored`] before a successful [`LinearSolver::factor`].
    ///
    /// # Panics
    /// If `b.len() != n`.
    pub fn solve_in_place(&self, b: &mut [f64]) -> Result<(), LinalgError> {
        assert_eq!(
            b.len(),
            self.n,
            "LinearSolver::solve_in_place: wrong length"
        );
        match &self.factorization {
            Some(Factorization::Diagonal(inv)) => {
                for (x, d) in b.iter_mut().zip(inv) {
                    *x *= d;
                }
                return Ok(());
            }
            Some(Factorization::Cholesky(l)) => {
                cholesky_solve(l, self.n, b);
                return Ok(());
            }
            _ => {}
        }
        let mut x = DVectorViewMut::from_slice(b, self.n);
        match &self.factorization {
            None => Err(LinalgError::NotFactored),
            Some(Factorization::Diagonal(_) | Factorization::Cholesky(_)) => Ok(()),
            Some(Factorization::Lu(lu)) => {
                if lu.solve_mut(&mut x) {
                    Ok(())
                } else {
                    Err(LinalgError::Singular)
                }
            }
        }
    }

    /// True after a successful [`LinearSolver::factor`].
    pub fn is_factored(&self) -> bool {
        self.factorization.is_some()
    }

    /// Number of factorizations actually performed (reuses not counted).
    pub fn factorizations(&self) -> usize {
        self.factorizations
    }
}

/// True when the n × n column-major matrix with entries `entry(r + c n)` has zeros off
/// its diagonal: what decides the mass solver's diagonal shortcut (also for a lane of
/// several matrices, `integrate::FirstOrder::eval_lanes`). Column by column, stopping at
/// the first nonzero (this runs at every right-hand side of a state-dependent M).
pub(crate) fn is_diagonal(n: usize, entry: impl Fn(usize) -> f64) -> bool {
    (0..n).all(|c| (0..n).all(|r| r == c || entry(r + c * n) == 0.0))
}

/// True when every entry is finite: x·0 is 0 for a finite x and NaN otherwise, summed
/// in four independent lanes without a branch per entry (this runs at every right-hand
/// side of a state-dependent M; the short-circuiting `all` was a third of the factoring's
/// overhead).
fn all_finite(a: &[f64]) -> bool {
    let (chunks, rest) = a.as_chunks::<4>();
    let mut lanes = [0.0f64; 4];
    for c in chunks {
        for (l, x) in lanes.iter_mut().zip(c) {
            *l += x * 0.0;
        }
    }
    let tail: f64 = rest.iter().map(|x| x * 0.0).sum();
    (lanes.iter().sum::<f64>() + tail) == 0.0
}

/// Factor the symmetric `a` (column-major n × n; only its lower triangle is read) as
/// A = L Lᵀ into `l`: L lower triangular, column-major, its diagonal holding 1/L_jj.
/// False when a pivot is not positive (or NaN): the matrix is not positive definite.
/// Sizes up to 16 run on fixed-size arrays, where the compiler unrolls the loops and
/// drops the bounds checks (an 8 × 8 factor and solve: about 5× fewer instructions than
/// the same loops over slices).
pub(crate) fn cholesky_into(a: &[f64], n: usize, l: &mut Vec<f64>) -> bool {
    l.clear();
    l.extend_from_slice(&a[..n * n]);
    cholesky_in_place(l, n)
}

/// [`cholesky_into`] in place: `a` (n × n, column-major) is overwritten by the factor.
pub(crate) fn cholesky_in_place(a: &mut [f64], n: usize) -> bool {
    macro_rules! fixed {
        ($($n:literal)*) => {
            match n {
                $($n => cholesky_fixed::<$n>(a),)*
                _ => cholesky_any(a, n),
            }
        };
    }
    fixed!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
}

/// Overwrite `b` with (L Lᵀ)⁻¹ b for the factor of [`cholesky_into`].
pub(crate) fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
    macro_rules! fixed {
        ($($n:literal)*) => {
            match n {
                $($n => solve_fixed::<$n>(l, b),)*
                _ => solve_any(l, n, b),
            }
        };
    }
    fixed!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
}

fn cholesky_fixed<const N: usize>(a: &mut [f64]) -> bool {
    // Columns as arrays: c[j][i] = L[i, j].
    let (cols, _) = a.as_chunks_mut::<N>();
    match <&mut [[f64; N]; N]>::try_from(cols) {
        Ok(c) => factor_columns(c).is_some(),
        Err(_) => cholesky_any(a, N),
    }
}

fn solve_fixed<const N: usize>(l: &[f64], b: &mut [f64]) {
    let (cols, _) = l.as_chunks::<N>();
    match (
        <&[[f64; N]; N]>::try_from(cols),
        <&mut [f64; N]>::try_from(&mut b[..N]),
    ) {
        (Ok(c), Ok(x)) => solve_columns(c, x),
        _ => solve_any(l, N, b),
    }
}

fn cholesky_any(l: &mut [f64], n: usize) -> bool {
    factor_slices(l, n).is_some()
}

fn solve_any(l: &[f64], n: usize, b: &mut [f64]) {
    solve_slices(l, n, b)
}

/// What the Cholesky loops need of an entry: `f64`, or
/// [`Lanes`](crate::lanes::Lanes) for several matrices at once (each operation the
/// scalar one, lane by lane, so a lane's factor is bit for bit the one-matrix factor).
pub(crate) trait Entry:
    Copy + std::ops::Sub<Output = Self> + std::ops::Mul<Output = Self>
{
    /// Which of the matrices are positive definite so far (one flag, or one per lane).
    type Pivots: Copy;
    /// All of them (before the first pivot).
    const ALL: Self::Pivots;
    /// `pivots` without the matrices whose pivot `self` is not positive (or NaN); `None`
    /// when none is left, where the factorization stops.
    fn keep(self, pivots: Self::Pivots) -> Option<Self::Pivots>;
    /// 1 / √self, what the factor's diagonal holds.
    fn inv_sqrt(self) -> Self;
}

impl Entry for f64 {
    type Pivots = bool;
    const ALL: bool = true;
    #[inline(always)]
    fn keep(self, pivots: bool) -> Option<bool> {
        (!(self.is_nan() || self <= 0.0)).then_some(pivots)
    }
    #[inline(always)]
    fn inv_sqrt(self) -> f64 {
        1.0 / self.sqrt()
    }
}

/// Factor the columns `c` (c[j][i] = A[i, j], lower triangle read) in place as
/// A = L Lᵀ, the diagonal holding 1/L_jj.
pub(crate) fn factor_columns<T: Entry, const N: usize>(c: &mut [[T; N]; N]) -> Option<T::Pivots> {
    let mut pivots = T::ALL;
    for j in 0..N {
        // Columns 0..j are final; column j is being computed.
        let (done, rest) = c.split_at_mut(j);
        let cj = &mut rest[0];
        let mut d = cj[j];
        for ck in done.iter() {
            d = d - ck[j] * ck[j];
        }
        pivots = d.keep(pivots)?;
        let inv = d.inv_sqrt();
        cj[j] = inv;
        for i in j + 1..N {
            let mut s = cj[i];
            for ck in done.iter() {
                s = s - ck[i] * ck[j];
            }
            cj[i] = s * inv;
        }
    }
    Some(pivots)
}

/// Overwrite `x` with (L Lᵀ)⁻¹ x for the factor of [`factor_columns`]: L y = x by
/// columns, then Lᵀ x = y by rows of Lᵀ (columns of L).
pub(crate) fn solve_columns<T: Entry, const N: usize>(c: &[[T; N]; N], x: &mut [T; N]) {
    for j in 0..N {
        x[j] = x[j] * c[j][j];
        for i in j + 1..N {
            x[i] = x[i] - c[j][i] * x[j];
        }
    }
    for j in (0..N).rev() {
        let mut s = x[j];
        for i in j + 1..N {
            s = s - c[j][i] * x[i];
        }
        x[j] = s * c[j][j];
    }
}

/// [`factor_columns`] for an n known at run time, over a column-major slice.
pub(crate) fn factor_slices<T: Entry>(l: &mut [T], n: usize) -> Option<T::Pivots> {
    let mut pivots = T::ALL;
    for j in 0..n {
        let mut d = l[j + j * n];
        for k in 0..j {
            d = d - l[j + k * n] * l[j + k * n];
        }
        pivots = d.keep(pivots)?;
        let inv = d.inv_sqrt();
        l[j + j * n] = inv;
        for i in j + 1..n {
            let mut s = l[i + j * n];
            for k in 0..j {
                s = s - l[i + k * n] * l[j + k * n];
            }
            l[i + j * n] = s * inv;
        }
    }
    Some(pivots)
}

/// [`solve_columns`] for an n known at run time.
pub(crate) fn solve_slices<T: Entry>(l: &[T], n: usize, b: &mut [T]) {
    for j in 0..n {
        b[j] = b[j] * l[j + j * n];
        for i in j + 1..n {
            b[i] = b[i] - l[i + j * n] * b[j];
        }
    }
    for j in (0..n).rev() {
        let mut s = b[j];
        for i in j + 1..n {
            s = s - l[i + j * n] * b[i];
        }
        b[j] = s * l[j + j * n];
    }
}

/// The model's mass matrix with its factorization: u̇ = M(t, q)⁻¹ f.
pub struct MassSolver {
    n: usize,
    constant: bool,
    evaluated: bool,
    matrix: Vec<f64>,
    solver: LinearSolver,
    evaluations: usize,
}

impl MassSolver {
    /// A solver for `info`'s mass matrix: Cholesky when `info.mass_symmetric`, one
    /// evaluation and one factorization in all when `info.mass_constant`.
    pub fn new(info: &ModelInfo) -> Self {
        let n = info.dof();
        MassSolver {
            n,
            constant: info.mass_constant,
            evaluated: false,
            matrix: vec![0.0; n * n],
            solver: LinearSolver::new(n, info.mass_symmetric),
            evaluations: 0,
        }
    }

    /// M(t, q), column-major (evaluated unless the mass is constant and already known).
    pub fn evaluate(&mut self, model: &dyn Model, t: f64, q: &[f64]) -> &[f64] {
        if !(self.constant && self.evaluated) {
            model.mass(model.info().hub_at(t), q, &mut self.matrix);
            self.evaluations += 1;
            self.evaluated = true;
        }
        &self.matrix
    }

    /// Overwrite `b` with M(t, q)⁻¹ b.
    ///
    /// # Errors
    /// See [`LinearSolver::factor`].
    pub fn solve(
        &mut self,
        model: &dyn Model,
        t: f64,
        q: &[f64],
        b: &mut [f64],
    ) -> Result<(), LinalgError> {
        debug_assert_eq!(b.len(), self.n);
        let known = self.constant && self.evaluated && self.solver.is_factored();
        if !known {
            self.evaluate(model, t, q);
            if self.constant {
                self.solver.factor(&self.matrix)?;
            } else {
                // A state-dependent M changes at every call: no reuse check.
                self.solver.factor_new(&self.matrix)?;
            }
        }
        self.solver.solve_in_place(b)
    }

    /// Number of mass-matrix evaluations.
    pub fn evaluations(&self) -> usize {
        self.evaluations
    }

    /// Number of mass-matrix factorizations.
    pub fn factorizations(&self) -> usize {
        self.solver.factorizations()
    }
}

/// The inverse of a column-major n × n matrix (LU with partial pivoting); `None` when it
/// is singular or not finite. What a model with run-time parameters computes once per
/// parameter set where a folded model has the inverse in its coefficients.
pub fn inverse(n: usize, m: &[f64]) -> Option<Vec<f64>> {
    let a = nalgebra::DMatrix::from_column_slice(n, n, &m[..n * n]);
    let inv = a.lu().try_inverse()?;
    inv.iter()
        .all(|x| x.is_finite())
        .then(|| inv.as_slice().to_vec())
}

pub use kanegen_core::gains::{NO_COMPOUND, gains};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_entries_are_found_at_every_position() {
        for len in 0..21usize {
            let a: Vec<f64> = (0..len).map(|i| (i as f64 - 7.5) * 1e300).collect();
            assert!(all_finite(&a), "len {len}");
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                for at in 0..len {
                    let mut b = a.clone();
                    b[at] = bad;
                    assert!(!all_finite(&b), "{bad} at {at} of {len}");
                }
            }
        }
        assert!(all_finite(&[-0.0, f64::MIN, f64::MAX, 5e-324]));
    }

    #[test]
    fn cholesky_lu_and_reuse() {
        // [[4, 1], [1, 3]] x = [1, 2] → x = [1/11, 7/11].
        let a = [4.0, 1.0, 1.0, 3.0];
        for symmetric in [true, false] {
            let mut s = LinearSolver::new(2, symmetric);
            s.factor(&a).unwrap();
            s.factor(&a).unwrap();
            assert_eq!(s.factorizations(), 1);
            let mut b = [1.0, 2.0];
            s.solve_in_place(&mut b).unwrap();
            assert!((b[0] - 1.0 / 11.0).abs() < 1e-15 && (b[1] - 7.0 / 11.0).abs() < 1e-15);
        }
    }

    #[test]
    fn cholesky_matches_lu_at_fixed_and_general_sizes() {
        // A = B Bᵀ + n I for a seeded B: symmetric positive definite, at the sizes that run
        // on fixed arrays (≤ 16) and beyond.
        for n in [1usize, 2, 5, 8, 16, 17, 30] {
            let mut seed = 12345u64 + n as u64;
            let mut rand = || {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            };
            let b: Vec<f64> = (0..n * n).map(|_| rand()).collect();
            let mut a = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    a[i + j * n] = (0..n).map(|k| b[i + k * n] * b[j + k * n]).sum::<f64>()
                        + if i == j { n as f64 } else { 0.0 };
                }
            }
            let rhs: Vec<f64> = (0..n).map(|_| rand()).collect();
            let mut x_chol = rhs.clone();
            let mut chol = LinearSolver::new(n, true);
            chol.factor(&a).unwrap();
            assert!(n == 1 || matches!(chol.factorization, Some(Factorization::Cholesky(_))));
            chol.solve_in_place(&mut x_chol).unwrap();
            let mut x_lu = rhs.clone();
            let mut lu = LinearSolver::new(n, false);
            lu.factor(&a).unwrap();
            lu.solve_in_place(&mut x_lu).unwrap();
            for (c, l) in x_chol.iter().zip(&x_lu) {
                assert!((c - l).abs() < 1e-13, "n = {n}: {c} vs {l}");
            }
        }
    }

    #[test]
    fn indefinite_symmetric_falls_back_to_lu() {
        let a = [0.0, 1.0, 1.0, 0.0];
        let mut s = LinearSolver::new(2, true);
        s.factor(&a).unwrap();
        let mut b = [2.0, 3.0];
        s.solve_in_place(&mut b).unwrap();
        assert_eq!(b, [3.0, 2.0]);
    }

    #[test]
    fn singular_and_non_finite_are_errors() {
        let mut s = LinearSolver::new(2, false);
        assert_eq!(s.factor(&[1.0, 2.0, 2.0, 4.0]), Err(LinalgError::Singular));
        assert_eq!(
            s.factor(&[1.0, f64::NAN, 0.0, 1.0]),
            Err(LinalgError::NonFinite)
        );
        assert_eq!(
            s.solve_in_place(&mut [1.0, 1.0]),
            Err(LinalgError::NotFactored)
        );
    }

    #[test]
    fn diagonal_matrices_take_the_reciprocal_path() {
        let mut s = LinearSolver::new(3, true);
        s.factor(&[2.0, 0.0, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0, 0.5])
            .unwrap();
        assert!(matches!(s.factorization, Some(Factorization::Diagonal(_))));
        let mut b = [1.0, 1.0, 1.0];
        s.solve_in_place(&mut b).unwrap();
        assert_eq!(b, [0.5, 0.25, 2.0]);
        assert_eq!(
            s.factor(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
            Err(LinalgError::Singular)
        );
    }
}
