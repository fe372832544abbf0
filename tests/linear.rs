//! Linear plants (runtime `linear`, `kanegen linearize`, `kanegen bode`): each checked
//! against something the plant code did not produce — the frequency analysis, central
//! differences of the generated right-hand side, closed forms, the nonlinear integrator,
//! and independent readers of the exported files.

use std::f64::consts::PI;

use kanegen_runtime::analysis::frequencies::{self, Stability};
use kanegen_runtime::integrate::State;
use kanegen_runtime::linear::{self, OperatingPoint, Selection, StateSpace};
use kanegen_runtime::model::{HubState, Model, Motion};
use kanegen_runtime::simulation::{Sampling, Simulation};
use kanegen_runtime::{Method, Order};
use nalgebra::{DMatrix, DVector};

mod common;
use common::kanegen;

fn model(name: &str) -> &'static dyn Model {
    kanegen::find(name).unwrap_or_else(|| panic!("{name} is compiled"))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

fn plant(m: &dyn Model, omega: f64) -> (OperatingPoint, StateSpace) {
    let p = OperatingPoint::steady_spin(m, omega).unwrap();
    let ss = linear::linearize(m, &p, &Selection::default()).unwrap();
    (p, ss)
}

/// The pole frequencies with the one entry nearest zero (a prescribed hub's δω, a free
/// hub's rigid rotation) removed.
fn flexible_poles_hz(ss: &StateSpace) -> Vec<f64> {
    let mut hz = ss.poles_hz().unwrap();
    let i = (0..hz.len())
        .min_by(|&a, &b| hz[a].abs().total_cmp(&hz[b].abs()))
        .unwrap();
    hz.remove(i);
    hz
}

fn assert_same(what: &str, got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: {got:?} vs {want:?}");
    for (g, w) in got.iter().zip(want) {
        assert!(
            rel(*g, *w) <= tol,
            "{what}: {g} vs {w} ({:.1e})",
            rel(*g, *w)
        );
    }
}

#[test]
fn poles_equal_the_frequencies_at_several_spins_and_all_three_orders() {
    // Prescribed hub: the hub-held modes (plus δω's pole at 0).
    for (name, spins) in [
        ("seed_spinup_omega15_zero", &[0.0, 5.0, 10.0, 15.0][..]),
        ("seed_spinup_omega10", &[0.0, 5.0, 10.0, 15.0][..]),
        ("kane1987_beam", &[0.0, 2.0, 6.0][..]),
    ] {
        let m = model(name);
        for &w in spins {
            let (_, ss) = plant(m, w);
            let want: Vec<f64> = frequencies::spectrum(m, w)
                .unwrap()
                .modes
                .iter()
                .map(|m| m.frequency_hz)
                .collect();
            assert_same(
                &format!("{name} at {w}"),
                &flexible_poles_hz(&ss),
                &want,
                1e-9,
            );
        }
    }
    // Free hub: the unconstrained modes (plus the rigid rotation's double pole at 0).
    for (name, spins) in [
        ("seed_free_slow_zero", &[0.0, 0.02, 0.5][..]),
        ("seed_free_slow", &[0.0, 0.02, 0.5, 1.6][..]),
        ("seed_free_full", &[0.0, 0.02, 0.5][..]),
        ("slew_pd", &[0.0, 3.0][..]),
    ] {
        let m = model(name);
        assert_eq!(m.info().motion, Motion::Free);
        for &w in spins {
            let (_, ss) = plant(m, w);
            let s = frequencies::spectrum(m, w).unwrap();
            let want: Vec<f64> = s
                .free_hub
                .as_ref()
                .unwrap()
                .unconstrained
                .iter()
                .map(|m| m.frequency_hz)
                .collect();
            assert_same(
                &format!("{name} at {w}"),
                &flexible_poles_hz(&ss),
                &want,
                1e-9,
            );
        }
    }
}

