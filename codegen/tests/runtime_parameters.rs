//! `[parameters] runtime` (docs/physics.md §12): a derivation that keeps keys symbolic,
//! with the symbols then replaced by the file's values, equals the derivation with the
//! keys folded from the start — for every key on its own and all together, at every order,
//! for both hub kinds, with damping. The folded derivation is the one the paper's scenes
//! are verified with (brute force, conservation, published tables), so this checks the
//! symbolic plumbing of each key (a and b through every modal integral as powers, the six
//! stiffness coefficients, ρ, J, r0, α, β) against it.
//!
//! Also: the model-file rules of `[parameters]`, located.

use kanegen_codegen::internal::expr::Poly;
use kanegen_codegen::internal::kane::{
    self, DeriveOptions, EquationsOfMotion, SymbolKind, fold_parameters,
};
use kanegen_codegen::internal::optimize::Program;
use kanegen_codegen::model::{ModelSpec, Parameter, parse_model};

/// A small model of each kind: `motion` free or spin_up, with damping and a hub radius so
/// that every key enters.
fn text(order: &str, free: bool, runtime: &[&str]) -> String {
    let hub = if free {
        "motion = \"free\"\ninertia = 40.0\nradius = 0.2"
    } else {
        "motion = \"spin_up\"\ninertia = 3.0\nradius = 0.2\nsteady_rate = 4.0\nramp_time = 2.0"
    };
    let list: Vec<String> = runtime.iter().map(|k| format!("\"{k}\"")).collect();
    format!(
        "name = \"p\"\norder = \"{order}\"\n[hub]\n{hub}\n[plate]\nlength = 1.3\nwidth = 0.6\n\
         thickness = 0.004\nyoungs_modulus = 6.0e10\npoisson_ratio = 0.28\nareal_density = 9.0\n\
         [modes]\ntransverse = [2, 3]\nstretch_x = [1, 2]\nstretch_y = [1, 2]\n\
         [damping]\nmass_proportional = 0.03\nstiffness_proportional = 0.002\n\
         [parameters]\nruntime = [{}]\n",
        list.join(", ")
    )
}

fn spec(order: &str, free: bool, runtime: &[&str]) -> ModelSpec {
    parse_model("p.toml", &text(order, free, runtime)).unwrap_or_else(|e| panic!("{e:?}"))
}

fn derive(s: &ModelSpec) -> EquationsOfMotion {
    kane::derive(s, DeriveOptions::default())
}

/// Every coefficient of `a` (folded) and `b` (derived folded) agree to `rel` of the
/// largest coefficient of the polynomial; monomials are compared by symbol name, since
/// the symbolic derivation numbers its symbols differently.
fn same_poly(what: &str, a: &Poly, ea: &EquationsOfMotion, b: &Poly, eb: &EquationsOfMotion) {
    let named =
        |p: &Poly, e: &EquationsOfMotion| -> std::collections::BTreeMap<Vec<(String, u32)>, f64> {
            p.terms
                .iter()
                .map(|(m, c)| {
                    let mut k: Vec<(String, u32)> = m
                        .iter()
                        .map(|&(s, x)| (e.graph.symbol_name(s).to_owned(), x))
                        .collect();
                    k.sort();
                    (k, *c)
                })
                .collect()
        };
    let (na, nb) = (named(a, ea), named(b, eb));
    let scale = na
        .values()
        .chain(nb.values())
        .fold(0.0f64, |m, c| m.max(c.abs()));
    for k in na.keys().chain(nb.keys()) {
        let (x, y) = (
            na.get(k).copied().unwrap_or(0.0),
            nb.get(k).copied().unwrap_or(0.0),
        );
        assert!(
            (x - y).abs() <= 1e-12 * scale,
            "{what}: monomial {k:?}: symbolic-then-folded {x:e} vs folded {y:e} (scale {scale:e})"
        );
    }
}

