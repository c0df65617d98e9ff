//! Camera animation: keyframes of position, look-at point and field of view, from which
//! `voltrace render --frames` makes each frame's camera (a fly-through). Positions and
//! look-at points follow Catmull-Rom splines through the keyframes (the curve passes
//! every keyframe, velocity continuous), the field of view is linear; frames before the
//! first or after the last keyframe hold it. With a shutter interval, each frame's
//! camera moves over the shutter along the same path (motion blur,
//! [`CameraPath::frame_camera`]).

use crate::checks::{finite, vec3};
use crate::desc::CameraDesc;
use crate::error::{SceneError, Source};
use glam::Vec3;
use voltrace_media::{Camera, CameraError, Projection, ThinLens, MOTION_KNOTS};

/// A frame of a [`CameraPath`] whose interpolated camera is invalid (looks nowhere, or
/// along its up vector).
#[derive(Debug, PartialEq, thiserror::Error)]
#[error("the camera at frame {frame}: {camera}")]
pub struct CameraPathError {
    /// The frame asked for.
    pub frame: f32,
    /// What is wrong with the camera there.
    pub camera: CameraError,
}

/// A camera key's position or look-at point, as a function of the key.
type KeyField = fn(&Key) -> Vec3;

/// One keyframe.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Key {
    frame: f32,
    position: Vec3,
    look_at: Vec3,
    fov_y: Option<f32>,
}

/// The camera of every frame of an animation.
#[derive(Clone, Debug)]
pub struct CameraPath {
    keys: Vec<Key>,
    up: Vec3,
    projection: Projection,
    aspect: f32,
    lens: ThinLens,
    /// The shutter's open and close times, frames from the frame's own (`None`: an
    /// instant).
    shutter: Option<[f32; 2]>,
}

/// Builds the path from `[camera] keyframes` (`None` without keyframes); `still` is the
/// camera built from the rest of the table, whose projection, up and lens it keeps.
/// `shutter` is the shutter interval ([`crate::build`]'s check of `camera.shutter`).
pub(crate) fn camera_path(
    c: &CameraDesc,
    still: &Camera,
    shutter: Option<[f32; 2]>,
    src: &Source,
    aspect: f32,
) -> Result<Option<CameraPath>, SceneError> {
    if c.keyframes.is_empty() {
        return Ok(None);
    }
    let mut keys = Vec::with_capacity(c.keyframes.len());
    for (i, k) in c.keyframes.iter().enumerate() {
        let at = format!("camera.keyframes[{i}]");
        finite(src, &format!("{at}.frame"), &[k.frame])?;
        crate::checks::position(src, &format!("{at}.position"), &k.position)?;
        crate::checks::position(src, &format!("{at}.look_at"), &k.look_at)?;
        if let Some(prev) = keys.last().map(|k: &Key| k.frame) {
            if k.frame <= prev {
                return Err(src.error(
                    &format!("{at}.frame"),
                    format!(
                        "{}: keyframes must be in increasing frame order (previous {prev})",
                        k.frame
                    ),
                ));
            }
        }
        let fov_y = match (k.fov, still.projection) {
            (Some(f), Projection::Perspective { .. }) => Some(f.to_radians()),
            (Some(_), Projection::Orthographic { .. }) => {
                return Err(src.error(&format!("{at}.fov"), "applies to perspective cameras only"))
            }
            (None, _) => None,
        };
        let key = Key {
            frame: k.frame,
            position: vec3(k.position),
            look_at: vec3(k.look_at),
            fov_y,
        };
        // Every keyframe must make a valid camera on its own.
        let path = CameraPath {
            keys: vec![key],
            up: vec3(c.up),
            projection: still.projection,
            aspect,
            lens: still.lens(),
            shutter: None,
        };
        path.camera(k.frame).map_err(|e| src.error(&at, e))?;
        keys.push(key);
    }
    Ok(Some(CameraPath {
        keys,
        up: vec3(c.up),
        projection: still.projection,
        aspect,
        lens: still.lens(),
        shutter,
    }))
}

/// Catmull-Rom interpolation between `p1` and `p2` at `t` in [0, 1].
fn catmull_rom(p0: Vec3, p1: Vec3, p2: Vec3, p3: Vec3, t: f32) -> Vec3 {
    let (t2, t3) = (t * t, t * t * t);
    0.5 * ((2.0 * p1)
        + (p2 - p0) * t
        + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * t2
        + (3.0 * p1 - p0 - 3.0 * p2 + p3) * t3)
}

impl CameraPath {
    /// The first and last keyframe numbers.
    pub fn frames(&self) -> (f32, f32) {
        (self.keys[0].frame, self.keys[self.keys.len() - 1].frame)
    }

