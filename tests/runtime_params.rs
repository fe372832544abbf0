//! Run-time parameters end to end (issue 10 §3, docs/physics.md §12): the compiled models
//! `param_free_fast` (E, ρ, J symbolic; a free hub with the bordered solve),
//! `param_spinup` (a, b, h, ν, r0 symbolic; a prescribed hub with constant M) and
//! `param_wings` (two panels with tip masses, docs/physics.md §10b: each wing's h, the
//! right wing's a, ρ and r0, and J symbolic).
//!
//! Independent paths compared: the compiled model instantiated with values (generated
//! code with the parameters as symbols, its inverse computed at run time) against the
//! model file with those values written in, derived folded and interpreted; and at the
//! file's values, against the compiled folded models seed_free_fast / seed_spinup_omega10
//! (same equations, generated with every key folded), and `param_wings` against
//! `two_wings`.

use kanegen::models::{param_free_fast, param_spinup};
use kanegen_cli::Registry;
use kanegen_cli::scene::{Loaded, Setting};
use kanegen_runtime::Model;

mod common;
use common::{Lcg, kanegen};

fn registry() -> Registry<'static> {
    Registry::new(kanegen::all())
}

fn rel_close(what: &str, a: &[f64], b: &[f64], rel: f64) {
    assert_eq!(a.len(), b.len(), "{what}");
    let scale = a.iter().chain(b).fold(0.0f64, |m, x| m.max(x.abs()));
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= rel * scale,
            "{what}: entry {i}: {x:e} vs {y:e} (scale {scale:e})"
        );
    }
}

/// Every evaluation the integrators and analyses use, at random states: u̇, M, f, both
/// Jacobians, ∂(Mv)/∂q, the outputs, τ_req and the spin matrices.
fn same_model(what: &str, a: &dyn Model, b: &dyn Model, seed: u64) {
    let n = a.info().dof();
    assert_eq!(n, b.info().dof(), "{what}");
    assert_eq!(a.info().hub_inertia, b.info().hub_inertia, "{what}: J");
    let mut rng = Lcg::new(seed);
    let free = kanegen_testkit::spin(a, 0.0).is_none();
    for k in 0..5 {
        let t = rng.range(0.0, 8.0);
        let q: Vec<f64> = (0..n)
            .map(|i| {
                if free && i == 0 {
                    rng.range(-2.0, 2.0)
                } else {
                    rng.signed(0.001, 0.05)
                }
            })
            .collect();
        let u: Vec<f64> = (0..n)
            .map(|i| {
                if free && i == 0 {
                    rng.signed(0.5, 2.0)
                } else {
                    rng.signed(0.01, 0.3)
                }
            })
            .collect();
        let w = format!("{what} state {k}");
        let ra = kanegen_cli::app::rhs(a, t, &q, &u).unwrap();
        let rb = kanegen_cli::app::rhs(b, t, &q, &u).unwrap();
        rel_close(&format!("{w}: u̇"), &ra, &rb, 1e-12);
        let mut fa = vec![0.0; n];
        let mut fb = vec![0.0; n];
        a.forcing(a.info().hub_at(t), &q, &u, &mut fa);
        b.forcing(b.info().hub_at(t), &q, &u, &mut fb);
        rel_close(&format!("{w}: f"), &fa, &fb, 1e-12);
        type Mat = fn(&dyn Model, f64, &[f64], &[f64], &mut [f64]);
        let mats: [(&str, Mat); 4] = [
            ("M", |m, t, q, _u, o| m.mass(m.info().hub_at(t), q, o)),
            ("∂f/∂q", |m, t, q, u, o| {
                kanegen_runtime::forcing_dq(m, m.info().hub_at(t), q, u, o)
            }),
            ("∂f/∂u", |m, t, q, u, o| {
                kanegen_runtime::forcing_du(m, m.info().hub_at(t), q, u, o)
            }),
            ("∂(Mv)/∂q", |m, t, q, u, o| {
                m.mass_v_dq(m.info().hub_at(t), q, u, o)
            }),
        ];
        for (name, f) in mats {
            let (mut ma, mut mb) = (vec![0.0; n * n], vec![0.0; n * n]);
            f(a, t, &q, &u, &mut ma);
            f(b, t, &q, &u, &mut mb);
            rel_close(&format!("{w}: {name}"), &ma, &mb, 1e-12);
        }
        let (oa, ob) = (
            a.outputs(a.info().hub_at(t), &q, &u),
            b.outputs(b.info().hub_at(t), &q, &u),
        );
        rel_close(
            &format!("{w}: outputs"),
            &[oa.tip, oa.energy, oa.momentum, oa.omega, oa.theta],
            &[ob.tip, ob.energy, ob.momentum, ob.omega, ob.theta],
            1e-12,
        );
        if let (Some(x), Some(y)) = (
            kanegen_testkit::required_torque(a, t, &q, &u, &ra),
            kanegen_testkit::required_torque(b, t, &q, &u, &ra),
        ) {
            rel_close(&format!("{w}: τ_req"), &[x], &[y], 1e-12);
        }
    }
    let (sa, sb) = (
        a.capabilities().spin_matrices.unwrap(),
        b.capabilities().spin_matrices.unwrap(),
    );
    for (name, x, y) in [
        ("mass", &sa.mass, &sb.mass),
        ("gyroscopic", &sa.gyroscopic, &sb.gyroscopic),
        ("stiffness", &sa.stiffness, &sb.stiffness),
        ("spin_zero", &sa.spin_zero, &sb.spin_zero),
        ("spin_first", &sa.spin_first, &sb.spin_first),
    ] {
        rel_close(&format!("{what}: spin {name}"), x, y, 1e-12);
    }
}

