//! A hand-written dense formulation of the zero- and first-order equations: the baseline the
//! generated code is benchmarked against, and an independent check of the generator.
//!
//! The equations are the paper's modal-matrix form (Jiang & Li 2006, eq. 23–30), corrected
//! per docs/physics.md §9 and re-derived here from the kinematics of docs/physics.md §2, with the hub
//! radius r0 kept. With X = r0 + x + u1, the hub-frame acceleration of a plate point is
//!
//! ```text
//! a1 = ü1 + ω̇ u3 + 2ω u̇3 − ω² X,   a2 = ü2,   a3 = ü3 − ω̇ X − 2ω u̇1 − ω² u3,
//! ```
//!
//! and the partial velocities are φ1 a1 (stretch_x), φ2 a2 (stretch_y),
//! φ3k a3 − (Σ_l H1_lk q3_l) a1 − (Σ_l H2_lk q3_l) a2 (transverse, the last two terms only
//! with foreshortening, H1, H2 the kernels of docs/physics.md §7) and u3 a1 − X a3 (free hub ω).
//! Keeping degree ≤ 1 in the deformation gives, with ρ the areal density and all integrals
//! over the plate,
//!
//! ```text
//! M11 q̈1 = ω² (X1 + M11 q1) − ω̇ M13 q3 − 2ω M13 q̇3 − K11 q1 − K12 q2            (24)
//! M22 q̈2 = − K21 q1 − K22 q2
//! M33 q̈3 = ω̇ (X3 + M31 q1) + 2ω M31 q̇1 + ω² (M33 − KD) q3 − KB q3                (25)
//! (J + I0 + 2 X1ᵀ q1) ω̇ − X3ᵀ q̈3 = − 2ω X1ᵀ q̇1                       (free hub, 23)
//! ```
//!
//! with M_lm = ∫ρ φl φmᵀ, X_m = ∫ρ (r0 + x) φm, I0 = ∫ρ (r0 + x)², K from U (the shear
//! term β2 (s_y + r_x)², eq. 18 corrected), KB eq. 29 and the stiffening matrix
//! KD = ∫ρ (r0 + x) H1 = ∫ρ [(a² − x²)/2 + r0 (a − x)] φ3,x φ3,xᵀ (eq. 30, factor 1, r0 added).
//! The y-direction analogue ∫ρ (…) φ3,y φ3,yᵀ does not arise: it would pair H2 with a
//! zeroth-order a2-acceleration, and a spin about a2 has none (a2 = ü2). For a free hub
//! ω̇ is unknown, so the ω̇ terms of (24), (25) move into M: M is constant except its first
//! column, which is affine in q. The zero-order model drops the foreshortening (KD = 0).
//!
//! Differences from the printed paper besides §8: eq. 25's ω̇ M31 q1 stands on the right
//! with a plus sign (it comes from −ω̇ X, X = x + s, like ω̇ X3k), and eq. 24, 25 omit the
//! in-plane coupling K12 (Poisson and shear) of s and r.
//!
//! Every coefficient is one call of [`Integrator1D::integrate`] per direction (the plate
//! integral of a separable integrand is a · b · ∫ξ-part · ∫η-part); the matrices are
//! assembled once, as dense nalgebra matrices of any dimension type ([`DenseRhs`] on the
//! heap, [`FixedRhs`] on the stack), and [`HandDense::rhs`] evaluates u̇ = M⁻¹ f with dense
//! matrix-vector products and a solve: M factored once (prescribed hub) or assembled from
//! its affine form and LU-factored per call (free hub). [`HandDense::premultiplied`] folds
//! a constant M⁻¹ into the other matrices instead, the variant without any solve per call.

use kanegen_codegen::model::{ModelSpec, Motion, Order, Panel};
use kanegen_codegen::modes::{Fn1, Integrator1D, eval};
use nalgebra::allocator::Allocator;
use nalgebra::{
    Cholesky, Const, DMatrix, DVector, DefaultAllocator, Dim, DimMin, Dyn, LU, MatrixView,
    MatrixViewMut, OMatrix, OVector, U1,
};

/// One assumed mode φ(x, y) = fx(ξ) fy(η) (docs/physics.md §3).
#[derive(Clone, Copy, Debug)]
struct Shape {
    transverse: bool,
    i: u32,
    n: u32,
}

