//! Assumed-mode families (docs/physics.md §3) and their integrals on [0, 1].
//!
//! Every spatial function kanegen integrates is separable, f(ξ) g(η), so every plate
//! integral is a product of one-dimensional integrals of products of [`Fn1`] on [0, 1].
//!
//! # Numerical notes
//! * The beam functions are evaluated in a cancellation-free form: with A = 1 − σ and
//!   B = 1 + σ, `cosh βξ − σ sinh βξ = ½ [A e^{βξ} + B e^{−βξ}]`, and `A e^{β}` is computed
//!   from bounded quantities (`(sin β − cos β − e^{−β}) / (½ (1 − e^{−2β} + 2 e^{−β} sin β))`
//!   for the clamped family), so `A e^{βξ} = (A e^{β}) e^{β(ξ−1)}` never overflows or
//!   cancels. β ξ is carried as an exact two-term product (fma), so the rounding of the
//!   phase does not grow with β. Values stay accurate to ~1e-13 absolute (times β^d for
//!   the d-th derivative) for β in the hundreds; the roots are solved once and cached
//!   (the first 512 of each family).
//! * The polynomial family (X_m = ξ² P_{m−1}(2ξ − 1), Y_n = P_{n−1}(2η − 1)) is evaluated
//!   by the Legendre three-term recurrence and its derivatives (stable on [−1, 1]); its
//!   frequency for the quadrature is 3 × degree (see `poly_frequency`).
//! * [`Integrator1D`] uses composite 32-point Gauss–Legendre panels on [0, 1]. The panel
//!   width h is chosen so that ω h / 2 ≤ 20, where ω is the largest total frequency of a
//!   product (sum of the β of its factors; a kernel counts β_m + β_l). If a product needs
//!   more resolution than the current grid offers, the grid is refined automatically.
//! * A kernel's value at an outer node is the full-panel Gauss–Legendre sum of the panels
//!   below plus the integral over the partial panel, done as a composite 10-point rule on
//!   the sub-intervals between consecutive outer nodes. Each derivative function's values
//!   at those inner points are tabulated once, so a kernel table costs O(nodes × 10).

use std::collections::BTreeMap;
use std::f64::consts::FRAC_PI_2;

use crate::quadrature::gauss_legendre_symmetric;
use std::sync::{Arc, OnceLock};

/// A function of one non-dimensional variable (ξ = x/a or η = y/b) on [0, 1].
/// Derivatives `d` are with respect to that non-dimensional variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Fn1 {
    /// 1.
    One,
    /// The variable itself (ξ or η).
    Coord,
    /// d-th derivative (0..=2) of the clamped-free beam function C_m, m ≥ 1.
    Clamped {
        /// Mode index, 1-based.
        m: u32,
        /// Derivative order 0..=2.
        d: u8,
    },
    /// d-th derivative (0..=2) of F_n, n ≥ 1: F_1 = 1, F_2 = √3 (1 − 2η), free-free beam for n ≥ 3.
    /// (The stretch functions G_1, G_2 are F_1, F_2.)
    FreeFree {
        /// Mode index, 1-based.
        n: u32,
        /// Derivative order 0..=2.
        d: u8,
    },
    /// d-th derivative (0..=2) of sin((2i − 1) π ξ / 2), i ≥ 1.
    Sine {
        /// Mode index, 1-based.
        i: u32,
        /// Derivative order 0..=2.
        d: u8,
    },
    /// Foreshortening kernel ∫₀^ξ C_m'(s) C_l'(s) ds (primes: d/ds), m ≤ l.
    ClampedKernel {
        /// First mode index.
        m: u32,
        /// Second mode index.
        l: u32,
    },
    /// Foreshortening kernel ∫₀^η F_n'(s) F_l'(s) ds, n ≤ l.
    FreeFreeKernel {
        /// First mode index.
        n: u32,
        /// Second mode index.
        l: u32,
    },
    /// d-th derivative (any d) of X_m(ξ) = ξ² P_{m−1}(2ξ − 1), m ≥ 1 (polynomial
    /// transverse family, docs/physics.md §13; P_k the Legendre polynomial).
    PolyX {
        /// Mode index, 1-based (degree m + 1).
        m: u32,
        /// Derivative order.
        d: u8,
    },
    /// d-th derivative (any d) of Y_n(η) = P_{n−1}(2η − 1), n ≥ 1 (shifted Legendre).
    PolyY {
        /// Mode index, 1-based (degree n − 1).
        n: u32,
        /// Derivative order.
        d: u8,
    },
    /// Foreshortening kernel ∫₀^ξ X_m'(s) X_l'(s) ds, m ≤ l.
    PolyXKernel {
        /// First mode index.
        m: u32,
        /// Second mode index.
        l: u32,
    },
    /// Foreshortening kernel ∫₀^η Y_n'(s) Y_l'(s) ds, n ≤ l.
    PolyYKernel {
        /// First mode index.
        n: u32,
        /// Second mode index.
        l: u32,
    },
    /// Cumulative product ∫₀^ξ Π f_k(s) ds of the first `len` (≤ 4) `factors`, each
    /// `(mode index, derivative order)` of the one-variable family `basis`: the quartic
    /// foreshortening kernels of the nonlinear order (docs/physics.md §16). Canonical
    /// with the factors sorted (the product commutes) and the unused ones `(0, 0)`.
    Cumulative {
        /// The family of every factor.
        basis: Basis1,
        /// `(index, derivative)` of each factor; entries from `len` on are `(0, 0)`.
        factors: [(u32, u8); 4],
        /// Number of factors used, 1..=4.
        len: u8,
    },
}

