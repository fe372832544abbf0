//! Conservation laws of the full-order free-hub model (docs/physics.md §5) and closed-form
//! checks of the outputs (docs/physics.md §6).
//!
//! The accelerations u̇ come from the GENERATED code (M u̇ = f solved here by Gaussian
//! elimination); the partial derivatives of E and H are exact, taken symbolically on the
//! expression graph of the same model derived in the test. With τ = 0 the full order
//! conserves T + U and H exactly in continuous time, so dE/dt and dH/dt vanish to
//! rounding; the first and zero orders (negative controls) do not.

use kanegen_codegen::internal::kane::EquationsOfMotion;
use kanegen_codegen::model::ModelSpec;
use kanegen_runtime::Model;

// ---------------------------------------------------------------------------------------
// Helpers (each test file is its own crate; the random generator is in tests/common).
// ---------------------------------------------------------------------------------------

mod common;
use common::Lcg;

struct Derived {
    model: &'static dyn Model,
    spec: ModelSpec,
    eom: EquationsOfMotion,
}

fn load(name: &str) -> Derived {
    let model = kanegen::find(name).unwrap_or_else(|| panic!("model {name} is not compiled"));
    let spec = kanegen_testkit::spec(name);
    let eom = kanegen_codegen::internal::kane::derive(&spec, Default::default());
    assert_eq!(eom.dof, model.info().dof(), "{name}: dof");
    Derived { model, spec, eom }
}

/// Symbol values for the graph: every symbol NaN except q, u (and ω = u0 for a free hub),
/// so an expression that reads anything else shows up as NaN.
fn values(eom: &EquationsOfMotion, q: &[f64], u: &[f64]) -> Vec<f64> {
    assert!(eom.free_hub, "these tests use free-hub models");
    let mut v = vec![f64::NAN; eom.graph.symbol_count()];
    for i in 0..eom.dof {
        v[eom.q[i] as usize] = q[i];
        v[eom.u[i] as usize] = u[i];
    }
    v
}

/// Solve A x = b (A n×n column-major) by Gaussian elimination with partial pivoting.
fn solve(n: usize, a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut m = a.to_vec();
    let mut x = b.to_vec();
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| m[i + k * n].abs().total_cmp(&m[j + k * n].abs()))
            .unwrap();
        assert!(m[p + k * n] != 0.0, "singular mass matrix");
        if p != k {
            for c in 0..n {
                m.swap(k + c * n, p + c * n);
            }
            x.swap(k, p);
        }
        for i in k + 1..n {
            let l = m[i + k * n] / m[k + k * n];
            if l == 0.0 {
                continue;
            }
            for c in k..n {
                m[i + c * n] -= l * m[k + c * n];
            }
            x[i] -= l * x[k];
        }
    }
    for k in (0..n).rev() {
        let mut s = x[k];
        for c in k + 1..n {
            s -= m[k + c * n] * x[c];
        }
        x[k] = s / m[k + k * n];
    }
    x
}

/// A random state: θ in (−π, π), ω of order 1, deformation of order 0.05–0.3 (signed),
/// deformation rates of order 0.05–1.
fn random_state(rng: &mut Lcg, n: usize, def_lo: f64, def_hi: f64) -> (Vec<f64>, Vec<f64>) {
    let mut q = vec![0.0; n];
    let mut u = vec![0.0; n];
    q[0] = rng.range(-std::f64::consts::PI, std::f64::consts::PI);
    u[0] = rng.signed(0.5, 2.0);
    for i in 1..n {
        q[i] = rng.signed(def_lo, def_hi);
        u[i] = rng.signed(0.05, 1.0);
    }
    (q, u)
}

/// Exact gradients of E and H: (∂E/∂q, ∂E/∂u, ∂H/∂q, ∂H/∂u) as graph ids.
struct Gradients {
    de_dq: Vec<kanegen_codegen::internal::expr::Id>,
    de_du: Vec<kanegen_codegen::internal::expr::Id>,
    dh_dq: Vec<kanegen_codegen::internal::expr::Id>,
    dh_du: Vec<kanegen_codegen::internal::expr::Id>,
}

