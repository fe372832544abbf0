//! One right-hand-side evaluation, u̇ = M⁻¹ f at one state with the solve included, for the
//! seed scenes, three ways side by side:
//!
//! - `rhs/<model>/generated`: the compiled model's `acceleration` (constant M: M⁻¹
//!   folded in at generation time; a free hub at zero/first order: the bordered solve with
//!   the constant deformation block's inverse folded in), else its `forcing` and the runtime's
//!   [`MassSolver`] (a constant M evaluated and factored once, at construction; a
//!   state-dependent M evaluated and factored on every call);
//! - `rhs/<model>/interpreted`: the generator's straight-line [`Program`] interpreter for
//!   f (and M when it depends on the state) with the same solve machinery
//!   ([`LinearSolver`], the solver inside `MassSolver`);
//! - `rhs/<model>/hand_dense`: the hand-written dense nalgebra formulation of the paper's
//!   eq. 23–30 ([`kanegen_testkit::hand_dense`]) on stack matrices, in its fastest form: a
//!   constant M (prescribed hub) folded into the modal matrices once, so a call is dense
//!   matrix-vector products only; a free hub's M assembled from its affine form and
//!   LU-factored per call. `seed_free_full` has none: the full-order equations are
//!   polynomials of degree 4 in the transverse coordinates, not the paper's constant modal
//!   matrices, so there is no "same equations" dense form to hand-write.
//!
//! `rhs_variants/<model>/hand_dense_factored` keeps M and solves with its Cholesky factor
//! each call (stack matrices), `…/hand_dense_dmatrix` the same on heap matrices: the
//! alternatives the baseline was chosen from. `rhs_parts/…` splits the headline scene's
//! generated RHS into spin law, forcing and solve.
//!
//! Each iteration takes the next of eight seeded states (t inside the spin-up ramp, so
//! ω̇ ≠ 0), passed through `black_box`: consecutive calls see different q, so a
//! state-dependent M is really refactored each call (the solvers skip refactoring a matrix
//! equal to the last one). All three are checked against each other before timing.
//!
//! `rhs_parameters/<model>/{folded,runtime}`: a model with run-time parameters against the
//! same model folded (see [`parameters`]).
//!
//! `cargo bench --bench rhs` (quick: `-- --warm-up-time 1 --measurement-time 3`).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use kanegen_codegen::internal::kane::{DeriveOptions, derive};
use kanegen_codegen::internal::optimize::Program;
use kanegen_codegen::model::{ModelSpec, Motion};
use kanegen_runtime::Model;
use kanegen_runtime::linalg::{LinearSolver, MassSolver};
use kanegen_testkit::hand_dense::{DenseRhs, FixedRhs};

/// Number of states cycled through.
const STATES: usize = 8;

struct State {
    t: f64,
    q: Vec<f64>,
    u: Vec<f64>,
}

/// Seeded states (a 64-bit LCG with Knuth's MMIX constants).
fn states(spec: &ModelSpec, n: usize) -> Vec<State> {
    let mut x: u64 = 0x6b61_6e65_6765_6e06;
    let mut uniform = |lo: f64, hi: f64| {
        x = x
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        lo + (hi - lo) * ((x >> 11) as f64 / (1u64 << 53) as f64)
    };
    let free = matches!(spec.hub.motion, Motion::Free);
    let stretch = (spec.modes.stretch_x[0] * spec.modes.stretch_x[1]
        + spec.modes.stretch_y[0] * spec.modes.stretch_y[1]) as usize;
    (0..STATES)
        .map(|_| {
            let t = match spec.hub.motion {
                Motion::SpinUp { ramp_time, .. } => uniform(0.1, 0.9) * ramp_time,
                Motion::Free => uniform(0.0, 10.0),
            };
            let o = usize::from(free);
            let mut q: Vec<f64> = (0..n).map(|_| uniform(-0.3, 0.3)).collect();
            let mut u: Vec<f64> = (0..n).map(|_| uniform(-1.0, 1.0)).collect();
            if free {
                u[0] = uniform(0.5, 2.0);
            }
            for i in o..o + stretch {
                q[i] *= 1e-5;
                u[i] *= 1e-2;
            }
            State { t, q, u }
        })
        .collect()
}

/// The compiled model with the runtime's mass solver.
struct Generated {
    model: &'static dyn Model,
    solver: MassSolver,
    /// The model's `acceleration` needs no run-time solve (constant M, or bordered).
    folded: bool,
    /// Its hub law and u̇ program, held as an integrator holds them.
    law: kanegen_runtime::HubLaw,
    acceleration: Option<&'static dyn kanegen_runtime::Acceleration>,
}

impl Generated {
    fn new(model: &'static dyn Model, folded: bool, s: &State) -> Self {
        let mut g = Generated {
            model,
            solver: MassSolver::new(model.info()),
            folded,
            law: model.info().motion.law(),
            acceleration: model.capabilities().acceleration,
        };
        // A constant M is evaluated and factored here, once.
        let mut out = vec![0.0; s.q.len()];
        g.rhs(s, &mut out);
        g
    }

