//! `kanegen sweep`: a grid of run-time inputs, simulated in parallel (rayon, a local
//! thread pool), one result row per point. A diverged point is a result, not an error.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use crate::output::{Decimator, Panel, Series};
use crate::registry::Registry;
use crate::scene::{Loaded, Setting};
use crate::simulate::{SimOptions, SimResult};

/// The result columns after the varied keys.
pub const METRICS: &[&str] = &[
    "max_tip",
    "residual_tip",
    "diverged",
    "t_diverged",
    "final_theta",
    "final_omega",
    "steps",
    "wall_s",
];

/// The command line of `kanegen sweep`.
#[derive(clap::Args, Debug, Clone)]
pub struct SweepArgs {
    /// Model name (see `kanegen list`) or path to a model file; several models run the
    /// same grid (the CSV then starts with a `model` column, the plot has a curve per
    /// model).
    #[arg(required = true)]
    pub model: Vec<String>,
    /// A varied input KEY=FROM:TO:N: N ≥ 2 points from FROM to TO, ends included
    /// (repeatable: the grid is the product).
    #[arg(
        long = "vary",
        required = true,
        value_name = "KEY=FROM:TO:N",
        allow_hyphen_values = true
    )]
    pub vary: Vec<String>,
    /// Set a run-time input for every point (repeatable).
    #[arg(
        long = "set",
        value_name = "KEY=VALUE",
        allow_hyphen_values = true,
        long_help = crate::scene::set_help()
    )]
    pub set: Vec<Setting>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Integrator (default: the model's).
    #[arg(long)]
    pub integrator: Option<String>,
    /// Fixed step, s.
    #[arg(long, conflicts_with_all = ["rtol", "atol"], allow_hyphen_values = true)]
    pub step: Option<f64>,
    /// Relative tolerance (adaptive methods).
    #[arg(long, allow_hyphen_values = true)]
    pub rtol: Option<f64>,
    /// Absolute tolerance (adaptive methods).
    #[arg(long, allow_hyphen_values = true)]
    pub atol: Option<f64>,
    /// End time, s.
    #[arg(long, allow_hyphen_values = true)]
    pub t_end: Option<f64>,
    /// CSV output: the varied keys, then max_tip, residual_tip, diverged, t_diverged,
    /// final_theta, final_omega, steps, wall_s, and for a model of `[[panel]]` tables
    /// max_tip_<name>, residual_tip_<name> per panel.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// SVG plot of --metric against the first varied key, a curve per value of the second.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// The plotted metric: one of max_tip, residual_tip, t_diverged, final_theta,
    /// final_omega, steps, wall_s, or a panel's max_tip_<name>, residual_tip_<name>.
    #[arg(long, default_value = "residual_tip")]
    pub metric: String,
    /// Logarithmic metric axis in the plot.
    #[arg(long)]
    pub log_y: bool,
    /// Run a grid of more than 10 000 runs (models × points; refused without it, with
    /// the estimate).
    #[arg(long)]
    pub force: bool,
}

/// One `--vary KEY=FROM:TO:N`: N values from FROM to TO, ends included, computed when
/// needed ([`Vary::value`]), so a grid of any size takes no memory.
#[derive(Clone, Debug, PartialEq)]
pub struct Vary {
    /// The key as spelled.
    pub key: String,
    /// FROM.
    pub from: f64,
    /// TO.
    pub to: f64,
    /// N ≥ 2.
    pub n: u64,
}

impl Vary {
    /// The `i`-th value (`i < n`): FROM + (TO − FROM) i/(N − 1), TO exactly at the end.
    pub fn value(&self, i: u64) -> f64 {
        if i + 1 >= self.n {
            self.to
        } else {
            self.from + (self.to - self.from) * i as f64 / (self.n - 1) as f64
        }
    }

    /// The N values (for small N).
    pub fn values(&self) -> Vec<f64> {
        (0..self.n).map(|i| self.value(i)).collect()
    }
}

