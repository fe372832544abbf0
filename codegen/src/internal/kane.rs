//! Kane's method for a hub with a cantilevered plate (docs/physics.md §2, §4, §5).
//!
//! The derivation is symbolic from the kinematics on:
//! 1. the position R of a plate point is written with *spatial* symbols (x, y, mode
//!    functions, foreshortening kernels) and *temporal* symbols (q, u, u̇, ω, ω̇);
//! 2. V = ω a2 × R + dR/dt by the chain rule; the partial velocities V_r = ∂V/∂u_r by
//!    differentiation; a = dV/dt + ω a2 × V;
//! 3. ρ V_r · a is expanded — truncated by degree in the deformation variables for the
//!    zero and first orders — and every spatial monomial is replaced by its plate
//!    integral (a modal constant, by quadrature);
//! 4. M_rs = −∂F*_r/∂u̇_s, f_r = F*_r|_{u̇=0} + F_r with F_r = −∂U/∂q_r;
//! 5. the Jacobians follow by differentiating the same polynomials.

use std::collections::BTreeMap;

use super::expr::{Graph, Id, Monomial, Poly, Sym, Truncation};
use super::params::{Coef, Coefficient, symbolic_coefficients};
use crate::model::{Damping, ModelSpec, Motion, Order, Panel, Plate};
use kanegen_core::{ModeFamily, TransverseFamily};

use kanegen_core::modes::{self, Basis1, Fn1, Integrator1D};

/// Relative size (to ∫|integrand|) below which a modal integral is zero to rounding.
/// The quadrature is accurate to ~1e-15 of that scale (see `modes`).
pub const ZERO_TOL: f64 = 1e-12;

/// Parity of a function of η about η = ½, used to recognise modal integrals that vanish
/// by symmetry exactly (instead of trusting a quadrature's 1e-17).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Parity {
    Even,
    Odd,
    Mixed,
}

impl Parity {
    fn times(self, o: Parity) -> Parity {
        match (self, o) {
            (Parity::Mixed, _) | (_, Parity::Mixed) => Parity::Mixed,
            (a, b) if a == b => Parity::Even,
            _ => Parity::Odd,
        }
    }
}

/// Parity about ½ of F_n^{(d)}: F_n is even for odd n, odd for even n; each derivative
/// flips it.
fn free_free_parity(n: u32, d: u8) -> Parity {
    let even = (n % 2 == 1) ^ (d % 2 == 1);
    if even { Parity::Even } else { Parity::Odd }
}

fn eta_parity(f: Fn1) -> Parity {
    match f {
        Fn1::One => Parity::Even,
        Fn1::FreeFree { n, d } => free_free_parity(n, d),
        // Y_n = P_{n−1}(2η − 1) has the parity of F_n: (−1)^{n−1} about ½, flipped by
        // each derivative.
        Fn1::PolyY { n, d } => free_free_parity(n, d),
        Fn1::PolyYKernel { n, l } => {
            if free_free_parity(n, 1).times(free_free_parity(l, 1)) == Parity::Odd {
                Parity::Even
            } else {
                Parity::Mixed
            }
        }
        Fn1::FreeFreeKernel { n, l } => {
            // K(η) = ∫₀^η g with g = F_n' F_l'. If g is odd about ½, K is even;
            // otherwise K has no parity.
            if free_free_parity(n, 1).times(free_free_parity(l, 1)) == Parity::Odd {
                Parity::Even
            } else {
                Parity::Mixed
            }
        }
        _ => Parity::Mixed,
    }
}

/// True when the function is identically zero (F_1' , F_1'', F_2''; derivatives of the
/// polynomial family beyond their degree).
fn is_zero_fn(f: Fn1) -> bool {
    matches!(f, Fn1::FreeFree { n: 1, d } if d >= 1)
        || matches!(f, Fn1::FreeFree { n: 2, d: 2 })
        || (matches!(f, Fn1::PolyX { .. } | Fn1::PolyY { .. }) && f.is_identically_zero())
        || (matches!(f, Fn1::Cumulative { .. }) && f.is_identically_zero())
}

/// A separable spatial function: `scale · a^pows[0] · b^pows[1] · Π xi(ξ) · Π eta(η)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Separable {
    /// Constant factor.
    pub scale: f64,
    /// Powers of a and b kept symbolic (run-time `plate.length` / `plate.width`); zero
    /// when the lengths are folded into `scale`.
    pub pows: [i32; 2],
    /// Factors in ξ = x/a.
    pub xi: Vec<Fn1>,
    /// Factors in η = y/b.
    pub eta: Vec<Fn1>,
}

/// What a symbol of the derivation stands for.
#[derive(Clone, Debug, PartialEq)]
pub enum SymbolKind {
    /// A generalized coordinate (index into q).
    Coordinate(usize),
    /// A generalized speed (index into u).
    Speed(usize),
    /// A generalized acceleration (index into u̇).
    Acceleration(usize),
    /// The entry of the vector v in ∂(M v)/∂q (index into v).
    Direction(usize),
    /// Prescribed hub rate ω(t).
    HubRate,
    /// Prescribed hub acceleration ω̇(t).
    HubAcceleration,
    /// A function of the plate coordinates.
    Spatial(Separable),
    /// A run-time parameter coefficient (docs/physics.md §12), constant in time.
    Parameter(Coefficient),
    /// A compound coefficient (index into `EquationsOfMotion::compounds`): a term's
    /// number times its product of run-time coefficients, computed once per parameter
    /// set so that a term costs what it costs folded.
    Compound(usize),
    /// An entry of a run-time matrix product (index into the model's gain array, see
    /// [`GainBlock`]): what a folded model has as a number folded from a generation-time
    /// inverse.
    Gain(usize),
}

/// A product T · P computed once per parameter set, T the model's run-time inverse (M⁻¹,
/// or a free hub's A⁻¹) and P polynomials written on a basis of monomials: G = T P̂ with
/// P̂[j, k] the coefficient of basis monomial k in P_j. The lowered expressions read
/// G[i, k] = gains[first + i + k · rows] where the folded model has T folded into numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct GainBlock {
    /// Rows of T, of P and of the product.
    pub rows: usize,
    /// Basis monomials.
    pub cols: usize,
    /// The terms of P: `(j, k, number, compound)`, P̂[j, k] += number · K_compound (the
    /// number alone for [`kanegen_core::gains::NO_COMPOUND`]).
    pub terms: Vec<(usize, usize, f64, usize)>,
    /// Index of G[0, 0] in the gain array.
    pub first: usize,
}

impl GainBlock {
    /// G = T P̂ (column-major, rows × cols) with the compound values `k` and T (rows × rows,
    /// column-major): the arithmetic of the generated `with_parameters`.
    pub fn product(&self, k: &[f64], t: &[f64]) -> Vec<f64> {
        let mut g = vec![0.0; self.rows * self.cols];
        kanegen_core::gains::gains(self.rows, self.cols, &self.terms, k, t, &mut g);
        g
    }
}

/// One assumed mode: its family, 1-based indices and shape φ(ξ, η) = fx(ξ) · fy(η).
#[derive(Clone, Debug, PartialEq)]
pub struct Mode {
    /// The family.
    pub family: ModeFamily,
    /// x-index.
    pub i: u32,
    /// y-index.
    pub j: u32,
    /// The model's transverse basis (`[modes] transverse_family`); the stretch families
    /// ignore it.
    pub basis: TransverseFamily,
    /// The name of its `[[panel]]` (empty for the `[plate]` form).
    pub panel: String,
}

impl Mode {
    /// The function of ξ of this mode (derivative `d`).
    pub fn xfn(&self, d: u8) -> Fn1 {
        match (self.family, self.basis) {
            (ModeFamily::Transverse, TransverseFamily::Beam) => Fn1::Clamped { m: self.i, d },
            (ModeFamily::Transverse, TransverseFamily::Polynomial) => Fn1::PolyX { m: self.i, d },
            (ModeFamily::StretchX | ModeFamily::StretchY, _) => Fn1::Sine { i: self.i, d },
        }
    }

    /// The function of η of this mode (derivative `d`).
    pub fn yfn(&self, d: u8) -> Fn1 {
        match (self.family, self.basis) {
            (ModeFamily::Transverse, TransverseFamily::Polynomial) => Fn1::PolyY { n: self.j, d },
            _ => Fn1::FreeFree { n: self.j, d },
        }
    }

    /// The foreshortening kernel ∫₀ of the product of the first derivatives of the
    /// x-functions (`which` = 1) or the y-functions (2) of two transverse modes of `basis`.
    fn kernel_fn(basis: TransverseFamily, which: u8, a: u32, b: u32) -> Fn1 {
        let (m, l) = (a.min(b), a.max(b));
        match (basis, which) {
            (TransverseFamily::Beam, 1) => Fn1::ClampedKernel { m, l },
            (TransverseFamily::Beam, _) => Fn1::FreeFreeKernel { n: m, l },
            (TransverseFamily::Polynomial, 1) => Fn1::PolyXKernel { m, l },
            (TransverseFamily::Polynomial, _) => Fn1::PolyYKernel { n: m, l },
        }
    }

    /// The coordinate name, `q_<family>_<i>_<j>` (`q_<panel>_<family>_<i>_<j>` on a
    /// `[[panel]]`).
    pub fn coordinate_name(&self) -> String {
        format!("q_{}{}_{}_{}", self.prefix(), self.family, self.i, self.j)
    }

    /// `<panel>_` on a `[[panel]]`, empty for the `[plate]` form.
    fn prefix(&self) -> String {
        if self.panel.is_empty() {
            String::new()
        } else {
            format!("{}_", self.panel)
        }
    }
}

fn family_modes(
    family: ModeFamily,
    counts: [u32; 2],
    basis: TransverseFamily,
    panel: &str,
) -> Vec<Mode> {
    let mut out = Vec::new();
    if counts[0] == 0 || counts[1] == 0 {
        return out;
    }
    for i in 1..=counts[0] {
        for j in 1..=counts[1] {
            out.push(Mode {
                family,
                i,
                j,
                basis,
                panel: panel.to_owned(),
            });
        }
    }
    out
}

/// The assumed modes of a model, panel after panel, each in docs/physics.md order:
/// stretch_x, stretch_y, transverse.
pub fn modes_of(spec: &ModelSpec) -> Vec<Mode> {
    spec.panel_list().iter().flat_map(panel_modes).collect()
}

/// The assumed modes of one panel.
fn panel_modes(p: &Panel) -> Vec<Mode> {
    let basis = p.modes.transverse_family;
    let mut m = family_modes(ModeFamily::StretchX, p.modes.stretch_x, basis, &p.name);
    m.extend(family_modes(
        ModeFamily::StretchY,
        p.modes.stretch_y,
        basis,
        &p.name,
    ));
    m.extend(family_modes(
        ModeFamily::Transverse,
        p.modes.transverse,
        basis,
        &p.name,
    ));
    m
}

/// Options of the derivation.
#[derive(Clone, Copy, Debug)]
pub struct DeriveOptions {
    /// Recognise modal constants that vanish by symmetry and drop them (on by default;
    /// off, they are kept as the tiny numbers the quadrature gives).
    pub exploit_symmetry: bool,
    /// Derive the outputs (tip, energy, momentum with the exact kinematics); off for
    /// derivations whose outputs are not used (the energy is the costliest expansion).
    pub outputs: bool,
    /// A deliberately planted error, for the mutation tests of `tests/brute_force.rs`
    /// only (they check that the brute-force comparison catches it). `None` (the default)
    /// leaves the derivation untouched; the generator never sets it.
    #[doc(hidden)]
    pub mutation: Option<Mutation>,
    /// Keep every coefficient whose value is not zero a symbol (the plan's
    /// [`crate::plan::Coefficients::Named`], what the generator emits: programs read
    /// compounds computed from the model file's values). Off (the default), only those of
    /// `[parameters] runtime` are symbols and the other values are folded into numbers.
    pub named_coefficients: bool,
}

/// A planted error of the derivation (see [`DeriveOptions::mutation`]): each one is a
/// mistake the brute-force check must catch.
#[doc(hidden)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mutation {
    /// The paper's shear typo: β2 (s_x + r_y)² instead of β2 (s_y + r_x)² in U.
    ShearTypo,
    /// The Coriolis term 2 ω a2 × Ṙ dropped from the acceleration.
    DropCoriolis,
    /// The foreshortening enters R with + ½ Σ H_kl q_k q_l instead of −.
    ForeshorteningSign,
    /// The x-derivatives of the stretch modes taken in ξ, without the chain-rule 1/a.
    StretchDerivative,
    /// A tip mass placed without the foreshortening: its point terms drop every factor
    /// with a kernel H (it then feels no centrifugal stiffening).
    TipMassWithoutForeshortening,
    /// The hub row takes the first panel's inertia forces only.
    HubRowFirstPanelOnly,
    /// The nonlinear order's quartic foreshortening enters u1 as + ⅛ ∫ w_ξ⁴ instead of −.
    QuarticForeshorteningSign,
    /// The nonlinear order's membrane shear N = w_x w_y − A − B left out of U_m.
    DropMembraneShearN,
}

impl Default for DeriveOptions {
    fn default() -> Self {
        DeriveOptions {
            exploit_symmetry: true,
            outputs: true,
            mutation: None,
            named_coefficients: false,
        }
    }
}

