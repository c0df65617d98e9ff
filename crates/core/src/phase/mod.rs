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
//! | Henyey-Greenstein | HG(g) = (1 - g^2) / (4 pi (1 + g^2 - 2 g cos theta)^(3/2)) | `{ type = "hg", g = 0.85 }` |
//! | two-lobe HG | w HG(g1) + (1 - w) HG(g2), w in [0, 1] | `{ type = "two_lobe_hg", g1 = 0.9, g2 = -0.3, w = 0.8 }` |
//! | approximate Mie ([`mie`]) | (1 - w_D) HG(g_HG) + w_D Draine(g_D, alpha), fitted to the droplet diameter d in [5, 50] um | `{ type = "mie", diameter = 20.0 }` |
//! | tabulated ([`tabulated`]) | piecewise linear in cos theta through given nodes, normalised | `{ type = "tabulated", file = "phase.txt" }` |
//!
//! Every variant is sampled exactly (`pdf` equals `eval`), has its mean cosine and its
//! Legendre moments chi_l = 2 pi int p(mu) P_l(mu) dmu ([`PhaseFunction::legendre_moments`]):
//! closed forms for all but the table (HG g^l, Rayleigh 1, 0, 1/10, Draine by the
//! recurrence in [`mie`]), accurate to f64 rounding (relative ~1e-15 per term); the
//! table's by per-segment Gauss-Legendre quadrature that is exact for its
//! piecewise-linear p, so accurate to rounding too (~1e-13 for thousands of nodes).
//!
//! The table is shared by `Arc`, so the enum is `Clone` (cheap) but not `Copy`; the
//! analytic variants evaluate without touching it.

mod hg;
mod legendre;
pub mod mie;
pub mod tabulated;

pub use mie::{MieError, MieParams};
pub use tabulated::{PhaseTable, TableError, TableFileError};

use glam::Vec3;
use std::f32::consts::PI;
use std::path::Path;
use std::sync::Arc;

const INV_4PI: f32 = 1.0 / (4.0 * PI);

/// A Henyey-Greenstein asymmetry parameter outside (-1, 1) (or not a number).
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("g = {g}: the asymmetry parameter must lie in (-1, 1)")]
pub struct PhaseError {
    /// The rejected asymmetry parameter.
    pub g: f32,
}

/// A bad parameter of a two-lobe Henyey-Greenstein function.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum TwoLobeError {
    /// The first lobe's asymmetry.
    #[error("g1: {0}")]
    G1(PhaseError),
    /// The second lobe's asymmetry.
    #[error("g2: {0}")]
    G2(PhaseError),
    /// The first lobe's weight outside [0, 1] (or not a number).
    #[error("w = {w}: the weight of the first lobe must lie in [0, 1]")]
    Weight {
        /// The rejected weight.
        w: f32,
    },
}

/// The closed set of phase functions.
#[derive(Clone, Debug, PartialEq)]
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
    /// w HG(g1) + (1 - w) HG(g2): a forward and a backward lobe, say.
    TwoLobeHg {
        /// Asymmetry of the first lobe, in (-1, 1).
        g1: f32,
        /// Asymmetry of the second lobe, in (-1, 1).
        g2: f32,
        /// Weight of the first lobe, in [0, 1].
        w: f32,
    },
    /// The approximate Mie function of Jendersie & d'Eon (2023) for water droplets.
    Mie(MieParams),
    /// A normalised piecewise-linear table in cos theta.
    Tabulated(Arc<PhaseTable>),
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

fn check_g(g: f32) -> Result<f32, PhaseError> {
    if g.is_finite() && g > -1.0 && g < 1.0 {
        Ok(g)
    } else {
        Err(PhaseError { g })
    }
}

impl PhaseFunction {
    /// Henyey-Greenstein with `g`, checked to lie in (-1, 1).
    pub fn henyey_greenstein(g: f32) -> Result<Self, PhaseError> {
        check_g(g).map(|g| PhaseFunction::HenyeyGreenstein { g })
    }

    /// w HG(g1) + (1 - w) HG(g2), with g1, g2 in (-1, 1) and w in [0, 1].
    pub fn two_lobe_hg(g1: f32, g2: f32, w: f32) -> Result<Self, TwoLobeError> {
        let g1 = check_g(g1).map_err(TwoLobeError::G1)?;
        let g2 = check_g(g2).map_err(TwoLobeError::G2)?;
        if !(w.is_finite() && (0.0..=1.0).contains(&w)) {
            return Err(TwoLobeError::Weight { w });
        }
        Ok(PhaseFunction::TwoLobeHg { g1, g2, w })
    }

    /// The approximate Mie function for droplets of diameter `diameter_um` micrometres,
    /// 5 <= d <= 50 (the range of the fit).
    pub fn mie_approx(diameter_um: f32) -> Result<Self, MieError> {
        MieParams::fit(diameter_um).map(PhaseFunction::Mie)
    }

    /// A table of values at cos theta nodes (strictly increasing in [-1, 1], values
    /// positive), linear in between, normalised.
    pub fn tabulated(cos_theta: &[f64], values: &[f64]) -> Result<Self, TableError> {
        PhaseTable::new(cos_theta, values).map(|t| PhaseFunction::Tabulated(Arc::new(t)))
    }

