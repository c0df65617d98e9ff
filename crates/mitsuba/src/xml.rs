//! The XML layer: reads a scene file into a tree of [`Element`]s with every
//! `<include>` spliced in, `<default>` values and `$name` parameters substituted in the
//! attributes, `<path>` folders collected for file lookup and each element's line kept.

use crate::error::{At, MitsubaError};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One XML element after substitution.
#[derive(Clone, Debug)]
pub struct Element {
    /// The tag (`shape`, `float`, ...).
    pub tag: String,
    /// Attributes in document order, `$name` substituted.
    pub attrs: Vec<(String, String)>,
    /// Child elements (text and comments dropped).
    pub children: Vec<Element>,
    /// Where the start tag is.
    pub at: At,
    /// The folder of the file the element was read from (relative file names start there).
    pub dir: Arc<PathBuf>,
}

impl Element {
    /// The attribute `name`, if present.
    pub fn attr(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }

    /// The attribute `name`, or an error naming the element.
    pub fn required(&self, name: &str) -> Result<&str, MitsubaError> {
        self.attr(name)
            .ok_or_else(|| self.error(format!("missing attribute `{name}`")))
    }

    /// The start tag as written, shortened: `<bsdf type="plastic" id="a">`.
    pub fn describe(&self) -> String {
        let mut s = format!("<{}", self.tag);
        for key in ["type", "name", "id"] {
            if let Some(v) = self.attr(key) {
                s.push_str(&format!(" {key}=\"{v}\""));
            }
        }
        s.push('>');
        s
    }

    /// An error at this element.
    pub fn error(&self, message: impl Into<String>) -> MitsubaError {
        MitsubaError::Element {
            at: self.at.clone(),
            element: self.describe(),
            message: message.into(),
        }
    }
}

/// A scene file read whole: the root `<scene>` with includes spliced, and the folders
/// of its `<path>` elements.
#[derive(Debug)]
pub struct Document {
    /// The `<scene>` element.
    pub root: Element,
    /// Folders searched for relative file names after the including file's own.
    pub paths: Vec<PathBuf>,
}

impl Document {
    /// The file `name` as Mitsuba's resolver finds it: relative to `dir` (the folder of
    /// the file that names it), else to each `<path>` folder, else `dir`'s; made
    /// absolute.
    pub fn resolve(&self, dir: &Path, name: &str) -> PathBuf {
        let p = Path::new(name);
        let found = if p.is_absolute() {
            p.to_owned()
        } else {
            std::iter::once(dir.to_owned())
                .chain(self.paths.iter().cloned())
                .map(|d| d.join(p))
                .find(|c| c.exists())
                .unwrap_or_else(|| dir.join(p))
        };
        std::path::absolute(&found).unwrap_or(found)
    }
}

/// The most nested includes before the file is taken to include itself.
const MAX_INCLUDE_DEPTH: usize = 16;

/// Reads `path` and every file it includes; `params` (`-D name=value`) override the
/// file's `<default>`s. A parameter given that the scene never declares nor uses is an
/// error, as is a `$name` that has no value.
pub fn read(path: &Path, params: &[(String, String)]) -> Result<Document, MitsubaError> {
    let mut values: HashMap<String, String> = params.iter().cloned().collect();
    let mut used: Vec<String> = Vec::new();
    let mut paths = Vec::new();
    let root = read_file(path, &mut values, &mut used, &mut paths, 0)?;
    if let Some((name, _)) = params.iter().find(|(n, _)| !used.contains(n)) {
        return Err(root.error(format!(
            "parameter `{name}` was given (-D {name}=...) but the scene neither declares it \
             with <default name=\"{name}\"> nor uses ${name}"
        )));
    }
    Ok(Document { root, paths })
}

fn read_file(
    path: &Path,
    values: &mut HashMap<String, String>,
    used: &mut Vec<String>,
    paths: &mut Vec<PathBuf>,
    depth: usize,
) -> Result<Element, MitsubaError> {
    let text = std::fs::read_to_string(path).map_err(|source| MitsubaError::Io {
        path: path.to_owned(),
        source,
    })?;
    let doc = roxmltree::Document::parse(&text).map_err(|e| MitsubaError::Xml {
        file: path.to_owned(),
        line: e.pos().row as usize,
        message: e.to_string(),
    })?;
    let file = Arc::new(path.to_owned());
    let dir = Arc::new(
        path.parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."))
            .to_owned(),
    );
    let raw = convert(&doc, doc.root_element(), &file, &dir);
    if raw.tag != "scene" {
        return Err(raw.error("the root element of a Mitsuba scene file must be <scene>"));
    }
    let version = raw.required("version")?;
    let major = version
        .split('.')
        .next()
        .and_then(|m| m.parse::<u32>().ok());
    if !matches!(major, Some(2 | 3)) {
        return Err(raw.error(format!(
            "version=\"{version}\": only Mitsuba 2 and 3 scene files (version 2.x or 3.x) are read"
        )));
    }
    let mut root = Element {
        children: Vec::new(),
        ..raw.clone()
    };
    for child in raw.children {
        match child.tag.as_str() {
            "default" => {
                let name = substitute(&child, child.required("name")?, values, used)?;
                let value = substitute(&child, child.required("value")?, values, used)?;
                if !used.contains(&name) {
                    used.push(name.clone());
                }
                values.entry(name).or_insert(value);
            }
            "include" => {
                if depth >= MAX_INCLUDE_DEPTH {
                    return Err(child.error(format!(
                        "includes nest deeper than {MAX_INCLUDE_DEPTH} files (a file including itself?)"
                    )));
                }
                let name = substitute(&child, child.required("filename")?, values, used)?;
                let doc = Document {
                    root: root.clone(),
                    paths: paths.clone(),
                };
                let target = doc.resolve(&dir, &name);
                let included = read_file(&target, values, used, paths, depth + 1)?;
                root.children.extend(included.children);
            }
            "path" => {
                let value = substitute(&child, child.required("value")?, values, used)?;
                paths.push(dir.join(value));
            }
            _ => root.children.push(substitute_all(child, values, used)?),
        }
    }
    Ok(root)
}

