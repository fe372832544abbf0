//! The one Gauss–Legendre rule of kanegen, and the spectral integration matrix of its
//! nodes (the cumulative integrals of the output tables' foreshortening terms).
//!
//! Nodes come from Newton's method on the three-term recurrence of the Legendre
//! polynomials, started from Tricomi's estimate; the symmetric half is mirrored so that
//! nodes and weights are exactly symmetric about the centre.

use std::f64::consts::PI;

/// Legendre P_0..=P_n at t.
fn legendre_all(n: usize, t: f64) -> Vec<f64> {
    let mut p = vec![0.0; n + 1];
    p[0] = 1.0;
    if n >= 1 {
        p[1] = t;
    }
    for k in 2..=n {
        let kf = k as f64;
        p[k] = ((2.0 * kf - 1.0) * t * p[k - 1] - (kf - 1.0) * p[k - 2]) / kf;
    }
    p
}

/// P_n(t) and P_n'(t) for |t| < 1 (n ≥ 1).
fn legendre_with_derivative(n: usize, t: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, t);
    for k in 2..=n {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * t * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    if n == 1 {
        return (t, 1.0);
    }
    let dp = n as f64 * (t * p1 - p0) / (t * t - 1.0);
    (p1, dp)
}

/// n-point Gauss–Legendre nodes (ascending) and weights on [−1, 1] (n ≥ 1; n = 0 gives
/// the empty rule).
pub fn gauss_legendre_symmetric(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    let nf = n as f64;
    for i in 0..n.div_ceil(2) {
        // The i-th largest root.
        let mut t = (PI * (i as f64 + 0.75) / (nf + 0.5)).cos();
        for _ in 0..100 {
            let (p, dp) = legendre_with_derivative(n, t);
            let dt = p / dp;
            t -= dt;
            if dt.abs() <= 1e-17 {
                break;
            }
        }
        let (_, dp) = legendre_with_derivative(n, t);
        let wt = 2.0 / ((1.0 - t * t) * dp * dp);
        x[n - 1 - i] = t;
        x[i] = -t;
        w[n - 1 - i] = wt;
        w[i] = wt;
    }
    if n % 2 == 1 {
        x[n / 2] = 0.0;
    }
    (x, w)
}

/// n-point Gauss–Legendre nodes (ascending) and weights on [0, 1].
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let (t, w) = gauss_legendre_symmetric(n);
    (
        t.iter().map(|t| 0.5 * (1.0 + t)).collect(),
        w.iter().map(|w| 0.5 * w).collect(),
    )
}

/// Spectral integration matrix of the n-point Gauss–Legendre rule on [0, 1], n × n
/// row-major: S[i·n + k] = ∫₀^{s_i} ℓ_k(s) ds with ℓ_k the Lagrange basis of the nodes,
/// from the Legendre expansion ℓ_k = w_k Σ_{m<n} (2m + 1)/2 P_m(t_k) P_m and
/// ∫_{−1}^t P_m = (P_{m+1}(t) − P_{m−1}(t))/(2m + 1).
pub fn integration_matrix(n: usize) -> Vec<f64> {
    let (t, w) = gauss_legendre_symmetric(n);
    let pl: Vec<Vec<f64>> = t.iter().map(|&ti| legendre_all(n, ti)).collect();
    let mut s = vec![0.0; n * n];
    for i in 0..n {
        for k in 0..n {
            let mut acc = 0.5 * (t[i] + 1.0);
            for m in 1..n {
                acc += 0.5 * pl[k][m] * (pl[i][m + 1] - pl[i][m - 1]);
            }
            // w_k acc on [−1, 1]; ½ for [0, 1].
            s[i * n + k] = 0.5 * w[k] * acc;
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn n_points_integrate_degree_2n_minus_1_exactly() {
        for n in [1, 4, 10, 32, 64] {
            let (x, w) = gauss_legendre(n);
            for k in 0..2 * n {
                let q: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(k as i32)).sum();
                let exact = 1.0 / (k as f64 + 1.0);
                assert!((q - exact).abs() < 4e-15, "n = {n}, x^{k}: {q} vs {exact}");
            }
        }
    }

    #[test]
    fn integration_matrix_integrates_polynomials_below_degree_n() {
        for n in [2, 4, 8, 32] {
            let (s, _) = gauss_legendre(n);
            let m = integration_matrix(n);
            for k in 0..n {
                for i in 0..n {
                    let q: f64 = (0..n).map(|j| m[i * n + j] * s[j].powi(k as i32)).sum();
                    let exact = s[i].powi(k as i32 + 1) / (k as f64 + 1.0);
                    assert!((q - exact).abs() < 1e-14, "n = {n}, k = {k}, node {i}");
                }
            }
        }
    }
}
