//! Table-driven outputs of `[[panel]]` models (docs/physics.md §10b):
//! `kanegen_codegen::internal::tables::panel_output_tables` + `kanegen_runtime::fields::
//! panel_outputs`, each panel's quadrature with its own tables and its tip mass's point
//! term with its own line rules.
//!
//! The evidence the tables are held to was not produced by them:
//! - the symbolic outputs of the derivation (evaluated by the expression graph) of
//!   multi-panel models with at most 8 transverse modes per panel, where both exist;
//! - a brute-force evaluation written here: every panel's R and Ṙ rotated into the hub's
//!   components by its mount angle, V = Ṙ + ω a2 × R there, the foreshortening integrals
//!   by a Gauss rule of their own at every point, the mode functions evaluated directly
//!   (so the mount angle's invariance is measured, not assumed);
//! - the same tables on a grid twice as fine;
//! - a free run of a model with more than 8 transverse modes per panel (full order: T + U
//!   and H conserved to the integrator's tolerance).
//!
//! `cargo test --release --test panel_output_tables -- --nocapture` prints the numbers.

use kanegen_cli::interpreted::Interpreted;
use kanegen_cli::simulate::{SimOptions, run_scene};
use kanegen_codegen::internal::kane::{self, DeriveOptions, EquationsOfMotion};
use kanegen_codegen::internal::tables;
use kanegen_codegen::model::{ModelSpec, parse_model};
use kanegen_codegen::modes;
use kanegen_codegen::plan::Outputs;
use kanegen_core::ModeFamily;
use kanegen_core::grid::{GridOptions, PanelSetTables};
use kanegen_core::quadrature::gauss_legendre;
use kanegen_runtime::Model;
use kanegen_runtime::fields;
use kanegen_testkit::Lcg;

/// Agreement required between the tables and the symbolic outputs (as tests/output_tables.rs).
const AGREE: f64 = 1e-10;
/// Largest change allowed when the grid is doubled.
const CONVERGED: f64 = 1e-12;

/// One panel of a test model.
struct PanelDef {
    name: &'static str,
    mount_angle: f64,
    radius: f64,
    length: f64,
    width: f64,
    areal_density: f64,
    /// transverse, stretch_x, stretch_y.
    modes: [[u32; 2]; 3],
    polynomial: bool,
    /// (mass, [x, y]); `None`: no tip mass. An empty position: the default (the tip).
    tip: Option<(f64, Option<[f64; 2]>)>,
}

/// A model file of `panels` on a hub of inertia `inertia` (free) or spun up (prescribed).
fn model_text(name: &str, order: &str, free: bool, inertia: f64, panels: &[PanelDef]) -> String {
    let hub = if free {
        "motion = \"free\"".to_string()
    } else {
        "motion = \"spin_up\"\nsteady_rate = 3.0\nramp_time = 5.0".to_string()
    };
    let mut text = format!(
        "name = \"{name}\"\norder = \"{order}\"\n\n[hub]\n{hub}\ninertia = {inertia:?}\n\n"
    );
    for p in panels {
        let [t, sx, sy] = p.modes;
        text += &format!(
            "[[panel]]\nname = \"{}\"\nmount_angle = {:?}\nradius = {:?}\nlength = {:?}\n\
             width = {:?}\nthickness = 0.004\nyoungs_modulus = 7.0e10\npoisson_ratio = 0.3\n\
             areal_density = {:?}\n\n[panel.modes]\ntransverse = [{}, {}]\n\
             stretch_x = [{}, {}]\nstretch_y = [{}, {}]\n",
            p.name,
            p.mount_angle,
            p.radius,
            p.length,
            p.width,
            p.areal_density,
            t[0],
            t[1],
            sx[0],
            sx[1],
            sy[0],
            sy[1]
        );
        if p.polynomial {
            text += "transverse_family = \"polynomial\"\n";
        }
        if let Some((mass, at)) = p.tip {
            text += &format!("\n[panel.tip_mass]\nmass = {mass:?}\n");
            if let Some([x, y]) = at {
                text += &format!("position = [{x:?}, {y:?}]\n");
            }
        }
        text += "\n";
    }
    text
}

