//! The plan: every strategy decision of the generator, made once from the shape of a model
//! before anything is derived, and read by every later stage — validation (which models
//! may keep run-time parameters), the derivation (what to fold, what to invert), emission
//! (what to emit, how) and the interpreter (what to evaluate).
//!
//! The decisions depend only on a [`Shape`]: degrees of freedom, transverse mode counts,
//! order, hub kind and whether `[parameters] runtime` lists keys. The derivation checks
//! that the equations have the structure the plan expects (a constant mass matrix where it
//! plans to invert one), so a plan cannot silently disagree with the physics.

use kanegen_core::Order;

/// Largest number of transverse modes (nx · ny) whose outputs (tip, energy, momentum with
/// the exact kinematics) are emitted symbolically. The exact energy has O(N⁴) terms in the
/// transverse count N (12 modes: 13k generated lines, 24 modes: 150k); above this the
/// outputs are evaluated by quadrature from tables in O(points · N) per call
/// (`crate::internal::tables`), which agrees with the symbolic form to 1e-15 on the seed models.
pub const SYMBOLIC_OUTPUT_MAX_TRANSVERSE: u32 = 8;

/// Smallest number of degrees of freedom for which a model that is linear in the state
/// gets table-driven forcing, acceleration and Jacobians (`kanegen_runtime::linear_tables`)
/// instead of unrolled code. Chosen with `benches/scaling.sh` ([n, 1] spin-up models):
/// unrolled, 48 modes compile in 2.5 s and take 0.33 µs per RHS against 0.48 µs
/// table-driven, so unrolled wins there; at 100 modes unrolled code takes 16 s to compile
/// and 4.9 µs per RHS (it leaves the instruction cache) against 0.7 s and 2.2–2.5 µs
/// table-driven. The crossover lies between, and 64 keeps every model up to 48 modes
/// unrolled.
pub const TABLE_DRIVEN_MIN_DOF: usize = 64;

/// Largest number of degrees of freedom for which `evaluate_all` is emitted as one program
/// sharing subexpressions across M, f and the Jacobians (beyond it the combined program
/// only repeats the separate programs' code and doubles the compile time).
pub const SHARED_EVALUATE_ALL_MAX_DOF: usize = 40;

/// What the plan is decided from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shape {
    /// Degrees of freedom (θ included for a free hub).
    pub dof: usize,
    /// Transverse mode counts `[nx, ny]`; of a `[[panel]]` model, those of the panel with
    /// the most transverse modes: one panel above [`SYMBOLIC_OUTPUT_MAX_TRANSVERSE`] puts
    /// every panel's outputs on tables (one evaluation sums them, docs/physics.md §10b).
    pub transverse: [u32; 2],
    /// Order of approximation.
    pub order: Order,
    /// A free hub (θ, ω are coordinates) rather than a prescribed one.
    pub free_hub: bool,
    /// `[parameters] runtime` lists at least one key.
    pub runtime_parameters: bool,
}

/// How tip, energy and momentum are evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outputs {
    /// Unrolled programs of the exact kinematics.
    Symbolic,
    /// Quadrature over the plate from tables (`kanegen_runtime::fields`).
    Tables,
}

/// How M, f and the Jacobians are evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Equations {
    /// Unrolled straight-line programs.
    Unrolled,
    /// Sparse tables of a linear model (`kanegen_runtime::linear_tables`).
    TableDriven,
}

/// How the model file's values reach the numbers of the programs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Coefficients {
    /// The programs read compound coefficients — a modal number times a product of
    /// coefficients (`kanegen_core::coef`) — computed from one table of the file's values
    /// (at compile time, or per parameter set for run-time parameters): a change of a value
    /// changes only that table.
    Named,
    /// The values are folded into the numbers of the programs and tables at generation
    /// time (the table-driven models, whose numbers are tables anyway).
    Folded,
}

/// How u̇ = M⁻¹ f is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Acceleration {
    /// M depends on q (full order): the runtime factors it at every evaluation.
    Solve,
    /// M is constant (prescribed hub, zero/first order): inverted once per value set and
    /// multiplied into the forcing's coefficients (no solve at run time).
    Inverse,
    /// A free hub at zero/first order: the deformation block A of M is constant and is
    /// inverted once; u̇ by the bordered solve (one division at run time).
    Bordered,
}

/// Which programs also run at several states at once (`kanegen_runtime::Lanes`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lanes {
    /// The CSV rows of a prescribed hub with a constant M: u̇, outputs and required torque.
    Acceleration,
    /// The CSV rows of a prescribed hub with a state-dependent M (M and f, then a
    /// Cholesky solve), and the same M and f for the implicit integrators' stages.
    Cholesky,
}

/// Every strategy decision for one model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Plan {
    /// The shape it was decided from.
    pub shape: Shape,
    /// Outputs symbolic or by tables.
    pub outputs: Outputs,
    /// Equations unrolled or table-driven.
    pub equations: Equations,
    /// Values named or folded.
    pub coefficients: Coefficients,
    /// How u̇ is computed.
    pub acceleration: Acceleration,
    /// Lane programs, if any.
    pub lanes: Option<Lanes>,
    /// `evaluate_all` as one program sharing M, f and the Jacobians' subexpressions.
    pub shared_evaluate_all: bool,
}

