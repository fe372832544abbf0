//! Outputs (tip deflection, energy, angular momentum) evaluated at run time by
//! quadrature over the plate from static tables (docs/physics.md §2, §5, §6).
//!
//! The symbolic energy of a model expands (Σ H1_kl q_k u_l)² into O(N⁴) terms for N
//! transverse modes. Large models instead emit an [`OutputTables`] (built by
//! `kanegen_core::grid`, emitted by the generator or rebuilt once at run time) and call [`outputs`], which costs O(P·(nx + p)) per call
//! for P quadrature points, nx transverse x-indices and p points per panel:
//!
//! 1. the fields s, ṡ, ṙ, u3, u̇3, ∂u3/∂x, ∂u̇3/∂x, ∂u3/∂y, ∂u̇3/∂y at every point of a
//!    tensor grid, by separable contraction (every mode is X_i(ξ) Y_n(η): first over the
//!    y-index at the η nodes, then over the x-index at the ξ nodes);
//! 2. the foreshortening integrals ∫₀ˣ u3_x², ∫₀ˣ u3_x u̇3_x and ∫₀ʸ u3_y u̇3_y along the grid
//!    lines, with a composite Gauss–Legendre rule: full panels below by their weights, the
//!    partial panel by its spectral integration matrix;
//! 3. R = (r0 + x + u1, y + u2, u3), V = (Ṙ1 + ω R3, Ṙ2, Ṙ3 − ω R1) with the exact
//!    kinematics u1 = s − ½∫₀ˣ u3_x², u̇1 = ṡ − ∫₀ˣ u3_x u̇3_x, u̇2 = ṙ − ∫₀ʸ u3_y u̇3_y,
//!    then T = ½ J ω² + ½ ∫∫ ρ V·V dA and H = J ω + ∫∫ ρ (R3 V1 − R1 V3) dA by the quadrature
//!    and U = ½ qᵀ K q from the strain stiffness K (exact: the derivation's own quadratic
//!    form).
//!
//! A `[[panel]]` model ([`PanelSetTables`], [`panel_outputs`]) sums these over its panels,
//! each with its own tables, adds each tip mass's ½ m V·V and m (R3 V1 − R1 V3) with the
//! same exact kinematics at its point (its line integrals by Gauss rules of their own,
//! [`PointTables`]) and the hub's ½ J ω² and J ω (docs/physics.md §10b).
//!
//! The hot path does not allocate: [`outputs`] keeps its scratch in a thread-local buffer
//! that grows once; [`outputs_with_scratch`] takes the buffer from the caller.

use std::cell::RefCell;

use crate::model::Outputs;

pub use kanegen_core::grid::{
    Axis, Family, GridOptions, GridSpec, MAX_PER_PANEL, ModelTables, OutputTables, PanelGridSpec,
    PanelSetTables, PanelTables, PointMass, PointTables, Values,
};

/// The output tables of `spec` on the default grid: what the generator would have
/// emitted, rebuilt from the few numbers a large generated model carries (call it once
/// per model and process; generated code keeps the result in a `LazyLock`).
pub fn build_tables(spec: &GridSpec) -> OutputTables {
    OutputTables::build(spec, GridOptions::default())
}

/// [`build_tables`] for a model whose transverse family is in the basis `family`
/// (`[modes] transverse_family`; [`build_tables`] is the beam family).
pub fn build_tables_for(spec: &GridSpec, family: kanegen_core::TransverseFamily) -> OutputTables {
    OutputTables::build_for(spec, family, GridOptions::default())
}

/// Hub state and the quantities of docs/physics.md §6 at one state, allocation-free after the
/// first call on a thread. Cost O(P·(nx + p) + N·P_y) for P = P_x·P_y points, nx
/// x-indices, p points per panel and N modes.
///
/// `omega`, `theta`: hub rate and angle (reported as given); `q_def`, `u_def`: deformation
/// coordinates and speeds in the model's order (stretch_x, stretch_y, transverse).
///
/// # Panics
/// If `q_def` or `u_def` does not have [`OutputTables::deformation_count`] entries, or
/// the tables are inconsistent ([`OutputTables::check`]).
pub fn outputs(
    tables: &OutputTables,
    omega: f64,
    theta: f64,
    q_def: &[f64],
    u_def: &[f64],
) -> Outputs {
    with_thread_scratch(|buf| outputs_with_scratch(tables, buf, omega, theta, q_def, u_def))
}

