//! Output tables: the tensor grid over the plate and the mode values at its nodes, from
//! which the runtime (`kanegen_runtime::fields`) evaluates tip deflection, energy and
//! momentum of large models by quadrature.
//!
//! One set of types serves both producers: the generator emits small tables as `static`
//! literals ([`Cow::Borrowed`]), and the runtime rebuilds large ones once per process from
//! the few numbers of a [`GridSpec`] ([`Cow::Owned`], via [`OutputTables::build`]) — the
//! same function the generator calls, so both give the same tables bit for bit.
//!
//! # The grid
//! A tensor grid of composite Gauss–Legendre rules, one per direction (ξ = x/a, η = y/b):
//! equal panels of [`PER_PANEL`] = 32 points, as many as make ω h / 2 ≤ [`KAPPA`] = 20
//! (the rule of [`crate::modes::Integrator1D`]) for ω = [`FACTORS`] × (largest
//! [`Fn1::frequency`] of the direction's mode functions), i.e. products of up to 6 mode
//! functions: 4.8 points per unit β. A direction whose functions are all polynomials
//! (F_1, F_2 only) gets one panel of [`POLY_POINTS`] points, exact for its integrands
//! (degree ≤ 4 in η).
//!
//! The foreshortening integrals ∫₀^ξ g at the nodes are the full panels below (their
//! weights) plus the partial panel by its spectral integration matrix S (∫ of the
//! interpolant through the panel's nodes; exact for polynomials of degree < p).
//!
//! # Why this rule (`tests/output_tables.rs`, `quadrature_survey`)
//! Fewest points per unit β for 1e-14 on the highest clamped mode m, for ∫₀¹ of 4 / of 6
//! of its functions and for the cumulative kernel ∫₀^ξ C_m'² at the nodes, over
//! m = 3 … 100 (β ≈ 8 … 313; below, one panel is more than enough):
//!
//! | rule                | 4 factors | 6 factors | kernel    |
//! |---------------------|-----------|-----------|-----------|
//! | composite p = 8     | 6.0–7.7   | 8.5–10.5  | 19.9–27.8 |
//! | composite p = 16    | 2.1–3.8   | 3.5–4.7   | 5.4–7.7   |
//! | composite p = 24    | 1.3–2.9   | 2.7–3.5   | 3.4–5.7   |
//! | composite p = 32    | 1.0–3.8   | 2.4–3.8   | 2.7–3.8   |
//! | global, m ≤ 32      | 1.3–2.5   | 1.7–2.9   | 1.4–3.2   |
//!
//! (The 6-factor products round at a few 1e-15 of their magnitude, so their column is
//! noisy.) The cumulative integral (an interpolation) is the binding constraint, not the
//! quadrature. A global rule needs about half the points but its integration matrix costs
//! P_x per point (and P_x² table entries), against p for the composite one: for β ≈ 100
//! that is ~150 against 32 operations per point, so the composite rule wins beyond a few
//! modes and is as good below. The default (4.8/β) has a 1.3–1.8× margin over the
//! composite p = 32 kernel need; doubling the grid changes the outputs by < 1e-15.

use std::borrow::Cow;

use crate::TransverseFamily;
use crate::modes::{Fn1, eval};
use crate::quadrature::{gauss_legendre, integration_matrix};

/// Points per panel of a direction with oscillating or exponential mode functions.
pub const PER_PANEL: usize = 32;

/// Largest ω h / 2 of a panel (ω: resolved frequency, h: panel width in ξ or η).
pub const KAPPA: f64 = 20.0;

/// Number of mode-function factors whose product the grid resolves (the energy density
/// has up to 4: (∫ u3_x u̇3_x)², R1² with R1 ∋ ∫ u3_x²; the rest is margin).
pub const FACTORS: f64 = 6.0;

/// Points of the single panel of a direction whose functions are all polynomials.
pub const POLY_POINTS: usize = 4;

/// Largest number of points per panel an [`Axis`] may have.
pub const MAX_PER_PANEL: usize = 64;

/// A table of numbers: a `static` literal of generated code, or built at run time.
pub type Values = Cow<'static, [f64]>;

/// How the grid is sized.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridOptions {
    /// Points per panel (oscillating directions).
    pub per_panel: usize,
    /// Largest ω h / 2 of a panel.
    pub kappa: f64,
    /// Number of mode-function factors resolved.
    pub factors: f64,
    /// Multiplier of the number of panels (2 doubles the grid, for convergence checks).
    pub refine: usize,
}

