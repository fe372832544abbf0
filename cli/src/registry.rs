//! The compiled models the application runs on, looked up by name.

use kanegen_runtime::Model;

/// The models compiled into the binary (what the root package's `build.rs` generated).
#[derive(Clone, Copy)]
pub struct Registry<'a> {
    models: &'a [&'a dyn Model],
}

/// A model name that is not compiled in.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownModel {
    /// The name asked for.
    pub name: String,
    /// The compiled models, sorted.
    pub known: Vec<&'static str>,
}

impl std::fmt::Display for UnknownModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "unknown model `{}`; the compiled models are: {} (add models/{}.toml and rebuild to create it)",
            self.name,
            self.known.join(", "),
            self.name
        )
    }
}

impl std::error::Error for UnknownModel {}

impl From<UnknownModel> for String {
    fn from(e: UnknownModel) -> String {
        e.to_string()
    }
}

impl<'a> Registry<'a> {
    /// A registry over `models`.
    pub fn new(models: &'a [&'a dyn Model]) -> Self {
        Registry { models }
    }

    /// Every model, in registry order (sorted by name).
    pub fn all(&self) -> &'a [&'a dyn Model] {
        self.models
    }

    /// The model called `name`.
    ///
    /// # Errors
    /// [`UnknownModel`] listing the compiled models.
    pub fn find(&self, name: &str) -> Result<&'a dyn Model, UnknownModel> {
        self.models
            .iter()
            .copied()
            .find(|m| m.info().name == name)
            .ok_or_else(|| UnknownModel {
                name: name.to_owned(),
                known: self.models.iter().map(|m| m.info().name).collect(),
            })
    }
}
