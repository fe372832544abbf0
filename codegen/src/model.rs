//! TOML model files → [`ModelSpec`]: parsing, defaults and validation with located errors.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

use toml::Spanned;
use toml::de::{DeTable, DeValue};

pub use kanegen_core::{Method, Motion, Order, Parameter, TorqueLaw, TransverseFamily};

use kanegen_core::schema::{self, Key, Omitted, Value, When};

/// `[hub]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Hub {
    /// Motion law.
    pub motion: Motion,
    /// J, kg m², ≥ 0 (default 0).
    pub inertia: f64,
    /// r0, m, ≥ 0 (default 0).
    pub radius: f64,
}

/// `[plate]`: all > 0 except 0 ≤ poisson_ratio < 0.5.
#[derive(Clone, Debug, PartialEq)]
pub struct Plate {
    /// a, m.
    pub length: f64,
    /// b, m.
    pub width: f64,
    /// h, m.
    pub thickness: f64,
    /// E, Pa.
    pub youngs_modulus: f64,
    /// nu.
    pub poisson_ratio: f64,
    /// rho, kg/m².
    pub areal_density: f64,
}

/// `[modes]`: counts `[nx, ny]`; a family with a zero count is absent (default `[0, 0]`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Modes {
    /// Transverse u3 family.
    pub transverse: [u32; 2],
    /// Stretch s family (ny ≤ 2).
    pub stretch_x: [u32; 2],
    /// Stretch r family (ny ≤ 2).
    pub stretch_y: [u32; 2],
    /// Basis of the transverse family (`transverse_family`, default `"beam"`).
    pub transverse_family: TransverseFamily,
}

/// `[initial]`, every vector filled to its family's length (default zeros).
#[derive(Clone, Debug, PartialEq)]
pub struct Initial {
    /// Hub rate ω(0) (free hub).
    pub omega: f64,
    /// Hub angle θ(0) (free hub).
    pub theta: f64,
    /// Modal coordinates, docs/physics.md order.
    pub stretch_x: Vec<f64>,
    /// Rates.
    pub stretch_x_rate: Vec<f64>,
    /// Modal coordinates.
    pub stretch_y: Vec<f64>,
    /// Rates.
    pub stretch_y_rate: Vec<f64>,
    /// Modal coordinates.
    pub transverse: Vec<f64>,
    /// Rates.
    pub transverse_rate: Vec<f64>,
}

/// `[simulation]` defaults for `kanegen simulate`.
#[derive(Clone, Debug, PartialEq)]
pub struct Simulation {
    /// End time, s (> 0).
    pub t_end: f64,
    /// The integration method.
    pub integrator: Method,
    /// Fixed step, s (> 0).
    pub step: f64,
    /// Relative tolerance for adaptive methods (> 0).
    pub rtol: f64,
    /// Absolute tolerance for adaptive methods (> 0).
    pub atol: f64,
}

/// A validated model.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelSpec {
    /// Name: a Rust-identifier-safe snake_case string (`[a-z][a-z0-9_]*`).
    pub name: String,
    /// Order of approximation.
    pub order: Order,
    /// Hub.
    pub hub: Hub,
    /// Plate.
    pub plate: Plate,
    /// Mode counts.
    pub modes: Modes,
    /// Initial state.
    pub initial: Initial,
    /// Simulation defaults.
    pub simulation: Simulation,
    /// `[hub.torque]` (free hub only): the law applied at run time; `None`: no torque.
    pub torque: Option<TorqueLaw>,
    /// `[damping]`; absent: undamped (both 0).
    pub damping: Damping,
    /// `[parameters] runtime`: keys kept as symbols of the generated code (their file
    /// values are the defaults), in the order listed; empty: everything folded.
    pub parameters: Vec<RuntimeKey>,
    /// The `[[panel]]` tables; empty for the `[plate]` form (one panel of `plate`,
    /// `modes`, `initial` and `hub.radius`). With panels, `plate`, `modes` and
    /// `initial`'s vectors are the first panel's.
    pub panels: Vec<Panel>,
}

/// A key listed under `[parameters] runtime` (docs/physics.md §12): a key of `[hub]`,
/// `[damping]` or (the `[plate]` form) `[plate]`, or one panel's key, listed as
/// `panel.<name>.<key>` (docs/physics.md §10b).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RuntimeKey {
    /// The key; of a panel one of [`Parameter::PANEL`] ([`Parameter::HubRadius`] stands
    /// for the panel's `radius`).
    pub parameter: Parameter,
    /// The panel whose key it is (an index into [`ModelSpec::panels`]); `None` for the
    /// hub's and the damping's keys and every key of the `[plate]` form.
    pub panel: Option<usize>,
}

impl RuntimeKey {
    /// A key of the hub, the damping or the `[plate]` form's plate.
    pub const fn global(parameter: Parameter) -> RuntimeKey {
        RuntimeKey {
            parameter,
            panel: None,
        }
    }
}

impl ModelSpec {
    /// The spelling of a run-time key, as in `[parameters] runtime` and `--set`:
    /// `plate.length`, `hub.inertia`, …, or `panel.<name>.<key>`.
    pub fn key_path(&self, k: RuntimeKey) -> String {
        match k.panel {
            Some(i) => k.parameter.panel_path(&self.panels[i].name),
            None => k.parameter.as_str().to_owned(),
        }
    }

    /// The spellings of `[parameters] runtime`, in the order listed.
    pub fn parameter_paths(&self) -> Vec<String> {
        self.parameters.iter().map(|&k| self.key_path(k)).collect()
    }

    /// The value of a run-time key in this spec.
    pub fn key_value(&self, k: RuntimeKey) -> f64 {
        self.panel_parameter_value(k.panel, k.parameter)
    }

    /// The value of the run-time key spelt `path` in this spec (`None`: not a run-time
    /// key of this model).
    pub fn runtime_value(&self, path: &str) -> Option<f64> {
        let (panel, p) = Parameter::parse_runtime_key(path)?;
        match panel {
            Some(name) => {
                let i = self.panels.iter().position(|q| q.name == name)?;
                Some(self.panel_parameter_value(Some(i), p))
            }
            None => Some(self.parameter_value(p)),
        }
    }

    /// The panel whose own key `p` is, as panel `panel` reads it: `panel` for its plate's
    /// keys and its radius, and for the damping's when it has `[panel.damping]`; `None`
    /// for the hub's, for `[damping]`'s and for every key of the `[plate]` form.
    pub fn key_owner(&self, panel: Option<usize>, p: Parameter) -> Option<usize> {
        let i = panel?;
        let q = self.panels.get(i)?;
        match p {
            Parameter::HubInertia => None,
            Parameter::MassProportional | Parameter::StiffnessProportional => {
                q.damping.is_some().then_some(i)
            }
            _ => Some(i),
        }
    }

    /// The damping panel `panel` has: its `[panel.damping]`, else `[damping]`.
    pub fn damping_of(&self, panel: Option<usize>) -> Damping {
        panel
            .and_then(|i| self.panels.get(i))
            .and_then(|q| q.damping)
            .unwrap_or(self.damping)
    }

    /// True when some panel is damped (by its own `[panel.damping]` or by `[damping]`).
    pub fn is_damped(&self) -> bool {
        let panels = !self.panels.is_empty();
        (0..self.panels.len().max(1)).any(|i| !self.damping_of(panels.then_some(i)).is_none())
    }

    /// The value of key `p` as panel `panel` sees it: its plate's keys, its radius and its
    /// damping, and the hub's (`None`: [`ModelSpec::parameter_value`]).
    pub fn panel_parameter_value(&self, panel: Option<usize>, p: Parameter) -> f64 {
        let Some(i) = self.key_owner(panel, p) else {
            return self.parameter_value(p);
        };
        let panel = &self.panels[i];
        self.value_among(&panel.plate, panel.radius, self.damping_of(Some(i)), p)
    }

    /// Key `p`'s value among a plate, its r0 and its damping, and the hub's J.
    fn value_among(&self, plate: &Plate, radius: f64, damping: Damping, p: Parameter) -> f64 {
        match p {
            Parameter::PlateLength => plate.length,
            Parameter::PlateWidth => plate.width,
            Parameter::PlateThickness => plate.thickness,
            Parameter::YoungsModulus => plate.youngs_modulus,
            Parameter::PoissonRatio => plate.poisson_ratio,
            Parameter::ArealDensity => plate.areal_density,
            Parameter::HubInertia => self.hub.inertia,
            Parameter::HubRadius => radius,
            Parameter::MassProportional => damping.mass_proportional,
            Parameter::StiffnessProportional => damping.stiffness_proportional,
        }
    }

    /// True when key `p` as panel `panel` sees it is listed under `[parameters]
    /// runtime`: the panel's own key ([`ModelSpec::key_owner`]), else the hub's or
    /// `[damping]`'s.
    pub fn is_runtime_in(&self, panel: Option<usize>, p: Parameter) -> bool {
        self.parameters.contains(&RuntimeKey {
            parameter: p,
            panel: self.key_owner(panel, p),
        })
    }

    /// The value of a run-time parameter key in this spec (of the `[plate]` form, or the
    /// hub's and the damping's).
    pub fn parameter_value(&self, p: Parameter) -> f64 {
        self.value_among(&self.plate, self.hub.radius, self.damping, p)
    }

    /// True when `p` (a key of the hub, the damping or the `[plate]` form) is listed
    /// under `[parameters] runtime`.
    pub fn is_runtime(&self, p: Parameter) -> bool {
        self.parameters.contains(&RuntimeKey::global(p))
    }

    /// The panels on the hub: the `[[panel]]` tables, or the `[plate]` form as one panel
    /// with an empty name.
    pub fn panel_list(&self) -> Vec<Panel> {
        if !self.panels.is_empty() {
            return self.panels.clone();
        }
        vec![Panel {
            name: String::new(),
            plate: self.plate.clone(),
            modes: self.modes,
            radius: self.hub.radius,
            mount_angle: 0.0,
            tip_mass: None,
            initial: self.initial.clone(),
            damping: None,
        }]
    }

    /// What the generator's strategy decisions depend on.
    pub fn shape(&self) -> crate::plan::Shape {
        let panels = self.panel_list();
        crate::plan::Shape {
            dof: panels.iter().map(Panel::dof).sum::<usize>()
                + usize::from(self.hub.motion == Motion::Free),
            // The panel with the most transverse modes decides how outputs are evaluated.
            transverse: panels
                .iter()
                .map(|p| p.modes.transverse)
                .max_by_key(|c| family_len(*c))
                .unwrap_or(self.modes.transverse),
            order: self.order,
            free_hub: self.hub.motion == Motion::Free,
            runtime_parameters: !self.parameters.is_empty(),
        }
    }

    /// The initial (q, u) in coordinate order (θ, ω first for a free hub; then the stretch-x,
    /// stretch-y and transverse families, each mode's `[initial]` value or 0): what the
    /// generated `INITIAL_Q`, `INITIAL_U` hold.
    pub fn initial_state(&self) -> (Vec<f64>, Vec<f64>) {
        let (mut q, mut u) = (Vec::new(), Vec::new());
        if self.hub.motion == Motion::Free {
            q.push(self.initial.theta);
            u.push(self.initial.omega);
        }
        for panel in self.panel_list() {
            let (init, modes) = (&panel.initial, panel.modes);
            for (counts, vals, rates) in [
                (modes.stretch_x, &init.stretch_x, &init.stretch_x_rate),
                (modes.stretch_y, &init.stretch_y, &init.stretch_y_rate),
                (modes.transverse, &init.transverse, &init.transverse_rate),
            ] {
                for k in 0..family_len(counts) {
                    q.push(vals.get(k).copied().unwrap_or(0.0));
                    u.push(rates.get(k).copied().unwrap_or(0.0));
                }
            }
        }
        (q, u)
    }

