//! kanegen: the compiled models of `models/*.toml` and their registry.
//!
//! `build.rs` runs the generator on every model file; each model becomes a module of
//! [`models`] implementing [`kanegen_runtime::Model`]. It is built exactly as a downstream
//! crate is: `build.rs` calls `kanegen_codegen::Builder::new().models_dir("models").compile()`
//! and this file calls [`kanegen_runtime::include_models!`].
//!
//! # Example: a compiled model through the library API
//! ```
//! use kanegen_runtime::simulation::{frequencies, Sampling, Simulation};
//!
//! // models/seed_free_fast.toml: free hub at 1.6 rad/s, tip bent 0.5 m, first order.
//! let model = kanegen::find("seed_free_fast").expect("compiled");
//! let run = Simulation::new(model) // Wilson-θ, h = 1e-3 s from its [simulation] table
//!     .t_end(2.0)
//!     .sampling(Sampling::Every(0.5))
//!     .run()?;
//! assert!(run.completed());
//! let t: Vec<f64> = run.samples.iter().map(|s| s.t).collect();
//! assert_eq!(t, [0.0, 0.5, 1.0, 1.5, 2.0]);
//! assert!((run.samples[0].tip - 0.5).abs() < 1e-12);
//! assert!((run.samples[0].omega - 1.6).abs() < 1e-12);
//!
//! let spectrum = frequencies(model, 1.6)?;
//! assert!(spectrum.modes[0].frequency_hz > 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]
#![forbid(unsafe_code)]
// Clippy's `short_circuit_statement` pass takes ~10 minutes on the generated models (77k
// lines of straight-line code, measured with `cargo clippy --release -p kanegen --lib`:
// 640 s with it, 50 s without); clippy skips a pass only when its lint is allowed for the
// whole crate, so it is allowed here (no hand-written statement of this crate is a bare
// `a && b;`). Every other lint still runs over the generated code.
#![allow(clippy::short_circuit_statement)]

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
