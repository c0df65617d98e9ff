//! Surface materials (paper §1: the density "seen in reflections and refractions"):
//! Lambertian diffuse, perfect mirror, glass, a smooth dielectric with exact Fresnel
//! reflectance (pbrt-v4 §9.5), and thin glass, a pane of it with no thickness: the
//! light that enters leaves undeflected, after the internal reflections between its two
//! faces are summed (R' = R + T^2 R / (1 - R^2) = 2R / (1 + R), as Mitsuba's
//! `thindielectric`). Directions point away from the surface; `n` is
//! the shading normal as the shape gives it (either side).

use glam::Vec3;
use voltrace_core::Rgb;

/// The closed set of materials.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Material {
    /// Lambertian: f = albedo / pi.
    Diffuse {
        /// Reflectance per channel, in [0, 1].
        albedo: Rgb,
    },
    /// A perfect mirror.
    Mirror {
        /// Reflectance per channel, in [0, 1].
        reflectance: Rgb,
    },
    /// A smooth dielectric: Fresnel reflection and refraction.
    Glass {
        /// Index of refraction inside (outside is 1).
        ior: f32,
        /// Transmission colour per channel, in [0, 1].
        tint: Rgb,
    },
    /// A thin pane of dielectric: reflection with the summed reflectance of its two
    /// faces, and undeflected transmission.
    ThinGlass {
        /// Index of refraction of the pane (outside is 1).
        ior: f32,
        /// Transmission colour per channel, in [0, 1].
        tint: Rgb,
    },
}

/// A sampled direction and its weight f cos / pdf.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSample {
    /// Incident direction (away from the surface).
    pub wi: Vec3,
    /// f |cos| / pdf.
    pub weight: Rgb,
    /// Whether it is a specular (delta) direction.
    pub specular: bool,
}

/// Unpolarised Fresnel reflectance of a dielectric interface, for light meeting it at
/// cosine `cos_i` (> 0) from the side of index `eta_i` toward index `eta_t`.
pub fn fresnel_dielectric(cos_i: f32, eta_i: f32, eta_t: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin_t = eta_i / eta_t * (1.0 - cos_i * cos_i).max(0.0).sqrt();
    if sin_t >= 1.0 {
        return 1.0; // total internal reflection
    }
    let cos_t = (1.0 - sin_t * sin_t).max(0.0).sqrt();
    let r_par = (eta_t * cos_i - eta_i * cos_t) / (eta_t * cos_i + eta_i * cos_t);
    let r_perp = (eta_i * cos_i - eta_t * cos_t) / (eta_i * cos_i + eta_t * cos_t);
    0.5 * (r_par * r_par + r_perp * r_perp)
}

/// Mirror reflection of `wo` about `n`.
#[inline]
pub fn reflect(wo: Vec3, n: Vec3) -> Vec3 {
    2.0 * wo.dot(n) * n - wo
}

impl Material {
    /// Whether every direction it scatters into is a delta (mirror, glass).
    pub fn is_specular(&self) -> bool {
        !matches!(self, Material::Diffuse { .. })
    }

    /// The BSDF times |cos theta_i| for non-delta materials (zero for delta ones, and
    /// for directions on the other side of a diffuse surface from `wo`).
    #[inline]
    pub fn eval_cos(&self, wo: Vec3, wi: Vec3, n: Vec3) -> Rgb {
        match *self {
            Material::Diffuse { albedo } => {
                let (co, ci) = (wo.dot(n), wi.dot(n));
                if co * ci <= 0.0 {
                    Vec3::ZERO
                } else {
                    albedo * (ci.abs() * std::f32::consts::FRAC_1_PI)
                }
            }
            _ => Vec3::ZERO,
        }
    }