/// ẋ of the generated equations at state x and input v: M⁻¹ f solved here (nalgebra LU)
/// from the generated `mass` and `forcing`; a free hub's torque added to the hub row, a
/// prescribed hub's ω = Ω + δω and ω̇ = v.
fn rhs(m: &dyn Model, omega: f64, x: &[f64], v: f64) -> Vec<f64> {
    let info = m.info();
    let n = info.dof();
    let free = info.motion == Motion::Free;
    let off_u = if free { n } else { n + 1 };
    let q = &x[..n];
    let u = &x[off_u..];
    let hub = if free {
        HubState::spinning(omega)
    } else {
        HubState {
            omega: omega + x[n],
            omega_dot: v,
            ..HubState::spinning(0.0)
        }
    };
    let (mut mm, mut f) = (vec![0.0; n * n], vec![0.0; n]);
    m.mass(hub, q, &mut mm);
    m.forcing(hub, q, u, &mut f);
    if free {
        f[0] += v;
    }
    let ud = DMatrix::from_column_slice(n, n, &mm)
        .lu()
        .solve(&DVector::from_column_slice(&f))
        .unwrap();
    let mut out = u.to_vec();
    if !free {
        out.push(v);
    }
    out.extend(ud.iter());
    out
}

fn state_of(m: &dyn Model, p: &OperatingPoint) -> Vec<f64> {
    let mut x = p.q.clone();
    if m.info().motion != Motion::Free {
        x.push(0.0);
    }
    x.extend(&p.u);
    x
}

#[test]
fn a_and_b_equal_central_differences_of_the_generated_rhs_for_every_compiled_model() {
    // Step rule: h_j = 1e-6 (1 + |x_j|) for the states, 1e-6 for the input; the entries
    // agree to 1e-6 of the largest entry of their row block (the u̇ rows of A and B are
    // M⁻¹ times the Jacobians, the q rows exact).
    for m in kanegen::all() {
        let info = m.info();
        let w = match info.motion {
            Motion::Free => 0.4,
            Motion::SpinUp { steady_rate, .. } => steady_rate.min(5.0),
        };
        let (p, ss) = plant(*m, w);
        let x0 = state_of(*m, &p);
        let nx = x0.len();
        let mut fd = DMatrix::<f64>::zeros(nx, nx + 1);
        for j in 0..=nx {
            let h = if j < nx {
                1e-6 * (1.0 + x0[j].abs())
            } else {
                1e-6
            };
            let (mut xp, mut xm) = (x0.clone(), x0.clone());
            let (mut vp, mut vm) = (0.0, 0.0);
            if j < nx {
                xp[j] += h;
                xm[j] -= h;
            } else {
                vp = h;
                vm = -h;
            }
            let (fp, fm) = (rhs(*m, w, &xp, vp), rhs(*m, w, &xm, vm));
            for i in 0..nx {
                fd[(i, j)] = (fp[i] - fm[i]) / (2.0 * h);
            }
        }
        let mut ab = DMatrix::<f64>::zeros(nx, nx + 1);
        ab.view_mut((0, 0), (nx, nx)).copy_from(&ss.a);
        ab.set_column(nx, &ss.b.column(0));
        let scale = ab.abs().max().max(1.0);
        let worst = (0..nx)
            .flat_map(|i| (0..=nx).map(move |j| (i, j)))
            .map(|(i, j)| {
                let row = ab.row(i).abs().max().max(fd.row(i).abs().max()).max(1e-300);
                (
                    (ab[(i, j)] - fd[(i, j)]).abs() / row.max(1e-12 * scale),
                    i,
                    j,
                )
            })
            .fold((0.0, 0, 0), |a, b| if b.0 > a.0 { b } else { a });
        assert!(
            worst.0 <= 1e-6,
            "{}: A|B entry ({}, {}) = {} vs central difference {} ({:.1e})",
            info.name,
            worst.1,
            worst.2,
            ab[(worst.1, worst.2)],
            fd[(worst.1, worst.2)],
            worst.0
        );
    }
}

