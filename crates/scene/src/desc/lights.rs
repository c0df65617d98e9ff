//! `[[light]]`: directional and point lights.

use super::{one, Spectrum};
use serde::Deserialize;

/// `[[light]]`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(remote = "Self", rename_all = "snake_case", deny_unknown_fields)]
pub enum LightDesc {
    /// `"directional"`: a distant light such as the sun.
    Directional {
        /// Toward the light.
        direction: [f32; 3],
        /// Irradiance facing the light. Default 1.
        #[serde(default = "one")]
        irradiance: f32,
        /// Colour multiplier. Default white.
        #[serde(default = "white")]
        color: Spectrum,
    },
    /// `"point"`.
    Point {
        /// Position.
        position: [f32; 3],
        /// Radiant intensity. Default 1.
        #[serde(default = "one")]
        intensity: f32,
        /// Colour multiplier. Default white.
        #[serde(default = "white")]
        color: Spectrum,
    },
}
voltrace_toml::impl_by_type!(LightDesc);

fn white() -> Spectrum {
    Spectrum::Scalar(1.0)
}
