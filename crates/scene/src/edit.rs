//! Look development on a loaded scene: a key of its file (`camera.position`,
//! `light[0].elevation`, `medium[0].kappa`, ...) set to a new value and the scene built
//! again around it, keeping the media when the key is not theirs. The file is kept as a
//! `toml_edit` document, so that [`EditableScene::text`] writes the original's comments
//! and layout with the changed values, and every value is checked by the same code,
//! with the same messages, as when the file is loaded.

use crate::build::{build_media, build_without_media};
use crate::job::{JobError, Overrides, RenderJob};
use crate::{error::Source, parse, substitute_frame, SceneError};
use std::path::{Path, PathBuf};
use toml_edit::{DocumentMut, Item};

/// What a [`EditableScene::set`] changed, and so what a renderer must redo.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Change {
    /// The camera, the image or the output (`camera`, `render`, `output`): pass 2 only,
    /// unless the integrator, its light grid settings or its step changed, which
    /// [`voltrace_render::Integrator::fits`] tells.
    View,
    /// The lights, surfaces or background: pass 1 again, the media kept.
    Lights,
    /// A medium: it is built again (density files read again) and pass 1 too.
    Media,
}

/// A scene file's text with the caller's settings over it, from which its
/// [`RenderJob`] is built again after each [`EditableScene::set`].
#[derive(Clone, Debug)]
pub struct EditableScene {
    doc: DocumentMut,
    /// Names the scene in errors.
    file: PathBuf,
    /// Where relative paths inside it start.
    base: PathBuf,
    frame: Option<usize>,
    overrides: Overrides,
}

impl EditableScene {
    /// Reads the scene file at `path` and builds it as [`RenderJob::load`] does.
    pub fn load(
        path: &Path,
        frame: Option<usize>,
        overrides: Overrides,
    ) -> Result<(Self, RenderJob), JobError> {
        let text = crate::read_text(path, "scene file")?;
        let base = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        Self::from_text(&text, path, base, frame, overrides)
    }

    /// A scene from its text; `file` names it in errors, relative paths start at
    /// `base`; `frame` and `overrides` as for [`RenderJob::load`].
    pub fn from_text(
        text: &str,
        file: &Path,
        base: &Path,
        frame: Option<usize>,
        overrides: Overrides,
    ) -> Result<(Self, RenderJob), JobError> {
        let doc: DocumentMut = text.parse().map_err(|e: toml_edit::TomlError| {
            // The parser's own located message, as `load` gives it
            match crate::parse(text, file) {
                Err(e) => e,
                Ok(_) => SceneError {
                    file: file.to_owned(),
                    line: None,
                    key: None,
                    message: e.message().to_owned(),
                },
            }
        })?;
        let editable = EditableScene {
            doc,
            file: file.to_owned(),
            base: base.to_owned(),
            frame,
            overrides,
        };
        let job = editable.build(&editable.doc, None).map_err(|(e, _)| e)?;
        Ok((editable, job))
    }

    /// Sets `key` (a dotted path as errors write it: `camera.fov`, `light[1].color`)
    /// to `value` and builds `job` again. A value the scene rejects is an error in the
    /// file's terms and leaves both as they were. A `render` key also replaces the
    /// override of that key.
    pub fn set(
        &mut self,
        job: &mut RenderJob,
        key: &str,
        value: toml_edit::Value,
    ) -> Result<Change, JobError> {
        let (doc, change) = self.edited(key, value)?;
        let mut overrides = self.overrides.clone();
        clear_override(&mut overrides, key);
        let keep = (change != Change::Media).then(|| std::mem::take(&mut job.loaded.scene.media));
        let saved = std::mem::replace(&mut self.overrides, overrides);
        match self.build(&doc, keep) {
            Ok(new) => {
                *job = new;
                self.doc = doc;
                Ok(change)
            }
            Err((e, media)) => {
                self.overrides = saved;
                if let Some(m) = media {
                    job.loaded.scene.media = m;
                }
                Err(e)
            }
        }
    }

    /// Sets `key` in the text alone: the caller has changed the built scene to match
    /// (a medium's `kappa` or `albedo` changed in place, without reading its density
    /// again). The text must still build.
    pub fn record(&mut self, key: &str, value: toml_edit::Value) -> Result<(), JobError> {
        let (doc, _) = self.edited(key, value)?;
        let text = doc.to_string();
        let text = self.substituted(&text);
        parse(&text, &self.file)?;
        self.doc = doc;
        Ok(())
    }

    /// The scene file's text with the values set so far, comments and layout kept.
    pub fn text(&self) -> String {
        self.doc.to_string()
    }

