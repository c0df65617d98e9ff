//! The runtime scene that integrators render.

use crate::Surfaces;
use glam::Vec3;
use std::borrow::Cow;
use voltrace_core::{Bounds3, Rgb};
use voltrace_media::{Camera, Light, Medium};

/// Everything an integrator needs to know about what is being rendered.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Participating media; where they overlap, extinction adds.
    pub media: Vec<Medium>,
    /// Lights.
    pub lights: Vec<Light>,
    /// The camera.
    pub camera: Camera,
    /// Radiance that camera rays leaving the scene see on top of the environment
    /// lights, lighting nothing (a backdrop; zero unless a scene asks for one).
    pub background: Rgb,
    /// Opaque and specular surfaces among the media.
    pub surfaces: Surfaces,
}

impl Scene {
    /// World box around every medium (`None` without media).
    pub fn media_bounds(&self) -> Option<Bounds3> {
        self.media
            .iter()
            .map(Medium::world_bounds)
            .reduce(|a, b| a.union(&b))
    }

    /// Radiance of the environment lights (sky, environment maps) along `d`, the
    /// direction of a ray that leaves the scene.
    #[inline]
    pub fn environment_radiance(&self, d: Vec3) -> Rgb {
        self.lights
            .iter()
            .filter(|l| l.is_environment())
            .map(|l| l.escaped_radiance(d))
            .sum()
    }

    /// What a camera ray that leaves the scene along `d` sees: the environment and
    /// the backdrop.
    #[inline]
    pub fn seen_radiance(&self, d: Vec3) -> Rgb {
        self.background + self.environment_radiance(d)
    }

    /// Whether a light is a sky or an environment map.
    pub fn has_environment(&self) -> bool {
        self.lights.iter().any(Light::is_environment)
    }

    /// The scene with every sky and environment map replaced by `k` directional lights
    /// (`Light::directions`): what the two-pass and P1 methods light with. Borrowed
    /// when there is no environment.
    pub fn with_directions(&self, k: usize) -> Cow<'_, Scene> {
        if !self.has_environment() {
            return Cow::Borrowed(self);
        }
        let lights = self.lights.iter().flat_map(|l| l.directions(k)).collect();
        Cow::Owned(Scene {
            lights,
            ..self.clone()
        })
    }
}
