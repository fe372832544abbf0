//! The linear algebra of the Radau IIA methods: the Jacobian pieces of M(t, q) u̇ = f,
//! q̇ = u, the small dense LU (real and complex) and the reduced solve of (σ I − J) through
//! the n × n matrix σ²M − σ f_u − K (see [`Radau5`](super::Radau5)'s module documentation).

use nalgebra::ComplexField;

use super::Stats;
use crate::Model;

/// The largest n whose LU, solves and reduced right-hand sides run on fixed-size arrays
/// (the `fixed!` lists below go up to it).
const FIXED_MAX: usize = 16;

/// Jacobian pieces at the point they were evaluated: M, f_u and K = ∂f/∂q − ∂(M a)/∂q.
#[derive(Default)]
pub(super) struct Jacobian {
    pub(super) m: Vec<f64>,
    pub(super) fu: Vec<f64>,
    pub(super) k: Vec<f64>,
    /// Bumped whenever the pieces change (the factorizations record the version they used).
    pub(super) version: u64,
    /// Evaluated at the start of the current step.
    pub(super) fresh: bool,
    /// The nonzero entries (row, column, value) of M and f_u, for the right-hand sides of
    /// the reduced systems (a modal mass is often diagonal, f_u sparse).
    m_nz: Vec<(usize, usize, f64)>,
    fu_nz: Vec<(usize, usize, f64)>,
    /// The previous M and f_u of a linear model, to detect that they stopped changing.
    previous: Vec<f64>,
    /// The Jacobian did not change between the last two evaluations (linear models).
    pub(super) constant: bool,
    /// Work space of the evaluation: f, ∂f/∂q, ∂(M v)/∂q.
    jf: Vec<f64>,
    jfq: Vec<f64>,
    jmvq: Vec<f64>,
}

impl Jacobian {
    /// Zeroed pieces for n degrees of freedom.
    pub(super) fn new(n: usize) -> Self {
        Jacobian {
            m: vec![0.0; n * n],
            fu: vec![0.0; n * n],
            k: vec![0.0; n * n],
            jf: vec![0.0; n],
            jfq: vec![0.0; n * n],
            jmvq: vec![0.0; n * n],
            ..Jacobian::default()
        }
    }

    /// Evaluate the pieces at (t, y) with y = (q, u); `accel` is M⁻¹f there (for ∂(M a)/∂q
    /// when M varies). `linear`: compare with the last evaluation to set
    /// [`Jacobian::constant`] (the version is then kept when nothing changed).
    #[inline(never)]
    pub(super) fn evaluate(
        &mut self,
        model: &dyn Model,
        (t, y, accel): (f64, &[f64], &[f64]),
        linear: bool,
        mass_constant: bool,
        stats: &mut Stats,
    ) {
        let n = self.jf.len();
        let (q, u) = y.split_at(n);
        let hub = model.info().hub_at(t);
        model.evaluate_all(
            hub,
            q,
            u,
            &mut self.m,
            &mut self.jf,
            &mut self.jfq,
            &mut self.fu,
        );
        stats.rhs_evals += 1;
        stats.mass_evals += 1;
        stats.jac_evals += 1;
        if !mass_constant {
            model.mass_v_dq(hub, q, accel, &mut self.jmvq);
            for (fq, m) in self.jfq.iter_mut().zip(&self.jmvq) {
                *fq -= m;
            }
        }
        let unchanged = linear && self.version > 0 && self.jfq == self.k && {
            let old = &self.previous;
            old[..n * n] == self.m[..] && old[n * n..] == self.fu[..]
        };
        std::mem::swap(&mut self.k, &mut self.jfq);
        if linear {
            self.previous.clear();
            self.previous.extend_from_slice(&self.m);
            self.previous.extend_from_slice(&self.fu);
        }
        self.constant = unchanged;
        if !unchanged {
            self.version += 1;
            // Only the general reduced solve reads them; up to FIXED_MAX it is dense.
            if n > FIXED_MAX {
                self.index_nonzeros(n);
            }
        }
        self.fresh = true;
    }

    #[inline(never)]
    fn index_nonzeros(&mut self, n: usize) {
        for (nz, a) in [(&mut self.m_nz, &self.m), (&mut self.fu_nz, &self.fu)] {
            nz.clear();
            // Column by column (no division per entry: this runs on every new Jacobian).
            for (c, col) in a.chunks_exact(n.max(1)).enumerate() {
                nz.extend(
                    col.iter()
                        .enumerate()
                        .filter(|(_, v)| **v != 0.0)
                        .map(|(r, v)| (r, c, *v)),
                );
            }
        }
    }
}

/// LU with partial pivoting of a small dense column-major matrix, real or complex: at the
/// sizes of the scenes (n ≤ 30) plain loops are several times faster than a general
/// library factorization, and an s-stage method factors (s + 1)/2 matrices whenever h or J
/// changes.
pub(super) struct DenseLu<T> {
    n: usize,
    lu: Vec<T>,
    piv: Vec<usize>,
}

