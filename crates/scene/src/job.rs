//! A render job: a built scene and what a caller sets over its scene file. The command
//! line (`voltrace render`) and the Python module both go through here, so the same
//! request gives the same image from either:
//!
//! - [`Overrides`]: `[render]` keys replaced before the scene is built (size, samples,
//!   seed, step, integrator, depth), so the scene's own checks and messages apply;
//! - the animation frame: [`frame_seed`] keys the random streams by the frame and
//!   [`show_frame`] moves the camera along its keyframes;
//! - [`RenderOverrides`]: settings over a scene already built (Python's `render`
//!   keywords), the integrator chosen by [`integrator_from_name`];
//! - [`Region`]: the pixels to render, a [`Tile`] (horizontal band) or a window.

use crate::{load_frame_with, LoadedScene, SceneDesc, SceneError};
use std::path::{Path, PathBuf};
use std::str::FromStr;
use voltrace_render::{Integrator, PathTracer, RenderSettings, SingleScatter, P1};

/// What is wrong with a render job. The messages name the settings as Python's
/// keywords do (`tile (3, 3): ...`); the command line words its flags itself.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The scene file itself (its own `file:line: key: ...` message).
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// An integrator name that is none of [`IntegratorKind`]'s.
    #[error("integrator \"{0}\": expected \"single_scatter\", \"path\" or \"p1\"")]
    UnknownIntegrator(String),
    /// A depth limit for an integrator without one.
    #[error("max_depth applies to the path integrator only")]
    DepthNeedsPath,
    /// A depth limit that is neither -1 nor positive.
    #[error("max_depth {0}: must be -1 (unlimited) or at least 1")]
    BadDepth(i64),
    /// Text that is not `I/N`.
    #[error("tile {0:?}: expected I/N")]
    TileSyntax(String),
    /// A tile that does not cut the image into bands of at least one row.
    #[error(
        "tile ({index}, {count}): expected (I, N) with 0 <= I < N <= the image height ({height})"
    )]
    BadTile {
        /// The band asked for, from 0.
        index: usize,
        /// The number of bands.
        count: usize,
        /// The image height, rows.
        height: usize,
    },
    /// Both a window and a tile.
    #[error("window and tile: give one of them, not both")]
    WindowAndTile,
    /// The camera keyframes cannot give the frame's camera.
    #[error("{}: {message}", file.display())]
    Camera {
        /// The scene file (or the name it was given).
        file: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// The seed of frame `frame` of an animation whose scene seed is `seed`: a frame's
/// pixels draw from streams that depend on the scene seed, the frame and the pixel
/// only, so frames rendered apart (or again) are the same.
pub fn frame_seed(seed: u64, frame: usize) -> u64 {
    use rand::RngCore;
    voltrace_core::rng::stream(seed, &[frame as u64, 0x0f4a_3e00]).next_u64()
}

/// Shows frame `frame` of the animation: the camera from the keyframes (where the
/// scene has them; moving over the shutter where it has one), the media with a
/// velocity where they are at that frame, and the seed [`frame_seed`]`(seed, frame)`.
/// `file` names the scene in errors.
pub fn show_frame(
    loaded: &mut LoadedScene,
    file: &Path,
    frame: usize,
    seed: u64,
) -> Result<(), JobError> {
    if let Some(path) = &loaded.camera_path {
        loaded.scene.camera = path
            .frame_camera(frame as f32)
            .map_err(|e| JobError::Camera {
                file: file.to_owned(),
                message: e.to_string(),
            })?;
    }
    for m in &mut loaded.scene.media {
        if m.velocity() != glam::Vec3::ZERO {
            *m = m.clone().at_time(frame as f32);
        }
    }
    loaded.settings.seed = frame_seed(seed, frame);
    Ok(())
}

/// The integrators by the names scene files, `--integrator` and Python give them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IntegratorKind {
    /// `"single_scatter"`: [`SingleScatter`].
    SingleScatter,
    /// `"path"`: [`PathTracer`].
    Path,
    /// `"p1"`: [`P1`].
    P1,
}

impl IntegratorKind {
    /// Every kind, in the order messages list them.
    pub const ALL: [IntegratorKind; 3] = [Self::SingleScatter, Self::Path, Self::P1];

