//! Delta-Eddington scaling of a forward-peaked medium (Joseph, Wiscombe & Weinman 1976;
//! Wiscombe 1977; docs/THEORY.md §5.9): the P1 method's transport problem for phase
//! functions with a forward peak.
//!
//! The phase function is split into a forward delta of weight f = chi_2 (its second
//! Legendre moment) and a smooth rest of mean cosine g* = (g - f) / (1 - f),
//!
//! ```text
//! p(mu) ~ f delta(1 - mu) / (2 pi) + (1 - f) p*(mu),   p* = HG(g*)
//! ```
//!
//! Scattering into the delta does not change a photon's direction, so it only lowers
//! the extinction: the transfer equation is the same for the scaled medium
//!
//! ```text
//! sigma_t* = sigma_t (1 - w f),   w* = w (1 - f) / (1 - w f),   phase p*
//! ```
//!
//! whose phase function diffusion and a few angular moments represent well (g = 0.85
//! gives g* = 0.46). P1 solves the scaled medium: pass 1, the swept orders and
//! diffusion all see sigma_t* and p*, and the eye march sees sigma_t* (the background,
//! surfaces and alpha the true transmittance). The light scattered once from a sun
//! toward the eye ([`DirectSplit`]) keeps the true phase function for the part that met
//! at most [`PEAK_SCATTERINGS`] scatterings into the peak on its whole path (Poisson in
//! the scaled medium's optical depths to the light and to the eye), so silver linings
//! keep their peak; the rest scatters with p*.
//!
//! The scaling is exact where the forward peak is narrow against the field's angular
//! structure; it changes nothing for phase functions without a forward peak (g <= 0:
//! f = 0). Colour: w f uses the mean of the albedo's channels, exact for grey albedo.
//! With an albedo grid the scaling is not applied (sigma_t* would not be a multiple of
//! the density).

use crate::Scene;
use std::borrow::Cow;
use voltrace_core::PhaseFunction;
use voltrace_media::{GridMedium, Medium};

/// The largest delta weight taken (a phase function all forward peak is a medium that
/// does not scatter).
const MAX_PEAK: f32 = 0.999;

/// The delta-Eddington split of one medium's phase function.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct DeltaScaling {
    /// Weight of the forward delta.
    pub f: f32,
    /// Mean cosine of the smooth rest, p* = HG(g*).
    pub g_star: f32,
}

impl DeltaScaling {
    /// The split of `m`'s phase function (f = 0 without a forward peak or with an
    /// albedo grid).
    pub fn of(m: &GridMedium) -> Self {
        let g = m.phase.mean_cosine();
        let chi_2 = second_moment(&m.phase);
        if !(g > 0.0 && chi_2 > 0.0) || m.albedo_grid.is_some() {
            return Self { f: 0.0, g_star: g };
        }
        let f = chi_2.min(MAX_PEAK);
        Self {
            f,
            g_star: ((g - f) / (1.0 - f)).clamp(0.0, 0.99),
        }
    }

    /// No split: the medium's own phase function.
    pub fn none(m: &GridMedium) -> Self {
        Self {
            f: 0.0,
            g_star: m.phase.mean_cosine(),
        }
    }

    /// Whether the split leaves the medium as it is.
    pub fn is_identity(&self) -> bool {
        self.f == 0.0
    }

    /// The phase function the scaled medium transports light with: p*, or the medium's
    /// own where nothing is split off.
    pub fn transport_phase(&self, m: &GridMedium) -> PhaseFunction {
        if self.is_identity() {
            m.phase.clone()
        } else {
            PhaseFunction::HenyeyGreenstein { g: self.g_star }
        }
    }

    /// How the eye pass weighs the light scattered once from the lights, in the scaled
    /// medium `m` (its albedo is w*).
    pub fn direct_split(&self, m: &GridMedium) -> DirectSplit {
        if self.is_identity() {
            return DirectSplit::IDENTITY;
        }
        let w_star = m.albedo.dot(glam::Vec3::splat(1.0 / 3.0));
        DirectSplit {
            weight: 1.0 / (1.0 - self.f),
            decay: self.f * w_star / (1.0 - self.f),
            g_star: self.g_star,
        }
    }

