//! Plastic: a diffuse base under a dielectric coating, smooth or rough (the model of
//! Mitsuba's `plastic` and `roughplastic`, after Weidlich & Wilkie 2007). Light either
//! reflects off the coating (a mirror or microfacet lobe with the coating's Fresnel
//! reflectance), or crosses it, scatters diffusely in the base, and leaves again. The
//! base and the coating's underside exchange light many times; summed, the diffuse
//! term is
//!
//!   f_d = albedo / (1 - R_int) / eta^2 * t(wo) t(wi) / pi
//!
//! with t(w) the coating's transmittance from outside at w (1 - F for a smooth
//! coating, the rough interface's directional transmittance for a rough one), and R_int
//! the cosine-weighted mean reflectance of its underside, total internal reflection
//! included (`nonlinear`: albedo R_int, the colour shift of the repeated bounces).

use crate::fresnel::{fresnel_dielectric, fresnel_diffuse_reflectance};
use crate::microfacet::Microfacet;
use crate::rough;
use glam::Vec3;
use voltrace_core::Rgb;

/// The number of cosines at which a rough coating's transmittance is tabulated.
const TABLE: usize = 64;

/// A coated diffuse material; build it with [`Plastic::new`], which computes the
/// coating's terms once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plastic {
    /// The base's reflectance per channel, in [0, 1].
    pub albedo: Rgb,
    /// A tint of the coating's reflection per channel, in [0, 1] (1: none).
    pub specular: Rgb,
    /// The coating's index relative to the outside (> 1).
    pub ior: f32,
    /// The coating's roughness; `None`: a smooth coating.
    pub microfacet: Option<Microfacet>,
    /// Whether the repeated bounces under the coating shift the colour.
    pub nonlinear: bool,
    /// R_int: the cosine-weighted mean reflectance of the coating's underside.
    internal_reflectance: f32,
    /// The share of samples steered to the coating, before its Fresnel factor:
    /// mean(specular) / (mean(albedo) + mean(specular)), as Mitsuba's.
    specular_weight: f32,
    /// A rough coating's transmittance t(mu) at mu = i / (TABLE - 1).
    transmittance: [f32; TABLE],
}

impl Plastic {
    /// The material; `ior` > 1 and colours in [0, 1] are the caller's to check (the
    /// scene builder does, naming the key).
    pub fn new(
        albedo: Rgb,
        specular: Rgb,
        ior: f32,
        microfacet: Option<Microfacet>,
        nonlinear: bool,
    ) -> Self {
        let mut transmittance = [0.0; TABLE];
        let internal_reflectance = match &microfacet {
            None => fresnel_diffuse_reflectance(ior, 1.0),
            Some(mf) => {
                // As Mitsuba's roughplastic defines them: t(mu) the rough interface's
                // transmittance from outside at 64 cosines, R_int twice the mean of
                // R(mu) mu over the same cosines from inside.
                let mut inside = 0.0;
                for (i, t) in transmittance.iter_mut().enumerate() {
                    let mu = (i as f32 / (TABLE - 1) as f32).max(1e-6);
                    *t = rough_albedos(mf, mu, 1.0, ior).1;
                    inside += rough_albedos(mf, mu, ior, 1.0).0 * mu;
                }
                2.0 * inside / TABLE as f32
            }
        };
        let mean = |c: Rgb| (c.x + c.y + c.z) / 3.0;
        let (d, s) = (mean(albedo), mean(specular));
        Self {
            albedo,
            specular,
            ior,
            microfacet,
            nonlinear,
            internal_reflectance,
            specular_weight: if d + s > 0.0 { s / (d + s) } else { 0.5 },
            transmittance,
        }
    }

    /// The same plastic over a base of another albedo (a texture's value at a hit);
    /// the lobe sampling keeps the weights of the material's own albedo.
    pub fn with_albedo(&self, albedo: Rgb) -> Self {
        Self { albedo, ..*self }
    }

    /// The coating's transmittance from outside at cosine `mu`.
    fn t(&self, mu: f32) -> f32 {
        if self.microfacet.is_none() {
            return 1.0 - fresnel_dielectric(mu, 1.0, self.ior);
        }
        let x = mu.clamp(0.0, 1.0) * (TABLE - 1) as f32;
        let i = (x as usize).min(TABLE - 2);
        let w = x - i as f32;
        (1.0 - w) * self.transmittance[i] + w * self.transmittance[i + 1]
    }

    /// The probability of sampling the coating's lobe for a view at cosine `co`.
    fn coating_probability(&self, co: f32) -> f32 {
        let r = (1.0 - self.t(co)) * self.specular_weight;
        let d = self.t(co) * (1.0 - self.specular_weight);
        if r + d > 0.0 {
            r / (r + d)
        } else {
            0.0
        }
    }

    /// The diffuse term times wi.n (both on `n`'s side, `n` toward `wo`).
    fn diffuse(&self, co: f32, ci: f32) -> Rgb {
        let r = if self.nonlinear {
            self.albedo * self.internal_reflectance
        } else {
            Vec3::splat(self.internal_reflectance)
        };
        self.albedo / (Vec3::ONE - r)
            * (self.t(co) * self.t(ci) * ci * std::f32::consts::FRAC_1_PI / (self.ior * self.ior))
    }

