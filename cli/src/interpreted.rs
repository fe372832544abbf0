//! A model file that is not compiled in, derived at start-up and evaluated without a
//! rebuild: [`Interpreted`] runs the straight-line programs the emitter would turn into
//! Rust (`kanegen_codegen::internal::emit::Programs`, CSE'd, interpreted by
//! `kanegen_codegen::internal::optimize::Program::eval`) — the same derivation, slower evaluation.
//! Large models' outputs use the same quadrature tables the generated code would carry.

use std::time::{Duration, Instant};

use kanegen_codegen::Derived;
use kanegen_codegen::internal::emit::Programs;
use kanegen_codegen::internal::expr::Sym;
use kanegen_codegen::internal::optimize::Program;
use kanegen_codegen::model::ModelSpec;
use kanegen_runtime::fields::{GridOptions, ModelTables};
use kanegen_runtime::{
    Acceleration, Capabilities, HubState, Model, ModelInfo, Outputs, PanelInfo, RequiredTorque,
    SimulationDefaults, SpinMatrices,
};

/// The equations of a model file, derived now and evaluated by interpretation.
pub struct Interpreted {
    info: &'static ModelInfo,
    free: bool,
    symbols: usize,
    q: Vec<Sym>,
    u: Vec<Sym>,
    v: Vec<Sym>,
    omega: Sym,
    omega_dot: Sym,
    progs: Programs,
    acceleration: Option<Program>,
    /// τ_req of a prescribed hub and the generalized-acceleration symbols it reads.
    required: Option<(Program, Vec<Sym>)>,
    tables: Option<ModelTables>,
    spin: &'static SpinMatrices,
    derivation: Duration,
}

impl Interpreted {
    /// Derive `spec` (read from `file` with contents `text`). The description, spin
    /// matrices and source live for the rest of the process (a model is loaded once per
    /// command).
    ///
    /// Run-time parameters (`[parameters] runtime`) are folded: the derivation runs now,
    /// with the values the spec has, so a value set per run is simply derived in.
    pub fn derive(spec: &ModelSpec, file: &str, text: &str) -> Interpreted {
        let start = Instant::now();
        let derived = Derived::folded(spec);
        let tables = derived.output_tables(GridOptions::default());
        let Derived {
            spec: folded,
            eom,
            spin,
            ..
        } = derived;
        let spec = &folded;
        let (q0, u0) = spec.initial_state();
        let coordinates: Vec<&'static str> = eom
            .coordinates
            .iter()
            .map(|c| &*Box::leak(c.clone().into_boxed_str()))
            .collect();
        let sim = &spec.simulation;
        let info = ModelInfo {
            name: Box::leak(spec.name.clone().into_boxed_str()),
            order: spec.order,
            motion: spec.hub.motion,
            coordinates: Box::leak(coordinates.into_boxed_slice()),
            hub_inertia: spec.hub.inertia,
            mass_constant: eom.mass_constant,
            mass_symmetric: eom.mass_symmetric,
            linear: eom.linear,
            initial_q: Box::leak(q0.into_boxed_slice()),
            initial_u: Box::leak(u0.into_boxed_slice()),
            simulation: SimulationDefaults {
                t_end: sim.t_end,
                integrator: sim.integrator,
                step: sim.step,
                rtol: sim.rtol,
                atol: sim.atol,
            },
            // The file's `[hub.torque]` (leaked once per derivation, like the names above:
            // `ModelInfo` hands out `&'static`).
            torque_law: spec.torque.clone().map(|law| &*Box::leak(Box::new(law))),
            source: Some((
                Box::leak(file.to_owned().into_boxed_str()),
                Box::leak(text.to_owned().into_boxed_str()),
            )),
            panels: leak_panels(&eom.panel_tips),
        };
        let progs = Programs::new(&eom);
        let acceleration = eom
            .acceleration
            .as_ref()
            .map(|ids| Program::build(&eom.graph, ids));
        let required = eom
            .required_torque
            .map(|id| (Program::build(&eom.graph, &[id]), eom.ud.clone()));
        Interpreted {
            info: Box::leak(Box::new(info)),
            required,
            free: eom.free_hub,
            symbols: eom.graph.symbol_count(),
            q: eom.q.clone(),
            u: eom.u.clone(),
            v: eom.v.clone(),
            omega: eom.omega,
            omega_dot: eom.omega_dot,
            progs,
            acceleration,
            tables,
            spin: Box::leak(Box::new(spin)),
            derivation: start.elapsed(),
        }
    }

    /// How long the derivation took.
    pub fn derivation_time(&self) -> Duration {
        self.derivation
    }

