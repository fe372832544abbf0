//! `kanegen simulate`: run a model, keep its trajectory as a table of outputs and modal
//! coordinates, summarise it, plot it.

use std::ops::ControlFlow;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::TrySendError;
use std::time::{Duration, Instant};

use crate::output::{Decimator, Panel, Series, Table};
use kanegen_runtime::balance::{Balance, BalanceSummary, StepNodes, damping_matrix};
use kanegen_runtime::integrate::{self, Outcome, OutputSpec, Report, Run, Settings};
use kanegen_runtime::model::{Model, Motion, Outputs, outputs_and_torque};
use kanegen_runtime::{LANES, Lanes};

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
    /// Also keep the generalized speeds of the deformation coordinates: the rows end with
    /// the columns [`speed_names`] (`u_…`, after the `q_…`). Off for the CLI's CSV.
    pub speeds: bool,
}

/// Points kept per plotted series (the plot of a run of any length is drawn from about
/// this many points, thinned while the run goes).
pub const PLOT_POINTS: usize = 4000;

/// Start, end and largest deviation from the start of one output column.
#[derive(Clone, Copy, Debug, Default)]
pub struct Drift {
    /// The first value.
    pub first: Option<f64>,
    /// The last value.
    pub last: f64,
    /// max |v − first|.
    pub max_dev: f64,
}

impl Drift {
    fn push(&mut self, v: f64) {
        let first = *self.first.get_or_insert(v);
        self.last = v;
        self.max_dev = self.max_dev.max((v - first).abs());
    }

    /// (end − first)/|first| and max |v − first|/|first|; (0, 0) without rows.
    pub fn relative(&self) -> (f64, f64) {
        let Some(v0) = self.first else {
            return (0.0, 0.0);
        };
        let scale = v0.abs().max(f64::MIN_POSITIVE);
        ((self.last - v0) / scale, self.max_dev / scale)
    }
}

/// What the summary and the plot need from the rows, in memory bounded whatever the run's
/// length: running extremes and drifts, and thinned series for the plot.
#[derive(Clone, Debug)]
pub struct RunStats {
    /// Rows seen.
    pub rows: u64,
    /// max |tip|.
    pub max_tip: f64,
    /// The last row's tip deflection (NaN without rows).
    pub last_tip: f64,
    /// Energy column.
    pub energy: Drift,
    /// Momentum column.
    pub momentum: Drift,
    /// (t, tip), thinned.
    pub tip: Decimator,
    /// (t, ω), thinned.
    pub omega: Decimator,
    /// (t, τ), thinned (the `torque` column).
    pub torque: Decimator,
    /// Some row had a nonzero torque.
    pub torqued: bool,
    /// A `[[panel]]` model's `tip_<name>` columns: the index of the first in a row, and
    /// each panel's name and thinned (t, tip) series.
    pub panel_tips: Option<(usize, Vec<(String, Decimator)>)>,
}

impl Default for RunStats {
    fn default() -> Self {
        RunStats::over(f64::NAN)
    }
}

impl RunStats {
    /// Statistics of a run over 0..`t_end`: the plot series keep, per pixel column of
    /// that range, the first, lowest, highest and last point ([`Decimator::over`]).
    pub fn over(t_end: f64) -> Self {
        RunStats {
            rows: 0,
            max_tip: 0.0,
            last_tip: f64::NAN,
            energy: Drift::default(),
            momentum: Drift::default(),
            tip: Decimator::over(PLOT_POINTS, 0.0, t_end),
            omega: Decimator::over(PLOT_POINTS, 0.0, t_end),
            torque: Decimator::over(PLOT_POINTS, 0.0, t_end),
            torqued: false,
            panel_tips: None,
        }
    }

    /// [`RunStats::over`] keeping a series per panel of a `[[panel]]` model.
    pub fn for_model(model: &dyn Model, t_end: f64) -> Self {
        let mut s = RunStats::over(t_end);
        let names = &model.info().panels;
        if !names.is_empty() {
            let first = header(model)
                .iter()
                .position(|h| h.starts_with("tip_"))
                .unwrap_or(0);
            let series = names
                .iter()
                .map(|p| (p.name.to_owned(), Decimator::over(PLOT_POINTS, 0.0, t_end)))
                .collect();
            s.panel_tips = Some((first, series));
        }
        s
    }