#[test]
fn output_rows_equal_central_differences_of_the_generated_outputs() {
    // tip (all models) and a prescribed hub's required torque, through u̇ of the generated
    // rhs: the rows that are interpolated rather than taken from generated Jacobians.
    for name in ["seed_spinup_omega10", "kane1987_beam", "seed_free_full"] {
        let m = model(name);
        let info = m.info();
        let free = info.motion == Motion::Free;
        let w = if free { 0.4 } else { 3.0 };
        let p = OperatingPoint::steady_spin(m, w).unwrap();
        let outs: Vec<String> = if free {
            vec!["tip".into()]
        } else {
            vec!["tip".into(), "torque".into()]
        };
        let ss = linear::linearize(
            m,
            &p,
            &Selection {
                outputs: Some(outs.clone()),
                ..Selection::default()
            },
        )
        .unwrap();
        let n = info.dof();
        let x0 = state_of(m, &p);
        let nx = x0.len();
        let y = |x: &[f64], v: f64| -> Vec<f64> {
            let off_u = if free { n } else { n + 1 };
            let (q, u) = (&x[..n], &x[off_u..]);
            let hub = if free {
                HubState::spinning(w)
            } else {
                HubState {
                    omega: w + x[n],
                    omega_dot: v,
                    ..HubState::spinning(0.0)
                }
            };
            let tip = m.outputs(hub, q, u).tip;
            if free {
                return vec![tip];
            }
            let ud = &rhs(m, w, x, v)[off_u..];
            let tau = m
                .capabilities()
                .required_torque
                .unwrap()
                .required_torque(hub, q, u, ud);
            vec![tip, tau]
        };
        for j in 0..=nx {
            let h = if j < nx {
                1e-6 * (1.0 + x0[j].abs())
            } else {
                1e-6
            };
            let (mut xp, mut xm) = (x0.clone(), x0.clone());
            let (mut vp, mut vm) = (0.0, 0.0);
            if j < nx {
                xp[j] += h;
                xm[j] -= h;
            } else {
                vp = h;
                vm = -h;
            }
            let (yp, ym) = (y(&xp, vp), y(&xm, vm));
            for r in 0..outs.len() {
                let fd = (yp[r] - ym[r]) / (2.0 * h);
                let got = if j < nx { ss.c[(r, j)] } else { ss.d[(r, 0)] };
                let row = ss.c.row(r).abs().max().max(ss.d[(r, 0)].abs()).max(1e-300);
                assert!(
                    (got - fd).abs() <= 1e-6 * row,
                    "{name}: {} column {j}: {got} vs {fd}",
                    outs[r]
                );
            }
        }
    }
}

#[test]
fn the_relative_equilibrium_satisfies_the_equations_to_rounding() {
    for (name, w) in [
        ("kane1987_beam", 6.0),
        ("seed_spinup_omega10", 10.0),
        ("seed_free_full", 1.6),
        ("seed_free_slow", 1.0),
        ("stab_fast_spin", 30.0),
    ] {
        let m = model(name);
        let info = m.info();
        let n = info.dof();
        let p = OperatingPoint::steady_spin(m, w).unwrap();
        // The scale of the terms that cancel: the centrifugal load at q = 0 and the elastic
        // force at q_e.
        let hub = HubState::spinning(w);
        let mut u = vec![0.0; n];
        if info.motion == Motion::Free {
            u[0] = w;
        }
        let mut load = vec![0.0; n];
        m.forcing(hub, &vec![0.0; n], &u, &mut load);
        let (mut mm, mut f, mut dq, mut du) = (
            vec![0.0; n * n],
            vec![0.0; n],
            vec![0.0; n * n],
            vec![0.0; n * n],
        );
        m.evaluate_all(hub, &p.q, &p.u, &mut mm, &mut f, &mut dq, &mut du);
        let dqm = DMatrix::from_column_slice(n, n, &dq);
        let elastic = (dqm.abs() * DVector::from_iterator(n, p.q.iter().map(|x| x.abs()))).max();
        let scale = load.iter().fold(0.0f64, |a, x| a.max(x.abs())).max(elastic);
        assert!(scale > 0.0, "{name}: a centrifugal load at Ω = {w}");
        assert!(
            p.residual <= 1e-13 * scale,
            "{name}: residual {:.1e} against terms of {scale:.1e}",
            p.residual
        );
        assert!(p.equilibrium().iter().any(|q| *q != 0.0));
    }
}

#[test]
fn the_zeros_of_torque_to_theta_are_the_hub_held_frequencies() {
    for (name, spins) in [
        ("seed_free_slow", &[0.0, 0.5, 1.0][..]),
        ("seed_free_slow_zero", &[0.0, 0.5][..]),
        ("seed_free_full", &[0.0, 1.0][..]),
        ("slew_pd", &[0.0][..]),
    ] {
        let m = model(name);
        for &w in spins {
            let (_, ss) = plant(m, w);
            let mut zeros: Vec<f64> = ss
                .zeros("torque", "theta")
                .unwrap()
                .iter()
                .filter(|z| z.im > 0.0)
                .map(|z| z.im / (2.0 * PI))
                .collect();
            zeros.sort_by(f64::total_cmp);
            let held: Vec<f64> = frequencies::spectrum(m, w)
                .unwrap()
                .modes
                .iter()
                .filter(|m| m.stability == Stability::Stable)
                .map(|m| m.frequency_hz)
                .collect();
            assert_same(&format!("{name} at {w}"), &zeros, &held, 1e-8);
        }
    }
}

