//! Brute-force check of kanegen's equations of motion against docs/physics.md §2–§5 and,
//! for `order = "nonlinear"`, §10c.
//!
//! The kinematics of §2 are coded here DIRECTLY in f64 arithmetic (no expression graph):
//! at every point of a 2-D Gauss–Legendre grid over the plate the position R, its time
//! derivatives (product rule on the foreshortening terms), the velocity
//! V = ω a2 × R + Ṙ, the acceleration a = dV/dt|A + ω a2 × V and the partial velocities
//! V_r are written out by hand; the generalized inertia forces
//! F*_r = −∫∫ ρ V_r · a dA − J ω̇ ∂ω/∂u_r and the active forces F_r = −∂U/∂q_r (strain
//! energy of §4) are summed by quadrature, and −(F*_r + F_r) is compared with
//! M(q) u̇ − f(t, q, u) from kanegen (compiled seed models, and the derivation's
//! expression graph for scenes the seeds do not cover).
//!
//! Independence from the generator:
//! - own Gauss–Legendre nodes (Newton on the Legendre polynomials);
//! - own foreshortening kernels H1_kl(x, y) = ∫₀ˣ φ3_k,x φ3_l,x dx' and
//!   H2_kl(x, y) = ∫₀ʸ φ3_k,y φ3_l,y dy' by a nested 1-D quadrature at every plate point
//!   (only the plain mode functions and their derivatives come from
//!   `kanegen_codegen::modes::eval`, which is itself spot-checked against the formulas of
//!   docs/physics.md §3 below);
//! - the truncation of the first and zero orders is obtained by evaluating the
//!   brute-force F* at λ-scaled deformation (q, u, u̇ of the modes times λ; θ, ω, ω̇
//!   untouched) at 9 values of λ and extracting the λ⁰ and λ¹ coefficients by exact
//!   polynomial interpolation (F* is a polynomial of degree ≤ 4 in λ).
//!
//! The nonlinear order (§10c), written from that section alone (not from kane.rs):
//! - kinematics u1 = s − ∫₀ˣ [½w_ξ² + ⅛w_ξ⁴ + ½B²] dξ, u2 = r − ∫₀ʸ [½w_η² + ⅛w_η⁴ + ½A²] dη,
//!   A = ∫₀ˣ w_ξ w_ξy dξ, B = ∫₀ʸ w_η w_ηx dη (the u2 quartic terms included although §10c
//!   argues they leave T₄: the comparison confirms it), every line integral from the actual
//!   fields by a composite Gauss–Legendre rule (`NL_SEG` points on each segment between
//!   the grid lines, so cumulative integrals at every grid line come from one pass; the
//!   doubly nested B inside ∫₀ˣ B² on the full composite grid); Ṙ, R̈ by product rule on
//!   jets (value, first, second time derivative); the partial velocities ∂R/∂q_k of the
//!   transverse speeds by hand (∂u1/∂q_k = −∫₀ˣ [(w_ξ + ½w_ξ³)φ_k,ξ + B ∂B/∂q_k] dξ, …);
//! - truncation: the F* of this geometry is a polynomial of degree ≤ 7 in λ in the
//!   deformation rows (∂R/∂q_k of degree 1, 3 times a of degree 0, 1, 2, 4) and ≤ 8 in the
//!   hub row (R1 a3 ∋ ω̇ R1², R1 of degree 0, 2, 4); it is evaluated at `NL_LAMBDAS` = 12
//!   Chebyshev values of λ (exact for degree ≤ 11) and the rows keep λ⁰..λ³, the hub row
//!   λ⁰..λ⁴;
//! - strain energy U₄ of §10c (membrane shear s_y + r_x + N, N = w_x w_y − A − B; κ to degree
//!   3, U_b kept to degree 4) and its gradient by hand (product rule on the fields, the
//!   nested A, A_y, B, B_x and their q_k-derivatives by the same line rules);
//! - self-checks that do not involve kanegen: the untruncated F* equals Lagrange's
//!   −(d/dt ∂T/∂u_r − ∂T/∂q_r) of the brute force's own T (tip mass included), and the
//!   truncated F* has the power balance of T₄; U₄ equals the λ²..λ⁴ part of the energy of
//!   the exact unit normal (κ_αβ = n·∂αβR) and exact shear angle (R_,x·R_,y) of the brute
//!   force's R, and the fibres keep their length to degree 5; the hand gradient is the
//!   derivative of U₄; with the new terms switched off ([`NlTerms::NONE`]) the nonlinear
//!   brute force reproduces kanegen's full order.
//!
//! Three comparisons per state, each relative to the magnitude of the largest term of
//! that equation: the whole residual, the inertia part alone (kanegen's
//! M u̇ − f(t, q, u) + f(0, q, 0) against −F*), and the elastic part alone
//! (kanegen's f at u = 0, ω = ω̇ = 0 against F).

use std::collections::HashMap;
use std::time::Instant;

use kanegen_codegen::internal::kane::{self, EquationsOfMotion};
use kanegen_codegen::model::{ModelSpec, Motion, Order, parse_model};
use kanegen_codegen::modes::{Fn1, eval};

/// Tolerance of every comparison (relative to the largest term of the equation).
const TOL: f64 = 1e-9;
/// Plate grid (points per direction) and nested kernel quadrature used by default.
const GRID: usize = 24;
const INNER: usize = 24;

// ---------------------------------------------------------------------------------------
// Small utilities: random numbers, Gauss–Legendre nodes.

use kanegen_testkit::Lcg;

/// Gauss–Legendre nodes and weights on [−1, 1], by Newton's method on P_n.
fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut xs = vec![0.0; n];
    let mut ws = vec![0.0; n];
    let nf = n as f64;
    for i in 0..n {
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (nf + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            // P_n(x) and P_{n−1}(x) by the three-term recurrence.
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let kf = k as f64;
                let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
                p0 = p1;
                p1 = p2;
            }
            let (pn, pn1) = if n == 1 { (x, 1.0) } else { (p1, p0) };
            dp = nf * (x * pn - pn1) / (x * x - 1.0);
            let dx = pn / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        // Recompute the derivative at the converged node.
        let (mut p0, mut p1) = (1.0, x);
        for k in 2..=n {
            let kf = k as f64;
            let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
            p0 = p1;
            p1 = p2;
        }
        if n > 1 {
            dp = nf * (x * p1 - p0) / (x * x - 1.0);
        }
        xs[i] = x;
        ws[i] = 2.0 / ((1.0 - x * x) * dp * dp);
    }
    (xs, ws)
}

/// Gauss–Legendre rule mapped to [lo, hi].
fn rule_on(nodes: &(Vec<f64>, Vec<f64>), lo: f64, hi: f64) -> Vec<(f64, f64)> {
    let (c, h) = (0.5 * (lo + hi), 0.5 * (hi - lo));
    nodes
        .0
        .iter()
        .zip(&nodes.1)
        .map(|(&t, &w)| (c + h * t, h * w))
        .collect()
}

/// Memoised values of the 1-D mode functions.
#[derive(Default)]
struct FnCache(HashMap<(Fn1, u64), f64>);

impl FnCache {
    fn get(&mut self, f: Fn1, x: f64) -> f64 {
        *self.0.entry((f, x.to_bits())).or_insert_with(|| eval(f, x))
    }
}

// ---------------------------------------------------------------------------------------
// The brute-force model.

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Family {
    StretchX,
    StretchY,
    Transverse,
}

