//! Checks of the polynomial transverse family (docs/physics.md §13) against independent
//! evidence: the explicit monomial expansion of the shifted Legendre polynomials, the
//! closed-form orthogonality ∫₀¹ P_{n−1}(2η−1) P_{l−1}(2η−1) dη = δ_nl / (2n − 1), and
//! single-panel Gauss–Legendre rules that are exact for the degree of the integrand.

use kanegen_codegen::modes::{Fn1, Integrator1D, eval};
use kanegen_codegen::quadrature::gauss_legendre;

fn binom(n: u64, k: u64) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// Monomial coefficients of the shifted Legendre polynomial P_n(2x − 1):
/// Σ_k (−1)^{n−k} C(n, k) C(n + k, k) x^k.
fn shifted_legendre(n: u32) -> Vec<f64> {
    let n = u64::from(n);
    (0..=n)
        .map(|k| {
            let sign = if (n - k).is_multiple_of(2) { 1.0 } else { -1.0 };
            sign * binom(n, k) * binom(n + k, k)
        })
        .collect()
}

/// Coefficients of X_m = x² P_{m−1}(2x − 1) (`x_basis`) or Y_n = P_{n−1}(2x − 1).
fn monomials(index: u32, x_basis: bool) -> Vec<f64> {
    let p = shifted_legendre(index - 1);
    if x_basis {
        let mut c = vec![0.0, 0.0];
        c.extend(p);
        c
    } else {
        p
    }
}

/// d-th derivative of Σ c_k x^k at x, and the sum of the magnitudes of its terms.
fn poly_eval(c: &[f64], d: u32, x: f64) -> (f64, f64) {
    let (mut v, mut mag) = (0.0, 0.0);
    for (k, &ck) in c.iter().enumerate() {
        let k = k as u32;
        if k < d {
            continue;
        }
        let falling: f64 = (0..d).map(|i| f64::from(k - i)).product();
        let t = ck * falling * x.powi((k - d) as i32);
        v += t;
        mag += t.abs();
    }
    (v, mag)
}

#[test]
fn values_and_derivatives_match_the_monomial_expansion() {
    for index in 1..=9 {
        for x_basis in [true, false] {
            let c = monomials(index, x_basis);
            for d in 0..=3u8 {
                let f = if x_basis {
                    Fn1::PolyX { m: index, d }
                } else {
                    Fn1::PolyY { n: index, d }
                };
                for k in 0..=20 {
                    let x = f64::from(k) / 20.0;
                    let (want, mag) = poly_eval(&c, u32::from(d), x);
                    let got = eval(f, x);
                    assert!(
                        (got - want).abs() <= 1e-13 * mag.max(1.0),
                        "{f:?} at {x}: {got} vs {want}"
                    );
                }
                let degree = c.len() as u32 - 1;
                assert_eq!(f.is_identically_zero(), u32::from(d) > degree, "{f:?}");
            }
        }
    }
    // Clamped edge: X_m(0) = X_m'(0) = 0; P_{n−1}(1) = 1.
    for m in 1..=40 {
        assert_eq!(eval(Fn1::PolyX { m, d: 0 }, 0.0), 0.0);
        assert_eq!(eval(Fn1::PolyX { m, d: 1 }, 0.0), 0.0);
        assert!((eval(Fn1::PolyX { m, d: 0 }, 1.0) - 1.0).abs() < 1e-13);
        assert!((eval(Fn1::PolyY { n: m, d: 0 }, 1.0) - 1.0).abs() < 1e-13);
    }
}

#[test]
fn legendre_orthogonality_up_to_high_degree() {
    let mut q = Integrator1D::new(4, 2);
    for n in 1..=60 {
        for l in [1, 2, 3, n / 2 + 1, n, n + 1, 61] {
            let v = q.integrate(&[Fn1::PolyY { n, d: 0 }, Fn1::PolyY { n: l, d: 0 }]);
            let want = if n == l {
                1.0 / f64::from(2 * n - 1)
            } else {
                0.0
            };
            assert!((v - want).abs() < 2e-15, "n = {n}, l = {l}: {v} vs {want}");
        }
    }
}

/// Σ w f(x) over a single-panel Gauss–Legendre rule of `n` points on [lo, hi].
fn exact_rule(n: usize, lo: f64, hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    let (s, w) = gauss_legendre(n);
    s.iter()
        .zip(&w)
        .map(|(s, w)| w * (hi - lo) * f(lo + (hi - lo) * s))
        .sum()
}

#[test]
fn composite_quadrature_of_high_degree_products_is_exact() {
    let x = |m: u32, d: u8| Fn1::PolyX { m, d };
    let mut q = Integrator1D::new(3, 2);
    let cases: Vec<Vec<Fn1>> = vec![
        vec![x(30, 0), x(30, 0), x(29, 1), x(25, 2), Fn1::Coord],
        vec![x(12, 2), x(12, 2)],
        vec![
            x(40, 0),
            x(41, 0),
            x(39, 1),
            x(38, 1),
            Fn1::Coord,
            Fn1::Coord,
        ],
        vec![x(8, 0), Fn1::Sine { i: 3, d: 0 }, x(9, 1)],
    ];
    for factors in cases {
        let degree: usize = factors
            .iter()
            .map(|f| match *f {
                Fn1::PolyX { m, .. } => m as usize + 1,
                Fn1::Coord => 1,
                _ => 40,
            })
            .sum();
        let want = exact_rule(degree / 2 + 20, 0.0, 1.0, |s| {
            factors.iter().map(|f| eval(*f, s)).product()
        });
        let (got, mag) = q.integrate_with_magnitude(&factors);
        // The values of degree-30 polynomials and their derivatives round at ~1e-13 of
        // their size (exact rules of 60…140 points disagree among themselves by 2e-13
        // on the first case), so the comparison is at 1e-12 of the magnitude.
        assert!(
            (got - want).abs() <= 1e-12 * mag,
            "{factors:?}: {got} vs {want} (scale {mag})"
        );
    }
    // Kernels: ∫₀^ξ X_m' X_l' at every node of an exact rule, then the outer product.
    for (m, l, o) in [(1, 1, 1), (3, 5, 2), (20, 25, 30), (9, 9, 9)] {
        let kernel = |s: f64| exact_rule(40, 0.0, s, |t| eval(x(m, 1), t) * eval(x(l, 1), t));
        let want = exact_rule(60, 0.0, 1.0, |s| kernel(s) * eval(x(o, 0), s));
        let got = q.integrate(&[Fn1::PolyXKernel { m: l, l: m }, x(o, 0)]);
        let scale = exact_rule(60, 0.0, 1.0, |s| (kernel(s) * eval(x(o, 0), s)).abs());
        assert!(
            (got - want).abs() <= 1e-13 * scale,
            "K({m},{l}) X_{o}: {got} vs {want}"
        );
        // Point evaluation of the kernel agrees too.
        for s in [0.0, 0.3, 0.77, 1.0] {
            let k = eval(Fn1::PolyXKernel { m, l }, s);
            assert!((k - kernel(s)).abs() <= 1e-12 * kernel(1.0).abs().max(1.0));
        }
    }
    // The η kernel of the lowest modes in closed form: Y_2' = 2, so ∫₀^η Y_2'² = 4η.
    for s in [0.0, 0.25, 1.0] {
        assert!((eval(Fn1::PolyYKernel { n: 2, l: 2 }, s) - 4.0 * s).abs() < 1e-14);
    }
}
