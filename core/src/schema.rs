//! The model-file key schema: every key of a model file, once, with its dotted path,
//! unit, rule, what an omitted key means, when it applies and its kind.
//!
//! [`KEYS`] is the one table. What reads it:
//!
//! - `kanegen_codegen::model` (the validation of a model file, and so `kanegen check` and
//!   the build): the allowed keys of each table ([`children`]), each number's rule and
//!   unit, each choice's words, the defaults of omitted keys, which torque keys a law
//!   takes ([`When::Law`]).
//! - [`Parameter`]: the run-time parameters are the keys of kind [`Kind::Parameter`];
//!   their spelling, unit and range are the schema's ([`Parameter::key`]).
//! - `kanegen_cli::scene` (`--set`): which keys are inputs ([`Kind::Input`], settable per
//!   run), which are folded into the generated code ([`Kind::Parameter`], unless listed
//!   under `[parameters] runtime`), which are neither ([`kind_of`]).
//! - `kanegen_runtime::integrate::Settings::default`: the default step and tolerances are
//!   those of an omitted `[simulation]` key ([`default_number`]).
//! - docs/limits.md's key table ([`markdown_table`], checked by `core/tests/key_table.rs`).
//!
//! Rules that tie several keys together (mode-count totals, the lengths of `[initial]`
//! vectors, strictly increasing torque times, the derived quantities of
//! `kanegen_codegen::model::check_derived`) stay with the validation; the entry's `doc`
//! names them.
//!
//! # Example
//! ```
//! use kanegen_core::schema::{self, Kind, Omitted};
//! let k = schema::key("simulation.rtol");
//! assert_eq!(k.kind, Kind::Simulation);
//! assert_eq!(k.omitted, Omitted::Number(1e-8));
//! assert_eq!(k.rule().and_then(|r| r.range), Some((1e-12, 1.0)));
//! assert_eq!(schema::children("damping"), ["mass_proportional", "stiffness_proportional"]);
//! ```

use std::fmt::Write as _;

use crate::{Method, Motion, Order, Parameter, TorqueLaw, TransverseFamily};

/// One key of a model file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Key {
    /// The dotted path, e.g. `plate.thickness` (top-level keys have no dot).
    pub path: &'static str,
    /// What it is, in a few words (README's key table).
    pub doc: &'static str,
    /// The unit of its numbers as messages spell it (`""`: none or not a number).
    pub unit: &'static str,
    /// The shape of its value and what the value must satisfy.
    pub value: Value,
    /// What an omitted key means.
    pub omitted: Omitted,
    /// The models it applies to; elsewhere the validation refuses it.
    pub when: When,
    /// Where its value goes: folded into the code, a run-time parameter, an input.
    pub kind: Kind,
}

/// The shape of a key's value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// One number obeying the rule.
    Number(Rule),
    /// An array of numbers, each obeying the rule.
    Numbers(Rule),
    /// One of these words (`explain`: what they mean, appended to messages).
    Word {
        /// The accepted spellings, in the order messages list them.
        words: &'static [&'static str],
        /// Appended to "must be one of …" (may be empty).
        explain: &'static str,
    },
    /// Mode counts `[nx, ny]`, each an integer in `0..=max` (`why`: the reason for ny's
    /// bound, appended to messages; may be empty).
    Counts {
        /// Largest nx and ny.
        max: [u32; 2],
        /// Why ny is bounded so.
        why: &'static str,
    },
    /// A model name: `[a-z][a-z0-9_]*`, at most `max_len` characters, no Rust keyword.
    Name {
        /// Longest accepted name.
        max_len: usize,
    },
    /// A list of run-time parameter keys ([`Parameter::NAMES`]).
    Keys,
}

/// What a number must satisfy: a sign bound, then (when given) kanegen's inclusive range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rule {
    /// The sign bound (every bound also requires a finite number).
    pub bound: Bound,
    /// Inclusive `lo..=hi` in which every quantity derived from the value stays finite
    /// and representable (README "Limits"); `None`: the bound alone.
    pub range: Option<(f64, f64)>,
    /// The value enters the derived equations (a parameter: plate, hub inertia and
    /// radius, damping), so its range is the one keeping D = E h³/12(1−ν²), the modal
    /// masses, stiffnesses and frequencies finite; messages say so only for these.
    pub derived: bool,
}

