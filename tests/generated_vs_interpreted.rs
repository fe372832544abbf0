//! Every compiled model against the expression-graph interpreter of the same model
//! derived in the test, and the generated Jacobians against central finite differences of
//! the generated M and f (independent of the graph). Also the spin-up law (paper eq. 31)
//! of the prescribed models, from the TOML's Ω and T.

use std::f64::consts::PI;

use kanegen_codegen::internal::kane::EquationsOfMotion;
use kanegen_codegen::model::{ModelSpec, Motion};

// ---------------------------------------------------------------------------------------
// Helpers (each test file is its own crate; the random generator is in tests/common).
// ---------------------------------------------------------------------------------------

mod common;
use common::Lcg;

/// The spec of every file in models/, by file (relative path, spec).
fn model_files() -> Vec<(String, ModelSpec)> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/models");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let rel = format!("models/{}", p.file_name().unwrap().to_string_lossy());
            let text = std::fs::read_to_string(&p).unwrap();
            let spec = kanegen_codegen::model::parse_model(&rel, &text)
                .unwrap_or_else(|e| panic!("{rel} does not parse: {e:?}"));
            (rel, spec)
        })
        .collect()
}

/// The spec of a compiled model (by its `name`).
fn spec_of(name: &str) -> ModelSpec {
    let mut found: Vec<ModelSpec> = model_files()
        .into_iter()
        .map(|(_, s)| s)
        .filter(|s| s.name == name)
        .collect();
    assert_eq!(found.len(), 1, "exactly one model file must define {name}");
    let mut spec = found.pop().unwrap();
    // The interpreter below evaluates the graph at numbers only: a model with run-time
    // parameters is compared, as compiled (`MODEL`, the file's values), with its folded
    // derivation (the symbolic one is checked in codegen/tests/runtime_parameters.rs and
    // tests/runtime_params.rs).
    spec.parameters.clear();
    spec
}

/// (ω, ω̇) of the spin-up law, eq. 31, written out here from Ω and T.
fn spin_law(omega_ss: f64, ramp: f64, t: f64) -> (f64, f64) {
    if t <= 0.0 {
        (0.0, 0.0)
    } else if t < ramp {
        let k = 2.0 * PI / ramp;
        (
            omega_ss / ramp * (t - ramp / (2.0 * PI) * (k * t).sin()),
            omega_ss / ramp * (1.0 - (k * t).cos()),
        )
    } else {
        (omega_ss, 0.0)
    }
}

/// θ(t) = ∫₀ᵗ ω of eq. 31.
fn spin_angle(omega_ss: f64, ramp: f64, t: f64) -> f64 {
    if t <= 0.0 {
        0.0
    } else if t < ramp {
        let k = 2.0 * PI / ramp;
        omega_ss / ramp * (0.5 * t * t + ((k * t).cos() - 1.0) / (k * k))
    } else {
        omega_ss * ramp / 2.0 + omega_ss * (t - ramp)
    }
}

/// One random evaluation point.
struct State {
    t: f64,
    q: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
}

fn random_state(rng: &mut Lcg, spec: &ModelSpec, n: usize) -> State {
    let free = matches!(spec.hub.motion, Motion::Free);
    let t = match spec.hub.motion {
        Motion::SpinUp { ramp_time, .. } => rng.range(0.0, 2.0 * ramp_time),
        Motion::Free => rng.range(0.0, 10.0),
    };
    let mut q = vec![0.0; n];
    let mut u = vec![0.0; n];
    let mut v = vec![0.0; n];
    for i in 0..n {
        if free && i == 0 {
            q[0] = rng.range(-PI, PI);
            u[0] = rng.signed(0.5, 2.0);
        } else {
            q[i] = rng.signed(0.05, 0.3);
            u[i] = rng.signed(0.05, 1.0);
        }
        v[i] = rng.signed(0.1, 1.0);
    }
    State { t, q, u, v }
}

