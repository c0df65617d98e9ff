//! The surfaces of a scene (paper §1, §3.2: densities ray traced together with other
//! objects): their geometry, one material each, and the specular recursion limit; and
//! the transmittance of the surfaces along a shadow ray: 0 past an opaque surface or a
//! glass interface, the undeflected transmission of each thin glass pane it crosses
//! (Mitsuba treats a thin dielectric's transmission the same way, as a null
//! interaction that shadow rays pass).

use std::borrow::Cow;
use voltrace_core::{Ray, Rgb};
use voltrace_geometry::{Geometry, Material, SurfaceHit, Texture};

/// Most thin glass panes a shadow ray passes before it counts as blocked.
const MAX_PANES: usize = 16;

/// Surfaces and their materials; empty by default.
#[derive(Clone, Debug, Default)]
pub struct Surfaces {
    /// Every surface's shapes, with the BVH.
    pub geometry: Geometry,
    /// `materials[surface]`.
    pub materials: Vec<Material>,
    /// `textures[surface]`: the colour texture of an opaque surface (a diffuse or
    /// plastic base's albedo, a mirror's or conductor's tint), read at each hit instead
    /// of its material's colour (empty, or `None` for an untextured surface).
    pub textures: Vec<Option<Texture>>,
    /// `one_sided[surface]`: black seen from behind its shading normal (empty, or
    /// false: both sides shade alike).
    pub one_sided: Vec<bool>,
}

impl Surfaces {
    /// Whether the scene has no surface.
    pub fn is_empty(&self) -> bool {
        self.geometry.is_empty()
    }

    /// The material at `hit`: its surface's, with a texture's value at the hit's
    /// coordinates as its colour where the surface has one.
    #[inline]
    pub fn material_at(&self, hit: &SurfaceHit) -> Option<Cow<'_, Material>> {
        let material = self.materials.get(hit.surface as usize)?;
        let Some(Some(t)) = self.textures.get(hit.surface as usize) else {
            return Some(Cow::Borrowed(material));
        };
        let c = t.eval(hit.uv);
        Some(Cow::Owned(match material {
            Material::Diffuse { .. } => Material::Diffuse { albedo: c },
            Material::Mirror { .. } => Material::Mirror { reflectance: c },
            &Material::Conductor { eta, k, .. } => Material::Conductor {
                eta,
                k,
                specular: c,
            },
            &Material::RoughConductor {
                eta, k, microfacet, ..
            } => Material::RoughConductor {
                eta,
                k,
                specular: c,
                microfacet,
            },
            Material::Plastic(p) => Material::Plastic(p.with_albedo(c)),
            other => *other,
        }))
    }

    /// Whether `hit` is seen from the back of a one-sided surface along `wo` (toward
    /// the viewer): it reflects nothing there.
    #[inline]
    pub fn seen_from_behind(&self, hit: &SurfaceHit, wo: glam::Vec3) -> bool {
        self.one_sided.get(hit.surface as usize) == Some(&true) && wo.dot(hit.shading_n) <= 0.0
    }

    /// Whether some surface is thin glass (shadow rays pass it).
    pub fn has_thin_glass(&self) -> bool {
        self.materials
            .iter()
            .any(|m| matches!(m, Material::ThinGlass { .. }))
    }

    /// The surfaces' transmittance along `ray` (unit direction) up to `t_max`: zero
    /// past any surface but thin glass, the product of the panes' transmissions
    /// otherwise (one past none).
    pub fn transmittance(&self, ray: &Ray, t_max: f32) -> Rgb {
        if !self.has_thin_glass() {
            return if self.geometry.occluded(ray, t_max) {
                Rgb::ZERO
            } else {
                Rgb::ONE
            };
        }
        let mut t = Rgb::ONE;
        let mut r = *ray;
        let mut left = t_max;
        for _ in 0..MAX_PANES {
            let Some(hit) = self.geometry.intersect(&r, left) else {
                return t;
            };
            match self.materials.get(hit.surface as usize) {
                Some(m @ Material::ThinGlass { .. }) => {
                    t *= m.thin_transmission(r.d, hit.shading_n)
                }
                _ => return Rgb::ZERO,
            }
            left -= hit.t;
            r = Ray::new(hit.p, r.d);
        }
        Rgb::ZERO
    }
}