    /// Take one row `t, omega, tip, energy, momentum, …`.
    fn push(&mut self, row: &[f64]) {
        let [t, omega, tip, energy, momentum, torque, ..] = *row else {
            return;
        };
        self.rows += 1;
        self.max_tip = self.max_tip.max(tip.abs());
        self.last_tip = tip;
        self.energy.push(energy);
        self.momentum.push(momentum);
        self.tip.push((t, tip));
        self.omega.push((t, omega));
        self.torque.push((t, torque));
        self.torqued |= torque.is_finite() && torque != 0.0;
        if let Some((first, series)) = &mut self.panel_tips {
            for (k, (_, d)) in series.iter_mut().enumerate() {
                if let Some(&v) = row.get(*first + k) {
                    d.push((t, v));
                }
            }
        }
    }
}

/// Estimated size of the CSV of a run: (rows, columns, bytes), with at most 24 bytes per
/// field (a shortest round-trip f64 and its separator). `None` when the number of rows
/// cannot be known before the run (an adaptive method without `--dt-out`).
///
/// # Errors
/// Invalid options, as [`run_scene`].
pub fn estimate_output(
    model: &dyn Model,
    o: &SimOptions,
) -> Result<Option<(f64, usize, f64)>, String> {
    let (name, settings, t_end, _) = resolve(model, o)?;
    let columns = header(model).len();
    let interval = match o.dt_out {
        Some(dt) => dt,
        None => {
            let adaptive = name
                .parse::<kanegen_runtime::Method>()
                .is_ok_and(|m| m.is_adaptive());
            if adaptive {
                return Ok(None);
            }
            settings.step
        }
    };
    if !(interval.is_finite() && interval > 0.0) {
        return Ok(None);
    }
    let rows = (t_end / interval).floor() + 1.0;
    Ok(Some((rows, columns, rows * columns as f64 * 24.0)))
}

/// The process-wide flag set by SIGINT (Ctrl-C), SIGTERM and SIGHUP, installing the
/// handlers on first use. A run given it stops at its next output row.
///
/// The handlers set the flag themselves (`signal_hook::flag`), with no thread of their
/// own: starting one cost every command about a tenth of a millisecond.
///
/// # Errors
/// A handler could not be installed.
pub fn interrupt_flag() -> Result<&'static AtomicBool, String> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    static FLAG: OnceLock<Result<std::sync::Arc<AtomicBool>, String>> = OnceLock::new();
    let flag = FLAG.get_or_init(|| {
        let flag = std::sync::Arc::new(AtomicBool::new(false));
        for (signal, name) in [(SIGINT, "SIGINT"), (SIGTERM, "SIGTERM"), (SIGHUP, "SIGHUP")] {
            signal_hook::flag::register(signal, std::sync::Arc::clone(&flag))
                .map_err(|e| format!("cannot install the {name} handler: {e}"))?;
        }
        Ok(flag)
    });
    match flag {
        Ok(flag) => Ok(flag.as_ref()),
        Err(e) => Err(e.clone()),
    }
}

/// A finished (or diverged) run.
pub struct SimResult {
    /// The model's name.
    pub model: &'static str,
    /// The integrator's name.
    pub integrator: String,
    /// Fixed step or tolerance used, for the summary.
    pub setting: String,
    /// Rows: `t, omega, tip, energy, momentum, torque, [theta], q_…` ([`run_scene`]); only
    /// the header when the rows were streamed ([`run_streaming`]).
    pub table: Table,
    /// Summary statistics and plot series of the rows (bounded memory).
    pub stats: RunStats,
    /// The run was stopped by SIGINT or SIGTERM (at `report.t_reached`).
    pub interrupted: bool,
    /// The driver's report (outcome and statistics).
    pub report: Report,
    /// Wall time of the integration (output sampling included).
    pub wall: Duration,
    /// The hub is free (θ, ω are coordinates; energy and momentum are conserved by the
    /// exact equations).
    pub free_hub: bool,
    /// The work–energy and momentum balances over every accepted step
    /// ([`kanegen_runtime::balance`]).
    pub balance: BalanceSummary,
    /// The hub's moment of inertia J (the model's `hub.inertia`), kg m²: with the energy
    /// scale it sets the momentum below which H is at rounding level
    /// ([`SimResult::balance_text`]).
    pub hub_inertia: f64,
}

/// [`SimResult::balance_text`]: a momentum scale at or below this fraction of √(2 J S_E) (the
/// hub's momentum at the energy of the run) is rounding noise — far above the 1e-16 relative
/// rounding of terms of that size summed over a run, far below any residual the balance
/// reports for a moving hub.
const MOMENTUM_ROUNDING: f64 = 1e-10;