impl<T: ComplexField<RealField = f64> + Copy> DenseLu<T> {
    /// Factor `a` (n × n, column-major); `None` when a pivot is zero.
    // This and the step's other parts are kept out of line: inlined into the one large
    // `Integrator::step` they ran ~6 % more instructions (callgrind, spin-up ramp).
    #[inline(never)]
    pub(super) fn new(n: usize, mut a: Vec<T>) -> Option<Self> {
        let mut piv = vec![0; n];
        macro_rules! fixed {
            ($($n:literal)*) => {
                match n {
                    $($n => lu_fixed::<T, $n>(&mut a, &mut piv),)*
                    _ => lu_any(n, &mut a, &mut piv),
                }
            };
        }
        fixed!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16).then_some(DenseLu { n, lu: a, piv })
    }

    /// Overwrite `b` with A⁻¹ b.
    #[inline(never)]
    pub(super) fn solve(&self, b: &mut [T]) {
        macro_rules! fixed {
            ($($n:literal)*) => {
                match self.n {
                    $($n => solve_fixed::<T, $n>(&self.lu, &self.piv, b),)*
                    n => solve_any(n, &self.lu, &self.piv, b),
                }
            };
        }
        fixed!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
    }
}

// The LU loops, for any n and (the same operations in the same order) for n ≤ 16 on
// fixed-size arrays, where the compiler unrolls them and drops the bounds checks: an
// 8 × 8 complex solve ran ~1200 instructions over slices.

/// Partial-pivoting LU of the column-major n × n `a` in place; false at a zero pivot.
fn lu_any<T: ComplexField<RealField = f64> + Copy>(
    n: usize,
    a: &mut [T],
    piv: &mut [usize],
) -> bool {
    for k in 0..n {
        let (mut p, mut best) = (k, 0.0);
        for i in k..n {
            let m = a[i + k * n].norm1();
            if m > best {
                (p, best) = (i, m);
            }
        }
        if best == 0.0 || !best.is_finite() {
            return false;
        }
        piv[k] = p;
        if p != k {
            for j in 0..n {
                a.swap(k + j * n, p + j * n);
            }
        }
        let inv = T::one() / a[k + k * n];
        for x in &mut a[k * n + k + 1..(k + 1) * n] {
            *x *= inv;
        }
        // Columns j > k: a[k+1.., j] −= l_k a[k, j], over slices (no bounds checks in
        // the inner loop).
        let (left, right) = a.split_at_mut((k + 1) * n);
        let lk = &left[k * n + k + 1..];
        for col in right.chunks_exact_mut(n) {
            let akj = col[k];
            if akj != T::zero() {
                for (x, &l) in col[k + 1..].iter_mut().zip(lk) {
                    *x -= l * akj;
                }
            }
        }
    }
    true
}

/// [`lu_any`] for n = N.
fn lu_fixed<T: ComplexField<RealField = f64> + Copy, const N: usize>(
    a: &mut [T],
    piv: &mut [usize],
) -> bool {
    let (cols, _) = a.as_chunks_mut::<N>();
    let Ok(c) = <&mut [[T; N]; N]>::try_from(cols) else {
        return lu_any(N, a, piv);
    };
    for k in 0..N {
        let (mut p, mut best) = (k, 0.0);
        for (i, x) in c[k].iter().enumerate().skip(k) {
            let m = x.norm1();
            if m > best {
                (p, best) = (i, m);
            }
        }
        if best == 0.0 || !best.is_finite() {
            return false;
        }
        piv[k] = p;
        if p != k {
            for col in c.iter_mut() {
                col.swap(k, p);
            }
        }
        let inv = T::one() / c[k][k];
        for x in &mut c[k][k + 1..] {
            *x *= inv;
        }
        let lk = c[k];
        for col in c[k + 1..].iter_mut() {
            let akj = col[k];
            if akj != T::zero() {
                for i in k + 1..N {
                    col[i] -= lk[i] * akj;
                }
            }
        }
    }
    true
}

/// Overwrite `b` with A⁻¹ b for the factors of [`lu_any`].
fn solve_any<T: ComplexField<RealField = f64> + Copy>(
    n: usize,
    a: &[T],
    piv: &[usize],
    b: &mut [T],
) {
    for (k, &p) in piv.iter().enumerate() {
        b.swap(k, p);
    }
    for k in 0..n {
        let (head, tail) = b[..n].split_at_mut(k + 1);
        let bk = head[k];
        for (x, &l) in tail.iter_mut().zip(&a[k * n + k + 1..(k + 1) * n]) {
            *x -= l * bk;
        }
    }
    for k in (0..n).rev() {
        let (head, tail) = b[..n].split_at_mut(k);
        tail[0] /= a[k + k * n];
        let bk = tail[0];
        for (x, &u) in head.iter_mut().zip(&a[k * n..k * n + k]) {
            *x -= u * bk;
        }
    }
}

