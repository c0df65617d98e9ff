//! An environment map: radiance from every direction given by a lat-long image (Mitsuba
//! 3's convention: local +y is up, u = atan2(x, -z) / 2 pi, v = theta / pi), placed in
//! the world by a rotation, and importance sampled by a 2D piecewise-constant
//! distribution of luminance x sin(theta) (docs/THEORY.md §11).
//!
//! Radiance is looked up texel by texel (no filtering), so a texel is exactly a piece of
//! the sampling density. The path tracer samples the map with pbrt-v4's MIS
//! compensation: the distribution of max(0, luminance - its mean over the sphere), so
//! the dim sky is left to phase and BSDF sampling, which find it well, and light samples
//! go to what is brighter than average; the two-pass and P1 methods use the plain
//! distribution ([`Envmap::sample_uncompensated`]).

use super::{LightSample, ONE_MINUS_EPSILON};
use glam::{Quat, Vec3};
use rayon::prelude::*;
use std::f32::consts::PI;
use voltrace_core::distribution::{Distribution1D, Distribution2D};
use voltrace_core::Rgb;

/// Why an image is not an environment map.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum EnvmapError {
    /// Lat-long maps are twice as wide as high.
    #[error("{width} x {height}: a lat-long map must be twice as wide as high")]
    NotTwoToOne {
        /// Width in texels.
        width: usize,
        /// Height in texels.
        height: usize,
    },
    /// A texel that is NaN, infinite or negative.
    #[error("texel ({x}, {y}) is {value:?}: texels must be finite and >= 0")]
    BadTexel {
        /// Column.
        x: usize,
        /// Row (0 at the top, toward local +y).
        y: usize,
        /// Its RGB value.
        value: [f32; 3],
    },
    /// A scale that is negative or not finite.
    #[error("scale {0}: must be finite and >= 0")]
    BadScale(f32),
}

/// A lat-long environment map.
#[derive(Clone, Debug, PartialEq)]
pub struct Envmap {
    width: usize,
    height: usize,
    /// Radiance, row-major from the top row, scale included.
    texels: Vec<Rgb>,
    /// Local (map) to world.
    to_world: Quat,
    /// Sampling densities: plain, and MIS-compensated.
    plain: Distribution2D,
    compensated: Distribution2D,
}

/// The map's local direction of coordinates (u, v) in [0, 1)^2, and sin(theta).
#[inline]
pub(crate) fn latlong_local(uv: [f32; 2]) -> (Vec3, f32) {
    let phi = 2.0 * PI * uv[0];
    let theta = PI * uv[1];
    let (sin_t, cos_t) = theta.sin_cos();
    (
        Vec3::new(sin_t * phi.sin(), cos_t, -sin_t * phi.cos()),
        sin_t,
    )
}

/// Luminance of linear sRGB.
#[inline]
fn luminance(c: Rgb) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

