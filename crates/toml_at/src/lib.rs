//! # voltrace-toml
//!
//! TOML files read into serde types with their errors located: [`deserialize_toml`]
//! names the dotted key path (`medium[0].density.file`) and the 1-based line of what is
//! wrong, so that callers can report `file:line: key: what is wrong`. [`locate_key`]
//! finds the line of a key for errors found after deserialization (validation), and
//! [`by_type`] reads enums written as tables whose `type` key names the variant while
//! keeping those locations.
//!
//! # Example
//! ```
//! #[derive(serde::Deserialize, Debug)]
//! #[serde(deny_unknown_fields)]
//! struct Grid {
//!     dims: [usize; 3],
//! }
//! #[derive(serde::Deserialize, Debug)]
//! #[serde(deny_unknown_fields)]
//! struct File {
//!     grid: Grid,
//! }
//! let e = voltrace_toml::deserialize_toml::<File>("[grid]\ndims = [4, 4, 4]\ncell = 1\n").unwrap_err();
//! assert_eq!(e.key.as_deref(), Some("grid.cell"));
//! assert_eq!(e.line, Some(3));
//! assert!(e.message.starts_with("unknown field `cell`"));
//! ```
#![deny(missing_docs)]

pub mod by_type;
mod locate;

pub use by_type::{by_type, ByType};

pub use locate::{line_of, locate_key};
#[doc(hidden)]
pub use serde as __serde;

/// A TOML deserialization error located in its text: the dotted key path (the unknown
/// key itself for unknown fields) and the 1-based line, where known.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TomlErrorAt {
    /// `a.b[2].c`, or `None` for the document itself.
    pub key: Option<String>,
    /// 1-based line in the text.
    pub line: Option<usize>,
    /// What is wrong (one line).
    pub message: String,
}

impl std::fmt::Display for TomlErrorAt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some(line) = self.line {
            write!(f, "{line}: ")?;
        }
        if let Some(key) = &self.key {
            write!(f, "{key}: ")?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for TomlErrorAt {}

/// Deserializes TOML text into any serde type and locates an error by key and line.
pub fn deserialize_toml<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, TomlErrorAt> {
    let de = toml::Deserializer::new(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let message = in_toml_terms(&inner.message().trim().replace('\n', "; "));
        let mut key = (path != "." && !path.is_empty()).then_some(path);
        // Name the unknown key itself, not only its table
        let unknown = message
            .strip_prefix("unknown field `")
            .and_then(|rest| rest.split('`').next());
        if let Some(field) = unknown {
            key = Some(match key {
                Some(k) if k == field || k.ends_with(&format!(".{field}")) => k,
                Some(k) => format!("{k}.{field}"),
                None => field.to_string(),
            });
        }
        // An unknown key is found by its path (an error raised for a whole table
        // carries the table's span); anything else by its span, else its path
        let by_key = || key.as_deref().and_then(|k| locate_key(text, k));
        let by_span = || inner.span().map(|s| line_of(text, s.start));
        let line = if unknown.is_some() {
            by_key().or_else(by_span)
        } else {
            by_span().or_else(by_key)
        };
        TomlErrorAt { key, line, message }
    })
}

/// A serde message in the words of a TOML file: its tables and arrays, not the Rust
/// types behind them (`expected struct RenderDesc` is `expected a table`, a
/// `sequence` an array, a `map` a table).
pub fn in_toml_terms(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut rest = message;
    // `expected struct Name`: the name is a Rust type the file never shows
    while let Some(at) = rest.find("expected struct ") {
        out.push_str(&rest[..at]);
        out.push_str("expected a table");
        let after = &rest[at + "expected struct ".len()..];
        let end = after
            .find(|c: char| !(c.is_alphanumeric() || c == '_'))
            .unwrap_or(after.len());
        rest = &after[end..];
    }
    out.push_str(rest);
    out.replace("invalid type: sequence", "invalid type: array")
        .replace("expected a sequence", "expected an array")
        .replace("invalid type: map", "invalid type: table")
        .replace("expected a map", "expected a table")
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[test]
    fn messages_name_toml_types_not_rust_ones() {
        assert_eq!(
            in_toml_terms("invalid type: integer `5`, expected struct RenderDesc"),
            "invalid type: integer `5`, expected a table"
        );
        assert_eq!(
            in_toml_terms("invalid type: map, expected a sequence"),
            "invalid type: table, expected an array"
        );
        let e = deserialize_toml::<Doc>("grid = 5").unwrap_err();
        assert!(!e.message.contains("struct"), "{}", e.message);
        assert!(e.message.contains("expected a table"), "{}", e.message);
    }

    #[derive(Debug, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Doc {
        #[serde(default)]
        grid: Grid,
        #[serde(default)]
        items: Vec<Item>,
    }

    #[derive(Debug, Default, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Grid {
        dims: Option<[usize; 3]>,
        cell_size: Option<f32>,
    }

    #[derive(Debug, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Item {
        name: String,
    }

    fn err(text: &str) -> TomlErrorAt {
        deserialize_toml::<Doc>(text).unwrap_err()
    }

    #[test]
    fn good_text_deserializes() {
        let d: Doc =
            deserialize_toml("[grid]\ndims = [1, 2, 3]\n[[items]]\nname = \"a\"\n").unwrap();
        assert_eq!(d.grid.dims, Some([1, 2, 3]));
        assert_eq!(d.items[0].name, "a");
    }

    #[test]
    fn unknown_keys_are_named_and_located() {
        let e = err("[grid]\ndims = [1, 2, 3]\ncelsize = 1.0\n");
        assert_eq!(e.key.as_deref(), Some("grid.celsize"));
        assert_eq!(e.line, Some(3));
        assert!(e.message.starts_with("unknown field `celsize`"), "{e}");
        let e = err("[[items]]\nname = \"a\"\n[[items]]\nname = \"b\"\nsize = 2\n");
        assert_eq!((e.key.as_deref(), e.line), (Some("items[1].size"), Some(5)));
        let e = err("\n[other]\n");
        assert_eq!((e.key.as_deref(), e.line), (Some("other"), Some(2)));
    }

    #[test]
    fn wrong_types_name_the_key_and_line() {
        let e = err("[grid]\n\ncell_size = \"big\"\n");
        assert_eq!(
            (e.key.as_deref(), e.line),
            (Some("grid.cell_size"), Some(3))
        );
        assert!(e.message.starts_with("invalid type: string \"big\""), "{e}");
        let e = err("[grid]\ndims = [1, -2, 3]\n");
        assert_eq!((e.key.as_deref(), e.line), (Some("grid.dims[1]"), Some(2)));
    }

    #[test]
    fn malformed_text_names_the_line() {
        let e = err("[grid]\ndims = = 3\n");
        assert_eq!((e.key, e.line), (None, Some(2)));
    }

    #[test]
    fn display_reads_line_key_message() {
        let e = err("[grid]\ncelsize = 1\n");
        assert!(
            e.to_string().starts_with("2: grid.celsize: unknown field"),
            "{e}"
        );
    }
}