/// Symbol values of the graph at a state: every symbol NaN except q, u, v and ω, ω̇
/// (the latter from our own eq. 31 for a prescribed hub), so a stray dependence is NaN.
fn values(eom: &EquationsOfMotion, spec: &ModelSpec, s: &State) -> Vec<f64> {
    let mut vals = vec![f64::NAN; eom.graph.symbol_count()];
    for i in 0..eom.dof {
        vals[eom.q[i] as usize] = s.q[i];
        vals[eom.u[i] as usize] = s.u[i];
        vals[eom.v[i] as usize] = s.v[i];
    }
    if let Motion::SpinUp {
        steady_rate,
        ramp_time,
    } = spec.hub.motion
    {
        let (w, wd) = spin_law(steady_rate, ramp_time, s.t);
        vals[eom.omega as usize] = w;
        vals[eom.omega_dot as usize] = wd;
    } else {
        assert_eq!(eom.omega, eom.u[0], "free hub: ω is the first speed");
    }
    vals
}

fn max_abs(a: &[f64]) -> f64 {
    a.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// The absolute floor of [`assert_close`], relative to the largest entry of the matrix:
/// an entry that is a sum of terms cancelling down to rounding (an off-diagonal coupling
/// of two symmetric modes, ~1e-17 of the diagonal) has no relative accuracy to test, so it
/// is held to 1e-15 of the largest entry — a thousand times tighter than the old
/// whole-matrix bound of 1e-12 of the largest entry.
const FLOOR: f64 = 1e-15;

/// Entry-wise |a − b| ≤ rel · max(|a|, |b|) + [`FLOOR`] · max(max|a|, max|b|): relative
/// per entry, with an absolute floor for entries at the rounding of the matrix.
fn assert_close(what: &str, n: usize, a: &[f64], b: &[f64], rel: f64) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    assert!(
        a.iter().chain(b).all(|x| x.is_finite()),
        "{what}: non-finite entries"
    );
    let scale = max_abs(a).max(max_abs(b));
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        let bound = rel * x.abs().max(y.abs()) + FLOOR * scale;
        assert!(
            (x - y).abs() <= bound,
            "{what}: entry {i} (row {}, col {}): {x:e} vs {y:e}, |diff| {:e} > {rel:e} × \
             max(|a|, |b|) + {FLOOR:e} × {scale:e}",
            i % n,
            i / n,
            (x - y).abs()
        );
    }
}

type Eval<'a> = dyn Fn(&[f64], &[f64]) -> Vec<f64> + 'a;

/// Central differences of g(q, u) (a vector of length m) in q (wrt_u false) or u:
/// the m × n Jacobian, column-major, and a bound on its rounding error,
/// 4 ε max|g| / h (each of g(x ± h) is off by about ε max|g| per entry; the generated
/// code sums many terms, so allow a few ε).
fn central_difference(g: &Eval<'_>, q: &[f64], u: &[f64], wrt_u: bool, h: f64) -> (Vec<f64>, f64) {
    let n = q.len();
    let mut out = Vec::new();
    let mut gmax = 0.0f64;
    for c in 0..n {
        let (mut qp, mut qm, mut up, mut um) = (q.to_vec(), q.to_vec(), u.to_vec(), u.to_vec());
        if wrt_u {
            up[c] += h;
            um[c] -= h;
        } else {
            qp[c] += h;
            qm[c] -= h;
        }
        let (fp, fm) = (g(&qp, &up), g(&qm, &um));
        gmax = gmax.max(max_abs(&fp)).max(max_abs(&fm));
        out.extend(fp.iter().zip(&fm).map(|(a, b)| (a - b) / (2.0 * h)));
    }
    (out, 4.0 * f64::EPSILON * gmax / h)
}

/// Entry-wise |analytic − fd| ≤ rel · max|analytic| + rounding (of the differences).
fn assert_close_fd(what: &str, n: usize, analytic: &[f64], fd: &[f64], rel: f64, rounding: f64) {
    assert!(
        analytic.iter().chain(fd).all(|x| x.is_finite()),
        "{what}: non-finite entries"
    );
    let scale = max_abs(analytic).max(max_abs(fd));
    assert!(
        rounding <= 0.1 * rel * scale,
        "{what}: the differences are too noisy to test (rounding {rounding:e}, scale {scale:e})"
    );
    for (i, (x, y)) in analytic.iter().zip(fd).enumerate() {
        assert!(
            (x - y).abs() <= rel * scale + rounding,
            "{what}: entry {i} (row {}, col {}): analytic {x:e}, central difference {y:e}, \
             |diff| {:e} > {rel:e} × {scale:e} + {rounding:e}",
            i % n,
            i / n,
            (x - y).abs()
        );
    }
}

