//! `kanegen simulate` makes its CSV rows on a second thread (`run_streaming_threaded`),
//! and on the integrating thread whenever the row thread falls behind: the rows, their
//! order and every bit of their values must be those of the one-thread `run_streaming`,
//! and a failing sink must still stop the run with its error.

use kanegen_cli::simulate::{SimOptions, run_streaming, run_streaming_threaded};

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

#[test]
fn threaded_rows_equal_the_single_thread_rows_bit_for_bit() {
    // A prescribed full-order model (the torque column needs u̇) and a free hub.
    for name in ["kane1987_beam", "seed_free_fast"] {
        let one = rows(name, false, false);
        assert_eq!(one.len(), 401, "{name}");
        for slow in [false, true] {
            let two = rows(name, true, slow);
            assert_eq!(one.len(), two.len(), "{name}");
            for (a, b) in one.iter().zip(&two) {
                let (a, b): (Vec<u64>, Vec<u64>) = (
                    a.iter().map(|x| x.to_bits()).collect(),
                    b.iter().map(|x| x.to_bits()).collect(),
                );
                assert_eq!(a, b, "{name} (slow sink: {slow})");
            }
        }
    }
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
