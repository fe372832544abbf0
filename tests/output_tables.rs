//! Table-driven outputs (`kanegen_codegen::internal::tables` + `kanegen_runtime::fields`) against the
//! symbolic outputs of the derivation, evaluated by the expression graph.
//!
//! The tables are built by `kanegen_core::grid` (through the generator's
//! `tables::output_tables`) and evaluated by `kanegen_runtime::fields`, the two crates the
//! generated code of a large model uses.
//!
//! Timing: `cargo test --release --test output_tables -- --nocapture timing`.

use std::path::PathBuf;
use std::time::Instant;

use kanegen_codegen::internal::kane::{self, DeriveOptions, EquationsOfMotion};
use kanegen_codegen::internal::tables;
use kanegen_codegen::model::{ModelSpec, Order, parse_model};
use kanegen_codegen::modes::{self, Fn1, Integrator1D};
use kanegen_core::grid::{self, Axis, GridOptions, OutputTables};
use kanegen_core::quadrature;
use kanegen_runtime::fields;
use kanegen_testkit::Lcg;

/// Agreement required between the table and the symbolic outputs.
const AGREE: f64 = 1e-10;
/// Largest change allowed when the grid is doubled.
const CONVERGED: f64 = 1e-12;

/// One state: ω, θ, deformation q and u.
struct State {
    omega: f64,
    theta: f64,
    q: Vec<f64>,
    u: Vec<f64>,
}

/// A random state with large deflections (foreshortening matters): transverse up to
/// 0.15 a in total, stretch up to 1e-2 a, speeds of the same order per second.
fn random_state(spec: &ModelSpec, rng: &mut Lcg) -> State {
    let a = spec.plate.length;
    let mut q = Vec::new();
    let mut u = Vec::new();
    for m in kane::modes_of(spec) {
        let (n, amp) = match m.family {
            kanegen_core::ModeFamily::Transverse => (spec.modes.transverse, 0.15),
            kanegen_core::ModeFamily::StretchX => (spec.modes.stretch_x, 1e-2),
            _ => (spec.modes.stretch_y, 1e-2),
        };
        let per = amp * a / f64::from(n[0] * n[1]);
        q.push(per * rng.sym(1.0));
        u.push(per * rng.sym(1.0) * 3.0);
    }
    let omega = rng.sym(1.0).signum() * (0.5 + 1.5 * rng.sym(1.0).abs());
    State {
        omega,
        theta: 3.0 * rng.sym(1.0),
        q,
        u,
    }
}

/// (tip, energy, momentum) of the symbolic derivation at `st`.
fn symbolic(eom: &EquationsOfMotion, st: &State) -> [f64; 3] {
    let mut values = vec![0.0; eom.graph.symbol_count()];
    let off = usize::from(eom.free_hub);
    if eom.free_hub {
        values[eom.q[0] as usize] = st.theta;
        values[eom.u[0] as usize] = st.omega;
    } else {
        values[eom.omega as usize] = st.omega;
    }
    for k in 0..st.q.len() {
        values[eom.q[k + off] as usize] = st.q[k];
        values[eom.u[k + off] as usize] = st.u[k];
    }
    let v = eom
        .graph
        .eval(&[eom.tip, eom.energy, eom.momentum], &values);
    [v[0], v[1], v[2]]
}

fn table(t: &fields::OutputTables, st: &State) -> [f64; 3] {
    let o = fields::outputs(t, st.omega, st.theta, &st.q, &st.u);
    assert_eq!(o.omega, st.omega);
    assert_eq!(o.theta, st.theta);
    [o.tip, o.energy, o.momentum]
}

/// |a − b| relative to max(|a|, |b|) (tip: to its scale Σ |c_k q_k|).
fn rel(a: f64, b: f64, scale: f64) -> f64 {
    let s = a.abs().max(b.abs()).max(scale);
    if s == 0.0 { 0.0 } else { (a - b).abs() / s }
}

fn tip_scale(d: &OutputTables, st: &State) -> f64 {
    let nt = d.tip.len();
    let qt = &st.q[st.q.len() - nt..];
    d.tip.iter().zip(qt).map(|(c, q)| (c * q).abs()).sum()
}

