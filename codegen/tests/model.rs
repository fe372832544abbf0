//! Model-file parsing and validation: seed files, every validation rule with its located
//! message, `check_files`, and robustness against garbage.

use std::path::{Path, PathBuf};

use kanegen_codegen::model::{
    Method, Motion, Order, check_files, load_files, parse_model, parse_model_file,
};

const FILE: &str = "models/bad_model.toml";

/// A valid prescribed-spin model. Line numbers used by the tests:
/// 1 order, 3 [hub], 4 motion, 5 steady_rate, 6 ramp_time, 8 [plate], 9 length, 10 width,
/// 11 thickness, 12 youngs_modulus, 13 poisson_ratio, 14 areal_density, 16 [modes],
/// 17 transverse, 18 stretch_x, 19 stretch_y.
const BASE: &str = r#"order = "first"

[hub]
motion = "spin_up"
steady_rate = 10.0
ramp_time = 5.0

[plate]
length = 1.0
width = 0.5
thickness = 0.0025
youngs_modulus = 7.0e10
poisson_ratio = 0.3
areal_density = 7.5

[modes]
transverse = [3, 2]
stretch_x = [2, 1]
stretch_y = [1, 1]
"#;

/// The same plate with a free hub.
fn free_base() -> String {
    with(
        BASE,
        "motion = \"spin_up\"\nsteady_rate = 10.0\nramp_time = 5.0\n",
        "motion = \"free\"\ninertia = 500.0\n",
    )
}

/// `text` with the unique occurrence of `from` replaced by `to`.
fn with(text: &str, from: &str, to: &str) -> String {
    assert_eq!(text.matches(from).count(), 1, "`{from}` must occur once");
    text.replacen(from, to, 1)
}

/// 1-based line:column just after the first occurrence of `needle`.
fn after(text: &str, needle: &str) -> String {
    let off = text
        .find(needle)
        .unwrap_or_else(|| panic!("`{needle}` not in text"));
    let end = off + needle.len();
    let before = &text[..end];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    format!("{line}:{col}")
}

/// All errors as printed.
fn errors(file: &str, text: &str) -> Vec<String> {
    match parse_model(file, text) {
        Ok(spec) => panic!("expected errors, parsed {spec:?}"),
        Err(errs) => {
            assert!(!errs.is_empty(), "Err(vec![]) returned");
            errs.iter().map(ToString::to_string).collect()
        }
    }
}

/// The single error of `text`, checked to contain `FILE:line:col: key `key`: ` and every
/// `needle`.
fn expect_one(text: &str, loc: Option<&str>, key: &str, needles: &[&str]) -> String {
    let errs = errors(FILE, text);
    assert_eq!(errs.len(), 1, "expected one error, got {errs:#?}");
    let e = errs[0].clone();
    let prefix = match loc {
        Some(l) => format!("{FILE}:{l}: key `{key}`: "),
        None => format!("{FILE}: key `{key}`: "),
    };
    assert!(
        e.starts_with(&prefix),
        "`{e}` does not start with `{prefix}`"
    );
    for n in needles {
        assert!(e.contains(n), "`{e}` does not contain `{n}`");
    }
    e
}

fn models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models")
}

fn seed_paths() -> Vec<PathBuf> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(models_dir())
        .expect("models/ exists")
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("seed_"))
        })
        .collect();
    paths.sort();
    paths
}

/// A fresh scratch directory for file-based tests.
fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("kanegen-model-test-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch dir");
    dir
}

// ----------------------------------------------------------------------------------------
// Seeds and defaults
// ----------------------------------------------------------------------------------------

#[test]
fn every_seed_file_parses() {
    let paths = seed_paths();
    let names: Vec<String> = paths
        .iter()
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    for want in [
        "seed_spinup_omega10",
        "seed_spinup_omega15",
        "seed_spinup_omega15_zero",
        "seed_free_slow",
        "seed_free_fast",
        "seed_free_fast_zero",
        "seed_free_full",
    ] {
        assert!(names.iter().any(|n| n == want), "missing seed {want}");
    }
    assert!(check_files(&paths).is_empty(), "{:#?}", check_files(&paths));
    let specs = load_files(&paths).expect("seeds valid");
    assert_eq!(specs.len(), paths.len());
    for (spec, path) in specs.iter().zip(&paths) {
        let stem = path.file_stem().unwrap().to_string_lossy();
        assert_eq!(spec.name, stem);
        assert_eq!(spec.modes.transverse, [3, 2]);
        assert_eq!(spec.modes.stretch_x, [2, 1]);
        assert_eq!(spec.modes.stretch_y, [1, 1]);
        assert_eq!(spec.initial.transverse.len(), 6);
        assert_eq!(spec.initial.stretch_x.len(), 2);
        assert_eq!(spec.initial.stretch_y_rate.len(), 1);
        assert_eq!(spec.simulation.integrator, Method::WilsonTheta);
        let order = if stem.ends_with("_zero") {
            Order::Zero
        } else if stem.ends_with("_full") {
            Order::Full
        } else {
            Order::First
        };
        assert_eq!(spec.order, order, "{stem}");
        if stem.starts_with("seed_spinup") {
            let rate = if stem.contains("omega15") { 15.0 } else { 10.0 };
            assert_eq!(
                spec.hub.motion,
                Motion::SpinUp {
                    steady_rate: rate,
                    ramp_time: 5.0
                }
            );
            assert_eq!(spec.plate.length, 1.0);
            assert_eq!(spec.plate.width, 0.5);
            assert_eq!(spec.plate.thickness, 0.0025);
            assert_eq!(spec.plate.youngs_modulus, 7.0e10);
            assert_eq!(spec.plate.poisson_ratio, 0.3);
            assert_eq!(spec.plate.areal_density, 7.5);
            assert_eq!(spec.simulation.step, 1e-4);
            assert_eq!(spec.simulation.t_end, 20.0);
            assert!(spec.initial.transverse.iter().all(|&q| q == 0.0));
        } else {
            assert_eq!(spec.hub.motion, Motion::Free);
            assert_eq!(spec.hub.inertia, 500.0);
            assert_eq!(spec.plate.length, 4.0);
            assert_eq!(spec.plate.width, 1.5);
            assert_eq!(spec.plate.thickness, 0.003);
            assert_eq!(spec.plate.areal_density, 8.1);
            assert_eq!(spec.plate.youngs_modulus, 7.0e10);
            assert_eq!(spec.plate.poisson_ratio, 0.3);
            let omega = if stem.starts_with("seed_free_slow") {
                0.02
            } else {
                1.6
            };
            assert_eq!(spec.initial.omega, omega);
            assert_eq!(spec.initial.transverse, vec![0.25, 0.0, 0.0, 0.0, 0.0, 0.0]);
            assert_eq!(spec.simulation.step, 1e-3);
        }
        // parse_model_file agrees
        assert_eq!(&parse_model_file(path).expect("valid"), spec);
    }
}