    /// The name, as [`FromStr`] reads it.
    pub fn name(self) -> &'static str {
        match self {
            Self::SingleScatter => "single_scatter",
            Self::Path => "path",
            Self::P1 => "p1",
        }
    }

    /// The samples per pixel a render takes when a caller switches to this integrator
    /// without saying how many (`--integrator` without `--spp`): 4 for the deterministic
    /// `single_scatter` and `p1` (anti-aliasing only), 64 for `path` (its noise).
    pub fn default_spp(self) -> usize {
        match self {
            Self::SingleScatter | Self::P1 => 4,
            Self::Path => 64,
        }
    }
}

impl FromStr for IntegratorKind {
    type Err = JobError;

    fn from_str(name: &str) -> Result<Self, JobError> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| JobError::UnknownIntegrator(name.to_owned()))
    }
}

/// The integrator called `name`, with the parameters of `own` (the scene's integrator)
/// when it is of that kind, else that kind's defaults: `"p1"` over a P1 scene keeps its
/// solver, limiter and grid, `"path"` over a path scene its depths.
pub fn integrator_from_name(name: &str, own: &Integrator) -> Result<Integrator, JobError> {
    let kind: IntegratorKind = name.parse()?;
    Ok(if own.name() == kind.name() {
        own.clone()
    } else {
        match kind {
            IntegratorKind::SingleScatter => Integrator::SingleScatter(SingleScatter),
            IntegratorKind::Path => Integrator::Path(PathTracer::default()),
            IntegratorKind::P1 => Integrator::P1(P1::default()),
        }
    })
}

/// Limits the path tracer's scattering events to `depth` (-1: unlimited).
pub fn set_max_depth(integrator: &mut Integrator, depth: i64) -> Result<(), JobError> {
    let Integrator::Path(p) = integrator else {
        return Err(JobError::DepthNeedsPath);
    };
    p.max_depth = match depth {
        -1 => None,
        d if d >= 1 => Some(d.min(u32::MAX as i64) as u32),
        d => return Err(JobError::BadDepth(d)),
    };
    Ok(())
}

/// `[render]` keys a caller replaces before the scene is built (`voltrace render
/// --width ...`, Python's `load_file(width=...)`); the scene's checks then see them as
/// if the file had them, and report them under their keys.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// `render.width`.
    pub width: Option<usize>,
    /// `render.height`.
    pub height: Option<usize>,
    /// `render.spp`.
    pub spp: Option<usize>,
    /// `render.seed`.
    pub seed: Option<u64>,
    /// `render.step`.
    pub step: Option<f32>,
    /// `render.integrator`, by name (the scene's other integrator keys stay).
    pub integrator: Option<String>,
    /// `render.max_depth`.
    pub max_depth: Option<i64>,
    /// Fast settings for a first look (`--preview`), for the keys not set above: half
    /// the width and height (a quarter of the pixels), a quarter of the samples for
    /// `path` and one for the deterministic integrators, light grids at half the
    /// resolution (`light_grid_scale` halved) and twice the march step.
    pub preview: bool,
}

impl Overrides {
    /// Writes the overrides into `desc`. An `integrator` other than the scene's, without
    /// `spp`, takes that integrator's own samples per pixel
    /// ([`IntegratorKind::default_spp`]): the scene's count was chosen for its own.
    pub fn apply(&self, desc: &mut SceneDesc) {
        let r = &mut desc.render;
        if let Some(v) = &self.integrator {
            if self.spp.is_none() && *v != r.integrator {
                if let Ok(kind) = v.parse::<IntegratorKind>() {
                    r.spp = kind.default_spp();
                }
            }
        }
        if let Some(v) = self.width {
            r.width = v;
        }
        if let Some(v) = self.height {
            r.height = v;
        }
        if let Some(v) = self.spp {
            r.spp = v;
        }
        if let Some(v) = self.seed {
            r.seed = v;
        }
        if let Some(v) = self.step {
            r.step = v;
        }
        if let Some(v) = &self.integrator {
            r.integrator = v.clone();
        }
        if let Some(v) = self.max_depth {
            r.max_depth = v;
        }
        if self.preview {
            self.apply_preview(r);
        }
    }

    /// The `preview` settings, over the keys the other overrides leave.
    fn apply_preview(&self, r: &mut crate::desc::RenderDesc) {
        // Half the width and height
        if self.width.is_none() {
            r.width = r.width.div_ceil(2).max(1);
        }
        if self.height.is_none() {
            r.height = r.height.div_ceil(2).max(1);
        }
        // A quarter of the path tracer's samples; one for the noise-free integrators
        if self.spp.is_none() {
            r.spp = if r.integrator == IntegratorKind::Path.name() {
                (r.spp / 4).max(1)
            } else {
                1
            };
        }
        // Light grids at half the resolution, and twice the march step
        r.light_grid_scale = Some(r.light_grid_scale.unwrap_or(1.0) * 0.5);
        if self.step.is_none() {
            r.step *= 2.0;
            if let Some(l) = &mut r.step_length {
                *l *= 2.0;
            }
        }
    }
}