fn gradients(eom: &mut EquationsOfMotion) -> Gradients {
    let (e, h) = (eom.energy, eom.momentum);
    let (qs, us) = (eom.q.clone(), eom.u.clone());
    let g = &mut eom.graph;
    Gradients {
        de_dq: qs.iter().map(|&s| g.diff(e, s)).collect(),
        de_du: us.iter().map(|&s| g.diff(e, s)).collect(),
        dh_dq: qs.iter().map(|&s| g.diff(h, s)).collect(),
        dh_du: us.iter().map(|&s| g.diff(h, s)).collect(),
    }
}

/// (dX/dt, Σ|terms|) for X = E and X = H along q̇ = u, u̇ = M⁻¹ f of the generated model.
struct Rates {
    de: f64,
    de_scale: f64,
    dh: f64,
    dh_scale: f64,
}

fn rates(d: &Derived, grads: &Gradients, q: &[f64], u: &[f64]) -> Rates {
    let n = d.eom.dof;
    let mut m = vec![0.0; n * n];
    let mut f = vec![0.0; n];
    d.model.mass(d.model.info().hub_at(0.0), q, &mut m);
    d.model.forcing(d.model.info().hub_at(0.0), q, u, &mut f);
    let ud = solve(n, &m, &f);
    // Residual of the solve, as a guard on the linear algebra itself.
    for r in 0..n {
        let mut s = -f[r];
        let mut scale = f[r].abs();
        for c in 0..n {
            s += m[r + c * n] * ud[c];
            scale += (m[r + c * n] * ud[c]).abs();
        }
        assert!(
            s.abs() <= 1e-12 * scale,
            "solve residual {s:e} (scale {scale:e})"
        );
    }
    let vals = values(&d.eom, q, u);
    let ev = |ids: &[kanegen_codegen::internal::expr::Id]| d.eom.graph.eval(ids, &vals);
    let (eq, eu, hq, hu) = (
        ev(&grads.de_dq),
        ev(&grads.de_du),
        ev(&grads.dh_dq),
        ev(&grads.dh_du),
    );
    let mut out = Rates {
        de: 0.0,
        de_scale: 0.0,
        dh: 0.0,
        dh_scale: 0.0,
    };
    for i in 0..n {
        for t in [eq[i] * u[i], eu[i] * ud[i]] {
            out.de += t;
            out.de_scale += t.abs();
        }
        for t in [hq[i] * u[i], hu[i] * ud[i]] {
            out.dh += t;
            out.dh_scale += t.abs();
        }
    }
    assert!(
        out.de.is_finite() && out.dh.is_finite() && out.de_scale > 0.0 && out.dh_scale > 0.0,
        "non-finite or degenerate rates"
    );
    out
}

// ---------------------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------------------

/// Full order, free hub, τ = 0: dE/dt = 0 and dH/dt = 0 at 20 random states, to 1e-10 of
/// the sum of the magnitudes of the terms.
#[test]
fn full_order_conserves_energy_and_momentum() {
    check_conservation("seed_free_full");
}

/// The same for the polynomial transverse family (docs/physics.md §13).
#[test]
fn full_order_polynomial_family_conserves_energy_and_momentum() {
    let d = load("poly_free_full");
    assert_eq!(
        d.spec.modes.transverse_family,
        kanegen_codegen::model::TransverseFamily::Polynomial
    );
    check_conservation("poly_free_full");
}

/// A model file derived here and evaluated by the CLI's interpreter (the same code path
/// as `kanegen simulate FILE.toml`), for orders and layouts no compiled model has.
fn load_text(name: &str, text: &str) -> Derived {
    let spec = kanegen_codegen::model::parse_model(name, text).expect("valid model");
    let model = kanegen_cli::interpreted::Interpreted::derive(&spec, name, text);
    let model: &'static dyn Model = Box::leak(Box::new(model));
    let eom = kanegen_codegen::internal::kane::derive(&spec, Default::default());
    assert_eq!(eom.dof, model.info().dof(), "{name}: dof");
    Derived { model, spec, eom }
}

/// A free plate at the nonlinear order (docs/physics.md §10c) with width modes (so A, B, the
/// membrane shear N and the plate's curvature terms are all there) and an offset radius.
const NONLINEAR_PLATE: &str = r#"
name = "nonlinear_free_plate"
order = "nonlinear"
[hub]
motion = "free"
inertia = 500.0
radius = 0.3
[plate]
length = 4.0
width = 1.5
thickness = 0.003
youngs_modulus = 7.0e10
poisson_ratio = 0.3
areal_density = 8.1
[modes]
transverse = [2, 3]
stretch_x = [2, 2]
stretch_y = [1, 2]
"#;

