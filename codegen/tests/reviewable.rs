//! What a reviewer of a generated-code diff sees: a change of a material, geometric or hub
//! value changes only the table of values (and the embedded model file), never a program;
//! a change of the mode set, the order or the motion changes the programs.

use kanegen_codegen::generate;

fn model(name: &str) -> String {
    let path = format!("{}/../models/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// `text` with the line `key = …` of its table set to `key = value`.
fn set(text: &str, key: &str, value: &str) -> String {
    let mut found = false;
    let out: Vec<String> = text
        .lines()
        .map(|l| {
            if l.split('=').next().is_some_and(|k| k.trim() == key) {
                found = true;
                format!("{key} = {value}")
            } else {
                l.to_owned()
            }
        })
        .collect();
    assert!(found, "no `{key} =` line");
    out.join("\n") + "\n"
}

/// The lines of `a` and `b` that differ, position by position (the generated files of two
/// versions of one model file have the same number of lines when only values change).
fn changed(a: &str, b: &str) -> Vec<(String, String)> {
    let (la, lb): (Vec<&str>, Vec<&str>) = (a.lines().collect(), b.lines().collect());
    assert_eq!(la.len(), lb.len(), "a value edit changed the file's shape");
    la.iter()
        .zip(&lb)
        .filter(|(x, y)| x != y)
        .map(|(x, y)| ((*x).to_owned(), (*y).to_owned()))
        .collect()
}

fn generated(text: &str) -> String {
    generate("models/seed_spinup_omega10.toml", text)
        .expect("the edited model is valid")
        .source
}

#[test]
fn a_material_edit_changes_the_values_table_only() {
    let base = model("seed_spinup_omega10");
    let edited = set(&set(&base, "thickness", "0.003"), "areal_density", "8.1");
    let (a, b) = (generated(&base), generated(&edited));
    let diff = changed(&a, &b);
    let total = a.lines().count();
    // The two values and the embedded model text (one line).
    assert_eq!(diff.len(), 3, "{diff:#?}");
    assert!(diff.len() * 20 <= total, "more than 5 % of {total} lines");
    for (old, new) in &diff {
        let value_line =
            old.contains("// plate.thickness") || old.contains("// plate.areal_density");
        let source_line = old.trim_start().starts_with("\"# Paper scene 2.1");
        assert!(
            value_line || source_line,
            "a program line changed:\n{old}\n{new}"
        );
    }
}

#[test]
fn a_spin_law_edit_changes_the_motion_only() {
    let base = model("seed_spinup_omega10");
    let edited = set(&base, "steady_rate", "12.0");
    let diff = changed(&generated(&base), &generated(&edited));
    assert_eq!(diff.len(), 2, "{diff:#?}");
    assert!(
        diff.iter()
            .any(|(o, n)| o.contains("steady_rate: 1e1f64") && n.contains("12.0f64"))
    );
}

#[test]
fn a_geometric_and_hub_edit_changes_the_values_table_only() {
    // plate.length enters every modal integral as a power of a; hub.radius r0 stays a
    // symbol once it is not zero.
    let base = set(&model("seed_free_fast"), "radius", "0.5");
    let edited = set(&set(&base, "length", "1.25"), "radius", "0.75");
    let emit = |t: &str| generate("models/seed_free_fast.toml", t).unwrap().source;
    let diff = changed(&emit(&base), &emit(&edited));
    assert_eq!(diff.len(), 3, "{diff:#?}");
}

#[test]
fn a_mode_set_edit_changes_the_programs() {
    let base = model("seed_spinup_omega10");
    let edited = set(&base, "transverse", "[3, 1]");
    let (a, b) = (generated(&base), generated(&edited));
    assert!(a.lines().count() > b.lines().count() + 100);
}

#[test]
fn every_table_line_of_every_model_says_what_it_is() {
    let dir = format!("{}/../models", env!("CARGO_MANIFEST_DIR"));
    let mut named = 0;
    for f in kanegen_codegen::model_files(std::path::Path::new(&dir)).unwrap() {
        let text = std::fs::read_to_string(&f).unwrap();
        let label = format!("models/{}", f.file_name().unwrap().to_string_lossy());
        let src = generate(&label, &text).unwrap().source;
        let lines: Vec<&str> = src.lines().collect();
        let Some(v) = lines.iter().position(|l| l.starts_with("pub const VALUES")) else {
            continue; // a table-driven model: its numbers are tables
        };
        named += 1;
        // One table, or (`[[panel]]` tables) `VALUES` made of one table per panel.
        let tables: Vec<usize> = if lines[v].ends_with("= [") {
            vec![v]
        } else {
            let t: Vec<usize> = (0..lines.len())
                .filter(|&k| lines[k].starts_with("const VALUES_"))
                .collect();
            assert!(!t.is_empty(), "{label}: {}", lines[v]);
            t
        };
        for t in tables {
            for l in lines[t + 1..].iter().take_while(|l| !l.starts_with("];")) {
                assert!(l.contains("// "), "{label}: a value without its key: {l}");
            }
        }
        let c = lines
            .iter()
            .position(|l| l.starts_with("const fn compounds("))
            .unwrap_or_else(|| panic!("{label}: no compounds"));
        let open = c + lines[c..].iter().position(|l| l.trim() == "[").unwrap();
        let mut entries = 0;
        for l in lines[open + 1..].iter().take_while(|l| l.trim() != "]") {
            if l.trim_end().ends_with(',') {
                panic!("{label}: a compound without its comment: {l}");
            }
            if l.contains(", // ") {
                entries += 1;
            }
        }
        assert!(entries > 0, "{label}: no annotated compound");
    }
    assert!(named >= 20, "only {named} models with named coefficients");
}

#[test]
fn a_panel_edit_changes_that_panels_table_only() {
    // two_wings: the right wing's thickness and density. Its `[[panel]]` table is the
    // second, so the edit goes to the second `thickness =` and `areal_density =` lines.
    let base = model("two_wings");
    let second = |text: &str, key: &str, value: &str| -> String {
        let at = text.match_indices(&format!("\n{key} = ")).nth(1).unwrap().0 + 1;
        let end = at + text[at..].find('\n').unwrap();
        format!("{}{key} = {value}{}", &text[..at], &text[end..])
    };
    let edited = second(&second(&base, "thickness", "0.012"), "areal_density", "5.5");
    let emit = |t: &str| generate("models/two_wings.toml", t).unwrap().source;
    let (a, b) = (emit(&base), emit(&edited));
    let diff = changed(&a, &b);
    // The two values in VALUES_RIGHT and the embedded model text.
    assert_eq!(diff.len(), 3, "{diff:#?}");
    for (old, new) in &diff {
        let value_line = old.contains("// panel.right.thickness")
            || old.contains("// panel.right.areal_density");
        let source_line = old.trim_start().starts_with("\"# Two identical");
        assert!(
            value_line || source_line,
            "a program line changed:\n{old}\n{new}"
        );
    }
}
