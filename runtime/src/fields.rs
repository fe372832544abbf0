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
//! The hot path does not allocate: [`outputs`] keeps its scratch in a thread-local buffer
//! that grows once; [`outputs_with_scratch`] takes the buffer from the caller.

use std::cell::RefCell;

use crate::model::Outputs;

pub use kanegen_core::grid::{
    Axis, Family, GridOptions, GridSpec, MAX_PER_PANEL, OutputTables, Values,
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
    thread_local! {
        static SCRATCH: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
    }
    SCRATCH.with(|s| match s.try_borrow_mut() {
        Ok(mut buf) => outputs_with_scratch(tables, &mut buf, omega, theta, q_def, u_def),
        // Re-entered on the same thread (cannot happen through this module): use a
        // buffer of its own rather than fail.
        Err(_) => outputs_with_scratch(tables, &mut Vec::new(), omega, theta, q_def, u_def),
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
    let mass_scale = tables.areal_density * a * b;
    let j_hub = tables.hub_inertia;

    let mut strain = 0.0;
    for &(r, c, k) in tables.stiffness.iter() {
        let (r, c) = (r as usize, c as usize);
        let f = if r == c { 0.5 } else { 1.0 };
        strain += f * k * q_def[r] * q_def[c];
    }
    let tip = tables.tip.iter().zip(qtr).map(|(c, q)| c * q).sum();

    Outputs {
        omega,
        theta,
        tip,
        energy: 0.5 * j_hub * omega * omega + 0.5 * mass_scale * t_sum + strain,
        momentum: j_hub * omega + mass_scale * h_sum,
    }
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
