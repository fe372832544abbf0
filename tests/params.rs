//! Model files by path, `kanegen generate`, `--set` and `kanegen sweep` (issue 10 §3–5).
//!
//! Independent paths compared: a model file by path is derived at run time and
//! interpreted, against the compiled model generated at build time; `--set` on a compiled
//! model (its generated `*_at_spin` methods under a run-time spin law) against a model
//! file with the value written in, derived and interpreted; sweep rows against single
//! runs; `kanegen generate` against the checked-in `generated/`.

use std::path::PathBuf;

use kanegen_cli::Registry;
use kanegen_cli::scene::{Loaded, Setting};
use kanegen_cli::simulate::{SimOptions, run_scene};
use kanegen_runtime::Model;

mod common;
use common::{Lcg, kanegen};

fn registry() -> Registry<'static> {
    Registry::new(kanegen::all())
}

/// A copy of `models/<name>.toml` in a scratch folder, with `edit` applied to its text
/// and a trailing comment so the text is not a compiled model's.
fn model_copy(tag: &str, name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let dir = common::scratch(tag, name);
    let (_, text) = kanegen_testkit::model_text(name);
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, edit(text) + "\n# a copy\n").unwrap();
    p
}

fn rel_close(a: &[f64], b: &[f64], rel: f64) -> Result<(), String> {
    let scale = a.iter().chain(b).fold(0.0f64, |m, x| m.max(x.abs()));
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        if (x - y).abs() > rel * scale {
            return Err(format!("entry {i}: {x:e} vs {y:e} (scale {scale:e})"));
        }
    }
    Ok(())
}

fn random_state(rng: &mut Lcg, m: &dyn Model) -> (f64, Vec<f64>, Vec<f64>) {
    let n = m.info().dof();
    let free = kanegen_testkit::spin(m, 0.0).is_none();
    let t = rng.range(0.0, 10.0);
    let q = (0..n)
        .map(|i| {
            if free && i == 0 {
                rng.range(-3.0, 3.0)
            } else {
                rng.signed(0.01, 0.1)
            }
        })
        .collect();
    let u = (0..n)
        .map(|i| {
            if free && i == 0 {
                rng.signed(0.5, 2.0)
            } else {
                rng.signed(0.01, 0.5)
            }
        })
        .collect();
    (t, q, u)
}

/// A model file by path that is not compiled in equals the compiled model: u̇, M, f and
/// the outputs at random states, to 1e-12 of the largest entry.
#[test]
fn model_file_by_path_equals_compiled_model() {
    let reg = registry();
    for name in [
        "seed_spinup_omega10",
        "seed_spinup_omega15_zero",
        "seed_free_fast",
        "seed_free_full",
        "stab_many_modes",
    ] {
        let compiled = reg.find(name).unwrap();
        let path = model_copy("bypath", name, |t| t);
        let loaded = Loaded::open(&reg, path.to_str().unwrap()).unwrap();
        assert!(loaded.interpreted(), "{name}: the copy must be interpreted");
        let interp = loaded.model();
        assert_eq!(interp.info().coordinates, compiled.info().coordinates);
        assert_eq!(interp.info().initial_q, compiled.info().initial_q);
        assert_eq!(interp.info().mass_constant, compiled.info().mass_constant);
        let mut rng = Lcg::new(0xb1 ^ name.len() as u64);
        for k in 0..6 {
            let (t, q, u) = random_state(&mut rng, compiled);
            let a = kanegen_cli::app::rhs(compiled, t, &q, &u).unwrap();
            let b = kanegen_cli::app::rhs(interp, t, &q, &u).unwrap();
            rel_close(&a, &b, 1e-12).unwrap_or_else(|e| panic!("{name} state {k}: rhs {e}"));
            let n = q.len();
            let (mut ma, mut mb) = (vec![0.0; n * n], vec![0.0; n * n]);
            kanegen_runtime::forcing_dq(compiled, compiled.info().hub_at(t), &q, &u, &mut ma);
            kanegen_runtime::forcing_dq(interp, interp.info().hub_at(t), &q, &u, &mut mb);
            rel_close(&ma, &mb, 1e-12).unwrap_or_else(|e| panic!("{name} state {k}: ∂f/∂q {e}"));
            let (oa, ob) = (
                compiled.outputs(compiled.info().hub_at(t), &q, &u),
                interp.outputs(interp.info().hub_at(t), &q, &u),
            );
            rel_close(
                &[oa.tip, oa.energy, oa.momentum, oa.omega, oa.theta],
                &[ob.tip, ob.energy, ob.momentum, ob.omega, ob.theta],
                1e-12,
            )
            .unwrap_or_else(|e| panic!("{name} state {k}: outputs {e}"));
        }
    }
}

