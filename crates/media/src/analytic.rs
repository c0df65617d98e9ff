//! Analytic media, defined by a formula rather than a grid (paper §2: sigma_t(x) any
//! function of position): homogeneous fog, sigma_t = sigma0, and exponential height
//! fog, sigma_t = sigma0 exp(-(z - base) / H), both inside an axis-aligned world box.
//!
//! Their optical depth along any ray has a closed form, so transmittance is exact (no
//! quadrature, no grid): for a segment [a, b] of `o + t d` with k = d_z / H,
//!
//! ```text
//! tau = sigma(a) (1 - exp(-k (b - a))) / k      (-> sigma(a) (b - a) as k -> 0)
//! ```
//!
//! Scene file: `density = { type = "homogeneous", ... }` or `{ type = "height_fog",
//! scale_height = H, base = z0, ... }` with `bounds` the fog's box; `kappa` is sigma0.

use glam::Vec3;
use voltrace_core::{Bounds3, PhaseFunction, Ray, Rgb};

use crate::region::{Intervals, Region};
use crate::MediumError;
use std::sync::Arc;

/// How extinction varies inside the box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Profile {
    /// sigma_t = sigma0 everywhere in the box.
    Constant,
    /// sigma_t = sigma0 exp(-(z - base) / scale_height).
    Exponential {
        /// Height at which sigma_t = sigma0 (scene units).
        base: f32,
        /// e-folding height H (scene units, > 0).
        scale_height: f32,
    },
}

/// Most majorant pieces one ray gets in exponential fog (each spans at most one scale
/// height of z unless the ray crosses more than this many).
const MAX_PIECES: usize = 64;

/// Largest |z - base| / H the box may span: keeps sigma_t finite in f32.
const MAX_SCALE_HEIGHTS: f32 = 60.0;

/// A medium whose extinction is a closed-form function of position.
#[derive(Clone, Debug)]
pub struct AnalyticMedium {
    /// The box the medium fills (world space); zero extinction outside.
    pub bounds: Bounds3,
    /// Extinction scale sigma0 (inverse scene units).
    pub sigma0: f32,
    /// Its variation with position.
    pub profile: Profile,
    /// Single-scattering albedo per RGB channel, in [0, 1].
    pub albedo: Rgb,
    /// The phase function.
    pub phase: PhaseFunction,
    /// Emitted radiance Le (the medium emits sigma_a Le).
    pub emission: Rgb,
    /// Where in the box the medium exists; `None`: the whole box.
    region: Option<Arc<Region>>,
}

impl AnalyticMedium {
    /// A validated analytic medium.
    pub fn new(
        bounds: Bounds3,
        sigma0: f32,
        profile: Profile,
        albedo: Rgb,
        phase: PhaseFunction,
    ) -> Result<Self, MediumError> {
        if !(sigma0.is_finite() && sigma0 >= 0.0) {
            return Err(MediumError::Kappa(sigma0));
        }
        if !(albedo.cmpge(Vec3::ZERO).all() && albedo.cmple(Vec3::ONE).all()) {
            return Err(MediumError::Albedo(albedo));
        }
        let ext = bounds.extent();
        if !(bounds.min.is_finite() && bounds.max.is_finite() && ext.cmpgt(Vec3::ZERO).all()) {
            return Err(MediumError::Bounds(bounds.min, bounds.max));
        }
        if let Profile::Exponential { base, scale_height } = profile {
            if !(scale_height.is_finite() && scale_height > 0.0 && base.is_finite()) {
                return Err(MediumError::ScaleHeight(scale_height));
            }
            let span = ((bounds.min.z - base).abs()).max((bounds.max.z - base).abs());
            if span / scale_height > MAX_SCALE_HEIGHTS {
                return Err(MediumError::FogRange {
                    scale_heights: span / scale_height,
                    limit: MAX_SCALE_HEIGHTS,
                });
            }
        }
        Ok(Self {
            bounds,
            sigma0,
            profile,
            albedo,
            phase,
            emission: Vec3::ZERO,
            region: None,
        })
    }

    /// The medium only in `region` of its box.
    pub fn with_region(mut self, region: Region) -> Self {
        self.region = Some(Arc::new(region));
        self
    }

    /// Where in the box the medium exists; `None`: the whole box.
    pub fn region(&self) -> Option<&Region> {
        self.region.as_deref()
    }

    /// Sets the emitted radiance Le.
    pub fn with_emission(mut self, le: Rgb) -> Result<Self, MediumError> {
        if !(le.is_finite() && le.cmpge(Vec3::ZERO).all()) {
            return Err(MediumError::Emission(le));
        }
        self.emission = le;
        Ok(self)
    }

    /// sigma_t by the profile alone, ignoring the box.
    #[inline]
    fn profile_sigma(&self, z: f32) -> f32 {
        match self.profile {
            Profile::Constant => self.sigma0,
            Profile::Exponential { base, scale_height } => {
                self.sigma0 * (-(z - base) / scale_height).exp()
            }
        }
    }

