//! `kanegen simulate`: run a model, keep its trajectory as a table of outputs and modal
//! coordinates, summarise it, plot it.

use std::ops::ControlFlow;
use std::time::{Duration, Instant};

use crate::output::{Panel, Series, Table};
use kanegen_runtime::integrate::{self, Outcome, Report, Settings};
use kanegen_runtime::model::{Model, Motion};
use kanegen_runtime::simulation::{SampleRef, Sampling, Simulation};

/// What to run. `None` fields take the model's `[simulation]` defaults.
#[derive(Clone, Debug, Default)]
pub struct SimOptions {
    /// End time, s.
    pub t_end: Option<f64>,
    /// Integrator name.
    pub integrator: Option<String>,
    /// Fixed step, s.
    pub step: Option<f64>,
    /// Relative tolerance.
    pub rtol: Option<f64>,
    /// Absolute tolerance.
    pub atol: Option<f64>,
    /// Output interval (rows at exactly 0, S, 2S, …); `None`: every step.
    pub dt_out: Option<f64>,
    /// Wilson's θ.
    pub theta: Option<f64>,
    /// Generalized-α's spectral radius at infinite frequency ρ∞.
    pub rho_inf: Option<f64>,
    /// HHT's α.
    pub hht_alpha: Option<f64>,
    /// Show a progress bar on stderr (for runs longer than about a second, on a terminal).
    pub progress: bool,
}

/// A finished (or diverged) run.
pub struct SimResult {
    /// The model's name.
    pub model: &'static str,
    /// The integrator's name.
    pub integrator: String,
    /// Fixed step or tolerance used, for the summary.
    pub setting: String,
    /// Rows: `t, omega, tip, energy, momentum, [theta], q_…`.
    pub table: Table,
    /// The driver's report (outcome and statistics).
    pub report: Report,
    /// Wall time of the integration (output sampling included).
    pub wall: Duration,
    /// The hub is free (θ, ω are coordinates; energy and momentum are conserved by the
    /// exact equations).
    pub free_hub: bool,
}

impl SimResult {
    /// max |tip| over the rows.
    pub fn max_tip(&self) -> f64 {
        self.table
            .column("tip")
            .unwrap_or_default()
            .iter()
            .fold(0.0, |m, v| m.max(v.abs()))
    }

    /// (E_end − E_0)/|E_0| and max |E − E_0|/|E_0| over the rows.
    pub fn energy_drift(&self) -> (f64, f64) {
        let e = self.table.column("energy").unwrap_or_default();
        let Some(&e0) = e.first() else {
            return (0.0, 0.0);
        };
        let scale = e0.abs().max(f64::MIN_POSITIVE);
        let last = e.last().copied().unwrap_or(e0);
        let max = e.iter().fold(0.0f64, |m, v| m.max((v - e0).abs()));
        ((last - e0) / scale, max / scale)
    }

    /// Same as [`SimResult::energy_drift`] for the angular momentum.
    pub fn momentum_drift(&self) -> (f64, f64) {
        let h = self.table.column("momentum").unwrap_or_default();
        let Some(&h0) = h.first() else {
            return (0.0, 0.0);
        };
        let scale = h0.abs().max(f64::MIN_POSITIVE);
        let last = h.last().copied().unwrap_or(h0);
        let max = h.iter().fold(0.0f64, |m, v| m.max((v - h0).abs()));
        ((last - h0) / scale, max / scale)
    }

    /// True when the run diverged.
    pub fn diverged(&self) -> bool {
        matches!(self.report.outcome, Outcome::Diverged { .. })
    }

    /// The energy drift as text: relative (end, max) for a free hub; a prescribed hub does
    /// work on the plate, so its energy is not conserved and no drift is quoted.
    pub fn energy_drift_text(&self) -> String {
        if self.free_hub {
            let (end, max) = self.energy_drift();
            format!("({end:.3e}, {max:.3e}) relative")
        } else {
            "n/a (the prescribed hub does work on the plate)".into()
        }
    }

    /// The closing summary, several lines of plain text.
    pub fn summary(&self) -> String {
        let s = &self.report.stats;
        let mut out = format!(
            "model {}: {} ({}), t = {:.6} s reached\n  steps {}, rejected {}, RHS evaluations {}, Jacobian evaluations {}, Newton iterations {}\n  wall time {:.3} s; max |tip| = {:.6e} m; energy drift (end, max) = {}",
            self.model,
            self.integrator,
            self.setting,
            self.report.t_reached,
            s.steps,
            s.rejected,
            s.rhs_evals,
            s.jac_evals,
            s.newton_iters,
            self.wall.as_secs_f64(),
            self.max_tip(),
            self.energy_drift_text()
        );
        match &self.report.outcome {
            Outcome::Diverged { t, .. } => {
                let tip = self
                    .table
                    .rows
                    .last()
                    .map_or(f64::NAN, |r| r[2])
                    .to_string();
                out.push_str(&format!(
                    "\n  DIVERGED: {} (last written row: tip = {tip} m; rows up to t = {t:.6} s were written)",
                    self.report.outcome
                ));
            }
            o => out.push_str(&format!("\n  outcome: {o}")),
        }
        out
    }