impl Default for GridOptions {
    fn default() -> Self {
        GridOptions {
            per_panel: PER_PANEL,
            kappa: KAPPA,
            factors: FACTORS,
            refine: 1,
        }
    }
}

/// What the tables of a model depend on: the plate, the hub, the mode counts and the
/// strain stiffness (which the generator derives). Generated code of a large model
/// carries exactly this and builds its tables on first use.
#[derive(Clone, Debug, PartialEq)]
pub struct GridSpec {
    /// Plate length a, m.
    pub length: f64,
    /// Plate width b, m.
    pub width: f64,
    /// Hub radius r0, m.
    pub hub_radius: f64,
    /// Areal density ρ, kg/m².
    pub areal_density: f64,
    /// Hub moment of inertia J, kg m².
    pub hub_inertia: f64,
    /// `[nx, ny]` of the stretch_x family.
    pub stretch_x: [u32; 2],
    /// `[nx, ny]` of the stretch_y family.
    pub stretch_y: [u32; 2],
    /// `[nx, ny]` of the transverse family.
    pub transverse: [u32; 2],
    /// Strain stiffness, upper triangle (r, s, K_rs), r ≤ s, over the deformation
    /// coordinates.
    pub stiffness: Cow<'static, [(u32, u32, f64)]>,
}

/// One direction of the tensor grid: equal panels on [0, 1], each with the same
/// Gauss–Legendre rule of `per_panel` points.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// Points per panel p (1 ≤ p ≤ [`MAX_PER_PANEL`]).
    pub per_panel: usize,
    /// Nodes in the non-dimensional coordinate (ξ = x/a or η = y/b), ascending; the length
    /// is a multiple of `per_panel`.
    pub nodes: Values,
    /// Quadrature weights on [0, 1] (they sum to 1).
    pub weights: Values,
    /// Integration matrix of one panel, p × p column-major, in the non-dimensional
    /// coordinate: ∫ from the panel's start to its node l of g ≈
    /// Σ_k `panel_integral[k·p + l]` g(node k).
    pub panel_integral: Values,
}

impl Axis {
    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when the axis has no nodes.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// A composite grid on [0, 1]: `panels` equal panels of the `per_panel`-point rule
    /// (`per_panel` is clamped to 1..=[`MAX_PER_PANEL`], `panels` to ≥ 1).
    pub fn composite(per_panel: usize, panels: usize) -> Axis {
        let per_panel = per_panel.clamp(1, MAX_PER_PANEL);
        let panels = panels.max(1);
        let (s, w) = gauss_legendre(per_panel);
        let h = 1.0 / panels as f64;
        let mut nodes = Vec::with_capacity(panels * per_panel);
        let mut weights = Vec::with_capacity(panels * per_panel);
        for p in 0..panels {
            for (sk, wk) in s.iter().zip(&w) {
                nodes.push((p as f64 + sk) * h);
                weights.push(wk * h);
            }
        }
        let s_ref = integration_matrix(per_panel);
        let panel_integral = (0..per_panel * per_panel)
            .map(|kl| {
                let (k, l) = (kl / per_panel, kl % per_panel);
                s_ref[l * per_panel + k] * h
            })
            .collect::<Vec<_>>();
        Axis {
            per_panel,
            nodes: nodes.into(),
            weights: weights.into(),
            panel_integral: panel_integral.into(),
        }
    }

    /// The grid of one direction resolving total frequency `omega` (0: polynomials only).
    pub fn resolving(omega: f64, opts: GridOptions) -> Axis {
        let refine = opts.refine.max(1);
        if omega <= 0.0 {
            return Axis::composite(POLY_POINTS, refine);
        }
        let panels = (omega / (2.0 * opts.kappa)).ceil().max(1.0) as usize;
        Axis::composite(opts.per_panel, panels * refine)
    }
}

