//! Phase functions: the angular distribution of scattered light (paper §2, docs/THEORY.md §3).
//!
//! Normalised so that the integral over the sphere is 1 (the paper writes p/(4 pi) with
//! p integrating to 4 pi). Directions follow pbrt: `wo` points from the scattering point
//! toward the viewer, `wi` toward where the light comes from; the scattering angle
//! theta is between the light's travel direction `-wi` and `wo`, so `cos theta =
//! -dot(wo, wi)` and `cos theta = 1` is straight-on forward scattering.
//!
//! | type | p(cos theta) | scene file |
//! |---|---|---|
//! | isotropic | 1 / (4 pi) | `{ type = "isotropic" }` |
//! | Rayleigh | 3 / (16 pi) (1 + cos^2 theta) | `{ type = "rayleigh" }` |
//! | Henyey-Greenstein | (1 - g^2) / (4 pi (1 + g^2 - 2 g cos theta)^(3/2)) | `{ type = "hg", g = 0.85 }` |

use glam::Vec3;
use std::f32::consts::PI;

const INV_4PI: f32 = 1.0 / (4.0 * PI);

/// A Henyey-Greenstein asymmetry parameter outside (-1, 1) (or not a number).
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("g = {g}: the asymmetry parameter must lie in (-1, 1)")]
pub struct PhaseError {
    /// The rejected asymmetry parameter.
    pub g: f32,
}

/// The closed set of phase functions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PhaseFunction {
    /// Scatters equally in every direction (the paper's "diffuse").
    Isotropic,
    /// Scattering by particles much smaller than the wavelength.
    Rayleigh,
    /// Henyey & Greenstein (1941), with mean cosine `g` in (-1, 1); clouds ~0.85.
    HenyeyGreenstein {
        /// Asymmetry parameter, the mean cosine of the scattering angle.
        g: f32,
    },
}

/// A sampled incident direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhaseSample {
    /// Direction toward the light (unit).
    pub wi: Vec3,
    /// Phase function value for (`wo`, `wi`).
    pub p: f32,
    /// Solid-angle density of `wi`; equals `p` for these exactly sampled functions.
    pub pdf: f32,
}

impl PhaseFunction {
    /// Henyey-Greenstein with `g`, checked to lie in (-1, 1).
    pub fn henyey_greenstein(g: f32) -> Result<Self, PhaseError> {
        if g.is_finite() && g > -1.0 && g < 1.0 {
            Ok(PhaseFunction::HenyeyGreenstein { g })
        } else {
            Err(PhaseError { g })
        }
    }

    /// p as a function of the cosine of the scattering angle.
    #[inline]
    pub fn eval_cos(&self, cos_theta: f32) -> f32 {
        match *self {
            PhaseFunction::Isotropic => INV_4PI,
            PhaseFunction::Rayleigh => 3.0 / (16.0 * PI) * (1.0 + cos_theta * cos_theta),
            PhaseFunction::HenyeyGreenstein { g } => {
                let denom = 1.0 + g * g - 2.0 * g * cos_theta;
                INV_4PI * (1.0 - g * g) / (denom * denom.max(1e-12).sqrt())
            }
        }
    }

