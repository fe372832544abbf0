//! What a command runs: a model named on the command line — a compiled model's name or
//! a path to a model file — with its run-time inputs changed by `--set KEY=VALUE`.
//!
//! - [`Loaded::open`]: a name is looked up in the [`Registry`]; anything ending in
//!   `.toml` or containing a path separator is a file. A file whose text is a compiled
//!   model's source runs that model; any other file is derived now and interpreted
//!   ([`crate::interpreted::Interpreted`]), with one line on stderr saying so.
//! - [`Loaded::with_sets`]: `--set` values are validated by re-validating the model file
//!   with the values applied (the build's own rules, `kanegen_codegen::model`), and
//!   reach the equations through [`kanegen_runtime::inputs::Configured`]. Which keys can
//!   be set is the key schema's ([`kanegen_core::schema`], [`key_kind`]): its inputs
//!   always, its run-time parameters when the model lists them under
//!   `[parameters] runtime`; the other parameters are folded into the generated code and
//!   refused.

use std::path::Path;

use kanegen_codegen::model::{ModelError, ModelSpec};
use kanegen_core::schema::{self, Kind};
use kanegen_runtime::inputs::Configured;
use kanegen_runtime::{Model, ModelInfo, Parameter};

use crate::interpreted::Interpreted;
use crate::registry::Registry;

/// True when a model argument names a file rather than a compiled model: it ends in
/// `.toml` or contains a path separator.
pub fn is_path(arg: &str) -> bool {
    arg.ends_with(".toml") || arg.contains('/') || arg.contains(std::path::MAIN_SEPARATOR)
}

/// One `--set KEY=VALUE`, split.
#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    /// The dotted key as typed.
    pub key: String,
    /// The value as typed (a TOML value; a bare word is a string).
    pub value: String,
}

impl Setting {
    /// A number in the value too large for an f64 (`1e400`): TOML refuses it, and the
    /// model file's validation would call the value a string.
    fn overflow(&self) -> Option<String> {
        let t = self
            .value
            .trim_matches(|c| c == '[' || c == ']')
            .split(',')
            .map(str::trim)
            .find(|t| {
                t.starts_with(|c: char| c.is_ascii_digit() || "+-.".contains(c))
                    && t.parse::<f64>().is_ok_and(|x| x.is_infinite())
            })?;
        Some(format!(
            "--set {}={}: {t} overflows a 64-bit float (the largest finite value is about \
             1.8e308)",
            self.key, self.value
        ))
    }
}

impl std::str::FromStr for Setting {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.split_once('=') {
            Some((k, v)) if !k.trim().is_empty() && !v.trim().is_empty() => Ok(Setting {
                key: k.trim().to_owned(),
                value: v.trim().to_owned(),
            }),
            _ => Err(format!(
                "--set expects KEY=VALUE (e.g. --set hub.steady_rate=12), got `{s}`"
            )),
        }
    }
}

/// Largest model file read, bytes (1 MiB; the largest model of `models/` is a few kB):
/// anything larger is refused before it is read whole.
pub const MAX_MODEL_FILE_BYTES: u64 = 1 << 20;

/// The bytes of a model file, refusing a folder and anything above
/// [`MAX_MODEL_FILE_BYTES`] — by its size when it is a regular file, before reading it;
/// by reading at most one byte more otherwise (`/dev/zero`, a FIFO).
///
/// # Errors
/// A message naming the file and the limit.
pub fn read_model_file(path: &Path) -> Result<Vec<u8>, String> {
    use std::io::Read as _;
    let fail = |why: String| format!("cannot read model file {}: {why}", path.display());
    let file = std::fs::File::open(path).map_err(|e| fail(e.to_string()))?;
    let meta = file.metadata().map_err(|e| fail(e.to_string()))?;
    if meta.is_dir() {
        return Err(fail("it is a folder".into()));
    }
    let too_big = |what: String| {
        format!(
            "model file {}: {what} the {} MiB limit of a model file",
            path.display(),
            MAX_MODEL_FILE_BYTES >> 20
        )
    };
    if meta.is_file() && meta.len() > MAX_MODEL_FILE_BYTES {
        return Err(too_big(format!("{} bytes, more than", meta.len())));
    }
    let mut bytes = Vec::new();
    file.take(MAX_MODEL_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| fail(e.to_string()))?;
    if bytes.len() as u64 > MAX_MODEL_FILE_BYTES {
        return Err(too_big("more than".into()));
    }
    Ok(bytes)
}