#[test]
fn defaults() {
    let spec = parse_model("models/base_model.toml", BASE).expect("base is valid");
    assert_eq!(spec.name, "base_model");
    assert_eq!(spec.hub.inertia, 0.0);
    assert_eq!(spec.hub.radius, 0.0);
    assert_eq!(spec.initial.omega, 0.0);
    assert_eq!(spec.initial.theta, 0.0);
    assert_eq!(spec.initial.transverse, vec![0.0; 6]);
    assert_eq!(spec.initial.transverse_rate, vec![0.0; 6]);
    assert_eq!(spec.initial.stretch_x, vec![0.0; 2]);
    assert_eq!(spec.initial.stretch_x_rate, vec![0.0; 2]);
    assert_eq!(spec.initial.stretch_y, vec![0.0; 1]);
    assert_eq!(spec.initial.stretch_y_rate, vec![0.0; 1]);
    assert_eq!(spec.simulation.t_end, 10.0);
    assert_eq!(spec.simulation.integrator, Method::WilsonTheta);
    assert_eq!(spec.simulation.step, 1e-4);
    assert_eq!(spec.simulation.rtol, 1e-8);
    assert_eq!(spec.simulation.atol, 1e-10);

    // Families default to absent.
    let only_transverse = with(BASE, "stretch_x = [2, 1]\nstretch_y = [1, 1]\n", "");
    let spec = parse_model(FILE, &only_transverse).expect("valid");
    assert_eq!(spec.modes.stretch_x, [0, 0]);
    assert_eq!(spec.modes.stretch_y, [0, 0]);
    assert!(spec.initial.stretch_x.is_empty());
    // A zero count in either index makes a family absent.
    let spec = parse_model(
        FILE,
        &with(BASE, "stretch_x = [2, 1]", "stretch_x = [0, 2]"),
    )
    .expect("valid");
    assert_eq!(spec.modes.stretch_x, [0, 2]);
    assert!(spec.initial.stretch_x.is_empty());
}

#[test]
fn default_name_from_stem() {
    let spec = parse_model("models/seed_free_fast.toml", BASE).expect("valid");
    assert_eq!(spec.name, "seed_free_fast");
    let spec = parse_model("seed_x2", BASE).expect("valid");
    assert_eq!(spec.name, "seed_x2");
    let spec =
        parse_model("models/other.toml", &format!("name = \"given\"\n{BASE}")).expect("valid");
    assert_eq!(spec.name, "given");

    // An invalid stem is an error naming the stem, with no location.
    let errs = errors("models/Seed-Free.toml", BASE);
    assert_eq!(errs.len(), 1, "{errs:#?}");
    let e = &errs[0];
    assert!(e.starts_with("models/Seed-Free.toml: key `name`: "), "{e}");
    for n in [
        "\"Seed-Free\"",
        "[a-z][a-z0-9_]*",
        "Rust module name",
        "name = ",
    ] {
        assert!(e.contains(n), "`{e}` lacks `{n}`");
    }
    let errs = errors("models/mod.toml", BASE);
    assert!(errs[0].contains("Rust keyword"), "{errs:?}");
}

#[test]
fn free_hub_and_optional_fields() {
    let text = free_base()
        + "[initial]\nomega = 0.02\ntheta = 1\ntransverse = [0.25, 0, 0, 0, 0, 0]\n\
           transverse_rate = [0, 0, 0, 0, 0, 1e-3]\nstretch_x = [1e-6, 2e-6]\n\
           stretch_x_rate = [0.0, 0.0]\nstretch_y = [3e-6]\nstretch_y_rate = [0.0]\n\
           [simulation]\nt_end = 100\nintegrator = \"rk4\"\nstep = 1e-3\nrtol = 1e-6\natol = 1e-9\n";
    let spec = parse_model("models/free.toml", &text).expect("valid");
    assert_eq!(spec.hub.motion, Motion::Free);
    assert_eq!(spec.hub.inertia, 500.0);
    assert_eq!(spec.initial.omega, 0.02);
    assert_eq!(spec.initial.theta, 1.0);
    assert_eq!(spec.initial.transverse[0], 0.25);
    assert_eq!(spec.initial.transverse_rate[5], 1e-3);
    assert_eq!(spec.initial.stretch_x, vec![1e-6, 2e-6]);
    assert_eq!(spec.initial.stretch_y, vec![3e-6]);
    assert_eq!(spec.simulation.t_end, 100.0);
    assert_eq!(spec.simulation.integrator, Method::Rk4);
    assert_eq!(spec.simulation.rtol, 1e-6);
    assert_eq!(spec.simulation.atol, 1e-9);

    // Every integrator name is accepted.
    for name in Method::NAMES {
        let t = format!("{BASE}[simulation]\nintegrator = \"{name}\"\n");
        assert_eq!(
            parse_model(FILE, &t)
                .expect("valid")
                .simulation
                .integrator
                .as_str(),
            *name
        );
    }
    // Integers stand for floats, underscores and inline tables / dotted keys are TOML.
    let t = with(
        BASE,
        "youngs_modulus = 7.0e10",
        "youngs_modulus = 70_000_000_000",
    );
    assert_eq!(
        parse_model(FILE, &t).expect("valid").plate.youngs_modulus,
        7.0e10
    );
    let t = with(
        BASE,
        "[hub]\nmotion = \"spin_up\"\nsteady_rate = 10.0\nramp_time = 5.0\n",
        "hub = { motion = \"spin_up\", steady_rate = 10, ramp_time = 5 }\n",
    );
    assert!(parse_model(FILE, &t).is_ok());
    let t = with(
        BASE,
        "[hub]\nmotion = \"spin_up\"\nsteady_rate = 10.0\nramp_time = 5.0\n",
        "hub.motion = \"spin_up\"\nhub.steady_rate = 10\nhub.ramp_time = 5\nhub.radius = 0.25\n",
    );
    assert_eq!(parse_model(FILE, &t).expect("valid").hub.radius, 0.25);
    // CRLF line endings.
    let t = BASE.replace('\n', "\r\n");
    assert!(parse_model(FILE, &t).is_ok());
    // Boundary values.
    let t = with(BASE, "poisson_ratio = 0.3", "poisson_ratio = 0.0");
    assert!(parse_model(FILE, &t).is_ok());
    let t = with(BASE, "poisson_ratio = 0.3", "poisson_ratio = 0.4999");
    assert!(parse_model(FILE, &t).is_ok());
    // The largest counts accepted are the measured limits (README "Limits"); beyond them
    // see `mode_counts_beyond_the_measured_limits_are_refused_with_the_limit`.
    let t = with(BASE, "transverse = [3, 2]", "transverse = [10, 10]");
    assert_eq!(
        parse_model(FILE, &t)
            .expect("valid")
            .initial
            .transverse
            .len(),
        100
    );
    let t = with(BASE, "stretch_x = [2, 1]", "stretch_x = [20, 2]");
    assert!(parse_model(FILE, &t).is_ok());
}

