//! Rough interfaces (Walter et al. 2007, "Microfacet Models for Refraction through
//! Rough Surfaces"; pbrt-v4 §9.6-9.7): microfacet reflection, the lobe of rough
//! conductors and of a rough plastic's coating, and the reflection and refraction of a
//! rough dielectric. Each gives the BSDF times |cos theta_i| and the density of its own
//! sampling, which draws microfacet normals from the distribution ([`Microfacet`]).
//!
//! Refraction carries importance, as voltrace's smooth glass: the radiance scale
//! (eta_i / eta_t)^2 of crossing an interface is left out, which is exact for light
//! that leaves the dielectric again (a medium in a glass box, a glass object in air).

use crate::fresnel::fresnel_dielectric;
use crate::material::reflect;
use crate::microfacet::Microfacet;
use glam::Vec3;

/// Microfacet reflection toward `wo` of light from `wi`, both on `n`'s side:
/// D(h) G(wo, wi) / (4 wo.n) (the BSDF times wi.n, its Fresnel factor left to the
/// caller) and wo.h, the cosine that factor takes; `None` off the lobe.
pub(crate) fn reflection(mf: &Microfacet, wo: Vec3, wi: Vec3, n: Vec3) -> Option<(f32, f32)> {
    let (co, ci) = (wo.dot(n), wi.dot(n));
    if co <= 0.0 || ci <= 0.0 {
        return None;
    }
    let h = (wo + wi).try_normalize()?;
    let g = mf.g1(wo, h, n) * mf.g1(wi, h, n);
    Some((mf.d(h, n) * g / (4.0 * co), wo.dot(h).max(0.0)))
}

/// The density per solid angle of [`sample_reflection`] choosing `wi`.
pub(crate) fn reflection_pdf(mf: &Microfacet, wo: Vec3, wi: Vec3, n: Vec3) -> f32 {
    if wo.dot(n) <= 0.0 || wi.dot(n) <= 0.0 {
        return 0.0;
    }
    let Some(h) = (wo + wi).try_normalize() else {
        return 0.0;
    };
    mf.pdf(wo, h, n) / (4.0 * wi.dot(h).abs().max(1e-12))
}

/// Reflects `wo` about a sampled microfacet normal; `None` when it leaves below `n`.
pub(crate) fn sample_reflection(mf: &Microfacet, wo: Vec3, n: Vec3, u: [f32; 2]) -> Option<Vec3> {
    let m = mf.sample(wo, n, u);
    let wi = reflect(wo, m);
    (wi.dot(n) > 0.0).then_some(wi)
}

/// A rough dielectric interface of relative index `ior` (inside over outside; the
/// normal points outside).
#[derive(Clone, Copy, Debug)]
pub(crate) struct RoughDielectric {
    pub mf: Microfacet,
    pub ior: f32,
}

impl RoughDielectric {
    /// The normal turned toward `wo`, and the indices on `wo`'s side and beyond.
    fn sides(&self, wo: Vec3, n: Vec3) -> (Vec3, f32, f32) {
        if wo.dot(n) >= 0.0 {
            (n, 1.0, self.ior)
        } else {
            (-n, self.ior, 1.0)
        }
    }

    /// The BSDF times |wi.n| for light from `wi` leaving toward `wo` (reflected when
    /// both lie on one side, refracted otherwise), and the density of
    /// [`sample`](Self::sample) choosing `wi`.
    pub fn eval_pdf(&self, wo: Vec3, wi: Vec3, n: Vec3) -> (f32, f32) {
        let (n_f, eta_i, eta_t) = self.sides(wo, n);
        let (co, ci) = (wo.dot(n_f), wi.dot(n_f));
        if co <= 0.0 || ci == 0.0 {
            return (0.0, 0.0);
        }
        let mf = &self.mf;
        if ci > 0.0 {
            let Some(h) = (wo + wi).try_normalize() else {
                return (0.0, 0.0);
            };
            let f = fresnel_dielectric(wo.dot(h), eta_i, eta_t);
            let g = mf.g1(wo, h, n_f) * mf.g1(wi, h, n_f);
            let value = f * mf.d(h, n_f) * g / (4.0 * co);
            let pdf = f * mf.pdf(wo, h, n_f) / (4.0 * wo.dot(h).abs().max(1e-12));
            return (value, pdf);
        }
        // The generalised half vector of refraction, on the side of wo.
        let eta = eta_t / eta_i;
        let Some(mut h) = (wo + eta * wi).try_normalize() else {
            return (0.0, 0.0);
        };
        if h.dot(n_f) < 0.0 {
            h = -h;
        }
        let (oh, ih) = (wo.dot(h), wi.dot(h));
        // Microfacets seen from the back by either direction pass nothing.
        if oh <= 0.0 || ih >= 0.0 {
            return (0.0, 0.0);
        }
        let t = 1.0 - fresnel_dielectric(oh, eta_i, eta_t);
        let denom = (ih + oh / eta) * (ih + oh / eta);
        if denom <= 0.0 {
            return (0.0, 0.0);
        }
        let g = mf.g1(wo, h, n_f) * mf.g1(wi, h, n_f);
        let value = t * mf.d(h, n_f) * g * (ih * oh).abs() / (denom * co);
        let pdf = t * mf.pdf(wo, h, n_f) * ih.abs() / denom;
        (value, pdf)
    }

    /// Samples a microfacet normal, then reflection or refraction about it by its
    /// Fresnel reflectance; `u` is uniform in [0, 1)^3.
    pub fn sample(&self, wo: Vec3, n: Vec3, u: [f32; 3]) -> Option<Vec3> {
        let (n_f, eta_i, eta_t) = self.sides(wo, n);
        if wo.dot(n_f) <= 0.0 {
            return None;
        }
        let m = self.mf.sample(wo, n_f, [u[0], u[1]]);
        let cos = wo.dot(m);
        if cos <= 0.0 {
            return None;
        }
        let f = fresnel_dielectric(cos, eta_i, eta_t);
        if u[2] < f {
            let wi = reflect(wo, m);
            return (wi.dot(n_f) > 0.0).then_some(wi);
        }
        let e = eta_i / eta_t;
        let sin2_t = e * e * (1.0 - cos * cos).max(0.0);
        if sin2_t >= 1.0 {
            return None;
        }
        let wi = (-e * wo + (e * cos - (1.0 - sin2_t).sqrt()) * m).normalize();
        (wi.dot(n_f) < 0.0).then_some(wi)
    }
}
