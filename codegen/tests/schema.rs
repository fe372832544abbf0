//! The key schema (`kanegen_core::schema`) against the validation: every schema key is
//! read at its path, with its rule, and what an omitted key yields is the schema's
//! default; no key outside the schema is accepted.

use kanegen_codegen::model::{ModelSpec, Parameter, parse_model};
use kanegen_core::schema::{self, Bound, KEYS, Key, Kind, Omitted, Value, When};

const FILE: &str = "models/schema_model.toml";

/// A valid prescribed-spin model with every mode family present: a project's model.
fn spin_up() -> toml::Table {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../models/seed_spinup_omega10.toml"
    );
    std::fs::read_to_string(path).unwrap().parse().unwrap()
}

/// The seed model written with one `[[panel]]` named `wing`, carrying a tip mass.
fn panel_form() -> toml::Table {
    let mut t = spin_up();
    let mut panel = t.remove("plate").unwrap().as_table().unwrap().clone();
    panel.insert("name".into(), "wing".into());
    panel.insert("modes".into(), t.remove("modes").unwrap());
    let tip: toml::Table = "mass = 1.0".parse().unwrap();
    panel.insert("tip_mass".into(), tip.into());
    t.insert("panel".into(), toml::Value::Array(vec![panel.into()]));
    t
}

/// The dotted key an error names for `k`: a `[[panel]]` key carries the panel's name.
fn reported(k: &Key) -> String {
    match k.path.strip_prefix("panel.") {
        Some(rest) => format!("panel.wing.{rest}"),
        None => k.path.to_owned(),
    }
}

/// The model a key applies to: spin-up, free hub, a free hub with a torque law, or the
/// `[[panel]]` form for a panel's keys.
fn base_for(k: &Key) -> toml::Table {
    if k.path.starts_with("panel.") {
        return panel_form();
    }
    let mut t = spin_up();
    let free = match k.when {
        When::Always | When::Motion("spin_up") => false,
        When::Motion(_) | When::Law(_) => true,
    };
    if free {
        let hub = t["hub"].as_table_mut().unwrap();
        hub.remove("steady_rate");
        hub.remove("ramp_time");
        hub.insert("motion".into(), "free".into());
        hub.insert("inertia".into(), 2.0.into());
    }
    let law = match k.when {
        When::Law(law) => Some(law),
        _ if k.path.starts_with("hub.torque.") => Some("bang_bang"),
        _ => None,
    };
    if let Some(law) = law {
        let torque: toml::Table = match law {
            "bang_bang" => "law = \"bang_bang\"\nmagnitude = 0.5\nswitch_time = 2.0",
            "table" => "law = \"table\"\ntimes = [0.0, 1.0]\nvalues = [0.5, 0.0]",
            _ => "law = \"pd\"\ntarget_angle = 0.5\nstiffness = 1.0\ndamping = 1.0",
        }
        .parse()
        .unwrap();
        let hub = t["hub"].as_table_mut().unwrap();
        hub.insert("torque".into(), torque.into());
    }
    t
}

/// The table at a dotted path, created when absent (`panel` is the first `[[panel]]`).
fn table_at<'t>(t: &'t mut toml::Table, path: &str) -> &'t mut toml::Table {
    path.split('.').filter(|s| !s.is_empty()).fold(t, |t, seg| {
        if t.get(seg).is_some_and(toml::Value::is_array) {
            let Some(toml::Value::Array(panels)) = t.get_mut(seg) else {
                unreachable!()
            };
            return panels[0].as_table_mut().unwrap();
        }
        t.entry(seg)
            .or_insert_with(|| toml::Table::new().into())
            .as_table_mut()
            .unwrap()
    })
}

/// `base` with `key` set to `value`.
fn set(mut base: toml::Table, k: &Key, value: toml::Value) -> String {
    table_at(&mut base, k.table()).insert(k.name().to_owned(), value);
    toml::to_string(&base).unwrap()
}