/// `f` with this thread's scratch buffer (grown by the callee once, then reused: the hot
/// path does not allocate).
fn with_thread_scratch<R>(f: impl FnOnce(&mut Vec<f64>) -> R) -> R {
    thread_local! {
        static SCRATCH: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
    }
    SCRATCH.with(|s| match s.try_borrow_mut() {
        Ok(mut buf) => f(&mut buf),
        // Re-entered on the same thread (cannot happen through this module): use a
        // buffer of its own rather than fail.
        Err(_) => f(&mut Vec::new()),
    })
}

/// [`outputs`] with a caller-owned scratch buffer (grown to
/// [`OutputTables::scratch_len`] when shorter; never shrunk).
///
/// # Panics
/// As [`outputs`].
pub fn outputs_with_scratch(
    tables: &OutputTables,
    scratch: &mut Vec<f64>,
    omega: f64,
    theta: f64,
    q_def: &[f64],
    u_def: &[f64],
) -> Outputs {
    if let Err(e) = tables.check() {
        // Generated tables are consistent by construction; a hand-built table is not.
        panic!("{e}");
    }
    let nd = tables.deformation_count();
    assert_eq!(
        q_def.len(),
        nd,
        "q_def: expected {nd} deformation coordinates"
    );
    assert_eq!(u_def.len(), nd, "u_def: expected {nd} deformation speeds");
    let need = tables.scratch_len();
    if scratch.len() < need {
        scratch.resize(need, 0.0);
    }
    let (t_sum, h_sum) = kinetic_sums(tables, scratch, omega, q_def, u_def);
    let (a, b) = (tables.length, tables.width);
    let mass_scale = tables.areal_density * a * b;
    let j_hub = tables.hub_inertia;

    let strain = strain_energy(tables, q_def);
    let tip = tip_deflection(tables, q_def);

    Outputs {
        omega,
        theta,
        tip,
        energy: 0.5 * j_hub * omega * omega + 0.5 * mass_scale * t_sum + strain,
        momentum: j_hub * omega + mass_scale * h_sum,
    }
}

/// The outputs of a `[[panel]]` model (docs/physics.md §10b) at one state: T and H sum
/// every panel's quadrature and its tip mass's point term, and the hub's ½ J ω² and J ω;
/// U sums the panels' strain energies; the tip is the first panel's. Allocation-free
/// after the first call on a thread, as [`outputs`].
///
/// `q_def`, `u_def`: every panel's deformation coordinates and speeds, panel after panel
/// in the model's order.
///
/// # Panics
/// If `q_def` or `u_def` does not have [`PanelSetTables::deformation_count`] entries, or
/// the tables are inconsistent ([`PanelSetTables::check`]).
pub fn panel_outputs(
    tables: &PanelSetTables,
    omega: f64,
    theta: f64,
    q_def: &[f64],
    u_def: &[f64],
) -> Outputs {
    with_thread_scratch(|buf| panel_outputs_with_scratch(tables, buf, omega, theta, q_def, u_def))
}