/// A one-variable family of mode functions, the factors of [`Fn1::Cumulative`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Basis1 {
    /// The clamped-free beam functions C_m ([`Fn1::Clamped`]).
    Clamped,
    /// The free-free functions F_n ([`Fn1::FreeFree`]).
    FreeFree,
    /// The polynomials X_m ([`Fn1::PolyX`]).
    PolyX,
    /// The shifted Legendre polynomials Y_n ([`Fn1::PolyY`]).
    PolyY,
}

impl Basis1 {
    /// The function of index `i`, derivative `d`, of this family.
    pub fn function(self, i: u32, d: u8) -> Fn1 {
        match self {
            Basis1::Clamped => Fn1::Clamped { m: i, d },
            Basis1::FreeFree => Fn1::FreeFree { n: i, d },
            Basis1::PolyX => Fn1::PolyX { m: i, d },
            Basis1::PolyY => Fn1::PolyY { n: i, d },
        }
    }
}

impl Fn1 {
    /// The cumulative product ∫₀^ξ Π f ds of `factors` (1..=4 `(index, derivative)` pairs
    /// of `basis`), canonical.
    ///
    /// # Panics
    /// If `factors` is empty or longer than 4.
    pub fn cumulative(basis: Basis1, factors: &[(u32, u8)]) -> Fn1 {
        assert!(
            (1..=4).contains(&factors.len()),
            "a cumulative product has 1 to 4 factors, got {}",
            factors.len()
        );
        let mut f = [(0, 0); 4];
        f[..factors.len()].copy_from_slice(factors);
        f[..factors.len()].sort_unstable();
        Fn1::Cumulative {
            basis,
            factors: f,
            len: factors.len() as u8,
        }
    }

    /// The factor functions of a [`Fn1::Cumulative`] (empty for the other variants).
    pub fn cumulative_factors(self) -> Vec<Fn1> {
        match self {
            Fn1::Cumulative {
                basis,
                factors,
                len,
            } => factors[..usize::from(len)]
                .iter()
                .map(|&(i, d)| basis.function(i, d))
                .collect(),
            _ => Vec::new(),
        }
    }
}

impl Fn1 {
    /// The canonical spelling of the same function: kernels with their indices in
    /// ascending order (the kernels are symmetric in their indices); other variants as is.
    pub fn canonical(self) -> Fn1 {
        match self {
            Fn1::ClampedKernel { m, l } if m > l => Fn1::ClampedKernel { m: l, l: m },
            Fn1::FreeFreeKernel { n, l } if n > l => Fn1::FreeFreeKernel { n: l, l: n },
            Fn1::PolyXKernel { m, l } if m > l => Fn1::PolyXKernel { m: l, l: m },
            Fn1::PolyYKernel { n, l } if n > l => Fn1::PolyYKernel { n: l, l: n },
            Fn1::Cumulative {
                basis,
                factors,
                len,
            } => Fn1::cumulative(basis, &factors[..usize::from(len)]),
            f => f,
        }
    }

    /// An upper estimate of the angular frequency (rate of oscillation or exponential
    /// growth, in units of the non-dimensional variable) of this function. The frequency
    /// of a product is at most the sum over its factors; the quadrature is sized by it.
    pub fn frequency(self) -> f64 {
        match self {
            Fn1::One | Fn1::Coord => 0.0,
            Fn1::Clamped { m, .. } => clamped_frequency(m),
            Fn1::FreeFree { n, .. } => free_free_frequency(n),
            Fn1::Sine { i, .. } => sine_wavenumber(i),
            Fn1::ClampedKernel { m, l } => clamped_frequency(m) + clamped_frequency(l),
            Fn1::FreeFreeKernel { n, l } => free_free_frequency(n) + free_free_frequency(l),
            Fn1::PolyX { m, .. } => poly_frequency(m + 1),
            Fn1::PolyY { n, .. } => poly_frequency(n.saturating_sub(1)),
            Fn1::PolyXKernel { m, l } => poly_frequency(m + 1) + poly_frequency(l + 1),
            Fn1::PolyYKernel { n, l } => {
                poly_frequency(n.saturating_sub(1)) + poly_frequency(l.saturating_sub(1))
            }
            Fn1::Cumulative { .. } => self
                .cumulative_factors()
                .iter()
                .map(|f| f.frequency())
                .sum(),
        }
    }