    /// The generator's strategy decisions for this model ([`crate::plan`]).
    pub fn plan(&self) -> crate::plan::Plan {
        crate::plan::Plan::new(self.shape())
    }
}

/// One appendage of the hub (docs/physics.md §10b): a `[[panel]]` table, or the `[plate]`
/// form's one plate ([`ModelSpec::panel_list`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// `name` (empty for the `[plate]` form, whose coordinates carry no panel name).
    pub name: String,
    /// The plate keys.
    pub plate: Plate,
    /// `[panel.modes]`.
    pub modes: Modes,
    /// r0 of this panel, m (`radius`, default `hub.radius`).
    pub radius: f64,
    /// `mount_angle`, rad: the panel's frame is the hub frame turned by it about a2.
    pub mount_angle: f64,
    /// `[panel.tip_mass]`, if any.
    pub tip_mass: Option<TipMass>,
    /// `[panel.initial]` (its `omega` and `theta` are the hub's, unused here).
    pub initial: Initial,
    /// `[panel.damping]`: this panel's own α, β (docs/physics.md §10b); `None`: the
    /// model's `[damping]`.
    pub damping: Option<Damping>,
}

impl Panel {
    /// Number of assumed modes of the panel.
    pub fn dof(&self) -> usize {
        let m = &self.modes;
        family_len(m.transverse) + family_len(m.stretch_x) + family_len(m.stretch_y)
    }
}

/// `[panel.tip_mass]`: a point mass on a panel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TipMass {
    /// `mass`, kg.
    pub mass: f64,
    /// `position = [x, y]` on the plate, m.
    pub position: [f64; 2],
}

/// At most this many `[[panel]]` tables.
pub const MAX_PANELS: usize = 8;

/// `[damping]`: the deformation rows gain −(α M0 + β K) q̇ (docs/physics.md §11).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Damping {
    /// α = `mass_proportional`, 1/s (≥ 0).
    pub mass_proportional: f64,
    /// β = `stiffness_proportional`, s (≥ 0).
    pub stiffness_proportional: f64,
}

impl Damping {
    /// True when both coefficients vanish (the equations are those of no `[damping]`).
    pub fn is_none(&self) -> bool {
        self.mass_proportional == 0.0 && self.stiffness_proportional == 0.0
    }
}

/// A model-file error located in the file.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelError {
    /// The file as given (used verbatim in the message).
    pub file: String,
    /// 1-based line, 1-based column (None when the whole file is at fault).
    pub location: Option<(usize, usize)>,
    /// Dotted key, e.g. `plate.thickness` (None for syntax errors).
    pub key: Option<String>,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some((l, c)) = self.location {
            write!(f, ":{l}:{c}")?;
        }
        write!(f, ": ")?;
        if let Some(k) = &self.key {
            write!(f, "key `{k}`: ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for ModelError {}

/// Parse and validate a model file. `file` is used in messages and, for the default
/// `name`, its stem.
///
/// # Errors
/// Every problem as a [`ModelError`] naming file, line:column, key and what is allowed.
pub fn parse_model(file: &str, text: &str) -> Result<ModelSpec, Vec<ModelError>> {
    parse_located(file, text).map(|parsed| parsed.spec)
}

/// Read and validate one model file (I/O and UTF-8 problems become [`ModelError`]s too).
///
/// # Errors
/// As [`parse_model`], plus unreadable or non-UTF-8 files.
pub fn parse_model_file(path: &Path) -> Result<ModelSpec, Vec<ModelError>> {
    read_and_parse(path).map(|parsed| parsed.spec)
}

/// Read and validate every file, then check that no two resolve to the same `name`.
/// Returns every error found, file by file in the given order (empty: all good).
pub fn check_files(paths: &[PathBuf]) -> Vec<ModelError> {
    match load_files(paths) {
        Ok(_) => Vec::new(),
        Err(errors) => errors,
    }
}

/// As [`check_files`], but returns the validated models (in the given order) when every
/// file is valid and the names are unique.
///
/// # Errors
/// Every problem of every file, and one error per duplicated name.
pub fn load_files(paths: &[PathBuf]) -> Result<Vec<ModelSpec>, Vec<ModelError>> {
    unique_names(
        paths
            .iter()
            .map(|p| (p.display().to_string(), read_and_parse(p))),
    )
}

/// As [`load_files`] for files already read: `(label, text)` pairs, the label naming the
/// file in messages (what `build.rs` uses: paths relative to the repository).
///
/// # Errors
/// As [`load_files`].
pub fn load_texts(files: &[(String, String)]) -> Result<Vec<ModelSpec>, Vec<ModelError>> {
    unique_names(
        files
            .iter()
            .map(|(label, text)| (label.clone(), parse_located(label, text))),
    )
}

/// The one check that model names are unique across files, over parsed files in order.
fn unique_names(
    parsed: impl Iterator<Item = (String, Result<Parsed, Vec<ModelError>>)>,
) -> Result<Vec<ModelSpec>, Vec<ModelError>> {
    let mut errors = Vec::new();
    let mut specs = Vec::new();
    // (name, file, location of the explicit `name` value, if any)
    let mut seen: Vec<(String, String, Option<Loc>)> = Vec::new();
    for (file, result) in parsed {
        match result {
            Err(mut errs) => errors.append(&mut errs),
            Ok(parsed) => {
                let name = parsed.spec.name.clone();
                if let Some((_, first_file, first_loc)) = seen.iter().find(|(n, _, _)| *n == name) {
                    let origin = match first_loc {
                        Some((l, c)) => format!("{first_file}:{l}:{c}"),
                        None => format!("{first_file} (from its file stem)"),
                    };
                    let how = if parsed.name_location.is_some() {
                        "given here"
                    } else {
                        "taken from this file's stem"
                    };
                    errors.push(ModelError {
                        file: file.clone(),
                        location: parsed.name_location,
                        key: Some("name".to_owned()),
                        message: format!(
                            "duplicate model name \"{name}\" ({how}): {origin} already uses it; \
                             model names must be unique across files (each becomes a Rust module \
                             name)"
                        ),
                    });
                } else {
                    seen.push((name, file.clone(), parsed.name_location));
                    specs.push(parsed.spec);
                }
            }
        }
    }
    if errors.is_empty() {
        Ok(specs)
    } else {
        Err(errors)
    }
}

/// What kanegen accepts: mode counts the generator handles within 60 s and 4 GB on a
/// 2-core machine (measured with `benches/limits.sh`, README "Limits"), and value ranges
/// in which every derived quantity (D = E h³/12(1−ν²), modal masses, stiffnesses, ω²,
/// frequencies) stays finite and representable. [`parse_model`] (and so `kanegen check`)
/// refuses anything outside them, naming the key and the limit. The value ranges are
/// the key schema's ([`kanegen_core::schema`]), named here for the generator's callers.
pub mod limits {
    use super::{Parameter, schema};
    /// Most transverse modes nx·ny of a zero- or first-order model.
    pub const MAX_TRANSVERSE: u32 = 100;
    /// Most transverse modes nx·ny of a full-order model.
    pub const MAX_TRANSVERSE_FULL: u32 = 20;
    /// Most transverse modes nx·ny of a nonlinear-order model: its energy and momentum
    /// are derived symbolically (the quadrature tables of larger models hold the full
    /// order's quadratic expressions), which the plan does up to 8 transverse modes.
    pub const MAX_TRANSVERSE_NONLINEAR: u32 = crate::plan::SYMBOLIC_OUTPUT_MAX_TRANSVERSE;
    /// Most modes nx·ny of each stretch family.
    pub const MAX_STRETCH: u32 = 40;
    /// Most degrees of freedom in total (modes, plus the hub angle of a free hub).
    pub const MAX_DOF: u32 = 181;
    /// Smallest accepted value of a positive time, rate or tolerance.
    pub const MIN_POSITIVE: f64 = schema::key("simulation.rtol").interval().0;
    /// Range of the plate's length and width, m.
    pub const PLATE_SIDE: (f64, f64) = Parameter::PlateLength.range();
    /// Range of the plate's thickness, m.
    pub const PLATE_THICKNESS: (f64, f64) = Parameter::PlateThickness.range();
    /// Range of Young's modulus, Pa.
    pub const YOUNGS_MODULUS: (f64, f64) = Parameter::YoungsModulus.range();
    /// Range of the areal density, kg/m².
    pub const AREAL_DENSITY: (f64, f64) = Parameter::ArealDensity.range();
    /// Largest hub inertia, kg m².
    pub const MAX_HUB_INERTIA: f64 = Parameter::HubInertia.range().1;
    /// Largest hub radius, m.
    pub const MAX_HUB_RADIUS: f64 = Parameter::HubRadius.range().1;
    /// Largest hub rate (steady rate, initial ω), rad/s.
    pub const MAX_RATE: f64 = schema::key("hub.steady_rate").interval().1;
    /// Largest |initial θ|, rad.
    pub const MAX_ANGLE: f64 = schema::key("initial.theta").interval().1;
    /// Largest |initial modal coordinate or rate| (m, m/s).
    pub const MAX_MODAL: f64 = schema::key("initial.transverse").interval().1;
    /// Largest time (t_end, step, ramp_time), s.
    pub const MAX_TIME: f64 = schema::key("simulation.t_end").interval().1;
    /// Largest tolerance (rtol, atol).
    pub const MAX_TOLERANCE: f64 = schema::key("simulation.rtol").interval().1;
}

// ---------------------------------------------------------------------------------------
// Implementation
// ---------------------------------------------------------------------------------------

type Span = Range<usize>;
/// 1-based line and column.
type Loc = (usize, usize);

/// Longest accepted model name (the schema's).
const MAX_NAME_LEN: usize = match schema::key("name").value {
    Value::Name { max_len } => max_len,
    _ => panic!("`name` is a name"),
};

/// Longest panel name (the schema's `panel.name`).
const MAX_PANEL_NAME_LEN: usize = match schema::key("panel.name").value {
    Value::Name { max_len } => max_len,
    _ => panic!("`panel.name` is a name"),
};

/// At most this many TOML syntax errors are reported per file.
const MAX_SYNTAX_ERRORS: usize = 10;
/// Longest source excerpt quoted after "got".
const MAX_EXCERPT: usize = 40;

/// Rust strict and reserved keywords (edition 2024) of the `[a-z][a-z0-9_]*` shape.
const RUST_KEYWORDS: &[&str] = &[
    "abstract", "as", "async", "await", "become", "box", "break", "const", "continue", "crate",
    "do", "dyn", "else", "enum", "extern", "false", "final", "fn", "for", "gen", "if", "impl",
    "in", "let", "loop", "macro", "match", "mod", "move", "mut", "override", "priv", "pub", "ref",
    "return", "self", "static", "struct", "super", "trait", "true", "try", "type", "typeof",
    "unsafe", "unsized", "use", "virtual", "where", "while", "yield",
];

/// A validated spec plus where its name came from (for duplicate detection).
struct Parsed {
    spec: ModelSpec,
    name_location: Option<Loc>,
}

fn read_and_parse(path: &Path) -> Result<Parsed, Vec<ModelError>> {
    let file = path.display().to_string();
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) => {
            return Err(vec![ModelError {
                file,
                location: None,
                key: None,
                message: format!("cannot read the model file: {e}"),
            }]);
        }
    };
    match std::str::from_utf8(&bytes) {
        Ok(text) => parse_located(&file, text),
        Err(e) => {
            let valid = e.valid_up_to();
            let prefix = std::str::from_utf8(bytes.get(..valid).unwrap_or_default()).unwrap_or("");
            let cx = Cx::new(&file, prefix);
            let bad = bytes.get(valid).copied().unwrap_or(0);
            Err(vec![ModelError {
                file: file.clone(),
                location: Some(cx.line_col(valid)),
                key: None,
                message: format!(
                    "not valid UTF-8 (byte 0x{bad:02x}); a TOML model file must be UTF-8 text"
                ),
            }])
        }
    }
}

