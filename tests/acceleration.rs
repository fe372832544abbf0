//! `acceleration` (u̇ with the constant M⁻¹ folded in at generation time) equals the solve
//! of M u̇ = f, for every compiled model with a constant mass matrix; and for every free
//! hub, whose zero/first-order `acceleration` is the bordered solve with the constant
//! deformation block's inverse folded in, the bordered structure is detected exactly when
//! it holds and the result equals the solve at random states.

use kanegen_codegen::internal::kane::{DeriveOptions, derive};
use kanegen_core::{Motion, Order};
use kanegen_runtime::linalg::MassSolver;

#[test]
fn folded_inverse_equals_the_solve() {
    let mut checked = 0;
    for m in kanegen::all() {
        let info = m.info();
        if !info.mass_constant {
            continue;
        }
        let n = info.dof();
        let mut solver = MassSolver::new(info);
        for k in 0..5 {
            let x = |i: usize, s: f64| s * (((i * 7 + k * 13) % 11) as f64 - 5.0);
            let q: Vec<f64> = (0..n).map(|i| x(i, 1e-3)).collect();
            let u: Vec<f64> = (0..n).map(|i| x(i + 3, 1e-2)).collect();
            let t = 0.7 * k as f64 + 0.3;
            let mut want = vec![0.0; n];
            m.forcing(m.info().hub_at(t), &q, &u, &mut want);
            solver.solve(*m, t, &q, &mut want).unwrap();
            let mut got = vec![0.0; n];
            kanegen_runtime::acceleration(m, m.info().hub_at(t), &q, &u, &mut got);
            let scale = want.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() <= 1e-12 * scale, "{}: {g} vs {w}", info.name);
            }
        }
        checked += 1;
    }
    assert!(checked >= 3, "only {checked} constant-mass models");
}

#[test]
fn provided_acceleration_solves_state_dependent_mass() {
    // A hand-written problem with M(q) uses the trait's provided method.
    use kanegen_runtime::Model;
    let m = kanegen_runtime::problems::DoublePendulum::new();
    let n = m.info().dof();
    let q = vec![0.3; n];
    let u = vec![-0.2; n];
    let mut want = vec![0.0; n];
    m.forcing(m.info().hub_at(0.0), &q, &u, &mut want);
    MassSolver::new(m.info())
        .solve(&m, 0.0, &q, &mut want)
        .unwrap();
    let mut got = vec![0.0; n];
    kanegen_runtime::acceleration(&m, m.info().hub_at(0.0), &q, &u, &mut got);
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() <= 1e-12 * w.abs().max(1.0), "{g} vs {w}");
    }
}

/// Seeded states (a 64-bit LCG with Knuth's MMIX constants): q in ±0.3 (stretch ±3e-6),
/// u in ±1 (stretch ±1e-2), ω in [0.5, 2].
fn random_states(
    info: &kanegen_runtime::ModelInfo,
    count: usize,
) -> Vec<(f64, Vec<f64>, Vec<f64>)> {
    let mut x: u64 = 0x626f_7264_6572_6564;
    let mut uniform = |lo: f64, hi: f64| {
        x = x
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        lo + (hi - lo) * ((x >> 11) as f64 / (1u64 << 53) as f64)
    };
    let n = info.dof();
    (0..count)
        .map(|_| {
            let t = uniform(0.0, 10.0);
            let mut q: Vec<f64> = (0..n).map(|_| uniform(-0.3, 0.3)).collect();
            let mut u: Vec<f64> = (0..n).map(|_| uniform(-1.0, 1.0)).collect();
            u[0] = uniform(0.5, 2.0);
            for (i, name) in info.coordinates.iter().enumerate() {
                if name.starts_with("q_stretch") {
                    q[i] *= 1e-5;
                    u[i] *= 1e-2;
                }
            }
            (t, q, u)
        })
        .collect()
}

