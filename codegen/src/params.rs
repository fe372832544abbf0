//! Run-time parameters (docs/physics.md §12): the coefficients through which the keys of
//! `[parameters] runtime` enter the derived equations.
//!
//! A listed key does not become one symbol: the derivation sees the quantities it forms.
//! a and b enter every modal integral as integer powers (symbols a, 1/a, b, 1/b); E, h
//! and ν enter the strain energy through six stiffness coefficients (β1, 2νβ1, β2, β3,
//! 2νβ3, 2(1−ν)β3); ρ, J, r0, α and β enter as themselves. A coefficient is a symbol
//! when any key it is formed from is listed, a number otherwise; the generated code
//! computes the symbolic ones once from the parameter values ([`Coef::tokens`]).

use kanegen_core::{Parameter, plate};
use proc_macro2::TokenStream;
use quote::quote;

use crate::model::ModelSpec;

/// A quantity formed from the plate, hub and damping keys that enters the equations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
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
    pub fn name(self) -> &'static str {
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

    /// The keys it is formed from.
    pub fn depends_on(self) -> &'static [Parameter] {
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

    /// True when `spec` keeps this coefficient a symbol.
    pub fn symbolic_in(self, spec: &ModelSpec) -> bool {
        self.depends_on().iter().any(|p| spec.is_runtime(*p))
    }

    /// Its value from the keys' values (`value(p)`), the arithmetic of [`Coef::tokens`].
    pub fn value_with(self, value: impl Fn(Parameter) -> f64) -> f64 {
        let (e, h, nu) = (
            value(Parameter::YoungsModulus),
            value(Parameter::PlateThickness),
            value(Parameter::PoissonRatio),
        );
        match self {
            Coef::A => value(Parameter::PlateLength),
            Coef::InvA => 1.0 / value(Parameter::PlateLength),
            Coef::B => value(Parameter::PlateWidth),
            Coef::InvB => 1.0 / value(Parameter::PlateWidth),
            Coef::Rho => value(Parameter::ArealDensity),
            Coef::J => value(Parameter::HubInertia),
            Coef::R0 => value(Parameter::HubRadius),
            Coef::Beta1 => plate::membrane(e, h, nu),
            Coef::Beta1Nu => 2.0 * nu * plate::membrane(e, h, nu),
            Coef::Beta2 => plate::shear(e, h, nu),
            Coef::Beta3 => plate::rigidity(e, h, nu),
            Coef::Beta3Nu => 2.0 * nu * plate::rigidity(e, h, nu),
            Coef::Beta3Twist => 2.0 * (1.0 - nu) * plate::rigidity(e, h, nu),
            Coef::Alpha => value(Parameter::MassProportional),
            Coef::BetaDamping => value(Parameter::StiffnessProportional),
        }
    }

    /// Its value in `spec`.
    pub fn value(self, spec: &ModelSpec) -> f64 {
        self.value_with(|p| spec.parameter_value(p))
    }

    /// The Rust expression of [`Coef::value_with`], reading each key from `key(p)`
    /// (called only for the keys the coefficient is formed from). The stiffness
    /// coefficients spell `kanegen_core::plate`'s operations in the same order, so that a
    /// model's `with_parameters` at the file's values is bit for bit the folded model (the
    /// generated code names only the runtime's API, and the snapshots pin this text).
    pub fn tokens(self, mut key: impl FnMut(Parameter) -> TokenStream) -> TokenStream {
        match self {
            Coef::A
            | Coef::B
            | Coef::Rho
            | Coef::J
            | Coef::R0
            | Coef::Alpha
            | Coef::BetaDamping => key(self.depends_on()[0]),
            Coef::InvA | Coef::InvB => {
                let k = key(self.depends_on()[0]);
                quote!(1.0 / #k)
            }
            _ => {
                let (e, h, nu) = (
                    key(Parameter::YoungsModulus),
                    key(Parameter::PlateThickness),
                    key(Parameter::PoissonRatio),
                );
                let beta1 = quote!((#e * #h / (1.0 - #nu * #nu)));
                let beta3 = quote!((#e * #h.powi(3) / (12.0 * (1.0 - #nu * #nu))));
                match self {
                    Coef::Beta1 => beta1,
                    Coef::Beta1Nu => quote!(2.0 * #nu * #beta1),
                    Coef::Beta2 => quote!(#e / (2.0 * (1.0 + #nu)) * #h),
                    Coef::Beta3 => beta3,
                    Coef::Beta3Nu => quote!(2.0 * #nu * #beta3),
                    _ => quote!(2.0 * (1.0 - #nu) * #beta3),
                }
            }
        }
    }
}

/// The symbolic coefficients of `spec`, in [`Coef::ALL`] order (empty when nothing is listed).
pub fn symbolic_coefficients(spec: &ModelSpec) -> Vec<Coef> {
    Coef::ALL
        .into_iter()
        .filter(|c| c.symbolic_in(spec))
        .collect()
}
