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
    /// An error at `key` (a path like `medium[0].albedo`), located to its line; the
    /// message is a string or any error's `Display` text.
    pub fn error(&self, key: &str, message: impl fmt::Display) -> SceneError {
        SceneError {
            file: self.file.to_owned(),
            line: voltrace_toml::locate_key(self.text, key),
            key: Some(key.to_owned()),
            message: message.to_string(),
        }
    }
}