    /// Extinction at a world point.
    #[inline]
    pub fn sigma_t(&self, p: Vec3) -> f32 {
        if self.bounds.contains(p) && self.region.as_ref().is_none_or(|r| r.contains(p)) {
            self.profile_sigma(p.z)
        } else {
            0.0
        }
    }

    /// Extinction at a world point, the region left out (the box kept).
    #[inline]
    pub fn sigma_t_in_box(&self, p: Vec3) -> f32 {
        if self.bounds.contains(p) {
            self.profile_sigma(p.z)
        } else {
            0.0
        }
    }

    /// Where `ray` is inside the box, clipped to `[t_min, t_max]`.
    #[inline]
    pub fn interval(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<(f32, f32)> {
        self.bounds.intersect(ray, t_min, t_max)
    }

    /// Where `ray` is in the medium (the box, and the region), clipped to
    /// `[t_min, t_max]`, into `out` (cleared).
    #[inline]
    pub fn intervals(&self, ray: &Ray, t_min: f32, t_max: f32, out: &mut Intervals) {
        crate::region::clip(self.region(), ray, self.interval(ray, t_min, t_max), out);
    }

    /// Exact optical depth along `ray` over `[t0, t1]` (world units).
    pub fn tau(&self, ray: &Ray, t0: f32, t1: f32) -> f32 {
        if self.region.is_none() {
            return self.tau_in_box(ray, t0, t1);
        }
        let mut parts = Intervals::new();
        self.intervals(ray, t0, t1, &mut parts);
        parts.iter().map(|&(s, e)| self.tau_in_box(ray, s, e)).sum()
    }

    /// [`tau`](Self::tau) of the whole box.
    fn tau_in_box(&self, ray: &Ray, t0: f32, t1: f32) -> f32 {
        let Some((a, b)) = self.interval(ray, t0, t1) else {
            return 0.0;
        };
        let len = (b - a) as f64;
        if len <= 0.0 || self.sigma0 == 0.0 {
            return 0.0;
        }
        match self.profile {
            Profile::Constant => (self.sigma0 as f64 * len) as f32,
            Profile::Exponential { base, scale_height } => {
                let h = scale_height as f64;
                let z_a = ray.o.z as f64 + a as f64 * ray.d.z as f64;
                let sigma_a = self.sigma0 as f64 * (-(z_a - base as f64) / h).exp();
                // (1 - exp(-x)) / x with x = k len, stable near 0.
                let x = ray.d.z as f64 / h * len;
                let shape = if x.abs() < 1e-8 {
                    1.0 - 0.5 * x
                } else {
                    -(-x).exp_m1() / x
                };
                (sigma_a * len * shape) as f32
            }
        }
    }

    /// Gives `piece(t_start, t_end, sigma_maj)` the pieces of a piecewise-constant
    /// majorant of sigma_t along `ray` over `[t0, t1]`, in order.
    pub fn majorant_pieces(
        &self,
        ray: &Ray,
        t0: f32,
        t1: f32,
        piece: &mut impl FnMut(f32, f32, f32),
    ) {
        if self.region.is_some() {
            let mut parts = Intervals::new();
            self.intervals(ray, t0, t1, &mut parts);
            for (s, e) in parts {
                self.box_majorant_pieces(ray, s, e, piece);
            }
        } else {
            self.box_majorant_pieces(ray, t0, t1, piece);
        }
    }

    /// [`majorant_pieces`](Self::majorant_pieces) of the whole box.
    fn box_majorant_pieces(
        &self,
        ray: &Ray,
        t0: f32,
        t1: f32,
        piece: &mut impl FnMut(f32, f32, f32),
    ) {
        let Some((a, b)) = self.interval(ray, t0, t1) else {
            return;
        };
        if b <= a || self.sigma0 == 0.0 {
            return;
        }
        match self.profile {
            Profile::Constant => piece(a, b, self.sigma0),
            Profile::Exponential { scale_height, .. } => {
                // Pieces spanning at most one scale height of z: sigma varies by <= e.
                let dz = (ray.d.z * (b - a)).abs();
                let n = ((dz / scale_height).ceil() as usize).clamp(1, MAX_PIECES);
                let dt = (b - a) / n as f32;
                for i in 0..n {
                    let s = a + dt * i as f32;
                    let e = if i + 1 == n { b } else { s + dt };
                    let z_low = ray.at(s).z.min(ray.at(e).z).max(self.bounds.min.z);
                    // A hair above the true maximum so rounding never undercuts it.
                    piece(s, e, self.profile_sigma(z_low) * (1.0 + 1e-5));
                }
            }
        }
    }

    /// A length on which the medium's extinction and its shadows vary: the march step
    /// unit of the two-pass renderer (1/128 of the box, at most half a scale height).
    pub fn feature_length(&self) -> f32 {
        let box_length = self.bounds.extent().max_element() / 128.0;
        match self.profile {
            Profile::Constant => box_length,
            Profile::Exponential { scale_height, .. } => box_length.min(0.5 * scale_height),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fog(sigma0: f32, h: f32) -> AnalyticMedium {
        AnalyticMedium::new(
            Bounds3::new(Vec3::new(-10.0, -10.0, 0.0), Vec3::new(10.0, 10.0, 5.0)),
            sigma0,
            Profile::Exponential {
                base: 0.0,
                scale_height: h,
            },
            Vec3::ONE,
            PhaseFunction::Isotropic,
        )
        .unwrap()
    }

    /// Composite Simpson of sigma_t along the ray: an independent quadrature.
    fn simpson(m: &AnalyticMedium, ray: &Ray, t0: f32, t1: f32, n: usize) -> f64 {
        let h = (t1 - t0) as f64 / n as f64;
        let f = |i: usize| m.sigma_t(ray.at(t0 + (h * i as f64) as f32)) as f64;
        let mut s = f(0) + f(n);
        for i in 1..n {
            s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(i);
        }
        s * h / 3.0
    }

    #[test]
    fn height_fog_tau_matches_quadrature_on_slanted_rays() {
        let m = fog(0.8, 1.3);
        for (o, d) in [
            (Vec3::new(-9.0, 0.0, 4.5), Vec3::new(1.0, 0.2, -0.3)),
            (Vec3::new(-9.0, -3.0, 0.1), Vec3::new(1.0, 0.1, 0.25)),
            (Vec3::new(0.0, 0.0, 2.0), Vec3::new(1.0, 0.0, 1e-7)),
            (Vec3::new(0.0, 0.0, 4.9), Vec3::new(0.0, 0.0, -1.0)),
        ] {
            let ray = Ray::new(o, d.normalize());
            let (a, b) = m.interval(&ray, 0.0, f32::INFINITY).unwrap();
            let want = simpson(&m, &ray, a + 1e-4, b - 1e-4, 20_000);
            let got = m.tau(&ray, 0.0, f32::INFINITY) as f64;
            assert!(
                ((got - want) / want).abs() < 1e-4,
                "ray {o} {d}: tau = {got}, quadrature {want}"
            );
        }
    }

    #[test]
    fn height_fog_tau_is_the_closed_form() {
        // Vertical ray from z = 0 to z = 5: tau = sigma0 H (1 - exp(-5 / H)).
        let m = fog(2.0, 1.5);
        let ray = Ray::new(Vec3::new(0.0, 0.0, -1.0), Vec3::Z);
        let want = 2.0 * 1.5 * (1.0 - (-5.0f64 / 1.5).exp());
        let got = m.tau(&ray, 0.0, 100.0) as f64;
        assert!((got - want).abs() < 1e-5 * want, "{got} vs {want}");
        // A horizontal ray at height z sees sigma0 exp(-z / H) over the box width.
        let ray = Ray::new(Vec3::new(-20.0, 0.0, 1.0), Vec3::X);
        let want = 2.0 * (-1.0f64 / 1.5).exp() * 20.0;
        let got = m.tau(&ray, 0.0, 100.0) as f64;
        assert!((got - want).abs() < 1e-5 * want, "{got} vs {want}");
    }

    #[test]
    fn majorant_bounds_sigma_everywhere() {
        let m = fog(1.0, 0.7);
        let ray = Ray::new(
            Vec3::new(-9.0, 0.0, 4.9),
            Vec3::new(1.0, 0.0, -0.3).normalize(),
        );
        let mut pieces = Vec::new();
        m.majorant_pieces(&ray, 0.0, f32::INFINITY, &mut |a, b, s| {
            pieces.push((a, b, s))
        });
        assert!(pieces.len() > 3, "{pieces:?}");
        for &(a, b, maj) in &pieces {
            for i in 0..=100 {
                let t = a + (b - a) * i as f32 / 100.0;
                assert!(m.sigma_t(ray.at(t)) <= maj, "t = {t}");
            }
        }
    }

    #[test]
    fn rejects_bad_parameters() {
        let b = Bounds3::new(Vec3::ZERO, Vec3::ONE);
        let iso = PhaseFunction::Isotropic;
        let exp = |h| Profile::Exponential {
            base: 0.0,
            scale_height: h,
        };
        assert!(AnalyticMedium::new(b, -1.0, Profile::Constant, Vec3::ONE, iso.clone()).is_err());
        assert!(AnalyticMedium::new(b, 1.0, exp(0.0), Vec3::ONE, iso.clone()).is_err());
        assert!(AnalyticMedium::new(b, 1.0, exp(1e-3), Vec3::ONE, iso.clone()).is_err());
        let flat = Bounds3::new(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0));
        assert!(AnalyticMedium::new(flat, 1.0, Profile::Constant, Vec3::ONE, iso).is_err());
    }
}