fn parse(name: &str, text: &str) -> ModelSpec {
    parse_model(&format!("{name}.toml"), text).unwrap_or_else(|e| panic!("{name}: {e:#?}\n{text}"))
}

/// Three models of at most 8 transverse modes per panel (so the derivation's symbolic
/// outputs exist): different mount angles, radii, sizes and densities; tip masses at the
/// tip, inside the plate, on its clamped edge and on a side; both stretch families with
/// their G_2; beam and polynomial transverse families.
fn symbolic_models() -> Vec<ModelSpec> {
    let wings = [
        PanelDef {
            name: "left",
            mount_angle: 0.7,
            radius: 0.3,
            length: 1.0,
            width: 0.5,
            areal_density: 7.5,
            modes: [[2, 3], [1, 2], [2, 2]],
            polynomial: false,
            tip: Some((0.8, Some([0.6, 0.35]))),
        },
        PanelDef {
            name: "right",
            mount_angle: 2.9,
            radius: 0.8,
            length: 1.4,
            width: 0.6,
            areal_density: 5.0,
            modes: [[3, 2], [2, 1], [1, 2]],
            polynomial: false,
            tip: Some((1.5, None)),
        },
    ];
    let three = [
        PanelDef {
            name: "wing",
            mount_angle: -1.1,
            radius: 0.5,
            length: 2.0,
            width: 0.8,
            areal_density: 4.0,
            modes: [[4, 2], [2, 2], [1, 1]],
            polynomial: true,
            tip: Some((2.0, Some([2.0, 0.7]))),
        },
        PanelDef {
            name: "boom",
            mount_angle: 1.6,
            radius: 0.2,
            length: 1.2,
            width: 0.2,
            areal_density: 3.0,
            modes: [[5, 1], [2, 1], [0, 0]],
            polynomial: false,
            tip: Some((0.4, Some([0.0, 0.05]))),
        },
        PanelDef {
            name: "mast",
            mount_angle: 4.0,
            radius: 0.0,
            length: 0.9,
            width: 0.4,
            areal_density: 6.0,
            modes: [[2, 2], [1, 2], [1, 2]],
            polynomial: false,
            tip: None,
        },
    ];
    let mixed = [
        PanelDef {
            name: "a",
            mount_angle: 0.0,
            radius: 0.4,
            length: 1.0,
            width: 0.7,
            areal_density: 7.5,
            modes: [[2, 4], [1, 1], [1, 2]],
            polynomial: false,
            tip: Some((1.0, Some([0.3, 0.7]))),
        },
        PanelDef {
            name: "b",
            mount_angle: std::f64::consts::PI,
            radius: 0.4,
            length: 1.0,
            width: 0.7,
            areal_density: 7.5,
            modes: [[3, 2], [0, 0], [2, 1]],
            polynomial: true,
            tip: Some((1.0, Some([0.95, 0.1]))),
        },
    ];
    vec![
        parse(
            "wings_full",
            &model_text("wings_full", "full", true, 30.0, &wings),
        ),
        parse(
            "three_first",
            &model_text("three_first", "first", false, 0.0, &three),
        ),
        parse(
            "mixed_zero",
            &model_text("mixed_zero", "zero", true, 5.0, &mixed),
        ),
    ]
}

/// Models with more than 8 transverse modes in a panel (table outputs by the plan).
fn large_models() -> Vec<ModelSpec> {
    let big = [
        PanelDef {
            name: "left",
            mount_angle: 0.0,
            radius: 1.0,
            length: 5.0,
            width: 2.0,
            areal_density: 5.0,
            modes: [[4, 3], [2, 1], [1, 1]],
            polynomial: false,
            tip: Some((5.0, None)),
        },
        PanelDef {
            name: "right",
            mount_angle: std::f64::consts::PI,
            radius: 1.0,
            length: 4.0,
            width: 2.5,
            areal_density: 5.0,
            modes: [[6, 5], [2, 2], [0, 0]],
            polynomial: true,
            tip: Some((3.0, Some([3.0, 0.4]))),
        },
        PanelDef {
            name: "boom",
            mount_angle: 1.5,
            radius: 0.5,
            length: 3.0,
            width: 0.3,
            areal_density: 2.0,
            modes: [[10, 1], [1, 1], [0, 0]],
            polynomial: false,
            tip: Some((1.0, Some([2.0, 0.15]))),
        },
    ];
    vec![parse(
        "big_first",
        &model_text("big_first", "first", true, 500.0, &big),
    )]
}