impl Plan {
    /// The plan of a model of shape `shape`.
    pub fn new(shape: Shape) -> Plan {
        let [nx, ny] = shape.transverse;
        let outputs = if nx * ny <= SYMBOLIC_OUTPUT_MAX_TRANSVERSE {
            Outputs::Symbolic
        } else {
            Outputs::Tables
        };
        let linear_prescribed = !shape.free_hub && !shape.order.is_nonlinear_in_state();
        let equations = if linear_prescribed && shape.dof >= TABLE_DRIVEN_MIN_DOF {
            Equations::TableDriven
        } else {
            Equations::Unrolled
        };
        let coefficients = if equations == Equations::Unrolled && outputs == Outputs::Symbolic {
            Coefficients::Named
        } else {
            Coefficients::Folded
        };
        let acceleration = match (shape.order, shape.free_hub) {
            (o, _) if o.is_nonlinear_in_state() => Acceleration::Solve,
            (_, false) => Acceleration::Inverse,
            (_, true) => Acceleration::Bordered,
        };
        let lanes = (!shape.free_hub
            && equations == Equations::Unrolled
            && outputs == Outputs::Symbolic
            && !shape.runtime_parameters)
            .then_some(match acceleration {
                Acceleration::Solve => Lanes::Cholesky,
                _ => Lanes::Acceleration,
            });
        Plan {
            shape,
            outputs,
            equations,
            coefficients,
            acceleration,
            lanes,
            shared_evaluate_all: shape.dof <= SHARED_EVALUATE_ALL_MAX_DOF
                && equations == Equations::Unrolled,
        }
    }

    /// Why this model cannot keep run-time parameters (`None`: it can): they need equations
    /// and outputs generated as code, whose numbers read the values.
    pub fn refuses_runtime_parameters(&self) -> Option<String> {
        (self.coefficients == Coefficients::Folded).then(|| {
            let [nx, ny] = self.shape.transverse;
            format!(
                "run-time parameters need a model whose equations and outputs are generated as \
                 code: at most {} transverse modes (nx*ny, here {}) and, for a prescribed \
                 zero/first-order hub, fewer than {} degrees of freedom (here {}); larger \
                 models are table-driven with numeric tables, so fold the keys (remove them \
                 from the list) or use fewer modes",
                SYMBOLIC_OUTPUT_MAX_TRANSVERSE,
                nx * ny,
                TABLE_DRIVEN_MIN_DOF,
                self.shape.dof,
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape(dof: usize, transverse: [u32; 2], order: Order, free_hub: bool) -> Shape {
        Shape {
            dof,
            transverse,
            order,
            free_hub,
            runtime_parameters: false,
        }
    }

    #[test]
    fn the_seed_scenes_are_named_unrolled_and_symbolic() {
        let p = Plan::new(shape(9, [3, 2], Order::First, false));
        assert_eq!(
            (
                p.outputs,
                p.equations,
                p.coefficients,
                p.acceleration,
                p.lanes
            ),
            (
                Outputs::Symbolic,
                Equations::Unrolled,
                Coefficients::Named,
                Acceleration::Inverse,
                Some(Lanes::Acceleration)
            )
        );
        assert!(p.shared_evaluate_all && p.refuses_runtime_parameters().is_none());
        let free = Plan::new(shape(10, [3, 2], Order::First, true));
        assert_eq!(
            (free.acceleration, free.lanes),
            (Acceleration::Bordered, None)
        );
        let beam = Plan::new(shape(8, [5, 1], Order::Full, false));
        assert_eq!(
            (beam.acceleration, beam.lanes),
            (Acceleration::Solve, Some(Lanes::Cholesky))
        );
    }

    #[test]
    fn large_models_go_to_tables_and_keep_their_numbers() {
        let outputs = Plan::new(shape(27, [9, 1], Order::First, false));
        assert_eq!(outputs.outputs, Outputs::Tables);
        assert_eq!(outputs.coefficients, Coefficients::Folded);
        assert!(outputs.refuses_runtime_parameters().is_some());
        let tables = Plan::new(shape(64, [4, 2], Order::Zero, false));
        assert_eq!(tables.equations, Equations::TableDriven);
        assert!(!tables.shared_evaluate_all);
        // A free hub or the full order is never table-driven.
        assert_eq!(
            Plan::new(shape(64, [4, 2], Order::Zero, true)).equations,
            Equations::Unrolled
        );
        assert_eq!(
            Plan::new(shape(64, [4, 2], Order::Full, false)).equations,
            Equations::Unrolled
        );
        assert!(!Plan::new(shape(41, [4, 2], Order::Full, false)).shared_evaluate_all);
    }

    #[test]
    fn a_panel_above_eight_modes_puts_every_panels_outputs_on_tables() {
        // A panel model's shape is any other's: its DOF and its largest panel's modes.
        let panels = shape;
        // Two wings of [3, 2] keep symbolic outputs and named coefficients (each panel's
        // own); of [3, 3] (or one of them) tables, with folded values.
        let small = Plan::new(panels(25, [3, 2], Order::First, true));
        assert_eq!(
            (small.outputs, small.coefficients),
            (Outputs::Symbolic, Coefficients::Named)
        );
        assert!(small.refuses_runtime_parameters().is_none());
        for (free, order) in [
            (true, Order::First),
            (false, Order::First),
            (false, Order::Full),
        ] {
            let p = Plan::new(panels(27, [3, 3], order, free));
            assert_eq!(
                (p.outputs, p.equations, p.coefficients, p.lanes),
                (
                    Outputs::Tables,
                    Equations::Unrolled,
                    Coefficients::Folded,
                    None
                ),
                "{order:?}, free hub {free}"
            );
            assert!(p.shared_evaluate_all && p.refuses_runtime_parameters().is_some());
        }
        // The largest panel models validation accepts stay unrolled.
        let largest = Plan::new(panels(63, [10, 6], Order::Zero, false));
        assert_eq!(
            (largest.outputs, largest.equations, largest.acceleration),
            (Outputs::Tables, Equations::Unrolled, Acceleration::Inverse)
        );
    }
}