/// The derived equations M(t, q) u̇ = f(t, q, u) and the outputs, as nodes of one graph.
pub struct EquationsOfMotion {
    /// The graph holding every expression below.
    pub graph: Graph,
    /// Meaning of each symbol of `graph`.
    pub symbols: Vec<SymbolKind>,
    /// Number of degrees of freedom n (= len q = len u).
    pub dof: usize,
    /// Names of the coordinates (`theta` first for a free hub).
    pub coordinates: Vec<String>,
    /// The assumed modes (deformation coordinates, in order).
    pub modes: Vec<Mode>,
    /// True for a free hub.
    pub free_hub: bool,
    /// Symbols of q, u, u̇ and v (index = coordinate).
    pub q: Vec<Sym>,
    /// Generalized speeds.
    pub u: Vec<Sym>,
    /// Generalized accelerations.
    pub ud: Vec<Sym>,
    /// Direction vector of ∂(M v)/∂q.
    pub v: Vec<Sym>,
    /// Hub rate ω (a speed for a free hub, a known function of t otherwise).
    pub omega: Sym,
    /// Hub acceleration ω̇.
    pub omega_dot: Sym,
    /// F*_r + F_r as polynomials in the temporal symbols (the residual of Kane's equations).
    pub kane_residual: Vec<Poly>,
    /// M as polynomials (n × n, column-major).
    pub mass_polys: Vec<Poly>,
    /// f as polynomials.
    pub forcing_polys: Vec<Poly>,
    /// M (n × n, column-major).
    pub mass: Vec<Id>,
    /// f (n).
    pub forcing: Vec<Id>,
    /// ∂f/∂q (n × n, column-major).
    pub forcing_dq: Vec<Id>,
    /// ∂f/∂u (n × n, column-major).
    pub forcing_du: Vec<Id>,
    /// ∂(M v)/∂q (n × n, column-major).
    pub mass_v_dq: Vec<Id>,
    /// u̇ = M⁻¹ f without a run-time factorization: with the constant M inverted at
    /// generation time, or (see `bordered`) a free hub's bordered solve with the constant
    /// deformation block inverted at generation time; `None` otherwise.
    pub acceleration: Option<Vec<Id>>,
    /// The same as polynomials (constant M only: the bordered solve is rational in q).
    pub acceleration_polys: Option<Vec<Poly>>,
    /// A free hub whose M = [[m00, bᵀ], [c, A]] has a constant, invertible deformation
    /// block A (zero and first order): `acceleration` is the bordered solve
    /// y = A⁻¹ f_d, z = A⁻¹ c, ω̇ = (f_0 − bᵀ y)/(m00 − bᵀ z), q̈ = y − z ω̇, with A⁻¹
    /// folded into the polynomials of y and z.
    pub bordered: bool,
    /// Tip deflection u3(a, b/2).
    pub tip: Id,
    /// T + U with the exact kinematics.
    pub energy: Id,
    /// Angular momentum about a2 with the exact kinematics.
    pub momentum: Id,
    /// Strain energy U(q) (docs/physics.md §4), a quadratic form in the deformation coordinates.
    pub strain_energy: Poly,
    /// M does not depend on q or t.
    pub mass_constant: bool,
    /// M is symmetric (to 1e-12 relative per entry).
    pub mass_symmetric: bool,
    /// f is affine in (q, u) and M is constant.
    pub linear: bool,
    /// Prescribed hub (with outputs): the hub torque that holds the motion,
    /// τ_req = −F*_ω = J ω̇ + ∫∫ ρ (∂V/∂ω) · a dA with the exact kinematics, in q, u, u̇,
    /// ω, ω̇ (docs/physics.md §10). `None` for a free hub or without outputs.
    pub required_torque: Option<Id>,
    /// The damping matrix C = α M0 + β K of `[damping]` (deformation block, nd × nd,
    /// column-major), whose −C q̇ is in f, at the file's values; `None` when undamped.
    pub damping: Option<Vec<f64>>,
    /// The run-time parameter coefficients and their symbols (created first, so that
    /// every derivation of the same spec gives them the same symbols); empty when every
    /// key is folded.
    pub coefficients: Vec<(Coefficient, Sym)>,
    /// With run-time parameters, the inverse that folded models take at generation time
    /// must be taken when the parameters are known: of the constant M, or of a free hub's
    /// constant deformation block. `None`: no such inverse (or folded in already).
    pub runtime_inverse: Option<RuntimeInverse>,
    /// The compound coefficients the lowered expressions read: one per distinct coefficient
    /// of a term, a polynomial in the coefficient symbols ([`compound_value`]).
    pub compounds: Vec<Compound>,
    /// Where each compound is first used (`M[q_a, q_b]`, `f[q_a]: omega^2 q_b`, …): the
    /// comment of its line in the generated table.
    pub compound_uses: Vec<String>,
    /// The run-time matrix products the acceleration reads (with run-time parameters and
    /// a run-time inverse): one block for M⁻¹ f, or two for a free hub's bordered solve
    /// (A⁻¹ f_d, then A⁻¹ c).
    pub gains: Vec<GainBlock>,
    /// Each `[[panel]]`'s name and tip deflection as `(coordinate index, weight)` terms;
    /// empty for the `[plate]` form (whose one tip is `tip`).
    pub panel_tips: Vec<(String, Vec<(usize, f64)>)>,
}

/// Which constant matrix a model with run-time parameters inverts once per parameter set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RuntimeInverseKind {
    /// M (constant in the state): u̇ = M⁻¹ f.
    Mass,
    /// The deformation block A of a free hub's M: the bordered solve.
    DeformationBlock,
}

/// The inverse a model with run-time parameters takes once per parameter set.
#[derive(Clone, Debug, PartialEq)]
pub struct RuntimeInverse {
    /// Of which matrix.
    pub kind: RuntimeInverseKind,
    /// Its value at the file's parameter values (column-major), for the default instance.
    pub default: Vec<f64>,
    /// The inverted matrix (column-major) as polynomials in the compound coefficients
    /// (constant terms only): what the generated code evaluates and inverts per value set.
    pub block: Vec<Poly>,
}

/// A plate integral: its value and the powers of a and b kept symbolic.
type Integral = (f64, [i32; 2]);

/// One panel of the derivation: its data, its modes' place among all modes, the nodes of
/// its coordinates q_k (not their rates) and of its plate coordinates x, y, and its plate
/// integrals by spatial monomial (the empty monomial is ∫∫ 1 dA of this panel).
struct PanelContext {
    panel: Panel,
    modes: Vec<Mode>,
    first: usize,
    q: Vec<Id>,
    x: Id,
    y: Id,
    integrals: BTreeMap<Monomial, Integral>,
}

/// Builder state shared by the derivation steps.
struct Deriver<'a> {
    spec: &'a ModelSpec,
    opts: DeriveOptions,
    g: Graph,
    kinds: Vec<SymbolKind>,
    quad: Integrator1D,
    /// Every panel ([`PanelContext`]).
    panels: Vec<PanelContext>,
    /// The panel the kinematics and the strain energy are being derived for
    /// ([`Deriver::enter`]; index into `panels`).
    current: usize,
    omega: Id,
    omega_dot: Id,
    /// Rates for the chain rule: q → u, u → u̇, ω → ω̇.
    rates: Vec<(Sym, Id)>,
    spatial_memo: BTreeMap<String, Id>,
    /// Symbol and node of each symbolic coefficient (run-time or named).
    coef: BTreeMap<Coefficient, (Sym, Id)>,
}

impl<'a> Deriver<'a> {
    fn sym(&mut self, name: &str, kind: SymbolKind) -> (Sym, Id) {
        let s = self.g.new_symbol(name);
        self.kinds.push(kind);
        (s, self.g.symbol_node(s))
    }

    /// The node of a separable spatial function; identically zero functions give 0.
    fn spatial(&mut self, name: String, sep: Separable) -> Id {
        if sep.scale == 0.0 || sep.xi.iter().chain(&sep.eta).any(|&f| is_zero_fn(f)) {
            return self.g.constant(0.0);
        }
        if let Some(&id) = self.spatial_memo.get(&name) {
            return id;
        }
        let (_, id) = self.sym(&name, SymbolKind::Spatial(sep));
        self.spatial_memo.insert(name, id);
        id
    }

    fn mode_fn(&mut self, k: usize, dx: u8, dy: u8) -> Id {
        let m = self.cur().modes[k].clone();
        let (sa, pa) = self.length_power(0, -i32::from(dx));
        let (sb, pb) = self.length_power(1, -i32::from(dy));
        let mut scale = sa * sb;
        let mut pows = [pa, pb];
        let mut name = format!(
            "phi_{}{}_{}_{}_d{}{}",
            m.prefix(),
            m.family,
            m.i,
            m.j,
            dx,
            dy
        );
        if self.opts.mutation == Some(Mutation::StretchDerivative)
            && m.family != ModeFamily::Transverse
            && dx > 0
        {
            let (f, p) = self.length_power(0, i32::from(dx));
            scale *= f;
            pows[0] += p;
            name.push_str("_mutated");
        }
        self.spatial(
            name,
            Separable {
                scale,
                pows,
                xi: vec![m.xfn(dx)],
                eta: vec![m.yfn(dy)],
            },
        )
    }

    /// H1_kl = ∫₀ˣ ∂φ_k/∂x ∂φ_l/∂x dx and H2_kl = ∫₀ʸ ∂φ_k/∂y ∂φ_l/∂y dy (transverse modes).
    fn kernel(&mut self, which: u8, k: usize, l: usize) -> Id {
        let (mk, ml) = (self.cur().modes[k].clone(), self.cur().modes[l].clone());
        let (a, b) = (self.plate().length, self.plate().width);
        let [sa, sb] = self.symbolic_ab();
        let sep = if which == 1 {
            Separable {
                scale: if sa { 1.0 } else { 1.0 / a },
                pows: [-i32::from(sa), 0],
                xi: vec![Mode::kernel_fn(mk.basis, 1, mk.i, ml.i)],
                eta: vec![mk.yfn(0), ml.yfn(0)],
            }
        } else {
            if mk.j == 1 || ml.j == 1 {
                return self.g.constant(0.0);
            }
            Separable {
                scale: if sb { 1.0 } else { 1.0 / b },
                pows: [0, -i32::from(sb)],
                xi: vec![mk.xfn(0), ml.xfn(0)],
                eta: vec![Mode::kernel_fn(mk.basis, 2, mk.j, ml.j)],
            }
        };
        // Kernels are symmetric in (k, l): name them by the sorted pair of (i, j) keys.
        let p = mk.prefix();
        let key = if (mk.i, mk.j) <= (ml.i, ml.j) {
            format!("{p}h{}_{}_{}_{}_{}", which, mk.i, mk.j, ml.i, ml.j)
        } else {
            format!("{p}h{}_{}_{}_{}_{}", which, ml.i, ml.j, mk.i, mk.j)
        };
        self.spatial(key, sep)
    }

    /// Sum of c_k · φ_k · q_k over the modes of one family.
    fn field(&mut self, family: ModeFamily, dx: u8, dy: u8, coord: &[Id]) -> Id {
        let mut terms = Vec::new();
        for (k, &c) in coord.iter().enumerate() {
            if self.cur().modes[k].family == family {
                let f = self.mode_fn(k, dx, dy);
                terms.push(self.g.mul([f, c]));
            }
        }
        self.g.add(terms)
    }

    /// Hub-frame position of a plate point: (r0 + x + u1, y + u2, u3); `quartic` adds
    /// the nonlinear order's foreshortening of u1 (docs/physics.md §10c).
    fn position(&mut self, foreshortening: bool, quartic: bool) -> [Id; 3] {
        let r0 = self.coef_node(Coef::R0, self.panel().radius);
        let q = self.cur().q.clone();
        let s = self.field(ModeFamily::StretchX, 0, 0, &q);
        let r = self.field(ModeFamily::StretchY, 0, 0, &q);
        let w = self.field(ModeFamily::Transverse, 0, 0, &q);
        let mut r1 = vec![r0, self.cur().x, s];
        let mut r2 = vec![self.cur().y, r];
        if foreshortening {
            let tr: Vec<usize> = (0..self.cur().modes.len())
                .filter(|&k| self.cur().modes[k].family == ModeFamily::Transverse)
                .collect();
            for (ia, &k) in tr.iter().enumerate() {
                for &l in &tr[ia..] {
                    // −½ Σ_k Σ_l H_kl q_k q_l = −Σ_{k≤l} c_kl H_kl q_k q_l, c = ½ on the diagonal.
                    let mut c = if k == l { -0.5 } else { -1.0 };
                    if self.opts.mutation == Some(Mutation::ForeshorteningSign) {
                        c = -c;
                    }
                    for (which, acc) in [(1u8, &mut r1), (2u8, &mut r2)] {
                        let h = self.kernel(which, k, l);
                        let cc = self.g.constant(c);
                        acc.push(self.g.mul([cc, h, q[k], q[l]]));
                    }
                }
            }
            if quartic {
                self.quartic_foreshortening(&mut r1);
            }
        }
        [self.g.add(r1), self.g.add(r2), w]
    }

    /// The transverse modes of the current panel (indices into its modes).
    fn transverse_modes(&self) -> Vec<usize> {
        (0..self.cur().modes.len())
            .filter(|&k| self.cur().modes[k].family == ModeFamily::Transverse)
            .collect()
    }

    /// The families of the ξ- and η-functions of the current panel's transverse modes.
    fn transverse_bases(&self) -> (Basis1, Basis1) {
        match self.panel().modes.transverse_family {
            TransverseFamily::Beam => (Basis1::Clamped, Basis1::FreeFree),
            TransverseFamily::Polynomial => (Basis1::PolyX, Basis1::PolyY),
        }
    }

