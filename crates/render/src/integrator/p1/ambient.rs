//! A uniform sky in P1, exactly by linearity (docs/THEORY.md §11.2).
//!
//! Under a sky of the same radiance `L_u` from every direction, with no surface to hide
//! part of it, write the radiance as `L = L_u + L'`. Since `integral p L_u = L_u` for
//! any phase function, the transfer equation (§2.1) for `L'` is the one for `L` with
//! that sky taken away and the medium's emission lowered by `L_u`:
//!
//! ```text
//! w . grad L' = -sigma_t L' + sigma_s integral p L' dw' + sigma_a (Le - L_u)
//! ```
//!
//! P1 therefore lights the medium without the sky, solves once more for the *deficit*:
//! the field of the same medium emitting `L_u` alone, lit by nothing, which it
//! subtracts; and the eye pass adds `L_u` to the radiance in-scattered per unit
//! `sigma_s`. Rays that leave the scene still see the sky. A conservative medium
//! (`sigma_a = 0`) has no deficit and renders `L_u` exactly, whatever its density and
//! phase function (the white furnace); an absorbing one loses `sigma_a L_u` per unit
//! length, carried by P1 as any emission is. The delta-scaled medium (§5.9) has the
//! same `sigma_a`, so the same holds there.

use crate::Scene;
use glam::Vec3;
use std::borrow::Cow;
use voltrace_core::Rgb;
use voltrace_media::{GridMedium, Light, Medium};

/// Whether P1 takes `light` as ambient: a uniform sky over the whole sphere.
fn is_uniform_sky(light: &Light) -> bool {
    matches!(light, Light::Sky(s) if s.up().is_none())
}

/// The summed radiance of `scene`'s whole-sphere uniform skies, where P1 takes them as
/// ambient: one grid medium and no surface (a surface would hide part of the sky
/// from the medium, and its own shading needs the sky's directions).
pub(crate) fn uniform_sky(scene: &Scene) -> Option<Rgb> {
    if !matches!(scene.media[..], [Medium::Grid(_)]) || !scene.surfaces.geometry.is_empty() {
        return None;
    }
    let radiance = scene
        .lights
        .iter()
        .filter_map(|l| match l {
            Light::Sky(s) if is_uniform_sky(l) => Some(s.radiance_value()),
            _ => None,
        })
        .fold(None, |sum: Option<Rgb>, l| {
            Some(sum.unwrap_or(Vec3::ZERO) + l)
        })?;
    (radiance != Vec3::ZERO).then_some(radiance)
}

/// The scene P1 lights the medium with: `scene` without the skies [`uniform_sky`]
/// takes as ambient (borrowed when there are none).
pub(crate) fn without_uniform_sky(scene: &Scene) -> Cow<'_, Scene> {
    if uniform_sky(scene).is_none() {
        return Cow::Borrowed(scene);
    }
    Cow::Owned(Scene {
        lights: scene
            .lights
            .iter()
            .filter(|l| !is_uniform_sky(l))
            .cloned()
            .collect(),
        ..scene.clone()
    })
}

/// The medium whose field is the deficit: `m` emitting `radiance` uniformly and
/// nothing else (`None` where it absorbs nothing, so that the deficit is zero).
pub(super) fn deficit_medium(m: &GridMedium, radiance: Rgb) -> Option<GridMedium> {
    if m.albedo_grid.is_none() && m.albedo == Vec3::ONE {
        return None;
    }
    let mut emitting = m.clone();
    emitting.emission = radiance;
    emitting.emission_grid = None;
    emitting.temperature = None;
    Some(emitting)
}

#[cfg(test)]
mod tests {
    use super::*;
    use voltrace_media::{DirectionalLight, UniformSky};

    fn scene(lights: Vec<Light>) -> Scene {
        let bounds = voltrace_core::Bounds3::new(Vec3::ZERO, Vec3::ONE);
        let grid = voltrace_core::DenseGrid::from_fn([2, 2, 2], bounds, |_| 1.0).unwrap();
        let phase = voltrace_core::PhaseFunction::Isotropic;
        let m = GridMedium::new(grid.into(), 1.0, Vec3::splat(0.9), phase, None).unwrap();
        let camera = voltrace_media::Camera::new(
            Vec3::new(0.5, -1.5, 0.5),
            Vec3::splat(0.5),
            Vec3::Z,
            voltrace_media::Projection::Perspective { fov_y: 0.6 },
            1.0,
        )
        .unwrap();
        Scene {
            media: vec![Medium::Grid(m)],
            lights,
            camera,
            background: Vec3::ZERO,
            surfaces: Default::default(),
        }
    }

    #[test]
    fn only_whole_sphere_uniform_skies_are_ambient() {
        let sun = Light::Directional(DirectionalLight {
            direction: Vec3::Z,
            irradiance: Vec3::ONE,
            cos_half_angle: 1.0,
        });
        let whole = Light::Sky(UniformSky::new(Vec3::new(0.1, 0.2, 0.3), None));
        let half = Light::Sky(UniformSky::new(Vec3::ONE, Some(Vec3::Z)));
        let s = scene(vec![sun.clone(), whole.clone(), half.clone(), whole]);
        assert_eq!(uniform_sky(&s), Some(Vec3::new(0.2, 0.4, 0.6)));
        let lit = without_uniform_sky(&s);
        assert_eq!(lit.lights.len(), 2);
        assert!(lit.lights.iter().all(|l| !is_uniform_sky(l)));
        let s = scene(vec![sun, half]);
        assert_eq!(uniform_sky(&s), None);
        assert!(matches!(without_uniform_sky(&s), Cow::Borrowed(_)));
    }
}
