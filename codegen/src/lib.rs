//! kanegen-codegen: from a TOML model of a hub with a cantilevered plate to specialised
//! Rust code for its Kane equations.
//!
//! The pipeline, one stage after another:
//! [`model`] (TOML → a validated [`model::ModelSpec`]) → [`plan`] (every strategy decision,
//! from the model's shape) → the derivation ([`internal::kane`] on the expression graph of
//! [`internal::expr`]: kinematics, partial velocities, generalized forces) → CSE
//! ([`internal::optimize`]) → emission ([`internal::emit`], formatted Rust).
//! [`Derived`] holds a model's spec, plan and derivation for whatever reads them: the
//! emitter, and the CLI's interpreter of model files given by path.
//!
//! Public API: [`Builder`] (what a `build.rs` calls), [`generate`] (one file's text to
//! Rust), [`model::check_files`] (validation with located errors) and [`Derived`]; the
//! stages themselves are in [`internal`] (no stability promise).
//!
//! [`generate`] runs the whole pipeline on one file's text; [`Builder`] is what a
//! `build.rs` calls ([`build_models`] is the same without options).
//!
//! # Use it from your own crate
//!
//! `Cargo.toml`: `kanegen-codegen` as a build-dependency, `kanegen-runtime` as a
//! dependency. `build.rs`, with the model files in `models/*.toml`:
//!
//! ```no_run
//! fn main() -> Result<(), kanegen_codegen::Error> {
//!     kanegen_codegen::Builder::new().compile().map(drop)
//! }
//! ```
//!
//! The crate's code (`kanegen_runtime::include_models!` includes `OUT_DIR/registry.rs`):
//!
//! ```ignore
//! kanegen_runtime::include_models!(mod models);
//! for model in models::MODELS {
//!     println!("{}", model.info().name);
//! }
//! ```
//!
//! A bad model file fails the build with every problem located (file, line:column, key,
//! what is allowed); [`Error`]'s `Debug` is its message, so `?` in `main` prints it as is.
#![warn(missing_docs)]
#![forbid(unsafe_code)]

mod builder;
mod derived;
pub mod internal;
pub mod model;
pub mod plan;
use internal::kane::DeriveOptions;
pub use kanegen_core::{grid, modes, quadrature};

pub use builder::{Builder, Compiled, Snapshots};
pub use derived::Derived;

use std::fmt;
use std::path::{Path, PathBuf};

/// An error of the generator: the model file's problems, I/O, the builder's configuration
/// or a stale snapshot. `Debug` prints the same message as `Display` (what a build script
/// returning `Result<(), Error>` shows).
#[non_exhaustive]
pub enum Error {
    /// The model file is invalid (every problem found, located).
    Model(Vec<model::ModelError>),
    /// A validated model the generator could not turn into code: a derived quantity out
    /// of range (naming the key that caused it) or an internal failure, never a panic.
    Generate {
        /// The model file.
        file: String,
        /// The dotted key that caused it, when known.
        key: Option<String>,
        /// What went wrong.
        message: String,
    },
    /// Reading a model or writing an output failed.
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The [`Builder`] cannot run as configured (no output folder, no model files).
    Config(String),
    /// A snapshot differs from the generated code ([`Snapshots::Check`]).
    Snapshot {
        /// The snapshot file.
        path: PathBuf,
        /// What differs and how to refresh it.
        detail: String,
    },
}

impl fmt::Debug for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Model(errs) => {
                for (i, e) in errs.iter().enumerate() {
                    if i > 0 {
                        writeln!(f)?;
                    }
                    write!(f, "{e}")?;
                }
                Ok(())
            }
            Error::Generate { file, key, message } => {
                write!(f, "{file}: ")?;
                if let Some(k) = key {
                    write!(f, "key `{k}`: ")?;
                }
                write!(f, "{message}")
            }
            Error::Io { path, source } => write!(f, "{}: {source}", path.display()),
            Error::Config(message) => f.write_str(message),
            Error::Snapshot { path, detail } => write!(f, "{}: {detail}", path.display()),
        }
    }
}

impl std::error::Error for Error {}

/// A generated model: its validated spec and the Rust source.
pub struct Generated {
    /// The validated model.
    pub spec: model::ModelSpec,
    /// The formatted source of `generated/<name>.rs`.
    pub source: String,
}