/// [`solve_any`] for n = N.
fn solve_fixed<T: ComplexField<RealField = f64> + Copy, const N: usize>(
    a: &[T],
    piv: &[usize],
    b: &mut [T],
) {
    let (cols, _) = a.as_chunks::<N>();
    let (Ok(c), Ok(x)) = (
        <&[[T; N]; N]>::try_from(cols),
        <&mut [T; N]>::try_from(&mut b[..N]),
    ) else {
        return solve_any(N, a, piv, b);
    };
    for (k, &p) in piv.iter().enumerate() {
        x.swap(k, p);
    }
    for k in 0..N {
        let bk = x[k];
        for i in k + 1..N {
            x[i] -= c[k][i] * bk;
        }
    }
    for k in (0..N).rev() {
        x[k] /= c[k][k];
        let bk = x[k];
        for i in 0..k {
            x[i] -= c[k][i] * bk;
        }
    }
}

/// Solve (σ I − J) [x; y] = [r1; r2] in place through the factored n × n matrix
/// σ²M − σ f_u − K: x = S⁻¹ (M (r2 + σ r1) − f_u r1), y = σ x − r1.
pub(super) fn reduced_solve<T: ComplexField<RealField = f64> + Copy>(
    lu: &DenseLu<T>,
    sigma: T,
    j: &Jacobian,
    r1: &mut [T],
    r2: &mut [T],
    work: &mut [Vec<T>; 2],
) {
    macro_rules! fixed {
        ($($n:literal)*) => {
            match r1.len() {
                $($n => reduced_solve_fixed::<T, $n>(lu, sigma, j, r1, r2),)*
                _ => reduced_solve_any(lu, sigma, j, r1, r2, work),
            }
        };
    }
    fixed!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
}

/// [`reduced_solve`] over the nonzeros of M and f_u.
fn reduced_solve_any<T: ComplexField<RealField = f64> + Copy>(
    lu: &DenseLu<T>,
    sigma: T,
    j: &Jacobian,
    r1: &mut [T],
    r2: &mut [T],
    work: &mut [Vec<T>; 2],
) {
    let n = r1.len();
    let [s, rhs] = work;
    s.resize(n, T::zero());
    rhs.resize(n, T::zero());
    for i in 0..n {
        s[i] = r2[i] + sigma * r1[i];
    }
    // rhs = M s − f_u r1 over the nonzero entries.
    rhs.fill(T::zero());
    for &(r, c, v) in &j.m_nz {
        rhs[r] += s[c].scale(v);
    }
    for &(r, c, v) in &j.fu_nz {
        rhs[r] -= r1[c].scale(v);
    }
    lu.solve(rhs);
    for i in 0..n {
        r2[i] = sigma * rhs[i] - r1[i];
        r1[i] = rhs[i];
    }
}

/// [`reduced_solve`] for n = N on fixed-size arrays: M s − f_u r1 as dense products (at
/// these sizes cheaper than walking the nonzeros; the zeros add exact zeros).
fn reduced_solve_fixed<T: ComplexField<RealField = f64> + Copy, const N: usize>(
    lu: &DenseLu<T>,
    sigma: T,
    j: &Jacobian,
    r1: &mut [T],
    r2: &mut [T],
) {
    // The halves of one stage vector (n each): a mismatch is a bug of the caller.
    let r1 = <&mut [T; N]>::try_from(r1).expect("r1 has n entries");
    let r2 = <&mut [T; N]>::try_from(r2).expect("r2 has n entries");
    let (m, _) = j.m.as_chunks::<N>();
    let (fu, _) = j.fu.as_chunks::<N>();
    let mut s = [T::zero(); N];
    for i in 0..N {
        s[i] = r2[i] + sigma * r1[i];
    }
    let mut rhs = [T::zero(); N];
    for (col, &sc) in m.iter().zip(&s) {
        for (x, &v) in rhs.iter_mut().zip(col) {
            *x += sc.scale(v);
        }
    }
    for (col, &rc) in fu.iter().zip(r1.iter()) {
        for (x, &v) in rhs.iter_mut().zip(col) {
            *x -= rc.scale(v);
        }
    }
    lu.solve(&mut rhs);
    for i in 0..N {
        r2[i] = sigma * rhs[i] - r1[i];
        r1[i] = rhs[i];
    }
}

/// σ²M − σ f_u − K (column-major), the reduced Newton matrix for the shift σ.
// Inlined into the factorization, as it was when radau9 had it: out of line it ran ~0.6 %
// more of a radau9 run's instructions.
#[inline(always)]
pub(super) fn newton_matrix<F: ComplexField<RealField = f64> + Copy>(
    sigma: F,
    j: &Jacobian,
) -> Vec<F> {
    let s2 = sigma * sigma;
    j.m.iter()
        .zip(&j.fu)
        .zip(&j.k)
        .map(|((m, fu), k)| s2.scale(*m) - sigma.scale(*fu) - F::from_real(*k))
        .collect()
}
