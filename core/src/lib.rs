//! kanegen-core: the vocabulary that kanegen's generator (`kanegen-codegen`) and its
//! runtime (`kanegen-runtime`) share, defined once.
//!
//! - [`Order`], [`Motion`], [`Method`], [`ModeFamily`], [`TransverseFamily`]: one enum each, with the spelling
//!   used in model files and on the command line ([`std::fmt::Display`] and
//!   [`std::str::FromStr`] agree, and `ALL` lists the values in the order users see them).
//! - [`modes`]: the assumed-mode functions of the plate (clamped-free and free-free beam
//!   functions, stretch sines, foreshortening kernels) and the quadrature of their
//!   products ([`modes::Integrator1D`]).
//! - [`quadrature`]: the one Gauss–Legendre rule and its integration matrix.
//! - [`SpinMatrices`]: the spin linearisation the generator derives and the runtime
//!   analyses.
//! - [`TorqueLaw`]: the hub torque laws of `[hub.torque]` as data.
//! - [`schema`]: every key of a model file, once — path, unit, rule, default, kind —
//!   read by the validation, `--set`, [`Parameter`] and README's key table.
//! - [`plate`]: the plate's stiffness coefficients (D = E h³/12(1−ν²), β1, β2), defined
//!   once for the generator, its checks and the tests.
//! - [`grid`]: the output tables (tensor grid, mode values at the nodes) from which the
//!   runtime evaluates tip deflection, energy and momentum of large models.
//!
//! The crate has no dependencies: the generator adds syn/quote/toml on top, the runtime
//! nalgebra, and neither depends on the other.
//!
//! # Example
//! ```
//! use kanegen_core::{Method, Order};
//! let m: Method = "radau5".parse()?;
//! assert!(m.is_adaptive() && !m.is_explicit());
//! assert_eq!(Order::First.to_string(), "first");
//! # Ok::<(), kanegen_core::ParseError>(())
//! ```
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod coef;
pub mod gains;
pub mod grid;
pub mod modes;
pub mod plate;
pub mod quadrature;
pub mod schema;
pub mod spin;
pub mod torque;

pub use spin::SpinMatrices;
pub use torque::TorqueLaw;

use std::fmt;
use std::str::FromStr;

/// A word that is not one of an enum's spellings.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseError {
    /// What was being parsed (`order`, `motion`, `integrator`, `mode family`).
    pub what: &'static str,
    /// The word given.
    pub given: String,
    /// The accepted spellings, in order.
    pub allowed: &'static [&'static str],
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "unknown {} `{}`; expected one of: {}",
            self.what,
            self.given,
            self.allowed.join(", ")
        )
    }
}

impl std::error::Error for ParseError {}

