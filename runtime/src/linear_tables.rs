//! Table-driven evaluation of equations that are linear in the state, for large models.
//!
//! Above a size threshold the generator emits a linear model's forcing as a table instead
//! of unrolled code: `y = Σ_h ω^a_h ω̇^b_h (c_h + A_h q + B_h u)`, with A_h, B_h in
//! coordinate (COO) form. Compile time then stays flat and the evaluation streams through
//! its data; the cost is one multiply-add per nonzero, as for the unrolled code. The
//! acceleration's table, with the constant M⁻¹ multiplied in, is built from it once, when
//! first used ([`premultiplied`]).

use std::borrow::Cow;

/// One hub monomial ω^a ω̇^b and its terms.
#[derive(Clone, Debug, PartialEq)]
pub struct HubTerm {
    /// Exponent of ω.
    pub omega: u8,
    /// Exponent of ω̇.
    pub omega_dot: u8,
    /// Constant part c_h: (row, value).
    pub constant: Cow<'static, [(u32, f64)]>,
    /// A_h entries: (row, column, value), multiplying q, in column order.
    pub q: Cow<'static, [(u32, u32, f64)]>,
    /// A_h as a dense column-major n × n matrix when it is mostly nonzero (then `q` is
    /// empty): a column-oriented update that vectorises.
    pub q_dense: Cow<'static, [f64]>,
    /// B_h entries: (row, column, value), multiplying u.
    pub u: Cow<'static, [(u32, u32, f64)]>,
}

/// A linear table: the outputs' length and the hub terms.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearTable {
    /// Length of the output.
    pub len: usize,
    /// Hub terms.
    pub terms: Cow<'static, [HubTerm]>,
}

/// The table of T y, y the table `table` (n rows) and T the inverse of the constant n × n
/// matrix `m` (column-major): a linear model's acceleration M⁻¹ f from its forcing's
/// table, what the generated code builds once, on first use. Exact zeros of the products
/// are left out (a diagonal M keeps the forcing's sparsity); an A_h more than a quarter
/// full is dense, as the generator lays out the forcing. `None` when `m` is singular.
pub fn premultiplied(table: &LinearTable, m: &[f64]) -> Option<LinearTable> {
    let n = table.len;
    let (mut work, mut t) = (vec![0.0; n * n], vec![0.0; n * n]);
    if !kanegen_core::coef::invert(m, n, &mut work, &mut t) {
        return None;
    }
    // T times one column x (entries (row, value)), as a dense column.
    let column = |x: &mut dyn Iterator<Item = (usize, f64)>, out: &mut [f64]| {
        out.fill(0.0);
        for (j, v) in x {
            for (i, o) in out.iter_mut().enumerate() {
                *o += t[i + j * n] * v;
            }
        }
    };
    let sparse = |dense: &[f64]| -> Vec<(u32, u32, f64)> {
        let mut e = Vec::new();
        for c in 0..n {
            for r in 0..n {
                let v = dense[r + c * n];
                if v != 0.0 {
                    e.push((r as u32, c as u32, v));
                }
            }
        }
        e
    };
    let matrix = |entries: &[(u32, u32, f64)], dense: &[f64]| -> Vec<f64> {
        let mut out = vec![0.0; n * n];
        let mut col = vec![0.0; n];
        for c in 0..n {
            let mut x: Vec<(usize, f64)> = entries
                .iter()
                .filter(|e| e.1 as usize == c)
                .map(|e| (e.0 as usize, e.2))
                .collect();
            if !dense.is_empty() {
                x.extend((0..n).map(|r| (r, dense[r + c * n])).filter(|e| e.1 != 0.0));
            }
            column(&mut x.into_iter(), &mut col);
            out[c * n..(c + 1) * n].copy_from_slice(&col);
        }
        out
    };
    let terms = table
        .terms
        .iter()
        .map(|h| {
            let mut c = vec![0.0; n];
            column(
                &mut h.constant.iter().map(|&(r, v)| (r as usize, v)),
                &mut c,
            );
            let constant: Vec<(u32, f64)> = c
                .iter()
                .enumerate()
                .filter(|e| *e.1 != 0.0)
                .map(|(r, &v)| (r as u32, v))
                .collect();
            let a = matrix(&h.q, &h.q_dense);
            let nonzero = a.iter().filter(|v| **v != 0.0).count();
            let (q, q_dense) = if 4 * nonzero > n * n {
                (Vec::new(), a)
            } else {
                (sparse(&a), Vec::new())
            };
            let u = sparse(&matrix(&h.u, &[]));
            HubTerm {
                omega: h.omega,
                omega_dot: h.omega_dot,
                constant: constant.into(),
                q: q.into(),
                q_dense: q_dense.into(),
                u: u.into(),
            }
        })
        .collect::<Vec<_>>();
    Some(LinearTable {
        len: n,
        terms: terms.into(),
    })
}

