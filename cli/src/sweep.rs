//! `kanegen sweep`: a grid of run-time inputs, simulated in parallel (rayon, a local
//! thread pool), one result row per point. A diverged point is a result, not an error.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use crate::output::{Panel, Series};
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
    #[arg(long, conflicts_with_all = ["rtol", "atol"])]
    pub step: Option<f64>,
    /// Relative tolerance (adaptive methods).
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance (adaptive methods).
    #[arg(long)]
    pub atol: Option<f64>,
    /// End time, s.
    #[arg(long)]
    pub t_end: Option<f64>,
    /// CSV output: the varied keys, then max_tip, residual_tip, diverged, t_diverged,
    /// final_theta, final_omega, steps, wall_s.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// SVG plot of --metric against the first varied key, a curve per value of the second.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// The plotted metric: one of max_tip, residual_tip, t_diverged, final_theta,
    /// final_omega, steps, wall_s.
    #[arg(long, default_value = "residual_tip")]
    pub metric: String,
    /// Logarithmic metric axis in the plot.
    #[arg(long)]
    pub log_y: bool,
}

/// One `--vary KEY=FROM:TO:N`.
#[derive(Clone, Debug, PartialEq)]
pub struct Vary {
    /// The key as spelled.
    pub key: String,
    /// The N values, FROM and TO included.
    pub values: Vec<f64>,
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
        let n: usize = n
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
        let values = (0..n)
            .map(|i| {
                if i + 1 == n {
                    to
                } else {
                    from + (to - from) * i as f64 / (n - 1) as f64
                }
            })
            .collect();
        Ok(Vary {
            key: key.trim().to_owned(),
            values,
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
            _ => None,
        }
    }
}

/// The metrics of one finished run (`t_end`: the run's end time).
pub fn row_of(r: &SimResult, model: &dyn kanegen_runtime::Model, t_end: f64) -> Row {
    let t = r.table.column("t").unwrap_or_default();
    let tip = r.table.column("tip").unwrap_or_default();
    let omega = r.table.column("omega").unwrap_or_default();
    let diverged = r.diverged();
    let t_diverged = match r.report.outcome {
        kanegen_runtime::integrate::Outcome::Diverged { t, .. } => Some(t),
        _ => None,
    };
    let residual_tip = (!diverged).then(|| residual_tip(&t, &tip, t_end));
    let t_last = t.last().copied().unwrap_or(0.0);
    let motion = model.info().motion;
    let final_theta = match motion.is_free() {
        false => motion.hub_state(t_last).theta,
        true => r
            .table
            .column("theta")
            .and_then(|c| c.last().copied())
            .unwrap_or(f64::NAN),
    };
    Row {
        model: 0,
        point: Vec::new(),
        max_tip: r.max_tip(),
        residual_tip,
        diverged,
        t_diverged,
        final_theta,
        final_omega: omega.last().copied().unwrap_or(f64::NAN),
        steps: r.report.stats.steps,
        wall_s: r.wall.as_secs_f64(),
    }
}

/// max |tip| over the rows with t ≥ ¾ t_end (the last quarter of the run).
pub fn residual_tip(t: &[f64], tip: &[f64], t_end: f64) -> f64 {
    t.iter()
        .zip(tip)
        .filter(|(t, _)| **t >= 0.75 * t_end)
        .fold(0.0, |m, (_, v)| m.max(v.abs()))
}

