//! `[camera]`: a perspective or orthographic camera, its thin lens and its shutter.

use crate::checks::{finite, position as position_check, vec3};
use crate::desc::{CameraDesc, CameraType, ShutterDesc};
use crate::error::{SceneError, Source};
use voltrace_media::{Camera, CameraError, Projection, ThinLens};

/// The thin lens of `aperture` (lens radius) and `focus_distance`; a pinhole without
/// an aperture.
pub(crate) fn lens(c: &CameraDesc, src: &Source) -> Result<ThinLens, SceneError> {
    ThinLens::new(c.aperture.unwrap_or(0.0), c.focus_distance).map_err(|e| {
        let key = match e {
            CameraError::Aperture(_) => "camera.aperture",
            _ => "camera.focus_distance",
        };
        src.error(key, e.to_string())
    })
}

/// The shutter interval `[open, close]` in frames from the frame's own time (`None`:
/// an instant, no motion blur): `shutter = s` is open for s frames centred on the
/// frame, `shutter = [open, close]` as given. Only a camera with keyframes and a
/// medium with a `velocity` (`media_move`) move.
pub(crate) fn shutter(
    c: &CameraDesc,
    media_move: bool,
    src: &Source,
) -> Result<Option<[f32; 2]>, SceneError> {
    let key = "camera.shutter";
    let [open, close] = match c.shutter {
        None => return Ok(None),
        Some(ShutterDesc::Fraction(s)) => {
            if !(s.is_finite() && s >= 0.0) {
                return Err(src.error(
                    key,
                    format!(
                        "{s}: the fraction of a frame the shutter is open must be finite and >= 0"
                    ),
                ));
            }
            [-0.5 * s, 0.5 * s]
        }
        Some(ShutterDesc::Interval(i)) => {
            finite(src, key, &i)?;
            if i[0] > i[1] {
                return Err(src.error(
                    key,
                    format!(
                        "{i:?}: the shutter must open before it closes ([open, close], frames)"
                    ),
                ));
            }
            i
        }
    };
    if open == close {
        return Ok(None);
    }
    if c.keyframes.is_empty() && !media_move {
        return Err(src.error(
            key,
            "motion blur needs camera keyframes or a medium with a velocity (nothing else moves)",
        ));
    }
    Ok(Some([open, close]))
}

