//! Test support shared by every test root and bench of the kanegen workspace.
//!
//! - [`beam_exact`]: the exact frequency equation of a cantilever with a tip mass.
//! - [`hand_dense`]: a hand-written dense formulation of the zero- and first-order
//!   equations (the paper's eq. 23–30 re-derived), the baseline of the benches and an
//!   independent check of the generator.
//! - [`spec`]/[`model_text`]: the project's model files, read and validated by name.
//! - [`scratch`]: a fresh folder per test.
//! - Re-exported from `kanegen_runtime::problems`: the test problems with exact solutions,
//!   the run/error/order helpers and the seeded generator [`Lcg`] (the runtime's own tests
//!   use them from there, so the runtime's dependency tree stays free of the generator).
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod beam_exact;
pub mod hand_dense;

use std::path::PathBuf;

use kanegen_codegen::model::ModelSpec;
pub use kanegen_runtime::problems::{self, Lcg};

/// The repository root (where `models/` is).
pub fn repo_root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// `(models/<name>.toml, its text)`.
///
/// # Panics
/// When the file cannot be read (a test setup error).
pub fn model_text(name: &str) -> (String, String) {
    let file = format!("models/{name}.toml");
    let text =
        std::fs::read_to_string(repo_root().join(&file)).unwrap_or_else(|e| panic!("{file}: {e}"));
    (file, text)
}

/// The validated spec of `models/<name>.toml`.
///
/// # Panics
/// When the file cannot be read or does not validate (a test setup error).
pub fn spec(name: &str) -> ModelSpec {
    let (file, text) = model_text(name);
    kanegen_codegen::model::parse_model(&file, &text)
        .unwrap_or_else(|e| panic!("{file} does not validate: {e:?}"))
}

/// A fresh, empty scratch folder for one test (`tag` names the test file, `name` the
/// test), under the system's temporary folder.
///
/// # Panics
/// When the folder cannot be created.
pub fn scratch(tag: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("kanegen-{tag}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display()));
    d
}

/// (ω, ω̇) of a prescribed model's law at t (`None` for a free hub): the hub state the
/// runtime evaluates the model at.
pub fn spin<M: kanegen_runtime::Model + ?Sized>(model: &M, t: f64) -> Option<(f64, f64)> {
    let info = model.info();
    (!info.motion.is_free()).then(|| {
        let h = info.hub_at(t);
        (h.omega, h.omega_dot)
    })
}

/// The required torque of a prescribed model at time t (`None` when it has none).
pub fn required_torque<M: kanegen_runtime::Model + ?Sized>(
    model: &M,
    t: f64,
    q: &[f64],
    u: &[f64],
    u_dot: &[f64],
) -> Option<f64> {
    let hub = model.info().hub_at(t);
    model
        .capabilities()
        .required_torque
        .map(|r| r.required_torque(hub, q, u, u_dot))
}

/// The torque a wrapper applies at (t, q, u) (`None` when it applies none).
pub fn applied_torque<M: kanegen_runtime::Model + ?Sized>(
    model: &M,
    t: f64,
    q: &[f64],
    u: &[f64],
) -> Option<f64> {
    model
        .capabilities()
        .applied_torque
        .map(|a| a.torque(t, q, u))
}
