//! From [`SceneDesc`] to the runtime scene: each part of the description validated
//! with located errors and built, one file per concept.

mod camera;
mod density;
mod lights;
mod media;
mod p1;
mod settings;
mod surfaces;
mod textures;
mod transform;
mod vdb;

pub use settings::OutputSettings;

use crate::checks::vec3;
use crate::desc::SceneDesc;
use crate::error::{SceneError, Source};
use glam::Vec3;
use std::path::Path;
use voltrace_render::{Integrator, RenderSettings, Scene};

/// A built scene, ready to render.
#[derive(Debug)]
pub struct LoadedScene {
    /// What to render.
    pub scene: Scene,
    /// How to render it.
    pub settings: RenderSettings,
    /// With which method.
    pub integrator: Integrator,
    /// How to display it.
    pub output: OutputSettings,
    /// The camera's animation, when the scene has keyframes.
    pub camera_path: Option<crate::animation::CameraPath>,
}

/// Validates `desc` and builds the scene; relative paths are taken from `base`.
pub fn build(desc: &SceneDesc, src: &Source, base: &Path) -> Result<LoadedScene, SceneError> {
    let mut loaded = build_without_media(desc, src, base)?;
    loaded.scene.media = build_media(desc, src, base)?;
    Ok(loaded)
}

/// [`build`] of everything but `[[medium]]`: the scene comes with no media.
pub(crate) fn build_without_media(
    desc: &SceneDesc,
    src: &Source,
    base: &Path,
) -> Result<LoadedScene, SceneError> {
    let settings = settings::render_settings(&desc.render, src)?;
    let integrator = settings::integrator(&desc.render, src)?;
    let output = settings::output_settings(&desc.output, src)?;
    let aspect = settings.width as f32 / settings.height as f32;
    let camera = camera::camera(&desc.camera, src, aspect)?;
    let media_move = desc
        .media
        .iter()
        .any(|m| m.velocity.is_some_and(|v| v != [0.0; 3]));
    let shutter = camera::shutter(&desc.camera, media_move, src)?;
    let camera = match shutter {
        Some([open, close]) => camera.with_shutter(open, close),
        None => camera,
    };
    let camera_path = crate::animation::camera_path(&desc.camera, &camera, shutter, src, aspect)?;
    let background = background(desc, src)?;
    let mut lights = Vec::new();
    for (i, l) in desc.lights.iter().enumerate() {
        lights.extend(lights::light(l, src, &format!("light[{i}]"), base)?);
    }
    let background = if desc.background.illuminates {
        if background != Vec3::ZERO {
            lights.push(voltrace_media::Light::Sky(voltrace_media::UniformSky::new(
                background, None,
            )));
        }
        Vec3::ZERO
    } else {
        background
    };
    let (surfaces, area_lights) = surfaces::surfaces(desc, src, base)?;
    lights.extend(area_lights);
    Ok(LoadedScene {
        scene: Scene {
            media: Vec::new(),
            lights,
            camera,
            background,
            surfaces,
        },
        settings,
        integrator,
        output,
        camera_path,
    })
}

/// The media of `desc`, loading density files and running generators.
pub(crate) fn build_media(
    desc: &SceneDesc,
    src: &Source,
    base: &Path,
) -> Result<Vec<voltrace_media::Medium>, SceneError> {
    desc.media
        .iter()
        .enumerate()
        .map(|(i, m)| media::medium(m, src, &format!("medium[{i}]"), base))
        .collect()
}