/// Error collector plus byte-offset → line:column mapping for one file.
struct Cx<'t> {
    file: &'t str,
    text: &'t str,
    line_starts: Vec<usize>,
    errors: Vec<ModelError>,
}

impl<'t> Cx<'t> {
    fn new(file: &'t str, text: &'t str) -> Self {
        let line_starts = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect();
        Self {
            file,
            text,
            line_starts,
            errors: Vec::new(),
        }
    }

    /// 1-based line and column (in characters) of a byte offset.
    fn line_col(&self, offset: usize) -> Loc {
        let mut off = offset.min(self.text.len());
        while off > 0 && !self.text.is_char_boundary(off) {
            off -= 1;
        }
        let line = self.line_starts.partition_point(|&s| s <= off).max(1);
        let start = self.line_starts.get(line - 1).copied().unwrap_or(0);
        let col = self.text.get(start..off).map_or(0, |s| s.chars().count()) + 1;
        (line, col)
    }

    fn push(&mut self, span: Option<&Span>, key: Option<String>, message: String) {
        let location = span.map(|s| self.line_col(s.start));
        self.errors.push(ModelError {
            file: self.file.to_owned(),
            location,
            key,
            message,
        });
    }

    /// The source text of a span, on one line and shortened.
    fn excerpt(&self, span: &Span) -> String {
        let raw = self.text.get(span.clone()).unwrap_or("");
        let one_line: String = raw.split_whitespace().collect::<Vec<_>>().join(" ");
        if one_line.chars().count() > MAX_EXCERPT {
            let short: String = one_line.chars().take(MAX_EXCERPT).collect();
            format!("{short}...")
        } else {
            one_line
        }
    }

    fn finish(mut self) -> Vec<ModelError> {
        self.errors
            .sort_by_key(|e| (e.location.is_none(), e.location.unwrap_or((0, 0))));
        self.errors
    }
}

/// One table of the document with its dotted path and the span of its header.
struct Tab<'a, 'i> {
    path: String,
    table: &'a DeTable<'i>,
    span: Option<Span>,
}

impl<'a, 'i> Tab<'a, 'i> {
    fn key(&self, key: &str) -> String {
        if self.path.is_empty() {
            key.to_owned()
        } else {
            format!("{}.{key}", self.path)
        }
    }

    fn get(&self, key: &str) -> Option<&'a Spanned<DeValue<'i>>> {
        self.table.get(key)
    }

    fn describe(&self) -> String {
        if self.path.is_empty() {
            "at the top level".to_owned()
        } else {
            format!("in [{}]", self.path)
        }
    }
}

/// Outcome of reading one optional field.
enum Got<T> {
    /// Key not present.
    Absent,
    /// Present but invalid (an error was recorded).
    Bad,
    /// Present and valid.
    Ok(T),
}

fn type_name(v: &DeValue<'_>) -> &'static str {
    match v {
        DeValue::String(_) => "a string",
        DeValue::Integer(_) => "an integer",
        DeValue::Float(_) => "a float",
        DeValue::Boolean(_) => "a boolean",
        DeValue::Datetime(_) => "a datetime",
        DeValue::Array(_) => "an array",
        DeValue::Table(_) => "a table",
    }
}

/// Numeric value of an integer or float (NaN when unrepresentable).
fn number_of(v: &DeValue<'_>) -> Option<f64> {
    match v {
        DeValue::Float(f) => Some(f.as_str().parse::<f64>().unwrap_or(f64::NAN)),
        DeValue::Integer(i) => {
            if i.radix() == 10 {
                Some(i.as_str().parse::<f64>().unwrap_or(f64::NAN))
            } else {
                Some(i128::from_str_radix(i.as_str(), i.radix()).map_or(f64::NAN, |n| n as f64))
            }
        }
        _ => None,
    }
}

/// A number's rule (the schema's) and the unit its messages name.
#[derive(Clone, Copy)]
struct Rule {
    rule: schema::Rule,
    unit: &'static str,
}

impl Rule {
    fn describe(self) -> String {
        self.rule.describe(self.unit)
    }

    fn accepts(self, x: f64) -> bool {
        self.rule.accepts(x)
    }

    /// For a value the bound accepts: why it is outside kanegen's range, if it is.
    fn out_of_range(self, x: f64) -> Option<String> {
        self.rule.outside(x, self.unit)
    }
}

/// A numeric key of the schema with its rule. Written `const { numeric("hub.inertia") }`,
/// a path the schema lacks, or whose value is not numeric, does not compile.
#[derive(Clone, Copy)]
struct Numeric {
    key: &'static Key,
    rule: Rule,
}

const fn numeric(path: &str) -> Numeric {
    let key = schema::key(path);
    match key.rule() {
        Some(rule) => Numeric {
            key,
            rule: Rule {
                rule,
                unit: key.unit,
            },
        },
        None => panic!("not a numeric key of the schema"),
    }
}

/// Check one value against a numeric rule; records an error and returns None when bad.
fn check_number(cx: &mut Cx<'_>, v: &Spanned<DeValue<'_>>, key: String, rule: Rule) -> Option<f64> {
    let span = v.span();
    match number_of(v.get_ref()) {
        None => {
            let msg = format!(
                "wrong type: expected a number, got {} `{}`; {}",
                type_name(v.get_ref()),
                cx.excerpt(&span),
                rule.describe()
            );
            cx.push(Some(&span), Some(key), msg);
            None
        }
        Some(x) if rule.accepts(x) => match rule.out_of_range(x) {
            None => Some(x),
            Some(why) => {
                let msg = format!("{why}, got {}", cx.excerpt(&span));
                cx.push(Some(&span), Some(key), msg);
                None
            }
        },
        Some(_) => {
            let msg = format!("{}, got {}", rule.describe(), cx.excerpt(&span));
            cx.push(Some(&span), Some(key), msg);
            None
        }
    }
}

fn number(cx: &mut Cx<'_>, tab: &Tab<'_, '_>, n: Numeric) -> Got<f64> {
    let key = n.key.name();
    match tab.get(key) {
        None => Got::Absent,
        Some(v) => match check_number(cx, v, tab.key(key), n.rule) {
            Some(x) => Got::Ok(x),
            None => Got::Bad,
        },
    }
}

fn missing(cx: &mut Cx<'_>, tab: &Tab<'_, '_>, key: &str, what: &str) {
    let span = tab.span.clone();
    let msg = format!("missing required key {}: {what}", tab.describe());
    cx.push(span.as_ref(), Some(tab.key(key)), msg);
}

/// A number of `tab` (`None`: the table is absent): its value, or when omitted the
/// schema's default, or for a key without one an error "missing required key". None
/// when invalid or missing (the error recorded).
fn read_number(cx: &mut Cx<'_>, tab: Option<&Tab<'_, '_>>, n: Numeric) -> Option<f64> {
    let default = match n.key.omitted {
        Omitted::Number(x) => Some(x),
        _ => None,
    };
    let Some(tab) = tab else {
        return default;
    };
    match number(cx, tab, n) {
        Got::Ok(x) => Some(x),
        Got::Bad => None,
        Got::Absent if default.is_some() => default,
        Got::Absent => {
            missing(cx, tab, n.key.name(), &n.rule.describe());
            None
        }
    }
}

/// What a choice's words mean, appended to its messages (the schema's).
fn explain(k: &Key) -> &'static str {
    match k.value {
        Value::Word { explain, .. } => explain,
        _ => "",
    }
}

/// The choice `k` of `tab`: the index of its word in the schema's list.
fn word(cx: &mut Cx<'_>, tab: &Tab<'_, '_>, k: &Key) -> Got<usize> {
    choice(cx, tab, k.name(), k.words(), explain(k))
}

/// The index of the word an omitted choice stands for.
fn default_word(k: &Key) -> Option<usize> {
    match k.omitted {
        Omitted::Word(w) => k.words().iter().position(|x| *x == w),
        _ => None,
    }
}

fn quoted_list(allowed: &[&str]) -> String {
    allowed
        .iter()
        .map(|a| format!("\"{a}\""))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A string that must be one of `allowed`.
fn choice(
    cx: &mut Cx<'_>,
    tab: &Tab<'_, '_>,
    key: &str,
    allowed: &[&str],
    explain: &str,
) -> Got<usize> {
    let Some(v) = tab.get(key) else {
        return Got::Absent;
    };
    let span = v.span();
    let what = format!("must be one of {}{explain}", quoted_list(allowed));
    match v.get_ref() {
        DeValue::String(s) => {
            if let Some(i) = allowed.iter().position(|a| *a == s.as_ref()) {
                Got::Ok(i)
            } else {
                let msg = format!("{what}, got {}", cx.excerpt(&span));
                cx.push(Some(&span), Some(tab.key(key)), msg);
                Got::Bad
            }
        }
        other => {
            let msg = format!(
                "wrong type: expected a string, got {} `{}`; {what}",
                type_name(other),
                cx.excerpt(&span)
            );
            cx.push(Some(&span), Some(tab.key(key)), msg);
            Got::Bad
        }
    }
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = Vec::with_capacity(b.len() + 1);
        cur.push(i + 1);
        for (j, cb) in b.iter().enumerate() {
            let sub = prev.get(j).copied().unwrap_or(0) + usize::from(ca != *cb);
            let del = prev.get(j + 1).copied().unwrap_or(0) + 1;
            let ins = cur.get(j).copied().unwrap_or(0) + 1;
            cur.push(sub.min(del).min(ins));
        }
        prev = cur;
    }
    prev.last().copied().unwrap_or(0)
}

/// Record every key of `tab` not in `allowed`.
fn check_keys(cx: &mut Cx<'_>, tab: &Tab<'_, '_>, allowed: &[&str]) {
    for (k, _) in tab.table.iter() {
        let name: &str = k.get_ref();
        if allowed.contains(&name) {
            continue;
        }
        let hint = allowed
            .iter()
            .map(|a| (edit_distance(name, a), *a))
            .filter(|(d, a)| *d <= 2.max(a.len() / 4))
            .min_by_key(|(d, _)| *d)
            .map(|(_, a)| format!(" (did you mean `{a}`?)"))
            .unwrap_or_default();
        let msg = format!(
            "unknown key{hint}; allowed keys {}: {}",
            tab.describe(),
            allowed.join(", ")
        );
        cx.push(Some(&k.span()), Some(tab.key(name)), msg);
    }
}

/// A sub-table of the root, with the schema's keys.
fn sub_table<'a, 'i>(cx: &mut Cx<'_>, root: &Tab<'a, 'i>, key: &'static str) -> Got<Tab<'a, 'i>> {
    child_table(cx, root, key, &schema::children(key))
}

