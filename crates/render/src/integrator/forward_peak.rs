//! The forward peak of a phase function under a sky, in the two-pass and P1 methods
//! (docs/THEORY.md §11.2).
//!
//! A sky reaches these methods as K directional lights, too few to resolve a peak such
//! as HG g = 0.85's. The phase function is split as delta-Eddington does: a forward
//! part of weight f = chi_2 and the rest, (1 - f) HG(g*), g* = (g - f) / (1 - f),
//! which the K directions resolve. The forward part scatters the light from behind
//! each point of an eye ray, which has crossed the rest of the ray: along the whole
//! ray it adds `albedo f tau T` times the sky seen through the forward part
//! (two-pass: one scattering; tau, T the ray's optical depth and transmittance), or
//! `T* - T` times it in P1's delta-scaled medium (every number of forward
//! scatterings). "The sky seen through the forward part" is the sky convolved with
//! its lobe, q = (p - (1 - f) HG(g*)) / f, tabulated per render over directions
//! ([`PeakSky`]), so that a horizon stays sharp only as far as the lobe allows. A
//! surface behind the ray is taken as seen straight along it, and so is an
//! environment with a bright blob (some of its directions deltas, which scatter with
//! the whole phase function: convolved, the blob's peak would count twice).

use crate::Scene;
use glam::Vec3;
use rayon::prelude::*;
use std::f32::consts::PI;
use voltrace_core::{PhaseFunction, Rgb};
use voltrace_media::{Light, Medium};

/// Phase functions with a mean cosine below this have no peak to split.
const FORWARD_PEAK_MIN_G: f32 = 0.3;

/// The split of the phase function, and the sky seen through its forward part.
#[derive(Clone, Debug)]
pub(super) struct ForwardPeak {
    f: f32,
    g_star: f32,
    albedo: Rgb,
    /// P1's a: the true optical depth is (1 + a) tau* (delta_scaling.rs); `None` in the
    /// two-pass method.
    decay: Option<f32>,
    /// The sky convolved with the forward lobe (`None`: seen straight behind).
    sky: Option<PeakSky>,
}

impl ForwardPeak {
    /// The split for `lit` (the scene as lit, its skies as `k` directional lights
    /// each) when it has one grid medium of mean cosine >= 0.3 and a sky whose every
    /// direction is a spread disk; the sky convolved from `seen`'s environment.
    /// `decay`: P1's scaling. Under an environment with a bright blob (directions of
    /// under 0.01 sr, which scatter with the phase function itself, peak included) the
    /// forward part sees the sky straight behind, not convolved: convolved, the blob's
    /// peak would count twice over the whole lobe. `ambient`: P1 takes a uniform sky
    /// as ambient light (p1/ambient.rs), a sky that has no directions in `lit`.
    pub(super) fn of(
        lit: &Scene,
        seen: &Scene,
        decay: Option<f32>,
        k: usize,
        ambient: bool,
    ) -> Option<Self> {
        let sky = ambient
            || lit.lights.iter().any(|l| match l {
                Light::Directional(d) => d.phase_spread().is_some(),
                _ => false,
            });
        let blob = seen
            .lights
            .iter()
            .filter(|l| l.is_environment())
            .flat_map(|l| l.directions(k, 1))
            .any(|l| matches!(l, Light::Directional(d) if d.phase_spread().is_none()));
        let [Medium::Grid(m)] = &lit.media[..] else {
            return None;
        };
        let g = m.phase.mean_cosine();
        if !sky || m.albedo_grid.is_some() || m.emits() || g < FORWARD_PEAK_MIN_G {
            return None;
        }
        let f = m.phase.legendre_moments(3)[2].clamp(0.0, 0.99) as f32;
        let g_star = ((g - f) / (1.0 - f)).clamp(-0.99, 0.99);
        Some(Self {
            f,
            g_star,
            albedo: m.albedo,
            decay,
            sky: (!blob).then(|| PeakSky::new(seen, &m.phase, f, g_star)),
        })
    }

    /// The phase function of the light the sky's directions carry: (1 - f) HG(g*).
    #[inline]
    pub(super) fn smooth_phase(&self, wo: Vec3, wi: Vec3) -> f32 {
        (1.0 - self.f) * PhaseFunction::HenyeyGreenstein { g: self.g_star }.eval(wo, wi)
    }

    /// The factor on a surface's radiance behind a ray of transmittance `tr`:
    /// T (1 + albedo f tau) (two-pass), T* (P1).
    #[inline]
    pub(super) fn behind(&self, tr: f32) -> Rgb {
        tr + self.forward_weight(tr)
    }

    /// The forward part's light from the sky behind a ray of transmittance `tr` along
    /// `d`; `straight` is the environment's radiance along `d`.
    #[inline]
    pub(super) fn sky_behind(&self, tr: f32, d: Vec3, straight: impl Fn() -> Rgb) -> Rgb {
        let sky = self.sky.as_ref().map_or_else(straight, |s| s.radiance(d));
        self.forward_weight(tr) * sky
    }

    /// albedo f tau T (two-pass), T* - T (P1).
    #[inline]
    fn forward_weight(&self, tr: f32) -> Rgb {
        let tau = -tr.max(1e-30).ln();
        match self.decay {
            None => self.albedo * (self.f * tau * tr),
            Some(a) => Vec3::splat(tr * ((tau * a / (1.0 + a)).exp() - 1.0)),
        }
    }
}

