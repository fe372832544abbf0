//! The coefficients through which a model file's values enter the derived equations
//! (docs/physics.md §12; the quantities themselves and their arithmetic are
//! [`kanegen_core::coef`]).
//!
//! A key does not become one symbol: the derivation sees the quantities it forms. a and b
//! enter every modal integral as integer powers (symbols a, 1/a, b, 1/b); E, h and ν enter
//! the strain energy through six stiffness coefficients (β1, 2νβ1, β2, β3, 2νβ3,
//! 2(1−ν)β3); ρ, J, r0, α and β enter as themselves. Which of them stay symbols is the
//! plan's decision ([`crate::plan::Coefficients`]): with named coefficients every one whose
//! value is not zero (its terms vanish otherwise), so that the generated programs read
//! compounds computed from one table of values; with folded coefficients only those formed
//! from a key listed under `[parameters] runtime`.
//!
//! In a model of `[[panel]]` tables each panel has coefficients of its own, formed from its
//! plate, its radius and its `[panel.damping]` (docs/physics.md §10b):
//! [`Coefficient::panel`] names it. J is the hub's; α and β of the panels without a
//! `[panel.damping]` are `[damping]`'s, one each.

use kanegen_core::Parameter;
pub use kanegen_core::coef::{Coef, Values};

use crate::model::ModelSpec;

/// One coefficient of a derivation: a [`Coef`] and the panel whose values it is formed
/// from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Coefficient {
    /// The panel (index into [`ModelSpec::panels`]); `None` for the hub's J, for
    /// `[damping]`'s α and β and for every coefficient of the `[plate]` form.
    pub panel: Option<usize>,
    /// The quantity.
    pub coef: Coef,
}

impl Coefficient {
    /// Coefficient `coef` as panel `panel` of `spec` reads it (any panel of the `[plate]`
    /// form): the panel's own when the keys it is formed from are
    /// ([`ModelSpec::key_owner`]), else the hub's or `[damping]`'s.
    pub fn of(spec: &ModelSpec, panel: usize, coef: Coef) -> Coefficient {
        let panel = spec.key_owner(Some(panel), coef.depends_on()[0]);
        Coefficient { panel, coef }
    }

    /// The symbol's name in the generated code: `c_a`, …, and of a panel
    /// `c_a_<panel>`.
    pub fn name(self, spec: &ModelSpec) -> String {
        match self.panel {
            Some(i) => format!("{}_{}", self.coef.name(), spec.panels[i].name),
            None => self.coef.name().to_owned(),
        }
    }

    /// What it is, in the notation of docs/physics.md (of a panel: `a (left)`).
    pub fn symbol(self, spec: &ModelSpec) -> String {
        match self.panel {
            Some(i) => format!("{} ({})", self.coef.symbol(), spec.panels[i].name),
            None => self.coef.symbol().to_owned(),
        }
    }

    /// Its value in `spec`.
    pub fn value(self, spec: &ModelSpec) -> f64 {
        self.coef.value(&values(spec, self.panel))
    }

    /// True when a key it is formed from is listed under `[parameters] runtime`.
    pub fn is_runtime(self, spec: &ModelSpec) -> bool {
        self.coef
            .depends_on()
            .iter()
            .any(|p| spec.is_runtime_in(self.panel, *p))
    }
}

/// The values of the ten keys that enter the equations, in [`Parameter::ALL`] order (what
/// [`Coef::value`] reads), as panel `panel` of `spec` sees them (`None`: the `[plate]`
/// form's, or the hub's and the damping's).
pub fn values(spec: &ModelSpec, panel: Option<usize>) -> Values {
    std::array::from_fn(|i| spec.panel_parameter_value(panel, Parameter::ALL[i]))
}

/// The value table of `spec` as the generated code holds it: one block of
/// [`values`] for the `[plate]` form, one per panel for `[[panel]]` tables (each holding
/// the hub's and the damping's values too).
pub fn value_blocks(spec: &ModelSpec) -> Vec<Values> {
    if spec.panels.is_empty() {
        vec![values(spec, None)]
    } else {
        (0..spec.panels.len())
            .map(|i| values(spec, Some(i)))
            .collect()
    }
}

/// The coefficients of `spec` that stay symbols: those of run-time keys and, when
/// `named`, every other one whose value is not zero. In the order of [`Coefficient`]
/// (that of [`Coef::ALL`]; of a model of `[[panel]]` tables the hub's and the damping's
/// first, then each panel's in turn).
pub fn symbolic_coefficients(spec: &ModelSpec, named: bool) -> Vec<Coefficient> {
    let keep = |c: &Coefficient| c.is_runtime(spec) || (named && c.value(spec) != 0.0);
    // Those some panel reads, each once, in their order.
    let read: std::collections::BTreeSet<Coefficient> = (0..spec.panels.len().max(1))
        .flat_map(|i| Coef::ALL.map(|c| Coefficient::of(spec, i, c)))
        .collect();
    read.into_iter().filter(keep).collect()
}

/// The panel whose value table a generated program reads coefficient `c` from: its own
/// panel's, or for a shared one the first panel that reads it (0 for the `[plate]` form).
pub fn value_block(spec: &ModelSpec, c: Coefficient) -> usize {
    c.panel.unwrap_or_else(|| {
        (0..spec.panels.len())
            .find(|&i| Coefficient::of(spec, i, c.coef) == c)
            .unwrap_or(0)
    })
}