/// One assumed-mode family, φ_(i,n)(ξ, η) = X_i(ξ) Y_n(η), modes ordered with the
/// x-index outer and the y-index inner.
#[derive(Clone, Debug, PartialEq)]
pub struct Family {
    /// Number of x-indices (0: the family is absent).
    pub nx: usize,
    /// Number of y-indices (0: the family is absent).
    pub ny: usize,
    /// X_i at the ξ nodes, `nx × len(x axis)`, i outer.
    pub x: Values,
    /// ∂X_i/∂x = X_i'(ξ)/a at the ξ nodes (transverse family; empty otherwise).
    pub x_d: Values,
    /// Y_n at the η nodes, `ny × len(y axis)`, n outer.
    pub y: Values,
    /// ∂Y_n/∂y = Y_n'(η)/b at the η nodes (transverse family; empty otherwise).
    pub y_d: Values,
}

impl Family {
    /// An absent family.
    pub const EMPTY: Family = Family {
        nx: 0,
        ny: 0,
        x: Cow::Borrowed(&[]),
        x_d: Cow::Borrowed(&[]),
        y: Cow::Borrowed(&[]),
        y_d: Cow::Borrowed(&[]),
    };

    /// Number of modes (coordinates) of the family.
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// True when the family has no modes.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The tables of a family with `counts` whose x-functions are `xfn(i, d)` and whose
    /// y-functions are the free-free F_n; with `derivatives`, also the first derivatives
    /// scaled to physical coordinates (÷ a, ÷ b).
    fn tabulate(
        counts: [u32; 2],
        xfn: impl Fn(u32, u8) -> Fn1,
        yfn: impl Fn(u32, u8) -> Fn1 + Copy,
        derivatives: bool,
        (a, b): (f64, f64),
        x: &Axis,
        y: &Axis,
    ) -> Family {
        if counts[0] == 0 || counts[1] == 0 {
            return Family::EMPTY;
        }
        let table = |f: &dyn Fn(u32) -> Fn1, count: u32, nodes: &[f64], scale: f64| -> Values {
            (1..=count)
                .flat_map(|i| nodes.iter().map(move |&s| scale * eval(f(i), s)))
                .collect::<Vec<_>>()
                .into()
        };
        let yfn = |d: u8| move |n: u32| yfn(n, d);
        let mut out = Family {
            nx: counts[0] as usize,
            ny: counts[1] as usize,
            x: table(&|i| xfn(i, 0), counts[0], &x.nodes, 1.0),
            y: table(&yfn(0), counts[1], &y.nodes, 1.0),
            ..Family::EMPTY
        };
        if derivatives {
            out.x_d = table(&|i| xfn(i, 1), counts[0], &x.nodes, 1.0 / a);
            out.y_d = table(&yfn(1), counts[1], &y.nodes, 1.0 / b);
        }
        out
    }
}

/// A located inconsistency of [`OutputTables`] (a generator bug, never a user error).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InconsistentTables(pub &'static str);

impl std::fmt::Display for InconsistentTables {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "inconsistent output tables: {}", self.0)
    }
}

impl std::error::Error for InconsistentTables {}

/// Everything the runtime's output evaluation needs about a model.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputTables {
    /// Plate length a, m.
    pub length: f64,
    /// Plate width b, m.
    pub width: f64,
    /// Hub radius r0, m.
    pub hub_radius: f64,
    /// Areal density ρ, kg/m².
    pub areal_density: f64,
    /// Hub moment of inertia J, kg m².
    pub hub_inertia: f64,
    /// Grid in ξ.
    pub x: Axis,
    /// Grid in η.
    pub y: Axis,
    /// In-plane modes of s (u1).
    pub stretch_x: Family,
    /// In-plane modes of r (u2).
    pub stretch_y: Family,
    /// Transverse modes of u3 (values and first derivatives).
    pub transverse: Family,
    /// Tip deflection u3(a, b/2) per transverse coordinate.
    pub tip: Values,
    /// Strain stiffness K over the deformation coordinates, upper triangle: entries
    /// (r, s, K_rs) with r ≤ s, so U = ½ Σ_r K_rr q_r² + Σ_{r<s} K_rs q_r q_s.
    pub stiffness: Cow<'static, [(u32, u32, f64)]>,
}

/// Largest [`Fn1::frequency`] among the x- and the y-functions of the modes of `spec`.
pub fn frequencies(spec: &GridSpec) -> (f64, f64) {
    frequencies_for(spec, TransverseFamily::Beam)
}

/// A family's mode function: (1-based index, derivative order) → [`Fn1`].
pub type ModeFn = fn(u32, u8) -> Fn1;

