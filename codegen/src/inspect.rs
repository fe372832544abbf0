//! What the generator emits for a model, counted: degrees of freedom, nonzero entries,
//! constant versus state-dependent entries, and operation counts with and without
//! specialisation, so the saving is a measured ratio (`kanegen inspect`).
//!
//! *Specialised* is what kanegen emits: modal constants that vanish by symmetry or cancel
//! to rounding are dropped, polynomials are in Horner form, common subexpressions are
//! shared, and a constant mass matrix costs nothing per call (it is factored once).
//! *Unspecialised* is the same derivation with all of that turned off: every modal
//! constant the quadrature returns is kept, each entry is a flat sum of monomials
//! evaluated on its own, and M is rebuilt at every call.

use crate::expr::Poly;
use crate::kane::{self, DeriveOptions, EquationsOfMotion, SymbolKind};
use crate::model::ModelSpec;
use crate::optimize::OpCount;

/// Counts of one matrix or vector.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EntryCounts {
    /// Name (`mass`, `forcing`, `forcing_dq`, `forcing_du`, `mass_v_dq`).
    pub name: &'static str,
    /// Entries in all.
    pub entries: usize,
    /// Entries that are not identically zero.
    pub nonzero: usize,
    /// Nonzero entries that do not depend on the state (q, u) or on t.
    pub constant: usize,
    /// Nonzero entries that depend on the state or on t.
    pub state_dependent: usize,
}

/// Operation counts of one emitted method, specialised and not.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MethodOps {
    /// Method name.
    pub name: &'static str,
    /// As emitted.
    pub specialised: OpCount,
    /// With specialisation off.
    pub unspecialised: OpCount,
}

/// The inspection of one model.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// Model name.
    pub name: String,
    /// Degrees of freedom.
    pub dof: usize,
    /// Entries of M, f and the Jacobians.
    pub entries: Vec<EntryCounts>,
    /// Operations per method.
    pub methods: Vec<MethodOps>,
    /// Operations of one right-hand side (M u̇ = f assembled, solve excluded) as emitted:
    /// f, plus M when it depends on the state.
    pub rhs_specialised: OpCount,
    /// The same with specialisation off: f and M at every call.
    pub rhs_unspecialised: OpCount,
    /// M does not depend on the state (factored once).
    pub mass_constant: bool,
    /// The equations are linear in the state (implicit methods skip Newton).
    pub linear: bool,
}

impl Report {
    /// `rhs_unspecialised.total() / rhs_specialised.total()`.
    pub fn rhs_ratio(&self) -> f64 {
        self.rhs_unspecialised.total() as f64 / self.rhs_specialised.total().max(1) as f64
    }
}

fn depends_on_state(eom: &EquationsOfMotion, p: &Poly) -> bool {
    !p.is_free_of(|s| {
        matches!(
            eom.symbols[s as usize],
            SymbolKind::Coordinate(_)
                | SymbolKind::Speed(_)
                | SymbolKind::HubRate
                | SymbolKind::HubAcceleration
        )
    })
}

/// Operation count of polynomials evaluated as flat sums of monomials, each entry on its
/// own: per term one multiplication by the coefficient and one per unit of degree, and
/// one addition between terms.
pub fn flat_count(ps: &[Poly]) -> OpCount {
    let mut c = OpCount::default();
    for p in ps {
        c.adds += p.terms.len().saturating_sub(1);
        for m in p.terms.keys() {
            let degree: u32 = m.iter().map(|&(_, e)| e).sum();
            c.muls += degree as usize;
        }
    }
    c
}

fn entries(name: &'static str, eom: &EquationsOfMotion, ps: &[Poly]) -> EntryCounts {
    let nonzero = ps.iter().filter(|p| !p.terms.is_empty()).count();
    let state = ps
        .iter()
        .filter(|p| !p.terms.is_empty() && depends_on_state(eom, p))
        .count();
    EntryCounts {
        name,
        entries: ps.len(),
        nonzero,
        constant: nonzero - state,
        state_dependent: state,
    }
}

/// Jacobians as polynomials (the derivation keeps them as graph nodes).
fn jacobian_polys(eom: &EquationsOfMotion) -> [Vec<Poly>; 3] {
    let n = eom.dof;
    let jac = |wrt: &[u32]| -> Vec<Poly> {
        wrt.iter()
            .flat_map(|&s| eom.forcing_polys.iter().map(move |f| f.diff(s)))
            .collect()
    };
    let mut mv = Vec::with_capacity(n * n);
    for &qc in &eom.q {
        for r in 0..n {
            let mut p = Poly::zero();
            for (s, &vs) in eom.v.iter().enumerate() {
                let dm = eom.mass_polys[r + s * n].diff(qc);
                for (m, c) in &dm.terms {
                    let mut mm = m.clone();
                    mm.push((vs, 1));
                    mm.sort_unstable();
                    p.add_term(mm, *c);
                }
            }
            mv.push(p);
        }
    }
    [jac(&eom.q), jac(&eom.u), mv]
}

/// Inspect a validated model.
pub fn inspect(spec: &ModelSpec) -> Report {
    let eom = kane::derive(
        spec,
        DeriveOptions {
            outputs: false,
            ..DeriveOptions::default()
        },
    );
    let raw = kane::derive(
        spec,
        DeriveOptions {
            exploit_symmetry: false,
            outputs: false,
            ..DeriveOptions::default()
        },
    );
    let progs = crate::emit::Programs::new(&eom);
    let [dq, du, mv] = jacobian_polys(&eom);
    let [rdq, rdu, rmv] = jacobian_polys(&raw);
    let entries = vec![
        entries("mass", &eom, &eom.mass_polys),
        entries("forcing", &eom, &eom.forcing_polys),
        entries("forcing_dq", &eom, &dq),
        entries("forcing_du", &eom, &du),
        entries("mass_v_dq", &eom, &mv),
    ];
    let methods = vec![
        MethodOps {
            name: "mass",
            specialised: progs.mass.op_count(),
            unspecialised: flat_count(&raw.mass_polys),
        },
        MethodOps {
            name: "forcing",
            specialised: progs.forcing.op_count(),
            unspecialised: flat_count(&raw.forcing_polys),
        },
        MethodOps {
            name: "forcing_dq",
            specialised: progs.forcing_dq.op_count(),
            unspecialised: flat_count(&rdq),
        },
        MethodOps {
            name: "forcing_du",
            specialised: progs.forcing_du.op_count(),
            unspecialised: flat_count(&rdu),
        },
        MethodOps {
            name: "mass_v_dq",
            specialised: progs.mass_v_dq.op_count(),
            unspecialised: flat_count(&rmv),
        },
    ];
    let mut rhs_specialised = progs.forcing.op_count();
    if !eom.mass_constant {
        let m = progs.mass.op_count();
        rhs_specialised = sum(rhs_specialised, m);
    }
    let rhs_unspecialised = sum(methods[0].unspecialised, methods[1].unspecialised);
    Report {
        name: spec.name.clone(),
        dof: eom.dof,
        entries,
        methods,
        rhs_specialised,
        rhs_unspecialised,
        mass_constant: eom.mass_constant,
        linear: eom.linear,
    }
}

fn sum(a: OpCount, b: OpCount) -> OpCount {
    OpCount {
        adds: a.adds + b.adds,
        muls: a.muls + b.muls,
        divs: a.divs + b.divs,
        calls: a.calls + b.calls,
        negs: a.negs + b.negs,
    }
}
