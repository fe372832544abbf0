//! The coefficients through which a model file's values enter the equations
//! (docs/physics.md §12), and the arithmetic that turns values into the numbers a
//! generated program reads — one definition for the generator, for generated code (in
//! `const` context, so that rustc folds them) and for models with run-time parameters
//! (per parameter set).
//!
//! The derivation never sees a key on its own: a and b enter every modal integral as
//! integer powers (a, 1/a, b, 1/b), E, h and ν the strain energy through six stiffness
//! coefficients (β1, 2νβ1, β2, β3 = D, 2νβ3, 2(1−ν)β3), and ρ, J, r0, α, β as themselves.
//! A term of a generated program reads a *compound*: the term's number (a modal integral
//! of the mode set, which no value of the model file changes) times a product of these
//! coefficients ([`compound`]). The inverse of a constant mass matrix is taken per value
//! set by [`invert`], and its products with the compounds — the gains — by [`gains`].
//!
//! Every function here is a `const fn` using only +, −, ×, ÷ (IEEE-exact in rustc's
//! constant evaluation as at run time): a value computed at compile time is bit for bit
//! the one the generator or a run-time parameter set computes.

use crate::Parameter;
use crate::plate::{membrane, rigidity, shear};

/// A quantity formed from the plate, hub and damping keys that enters the equations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Coef {
    /// a.
    A,
    /// 1/a.
    InvA,
    /// b.
    B,
    /// 1/b.
    InvB,
    /// ρ.
    Rho,
    /// J.
    J,
    /// r0.
    R0,
    /// β1 = E h/(1 − ν²) (membrane).
    Beta1,
    /// 2ν β1.
    Beta1Nu,
    /// β2 = G h = E h/(2(1 + ν)) (shear).
    Beta2,
    /// β3 = D = E h³/(12(1 − ν²)) (bending).
    Beta3,
    /// 2ν β3.
    Beta3Nu,
    /// 2(1 − ν) β3 (twist).
    Beta3Twist,
    /// α of `[damping]`.
    Alpha,
    /// β of `[damping]`.
    BetaDamping,
}

const STIFFNESS: &[Parameter] = &[
    Parameter::YoungsModulus,
    Parameter::PlateThickness,
    Parameter::PoissonRatio,
];

/// The ten values [`Coef::value`] reads, in [`Parameter::ALL`] order.
pub type Values = [f64; 10];

/// The value of key `p` in `v`.
pub const fn value_of(v: &Values, p: Parameter) -> f64 {
    v[p as usize]
}

impl Coef {
    /// Every coefficient, in the order their symbols are created.
    pub const ALL: [Coef; 15] = [
        Coef::A,
        Coef::InvA,
        Coef::B,
        Coef::InvB,
        Coef::Rho,
        Coef::J,
        Coef::R0,
        Coef::Beta1,
        Coef::Beta1Nu,
        Coef::Beta2,
        Coef::Beta3,
        Coef::Beta3Nu,
        Coef::Beta3Twist,
        Coef::Alpha,
        Coef::BetaDamping,
    ];

