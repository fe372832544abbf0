//! Issue 23, the command-line half: plots that keep the shape of long runs, outputs that
//! never destroy a file (symlinks written through, special files streamed, locks), bounded
//! inputs and sweeps, failures before computing, and the command line's numbers.
//!
//! Each test failed on the code before the fix (see the commit messages); the ones that
//! would hang or exhaust memory on it (a FIFO, /dev/zero, a 1e9-point sweep) are bounded
//! by timeouts here.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::kanegen;

fn scratch(name: &str) -> PathBuf {
    common::scratch("reliability", name)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_kanegen"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("kanegen runs")
}

/// Wait for `child` at most `limit`; kill it when it runs longer (the old behaviour of
/// several defects was to compute, or read, for ever). (code, stdout, stderr, elapsed).
fn finish_within(mut child: Child, limit: Duration) -> (Option<i32>, String, String, Duration) {
    let start = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            break;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            return (
                None,
                String::from_utf8_lossy(&out.stdout).into_owned(),
                String::from_utf8_lossy(&out.stderr).into_owned(),
                start.elapsed(),
            );
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let took = start.elapsed();
    let out = child.wait_with_output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        took,
    )
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

// ---- (1) plot decimation -----------------------------------------------------------

/// The every-step run of seed_spinup_omega10 (200 001 rows) keeps its residual vibration
/// after the ramp in the plotted series: over 5–16 s the decimated series has the raw
/// series' extremes and thousands of points (the old decimator kept 3 points before
/// 16.6 s).
#[test]
fn every_step_plot_keeps_the_shape_of_the_run() {
    let m = kanegen::find("seed_spinup_omega10").unwrap();
    let opts = kanegen_cli::simulate::SimOptions::default();
    let (mut hi, mut lo, mut rows) = (f64::MIN, f64::MAX, 0u64);
    let mut sink = |row: &[f64]| {
        rows += 1;
        if (5.0..=16.0).contains(&row[0]) {
            hi = hi.max(row[2]);
            lo = lo.min(row[2]);
        }
        Ok(())
    };
    let r = kanegen_cli::simulate::run_streaming(m, &opts, &mut sink, None).unwrap();
    assert_eq!(rows, 200_001);
    let kept: Vec<(f64, f64)> = r
        .stats
        .tip
        .points()
        .into_iter()
        .filter(|p| (5.0..=16.0).contains(&p.0))
        .collect();
    assert!(kept.len() > 1000, "{} plot points over 5–16 s", kept.len());
    let khi = kept.iter().map(|p| p.1).fold(f64::MIN, f64::max);
    let klo = kept.iter().map(|p| p.1).fold(f64::MAX, f64::min);
    // Column edges fall on 5 and 16 s to within rounding: the extremes are the raw ones.
    assert!((khi - hi).abs() <= 1e-3 * hi.abs(), "max {khi} vs raw {hi}");
    assert!((klo - lo).abs() <= 1e-3 * lo.abs(), "min {klo} vs raw {lo}");
    // The whole figure: every second of the run has points.
    let all = r.stats.tip.points();
    assert!(all.len() <= 4 * kanegen_cli::simulate::PLOT_POINTS);
    for second in 0..20 {
        let n = all
            .iter()
            .filter(|p| p.0 >= second as f64 && p.0 < second as f64 + 1.0)
            .count();
        assert!(n >= 50, "second {second}: {n} points");
    }
}

// ---- (2) output files ---------------------------------------------------------------

