//! The polynomial transverse family against the rigorous bounds of NASA SP-160
//! (Leissa 1969, Table 4.49: symmetric modes of the cantilever plate, ν = 0.3), and the
//! side-by-side convergence of the two families, and the rotating cantilever beam against
//! Bir 2009 (Table 3a, Wright et al. 1982's values) and Hamza-Cherif & Houmat 2004 (issue 13).

use kanegen_cli::validation::{
    BIR_OUT_OF_PLANE, BIR_SPINS, Counts, Derived, HAMZA_CHERIF_IN_PLANE, HAMZA_CHERIF_SLENDERNESS,
    SP160, StudyOptions, beam_lambdas, beam_plate, convergence_rows, pick, plate_lambdas,
    sp160_plate,
};
use kanegen_core::TransverseFamily;
use kanegen_runtime::analysis::beam::{self, Plane};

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

/// The convergence table of docs/validation.md (printed; `--ignored`: it derives models up to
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

/// The independent series solution (runtime/src/analysis/beam.rs) reproduces Bir 2009
/// Table 3a (Wright et al. 1982, out-of-plane, hub radius 0) to its printed three decimals:
/// Bir rounds Wright's four-decimal values (22.0345 → 22.035, where the series gives
/// 22.03449), so the bound is half a unit of the third decimal plus the 1e-4 of Wright's
/// print precision.
#[test]
fn series_solution_reproduces_bir_table_3a() {
    for (gamma, row) in BIR_SPINS.iter().zip(&BIR_OUT_OF_PLANE) {
        let flap = beam::rotating_cantilever(*gamma, Plane::Flapwise, 2);
        for (k, p) in row.iter().enumerate() {
            assert!(
                (flap[k] - p).abs() <= 5e-4 + 1e-4,
                "Ω̄ = {gamma}, mode {}: series {} vs {p}",
                k + 1,
                flap[k]
            );
        }
    }
}

/// kanegen's beam-like plate without stretch modes (ν = 0, [8, 1], first order) is the
/// inextensible beam bending in the plane of rotation: its λ is within the print precision
/// of √(ω̄² − Ω̄²) of Bir's table (half a unit of the third decimal through the relation)
/// plus 5e-4 of Ritz error, over Ω̄ = 0–12 and modes 1–2 (measured at most 4.2e-4).
#[test]
fn beam_like_plate_matches_the_in_plane_row_derived_from_bir_table_3a() {
    let plate = beam_plate(None);
    let d = Derived::new(&plate, Counts::transverse_only([8, 1])).expect("derivation");
    for (gamma, row) in BIR_SPINS.iter().zip(&BIR_OUT_OF_PLANE) {
        let ours = beam_lambdas(&d, &plate, *gamma, 2).expect("eigenproblem");
        for (k, p) in row.iter().enumerate() {
            let derived = (p * p - gamma * gamma).sqrt();
            let tol = 5e-4 * p / (derived * derived) + 5e-4;
            let rel = (ours[k] - derived).abs() / derived;
            assert!(
                rel <= tol,
                "Ω̄ = {gamma}, mode {}: kanegen {} vs derived in-plane {derived} ({rel:e} > {tol:e})",
                k + 1,
                ours[k]
            );
        }
    }
}

/// With a stretch_x family at slenderness L/r = 70 (h = √12 L/70) kanegen's first in-plane
/// λ reproduces Hamza-Cherif & Houmat 2004 (extensible, Coriolis-coupled) within 1e-3 —
/// half a unit of the last printed digit of 4.97 (measured at most 1.7e-4) — where the
/// inextensible model without stretch is 0.6–1.6 % above it at Ω̄ = 6–10.
#[test]
fn stretch_modes_reproduce_hamza_cherif_houmat_at_slenderness_70() {
    let plate = beam_plate(Some(HAMZA_CHERIF_SLENDERNESS));
    let ext = Derived::new(
        &plate,
        Counts {
            transverse: [8, 1],
            stretch_x: [8, 1],
            stretch_y: [0, 0],
        },
    )
    .expect("derivation");
    let inext = Derived::new(&plate, Counts::transverse_only([8, 1])).expect("derivation");
    for &(gamma, published) in &HAMZA_CHERIF_IN_PLANE {
        let l = beam_lambdas(&ext, &plate, gamma, 1).expect("eigenproblem")[0];
        let rel = (l - published).abs() / published;
        assert!(rel <= 1e-3, "Ω̄ = {gamma}: {l} vs {published} ({rel:e})");
        if gamma >= 6.0 {
            let l0 = beam_lambdas(&inext, &plate, gamma, 1).expect("eigenproblem")[0];
            assert!(
                l0 > published * (1.0 + 5e-3),
                "Ω̄ = {gamma}: inextensible {l0} not above {published}"
            );
        }
    }
}
