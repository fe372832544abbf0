//! `kanegen inspect`'s counts: specialisation must measurably cut the work of every seed
//! model, and the counts must describe the emitted code.

use std::path::Path;

use kanegen_codegen::internal::inspect::inspect;
use kanegen_codegen::model::parse_model;

fn seeds() -> Vec<kanegen_codegen::model::ModelSpec> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    kanegen_codegen::model_files(&dir)
        .unwrap()
        .iter()
        .filter(|f| {
            f.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("seed_")
        })
        .map(|f| {
            let label = format!("models/{}", f.file_name().unwrap().to_string_lossy());
            parse_model(&label, &std::fs::read_to_string(f).unwrap()).unwrap()
        })
        .collect()
}

#[test]
fn specialisation_cuts_operations_of_every_seed_model() {
    let specs = seeds();
    assert!(specs.len() >= 7, "{} seed models", specs.len());
    for spec in &specs {
        let r = inspect(spec);
        assert!(
            r.rhs_specialised.total() < r.rhs_unspecialised.total(),
            "{}: specialised {:?} vs unspecialised {:?}",
            r.name,
            r.rhs_specialised,
            r.rhs_unspecialised
        );
        for m in &r.methods {
            assert!(
                m.specialised.total() <= m.unspecialised.total(),
                "{} {}: {:?} > {:?}",
                r.name,
                m.name,
                m.specialised,
                m.unspecialised
            );
        }
    }
}

#[test]
fn entry_counts_are_consistent() {
    for spec in seeds() {
        let r = inspect(&spec);
        let n = r.dof;
        for e in &r.entries {
            let want = if e.name == "forcing" { n } else { n * n };
            assert_eq!(e.entries, want, "{} {}", r.name, e.name);
            assert_eq!(e.constant + e.state_dependent, e.nonzero);
            assert!(e.nonzero <= e.entries);
        }
        // A constant mass matrix has no state-dependent entry, and vice versa.
        let mass = &r.entries[0];
        assert_eq!(r.mass_constant, mass.state_dependent == 0, "{}", r.name);
        // A prescribed first/zero-order scene has no hub equation and is linear.
        if spec.order != kanegen_codegen::model::Order::Full
            && matches!(
                spec.hub.motion,
                kanegen_codegen::model::Motion::SpinUp { .. }
            )
        {
            assert!(r.linear && r.mass_constant, "{}", r.name);
            assert_eq!(r.entries[4].nonzero, 0, "{}: ∂(Mv)/∂q must vanish", r.name);
        }
    }
}

#[test]
fn absent_families_cost_nothing() {
    // The same plate without stretch families: fewer DOF and strictly fewer operations.
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/seed_spinup_omega10.toml"),
    )
    .unwrap();
    let full = parse_model("models/seed_spinup_omega10.toml", &text).unwrap();
    let mut bare = full.clone();
    bare.modes.stretch_x = [0, 0];
    bare.modes.stretch_y = [0, 0];
    let (rf, rb) = (inspect(&full), inspect(&bare));
    assert_eq!(rb.dof, 6);
    assert!(rb.rhs_specialised.total() < rf.rhs_specialised.total());
}