/// The sign bound of a number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bound {
    /// > 0.
    Positive,
    /// ≥ 0.
    NonNegative,
    /// Any finite number.
    Finite,
    /// 0 ≤ x < 0.5 (Poisson's ratio: 1 − 2ν > 0).
    Poisson,
}

/// What an omitted key means.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Omitted {
    /// It must be given (where its [`When`] applies).
    Required,
    /// This number.
    Number(f64),
    /// This word.
    Word(&'static str),
    /// These counts.
    Counts([u32; 2]),
    /// Zeros, one per mode of the family.
    Zeros,
    /// The file stem.
    FileStem,
    /// The empty list.
    Empty,
    /// What these words say (a default that depends on other keys).
    Described(&'static str),
}

/// The models a key applies to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum When {
    /// Every model.
    Always,
    /// Models whose `hub.motion` is this word.
    Motion(&'static str),
    /// `[hub.torque]` tables whose `law` is this word.
    Law(&'static str),
}

/// Where a key's value goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Decides the shape of the generated code (name, order, motion, mode counts, the
    /// parameter list): changing it means regenerating.
    Structural,
    /// Enters the derived equations as a number folded into the generated code, or as a
    /// symbol when listed under `[parameters] runtime`; `--set` accepts it only then.
    Parameter(Parameter),
    /// An input of the equations (spin law, initial state, torque law): `--set` accepts
    /// it per run without a rebuild.
    Input,
    /// A default of `kanegen simulate` (`[simulation]`); its flag (`--rtol`, …)
    /// overrides it per run.
    Simulation,
}

const POSITIVE_TIME: Rule = Rule::within(Bound::Positive, 1e-12, 1e9);
const TOLERANCE: Rule = Rule::within(Bound::Positive, 1e-12, 1.0);
const FINITE: Rule = Rule::bound(Bound::Finite);
const MODAL: Rule = Rule::within(Bound::Finite, -1e3, 1e3);
const MAX_COUNT: u32 = 200;
const STRETCH_WHY: &str = " (the stretch families use G_1, G_2 only, docs/physics.md §3)";
const LAW_EXPLAIN: &str = " (\"bang_bang\": +magnitude on [0, switch_time), -magnitude on \
                           [switch_time, 2 switch_time); \"table\": piecewise linear through \
                           times, values; \"pd\": -stiffness (theta - target_angle) - damping omega)";

const fn number(
    path: &'static str,
    doc: &'static str,
    unit: &'static str,
    rule: Rule,
    omitted: Omitted,
    kind: Kind,
) -> Key {
    Key {
        path,
        doc,
        unit,
        value: Value::Number(rule),
        omitted,
        when: When::Always,
        kind,
    }
}

const fn only(key: Key, when: When) -> Key {
    Key { when, ..key }
}

const fn word(
    path: &'static str,
    doc: &'static str,
    words: &'static [&'static str],
    explain: &'static str,
    omitted: Omitted,
    kind: Kind,
) -> Key {
    Key {
        path,
        doc,
        unit: "",
        value: Value::Word { words, explain },
        omitted,
        when: When::Always,
        kind,
    }
}

const fn counts(path: &'static str, doc: &'static str, max_ny: u32, why: &'static str) -> Key {
    Key {
        path,
        doc,
        unit: "",
        value: Value::Counts {
            max: [MAX_COUNT, max_ny],
            why,
        },
        omitted: Omitted::Counts([0, 0]),
        when: When::Always,
        kind: Kind::Structural,
    }
}

const fn numbers(
    path: &'static str,
    doc: &'static str,
    unit: &'static str,
    rule: Rule,
    omitted: Omitted,
    when: When,
) -> Key {
    Key {
        path,
        doc,
        unit,
        value: Value::Numbers(rule),
        omitted,
        when,
        kind: Kind::Input,
    }
}

const fn parameter(
    path: &'static str,
    p: Parameter,
    doc: &'static str,
    unit: &'static str,
    rule: Rule,
    omitted: Omitted,
) -> Key {
    number(
        path,
        doc,
        unit,
        rule.entering_derivation(),
        omitted,
        Kind::Parameter(p),
    )
}