/// How a key may be set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KeyKind {
    /// An input: settable per run.
    Input,
    /// A run-time parameter of this model (`[parameters] runtime`): settable per run.
    Runtime,
    /// Folded into the generated code: refused.
    Folded,
    /// A key that decides the form of the equations (a panel's mount angle, tip mass,
    /// mode counts): refused.
    Structural,
    /// Not a key that can be set.
    Unknown,
}

/// The kind of a dotted key, from the schema ([`schema::kind_of`]): an input, a run-time
/// parameter (folded unless the model lists it), or not settable. An unknown key of a
/// table of inputs (`hub.torque.*`, `initial.*`) or of parameters (`plate.*`,
/// `damping.*`) takes that table's kind, so that the re-validation names the typo.
pub fn key_kind(key: &str) -> KeyKind {
    // `panel.<name>.initial.<key>`: a panel's initial deformation is an input as
    // `initial.<key>` is; its plate's keys and radius are run-time parameters when listed
    // (docs/physics.md §10b, §12), folded otherwise; the rest are structural.
    if let Some(rest) = key.strip_prefix("panel.") {
        return match rest.split_once('.') {
            Some((_, k))
                if k.starts_with("initial.") && !matches!(k, "initial.omega" | "initial.theta") =>
            {
                key_kind(k)
            }
            Some(_) if Parameter::parse_runtime_key(key).is_some() => KeyKind::Folded,
            Some(_) => KeyKind::Structural,
            None => KeyKind::Unknown,
        };
    }
    match schema::kind_of(key) {
        Some(Kind::Input) => KeyKind::Input,
        Some(Kind::Parameter(_)) => KeyKind::Folded,
        Some(Kind::Structural | Kind::Simulation) | None => KeyKind::Unknown,
    }
}

/// The keys `--set` accepts in every model (the schema's inputs), in the schema's order.
pub fn input_keys() -> Vec<&'static str> {
    schema::input_keys().map(|k| k.path).collect()
}

/// The long help of `--set`: the keys it accepts, from the schema.
pub fn set_help() -> String {
    let inputs: Vec<String> = schema::input_keys()
        .map(|k| {
            if k.unit.is_empty() {
                k.path.to_owned()
            } else {
                format!("{} ({})", k.path, k.unit)
            }
        })
        .collect();
    format!(
        "Set a run-time input, e.g. `hub.steady_rate=12` or `initial.transverse=[0.01]` \
         (repeatable; validated like the model file; VALUE is a TOML value).\n\n\
         Inputs, settable per run in the models they apply to: {}.\n\n\
         Run-time parameters, settable when the model lists them under `[parameters] \
         runtime` (else folded into the generated code): {}; of a model of [[panel]] tables \
         {} and each panel's panel.<name>.<key> of {}.",
        inputs.join(", "),
        Parameter::NAMES.join(", "),
        Parameter::ALL
            .iter()
            .filter(|p| !p.is_panel_only())
            .map(|p| p.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        Parameter::PANEL
            .iter()
            .map(|p| p.panel_key())
            .collect::<Vec<_>>()
            .join(", ")
    )
}

/// The model a command runs on, before `--set`.
pub struct Loaded<'a> {
    base: Base<'a>,
    /// `(file label, text)` of the model file, when known.
    source: Option<(String, String)>,
}

enum Base<'a> {
    Compiled(&'a dyn Model),
    Interpreted(Box<Interpreted>),
}