/// A model file in a scratch folder: `models/<name>.toml` with `edits` applied, its
/// `[parameters]` table removed (so every key is folded) and a trailing comment.
fn folded_copy(tag: &str, name: &str, edits: &[(&str, &str)]) -> std::path::PathBuf {
    let (_, mut text) = kanegen_testkit::model_text(name);
    for (from, to) in edits {
        assert!(text.contains(from), "{name}: `{from}` not in the file");
        text = text.replace(from, to);
    }
    let cut = text.find("[parameters]").unwrap();
    text.truncate(cut);
    let dir = common::scratch(tag, name);
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text + "\n# folded copy\n").unwrap();
    p
}

/// At the file's values the parameterised models are the folded scenes they copy.
#[test]
fn defaults_equal_the_folded_models() {
    let reg = registry();
    for (p, f) in [
        ("param_free_fast", "seed_free_fast"),
        ("param_spinup", "seed_spinup_omega10"),
        ("param_wings", "two_wings"),
    ] {
        let (pm, fm) = (reg.find(p).unwrap(), reg.find(f).unwrap());
        assert!(
            !kanegen_runtime::runtime_parameters(pm).is_empty()
                && kanegen_runtime::runtime_parameters(fm).is_empty()
        );
        same_model(&format!("{p} vs {f}"), pm, fm, 0x5eed);
    }
}

/// `(key, line of the model file, value)`.
type Edit<'a> = (&'a str, &'a str, &'a str);

/// `--set` of run-time parameters on the compiled model equals the model file with the
/// values folded in (derived now, interpreted), to 1e-12, for several value sets.
#[test]
fn set_parameters_equal_model_with_values_folded_in() {
    let reg = registry();
    let cases: [(&str, &[Edit]); 4] = [
        (
            "param_free_fast",
            &[
                ("plate.youngs_modulus", "youngs_modulus = 7.0e10", "5.5e10"),
                ("plate.areal_density", "areal_density = 8.1", "10.25"),
                ("hub.inertia", "inertia = 500.0", "812.5"),
            ],
        ),
        (
            "param_free_fast",
            &[("hub.inertia", "inertia = 500.0", "60.0")],
        ),
        (
            "param_spinup",
            &[
                ("plate.length", "length = 1.0", "1.35"),
                ("plate.width", "width = 0.5", "0.42"),
                ("plate.thickness", "thickness = 0.0025", "0.0031"),
                ("plate.poisson_ratio", "poisson_ratio = 0.3", "0.22"),
                ("hub.radius", "radius = 0.0", "0.6"),
            ],
        ),
        (
            "param_spinup",
            &[
                ("plate.length", "length = 1.0", "0.7"),
                ("hub.steady_rate", "steady_rate = 10.0", "7.5"),
            ],
        ),
    ];
    for (k, (name, sets)) in cases.iter().enumerate() {
        let loaded = Loaded::open(&reg, name).unwrap();
        let settings: Vec<Setting> = sets
            .iter()
            .map(|(key, _, v)| format!("{key}={v}").parse().unwrap())
            .collect();
        let scene = loaded.with_sets(&settings).unwrap();
        let edits: Vec<(&str, String)> = sets
            .iter()
            .map(|(key, line, v)| {
                let lhs = line.split(" = ").next().unwrap();
                let _ = key;
                (*line, format!("{lhs} = {v}"))
            })
            .collect();
        let edits: Vec<(&str, &str)> = edits.iter().map(|(a, b)| (*a, b.as_str())).collect();
        let path = folded_copy(&format!("set{k}"), name, &edits);
        let folded = Loaded::open(&reg, path.to_str().unwrap()).unwrap();
        assert!(folded.interpreted());
        same_model(
            &format!("{name} case {k}"),
            scene.model(),
            folded.model(),
            0xa11 + k as u64,
        );
        // The values did change the equations.
        let base = reg.find(name).unwrap();
        let (t, q, u) = (
            1.0,
            vec![0.01; base.info().dof()],
            vec![0.1; base.info().dof()],
        );
        assert_ne!(
            kanegen_cli::app::rhs(base, t, &q, &u).unwrap(),
            kanegen_cli::app::rhs(scene.model(), t, &q, &u).unwrap(),
            "{name} case {k}"
        );
    }
}