/// An `[initial]` vector: modal coordinates or rates, zeros when omitted.
const fn modal(path: &'static str, doc: &'static str, unit: &'static str) -> Key {
    numbers(path, doc, unit, MODAL, Omitted::Zeros, When::Always)
}

/// A required number of one torque law.
const fn law_number(
    path: &'static str,
    doc: &'static str,
    unit: &'static str,
    rule: Rule,
    law: When,
) -> Key {
    only(
        number(path, doc, unit, rule, Omitted::Required, Kind::Input),
        law,
    )
}

const SPIN_UP: When = When::Motion("spin_up");
const FREE: When = When::Motion("free");
const BANG_BANG: When = When::Law("bang_bang");
const TABLE: When = When::Law("table");
const PD: When = When::Law("pd");

/// Every key of a model file, table by table in the order messages list them (the
/// allowed keys of a table are its entries' first path segments in this order, see
/// [`children`]).
pub const KEYS: &[Key] = &[
    Key {
        path: "name",
        doc: "the model's name, a Rust module name",
        unit: "",
        value: Value::Name { max_len: 64 },
        omitted: Omitted::FileStem,
        when: When::Always,
        kind: Kind::Structural,
    },
    word(
        "order",
        "order of approximation (docs/physics.md)",
        Order::NAMES,
        " (order of approximation)",
        Omitted::Required,
        Kind::Structural,
    ),
    word(
        "hub.motion",
        "how the hub moves",
        Motion::NAMES,
        " (\"spin_up\": prescribed spin-up law, eq. 31; \"free\": free hub)",
        Omitted::Required,
        Kind::Structural,
    ),
    parameter(
        "hub.inertia",
        Parameter::HubInertia,
        "J, the hub's inertia about a2",
        "kg m^2",
        Rule::within(Bound::NonNegative, 0.0, 1e12),
        Omitted::Number(0.0),
    ),
    parameter(
        "hub.radius",
        Parameter::HubRadius,
        "r0, the hub radius (where the plate is clamped)",
        "m",
        Rule::within(Bound::NonNegative, 0.0, 1e3),
        Omitted::Number(0.0),
    ),
    only(
        number(
            "hub.steady_rate",
            "Ω, the rate after the spin-up ramp (eq. 31)",
            "rad/s",
            Rule::within(Bound::Positive, 1e-12, 1e4),
            Omitted::Required,
            Kind::Input,
        ),
        SPIN_UP,
    ),
    only(
        number(
            "hub.ramp_time",
            "T, the duration of the spin-up ramp",
            "s",
            POSITIVE_TIME,
            Omitted::Required,
            Kind::Input,
        ),
        SPIN_UP,
    ),
    only(
        word(
            "hub.torque.law",
            "the hub torque law of [hub.torque] (docs/physics.md §10)",
            TorqueLaw::NAMES,
            LAW_EXPLAIN,
            Omitted::Required,
            Kind::Input,
        ),
        FREE,
    ),
    law_number(
        "hub.torque.magnitude",
        "τ0 of a bang-bang law",
        "N m",
        FINITE,
        BANG_BANG,
    ),
    law_number(
        "hub.torque.switch_time",
        "s, when a bang-bang law reverses",
        "s",
        Rule::bound(Bound::Positive),
        BANG_BANG,
    ),
    numbers(
        "hub.torque.times",
        "the times of a table law (strictly increasing, at least 2)",
        "s",
        FINITE,
        Omitted::Required,
        TABLE,
    ),
    numbers(
        "hub.torque.values",
        "the torques of a table law at its times (as many as times)",
        "N m",
        FINITE,
        Omitted::Required,
        TABLE,
    ),
    law_number(
        "hub.torque.target_angle",
        "the angle a pd law holds",
        "rad",
        FINITE,
        PD,
    ),
    law_number(
        "hub.torque.stiffness",
        "the stiffness of a pd law",
        "N m/rad",
        Rule::bound(Bound::NonNegative),
        PD,
    ),
    law_number(
        "hub.torque.damping",
        "the damping of a pd law",
        "N m s/rad",
        Rule::bound(Bound::NonNegative),
        PD,
    ),
    parameter(
        "plate.length",
        Parameter::PlateLength,
        "a, the plate's length (radial)",
        "m",
        Rule::within(Bound::Positive, 1e-3, 1e3),
        Omitted::Required,
    ),
    parameter(
        "plate.width",
        Parameter::PlateWidth,
        "b, the plate's width",
        "m",
        Rule::within(Bound::Positive, 1e-3, 1e3),
        Omitted::Required,
    ),
    parameter(
        "plate.thickness",
        Parameter::PlateThickness,
        "h, the plate's thickness",
        "m",
        Rule::within(Bound::Positive, 1e-6, 1.0),
        Omitted::Required,
    ),
    parameter(
        "plate.youngs_modulus",
        Parameter::YoungsModulus,
        "E, Young's modulus",
        "Pa",
        Rule::within(Bound::Positive, 1e3, 1e13),
        Omitted::Required,
    ),
    parameter(
        "plate.poisson_ratio",
        Parameter::PoissonRatio,
        "ν, Poisson's ratio",
        "",
        Rule::bound(Bound::Poisson),
        Omitted::Required,
    ),
    parameter(
        "plate.areal_density",
        Parameter::ArealDensity,
        "ρ, mass per unit area",
        "kg/m^2",
        Rule::within(Bound::Positive, 1e-6, 1e6),
        Omitted::Required,
    ),
    counts(
        "modes.transverse",
        "[nx, ny] transverse modes (their total: README \"Limits\")",
        MAX_COUNT,
        "",
    ),
    counts(
        "modes.stretch_x",
        "[nx, ny] stretch modes along x (their total: README \"Limits\")",
        2,
        STRETCH_WHY,
    ),
    counts(
        "modes.stretch_y",
        "[nx, ny] stretch modes along y (their total: README \"Limits\")",
        2,
        STRETCH_WHY,
    ),
    word(
        "modes.transverse_family",
        "the basis of the transverse family",
        TransverseFamily::NAMES,
        " (the basis of the transverse family: beam functions, docs/physics.md §3, or \
         polynomials, §13)",
        Omitted::Word("beam"),
        Kind::Structural,
    ),
    only(
        number(
            "initial.omega",
            "ω(0), the hub's initial rate",
            "rad/s",
            Rule::within(Bound::Finite, -1e4, 1e4),
            Omitted::Number(0.0),
            Kind::Input,
        ),
        FREE,
    ),
    only(
        number(
            "initial.theta",
            "θ(0), the hub's initial angle",
            "rad",
            Rule::within(Bound::Finite, -1e6, 1e6),
            Omitted::Number(0.0),
            Kind::Input,
        ),
        FREE,
    ),
    modal(
        "initial.stretch_x",
        "initial modal coordinates, one per stretch_x mode",
        "m",
    ),
    modal("initial.stretch_x_rate", "their initial rates", "m/s"),
    modal(
        "initial.stretch_y",
        "initial modal coordinates, one per stretch_y mode",
        "m",
    ),
    modal("initial.stretch_y_rate", "their initial rates", "m/s"),
    modal(
        "initial.transverse",
        "initial modal coordinates, one per transverse mode",
        "m",
    ),
    modal("initial.transverse_rate", "their initial rates", "m/s"),
    number(
        "simulation.t_end",
        "end time of `kanegen simulate`",
        "s",
        POSITIVE_TIME,
        Omitted::Number(10.0),
        Kind::Simulation,
    ),
    word(
        "simulation.integrator",
        "the integration method",
        Method::NAMES,
        "",
        Omitted::Word("wilson-theta"),
        Kind::Simulation,
    ),
    number(
        "simulation.step",
        "fixed step (fixed-step methods)",
        "s",
        POSITIVE_TIME,
        Omitted::Number(1e-4),
        Kind::Simulation,
    ),
    number(
        "simulation.rtol",
        "relative tolerance (adaptive methods)",
        "",
        TOLERANCE,
        Omitted::Number(1e-8),
        Kind::Simulation,
    ),
    number(
        "simulation.atol",
        "absolute tolerance (adaptive methods)",
        "",
        TOLERANCE,
        Omitted::Number(1e-10),
        Kind::Simulation,
    ),
    parameter(
        "damping.mass_proportional",
        Parameter::MassProportional,
        "α, Rayleigh damping: the deformation rows gain -α M0 q'",
        "1/s",
        Rule::bound(Bound::NonNegative),
        Omitted::Number(0.0),
    ),
    parameter(
        "damping.stiffness_proportional",
        Parameter::StiffnessProportional,
        "β, Rayleigh damping: the deformation rows gain -β K q'",
        "s",
        Rule::bound(Bound::NonNegative),
        Omitted::Number(0.0),
    ),
    Key {
        path: "parameters.runtime",
        doc: "keys kept as symbols of the generated code, settable per run (of a model of \
              `[[panel]]` tables each panel's as `panel.<name>.<key>`)",
        unit: "",
        value: Value::Keys,
        omitted: Omitted::Empty,
        when: When::Always,
        kind: Kind::Structural,
    },
    Key {
        path: "panel.name",
        doc: "a `[[panel]]`'s name (CSV column `tip_<name>`, coordinates `q_<name>_…`); a \
              `[[panel]]` also takes every `[plate]` key, and `[panel.modes]`, \
              `[panel.initial]` as `[modes]` and `[initial]`'s deformation keys \
              (docs/physics.md §10b)",
        unit: "",
        value: Value::Name { max_len: 24 },
        omitted: Omitted::Required,
        when: When::Always,
        kind: Kind::Structural,
    },
    number(
        "panel.mount_angle",
        "the panel's frame is the hub frame turned by this angle about a2",
        "rad",
        Rule::within(Bound::Finite, -10.0, 10.0),
        Omitted::Number(0.0),
        Kind::Structural,
    ),
    Key {
        path: "panel.radius",
        doc: "r0 of this panel (where it is clamped)",
        unit: "m",
        value: Value::Number(Rule::within(Bound::NonNegative, 0.0, 1e3)),
        omitted: Omitted::Described("`hub.radius`"),
        when: When::Always,
        kind: Kind::Structural,
    },
    number(
        "panel.damping.mass_proportional",
        "this panel's α of Rayleigh damping (docs/physics.md §10b); a panel without \
         [panel.damping] takes [damping]'s",
        "1/s",
        Rule::bound(Bound::NonNegative),
        Omitted::Number(0.0),
        Kind::Structural,
    ),
    number(
        "panel.damping.stiffness_proportional",
        "this panel's β of Rayleigh damping",
        "s",
        Rule::bound(Bound::NonNegative),
        Omitted::Number(0.0),
        Kind::Structural,
    ),
    number(
        "panel.tip_mass.mass",
        "a point mass on the panel",
        "kg",
        Rule::within(Bound::Positive, 1e-9, 1e9),
        Omitted::Required,
        Kind::Structural,
    ),
    Key {
        path: "panel.tip_mass.position",
        doc: "[x, y] of the point mass on the plate (0 ≤ x ≤ length, 0 ≤ y ≤ width)",
        unit: "m",
        value: Value::Numbers(Rule::within(Bound::NonNegative, 0.0, 1e3)),
        omitted: Omitted::Described("[length, width/2] (the tip)"),
        when: When::Always,
        kind: Kind::Structural,
    },
];

