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
        write!(f, "unknown model `{}`; ", self.name)?;
        let near = self.suggestions();
        if !near.is_empty() {
            let near: Vec<String> = near.iter().map(|n| format!("`{n}`")).collect();
            write!(f, "did you mean {}? ", near.join(" or "))?;
        }
        write!(
            f,
            "the compiled models are: {} (add models/{}.toml and rebuild to create it)",
            self.known.join(", "),
            self.name
        )
    }
}

impl UnknownModel {
    /// The compiled models within a few edits of the name asked for (at most 2, and at
    /// most a third of its length), nearest first; ties in name order.
    pub fn suggestions(&self) -> Vec<&'static str> {
        let limit = (self.name.chars().count() / 3).clamp(1, 2);
        let mut near: Vec<(usize, &'static str)> = self
            .known
            .iter()
            .map(|k| (edit_distance(&self.name, k), *k))
            .filter(|(d, _)| *d <= limit)
            .collect();
        near.sort();
        near.into_iter().take(3).map(|(_, k)| k).collect()
    }
}

/// Levenshtein distance between two strings, counted in characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let substitution = diagonal + usize::from(ca != cb);
            diagonal = row[j + 1];
            row[j + 1] = substitution.min(row[j] + 1).min(row[j + 1] + 1);
        }
    }
    row[b.len()]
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distances() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("seed_free_slo", "seed_free_slow"), 1);
        let e = UnknownModel {
            name: "seed_fre_slow".into(),
            known: vec!["seed_free_fast", "seed_free_slow", "slew_pd"],
        };
        assert_eq!(e.suggestions(), vec!["seed_free_slow"]);
        assert!(
            e.to_string().contains("did you mean `seed_free_slow`?"),
            "{e}"
        );
        let far = UnknownModel {
            name: "xyz".into(),
            known: vec!["seed_free_fast"],
        };
        assert!(far.suggestions().is_empty());
    }
}
