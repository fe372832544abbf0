//! Table-driven evaluation of equations that are linear in the state, for large models.
//!
//! Above a size threshold the generator emits a linear model's forcing (and its
//! acceleration, with the constant M⁻¹ folded in) as tables instead of unrolled code:
//! `y = Σ_h ω^a_h ω̇^b_h (c_h + A_h q + B_h u)`, with A_h, B_h in coordinate (COO) form.
//! Compile time then stays flat and the evaluation streams through its data; the cost is
//! one multiply-add per nonzero, as for the unrolled code.

/// One hub monomial ω^a ω̇^b and its terms.
#[derive(Clone, Copy, Debug)]
pub struct HubTerm {
    /// Exponent of ω.
    pub omega: u8,
    /// Exponent of ω̇.
    pub omega_dot: u8,
    /// Constant part c_h: (row, value).
    pub constant: &'static [(u32, f64)],
    /// A_h entries: (row, column, value), multiplying q, in column order.
    pub q: &'static [(u32, u32, f64)],
    /// A_h as a dense column-major n × n matrix when it is mostly nonzero (then `q` is
    /// empty): a column-oriented update that vectorises.
    pub q_dense: &'static [f64],
    /// B_h entries: (row, column, value), multiplying u.
    pub u: &'static [(u32, u32, f64)],
}

/// A linear table: the outputs' length and the hub terms.
#[derive(Clone, Copy, Debug)]
pub struct LinearTable {
    /// Length of the output.
    pub len: usize,
    /// Hub terms.
    pub terms: &'static [HubTerm],
}

fn hub(t: &HubTerm, spin: (f64, f64)) -> f64 {
    spin.0.powi(i32::from(t.omega)) * spin.1.powi(i32::from(t.omega_dot))
}

/// `out = Σ_h hub_h (c_h + A_h q + B_h u)`.
pub fn eval(table: &LinearTable, spin: (f64, f64), q: &[f64], u: &[f64], out: &mut [f64]) {
    let out = &mut out[..table.len];
    out.fill(0.0);
    let n = table.len;
    for t in table.terms {
        let h = hub(t, spin);
        for &(r, v) in t.constant {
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
        for &(r, c, v) in t.q {
            out[r as usize] += h * v * q[c as usize];
        }
        for &(r, c, v) in t.u {
            out[r as usize] += h * v * u[c as usize];
        }
    }
}

/// The Jacobian of [`eval`] with respect to q (`wrt_u = false`) or u (n × n, column-major).
pub fn jacobian(table: &LinearTable, spin: (f64, f64), wrt_u: bool, out: &mut [f64]) {
    let n = table.len;
    let out = &mut out[..n * n];
    out.fill(0.0);
    for t in table.terms {
        let h = hub(t, spin);
        if !wrt_u {
            for (o, &a) in out.iter_mut().zip(t.q_dense) {
                *o += h * a;
            }
        }
        for &(r, c, v) in if wrt_u { t.u } else { t.q } {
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
                constant: &[],
                q: &[(0, 0, -2.0), (1, 0, 1.0)],
                q_dense: &[],
                u: &[],
            },
            HubTerm {
                omega: 2,
                omega_dot: 0,
                constant: &[(0, 0.5)],
                q: &[],
                q_dense: &[0.0, 0.0, 0.0, 3.0],
                u: &[(0, 1, 1.0)],
            },
        ];
        let table = LinearTable { len: 2, terms: &T };
        let mut y = [0.0; 2];
        eval(&table, (2.0, 0.0), &[1.0, 0.1], &[0.0, 7.0], &mut y);
        assert_eq!(y, [-2.0 + 4.0 * (0.5 + 7.0), 1.0 + 4.0 * 0.3]);
        let mut j = [0.0; 4];
        jacobian(&table, (2.0, 0.0), false, &mut j);
        assert_eq!(j, [-2.0, 1.0, 0.0, 12.0]);
    }
}
