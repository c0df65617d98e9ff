//! Surface materials (paper §1: the density "seen in reflections and refractions"):
//! Lambertian diffuse, perfect mirror, conductors (complex Fresnel reflectance, smooth or
//! rough), glass, a smooth dielectric with exact Fresnel reflectance (pbrt-v4 §9.5) or a
//! rough one (rough.rs), plastic (plastic.rs), and thin glass, a pane of dielectric with
//! no thickness: the light that enters leaves undeflected, after the internal
//! reflections between its two faces are summed (R' = R + T^2 R / (1 - R^2) =
//! 2R / (1 + R), as Mitsuba's `thindielectric`). Directions point away from the
//! surface; `n` is the shading normal as the shape gives it (either side). Opaque
//! materials shade both sides alike; glass tells inside (against `n`) from outside.

use crate::fresnel::fresnel_conductor;
use crate::fresnel::fresnel_dielectric;
use crate::microfacet::Microfacet;
use crate::plastic::Plastic;
use crate::rough::{self, RoughDielectric};
use glam::Vec3;
use voltrace_core::Rgb;

/// The closed set of materials.
///
/// A plastic carries its coating's transmittance table (a few hundred bytes, the
/// others a few dozen): materials are one per surface and read in place, so the size
/// costs nothing where it is used, and keeps the coating's evaluation a lookup.
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)]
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
    /// A smooth conductor: mirror reflection times its Fresnel reflectance.
    Conductor {
        /// Real part of the complex index of refraction per channel (>= 0).
        eta: Rgb,
        /// Imaginary part (the extinction coefficient) per channel (>= 0).
        k: Rgb,
        /// A tint of the reflection per channel, in [0, 1].
        specular: Rgb,
    },
    /// A rough conductor: microfacet reflection times its Fresnel reflectance.
    RoughConductor {
        /// Real part of the complex index of refraction per channel (>= 0).
        eta: Rgb,
        /// Imaginary part (the extinction coefficient) per channel (>= 0).
        k: Rgb,
        /// A tint of the reflection per channel, in [0, 1].
        specular: Rgb,
        /// The microfacet distribution.
        microfacet: Microfacet,
    },
    /// A rough dielectric: microfacet reflection and refraction.
    RoughGlass {
        /// Index of refraction inside (outside is 1).
        ior: f32,
        /// Transmission colour per channel, in [0, 1].
        tint: Rgb,
        /// The microfacet distribution.
        microfacet: Microfacet,
    },
    /// A diffuse base under a smooth or rough dielectric coating.
    Plastic(Plastic),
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

/// Mirror reflection of `wo` about `n`.
#[inline]
pub fn reflect(wo: Vec3, n: Vec3) -> Vec3 {
    2.0 * wo.dot(n) * n - wo
}

impl Material {
    /// Whether every direction it scatters into is a delta (mirror, smooth conductor,
    /// glass, thin glass).
    pub fn is_specular(&self) -> bool {
        matches!(
            self,
            Material::Mirror { .. }
                | Material::Conductor { .. }
                | Material::Glass { .. }
                | Material::ThinGlass { .. }
        )
    }

    /// Whether light passes through it (to the other side of `n`).
    pub fn transmits(&self) -> bool {
        matches!(
            self,
            Material::Glass { .. } | Material::ThinGlass { .. } | Material::RoughGlass { .. }
        )
    }