    /// True for the functions that vanish identically: derivatives of a polynomial beyond
    /// its degree (F_1', F_1'', F_2'' of the free-free family; X_m^(d) for d > m + 1;
    /// Y_n^(d) for d ≥ n).
    pub fn is_identically_zero(self) -> bool {
        match self {
            Fn1::FreeFree { n: 1, d } => d >= 1,
            Fn1::FreeFree { n: 2, d } => d >= 2,
            Fn1::PolyX { m, d } => u32::from(d) > m + 1,
            Fn1::PolyY { n, d } => u32::from(d) >= n,
            Fn1::PolyYKernel { n, l } => n == 1 || l == 1,
            Fn1::Cumulative { .. } => self
                .cumulative_factors()
                .iter()
                .any(|f| f.is_identically_zero()),
            _ => false,
        }
    }
}

/// The frequency assigned to a polynomial of degree p on [0, 1]: 3p. A Chebyshev-like
/// polynomial T_p(2ξ − 1) oscillates at 2p per unit ξ at the centre of the interval and
/// faster near its ends, where equal panels have no node clustering; 2p leaves 1e-12
/// (relative) errors for degree-110 products, 3p integrates them to rounding. Degrees 0
/// and 1 count 0, like F_1 and F_2. Any product of total degree ≤ 63 is integrated
/// exactly by every grid (32-point panels) anyway (`codegen/tests/poly_modes.rs` checks
/// products up to degree ~160 against single-panel rules exact for their degree).
fn poly_frequency(p: u32) -> f64 {
    if p <= 1 { 0.0 } else { 3.0 * f64::from(p) }
}

/// Upper estimate of β_m: β_m − (2m − 1)π/2 < 0.31 for all m ≥ 1.
fn clamped_frequency(m: u32) -> f64 {
    (2.0 * f64::from(m.max(1)) - 1.0) * FRAC_PI_2 + 0.5
}

/// Upper estimate of the β of F_n (0 for the polynomials F_1, F_2).
fn free_free_frequency(n: u32) -> f64 {
    if n <= 2 {
        0.0
    } else {
        (2.0 * f64::from(n) - 3.0) * FRAC_PI_2 + 0.5
    }
}

/// (2i − 1) π / 2.
fn sine_wavenumber(i: u32) -> f64 {
    (2.0 * f64::from(i) - 1.0) * FRAC_PI_2
}

/// sech x, without overflow for large |x|.
fn sech(x: f64) -> f64 {
    let e = (-x.abs()).exp();
    2.0 * e / (1.0 + e * e)
}

/// The root of g(β) = cos β + sign · sech β next to `start` (an odd multiple of π/2),
/// by Newton's method safeguarded with bisection on [start − 1, start + 1].
fn beam_root(start: f64, sign: f64) -> f64 {
    let g = |b: f64| b.cos() + sign * sech(b);
    let dg = |b: f64| -b.sin() - sign * sech(b) * b.tanh();
    let (mut lo, mut hi) = (start - 1.0, start + 1.0);
    let lo_positive = g(lo) > 0.0;
    let mut x = start;
    for _ in 0..200 {
        let gx = g(x);
        if gx == 0.0 {
            return x;
        }
        if (gx > 0.0) == lo_positive {
            lo = x;
        } else {
            hi = x;
        }
        let slope = dg(x);
        let mut next = x - gx / slope;
        if !(next >= lo && next <= hi) {
            next = 0.5 * (lo + hi);
        }
        let step = (next - x).abs();
        x = next;
        if step <= 4.0 * f64::EPSILON * x.abs() || hi - lo <= 4.0 * f64::EPSILON * x.abs() {
            break;
        }
    }
    // Polish: the float within a few ulps with the smallest residual (the root to rounding).
    let mut best = x;
    let mut best_g = g(x).abs();
    let mut y = x;
    let mut z = x;
    for _ in 0..6 {
        y = y.next_up();
        z = z.next_down();
        for c in [y, z] {
            let gc = g(c).abs();
            if gc < best_g {
                best = c;
                best_g = gc;
            }
        }
    }
    best
}

/// β_m, the m-th positive root of cos β cosh β = −1 (m ≥ 1).
///
/// Solved as cos β + sech β = 0 from (2m − 1)π/2; accurate to rounding for every m
/// (for m ≳ 25 the root is (2m − 1)π/2 to double precision).
///
/// # Panics
/// If `m == 0`.
pub fn clamped_root(m: u32) -> f64 {
    assert!(m >= 1, "clamped_root: mode index is 1-based, got 0");
    let cached = &root_cache().0;
    match cached.get(m as usize - 1) {
        Some(&b) => b,
        None => solve_clamped_root(m),
    }
}

fn solve_clamped_root(m: u32) -> f64 {
    beam_root((2.0 * f64::from(m) - 1.0) * FRAC_PI_2, 1.0)
}

fn solve_free_free_root(k: u32) -> f64 {
    beam_root((2.0 * f64::from(k) + 1.0) * FRAC_PI_2, -1.0)
}

/// Roots solved once: (clamped β_1.., free-free β_1..), [`ROOT_CACHE`] of each.
fn root_cache() -> &'static (Vec<f64>, Vec<f64>) {
    static CACHE: OnceLock<(Vec<f64>, Vec<f64>)> = OnceLock::new();
    CACHE.get_or_init(|| {
        let clamped = (1..=ROOT_CACHE).map(solve_clamped_root).collect();
        let free_free = (1..=ROOT_CACHE).map(solve_free_free_root).collect();
        (clamped, free_free)
    })
}