// ---------------------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------------------

/// Every model file is compiled and every compiled model has a file; names are sorted.
#[test]
fn registry_matches_model_files() {
    let mut file_names: Vec<String> = model_files().into_iter().map(|(_, s)| s.name).collect();
    file_names.sort();
    let compiled: Vec<String> = kanegen::all()
        .iter()
        .map(|m| m.info().name.to_string())
        .collect();
    assert_eq!(compiled, file_names, "kanegen::all() vs models/*.toml");
    for name in &compiled {
        let m = kanegen::find(name).unwrap();
        assert_eq!(m.info().name, name);
    }
    assert!(kanegen::find("no_such_model").is_none());
}

/// Generated mass, forcing, Jacobians and outputs equal the graph interpreter's to 1e-12
/// relative per entry (with an absolute floor of 1e-15 of the largest entry of each
/// matrix, [`assert_close`]), at random states of every compiled model.
#[test]
fn generated_equals_interpreted() {
    for model in kanegen::all() {
        let info = model.info();
        let spec = spec_of(info.name);
        let eom = kanegen_codegen::internal::kane::derive(&spec, Default::default());
        let n = eom.dof;
        assert_eq!(n, info.dof(), "{}: dof", info.name);
        assert_eq!(
            eom.coordinates, info.coordinates,
            "{}: coordinates",
            info.name
        );
        assert_eq!(
            eom.mass_constant, info.mass_constant,
            "{}: mass_constant",
            info.name
        );
        assert_eq!(
            eom.mass_symmetric, info.mass_symmetric,
            "{}: mass_symmetric",
            info.name
        );
        assert_eq!(eom.linear, info.linear, "{}: linear", info.name);
        let mut rng = Lcg::new(0x5eed ^ n as u64);
        for k in 0..8 {
            let s = random_state(&mut rng, &spec, n);
            let vals = values(&eom, &spec, &s);
            let ctx = format!("{} state {k} (t = {})", info.name, s.t);
            let mut buf = vec![0.0; n * n];

            model.mass(model.info().hub_at(s.t), &s.q, &mut buf);
            assert_close(
                &format!("{ctx}: mass"),
                n,
                &buf,
                &eom.graph.eval(&eom.mass, &vals),
                1e-12,
            );

            let mut f = vec![0.0; n];
            model.forcing(model.info().hub_at(s.t), &s.q, &s.u, &mut f);
            let fg = eom.graph.eval(&eom.forcing, &vals);
            assert_close(&format!("{ctx}: forcing"), n, &f, &fg, 1e-12);

            kanegen_runtime::forcing_dq(model, model.info().hub_at(s.t), &s.q, &s.u, &mut buf);
            let g = eom.graph.eval(&eom.forcing_dq, &vals);
            assert_close(&format!("{ctx}: forcing_dq"), n, &buf, &g, 1e-12);

            kanegen_runtime::forcing_du(model, model.info().hub_at(s.t), &s.q, &s.u, &mut buf);
            let g = eom.graph.eval(&eom.forcing_du, &vals);
            assert_close(&format!("{ctx}: forcing_du"), n, &buf, &g, 1e-12);

            model.mass_v_dq(model.info().hub_at(s.t), &s.q, &s.v, &mut buf);
            let g = eom.graph.eval(&eom.mass_v_dq, &vals);
            assert_close(&format!("{ctx}: mass_v_dq"), n, &buf, &g, 1e-12);

            let o = model.outputs(model.info().hub_at(s.t), &s.q, &s.u);
            let g = eom.graph.eval(&[eom.tip, eom.energy, eom.momentum], &vals);
            for (what, a, b) in [
                ("tip", o.tip, g[0]),
                ("energy", o.energy, g[1]),
                ("momentum", o.momentum, g[2]),
            ] {
                assert!(
                    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()),
                    "{ctx}: {what}: generated {a:e}, graph {b:e}"
                );
            }
            let w = vals[eom.omega as usize];
            assert!(
                (o.omega - w).abs() <= 1e-13 * w.abs().max(1.0),
                "{ctx}: ω {} vs {w}",
                o.omega
            );
            if eom.free_hub {
                assert_eq!(o.theta, s.q[0], "{ctx}: θ");
            }
        }
    }
}

