//! # voltrace-mitsuba
//!
//! Mitsuba 3 XML scene files for voltrace. [`read`] parses a file in two stages: the
//! XML layer ([`xml`]: `<default>`, `$name` parameters, `<include>`, `<path>`) and the
//! plugin layer ([`plugin`]: typed parameters, `id` / `<ref>`, `<transform>`,
//! `<rgb>` / `<spectrum>`), then maps each plugin to voltrace's scene description
//! ([`SceneDesc`], the same one a TOML scene becomes). [`load_with`] builds it. Every
//! error reads `file:line: <element>: what is wrong`; a plugin or parameter voltrace
//! does not support is an error that says what is supported, never a silently
//! different image. `docs/MITSUBA.md` documents the mapping plugin by plugin.
//!
//! # Example
//! ```
//! let dir = tempfile::tempdir()?;
//! let path = dir.path().join("s.xml");
//! let sensor = r#"<sensor type="perspective">
//!     <float name="fov" value="40"/>
//!     <transform name="to_world"><lookat origin="0, -3, 0" target="0, 0, 0" up="0, 0, 1"/></transform>
//!     <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/>
//!       <rfilter type="box"/></film>
//!     <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
//!   </sensor>"#;
//! std::fs::write(&path, format!(r#"<scene version="3.0.0">
//!   <default name="spp" value="16"/>
//!   {sensor}
//!   <emitter type="constant"/>
//! </scene>"#))?;
//! let loaded = voltrace_mitsuba::load_with(&path, &[("spp".into(), "4".into())], |_| {})?;
//! assert_eq!(loaded.settings.spp, 4);
//! std::fs::write(&path, format!(r#"<scene version="3.0.0">
//!   <default name="spp" value="16"/>
//!   {sensor}
//!   <shape type="sphere"><bsdf type="principled"/></shape>
//! </scene>"#))?;
//! let e = voltrace_mitsuba::read(&path, &[]).unwrap_err().to_string();
//! assert!(e.ends_with("s.xml:10: <bsdf type=\"principled\">: bsdf \"principled\" is not supported yet \
//!     (supported: diffuse, conductor, roughconductor, dielectric, roughdielectric, thindielectric, \
//!     plastic, roughplastic, twosided around the opaque ones, null)"), "{e}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

mod error;
mod map;
pub mod plugin;
mod spectrum;
pub mod transform;
pub mod xml;

pub use error::{At, MitsubaError};
pub use map::Origins;

use std::path::Path;
use voltrace_scene::{LoadedScene, SceneDesc, SceneError, Source};

/// A Mitsuba scene as voltrace's description, and which element each part came from.
#[derive(Debug)]
pub struct Imported {
    /// The scene description.
    pub desc: SceneDesc,
    /// Where each part came from, for messages.
    pub origins: Origins,
}

/// Whether `path` names a Mitsuba scene (its extension is `.xml`).
pub fn is_mitsuba(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("xml"))
}

/// Reads the Mitsuba scene at `path`, `params` (`name`, `value`) overriding its
/// `<default>`s (`-D name=value`), into voltrace's scene description.
pub fn read(path: &Path, params: &[(String, String)]) -> Result<Imported, MitsubaError> {
    let doc = xml::read(path, params)?;
    let (desc, origins) = map::scene(&doc)?;
    Ok(Imported { desc, origins })
}

/// Reads and builds the Mitsuba scene at `path`; `tweak` changes the description
/// before it is built (command-line overrides). An error of the build names the XML
/// element the failing part came from.
pub fn load_with(
    path: &Path,
    params: &[(String, String)],
    tweak: impl FnOnce(&mut SceneDesc),
) -> Result<LoadedScene, MitsubaError> {
    let Imported { mut desc, origins } = read(path, params)?;
    tweak(&mut desc);
    let base = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    voltrace_scene::build(
        &desc,
        &Source {
            file: path,
            text: "",
        },
        base,
    )
    .map_err(|e| located(e, path, &origins))
}

/// A build error at the element its key came from.
fn located(e: SceneError, path: &Path, origins: &Origins) -> MitsubaError {
    let key = e.key.clone().unwrap_or_default();
    let message = match &e.key {
        Some(k) => format!("{}: {k}: {}", "voltrace", e.message),
        None => e.message.clone(),
    };
    match origins.find(&key) {
        Some((at, element)) => MitsubaError::Build {
            at: at.clone(),
            element: element.to_owned(),
            message,
        },
        None => MitsubaError::Build {
            at: At {
                file: std::sync::Arc::new(path.to_owned()),
                line: 1,
            },
            element: "<scene>".into(),
            message,
        },
    }
}

/// Parses `-D name=value` arguments.
pub fn parse_define(s: &str) -> Result<(String, String), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("\"{s}\": expected NAME=VALUE"))?;
    if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err(format!(
            "\"{name}\": a parameter name is letters, digits and _"
        ));
    }
    Ok((name.to_owned(), value.to_owned()))
}
