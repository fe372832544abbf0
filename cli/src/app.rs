//! The `kanegen` command line. The binary in the root package passes in the compiled
//! models; model files are validated with the generator's own code path.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::registry::Registry;

use kanegen_runtime::model::Model;

/// Exit code of a run whose input was rejected (unknown model, bad values, invalid files)
/// or that failed (an integration error that is not divergence, an unwritable file).
pub const EXIT_USAGE: u8 = 1;

/// Exit code of `simulate` (and `demo`) when a simulation diverged: the result was written
/// and reported; divergence is a finding, not a crash. Completed runs exit 0; command-line
/// syntax errors exit 2.
pub const EXIT_DIVERGED: u8 = 3;

/// Exit code of `simulate` stopped by SIGINT (Ctrl-C) or SIGTERM: the rows computed so
/// far were written as a complete CSV and the summary says "interrupted at t = …"
/// (128 + SIGINT, the shell convention).
pub const EXIT_INTERRUPTED: u8 = 130;

/// Largest CSV `simulate` writes without `--force`, bytes (estimated before the run).
pub const MAX_OUTPUT_BYTES: f64 = 1e9;

/// Set by `simulate` when SIGINT or SIGTERM stopped the run (read once by [`run`]).
static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Set by commands whose result is a divergence (read once by [`run`]).
static DIVERGED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// kanegen: Kane's equations of a spinning hub with a flexible plate, generated at build
/// time from `models/*.toml`.
#[derive(Parser, Debug)]
#[command(name = "kanegen", version, about, long_about = None)]
pub struct Cli {
    /// The command.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// List the compiled models: name, order, motion, degrees of freedom.
    List,
    /// Solve M u̇ = f at one state and print {"udot": [...]} as JSON.
    Rhs {
        /// Model name (see `kanegen list`) or path to a model file.
        model: String,
        /// Set a run-time input, e.g. `hub.steady_rate=12` or `initial.transverse=[0.01]`
        /// (repeatable; validated like the model file).
        #[arg(
            long = "set",
            value_name = "KEY=VALUE",
            allow_hyphen_values = true,
            long_help = crate::scene::set_help()
        )]
        set: Vec<crate::scene::Setting>,
        /// Time, s.
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        t: f64,
        /// Generalized coordinates, comma-separated (free hub: θ first).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        q: Vec<f64>,
        /// Generalized speeds, comma-separated (free hub: ω first).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        u: Vec<f64>,
    },
    /// Integrate a model; write its trajectory (CSV) and a plot (SVG). Defaults come
    /// from the model's `[simulation]` table. Exit code 3 when the run diverged, 130 when
    /// interrupted by SIGINT or SIGTERM (the rows computed so far are written).
    Simulate {
        /// Model name (see `kanegen list`) or path to a model file.
        model: String,
        /// Set a run-time input, e.g. `hub.steady_rate=12` or `initial.transverse=[0.01]`
        /// (repeatable; validated like the model file).
        #[arg(
            long = "set",
            value_name = "KEY=VALUE",
            allow_hyphen_values = true,
            long_help = crate::scene::set_help()
        )]
        set: Vec<crate::scene::Setting>,
        /// End time, s.
        #[arg(long, allow_hyphen_values = true)]
        t_end: Option<f64>,
        /// Integrator: wilson-theta, newmark, hht, generalized-alpha, rk4, dopri5, dop853,
        /// radau5, radau9, exact-linear.
        #[arg(long)]
        integrator: Option<String>,
        /// Fixed step, s (wilson-theta, newmark, hht, generalized-alpha, rk4).
        #[arg(long, conflicts_with_all = ["rtol", "atol"], allow_hyphen_values = true)]
        step: Option<f64>,
        /// Relative tolerance (adaptive methods).
        #[arg(long, allow_hyphen_values = true)]
        rtol: Option<f64>,
        /// Absolute tolerance (adaptive methods).
        #[arg(long, allow_hyphen_values = true)]
        atol: Option<f64>,
        /// Wilson's θ (default 1.4).
        #[arg(long, allow_hyphen_values = true)]
        theta: Option<f64>,
        /// Generalized-α's ρ∞ in [0, 1] (default 0.9).
        #[arg(long, allow_hyphen_values = true)]
        rho_inf: Option<f64>,
        /// HHT's α in [0, 1/3] (default 0.05).
        #[arg(long, allow_hyphen_values = true)]
        hht_alpha: Option<f64>,
        /// Write rows at exactly t = 0, S, 2S, …; without it every step is written.
        #[arg(long, allow_hyphen_values = true)]
        dt_out: Option<f64>,
        /// CSV output file (columns: see the help text).
        #[arg(
            long,
            help = "CSV output: t, omega, tip, energy, momentum, torque, [theta], q_<family>_<m>_<n>… (torque: the applied hub torque of a free hub, or the torque that holds a prescribed motion)"
        )]
        out: Option<PathBuf>,
        /// SVG plot of the tip deflection (and ω for a free hub) against time.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Write the CSV even when it is estimated above 1 GB.
        #[arg(long)]
        force: bool,
    },
    /// Run the paper's scenes and write their plots, CSVs and a report into a folder.
    Demo {
        /// Output folder.
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
    },
    /// What the generator emits for a model: degrees of freedom, nonzero and constant
    /// entries, operation counts with and without specialisation.
    Inspect {
        /// Model name (see `kanegen list`) or path to a model file.
        model: String,
        /// Print one JSON object instead of tables.
        #[arg(long)]
        json: bool,
    },
    /// Natural frequencies (Hz, ascending) of the deformation equations at constant spin:
    /// the quadratic (gyroscopic) eigenproblem of the generated Jacobians. Divergent modes
    /// are reported as −σ/2π and flagged.
    Frequencies {
        /// Model name (see `kanegen list`) or path to a model file.
        model: String,
        /// Set a run-time input, e.g. `hub.steady_rate=12` or `initial.transverse=[0.01]`
        /// (repeatable; validated like the model file).
        #[arg(
            long = "set",
            value_name = "KEY=VALUE",
            allow_hyphen_values = true,
            long_help = crate::scene::set_help()
        )]
        set: Vec<crate::scene::Setting>,
        /// Spin rate Ω, rad/s (default: the model's steady rate, or ω(0) of a free hub).
        #[arg(long, allow_hyphen_values = true)]
        omega: Option<f64>,
        /// Print {"model", "omega", "frequencies_hz", …} as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Campbell diagram: frequencies against spin, zero and first order side by side
    /// (and full order for full-order models), with f = Ω/2π and the zero-order loss of
    /// stability. Without --plot/--out the CSV goes to stdout.
    Campbell {
        /// Model name (see `kanegen list`) or path to a model file.
        model: String,
        /// Set a run-time input, e.g. `hub.steady_rate=12` or `initial.transverse=[0.01]`
        /// (repeatable; validated like the model file).
        #[arg(
            long = "set",
            value_name = "KEY=VALUE",
            allow_hyphen_values = true,
            long_help = crate::scene::set_help()
        )]
        set: Vec<crate::scene::Setting>,
        /// Spin range FROM:TO:STEP, rad/s.
        #[arg(long, allow_hyphen_values = true)]
        omega: String,
        /// SVG plot.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// CSV output.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Number of transverse-dominated modes per order.
        #[arg(long, default_value_t = 5)]
        modes: usize,
    },
    /// The README's frequency validation tables (paper's Table 2, rotating beam, Leissa),
    /// computed now with the generator; Markdown to stdout or --out.
    ValidateFrequencies {
        /// Small mode counts (a quick look; the README uses the default).
        #[arg(long)]
        quick: bool,
        /// Markdown output file.
        #[arg(long)]
        out: Option<PathBuf>,
        /// SVG of the convergence of both transverse families (error against degrees of
        /// freedom).
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// Error against run time for every integrator on one model: a reference from two
    /// methods at very tight tolerance, a ladder of steps or tolerances per method, median
    /// wall times; text table to stdout, CSV and a log-log SVG on request.
    WorkPrecision {
        /// Model name (see `kanegen list`) or path to a model file.
        model: String,
        /// Set a run-time input, e.g. `hub.steady_rate=12` or `initial.transverse=[0.01]`
        /// (repeatable; validated like the model file).
        #[arg(
            long = "set",
            value_name = "KEY=VALUE",
            allow_hyphen_values = true,
            long_help = crate::scene::set_help()
        )]
        set: Vec<crate::scene::Setting>,
        /// Comma-separated integrators (default: all).
        #[arg(long, value_delimiter = ',')]
        methods: Vec<String>,
        /// End time, s (default: the model's).
        #[arg(long, allow_hyphen_values = true)]
        t_end: Option<f64>,
        /// Comma-separated rtols of the adaptive methods (default: half-decade steps
        /// 1e-3, 3e-4, …, 1e-11), e.g. `--rtols 7e-7,5e-7,3e-7`.
        #[arg(long, value_delimiter = ',')]
        rtols: Vec<f64>,
        /// CSV output: method, setting, error, time_s, steps, rhs_evals.
        #[arg(long)]
        out: Option<PathBuf>,
        /// SVG work-precision diagram.
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// The numerical-stability campaign: every integrator on the stiff and extreme scenes
    /// of models/stab_*.toml; bounded or not, balance residuals, steps, time, verdict.
    Stability {
        /// Print a JSON array of {scene, method, bounded, energy_balance, steps, rejected,
        /// time_s, verdict, …} instead of tables.
        #[arg(long)]
        json: bool,
        /// CI-sized: 1 s end times and a smaller step budget.
        #[arg(long)]
        quick: bool,
        /// Print one Markdown table (scenes × methods: verdicts, steps, drifts, limits; no
        /// wall times), a legend and the summary: the block of the documentation.
        #[arg(long, conflicts_with = "json")]
        markdown: bool,
    },
    /// The Rust the build would generate for a model file (byte-identical to the build's
    /// output for the same file); errors as `check`.
    Generate {
        /// Model file.
        file: PathBuf,
        /// Output file (default: stdout).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Simulate a grid of run-time inputs in parallel: the product of every --vary, N
    /// points each, ends included; one CSV row per point, a plot of a metric.
    Sweep(crate::sweep::SweepArgs),
    /// The linear plant at a steady spin: ẋ = A x + B v, y = C x + D v from the generated
    /// Jacobians at the relative equilibrium, with poles and zeros; --out writes it as
    /// FILE.json, FILE.mat (MATLAB level 5) or FILE.npz (NumPy).
    Linearize(crate::linearize::LinearizeArgs),
    /// Frequency response of one input → output of the linear plant on log-spaced
    /// frequencies: CSV frequency_hz,magnitude,magnitude_db,phase_deg and a plot with the
    /// poles and zeros marked.
    Bode(crate::bode::BodeArgs),
    /// Validate model files with the build's own code path; exit 1 on any error.
    Check {
        /// Model files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
}

/// Run the command line on `args` (including the program name).
pub fn run<I, T>(models: &[&dyn Model], args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    match execute(&Registry::new(models), cli.command) {
        Ok(()) if INTERRUPTED.load(std::sync::atomic::Ordering::Relaxed) => {
            ExitCode::from(EXIT_INTERRUPTED)
        }
        Ok(()) if DIVERGED.load(std::sync::atomic::Ordering::Relaxed) => {
            ExitCode::from(EXIT_DIVERGED)
        }
        Ok(()) => ExitCode::SUCCESS,
        Err(msg) => {
            eprintln!("error: {msg}");
            ExitCode::from(EXIT_USAGE)
        }
    }
}

/// Dispatch a parsed command to its handler; every handler writes to the locked stdout.
fn execute(models: &Registry<'_>, cmd: Command) -> Result<(), String> {
    let mut out = std::io::stdout().lock();
    match cmd {
        Command::List => cmd_list(models, &mut out),
        Command::Rhs {
            model,
            set,
            t,
            q,
            u,
        } => cmd_rhs(models, &mut out, (&model, &set), t, &q, &u),
        Command::Simulate {
            model,
            set,
            t_end,
            integrator,
            step,
            rtol,
            atol,
            theta,
            rho_inf,
            hht_alpha,
            dt_out,
            out: csv_path,
            plot,
            force,
        } => {
            let opts = crate::simulate::SimOptions {
                t_end,
                integrator,
                step,
                rtol,
                atol,
                dt_out,
                theta,
                rho_inf,
                hht_alpha,
                progress: true,
                speeds: false,
            };
            cmd_simulate(
                models,
                (&model, &set),
                &opts,
                csv_path.as_ref(),
                plot.as_ref(),
                force,
            )
        }
        Command::Demo { out: dir } => cmd_demo(models, &mut out, &dir),
        Command::Inspect { model, json } => cmd_inspect(models, &mut out, &model, json),
        Command::Frequencies {
            model,
            set,
            omega,
            json,
        } => cmd_frequencies(models, &mut out, (&model, &set), omega, json),
        Command::Campbell {
            model,
            set,
            omega,
            plot,
            out: csv,
            modes,
        } => cmd_campbell(
            models,
            &mut out,
            (&model, &set),
            &omega,
            (plot.as_deref(), csv.as_deref()),
            modes,
        ),
        Command::ValidateFrequencies {
            quick,
            out: md,
            plot,
        } => cmd_validate_frequencies(&mut out, quick, md.as_deref(), plot.as_deref()),
        Command::WorkPrecision {
            model,
            set,
            methods,
            t_end,
            rtols,
            out: csv_path,
            plot,
        } => cmd_work_precision(
            models,
            &mut out,
            (&model, &set),
            &methods,
            (t_end, &rtols),
            (csv_path.as_ref(), plot.as_ref()),
        ),
        Command::Stability {
            json,
            quick,
            markdown,
        } => cmd_stability(models, &mut out, (json, markdown), quick),
        Command::Check { files } => cmd_check(&mut out, &files),
        Command::Generate { file, out: rs } => cmd_generate(&mut out, &file, rs.as_deref()),
        Command::Linearize(args) => w(write!(out, "{}", crate::linearize::command(models, &args)?)),
        Command::Bode(args) => w(write!(out, "{}", crate::bode::command(models, &args)?)),
        Command::Sweep(args) => {
            if crate::sweep::command(models, &args)? {
                INTERRUPTED.store(true, std::sync::atomic::Ordering::Relaxed);
            }
            Ok(())
        }
    }
}

/// A failed write to stdout as the command's error message.
fn w(r: std::io::Result<()>) -> Result<(), String> {
    r.map_err(|e| format!("cannot write to stdout: {e}"))
}

/// Tell the user on stderr where the requested output files went.
fn report_paths(paths: [(&str, Option<&PathBuf>); 2]) {
    for (what, p) in paths {
        if let Some(p) = p {
            eprintln!("  {what}: {}", p.display());
        }
    }
}

/// `kanegen list`: one aligned line per compiled model (models with run-time parameters
/// end with `parameters=KEY,…`).
fn cmd_list(models: &Registry<'_>, out: &mut impl Write) -> Result<(), String> {
    for m in models.all() {
        let i = m.info();
        let params = kanegen_runtime::runtime_parameters(*m);
        let params = if params.is_empty() {
            String::new()
        } else {
            format!(" parameters={}", params.join(","))
        };
        w(writeln!(
            out,
            "{:<32} order={:<5} motion={:<7} dof={}{params}",
            i.name,
            i.order.as_str(),
            i.motion.as_str(),
            i.dof()
        ))?;
    }
    Ok(())
}

/// `kanegen rhs`: u̇ at one state as JSON.
fn cmd_rhs(
    models: &Registry<'_>,
    out: &mut impl Write,
    model: (&str, &[crate::scene::Setting]),
    t: f64,
    q: &[f64],
    u: &[f64],
) -> Result<(), String> {
    let loaded = crate::scene::Loaded::open(models, model.0)?;
    let scene = loaded.with_sets(model.1)?;
    let m = scene.model();
    let udot = rhs(m, t, q, u)?;
    let json = serde_json::json!({
        "model": m.info().name,
        "t": t,
        "udot": udot,
    });
    w(writeln!(out, "{json}"))
}

/// `kanegen simulate`: integrate, streaming the CSV rows as they are computed (renamed
/// into place at the end), write the plot, summarise on stderr, and flag a divergence or
/// an interruption (SIGINT/SIGTERM) for the exit code (the result is still written).
fn cmd_simulate(
    models: &Registry<'_>,
    model: (&str, &[crate::scene::Setting]),
    opts: &crate::simulate::SimOptions,
    csv_path: Option<&PathBuf>,
    plot: Option<&PathBuf>,
    force: bool,
) -> Result<(), String> {
    // Every output checked and locked before anything is computed.
    let _reserved = crate::output::reserve(&[
        ("--out", csv_path.map(PathBuf::as_path)),
        ("--plot", plot.map(PathBuf::as_path)),
    ])?;
    let loaded = crate::scene::Loaded::open(models, model.0)?;
    let scene = loaded.with_sets(model.1)?;
    let m = scene.model();
    crate::simulate::resolve(m, opts)?;
    if let Some(p) = csv_path
        && !force
    {
        output_size_guard(m, opts, p)?;
    }
    let stop = crate::simulate::interrupt_flag()?;
    let mut csv = match csv_path {
        Some(p) => Some(crate::output::CsvStream::create(
            p,
            &crate::simulate::header(m),
        )?),
        None => None,
    };
    let mut sink = |row: &[f64]| match csv.as_mut() {
        Some(c) => c.write_row(row),
        None => Ok(()),
    };
    // On an error `csv` is dropped unfinished, which removes its temporary file.
    let r = crate::simulate::run_streaming_threaded(m, opts, &mut sink, Some(stop))?;
    if let Some(c) = csv {
        c.finish()?;
    }
    if r.interrupted {
        INTERRUPTED.store(true, std::sync::atomic::Ordering::Relaxed);
    }
    if let Some(p) = plot {
        let free = matches!(m.info().motion, kanegen_runtime::model::Motion::Free);
        crate::output::write_svg(p, &r.panels(free))?;
    }
    eprintln!("{}", r.summary());
    report_paths([("CSV", csv_path), ("plot", plot)]);
    if r.diverged() {
        DIVERGED.store(true, std::sync::atomic::Ordering::Relaxed);
    }
    Ok(())
}

/// Refuse a CSV estimated above [`MAX_OUTPUT_BYTES`], with the estimate and the fix.
fn output_size_guard(
    m: &dyn Model,
    opts: &crate::simulate::SimOptions,
    path: &Path,
) -> Result<(), String> {
    let Some((rows, cols, bytes)) = crate::simulate::estimate_output(m, opts)? else {
        return Ok(());
    };
    if bytes <= MAX_OUTPUT_BYTES {
        return Ok(());
    }
    let (t_end, dt) = match crate::simulate::resolve(m, opts) {
        Ok((_, _, t_end, _)) => (t_end, t_end / 1e5),
        Err(e) => return Err(e),
    };
    Err(format!(
        "{}: the CSV would be about {:.1} GB ({rows:.0} rows x {cols} columns x <= 24 bytes), \
         more than the 1 GB limit; write fewer rows with --dt-out (e.g. --dt-out {dt:e} gives \
         {} rows up to t = {t_end} s), or pass --force to write it anyway",
        path.display(),
        bytes / 1e9,
        (t_end / dt).floor() + 1.0
    ))
}

/// `kanegen demo`: the paper's scenes into a folder; the report also goes to stdout.
fn cmd_demo(models: &Registry<'_>, out: &mut impl Write, dir: &Path) -> Result<(), String> {
    crate::output::prepare_folder("--out", dir)?;
    let _reserved = crate::output::reserve(&[("--out", Some(&dir.join("report.md")))])?;
    let report = crate::demo::run_demo(models, dir)?;
    w(writeln!(out, "{report}\ndemo written to {}", dir.display()))
}

/// `kanegen inspect`: what the generator emits for a model, as tables or JSON.
fn cmd_inspect(
    models: &Registry<'_>,
    out: &mut impl Write,
    model: &str,
    json: bool,
) -> Result<(), String> {
    let loaded = crate::scene::Loaded::open(models, model)?;
    let report = inspect(loaded.model())?;
    if json {
        w(writeln!(out, "{}", inspect_json(&report)))
    } else {
        w(write!(out, "{}", inspect_text(&report)))
    }
}

/// `kanegen frequencies`: natural frequencies at constant spin.
fn cmd_frequencies(
    models: &Registry<'_>,
    out: &mut impl Write,
    model: (&str, &[crate::scene::Setting]),
    omega: Option<f64>,
    json: bool,
) -> Result<(), String> {
    let loaded = crate::scene::Loaded::open(models, model.0)?;
    let scene = loaded.with_sets(model.1)?;
    let m = scene.model();
    let text = crate::analysis::frequencies_command(m, omega, json).map_err(|e| e.to_string())?;
    w(write!(out, "{text}"))
}

/// `kanegen campbell`: frequencies against spin; `(plot, csv)` are the optional files.
fn cmd_campbell(
    models: &Registry<'_>,
    out: &mut impl Write,
    model: (&str, &[crate::scene::Setting]),
    omega: &str,
    (plot, csv): (Option<&Path>, Option<&Path>),
    modes: usize,
) -> Result<(), String> {
    let _reserved = crate::output::reserve(&[("--plot", plot), ("--out", csv)])?;
    let loaded = crate::scene::Loaded::open(models, model.0)?;
    let scene = loaded.with_sets(model.1)?;
    let m = scene.model();
    let text =
        crate::analysis::campbell_command(m, omega, plot, csv, modes).map_err(|e| e.to_string())?;
    w(write!(out, "{text}"))
}

/// `kanegen validate-frequencies`: the validation tables of docs/validation.md as Markdown.
fn cmd_validate_frequencies(
    out: &mut impl Write,
    quick: bool,
    md: Option<&Path>,
    plot: Option<&Path>,
) -> Result<(), String> {
    let _reserved = crate::output::reserve(&[("--out", md), ("--plot", plot)])?;
    let text =
        crate::analysis::validate_command_with_plot(quick, md, plot).map_err(|e| e.to_string())?;
    w(write!(out, "{text}"))
}

/// The `--methods` names as integrators, rejecting unknown names with the valid list.
fn parse_methods(methods: &[String]) -> Result<Vec<kanegen_runtime::Method>, String> {
    methods
        .iter()
        .map(|m| {
            m.parse::<kanegen_runtime::Method>().map_err(|_| {
                format!(
                    "unknown method `{m}`; valid names: {}",
                    kanegen_runtime::Method::NAMES.join(", ")
                )
            })
        })
        .collect()
}

/// `kanegen work-precision`: error against run time per integrator; `(t_end, rtols)` are
/// the end time and the adaptive methods' ladder when given (an empty list: the default);
/// `(csv, plot)` are the optional files, whose paths are reported on stderr after the table.
fn cmd_work_precision(
    models: &Registry<'_>,
    out: &mut impl Write,
    model: (&str, &[crate::scene::Setting]),
    methods: &[String],
    (t_end, rtols): (Option<f64>, &[f64]),
    (csv_path, plot): (Option<&PathBuf>, Option<&PathBuf>),
) -> Result<(), String> {
    let _reserved = crate::output::reserve(&[
        ("--out", csv_path.map(PathBuf::as_path)),
        ("--plot", plot.map(PathBuf::as_path)),
    ])?;
    if let Some(t) = t_end {
        crate::simulate::check_flag("--t-end", "simulation.t_end", t)?;
    }
    let loaded = crate::scene::Loaded::open(models, model.0)?;
    let scene = loaded.with_sets(model.1)?;
    let m = scene.model();
    let mut opts = crate::workprecision::WpOptions {
        t_end,
        rtols: (!rtols.is_empty()).then(|| rtols.to_vec()),
        ..Default::default()
    };
    if !methods.is_empty() {
        opts.methods = parse_methods(methods)?;
    }
    let wp = crate::workprecision::run(m, &opts)?;
    if let Some(p) = csv_path {
        crate::output::write_atomic(p, &wp.csv()?)?;
    }
    if let Some(p) = plot {
        crate::output::write_svg(p, &wp.panels())?;
    }
    w(write!(out, "{}", wp.text()))?;
    report_paths([("CSV", csv_path), ("plot", plot)]);
    Ok(())
}

/// `kanegen stability`: the numerical-stability campaign, as tables, JSON or Markdown.
fn cmd_stability(
    models: &Registry<'_>,
    out: &mut impl Write,
    (json, markdown): (bool, bool),
    quick: bool,
) -> Result<(), String> {
    let options = crate::stability::CampaignOptions { quick };
    let cases = crate::stability::run(models, options)?;
    if json {
        w(writeln!(out, "{}", crate::stability::json(&cases)))
    } else if markdown {
        w(write!(
            out,
            "{}",
            crate::stability::markdown(&cases, options)
        ))
    } else {
        w(write!(out, "{}", crate::stability::text(&cases)))
    }
}

/// `kanegen check`: validate model files; each problem on stderr, and an error (exit 1)
/// when there is any.
fn cmd_check(out: &mut impl Write, files: &[PathBuf]) -> Result<(), String> {
    // Each file read with a bound (a model file above 1 MiB, /dev/zero, is refused before
    // it is read whole), then validated as the build does.
    let mut texts = Vec::new();
    let mut not_text = Vec::new();
    let mut problems = 0;
    for f in files {
        match crate::scene::read_model_file(f) {
            Ok(bytes) => match String::from_utf8(bytes) {
                Ok(text) => texts.push((f.display().to_string(), text)),
                // The generator's own reader locates the bad byte (the file is small).
                Err(_) => not_text.push(f.clone()),
            },
            Err(e) => {
                eprintln!("{e}");
                problems += 1;
            }
        }
    }
    let mut errs = kanegen_codegen::model::load_texts(&texts)
        .err()
        .unwrap_or_default();
    errs.extend(kanegen_codegen::model::check_files(&not_text));
    problems += errs.len();
    if problems == 0 {
        w(writeln!(out, "{} model file(s) valid", files.len()))
    } else {
        for e in &errs {
            eprintln!("{e}");
        }
        Err(format!("{problems} problem(s) in the model files"))
    }
}

/// `kanegen generate`: the generated Rust of one model file, to `--out` or stdout. The
/// header names the file as given (relative to the current folder when inside it), as
/// `build.rs` names `models/<name>.toml` from the repository root.
fn cmd_generate(out: &mut impl Write, file: &Path, rs: Option<&Path>) -> Result<(), String> {
    let _reserved = crate::output::reserve(&[("--out", rs)])?;
    let text = String::from_utf8(crate::scene::read_model_file(file)?).map_err(|e| {
        format!(
            "model file {}: not valid UTF-8 (at byte {}); a TOML model file must be UTF-8 text",
            file.display(),
            e.utf8_error().valid_up_to()
        )
    })?;
    let label = crate::scene::file_label(file);
    match kanegen_codegen::generate(&label, &text) {
        Ok(g) => match rs {
            Some(p) => {
                crate::output::write_atomic(p, g.source.as_bytes())?;
                eprintln!("model `{}`: {} written", g.spec.name, p.display());
                Ok(())
            }
            None => w(write!(out, "{}", g.source)),
        },
        Err(kanegen_codegen::Error::Model(errs)) => {
            for e in &errs {
                eprintln!("{e}");
            }
            Err(format!("{} problem(s) in the model files", errs.len()))
        }
        Err(e) => Err(e.to_string()),
    }
}

/// u̇ solving M(t, q) u̇ = f(t, q, u), with the lengths of q and u checked.
///
/// # Errors
/// A message naming the expected lengths and the coordinates, or a singular mass matrix.
pub fn rhs(m: &dyn Model, t: f64, q: &[f64], u: &[f64]) -> Result<Vec<f64>, String> {
    let info = m.info();
    let n = info.dof();
    for (what, v) in [("--q", q), ("--u", u)] {
        if v.len() != n {
            return Err(format!(
                "{what} has {} value(s); model `{}` has {n} degrees of freedom, ordered {}",
                v.len(),
                info.name,
                info.coordinates.join(", ")
            ));
        }
        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
            return Err(format!("{what} contains the non-finite value {x}"));
        }
    }
    let mut f = vec![0.0; n];
    m.forcing(info.hub_at(t), q, u, &mut f);
    kanegen_runtime::linalg::MassSolver::new(info)
        .solve(m, t, q, &mut f)
        .map_err(|e| format!("model `{}` at this state: {e}", info.name))?;
    if let Some(k) = f.iter().position(|x| !x.is_finite()) {
        return Err(format!(
            "model `{}` at this state: u̇ is not finite (u̇[{k}] = {}, coordinate {}): the \
             state is too large for the equations to be evaluated in f64",
            info.name,
            f[k],
            info.coordinates.get(k).copied().unwrap_or("?")
        ));
    }
    Ok(f)
}