#[test]
fn low_frequency_theta_over_torque_is_the_rigid_body() {
    for name in ["seed_free_slow", "seed_free_full", "slew_pd"] {
        let m = model(name);
        let spec = kanegen_testkit::spec(name);
        let (j, r0) = (spec.hub.inertia, spec.hub.radius);
        let (a, b, rho) = (
            spec.plate.length,
            spec.plate.width,
            spec.plate.areal_density,
        );
        // J_total = J + ∫∫ ρ (r0 + x)² dA, from the model file alone.
        let j_total = j + rho * b * ((r0 + a).powi(3) - r0.powi(3)) / 3.0;
        let (_, ss) = plant(m, 0.0);
        let f1 = flexible_poles_hz(&ss)[0];
        for f in [1e-4 * f1, 1e-3 * f1] {
            let g = ss.frequency_response("torque", "theta", &[f]).unwrap()[0];
            let want = 1.0 / (j_total * (2.0 * PI * f).powi(2));
            // G = 1/(J_total s²) (1 + O((f/f1)²)); phase −180°.
            assert!(
                rel(g.norm(), want) <= 1e-5,
                "{name} at {f} Hz: {} vs {want}",
                g.norm()
            );
            assert!(
                (g.arg().abs() - PI).abs() < 1e-6,
                "{name}: phase {}",
                g.arg()
            );
        }
    }
}

#[test]
fn small_amplitude_simulation_agrees_with_the_linear_response_to_second_order() {
    // seed_free_full (full order: geometrically nonlinear) spinning at Ω = 0.5 rad/s,
    // perturbed from its relative equilibrium in the first transverse mode and the hub
    // rate; the nonlinear run against x_e + exp(A t) δx (exact: the matrix exponential).
    let m = model("seed_free_full");
    let w = 0.5;
    let (p, ss) = plant(m, w);
    let info = m.info();
    let n = info.dof();
    let names = &ss.state_names;
    let k = names.iter().position(|s| s == "q_transverse_1_1").unwrap();
    let mut dx = DVector::<f64>::zeros(2 * n);
    dx[k] = 0.05;
    dx[n] = 0.01; // δω
    let t_end = 4.0;
    let mut errors = Vec::new();
    for eps in [1.0, 0.1] {
        let dx = &dx * eps;
        let q0: Vec<f64> = (0..n).map(|i| p.q[i] + dx[i]).collect();
        let u0: Vec<f64> = (0..n).map(|i| p.u[i] + dx[n + i]).collect();
        let times: Vec<f64> = (1..=8).map(|i| i as f64 * t_end / 8.0).collect();
        let run = Simulation::new(m)
            .method(Method::Dop853)
            .tolerances(1e-12, 1e-14)
            .t_end(t_end)
            .start(State {
                t: 0.0,
                q: q0,
                u: u0,
            })
            .sampling(Sampling::At(times.clone()))
            .run()
            .unwrap();
        assert!(run.completed());
        let mut worst: f64 = 0.0;
        for s in &run.samples {
            if s.t == 0.0 {
                continue;
            }
            let lin = (&ss.a * s.t).exp() * &dx;
            // θ of the run carries the steady rotation Ω t.
            let mut x = s.q.clone();
            x[0] -= w * s.t;
            x.extend(&s.u);
            for i in 0..2 * n {
                let xe = if i < n { p.q[i] } else { p.u[i - n] };
                worst = worst.max((x[i] - xe - lin[i]).abs());
            }
        }
        errors.push((eps, worst, dx.amax()));
    }
    let ratio = errors[0].1 / errors[1].1;
    // O(ε²): a tenth of the perturbation, a hundredth of the error.
    assert!(
        (60.0..=160.0).contains(&ratio),
        "errors {errors:?}: ratio {ratio}"
    );
    assert!(errors[1].1 < 1e-2 * errors[1].2, "{errors:?}");
}

const ONE_MODE: &str = r#"
name = "one_mode_free"
order = "first"
[hub]
motion = "free"
inertia = 2.0
[plate]
length = 1.0
width = 0.5
thickness = 0.0025
youngs_modulus = 7.0e10
poisson_ratio = 0.3
areal_density = 7.5
[modes]
transverse = [1, 1]
"#;