    /// The symbol's name in the generated code.
    pub const fn name(self) -> &'static str {
        match self {
            Coef::A => "c_a",
            Coef::InvA => "c_inv_a",
            Coef::B => "c_b",
            Coef::InvB => "c_inv_b",
            Coef::Rho => "c_rho",
            Coef::J => "c_hub_inertia",
            Coef::R0 => "c_hub_radius",
            Coef::Beta1 => "c_beta1",
            Coef::Beta1Nu => "c_beta1_nu",
            Coef::Beta2 => "c_beta2",
            Coef::Beta3 => "c_beta3",
            Coef::Beta3Nu => "c_beta3_nu",
            Coef::Beta3Twist => "c_beta3_twist",
            Coef::Alpha => "c_alpha",
            Coef::BetaDamping => "c_beta_damping",
        }
    }

    /// What it is, in the notation of docs/physics.md.
    pub const fn symbol(self) -> &'static str {
        match self {
            Coef::A => "a",
            Coef::InvA => "1/a",
            Coef::B => "b",
            Coef::InvB => "1/b",
            Coef::Rho => "ρ",
            Coef::J => "J",
            Coef::R0 => "r0",
            Coef::Beta1 => "β1",
            Coef::Beta1Nu => "2νβ1",
            Coef::Beta2 => "β2",
            Coef::Beta3 => "D",
            Coef::Beta3Nu => "2νD",
            Coef::Beta3Twist => "2(1−ν)D",
            Coef::Alpha => "α",
            Coef::BetaDamping => "β",
        }
    }

    /// The keys it is formed from.
    pub const fn depends_on(self) -> &'static [Parameter] {
        match self {
            Coef::A | Coef::InvA => &[Parameter::PlateLength],
            Coef::B | Coef::InvB => &[Parameter::PlateWidth],
            Coef::Rho => &[Parameter::ArealDensity],
            Coef::J => &[Parameter::HubInertia],
            Coef::R0 => &[Parameter::HubRadius],
            Coef::Alpha => &[Parameter::MassProportional],
            Coef::BetaDamping => &[Parameter::StiffnessProportional],
            _ => STIFFNESS,
        }
    }

    /// Its value from the keys' values `v` ([`Parameter::ALL`] order).
    pub const fn value(self, v: &Values) -> f64 {
        let (e, h, nu) = (
            value_of(v, Parameter::YoungsModulus),
            value_of(v, Parameter::PlateThickness),
            value_of(v, Parameter::PoissonRatio),
        );
        match self {
            Coef::A => value_of(v, Parameter::PlateLength),
            Coef::InvA => 1.0 / value_of(v, Parameter::PlateLength),
            Coef::B => value_of(v, Parameter::PlateWidth),
            Coef::InvB => 1.0 / value_of(v, Parameter::PlateWidth),
            Coef::Rho => value_of(v, Parameter::ArealDensity),
            Coef::J => value_of(v, Parameter::HubInertia),
            Coef::R0 => value_of(v, Parameter::HubRadius),
            Coef::Beta1 => membrane(e, h, nu),
            Coef::Beta1Nu => 2.0 * nu * membrane(e, h, nu),
            Coef::Beta2 => shear(e, h, nu),
            Coef::Beta3 => rigidity(e, h, nu),
            Coef::Beta3Nu => 2.0 * nu * rigidity(e, h, nu),
            Coef::Beta3Twist => 2.0 * (1.0 - nu) * rigidity(e, h, nu),
            Coef::Alpha => value_of(v, Parameter::MassProportional),
            Coef::BetaDamping => value_of(v, Parameter::StiffnessProportional),
        }
    }
}

/// `x` to the power `n` by `n − 1` multiplications in order (x·x·…·x): the one spelling of
/// a power for compounds (`powi` is not a `const fn`, and its bits for n ≥ 4 are not these).
pub const fn power(x: f64, n: u32) -> f64 {
    if n == 0 {
        return 1.0;
    }
    let mut acc = x;
    let mut k = 1;
    while k < n {
        acc *= x;
        k += 1;
    }
    acc
}

/// A compound coefficient: `number` times Π c\[i\]^e over `factors` = (index into `c`,
/// exponent), multiplied in order, each factor [`power`]ed.
pub const fn compound(number: f64, factors: &[(usize, u32)], c: &[f64]) -> f64 {
    let mut acc = number;
    let mut k = 0;
    while k < factors.len() {
        let (i, e) = factors[k];
        acc *= power(c[i], e);
        k += 1;
    }
    acc
}

