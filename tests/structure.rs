//! Structural consequences of the orders of approximation (docs/physics.md §5), checked
//! numerically on the generated code and symbolically on the expression graph, and the
//! centrifugal softening / dynamic stiffening of the transverse modes at constant spin
//! (docs/physics.md §5, §7: Δω² ≈ 0.19 Ω² for the first mode at first order, −Ω² at zero order).

use kanegen_codegen::internal::kane::EquationsOfMotion;
use kanegen_codegen::model::{ModelSpec, Motion, Order};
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

/// Random q (and u): a free hub's θ in (−π, π) and ω of order 1, deformation of order
/// 0.05–0.3, rates of order 0.05–1.
fn random_qu(rng: &mut Lcg, n: usize, free: bool) -> (Vec<f64>, Vec<f64>) {
    let mut q = vec![0.0; n];
    let mut u = vec![0.0; n];
    for i in 0..n {
        if free && i == 0 {
            q[0] = rng.range(-std::f64::consts::PI, std::f64::consts::PI);
            u[0] = rng.signed(0.5, 2.0);
        } else {
            q[i] = rng.signed(0.05, 0.3);
            u[i] = rng.signed(0.05, 1.0);
        }
    }
    (q, u)
}

fn mass(m: &dyn Model, t: f64, q: &[f64]) -> Vec<f64> {
    let n = q.len();
    let mut out = vec![0.0; n * n];
    m.mass(m.info().hub_at(t), q, &mut out);
    out
}

fn forcing(m: &dyn Model, t: f64, q: &[f64], u: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; q.len()];
    m.forcing(m.info().hub_at(t), q, u, &mut out);
    out
}

fn forcing_dq(m: &dyn Model, t: f64, q: &[f64], u: &[f64]) -> Vec<f64> {
    let n = q.len();
    let mut out = vec![0.0; n * n];
    kanegen_runtime::forcing_dq(m, m.info().hub_at(t), q, u, &mut out);
    out
}