fn valid_name(name: &str) -> Result<(), String> {
    let shape = format!(
        "must match [a-z][a-z0-9_]* and be at most {MAX_NAME_LEN} characters (it becomes a \
         Rust module name)"
    );
    let mut chars = name.chars();
    let first_ok = chars.next().is_some_and(|c| c.is_ascii_lowercase());
    let rest_ok = chars.all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
    if !first_ok || !rest_ok || name.len() > MAX_NAME_LEN {
        return Err(shape);
    }
    if RUST_KEYWORDS.contains(&name) {
        return Err(format!(
            "{shape}, and must not be a Rust keyword (\"{name}\" is one)"
        ));
    }
    Ok(())
}

/// Which motion the hub has, when known.
#[derive(Clone, Copy, PartialEq, Eq)]
enum MotionKind {
    SpinUp,
    Free,
}

/// `[nx, ny]` of a mode family.
fn counts(cx: &mut Cx<'_>, tab: &Tab<'_, '_>, k: &Key) -> Got<[u32; 2]> {
    let key = k.name();
    let ([nx_max, ny_max], ny_why) = match k.value {
        Value::Counts { max, why } => (max.map(i128::from), why),
        _ => ([0, 0], ""),
    };
    let Some(v) = tab.get(key) else {
        return Got::Absent;
    };
    let span = v.span();
    let dk = tab.key(key);
    let shape = format!(
        "must be [nx, ny], two non-negative integers (nx <= {nx_max}, ny <= {ny_max}{ny_why}); \
         [0, 0] or leaving it out means the family is absent"
    );
    let DeValue::Array(items) = v.get_ref() else {
        let msg = format!(
            "wrong type: expected an array, got {} `{}`; {shape}",
            type_name(v.get_ref()),
            cx.excerpt(&span)
        );
        cx.push(Some(&span), Some(dk), msg);
        return Got::Bad;
    };
    if items.len() != 2 {
        let msg = format!("{shape}; got {} entries", items.len());
        cx.push(Some(&span), Some(dk), msg);
        return Got::Bad;
    }
    let mut out = [0u32; 2];
    let mut ok = true;
    for (i, (item, label)) in items.iter().zip(["nx", "ny"]).enumerate() {
        let max = if i == 0 { nx_max } else { ny_max };
        let why = if i == 0 { "" } else { ny_why };
        let ispan = item.span();
        let ikey = format!("{dk}[{i}]");
        let rule = format!("{label} must be an integer in 0..={max}{why}");
        match item.get_ref() {
            DeValue::Integer(n) => {
                let value = i128::from_str_radix(n.as_str(), n.radix()).ok();
                match value.filter(|n| (0..=max).contains(n)) {
                    Some(n) => {
                        if let (Some(slot), Ok(n)) = (out.get_mut(i), u32::try_from(n)) {
                            *slot = n;
                        }
                    }
                    None => {
                        let msg = format!("{rule}, got {}", cx.excerpt(&ispan));
                        cx.push(Some(&ispan), Some(ikey), msg);
                        ok = false;
                    }
                }
            }
            other => {
                let msg = format!(
                    "wrong type: expected an integer, got {} `{}`; {rule}",
                    type_name(other),
                    cx.excerpt(&ispan)
                );
                cx.push(Some(&ispan), Some(ikey), msg);
                ok = false;
            }
        }
    }
    if ok { Got::Ok(out) } else { Got::Bad }
}

/// The expected length of an initial vector and why.
struct Expect {
    len: usize,
    why: String,
}

/// An `[initial]` vector.
fn vector(
    cx: &mut Cx<'_>,
    tab: &Tab<'_, '_>,
    n: Numeric,
    expect: Option<&Expect>,
) -> Got<Vec<f64>> {
    let (key, unit) = (n.key.name(), n.rule.unit);
    let Some(v) = tab.get(key) else {
        return Got::Absent;
    };
    let span = v.span();
    let dk = tab.key(key);
    let DeValue::Array(items) = v.get_ref() else {
        let len = expect.map_or_else(String::new, |e| format!(" of {} numbers", e.len));
        let msg = format!(
            "wrong type: expected an array{len} ({unit}), got {} `{}`",
            type_name(v.get_ref()),
            cx.excerpt(&span)
        );
        cx.push(Some(&span), Some(dk), msg);
        return Got::Bad;
    };
    let mut ok = true;
    if let Some(e) = expect
        && items.len() != e.len
    {
        let msg = format!(
            "must have exactly {} entries ({}), got {}",
            e.len,
            e.why,
            items.len()
        );
        cx.push(Some(&span), Some(dk.clone()), msg);
        ok = false;
    }
    let mut out = Vec::with_capacity(items.len());
    for (i, item) in items.iter().enumerate() {
        match check_number(cx, item, format!("{dk}[{i}]"), n.rule) {
            Some(x) => out.push(x),
            None => ok = false,
        }
    }
    if ok && expect.is_some() {
        Got::Ok(out)
    } else {
        Got::Bad
    }
}

fn parse_located(file: &str, text: &str) -> Result<Parsed, Vec<ModelError>> {
    let mut cx = Cx::new(file, text);
    let (root, syntax) = DeTable::parse_recoverable(text);
    if !syntax.is_empty() {
        for e in syntax.iter().take(MAX_SYNTAX_ERRORS) {
            let span = e.span();
            let message = match span
                .as_ref()
                .and_then(|s| duplicate_key(text, e.message(), s))
            {
                Some(named) => format!("TOML syntax error: {named}"),
                None => format!("TOML syntax error: {}", e.message()),
            };
            cx.push(span.as_ref(), None, message);
        }
        if syntax.len() > MAX_SYNTAX_ERRORS {
            let more = syntax.len() - MAX_SYNTAX_ERRORS;
            // Located at the first error not shown.
            let next = syntax.get(MAX_SYNTAX_ERRORS).and_then(|e| e.span());
            cx.push(
                Some(&next.unwrap_or(0..0)),
                None,
                format!("{more} further TOML syntax errors not shown"),
            );
        }
        return Err(cx.finish());
    }
    let root = Tab {
        path: String::new(),
        table: root.get_ref(),
        span: None,
    };
    match validate(&mut cx, &root) {
        Some(parsed) if cx.errors.is_empty() => Ok(parsed),
        None if cx.errors.is_empty() => {
            // Every path that yields no spec records an error; never return Err(vec![]).
            cx.push(None, None, "invalid model (no further detail)".to_owned());
            Err(cx.finish())
        }
        _ => Err(cx.finish()),
    }
}

/// A "duplicate key" syntax error reworded to name the dotted key and both lines. toml
/// gives the span of the second occurrence; the first is the earlier line of the same
/// table that assigns the same key.
fn duplicate_key(text: &str, message: &str, span: &Span) -> Option<String> {
    if !message.contains("duplicate key") {
        return None;
    }
    let raw = text.get(span.clone())?.trim();
    let key = raw
        .split('=')
        .next()?
        .trim()
        .trim_matches(|c| c == '"' || c == '\'' || c == '[' || c == ']');
    if key.is_empty() {
        return None;
    }
    let line_of = |off: usize| text.get(..off).map_or(0, |t| t.matches('\n').count()) + 1;
    let second = line_of(span.start);
    // The table the second occurrence is in: the last header line before it.
    let lines: Vec<&str> = text.lines().collect();
    let mut table = String::new();
    let mut start = 0;
    for (i, l) in lines.iter().enumerate().take(second.saturating_sub(1)) {
        let t = l.trim();
        if t.starts_with('[') {
            table = t.trim_matches(|c| c == '[' || c == ']').trim().to_owned();
            start = i;
        }
    }
    let assigns = |l: &str| {
        l.split('=').next().is_some_and(|k| {
            k.trim().trim_matches(|c| c == '"' || c == '\'') == key && l.contains('=')
        })
    };
    let first = lines
        .iter()
        .enumerate()
        .take(second.saturating_sub(1))
        .skip(start)
        .find(|(_, l)| assigns(l))
        .map(|(i, _)| i + 1);
    let dotted = if table.is_empty() {
        key.to_owned()
    } else {
        format!("{table}.{key}")
    };
    let place = if table.is_empty() {
        "at the top level".to_owned()
    } else {
        format!("in [{table}]")
    };
    Some(match first {
        Some(f) => format!(
            "duplicate key `{dotted}` {place}: first set on line {f}, again on line {second}; \
             a key may be given once, remove one of them"
        ),
        None => format!(
            "duplicate key `{dotted}` {place} (again on line {second}); a key may be given \
             once, remove one of them"
        ),
    })
}