fn seed_models() -> Vec<(String, ModelSpec)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models");
    let files = kanegen_codegen::model_files(&dir).expect("models/ is readable");
    assert!(!files.is_empty(), "no seed models in {}", dir.display());
    files
        .iter()
        .map(|f| {
            let label = format!(
                "models/{}",
                f.file_name().expect("file name").to_string_lossy()
            );
            let text = std::fs::read_to_string(f).expect("model file is readable");
            let mut spec = parse_model(&label, &text).unwrap_or_else(|e| panic!("{label}: {e:?}"));
            // Tables hold numbers: a model with run-time parameters is tabulated at its
            // file's values (table-driven models refuse `[parameters]`).
            spec.parameters.clear();
            (label, spec)
        })
        // Output tables are those of one plate with the full order's quadratic strain
        // energy: a model of `[[panel]]` tables (docs/physics.md §10b) and the nonlinear
        // order (§10c, at most 8 transverse modes) always have their outputs as code.
        .filter(|(_, spec)| spec.panels.is_empty() && spec.order != Order::Nonlinear)
        .collect()
}

/// A model file's text with the given modes, hub and order.
fn model_text(
    name: &str,
    order: &str,
    free: bool,
    modes: [[u32; 2]; 3],
    radius: f64,
    inertia: f64,
) -> String {
    let hub = if free {
        "motion = \"free\"".to_string()
    } else {
        "motion = \"spin_up\"\nsteady_rate = 10.0\nramp_time = 5.0".to_string()
    };
    let [t, sx, sy] = modes;
    format!(
        "name = \"{name}\"\norder = \"{order}\"\n\n[hub]\n{hub}\ninertia = {inertia:?}\n\
         radius = {radius:?}\n\n[plate]\nlength = 1.0\nwidth = 0.5\nthickness = 0.0025\n\
         youngs_modulus = 7.0e10\npoisson_ratio = 0.3\nareal_density = 7.5\n\n[modes]\n\
         transverse = [{}, {}]\nstretch_x = [{}, {}]\nstretch_y = [{}, {}]\n\n\
         [simulation]\nt_end = 1.0\nintegrator = \"rk4\"\nstep = 1.0e-3\n",
        t[0], t[1], sx[0], sx[1], sy[0], sy[1]
    )
}

fn custom_model(
    name: &str,
    order: &str,
    free: bool,
    modes: [[u32; 2]; 3],
    radius: f64,
    inertia: f64,
) -> ModelSpec {
    let text = model_text(name, order, free, modes, radius, inertia);
    parse_model(&format!("{name}.toml"), &text).unwrap_or_else(|e| panic!("{name}: {e:?}"))
}

/// The models the agreement tests run on: the seeds, and [2, 3] / [1, 2] / [2, 2] with
/// r0 = 0.3 (free-free F_3, both stretch families with their G_2) for both hubs.
fn agreement_models() -> Vec<(String, ModelSpec)> {
    let mut out = seed_models();
    let modes = [[2, 3], [1, 2], [2, 2]];
    out.push((
        "custom free".into(),
        custom_model("custom_free", "full", true, modes, 0.3, 40.0),
    ));
    out.push((
        "custom spin-up".into(),
        custom_model("custom_spin", "first", false, modes, 0.3, 2.0),
    ));
    out
}

#[test]
fn table_outputs_match_the_symbolic_outputs() {
    let mut worst = [0.0f64; 3];
    for (label, spec) in agreement_models() {
        // A compiled model whose outputs are table-driven (large_table_driven) is compared
        // with its symbolic outputs by generated_vs_interpreted's
        // generated_equals_interpreted, through the very tables it was compiled with;
        // deriving its O(N⁴) symbolic outputs a second time here would double the cost.
        if spec.plan().outputs == kanegen_codegen::plan::Outputs::Tables
            && !label.starts_with("custom")
        {
            continue;
        }
        let eom = kane::derive(&spec, DeriveOptions::default());
        let data = tables::output_tables(&spec, &eom, GridOptions::default());
        let t = data.clone();
        let mut rng = Lcg::new(0x5EED ^ spec.name.len() as u64);
        let mut model_worst = [0.0f64; 3];
        for _ in 0..20 {
            let st = random_state(&spec, &mut rng);
            let s = symbolic(&eom, &st);
            let v = table(&t, &st);
            let e = [
                rel(s[0], v[0], tip_scale(&data, &st)),
                rel(s[1], v[1], 0.0),
                rel(s[2], v[2], 0.0),
            ];
            for k in 0..3 {
                model_worst[k] = model_worst[k].max(e[k]);
                assert!(
                    e[k] <= AGREE,
                    "{label}: output {k} (tip, energy, momentum): symbolic {} vs tables {} \
                     (relative {:.2e})",
                    s[k],
                    v[k],
                    e[k]
                );
            }
        }
        println!(
            "{label:<40} grid {:>3} x {:<3} rel. error tip {:.1e} energy {:.1e} momentum {:.1e}",
            data.x.nodes.len(),
            data.y.nodes.len(),
            model_worst[0],
            model_worst[1],
            model_worst[2]
        );
        for k in 0..3 {
            worst[k] = worst[k].max(model_worst[k]);
        }
    }
    println!(
        "worst: tip {:.1e} energy {:.1e} momentum {:.1e}",
        worst[0], worst[1], worst[2]
    );
}

