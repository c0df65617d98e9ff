//! Scene errors that say where: `file:line: key: what is wrong`.

use std::fmt;
use std::path::{Path, PathBuf};

/// Something is wrong with a scene file or what it refers to.
#[derive(Debug)]
pub struct SceneError {
    /// The scene file.
    pub file: PathBuf,
    /// 1-based line in the scene file, where known.
    pub line: Option<usize>,
    /// The key, as a path (`medium[0].density.file`), where known.
    pub key: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if let Some(key) = &self.key {
            write!(f, ": {key}")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for SceneError {}

/// The source text of a scene, for locating keys in error messages.
#[derive(Debug)]
pub struct Source<'a> {
    /// The file name used in messages.
    pub file: &'a Path,
    /// Its text.
    pub text: &'a str,
}

impl Source<'_> {
    /// An error at `key` (a path like `medium[0].albedo`), located to its line.
    pub fn error(&self, key: &str, message: impl Into<String>) -> SceneError {
        SceneError {
            file: self.file.to_owned(),
            line: locate(self.text, key),
            key: Some(key.to_owned()),
            message: message.into(),
        }
    }
}

/// 1-based line of byte `offset` in `text`.
pub(crate) fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

enum Seg<'a> {
    Key(&'a str),
    Index(usize),
}

fn segments(path: &str) -> Vec<Seg<'_>> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (name, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if !name.is_empty() {
            out.push(Seg::Key(name));
        }
        while let Some(end) = rest.find(']') {
            if let Ok(i) = rest[1..end].parse() {
                out.push(Seg::Index(i));
            }
            rest = &rest[end + 1..];
        }
    }
    out
}

/// The line of the deepest part of `path` present in the TOML `text`.
pub(crate) fn locate(text: &str, path: &str) -> Option<usize> {
    use toml_edit::{Item, Table, Value};
    let doc = toml_edit::ImDocument::parse(text).ok()?;
    enum Node<'d> {
        Table(&'d Table),
        Item(&'d Item),
        Value(&'d Value),
    }
    fn normalise(node: Node<'_>) -> Node<'_> {
        match node {
            Node::Item(Item::Table(t)) => Node::Table(t),
            Node::Item(Item::Value(v)) => Node::Value(v),
            other => other,
        }
    }
    let mut node = Node::Table(doc.as_table());
    let mut best: Option<std::ops::Range<usize>> = None;
    for seg in segments(path) {
        let (next, span) = match (&node, seg) {
            (Node::Table(t), Seg::Key(k)) => {
                let Some(item) = t.get(k) else { break };
                let span = t.key(k).and_then(|k| k.span()).or_else(|| item.span());
                (Node::Item(item), span)
            }
            (Node::Item(Item::ArrayOfTables(a)), Seg::Index(i)) => {
                let Some(t) = a.get(i) else { break };
                (Node::Table(t), t.span())
            }
            (Node::Value(Value::InlineTable(t)), Seg::Key(k)) => {
                let Some(val) = t.get(k) else { break };
                let span = t.key(k).and_then(|k| k.span()).or_else(|| val.span());
                (Node::Value(val), span)
            }
            (Node::Value(Value::Array(a)), Seg::Index(i)) => {
                let Some(val) = a.get(i) else { break };
                (Node::Value(val), val.span())
            }
            _ => break,
        };
        if span.is_some() {
            best = span;
        }
        node = normalise(next);
    }
    best.map(|r| line_of(text, r.start))
}