/// Horizontal band `index` of `count` (from 0) of the image: the rows
/// `height * index / count .. height * (index + 1) / count`, every column. Bands
/// rendered apart and stacked are the whole image, bit for bit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tile {
    /// Which band, from 0.
    pub index: usize,
    /// How many bands.
    pub count: usize,
}

impl Tile {
    /// The tile's pixels `[x0, y0, x1, y1]` (x1, y1 excluded) in a `width` x `height`
    /// image; it needs `0 <= index < count <= height`.
    pub fn pixels(self, width: usize, height: usize) -> Result<[usize; 4], JobError> {
        let Tile { index, count } = self;
        if !(count >= 1 && index < count && count <= height) {
            return Err(JobError::BadTile {
                index,
                count,
                height,
            });
        }
        Ok([
            0,
            height * index / count,
            width,
            height * (index + 1) / count,
        ])
    }
}

impl FromStr for Tile {
    type Err = JobError;

    /// `I/N` (`2/8`), spaces around the numbers allowed.
    fn from_str(s: &str) -> Result<Self, JobError> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| JobError::TileSyntax(s.to_owned()))?;
        let num = |t: &str| {
            t.trim()
                .parse::<usize>()
                .map_err(|_| JobError::TileSyntax(s.to_owned()))
        };
        Ok(Tile {
            index: num(i)?,
            count: num(n)?,
        })
    }
}

/// The part of the image to render.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Region {
    /// The pixels `[x0, y0, x1, y1]` (x1, y1 excluded), checked against the image by
    /// the renderer (`render.window` errors).
    Window([usize; 4]),
    /// A horizontal band.
    Tile(Tile),
}

impl Region {
    /// The window or the tile, whichever is given; both are an error.
    pub fn either(
        window: Option<[usize; 4]>,
        tile: Option<Tile>,
    ) -> Result<Option<Region>, JobError> {
        match (window, tile) {
            (Some(_), Some(_)) => Err(JobError::WindowAndTile),
            (Some(w), None) => Ok(Some(Region::Window(w))),
            (None, Some(t)) => Ok(Some(Region::Tile(t))),
            (None, None) => Ok(None),
        }
    }

    /// The region's pixels `[x0, y0, x1, y1]` in a `width` x `height` image, as
    /// [`RenderSettings::window`] takes them.
    pub fn pixels(self, width: usize, height: usize) -> Result<[usize; 4], JobError> {
        match self {
            Region::Window(w) => Ok(w),
            Region::Tile(t) => t.pixels(width, height),
        }
    }
}

/// Settings over a built scene's for one render (Python's `render` keywords); the
/// scene itself stays as it was built.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RenderOverrides {
    /// The integrator by name ([`integrator_from_name`]).
    pub integrator: Option<String>,
    /// The path tracer's depth limit ([`set_max_depth`]).
    pub max_depth: Option<i64>,
    /// Samples per pixel.
    pub spp: Option<usize>,
    /// Image width, pixels.
    pub width: Option<usize>,
    /// Image height, pixels.
    pub height: Option<usize>,
    /// The seed; in a job at a frame, keyed by the frame ([`frame_seed`]).
    pub seed: Option<u64>,
    /// A window of pixels (not with `tile`).
    pub window: Option<[usize; 4]>,
    /// A horizontal band (not with `window`).
    pub tile: Option<Tile>,
}

/// A built scene at a frame of its animation (or the still scene), ready to render
/// with [`RenderOverrides`].
#[derive(Debug)]
pub struct RenderJob {
    /// The scene, its camera and seed those of the frame.
    pub loaded: LoadedScene,
    /// The animation frame it shows, or `None` for the scene as written.
    pub frame: Option<usize>,
}

impl RenderJob {
    /// Loads the scene file at `path` with `overrides`; with `frame`, frame `frame` of
    /// its animation (`{frame}` in the text, the camera keyframes, [`frame_seed`]), as
    /// `voltrace render --frames N` renders it.
    pub fn load(
        path: &Path,
        frame: Option<usize>,
        overrides: &Overrides,
    ) -> Result<Self, JobError> {
        let loaded = load_frame_with(path, frame, |d| overrides.apply(d))?;
        Self::at_frame(loaded, frame, path)
    }

