//! The runtime scene that integrators render.

use crate::Surfaces;
use glam::Vec3;
use std::borrow::Cow;
use voltrace_core::{Bounds3, Rgb};
use voltrace_media::{AreaLight, Camera, Light, Medium};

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

    /// Whether rays can reach a light by themselves (a sky, an environment map or an
    /// emissive surface).
    pub fn has_reachable_lights(&self) -> bool {
        self.lights.iter().any(Light::is_reachable)
    }

    /// The area light on surface `surface`, if it emits.
    #[inline]
    pub fn area_light(&self, surface: u32) -> Option<&AreaLight> {
        self.lights.iter().find_map(|l| match l {
            Light::Area(a) if a.surface == surface => Some(&**a),
            _ => None,
        })
    }

    /// The scene with every sky and environment map replaced by `k` directional lights
    /// and every area light by `area_points` point lights (`Light::directions`): what
    /// the two-pass and P1 methods light with. Borrowed when there is none.
    pub fn with_directions(&self, k: usize, area_points: usize) -> Cow<'_, Scene> {
        if !self.has_reachable_lights() {
            return Cow::Borrowed(self);
        }
        let lights = self
            .lights
            .iter()
            .flat_map(|l| l.directions(k, area_points))
            .collect();
        Cow::Owned(Scene {
            lights,
            ..self.clone()
        })
    }
}

/// For the crate's unit tests: an orthographic camera at +z looking down, one unit
/// high, and scenes of media alone under it.
#[cfg(test)]
pub(crate) mod test_scene {
    use super::*;
    use voltrace_media::Projection;

    /// The camera.
    pub(crate) fn camera() -> Camera {
        Camera::new(
            Vec3::Z,
            Vec3::ZERO,
            Vec3::Y,
            Projection::Orthographic { height: 1.0 },
            1.0,
        )
        .unwrap()
    }

    /// `media` under [`camera`], with no lights, surfaces or background.
    pub(crate) fn of_media(media: Vec<Medium>) -> Scene {
        Scene {
            media,
            lights: vec![],
            camera: camera(),
            background: Vec3::ZERO,
            surfaces: Default::default(),
        }
    }
}
