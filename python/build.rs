//! Generates the models compiled into the Python extension: the repository's `models/`, or
//! the folder named by the environment variable `KANEGEN_MODELS_DIR`
//! (`KANEGEN_MODELS_DIR=DIR pip install ./python`), through the same `Builder` every crate
//! uses.

use std::path::{Path, PathBuf};

fn main() {
    println!("cargo:rerun-if-env-changed=KANEGEN_MODELS_DIR");
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    let repository = manifest.parent().unwrap_or(&manifest).to_path_buf();
    let builder = match std::env::var_os("KANEGEN_MODELS_DIR") {
        None => kanegen_codegen::Builder::new()
            .root(&repository)
            .models_dir("models"),
        Some(dir) => match user_folder(Path::new(&dir), &manifest) {
            Ok(dir) => kanegen_codegen::Builder::new()
                .root(dir.parent().unwrap_or(&dir))
                .models_dir(&dir),
            Err(e) => fail(&e),
        },
    };
    if let Err(e) = builder.compile() {
        fail(&format!("kanegen could not generate the models:\n{e}"));
    }
}

/// The folder `KANEGEN_MODELS_DIR` names. A relative path is taken from the folder the
/// command was started in (`PWD`, which pip passes on), else from `python/`.
fn user_folder(dir: &Path, manifest: &Path) -> Result<PathBuf, String> {
    let mut tried = Vec::new();
    let candidates: Vec<PathBuf> = if dir.is_absolute() {
        vec![dir.to_path_buf()]
    } else {
        std::env::var_os("PWD")
            .map(|pwd| PathBuf::from(pwd).join(dir))
            .into_iter()
            .chain(std::iter::once(manifest.join(dir)))
            .collect()
    };
    for c in candidates {
        if c.is_dir() {
            return c
                .canonicalize()
                .map_err(|e| format!("KANEGEN_MODELS_DIR={}: {e}", c.display()));
        }
        tried.push(c.display().to_string());
    }
    Err(format!(
        "KANEGEN_MODELS_DIR={}: not a folder (looked at {}); give the folder of your model \
         files (*.toml), preferably as an absolute path",
        dir.display(),
        tried.join(" and ")
    ))
}

fn fail(message: &str) -> ! {
    eprintln!("error: {message}");
    std::process::exit(1);
}