    /// A table read from a text file of `cos_theta value` lines ([`tabulated`]).
    pub fn tabulated_from_file(path: impl AsRef<Path>) -> Result<Self, TableFileError> {
        tabulated::read_table(path.as_ref()).map(|t| PhaseFunction::Tabulated(Arc::new(t)))
    }

    /// p as a function of the cosine of the scattering angle.
    #[inline]
    pub fn eval_cos(&self, cos_theta: f32) -> f32 {
        match *self {
            PhaseFunction::Isotropic => INV_4PI,
            PhaseFunction::Rayleigh => 3.0 / (16.0 * PI) * (1.0 + cos_theta * cos_theta),
            PhaseFunction::HenyeyGreenstein { g } => hg::eval(g, cos_theta),
            PhaseFunction::TwoLobeHg { g1, g2, w } => {
                w * hg::eval_stable(g1, cos_theta) + (1.0 - w) * hg::eval_stable(g2, cos_theta)
            }
            PhaseFunction::Mie(ref m) => m.eval(cos_theta),
            PhaseFunction::Tabulated(ref t) => t.eval(cos_theta),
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

    /// Mean cosine of the scattering angle (closed forms; the table's exactly
    /// integrated).
    pub fn mean_cosine(&self) -> f32 {
        match *self {
            PhaseFunction::Isotropic | PhaseFunction::Rayleigh => 0.0,
            PhaseFunction::HenyeyGreenstein { g } => g,
            PhaseFunction::TwoLobeHg { g1, g2, w } => w * g1 + (1.0 - w) * g2,
            PhaseFunction::Mie(ref m) => m.mean_cosine() as f32,
            PhaseFunction::Tabulated(ref t) => t.mean_cosine() as f32,
        }
    }

    /// The Legendre moments chi_0 .. chi_{n-1}, chi_l = 2 pi int p(mu) P_l(mu) dmu
    /// (chi_0 = 1, chi_1 = the mean cosine). Closed forms except for the table (exact
    /// quadrature); see the module header for accuracy.
    pub fn legendre_moments(&self, n: usize) -> Vec<f64> {
        let powers = |g: f64| (0..n).map(move |l| g.powi(l as i32));
        match *self {
            PhaseFunction::Isotropic => (0..n).map(|l| if l == 0 { 1.0 } else { 0.0 }).collect(),
            PhaseFunction::Rayleigh => (0..n)
                .map(|l| match l {
                    0 => 1.0,
                    2 => 0.1,
                    _ => 0.0,
                })
                .collect(),
            PhaseFunction::HenyeyGreenstein { g } => powers(g as f64).collect(),
            PhaseFunction::TwoLobeHg { g1, g2, w } => {
                let w = w as f64;
                powers(g1 as f64)
                    .zip(powers(g2 as f64))
                    .map(|(a, b)| w * a + (1.0 - w) * b)
                    .collect()
            }
            PhaseFunction::Mie(ref m) => m.legendre_moments(n),
            PhaseFunction::Tabulated(ref t) => t.legendre_moments(n),
        }
    }

    /// The phase function of light arriving spread over a lobe about its direction:
    /// this one convolved with HG(`spread`), which multiplies every Legendre moment by
    /// `spread^l` (exact for HG, two-lobe HG and isotropic; Rayleigh, whose anisotropy is
    /// mild, is kept; Mie and tables become the HG of their mean cosine times
    /// `spread`). `spread` in [0, 1]; 1 returns the phase function as it is.
    pub fn spread(&self, spread: f32) -> PhaseFunction {
        if spread >= 1.0 {
            return self.clone();
        }
        let s = spread.clamp(0.0, 1.0);
        match *self {
            PhaseFunction::Isotropic | PhaseFunction::Rayleigh => self.clone(),
            PhaseFunction::HenyeyGreenstein { g } => PhaseFunction::HenyeyGreenstein { g: g * s },
            PhaseFunction::TwoLobeHg { g1, g2, w } => PhaseFunction::TwoLobeHg {
                g1: g1 * s,
                g2: g2 * s,
                w,
            },
            PhaseFunction::Mie(_) | PhaseFunction::Tabulated(_) => {
                PhaseFunction::HenyeyGreenstein {
                    g: self.mean_cosine() * s,
                }
            }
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
            PhaseFunction::HenyeyGreenstein { g } => hg::sample_cos(g, u[0]),
            PhaseFunction::TwoLobeHg { g1, g2, w } => {
                // Pick the lobe with u[0], then reuse it rescaled within the lobe.
                let (u, w) = (u[0] as f64, w as f64);
                if u < w {
                    hg::sample_cos_f64(g1 as f64, (u / w).min(1.0)) as f32
                } else {
                    hg::sample_cos_f64(g2 as f64, ((u - w) / (1.0 - w)).min(1.0)) as f32
                }
            }
            PhaseFunction::Mie(ref m) => m.sample_cos(u[0]) as f32,
            PhaseFunction::Tabulated(ref t) => t.sample_cos(u[0]) as f32,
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
mod tests;
