//! The polynomial transverse family against the rigorous bounds of NASA SP-160
//! (Leissa 1969, Table 4.49: symmetric modes of the cantilever plate, ν = 0.3), and the
//! side-by-side convergence of the two families (issue 13).

use kanegen_cli::validation::{
    SP160, StudyOptions, convergence_rows, pick, plate_lambdas, sp160_plate,
};
use kanegen_core::TransverseFamily;

/// Converged λ of the polynomial family lie inside every rigorous bound of Table 4.49.
#[test]
fn polynomial_family_inside_the_rigorous_bounds() {
    for aspect in ["a/b = 1", "a/b = 2"] {
        let lams = plate_lambdas(&sp160_plate(aspect), [8, 8], TransverseFamily::Polynomial)
            .expect("derivation");
        for &(plate, label, source, lo, hi) in SP160 {
            if plate != aspect || lo == hi {
                continue;
            }
            let v = pick(&lams, label).expect("mode present");
            assert!(
                lo <= v && v <= hi,
                "{plate} {label} ({source}): {v} not in [{lo}, {hi}]"
            );
        }
    }
}

/// The convergence table of the README (printed; `--ignored`: it derives models up to
/// 120 degrees of freedom).
#[test]
#[ignore]
fn convergence_table() {
    let (rows, truth) = convergence_rows(&StudyOptions::full()).expect("derivation");
    println!("reference {truth:?}");
    for r in rows {
        println!("{r:?}");
    }
}

/// Self-convergence (not independent evidence; the bounds test above is): at 48 DOF the
/// polynomial family's first five λ are 10× closer to its 80-DOF values than the beam
/// family's (measured 4.4e-4 against 7.3e-3 relative to the 120-DOF reference).
#[test]
fn polynomial_family_converges_faster_at_48_dof() {
    let opts = StudyOptions {
        leissa_convergence: vec![[8, 6]],
        ..StudyOptions::quick()
    };
    let (rows, _) = convergence_rows(&opts).expect("derivation");
    let (_, dof, beam, poly) = rows[0];
    assert!(
        10.0 * poly < beam,
        "{dof} DOF: polynomial {poly:e} vs beam {beam:e}"
    );
}