/// The strain stiffness reproduces the derivation's strain energy exactly.
#[test]
fn stiffness_reproduces_the_strain_energy() {
    for (label, spec) in agreement_models() {
        let eom = kane::derive(
            &spec,
            DeriveOptions {
                outputs: false,
                ..Default::default()
            },
        );
        let k = tables::strain_stiffness(&eom);
        let mut rng = Lcg::new(7);
        let st = random_state(&spec, &mut rng);
        let mut values = vec![0.0; eom.graph.symbol_count()];
        let off = usize::from(eom.free_hub);
        for (i, q) in st.q.iter().enumerate() {
            values[eom.q[i + off] as usize] = *q;
        }
        let u_sym = eom.strain_energy.eval(&values);
        let u_tab: f64 = k
            .iter()
            .map(|&(r, s, v)| {
                let f = if r == s { 0.5 } else { 1.0 };
                f * v * st.q[r as usize] * st.q[s as usize]
            })
            .sum();
        assert!(
            rel(u_sym, u_tab, 0.0) <= 1e-14,
            "{label}: U {u_sym} vs ½ qᵀKq {u_tab}"
        );
    }
}

#[test]
fn doubling_the_grid_changes_nothing() {
    let mut models = agreement_models();
    models.push((
        "transverse [6, 5]".into(),
        custom_model("big", "first", true, [[6, 5], [2, 2], [1, 2]], 0.3, 10.0),
    ));
    if !cfg!(debug_assertions) {
        models.push((
            "transverse [8, 4]".into(),
            custom_model("big84", "first", false, [[8, 4], [2, 2], [2, 2]], 0.1, 0.0),
        ));
        models.push((
            "transverse [100, 1]".into(),
            custom_model(
                "big1001",
                "first",
                true,
                [[100, 1], [2, 1], [0, 0]],
                0.0,
                5.0,
            ),
        ));
    }
    for (label, spec) in models {
        let eom = kane::derive(
            &spec,
            DeriveOptions {
                outputs: false,
                ..Default::default()
            },
        );
        let t1 = tables::output_tables(&spec, &eom, GridOptions::default());
        let t2 = tables::output_tables(
            &spec,
            &eom,
            GridOptions {
                refine: 2,
                ..Default::default()
            },
        );
        let mut rng = Lcg::new(11);
        let mut worst = 0.0f64;
        for _ in 0..10 {
            let st = random_state(&spec, &mut rng);
            let (a, b) = (table(&t1, &st), table(&t2, &st));
            for k in 1..3 {
                let e = rel(a[k], b[k], 0.0);
                worst = worst.max(e);
                assert!(
                    e < CONVERGED,
                    "{label}: output {k} changes by {e:.2e} when the grid is doubled"
                );
            }
            assert_eq!(a[0], b[0], "tip does not depend on the grid");
        }
        println!(
            "{label:<40} grid {:>4} points, doubled {:>5}: change {worst:.1e}",
            t1.point_count(),
            t2.point_count()
        );
    }
}