/// Central differences with the step chosen for the model: the smallest of `h_min` and
/// up that keeps the differences' rounding (4 ε max|g| / h) below a hundredth of
/// `tol` × the largest analytic entry, `scale`. With `richardson`, (4 D(h/2) − D(h))/3
/// (truncation O(h⁴) instead of O(h²); rounding (4·8 + 4)/3 ε max|g| / h): for q, where
/// the extreme models need steps of 1e-3 and more.
#[allow(clippy::too_many_arguments)]
fn difference(
    g: &Eval<'_>,
    q: &[f64],
    u: &[f64],
    wrt_u: bool,
    h_min: f64,
    scale: f64,
    tol: f64,
    richardson: bool,
) -> (Vec<f64>, f64, f64) {
    let gmax = max_abs(&g(q, u)).max(f64::MIN_POSITIVE);
    let k = if richardson { 12.0 } else { 4.0 };
    let h = h_min.max(k * f64::EPSILON * gmax / (0.01 * tol * scale.max(f64::MIN_POSITIVE)));
    let (d, round) = central_difference(g, q, u, wrt_u, h);
    if !richardson {
        return (d, round, h);
    }
    let (d2, round2) = central_difference(g, q, u, wrt_u, 0.5 * h);
    let r = d2
        .iter()
        .zip(&d)
        .map(|(a, b)| (4.0 * a - b) / 3.0)
        .collect();
    (r, (4.0 * round2 + round) / 3.0, h)
}

/// forcing_dq, forcing_du and mass_v_dq against central differences of the generated
/// forcing and mass, to 1e-6 of the largest entry (plus the differences' own rounding),
/// on every compiled model.
///
/// Steps: in q Richardson-extrapolated central differences from 1e-6 up, as the model's
/// magnitudes need ([`difference`]): the `stab_*` scenes are extreme by design (a hub
/// 1e6 times heavier than the panel leaves M v's q-dependence at the rounding of its
/// constant part at 1e-6) and `large_table_driven` has elastic terms 1e5 times mode 1's;
/// at fixed steps of 1e-6 both were pure rounding and were left out. In u from 0.1 up:
/// with deformations of 0.05–0.3 the stretch forces reach ~1e8 while ∂f/∂u is ~1e2, so a
/// 1e-6 step would drown the difference in rounding; f is at most quadratic in u (a is
/// quadratic in the speeds), so central differences in u carry no truncation error at
/// any step.
#[test]
fn jacobians_match_finite_differences() {
    const HQ: f64 = 1e-6;
    const HU: f64 = 0.1;
    const TOL: f64 = 1e-6;
    let mut widest = (0.0f64, "");
    for model in kanegen::all() {
        let info = model.info();
        let spec = spec_of(info.name);
        let n = info.dof();
        let mut rng = Lcg::new(0xfd ^ n as u64);
        for k in 0..5 {
            let s = random_state(&mut rng, &spec, n);
            let ctx = format!("{} state {k} (t = {})", info.name, s.t);
            let t = s.t;
            let forcing = |q: &[f64], u: &[f64]| {
                let mut f = vec![0.0; n];
                model.forcing(model.info().hub_at(t), q, u, &mut f);
                f
            };
            let v = s.v.clone();
            let mass_v = |q: &[f64], _u: &[f64]| {
                let mut m = vec![0.0; n * n];
                model.mass(model.info().hub_at(t), q, &mut m);
                (0..n)
                    .map(|r| (0..n).map(|c| m[r + c * n] * v[c]).sum())
                    .collect::<Vec<f64>>()
            };
            let mut buf = vec![0.0; n * n];

            kanegen_runtime::forcing_dq(model, model.info().hub_at(t), &s.q, &s.u, &mut buf);
            let (fd, round, h) =
                difference(&forcing, &s.q, &s.u, false, HQ, max_abs(&buf), TOL, true);
            if h > widest.0 {
                widest = (h, info.name);
            }
            assert_close_fd(
                &format!("{ctx}: forcing_dq vs FD (h = {h:e})"),
                n,
                &buf,
                &fd,
                TOL,
                round,
            );

            kanegen_runtime::forcing_du(model, model.info().hub_at(t), &s.q, &s.u, &mut buf);
            let (fd, round, h) =
                difference(&forcing, &s.q, &s.u, true, HU, max_abs(&buf), TOL, false);
            assert_close_fd(
                &format!("{ctx}: forcing_du vs FD (h = {h:e})"),
                n,
                &buf,
                &fd,
                TOL,
                round,
            );

            model.mass_v_dq(model.info().hub_at(t), &s.q, &s.v, &mut buf);
            if info.mass_constant {
                // Constant mass: the generated derivative must be exactly zero.
                assert!(
                    buf.iter().all(|&x| x == 0.0),
                    "{ctx}: mass_v_dq of a constant M"
                );
                continue;
            }
            let (fd, round, h) =
                difference(&mass_v, &s.q, &s.u, false, HQ, max_abs(&buf), TOL, true);
            if h > widest.0 {
                widest = (h, info.name);
            }
            assert_close_fd(
                &format!("{ctx}: mass_v_dq vs FD (h = {h:e})"),
                n,
                &buf,
                &fd,
                TOL,
                round,
            );
        }
    }
    println!(
        "{} models; widest step in q {:e} ({})",
        kanegen::all().len(),
        widest.0,
        widest.1
    );
}