    /// The file the scene came from (its name in errors).
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// The document with `key` set, and what that changes.
    fn edited(
        &self,
        key: &str,
        value: toml_edit::Value,
    ) -> Result<(DocumentMut, Change), JobError> {
        let bad = |message: String| SceneError {
            file: self.file.clone(),
            line: None,
            key: Some(key.to_owned()),
            message,
        };
        let path = key_path(key).map_err(bad)?;
        let mut doc = self.doc.clone();
        let mut item = doc.as_item_mut();
        for (i, step) in path.iter().enumerate() {
            let at = || join(&path[..i]);
            item = match step {
                Step::Key(k) => {
                    if !(item.is_table_like() || item.is_none()) {
                        return Err(bad(format!("{}: is not a table", at())).into());
                    }
                    item.get_mut(k.as_str()).expect("a table takes any key")
                }
                Step::Index(n) => {
                    let len = match &*item {
                        Item::ArrayOfTables(a) => a.len(),
                        Item::Value(toml_edit::Value::Array(a)) => a.len(),
                        _ => return Err(bad(format!("{}: is not a list", at())).into()),
                    };
                    item.get_mut(*n).ok_or_else(|| {
                        bad(format!(
                            "{}: has {len} entries (from 0 to {})",
                            at(),
                            len.saturating_sub(1)
                        ))
                    })?
                }
            };
        }
        if item.is_table() || item.is_array_of_tables() || item.is_inline_table() {
            return Err(bad("names a table: set one of its keys".into()).into());
        }
        // The old value's spacing and trailing comment stay
        let mut value = value;
        if let Some(old) = item.as_value() {
            *value.decor_mut() = old.decor().clone();
        }
        *item = Item::Value(value);
        let change = match &path[0] {
            Step::Key(k) if matches!(k.as_str(), "camera" | "render" | "output") => Change::View,
            Step::Key(k) if k == "medium" => Change::Media,
            _ => Change::Lights,
        };
        Ok((doc, change))
    }

    fn substituted(&self, text: &str) -> String {
        match self.frame {
            Some(n) => substitute_frame(text, n),
            None => text.to_owned(),
        }
    }

    /// The job of `doc`, its media built again or given; on an error the given media
    /// come back.
    #[allow(clippy::type_complexity)]
    fn build(
        &self,
        doc: &DocumentMut,
        media: Option<Vec<voltrace_media::Medium>>,
    ) -> Result<RenderJob, (JobError, Option<Vec<voltrace_media::Medium>>)> {
        let text = self.substituted(&doc.to_string());
        let src = Source {
            file: &self.file,
            text: &text,
        };
        let built = (|| {
            let mut desc = parse(&text, &self.file)?;
            self.overrides.apply(&mut desc);
            let loaded = build_without_media(&desc, &src, &self.base)?;
            Ok::<_, SceneError>((desc, loaded))
        })();
        let (desc, loaded) = match built {
            Ok(b) => b,
            Err(e) => return Err((e.into(), media)),
        };
        // The frame's camera and seed first (they do not depend on the media), so that
        // an error there still gives the kept media back
        let mut job = match RenderJob::at_frame(loaded, self.frame, &self.file) {
            Ok(job) => job,
            Err(e) => return Err((e, media)),
        };
        job.loaded.scene.media = match media {
            Some(m) => m,
            None => build_media(&desc, &src, &self.base).map_err(|e| (e.into(), None))?,
        };
        Ok(job)
    }
}

/// One step of a key path: a table's key or a list's index.
#[derive(Clone, Debug, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

/// `light[0].color` as [`Step`]s.
fn key_path(key: &str) -> Result<Vec<Step>, String> {
    let syntax = || "expected a dotted key such as camera.fov or light[0].color".to_owned();
    let mut path = Vec::new();
    for part in key.split('.') {
        let (name, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(syntax());
        }
        path.push(Step::Key(name.to_owned()));
        while !rest.is_empty() {
            let close = rest.find(']').ok_or_else(syntax)?;
            let index = rest[1..close].parse().map_err(|_| syntax())?;
            path.push(Step::Index(index));
            rest = &rest[close + 1..];
            if !(rest.is_empty() || rest.starts_with('[')) {
                return Err(syntax());
            }
        }
    }
    Ok(path)
}

/// Steps written back as a key.
fn join(path: &[Step]) -> String {
    let mut s = String::new();
    for step in path {
        match step {
            Step::Key(k) if s.is_empty() => s.push_str(k),
            Step::Key(k) => {
                s.push('.');
                s.push_str(k);
            }
            Step::Index(n) => s.push_str(&format!("[{n}]")),
        }
    }
    s
}

