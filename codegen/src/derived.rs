//! The facade over the pipeline: a model file's spec, its plan and its derivation, made
//! once and read by the emitter ([`Derived::emit`]) and by evaluators of the same
//! equations (the `kanegen` CLI's interpreter of model files given by path), so that both
//! apply the plan the same way.

use crate::internal::kane::{self, DeriveOptions, EquationsOfMotion, SpinMatrices};
use crate::internal::tables;
use crate::model::ModelSpec;
use crate::plan::{self, Plan};
use kanegen_core::grid::{GridOptions, ModelTables};

/// A derived model: what every later stage reads.
pub struct Derived {
    /// The validated model file.
    pub spec: ModelSpec,
    /// The strategy decisions, made from the spec's shape before the derivation.
    pub plan: Plan,
    /// The equations of motion (and outputs when the plan makes them symbolic).
    pub eom: EquationsOfMotion,
    /// Ω-polynomial matrices of the linearization (`frequencies`).
    pub spin: SpinMatrices,
}

impl Derived {
    /// Derive `spec` for emission: outputs symbolic or by tables and coefficients named or
    /// folded as the plan says (`opts.outputs` off skips the outputs altogether).
    pub fn new(spec: ModelSpec, opts: DeriveOptions) -> Derived {
        let plan = spec.plan();
        let eom = kane::derive(
            &spec,
            DeriveOptions {
                outputs: opts.outputs && plan.outputs == plan::Outputs::Symbolic,
                named_coefficients: plan.coefficients == plan::Coefficients::Named,
                ..opts
            },
        );
        let spin = kane::spin_matrices_with(&spec, opts, Some(&eom));
        Derived {
            spec,
            plan,
            eom,
            spin,
        }
    }

    /// Derive `spec` for evaluation in process: every value folded into the numbers,
    /// run-time parameters included (a value set per run is derived in), outputs as the
    /// plan says.
    pub fn folded(spec: &ModelSpec) -> Derived {
        let mut spec = spec.clone();
        spec.parameters.clear();
        let plan = spec.plan();
        let eom = kane::derive(
            &spec,
            DeriveOptions {
                outputs: plan.outputs == plan::Outputs::Symbolic,
                ..DeriveOptions::default()
            },
        );
        let spin = kane::spin_matrices_with(&spec, DeriveOptions::default(), Some(&eom));
        Derived {
            spec,
            plan,
            eom,
            spin,
        }
    }

    /// The output tables (quadrature of tip, energy, momentum) when the plan evaluates the
    /// outputs by tables — one plate's, or every panel's of a `[[panel]]` model; `None`
    /// when they are symbolic.
    pub fn output_tables(&self, grid: GridOptions) -> Option<ModelTables> {
        (self.plan.outputs == plan::Outputs::Tables)
            .then(|| tables::model_tables(&self.spec, &self.eom, grid))
    }

    /// The generated Rust source of the model read from `file` with contents `text`.
    pub fn emit(&self, file: &str, text: &str) -> String {
        crate::internal::emit::emit_model(&self.spec, &self.eom, &self.spin, file, text)
    }
}