/// The functions of ξ and of η of the transverse family `family`, `(m, d) → Fn1`.
pub fn transverse_functions(family: TransverseFamily) -> (ModeFn, ModeFn) {
    match family {
        TransverseFamily::Beam => (|m, d| Fn1::Clamped { m, d }, |n, d| Fn1::FreeFree { n, d }),
        TransverseFamily::Polynomial => (|m, d| Fn1::PolyX { m, d }, |n, d| Fn1::PolyY { n, d }),
    }
}

/// [`frequencies`] with the transverse family in the basis `family`.
pub fn frequencies_for(spec: &GridSpec, family: TransverseFamily) -> (f64, f64) {
    let (tx, ty) = transverse_functions(family);
    let mut fx: f64 = 0.0;
    let mut fy: f64 = 0.0;
    let [nt, mt] = spec.transverse;
    if nt > 0 && mt > 0 {
        fx = tx(nt, 0).frequency();
        fy = ty(mt, 0).frequency();
    }
    for (c, xf) in [
        (
            spec.stretch_x,
            Fn1::Sine {
                i: spec.stretch_x[0],
                d: 0,
            },
        ),
        (
            spec.stretch_y,
            Fn1::Sine {
                i: spec.stretch_y[0],
                d: 0,
            },
        ),
    ] {
        if c[0] > 0 && c[1] > 0 {
            fx = fx.max(xf.frequency());
            fy = fy.max(Fn1::FreeFree { n: c[1], d: 0 }.frequency());
        }
    }
    (fx, fy)
}

impl OutputTables {
    /// The tables of `spec` on the grid `opts`: what the generator emits and what a
    /// large compiled model rebuilds at run time (beam-function transverse family).
    pub fn build(spec: &GridSpec, opts: GridOptions) -> OutputTables {
        OutputTables::build_for(spec, TransverseFamily::Beam, opts)
    }

    /// [`OutputTables::build`] with the transverse family in the basis `family`.
    pub fn build_for(spec: &GridSpec, family: TransverseFamily, opts: GridOptions) -> OutputTables {
        let (fx, fy) = frequencies_for(spec, family);
        let x = Axis::resolving(opts.factors * fx, opts);
        let y = Axis::resolving(opts.factors * fy, opts);
        let dims = (spec.length, spec.width);
        let (tx, ty) = transverse_functions(family);
        let sine = |i: u32, d: u8| Fn1::Sine { i, d };
        let free_free = |n: u32, d: u8| Fn1::FreeFree { n, d };
        let stretch_x = Family::tabulate(spec.stretch_x, sine, free_free, false, dims, &x, &y);
        let stretch_y = Family::tabulate(spec.stretch_y, sine, free_free, false, dims, &x, &y);
        let transverse = Family::tabulate(spec.transverse, tx, ty, true, dims, &x, &y);
        let mut tip = Vec::new();
        let [nx, ny] = spec.transverse;
        if nx > 0 && ny > 0 {
            for i in 1..=nx {
                for n in 1..=ny {
                    // F_n(½) and Y_n(½) vanish exactly for even n (antisymmetric about the
                    // centre).
                    let v = if n % 2 == 0 {
                        0.0
                    } else {
                        eval(tx(i, 0), 1.0) * eval(ty(n, 0), 0.5)
                    };
                    tip.push(v);
                }
            }
        }
        OutputTables {
            length: spec.length,
            width: spec.width,
            hub_radius: spec.hub_radius,
            areal_density: spec.areal_density,
            hub_inertia: spec.hub_inertia,
            x,
            y,
            stretch_x,
            stretch_y,
            transverse,
            tip: tip.into(),
            stiffness: spec.stiffness.clone(),
        }
    }

    /// Number of deformation coordinates (stretch_x, stretch_y, transverse).
    pub fn deformation_count(&self) -> usize {
        self.stretch_x.len() + self.stretch_y.len() + self.transverse.len()
    }

    /// Number of quadrature points P of the tensor grid.
    pub fn point_count(&self) -> usize {
        self.x.len() * self.y.len()
    }

    /// Number of f64 values in the tables (what emitting them as literals costs).
    pub fn table_len(&self) -> usize {
        let axis = |a: &Axis| a.nodes.len() + a.weights.len() + a.panel_integral.len();
        let fam = |f: &Family| f.x.len() + f.x_d.len() + f.y.len() + f.y_d.len();
        axis(&self.x)
            + axis(&self.y)
            + fam(&self.stretch_x)
            + fam(&self.stretch_y)
            + fam(&self.transverse)
            + self.tip.len()
            + 3 * self.stiffness.len()
    }

