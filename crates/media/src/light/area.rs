//! Area lights: emissive spheres and triangle sets (rectangles, disks and meshes) of
//! uniform radiance, one-sided (toward their normal) or two-sided (docs/THEORY.md
//! §11.4). Sampled as pbrt-v4 does: a sphere by the cone of directions it subtends
//! (uniform in solid angle), triangles by area (a triangle chosen in proportion to its
//! area, then a uniform point), converted to solid angle by d^2 / |cos theta_light|.
//! The two-pass and P1 methods see an area light as point lights on it
//! ([`PatchLight`]).

use super::{sample_cone, LightSample};
use glam::Vec3;
use std::f32::consts::PI;
use voltrace_core::distribution::Distribution1D;
use voltrace_core::Rgb;

/// The shape of an area light.
#[derive(Clone, Debug, PartialEq)]
pub enum AreaShape {
    /// A sphere (emitting outward).
    Sphere {
        /// Centre.
        center: Vec3,
        /// Radius.
        radius: f32,
    },
    /// Triangles, each `[p0, p1, p2]`, emitting toward (p1 - p0) x (p2 - p0).
    Triangles {
        /// The triangles.
        triangles: Vec<[Vec3; 3]>,
        /// Triangle choice in proportion to area.
        by_area: Distribution1D,
        /// Total area.
        area: f32,
    },
}

/// An emissive surface.
#[derive(Clone, Debug, PartialEq)]
pub struct AreaLight {
    /// Its shape.
    pub shape: AreaShape,
    /// Emitted radiance, RGB.
    pub radiance: Rgb,
    /// Whether both sides emit.
    pub two_sided: bool,
    /// The surface (geometry and material index) that carries it.
    pub surface: u32,
}

/// Shadow rays stop this fraction short of a sampled point on the light, so that the
/// light's own surface does not occlude it.
const SHADOW_SHORTEN: f32 = 1e-4;

impl AreaLight {
    /// A sphere light.
    pub fn sphere(center: Vec3, radius: f32, radiance: Rgb, surface: u32) -> Self {
        Self {
            shape: AreaShape::Sphere { center, radius },
            radiance,
            two_sided: false,
            surface,
        }
    }

    /// A light of `triangles` (degenerate ones are dropped); `None` if none has area.
    pub fn triangles(
        triangles: Vec<[Vec3; 3]>,
        radiance: Rgb,
        two_sided: bool,
        surface: u32,
    ) -> Option<Self> {
        let triangles: Vec<[Vec3; 3]> = triangles
            .into_iter()
            .filter(|t| triangle_area(t) > 0.0)
            .collect();
        if triangles.is_empty() {
            return None;
        }
        let areas: Vec<f32> = triangles.iter().map(triangle_area).collect();
        let area = areas.iter().map(|&a| a as f64).sum::<f64>() as f32;
        Some(Self {
            shape: AreaShape::Triangles {
                by_area: Distribution1D::new(&areas),
                triangles,
                area,
            },
            radiance,
            two_sided,
            surface,
        })
    }

    /// Total emitting area.
    pub fn area(&self) -> f32 {
        match &self.shape {
            AreaShape::Sphere { radius, .. } => 4.0 * PI * radius * radius,
            AreaShape::Triangles { area, .. } => *area,
        }
    }

    /// Radiance leaving a point of normal `n` toward `w` (unit, away from the light).
    #[inline]
    pub fn radiance_toward(&self, n: Vec3, w: Vec3) -> Rgb {
        let c = n.dot(w);
        if c > 0.0 || (self.two_sided && c < 0.0) {
            self.radiance
        } else {
            Vec3::ZERO
        }
    }

    /// A point seen from `p`, drawn with two uniform numbers.
    #[inline]
    pub fn sample(&self, p: Vec3, u: [f32; 2]) -> Option<LightSample> {
        match &self.shape {
            AreaShape::Sphere { center, radius } => {
                let to = *center - p;
                let d2 = to.length_squared();
                let r2 = radius * radius;
                if d2 <= r2 {
                    return None; // inside the sphere: it emits outward only
                }
                let d = d2.sqrt();
                let axis = to / d;
                let cos_max = (1.0 - r2 / d2).max(0.0).sqrt();
                let wi = sample_cone(axis, cos_max, u);
                // The nearer intersection of the ray p + t wi with the sphere.
                let b = wi.dot(to);
                let disc = (b * b - (d2 - r2)).max(0.0);
                let t = b - disc.sqrt();
                let solid_angle = 2.0 * PI * (1.0 - cos_max);
                Some(LightSample {
                    wi,
                    distance: t * (1.0 - SHADOW_SHORTEN),
                    irradiance: self.radiance * solid_angle,
                    pdf: 1.0 / solid_angle,
                })
            }
            AreaShape::Triangles { area, .. } => {
                let (y, normal) = self.point_on(u);
                let to = y - p;
                let d2 = to.length_squared();
                if d2 <= 0.0 {
                    return None;
                }
                let d = d2.sqrt();
                let wi = to / d;
                let le = self.radiance_toward(normal, -wi);
                let cos = normal.dot(wi).abs();
                if le == Vec3::ZERO || cos <= 0.0 {
                    return None;
                }
                let pdf = d2 / (cos * area);
                Some(LightSample {
                    wi,
                    distance: d * (1.0 - SHADOW_SHORTEN),
                    irradiance: le / pdf,
                    pdf,
                })
            }
        }
    }