    /// Symbol values: q, u (or the direction v), and (ω, ω̇) of a prescribed hub.
    fn values(&self, hub: HubState, q: &[f64], u: Option<&[f64]>, v: Option<&[f64]>) -> Vec<f64> {
        let mut vals = vec![0.0; self.symbols];
        let n = self.q.len();
        for i in 0..n {
            vals[self.q[i] as usize] = q[i];
            if let Some(u) = u {
                vals[self.u[i] as usize] = u[i];
            }
            if let Some(v) = v {
                vals[self.v[i] as usize] = v[i];
            }
        }
        if !self.free {
            vals[self.omega as usize] = hub.omega;
            vals[self.omega_dot as usize] = hub.omega_dot;
        }
        vals
    }

    fn outputs_with(&self, omega: f64, theta: f64, q: &[f64], u: &[f64]) -> Outputs {
        let n = self.q.len();
        let off = usize::from(self.free);
        if let Some(t) = &self.tables {
            return kanegen_runtime::fields::model_outputs(t, omega, theta, &q[off..n], &u[off..n]);
        }
        let mut out = [0.0; 3];
        let vals = self.values(HubState::spinning(omega), q, Some(u), None);
        self.progs.outputs.eval(&vals, &mut out);
        Outputs {
            omega,
            theta,
            tip: out[0],
            energy: out[1],
            momentum: out[2],
        }
    }
}

impl Model for Interpreted {
    fn info(&self) -> &'static ModelInfo {
        self.info
    }
    fn mass(&self, hub: HubState, q: &[f64], m: &mut [f64]) {
        let vals = self.values(hub, q, None, None);
        self.progs.mass.eval(&vals, m);
    }
    fn forcing(&self, hub: HubState, q: &[f64], u: &[f64], f: &mut [f64]) {
        let vals = self.values(hub, q, Some(u), None);
        self.progs.forcing.eval(&vals, f);
    }
    fn evaluate_all(
        &self,
        hub: HubState,
        q: &[f64],
        u: &[f64],
        m: &mut [f64],
        f: &mut [f64],
        dq: &mut [f64],
        du: &mut [f64],
    ) {
        let vals = self.values(hub, q, Some(u), None);
        self.progs.mass.eval(&vals, m);
        self.progs.forcing.eval(&vals, f);
        self.progs.forcing_dq.eval(&vals, dq);
        self.progs.forcing_du.eval(&vals, du);
    }
    fn mass_v_dq(&self, hub: HubState, q: &[f64], v: &[f64], out: &mut [f64]) {
        let vals = self.values(hub, q, None, Some(v));
        self.progs.mass_v_dq.eval(&vals, out);
    }
    fn outputs(&self, hub: HubState, q: &[f64], u: &[f64]) -> Outputs {
        if self.free {
            self.outputs_with(u[0], q[0], q, u)
        } else {
            self.outputs_with(hub.omega, hub.theta, q, u)
        }
    }
    fn capabilities(&self) -> Capabilities<'_> {
        Capabilities {
            acceleration: self
                .acceleration
                .as_ref()
                .map(|_| self as &dyn Acceleration),
            required_torque: self.required.as_ref().map(|_| self as &dyn RequiredTorque),
            spin_matrices: Some(self.spin),
            ..Capabilities::default()
        }
    }
}

impl Acceleration for Interpreted {
    fn acceleration(&self, hub: HubState, q: &[f64], u: &[f64], out: &mut [f64]) {
        if let Some(p) = &self.acceleration {
            p.eval(&self.values(hub, q, Some(u), None), out);
        }
    }
}

impl RequiredTorque for Interpreted {
    fn required_torque(&self, hub: HubState, q: &[f64], u: &[f64], u_dot: &[f64]) -> f64 {
        let Some((p, ud)) = self.required.as_ref() else {
            return f64::NAN;
        };
        let mut vals = self.values(hub, q, Some(u), None);
        for (&s, &a) in ud.iter().zip(u_dot) {
            vals[s as usize] = a;
        }
        let mut out = [0.0];
        p.eval(&vals, &mut out);
        out[0]
    }
}

/// The `[[panel]]` tips of a derivation as the static [`PanelInfo`]s of an interpreted
/// model (leaked once per model, as its other static parts).
fn leak_panels(tips: &[(String, Vec<(usize, f64)>)]) -> &'static [PanelInfo] {
    let panels: Vec<PanelInfo> = tips
        .iter()
        .map(|(name, tip)| PanelInfo {
            name: Box::leak(name.clone().into_boxed_str()),
            tip: Box::leak(tip.clone().into_boxed_slice()),
        })
        .collect();
    Box::leak(panels.into_boxed_slice())
}