impl SimResult {
    /// max |tip| over the rows.
    pub fn max_tip(&self) -> f64 {
        self.stats.max_tip
    }

    /// (E_end − E_0)/|E_0| and max |E − E_0|/|E_0| over the rows.
    pub fn energy_drift(&self) -> (f64, f64) {
        self.stats.energy.relative()
    }

    /// Same as [`SimResult::energy_drift`] for the angular momentum.
    pub fn momentum_drift(&self) -> (f64, f64) {
        self.stats.momentum.relative()
    }

    /// True when the run diverged.
    pub fn diverged(&self) -> bool {
        matches!(self.report.outcome, Outcome::Diverged { .. })
    }

    /// The time the driver found the run diverged, if it did.
    pub fn divergence_time(&self) -> Option<f64> {
        match self.report.outcome {
            Outcome::Diverged { t, .. } => Some(t),
            _ => None,
        }
    }

    /// A dashed vertical line at the divergence time, labelled, for a plot of the run
    /// (`who`: whose divergence, e.g. "zero order"; empty for the run alone).
    pub fn divergence_marker(&self, who: &str) -> Option<Series> {
        self.divergence_time().map(|t| {
            let who = if who.is_empty() {
                String::new()
            } else {
                format!("{who} ")
            };
            Series::vertical_marker(&format!("{who}diverged at t = {t:.3} s"), t)
        })
    }

    /// The balances as text: the work–energy residual
    /// E − E0 − ∫τω dt + ∫q̇ᵀCq̇ dt and the momentum residual H − H0 − ∫τ dt, (end, max)
    /// relative to their scales (docs/physics.md §10), with the work and the dissipation.
    pub fn balance_text(&self) -> String {
        let b = &self.balance;
        let (e_end, e_max) = b.energy_relative();
        let (h_end, h_max) = b.momentum_relative();
        if b.impulse.is_nan() {
            return "work–energy and momentum balances n/a (the model does not generate the \
                    required hub torque τ_req)"
                .into();
        }
        let energy = format!(
            "work–energy balance residual (end, max) = ({e_end:.3e}, {e_max:.3e}) of {:.6e} J \
             (work ∫τω dt = {:.6e} J, dissipated ∫q̇ᵀCq̇ dt = {:.6e} J)",
            b.energy_scale, b.work, b.dissipated
        );
        // A run whose angular momentum is zero by symmetry (mirrored wings, no torque) has
        // a scale S_H of rounding noise, and a residual "of" it says nothing: compared
        // instead with the momentum the hub would carry at the run's energy, √(2 J S_E).
        let hub_momentum = (2.0 * self.hub_inertia * b.energy_scale).sqrt();
        if hub_momentum > 0.0 && b.momentum_scale <= MOMENTUM_ROUNDING * hub_momentum {
            return format!(
                "{energy}\n  momentum balance: H and ∫τ dt stay at rounding level (max |H|, |∫τ dt| \
                 = {:.3e} kg m²/s against √(2 J E) = {hub_momentum:.6e} kg m²/s): no momentum to \
                 balance",
                b.momentum_scale
            );
        }
        format!(
            "{energy}\n  momentum balance residual (end, max) = ({h_end:.3e}, {h_max:.3e}) of \
             {:.6e} kg m²/s (∫τ dt = {:.6e} N m s)",
            b.momentum_scale, b.impulse
        )
    }

