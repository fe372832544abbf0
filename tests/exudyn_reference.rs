//! The Kane 1987 spin-up against a geometrically exact finite-element reference that no one
//! here wrote: Exudyn's ANCF cable elements (exact axial strain and curvature), converged in
//! elements and step (`benches/exudyn/kane1987_exudyn.py --write`, series committed in
//! benches/exudyn/). The full order carries the geometry to second order in the slopes
//! (docs/physics.md §5), so it stands a known distance off: 1.2 % of the peak at the fast
//! ramp, falling as the square of the amplitude at a ten times slower one. These tests pin
//! that distance, and the nonlinear order (docs/physics.md §10c) within 2e-3 of the peak of
//! the same reference.

use kanegen_cli::simulate::{SimOptions, run_scene};

/// (t, tip) of a reference CSV (comment lines start with `#`).
fn reference(name: &str) -> (Vec<f64>, Vec<f64>) {
    let path = format!("{}/benches/exudyn/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    assert_eq!(lines.next(), Some("t,tip"), "{path}: header");
    lines
        .map(|l| {
            let (t, v) = l.split_once(',').expect("two columns");
            (t.parse::<f64>().unwrap(), v.parse::<f64>().unwrap())
        })
        .unzip()
}

/// The tip series of `model` (a compiled model's name; with `edit`, a copy of its model
/// file with those lines replaced) with the ramp time `ramp`, on the output grid `dt_out`.
fn tip_series(model: &str, edit: &[(&str, &str)], ramp: f64, t_end: f64, dt_out: f64) -> Vec<f64> {
    if edit.is_empty() {
        return run_tip(model, ramp, t_end, dt_out);
    }
    // A copy of the compiled model's file with some lines replaced, as a user would edit it
    // (mode counts cannot be `--set`): derived now and interpreted.
    let m = kanegen::find(model).expect("compiled");
    let (_, text) = m.info().source.expect("a model file");
    tip_series_of_text(text, edit, ramp, t_end, dt_out)
}

/// [`tip_series`] of a model file's `text` with the lines `edit` replaced (derived and
/// interpreted).
fn tip_series_of_text(
    text: &str,
    edit: &[(&str, &str)],
    ramp: f64,
    t_end: f64,
    dt_out: f64,
) -> Vec<f64> {
    let mut text = text.to_owned();
    for (from, to) in edit {
        assert!(text.contains(from), "no line {from}");
        text = text.replace(from, to);
    }
    let dir = std::env::temp_dir().join(format!("kanegen-exudyn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let n = COPIES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let path = dir.join(format!("edited_{n}.toml"));
    std::fs::write(&path, text).unwrap();
    let tip = run_tip(&path.to_string_lossy(), ramp, t_end, dt_out);
    let _ = std::fs::remove_file(&path);
    tip
}

/// Distinct names for the edited copies of concurrently running tests.
static COPIES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// The tip column of `simulate ARG --set hub.ramp_time=RAMP --t-end T_END --dt-out DT_OUT`.
fn run_tip(arg: &str, ramp: f64, t_end: f64, dt_out: f64) -> Vec<f64> {
    let registry = kanegen_cli::registry::Registry::new(kanegen::all());
    let loaded = kanegen_cli::scene::Loaded::open(&registry, arg).unwrap();
    let sets = [format!("hub.ramp_time={ramp}").parse().unwrap()];
    let scene = loaded.with_sets(&sets).unwrap();
    let run = run_scene(
        scene.model(),
        &SimOptions {
            t_end: Some(t_end),
            dt_out: Some(dt_out),
            ..SimOptions::default()
        },
    )
    .unwrap();
    run.table.column("tip").unwrap().to_vec()
}

/// The largest gap between a series and the reference, relative to the reference's peak,
/// with the time of the largest gap and both peaks.
fn gap_of(name: &str, tip: &[f64], dt_out: f64) -> (f64, f64, f64, f64) {
    let (t_ref, tip_ref) = reference(name);
    assert_eq!(tip.len(), t_ref.len(), "{name}: the same output grid");
    let peak = tip_ref.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let (mut worst, mut at) = (0.0f64, 0.0);
    for k in 0..tip.len() {
        assert!(
            (k as f64 * dt_out - t_ref[k]).abs() < 1e-9,
            "{name}: grid at row {k}"
        );
        let g = (tip[k] - tip_ref[k]).abs();
        if g > worst {
            (worst, at) = (g, t_ref[k]);
        }
    }
    let own = tip.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    (worst / peak, at, peak, own)
}

/// [`gap_of`] the full order's `kane1987_beam` with ramp time `ramp`.
fn gap(name: &str, ramp: f64, t_end: f64, dt_out: f64) -> (f64, f64, f64, f64) {
    let tip = tip_series("kane1987_beam", &[], ramp, t_end, dt_out);
    gap_of(name, &tip, dt_out)
}

/// Eight transverse and six axial modes (the budget) instead of the files' 5 and 3.
const MORE_MODES: [(&str, &str); 2] = [
    ("transverse = [5, 1]", "transverse = [8, 1]"),
    ("stretch_x = [3, 1]", "stretch_x = [6, 1]"),
];

#[test]
fn full_order_is_one_percent_off_the_geometrically_exact_solution() {
    let (g, at, peak, own) = gap("kane1987_reference.csv", 15.0, 30.0, 0.01);
    println!(
        "fast ramp: gap {g:.3e} of the peak {peak:.6} m at t = {at} s (kanegen peak {own:.6} m)"
    );
    // The reference peak: the same beam bends the same amount to 1.2 % (and the model
    // file's own accuracy is 4e-9 of it, docs/performance.md).
    assert!((own - peak).abs() <= 0.02 * peak, "{own} vs {peak}");
    // Second-order geometry: 1.19e-2 measured (2026-12-24), largest during the ramp.
    assert!((0.010..=0.014).contains(&g), "gap {g:e}");
    assert!((5.0..=9.0).contains(&at), "largest gap at t = {at} s");
}

#[test]
fn the_gap_falls_as_the_square_of_the_amplitude() {
    let (fast, _, peak_fast, _) = gap("kane1987_reference.csv", 15.0, 30.0, 0.01);
    let (slow, _, peak_slow, _) = gap("kane1987_ramp10_reference.csv", 150.0, 300.0, 0.05);
    let amplitude = peak_slow / peak_fast;
    println!(
        "slow ramp: gap {slow:.3e} of its peak {peak_slow:.6} m; amplitude ratio {amplitude:.4}, \
         gap ratio {:.4}, amplitude² {:.4}",
        slow / fast,
        amplitude * amplitude
    );
    // The geometric error of the second order grows as the square of the slopes: the gap
    // relative to the peak scales as the amplitude squared, within a factor 2 either way.
    let ratio = (slow / fast) / (amplitude * amplitude);
    assert!(
        (0.5..=2.0).contains(&ratio),
        "gap ratio / amplitude² = {ratio}"
    );
}

#[test]
fn nonlinear_order_is_within_2e_3_of_the_geometrically_exact_solution() {
    let (full, ..) = gap("kane1987_reference.csv", 15.0, 30.0, 0.01);
    let tip = tip_series("kane1987_beam_nonlinear", &[], 15.0, 30.0, 0.01);
    let (g, at, peak, own) = gap_of("kane1987_reference.csv", &tip, 0.01);
    println!(
        "nonlinear, 5 + 3 modes: gap {g:.3e} of the peak {peak:.6} m at t = {at} s (own peak {own:.6})"
    );
    let tip = tip_series("kane1987_beam_nonlinear", &MORE_MODES, 15.0, 30.0, 0.01);
    let (g8, at8, ..) = gap_of("kane1987_reference.csv", &tip, 0.01);
    println!(
        "nonlinear, 8 + 6 modes: gap {g8:.3e} of the peak at t = {at8} s (full order {full:.3e})"
    );
    // The bound, at the model file's modes and at the budget of modes
    // (measured 2026-12-24: 2.9e-4 and 8.0e-5; the full order 1.19e-2).
    assert!(g <= 2e-3, "gap {g:e}");
    assert!(g8 <= 2e-3, "gap {g8:e}");
    // More modes bring it closer: what is left at 5 modes is mode truncation.
    assert!(g8 < 0.5 * g, "{g8:e} vs {g:e}");
    assert!(g8 < 0.02 * full, "{g8:e} vs the full order's {full:e}");
}

#[test]
fn nonlinear_and_full_orders_differ_as_the_square_of_the_amplitude() {
    // The new terms are of degree 3 in the equations: relative to the peak, the two orders
    // differ as the amplitude squared (here the amplitude falls 10x with a 10x slower ramp).
    let diff = |ramp: f64, t_end: f64, dt: f64| {
        let full = tip_series("kane1987_beam", &[], ramp, t_end, dt);
        let nl = tip_series("kane1987_beam_nonlinear", &[], ramp, t_end, dt);
        let peak = nl.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let d = full
            .iter()
            .zip(&nl)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        (d / peak, peak)
    };
    let (fast, peak_fast) = diff(15.0, 30.0, 0.01);
    let (slow, peak_slow) = diff(150.0, 300.0, 0.05);
    let a2 = (peak_slow / peak_fast).powi(2);
    println!(
        "nonlinear - full: fast {fast:.3e}, slow {slow:.3e} of the peak; ratio {:.4}, amplitude² {a2:.4}",
        slow / fast
    );
    // Measured 1.185e-2 and 1.024e-4: ratio / amplitude² = 0.90.
    assert!(
        (0.7..=1.3).contains(&(slow / fast / a2)),
        "ratio {}",
        slow / fast / a2
    );
}

#[test]
fn without_the_stretch_floor_the_nonlinear_gap_falls_as_the_fourth_power() {
    // The beam with EA x100 at equal EI and rho A (benches/exudyn/kane1987_beam_stiff_axial.toml):
    // its axial strain, 1e-6, no longer floors the comparison (the nonlinear order drops its
    // products with the slope, docs/physics.md §10c), so what is left is the geometric
    // truncation. Three ramps, three amplitudes, each against its own converged Exudyn
    // series (64 elements, Richardson in the step; 32 against 64 elements: 1.3e-5, 3.0e-5,
    // 6.0e-5 of the peaks).
    let path = format!(
        "{}/benches/exudyn/kane1987_beam_stiff_axial.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap();
    let mut rows = Vec::new();
    for ramp in [15.0, 10.0, 7.5] {
        let name = format!("kane1987_beam_stiff_axial_T{ramp}_reference.csv");
        let nl = tip_series_of_text(&text, &[], ramp, 2.0 * ramp, 0.01);
        let full = tip_series_of_text(
            &text,
            &[("order = \"nonlinear\"", "order = \"full\"")],
            ramp,
            2.0 * ramp,
            0.01,
        );
        let (g_nl, _, peak, _) = gap_of(&name, &nl, 0.01);
        let (g_full, ..) = gap_of(&name, &full, 0.01);
        println!("T = {ramp} s: peak {peak:.4} m, gap full {g_full:.3e}, nonlinear {g_nl:.3e}");
        rows.push((peak, g_full, g_nl));
    }
    for w in rows.windows(2) {
        let (a, b) = (w[0], w[1]);
        let ratio = (b.0 / a.0).ln();
        let (p_full, p_nl) = ((b.1 / a.1).ln() / ratio, (b.2 / a.2).ln() / ratio);
        println!(
            "amplitude x{:.3}: gap exponents full {p_full:.2}, nonlinear {p_nl:.2}",
            b.0 / a.0
        );
        // Measured 2026-12-24: full 2.27 and 2.07, nonlinear 4.38 and 4.31 (the largest peak is
        // a fifth of the length: higher powers start to show).
        assert!(
            (1.6..=2.8).contains(&p_full),
            "full order exponent {p_full}"
        );
        assert!(
            (3.5..=5.0).contains(&p_nl),
            "nonlinear order exponent {p_nl}"
        );
    }
    // And the nonlinear order stays within 2e-3 of the peak even at a fifth of the length.
    assert!(rows.iter().all(|r| r.2 <= 2e-3), "{rows:?}");
}