impl Shape {
    fn x(self, d: u8) -> Fn1 {
        if self.transverse {
            Fn1::Clamped { m: self.i, d }
        } else {
            Fn1::Sine { i: self.i, d }
        }
    }

    fn y(self, d: u8) -> Fn1 {
        Fn1::FreeFree { n: self.n, d }
    }
}

fn shapes(transverse: bool, counts: [u32; 2]) -> Vec<Shape> {
    if counts[0] == 0 || counts[1] == 0 {
        return Vec::new();
    }
    (1..=counts[0])
        .flat_map(|i| (1..=counts[1]).map(move |n| Shape { transverse, i, n }))
        .collect()
}

/// Plate integrals of separable integrands.
struct Plate {
    quad: Integrator1D,
    a: f64,
    b: f64,
}

impl Plate {
    /// ∫₀ᵃ∫₀ᵇ Π xs(x/a) Π ys(y/b) dy dx.
    fn int(&mut self, xs: &[Fn1], ys: &[Fn1]) -> f64 {
        self.a * self.b * self.quad.integrate(xs) * self.quad.integrate(ys)
    }

    /// ∫∫ (r0 + x)^p Π xs Π ys for p = 0, 1, 2.
    fn int_radius(&mut self, r0: f64, p: u32, xs: &[Fn1], ys: &[Fn1]) -> f64 {
        let with = |extra: &[Fn1]| [extra, xs].concat();
        let a = self.a;
        match p {
            0 => self.int(xs, ys),
            1 => r0 * self.int(xs, ys) + a * self.int(&with(&[Fn1::Coord]), ys),
            _ => {
                r0 * r0 * self.int(xs, ys)
                    + 2.0 * r0 * a * self.int(&with(&[Fn1::Coord]), ys)
                    + a * a * self.int(&with(&[Fn1::Coord, Fn1::Coord]), ys)
            }
        }
    }
}

/// The paper's modal coefficient matrices (eq. 26–30 with r0, K12 and the corrections).
#[derive(Clone, Debug)]
pub struct ModalMatrices {
    /// Number of stretch_x modes N1.
    pub n1: usize,
    /// Number of stretch_y modes N2.
    pub n2: usize,
    /// Number of transverse modes N3.
    pub n3: usize,
    /// M11 = ∫ρ φ1 φ1ᵀ.
    pub m11: DMatrix<f64>,
    /// M22 = ∫ρ φ2 φ2ᵀ.
    pub m22: DMatrix<f64>,
    /// M33 = ∫ρ φ3 φ3ᵀ.
    pub m33: DMatrix<f64>,
    /// M13 = ∫ρ φ1 φ3ᵀ (N1 × N3).
    pub m13: DMatrix<f64>,
    /// X1 = ∫ρ (r0 + x) φ1.
    pub x1: DVector<f64>,
    /// X3 = ∫ρ (r0 + x) φ3.
    pub x3: DVector<f64>,
    /// I0 = ∫ρ (r0 + x)², the undeformed plate's inertia about the spin axis.
    pub i0: f64,
    /// In-plane stiffness of s: ∫ β1 φ1,x φ1,xᵀ + β2 φ1,y φ1,yᵀ (eq. 28).
    pub k11: DMatrix<f64>,
    /// Coupling of s and r: ∫ β1 ν φ1,x φ2,yᵀ + β2 φ1,y φ2,xᵀ (N1 × N2).
    pub k12: DMatrix<f64>,
    /// In-plane stiffness of r: ∫ β1 φ2,y φ2,yᵀ + β2 φ2,x φ2,xᵀ.
    pub k22: DMatrix<f64>,
    /// Bending stiffness (eq. 29).
    pub kb: DMatrix<f64>,
    /// Dynamic stiffening per ω², ∫ρ (r0 + x) H1 with H1_kl = ∫₀ˣ φ3k,x φ3l,x (eq. 30,
    /// computed from the foreshortening kernels as the kinematics give it).
    pub kd: DMatrix<f64>,
}

impl ModalMatrices {
    /// All coefficients of `spec`'s plate and modes, by quadrature (the `[plate]` form, or
    /// the first `[[panel]]`).
    pub fn new(spec: &ModelSpec) -> Self {
        ModalMatrices::of_panel(&spec.panel_list()[0])
    }