impl<'a> Loaded<'a> {
    /// Resolve a model argument: a compiled model's name, or a path to a model file.
    ///
    /// # Errors
    /// An unknown name (listing the compiled models), an unreadable file (naming it) or
    /// an invalid one (every problem, located, as `kanegen check` reports them).
    pub fn open(models: &Registry<'a>, arg: &str) -> Result<Loaded<'a>, String> {
        let (loaded, note) = Loaded::open_quietly(models, arg)?;
        if let Some(note) = note {
            eprintln!("note: {note}");
        }
        Ok(loaded)
    }

    /// [`Loaded::open`] without writing to stderr: the note that a file is derived now and
    /// interpreted (what `open` prints after `note: `) is returned instead (the Python
    /// package turns it into a warning).
    ///
    /// # Errors
    /// As [`Loaded::open`].
    pub fn open_quietly(
        models: &Registry<'a>,
        arg: &str,
    ) -> Result<(Loaded<'a>, Option<String>), String> {
        if !is_path(arg) {
            let m = models.find(arg)?;
            let loaded = Loaded {
                base: Base::Compiled(m),
                source: m.info().source.map(|(p, t)| (p.to_owned(), t.to_owned())),
            };
            return Ok((loaded, None));
        }
        let text = String::from_utf8(read_model_file(Path::new(arg))?).map_err(|e| {
            format!(
                "model file {arg}: not valid UTF-8 (at byte {}); a TOML model file must be UTF-8 \
                 text",
                e.utf8_error().valid_up_to()
            )
        })?;
        let label = arg.replace('\\', "/");
        let spec = kanegen_codegen::model::parse_model(&label, &text).map_err(errors)?;
        if let Ok(m) = models.find(&spec.name)
            && m.info().source.is_some_and(|(_, t)| t == text)
        {
            let loaded = Loaded {
                base: Base::Compiled(m),
                source: Some((label, text)),
            };
            return Ok((loaded, None));
        }
        let m = Interpreted::derive(&spec, &label, &text);
        let note = format!(
            "{arg} (model `{}`) is not compiled in: derived in {:.2} s and evaluated by the \
             interpreter, slower than compiled code; for full speed copy it to models/ and rebuild \
             (cargo build --release)",
            spec.name,
            m.derivation_time().as_secs_f64()
        );
        let loaded = Loaded {
            base: Base::Interpreted(Box::new(m)),
            source: Some((label, text)),
        };
        Ok((loaded, Some(note)))
    }

    /// The model as loaded (no `--set`).
    pub fn model(&self) -> &dyn Model {
        match &self.base {
            Base::Compiled(m) => *m,
            Base::Interpreted(m) => m.as_ref(),
        }
    }

    /// True when the model is interpreted (not compiled in).
    pub fn interpreted(&self) -> bool {
        matches!(self.base, Base::Interpreted(_))
    }

    /// The validated model file with `sets` applied (no settings: the file as it is).
    ///
    /// # Errors
    /// As [`Loaded::with_sets`].
    pub fn spec_with(&self, sets: &[Setting]) -> Result<ModelSpec, String> {
        let name = self.model().info().name;
        let (label, text) = self
            .source
            .as_ref()
            .ok_or_else(|| format!("model `{name}` carries no model file to apply --set to"))?;
        let listed = self.runtime_keys();
        for (i, s) in sets.iter().enumerate() {
            if let Some(e) = s.overflow() {
                return Err(e);
            }
            if let Some(first) = sets[..i].iter().find(|f| f.key == s.key) {
                return Err(format!(
                    "--set {} is given twice ({}={} and {}={}); give each key once",
                    s.key, first.key, first.value, s.key, s.value
                ));
            }
        }
        for s in sets {
            // A panel's key names a panel of the model file: say so before its kind.
            if let Some((panel, _)) = s.key.strip_prefix("panel.").and_then(|r| r.split_once('.')) {
                let names: Vec<&str> = self.model().info().panels.iter().map(|p| p.name).collect();
                if !names.contains(&panel) {
                    return Err(format!(
                        "--set {}: not a key that can be set per run: the model has no \
                         panel named `{panel}` ({}); a panel's keys are panel.<name>.<key>",
                        s.key,
                        if names.is_empty() {
                            "it has no [[panel]] tables".to_owned()
                        } else {
                            format!("it has: {}", names.join(", "))
                        }
                    ));
                }
            }
            let kind = if listed.contains(&s.key) {
                KeyKind::Runtime
            } else {
                key_kind(&s.key)
            };
            match kind {
                KeyKind::Input | KeyKind::Runtime => {}
                KeyKind::Structural => {
                    return Err(format!(
                        "--set {}: not a key that can be set per run: a structural key of the \
                         panel (its mount angle, tip mass and mode counts decide the form of \
                         the equations of model `{name}`; edit {label}); per run a panel takes \
                         panel.<name>.initial.<key>, and as run-time parameters, when listed \
                         under `[parameters] runtime`, panel.<name>.<key> of {}",
                        s.key,
                        Parameter::PANEL
                            .iter()
                            .map(|p| p.panel_key())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ));
                }
                KeyKind::Folded => {
                    let then = if self.interpreted() {
                        " (this file is derived at start-up: no rebuild needed)"
                    } else {
                        " and rebuild"
                    };
                    return Err(format!(
                        "--set {}: `{}` enters the derived equations and is folded into the \
                         generated code of model `{name}`; to set it per run, list it under \
                         `[parameters] runtime = [\"{}\"]` in {label}{then}",
                        s.key, s.key, s.key
                    ));
                }
                KeyKind::Unknown => {
                    let mut keys: Vec<String> =
                        input_keys().into_iter().map(str::to_owned).collect();
                    keys.extend(listed.iter().map(|k| format!("{k} (run-time parameter)")));
                    // A `[simulation]` default has a flag of its own.
                    let hint = match schema::find(&s.key) {
                        Some(k) if k.kind == Kind::Simulation => format!(
                            " (a default of `kanegen simulate`: its flag --{} sets it per run)",
                            k.name().replace('_', "-")
                        ),
                        _ => String::new(),
                    };
                    return Err(format!(
                        "--set {}: not a key that can be set per run{hint}; the settable keys \
                         are: {}",
                        s.key,
                        keys.join(", ")
                    ));
                }
            }
        }
        let text = apply_sets(text, sets)?;
        kanegen_codegen::model::parse_model(label, &text).map_err(|errs| {
            errs.iter()
                .map(
                    |e| match sets.iter().rfind(|s| e.key.as_deref() == Some(&s.key)) {
                        Some(s) => format!("--set {}={}: {}", s.key, s.value, e.message),
                        None => format!("with --set applied: {e}"),
                    },
                )
                .collect::<Vec<_>>()
                .join("\n")
        })
    }

    /// The model with `sets` applied to its run-time inputs.
    ///
    /// # Errors
    /// A key that is folded into the generated code (saying how to make it a run-time
    /// parameter), a key that is not settable (listing those that are), a value the model
    /// file's validation rejects (its message, naming `--set KEY`).
    pub fn with_sets(&self, sets: &[Setting]) -> Result<Scene<'_>, String> {
        if sets.is_empty() {
            return Ok(Scene::Plain(self.model()));
        }
        let spec = self.spec_with(sets)?;
        let base = self.model();
        // A set `hub.torque.*` value changes the law the run applies (leaked once per
        // run: `Model::torque_law` hands out `&'static`).
        let torque = spec.torque.clone().map(|law| &*Box::leak(Box::new(law)));
        let listed = self.runtime_keys();
        let sets_parameter = sets.iter().any(|s| listed.contains(&s.key));
        let configured = if !sets_parameter {
            Configured::new(base, configured_info(base.info(), &spec))
        } else {
            // Run-time parameters: the same equations instantiated with the set values
            // (compiled), or derived with them folded in (interpreted).
            let owned: Box<dyn Model + Send> = match &self.base {
                Base::Compiled(m) => {
                    let values: Vec<f64> = kanegen_runtime::runtime_parameters(*m)
                        .iter()
                        .map(|k| spec.runtime_value(k).unwrap_or(f64::NAN))
                        .collect();
                    match kanegen_runtime::with_parameters(*m, &values) {
                        Some(r) => r.map_err(|e| format!("--set: {e}"))?,
                        None => {
                            return Err(format!(
                                "model `{}` has no run-time parameters",
                                base.info().name
                            ));
                        }
                    }
                }
                Base::Interpreted(_) => {
                    let (label, text) = self.source.as_ref().ok_or("no model file")?;
                    let text = apply_sets(text, sets)?;
                    Box::new(Interpreted::derive(&spec, label, &text))
                }
            };
            let info = configured_info(owned.info(), &spec);
            Configured::owning(owned, info)
        };
        configured
            .map(|c| Scene::Set(Box::new(c.with_torque_law(torque))))
            .map_err(|e| e.to_string())
    }