    /// The figure: tip deflection against time, and ω against time for a free hub.
    pub fn panels(&self, free_hub: bool) -> Vec<Panel> {
        let t = self.table.column("t").unwrap_or_default();
        let series = |name: &str| -> Vec<(f64, f64)> {
            let v = self.table.column(name).unwrap_or_default();
            t.iter().copied().zip(v).collect()
        };
        let title = format!(
            "{} — {} ({}){}",
            self.model,
            self.integrator,
            self.setting,
            if self.diverged() { " — DIVERGED" } else { "" }
        );
        let mut panels = vec![Panel {
            title,
            x_label: "t [s]".into(),
            y_label: "tip deflection u3(a, b/2) [m]".into(),
            series: vec![Series::line("tip", series("tip"), 4000)],
            log: (false, false),
        }];
        if free_hub {
            panels.push(Panel {
                title: "hub rate".into(),
                x_label: "t [s]".into(),
                y_label: "ω [rad/s]".into(),
                series: vec![Series::line("omega", series("omega"), 4000)],
                log: (false, false),
            });
        }
        panels
    }
}

/// The CSV header of a model's trajectory.
pub fn header(model: &dyn Model) -> Vec<String> {
    let info = model.info();
    let mut h: Vec<String> = ["t", "omega", "tip", "energy", "momentum"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let free = matches!(info.motion, Motion::Free);
    if free {
        h.push("theta".into());
    }
    h.extend(
        info.coordinates
            .iter()
            .filter(|c| **c != "theta")
            .map(|c| c.to_string()),
    );
    h
}

/// Resolve the options against the model's defaults into (integrator name, settings,
/// t_end, description of the setting).
///
/// # Errors
/// Invalid combinations, named.
pub fn resolve(
    model: &dyn Model,
    o: &SimOptions,
) -> Result<(String, Settings, f64, String), String> {
    let info = model.info();
    let name = o
        .integrator
        .clone()
        .unwrap_or_else(|| info.simulation.integrator.to_string());
    let mut s = Settings::from_defaults(&info.simulation);
    if let Some(h) = o.step {
        s.step = h;
    }
    if let Some(r) = o.rtol {
        s.rtol = r;
    }
    if let Some(a) = o.atol {
        s.atol = a;
    }
    if let Some(th) = o.theta {
        s.theta = th;
    }
    if let Some(r) = o.rho_inf {
        s.rho_inf = r;
    }
    if let Some(a) = o.hht_alpha {
        s.hht_alpha = a;
    }
    let method = name.parse::<kanegen_runtime::Method>().map_err(|_| {
        integrate::IntegrateError::UnknownIntegrator { name: name.clone() }.to_string()
    })?;
    let adaptive = method.is_adaptive();
    if adaptive && o.step.is_some() {
        return Err(format!(
            "--step is for fixed-step methods; `{name}` is adaptive: use --rtol/--atol"
        ));
    }
    if !adaptive && (o.rtol.is_some() || o.atol.is_some()) {
        return Err(format!(
            "--rtol/--atol are for adaptive methods; `{name}` takes a fixed --step"
        ));
    }
    let t_end = o.t_end.unwrap_or(info.simulation.t_end);
    if !(t_end.is_finite() && t_end > 0.0) {
        return Err(format!("--t-end must be a finite number > 0, got {t_end}"));
    }
    let setting = if adaptive {
        format!("rtol {:e}, atol {:e}", s.rtol, s.atol)
    } else {
        format!("h = {:e} s", s.step)
    };
    Ok((name, s, t_end, setting))
}

/// Run a model.
///
/// # Errors
/// Invalid options or an integration failure that is not divergence.
pub fn simulate(model: &dyn Model, o: &SimOptions) -> Result<SimResult, String> {
    let info = model.info();
    let (name, settings, t_end, setting) = resolve(model, o)?;
    let method = name.parse::<kanegen_runtime::Method>().map_err(|_| {
        integrate::IntegrateError::UnknownIntegrator { name: name.clone() }.to_string()
    })?;
    // Settings are checked before the output interval, as they always were.
    integrate::by_method(method, &settings).map_err(|e| e.to_string())?;
    let sampling = match o.dt_out {
        Some(dt) if dt.is_finite() && dt > 0.0 => Sampling::Every(dt),
        Some(dt) => return Err(format!("--dt-out must be a finite number > 0, got {dt}")),
        None => Sampling::EveryStep,
    };
    let sim = Simulation::new(model)
        .method(method)
        .settings(settings)
        .t_end(t_end)
        .sampling(sampling);
    let free = matches!(info.motion, Motion::Free);
    let mut table = Table {
        header: header(model),
        rows: Vec::new(),
    };
    let mut observer = |s: &SampleRef<'_>| {
        let mut row = Vec::with_capacity(table.header.len());
        row.extend_from_slice(&[s.t, s.omega, s.tip, s.energy, s.momentum]);
        if free {
            row.push(s.theta);
            row.extend_from_slice(&s.q[1..]);
        } else {
            row.extend_from_slice(s.q);
        }
        table.rows.push(row);
        ControlFlow::Continue(())
    };
    let start = Instant::now();
    let bar = if o.progress {
        let b = indicatif::ProgressBar::with_draw_target(
            Some(1000),
            indicatif::ProgressDrawTarget::hidden(),
        );
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} [{bar:40}] {percent:>3}% {elapsed_precise} (eta {eta})",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        b.set_prefix(format!("{} {}", info.name, name));
        Some(b)
    } else {
        None
    };
    let mut shown = false;
    let mut progress = |f: f64| {
        if let Some(b) = &bar {
            // Show the bar only once the run has taken about a second; the stderr target
            // draws nothing when stderr is not a terminal.
            if !shown && start.elapsed() > Duration::from_secs(1) {
                b.set_draw_target(indicatif::ProgressDrawTarget::stderr());
                shown = true;
            }
            b.set_position((f * 1000.0) as u64);
        }
    };
    let report = sim
        .run_with_progress(&mut observer, &mut progress)
        .map_err(|e| format!("{}: integration failed: {e}", info.name))?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    Ok(SimResult {
        model: info.name,
        integrator: name,
        setting,
        table,
        report,
        wall: start.elapsed(),
        free_hub: free,
    })
}
