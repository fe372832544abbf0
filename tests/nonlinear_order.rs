//! The nonlinear order (docs/physics.md §10c) at small amplitude: it adds to the full order
//! only terms of degree 4 in T and U — of degree 3 in the beam's equations — so at a state
//! scaled by λ the two orders' forcing differs by exactly λ³ times a fixed vector and their
//! energies by λ⁴; their mass matrices are equal (the beam's one new kinetic term,
//! −ρω²(r0 + x)·⅛∫w_ξ⁴, has no velocity in it).
//! Checked on the compiled Kane 1987 beam pair (models/kane1987_beam*.toml: the same file
//! but for the order), evaluated by their generated code.

use kanegen_runtime::{HubState, Model};

fn model(name: &str) -> &'static dyn Model {
    kanegen::find(name).unwrap_or_else(|| panic!("{name} is compiled"))
}

/// (Δf, ΔM, ΔE) between the nonlinear and the full order at (λ q, λ u).
fn differences(lambda: f64, q: &[f64], u: &[f64], hub: HubState) -> (Vec<f64>, Vec<f64>, f64) {
    let (full, nl) = (model("kane1987_beam"), model("kane1987_beam_nonlinear"));
    let n = q.len();
    let (q, u): (Vec<f64>, Vec<f64>) = (
        q.iter().map(|v| lambda * v).collect(),
        u.iter().map(|v| lambda * v).collect(),
    );
    let (mut fa, mut fb) = (vec![0.0; n], vec![0.0; n]);
    full.forcing(hub, &q, &u, &mut fa);
    nl.forcing(hub, &q, &u, &mut fb);
    let (mut ma, mut mb) = (vec![0.0; n * n], vec![0.0; n * n]);
    full.mass(hub, &q, &mut ma);
    nl.mass(hub, &q, &mut mb);
    let df = fb.iter().zip(&fa).map(|(b, a)| b - a).collect();
    let dm = mb.iter().zip(&ma).map(|(b, a)| b - a).collect();
    let de = nl.outputs(hub, &q, &u).energy - full.outputs(hub, &q, &u).energy;
    (df, dm, de)
}

fn ratio_error(a: &[f64], b: &[f64], factor: f64) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(scale > 0.0, "a difference to scale");
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - factor * y).abs()))
        / (factor * scale)
}

#[test]
fn the_nonlinear_order_adds_degree_four_to_the_full_order() {
    let n = model("kane1987_beam").info().dof();
    assert_eq!(n, model("kane1987_beam_nonlinear").info().dof());
    // A deformed, moving state (stretch and transverse coordinates, their rates) at the
    // steady spin of the scene.
    let q: Vec<f64> = (0..n)
        .map(|i| 0.05 * (1.0 + i as f64).recip() * if i % 2 == 0 { 1.0 } else { -0.7 })
        .collect();
    let u: Vec<f64> = (0..n)
        .map(|i| 0.03 * (1.0 + 0.5 * i as f64).recip())
        .collect();
    let hub = HubState {
        t: 20.0,
        omega: 6.0,
        omega_dot: 0.4,
        theta: 0.0,
    };
    let (lo, hi) = (0.25, 0.5);
    let (df_lo, dm_lo, de_lo) = differences(lo, &q, &u, hub);
    let (df_hi, dm_hi, de_hi) = differences(hi, &q, &u, hub);
    // Doubling λ: the forcing difference ×8 (cubic), the energy difference ×16 (quartic) —
    // to rounding of the differences; the mass matrices equal to rounding.
    let ef = ratio_error(&df_hi, &df_lo, 8.0);
    let mass_scale = {
        let m = model("kane1987_beam");
        let mut mm = vec![0.0; n * n];
        m.mass(hub, &q, &mut mm);
        mm.iter().fold(0.0f64, |a, v| a.max(v.abs()))
    };
    let em = dm_hi
        .iter()
        .chain(&dm_lo)
        .fold(0.0f64, |a, v| a.max(v.abs()))
        / mass_scale;
    let ee = (de_hi - 16.0 * de_lo).abs() / (16.0 * de_lo.abs());
    println!(
        "forcing ×8: {ef:e}, mass equal: {em:e}, energy ×16: {ee:e} (ΔE at λ = {hi}: {de_hi:e} J)"
    );
    assert!(ef <= 1e-6, "forcing difference not cubic: {ef:e}");
    assert!(em <= 1e-13, "mass matrices differ: {em:e}");
    assert!(ee <= 1e-6, "energy difference not quartic: {ee:e}");
    assert!(de_hi.abs() > 0.0, "the orders differ");
}