/// Number of roots of each family kept in the cache.
const ROOT_CACHE: u32 = 512;

/// The (k)-th positive root of cos β cosh β = 1 (k ≥ 1); F_n uses k = n − 2.
///
/// Solved as cos β − sech β = 0 from (2k + 1)π/2.
///
/// # Panics
/// If `k == 0` (β = 0 is the trivial root, not a mode).
pub fn free_free_root(k: u32) -> f64 {
    assert!(k >= 1, "free_free_root: root index is 1-based, got 0");
    let cached = &root_cache().1;
    match cached.get(k as usize - 1) {
        Some(&b) => b,
        None => solve_free_free_root(k),
    }
}

/// A beam function in the stable form
/// f(x) = ½ grow e^{β(x−1)} + ½ decay e^{−βx} + trig(βx).
#[derive(Clone, Copy, Debug)]
struct Beam {
    beta: f64,
    sigma: f64,
    /// (1 − σ) e^{β}, bounded.
    grow: f64,
    /// 1 + σ.
    decay: f64,
    /// Clamped-free (trig = −cos + σ sin) or free-free (trig = cos − σ sin).
    clamped: bool,
}

impl Beam {
    fn clamped(m: u32) -> Beam {
        let beta = clamped_root(m);
        let e = (-beta).exp();
        let (s, c) = beta.sin_cos();
        // sinh β + sin β = ½ e^β den, cosh β + cos β = ½ e^β (1 + e^{−2β} + 2 e^{−β} cos β).
        let den = 1.0 - e * e + 2.0 * e * s;
        let sigma = (1.0 + e * e + 2.0 * e * c) / den;
        let grow = 2.0 * (s - c - e) / den;
        Beam {
            beta,
            sigma,
            grow,
            decay: 1.0 + sigma,
            clamped: true,
        }
    }

    fn free_free(k: u32) -> Beam {
        let beta = free_free_root(k);
        let e = (-beta).exp();
        let (s, c) = beta.sin_cos();
        // sinh β − sin β = ½ e^β den, cosh β − cos β = ½ e^β (1 + e^{−2β} − 2 e^{−β} cos β).
        let den = 1.0 - e * e - 2.0 * e * s;
        let sigma = (1.0 + e * e - 2.0 * e * c) / den;
        let grow = 2.0 * (c - s - e) / den;
        Beam {
            beta,
            sigma,
            grow,
            decay: 1.0 + sigma,
            clamped: false,
        }
    }

    /// d-th derivative at x (any d).
    fn value(&self, d: u32, x: f64) -> f64 {
        let b = self.beta;
        // β x and β (x − 1) carried to twice the working precision: for β in the hundreds
        // the rounding of the product alone would cost ~β ε in every value.
        let (bx, bx_lo) = two_prod(b, x);
        let (bt, bt_lo) = two_prod(b, x - 1.0);
        let up = bt.exp() * (1.0 + bt_lo);
        let down = (-bx).exp() * (1.0 - bx_lo);
        let (s, c) = sin_cos_2(bx, bx_lo);
        // d-th derivatives of cos θ and sin θ with respect to θ.
        let (cd, sd) = match d % 4 {
            0 => (c, s),
            1 => (-s, c),
            2 => (-c, -s),
            _ => (s, -c),
        };
        let parity = if d.is_multiple_of(2) { 1.0 } else { -1.0 };
        let hyp = 0.5 * (self.grow * up + parity * self.decay * down);
        let trig = if self.clamped {
            -cd + self.sigma * sd
        } else {
            cd - self.sigma * sd
        };
        pow_int(b, d) * (hyp + trig)
    }
}

/// a b = hi + lo exactly (up to underflow).
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let hi = a * b;
    (hi, a.mul_add(b, -hi))
}

/// (sin, cos) of hi + lo with |lo| ≤ ulp(hi).
fn sin_cos_2(hi: f64, lo: f64) -> (f64, f64) {
    let (s, c) = hi.sin_cos();
    (s + lo * c, c - lo * s)
}

fn pow_int(b: f64, d: u32) -> f64 {
    (0..d).fold(1.0, |acc, _| acc * b)
}

/// A non-kernel [`Fn1`] prepared for repeated point evaluation (roots solved once).
#[derive(Clone, Copy, Debug)]
enum Pointwise {
    Const(f64),
    Coord,
    /// c0 + c1 x.
    Linear(f64, f64),
    Beam(Beam, u32),
    /// d-th derivative of sin(k x).
    Sine(f64, u32),
    /// d-th derivative of X_m (`true`) or Y_n (`false`), by the Legendre recurrence.
    Legendre {
        index: u32,
        d: u32,
        x_basis: bool,
    },
}

