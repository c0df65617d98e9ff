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

    /// The colour of a pixel with coverage `alpha` with the backdrop taken out: the
    /// media alone, over a transparent background, as a PNG with alpha shows them.
    /// Only a constant backdrop can be taken out (see [`Scene::constant_backdrop`]);
    /// otherwise the colour comes back as it is.
    pub fn without_backdrop(&self, rgb: Rgb, alpha: f32) -> Rgb {
        match self.constant_backdrop() {
            // The backdrop is seen through the media with weight 1 - alpha
            Some(b) => (rgb - b * (1.0 - alpha)).max(Rgb::ZERO),
            None => rgb,
        }
    }

    /// The radiance every camera ray that leaves the scene sees, when it is the same
    /// in every direction: the backdrop and skies uniform over the whole sphere, with
    /// no surfaces in front of them. `None` with a surface, a hemisphere sky, a sun
    /// and sky or an environment map.
    pub fn constant_backdrop(&self) -> Option<Rgb> {
        if !self.surfaces.is_empty() {
            return None;
        }
        let mut backdrop = self.background;
        for l in self.lights.iter().filter(|l| l.is_environment()) {
            match l {
                Light::Sky(sky) if sky.up().is_none() => backdrop += sky.radiance_value(),
                _ => return None,
            }
        }
        Some(backdrop)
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

#[cfg(test)]
mod tests {
    use super::*;
    use voltrace_media::UniformSky;

    #[test]
    fn a_constant_backdrop_is_the_background_and_whole_sphere_skies() {
        let mut s = test_scene::of_media(vec![]);
        s.background = Vec3::new(0.1, 0.2, 0.3);
        assert_eq!(s.constant_backdrop(), Some(s.background));
        s.lights
            .push(Light::Sky(UniformSky::new(Vec3::splat(0.5), None)));
        assert_eq!(s.constant_backdrop(), Some(Vec3::new(0.6, 0.7, 0.8)));
        // Half covered, the backdrop weighs 1/2 in the colour and is taken out
        let c = s.without_backdrop(Vec3::new(0.3, 0.5, 0.9), 0.5);
        assert!(
            (c - Vec3::new(0.0, 0.15, 0.5)).abs().max_element() < 1e-6,
            "{c}"
        );
        s.lights
            .push(Light::Sky(UniformSky::new(Vec3::ONE, Some(Vec3::Z))));
        assert_eq!(s.constant_backdrop(), None);
        assert_eq!(s.without_backdrop(Vec3::ONE, 0.5), Vec3::ONE);
    }
}