/// Run the whole pipeline on one model file's text. `file` names the file in messages
/// and in the `@generated` header (use the path relative to the repository, e.g.
/// `models/seed_free_fast.toml`), and gives the default model name.
///
/// # Errors
/// [`Error::Model`] with every validation problem of the file.
pub fn generate(file: &str, text: &str) -> Result<Generated, Error> {
    generate_with(file, text, DeriveOptions::default())
}

/// [`generate`] with explicit derivation options.
///
/// # Errors
/// As [`generate`].
pub fn generate_with(file: &str, text: &str, opts: DeriveOptions) -> Result<Generated, Error> {
    let spec = model::parse_model(file, text).map_err(Error::Model)?;
    try_generate_spec(spec, file, text, opts)
}

/// [`generate_spec`] that never panics: the spec's derived quantities are checked first
/// ([`model::check_derived`], an error naming the key), and any failure of an internal
/// invariant of the derivation or the emitter becomes [`Error::Generate`].
///
/// # Errors
/// [`Error::Generate`] naming the file (and the key, when one caused it).
pub fn try_generate_spec(
    spec: model::ModelSpec,
    file: &str,
    text: &str,
    opts: DeriveOptions,
) -> Result<Generated, Error> {
    if let Err(e) = model::check_derived(&spec) {
        return Err(Error::Generate {
            file: file.to_owned(),
            key: Some(e.key),
            message: e.message,
        });
    }
    // The checks above and in `model` keep every input-dependent failure out of the
    // pipeline; this is the net for a broken internal invariant, so that a model file can
    // never crash the build script or `kanegen` with a panic.
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        generate_spec(spec, file, text, opts)
    }))
    .map_err(|payload| {
        let what = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("unknown failure");
        Error::Generate {
            file: file.to_owned(),
            key: None,
            message: format!(
                "internal error of the generator ({what}); the model passed validation, so \
                 this is a kanegen bug: please report it with the model file"
            ),
        }
    })
}

/// The code of an already validated model (`file` and `text` go into the header and the
/// embedded `SOURCE`).
pub fn generate_spec(
    spec: model::ModelSpec,
    file: &str,
    text: &str,
    opts: DeriveOptions,
) -> Generated {
    // The plan decides outputs (symbolic or by tables) and values (named or folded).
    let derived = Derived::new(spec, opts);
    let source = derived.emit(file, text);
    Generated {
        spec: derived.spec,
        source,
    }
}

/// The model files of a folder (`*.toml`), sorted by file name.
///
/// # Errors
/// [`Error::Io`] when the folder cannot be read.
pub fn model_files(dir: &Path) -> Result<Vec<PathBuf>, Error> {
    let rd = std::fs::read_dir(dir).map_err(|source| Error::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut files = Vec::new();
    for entry in rd {
        let entry = entry.map_err(|source| Error::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        let p = entry.path();
        if p.extension().is_some_and(|e| e == "toml") {
            files.push(p);
        }
    }
    files.sort();
    Ok(files)
}

/// Write `contents` to `path` atomically (temporary file in the same folder, then rename),
/// and only when it differs, so unchanged outputs keep their timestamps.
///
/// # Errors
/// [`Error::Io`] naming the file.
pub fn write_if_changed(path: &Path, contents: &str) -> Result<(), Error> {
    if std::fs::read_to_string(path).is_ok_and(|old| old == contents) {
        return Ok(());
    }
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let tmp = path.with_extension("rs.tmp");
    std::fs::write(&tmp, contents).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// Generate every model of `models_dir` (files named relative to `root` in messages)
/// into `out_dir`: `<name>.rs` per model and `registry.rs`. Returns the model files read.
///
/// Every file is validated before anything is written, so a bad model leaves no
/// half-written output. [`Builder`] does the same with options and prints the
/// `cargo:rerun-if-changed` lines.
///
/// # Errors
/// All model errors of all files, or the first I/O error.
pub fn build_models(root: &Path, models_dir: &Path, out_dir: &Path) -> Result<Vec<PathBuf>, Error> {
    let (files, generated) = builder::generate_dir(root, models_dir)?;
    builder::write_outputs(out_dir, &generated)?;
    Ok(files)
}
