//! kanegen-runtime: what generated models and library users link.
//!
//! - [`Model`]: the trait every generated model implements (M(t, q) u̇ = f(t, q, u),
//!   Jacobians, outputs), with [`ModelInfo`] and the spin linearisation [`SpinMatrices`].
//! - [`integrate`]: eight integrators behind one trait ([`integrate::Integrator`],
//!   chosen by [`Method`]), the driver [`integrate::simulate`] with dense output and
//!   divergence detection, one step-size controller.
//! - [`linalg`]: the dense solves of the integrators; [`linear_tables`]: table-driven
//!   evaluation of large linear models; [`fields`]: table-driven outputs of large models.
//! - [`analysis`]: frequencies under spin (the gyroscopic eigenproblem), Campbell diagrams,
//!   the rotating-beam reference.
//! - [`problems`]: test problems with known solutions, shared by tests, benches and
//!   examples; [`check`]: finite-difference checks of a model's Jacobians.
//!
//! The crate parses no TOML and generates no code (that is `kanegen-codegen`, used at
//! build time); it has no command line (that is `kanegen-cli`).
//!
//! # Example
//! ```
//! use std::ops::ControlFlow;
//! use kanegen_runtime::integrate::{by_method, simulate, OutputSpec, Run, Settings};
//! use kanegen_runtime::problems::HarmonicOscillator;
//! use kanegen_runtime::Method;
//!
//! let model = HarmonicOscillator::new(2.0);
//! let mut integ = by_method(Method::Radau5, &Settings::default())?;
//! let mut peak: f64 = 0.0;
//! let report = simulate(&model, integ.as_mut(), &Run::new(5.0, OutputSpec::Steps),
//!     &mut |_t, q, _u| { peak = peak.max(q[0].abs()); ControlFlow::Continue(()) }, None)?;
//! assert!(report.stats.steps > 0 && peak > 0.5);
//! # Ok::<(), kanegen_runtime::integrate::IntegrateError>(())
//! ```
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod analysis;
pub mod check;
pub mod fields;
pub mod integrate;
pub mod linalg;
pub mod linear_tables;
pub mod model;
pub mod problems;

pub use kanegen_core::{Method, ModeFamily, Motion, Order, ParseError, TransverseFamily};
pub use model::{Model, ModelInfo, Outputs, SimulationDefaults, SpinMatrices};