/// The element tree of roxmltree's node, attributes as written.
fn convert(
    doc: &roxmltree::Document,
    node: roxmltree::Node,
    file: &Arc<PathBuf>,
    dir: &Arc<PathBuf>,
) -> Element {
    Element {
        tag: node.tag_name().name().to_owned(),
        attrs: node
            .attributes()
            .map(|a| (a.name().to_owned(), a.value().to_owned()))
            .collect(),
        children: node
            .children()
            .filter(|c| c.is_element())
            .map(|c| convert(doc, c, file, dir))
            .collect(),
        at: At {
            file: file.clone(),
            line: doc.text_pos_at(node.range().start).row as usize,
        },
        dir: dir.clone(),
    }
}

fn substitute_all(
    mut e: Element,
    values: &HashMap<String, String>,
    used: &mut Vec<String>,
) -> Result<Element, MitsubaError> {
    let attrs = std::mem::take(&mut e.attrs);
    for (k, v) in attrs {
        let v = substitute(&e, &v, values, used)?;
        e.attrs.push((k, v));
    }
    let children = std::mem::take(&mut e.children);
    for c in children {
        if matches!(c.tag.as_str(), "default" | "include" | "path") {
            return Err(c.error("may stand only directly inside <scene>"));
        }
        e.children.push(substitute_all(c, values, used)?);
    }
    Ok(e)
}

/// `text` with each `$name` (letters, digits, `_`) replaced by its value.
fn substitute(
    e: &Element,
    text: &str,
    values: &HashMap<String, String>,
    used: &mut Vec<String>,
) -> Result<String, MitsubaError> {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = rest.find('$') {
        out.push_str(&rest[..i]);
        let after = &rest[i + 1..];
        let n = after
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .unwrap_or(after.len());
        let name = &after[..n];
        let Some(v) = values.get(name) else {
            return Err(e.error(format!(
                "`${name}` has no value: declare <default name=\"{name}\" value=\"...\"/> or give -D {name}=..."
            )));
        };
        if !used.iter().any(|u| u == name) {
            used.push(name.to_owned());
        }
        out.push_str(v);
        rest = &after[n..];
    }
    out.push_str(rest);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn defaults_parameters_and_includes() {
        let dir = tempfile::tempdir().unwrap();
        write(
            dir.path(),
            "part.xml",
            "<scene version=\"3.0.0\">\n<float name=\"b\" value=\"$spp\"/>\n</scene>\n",
        );
        let main = write(
            dir.path(),
            "main.xml",
            "<scene version=\"3.0.0\">\n<default name=\"spp\" value=\"16\"/>\n\
             <integer name=\"a\" value=\"$spp$spp\"/>\n<include filename=\"part.xml\"/>\n</scene>\n",
        );
        let d = read(&main, &[]).unwrap();
        assert_eq!(d.root.children.len(), 2);
        assert_eq!(d.root.children[0].attr("value"), Some("1616"));
        assert_eq!(d.root.children[0].at.line, 3);
        assert_eq!(d.root.children[1].attr("value"), Some("16"));
        assert_eq!(d.root.children[1].at.line, 2);
        assert!(d.root.children[1].at.file.ends_with("part.xml"));
        // -D overrides the default
        let d = read(&main, &[("spp".into(), "4".into())]).unwrap();
        assert_eq!(d.root.children[0].attr("value"), Some("44"));
        // A parameter the scene does not know
        let e = read(&main, &[("sp".into(), "4".into())])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("main.xml:1: <scene>: parameter `sp` was given"),
            "{e}"
        );
    }

    #[test]
    fn mistakes_name_file_line_and_element() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(
            dir.path(),
            "a.xml",
            "<scene version=\"3.0.0\">\n\n<float name=\"x\" value=\"$q\"/>\n</scene>",
        );
        let e = read(&p, &[]).unwrap_err().to_string();
        assert!(e.ends_with("a.xml:3: <float name=\"x\">: `$q` has no value: declare <default name=\"q\" value=\"...\"/> or give -D q=..."), "{e}");
        let p = write(dir.path(), "b.xml", "<scene version=\"0.6.0\"/>");
        let e = read(&p, &[]).unwrap_err().to_string();
        assert!(e.contains("b.xml:1: <scene>: version=\"0.6.0\""), "{e}");
        let p = write(
            dir.path(),
            "c.xml",
            "<scene version=\"3.0.0\">\n<float name=\"x\">\n</scene>",
        );
        let e = read(&p, &[]).unwrap_err().to_string();
        assert!(e.contains("c.xml:3: not well-formed XML"), "{e}");
        let p = write(
            dir.path(),
            "d.xml",
            "<scene version=\"3.0.0\">\n<include filename=\"d.xml\"/>\n</scene>",
        );
        let e = read(&p, &[]).unwrap_err().to_string();
        assert!(
            e.contains("d.xml:2: <include>: includes nest deeper"),
            "{e}"
        );
    }
}