#[test]
fn one_mode_panel_on_a_free_hub_obeys_the_closed_form() {
    let spec = kanegen_codegen::model::parse_model("one_mode_free.toml", ONE_MODE).unwrap();
    let m = kanegen_cli::interpreted::Interpreted::derive(&spec, "one_mode_free.toml", ONE_MODE);
    let (j, a, b, h, e, nu, rho): (f64, f64, f64, f64, f64, f64, f64) =
        (2.0, 1.0, 0.5, 0.0025, 7.0e10, 0.3, 7.5);
    // The first cantilever mode C1(ξ), β1 = 1.8751040687…: ω_c² = β⁴ D/(ρ a⁴);
    // c = ∫∫ ρ x φ dA = ρ b a² ∫ξ C1 dξ = ρ b a² · 2/β², M_ee = ρ a b, so δ² = ρ b a³ (2/β²)².
    let beta: f64 = 1.875_104_068_711_961;
    let d = e * h.powi(3) / (12.0 * (1.0 - nu * nu));
    let wc2 = beta.powi(4) * d / (rho * a.powi(4));
    let delta2 = rho * b * a.powi(3) * (2.0 / (beta * beta)).powi(2);
    let j_total = j + rho * b * a.powi(3) / 3.0;
    let wu = (wc2 * j_total / (j_total - delta2)).sqrt();
    let s = frequencies::spectrum(&m, 0.0).unwrap();
    let free = s.free_hub.as_ref().unwrap();
    assert!(rel(s.modes[0].frequency_hz, wc2.sqrt() / (2.0 * PI)) < 1e-9);
    assert!(rel(free.effective_inertia[0], delta2) < 1e-9, "{free:?}");
    assert!(rel(free.total_inertia, j_total) < 1e-12);
    assert_eq!(free.unconstrained.len(), 1);
    assert!(
        rel(free.unconstrained[0].frequency_hz, wu / (2.0 * PI)) < 1e-9,
        "{} vs {}",
        free.unconstrained[0].frequency_hz,
        wu / (2.0 * PI)
    );
    // And the plant's poles say the same.
    let (_, ss) = plant(&m, 0.0);
    assert!(rel(flexible_poles_hz(&ss)[0], wu / (2.0 * PI)) < 1e-9);
    // One mode is far from complete: δ²/(J_total − J) < 1.
    assert!(
        free.completeness > 0.5 && free.completeness < 1.0,
        "{}",
        free.completeness
    );
}

#[test]
fn completeness_grows_towards_one_with_the_mode_set() {
    let s = frequencies::spectrum(model("seed_free_slow"), 0.0).unwrap();
    let free = s.free_hub.unwrap();
    assert_eq!(free.participation.len(), s.modes.len());
    assert!(
        free.completeness > 0.9 && free.completeness <= 1.0 + 1e-12,
        "{}",
        free.completeness
    );
    for (d, e) in free.participation.iter().zip(&free.effective_inertia) {
        assert!(*d >= 0.0 && rel(*e, d * d) < 1e-15);
    }
}

#[test]
fn closed_loop_folds_the_pd_law_and_matches_the_wrapped_model() {
    // slew_pd's law τ = −k(θ − θ*) − c ω, folded into A, against central differences of
    // the rhs of the model wrapped in its own law (the runtime's `WithTorque`).
    let m = model("slew_pd");
    let p = OperatingPoint::steady_spin(m, 0.0).unwrap();
    let ss = linear::linearize(
        m,
        &p,
        &Selection {
            closed_loop: true,
            outputs: Some(vec!["theta".into(), "torque".into()]),
            ..Selection::default()
        },
    )
    .unwrap();
    let wrapped = kanegen_runtime::torque::WithTorque::from_model_file(m).unwrap();
    let n = m.info().dof();
    let target = match m.info().torque_law {
        Some(kanegen_runtime::TorqueLaw::Pd { target_angle, .. }) => *target_angle,
        _ => unreachable!(),
    };
    // About θ = θ*: the law's equilibrium (the plant is the same at every θ).
    let mut x0 = p.q.clone();
    x0[0] = target;
    x0.extend(&p.u);
    let f = |x: &[f64]| {
        let mut ud = vec![0.0; n];
        kanegen_runtime::acceleration(&wrapped, HubState::free(0.0), &x[..n], &x[n..], &mut ud);
        let mut out = x[n..].to_vec();
        out.extend(ud);
        out
    };
    for j in 0..2 * n {
        let h = 1e-6 * (1.0 + x0[j].abs());
        let (mut xp, mut xm) = (x0.clone(), x0.clone());
        xp[j] += h;
        xm[j] -= h;
        let (fp, fm) = (f(&xp), f(&xm));
        for i in 0..2 * n {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            let row = ss.a.row(i).abs().max().max(1e-300);
            assert!(
                (ss.a[(i, j)] - fd).abs() <= 1e-6 * row,
                "A[{i},{j}] {} vs {fd}",
                ss.a[(i, j)]
            );
        }
    }
    // The closed loop is stable (a PD slew) and the torque output is the law plus input.
    assert!(ss.poles().unwrap().iter().all(|z| z.re < 1e-9));
    let (k, c) = match m.info().torque_law {
        Some(kanegen_runtime::TorqueLaw::Pd {
            stiffness, damping, ..
        }) => (*stiffness, *damping),
        _ => unreachable!(),
    };
    assert_eq!(ss.c[(1, 0)], -k);
    assert_eq!(ss.c[(1, n)], -c);
    assert_eq!(ss.d[(1, 0)], 1.0);
}

