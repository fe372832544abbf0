//! [`Builder`]: what a `build.rs` calls, in the prost-build style.
//!
//! ```no_run
//! // build.rs of a crate with `kanegen-codegen` as a build-dependency and its model files
//! // in `models/*.toml`:
//! fn main() -> Result<(), kanegen_codegen::Error> {
//!     kanegen_codegen::Builder::new().compile().map(drop)
//! }
//! ```
//!
//! The crate's code then includes the registry (see `kanegen_runtime::include_models!`):
//!
//! ```ignore
//! kanegen_runtime::include_models!(mod models);
//! // models::MODELS: &[&dyn kanegen_runtime::Model], sorted by name;
//! // models::<name>::Model: the model of `models/<name>.toml`.
//! ```

use std::path::{Path, PathBuf};

use crate::{Error, Generated, model, model_files, try_generate_spec, write_if_changed};

/// What [`Builder::compile`] does with a snapshot folder (the checked-in copy of the
/// generated code, reviewed as a diff).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Snapshots {
    /// Write `<dir>/<name>.rs` for every model whose snapshot is missing or differs
    /// (files of models that no longer exist are left alone).
    #[default]
    Write,
    /// Fail with [`Error::Snapshot`] when a snapshot is missing, differs, or has no model;
    /// with the environment variable `KANEGEN_BLESS=1` write them instead (as
    /// [`Snapshots::Write`]).
    Check,
}

/// Generates the Rust code of every model file of a folder: `<name>.rs` per model and
/// `registry.rs` (one module per model and `MODELS: &[&dyn kanegen_runtime::Model]`),
/// into `OUT_DIR` by default.
///
/// ```no_run
/// # fn main() -> Result<(), kanegen_codegen::Error> {
/// use kanegen_codegen::{Builder, Snapshots};
///
/// let compiled = Builder::new()
///     .models_dir("models")                  // relative to CARGO_MANIFEST_DIR
///     .snapshot_dir("generated")             // optional: a checked-in copy
///     .snapshots(Snapshots::Check)           // fail the build on a stale copy
///     .compile()?;
/// assert!(!compiled.names.is_empty());
/// # Ok(())
/// # }
/// ```
///
/// Every file is validated (and model names checked unique) before anything is written;
/// errors name the file, line:column, key and what is allowed. Models are generated in
/// the order of their names, so the output does not depend on the file system.
#[derive(Clone, Debug)]
pub struct Builder {
    root: Option<PathBuf>,
    models_dir: PathBuf,
    out_dir: Option<PathBuf>,
    snapshot_dir: Option<PathBuf>,
    snapshots: Snapshots,
    rerun_if_changed: bool,
}

impl Default for Builder {
    fn default() -> Self {
        Self::new()
    }
}

/// What [`Builder::compile`] produced.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Compiled {
    /// The model files read, sorted.
    pub model_files: Vec<PathBuf>,
    /// The model names, sorted (one module of the registry each).
    pub names: Vec<String>,
    /// The folder written (`<name>.rs` and `registry.rs`).
    pub out_dir: PathBuf,
}

impl Compiled {
    /// The path of the registry, `<out_dir>/registry.rs`.
    pub fn registry(&self) -> PathBuf {
        self.out_dir.join("registry.rs")
    }
}

impl Builder {
    /// Models from `models/`, output into `OUT_DIR`, no snapshots, `cargo:rerun-if-changed`
    /// lines printed. Relative paths are taken from the root (default: the environment
    /// variable `CARGO_MANIFEST_DIR`, which Cargo sets for build scripts; otherwise the
    /// current directory).
    pub fn new() -> Self {
        Builder {
            root: None,
            models_dir: PathBuf::from("models"),
            out_dir: None,
            snapshot_dir: None,
            snapshots: Snapshots::default(),
            rerun_if_changed: true,
        }
    }

    /// The folder relative paths are resolved against and model files are named relative
    /// to in messages and in the `@generated` header (default `CARGO_MANIFEST_DIR`).
    pub fn root(mut self, dir: impl Into<PathBuf>) -> Self {
        self.root = Some(dir.into());
        self
    }