/// The constant radiance of `[background]`.
fn background(desc: &SceneDesc, src: &Source) -> Result<Vec3, SceneError> {
    let background = vec3(desc.background.color);
    if !(background.is_finite() && background.cmpge(Vec3::ZERO).all()) {
        return Err(src.error(
            "background.color",
            format!("{background:?}: must be finite and >= 0"),
        ));
    }
    Ok(background)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The smallest scene: a camera (three lines).
    pub(crate) const MINIMAL: &str =
        "[camera]\nposition = [0.5, -2.0, 0.5]\nlook_at = [0.5, 0.5, 0.5]\n";

    /// The description of scene text that must parse.
    pub(crate) fn desc_of(text: &str) -> SceneDesc {
        crate::parse(text, Path::new("s.toml")).unwrap_or_else(|e| panic!("{e}\n{text}"))
    }

    /// Scene text as the source of `s.toml`.
    pub(crate) fn source(text: &str) -> Source<'_> {
        Source {
            file: Path::new("s.toml"),
            text,
        }
    }

    fn build_of(text: &str) -> Result<LoadedScene, String> {
        build(&desc_of(text), &source(text), Path::new(".")).map_err(|e| e.to_string())
    }

    #[test]
    fn a_scene_builds_every_part() {
        let text = format!(
            "{MINIMAL}[render]\nwidth = 8\nheight = 4\n[background]\ncolor = [0.1, 0.2, 0.3]\n\
             [[light]]\ntype = \"point\"\nposition = [0, 0, 2]\n\
             [[medium]]\ndensity = {{ type = \"constant\" }}\n"
        );
        let s = build_of(&text).unwrap();
        assert_eq!((s.settings.width, s.settings.height), (8, 4));
        // The background lights the scene: a uniform sky after the point light.
        assert_eq!(s.scene.background, Vec3::ZERO);
        assert_eq!((s.scene.lights.len(), s.scene.media.len()), (2, 1));
        assert_eq!(
            s.scene.lights[1],
            voltrace_media::Light::Sky(voltrace_media::UniformSky::new(
                Vec3::new(0.1, 0.2, 0.3),
                None
            ))
        );
        // Seen only, when the scene says so.
        let seen = text.replace("[background]\n", "[background]\nilluminates = false\n");
        let s = build_of(&seen).unwrap();
        assert_eq!(s.scene.background, Vec3::new(0.1, 0.2, 0.3));
        assert_eq!(s.scene.lights.len(), 1);
        assert_eq!(s.integrator.name(), "single_scatter");
        assert!(s.camera_path.is_none());
    }

    #[test]
    fn a_medium_velocity_moves_it_and_opens_the_shutter() {
        let medium = "[[medium]]\ndensity = { type = \"constant\" }\n";
        let text = format!("{MINIMAL}shutter = 0.5\n{medium}velocity = [0.5, 0, 0]\n");
        let s = build_of(&text).unwrap();
        assert_eq!(s.scene.camera.shutter(), [-0.25, 0.25]);
        let m = s.scene.media[0].as_grid().unwrap();
        assert_eq!((m.velocity(), m.time()), (Vec3::new(0.5, 0.0, 0.0), 0.0));
        let moved = m.clone().at_time(4.0);
        assert_eq!(moved.world_bounds().min, Vec3::new(2.0, 0.0, 0.0));
        // A velocity of zero moves nothing, so it opens no shutter.
        let still = text.replace("[0.5, 0, 0]", "[0, 0, 0]");
        let e = build_of(&still).unwrap_err();
        assert!(
            e.contains("camera.shutter: motion blur needs camera keyframes or a medium"),
            "{e}"
        );
        let e = build_of(&text.replace("[0.5, 0, 0]", "[0.5, nan, 0]")).unwrap_err();
        assert!(e.starts_with("s.toml:7: medium[0].velocity: "), "{e}");
        let fog = text.replace("\"constant\"", "\"homogeneous\"");
        let e = build_of(&fog).unwrap_err();
        assert!(
            e.starts_with("s.toml:7: medium[0].velocity: applies to grid media only"),
            "{e}"
        );
    }

    #[test]
    fn the_pixel_filter_is_read_and_checked() {
        let filter = |table: &str| {
            build_of(&format!("{MINIMAL}[render]\nfilter = {table}\n")).map(|s| s.settings.filter)
        };
        use voltrace_render::PixelFilter;
        assert_eq!(build_of(MINIMAL).unwrap().settings.filter, PixelFilter::Box);
        assert_eq!(filter("{ type = \"box\" }"), Ok(PixelFilter::Box));
        assert_eq!(
            filter("{ type = \"gaussian\" }"),
            Ok(PixelFilter::Gaussian {
                stddev: 0.5,
                radius: 2.0
            })
        );
        assert_eq!(
            filter("{ type = \"gaussian\", stddev = 0.3, radius = 1.5 }"),
            Ok(PixelFilter::Gaussian {
                stddev: 0.3,
                radius: 1.5
            })
        );
        let e = filter("{ type = \"gaussian\", stddev = -1 }").unwrap_err();
        assert!(e.starts_with("s.toml:5: render.filter: stddev -1: "), "{e}");
        let e = filter("{ type = \"gaussian\", radius = 40 }").unwrap_err();
        assert!(e.starts_with("s.toml:5: render.filter: radius 40: "), "{e}");
        let text = format!("{MINIMAL}[render]\nfilter = {{ type = \"tent\" }}\n");
        let e = crate::parse(&text, Path::new("s.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("s.toml:5: render.filter.type: unknown variant `tent`"),
            "{e}"
        );
    }

    #[test]
    fn a_bad_background_names_its_key_and_line() {
        let text = format!("{MINIMAL}[background]\ncolor = [0, -1, 0]\n");
        let e = build_of(&text).unwrap_err();
        assert!(e.starts_with("s.toml:5: background.color: "), "{e}");
    }
}