impl std::str::FromStr for Vary {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = |why: &str| {
            format!("--vary {s}: {why}; expected KEY=FROM:TO:N, e.g. hub.steady_rate=5:20:16")
        };
        let (key, range) = s.split_once('=').ok_or_else(|| bad("no `=`"))?;
        let parts: Vec<&str> = range.split(':').collect();
        let [from, to, n] = parts.as_slice() else {
            return Err(bad("the range is not FROM:TO:N"));
        };
        let num = |v: &str, what: &str| -> Result<f64, String> {
            v.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| bad(&format!("{what} `{v}` is not a finite number")))
        };
        let (from, to) = (num(from, "FROM")?, num(to, "TO")?);
        let n: u64 = n
            .trim()
            .parse()
            .map_err(|_| bad(&format!("N `{n}` is not a whole number")))?;
        if n < 2 {
            return Err(bad(&format!("N = {n}: a sweep needs N ≥ 2 points")));
        }
        if from == to {
            return Err(bad(
                "FROM = TO: the range is empty (use --set for a single value)",
            ));
        }
        Ok(Vary {
            key: key.trim().to_owned(),
            from,
            to,
            n,
        })
    }
}

/// One point of the grid and its result.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Index of the model (in the command's order).
    pub model: usize,
    /// The varied values, in --vary order.
    pub point: Vec<f64>,
    /// max |tip| over the run.
    pub max_tip: f64,
    /// max |tip| over the last quarter of the run (None when the run diverged).
    pub residual_tip: Option<f64>,
    /// The run diverged.
    pub diverged: bool,
    /// When it diverged.
    pub t_diverged: Option<f64>,
    /// θ at the last row.
    pub final_theta: f64,
    /// ω at the last row.
    pub final_omega: f64,
    /// Accepted steps.
    pub steps: usize,
    /// Wall time of the run, s.
    pub wall_s: f64,
    /// A `[[panel]]` model's panels: the tip metrics of each (`tip_<name>`; empty for the
    /// `[plate]` form, whose one tip is `max_tip`, `residual_tip`).
    pub panels: Vec<PanelTip>,
}

/// One panel's tip metrics of a sweep point (columns `max_tip_<name>`,
/// `residual_tip_<name>`).
#[derive(Clone, Debug, PartialEq)]
pub struct PanelTip {
    /// The panel's `name`.
    pub name: String,
    /// max |tip_<name>| over the run.
    pub max_tip: f64,
    /// max |tip_<name>| over the last quarter of the run (None when the run diverged).
    pub residual_tip: Option<f64>,
}

/// The per-panel metric names of a panel called `name`, in column order.
fn panel_metrics(name: &str) -> [String; 2] {
    [format!("max_tip_{name}"), format!("residual_tip_{name}")]
}

impl Row {
    /// The metric called `name` (None when it does not apply).
    pub fn metric(&self, name: &str) -> Option<f64> {
        match name {
            "max_tip" => Some(self.max_tip),
            "residual_tip" => self.residual_tip,
            "diverged" => Some(f64::from(u8::from(self.diverged))),
            "t_diverged" => self.t_diverged,
            "final_theta" => Some(self.final_theta),
            "final_omega" => Some(self.final_omega),
            "steps" => Some(self.steps as f64),
            "wall_s" => Some(self.wall_s),
            other => self.panels.iter().find_map(|p| {
                let [max, residual] = panel_metrics(&p.name);
                if other == max {
                    Some(p.max_tip)
                } else if other == residual {
                    p.residual_tip
                } else {
                    None
                }
            }),
        }
    }
}

/// The panel names of `models` in order of first appearance (each panel's columns once,
/// however many models have a panel of that name).
pub fn panel_names<'m>(
    models: impl IntoIterator<Item = &'m dyn kanegen_runtime::Model>,
) -> Vec<String> {
    first_appearance(
        models
            .into_iter()
            .flat_map(|m| m.info().panels.iter().map(|p| p.name)),
    )
}

/// The panel names of the rows, in order of first appearance (as [`panel_names`] gives
/// them for the models that produced the rows).
pub fn row_panel_names(rows: &[Row]) -> Vec<String> {
    first_appearance(
        rows.iter()
            .flat_map(|r| r.panels.iter().map(|p| p.name.as_str())),
    )
}

/// Each name once, in the order it first appears.
fn first_appearance<'a>(names: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for n in names {
        if !out.iter().any(|o| o == n) {
            out.push(n.to_owned());
        }
    }
    out
}

/// What a point's row needs from its run, taken row by row as the run streams (memory
/// independent of the run's length): max |tip| over the last quarter, the last row's t,
/// θ and ω.
struct PointStats {
    from: f64,
    theta: Option<usize>,
    /// Each panel's name, its `tip_<name>` column, max |tip| and max over the last quarter.
    panels: Vec<(String, usize, f64, f64)>,
    residual: f64,
    last_t: f64,
    last_theta: f64,
    last_omega: f64,
}