/// Two unequal panels with tip masses at the nonlinear order (the tip masses' point terms
/// of the quartic kernels).
const NONLINEAR_PANELS: &str = r#"
name = "nonlinear_free_panels"
order = "nonlinear"
[hub]
motion = "free"
inertia = 300.0
radius = 0.5
[[panel]]
name = "wing"
length = 4.0
width = 1.5
thickness = 0.003
youngs_modulus = 7.0e10
poisson_ratio = 0.3
areal_density = 8.1
[panel.modes]
transverse = [2, 2]
stretch_x = [1, 1]
[panel.tip_mass]
mass = 3.0
position = [4.0, 0.4]
[[panel]]
name = "boom"
length = 6.0
width = 0.2
thickness = 0.01
youngs_modulus = 7.0e10
poisson_ratio = 0.0
areal_density = 20.0
mount_angle = 1.0
[panel.modes]
transverse = [3, 1]
stretch_x = [2, 1]
[panel.tip_mass]
mass = 2.0
"#;

/// Nonlinear order, free hub, τ = 0: its equations are those of T₄ − U₄, so T₄ + U₄ and
/// H₄ (what it reports) are conserved exactly: dE/dt = dH/dt = 0 to 1e-10 at 20 random
/// states, as for the full order.
#[test]
fn nonlinear_order_conserves_its_energy_and_momentum() {
    for (name, text) in [
        ("nonlinear_free_plate", NONLINEAR_PLATE),
        ("nonlinear_free_panels", NONLINEAR_PANELS),
    ] {
        let d = load_text(name, text);
        check_derived_conservation(d, name);
    }
}

/// Negative control of the test above: the nonlinear equations do not conserve the full
/// order's E and H (the second-order geometry's), at deformations of this size.
#[test]
fn nonlinear_equations_do_not_conserve_the_full_orders_energy() {
    let d = load_text("nonlinear_free_plate", NONLINEAR_PLATE);
    let full_text = NONLINEAR_PLATE.replace("order = \"nonlinear\"", "order = \"full\"");
    let full_spec = kanegen_codegen::model::parse_model("full", &full_text).expect("valid");
    let mut full = Derived {
        model: d.model,
        spec: full_spec.clone(),
        eom: kanegen_codegen::internal::kane::derive(&full_spec, Default::default()),
    };
    let grads = gradients(&mut full.eom);
    let mut rng = Lcg::new(3);
    let mut worst = 0.0f64;
    for _ in 0..5 {
        let (q, u) = random_state(&mut rng, full.eom.dof, 0.1, 0.3);
        let r = rates(&full, &grads, &q, &u);
        worst = worst.max(r.de.abs() / r.de_scale);
    }
    eprintln!("nonlinear dynamics, full-order E: max relative dE/dt {worst:e}");
    assert!(
        worst > 1e-6,
        "relative dE/dt {worst:e}: the check cannot tell the orders apart"
    );
}

fn check_conservation(name: &str) {
    let d = load(name);
    assert_eq!(d.spec.order, kanegen_codegen::model::Order::Full);
    check_derived_conservation(d, name);
}

fn check_derived_conservation(mut d: Derived, name: &str) {
    assert!(d.eom.free_hub);
    let grads = gradients(&mut d.eom);
    let n = d.eom.dof;
    let mut rng = Lcg::new(1);
    let (mut worst_e, mut worst_h) = (0.0f64, 0.0f64);
    for k in 0..20 {
        let (q, u) = random_state(&mut rng, n, 0.05, 0.3);
        let r = rates(&d, &grads, &q, &u);
        worst_e = worst_e.max(r.de.abs() / r.de_scale);
        worst_h = worst_h.max(r.dh.abs() / r.dh_scale);
        assert!(
            r.de.abs() <= 1e-10 * r.de_scale,
            "state {k}: dE/dt = {:e}, scale {:e} (rel {:e}); q = {q:?}, u = {u:?}",
            r.de,
            r.de_scale,
            r.de.abs() / r.de_scale
        );
        assert!(
            r.dh.abs() <= 1e-10 * r.dh_scale,
            "state {k}: dH/dt = {:e}, scale {:e} (rel {:e}); q = {q:?}, u = {u:?}",
            r.dh,
            r.dh_scale,
            r.dh.abs() / r.dh_scale
        );
    }
    eprintln!("{name}: max relative dE/dt {worst_e:e}, dH/dt {worst_h:e}");
}

