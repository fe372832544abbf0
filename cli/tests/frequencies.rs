//! Frequencies under spin, with models derived in-process by the generator: the exact
//! zero-order softening, Ritz monotonicity, the Southwell coefficient of the rotating
//! cantilever, the gyroscopic eigensolver on problems with closed-form spectra, Campbell
//! diagrams and their files.

use std::f64::consts::PI;

use kanegen_cli::output::write_atomic;
use kanegen_cli::validation::{
    self, Counts, Derived, LEISSA_SQUARE, Plate, StudyOptions, TABLE1_PLATE, WRIGHT_FLAPWISE,
};
use kanegen_codegen::internal::kane::{self, DeriveOptions};
use kanegen_runtime::Order;
use kanegen_runtime::analysis::Truncation;
use kanegen_runtime::analysis::beam::{self, Plane};
use kanegen_runtime::analysis::campbell::{Campbell, SpinRange};
use kanegen_runtime::analysis::frequencies::{self, Mode, QuadraticSystem, Stability};
use nalgebra::DMatrix;

fn transverse_hz(modes: &[Mode]) -> Vec<f64> {
    modes
        .iter()
        .filter(|m| m.is_transverse())
        .map(|m| m.frequency_hz)
        .collect()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// A scratch folder for files written by a test.
fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("kanegen-freq-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn zero_order_without_stretch_softens_every_mode_exactly() {
    // Without stretch families and without foreshortening the transverse equations are
    // M q̈ + (K − Ω² M) q = 0: every mode at √(ω0² − Ω²).
    let d = Derived::new(&TABLE1_PLATE, Counts::transverse_only([3, 2])).unwrap();
    let f0 = transverse_hz(&d.modes(Truncation::Zero, 0.0).unwrap());
    assert_eq!(f0.len(), 6);
    let w1 = 2.0 * PI * f0[0];
    for omega in [1.0, 4.0, 9.0, 12.0, 0.999 * w1, 1.001 * w1, 15.0, 40.0] {
        let modes = d.modes(Truncation::Zero, omega).unwrap();
        assert_eq!(modes.len(), 6);
        let mut expected: Vec<f64> = f0
            .iter()
            .map(|f| {
                let w2 = (2.0 * PI * f).powi(2) - omega * omega;
                w2.signum() * w2.abs().sqrt() / (2.0 * PI)
            })
            .collect();
        expected.sort_by(f64::total_cmp);
        for (m, e) in modes.iter().zip(&expected) {
            assert!(
                rel(m.frequency_hz, *e) <= 1e-9,
                "Ω = {omega}: {} vs √(f0² − (Ω/2π)²) = {e}",
                m.frequency_hz
            );
            assert_eq!(m.stability == Stability::Divergent, *e < 0.0, "Ω = {omega}");
            assert!(m.transverse_share > 0.999_999);
        }
    }
}

#[test]
fn zero_order_jacobians_of_a_derived_model_agree_with_the_spin_matrices() {
    let counts = Counts::transverse_only([3, 2]);
    let spec = validation::plate_spec(&TABLE1_PLATE, Order::Zero, &counts).unwrap();
    let eom = kane::derive(
        &spec,
        DeriveOptions {
            outputs: false,
            ..DeriveOptions::default()
        },
    );
    let sm = kane::spin_matrices(&spec, DeriveOptions::default());
    for omega in [0.0, 7.5, 20.0] {
        let lin =
            kanegen_cli::validation::linearize_derived(&eom, "zero", Order::Zero, omega).unwrap();
        let d = lin.discrepancy(&sm, Truncation::Zero).unwrap();
        assert!(d <= 1e-12, "Ω = {omega}: {d}");
        assert_eq!(lin.newton_iterations, 0);
    }
}

#[test]
fn ritz_frequencies_decrease_as_modes_are_added() {
    // Nested assumed-mode sets: by the interlacing theorem every ordered eigenvalue can only
    // decrease. Checked at rest and at first order under spin (symmetric without stretch).
    let counts = [[2, 1], [3, 2], [4, 3], [5, 4]];
    let derived: Vec<Derived> = counts
        .iter()
        .map(|&t| Derived::new(&TABLE1_PLATE, Counts::transverse_only(t)).unwrap())
        .collect();
    for (truncation, omega) in [(Truncation::First, 0.0), (Truncation::First, 10.0)] {
        let mut previous: Option<Vec<f64>> = None;
        for (d, t) in derived.iter().zip(&counts) {
            let f = transverse_hz(&d.modes(truncation, omega).unwrap());
            if let Some(p) = &previous {
                for (k, (a, b)) in p.iter().zip(&f).enumerate() {
                    assert!(
                        *b <= *a * (1.0 + 1e-12),
                        "Ω = {omega}, {t:?}: mode {} rose from {a} to {b}",
                        k + 1
                    );
                }
            }
            previous = Some(f);
        }
    }
}

#[test]
fn first_order_southwell_coefficient_matches_the_rotating_beam() {
    // Published: the first-mode Southwell coefficient of the uniform cantilever is 1.193
    // (Wright et al. 1982: (3.6816² − 3.5160²)/1² at γ = 1); in-plane bending (kanegen's
    // transverse bending about the spin axis) subtracts the centrifugal softening: 0.193.
    let published = 1.193 - 1.0;
    let series = beam::southwell(Plane::InPlane, 1);
    // Within half a unit of the published last digit.
    assert!((series - published).abs() <= 5e-4, "series {series}");
    assert!((beam::southwell(Plane::Flapwise, 1) - 1.193).abs() <= 5e-4);

    let narrow = Plate {
        width: 0.05,
        ..TABLE1_PLATE
    };
    for (plate, counts) in [
        (narrow, Counts::transverse_only([4, 1])),
        (TABLE1_PLATE, Counts::seed([3, 2])),
    ] {
        let d = Derived::new(&plate, counts).unwrap();
        let f0 = d.transverse_modes(Truncation::First, 0.0, 1).unwrap()[0].frequency_hz;
        let omega = 0.01 * 2.0 * PI * f0;
        let f = d.transverse_modes(Truncation::First, omega, 1).unwrap()[0].frequency_hz;
        let k = (2.0 * PI).powi(2) * (f * f - f0 * f0) / (omega * omega);
        assert!(
            rel(k, published) <= 0.01,
            "{counts:?}: Δω²/Ω² = {k}, published {published}"
        );
        assert!(rel(k, series) <= 1e-4, "{counts:?}: {k} vs series {series}");
    }
}

#[test]
fn series_solution_reproduces_the_published_flapwise_table() {
    for (g, row) in WRIGHT_FLAPWISE.iter().enumerate() {
        let gamma = g as f64;
        let flap = beam::rotating_cantilever(gamma, Plane::Flapwise, 3);
        let inplane = beam::rotating_cantilever(gamma, Plane::InPlane, 3);
        for k in 0..3 {
            // Printed to 4 decimals (one entry, γ = 6 mode 3, differs by 0.9e-4).
            assert!(
                (flap[k] - row[k]).abs() <= 1.0e-4,
                "γ = {g}, mode {}: {} vs {}",
                k + 1,
                flap[k],
                row[k]
            );
            let relation = (flap[k] * flap[k] - gamma * gamma).sqrt();
            assert!(rel(inplane[k], relation) <= 1e-9, "γ = {g}, mode {}", k + 1);
        }
    }
}

#[test]
fn narrow_plate_converges_to_the_rotating_beam_from_above() {
    let narrow = Plate {
        width: 0.05,
        ..TABLE1_PLATE
    };
    let ts = validation::time_scale(&narrow);
    let d = Derived::new(&narrow, Counts::transverse_only([8, 1])).unwrap();
    for gamma in [0.0, 4.0, 8.0, 12.0] {
        let series = beam::rotating_cantilever(gamma, Plane::InPlane, 3);
        let modes = d
            .transverse_modes(Truncation::First, gamma / ts, 3)
            .unwrap();
        for (m, s) in modes.iter().zip(&series) {
            let l = 2.0 * PI * m.frequency_hz * ts;
            assert!(
                l >= s * (1.0 - 1e-9),
                "γ = {gamma}: Ritz {l} below the exact {s}"
            );
            assert!(rel(l, *s) <= 5e-4, "γ = {gamma}: {l} vs {s}");
        }
    }
}

#[test]
fn square_cantilever_plate_reproduces_leissa() {
    let square = Plate {
        width: 1.0,
        ..TABLE1_PLATE
    };
    let ts = validation::time_scale(&square);
    let d = Derived::new(&square, Counts::transverse_only([6, 6])).unwrap();
    let modes = d.transverse_modes(Truncation::First, 0.0, 5).unwrap();
    for (m, l) in modes.iter().zip(LEISSA_SQUARE) {
        let lam = 2.0 * PI * m.frequency_hz * ts;
        assert!(rel(lam, l) <= 3e-5, "{lam} vs Leissa {l}");
    }
}

#[test]
fn gyroscopic_solver_on_the_rotating_isotropic_oscillator() {
    // A point mass on an isotropic spring k in a frame spinning at Ω:
    // q̈ + 2Ω J q̇ + (k − Ω²) q = 0 has the inertial frequencies √k ∓ Ω, stable even when
    // k − Ω² < 0 (gyroscopic stabilisation).
    let k: f64 = 4.0;
    for omega in [0.5, 1.9, 3.0, 7.0] {
        let sys = QuadraticSystem {
            mass: DMatrix::identity(2, 2),
            damping: DMatrix::from_row_slice(2, 2, &[0.0, -2.0 * omega, 2.0 * omega, 0.0]),
            stiffness: DMatrix::identity(2, 2) * (k - omega * omega),
        };
        let modes = frequencies::solve(&sys, &[true, true]).unwrap();
        let mut expected = [(k.sqrt() - omega).abs(), k.sqrt() + omega];
        expected.sort_by(f64::total_cmp);
        assert_eq!(modes.len(), 2);
        for (m, e) in modes.iter().zip(expected) {
            assert_eq!(m.stability, Stability::Stable, "Ω = {omega}");
            assert!(rel(2.0 * PI * m.frequency_hz, e) <= 1e-12, "Ω = {omega}");
        }
    }
}

#[test]
fn divergence_and_flutter_are_flagged() {
    // q̈ − 4 q = 0: λ = ±2, reported as −2/2π.
    let div = QuadraticSystem {
        mass: DMatrix::identity(1, 1),
        damping: DMatrix::zeros(1, 1),
        stiffness: DMatrix::from_element(1, 1, -4.0),
    };
    let m = frequencies::solve(&div, &[false]).unwrap();
    assert_eq!(m.len(), 1);
    assert_eq!(m[0].stability, Stability::Divergent);
    assert!(rel(m[0].frequency_hz, -2.0 / (2.0 * PI)) <= 1e-12);
    assert!(rel(m[0].growth_rate, 2.0) <= 1e-12);
    assert!(m[0].is_unstable());

    // A circulatory pair q̈ + [[1, 2], [−2, 1]] q = 0: λ² = −1 ∓ 2i, a quartet
    // ±0.786 ± 1.272i — two coalesced modes in flutter.
    let flutter = QuadraticSystem {
        mass: DMatrix::identity(2, 2),
        damping: DMatrix::zeros(2, 2),
        stiffness: DMatrix::from_row_slice(2, 2, &[1.0, 2.0, -2.0, 1.0]),
    };
    let m = frequencies::solve(&flutter, &[true, false]).unwrap();
    assert_eq!(m.len(), 2);
    let a2 = (5f64.sqrt() - 1.0) / 2.0; // a² from a⁴ + a² − 1 = 0
    let (a, b) = (a2.sqrt(), 1.0 / a2.sqrt());
    for mode in &m {
        assert_eq!(mode.stability, Stability::Flutter);
        assert!(rel(2.0 * PI * mode.frequency_hz, b) <= 1e-10);
        assert!(rel(mode.growth_rate, a) <= 1e-10);
    }
}

#[test]
fn solver_rejects_bad_input_with_messages() {
    let bad = QuadraticSystem {
        mass: DMatrix::from_element(1, 1, f64::NAN),
        damping: DMatrix::zeros(1, 1),
        stiffness: DMatrix::identity(1, 1),
    };
    let e = frequencies::solve(&bad, &[true]).unwrap_err();
    assert!(e.to_string().contains("non-finite"), "{e}");
    let singular = QuadraticSystem {
        mass: DMatrix::zeros(2, 2),
        damping: DMatrix::zeros(2, 2),
        stiffness: DMatrix::identity(2, 2),
    };
    let e = frequencies::solve(&singular, &[true, true]).unwrap_err();
    assert!(e.to_string().contains("singular"), "{e}");
    let e = frequencies::solve(&bad, &[]).unwrap_err();
    assert!(!e.to_string().is_empty());
}

#[test]
fn full_order_is_linearised_about_its_steady_deformed_state() {
    let counts = Counts::seed([3, 2]);
    let spec = validation::plate_spec(&TABLE1_PLATE, Order::Full, &counts).unwrap();
    let eom = kane::derive(
        &spec,
        DeriveOptions {
            outputs: false,
            ..DeriveOptions::default()
        },
    );
    let lin = kanegen_cli::validation::linearize_derived(&eom, "full", Order::Full, 10.0).unwrap();
    assert!(lin.newton_iterations >= 1);
    // The centrifugal load stretches the plate (q_stretch_x_1_1 first); no transverse load.
    assert!(lin.equilibrium[0] > 0.0, "{:?}", lin.equilibrium);
    for (x, t) in lin.equilibrium.iter().zip(&lin.transverse) {
        if *t {
            assert_eq!(*x, 0.0);
        }
    }
    let full = transverse_hz(&lin.modes().unwrap());
    let first = transverse_hz(
        &Derived::new(&TABLE1_PLATE, counts)
            .unwrap()
            .modes(Truncation::First, 10.0)
            .unwrap(),
    );
    for (a, b) in full.iter().zip(&first) {
        assert!(rel(*a, *b) <= 1e-5, "full {a} vs first {b}");
    }
}

#[test]
fn spin_ranges_parse_and_reject_with_messages() {
    let r: SpinRange = "0:2:0.5".parse().unwrap();
    assert_eq!(r.values(), vec![0.0, 0.5, 1.0, 1.5, 2.0]);
    let r: SpinRange = "-1:1:0.3".parse().unwrap();
    assert_eq!(r.values().len(), 7);
    for (bad, needle) in [
        ("0:2", "FROM:TO:STEP"),
        ("a:2:1", "not a number"),
        ("0:2:0", "STEP must be positive"),
        ("2:0:1", "TO must not be below FROM"),
        ("0:inf:1", "finite"),
        ("0:1e9:1e-3", "at most"),
    ] {
        let e = bad.parse::<SpinRange>().unwrap_err();
        assert!(e.to_string().contains(needle), "{bad}: {e}");
    }
}

#[test]
fn campbell_marks_the_zero_order_loss_of_stability_and_writes_files() {
    let d = Derived::new(&TABLE1_PLATE, Counts::transverse_only([3, 2])).unwrap();
    let f0 = d.transverse_modes(Truncation::Zero, 0.0, 1).unwrap()[0].frequency_hz;
    let omegas = "0:20:1".parse::<SpinRange>().unwrap().values();
    let c = Campbell::of_spin_matrices("plate", &d.spin, &d.transverse, &omegas).unwrap();
    assert_eq!(c.branches.len(), 2);
    let zero = &c.branches[0];
    let wc = zero.loss_of_stability.unwrap();
    assert!(
        rel(wc, 2.0 * PI * f0) <= 1e-8,
        "{wc} vs ω0 = {}",
        2.0 * PI * f0
    );
    assert!(c.branches[1].loss_of_stability.is_none());

    let dir = scratch("campbell");
    let csv = dir.join("c.csv");
    let svg = dir.join("c.svg");
    kanegen_cli::analysis::write_campbell_csv(&c, &csv, 3).unwrap();
    kanegen_cli::analysis::campbell_chart(&c, 3)
        .write_svg(&svg)
        .unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "omega_rad_s,spin_hz,zero_1_hz,zero_2_hz,zero_3_hz,zero_unstable,first_1_hz,first_2_hz,first_3_hz,first_unstable"
    );
    assert_eq!(lines.count(), omegas.len());
    let svg_text = std::fs::read_to_string(&svg).unwrap();
    assert!(svg_text.starts_with("<svg"));
    assert!(svg_text.contains("loses stability"));
    // No temporary files are left beside the outputs.
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn file_errors_are_messages() {
    let dir = scratch("errors");
    let file = dir.join("plain");
    std::fs::write(&file, b"x").unwrap();
    // A path below a regular file cannot be created.
    let e = write_atomic(&file.join("x.csv"), b"x").unwrap_err();
    assert!(e.to_string().contains("plain"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn quick_study_report_has_every_table() {
    let md = validation::report(&StudyOptions::quick()).unwrap();
    for needle in [
        "### The paper's Table 2",
        "| paper, first order (P) | 2.4726 |",
        "### The rotating cantilever beam",
        "### The rotating beam against published tables",
        "Wright 1982, Bir 2009 T3a",
        "### The non-rotating cantilever plate",
        "validate-frequencies",
    ] {
        assert!(md.contains(needle), "missing {needle:?}");
    }
}

/// `validate-frequencies --plot`: the convergence of both transverse families as a
/// log-log SVG with one curve per family (drawn from the study's own rows).
#[test]
fn convergence_plot_has_both_families() {
    let svg = scratch("convergence").join("families.svg");
    kanegen_cli::analysis::validate_command_with_plot(true, None, Some(&svg)).unwrap();
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("viewBox"), "not an SVG of the renderer");
    assert!(text.contains("beam functions (default)"), "no beam curve");
    assert!(
        text.contains("polynomial (transverse_family"),
        "no polynomial curve"
    );
    let (rows, _) =
        kanegen_cli::validation::convergence_rows(&kanegen_cli::validation::StudyOptions::quick())
            .unwrap();
    assert!(rows.len() >= 2, "a convergence study needs two counts");
    // Each family's points are the errors of the study: finite and positive (log axis).
    for r in &rows {
        assert!(
            r.2.is_finite() && r.2 > 0.0 && r.3.is_finite() && r.3 > 0.0,
            "{r:?}"
        );
    }
}