    /// The scaled medium: sigma_t* and w*, the same density, the true phase function
    /// (the eye pass's single scattering uses it; the solve takes p*).
    fn scaled(&self, m: &GridMedium) -> GridMedium {
        let w_mean = m.albedo.dot(glam::Vec3::splat(1.0 / 3.0));
        let mut scaled = m.clone();
        scaled.kappa = m.kappa * (1.0 - w_mean * self.f);
        scaled.albedo = m.albedo * ((1.0 - self.f) / (1.0 - w_mean * self.f));
        scaled
    }
}

/// The light of a light scattered once toward the eye, in the scaled medium. Its
/// scatterings into the forward peak on the way from the light and on to the eye are
/// Poisson of mean `a (tau* + tau*_eye)` (a = w f / (1 - w f): the true optical depth
/// is `(1 + a) tau*`). The part that met at most [`PEAK_SCATTERINGS`] of them is still
/// concentrated about the light's direction and scatters with the true phase function,
/// sigma_s p = sigma_s* p / (1 - f); the rest of the scaled medium's unscattered light
/// has spread and scatters with the smooth part, sigma_s* p* (docs/THEORY.md §5.9).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct DirectSplit {
    /// 1 / (1 - f).
    pub weight: f32,
    /// a: the true optical depth to the light is (1 + a) tau*.
    pub decay: f32,
    /// The mean cosine of p* = HG(g*).
    pub g_star: f32,
}

impl DirectSplit {
    /// No scaling: the light scatters with the phase function, attenuated by exp(-tau).
    pub const IDENTITY: Self = Self {
        weight: 1.0,
        decay: 0.0,
        g_star: 0.0,
    };

    /// The source per unit sigma_s* and irradiance, from the true phase function
    /// times [`DirectSplit::weight`], p*'s value, the scaled optical depth `tau` to the
    /// light and `tau_eye` to the eye.
    #[inline]
    pub fn source(&self, phase: f32, smooth: f32, tau: f32, tau_eye: f32) -> f32 {
        if self.decay == 0.0 {
            return phase * (-tau).exp();
        }
        let scaled = (-tau).exp();
        let unscattered = scaled * self.unscattered_fraction(tau, tau_eye);
        phase * unscattered + smooth * (scaled - unscattered)
    }

    /// The fraction of the scaled medium's unscattered light `exp(-tau)` that met at
    /// most [`PEAK_SCATTERINGS`] scatterings into the peak on its whole path (Poisson
    /// of mean `decay (tau + tau_eye)`): the part that scatters with the true phase
    /// function.
    #[inline(always)]
    pub fn unscattered_fraction(&self, tau: f32, tau_eye: f32) -> f32 {
        let peak = self.decay * (tau + tau_eye);
        (-peak).exp() * few_peak_scatterings(peak)
    }

    /// The split of light arriving spread about its direction: p* convolved with
    /// HG(`spread`), HG(g* spread).
    #[inline]
    pub fn spread(&self, spread: f32) -> Self {
        Self {
            g_star: self.g_star * spread,
            ..*self
        }
    }

    /// p*'s value for the scattering angle between `wo` and `wi` (0 without scaling).
    #[inline]
    pub fn smooth_phase(&self, wo: glam::Vec3, wi: glam::Vec3) -> f32 {
        if self.decay == 0.0 {
            return 0.0;
        }
        PhaseFunction::HenyeyGreenstein { g: self.g_star }.eval(wo, wi)
    }
}

/// Scatterings into the forward peak after which light still scatters with the true
/// phase function.
const PEAK_SCATTERINGS: usize = 2;

/// `e^peak` P(at most [`PEAK_SCATTERINGS`] scatterings into the peak), Poisson of mean
/// `peak`: the sum of `peak^k / k!` over k up to it.
#[inline(always)]
fn few_peak_scatterings(peak: f32) -> f32 {
    let (mut term, mut sum) = (1.0f32, 1.0f32);
    for k in 1..=PEAK_SCATTERINGS {
        term *= peak / k as f32;
        sum += term;
    }
    sum
}

/// `scene`, its one grid medium scaled by `scaling` (see [`super::P1::transport_scene`]).
pub(super) fn transport_scene(scene: &Scene, scaling: DeltaScaling) -> Cow<'_, Scene> {
    let [Medium::Grid(m)] = &scene.media[..] else {
        return Cow::Borrowed(scene);
    };
    if scaling.is_identity() {
        return Cow::Borrowed(scene);
    }
    let mut scaled = scene.clone();
    scaled.media = vec![Medium::Grid(scaling.scaled(m))];
    Cow::Owned(scaled)
}

