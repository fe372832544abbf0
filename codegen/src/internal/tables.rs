//! Table-driven outputs: emission of the output tables (built by
//! [`kanegen_core::grid`]) from which `kanegen_runtime::fields::outputs` evaluates tip
//! deflection, energy and momentum by quadrature at run time.
//!
//! The symbolic energy of [`super::kane`] expands (Σ H1_kl q_k u_l)² into O(N⁴) terms for
//! N transverse modes; above a size threshold a model emits these tables instead
//! ([`emit_table_outputs`]) and its outputs cost O(P·(nx + p)) per call (P points, nx
//! transverse x-indices, p points per panel). The grid and why it is sized as it is are
//! documented in [`kanegen_core::grid`]. A `[[panel]]` model emits one
//! [`PanelGridSpec`] per panel ([`panel_grid_specs`]) and evaluates them with
//! `kanegen_runtime::fields::panel_outputs` (docs/physics.md §10b).

use std::collections::BTreeMap;

use proc_macro2::{Literal, TokenStream};
use quote::quote;

use kanegen_core::grid::{
    GridOptions, GridSpec, ModelTables, OutputTables, PanelGridSpec, PanelSetTables, PointMass,
};

use super::expr::Sym;
use super::kane::EquationsOfMotion;
use super::tokens::float;
use crate::model::ModelSpec;

/// The strain stiffness K = ∂²U/∂q∂q over the deformation coordinates, upper triangle.
///
/// # Panics
/// If the strain energy is not a quadratic form in the deformation coordinates.
pub fn strain_stiffness(eom: &EquationsOfMotion) -> Vec<(u32, u32, f64)> {
    let off = usize::from(eom.free_hub);
    let index: BTreeMap<Sym, u32> = eom.q[off..]
        .iter()
        .enumerate()
        .map(|(k, &s)| (s, k as u32))
        .collect();
    let coord = |s: Sym| {
        *index
            .get(&s)
            .expect("strain energy depends on deformation coordinates only")
    };
    let mut k: BTreeMap<(u32, u32), f64> = BTreeMap::new();
    for (m, &c) in &eom.strain_energy.terms {
        let (key, v) = match m.as_slice() {
            [(s, 2)] => ((coord(*s), coord(*s)), 2.0 * c),
            [(s1, 1), (s2, 1)] => {
                let (r, s) = (coord(*s1), coord(*s2));
                ((r.min(s), r.max(s)), c)
            }
            _ => panic!("strain energy is not a quadratic form: monomial {m:?}"),
        };
        *k.entry(key).or_insert(0.0) += v;
    }
    k.into_iter()
        .filter(|&(_, v)| v != 0.0)
        .map(|((r, s), v)| (r, s, v))
        .collect()
}

/// What the output tables of a model depend on, with its strain stiffness.
pub fn grid_spec(spec: &ModelSpec, stiffness: Vec<(u32, u32, f64)>) -> GridSpec {
    GridSpec {
        length: spec.plate.length,
        width: spec.plate.width,
        hub_radius: spec.hub.radius,
        areal_density: spec.plate.areal_density,
        hub_inertia: spec.hub.inertia,
        stretch_x: spec.modes.stretch_x,
        stretch_y: spec.modes.stretch_y,
        transverse: spec.modes.transverse,
        stiffness: stiffness.into(),
    }
}

/// The tables of a `[plate]` model on the grid `opts`.
pub fn output_tables(spec: &ModelSpec, eom: &EquationsOfMotion, opts: GridOptions) -> OutputTables {
    let grid = grid_spec(spec, strain_stiffness(eom));
    OutputTables::build_for(&grid, spec.modes.transverse_family, opts)
}

/// What each panel's tables depend on (docs/physics.md §10b): its plate, r0, modes, tip
/// mass and its block of the strain stiffness `stiffness` (renumbered to the panel's own
/// coordinates), in the model's order. A `[plate]` model is one panel without a tip mass.
///
/// # Panics
/// If the stiffness couples two panels (each panel's strain energy is its own).
pub fn panel_grid_specs(spec: &ModelSpec, stiffness: &[(u32, u32, f64)]) -> Vec<PanelGridSpec> {
    let mut start = 0u32;
    spec.panel_list()
        .iter()
        .map(|p| {
            let len = p.dof() as u32;
            let range = start..start + len;
            let block: Vec<(u32, u32, f64)> = stiffness
                .iter()
                .filter(|&&(r, _, _)| range.contains(&r))
                .map(|&(r, c, v)| {
                    assert!(
                        range.contains(&c),
                        "strain stiffness couples panels at ({r}, {c})"
                    );
                    (r - start, c - start, v)
                })
                .collect();
            start = range.end;
            PanelGridSpec {
                grid: GridSpec {
                    length: p.plate.length,
                    width: p.plate.width,
                    hub_radius: p.radius,
                    areal_density: p.plate.areal_density,
                    hub_inertia: 0.0,
                    stretch_x: p.modes.stretch_x,
                    stretch_y: p.modes.stretch_y,
                    transverse: p.modes.transverse,
                    stiffness: block.into(),
                },
                family: p.modes.transverse_family,
                tip_mass: p.tip_mass.map(|t| PointMass {
                    mass: t.mass,
                    position: t.position,
                }),
            }
        })
        .collect()
}