impl Envmap {
    /// The map of `width` x `height` texels (`rgb`: row-major RGB triples, top row
    /// first), radiance times `scale`, its local +y rotated to the world by `to_world`.
    pub fn new(
        width: usize,
        height: usize,
        rgb: &[f32],
        scale: f32,
        to_world: Quat,
    ) -> Result<Self, EnvmapError> {
        if height == 0 || width != 2 * height || rgb.len() != width * height * 3 {
            return Err(EnvmapError::NotTwoToOne { width, height });
        }
        if !(scale.is_finite() && scale >= 0.0) {
            return Err(EnvmapError::BadScale(scale));
        }
        // Validate (in parallel, by rows), then take the texels times the scale.
        let bad = |c: &[f32]| !c.iter().all(|v| v.is_finite() && *v >= 0.0);
        if let Some(y) = rgb
            .par_chunks_exact(3 * width)
            .position_first(|row| row.chunks_exact(3).any(bad))
        {
            let row = &rgb[3 * width * y..3 * width * (y + 1)];
            let x = row.chunks_exact(3).position(bad).unwrap_or(0);
            let c = &row[3 * x..3 * x + 3];
            return Err(EnvmapError::BadTexel {
                x,
                y,
                value: [c[0], c[1], c[2]],
            });
        }
        let texels: Vec<Rgb> = rgb
            .par_chunks_exact(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]) * scale)
            .collect();
        let sin_row: Vec<f32> = (0..height)
            .map(|j| (PI * (j as f32 + 0.5) / height as f32).sin())
            .collect();
        // The mean luminance over the sphere (texels weighted by their solid angle).
        let weighted: f64 = texels
            .par_chunks_exact(width)
            .zip(&sin_row)
            .map(|(row, &sin)| row.iter().map(|&c| luminance(c) as f64).sum::<f64>() * sin as f64)
            .sum();
        let sin_sum: f64 = sin_row.iter().map(|&s| s as f64).sum::<f64>() * width as f64;
        let mean = (weighted / sin_sum) as f32;
        // Each row's two conditional densities, built where the row is read.
        let (plain, compensated): (Vec<_>, Vec<_>) = texels
            .par_chunks_exact(width)
            .zip(&sin_row)
            .map(|(row, &sin)| {
                let mut f: Vec<f32> = row.iter().map(|&c| luminance(c) * sin).collect();
                let plain = Distribution1D::new(&f);
                for (v, &c) in f.iter_mut().zip(row) {
                    *v = (luminance(c) - mean).max(0.0) * sin;
                }
                (plain, Distribution1D::new(&f))
            })
            .unzip();
        let plain = Distribution2D::from_rows(plain);
        let compensated = if compensated.iter().all(|r| r.integral() <= 0.0) {
            plain.clone()
        } else {
            Distribution2D::from_rows(compensated)
        };
        Ok(Self {
            width,
            height,
            texels,
            to_world: to_world.normalize(),
            plain,
            compensated,
        })
    }

    /// Width and height in texels.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Radiance of texel (x, y), scale included.
    pub fn texel(&self, x: usize, y: usize) -> Rgb {
        self.texels[y * self.width + x]
    }

    /// The world direction of map coordinates (u, v) in [0, 1)^2, and sin(theta).
    #[inline]
    pub fn direction(&self, uv: [f32; 2]) -> (Vec3, f32) {
        let (local, sin_t) = latlong_local(uv);
        (self.to_world * local, sin_t)
    }

    /// Map coordinates (u, v) of the world direction `d`.
    #[inline]
    pub fn uv(&self, d: Vec3) -> [f32; 2] {
        let l = self.to_world.inverse() * d;
        let u = l.x.atan2(-l.z) / (2.0 * PI);
        let u = if u < 0.0 { u + 1.0 } else { u };
        let v = l.y.clamp(-1.0, 1.0).acos() / PI;
        [u.min(ONE_MINUS_EPSILON), v.min(ONE_MINUS_EPSILON)]
    }

    /// Radiance arriving from direction `d`.
    #[inline]
    pub fn radiance(&self, d: Vec3) -> Rgb {
        let [u, v] = self.uv(d);
        let x = ((u * self.width as f32) as usize).min(self.width - 1);
        let y = ((v * self.height as f32) as usize).min(self.height - 1);
        self.texel(x, y)
    }

    /// The solid-angle density of [`Envmap::sample`] at `d`.
    #[inline]
    pub fn pdf(&self, d: Vec3) -> f32 {
        Self::solid_angle_pdf(&self.compensated, self.uv(d))
    }

    #[inline]
    fn solid_angle_pdf(dist: &Distribution2D, uv: [f32; 2]) -> f32 {
        let sin_t = (PI * uv[1]).sin();
        if sin_t <= 0.0 {
            return 0.0;
        }
        dist.pdf(uv) / (2.0 * PI * PI * sin_t)
    }

    /// A direction drawn from the MIS-compensated distribution.
    #[inline]
    pub fn sample(&self, u: [f32; 2]) -> Option<LightSample> {
        self.sample_from(&self.compensated, u)
    }

    /// A direction drawn from the distribution of luminance x sin(theta).
    pub fn sample_uncompensated(&self, u: [f32; 2]) -> Option<LightSample> {
        self.sample_from(&self.plain, u)
    }

    #[inline]
    fn sample_from(&self, dist: &Distribution2D, u: [f32; 2]) -> Option<LightSample> {
        let (uv, pdf_uv) = dist.sample(u);
        let (wi, sin_t) = self.direction(uv);
        if pdf_uv <= 0.0 || sin_t <= 0.0 {
            return None;
        }
        let pdf = pdf_uv / (2.0 * PI * PI * sin_t);
        Some(LightSample {
            wi,
            distance: f32::INFINITY,
            irradiance: self.radiance(wi) / pdf,
            pdf,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gradient(width: usize) -> Envmap {
        let height = width / 2;
        let mut rgb = Vec::new();
        for y in 0..height {
            for x in 0..width {
                let sun = if (x, y) == (width / 3, height / 4) {
                    500.0
                } else {
                    0.0
                };
                let sky = 1.0 - y as f32 / height as f32;
                rgb.extend([sky * 0.4 + sun, sky * 0.6 + sun, sky + sun]);
            }
        }
        Envmap::new(width, height, &rgb, 1.0, Quat::from_rotation_x(0.7)).unwrap()
    }

    #[test]
    fn directions_and_map_coordinates_invert() {
        let m = gradient(64);
        for k in 0..200 {
            let uv = [(k as f32 * 0.618_034).fract(), (k as f32 + 0.5) / 200.0];
            let (d, _) = m.direction(uv);
            let back = m.uv(d);
            assert!((back[0] - uv[0]).abs() < 1e-4 || (back[0] - uv[0]).abs() > 0.9999);
            assert!((back[1] - uv[1]).abs() < 1e-4, "{uv:?} {back:?}");
        }
        // Mitsuba 3's frame: local +y is v = 0, local -z is u = 0.
        let id = Envmap::new(4, 2, &[1.0; 24], 1.0, Quat::IDENTITY).unwrap();
        assert!(id.uv(Vec3::Y)[1] < 1e-6);
        assert!(id.uv(Vec3::NEG_Z)[0] < 1e-6 && (id.uv(Vec3::NEG_Z)[1] - 0.5).abs() < 1e-6);
        assert!((id.uv(Vec3::X)[0] - 0.25).abs() < 1e-6);
    }

    #[test]
    fn both_densities_integrate_to_one_and_estimate_the_fluence() {
        let m = gradient(64);
        // Exact fluence: sum of texel radiance x texel solid angle.
        let (w, h) = m.size();
        let mut exact = Vec3::ZERO;
        for y in 0..h {
            let omega = 2.0 * PI / w as f32
                * ((PI * y as f32 / h as f32).cos() - (PI * (y + 1) as f32 / h as f32).cos());
            for x in 0..w {
                exact += m.texel(x, y) * omega;
            }
        }
        let n = 512;
        let (mut plain, mut compensated) = (Vec3::ZERO, Vec3::ZERO);
        let mut integral_pdf = 0.0f64;
        for i in 0..n {
            for j in 0..n {
                let u = [(i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32];
                plain += m.sample_uncompensated(u).unwrap().irradiance;
                if let Some(s) = m.sample(u) {
                    assert!((s.pdf - m.pdf(s.wi)).abs() <= 1e-3 * s.pdf, "{s:?}");
                    compensated += s.irradiance;
                }
            }
        }
        // The compensated density, integrated texel by texel (it is constant on each).
        for y in 0..h {
            let omega = 2.0 * PI / w as f32
                * ((PI * y as f32 / h as f32).cos() - (PI * (y + 1) as f32 / h as f32).cos());
            for x in 0..w {
                let uv = [(x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32];
                integral_pdf += (m.pdf(m.direction(uv).0) * omega) as f64;
            }
        }
        let plain = plain / (n * n) as f32;
        assert!(
            ((plain - exact) / exact).abs().max_element() < 2e-3,
            "{plain} vs {exact}"
        );
        // The compensated density leaves the dimmer half of the sky to MIS: alone it
        // sees only what is brighter than the mean, most of the fluence here (the sun).
        let compensated = compensated / (n * n) as f32;
        assert!(
            compensated.x < exact.x && compensated.x > 0.5 * exact.x,
            "{compensated}"
        );
        // Exact but for the sin(theta) at the texel's centre against its mean.
        assert!((integral_pdf - 1.0).abs() < 1e-3, "{integral_pdf}");
    }

    #[test]
    fn bad_maps_are_refused() {
        assert_eq!(
            Envmap::new(4, 4, &[0.0; 48], 1.0, Quat::IDENTITY),
            Err(EnvmapError::NotTwoToOne {
                width: 4,
                height: 4
            })
        );
        let mut rgb = [0.5f32; 24];
        rgb[7] = f32::NAN;
        assert!(matches!(
            Envmap::new(4, 2, &rgb, 1.0, Quat::IDENTITY),
            Err(EnvmapError::BadTexel { x: 2, y: 0, .. })
        ));
        rgb[7] = -1.0;
        assert!(Envmap::new(4, 2, &rgb, 1.0, Quat::IDENTITY).is_err());
        rgb[7] = f32::INFINITY;
        assert!(Envmap::new(4, 2, &rgb, 1.0, Quat::IDENTITY).is_err());
        assert_eq!(
            Envmap::new(4, 2, &[1.0; 24], -2.0, Quat::IDENTITY),
            Err(EnvmapError::BadScale(-2.0))
        );
    }
}
