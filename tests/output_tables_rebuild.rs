//! The run-time rebuild of output tables (used by generated models whose tables are too
//! large to emit) gives exactly the tables the generator would have emitted: both come
//! from the few numbers of a `GridSpec`, with no model file parsed at run time.

use kanegen_codegen::internal::tables::{grid_spec, output_tables, strain_stiffness};
use kanegen_core::grid::GridOptions;
use kanegen_runtime::fields::{build_tables, outputs};

#[test]
fn tables_rebuilt_from_the_grid_spec_equal_the_emitted_ones() {
    let spec = kanegen_testkit::spec("seed_free_full");
    let eom = kanegen_codegen::internal::kane::derive(&spec, Default::default());
    let emitted = output_tables(&spec, &eom, GridOptions::default());
    let rebuilt = build_tables(&grid_spec(&spec, strain_stiffness(&eom)));
    assert_eq!(emitted, rebuilt, "the two builds differ");
    let nd = emitted.deformation_count();
    assert_eq!(nd, rebuilt.deformation_count());
    let q: Vec<f64> = (0..nd).map(|i| 0.01 * (i as f64 - 3.0)).collect();
    let u: Vec<f64> = (0..nd).map(|i| 0.02 * (2.0 - i as f64)).collect();
    let a = outputs(&emitted, 1.3, 0.4, &q, &u);
    let b = outputs(&rebuilt, 1.3, 0.4, &q, &u);
    assert_eq!(a, b);
    // And both equal the symbolic outputs of the derivation (exact kinematics).
    let mut values = vec![0.0; eom.graph.symbol_count()];
    values[eom.q[0] as usize] = 0.4;
    values[eom.u[0] as usize] = 1.3;
    for i in 0..nd {
        values[eom.q[i + 1] as usize] = q[i];
        values[eom.u[i + 1] as usize] = u[i];
    }
    let sym = eom
        .graph
        .eval(&[eom.tip, eom.energy, eom.momentum], &values);
    for (got, want) in [(a.tip, sym[0]), (a.energy, sym[1]), (a.momentum, sym[2])] {
        assert!(
            (got - want).abs() <= 1e-12 * want.abs().max(1e-12),
            "{got} vs {want}"
        );
    }
}