/// Validate the whole document; returns the spec when every part could be read
/// (the caller also checks that no error was recorded).
fn validate(cx: &mut Cx<'_>, root: &Tab<'_, '_>) -> Option<Parsed> {
    check_keys(cx, root, &schema::children(""));

    // name
    let (name, name_location) = match root.get("name") {
        Some(v) => {
            let span = v.span();
            let loc = Some(cx.line_col(span.start));
            match v.get_ref() {
                DeValue::String(s) => match valid_name(s) {
                    Ok(()) => (Some(s.to_string()), loc),
                    Err(why) => {
                        let msg = format!("{why}, got {}", cx.excerpt(&span));
                        cx.push(Some(&span), Some("name".to_owned()), msg);
                        (None, loc)
                    }
                },
                other => {
                    let msg = format!(
                        "wrong type: expected a string, got {} `{}`; the name must match \
                         [a-z][a-z0-9_]* (it becomes a Rust module name)",
                        type_name(other),
                        cx.excerpt(&span)
                    );
                    cx.push(Some(&span), Some("name".to_owned()), msg);
                    (None, loc)
                }
            }
        }
        None => {
            let stem = Path::new(cx.file)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            match valid_name(&stem) {
                Ok(()) => (Some(stem), None),
                Err(why) => {
                    let msg = format!(
                        "not given, and the default (the file stem \"{stem}\") is not a valid \
                         name: it {why}; rename the file or add name = \"...\""
                    );
                    cx.push(None, Some("name".to_owned()), msg);
                    (None, None)
                }
            }
        }
    };

    // order
    let order_key = const { schema::key("order") };
    let order = match word(cx, root, order_key) {
        Got::Ok(i) => Order::ALL.get(i).copied(),
        Got::Bad => None,
        Got::Absent => {
            missing(
                cx,
                root,
                "order",
                &format!("must be one of {}", quoted_list(order_key.words())),
            );
            None
        }
    };

    // [hub]
    let hub_tab = match sub_table(cx, root, "hub") {
        Got::Ok(t) => Some(t),
        Got::Bad => None,
        Got::Absent => {
            cx.push(
                None,
                Some("hub".to_owned()),
                format!(
                    "missing required table [hub] (keys: {})",
                    schema::children("hub").join(", ")
                ),
            );
            None
        }
    };
    let hub = hub_tab.as_ref().and_then(|t| validate_hub(cx, t));
    let motion_kind = match hub.as_ref().map(|h| h.motion) {
        Some(Motion::SpinUp { .. }) => Some(MotionKind::SpinUp),
        Some(Motion::Free) => Some(MotionKind::Free),
        None => hub_tab.as_ref().and_then(|t| motion_kind_of(t)),
    };

    // [[panel]] or [plate] + [modes] + [initial]'s deformation keys
    let (plate, modes, initial, panels) = if root.get("panel").is_some() {
        let hub_radius = hub.as_ref().map(|h| h.radius);
        let panels = validate_panels(cx, root, order, motion_kind, hub_radius);
        let initial = panel_form_initial(cx, root, motion_kind);
        match (panels, initial) {
            (Some(p), Some(mut init)) => {
                let first = p[0].clone();
                init.stretch_x = first.initial.stretch_x;
                init.stretch_x_rate = first.initial.stretch_x_rate;
                init.stretch_y = first.initial.stretch_y;
                init.stretch_y_rate = first.initial.stretch_y_rate;
                init.transverse = first.initial.transverse;
                init.transverse_rate = first.initial.transverse_rate;
                (Some(first.plate), Some(first.modes), Some(init), Some(p))
            }
            _ => (None, None, None, None),
        }
    } else {
        // [plate]
        let plate = match sub_table(cx, root, "plate") {
            Got::Ok(t) => validate_plate(cx, &t),
            Got::Bad => None,
            Got::Absent => {
                cx.push(
                    None,
                    Some("plate".to_owned()),
                    format!(
                        "missing required table [plate] (keys: {})",
                        schema::children("plate").join(", ")
                    ),
                );
                None
            }
        };

        // [modes]
        let modes_tab = sub_table(cx, root, "modes");
        let (families, modes) = validate_modes(cx, &modes_tab);
        let modes = match (&modes_tab, modes) {
            (Got::Ok(t), Some(m)) => mode_limits(cx, t, m, order, motion_kind).then_some(m),
            (_, m) => m,
        };

        // [initial]
        let initial = match sub_table(cx, root, "initial") {
            Got::Ok(t) => validate_initial(cx, &t, families, motion_kind),
            Got::Absent => modes.map(zero_initial),
            Got::Bad => None,
        };
        (plate, modes, initial, Some(Vec::new()))
    };

    // [simulation]
    let simulation = match sub_table(cx, root, "simulation") {
        Got::Ok(t) => validate_simulation(cx, Some(&t)),
        Got::Absent => validate_simulation(cx, None),
        Got::Bad => None,
    };

    // [hub.torque], [damping]
    let torque = match hub_tab.as_ref() {
        Some(t) => validate_torque(cx, t, motion_kind),
        None => Some(None),
    };
    let damping = match sub_table(cx, root, "damping") {
        Got::Ok(t) => validate_damping(cx, Some(&t)),
        Got::Absent => validate_damping(cx, None),
        Got::Bad => None,
    };

    let parameters = match sub_table(cx, root, "parameters") {
        Got::Ok(t) if root.get("panel").is_some() => match panels.as_deref() {
            Some(p) => validate_parameters(cx, &t, None, p),
            None => None,
        },
        Got::Ok(t) => validate_parameters(cx, &t, Some((modes, motion_kind, order)), &[]),
        Got::Absent => Some(Vec::new()),
        Got::Bad => None,
    };

    let spec = ModelSpec {
        name: name?,
        order: order?,
        hub: hub?,
        plate: plate?,
        modes: modes?,
        initial: initial?,
        simulation: simulation?,
        torque: torque?,
        damping: damping?,
        parameters: parameters?,
        panels: panels?,
    };
    for panel in &spec.panels {
        let mut view = spec.clone();
        view.plate = panel.plate.clone();
        view.modes = panel.modes;
        view.hub.radius = panel.radius;
        view.panels.clear();
        if let Err(e) = check_derived(&view) {
            let key = match e.key.strip_prefix("plate.") {
                Some(k) => format!("panel.{}.{k}", panel.name),
                None => e.key,
            };
            let span = root.get("panel").map(|v| v.span());
            cx.push(span.as_ref(), Some(key), e.message);
        }
    }
    // Run-time parameters of panels need their equations and outputs generated as code
    // (the `[plate]` form is checked where its keys are read).
    if !spec.panels.is_empty()
        && !spec.parameters.is_empty()
        && let Some(msg) = spec.plan().refuses_runtime_parameters()
        && let Got::Ok(t) = sub_table(cx, root, "parameters")
    {
        let runtime = const { schema::key("parameters.runtime") }.name();
        let span = t.get(runtime).map(|v| v.span());
        cx.push(span.as_ref(), Some(t.key(runtime)), msg);
    }
    if let Err(e) = check_derived(&spec)
        && spec.panels.is_empty()
    {
        let span = root
            .get(e.key.split('.').next().unwrap_or(""))
            .map(|v| v.span());
        cx.push(span.as_ref(), Some(e.key), e.message);
    }
    Some(Parsed {
        spec,
        name_location,
    })
}

/// The dotted path of a schema key: in a constant, a path the schema lacks does not
/// compile.
const fn path(p: &str) -> &'static str {
    schema::key(p).path
}

/// A derived quantity of a spec that is not finite and representable.
#[derive(Clone, Debug, PartialEq)]
pub struct DerivedError {
    /// The dotted key whose value makes it so (the first of the keys it depends on).
    pub key: String,
    /// Which quantity, its value, and what it depends on.
    pub message: String,
}

/// Check that the quantities the derivation builds from the spec's values are finite,
/// non-zero where they divide, and far from overflow: the bending stiffness
/// D = E h³/12(1−ν²), the plate mass ρ a b, the hub-and-plate inertia, the largest modal
/// stiffness and ω² of each family present (beam eigenvalue bound (n + 1)π). Every spec
/// [`parse_model`] accepts passes; a hand-built [`ModelSpec`] may not.
///
/// # Errors
/// The first quantity out of range, naming the key that caused it.
pub fn check_derived(spec: &ModelSpec) -> Result<(), DerivedError> {
    // Values this far from overflow leave room for the products of the derivation
    // (squares of rates, integrals of products of mode functions, the energy).
    const HUGE: f64 = 1e150;
    const TINY: f64 = 1e-150;
    let p = &spec.plate;
    let (a, b, h) = (p.length, p.width, p.thickness);
    let m = spec.modes;
    let max_n = |c: [u32; 2], i: usize| {
        if family_len(c) == 0 {
            0.0
        } else {
            f64::from(c[i])
        }
    };
    let lx = std::f64::consts::PI
        * (1.0
            + max_n(m.transverse, 0)
                .max(max_n(m.stretch_x, 0))
                .max(max_n(m.stretch_y, 0)));
    let ly = std::f64::consts::PI
        * (1.0
            + max_n(m.transverse, 1)
                .max(max_n(m.stretch_x, 1))
                .max(max_n(m.stretch_y, 1)));
    let d = kanegen_core::plate::rigidity(p.youngs_modulus, h, p.poisson_ratio);
    let mass = p.areal_density * a * b;
    let arm = spec.hub.radius + a;
    let inertia = spec.hub.inertia + mass * arm * arm;
    let bend = d * ((lx / a).powi(2) + (ly / b).powi(2)).powi(2);
    let stretch = p.youngs_modulus * h * ((lx / a).powi(2) + (ly / b).powi(2));
    let (rate, rate_key) = match spec.hub.motion {
        Motion::SpinUp { steady_rate, .. } => (steady_rate, const { path("hub.steady_rate") }),
        Motion::Free => (spec.initial.omega.abs(), const { path("initial.omega") }),
    };
    let checks: [(&str, &str, f64, bool); 7] = [
        (
            const { path("plate.thickness") },
            "the bending stiffness D = E h^3/12(1-nu^2) (plate.thickness, plate.youngs_modulus, plate.poisson_ratio)",
            d,
            true,
        ),
        (
            const { path("plate.areal_density") },
            "the plate mass rho a b (plate.areal_density, plate.length, plate.width)",
            mass,
            true,
        ),
        (
            const { path("hub.inertia") },
            "the inertia J + rho a b (r0 + a)^2 (hub.inertia, hub.radius, plate.*)",
            inertia,
            false,
        ),
        (
            const { path("plate.length") },
            "the largest bending stiffness D k^4 a b (plate.length, plate.width, [modes])",
            bend * a * b,
            true,
        ),
        (
            const { path("plate.length") },
            "the largest omega^2 = D k^4 / rho of the bending modes (plate.*, [modes])",
            bend / p.areal_density,
            true,
        ),
        (
            const { path("plate.youngs_modulus") },
            "the largest omega^2 = E h k^2 / rho of the stretch modes (plate.*, [modes])",
            stretch / p.areal_density,
            true,
        ),
        (
            rate_key,
            "the centrifugal load rho a b (r0 + a) Omega^2 (hub rate, plate.*)",
            mass * arm * rate * rate,
            false,
        ),
    ];
    for (key, what, v, divides) in checks {
        let bad = !v.is_finite() || v.abs() > HUGE || (divides && v.abs() < TINY);
        if bad {
            return Err(DerivedError {
                key: key.to_owned(),
                message: format!(
                    "{what} is {v:e}, outside the representable range {TINY:e}..{HUGE:e} \
                     the derivation needs; choose values within README \"Limits\""
                ),
            });
        }
    }
    Ok(())
}

/// The motion named in `[hub]`, without recording errors.
fn motion_kind_of(tab: &Tab<'_, '_>) -> Option<MotionKind> {
    match tab.get("motion").map(|v| v.get_ref().as_str()) {
        Some(Some("spin_up")) => Some(MotionKind::SpinUp),
        Some(Some("free")) => Some(MotionKind::Free),
        _ => None,
    }
}

fn validate_hub(cx: &mut Cx<'_>, tab: &Tab<'_, '_>) -> Option<Hub> {
    let motion_key = const { schema::key("hub.motion") };
    let kind = match word(cx, tab, motion_key) {
        Got::Ok(0) => Some(MotionKind::SpinUp),
        Got::Ok(_) => Some(MotionKind::Free),
        Got::Bad => None,
        Got::Absent => {
            missing(
                cx,
                tab,
                "motion",
                &format!(
                    "must be one of {}{}",
                    quoted_list(motion_key.words()),
                    explain(motion_key)
                ),
            );
            None
        }
    };
    let inertia = read_number(cx, Some(tab), const { numeric("hub.inertia") });
    let radius = read_number(cx, Some(tab), const { numeric("hub.radius") });
    let rate = const { numeric("hub.steady_rate") };
    let ramp = const { numeric("hub.ramp_time") };
    let motion = match kind {
        Some(MotionKind::SpinUp) => {
            let steady_rate = read_number(cx, Some(tab), rate);
            let ramp_time = read_number(cx, Some(tab), ramp);
            Some(Motion::SpinUp {
                steady_rate: steady_rate?,
                ramp_time: ramp_time?,
            })
        }
        Some(MotionKind::Free) => {
            for key in [rate.key.name(), ramp.key.name()] {
                if let Some(v) = tab.get(key) {
                    let span = v.span();
                    cx.push(
                        Some(&span),
                        Some(tab.key(key)),
                        "only for motion = \"spin_up\" (the prescribed spin-up law); \
                         remove it for motion = \"free\""
                            .to_owned(),
                    );
                }
            }
            Some(Motion::Free)
        }
        None => {
            // Motion unknown: still check what is there.
            let _ = number(cx, tab, rate);
            let _ = number(cx, tab, ramp);
            None
        }
    };
    Some(Hub {
        motion: motion?,
        inertia: inertia?,
        radius: radius?,
    })
}

/// The keys a `[[panel]]` table accepts: `name`, the `[plate]` keys, then the panel's own.
fn panel_keys() -> Vec<&'static str> {
    let mut keys = vec!["name"];
    keys.extend(schema::children("plate"));
    keys.extend([
        "mount_angle",
        "radius",
        "modes",
        "tip_mass",
        "initial",
        "damping",
    ]);
    keys
}