/// Which products of mode functions the grid must resolve: the outputs of a [10, 10]
/// model on grids sized for 2..=6 factors against a grid of 8 factors refined twice.
#[test]
fn grid_sizing_survey() {
    let spec = custom_model(
        "sizing",
        "first",
        true,
        [[10, 10], [2, 2], [2, 2]],
        0.3,
        10.0,
    );
    let eom = kane::derive(
        &spec,
        DeriveOptions {
            outputs: false,
            ..Default::default()
        },
    );
    let reference = tables::output_tables(
        &spec,
        &eom,
        GridOptions {
            factors: 8.0,
            refine: 2,
            ..Default::default()
        },
    );
    let mut rng = Lcg::new(3);
    let states: Vec<State> = (0..5).map(|_| random_state(&spec, &mut rng)).collect();
    let refs: Vec<[f64; 3]> = states.iter().map(|s| table(&reference, s)).collect();
    println!("factors  grid        points  max rel. error (energy, momentum)");
    for factors in [2.0, 3.0, 4.0, 5.0, 6.0] {
        let t = tables::output_tables(
            &spec,
            &eom,
            GridOptions {
                factors,
                ..Default::default()
            },
        );
        let mut worst = 0.0f64;
        for (s, r) in states.iter().zip(&refs) {
            let v = table(&t, s);
            worst = worst.max(rel(v[1], r[1], 0.0)).max(rel(v[2], r[2], 0.0));
        }
        println!(
            "{factors:>5}    {:>3} x {:<3}  {:>6}  {worst:.1e}",
            t.x.len(),
            t.y.len(),
            t.point_count()
        );
        if factors >= grid::FACTORS {
            assert!(
                worst < CONVERGED,
                "default sizing not converged: {worst:.1e}"
            );
        }
    }
}

/// ∫₀¹ Π factors on `axis`.
fn integrate_on(axis: &Axis, factors: &[Fn1]) -> f64 {
    axis.nodes
        .iter()
        .zip(axis.weights.iter())
        .map(|(&s, &w)| w * factors.iter().map(|&f| modes::eval(f, s)).product::<f64>())
        .sum()
}

/// Largest error (relative to max |K|) of the cumulative ∫₀^ξ C_m' C_m' at the nodes.
fn kernel_error_on(axis: &Axis, m: u32) -> f64 {
    let g: Vec<f64> = axis
        .nodes
        .iter()
        .map(|&s| modes::eval(Fn1::Clamped { m, d: 1 }, s).powi(2))
        .collect();
    let p = axis.per_panel;
    let mut base = 0.0;
    let (mut worst, mut scale) = (0.0f64, 0.0f64);
    for (panel, chunk) in g.chunks_exact(p).enumerate() {
        for l in 0..p {
            let partial: f64 = (0..p)
                .map(|k| axis.panel_integral[k * p + l] * chunk[k])
                .sum();
            let exact = modes::eval(Fn1::ClampedKernel { m, l: m }, axis.nodes[panel * p + l]);
            worst = worst.max((base + partial - exact).abs());
            scale = scale.max(exact.abs());
        }
        base += (0..p)
            .map(|k| axis.weights[panel * p + k] * chunk[k])
            .sum::<f64>();
    }
    worst / scale
}

/// Error of `axis` on the three integrands of the highest mode m: ∫₀¹ of a product of 4
/// and of 6 of its functions, and the cumulative ∫₀^ξ C_m'² at the nodes.
fn errors_on(axis: &Axis, m: u32, quad: &mut Integrator1D) -> [f64; 3] {
    let c0 = Fn1::Clamped { m, d: 0 };
    let c1 = Fn1::Clamped { m, d: 1 };
    let four = [c0, c0, c1, c1];
    let six = [c0, c0, c0, c1, c1, c1];
    let ex4 = quad.integrate_with_magnitude(&four);
    let ex6 = quad.integrate_with_magnitude(&six);
    let e4 = (integrate_on(axis, &four) - ex4.0).abs() / ex4.1;
    let e6 = (integrate_on(axis, &six) - ex6.0).abs() / ex6.1;
    [e4, e6, kernel_error_on(axis, m)]
}