fn hub(t: &HubTerm, spin: (f64, f64)) -> f64 {
    spin.0.powi(i32::from(t.omega)) * spin.1.powi(i32::from(t.omega_dot))
}

/// `out = Σ_h hub_h (c_h + A_h q + B_h u)`.
pub fn eval(table: &LinearTable, spin: (f64, f64), q: &[f64], u: &[f64], out: &mut [f64]) {
    let out = &mut out[..table.len];
    out.fill(0.0);
    let n = table.len;
    for t in table.terms.iter() {
        let h = hub(t, spin);
        for &(r, v) in t.constant.iter() {
            out[r as usize] += h * v;
        }
        if !t.q_dense.is_empty() {
            for (col, &qc) in t.q_dense.chunks_exact(n).zip(&q[..n]) {
                let x = h * qc;
                for (o, &a) in out.iter_mut().zip(col) {
                    *o += a * x;
                }
            }
        }
        for &(r, c, v) in t.q.iter() {
            out[r as usize] += h * v * q[c as usize];
        }
        for &(r, c, v) in t.u.iter() {
            out[r as usize] += h * v * u[c as usize];
        }
    }
}

/// The Jacobian of [`eval`] with respect to q (`wrt_u = false`) or u (n × n, column-major).
pub fn jacobian(table: &LinearTable, spin: (f64, f64), wrt_u: bool, out: &mut [f64]) {
    let n = table.len;
    let out = &mut out[..n * n];
    out.fill(0.0);
    for t in table.terms.iter() {
        let h = hub(t, spin);
        if !wrt_u {
            for (o, &a) in out.iter_mut().zip(t.q_dense.iter()) {
                *o += h * a;
            }
        }
        for &(r, c, v) in if wrt_u { t.u.iter() } else { t.q.iter() } {
            out[r as usize + c as usize * n] += h * v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn evaluates_hub_weighted_affine_terms() {
        static T: [HubTerm; 2] = [
            HubTerm {
                omega: 0,
                omega_dot: 0,
                constant: Cow::Borrowed(&[]),
                q: Cow::Borrowed(&[(0, 0, -2.0), (1, 0, 1.0)]),
                q_dense: Cow::Borrowed(&[]),
                u: Cow::Borrowed(&[]),
            },
            HubTerm {
                omega: 2,
                omega_dot: 0,
                constant: Cow::Borrowed(&[(0, 0.5)]),
                q: Cow::Borrowed(&[]),
                q_dense: Cow::Borrowed(&[0.0, 0.0, 0.0, 3.0]),
                u: Cow::Borrowed(&[(0, 1, 1.0)]),
            },
        ];
        let table = LinearTable {
            len: 2,
            terms: Cow::Borrowed(&T),
        };
        let mut y = [0.0; 2];
        eval(&table, (2.0, 0.0), &[1.0, 0.1], &[0.0, 7.0], &mut y);
        assert_eq!(y, [-2.0 + 4.0 * (0.5 + 7.0), 1.0 + 4.0 * 0.3]);
        let mut j = [0.0; 4];
        jacobian(&table, (2.0, 0.0), false, &mut j);
        assert_eq!(j, [-2.0, 1.0, 0.0, 12.0]);
        // M = [[2, 0], [1, 4]]: M⁻¹ y equals the table of M⁻¹ times each term.
        let m = [2.0, 1.0, 0.0, 4.0];
        let pre = premultiplied(&table, &m).expect("M is regular");
        let mut z = [0.0; 2];
        eval(&pre, (2.0, 0.0), &[1.0, 0.1], &[0.0, 7.0], &mut z);
        let want = [y[0] / 2.0, (y[1] - y[0] / 2.0) / 4.0];
        for (a, b) in z.iter().zip(want) {
            assert!((a - b).abs() < 1e-14, "{z:?} vs {want:?}");
        }
        assert!(premultiplied(&table, &[1.0, 2.0, 2.0, 4.0]).is_none());
    }
}
