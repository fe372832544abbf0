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

use super::expr::Poly;
use super::kane::{self, DeriveOptions, EquationsOfMotion, SymbolKind};
use super::optimize::OpCount;
use crate::model::ModelSpec;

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
    /// What keeping `[parameters] runtime` symbolic costs; `None` when nothing is listed.
    pub parameters: Option<ParameterCost>,
}

/// The cost of run-time parameters: the emitted methods of the model against the same
/// model with every key folded (docs/physics.md §12).
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterCost {
    /// The keys of `[parameters] runtime`, as listed.
    pub keys: Vec<String>,
    /// The coefficients the generated code reads (names in the generated code).
    pub coefficients: Vec<String>,
    /// Per method (`mass`, `forcing`, `forcing_dq`, `forcing_du`, `mass_v_dq`,
    /// `acceleration`): `specialised` with the parameters symbolic, `unspecialised`
    /// holding the folded model's count.
    pub methods: Vec<MethodOps>,
    /// How the acceleration is computed with the parameters symbolic.
    pub acceleration: &'static str,
    /// How the folded model computes it.
    pub acceleration_folded: &'static str,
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

/// True when the generator names the coefficients of `spec` (what it emits is then what is
/// counted here).
fn named(spec: &ModelSpec) -> bool {
    spec.plan().coefficients == crate::plan::Coefficients::Named
}

/// Operations of one u̇ = M⁻¹ f as the generated code computes it, and how.
fn acceleration_cost(
    eom: &EquationsOfMotion,
    progs: &super::emit::Programs,
    runtime: bool,
) -> (OpCount, &'static str) {
    let n = eom.dof;
    let mut c = progs.forcing.op_count();
    if let Some(ids) = &eom.acceleration {
        let p = super::optimize::Program::build(&eom.graph, ids);
        let how = if !eom.gains.is_empty()
            && eom
                .runtime_inverse
                .as_ref()
                .is_some_and(|r| r.kind == super::kane::RuntimeInverseKind::DeformationBlock)
        {
            if runtime {
                "bordered solve, the deformation block's inverse and its products with the coefficients (gains) computed once per parameter set"
            } else {
                "bordered solve, the deformation block's inverse and its products with the coefficients (gains) computed at compile time from the values"
            }
        } else if !eom.gains.is_empty() {
            if runtime {
                "the products of the run-time inverse and the coefficients (gains) computed once per parameter set"
            } else {
                "M⁻¹ and its products with the coefficients (gains) computed at compile time from the values"
            }
        } else if eom.bordered {
            "bordered solve, block inverse folded in"
        } else {
            "M⁻¹ folded into the coefficients"
        };
        return (p.op_count(), how);
    }
    if !eom.mass_constant {
        c = sum(c, progs.mass.op_count());
    }
    // Partially pivoted LU of M and the two triangular solves.
    c.muls += n * n * n / 3 + n * n;
    c.adds += n * n * n / 3 + n * n;
    c.divs += n * (n + 1) / 2;
    (c, "M and f, then an LU solve")
}

/// The cost of the run-time parameters of `spec` (its derivation `eom`): its methods
/// against those of the same spec with every key folded.
fn parameter_cost(
    spec: &ModelSpec,
    eom: &EquationsOfMotion,
    progs: &super::emit::Programs,
) -> ParameterCost {
    let mut folded_spec = spec.clone();
    folded_spec.parameters.clear();
    let folded = kane::derive(
        &folded_spec,
        DeriveOptions {
            outputs: false,
            named_coefficients: named(&folded_spec),
            ..DeriveOptions::default()
        },
    );
    let fprogs = super::emit::Programs::new(&folded);
    let (acc, how) = acceleration_cost(eom, progs, !spec.parameters.is_empty());
    let (facc, fhow) = acceleration_cost(&folded, &fprogs, false);
    let pairs = [
        ("mass", &progs.mass, &fprogs.mass),
        ("forcing", &progs.forcing, &fprogs.forcing),
        ("forcing_dq", &progs.forcing_dq, &fprogs.forcing_dq),
        ("forcing_du", &progs.forcing_du, &fprogs.forcing_du),
        ("mass_v_dq", &progs.mass_v_dq, &fprogs.mass_v_dq),
    ];
    let mut methods: Vec<MethodOps> = pairs
        .iter()
        .map(|(name, a, b)| MethodOps {
            name,
            specialised: a.op_count(),
            unspecialised: b.op_count(),
        })
        .collect();
    methods.push(MethodOps {
        name: "acceleration",
        specialised: acc,
        unspecialised: facc,
    });
    ParameterCost {
        keys: spec.parameter_paths(),
        coefficients: eom.coefficients.iter().map(|(c, _)| c.name(spec)).collect(),
        methods,
        acceleration: how,
        acceleration_folded: fhow,
    }
}

/// Inspect a validated model.
pub fn inspect(spec: &ModelSpec) -> Report {
    let eom = kane::derive(
        spec,
        DeriveOptions {
            outputs: false,
            named_coefficients: named(spec),
            ..DeriveOptions::default()
        },
    );
    let raw = kane::derive(
        spec,
        // The unspecialised reference keeps the values folded into numbers, as every
        // count of it in the documentation has.
        DeriveOptions {
            exploit_symmetry: false,
            outputs: false,
            ..DeriveOptions::default()
        },
    );
    let progs = super::emit::Programs::new(&eom);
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
        parameters: (!spec.parameters.is_empty()).then(|| parameter_cost(spec, &eom, &progs)),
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