impl PointStats {
    fn new(model: &dyn kanegen_runtime::Model, t_end: f64) -> Self {
        let header = crate::simulate::header(model);
        let theta = header.iter().position(|h| h == "theta");
        let panels = model
            .info()
            .panels
            .iter()
            .filter_map(|p| {
                let col = format!("tip_{}", p.name);
                let i = header.iter().position(|h| *h == col)?;
                Some((p.name.to_owned(), i, 0.0, 0.0))
            })
            .collect();
        PointStats {
            from: 0.75 * t_end,
            theta,
            panels,
            residual: 0.0,
            last_t: 0.0,
            last_theta: f64::NAN,
            last_omega: f64::NAN,
        }
    }

    /// One row `t, omega, tip, …`.
    fn push(&mut self, row: &[f64]) {
        let [t, omega, tip, ..] = *row else { return };
        let late = t >= self.from;
        if late {
            self.residual = self.residual.max(tip.abs());
        }
        for (_, i, max, residual) in &mut self.panels {
            let v = row.get(*i).copied().unwrap_or(f64::NAN).abs();
            // NaN (a diverged row) propagates as in `max_tip` (f64::max keeps the number).
            *max = max.max(v);
            if late {
                *residual = residual.max(v);
            }
        }
        self.last_t = t;
        self.last_omega = omega;
        if let Some(i) = self.theta {
            self.last_theta = row.get(i).copied().unwrap_or(f64::NAN);
        }
    }
}

/// The metrics of one finished run.
fn row_of(r: &SimResult, p: &PointStats, model: &dyn kanegen_runtime::Model) -> Row {
    let diverged = r.diverged();
    let t_diverged = r.divergence_time();
    let motion = model.info().motion;
    let final_theta = match motion.is_free() {
        false => motion.hub_state(p.last_t).theta,
        true => p.last_theta,
    };
    Row {
        model: 0,
        point: Vec::new(),
        max_tip: r.max_tip(),
        residual_tip: (!diverged).then_some(p.residual),
        diverged,
        t_diverged,
        final_theta,
        final_omega: p.last_omega,
        steps: r.report.stats.steps,
        wall_s: r.wall.as_secs_f64(),
        panels: p
            .panels
            .iter()
            .map(|(name, _, max, residual)| PanelTip {
                name: name.clone(),
                max_tip: *max,
                residual_tip: (!diverged).then_some(*residual),
            })
            .collect(),
    }
}

/// max |tip| over the rows with t ≥ ¾ t_end (the last quarter of the run).
pub fn residual_tip(t: &[f64], tip: &[f64], t_end: f64) -> f64 {
    t.iter()
        .zip(tip)
        .filter(|(t, _)| **t >= 0.75 * t_end)
        .fold(0.0, |m, (_, v)| m.max(v.abs()))
}

/// Largest number of runs (models × grid points) a sweep starts without `--force`.
pub const MAX_RUNS: u64 = 10_000;

/// Largest number of curves of a sweep plot (a curve per model and combination of the
/// varied keys after the first).
pub const MAX_CURVES: u64 = 100;

/// Points computed in parallel at a time: rows are written in grid order after each
/// batch, so memory does not grow with the grid.
fn batch_len(threads: usize) -> u64 {
    (4 * threads).max(8) as u64
}

/// The grid: its keys, and the number of points (None: more than `u64` counts).
pub struct Grid {
    /// The `--vary`s, first key outermost.
    pub varies: Vec<Vary>,
    /// Models × points.
    pub runs: Option<u64>,
    /// Models.
    pub models: u64,
}

impl Grid {
    /// Parse the `--vary`s of `a` (a key varied twice, or also given by `--set`, refused).
    ///
    /// # Errors
    /// A bad `--vary`, a repeated key.
    pub fn of(a: &SweepArgs) -> Result<Grid, String> {
        let varies: Vec<Vary> = a.vary.iter().map(|v| v.parse()).collect::<Result<_, _>>()?;
        for (i, v) in varies.iter().enumerate() {
            if varies[..i].iter().any(|w| w.key == v.key) {
                return Err(format!("--vary {} is given twice", v.key));
            }
            if let Some(s) = a.set.iter().find(|s| s.key == v.key) {
                return Err(format!(
                    "--set {}={} and --vary {} both give `{}`: the --vary would override the \
                     --set; drop one",
                    s.key, s.value, v.key, v.key
                ));
            }
        }
        let models = a.model.len() as u64;
        let runs = varies
            .iter()
            .try_fold(models, |acc, v| acc.checked_mul(v.n));
        Ok(Grid {
            varies,
            runs,
            models,
        })
    }