/// Negative control: the truncated orders do not conserve the exact E (nor H) at a state
/// with sizeable deformation, so the test above is able to fail.
#[test]
fn truncated_orders_do_not_conserve() {
    for name in ["seed_free_fast", "seed_free_fast_zero"] {
        let mut d = load(name);
        assert_ne!(d.spec.order, kanegen_codegen::model::Order::Full);
        let grads = gradients(&mut d.eom);
        let n = d.eom.dof;
        let mut rng = Lcg::new(2);
        let mut worst_e = 0.0f64;
        let mut worst_h = 0.0f64;
        for _ in 0..5 {
            let (q, u) = random_state(&mut rng, n, 0.2, 0.3);
            let r = rates(&d, &grads, &q, &u);
            worst_e = worst_e.max(r.de.abs() / r.de_scale);
            worst_h = worst_h.max(r.dh.abs() / r.dh_scale);
        }
        // The scene's own initial state (q3_(1,1) = 0.25, ω = 1.6, at rest otherwise).
        let info = d.model.info();
        let r = rates(&d, &grads, info.initial_q, info.initial_u);
        eprintln!(
            "{name}: initial state: relative dE/dt {:e}, dH/dt {:e}",
            r.de.abs() / r.de_scale,
            r.dh.abs() / r.dh_scale
        );
        eprintln!("{name}: max relative dE/dt {worst_e:e}, dH/dt {worst_h:e}");
        assert!(
            worst_e > 1e-4,
            "{name}: dE/dt is relatively {worst_e:e}: a truncated model should not conserve E"
        );
        assert!(
            worst_h > 1e-4,
            "{name}: dH/dt is relatively {worst_h:e}: a truncated model should not conserve H"
        );
    }
}

/// The generated outputs() equal the graph's energy, momentum and tip; ω and θ are u0, q0.
#[test]
fn outputs_match_graph() {
    let d = load("seed_free_full");
    let n = d.eom.dof;
    let mut rng = Lcg::new(3);
    for k in 0..20 {
        let (q, u) = random_state(&mut rng, n, 0.05, 0.3);
        let o = d.model.outputs(d.model.info().hub_at(0.0), &q, &u);
        let g = d.eom.graph.eval(
            &[d.eom.energy, d.eom.momentum, d.eom.tip],
            &values(&d.eom, &q, &u),
        );
        for (what, gen_v, graph_v) in [
            ("energy", o.energy, g[0]),
            ("momentum", o.momentum, g[1]),
            ("tip", o.tip, g[2]),
        ] {
            assert!(
                (gen_v - graph_v).abs() <= 1e-12 * graph_v.abs().max(1e-300),
                "state {k}: {what}: generated {gen_v:e}, graph {graph_v:e}"
            );
        }
        assert_eq!(o.omega, u[0], "state {k}: omega");
        assert_eq!(o.theta, q[0], "state {k}: theta");
    }
}