#[test]
fn a_symlink_is_written_through_and_kept() {
    let dir = scratch("symlink");
    let target = dir.join("target.csv");
    std::fs::write(&target, "old\n").unwrap();
    let link = dir.join("link.csv");
    std::os::unix::fs::symlink("target.csv", &link).unwrap();
    let (code, _, err) = kanegen(&[
        "simulate",
        "seed_spinup_omega10",
        "--t-end",
        "0.01",
        "--out",
        s(&link),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink(),
        "the link was replaced"
    );
    let text = std::fs::read_to_string(&target).unwrap();
    assert!(text.starts_with("t,omega,tip"), "{text}");
    assert_eq!(names(&dir), ["link.csv", "target.csv"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_fifo_is_written_as_a_stream_never_replaced() {
    use std::os::unix::fs::FileTypeExt as _;
    let dir = scratch("fifo");
    let fifo = dir.join("pipe.csv");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let (tx, rx) = std::sync::mpsc::channel();
    let reader_path = fifo.clone();
    std::thread::spawn(move || {
        let _ = tx.send(std::fs::read_to_string(reader_path));
    });
    let (code, _, err) = kanegen(&[
        "simulate",
        "seed_spinup_omega10",
        "--t-end",
        "0.01",
        "--out",
        s(&fifo),
    ]);
    assert_eq!(code, 0, "{err}");
    let got = rx
        .recv_timeout(Duration::from_secs(10))
        .expect("the FIFO's reader got nothing (the FIFO was replaced)")
        .unwrap();
    assert!(
        got.starts_with("t,omega,tip") && got.lines().count() > 10,
        "{got}"
    );
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn devices_are_streamed_and_their_errors_reported() {
    // /dev/stdout: the CSV arrives on stdout, and the link is still there.
    let (code, out, err) = kanegen(&[
        "simulate",
        "seed_spinup_omega10",
        "--t-end",
        "0.01",
        "--out",
        "/dev/stdout",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("t,omega,tip"), "{out}");
    assert!(
        std::fs::symlink_metadata("/dev/stdout")
            .unwrap()
            .file_type()
            .is_symlink()
    );
    // /dev/full: the write fails, and says so (exit 1), the device untouched.
    let (code, _, err) = kanegen(&[
        "simulate",
        "seed_spinup_omega10",
        "--t-end",
        "0.01",
        "--out",
        "/dev/full",
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("/dev/full"), "{err}");
    use std::os::unix::fs::FileTypeExt as _;
    assert!(
        std::fs::metadata("/dev/full")
            .unwrap()
            .file_type()
            .is_char_device()
    );
    let (code, _, err) = kanegen(&[
        "simulate",
        "seed_spinup_omega10",
        "--t-end",
        "0.01",
        "--plot",
        "/dev/null",
    ]);
    assert_eq!(code, 0, "{err}");
}

/// Outputs that cannot be written fail at once, before the (long) run: a folder, a
/// folder that cannot be created, a read-only file, `--out` = `--plot`.
#[test]
fn unwritable_outputs_fail_before_computing() {
    let dir = scratch("unwritable");
    let folder = dir.join("folder");
    std::fs::create_dir(&folder).unwrap();
    let readonly = dir.join("readonly.csv");
    std::fs::write(&readonly, "keep\n").unwrap();
    let mut perm = std::fs::metadata(&readonly).unwrap().permissions();
    perm.set_readonly(true);
    std::fs::set_permissions(&readonly, perm).unwrap();
    let same = dir.join("same.csv");
    let long = ["simulate", "seed_free_slow", "--t-end", "1e5", "--force"];
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--out", s(&folder)], "is a folder"),
        (
            vec!["--plot", "/proc/kanegen-none/a.svg"],
            "cannot create the folder",
        ),
        (vec!["--out", s(&readonly)], "read-only"),
        (vec!["--out", s(&same), "--plot", s(&same)], "the same file"),
    ];
    for (extra, says) in cases {
        let args: Vec<&str> = long.iter().copied().chain(extra.iter().copied()).collect();
        let (code, _, err, took) = finish_within(spawn(&args), Duration::from_secs(20));
        assert_eq!(code, Some(1), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(took < Duration::from_secs(5), "{args:?} took {took:?}");
    }
    assert_eq!(std::fs::read_to_string(&readonly).unwrap(), "keep\n");
    assert_eq!(names(&dir), ["folder", "readonly.csv"]);
    // The same through a symlink: resolved paths are compared.
    std::os::unix::fs::symlink("x.csv", dir.join("alias.csv")).unwrap();
    let (code, _, err) = kanegen(&[
        "simulate",
        "seed_spinup_omega10",
        "--out",
        s(&dir.join("x.csv")),
        "--plot",
        s(&dir.join("alias.csv")),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("the same file"), "{err}");
    let mut perm = std::fs::metadata(&readonly).unwrap().permissions();
    #[allow(clippy::permissions_set_readonly_false)]
    perm.set_readonly(false);
    std::fs::set_permissions(&readonly, perm).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sweep_and_demo_fail_before_computing() {
    let dir = scratch("early");
    let svg = dir.join("s.svg");
    let (code, _, err, took) = finish_within(
        spawn(&[
            "sweep",
            "seed_spinup_omega10",
            "--vary",
            "hub.steady_rate=1:12:40",
            "--t-end",
            "200",
            "--metric",
            "bogus",
            "--plot",
            s(&svg),
        ]),
        Duration::from_secs(30),
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("--metric bogus"), "{err}");
    assert!(took < Duration::from_secs(5), "{took:?}");
    let file = dir.join("file");
    std::fs::write(&file, "x").unwrap();
    let (code, _, err, took) =
        finish_within(spawn(&["demo", "--out", s(&file)]), Duration::from_secs(60));
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("not a folder"), "{err}");
    assert!(!err.contains("running"), "a scene ran first: {err}");
    assert!(took < Duration::from_secs(5), "{took:?}");
    assert_eq!(names(&dir), ["file"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A second kanegen writing the same output is refused with a message naming the first,
/// which finishes undisturbed.
#[test]
fn a_second_writer_of_the_same_file_is_refused() {
    let dir = scratch("lock");
    let csv = dir.join("run.csv");
    let first = spawn(&[
        "simulate",
        "seed_free_slow",
        "--t-end",
        "1e6",
        "--force",
        "--out",
        s(&csv),
    ]);
    let lock = dir.join(".run.csv.lock");
    let start = Instant::now();
    while !lock.exists() {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "no lock appeared"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let (code, _, err) = kanegen(&[
        "simulate",
        "seed_spinup_omega10",
        "--t-end",
        "0.01",
        "--out",
        s(&csv),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("is writing this file") && err.contains(&first.id().to_string()),
        "{err}"
    );
    assert!(
        Command::new("kill")
            .args(["-INT", &first.id().to_string()])
            .status()
            .unwrap()
            .success()
    );
    let (code, _, err, _) = finish_within(first, Duration::from_secs(20));
    assert_eq!(code, Some(130), "{err}");
    // The first run's CSV, and neither lock nor temporary file left.
    assert_eq!(names(&dir), ["run.csv"]);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("t,omega,tip,energy,momentum,torque,theta"));
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---- (3) sweep bounds ---------------------------------------------------------------

#[test]
fn a_huge_sweep_is_refused_with_its_estimate() {
    let (code, out, err, took) = finish_within(
        spawn(&[
            "sweep",
            "seed_spinup_omega10",
            "--vary",
            "hub.steady_rate=1:2:1000000000",
        ]),
        Duration::from_secs(20),
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("1000000000 runs") && err.contains("--force") && err.contains("GB"),
        "{err}"
    );
    assert!(out.is_empty(), "{out}");
    assert!(took < Duration::from_secs(5), "{took:?}");
}

/// Peak resident memory (VmHWM) of a running process, kB.
fn peak_kb(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}

/// With --force a 1e9-point grid starts at once, runs in bounded memory, writes its
/// points as they complete and obeys SIGTERM within a second.
#[test]
fn a_forced_huge_sweep_is_lazy_bounded_and_interruptible() {
    let dir = scratch("huge");
    let csv = dir.join("s.csv");
    let child = spawn(&[
        "sweep",
        "seed_spinup_omega10",
        "--vary",
        "hub.steady_rate=1:2:1000000000",
        "--force",
        "--t-end",
        "0.01",
        "--step",
        "1e-3",
        "--threads",
        "2",
        "--out",
        s(&csv),
    ]);
    let pid = child.id();
    std::thread::sleep(Duration::from_millis(2500));
    let peak = peak_kb(pid);
    assert!(
        Command::new("kill")
            .args(["-TERM", &pid.to_string()])
            .status()
            .unwrap()
            .success()
    );
    let (code, _, err, took) = finish_within(child, Duration::from_secs(20));
    eprintln!("peak RSS {peak} kB; stopped {took:?} after SIGTERM");
    assert_eq!(code, Some(130), "{err}");
    assert!(
        took < Duration::from_secs(1),
        "took {took:?} to obey SIGTERM"
    );
    assert!(peak > 0 && peak < 200_000, "peak RSS {peak} kB");
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows = text.lines().count() - 1;
    assert!(rows > 10, "{rows} rows: {err}");
    assert!(err.contains("interrupted"), "{err}");
    assert_eq!(names(&dir), ["s.csv"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sweep_refuses_a_set_that_its_vary_overrides() {
    let (code, _, err) = kanegen(&[
        "sweep",
        "seed_spinup_omega10",
        "--set",
        "hub.steady_rate=3",
        "--vary",
        "hub.steady_rate=1:2:3",
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("--set hub.steady_rate=3") && err.contains("--vary hub.steady_rate"),
        "{err}"
    );
}

// ---- (4) bounded inputs -------------------------------------------------------------

#[test]
fn model_files_above_a_mebibyte_are_refused_unread() {
    for cmd in [
        vec!["check", "/dev/zero"],
        vec!["generate", "/dev/zero"],
        vec!["simulate", "/dev/zero"],
    ] {
        let (code, _, err, took) = finish_within(spawn(&cmd), Duration::from_secs(20));
        assert_eq!(code, Some(1), "{cmd:?}: {err}");
        assert!(err.contains("1 MiB"), "{cmd:?}: {err}");
        assert!(took < Duration::from_secs(5), "{cmd:?}: {took:?}");
    }
    let dir = scratch("big");
    let big = dir.join("big.toml");
    std::fs::write(&big, vec![b'#'; (1 << 20) + 1]).unwrap();
    let (code, _, err) = kanegen(&["check", s(&big)]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("1048577 bytes") && err.contains("1 MiB"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---- (7, CLI half) the final row ----------------------------------------------------

fn times(csv: &str) -> Vec<f64> {
    csv.lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect()
}

#[test]
fn the_row_at_t_end_is_always_written() {
    let dir = scratch("final");
    let csv = dir.join("a.csv");
    let (code, _, err) = kanegen(&[
        "simulate",
        "seed_spinup_omega10",
        "--t-end",
        "0.1",
        "--dt-out",
        "0.03",
        "--out",
        s(&csv),
    ]);
    assert_eq!(code, 0, "{err}");
    let t = times(&std::fs::read_to_string(&csv).unwrap());
    assert_eq!(t.len(), 5, "{t:?}");
    assert_eq!(*t.last().unwrap(), 0.1, "{t:?}");
    // --dt-out beyond t_end: t = 0 and t_end, and a max |tip| that is not zero.
    let (code, _, err) = kanegen(&[
        "simulate",
        "seed_spinup_omega10",
        "--t-end",
        "1",
        "--dt-out",
        "5",
        "--out",
        s(&csv),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(times(&std::fs::read_to_string(&csv).unwrap()), [0.0, 1.0]);
    let max_tip: f64 = err
        .split("max |tip| = ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .unwrap();
    assert!(max_tip > 0.0, "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---- (8) the command line -----------------------------------------------------------

#[test]
fn negative_and_out_of_range_numbers_get_the_range_message() {
    for (flag, value, says) in [
        (
            "--t-end",
            "-1",
            "--t-end -1: must be a finite number > 0 (s)",
        ),
        (
            "--step",
            "-1e-3",
            "--step -1e-3: must be a finite number > 0 (s)",
        ),
        (
            "--dt-out",
            "-0.01",
            "--dt-out -0.01: must be a finite number > 0 (s)",
        ),
        (
            "--t-end",
            "1e10",
            "--t-end 1e10: must be in 1e-12 ..= 1e9 s: kanegen's range",
        ),
    ] {
        let (code, _, err) = kanegen(&["simulate", "seed_spinup_omega10", flag, value]);
        assert_eq!(code, 1, "{flag} {value}: {err}");
        assert!(err.contains(says), "{flag} {value}: {err}");
        assert!(!err.contains("D = E h"), "{flag} {value}: {err}");
    }
    // The model files' tolerance range for the flags.
    for rtol in ["2", "1e-20"] {
        let (code, _, err) = kanegen(&[
            "simulate",
            "seed_spinup_omega10",
            "--integrator",
            "radau5",
            "--rtol",
            rtol,
        ]);
        assert_eq!(code, 1, "{err}");
        assert!(err.contains("must be in 1e-12 ..= 1:"), "{err}");
        assert!(!err.contains("D = E h"), "{err}");
    }
    let (code, _, err) = kanegen(&[
        "sweep",
        "seed_spinup_omega10",
        "--vary",
        "hub.steady_rate=1:2:2",
        "--t-end",
        "-1",
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("--t-end -1: must be"), "{err}");
}

#[test]
fn the_derived_range_sentence_only_where_it_applies() {
    let dir = scratch("range");
    let text = std::fs::read_to_string(common::root().join("models/seed_spinup_omega10.toml"))
        .unwrap()
        .replace("thickness = 0.0025", "thickness = 1e-9");
    let file = dir.join("thin.toml");
    std::fs::write(&file, text).unwrap();
    let (code, _, err) = kanegen(&["check", s(&file)]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("..= ") && err.contains("D = E h^3"), "{err}");
    assert!(!err.contains("e0..="), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn flags_a_method_ignores_are_refused() {
    for (method, flag, value) in [
        ("radau5", "--theta", "1.4"),
        ("dopri5", "--rho-inf", "0.5"),
        ("wilson-theta", "--hht-alpha", "0.1"),
    ] {
        let (code, _, err) = kanegen(&[
            "simulate",
            "seed_spinup_omega10",
            "--integrator",
            method,
            flag,
            value,
        ]);
        assert_eq!(code, 1, "{method} {flag}: {err}");
        assert!(err.contains(flag) && err.contains(method), "{err}");
    }
}

#[test]
fn set_values_overflowing_or_repeated_are_refused() {
    let (code, _, err) = kanegen(&[
        "simulate",
        "seed_spinup_omega10",
        "--set",
        "hub.steady_rate=1e400",
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("overflows"), "{err}");
    assert!(!err.contains("string"), "{err}");
    let (code, _, err) = kanegen(&[
        "simulate",
        "seed_spinup_omega10",
        "--set",
        "hub.steady_rate=3",
        "--set",
        "hub.steady_rate=4",
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("given twice"), "{err}");
}

#[test]
fn near_miss_model_names_get_a_suggestion() {
    let (code, _, err) = kanegen(&["simulate", "seed_fre_slow"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("did you mean `seed_free_slow`?"), "{err}");
}

#[test]
fn rhs_with_non_finite_output_fails() {
    let (code, out, err) = kanegen(&[
        "rhs",
        "seed_spinup_omega10",
        "--q",
        "1e308,0,0,0,0,0,0,0,0",
        "--u",
        "0,0,0,0,0,0,0,0,0",
    ]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(!out.contains("null"), "{out}");
    assert!(err.contains("not finite"), "{err}");
    // A negative time parses (and is a valid time).
    let (code, _, err) = kanegen(&[
        "rhs",
        "seed_spinup_omega10",
        "--t",
        "-1e-3",
        "--q",
        "-1e-3,0,0,0,0,0,0,0,0",
        "--u",
        "0,0,0,0,0,0,0,0,0",
    ]);
    assert_eq!(code, 0, "{err}");
}

// ---- figures --------------------------------------------------------------------------

/// One unit notation ([unit]), the tip axis named one way, no legend for a single curve,
/// the torque panel of a driven free hub drawn from its own column.
#[test]
fn simulate_figures_are_labelled_one_way() {
    let dir = scratch("figures");
    let svg = dir.join("slew.svg");
    let (code, _, err) = kanegen(&["simulate", "slew_bang_bang", "--plot", s(&svg)]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("tip deflection [m]"), "tip axis");
    assert!(!text.contains("u3(a, b/2)"), "tip axis named two ways");
    assert!(
        text.contains("hub torque") && text.contains("τ [N m]"),
        "torque panel"
    );
    assert!(
        !text.contains(">tip<") && !text.contains(">omega<"),
        "a one-curve legend"
    );
    let campbell = dir.join("campbell.svg");
    let (code, _, err) = kanegen(&[
        "campbell",
        "seed_spinup_omega10",
        "--omega",
        "0:20:5",
        "--plot",
        s(&campbell),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&campbell).unwrap();
    assert!(
        text.contains("[rad/s]") && text.contains("frequency [Hz]"),
        "units"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Sweep plots: units on both axes, markers, diverged points marked; a metric empty at
/// every point is refused with the reason.
#[test]
fn sweep_plots_have_units_markers_and_diverged_marks() {
    let dir = scratch("sweep-plot");
    let svg = dir.join("s.svg");
    let (code, _, err) = kanegen(&[
        "sweep",
        "seed_spinup_omega15_zero",
        "--vary",
        "hub.steady_rate=6:16:3",
        "--t-end",
        "8",
        "--step",
        "1e-3",
        "--plot",
        s(&svg),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("hub.steady_rate [rad/s]"), "x unit");
    assert!(text.contains("residual_tip [m]"), "y unit");
    assert!(text.contains("<circle"), "markers");
    assert!(text.contains("diverged"), "diverged points marked");
    let (code, _, err) = kanegen(&[
        "sweep",
        "seed_spinup_omega10",
        "--vary",
        "hub.steady_rate=1:2:2",
        "--t-end",
        "0.1",
        "--metric",
        "t_diverged",
        "--plot",
        s(&svg),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("no run diverged"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