/// [`panel_outputs`] with a caller-owned scratch buffer (grown to
/// [`PanelSetTables::scratch_len`] when shorter; never shrunk).
///
/// # Panics
/// As [`panel_outputs`].
pub fn panel_outputs_with_scratch(
    tables: &PanelSetTables,
    scratch: &mut Vec<f64>,
    omega: f64,
    theta: f64,
    q_def: &[f64],
    u_def: &[f64],
) -> Outputs {
    if let Err(e) = tables.check() {
        panic!("{e}");
    }
    let nd = tables.deformation_count();
    assert_eq!(
        q_def.len(),
        nd,
        "q_def: expected {nd} deformation coordinates"
    );
    assert_eq!(u_def.len(), nd, "u_def: expected {nd} deformation speeds");
    let need = tables.scratch_len();
    if scratch.len() < need {
        scratch.resize(need, 0.0);
    }
    let j_hub = tables.hub_inertia;
    let mut kinetic = 0.5 * j_hub * omega * omega;
    let mut momentum = j_hub * omega;
    let mut strain = 0.0;
    let mut tip = 0.0;
    let mut start = 0;
    for (k, panel) in tables.panels.iter().enumerate() {
        let plate = &panel.plate;
        let range = start..start + plate.deformation_count();
        start = range.end;
        let (q, u) = (&q_def[range.clone()], &u_def[range]);
        let (t_sum, h_sum) = kinetic_sums(plate, scratch, omega, q, u);
        let mass_scale = plate.areal_density * plate.length * plate.width;
        kinetic += 0.5 * mass_scale * t_sum;
        momentum += mass_scale * h_sum;
        if let Some(point) = &panel.point {
            let (t, h) = point_terms(plate, point, scratch, omega, q, u);
            kinetic += t;
            momentum += h;
        }
        strain += strain_energy(plate, q);
        if k == 0 {
            tip = tip_deflection(plate, q);
        }
    }
    Outputs {
        omega,
        theta,
        tip,
        energy: kinetic + strain,
        momentum,
    }
}

/// The outputs of a model from its tables, a `[plate]`'s ([`outputs`]) or a `[[panel]]`
/// model's ([`panel_outputs`]).
///
/// # Panics
/// As those.
pub fn model_outputs(
    tables: &ModelTables,
    omega: f64,
    theta: f64,
    q_def: &[f64],
    u_def: &[f64],
) -> Outputs {
    match tables {
        ModelTables::Plate(t) => outputs(t, omega, theta, q_def, u_def),
        ModelTables::Panels(t) => panel_outputs(t, omega, theta, q_def, u_def),
    }
}

/// The output tables of a `[[panel]]` model on the default grid, built from the few
/// numbers of its panels (what its generated code does once, on first use).
pub fn build_panel_tables(hub_inertia: f64, panels: &[PanelGridSpec]) -> PanelSetTables {
    PanelSetTables::build(hub_inertia, panels, GridOptions::default())
}

/// ½ m V·V and m (R3 V1 − R1 V3) of a point mass at (x_p, y_p) with the exact kinematics
/// the plate's quadrature uses there: R = (r0 + x_p + s − ½∫₀^{x_p} u3_x² dx, ·, u3),
/// Ṙ1 = ṡ − ∫₀^{x_p} u3_x u̇3_x dx along y = y_p, Ṙ2 = ṙ − ∫₀^{y_p} u3_y u̇3_y dy along
/// x = x_p, the line integrals by the point's own Gauss rules; `scratch` holds at least
/// 2 (nx + ny) values.
fn point_terms(
    plate: &OutputTables,
    point: &PointTables,
    scratch: &mut [f64],
    omega: f64,
    q: &[f64],
    u: &[f64],
) -> (f64, f64) {
    let (nsx, nsy) = (plate.stretch_x.len(), plate.stretch_y.len());
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let s = dot(&point.stretch_x, &q[..nsx]);
    let sd = dot(&point.stretch_x, &u[..nsx]);
    let rd = dot(&point.stretch_y, &u[nsx..nsx + nsy]);
    let (qt, ut) = (&q[nsx + nsy..], &u[nsx + nsy..]);
    let (w, wd) = (dot(&point.transverse, qt), dot(&point.transverse, ut));
    let (mut fx, mut fxd, mut fyd) = (0.0, 0.0, 0.0);
    let t = &plate.transverse;
    if !t.is_empty() {
        let (nx, ny) = (t.nx, t.ny);
        let (zx, rest) = scratch.split_at_mut(nx);
        let (zxd, rest) = rest.split_at_mut(nx);
        let (zy, rest) = rest.split_at_mut(ny);
        let zyd = &mut rest[..ny];
        // Along y = y_p: u3_x = Σ_i X_i'(x)/a Σ_n Y_n(η_p) q_in; along x = x_p:
        // u3_y = Σ_n Y_n'(y)/b Σ_i X_i(ξ_p) q_in.
        zy.fill(0.0);
        zyd.fill(0.0);
        for i in 0..nx {
            let (mut a, mut ad) = (0.0, 0.0);
            for n in 0..ny {
                let k = i * ny + n;
                a += point.y_at[n] * qt[k];
                ad += point.y_at[n] * ut[k];
                zy[n] += point.x_at[i] * qt[k];
                zyd[n] += point.x_at[i] * ut[k];
            }
            zx[i] = a;
            zxd[i] = ad;
        }
        let lx = point.line_x_weights.len();
        for (k, wk) in point.line_x_weights.iter().enumerate() {
            let (mut g, mut gd) = (0.0, 0.0);
            for i in 0..nx {
                let d = point.line_x_d[i * lx + k];
                g += d * zx[i];
                gd += d * zxd[i];
            }
            fx += wk * g * g;
            fxd += wk * g * gd;
        }
        let ly = point.line_y_weights.len();
        for (k, wk) in point.line_y_weights.iter().enumerate() {
            let (mut g, mut gd) = (0.0, 0.0);
            for n in 0..ny {
                let d = point.line_y_d[n * ly + k];
                g += d * zy[n];
                gd += d * zyd[n];
            }
            fyd += wk * g * gd;
        }
    }
    let r1 = plate.hub_radius + point.position[0] + s - 0.5 * fx;
    let r1d = sd - fxd;
    let r2d = rd - fyd;
    let v1 = r1d + omega * w;
    let v3 = wd - omega * r1;
    let m = point.mass;
    (
        0.5 * m * (v1 * v1 + r2d * r2d + v3 * v3),
        m * (w * v1 - r1 * v3),
    )
}