/// Evaluate graph nodes of a derivation at values given by symbol name (coefficients at
/// the spec's values).
fn eval_nodes(
    e: &EquationsOfMotion,
    spec: &ModelSpec,
    ids: &[kanegen_codegen::internal::expr::Id],
    state: &dyn Fn(&str) -> f64,
) -> Vec<f64> {
    let values: Vec<f64> = (0..e.graph.symbol_count())
        .map(|s| match &e.symbols[s] {
            SymbolKind::Parameter(c) => c.value(spec),
            SymbolKind::Compound(j) => {
                kane::compound_value(&e.compounds[*j], |c| match &e.symbols[c as usize] {
                    SymbolKind::Parameter(k) => k.value(spec),
                    other => panic!("compound reads {other:?}"),
                })
            }
            _ => state(e.graph.symbol_name(s as u32)),
        })
        .collect();
    let p = Program::build(&e.graph, ids);
    let mut out = vec![0.0; ids.len()];
    p.eval(&values, &mut out);
    out
}

fn check(order: &str, free: bool, runtime: &[&str]) {
    let what = format!(
        "{order} {} {runtime:?}",
        if free { "free" } else { "spin_up" }
    );
    check_specs(&what, &spec(order, free, runtime), &spec(order, free, &[]));
}

/// The derivation of `sym_spec` (keys symbolic) with its symbols folded equals that of
/// `fold_spec` (the same file without `[parameters]`).
fn check_specs(what: &str, sym_spec: &ModelSpec, fold_spec: &ModelSpec) {
    let (sym_spec, fold_spec) = (sym_spec.clone(), fold_spec.clone());
    let (es, ef) = (derive(&sym_spec), derive(&fold_spec));
    assert!(!es.coefficients.is_empty(), "{what}: symbols expected");
    assert_eq!(es.dof, ef.dof);
    let fold = |p: &Poly| fold_parameters(p, &es.symbols, &sym_spec);
    for (i, (a, b)) in es.mass_polys.iter().zip(&ef.mass_polys).enumerate() {
        same_poly(&format!("{what}: M[{i}]"), &fold(a), &es, b, &ef);
    }
    for (i, (a, b)) in es.forcing_polys.iter().zip(&ef.forcing_polys).enumerate() {
        same_poly(&format!("{what}: f[{i}]"), &fold(a), &es, b, &ef);
    }
    same_poly(
        &format!("{what}: U"),
        &fold(&es.strain_energy),
        &es,
        &ef.strain_energy,
        &ef,
    );
    // The structure the emitter chooses by must not depend on whether keys are symbols.
    assert_eq!(es.mass_constant, ef.mass_constant, "{what}");
    assert_eq!(es.linear, ef.linear, "{what}");
    assert_eq!(es.mass_symmetric, ef.mass_symmetric, "{what}");
    // Outputs and τ_req (graph nodes) at a state, by symbol name.
    let state = |name: &str| -> f64 {
        let h = name
            .bytes()
            .fold(7u64, |h, b| h.wrapping_mul(31).wrapping_add(u64::from(b)));
        0.01 + (h % 997) as f64 / 997.0 * 0.05
    };
    let mut ids_s = vec![es.tip, es.energy, es.momentum];
    let mut ids_f = vec![ef.tip, ef.energy, ef.momentum];
    if let (Some(a), Some(b)) = (es.required_torque, ef.required_torque) {
        ids_s.push(a);
        ids_f.push(b);
    }
    let (vs, vf) = (
        eval_nodes(&es, &sym_spec, &ids_s, &state),
        eval_nodes(&ef, &fold_spec, &ids_f, &state),
    );
    for (k, (a, b)) in vs.iter().zip(&vf).enumerate() {
        assert!(
            (a - b).abs() <= 1e-12 * b.abs().max(1e-300),
            "{what}: output {k}: {a:e} vs {b:e}"
        );
    }
    // Damping matrix and spin matrices at the file's values.
    let (ds, df) = (es.damping.clone().unwrap(), ef.damping.clone().unwrap());
    let dscale = df.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for (a, b) in ds.iter().zip(&df) {
        assert!((a - b).abs() <= 1e-12 * dscale, "{what}: C {a:e} vs {b:e}");
    }
    let (ss, sf) = (
        kane::spin_matrices(&sym_spec, DeriveOptions::default()),
        kane::spin_matrices(&fold_spec, DeriveOptions::default()),
    );
    for (name, a, b) in [
        ("mass", &ss.mass, &sf.mass),
        ("gyroscopic", &ss.gyroscopic, &sf.gyroscopic),
        ("stiffness", &ss.stiffness, &sf.stiffness),
        ("spin_zero", &ss.spin_zero, &sf.spin_zero),
        ("spin_first", &ss.spin_first, &sf.spin_first),
    ] {
        let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for (x, y) in a.iter().zip(b.iter()) {
            assert!(
                (x - y).abs() <= 1e-12 * scale,
                "{what}: spin {name} {x:e} vs {y:e}"
            );
        }
    }
    // A constant matrix the folded model inverts at generation time is inverted once per
    // parameter set instead: the default inverse times the folded M is the identity.
    if let Some(inv) = &es.runtime_inverse {
        let n = if inv.kind == kane::RuntimeInverseKind::Mass {
            ef.dof
        } else {
            ef.dof - 1
        };
        let off = ef.dof - n;
        let m: Vec<f64> = (0..n * n)
            .map(|k| {
                let (r, c) = (k % n + off, k / n + off);
                ef.mass_polys[r + c * ef.dof]
                    .terms
                    .get(&Vec::new())
                    .copied()
                    .unwrap_or(0.0)
            })
            .collect();
        for r in 0..n {
            for c in 0..n {
                let v: f64 = (0..n).map(|k| inv.default[r + k * n] * m[k + c * n]).sum();
                let want = if r == c { 1.0 } else { 0.0 };
                assert!((v - want).abs() < 1e-9, "{what}: (A⁻¹ A)[{r},{c}] = {v}");
            }
        }
    }
}