    /// −∫₀ˣ [⅛ w_ξ⁴ + ½ B²] dξ of the nonlinear order (docs/physics.md §10c), pushed onto
    /// the terms of u1. The y-fibres' quartic terms are not built: they reach T only at
    /// degree ≥ 5 (u2 meets no centrifugal lever), beyond what the order keeps.
    fn quartic_foreshortening(&mut self, r1: &mut Vec<Id>) {
        let tr = self.transverse_modes();
        let q = self.cur().q.clone();
        let (bx, _) = self.transverse_bases();
        let p = self.cur().modes[tr.first().copied().unwrap_or(0)].prefix();
        let mut sign = -1.0;
        if self.opts.mutation == Some(Mutation::QuarticForeshorteningSign) {
            sign = 1.0;
        }
        // ⅛ Σ_klmn q_k q_l q_m q_n ∫₀ˣ w_ξ⁴: over multisets k ≤ l ≤ m ≤ n, each with its
        // multinomial count 4! / Π (repeats)!.
        let (sa, pa) = self.length_power(0, -3);
        let n = tr.len();
        for a in 0..n {
            for b in a..n {
                for c in b..n {
                    for e in c..n {
                        let ks = [tr[a], tr[b], tr[c], tr[e]];
                        let count = multinomial4([a, b, c, e]);
                        let modes: Vec<Mode> =
                            ks.iter().map(|&k| self.cur().modes[k].clone()).collect();
                        let factors: Vec<(u32, u8)> = modes.iter().map(|m| (m.i, 1)).collect();
                        let sep = Separable {
                            scale: sa,
                            pows: [pa, 0],
                            xi: vec![Fn1::cumulative(bx, &factors)],
                            eta: modes.iter().map(|m| m.yfn(0)).collect(),
                        };
                        let name = format!(
                            "{p}g1_{}",
                            modes
                                .iter()
                                .map(|m| format!("{}_{}", m.i, m.j))
                                .collect::<Vec<_>>()
                                .join("_")
                        );
                        let gk = self.spatial(name, sep);
                        let cc = self.g.constant(sign * 0.125 * count);
                        r1.push(self.g.mul([cc, gk, q[ks[0]], q[ks[1]], q[ks[2]], q[ks[3]]]));
                    }
                }
            }
        }
        // ½ ∫₀ˣ B² dξ, B = Σ_kl q_k q_l C_k C_l' K2_kl / (a b) (K2 the η-kernel): over
        // ordered (k, l, m, n), the pairs (k, l) and (m, n) interchangeable.
        let (sa, pa) = self.length_power(0, -1);
        let (sb, pb) = self.length_power(1, -2);
        let width: Vec<usize> = tr
            .iter()
            .copied()
            .filter(|&k| self.cur().modes[k].j > 1)
            .collect();
        for &k in &width {
            for &l in &width {
                for &m in &width {
                    for &nn in &width {
                        if (m, nn) < (k, l) {
                            continue;
                        }
                        let twice = if (m, nn) == (k, l) { 1.0 } else { 2.0 };
                        let md: Vec<Mode> = [k, l, m, nn]
                            .iter()
                            .map(|&i| self.cur().modes[i].clone())
                            .collect();
                        let factors = [(md[0].i, 0), (md[1].i, 1), (md[2].i, 0), (md[3].i, 1)];
                        let mut eta = vec![
                            Mode::kernel_fn(md[0].basis, 2, md[0].j, md[1].j),
                            Mode::kernel_fn(md[2].basis, 2, md[2].j, md[3].j),
                        ];
                        eta.sort();
                        let sep = Separable {
                            scale: sa * sb,
                            pows: [pa, pb],
                            xi: vec![Fn1::cumulative(bx, &factors)],
                            eta,
                        };
                        let name = format!(
                            "{p}b1_{}",
                            md.iter()
                                .map(|m| format!("{}_{}", m.i, m.j))
                                .collect::<Vec<_>>()
                                .join("_")
                        );
                        let bk = self.spatial(name, sep);
                        let cc = self.g.constant(-0.5 * twice);
                        r1.push(self.g.mul([cc, bk, q[k], q[l], q[m], q[nn]]));
                    }
                }
            }
        }
    }

    /// V = ω a2 × R + dR/dt in hub components (a2 × a1 = −a3, a2 × a3 = a1).
    fn velocity(&mut self, r: [Id; 3]) -> [Id; 3] {
        let rates = self.rates.clone();
        let rd: Vec<Id> = r
            .iter()
            .map(|&c| self.g.time_derivative(c, &rates))
            .collect();
        let w = self.omega;
        let wr3 = self.g.mul([w, r[2]]);
        let wr1 = self.g.mul([w, r[0]]);
        let v1 = self.g.add([rd[0], wr3]);
        let v3 = self.g.sub(rd[2], wr1);
        [v1, rd[1], v3]
    }

    /// a = dV/dt + ω a2 × V.
    fn acceleration(&mut self, v: [Id; 3]) -> [Id; 3] {
        let rates = self.rates.clone();
        let vd: Vec<Id> = v
            .iter()
            .map(|&c| self.g.time_derivative(c, &rates))
            .collect();
        let w = self.omega;
        let wv3 = self.g.mul([w, v[2]]);
        let wv1 = self.g.mul([w, v[0]]);
        let a1 = self.g.add([vd[0], wv3]);
        let a3 = self.g.sub(vd[2], wv1);
        [a1, vd[1], a3]
    }

    fn dot(&mut self, a: [Id; 3], b: [Id; 3]) -> Id {
        let t: Vec<Id> = (0..3).map(|i| self.g.mul([a[i], b[i]])).collect();
        self.g.add(t)
    }

    /// ∫∫ (monomial in spatial symbols) dA, memoised; exact zeros by parity.
    fn integrate_spatial(&mut self, m: &[(Sym, u32)]) -> (f64, [i32; 2]) {
        if let Some(&v) = self.cur().integrals.get(m) {
            return v;
        }
        let (sa, pa) = self.length_power(0, 1);
        let (sb, pb) = self.length_power(1, 1);
        let mut scale = sa * sb;
        let mut pows = [pa, pb];
        let mut xi = Vec::new();
        let mut eta = Vec::new();
        for &(s, e) in m {
            let SymbolKind::Spatial(sep) = &self.kinds[s as usize] else {
                unreachable!("integrate_spatial called with a temporal symbol")
            };
            for _ in 0..e {
                scale *= sep.scale;
                pows[0] += sep.pows[0];
                pows[1] += sep.pows[1];
                xi.extend_from_slice(&sep.xi);
                eta.extend_from_slice(&sep.eta);
            }
        }
        let parity = eta
            .iter()
            .fold(Parity::Even, |p, &f| p.times(eta_parity(f)));
        let v = if self.opts.exploit_symmetry && parity == Parity::Odd {
            0.0
        } else {
            xi.sort();
            eta.sort();
            let (ix, mx) = self.quad.integrate_with_magnitude(&xi);
            let (iy, my) = self.quad.integrate_with_magnitude(&eta);
            // An integral that cancels to within ZERO_TOL of its integrand's magnitude
            // is zero to rounding (orthogonality, symmetry): never emit that noise.
            let zero = ix.abs() <= ZERO_TOL * mx || iy.abs() <= ZERO_TOL * my;
            if self.opts.exploit_symmetry && zero {
                0.0
            } else {
                scale * ix * iy
            }
        };
        let v = (v, if v == 0.0 { [0, 0] } else { pows });
        self.panels[self.current].integrals.insert(m.to_vec(), v);
        v
    }

    /// Replace every spatial monomial by its plate integral, times `factor`.
    fn integrate_poly(&mut self, p: &Poly, factor: f64) -> Poly {
        self.integrate_poly_times(p, (factor, Vec::new()))
    }

    /// [`Self::integrate_poly`] times `factor.0 · factor.1` (a monomial of run-time
    /// coefficients, empty when they are folded).
    fn integrate_poly_times(&mut self, p: &Poly, factor: (f64, Monomial)) -> Poly {
        let mut out = Poly::zero();
        for (m, &c) in &p.terms {
            let (spatial, temporal): (Monomial, Monomial) = m
                .iter()
                .partition(|&&(s, _)| matches!(self.kinds[s as usize], SymbolKind::Spatial(_)));
            let (v, pows) = self.integrate_spatial(&spatial);
            let mut extra = factor.1.clone();
            if pows != [0, 0] {
                extra = super::expr::monomial_mul(&extra, &self.length_monomial(pows));
            }
            let mono = if extra.is_empty() {
                temporal
            } else {
                super::expr::monomial_mul(&temporal, &extra)
            };
            out.add_term(mono, c * v * factor.0);
        }
        out
    }

    /// ∫∫ ρ p dA over the current panel plus its tip mass's m · p at the mass's point
    /// (docs/physics.md §10b), times `scale`: `rho` is ρ as `(number, run-time monomial)`.
    fn body_integral(&mut self, p: &Poly, rho: (f64, Monomial), scale: f64) -> Poly {
        let mut out = self.integrate_poly_times(p, (scale * rho.0, rho.1));
        if let Some(tip) = self.panel().tip_mass {
            let [a, b] = [self.plate().length, self.plate().width];
            let at = (tip.position[0] / a, tip.position[1] / b);
            for (m, &c) in &p.terms {
                let (spatial, temporal): (Monomial, Monomial) = m
                    .iter()
                    .partition(|&&(s, _)| matches!(self.kinds[s as usize], SymbolKind::Spatial(_)));
                let (v, pows) = if self.opts.mutation
                    == Some(Mutation::TipMassWithoutForeshortening)
                    && spatial.iter().any(|&(s, _)| self.is_kernel(s))
                {
                    (0.0, [0, 0])
                } else {
                    self.point_value(&spatial, at)
                };
                if v != 0.0 {
                    // Named lengths: the powers of a and b the spatial factors keep.
                    let mono = if pows == [0, 0] {
                        temporal
                    } else {
                        super::expr::monomial_mul(&temporal, &self.length_monomial(pows))
                    };
                    out.add_term(mono, c * v * scale * tip.mass);
                }
            }
        }
        out
    }

    /// Whether spatial symbol `s` is a foreshortening kernel (for a planted error only).
    fn is_kernel(&self, s: Sym) -> bool {
        let SymbolKind::Spatial(sep) = &self.kinds[s as usize] else {
            return false;
        };
        sep.xi.iter().chain(&sep.eta).any(|f| {
            matches!(
                f,
                Fn1::ClampedKernel { .. }
                    | Fn1::FreeFreeKernel { .. }
                    | Fn1::PolyXKernel { .. }
                    | Fn1::PolyYKernel { .. }
                    | Fn1::Cumulative { .. }
            )
        })
    }

    /// The value of a monomial of spatial symbols at (ξ, η) = `at`, and the powers of a
    /// and b its factors keep symbolic (named lengths; `[0, 0]` when folded); exactly zero
    /// where a factor vanishes to rounding (an even free-free function on the centre
    /// line).
    fn point_value(&self, m: &[(Sym, u32)], at: (f64, f64)) -> (f64, [i32; 2]) {
        let mut v = 1.0;
        let mut pows = [0, 0];
        for &(s, e) in m {
            let SymbolKind::Spatial(sep) = &self.kinds[s as usize] else {
                unreachable!("point_value called with a temporal symbol")
            };
            for (p, sp) in pows.iter_mut().zip(sep.pows) {
                *p += sp * e as i32;
            }
            let mut f = sep.scale;
            for (fns, t) in [(&sep.xi, at.0), (&sep.eta, at.1)] {
                for &x in fns {
                    let fx = modes::eval(x, t);
                    f *= if fx.abs() <= ZERO_TOL { 0.0 } else { fx };
                }
            }
            for _ in 0..e {
                v *= f;
            }
        }
        (v, pows)
    }

    /// Σ_kl q_k q_l of a product of two transverse modes with one foreshortening kernel:
    /// `dir` 1, K1_kl(ξ) F_k^(dk) F_l^(dl)(η) / (a b^(dk+dl)) (the shape of A and A_y);
    /// `dir` 2, C_k^(dk) C_l^(dl)(ξ) K2_kl(η) / (b a^(dk+dl)) (B and B_x). Kernels of a
    /// constant width function (F_1' = 0) vanish and are left out.
    fn kernel_pairs(&mut self, dir: u8, dk: u8, dl: u8) -> Id {
        let tr = self.transverse_modes();
        let q = self.cur().q.clone();
        let mut terms = Vec::new();
        for &k in &tr {
            for &l in &tr {
                let (mk, ml) = (self.cur().modes[k].clone(), self.cur().modes[l].clone());
                let sep = if dir == 1 {
                    let (sa, pa) = self.length_power(0, -1);
                    let (sb, pb) = self.length_power(1, -i32::from(dk + dl));
                    Separable {
                        scale: sa * sb,
                        pows: [pa, pb],
                        xi: vec![Mode::kernel_fn(mk.basis, 1, mk.i, ml.i)],
                        eta: vec![mk.yfn(dk), ml.yfn(dl)],
                    }
                } else {
                    if mk.j == 1 || ml.j == 1 {
                        continue;
                    }
                    let (sa, pa) = self.length_power(0, -i32::from(dk + dl));
                    let (sb, pb) = self.length_power(1, -1);
                    Separable {
                        scale: sa * sb,
                        pows: [pa, pb],
                        xi: vec![mk.xfn(dk), ml.xfn(dl)],
                        eta: vec![Mode::kernel_fn(mk.basis, 2, mk.j, ml.j)],
                    }
                };
                let name = format!(
                    "{}kp{dir}_{}_{}_d{dk}_{}_{}_d{dl}",
                    mk.prefix(),
                    mk.i,
                    mk.j,
                    ml.i,
                    ml.j
                );
                let f = self.spatial(name, sep);
                terms.push(self.g.mul([f, q[k], q[l]]));
            }
        }
        self.g.add(terms)
    }