    /// A scene already built from the frame's text (`{frame}` substituted), at
    /// `frame`: the camera from the keyframes and the frame's seed. `file` names the
    /// scene in errors.
    pub fn at_frame(
        mut loaded: LoadedScene,
        frame: Option<usize>,
        file: &Path,
    ) -> Result<Self, JobError> {
        if let Some(f) = frame {
            let seed = loaded.settings.seed;
            show_frame(&mut loaded, file, f, seed)?;
        }
        Ok(RenderJob { loaded, frame })
    }

    /// The integrator and the settings of a render of this job with `o`.
    pub fn settings(&self, o: &RenderOverrides) -> Result<(Integrator, RenderSettings), JobError> {
        let loaded = &self.loaded;
        let mut integrator = match &o.integrator {
            Some(name) => integrator_from_name(name, &loaded.integrator)?,
            None => loaded.integrator.clone(),
        };
        if let Some(d) = o.max_depth {
            set_max_depth(&mut integrator, d)?;
        }
        let mut settings = loaded.settings;
        if let Some(v) = o.spp {
            settings.spp = v;
        } else if integrator.name() != loaded.integrator.name() {
            // Another integrator takes its own samples per pixel, as with `Overrides`
            let kind: IntegratorKind = integrator.name().parse()?;
            settings.spp = kind.default_spp();
        }
        if let Some(v) = o.width {
            settings.width = v;
        }
        if let Some(v) = o.height {
            settings.height = v;
        }
        if let Some(v) = o.seed {
            // A job at a frame keys the seed by the frame, as the command line does
            settings.seed = match self.frame {
                Some(f) => frame_seed(v, f),
                None => v,
            };
        }
        settings.window = Region::either(o.window, o.tile)?
            .map(|r| r.pixels(settings.width, settings.height))
            .transpose()?;
        Ok((integrator, settings))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small scene; `render` is added to its `[render]` table, `camera` to `[camera]`.
    fn scene(render: &str, camera: &str) -> LoadedScene {
        let text = format!(
            "[render]\nwidth = 8\nheight = 6\nseed = 3\n{render}\n\
             [camera]\nposition = [0.5, -2.0, 0.5]\nlook_at = [0.5, 0.5, 0.5]\n{camera}\n\
             [[light]]\ntype = \"directional\"\ndirection = [0.0, 0.0, 1.0]\n\
             [[medium]]\nkappa = 4.0\ndensity = {{ type = \"constant\", value = 1.0 }}\n"
        );
        crate::load_str(&text, Path::new("job.toml"), Path::new(".")).unwrap()
    }

    #[test]
    fn frame_seeds_are_fixed() {
        // Frames rendered by earlier versions must keep their noise: pin the values
        assert_ne!(frame_seed(1, 0), frame_seed(1, 1));
        assert_ne!(frame_seed(1, 0), frame_seed(2, 0));
        use rand::RngCore;
        let expect = voltrace_core::rng::stream(7, &[5, 0x0f4a_3e00]).next_u64();
        assert_eq!(frame_seed(7, 5), expect);
        assert_eq!(
            frame_seed(7, 5),
            0x6a99_d518_1940_66c1,
            "{:#x}",
            frame_seed(7, 5)
        );
    }

    #[test]
    fn integrators_by_name() {
        for k in IntegratorKind::ALL {
            assert_eq!(k.name().parse::<IntegratorKind>().unwrap(), k);
        }
        let e = "p2".parse::<IntegratorKind>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "integrator \"p2\": expected \"single_scatter\", \"path\" or \"p1\""
        );
        // Over a scene of another kind: that kind's defaults
        let single = Integrator::SingleScatter(SingleScatter);
        assert!(matches!(
            integrator_from_name("path", &single).unwrap(),
            Integrator::Path(p) if p == PathTracer::default()
        ));
        assert!(matches!(
            integrator_from_name("p1", &single).unwrap(),
            Integrator::P1(p) if p == P1::default()
        ));
        // Over a scene of the same kind: the scene's own parameters
        let own = scene(
            "integrator = \"p1\"\np1_solver = \"cg\"\np1_flux_limiter = \"none\"\np1_grid_scale = 2.0",
            "",
        )
        .integrator;
        let (Integrator::P1(p), Integrator::P1(scene_p1)) =
            (integrator_from_name("p1", &own).unwrap(), &own)
        else {
            panic!("p1")
        };
        assert_eq!(p, *scene_p1);
        assert_ne!(p, P1::default());
        let own = scene("integrator = \"path\"\nmax_depth = 3\nrr_depth = 9", "").integrator;
        assert!(matches!(
            integrator_from_name("path", &own).unwrap(),
            Integrator::Path(PathTracer {
                max_depth: Some(3),
                rr_depth: 9,
                ..
            })
        ));
    }