    /// The solid-angle density with which [`AreaLight::sample`] from `p` picks the
    /// point `y` of normal `n` on the light.
    #[inline]
    pub fn pdf(&self, p: Vec3, y: Vec3, n: Vec3) -> f32 {
        match &self.shape {
            AreaShape::Sphere { center, radius } => {
                let d2 = (*center - p).length_squared();
                let r2 = radius * radius;
                if d2 <= r2 {
                    return 0.0;
                }
                let cos_max = (1.0 - r2 / d2).max(0.0).sqrt();
                1.0 / (2.0 * PI * (1.0 - cos_max))
            }
            AreaShape::Triangles { area, .. } => {
                let to = y - p;
                let d2 = to.length_squared();
                let cos = n.dot(to).abs() / d2.sqrt();
                if cos <= 0.0 {
                    0.0
                } else {
                    d2 / (cos * area)
                }
            }
        }
    }

    /// `k` point lights on the light for the two-pass and P1 methods: stratified points
    /// of equal area, each emitting radiance x its area x |cos| about its normal.
    pub fn patches(&self, k: usize) -> Vec<PatchLight> {
        let k = k.max(1);
        let a = self.area() / k as f32;
        (0..k)
            .map(|i| {
                let u = [
                    ((i as f32 + 0.5) / k as f32),
                    (i as f32 * super::GOLDEN).fract(),
                ];
                let (position, normal) = self.point_on(u);
                PatchLight {
                    position: position + normal * 1e-4,
                    normal,
                    intensity: self.radiance * a,
                    two_sided: self.two_sided,
                }
            })
            .collect()
    }

    /// A point of the light uniform in area and its normal.
    #[inline]
    fn point_on(&self, u: [f32; 2]) -> (Vec3, Vec3) {
        match &self.shape {
            AreaShape::Sphere { center, radius } => {
                let z = 1.0 - 2.0 * u[0];
                let r = (1.0 - z * z).max(0.0).sqrt();
                let phi = 2.0 * PI * u[1];
                let n = Vec3::new(r * phi.cos(), r * phi.sin(), z);
                (*center + n * *radius, n)
            }
            AreaShape::Triangles {
                triangles, by_area, ..
            } => {
                let (v, _, i) = by_area.sample(u[0]);
                // Reuse the choice's position within its piece as a fresh number.
                let n = by_area.len() as f32;
                let u0 = (v * n - i as f32).clamp(0.0, 1.0);
                let t = &triangles[i];
                let (b0, b1) = uniform_triangle([u0, u[1]]);
                let normal = (t[1] - t[0]).cross(t[2] - t[0]).normalize();
                (t[0] * b0 + t[1] * b1 + t[2] * (1.0 - b0 - b1), normal)
            }
        }
    }
}

/// A point of an area light for the two-pass and P1 methods: intensity
/// `intensity |cos theta|` toward directions at theta from its normal (one side only
/// unless two-sided).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PatchLight {
    /// Position (world).
    pub position: Vec3,
    /// Unit normal.
    pub normal: Vec3,
    /// Radiance times the patch's area, RGB.
    pub intensity: Rgb,
    /// Whether both sides emit.
    pub two_sided: bool,
}

impl PatchLight {
    /// The fraction of `intensity` sent toward the unit direction `w`.
    #[inline]
    pub fn cosine(&self, w: Vec3) -> f32 {
        let c = self.normal.dot(w);
        if self.two_sided {
            c.abs()
        } else {
            c.max(0.0)
        }
    }
}

#[inline]
fn triangle_area(t: &[Vec3; 3]) -> f32 {
    0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length()
}