impl Rule {
    /// The bound alone.
    pub const fn bound(bound: Bound) -> Rule {
        Rule {
            bound,
            range: None,
            derived: false,
        }
    }

    /// The bound, then the inclusive range `lo..=hi`.
    pub const fn within(bound: Bound, lo: f64, hi: f64) -> Rule {
        Rule {
            bound,
            range: Some((lo, hi)),
            derived: false,
        }
    }

    /// The same rule for a value that enters the derived equations ([`Rule::derived`]).
    pub const fn entering_derivation(self) -> Rule {
        Rule {
            derived: true,
            ..self
        }
    }

    /// True when `x` is finite and within the bound (the range is [`Rule::outside`]'s).
    pub fn accepts(self, x: f64) -> bool {
        x.is_finite()
            && match self.bound {
                Bound::Positive => x > 0.0,
                Bound::NonNegative => x >= 0.0,
                Bound::Finite => true,
                Bound::Poisson => (0.0..0.5).contains(&x),
            }
    }

    /// The bound as messages state it, e.g. `must be a finite number > 0 (m)`.
    pub fn describe(self, unit: &str) -> String {
        let base = match self.bound {
            Bound::Positive => "must be a finite number > 0",
            Bound::NonNegative => "must be a finite number >= 0",
            Bound::Finite => "must be a finite number",
            Bound::Poisson => "must be a finite number >= 0 and < 0.5",
        };
        if unit.is_empty() {
            base.to_owned()
        } else {
            format!("{base} ({unit})")
        }
    }