    #[test]
    fn depth_limits() {
        let mut i = Integrator::Path(PathTracer::default());
        set_max_depth(&mut i, 4).unwrap();
        assert!(matches!(
            i,
            Integrator::Path(PathTracer {
                max_depth: Some(4),
                ..
            })
        ));
        set_max_depth(&mut i, -1).unwrap();
        assert!(matches!(
            i,
            Integrator::Path(PathTracer {
                max_depth: None,
                ..
            })
        ));
        assert_eq!(
            set_max_depth(&mut i, 0).unwrap_err().to_string(),
            "max_depth 0: must be -1 (unlimited) or at least 1"
        );
        let mut s = Integrator::SingleScatter(SingleScatter);
        assert!(matches!(
            set_max_depth(&mut s, 2),
            Err(JobError::DepthNeedsPath)
        ));
    }

    #[test]
    fn tiles_stack_to_the_image() {
        for n in 1..=7 {
            let mut next = 0;
            for i in 0..n {
                let [x0, y0, x1, y1] = Tile { index: i, count: n }.pixels(5, 7).unwrap();
                assert_eq!((x0, x1, y0), (0, 5, next));
                assert!(y1 > y0);
                next = y1;
            }
            assert_eq!(next, 7);
        }
        assert_eq!(
            Tile { index: 3, count: 3 }
                .pixels(5, 7)
                .unwrap_err()
                .to_string(),
            "tile (3, 3): expected (I, N) with 0 <= I < N <= the image height (7)"
        );
        assert!(Tile { index: 0, count: 8 }.pixels(5, 7).is_err());
        assert!(Tile { index: 0, count: 0 }.pixels(5, 7).is_err());
    }

    #[test]
    fn tiles_and_windows_parse() {
        assert_eq!(
            " 2 / 8".parse::<Tile>().unwrap(),
            Tile { index: 2, count: 8 }
        );
        for bad in ["2", "a/3", "2/", "-1/3"] {
            assert!(
                matches!(bad.parse::<Tile>(), Err(JobError::TileSyntax(_))),
                "{bad}"
            );
        }
        let t = Tile { index: 0, count: 2 };
        assert_eq!(
            Region::either(Some([0, 0, 4, 4]), Some(t))
                .unwrap_err()
                .to_string(),
            "window and tile: give one of them, not both"
        );
        assert_eq!(Region::either(None, None).unwrap(), None);
        let w = Region::either(Some([1, 2, 3, 4]), None).unwrap().unwrap();
        assert_eq!(w.pixels(8, 6).unwrap(), [1, 2, 3, 4]);
        let t = Region::either(None, Some(t)).unwrap().unwrap();
        assert_eq!(t.pixels(8, 6).unwrap(), [0, 0, 8, 3]);
    }

    #[test]
    fn overrides_replace_render_keys() {
        let mut desc = crate::parse(
            "[render]\nwidth = 8\nspp = 2\n[camera]\nposition = [0.0, 0.0, 0.0]\n",
            Path::new("o.toml"),
        )
        .unwrap();
        let before = desc.render.clone();
        Overrides::default().apply(&mut desc);
        assert_eq!(format!("{:?}", desc.render), format!("{before:?}"));
        Overrides {
            width: Some(3),
            height: Some(4),
            spp: Some(5),
            seed: Some(6),
            step: Some(0.25),
            integrator: Some("path".into()),
            max_depth: Some(2),
            preview: false,
        }
        .apply(&mut desc);
        let r = &desc.render;
        assert_eq!((r.width, r.height, r.spp, r.seed), (3, 4, 5, 6));
        assert_eq!(
            (r.step, r.integrator.as_str(), r.max_depth),
            (0.25, "path", 2)
        );
        // The scene's other integrator keys stay
        assert_eq!(r.p1_solver, before.p1_solver);
    }