/// The still camera of `[camera]` for an image of `aspect` = width / height; without
/// `position` or `look_at`, the first keyframe's.
pub(crate) fn camera(c: &CameraDesc, src: &Source, aspect: f32) -> Result<Camera, SceneError> {
    let first = c.keyframes.first();
    let position = c
        .position
        .or(first.map(|k| k.position))
        .ok_or_else(|| src.error("camera", "missing field `position` (or give keyframes)"))?;
    let look_at = c
        .look_at
        .or(first.map(|k| k.look_at))
        .ok_or_else(|| src.error("camera", "missing field `look_at` (or give keyframes)"))?;
    position_check(src, "camera.position", &position)?;
    position_check(src, "camera.look_at", &look_at)?;
    finite(src, "camera.up", &c.up)?;
    let projection = match c.kind {
        CameraType::Perspective => {
            if c.height.is_some() {
                return Err(src.error(
                    "camera.height",
                    "applies to orthographic cameras only; use fov",
                ));
            }
            Projection::Perspective {
                fov_y: c.fov.unwrap_or(40.0).to_radians(),
            }
        }
        CameraType::Orthographic => {
            if c.fov.is_some() {
                return Err(src.error(
                    "camera.fov",
                    "applies to perspective cameras only; use height",
                ));
            }
            let Some(height) = c.height else {
                return Err(src.error(
                    "camera",
                    "an orthographic camera needs height (scene units)",
                ));
            };
            Projection::Orthographic { height }
        }
    };
    let lens = lens(c, src)?;
    Camera::new(
        vec3(position),
        vec3(look_at),
        vec3(c.up),
        projection,
        aspect,
    )
    .map(|camera| camera.with_lens(lens))
    .map_err(|e| {
        let key = match e {
            CameraError::Fov(_) => "camera.fov",
            CameraError::Height(_) => "camera.height",
            CameraError::UpParallel => "camera.up",
            _ => "camera.look_at",
        };
        src.error(key, e.to_string())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::tests::{desc_of, source};

    fn camera_of(table: &str) -> Result<Camera, String> {
        let text = format!("[camera]\n{table}\n");
        let desc = desc_of(&text);
        camera(&desc.camera, &source(&text), 2.0).map_err(|e| e.to_string())
    }

    #[test]
    fn perspective_and_orthographic_cameras_build() {
        let c = camera_of("position = [0, -2, 0]\nlook_at = [0, 0, 0]\nfov = 30").unwrap();
        assert_eq!(c.position, glam::Vec3::new(0.0, -2.0, 0.0));
        assert_eq!(
            c.projection,
            Projection::Perspective {
                fov_y: 30f32.to_radians()
            }
        );
        let c = camera_of(
            "type = \"orthographic\"\nposition = [0, -2, 0]\nlook_at = [0, 0, 0]\nheight = 3",
        )
        .unwrap();
        assert_eq!(c.projection, Projection::Orthographic { height: 3.0 });
        // Without position and look_at: the first keyframe's
        let c =
            camera_of("keyframes = [{ frame = 0, position = [1, -2, 0], look_at = [1, 0, 0] }]")
                .unwrap();
        assert_eq!(c.position, glam::Vec3::new(1.0, -2.0, 0.0));
    }

    #[test]
    fn mistakes_name_their_key_and_line() {
        let at = "position = [0, -2, 0]\nlook_at = [0, 0, 0]";
        let e = camera_of(&format!("{at}\nheight = 2")).unwrap_err();
        assert_eq!(
            e,
            "s.toml:4: camera.height: applies to orthographic cameras only; use fov"
        );
        let e = camera_of(&format!("type = \"orthographic\"\n{at}")).unwrap_err();
        assert_eq!(
            e,
            "s.toml:1: camera: an orthographic camera needs height (scene units)"
        );
        let text = format!("[camera]\ntype = \"fisheye\"\n{at}\n");
        let e = crate::parse(&text, "s.toml".as_ref())
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "s.toml:2: camera.type: unknown variant `fisheye`, expected `perspective` or `orthographic`"
        );
        let e = camera_of(&format!("{at}\nfov = 190")).unwrap_err();
        assert!(e.starts_with("s.toml:4: camera.fov: "), "{e}");
        let e = camera_of(&format!("{at}\nup = [0, 1, 0]")).unwrap_err();
        assert!(e.starts_with("s.toml:4: camera.up: "), "{e}");
        let e = camera_of("look_at = [0, 0, 0]").unwrap_err();
        assert!(
            e.starts_with("s.toml:1: camera: missing field `position`"),
            "{e}"
        );
        let e = camera_of("position = [0, nan, 0]\nlook_at = [0, 0, 0]").unwrap_err();
        assert!(e.starts_with("s.toml:2: camera.position: "), "{e}");
    }

    #[test]
    fn the_lens_and_shutter_are_read_and_checked() {
        let at = "position = [0, -2, 0]\nlook_at = [0, 0, 0]";
        let c = camera_of(&format!("{at}\naperture = 0.05\nfocus_distance = 1.5")).unwrap();
        assert_eq!(c.lens(), ThinLens::new(0.05, Some(1.5)).unwrap());
        assert_eq!(c.focus_distance(), 1.5);
        // Without focus_distance: focused on look_at; without aperture: a pinhole.
        let c = camera_of(&format!("{at}\naperture = 0.05")).unwrap();
        assert_eq!(c.focus_distance(), 2.0);
        assert!(camera_of(at).unwrap().is_pinhole());
        let e = camera_of(&format!("{at}\naperture = -1")).unwrap_err();
        assert!(
            e.starts_with("s.toml:4: camera.aperture: aperture = -1: "),
            "{e}"
        );
        let e = camera_of(&format!("{at}\nfocus_distance = 0")).unwrap_err();
        assert!(
            e.starts_with("s.toml:4: camera.focus_distance: focus_distance = 0: "),
            "{e}"
        );

        let shutter_of = |table: &str| {
            let text = format!("[camera]\n{table}\n");
            shutter(&desc_of(&text).camera, false, &source(&text)).map_err(|e| e.to_string())
        };
        let keys = "keyframes = [{ frame = 0, position = [0, -2, 0], look_at = [0, 0, 0] }]";
        assert_eq!(
            shutter_of(&format!("{keys}\nshutter = 0.5")),
            Ok(Some([-0.25, 0.25]))
        );
        assert_eq!(
            shutter_of(&format!("{keys}\nshutter = 1")),
            Ok(Some([-0.5, 0.5]))
        );
        assert_eq!(
            shutter_of(&format!("{keys}\nshutter = [0, 0.5]")),
            Ok(Some([0.0, 0.5]))
        );
        assert_eq!(shutter_of(&format!("{keys}\nshutter = 0")), Ok(None));
        assert_eq!(shutter_of(&format!("{at}\nshutter = 0")), Ok(None));
        let e = shutter_of(&format!("{keys}\nshutter = -0.5")).unwrap_err();
        assert!(e.starts_with("s.toml:3: camera.shutter: -0.5: "), "{e}");
        let e = shutter_of(&format!("{keys}\nshutter = [0.5, 0]")).unwrap_err();
        assert!(
            e.starts_with("s.toml:3: camera.shutter: [0.5, 0.0]: the shutter must open"),
            "{e}"
        );
        let e = shutter_of(&format!("{at}\nshutter = 0.5")).unwrap_err();
        assert!(
            e.starts_with(
                "s.toml:4: camera.shutter: motion blur needs camera keyframes or a medium"
            ),
            "{e}"
        );
        let text = format!("[camera]\n{at}\nshutter = \"open\"\n");
        let e = crate::parse(&text, "s.toml".as_ref())
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("s.toml:4: camera.shutter: invalid type: string \"open\", expected a fraction of a frame (0.5) or [open, close] in frames"), "{e}");
        let text = format!("[camera]\n{at}\nshutter = [0, 1, 2]\n");
        let e = crate::parse(&text, "s.toml".as_ref())
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("s.toml:4: camera.shutter: invalid length 3"),
            "{e}"
        );
    }
}