/// A path whose text is a compiled model's source runs the compiled model.
#[test]
fn compiled_model_file_by_path_is_the_compiled_model() {
    let reg = registry();
    let root = kanegen_testkit::repo_root();
    let p = root.join("models/seed_free_fast.toml");
    let loaded = Loaded::open(&reg, p.to_str().unwrap()).unwrap();
    assert!(!loaded.interpreted());
    let (code, out, err) = kanegen(&[
        "rhs",
        p.to_str().unwrap(),
        "--q",
        "0,0,0,0,0,0,0,0,0,0",
        "--u",
        "1,0,0,0,0,0,0,0,0,0",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("\"model\":\"seed_free_fast\""), "{out}");
    assert!(!err.contains("not compiled in"), "{err}");
}

/// `kanegen generate` of every file in models/ is byte-identical to generated/.
#[test]
fn generate_equals_generated_for_every_model() {
    let root = kanegen_testkit::repo_root();
    for f in kanegen_codegen::model_files(&root.join("models")).unwrap() {
        let name = f.file_stem().unwrap().to_string_lossy().into_owned();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_kanegen"))
            .current_dir(&root)
            .args(["generate", &format!("models/{name}.toml")])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let want = std::fs::read(root.join(format!("generated/{name}.rs"))).unwrap();
        assert!(
            out.stdout == want,
            "generate models/{name}.toml differs from generated/{name}.rs"
        );
    }
    // Errors as `check`: located, exit 1.
    let dir = common::scratch("generate", "bad");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "name = \"bad\"\n[plate]\nthickness = -1\n").unwrap();
    let (code, _, err) = kanegen(&["generate", bad.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(
        err.contains("bad.toml:") && err.contains("problem(s)"),
        "{err}"
    );
}

/// `simulate --set hub.steady_rate=12` on the compiled seed_spinup_omega10 equals the
/// model file with 12 written in (derived and interpreted), to 1e-12.
#[test]
fn set_steady_rate_equals_model_with_rate_folded_in() {
    let reg = registry();
    let base = Loaded::open(&reg, "seed_spinup_omega10").unwrap();
    let sets = ["hub.steady_rate=12".parse::<Setting>().unwrap()];
    let set = base.with_sets(&sets).unwrap();
    let path = model_copy("set", "seed_spinup_omega10", |t| {
        t.replace("steady_rate = 10.0", "steady_rate = 12.0")
    });
    let folded = Loaded::open(&reg, path.to_str().unwrap()).unwrap();
    assert!(folded.interpreted());
    let opts = SimOptions {
        t_end: Some(8.0),
        integrator: Some("wilson-theta".into()),
        step: Some(1e-3),
        dt_out: Some(0.5),
        ..SimOptions::default()
    };
    let a = run_scene(set.model(), &opts).unwrap();
    let b = run_scene(folded.model(), &opts).unwrap();
    assert_eq!(a.table.header, b.table.header);
    assert_eq!(a.table.rows.len(), b.table.rows.len());
    let (ta, tb): (Vec<f64>, Vec<f64>) = (a.table.rows.concat(), b.table.rows.concat());
    // Columns are of very different scales: compare each column on its own scale.
    let cols = a.table.header.len();
    for c in 0..cols {
        let ca: Vec<f64> = ta.iter().skip(c).step_by(cols).copied().collect();
        let cb: Vec<f64> = tb.iter().skip(c).step_by(cols).copied().collect();
        rel_close(&ca, &cb, 1e-12).unwrap_or_else(|e| panic!("column {}: {e}", a.table.header[c]));
    }
    assert!((a.max_tip() - b.max_tip()).abs() <= 1e-12 * a.max_tip());
    // The torque the hub must exert under the set law is reported (the base model's hub
    // row at the set (ω, ω̇)), and compared above with the file that has 12 folded in.
    let tau = a.table.column("torque").unwrap();
    assert!(
        tau.iter().all(|x| x.is_finite()) && tau.iter().any(|x| *x != 0.0),
        "{tau:?}"
    );
    // And the rate did change the run: not the file's 10 rad/s.
    let c = run_scene(base.model(), &opts).unwrap();
    let (wa, wc) = (
        a.table.column("omega").unwrap(),
        c.table.column("omega").unwrap(),
    );
    let last = wa.len() - 1;
    assert!(
        (wa[last] / wc[last] - 1.2).abs() < 1e-12,
        "ω scales with Ω on the ramp"
    );
    assert_ne!(
        a.table.column("tip").unwrap(),
        c.table.column("tip").unwrap()
    );
}

/// `--set` of an initial value changes the start state, validated like the file.
#[test]
fn set_initial_state_and_refusals() {
    let reg = registry();
    let base = Loaded::open(&reg, "seed_free_fast").unwrap();
    let s = base
        .with_sets(&["initial.omega=0.25".parse().unwrap()])
        .unwrap();
    assert_eq!(s.model().info().initial_u[0], 0.25);
    assert_eq!(s.model().info().initial_q, base.model().info().initial_q);
    let err = |args: &[&str]| {
        let (code, _, err) = kanegen(args);
        assert_eq!(code, 1, "{args:?}: {err}");
        err
    };
    let e = err(&[
        "simulate",
        "seed_spinup_omega10",
        "--set",
        "plate.youngs_modulus=1e9",
    ]);
    assert!(
        e.contains("--set plate.youngs_modulus") && e.contains("[parameters] runtime"),
        "{e}"
    );
    let e = err(&["simulate", "seed_spinup_omega10", "--set", "hub.inertia=3"]);
    assert!(
        e.contains("--set hub.inertia") && e.contains("rebuild"),
        "{e}"
    );
    let e = err(&["simulate", "seed_spinup_omega10", "--set", "no.such=1"]);
    assert!(
        e.contains("--set no.such") && e.contains("hub.steady_rate, hub.ramp_time"),
        "{e}"
    );
    let e = err(&[
        "frequencies",
        "seed_spinup_omega10",
        "--set",
        "hub.ramp_time=-1",
    ]);
    assert!(e.contains("--set hub.ramp_time=-1"), "{e}");
    let (code, _, e) = kanegen(&["rhs", "seed_spinup_omega10", "--set", "hub.steady_rate"]);
    assert!(code == 2 && e.contains("KEY=VALUE"), "{e}");
    let e = err(&[
        "sweep",
        "seed_spinup_omega10",
        "--vary",
        "hub.steady_rate=5:20:1",
    ]);
    assert!(e.contains("N ≥ 2"), "{e}");
    let e = err(&[
        "sweep",
        "seed_spinup_omega10",
        "--vary",
        "hub.steady_rate=5:5:4",
    ]);
    assert!(e.contains("FROM = TO"), "{e}");
    let e = err(&[
        "sweep",
        "seed_spinup_omega10",
        "--vary",
        "plate.thickness=0.001:0.002:3",
    ]);
    assert!(e.contains("[parameters] runtime"), "{e}");
    let e = err(&[
        "sweep",
        "seed_spinup_omega10",
        "--vary",
        "hub.steady_rate=-5:5:3",
    ]);
    assert!(e.contains("--set hub.steady_rate=-5.0"), "{e}");
}

/// Sweep rows (run in parallel) equal single `--set` runs exactly, and the CSV has the
/// documented columns.
/// `--set` accepts exactly the schema's inputs in every model, its run-time parameters
/// only where listed, and refuses every other key by its kind.
#[test]
fn set_accepts_exactly_the_schema_inputs() {
    use kanegen_core::schema::{KEYS, Kind, When};
    let reg = registry();
    for k in KEYS {
        let model = match k.when {
            When::Motion("free") => "slew_bang_bang",
            When::Law(law) => &format!("slew_{law}"),
            _ => "seed_spinup_omega10",
        };
        let base = Loaded::open(&reg, model).unwrap();
        let spec = base.spec_with(&[]).unwrap();
        // A value the key accepts where it applies: 1 for a number, the model's own
        // vector, the model's own word.
        let value = match k.path {
            "initial.stretch_x" | "initial.stretch_x_rate" => {
                format!("{:?}", spec.initial.stretch_x)
            }
            "initial.stretch_y" | "initial.stretch_y_rate" => {
                format!("{:?}", spec.initial.stretch_y)
            }
            "initial.transverse" | "initial.transverse_rate" => {
                format!("{:?}", spec.initial.transverse)
            }
            "hub.torque.law" => "bang_bang".to_owned(),
            "hub.torque.times" | "hub.torque.values" => "[0.0, 1.0, 2.0]".to_owned(),
            _ => "1".to_owned(),
        };
        let set: Setting = format!("{}={value}", k.path).parse().unwrap();
        let result = base.with_sets(std::slice::from_ref(&set)).map(|_| ());
        match k.kind {
            Kind::Input => {
                let times = k.path == "hub.torque.times" || k.path == "hub.torque.values";
                if times {
                    // The table's times and values must stay paired: the file's rules say
                    // so, not --set's.
                    let e = result.unwrap_err();
                    assert!(e.contains("must have as many entries as times"), "{e}");
                    assert!(!e.contains("can be set per run"), "{e}");
                } else {
                    result.unwrap_or_else(|e| panic!("{}: {e}", k.path));
                }
            }
            Kind::Parameter(_) => {
                let e = result.unwrap_err();
                assert!(e.contains("[parameters] runtime"), "{}: {e}", k.path);
            }
            Kind::Structural | Kind::Simulation => {
                let e = result.unwrap_err();
                assert!(
                    e.contains("not a key that can be set per run"),
                    "{}: {e}",
                    k.path
                );
                if k.kind == Kind::Simulation {
                    let flag = format!("--{}", k.name().replace('_', "-"));
                    assert!(e.contains(&flag), "{}: {e}", k.path);
                }
            }
        }
    }
    // A listed parameter is settable.
    let p = Loaded::open(&reg, "param_free_fast").unwrap();
    assert!(p.with_sets(&["hub.inertia=600".parse().unwrap()]).is_ok());
    // The list of settable keys names every input.
    let e = Loaded::open(&reg, "seed_spinup_omega10")
        .unwrap()
        .with_sets(&["order=\"zero\"".parse().unwrap()])
        .err()
        .unwrap();
    for k in KEYS.iter().filter(|k| k.kind == Kind::Input) {
        assert!(e.contains(k.path), "{}: {e}", k.path);
    }
}

#[test]
fn sweep_rows_equal_single_runs() {
    let reg = registry();
    let args = kanegen_cli::sweep::SweepArgs {
        model: vec!["seed_spinup_omega15_zero".into()],
        vary: vec!["hub.steady_rate=6:16:3".into()],
        set: vec!["hub.ramp_time=4".parse().unwrap()],
        threads: Some(2),
        integrator: Some("wilson-theta".into()),
        step: Some(1e-3),
        rtol: None,
        atol: None,
        t_end: Some(8.0),
        out: None,
        plot: None,
        metric: "residual_tip".into(),
        log_y: false,
        force: false,
    };
    let rows = kanegen_cli::sweep::run(&reg, &args, false).unwrap();
    assert_eq!(rows.len(), 3);
    let loaded = Loaded::open(&reg, "seed_spinup_omega15_zero").unwrap();
    for (row, rate) in rows.iter().zip([6.0, 11.0, 16.0]) {
        assert_eq!(row.point, vec![rate]);
        let s = loaded
            .with_sets(&[
                "hub.ramp_time=4".parse().unwrap(),
                format!("hub.steady_rate={rate:?}").parse().unwrap(),
            ])
            .unwrap();
        let opts = SimOptions {
            t_end: Some(8.0),
            integrator: Some("wilson-theta".into()),
            step: Some(1e-3),
            ..SimOptions::default()
        };
        let r = run_scene(s.model(), &opts).unwrap();
        assert_eq!(row.max_tip, r.max_tip(), "rate {rate}");
        assert_eq!(row.diverged, r.diverged(), "rate {rate}");
        assert_eq!(row.steps, r.report.stats.steps);
        assert!(
            r.report.t_reached > 1.0,
            "rate {rate}: the run must get going"
        );
        let t = r.table.column("t").unwrap();
        let tip = r.table.column("tip").unwrap();
        let residual = kanegen_cli::sweep::residual_tip(&t, &tip, 8.0);
        if r.diverged() {
            assert_eq!(row.residual_tip, None);
        } else {
            assert_eq!(row.residual_tip, Some(residual), "rate {rate}");
        }
    }
    let keys = vec!["hub.steady_rate".to_string()];
    let csv = String::from_utf8(kanegen_cli::sweep::csv(&args, &keys, &rows).unwrap()).unwrap();
    assert_eq!(
        csv.lines().next(),
        Some(
            "hub.steady_rate,max_tip,residual_tip,diverged,t_diverged,final_theta,final_omega,steps,wall_s"
        )
    );
}

/// A sweep of a `[[panel]]` model reports each panel's tip (`max_tip_<name>`,
/// `residual_tip_<name>`), equal to the `tip_<name>` columns of single runs; the two
/// identical wings at 0 and π, slewed from rest, bend alike (the C2 symmetry of the scene,
/// which the sweep does not know of), and `max_tip` stays the first panel's. A per-panel
/// metric is plottable, and one of a panel the model does not have is refused by name.
#[test]
fn sweep_reports_every_panels_tip() {
    let reg = registry();
    let args = kanegen_cli::sweep::SweepArgs {
        model: vec!["two_wings".into()],
        vary: vec!["hub.torque.magnitude=10:20:2".into()],
        set: vec!["hub.torque.switch_time=1".parse().unwrap()],
        threads: Some(2),
        integrator: None,
        step: None,
        rtol: None,
        atol: None,
        t_end: Some(4.0),
        out: None,
        plot: None,
        metric: "residual_tip_right".into(),
        log_y: false,
        force: false,
    };
    let rows = kanegen_cli::sweep::run(&reg, &args, false).unwrap();
    assert_eq!(rows.len(), 2);
    let loaded = Loaded::open(&reg, "two_wings").unwrap();
    for (row, magnitude) in rows.iter().zip([10.0, 20.0]) {
        let s = loaded
            .with_sets(&[
                "hub.torque.switch_time=1".parse().unwrap(),
                format!("hub.torque.magnitude={magnitude:?}")
                    .parse()
                    .unwrap(),
            ])
            .unwrap();
        let opts = SimOptions {
            t_end: Some(4.0),
            ..SimOptions::default()
        };
        let r = run_scene(s.model(), &opts).unwrap();
        assert!(!r.diverged());
        let t = r.table.column("t").unwrap();
        let names: Vec<&str> = row.panels.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["left", "right"]);
        for p in &row.panels {
            let tip = r.table.column(&format!("tip_{}", p.name)).unwrap();
            let max = tip.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert_eq!(p.max_tip, max, "{} at {magnitude}", p.name);
            let residual = kanegen_cli::sweep::residual_tip(&t, &tip, 4.0);
            assert_eq!(p.residual_tip, Some(residual), "{} at {magnitude}", p.name);
            assert!(max > 1e-6, "{}: the slew must bend the wing", p.name);
        }
        assert_eq!(row.max_tip, row.panels[0].max_tip);
        let (l, r) = (row.panels[0].max_tip, row.panels[1].max_tip);
        assert!((l - r).abs() <= 1e-9 * l, "mirror symmetry: {l:e} vs {r:e}");
        assert_eq!(row.metric("max_tip_right"), Some(r));
        assert_eq!(row.metric("max_tip_nose"), None);
    }
    let keys = vec!["hub.torque.magnitude".to_string()];
    let csv = String::from_utf8(kanegen_cli::sweep::csv(&args, &keys, &rows).unwrap()).unwrap();
    assert_eq!(
        csv.lines().next(),
        Some(
            "hub.torque.magnitude,max_tip,residual_tip,diverged,t_diverged,final_theta,final_omega,steps,wall_s,max_tip_left,residual_tip_left,max_tip_right,residual_tip_right"
        )
    );
    let panels = kanegen_cli::sweep::panels(&args, &keys, &rows).unwrap();
    assert_eq!(panels[0].y_label, "residual_tip_right [m]");
    let bad = kanegen_cli::sweep::SweepArgs {
        metric: "max_tip_nose".into(),
        ..args
    };
    let e = kanegen_cli::sweep::panels(&bad, &keys, &rows).unwrap_err();
    assert!(
        e.contains("--metric max_tip_nose") && e.contains("max_tip_left, residual_tip_left"),
        "{e}"
    );
}