#[test]
fn frequency_structure_in_the_hub_rate_is_exact() {
    // The basis of the prescribed hub's δω column and B: f is f0 + ω f1 + ω² f2 + ω̇ f3
    // exactly (third differences in ω and the ω̇ step's dependence on ω vanish to rounding).
    for m in kanegen::all() {
        let info = m.info();
        if info.motion == Motion::Free {
            continue;
        }
        let n = info.dof();
        let q: Vec<f64> = (0..n).map(|i| 1e-3 * ((i as f64) + 1.0).sin()).collect();
        let u: Vec<f64> = (0..n).map(|i| 1e-2 * ((i as f64) + 2.0).cos()).collect();
        let f = |w: f64, wd: f64| {
            let mut out = vec![0.0; n];
            m.forcing(
                HubState {
                    omega: w,
                    omega_dot: wd,
                    ..HubState::spinning(0.0)
                },
                &q,
                &u,
                &mut out,
            );
            out
        };
        let (f0, f1, f2, f3) = (f(1.0, 0.0), f(2.0, 0.0), f(3.0, 0.0), f(4.0, 0.0));
        let (g1, g3) = (f(1.0, 1.0), f(3.0, 1.0));
        for i in 0..n {
            let scale = f3[i].abs().max(f0[i].abs()).max(g1[i].abs()).max(1e-300);
            let third = f3[i] - 3.0 * f2[i] + 3.0 * f1[i] - f0[i];
            let cross = (g3[i] - f2[i]) - (g1[i] - f0[i]);
            assert!(
                third.abs() <= 1e-11 * scale,
                "{}: row {i}: {third}",
                info.name
            );
            assert!(
                cross.abs() <= 1e-11 * scale,
                "{}: row {i}: {cross}",
                info.name
            );
        }
    }
}

// ----------------------------------------------------------------------------------------
// The command line.

fn scratch(name: &str) -> std::path::PathBuf {
    common::scratch("linear", name)
}

/// Equal to the last bit or two: serde_json's default float parser (no `float_roundtrip`)
/// may round the printed shortest form one unit off.
fn same(got: f64, want: f64, what: &str) {
    assert!(
        (got - want).abs() <= 2.0 * f64::EPSILON * want.abs(),
        "{what}: {got} vs {want}"
    );
}

fn json_matrix(v: &serde_json::Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

fn json_strings(v: &serde_json::Value) -> Vec<String> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().to_owned())
        .collect()
}