    /// The strain fields s_x, s_y, r_x, r_y, w_xx, w_yy, w_xy of the strain energy.
    fn strain_fields(&mut self) -> [Id; 7] {
        let q = self.cur().q.clone();
        [
            self.field(ModeFamily::StretchX, 1, 0, &q),
            self.field(ModeFamily::StretchX, 0, 1, &q),
            self.field(ModeFamily::StretchY, 1, 0, &q),
            self.field(ModeFamily::StretchY, 0, 1, &q),
            self.field(ModeFamily::Transverse, 2, 0, &q),
            self.field(ModeFamily::Transverse, 0, 2, &q),
            self.field(ModeFamily::Transverse, 1, 1, &q),
        ]
    }

    /// Strain energy U(q) as a polynomial (docs/physics.md §4).
    fn strain_energy(&mut self) -> Poly {
        let p = self.plate();
        let (e, nu, h) = (p.youngs_modulus, p.poisson_ratio, p.thickness);
        let beta1 = kanegen_core::plate::membrane(e, h, nu);
        let beta2 = kanegen_core::plate::shear(e, h, nu);
        let beta3 = kanegen_core::plate::rigidity(e, h, nu);
        if self.spec.order == Order::Nonlinear {
            return self.strain_energy_nonlinear();
        }
        if self.coef.contains_key(&self.key(Coef::Beta1)) {
            return self.strain_energy_symbolic();
        }
        let [sx, sy, rx, ry, wxx, wyy, wxy] = self.strain_fields();
        let g = &mut self.g;
        let sx2 = g.pow(sx, 2);
        let ry2 = g.pow(ry, 2);
        let sxry = g.mul([sx, ry]);
        let sxry = g.scale(2.0 * nu, sxry);
        let m1 = g.add([sx2, ry2, sxry]);
        let m1 = g.scale(beta1, m1);
        let shear = if self.opts.mutation == Some(Mutation::ShearTypo) {
            g.add([sx, ry])
        } else {
            g.add([sy, rx])
        };
        let shear = g.pow(shear, 2);
        let m2 = g.scale(beta2, shear);
        let wxx2 = g.pow(wxx, 2);
        let wyy2 = g.pow(wyy, 2);
        let cross = g.mul([wxx, wyy]);
        let cross = g.scale(2.0 * nu, cross);
        let twist = g.pow(wxy, 2);
        let twist = g.scale(2.0 * (1.0 - nu), twist);
        let b = g.add([wxx2, wyy2, cross, twist]);
        let b = g.scale(beta3, b);
        let dens = g.add([m1, m2, b]);
        let poly = g
            .expand(dens, &Truncation::none())
            .expect("strain energy density is a polynomial");
        self.integrate_poly(&poly, 0.5)
    }

    /// The nodes of β1, 2νβ1, β2, β3, 2νβ3 and 2(1−ν)β3 of the current panel: symbols when
    /// run-time or named, its numbers otherwise. (A coefficient that is zero in a named
    /// derivation — 2νβ1 and 2νβ3 with ν = 0 — is a zero constant: its terms vanish.)
    fn stiffness_nodes(&mut self) -> [Id; 6] {
        [
            Coef::Beta1,
            Coef::Beta1Nu,
            Coef::Beta2,
            Coef::Beta3,
            Coef::Beta3Nu,
            Coef::Beta3Twist,
        ]
        .map(|k| {
            let value = self.key(k).value(self.spec);
            self.coef_node(k, value)
        })
    }

    /// The strain energy with the stiffness coefficients as run-time symbols:
    /// β1 (s_x² + r_y²) + 2νβ1 s_x r_y + β2 (s_y + r_x)² + β3 (w_xx² + w_yy²)
    /// + 2νβ3 w_xx w_yy + 2(1−ν)β3 w_xy², the density of [`Self::strain_energy`] regrouped.
    fn strain_energy_symbolic(&mut self) -> Poly {
        let [b1, b1nu, b2, b3, b3nu, b3tw] = self.stiffness_nodes();
        let [sx, sy, rx, ry, wxx, wyy, wxy] = self.strain_fields();
        let mutated = self.opts.mutation == Some(Mutation::ShearTypo);
        let g = &mut self.g;
        let sx2 = g.pow(sx, 2);
        let ry2 = g.pow(ry, 2);
        let sq = g.add([sx2, ry2]);
        let t1 = g.mul([b1, sq]);
        let t2 = g.mul([b1nu, sx, ry]);
        let shear = if mutated {
            g.add([sx, ry])
        } else {
            g.add([sy, rx])
        };
        let shear = g.pow(shear, 2);
        let t3 = g.mul([b2, shear]);
        let wxx2 = g.pow(wxx, 2);
        let wyy2 = g.pow(wyy, 2);
        let wsq = g.add([wxx2, wyy2]);
        let t4 = g.mul([b3, wsq]);
        let t5 = g.mul([b3nu, wxx, wyy]);
        let twist = g.pow(wxy, 2);
        let t6 = g.mul([b3tw, twist]);
        let dens = g.add([t1, t2, t3, t4, t5, t6]);
        let poly = g
            .expand(dens, &Truncation::none())
            .expect("strain energy density is a polynomial");
        self.integrate_poly(&poly, 0.5)
    }
}

impl Deriver<'_> {
    /// The strain energy of the nonlinear order (docs/physics.md §10c): the membrane
    /// shear with N = w_x w_y − A − B, the curvatures κ_αβ to degree 3 in w, U kept to
    /// degree 4. The stiffness coefficients are nodes (symbols when run-time or named,
    /// the model's numbers otherwise).
    fn strain_energy_nonlinear(&mut self) -> Poly {
        let [b1, b1nu, b2, b3, b3nu, b3tw] = self.stiffness_nodes();
        let [sx, sy, rx, ry, wxx, wyy, wxy] = self.strain_fields();
        let q = self.cur().q.clone();
        let wx = self.field(ModeFamily::Transverse, 1, 0, &q);
        let wy = self.field(ModeFamily::Transverse, 0, 1, &q);
        let a = self.kernel_pairs(1, 0, 1);
        let b = self.kernel_pairs(2, 0, 1);
        let ay = {
            let t1 = self.kernel_pairs(1, 1, 1);
            let t2 = self.kernel_pairs(1, 0, 2);
            self.g.add([t1, t2])
        };
        let bx = {
            let t1 = self.kernel_pairs(2, 1, 1);
            let t2 = self.kernel_pairs(2, 0, 2);
            self.g.add([t1, t2])
        };
        let drop_n = self.opts.mutation == Some(Mutation::DropMembraneShearN);
        let g = &mut self.g;
        let half = g.constant(0.5);
        let wx2 = g.pow(wx, 2);
        let wy2 = g.pow(wy, 2);
        let hx = g.mul([half, wx2]);
        let hy = g.mul([half, wy2]);
        let one = g.constant(1.0);
        // κ_xx = w_xx (1 + ½w_x² − ½w_y²) + w_y B_x, κ_yy likewise, κ_xy = w_xy (1 + ½w_x² + ½w_y²).
        let fxx = {
            let t = g.sub(hx, hy);
            g.add([one, t])
        };
        let fyy = {
            let t = g.sub(hy, hx);
            g.add([one, t])
        };
        let fxy = g.add([one, hx, hy]);
        let kxx = {
            let t = g.mul([wxx, fxx]);
            let u = g.mul([wy, bx]);
            g.add([t, u])
        };
        let kyy = {
            let t = g.mul([wyy, fyy]);
            let u = g.mul([wx, ay]);
            g.add([t, u])
        };
        let kxy = g.mul([wxy, fxy]);
        // N = w_x w_y − A − B.
        let n = {
            let t = g.mul([wx, wy]);
            let ab = g.add([a, b]);
            g.sub(t, ab)
        };
        let sx2 = g.pow(sx, 2);
        let ry2 = g.pow(ry, 2);
        let sq = g.add([sx2, ry2]);
        let t1 = g.mul([b1, sq]);
        let t2 = g.mul([b1nu, sx, ry]);
        let shear = if drop_n {
            g.add([sy, rx])
        } else {
            g.add([sy, rx, n])
        };
        let shear = g.pow(shear, 2);
        let t3 = g.mul([b2, shear]);
        let kxx2 = g.pow(kxx, 2);
        let kyy2 = g.pow(kyy, 2);
        let ksq = g.add([kxx2, kyy2]);
        let t4 = g.mul([b3, ksq]);
        let t5 = g.mul([b3nu, kxx, kyy]);
        let twist = g.pow(kxy, 2);
        let t6 = g.mul([b3tw, twist]);
        let dens = g.add([t1, t2, t3, t4, t5, t6]);
        let trunc = self.deformation_truncation(0, Some(4));
        let poly = self
            .g
            .expand(dens, &trunc)
            .expect("strain energy density is a polynomial");
        self.integrate_poly(&poly, 0.5)
    }

    /// Truncation by degree in the deformation variables: the coordinates, speeds and
    /// accelerations from index `off` on weigh 1 (a free hub's θ, ω, ω̇ are index 0),
    /// everything else 0.
    fn deformation_truncation(&self, off: usize, max_degree: Option<u32>) -> Truncation {
        let weight = self
            .kinds
            .iter()
            .map(|kind| match kind {
                SymbolKind::Coordinate(i) | SymbolKind::Speed(i) | SymbolKind::Acceleration(i) => {
                    u32::from(*i >= off)
                }
                _ => 0,
            })
            .collect();
        Truncation { weight, max_degree }
    }

    /// τ_req = −F*_ω of a prescribed hub with the exact kinematics (foreshortening on):
    /// J ω̇ + ρ ∫∫ (∂V/∂ω) · a dA, ∂V/∂ω = a2 × R the partial velocity of the hub rate.
    fn required_torque(&mut self, syms: &TemporalSymbols) -> Poly {
        let mut tau = Poly::zero();
        // The nonlinear order's own geometry, kept to degree 4 like its T (§10c).
        let nonlinear = self.spec.order == Order::Nonlinear;
        let trunc = if nonlinear {
            self.deformation_truncation(0, Some(4))
        } else {
            Truncation::none()
        };
        for p in 0..self.panels.len() {
            self.enter(p);
            let r = self.position(true, nonlinear);
            let vel = self.velocity(r);
            let acc = self.acceleration(vel);
            let v_omega = [
                self.g.diff(vel[0], syms.omega),
                self.g.diff(vel[1], syms.omega),
                self.g.diff(vel[2], syms.omega),
            ];
            let integrand = self.dot(v_omega, acc);
            let expanded = self
                .g
                .expand(integrand, &trunc)
                .expect("kinematics are polynomial");
            let rho = self.coef_factor(Coef::Rho, self.plate().areal_density);
            let part = self.body_integral(&expanded, rho, 1.0);
            accumulate(&mut tau, part);
        }
        self.add_coef_term(
            &mut tau,
            vec![(syms.omega_dot, 1)],
            Coef::J,
            self.spec.hub.inertia,
            1.0,
        );
        tau
    }
}

/// Add the generalized forces −(α M0 + β K) u of `[damping]` to the deformation rows of
/// Kane's residual (docs/physics.md §11): M0 the deformation block of the mass matrix at
/// q = 0 (read off the u̇ terms of the residual), K = ∂²U/∂q∂q at q = 0 (the strain
/// stiffness, no spin terms). Returns C = α M0 + β K (nd × nd, column-major).
fn add_damping(
    residual: &mut [Poly],
    strain_energy: &Poly,
    syms: &TemporalSymbols,
    off: usize,
    damping: &[Damping],
) -> Vec<f64> {
    let nd = residual.len() - off;
    let mut c = vec![0.0; nd * nd];
    for r in 0..nd {
        // Row r's panel's α and β (M0 and K couple no two panels' coordinates).
        let (alpha, beta) = (
            damping[r].mass_proportional,
            damping[r].stiffness_proportional,
        );
        let du = strain_energy.diff(syms.q[off + r]);
        for s in 0..nd {
            let m0 = -coef(&residual[off + r], vec![(syms.u_dot[off + s], 1)]);
            let k = coef(&du.diff(syms.q[off + s]), vec![]);
            c[r + s * nd] = alpha * m0 + beta * k;
        }
    }
    for r in 0..nd {
        for s in 0..nd {
            let v = c[r + s * nd];
            if v != 0.0 {
                residual[off + r].add_term(vec![(syms.u[off + s], 1)], -v);
            }
        }
    }
    c
}

/// [`add_damping`] with run-time coefficients: M0 and K are polynomials in them, and α, β
/// may be symbols (`alpha[r]`, `beta[r]` of row r's panel as `(factor, monomial)`).
/// Returns C as polynomials.
fn add_damping_symbolic(
    residual: &mut [Poly],
    strain_energy: &Poly,
    syms: &TemporalSymbols,
    off: usize,
    kinds: &[SymbolKind],
    alpha: &[(f64, Monomial)],
    beta: &[(f64, Monomial)],
) -> Vec<Poly> {
    let nd = residual.len() - off;
    let times = |p: &Poly, (f, m): &(f64, Monomial)| -> Poly {
        let mut out = Poly::zero();
        for (pm, c) in &p.terms {
            out.add_term(super::expr::monomial_mul(pm, m), c * f);
        }
        out
    };
    let mut c = vec![Poly::zero(); nd * nd];
    for r in 0..nd {
        let du = strain_energy.diff(syms.q[off + r]);
        for s in 0..nd {
            let mut m0 = parameter_part(kinds, &residual[off + r], &[(syms.u_dot[off + s], 1)]);
            m0.terms.values_mut().for_each(|v| *v = -*v);
            let k = parameter_part(kinds, &du.diff(syms.q[off + s]), &[]);
            let mut entry = times(&m0, &alpha[r]);
            entry.add_scaled(&times(&k, &beta[r]), 1.0);
            c[r + s * nd] = entry;
        }
    }
    for r in 0..nd {
        for s in 0..nd {
            let term = times(&c[r + s * nd], &(1.0, vec![(syms.u[off + s], 1)]));
            residual[off + r].add_scaled(&term, -1.0);
        }
    }
    c
}