#[test]
fn every_key_symbolic_then_folded_equals_folded() {
    for order in ["zero", "first", "full"] {
        for free in [false, true] {
            for p in Parameter::ALL {
                check(order, free, &[p.as_str()]);
            }
            check(order, free, Parameter::NAMES);
        }
    }
}

/// Two unequal panels (docs/physics.md §10b): a wing at 0 damped by `[damping]`, and a
/// boom at 2 rad on its own radius with a tip mass at its tip and a `[panel.damping]` of
/// its own; `runtime` lists keys of either.
fn panels_text(order: &str, free: bool, runtime: &[&str]) -> String {
    let hub = if free {
        "motion = \"free\"\ninertia = 40.0\nradius = 0.2"
    } else {
        "motion = \"spin_up\"\ninertia = 3.0\nradius = 0.2\nsteady_rate = 4.0\nramp_time = 2.0"
    };
    let list: Vec<String> = runtime.iter().map(|k| format!("\"{k}\"")).collect();
    format!(
        "name = \"p\"\norder = \"{order}\"\n[hub]\n{hub}\n\
         [[panel]]\nname = \"wing\"\nlength = 1.3\nwidth = 0.6\nthickness = 0.004\n\
         youngs_modulus = 6.0e10\npoisson_ratio = 0.28\nareal_density = 9.0\n\
         [panel.modes]\ntransverse = [2, 2]\nstretch_x = [1, 2]\nstretch_y = [1, 1]\n\
         [[panel]]\nname = \"boom\"\nmount_angle = 2.0\nradius = 0.35\nlength = 2.1\n\
         width = 0.2\nthickness = 0.01\nyoungs_modulus = 7.0e10\npoisson_ratio = 0.0\n\
         areal_density = 4.0\n[panel.modes]\ntransverse = [3, 1]\nstretch_x = [1, 1]\n\
         [panel.tip_mass]\nmass = 0.8\n\
         [panel.damping]\nmass_proportional = 0.05\nstiffness_proportional = 0.0007\n\
         [damping]\nmass_proportional = 0.03\nstiffness_proportional = 0.002\n\
         [parameters]\nruntime = [{}]\n",
        list.join(", ")
    )
}