    /// Points per model.
    fn points(&self) -> u64 {
        self.runs.map_or(u64::MAX, |r| r / self.models.max(1))
    }

    /// Run `k` (model outermost, then the first key): (model index, the point's values).
    pub fn run(&self, k: u64) -> (usize, Vec<f64>) {
        let per_model = self.points();
        let mut rest = k % per_model;
        let mut point = vec![0.0; self.varies.len()];
        for (v, x) in self.varies.iter().zip(&mut point).rev() {
            *x = v.value(rest % v.n);
            rest /= v.n;
        }
        ((k / per_model) as usize, point)
    }

    /// The 2^k corners of the grid (every key at FROM or TO; at most 256, else the two
    /// all-FROM and all-TO corners): validated before the sweep starts, so a value out
    /// of range at an end fails before anything is computed.
    fn corners(&self) -> Vec<Vec<f64>> {
        let k = self.varies.len();
        if k > 8 {
            return vec![
                self.varies.iter().map(|v| v.from).collect(),
                self.varies.iter().map(|v| v.to).collect(),
            ];
        }
        (0..1u32 << k)
            .map(|bits| {
                self.varies
                    .iter()
                    .enumerate()
                    .map(|(i, v)| if bits >> i & 1 == 1 { v.to } else { v.from })
                    .collect()
            })
            .collect()
    }
}

/// A value as `--set` text that reads back as the same float.
pub fn float_text(x: f64) -> String {
    format!("{x:?}")
}

/// Run the sweep: every model × grid point, in parallel on `threads` threads (None: all
/// cores). Rows come back in grid order.
///
/// # Errors
/// A bad --vary, an invalid value at some point (named), options the integrator
/// rejects, or an integration failure that is not divergence.
pub fn run(models: &Registry<'_>, a: &SweepArgs, progress: bool) -> Result<Vec<Row>, String> {
    run_until(models, a, progress, None).map(|(rows, _)| rows)
}

/// [`run`], stopping early once `stop` is set (SIGINT/SIGTERM): points not started are
/// skipped and a point interrupted mid-run is dropped, so every row returned is a
/// complete run. Returns the rows (grid order, complete points only) and whether the
/// sweep was interrupted.
///
/// # Errors
/// As [`run`].
pub fn run_until(
    models: &Registry<'_>,
    a: &SweepArgs,
    progress: bool,
    stop: Option<&AtomicBool>,
) -> Result<(Vec<Row>, bool), String> {
    let mut rows = Vec::new();
    let interrupted = run_each(models, a, progress, stop, &mut |r| {
        rows.push(r);
        Ok(())
    })?;
    Ok((rows, interrupted))
}

/// The sweep's checks before anything runs: the grid's size against [`MAX_RUNS`] (unless
/// `--force`), the models, the options, and the grid's corners.
fn prepare<'a>(
    models: &Registry<'a>,
    a: &SweepArgs,
    opts: &SimOptions,
) -> Result<(Grid, Vec<Loaded<'a>>), String> {
    let grid = Grid::of(a)?;
    match grid.runs {
        None => {
            return Err(format!(
                "the grid of {} is too large to count (more than 1.8e19 runs); vary fewer \
                 points",
                a.vary.join(" × ")
            ));
        }
        Some(runs) if runs > MAX_RUNS && !a.force => {
            let columns = grid.varies.len() + METRICS.len() + usize::from(a.model.len() > 1);
            return Err(format!(
                "the grid has {runs} runs ({} model(s) × {}), more than the {MAX_RUNS} a sweep \
                 starts without --force; its CSV would be about {} ({columns} columns × <= 24 \
                 bytes per run); use fewer points per --vary, or pass --force to run it \
                 (points are generated as they run: memory does not grow with the grid)",
                grid.models,
                grid.varies
                    .iter()
                    .map(|v| format!("{} {}", v.n, v.key))
                    .collect::<Vec<_>>()
                    .join(" × "),
                bytes_text(runs as f64 * columns as f64 * 24.0)
            ));
        }
        Some(_) => {}
    }
    let loaded: Vec<Loaded<'_>> = a
        .model
        .iter()
        .map(|m| Loaded::open(models, m))
        .collect::<Result<_, _>>()?;
    for l in &loaded {
        crate::simulate::resolve(l.model(), opts)?;
        for corner in grid.corners() {
            let scene = l
                .with_sets(&settings(a, &grid, &corner))
                .map_err(|e| format!("--vary: {e}"))?;
            crate::simulate::resolve(scene.model(), opts)?;
        }
    }
    Ok((grid, loaded))
}