/// A value the key's rule accepts, built from the schema alone.
fn valid_value(k: &Key, base: &toml::Table) -> toml::Value {
    let inside = |r: schema::Rule| {
        let (lo, hi) = r.interval();
        match r.bound {
            Bound::Poisson => 0.25,
            _ if lo <= 1.0 && 1.0 <= hi && r.accepts(1.0) => 1.0,
            _ => hi,
        }
    };
    match k.value {
        Value::Number(r) => inside(r).into(),
        // On the plate (length 1, width 0.5).
        Value::Numbers(_) if k.path == "panel.tip_mass.position" => {
            toml::Value::Array(vec![0.5.into(), 0.25.into()])
        }
        Value::Numbers(r) => {
            // One entry per mode of the family named by the key (initial vectors), or the
            // law's own list length (torque tables).
            let family = k.name().trim_end_matches("_rate");
            let len = base
                .get("modes")
                .and_then(|m| m.get(family))
                .and_then(|c| c.as_array())
                .map(|c| c.iter().filter_map(|x| x.as_integer()).product::<i64>())
                .unwrap_or(2);
            let items: Vec<f64> = (0..len).map(|i| inside(r) * (i + 1) as f64).collect();
            toml::Value::Array(items.into_iter().map(Into::into).collect())
        }
        Value::Word { words, .. } => {
            let current = table_at(&mut base.clone(), k.table())
                .get(k.name())
                .and_then(|v| v.as_str().map(str::to_owned));
            current
                .unwrap_or_else(|| words[words.len() - 1].to_owned())
                .into()
        }
        Value::Counts { .. } => toml::Value::Array(vec![1.into(), 1.into()]),
        Value::Name { .. } => "schema_model".into(),
        Value::Keys => toml::Value::Array(vec!["plate.length".into()]),
    }
}

#[test]
fn every_schema_key_is_accepted_at_its_path() {
    for k in KEYS {
        let base = base_for(k);
        let value = valid_value(k, &base);
        let mut text = set(base, k, value.clone());
        if k.path == "modes.stretch_x" || k.path == "modes.stretch_y" {
            // [1, 1] leaves one mode where the base's initial state has none: fine.
            text = text.replace("stretch_x = [2, 1]", "stretch_x = [1, 1]");
        }
        if let Err(errs) = parse_model(FILE, &text) {
            panic!("{} = {value}: {errs:#?}\n{text}", k.path);
        }
    }
}

#[test]
fn every_schema_key_is_validated_at_its_path() {
    // A value of the wrong type: the error names exactly the key, so the validation
    // reads it there (an ignored key would be accepted, a key read elsewhere named so).
    for k in KEYS {
        let wrong: toml::Value = match k.value {
            Value::Number(_) | Value::Numbers(_) | Value::Counts { .. } => "text".into(),
            Value::Word { .. } | Value::Name { .. } | Value::Keys => 12.into(),
        };
        let text = set(base_for(k), k, wrong);
        let errs = parse_model(FILE, &text).expect_err(k.path);
        // A panel whose name is not a string is named by its place.
        let key = match k.path {
            "panel.name" => "panel[0].name".to_owned(),
            _ => reported(k),
        };
        assert!(
            errs.iter()
                .any(|e| e.key.as_deref() == Some(&key) && e.message.contains("wrong type")),
            "{}: {errs:#?}",
            k.path
        );
    }
}

#[test]
fn every_number_is_checked_against_the_schemas_rule() {
    // Just outside the rule: refused, naming the key, with the unit the schema gives.
    for k in KEYS {
        let Value::Number(r) = k.value else { continue };
        let (lo, hi) = r.interval();
        let outside = match (r.bound, r.range) {
            (_, Some(_)) if hi.is_finite() => hi * 2.0 + 1.0,
            (Bound::Poisson, _) => 0.5,
            (Bound::Positive, _) => 0.0,
            (Bound::NonNegative, _) => -1.0,
            (Bound::Finite, _) => continue,
        };
        assert!(!(r.accepts(outside) && r.outside(outside, k.unit).is_none()));
        let text = set(base_for(k), k, outside.into());
        let errs = parse_model(FILE, &text).expect_err(k.path);
        let e = errs
            .iter()
            .find(|e| e.key.as_deref() == Some(&reported(k)))
            .unwrap_or_else(|| panic!("{} = {outside}: {errs:#?}", k.path));
        if !k.unit.is_empty() {
            assert!(e.message.contains(k.unit), "{}: {}", k.path, e.message);
        }
        let _ = lo;
    }
}