#[test]
fn bordered_solve_is_detected_exactly_when_the_deformation_block_is_constant() {
    let mut bordered = 0;
    for m in kanegen::all() {
        let info = m.info();
        if !matches!(info.motion, Motion::Free) || info.mass_constant {
            continue;
        }
        let n = info.dof();
        // The deformation block A (rows and columns 1..n) of the compiled M at random
        // states: constant to the bit, or not.
        let states = random_states(info, 8);
        let block = |q: &[f64]| {
            let mut mm = vec![0.0; n * n];
            m.mass(m.info().hub_at(0.0), q, &mut mm);
            (1..n)
                .flat_map(|c| (1..n).map(move |r| r + c * n))
                .map(|k| mm[k])
                .collect::<Vec<f64>>()
        };
        let a0 = block(&states[0].1);
        let constant = states.iter().all(|(_, q, _)| block(q) == a0);
        let eom = derive(
            &kanegen_testkit::spec(info.name),
            DeriveOptions {
                outputs: false,
                ..DeriveOptions::default()
            },
        );
        // Folded: the block's inverse folded in (`bordered`); with run-time parameters in
        // M: taken per parameter set (`runtime_inverse`), the bordered solve all the same.
        let runtime_block = eom.runtime_inverse.as_ref().is_some_and(|r| {
            r.kind == kanegen_codegen::internal::kane::RuntimeInverseKind::DeformationBlock
        });
        let bordered_solve = eom.bordered || runtime_block;
        assert_eq!(
            bordered_solve, constant,
            "{}: bordered detection",
            info.name
        );
        assert_eq!(
            constant,
            info.order != Order::Full,
            "{}: the deformation block is constant exactly at zero/first order",
            info.name
        );
        assert_eq!(eom.acceleration.is_some(), bordered_solve, "{}", info.name);
        bordered += usize::from(bordered_solve);
    }
    assert!(bordered >= 4, "only {bordered} bordered models");
}

#[test]
fn bordered_solve_equals_both_generic_solves_at_random_states() {
    let mut checked = 0;
    for m in kanegen::all() {
        let info = m.info();
        if !matches!(info.motion, Motion::Free) || info.mass_constant {
            continue;
        }
        let eom = derive(
            &kanegen_testkit::spec(info.name),
            DeriveOptions {
                outputs: false,
                ..DeriveOptions::default()
            },
        );
        if eom.acceleration.is_none() {
            // Full order: `acceleration` is the provided solve itself. (A model with
            // run-time parameters has the bordered solve through its gains: checked too.)
            continue;
        }
        let n = info.dof();
        let mut solver = MassSolver::new(info);
        let mut worst = 0.0f64;
        for (t, q, u) in random_states(info, 64) {
            let mut want = vec![0.0; n];
            m.forcing(m.info().hub_at(t), &q, &u, &mut want);
            solver.solve(*m, t, &q, &mut want).unwrap();
            let mut generic = vec![0.0; n];
            kanegen_runtime::model::solve_acceleration(
                *m,
                m.info().hub_at(t),
                &q,
                &u,
                &mut generic,
            );
            let mut got = vec![0.0; n];
            kanegen_runtime::acceleration(m, m.info().hub_at(t), &q, &u, &mut got);
            for i in 0..n {
                for (what, w) in [("MassSolver", want[i]), ("solve_acceleration", generic[i])] {
                    let err = (got[i] - w).abs() / w.abs().max(f64::MIN_POSITIVE);
                    worst = worst.max(err);
                    assert!(
                        (got[i] - w).abs() <= 1e-11 * w.abs(),
                        "{}: u̇[{i}] = {:e} vs {what} {w:e} (relative {err:e})",
                        info.name,
                        got[i]
                    );
                }
            }
        }
        eprintln!("{}: worst relative difference {worst:.1e}", info.name);
        checked += 1;
    }
    assert!(checked >= 4, "only {checked} bordered models");
}