    /// Checks the table sizes against each other (O(1)).
    ///
    /// # Errors
    /// [`InconsistentTables`] naming the first inconsistent table.
    pub fn check(&self) -> Result<(), InconsistentTables> {
        for (name, axis) in [("x axis", &self.x), ("y axis", &self.y)] {
            let p = axis.per_panel;
            if !((1..=MAX_PER_PANEL).contains(&p)
                && !axis.is_empty()
                && axis.len() % p == 0
                && axis.weights.len() == axis.len()
                && axis.panel_integral.len() == p * p)
            {
                return Err(InconsistentTables(name));
            }
        }
        let (px, py) = (self.x.len(), self.y.len());
        let families = [
            ("stretch_x", &self.stretch_x, false),
            ("stretch_y", &self.stretch_y, false),
            ("transverse", &self.transverse, true),
        ];
        for (name, f, derivatives) in families {
            let nd = |n: usize| if derivatives && !f.is_empty() { n } else { 0 };
            if !(f.x.len() == f.nx * px
                && f.y.len() == f.ny * py
                && f.x_d.len() == nd(f.nx * px)
                && f.y_d.len() == nd(f.ny * py))
            {
                return Err(InconsistentTables(name));
            }
        }
        if self.tip.len() != self.transverse.len() {
            return Err(InconsistentTables("tip"));
        }
        let nd = self.deformation_count();
        if !self
            .stiffness
            .iter()
            .all(|&(r, c, _)| r <= c && (c as usize) < nd)
        {
            return Err(InconsistentTables("stiffness"));
        }
        Ok(())
    }

    /// Length of the scratch buffer the runtime's output evaluation uses.
    pub fn scratch_len(&self) -> usize {
        let (px, py) = (self.x.len(), self.y.len());
        let nx = self
            .stretch_x
            .nx
            .max(self.stretch_y.nx)
            .max(self.transverse.nx);
        // 9 fields on the grid, 2 contractions over y (nx × py each), and the panel rows
        // of the cumulative integral along y ((p + 1) × px).
        9 * px * py + 2 * nx * py + (self.y.per_panel + 1) * px
    }
}

/// A point mass on a panel (docs/physics.md §10b): `mass` kg at `position` = [x, y] m of
/// the undeformed plate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointMass {
    /// m, kg.
    pub mass: f64,
    /// [x_p, y_p], m (0 ≤ x_p ≤ a, 0 ≤ y_p ≤ b).
    pub position: [f64; 2],
}

/// What the tables of one panel of a `[[panel]]` model depend on.
#[derive(Clone, Debug, PartialEq)]
pub struct PanelGridSpec {
    /// The panel's plate and modes, with `hub_radius` its own r0, `hub_inertia` 0 (the
    /// hub is the model's, [`PanelSetTables::hub_inertia`]) and `stiffness` its block of
    /// the strain stiffness over its own coordinates (U has no terms coupling panels).
    pub grid: GridSpec,
    /// The basis of the panel's transverse family.
    pub family: TransverseFamily,
    /// The panel's tip mass, if any.
    pub tip_mass: Option<PointMass>,
}

/// The exact kinematics of a point mass (x_p, y_p) on a panel, from tables at the point
/// itself: the mode values there, and a Gauss rule of its own on each of the two lines
/// the foreshortening integrates along, u1 = s − ½∫₀^{x_p} u3_x² dx along y = y_p and
/// u2 = r − ½∫₀^{y_p} u3_y² dy along x = x_p (no interpolation of the plate's grid).
#[derive(Clone, Debug, PartialEq)]
pub struct PointTables {
    /// m, kg.
    pub mass: f64,
    /// [x_p, y_p], m.
    pub position: [f64; 2],
    /// φ1 at the point, one per stretch_x coordinate.
    pub stretch_x: Vec<f64>,
    /// φ2 at the point, one per stretch_y coordinate.
    pub stretch_y: Vec<f64>,
    /// φ3 at the point, one per transverse coordinate.
    pub transverse: Vec<f64>,
    /// X_i(ξ_p), one per transverse x-index.
    pub x_at: Vec<f64>,
    /// Y_n(η_p), one per transverse y-index.
    pub y_at: Vec<f64>,
    /// Weights (m) of the rule on 0 ≤ x ≤ x_p: ∫₀^{x_p} g dx ≈ Σ_k w_k g(x_k).
    pub line_x_weights: Vec<f64>,
    /// ∂X_i/∂x at that rule's nodes, `nx × len`, i outer.
    pub line_x_d: Vec<f64>,
    /// Weights (m) of the rule on 0 ≤ y ≤ y_p.
    pub line_y_weights: Vec<f64>,
    /// ∂Y_n/∂y at that rule's nodes, `ny × len`, n outer.
    pub line_y_d: Vec<f64>,
}