fn max_abs<'a>(a: impl IntoIterator<Item = &'a f64>) -> f64 {
    a.into_iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// The indices of the transverse coordinates.
fn transverse(info: &kanegen_runtime::ModelInfo) -> Vec<usize> {
    info.coordinates
        .iter()
        .enumerate()
        .filter(|(_, c)| c.starts_with("q_transverse_"))
        .map(|(i, _)| i)
        .collect()
}

/// The deformation coordinates a symbol set touches (graph check).
fn coordinate_symbols(eom: &EquationsOfMotion) -> Vec<u32> {
    eom.q.clone()
}

// ---------------------------------------------------------------------------------------
// First order, free hub
// ---------------------------------------------------------------------------------------

/// seed_free_fast: the q̈-columns of M (1..n) are constant; the ω̇-column (0) is affine in
/// q with a real dependence on q.
#[test]
fn first_order_free_mass_columns() {
    let mut d = load("seed_free_fast");
    assert_eq!(d.spec.order, Order::First);
    assert!(d.eom.free_hub);
    let n = d.eom.dof;
    let model = d.model;
    let mut rng = Lcg::new(11);
    let zero = vec![0.0; n];
    let m0 = mass(model, 0.0, &zero);
    let scale = max_abs(&m0);
    // q̈-columns constant.
    for k in 0..6 {
        let (q, _) = random_qu(&mut rng, n, true);
        let m = mass(model, rng.range(0.0, 10.0), &q);
        for c in 1..n {
            for r in 0..n {
                let (a, b) = (m[r + c * n], m0[r + c * n]);
                assert!(
                    (a - b).abs() <= 1e-12 * scale,
                    "state {k}: M({r},{c}) = {a:e} at q, {b:e} at 0: q̈-column not constant"
                );
            }
        }
    }
    // ω̇-column affine: M(q1 + q2) = M(q1) + M(q2) − M(0), and of a general combination.
    let mut dependence = 0.0f64;
    for k in 0..6 {
        let (q1, _) = random_qu(&mut rng, n, true);
        let (q2, _) = random_qu(&mut rng, n, true);
        let (al, be) = (rng.signed(0.3, 2.0), rng.signed(0.3, 2.0));
        let q12: Vec<f64> = q1.iter().zip(&q2).map(|(a, b)| a + b).collect();
        let qab: Vec<f64> = q1.iter().zip(&q2).map(|(a, b)| al * a + be * b).collect();
        let (ma, mb) = (mass(model, 0.0, &q1), mass(model, 0.0, &q2));
        let (m12, mab) = (mass(model, 0.0, &q12), mass(model, 0.0, &qab));
        for r in 0..n {
            let (a, b, z) = (ma[r], mb[r], m0[r]);
            let s = a.abs() + b.abs() + z.abs();
            let e12 = a + b - z;
            assert!(
                (m12[r] - e12).abs() <= 1e-12 * s,
                "state {k}: M({r},0)(q1+q2) = {:e}, M(q1)+M(q2)−M(0) = {e12:e}",
                m12[r]
            );
            let eab = al * a + be * b + (1.0 - al - be) * z;
            let sab = (al * a).abs() + (be * b).abs() + ((1.0 - al - be) * z).abs();
            assert!(
                (mab[r] - eab).abs() <= 1e-12 * sab,
                "state {k}: M({r},0)(αq1+βq2) = {:e}, affine combination {eab:e}",
                mab[r]
            );
            dependence = dependence.max((a - z).abs() / scale);
        }
    }
    assert!(
        dependence > 1e-3,
        "the ω̇-column of M does not depend on q (max relative change {dependence:e})"
    );

    // The same on the graph: the q̈-columns have no coordinate among their free symbols;
    // the ω̇-column has, but every second q-derivative is identically zero.
    let qs = coordinate_symbols(&d.eom);
    for c in 1..n {
        for r in 0..n {
            let free = d.eom.graph.free_symbols(d.eom.mass[r + c * n]);
            assert!(
                free.iter().all(|s| !qs.contains(s)),
                "graph: M({r},{c}) depends on a coordinate: {}",
                d.eom.graph.display(d.eom.mass[r + c * n])
            );
        }
    }
    let mut col0_depends = false;
    for r in 0..n {
        let e = d.eom.mass[r];
        col0_depends |= d.eom.graph.free_symbols(e).iter().any(|s| qs.contains(s));
        for &a in &qs {
            let da = d.eom.graph.diff(e, a);
            for &b in &qs {
                let dab = d.eom.graph.diff(da, b);
                assert_eq!(
                    d.eom.graph.as_const(dab),
                    Some(0.0),
                    "graph: ∂²M({r},0)/∂q∂q is not identically 0: {}",
                    d.eom.graph.display(dab)
                );
            }
        }
    }
    assert!(
        col0_depends,
        "graph: the ω̇-column of M does not depend on q"
    );
    assert!(
        !d.model.info().mass_constant,
        "info().mass_constant of seed_free_fast"
    );
    assert!(!d.model.info().linear, "info().linear of seed_free_fast");
}

// ---------------------------------------------------------------------------------------
// Prescribed first / zero order
// ---------------------------------------------------------------------------------------

/// Prescribed first- and zero-order models: M constant (in q and t), f affine in (q, u)
/// at fixed t, info().linear and info().mass_constant.
#[test]
fn prescribed_truncated_models_are_linear() {
    for name in [
        "seed_spinup_omega10",
        "seed_spinup_omega15",
        "seed_spinup_omega15_zero",
    ] {
        let d = load(name);
        assert_ne!(d.spec.order, Order::Full, "{name}");
        let Motion::SpinUp { ramp_time, .. } = d.spec.hub.motion else {
            panic!("{name}: not prescribed")
        };
        let info = d.model.info();
        assert!(info.linear, "{name}: info().linear");
        assert!(info.mass_constant, "{name}: info().mass_constant");
        assert!(d.eom.linear && d.eom.mass_constant, "{name}: derived flags");
        let n = d.eom.dof;
        let model = d.model;
        let zero = vec![0.0; n];
        let m0 = mass(model, 0.0, &zero);
        let scale = max_abs(&m0);
        let mut rng = Lcg::new(22);
        for k in 0..6 {
            let t = rng.range(0.0, 2.0 * ramp_time);
            let (q, _) = random_qu(&mut rng, n, false);
            let m = mass(model, t, &q);
            for i in 0..n * n {
                assert!(
                    (m[i] - m0[i]).abs() <= 1e-12 * scale,
                    "{name} state {k}: M({},{}) = {:e} vs {:e} at (0, 0): not constant",
                    i % n,
                    i / n,
                    m[i],
                    m0[i]
                );
            }
        }
        // The graph's mass has no state or time symbol at all.
        for (i, &e) in d.eom.mass.iter().enumerate() {
            let free = d.eom.graph.free_symbols(e);
            assert!(
                free.is_empty(),
                "{name}: graph M entry {i} depends on symbols {free:?}"
            );
        }
        // f affine in x = (q, u): f(αx + βy) = α f(x) + β f(y) + (1 − α − β) f(0).
        for k in 0..6 {
            let t = if k == 0 {
                2.0 * ramp_time
            } else {
                rng.range(0.0, 2.0 * ramp_time)
            };
            let (qx, ux) = random_qu(&mut rng, n, false);
            let (qy, uy) = random_qu(&mut rng, n, false);
            let (al, be) = (rng.signed(0.3, 2.0), rng.signed(0.3, 2.0));
            let comb = |a: &[f64], b: &[f64]| -> Vec<f64> {
                a.iter().zip(b).map(|(x, y)| al * x + be * y).collect()
            };
            let (qz, uz) = (comb(&qx, &qy), comb(&ux, &uy));
            let (fx, fy, f0) = (
                forcing(model, t, &qx, &ux),
                forcing(model, t, &qy, &uy),
                forcing(model, t, &zero, &zero),
            );
            let fz = forcing(model, t, &qz, &uz);
            let mut nonlinear_part = 0.0f64;
            for r in 0..n {
                let want = al * fx[r] + be * fy[r] + (1.0 - al - be) * f0[r];
                let s = (al * fx[r]).abs() + (be * fy[r]).abs() + ((1.0 - al - be) * f0[r]).abs();
                assert!(
                    (fz[r] - want).abs() <= 1e-12 * s,
                    "{name} state {k} t = {t}: f_{r}(αx+βy) = {:e}, affine combination {want:e}",
                    fz[r]
                );
                nonlinear_part = nonlinear_part.max((fx[r] - f0[r]).abs());
            }
            assert!(
                nonlinear_part > 0.0,
                "{name}: f does not depend on the state"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------
// Full order (negative control)
// ---------------------------------------------------------------------------------------

/// Full order: M does depend on q (including a q̈-column), f is not affine, the flags say so.
#[test]
fn full_order_is_nonlinear() {
    let d = load("seed_free_full");
    assert_eq!(d.spec.order, Order::Full);
    let info = d.model.info();
    assert!(!info.linear, "info().linear of the full-order model");
    assert!(
        !info.mass_constant,
        "info().mass_constant of the full-order model"
    );
    let n = d.eom.dof;
    let model = d.model;
    let zero = vec![0.0; n];
    let m0 = mass(model, 0.0, &zero);
    let scale = max_abs(&m0);
    let mut rng = Lcg::new(33);
    let (q, u) = random_qu(&mut rng, n, true);
    let m = mass(model, 0.0, &q);
    let mut worst_col = 0.0f64;
    for c in 1..n {
        for r in 0..n {
            worst_col = worst_col.max((m[r + c * n] - m0[r + c * n]).abs() / scale);
        }
    }
    assert!(
        worst_col > 1e-4,
        "full order: the q̈-columns of M do not depend on q ({worst_col:e})"
    );
    // M(2q) − M(0) ≠ 2 (M(q) − M(0)): quadratic in q.
    let q2: Vec<f64> = q.iter().map(|x| 2.0 * x).collect();
    let m2 = mass(model, 0.0, &q2);
    let mut worst = 0.0f64;
    for i in 0..n * n {
        worst = worst.max((m2[i] - m0[i] - 2.0 * (m[i] - m0[i])).abs() / scale);
    }
    assert!(worst > 1e-4, "full order: M is affine in q ({worst:e})");
    // f not affine in (q, u).
    let (qy, uy) = random_qu(&mut rng, n, true);
    let qs: Vec<f64> = q.iter().zip(&qy).map(|(a, b)| a + b).collect();
    let us: Vec<f64> = u.iter().zip(&uy).map(|(a, b)| a + b).collect();
    let (fx, fy, f0, fs) = (
        forcing(model, 0.0, &q, &u),
        forcing(model, 0.0, &qy, &uy),
        forcing(model, 0.0, &zero, &zero),
        forcing(model, 0.0, &qs, &us),
    );
    let fscale = max_abs(&fx).max(max_abs(&fy));
    let dev = (0..n)
        .map(|r| (fs[r] - fx[r] - fy[r] + f0[r]).abs())
        .fold(0.0f64, f64::max);
    assert!(dev > 1e-6 * fscale, "full order: f is affine in (q, u)");
}

// ---------------------------------------------------------------------------------------
// Softening and stiffening at constant spin
// ---------------------------------------------------------------------------------------

/// The transverse blocks at constant spin Ω (t = 2T) and at rest (t = 0: ω = ω̇ = 0):
/// (−∂f/∂q at Ω, K₀ = −∂f/∂q at rest, M) restricted to the transverse coordinates.
struct Blocks {
    tr: Vec<usize>,
    omega: f64,
    k_spin: Vec<f64>,
    k0: Vec<f64>,
    m: Vec<f64>,
}

fn transverse_blocks(d: &Derived) -> Blocks {
    let Motion::SpinUp {
        steady_rate,
        ramp_time,
    } = d.spec.hub.motion
    else {
        panic!("not prescribed")
    };
    let model = d.model;
    let n = d.eom.dof;
    let t_spin = 2.0 * ramp_time;
    assert_eq!(kanegen_testkit::spin(model, 0.0), Some((0.0, 0.0)));
    assert_eq!(
        kanegen_testkit::spin(model, t_spin),
        Some((steady_rate, 0.0))
    );
    let tr = transverse(model.info());
    assert!(!tr.is_empty());
    // Transverse-only deformation (the Jacobian is the same everywhere for a linear model,
    // but take it where the brief says).
    let mut rng = Lcg::new(44);
    let mut q = vec![0.0; n];
    let mut u = vec![0.0; n];
    for &i in &tr {
        q[i] = rng.signed(0.05, 0.3);
        u[i] = rng.signed(0.05, 1.0);
    }
    let fs = forcing_dq(model, t_spin, &q, &u);
    let f0 = forcing_dq(model, 0.0, &q, &u);
    let m = mass(model, t_spin, &q);
    let nt = tr.len();
    let mut blocks = Blocks {
        tr: tr.clone(),
        omega: steady_rate,
        k_spin: vec![0.0; nt * nt],
        k0: vec![0.0; nt * nt],
        m: vec![0.0; nt * nt],
    };
    for (b, &c) in tr.iter().enumerate() {
        for (a, &r) in tr.iter().enumerate() {
            blocks.k_spin[a + b * nt] = -fs[r + c * n];
            blocks.k0[a + b * nt] = -f0[r + c * n];
            blocks.m[a + b * nt] = m[r + c * n];
        }
    }
    blocks
}

/// Zero order at constant Ω: the transverse stiffness is K₀ − Ω² M_tt (softening only,
/// no stiffening).
#[test]
fn zero_order_softening_only() {
    let d = load("seed_spinup_omega15_zero");
    assert_eq!(d.spec.order, Order::Zero);
    let b = transverse_blocks(&d);
    let nt = b.tr.len();
    let w2 = b.omega * b.omega;
    let scale = max_abs(&b.k0).max(w2 * max_abs(&b.m));
    for j in 0..nt {
        for i in 0..nt {
            let want = b.k0[i + j * nt] - w2 * b.m[i + j * nt];
            let got = b.k_spin[i + j * nt];
            let s = b.k0[i + j * nt].abs() + (w2 * b.m[i + j * nt]).abs();
            assert!(
                (got - want).abs() <= 1e-12 * s.max(1e-12 * scale),
                "zero order: −∂f/∂q transverse ({i},{j}) = {got:e}, K₀ − Ω²M = {want:e}"
            );
        }
    }
    // K₀ is the bending stiffness: positive diagonal, and the rigid spin really softens.
    for i in 0..nt {
        assert!(
            b.k0[i + i * nt] > 0.0,
            "K₀({i},{i}) = {:e}",
            b.k0[i + i * nt]
        );
        assert!(
            b.k_spin[i + i * nt] < b.k0[i + i * nt],
            "no softening of mode {i}"
        );
    }
    // Above the first natural frequency (paper: 12.57 rad/s < Ω = 15): mode (1,1) unstable.
    let k11 = b.k_spin[0];
    assert!(
        k11 < 0.0,
        "zero order at Ω = 15: K₁₁ − Ω² M₁₁ = {k11:e} should be negative"
    );
}

/// ∫₀¹ ½ (1 − ξ²) C₁'(ξ)² dξ / ∫₀¹ C₁² dξ by composite Simpson (independent of codegen):
/// the Rayleigh estimate of the Southwell coefficient of the first cantilever mode.
fn southwell_first_mode() -> f64 {
    // β₁: root of cos β cosh β = −1 near 1.875 (Newton).
    let mut beta = 1.875f64;
    for _ in 0..50 {
        let g = beta.cos() * beta.cosh() + 1.0;
        let dg = -beta.sin() * beta.cosh() + beta.cos() * beta.sinh();
        beta -= g / dg;
    }
    let sigma = (beta.cosh() + beta.cos()) / (beta.sinh() + beta.sin());
    let c = |x: f64| {
        let bx = beta * x;
        bx.cosh() - bx.cos() - sigma * (bx.sinh() - bx.sin())
    };
    let cp = |x: f64| {
        let bx = beta * x;
        beta * (bx.sinh() + bx.sin() - sigma * (bx.cosh() - bx.cos()))
    };
    let simpson = |f: &dyn Fn(f64) -> f64| {
        let n = 2000;
        let h = 1.0 / n as f64;
        let mut s = f(0.0) + f(1.0);
        for i in 1..n {
            s += f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        s * h / 3.0
    };
    let num = simpson(&|x| 0.5 * (1.0 - x * x) * cp(x) * cp(x));
    let den = simpson(&|x| c(x) * c(x));
    num / den
}

/// First order at constant Ω: −∂f/∂q (transverse) = K₀ − Ω² M_tt + Ω² K_stiff; the (1,1)
/// stiffening entry is positive and the net rise of mode 1 is ≈ 0.193 Ω² M₁₁ (Southwell
/// coefficient 1.193 minus the softening 1, docs/physics.md §8), within 2 %.
#[test]
fn first_order_dynamic_stiffening() {
    let sw = southwell_first_mode();
    // The test's own Simpson rule against independent values: the published 1.1933
    // (Wright et al. 1982, four decimals) and the runtime's rotating-beam series solution.
    let series = kanegen_runtime::analysis::beam::southwell(
        kanegen_runtime::analysis::beam::Plane::Flapwise,
        1,
    );
    eprintln!("Southwell K_S: Simpson {sw:.9}, series {series:.9}, published 1.1933");
    assert!((sw - 1.1933).abs() < 5e-5, "Southwell quadrature {sw}");
    assert!(
        (sw - series).abs() < 1e-5,
        "Southwell {sw} vs series {series}"
    );
    // Regression pin (this test's own Simpson value, not evidence).
    assert!(
        (sw - 1.193_336_374).abs() < 1e-6,
        "Southwell quadrature {sw}"
    );
    for name in ["seed_spinup_omega15", "seed_spinup_omega10"] {
        let d = load(name);
        assert_eq!(d.spec.order, Order::First);
        assert_eq!(
            d.spec.hub.radius, 0.0,
            "{name}: the 0.193 figure is for r0 = 0"
        );
        let b = transverse_blocks(&d);
        let nt = b.tr.len();
        assert_eq!(
            d.model.info().coordinates[b.tr[0]],
            "q_transverse_1_1",
            "{name}: first transverse coordinate"
        );
        let w2 = b.omega * b.omega;
        let stiff: Vec<f64> = (0..nt * nt)
            .map(|i| (b.k_spin[i] - b.k0[i] + w2 * b.m[i]) / w2)
            .collect();
        let m11 = b.m[0];
        let ks11 = stiff[0];
        let net = (b.k_spin[0] - b.k0[0]) / (w2 * m11);
        eprintln!(
            "{name}: K_stiff(1,1)/M(1,1) = {:.6}, net Δk(1,1)/(Ω² M(1,1)) = {net:.6}, \
             Rayleigh Southwell {sw:.6}",
            ks11 / m11
        );
        assert!(
            ks11 > 0.0,
            "{name}: stiffening entry K_stiff(1,1) = {ks11:e} not positive"
        );
        assert!(
            (net - 0.193).abs() <= 0.02 * 0.193,
            "{name}: net stiffening of mode (1,1) = {net:.5} Ω² M₁₁, expected 0.193 ± 2 %"
        );
        // Mode (1,1) is the beam mode: its stiffening is the Rayleigh quotient K_S − 1
        // itself (measured to 1e-7; asserted 1e-5).
        assert!(
            (net - (sw - 1.0)).abs() <= 1e-5,
            "{name}: net stiffening {net} vs Southwell − 1 = {}",
            sw - 1.0
        );
        // The stiffening entry itself against the independent Rayleigh quotient
        // ∫∫ ½ ρ (a² − x²) φ_x² dA / M₁₁ (eq. 30 for r0 = 0; F_1 = 1 so no y-kernel).
        assert!(
            (ks11 / m11 - sw).abs() <= 1e-6 * sw,
            "{name}: K_stiff(1,1)/M(1,1) = {} vs ∫½(1−ξ²)C₁'² = {sw}",
            ks11 / m11
        );
        // Stiffening is a positive semi-definite addition on the transverse diagonal.
        for i in 0..nt {
            assert!(
                stiff[i + i * nt] >= 0.0,
                "{name}: K_stiff({i},{i}) = {:e}",
                stiff[i + i * nt]
            );
        }
    }
}