    /// The folder of the model files, `*.toml` (default `models`).
    pub fn models_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.models_dir = dir.into();
        self
    }

    /// The folder the code is written to (default: the environment variable `OUT_DIR`).
    pub fn out_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.out_dir = Some(dir.into());
        self
    }

    /// Also keep a copy of every generated model in `dir` (`<dir>/<name>.rs`, byte-equal to
    /// `<out_dir>/<name>.rs`), written or checked as [`Builder::snapshots`] says.
    pub fn snapshot_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.snapshot_dir = Some(dir.into());
        self
    }

    /// Write (default) or check the snapshots (only with [`Builder::snapshot_dir`]).
    pub fn snapshots(mut self, mode: Snapshots) -> Self {
        self.snapshots = mode;
        self
    }

    /// Print `cargo:rerun-if-changed` for the models folder and every model file (and, when
    /// checking snapshots, `cargo:rerun-if-env-changed=KANEGEN_BLESS`) on stdout (default
    /// true: what a build script wants; turn it off when calling from elsewhere).
    pub fn emit_rerun_if_changed(mut self, on: bool) -> Self {
        self.rerun_if_changed = on;
        self
    }

    /// Validate and generate every model, write the outputs (only files whose contents
    /// changed, atomically), then the snapshots.
    ///
    /// # Errors
    /// [`Error::Config`] when no output folder is set and `OUT_DIR` is not, or the models
    /// folder holds no `*.toml`; [`Error::Model`] with every problem of every model file;
    /// [`Error::Io`] naming the file that could not be read or written;
    /// [`Error::Snapshot`] for a stale snapshot in [`Snapshots::Check`] mode.
    pub fn compile(&self) -> Result<Compiled, Error> {
        let root = match &self.root {
            Some(r) => r.clone(),
            None => std::env::var_os("CARGO_MANIFEST_DIR")
                .map(PathBuf::from)
                .unwrap_or_default(),
        };
        let resolve = |p: &Path| {
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                root.join(p)
            }
        };
        let models_dir = resolve(&self.models_dir);
        let out_dir = match &self.out_dir {
            Some(d) => resolve(d),
            None => std::env::var_os("OUT_DIR")
                .map(PathBuf::from)
                .ok_or_else(|| {
                    Error::Config(
                        "kanegen_codegen::Builder: no output folder: OUT_DIR is not set (it is \
                     in a build script); call .out_dir(…)"
                            .into(),
                    )
                })?,
        };
        if self.rerun_if_changed {
            println!("cargo:rerun-if-changed={}", models_dir.display());
        }
        let cache = out_dir.join(CACHE_DIR);
        let (files, generated, pending) = generate_dir_cached(&root, &models_dir, Some(&cache))?;
        if self.rerun_if_changed {
            for f in &files {
                println!("cargo:rerun-if-changed={}", f.display());
            }
        }
        if files.is_empty() {
            return Err(Error::Config(format!(
                "{}: no model files (*.toml) in this folder",
                models_dir.display()
            )));
        }
        std::fs::create_dir_all(&out_dir).map_err(|source| Error::Io {
            path: out_dir.clone(),
            source,
        })?;
        // A key about to be rewritten must not survive a failed write of its file.
        for (key_file, _) in &pending {
            let _ = std::fs::remove_file(key_file);
        }
        write_outputs(&out_dir, &generated)?;
        write_keys(&pending);
        if let Some(dir) = &self.snapshot_dir {
            let dir = resolve(dir);
            let bless = std::env::var_os("KANEGEN_BLESS").is_some_and(|v| v == "1");
            match self.snapshots {
                Snapshots::Check if !bless => {
                    if self.rerun_if_changed {
                        println!("cargo:rerun-if-env-changed=KANEGEN_BLESS");
                        for g in &generated {
                            let p = dir.join(format!("{}.rs", g.spec.name));
                            println!("cargo:rerun-if-changed={}", p.display());
                        }
                    }
                    check_snapshots(&dir, &generated)?;
                }
                _ => {
                    if self.rerun_if_changed && self.snapshots == Snapshots::Check {
                        println!("cargo:rerun-if-env-changed=KANEGEN_BLESS");
                    }
                    std::fs::create_dir_all(&dir).map_err(|source| Error::Io {
                        path: dir.clone(),
                        source,
                    })?;
                    for g in &generated {
                        write_if_changed(&dir.join(format!("{}.rs", g.spec.name)), &g.source)?;
                    }
                }
            }
        }
        Ok(Compiled {
            model_files: files,
            names: generated.iter().map(|g| g.spec.name.clone()).collect(),
            out_dir,
        })
    }
}

/// Read, validate and generate every model file of `models_dir` (labels relative to
/// `root`), sorted by model name.
pub(crate) fn generate_dir(
    root: &Path,
    models_dir: &Path,
) -> Result<(Vec<PathBuf>, Vec<Generated>), Error> {
    generate_dir_cached(root, models_dir, None).map(|(f, g, _)| (f, g))
}

/// Cache keys to record once the generated files they describe are written.
type PendingKeys = Vec<(PathBuf, String)>;

/// Folder of the generation cache inside the output folder.
const CACHE_DIR: &str = ".kanegen-cache";

/// What a cached generated file depends on: the generator (the running executable — the
/// build script that embeds this crate, relinked whenever the generator changes), the
/// file's label and its text. A different key regenerates the model.
fn cache_key(fingerprint: u64, label: &str, text: &str) -> String {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    fingerprint.hash(&mut h);
    label.hash(&mut h);
    text.hash(&mut h);
    format!("{:016x} {}", h.finish(), text.len())
}

/// A fingerprint of the running generator (its executable's bytes), or `None` when it
/// cannot be read (then nothing is cached).
fn generator_fingerprint() -> Option<u64> {
    use std::hash::{Hash, Hasher};
    let exe = std::env::current_exe().ok()?;
    let bytes = std::fs::read(exe).ok()?;
    let mut h = std::collections::hash_map::DefaultHasher::new();
    bytes.hash(&mut h);
    Some(h.finish())
}