    /// The reflectance or transmission colour it is given (the albedo layer's value).
    pub fn colour(&self) -> Rgb {
        match *self {
            Material::Diffuse { albedo } => albedo,
            Material::Mirror { reflectance } => reflectance,
            Material::Conductor { specular, .. } | Material::RoughConductor { specular, .. } => {
                specular
            }
            Material::Glass { tint, .. }
            | Material::ThinGlass { tint, .. }
            | Material::RoughGlass { tint, .. } => tint,
            Material::Plastic(ref p) => p.albedo,
        }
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
            Material::RoughConductor {
                eta,
                k,
                specular,
                microfacet,
            } => {
                let n = toward(wo, n);
                rough::reflection(&microfacet, wo, wi, n).map_or(Vec3::ZERO, |(value, cos_h)| {
                    specular * fresnel_conductor(cos_h, eta, k) * value
                })
            }
            Material::RoughGlass {
                ior,
                tint,
                microfacet,
            } => {
                let (value, _) = RoughDielectric {
                    mf: microfacet,
                    ior,
                }
                .eval_pdf(wo, wi, n);
                if wi.dot(n) * wo.dot(n) < 0.0 {
                    tint * value
                } else {
                    Vec3::splat(value)
                }
            }
            Material::Plastic(ref p) => p.eval_cos(wo, wi, toward(wo, n)),
            Material::Mirror { .. }
            | Material::Conductor { .. }
            | Material::Glass { .. }
            | Material::ThinGlass { .. } => Vec3::ZERO,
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
            Material::RoughConductor { microfacet, .. } => {
                rough::reflection_pdf(&microfacet, wo, wi, toward(wo, n))
            }
            Material::RoughGlass {
                ior, microfacet, ..
            } => {
                RoughDielectric {
                    mf: microfacet,
                    ior,
                }
                .eval_pdf(wo, wi, n)
                .1
            }
            Material::Plastic(ref p) => p.pdf(wo, wi, toward(wo, n)),
            Material::Mirror { .. }
            | Material::Conductor { .. }
            | Material::Glass { .. }
            | Material::ThinGlass { .. } => 0.0,
        }
    }

    /// The specular directions leaving toward `wo` and their weights: one for a mirror,
    /// a smooth conductor and a smooth plastic's coating, reflection and refraction
    /// (Fresnel-weighted) for glass, none for diffuse and rough materials.
    pub fn specular_lobes(&self, wo: Vec3, n: Vec3) -> [Option<BsdfSample>; 2] {
        match *self {
            Material::Diffuse { .. }
            | Material::RoughConductor { .. }
            | Material::RoughGlass { .. } => [None, None],
            Material::Conductor { eta, k, specular } => {
                let n = toward(wo, n);
                [
                    Some(BsdfSample {
                        wi: reflect(wo, n),
                        weight: specular * fresnel_conductor(wo.dot(n), eta, k),
                        specular: true,
                    }),
                    None,
                ]
            }
            Material::Plastic(ref p) => [
                p.mirror(wo, toward(wo, n)).map(|(wi, weight)| BsdfSample {
                    wi,
                    weight,
                    specular: true,
                }),
                None,
            ],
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
    /// chosen by its weight for glass, thin glass and plastic, microfacet normals for
    /// rough materials. `u` is uniform in [0, 1)^3.
    pub fn sample(&self, wo: Vec3, n: Vec3, u: [f32; 3]) -> Option<BsdfSample> {
        match *self {
            Material::Diffuse { albedo } => Some(BsdfSample {
                wi: cosine_hemisphere(toward(wo, n), [u[0], u[1]]),
                weight: albedo,
                specular: false,
            }),
            Material::Mirror { .. } | Material::Conductor { .. } => self.specular_lobes(wo, n)[0],
            Material::RoughConductor { microfacet, .. } => {
                let wi = rough::sample_reflection(&microfacet, wo, toward(wo, n), [u[0], u[1]])?;
                self.weighed(wo, wi, n)
            }
            Material::RoughGlass {
                ior, microfacet, ..
            } => {
                let wi = RoughDielectric {
                    mf: microfacet,
                    ior,
                }
                .sample(wo, n, u)?;
                self.weighed(wo, wi, n)
            }
            Material::Plastic(ref p) => {
                let (wi, weight, specular) = p.sample(wo, toward(wo, n), u)?;
                Some(BsdfSample {
                    wi,
                    weight,
                    specular,
                })
            }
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

impl Material {
    /// A sampled non-delta direction with its weight f cos / pdf (`None` where the
    /// density vanishes).
    fn weighed(&self, wo: Vec3, wi: Vec3, n: Vec3) -> Option<BsdfSample> {
        let pdf = self.pdf(wo, wi, n);
        (pdf > 0.0).then(|| BsdfSample {
            wi,
            weight: self.eval_cos(wo, wi, n) / pdf,
            specular: false,
        })
    }
}

/// `n` turned to `wo`'s side: the front of a material that shades both sides alike.
#[inline]
fn toward(wo: Vec3, n: Vec3) -> Vec3 {
    if wo.dot(n) >= 0.0 {
        n
    } else {
        -n
    }
}

/// A cosine-weighted direction about `n`; `u` is uniform in [0, 1)^2.
pub(crate) fn cosine_hemisphere(n: Vec3, u: [f32; 2]) -> Vec3 {
    let (t, b) = n.any_orthonormal_pair();
    let r = u[0].sqrt();
    let phi = 2.0 * std::f32::consts::PI * u[1];
    let z = (1.0 - u[0]).max(0.0).sqrt();
    (t * (r * phi.cos()) + b * (r * phi.sin()) + n * z).normalize()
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

#[cfg(test)]
mod lobe_tests {
    use super::*;
    use crate::microfacet::MicrofacetKind;
    use crate::plastic::Plastic;
    use voltrace_core::quadrature::integrate;

    fn mf(kind: MicrofacetKind, alpha: f32) -> Microfacet {
        Microfacet::new(kind, alpha).unwrap()
    }

    fn gold() -> (Rgb, Rgb) {
        crate::named_conductor("Au").unwrap()
    }

    /// Materials with non-delta lobes, each with a name for the messages.
    fn rough_materials() -> Vec<(&'static str, Material)> {
        let (eta, k) = gold();
        vec![
            (
                "rough gold ggx 0.3",
                Material::RoughConductor {
                    eta,
                    k,
                    specular: Vec3::ONE,
                    microfacet: mf(MicrofacetKind::Ggx, 0.3),
                },
            ),
            (
                "rough mirror beckmann 0.5",
                Material::RoughConductor {
                    eta: Vec3::ZERO,
                    k: Vec3::ONE,
                    specular: Vec3::new(1.0, 0.8, 0.5),
                    microfacet: mf(MicrofacetKind::Beckmann, 0.5),
                },
            ),
            (
                "rough glass ggx 0.3",
                Material::RoughGlass {
                    ior: 1.5,
                    tint: Vec3::ONE,
                    microfacet: mf(MicrofacetKind::Ggx, 0.3),
                },
            ),
            (
                "rough glass beckmann 0.4",
                Material::RoughGlass {
                    ior: 1.33,
                    tint: Vec3::new(1.0, 0.9, 0.7),
                    microfacet: mf(MicrofacetKind::Beckmann, 0.4),
                },
            ),
            (
                "plastic",
                Material::Plastic(Plastic::new(
                    Vec3::new(0.8, 0.4, 0.1),
                    Vec3::ONE,
                    1.49,
                    None,
                    false,
                )),
            ),
            (
                "rough plastic ggx 0.3 nonlinear",
                Material::Plastic(Plastic::new(
                    Vec3::new(0.2, 0.5, 0.9),
                    Vec3::ONE,
                    1.5,
                    Some(mf(MicrofacetKind::Ggx, 0.3)),
                    true,
                )),
            ),
            (
                "rough plastic beckmann 0.2",
                Material::Plastic(Plastic::new(
                    Vec3::ONE,
                    Vec3::splat(0.7),
                    1.6,
                    Some(mf(MicrofacetKind::Beckmann, 0.2)),
                    false,
                )),
            ),
        ]
    }

    /// int f(w) dw over the whole sphere around `n`, by Gauss-Legendre in cos theta
    /// (pieces that resolve lobes near the poles) and the midpoint rule in phi.
    fn sphere(n: Vec3, f: impl Fn(Vec3) -> Rgb) -> [f64; 3] {
        let (e1, e2) = n.any_orthonormal_pair();
        let ring = |c: f64, ch: usize| {
            let s = (1.0 - c * c).max(0.0).sqrt();
            let k = 512;
            (0..k)
                .map(|j| {
                    let phi = 2.0 * std::f64::consts::PI * (j as f64 + 0.5) / k as f64;
                    let w =
                        e1 * (s * phi.cos()) as f32 + e2 * (s * phi.sin()) as f32 + n * c as f32;
                    f(w.normalize())[ch] as f64
                })
                .sum::<f64>()
                * 2.0
                * std::f64::consts::PI
                / k as f64
        };
        let pieces = [-1.0, -0.99, -0.9, -0.6, -0.2, 0.0, 0.2, 0.6, 0.9, 0.99, 1.0];
        [0, 1, 2].map(|ch| {
            pieces
                .windows(2)
                .map(|w| integrate(|c| ring(c, ch), w[0], w[1]))
                .sum()
        })
    }

    /// The mean weight of 256 x 256 stratified samples: the material's albedo toward
    /// `wo` if its sampling and weights are right.
    fn sampled_albedo(m: &Material, wo: Vec3, n: Vec3) -> Rgb {
        let k = 256;
        let mut sum = Vec3::ZERO;
        for i in 0..k {
            for j in 0..k {
                let u = [
                    (i as f32 + 0.5) / k as f32,
                    (j as f32 + 0.5) / k as f32,
                    ((i * 131 + j * 71) % 997) as f32 / 997.0,
                ];
                if let Some(s) = m.sample(wo, n, u) {
                    assert!(
                        s.weight.is_finite() && s.weight.min_element() >= 0.0,
                        "{s:?}"
                    );
                    sum += s.weight;
                }
            }
        }
        sum / (k * k) as f32
    }

    #[test]
    fn sampling_reproduces_the_integral_of_the_bsdf() {
        // E[f cos / pdf] = int f cos dw: the weights, the density and the BSDF agree
        // (and the sampling covers the lobes), checked against quadrature of eval_cos
        // plus the delta lobes, from outside and inside and at three angles.
        let n = Vec3::new(0.0, 0.6, 0.8);
        let (t, _) = n.any_orthonormal_pair();
        for (name, m) in rough_materials() {
            for (side, cos) in [(1.0, 0.9f32), (1.0, 0.5), (1.0, 0.15), (-1.0, 0.7)] {
                let wo = (t * (1.0 - cos * cos).sqrt() + n * (side * cos)).normalize();
                let mut want = sphere(n, |wi| m.eval_cos(wo, wi, n));
                for lobe in m.specular_lobes(wo, n).into_iter().flatten() {
                    for (c, w) in want.iter_mut().zip(lobe.weight.to_array()) {
                        *c += w as f64;
                    }
                }
                let got = sampled_albedo(&m, wo, n);
                for ch in 0..3 {
                    assert!(
                        (got[ch] as f64 - want[ch]).abs() < 0.01 * want[ch].max(0.05),
                        "{name}, side {side}, cos {cos}, channel {ch}: sampled {got}, integral {want:?}"
                    );
                }
                // The density integrates to at most 1 (less where samples are lost).
                let p = sphere(n, |wi| Vec3::splat(m.pdf(wo, wi, n)))[0];
                let delta: f32 = match m {
                    Material::Plastic(p) => m.specular_lobes(wo, n)[0]
                        .map_or(0.0, |_| 1.0 - p.pdf_total_diffuse_share(wo, toward(wo, n))),
                    _ => 0.0,
                };
                assert!(
                    p + delta as f64 <= 1.0 + 5e-3,
                    "{name} cos {cos}: pdf integrates to {p}"
                );
            }
        }
    }

    #[test]
    fn coatings_and_white_furnaces_conserve_energy() {
        let n = Vec3::Z;
        for cos in [1.0f32, 0.6, 0.2] {
            let wo = Vec3::new((1.0 - cos * cos).sqrt(), 0.0, cos);
            // A smooth coating over a white base returns everything: F + (1 - F) (1 -
            // Fdr_ext) / (eta^2 (1 - R_int)) = 1, as 1 - R_int = (1 - Fdr_ext) / eta^2.
            let white = Material::Plastic(Plastic::new(Vec3::ONE, Vec3::ONE, 1.5, None, false));
            let total = sphere(n, |wi| white.eval_cos(wo, wi, n))[0]
                + white.specular_lobes(wo, n)[0].unwrap().weight.x as f64;
            assert!((total - 1.0).abs() < 1e-3, "cos {cos}: {total}");
            // A rough white mirror and rough clear glass lose only what their single
            // microfacet bounce misses: little at alpha 0.1, more toward grazing.
            for kind in [MicrofacetKind::Beckmann, MicrofacetKind::Ggx] {
                let mirror = Material::RoughConductor {
                    eta: Vec3::ZERO,
                    k: Vec3::ONE,
                    specular: Vec3::ONE,
                    microfacet: mf(kind, 0.1),
                };
                let glass = Material::RoughGlass {
                    ior: 1.5,
                    tint: Vec3::ONE,
                    microfacet: mf(kind, 0.1),
                };
                for m in [mirror, glass] {
                    let a = sphere(n, |wi| m.eval_cos(wo, wi, n))[0];
                    let loss = if cos < 0.5 { 0.1 } else { 0.03 };
                    assert!(
                        a <= 1.0 + 2e-3 && a > 1.0 - loss,
                        "{m:?} cos {cos}: albedo {a}"
                    );
                }
                // Nearly smooth: the smooth interface's reflectance.
                let sharp = Material::RoughConductor {
                    eta: gold().0,
                    k: gold().1,
                    specular: Vec3::ONE,
                    microfacet: mf(kind, 0.02),
                };
                let a = sampled_albedo(&sharp, wo, n);
                let smooth = fresnel_conductor(cos, gold().0, gold().1);
                assert!(
                    (a - smooth).abs().max_element() < 0.01 + 0.02 * (1.0 - cos),
                    "{kind:?} cos {cos}: {a} vs {smooth}"
                );
            }
        }
    }

    #[test]
    fn reflection_is_reciprocal() {
        let n = Vec3::Z;
        let a = Vec3::new(0.3, 0.2, 0.9).normalize();
        let b = Vec3::new(-0.6, 0.1, 0.5).normalize();
        for (name, m) in rough_materials() {
            let ab = m.eval_cos(a, b, n) / b.z;
            let ba = m.eval_cos(b, a, n) / a.z;
            assert!(
                (ab - ba).abs().max_element() < 1e-4 * ab.max_element(),
                "{name}: {ab} {ba}"
            );
        }
    }
}

#[cfg(test)]
mod against_mitsuba {
    use super::*;
    use crate::microfacet::MicrofacetKind;
    use crate::plastic::Plastic;

    /// Mitsuba 3.9.1's `eval` (f cos) and `pdf` of the same BSDFs for the view `a` and
    /// the light `b` (and the reverse; c lies below the surface), normal +z, from
    /// `crates/geometry/mitsuba_bsdfs.py`.
    #[test]
    fn rough_bsdfs_match_mitsubas_values() {
        let unit = |v: [f32; 3]| Vec3::from(v).normalize();
        let (a, b, c) = (
            unit([0.3, 0.2, 0.9]),
            unit([-0.6, 0.1, 0.5]),
            unit([0.2, -0.1, -0.8]),
        );
        let n = Vec3::Z;
        let mf = |kind, alpha| Microfacet::new(kind, alpha).unwrap();
        let (au_eta, au_k) = crate::named_conductor("Au").unwrap();
        // (name, material, [(view, light, f cos, pdf or NaN where the sampling differs)],
        // relative tolerance)
        type Case = (
            &'static str,
            Material,
            Vec<(Vec3, Vec3, [f32; 3], f32)>,
            f32,
        );
        let cases: Vec<Case> = vec![
            (
                "roughconductor ggx 0.3 none",
                Material::RoughConductor {
                    eta: Vec3::ZERO,
                    k: Vec3::ONE,
                    specular: Vec3::ONE,
                    microfacet: mf(MicrofacetKind::Ggx, 0.3),
                },
                vec![
                    (a, b, [0.19754238; 3], 0.20391496),
                    (b, a, [0.2887784; 3], 0.28981748),
                ],
                1e-4,
            ),
            (
                "roughconductor beckmann 0.3 Au",
                Material::RoughConductor {
                    eta: au_eta,
                    k: au_k,
                    specular: Vec3::ONE,
                    microfacet: mf(MicrofacetKind::Beckmann, 0.3),
                },
                // Mitsuba's Beckmann masking is a rational fit to the erf form (within
                // 0.35%, Walter et al.); its sampling draws visible normals.
                vec![
                    (a, b, [0.27911627, 0.23150925, 0.094613284], f32::NAN),
                    (b, a, [0.40802765, 0.33843306, 0.13831094], f32::NAN),
                ],
                4e-3,
            ),
            (
                "roughdielectric ggx 0.3, 1.5",
                Material::RoughGlass {
                    ior: 1.5,
                    tint: Vec3::ONE,
                    microfacet: mf(MicrofacetKind::Ggx, 0.3),
                },
                // Mitsuba's radiance scale (eta_i / eta_t)^2 of refraction undone:
                // voltrace's glass carries importance (rough.rs).
                vec![
                    (a, b, [0.00841896; 3], 0.008690551),
                    (b, a, [0.012307299; 3], 0.012351583),
                    (a, c, [0.019218432 * 2.25; 3], 0.04331734),
                    (c, a, [0.04167862 / 2.25; 3], 0.018590486),
                ],
                1e-4,
            ),
            (
                "roughdielectric beckmann 0.4, 1.33",
                Material::RoughGlass {
                    ior: 1.33,
                    tint: Vec3::ONE,
                    microfacet: mf(MicrofacetKind::Beckmann, 0.4),
                },
                vec![
                    (a, b, [0.006667416; 3], f32::NAN),
                    (b, a, [0.009746798; 3], f32::NAN),
                    (a, c, [1.0642013e-8 * 1.7689; 3], f32::NAN),
                    (c, a, [1.8144227e-8 / 1.7689; 3], f32::NAN),
                ],
                4e-3,
            ),
            (
                "plastic 1.49",
                Material::Plastic(Plastic::new(
                    Vec3::new(0.8, 0.4, 0.1),
                    Vec3::ONE,
                    1.49,
                    None,
                    false,
                )),
                // Mitsuba's diffuse Fresnel reflectance is a polynomial fit (voltrace
                // integrates it): 0.2% apart here.
                vec![
                    (a, b, [0.16120525, 0.08060262, 0.020150656], 0.18477418),
                    (b, a, [0.23565876, 0.11782938, 0.029457346], 0.25912586),
                ],
                3e-3,
            ),
            (
                "roughplastic ggx 0.3 nonlinear",
                Material::Plastic(Plastic::new(
                    Vec3::new(0.2, 0.5, 0.9),
                    Vec3::ONE,
                    1.5,
                    Some(mf(MicrofacetKind::Ggx, 0.3)),
                    true,
                )),
                vec![
                    (a, b, [0.025468688, 0.057736646, 0.12069961], 0.20228858),
                    (b, a, [0.03723154, 0.08440263, 0.17644538], 0.2946526),
                ],
                5e-3,
            ),
            (
                "roughplastic beckmann 0.2",
                Material::Plastic(Plastic::new(
                    Vec3::ONE,
                    Vec3::splat(0.7),
                    1.6,
                    Some(mf(MicrofacetKind::Beckmann, 0.2)),
                    false,
                )),
                vec![
                    (a, b, [0.18372133; 3], f32::NAN),
                    (b, a, [0.268574; 3], f32::NAN),
                ],
                5e-3,
            ),
        ];
        for (name, m, values, tol) in cases {
            for (view, light, want, pdf) in values {
                let got = m.eval_cos(view, light, n);
                let want = Vec3::from(want);
                assert!(
                    ((got - want).abs() / want).max_element() < tol,
                    "{name}: f cos {got}, Mitsuba {want}"
                );
                if !pdf.is_nan() {
                    let p = m.pdf(view, light, n);
                    assert!(
                        (p - pdf).abs() < tol.max(2e-3) * pdf,
                        "{name}: pdf {p}, Mitsuba {pdf}"
                    );
                }
            }
        }
    }
}