/// One state: ω, θ, deformation q and u.
struct State {
    omega: f64,
    theta: f64,
    q: Vec<f64>,
    u: Vec<f64>,
}

/// A random state with large deflections (foreshortening matters): each panel's
/// transverse coordinates up to 0.15 of its length in total, stretch up to 1e-2, speeds
/// of the same order per second.
fn random_state(spec: &ModelSpec, rng: &mut Lcg) -> State {
    let mut q = Vec::new();
    let mut u = Vec::new();
    for m in kane::modes_of(spec) {
        let p = spec.panels.iter().find(|p| p.name == m.panel).unwrap();
        let (n, amp) = match m.family {
            ModeFamily::Transverse => (p.modes.transverse, 0.15),
            ModeFamily::StretchX => (p.modes.stretch_x, 1e-2),
            ModeFamily::StretchY => (p.modes.stretch_y, 1e-2),
        };
        let per = amp * p.plate.length / f64::from(n[0] * n[1]);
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

/// Symbol values of the graph at `st`.
fn values(eom: &EquationsOfMotion, st: &State) -> Vec<f64> {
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
    values
}

/// (tip, energy, momentum) of the symbolic derivation at `st`.
fn symbolic(eom: &EquationsOfMotion, st: &State) -> [f64; 3] {
    let v = eom
        .graph
        .eval(&[eom.tip, eom.energy, eom.momentum], &values(eom, st));
    [v[0], v[1], v[2]]
}

fn table(t: &PanelSetTables, st: &State) -> [f64; 3] {
    let o = fields::panel_outputs(t, st.omega, st.theta, &st.q, &st.u);
    assert_eq!((o.omega, o.theta), (st.omega, st.theta));
    [o.tip, o.energy, o.momentum]
}

/// |a − b| relative to max(|a|, |b|, scale).
fn rel(a: f64, b: f64, scale: f64) -> f64 {
    let s = a.abs().max(b.abs()).max(scale);
    if s == 0.0 { 0.0 } else { (a - b).abs() / s }
}

/// Σ |c_k q_k| of the first panel's tip: the scale of its rounding.
fn tip_scale(t: &PanelSetTables, st: &State) -> f64 {
    let p = &t.panels[0].plate;
    let nt = p.transverse.len();
    let start = p.deformation_count() - nt;
    p.tip
        .iter()
        .zip(&st.q[start..start + nt])
        .map(|(c, q)| (c * q).abs())
        .sum()
}

fn derive(spec: &ModelSpec, outputs: bool) -> EquationsOfMotion {
    kane::derive(
        spec,
        DeriveOptions {
            outputs,
            ..Default::default()
        },
    )
}

#[test]
fn panel_tables_match_the_symbolic_outputs() {
    let mut worst = [0.0f64; 3];
    for spec in symbolic_models() {
        assert_eq!(spec.plan().outputs, Outputs::Symbolic, "{}", spec.name);
        let eom = derive(&spec, true);
        let t = tables::panel_output_tables(&spec, &eom, GridOptions::default());
        assert_eq!(t.panels.len(), spec.panels.len());
        let mut rng = Lcg::new(0x7AB1E ^ spec.name.len() as u64);
        let mut model_worst = [0.0f64; 3];
        for _ in 0..20 {
            let st = random_state(&spec, &mut rng);
            let s = symbolic(&eom, &st);
            let v = table(&t, &st);
            let e = [
                rel(s[0], v[0], tip_scale(&t, &st)),
                rel(s[1], v[1], 0.0),
                rel(s[2], v[2], 0.0),
            ];
            for k in 0..3 {
                model_worst[k] = model_worst[k].max(e[k]);
                assert!(
                    e[k] <= AGREE,
                    "{}: output {k} (tip, energy, momentum): symbolic {} vs tables {} \
                     (relative {:.2e})",
                    spec.name,
                    s[k],
                    v[k],
                    e[k]
                );
            }
        }
        let grids: Vec<String> = t
            .panels
            .iter()
            .map(|p| format!("{}x{}", p.plate.x.len(), p.plate.y.len()))
            .collect();
        println!(
            "{:<12} grids {:<22} measured rel. error tip {:.1e} energy {:.1e} momentum {:.1e} \
             (asserted <= {AGREE:.0e})",
            spec.name,
            grids.join(", "),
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

// ---------------------------------------------------------------------------------------
// Brute force in the hub's components
// ---------------------------------------------------------------------------------------

/// Composite Gauss–Legendre rule on [0, end]: `panels` panels of `p` points.
fn rule(end: f64, panels: usize, p: usize) -> Vec<(f64, f64)> {
    let (s, w) = gauss_legendre(p);
    let h = end / panels as f64;
    (0..panels)
        .flat_map(|k| {
            s.iter()
                .zip(&w)
                .map(move |(sk, wk)| ((k as f64 + sk) * h, wk * h))
                .collect::<Vec<_>>()
        })
        .collect()
}

/// Panels of 16 points that keep κ = ω h / 2 ≤ 5 for total frequency `omega` over a
/// unit interval (16-point Gauss is then exact to ~1e-13 for e^{iωx}).
fn panels_for(omega: f64) -> usize {
    ((omega / 10.0).ceil() as usize).max(1)
}

/// The plate point (x, y) of a panel with the exact kinematics, in the panel's own
/// components: the deformation fields from the mode functions directly, the
/// foreshortening integrals by Gauss rules of their own along the two lines through the
/// point.
struct PanelState<'a> {
    modes: Vec<&'a kane::Mode>,
    q: &'a [f64],
    u: &'a [f64],
    a: f64,
    b: f64,
    r0: f64,
    /// Highest frequency of the x- and the y-functions.
    beta: (f64, f64),
}

impl PanelState<'_> {
    /// (Σ q_k ∂φ_k, Σ u_k ∂φ_k) with derivatives (dx, dy) over the modes of `family`.
    fn field(&self, family: ModeFamily, x: f64, y: f64, dx: u8, dy: u8) -> (f64, f64) {
        let scale = self.a.powi(i32::from(dx)) * self.b.powi(i32::from(dy));
        let (mut f, mut fd) = (0.0, 0.0);
        for (k, m) in self.modes.iter().enumerate() {
            if m.family != family {
                continue;
            }
            let v = modes::eval(m.xfn(dx), x / self.a) * modes::eval(m.yfn(dy), y / self.b) / scale;
            f += self.q[k] * v;
            fd += self.u[k] * v;
        }
        (f, fd)
    }

    /// (R, Ṙ) in the panel's components at (x, y).
    fn kinematics(&self, x: f64, y: f64) -> ([f64; 3], [f64; 3]) {
        use ModeFamily::*;
        // ∫₀ˣ u3_x², ∫₀ˣ u3_x u̇3_x along y; ∫₀ʸ u3_y², ∫₀ʸ u3_y u̇3_y along x (products of
        // two functions).
        let (mut fx, mut fxd, mut fy, mut fyd) = (0.0, 0.0, 0.0, 0.0);
        for (xs, w) in rule(x, panels_for(2.0 * self.beta.0), 16) {
            let (g, gd) = self.field(Transverse, xs, y, 1, 0);
            fx += w * g * g;
            fxd += w * g * gd;
        }
        for (ys, w) in rule(y, panels_for(2.0 * self.beta.1), 16) {
            let (g, gd) = self.field(Transverse, x, ys, 0, 1);
            fy += w * g * g;
            fyd += w * g * gd;
        }
        let (s, sd) = self.field(StretchX, x, y, 0, 0);
        let (r, rd) = self.field(StretchY, x, y, 0, 0);
        let (w, wd) = self.field(Transverse, x, y, 0, 0);
        (
            [self.r0 + x + s - 0.5 * fx, y + r - 0.5 * fy, w],
            [sd - fxd, rd - fyd, wd],
        )
    }
}

/// (T, H) of the model at `st` by brute force in the hub's components, once for each set
/// of mount angles in `angles` (one angle per panel): each panel's R and Ṙ turned by its
/// angle about a2, V = Ṙ + ω a2 × R, T = ½ J ω² + Σ ½ ∫∫ ρ V·V dA + ½ m V·V at each tip
/// mass, H = J ω + Σ ∫∫ ρ (R × V)·a2 dA + m (R × V)·a2.
fn brute_force(spec: &ModelSpec, st: &State, angles: &[Vec<f64>]) -> Vec<(f64, f64)> {
    let all = kane::modes_of(spec);
    let omega = st.omega;
    let j = spec.hub.inertia;
    let mut out = vec![(0.5 * j * omega * omega, j * omega); angles.len()];
    let mut add = |p: usize, r: [f64; 3], rd: [f64; 3], weight: f64| {
        for (set, o) in angles.iter().zip(out.iter_mut()) {
            // The panel's frame is the hub's turned by its mount angle about a2.
            let (c, s) = (set[p].cos(), set[p].sin());
            let turn = |v: [f64; 3]| [c * v[0] + s * v[2], v[1], -s * v[0] + c * v[2]];
            let (r, rd) = (turn(r), turn(rd));
            // a2 × R = (R3, 0, −R1).
            let v = [rd[0] + omega * r[2], rd[1], rd[2] - omega * r[0]];
            o.0 += 0.5 * weight * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            o.1 += weight * (r[2] * v[0] - r[0] * v[2]);
        }
    };
    let mut start = 0;
    for (k, p) in spec.panels.iter().enumerate() {
        let n = p.dof();
        let modes: Vec<&kane::Mode> = all.iter().filter(|m| m.panel == p.name).collect();
        let beta = modes.iter().fold((0.0f64, 0.0f64), |b, m| {
            (b.0.max(m.xfn(0).frequency()), b.1.max(m.yfn(0).frequency()))
        });
        let ps = PanelState {
            modes,
            q: &st.q[start..start + n],
            u: &st.u[start..start + n],
            a: p.plate.length,
            b: p.plate.width,
            r0: p.radius,
            beta,
        };
        start += n;
        let rho = p.plate.areal_density;
        // T and H densities: products of up to 6 functions.
        for (x, wx) in rule(ps.a, panels_for(6.0 * beta.0), 16) {
            for (y, wy) in rule(ps.b, panels_for(6.0 * beta.1), 16) {
                let (r, rd) = ps.kinematics(x, y);
                add(k, r, rd, rho * wx * wy);
            }
        }
        if let Some(tip) = p.tip_mass {
            let (r, rd) = ps.kinematics(tip.position[0], tip.position[1]);
            add(k, r, rd, tip.mass);
        }
    }
    out
}

/// The mount angles do not change T or H: the brute force in the hub's components (each
/// panel turned by its angle, the file's and two other sets) against the symbolic outputs
/// (which the derivation forms in each panel's own components) and the tables.
#[test]
fn mount_angles_leave_energy_and_momentum_unchanged() {
    let mut worst = [0.0f64; 2];
    for spec in symbolic_models() {
        let eom = derive(&spec, true);
        let t = tables::panel_output_tables(&spec, &eom, GridOptions::default());
        let file: Vec<f64> = spec.panels.iter().map(|p| p.mount_angle).collect();
        let angles = [
            file.clone(),
            file.iter().map(|_| 0.0).collect(),
            (0..file.len()).map(|i| 1.9 * i as f64 - 2.4).collect(),
        ];
        let mut rng = Lcg::new(0xB00F ^ spec.name.len() as u64);
        for _ in 0..3 {
            let st = random_state(&spec, &mut rng);
            let s = symbolic(&eom, &st);
            let u = eom.strain_energy.eval(&values(&eom, &st));
            let tab = table(&t, &st);
            for (set, (bt, bh)) in angles.iter().zip(brute_force(&spec, &st, &angles)) {
                let (e_e, e_h) = (rel(bt + u, s[1], 0.0), rel(bh, s[2], 0.0));
                worst = [worst[0].max(e_e), worst[1].max(e_h)];
                assert!(
                    e_e <= 1e-9 && e_h <= 1e-9,
                    "{} (angles {set:?}): brute force T + U {} H {} vs symbolic {} {} \
                     ({e_e:.1e}, {e_h:.1e})",
                    spec.name,
                    bt + u,
                    bh,
                    s[1],
                    s[2]
                );
                assert!(
                    rel(bt + u, tab[1], 0.0) <= 1e-9 && rel(bh, tab[2], 0.0) <= 1e-9,
                    "{} (angles {set:?}): brute force vs tables",
                    spec.name
                );
            }
        }
    }
    println!(
        "brute force in hub components (the file's mount angles and two other sets) vs \
         symbolic: measured energy {:.1e}, momentum {:.1e} (asserted <= 1e-9)",
        worst[0], worst[1]
    );
}

#[test]
fn doubling_the_grid_changes_nothing_for_panels() {
    let mut models = symbolic_models();
    models.extend(large_models());
    for spec in models {
        let eom = derive(&spec, false);
        let t1 = tables::panel_output_tables(&spec, &eom, GridOptions::default());
        let t2 = tables::panel_output_tables(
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
                    "{}: output {k} changes by {e:.2e} when the grid is doubled",
                    spec.name
                );
            }
            assert_eq!(a[0], b[0], "tip does not depend on the grid");
        }
        let points: usize = t1.panels.iter().map(|p| p.plate.point_count()).sum();
        let doubled: usize = t2.panels.iter().map(|p| p.plate.point_count()).sum();
        println!(
            "{:<12} {points:>6} points, doubled {doubled:>6}: measured change {worst:.1e} \
             (asserted < {CONVERGED:.0e})",
            spec.name
        );
    }
}

/// The tables the generated code builds from its emitted specs are the generator's, and
/// the emitted items parse and call `panel_outputs`.
#[test]
fn emitted_panel_specs_rebuild_the_tables() {
    for spec in large_models() {
        assert_eq!(spec.plan().outputs, Outputs::Tables, "{}", spec.name);
        let eom = derive(&spec, false);
        let k = tables::strain_stiffness(&eom);
        let specs = tables::panel_grid_specs(&spec, &k);
        let rebuilt = fields::build_panel_tables(spec.hub.inertia, &specs);
        assert_eq!(
            rebuilt,
            tables::panel_output_tables(&spec, &eom, GridOptions::default())
        );
        // The blocks hold every entry of K once.
        let blocks: usize = specs.iter().map(|s| s.grid.stiffness.len()).sum();
        assert_eq!(blocks, k.len());
        let tok = tables::emit_table_outputs(&spec, &eom);
        let file: syn::File = syn::parse2(tok.items.clone()).expect("items parse");
        assert!(file.items.iter().any(|i| matches!(i,
            syn::Item::Static(s) if s.ident == "OUTPUT_TABLES")));
        let text = tok.method.to_string();
        assert!(
            text.contains("panel_outputs") && text.contains("u [0]"),
            "{text}"
        );
        syn::parse_str::<syn::ItemImpl>(&format!("impl M {{ {text} }}")).expect("method parses");
    }
}

/// A free hub with two wings of [3, 3] transverse modes (plus stretch) and tip masses at
/// full order, so the plan evaluates its outputs from tables: T + U and H along a free run
/// stay at their initial values to the integrator's tolerance (the full order conserves
/// both exactly in continuous time, docs/physics.md §5).
#[test]
fn a_free_run_of_wings_above_eight_modes_conserves_energy_and_momentum() {
    let wing = |name, mount_angle, tip| PanelDef {
        name,
        mount_angle,
        radius: 1.0,
        length: 5.0,
        width: 2.0,
        areal_density: 5.0,
        modes: [[3, 3], [0, 0], [0, 0]],
        polynomial: false,
        tip,
    };
    let text = model_text(
        "wings33",
        "full",
        true,
        500.0,
        &[
            wing("left", 0.0, Some((5.0, None))),
            wing("right", std::f64::consts::PI, Some((8.0, Some([4.0, 1.5])))),
        ],
    );
    // A deflected start spinning the hub: [panel.initial] of both wings, ω(0).
    let text = text.replace(
        "[[panel]]\nname = \"right\"",
        "[panel.initial]\ntransverse = [0.2, 0.0, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n\
         transverse_rate = [0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n\n\
         [[panel]]\nname = \"right\"",
    ) + "[panel.initial]\ntransverse = [-0.1, 0.05, 0.0, 0.02, 0.0, 0.0, 0.0, 0.0, 0.0]\n\n\
         [initial]\nomega = 0.3\n";
    let spec = parse("wings33", &text);
    assert_eq!(spec.plan().outputs, Outputs::Tables);
    let start = std::time::Instant::now();
    let model = Interpreted::derive(&spec, "wings33.toml", &text);
    let derived = start.elapsed();
    let r = run_scene(
        &model,
        &SimOptions {
            t_end: Some(5.0),
            integrator: Some("dop853".into()),
            rtol: Some(1e-11),
            atol: Some(1e-12),
            dt_out: Some(0.1),
            ..SimOptions::default()
        },
    )
    .expect("the run completes");
    let ran = start.elapsed() - derived;
    let b = r.balance;
    let (_, e_max) = b.energy_relative();
    let (_, h_max) = b.momentum_relative();
    // The hub's rate and the wings' tips swing (the run exchanges energy between them).
    let col = |name: &str| {
        let k = r.table.header.iter().position(|h| h == name).unwrap();
        let v: Vec<f64> = r.table.rows.iter().map(|row| row[k]).collect();
        let (lo, hi) = v
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        hi - lo
    };
    let (omega_swing, tip_swing) = (col("omega"), col("tip_right"));
    assert!(
        omega_swing > 1e-3 && tip_swing > 0.1,
        "ω swings by {omega_swing}, the right tip by {tip_swing}"
    );
    let o0 = model.outputs(
        model.info().hub_at(0.0),
        model.info().initial_q,
        model.info().initial_u,
    );
    println!(
        "wings33 (full order, 2 x [3, 3], tip masses; dop853 rtol 1e-11, 5 s, {} steps): \
         E0 = {:.6e} J, H0 = {:.6e} N m s; measured |E - E0| {e_max:.1e}, |H - H0| {h_max:.1e} \
         of their scales (asserted <= 1e-8); ω swings by {omega_swing:.2e} rad/s, the right tip \
         by {tip_swing:.2} m; derived in {derived:.1?}, ran in {ran:.1?}",
        b.steps, o0.energy, o0.momentum
    );
    assert!(e_max <= 1e-8, "energy drifts by {e_max:e} of its scale");
    assert!(h_max <= 1e-8, "momentum drifts by {h_max:e} of its scale");
}

/// The compiled `models/wings_many_modes.toml` (two wings of [4, 3], tip masses, first
/// order): its generated outputs are the tables' (built here by the generator's function,
/// bit for bit) and the derivation's symbolic outputs (to [`AGREE`]). A free run by its
/// generated code does not conserve the exact T + U and H (the equations are truncated,
/// docs/physics.md §5): their residuals are the truncation, at least quadratic in the
/// deformation (the first order keeps every term of degree 0 and 1), so they fall at least
/// as the square of the deflection: measured on the file's start (not ω(0)) scaled by 1,
/// 1/2, 1/4.
#[test]
fn the_compiled_wings_outputs_are_the_tables() {
    use kanegen_runtime::balance::Balance;
    use kanegen_runtime::integrate::{
        OutputSpec, Run, Settings, State as Start, by_method, simulate_observing_steps,
    };
    use std::ops::ControlFlow;
    let name = "wings_many_modes";
    let model = kanegen::find(name).expect("wings_many_modes is compiled");
    let spec = kanegen_testkit::spec(name);
    assert_eq!(spec.plan().outputs, Outputs::Tables);
    let eom = derive(&spec, true);
    let t = tables::panel_output_tables(&spec, &eom, GridOptions::default());
    let mut rng = Lcg::new(5);
    let mut worst = [0.0f64; 3];
    for _ in 0..10 {
        let st = random_state(&spec, &mut rng);
        let q: Vec<f64> = std::iter::once(st.theta)
            .chain(st.q.iter().copied())
            .collect();
        let u: Vec<f64> = std::iter::once(st.omega)
            .chain(st.u.iter().copied())
            .collect();
        let o = model.outputs(model.info().hub_at(0.0), &q, &u);
        let v = table(&t, &st);
        assert_eq!([o.tip, o.energy, o.momentum], v, "generated vs tables");
        let s = symbolic(&eom, &st);
        let e = [
            rel(s[0], v[0], tip_scale(&t, &st)),
            rel(s[1], v[1], 0.0),
            rel(s[2], v[2], 0.0),
        ];
        for k in 0..3 {
            worst[k] = worst[k].max(e[k]);
        }
        assert!(e.iter().all(|&e| e <= AGREE), "{e:?}");
    }
    println!(
        "{name}: generated outputs = tables bit for bit; vs symbolic measured tip {:.1e} \
         energy {:.1e} momentum {:.1e} (asserted <= {AGREE:.0e})",
        worst[0], worst[1], worst[2]
    );
    let info = model.info();
    let settings = Settings {
        rtol: 1e-11,
        atol: 1e-12,
        ..Settings::from_defaults(&info.simulation)
    };
    let residuals = |scale: f64| {
        let q0: Vec<f64> = info
            .initial_q
            .iter()
            .enumerate()
            .map(|(k, &v)| if k == 0 { v } else { scale * v })
            .collect();
        let u0: Vec<f64> = info
            .initial_u
            .iter()
            .enumerate()
            .map(|(k, &v)| if k == 0 { v } else { scale * v })
            .collect();
        let mut integ = by_method(kanegen_runtime::Method::Dop853, &settings).unwrap();
        let mut b = Balance::new(model, vec![0.0; info.dof() * info.dof()], 0.0, &q0, &u0);
        simulate_observing_steps(
            model,
            integ.as_mut(),
            &Run {
                start: Some(Start {
                    t: 0.0,
                    q: q0.clone(),
                    u: u0.clone(),
                }),
                ..Run::new(1.0, OutputSpec::Steps)
            },
            &mut |_, _, _| ControlFlow::Continue(()),
            &mut |model, i| b.step(model, i),
            None,
        )
        .unwrap();
        let s = b.summary();
        (s.energy_max, s.momentum_max)
    };
    let r: Vec<(f64, f64)> = [1.0, 0.5, 0.25].into_iter().map(residuals).collect();
    let rates: Vec<(f64, f64)> = r
        .windows(2)
        .map(|w| ((w[0].0 / w[1].0).log2(), (w[0].1 / w[1].1).log2()))
        .collect();
    println!(
        "{name}: free run 1 s, dop853 rtol 1e-11, start scaled by 1, 1/2, 1/4: max |E - E0| \
         {:.2e}, {:.2e}, {:.2e} J, max |H - H0| {:.2e}, {:.2e}, {:.2e} N m s; measured \
         exponents E {:.2}, {:.2}, H {:.2}, {:.2} (asserted >= 1.8)",
        r[0].0,
        r[1].0,
        r[2].0,
        r[0].1,
        r[1].1,
        r[2].1,
        rates[0].0,
        rates[1].0,
        rates[0].1,
        rates[1].1
    );
    assert!(
        rates.iter().all(|&(e, h)| e >= 1.8 && h >= 1.8),
        "the residuals must be the truncation's, at least quadratic in the deflection: \
         {rates:?}"
    );
}