/// The prescribed models' spin(t) is eq. 31 with the TOML's Ω and T, θ its integral;
/// a free hub has no spin law.
#[test]
fn spin_up_law() {
    let mut prescribed = 0;
    for model in kanegen::all() {
        let info = model.info();
        let spec = spec_of(info.name);
        let n = info.dof();
        let Motion::SpinUp {
            steady_rate: om,
            ramp_time: tr,
        } = spec.hub.motion
        else {
            assert!(
                kanegen_testkit::spin(model, 1.0).is_none(),
                "{}: free hub has no spin law",
                info.name
            );
            assert_eq!(info.motion, kanegen_runtime::Motion::Free, "{}", info.name);
            continue;
        };
        prescribed += 1;
        assert_eq!(
            info.motion,
            kanegen_runtime::Motion::SpinUp {
                steady_rate: om,
                ramp_time: tr
            },
            "{}: motion in info",
            info.name
        );
        let zeros = vec![0.0; n];
        for i in 0..=400 {
            let t = 2.0 * tr * f64::from(i) / 400.0;
            let (w, wd) = kanegen_testkit::spin(model, t).expect("prescribed hub has a spin law");
            let (ew, ewd) = if t < tr {
                (
                    om / tr * (t - tr / (2.0 * PI) * (2.0 * PI * t / tr).sin()),
                    om / tr * (1.0 - (2.0 * PI * t / tr).cos()),
                )
            } else {
                (om, 0.0)
            };
            let tol = 1e-13 * om;
            assert!(
                (w - ew).abs() <= tol,
                "{} t = {t}: ω {w} vs {ew}",
                info.name
            );
            assert!(
                (wd - ewd).abs() <= tol / tr,
                "{} t = {t}: ω̇ {wd} vs {ewd}",
                info.name
            );
            let o = model.outputs(model.info().hub_at(t), &zeros, &zeros);
            assert!(
                (o.omega - w).abs() <= tol,
                "{} t = {t}: outputs ω",
                info.name
            );
            let theta = spin_angle(om, tr, t);
            assert!(
                (o.theta - theta).abs() <= 1e-12 * om * tr.max(t),
                "{} t = {t}: θ {} vs ∫ω = {theta}",
                info.name,
                o.theta
            );
        }
        // θ̇ = ω: the angle is the integral of the rate (central differences).
        for &t in &[0.3 * tr, 0.77 * tr, 1.5 * tr] {
            let h = 1e-5;
            let th = |t| model.outputs(model.info().hub_at(t), &zeros, &zeros).theta;
            let d = (th(t + h) - th(t - h)) / (2.0 * h);
            let w = kanegen_testkit::spin(model, t).unwrap().0;
            assert!(
                (d - w).abs() <= 1e-6 * om,
                "{} t = {t}: dθ/dt {d} vs ω {w}",
                info.name
            );
        }
        // ω̇ is the derivative of ω.
        for &t in &[0.1 * tr, 0.5 * tr, 0.9 * tr] {
            let h = 1e-6;
            let d = (kanegen_testkit::spin(model, t + h).unwrap().0
                - kanegen_testkit::spin(model, t - h).unwrap().0)
                / (2.0 * h);
            let wd = kanegen_testkit::spin(model, t).unwrap().1;
            assert!(
                (d - wd).abs() <= 1e-6 * om / tr,
                "{} t = {t}: dω/dt {d} vs ω̇ {wd}",
                info.name
            );
        }
        // Steady after the ramp, at rest before.
        assert_eq!(
            kanegen_testkit::spin(model, tr),
            Some((om, 0.0)),
            "{}: at t = T",
            info.name
        );
        assert_eq!(
            kanegen_testkit::spin(model, 3.0 * tr),
            Some((om, 0.0)),
            "{}: after T",
            info.name
        );
        assert_eq!(
            kanegen_testkit::spin(model, 0.0),
            Some((0.0, 0.0)),
            "{}: at t = 0",
            info.name
        );
        assert_eq!(
            kanegen_testkit::spin(model, -1.0),
            Some((0.0, 0.0)),
            "{}: before 0",
            info.name
        );
    }
    assert!(prescribed > 0, "no prescribed model compiled");
}

