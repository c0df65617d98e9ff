//! An environment map: radiance from every direction given by a lat-long image (Mitsuba
//! 3's convention: local +y is up, u = atan2(x, -z) / 2 pi, v = theta / pi), placed in
//! the world by a rotation, and importance sampled exactly (docs/THEORY.md §11).
//!
//! Radiance is interpolated bilinearly between texel centres as Mitsuba 3's `envmap`
//! does: texel (x, y) of a W x H map is centred at u = (x + 1/2) / W, v = y / (H - 1)
//! (the top row at the zenith, the bottom row at the nadir), the lookup wraps in u across
//! the seam and stays within the rows in v ([`Envmap::lookup`]). Directions are drawn
//! from a piecewise-bilinear density in (u, v) (`Bilinear2D`) through the same texel
//! centres: in each band between two rows of centres, the bilinear luminance times the
//! band's mean sin(theta), sampled in closed form (marginal in v, conditional in u). The
//! solid-angle density is that over 2 pi^2 sin(theta), exact for the sampler; the weight
//! radiance / pdf is bounded where the map is positive (radiance over luminance at most
//! that of a texel, sin(theta) over the band's mean at most 2). Mitsuba's own warp
//! weighs each node by its own sin(theta), 0 on the rows at the poles: in the band next
//! to a pole its density is the second row's alone, zero where that row is black though
//! the polar row is not.
//!
//! The path tracer samples the map with pbrt-v4's MIS compensation: the same density
//! of max(0, luminance - its mean over the sphere) at the texels, so the dim sky is left
//! to phase and BSDF sampling, which find it well, and light samples go to what is
//! brighter than average; the two-pass and P1 methods use the plain distribution
//! ([`Envmap::sample_uncompensated`]).

use super::bilinear::Bilinear2D;
use super::{LightSample, ONE_MINUS_EPSILON};
use glam::{Quat, Vec3};
use rayon::prelude::*;
use std::f32::consts::PI;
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
    /// Sampling densities in (u - 1/2W, v): plain, and MIS-compensated.
    plain: Bilinear2D,
    compensated: Bilinear2D,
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

/// Map coordinates (u, v) of the centre of texel (x, y) of a `width` x `height` map:
/// u = (x + 1/2) / width, v = y / (height - 1) (Mitsuba 3's; 1/2 for a map of one row).
#[inline]
pub(crate) fn texel_centre(x: usize, y: usize, width: usize, height: usize) -> [f32; 2] {
    let v = if height > 1 {
        y as f32 / (height - 1) as f32
    } else {
        0.5
    };
    [(x as f32 + 0.5) / width as f32, v]
}

/// The solid angle that each texel of row y stands for in the bilinear map, for each
/// row of a map `width` texels wide and `height` high: the integral over the sphere of
/// its bilinear hat, (2 pi / width) times that of sin(theta) times the hat in theta. The
/// integral of the map's radiance is the sum of texel radiance times these, exactly.
pub(crate) fn texel_solid_angles(width: usize, height: usize) -> Vec<f64> {
    let per_column = 2.0 * std::f64::consts::PI / width as f64;
    if height == 1 {
        return vec![2.0 * per_column];
    }
    let d = std::f64::consts::PI / (height - 1) as f64;
    let mut w = vec![0.0f64; height];
    for j in 0..height - 1 {
        let (t0, t1) = (j as f64 * d, (j + 1) as f64 * d);
        // Of sin over the band: t sin toward row j + 1, (1 - t) sin toward row j.
        let lower = (t1.sin() - t0.sin() - d * t1.cos()) / d;
        w[j + 1] += lower;
        w[j] += (t0.cos() - t1.cos()) - lower;
    }
    w.into_iter().map(|x| x * per_column).collect()
}