    /// All coefficients of one panel, by quadrature, with its tip mass's point terms
    /// (docs/physics.md §10b): m φl φmᵀ in M_lm, m (r0 + x_m) φm in X_m, m (r0 + x_m)² in I0
    /// and m (r0 + x_m) H1 in KD, every function at the mass's point.
    pub fn of_panel(panel: &Panel) -> Self {
        let (s1, s2, s3, mut plate, consts) = setup(panel);
        let Consts {
            rho,
            r0,
            beta1,
            beta2,
            beta3,
            nu,
        } = consts;
        let (a, b) = (plate.a, plate.b);
        let gram = |p: &mut Plate, l: &[Shape], m: &[Shape]| {
            DMatrix::from_fn(l.len(), m.len(), |i, j| {
                let (f, g) = (l[i], m[j]);
                rho * p.int(&[f.x(0), g.x(0)], &[f.y(0), g.y(0)])
            })
        };
        let m11 = gram(&mut plate, &s1, &s1);
        let m22 = gram(&mut plate, &s2, &s2);
        let m33 = gram(&mut plate, &s3, &s3);
        let m13 = gram(&mut plate, &s1, &s3);
        let moment = |p: &mut Plate, l: &[Shape]| {
            DVector::from_iterator(
                l.len(),
                l.iter()
                    .map(|f| rho * p.int_radius(r0, 1, &[f.x(0)], &[f.y(0)])),
            )
        };
        let x1 = moment(&mut plate, &s1);
        let x3 = moment(&mut plate, &s3);
        let i0 = rho * plate.int_radius(r0, 2, &[], &[]);
        // ∫∫ φi,(dx_i,dy_i) φj,(dx_j,dy_j) / (a^(dx_i+dx_j) b^(dy_i+dy_j)).
        let d = |p: &mut Plate, f: Shape, g: Shape, (fx, fy): (u8, u8), (gx, gy): (u8, u8)| {
            let scale = a.powi(i32::from(fx + gx)) * b.powi(i32::from(fy + gy));
            p.int(&[f.x(fx), g.x(gx)], &[f.y(fy), g.y(gy)]) / scale
        };
        let k11 = DMatrix::from_fn(s1.len(), s1.len(), |i, j| {
            let (f, g) = (s1[i], s1[j]);
            beta1 * d(&mut plate, f, g, (1, 0), (1, 0))
                + beta2 * d(&mut plate, f, g, (0, 1), (0, 1))
        });
        let k22 = DMatrix::from_fn(s2.len(), s2.len(), |i, j| {
            let (f, g) = (s2[i], s2[j]);
            beta1 * d(&mut plate, f, g, (0, 1), (0, 1))
                + beta2 * d(&mut plate, f, g, (1, 0), (1, 0))
        });
        let k12 = DMatrix::from_fn(s1.len(), s2.len(), |i, j| {
            let (f, g) = (s1[i], s2[j]);
            beta1 * nu * d(&mut plate, f, g, (1, 0), (0, 1))
                + beta2 * d(&mut plate, f, g, (0, 1), (1, 0))
        });
        let kb = DMatrix::from_fn(s3.len(), s3.len(), |k, l| {
            let (f, g) = (s3[k], s3[l]);
            beta3
                * (d(&mut plate, f, g, (2, 0), (2, 0))
                    + d(&mut plate, f, g, (0, 2), (0, 2))
                    + nu * (d(&mut plate, f, g, (2, 0), (0, 2))
                        + d(&mut plate, f, g, (0, 2), (2, 0)))
                    + 2.0 * (1.0 - nu) * d(&mut plate, f, g, (1, 1), (1, 1)))
        });
        // H1_kl(x, y) = ∫₀ˣ φ3k,x φ3l,x dx' = (1/a) K_ml(ξ) F_k(η) F_l(η), K the clamped kernel.
        let kd = DMatrix::from_fn(s3.len(), s3.len(), |k, l| {
            let (f, g) = (s3[k], s3[l]);
            let kernel = Fn1::ClampedKernel { m: f.i, l: g.i };
            rho / a * plate.int_radius(r0, 1, &[kernel], &[f.y(0), g.y(0)])
        });
        let mut mm = ModalMatrices {
            n1: s1.len(),
            n2: s2.len(),
            n3: s3.len(),
            m11,
            m22,
            m33,
            m13,
            x1,
            x3,
            i0,
            k11,
            k12,
            k22,
            kb,
            kd,
        };
        if let Some(tip) = panel.tip_mass {
            let (m, [xm, ym]) = (tip.mass, tip.position);
            let (xi, eta) = (xm / a, ym / b);
            let at = |f: Shape| eval(f.x(0), xi) * eval(f.y(0), eta);
            let (p1, p2, p3): (Vec<f64>, Vec<f64>, Vec<f64>) = (
                s1.iter().map(|&f| at(f)).collect(),
                s2.iter().map(|&f| at(f)).collect(),
                s3.iter().map(|&f| at(f)).collect(),
            );
            let arm = r0 + xm;
            let outer =
                |l: &[f64], r: &[f64]| DMatrix::from_fn(l.len(), r.len(), |i, j| m * l[i] * r[j]);
            mm.m11 += outer(&p1, &p1);
            mm.m22 += outer(&p2, &p2);
            mm.m33 += outer(&p3, &p3);
            mm.m13 += outer(&p1, &p3);
            for (i, v) in p1.iter().enumerate() {
                mm.x1[i] += m * arm * v;
            }
            for (k, v) in p3.iter().enumerate() {
                mm.x3[k] += m * arm * v;
            }
            mm.i0 += m * arm * arm;
            // H1_kl at the point: (1/a) ∫₀^ξ C_k' C_l' dξ' F_k(η) F_l(η).
            for k in 0..s3.len() {
                for l in 0..s3.len() {
                    let (f, g) = (s3[k], s3[l]);
                    let (lo, hi) = (f.i.min(g.i), f.i.max(g.i));
                    let h1 = eval(Fn1::ClampedKernel { m: lo, l: hi }, xi) / a
                        * eval(f.y(0), eta)
                        * eval(g.y(0), eta);
                    mm.kd[(k, l)] += m * arm * h1;
                }
            }
        }
        mm
    }
}