/// The tables of a `[[panel]]` model on the grid `opts`.
pub fn panel_output_tables(
    spec: &ModelSpec,
    eom: &EquationsOfMotion,
    opts: GridOptions,
) -> PanelSetTables {
    let panels = panel_grid_specs(spec, &strain_stiffness(eom));
    PanelSetTables::build(spec.hub.inertia, &panels, opts)
}

/// The tables of a model whose outputs the plan evaluates by quadrature: a `[plate]`'s
/// ([`output_tables`]) or a `[[panel]]` model's ([`panel_output_tables`]).
pub fn model_tables(spec: &ModelSpec, eom: &EquationsOfMotion, opts: GridOptions) -> ModelTables {
    if spec.panels.is_empty() {
        ModelTables::Plate(Box::new(output_tables(spec, eom, opts)))
    } else {
        ModelTables::Panels(panel_output_tables(spec, eom, opts))
    }
}

/// The generated pieces of table-driven outputs.
pub struct TableOutputTokens {
    /// Module-level items: the `static`s and `OUTPUT_TABLES`
    /// (a `kanegen_runtime::fields::OutputTables`).
    pub items: TokenStream,
    /// The `fn outputs(&self, hub, q, u) -> kanegen_runtime::Outputs` of the
    /// `impl kanegen_runtime::Model`.
    pub method: TokenStream,
}

