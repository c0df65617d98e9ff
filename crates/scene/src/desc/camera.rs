//! `[camera]`: the projection, the view, the lens, the shutter and the keyframes.

use serde::Deserialize;

/// `[camera]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    /// The projection.
    #[serde(default, rename = "type")]
    pub kind: CameraType,
    /// Eye position (default: the first keyframe's).
    pub position: Option<[f32; 3]>,
    /// Point looked at (default: the first keyframe's).
    pub look_at: Option<[f32; 3]>,
    /// Up direction.
    #[serde(default = "z_up")]
    pub up: [f32; 3],
    /// Vertical field of view, degrees (perspective).
    pub fov: Option<f32>,
    /// View height, scene units (orthographic).
    pub height: Option<f32>,
    /// Thin-lens radius, scene units (pbrt-v4's `lensradius`; default 0: a pinhole).
    pub aperture: Option<f32>,
    /// Distance of the plane in focus along the view, scene units (pbrt-v4's
    /// `focaldistance`; default: the distance to `look_at`).
    pub focus_distance: Option<f32>,
    /// How long the shutter is open, for motion blur of a camera with keyframes.
    pub shutter: Option<ShutterDesc>,
    /// Camera keyframes of an animation (`voltrace render --frames`).
    #[serde(default)]
    pub keyframes: Vec<KeyframeDesc>,
}

/// `shutter = 0.5` (a fraction of a frame, centred on the frame, as Blender's shutter)
/// or `shutter = [open, close]` (frames from the frame's own time, as pbrt-v4's
/// `shutteropen` / `shutterclose`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ShutterDesc {
    /// Open for this fraction of a frame, centred on the frame.
    Fraction(f32),
    /// Open from `open` to `close` frames after the frame's time.
    Interval([f32; 2]),
}

impl<'de> Deserialize<'de> for ShutterDesc {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = ShutterDesc;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a fraction of a frame (0.5) or [open, close] in frames")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<ShutterDesc, E> {
                Ok(ShutterDesc::Fraction(v as f32))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<ShutterDesc, E> {
                Ok(ShutterDesc::Fraction(v as f32))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<ShutterDesc, E> {
                Ok(ShutterDesc::Fraction(v as f32))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<ShutterDesc, A::Error> {
                use serde::de::Error;
                let open: f32 = seq
                    .next_element()?
                    .ok_or_else(|| A::Error::invalid_length(0, &self))?;
                let close: f32 = seq
                    .next_element()?
                    .ok_or_else(|| A::Error::invalid_length(1, &self))?;
                if seq.next_element::<f32>()?.is_some() {
                    return Err(A::Error::invalid_length(3, &self));
                }
                Ok(ShutterDesc::Interval([open, close]))
            }
        }
        d.deserialize_any(Visit)
    }
}

/// `keyframes = [{ frame = 0, position = [..], look_at = [..], fov = 40 }, ...]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyframeDesc {
    /// Frame number (may be fractional); increasing along the list.
    pub frame: f32,
    /// Eye position.
    pub position: [f32; 3],
    /// Point looked at.
    pub look_at: [f32; 3],
    /// Vertical field of view, degrees (perspective; default the camera's fov).
    pub fov: Option<f32>,
}

/// `[camera] type = "perspective" | "orthographic"`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraType {
    /// A pinhole camera with a vertical field of view (`fov`).
    #[default]
    Perspective,
    /// Parallel rays over a view `height`.
    Orthographic,
}

fn z_up() -> [f32; 3] {
    [0.0, 0.0, 1.0]
}