/// Defines a fieldless enum with one spelling per variant, `ALL`, `NAMES`, `as_str`,
/// `Display` and `FromStr` from a single list.
macro_rules! spelled_enum {
    (
        $(#[$meta:meta])*
        $name:ident, $what:literal {
            $( $(#[$vmeta:meta])* $variant:ident => $spelling:literal ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum $name {
            $( $(#[$vmeta])* $variant ),+
        }

        impl $name {
            /// Every value, in the order users see them listed.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];
            /// The spellings of [`Self::ALL`], in the same order.
            pub const NAMES: &'static [&'static str] = &[$($spelling),+];

            /// The spelling used in model files and on the command line.
            pub const fn as_str(self) -> &'static str {
                match self {
                    $($name::$variant => $spelling),+
                }
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.as_str())
            }
        }

        impl FromStr for $name {
            type Err = ParseError;
            fn from_str(s: &str) -> Result<Self, ParseError> {
                match s {
                    $($spelling => Ok($name::$variant),)+
                    _ => Err(ParseError {
                        what: $what,
                        given: s.to_owned(),
                        allowed: $name::NAMES,
                    }),
                }
            }
        }
    };
}

spelled_enum! {
    /// Order of approximation (docs/physics.md, "Orders of approximation").
    /// TOML: `order = "zero" | "first" | "full" | "nonlinear"`.
    Order, "order" {
        /// Traditional linear model: no foreshortening, degree ≤ 1 in the deformation.
        Zero => "zero",
        /// Kane/Yoo first-order model: foreshortening kept, degree ≤ 1 in the deformation.
        First => "first",
        /// Nothing truncated (the paper's second-order geometry).
        Full => "full",
        /// The geometry carried one order further (quartic foreshortening, curvature and
        /// membrane shear of the deflection; docs/physics.md §16), T and U to degree 4.
        Nonlinear => "nonlinear",
    }
}

impl Order {
    /// Whether the equations keep terms beyond degree 1 in the deformation (full and
    /// nonlinear): their mass matrix depends on q and their equilibrium under spin is a
    /// deformed state.
    pub const fn is_nonlinear_in_state(self) -> bool {
        matches!(self, Order::Full | Order::Nonlinear)
    }
}

spelled_enum! {
    /// One of the three assumed-mode families of the plate, in coordinate order.
    ModeFamily, "mode family" {
        /// In-plane stretch s along x (φ1 = sine in ξ × G_n(η)).
        StretchX => "stretch_x",
        /// In-plane stretch r along y (φ2: the same functions as stretch_x).
        StretchY => "stretch_y",
        /// Transverse deflection u3 (φ3 = clamped-free C_m(ξ) × free-free F_n(η)).
        Transverse => "transverse",
    }
}

spelled_enum! {
    /// The basis of the transverse family (docs/physics.md §3 and §13).
    /// TOML: `[modes] transverse_family = "beam" | "polynomial"` (default `"beam"`).
    #[derive(Default)]
    TransverseFamily, "transverse family" {
        /// Beam-function products C_m(ξ) F_n(η) (docs/physics.md §3).
        #[default]
        Beam => "beam",
        /// Polynomials X_m(ξ) Y_n(η) = ξ² P_{m−1}(2ξ − 1) · P_{n−1}(2η − 1) (shifted
        /// Legendre; docs/physics.md §13): the span of ξ^(i+1) η^j.
        Polynomial => "polynomial",
    }
}

spelled_enum! {
    /// A time-integration method of the runtime. TOML `[simulation] integrator` and
    /// `kanegen simulate --integrator`.
    Method, "integrator" {
        /// Wilson-θ (the paper's method), fixed step.
        WilsonTheta => "wilson-theta",
        /// Newmark average acceleration, fixed step.
        Newmark => "newmark",
        /// Hilber–Hughes–Taylor α, fixed step.
        Hht => "hht",
        /// Chung–Hulbert generalized-α, fixed step.
        GeneralizedAlpha => "generalized-alpha",
        /// Classical Runge–Kutta of order 4, fixed step.
        Rk4 => "rk4",
        /// Dormand–Prince 5(4), adaptive.
        Dopri5 => "dopri5",
        /// Dormand–Prince 8(5,3), adaptive.
        Dop853 => "dop853",
        /// Radau IIA of order 5, adaptive, L-stable.
        Radau5 => "radau5",
        /// Radau IIA of order 9 (five stages), adaptive, L-stable.
        Radau9 => "radau9",
        /// `radau5` through a prescribed spin-up ramp, then the exact solution of the
        /// constant linear system after it (linear constant-mass scenes; else `radau5`).
        ExactLinear => "exact-linear",
    }
}

impl Method {
    /// True for the methods that choose their own steps (they take `rtol`/`atol`, not a
    /// fixed step).
    pub const fn is_adaptive(self) -> bool {
        matches!(
            self,
            Method::Dopri5 | Method::Dop853 | Method::Radau5 | Method::Radau9 | Method::ExactLinear
        )
    }

    /// True for the explicit methods (stability-limited on stiff models).
    pub const fn is_explicit(self) -> bool {
        matches!(self, Method::Rk4 | Method::Dopri5 | Method::Dop853)
    }

    /// True for the second-order structural methods (Wilson-θ and the Newmark family).
    pub const fn is_structural(self) -> bool {
        matches!(
            self,
            Method::WilsonTheta | Method::Newmark | Method::Hht | Method::GeneralizedAlpha
        )
    }
}

/// How the hub moves (docs/physics.md, "The system").
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motion {
    /// Prescribed spin-up law (paper eq. 31): ω = Ω/T (t − T/(2π) sin(2πt/T)) for t ≤ T,
    /// Ω after.
    SpinUp {
        /// Ω, rad/s.
        steady_rate: f64,
        /// T, s.
        ramp_time: f64,
    },
    /// The hub rate ω is a generalized speed; θ and ω come first in q and u.
    Free,
}

impl Motion {
    /// The spellings of `[hub] motion`.
    pub const NAMES: &'static [&'static str] = &["spin_up", "free"];

    /// The spelling used in model files (`spin_up` | `free`).
    pub const fn as_str(&self) -> &'static str {
        match self {
            Motion::SpinUp { .. } => "spin_up",
            Motion::Free => "free",
        }
    }

    /// True for a free hub.
    pub const fn is_free(&self) -> bool {
        matches!(self, Motion::Free)
    }

    /// The hub state at time `t`: for a prescribed hub ω, ω̇ and θ = ∫₀ᵗ ω dt of its law
    /// (the spin-up of paper eq. 31, the one definition of it: generated code, the runtime
    /// and the tools all evaluate it here); for a free hub only `t`, its ω and θ being
    /// part of the state. A loop that evaluates it at many times keeps [`Motion::law`].
    #[inline]
    pub fn hub_state(&self, t: f64) -> HubState {
        self.law().at(t)
    }

    /// The law with its constants computed once (2π/T and Ω/T): what an integrator keeps.
    #[inline]
    pub fn law(&self) -> HubLaw {
        match *self {
            Motion::SpinUp {
                steady_rate,
                ramp_time,
            } => HubLaw::SpinUp {
                steady_rate,
                ramp_time,
                k: core::f64::consts::TAU / ramp_time,
                r: steady_rate / ramp_time,
            },
            Motion::Free => HubLaw::Free,
        }
    }
}

