//! `Builder`: what it writes, what it refuses, and its snapshot modes — on scratch folders.

use std::path::{Path, PathBuf};

use kanegen_codegen::{Builder, Error, Snapshots, generate};

const PANEL: &str = r#"
order = "first"
[hub]
motion = "free"
inertia = 200.0
[plate]
length = 2.0
width = 1.0
thickness = 0.003
youngs_modulus = 7.0e10
poisson_ratio = 0.3
areal_density = 8.1
[modes]
transverse = [1, 1]
stretch_x = [1, 1]
"#;

/// A fresh scratch folder per test, removed first if a previous run left it.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("kanegen-builder-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("models")).unwrap();
    dir
}

fn write(path: &Path, text: &str) {
    std::fs::write(path, text).unwrap();
}

fn builder(root: &Path) -> Builder {
    Builder::new()
        .root(root)
        .out_dir("out")
        .emit_rerun_if_changed(false)
}

#[test]
fn writes_each_model_as_generate_does_and_a_sorted_registry() {
    let root = scratch("writes");
    write(&root.join("models/b_panel.toml"), PANEL);
    write(
        &root.join("models/a.toml"),
        &format!("name = \"z_named\"\n{PANEL}"),
    );
    write(&root.join("models/notes.txt"), "not a model");
    let compiled = builder(&root).compile().unwrap();
    assert_eq!(compiled.names, ["b_panel", "z_named"]);
    assert_eq!(
        compiled.model_files,
        [root.join("models/a.toml"), root.join("models/b_panel.toml")]
    );
    assert_eq!(compiled.out_dir, root.join("out"));
    // The model files are exactly what `generate` emits for the same label and text.
    for (file, name, text) in [
        ("a.toml", "z_named", format!("name = \"z_named\"\n{PANEL}")),
        ("b_panel.toml", "b_panel", PANEL.to_owned()),
    ] {
        let expected = generate(&format!("models/{file}"), &text).unwrap().source;
        let written = std::fs::read_to_string(root.join(format!("out/{name}.rs"))).unwrap();
        assert!(written == expected, "out/{name}.rs differs from generate()");
    }
    let registry = std::fs::read_to_string(compiled.registry()).unwrap();
    let (b, z) = (
        registry.find("pub mod b_panel").unwrap(),
        registry.find("pub mod z_named").unwrap(),
    );
    assert!(b < z, "registry modules sorted by name");
    assert!(
        registry.contains("&[&b_panel::Model, &z_named::Model]"),
        "{registry}"
    );
    // No snapshot folder unless asked for.
    assert!(!root.join("generated").exists());
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn a_bad_model_names_its_file_and_writes_nothing() {
    let root = scratch("bad");
    write(&root.join("models/good.toml"), PANEL);
    write(
        &root.join("models/bad.toml"),
        &PANEL.replace("thickness = 0.003", "thickness = -1.0"),
    );
    let err = builder(&root).compile().unwrap_err();
    assert!(matches!(err, Error::Model(_)));
    let text = err.to_string();
    assert!(text.starts_with("models/bad.toml:"), "{text}");
    assert!(text.contains("plate.thickness"), "{text}");
    // Debug is the message (what `?` in a build script's main prints).
    assert_eq!(format!("{err:?}"), text);
    assert!(!root.join("out").exists(), "nothing written");
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn missing_output_folder_or_models_are_configuration_errors() {
    let root = scratch("config");
    // OUT_DIR is only set for build scripts; a test has none.
    if std::env::var_os("OUT_DIR").is_none() {
        write(&root.join("models/p.toml"), PANEL);
        let err = Builder::new()
            .root(&root)
            .emit_rerun_if_changed(false)
            .compile()
            .unwrap_err();
        assert!(matches!(err, Error::Config(_)));
        assert!(err.to_string().contains("OUT_DIR"), "{err}");
        std::fs::remove_file(root.join("models/p.toml")).unwrap();
    }
    let err = builder(&root).compile().unwrap_err();
    assert!(err.to_string().contains("no model files (*.toml)"), "{err}");
    let err = builder(&root).models_dir("nowhere").compile().unwrap_err();
    assert!(
        matches!(&err, Error::Io { path, .. } if path.ends_with("nowhere")),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn snapshots_are_written_then_checked() {
    let root = scratch("snapshots");
    write(&root.join("models/p.toml"), PANEL);
    // Write mode (the default) creates the folder and a copy equal to the output.
    builder(&root).snapshot_dir("generated").compile().unwrap();
    let snap = std::fs::read_to_string(root.join("generated/p.rs")).unwrap();
    assert_eq!(
        snap,
        std::fs::read_to_string(root.join("out/p.rs")).unwrap()
    );
    let check = || {
        builder(&root)
            .snapshot_dir("generated")
            .snapshots(Snapshots::Check)
            .compile()
    };
    if std::env::var_os("KANEGEN_BLESS").is_some() {
        return; // Check mode writes instead when blessing.
    }
    check().unwrap();
    // A stale snapshot fails, naming the file and how to refresh it.
    write(
        &root.join("generated/p.rs"),
        &snap.replacen("pub", "pub ", 1),
    );
    let err = check().unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, Error::Snapshot { .. }));
    assert!(
        text.contains("generated/p.rs") || text.contains("generated\\p.rs"),
        "{text}"
    );
    assert!(text.contains("KANEGEN_BLESS=1"), "{text}");
    // A snapshot without a model fails too.
    write(&root.join("generated/p.rs"), &snap);
    write(&root.join("generated/gone.rs"), "");
    let err = check().unwrap_err();
    assert!(err.to_string().contains("gone.rs"), "{err}");
    let _ = std::fs::remove_dir_all(&root);
}

/// The generation cache: an unchanged model is not derived again (its key file is kept
/// and its output is byte-identical), and a changed model is regenerated — never served
/// stale from the cache.
#[test]
fn cached_generation_reuses_unchanged_models_and_regenerates_changed_ones() {
    let root = scratch("cache");
    let a = root.join("models/a.toml");
    let b = root.join("models/b.toml");
    write(&a, PANEL);
    write(&b, PANEL);
    builder(&root).compile().unwrap();
    let out = root.join("out");
    let key_a = out.join(".kanegen-cache/a.key");
    let key_b = out.join(".kanegen-cache/b.key");
    assert!(key_a.exists() && key_b.exists(), "no cache keys written");
    let first_b = std::fs::read_to_string(out.join("b.rs")).unwrap();
    let key_b_text = std::fs::read_to_string(&key_b).unwrap();

    // A semantic change to `a` only: `a` is regenerated, and equals `generate` of the new
    // text; `b` is served from the cache, byte-identical, with the same key.
    let changed = PANEL.replace("inertia = 200.0", "inertia = 300.0");
    write(&a, &changed);
    builder(&root).compile().unwrap();
    let want_a = generate("models/a.toml", &changed).unwrap().source;
    assert_eq!(std::fs::read_to_string(out.join("a.rs")).unwrap(), want_a);
    assert!(want_a.contains("300"), "the new inertia is in the code");
    assert_eq!(std::fs::read_to_string(out.join("b.rs")).unwrap(), first_b);
    assert_eq!(std::fs::read_to_string(&key_b).unwrap(), key_b_text);

    // A cached file edited behind the builder's back is not trusted blindly when its key
    // no longer matches the model: changing `b` regenerates it from the model file.
    write(&out.join("b.rs"), "// tampered");
    let changed_b = PANEL.replace("inertia = 200.0", "inertia = 250.0");
    write(&b, &changed_b);
    builder(&root).compile().unwrap();
    assert_eq!(
        std::fs::read_to_string(out.join("b.rs")).unwrap(),
        generate("models/b.toml", &changed_b).unwrap().source
    );
    std::fs::remove_dir_all(&root).unwrap();
}
