//! The stiffness coefficients of the Kirchhoff plate (docs/physics.md §4), from Young's
//! modulus E, the thickness h and Poisson's ratio ν: the generator's strain energy, its
//! run-time coefficients, the validation's derived-quantity check and the tests' hand
//! formulations all take them from here.
//!
//! The operations and their order are part of the contract: the generator folds these
//! numbers into generated code, and generated code evaluates them (in `const` context,
//! through [`crate::coef::Coef::value`]): both must give the same bits.
//!
//! # Example
//! ```
//! use kanegen_core::plate;
//! let d = plate::rigidity(7.0e10, 0.0025, 0.3);
//! assert!((d - 100.160_256_410_256_4).abs() < 1e-9);
//! ```

/// β1 = E h/(1 − ν²), the membrane stiffness.
pub const fn membrane(e: f64, h: f64, nu: f64) -> f64 {
    e * h / (1.0 - nu * nu)
}

/// β2 = G h = E h/(2(1 + ν)), the in-plane shear stiffness.
pub const fn shear(e: f64, h: f64, nu: f64) -> f64 {
    e / (2.0 * (1.0 + nu)) * h
}

/// β3 = D = E h³/(12(1 − ν²)), the bending stiffness (flexural rigidity). h³ as (h·h)·h,
/// the bits of `h.powi(3)` (a `const fn` cannot call `powi`).
pub const fn rigidity(e: f64, h: f64, nu: f64) -> f64 {
    e * (h * h * h) / (12.0 * (1.0 - nu * nu))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_seed_plate() {
        // Table 1 of the paper: E = 70 GPa, h = 2.5 mm, ν = 0.3.
        let (e, h, nu) = (7.0e10, 0.0025, 0.3);
        assert!((rigidity(e, h, nu) - 7.0e10 * 1.5625e-8 / 10.92).abs() < 1e-9);
        assert!((membrane(e, h, nu) - 1.75e8 / 0.91).abs() < 1e-3);
        assert!((shear(e, h, nu) - 1.75e8 / 2.6).abs() < 1e-3);
        // The power as products is powi(3), bit for bit.
        for (e, h, nu) in [(e, h, nu), (6.8952e10, 0.0367f64, 0.0), (1e3, 1e-6, 0.49)] {
            assert_eq!(
                rigidity(e, h, nu).to_bits(),
                (e * h.powi(3) / (12.0 * (1.0 - nu * nu))).to_bits()
            );
        }
    }
}