/// A [`Motion`] ready to be evaluated ([`Motion::law`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HubLaw {
    /// The spin-up law of paper eq. 31 with Ω = `steady_rate`, T = `ramp_time`,
    /// `k` = 2π/T and `r` = Ω/T.
    SpinUp {
        /// Ω, rad/s.
        steady_rate: f64,
        /// T, s.
        ramp_time: f64,
        /// 2π/T.
        k: f64,
        /// Ω/T.
        r: f64,
    },
    /// A free hub.
    Free,
}

impl HubLaw {
    /// The hub state at time `t` ([`Motion::hub_state`]): on the ramp ω = Ω/T (t −
    /// sin(2πt/T) T/(2π)), ω̇ = Ω/T (1 − cos(2πt/T)), θ = Ω/T (t²/2 + (cos(2πt/T) − 1)
    /// (T/2π)²); after it ω = Ω, ω̇ = 0, θ = Ω (t − T/2); before t = 0 at rest.
    #[inline]
    pub fn at(&self, t: f64) -> HubState {
        match *self {
            HubLaw::SpinUp {
                steady_rate: w,
                ramp_time: tt,
                k,
                r,
            } => {
                let (omega, omega_dot, theta) = if t <= 0.0 {
                    (0.0, 0.0, 0.0)
                } else if t < tt {
                    let (s, c) = ((k * t).sin(), (k * t).cos());
                    (
                        r * (t - s / k),
                        r * (1.0 - c),
                        r * (0.5 * t * t + (c - 1.0) / (k * k)),
                    )
                } else {
                    (w, 0.0, w * (t - 0.5 * tt))
                };
                HubState {
                    t,
                    omega,
                    omega_dot,
                    theta,
                }
            }
            HubLaw::Free => HubState::free(t),
        }
    }
}

/// Where the equations of motion are evaluated besides (q, u): the time and the hub's
/// rate, acceleration and angle. A prescribed hub's equations read `omega` and
/// `omega_dot` (its outputs also `theta`); a free hub's ω and θ are generalized
/// coordinates, so its equations read none of the three (a hub torque law may read `t`).
/// [`Motion::hub_state`] maps a time to it through the model's law; an analysis at a
/// constant spin uses [`HubState::spinning`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HubState {
    /// Time, s.
    pub t: f64,
    /// Hub rate ω, rad/s (prescribed hubs).
    pub omega: f64,
    /// Hub acceleration ω̇, rad/s² (prescribed hubs).
    pub omega_dot: f64,
    /// Hub angle θ, rad (prescribed hubs).
    pub theta: f64,
}

impl HubState {
    /// A free hub at time `t` (ω, ω̇ and θ zero: the state carries them).
    pub const fn free(t: f64) -> HubState {
        HubState {
            t,
            omega: 0.0,
            omega_dot: 0.0,
            theta: 0.0,
        }
    }