// ----------------------------------------------------------------------------------------
// Display format, syntax errors, unknown keys, types
// ----------------------------------------------------------------------------------------

#[test]
fn exact_message_format() {
    let text = format!("name = \"x\"\n{}", with(BASE, "0.0025", "-0.001"));
    let errs = errors("models/x.toml", &text);
    assert_eq!(
        errs,
        vec![
            "models/x.toml:12:13: key `plate.thickness`: must be a finite number > 0 (m), got -0.001"
        ]
    );
}

#[test]
fn syntax_error_location() {
    let text = "order = \"first\"\n[hub\nmotion = \"free\"\n";
    let errs = errors(FILE, text);
    assert!(
        errs[0].starts_with(&format!("{FILE}:2:5: TOML syntax error")),
        "{errs:?}"
    );
    assert!(errs[0].contains("expected `]`"), "{errs:?}");

    let text = with(BASE, "width = 0.5", "width = 0.5 0.6");
    let errs = errors(FILE, &text);
    assert!(
        errs[0].starts_with(&format!(
            "{FILE}:{}: TOML syntax error",
            after(&text, "width = ")
        )),
        "{errs:?}"
    );
    let text = with(BASE, "length = 1.0", "length = 1.0.0");
    let errs = errors(FILE, &text);
    assert!(
        errs[0].starts_with(&format!("{FILE}:9:13: TOML syntax error")),
        "{errs:?}"
    );

    // Duplicate key.
    let text = with(BASE, "width = 0.5", "width = 0.5\nwidth = 0.6");
    let errs = errors(FILE, &text);
    assert!(
        errs[0].starts_with(&format!("{FILE}:11:1: TOML syntax error")),
        "{errs:?}"
    );
    assert!(errs[0].contains("duplicate key"), "{errs:?}");

    // Unterminated string at the very end.
    let errs = errors(FILE, "name = \"abc");
    assert!(errs[0].starts_with(&format!("{FILE}:1:")), "{errs:?}");
}

#[test]
fn unknown_keys() {
    let text = with(BASE, "width = 0.5", "widht = 0.5\nwidth = 0.5");
    let e = expect_one(
        &text,
        Some("10:1"),
        "plate.widht",
        &[
            "unknown key",
            "did you mean `width`",
            "length, width, thickness, youngs_modulus, poisson_ratio, areal_density",
        ],
    );
    assert!(e.contains("in [plate]"), "{e}");

    let text = format!("colour = \"red\"\n{BASE}");
    expect_one(
        &text,
        Some("1:1"),
        "colour",
        &[
            "unknown key",
            "at the top level",
            "name, order, hub, plate, modes, initial, simulation, damping",
        ],
    );

    let text = format!("{BASE}[initial]\nomegaa = 1\n");
    expect_one(
        &text,
        Some("21:1"),
        "initial.omegaa",
        &["did you mean `omega`", "transverse_rate"],
    );

    let text = format!("{BASE}[simulation]\nsolver = \"rk4\"\n");
    expect_one(
        &text,
        Some("21:1"),
        "simulation.solver",
        &["t_end, integrator, step, rtol, atol"],
    );

    let text = with(BASE, "ramp_time = 5.0", "ramp_time = 5.0\nmotor = 1");
    expect_one(
        &text,
        Some("7:1"),
        "hub.motor",
        &[
            "unknown key",
            "motion, inertia, radius, steady_rate, ramp_time, torque",
        ],
    );

    // `torque` is a key of [hub] since the torque laws (docs/physics.md §10): a table.
    let text = with(BASE, "ramp_time = 5.0", "ramp_time = 5.0\ntorque = 1");
    expect_one(
        &text,
        Some("7:10"),
        "hub.torque",
        &[
            "expected a table [hub.torque]",
            "law, magnitude, switch_time",
        ],
    );

    let text = with(
        BASE,
        "stretch_y = [1, 1]",
        "stretch_y = [1, 1]\nstretch_z = [1, 1]",
    );
    expect_one(
        &text,
        Some("20:1"),
        "modes.stretch_z",
        &["transverse, stretch_x, stretch_y"],
    );
}

#[test]
fn wrong_types() {
    let text = with(BASE, "length = 1.0", "length = \"1.0\"");
    expect_one(
        &text,
        Some("9:10"),
        "plate.length",
        &["expected a number", "got a string", "> 0 (m)"],
    );
    let text = with(BASE, "length = 1.0", "length = true");
    expect_one(
        &text,
        Some("9:10"),
        "plate.length",
        &["expected a number", "got a boolean"],
    );
    let text = with(BASE, "length = 1.0", "length = 1979-05-27");
    expect_one(
        &text,
        Some("9:10"),
        "plate.length",
        &["expected a number", "got a datetime"],
    );
    let text = with(BASE, "order = \"first\"", "order = 1");
    expect_one(
        &text,
        Some("1:9"),
        "order",
        &["expected a string", "\"zero\", \"first\", \"full\""],
    );
    let text = with(BASE, "motion = \"spin_up\"", "motion = [\"spin_up\"]");
    expect_one(
        &text,
        Some("4:10"),
        "hub.motion",
        &["expected a string", "got an array"],
    );
    let text = with(BASE, "transverse = [3, 2]", "transverse = 6");
    expect_one(
        &text,
        Some("17:14"),
        "modes.transverse",
        &["expected an array", "got an integer", "[nx, ny]"],
    );
    let text = with(BASE, "transverse = [3, 2]", "transverse = [3.0, 2]");
    expect_one(
        &text,
        Some("17:15"),
        "modes.transverse[0]",
        &["expected an integer", "got a float"],
    );
    let text = format!("name = 7\n{BASE}");
    expect_one(
        &text,
        Some("1:8"),
        "name",
        &["expected a string", "[a-z][a-z0-9_]*"],
    );
    let text = format!("simulation = 3\n{BASE}");
    expect_one(
        &text,
        Some("1:14"),
        "simulation",
        &["expected a table [simulation]", "t_end"],
    );
    let text = with(BASE, "[plate]", "[[plate]]");
    let errs = errors(FILE, &text);
    assert!(
        errs.iter().any(|e| e.starts_with(&format!(
            "{FILE}:8:1: key `plate`: wrong type: expected a table"
        ))),
        "{errs:#?}"
    );
    let text = format!("{BASE}[initial]\ntransverse = 0.25\n");
    expect_one(
        &text,
        Some("21:14"),
        "initial.transverse",
        &["expected an array of 6 numbers", "got a float"],
    );
    let text = format!("{BASE}[initial]\ntransverse = [0.25, \"0\", 0, 0, 0, 0]\n");
    expect_one(
        &text,
        Some("21:21"),
        "initial.transverse[1]",
        &["expected a number", "got a string"],
    );
}