/// True for the symbol of a run-time coefficient.
fn is_parameter(kinds: &[SymbolKind], s: Sym) -> bool {
    matches!(kinds.get(s as usize), Some(SymbolKind::Parameter(_)))
}

/// The coefficient of the monomial `m` of the other symbols in `p`, as a polynomial in
/// the run-time coefficients (the number of [`coef`] when every key is folded).
fn parameter_part(kinds: &[SymbolKind], p: &Poly, m: &[(Sym, u32)]) -> Poly {
    let mut m = m.to_vec();
    m.sort_unstable();
    let mut out = Poly::zero();
    for (pm, c) in &p.terms {
        let (par, rest): (Monomial, Monomial) =
            pm.iter().partition(|&&(s, _)| is_parameter(kinds, s));
        if rest == m {
            out.add_term(par, *c);
        }
    }
    out
}

/// `p` with every run-time coefficient replaced by its value in `spec`.
pub fn fold_parameters(p: &Poly, kinds: &[SymbolKind], spec: &ModelSpec) -> Poly {
    let mut out = Poly::zero();
    for (m, c) in &p.terms {
        let mut f = *c;
        let mut rest = Vec::with_capacity(m.len());
        for &(s, e) in m {
            match &kinds[s as usize] {
                SymbolKind::Parameter(k) => f *= k.value(spec).powi(e as i32),
                _ => rest.push((s, e)),
            }
        }
        out.add_term(rest, f);
    }
    out
}

/// The temporal symbols of one derivation, indexed by coordinate (θ / ω first for a free
/// hub). Kept together because every later stage differentiates or substitutes by them.
struct TemporalSymbols {
    /// Generalized coordinates q.
    q: Vec<Sym>,
    /// Generalized speeds u.
    u: Vec<Sym>,
    /// Generalized accelerations u̇.
    u_dot: Vec<Sym>,
    /// Direction vector v of ∂(M v)/∂q.
    v: Vec<Sym>,
    /// Hub rate ω.
    omega: Sym,
    /// Hub acceleration ω̇.
    omega_dot: Sym,
}

/// What the kinematics stage hands on: the position R (reused for the outputs when it
/// already has the exact kinematics) and the integrands V_r · a of the inertia forces.
struct Kinematics {
    /// Hub-frame position R of a plate point.
    position: [Id; 3],
    /// Whether `position` includes the foreshortening terms.
    foreshortening: bool,
    /// V_r · a for every generalized speed u_r.
    integrands: Vec<Id>,
}

/// Kane's residual F*_r + F_r and the strain energy it was built from.
struct Residual {
    /// Strain energy U(q).
    strain_energy: Poly,
    /// F*_r + F_r, one per coordinate.
    residual: Vec<Poly>,
}

/// M, f and the Jacobians as polynomials in the temporal symbols.
struct Assembled {
    /// M (n × n, column-major).
    mass: Vec<Poly>,
    /// f (n).
    forcing: Vec<Poly>,
    /// ∂f/∂q (n × n, column-major).
    forcing_dq: Vec<Poly>,
    /// ∂f/∂u (n × n, column-major).
    forcing_du: Vec<Poly>,
    /// ∂(M v)/∂q (n × n, column-major).
    mass_v_dq: Vec<Poly>,
}

/// Structure of the equations, read off the polynomials (never assumed from the order).
struct StructureFlags {
    /// M does not depend on q or t.
    mass_constant: bool,
    /// M is symmetric (to 1e-12 relative per entry).
    mass_symmetric: bool,
    /// f is affine in (q, u) and M is constant.
    linear: bool,
}

/// Tip deflection, energy and momentum with the exact kinematics.
struct OutputPolys {
    tip: Poly,
    energy: Poly,
    momentum: Poly,
    /// Every panel's tip deflection as (coordinate index, weight) terms (the first is
    /// `tip`).
    tips: Vec<Vec<(usize, f64)>>,
}

/// Graph nodes of everything the generated code evaluates.
struct Lowered {
    mass: Vec<Id>,
    forcing: Vec<Id>,
    acceleration: Option<Vec<Id>>,
    forcing_dq: Vec<Id>,
    forcing_du: Vec<Id>,
    mass_v_dq: Vec<Id>,
    tip: Id,
    energy: Id,
    momentum: Id,
}

impl<'a> Deriver<'a> {
    /// An empty builder for `spec`: the quadrature is sized once for the highest mode
    /// index so that every modal integral of the derivation can share it.
    fn new(spec: &'a ModelSpec, opts: DeriveOptions) -> Self {
        let mut first = 0;
        let panels: Vec<PanelContext> = spec
            .panel_list()
            .into_iter()
            .map(|panel| {
                let modes = panel_modes(&panel);
                let c = PanelContext {
                    panel,
                    first,
                    q: Vec::new(),
                    x: Id(0),
                    y: Id(0),
                    integrals: BTreeMap::new(),
                    modes,
                };
                first += c.modes.len();
                c
            })
            .collect();
        let max_index = panels
            .iter()
            .flat_map(|c| &c.modes)
            .map(|m| m.i.max(m.j))
            .max()
            .unwrap_or(1);
        // Products in ρ V·V of the full order reach two kernels and two mode functions
        // per variable, and x² in the hub inertia: allow 8 factors.
        let quad = Integrator1D::new(max_index, 8);
        let mut d = Deriver {
            spec,
            opts,
            g: Graph::new(),
            kinds: Vec::new(),
            quad,
            panels,
            current: 0,
            omega: Id(0),
            omega_dot: Id(0),
            rates: Vec::new(),
            spatial_memo: BTreeMap::new(),
            coef: BTreeMap::new(),
        };
        // Run-time coefficients first, in `Coef::ALL` order: every derivation of the spec
        // (its own order and the spin matrices' zero/first) gives them the same symbols.
        for c in symbolic_coefficients(spec, opts.named_coefficients) {
            let (s, id) = d.sym(&c.name(spec), SymbolKind::Parameter(c));
            d.coef.insert(c, (s, id));
        }
        d
    }

    /// Make panel `p` the current one: the modes, coordinate nodes and plate coordinates
    /// that the kinematics and the strain energy read.
    fn enter(&mut self, p: usize) {
        self.current = p;
    }

    /// The current panel's context.
    fn cur(&self) -> &PanelContext {
        &self.panels[self.current]
    }

    /// The current panel.
    fn panel(&self) -> &Panel {
        &self.panels[self.current].panel
    }

    /// The current panel's plate.
    fn plate(&self) -> &Plate {
        &self.panels[self.current].panel.plate
    }

    /// Coefficient `c` as the current panel reads it (its own, or the hub's and the
    /// damping's).
    fn key(&self, c: Coef) -> Coefficient {
        Coefficient::of(self.spec, self.current, c)
    }

    /// a and b of the current panel are symbolic (run-time or named lengths).
    fn symbolic_ab(&self) -> [bool; 2] {
        [Coef::A, Coef::B].map(|c| self.coef.contains_key(&self.key(c)))
    }

    /// The node of coefficient `c` (of the current panel): its symbol when it is a
    /// run-time parameter, otherwise the constant `value` (exactly the node a folded model
    /// has always had).
    fn coef_node(&mut self, c: Coef, value: f64) -> Id {
        match self.coef.get(&self.key(c)) {
            Some(&(_, id)) => id,
            None => self.g.constant(value),
        }
    }

    /// `(factor, monomial)` of coefficient `c` in a polynomial term: `(1, c)` when it is
    /// a run-time parameter, `(value, 1)` when folded.
    fn coef_factor(&self, c: Coef, value: f64) -> (f64, Monomial) {
        match self.coef.get(&self.key(c)) {
            Some(&(s, _)) => (1.0, vec![(s, 1)]),
            None => (value, Vec::new()),
        }
    }

    /// `poly += scale · c · m` with the coefficient `c` folded to `value` or kept a symbol.
    fn add_coef_term(&self, poly: &mut Poly, m: Monomial, c: Coef, value: f64, scale: f64) {
        let (f, cm) = self.coef_factor(c, value);
        let m = if cm.is_empty() {
            m
        } else {
            super::expr::monomial_mul(&m, &cm)
        };
        poly.add_term(m, scale * f);
    }

    /// The monomial a^pa b^pb of symbolic lengths (symbols a, 1/a, b, 1/b).
    fn length_monomial(&self, pows: [i32; 2]) -> Monomial {
        let mut m: Monomial = Vec::new();
        for (p, (pos, neg)) in pows
            .iter()
            .zip([(Coef::A, Coef::InvA), (Coef::B, Coef::InvB)])
        {
            if *p == 0 {
                continue;
            }
            let c = if *p > 0 { pos } else { neg };
            let (s, _) = self.coef[&self.key(c)];
            m = super::expr::monomial_mul(&m, &[(s, p.unsigned_abs())]);
        }
        m
    }

    /// `a^-d` as (numeric factor, power kept symbolic) for the length `which` (0: a, 1: b).
    fn length_power(&self, which: usize, exp: i32) -> (f64, i32) {
        let len = [self.plate().length, self.plate().width][which];
        if self.symbolic_ab()[which] {
            (1.0, exp)
        } else {
            (len.powi(exp), 0)
        }
    }

    /// Create the temporal symbols (q, u, u̇, v per coordinate, ω, ω̇) and the plate
    /// coordinates x, y. Symbol indices are part of the generated code's names, so the
    /// creation order here is fixed: hub first, then each mode, then x and y.
    fn temporal_symbols(&mut self, free_hub: bool) -> TemporalSymbols {
        let off = usize::from(free_hub);
        let mut q = Vec::new();
        let mut u = Vec::new();
        let mut u_dot = Vec::new();
        let mut v = Vec::new();
        let (omega, omega_dot);
        if free_hub {
            let (sq, _) = self.sym("theta", SymbolKind::Coordinate(0));
            let (su, nu) = self.sym("omega", SymbolKind::Speed(0));
            let (sa, na) = self.sym("omega_dot", SymbolKind::Acceleration(0));
            let (sv, _) = self.sym("v_omega", SymbolKind::Direction(0));
            q.push(sq);
            u.push(su);
            u_dot.push(sa);
            v.push(sv);
            omega = su;
            omega_dot = sa;
            self.omega = nu;
            self.omega_dot = na;
        } else {
            let (sw, nw) = self.sym("omega", SymbolKind::HubRate);
            let (sa, na) = self.sym("omega_dot", SymbolKind::HubAcceleration);
            omega = sw;
            omega_dot = sa;
            self.omega = nw;
            self.omega_dot = na;
        }
        let mut k = 0;
        for p in 0..self.panels.len() {
            for m in self.panels[p].modes.clone() {
                let name = m.coordinate_name();
                let stem = &name[2..];
                let (sq, nq) = self.sym(&name, SymbolKind::Coordinate(k + off));
                let (su, nu) = self.sym(&format!("u_{stem}"), SymbolKind::Speed(k + off));
                let (sa, na) = self.sym(&format!("ud_{stem}"), SymbolKind::Acceleration(k + off));
                let (sv, _) = self.sym(&format!("v_{stem}"), SymbolKind::Direction(k + off));
                q.push(sq);
                u.push(su);
                u_dot.push(sa);
                v.push(sv);
                self.panels[p].q.push(nq);
                self.rates.push((sq, nu));
                self.rates.push((su, na));
                k += 1;
            }
        }
        self.rates.push((omega, self.omega_dot));
        for p in 0..self.panels.len() {
            self.enter(p);
            let suffix = match self.panel().name.as_str() {
                "" => String::new(),
                name => format!("_{name}"),
            };
            let (a, pa) = self.length_power(0, 1);
            let (b, pb) = self.length_power(1, 1);
            let (_, x) = self.sym(
                &format!("x{suffix}"),
                SymbolKind::Spatial(Separable {
                    scale: a,
                    pows: [pa, 0],
                    xi: vec![Fn1::Coord],
                    eta: vec![],
                }),
            );
            let (_, y) = self.sym(
                &format!("y{suffix}"),
                SymbolKind::Spatial(Separable {
                    scale: b,
                    pows: [0, pb],
                    xi: vec![],
                    eta: vec![Fn1::Coord],
                }),
            );
            self.panels[p].x = x;
            self.panels[p].y = y;
        }
        self.enter(0);
        TemporalSymbols {
            q,
            u,
            u_dot,
            v,
            omega,
            omega_dot,
        }
    }

    /// R, V = ω a2 × R + dR/dt, a = dV/dt + ω a2 × V and the partial velocities
    /// V_r = ∂V/∂u_r, reduced to the integrands V_r · a of F*_r (docs/physics.md §2).
    /// Foreshortening is left out at zero order, where it is not part of the model.
    fn kinematics(&mut self, u: &[Sym]) -> Kinematics {
        let foreshortening = self.spec.order != Order::Zero;
        let r = self.position(foreshortening, self.spec.order == Order::Nonlinear);
        let vel = self.velocity(r);
        let mut acc = self.acceleration(vel);
        if self.opts.mutation == Some(Mutation::DropCoriolis) {
            // a − 2 ω a2 × Ṙ (a2 × a1 = −a3, a2 × a3 = a1).
            let rates = self.rates.clone();
            let rd: Vec<Id> = r
                .iter()
                .map(|&c| self.g.time_derivative(c, &rates))
                .collect();
            let w2 = self.g.scale(2.0, self.omega);
            let c1 = self.g.mul([w2, rd[2]]);
            let c3 = self.g.mul([w2, rd[0]]);
            acc[0] = self.g.sub(acc[0], c1);
            acc[2] = self.g.add([acc[2], c3]);
        }
        // Partial velocities by differentiation with respect to the generalized speeds.
        let mut integrands = Vec::with_capacity(u.len());
        for &s in u {
            let vr = [
                self.g.diff(vel[0], s),
                self.g.diff(vel[1], s),
                self.g.diff(vel[2], s),
            ];
            integrands.push(self.dot(vr, acc));
        }
        Kinematics {
            position: r,
            foreshortening,
            integrands,
        }
    }

