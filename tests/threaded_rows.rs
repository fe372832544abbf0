//! `kanegen simulate` makes its CSV rows on a second thread (`run_streaming_threaded`),
//! and on the integrating thread whenever the row thread falls behind: the rows, their
//! order and every bit of their values must be those of the one-thread `run_streaming`,
//! and a failing sink must still stop the run with its error.

use kanegen_cli::simulate::{
    SimOptions, run_scene, run_scene_threaded_until, run_streaming, run_streaming_threaded,
};

fn rows(name: &str, threaded: bool, slow_sink: bool) -> Vec<Vec<f64>> {
    let m = kanegen::find(name).unwrap_or_else(|| panic!("model {name} compiled"));
    let opts = SimOptions {
        dt_out: Some(0.01),
        t_end: Some(4.0),
        ..SimOptions::default()
    };
    let mut out = Vec::new();
    let mut sink = |row: &[f64]| {
        if slow_sink {
            // A sink slower than the integration: batches pile up and the integrating
            // thread makes some of the rows itself.
            std::thread::sleep(std::time::Duration::from_micros(40));
        }
        out.push(row.to_vec());
        Ok(())
    };
    let r = if threaded {
        run_streaming_threaded(m, &opts, &mut sink, None)
    } else {
        run_streaming(m, &opts, &mut sink, None)
    }
    .unwrap_or_else(|e| panic!("{name}: {e}"));
    assert!(r.report.outcome == kanegen_runtime::integrate::Outcome::Completed);
    assert_eq!(r.stats.rows as usize, out.len());
    out
}

/// The rows' bits, to compare them exactly.
fn bits(rows: &[Vec<f64>]) -> Vec<Vec<u64>> {
    rows.iter()
        .map(|row| row.iter().map(|x| x.to_bits()).collect())
        .collect()
}

#[test]
fn threaded_rows_equal_the_single_thread_rows_bit_for_bit() {
    // A prescribed full-order model (the torque column needs u̇) and a free hub.
    for name in ["kane1987_beam", "seed_free_fast"] {
        let one = rows(name, false, false);
        assert_eq!(one.len(), 401, "{name}");
        for slow in [false, true] {
            let two = rows(name, true, slow);
            assert_eq!(one.len(), two.len(), "{name}");
            for (a, b) in bits(&one).iter().zip(&bits(&two)) {
                assert_eq!(a, b, "{name} (slow sink: {slow})");
            }
        }
    }
}

/// The Python module's `Model.simulate` keeps every row through
/// `run_scene_threaded_until`: its table and summary are those of `run_scene`.
#[test]
fn kept_rows_of_the_threaded_scene_equal_run_scene_bit_for_bit() {
    let m = kanegen::find("kane1987_beam").unwrap();
    let opts = SimOptions {
        dt_out: Some(0.01),
        t_end: Some(4.0),
        ..SimOptions::default()
    };
    let one = run_scene(m, &opts).unwrap();
    let two = run_scene_threaded_until(m, &opts, None).unwrap();
    assert_eq!(one.table.rows.len(), 401);
    assert_eq!(bits(&one.table.rows), bits(&two.table.rows));
    assert_eq!(one.table.header, two.table.header);
    assert_eq!(one.stats.max_tip.to_bits(), two.stats.max_tip.to_bits());
    assert_eq!(
        format!("{:?}", one.report.stats),
        format!("{:?}", two.report.stats)
    );
}

#[test]
fn a_failing_sink_stops_the_threaded_run_with_its_error() {
    let m = kanegen::find("kane1987_beam").unwrap();
    let opts = SimOptions {
        dt_out: Some(0.01),
        ..SimOptions::default()
    };
    let mut seen = 0;
    let mut sink = |_: &[f64]| {
        seen += 1;
        if seen == 150 {
            Err("disk full".to_string())
        } else {
            Ok(())
        }
    };
    let err = run_streaming_threaded(m, &opts, &mut sink, None)
        .err()
        .expect("the sink's error");
    assert_eq!(err, "disk full");
    // Rows after the failure are not handed to the sink.
    assert_eq!(seen, 150);
}

/// With two threads the balance's evaluations run on the row thread when the rule allows it
/// (`Balance::can_defer`: Gauss–Lobatto rules on one model): the balance summary must be
/// the one-thread run's bit for bit — for a deferred run (radau9, radau5 and dop853 on
/// prescribed and free models without a torque law) and for runs that stay on the
/// integrating thread (Wilson-θ's rule; a torque law's pieces).
#[test]
fn threaded_balances_equal_the_single_thread_balances_bit_for_bit() {
    for (name, integrator) in [
        ("kane1987_beam", "radau9"),
        ("kane1987_beam", "radau5"),
        ("seed_free_fast", "dop853"),
        ("seed_free_fast", "wilson-theta"),
        ("slew_bang_bang", "radau5"),
    ] {
        let m = kanegen::find(name).unwrap();
        let opts = SimOptions {
            dt_out: Some(0.01),
            t_end: Some(4.0),
            integrator: Some(integrator.into()),
            ..SimOptions::default()
        };
        let mut sink = |_: &[f64]| Ok(());
        let one = run_streaming(m, &opts, &mut sink, None).unwrap().balance;
        for slow in [false, true] {
            let mut sink = |_: &[f64]| {
                if slow {
                    std::thread::sleep(std::time::Duration::from_micros(40));
                }
                Ok(())
            };
            let two = run_streaming_threaded(m, &opts, &mut sink, None)
                .unwrap()
                .balance;
            assert!(one.steps > 10, "{name} {integrator}: steps");
            let bits = |b: &kanegen_runtime::balance::BalanceSummary| {
                [
                    b.energy_end,
                    b.energy_max,
                    b.energy_scale,
                    b.momentum_end,
                    b.momentum_max,
                    b.momentum_scale,
                    b.work,
                    b.dissipated,
                    b.impulse,
                    b.t,
                ]
                .map(f64::to_bits)
            };
            assert_eq!(
                bits(&one),
                bits(&two),
                "{name} {integrator} (slow sink {slow})"
            );
            assert_eq!(one.steps, two.steps);
        }
    }
}