/// Re-derive a compiled model from the model file embedded in its generated code.
///
/// # Errors
/// When the model carries no source (hand-written models) or it no longer validates.
pub fn inspect(m: &dyn Model) -> Result<kanegen_codegen::internal::inspect::Report, String> {
    let (path, text) = m
        .info()
        .source
        .ok_or_else(|| format!("model `{}` carries no model file to inspect", m.info().name))?;
    let spec = kanegen_codegen::model::parse_model(path, text).map_err(|errs| {
        errs.iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join("\n")
    })?;
    Ok(kanegen_codegen::internal::inspect::inspect(&spec))
}

fn ops_json(c: &kanegen_codegen::internal::optimize::OpCount) -> serde_json::Value {
    serde_json::json!({
        "adds": c.adds, "muls": c.muls, "divs": c.divs, "calls": c.calls, "negs": c.negs,
        "total": c.total(),
    })
}

/// The inspection as JSON.
pub fn inspect_json(r: &kanegen_codegen::internal::inspect::Report) -> serde_json::Value {
    serde_json::json!({
        "model": r.name,
        "dof": r.dof,
        "mass_constant": r.mass_constant,
        "linear": r.linear,
        "entries": r.entries.iter().map(|e| serde_json::json!({
            "name": e.name, "entries": e.entries, "nonzero": e.nonzero,
            "constant": e.constant, "state_dependent": e.state_dependent,
        })).collect::<Vec<_>>(),
        "methods": r.methods.iter().map(|m| serde_json::json!({
            "name": m.name,
            "specialised": ops_json(&m.specialised),
            "unspecialised": ops_json(&m.unspecialised),
        })).collect::<Vec<_>>(),
        "rhs": {
            "specialised": ops_json(&r.rhs_specialised),
            "unspecialised": ops_json(&r.rhs_unspecialised),
            "ratio": r.rhs_ratio(),
        },
        "runtime_parameters": r.parameters.as_ref().map(|p| serde_json::json!({
            "keys": p.keys,
            "coefficients": p.coefficients,
            "acceleration": p.acceleration,
            "acceleration_folded": p.acceleration_folded,
            "methods": p.methods.iter().map(|m| serde_json::json!({
                "name": m.name,
                "runtime": ops_json(&m.specialised),
                "folded": ops_json(&m.unspecialised),
            })).collect::<Vec<_>>(),
        })),
    })
}