/// Every key of each panel on its own, the hub's and the damping's beside them, and all
/// together: symbolic then folded equals folded, at every order and for both hubs. The
/// boom's tip mass sits at its tip, so its lengths are symbolic too (its kinematics are
/// those of ξ = 1, η = ½ times powers of a and b).
#[test]
fn every_panel_key_symbolic_then_folded_equals_folded() {
    let parse = |t: String| parse_model("p.toml", &t).unwrap_or_else(|e| panic!("{e:?}\n{t}"));
    let mut all: Vec<String> = Vec::new();
    for panel in ["wing", "boom"] {
        for p in Parameter::PANEL {
            // The wing's damping is [damping]'s (listed below); the boom's its own.
            if panel == "boom" || p.is_panel_only() {
                all.push(p.panel_path(panel));
            }
        }
    }
    all.extend(
        [
            "hub.inertia",
            "damping.mass_proportional",
            "damping.stiffness_proportional",
        ]
        .map(str::to_owned),
    );
    for order in ["zero", "first", "full"] {
        for free in [false, true] {
            let fold = parse(panels_text(order, free, &[]));
            let hub = if free { "free" } else { "spin_up" };
            // Each key alone at zero and first order; the full order (slower to derive)
            // with all of them.
            let mut lists: Vec<Vec<&str>> = if order == "full" {
                Vec::new()
            } else {
                all.iter().map(|k| vec![k.as_str()]).collect()
            };
            lists.push(all.iter().map(String::as_str).collect());
            for list in lists {
                let sym = parse(panels_text(order, free, &list));
                assert_eq!(sym.parameters.len(), list.len());
                check_specs(&format!("panels {order} {hub} {list:?}"), &sym, &fold);
            }
        }
    }
}

#[test]
fn folded_models_have_no_coefficients() {
    let e = derive(&spec("first", true, &[]));
    assert!(e.coefficients.is_empty() && e.runtime_inverse.is_none());
}

fn errors(text: &str) -> String {
    match parse_model("m.toml", text) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join("\n"),
    }
}

#[test]
fn parameters_table_is_validated_with_located_errors() {
    let base = text("first", true, &["plate.youngs_modulus"]);
    let with = |list: &str| base.replace("runtime = [\"plate.youngs_modulus\"]", list);
    let e = errors(&with("runtime = [\"plate.bogus\"]"));
    assert!(
        e.contains("m.toml:")
            && e.contains("parameters.runtime[0]")
            && e.contains("unknown run-time parameter `plate.bogus`")
            && e.contains("\"plate.youngs_modulus\""),
        "{e}"
    );
    let e = errors(&with("runtime = [\"hub.steady_rate\"]"));
    assert!(e.contains("always settable with --set"), "{e}");
    let e = errors(&with("runtime = [\"hub.inertia\", \"hub.inertia\"]"));
    assert!(
        e.contains("parameters.runtime[1]") && e.contains("listed twice"),
        "{e}"
    );
    let e = errors(&with("runtime = \"plate.width\""));
    assert!(
        e.contains("parameters.runtime") && e.contains("expected an array"),
        "{e}"
    );
    let e = errors(&with("runtime = [3]"));
    assert!(
        e.contains("parameters.runtime[0]") && e.contains("expected a key as a string"),
        "{e}"
    );
    let e = errors(&with("runtim = []"));
    assert!(e.contains("unknown key") && e.contains("runtime"), "{e}");
    // Table-driven models hold numbers: refused, saying why.
    let e = errors(
        &with("runtime = [\"plate.width\"]").replace("transverse = [2, 3]", "transverse = [3, 3]"),
    );
    assert!(
        e.contains("parameters.runtime") && e.contains("table-driven"),
        "{e}"
    );
    // An empty list is the folded model.
    let s = parse_model("m.toml", &with("runtime = []")).unwrap();
    assert!(s.parameters.is_empty());
}

