//! Times one RHS (forcing + solve, constant mass factored once) of the generated model in
//! `model.rs`; prints the median nanoseconds per evaluation. Built by benches/scaling.sh.
#![allow(
    clippy::approx_constant,
    clippy::excessive_precision,
    clippy::unreadable_literal
)]
#![allow(missing_docs, dead_code)]

mod model {
    include!("model.rs");
}

use std::hint::black_box;
use std::time::Instant;

use kanegen_runtime::Model;
use kanegen_runtime::linalg::MassSolver;

fn main() {
    let m = model::Model;
    let info = m.info();
    let n = info.dof();
    let mut solver = MassSolver::new(info);
    let q: Vec<f64> = (0..n).map(|i| 1e-3 * ((i * 7 % 11) as f64 - 5.0)).collect();
    let u: Vec<f64> = (0..n).map(|i| 1e-2 * ((i * 5 % 13) as f64 - 6.0)).collect();
    let mut f = vec![0.0; n];
    let t = 2.5;
    // The RHS as integrators see it: `acceleration` (M⁻¹ folded in, table-driven above
    // the generator's threshold), checked against forcing + solve before timing.
    let mut check = vec![0.0; n];
    let hub = info.hub_at(t);
    m.forcing(hub, &q, &u, &mut check);
    solver
        .solve(&m, t, &q, &mut check)
        .expect("mass matrix factors");
    kanegen_runtime::acceleration(&m, hub, &q, &u, &mut f);
    let scale = check.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    for (a, b) in f.iter().zip(&check) {
        assert!(
            (a - b).abs() <= 1e-10 * scale,
            "acceleration {a} vs solve {b}"
        );
    }
    let mut eval = |f: &mut [f64]| {
        kanegen_runtime::acceleration(
            &m,
            info.hub_at(black_box(t)),
            black_box(&q),
            black_box(&u),
            f,
        );
    };
    let per_batch = (2_000_000 / (n * n)).max(10);
    for _ in 0..per_batch {
        eval(&mut f);
    }
    let mut samples = Vec::new();
    for _ in 0..31 {
        let s = Instant::now();
        for _ in 0..per_batch {
            eval(&mut f);
        }
        samples.push(s.elapsed().as_nanos() as f64 / per_batch as f64);
    }
    samples.sort_by(f64::total_cmp);
    black_box(&f);
    println!("{:.2}", samples[samples.len() / 2]);
}