/// The stiffening matrix in the paper's integrated-by-parts form (eq. 30, with r0):
/// ∫ρ [(a² − x²)/2 + r0 (a − x)] φ3,x φ3,xᵀ. Equal to [`ModalMatrices::kd`].
pub fn stiffening_by_parts(spec: &ModelSpec) -> DMatrix<f64> {
    let (_, _, s3, mut plate, consts) = setup(&spec.panel_list()[0]);
    let (rho, r0, a) = (consts.rho, consts.r0, plate.a);
    DMatrix::from_fn(s3.len(), s3.len(), |k, l| {
        let (f, g) = (s3[k], s3[l]);
        let ys = [f.y(0), g.y(0)];
        let c = [f.x(1), g.x(1)];
        let c_x = [Fn1::Coord, f.x(1), g.x(1)];
        let c_xx = [Fn1::Coord, Fn1::Coord, f.x(1), g.x(1)];
        // φ,x = C'(ξ)/a; x = a ξ.
        let (i0, i1, i2) = (
            plate.int(&c, &ys),
            plate.int(&c_x, &ys),
            plate.int(&c_xx, &ys),
        );
        rho / (a * a) * (0.5 * a * a * (i0 - i2) + r0 * a * (i0 - i1))
    })
}

struct Consts {
    rho: f64,
    r0: f64,
    beta1: f64,
    beta2: f64,
    beta3: f64,
    nu: f64,
}

fn setup(panel: &Panel) -> (Vec<Shape>, Vec<Shape>, Vec<Shape>, Plate, Consts) {
    let s1 = shapes(false, panel.modes.stretch_x);
    let s2 = shapes(false, panel.modes.stretch_y);
    let s3 = shapes(true, panel.modes.transverse);
    let max_index = s1
        .iter()
        .chain(&s2)
        .chain(&s3)
        .map(|s| s.i.max(s.n))
        .max()
        .unwrap_or(1);
    let p = &panel.plate;
    let plate = Plate {
        quad: Integrator1D::new(max_index, 2),
        a: p.length,
        b: p.width,
    };
    let (e, nu, h) = (p.youngs_modulus, p.poisson_ratio, p.thickness);
    let consts = Consts {
        rho: p.areal_density,
        r0: panel.radius,
        beta1: kanegen_core::plate::membrane(e, h, nu),
        beta2: kanegen_core::plate::shear(e, h, nu),
        beta3: kanegen_core::plate::rigidity(e, h, nu),
        nu,
    };
    (s1, s2, s3, plate, consts)
}

