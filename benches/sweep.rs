//! Sweep throughput: a 16-point `kanegen sweep` (hub.steady_rate from 6 to 21 rad/s on
//! seed_spinup_omega15_zero, Wilson-θ, h = 1e-3 s, 1 s each) on 1 and 2 threads of a
//! local rayon pool: `sweep/threads/1`, `sweep/threads/2`.
//!
//! `cargo bench --bench sweep`.

use criterion::{Criterion, criterion_group, criterion_main};
use kanegen_cli::Registry;
use kanegen_cli::sweep::{SweepArgs, run};

fn args(threads: usize) -> SweepArgs {
    SweepArgs {
        model: vec!["seed_spinup_omega15_zero".into()],
        vary: vec!["hub.steady_rate=6:21:16".into()],
        set: Vec::new(),
        threads: Some(threads),
        integrator: Some("wilson-theta".into()),
        step: Some(1e-3),
        rtol: None,
        atol: None,
        t_end: Some(1.0),
        out: None,
        plot: None,
        metric: "residual_tip".into(),
        log_y: false,
        force: false,
    }
}

fn sweep(c: &mut Criterion) {
    let reg = Registry::new(kanegen::all());
    let mut g = c.benchmark_group("sweep/threads");
    g.sample_size(10);
    for threads in [1, 2] {
        let a = args(threads);
        g.bench_function(threads.to_string(), |b| {
            b.iter(|| {
                let rows = run(&reg, &a, false).unwrap_or_default();
                assert_eq!(rows.len(), 16);
                rows
            });
        });
    }
    g.finish();
}

criterion_group!(benches, sweep);
criterion_main!(benches);