    /// The current panel's part of F*_r = −∫ ρ V_r · a dA (and its tip mass's), expanded
    /// and truncated by degree in the deformation variables for the zero and first orders,
    /// with every spatial monomial replaced by its plate integral; the hub's −J ω̇ is
    /// added once by [`derive`].
    fn inertia_forces(&mut self, kin: &Kinematics, free_hub: bool) -> Vec<Poly> {
        let off = usize::from(free_hub);
        let trunc = self.deformation_truncation(
            off,
            match self.spec.order {
                Order::Zero | Order::First => Some(1),
                Order::Full => None,
                // T to degree 4: deformation rows to degree 3 (§10c).
                Order::Nonlinear => Some(3),
            },
        );
        let expanded = if self.spec.order == Order::Nonlinear && free_hub {
            // The hub row keeps degree 4 (∂T/∂ω has the degree of T).
            let hub = self.deformation_truncation(off, Some(4));
            let mut e = self
                .g
                .expand_all(&kin.integrands[..1], &hub)
                .expect("kinematics are polynomial");
            e.extend(
                self.g
                    .expand_all(&kin.integrands[1..], &trunc)
                    .expect("kinematics are polynomial"),
            );
            e
        } else {
            self.g
                .expand_all(&kin.integrands, &trunc)
                .expect("kinematics are polynomial")
        };
        let rho = self.coef_factor(Coef::Rho, self.plate().areal_density);
        expanded
            .iter()
            .map(|p| self.body_integral(p, rho.clone(), -1.0))
            .collect()
    }

    /// The active forces F_r = −∂U/∂q_r of the strain energy, added to F*_r: the
    /// residual of Kane's equations, from which M and f are read.
    fn active_forces(fstar: Vec<Poly>, strain_energy: Poly, q: &[Sym]) -> Residual {
        let residual = fstar
            .into_iter()
            .zip(q)
            .map(|(mut p, &qr)| {
                p.add_scaled(&strain_energy.diff(qr), -1.0);
                p
            })
            .collect();
        Residual {
            strain_energy,
            residual,
        }
    }

    /// Tip deflection, T + U and the angular momentum about a2, always with the exact
    /// kinematics (foreshortening on) whatever the order of the equations, so that
    /// conservation checks measure the truncation error of the equations only.
    fn outputs(
        &mut self,
        kins: &[Kinematics],
        syms: &TemporalSymbols,
        strain_energy: &Poly,
        off: usize,
    ) -> OutputPolys {
        let (mut energy, mut momentum) = (Poly::zero(), Poly::zero());
        // u3(a, b/2) of each panel: (coordinate index, φ3_k(a, b/2)).
        let tips: Vec<Vec<(usize, f64)>> = self
            .panels
            .iter()
            .map(|c| {
                let transverse = c.modes.iter().enumerate();
                transverse
                    .filter(|(_, m)| m.family == ModeFamily::Transverse)
                    // F_n(½) vanishes exactly for even n (antisymmetric about the centre line).
                    .filter(|(_, m)| !(self.opts.exploit_symmetry && m.j % 2 == 0))
                    .map(|(k, m)| {
                        let val = modes::eval(m.xfn(0), 1.0) * modes::eval(m.yfn(0), 0.5);
                        (c.first + k + off, val)
                    })
                    .collect()
            })
            .collect();
        if !self.opts.outputs {
            return OutputPolys {
                tip: Poly::zero(),
                energy,
                momentum,
                tips,
            };
        }
        let mut tip = Poly::zero();
        for &(k, w) in &tips[0] {
            tip.add_term(vec![(syms.q[k], 1)], w);
        }
        let inertia = self.spec.hub.inertia;
        for (p, kin) in kins.iter().enumerate() {
            self.enter(p);
            let rho = self.plate().areal_density;
            let r_exact = if kin.foreshortening {
                kin.position
            } else {
                self.position(true, false)
            };
            let v_exact = self.velocity(r_exact);
            let vv = self.dot(v_exact, v_exact);
            // (R × V)·a2 = R3 V1 − R1 V3.
            let r3v1 = self.g.mul([r_exact[2], v_exact[0]]);
            let r1v3 = self.g.mul([r_exact[0], v_exact[2]]);
            let h_dens = self.g.sub(r3v1, r1v3);
            // The nonlinear order reports the T₄ and H₄ it conserves (§10c).
            let trunc = if self.spec.order == Order::Nonlinear {
                self.deformation_truncation(off, Some(4))
            } else {
                Truncation::none()
            };
            let out_polys = self
                .g
                .expand_all(&[vv, h_dens], &trunc)
                .expect("kinematics are polynomial");
            let (rf, rm) = self.coef_factor(Coef::Rho, rho);
            let e = self.body_integral(&out_polys[0], (rf, rm.clone()), 0.5);
            accumulate(&mut energy, e);
            let h = self.body_integral(&out_polys[1], (rf, rm), 1.0);
            accumulate(&mut momentum, h);
        }
        energy.add_scaled(strain_energy, 1.0);
        self.add_coef_term(&mut energy, vec![(syms.omega, 2)], Coef::J, inertia, 0.5);
        self.add_coef_term(&mut momentum, vec![(syms.omega, 1)], Coef::J, inertia, 1.0);
        OutputPolys {
            tip,
            energy,
            momentum,
            tips,
        }
    }
}

/// 4! / Π (multiplicity)! of a sorted index quadruple: the number of ordered 4-tuples
/// with these entries.
fn multinomial4(idx: [usize; 4]) -> f64 {
    let mut count = 24.0;
    let mut run = 1.0;
    for w in idx.windows(2) {
        if w[0] == w[1] {
            run += 1.0;
            count /= run;
        } else {
            run = 1.0;
        }
    }
    count
}

/// `target += part`, taking `part` as it is when `target` is still empty (so that a model
/// of one panel sums nothing and keeps its numbers bit for bit).
fn accumulate(target: &mut Poly, part: Poly) {
    if target.terms.is_empty() {
        *target = part;
    } else {
        target.add_scaled(&part, 1.0);
    }
}

/// M_rs = −∂(F*_r + F_r)/∂u̇_s, f_r = (F*_r + F_r) at u̇ = 0, and the Jacobians ∂f/∂q,
/// ∂f/∂u, ∂(M v)/∂q by differentiating the same polynomials (so they are exact).
fn assemble(residual: &[Poly], syms: &TemporalSymbols, kinds: &[SymbolKind]) -> Assembled {
    let n = residual.len();
    let is_acc = |s: Sym| matches!(kinds.get(s as usize), Some(SymbolKind::Acceleration(_)));
    let mut mass = vec![Poly::zero(); n * n];
    for r in 0..n {
        for (c, &a) in syms.u_dot.iter().enumerate() {
            let mut p = residual[r].diff(a);
            for val in p.terms.values_mut() {
                *val = -*val;
            }
            mass[r + c * n] = p;
        }
    }
    let forcing: Vec<Poly> = residual
        .iter()
        .map(|p| {
            let mut f = p.clone();
            f.terms.retain(|m, _| m.iter().all(|&(s, _)| !is_acc(s)));
            f
        })
        .collect();
    let jacobian = |wrt: &[Sym]| -> Vec<Poly> {
        wrt.iter()
            .flat_map(|&s| forcing.iter().map(move |f| f.diff(s)))
            .collect()
    };
    let forcing_dq = jacobian(&syms.q);
    let forcing_du = jacobian(&syms.u);
    let mut mass_v_dq = Vec::with_capacity(n * n);
    for &qc in &syms.q {
        for r in 0..n {
            let mut p = Poly::zero();
            for (s, &vs) in syms.v.iter().enumerate() {
                let dm = mass[r + s * n].diff(qc);
                p.add_scaled(&dm.mul_truncated(&mono(vs), &Truncation::none()), 1.0);
            }
            mass_v_dq.push(p);
        }
    }
    Assembled {
        mass,
        forcing,
        forcing_dq,
        forcing_du,
        mass_v_dq,
    }
}

/// Constant mass, symmetry and linearity, computed from the polynomials: the emitter and
/// the runtime choose solvers and table-driven code by these, so they must be facts about
/// the derived equations rather than expectations from the model's order.
fn structure_flags(kinds: &[SymbolKind], a: &Assembled) -> StructureFlags {
    let n = a.forcing.len();
    let depends_on_state = |p: &Poly| depends_on_state(kinds, p);
    let mass_constant = !a.mass.iter().any(depends_on_state);
    let mass_symmetric =
        (0..n).all(|r| (0..n).all(|c| polys_close(&a.mass[r + c * n], &a.mass[c + r * n], 1e-12)));
    let state_weight = |s: Sym| {
        u32::from(matches!(
            kinds[s as usize],
            SymbolKind::Coordinate(_) | SymbolKind::Speed(_)
        ))
    };
    let linear = mass_constant
        && a.forcing.iter().all(|p| {
            p.terms
                .keys()
                .all(|m| m.iter().map(|&(s, e)| state_weight(s) * e).sum::<u32>() <= 1)
        });
    StructureFlags {
        mass_constant,
        mass_symmetric,
        linear,
    }
}

/// True when `p` reads q, u, ω or ω̇.
fn depends_on_state(kinds: &[SymbolKind], p: &Poly) -> bool {
    !p.is_free_of(|s| {
        matches!(
            kinds[s as usize],
            SymbolKind::Coordinate(_)
                | SymbolKind::Speed(_)
                | SymbolKind::HubRate
                | SymbolKind::HubAcceleration
        )
    })
}

/// A⁻¹ (nd × nd, column-major, nd = n − 1) of a free hub's M = [[m00, bᵀ], [c, A]] when
/// its deformation block A is constant (checked on the polynomials, entry by entry) and
/// invertible; `None` otherwise (a full-order M(q), a singular A).
fn constant_deformation_block_inverse(kinds: &[SymbolKind], a: &Assembled) -> Option<Vec<f64>> {
    let n = a.forcing.len();
    let nd = n.checked_sub(1).filter(|&nd| nd > 0)?;
    let mut block = Vec::with_capacity(nd * nd);
    for c in 1..n {
        for r in 1..n {
            let p = &a.mass[r + c * n];
            if depends_on_state(kinds, p) {
                return None;
            }
            block.push(p.terms.get(&Vec::new()).copied().unwrap_or(0.0));
        }
    }
    invert(&block, nd)
}

/// The bordered solve of a free hub with a constant deformation block (inverse `a_inv`):
/// y = A⁻¹ f_d and z = A⁻¹ c as polynomials (A⁻¹ folded in), then
/// ω̇ = (f_0 − bᵀ y)/(m00 − bᵀ z) and q̈ = y − z ω̇ as graph nodes over the lowered M and f.
fn bordered_acceleration(
    g: &mut Graph,
    a: &Assembled,
    a_inv: &[f64],
    mass: &[Id],
    forcing: &[Id],
) -> Vec<Id> {
    let n = a.forcing.len();
    let nd = n - 1;
    let fold = |g: &mut Graph, col: &[Poly]| -> Vec<Id> {
        (0..nd)
            .map(|i| {
                let mut p = Poly::zero();
                for j in 0..nd {
                    let k = a_inv[i + j * nd];
                    if k != 0.0 {
                        p.add_scaled(&col[j], k);
                    }
                }
                g.from_poly_horner(&p)
            })
            .collect()
    };
    // f_d = f[1..n]; c = column 0 of M without m00, rows 1..n.
    let y = fold(g, &a.forcing[1..n]);
    let z = fold(g, &a.mass[1..n]);
    bordered_combine(g, n, &y, &z, mass, forcing)
}

/// ω̇ = (f_0 − bᵀ y)/(m00 − bᵀ z), q̈ = y − z ω̇ from y = A⁻¹ f_d, z = A⁻¹ c as nodes.
fn bordered_combine(
    g: &mut Graph,
    n: usize,
    y: &[Id],
    z: &[Id],
    mass: &[Id],
    forcing: &[Id],
) -> Vec<Id> {
    let nd = n - 1;
    // bᵀ = row 0 of M without m00: entries (0, j + 1).
    let b: Vec<Id> = (0..nd).map(|j| mass[(j + 1) * n]).collect();
    let dot = |g: &mut Graph, v: &[Id]| -> Id {
        let terms: Vec<Id> = b.iter().zip(v).map(|(&bi, &vi)| g.mul([bi, vi])).collect();
        g.add(terms)
    };
    let by = dot(g, y);
    let bz = dot(g, z);
    let num = g.sub(forcing[0], by);
    let den = g.sub(mass[0], bz);
    let omega_dot = g.div(num, den);
    let mut acc = Vec::with_capacity(n);
    acc.push(omega_dot);
    for (&yi, &zi) in y.iter().zip(z) {
        let zw = g.mul([zi, omega_dot]);
        acc.push(g.sub(yi, zw));
    }
    acc
}