/// Barycentric coordinates (b0, b1) of a point uniform on a triangle (pbrt-v4's
/// `SampleUniformTriangle`).
#[inline]
fn uniform_triangle(u: [f32; 2]) -> (f32, f32) {
    let (b0, b1) = if u[0] < u[1] {
        let b0 = u[0] / 2.0;
        (b0, u[1] - b0)
    } else {
        let b1 = u[1] / 2.0;
        (u[0] - b1, b1)
    };
    (b0, b1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Irradiance at the origin on a surface of normal +z, from the light's own
    /// samples (stratified).
    fn irradiance(light: &AreaLight) -> f64 {
        let n = 400;
        let mut e = 0.0f64;
        for i in 0..n {
            for j in 0..n {
                let u = [(i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32];
                if let Some(s) = light.sample(Vec3::ZERO, u) {
                    e += (s.irradiance.x * s.wi.z.max(0.0)) as f64;
                }
            }
        }
        e / (n * n) as f64
    }

    #[test]
    fn a_sphere_light_gives_pi_l_r2_over_d2() {
        // A sphere wholly above the horizon: E = pi L (R / d)^2.
        let (r, d) = (0.5f32, 2.0f32);
        let l = AreaLight::sphere(Vec3::new(0.0, 0.0, d), r, Vec3::ONE, 0);
        let want = std::f64::consts::PI * (r as f64 / d as f64).powi(2);
        let got = irradiance(&l);
        assert!((got - want).abs() < 1e-3 * want, "{got} vs {want}");
        // Off-axis at 60 degrees: E falls as cos.
        let off = AreaLight::sphere(Vec3::new(d * 0.866, 0.0, d * 0.5), r, Vec3::ONE, 0);
        let got = irradiance(&off);
        assert!(
            (got - 0.5 * want).abs() < 2e-3 * want,
            "{got} vs {}",
            0.5 * want
        );
    }

    /// Irradiance under the corner of a parallel rectangle a x b at height h
    /// (the form factor of a differential area to a parallel rectangle).
    fn corner_irradiance(a: f64, b: f64, h: f64) -> f64 {
        let (x, y) = (a / h, b / h);
        let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
        0.5 * (x / sx * (y / sx).atan() + y / sy * (x / sy).atan())
    }

    #[test]
    fn a_rectangle_light_gives_the_form_factor_closed_form() {
        let (a, b, h) = (1.2f32, 0.6f32, 0.8f32);
        // Centred over the origin, facing down: four corner quadrants.
        let c = [
            Vec3::new(-a / 2.0, -b / 2.0, h),
            Vec3::new(a / 2.0, -b / 2.0, h),
            Vec3::new(a / 2.0, b / 2.0, h),
            Vec3::new(-a / 2.0, b / 2.0, h),
        ];
        let down = AreaLight::triangles(
            vec![[c[0], c[2], c[1]], [c[0], c[3], c[2]]],
            Vec3::ONE,
            false,
            0,
        )
        .unwrap();
        let want = 4.0 * corner_irradiance(a as f64 / 2.0, b as f64 / 2.0, h as f64);
        let got = irradiance(&down);
        assert!((got - want).abs() < 2e-3 * want, "{got} vs {want}");
        // Facing up, it lights nothing below it, unless two-sided.
        let up = AreaLight::triangles(
            vec![[c[0], c[1], c[2]], [c[0], c[2], c[3]]],
            Vec3::ONE,
            false,
            0,
        )
        .unwrap();
        assert_eq!(irradiance(&up), 0.0);
        let both = AreaLight {
            two_sided: true,
            ..up
        };
        assert!((irradiance(&both) - want).abs() < 2e-3 * want);
        // The patches of the two-pass method carry the light's power.
        let patches = down.patches(16);
        let power: f32 = patches.iter().map(|p| p.intensity.x).sum();
        assert!((power - a * b).abs() < 1e-5);
        assert!(patches.iter().all(|p| (p.normal + Vec3::Z).length() < 1e-5));
    }

    #[test]
    fn sampled_densities_match_pdf() {
        let l = AreaLight::triangles(
            vec![[
                Vec3::new(0.0, 0.0, 1.0),
                Vec3::new(1.0, 0.0, 2.0),
                Vec3::new(0.0, 1.0, 1.5),
            ]],
            Vec3::ONE,
            true,
            0,
        )
        .unwrap();
        let p = Vec3::new(0.2, -0.3, 0.0);
        for k in 0..50 {
            let u = [(k as f32 + 0.5) / 50.0, (k as f32 * 0.618).fract()];
            let s = l.sample(p, u).unwrap();
            let y = p + s.wi * s.distance / (1.0 - SHADOW_SHORTEN);
            let n = Vec3::new(1.0, 0.0, 1.0)
                .cross(Vec3::new(0.0, 1.0, 0.5))
                .normalize();
            assert!(
                (l.pdf(p, y, n) - s.pdf).abs() < 1e-3 * s.pdf,
                "{} vs {}",
                l.pdf(p, y, n),
                s.pdf
            );
        }
    }
}