    /// The keys of `[parameters] runtime` of the model file (empty when none or unknown).
    pub fn runtime_keys(&self) -> Vec<String> {
        match &self.base {
            Base::Compiled(m) => kanegen_runtime::runtime_parameters(*m)
                .iter()
                .map(|&k| k.to_owned())
                .collect(),
            Base::Interpreted(_) => self
                .source
                .as_ref()
                .and_then(|(l, t)| kanegen_codegen::model::parse_model(l, t).ok())
                .map(|s| s.parameter_paths())
                .unwrap_or_default(),
        }
    }
}

/// A model ready to run: as loaded, or with `--set` inputs.
pub enum Scene<'a> {
    /// No `--set`.
    Plain(&'a dyn Model),
    /// With run-time inputs.
    Set(Box<Configured<'a>>),
}

impl Scene<'_> {
    /// The model to run.
    pub fn model(&self) -> &dyn Model {
        match self {
            Scene::Plain(m) => *m,
            Scene::Set(c) => c.as_ref(),
        }
    }
}

/// `base` with the motion and initial state of `spec`.
fn configured_info(base: &ModelInfo, spec: &ModelSpec) -> ModelInfo {
    let (q, u) = spec.initial_state();
    ModelInfo {
        motion: spec.hub.motion,
        initial_q: Box::leak(q.into_boxed_slice()),
        initial_u: Box::leak(u.into_boxed_slice()),
        ..*base
    }
}