/// Undeformed plate spinning at ω: E = ½ (J + ρ ∫∫ (r0 + x)² dA) ω²,
/// H = (J + ρ ∫∫ (r0 + x)² dA) ω, from the TOML parameters (summed over the panels, tip
/// masses included); for every compiled model (a prescribed hub at ω = spin(t)).
#[test]
fn rigid_energy_and_momentum_closed_form() {
    let mut free = 0;
    for model in kanegen::all() {
        // The compiled model and its file only: no derivation is needed here (deriving the
        // outputs of the 64-degree-of-freedom model alone would take most of a minute).
        let name = model.info().name;
        let spec = kanegen_testkit::spec(name);
        let n = model.info().dof();
        // Every panel's ρ ∫∫ (r0 + x)² dA and every tip mass's m (r0 + x_m)² (docs/physics.md
        // §10b; the mount angle turns a panel about the axis, which changes no distance).
        let inertia = spec.hub.inertia
            + spec
                .panel_list()
                .iter()
                .map(|p| {
                    let (a, b, r0) = (p.plate.length, p.plate.width, p.radius);
                    let plate = p.plate.areal_density * b * ((r0 + a).powi(3) - r0.powi(3)) / 3.0;
                    let tip = p
                        .tip_mass
                        .map_or(0.0, |t| t.mass * (r0 + t.position[0]).powi(2));
                    plate + tip
                })
                .sum::<f64>();
        assert_eq!(model.info().hub_inertia, spec.hub.inertia, "{name}: J");
        let mut cases = Vec::new();
        if spec.hub.motion.is_free() {
            free += 1;
            for (theta, omega) in [(0.0, 1.0), (0.7, -0.3), (-2.0, 1.6), (1.0, 0.02)] {
                let mut q = vec![0.0; n];
                let mut u = vec![0.0; n];
                q[0] = theta;
                u[0] = omega;
                cases.push((0.0, q, u, omega));
            }
        } else {
            let kanegen_codegen::model::Motion::SpinUp { ramp_time, .. } = spec.hub.motion else {
                unreachable!()
            };
            for t in [0.3 * ramp_time, 0.8 * ramp_time, 2.0 * ramp_time] {
                let omega = kanegen_testkit::spin(model, t).unwrap().0;
                cases.push((t, vec![0.0; n], vec![0.0; n], omega));
            }
        }
        for (t, q, u, omega) in cases {
            let o = model.outputs(model.info().hub_at(t), &q, &u);
            let e = 0.5 * inertia * omega * omega;
            let h = inertia * omega;
            assert!(
                (o.energy - e).abs() <= 1e-12 * e,
                "{name} ω = {omega}: energy {:e}, expected {e:e}",
                o.energy
            );
            assert!(
                (o.momentum - h).abs() <= 1e-12 * h.abs(),
                "{name} ω = {omega}: momentum {:e}, expected {h:e}",
                o.momentum
            );
            assert_eq!(o.tip, 0.0, "{name}: tip of the undeformed plate");
        }
    }
    assert!(free >= 1, "no free-hub model compiled");
}

/// tip = Σ C_m(1) F_n(½) q3_(m,n) with C_m(1) = 2 (−1)^(m+1), F_1(½) = 1, F_2(½) = 0.
#[test]
fn tip_closed_form() {
    let d = load("seed_free_full");
    let n = d.eom.dof;
    let coords = d.model.info().coordinates;
    let mut rng = Lcg::new(4);
    for k in 0..10 {
        let (q, u) = random_state(&mut rng, n, 0.05, 0.3);
        let mut expected = 0.0;
        let mut scale = 0.0;
        for (i, c) in coords.iter().enumerate() {
            let Some(rest) = c.strip_prefix("q_transverse_") else {
                continue;
            };
            let mut it = rest.split('_').map(|s| s.parse::<u32>().unwrap());
            let (m, nn) = (it.next().unwrap(), it.next().unwrap());
            let cm1 = if m % 2 == 1 { 2.0 } else { -2.0 };
            let fn_half = match nn {
                1 => 1.0,
                2 => 0.0,
                _ => panic!("closed form of F_{nn}(1/2) not in this test"),
            };
            expected += cm1 * fn_half * q[i];
            scale += (cm1 * q[i]).abs();
        }
        let tip = d.model.outputs(d.model.info().hub_at(0.0), &q, &u).tip;
        assert!(
            (tip - expected).abs() <= 1e-9 * scale,
            "state {k}: tip {tip:e}, expected {expected:e}"
        );
        // Only one deformation coordinate at a time: each coefficient on its own.
        for (i, c) in coords.iter().enumerate().skip(1) {
            let mut q1 = vec![0.0; n];
            q1[i] = 1.0;
            let t = d
                .model
                .outputs(d.model.info().hub_at(0.0), &q1, &vec![0.0; n])
                .tip;
            let want = match c.strip_prefix("q_transverse_") {
                None => 0.0,
                Some(rest) => {
                    let mut it = rest.split('_').map(|s| s.parse::<u32>().unwrap());
                    let (m, nn) = (it.next().unwrap(), it.next().unwrap());
                    let cm1 = if m % 2 == 1 { 2.0 } else { -2.0 };
                    if nn == 1 { cm1 } else { 0.0 }
                }
            };
            assert!(
                (t - want).abs() <= 1e-9,
                "{c}: tip coefficient {t}, expected {want}"
            );
        }
    }
}