/// Luminance of linear sRGB.
#[inline]
fn luminance(c: Rgb) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// Where (u, v) falls among the texel centres: the columns x0, x1 = x0 + 1 (wrapping)
/// and rows y0, y1 around it, and its weights toward x1 and y1.
#[derive(Clone, Copy, Debug)]
struct Cell {
    x0: usize,
    x1: usize,
    fx: f32,
    y0: usize,
    y1: usize,
    fy: f32,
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
        let lum: Vec<f32> = texels.par_iter().map(|&c| luminance(c)).collect();
        // The mean luminance over the sphere, exactly that of the bilinear map.
        let omega = texel_solid_angles(width, height);
        let weighted: f64 = lum
            .par_chunks_exact(width)
            .zip(&omega)
            .map(|(row, &o)| row.iter().map(|&l| l as f64).sum::<f64>() * o)
            .sum();
        let mean = (weighted / (4.0 * std::f64::consts::PI)) as f32;
        // Node rows: the texel rows (a map of one row: that row twice, over one band).
        let bands = (height - 1).max(1);
        let rows = |f: &(dyn Fn(f32) -> f32 + Sync)| -> Vec<f32> {
            let mut nodes: Vec<f32> = lum.par_iter().map(|&l| f(l)).collect();
            if height == 1 {
                nodes.extend_from_within(..);
            }
            nodes
        };
        // Each band's mean sin(theta): (cos t0 - cos t1) / d, without cancellation.
        let d = std::f64::consts::PI / bands as f64;
        let scale_of_bands: Vec<f32> = (0..bands)
            .map(|j| (2.0 * ((j as f64 + 0.5) * d).sin() * (0.5 * d).sin() / d) as f32)
            .collect();
        let plain = Bilinear2D::new(width, bands, rows(&|l| l), scale_of_bands.clone());
        let compensated =
            Bilinear2D::new(width, bands, rows(&|l| (l - mean).max(0.0)), scale_of_bands);
        let compensated = if compensated.integral() > 0.0 {
            compensated
        } else {
            plain.clone()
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

    /// Map coordinates of the centre of texel (x, y): u = (x + 1/2) / W, v = y / (H - 1)
    /// (Mitsuba 3's), where [`Envmap::lookup`] gives the texel itself.
    pub fn texel_uv(&self, x: usize, y: usize) -> [f32; 2] {
        texel_centre(x, y, self.width, self.height)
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
        // theta from atan2, precise near the poles (where acos(y) is not).
        let v = l.x.hypot(l.z).atan2(l.y) / PI;
        [u.min(ONE_MINUS_EPSILON), v.min(ONE_MINUS_EPSILON)]
    }

    /// The texel centres around (u, v): wrapping in u, within the rows in v.
    #[inline]
    fn cell(&self, uv: [f32; 2]) -> Cell {
        let (w, h) = (self.width, self.height);
        let x = uv[0] * w as f32 - 0.5;
        let xf = x.floor();
        let x0 = (xf as i64).rem_euclid(w as i64) as usize;
        let x1 = if x0 + 1 == w { 0 } else { x0 + 1 };
        let fx = (x - xf).clamp(0.0, 1.0);
        if h == 1 {
            return Cell {
                x0,
                x1,
                fx,
                y0: 0,
                y1: 0,
                fy: 0.0,
            };
        }
        let y = (uv[1] * (h - 1) as f32).clamp(0.0, (h - 1) as f32);
        let y0 = (y as usize).min(h - 2);
        Cell {
            x0,
            x1,
            fx,
            y0,
            y1: y0 + 1,
            fy: (y - y0 as f32).clamp(0.0, 1.0),
        }
    }

    /// Radiance at map coordinates (u, v): the bilinear mix of the four texels whose
    /// centres surround it (Mitsuba 3's lookup). Every use of the map reads it here.
    #[inline]
    pub fn lookup(&self, uv: [f32; 2]) -> Rgb {
        let c = self.cell(uv);
        let top = self.texel(c.x0, c.y0).lerp(self.texel(c.x1, c.y0), c.fx);
        let bottom = self.texel(c.x0, c.y1).lerp(self.texel(c.x1, c.y1), c.fx);
        top.lerp(bottom, c.fy)
    }

    /// Radiance arriving from direction `d`.
    #[inline]
    pub fn radiance(&self, d: Vec3) -> Rgb {
        self.lookup(self.uv(d))
    }

    /// The coordinates of the sampling densities at (u, v): u shifted by half a texel,
    /// so that their nodes fall at i / W.
    #[inline]
    fn to_sampling(&self, uv: [f32; 2]) -> [f32; 2] {
        let s = uv[0] - 0.5 / self.width as f32;
        [if s < 0.0 { s + 1.0 } else { s }, uv[1]]
    }

    /// The solid-angle density of [`Envmap::sample`] at `d`.
    #[inline]
    pub fn pdf(&self, d: Vec3) -> f32 {
        self.solid_angle_pdf(&self.compensated, self.uv(d))
    }

    /// The solid-angle density of [`Envmap::sample_uncompensated`] at `d`.
    #[inline]
    pub fn pdf_uncompensated(&self, d: Vec3) -> f32 {
        self.solid_angle_pdf(&self.plain, self.uv(d))
    }

    #[inline]
    fn solid_angle_pdf(&self, dist: &Bilinear2D, uv: [f32; 2]) -> f32 {
        let sin_t = (PI * uv[1]).sin();
        if sin_t <= 0.0 {
            return 0.0;
        }
        dist.pdf(self.to_sampling(uv)) / (2.0 * PI * PI * sin_t)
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
    fn sample_from(&self, dist: &Bilinear2D, u: [f32; 2]) -> Option<LightSample> {
        let ([s, v], pdf_uv) = dist.sample(u)?;
        let u = s + 0.5 / self.width as f32;
        let uv = [if u >= 1.0 { u - 1.0 } else { u }, v];
        let (wi, sin_t) = self.direction(uv);
        if sin_t <= 0.0 {
            return None;
        }
        let pdf = pdf_uv / (2.0 * PI * PI * sin_t);
        Some(LightSample {
            wi,
            distance: f32::INFINITY,
            irradiance: self.lookup(uv) / pdf,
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

    /// A small deterministic generator (splitmix64) of uniform numbers in [0, 1).
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> f32 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
        }
        fn pair(&mut self) -> [f32; 2] {
            [self.next(), self.next()]
        }
    }

    /// The integral over the sphere of `f(direction) dω`, by the midpoint rule in
    /// (u, v) on an n x n/2 grid.
    fn sphere_integral(m: &Envmap, n: usize, f: impl Fn(Vec3) -> f64) -> f64 {
        let (nu, nv) = (n, n / 2);
        let mut sum = 0.0f64;
        for j in 0..nv {
            for i in 0..nu {
                let uv = [(i as f32 + 0.5) / nu as f32, (j as f32 + 0.5) / nv as f32];
                let (d, sin_t) = m.direction(uv);
                sum += f(d) * sin_t as f64;
            }
        }
        sum * 2.0 * std::f64::consts::PI * std::f64::consts::PI / (nu * nv) as f64
    }

    /// The exact integral of the map's radiance over the sphere.
    fn fluence(m: &Envmap) -> Vec3 {
        let (w, h) = m.size();
        let mut exact = glam::DVec3::ZERO;
        for (y, omega) in texel_solid_angles(w, h).into_iter().enumerate() {
            for x in 0..w {
                exact += m.texel(x, y).as_dvec3() * omega;
            }
        }
        exact.as_vec3()
    }

    #[test]
    fn texel_solid_angles_cover_the_sphere() {
        for (w, h) in [(2, 1), (4, 2), (6, 3), (64, 32)] {
            let total: f64 = texel_solid_angles(w, h).iter().sum::<f64>() * w as f64;
            assert!(
                (total - 4.0 * std::f64::consts::PI).abs() < 1e-9,
                "{w}x{h}: {total}"
            );
        }
        // And the map's fluence by quadrature of its lookups.
        let m = gradient(32);
        let q = sphere_integral(&m, 2048, |d| m.radiance(d).x as f64);
        assert!(
            (q / fluence(&m).x as f64 - 1.0).abs() < 1e-3,
            "{q} {}",
            fluence(&m)
        );
    }

    #[test]
    fn the_lookup_is_bilinear_between_texel_centres_and_wraps_in_u() {
        // Texel (x, y) = (x + 10 y, 2 x, 1 + y) of an 8 x 4 map: bilinear in both.
        let (w, h) = (8, 4);
        let mut rgb = Vec::new();
        for y in 0..h {
            for x in 0..w {
                rgb.extend([(x + 10 * y) as f32, 2.0 * x as f32, 1.0 + y as f32]);
            }
        }
        let m = Envmap::new(w, h, &rgb, 1.0, Quat::from_rotation_z(0.4)).unwrap();
        let near = |a: Rgb, b: Rgb| (a - b).abs().max_element() <= 1e-4 * b.abs().max_element();
        for y in 0..h {
            for x in 0..w {
                let uv = m.texel_uv(x, y);
                assert!(near(m.lookup(uv), m.texel(x, y)), "texel ({x}, {y})");
                // The same through a direction (but at a pole, which has no u).
                let d = m.direction(uv).0;
                let pole = y == 0 || y == h - 1;
                assert!(
                    pole || near(m.radiance(d), m.texel(x, y)),
                    "direction of ({x}, {y})"
                );
            }
        }
        // Between centres: the mix of the four texels, weights (0.3, 0.6) from (2, 1).
        let uv = [(2.0 + 0.5 + 0.3) / w as f32, (1.0 + 0.6) / (h - 1) as f32];
        let top = m.texel(2, 1) * 0.7 + m.texel(3, 1) * 0.3;
        let bottom = m.texel(2, 2) * 0.7 + m.texel(3, 2) * 0.3;
        assert!(
            near(m.lookup(uv), top * 0.4 + bottom * 0.6),
            "{}",
            m.lookup(uv)
        );
        // Across the seam at u = 0: between the last column (centre 1 - 1/2W) and the
        // first (1/2W); a quarter texel either side of u = 0 is the same mix mirrored.
        let v = 1.0 / (h - 1) as f32;
        let a = m.lookup([0.25 / w as f32, v]);
        assert!(near(a, m.texel(7, 1) * 0.25 + m.texel(0, 1) * 0.75), "{a}");
        let b = m.lookup([1.0 - 0.25 / w as f32, v]);
        assert!(near(b, m.texel(7, 1) * 0.75 + m.texel(0, 1) * 0.25), "{b}");
        assert!(near(
            m.lookup([0.0, v]),
            (m.texel(7, 1) + m.texel(0, 1)) * 0.5
        ));
        // In v the rows end at the poles: the top row at the zenith, the bottom at the nadir.
        let zenith = m.to_world * Vec3::Y;
        let top_row = m.texel(3, 0) * 0.5 + m.texel(4, 0) * 0.5;
        assert!((m.radiance(zenith) - top_row).abs().max_element() < 0.05);
        assert!(near(
            m.lookup([4.0 / w as f32, 1.0]),
            m.texel(3, 3) * 0.5 + m.texel(4, 3) * 0.5
        ));
        // A map of one row is constant in v.
        let one = Envmap::new(2, 1, &[1.0, 2.0, 3.0, 3.0, 2.0, 1.0], 1.0, Quat::IDENTITY).unwrap();
        assert!(near(one.lookup([0.25, 0.1]), Vec3::new(1.0, 2.0, 3.0)));
        assert!(near(one.lookup([0.5, 0.9]), Vec3::splat(2.0)));
    }

    #[test]
    fn both_densities_integrate_to_one_and_estimate_the_fluence() {
        let m = gradient(64);
        let exact = fluence(&m);
        // Each density over the sphere, by quadrature.
        for (name, pdf) in [
            (
                "plain",
                &(|d| m.pdf_uncompensated(d)) as &dyn Fn(Vec3) -> f32,
            ),
            ("compensated", &|d| m.pdf(d)),
        ] {
            let total = sphere_integral(&m, 2048, |d| pdf(d) as f64);
            assert!((total - 1.0).abs() < 1e-3, "{name}: {total}");
        }
        let n = 512;
        let (mut plain, mut compensated) = (Vec3::ZERO, Vec3::ZERO);
        for i in 0..n {
            for j in 0..n {
                let u = [(i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32];
                let s = m.sample_uncompensated(u).unwrap();
                assert!(
                    (s.pdf - m.pdf_uncompensated(s.wi)).abs() <= 1e-3 * s.pdf,
                    "{s:?}"
                );
                plain += s.irradiance;
                if let Some(s) = m.sample(u) {
                    assert!((s.pdf - m.pdf(s.wi)).abs() <= 1e-3 * s.pdf, "{s:?}");
                    compensated += s.irradiance;
                }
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
    }

    /// The chi-square statistic of `n` samples of `m` binned in (u, v) against the
    /// probabilities of `pdf` over the bins, and its degrees of freedom (bins expecting
    /// under 5 samples pooled). Each cell between four texel centres is 2 x 2 bins, in
    /// which the density in (u, v) is bilinear: the midpoint rule gives their
    /// probabilities exactly.
    fn chi_square(
        m: &Envmap,
        sample: impl Fn([f32; 2]) -> Option<LightSample>,
        pdf: impl Fn(Vec3) -> f32,
        n: usize,
    ) -> (f64, usize) {
        let (w, h) = m.size();
        let (bu, bv) = (2 * w, 2 * (h - 1));
        let half = 0.5 / w as f32;
        let mut counts = vec![0f64; bu * bv];
        let mut rng = Rng(7);
        for _ in 0..n {
            let s = sample(rng.pair()).expect("a positive map");
            let [u, v] = m.uv(s.wi);
            let x = (u - half).rem_euclid(1.0);
            let (i, j) = (
                ((x * bu as f32) as usize).min(bu - 1),
                ((v * bv as f32) as usize).min(bv - 1),
            );
            counts[j * bu + i] += 1.0;
        }
        let q = 4;
        let mut expected = vec![0f64; bu * bv];
        for j in 0..bv {
            for i in 0..bu {
                let mut p = 0.0f64;
                for b in 0..q {
                    let v = (j as f32 + (b as f32 + 0.5) / q as f32) / bv as f32;
                    let sin_t = (PI * v).sin() as f64;
                    for a in 0..q {
                        let u = (i as f32 + (a as f32 + 0.5) / q as f32) / bu as f32 + half;
                        p += pdf(m.direction([u.fract(), v]).0) as f64 * sin_t;
                    }
                }
                let cell = 2.0 * (PI as f64).powi(2) / (q * q * bu * bv) as f64;
                expected[j * bu + i] = p * cell * n as f64;
            }
        }
        let (mut chi2, mut bins, mut pool_o, mut pool_e) = (0.0f64, 0usize, 0.0f64, 0.0f64);
        for (o, e) in counts.iter().zip(&expected) {
            if *e < 5.0 {
                (pool_o, pool_e) = (pool_o + o, pool_e + e);
            } else {
                chi2 += (o - e).powi(2) / e;
                bins += 1;
            }
        }
        if pool_e > 0.0 || pool_o > 0.0 {
            chi2 += (pool_o - pool_e).powi(2) / pool_e.max(1e-9);
            bins += 1;
        }
        (chi2, bins - 1)
    }

    /// The chi-square quantile of `dof` degrees of freedom at upper tail 1e-3
    /// (Wilson-Hilferty).
    fn chi_square_limit(dof: usize) -> f64 {
        let k = dof as f64;
        let z = 3.09;
        k * (1.0 - 2.0 / (9.0 * k) + z * (2.0 / (9.0 * k)).sqrt()).powi(3)
    }

    #[test]
    fn samples_follow_the_density_chi_square() {
        let m = gradient(32);
        let n = 400_000;
        for (name, compensated) in [("plain", false), ("compensated", true)] {
            let (chi2, dof) = if compensated {
                chi_square(&m, |u| m.sample(u), |d| m.pdf(d), n)
            } else {
                chi_square(
                    &m,
                    |u| m.sample_uncompensated(u),
                    |d| m.pdf_uncompensated(d),
                    n,
                )
            };
            println!(
                "{name}: chi2 {chi2:.1} at {dof} dof, limit {:.1}",
                chi_square_limit(dof)
            );
            assert!(
                chi2 < chi_square_limit(dof),
                "{name}: chi2 {chi2:.1} at {dof} dof"
            );
        }
        // The test sees a wrong density: the plain samples against the compensated pdf.
        let (chi2, dof) = chi_square(&m, |u| m.sample_uncompensated(u), |d| m.pdf(d), n);
        assert!(chi2 > 10.0 * chi_square_limit(dof), "{chi2} at {dof}");
    }

    #[test]
    fn sample_weights_are_bounded_where_the_map_is_positive() {
        // A positive map with a pure blue texel, a sun and a bright top row over a dark
        // one: beside the pole the radiance is not zero, and neither is the density.
        let (w, h) = (16, 8);
        let mut rgb = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let c = match (x, y) {
                    (_, 0) => [20.0, 15.0, 10.0],
                    (_, 1) => [1e-3, 1e-3, 1e-3],
                    (3, 4) => [0.0, 0.0, 5.0],
                    (9, 2) => [400.0, 380.0, 300.0],
                    _ => [0.3 + 0.05 * x as f32, 0.4, 0.5 + 0.1 * y as f32],
                };
                rgb.extend(c);
            }
        }
        let m = Envmap::new(w, h, &rgb, 1.0, Quat::from_rotation_x(0.3)).unwrap();
        // weight_c = L_c 2 pi^2 sin(theta) F / (band's mean sin x bilinear luminance)
        // <= 2 pi^2 F x 2 x max over texels of L_c / luminance.
        let ratio = (0..w * h)
            .map(|i| {
                let c = m.texels[i];
                c.max_element() / luminance(c)
            })
            .fold(0.0f32, f32::max);
        let bound = 2.0 * PI * PI * m.plain.integral() * 2.0 * ratio;
        let mut rng = Rng(11);
        let mut worst = 0.0f32;
        for _ in 0..200_000 {
            let s = m.sample_uncompensated(rng.pair()).unwrap();
            worst = worst.max(s.irradiance.max_element());
            // And any direction where the map is positive has a positive density.
            let (d, _) = m.direction(rng.pair());
            let l = m.radiance(d);
            // (Not at a pole itself, of measure zero, where the density is not defined.)
            let [_, v] = m.uv(d);
            if l.max_element() > 0.0 && v > 0.0 && v < ONE_MINUS_EPSILON {
                let pdf = m.pdf_uncompensated(d);
                assert!(
                    pdf > 0.0 && l.max_element() / pdf <= bound,
                    "{d}: {l} / {pdf}"
                );
            }
        }
        assert!(worst <= bound, "{worst} > {bound}");
        // Beside the zenith, where the top row is bright and the next one dark.
        for k in 1..100 {
            let (d, _) = m.direction([0.37, k as f32 * 1e-5]);
            let pdf = m.pdf_uncompensated(d);
            assert!(
                pdf > 0.0 && m.radiance(d).max_element() / pdf <= bound,
                "{k}: {pdf}"
            );
        }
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