#[test]
fn columns_count_characters_not_bytes() {
    let text = with(
        BASE,
        "[hub]\nmotion = \"spin_up\"\nsteady_rate = 10.0\nramp_time = 5.0\n",
        "hub = { \"ü\" = 1, motion = \"free\", inertia = -1 }\n",
    );
    let errs = errors(FILE, &text);
    assert_eq!(errs.len(), 2, "{errs:#?}");
    assert!(
        errs[0].starts_with(&format!("{FILE}:3:9: key `hub.ü`: unknown key")),
        "{errs:#?}"
    );
    assert!(
        errs[1].starts_with(&format!(
            "{FILE}:3:45: key `hub.inertia`: must be a finite number >= 0 (kg m^2), got -1"
        )),
        "{errs:#?}"
    );
}

// ----------------------------------------------------------------------------------------
// Value rules
// ----------------------------------------------------------------------------------------

#[test]
fn name_rules() {
    let text = format!("name = \"9lives\"\n{BASE}");
    expect_one(
        &text,
        Some("1:8"),
        "name",
        &[
            "must match [a-z][a-z0-9_]*",
            "at most 64 characters",
            "Rust module name",
            "got \"9lives\"",
        ],
    );
    for bad in ["Upper", "with-dash", "", "_x", "a b", "ünï"] {
        let text = format!("name = \"{bad}\"\n{BASE}");
        expect_one(&text, Some("1:8"), "name", &["[a-z][a-z0-9_]*"]);
    }
    let long = "a".repeat(65);
    let text = format!("name = \"{long}\"\n{BASE}");
    expect_one(&text, Some("1:8"), "name", &["at most 64 characters"]);
    let ok = "a".repeat(64);
    assert!(parse_model(FILE, &format!("name = \"{ok}\"\n{BASE}")).is_ok());
    let text = format!("name = \"struct\"\n{BASE}");
    expect_one(&text, Some("1:8"), "name", &["Rust keyword"]);
}

#[test]
fn order_and_motion_choices() {
    let text = with(BASE, "order = \"first\"", "order = \"second\"");
    expect_one(
        &text,
        Some("1:9"),
        "order",
        &[
            "must be one of \"zero\", \"first\", \"full\"",
            "got \"second\"",
        ],
    );
    let text = with(BASE, "order = \"first\"\n", "");
    expect_one(
        &text,
        None,
        "order",
        &["missing required key", "\"zero\", \"first\", \"full\""],
    );

    let text = with(BASE, "motion = \"spin_up\"", "motion = \"spinup\"");
    expect_one(
        &text,
        Some("4:10"),
        "hub.motion",
        &["\"spin_up\", \"free\"", "got \"spinup\""],
    );
    let text = with(BASE, "motion = \"spin_up\"\n", "");
    expect_one(
        &text,
        Some("3:1"),
        "hub.motion",
        &["missing required key in [hub]", "\"spin_up\", \"free\""],
    );
}

#[test]
fn missing_tables() {
    for (table, key_list) in [
        ("plate", "length, width, thickness"),
        ("hub", "motion, inertia"),
    ] {
        let start = BASE.find(&format!("[{table}]")).unwrap();
        let end = BASE[start..]
            .find("\n\n")
            .map_or(BASE.len(), |e| start + e + 2);
        let text = format!("{}{}", &BASE[..start], &BASE[end..]);
        expect_one(
            &text,
            None,
            table,
            &[&format!("missing required table [{table}]"), key_list],
        );
    }
    let start = BASE.find("[modes]").unwrap();
    let text = &BASE[..start];
    expect_one(
        text,
        None,
        "modes",
        &["missing table [modes]", "at least one mode family"],
    );
}

#[test]
fn plate_rules() {
    let cases = [
        ("length = 1.0", "length", "m"),
        ("width = 0.5", "width", "m"),
        ("thickness = 0.0025", "thickness", "m"),
        ("youngs_modulus = 7.0e10", "youngs_modulus", "Pa"),
        ("areal_density = 7.5", "areal_density", "kg/m^2"),
    ];
    for (line, key, unit) in cases {
        for bad in ["0.0", "-1", "nan", "inf", "-inf", "0"] {
            let text = with(BASE, line, &format!("{key} = {bad}"));
            expect_one(
                &text,
                Some(&after(&text, &format!("\n{key} = "))),
                &format!("plate.{key}"),
                &[&format!("must be a finite number > 0 ({unit}), got {bad}")],
            );
        }
        // Missing: located at the [plate] header.
        let text = with(BASE, &format!("{line}\n"), "");
        expect_one(
            &text,
            Some("8:1"),
            &format!("plate.{key}"),
            &["missing required key in [plate]", &format!("> 0 ({unit})")],
        );
    }
    for bad in ["0.5", "-0.1", "0.7", "nan"] {
        let text = with(
            BASE,
            "poisson_ratio = 0.3",
            &format!("poisson_ratio = {bad}"),
        );
        expect_one(
            &text,
            Some("13:17"),
            "plate.poisson_ratio",
            &[&format!(
                "must be a finite number >= 0 and < 0.5, got {bad}"
            )],
        );
    }
}

#[test]
fn hub_rules() {
    let free = free_base();
    for (key, unit) in [("inertia", "kg m^2"), ("radius", "m")] {
        for bad in ["-1.0", "nan", "-inf"] {
            let text = with(&free, "inertia = 500.0", &format!("{key} = {bad}"));
            expect_one(
                &text,
                Some(&format!("5:{}", key.len() + 4)),
                &format!("hub.{key}"),
                &[&format!("must be a finite number >= 0 ({unit}), got {bad}")],
            );
        }
    }
    // spin_up: steady_rate and ramp_time required, > 0.
    for (line, key, unit) in [
        ("steady_rate = 10.0", "steady_rate", "rad/s"),
        ("ramp_time = 5.0", "ramp_time", "s"),
    ] {
        let text = with(BASE, &format!("{line}\n"), "");
        expect_one(
            &text,
            Some("3:1"),
            &format!("hub.{key}"),
            &["missing required key in [hub]", &format!("> 0 ({unit})")],
        );
        for bad in ["0", "-2.5", "nan"] {
            let text = with(BASE, line, &format!("{key} = {bad}"));
            expect_one(
                &text,
                Some(&after(&text, &format!("\n{key} = "))),
                &format!("hub.{key}"),
                &[&format!("must be a finite number > 0 ({unit}), got {bad}")],
            );
        }
    }
    // free: steady_rate / ramp_time are errors.
    let text = with(
        &free,
        "inertia = 500.0",
        "inertia = 500.0\nsteady_rate = 10.0\nramp_time = 2",
    );
    let errs = errors(FILE, &text);
    assert_eq!(
        errs,
        vec![
            format!(
                "{FILE}:6:15: key `hub.steady_rate`: only for motion = \"spin_up\" (the prescribed spin-up law); remove it for motion = \"free\""
            ),
            format!(
                "{FILE}:7:13: key `hub.ramp_time`: only for motion = \"spin_up\" (the prescribed spin-up law); remove it for motion = \"free\""
            ),
        ]
    );
}