/// The prescribed spin-up law (paper eq. 31): (ω, ω̇) at time t.
pub fn spin_law(steady_rate: f64, ramp_time: f64, t: f64) -> (f64, f64) {
    if t <= 0.0 {
        (0.0, 0.0)
    } else if t < ramp_time {
        let k = std::f64::consts::TAU / ramp_time;
        let r = steady_rate / ramp_time;
        (r * (t - (k * t).sin() / k), r * (1.0 - (k * t).cos()))
    } else {
        (steady_rate, 0.0)
    }
}

/// Why a model has no dense formulation here.
#[derive(Clone, Debug, PartialEq)]
pub enum HandDenseError {
    /// The full- and nonlinear-order equations are polynomials of degree 3 in q3, not
    /// modal matrices.
    FullOrder,
    /// The dimension type does not match the model's degrees of freedom.
    Dimension {
        /// The model's n.
        dof: usize,
        /// The dimension asked for.
        given: usize,
    },
    /// M is not positive definite (cannot happen for a valid plate).
    MassNotDefinite,
}

impl std::fmt::Display for HandDenseError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            HandDenseError::FullOrder => {
                f.write_str("a full- or nonlinear-order model has no modal-matrix form")
            }
            HandDenseError::Dimension { dof, given } => {
                write!(
                    f,
                    "model has {dof} degrees of freedom, dimension {given} given"
                )
            }
            HandDenseError::MassNotDefinite => f.write_str("mass matrix is not positive definite"),
        }
    }
}

impl std::error::Error for HandDenseError {}

enum Mass<D: Dim>
where
    DefaultAllocator: Allocator<D, D>,
{
    /// Prescribed hub: M constant, factored once.
    Constant {
        matrix: OMatrix<f64, D, D>,
        cholesky: Cholesky<f64, D>,
    },
    /// Prescribed hub, every matrix and load already multiplied by M⁻¹: no solve per call.
    Premultiplied { matrix: OMatrix<f64, D, D> },
    /// Free hub: M(q) = constant + (column q) e₀ᵀ, the affine form M0 + Σ q_i M_i whose
    /// M_i are nonzero in the first column only.
    Affine {
        constant: OMatrix<f64, D, D>,
        column: OMatrix<f64, D, D>,
    },
}

/// u̇ = M⁻¹ f of a zero- or first-order model, from dense modal matrices:
/// f = ω² (c + C q) + ω̇ (d + D q) + ω G u − K q.
pub struct HandDense<D: Dim>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    dim: D,
    /// (Ω, T) of a prescribed hub; `None` for a free hub (ω = u\[0\]).
    spin_up: Option<(f64, f64)>,
    centrifugal_load: OVector<f64, D>,
    centrifugal: OMatrix<f64, D, D>,
    angular_load: OVector<f64, D>,
    angular: OMatrix<f64, D, D>,
    gyroscopic: OMatrix<f64, D, D>,
    stiffness: OMatrix<f64, D, D>,
    mass: Mass<D>,
}

/// [`HandDense`] with heap-allocated matrices (`DMatrix`).
pub type DenseRhs = HandDense<Dyn>;
/// [`HandDense`] with stack-allocated N × N matrices (`SMatrix`).
pub type FixedRhs<const N: usize> = HandDense<Const<N>>;

impl DenseRhs {
    /// The dense formulation of `spec` with heap matrices.
    ///
    /// # Errors
    /// See [`HandDense::new`].
    pub fn dense(spec: &ModelSpec) -> Result<Self, HandDenseError> {
        HandDense::new(spec, Dyn(dof(spec)))
    }
}

impl<const N: usize> FixedRhs<N>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    /// The dense formulation of `spec` with N × N stack matrices.
    ///
    /// # Errors
    /// See [`HandDense::new`].
    pub fn fixed(spec: &ModelSpec) -> Result<Self, HandDenseError> {
        HandDense::new(spec, Const::<N>)
    }
}

/// Degrees of freedom of `spec` (every panel's modes; a free hub adds θ).
pub fn dof(spec: &ModelSpec) -> usize {
    let free = usize::from(matches!(spec.hub.motion, Motion::Free));
    free + spec.panel_list().iter().map(Panel::dof).sum::<usize>()
}

