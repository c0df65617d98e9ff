//! Lights (paper §3.2: "several lights placed anywhere, even inside the density").
//!
//! ```toml
//! [[light]]
//! type = "directional"          # the sun
//! direction = [1.0, -0.5, 1.0]  # toward the light (normalised on load)
//! irradiance = 3.0              # on a surface facing the light
//! color = [1.0, 1.0, 1.0]
//!
//! [[light]]
//! type = "point"
//! position = [0.5, 0.5, 0.25]
//! intensity = 0.2               # radiant intensity (per steradian); irradiance I / r^2
//! color = [1.0, 0.8, 0.6]
//! ```

use glam::Vec3;
use voltrace_core::Rgb;

/// A light infinitely far away.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalLight {
    /// Unit direction from the scene toward the light.
    pub direction: Vec3,
    /// Irradiance on a surface facing the light, RGB.
    pub irradiance: Rgb,
}

/// An isotropic point light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    /// Position (world).
    pub position: Vec3,
    /// Radiant intensity, RGB (power per steradian).
    pub intensity: Rgb,
}

/// The closed set of lights.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// The sun.
    Directional(DirectionalLight),
    /// A point light.
    Point(PointLight),
}

/// Light arriving at a point, before any attenuation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    /// Unit direction from the point toward the light.
    pub wi: Vec3,
    /// Distance to the light (infinite for the sun).
    pub distance: f32,
    /// Unattenuated irradiance at the point, normal to `wi`.
    pub irradiance: Rgb,
}

/// Point lights closer than this are treated as at this distance (avoids 1/0).
const MIN_DISTANCE: f32 = 1e-4;

impl Light {
    /// The light reaching `p` if nothing were in the way.
    #[inline]
    pub fn sample(&self, p: Vec3) -> LightSample {
        match self {
            Light::Directional(l) => LightSample {
                wi: l.direction,
                distance: f32::INFINITY,
                irradiance: l.irradiance,
            },
            Light::Point(l) => {
                let to = l.position - p;
                let r2 = to.length_squared().max(MIN_DISTANCE * MIN_DISTANCE);
                let r = r2.sqrt();
                LightSample {
                    wi: to / r,
                    distance: r,
                    irradiance: l.intensity / r2,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_light_falls_off_as_inverse_square() {
        let l = Light::Point(PointLight {
            position: Vec3::ZERO,
            intensity: Vec3::ONE,
        });
        let a = l.sample(Vec3::new(2.0, 0.0, 0.0));
        assert!((a.irradiance.x - 0.25).abs() < 1e-6);
        assert!((a.wi - Vec3::NEG_X).length() < 1e-6 && (a.distance - 2.0).abs() < 1e-6);
        assert!(l.sample(Vec3::ZERO).irradiance.x.is_finite());
    }
}