/// A sub-table `key` of `parent` whose allowed keys are `allowed`.
fn child_table<'a, 'i>(
    cx: &mut Cx<'_>,
    parent: &Tab<'a, 'i>,
    key: &str,
    allowed: &[&str],
) -> Got<Tab<'a, 'i>> {
    let Some(v) = parent.get(key) else {
        return Got::Absent;
    };
    let span = v.span();
    match v.get_ref() {
        DeValue::Table(t) => {
            let tab = Tab {
                path: parent.key(key),
                table: t,
                span: Some(span),
            };
            check_keys(cx, &tab, allowed);
            Got::Ok(tab)
        }
        other => {
            let msg = format!(
                "wrong type: expected a table [{}] (keys: {}), got {}",
                parent.key(key),
                allowed.join(", "),
                type_name(other)
            );
            cx.push(Some(&span), Some(parent.key(key)), msg);
            Got::Bad
        }
    }
}

/// `[[panel]]`: every panel's name, plate, modes, radius, mount angle, tip mass and initial
/// deformation (docs/physics.md §10b); `None` when any is invalid (errors recorded).
fn validate_panels(
    cx: &mut Cx<'_>,
    root: &Tab<'_, '_>,
    order: Option<Order>,
    motion: Option<MotionKind>,
    hub_radius: Option<f64>,
) -> Option<Vec<Panel>> {
    let v = root.get("panel")?;
    let span = v.span();
    let mut ok = true;
    for key in ["plate", "modes"] {
        if let Some(other) = root.get(key) {
            let msg = format!(
                "[{key}] together with [[panel]]: a model has either one [plate] with [modes] \
                 or [[panel]] tables, each with its plate keys and [panel.modes]; move it into \
                 a [[panel]]"
            );
            cx.push(Some(&other.span()), Some(key.to_owned()), msg);
            ok = false;
        }
    }
    let DeValue::Array(items) = v.get_ref() else {
        let msg = format!(
            "wrong type: expected an array of tables [[panel]] (keys: {}), got {}",
            panel_keys().join(", "),
            type_name(v.get_ref())
        );
        cx.push(Some(&span), Some("panel".to_owned()), msg);
        return None;
    };
    if items.is_empty() || items.len() > MAX_PANELS {
        let msg = format!(
            "{} [[panel]] tables; a model has 1 to {MAX_PANELS}",
            items.len()
        );
        cx.push(Some(&span), Some("panel".to_owned()), msg);
        return None;
    }
    let mut panels = Vec::new();
    let mut names: Vec<(String, Span)> = Vec::new();
    for (i, item) in items.iter().enumerate() {
        let ispan = item.span();
        let DeValue::Table(t) = item.get_ref() else {
            let msg = format!(
                "wrong type: expected a table [[panel]], got {}",
                type_name(item.get_ref())
            );
            cx.push(Some(&ispan), Some(format!("panel[{i}]")), msg);
            ok = false;
            continue;
        };
        // Messages name the panel by its name once it is known to be valid.
        let name = match t.get("name").map(|n| (n.get_ref(), n.span())) {
            Some((DeValue::String(s), nspan)) => match valid_name(s) {
                Ok(()) if s.len() <= MAX_PANEL_NAME_LEN => Some((s.to_string(), nspan)),
                Ok(()) => {
                    let msg = format!(
                        "at most {MAX_PANEL_NAME_LEN} characters, got {}",
                        cx.excerpt(&nspan)
                    );
                    cx.push(Some(&nspan), Some(format!("panel[{i}].name")), msg);
                    None
                }
                Err(why) => {
                    let msg = format!("{why}, got {}", cx.excerpt(&nspan));
                    cx.push(Some(&nspan), Some(format!("panel[{i}].name")), msg);
                    None
                }
            },
            Some((other, nspan)) => {
                let msg = format!(
                    "wrong type: expected a string, got {} `{}`",
                    type_name(other),
                    cx.excerpt(&nspan)
                );
                cx.push(Some(&nspan), Some(format!("panel[{i}].name")), msg);
                None
            }
            None => {
                let msg = "missing required key name: each [[panel]] has a name (its CSV \
                           column tip_<name>, its coordinates q_<name>_...)"
                    .to_owned();
                cx.push(Some(&ispan), Some(format!("panel[{i}].name")), msg);
                None
            }
        };
        let path = match &name {
            Some((n, nspan)) => {
                if let Some((_, first)) = names.iter().find(|(m, _)| m == n) {
                    let (line, _) = cx.line_col(first.start);
                    let msg = format!("panel name `{n}` is used twice (first on line {line})");
                    cx.push(Some(nspan), Some(format!("panel[{i}].name")), msg);
                    ok = false;
                }
                names.push((n.clone(), nspan.clone()));
                format!("panel.{n}")
            }
            None => {
                ok = false;
                format!("panel[{i}]")
            }
        };
        let tab = Tab {
            path,
            table: t,
            span: Some(ispan),
        };
        check_keys(cx, &tab, &panel_keys());
        let plate = validate_plate(cx, &tab);
        let mount_angle = read_number(cx, Some(&tab), const { numeric("panel.mount_angle") });
        let radius = match number(cx, &tab, const { numeric("panel.radius") }) {
            Got::Ok(r) => Some(r),
            Got::Absent => hub_radius,
            Got::Bad => None,
        };
        let modes_keys = schema::children("modes");
        let modes_tab = child_table(cx, &tab, "modes", &modes_keys);
        let (families, modes) = match &modes_tab {
            Got::Absent => {
                let msg = format!(
                    "missing table [panel.modes] of {}: at least one mode family is required \
                     (transverse, stretch_x or stretch_y = [nx, ny] with nx > 0 and ny > 0)",
                    tab.key("modes").trim_end_matches(".modes")
                );
                cx.push(tab.span.as_ref(), Some(tab.key("modes")), msg);
                (None, None)
            }
            other => {
                let (f, m) = validate_modes(cx, other);
                let m = match (other, m) {
                    (Got::Ok(t), Some(m)) => mode_limits(cx, t, m, order, motion).then_some(m),
                    (_, m) => m,
                };
                (Some(f), m)
            }
        };
        let deformation: Vec<&str> = schema::children("initial")
            .into_iter()
            .filter(|k| !matches!(*k, "omega" | "theta"))
            .collect();
        let initial = match (child_table(cx, &tab, "initial", &deformation), families) {
            (Got::Ok(t), Some(f)) => validate_initial(cx, &t, f, motion),
            (Got::Absent, _) => modes.map(zero_initial),
            _ => None,
        };
        let tip_mass = match (
            child_table(cx, &tab, "tip_mass", &schema::children("panel.tip_mass")),
            &plate,
        ) {
            (Got::Absent, _) => Some(None),
            (Got::Ok(t), Some(p)) => validate_tip_mass(cx, &t, p).map(Some),
            _ => None,
        };
        let damping = match child_table(cx, &tab, "damping", &schema::children("damping")) {
            Got::Absent => Some(None),
            Got::Ok(t) => validate_damping(cx, Some(&t)).map(Some),
            Got::Bad => None,
        };
        let panel = (|| {
            Some(Panel {
                name: name?.0,
                plate: plate?,
                modes: modes?,
                radius: radius?,
                mount_angle: mount_angle?,
                tip_mass: tip_mass?,
                initial: initial?,
                damping: damping?,
            })
        })();
        match panel {
            Some(p) => panels.push(p),
            None => ok = false,
        }
    }
    let hub = usize::from(motion == Some(MotionKind::Free));
    let dof = panels.iter().map(Panel::dof).sum::<usize>() + hub;
    if ok && dof > limits::MAX_DOF as usize {
        let msg = format!(
            "{dof} degrees of freedom in total (every panel's modes{}); at most {}, which \
             generate in <= 60 s and 4 GB on a 2-core machine (see README \"Limits\")",
            if hub == 1 { " and the hub angle" } else { "" },
            limits::MAX_DOF
        );
        cx.push(Some(&span), Some("panel".to_owned()), msg);
        ok = false;
    }
    let most = crate::plan::TABLE_DRIVEN_MIN_DOF - 1;
    if ok && dof > most {
        let msg = format!(
            "{dof} degrees of freedom in total; a model with [[panel]] tables has at most \
             {most} (from {} a prescribed zero- or first-order model takes table-driven \
             equations, which are those of one [plate])",
            most + 1
        );
        cx.push(Some(&span), Some("panel".to_owned()), msg);
        ok = false;
    }
    ok.then_some(panels)
}

/// `[panel.tip_mass]`: a positive mass at a point of the plate (default its tip).
fn validate_tip_mass(cx: &mut Cx<'_>, tab: &Tab<'_, '_>, plate: &Plate) -> Option<TipMass> {
    let mass = read_number(cx, Some(tab), const { numeric("panel.tip_mass.mass") });
    let n = const { numeric("panel.tip_mass.position") };
    let expect = Expect {
        len: 2,
        why: "[x, y] on the plate".to_owned(),
    };
    let position = match vector(cx, tab, n, Some(&expect)) {
        Got::Ok(v) => {
            let (x, y) = (v[0], v[1]);
            if x > plate.length || y > plate.width {
                let span = tab.get("position").map(|v| v.span());
                let msg = format!(
                    "[{x}, {y}] is off the plate: 0 <= x <= length ({}) and 0 <= y <= width \
                     ({})",
                    plate.length, plate.width
                );
                cx.push(span.as_ref(), Some(tab.key("position")), msg);
                None
            } else {
                Some([x, y])
            }
        }
        Got::Absent => Some([plate.length, 0.5 * plate.width]),
        Got::Bad => None,
    };
    Some(TipMass {
        mass: mass?,
        position: position?,
    })
}

/// `[initial]` of a model with `[[panel]]` tables: the hub's keys only (each panel's
/// deformation is in its `[panel.initial]`).
fn panel_form_initial(
    cx: &mut Cx<'_>,
    root: &Tab<'_, '_>,
    motion: Option<MotionKind>,
) -> Option<Initial> {
    let none = Families {
        stretch_x: Some([0, 0]),
        stretch_y: Some([0, 0]),
        transverse: Some([0, 0]),
        transverse_family: Some(TransverseFamily::Beam),
    };
    match sub_table(cx, root, "initial") {
        Got::Ok(t) => {
            let mut clean = true;
            for (k, _) in t.table.iter() {
                let name: &str = k.get_ref();
                if !matches!(name, "omega" | "theta") && schema::children("initial").contains(&name)
                {
                    let msg = format!(
                        "with [[panel]] tables each panel's initial deformation is in its \
                         [panel.initial]; [initial] keeps the hub's omega and theta only, so \
                         move {name} there"
                    );
                    cx.push(Some(&k.span()), Some(t.key(name)), msg);
                    clean = false;
                }
            }
            if clean {
                validate_initial(cx, &t, none, motion)
            } else {
                None
            }
        }
        Got::Absent => none.modes().map(zero_initial),
        Got::Bad => None,
    }
}

fn validate_plate(cx: &mut Cx<'_>, tab: &Tab<'_, '_>) -> Option<Plate> {
    let mut get = |n: Numeric| read_number(cx, Some(tab), n);
    let length = get(const { numeric("plate.length") });
    let width = get(const { numeric("plate.width") });
    let thickness = get(const { numeric("plate.thickness") });
    let youngs_modulus = get(const { numeric("plate.youngs_modulus") });
    let poisson_ratio = get(const { numeric("plate.poisson_ratio") });
    let areal_density = get(const { numeric("plate.areal_density") });
    Some(Plate {
        length: length?,
        width: width?,
        thickness: thickness?,
        youngs_modulus: youngs_modulus?,
        poisson_ratio: poisson_ratio?,
        areal_density: areal_density?,
    })
}