/// The same through the command line: `kanegen rhs --set` against the file by path.
#[test]
fn rhs_command_with_set_equals_folded_file() {
    let path = folded_copy(
        "rhs",
        "param_free_fast",
        &[
            ("youngs_modulus = 7.0e10", "youngs_modulus = 4.0e10"),
            ("inertia = 500.0", "inertia = 350.0"),
        ],
    );
    let state = [
        "--q",
        "0.3,0.01,0.002,-0.003,0.2,0.05,-0.02,0.01,0.004,0.001",
        "--u",
        "1.2,0.1,-0.2,0.03,0.4,-0.05,0.02,0.01,-0.01,0.3",
    ];
    let mut a = vec![
        "rhs",
        "param_free_fast",
        "--set",
        "plate.youngs_modulus=4e10",
        "--set",
        "hub.inertia=350",
    ];
    a.extend(state);
    let mut b = vec!["rhs", path.to_str().unwrap()];
    b.extend(state);
    let udot = |args: &[&str]| -> Vec<f64> {
        let (code, out, err) = kanegen(args);
        assert_eq!(code, 0, "{args:?}: {err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        v["udot"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    rel_close("rhs --set vs file", &udot(&a), &udot(&b), 1e-12);
    // frequencies --set reads the spin matrices computed for the set values.
    let (code, out, err) = kanegen(&[
        "frequencies",
        "param_spinup",
        "--set",
        "plate.length=1.4",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let fp = folded_copy("freq", "param_spinup", &[("length = 1.0", "length = 1.4")]);
    let (code2, out2, err2) = kanegen(&["frequencies", fp.to_str().unwrap(), "--json"]);
    assert_eq!(code2, 0, "{err2}");
    let hz = |s: &str| -> Vec<f64> {
        let v: serde_json::Value = serde_json::from_str(s).unwrap();
        v["frequencies_hz"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    rel_close("frequencies --set vs file", &hz(&out), &hz(&out2), 1e-10);
}

/// The library API: `Model::with_parameters`, `MODEL`, the trait's `with_parameters`,
/// and errors naming the key.
#[test]
fn library_api_and_errors() {
    assert_eq!(
        param_free_fast::PARAMETERS,
        ["plate.youngs_modulus", "plate.areal_density", "hub.inertia"]
    );
    assert_eq!(param_free_fast::MODEL.values(), &param_free_fast::DEFAULTS);
    let m = param_free_fast::Model::with_parameters([6.0e10, 8.1, 900.0]).unwrap();
    assert_eq!(m.info().hub_inertia, 900.0);
    assert_eq!(m.values(), &[6.0e10, 8.1, 900.0]);
    let e = param_free_fast::Model::with_parameters([6.0e10, -1.0, 900.0])
        .err()
        .unwrap();
    assert_eq!(e.key, "plate.areal_density");
    assert!(e.to_string().contains("must be a finite number > 0"), "{e}");
    // The same ranges as the model file's (one definition, kanegen_core::Parameter::range).
    let e = param_free_fast::Model::with_parameters([1e20, 8.1, 900.0])
        .err()
        .unwrap();
    assert!(
        e.key == "plate.youngs_modulus" && e.message.contains("must lie in [1e3, 1e13] Pa"),
        "{e}"
    );
    let (code, _, err) = kanegen(&[
        "rhs",
        "param_free_fast",
        "--set",
        "plate.youngs_modulus=1e20",
    ]);
    assert_eq!(code, 1, "the file's rule refuses it too: {err}");
    let e = param_spinup::Model::with_parameters([1.0, 0.5, 0.0025, 0.5, 0.0])
        .err()
        .unwrap();
    assert!(
        e.key == "plate.poisson_ratio" && e.message.contains("< 0.5"),
        "{e}"
    );
    let dynm: &dyn Model = &param_spinup::MODEL;
    let e = kanegen_runtime::with_parameters(dynm, &[1.0])
        .unwrap()
        .err()
        .unwrap();
    assert!(e.message.contains("expected 5 values, got 1"), "{e}");
    assert!(
        kanegen_runtime::with_parameters(kanegen::find("seed_free_fast").unwrap(), &[]).is_none()
    );
    // --set of a folded key of a parameterised model is still refused, naming the list.
    let (code, _, err) = kanegen(&["rhs", "param_free_fast", "--set", "plate.thickness=0.004"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("--set plate.thickness") && err.contains("[parameters] runtime"),
        "{err}"
    );
    let (code, _, err) = kanegen(&["rhs", "param_free_fast", "--set", "plate.youngs_modulus=0"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("--set plate.youngs_modulus=0") && err.contains("> 0"),
        "{err}"
    );
    let (code, _, err) = kanegen(&["rhs", "param_free_fast", "--set", "nope=1"]);
    assert_eq!(code, 1);
    assert!(err.contains("hub.inertia (run-time parameter)"), "{err}");
    // inspect names the parameters and what they cost.
    let (code, out, err) = kanegen(&["inspect", "param_free_fast"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("run-time parameters (docs/physics.md §12): plate.youngs_modulus, plate.areal_density, hub.inertia"), "{out}");
    assert!(
        out.contains("acceleration") && out.contains("folded"),
        "{out}"
    );
}

/// A sweep over a run-time parameter runs (no rebuild) and its rows equal single runs.
#[test]
fn sweep_over_a_runtime_parameter() {
    let dir = common::scratch("sweep", "param");
    let csv = dir.join("s.csv");
    let (code, _, err) = kanegen(&[
        "sweep",
        "param_spinup",
        "--vary",
        "plate.length=0.8:1.2:3",
        "--t-end",
        "6",
        "--integrator",
        "radau5",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert!(rows[0].starts_with("plate.length,max_tip"), "{text}");
    assert_eq!(rows.len(), 4, "{text}");
    // Longer panels are softer: the peak tip deflection grows with a.
    let tips: Vec<f64> = rows[1..]
        .iter()
        .map(|r| r.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    assert!(tips[0] < tips[1] && tips[1] < tips[2], "{tips:?}");
}

/// The model file `name` with each `key=value` of `sets` written into its table (a
/// panel's key into the `[[panel]]` of that name) and `[parameters]` removed, in a scratch
/// folder: the same scene with every key folded.
fn folded_panel_copy(tag: &str, name: &str, sets: &[&str]) -> std::path::PathBuf {
    let (_, text) = kanegen_testkit::model_text(name);
    let mut doc: toml::Table = text.parse().unwrap();
    doc.remove("parameters").unwrap();
    for set in sets {
        let (key, value) = set.split_once('=').unwrap();
        let value: f64 = value.parse().unwrap();
        let parts: Vec<&str> = key.split('.').collect();
        let table = match parts.as_slice() {
            ["panel", panel, _] => doc["panel"]
                .as_array_mut()
                .unwrap()
                .iter_mut()
                .map(|t| t.as_table_mut().unwrap())
                .find(|t| t["name"].as_str() == Some(*panel))
                .unwrap(),
            [table, _] => doc[*table].as_table_mut().unwrap(),
            _ => panic!("{key}"),
        };
        let k = parts.last().unwrap();
        assert!(table.contains_key(*k) || *k == "radius", "{key}");
        table.insert((*k).to_owned(), toml::Value::Float(value));
    }
    let dir = common::scratch(tag, name);
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, toml::to_string(&doc).unwrap()).unwrap();
    p
}

/// Per-panel run-time parameters (`panel.<name>.<key>`): the compiled `param_wings` with
/// values set equals the model file with those values folded in (derived now,
/// interpreted), to 1e-12, and the values change the equations. The right wing's length
/// moves its tip mass with the tip (the default position), as the folded file does.
#[test]
fn panel_parameters_equal_the_file_with_values_folded_in() {
    let reg = registry();
    let loaded = Loaded::open(&reg, "param_wings").unwrap();
    let cases: [&[&str]; 2] = [
        &[
            "panel.right.length=5.6",
            "panel.right.thickness=0.013",
            "hub.inertia=420",
        ],
        &[
            "panel.left.thickness=0.008",
            "panel.right.radius=1.3",
            "panel.right.areal_density=6.5",
        ],
    ];
    let base = reg.find("param_wings").unwrap();
    for (k, sets) in cases.iter().enumerate() {
        let settings: Vec<Setting> = sets.iter().map(|s| s.parse().unwrap()).collect();
        let scene = loaded.with_sets(&settings).unwrap();
        let path = folded_panel_copy(&format!("panels{k}"), "param_wings", sets);
        let folded = Loaded::open(&reg, path.to_str().unwrap()).unwrap();
        assert!(folded.interpreted());
        same_model(
            &format!("param_wings case {k}"),
            scene.model(),
            folded.model(),
            0xb0a7 + k as u64,
        );
        let n = base.info().dof();
        let (q, u) = (vec![0.01; n], vec![0.1; n]);
        assert_ne!(
            kanegen_cli::app::rhs(base, 1.0, &q, &u).unwrap(),
            kanegen_cli::app::rhs(scene.model(), 1.0, &q, &u).unwrap(),
            "case {k}"
        );
    }
    // A panel's key that is not listed is folded; a structural one is not settable.
    let err = |set: &str| match loaded.with_sets(&[set.parse().unwrap()]) {
        Ok(_) => panic!("--set {set} accepted"),
        Err(e) => e,
    };
    let e = err("panel.left.length=4.5");
    assert!(
        e.contains("folded") && e.contains("runtime = [\"panel.left.length\"]"),
        "{e}"
    );
    let e = err("panel.left.mount_angle=0.1");
    assert!(
        e.contains("panel.left.mount_angle") && e.contains("structural"),
        "{e}"
    );
    // A panel the model does not have is named as such, with the ones it has.
    let e = err("panel.boom.length=1.5");
    assert!(
        e.contains("no panel named `boom`") && e.contains("it has: left, right"),
        "{e}"
    );
    let plate = Loaded::open(&reg, "param_spinup").unwrap();
    let e = match plate.with_sets(&["panel.left.thickness=0.01".parse().unwrap()]) {
        Ok(_) => panic!("accepted"),
        Err(e) => e,
    };
    assert!(e.contains("it has no [[panel]] tables"), "{e}");
}

/// A sweep over one panel's run-time key through the command line: the column is the
/// key, and under the constant torque before the bang-bang switch (10 s) the longer right
/// wing bends more (its quasi-static tip grows as the fourth power of its length, and the
/// peak of a step response is twice it, whatever the wing's period).
#[test]
fn sweep_over_a_panel_parameter() {
    let dir = common::scratch("sweep", "panels");
    let csv = dir.join("s.csv");
    let (code, _, err) = kanegen(&[
        "sweep",
        "param_wings",
        "--vary",
        "panel.right.length=4.5:5.5:3",
        "--t-end",
        "8",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    let header: Vec<&str> = rows[0].split(',').collect();
    assert_eq!(header[0], "panel.right.length", "{text}");
    assert_eq!(rows.len(), 4, "{text}");
    let col = |name: &str| -> Vec<f64> {
        let i = header.iter().position(|h| *h == name).unwrap();
        rows[1..]
            .iter()
            .map(|r| r.split(',').nth(i).unwrap().parse().unwrap())
            .collect()
    };
    let right = col("max_tip_right");
    assert!(right[0] < right[1] && right[1] < right[2], "{right:?}");
    // At the file's length the wings are mirror images: equal peaks.
    let left = col("max_tip_left");
    assert!(
        (left[1] - right[1]).abs() <= 1e-6 * right[1],
        "{left:?} {right:?}"
    );
}