/// Rows of the direction table (twice as many columns).
const ROWS: usize = 32;

/// Samples of each lobe per table direction (a square number: stratified).
const SAMPLES: usize = 256;

/// The environment's radiance convolved with the forward lobe q, on a lat-long table
/// about the world's +z, bilinear between its nodes.
#[derive(Clone, Debug)]
struct PeakSky {
    rgb: Vec<Rgb>,
}

impl PeakSky {
    fn new(seen: &Scene, phase: &PhaseFunction, f: f32, g_star: f32) -> Self {
        let smooth = PhaseFunction::HenyeyGreenstein { g: g_star };
        let side = (SAMPLES as f32).sqrt() as usize;
        let mean_over = |lobe: &PhaseFunction, d: Vec3| -> Rgb {
            let mut sum = Vec3::ZERO;
            for a in 0..side {
                for b in 0..side {
                    let u = [
                        (a as f32 + 0.5) / side as f32,
                        (b as f32 + 0.5) / side as f32,
                    ];
                    // Sampled about -wo = d: directions toward the light near d.
                    if let Some(s) = lobe.sample(-d, u) {
                        sum += seen.environment_radiance(s.wi);
                    }
                }
            }
            sum / (side * side) as f32
        };
        let rgb = (0..ROWS * 2 * ROWS)
            .into_par_iter()
            .map(|i| {
                let d = node_direction(i % (2 * ROWS), i / (2 * ROWS));
                let all = mean_over(phase, d);
                let rest = mean_over(&smooth, d);
                ((all - rest * (1.0 - f)) / f).max(Vec3::ZERO)
            })
            .collect();
        Self { rgb }
    }

    /// The convolved radiance toward `d`.
    #[inline]
    fn radiance(&self, d: Vec3) -> Rgb {
        let theta = d.z.clamp(-1.0, 1.0).acos();
        let phi = d.y.atan2(d.x).rem_euclid(2.0 * PI);
        let v = (theta / PI * (ROWS - 1) as f32).clamp(0.0, (ROWS - 1) as f32);
        let u = phi / (2.0 * PI) * (2 * ROWS) as f32;
        let (j0, fv) = ((v as usize).min(ROWS - 2), 0.0);
        let fv = fv + v - j0 as f32;
        let i0 = (u as usize) % (2 * ROWS);
        let fu = u - u.floor();
        let i1 = (i0 + 1) % (2 * ROWS);
        let at = |i: usize, j: usize| self.rgb[j * 2 * ROWS + i];
        let top = at(i0, j0).lerp(at(i1, j0), fu);
        let bottom = at(i0, j0 + 1).lerp(at(i1, j0 + 1), fu);
        top.lerp(bottom, fv)
    }
}

/// The direction of table node (i, j): theta = pi j / (ROWS - 1) from +z, phi = 2 pi i /
/// (2 ROWS).
fn node_direction(i: usize, j: usize) -> Vec3 {
    let theta = PI * j as f32 / (ROWS - 1) as f32;
    let phi = 2.0 * PI * i as f32 / (2 * ROWS) as f32;
    let (st, ct) = theta.sin_cos();
    Vec3::new(st * phi.cos(), st * phi.sin(), ct)
}

#[cfg(test)]
mod tests {
    use super::*;
    use voltrace_media::UniformSky;

    fn scene_with(light: Light) -> Scene {
        Scene {
            media: vec![],
            lights: vec![light],
            camera: voltrace_media::Camera::new(
                Vec3::Z,
                Vec3::ZERO,
                Vec3::Y,
                voltrace_media::Projection::Orthographic { height: 1.0 },
                1.0,
            )
            .unwrap(),
            background: Vec3::ZERO,
            surfaces: Default::default(),
        }
    }

    #[test]
    fn the_convolved_sky_keeps_a_uniform_sky_and_softens_a_horizon() {
        let hg = PhaseFunction::HenyeyGreenstein { g: 0.85 };
        let f = 0.85f32 * 0.85;
        let g_star = (0.85 - f) / (1.0 - f);
        let full = PeakSky::new(
            &scene_with(Light::Sky(UniformSky::new(Vec3::ONE, None))),
            &hg,
            f,
            g_star,
        );
        for d in [Vec3::Z, Vec3::X, Vec3::new(0.3, -0.5, -0.8).normalize()] {
            assert!(
                (full.radiance(d).x - 1.0).abs() < 1e-3,
                "{d}: {}",
                full.radiance(d)
            );
        }
        let upper = Light::Sky(UniformSky::new(Vec3::ONE, Some(Vec3::Z)));
        let half = PeakSky::new(&scene_with(upper), &hg, f, g_star);
        // Straight up and down: the whole lobe in the sky, or below it; at the horizon
        // about half of it; 10 degrees below, still some.
        assert!((half.radiance(Vec3::Z).x - 1.0).abs() < 0.02);
        assert!(half.radiance(-Vec3::Z).x < 0.02);
        let h = half.radiance(Vec3::X).x;
        assert!((0.4..0.6).contains(&h), "{h}");
        let below = half.radiance(Vec3::new(0.985, 0.0, -0.174)).x;
        assert!(below > 0.05 && below < h, "{below}");
    }
}