    /// For a value the bound accepts: why it is outside kanegen's range, if it is.
    pub fn outside(self, x: f64, unit: &str) -> Option<String> {
        let (lo, hi) = self.range?;
        if (lo..=hi).contains(&x) {
            return None;
        }
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        let why = if self.derived {
            ", in which D = E h^3/12(1-nu^2), the modal masses, stiffnesses and frequencies \
             stay finite and representable"
        } else {
            ""
        };
        Some(format!(
            "must be in {} ..= {}{unit}: kanegen's range{why} (see README \"Limits\")",
            num(lo),
            num(hi)
        ))
    }

    /// The interval the bound and the range allow together, its ends included except
    /// where the bound excludes them (0 of [`Bound::Positive`], 0.5 of [`Bound::Poisson`]).
    pub const fn interval(self) -> (f64, f64) {
        match (self.range, self.bound) {
            (Some(r), _) => r,
            (None, Bound::Finite) => (f64::NEG_INFINITY, f64::INFINITY),
            (None, Bound::Poisson) => (0.0, 0.5),
            (None, Bound::Positive | Bound::NonNegative) => (0.0, f64::INFINITY),
        }
    }
}

impl Key {
    /// The last segment of the path: the key as written in its table.
    pub fn name(&self) -> &'static str {
        match self.path.rsplit_once('.') {
            Some((_, name)) => name,
            None => self.path,
        }
    }

    /// The path of its table (`""` for a top-level key).
    pub fn table(&self) -> &'static str {
        match self.path.rsplit_once('.') {
            Some((table, _)) => table,
            None => "",
        }
    }

    /// The rule of a numeric key (of each entry, for an array of numbers).
    pub const fn rule(&self) -> Option<Rule> {
        match self.value {
            Value::Number(r) | Value::Numbers(r) => Some(r),
            _ => None,
        }
    }

    /// The interval of a numeric key's rule ([`Rule::interval`]).
    ///
    /// # Panics
    /// For a key that is not numeric (at compile time in a constant).
    pub const fn interval(&self) -> (f64, f64) {
        match self.rule() {
            Some(r) => r.interval(),
            None => panic!("not a numeric key"),
        }
    }

    /// The words of a choice (empty for any other key).
    pub const fn words(&self) -> &'static [&'static str] {
        match self.value {
            Value::Word { words, .. } => words,
            _ => &[],
        }
    }
}