/// P_n^{(k)}(t) for k = 0..=d (the Legendre polynomial of degree n and its first d
/// derivatives with respect to t), by the three-term recurrence differentiated k times:
/// (j + 1) P_{j+1}^{(k)} = (2j + 1)(t P_j^{(k)} + k P_j^{(k−1)}) − j P_{j−1}^{(k)}.
/// Forward recurrence is stable on [−1, 1] (|P_j| ≤ 1).
pub fn legendre_derivatives(n: u32, d: u32, t: f64) -> Vec<f64> {
    let d = d as usize;
    // prev[k] = P_{j−1}^{(k)}, cur[k] = P_j^{(k)}.
    let mut prev = vec![0.0; d + 1];
    let mut cur = vec![0.0; d + 1];
    cur[0] = 1.0;
    for j in 0..n {
        let jf = f64::from(j);
        let mut next = vec![0.0; d + 1];
        for k in 0..=d {
            let lower = if k == 0 { 0.0 } else { k as f64 * cur[k - 1] };
            next[k] = ((2.0 * jf + 1.0) * (t * cur[k] + lower) - jf * prev[k]) / (jf + 1.0);
        }
        prev = cur;
        cur = next;
    }
    cur
}

/// d-th derivative of X_m(ξ) = ξ² P_{m−1}(2ξ − 1) (`x_basis`) or Y_n(η) = P_{n−1}(2η − 1).
fn legendre_basis(index: u32, d: u32, x_basis: bool, x: f64) -> f64 {
    assert!(index >= 1, "polynomial mode index is 1-based, got 0");
    let t = 2.0 * x - 1.0;
    let p = legendre_derivatives(index - 1, d, t);
    // d/dx = 2 d/dt.
    let scaled = |k: u32| p[k as usize] * pow_int(2.0, k);
    if !x_basis {
        return scaled(d);
    }
    // Leibniz: (x² P)^{(d)} = x² P^{(d)} + 2 d x P^{(d−1)} + d (d − 1) P^{(d−2)}.
    let df = f64::from(d);
    let mut v = x * x * scaled(d);
    if d >= 1 {
        v += 2.0 * df * x * scaled(d - 1);
    }
    if d >= 2 {
        v += df * (df - 1.0) * scaled(d - 2);
    }
    v
}

impl Pointwise {
    fn at(&self, x: f64) -> f64 {
        match *self {
            Pointwise::Const(c) => c,
            Pointwise::Coord => x,
            Pointwise::Linear(c0, c1) => c0 + c1 * x,
            Pointwise::Beam(beam, d) => beam.value(d, x),
            Pointwise::Sine(k, d) => {
                let (kx, kx_lo) = two_prod(k, x);
                let (s, c) = sin_cos_2(kx, kx_lo);
                let v = match d % 4 {
                    0 => s,
                    1 => c,
                    2 => -s,
                    _ => -c,
                };
                pow_int(k, d) * v
            }
            Pointwise::Legendre { index, d, x_basis } => legendre_basis(index, d, x_basis, x),
        }
    }
}

/// The point evaluator of `f`, or for a kernel the pair of derivative functions whose
/// product it integrates.
enum Prepared {
    Point(Pointwise),
    Kernel(Vec<Fn1>),
}

fn prepare(f: Fn1) -> Prepared {
    let sqrt3 = 3.0_f64.sqrt();
    let p = match f {
        Fn1::One => Pointwise::Const(1.0),
        Fn1::Coord => Pointwise::Coord,
        Fn1::Clamped { m, d } => Pointwise::Beam(Beam::clamped(m), u32::from(d)),
        Fn1::FreeFree { n, d } => {
            assert!(n >= 1, "FreeFree: mode index is 1-based, got 0");
            match (n, d) {
                (1, 0) => Pointwise::Const(1.0),
                (1, _) => Pointwise::Const(0.0),
                (2, 0) => Pointwise::Linear(sqrt3, -2.0 * sqrt3),
                (2, 1) => Pointwise::Const(-2.0 * sqrt3),
                (2, _) => Pointwise::Const(0.0),
                _ => Pointwise::Beam(Beam::free_free(n - 2), u32::from(d)),
            }
        }
        Fn1::Sine { i, d } => {
            assert!(i >= 1, "Sine: mode index is 1-based, got 0");
            Pointwise::Sine(sine_wavenumber(i), u32::from(d))
        }
        Fn1::ClampedKernel { m, l } => {
            return Prepared::Kernel(vec![Fn1::Clamped { m, d: 1 }, Fn1::Clamped { m: l, d: 1 }]);
        }
        Fn1::FreeFreeKernel { n, l } => {
            return Prepared::Kernel(vec![
                Fn1::FreeFree { n, d: 1 },
                Fn1::FreeFree { n: l, d: 1 },
            ]);
        }
        Fn1::PolyX { m, d } => Pointwise::Legendre {
            index: m,
            d: u32::from(d),
            x_basis: true,
        },
        Fn1::PolyY { n, d } => Pointwise::Legendre {
            index: n,
            d: u32::from(d),
            x_basis: false,
        },
        Fn1::PolyXKernel { m, l } => {
            return Prepared::Kernel(vec![Fn1::PolyX { m, d: 1 }, Fn1::PolyX { m: l, d: 1 }]);
        }
        Fn1::PolyYKernel { n, l } => {
            return Prepared::Kernel(vec![Fn1::PolyY { n, d: 1 }, Fn1::PolyY { n: l, d: 1 }]);
        }
        Fn1::Cumulative { .. } => return Prepared::Kernel(f.cumulative_factors()),
    };
    Prepared::Point(p)
}