    /// p for light arriving from `wi` and leaving toward `wo`.
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.eval_cos(-wo.dot(wi))
    }

    /// Density of sampling `wi` given `wo` (equal to `eval`: sampling is exact).
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.eval(wo, wi)
    }

    /// Mean cosine of the scattering angle.
    pub fn mean_cosine(&self) -> f32 {
        match *self {
            PhaseFunction::Isotropic | PhaseFunction::Rayleigh => 0.0,
            PhaseFunction::HenyeyGreenstein { g } => g,
        }
    }

    /// Samples `wi` with density `pdf(wo, wi)` from two uniform numbers in [0, 1).
    pub fn sample(&self, wo: Vec3, u: [f32; 2]) -> Option<PhaseSample> {
        let cos_theta = match *self {
            PhaseFunction::Isotropic => 1.0 - 2.0 * u[0],
            PhaseFunction::Rayleigh => {
                // Invert the CDF (mu^3 + 3 mu)/8 + 1/2 = u by Cardano's formula.
                let z = 4.0 * u[0] - 2.0;
                let a = (z + (z * z + 1.0).sqrt()).cbrt();
                a - 1.0 / a
            }
            PhaseFunction::HenyeyGreenstein { g } => {
                if g.abs() < 1e-3 {
                    1.0 - 2.0 * u[0]
                } else {
                    let s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u[0]);
                    (1.0 + g * g - s * s) / (2.0 * g)
                }
            }
        }
        .clamp(-1.0, 1.0);
        let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
        let phi = 2.0 * PI * u[1];
        let (e1, e2) = wo.any_orthonormal_pair();
        // The light's travel direction, at angle theta from wo.
        let travel = wo * cos_theta + (e1 * phi.cos() + e2 * phi.sin()) * sin_theta;
        let wi = -travel;
        let p = self.eval_cos(cos_theta);
        (p > 0.0).then_some(PhaseSample { wi, p, pdf: p })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::chi_square_sphere;

    fn all() -> [PhaseFunction; 5] {
        [
            PhaseFunction::Isotropic,
            PhaseFunction::Rayleigh,
            PhaseFunction::HenyeyGreenstein { g: 0.0 },
            PhaseFunction::HenyeyGreenstein { g: 0.85 },
            PhaseFunction::HenyeyGreenstein { g: -0.5 },
        ]
    }

    /// Integral over the sphere of p(cos theta) by Gauss-free midpoint rule in cos theta
    /// (p depends on theta only), fine enough for 1e-4.
    fn integrate(f: impl Fn(f32) -> f64) -> f64 {
        let n = 200_000;
        (0..n)
            .map(|i| {
                let mu = -1.0 + 2.0 * (i as f64 + 0.5) / n as f64;
                f(mu as f32) * 2.0 / n as f64
            })
            .sum::<f64>()
            * 2.0
            * std::f64::consts::PI
    }

    #[test]
    fn integrate_to_one() {
        for p in all() {
            let total = integrate(|mu| p.eval_cos(mu) as f64);
            assert!((total - 1.0).abs() < 1e-4, "{p:?}: integral {total}");
        }
    }

    #[test]
    fn mean_cosine_equals_g() {
        for p in all() {
            let mean = integrate(|mu| (mu * p.eval_cos(mu)) as f64);
            assert!(
                (mean - p.mean_cosine() as f64).abs() < 1e-4,
                "{p:?}: mean cosine {mean}"
            );
        }
    }

    #[test]
    fn sampling_matches_pdf_chi_square() {
        let wo = Vec3::new(0.3, -0.5, 0.8).normalize();
        for p in all() {
            let mut rng = crate::rng::stream(42, &[]);
            let result = chi_square_sphere(
                |u| p.sample(wo, u).map(|s| s.wi),
                |wi| p.pdf(wo, wi) as f64,
                &mut rng,
                200_000,
            );
            assert!(result.passes(), "{p:?}: {result:?}");
            let s = p.sample(wo, [0.3, 0.7]).unwrap();
            assert!((s.pdf - p.pdf(wo, s.wi)).abs() < 1e-4 * s.pdf, "{p:?}");
            assert!((s.wi.length() - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn chi_square_rejects_a_wrong_sampler() {
        // Sampling isotropically while claiming HG(0.5): the test must fail.
        let hg = PhaseFunction::HenyeyGreenstein { g: 0.5 };
        let wo = Vec3::Z;
        let mut rng = crate::rng::stream(1, &[]);
        let result = chi_square_sphere(
            |u| PhaseFunction::Isotropic.sample(wo, u).map(|s| s.wi),
            |wi| hg.pdf(wo, wi) as f64,
            &mut rng,
            50_000,
        );
        assert!(!result.passes(), "{result:?}");
    }

    #[test]
    fn hg_rejects_bad_g() {
        assert!(PhaseFunction::henyey_greenstein(1.0).is_err());
        assert!(PhaseFunction::henyey_greenstein(f32::NAN).is_err());
        assert!(PhaseFunction::henyey_greenstein(0.9).is_ok());
        assert_eq!(
            PhaseFunction::henyey_greenstein(-1.5)
                .unwrap_err()
                .to_string(),
            "g = -1.5: the asymmetry parameter must lie in (-1, 1)"
        );
    }
}