fn bytes_text(b: f64) -> String {
    if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.0} kB", (b / 1e3).ceil())
    }
}

/// The `--set`s of one point: the command's, then the varied keys at the point's values.
fn settings(a: &SweepArgs, grid: &Grid, point: &[f64]) -> Vec<Setting> {
    let mut sets = a.set.clone();
    sets.extend(grid.varies.iter().zip(point).map(|(v, x)| Setting {
        key: v.key.clone(),
        value: float_text(*x),
    }));
    sets
}

/// Run the sweep handing each complete row to `each` in grid order (memory independent
/// of the grid's size: the points are generated batch by batch). Returns whether it was
/// interrupted.
fn run_each(
    models: &Registry<'_>,
    a: &SweepArgs,
    progress: bool,
    stop: Option<&AtomicBool>,
    each: &mut dyn FnMut(Row) -> Result<(), String>,
) -> Result<bool, String> {
    let opts = options(a);
    let (grid, loaded) = prepare(models, a, &opts)?;
    run_prepared(a, (&grid, &loaded), &opts, (progress, stop), each)
}

/// The simulate options of every point.
fn options(a: &SweepArgs) -> SimOptions {
    SimOptions {
        t_end: a.t_end,
        integrator: a.integrator.clone(),
        step: a.step,
        rtol: a.rtol,
        atol: a.atol,
        ..SimOptions::default()
    }
}