/// Points per Gauss–Legendre panel.
const GL_N: usize = 32;
/// Points of the inner rule on each sub-interval between consecutive outer nodes.
const INNER_N: usize = 10;
/// Largest ω h / 2 allowed on a panel (ω: total frequency of the integrand).
const KAPPA_MAX: f64 = 20.0;
/// Allowance added to the frequency of every product (polynomial factors, safety).
const FREQ_MARGIN: f64 = 4.0;
/// Largest ω h / 2 used by [`eval`] for the kernels (cheap, so very conservative).
const EVAL_KAPPA: f64 = 6.0;

fn rule(n: usize) -> &'static (Vec<f64>, Vec<f64>) {
    static OUTER: OnceLock<(Vec<f64>, Vec<f64>)> = OnceLock::new();
    static INNER: OnceLock<(Vec<f64>, Vec<f64>)> = OnceLock::new();
    if n == GL_N {
        OUTER.get_or_init(|| gauss_legendre_symmetric(GL_N))
    } else {
        INNER.get_or_init(|| gauss_legendre_symmetric(INNER_N))
    }
}

/// Neumaier-compensated sum.
#[derive(Default, Clone, Copy)]
struct Sum {
    s: f64,
    c: f64,
}

impl Sum {
    fn add(&mut self, v: f64) {
        let t = self.s + v;
        if self.s.abs() >= v.abs() {
            self.c += (self.s - t) + v;
        } else {
            self.c += (v - t) + self.s;
        }
        self.s = t;
    }
    fn value(self) -> f64 {
        self.s + self.c
    }
}

/// ∫₀^x Π fs(s) ds by composite Gauss–Legendre sized for total frequency `freq`.
fn product_integral(fs: &[Pointwise], freq: f64, x: f64) -> f64 {
    if x == 0.0 {
        return 0.0;
    }
    let (t, w) = rule(GL_N);
    let panels = ((freq + FREQ_MARGIN) * x.abs() / (2.0 * EVAL_KAPPA))
        .ceil()
        .max(1.0);
    let h = x / panels;
    let mut sum = Sum::default();
    for p in 0..panels as usize {
        let a = p as f64 * h;
        for (ti, wi) in t.iter().zip(w) {
            let s = a + 0.5 * h * (ti + 1.0);
            let mut v = 0.5 * h * wi;
            for f in fs {
                v *= f.at(s);
            }
            sum.add(v);
        }
    }
    sum.value()
}

/// Value of `f` at `x` ∈ [0, 1] (kernels by quadrature; used by tests and brute-force checks).
///
/// Any derivative order `d` is accepted (0..=2 is what the rest of kanegen uses; tests use
/// d = 3 for the shear boundary conditions).
///
/// # Panics
/// If a mode index is 0.
pub fn eval(f: Fn1, x: f64) -> f64 {
    match prepare(f) {
        Prepared::Point(p) => p.at(x),
        Prepared::Kernel(factors) => {
            let mut points = Vec::with_capacity(factors.len());
            for g in factors {
                match prepare(g) {
                    Prepared::Point(p) => points.push(p),
                    // prepare() returns a kernel only for kernel variants, never for
                    // the derivative functions a kernel multiplies.
                    Prepared::Kernel(_) => return f64::NAN,
                }
            }
            product_integral(&points, f.frequency(), x)
        }
    }
}

/// Integrals of products of [`Fn1`] on [0, 1], by composite Gauss–Legendre quadrature
/// (nested for the kernels), with memoised tables of function values at the nodes.
///
/// The grid resolves products whose total frequency (see [`Fn1::frequency`]) is at most
/// the budget chosen in [`Integrator1D::new`]; a product beyond it triggers an automatic
/// refinement (tables are rebuilt, already computed integrals are kept), so every result
/// is accurate whatever the arguments of `new` were.
pub struct Integrator1D {
    /// Resolved total frequency.
    omega: f64,
    panels: usize,
    nodes: Vec<f64>,
    weights: Vec<f64>,
    /// Inner points: for outer node j (global index), INNER_N points covering the
    /// interval from the previous node of its panel (or the panel start) to node j.
    inner_nodes: Vec<f64>,
    inner_weights: Vec<f64>,
    tables: BTreeMap<Fn1, Arc<[f64]>>,
    inner_tables: BTreeMap<Fn1, Arc<[f64]>>,
    results: BTreeMap<Vec<Fn1>, (f64, f64)>,
}

impl std::fmt::Debug for Integrator1D {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Integrator1D")
            .field("omega", &self.omega)
            .field("panels", &self.panels)
            .field("tables", &self.tables.len())
            .field("results", &self.results.len())
            .finish()
    }
}

