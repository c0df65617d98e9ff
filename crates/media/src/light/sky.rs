//! A uniform sky: the same radiance from every direction, or from the upper hemisphere
//! only (black below the horizon). Sampled uniformly over the directions it lights
//! (docs/THEORY.md §11).

use super::LightSample;
use glam::Vec3;
use std::f32::consts::PI;
use voltrace_core::Rgb;

/// Uniform radiance from the sphere, or from the hemisphere around `up`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UniformSky {
    radiance: Rgb,
    up: Option<Vec3>,
}

impl UniformSky {
    /// A sky of `radiance` (finite, >= 0: checked by the scene loader) over the whole
    /// sphere (`up` `None`) or over the hemisphere around the unit vector `up`.
    pub fn new(radiance: Rgb, up: Option<Vec3>) -> Self {
        Self {
            radiance,
            up: up.map(Vec3::normalize),
        }
    }

    /// The radiance of the lit directions.
    pub fn radiance_value(&self) -> Rgb {
        self.radiance
    }

    /// The upward direction of a hemisphere sky.
    pub fn up(&self) -> Option<Vec3> {
        self.up
    }

    /// Radiance arriving from direction `d`.
    #[inline]
    pub fn radiance(&self, d: Vec3) -> Rgb {
        match self.up {
            Some(up) if d.dot(up) <= 0.0 => Vec3::ZERO,
            _ => self.radiance,
        }
    }

    /// Solid angle of the lit directions.
    #[inline]
    fn solid_angle(&self) -> f32 {
        if self.up.is_some() {
            2.0 * PI
        } else {
            4.0 * PI
        }
    }

    /// The density of [`UniformSky::sample`] at `d`.
    #[inline]
    pub fn pdf(&self, d: Vec3) -> f32 {
        match self.up {
            Some(up) if d.dot(up) <= 0.0 => 0.0,
            _ => 1.0 / self.solid_angle(),
        }
    }

    /// A direction uniform over the lit directions.
    #[inline]
    pub fn sample(&self, u: [f32; 2]) -> Option<LightSample> {
        let phi = 2.0 * PI * u[0];
        let (z, axis) = match self.up {
            // z in (0, 1]: strictly above the horizon.
            Some(up) => (1.0 - u[1], up),
            None => (1.0 - 2.0 * u[1], Vec3::Z),
        };
        let r = (1.0 - z * z).max(0.0).sqrt();
        let (e1, e2) = axis.any_orthonormal_pair();
        let wi = (e1 * (r * phi.cos()) + e2 * (r * phi.sin()) + axis * z).normalize();
        let solid_angle = self.solid_angle();
        Some(LightSample {
            wi,
            distance: f32::INFINITY,
            irradiance: self.radiance * solid_angle,
            pdf: 1.0 / solid_angle,
        })
    }
}