#[test]
fn no_key_outside_the_schema_is_accepted() {
    // Each table the schema names refuses a key it does not list, and lists exactly the
    // schema's keys.
    let mut tables: Vec<&str> = KEYS.iter().map(|k| k.table()).collect();
    tables.dedup();
    for table in tables {
        let k = KEYS.iter().find(|k| k.table() == table).unwrap();
        let mut base = base_for(k);
        table_at(&mut base, table).insert("not_a_key".into(), 1.into());
        let text = toml::to_string(&base).unwrap();
        let errs = parse_model(FILE, &text).expect_err(table);
        let path = match table.strip_prefix("panel") {
            _ if table.is_empty() => "not_a_key".to_owned(),
            Some(rest) => format!("panel.wing{rest}.not_a_key"),
            None => format!("{table}.not_a_key"),
        };
        let e = errs
            .iter()
            .find(|e| e.key.as_deref() == Some(path.as_str()))
            .unwrap_or_else(|| panic!("{path}: {errs:#?}"));
        if table == "panel" {
            // A panel also takes the [plate] keys and its sub-tables.
            for key in schema::children(table)
                .into_iter()
                .chain(schema::children("plate"))
                .chain(["modes", "initial"])
            {
                assert!(e.message.contains(key), "{path}: {}", e.message);
            }
        } else {
            assert!(
                e.message.contains(&schema::children(table).join(", ")),
                "{path}: {}",
                e.message
            );
        }
    }
    // Every key of the project's models (all accepted) is a schema key.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        let t: toml::Table = text.parse().unwrap();
        let mut stack: Vec<(String, &toml::Table)> = vec![(String::new(), &t)];
        while let Some((prefix, table)) = stack.pop() {
            for (name, v) in table {
                let p = if prefix.is_empty() {
                    name.clone()
                } else {
                    format!("{prefix}.{name}")
                };
                match (v.as_table(), v.as_array()) {
                    (Some(sub), _) => stack.push((p, sub)),
                    (None, Some(panels)) if p == "panel" => {
                        for panel in panels {
                            stack.push((p.clone(), panel.as_table().unwrap()));
                        }
                    }
                    _ => {
                        // A panel's plate keys and sub-tables are those of [plate],
                        // [modes] and [initial].
                        let plain = p
                            .strip_prefix("panel.")
                            .filter(|_| schema::find(&p).is_none())
                            .map(|r| match r.split_once('.') {
                                Some(_) => r.to_owned(),
                                None => format!("plate.{r}"),
                            });
                        let known = schema::find(&p).is_some()
                            || plain.is_some_and(|q| schema::find(&q).is_some());
                        assert!(known, "{}: {p}", path.display());
                    }
                }
            }
        }
    }
}