    /// A hub spinning steadily at `omega` (ω̇ = 0, at t = 0 and θ = 0): where the
    /// analyses at constant spin evaluate.
    pub const fn spinning(omega: f64) -> HubState {
        HubState {
            t: 0.0,
            omega,
            omega_dot: 0.0,
            theta: 0.0,
        }
    }
}

impl fmt::Display for Motion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spellings_round_trip_and_unknown_words_list_the_choices() {
        for &m in Method::ALL {
            assert_eq!(m.as_str().parse::<Method>(), Ok(m));
        }
        for &o in Order::ALL {
            assert_eq!(o.to_string().parse::<Order>(), Ok(o));
        }
        for &f in ModeFamily::ALL {
            assert_eq!(f.as_str().parse::<ModeFamily>(), Ok(f));
        }
        for &f in TransverseFamily::ALL {
            assert_eq!(f.as_str().parse::<TransverseFamily>(), Ok(f));
        }
        assert_eq!(TransverseFamily::default(), TransverseFamily::Beam);
        assert_eq!(
            "legendre"
                .parse::<TransverseFamily>()
                .unwrap_err()
                .to_string(),
            "unknown transverse family `legendre`; expected one of: beam, polynomial"
        );
        let e = "euler".parse::<Method>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown integrator `euler`; expected one of: wilson-theta, newmark, hht, \
             generalized-alpha, rk4, dopri5, dop853, radau5, radau9, exact-linear"
        );
        assert!("Transverse".parse::<ModeFamily>().is_err());
    }

    #[test]
    fn parameters_are_the_schemas_parameter_keys() {
        // The spellings users type, pinned: renaming a schema key must be deliberate.
        assert_eq!(
            Parameter::NAMES,
            [
                "plate.length",
                "plate.width",
                "plate.thickness",
                "plate.youngs_modulus",
                "plate.poisson_ratio",
                "plate.areal_density",
                "hub.inertia",
                "hub.radius",
                "damping.mass_proportional",
                "damping.stiffness_proportional"
            ]
        );
        for (i, &p) in Parameter::ALL.iter().enumerate() {
            assert_eq!(p as usize, i);
            assert_eq!(p.as_str().parse::<Parameter>(), Ok(p));
            assert_eq!(p.key().kind, schema::Kind::Parameter(p));
        }
        let in_schema = schema::KEYS
            .iter()
            .filter(|k| matches!(k.kind, schema::Kind::Parameter(_)))
            .count();
        assert_eq!(in_schema, Parameter::ALL.len());
        assert_eq!(Parameter::YoungsModulus.range(), (1e3, 1e13));
        assert_eq!(Parameter::PoissonRatio.range(), (0.0, 0.5));
        assert_eq!(Parameter::MassProportional.range(), (0.0, f64::INFINITY));
        assert_eq!(
            Parameter::PoissonRatio.out_of_range(0.5).as_deref(),
            Some("must satisfy 0 <= value < 0.5")
        );
        assert_eq!(
            Parameter::YoungsModulus.out_of_range(1e20).as_deref(),
            Some("must lie in [1e3, 1e13] Pa")
        );
        assert_eq!(
            Parameter::HubInertia.out_of_range(-1.0).as_deref(),
            Some("must be a finite number >= 0")
        );
        assert_eq!(
            Parameter::ArealDensity.out_of_range(0.0).as_deref(),
            Some("must be a finite number > 0")
        );
        assert_eq!(Parameter::StiffnessProportional.out_of_range(1e300), None);
        assert_eq!(
            Parameter::parse_runtime_key("panel.left.thickness"),
            Some((Some("left"), Parameter::PlateThickness))
        );
        assert_eq!(
            Parameter::parse_runtime_key("panel.boom.radius"),
            Some((Some("boom"), Parameter::HubRadius))
        );
        assert_eq!(
            Parameter::parse_runtime_key("hub.inertia"),
            Some((None, Parameter::HubInertia))
        );
        assert_eq!(Parameter::parse_runtime_key("panel.left.inertia"), None);
        assert_eq!(Parameter::parse_runtime_key("panel.left.mount_angle"), None);
        assert_eq!(Parameter::parse_runtime_key("panel..length"), None);
        assert_eq!(Parameter::HubRadius.panel_path("boom"), "panel.boom.radius");
        assert_eq!(
            Parameter::parse_runtime_key("panel.boom.damping.mass_proportional"),
            Some((Some("boom"), Parameter::MassProportional))
        );
        assert_eq!(Parameter::parse_runtime_key("panel.a.b.length"), None);
        assert_eq!(
            Parameter::StiffnessProportional.panel_path("boom"),
            "panel.boom.damping.stiffness_proportional"
        );
        for p in Parameter::ALL {
            // Every key but the hub's J is a panel's; the panel-only ones among them.
            assert_eq!(
                Parameter::PANEL.contains(p),
                *p != Parameter::HubInertia,
                "{p}"
            );
            assert!(!p.is_panel_only() || Parameter::PANEL.contains(p), "{p}");
        }
        assert_eq!(
            "initial.omega".parse::<Parameter>().unwrap_err().what,
            "run-time parameter"
        );
    }

    #[test]
    fn method_classes_partition_the_methods() {
        for &m in Method::ALL {
            let implicit_adaptive =
                matches!(m, Method::Radau5 | Method::Radau9 | Method::ExactLinear);
            let classes = [m.is_structural(), m.is_explicit(), implicit_adaptive];
            assert_eq!(classes.iter().filter(|&&c| c).count(), 1, "{m}");
        }
        assert_eq!(Method::ALL.iter().filter(|m| m.is_adaptive()).count(), 5);
    }
}

