//! The spin linearisation of a model's deformation equations: one type for the
//! generator (which derives it), the generated code (which stores it as `static`s) and
//! the runtime's frequency analysis (which reads it).

use crate::grid::Values;

/// The deformation equations linearised about the undeformed state at a constant spin Ω
/// (ω̇ = 0), for the zero- and first-order truncations of the same model:
/// `M q̈ + Ω G q̇ + (K + Ω² C) q = load`. Matrices are `nd × nd`, column-major, over the
/// deformation coordinates only (a free hub's θ and ω excluded).
#[derive(Clone, Debug, PartialEq)]
pub struct SpinMatrices {
    /// Number of deformation coordinates.
    pub nd: usize,
    /// Mass M.
    pub mass: Values,
    /// Gyroscopic matrix G, per unit Ω.
    pub gyroscopic: Values,
    /// Elastic stiffness K.
    pub stiffness: Values,
    /// Spin stiffness C per Ω² of the zero-order model (centrifugal softening only).
    pub spin_zero: Values,
    /// Spin stiffness C per Ω² of the first-order model (softening and dynamic stiffening).
    pub spin_first: Values,
}