impl Integrator1D {
    /// A quadrature accurate to ~1e-13 relative for products of up to `max_factors`
    /// functions whose mode indices do not exceed `max_index` (largest of all families).
    ///
    /// The budget is `max_factors` × (largest β for `max_index`); a kernel factor has
    /// twice the frequency of a mode, and products beyond the budget refine the grid
    /// automatically (see the type's documentation).
    pub fn new(max_index: u32, max_factors: usize) -> Self {
        let beta = clamped_frequency(max_index.max(1))
            .max(sine_wavenumber(max_index.max(1)))
            .max(free_free_frequency(max_index));
        let omega = max_factors.max(1) as f64 * beta + FREQ_MARGIN;
        let mut s = Integrator1D {
            omega: 0.0,
            panels: 0,
            nodes: Vec::new(),
            weights: Vec::new(),
            inner_nodes: Vec::new(),
            inner_weights: Vec::new(),
            tables: BTreeMap::new(),
            inner_tables: BTreeMap::new(),
            results: BTreeMap::new(),
        };
        s.build(omega);
        s
    }

    /// Number of quadrature nodes on [0, 1] currently in use.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// The largest total frequency of a product the current grid resolves.
    pub fn resolved_frequency(&self) -> f64 {
        self.omega
    }

    /// Sets up the grid for total frequency `omega` and drops the tables.
    fn build(&mut self, omega: f64) {
        let panels = (omega / (2.0 * KAPPA_MAX)).ceil().max(1.0) as usize;
        let h = 1.0 / panels as f64;
        let (t, w) = rule(GL_N);
        let (ti, wi) = rule(INNER_N);
        let mut nodes = Vec::with_capacity(panels * GL_N);
        let mut weights = Vec::with_capacity(panels * GL_N);
        let mut inner_nodes = Vec::with_capacity(panels * GL_N * INNER_N);
        let mut inner_weights = Vec::with_capacity(panels * GL_N * INNER_N);
        for p in 0..panels {
            let a = p as f64 * h;
            let map = |s: f64| a + 0.5 * h * (s + 1.0);
            let mut prev = -1.0;
            for (tj, wj) in t.iter().zip(w) {
                nodes.push(map(*tj));
                weights.push(0.5 * h * wj);
                let mid = 0.5 * (prev + tj);
                let half = 0.5 * (tj - prev);
                for (tk, wk) in ti.iter().zip(wi) {
                    inner_nodes.push(map(mid + half * tk));
                    inner_weights.push(0.5 * h * half * wk);
                }
                prev = *tj;
            }
        }
        self.omega = panels as f64 * 2.0 * KAPPA_MAX;
        self.panels = panels;
        self.nodes = nodes;
        self.weights = weights;
        self.inner_nodes = inner_nodes;
        self.inner_weights = inner_weights;
        self.tables.clear();
        self.inner_tables.clear();
    }

    /// ∫₀¹ Π factors dξ. `factors` may repeat entries and may be empty (→ 1).
    ///
    /// The product is commutative and kernels are canonicalised, so results are memoised
    /// by the sorted factor list; every factor's node values are memoised too.
    ///
    /// # Panics
    /// If a mode index is 0.
    pub fn integrate(&mut self, factors: &[Fn1]) -> f64 {
        self.integrate_with_magnitude(factors).0
    }

    /// `(∫₀¹ Π factors dξ, ∫₀¹ |Π factors| dξ)`: the integral and the integral of the
    /// integrand's magnitude, the scale against which a result that cancels to rounding
    /// is recognised as zero.
    pub fn integrate_with_magnitude(&mut self, factors: &[Fn1]) -> (f64, f64) {
        let mut key: Vec<Fn1> = factors
            .iter()
            .map(|f| f.canonical())
            .filter(|f| *f != Fn1::One)
            .collect();
        if key.is_empty() {
            return (1.0, 1.0);
        }
        key.sort_unstable();
        if let Some(&v) = self.results.get(&key) {
            return v;
        }
        let need = key.iter().map(|f| f.frequency()).sum::<f64>() + FREQ_MARGIN;
        if need > self.omega {
            self.build(need.max(1.5 * self.omega));
        }
        let tabs: Vec<Arc<[f64]>> = key.iter().map(|f| self.table(*f)).collect();
        let mut sum = Sum::default();
        let mut magnitude = 0.0;
        for (j, w) in self.weights.iter().enumerate() {
            let mut p = *w;
            for t in &tabs {
                p *= t[j];
            }
            sum.add(p);
            magnitude += p.abs();
        }
        let v = (sum.value(), magnitude);
        self.results.insert(key, v);
        v
    }

    /// Values of the (canonical) `f` at the outer nodes, memoised.
    fn table(&mut self, f: Fn1) -> Arc<[f64]> {
        if let Some(t) = self.tables.get(&f) {
            return Arc::clone(t);
        }
        let values: Arc<[f64]> = match prepare(f) {
            Prepared::Point(p) => self.nodes.iter().map(|x| p.at(*x)).collect(),
            Prepared::Kernel(factors) => self.kernel_table(&factors).into(),
        };
        self.tables.insert(f, Arc::clone(&values));
        values
    }

