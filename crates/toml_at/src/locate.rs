//! Finding a key path (`medium[0].density.file`) in TOML text, for errors found after
//! the text was deserialized.

use toml_edit::{Item, Table, Value};

/// 1-based line of byte `offset` in `text`.
pub fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// One step of a key path: a key, or an index into an array.
#[derive(Debug, PartialEq, Eq)]
enum Seg<'a> {
    Key(&'a str),
    Index(usize),
}

/// The steps of `a.b[2].c`.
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

/// A place in the document while the path is walked.
enum Node<'d> {
    Table(&'d Table),
    Item(&'d Item),
    Value(&'d Value),
}

/// A table or value item as the node it holds.
fn normalise(node: Node<'_>) -> Node<'_> {
    match node {
        Node::Item(Item::Table(t)) => Node::Table(t),
        Node::Item(Item::Value(v)) => Node::Value(v),
        other => other,
    }
}

/// The line of the deepest part of the key path `a.b[2].c` present in the TOML
/// `text`, or `None` when not even its first key is there (or the text is not TOML).
pub fn locate_key(text: &str, path: &str) -> Option<usize> {
    let doc = toml_edit::ImDocument::parse(text).ok()?;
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

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "[grid]\ncell_size = 1.0\ndims = [\n  4,\n  8,\n]\n\n[[item]]\nname = \"a\"\n[[item]]\nname = \"b\"\nshape = { radius = 2 }\n";

    #[test]
    fn paths_split_into_keys_and_indices() {
        assert_eq!(
            segments("a.b[2][3].c"),
            [
                Seg::Key("a"),
                Seg::Key("b"),
                Seg::Index(2),
                Seg::Index(3),
                Seg::Key("c")
            ]
        );
    }

    #[test]
    fn keys_tables_and_array_elements_are_found() {
        assert_eq!(locate_key(TEXT, "grid"), Some(1));
        assert_eq!(locate_key(TEXT, "grid.cell_size"), Some(2));
        assert_eq!(locate_key(TEXT, "grid.dims[1]"), Some(5));
        assert_eq!(locate_key(TEXT, "item[1].name"), Some(11));
        assert_eq!(locate_key(TEXT, "item[1].shape.radius"), Some(12));
    }

    #[test]
    fn the_deepest_present_part_is_found() {
        assert_eq!(locate_key(TEXT, "grid.missing"), Some(1));
        assert_eq!(locate_key(TEXT, "item[1].shape.missing"), Some(12));
        assert_eq!(locate_key(TEXT, "nothing"), None);
        assert_eq!(locate_key("= broken", "grid"), None);
    }

    #[test]
    fn lines_count_from_one() {
        assert_eq!(line_of("a\nb\nc", 0), 1);
        assert_eq!(line_of("a\nb\nc", 2), 2);
        assert_eq!(line_of("a\nb\nc", 100), 3);
    }
}