/// The inspection as text tables.
pub fn inspect_text(r: &kanegen_codegen::internal::inspect::Report) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "model {}: {} degrees of freedom; mass {}; equations {}",
        r.name,
        r.dof,
        if r.mass_constant {
            "constant (factored once)"
        } else {
            "state-dependent"
        },
        if r.linear {
            "linear in the state (no Newton)"
        } else {
            "nonlinear"
        }
    );
    let _ = writeln!(
        s,
        "\n{:<12} {:>8} {:>8} {:>9} {:>9}",
        "entries", "total", "nonzero", "constant", "state"
    );
    for e in &r.entries {
        let _ = writeln!(
            s,
            "{:<12} {:>8} {:>8} {:>9} {:>9}",
            e.name, e.entries, e.nonzero, e.constant, e.state_dependent
        );
    }
    let _ = writeln!(
        s,
        "\n{:<12} {:>30} {:>30}",
        "operations", "specialised (+ * / call neg)", "unspecialised (+ * / call neg)"
    );
    let row = |c: &kanegen_codegen::internal::optimize::OpCount| {
        format!(
            "{} {} {} {} {} = {}",
            c.adds,
            c.muls,
            c.divs,
            c.calls,
            c.negs,
            c.total()
        )
    };
    for m in &r.methods {
        let _ = writeln!(
            s,
            "{:<12} {:>30} {:>30}",
            m.name,
            row(&m.specialised),
            row(&m.unspecialised)
        );
    }
    let _ = writeln!(
        s,
        "{:<12} {:>30} {:>30}\nrhs saving: {:.2}x fewer operations per right-hand side",
        "rhs/call",
        row(&r.rhs_specialised),
        row(&r.rhs_unspecialised),
        r.rhs_ratio()
    );
    if let Some(p) = &r.parameters {
        let _ = writeln!(
            s,
            "\nrun-time parameters (docs/physics.md §12): {}\ncoefficients read: {}",
            p.keys.join(", "),
            p.coefficients.join(", ")
        );
        let _ = writeln!(
            s,
            "{:<12} {:>30} {:>30} {:>8}",
            "operations", "run-time (+ * / call neg)", "folded (+ * / call neg)", "cost"
        );
        for m in &p.methods {
            let (a, b) = (m.specialised.total(), m.unspecialised.total());
            let cost = match (a, b) {
                (0, 0) => "same".to_owned(),
                (_, 0) => format!("+{a} ops"),
                _ => format!("{:.2}x", a as f64 / b as f64),
            };
            let _ = writeln!(
                s,
                "{:<12} {:>30} {:>30} {:>8}",
                m.name,
                row(&m.specialised),
                row(&m.unspecialised),
                cost
            );
        }
        let _ = writeln!(
            s,
            "acceleration: {} (folded: {})",
            p.acceleration, p.acceleration_folded
        );
    }
    s
}