    /// The camera of frame `frame`: the camera at `frame`, moving over the shutter
    /// interval around it along the path where the scene has a shutter (its poses at
    /// [`MOTION_KNOTS`] evenly spaced times from open to close, each checked).
    pub fn frame_camera(&self, frame: f32) -> Result<Camera, CameraPathError> {
        let camera = self.camera(frame)?;
        let Some([open, close]) = self.shutter else {
            return Ok(camera);
        };
        let camera = camera.with_shutter(open, close);
        let poses = (0..MOTION_KNOTS)
            .map(|k| {
                let t = k as f32 / (MOTION_KNOTS - 1) as f32;
                self.camera(frame + open + (close - open) * t)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(camera.with_motion(&poses))
    }

    /// The camera at `frame` (an instant).
    pub fn camera(&self, frame: f32) -> Result<Camera, CameraPathError> {
        let n = self.keys.len();
        let (first, last) = self.frames();
        let f = frame.clamp(first, last);
        // The segment [keys[i], keys[i + 1]] holding f.
        let i = self
            .keys
            .iter()
            .rposition(|k| k.frame <= f)
            .unwrap_or(0)
            .min(n.saturating_sub(2));
        let (position, look_at, fov) = if n == 1 {
            let k = self.keys[0];
            (k.position, k.look_at, k.fov_y)
        } else {
            let (a, b) = (self.keys[i], self.keys[i + 1]);
            let t = ((f - a.frame) / (b.frame - a.frame)).clamp(0.0, 1.0);
            // Beyond the ends, phantom keys continue the end segments in a straight line.
            let before = |f: fn(&Key) -> Vec3| {
                if i > 0 {
                    f(&self.keys[i - 1])
                } else {
                    2.0 * f(&a) - f(&b)
                }
            };
            let after = |f: fn(&Key) -> Vec3| {
                if i + 2 < n {
                    f(&self.keys[i + 2])
                } else {
                    2.0 * f(&b) - f(&a)
                }
            };
            let (pos, look): (KeyField, KeyField) = (|k| k.position, |k| k.look_at);
            let position = catmull_rom(before(pos), a.position, b.position, after(pos), t);
            let look_at = catmull_rom(before(look), a.look_at, b.look_at, after(look), t);
            let fov = match (a.fov_y, b.fov_y) {
                (Some(x), Some(y)) => Some(x + (y - x) * t),
                (x, y) => x.or(y),
            };
            (position, look_at, fov)
        };
        let projection = match (self.projection, fov) {
            (Projection::Perspective { .. }, Some(fov_y)) => Projection::Perspective { fov_y },
            (p, _) => p,
        };
        Camera::new(position, look_at, self.up, projection, self.aspect)
            .map(|c| c.with_lens(self.lens))
            .map_err(|camera| CameraPathError { frame, camera })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path(keys: &[(f32, [f32; 3])]) -> CameraPath {
        CameraPath {
            keys: keys
                .iter()
                .map(|&(frame, p)| Key {
                    frame,
                    position: Vec3::from_array(p),
                    look_at: Vec3::new(0.0, 10.0, 0.0),
                    fov_y: Some(0.5 + frame / 100.0),
                })
                .collect(),
            up: Vec3::Z,
            projection: Projection::Perspective { fov_y: 0.5 },
            aspect: 1.0,
            lens: ThinLens::PINHOLE,
            shutter: None,
        }
    }

    #[test]
    fn passes_through_keyframes_and_holds_outside() {
        let p = path(&[
            (0.0, [0.0, 0.0, 0.0]),
            (10.0, [1.0, 0.0, 0.0]),
            (20.0, [1.0, 1.0, 0.0]),
        ]);
        for (f, want) in [
            (0.0, [0.0, 0.0, 0.0]),
            (10.0, [1.0, 0.0, 0.0]),
            (20.0, [1.0, 1.0, 0.0]),
        ] {
            let c = p.camera(f).unwrap();
            assert!(
                (c.position - Vec3::from_array(want)).length() < 1e-5,
                "frame {f}: {}",
                c.position
            );
        }
        assert_eq!(p.camera(-5.0).unwrap().position, Vec3::ZERO);
        assert!((p.camera(99.0).unwrap().position - Vec3::new(1.0, 1.0, 0.0)).length() < 1e-5);
        // Linear fov between keyframes.
        let Projection::Perspective { fov_y } = p.camera(5.0).unwrap().projection else {
            panic!()
        };
        assert!((fov_y - 0.55).abs() < 1e-5);
    }

    #[test]
    fn straight_keyframes_give_a_straight_evenly_timed_path() {
        let p = path(&[
            (0.0, [0.0, 0.0, 0.0]),
            (10.0, [1.0, 0.0, 0.0]),
            (20.0, [2.0, 0.0, 0.0]),
        ]);
        for f in 0..=20 {
            let c = p.camera(f as f32).unwrap();
            assert!((c.position - Vec3::new(f as f32 / 10.0, 0.0, 0.0)).length() < 1e-5);
        }
    }

    #[test]
    fn an_invalid_frame_names_the_frame_and_the_fault() {
        // The second key looks at its own position
        let p = path(&[(0.0, [0.0, 0.0, 0.0]), (10.0, [0.0, 10.0, 0.0])]);
        let e = p.camera(10.0).unwrap_err();
        assert_eq!(e.camera, CameraError::NoDirection);
        assert_eq!(
            e.to_string(),
            "the camera at frame 10: look_at equals position: the camera has no viewing direction"
        );
    }

    /// With a shutter, a frame's camera moves over the shutter along the path: at
    /// shutter time t it is the path's camera at frame + open + (close - open) t. Keys
    /// that do not move leave it still; no shutter gives the instant camera.
    #[test]
    fn a_shutter_moves_the_frame_camera_along_the_path() {
        let mut p = path(&[
            (0.0, [0.0, 0.0, 0.0]),
            (10.0, [1.0, 0.0, 0.0]),
            (20.0, [1.0, 1.0, 0.0]),
        ]);
        assert_eq!(p.frame_camera(7.0).unwrap(), p.camera(7.0).unwrap());
        p.shutter = Some([-0.5, 1.5]);
        let c = p.frame_camera(9.0).unwrap();
        assert!(c.moves());
        assert_eq!(c.position, p.camera(9.0).unwrap().position);
        for t in [0.0, 0.5, 1.0] {
            let got = c.ray_at(0.5, 0.5, glam::Vec2::ZERO, t);
            let want = p.camera(8.5 + 2.0 * t).unwrap().ray(0.5, 0.5);
            assert!(
                (got.o - want.o).length() < 1e-6,
                "time {t}: {} vs {}",
                got.o,
                want.o
            );
        }
        // Past the last keyframe the camera holds: still over the shutter.
        assert!(!p.frame_camera(30.0).unwrap().moves());
    }
}