/// The rules of `[parameters]` in a model of `[[panel]]` tables, each located and saying
/// what is allowed.
#[test]
fn panel_keys_are_validated_with_located_errors() {
    let with = |list: &str| panels_text("first", true, &[]).replace("runtime = []", list);
    let e = errors(&with("runtime = [\"panel.mast.thickness\"]"));
    assert!(
        e.contains("parameters.runtime[0]")
            && e.contains("no panel named `mast`")
            && e.contains("panels: wing, boom"),
        "{e}"
    );
    let e = errors(&with("runtime = [\"panel.wing.mount_angle\"]"));
    assert!(
        e.contains("parameters.runtime[0]")
            && e.contains("panel.<name>.<key> with <key> one of length, width, thickness")
            && e.contains("radius"),
        "{e}"
    );
    let e = errors(&with("runtime = [\"plate.thickness\"]"));
    assert!(
        e.contains("[[panel]] tables") && e.contains("`panel.<name>.thickness`"),
        "{e}"
    );
    let e = errors(&with("runtime = [\"hub.radius\"]"));
    assert!(e.contains("`panel.<name>.radius`"), "{e}");
    let e = errors(&with(
        "runtime = [\"panel.boom.radius\", \"panel.boom.radius\"]",
    ));
    assert!(
        e.contains("parameters.runtime[1]") && e.contains("listed twice"),
        "{e}"
    );
    // A tip mass away from the tip sits at a point given in metres: its panel's lengths
    // stay folded; its other keys are allowed.
    let off_tip = with("runtime = [\"panel.boom.length\"]")
        .replace("mass = 0.8", "mass = 0.8\nposition = [1.5, 0.1]");
    let e = errors(&off_tip);
    assert!(
        e.contains("parameters.runtime[0]") && e.contains("away from its tip"),
        "{e}"
    );
    assert!(
        parse_model(
            "m.toml",
            &off_tip.replace("panel.boom.length", "panel.boom.thickness")
        )
        .is_ok()
    );
    // A panel damped by [damping] has no damping keys of its own.
    let e = errors(&with(
        "runtime = [\"panel.wing.damping.mass_proportional\"]",
    ));
    assert!(
        e.contains("parameters.runtime[0]")
            && e.contains("no [panel.damping] of its own")
            && e.contains("`damping.mass_proportional`"),
        "{e}"
    );
    // With every panel damped by its own table, [damping]'s keys damp nothing.
    let both = panels_text("first", true, &["damping.mass_proportional"]).replace(
        "[panel.modes]\ntransverse = [2, 2]",
        "[panel.damping]\nmass_proportional = 0.01\n[panel.modes]\ntransverse = [2, 2]",
    );
    let e = errors(&both);
    assert!(
        e.contains("parameters.runtime[0]")
            && e.contains("damps nothing")
            && e.contains("`panel.<name>.damping.mass_proportional` (panels: wing, boom)"),
        "{e}"
    );
    // The `[plate]` form has no panels to name.
    let e = errors(&text("first", true, &["panel.wing.length"]));
    assert!(e.contains("no [[panel]] tables"), "{e}");
    // A panel model above eight transverse modes has its outputs on tables: refused.
    let e = errors(
        &with("runtime = [\"panel.wing.thickness\"]")
            .replace("transverse = [2, 2]", "transverse = [3, 3]"),
    );
    assert!(
        e.contains("parameters.runtime") && e.contains("table-driven"),
        "{e}"
    );
    let s = parse_model(
        "m.toml",
        &with("runtime = [\"panel.boom.radius\", \"hub.inertia\"]"),
    )
    .unwrap();
    assert_eq!(s.parameter_paths(), ["panel.boom.radius", "hub.inertia"],);
    assert_eq!(s.runtime_value("panel.boom.radius"), Some(0.35));
    assert_eq!(s.runtime_value("panel.wing.radius"), Some(0.2));
}
