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
    for &(j, c, number, compound) in terms {
        p[j + c * rows] += if compound == NO_COMPOUND {
            number
        } else {
            number * k[compound]
        };
    }
    let out = &mut out[..rows * cols];
    out.fill(0.0);
    for c in 0..cols {
        for j in 0..rows {
            let pj = p[j + c * rows];
            if pj != 0.0 {
                for i in 0..rows {
                    out[i + c * rows] += t[i + j * rows] * pj;
                }
            }
        }
    }
}