    /// The closing summary, several lines of plain text.
    pub fn summary(&self) -> String {
        let s = &self.report.stats;
        let mut out = format!(
            "model {}: {} ({}), t = {:.6} s reached\n  steps {}, rejected {}, RHS evaluations {}, Jacobian evaluations {}, Newton iterations {}, factorizations {}\n  wall time {:.3} s; max |tip| = {:.6e} m\n  {}",
            self.model,
            self.integrator,
            self.setting,
            self.report.t_reached,
            s.steps,
            s.rejected,
            s.rhs_evals,
            s.jac_evals,
            s.newton_iters,
            s.factorizations,
            self.wall.as_secs_f64(),
            self.max_tip(),
            self.balance_text()
        );
        match &self.report.outcome {
            Outcome::Stopped { t } if self.interrupted => out.push_str(&format!(
                "\n  interrupted at t = {t:.6} s (SIGINT/SIGTERM): {} complete rows up to there were written",
                self.stats.rows
            )),
            Outcome::Diverged { t, .. } => {
                let tip = self.stats.last_tip.to_string();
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
        let series = |name: &str| -> Vec<(f64, f64)> {
            match name {
                "tip" => self.stats.tip.points(),
                "torque" => self.stats.torque.points(),
                _ => self.stats.omega.points(),
            }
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
            y_label: "tip deflection [m]".into(),
            series: match &self.stats.panel_tips {
                // One line per panel (`tip` is the first panel's).
                Some((_, tips)) => tips
                    .iter()
                    .map(|(name, d)| Series::line(&format!("tip_{name}"), d.points(), PLOT_POINTS))
                    .collect(),
                None => vec![Series::line("tip", series("tip"), PLOT_POINTS)],
            },
            log: (false, false),
        }];
        if free_hub && self.stats.torqued {
            panels.push(Panel {
                title: "hub torque".into(),
                x_label: "t [s]".into(),
                y_label: "τ [N m]".into(),
                series: vec![Series::line("torque", series("torque"), PLOT_POINTS)],
                log: (false, false),
            });
        }
        if free_hub {
            panels.push(Panel {
                title: "hub rate".into(),
                x_label: "t [s]".into(),
                y_label: "ω [rad/s]".into(),
                series: vec![Series::line("omega", series("omega"), PLOT_POINTS)],
                log: (false, false),
            });
        }
        if let Some(marker) = self.divergence_marker("") {
            for p in &mut panels {
                p.series.push(marker.clone());
            }
        }
        panels
    }
}

/// The CSV header of a model's trajectory.
pub fn header(model: &dyn Model) -> Vec<String> {
    let info = model.info();
    let mut h: Vec<String> = ["t", "omega", "tip", "energy", "momentum", "torque"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let free = matches!(info.motion, Motion::Free);
    if free {
        h.push("theta".into());
    }
    h.extend(info.panels.iter().map(|p| format!("tip_{}", p.name)));
    h.extend(
        info.coordinates
            .iter()
            .filter(|c| **c != "theta")
            .map(|c| c.to_string()),
    );
    h
}

/// The names of the speed columns ([`SimOptions::speeds`]): `u_<name>` for every
/// coordinate `q_<name>` other than θ (whose speed is the `omega` column).
pub fn speed_names(model: &dyn Model) -> Vec<String> {
    model
        .info()
        .coordinates
        .iter()
        .filter(|c| **c != "theta")
        .map(|c| format!("u_{}", c.strip_prefix("q_").unwrap_or(c)))
        .collect()
}

/// [`header`], followed by [`speed_names`] when `speeds`.
pub fn header_with(model: &dyn Model, speeds: bool) -> Vec<String> {
    let mut h = header(model);
    if speeds {
        h.extend(speed_names(model));
    }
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
    // A method's own parameter given to another method would be silently ignored.
    for (flag, given, owner) in [
        (
            "--theta",
            o.theta.is_some(),
            kanegen_runtime::Method::WilsonTheta,
        ),
        (
            "--rho-inf",
            o.rho_inf.is_some(),
            kanegen_runtime::Method::GeneralizedAlpha,
        ),
        (
            "--hht-alpha",
            o.hht_alpha.is_some(),
            kanegen_runtime::Method::Hht,
        ),
    ] {
        if given && method != owner {
            return Err(format!(
                "{flag} is a parameter of `{owner}`; `{name}` does not use it (drop it, or use \
                 --integrator {owner})"
            ));
        }
    }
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
    for (flag, key, value) in [
        ("--t-end", "simulation.t_end", o.t_end),
        ("--step", "simulation.step", o.step),
        ("--rtol", "simulation.rtol", o.rtol),
        ("--atol", "simulation.atol", o.atol),
    ] {
        if let Some(x) = value {
            check_flag(flag, key, x)?;
        }
    }
    if let Some(dt) = o.dt_out
        && !(dt.is_finite() && dt > 0.0)
    {
        return Err(format!(
            "--dt-out {}: must be a finite number > 0 (s)",
            number_text(dt)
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

/// Check a flag's value against the rule of the model-file key it overrides (the key
/// schema, [`kanegen_core::schema`]): the same bound and range, the message naming the flag.
///
/// # Errors
/// The value outside the bound or range, with what is allowed.
pub fn check_flag(flag: &str, key: &str, x: f64) -> Result<(), String> {
    let k = kanegen_core::schema::key(key);
    let kanegen_core::schema::Value::Number(rule) = k.value else {
        return Ok(());
    };
    if !rule.accepts(x) {
        return Err(format!(
            "{flag} {}: {}",
            number_text(x),
            rule.describe(k.unit)
        ));
    }
    match rule.outside(x, k.unit) {
        Some(why) => Err(format!("{flag} {}: {why}", number_text(x))),
        None => Ok(()),
    }
}

/// A number as a message shows it: the shorter of the plain and the exponent form (as
/// one would type it: `-1e-3`, `0.01`, `1e10`).
pub fn number_text(x: f64) -> String {
    let (plain, exp) = (format!("{x}"), format!("{x:e}"));
    if exp.len() < plain.len() { exp } else { plain }
}

/// Run a model, keeping every row in [`SimResult::table`].
///
/// # Errors
/// Invalid options or an integration failure that is not divergence.
pub fn run_scene(model: &dyn Model, o: &SimOptions) -> Result<SimResult, String> {
    run_scene_until(model, o, None)
}

/// [`run_scene`], stopping at the next output row once `stop` is set
/// ([`SimResult::interrupted`]).
///
/// # Errors
/// As [`run_scene`].
pub fn run_scene_until(
    model: &dyn Model,
    o: &SimOptions,
    stop: Option<&AtomicBool>,
) -> Result<SimResult, String> {
    keep_rows(model, o, stop, false)
}

/// [`run_scene_until`] with the rows made on a second thread when the machine has two
/// cores or more, as [`run_streaming_threaded`]: the same rows, bit for bit, sooner. For
/// a caller that runs one scene at a time (the Python module's `Model.simulate`), not for
/// scenes already run in parallel.
///
/// # Errors
/// As [`run_scene`].
pub fn run_scene_threaded_until(
    model: &dyn Model,
    o: &SimOptions,
    stop: Option<&AtomicBool>,
) -> Result<SimResult, String> {
    keep_rows(model, o, stop, two_cores())
}

/// True when the machine has a core for the row thread beside the integrating one.
fn two_cores() -> bool {
    std::thread::available_parallelism().is_ok_and(|n| n.get() > 1)
}

/// Run a model, keeping every row ([`run_scene_until`], [`run_scene_threaded_until`]).
fn keep_rows(
    model: &dyn Model,
    o: &SimOptions,
    stop: Option<&AtomicBool>,
    threaded: bool,
) -> Result<SimResult, String> {
    let mut rows = Vec::new();
    let mut keep = |row: &[f64]| {
        rows.push(row.to_vec());
        Ok(())
    };
    let mut r = stream(model, o, &mut keep, stop, threaded)?;
    r.table.rows = rows;
    Ok(r)
}

/// Run a model, handing each row to `sink` as it is computed (nothing accumulates: the
/// summary and the plot come from [`RunStats`]). With `stop`, the run ends at the next
/// output row once the flag is set ([`SimResult::interrupted`]).
///
/// # Errors
/// Invalid options, an integration failure that is not divergence, or the sink's error.
pub fn run_streaming(
    model: &dyn Model,
    o: &SimOptions,
    sink: &mut (dyn FnMut(&[f64]) -> Result<(), String> + Send),
    stop: Option<&AtomicBool>,
) -> Result<SimResult, String> {
    stream(model, o, sink, stop, false)
}

/// [`run_streaming`] with the rows made on a second thread: the integrating thread only
/// copies each sampled state (t, q, u); the other evaluates the outputs and the `torque`
/// column (a u̇ per row), keeps the statistics and calls `sink` — so writing a CSV
/// overlaps the integration instead of following each step. The rows, their order and
/// their values are those of [`run_streaming`]. When the row thread falls behind (four
/// batches of 16 states waiting) the integrating thread makes the next batch's rows itself,
/// so the work splits between the two as their speeds allow. On a machine with one core it
/// is [`run_streaming`].
///
/// A failing `sink` stops the run at the next sampled state after the failure.
///
/// # Errors
/// As [`run_streaming`].
pub fn run_streaming_threaded(
    model: &dyn Model,
    o: &SimOptions,
    sink: &mut (dyn FnMut(&[f64]) -> Result<(), String> + Send),
    stop: Option<&AtomicBool>,
) -> Result<SimResult, String> {
    stream(model, o, sink, stop, two_cores())
}

/// Sampled states handed to the row thread at a time (small, so that little is left for
/// the row thread alone when the integration ends).
const BATCH: usize = 16;
/// Accepted steps handed to the row thread's balance at a time.
const STEPS_PER_BATCH: usize = 16;
/// Batches in flight before the integrating thread makes rows itself.
const BATCHES_IN_FLIGHT: usize = 4;

/// What the integrating thread hands the row thread, in the rows' order.
enum Batch {
    /// Sampled states (t, q…, u…) whose rows are still to be made.
    States(Vec<f64>),
    /// Rows the integrating thread made itself while the row thread was behind.
    Rows(Vec<f64>),
    /// Accepted steps' states at the balance's nodes, for the row thread's
    /// [`Balance::consume`] (in the steps' order: these are always sent, never made here;
    /// [`STEPS_PER_BATCH`] at a time, so the row thread wakes once for several steps).
    Steps(Vec<StepNodes>),
}

/// Makes the CSV rows `t, omega, tip, energy, momentum, torque, [theta], [tip_<panel>…],
/// q_…` of sampled
/// states, keeping its buffers.
struct RowMaker<'m> {
    model: &'m dyn Model,
    free: bool,
    speeds: bool,
    n: usize,
    row: Vec<f64>,
    q: Vec<Lanes>,
    u: Vec<Lanes>,
}

impl<'m> RowMaker<'m> {
    fn new(model: &'m dyn Model, speeds: bool) -> Self {
        let info = model.info();
        let n = info.dof();
        RowMaker {
            model,
            free: matches!(info.motion, Motion::Free),
            speeds,
            n,
            row: Vec::with_capacity(header_with(model, speeds).len()),
            q: vec![Lanes::ZERO; n],
            u: vec![Lanes::ZERO; n],
        }
    }

    /// The rows of a batch of sampled states (t, q…, u…), one after the other: LANES
    /// states at a time through [`Model::outputs_and_torque_lanes`], the rest one by one
    /// (the same numbers either way).
    fn make_all(&mut self, states: &[f64], columns: usize) -> Vec<f64> {
        let (n, width) = (self.n, 1 + 2 * self.n);
        let mut rows = Vec::with_capacity(states.len() / width * columns);
        let groups = states.chunks_exact(width * LANES);
        let rest = groups.remainder();
        for group in groups {
            let state = |l: usize| &group[l * width..(l + 1) * width];
            let states: [&[f64]; LANES] = std::array::from_fn(state);
            for k in 0..n {
                self.q[k] = Lanes::gather(states, 1 + k);
                self.u[k] = Lanes::gather(states, 1 + n + k);
            }
            let t = states.map(|s| s[0]);
            let mut out = [(Outputs::default(), 0.0); LANES];
            kanegen_runtime::rows::rows_at(self.model, t, &self.q, &self.u, &mut out);
            for (s, (o, torque)) in states.iter().zip(out) {
                let (q, u) = s[1..].split_at(n);
                rows.extend_from_slice(self.row_of(s[0], q, u, o, torque));
            }
        }
        for state in rest.chunks_exact(width) {
            let (q, u) = state[1..].split_at(n);
            rows.extend_from_slice(self.make(state[0], q, u));
        }
        rows
    }

    fn make(&mut self, t: f64, q: &[f64], u: &[f64]) -> &[f64] {
        let (out, torque) = outputs_and_torque(self.model, t, q, u);
        self.row_of(t, q, u, out, torque)
    }

    fn row_of(&mut self, t: f64, q: &[f64], u: &[f64], out: Outputs, torque: f64) -> &[f64] {
        let row = &mut self.row;
        row.clear();
        row.extend_from_slice(&[t, out.omega, out.tip, out.energy, out.momentum, torque]);
        if self.free {
            row.push(out.theta);
        }
        row.extend(self.model.info().panels.iter().map(|p| p.tip_at(q)));
        if self.free {
            row.extend_from_slice(q.get(1..).unwrap_or_default());
        } else {
            row.extend_from_slice(q);
        }
        if self.speeds {
            let own = usize::from(self.free);
            row.extend_from_slice(u.get(own..).unwrap_or_default());
        }
        &self.row
    }
}

fn stream(
    model: &dyn Model,
    o: &SimOptions,
    sink: &mut (dyn FnMut(&[f64]) -> Result<(), String> + Send),
    stop: Option<&AtomicBool>,
    threaded: bool,
) -> Result<SimResult, String> {
    // The damping matrix of the model's own equations (a torque law's damping is work).
    let damping = damping_matrix(model);
    // The model file's `[hub.torque]` law acts on the free hub at run time.
    let driven = kanegen_runtime::torque::WithTorque::from_model_file(model);
    let model: &dyn Model = match &driven {
        Some(d) => d,
        None => model,
    };
    let info = model.info();
    let (name, settings, t_end, setting) = resolve(model, o)?;
    let mut integ = integrate::by_name(&name, &settings).map_err(|e| e.to_string())?;
    let output = match o.dt_out {
        Some(dt) if dt.is_finite() && dt > 0.0 => OutputSpec::Interval(dt),
        Some(dt) => {
            return Err(format!(
                "--dt-out {}: must be a finite number > 0 (s)",
                number_text(dt)
            ));
        }
        None => OutputSpec::Steps,
    };
    let run = Run::new(t_end, output);
    let free = matches!(info.motion, Motion::Free);
    let mut balance = Balance::new(model, damping, 0.0, info.initial_q, info.initial_u);
    let table = Table {
        header: header_with(model, o.speeds),
        rows: Vec::new(),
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
    let interrupted_by = |stop: Option<&AtomicBool>| stop.is_some_and(|f| f.load(Ordering::SeqCst));
    let mut interrupted = false;
    // The time of the last row handed out: with --dt-out not dividing t_end the driver's
    // last sample falls short of t_end, and the final state is added as a row of its own.
    let mut last_t = f64::NEG_INFINITY;
    let final_row_missing = |report: &Result<Report, _>, last_t: f64, t: f64| {
        let dt = o.dt_out.unwrap_or(0.0);
        dt > 0.0
            && matches!(
                report,
                Ok(Report {
                    outcome: Outcome::Completed,
                    ..
                })
            )
            && t > last_t + 1e-9 * dt
    };
    // With two threads the balance's evaluations go to the row thread when they can (the
    // integrating thread only reads the dense output at the rule's nodes): the same
    // numbers, off the integration's path.
    let deferred = threaded && Balance::can_defer(model, integ.as_ref());
    let (report, stats, sink_error) = if threaded {
        // The integrating thread fills batches of (t, q…, u…); the row thread turns them
        // into rows and hands the emptied batches back for reuse.
        let n = info.dof();
        let width = 1 + 2 * n;
        let columns = table.header.len();
        let failed = AtomicBool::new(false);
        std::thread::scope(|scope| {
            let (to_rows, batches) = std::sync::mpsc::sync_channel::<Batch>(BATCHES_IN_FLIGHT);
            let (give_back, returned) = std::sync::mpsc::channel::<Vec<f64>>();
            let failed = &failed;
            let mut gatherer = deferred.then(|| balance.gatherer());
            // The balance lives on the thread that evaluates it.
            let (mut here, mut there) = if deferred {
                (None, Some(&mut balance))
            } else {
                (Some(&mut balance), None)
            };
            let rows = scope.spawn(move || {
                let mut maker = RowMaker::new(model, o.speeds);
                let mut stats = RunStats::for_model(model, t_end);
                let mut error = None;
                // Each row of a batch to the statistics and the sink, until the sink fails.
                let mut take = |rows: &[f64], stats: &mut RunStats, error: &mut Option<String>| {
                    for row in rows.chunks_exact(columns) {
                        if error.is_some() {
                            return;
                        }
                        stats.push(row);
                        if let Err(e) = sink(row) {
                            failed.store(true, Ordering::SeqCst);
                            *error = Some(e);
                        }
                    }
                };
                for batch in batches {
                    let mut buffer = match batch {
                        Batch::States(states) => {
                            if error.is_none() {
                                take(&maker.make_all(&states, columns), &mut stats, &mut error);
                            }
                            states
                        }
                        Batch::Rows(rows) => {
                            take(&rows, &mut stats, &mut error);
                            rows
                        }
                        Batch::Steps(steps) => {
                            if let Some(b) = there.as_deref_mut() {
                                for nodes in &steps {
                                    b.consume(model, nodes);
                                }
                            }
                            continue;
                        }
                    };
                    buffer.clear();
                    // The integrating thread may have finished: then the buffer is dropped.
                    let _ = give_back.send(buffer);
                }
                (stats, error)
            });
            let mut batch = Vec::with_capacity(BATCH * width);
            let mut own_rows = RowMaker::new(model, o.speeds);
            let mut hang_up = false;
            let mut observer = |t: f64, q: &[f64], u: &[f64]| {
                last_t = t;
                batch.push(t);
                batch.extend_from_slice(q);
                batch.extend_from_slice(u);
                if batch.len() >= BATCH * width {
                    let fresh = returned
                        .try_recv()
                        .unwrap_or_else(|_| Vec::with_capacity(BATCH * width));
                    let full = std::mem::replace(&mut batch, fresh);
                    // The row thread ends only after this thread hangs up or on a panic.
                    hang_up |= match to_rows.try_send(Batch::States(full)) {
                        Ok(()) => false,
                        Err(TrySendError::Full(Batch::States(states))) => {
                            // The row thread is behind: make this batch's rows here (the
                            // work then splits between the threads as their speeds allow).
                            let made = own_rows.make_all(&states, columns);
                            to_rows.send(Batch::Rows(made)).is_err()
                        }
                        Err(_) => true,
                    };
                }
                if hang_up || failed.load(Ordering::SeqCst) {
                    return ControlFlow::Break(());
                }
                if interrupted_by(stop) {
                    interrupted = true;
                    return ControlFlow::Break(());
                }
                ControlFlow::Continue(())
            };
            let steps = to_rows.clone();
            let mut pending: Vec<StepNodes> = Vec::with_capacity(STEPS_PER_BATCH);
            let mut on_step = |m: &dyn Model, i: &dyn integrate::Integrator| {
                if let Some(g) = gatherer.as_mut() {
                    let mut nodes = StepNodes::default();
                    g.gather(i, &mut nodes);
                    pending.push(nodes);
                    if pending.len() >= STEPS_PER_BATCH {
                        let full =
                            std::mem::replace(&mut pending, Vec::with_capacity(STEPS_PER_BATCH));
                        // A row thread that has ended (its sink failed) stops the run anyway.
                        let _ = steps.send(Batch::Steps(full));
                    }
                } else if let Some(b) = here.as_deref_mut() {
                    b.step(m, i);
                }
            };
            let report = integrate::simulate_observing_steps(
                model,
                integ.as_mut(),
                &run,
                &mut observer,
                &mut on_step,
                Some(&mut progress),
            );
            if !pending.is_empty() {
                let _ = steps.send(Batch::Steps(pending));
            }
            drop(steps);
            if final_row_missing(&report, last_t, integ.t()) {
                batch.push(integ.t());
                batch.extend_from_slice(integ.q());
                batch.extend_from_slice(integ.u());
            }
            if !batch.is_empty() {
                // The last states: their rows made here, while the row thread finishes
                // what it has.
                let _ = to_rows.send(Batch::Rows(own_rows.make_all(&batch, columns)));
            }
            drop(to_rows);
            let (stats, error) = match rows.join() {
                Ok(r) => r,
                Err(panic) => std::panic::resume_unwind(panic),
            };
            (report, stats, error)
        })
    } else {
        let mut on_step = |m: &dyn Model, i: &dyn integrate::Integrator| balance.step(m, i);
        let mut maker = RowMaker::new(model, o.speeds);
        let mut stats = RunStats::for_model(model, t_end);
        let mut sink_error = None;
        let mut observer = |t: f64, q: &[f64], u: &[f64]| {
            last_t = t;
            let row = maker.make(t, q, u);
            stats.push(row);
            if let Err(e) = sink(row) {
                sink_error = Some(e);
                return ControlFlow::Break(());
            }
            if interrupted_by(stop) {
                interrupted = true;
                return ControlFlow::Break(());
            }
            ControlFlow::Continue(())
        };
        let report = integrate::simulate_observing_steps(
            model,
            integ.as_mut(),
            &run,
            &mut observer,
            &mut on_step,
            Some(&mut progress),
        );
        if final_row_missing(&report, last_t, integ.t()) {
            let row = maker.make(integ.t(), integ.q(), integ.u());
            stats.push(row);
            if let Err(e) = sink(row) {
                sink_error = Some(e);
            }
        }
        (report, stats, sink_error)
    };
    let report = report.map_err(|e| format!("{}: integration failed: {e}", info.name))?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    if let Some(e) = sink_error {
        return Err(e);
    }
    Ok(SimResult {
        model: info.name,
        integrator: name,
        setting,
        table,
        stats,
        interrupted,
        report,
        wall: start.elapsed(),
        free_hub: free,
        balance: balance.summary(),
        hub_inertia: info.hub_inertia,
    })
}