/// For each of the three errors, the smallest n ≥ 1 with `err(n)[k] < tol`, by doubling
/// then bisection (the errors fall with n down to rounding), memoised.
fn fewest(mut err: impl FnMut(usize) -> [f64; 3], tol: f64) -> [usize; 3] {
    let mut memo = std::collections::BTreeMap::new();
    let mut e = |n: usize| *memo.entry(n).or_insert_with(|| err(n));
    let mut out = [0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let mut hi = 1;
        while e(hi)[k] >= tol {
            assert!(hi < 1 << 14, "no grid reaches {tol:e}");
            hi *= 2;
        }
        // hi / 2 was tried and failed (or is 0).
        let mut lo = hi / 2;
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if e(mid)[k] < tol {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        *o = hi;
    }
    out
}

/// Accuracy survey behind the choice of rule. For the highest clamped mode m (β_m), the
/// fewest points reaching 1e-14 on (a) ∫₀¹ of products of 4 and of 6 of its functions
/// and (b) the foreshortening kernel ∫₀^ξ C_m'² at the nodes, for composite rules of
/// p-point panels and for one global Gauss–Legendre rule (its integration matrix is
/// P × P and costs P per point). Printed as points per unit β; asserted: the default
/// grid (`Axis::resolving(FACTORS β)`) reaches 1e-14 on all three.
#[test]
fn quadrature_survey() {
    let release = !cfg!(debug_assertions);
    let ms: &[u32] = if release {
        &[1, 2, 3, 6, 10, 20, 32, 64, 100]
    } else {
        &[1, 3, 10]
    };
    let mut quad = Integrator1D::new(110, 8);
    const TOL: f64 = 1e-14;
    println!("fewest points for 1e-14, in points per unit beta (4 factors / 6 factors / kernel)");
    for &m in ms {
        let beta = Fn1::Clamped { m, d: 0 }.frequency();
        let mut line = format!("m {m:>3} beta {beta:>6.1}:");
        for p in [8usize, 16, 24, 32] {
            let panels = fewest(|n| errors_on(&Axis::composite(p, n), m, &mut quad), TOL);
            let d = panels.map(|n| (n * p) as f64 / beta);
            line += &format!("  p={p}: {:.1}/{:.1}/{:.1}", d[0], d[1], d[2]);
        }
        // The global rule's integration matrix costs P³ to build: smaller m only.
        if (release && m <= 32) || m <= 3 {
            let points = fewest(|n| errors_on(&global_axis(n), m, &mut quad), TOL);
            let d = points.map(|n| n as f64 / beta);
            line += &format!("  global: {:.1}/{:.1}/{:.1}", d[0], d[1], d[2]);
        }
        let axis = Axis::resolving(grid::FACTORS * beta, GridOptions::default());
        let e = errors_on(&axis, m, &mut quad);
        line += &format!(
            "  default {} points ({:.1}/beta): {:.0e}/{:.0e}/{:.0e}",
            axis.nodes.len(),
            axis.nodes.len() as f64 / beta,
            e[0],
            e[1],
            e[2]
        );
        println!("{line}");
        // 1e-13: the 6-factor products round at a few 1e-15 of their magnitude.
        assert!(
            e.iter().all(|&v| v < 1e-13),
            "default rule for m = {m}: {e:?}"
        );
    }
}

/// One panel of n points (any n), for the survey.
fn global_axis(n: usize) -> Axis {
    let (nodes, weights) = quadrature::gauss_legendre(n);
    Axis {
        per_panel: n,
        nodes: nodes.into(),
        weights: weights.into(),
        panel_integral: transpose(&quadrature::integration_matrix(n), n).into(),
    }
}

fn transpose(m: &[f64], n: usize) -> Vec<f64> {
    (0..n * n).map(|kl| m[(kl % n) * n + kl / n]).collect()
}

#[test]
fn integration_matrix_is_exact_for_polynomials() {
    for n in [1usize, 2, 4, 8, 24, 32] {
        let (s, _) = quadrature::gauss_legendre(n);
        let m = quadrature::integration_matrix(n);
        for deg in 0..n as i32 {
            for (i, &si) in s.iter().enumerate() {
                let approx: f64 = (0..n).map(|k| m[i * n + k] * s[k].powi(deg)).sum();
                let exact = si.powi(deg + 1) / f64::from(deg + 1);
                assert!(
                    (approx - exact).abs() <= 1e-14,
                    "n = {n}, degree {deg}, node {i}: {approx} vs {exact}"
                );
            }
        }
    }
}

#[test]
fn emitted_items_and_method_parse() {
    for (label, spec) in agreement_models() {
        let eom = kane::derive(
            &spec,
            DeriveOptions {
                outputs: false,
                ..Default::default()
            },
        );
        let tok = tables::emit_table_outputs(&spec, &eom);
        let file: syn::File = syn::parse2(tok.items.clone())
            .unwrap_or_else(|e| panic!("{label}: items do not parse: {e}"));
        assert!(file.items.iter().any(|i| matches!(i,
            syn::Item::Static(s) if s.ident == "OUTPUT_TABLES")));
        // `outputs` at a hub state: a prescribed hub's ω and θ come from it.
        let block: syn::ItemImpl = syn::parse_str(&format!("impl M {{ {} }}", tok.method))
            .unwrap_or_else(|e| panic!("{label}: method does not parse: {e}"));
        let names: Vec<String> = block
            .items
            .iter()
            .filter_map(|i| match i {
                syn::ImplItem::Fn(f) => Some(f.sig.ident.to_string()),
                _ => None,
            })
            .collect();
        assert_eq!(names, ["outputs"], "{label}");
        let text = tok.method.to_string();
        if eom.free_hub {
            assert!(text.contains("u [0]") && text.contains("q [0]"), "{text}");
        } else {
            assert!(
                text.contains("hub . omega") && text.contains("hub . theta"),
                "{text}"
            );
        }
    }
}

/// One outputs() call for transverse [10, 10] (and, in release builds, [8, 4] and
/// [100, 1]): print only.
#[test]
fn timing_outputs() {
    let mut sizes = vec![[[10, 10], [2, 2], [2, 2]]];
    if !cfg!(debug_assertions) {
        sizes.push([[8, 4], [2, 2], [2, 2]]);
        sizes.push([[100, 1], [2, 1], [0, 0]]);
    }
    for modes in sizes {
        time_outputs(modes);
    }
}

fn time_outputs(modes: [[u32; 2]; 3]) {
    let spec = custom_model("timing", "first", true, modes, 0.0, 500.0);
    let t0 = Instant::now();
    let eom = kane::derive(
        &spec,
        DeriveOptions {
            outputs: false,
            ..Default::default()
        },
    );
    let t_derive = t0.elapsed();
    let t0 = Instant::now();
    let data = tables::output_tables(&spec, &eom, GridOptions::default());
    let t_tables = t0.elapsed();
    let t0 = Instant::now();
    let tokens = tables::emit_table_outputs(&spec, &eom);
    let t_emit = t0.elapsed();
    let source_len = tokens.items.to_string().len();
    let t = data.clone();
    let mut rng = Lcg::new(99);
    let st = random_state(&spec, &mut rng);
    let mut scratch = Vec::new();
    let first = fields::outputs_with_scratch(&t, &mut scratch, st.omega, st.theta, &st.q, &st.u);
    let (ptr, cap) = (scratch.as_ptr(), scratch.capacity());
    let reps = if cfg!(debug_assertions) { 5 } else { 500 };
    let t0 = Instant::now();
    let mut same = true;
    for _ in 0..reps {
        let o = fields::outputs_with_scratch(&t, &mut scratch, st.omega, st.theta, &st.q, &st.u);
        same &= o == first;
    }
    let per_call = t0.elapsed() / reps;
    assert!(same, "outputs are deterministic");
    assert_eq!(
        (ptr, cap),
        (scratch.as_ptr(), scratch.capacity()),
        "scratch reallocated"
    );
    let t0 = Instant::now();
    for _ in 0..reps {
        same &= fields::outputs(&t, st.omega, st.theta, &st.q, &st.u) == first;
    }
    let per_call_tls = t0.elapsed() / reps;
    assert!(same, "thread-local scratch gives the same outputs");
    println!(
        "transverse {:?} stretch {:?} {:?} ({} coordinates): grid {} x {} = {} points, \
         {} table values ({} kB of tokens); derive {t_derive:.2?}, tables {t_tables:.2?}, \
         emit {t_emit:.2?}; outputs() {per_call:.2?} per call (thread-local scratch \
         {per_call_tls:.2?}){}",
        modes[0],
        modes[1],
        modes[2],
        eom.dof,
        data.x.nodes.len(),
        data.y.nodes.len(),
        data.point_count(),
        data.table_len(),
        source_len / 1000,
        if cfg!(debug_assertions) {
            " [debug build]"
        } else {
            ""
        }
    );
}