    /// Values of the non-kernel `f` at the inner points, memoised.
    fn inner_table(&mut self, f: Fn1) -> Arc<[f64]> {
        if let Some(t) = self.inner_tables.get(&f) {
            return Arc::clone(t);
        }
        let values: Arc<[f64]> = match prepare(f) {
            Prepared::Point(p) => self.inner_nodes.iter().map(|x| p.at(*x)).collect(),
            // Kernels of kernels do not occur (derivatives are never kernels).
            Prepared::Kernel(..) => vec![f64::NAN; self.inner_nodes.len()].into(),
        };
        self.inner_tables.insert(f, Arc::clone(&values));
        values
    }

    /// Cumulative ∫₀^{x_j} Π factors(s) ds at every outer node x_j.
    fn kernel_table(&mut self, factors: &[Fn1]) -> Vec<f64> {
        let outer: Vec<Arc<[f64]>> = factors.iter().map(|&f| self.table(f)).collect();
        let inner: Vec<Arc<[f64]>> = factors.iter().map(|&f| self.inner_table(f)).collect();
        // w · Π f_k at point i of a table set: left to right, as w * x * y for two.
        let product = |w: f64, tabs: &[Arc<[f64]>], i: usize| {
            let mut p = w;
            for t in tabs {
                p *= t[i];
            }
            p
        };
        let mut out = Vec::with_capacity(self.nodes.len());
        let mut below = Sum::default();
        for panel in 0..self.panels {
            // Partial panel: the sub-intervals between consecutive nodes, accumulated.
            let mut partial = Sum::default();
            for node in 0..GL_N {
                let first = (panel * GL_N + node) * INNER_N;
                let seg: f64 = (first..first + INNER_N)
                    .map(|i| product(self.inner_weights[i], &inner, i))
                    .sum();
                partial.add(seg);
                out.push(below.value() + partial.value());
            }
            // Full panel, by the outer rule.
            for j in panel * GL_N..(panel + 1) * GL_N {
                below.add(product(self.weights[j], &outer, j));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_small_rules_match_closed_forms() {
        let (x, w) = gauss_legendre_symmetric(2);
        let r = 1.0 / 3.0_f64.sqrt();
        assert!((x[0] + r).abs() < 2.5e-16 && (x[1] - r).abs() < 2.5e-16);
        assert!((w[0] - 1.0).abs() < 5e-16 && (w[1] - 1.0).abs() < 5e-16);
        let (x, w) = gauss_legendre_symmetric(3);
        let r = 0.6_f64.sqrt();
        assert!((x[0] + r).abs() < 2.5e-16 && x[1] == 0.0 && (x[2] - r).abs() < 2.5e-16);
        assert!((w[0] - 5.0 / 9.0).abs() < 5e-16 && (w[1] - 8.0 / 9.0).abs() < 5e-16);
    }

    #[test]
    fn gauss_legendre_32_integrates_monomials_exactly() {
        let (x, w) = gauss_legendre_symmetric(GL_N);
        assert!((w.iter().sum::<f64>() - 2.0).abs() < 4e-15);
        for k in 0..2 * GL_N {
            let q: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(k as i32)).sum();
            let exact = if k % 2 == 0 {
                2.0 / (k as f64 + 1.0)
            } else {
                0.0
            };
            assert!((q - exact).abs() < 1e-15, "k = {k}: {q} vs {exact}");
        }
    }

    #[test]
    fn inner_points_tile_each_panel() {
        let q = Integrator1D::new(3, 2);
        // The inner weights of the sub-intervals up to the last node plus the gap
        // from the last node to the panel end give the panel width.
        let h = 1.0 / q.panels as f64;
        let last = *q.nodes.last().unwrap_or(&0.0);
        let total: f64 = q.inner_weights.iter().sum();
        assert!((total + q.panels as f64 * (1.0 - last) - 1.0).abs() < 1e-14);
        assert!(q.inner_nodes.iter().all(|x| (0.0..=1.0).contains(x)));
        assert!(h > 0.0);
    }

    #[test]
    fn composite_rule_resolves_its_budget_frequency() {
        // cos(ω x) and a decaying exponential at the largest frequency the grid claims.
        let q = Integrator1D::new(50, 4);
        let om = q.omega;
        let c: f64 = q
            .nodes
            .iter()
            .zip(&q.weights)
            .map(|(x, w)| w * (om * x).cos())
            .sum();
        assert!((c - om.sin() / om).abs() < 1e-15, "{}", c - om.sin() / om);
        let e: f64 = q
            .nodes
            .iter()
            .zip(&q.weights)
            .map(|(x, w)| w * (om * (x - 1.0)).exp())
            .sum();
        let exact = (1.0 - (-om).exp()) / om;
        assert!((e - exact).abs() < 1e-15 * exact.max(1.0));
    }

    #[test]
    fn clamped_third_derivative_vanishes_at_tip() {
        for m in [1, 2, 3, 7, 30, 120, 200] {
            let b = clamped_root(m);
            let v = eval(Fn1::Clamped { m, d: 3 }, 1.0) / b.powi(3);
            // Rounding of beta alone gives |C'''(1)| / beta^3 = 2 |cos beta| ~ beta eps.
            assert!(v.abs() < 1e-14 + 2e-15 * b, "m = {m}: {v}");
        }
    }
}