impl PointTables {
    /// The tables of `mass` on a panel of `spec` (transverse basis `family`); the line
    /// rules are the grid's rules in ξ and in η ([`Axis::resolving`] with `opts`) mapped
    /// onto [0, ξ_p] and [0, η_p].
    pub fn build(
        spec: &GridSpec,
        family: TransverseFamily,
        mass: PointMass,
        opts: GridOptions,
    ) -> PointTables {
        let (a, b) = (spec.length, spec.width);
        let [xp, yp] = mass.position;
        let (xi, eta) = (xp / a, yp / b);
        let (fx, fy) = frequencies_for(spec, family);
        let (tx, ty) = transverse_functions(family);
        let at = |c: [u32; 2], xf: &dyn Fn(u32) -> Fn1, yf: &dyn Fn(u32) -> Fn1| -> Vec<f64> {
            if c[0] == 0 || c[1] == 0 {
                return Vec::new();
            }
            (1..=c[0])
                .flat_map(|i| (1..=c[1]).map(move |n| (i, n)))
                .map(|(i, n)| eval(xf(i), xi) * eval(yf(n), eta))
                .collect()
        };
        let sine = |i| Fn1::Sine { i, d: 0 };
        let free_free = |n| Fn1::FreeFree { n, d: 0 };
        let [nx, ny] = spec.transverse;
        let present = nx > 0 && ny > 0;
        let (nx, ny) = if present { (nx, ny) } else { (0, 0) };
        // A line rule: the grid's rule of that direction on [0, end] (in the
        // non-dimensional coordinate), weights in m (× `scale`, the side).
        let line = |omega: f64, end: f64, scale: f64| -> (Vec<f64>, Vec<f64>) {
            let axis = Axis::resolving(opts.factors * omega, opts);
            let nodes = axis.nodes.iter().map(|s| s * end).collect();
            let weights = axis.weights.iter().map(|w| w * end * scale).collect();
            (nodes, weights)
        };
        let (xn, line_x_weights) = line(fx, xi, a);
        let (yn, line_y_weights) = line(fy, eta, b);
        let line_x_d = (1..=nx)
            .flat_map(|i| xn.iter().map(move |&s| eval(tx(i, 1), s) / a))
            .collect();
        let line_y_d = (1..=ny)
            .flat_map(|n| yn.iter().map(move |&s| eval(ty(n, 1), s) / b))
            .collect();
        PointTables {
            mass: mass.mass,
            position: mass.position,
            stretch_x: at(spec.stretch_x, &sine, &free_free),
            stretch_y: at(spec.stretch_y, &sine, &free_free),
            transverse: at(spec.transverse, &|i| tx(i, 0), &|n| ty(n, 0)),
            x_at: (1..=nx).map(|i| eval(tx(i, 0), xi)).collect(),
            y_at: (1..=ny).map(|n| eval(ty(n, 0), eta)).collect(),
            line_x_weights,
            line_x_d,
            line_y_weights,
            line_y_d,
        }
    }
}

/// The output tables of one panel: its plate's ([`OutputTables`], its own r0, no hub
/// inertia, its block of the stiffness) and its tip mass's.
#[derive(Clone, Debug, PartialEq)]
pub struct PanelTables {
    /// The plate's tables.
    pub plate: OutputTables,
    /// The tip mass's, if any.
    pub point: Option<PointTables>,
}

/// The output tables of a `[[panel]]` model: T and H sum the panels' (each with its tip
/// mass) and the hub's ½ J ω² and J ω; U sums the panels' strain energies. The mount
/// angles do not enter (docs/physics.md §10b: V·V and (R × V)·a2 are the same in a panel's
/// components and the hub's).
#[derive(Clone, Debug, PartialEq)]
pub struct PanelSetTables {
    /// The hub's moment of inertia J, kg m².
    pub hub_inertia: f64,
    /// The panels, in the model's order (their coordinates follow each other in it).
    pub panels: Vec<PanelTables>,
}

