//! Frequencies under spin: linearisation of the deformation equations at a constant hub
//! rate, the quadratic (gyroscopic) eigenproblem, Campbell diagrams, and the validation
//! studies against published tables.
//!
//! The workflow:
//! - [`frequencies::linearize`] turns any compiled [`crate::Model`] into a
//!   [`frequencies::QuadraticSystem`] `M q̈ + C q̇ + K q = 0` at spin Ω, with the generated
//!   Jacobians (zero and first order about the undeformed state, full order about the
//!   steady deformed state found by Newton);
//! - [`spin_system`] does the same from a model's [`SpinMatrices`]
//!   (`M q̈ + Ω G q̇ + (K + Ω² C) q = 0`), compiled or derived in-process;
//! - [`frequencies::solve`] solves the quadratic eigenproblem in first-order state-space
//!   form and reports every mode as a [`frequencies::Mode`] (Hz, negative when divergent);
//! - [`campbell::Campbell`] sweeps a spin range for zero and first order side by side;
//! - [`beam`] is an independent reference (power-series solution of the rotating
//!   Euler–Bernoulli cantilever); the validation studies that derive model variants
//!   with the generator live in `kanegen-cli`.

pub mod beam;
pub mod campbell;
pub mod frequencies;

use std::fmt;

use crate::SpinMatrices;

/// An analysis that could not be carried out. `Display` words it for a user.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum AnalysisError {
    /// An argument outside what the analysis accepts (the message names it and the range).
    InvalidInput(String),
    /// A matrix or vector of the wrong size, or with a non-finite entry.
    Dimension(String),
    /// The mass matrix is singular.
    SingularMass,
    /// An iteration did not converge (which one).
    NoConvergence(String),
    /// No steady deformed state: Newton failed or the stiffness is singular (a divergence
    /// speed); the message names the model and the spin.
    NoSteadyState(String),
    /// The model lacks what the analysis needs (e.g. spin matrices).
    Unsupported(String),
    /// A failure outside the analysis proper, from an application built on it (writing
    /// or drawing its results).
    Other(String),
}

impl fmt::Display for AnalysisError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AnalysisError::InvalidInput(m)
            | AnalysisError::Dimension(m)
            | AnalysisError::NoSteadyState(m)
            | AnalysisError::Unsupported(m)
            | AnalysisError::Other(m) => f.write_str(m),
            AnalysisError::SingularMass => f.write_str("the mass matrix is singular"),
            AnalysisError::NoConvergence(what) => write!(f, "{what} did not converge"),
        }
    }
}

impl std::error::Error for AnalysisError {}

impl From<String> for AnalysisError {
    fn from(s: String) -> Self {
        AnalysisError::Other(s)
    }
}

/// Which truncation of the spin matrices to use (docs/physics.md §5).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Truncation {
    /// No foreshortening: centrifugal softening only.
    Zero,
    /// Kane/Yoo first order: softening and dynamic stiffening.
    First,
}

impl Truncation {
    /// `zero` | `first`.
    pub fn as_str(self) -> &'static str {
        match self {
            Truncation::Zero => "zero",
            Truncation::First => "first",
        }
    }
}

/// The quadratic system `M q̈ + Ω G q̇ + (K + Ω² C) q = 0` of `sm` at spin `omega`.
///
/// # Errors
/// Matrices whose lengths are not `nd²`.
pub fn spin_system(
    sm: &SpinMatrices,
    truncation: Truncation,
    omega: f64,
) -> Result<frequencies::QuadraticSystem, AnalysisError> {
    let n = sm.nd;
    let spin = match truncation {
        Truncation::Zero => &sm.spin_zero,
        Truncation::First => &sm.spin_first,
    };
    for (what, m) in [
        ("mass", &sm.mass),
        ("gyroscopic", &sm.gyroscopic),
        ("stiffness", &sm.stiffness),
        ("spin stiffness", spin),
    ] {
        if m.len() != n * n {
            return Err(AnalysisError::Dimension(format!(
                "the {what} matrix has {} entries, expected {n}² = {}",
                m.len(),
                n * n
            )));
        }
    }
    let mat = |s: &[f64]| nalgebra::DMatrix::from_column_slice(n, n, s);
    Ok(frequencies::QuadraticSystem {
        mass: mat(&sm.mass),
        damping: mat(&sm.gyroscopic) * omega,
        stiffness: mat(&sm.stiffness) + mat(spin) * (omega * omega),
    })
}