/// The inverse of the column-major n × n matrix `a` into `out`, by Gauss–Jordan
/// elimination with partial pivoting (exact zeros stay exact: a diagonal matrix gives its
/// reciprocals); `work` (n × n) is overwritten. `false` when the matrix is singular (a
/// zero pivot) or not finite.
pub const fn invert(a: &[f64], n: usize, work: &mut [f64], out: &mut [f64]) -> bool {
    let mut k = 0;
    while k < n * n {
        if !a[k].is_finite() {
            return false;
        }
        work[k] = a[k];
        out[k] = if k % (n + 1) == 0 { 1.0 } else { 0.0 };
        k += 1;
    }
    let mut col = 0;
    while col < n {
        // The largest pivot (the last of equals, as `Iterator::max_by` picks it).
        let mut piv = col;
        let mut r = col + 1;
        while r < n {
            if work[r + col * n].abs() >= work[piv + col * n].abs() {
                piv = r;
            }
            r += 1;
        }
        if work[piv + col * n] == 0.0 {
            return false;
        }
        if piv != col {
            let mut c = 0;
            while c < n {
                let (x, y) = (piv + c * n, col + c * n);
                let t = work[x];
                work[x] = work[y];
                work[y] = t;
                let t = out[x];
                out[x] = out[y];
                out[y] = t;
                c += 1;
            }
        }
        let d = work[col + col * n];
        let mut c = 0;
        while c < n {
            work[col + c * n] /= d;
            out[col + c * n] /= d;
            c += 1;
        }
        let mut r = 0;
        while r < n {
            let f = work[r + col * n];
            if r != col && f != 0.0 {
                let mut c = 0;
                while c < n {
                    work[r + c * n] -= f * work[col + c * n];
                    out[r + c * n] -= f * out[col + c * n];
                    c += 1;
                }
            }
            r += 1;
        }
        col += 1;
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn powers_and_compounds_multiply_in_order() {
        assert_eq!(power(3.0, 0), 1.0);
        assert_eq!(power(1.1, 4), 1.1 * 1.1 * 1.1 * 1.1);
        let c = [2.0, 0.5, 3.0];
        assert_eq!(
            compound(1.5, &[(0, 2), (2, 1)], &c),
            1.5 * (2.0 * 2.0) * 3.0
        );
        assert_eq!(compound(-0.25, &[], &c), -0.25);
    }

    #[test]
    fn values_follow_the_keys() {
        let mut v = [0.0; 10];
        for (i, p) in Parameter::ALL.iter().enumerate() {
            v[i] = 1.0 + i as f64;
            assert_eq!(value_of(&v, *p), v[i], "{p}");
        }
        assert_eq!(Coef::InvA.value(&v), 1.0);
        assert_eq!(Coef::InvB.value(&v), 0.5);
        let (e, h, nu) = (v[3], v[2], v[4]);
        assert_eq!(
            Coef::Beta3Twist.value(&v),
            2.0 * (1.0 - nu) * (e * h * h * h / (12.0 * (1.0 - nu * nu)))
        );
    }

    #[test]
    fn inverse_of_a_small_matrix_and_of_a_singular_one() {
        // [[4, 1], [2, 3]] (column-major [4, 2, 1, 3]): inverse [[3, -1], [-2, 4]] / 10.
        let (mut w, mut inv) = ([0.0; 4], [0.0; 4]);
        assert!(invert(&[4.0, 2.0, 1.0, 3.0], 2, &mut w, &mut inv));
        let want = [0.3, -0.2, -0.1, 0.4];
        for (x, y) in inv.iter().zip(want) {
            assert!((x - y).abs() < 1e-15, "{inv:?}");
        }
        // A diagonal matrix: reciprocals, exact zeros.
        assert!(invert(&[2.0, 0.0, 0.0, 8.0], 2, &mut w, &mut inv));
        assert_eq!(inv, [0.5, 0.0, 0.0, 0.125]);
        assert!(!invert(&[1.0, 2.0, 2.0, 4.0], 2, &mut w, &mut inv));
        assert!(!invert(&[f64::NAN, 0.0, 0.0, 1.0], 2, &mut w, &mut inv));
    }

    #[test]
    fn the_const_functions_evaluate_in_const_context() {
        const INV: [f64; 4] = {
            let (mut w, mut out) = ([0.0; 4], [0.0; 4]);
            assert!(invert(&[1.0, 0.0, 0.0, 4.0], 2, &mut w, &mut out));
            out
        };
        assert_eq!(INV, [1.0, 0.0, 0.0, 0.25]);
        const D: f64 = Coef::Beta3.value(&[1.0, 1.0, 0.0025, 7e10, 0.3, 1.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(D, rigidity(7e10, 0.0025, 0.3));
    }
}