/// A key of `[plate]`, `[hub]` or `[damping]` that enters the derived equations and can
/// be kept a symbol of the generated code by listing it under `[parameters] runtime`
/// (docs/physics.md §12): the keys of kind [`schema::Kind::Parameter`]. Its spelling (the
/// dotted key of `--set KEY=VALUE`), unit and range are its [`schema::Key`]'s.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Parameter {
    /// a (`plate.length`).
    PlateLength,
    /// b (`plate.width`).
    PlateWidth,
    /// h (`plate.thickness`).
    PlateThickness,
    /// E (`plate.youngs_modulus`).
    YoungsModulus,
    /// ν (`plate.poisson_ratio`).
    PoissonRatio,
    /// ρ (`plate.areal_density`).
    ArealDensity,
    /// J (`hub.inertia`).
    HubInertia,
    /// r0 (`hub.radius`).
    HubRadius,
    /// α (`damping.mass_proportional`).
    MassProportional,
    /// β (`damping.stiffness_proportional`).
    StiffnessProportional,
}

/// The schema key of each [`Parameter`], indexed by the variant; evaluated at compile
/// time, so a variant without a key does not compile.
const PARAMETER_KEYS: [&schema::Key; Parameter::ALL.len()] = {
    let mut out = [&schema::KEYS[0]; Parameter::ALL.len()];
    let mut i = 0;
    while i < out.len() {
        let p = Parameter::ALL[i];
        let mut found = None;
        let mut j = 0;
        while j < schema::KEYS.len() {
            if let schema::Kind::Parameter(q) = schema::KEYS[j].kind
                && q as usize == p as usize
            {
                found = Some(&schema::KEYS[j]);
            }
            j += 1;
        }
        out[p as usize] = match found {
            Some(k) => k,
            None => panic!("a Parameter without a key in schema::KEYS"),
        };
        i += 1;
    }
    out
};

const PARAMETER_NAMES: [&str; Parameter::ALL.len()] = {
    let mut out = [""; Parameter::ALL.len()];
    let mut i = 0;
    while i < out.len() {
        out[i] = Parameter::ALL[i].as_str();
        i += 1;
    }
    out
};

