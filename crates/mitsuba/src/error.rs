//! Errors that say where: `file:line: <element>: what is wrong`.

use std::fmt;
use std::path::PathBuf;
use std::sync::Arc;

/// Where an element stands: its file and 1-based line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct At {
    /// The XML file.
    pub file: Arc<PathBuf>,
    /// 1-based line of the element's start tag.
    pub line: usize,
}

impl fmt::Display for At {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.file.display(), self.line)
    }
}

/// Something is wrong with a Mitsuba scene file or what it refers to.
#[derive(Debug, thiserror::Error)]
pub enum MitsubaError {
    /// A file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The text is not well-formed XML.
    #[error("{}:{line}: not well-formed XML: {message}", file.display())]
    Xml {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// The parser's message.
        message: String,
    },
    /// An element is wrong, unsupported or refers to something missing.
    #[error("{at}: {element}: {message}")]
    Element {
        /// Where the element is.
        at: At,
        /// The element as written, shortened (`<bsdf type="plastic">`).
        element: String,
        /// What is wrong, and what is supported where it is not.
        message: String,
    },
    /// The voltrace scene made from the file did not build (a value out of range).
    #[error("{at}: {element}: {message}")]
    Build {
        /// The element the failing part of the scene came from.
        at: At,
        /// That element, shortened.
        element: String,
        /// voltrace's message, with the key of the scene description it concerns.
        message: String,
    },
}