#[test]
fn initial_hub_state_only_for_free_hub() {
    let text = format!("{BASE}[initial]\nomega = 0.02\n");
    expect_one(
        &text,
        Some("21:9"),
        "initial.omega",
        &["only for motion = \"free\""],
    );
    let text = format!("{BASE}[initial]\ntheta = 0.0\n");
    expect_one(
        &text,
        Some("21:9"),
        "initial.theta",
        &["only for motion = \"free\""],
    );
    let text = format!("{}[initial]\nomega = nan\n", free_base());
    expect_one(
        &text,
        Some("20:9"),
        "initial.omega",
        &["must be a finite number (rad/s), got nan"],
    );
    let text = format!("{}[initial]\ntheta = inf\n", free_base());
    expect_one(
        &text,
        Some("20:9"),
        "initial.theta",
        &["must be a finite number (rad), got inf"],
    );
}

#[test]
fn mode_count_rules() {
    let t = |from: &str, to: &str| with(BASE, from, to);
    let text = t("transverse = [3, 2]", "transverse = [201, 2]");
    expect_one(
        &text,
        Some("17:15"),
        "modes.transverse[0]",
        &["nx must be an integer in 0..=200, got 201"],
    );
    let text = t("transverse = [3, 2]", "transverse = [3, 201]");
    expect_one(
        &text,
        Some("17:18"),
        "modes.transverse[1]",
        &["ny must be an integer in 0..=200, got 201"],
    );
    let text = t("transverse = [3, 2]", "transverse = [-1, 2]");
    expect_one(
        &text,
        Some("17:15"),
        "modes.transverse[0]",
        &["0..=200", "got -1"],
    );
    let text = t(
        "transverse = [3, 2]",
        "transverse = [99999999999999999999999, 2]",
    );
    let errs = errors(FILE, &text);
    assert!(errs[0].contains(&format!("{FILE}:17:15:")), "{errs:?}");
    for fam in ["stretch_x", "stretch_y"] {
        let line = if fam == "stretch_x" {
            "stretch_x = [2, 1]"
        } else {
            "stretch_y = [1, 1]"
        };
        let row = if fam == "stretch_x" { 18 } else { 19 };
        let text = t(line, &format!("{fam} = [1, 3]"));
        expect_one(
            &text,
            Some(&format!("{row}:17")),
            &format!("modes.{fam}[1]"),
            &["ny must be an integer in 0..=2", "G_1, G_2 only", "got 3"],
        );
        let text = t(line, &format!("{fam} = [201, 1]"));
        expect_one(
            &text,
            Some(&format!("{row}:14")),
            &format!("modes.{fam}[0]"),
            &["0..=200", "got 201"],
        );
    }
    let text = t("transverse = [3, 2]", "transverse = [3]");
    expect_one(
        &text,
        Some("17:14"),
        "modes.transverse",
        &["must be [nx, ny]", "got 1 entries"],
    );
    let text = t("transverse = [3, 2]", "transverse = [3, 2, 1]");
    expect_one(&text, Some("17:14"), "modes.transverse", &["got 3 entries"]);
    // All families absent.
    let text = t(
        "transverse = [3, 2]\nstretch_x = [2, 1]\nstretch_y = [1, 1]\n",
        "transverse = [0, 2]\nstretch_x = [3, 0]\n",
    );
    expect_one(
        &text,
        Some("16:1"),
        "modes",
        &["every mode family is absent", "nx > 0 and ny > 0"],
    );
    let text = t(
        "transverse = [3, 2]\nstretch_x = [2, 1]\nstretch_y = [1, 1]\n",
        "",
    );
    expect_one(
        &text,
        Some("16:1"),
        "modes",
        &["every mode family is absent"],
    );
}

#[test]
fn initial_vector_rules() {
    let text = format!("{BASE}[initial]\ntransverse = [0.25]\n");
    expect_one(
        &text,
        Some("21:14"),
        "initial.transverse",
        &[
            "must have exactly 6 entries",
            "one per transverse mode",
            "nx*ny = 3*2",
            "got 1",
        ],
    );
    let text = format!("{BASE}[initial]\nstretch_x_rate = [0, 0, 0]\n");
    expect_one(
        &text,
        Some("21:18"),
        "initial.stretch_x_rate",
        &["exactly 2 entries", "nx*ny = 2*1", "got 3"],
    );
    let text = format!("{BASE}[initial]\nstretch_y = []\n");
    expect_one(
        &text,
        Some("21:13"),
        "initial.stretch_y",
        &["exactly 1 entries", "got 0"],
    );
    // Absent family.
    let text = format!(
        "{}[initial]\nstretch_y_rate = [0.0]\n",
        with(BASE, "stretch_y = [1, 1]", "stretch_y = [0, 1]")
    );
    expect_one(
        &text,
        Some("21:18"),
        "initial.stretch_y_rate",
        &["exactly 0 entries", "stretch_y family is absent", "got 1"],
    );
    let text = format!(
        "{}[initial]\nstretch_y = [0.0]\n",
        with(BASE, "stretch_y = [1, 1]\n", "")
    );
    expect_one(
        &text,
        Some("20:13"),
        "initial.stretch_y",
        &["exactly 0 entries", "absent"],
    );
    // Non-finite entries.
    let text = format!("{BASE}[initial]\ntransverse_rate = [0, 0, 0, nan, 0, 0]\n");
    expect_one(
        &text,
        Some("21:29"),
        "initial.transverse_rate[3]",
        &["must be a finite number (m/s), got nan"],
    );
    // Length still checked when another family is invalid.
    let text = format!(
        "{}[initial]\ntransverse = [1.0]\n",
        with(BASE, "stretch_x = [2, 1]", "stretch_x = [2, 9]")
    );
    let errs = errors(FILE, &text);
    assert_eq!(errs.len(), 2, "{errs:#?}");
    assert!(
        errs[1].starts_with(&format!(
            "{FILE}:21:14: key `initial.transverse`: must have exactly 6"
        )),
        "{errs:#?}"
    );
}

#[test]
fn simulation_rules() {
    for (key, unit) in [
        ("t_end", " (s)"),
        ("step", " (s)"),
        ("rtol", ""),
        ("atol", ""),
    ] {
        for bad in ["0", "-1e-3", "nan", "inf"] {
            let text = format!("{BASE}[simulation]\n{key} = {bad}\n");
            expect_one(
                &text,
                Some(&format!("21:{}", key.len() + 4)),
                &format!("simulation.{key}"),
                &[&format!("must be a finite number > 0{unit}, got {bad}")],
            );
        }
    }
    let text = format!("{BASE}[simulation]\nintegrator = \"euler\"\n");
    let e = expect_one(
        &text,
        Some("21:14"),
        "simulation.integrator",
        &["got \"euler\""],
    );
    for name in Method::NAMES {
        assert!(e.contains(&format!("\"{name}\"")), "{e}");
    }
}