/// [`run_each`] on a grid and models [`prepare`] checked.
fn run_prepared(
    a: &SweepArgs,
    (grid, loaded): (&Grid, &[Loaded<'_>]),
    opts: &SimOptions,
    (progress, stop): (bool, Option<&AtomicBool>),
    each: &mut dyn FnMut(Row) -> Result<(), String>,
) -> Result<bool, String> {
    let total = grid.runs.unwrap_or(u64::MAX);
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = a.threads {
        if n == 0 {
            return Err("--threads must be at least 1".into());
        }
        builder = builder.num_threads(n);
    }
    let pool = builder
        .build()
        .map_err(|e| format!("cannot start the thread pool: {e}"))?;
    let bar = progress_bar(progress, total);
    let start = Instant::now();
    let stopped = || stop.is_some_and(|f| f.load(Ordering::SeqCst));
    let batch = batch_len(pool.current_num_threads());
    let (mut done, mut diverged) = (0u64, 0u64);
    let mut next = 0u64;
    while next < total && !stopped() {
        let end = next.saturating_add(batch).min(total);
        let results: Vec<Result<Option<Row>, String>> = pool.install(|| {
            (next..end)
                .into_par_iter()
                .map(|k| {
                    if stopped() {
                        return Ok(None);
                    }
                    let (mi, point) = grid.run(k);
                    let scene = loaded[mi]
                        .with_sets(&settings(a, grid, &point))
                        .map_err(|e| format!("--vary: {e}"))?;
                    let m = scene.model();
                    let (_, _, t_end, _) = crate::simulate::resolve(m, opts)?;
                    let mut stats = PointStats::new(m, t_end);
                    let mut sink = |row: &[f64]| {
                        stats.push(row);
                        Ok(())
                    };
                    let r = crate::simulate::run_streaming(m, opts, &mut sink, stop)?;
                    if r.interrupted {
                        return Ok(None);
                    }
                    let mut row = row_of(&r, &stats, m);
                    row.model = mi;
                    row.point = point;
                    if let Some(b) = &bar {
                        b.inc(1);
                    }
                    Ok(Some(row))
                })
                .collect()
        });
        for r in results {
            if let Some(row) = r? {
                done += 1;
                diverged += u64::from(row.diverged);
                each(row)?;
            }
        }
        next = end;
    }
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let interrupted = stopped();
    if progress {
        eprintln!(
            "sweep: {done} point(s) on {} thread(s) in {:.2} s; {diverged} diverged{}",
            pool.current_num_threads(),
            start.elapsed().as_secs_f64(),
            if interrupted {
                format!("; interrupted: {done} of {total} points complete")
            } else {
                String::new()
            }
        );
    }
    Ok(interrupted)
}

fn progress_bar(on: bool, len: u64) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !on || !std::io::stderr().is_terminal() {
        return None;
    }
    let b = indicatif::ProgressBar::new(len);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "sweep [{bar:40}] {pos}/{len} points {elapsed_precise} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    Some(b)
}

/// The CSV header of a sweep: `[model,]` the varied keys as spelled, then [`METRICS`],
/// then `max_tip_<name>`, `residual_tip_<name>` for each of `panels` ([`panel_names`]).
pub fn csv_header(a: &SweepArgs, keys: &[String], panels: &[String]) -> Vec<String> {
    let mut header: Vec<String> = Vec::new();
    if a.model.len() > 1 {
        header.push("model".into());
    }
    header.extend(keys.iter().cloned());
    header.extend(METRICS.iter().map(|s| s.to_string()));
    header.extend(panels.iter().flat_map(|p| panel_metrics(p)));
    header
}

/// One row's CSV fields for the header of `panels`; empty cells where a value does not
/// apply (a panel the row's model does not have included).
pub fn csv_fields(a: &SweepArgs, r: &Row, panels: &[String]) -> Vec<String> {
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
    let mut c = Vec::new();
    if a.model.len() > 1 {
        c.push(a.model[r.model].clone());
    }
    c.extend(r.point.iter().map(|x| x.to_string()));
    c.push(r.max_tip.to_string());
    c.push(opt(r.residual_tip));
    c.push(u8::from(r.diverged).to_string());
    c.push(opt(r.t_diverged));
    c.push(r.final_theta.to_string());
    c.push(r.final_omega.to_string());
    c.push(r.steps.to_string());
    c.push(r.wall_s.to_string());
    for name in panels {
        match r.panels.iter().find(|p| p.name == *name) {
            Some(p) => {
                c.push(p.max_tip.to_string());
                c.push(opt(p.residual_tip));
            }
            None => c.extend([String::new(), String::new()]),
        }
    }
    c
}

/// The CSV of a sweep: `[model,]` the varied keys as spelled, then [`METRICS`]; empty
/// cells where a value does not apply.
///
/// # Errors
/// A CSV writer error.
pub fn csv(a: &SweepArgs, keys: &[String], rows: &[Row]) -> Result<Vec<u8>, String> {
    let panels = row_panel_names(rows);
    let body: Vec<Vec<String>> = rows.iter().map(|r| csv_fields(a, r, &panels)).collect();
    crate::output::csv_text(&csv_header(a, keys, &panels), &body)
}

/// Check `--metric` (before anything runs) against the metrics of models whose panels
/// are `panels` ([`panel_names`]).
///
/// # Errors
/// Not a plottable metric, with the list.
pub fn check_metric(metric: &str, panels: &[String]) -> Result<(), String> {
    let mut allowed: Vec<String> = METRICS
        .iter()
        .filter(|m| **m != "diverged")
        .map(|m| m.to_string())
        .collect();
    allowed.extend(panels.iter().flat_map(|p| panel_metrics(p)));
    if allowed.iter().any(|m| m == metric) {
        return Ok(());
    }
    Err(format!(
        "--metric {metric}: not a plottable metric{}; use one of {}",
        if panels.is_empty()
            && (metric.starts_with("max_tip_") || metric.starts_with("residual_tip_"))
        {
            " (the per-panel metrics are those of a model with [[panel]] tables)"
        } else {
            ""
        },
        allowed.join(", ")
    ))
}

/// Points kept per curve of a sweep plot (a shape-keeping [`Decimator`] beyond that).
const PLOT_POINTS_PER_CURVE: usize = 4000;

/// The plot of a sweep, fed row by row: per curve a bounded, shape-keeping series of the
/// metric and the diverged points.
struct PlotData {
    metric: String,
    curves: Vec<(String, Decimator, Vec<f64>)>,
    /// Range of the first key.
    x: (f64, f64),
    points: u64,
}

impl PlotData {
    fn new(a: &SweepArgs, grid: &Grid) -> PlotData {
        let first = &grid.varies[0];
        PlotData {
            metric: a.metric.clone(),
            curves: Vec::new(),
            x: (first.from.min(first.to), first.from.max(first.to)),
            points: 0,
        }
    }

    fn push(&mut self, a: &SweepArgs, keys: &[String], r: &Row) {
        let mut label: Vec<String> = Vec::new();
        if a.model.len() > 1 {
            label.push(a.model[r.model].clone());
        }
        for (k, x) in keys.iter().zip(&r.point).skip(1) {
            label.push(format!("{k} = {x}"));
        }
        let label = if label.is_empty() {
            a.model[0].clone()
        } else {
            label.join(", ")
        };
        let idx = match self.curves.iter().rposition(|(l, _, _)| *l == label) {
            Some(i) => i,
            None => {
                let d = Decimator::over(PLOT_POINTS_PER_CURVE, self.x.0, self.x.1);
                self.curves.push((label, d, Vec::new()));
                self.curves.len() - 1
            }
        };
        let Some(&x) = r.point.first() else { return };
        match r.metric(&self.metric) {
            Some(y) => {
                self.curves[idx].1.push((x, y));
                self.points += 1;
            }
            None if r.diverged => {
                let c = &mut self.curves[idx].2;
                if c.len() < PLOT_POINTS_PER_CURVE {
                    c.push(x);
                }
            }
            None => {}
        }
    }

    fn panels(&self, a: &SweepArgs, keys: &[String]) -> Result<Vec<Panel>, String> {
        if self.points == 0 && !self.curves.is_empty() {
            return Err(format!(
                "--metric {}: no point has a value to plot{} (the CSV has its cells empty); \
                 choose another --metric",
                self.metric,
                match self.metric.as_str() {
                    "t_diverged" => ": no run diverged",
                    m if m == "residual_tip" || m.starts_with("residual_tip_") => {
                        ": every run diverged"
                    }
                    _ => "",
                }
            ));
        }
        let mut series = Vec::new();
        for (label, d, _) in &self.curves {
            series.push(Series::line(label, d.points(), PLOT_POINTS_PER_CURVE));
            series.push(Series::markers(label, d.points()));
        }
        // Diverged points have no value of most metrics: marked on the lowest value
        // plotted, so that they do not vanish.
        let floor = self
            .curves
            .iter()
            .flat_map(|(_, d, _)| d.points())
            .map(|p| p.1)
            .filter(|y| y.is_finite() && (!a.log_y || *y > 0.0))
            .fold(f64::INFINITY, f64::min);
        let diverged: Vec<(f64, f64)> = self
            .curves
            .iter()
            .flat_map(|(_, _, xs)| xs.iter().map(|&x| (x, floor)))
            .collect();
        if !diverged.is_empty() && floor.is_finite() {
            series.push(Series::highlight(
                "diverged (no value; marked at the lowest)",
                diverged,
            ));
        }
        Ok(vec![Panel {
            title: format!("sweep: {} against {}", a.metric, keys[0]),
            x_label: with_unit(&keys[0], key_unit(&keys[0])),
            y_label: with_unit(&a.metric, metric_unit(&a.metric)),
            series,
            log: (false, a.log_y),
        }])
    }
}

/// The unit of a varied key (the key schema's; empty when it has none or is unknown). A
/// panel's key `panel.<name>.<key>` has the unit of the key it names: a run-time
/// parameter's, or its `initial.*` key's.
fn key_unit(key: &str) -> &'static str {
    use kanegen_core::schema::find;
    if let Some((_, p)) = kanegen_core::Parameter::parse_runtime_key(key) {
        return p.unit();
    }
    let panel_key = key
        .strip_prefix("panel.")
        .and_then(|r| r.split_once('.'))
        .map(|(_, k)| k);
    match panel_key {
        Some(k) => find(k).or_else(|| find(&format!("panel.{k}"))),
        None => find(key),
    }
    .map_or("", |k| k.unit)
}