impl PanelSetTables {
    /// The tables of a model of the panels `specs` on a hub of inertia `hub_inertia`, on
    /// the grid `opts`.
    pub fn build(hub_inertia: f64, specs: &[PanelGridSpec], opts: GridOptions) -> PanelSetTables {
        let panels = specs
            .iter()
            .map(|p| PanelTables {
                plate: OutputTables::build_for(&p.grid, p.family, opts),
                point: p
                    .tip_mass
                    .map(|m| PointTables::build(&p.grid, p.family, m, opts)),
            })
            .collect();
        PanelSetTables {
            hub_inertia,
            panels,
        }
    }

    /// Number of deformation coordinates, every panel's.
    pub fn deformation_count(&self) -> usize {
        self.panels
            .iter()
            .map(|p| p.plate.deformation_count())
            .sum()
    }

    /// Checks every panel's tables (O(panels)).
    ///
    /// # Errors
    /// [`InconsistentTables`] naming the first inconsistent table.
    pub fn check(&self) -> Result<(), InconsistentTables> {
        if self.panels.is_empty() {
            return Err(InconsistentTables("no panels"));
        }
        for p in &self.panels {
            p.plate.check()?;
            if let Some(pt) = &p.point {
                let (t, sx, sy) = (&p.plate.transverse, &p.plate.stretch_x, &p.plate.stretch_y);
                if !(pt.stretch_x.len() == sx.len()
                    && pt.stretch_y.len() == sy.len()
                    && pt.transverse.len() == t.len()
                    && pt.x_at.len() == t.nx
                    && pt.y_at.len() == t.ny
                    && pt.line_x_d.len() == t.nx * pt.line_x_weights.len()
                    && pt.line_y_d.len() == t.ny * pt.line_y_weights.len())
                {
                    return Err(InconsistentTables("point mass"));
                }
            }
        }
        Ok(())
    }

    /// Length of the scratch buffer the runtime's output evaluation uses (the largest
    /// panel's, with room for a point mass's line contractions).
    pub fn scratch_len(&self) -> usize {
        self.panels
            .iter()
            .map(|p| {
                let t = &p.plate.transverse;
                p.plate.scratch_len().max(2 * (t.nx + t.ny))
            })
            .max()
            .unwrap_or(0)
    }
}

/// The output tables of a model whose outputs are evaluated by quadrature: one plate
/// (the `[plate]` form) or several panels.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelTables {
    /// A `[plate]` model (boxed: its tables are the larger struct).
    Plate(Box<OutputTables>),
    /// A `[[panel]]` model.
    Panels(PanelSetTables),
}

impl ModelTables {
    /// Number of deformation coordinates.
    pub fn deformation_count(&self) -> usize {
        match self {
            ModelTables::Plate(t) => t.deformation_count(),
            ModelTables::Panels(t) => t.deformation_count(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> GridSpec {
        GridSpec {
            length: 1.0,
            width: 0.5,
            hub_radius: 0.0,
            areal_density: 7.5,
            hub_inertia: 0.0,
            stretch_x: [2, 1],
            stretch_y: [1, 1],
            transverse: [3, 2],
            stiffness: Cow::Borrowed(&[(0, 0, 1.0)]),
        }
    }

    #[test]
    fn built_tables_are_consistent_and_weights_sum_to_one() {
        let t = OutputTables::build(&spec(), GridOptions::default());
        assert_eq!(t.check(), Ok(()));
        assert_eq!(t.deformation_count(), 2 + 1 + 6);
        for a in [&t.x, &t.y] {
            let s: f64 = a.weights.iter().sum();
            assert!((s - 1.0).abs() < 1e-14, "{s}");
        }
        // η has only F_1, F_2 (polynomials): one panel of POLY_POINTS points.
        assert_eq!(t.y.len(), POLY_POINTS);
        // The tip of C_m is ±2 and F_1(½) = 1, F_2(½) = 0.
        assert!((t.tip[0].abs() - 2.0).abs() < 1e-12 && t.tip[1] == 0.0);
    }

    #[test]
    fn inconsistent_tables_are_named() {
        let mut t = OutputTables::build(&spec(), GridOptions::default());
        t.tip = Cow::Owned(vec![0.0]);
        assert_eq!(t.check(), Err(InconsistentTables("tip")));
    }
}