    #[test]
    fn another_integrator_takes_its_own_spp_unless_spp_is_given() {
        let text =
            "[render]\nintegrator = \"path\"\nspp = 64\n[camera]\nposition = [0.0, 0.0, 0.0]\n";
        let desc = || crate::parse(text, Path::new("o.toml")).unwrap();
        let with = |o: Overrides| {
            let mut d = desc();
            o.apply(&mut d);
            d.render
        };
        let switch = |name: &str, spp: Option<usize>| Overrides {
            integrator: Some(name.into()),
            spp,
            ..Overrides::default()
        };
        assert_eq!(with(switch("single_scatter", None)).spp, 4);
        assert_eq!(with(switch("p1", None)).spp, 4);
        assert_eq!(with(switch("single_scatter", Some(9))).spp, 9);
        // The scene's own integrator keeps the scene's count
        assert_eq!(with(switch("path", None)).spp, 64);
        assert_eq!(with(Overrides::default()).spp, 64);
    }

    #[test]
    fn preview_quarters_pixels_and_samples_and_coarsens_grids() {
        let text = "[render]\nintegrator = \"path\"\nwidth = 641\nheight = 360\nspp = 64\nstep = 0.5\n[camera]\nposition = [0.0, 0.0, 0.0]\n";
        let desc = || crate::parse(text, Path::new("o.toml")).unwrap();
        let with = |o: Overrides| {
            let mut d = desc();
            o.apply(&mut d);
            d.render
        };
        let r = with(Overrides {
            preview: true,
            ..Overrides::default()
        });
        assert_eq!((r.width, r.height, r.spp), (321, 180, 16));
        assert_eq!((r.step, r.light_grid_scale), (1.0, Some(0.5)));
        // Deterministic integrators take one sample; flags given win over the preview
        let r = with(Overrides {
            preview: true,
            integrator: Some("p1".into()),
            width: Some(100),
            step: Some(0.25),
            ..Overrides::default()
        });
        assert_eq!((r.width, r.height, r.spp, r.step), (100, 180, 1, 0.25));
        let r = with(Overrides {
            preview: true,
            spp: Some(7),
            ..Overrides::default()
        });
        assert_eq!(r.spp, 7);
    }

    #[test]
    fn frames_move_the_camera_and_key_the_seed() {
        let keys =
            "keyframes = [{ frame = 0, position = [0.5, -2.0, 0.5], look_at = [0.5, 0.5, 0.5] }, \
                    { frame = 10, position = [2.5, 0.5, 0.5], look_at = [0.5, 0.5, 0.5] }]";
        let still = RenderJob::at_frame(scene("", keys), None, Path::new("job.toml")).unwrap();
        assert_eq!(still.loaded.settings.seed, 3);
        let job = RenderJob::at_frame(scene("", keys), Some(5), Path::new("job.toml")).unwrap();
        assert_eq!(job.loaded.settings.seed, frame_seed(3, 5));
        let expected = still
            .loaded
            .camera_path
            .as_ref()
            .unwrap()
            .camera(5.0)
            .unwrap();
        assert_eq!(job.loaded.scene.camera.position, expected.position);
        assert_ne!(
            job.loaded.scene.camera.position,
            still.loaded.scene.camera.position
        );
        // A seed given at render time is keyed by the frame too
        let o = RenderOverrides {
            seed: Some(11),
            ..Default::default()
        };
        assert_eq!(job.settings(&o).unwrap().1.seed, frame_seed(11, 5));
        assert_eq!(still.settings(&o).unwrap().1.seed, 11);
    }

    #[test]
    fn render_overrides() {
        let job = RenderJob::at_frame(scene("", ""), None, Path::new("job.toml")).unwrap();
        let (i, s) = job.settings(&RenderOverrides::default()).unwrap();
        assert_eq!(i.name(), "single_scatter");
        assert_eq!((s.width, s.height, s.spp, s.window), (8, 6, 4, None));
        let o = RenderOverrides {
            integrator: Some("path".into()),
            max_depth: Some(1),
            spp: Some(4),
            width: Some(10),
            height: Some(9),
            tile: Some(Tile { index: 2, count: 3 }),
            ..Default::default()
        };
        let (i, s) = job.settings(&o).unwrap();
        assert!(matches!(
            i,
            Integrator::Path(PathTracer {
                max_depth: Some(1),
                ..
            })
        ));
        assert_eq!((s.width, s.height, s.spp), (10, 9, 4));
        assert_eq!(s.window, Some([0, 6, 10, 9]));
        // The scene's integrator is refused a depth limit
        let o = RenderOverrides {
            max_depth: Some(1),
            ..Default::default()
        };
        assert!(matches!(job.settings(&o), Err(JobError::DepthNeedsPath)));
    }
}