    /// The BSDF times wi.n, less a smooth coating's mirror lobe (`n` toward `wo`).
    pub(crate) fn eval_cos(&self, wo: Vec3, wi: Vec3, n: Vec3) -> Rgb {
        let (co, ci) = (wo.dot(n), wi.dot(n));
        if co <= 0.0 || ci <= 0.0 {
            return Vec3::ZERO;
        }
        let mut f = self.diffuse(co, ci);
        if let Some(mf) = &self.microfacet {
            if let Some((value, cos_h)) = rough::reflection(mf, wo, wi, n) {
                f += self.specular * (value * fresnel_dielectric(cos_h, 1.0, self.ior));
            }
        }
        f
    }

    /// The density of [`sample`](Self::sample) choosing the non-delta `wi`.
    pub(crate) fn pdf(&self, wo: Vec3, wi: Vec3, n: Vec3) -> f32 {
        let (co, ci) = (wo.dot(n), wi.dot(n));
        if co <= 0.0 || ci <= 0.0 {
            return 0.0;
        }
        let p = self.coating_probability(co);
        let lobe = self
            .microfacet
            .as_ref()
            .map_or(0.0, |mf| rough::reflection_pdf(mf, wo, wi, n));
        p * lobe + (1.0 - p) * ci * std::f32::consts::FRAC_1_PI
    }

    /// A smooth coating's mirror reflection toward `wo`: its direction and weight.
    pub(crate) fn mirror(&self, wo: Vec3, n: Vec3) -> Option<(Vec3, Rgb)> {
        let co = wo.dot(n);
        if self.microfacet.is_some() || co <= 0.0 {
            return None;
        }
        let f = fresnel_dielectric(co, 1.0, self.ior);
        Some((crate::material::reflect(wo, n), self.specular * f))
    }

    /// Samples the coating's lobe or the base (cosine-weighted) by
    /// [`coating_probability`](Self::coating_probability): the direction, its weight
    /// f cos / pdf, and whether it is the smooth coating's mirror direction.
    pub(crate) fn sample(&self, wo: Vec3, n: Vec3, u: [f32; 3]) -> Option<(Vec3, Rgb, bool)> {
        let co = wo.dot(n);
        if co <= 0.0 {
            return None;
        }
        let p = self.coating_probability(co);
        if u[2] < p {
            if let Some((wi, weight)) = self.mirror(wo, n) {
                return Some((wi, weight / p, true));
            }
        }
        let wi = if u[2] < p {
            rough::sample_reflection(self.microfacet.as_ref()?, wo, n, [u[0], u[1]])?
        } else {
            crate::material::cosine_hemisphere(n, [u[0], u[1]])
        };
        let pdf = self.pdf(wo, wi, n);
        (pdf > 0.0).then(|| (wi, self.eval_cos(wo, wi, n) / pdf, false))
    }
}

/// The directional albedos of a rough dielectric interface's reflection and
/// transmission (Fresnel and masking included, importance carried as in rough.rs)
/// for light from the side of index `eta_i` at cosine `mu`: int F D G |wo.m| / wo.n dm
/// and the same with 1 - F, each estimated over 48 x 48 stratified microfacet normals.
fn rough_albedos(mf: &Microfacet, mu: f32, eta_i: f32, eta_t: f32) -> (f32, f32) {
    let n = Vec3::Z;
    let wo = Vec3::new((1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu);
    let k = 48;
    let (mut r, mut t) = (0.0f64, 0.0f64);
    for i in 0..k {
        for j in 0..k {
            let u = [(i as f32 + 0.5) / k as f32, (j as f32 + 0.5) / k as f32];
            let m = mf.sample(wo, n, u);
            let (cos, pdf) = (wo.dot(m), mf.pdf(wo, m, n));
            if cos <= 0.0 || pdf <= 0.0 {
                continue;
            }
            let common = mf.d(m, n) * mf.g1(wo, m, n) * cos / (mu * pdf);
            let f = fresnel_dielectric(cos, eta_i, eta_t);
            let reflected = crate::material::reflect(wo, m);
            r += (f * common * mf.g1(reflected, m, n)) as f64;
            let e = eta_i / eta_t;
            let sin2_t = e * e * (1.0 - cos * cos);
            if sin2_t < 1.0 {
                let refracted = -e * wo + (e * cos - (1.0 - sin2_t).sqrt()) * m;
                t += ((1.0 - f) * common * mf.g1(refracted, m, n)) as f64;
            }
        }
    }
    let samples = (k * k) as f64;
    ((r / samples) as f32, (t / samples) as f32)
}

#[cfg(test)]
impl Plastic {
    /// The probability of sampling the base toward `wo` (tests).
    pub(crate) fn pdf_total_diffuse_share(&self, wo: Vec3, n: Vec3) -> f32 {
        1.0 - self.coating_probability(wo.dot(n))
    }
}
