//! A hub torque written as a Rust closure equal to the built-in PD law gives the same
//! trajectory as the model file's `[hub.torque] law = "pd"` run through the command line
//! (issue 14): every CSV row of `kanegen simulate slew_pd` — t, ω, tip, energy, momentum,
//! torque, θ and every modal coordinate — against the same scene run in process by
//! `Simulation` on `WithTorque::new(model, &from_fn(…))`, to 1e-12 relative.
//!
//! The two paths share the compiled model and nothing of the torque: the CLI applies the
//! file's [`TorqueLaw`](kanegen_runtime::torque::TorqueLaw) (`WithTorque::from_model_file`,
//! affine, analytic Jacobian) and writes the rows itself; here the closure restates
//! τ = −k (θ − θ*) − c ω with the gains written below (and checked against the file), and
//! `Simulation` samples the run. Why 1e-12 is a fair expectation:
//! - with the model file's implicit Wilson-θ (`a_closure_with_its_analytic_jacobian_…`), the
//!   closure carries the analytic Jacobian (`with_jacobian`): τ and ∂τ are then the same
//!   numbers on both paths, so Newton takes the same iterates (slew_pd is full order, so the
//!   model is not marked linear on either path);
//! - with explicit Dormand–Prince 5(4) at a fixed tolerance (`a_closure_without_…`), the
//!   closure has no Jacobian at all: the method never evaluates one, and its steps and step
//!   sizes depend only on the values of τ.

mod common;

use kanegen_runtime::simulation::{Sample, Sampling, Simulation};
use kanegen_runtime::torque::{TorqueJacobian, TorqueLaw, WithTorque, from_fn};
use kanegen_runtime::{Method, Model};

/// slew_pd's `[hub.torque]`, restated (the test checks the file says the same).
const TARGET: f64 = 0.5;
const STIFFNESS: f64 = 4.0;
const DAMPING: f64 = 4.0;
/// Output interval of both runs, s.
const DT_OUT: &str = "0.01";

fn model() -> &'static dyn Model {
    kanegen::find("slew_pd").expect("slew_pd is compiled")
}

/// `kanegen simulate slew_pd --out <csv> --dt-out 0.01 <extra>`: (header, rows).
fn cli_rows(tag: &str, extra: &[&str]) -> (Vec<String>, Vec<Vec<f64>>) {
    let dir = common::scratch("closure_vs_cli", tag);
    let csv = dir.join("a.csv");
    let csv_arg = csv.to_str().unwrap();
    let mut args = vec!["simulate", "slew_pd", "--out", csv_arg, "--dt-out", DT_OUT];
    args.extend_from_slice(extra);
    let (code, out, err) = common::kanegen(&args);
    assert_eq!(code, 0, "kanegen simulate failed:\n{out}\n{err}");
    let text = std::fs::read_to_string(&csv).expect("the CSV was written");
    let mut lines = text.lines();
    let header = lines
        .next()
        .expect("a header")
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or_else(|e| panic!("`{v}`: {e}")))
                .collect()
        })
        .collect();
    (header, rows)
}

/// The CLI's row layout, from a sample: t, ω, tip, energy, momentum, torque, θ, q[1..].
fn row(w: &WithTorque<'_>, s: &Sample) -> Vec<f64> {
    let torque = kanegen_testkit::applied_torque(w, s.t, &s.q, &s.u).expect("a free hub's torque");
    let mut r = vec![s.t, s.omega, s.tip, s.energy, s.momentum, torque, s.theta];
    r.extend_from_slice(&s.q[1..]);
    r
}

fn compare(cli: &[Vec<f64>], ours: &[Vec<f64>], header: &[String]) {
    assert_eq!(cli.len(), ours.len(), "number of rows");
    assert!(cli.len() > 400, "{} rows", cli.len());
    let mut identical = 0usize;
    let mut worst: f64 = 0.0;
    for (i, (a, b)) in cli.iter().zip(ours).enumerate() {
        assert_eq!(a.len(), b.len(), "row {i}: columns");
        for (c, (x, y)) in a.iter().zip(b).enumerate() {
            let rel = (x - y).abs() / x.abs().max(y.abs()).max(f64::MIN_POSITIVE);
            if x == y {
                identical += 1;
            } else {
                worst = worst.max(rel);
            }
            assert!(
                x == y || rel <= 1e-12,
                "row {i} (t = {}), column {}: CLI {x:e}, closure {y:e}",
                a[0],
                header[c]
            );
        }
    }
    let total: usize = cli.iter().map(Vec::len).sum();
    println!(
        "{} rows × {} columns: {identical} of {total} values bit-identical, worst relative \
         difference of the others {worst:.3e}",
        cli.len(),
        header.len()
    );
}

#[test]
fn slew_pd_torque_law_is_the_one_restated_here() {
    assert_eq!(
        model().info().torque_law,
        Some(&TorqueLaw::Pd {
            target_angle: TARGET,
            stiffness: STIFFNESS,
            damping: DAMPING,
        })
    );
}

/// Wilson-θ at the file's step (the CLI's default for slew_pd); the closure gives its
/// analytic Jacobian, so the implicit method sees the same ∂τ on both paths.
#[test]
fn a_closure_with_its_analytic_jacobian_equals_the_cli_under_wilson_theta() {
    let m = model();
    let (header, cli) = cli_rows("wilson", &[]);
    let pd = from_fn(|_t, theta, omega, _q: &[f64], _u: &[f64]| {
        -STIFFNESS * (theta - TARGET) - DAMPING * omega
    })
    .with_jacobian(|_t, _theta, _omega, q: &[f64], u: &[f64]| TorqueJacobian {
        d_theta: -STIFFNESS,
        d_omega: -DAMPING,
        d_q: vec![0.0; q.len()],
        d_u: vec![0.0; u.len()],
    });
    let w = WithTorque::new(m, &pd).unwrap();
    assert_eq!(m.info().simulation.integrator, Method::WilsonTheta);
    let run = Simulation::new(&w)
        .sampling(Sampling::Every(DT_OUT.parse().unwrap()))
        .run()
        .unwrap();
    assert!(run.completed());
    let ours: Vec<Vec<f64>> = run.samples.iter().map(|s| row(&w, s)).collect();
    assert_eq!(header.len(), ours[0].len());
    compare(&cli, &ours, &header);
}

/// Dormand–Prince 5(4) at rtol 1e-8, atol 1e-10 over 5 s: an explicit method never asks
/// for a Jacobian, so the closure has none (the finite-difference fallback is unused) and
/// the adaptive steps depend only on τ's values.
#[test]
fn a_closure_without_jacobian_equals_the_cli_under_dopri5() {
    let m = model();
    let (header, cli) = cli_rows(
        "dopri5",
        &[
            "--integrator",
            "dopri5",
            "--rtol",
            "1e-8",
            "--atol",
            "1e-10",
            "--t-end",
            "5",
        ],
    );
    let pd = from_fn(|_t, theta, omega, _q: &[f64], _u: &[f64]| {
        -STIFFNESS * (theta - TARGET) - DAMPING * omega
    });
    let w = WithTorque::new(m, &pd).unwrap();
    let run = Simulation::new(&w)
        .method(Method::Dopri5)
        .tolerances(1e-8, 1e-10)
        .t_end(5.0)
        .sampling(Sampling::Every(DT_OUT.parse().unwrap()))
        .run()
        .unwrap();
    assert!(run.completed());
    let ours: Vec<Vec<f64>> = run.samples.iter().map(|s| row(&w, s)).collect();
    compare(&cli, &ours, &header);
}