#[test]
fn all_errors_collected_in_file_order() {
    let text = format!(
        "{}[initial]\ntransverse = [1]\nomega = 3\n[simulation]\nintegrator = \"x\"\nbogus = 1\n",
        with(
            &with(
                &with(BASE, "length = 1.0", "length = -1"),
                "thickness = 0.0025",
                "thickness = \"thin\""
            ),
            "stretch_x = [2, 1]",
            "stretch_x = [2, 5]"
        )
    );
    let errs = parse_model(FILE, &text).unwrap_err();
    let locs: Vec<(usize, usize)> = errs.iter().map(|e| e.location.unwrap()).collect();
    assert_eq!(
        locs,
        vec![
            (9, 10),
            (11, 13),
            (18, 17),
            (21, 14),
            (22, 9),
            (24, 14),
            (25, 1)
        ],
        "{errs:#?}"
    );
    let keys: Vec<&str> = errs.iter().map(|e| e.key.as_deref().unwrap()).collect();
    assert_eq!(
        keys,
        [
            "plate.length",
            "plate.thickness",
            "modes.stretch_x[1]",
            "initial.transverse",
            "initial.omega",
            "simulation.integrator",
            "simulation.bogus"
        ]
    );
    assert!(errs.iter().all(|e| e.file == FILE));
}

// ----------------------------------------------------------------------------------------
// Files
// ----------------------------------------------------------------------------------------

#[test]
fn check_files_io_utf8_and_duplicates() {
    let dir = scratch("files");
    let missing = dir.join("does_not_exist.toml");
    let errs = check_files(std::slice::from_ref(&missing));
    assert_eq!(errs.len(), 1);
    let e = errs[0].to_string();
    assert!(
        e.starts_with(&format!(
            "{}: cannot read the model file",
            missing.display()
        )),
        "{e}"
    );

    let bin = dir.join("binary.toml");
    std::fs::write(&bin, b"order = \"first\"\nname = \"a\xffb\"\n").unwrap();
    let errs = check_files(std::slice::from_ref(&bin));
    assert_eq!(errs.len(), 1);
    let e = errs[0].to_string();
    assert!(
        e.starts_with(&format!("{}:2:10: not valid UTF-8", bin.display())),
        "{e}"
    );

    // Same explicit name in two files.
    let a = dir.join("first.toml");
    let b = dir.join("second.toml");
    std::fs::write(&a, format!("name = \"shared\"\n{BASE}")).unwrap();
    std::fs::write(&b, format!("name = \"shared\"\n{BASE}")).unwrap();
    let errs = check_files(&[a.clone(), b.clone()]);
    assert_eq!(errs.len(), 1, "{errs:#?}");
    let e = errs[0].to_string();
    assert!(
        e.starts_with(&format!(
            "{}:1:8: key `name`: duplicate model name \"shared\"",
            b.display()
        )),
        "{e}"
    );
    assert!(e.contains(&format!("{}:1:8", a.display())), "{e}");

    // Same name through an explicit name and another file's stem.
    let c = dir.join("shared.toml");
    std::fs::write(&c, BASE).unwrap();
    let errs = check_files(&[a.clone(), c.clone()]);
    assert_eq!(errs.len(), 1, "{errs:#?}");
    let e = errs[0].to_string();
    assert!(
        e.starts_with(&format!(
            "{}: key `name`: duplicate model name \"shared\"",
            c.display()
        )),
        "{e}"
    );
    assert!(e.contains(&a.display().to_string()), "{e}");

    // Errors of several files, in order; valid files contribute nothing.
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, with(BASE, "width = 0.5", "width = 0")).unwrap();
    let errs = check_files(&[missing.clone(), a.clone(), bad.clone()]);
    assert_eq!(errs.len(), 2, "{errs:#?}");
    assert_eq!(errs[0].file, missing.display().to_string());
    assert_eq!(errs[1].file, bad.display().to_string());
    assert_eq!(errs[1].location, Some((10, 9)));
    assert!(check_files(&[a.clone(), c.clone()]).len() == 1);
    assert!(check_files(&[]).is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}

// ----------------------------------------------------------------------------------------
// Robustness
// ----------------------------------------------------------------------------------------

/// xorshift64*, deterministic.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

#[test]
fn empty_and_garbage_inputs_return_errors() {
    for text in [
        "",
        " ",
        "\n\n",
        "#",
        "\u{feff}",
        "\0",
        "[",
        "]",
        "=",
        "[[]]",
        "a.b.c.d = 1",
    ] {
        let errs = parse_model(FILE, text).unwrap_err();
        assert!(!errs.is_empty());
        assert!(errs.iter().all(|e| e.file == FILE));
    }
    let deep = "x = ".to_owned() + &"[".repeat(10_000);
    assert!(parse_model(FILE, &deep).is_err());
    let deep = "[".to_owned() + &"a.".repeat(10_000) + "b]";
    assert!(parse_model(FILE, &deep).is_err());

    // Random printable and control characters, and random TOML-ish tokens.
    let tokens = [
        "[",
        "]",
        "[[",
        "]]",
        "{",
        "}",
        "=",
        ",",
        ".",
        "\"",
        "'",
        "\n",
        " ",
        "#",
        "0",
        "-1",
        "1e400",
        "nan",
        "inf",
        "true",
        "0x1F",
        "1979-05-27",
        "hub",
        "plate",
        "modes",
        "initial",
        "order",
        "motion",
        "transverse",
        "stretch_x",
        "\"free\"",
        "\"spin_up\"",
        "\"first\"",
        "ü",
        "\\",
        "\r",
        "\t",
        "\u{0}",
        "\"\"\"",
        "'''",
        "_",
    ];
    let mut rng = Rng(0x1234_5678_9abc_def1);
    for _ in 0..3000 {
        let n = rng.below(60);
        let mut s = String::new();
        for _ in 0..n {
            if rng.below(3) == 0 {
                s.push(char::from_u32(rng.below(0x2FF) as u32).unwrap_or('?'));
            } else {
                s.push_str(tokens[rng.below(tokens.len())]);
            }
        }
        if let Err(errs) = parse_model("models/garbage.toml", &s) {
            assert!(!errs.is_empty());
            for e in &errs {
                let _ = e.to_string();
                if let Some((l, c)) = e.location {
                    assert!(l >= 1 && c >= 1, "{e}");
                    assert!(l <= s.split('\n').count(), "{e} for {s:?}");
                }
            }
        }
    }
}