/// The `(u32, u32, f64)` entries of a stiffness literal.
fn stiffness_entries(k: &[(u32, u32, f64)]) -> Vec<TokenStream> {
    k.iter()
        .map(|&(r, c, v)| {
            let (r, c, v) = (Literal::u32_suffixed(r), Literal::u32_suffixed(c), float(v));
            quote!((#r, #c, #v))
        })
        .collect()
}

/// Table-driven outputs of a model, on the default grid: the tables are built once, on
/// first use, from the few numbers of a [`GridSpec`] (`kanegen_runtime::fields`, the same
/// builder the generator uses, so they are the tables the generator would compute), which
/// keeps them out of the generated file: a [6, 2] model's tables hold 12k values, a [100, 1]
/// model's 308k.
///
/// A `[[panel]]` model emits one [`PanelGridSpec`] per panel and calls
/// `kanegen_runtime::fields::panel_outputs`.
pub fn emit_table_outputs(spec: &ModelSpec, eom: &EquationsOfMotion) -> TableOutputTokens {
    if !spec.panels.is_empty() {
        let panels = panel_grid_specs(spec, &strain_stiffness(eom));
        return TableOutputTokens {
            items: emit_panel_specs(spec.hub.inertia, &panels),
            method: outputs_method(eom, quote!(kanegen_runtime::fields::panel_outputs)),
        };
    }
    let grid = grid_spec(spec, strain_stiffness(eom));
    TableOutputTokens {
        items: emit_grid_spec(&grid, spec.modes.transverse_family),
        method: outputs_method(eom, quote!(kanegen_runtime::fields::outputs)),
    }
}

/// `OUTPUT_TABLES` of a `[[panel]]` model: a `LazyLock` building every panel's tables on
/// first use from its [`PanelGridSpec`] (its stiffness block one entry of
/// `OUTPUT_STIFFNESS`).
fn emit_panel_specs(hub_inertia: f64, panels: &[PanelGridSpec]) -> TokenStream {
    let np = Literal::usize_unsuffixed(panels.len());
    let blocks = panels.iter().map(|p| {
        let entries = stiffness_entries(&p.grid.stiffness);
        quote!(&[#(#entries),*])
    });
    let specs = panels.iter().enumerate().map(|(k, p)| {
        let k = Literal::usize_unsuffixed(k);
        let grid = grid_spec_tokens(&p.grid, quote!(OUTPUT_STIFFNESS[#k]));
        let family = match p.family {
            kanegen_core::TransverseFamily::Beam => quote!(kanegen_runtime::TransverseFamily::Beam),
            kanegen_core::TransverseFamily::Polynomial => {
                quote!(kanegen_runtime::TransverseFamily::Polynomial)
            }
        };
        let tip = match p.tip_mass {
            None => quote!(None),
            Some(m) => {
                let (mass, x, y) = (float(m.mass), float(m.position[0]), float(m.position[1]));
                quote!(Some(kanegen_runtime::fields::PointMass { mass: #mass, position: [#x, #y] }))
            }
        };
        quote! {
            kanegen_runtime::fields::PanelGridSpec {
                grid: #grid,
                family: #family,
                tip_mass: #tip,
            }
        }
    });
    let j = float(hub_inertia);
    quote! {
        /// Each panel's strain stiffness (upper triangle, its own coordinates) for the
        /// run-time output tables.
        static OUTPUT_STIFFNESS: [&[(u32, u32, f64)]; #np] = [#(#blocks),*];
        /// Output tables of every panel, built once on first use.
        static OUTPUT_TABLES: std::sync::LazyLock<kanegen_runtime::fields::PanelSetTables> =
            std::sync::LazyLock::new(|| {
                kanegen_runtime::fields::build_panel_tables(#j, &[#(#specs),*])
            });
    }
}

/// The `kanegen_runtime::fields::GridSpec` literal of `g`, its stiffness borrowed from the
/// static `stiffness` (a `[plate]`'s whole table or a panel's block).
fn grid_spec_tokens(g: &GridSpec, stiffness: TokenStream) -> TokenStream {
    let (a, b, r0, rho, j) = (
        float(g.length),
        float(g.width),
        float(g.hub_radius),
        float(g.areal_density),
        float(g.hub_inertia),
    );
    let (sx, sy, tr) = (
        counts(g.stretch_x),
        counts(g.stretch_y),
        counts(g.transverse),
    );
    quote! {
        kanegen_runtime::fields::GridSpec {
            length: #a,
            width: #b,
            hub_radius: #r0,
            areal_density: #rho,
            hub_inertia: #j,
            stretch_x: #sx,
            stretch_y: #sy,
            transverse: #tr,
            stiffness: std::borrow::Cow::Borrowed(#stiffness),
        }
    }
}

/// `[x, y]` mode counts as a literal.
fn counts(c: [u32; 2]) -> TokenStream {
    let (x, y) = (Literal::u32_suffixed(c[0]), Literal::u32_suffixed(c[1]));
    quote!([#x, #y])
}

/// `OUTPUT_TABLES` as a `LazyLock` built on first use from the numbers of `g` (and the
/// transverse basis `family`: beam models call `build_tables`).
fn emit_grid_spec(g: &GridSpec, family: kanegen_core::TransverseFamily) -> TokenStream {
    let len = Literal::usize_unsuffixed(g.stiffness.len());
    let entries = stiffness_entries(&g.stiffness);
    let grid = grid_spec_tokens(g, quote!(&OUTPUT_STIFFNESS));
    let (build, family_arg) = match family {
        kanegen_core::TransverseFamily::Beam => {
            (quote!(kanegen_runtime::fields::build_tables), quote!())
        }
        kanegen_core::TransverseFamily::Polynomial => (
            quote!(kanegen_runtime::fields::build_tables_for),
            quote!(, kanegen_runtime::TransverseFamily::Polynomial),
        ),
    };
    quote! {
        /// Strain stiffness (upper triangle) for the run-time output tables.
        static OUTPUT_STIFFNESS: [(u32, u32, f64); #len] = [#(#entries),*];
        /// Output tables, built once on first use.
        static OUTPUT_TABLES: std::sync::LazyLock<kanegen_runtime::fields::OutputTables> =
            std::sync::LazyLock::new(|| {
                #build(&#grid #family_arg)
            });
    }
}

/// `fn outputs` calling `evaluate(&OUTPUT_TABLES, …)` (`kanegen_runtime::fields::outputs`
/// or `panel_outputs`): a free hub's ω and θ are in the state, a prescribed hub's in the
/// hub state.
fn outputs_method(eom: &EquationsOfMotion, evaluate: TokenStream) -> TokenStream {
    let n = Literal::usize_unsuffixed(eom.dof);
    if eom.free_hub {
        quote! {
            fn outputs(&self, _hub: kanegen_runtime::HubState, q: &[f64], u: &[f64]) -> kanegen_runtime::Outputs {
                #evaluate(&OUTPUT_TABLES, u[0], q[0], &q[1..#n], &u[1..#n])
            }
        }
    } else {
        quote! {
            fn outputs(&self, hub: kanegen_runtime::HubState, q: &[f64], u: &[f64]) -> kanegen_runtime::Outputs {
                #evaluate(&OUTPUT_TABLES, hub.omega, hub.theta, &q[..#n], &u[..#n])
            }
        }
    }
}
