//! kanegen: the compiled models of `models/*.toml` and their registry.
//!
//! `build.rs` runs the generator on every model file; each model becomes a module of
//! [`models`] implementing [`kanegen_runtime::Model`].
#![warn(missing_docs)]
#![forbid(unsafe_code)]

kanegen_runtime::include_models!(
    /// The generated models, one module per `models/<name>.toml`.
    pub mod models
);

pub use kanegen_runtime::Model;

/// Every compiled model, sorted by name.
pub fn all() -> &'static [&'static dyn Model] {
    models::MODELS
}

/// The compiled model named `name`.
pub fn find(name: &str) -> Option<&'static dyn Model> {
    models::MODELS
        .iter()
        .copied()
        .find(|m| m.info().name == name)
}
