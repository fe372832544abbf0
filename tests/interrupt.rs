//! `kanegen simulate` stopped by SIGINT or SIGTERM: it stops promptly, exits 130, leaves a
//! complete CSV of what it computed (renamed into place, no temporary file), and says
//! "interrupted" in its summary. Also the output size guard.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::kanegen;

/// Start a long free-hub run (every step written), wait until it is streaming rows, send
/// `signal`, and check everything the interruption promises.
fn interrupted_by(signal: &str) {
    let dir = common::scratch("interrupt", signal.trim_start_matches('-'));
    let csv = dir.join("long.csv");
    // t_end 1e6 s at h = 1e-3 s: about 1e9 steps, hours of work; only a signal ends it.
    let child = Command::new(env!("CARGO_BIN_EXE_kanegen"))
        .args([
            "simulate",
            "seed_free_slow",
            "--t-end",
            "1e6",
            "--force",
            "--out",
        ])
        .arg(&csv)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("kanegen runs");
    // The temporary file appears once the handler is installed and rows are flowing.
    let tmp_exists = |d: &Path| {
        std::fs::read_dir(d)
            .map(|rd| {
                rd.flatten()
                    .any(|e| e.file_name().to_string_lossy().contains(".tmp"))
            })
            .unwrap_or(false)
    };
    let start = Instant::now();
    while !tmp_exists(&dir) {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "no temporary CSV appeared"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    let status = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(status.success());
    let sent = Instant::now();
    let out = child.wait_with_output().expect("kanegen ends");
    let took = sent.elapsed();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        took < Duration::from_secs(5),
        "took {took:?} to stop after {signal}"
    );
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted at t = "), "{stderr}");
    // The CSV is in place, complete and parseable; no temporary file is left.
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec!["long.csv".to_owned()], "{names:?}");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.ends_with('\n'), "the last row is incomplete");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&header[..3], &["t", "omega", "tip"]);
    let mut rows = 0;
    let mut last_t = -1.0;
    for l in lines {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        assert_eq!(v.len(), header.len(), "row {rows}: {l}");
        assert!(v[0] > last_t, "time must increase: {l}");
        last_t = v[0];
        rows += 1;
    }
    assert!(rows > 10, "only {rows} rows");
    // The summary's time is the last row's time.
    let said: f64 = stderr
        .split("interrupted at t = ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .unwrap();
    assert!(
        (said - last_t).abs() <= 1e-6 * last_t.max(1.0),
        "{said} vs {last_t}"
    );
    assert!(last_t < 1e6);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sigint_stops_simulate_with_its_rows_written() {
    interrupted_by("-INT");
}

#[test]
fn sigterm_stops_simulate_with_its_rows_written() {
    interrupted_by("-TERM");
}

#[test]
fn output_above_a_gigabyte_is_refused_before_the_run() {
    let dir = common::scratch("interrupt", "guard");
    let csv = dir.join("huge.csv");
    let csv_s = csv.to_str().unwrap();
    let (code, _, err) = kanegen(&[
        "simulate",
        "seed_free_slow",
        "--t-end",
        "1e6",
        "--out",
        csv_s,
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("GB") && err.contains("--dt-out") && err.contains("--force"),
        "{err}"
    );
    assert!(
        std::fs::read_dir(&dir).unwrap().next().is_none(),
        "nothing written"
    );
    // With --dt-out the same run is small and allowed to start (short t_end to finish).
    let (code, _, err) = kanegen(&[
        "simulate",
        "seed_free_slow",
        "--t-end",
        "2",
        "--dt-out",
        "0.5",
        "--out",
        csv_s,
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        std::fs::read_to_string(&csv).unwrap().lines().count(),
        1 + 5
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failed_run_leaves_no_temporary_file() {
    let dir = common::scratch("interrupt", "error");
    let csv = dir.join("bad.csv");
    // --dt-out 0 is rejected after the output file would be created.
    let (code, _, err) = kanegen(&[
        "simulate",
        "seed_free_slow",
        "--t-end",
        "1",
        "--dt-out",
        "0",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        std::fs::read_dir(&dir).unwrap().next().is_none(),
        "a file was left"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `kanegen sweep` stopped by SIGINT: exit 130, and the CSV holds the points that were
/// complete (each row whole), none of those not run; no temporary file is left.
#[test]
fn sweep_interrupted_keeps_the_complete_points() {
    let dir = common::scratch("interrupt", "sweep");
    let csv = dir.join("sweep.csv");
    // 40 points of 200 s each on one thread: far longer than the wait below.
    let child = Command::new(env!("CARGO_BIN_EXE_kanegen"))
        .args([
            "sweep",
            "seed_spinup_omega10",
            "--vary",
            "hub.steady_rate=1:12:40",
            "--t-end",
            "200",
            "--threads",
            "1",
            "--out",
        ])
        .arg(&csv)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("kanegen runs");
    std::thread::sleep(Duration::from_millis(1500));
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(status.success());
    let sent = Instant::now();
    let out = child.wait_with_output().expect("kanegen ends");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        sent.elapsed() < Duration::from_secs(10),
        "took {:?} to stop",
        sent.elapsed()
    );
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec!["sweep.csv".to_owned()], "{names:?}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "hub.steady_rate");
    let rows: Vec<&str> = lines.collect();
    assert!(
        rows.len() < 40,
        "the sweep was not interrupted: {} rows",
        rows.len()
    );
    for r in &rows {
        let cells: Vec<&str> = r.split(',').collect();
        assert_eq!(cells.len(), header.len(), "{r}");
        let rate: f64 = cells[0].parse().unwrap();
        assert!((1.0..=12.0).contains(&rate), "{r}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