/// The unit of a result column.
fn metric_unit(metric: &str) -> &'static str {
    match metric {
        "max_tip" | "residual_tip" => "m",
        m if m.starts_with("max_tip_") || m.starts_with("residual_tip_") => "m",
        "t_diverged" | "wall_s" => "s",
        "final_theta" => "rad",
        "final_omega" => "rad/s",
        _ => "",
    }
}

/// An axis label: the name, then the unit in brackets as every figure writes it.
fn with_unit(name: &str, unit: &str) -> String {
    if unit.is_empty() {
        name.to_owned()
    } else {
        format!("{name} [{unit}]")
    }
}

/// The plot: `metric` against the first varied key, a curve per model and value of the
/// second key (further keys: a curve per combination).
///
/// # Errors
/// An unknown metric, or no point with a value of the metric.
pub fn panels(a: &SweepArgs, keys: &[String], rows: &[Row]) -> Result<Vec<Panel>, String> {
    check_metric(&a.metric, &row_panel_names(rows))?;
    let grid = Grid::of(a)?;
    let mut plot = PlotData::new(a, &grid);
    for r in rows {
        plot.push(a, keys, r);
    }
    plot.panels(a, keys)
}

/// Where the sweep's CSV goes: a file (streamed, renamed into place at the end) or stdout.
enum CsvSink {
    File(Box<crate::output::CsvStream>),
    Stdout(std::io::Stdout),
}