/// The value of an omitted key in a spec, as the schema states defaults.
fn default_in(spec: &ModelSpec, k: &Key) -> Omitted {
    if let Kind::Parameter(p) = k.kind {
        return Omitted::Number(spec.parameter_value(p));
    }
    let zeros = |v: &[f64]| {
        assert!(v.iter().all(|&x| x == 0.0), "{}", k.path);
        Omitted::Zeros
    };
    let i = &spec.initial;
    match k.path {
        "panel.mount_angle" => Omitted::Number(spec.panels[0].mount_angle),
        // Within a [panel.damping] table an omitted coefficient is 0 (without the table
        // the panel takes [damping]'s).
        "panel.damping.mass_proportional" => {
            Omitted::Number(spec.panels[0].damping.map_or(0.0, |d| d.mass_proportional))
        }
        "panel.damping.stiffness_proportional" => Omitted::Number(
            spec.panels[0]
                .damping
                .map_or(0.0, |d| d.stiffness_proportional),
        ),
        "panel.radius" => {
            assert_eq!(spec.panels[0].radius, spec.hub.radius);
            k.omitted
        }
        "panel.tip_mass.position" => {
            let (p, tip) = (&spec.panels[0].plate, spec.panels[0].tip_mass.unwrap());
            assert_eq!(tip.position, [p.length, 0.5 * p.width]);
            k.omitted
        }
        "name" => {
            assert_eq!(spec.name, "schema_model");
            Omitted::FileStem
        }
        "initial.omega" => Omitted::Number(i.omega),
        "initial.theta" => Omitted::Number(i.theta),
        "initial.stretch_x" => zeros(&i.stretch_x),
        "initial.stretch_x_rate" => zeros(&i.stretch_x_rate),
        "initial.stretch_y" => zeros(&i.stretch_y),
        "initial.stretch_y_rate" => zeros(&i.stretch_y_rate),
        "initial.transverse" => zeros(&i.transverse),
        "initial.transverse_rate" => zeros(&i.transverse_rate),
        "simulation.t_end" => Omitted::Number(spec.simulation.t_end),
        "simulation.step" => Omitted::Number(spec.simulation.step),
        "simulation.rtol" => Omitted::Number(spec.simulation.rtol),
        "simulation.atol" => Omitted::Number(spec.simulation.atol),
        "simulation.integrator" => Omitted::Word(spec.simulation.integrator.as_str()),
        "modes.transverse_family" => Omitted::Word(spec.modes.transverse_family.as_str()),
        "modes.stretch_x" => Omitted::Counts(spec.modes.stretch_x),
        "modes.stretch_y" => Omitted::Counts(spec.modes.stretch_y),
        "modes.transverse" => Omitted::Counts(spec.modes.transverse),
        "parameters.runtime" => {
            assert!(spec.parameters.is_empty());
            Omitted::Empty
        }
        other => panic!("no accessor for the default of `{other}`: add it here"),
    }
}

#[test]
fn every_schema_default_is_what_an_omitted_key_yields() {
    for k in KEYS {
        if k.omitted == Omitted::Required {
            // Required where it applies: leaving it out is an error naming it.
            let mut base = base_for(k);
            table_at(&mut base, k.table()).remove(k.name());
            if k.path.starts_with("plate.")
                || k.path.starts_with("panel.")
                || k.kind == Kind::Input
                || k.table().is_empty()
            {
                let text = toml::to_string(&base).unwrap();
                let errs = parse_model(FILE, &text).expect_err(k.path);
                let key = match k.path {
                    "panel.name" => "panel[0].name".to_owned(),
                    _ => reported(k),
                };
                assert!(
                    errs.iter().any(|e| e.key.as_deref() == Some(&key)
                        && e.message.contains("missing required key")),
                    "{}: {errs:#?}",
                    k.path
                );
            }
            continue;
        }
        let mut base = base_for(k);
        table_at(&mut base, k.table()).remove(k.name());
        let text = toml::to_string(&base).unwrap();
        let spec = parse_model(FILE, &text).unwrap_or_else(|e| panic!("{}: {e:#?}", k.path));
        assert_eq!(default_in(&spec, k), k.omitted, "{}", k.path);
        // A table whose keys all have defaults may be left out whole: the same defaults.
        let optional_table = KEYS
            .iter()
            .filter(|o| o.table() == k.table())
            .all(|o| o.omitted != Omitted::Required);
        if optional_table && !k.table().is_empty() && k.table() != "modes" {
            base.remove(k.table());
            let text = toml::to_string(&base).unwrap();
            let spec = parse_model(FILE, &text).unwrap();
            assert_eq!(default_in(&spec, k), k.omitted, "{} (no table)", k.path);
        }
    }
    // The parameters' defaults through their own accessor too.
    let spec = parse_model(FILE, &toml::to_string(&spin_up()).unwrap()).unwrap();
    assert_eq!(spec.parameter_value(Parameter::MassProportional), 0.0);
}
