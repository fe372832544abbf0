//! Figures of issue 23: the divergence time marked on a diverged run's plot, where the
//! run's own rows end.

use kanegen_cli::output::svg;
use kanegen_cli::simulate::{SimOptions, run_scene};

#[test]
fn a_diverged_run_marks_its_divergence_time_on_every_panel() {
    let model = kanegen::find("seed_free_fast_zero").expect("compiled");
    let r = run_scene(model, &SimOptions::default()).unwrap();
    assert!(r.diverged(), "the zero-order fast free hub diverges");
    // The driver writes no row after the last healthy step: the rows end at the
    // divergence.
    let t = r.table.column("t").unwrap();
    let last = *t.last().unwrap();
    let panels = r.panels(true);
    assert!(panels.len() >= 2);
    for p in &panels {
        let markers: Vec<_> = p.series.iter().filter(|s| s.vertical).collect();
        assert_eq!(markers.len(), 1, "{}", p.title);
        let x = markers[0].points[0].0;
        assert!(
            (x - last).abs() <= 2e-3,
            "marker at {x}, rows end at {last}"
        );
        assert!(markers[0].label.starts_with("diverged at t = "));
    }
    let text = svg(&panels, 800, 360).unwrap();
    assert!(text.contains("diverged at t = "), "the label is drawn");
    // A run that completes has no marker.
    let ok = run_scene(
        kanegen::find("seed_free_fast").expect("compiled"),
        &SimOptions::default(),
    )
    .unwrap();
    assert!(!ok.diverged());
    assert!(
        ok.panels(true)
            .iter()
            .all(|p| p.series.iter().all(|s| !s.vertical))
    );
}
