//! `[camera]`: the projection, the view and its keyframes.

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
    /// Camera keyframes of an animation (`voltrace render --frames`).
    #[serde(default)]
    pub keyframes: Vec<KeyframeDesc>,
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