/// [`generate_dir`], reusing the generated code of a model whose file and generator are
/// unchanged since the last run (`cache`: a folder of `<name>.key` files beside the
/// outputs). Editing one model then derives that model only; the output is the same
/// bytes either way, since generation is deterministic.
pub(crate) fn generate_dir_cached(
    root: &Path,
    models_dir: &Path,
    cache: Option<&Path>,
) -> Result<(Vec<PathBuf>, Vec<Generated>, PendingKeys), Error> {
    let files = model_files(models_dir)?;
    let mut texts = Vec::with_capacity(files.len());
    for f in &files {
        let text = std::fs::read_to_string(f).map_err(|source| Error::Io {
            path: f.clone(),
            source,
        })?;
        let label = f
            .strip_prefix(root)
            .unwrap_or(f)
            .to_string_lossy()
            .replace('\\', "/");
        texts.push((label, text));
    }
    // Every file validated and the names checked unique before anything is generated.
    let specs = model::load_texts(&texts).map_err(Error::Model)?;
    let fingerprint = cache.and_then(|_| generator_fingerprint());
    let mut generated: Vec<Generated> = Vec::with_capacity(specs.len());
    let mut pending = PendingKeys::new();
    for (spec, (label, text)) in specs.into_iter().zip(&texts) {
        let cached = match (cache, fingerprint) {
            (Some(dir), Some(fp)) => {
                let key = cache_key(fp, label, text);
                let key_file = dir.join(format!("{}.key", spec.name));
                let out_file = dir.parent().map(|d| d.join(format!("{}.rs", spec.name)));
                let hit = std::fs::read_to_string(&key_file).is_ok_and(|k| k == key);
                let source = out_file
                    .filter(|_| hit)
                    .and_then(|p| std::fs::read_to_string(p).ok());
                Some((key, key_file, source))
            }
            _ => None,
        };
        match cached {
            Some((_, _, Some(source))) => generated.push(Generated { spec, source }),
            Some((key, key_file, None)) => {
                generated.push(try_generate_spec(spec, label, text, Default::default())?);
                // Recorded only after the code is written (`write_keys`): a key never
                // vouches for a file that was not produced from it.
                pending.push((key_file, key));
            }
            None => generated.push(try_generate_spec(spec, label, text, Default::default())?),
        }
    }
    generated.sort_by(|a, b| a.spec.name.cmp(&b.spec.name));
    Ok((files, generated, pending))
}

/// Record the cache keys of freshly written files (failures only cost a regeneration
/// next time).
fn write_keys(pending: &PendingKeys) {
    for (key_file, key) in pending {
        if let Some(dir) = key_file.parent() {
            let _ = std::fs::create_dir_all(dir);
        }
        let _ = std::fs::write(key_file, key);
    }
}

/// `<name>.rs` per model and `registry.rs` into `out_dir`.
pub(crate) fn write_outputs(out_dir: &Path, generated: &[Generated]) -> Result<(), Error> {
    for g in generated {
        write_if_changed(&out_dir.join(format!("{}.rs", g.spec.name)), &g.source)?;
    }
    let registry = crate::internal::emit::emit_registry(
        &generated
            .iter()
            .map(|g| g.spec.name.clone())
            .collect::<Vec<_>>(),
        &generated
            .iter()
            .map(|g| !g.spec.parameters.is_empty())
            .collect::<Vec<_>>(),
    );
    write_if_changed(&out_dir.join("registry.rs"), &registry)
}

fn check_snapshots(dir: &Path, generated: &[Generated]) -> Result<(), Error> {
    const HOW: &str = "run the build with KANEGEN_BLESS=1 to rewrite it, and review the diff";
    for g in generated {
        let path = dir.join(format!("{}.rs", g.spec.name));
        let detail = match std::fs::read_to_string(&path) {
            Ok(old) if old == g.source => continue,
            Ok(old) => format!("stale: {}; {HOW}", first_difference(&old, &g.source)),
            Err(e) => format!("missing ({e}); {HOW}"),
        };
        return Err(Error::Snapshot { path, detail });
    }
    let mut extra: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|source| Error::Io {
            path: dir.to_path_buf(),
            source,
        })?
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.extension().is_some_and(|e| e == "rs")
                && !generated.iter().any(|g| {
                    p.file_stem()
                        .is_some_and(|s| s.to_string_lossy() == g.spec.name)
                })
        })
        .collect();
    extra.sort();
    match extra.into_iter().next() {
        Some(path) => Err(Error::Snapshot {
            path,
            detail: "no model file generates this snapshot: remove it".into(),
        }),
        None => Ok(()),
    }
}

fn first_difference(old: &str, new: &str) -> String {
    for (i, (a, b)) in old.lines().zip(new.lines()).enumerate() {
        if a != b {
            return format!("line {} differs", i + 1);
        }
    }
    format!(
        "lengths differ ({} lines checked in, {} generated)",
        old.lines().count(),
        new.lines().count()
    )
}
