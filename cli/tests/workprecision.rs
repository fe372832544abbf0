//! Work-precision: the reference, the ladders, time-to-target interpolation, the CSV.

use kanegen_cli::stability::{Case, json};
use kanegen_cli::workprecision::{Point, TimeTo, WpOptions, run};
use kanegen_runtime::Method;
use kanegen_runtime::integrate::Stats;
use kanegen_runtime::problems::TwoDof;

#[test]
fn study_on_a_problem_with_an_exact_solution() {
    let model = TwoDof::new();
    let opts = WpOptions {
        methods: vec![Method::Newmark, Method::Radau5],
        t_end: Some(2.0),
        intervals: 200,
        run_budget: 0.5,
        rtols: None,
    };
    let wp = run(&model, &opts).unwrap();
    // The two reference methods agree far below every measured error.
    let smallest = wp
        .points
        .iter()
        .map(|p| p.error)
        .fold(f64::INFINITY, f64::min);
    eprintln!("{}", wp.text());
    assert!(wp.reference.agreement < 1e-10, "{}", wp.reference.agreement);
    assert!(wp.reference.agreement < 1e-2 * smallest.max(1e-8));
    assert_eq!(wp.reference.tip.len(), 201);
    // The paper's point is there (Wilson-θ at 1e-4 s, run even when not asked for).
    let paper = wp.paper_point().expect("paper point");
    assert_eq!(
        (paper.method.as_str(), paper.setting),
        ("wilson-theta", 1e-4)
    );
    // Newmark is second order: error falls ~4× per halving, ~6.25× per 1-2-5 step of 2.5.
    let nm = wp.method_points("newmark");
    assert!(nm.len() >= 4);
    for w in nm.windows(2) {
        let ratio = w[0].error / w[1].error;
        let expect = (w[0].setting / w[1].setting).powi(2);
        assert!((ratio / expect - 1.0).abs() < 0.2, "{ratio} vs {expect}");
    }
    assert!(wp.points.iter().all(|p| p.runs >= 3 && p.time_s > 0.0));
    let csv = String::from_utf8(wp.csv().unwrap()).unwrap();
    assert!(csv.starts_with("method,setting,error,time_s,steps,rhs_evals\n"));
    assert_eq!(csv.lines().count(), wp.points.len() + 1);
    assert!(!csv.contains("NaN") && !csv.contains("inf"));
    let svg = kanegen_cli::output::svg(&wp.panels(), 900, 380).unwrap();
    assert!(svg.contains("paper: Wilson"));
    // An unknown method cannot reach `run` any more (the options hold `Method`s); the
    // word is refused where it is parsed, with the valid names.
    let e = "euler".parse::<Method>().unwrap_err().to_string();
    assert!(e.contains("wilson-theta") && e.contains("radau5"), "{e}");
    let _ = opts;
}

fn point(method: &str, error: f64, time_s: f64) -> Point {
    Point {
        method: method.into(),
        setting: 0.0,
        error,
        final_error: error,
        time_s,
        runs: 3,
        stats: Stats::default(),
    }
}

#[test]
fn time_to_a_target_is_interpolated_on_the_log_log_curve() {
    let model = TwoDof::new();
    let opts = WpOptions {
        methods: vec![Method::Newmark],
        t_end: Some(0.5),
        intervals: 10,
        run_budget: 0.01,
        rtols: None,
    };
    let mut wp = run(&model, &opts).unwrap();
    wp.points = vec![
        point("a", 1e-2, 1.0),
        point("a", 1e-4, 100.0),
        point("b", 1e-7, 5.0),
    ];
    wp.paper = None;
    // Halfway in log error between 1e-2 and 1e-4: halfway in log time, 10 s.
    match wp.time_to("a", 1e-3) {
        TimeTo::Interpolated(t) => assert!((t - 10.0).abs() < 1e-9, "{t}"),
        other => panic!("{other:?}"),
    }
    assert_eq!(wp.time_to("a", 1e-6), TimeTo::NotReached(1e-4));
    assert_eq!(wp.time_to("b", 1e-6), TimeTo::AtMost(5.0));
    assert_eq!(wp.fastest(1e-3), Some(("b", 5.0)));
    // The measured counterpart: the cheapest run actually at or below the target.
    let q = wp.cheapest_at_most("a", 1e-3).expect("a point below 1e-3");
    assert_eq!((q.error, q.time_s), (1e-4, 100.0));
    assert!(wp.cheapest_at_most("a", 1e-6).is_none());
}

#[test]
fn campaign_json_has_the_fields_and_no_non_finite_numbers() {
    let case = Case {
        scene: "stab_x",
        method: Method::Rk4,
        setting: "h = 1e-3 s".into(),
        t_end: 1.0,
        t_reached: 0.01,
        bounded: false,
        completed: false,
        energy_balance: None,
        momentum_balance: Some(f64::NAN),
        max_tip: None,
        steps: 10,
        rejected: 0,
        time_s: 0.001,
        explicit_limit: Some(1e-4),
        verdict: "UNSTABLE".into(),
    };
    let v = json(&[case]);
    let o = &v[0];
    for key in [
        "scene",
        "method",
        "bounded",
        "energy_balance",
        "momentum_balance",
        "steps",
        "rejected",
        "time_s",
        "verdict",
    ] {
        assert!(o.get(key).is_some(), "{key}");
    }
    assert!(o["energy_balance"].is_null() && o["momentum_balance"].is_null());
    assert_eq!(o["explicit_limit"], 1e-4);
    assert!(!v.to_string().contains("NaN"));
}
