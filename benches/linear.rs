//! Linear plants of the seed scenes (runtime `linear`, `kanegen linearize` / `bode`):
//!
//! - `linear/linearize/<model>`: [`OperatingPoint::steady_spin`] (Newton on the generated
//!   equations) and [`linear::linearize`] with the default inputs and outputs, at the
//!   model's own spin: what a call of the library costs (issue 22's budget: ≤ 100 µs);
//! - `linear/poles/<model>`: the eigenvalues of A (balanced real Schur form);
//! - `linear/bode/<model>`: the frequency response of torque → θ (free hub) or
//!   hub_acceleration → tip (prescribed) at 1 000 log-spaced frequencies, 0.01–100 Hz
//!   (budget: ≤ 50 ms).
//!
//! `cargo bench --bench linear` (quick: `-- --warm-up-time 1 --measurement-time 3`).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use kanegen_runtime::linear::{self, OperatingPoint, Selection};
use kanegen_runtime::model::Motion;

const MODELS: [&str; 6] = [
    "seed_spinup_omega10",
    "seed_spinup_omega15_zero",
    "seed_free_slow",
    "seed_free_fast_zero",
    "seed_free_full",
    "kane1987_beam",
];

fn spin(m: &dyn kanegen::Model) -> f64 {
    match m.info().motion {
        Motion::SpinUp { steady_rate, .. } => steady_rate,
        Motion::Free => m.info().initial_u[0],
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("linear");
    let f_hz: Vec<f64> = (0..1000)
        .map(|k| 10f64.powf(-2.0 + 4.0 * k as f64 / 999.0))
        .collect();
    for name in MODELS {
        let m = kanegen::find(name).expect("a seed model");
        let w = spin(m);
        g.bench_function(format!("linearize/{name}"), |b| {
            b.iter(|| {
                let p = OperatingPoint::steady_spin(m, black_box(w)).unwrap();
                linear::linearize(m, &p, &Selection::default()).unwrap()
            });
        });
        let p = OperatingPoint::steady_spin(m, w).unwrap();
        let ss = linear::linearize(m, &p, &Selection::default()).unwrap();
        g.bench_function(format!("poles/{name}"), |b| {
            b.iter(|| black_box(&ss).poles().unwrap());
        });
        let (input, output) = match m.info().motion {
            Motion::Free => ("torque", "theta"),
            Motion::SpinUp { .. } => ("hub_acceleration", "tip"),
        };
        g.bench_function(format!("bode/{name}"), |b| {
            b.iter(|| {
                black_box(&ss)
                    .frequency_response(input, output, black_box(&f_hz))
                    .unwrap()
            });
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
