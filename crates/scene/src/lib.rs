//! # voltrace-scene
//!
//! Scene files (TOML) in two stages, as pbrt does: [`parse`] reads the text into a
//! [`SceneDesc`] (plain serde data, unknown keys rejected), then [`build`] validates it
//! and makes the runtime [`Scene`](voltrace_render::Scene), loading density files and
//! running generators. Every error is a [`SceneError`] that reads
//! `file:line: key: what is wrong`. A [`job`] is a scene with what a caller sets over
//! its file (overrides, the animation frame, the pixels to render), the one path the
//! command line and the Python module share. An [`animation`]'s camera path reports a
//! frame whose camera is invalid as a [`CameraPathError`].
//!
//! # Example
//! ```
//! let text = r#"
//! [render]
//! width = 8
//! height = 8
//! [camera]
//! position = [0.5, -2.0, 0.5]
//! look_at = [0.5, 0.5, 0.5]
//! [[light]]
//! type = "directional"
//! direction = [0.0, 0.0, 1.0]
//! [[medium]]
//! kappa = 4.0
//! density = { type = "constant", value = 1.0 }
//! "#;
//! let loaded = voltrace_scene::load_str(text, std::path::Path::new("inline.toml"), std::path::Path::new("."))?;
//! assert_eq!(loaded.settings.width, 8);
//! let bad = voltrace_scene::load_str("[camera]\nfovv = 3\n", "bad.toml".as_ref(), ".".as_ref());
//! assert!(bad.unwrap_err().to_string().starts_with("bad.toml:2: camera.fovv: unknown field"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

pub mod animation;
mod build;
mod checks;
pub mod desc;
pub mod edit;
mod error;
mod images;
pub mod job;
pub mod particles;

pub use animation::CameraPathError;
pub use build::{build, LoadedScene, OutputSettings};
pub use desc::{SceneDesc, ToneCurve};
pub use error::{SceneError, Source};
pub use voltrace_toml::{deserialize_toml, locate_key, TomlErrorAt};

use std::path::Path;

/// Reads and parses a scene file into its description.
pub fn parse(text: &str, file: &Path) -> Result<SceneDesc, SceneError> {
    parse_toml(text, file)
}

/// [`deserialize_toml`] for scene and particle files: errors as `file:line: key: message`.
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    file: &Path,
) -> Result<T, SceneError> {
    deserialize_toml(text).map_err(|e| SceneError {
        file: file.to_owned(),
        line: e.line,
        key: e.key,
        message: e.message,
    })
}

/// Reads, parses and builds the scene file at `path`; relative paths inside it are
/// taken from its folder.
pub fn load(path: &Path) -> Result<LoadedScene, SceneError> {
    load_with(path, |_| {})
}

/// As [`load`], letting the caller change the description before it is built
/// (command-line overrides).
pub fn load_with(
    path: &Path,
    tweak: impl FnOnce(&mut SceneDesc),
) -> Result<LoadedScene, SceneError> {
    load_frame_with(path, None, tweak)
}

/// Reads the UTF-8 text file `path` (a `what`); a byte that is not UTF-8 is an error at
/// its line.
pub(crate) fn read_text(path: &Path, what: &str) -> Result<String, SceneError> {
    voltrace_core::input::read_text(path).map_err(|e| {
        let (line, message) = match e {
            voltrace_core::input::TextError::NotUtf8 { line, column, byte } => (
                Some(line),
                format!("column {column}: byte 0x{byte:02X} is not UTF-8 (the {what} must be UTF-8 text)"),
            ),
            e => (None, format!("cannot read {what}: {e}")),
        };
        SceneError {
            file: path.to_owned(),
            line,
            key: None,
            message,
        }
    })
}

/// As [`load_with`], for frame `frame` of an animation: every `{frame}` in the file's
/// text becomes the frame number, `{frame:04}` the number padded to 4 digits (any
/// width), before it is parsed, so density files, particle frames or any value can
/// follow the frame. Without a frame the text is used as it is.
pub fn load_frame_with(
    path: &Path,
    frame: Option<usize>,
    tweak: impl FnOnce(&mut SceneDesc),
) -> Result<LoadedScene, SceneError> {
    let text = read_text(path, "scene file")?;
    let text = match frame {
        Some(n) => substitute_frame(&text, n),
        None => text,
    };
    let mut desc = parse(&text, path)?;
    tweak(&mut desc);
    let base = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    build(
        &desc,
        &Source {
            file: path,
            text: &text,
        },
        base,
    )
}

/// Whether scene text names the frame (`{frame}` or `{frame:0N}`).
pub fn has_frame_placeholder(text: &str) -> bool {
    text.contains("{frame}") || text.contains("{frame:")
}

/// Replaces `{frame}` with `n` and `{frame:0W}` with `n` zero-padded to W digits.
pub fn substitute_frame(text: &str, n: usize) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = rest.find("{frame") {
        out.push_str(&rest[..i]);
        let after = &rest[i + "{frame".len()..];
        if let Some(tail) = after.strip_prefix('}') {
            out.push_str(&n.to_string());
            rest = tail;
            continue;
        }
        let width = after
            .strip_prefix(":0")
            .and_then(|w| w.split_once('}'))
            .and_then(|(w, tail)| w.parse::<usize>().ok().map(|w| (w, tail)));
        match width {
            Some((w, tail)) => {
                out.push_str(&format!("{n:0w$}"));
                rest = tail;
            }
            None => {
                out.push_str("{frame");
                rest = after;
            }
        }
    }
    out.push_str(rest);
    out
}

/// Parses and builds scene text; relative paths are taken from `base`.
pub fn load_str(text: &str, file: &Path, base: &Path) -> Result<LoadedScene, SceneError> {
    let desc = parse(text, file)?;
    build(&desc, &Source { file, text }, base)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_placeholders() {
        assert_eq!(
            substitute_frame("a_{frame:04}.npy {frame} x", 7),
            "a_0007.npy 7 x"
        );
        assert_eq!(
            substitute_frame("{frame:02}{frame:oops}", 123),
            "123{frame:oops}"
        );
        assert!(has_frame_placeholder("q_{frame:04}.npy") && !has_frame_placeholder("frame = 4"));
    }
}
