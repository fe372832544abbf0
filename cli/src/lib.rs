//! kanegen-cli: the `kanegen` application over a registry of compiled models.
//!
//! The root package's `main.rs` is one call, [`run`], with the models its `build.rs`
//! generated. Everything a user types lives here: the command line ([`app`]), the paper's
//! scenes ([`demo`]), the campaigns ([`stability`], [`workprecision`]), the validation
//! studies that derive model variants with the generator ([`validation`]), and the
//! writers ([`output`]: atomic files, CSV, SVG; [`plot`]: analysis charts).
//!
//! Library crates below it stay free of CLI wording: `kanegen-runtime` returns typed
//! errors and this crate words them.
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod analysis;
pub mod app;
pub mod bode;
pub mod demo;
pub mod figure;
pub mod interpreted;
pub mod linearize;
pub mod output;
pub mod plot;
pub mod registry;
pub mod scene;
pub mod simulate;
pub mod stability;
pub mod sweep;
pub mod validation;
pub mod workprecision;

pub use app::run;
pub use registry::Registry;