/// The inverse a model with run-time parameters in M takes once per parameter set, at the
/// values of `spec` (the default instance's): of M when it is constant, of a free hub's
/// deformation block when that block is; `None` otherwise or when it is singular.
fn runtime_inverse_at(
    kinds: &[SymbolKind],
    spec: &ModelSpec,
    mass: &[Poly],
    free_hub: bool,
    mass_constant: bool,
) -> Option<RuntimeInverse> {
    let n = (mass.len() as f64).sqrt() as usize;
    let value = |r: usize, c: usize| coef(&fold_parameters(&mass[r + c * n], kinds, spec), vec![]);
    if mass_constant {
        let vals: Vec<f64> = (0..n * n).map(|k| value(k % n, k / n)).collect();
        return invert(&vals, n).map(|default| RuntimeInverse {
            kind: RuntimeInverseKind::Mass,
            default,
            block: Vec::new(),
        });
    }
    let block_constant = (1..n).all(|c| (1..n).all(|r| !depends_on_state(kinds, &mass[r + c * n])));
    if !free_hub || n < 2 || !block_constant {
        return None;
    }
    let block: Vec<f64> = (1..n)
        .flat_map(|c| (1..n).map(move |r| (r, c)))
        .map(|(r, c)| value(r, c))
        .collect();
    invert(&block, n - 1).map(|default| RuntimeInverse {
        kind: RuntimeInverseKind::DeformationBlock,
        default,
        block: Vec::new(),
    })
}

/// u̇ = M⁻¹ f with a constant M inverted at generation time: the generated code then
/// needs no linear solve. `None` when M is singular.
fn constant_mass_acceleration(a: &Assembled) -> Option<Vec<Poly>> {
    let n = a.forcing.len();
    let m: Vec<f64> = a
        .mass
        .iter()
        .map(|p| p.terms.get(&Vec::new()).copied().unwrap_or(0.0))
        .collect();
    invert(&m, n).map(|inv| {
        (0..n)
            .map(|r| {
                let mut p = Poly::zero();
                for (c, f) in a.forcing.iter().enumerate() {
                    let k = inv[r + c * n];
                    if k != 0.0 {
                        p.add_scaled(f, k);
                    }
                }
                p
            })
            .collect()
    })
}

/// Turn the polynomials into Horner-form graph nodes for the emitter. The order of the
/// conversions fixes node ids, which the generated code's temporaries follow.
fn lower(g: &mut Graph, a: &Assembled, acc: Option<&[Poly]>, out: &OutputPolys) -> Lowered {
    let to_ids =
        |g: &mut Graph, ps: &[Poly]| ps.iter().map(|p| g.from_poly_horner(p)).collect::<Vec<_>>();
    let mass = to_ids(g, &a.mass);
    let forcing = to_ids(g, &a.forcing);
    let acceleration = acc.map(|ps| to_ids(g, ps));
    let forcing_dq = to_ids(g, &a.forcing_dq);
    let forcing_du = to_ids(g, &a.forcing_du);
    let mass_v_dq = to_ids(g, &a.mass_v_dq);
    Lowered {
        mass,
        forcing,
        acceleration,
        forcing_dq,
        forcing_du,
        mass_v_dq,
        tip: g.from_poly_horner(&out.tip),
        energy: g.from_poly_horner(&out.energy),
        momentum: g.from_poly_horner(&out.momentum),
    }
}

/// Derive the equations of motion of a validated model.
pub fn derive(spec: &ModelSpec, opts: DeriveOptions) -> EquationsOfMotion {
    let modes = modes_of(spec);
    let free_hub = matches!(spec.hub.motion, Motion::Free);
    let off = usize::from(free_hub);
    let n = modes.len() + off;
    let mut d = Deriver::new(spec, opts);
    let syms = d.temporal_symbols(free_hub);
    // Each panel's kinematics, inertia forces and strain energy; the hub row sums them.
    let mut fstar = vec![Poly::zero(); n];
    let mut strain_energy = Poly::zero();
    let mut kins = Vec::new();
    for p in 0..d.panels.len() {
        d.enter(p);
        let (first, len) = (d.panels[p].first, d.cur().modes.len());
        let rows: Vec<usize> = (0..off).chain(off + first..off + first + len).collect();
        let u: Vec<Sym> = rows.iter().map(|&r| syms.u[r]).collect();
        let kin = d.kinematics(&u);
        let part = d.inertia_forces(&kin, free_hub);
        for (&r, f) in rows.iter().zip(part) {
            let planted = opts.mutation == Some(Mutation::HubRowFirstPanelOnly) && r < off && p > 0;
            if !planted {
                accumulate(&mut fstar[r], f);
            }
        }
        let u_p = d.strain_energy();
        accumulate(&mut strain_energy, u_p);
        kins.push(kin);
    }
    if free_hub {
        // −J ω̇ ∂ω/∂u_r: only the hub equation.
        let mut hub = std::mem::take(&mut fstar[0]);
        d.add_coef_term(
            &mut hub,
            vec![(syms.omega_dot, 1)],
            Coef::J,
            spec.hub.inertia,
            -1.0,
        );
        fstar[0] = hub;
    }
    let Residual {
        strain_energy,
        mut residual,
    } = Deriver::active_forces(fstar, strain_energy, &syms.q);
    let has_parameters = !d.coef.is_empty();
    // Each deformation row's damping: its panel's [panel.damping], else [damping].
    let mut row_damping = Vec::new();
    let mut row_factors = (Vec::new(), Vec::new());
    for p in 0..d.panels.len() {
        d.enter(p);
        let panel = (!spec.panels.is_empty()).then_some(p);
        let damping = spec.damping_of(panel);
        let alpha = d.coef_factor(Coef::Alpha, damping.mass_proportional);
        let beta = d.coef_factor(Coef::BetaDamping, damping.stiffness_proportional);
        for _ in 0..d.cur().modes.len() {
            row_damping.push(damping);
            row_factors.0.push(alpha.clone());
            row_factors.1.push(beta.clone());
        }
    }
    let damped = spec.is_damped()
        || d.coef
            .keys()
            .any(|c| matches!(c.coef, Coef::Alpha | Coef::BetaDamping));
    let damping = if !damped {
        None
    } else if has_parameters {
        let c = add_damping_symbolic(
            &mut residual,
            &strain_energy,
            &syms,
            off,
            &d.kinds,
            &row_factors.0,
            &row_factors.1,
        );
        Some(
            c.iter()
                .map(|p| coef(&fold_parameters(p, &d.kinds, spec), vec![]))
                .collect(),
        )
    } else {
        Some(add_damping(
            &mut residual,
            &strain_energy,
            &syms,
            off,
            &row_damping,
        ))
    };
    let assembled = assemble(&residual, &syms, &d.kinds);
    let flags = structure_flags(&d.kinds, &assembled);
    let outputs = d.outputs(&kins, &syms, &strain_energy, off);

    let mass_has_parameters = assembled
        .mass
        .iter()
        .any(|p| !p.is_free_of(|s| is_parameter(&d.kinds, s)));
    let acceleration_polys = if flags.mass_constant && !mass_has_parameters {
        constant_mass_acceleration(&assembled)
    } else {
        None
    };
    // With run-time parameters in M, the inverse a folded model takes now is taken when
    // the parameters are known (the file's values here, for the default instance).
    let runtime_inverse = if mass_has_parameters {
        runtime_inverse_at(
            &d.kinds,
            spec,
            &assembled.mass,
            free_hub,
            flags.mass_constant,
        )
    } else {
        None
    };
    // With run-time parameters, each term's number and product of coefficients become
    // one compound coefficient of the lowered code (the polynomials above keep the
    // coefficients, for the spin matrices and the inverses).
    let mut compounds = CompoundTable::default();
    let compounded;
    let compounded_outputs;
    // Where each compound is first used, for the comment of its line in the generated table.
    let mut names: Vec<String> = if free_hub {
        vec!["theta".into()]
    } else {
        vec![]
    };
    names.extend(modes.iter().map(Mode::coordinate_name));
    let (to_lower, out_to_lower) = if has_parameters {
        let mut c = |what: &str, matrix: bool, ps: &[Poly]| -> Vec<Poly> {
            ps.iter()
                .enumerate()
                .map(|(k, p)| {
                    let label = if matrix {
                        format!("{what}[{}, {}]", names[k % n], names[k / n])
                    } else {
                        format!("{what}[{}]", names[k])
                    };
                    compounds.apply(&mut d, p, &label)
                })
                .collect()
        };
        compounded = Assembled {
            mass: c("M", true, &assembled.mass),
            forcing: c("f", false, &assembled.forcing),
            forcing_dq: c("∂f/∂q", true, &assembled.forcing_dq),
            forcing_du: c("∂f/∂u", true, &assembled.forcing_du),
            mass_v_dq: c("∂(Mv)/∂q", true, &assembled.mass_v_dq),
        };
        compounded_outputs = OutputPolys {
            tip: compounds.apply(&mut d, &outputs.tip, "tip"),
            energy: compounds.apply(&mut d, &outputs.energy, "energy"),
            momentum: compounds.apply(&mut d, &outputs.momentum, "momentum"),
            tips: Vec::new(),
        };
        (&compounded, &compounded_outputs)
    } else {
        (&assembled, &outputs)
    };
    let mut runtime_inverse = runtime_inverse;
    if let Some(inv) = runtime_inverse.as_mut() {
        let first = usize::from(inv.kind == RuntimeInverseKind::DeformationBlock);
        inv.block = (first..n)
            .flat_map(|c| (first..n).map(move |r| (r, c)))
            .map(|(r, c)| {
                let mut constant = Poly::zero();
                for (m, &v) in &to_lower.mass[r + c * n].terms {
                    if m.iter().all(|&(s, _)| {
                        matches!(
                            d.kinds[s as usize],
                            SymbolKind::Compound(_) | SymbolKind::Parameter(_)
                        )
                    }) {
                        constant.add_term(m.clone(), v);
                    }
                }
                constant
            })
            .collect();
    }
    let mut lowered = lower(
        &mut d.g,
        to_lower,
        acceleration_polys.as_deref(),
        out_to_lower,
    );
    // After lowering, so that the nodes of the other methods keep their ids.
    let a_inv = (free_hub && !flags.mass_constant && !mass_has_parameters)
        .then(|| constant_deformation_block_inverse(&d.kinds, &assembled))
        .flatten();
    let bordered = a_inv.is_some();
    if let Some(a_inv) = a_inv {
        lowered.acceleration = Some(bordered_acceleration(
            &mut d.g,
            &assembled,
            &a_inv,
            &lowered.mass,
            &lowered.forcing,
        ));
    }
    // With a run-time inverse, the products a folded model folds now are gains computed
    // once per parameter set: the acceleration costs what the folded one does.
    let mut gains = Vec::new();
    let components = |off: usize| -> Vec<usize> {
        let m = n - off;
        let mut comp: Vec<usize> = (0..m).collect();
        fn root(c: &mut [usize], i: usize) -> usize {
            let mut r = i;
            while c[r] != r {
                r = c[r];
            }
            c[i] = r;
            r
        }
        for r in 0..m {
            for c in 0..m {
                if !assembled.mass[(r + off) + (c + off) * n].terms.is_empty() {
                    let (a, b) = (root(&mut comp, r), root(&mut comp, c));
                    comp[a.max(b)] = a.min(b);
                }
            }
        }
        (0..m).map(|i| root(&mut comp, i)).collect()
    };
    match runtime_inverse.as_ref().map(|r| r.kind) {
        Some(RuntimeInverseKind::Mass) => {
            let comp = components(0);
            let acc = gain_polys(&mut d, &mut gains, &to_lower.forcing, &comp);
            let ids = acc.iter().map(|p| d.g.from_poly_horner(p)).collect();
            lowered.acceleration = Some(ids);
        }
        Some(RuntimeInverseKind::DeformationBlock) => {
            let comp = components(1);
            let y = gain_polys(&mut d, &mut gains, &to_lower.forcing[1..n], &comp);
            let z = gain_polys(&mut d, &mut gains, &to_lower.mass[1..n], &comp);
            let y: Vec<Id> = y.iter().map(|p| d.g.from_poly_horner(p)).collect();
            let z: Vec<Id> = z.iter().map(|p| d.g.from_poly_horner(p)).collect();
            lowered.acceleration = Some(bordered_combine(
                &mut d.g,
                n,
                &y,
                &z,
                &lowered.mass,
                &lowered.forcing,
            ));
        }
        None => {}
    }
    // After lowering, so that the nodes of the other methods keep their ids.
    let required_torque = (!free_hub && opts.outputs).then(|| {
        let mut p = d.required_torque(&syms);
        if has_parameters {
            p = compounds.apply(&mut d, &p, "τ_req");
        }
        d.g.from_poly_horner(&p)
    });
    let g = d.g;
    let panel_tips = if spec.panels.is_empty() {
        Vec::new()
    } else {
        spec.panels
            .iter()
            .map(|p| p.name.clone())
            .zip(outputs.tips)
            .collect()
    };

    let mut coordinates = Vec::new();
    if free_hub {
        coordinates.push("theta".to_string());
    }
    coordinates.extend(modes.iter().map(Mode::coordinate_name));

    EquationsOfMotion {
        graph: g,
        symbols: d.kinds,
        dof: n,
        coordinates,
        modes,
        free_hub,
        q: syms.q,
        u: syms.u,
        ud: syms.u_dot,
        v: syms.v,
        omega: syms.omega,
        omega_dot: syms.omega_dot,
        kane_residual: residual,
        mass_polys: assembled.mass,
        forcing_polys: assembled.forcing,
        mass: lowered.mass,
        forcing: lowered.forcing,
        forcing_dq: lowered.forcing_dq,
        forcing_du: lowered.forcing_du,
        mass_v_dq: lowered.mass_v_dq,
        acceleration: lowered.acceleration,
        acceleration_polys,
        bordered,
        tip: lowered.tip,
        energy: lowered.energy,
        momentum: lowered.momentum,
        strain_energy,
        mass_constant: flags.mass_constant,
        mass_symmetric: flags.mass_symmetric,
        linear: flags.linear,
        required_torque,
        damping,
        coefficients: d.coef.iter().map(|(&c, &(s, _))| (c, s)).collect(),
        runtime_inverse,
        compounds: compounds.list,
        compound_uses: compounds.uses,
        gains,
        panel_tips,
    }
}

