//! `[[light]]`: directional (the sun), point, spot, sky, environment map and
//! Preetham's sun and sky.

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
        /// Colour of a blackbody at this many kelvin (luminance 1), times `color`.
        temperature: Option<f32>,
        /// Angular diameter in degrees, in [0, 180); 0 (the default) is a delta
        /// direction, the sun's is 0.53.
        #[serde(default)]
        angle: f32,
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
        /// Blackbody colour in kelvin, times `color`.
        temperature: Option<f32>,
    },
    /// `"spot"`: a point light in a cone.
    Spot {
        /// Position.
        position: [f32; 3],
        /// The point the spot is aimed at.
        to: [f32; 3],
        /// Radiant intensity on the axis. Default 1.
        #[serde(default = "one")]
        intensity: f32,
        /// Colour multiplier. Default white.
        #[serde(default = "white")]
        color: Spectrum,
        /// Blackbody colour in kelvin, times `color`.
        temperature: Option<f32>,
        /// Half-angle of the cone in degrees, in (0, 180]. Default 30.
        #[serde(default = "thirty")]
        angle: f32,
        /// Degrees inside the edge over which the intensity falls smoothly to 0, in
        /// [0, angle]. Default 5.
        #[serde(default = "five")]
        falloff: f32,
    },
    /// `"sky"`: uniform radiance.
    Sky {
        /// Radiance. Default 1.
        #[serde(default = "one")]
        radiance: f32,
        /// Colour multiplier. Default white.
        #[serde(default = "white")]
        color: Spectrum,
        /// Blackbody colour in kelvin, times `color`.
        temperature: Option<f32>,
        /// Black below the horizon (the plane normal to `up`). Default false.
        #[serde(default)]
        upper_hemisphere: bool,
        /// The zenith. Default [0, 0, 1].
        #[serde(default = "z_up")]
        up: [f32; 3],
    },
    /// `"envmap"`: a lat-long image (OpenEXR or Radiance .hdr), 2:1.
    Envmap {
        /// The image, relative to the scene file.
        file: String,
        /// Radiance multiplier. Default 1.
        #[serde(default = "one")]
        scale: f32,
        /// The world direction of the image's top row. Default [0, 0, 1].
        #[serde(default = "z_up")]
        up: [f32; 3],
        /// Degrees of rotation about `up`. Default 0.
        #[serde(default)]
        rotation: f32,
    },
    /// `"sun_sky"`: Preetham's clear sky and its sun.
    SunSky {
        /// Toward the sun.
        direction: [f32; 3],
        /// Atmospheric turbidity, 1.7 to 10. Default 3.
        #[serde(default = "three")]
        turbidity: f32,
        /// Albedo of the ground below the horizon. Default 0.3.
        #[serde(default = "ground")]
        ground_albedo: f32,
        /// Radiance per kcd/m^2 (sun irradiance per klux). Default 0.03.
        #[serde(default = "sun_sky_scale")]
        scale: f32,
        /// The zenith. Default [0, 0, 1].
        #[serde(default = "z_up")]
        up: [f32; 3],
    },
}
voltrace_toml::impl_by_type!(LightDesc);

fn white() -> Spectrum {
    Spectrum::Scalar(1.0)
}

fn z_up() -> [f32; 3] {
    [0.0, 0.0, 1.0]
}

fn thirty() -> f32 {
    30.0
}

fn five() -> f32 {
    5.0
}

fn three() -> f32 {
    3.0
}

fn ground() -> f32 {
    0.3
}

fn sun_sky_scale() -> f32 {
    0.03
}