const fn same(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// The key at `path`, if the schema has one.
pub const fn find(path: &str) -> Option<&'static Key> {
    let mut i = 0;
    while i < KEYS.len() {
        if same(KEYS[i].path, path) {
            return Some(&KEYS[i]);
        }
        i += 1;
    }
    None
}

/// The key at `path`, for paths the code spells: in a constant (`const { key("…") }`)
/// a path the schema lacks does not compile.
///
/// # Panics
/// When the schema has no such key (at compile time in a constant).
pub const fn key(path: &str) -> &'static Key {
    match find(path) {
        Some(k) => k,
        None => panic!("no such key in kanegen_core::schema::KEYS"),
    }
}

/// The number an omitted numeric key stands for.
///
/// # Panics
/// When `path` is not a key whose omission means a number (at compile time in a
/// constant).
pub const fn default_number(path: &str) -> f64 {
    match key(path).omitted {
        Omitted::Number(x) => x,
        _ => panic!("the key's omission is not a number"),
    }
}

/// The keys of the table at `path` (`""`: the top level) as written in it, in [`KEYS`]
/// order: its own keys and the names of its sub-tables.
pub fn children(path: &str) -> Vec<&'static str> {
    let mut out: Vec<&'static str> = Vec::new();
    for k in KEYS {
        let rest = if path.is_empty() {
            Some(k.path)
        } else {
            k.path.strip_prefix(path).and_then(|r| r.strip_prefix('.'))
        };
        if let Some(rest) = rest {
            let first = rest.split('.').next().unwrap_or(rest);
            if !out.contains(&first) {
                out.push(first);
            }
        }
    }
    out
}