    fn rhs(&mut self, s: &State, out: &mut [f64]) {
        let hub = self.law.at(s.t);
        if let (true, Some(acceleration)) = (self.folded, self.acceleration) {
            // M⁻¹ (or the deformation block's inverse) folded into the generated
            // coefficients: no factorization at run time.
            acceleration.acceleration(hub, &s.q, &s.u, out);
            return;
        }
        self.model.forcing(hub, &s.q, &s.u, out);
        self.solver
            .solve(self.model, s.t, &s.q, out)
            .expect("mass matrix factors");
    }
}

/// The generator's straight-line interpreter with the same solve machinery.
struct Interpreted {
    model: &'static dyn Model,
    q: Vec<usize>,
    u: Vec<usize>,
    omega: usize,
    omega_dot: usize,
    values: Vec<f64>,
    mass: Program,
    forcing: Program,
    mass_constant: bool,
    matrix: Vec<f64>,
    solver: LinearSolver,
}

impl Interpreted {
    fn new(spec: &ModelSpec, model: &'static dyn Model) -> Self {
        let opts = DeriveOptions {
            outputs: false,
            ..DeriveOptions::default()
        };
        let eom = derive(spec, opts);
        let n = eom.dof;
        let mut it = Interpreted {
            model,
            q: eom.q.iter().map(|&s| s as usize).collect(),
            u: eom.u.iter().map(|&s| s as usize).collect(),
            omega: eom.omega as usize,
            omega_dot: eom.omega_dot as usize,
            values: vec![0.0; eom.graph.symbol_count()],
            mass: Program::build(&eom.graph, &eom.mass),
            forcing: Program::build(&eom.graph, &eom.forcing),
            mass_constant: eom.mass_constant,
            matrix: vec![0.0; n * n],
            solver: LinearSolver::new(n, eom.mass_symmetric),
        };
        if it.mass_constant {
            it.mass.eval(&it.values, &mut it.matrix);
            it.solver.factor(&it.matrix).expect("mass matrix factors");
        }
        it
    }

    fn rhs(&mut self, s: &State, out: &mut [f64]) {
        for (i, (&q, &u)) in self.q.iter().zip(&self.u).enumerate() {
            self.values[q] = s.q[i];
            self.values[u] = s.u[i];
        }
        // A free hub's ω is u[0], already set.
        if let Some((w, wd)) = kanegen_testkit::spin(self.model, s.t) {
            self.values[self.omega] = w;
            self.values[self.omega_dot] = wd;
        }
        if !self.mass_constant {
            self.mass.eval(&self.values, &mut self.matrix);
            self.solver
                .factor(&self.matrix)
                .expect("mass matrix factors");
        }
        self.forcing.eval(&self.values, out);
        self.solver.solve_in_place(out).expect("factored");
    }
}

fn spec_of(name: &str) -> ModelSpec {
    kanegen_testkit::spec(name)
}

/// Entry-wise agreement to 1e-9 relative of two evaluations of u̇.
fn check(what: &str, a: &[f64], b: &[f64]) {
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= 1e-9 * y.abs().max(f64::MIN_POSITIVE),
            "{what}: u̇[{i}] = {x:e} vs generated {y:e}"
        );
    }
}

/// Times `rhs` over the cycled states as benchmark `id` of `group`.
fn time<F: FnMut(&State, &mut [f64])>(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    id: &str,
    states: &[State],
    mut rhs: F,
) {
    let mut out = vec![0.0; states[0].q.len()];
    let mut i = 0;
    group.bench_function(id, |b| {
        b.iter(|| {
            i = (i + 1) % STATES;
            rhs(black_box(&states[i]), black_box(&mut out));
        })
    });
}

/// The stack-matrix dense formulation, as a closure (its dimension is a type).
type HandRhs = Box<dyn Fn(f64, &[f64], &[f64], &mut [f64]) -> bool>;

fn fixed_hand_dense(spec: &ModelSpec, n: usize, premultiplied: bool) -> Option<HandRhs> {
    macro_rules! boxed {
        ($n:literal) => {
            FixedRhs::<$n>::fixed(spec).ok().map(|r| {
                let r = if premultiplied { r.premultiplied() } else { r };
                Box::new(move |t, q: &[f64], u: &[f64], out: &mut [f64]| r.rhs(t, q, u, out))
                    as HandRhs
            })
        };
    }
    match n {
        9 => boxed!(9),
        10 => boxed!(10),
        _ => None,
    }
}