#[test]
fn linearize_json_and_exports_read_back_by_independent_readers() {
    let dir = scratch("exports");
    let (json_p, mat_p, npz_p) = (dir.join("p.json"), dir.join("p.mat"), dir.join("p.npz"));
    let (code, out, err) = kanegen(&["linearize", "seed_free_slow", "--json", "--omega", "0.3"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for key in [
        "model",
        "omega",
        "equilibrium",
        "states",
        "inputs",
        "outputs",
        "a",
        "b",
        "c",
        "d",
        "poles_hz",
    ] {
        assert!(v.get(key).is_some(), "{key} in {out}");
    }
    assert!(v["equilibrium"]["q"].is_array());
    assert_eq!(json_strings(&v["inputs"]), ["torque"]);
    assert_eq!(json_strings(&v["outputs"]), ["theta", "omega", "tip"]);
    for p in [&json_p, &mat_p, &npz_p] {
        let (code, _, err) = kanegen(&[
            "linearize",
            "seed_free_slow",
            "--omega",
            "0.3",
            "--out",
            p.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
    }
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json_p).unwrap()).unwrap();
    assert_eq!(file, v);
    let (a, b, c, d) = (
        json_matrix(&v["a"]),
        json_matrix(&v["b"]),
        json_matrix(&v["c"]),
        json_matrix(&v["d"]),
    );
    let states = json_strings(&v["states"]);

    // .mat through matrw.
    let mat = matrw::load_matfile(mat_p.to_str().unwrap()).unwrap();
    for (name, want) in [("A", &a), ("B", &b), ("C", &c), ("D", &d)] {
        let var = &mat[name];
        assert_eq!(var.dim(), vec![want.len(), want[0].len()], "{name}");
        let got: Vec<f64> = var.to_vec_f64().unwrap(); // column-major
        let rows = want.len();
        for (k, g) in got.iter().enumerate() {
            same(*g, want[k % rows][k / rows], name);
        }
    }
    let names: Vec<String> = (0..states.len())
        .map(|i| {
            mat["states"][i]
                .to_vec_char()
                .unwrap()
                .into_iter()
                .collect::<String>()
        })
        .collect();
    assert_eq!(names, states);

    // .npz through the zip crate's reader and npyz.
    let bytes = std::fs::read(&npz_p).unwrap();
    let mut zip = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
    for (name, want) in [("A", &a), ("B", &b), ("C", &c), ("D", &d)] {
        let mut entry = zip.by_name(&format!("{name}.npy")).unwrap();
        let mut buf = Vec::new();
        std::io::Read::read_to_end(&mut entry, &mut buf).unwrap();
        let npy = npyz::NpyFile::new(&buf[..]).unwrap();
        assert_eq!(npy.shape(), &[want.len() as u64, want[0].len() as u64]);
        let got: Vec<f64> = npy.into_vec().unwrap(); // C order
        let flat: Vec<f64> = want.iter().flatten().copied().collect();
        assert_eq!(got.len(), flat.len());
        for (g, w) in got.iter().zip(&flat) {
            same(*g, *w, name);
        }
    }

    // And scipy / numpy, when present.
    let script = format!(
        "import json, numpy as np, scipy.io as sio\n\
         m = sio.loadmat({mat:?}); z = np.load({npz:?})\n\
         print(json.dumps({{'mat': {{k: m[k].tolist() for k in 'ABCD'}}, \
         'npz': {{k: z[k].tolist() for k in 'ABCD'}}, \
         'mat_states': [str(s[0]) for s in m['states'][0]], \
         'npz_states': [str(s) for s in z['states']]}}))\n",
        mat = mat_p.to_str().unwrap(),
        npz = npz_p.to_str().unwrap()
    );
    let python = std::env::var("KANEGEN_PYTHON").unwrap_or_else(|_| "python3".to_owned());
    match std::process::Command::new(&python)
        .args(["-c", &script])
        .output()
    {
        Ok(o) if o.status.success() => {
            let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            for (k, want) in [("A", &a), ("B", &b), ("C", &c), ("D", &d)] {
                for file in ["mat", "npz"] {
                    let got = json_matrix(&r[file][k]);
                    assert_eq!(got.len(), want.len(), "{file} {k}");
                    for (g, w) in got.iter().flatten().zip(want.iter().flatten()) {
                        same(*g, *w, k);
                    }
                }
            }
            assert_eq!(json_strings(&r["mat_states"]), states);
            assert_eq!(json_strings(&r["npz_states"]), states);
        }
        Ok(o) => println!(
            "skipped the scipy/numpy read-back: {python} without scipy/numpy ({}); set \
             KANEGEN_PYTHON to a python3 that has them",
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or("")
        ),
        Err(e) => println!("skipped the scipy/numpy read-back: no {python} ({e})"),
    }
}

#[test]
fn linearize_and_bode_refuse_bad_input_with_exit_1() {
    let (code, _, err) = kanegen(&["linearize", "seed_free_slow", "--outputs", "theta,tipp"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("unknown output `tipp`") && err.contains("theta, omega, tip, torque"),
        "{err}"
    );
    let (code, _, err) = kanegen(&["linearize", "seed_spinup_omega10", "--inputs", "torque"]);
    assert_eq!(code, 1);
    assert!(err.contains("valid inputs: hub_acceleration"), "{err}");
    let (code, _, err) = kanegen(&["linearize", "slew_bang_bang", "--closed-loop"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("bang_bang") && err.contains("function of time"),
        "{err}"
    );
    let (code, _, err) = kanegen(&["linearize", "seed_free_slow", "--closed-loop"]);
    assert_eq!(code, 1);
    assert!(err.contains("no `[hub.torque]` law"), "{err}");
    let (code, _, err) = kanegen(&["linearize", "seed_free_slow", "--omega", "2e4"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("out of range") && err.contains("10000"),
        "{err}"
    );
    let (code, _, err) = kanegen(&["linearize", "seed_spinup_omega10", "--omega", "-1"]);
    assert_eq!(code, 1);
    assert!(err.contains("out of range"), "{err}");
    let (code, _, err) = kanegen(&["linearize", "seed_free_slow", "--out", "x.txt"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("FILE.mat") && err.contains("FILE.npz"),
        "{err}"
    );
    // The zero-order model above its critical spin: a result, with the unstable poles.
    let (code, out, err) = kanegen(&["linearize", "seed_spinup_omega15_zero", "--omega", "15"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("UNSTABLE"), "{out}");
    let (code, out, _) = kanegen(&[
        "linearize",
        "seed_spinup_omega15_zero",
        "--omega",
        "15",
        "--json",
    ]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(!v["unstable_poles"].as_array().unwrap().is_empty());
    // bode
    for freq in ["0:10:100", "1:0.5:10", "0.1:10:1", "a:b:c", "0.1:10"] {
        let (code, _, err) = kanegen(&[
            "bode",
            "seed_free_slow",
            "--input",
            "torque",
            "--output",
            "theta",
            "--freq",
            freq,
        ]);
        assert_eq!(code, 1, "{freq}");
        assert!(err.contains("FROM:TO:N"), "{err}");
    }
    let (code, _, err) = kanegen(&[
        "bode",
        "seed_free_slow",
        "--input",
        "torq",
        "--output",
        "theta",
        "--freq",
        "0.1:1:10",
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("valid inputs: torque"), "{err}");
}

#[test]
fn bode_writes_the_csv_and_the_plot() {
    let dir = scratch("bode");
    let (csv, svg) = (dir.join("b.csv"), dir.join("b.svg"));
    let (code, out, err) = kanegen(&[
        "bode",
        "seed_free_slow",
        "--omega",
        "0",
        "--input",
        "torque",
        "--output",
        "tip",
        "--freq",
        "0.01:10:1000",
        "--out",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("wrote"), "{out}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("frequency_hz,magnitude,magnitude_db,phase_deg")
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 1000);
    assert!(rel(rows[0][0], 0.01) < 1e-12 && rows[999][0] == 10.0);
    for r in &rows {
        assert!(
            rel(r[2], 20.0 * r[1].log10()) < 1e-12 || (r[2] - 20.0 * r[1].log10()).abs() < 1e-9
        );
    }
    let s = std::fs::read_to_string(&svg).unwrap();
    assert!(s.contains("poles (resonances)") && s.contains("zeros (anti-resonances)"));
    // Without files the CSV goes to stdout.
    let (code, out, _) = kanegen(&[
        "bode",
        "seed_spinup_omega10",
        "--input",
        "hub_acceleration",
        "--output",
        "tip",
        "--freq",
        "0.1:100:5",
    ]);
    assert_eq!(code, 0);
    assert_eq!(out.lines().count(), 6);
}

#[test]
fn frequencies_json_adds_the_free_hub_keys_and_keeps_the_old_ones() {
    let (code, out, err) = kanegen(&["frequencies", "seed_free_slow", "--omega", "0", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for key in [
        "model",
        "omega",
        "order",
        "frequencies_hz",
        "stability",
        "transverse_share",
        "unconstrained_hz",
        "participation",
        "effective_inertia",
        "completeness",
    ] {
        assert!(v.get(key).is_some(), "{key}");
    }
    let held = v["frequencies_hz"].as_array().unwrap();
    let free = v["unconstrained_hz"].as_array().unwrap();
    assert_eq!(held.len(), free.len());
    // Freeing the hub stiffens every mode that couples to it (interlacing).
    assert!(free[0].as_f64().unwrap() > held[0].as_f64().unwrap());
    let (code, out, _) = kanegen(&["frequencies", "seed_free_slow", "--omega", "0"]);
    assert_eq!(code, 0);
    assert!(
        out.contains("unconstrained_Hz") && out.contains("completeness"),
        "{out}"
    );
    // A prescribed hub: as before.
    let (_, out, _) = kanegen(&["frequencies", "seed_spinup_omega10", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v.get("unconstrained_hz").is_none());
    let _ = Order::Full;
}