/// The kind `--set` gives a dotted path: its key's; for a path that names no key in a
/// table whose keys are all inputs (`[hub.torque]`, `[initial]`) or all run-time
/// parameters (`[plate]`, `[damping]`), the kind of that table's first key, so that the
/// table's own validation names the unknown key; `None` otherwise.
pub fn kind_of(path: &str) -> Option<Kind> {
    if let Some(k) = find(path) {
        return Some(k.kind);
    }
    let (table, _) = path.rsplit_once('.')?;
    let mut keys = KEYS.iter().filter(|k| {
        k.path
            .strip_prefix(table)
            .is_some_and(|r| r.starts_with('.'))
    });
    let first = keys.next()?;
    let one_kind = keys.all(|k| match (k.kind, first.kind) {
        (Kind::Parameter(_), Kind::Parameter(_)) => true,
        (a, b) => a == b,
    });
    (one_kind && matches!(first.kind, Kind::Input | Kind::Parameter(_))).then_some(first.kind)
}

/// The keys `--set` accepts in every model (the [`Kind::Input`] keys), in [`KEYS`] order.
pub fn input_keys() -> impl Iterator<Item = &'static Key> {
    KEYS.iter().filter(|k| k.kind == Kind::Input)
}

/// A number as README's table prints it: `0`, `1`, `10`, otherwise `1e-3`-style.
fn num(x: f64) -> String {
    if x == 0.0 || (x.abs() >= 1.0 && x.abs() < 1e3 && x.fract() == 0.0) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

fn with_unit(text: String, unit: &str) -> String {
    if unit.is_empty() {
        text
    } else {
        format!("{text} {unit}")
    }
}

/// What a key accepts, in README's words.
pub fn accepted(k: &Key) -> String {
    let quoted = |words: &[&str]| {
        words
            .iter()
            .map(|w| format!("`\"{w}\"`"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match k.value {
        Value::Number(r) => with_unit(rule_text(r), k.unit),
        Value::Numbers(r) => with_unit(format!("array, each {}", rule_text(r)), k.unit),
        Value::Word { words, .. } => quoted(words),
        Value::Counts { max, .. } => {
            format!("[nx, ny], integers, nx ≤ {}, ny ≤ {}", max[0], max[1])
        }
        Value::Name { max_len } => {
            format!("`[a-z][a-z0-9_]*`, ≤ {max_len} characters, no Rust keyword")
        }
        Value::Keys => "array of run-time parameter keys".to_owned(),
    }
}

fn rule_text(r: Rule) -> String {
    match (r.bound, r.range) {
        (Bound::Finite, Some((lo, hi))) if lo == -hi => format!("\\|value\\| ≤ {}", num(hi)),
        (_, Some((lo, hi))) => format!("{} ..= {}", num(lo), num(hi)),
        (Bound::Positive, None) => "> 0".to_owned(),
        (Bound::NonNegative, None) => "≥ 0".to_owned(),
        (Bound::Finite, None) => "finite".to_owned(),
        (Bound::Poisson, None) => "0 ≤ value < 0.5".to_owned(),
    }
}

/// What an omitted key means, in README's words.
pub fn omitted_text(k: &Key) -> String {
    match k.omitted {
        Omitted::Required => "required".to_owned(),
        Omitted::Number(x) => num(x),
        Omitted::Word(w) => format!("`\"{w}\"`"),
        Omitted::Counts([a, b]) => format!("[{a}, {b}] (absent)"),
        Omitted::Zeros => "zeros".to_owned(),
        Omitted::FileStem => "the file stem".to_owned(),
        Omitted::Empty => "[] (all folded)".to_owned(),
        Omitted::Described(w) => w.to_owned(),
    }
}

/// The kind of a key, in README's words.
pub fn kind_text(k: &Key) -> String {
    match k.kind {
        Kind::Structural => "structural".to_owned(),
        Kind::Parameter(_) => "parameter".to_owned(),
        Kind::Input => "input".to_owned(),
        Kind::Simulation => format!("default of `--{}`", k.name().replace('_', "-")),
    }
}

/// README.md's key table: one row per key of [`KEYS`] with what it is, what it accepts,
/// what an omitted key means, when it applies and its kind (between the markers
/// `<!-- keys:begin -->` and `<!-- keys:end -->` of docs/limits.md; `core/tests/key_table.rs` checks it).
pub fn markdown_table() -> String {
    let mut s = String::from("| key | what | accepted | omitted | only for | kind |\n");
    s.push_str("|---|---|---|---|---|---|\n");
    for k in KEYS {
        let when = match k.when {
            When::Always => String::new(),
            When::Motion(m) => format!("motion = `\"{m}\"`"),
            When::Law(l) => format!("law = `\"{l}\"`"),
        };
        let _ = writeln!(
            s,
            "| `{}` | {} | {} | {} | {} | {} |",
            k.path,
            k.doc,
            accepted(k),
            omitted_text(k),
            when,
            kind_text(k)
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_are_unique_and_tables_list_their_keys_in_order() {
        for (i, k) in KEYS.iter().enumerate() {
            assert!(
                KEYS.iter().skip(i + 1).all(|o| o.path != k.path),
                "{} twice",
                k.path
            );
            assert_eq!(find(k.path), Some(k));
        }
        assert_eq!(
            children(""),
            [
                "name",
                "order",
                "hub",
                "plate",
                "modes",
                "initial",
                "simulation",
                "damping",
                "parameters",
                "panel"
            ]
        );
        assert_eq!(
            children("hub"),
            [
                "motion",
                "inertia",
                "radius",
                "steady_rate",
                "ramp_time",
                "torque"
            ]
        );
        assert_eq!(find("hub.torque"), None);
        assert_eq!(key("plate.thickness").name(), "thickness");
        assert_eq!(key("hub.torque.law").table(), "hub.torque");
        assert_eq!(key("order").table(), "");
    }

    #[test]
    fn every_key_is_consistent_with_its_shape() {
        for k in KEYS {
            match (k.value, k.omitted) {
                (Value::Number(r), Omitted::Number(x)) => {
                    assert!(r.accepts(x) && r.outside(x, k.unit).is_none(), "{}", k.path)
                }
                (Value::Word { words, .. }, Omitted::Word(w)) => {
                    assert!(words.contains(&w), "{}", k.path)
                }
                (Value::Counts { .. }, Omitted::Counts(_))
                | (Value::Numbers(_), Omitted::Zeros | Omitted::Required)
                | (Value::Name { .. }, Omitted::FileStem)
                | (Value::Keys, Omitted::Empty)
                | (_, Omitted::Described(_))
                | (_, Omitted::Required) => {}
                (v, o) => panic!("{}: {v:?} with {o:?}", k.path),
            }
            if let When::Law(l) = k.when {
                assert!(k.path.starts_with("hub.torque.") && TorqueLaw::NAMES.contains(&l));
            }
            if let When::Motion(m) = k.when {
                assert!(Motion::NAMES.contains(&m), "{}", k.path);
            }
        }
    }

    #[test]
    fn kinds_of_set_paths() {
        assert_eq!(kind_of("hub.steady_rate"), Some(Kind::Input));
        assert_eq!(kind_of("hub.torque.whatever"), Some(Kind::Input));
        assert_eq!(kind_of("initial.omegaa"), Some(Kind::Input));
        assert!(matches!(kind_of("plate.colour"), Some(Kind::Parameter(_))));
        assert!(matches!(kind_of("damping.x"), Some(Kind::Parameter(_))));
        assert_eq!(
            kind_of("hub.inertia"),
            Some(Kind::Parameter(Parameter::HubInertia))
        );
        assert_eq!(kind_of("hub.nope"), None);
        assert_eq!(kind_of("modes.nope"), None);
        assert_eq!(kind_of("simulation.rtol"), Some(Kind::Simulation));
        assert_eq!(kind_of("simulation.nope"), None);
        assert_eq!(kind_of("order"), Some(Kind::Structural));
        assert_eq!(kind_of("nope"), None);
    }

    #[test]
    fn readme_numbers() {
        assert_eq!(num(0.0), "0");
        assert_eq!(num(1.0), "1");
        assert_eq!(num(10.0), "10");
        assert_eq!(num(1e-12), "1e-12");
        assert_eq!(num(1e13), "1e13");
        assert_eq!(num(0.5), "5e-1");
    }
}