/// Every point of the product grid, first key outermost.
pub fn grid(varies: &[Vary]) -> Vec<Vec<f64>> {
    let mut points = vec![Vec::new()];
    for v in varies {
        points = points
            .into_iter()
            .flat_map(|p| {
                v.values.iter().map(move |x| {
                    let mut q = p.clone();
                    q.push(*x);
                    q
                })
            })
            .collect();
    }
    points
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
    let varies: Vec<Vary> = a.vary.iter().map(|v| v.parse()).collect::<Result<_, _>>()?;
    if let Some(k) = varies.iter().enumerate().find_map(|(i, v)| {
        varies[..i]
            .iter()
            .any(|w| w.key == v.key)
            .then(|| v.key.clone())
    }) {
        return Err(format!("--vary {k} is given twice"));
    }
    let points = grid(&varies);
    let loaded: Vec<Loaded<'_>> = a
        .model
        .iter()
        .map(|m| Loaded::open(models, m))
        .collect::<Result<_, _>>()?;
    // Every scene validated before anything runs.
    let mut scenes = Vec::with_capacity(loaded.len() * points.len());
    for (mi, l) in loaded.iter().enumerate() {
        for p in &points {
            let mut sets = a.set.clone();
            sets.extend(varies.iter().zip(p).map(|(v, x)| Setting {
                key: v.key.clone(),
                value: float_text(*x),
            }));
            let scene = l.with_sets(&sets).map_err(|e| format!("--vary: {e}"))?;
            scenes.push((mi, p.clone(), scene));
        }
    }
    let opts = SimOptions {
        t_end: a.t_end,
        integrator: a.integrator.clone(),
        step: a.step,
        rtol: a.rtol,
        atol: a.atol,
        ..SimOptions::default()
    };
    for l in &loaded {
        crate::simulate::resolve(l.model(), &opts)?;
    }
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
    let bar = progress_bar(progress, scenes.len());
    let start = Instant::now();
    let stopped = || stop.is_some_and(|f| f.load(Ordering::SeqCst));
    let results: Vec<Result<Option<Row>, String>> = pool.install(|| {
        scenes
            .par_iter()
            .map(|(mi, p, scene)| {
                if stopped() {
                    return Ok(None);
                }
                let m = scene.model();
                let (_, _, t_end, _) = crate::simulate::resolve(m, &opts)?;
                let r = crate::simulate::run_scene_until(m, &opts, stop)?;
                if r.interrupted {
                    return Ok(None);
                }
                let mut row = row_of(&r, m, t_end);
                row.model = *mi;
                row.point = p.clone();
                if let Some(b) = &bar {
                    b.inc(1);
                }
                Ok(Some(row))
            })
            .collect()
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let total = results.len();
    let rows: Vec<Row> = results
        .into_iter()
        .collect::<Result<Vec<_>, _>>()?
        .into_iter()
        .flatten()
        .collect();
    let interrupted = stopped();
    if progress {
        let diverged = rows.iter().filter(|r| r.diverged).count();
        eprintln!(
            "sweep: {} point(s) on {} thread(s) in {:.2} s; {diverged} diverged{}",
            rows.len(),
            pool.current_num_threads(),
            start.elapsed().as_secs_f64(),
            if interrupted {
                format!("; interrupted: {} of {total} points complete", rows.len())
            } else {
                String::new()
            }
        );
    }
    Ok((rows, interrupted))
}

fn progress_bar(on: bool, len: usize) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !on || !std::io::stderr().is_terminal() {
        return None;
    }
    let b = indicatif::ProgressBar::new(len as u64);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "sweep [{bar:40}] {pos}/{len} points {elapsed_precise} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    Some(b)
}

/// The CSV of a sweep: `[model,]` the varied keys as spelled, then [`METRICS`]; empty
/// cells where a value does not apply.
///
/// # Errors
/// A CSV writer error.
pub fn csv(a: &SweepArgs, keys: &[String], rows: &[Row]) -> Result<Vec<u8>, String> {
    let several = a.model.len() > 1;
    let mut header: Vec<String> = Vec::new();
    if several {
        header.push("model".into());
    }
    header.extend(keys.iter().cloned());
    header.extend(METRICS.iter().map(|s| s.to_string()));
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let mut c = Vec::new();
            if several {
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
            c
        })
        .collect();
    crate::output::csv_text(&header, &body)
}

/// The plot: `metric` against the first varied key, a curve per model and value of the
/// second key (further keys: a curve per combination).
///
/// # Errors
/// An unknown metric.
pub fn panels(a: &SweepArgs, keys: &[String], rows: &[Row]) -> Result<Vec<Panel>, String> {
    if !METRICS.contains(&a.metric.as_str()) || a.metric == "diverged" {
        return Err(format!(
            "--metric {}: not a plottable metric; use one of {}",
            a.metric,
            METRICS
                .iter()
                .filter(|m| **m != "diverged")
                .copied()
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    let mut curves: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for r in rows {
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
        let idx = match curves.iter().position(|(l, _)| *l == label) {
            Some(i) => i,
            None => {
                curves.push((label, Vec::new()));
                curves.len() - 1
            }
        };
        if let (Some(&x), Some(y)) = (r.point.first(), r.metric(&a.metric)) {
            curves[idx].1.push((x, y));
        }
    }
    for c in &mut curves {
        c.1.sort_by(|p, q| p.0.total_cmp(&q.0));
    }
    let series = curves
        .into_iter()
        .map(|(l, p)| Series::line(&l, p, 10_000))
        .collect();
    Ok(vec![Panel {
        title: format!("sweep: {} against {}", a.metric, keys[0]),
        x_label: keys[0].clone(),
        y_label: a.metric.clone(),
        series,
        log: (false, a.log_y),
    }])
}

/// `kanegen sweep`: run, write the CSV and the plot, summarise on stderr.
///
/// # Errors
/// As [`run`], and unwritable outputs.
/// Returns whether the sweep was interrupted (SIGINT/SIGTERM): the rows of the points
/// completed by then are written all the same.
pub fn command(models: &Registry<'_>, a: &SweepArgs) -> Result<bool, String> {
    let stop = crate::simulate::interrupt_flag()?;
    let (rows, interrupted) = run_until(models, a, true, Some(stop))?;
    let keys: Vec<String> = a
        .vary
        .iter()
        .map(|v| {
            v.split_once('=')
                .map_or(v.clone(), |(k, _)| k.trim().to_owned())
        })
        .collect();
    if let Some(p) = &a.out {
        crate::output::write_atomic(p, &csv(a, &keys, &rows)?)?;
        eprintln!("  CSV: {}", p.display());
    }
    if let Some(p) = &a.plot {
        crate::output::write_svg(p, &panels(a, &keys, &rows)?)?;
        eprintln!("  plot: {}", p.display());
    }
    if a.out.is_none() && a.plot.is_none() {
        let text = csv(a, &keys, &rows)?;
        print!("{}", String::from_utf8_lossy(&text));
    }
    Ok(interrupted)
}