    /// The density of [`Material::sample`] choosing the non-delta direction `wi`
    /// (cos / pi on `wo`'s side of a diffuse surface; 0 for delta materials).
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3, n: Vec3) -> f32 {
        match *self {
            Material::Diffuse { .. } => {
                let (co, ci) = (wo.dot(n), wi.dot(n));
                if co * ci <= 0.0 {
                    0.0
                } else {
                    ci.abs() * std::f32::consts::FRAC_1_PI
                }
            }
            _ => 0.0,
        }
    }

    /// The specular directions leaving toward `wo` and their weights: one for a mirror,
    /// reflection and refraction (Fresnel-weighted) for glass, none for diffuse.
    pub fn specular_lobes(&self, wo: Vec3, n: Vec3) -> [Option<BsdfSample>; 2] {
        match *self {
            Material::Diffuse { .. } => [None, None],
            Material::Mirror { reflectance } => [
                Some(BsdfSample {
                    wi: reflect(wo, n),
                    weight: reflectance,
                    specular: true,
                }),
                None,
            ],
            Material::Glass { ior, tint } => {
                let cos_o = wo.dot(n);
                // Entering (wo outside, on the normal's side) or leaving the glass.
                let (n_f, eta_i, eta_t) = if cos_o >= 0.0 {
                    (n, 1.0, ior)
                } else {
                    (-n, ior, 1.0)
                };
                let cos_i = cos_o.abs();
                let f = fresnel_dielectric(cos_i, eta_i, eta_t);
                let reflection = Some(BsdfSample {
                    wi: reflect(wo, n_f),
                    weight: Vec3::splat(f),
                    specular: true,
                });
                let eta = eta_i / eta_t;
                let sin2_t = eta * eta * (1.0 - cos_i * cos_i).max(0.0);
                let refraction = (f < 1.0 && sin2_t < 1.0).then(|| {
                    let cos_t = (1.0 - sin2_t).sqrt();
                    BsdfSample {
                        wi: (-eta * wo + (eta * cos_i - cos_t) * n_f).normalize(),
                        weight: tint * (1.0 - f),
                        specular: true,
                    }
                });
                [reflection, refraction]
            }
            Material::ThinGlass { ior, tint } => {
                let cos_i = wo.dot(n).abs();
                let r = fresnel_dielectric(cos_i, 1.0, ior);
                // The two faces' interreflections: R' = 2R / (1 + R).
                let r = if r < 1.0 { 2.0 * r / (1.0 + r) } else { 1.0 };
                let n_f = if wo.dot(n) >= 0.0 { n } else { -n };
                let reflection = Some(BsdfSample {
                    wi: reflect(wo, n_f),
                    weight: Vec3::splat(r),
                    specular: true,
                });
                let transmission = (r < 1.0).then_some(BsdfSample {
                    wi: -wo,
                    weight: tint * (1.0 - r),
                    specular: true,
                });
                [reflection, transmission]
            }
        }
    }

    /// The undeflected transmission of thin glass for light along `d` through a pane
    /// of normal `n` (either side): tint (1 - R'); zero for every other material.
    pub fn thin_transmission(&self, d: Vec3, n: Vec3) -> Rgb {
        match *self {
            Material::ThinGlass { ior, tint } => {
                let r = fresnel_dielectric(d.dot(n).abs(), 1.0, ior);
                let r = if r < 1.0 { 2.0 * r / (1.0 + r) } else { 1.0 };
                tint * (1.0 - r)
            }
            _ => Vec3::ZERO,
        }
    }

    /// Samples a direction: cosine-weighted for diffuse (on `wo`'s side), one lobe
    /// chosen by its weight for glass and thin glass. `u` is uniform in [0, 1)^3.
    pub fn sample(&self, wo: Vec3, n: Vec3, u: [f32; 3]) -> Option<BsdfSample> {
        match *self {
            Material::Diffuse { albedo } => {
                let side = if wo.dot(n) >= 0.0 { n } else { -n };
                let (t, b) = side.any_orthonormal_pair();
                let r = u[0].sqrt();
                let phi = 2.0 * std::f32::consts::PI * u[1];
                let z = (1.0 - u[0]).max(0.0).sqrt();
                let wi = (t * (r * phi.cos()) + b * (r * phi.sin()) + side * z).normalize();
                Some(BsdfSample {
                    wi,
                    weight: albedo,
                    specular: false,
                })
            }
            Material::Mirror { .. } => self.specular_lobes(wo, n)[0],
            Material::Glass { .. } | Material::ThinGlass { .. } => {
                let [r, t] = self.specular_lobes(wo, n);
                let r = r?;
                let Some(t) = t else { return Some(r) };
                // Choose by the Fresnel reflectance; the weights divide by the choice.
                let pr = r.weight.x;
                if u[2] < pr {
                    Some(BsdfSample {
                        weight: Vec3::ONE,
                        ..r
                    })
                } else {
                    Some(BsdfSample {
                        weight: t.weight / (1.0 - pr),
                        ..t
                    })
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thin_glass_sums_its_faces_and_does_not_deflect() {
        let pane = Material::ThinGlass {
            ior: 1.5,
            tint: Vec3::ONE,
        };
        let n = Vec3::Z;
        // Normal incidence: R = 0.04 per face, R' = 2R / (1 + R) = 0.076923.
        let [r, t] = pane.specular_lobes(Vec3::Z, n);
        let (r, t) = (r.unwrap(), t.unwrap());
        assert!((r.weight.x - 0.08 / 1.04).abs() < 1e-6, "{r:?}");
        assert_eq!(t.wi, Vec3::NEG_Z);
        assert_eq!(pane.thin_transmission(Vec3::NEG_Z, n), t.weight);
        assert!((r.weight.x + t.weight.x - 1.0).abs() < 1e-6);
        assert_eq!(pane.thin_transmission(Vec3::NEG_Z, n), t.weight);
        // From the other side and obliquely: the same reflectance, straight through.
        let wo = Vec3::new(0.6, 0.0, -0.8);
        let [r2, t2] = pane.specular_lobes(wo, n);
        let front = pane.specular_lobes(Vec3::new(0.6, 0.0, 0.8), n)[0].unwrap();
        assert!((r2.unwrap().weight.x - front.weight.x).abs() < 1e-6);
        assert_eq!(t2.unwrap().wi, -wo);
        assert!((r2.unwrap().wi - Vec3::new(-0.6, 0.0, -0.8)).length() < 1e-6);
    }

    #[test]
    fn fresnel_at_normal_incidence_and_total_internal_reflection() {
        // ((n - 1) / (n + 1))^2 = 0.04 for n = 1.5.
        assert!((fresnel_dielectric(1.0, 1.0, 1.5) - 0.04).abs() < 1e-6);
        assert!((fresnel_dielectric(1.0, 1.5, 1.0) - 0.04).abs() < 1e-6);
        // Beyond the critical angle asin(1/1.5) = 41.8 degrees from inside: all reflected.
        let cos = 45f32.to_radians().cos();
        assert_eq!(fresnel_dielectric(cos, 1.5, 1.0), 1.0);
        // Grazing: all reflected.
        assert!(fresnel_dielectric(1e-4, 1.0, 1.5) > 0.99);
    }

    #[test]
    fn refraction_obeys_snell_and_energy_splits() {
        let glass = Material::Glass {
            ior: 1.5,
            tint: Vec3::ONE,
        };
        let n = Vec3::Z;
        let theta_o = 30f32.to_radians();
        let wo = Vec3::new(theta_o.sin(), 0.0, theta_o.cos());
        let [r, t] = glass.specular_lobes(wo, n);
        let (r, t) = (r.unwrap(), t.unwrap());
        assert!((r.wi - Vec3::new(-wo.x, 0.0, wo.z)).length() < 1e-6);
        // sin(theta_t) = sin(theta_o) / 1.5, on the far side, mirrored in x.
        let sin_t = (t.wi.x * t.wi.x + t.wi.y * t.wi.y).sqrt();
        assert!((sin_t - theta_o.sin() / 1.5).abs() < 1e-6 && t.wi.z < 0.0 && t.wi.x < 0.0);
        assert!((r.weight.x + t.weight.x - 1.0).abs() < 1e-6);
    }

    #[test]
    fn diffuse_sampling_weight_matches_eval_over_pdf() {
        let m = Material::Diffuse {
            albedo: Vec3::new(0.8, 0.5, 0.2),
        };
        let n = Vec3::new(0.0, 0.6, 0.8);
        let wo = Vec3::new(0.3, 0.1, 0.9).normalize();
        // Monte Carlo estimate of the albedo: mean of the weights = albedo; and the
        // cosine-weighted pdf cos/pi reproduces eval_cos / pdf = albedo pointwise.
        for k in 0..64 {
            let u = [(k as f32 + 0.5) / 64.0, ((k * 37) % 64) as f32 / 64.0, 0.5];
            let s = m.sample(wo, n, u).unwrap();
            let cos = s.wi.dot(n);
            assert!(cos >= 0.0);
            if cos > 1e-3 {
                let pdf = cos / std::f32::consts::PI;
                let ratio = m.eval_cos(wo, s.wi, n) / pdf;
                assert!(
                    (ratio - s.weight).abs().max_element() < 1e-4,
                    "{ratio} vs {}",
                    s.weight
                );
            }
        }
    }
}