fn bench_model(c: &mut Criterion, name: &str) {
    let spec = spec_of(name);
    let model = kanegen::find(name).unwrap_or_else(|| panic!("model {name} is not compiled"));
    let n = model.info().dof();
    let states = states(&spec, n);
    let eom = derive(
        &spec,
        DeriveOptions {
            outputs: false,
            ..DeriveOptions::default()
        },
    );
    let folded = eom.mass_constant || eom.bordered;
    let mut generated = Generated::new(model, folded, &states[0]);
    let mut interpreted = Interpreted::new(&spec, model);
    let hand = fixed_hand_dense(&spec, n, true);
    let factored = fixed_hand_dense(&spec, n, false).filter(|_| model.info().mass_constant);
    let dense = DenseRhs::dense(&spec).ok();

    for s in &states {
        let (mut g, mut x) = (vec![0.0; n], vec![0.0; n]);
        generated.rhs(s, &mut g);
        interpreted.rhs(s, &mut x);
        check(&format!("{name} interpreted"), &x, &g);
        if let (Some(hand), Some(dense)) = (&hand, &dense) {
            assert!(hand(s.t, &s.q, &s.u, &mut x));
            check(&format!("{name} hand_dense"), &x, &g);
            assert!(dense.rhs(s.t, &s.q, &s.u, &mut x));
            check(&format!("{name} hand_dense_dmatrix"), &x, &g);
        }
        if let Some(factored) = &factored {
            assert!(factored(s.t, &s.q, &s.u, &mut x));
            check(&format!("{name} hand_dense_factored"), &x, &g);
        }
    }

    let mut group = c.benchmark_group(format!("rhs/{name}"));
    time(&mut group, "generated", &states, |s, out| {
        generated.rhs(s, out)
    });
    time(&mut group, "interpreted", &states, |s, out| {
        interpreted.rhs(s, out)
    });
    if let Some(hand) = &hand {
        time(&mut group, "hand_dense", &states, |s, out| {
            assert!(hand(s.t, &s.q, &s.u, out));
        });
    }
    group.finish();

    if let Some(dense) = &dense {
        let mut group = c.benchmark_group(format!("rhs_variants/{name}"));
        time(&mut group, "hand_dense_dmatrix", &states, |s, out| {
            assert!(dense.rhs(s.t, &s.q, &s.u, out));
        });
        if let Some(factored) = &factored {
            time(&mut group, "hand_dense_factored", &states, |s, out| {
                assert!(factored(s.t, &s.q, &s.u, out));
            });
        }
        group.finish();
    }
}

/// Where the generated RHS of the headline scene spends its time: the spin law (one sin,
/// one cos), the forcing at a given (ω, ω̇), and the solve with the factored constant M.
fn parts(c: &mut Criterion, name: &str) {
    let spec = spec_of(name);
    let model = kanegen::find(name).unwrap_or_else(|| panic!("model {name} is not compiled"));
    let n = model.info().dof();
    let states = states(&spec, n);
    let mut solver = Generated::new(model, false, &states[0]).solver;
    let mut group = c.benchmark_group(format!("rhs_parts/{name}"));
    time(&mut group, "spin_law", &states, |s, out| {
        let (w, wd) = kanegen_testkit::spin(model, s.t).unwrap_or_default();
        out[0] = w;
        out[1] = wd;
    });
    time(&mut group, "forcing_at_spin", &states, |s, out| {
        model.forcing(
            kanegen_runtime::HubState {
                omega: s.u[0],
                omega_dot: s.u[1],
                ..Default::default()
            },
            &s.q,
            &s.u,
            out,
        )
    });
    time(&mut group, "mass_solve", &states, |s, out| {
        out.copy_from_slice(&s.u);
        solver.solve(model, s.t, &s.q, out).expect("factored");
    });
    group.finish();
}

/// The RHS of a model with run-time parameters (generated with them as symbols, its
/// constant inverse computed once per parameter set) against the same model folded:
/// `rhs_parameters/<folded>/{folded,runtime}` — param_free_fast keeps three keys (E, ρ, J)
/// symbolic, param_spinup five (a, b, h, ν, r0).
fn parameters(c: &mut Criterion, folded: &str, runtime: &str) {
    let spec = spec_of(folded);
    let f = kanegen::find(folded).unwrap_or_else(|| panic!("model {folded} is not compiled"));
    let r = kanegen::find(runtime).unwrap_or_else(|| panic!("model {runtime} is not compiled"));
    let n = f.info().dof();
    let states = states(&spec, n);
    for s in &states {
        let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
        kanegen_runtime::acceleration(f, f.info().hub_at(s.t), &s.q, &s.u, &mut a);
        kanegen_runtime::acceleration(r, r.info().hub_at(s.t), &s.q, &s.u, &mut b);
        check(&format!("{runtime} vs {folded}"), &b, &a);
    }
    let mut group = c.benchmark_group(format!("rhs_parameters/{folded}"));
    time(&mut group, "folded", &states, |s, out| {
        kanegen_runtime::acceleration(f, f.info().hub_at(s.t), &s.q, &s.u, out)
    });
    time(&mut group, "runtime", &states, |s, out| {
        kanegen_runtime::acceleration(r, r.info().hub_at(s.t), &s.q, &s.u, out)
    });
    group.finish();
}

fn rhs(c: &mut Criterion) {
    parameters(c, "seed_free_fast", "param_free_fast");
    parameters(c, "seed_spinup_omega10", "param_spinup");
    for name in [
        "seed_spinup_omega10",
        "seed_spinup_omega15_zero",
        "seed_free_fast",
        "seed_free_full",
    ] {
        bench_model(c, name);
    }
    parts(c, "seed_spinup_omega10");
}

criterion_group!(benches, rhs);
criterion_main!(benches);