/// Drops the override of a `render` key that was set.
fn clear_override(o: &mut Overrides, key: &str) {
    match key {
        "render.width" => o.width = None,
        "render.height" => o.height = None,
        "render.spp" => o.spp = None,
        "render.seed" => o.seed = None,
        "render.step" => o.step = None,
        "render.integrator" => o.integrator = None,
        "render.max_depth" => o.max_depth = None,
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENE: &str = r#"# a small cloud
[render]
width = 8
height = 6
spp = 1

[camera]
position = [0.5, -2.0, 0.5] # in front
look_at = [0.5, 0.5, 0.5]

[[light]]
type = "directional"
direction = [0.0, 0.0, 1.0]

[[medium]]
kappa = 4.0
density = { type = "constant", value = 1.0 }
"#;

    fn load(overrides: Overrides) -> (EditableScene, RenderJob) {
        EditableScene::from_text(SCENE, "cloud.toml".as_ref(), ".".as_ref(), None, overrides)
            .unwrap()
    }

    fn value(text: &str) -> toml_edit::Value {
        text.parse().unwrap()
    }

    #[test]
    fn a_camera_key_moves_the_camera_and_keeps_the_media_and_comments() {
        let (mut e, mut job) = load(Overrides::default());
        let density = match &job.loaded.scene.media[0] {
            voltrace_media::Medium::Grid(m) => m.density.clone(),
            _ => unreachable!(),
        };
        let change = e
            .set(&mut job, "camera.position", value("[0.5, -3.0, 0.5]"))
            .unwrap();
        assert_eq!(change, Change::View);
        let eye = job.loaded.scene.camera.ray(0.5, 0.5).o;
        assert!((eye.y + 3.0).abs() < 1e-5, "{eye}");
        // The same density grid, not one read again
        match &job.loaded.scene.media[0] {
            voltrace_media::Medium::Grid(m) => {
                assert!(std::sync::Arc::ptr_eq(&m.density, &density))
            }
            _ => unreachable!(),
        }
        let text = e.text();
        assert!(text.starts_with("# a small cloud\n"), "{text}");
        assert!(
            text.contains("position = [0.5, -3.0, 0.5] # in front"),
            "{text}"
        );
    }

    #[test]
    fn keys_say_what_they_change() {
        let (mut e, mut job) = load(Overrides::default());
        assert_eq!(
            e.set(&mut job, "light[0].irradiance", value("2.0"))
                .unwrap(),
            Change::Lights
        );
        assert_eq!(
            e.set(&mut job, "medium[0].kappa", value("8.0")).unwrap(),
            Change::Media
        );
        match &job.loaded.scene.media[0] {
            voltrace_media::Medium::Grid(m) => assert_eq!(m.kappa, 8.0),
            _ => unreachable!(),
        }
        // A new key in an existing table
        assert_eq!(
            e.set(&mut job, "camera.fov", value("20.0")).unwrap(),
            Change::View
        );
        assert!(e.text().contains("fov = 20.0"));
    }

    /// The lens keys (as Python's `Scene.set("camera.aperture", ...)` sets them) reach
    /// the camera, and a bad one is the file's error naming the key.
    #[test]
    fn lens_keys_set_the_camera_lens() {
        let (mut e, mut job) = load(Overrides::default());
        assert!(job.loaded.scene.camera.is_pinhole());
        e.set(&mut job, "camera.aperture", value("0.05")).unwrap();
        e.set(&mut job, "camera.focus_distance", value("1.5"))
            .unwrap();
        let lens = job.loaded.scene.camera.lens();
        assert_eq!((lens.radius(), lens.focus_distance()), (0.05, Some(1.5)));
        let err = e
            .set(&mut job, "camera.aperture", value("-1.0"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("camera.aperture: aperture = -1"), "{err}");
        assert_eq!(job.loaded.scene.camera.lens().radius(), 0.05);
    }

    #[test]
    fn a_bad_value_is_the_file_error_and_changes_nothing() {
        let (mut e, mut job) = load(Overrides::default());
        let before = e.text();
        let err = e
            .set(&mut job, "camera.fov", value("-5.0"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("camera.fov"), "{err}");
        let err = e
            .set(&mut job, "light[3].color", value("1.0"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("light: has 1 entries (from 0 to 0)"), "{err}");
        let err = e
            .set(&mut job, "camera.lens", value("1.0"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("camera.lens: unknown field"), "{err}");
        let err = e
            .set(&mut job, "camera", value("1.0"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("set one of its keys"), "{err}");
        let err = e
            .set(&mut job, "medium[0].kappa", value("-1.0"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("medium[0].kappa"), "{err}");
        let err = e
            .set(&mut job, "camera..fov", value("1.0"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("expected a dotted key"), "{err}");
        assert_eq!(e.text(), before);
        // The media survive a failed set that kept them
        assert_eq!(job.loaded.scene.media.len(), 1);
    }

    #[test]
    fn setting_a_render_key_replaces_its_override() {
        let o = Overrides {
            width: Some(4),
            ..Overrides::default()
        };
        let (mut e, mut job) = load(o);
        assert_eq!(job.loaded.settings.width, 4);
        e.set(&mut job, "render.height", value("3")).unwrap();
        assert_eq!(
            (job.loaded.settings.width, job.loaded.settings.height),
            (4, 3)
        );
        e.set(&mut job, "render.width", value("10")).unwrap();
        assert_eq!(job.loaded.settings.width, 10);
    }

    #[test]
    fn key_paths_parse() {
        assert_eq!(
            key_path("light[2].color").unwrap(),
            vec![
                Step::Key("light".into()),
                Step::Index(2),
                Step::Key("color".into())
            ]
        );
        for bad in ["", "a.", "[0]", "a[x]", "a[0]b", "a b"] {
            assert!(key_path(bad).is_err(), "{bad}");
        }
        assert_eq!(join(&key_path("light[2].color").unwrap()), "light[2].color");
    }
}