/// ∫∫ V·V dA and ∫∫ (R3 V1 − R1 V3) dA over the plate of `tables`, each divided by a b
/// (steps 1–3 of the module's summary); `scratch` holds at least
/// [`OutputTables::scratch_len`] values.
fn kinetic_sums(
    tables: &OutputTables,
    scratch: &mut [f64],
    omega: f64,
    q_def: &[f64],
    u_def: &[f64],
) -> (f64, f64) {
    let (px, py) = (tables.x.len(), tables.y.len());
    let p = px * py;
    let (nsx, nsy) = (tables.stretch_x.len(), tables.stretch_y.len());
    let (qsx, rest) = q_def.split_at(nsx);
    // r itself does not enter T or H (only ṙ does).
    let (_, qtr) = rest.split_at(nsy);
    let (usx, rest) = u_def.split_at(nsx);
    let (usy, utr) = rest.split_at(nsy);

    let (fields, rest) = scratch.split_at_mut(9 * p);
    let (s, fields) = fields.split_at_mut(p);
    let (sd, fields) = fields.split_at_mut(p);
    let (rd, fields) = fields.split_at_mut(p);
    let (w, fields) = fields.split_at_mut(p);
    let (wd, fields) = fields.split_at_mut(p);
    let (wx, fields) = fields.split_at_mut(p);
    let (wdx, fields) = fields.split_at_mut(p);
    let (wy, wdy) = fields.split_at_mut(p);
    let nxm = tables
        .stretch_x
        .nx
        .max(tables.stretch_y.nx)
        .max(tables.transverse.nx);
    let (z0, rest) = rest.split_at_mut(nxm * py);
    let (z1, rest) = rest.split_at_mut(nxm * py);
    let panel_rows = &mut rest[..(tables.y.per_panel + 1) * px];

    // 1. Fields on the grid (index j·px + i: η outer, ξ inner).
    let sx = &tables.stretch_x;
    if sx.is_empty() {
        s.fill(0.0);
        sd.fill(0.0);
    } else {
        contract_y(&sx.y, sx.nx, sx.ny, py, qsx, z0);
        contract_x(&sx.x, sx.nx, px, py, z0, s);
        contract_y(&sx.y, sx.nx, sx.ny, py, usx, z0);
        contract_x(&sx.x, sx.nx, px, py, z0, sd);
    }
    let sy = &tables.stretch_y;
    if sy.is_empty() {
        rd.fill(0.0);
    } else {
        contract_y(&sy.y, sy.nx, sy.ny, py, usy, z0);
        contract_x(&sy.x, sy.nx, px, py, z0, rd);
    }
    let tr = &tables.transverse;
    if tr.is_empty() {
        for f in [&mut *w, &mut *wd, &mut *wx, &mut *wdx, &mut *wy, &mut *wdy] {
            f.fill(0.0);
        }
    } else {
        for (c, val, dx, dy) in [
            (qtr, &mut *w, &mut *wx, &mut *wy),
            (utr, &mut *wd, &mut *wdx, &mut *wdy),
        ] {
            contract_y(&tr.y, tr.nx, tr.ny, py, c, z0);
            contract_y(&tr.y_d, tr.nx, tr.ny, py, c, z1);
            contract_x3(tr, px, py, z0, z1, [val, dx, dy]);
        }
    }

    // 2. Foreshortening integrands, then their cumulative integrals (in place):
    //    wx ← ∫₀^ξ u3_x² dξ, wdx ← ∫₀^ξ u3_x u̇3_x dξ, wy ← ∫₀^η u3_y u̇3_y dη.
    for (c, d) in wy.iter_mut().zip(&*wdy) {
        *c *= *d;
    }
    for (lx, ldx) in wx.chunks_exact_mut(px).zip(wdx.chunks_exact_mut(px)) {
        cumulative_foreshortening(&tables.x, lx, ldx);
    }
    cumulative_rows(&tables.y, px, wy, panel_rows);

    // 3. Kinematics and the quadrature.
    let (a, b) = (tables.length, tables.width);
    let (mut t_sum, mut h_sum) = (0.0, 0.0);
    for j in 0..py {
        let (mut t_row, mut h_row) = (0.0, 0.0);
        for i in 0..px {
            let k = j * px + i;
            let x = a * tables.x.nodes[i];
            let r1 = tables.hub_radius + x + s[k] - 0.5 * a * wx[k];
            let r1d = sd[k] - a * wdx[k];
            let r2d = rd[k] - b * wy[k];
            let (r3, r3d) = (w[k], wd[k]);
            let v1 = r1d + omega * r3;
            let v3 = r3d - omega * r1;
            let wt = tables.x.weights[i];
            t_row += wt * (v1 * v1 + r2d * r2d + v3 * v3);
            h_row += wt * (r3 * v1 - r1 * v3);
        }
        t_sum += tables.y.weights[j] * t_row;
        h_sum += tables.y.weights[j] * h_row;
    }
    (t_sum, h_sum)
}