/// The model file's text with each `KEY=VALUE` written into its table (created when
/// absent). VALUE is read as a TOML value; anything that is not one is a string.
///
/// # Errors
/// A key whose parent is not a table.
pub fn apply_sets(text: &str, sets: &[Setting]) -> Result<String, String> {
    let mut doc: toml::Table = text
        .parse()
        .map_err(|e| format!("the model file does not parse: {e}"))?;
    for s in sets {
        let value = format!("v = {}", s.value)
            .parse::<toml::Table>()
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(s.value.clone()));
        let parts: Vec<&str> = s.key.split('.').collect();
        let (last, parents) = parts
            .split_last()
            .ok_or_else(|| format!("--set {}: empty key", s.key))?;
        let mut table = &mut doc;
        let mut parents = parents.iter();
        while let Some(p) = parents.next() {
            let entry = table
                .entry((*p).to_owned())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            // An array of tables ([[panel]]) is entered by the `name` that follows.
            if let toml::Value::Array(items) = entry {
                let name = parents.next().ok_or_else(|| {
                    format!(
                        "--set {}: `{p}` holds several tables; name one: {p}.<name>.…",
                        s.key
                    )
                })?;
                let known: Vec<String> = items
                    .iter()
                    .filter_map(|t| t.get("name").and_then(|n| n.as_str()).map(str::to_owned))
                    .collect();
                table = items
                    .iter_mut()
                    .filter_map(toml::Value::as_table_mut)
                    .find(|t| t.get("name").and_then(|n| n.as_str()) == Some(*name))
                    .ok_or_else(|| {
                        format!(
                            "--set {}: the model has no {p} named `{name}` (it has: {})",
                            s.key,
                            known.join(", ")
                        )
                    })?;
                continue;
            }
            table = entry.as_table_mut().ok_or_else(|| {
                format!("--set {}: `{p}` is not a table in the model file", s.key)
            })?;
        }
        table.insert((*last).to_owned(), value);
    }
    toml::to_string(&doc).map_err(|e| format!("cannot apply --set: {e}"))
}

fn errors(errs: Vec<ModelError>) -> String {
    errs.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("\n")
}

/// The label a file gets in a generated header: the path as given, `/`-separated, or
/// relative to the current folder when it is inside it (what `build.rs` writes for the
/// project's models when run from the repository root).
pub fn file_label(path: &Path) -> String {
    let rel = std::env::current_dir()
        .ok()
        .and_then(|cwd| path.strip_prefix(cwd).ok().map(Path::to_path_buf))
        .unwrap_or_else(|| path.to_path_buf());
    rel.to_string_lossy().replace('\\', "/")
}