#[test]
fn mutated_seed_files_never_panic() {
    let mut rng = Rng(0xdead_beef_cafe_f00d);
    for path in seed_paths() {
        let text = std::fs::read_to_string(&path).unwrap();
        // Every prefix.
        for (i, _) in text.char_indices() {
            let _ = parse_model("models/prefix.toml", &text[..i]);
        }
        // Random single-character edits.
        let chars: Vec<char> = text.chars().collect();
        let alphabet: Vec<char> = "[]{}=,.\"'#\n -0123456789eE_xnaif+tz".chars().collect();
        for _ in 0..300 {
            let mut c = chars.clone();
            for _ in 0..1 + rng.below(3) {
                let at = rng.below(c.len());
                match rng.below(3) {
                    0 => {
                        c.remove(at);
                    }
                    1 => c.insert(at, alphabet[rng.below(alphabet.len())]),
                    _ => c[at] = alphabet[rng.below(alphabet.len())],
                }
            }
            let s: String = c.into_iter().collect();
            match parse_model("models/mutant.toml", &s) {
                Ok(spec) => {
                    // Whatever parsed is internally consistent.
                    let m = spec.modes;
                    let len = |c: [u32; 2]| (c[0] * c[1]) as usize;
                    assert_eq!(spec.initial.transverse.len(), len(m.transverse));
                    assert_eq!(spec.initial.stretch_x_rate.len(), len(m.stretch_x));
                    assert_eq!(spec.initial.stretch_y.len(), len(m.stretch_y));
                }
                Err(errs) => assert!(!errs.is_empty()),
            }
        }
    }
}

// ---- Limits: what `check` accepts, the generator can do (README "Limits") ----------

/// The single error of `text`, which must be rejected.
fn only_error(text: &str) -> kanegen_codegen::model::ModelError {
    let Err(errs) = parse_model(FILE, text) else {
        panic!("must be rejected:\n{text}");
    };
    assert_eq!(errs.len(), 1, "{errs:#?}");
    errs.into_iter().next().unwrap()
}

#[test]
fn mode_counts_beyond_the_measured_limits_are_refused_with_the_limit() {
    use kanegen_codegen::model::limits;
    for counts in ["[200, 200]", "[64, 64]", "[30, 30]"] {
        let e = only_error(&with(
            BASE,
            "transverse = [3, 2]",
            &format!("transverse = {counts}"),
        ));
        assert_eq!(e.key.as_deref(), Some("modes.transverse"), "{e}");
        assert_eq!(e.location, Some((17, 14)), "{e}");
        let text = e.to_string();
        assert!(
            text.contains(&format!("at most {}", limits::MAX_TRANSVERSE)),
            "{text}"
        );
        assert!(text.contains("60 s") && text.contains("README"), "{text}");
    }
    // The limit itself is accepted, one more is not.
    let n = limits::MAX_TRANSVERSE;
    assert!(
        parse_model(
            FILE,
            &with(
                BASE,
                "transverse = [3, 2]",
                &format!("transverse = [{n}, 1]")
            )
        )
        .is_ok()
    );
    let e = only_error(&with(
        BASE,
        "transverse = [3, 2]",
        &format!("transverse = [{}, 1]", n + 1),
    ));
    assert!(
        e.message.contains(&format!("{} transverse modes", n + 1)),
        "{e}"
    );
    // The full order has its own, smaller limit.
    let full = with(BASE, "order = \"first\"", "order = \"full\"");
    let m = limits::MAX_TRANSVERSE_FULL;
    let e = only_error(&with(
        &full,
        "transverse = [3, 2]",
        &format!("transverse = [{}, 1]", m + 1),
    ));
    assert!(
        e.message
            .contains(&format!("at most {m} at order \"full\"")),
        "{e}"
    );
    // Stretch families.
    let s = limits::MAX_STRETCH;
    let e = only_error(&with(
        BASE,
        "stretch_x = [2, 1]",
        &format!("stretch_x = [{}, 1]", s + 1),
    ));
    assert_eq!(e.key.as_deref(), Some("modes.stretch_x"), "{e}");
}