impl Family {
    fn name(self) -> &'static str {
        match self {
            Family::StretchX => "stretch_x",
            Family::StretchY => "stretch_y",
            Family::Transverse => "transverse",
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct ModeDef {
    fam: Family,
    i: u32,
    j: u32,
    /// Transverse mode of the polynomial family (docs/physics.md §13): evaluated here by
    /// its explicit monomial expansion ([`poly_mode`]), not by `modes::eval`.
    poly: bool,
}

/// Monomial coefficients of the shifted Legendre polynomial P_n(2x − 1):
/// Σ_k (−1)^{n−k} C(n, k) C(n + k, k) x^k.
fn shifted_legendre_monomials(n: u32) -> Vec<f64> {
    let binom =
        |n: u32, k: u32| (0..k).fold(1.0, |acc, i| acc * f64::from(n - i) / f64::from(i + 1));
    (0..=n)
        .map(|k| {
            let sign = if (n - k).is_multiple_of(2) { 1.0 } else { -1.0 };
            sign * binom(n, k) * binom(n + k, k)
        })
        .collect()
}

/// d-th derivative at x of X_m(x) = x² P_{m−1}(2x − 1) (`x_basis`) or
/// Y_n(x) = P_{n−1}(2x − 1), from the explicit monomial expansion.
fn poly_mode(index: u32, x_basis: bool, d: u8, x: f64) -> f64 {
    let p = shifted_legendre_monomials(index - 1);
    let shift = if x_basis { 2 } else { 0 };
    let d = u32::from(d);
    p.iter()
        .enumerate()
        .map(|(k, &c)| {
            let k = k as u32 + shift;
            if k < d {
                return 0.0;
            }
            let falling: f64 = (0..d).map(|i| f64::from(k - i)).product();
            c * falling * x.powi((k - d) as i32)
        })
        .sum()
}

impl ModeDef {
    /// (function of ξ, function of η) with derivative orders (dξ, dη).
    fn fns(&self, dx: u8, dy: u8) -> (Fn1, Fn1) {
        let fx = match self.fam {
            Family::Transverse => Fn1::Clamped { m: self.i, d: dx },
            _ => Fn1::Sine { i: self.i, d: dx },
        };
        (fx, Fn1::FreeFree { n: self.j, d: dy })
    }
}

/// docs/physics.md §3/§4 ordering: stretch_x, stretch_y, transverse; x-index outer.
fn mode_list(spec: &ModelSpec) -> Vec<ModeDef> {
    let poly = spec.modes.transverse_family == kanegen_codegen::model::TransverseFamily::Polynomial;
    let mut out = Vec::new();
    for (fam, c) in [
        (Family::StretchX, spec.modes.stretch_x),
        (Family::StretchY, spec.modes.stretch_y),
        (Family::Transverse, spec.modes.transverse),
    ] {
        if c[0] == 0 || c[1] == 0 {
            continue;
        }
        for i in 1..=c[0] {
            for j in 1..=c[1] {
                out.push(ModeDef {
                    fam,
                    i,
                    j,
                    poly: poly && fam == Family::Transverse,
                });
            }
        }
    }
    out
}

/// Everything the quadrature needs at one plate point.
struct Point {
    /// Quadrature weight (dA included).
    w: f64,
    x: f64,
    y: f64,
    /// φ of every deformation mode.
    phi: Vec<f64>,
    /// [φ_x, φ_y, φ_xx, φ_yy, φ_xy] of every deformation mode (physical derivatives).
    der: Vec<[f64; 5]>,
    /// H1_kl, H2_kl over the transverse modes (nt × nt, row-major).
    h1: Vec<f64>,
    h2: Vec<f64>,
}

struct Brute {
    free: bool,
    order: Order,
    rho: f64,
    r0: f64,
    j_hub: f64,
    nu: f64,
    beta1: f64,
    beta2: f64,
    beta3: f64,
    modes: Vec<ModeDef>,
    /// Indices (into `modes`) of the transverse modes.
    tr: Vec<usize>,
    pts: Vec<Point>,
    /// A tip mass as one more point of the inertia sums, of weight m/ρ (it has no strain
    /// energy: [`Brute::active`] does not see it).
    masses: Vec<Point>,
    /// The nonlinear order's tables (that order only).
    nl: Option<Nl>,
}

/// Result of a generalized-force evaluation: values and term magnitudes per equation.
struct Forces {
    val: Vec<f64>,
    mag: Vec<f64>,
}

impl Brute {
    fn new(spec: &ModelSpec, grid: usize, inner: usize) -> Brute {
        Brute::with_tip_mass(spec, None, grid, inner)
    }

    /// The plate of `spec` with a point mass `(m, [x, y])` on it.
    fn with_tip_mass(
        spec: &ModelSpec,
        tip: Option<(f64, [f64; 2])>,
        grid: usize,
        inner: usize,
    ) -> Brute {
        Brute::build(spec, tip, grid, inner, NL_SEG, NlTerms::ALL)
    }

    /// [`Brute::with_tip_mass`] with the nonlinear order's segment rule and terms chosen.
    fn build(
        spec: &ModelSpec,
        tip: Option<(f64, [f64; 2])>,
        grid: usize,
        inner: usize,
        seg: usize,
        terms: NlTerms,
    ) -> Brute {
        let p = &spec.plate;
        let (a, b) = (p.length, p.width);
        let (e, nu, h) = (p.youngs_modulus, p.poisson_ratio, p.thickness);
        let modes = mode_list(spec);
        let tr: Vec<usize> = (0..modes.len())
            .filter(|&k| modes[k].fam == Family::Transverse)
            .collect();
        let nt = tr.len();
        let gl = gauss_legendre(grid);
        let gi = gauss_legendre(inner);
        let mut cache = FnCache::default();
        // φ_k and its physical derivatives at (x, y).
        let mut phi_d = |k: usize, dx: u8, dy: u8, x: f64, y: f64| -> f64 {
            let md = modes[k];
            if md.poly {
                return poly_mode(md.i, true, dx, x / a) * poly_mode(md.j, false, dy, y / b)
                    / (a.powi(i32::from(dx)) * b.powi(i32::from(dy)));
            }
            let (fx, fy) = modes[k].fns(dx, dy);
            cache.get(fx, x / a) * cache.get(fy, y / b)
                / (a.powi(i32::from(dx)) * b.powi(i32::from(dy)))
        };
        let mut point = |x: f64, y: f64, w: f64| -> Point {
            let n = modes.len();
            let phi: Vec<f64> = (0..n).map(|k| phi_d(k, 0, 0, x, y)).collect();
            let der: Vec<[f64; 5]> = (0..n)
                .map(|k| {
                    [
                        phi_d(k, 1, 0, x, y),
                        phi_d(k, 0, 1, x, y),
                        phi_d(k, 2, 0, x, y),
                        phi_d(k, 0, 2, x, y),
                        phi_d(k, 1, 1, x, y),
                    ]
                })
                .collect();
            // Nested quadrature of the foreshortening kernels.
            let mut h1 = vec![0.0; nt * nt];
            let mut h2 = vec![0.0; nt * nt];
            for &(xp, w) in &rule_on(&gi, 0.0, x) {
                let d: Vec<f64> = tr.iter().map(|&k| phi_d(k, 1, 0, xp, y)).collect();
                for kk in 0..nt {
                    for ll in 0..nt {
                        h1[kk * nt + ll] += w * d[kk] * d[ll];
                    }
                }
            }
            for &(yp, w) in &rule_on(&gi, 0.0, y) {
                let d: Vec<f64> = tr.iter().map(|&k| phi_d(k, 0, 1, x, yp)).collect();
                for kk in 0..nt {
                    for ll in 0..nt {
                        h2[kk * nt + ll] += w * d[kk] * d[ll];
                    }
                }
            }
            Point {
                w,
                x,
                y,
                phi,
                der,
                h1,
                h2,
            }
        };
        let mut pts = Vec::with_capacity(grid * grid);
        for &(x, wx) in &rule_on(&gl, 0.0, a) {
            for &(y, wy) in &rule_on(&gl, 0.0, b) {
                pts.push(point(x, y, wx * wy));
            }
        }
        let masses = tip
            .map(|(m, [x, y])| point(x, y, m / p.areal_density))
            .into_iter()
            .collect();
        let nl = (spec.order == Order::Nonlinear).then(|| {
            Nl::new(
                &modes,
                (a, b),
                grid,
                seg,
                tip.map(|t| t.1),
                tip.map_or(0.0, |t| t.0 / p.areal_density),
                terms,
            )
        });
        Brute {
            free: matches!(spec.hub.motion, Motion::Free),
            order: spec.order,
            rho: p.areal_density,
            r0: spec.hub.radius,
            j_hub: spec.hub.inertia,
            nu,
            beta1: kanegen_core::plate::membrane(e, h, nu),
            beta2: kanegen_core::plate::shear(e, h, nu),
            beta3: kanegen_core::plate::rigidity(e, h, nu),
            modes,
            tr,
            pts,
            masses,
            nl,
        }
    }

    fn off(&self) -> usize {
        usize::from(self.free)
    }

    fn dof(&self) -> usize {
        self.modes.len() + self.off()
    }

    /// F*_r with the exact kinematics of §2 (`foreshortening` false: u1 = s, u2 = r).
    /// q, u, ud: the deformation coordinates only (length = number of modes).
    fn inertia_exact(
        &self,
        omega: f64,
        omega_dot: f64,
        q: &[f64],
        u: &[f64],
        ud: &[f64],
        foreshortening: bool,
    ) -> Forces {
        let n = self.dof();
        let off = self.off();
        let nt = self.tr.len();
        let mut val = vec![0.0; n];
        let mut mag = vec![0.0; n];
        let qt: Vec<f64> = self.tr.iter().map(|&k| q[k]).collect();
        let ut: Vec<f64> = self.tr.iter().map(|&k| u[k]).collect();
        let udt: Vec<f64> = self.tr.iter().map(|&k| ud[k]).collect();
        let mut a1k = vec![0.0; nt];
        let mut a2k = vec![0.0; nt];
        let mut b1k = vec![0.0; nt];
        let mut b2k = vec![0.0; nt];
        for p in self.pts.iter().chain(&self.masses) {
            // Fields s, r, u3 and their first two time derivatives.
            let (mut s, mut sd, mut sdd) = (0.0, 0.0, 0.0);
            let (mut r, mut rd, mut rdd) = (0.0, 0.0, 0.0);
            let (mut w, mut wd, mut wdd) = (0.0, 0.0, 0.0);
            for (k, m) in self.modes.iter().enumerate() {
                let f = p.phi[k];
                let (a, b, c) = match m.fam {
                    Family::StretchX => (&mut s, &mut sd, &mut sdd),
                    Family::StretchY => (&mut r, &mut rd, &mut rdd),
                    Family::Transverse => (&mut w, &mut wd, &mut wdd),
                };
                *a += f * q[k];
                *b += f * u[k];
                *c += f * ud[k];
            }
            // Foreshortening: A_l = Σ_k H_kl q_k, B_l = Σ_k H_kl q̇_k.
            let (mut u1, mut u1d, mut u1dd) = (s, sd, sdd);
            let (mut u2, mut u2d, mut u2dd) = (r, rd, rdd);
            if foreshortening {
                for l in 0..nt {
                    let (mut x1, mut x2, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0);
                    for k in 0..nt {
                        x1 += p.h1[k * nt + l] * qt[k];
                        x2 += p.h2[k * nt + l] * qt[k];
                        y1 += p.h1[k * nt + l] * ut[k];
                        y2 += p.h2[k * nt + l] * ut[k];
                    }
                    a1k[l] = x1;
                    a2k[l] = x2;
                    b1k[l] = y1;
                    b2k[l] = y2;
                }
                for l in 0..nt {
                    // u1 = s − ½ Σ_kl H1_kl q_k q_l
                    u1 -= 0.5 * a1k[l] * qt[l];
                    u2 -= 0.5 * a2k[l] * qt[l];
                    // u̇1 = ṡ − Σ_kl H1_kl q_k q̇_l
                    u1d -= a1k[l] * ut[l];
                    u2d -= a2k[l] * ut[l];
                    // ü1 = s̈ − Σ_kl H1_kl (q̇_k q̇_l + q_k q̈_l)
                    u1dd -= b1k[l] * ut[l] + a1k[l] * udt[l];
                    u2dd -= b2k[l] * ut[l] + a2k[l] * udt[l];
                }
            } else {
                a1k.iter_mut().for_each(|v| *v = 0.0);
                a2k.iter_mut().for_each(|v| *v = 0.0);
            }
            // R, Ṙ, R̈ in hub components.
            let rr = [self.r0 + p.x + u1, p.y + u2, w];
            let rdot = [u1d, u2d, wd];
            let rddot = [u1dd, u2dd, wdd];
            // V = ω a2 × R + Ṙ, a2 × (R1, R2, R3) = (R3, 0, −R1).
            let v = [rdot[0] + omega * rr[2], rdot[1], rdot[2] - omega * rr[0]];
            // dV/dt|A (product rule on ω R).
            let dv = [
                rddot[0] + omega_dot * rr[2] + omega * rdot[2],
                rddot[1],
                rddot[2] - omega_dot * rr[0] - omega * rdot[0],
            ];
            // a = dV/dt|A + ω a2 × V.
            let acc = [dv[0] + omega * v[2], dv[1], dv[2] - omega * v[0]];
            let mut add = |row: usize, vr: [f64; 3]| {
                let t = [vr[0] * acc[0], vr[1] * acc[1], vr[2] * acc[2]];
                val[row] -= self.rho * p.w * (t[0] + t[1] + t[2]);
                mag[row] += self.rho * p.w * (t[0].abs() + t[1].abs() + t[2].abs());
            };
            if self.free {
                add(0, [rr[2], 0.0, -rr[0]]);
            }
            let mut it = 0;
            for (k, m) in self.modes.iter().enumerate() {
                let vr = match m.fam {
                    Family::StretchX => [p.phi[k], 0.0, 0.0],
                    Family::StretchY => [0.0, p.phi[k], 0.0],
                    Family::Transverse => {
                        let v = [-a1k[it], -a2k[it], p.phi[k]];
                        it += 1;
                        v
                    }
                };
                add(k + off, vr);
            }
        }
        if self.free {
            val[0] -= self.j_hub * omega_dot;
            mag[0] += (self.j_hub * omega_dot).abs();
        }
        Forces { val, mag }
    }

    /// F*_r of the model's order: full as is; first/zero by λ-interpolation of the
    /// exact (first) or foreshortening-free (zero) F* at λ-scaled deformation.
    fn inertia(&self, omega: f64, omega_dot: f64, q: &[f64], u: &[f64], ud: &[f64]) -> Forces {
        if self.order == Order::Nonlinear {
            return self.inertia_nonlinear(omega, omega_dot, q, u, ud);
        }
        let foreshortening = self.order != Order::Zero;
        let exact = self.inertia_exact(omega, omega_dot, q, u, ud, foreshortening);
        if self.order == Order::Full {
            return exact;
        }
        let lams: Vec<f64> = (0..9).map(|i| -1.0 + 0.25 * i as f64).collect();
        let vals: Vec<Vec<f64>> = lams
            .iter()
            .map(|&l| {
                let sc = |v: &[f64]| v.iter().map(|x| l * x).collect::<Vec<_>>();
                self.inertia_exact(omega, omega_dot, &sc(q), &sc(u), &sc(ud), foreshortening)
                    .val
            })
            .collect();
        let n = self.dof();
        let mut out = vec![0.0; n];
        for (j, &lj) in lams.iter().enumerate() {
            // Lagrange basis L_j: its value and derivative at λ = 0.
            let mut l0 = 1.0;
            for (m, &lm) in lams.iter().enumerate() {
                if m != j {
                    l0 *= (0.0 - lm) / (lj - lm);
                }
            }
            let mut l1 = 0.0;
            for (p, &lp) in lams.iter().enumerate() {
                if p == j {
                    continue;
                }
                let mut prod = 1.0 / (lj - lp);
                for (m, &lm) in lams.iter().enumerate() {
                    if m != j && m != p {
                        prod *= (0.0 - lm) / (lj - lm);
                    }
                }
                l1 += prod;
            }
            for r in 0..n {
                out[r] += (l0 + l1) * vals[j][r];
            }
        }
        Forces {
            val: out,
            mag: exact.mag,
        }
    }

    /// F_r = −∂U/∂q_r (U of §4; U₄ of §10c at the nonlinear order) at the deformation q.
    fn active(&self, q: &[f64]) -> Forces {
        if self.order == Order::Nonlinear {
            return self.nl_strain(q).1;
        }
        let n = self.dof();
        let off = self.off();
        let mut val = vec![0.0; n];
        let mut mag = vec![0.0; n];
        let (b1, b2, b3, nu) = (self.beta1, self.beta2, self.beta3, self.nu);
        for p in &self.pts {
            // Strains of the actual field.
            let (mut sx, mut sy, mut rx, mut ry) = (0.0, 0.0, 0.0, 0.0);
            let (mut wxx, mut wyy, mut wxy) = (0.0, 0.0, 0.0);
            for (k, m) in self.modes.iter().enumerate() {
                let d = p.der[k];
                match m.fam {
                    Family::StretchX => {
                        sx += d[0] * q[k];
                        sy += d[1] * q[k];
                    }
                    Family::StretchY => {
                        rx += d[0] * q[k];
                        ry += d[1] * q[k];
                    }
                    Family::Transverse => {
                        wxx += d[2] * q[k];
                        wyy += d[3] * q[k];
                        wxy += d[4] * q[k];
                    }
                }
            }
            for (k, m) in self.modes.iter().enumerate() {
                let d = p.der[k];
                // Strain of the virtual field φ_k: (e_sx, e_sy, e_rx, e_ry, e_wxx, e_wyy, e_wxy).
                let mut e = [0.0; 7];
                match m.fam {
                    Family::StretchX => {
                        e[0] = d[0];
                        e[1] = d[1];
                    }
                    Family::StretchY => {
                        e[2] = d[0];
                        e[3] = d[1];
                    }
                    Family::Transverse => {
                        e[4] = d[2];
                        e[5] = d[3];
                        e[6] = d[4];
                    }
                }
                // ∂/∂q_k of ½ β1 [s_x² + r_y² + 2ν s_x r_y] + ½ β2 (s_y + r_x)²
                //           + ½ β3 [w_xx² + w_yy² + 2ν w_xx w_yy + 2(1−ν) w_xy²].
                let terms = [
                    b1 * sx * e[0],
                    b1 * ry * e[3],
                    b1 * nu * (sx * e[3] + ry * e[0]),
                    b2 * (sy + rx) * (e[1] + e[2]),
                    b3 * wxx * e[4],
                    b3 * wyy * e[5],
                    b3 * nu * (wxx * e[5] + wyy * e[4]),
                    b3 * 2.0 * (1.0 - nu) * wxy * e[6],
                ];
                for t in terms {
                    val[k + off] -= p.w * t;
                    mag[k + off] += p.w * t.abs();
                }
            }
        }
        Forces { val, mag }
    }
}

// ---------------------------------------------------------------------------------------
// The nonlinear order (docs/physics.md §10c), written from that section alone.
//
// Kinematics: u1 = s − ∫₀ˣ [½ w_ξ² + ⅛ w_ξ⁴ + ½ B²] dξ, u2 = r − ∫₀ʸ [½ w_η² + ⅛ w_η⁴ + ½ A²] dη
// with A = ∫₀ˣ w_ξ w_ξy dξ and B = ∫₀ʸ w_η w_ηx dη, every integral by a composite
// Gauss–Legendre rule along the lines of the plate grid from the actual fields; the time
// derivatives by product rule on jets (value, first and second time derivative), the
// partial velocities ∂R/∂q_k by hand. The truncation (deformation rows to degree 3, the hub
// row to degree 4) by λ-extraction of the F* of this geometry, a polynomial of degree ≤ 7
// in the rows and ≤ 8 in the hub row. The strain energy U₄ of §10c (N, κ to degree 3) with
// its gradient by hand; `nonlinear_strain_energy_matches_exact_geometry` checks U₄ against
// the energy of the exact normal and shear angle of this R, truncated by λ-extraction.

/// Composite Gauss–Legendre points per segment of the nonlinear order's line integrals.
const NL_SEG: usize = 8;
/// λ-samples of the nonlinear order's truncation (F* has degree ≤ 8 in λ: exact from 9).
const NL_LAMBDAS: usize = 12;

/// The new terms of the nonlinear order, each switchable: all on is the contract, all off
/// must give the full order's equations (its T is quartic: F* of degree ≤ 3 in the rows, 4
/// in the hub row, so the nonlinear truncation keeps all of it).
#[derive(Clone, Copy, Debug)]
struct NlTerms {
    /// ⅛ w_ξ⁴, ⅛ w_η⁴ in u1, u2.
    quartic: bool,
    /// ½ B² in u1, ½ A² in u2.
    cross: bool,
    /// N = w_x w_y − A − B in the membrane shear.
    shear: bool,
    /// The degree-3 part of κ.
    curvature: bool,
}

impl NlTerms {
    const ALL: NlTerms = NlTerms {
        quartic: true,
        cross: true,
        shear: true,
        curvature: true,
    };
    const NONE: NlTerms = NlTerms {
        quartic: false,
        cross: false,
        shear: false,
        curvature: false,
    };
}

/// A number carried with its first and second time derivatives (product rule).
#[derive(Clone, Copy, Default, Debug, PartialEq)]
struct Jet {
    v: f64,
    d: f64,
    dd: f64,
}

impl Jet {
    fn constant(v: f64) -> Jet {
        Jet { v, d: 0.0, dd: 0.0 }
    }
}

impl std::ops::Add for Jet {
    type Output = Jet;
    fn add(self, o: Jet) -> Jet {
        Jet {
            v: self.v + o.v,
            d: self.d + o.d,
            dd: self.dd + o.dd,
        }
    }
}

impl std::ops::Sub for Jet {
    type Output = Jet;
    fn sub(self, o: Jet) -> Jet {
        Jet {
            v: self.v - o.v,
            d: self.d - o.d,
            dd: self.dd - o.dd,
        }
    }
}

impl std::ops::Mul for Jet {
    type Output = Jet;
    fn mul(self, o: Jet) -> Jet {
        Jet {
            v: self.v * o.v,
            d: self.d * o.v + self.v * o.d,
            dd: self.dd * o.v + 2.0 * self.d * o.d + self.v * o.dd,
        }
    }
}

impl std::ops::Mul<f64> for Jet {
    type Output = Jet;
    fn mul(self, c: f64) -> Jet {
        Jet {
            v: self.v * c,
            d: self.d * c,
            dd: self.dd * c,
        }
    }
}

/// The arithmetic the line integrals need (f64 and [`Jet`]).
trait Num:
    Copy
    + Default
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Mul<f64, Output = Self>
{
}

impl<T> Num for T where
    T: Copy
        + Default
        + std::ops::Add<Output = T>
        + std::ops::Sub<Output = T>
        + std::ops::Mul<Output = T>
        + std::ops::Mul<f64, Output = T>
{
}

/// One direction of the plate: the abscissae where cumulative integrals ∫₀^t are wanted
/// (`targets`, sorted) and a composite rule, `seg` Gauss–Legendre points on each segment
/// [t_{j−1}, t_j] (t_{−1} = 0). Abscissa numbering: the rule's nodes, then the targets.
struct Axis {
    targets: Vec<f64>,
    nodes: Vec<f64>,
    weights: Vec<f64>,
    seg: usize,
}

impl Axis {
    fn new(mut targets: Vec<f64>, seg: usize) -> Axis {
        targets.sort_by(f64::total_cmp);
        targets.dedup_by(|a, b| a.to_bits() == b.to_bits());
        let gl = gauss_legendre(seg);
        let (mut nodes, mut weights) = (Vec::new(), Vec::new());
        let mut lo = 0.0;
        for &t in &targets {
            for (x, w) in rule_on(&gl, lo, t) {
                nodes.push(x);
                weights.push(w);
            }
            lo = t;
        }
        Axis {
            targets,
            nodes,
            weights,
            seg,
        }
    }

    /// Index of the target `t` among the targets.
    fn target(&self, t: f64) -> usize {
        self.targets
            .iter()
            .position(|x| x.to_bits() == t.to_bits())
            .expect("a target abscissa")
    }

    /// Number of abscissae (nodes and targets).
    fn len(&self) -> usize {
        self.nodes.len() + self.targets.len()
    }

    fn abscissae(&self) -> Vec<f64> {
        self.nodes.iter().chain(&self.targets).copied().collect()
    }

    /// Abscissa number of target `j`.
    fn at_target(&self, j: usize) -> usize {
        self.nodes.len() + j
    }

    /// ∫₀^{t_j} f for every target j, from f(node number).
    fn cumulative<T: Num>(&self, f: impl Fn(usize) -> T) -> Vec<T> {
        let mut acc = T::default();
        let mut out = Vec::with_capacity(self.targets.len());
        for j in 0..self.targets.len() {
            for p in j * self.seg..(j + 1) * self.seg {
                acc = acc + f(p) * self.weights[p];
            }
            out.push(acc);
        }
        out
    }
}

/// The nonlinear order's tables: the two axes and every mode's factors at every abscissa.
struct Nl {
    ax: Axis,
    ay: Axis,
    /// x-factor of every mode, physical derivative orders 0..=2, at every x abscissa.
    fx: Vec<[Vec<f64>; 3]>,
    /// y-factor of every mode, derivative orders 0..=2, at every y abscissa.
    fy: Vec<[Vec<f64>; 3]>,
    /// (x target, y target, weight dA) of the plate grid.
    pts: Vec<(usize, usize, f64)>,
    /// (x target, y target, m/ρ) of the tip masses.
    masses: Vec<(usize, usize, f64)>,
    terms: NlTerms,
}

/// The kinematics of the nonlinear order at the inertia points (plate grid, then masses).
struct NlKin {
    /// Weight and position R (jets, hub components) of each point.
    r: Vec<(f64, [Jet; 3])>,
    /// ∂R/∂q_k of each point and mode (the partial velocity of q̇_k).
    vk: Vec<Vec<[f64; 3]>>,
}

impl Nl {
    fn new(
        modes: &[ModeDef],
        (a, b): (f64, f64),
        grid: usize,
        seg: usize,
        tip: Option<[f64; 2]>,
        weight_of_tip: f64,
        terms: NlTerms,
    ) -> Nl {
        let gl = gauss_legendre(grid);
        let xg = rule_on(&gl, 0.0, a);
        let yg = rule_on(&gl, 0.0, b);
        let mut xt: Vec<f64> = xg.iter().map(|p| p.0).collect();
        let mut yt: Vec<f64> = yg.iter().map(|p| p.0).collect();
        if let Some([x, y]) = tip {
            xt.push(x);
            yt.push(y);
        }
        let ax = Axis::new(xt, seg);
        let ay = Axis::new(yt, seg);
        let factor = |md: &ModeDef, along_x: bool, d: u8, t: f64| -> f64 {
            let (len, idx) = if along_x { (a, md.i) } else { (b, md.j) };
            let v = if md.poly {
                poly_mode(idx, along_x, d, t / len)
            } else {
                let (fx, fy) = md.fns(d, d);
                eval(if along_x { fx } else { fy }, t / len)
            };
            v / len.powi(i32::from(d))
        };
        let xs = ax.abscissae();
        let ys = ay.abscissae();
        let fx = modes
            .iter()
            .map(|md| [0u8, 1, 2].map(|d| xs.iter().map(|&x| factor(md, true, d, x)).collect()))
            .collect();
        let fy = modes
            .iter()
            .map(|md| [0u8, 1, 2].map(|d| ys.iter().map(|&y| factor(md, false, d, y)).collect()))
            .collect();
        let mut pts = Vec::with_capacity(grid * grid);
        for &(x, wx) in &xg {
            for &(y, wy) in &yg {
                pts.push((ax.target(x), ay.target(y), wx * wy));
            }
        }
        let masses = tip
            .map(|[x, y]| (ax.target(x), ay.target(y), weight_of_tip))
            .into_iter()
            .collect();
        Nl {
            ax,
            ay,
            fx,
            fy,
            pts,
            masses,
            terms,
        }
    }

    /// Σ_k c_k ∂ˣ^dx ∂ʸ^dy φ_k over the modes `ks`, at every (x, y) abscissa pair
    /// (row-major: x abscissa × number of y abscissae + y abscissa).
    fn field<T: Num>(&self, ks: &[usize], c: &[T], dx: usize, dy: usize) -> Vec<T> {
        let ny = self.ay.len();
        let mut out = vec![T::default(); self.ax.len() * ny];
        for &k in ks {
            let (fx, fy) = (&self.fx[k][dx], &self.fy[k][dy]);
            for (ix, &x) in fx.iter().enumerate() {
                let cx = c[k] * x;
                for (o, &y) in out[ix * ny..(ix + 1) * ny].iter_mut().zip(fy) {
                    *o = *o + cx * y;
                }
            }
        }
        out
    }
}

/// Monomial coefficients of the Lagrange basis of `nodes`: `w[j][k]` = [λ^k] L_j(λ).
fn lagrange_monomials(nodes: &[f64]) -> Vec<Vec<f64>> {
    let n = nodes.len();
    (0..n)
        .map(|j| {
            let mut p = vec![1.0];
            for (m, &lm) in nodes.iter().enumerate() {
                if m == j {
                    continue;
                }
                let d = nodes[j] - lm;
                // p ← p · (λ − λ_m) / (λ_j − λ_m)
                let mut next = vec![0.0; p.len() + 1];
                for (i, &c) in p.iter().enumerate() {
                    next[i + 1] += c / d;
                    next[i] -= c * lm / d;
                }
                p = next;
            }
            p
        })
        .collect()
}

/// Chebyshev points of the first kind on [−h, h].
fn chebyshev(n: usize, h: f64) -> Vec<f64> {
    (0..n)
        .map(|j| h * (std::f64::consts::PI * (j as f64 + 0.5) / n as f64).cos())
        .collect()
}

/// The λ^0..=λ^kmax coefficients of the interpolant of `values[j]` (a vector per node):
/// `out[k][r]`. Exact for a polynomial of degree < nodes.len().
fn low_coefficients(nodes: &[f64], values: &[Vec<f64>], kmax: usize) -> Vec<Vec<f64>> {
    let w = lagrange_monomials(nodes);
    let n = values[0].len();
    (0..=kmax)
        .map(|k| {
            let mut c = vec![0.0; n];
            for (j, v) in values.iter().enumerate() {
                for r in 0..n {
                    c[r] += w[j][k] * v[r];
                }
            }
            c
        })
        .collect()
}

/// Pointwise data of the strain energy at one plate point.
struct NlStrain {
    w: f64,
    jx: usize,
    jy: usize,
    /// s_x, s_y, r_x, r_y.
    st: [f64; 4],
    /// w_x, w_y, w_xx, w_yy, w_xy.
    wd: [f64; 5],
    /// A, A_y, B, B_x.
    ab: [f64; 4],
}

impl Brute {
    fn nl(&self) -> &Nl {
        self.nl.as_ref().expect("nonlinear tables")
    }

    /// Indices of the modes of one family.
    fn family(&self, fam: Family) -> Vec<usize> {
        (0..self.modes.len())
            .filter(|&k| self.modes[k].fam == fam)
            .collect()
    }

    /// R (with its time derivatives) and ∂R/∂q_k at every inertia point, nonlinear order.
    fn nl_kinematics(&self, q: &[f64], u: &[f64], ud: &[f64]) -> NlKin {
        let nl = self.nl();
        let t = nl.terms;
        let (ax, ay) = (&nl.ax, &nl.ay);
        let ny = ay.len();
        let (nnx, nny) = (ax.nodes.len(), ay.nodes.len());
        let (ntx, nty) = (ax.targets.len(), ay.targets.len());
        let quart = if t.quartic { 1.0 } else { 0.0 };
        let cross = if t.cross { 1.0 } else { 0.0 };
        let c: Vec<Jet> = (0..self.modes.len())
            .map(|k| Jet {
                v: q[k],
                d: u[k],
                dd: ud[k],
            })
            .collect();
        let wx = nl.field(&self.tr, &c, 1, 0);
        let wy = nl.field(&self.tr, &c, 0, 1);
        let wxy = nl.field(&self.tr, &c, 1, 1);
        let at = |ix: usize, iy: usize| ix * ny + iy;
        // B(ξ, y_t) = ∫₀^{y_t} w_η w_ηx dη at the x nodes: bb[ix · nty + jy].
        let mut bb = vec![Jet::default(); nnx * nty];
        for ix in 0..nnx {
            let cum = ay.cumulative(|iy| wy[at(ix, iy)] * wxy[at(ix, iy)]);
            bb[ix * nty..(ix + 1) * nty].copy_from_slice(&cum);
        }
        // A(x_t, η) = ∫₀^{x_t} w_ξ w_ξy dξ at the y nodes: aa[jx · nny + iy].
        let mut aa = vec![Jet::default(); ntx * nny];
        for iy in 0..nny {
            let cum = ax.cumulative(|ix| wx[at(ix, iy)] * wxy[at(ix, iy)]);
            for jx in 0..ntx {
                aa[jx * nny + iy] = cum[jx];
            }
        }
        // I1(x_t, y_t) = ∫₀^{x_t} [½ w_ξ² + ⅛ w_ξ⁴ + ½ B²] dξ, I2 likewise: [jx · nty + jy].
        let mut i1 = vec![Jet::default(); ntx * nty];
        let mut i2 = vec![Jet::default(); ntx * nty];
        for jy in 0..nty {
            let cum = ax.cumulative(|ix| {
                let g = wx[at(ix, ay.at_target(jy))];
                let bv = bb[ix * nty + jy];
                let g2 = g * g;
                g2 * 0.5 + g2 * g2 * (0.125 * quart) + bv * bv * (0.5 * cross)
            });
            for jx in 0..ntx {
                i1[jx * nty + jy] = cum[jx];
            }
        }
        for jx in 0..ntx {
            let cum = ay.cumulative(|iy| {
                let h = wy[at(ax.at_target(jx), iy)];
                let av = aa[jx * nny + iy];
                let h2 = h * h;
                h2 * 0.5 + h2 * h2 * (0.125 * quart) + av * av * (0.5 * cross)
            });
            i2[jx * nty..(jx + 1) * nty].copy_from_slice(&cum);
        }
        // ∂u1/∂q_k = −∫₀^{x_t} [(w_ξ + ½ w_ξ³) φ_k,ξ + B ∂B/∂q_k] dξ with
        // ∂B/∂q_k = ∫₀^{y_t} (φ_k,η w_ηx + w_η φ_k,ηx) dη, and ∂u2/∂q_k likewise.
        let mut p1 = vec![vec![0.0; ntx * nty]; self.modes.len()];
        let mut p2 = vec![vec![0.0; ntx * nty]; self.modes.len()];
        for &k in &self.tr {
            let (x0, x1) = (&nl.fx[k][0], &nl.fx[k][1]);
            let (y0, y1) = (&nl.fy[k][0], &nl.fy[k][1]);
            let mut db = vec![0.0; nnx * nty];
            for ix in 0..nnx {
                let cum = ay.cumulative(|iy| {
                    y1[iy] * (x0[ix] * wxy[at(ix, iy)].v + x1[ix] * wy[at(ix, iy)].v)
                });
                db[ix * nty..(ix + 1) * nty].copy_from_slice(&cum);
            }
            let mut da = vec![0.0; ntx * nny];
            for iy in 0..nny {
                let cum = ax.cumulative(|ix| {
                    x1[ix] * (y0[iy] * wxy[at(ix, iy)].v + y1[iy] * wx[at(ix, iy)].v)
                });
                for jx in 0..ntx {
                    da[jx * nny + iy] = cum[jx];
                }
            }
            for jy in 0..nty {
                let ty = ay.at_target(jy);
                let cum = ax.cumulative(|ix| {
                    let g = wx[at(ix, ty)].v;
                    (g + 0.5 * quart * g * g * g) * x1[ix] * y0[ty]
                        + cross * bb[ix * nty + jy].v * db[ix * nty + jy]
                });
                for jx in 0..ntx {
                    p1[k][jx * nty + jy] = -cum[jx];
                }
            }
            for jx in 0..ntx {
                let tx = ax.at_target(jx);
                let cum = ay.cumulative(|iy| {
                    let h = wy[at(tx, iy)].v;
                    (h + 0.5 * quart * h * h * h) * x0[tx] * y1[iy]
                        + cross * aa[jx * nny + iy].v * da[jx * nny + iy]
                });
                for jy in 0..nty {
                    p2[k][jx * nty + jy] = -cum[jy];
                }
            }
        }
        let mut r = Vec::new();
        let mut vk = Vec::new();
        for &(jx, jy, w) in nl.pts.iter().chain(&nl.masses) {
            let (tx, ty) = (ax.at_target(jx), ay.at_target(jy));
            let (mut s, mut rr, mut w3) = (Jet::default(), Jet::default(), Jet::default());
            let mut v = Vec::with_capacity(self.modes.len());
            for (k, m) in self.modes.iter().enumerate() {
                let phi = nl.fx[k][0][tx] * nl.fy[k][0][ty];
                let field = match m.fam {
                    Family::StretchX => {
                        v.push([phi, 0.0, 0.0]);
                        &mut s
                    }
                    Family::StretchY => {
                        v.push([0.0, phi, 0.0]);
                        &mut rr
                    }
                    Family::Transverse => {
                        v.push([p1[k][jx * nty + jy], p2[k][jx * nty + jy], phi]);
                        &mut w3
                    }
                };
                *field = *field + c[k] * phi;
            }
            let (x, y) = (ax.targets[jx], ay.targets[jy]);
            let pos = [
                Jet::constant(self.r0 + x) + s - i1[jx * nty + jy],
                Jet::constant(y) + rr - i2[jx * nty + jy],
                w3,
            ];
            r.push((w, pos));
            vk.push(v);
        }
        NlKin { r, vk }
    }

    /// F*_r of the nonlinear order's geometry, untruncated.
    fn nl_inertia_exact(
        &self,
        omega: f64,
        omega_dot: f64,
        q: &[f64],
        u: &[f64],
        ud: &[f64],
    ) -> Forces {
        let n = self.dof();
        let off = self.off();
        let kin = self.nl_kinematics(q, u, ud);
        let mut val = vec![0.0; n];
        let mut mag = vec![0.0; n];
        for ((w, pos), vk) in kin.r.iter().zip(&kin.vk) {
            let rr = pos.map(|j| j.v);
            let rdot = pos.map(|j| j.d);
            let rddot = pos.map(|j| j.dd);
            // V = Ṙ + ω a2 × R, a = dV/dt|A + ω a2 × V (a2 × (R1, R2, R3) = (R3, 0, −R1)).
            let v = [rdot[0] + omega * rr[2], rdot[1], rdot[2] - omega * rr[0]];
            let dv = [
                rddot[0] + omega_dot * rr[2] + omega * rdot[2],
                rddot[1],
                rddot[2] - omega_dot * rr[0] - omega * rdot[0],
            ];
            let acc = [dv[0] + omega * v[2], dv[1], dv[2] - omega * v[0]];
            let mut add = |row: usize, vr: [f64; 3]| {
                let t = [vr[0] * acc[0], vr[1] * acc[1], vr[2] * acc[2]];
                val[row] -= self.rho * w * (t[0] + t[1] + t[2]);
                mag[row] += self.rho * w * (t[0].abs() + t[1].abs() + t[2].abs());
            };
            if self.free {
                add(0, [rr[2], 0.0, -rr[0]]);
            }
            for (k, &vr) in vk.iter().enumerate() {
                add(k + off, vr);
            }
        }
        if self.free {
            val[0] -= self.j_hub * omega_dot;
            mag[0] += (self.j_hub * omega_dot).abs();
        }
        Forces { val, mag }
    }

    /// T = ½ J ω² (free hub) + ½ ∫∫ ρ V · V dA of the nonlinear order's geometry.
    fn nl_kinetic_energy(&self, omega: f64, q: &[f64], u: &[f64]) -> f64 {
        let zero = vec![0.0; q.len()];
        let kin = self.nl_kinematics(q, u, &zero);
        let mut t = if self.free {
            0.5 * self.j_hub * omega * omega
        } else {
            0.0
        };
        for (w, pos) in &kin.r {
            let v = [
                pos[0].d + omega * pos[2].v,
                pos[1].d,
                pos[2].d - omega * pos[0].v,
            ];
            t += 0.5 * self.rho * w * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        }
        t
    }

    /// F*_r of the nonlinear order: the λ⁰..λ³ coefficients of the exact F* at λ-scaled
    /// deformation (λ⁰..λ⁴ in the hub row).
    fn inertia_nonlinear(
        &self,
        omega: f64,
        omega_dot: f64,
        q: &[f64],
        u: &[f64],
        ud: &[f64],
    ) -> Forces {
        let exact = self.nl_inertia_exact(omega, omega_dot, q, u, ud);
        let lams = chebyshev(NL_LAMBDAS, 1.0);
        let vals: Vec<Vec<f64>> = lams
            .iter()
            .map(|&l| {
                let sc = |v: &[f64]| v.iter().map(|x| l * x).collect::<Vec<_>>();
                self.nl_inertia_exact(omega, omega_dot, &sc(q), &sc(u), &sc(ud))
                    .val
            })
            .collect();
        let c = low_coefficients(&lams, &vals, 4);
        let val = (0..self.dof())
            .map(|r| {
                let top = if self.free && r == 0 { 4 } else { 3 };
                (0..=top).map(|k| c[k][r]).sum()
            })
            .collect();
        Forces {
            val,
            mag: exact.mag,
        }
    }

    /// The pointwise strain data of U₄ at the plate grid.
    fn nl_strain_points(&self, q: &[f64]) -> Vec<NlStrain> {
        let nl = self.nl();
        let (ax, ay) = (&nl.ax, &nl.ay);
        let ny = ay.len();
        let (ntx, nty) = (ax.targets.len(), ay.targets.len());
        let tr = &self.tr;
        let (wx, wy) = (nl.field(tr, q, 1, 0), nl.field(tr, q, 0, 1));
        let (wxx, wyy, wxy) = (
            nl.field(tr, q, 2, 0),
            nl.field(tr, q, 0, 2),
            nl.field(tr, q, 1, 1),
        );
        let (wxxy, wxyy) = (nl.field(tr, q, 2, 1), nl.field(tr, q, 1, 2));
        let sx_modes = self.family(Family::StretchX);
        let sy_modes = self.family(Family::StretchY);
        let (sx, sy) = (nl.field(&sx_modes, q, 1, 0), nl.field(&sx_modes, q, 0, 1));
        let (rx, ry) = (nl.field(&sy_modes, q, 1, 0), nl.field(&sy_modes, q, 0, 1));
        let at = |ix: usize, iy: usize| ix * ny + iy;
        // A, A_y along x at every y target; B, B_x along y at every x target: [jx · nty + jy].
        let mut a = vec![[0.0; 2]; ntx * nty];
        let mut b = vec![[0.0; 2]; ntx * nty];
        for jy in 0..nty {
            let ty = ay.at_target(jy);
            let ca = ax.cumulative(|ix| wx[at(ix, ty)] * wxy[at(ix, ty)]);
            let cay = ax.cumulative(|ix| {
                wxy[at(ix, ty)] * wxy[at(ix, ty)] + wx[at(ix, ty)] * wxyy[at(ix, ty)]
            });
            for jx in 0..ntx {
                a[jx * nty + jy] = [ca[jx], cay[jx]];
            }
        }
        for jx in 0..ntx {
            let tx = ax.at_target(jx);
            let cb = ay.cumulative(|iy| wy[at(tx, iy)] * wxy[at(tx, iy)]);
            let cbx = ay.cumulative(|iy| {
                wxy[at(tx, iy)] * wxy[at(tx, iy)] + wy[at(tx, iy)] * wxxy[at(tx, iy)]
            });
            for jy in 0..nty {
                b[jx * nty + jy] = [cb[jy], cbx[jy]];
            }
        }
        nl.pts
            .iter()
            .map(|&(jx, jy, w)| {
                let p = at(ax.at_target(jx), ay.at_target(jy));
                let (av, bv) = (a[jx * nty + jy], b[jx * nty + jy]);
                NlStrain {
                    w,
                    jx,
                    jy,
                    st: [sx[p], sy[p], rx[p], ry[p]],
                    wd: [wx[p], wy[p], wxx[p], wyy[p], wxy[p]],
                    ab: [av[0], av[1], bv[0], bv[1]],
                }
            })
            .collect()
    }

    /// U₄ of docs/physics.md §10c and F_k = −∂U₄/∂q_k (gradient by hand).
    fn nl_strain(&self, q: &[f64]) -> (f64, Forces) {
        let nl = self.nl();
        let t = nl.terms;
        let (ax, ay) = (&nl.ax, &nl.ay);
        let ny = ay.len();
        let nty = ay.targets.len();
        let (b1, b2, b3, nu) = (self.beta1, self.beta2, self.beta3, self.nu);
        let shear = if t.shear { 1.0 } else { 0.0 };
        let curv = if t.curvature { 1.0 } else { 0.0 };
        let n = self.dof();
        let off = self.off();
        let mut val = vec![0.0; n];
        let mut mag = vec![0.0; n];
        let pts = self.nl_strain_points(q);
        // Bending bilinear form.
        let bil = |p: [f64; 3], r: [f64; 3]| {
            p[0] * r[0]
                + p[1] * r[1]
                + nu * (p[0] * r[1] + p[1] * r[0])
                + 2.0 * (1.0 - nu) * p[2] * r[2]
        };
        // Per point: shear strain e + N, κ1, κ3.
        let state: Vec<(f64, [f64; 3], [f64; 3])> = pts
            .iter()
            .map(|p| {
                let [_, sy, rx, _] = p.st;
                let [wx, wy, wxx, wyy, wxy] = p.wd;
                let [a, ay_, b, bx] = p.ab;
                let nn = wx * wy - a - b;
                let k1 = [wxx, wyy, wxy];
                let k3 = [
                    wxx * (0.5 * wx * wx - 0.5 * wy * wy) + wy * bx,
                    wyy * (0.5 * wy * wy - 0.5 * wx * wx) + wx * ay_,
                    wxy * (0.5 * wx * wx + 0.5 * wy * wy),
                ]
                .map(|v| curv * v);
                (sy + rx + shear * nn, k1, k3)
            })
            .collect();
        let mut energy = 0.0;
        for (p, &(g, k1, k3)) in pts.iter().zip(&state) {
            let [sx, _, _, ry] = p.st;
            energy += p.w
                * (0.5 * b1 * (sx * sx + ry * ry + 2.0 * nu * sx * ry)
                    + 0.5 * b2 * g * g
                    + 0.5 * b3 * (bil(k1, k1) + 2.0 * bil(k1, k3)));
        }
        let at = |ix: usize, iy: usize| ix * ny + iy;
        let wq = |dx, dy| nl.field(&self.tr, q, dx, dy);
        let (wx, wy, wxy) = (wq(1, 0), wq(0, 1), wq(1, 1));
        let (wxxy, wxyy) = (wq(2, 1), wq(1, 2));
        for (k, m) in self.modes.iter().enumerate() {
            let (x0, x1, x2) = (&nl.fx[k][0], &nl.fx[k][1], &nl.fx[k][2]);
            let (y0, y1, y2) = (&nl.fy[k][0], &nl.fy[k][1], &nl.fy[k][2]);
            // ∂A, ∂A_y (along x at the y targets), ∂B, ∂B_x (along y at the x targets).
            let mut dab = vec![[0.0; 4]; ax.targets.len() * nty];
            if m.fam == Family::Transverse {
                for jy in 0..nty {
                    let ty = ay.at_target(jy);
                    let da = ax.cumulative(|ix| {
                        x1[ix] * (y0[ty] * wxy[at(ix, ty)] + y1[ty] * wx[at(ix, ty)])
                    });
                    let day = ax.cumulative(|ix| {
                        x1[ix]
                            * (2.0 * wxy[at(ix, ty)] * y1[ty]
                                + y0[ty] * wxyy[at(ix, ty)]
                                + wx[at(ix, ty)] * y2[ty])
                    });
                    for jx in 0..ax.targets.len() {
                        dab[jx * nty + jy][0] = da[jx];
                        dab[jx * nty + jy][1] = day[jx];
                    }
                }
                for jx in 0..ax.targets.len() {
                    let tx = ax.at_target(jx);
                    let db = ay.cumulative(|iy| {
                        y1[iy] * (x0[tx] * wxy[at(tx, iy)] + x1[tx] * wy[at(tx, iy)])
                    });
                    let dbx = ay.cumulative(|iy| {
                        y1[iy]
                            * (2.0 * wxy[at(tx, iy)] * x1[tx]
                                + x0[tx] * wxxy[at(tx, iy)]
                                + wy[at(tx, iy)] * x2[tx])
                    });
                    for jy in 0..nty {
                        dab[jx * nty + jy][2] = db[jy];
                        dab[jx * nty + jy][3] = dbx[jy];
                    }
                }
            }
            for (p, &(g, k1, k3)) in pts.iter().zip(&state) {
                let (tx, ty) = (ax.at_target(p.jx), ay.at_target(p.jy));
                let (ex, ey) = (x1[tx] * y0[ty], x0[tx] * y1[ty]);
                let [sx, _, _, ry] = p.st;
                let terms: Vec<f64> = match m.fam {
                    Family::StretchX => vec![b1 * sx * ex, b1 * nu * ry * ex, b2 * g * ey],
                    Family::StretchY => vec![b1 * ry * ey, b1 * nu * sx * ey, b2 * g * ex],
                    Family::Transverse => {
                        let [wx, wy, wxx, wyy, wxy] = p.wd;
                        let [_, ay_, _, bx] = p.ab;
                        let [da, day, db, dbx] = dab[p.jx * nty + p.jy];
                        let (fx, fy) = (ex, ey);
                        let fxx = x2[tx] * y0[ty];
                        let fyy = x0[tx] * y2[ty];
                        let fxy = x1[tx] * y1[ty];
                        let dn = fx * wy + wx * fy - da - db;
                        let dk1 = [fxx, fyy, fxy];
                        let dk3 = [
                            fxx * (0.5 * wx * wx - 0.5 * wy * wy)
                                + wxx * (wx * fx - wy * fy)
                                + fy * bx
                                + wy * dbx,
                            fyy * (0.5 * wy * wy - 0.5 * wx * wx)
                                + wyy * (wy * fy - wx * fx)
                                + fx * ay_
                                + wx * day,
                            fxy * (0.5 * wx * wx + 0.5 * wy * wy) + wxy * (wx * fx + wy * fy),
                        ]
                        .map(|v| curv * v);
                        vec![
                            b2 * g * shear * dn,
                            b3 * bil(dk1, k1),
                            b3 * bil(dk1, k3),
                            b3 * bil(k1, dk3),
                        ]
                    }
                };
                for term in terms {
                    val[k + off] -= p.w * term;
                    mag[k + off] += p.w * term.abs();
                }
            }
        }
        (energy, Forces { val, mag })
    }

    /// The strain energy of the exact geometry of this R (s = r = 0 inside it): shear
    /// angle γ = R_,x · R_,y and κ_αβ = n · ∂αβR with n the unit normal, untruncated:
    /// U = ½∫∫{β1[s_x² + r_y² + 2ν s_x r_y] + β2(s_y + r_x + γ)²} + ½∫∫β3 Q(κ). Also
    /// |R_,x|² − 1 and |R_,y|² − 1 at every plate point (the fibre lengths).
    fn nl_strain_exact(&self, q: &[f64]) -> (f64, Vec<f64>) {
        let nl = self.nl();
        let (ax, ay) = (&nl.ax, &nl.ay);
        let ny = ay.len();
        let (ntx, nty) = (ax.targets.len(), ay.targets.len());
        let (b1, b2, b3, nu) = (self.beta1, self.beta2, self.beta3, self.nu);
        let tr = &self.tr;
        let f = |dx, dy| nl.field(tr, q, dx, dy);
        let (wx, wy, wxx, wyy, wxy) = (f(1, 0), f(0, 1), f(2, 0), f(0, 2), f(1, 1));
        let (wxxy, wxyy) = (f(2, 1), f(1, 2));
        let at = |ix: usize, iy: usize| ix * ny + iy;
        // B(x, y_t) and B_x at every x abscissa: [ix · nty + jy]; A and A_y at every y
        // abscissa: [jx · ny + iy].
        let mut bb = vec![[0.0; 2]; ax.len() * nty];
        for ix in 0..ax.len() {
            let cb = ay.cumulative(|iy| wy[at(ix, iy)] * wxy[at(ix, iy)]);
            let cbx = ay.cumulative(|iy| {
                wxy[at(ix, iy)] * wxy[at(ix, iy)] + wy[at(ix, iy)] * wxxy[at(ix, iy)]
            });
            for jy in 0..nty {
                bb[ix * nty + jy] = [cb[jy], cbx[jy]];
            }
        }
        let mut aa = vec![[0.0; 2]; ntx * ny];
        for iy in 0..ny {
            let ca = ax.cumulative(|ix| wx[at(ix, iy)] * wxy[at(ix, iy)]);
            let cay = ax.cumulative(|ix| {
                wxy[at(ix, iy)] * wxy[at(ix, iy)] + wx[at(ix, iy)] * wxyy[at(ix, iy)]
            });
            for jx in 0..ntx {
                aa[jx * ny + iy] = [ca[jx], cay[jx]];
            }
        }
        // f1 = ½w_x² + ⅛w_x⁴ + ½B² and its derivatives at (x abscissa ix, y target jy).
        let f1 = |ix: usize, jy: usize| {
            let p = at(ix, ay.at_target(jy));
            let (g, gxx, gxy, gxyy, gy, gyy) = (wx[p], wxx[p], wxy[p], wxyy[p], wy[p], wyy[p]);
            let [b, bx] = bb[ix * nty + jy];
            let by = gy * gxy;
            let byy = gyy * gxy + gy * gxyy;
            let c = g + 0.5 * g * g * g;
            [
                0.5 * g * g + 0.125 * g.powi(4) + 0.5 * b * b,
                c * gxx + b * bx,
                c * gxy + b * by,
                (1.0 + 1.5 * g * g) * gxy * gxy + c * gxyy + by * by + b * byy,
            ]
        };
        // f2 = ½w_y² + ⅛w_y⁴ + ½A² and its derivatives at (x target jx, y abscissa iy).
        let f2 = |jx: usize, iy: usize| {
            let p = at(ax.at_target(jx), iy);
            let (h, hyy, hxy, hxxy, hx, hxx) = (wy[p], wyy[p], wxy[p], wxxy[p], wx[p], wxx[p]);
            let [a, ay_] = aa[jx * ny + iy];
            let a_x = hx * hxy;
            let a_xx = hxx * hxy + hx * hxxy;
            let c = h + 0.5 * h * h * h;
            [
                0.5 * h * h + 0.125 * h.powi(4) + 0.5 * a * a,
                c * hyy + a * ay_,
                c * hxy + a * a_x,
                (1.0 + 1.5 * h * h) * hxy * hxy + c * hxxy + a_x * a_x + a * a_xx,
            ]
        };
        // u1_y = −∫₀ˣ f1_y, u1_yy = −∫₀ˣ f1_yy; u2_x = −∫₀ʸ f2_x, u2_xx = −∫₀ʸ f2_xx.
        let mut u1y = vec![[0.0; 2]; ntx * nty];
        for jy in 0..nty {
            let c2 = ax.cumulative(|ix| f1(ix, jy)[2]);
            let c3 = ax.cumulative(|ix| f1(ix, jy)[3]);
            for jx in 0..ntx {
                u1y[jx * nty + jy] = [c2[jx], c3[jx]];
            }
        }
        let mut u2x = vec![[0.0; 2]; ntx * nty];
        for jx in 0..ntx {
            let c2 = ay.cumulative(|iy| f2(jx, iy)[2]);
            let c3 = ay.cumulative(|iy| f2(jx, iy)[3]);
            for jy in 0..nty {
                u2x[jx * nty + jy] = [c2[jy], c3[jy]];
            }
        }
        let sx_modes = self.family(Family::StretchX);
        let sy_modes = self.family(Family::StretchY);
        let (sx, sy) = (nl.field(&sx_modes, q, 1, 0), nl.field(&sx_modes, q, 0, 1));
        let (rx, ry) = (nl.field(&sy_modes, q, 1, 0), nl.field(&sy_modes, q, 0, 1));
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let mut energy = 0.0;
        let mut fibres = Vec::new();
        for &(jx, jy, w) in &nl.pts {
            let (tx, ty) = (ax.at_target(jx), ay.at_target(jy));
            let p = at(tx, ty);
            let g1 = f1(tx, jy);
            let g2 = f2(jx, ty);
            let [u1_y, u1_yy] = u1y[jx * nty + jy].map(|v| -v);
            let [u2_x, u2_xx] = u2x[jx * nty + jy].map(|v| -v);
            let r_x = [1.0 - g1[0], u2_x, wx[p]];
            let r_y = [u1_y, 1.0 - g2[0], wy[p]];
            let r_xx = [-g1[1], u2_xx, wxx[p]];
            let r_xy = [-g1[2], -g2[2], wxy[p]];
            let r_yy = [u1_yy, -g2[1], wyy[p]];
            let nv = cross(r_x, r_y);
            let nn = dot(nv, nv).sqrt();
            let nv = nv.map(|v| v / nn);
            let (kxx, kyy, kxy) = (dot(nv, r_xx), dot(nv, r_yy), dot(nv, r_xy));
            let gamma = dot(r_x, r_y);
            let e = sy[p] + rx[p] + gamma;
            energy += w
                * (0.5 * b1 * (sx[p] * sx[p] + ry[p] * ry[p] + 2.0 * nu * sx[p] * ry[p])
                    + 0.5 * b2 * e * e
                    + 0.5
                        * b3
                        * (kxx * kxx
                            + kyy * kyy
                            + 2.0 * nu * kxx * kyy
                            + 2.0 * (1.0 - nu) * kxy * kxy));
            fibres.push(dot(r_x, r_x) - 1.0);
            fibres.push(dot(r_y, r_y) - 1.0);
        }
        (energy, fibres)
    }
}

/// Several panels (docs/physics.md §10b): each panel's forces from its own [`Brute`] (its
/// tip mass one more point of its inertia sums), written here from the kinematics alone —
/// a panel sees only its own coordinates and the hub rate; the hub row is the sum of the
/// panels' hub rows, −J ω̇ once.
struct Multi {
    free: bool,
    j_hub: f64,
    /// Each panel's brute force and the index of its first mode among all modes.
    parts: Vec<(Brute, usize)>,
    modes: Vec<ModeDef>,
}

/// The single-plate spec of one panel (its plate, modes and radius; no hub inertia).
fn panel_view(spec: &ModelSpec, p: &kanegen_codegen::model::Panel) -> ModelSpec {
    let mut v = spec.clone();
    v.plate = p.plate.clone();
    v.modes = p.modes;
    v.hub.radius = p.radius;
    v.hub.inertia = 0.0;
    v.panels.clear();
    v
}

impl Multi {
    fn new(spec: &ModelSpec, grid: usize, inner: usize) -> Multi {
        Multi::build(spec, grid, inner, NL_SEG, NlTerms::ALL)
    }

    /// [`Multi::new`] with the nonlinear order's segment rule and terms chosen.
    fn build(spec: &ModelSpec, grid: usize, inner: usize, seg: usize, terms: NlTerms) -> Multi {
        let mut first = 0;
        let mut modes = Vec::new();
        let parts = spec
            .panel_list()
            .iter()
            .map(|p| {
                let view = panel_view(spec, p);
                let tip = p.tip_mass.map(|t| (t.mass, t.position));
                let b = Brute::build(&view, tip, grid, inner, seg, terms);
                let at = first;
                first += b.modes.len();
                modes.extend_from_slice(&b.modes);
                (b, at)
            })
            .collect();
        Multi {
            free: matches!(spec.hub.motion, Motion::Free),
            j_hub: spec.hub.inertia,
            parts,
            modes,
        }
    }

    fn combine(&self, part: impl Fn(&Brute, std::ops::Range<usize>) -> Forces) -> Forces {
        let off = usize::from(self.free);
        let n = self.modes.len() + off;
        let (mut val, mut mag) = (vec![0.0; n], vec![0.0; n]);
        for (b, first) in &self.parts {
            let f = part(b, *first..*first + b.modes.len());
            for r in 0..f.val.len() {
                // The panel's hub row (r < off) goes to the hub row, its own rows after it.
                let to = if r < off { r } else { r + first };
                val[to] += f.val[r];
                mag[to] += f.mag[r];
            }
        }
        Forces { val, mag }
    }
}

/// The brute-force forces of one plate or of several panels.
trait BruteForce {
    fn free(&self) -> bool;
    fn modes(&self) -> &[ModeDef];
    fn dof(&self) -> usize {
        self.modes().len() + usize::from(self.free())
    }
    fn inertia(&self, omega: f64, omega_dot: f64, q: &[f64], u: &[f64], ud: &[f64]) -> Forces;
    fn active(&self, q: &[f64]) -> Forces;
}

impl BruteForce for Brute {
    fn free(&self) -> bool {
        self.free
    }
    fn modes(&self) -> &[ModeDef] {
        &self.modes
    }
    fn inertia(&self, omega: f64, omega_dot: f64, q: &[f64], u: &[f64], ud: &[f64]) -> Forces {
        Brute::inertia(self, omega, omega_dot, q, u, ud)
    }
    fn active(&self, q: &[f64]) -> Forces {
        Brute::active(self, q)
    }
}

impl BruteForce for Multi {
    fn free(&self) -> bool {
        self.free
    }
    fn modes(&self) -> &[ModeDef] {
        &self.modes
    }
    fn inertia(&self, omega: f64, omega_dot: f64, q: &[f64], u: &[f64], ud: &[f64]) -> Forces {
        let mut f =
            self.combine(|b, r| b.inertia(omega, omega_dot, &q[r.clone()], &u[r.clone()], &ud[r]));
        if self.free {
            f.val[0] -= self.j_hub * omega_dot;
            f.mag[0] += (self.j_hub * omega_dot).abs();
        }
        f
    }
    fn active(&self, q: &[f64]) -> Forces {
        self.combine(|b, r| b.active(&q[r]))
    }
}

/// The brute force of `spec`: one plate, or its `[[panel]]` tables.
fn brute_force(spec: &ModelSpec, grid: usize, inner: usize) -> Box<dyn BruteForce> {
    if spec.panels.is_empty() {
        Box::new(Brute::new(spec, grid, inner))
    } else {
        Box::new(Multi::new(spec, grid, inner))
    }
}

/// [`brute_force`] with the nonlinear order's segment rule and terms chosen.
fn brute_force_with(
    spec: &ModelSpec,
    grid: usize,
    inner: usize,
    seg: usize,
    terms: NlTerms,
) -> Box<dyn BruteForce> {
    if spec.panels.is_empty() {
        Box::new(Brute::build(spec, None, grid, inner, seg, terms))
    } else {
        Box::new(Multi::build(spec, grid, inner, seg, terms))
    }
}

// ---------------------------------------------------------------------------------------
// kanegen's side: compiled models or the derivation's expression graph.

enum Kane {
    Compiled(&'static dyn kanegen::Model),
    Derived(Box<EquationsOfMotion>),
}

impl Kane {
    /// M (column-major) and f at (t, q, u); for a prescribed hub the derived equations
    /// use (ω, ω̇) as given, the compiled ones their own spin law at t.
    fn eval(&self, t: f64, spin: (f64, f64), q: &[f64], u: &[f64]) -> (Vec<f64>, Vec<f64>) {
        match self {
            Kane::Compiled(m) => {
                let n = m.info().dof();
                let mut mm = vec![0.0; n * n];
                let mut f = vec![0.0; n];
                m.mass(m.info().hub_at(t), q, &mut mm);
                m.forcing(m.info().hub_at(t), q, u, &mut f);
                (mm, f)
            }
            Kane::Derived(eom) => {
                let mut values = vec![0.0; eom.graph.symbol_count()];
                for i in 0..eom.dof {
                    values[eom.q[i] as usize] = q[i];
                    values[eom.u[i] as usize] = u[i];
                }
                if !eom.free_hub {
                    values[eom.omega as usize] = spin.0;
                    values[eom.omega_dot as usize] = spin.1;
                }
                (
                    eom.graph.eval(&eom.mass, &values),
                    eom.graph.eval(&eom.forcing, &values),
                )
            }
        }
    }
}

/// Worst relative errors of one case.
#[derive(Default, Debug, Clone, Copy)]
struct Worst {
    total: f64,
    inertia: f64,
    elastic: f64,
}

impl Worst {
    fn join(self, o: Worst) -> Worst {
        Worst {
            total: self.total.max(o.total),
            inertia: self.inertia.max(o.inertia),
            elastic: self.elastic.max(o.elastic),
        }
    }

    fn max(self) -> f64 {
        self.total.max(self.inertia).max(self.elastic)
    }
}

fn rel(a: f64, b: f64, scale: f64) -> f64 {
    if scale == 0.0 {
        if a == b { 0.0 } else { f64::INFINITY }
    } else {
        (a - b).abs() / scale
    }
}

/// Compare kanegen with the brute force at `states` random states; assert agreement to
/// `TOL`.
fn check_case(label: &str, spec: &ModelSpec, kane: &Kane, states: usize, seed: u64) -> Worst {
    let (worst, failures) = measure_case(label, spec, kane, states, seed);
    assert!(
        failures.is_empty(),
        "{} mismatches:\n{}",
        failures.len(),
        failures.join("\n")
    );
    worst
}

/// The comparison of [`check_case`] without the assertion: the worst relative errors and
/// a description of every comparison above `TOL`.
fn measure_case(
    label: &str,
    spec: &ModelSpec,
    kane: &Kane,
    states: usize,
    seed: u64,
) -> (Worst, Vec<String>) {
    let brute = brute_force(spec, GRID, INNER);
    measure_with(label, spec, &*brute, kane, states, seed)
}

/// [`measure_case`] against a given brute force.
fn measure_with(
    label: &str,
    spec: &ModelSpec,
    brute: &dyn BruteForce,
    kane: &Kane,
    states: usize,
    seed: u64,
) -> (Worst, Vec<String>) {
    let n = brute.dof();
    let nd = brute.modes().len();
    let mut rng = Lcg::new(seed);
    let mut worst = Worst::default();
    let mut failures = Vec::new();
    let (steady, ramp) = match spec.hub.motion {
        Motion::SpinUp {
            steady_rate,
            ramp_time,
        } => (steady_rate, ramp_time),
        Motion::Free => (0.0, 0.0),
    };
    for st in 0..states {
        // Deformations O(0.01–0.1): q ~ 0.05, q̇ ~ 0.3, q̈ ~ 1 (stretch a little smaller).
        let mut q = vec![0.0; nd];
        let mut u = vec![0.0; nd];
        let mut ud = vec![0.0; nd];
        for k in 0..nd {
            let s = if brute.modes()[k].fam == Family::Transverse {
                1.0
            } else {
                0.3
            };
            // Every other state has no stretch deformation, so the stretch equations carry
            // no elastic force and their inertia check has no rounding floor (below).
            let no_stretch = st % 2 == 1 && brute.modes()[k].fam != Family::Transverse;
            q[k] = if no_stretch { 0.0 } else { rng.sym(0.08 * s) };
            u[k] = rng.sym(0.5 * s);
            ud[k] = rng.sym(1.0 * s);
        }
        // Hub: ω, ω̇ (prescribed: the model's law at a random t, or random for derived).
        let (t, omega, omega_dot) = match (&kane, brute.free()) {
            (_, true) => (rng.range(0.0, 10.0), rng.sym(2.0), rng.sym(1.0)),
            (Kane::Compiled(m), false) => {
                let t = if st == 0 {
                    1.3 * ramp
                } else {
                    rng.range(0.05, 1.2 * ramp)
                };
                let (w, wd) = kanegen_testkit::spin(m, t).expect("prescribed model has a spin law");
                // The law of eq. 31, written here independently.
                let (we, wde) = if t < ramp {
                    let k = 2.0 * std::f64::consts::PI / ramp;
                    (
                        steady / ramp * (t - (k * t).sin() / k),
                        steady / ramp * (1.0 - (k * t).cos()),
                    )
                } else {
                    (steady, 0.0)
                };
                assert!(
                    (w - we).abs() <= 1e-12 * steady && (wd - wde).abs() <= 1e-12 * steady,
                    "{label}: spin({t}) = ({w}, {wd}), eq. 31 gives ({we}, {wde})"
                );
                (t, w, wd)
            }
            (Kane::Derived(_), false) => (0.0, rng.range(0.5, 15.0), rng.sym(3.0)),
        };
        let theta = rng.sym(3.0);
        // Full vectors of kanegen (θ, ω first for a free hub).
        let mut qf = Vec::with_capacity(n);
        let mut uf = Vec::with_capacity(n);
        let mut udf = Vec::with_capacity(n);
        if brute.free() {
            qf.push(theta);
            uf.push(omega);
            udf.push(omega_dot);
        }
        qf.extend_from_slice(&q);
        uf.extend_from_slice(&u);
        udf.extend_from_slice(&ud);

        let (mm, f) = kane.eval(t, (omega, omega_dot), &qf, &uf);
        // Elastic part alone: u = 0, ω = ω̇ = 0 (t = 0 is at rest for the spin-up law).
        let zero = vec![0.0; n];
        if let Kane::Compiled(m) = kane
            && let Some(s0) = kanegen_testkit::spin(m, 0.0)
        {
            assert_eq!(s0, (0.0, 0.0), "{label}: spin(0) must be at rest");
        }
        let (_, f0) = kane.eval(0.0, (0.0, 0.0), &qf, &zero);

        let fs = brute.inertia(omega, omega_dot, &q, &u, &ud);
        let fa = brute.active(&q);
        for r in 0..n {
            let mut mu = 0.0;
            let mut mterm: f64 = 0.0;
            for c in 0..n {
                let t = mm[r + c * n] * udf[c];
                mu += t;
                mterm = mterm.max(t.abs());
            }
            let kane_total = mu - f[r];
            let brute_total = -(fs.val[r] + fa.val[r]);
            let kane_inertia = mu - f[r] + f0[r];
            // The inertia part of kanegen is f(t, q, u) − f(0, q, 0): that subtraction
            // carries the rounding of the elastic force (~1e-16 of it), so the inertia
            // comparison is relative to at least 1e-6 of the elastic term (a tolerance of
            // 1e-15 of it, a few ulps). The `soft` copies of every case (E × 1e-12) make
            // this floor negligible and check the inertia of all states at full strength.
            let inertia_scale = fs.mag[r].max(mterm).max(1e-6 * fa.mag[r]);
            let elastic_scale = fa.mag[r];
            let total_scale = inertia_scale.max(elastic_scale).max(f[r].abs());
            let e_total = rel(kane_total, brute_total, total_scale);
            let e_inertia = rel(kane_inertia, -fs.val[r], inertia_scale);
            let e_elastic = rel(f0[r], fa.val[r], elastic_scale);
            worst.total = worst.total.max(e_total);
            worst.inertia = worst.inertia.max(e_inertia);
            worst.elastic = worst.elastic.max(e_elastic);
            if e_total.max(e_inertia).max(e_elastic) > TOL {
                failures.push(format!(
                    "{label} state {st} eq {r}: kanegen M u̇ − f = {kane_total:.12e}, \
                     brute −(F* + F) = {brute_total:.12e} (rel {e_total:.2e}); \
                     inertia kanegen {kane_inertia:.12e} vs brute {:.12e} (rel {e_inertia:.2e}, \
                     scale {inertia_scale:.3e}); elastic kanegen {:.12e} vs brute {:.12e} \
                     (rel {e_elastic:.2e}, scale {elastic_scale:.3e})",
                    -fs.val[r], f0[r], fa.val[r]
                ));
            }
        }
    }
    println!(
        "{label:<34} n={n:>2} worst rel: total {:.2e}  inertia {:.2e}  elastic {:.2e}",
        worst.total, worst.inertia, worst.elastic
    );
    (worst, failures)
}

fn seed_spec(name: &str) -> ModelSpec {
    kanegen_testkit::spec(name)
}

fn check_seed(name: &str, seed: u64) -> Worst {
    let spec = seed_spec(name);
    let model = kanegen::find(name).unwrap_or_else(|| panic!("model {name} not compiled"));
    let info = model.info();
    // The compiled model's description must match the file and the ordering of docs/physics.md §3.
    let mut names: Vec<String> = Vec::new();
    if matches!(spec.hub.motion, Motion::Free) {
        names.push("theta".into());
    }
    for m in mode_list(&spec) {
        names.push(format!("q_{}_{}_{}", m.fam.name(), m.i, m.j));
    }
    let got: Vec<String> = info.coordinates.iter().map(|s| s.to_string()).collect();
    assert_eq!(got, names, "{name}: coordinate order");
    assert_eq!(info.hub_inertia, spec.hub.inertia, "{name}: hub inertia");
    let order = match info.order {
        kanegen_runtime::Order::Zero => Order::Zero,
        kanegen_runtime::Order::First => Order::First,
        kanegen_runtime::Order::Full => Order::Full,
        kanegen_runtime::Order::Nonlinear => Order::Nonlinear,
    };
    assert_eq!(order, spec.order, "{name}: order");
    assert_eq!(
        kanegen_testkit::spin(model, 0.0).is_none(),
        matches!(spec.hub.motion, Motion::Free),
        "{name}: spin law presence"
    );
    let w = check_case(name, &spec, &Kane::Compiled(model), 4, seed);
    w.join(check_soft(name, &spec, seed))
}

/// The same scene with E × 1e-12, derived and checked through the expression graph: the
/// elastic forces become negligible, so the inertia comparison is at full strength.
fn check_soft(label: &str, spec: &ModelSpec, seed: u64) -> Worst {
    let mut soft = spec.clone();
    soft.plate.youngs_modulus *= 1e-12;
    for p in &mut soft.panels {
        p.plate.youngs_modulus *= 1e-12;
    }
    let eom = kane::derive(&soft, kane::DeriveOptions::default());
    check_case(
        &format!("{label} (soft)"),
        &soft,
        &Kane::Derived(Box::new(eom)),
        4,
        seed + 1000,
    )
}

fn scene_toml(order: &str, motion: &str, inertia: f64, radius: f64, modes: &str) -> String {
    let hub_extra = if motion == "spin_up" {
        "steady_rate = 12.0\nramp_time = 4.0\n"
    } else {
        ""
    };
    format!(
        "name = \"brute_scene\"\norder = \"{order}\"\n\n[hub]\nmotion = \"{motion}\"\n\
         inertia = {inertia:?}\nradius = {radius:?}\n{hub_extra}\n[plate]\nlength = 1.3\n\
         width = 0.6\nthickness = 0.004\nyoungs_modulus = 7.0e10\npoisson_ratio = 0.3\n\
         areal_density = 7.5\n\n[modes]\n{modes}\n"
    )
}

fn check_scene(label: &str, toml_text: &str, seed: u64) -> Worst {
    let spec = parse_model("brute_scene.toml", toml_text)
        .unwrap_or_else(|e| panic!("{label}: invalid scene: {e:?}\n{toml_text}"));
    let t0 = Instant::now();
    let eom = kane::derive(&spec, kane::DeriveOptions::default());
    let dt = t0.elapsed();
    let brute_dof = spec
        .panel_list()
        .iter()
        .map(kanegen_codegen::model::Panel::dof)
        .sum::<usize>()
        + usize::from(matches!(spec.hub.motion, Motion::Free));
    assert_eq!(eom.dof, brute_dof, "{label}: dof");
    let w = check_case(label, &spec, &Kane::Derived(Box::new(eom)), 4, seed);
    println!("{label:<34} (derive took {:.2} s)", dt.as_secs_f64());
    w.join(check_soft(label, &spec, seed))
}

// ---------------------------------------------------------------------------------------
// Tests.

/// The mode functions the brute force takes from `modes::eval` agree with the formulas of
/// docs/physics.md §3 (own roots, own derivatives by finite differences, own normalisation).
#[test]
fn mode_functions_match_physics_md() {
    // Roots of cos β cosh β = ∓1 by bisection.
    let root = |lo: f64, hi: f64, sign: f64| {
        let g = |b: f64| b.cos() * b.cosh() - sign;
        let (mut lo, mut hi) = (lo, hi);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if (g(lo) > 0.0) == (g(mid) > 0.0) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    let clamped_beta = [
        root(1.5, 2.5, -1.0),
        root(4.0, 5.0, -1.0),
        root(7.5, 8.2, -1.0),
    ];
    for (m, want) in [1.8751040687, 4.6940911330, 7.8547574382]
        .iter()
        .enumerate()
    {
        assert!(
            (clamped_beta[m] - want).abs() < 1e-9,
            "beta_{} = {}",
            m + 1,
            clamped_beta[m]
        );
    }
    let ff_beta = [root(4.5, 5.0, 1.0), root(7.6, 8.1, 1.0)];
    assert!((ff_beta[0] - 4.7300407449).abs() < 1e-9);
    assert!((ff_beta[1] - 7.8532046241).abs() < 1e-9);
    let c_m = |m: usize, x: f64| {
        let b = clamped_beta[m - 1];
        let s = (b.cosh() + b.cos()) / (b.sinh() + b.sin());
        (b * x).cosh() - (b * x).cos() - s * ((b * x).sinh() - (b * x).sin())
    };
    let f_n = |n: usize, x: f64| match n {
        1 => 1.0,
        2 => 3f64.sqrt() * (1.0 - 2.0 * x),
        _ => {
            let b = ff_beta[n - 3];
            let s = (b.cosh() - b.cos()) / (b.sinh() - b.sin());
            (b * x).cosh() + (b * x).cos() - s * ((b * x).sinh() + (b * x).sin())
        }
    };
    let sine = |i: usize, x: f64| ((2.0 * i as f64 - 1.0) * std::f64::consts::PI * x / 2.0).sin();
    let gl = gauss_legendre(30);
    let r01 = rule_on(&gl, 0.0, 1.0);
    for m in 1..=3u32 {
        let norm: f64 = r01
            .iter()
            .map(|&(x, w)| w * eval(Fn1::Clamped { m, d: 0 }, x).powi(2))
            .sum();
        assert!((norm - 1.0).abs() < 1e-12, "∫C_{m}² = {norm}");
        assert!((eval(Fn1::Clamped { m, d: 0 }, 1.0).abs() - 2.0).abs() < 1e-9);
    }
    let h = 1e-4;
    for k in 0..=20 {
        let x = 0.03 + 0.94 * k as f64 / 20.0;
        for m in 1..=3usize {
            let mu = m as u32;
            let f = |d: u8, x: f64| eval(Fn1::Clamped { m: mu, d }, x);
            assert!((f(0, x) - c_m(m, x)).abs() < 1e-8, "C_{m}({x})");
            let d1 = (c_m(m, x + h) - c_m(m, x - h)) / (2.0 * h);
            let d2 = (c_m(m, x + h) - 2.0 * c_m(m, x) + c_m(m, x - h)) / (h * h);
            assert!(
                (f(1, x) - d1).abs() < 1e-6 * (1.0 + d1.abs()),
                "C_{m}'({x})"
            );
            assert!(
                (f(2, x) - d2).abs() < 1e-4 * (1.0 + d2.abs()),
                "C_{m}''({x})"
            );
        }
        for n in 1..=4usize {
            let nu = n as u32;
            let f = |d: u8, x: f64| eval(Fn1::FreeFree { n: nu, d }, x);
            assert!((f(0, x) - f_n(n, x)).abs() < 1e-8, "F_{n}({x})");
            let d1 = (f_n(n, x + h) - f_n(n, x - h)) / (2.0 * h);
            let d2 = (f_n(n, x + h) - 2.0 * f_n(n, x) + f_n(n, x - h)) / (h * h);
            assert!(
                (f(1, x) - d1).abs() < 1e-6 * (1.0 + d1.abs()),
                "F_{n}'({x})"
            );
            assert!(
                (f(2, x) - d2).abs() < 1e-4 * (1.0 + d2.abs()),
                "F_{n}''({x})"
            );
        }
        for i in 1..=3usize {
            let iu = i as u32;
            let f = |d: u8, x: f64| eval(Fn1::Sine { i: iu, d }, x);
            assert!((f(0, x) - sine(i, x)).abs() < 1e-13);
            let d1 = (sine(i, x + h) - sine(i, x - h)) / (2.0 * h);
            let d2 = (sine(i, x + h) - 2.0 * sine(i, x) + sine(i, x - h)) / (h * h);
            assert!((f(1, x) - d1).abs() < 1e-6 * (1.0 + d1.abs()));
            assert!((f(2, x) - d2).abs() < 1e-4 * (1.0 + d2.abs()));
        }
    }
    // Own Gauss–Legendre rule: exact for x^(2n−1), and ∫ e^x.
    let r = rule_on(&gauss_legendre(GRID), 0.0, 1.0);
    let p: f64 = r
        .iter()
        .map(|&(x, w)| w * x.powi(2 * GRID as i32 - 1))
        .sum();
    assert!((p - 1.0 / (2 * GRID) as f64).abs() < 1e-15);
    let e: f64 = r.iter().map(|&(x, w)| w * x.exp()).sum();
    assert!((e - (1f64.exp() - 1.0)).abs() < 1e-15);
}

/// The brute-force quadrature is converged: GRID/INNER against 32-point rules on the
/// hardest scenes (full order, three clamped modes / F_3 free-free).
#[test]
fn brute_force_quadrature_is_converged() {
    let specs = [
        seed_spec("seed_free_full"),
        parse_model(
            "brute_scene.toml",
            &scene_toml(
                "full",
                "free",
                40.0,
                0.25,
                "transverse = [3, 3]\nstretch_x = [1, 2]\nstretch_y = [2, 2]",
            ),
        )
        .expect("valid scene"),
    ];
    for spec in &specs {
        let coarse = Brute::new(spec, GRID, INNER);
        let fine = Brute::new(spec, 32, 32);
        let nd = coarse.modes.len();
        let mut rng = Lcg::new(77);
        for _ in 0..2 {
            let q: Vec<f64> = (0..nd).map(|_| rng.sym(0.1)).collect();
            let u: Vec<f64> = (0..nd).map(|_| rng.sym(0.5)).collect();
            let ud: Vec<f64> = (0..nd).map(|_| rng.sym(1.0)).collect();
            let (w, wd) = (rng.sym(2.0), rng.sym(1.0));
            let a = coarse.inertia_exact(w, wd, &q, &u, &ud, true);
            let b = fine.inertia_exact(w, wd, &q, &u, &ud, true);
            let ea = coarse.active(&q);
            let eb = fine.active(&q);
            let mut worst: f64 = 0.0;
            for r in 0..coarse.dof() {
                worst = worst.max((a.val[r] - b.val[r]).abs() / b.mag[r]);
                worst = worst.max((ea.val[r] - eb.val[r]).abs() / eb.mag[r].max(1e-300));
            }
            println!(
                "{}: {GRID}/{INNER} vs 32/32 points: rel {worst:.2e}",
                spec.name
            );
            assert!(worst < 1e-12, "quadrature not converged: {worst:e}");
        }
    }
}

#[test]
fn seeds_prescribed_first_and_zero() {
    let t0 = Instant::now();
    let mut w: f64 = 0.0;
    w = w.max(check_seed("seed_spinup_omega10", 1).max());
    w = w.max(check_seed("seed_spinup_omega15", 2).max());
    w = w.max(check_seed("seed_spinup_omega15_zero", 3).max());
    println!(
        "prescribed seeds: measured worst {w:.2e}; asserted ≤ {TOL:.0e} ({:.2} s)",
        t0.elapsed().as_secs_f64()
    );
}

#[test]
fn seeds_free_hub() {
    let t0 = Instant::now();
    let mut w: f64 = 0.0;
    w = w.max(check_seed("seed_free_slow", 4).max());
    w = w.max(check_seed("seed_free_fast", 5).max());
    w = w.max(check_seed("seed_free_fast_zero", 6).max());
    w = w.max(check_seed("seed_free_full", 7).max());
    println!(
        "free seeds: measured worst {w:.2e}; asserted ≤ {TOL:.0e} ({:.2} s)",
        t0.elapsed().as_secs_f64()
    );
}

/// Full order, prescribed hub, r0 ≠ 0, F_3 free-free transverse and two-index stretch
/// families (no seed covers these).
#[test]
fn derived_full_prescribed() {
    check_scene(
        "full/spin_up r0=0.2 T[2,3]",
        &scene_toml(
            "full",
            "spin_up",
            0.0,
            0.2,
            "transverse = [2, 3]\nstretch_x = [1, 2]\nstretch_y = [2, 2]",
        ),
        11,
    );
}

/// Full order, free hub, J = 0 and r0 ≠ 0.
#[test]
fn derived_full_free() {
    check_scene(
        "full/free J=0 r0=0.35 T[2,3]",
        &scene_toml(
            "full",
            "free",
            0.0,
            0.35,
            "transverse = [2, 3]\nstretch_x = [1, 2]\nstretch_y = [2, 2]",
        ),
        12,
    );
}

/// First and zero orders on scenes the seeds do not cover.
#[test]
fn derived_first_and_zero() {
    let modes = "transverse = [2, 3]\nstretch_x = [1, 2]\nstretch_y = [2, 2]";
    check_scene(
        "first/spin_up r0=0.2 T[2,3]",
        &scene_toml("first", "spin_up", 0.0, 0.2, modes),
        21,
    );
    check_scene(
        "first/free J=0 r0=0.35 T[2,3]",
        &scene_toml("first", "free", 0.0, 0.35, modes),
        22,
    );
    check_scene(
        "zero/spin_up r0=0.2 T[2,3]",
        &scene_toml("zero", "spin_up", 0.0, 0.2, modes),
        23,
    );
    check_scene(
        "zero/free J=25 r0=0.35 T[2,3]",
        &scene_toml("zero", "free", 25.0, 0.35, modes),
        24,
    );
    // Transverse modes only (stretch families absent), one in η.
    check_scene(
        "first/free J=3 r0=0.1 T[3,1]",
        &scene_toml("first", "free", 3.0, 0.1, "transverse = [3, 1]"),
        25,
    );
    check_scene(
        "full/spin_up r0=0 T[1,4] Sy[1,1]",
        &scene_toml(
            "full",
            "spin_up",
            0.0,
            0.0,
            "transverse = [1, 4]\nstretch_y = [1, 1]",
        ),
        26,
    );
}

/// Mutation tests: each planted error of `kane::Mutation`, derived through the same
/// entry point as the generator (`kane::derive` with the options `generate_with` passes
/// on), must make the brute-force comparison FAIL — by orders of magnitude above `TOL` —
/// while the unmutated derivation of the same scene passes. The scene has every
/// ingredient the mutations touch: first order (foreshortening), a spinning and
/// accelerating hub with moving modes (Coriolis), and stretch families with G_2 in both
/// directions and a plate length ≠ 1 (shear strain, x-derivatives of the stretch modes).
#[test]
fn planted_errors_are_caught() {
    use kane::Mutation;
    let toml_text = scene_toml(
        "first",
        "free",
        3.0,
        0.2,
        "transverse = [2, 3]\nstretch_x = [1, 2]\nstretch_y = [2, 2]",
    );
    let spec = parse_model("brute_scene.toml", &toml_text).expect("valid scene");
    let derive_with = |mutation: Option<Mutation>| {
        let opts = kane::DeriveOptions {
            mutation,
            ..kane::DeriveOptions::default()
        };
        Kane::Derived(Box::new(kane::derive(&spec, opts)))
    };
    let (clean, failures) = measure_case("unmutated", &spec, &derive_with(None), 4, 31);
    assert!(
        failures.is_empty(),
        "the unmutated derivation must pass: {failures:?}"
    );
    println!(
        "unmutated: measured {:.2e}; asserted ≤ {TOL:.0e}",
        clean.max()
    );
    for mutation in [
        Mutation::ShearTypo,
        Mutation::DropCoriolis,
        Mutation::ForeshorteningSign,
        Mutation::StretchDerivative,
    ] {
        let label = format!("{mutation:?}");
        let (w, failures) = measure_case(&label, &spec, &derive_with(Some(mutation)), 4, 31);
        println!(
            "{label}: measured discrepancy {:.2e}, {} comparisons above TOL; asserted ≥ {:.0e}",
            w.max(),
            failures.len(),
            1e3 * TOL
        );
        assert!(
            w.max() >= 1e3 * TOL && !failures.is_empty(),
            "{label}: the planted error was not caught (worst {:.2e})",
            w.max()
        );
    }
}

/// The polynomial transverse family (docs/physics.md §3a) at every order, free and
/// prescribed hubs, with the stretch families alongside.
#[test]
fn derived_polynomial_family() {
    let modes = "transverse = [3, 3]\ntransverse_family = \"polynomial\"\nstretch_x = [1, 2]\n\
                 stretch_y = [1, 1]";
    check_scene(
        "full/spin_up poly r0=0.2 T[3,3]",
        &scene_toml("full", "spin_up", 0.0, 0.2, modes),
        31,
    );
    check_scene(
        "full/free poly J=4 r0=0.3 T[3,3]",
        &scene_toml("full", "free", 4.0, 0.3, modes),
        32,
    );
    check_scene(
        "first/free poly J=0 r0=0.35 T[3,3]",
        &scene_toml("first", "free", 0.0, 0.35, modes),
        33,
    );
    check_scene(
        "first/spin_up poly r0=0 T[3,3]",
        &scene_toml("first", "spin_up", 0.0, 0.0, modes),
        34,
    );
    check_scene(
        "zero/spin_up poly r0=0.2 T[3,3]",
        &scene_toml("zero", "spin_up", 0.0, 0.2, modes),
        35,
    );
    check_scene(
        "zero/free poly J=25 r0=0.35 T[3,3]",
        &scene_toml("zero", "free", 25.0, 0.35, modes),
        36,
    );
}

/// The compiled polynomial-family model (models/poly_free_full.toml).
#[test]
fn compiled_polynomial_model() {
    check_seed("poly_free_full", 41);
}

/// Two unequal panels on one hub (docs/physics.md §10b): a wing at 0 with a tip mass off its
/// centre line and a narrower one at 2 rad on its own radius with a tip mass at its tip.
fn panels_toml(order: &str, motion: &str) -> String {
    let hub_extra = if motion == "spin_up" {
        "steady_rate = 12.0\nramp_time = 4.0\n"
    } else {
        "inertia = 3.0\n"
    };
    format!(
        "name = \"brute_panels\"\norder = \"{order}\"\n[hub]\nmotion = \"{motion}\"\n\
         radius = 0.2\n{hub_extra}\
         [[panel]]\nname = \"a\"\nlength = 1.3\nwidth = 0.6\nthickness = 0.004\n\
         youngs_modulus = 7.0e10\npoisson_ratio = 0.3\nareal_density = 7.5\n\
         [panel.modes]\ntransverse = [2, 3]\nstretch_x = [1, 2]\n\
         [panel.tip_mass]\nmass = 0.8\nposition = [1.0, 0.2]\n\
         [[panel]]\nname = \"b\"\nmount_angle = 2.0\nradius = 0.35\nlength = 0.9\n\
         width = 0.4\nthickness = 0.003\nyoungs_modulus = 5.0e10\npoisson_ratio = 0.25\n\
         areal_density = 5.0\n[panel.modes]\ntransverse = [3, 1]\nstretch_x = [1, 1]\n\
         stretch_y = [1, 1]\n[panel.tip_mass]\nmass = 0.5\n"
    )
}

/// Several panels with tip masses at every order, free and prescribed hubs.
#[test]
fn derived_panels_with_tip_masses() {
    let mut worst = Worst::default();
    for (k, order) in ["zero", "first", "full"].iter().enumerate() {
        for (m, motion) in ["free", "spin_up"].iter().enumerate() {
            let label = format!("panels {order} {motion}");
            let w = check_scene(
                &label,
                &panels_toml(order, motion),
                90 + 10 * k as u64 + m as u64,
            );
            worst = worst.join(w);
        }
    }
    println!("panels: worst {:.2e}; asserted ≤ {TOL:.0e}", worst.max());
}

/// The compiled two-wing scene (its generated code) against the brute force.
#[test]
fn compiled_two_wings() {
    let spec = seed_spec("two_wings");
    let model = kanegen::find("two_wings").expect("two_wings is compiled");
    check_case("two_wings", &spec, &Kane::Compiled(model), 4, 77);
    check_soft("two_wings", &spec, 78);
}

/// The planted errors of the panel terms are caught by the same comparison.
#[test]
fn planted_panel_errors_are_caught() {
    use kane::Mutation;
    let spec = parse_model("brute_panels.toml", &panels_toml("first", "free")).unwrap();
    let derive_with = |mutation: Option<Mutation>| {
        let opts = kane::DeriveOptions {
            mutation,
            ..kane::DeriveOptions::default()
        };
        Kane::Derived(Box::new(kane::derive(&spec, opts)))
    };
    let (_, failures) = measure_case("unmutated panels", &spec, &derive_with(None), 4, 41);
    assert!(
        failures.is_empty(),
        "the unmutated derivation must pass: {failures:?}"
    );
    for mutation in [
        Mutation::TipMassWithoutForeshortening,
        Mutation::HubRowFirstPanelOnly,
    ] {
        let label = format!("{mutation:?}");
        let (w, failures) = measure_case(&label, &spec, &derive_with(Some(mutation)), 4, 41);
        println!(
            "{label}: measured discrepancy {:.2e}, {} comparisons above TOL",
            w.max(),
            failures.len()
        );
        assert!(
            w.max() >= 1e3 * TOL && !failures.is_empty(),
            "{label}: the planted error was not caught (worst {:.2e})",
            w.max()
        );
    }
}

// ---------------------------------------------------------------------------------------
// The nonlinear order (docs/physics.md §10c).

/// A beam-like plate: one width function (A = B = 0, w_y = 0).
const NL_BEAM_MODES: &str = "transverse = [3, 1]\nstretch_x = [2, 1]";
/// A plate bent across its width (F_2, F_3): A, B, N and the plate curvature terms, and
/// stretch modes with shear in both directions (the degree-3 coupling β2 (s_y + r_x) N).
const NL_PLATE_MODES: &str = "transverse = [2, 3]\nstretch_x = [2, 2]\nstretch_y = [1, 2]";

fn nl_spec(motion: &str, inertia: f64, radius: f64, modes: &str) -> ModelSpec {
    parse_model(
        "brute_scene.toml",
        &scene_toml("nonlinear", motion, inertia, radius, modes),
    )
    .expect("valid scene")
}

/// A random deformation state of the size [`measure_with`] uses.
fn random_state(b: &Brute, rng: &mut Lcg) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut q = Vec::new();
    let mut u = Vec::new();
    let mut ud = Vec::new();
    for m in &b.modes {
        let s = if m.fam == Family::Transverse {
            1.0
        } else {
            0.3
        };
        q.push(rng.sym(0.08 * s));
        u.push(rng.sym(0.5 * s));
        ud.push(rng.sym(1.0 * s));
    }
    (q, u, ud)
}

/// f′(0) from f at ±τ, ±2τ, ±3τ (sixth order).
fn derivative6(f: impl Fn(f64) -> f64, tau: f64) -> f64 {
    (45.0 * (f(tau) - f(-tau)) - 9.0 * (f(2.0 * tau) - f(-2.0 * tau))
        + (f(3.0 * tau) - f(-3.0 * tau)))
        / (60.0 * tau)
}

/// The brute force of the nonlinear order checks itself against Lagrange's form: its
/// untruncated F*_r (this geometry, tip mass included) equals −(d/dt ∂T/∂u_r − ∂T/∂q_r)
/// of its own T = ½Jω² + ½∫∫ρV·V + ½mV·V (finite differences: T is exactly quadratic in
/// the speeds, sixth-order stencils in t and q); and the truncated F* satisfies the power
/// balance of T₄ (docs/physics.md §10c: the equations are those of T₄):
/// Σ_k q̇_k F*_k(≤3) + ω F*_ω(≤4) = −dT₄/dt, T₄ the λ⁰..λ⁴ part of T.
#[test]
fn nonlinear_brute_force_is_lagrangian() {
    let spec = nl_spec("free", 2.0, 0.3, NL_PLATE_MODES);
    let b = Brute::build(
        &spec,
        Some((0.8, [1.0, 0.2])),
        GRID,
        INNER,
        NL_SEG,
        NlTerms::ALL,
    );
    let nd = b.modes.len();
    let mut rng = Lcg::new(501);
    let (q, u, ud) = random_state(&b, &mut rng);
    let (omega, omega_dot) = (rng.sym(2.0), rng.sym(1.0));
    // Trajectory through the state: q(t) = q + t q̇ + ½t² q̈, q̇(t), ω(t) = ω + t ω̇.
    let traj = |t: f64| {
        let qt: Vec<f64> = (0..nd)
            .map(|k| q[k] + t * u[k] + 0.5 * t * t * ud[k])
            .collect();
        let ut: Vec<f64> = (0..nd).map(|k| u[k] + t * ud[k]).collect();
        (omega + t * omega_dot, qt, ut)
    };
    let exact = b.nl_inertia_exact(omega, omega_dot, &q, &u, &ud);
    let mut worst: f64 = 0.0;
    for r in 0..b.dof() {
        // ∂T/∂u_r at (ω, q, u): T is quadratic in (ω, u), so the central difference is exact.
        let p = |om: f64, qv: &[f64], uv: &[f64]| {
            let h = 0.1;
            if r == 0 {
                (b.nl_kinetic_energy(om + h, qv, uv) - b.nl_kinetic_energy(om - h, qv, uv))
                    / (2.0 * h)
            } else {
                let mut up = uv.to_vec();
                let mut um = uv.to_vec();
                up[r - 1] += h;
                um[r - 1] -= h;
                (b.nl_kinetic_energy(om, qv, &up) - b.nl_kinetic_energy(om, qv, &um)) / (2.0 * h)
            }
        };
        let dpdt = derivative6(
            |t| {
                let (om, qt, ut) = traj(t);
                p(om, &qt, &ut)
            },
            2e-3,
        );
        let dtdq = if r == 0 {
            0.0
        } else {
            derivative6(
                |h| {
                    let mut qh = q.clone();
                    qh[r - 1] += h;
                    b.nl_kinetic_energy(omega, &qh, &u)
                },
                2e-3,
            )
        };
        let lagrange = -(dpdt - dtdq);
        let e = (lagrange - exact.val[r]).abs() / exact.mag[r];
        println!(
            "row {r:>2}: F* {:+.12e}  Lagrange {lagrange:+.12e}  rel {e:.1e}",
            exact.val[r]
        );
        worst = worst.max(e);
    }
    println!("F* against Lagrange's form: worst rel {worst:.2e}");
    assert!(worst < 1e-8, "F* is not Lagrange's form: {worst:e}");

    // Power balance of the truncated equations.
    let trunc = b.inertia_nonlinear(omega, omega_dot, &q, &u, &ud);
    let lams = chebyshev(NL_LAMBDAS, 1.0);
    let t4 = |om: f64, qv: &[f64], uv: &[f64]| {
        let vals: Vec<Vec<f64>> = lams
            .iter()
            .map(|&l| {
                let sc = |v: &[f64]| v.iter().map(|x| l * x).collect::<Vec<_>>();
                vec![b.nl_kinetic_energy(om, &sc(qv), &sc(uv))]
            })
            .collect();
        low_coefficients(&lams, &vals, 4)
            .iter()
            .map(|c| c[0])
            .sum::<f64>()
    };
    let dt4 = derivative6(
        |t| {
            let (om, qt, ut) = traj(t);
            t4(om, &qt, &ut)
        },
        2e-3,
    );
    let mut power = omega * trunc.val[0];
    let mut scale = (omega * trunc.mag[0]).abs();
    for (k, &uk) in u.iter().enumerate() {
        power += uk * trunc.val[k + 1];
        scale += (uk * trunc.mag[k + 1]).abs();
    }
    let e = (power + dt4).abs() / scale;
    println!(
        "power of the truncated F* {power:+.12e}, −dT₄/dt {:+.12e}: rel {e:.1e}",
        -dt4
    );
    assert!(
        e < 1e-8,
        "the truncated F* is not the Lagrangian of T₄: {e:e}"
    );
}

/// U₄ of docs/physics.md §10c (N, κ to degree 3) against the energy of the exact geometry of
/// the brute force's R: shear angle R_,x·R_,y and κ_αβ = n·∂αβR with the exact unit normal,
/// untruncated, its λ² … λ⁴ coefficients extracted on [−0.1, 0.1] (20 Chebyshev points; U is
/// not a polynomial in λ there, the remainder is below 1e-13 of it). Also the fibres keep
/// their length (s = r = 0: |R_,x|² − 1 and |R_,y|² − 1 start at degree 6), and the
/// gradient by hand equals the derivative of U₄ (a quartic: the ±h, ±2h stencil is exact).
#[test]
fn nonlinear_strain_energy_matches_exact_geometry() {
    let spec = nl_spec("free", 0.0, 0.2, NL_PLATE_MODES);
    let b = Brute::new(&spec, GRID, INNER);
    let mut bend = Brute::new(&spec, GRID, INNER);
    bend.beta1 = 0.0;
    bend.beta2 = 0.0;
    let nd = b.modes.len();
    let mut rng = Lcg::new(502);
    let rho = 0.1;
    let lams = chebyshev(20, rho);
    for state in 0..2 {
        let (q, _, _) = random_state(&b, &mut rng);
        let sc = |l: f64, v: &[f64]| v.iter().map(|x| l * x).collect::<Vec<_>>();
        let coeffs = |f: &dyn Fn(&[f64]) -> Vec<f64>, kmax: usize| {
            let vals: Vec<Vec<f64>> = lams.iter().map(|&l| f(&sc(l, &q))).collect();
            low_coefficients(&lams, &vals, kmax)
                .into_iter()
                .enumerate()
                .map(|(k, c)| c.into_iter().map(|v| v / rho.powi(k as i32)).collect())
                .collect::<Vec<Vec<f64>>>()
        };
        // Fibre lengths with s = r = 0 (the transverse coordinates alone).
        let qw: Vec<f64> = (0..nd)
            .map(|k| {
                if b.modes[k].fam == Family::Transverse {
                    q[k]
                } else {
                    0.0
                }
            })
            .collect();
        // |R_,x|² − 1 is a polynomial of degree ≤ 8 in λ: exact from 12 points on [−1, 1].
        let fl = chebyshev(NL_LAMBDAS, 1.0);
        let vals: Vec<Vec<f64>> = fl
            .iter()
            .map(|&l| b.nl_strain_exact(&sc(l, &qw)).1)
            .collect();
        let floor = vals.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        let deg: Vec<f64> = low_coefficients(&fl, &vals, 8)
            .iter()
            .map(|c| c.iter().fold(0.0f64, |m, v| m.max(v.abs())) / floor)
            .collect();
        let shown: Vec<String> = deg.iter().map(|d| format!("{d:.1e}")).collect();
        println!(
            "state {state}: fibre strain |R_,x|² − 1, |R_,y|² − 1: max over the plate of its \
             λ^0..λ^8 coefficients / its largest value: {}",
            shown.join(" ")
        );
        assert!(
            deg[..6].iter().all(|&d| d < 1e-11),
            "a fibre stretches below degree 6"
        );
        assert!(deg[6] > 1e-3, "the degree-6 fibre strain is there");
        // The whole energy, and the bending energy alone (β3 ≪ β2: its share of U is small).
        for (what, bf) in [("U", &b), ("U_b", &bend)] {
            let exact = coeffs(&|qv| vec![bf.nl_strain_exact(qv).0], 4);
            let formula = coeffs(&|qv| vec![bf.nl_strain(qv).0], 4);
            for k in 0..=4 {
                println!(
                    "{what} state {state} λ^{k}: exact geometry {:+.12e}  §10c U₄ {:+.12e}",
                    exact[k][0], formula[k][0]
                );
            }
            let u2 = formula[2][0].abs();
            assert!(exact[0][0].abs() < 1e-12 * u2 && exact[1][0].abs() < 1e-12 * u2);
            // U_b is even in the deformation: its λ³ coefficient vanishes (to the rounding of
            // the extraction, ~1e-11 of the λ² one), the others are compared relative to
            // themselves.
            let degrees: &[usize] = if what == "U_b" {
                assert!(exact[3][0].abs() < 1e-9 * u2 && formula[3][0].abs() < 1e-9 * u2);
                &[2, 4]
            } else {
                &[2, 3, 4]
            };
            for &k in degrees {
                let e = (exact[k][0] - formula[k][0]).abs() / formula[k][0].abs();
                println!("{what} state {state} λ^{k}: rel {e:.1e}");
                assert!(
                    e < 1e-9,
                    "λ^{k} of U: §10c {} vs exact {}",
                    formula[k][0],
                    exact[k][0]
                );
            }
            // Gradient by hand against the quartic's exact derivative.
            let (_, grad) = bf.nl_strain(&q);
            let h = 0.01;
            let mut worst: f64 = 0.0;
            for k in 0..nd {
                if grad.mag[k + 1] == 0.0 {
                    // A stretch row of the bending energy alone.
                    continue;
                }
                let at = |d: f64| {
                    let mut qh = q.clone();
                    qh[k] += d;
                    bf.nl_strain(&qh).0
                };
                let du = (8.0 * (at(h) - at(-h)) - (at(2.0 * h) - at(-2.0 * h))) / (12.0 * h);
                let e = (-du - grad.val[k + 1]).abs() / grad.mag[k + 1];
                worst = worst.max(e);
            }
            println!("{what} state {state}: gradient by hand vs ∂U₄/∂q: worst rel {worst:.1e}");
            assert!(
                worst < 1e-9,
                "the gradient of U₄ by hand is wrong: {worst:e}"
            );
        }
    }
}

/// The nonlinear brute force's quadrature is converged (GRID/NL_SEG against 32/12).
#[test]
fn nonlinear_quadrature_is_converged() {
    for (spec, tip) in [
        (nl_spec("free", 0.0, 0.25, NL_PLATE_MODES), None),
        (
            nl_spec("free", 1.0, 0.1, NL_BEAM_MODES),
            Some((0.5, [1.3, 0.3])),
        ),
    ] {
        let coarse = Brute::build(&spec, tip, GRID, INNER, NL_SEG, NlTerms::ALL);
        let fine = Brute::build(&spec, tip, 32, 32, 12, NlTerms::ALL);
        let mut rng = Lcg::new(503);
        let mut worst: f64 = 0.0;
        for _ in 0..2 {
            let (q, u, ud) = random_state(&coarse, &mut rng);
            let (w, wd) = (rng.sym(2.0), rng.sym(1.0));
            let a = coarse.inertia_nonlinear(w, wd, &q, &u, &ud);
            let b = fine.inertia_nonlinear(w, wd, &q, &u, &ud);
            let ea = coarse.active(&q);
            let eb = fine.active(&q);
            for r in 0..coarse.dof() {
                worst = worst.max((a.val[r] - b.val[r]).abs() / b.mag[r]);
                worst = worst.max((ea.val[r] - eb.val[r]).abs() / eb.mag[r].max(1e-300));
            }
        }
        println!(
            "{} nonlinear, T{:?}: {GRID}/{NL_SEG} vs 32/12 points: rel {worst:.2e}",
            spec.name, spec.modes.transverse
        );
        assert!(worst < 1e-12, "quadrature not converged: {worst:e}");
    }
}

/// The nonlinear brute force with its new terms switched off (no ⅛w⁴, A², B², N, κ₃) is
/// the full order: against kanegen's full-order derivation (its T is quartic, so the
/// truncation to degree 3/4 keeps all of it). Validates the machinery of the nonlinear
/// brute force (composite line rules, jets, partial velocities, λ-extraction) apart from
/// the new terms themselves.
#[test]
fn nonlinear_brute_force_without_new_terms_is_full_order() {
    let scenes = [
        (
            "full/free J=2 r0=0.35 T[2,3] (nl off)",
            scene_toml("full", "free", 2.0, 0.35, NL_PLATE_MODES),
            61,
        ),
        (
            "full/spin_up r0=0.2 T[2,3] (nl off)",
            scene_toml("full", "spin_up", 0.0, 0.2, NL_PLATE_MODES),
            62,
        ),
        ("panels full free (nl off)", panels_toml("full", "free"), 63),
    ];
    let mut worst = Worst::default();
    for (label, toml_text, seed) in &scenes {
        let spec = parse_model("brute_scene.toml", toml_text).expect("valid scene");
        for soft in [false, true] {
            let mut spec = spec.clone();
            if soft {
                spec.plate.youngs_modulus *= 1e-12;
                for p in &mut spec.panels {
                    p.plate.youngs_modulus *= 1e-12;
                }
            }
            let eom = kane::derive(&spec, kane::DeriveOptions::default());
            let mut as_nl = spec.clone();
            as_nl.order = Order::Nonlinear;
            let brute = brute_force_with(&as_nl, GRID, INNER, NL_SEG, NlTerms::NONE);
            let label = format!("{label}{}", if soft { " (soft)" } else { "" });
            let (w, failures) = measure_with(
                &label,
                &spec,
                &*brute,
                &Kane::Derived(Box::new(eom)),
                4,
                seed + u64::from(soft) * 1000,
            );
            assert!(
                failures.is_empty(),
                "{} mismatches:\n{}",
                failures.len(),
                failures.join("\n")
            );
            worst = worst.join(w);
        }
    }
    println!(
        "nonlinear brute force without its new terms vs full order: worst {:.2e}; asserted ≤ {TOL:.0e}",
        worst.max()
    );
}

/// Nonlinear order, beam-like plate (one width function), free and prescribed hubs.
#[test]
fn derived_nonlinear_beam() {
    let w = check_scene(
        "nonlinear/free J=3 r0=0.1 T[3,1]",
        &scene_toml("nonlinear", "free", 3.0, 0.1, NL_BEAM_MODES),
        71,
    )
    .join(check_scene(
        "nonlinear/spin_up r0=0.2 T[3,1]",
        &scene_toml("nonlinear", "spin_up", 0.0, 0.2, NL_BEAM_MODES),
        72,
    ));
    println!(
        "nonlinear beam: worst {:.2e}; asserted ≤ {TOL:.0e}",
        w.max()
    );
}

/// Nonlinear order, a plate with width modes (F_2, F_3): A, B, N, the plate curvature
/// terms and the shear coupling of the stretch modes; free and prescribed hubs.
#[test]
fn derived_nonlinear_plate() {
    let w = check_scene(
        "nonlinear/free J=0 r0=0.35 T[2,3]",
        &scene_toml("nonlinear", "free", 0.0, 0.35, NL_PLATE_MODES),
        73,
    )
    .join(check_scene(
        "nonlinear/spin_up r0=0.2 T[2,3]",
        &scene_toml("nonlinear", "spin_up", 0.0, 0.2, NL_PLATE_MODES),
        74,
    ));
    println!(
        "nonlinear plate: worst {:.2e}; asserted ≤ {TOL:.0e}",
        w.max()
    );
}

/// Nonlinear order, two panels with tip masses, free and prescribed hubs.
#[test]
fn derived_nonlinear_panels() {
    let w = check_scene(
        "panels nonlinear free",
        &panels_toml("nonlinear", "free"),
        75,
    )
    .join(check_scene(
        "panels nonlinear spin_up",
        &panels_toml("nonlinear", "spin_up"),
        76,
    ));
    println!(
        "nonlinear panels: worst {:.2e}; asserted ≤ {TOL:.0e}",
        w.max()
    );
}

/// The planted errors of the nonlinear order are caught (the plate scene: N ≠ 0, a
/// spinning hub for the centrifugal quartic foreshortening).
#[test]
fn planted_nonlinear_errors_are_caught() {
    use kane::Mutation;
    let spec = nl_spec("free", 3.0, 0.2, NL_PLATE_MODES);
    let derive_with = |mutation: Option<Mutation>| {
        let opts = kane::DeriveOptions {
            mutation,
            ..kane::DeriveOptions::default()
        };
        Kane::Derived(Box::new(kane::derive(&spec, opts)))
    };
    let (clean, failures) = measure_case("unmutated nonlinear", &spec, &derive_with(None), 4, 81);
    assert!(
        failures.is_empty(),
        "the unmutated derivation must pass: {failures:?}"
    );
    println!(
        "unmutated: measured {:.2e}; asserted ≤ {TOL:.0e}",
        clean.max()
    );
    for mutation in [
        Mutation::QuarticForeshorteningSign,
        Mutation::DropMembraneShearN,
    ] {
        let label = format!("{mutation:?}");
        let (w, failures) = measure_case(&label, &spec, &derive_with(Some(mutation)), 4, 81);
        println!(
            "{label}: measured discrepancy {:.2e}, {} comparisons above TOL; asserted ≥ {:.0e}",
            w.max(),
            failures.len(),
            1e3 * TOL
        );
        assert!(
            w.max() >= 1e3 * TOL && !failures.is_empty(),
            "{label}: the planted error was not caught (worst {:.2e})",
            w.max()
        );
    }
}