impl Parameter {
    /// Every value, in the order users see them listed.
    pub const ALL: &'static [Parameter] = &[
        Parameter::PlateLength,
        Parameter::PlateWidth,
        Parameter::PlateThickness,
        Parameter::YoungsModulus,
        Parameter::PoissonRatio,
        Parameter::ArealDensity,
        Parameter::HubInertia,
        Parameter::HubRadius,
        Parameter::MassProportional,
        Parameter::StiffnessProportional,
    ];
    /// The spellings of [`Self::ALL`], in the same order.
    pub const NAMES: &'static [&'static str] = &PARAMETER_NAMES;
    /// The keys of one `[[panel]]` table that can be run-time parameters, listed as
    /// `panel.<name>.<key>`: the plate's six, the panel's `radius` (its r0, which
    /// [`Parameter::HubRadius`] stands for in a panel) and, of a panel with a
    /// `[panel.damping]` table of its own, `damping.mass_proportional` and
    /// `damping.stiffness_proportional`. J is the hub's, shared by every panel.
    pub const PANEL: &'static [Parameter] = &[
        Parameter::PlateLength,
        Parameter::PlateWidth,
        Parameter::PlateThickness,
        Parameter::YoungsModulus,
        Parameter::PoissonRatio,
        Parameter::ArealDensity,
        Parameter::HubRadius,
        Parameter::MassProportional,
        Parameter::StiffnessProportional,
    ];

    /// True for a key every panel has of its own (its plate's and its radius): in a model
    /// of `[[panel]]` tables it is only `panel.<name>.<key>`. The damping's keys are a
    /// panel's own only when it has `[panel.damping]`; `damping.*` is the others'.
    pub const fn is_panel_only(self) -> bool {
        !matches!(
            self,
            Parameter::HubInertia | Parameter::MassProportional | Parameter::StiffnessProportional
        )
    }

    /// Its key inside a `[[panel]]` table (`length`, …, `radius`,
    /// `damping.mass_proportional`, `damping.stiffness_proportional`).
    pub fn panel_key(self) -> &'static str {
        match self {
            Parameter::MassProportional | Parameter::StiffnessProportional => self.key().path,
            _ => self.key().name(),
        }
    }

    /// The spelling of this key of panel `panel` as a run-time parameter:
    /// `panel.<panel>.<key>`.
    pub fn panel_path(self, panel: &str) -> String {
        format!("panel.{panel}.{}", self.panel_key())
    }

    /// The key a run-time parameter's spelling names: a dotted key of [`Parameter::ALL`]
    /// (`(None, p)`), or `panel.<name>.<key>` of a key in [`Parameter::PANEL`]
    /// (`(Some(name), p)`). `None` for anything else.
    pub fn parse_runtime_key(s: &str) -> Option<(Option<&str>, Parameter)> {
        if let Some(rest) = s.strip_prefix("panel.") {
            return Parameter::PANEL.iter().find_map(|&p| {
                let name = rest.strip_suffix(p.panel_key())?.strip_suffix('.')?;
                (!name.is_empty() && !name.contains('.')).then_some((Some(name), p))
            });
        }
        s.parse().ok().map(|p| (None, p))
    }

    /// Its key in the schema.
    pub const fn key(self) -> &'static schema::Key {
        PARAMETER_KEYS[self as usize]
    }

    /// The dotted key, as in model files and `--set`.
    pub const fn as_str(self) -> &'static str {
        self.key().path
    }

    const fn rule(self) -> schema::Rule {
        match self.key().value {
            schema::Value::Number(r) => r,
            _ => panic!("a run-time parameter is a number"),
        }
    }

    /// The closed interval a value must also lie in, one definition for the model file's
    /// validation and for `with_parameters` (the schema's range): inside it every derived
    /// quantity stays finite and representable. The Poisson ratio's upper end 0.5 is
    /// excluded (see [`Parameter::out_of_range`]).
    pub const fn range(self) -> (f64, f64) {
        self.rule().interval()
    }

    /// The unit of a value (as the model file's messages spell it).
    pub const fn unit(self) -> &'static str {
        self.key().unit
    }

    /// What is wrong with `value` for this key, as `with_parameters` words it; `None`
    /// when it is allowed (the sign rule, then [`Parameter::range`]).
    pub fn out_of_range(self, value: f64) -> Option<String> {
        let rule = self.rule();
        let (lo, hi) = rule.interval();
        let positive = match rule.bound {
            schema::Bound::Poisson => {
                return (!(lo..hi).contains(&value))
                    .then(|| format!("must satisfy {lo} <= value < {hi}"));
            }
            b => b == schema::Bound::Positive,
        };
        let sign_ok = value.is_finite() && if positive { value > 0.0 } else { value >= 0.0 };
        if !sign_ok {
            let rule = if positive { "> 0" } else { ">= 0" };
            return Some(format!("must be a finite number {rule}"));
        }
        (!(lo..=hi).contains(&value))
            .then(|| format!("must lie in [{lo:e}, {hi:e}] {}", self.unit()))
    }
}

impl fmt::Display for Parameter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Parameter {
    type Err = ParseError;
    fn from_str(s: &str) -> Result<Self, ParseError> {
        Parameter::ALL
            .iter()
            .copied()
            .find(|p| p.as_str() == s)
            .ok_or_else(|| ParseError {
                what: "run-time parameter",
                given: s.to_owned(),
                allowed: Parameter::NAMES,
            })
    }
}