impl CsvSink {
    fn rows(&mut self, rows: &[Vec<String>]) -> Result<(), String> {
        match self {
            CsvSink::File(f) => f.write_text_rows(rows),
            CsvSink::Stdout(out) => {
                let mut w = csv::WriterBuilder::new()
                    .has_headers(false)
                    .from_writer(Vec::new());
                for r in rows {
                    w.write_record(r).map_err(|e| e.to_string())?;
                }
                let text = w.into_inner().map_err(|e| e.to_string())?;
                std::io::Write::write_all(&mut out.lock(), &text)
                    .map_err(|e| format!("cannot write to stdout: {e}"))
            }
        }
    }
}

/// `kanegen sweep`: run, write the CSV and the plot, summarise on stderr.
///
/// # Errors
/// As [`run`], and unwritable outputs (checked before anything runs).
/// Returns whether the sweep was interrupted (SIGINT/SIGTERM): the rows of the points
/// completed by then are written all the same.
pub fn command(models: &Registry<'_>, a: &SweepArgs) -> Result<bool, String> {
    // Everything that can be checked is checked before the first point runs.
    let _reserved =
        crate::output::reserve(&[("--out", a.out.as_deref()), ("--plot", a.plot.as_deref())])?;
    let opts = options(a);
    let (grid, loaded) = prepare(models, a, &opts)?;
    let panel_columns = panel_names(loaded.iter().map(|l| l.model()));
    if a.plot.is_some() {
        check_metric(&a.metric, &panel_columns)?;
    }
    let keys: Vec<String> = grid.varies.iter().map(|v| v.key.clone()).collect();
    if a.plot.is_some() {
        let curves = grid
            .varies
            .iter()
            .skip(1)
            .try_fold(grid.models, |acc, v| acc.checked_mul(v.n));
        if curves.is_none_or(|c| c > MAX_CURVES) {
            return Err(format!(
                "--plot: the grid gives {} curves (one per model and value of the keys after \
                 the first), more than the {MAX_CURVES} a plot can show; plot fewer, or write \
                 the CSV with --out alone",
                curves.map_or("too many".to_owned(), |c| c.to_string())
            ));
        }
    }
    let stop = crate::simulate::interrupt_flag()?;
    let header = csv_header(a, &keys, &panel_columns);
    let mut sink = match (&a.out, &a.plot) {
        (Some(p), _) => Some(CsvSink::File(Box::new(crate::output::CsvStream::create(
            p, &header,
        )?))),
        (None, Some(_)) => None,
        (None, None) => {
            let mut s = CsvSink::Stdout(std::io::stdout());
            if let CsvSink::Stdout(out) = &mut s {
                let text = crate::output::csv_text(&header, &[])?;
                std::io::Write::write_all(&mut out.lock(), &text)
                    .map_err(|e| format!("cannot write to stdout: {e}"))?;
            }
            Some(s)
        }
    };
    let mut plot = a.plot.as_ref().map(|_| PlotData::new(a, &grid));
    let interrupted = run_prepared(a, (&grid, &loaded), &opts, (true, Some(stop)), &mut |row| {
        if let Some(p) = plot.as_mut() {
            p.push(a, &keys, &row);
        }
        match sink.as_mut() {
            Some(s) => s.rows(&[csv_fields(a, &row, &panel_columns)]),
            None => Ok(()),
        }
    })?;
    if let Some(CsvSink::File(f)) = sink {
        f.finish()?;
    }
    if let Some(p) = &a.out {
        eprintln!("  CSV: {}", p.display());
    }
    if let (Some(p), Some(data)) = (&a.plot, &plot) {
        crate::output::write_svg(p, &data.panels(a, &keys)?)?;
        eprintln!("  plot: {}", p.display());
    }
    Ok(interrupted)
}

#[cfg(test)]
mod unit_tests {
    #[test]
    fn a_panels_key_has_the_unit_of_the_key_it_names() {
        use super::key_unit;
        assert_eq!(key_unit("plate.length"), "m");
        assert_eq!(key_unit("panel.right.length"), "m");
        assert_eq!(key_unit("panel.boom.radius"), "m");
        assert_eq!(key_unit("panel.boom.damping.stiffness_proportional"), "s");
        assert_eq!(key_unit("panel.left.areal_density"), "kg/m^2");
        assert_eq!(key_unit("panel.left.mount_angle"), "rad");
        assert_eq!(key_unit("panel.left.bogus"), "");
    }
}
