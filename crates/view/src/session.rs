//! One viewer connection's scene: the scene text as edited (toml_edit), the scene built
//! from it, and what is kept between renders: pass 1 (the light grids) and P1's
//! solution while neither the lights nor the media change, the media themselves while
//! only the camera, lights or display change (they are not loaded again).
//!
//! Every image is rendered exactly as `voltrace render` renders the scene text shown
//! (same passes, same settings, same seed): a saved scene renders on the command line
//! to the image the viewer showed, bit for bit.

use crate::edit::{self, ScenePrior};
use crate::protocol::{FrameInfo, Op};
use crate::state::{CameraState, ViewState};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;
use toml_edit::DocumentMut;
use voltrace_render::{
    Film, Integrator, LightPass, Prepared, RenderError, RenderSettings, SingleScatter,
};
use voltrace_scene::{LoadedScene, SceneDesc};

/// Why a session could not open or change.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// The scene file (its `file:line: key: ...` message).
    #[error(transparent)]
    Scene(#[from] voltrace_scene::SceneError),
    /// A frame's camera or the like.
    #[error(transparent)]
    Job(#[from] voltrace_scene::job::JobError),
    /// The scene file is not TOML toml_edit can keep the layout of.
    #[error("{0}: {1}")]
    Toml(PathBuf, String),
    /// An edit that does not apply to this scene.
    #[error(transparent)]
    Edit(#[from] edit::EditError),
    /// Rendering failed.
    #[error("rendering failed: {0}")]
    Render(#[from] RenderError),
    /// Writing a saved file failed.
    #[error("{0}")]
    Save(String),
}

/// The size of the viewer's full frames, over the scene's (`voltrace view --width`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ViewSize {
    /// Overrides `render.width`.
    pub width: Option<usize>,
    /// Overrides `render.height`.
    pub height: Option<usize>,
}

/// One image a render stage made, with what the page is told about it.
pub struct Stage {
    /// The image as PNG (the scene's exposure and tone curve).
    pub png: Vec<u8>,
    /// Its header (the id and `ms` are filled in by the caller).
    pub info: FrameInfo,
}

/// What renders have kept: pass 1 and P1's solution, each with the key of what it was
/// built from.
#[derive(Default)]
struct Cache {
    /// Pass 1 of the integrator, with the key of what it was built from.
    prepared: Option<(String, Arc<Prepared>)>,
    /// Milliseconds of the last pass 1 (with P1's solve for p1).
    pass_ms: Option<f64>,
    /// Milliseconds of the last full-size eye pass, by integrator name.
    eye_ms: Vec<(&'static str, f64)>,
}

/// A viewer session: the scene being looked at and changed.
pub struct Session {
    /// The scene file.
    file: PathBuf,
    /// The scene text, as edited.
    doc: DocumentMut,
    /// What the file said, for edits that restore it.
    prior: ScenePrior,
    /// The viewer's image size over the scene's.
    size: ViewSize,
    /// Whether the text names the frame (`{frame}`).
    per_frame: bool,
    /// The frame chosen, if any.
    frame: Option<usize>,
    /// Whether the camera follows the keyframes (a frame was chosen and the camera not
    /// moved since).
    keyframed: bool,
    /// The description last built.
    desc: SceneDesc,
    /// The scene last built.
    loaded: LoadedScene,
    /// The key of the media built (their description and frame).
    media_key: String,
    cache: Cache,
    /// The last complete image of the current settings (what a save writes).
    finished: Option<Film>,
}

/// The debug text of a value: the cache keys.
fn key_of(parts: &[&dyn std::fmt::Debug]) -> String {
    parts
        .iter()
        .map(|p| format!("{p:?}"))
        .collect::<Vec<_>>()
        .join("|")
}

/// Milliseconds since `t`.
fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

impl Session {
    /// Opens the scene file at `file`.
    pub fn open(file: &Path, size: ViewSize) -> Result<Self, SessionError> {
        let text = voltrace_core::input::read_text(file)
            .map_err(|e| SessionError::Toml(file.to_owned(), format!("cannot read: {e}")))?;
        let doc: DocumentMut = text.parse().map_err(|e: toml_edit::TomlError| {
            SessionError::Toml(file.to_owned(), e.to_string())
        })?;
        let per_frame = voltrace_scene::has_frame_placeholder(&text);
        let desc = Self::describe(file, &text, per_frame, None, size)?;
        let prior = ScenePrior {
            integrator: desc.render.integrator.clone(),
            spp: desc.render.spp,
        };
        let loaded = Self::build(file, &text, per_frame, None, &desc, true)?;
        let media_key = key_of(&[&desc.media]);
        Ok(Session {
            file: file.to_owned(),
            doc,
            prior,
            size,
            per_frame,
            frame: None,
            keyframed: false,
            desc,
            loaded,
            media_key,
            cache: Cache::default(),
            finished: None,
        })
    }

    /// The scene file.
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// The scene text as edited.
    pub fn text(&self) -> String {
        self.doc.to_string()
    }

    /// The scene as built now.
    pub fn loaded(&self) -> &LoadedScene {
        &self.loaded
    }

    /// The frame shown, if one was chosen.
    pub fn frame(&self) -> Option<usize> {
        self.frame
    }

    /// The description of `text` at `frame` with the viewer's size.
    fn describe(
        file: &Path,
        text: &str,
        per_frame: bool,
        frame: Option<usize>,
        size: ViewSize,
    ) -> Result<SceneDesc, SessionError> {
        let text = Self::frame_text(text, per_frame, frame);
        let mut desc = voltrace_scene::parse(&text, file)?;
        if let Some(w) = size.width {
            desc.render.width = w;
        }
        if let Some(h) = size.height {
            desc.render.height = h;
        }
        Ok(desc)
    }

    /// The text rendered at `frame`: `{frame}` substituted (the first frame without
    /// one), as `voltrace render --frames` does.
    fn frame_text(text: &str, per_frame: bool, frame: Option<usize>) -> String {
        match (per_frame, frame) {
            (true, Some(f)) => voltrace_scene::substitute_frame(text, f),
            (true, None) => voltrace_scene::substitute_frame(text, 0),
            _ => text.to_owned(),
        }
    }

    /// Builds `desc` (`with_media`: also its media, else none).
    fn build(
        file: &Path,
        text: &str,
        per_frame: bool,
        frame: Option<usize>,
        desc: &SceneDesc,
        with_media: bool,
    ) -> Result<LoadedScene, SessionError> {
        let text = Self::frame_text(text, per_frame, frame);
        let base = file
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let src = voltrace_scene::Source { file, text: &text };
        if with_media {
            return Ok(voltrace_scene::build(desc, &src, base)?);
        }
        let mut bare = desc.clone();
        bare.media.clear();
        Ok(voltrace_scene::build(&bare, &src, base)?)
    }

    /// Builds the scene from the text as edited, loading the media again only when
    /// their description (or the frame's text) changed, then shows the frame.
    fn rebuild(&mut self) -> Result<(), SessionError> {
        let text = self.doc.to_string();
        let desc = Self::describe(&self.file, &text, self.per_frame, self.frame, self.size)?;
        let frame_key = if self.per_frame { self.frame } else { None };
        let media_key = key_of(&[&desc.media, &frame_key]);
        let same_media = media_key == self.media_key;
        let mut loaded = Self::build(
            &self.file,
            &text,
            self.per_frame,
            self.frame,
            &desc,
            !same_media,
        )?;
        if let Some(f) = self.frame {
            // As `voltrace render --frames`: the keyframes' camera and the frame's seed
            let seed = loaded.settings.seed;
            if !self.keyframed {
                let camera = loaded.scene.camera;
                voltrace_scene::job::show_frame(&mut loaded, &self.file, f, seed)?;
                loaded.scene.camera = camera;
            } else {
                voltrace_scene::job::show_frame(&mut loaded, &self.file, f, seed)?;
            }
        }
        if same_media {
            loaded.scene.media = std::mem::take(&mut self.loaded.scene.media);
        }
        self.desc = desc;
        self.loaded = loaded;
        self.media_key = media_key;
        self.finished = None;
        Ok(())
    }

    /// Applies a change; on an error the scene stays as it was.
    pub fn apply(&mut self, op: &Op) -> Result<(), SessionError> {
        let before = self.doc.clone();
        let (frame, keyframed) = (self.frame, self.keyframed);
        let result = (|| {
            match op {
                Op::Frame { frame } => {
                    self.frame = Some(*frame);
                    self.keyframed = self.loaded.camera_path.is_some();
                }
                Op::Camera { .. } if self.loaded.camera_path.is_some() => {
                    // A moved camera leaves the keyframes: the file's [camera] is shown
                    self.frame = None;
                    self.keyframed = false;
                }
                _ => {}
            }
            edit::apply(&mut self.doc, op, &self.prior)?;
            self.rebuild()
        })();
        if result.is_err() {
            // The text and the view as they were; a failed build replaced nothing
            self.doc = before;
            self.frame = frame;
            self.keyframed = keyframed;
        }
        result
    }

    /// The page's controls and values.
    pub fn state(&self) -> ViewState {
        let c = &self.loaded.scene.camera;
        let d = &self.desc.camera;
        let first = d.keyframes.first();
        let look_at = if self.keyframed {
            // The keyframed camera: a point ahead at the distance the file's camera has
            let dist = d.position.zip(d.look_at).map_or(1.0, |(p, l)| {
                (glam::Vec3::from(p) - glam::Vec3::from(l)).length()
            });
            (c.position + c.forward() * dist).to_array()
        } else {
            d.look_at.or(first.map(|k| k.look_at)).unwrap_or([0.0; 3])
        };
        let fov = match c.projection {
            voltrace_media::Projection::Perspective { fov_y } => Some(fov_y.to_degrees()),
            _ => None,
        };
        let camera = CameraState {
            position: c.position.to_array(),
            look_at,
            up: d.up,
            fov,
        };
        let frames = match &self.loaded.camera_path {
            Some(p) => {
                let (a, b) = p.frames();
                Some([a.max(0.0).floor() as usize, b.max(0.0).ceil() as usize])
            }
            None if self.per_frame => Some([0, 100]),
            None => None,
        };
        let name = self
            .file
            .file_name()
            .map_or(String::new(), |n| n.to_string_lossy().into_owned());
        ViewState::of(&name, &self.desc, camera, frames, self.frame)
    }

    /// The settings of a coarse frame: a quarter of the width and height, one sample.
    fn coarse_settings(&self) -> RenderSettings {
        let s = self.loaded.settings;
        RenderSettings {
            width: s.width.div_ceil(4).max(1),
            height: s.height.div_ceil(4).max(1),
            spp: 1,
            window: None,
            ..s
        }
    }

    /// The light-pass key: what pass 1 depends on (lights, media, surfaces, the light
    /// grid settings, the step), not the camera or the display. For `single` scattering
    /// the media's albedo and phase function and the suns' irradiance and colour leave
    /// it too: its light grids hold optical depths only. (P1's light pass is of the
    /// delta-scaled medium, which they change, and its solve takes the light's power.)
    fn pass_key(&self, single: bool) -> String {
        let d = &self.desc;
        let frame_key = if self.per_frame { self.frame } else { None };
        let s = &self.loaded.settings;
        let (mut lights, mut media) = (d.lights.clone(), d.media.clone());
        if single {
            use voltrace_scene::desc::{LightDesc, PhaseDesc, Spectrum};
            for m in &mut media {
                m.albedo = Spectrum::Scalar(0.0);
                m.phase = PhaseDesc::Isotropic;
            }
            for l in &mut lights {
                if let LightDesc::Directional {
                    irradiance,
                    color,
                    temperature,
                    ..
                } = l
                {
                    (*irradiance, *color, *temperature) = (0.0, Spectrum::Scalar(0.0), None);
                }
            }
        }
        key_of(&[
            &lights,
            &media,
            &d.surfaces,
            &d.background,
            &frame_key,
            &s.light_grid,
            &s.step,
            &s.step_length,
        ])
    }

    /// The key of what pass 1 of the current integrator depends on.
    fn prepared_key(&self) -> String {
        match &self.loaded.integrator {
            Integrator::SingleScatter(_) => self.pass_key(true),
            other => format!("{}|{other:?}", self.pass_key(false)),
        }
    }

    /// Pass 1 (the light grids, P1's solution): kept, or built (and kept).
    fn prepared(
        &mut self,
        settings: &RenderSettings,
        cancel: &AtomicBool,
        reused: &mut Vec<String>,
        rebuilt: &mut Vec<String>,
    ) -> Result<Arc<Prepared>, SessionError> {
        let key = self.prepared_key();
        let (scene, integrator) = (&self.loaded.scene, &self.loaded.integrator);
        if let Some((k, p)) = &self.cache.prepared {
            if *k == key && integrator.fits(p, scene, settings) {
                reused.push("light pass".into());
                if matches!(integrator, Integrator::P1(_)) {
                    reused.push("p1 solve".into());
                }
                return Ok(p.clone());
            }
        }
        let p = Arc::new(integrator.prepare(scene, settings, cancel)?);
        let (pass_ms, solve_ms) = (p.light_pass_seconds * 1e3, p.solve_seconds * 1e3);
        rebuilt.push(format!("light pass {pass_ms:.0} ms"));
        if matches!(integrator, Integrator::P1(_)) {
            rebuilt.push(format!("p1 solve {solve_ms:.0} ms"));
        }
        self.cache.pass_ms = Some(pass_ms + solve_ms);
        self.cache.prepared = Some((key, p.clone()));
        Ok(p)
    }

    /// Pass 1 for `settings`, or `None` when `cancel` stopped it; `path` has none.
    fn prepared_for(
        &mut self,
        settings: &RenderSettings,
        cancel: &AtomicBool,
        reused: &mut Vec<String>,
        rebuilt: &mut Vec<String>,
    ) -> Result<Option<Arc<Prepared>>, SessionError> {
        settings.validate()?;
        let integrator = &self.loaded.integrator;
        let p = if matches!(integrator, Integrator::Path(_)) {
            integrator
                .prepare(&self.loaded.scene, settings, cancel)
                .map(Arc::new)?
        } else {
            integrator.check_scene(&self.loaded.scene, settings)?;
            match self.prepared(settings, cancel, reused, rebuilt) {
                Err(SessionError::Render(RenderError::Interrupted(_))) => return Ok(None),
                r => r?,
            }
        };
        Ok(Some(p))
    }

    /// Renders one image of the current scene with `settings` (pass 1 and P1's
    /// solution from the cache where they are still valid). `None`: cancelled.
    fn render_with(
        &mut self,
        settings: &RenderSettings,
        cancel: &AtomicBool,
        reused: &mut Vec<String>,
        rebuilt: &mut Vec<String>,
    ) -> Result<Option<Film>, SessionError> {
        let Some(prepared) = self.prepared_for(settings, cancel, reused, rebuilt)? else {
            return Ok(None);
        };
        let (film, stats) = self.loaded.integrator.render_prepared(
            &prepared,
            &self.loaded.scene,
            settings,
            &|_| {},
            cancel,
        )?;
        Ok((!stats.interrupted).then_some(film))
    }

    /// Whether pass 1 (and P1's solve) of the current scene is kept (`path` has none).
    fn pass_one_kept(&self) -> bool {
        if matches!(self.loaded.integrator, Integrator::Path(_)) {
            return true;
        }
        let key = self.prepared_key();
        let (scene, settings) = (&self.loaded.scene, &self.loaded.settings);
        self.cache
            .prepared
            .as_ref()
            .is_some_and(|(k, p)| *k == key && self.loaded.integrator.fits(p, scene, settings))
    }

    /// A coarse frame before pass 1 is built again: single scattering through light
    /// grids of a quarter of the resolution (a sixteenth of the columns), which take
    /// a few milliseconds. For `p1` it leaves out the multiple scattering until the
    /// full frame. `None`: cancelled.
    fn preview(
        &self,
        settings: &RenderSettings,
        cancel: &AtomicBool,
        rebuilt: &mut Vec<String>,
    ) -> Result<Option<Film>, SessionError> {
        settings.validate()?;
        let scene = &self.loaded.scene;
        // Only the two-pass and P1 integrators preview (a path render keeps no pass 1).
        self.loaded.integrator.check_scene(scene, settings)?;
        let mut grid = settings.light_grid;
        match grid.resolution {
            Some(r) => grid.resolution = Some(r.map(|n| (n / 4).max(2))),
            None => grid.scale = Some(grid.scale.unwrap_or(1.0) * 0.25),
        }
        let t = Instant::now();
        let h = voltrace_render::step_length(scene, settings);
        let pass = match LightPass::build_interruptible(scene, &grid, h, cancel) {
            Err(RenderError::Interrupted(_)) => return Ok(None),
            r => r?,
        };
        rebuilt.push(format!("coarse light pass {:.0} ms", ms(t)));
        if matches!(self.loaded.integrator, Integrator::P1(_)) {
            rebuilt.push("single scattering only".into());
        }
        let (film, stats) = SingleScatter.eye_pass_with(
            scene,
            settings,
            &pass,
            None,
            &|_| {},
            cancel,
            &mut |_, _| {},
        );
        Ok((!stats.interrupted).then_some(film))
    }

    /// The predicted milliseconds of a full frame now (`None`: not known yet).
    fn predicted_ms(&self) -> Option<f64> {
        let name = self.loaded.integrator.name();
        let eye = self
            .cache
            .eye_ms
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, t)| *t)?;
        let kept = self.pass_one_kept();
        Some(eye + if kept { 0.0 } else { self.cache.pass_ms? })
    }

    /// Renders the current scene progressively, calling `emit` with each image: a
    /// coarse one (a quarter size, one sample) first unless the full frame is
    /// predicted within 90 ms (it then comes within about 100 ms itself), then the
    /// full frame; for `path`, images at 1/16, 1/4 and all of the samples per pixel.
    /// Returns `false` when `cancel` stopped it.
    pub fn render(
        &mut self,
        cancel: &AtomicBool,
        emit: &mut dyn FnMut(Stage) -> bool,
    ) -> Result<bool, SessionError> {
        let full = self.loaded.settings;
        let is_path = matches!(self.loaded.integrator, Integrator::Path(_));
        let coarse_first = is_path || self.predicted_ms().is_none_or(|t| t > 90.0);
        // What this update computed again, over its stages (a coarse frame's light
        // pass serves the full frame too)
        let mut update_rebuilt: Vec<String> = Vec::new();
        if coarse_first {
            let settings = self.coarse_settings();
            let (mut reused, mut rebuilt) = (Vec::new(), Vec::new());
            let t = Instant::now();
            let film = if self.pass_one_kept() {
                self.render_with(&settings, cancel, &mut reused, &mut rebuilt)?
            } else {
                self.preview(&settings, cancel, &mut rebuilt)?
            };
            let Some(film) = film else {
                return Ok(false);
            };
            update_rebuilt.extend(rebuilt.iter().cloned());
            let info = self.info("coarse", &settings, &film, ms(t), reused, rebuilt, false);
            let png = self.png(&film);
            if !emit(Stage { png, info }) {
                return Ok(false);
            }
        }
        // The full frame, shown after its first pass of samples and again each time
        // the samples done reach 4 times those last shown (or 2 s after them): for
        // `path` about 1/16, 1/4 and all of `spp`, accumulated in one render.
        let (mut reused, mut rebuilt) = (Vec::new(), Vec::new());
        let t = Instant::now();
        let Some(prepared) = self.prepared_for(&full, cancel, &mut reused, &mut rebuilt)? else {
            return Ok(false);
        };
        let eye_only = rebuilt.is_empty();
        // What an earlier stage of this update computed was not kept for it
        reused.retain(|r| !update_rebuilt.iter().any(|b| b.starts_with(r.as_str())));
        update_rebuilt.append(&mut rebuilt);
        let (mut shown, mut shown_at, mut stopped) = (0usize, Instant::now(), false);
        let mut on_pass = |film: &Film, samples: usize| {
            let due = shown == 0 || samples >= 4 * shown || shown_at.elapsed().as_secs_f64() >= 2.0;
            if stopped || !due {
                return;
            }
            let stage = if shown == 0 { "full" } else { "refine" };
            let settings = RenderSettings {
                spp: samples,
                ..full
            };
            let info = self.info(
                stage,
                &settings,
                film,
                ms(t),
                reused.clone(),
                update_rebuilt.clone(),
                false,
            );
            (shown, shown_at) = (samples, Instant::now());
            stopped = !emit(Stage {
                png: self.png(film),
                info,
            });
        };
        let (film, stats) = self.loaded.integrator.render_prepared_progressive(
            &prepared,
            &self.loaded.scene,
            &full,
            &|_| {},
            cancel,
            &mut on_pass,
        )?;
        if stopped || stats.interrupted {
            return Ok(false);
        }
        let took = ms(t);
        let name = self.loaded.integrator.name();
        let pass_ms = self.cache.pass_ms.filter(|_| !eye_only).unwrap_or(0.0);
        self.cache.eye_ms.retain(|(n, _)| *n != name);
        self.cache.eye_ms.push((name, (took - pass_ms).max(0.0)));
        self.finished = Some(film.clone());
        let stage = if shown == 0 { "full" } else { "refine" };
        let info = self.info(stage, &full, &film, took, reused, update_rebuilt, true);
        let png = self.png(&film);
        Ok(emit(Stage { png, info }))
    }

    /// The header of an image.
    #[allow(clippy::too_many_arguments)]
    fn info(
        &self,
        stage: &str,
        settings: &RenderSettings,
        film: &Film,
        render_ms: f64,
        reused: Vec<String>,
        rebuilt: Vec<String>,
        done: bool,
    ) -> FrameInfo {
        FrameInfo {
            id: 0,
            stage: stage.into(),
            width: film.width,
            height: film.height,
            spp: settings.spp,
            target_spp: self.loaded.settings.spp,
            // One sample has no variance to estimate it from
            rel_error: relative_error(film).filter(|_| settings.spp > 1),
            ms: 0.0,
            render_ms,
            apply_ms: 0.0,
            reused,
            rebuilt,
            done,
        }
    }

    /// The complete image of the current settings: the last one rendered, or rendered
    /// now (not cancellable).
    pub fn final_film(&mut self) -> Result<Film, SessionError> {
        if let Some(f) = &self.finished {
            return Ok(f.clone());
        }
        let settings = self.loaded.settings;
        let never = AtomicBool::new(false);
        let film = self
            .render_with(&settings, &never, &mut Vec::new(), &mut Vec::new())?
            .expect("a render nothing cancels completes");
        self.finished = Some(film.clone());
        Ok(film)
    }

    /// The display image of a film (the scene's exposure and curve, no alpha) as PNG
    /// bytes.
    pub fn png(&self, film: &Film) -> Vec<u8> {
        let options = voltrace_image::DisplayOptions {
            alpha: false,
            depth: voltrace_image::BitDepth::Eight,
            ..self.loaded.output.display_options()
        };
        let rgb: Vec<[f32; 3]> = film.rgb.iter().map(|c| c.to_array()).collect();
        crate::image_bytes::png_of(film.width, film.height, &rgb, &options)
    }

    /// Saves the scene text as `NAME.toml` and the image as `NAME.png` and `NAME.exr`
    /// beside the scene file; returns the files and the command that renders the saved
    /// scene to the same image.
    pub fn save(&mut self, name: &str) -> Result<(Vec<PathBuf>, String), SessionError> {
        crate::protocol::check_save_name(name).map_err(SessionError::Save)?;
        let film = self.final_film()?;
        crate::save::save(self, name, &film)
    }

    /// The viewer's size overrides.
    pub fn size(&self) -> ViewSize {
        self.size
    }
}

/// The estimated relative RMS error of an image from its pixels' variance:
/// sqrt(sum of variances) / sqrt(sum of squared means), over the channels.
pub fn relative_error(film: &Film) -> Option<f32> {
    let v = film.variance.as_ref()?;
    let var: f64 = v.iter().map(|c| (c.x + c.y + c.z) as f64).sum();
    let sq: f64 = film
        .rgb
        .iter()
        .map(|c| (c.x * c.x + c.y * c.y + c.z * c.z) as f64)
        .sum();
    (sq > 0.0).then(|| (var / sq).sqrt() as f32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::Op;

    /// A small scene with a sun, a sky and camera keyframes.
    const SCENE: &str = r#"
[render]
width = 16
height = 16
spp = 1
[camera]
position = [0.5, -1.5, 0.3]
look_at = [0.5, 0.5, 0.2]
keyframes = [
  { frame = 0, position = [0.5, -1.5, 0.3], look_at = [0.5, 0.5, 0.2] },
  { frame = 10, position = [1.5, -1.0, 0.6], look_at = [0.5, 0.5, 0.2] },
]
[[light]]
type = "directional"
direction = [1.0, 0.0, 1.0]
[[light]]
type = "sky"   # the blue sky
radiance = 0.2
[[medium]]
kappa = 10.0
density = { type = "constant" }
bounds = { min = [0.0, 0.0, 0.0], max = [1.0, 1.0, 0.5] }
"#;

    fn open() -> (tempfile::TempDir, Session) {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("s.toml");
        std::fs::write(&file, SCENE).unwrap();
        let s = Session::open(&file, ViewSize::default()).unwrap();
        (dir, s)
    }

    /// Renders to the end; returns the last image's header.
    fn render(s: &mut Session) -> FrameInfo {
        let mut last = None;
        let done = s
            .render(&AtomicBool::new(false), &mut |stage| {
                last = Some(stage.info);
                true
            })
            .unwrap();
        assert!(done);
        last.unwrap()
    }

    #[test]
    fn a_first_or_slow_frame_comes_coarse_first_through_coarse_light_grids() {
        let (_dir, mut s) = open();
        let mut stages = Vec::new();
        s.render(&AtomicBool::new(false), &mut |stage| {
            stages.push(stage.info);
            true
        })
        .unwrap();
        let got: Vec<(&str, usize)> = stages.iter().map(|i| (i.stage.as_str(), i.width)).collect();
        assert_eq!(got, vec![("coarse", 4), ("full", 16)]);
        assert!(
            stages[0].rebuilt[0].starts_with("coarse light pass"),
            "{stages:?}"
        );
        assert!(stages[1]
            .rebuilt
            .iter()
            .any(|r| r.starts_with("light pass")));
        assert!(stages[1].done && !stages[0].done);
    }

    /// `path` shows its samples as they accumulate in one render: the images come at
    /// 1, 4 and 16 of 16 samples, and the last is the whole render's bit for bit.
    #[test]
    fn path_accumulates_its_samples_into_the_whole_render() {
        let (_dir, mut s) = open();
        let op = Op::Integrator {
            name: crate::protocol::IntegratorName::Path,
            spp: Some(16),
        };
        s.apply(&op).unwrap();
        let mut stages = Vec::new();
        s.render(&AtomicBool::new(false), &mut |stage| {
            stages.push(stage.info);
            true
        })
        .unwrap();
        let got: Vec<(&str, usize, usize)> = stages
            .iter()
            .map(|i| (i.stage.as_str(), i.width, i.spp))
            .collect();
        assert_eq!(
            got,
            vec![
                ("coarse", 4, 1),
                ("full", 16, 1),
                ("refine", 16, 4),
                ("refine", 16, 16)
            ]
        );
        let shown = s.final_film().unwrap();
        let whole = s
            .loaded
            .integrator
            .render(&s.loaded.scene, &s.loaded.settings, &|_| {})
            .unwrap();
        assert_eq!(shown.rgb, whole.rgb);
        assert_eq!(shown.variance, whole.variance);
    }

    #[test]
    fn single_scattering_keeps_pass_one_through_albedo_phase_and_sun_power() {
        let (_dir, mut s) = open();
        render(&mut s);
        let medium = Op::Medium {
            medium: 0,
            kappa: None,
            albedo: Some(0.5),
            g: Some(0.4),
        };
        s.apply(&medium).unwrap();
        let info = render(&mut s);
        assert!(info.reused.contains(&"light pass".to_string()), "{info:?}");
        let sun = s.state().suns[0].clone();
        let power = |e: f32| Op::Sun {
            light: 0,
            azimuth: sun.azimuth,
            elevation: sun.elevation,
            irradiance: Some(e),
            color: Some([1.0, 0.9, 0.8]),
        };
        // The first writes the direction as its angles give it: a new pass 1
        s.apply(&power(2.0)).unwrap();
        render(&mut s);
        s.apply(&power(3.0)).unwrap();
        let info = render(&mut s);
        assert!(info.reused.contains(&"light pass".to_string()), "{info:?}");
        // Kappa changes the optical depths: pass 1 again
        s.apply(&Op::Medium {
            medium: 0,
            kappa: Some(12.0),
            albedo: None,
            g: None,
        })
        .unwrap();
        let info = render(&mut s);
        assert!(
            info.rebuilt.iter().any(|r| r.starts_with("light pass")),
            "{info:?}"
        );
    }

    #[test]
    fn sky_controls_change_the_sky_and_pass_one() {
        let (_dir, mut s) = open();
        let state = s.state();
        assert_eq!(state.suns.len(), 1);
        assert_eq!(state.skies.len(), 1);
        assert_eq!(state.skies[0].radiance, Some(0.2));
        render(&mut s);
        s.apply(&Op::Display {
            exposure: Some(1.0),
            tonemap: None,
        })
        .unwrap();
        assert!(render(&mut s).reused.contains(&"light pass".to_string()));
        s.apply(&Op::Sky {
            light: 1,
            radiance: Some(0.5),
            color: Some([0.5, 0.7, 1.0]),
            turbidity: None,
        })
        .unwrap();
        assert!(s.text().contains("radiance = 0.5\n"), "{}", s.text());
        assert!(s.text().contains("type = \"sky\"   # the blue sky\n"));
        assert_eq!(s.state().skies[0].color, Some([0.5, 0.7, 1.0]));
        let info = render(&mut s);
        assert!(
            info.rebuilt.iter().any(|r| r.starts_with("light pass")),
            "{info:?}"
        );
        // A sky control on the sun is refused and changes nothing
        let before = s.text();
        assert!(s
            .apply(&Op::Sky {
                light: 0,
                radiance: Some(1.0),
                color: None,
                turbidity: None
            })
            .is_err());
        assert_eq!(s.text(), before);
    }

    #[test]
    fn a_frame_puts_the_camera_on_its_keyframes_until_it_moves() {
        let (_dir, mut s) = open();
        assert_eq!(s.state().frames, Some([0, 10]));
        let p0 = s.loaded().scene.camera.position;
        s.apply(&Op::Frame { frame: 10 }).unwrap();
        assert_eq!(s.state().frame, Some(10));
        let p10 = s.loaded().scene.camera.position;
        assert!(
            (p10 - glam::Vec3::new(1.5, -1.0, 0.6)).length() < 1e-5,
            "{p10}"
        );
        assert_ne!(p0, p10);
        // As `voltrace render --frames 10`: the frame's seed
        assert_eq!(
            s.loaded().settings.seed,
            voltrace_scene::job::frame_seed(0, 10)
        );
        // Moving the camera leaves the keyframes: the file's [camera] takes the move
        s.apply(&Op::Camera {
            position: [0.2, -1.5, 0.3],
            look_at: [0.5, 0.5, 0.2],
            fov: None,
        })
        .unwrap();
        assert_eq!(s.state().frame, None);
        assert_eq!(
            s.loaded().scene.camera.position,
            glam::Vec3::new(0.2, -1.5, 0.3)
        );
        assert_eq!(s.loaded().settings.seed, 0);
    }
}