/// The phase function's second Legendre moment chi_2 = 2 pi integral p P_2 dmu.
fn second_moment(p: &PhaseFunction) -> f32 {
    p.legendre_moments(3)[2] as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use voltrace_core::{Bounds3, DenseGrid};

    fn medium(phase: PhaseFunction, albedo: f32) -> GridMedium {
        let g = DenseGrid::constant(1.0, Bounds3::new(Vec3::ZERO, Vec3::ONE)).unwrap();
        GridMedium::new(g.into(), 10.0, Vec3::splat(albedo), phase, None).unwrap()
    }

    #[test]
    fn hg_splits_off_g_squared_and_keeps_the_mean_cosine() {
        let s = DeltaScaling::of(&medium(PhaseFunction::HenyeyGreenstein { g: 0.85 }, 0.99));
        assert!((s.f - 0.7225).abs() < 1e-6);
        // f + (1 - f) g* = g: the split keeps the first moment.
        assert!((s.f + (1.0 - s.f) * s.g_star - 0.85).abs() < 1e-6, "{s:?}");
    }

    #[test]
    fn the_scaled_medium_keeps_sigma_s_of_the_smooth_part_and_absorption() {
        let m = medium(PhaseFunction::HenyeyGreenstein { g: 0.7 }, 0.9);
        let s = DeltaScaling::of(&m);
        let scaled = s.scaled(&m);
        let (st, w) = (m.kappa, 0.9f32);
        let (st_s, w_s) = (scaled.kappa, scaled.albedo.x);
        // sigma_s* = sigma_s (1 - f), sigma_a* = sigma_a.
        assert!((st_s * w_s - st * w * (1.0 - s.f)).abs() < 1e-5);
        assert!((st_s * (1.0 - w_s) - st * (1.0 - w)).abs() < 1e-5);
    }

    #[test]
    fn the_direct_split_keeps_the_true_phase_near_the_light_and_p_star_deep_inside() {
        let m = medium(PhaseFunction::HenyeyGreenstein { g: 0.85 }, 0.99);
        let s = DeltaScaling::of(&m);
        let d = s.direct_split(&s.scaled(&m));
        // The true optical depth is (1 + a) tau*: (1 + a) (1 - w f) = 1.
        assert!(
            ((1.0 + d.decay) * (1.0 - 0.99 * s.f) - 1.0).abs() < 1e-5,
            "{d:?}"
        );
        let (phase, smooth) = (2.0f32, 0.5f32);
        // Where the light enters, all of it scatters with the true phase function.
        assert!((d.source(phase, smooth, 0.0, 0.0) - phase).abs() < 1e-6);
        // Deep inside, nearly all of it with p*: the source tends to p* T*.
        let tau = 40.0f32;
        let deep = d.source(phase, smooth, tau, 0.0) / (smooth * (-tau).exp());
        assert!((deep - 1.0).abs() < 1e-3, "{deep}");
        // In between, between the two, and never negative.
        for tau in [0.1f32, 1.0, 3.0, 10.0] {
            for tau_eye in [0.0f32, 2.0] {
                let got = d.source(phase, smooth, tau, tau_eye) / (-tau).exp();
                assert!(
                    (smooth..=phase).contains(&got),
                    "tau {tau}, {tau_eye}: {got}"
                );
            }
        }
        // Without scaling, the phase function attenuated by exp(-tau).
        let plain = DirectSplit::IDENTITY.source(phase, smooth, 1.5, 3.0);
        assert_eq!(plain, phase * (-1.5f32).exp());
    }

    #[test]
    fn no_forward_peak_no_scaling() {
        for phase in [
            PhaseFunction::Isotropic,
            PhaseFunction::Rayleigh,
            PhaseFunction::HenyeyGreenstein { g: -0.4 },
        ] {
            let m = medium(phase.clone(), 0.99);
            assert!(DeltaScaling::of(&m).is_identity(), "{phase:?}");
            assert_eq!(DeltaScaling::of(&m).transport_phase(&m), phase);
        }
    }
}