/// Counts of each family (None where invalid), in docs/physics.md order.
#[derive(Clone, Copy)]
struct Families {
    stretch_x: Option<[u32; 2]>,
    stretch_y: Option<[u32; 2]>,
    transverse: Option<[u32; 2]>,
    transverse_family: Option<TransverseFamily>,
}

impl Families {
    fn modes(self) -> Option<Modes> {
        Some(Modes {
            transverse: self.transverse?,
            stretch_x: self.stretch_x?,
            stretch_y: self.stretch_y?,
            transverse_family: self.transverse_family?,
        })
    }
}

/// `[modes] transverse_family`: one of [`TransverseFamily::NAMES`], default `"beam"`.
fn transverse_family(cx: &mut Cx<'_>, tab: &Tab<'_, '_>) -> Option<TransverseFamily> {
    let k = const { schema::key("modes.transverse_family") };
    match word(cx, tab, k) {
        Got::Ok(i) => TransverseFamily::ALL.get(i).copied(),
        Got::Absent => default_word(k).and_then(|i| TransverseFamily::ALL.get(i).copied()),
        Got::Bad => None,
    }
}

/// Validate `[modes]`; returns the per-family counts and the full [`Modes`] when valid.
fn validate_modes(cx: &mut Cx<'_>, tab: &Got<Tab<'_, '_>>) -> (Families, Option<Modes>) {
    let tab = match tab {
        Got::Bad => {
            let unknown = Families {
                stretch_x: None,
                stretch_y: None,
                transverse: None,
                transverse_family: None,
            };
            return (unknown, None);
        }
        Got::Absent => {
            cx.push(
                None,
                Some("modes".to_owned()),
                "missing table [modes]: at least one mode family is required (transverse, \
                 stretch_x or stretch_y = [nx, ny] with nx > 0 and ny > 0)"
                    .to_owned(),
            );
            let absent = Families {
                stretch_x: Some([0, 0]),
                stretch_y: Some([0, 0]),
                transverse: Some([0, 0]),
                transverse_family: Some(TransverseFamily::Beam),
            };
            return (absent, None);
        }
        Got::Ok(t) => t,
    };
    let mut get = |k: &Key| match counts(cx, tab, k) {
        Got::Ok(c) => Some(c),
        Got::Absent => match k.omitted {
            Omitted::Counts(c) => Some(c),
            _ => None,
        },
        Got::Bad => None,
    };
    let families = Families {
        transverse: get(const { schema::key("modes.transverse") }),
        stretch_x: get(const { schema::key("modes.stretch_x") }),
        stretch_y: get(const { schema::key("modes.stretch_y") }),
        transverse_family: transverse_family(cx, tab),
    };
    let Some(modes) = families.modes() else {
        return (families, None);
    };
    if [modes.transverse, modes.stretch_x, modes.stretch_y]
        .iter()
        .all(|c| family_len(*c) == 0)
    {
        let span = tab.span.clone();
        cx.push(
            span.as_ref(),
            Some("modes".to_owned()),
            "every mode family is absent: at least one of transverse, stretch_x, stretch_y \
             must be [nx, ny] with nx > 0 and ny > 0"
                .to_owned(),
        );
        return (families, None);
    }
    (families, Some(modes))
}

/// The measured limits of the generator on the mode counts (README "Limits"); records an
/// error and returns false when a count or the total is beyond them.
fn mode_limits(
    cx: &mut Cx<'_>,
    tab: &Tab<'_, '_>,
    m: Modes,
    order: Option<Order>,
    motion: Option<MotionKind>,
) -> bool {
    let why = "which generate in <= 60 s and 4 GB on a 2-core machine (see README \"Limits\")";
    let max_transverse = match order {
        Some(Order::Full) => limits::MAX_TRANSVERSE_FULL,
        Some(Order::Nonlinear) => limits::MAX_TRANSVERSE_NONLINEAR,
        _ => limits::MAX_TRANSVERSE,
    };
    let order_name = match order {
        Some(o) if o.is_nonlinear_in_state() => format!(" at order \"{o}\""),
        _ => String::new(),
    };
    let mut ok = true;
    for (key, c, max, what) in [
        ("transverse", m.transverse, max_transverse, "transverse"),
        ("stretch_x", m.stretch_x, limits::MAX_STRETCH, "stretch_x"),
        ("stretch_y", m.stretch_y, limits::MAX_STRETCH, "stretch_y"),
    ] {
        let n = family_len(c);
        if n > max as usize {
            let span = tab.get(key).map(|v| v.span());
            let why = if key == "transverse" && order == Some(Order::Nonlinear) {
                "the most whose energy and momentum this order derives symbolically (see \
                 docs/limits.md)"
            } else {
                why
            };
            let msg = format!(
                "[{}, {}] is {n} {what} modes; at most {max}{order_name}, {why}",
                c[0], c[1]
            );
            cx.push(span.as_ref(), Some(tab.key(key)), msg);
            ok = false;
        }
    }
    let hub = usize::from(motion == Some(MotionKind::Free));
    let dof = family_len(m.transverse) + family_len(m.stretch_x) + family_len(m.stretch_y) + hub;
    if ok && dof > limits::MAX_DOF as usize {
        let span = tab.span.clone();
        let msg = format!(
            "{dof} degrees of freedom in total (modes{}); at most {}, {why}",
            if hub == 1 { " and the hub angle" } else { "" },
            limits::MAX_DOF
        );
        cx.push(span.as_ref(), Some("modes".to_owned()), msg);
        ok = false;
    }
    ok
}

/// Number of modes of a family (0 when absent).
fn family_len(c: [u32; 2]) -> usize {
    if c[0] == 0 || c[1] == 0 {
        0
    } else {
        // Counts are ≤ 200, so this cannot overflow.
        (c[0] as usize) * (c[1] as usize)
    }
}

/// No `[initial]`: every key's default (zeros, the schema's).
fn zero_initial(m: Modes) -> Initial {
    let z = |c: [u32; 2]| vec![0.0; family_len(c)];
    Initial {
        omega: const { schema::default_number("initial.omega") },
        theta: const { schema::default_number("initial.theta") },
        stretch_x: z(m.stretch_x),
        stretch_x_rate: z(m.stretch_x),
        stretch_y: z(m.stretch_y),
        stretch_y_rate: z(m.stretch_y),
        transverse: z(m.transverse),
        transverse_rate: z(m.transverse),
    }
}

fn validate_initial(
    cx: &mut Cx<'_>,
    tab: &Tab<'_, '_>,
    families: Families,
    motion: Option<MotionKind>,
) -> Option<Initial> {
    let mut hub_value = |n: Numeric| -> Option<f64> {
        let key = n.key.name();
        match number(cx, tab, n) {
            Got::Absent => match n.key.omitted {
                Omitted::Number(x) => Some(x),
                _ => None,
            },
            Got::Bad => None,
            Got::Ok(x) => {
                if motion == Some(MotionKind::SpinUp) {
                    if let Some(v) = tab.get(key) {
                        let span = v.span();
                        cx.push(
                            Some(&span),
                            Some(tab.key(key)),
                            "only for motion = \"free\": a spin_up hub starts at rest and \
                             follows the prescribed law (eq. 31); remove it"
                                .to_owned(),
                        );
                    }
                    None
                } else {
                    Some(x)
                }
            }
        }
    };
    let omega = hub_value(const { numeric("initial.omega") });
    let theta = hub_value(const { numeric("initial.theta") });

    let list = [
        (
            "stretch_x",
            families.stretch_x,
            const {
                [
                    numeric("initial.stretch_x"),
                    numeric("initial.stretch_x_rate"),
                ]
            },
        ),
        (
            "stretch_y",
            families.stretch_y,
            const {
                [
                    numeric("initial.stretch_y"),
                    numeric("initial.stretch_y_rate"),
                ]
            },
        ),
        (
            "transverse",
            families.transverse,
            const {
                [
                    numeric("initial.transverse"),
                    numeric("initial.transverse_rate"),
                ]
            },
        ),
    ];
    let mut vectors: Vec<Option<Vec<f64>>> = Vec::with_capacity(6);
    for (family, count, keys) in list {
        let expect = count.map(|c| {
            let len = family_len(c);
            let why = if len == 0 {
                format!(
                    "the {family} family is absent ([modes] {family} = [{}, {}]); leave it out",
                    c[0], c[1]
                )
            } else {
                format!(
                    "one per {family} mode: nx*ny = {}*{} from [modes] {family}",
                    c[0], c[1]
                )
            };
            Expect { len, why }
        });
        for n in keys {
            let v = match vector(cx, tab, n, expect.as_ref()) {
                Got::Ok(v) => Some(v),
                Got::Absent => expect.as_ref().map(|e| vec![0.0; e.len]),
                Got::Bad => None,
            };
            vectors.push(v);
        }
    }
    let mut it = vectors.into_iter();
    let mut next = || it.next().flatten();
    let stretch_x = next();
    let stretch_x_rate = next();
    let stretch_y = next();
    let stretch_y_rate = next();
    let transverse = next();
    let transverse_rate = next();
    Some(Initial {
        omega: omega?,
        theta: theta?,
        stretch_x: stretch_x?,
        stretch_x_rate: stretch_x_rate?,
        stretch_y: stretch_y?,
        stretch_y_rate: stretch_y_rate?,
        transverse: transverse?,
        transverse_rate: transverse_rate?,
    })
}

fn validate_simulation(cx: &mut Cx<'_>, tab: Option<&Tab<'_, '_>>) -> Option<Simulation> {
    let t_end = read_number(cx, tab, const { numeric("simulation.t_end") });
    let step = read_number(cx, tab, const { numeric("simulation.step") });
    let rtol = read_number(cx, tab, const { numeric("simulation.rtol") });
    let atol = read_number(cx, tab, const { numeric("simulation.atol") });
    let method = const { schema::key("simulation.integrator") };
    let integrator = match tab.map(|t| word(cx, t, method)) {
        None | Some(Got::Absent) => default_word(method),
        Some(Got::Ok(i)) => Some(i),
        Some(Got::Bad) => None,
    };
    Some(Simulation {
        t_end: t_end?,
        integrator: *Method::ALL.get(integrator?)?,
        step: step?,
        rtol: rtol?,
        atol: atol?,
    })
}

