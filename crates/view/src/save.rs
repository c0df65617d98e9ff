//! Saving a look: the scene text as edited beside the scene file, and the image as a
//! PNG and an EXR written as `voltrace render` writes them.

use crate::session::{Session, SessionError};
use std::path::{Path, PathBuf};
use voltrace_render::Film;

/// Writes `NAME.toml`, `NAME.png` and `NAME.exr` beside the session's scene file.
/// `name` is checked already (a plain name). The scene file itself is never
/// overwritten.
pub fn save(
    session: &Session,
    name: &str,
    film: &Film,
) -> Result<(Vec<PathBuf>, String), SessionError> {
    let dir = session
        .file()
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_owned();
    let toml = dir.join(format!("{name}.toml"));
    let png = dir.join(format!("{name}.png"));
    let exr = dir.join(format!("{name}.exr"));
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same(&toml, session.file()) {
        return Err(SessionError::Save(format!(
            "save {name:?}: that is the scene file itself; choose another name"
        )));
    }
    let err = |path: &Path, e: &dyn std::fmt::Display| {
        SessionError::Save(format!("{}: cannot write: {e}", path.display()))
    };
    // The scene text: to a temporary file, then renamed into place
    let tmp = dir.join(format!(".{name}.toml.tmp-{}", std::process::id()));
    std::fs::write(&tmp, session.text()).map_err(|e| err(&tmp, &e))?;
    std::fs::rename(&tmp, &toml).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        err(&toml, &e)
    })?;
    let loaded = session.loaded();
    loaded.write_png(&png, film).map_err(|e| err(&png, &e))?;
    loaded.write_exr(&exr, film).map_err(|e| err(&exr, &e))?;
    let mut command = format!("voltrace render {} -o {}", toml.display(), png.display());
    let size = session.size();
    if let Some(w) = size.width {
        command.push_str(&format!(" --width {w}"));
    }
    if let Some(h) = size.height {
        command.push_str(&format!(" --height {h}"));
    }
    if let Some(f) = session.frame() {
        command.push_str(&format!(" --frames {f}"));
    }
    Ok((vec![toml, png, exr], command))
}