/// The polynomials T · P of a run-time inverse T and compounded polynomials `p`, with the
/// entries of G = T P̂ as gain symbols (appended to `blocks`): out_i = Σ_k G[i,k] φ_k.
///
/// `component[j]`: the connected component of row j in the sparsity graph of the matrix T
/// inverts (structural zeros of the polynomials, the same for every parameter value): T
/// is zero between components, so G[i, k] is structurally zero unless some P̂[j, k] of
/// i's component is not, and only those entries become symbols.
fn gain_polys(
    d: &mut Deriver<'_>,
    blocks: &mut Vec<GainBlock>,
    p: &[Poly],
    component: &[usize],
) -> Vec<Poly> {
    let rows = p.len();
    let mut basis: BTreeMap<Monomial, usize> = BTreeMap::new();
    let mut terms = Vec::new();
    for (j, pj) in p.iter().enumerate() {
        for (m, &c) in &pj.terms {
            let (comp, rest): (Monomial, Monomial) = m
                .iter()
                .partition(|&&(s, _)| matches!(d.kinds[s as usize], SymbolKind::Compound(_)));
            let next = basis.len();
            let k = *basis.entry(rest).or_insert(next);
            let compound = comp
                .first()
                .map_or(kanegen_core::gains::NO_COMPOUND, |&(s, _)| {
                    match d.kinds[s as usize] {
                        SymbolKind::Compound(i) => i,
                        _ => unreachable!("partitioned on compounds"),
                    }
                });
            terms.push((j, k, c, compound));
        }
    }
    let cols = basis.len();
    let first = blocks.iter().map(|b| b.rows * b.cols).sum::<usize>();
    let mut used = vec![false; rows * cols];
    for &(j, k, _, _) in &terms {
        for i in 0..rows {
            if component[i] == component[j] {
                used[i + k * rows] = true;
            }
        }
    }
    let mut syms = vec![None; rows * cols];
    for (e, sym) in syms.iter_mut().enumerate() {
        if used[e] {
            *sym = Some(
                d.sym(&format!("g{}", first + e), SymbolKind::Gain(first + e))
                    .0,
            );
        }
    }
    let mut out = vec![Poly::zero(); rows];
    for (m, &k) in &basis {
        for (i, o) in out.iter_mut().enumerate() {
            if let Some(s) = syms[i + k * rows] {
                o.add_term(super::expr::monomial_mul(m, &[(s, 1)]), 1.0);
            }
        }
    }
    blocks.push(GainBlock {
        rows,
        cols,
        terms,
        first,
    });
    out
}

/// The compound coefficients of one derivation, one per distinct coefficient of a term of
/// the lowered polynomials: a polynomial in the coefficient symbols (numbers of the mode set
/// times products of coefficients), its sign left with the term, with where each is first
/// used (a label and the term's other symbols).
#[derive(Default)]
struct CompoundTable {
    index: BTreeMap<Vec<(u64, Monomial)>, Sym>,
    list: Vec<Compound>,
    uses: Vec<String>,
}

impl CompoundTable {
    /// `p` with the coefficient of every monomial of its state (and spatial, temporal)
    /// symbols that reads coefficient symbols rewritten as ±K, K a compound coefficient
    /// symbol whose value is that coefficient (the folded number a model with its values
    /// folded has there); `label` says where `p` is.
    fn apply(&mut self, d: &mut Deriver<'_>, p: &Poly, label: &str) -> Poly {
        let mut groups: BTreeMap<Monomial, Compound> = BTreeMap::new();
        for (m, &c) in &p.terms {
            let (par, rest): (Monomial, Monomial) =
                m.iter().partition(|&&(s, _)| is_parameter(&d.kinds, s));
            groups.entry(rest).or_default().push((c, par));
        }
        let mut out = Poly::zero();
        for (rest, terms) in groups {
            if terms.iter().all(|(_, par)| par.is_empty()) {
                let c = terms.iter().map(|t| t.0).sum();
                out.add_term(rest, c);
                continue;
            }
            // K and −K are one compound: the sign of the first number goes to the term.
            let sign = 1.0f64.copysign(terms[0].0);
            let terms: Compound = terms.into_iter().map(|(c, m)| (c * sign, m)).collect();
            let key: Vec<(u64, Monomial)> = terms
                .iter()
                .map(|(c, m)| (c.to_bits(), m.clone()))
                .collect();
            let sym = match self.index.get(&key) {
                Some(&s) => s,
                None => {
                    let j = self.list.len();
                    let (s, _) = d.sym(&format!("k{j}"), SymbolKind::Compound(j));
                    self.index.insert(key, s);
                    self.list.push(terms);
                    let rest_text: Vec<String> = rest
                        .iter()
                        .map(|&(s, e)| {
                            let name = d.g.symbol_name(s).to_owned();
                            if e == 1 { name } else { format!("{name}^{e}") }
                        })
                        .collect();
                    self.uses.push(if rest_text.is_empty() {
                        label.to_owned()
                    } else {
                        format!("{label}: {}", rest_text.join(" "))
                    });
                    s
                }
            };
            out.add_term(super::expr::monomial_mul(&rest, &[(sym, 1)]), sign);
        }
        out
    }
}

/// A compound coefficient: Σ number × monomial of coefficient symbols (an empty monomial
/// for a number alone), summed in order.
pub type Compound = Vec<(f64, Monomial)>;

/// The value of compound coefficient `terms` with the coefficients at `value(coef)`: each
/// term its number times the powers of its coefficients in monomial order
/// ([`kanegen_core::coef::compound`]), the terms summed in order (the arithmetic the
/// generated code does).
pub fn compound_value(terms: &[(f64, Monomial)], value: impl Fn(Sym) -> f64) -> f64 {
    let mut sum = 0.0;
    for (k, (number, monomial)) in terms.iter().enumerate() {
        let t = monomial.iter().fold(*number, |acc, &(s, e)| {
            acc * kanegen_core::coef::power(value(s), e)
        });
        sum = if k == 0 { t } else { sum + t };
    }
    sum
}

/// The inverse of a column-major n × n matrix ([`kanegen_core::coef::invert`], the
/// arithmetic generated code does); `None` when the matrix is singular.
fn invert(a: &[f64], n: usize) -> Option<Vec<f64>> {
    let (mut work, mut inv) = (vec![0.0; n * n], vec![0.0; n * n]);
    kanegen_core::coef::invert(a, n, &mut work, &mut inv).then_some(inv)
}

fn mono(s: Sym) -> Poly {
    let mut p = Poly::zero();
    p.add_term(vec![(s, 1)], 1.0);
    p
}

fn polys_close(a: &Poly, b: &Poly, rel: f64) -> bool {
    let scale = a
        .terms
        .values()
        .chain(b.terms.values())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let mut keys: Vec<&Monomial> = a.terms.keys().chain(b.terms.keys()).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter().all(|k| {
        let va = a.terms.get(k).copied().unwrap_or(0.0);
        let vb = b.terms.get(k).copied().unwrap_or(0.0);
        (va - vb).abs() <= rel * scale
    })
}

pub use kanegen_core::SpinMatrices;

/// Coefficient of a monomial in a polynomial (0 when absent).
fn coef(p: &Poly, mut m: Monomial) -> f64 {
    m.sort_unstable();
    p.terms.get(&m).copied().unwrap_or(0.0)
}

/// [`SpinMatrices`] of a model, derived at zero and at first order whatever its own order.
pub fn spin_matrices(spec: &ModelSpec, opts: DeriveOptions) -> SpinMatrices {
    spin_matrices_with(spec, opts, None)
}

/// [`spin_matrices`] reusing `own`, the model's own derivation (same `opts`), for the
/// order it already has: the generator derives each model once at its own order, and only
/// the other truncation is derived again.
pub fn spin_matrices_with(
    spec: &ModelSpec,
    opts: DeriveOptions,
    own: Option<&EquationsOfMotion>,
) -> SpinMatrices {
    if !spec.parameters.is_empty() {
        let polys = spin_matrix_polys(spec, opts, own);
        let values: Vec<f64> = polys
            .symbols
            .iter()
            .map(|k| match k {
                SymbolKind::Parameter(c) => c.value(spec),
                _ => 0.0,
            })
            .collect();
        let num = |m: &[Poly]| -> Vec<f64> { m.iter().map(|p| p.eval(&values)).collect() };
        return SpinMatrices {
            nd: polys.nd,
            mass: num(&polys.matrices[0]).into(),
            gyroscopic: num(&polys.matrices[1]).into(),
            stiffness: num(&polys.matrices[2]).into(),
            spin_zero: num(&polys.matrices[3]).into(),
            spin_first: num(&polys.matrices[4]).into(),
        };
    }
    with_spin_derivations(spec, opts, own, spin_matrices_of)
}

/// The five spin matrices as polynomials in the run-time coefficients (docs/physics.md
/// §12): what a model with run-time parameters evaluates once per parameter set.
pub struct SpinPolys {
    /// Number of deformation coordinates.
    pub nd: usize,
    /// Mass, gyroscopic, stiffness, zero-order spin, first-order spin (nd × nd each,
    /// column-major).
    pub matrices: [Vec<Poly>; 5],
    /// The symbol kinds of the derivation (the coefficients are its first symbols).
    pub symbols: Vec<SymbolKind>,
}

/// [`SpinPolys`] of a spec (reusing `own` as [`spin_matrices_with`] does).
pub fn spin_matrix_polys(
    spec: &ModelSpec,
    opts: DeriveOptions,
    own: Option<&EquationsOfMotion>,
) -> SpinPolys {
    with_spin_derivations(spec, opts, own, |zero, first| {
        let off = usize::from(first.free_hub);
        let n = first.dof;
        let nd = n - off;
        let kinds = &first.symbols;
        let part = |p: &Poly, m: Vec<(Sym, u32)>| parameter_part(kinds, p, &m);
        let neg = |mut p: Poly| {
            p.terms.values_mut().for_each(|v| *v = -*v);
            p
        };
        let mut matrices: [Vec<Poly>; 5] = Default::default();
        for c in 0..nd {
            for r in 0..nd {
                let (rr, cc) = (r + off, c + off);
                let f1 = &first.forcing_polys[rr];
                let f0 = &zero.forcing_polys[rr];
                matrices[0].push(part(&first.mass_polys[rr + cc * n], vec![]));
                matrices[1].push(neg(part(f1, vec![(first.omega, 1), (first.u[cc], 1)])));
                matrices[2].push(neg(part(f1, vec![(first.q[cc], 1)])));
                matrices[3].push(neg(parameter_part(
                    &zero.symbols,
                    f0,
                    &[(zero.omega, 2), (zero.q[cc], 1)],
                )));
                matrices[4].push(neg(part(f1, vec![(first.omega, 2), (first.q[cc], 1)])));
            }
        }
        SpinPolys {
            nd,
            matrices,
            symbols: first.symbols.clone(),
        }
    })
}

/// Run `f` on the zero- and first-order derivations of `spec` (reusing `own` for its order).
fn with_spin_derivations<R>(
    spec: &ModelSpec,
    opts: DeriveOptions,
    own: Option<&EquationsOfMotion>,
    f: impl FnOnce(&EquationsOfMotion, &EquationsOfMotion) -> R,
) -> R {
    let derive_at = |order: Order| {
        let mut s = spec.clone();
        s.order = order;
        derive(
            &s,
            DeriveOptions {
                outputs: false,
                ..opts
            },
        )
    };
    let reuse = |order: Order| own.filter(|_| spec.order == order);
    let (zero_owned, first_owned);
    let zero = match reuse(Order::Zero) {
        Some(e) => e,
        None => {
            zero_owned = derive_at(Order::Zero);
            &zero_owned
        }
    };
    let first = match reuse(Order::First) {
        Some(e) => e,
        None => {
            first_owned = derive_at(Order::First);
            &first_owned
        }
    };
    f(zero, first)
}

/// The spin matrices of folded derivations (numbers read off the polynomials).
fn spin_matrices_of(zero: &EquationsOfMotion, first: &EquationsOfMotion) -> SpinMatrices {
    let off = usize::from(first.free_hub);
    let n = first.dof;
    let nd = n - off;
    let zeros = || vec![0.0; nd * nd];
    let (mut mass, mut gyroscopic, mut stiffness) = (zeros(), zeros(), zeros());
    let (mut spin_zero, mut spin_first) = (zeros(), zeros());
    for c in 0..nd {
        for r in 0..nd {
            let (rr, cc) = (r + off, c + off);
            let k = r + c * nd;
            let f1 = &first.forcing_polys[rr];
            let f0 = &zero.forcing_polys[rr];
            mass[k] = coef(&first.mass_polys[rr + cc * n], vec![]);
            stiffness[k] = -coef(f1, vec![(first.q[cc], 1)]);
            gyroscopic[k] = -coef(f1, vec![(first.omega, 1), (first.u[cc], 1)]);
            spin_first[k] = -coef(f1, vec![(first.omega, 2), (first.q[cc], 1)]);
            spin_zero[k] = -coef(f0, vec![(zero.omega, 2), (zero.q[cc], 1)]);
        }
    }
    SpinMatrices {
        nd,
        mass: mass.into(),
        gyroscopic: gyroscopic.into(),
        stiffness: stiffness.into(),
        spin_zero: spin_zero.into(),
        spin_first: spin_first.into(),
    }
}