/// `[hub.torque]`: `Some(None)` when absent, `None` when invalid (errors recorded).
fn validate_torque(
    cx: &mut Cx<'_>,
    hub: &Tab<'_, '_>,
    motion: Option<MotionKind>,
) -> Option<Option<TorqueLaw>> {
    let Some(v) = hub.get("torque") else {
        return Some(None);
    };
    let span = v.span();
    let torque_keys = schema::children("hub.torque");
    let DeValue::Table(t) = v.get_ref() else {
        let msg = format!(
            "wrong type: expected a table [hub.torque] (keys: {}), got {}",
            torque_keys.join(", "),
            type_name(v.get_ref())
        );
        cx.push(Some(&span), Some("hub.torque".to_owned()), msg);
        return None;
    };
    let tab = Tab {
        path: "hub.torque".to_owned(),
        table: t,
        span: Some(span.clone()),
    };
    check_keys(cx, &tab, &torque_keys);
    if motion == Some(MotionKind::SpinUp) {
        cx.push(
            Some(&span),
            Some("hub.torque".to_owned()),
            "a torque law needs motion = \"free\"; a prescribed hub's torque is an output \
             (the `torque` column of `kanegen simulate`), remove [hub.torque]"
                .to_owned(),
        );
        return None;
    }
    let law_key = const { schema::key("hub.torque.law") };
    let law = match word(cx, &tab, law_key) {
        Got::Ok(i) => i,
        Got::Bad => return None,
        Got::Absent => {
            missing(
                cx,
                &tab,
                "law",
                &format!(
                    "must be one of {}{}",
                    quoted_list(law_key.words()),
                    explain(law_key)
                ),
            );
            return None;
        }
    };
    let law_name = law_key.words().get(law).copied().unwrap_or_default();
    let keys_of_law: Vec<&str> = schema::KEYS
        .iter()
        .filter(|k| k.when == When::Law(law_name))
        .map(|k| k.name())
        .collect();
    for (k, _) in t.iter() {
        let name: &str = k.get_ref();
        if name != law_key.name() && torque_keys.contains(&name) && !keys_of_law.contains(&name) {
            let msg = format!(
                "not a key of law = \"{law_name}\" (its keys: {})",
                keys_of_law.join(", ")
            );
            cx.push(Some(&k.span()), Some(tab.key(name)), msg);
        }
    }
    match law {
        0 => {
            let magnitude = read_number(cx, Some(&tab), const { numeric("hub.torque.magnitude") });
            let switch_time =
                read_number(cx, Some(&tab), const { numeric("hub.torque.switch_time") });
            Some(Some(TorqueLaw::BangBang {
                magnitude: magnitude?,
                switch_time: switch_time?,
            }))
        }
        1 => {
            let times = torque_list(cx, &tab, const { numeric("hub.torque.times") });
            let values = torque_list(cx, &tab, const { numeric("hub.torque.values") });
            let (times, values) = (times?, values?);
            let mut ok = true;
            if times.len() < 2 {
                let span = tab.get("times").map(|v| v.span());
                cx.push(
                    span.as_ref(),
                    Some(tab.key("times")),
                    format!("must have at least 2 entries, got {}", times.len()),
                );
                ok = false;
            }
            if let Some(i) = (1..times.len()).find(|&i| times[i] <= times[i - 1]) {
                let span = tab.get("times").map(|v| v.span());
                cx.push(
                    span.as_ref(),
                    Some(tab.key("times")),
                    format!(
                        "must be strictly increasing, but times[{i}] = {} follows times[{}] = {}",
                        times[i],
                        i - 1,
                        times[i - 1]
                    ),
                );
                ok = false;
            }
            if values.len() != times.len() {
                let span = tab.get("values").map(|v| v.span());
                cx.push(
                    span.as_ref(),
                    Some(tab.key("values")),
                    format!(
                        "must have as many entries as times ({}), got {}",
                        times.len(),
                        values.len()
                    ),
                );
                ok = false;
            }
            ok.then(|| {
                Some(TorqueLaw::Table {
                    times: times.into(),
                    values: values.into(),
                })
            })
        }
        _ => {
            let target_angle =
                read_number(cx, Some(&tab), const { numeric("hub.torque.target_angle") });
            let stiffness = read_number(cx, Some(&tab), const { numeric("hub.torque.stiffness") });
            let damping = read_number(cx, Some(&tab), const { numeric("hub.torque.damping") });
            Some(Some(TorqueLaw::Pd {
                target_angle: target_angle?,
                stiffness: stiffness?,
                damping: damping?,
            }))
        }
    }
}

/// A required list of finite numbers of `[hub.torque]`.
fn torque_list(cx: &mut Cx<'_>, tab: &Tab<'_, '_>, n: Numeric) -> Option<Vec<f64>> {
    let (key, unit) = (n.key.name(), n.rule.unit);
    let Some(v) = tab.get(key) else {
        missing(cx, tab, key, &format!("an array of numbers ({unit})"));
        return None;
    };
    let span = v.span();
    let DeValue::Array(items) = v.get_ref() else {
        let msg = format!(
            "wrong type: expected an array of numbers ({unit}), got {} `{}`",
            type_name(v.get_ref()),
            cx.excerpt(&span)
        );
        cx.push(Some(&span), Some(tab.key(key)), msg);
        return None;
    };
    let mut out = Vec::with_capacity(items.len());
    let mut ok = true;
    for (i, item) in items.iter().enumerate() {
        match check_number(cx, item, format!("{}[{i}]", tab.key(key)), n.rule) {
            Some(x) => out.push(x),
            None => ok = false,
        }
    }
    ok.then_some(out)
}

fn validate_damping(cx: &mut Cx<'_>, tab: Option<&Tab<'_, '_>>) -> Option<Damping> {
    let alpha = read_number(cx, tab, const { numeric("damping.mass_proportional") });
    let beta = read_number(cx, tab, const { numeric("damping.stiffness_proportional") });
    Some(Damping {
        mass_proportional: alpha?,
        stiffness_proportional: beta?,
    })
}

/// `[parameters] runtime = ["plate.youngs_modulus", …]`: each entry a run-time key,
/// listed once; refused for table-driven models (many transverse modes or degrees of
/// freedom), whose tables hold numbers. `[parameters]`: the keys of `runtime`. `plate_form` carries the `[plate]` form's mode
/// counts, motion and order (for the plan's refusal of table-driven models; a model of
/// `[[panel]]` tables is checked once its spec is whole) and `None` for a model of the
/// `panels`.
fn validate_parameters(
    cx: &mut Cx<'_>,
    tab: &Tab<'_, '_>,
    plate_form: Option<(Option<Modes>, Option<MotionKind>, Option<Order>)>,
    panels: &[Panel],
) -> Option<Vec<RuntimeKey>> {
    let runtime = const { schema::key("parameters.runtime") }.name();
    let key = tab.key(runtime);
    let names: Vec<String> = if plate_form.is_some() {
        Parameter::NAMES.iter().map(|&n| n.to_owned()).collect()
    } else {
        Parameter::ALL
            .iter()
            .filter(|p| !p.is_panel_only())
            .map(|p| p.as_str().to_owned())
            .chain(
                Parameter::PANEL
                    .iter()
                    .map(|p| format!("panel.<name>.{}", p.panel_key())),
            )
            .collect()
    };
    let allowed = quoted_list(&names.iter().map(String::as_str).collect::<Vec<_>>());
    let Some(v) = tab.get(runtime) else {
        return Some(Vec::new());
    };
    let span = v.span();
    let DeValue::Array(items) = v.get_ref() else {
        let msg = format!(
            "wrong type: expected an array of keys, got {} `{}`; allowed keys: {allowed}",
            type_name(v.get_ref()),
            cx.excerpt(&span)
        );
        cx.push(Some(&span), Some(key), msg);
        return None;
    };
    let mut out = Vec::new();
    let mut ok = true;
    for (i, item) in items.iter().enumerate() {
        let ispan = item.span();
        let ikey = format!("{key}[{i}]");
        let DeValue::String(s) = item.get_ref() else {
            let msg = format!(
                "wrong type: expected a key as a string, got {} `{}`; allowed keys: {allowed}",
                type_name(item.get_ref()),
                cx.excerpt(&ispan)
            );
            cx.push(Some(&ispan), Some(ikey), msg);
            ok = false;
            continue;
        };
        match runtime_key(s, plate_form.is_some(), panels) {
            Ok(k) if out.contains(&k) => {
                let msg = format!("`{s}` is listed twice; list each key once");
                cx.push(Some(&ispan), Some(ikey), msg);
                ok = false;
            }
            Ok(k) => out.push(k),
            Err(why) => {
                let what = if schema::kind_of(s) == Some(schema::Kind::Input) {
                    " (it is an input of the equations, always settable with --set: do not list it)"
                        .to_owned()
                } else {
                    why.map(|w| format!(": {w}")).unwrap_or_default()
                };
                let msg =
                    format!("unknown run-time parameter `{s}`{what}; allowed keys: {allowed}");
                cx.push(Some(&ispan), Some(ikey), msg);
                ok = false;
            }
        }
    }
    if !out.is_empty()
        && let Some((Some(m), motion, Some(order))) = plate_form
    {
        let plan = crate::plan::Plan::new(crate::plan::Shape {
            dof: family_len(m.transverse)
                + family_len(m.stretch_x)
                + family_len(m.stretch_y)
                + usize::from(motion == Some(MotionKind::Free)),
            transverse: m.transverse,
            order,
            free_hub: motion == Some(MotionKind::Free),
            runtime_parameters: true,
        });
        if let Some(msg) = plan.refuses_runtime_parameters() {
            cx.push(Some(&span), Some(key), msg);
            ok = false;
        }
    }
    ok.then_some(out)
}

/// The run-time key spelt `s` in a model of the `[plate]` form (`plate_form`) or of the
/// `panels`; `Err(Some(why))` when the spelling names a key this model cannot list,
/// `Err(None)` when it names none.
fn runtime_key(s: &str, plate_form: bool, panels: &[Panel]) -> Result<RuntimeKey, Option<String>> {
    let Some((panel, parameter)) = Parameter::parse_runtime_key(s) else {
        return Err(s.strip_prefix("panel.").map(|_| {
            format!(
                "a panel's run-time keys are panel.<name>.<key> with <key> one of {}",
                Parameter::PANEL
                    .iter()
                    .map(|p| p.panel_key())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        }));
    };
    let names = || {
        panels
            .iter()
            .map(|p| p.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    match (panel, plate_form) {
        (None, true) => Ok(RuntimeKey::global(parameter)),
        (Some(_), true) => Err(Some(
            "this model has no [[panel]] tables (its plate is [plate]: list `plate.<key>`, \
             and `hub.radius` for its r0)"
                .to_owned(),
        )),
        (None, false) if parameter.is_panel_only() => Err(Some(format!(
            "this model's plates are [[panel]] tables, each with its own values: list \
             `panel.<name>.{}` (panels: {})",
            parameter.panel_key(),
            names()
        ))),
        (None, false)
            if parameter != Parameter::HubInertia && panels.iter().all(|p| p.damping.is_some()) =>
        {
            Err(Some(format!(
                "every panel has a [panel.damping] of its own, so [damping]'s {} damps \
                 nothing: list `panel.<name>.{}` (panels: {})",
                parameter.panel_key().trim_start_matches("damping."),
                parameter.panel_key(),
                names()
            )))
        }
        (None, false) => Ok(RuntimeKey::global(parameter)),
        (Some(name), false) => {
            let Some(i) = panels.iter().position(|p| p.name == name) else {
                return Err(Some(format!(
                    "the model has no panel named `{name}` (panels: {})",
                    names()
                )));
            };
            if !parameter.is_panel_only() && panels[i].damping.is_none() {
                return Err(Some(format!(
                    "panel `{name}` has no [panel.damping] of its own: its damping is the \
                     model's [damping] (list `{}`), or give the panel a [panel.damping] table",
                    parameter.as_str()
                )));
            }
            // A tip mass at the tip stays there as the lengths change (its mode-function
            // values are those of ξ = 1, η = ½); one elsewhere sits at a point given in
            // metres, whose mode-function values are no power of a or b.
            let plate = &panels[i].plate;
            if let Some(tip) = panels[i].tip_mass
                && tip.position != [plate.length, plate.width / 2.0]
                && matches!(parameter, Parameter::PlateLength | Parameter::PlateWidth)
            {
                return Err(Some(format!(
                    "panel `{name}` carries a tip mass away from its tip, at a position given \
                     in metres: the mode functions there are no power of the panel's {} (keep \
                     the key folded, or put the mass at the tip, the default position)",
                    parameter.panel_key()
                )));
            }
            Ok(RuntimeKey {
                parameter,
                panel: Some(i),
            })
        }
    }
}