/// For a prescribed model the equations depend on t through ω(t), ω̇(t) only: the
/// generated forcing at time t equals the graph evaluated with our own eq. 31.
#[test]
fn time_dependence_is_through_the_spin_law() {
    for model in kanegen::all() {
        let info = model.info();
        let spec = spec_of(info.name);
        let Motion::SpinUp { ramp_time, .. } = spec.hub.motion else {
            continue;
        };
        // Only M and f are compared: the outputs (O(N⁴) for many modes) are not derived.
        let eom = kanegen_codegen::internal::kane::derive(
            &spec,
            kanegen_codegen::internal::kane::DeriveOptions {
                outputs: false,
                ..Default::default()
            },
        );
        let n = eom.dof;
        let mut rng = Lcg::new(77);
        let s0 = random_state(&mut rng, &spec, n);
        for &t in &[
            0.0,
            0.1 * ramp_time,
            0.5 * ramp_time,
            0.99 * ramp_time,
            ramp_time,
            4.0 * ramp_time,
        ] {
            let s = State {
                t,
                q: s0.q.clone(),
                u: s0.u.clone(),
                v: s0.v.clone(),
            };
            let vals = values(&eom, &spec, &s);
            let mut f = vec![0.0; n];
            model.forcing(model.info().hub_at(t), &s.q, &s.u, &mut f);
            let g = eom.graph.eval(&eom.forcing, &vals);
            assert_close(&format!("{} t = {t}: forcing", info.name), n, &f, &g, 1e-12);
            let mut m = vec![0.0; n * n];
            model.mass(model.info().hub_at(t), &s.q, &mut m);
            let g = eom.graph.eval(&eom.mass, &vals);
            assert_close(&format!("{} t = {t}: mass", info.name), n, &m, &g, 1e-12);
        }
        // And the spin does matter: f at t = 0 (ω = 0) differs from f after the ramp.
        let mut f0 = vec![0.0; n];
        let mut f1 = vec![0.0; n];
        model.forcing(model.info().hub_at(0.0), &s0.q, &s0.u, &mut f0);
        model.forcing(model.info().hub_at(2.0 * ramp_time), &s0.q, &s0.u, &mut f1);
        let diff: Vec<f64> = f0.iter().zip(&f1).map(|(a, b)| a - b).collect();
        // Exact inequality: in a very thin plate the spin terms are 1e-9 of the
        // elastic ones, and still there.
        assert!(max_abs(&diff) > 0.0, "{}: forcing ignores ω(t)", info.name);
    }
}