#[test]
fn values_whose_derived_quantities_overflow_are_refused_naming_the_key() {
    for (from, to, key, line) in [
        ("length = 1.0", "length = 1e-200", "plate.length", 9),
        ("width = 0.5", "width = 1e300", "plate.width", 10),
        (
            "thickness = 0.0025",
            "thickness = 1e-300",
            "plate.thickness",
            11,
        ),
        (
            "youngs_modulus = 7.0e10",
            "youngs_modulus = 1e308",
            "plate.youngs_modulus",
            12,
        ),
        (
            "areal_density = 7.5",
            "areal_density = 5e-324",
            "plate.areal_density",
            14,
        ),
        (
            "steady_rate = 10.0",
            "steady_rate = 1e200",
            "hub.steady_rate",
            5,
        ),
    ] {
        let e = only_error(&with(BASE, from, to));
        assert_eq!(e.key.as_deref(), Some(key), "{e}");
        assert_eq!(e.location.map(|l| l.0), Some(line), "{e}");
        assert!(e.message.contains("Limits"), "{e}");
    }
    let free = free_base();
    let e = only_error(&with(
        &free,
        "inertia = 500.0",
        "inertia = 500.0\nradius = 1.7976931348623157e308",
    ));
    assert_eq!(e.key.as_deref(), Some("hub.radius"), "{e}");
    // Values at the ends of the ranges are accepted and generate.
    use kanegen_codegen::model::limits;
    let (lo, hi) = limits::PLATE_SIDE;
    let edge = with(
        &with(BASE, "length = 1.0", &format!("length = {lo:e}")),
        "width = 0.5",
        &format!("width = {hi:e}"),
    );
    kanegen_codegen::generate(FILE, &edge).unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn a_duplicate_key_names_the_key_and_both_lines() {
    let text = with(BASE, "width = 0.5\n", "width = 0.5\nwidth = 0.7\n");
    let e = only_error(&text);
    assert_eq!(e.location.map(|l| l.0), Some(11), "{e}");
    assert!(e.message.contains("`plate.width`"), "{e}");
    assert!(
        e.message.contains("line 10") && e.message.contains("line 11"),
        "{e}"
    );
    assert!(e.message.contains("[plate]"), "{e}");
}

#[test]
fn transverse_family_choices() {
    use kanegen_codegen::model::TransverseFamily;
    let beam = parse_model(FILE, BASE).expect("base parses");
    assert_eq!(beam.modes.transverse_family, TransverseFamily::Beam);
    let text = with(
        BASE,
        "transverse = [3, 2]\n",
        "transverse = [3, 2]\ntransverse_family = \"polynomial\"\n",
    );
    let poly = parse_model(FILE, &text).expect("polynomial parses");
    assert_eq!(poly.modes.transverse_family, TransverseFamily::Polynomial);
    let text = with(
        BASE,
        "transverse = [3, 2]\n",
        "transverse = [3, 2]\ntransverse_family = \"legendre\"\n",
    );
    expect_one(
        &text,
        Some("18:21"),
        "modes.transverse_family",
        &[
            "must be one of \"beam\", \"polynomial\"",
            "got \"legendre\"",
        ],
    );
    let text = with(
        BASE,
        "transverse = [3, 2]\n",
        "transverse = [3, 2]\ntransverse_family = 2\n",
    );
    expect_one(
        &text,
        Some("18:21"),
        "modes.transverse_family",
        &["wrong type: expected a string"],
    );
}

/// The seed plate as one `[[panel]]` named `name` (its own `[panel.modes]`), without
/// `[plate]` and `[modes]`.
fn panel(name: &str, extra: &str) -> String {
    format!(
        "[[panel]]\nname = \"{name}\"\nlength = 1.0\nwidth = 0.5\nthickness = 0.0025\n\
         youngs_modulus = 7.0e10\npoisson_ratio = 0.3\nareal_density = 7.5\n{extra}\
         [panel.modes]\ntransverse = [3, 1]\n"
    )
}

/// BASE's order and hub with `panels` instead of its plate and modes.
fn panels_model(panels: &[String]) -> String {
    let head = &BASE[..BASE.find("[plate]").unwrap()];
    format!("{head}{}", panels.concat())
}

#[test]
fn panel_rules_are_located() {
    // Accepted: two panels, a tip mass at its default place.
    let ok = panels_model(&[
        panel("left", ""),
        panel("right", "mount_angle = 3.14\n") + "[panel.tip_mass]\nmass = 2.0\n",
    ]);
    let spec = parse_model(FILE, &ok).unwrap();
    assert_eq!(spec.panels.len(), 2);
    assert_eq!(spec.panels[1].tip_mass.unwrap().position, [1.0, 0.25]);
    // [plate] beside [[panel]].
    let both = format!("{}{}", BASE, panel("p", ""));
    let e = errors(FILE, &both);
    assert!(
        e.iter()
            .any(|e| e.contains("key `plate`") && e.contains("together with [[panel]]")),
        "{e:#?}"
    );
    // A name used twice, named with the line of the first.
    let twice = panels_model(&[panel("w", ""), panel("w", "")]);
    expect_one(
        &twice,
        Some("19:8"),
        "panel[1].name",
        &["used twice", "first on line 9"],
    );
    // More than 8 panels.
    let many: Vec<String> = (0..9).map(|i| panel(&format!("p{i}"), "")).collect();
    let e = errors(FILE, &panels_model(&many));
    assert!(
        e.iter()
            .any(|e| e.contains("9 [[panel]] tables") && e.contains("1 to 8")),
        "{e:#?}"
    );
    // A tip mass off the plate.
    let off =
        panels_model(&[panel("w", "") + "[panel.tip_mass]\nmass = 1.0\nposition = [1.5, 0.1]\n"]);
    let e = errors(FILE, &off);
    assert!(
        e.iter()
            .any(|e| e.contains("key `panel.w.tip_mass.position`") && e.contains("off the plate")),
        "{e:#?}"
    );
    // A deformation key in [initial] instead of [panel.initial].
    let init = panels_model(&[panel("w", "")]) + "[initial]\ntransverse = [0.1, 0, 0]\n";
    let e = errors(FILE, &init);
    assert!(
        e.iter()
            .any(|e| e.contains("key `initial.transverse`") && e.contains("[panel.initial]")),
        "{e:#?}"
    );
    // A panel model's run-time parameters are the hub's, the damping's and each panel's
    // `panel.<name>.<key>`; a `[plate]` key is refused naming the panel form, located.
    let params = panels_model(&[panel("w", "")]) + "[parameters]\nruntime = [\"plate.length\"]\n";
    let e = errors(FILE, &params);
    assert!(
        e.iter().any(|e| e.contains("key `parameters.runtime[0]`")
            && e.contains("[[panel]] tables")
            && e.contains("`panel.<name>.length` (panels: w)")),
        "{e:#?}"
    );
    // A panel's own damping: its rule and its keys, located under the panel's name.
    let negative = panels_model(&[panel("w", "")]) + "[panel.damping]\nmass_proportional = -0.1\n";
    let e = errors(FILE, &negative);
    assert!(
        e.iter()
            .any(|e| e.contains("key `panel.w.damping.mass_proportional`")),
        "{e:#?}"
    );
    let unknown = panels_model(&[panel("w", "")]) + "[panel.damping]\nalpha = 0.1\n";
    let e = errors(FILE, &unknown);
    assert!(
        e.iter()
            .any(|e| e.contains("panel.w.damping.alpha") && e.contains("mass_proportional")),
        "{e:#?}"
    );
    // A panel's own value out of range names the panel's key.
    let thick = panels_model(&[panel("w", "").replace("thickness = 0.0025", "thickness = 5.0")]);
    let e = errors(FILE, &thick);
    assert!(
        e.iter().any(|e| e.contains("key `panel.w.thickness`")),
        "{e:#?}"
    );
}

/// A `[[panel]]` has the one plate's per-order limits on its transverse modes (above 8 its
/// outputs are evaluated from tables): [3, 3] and the zero/first-order limit are accepted,
/// the nonlinear order (whose outputs are code) refuses 9 and the full order 21, each at
/// the panel's key with the limit; more than 63 degrees of freedom in all are refused at
/// `panel`.
#[test]
fn panel_mode_limits_are_the_plates_per_order() {
    use kanegen_codegen::model::limits;
    let with_modes = |order: &str, counts: &str| {
        with(
            &panels_model(&[panel("w", ""), panel("v", "")]),
            "order = \"first\"",
            &format!("order = \"{order}\""),
        )
        .replacen("transverse = [3, 1]", &format!("transverse = {counts}"), 1)
    };
    for (order, counts) in [("first", "[3, 3]"), ("zero", "[6, 5]"), ("full", "[5, 4]")] {
        let spec = parse_model(FILE, &with_modes(order, counts))
            .unwrap_or_else(|e| panic!("{order} {counts}: {e:#?}"));
        assert_eq!(
            spec.plan().outputs,
            kanegen_codegen::plan::Outputs::Tables,
            "{order} {counts}"
        );
    }
    let n = limits::MAX_TRANSVERSE_NONLINEAR;
    let e = only_error(&with_modes("nonlinear", "[3, 3]"));
    let text = e.to_string();
    assert!(
        e.key.as_deref() == Some("panel.w.modes.transverse")
            && text.contains("9 transverse modes")
            && text.contains(&format!("at most {n} at order \"nonlinear\"")),
        "{text}"
    );
    let m = limits::MAX_TRANSVERSE_FULL;
    let e = only_error(&with_modes("full", "[7, 3]"));
    let text = e.to_string();
    assert!(
        e.key.as_deref() == Some("panel.w.modes.transverse")
            && text.contains("21 transverse modes")
            && text.contains(&format!("at most {m} at order \"full\"")),
        "{text}"
    );
    assert!(e.location.is_some(), "{text}");
    // 60 + 3 modes (a prescribed hub) are accepted, 61 + 3 are not.
    assert!(parse_model(FILE, &with_modes("first", "[60, 1]")).is_ok());
    let e = only_error(&with_modes("first", "[61, 1]"));
    let text = e.to_string();
    assert!(
        e.key.as_deref() == Some("panel")
            && text.contains("64 degrees of freedom")
            && text.contains("at most 63"),
        "{text}"
    );
}
