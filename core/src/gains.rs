//! The gains of a model with run-time parameters (docs/physics.md §10, "Run-time
//! parameters"): the products of a run-time inverse and polynomial coefficients that a
//! folded model has folded into its numbers. One copy of the arithmetic, for the
//! generator (the values at the file's parameters) and the generated code (the values
//! for a parameter set, through `kanegen_runtime::linalg::gains`).

/// No compound coefficient: the term's number alone (see [`gains`]).
pub const NO_COMPOUND: usize = usize::MAX;

/// The gains of a model with run-time parameters (docs/physics.md §12): G = T P̂ written
/// into `out` (rows × cols, column-major), T the model's run-time inverse (rows × rows,
/// column-major) and P̂[j, k] = Σ number · k[compound] over `terms` = (j, k, number,
/// compound), compound [`NO_COMPOUND`] for the number alone. What a folded model has
/// folded into its coefficients at generation time; computed once per parameter set.
pub fn gains(
    rows: usize,
    cols: usize,
    terms: &[(usize, usize, f64, usize)],
    k: &[f64],
    t: &[f64],
    out: &mut [f64],
) {
    let mut p = vec![0.0; rows * cols];
    gains_into(rows, cols, terms, k, t, &mut p, out, 0);
}

/// [`gains`] as a `const fn`, with P̂ in `p` (rows × cols, overwritten) and G written to
/// `out[offset..offset + rows · cols]`: what generated code evaluates at compile time for a
/// model whose values are all in its file, and per parameter set otherwise.
#[allow(clippy::too_many_arguments)]
pub const fn gains_into(
    rows: usize,
    cols: usize,
    terms: &[(usize, usize, f64, usize)],
    k: &[f64],
    t: &[f64],
    p: &mut [f64],
    out: &mut [f64],
    offset: usize,
) {
    let mut e = 0;
    while e < rows * cols {
        p[e] = 0.0;
        out[offset + e] = 0.0;
        e += 1;
    }
    let mut m = 0;
    while m < terms.len() {
        let (j, c, number, compound) = terms[m];
        p[j + c * rows] += if compound == NO_COMPOUND {
            number
        } else {
            number * k[compound]
        };
        m += 1;
    }
    let mut c = 0;
    while c < cols {
        let mut j = 0;
        while j < rows {
            let pj = p[j + c * rows];
            if pj != 0.0 {
                let mut i = 0;
                while i < rows {
                    out[offset + i + c * rows] += t[i + j * rows] * pj;
                    i += 1;
                }
            }
            j += 1;
        }
        c += 1;
    }
}