impl<D> HandDense<D>
where
    D: Dim + DimMin<D, Output = D>,
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    /// Assemble the dense matrices of `spec` once.
    ///
    /// # Errors
    /// [`HandDenseError::FullOrder`] for a full-order model, [`HandDenseError::Dimension`]
    /// if `dim` is not the model's number of degrees of freedom.
    pub fn new(spec: &ModelSpec, dim: D) -> Result<Self, HandDenseError> {
        if spec.order.is_nonlinear_in_state() {
            return Err(HandDenseError::FullOrder);
        }
        let n = dof(spec);
        if dim.value() != n {
            return Err(HandDenseError::Dimension {
                dof: n,
                given: dim.value(),
            });
        }
        let free = matches!(spec.hub.motion, Motion::Free);
        let zero = || DMatrix::<f64>::zeros(n, n);
        let (mut m0, mut column) = (zero(), zero());
        let (mut cent, mut ang, mut gyro, mut stiff) = (zero(), zero(), zero(), zero());
        let (mut cent_load, mut ang_load) = (DVector::zeros(n), DVector::zeros(n));
        if free {
            m0[(0, 0)] = spec.hub.inertia;
        }
        // Each panel's blocks on its own coordinates ([θ], then panel after panel: s, r,
        // q3); the hub row and column collect every panel (docs/physics.md §10b).
        let mut at = usize::from(free);
        for panel in spec.panel_list() {
            let mm = ModalMatrices::of_panel(&panel);
            let o1 = at;
            let o2 = o1 + mm.n1;
            let o3 = o2 + mm.n2;
            at = o3 + mm.n3;
            m0.view_mut((o1, o1), (mm.n1, mm.n1)).copy_from(&mm.m11);
            m0.view_mut((o2, o2), (mm.n2, mm.n2)).copy_from(&mm.m22);
            m0.view_mut((o3, o3), (mm.n3, mm.n3)).copy_from(&mm.m33);
            cent.view_mut((o1, o1), (mm.n1, mm.n1)).copy_from(&mm.m11);
            let spin_stiffness = if spec.order == Order::First {
                &mm.m33 - &mm.kd
            } else {
                mm.m33.clone()
            };
            cent.view_mut((o3, o3), (mm.n3, mm.n3))
                .copy_from(&spin_stiffness);
            cent_load.rows_mut(o1, mm.n1).copy_from(&mm.x1);
            gyro.view_mut((o1, o3), (mm.n1, mm.n3))
                .copy_from(&(-2.0 * &mm.m13));
            gyro.view_mut((o3, o1), (mm.n3, mm.n1))
                .copy_from(&(2.0 * mm.m13.transpose()));
            stiff.view_mut((o1, o1), (mm.n1, mm.n1)).copy_from(&mm.k11);
            stiff.view_mut((o1, o2), (mm.n1, mm.n2)).copy_from(&mm.k12);
            stiff
                .view_mut((o2, o1), (mm.n2, mm.n1))
                .copy_from(&mm.k12.transpose());
            stiff.view_mut((o2, o2), (mm.n2, mm.n2)).copy_from(&mm.k22);
            stiff.view_mut((o3, o3), (mm.n3, mm.n3)).copy_from(&mm.kb);
            if free {
                // Row ω (eq. 23 corrected) and the ω̇ column of rows s and q3.
                m0[(0, 0)] += mm.i0;
                for k in 0..mm.n3 {
                    m0[(0, o3 + k)] = -mm.x3[k];
                    m0[(o3 + k, 0)] = -mm.x3[k];
                }
                for i in 0..mm.n1 {
                    column[(0, o1 + i)] = 2.0 * mm.x1[i];
                    gyro[(0, o1 + i)] = -2.0 * mm.x1[i];
                    for k in 0..mm.n3 {
                        column[(o1 + i, o3 + k)] = mm.m13[(i, k)];
                        column[(o3 + k, o1 + i)] = -mm.m13[(i, k)];
                    }
                }
            } else {
                ang.view_mut((o1, o3), (mm.n1, mm.n3))
                    .copy_from(&(-&mm.m13));
                ang.view_mut((o3, o1), (mm.n3, mm.n1))
                    .copy_from(&mm.m13.transpose());
                ang_load.rows_mut(o3, mm.n3).copy_from(&mm.x3);
            }
        }
        let spin_up = match spec.hub.motion {
            Motion::SpinUp {
                steady_rate,
                ramp_time,
            } => Some((steady_rate, ramp_time)),
            Motion::Free => None,
        };
        let fixed = |m: &DMatrix<f64>| {
            OMatrix::<f64, D, D>::from_column_slice_generic(dim, dim, m.as_slice())
        };
        let vector =
            |v: &DVector<f64>| OVector::<f64, D>::from_column_slice_generic(dim, U1, v.as_slice());
        let mass = if spin_up.is_some() {
            Mass::Constant {
                matrix: fixed(&m0),
                cholesky: Cholesky::new(fixed(&m0)).ok_or(HandDenseError::MassNotDefinite)?,
            }
        } else {
            Mass::Affine {
                constant: fixed(&m0),
                column: fixed(&column),
            }
        };
        Ok(HandDense {
            dim,
            spin_up,
            centrifugal_load: vector(&cent_load),
            centrifugal: fixed(&cent),
            angular_load: vector(&ang_load),
            angular: fixed(&ang),
            gyroscopic: fixed(&gyro),
            stiffness: fixed(&stiff),
            mass,
        })
    }

    /// The same equations with a constant M folded into the other matrices once
    /// (u̇ = M⁻¹c ω² + M⁻¹C q ω² + …), so [`HandDense::rhs`] solves nothing; a free hub's
    /// state-dependent M is left as it is.
    pub fn premultiplied(mut self) -> Self {
        if let Mass::Constant { matrix, cholesky } = self.mass {
            for m in [
                &mut self.centrifugal,
                &mut self.angular,
                &mut self.gyroscopic,
                &mut self.stiffness,
            ] {
                cholesky.solve_mut(m);
            }
            cholesky.solve_mut(&mut self.centrifugal_load);
            cholesky.solve_mut(&mut self.angular_load);
            self.mass = Mass::Premultiplied { matrix };
        }
        self
    }

    /// u̇ = M(t, q)⁻¹ f(t, q, u) into `out`; false if M is singular.
    ///
    /// # Panics
    /// If a slice is not of length n.
    pub fn rhs(&self, t: f64, q: &[f64], u: &[f64], out: &mut [f64]) -> bool {
        let d = self.dim;
        let q = MatrixView::<f64, D, U1>::from_slice_generic(q, d, U1);
        let u = MatrixView::<f64, D, U1>::from_slice_generic(u, d, U1);
        let mut f = MatrixViewMut::<f64, D, U1>::from_slice_generic(out, d, U1);
        let (w, wd) = match self.spin_up {
            Some((steady_rate, ramp_time)) => spin_law(steady_rate, ramp_time, t),
            None => (u[0], 0.0),
        };
        let w2 = w * w;
        f.copy_from(&self.centrifugal_load);
        f.gemv(w2, &self.centrifugal, &q, w2);
        f.gemv(-1.0, &self.stiffness, &q, 1.0);
        f.gemv(w, &self.gyroscopic, &u, 1.0);
        match &self.mass {
            Mass::Constant { cholesky, .. } => {
                f.axpy(wd, &self.angular_load, 1.0);
                f.gemv(wd, &self.angular, &q, 1.0);
                cholesky.solve_mut(&mut f);
                true
            }
            Mass::Premultiplied { .. } => {
                f.axpy(wd, &self.angular_load, 1.0);
                f.gemv(wd, &self.angular, &q, 1.0);
                true
            }
            Mass::Affine { constant, column } => {
                let mut m = constant.clone();
                m.column_mut(0).gemv(1.0, column, &q, 1.0);
                LU::new(m).solve_mut(&mut f)
            }
        }
    }

    /// The mass matrix M(q) (column-major into `out`, n × n).
    ///
    /// # Panics
    /// If a slice has the wrong length.
    pub fn mass(&self, q: &[f64], out: &mut [f64]) {
        let d = self.dim;
        let q = MatrixView::<f64, D, U1>::from_slice_generic(q, d, U1);
        let mut m = MatrixViewMut::<f64, D, D>::from_slice_generic(out, d, d);
        match &self.mass {
            Mass::Constant { matrix, .. } | Mass::Premultiplied { matrix } => m.copy_from(matrix),
            Mass::Affine { constant, column } => {
                m.copy_from(constant);
                m.column_mut(0).gemv(1.0, column, &q, 1.0);
            }
        }
    }
}