/// U = ½ qᵀ K q from the strain stiffness of `tables`.
fn strain_energy(tables: &OutputTables, q_def: &[f64]) -> f64 {
    let mut strain = 0.0;
    for &(r, c, k) in tables.stiffness.iter() {
        let (r, c) = (r as usize, c as usize);
        let f = if r == c { 0.5 } else { 1.0 };
        strain += f * k * q_def[r] * q_def[c];
    }
    strain
}

/// u3(a, b/2) of the plate of `tables`.
fn tip_deflection(tables: &OutputTables, q_def: &[f64]) -> f64 {
    let qtr = &q_def[q_def.len() - tables.transverse.len()..];
    tables.tip.iter().zip(qtr).map(|(c, q)| c * q).sum()
}

/// z[m·py + j] = Σ_n Y_n(η_j) c[m·ny + n].
fn contract_y(yt: &[f64], nx: usize, ny: usize, py: usize, c: &[f64], z: &mut [f64]) {
    for m in 0..nx {
        let zm = &mut z[m * py..(m + 1) * py];
        zm.fill(0.0);
        for n in 0..ny {
            let cmn = c[m * ny + n];
            if cmn == 0.0 {
                continue;
            }
            for (zj, yj) in zm.iter_mut().zip(&yt[n * py..(n + 1) * py]) {
                *zj += cmn * yj;
            }
        }
    }
}

/// out[j·px + i] = Σ_m X_m(ξ_i) z[m·py + j].
fn contract_x(xt: &[f64], nx: usize, px: usize, py: usize, z: &[f64], out: &mut [f64]) {
    for j in 0..py {
        let row = &mut out[j * px..(j + 1) * px];
        row.fill(0.0);
        for m in 0..nx {
            let zm = z[m * py + j];
            if zm == 0.0 {
                continue;
            }
            for (o, xm) in row.iter_mut().zip(&xt[m * px..(m + 1) * px]) {
                *o += zm * xm;
            }
        }
    }
}

/// In place along one line of the ξ grid: (u3_x, u̇3_x) at the nodes →
/// (∫₀^ξ u3_x² dξ, ∫₀^ξ u3_x u̇3_x dξ).
fn cumulative_foreshortening(axis: &Axis, gx: &mut [f64], gdx: &mut [f64]) {
    let p = axis.per_panel;
    assert!((1..=MAX_PER_PANEL).contains(&p), "invalid panel size {p}");
    let mut sq = [0.0f64; MAX_PER_PANEL];
    let mut mixed = [0.0f64; MAX_PER_PANEL];
    let (mut base_sq, mut base_mixed) = (0.0, 0.0);
    let panels = gx
        .chunks_exact_mut(p)
        .zip(gdx.chunks_exact_mut(p))
        .zip(axis.weights.chunks_exact(p));
    for ((cx, cdx), w) in panels {
        let (mut full_sq, mut full_mixed) = (0.0, 0.0);
        for k in 0..p {
            sq[k] = cx[k] * cx[k];
            mixed[k] = cx[k] * cdx[k];
            full_sq += w[k] * sq[k];
            full_mixed += w[k] * mixed[k];
        }
        cx.fill(base_sq);
        cdx.fill(base_mixed);
        // Column by column (axpy over the panel's nodes) so the loops vectorise.
        for (k, col) in axis.panel_integral.chunks_exact(p).enumerate() {
            let (a, b) = (sq[k], mixed[k]);
            for ((ox, odx), s) in cx.iter_mut().zip(cdx.iter_mut()).zip(col) {
                *ox += s * a;
                *odx += s * b;
            }
        }
        base_sq += full_sq;
        base_mixed += full_mixed;
    }
}

/// The transverse fields at the grid: `[u3, ∂u3/∂x, ∂u3/∂y]` from z0 (contraction with
/// Y_n) and z1 (with ∂Y_n/∂y), in one pass over the x-index.
fn contract_x3(tr: &Family, px: usize, py: usize, z0: &[f64], z1: &[f64], out: [&mut [f64]; 3]) {
    let [val, dx, dy] = out;
    for j in 0..py {
        let range = j * px..(j + 1) * px;
        let (rv, rdx, rdy) = (
            &mut val[range.clone()],
            &mut dx[range.clone()],
            &mut dy[range],
        );
        rv.fill(0.0);
        rdx.fill(0.0);
        rdy.fill(0.0);
        for m in 0..tr.nx {
            let (a, b) = (z0[m * py + j], z1[m * py + j]);
            let x0 = &tr.x[m * px..(m + 1) * px];
            let x1 = &tr.x_d[m * px..(m + 1) * px];
            for i in 0..px {
                rv[i] += a * x0[i];
                rdx[i] += a * x1[i];
                rdy[i] += b * x0[i];
            }
        }
    }
}

/// In place along η for every ξ column at once: rows of `px` values (row j = η node j) →
/// ∫₀^{η_j} g. `buf` holds (p + 1) rows.
fn cumulative_rows(axis: &Axis, px: usize, g: &mut [f64], buf: &mut [f64]) {
    let p = axis.per_panel;
    assert!((1..=MAX_PER_PANEL).contains(&p), "invalid panel size {p}");
    let (rows, base) = buf.split_at_mut(p * px);
    let base = &mut base[..px];
    base.fill(0.0);
    for (chunk, w) in g.chunks_exact_mut(p * px).zip(axis.weights.chunks_exact(p)) {
        rows.copy_from_slice(chunk);
        for (l, out) in chunk.chunks_exact_mut(px).enumerate() {
            out.copy_from_slice(base);
            for (k, src) in rows.chunks_exact(px).enumerate() {
                let c = axis.panel_integral[k * p + l];
                for (o, v) in out.iter_mut().zip(src) {
                    *o += c * v;
                }
            }
        }
        for (k, src) in rows.chunks_exact(px).enumerate() {
            for (b, v) in base.iter_mut().zip(src) {
                *b += w[k] * v;
            }
        }
    }
}
