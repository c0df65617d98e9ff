//! Lights (paper §3.2: "several lights placed anywhere, even inside the density"), and
//! the lights of the open sky (docs/THEORY.md §11).
//!
//! ```toml
//! [[light]]
//! type = "directional"          # the sun
//! direction = [1.0, -0.5, 1.0]  # toward the light (normalised on load)
//! irradiance = 3.0              # on a surface facing the light
//! angle = 0.53                  # angular diameter in degrees (soft shadows); default 0
//!
//! [[light]]
//! type = "point"
//! position = [0.5, 0.5, 0.25]
//! intensity = 0.2               # radiant intensity (per steradian); irradiance I / r^2
//!
//! [[light]]
//! type = "spot"                 # a point light in a cone (pbrt-v4's spot)
//! position = [0, 0, 2]
//! to = [0, 0, 0]
//! angle = 30                    # cone half-angle, degrees
//!
//! [[light]]
//! type = "sky"                  # uniform radiance from every direction
//! radiance = [0.2, 0.35, 0.6]
//! upper_hemisphere = true       # black below the horizon (up = [0, 0, 1])
//!
//! [[light]]
//! type = "envmap"               # lat-long HDR image, importance sampled
//! file = "sky.exr"
//! ```
//!
//! Every light is sampled with [`Light::sample_li`]; the sky and the environment map
//! ([`Light::is_environment`]) are also what rays that leave the scene see
//! ([`Light::escaped_radiance`]), which the path tracer weighs against its own
//! directions by multiple importance sampling. The two-pass and P1 methods see an
//! environment as a set of directional lights ([`Light::directions`]).

mod area;
mod bilinear;
mod envmap;
mod sky;
mod spot;
mod sun_sky;

pub use area::{AreaLight, AreaShape, PatchLight};
pub use envmap::{Envmap, EnvmapError};
pub use sky::UniformSky;
pub use spot::SpotLight;
pub use sun_sky::{SunSky, SunSkyError};

use glam::Vec3;
use std::f32::consts::PI;
use std::sync::Arc;
use voltrace_core::Rgb;

/// A light infinitely far away: the sun, a delta direction or a small disk.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalLight {
    /// Unit direction from the scene toward the light (the disk's centre).
    pub direction: Vec3,
    /// Irradiance on a surface facing the light, RGB.
    pub irradiance: Rgb,
    /// Cosine of the disk's angular radius: 1 for a delta direction (hard shadows),
    /// below 1 for a disk of uniform radiance (soft shadows).
    pub cos_half_angle: f32,
}

impl DirectionalLight {
    /// How the phase function sees a disk: the mean cosine of its directions about
    /// the centre, (1 + cos alpha) / 2, for [`PhaseFunction::spread`]
    /// (voltrace_core); `None` for a delta direction or a disk under 2.6 degrees across,
    /// where the phase function is taken as it is.
    #[inline]
    pub fn phase_spread(&self) -> Option<f32> {
        let s = 0.5 * (1.0 + self.cos_half_angle);
        (s < MIN_SPREAD).then_some(s)
    }
}

/// Disks narrower than this mean cosine (2.6 degrees across) scatter with the phase
/// function itself.
const MIN_SPREAD: f32 = 0.999_87;

/// An isotropic point light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    /// Position (world).
    pub position: Vec3,
    /// Radiant intensity, RGB (power per steradian).
    pub intensity: Rgb,
}

/// The closed set of lights.
#[derive(Clone, Debug, PartialEq)]
pub enum Light {
    /// The sun.
    Directional(DirectionalLight),
    /// A point light.
    Point(PointLight),
    /// A point light in a cone.
    Spot(SpotLight),
    /// Uniform radiance from the whole sphere or the upper hemisphere.
    Sky(UniformSky),
    /// A lat-long environment map.
    Envmap(Arc<Envmap>),
    /// An emissive surface.
    Area(Arc<AreaLight>),
    /// A point of an area light, emitting about its normal (what the two-pass and P1
    /// methods see of an area light).
    Patch(PatchLight),
}

/// Light arriving at a point, before any attenuation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    /// Unit direction from the point toward the light.
    pub wi: Vec3,
    /// Distance to the light (infinite for the sun and the sky).
    pub distance: f32,
    /// The estimate's weight before attenuation: the irradiance normal to `wi` for a
    /// delta light, radiance / `pdf` for the others.
    pub irradiance: Rgb,
    /// Solid-angle density of `wi`; 0 for a delta light.
    pub pdf: f32,
}

/// Point lights closer than this are treated as at this distance (avoids 1/0).
const MIN_DISTANCE: f32 = 1e-4;

impl Light {
    /// The light reaching `p` if nothing were in the way, for the lights that arrive
    /// from one direction: delta lights, and the centre of a sun disk with its whole
    /// irradiance. The sky, environment maps and area lights arrive from many
    /// directions: they give nothing here (see [`Light::directions`]).
    #[inline]
    pub fn sample(&self, p: Vec3) -> LightSample {
        match self {
            Light::Directional(l) => LightSample {
                wi: l.direction,
                distance: f32::INFINITY,
                irradiance: l.irradiance,
                pdf: 0.0,
            },
            Light::Point(l) => point_sample(l.position, l.intensity, p),
            Light::Spot(l) => {
                let s = point_sample(l.position, l.intensity, p);
                LightSample {
                    irradiance: s.irradiance * l.falloff(-s.wi),
                    ..s
                }
            }
            Light::Patch(l) => {
                let s = point_sample(l.position, l.intensity, p);
                LightSample {
                    irradiance: s.irradiance * l.cosine(-s.wi),
                    ..s
                }
            }
            Light::Sky(_) | Light::Envmap(_) | Light::Area(_) => LightSample {
                wi: Vec3::Z,
                distance: f32::INFINITY,
                irradiance: Vec3::ZERO,
                pdf: 0.0,
            },
        }
    }

    /// A sample of the light arriving at `p` from two uniform numbers in [0, 1): for
    /// delta lights [`Light::sample`] (`pdf` 0); for the others a direction drawn from
    /// their own density and the radiance over it. `None` where the light sends nothing.
    #[inline]
    pub fn sample_li(&self, p: Vec3, u: [f32; 2]) -> Option<LightSample> {
        let s = match self {
            Light::Directional(l) if l.cos_half_angle < 1.0 => {
                let wi = sample_cone(l.direction, l.cos_half_angle, u);
                let solid_angle = 2.0 * PI * (1.0 - l.cos_half_angle);
                LightSample {
                    wi,
                    distance: f32::INFINITY,
                    irradiance: disk_radiance(l) * solid_angle,
                    pdf: 1.0 / solid_angle,
                }
            }
            Light::Sky(sky) => sky.sample(u)?,
            Light::Envmap(map) => map.sample(u)?,
            Light::Area(area) => area.sample(p, u)?,
            _ => self.sample(p),
        };
        (s.irradiance.max_element() > 0.0).then_some(s)
    }

    /// Whether the light is a delta in position or direction (only next-event
    /// estimation reaches it).
    #[inline]
    pub fn is_delta(&self) -> bool {
        match self {
            Light::Directional(l) => l.cos_half_angle >= 1.0,
            Light::Point(_) | Light::Spot(_) | Light::Patch(_) => true,
            Light::Sky(_) | Light::Envmap(_) | Light::Area(_) => false,
        }
    }

    /// Whether rays that leave the scene see this light (the sky and environment
    /// maps). The sun's disk is reached by next-event estimation only.
    #[inline]
    pub fn is_environment(&self) -> bool {
        matches!(self, Light::Sky(_) | Light::Envmap(_))
    }

    /// Whether rays of a path can reach this light by themselves (an environment or an
    /// emissive surface), so that light sampling is weighed against them.
    #[inline]
    pub fn is_reachable(&self) -> bool {
        matches!(self, Light::Sky(_) | Light::Envmap(_) | Light::Area(_))
    }

    /// Radiance seen along the direction `d` by a ray that leaves the scene.
    #[inline]
    pub fn escaped_radiance(&self, d: Vec3) -> Rgb {
        match self {
            Light::Sky(sky) => sky.radiance(d),
            Light::Envmap(map) => map.radiance(d),
            _ => Vec3::ZERO,
        }
    }

    /// The density with which [`Light::sample_li`] picks the direction `d` (for an
    /// environment; 0 for the others).
    #[inline]
    pub fn pdf_li(&self, d: Vec3) -> f32 {
        match self {
            Light::Sky(sky) => sky.pdf(d),
            Light::Envmap(map) => map.pdf(d),
            _ => 0.0,
        }
    }

    /// The light as `k` directional lights for the two-pass and P1 methods: an
    /// environment becomes `k` directions from a Fibonacci lattice on the unit square
    /// carried through its own sampling density (so a bright sun blob gets its share),
    /// each of irradiance radiance / (pdf k) (the midpoint rule of the sphere's
    /// integral) and each a disk wide enough to cover the gaps between the directions:
    /// of mean cosine 0.05^(1 / sqrt(n)), n = 4 pi / Omega the number of such cells of
    /// its solid angle Omega = 1 / (pdf k) in the sphere, so that the phase function
    /// seen through it ([`DirectionalLight::phase_spread`]) damps the harmonics the
    /// directions cannot resolve (degree sqrt(n) and up) 20-fold: under a uniform sky
    /// the directions' in-scattered light at HG g = 0.85 is then within 6% of the sky's
    /// at 8 directions and 2.4% at 64, against a factor of 3 with the bare phase
    /// function. Directions of under 0.01 sr (a bright blob's) stay deltas. An area
    /// light becomes `area_points` point lights on it ([`AreaLight::patches`]). Any
    /// other light is returned as it is.
    pub fn directions(&self, k: usize, area_points: usize) -> Vec<Light> {
        if let Light::Area(area) = self {
            return area
                .patches(area_points)
                .into_iter()
                .map(Light::Patch)
                .collect();
        }
        if !self.is_environment() {
            return vec![self.clone()];
        }
        let k = k.max(1);
        (0..k)
            .filter_map(|i| {
                let u = [
                    (i as f32 * GOLDEN).fract(),
                    ((i as f32 + 0.5) / k as f32).min(ONE_MINUS_EPSILON),
                ];
                let s = match self {
                    Light::Sky(sky) => sky.sample(u),
                    // Shifted by half a point in u: u = 0 (i = 0) would land where a
                    // bilinear map's density begins beside black texels, at 0, and the
                    // direction would be lost with its share of the light.
                    Light::Envmap(map) => {
                        map.sample_uncompensated([((i as f32 + 0.5) * GOLDEN).fract(), u[1]])
                    }
                    _ => None,
                }?;
                let cells = 4.0 * PI * s.pdf * k as f32;
                // Cells under 0.01 sr resolve any phase function's peak: directions.
                let spread = if cells > 4.0 * PI / SMALL_CELL {
                    1.0
                } else {
                    0.05f32.powf(1.0 / cells.max(1.0).sqrt())
                };
                (s.irradiance.max_element() > 0.0).then(|| {
                    Light::Directional(DirectionalLight {
                        direction: s.wi,
                        irradiance: s.irradiance / k as f32,
                        cos_half_angle: 2.0 * spread - 1.0,
                    })
                })
            })
            .collect()
    }
}

/// Sky directions standing for less than this solid angle (sr) are delta directions.
const SMALL_CELL: f32 = 0.01;

/// The golden ratio's fractional part: the second coordinate of the Fibonacci lattice.
pub(crate) const GOLDEN: f32 = 0.618_034;

/// The largest f32 below 1.
pub(crate) const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// Radiance of a sun disk, from its irradiance on a surface facing it:
/// E = L pi sin^2(alpha).
#[inline]
fn disk_radiance(l: &DirectionalLight) -> Rgb {
    let sin2 = 1.0 - l.cos_half_angle * l.cos_half_angle;
    l.irradiance / (PI * sin2.max(1e-12))
}

#[inline]
fn point_sample(position: Vec3, intensity: Rgb, p: Vec3) -> LightSample {
    let to = position - p;
    let r2 = to.length_squared().max(MIN_DISTANCE * MIN_DISTANCE);
    let r = r2.sqrt();
    LightSample {
        wi: to / r,
        distance: r,
        irradiance: intensity / r2,
        pdf: 0.0,
    }
}

/// A direction uniform in the cone of half-angle acos(cos_max) around the unit `axis`.
#[inline]
pub(crate) fn sample_cone(axis: Vec3, cos_max: f32, u: [f32; 2]) -> Vec3 {
    let cos_theta = 1.0 - u[0] * (1.0 - cos_max);
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let phi = 2.0 * PI * u[1];
    let (e1, e2) = axis.any_orthonormal_pair();
    (e1 * (sin_theta * phi.cos()) + e2 * (sin_theta * phi.sin()) + axis * cos_theta).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_light_falls_off_as_inverse_square() {
        let l = Light::Point(PointLight {
            position: Vec3::ZERO,
            intensity: Vec3::ONE,
        });
        let a = l.sample(Vec3::new(2.0, 0.0, 0.0));
        assert!((a.irradiance.x - 0.25).abs() < 1e-6);
        assert!((a.wi - Vec3::NEG_X).length() < 1e-6 && (a.distance - 2.0).abs() < 1e-6);
        assert!(l.sample(Vec3::ZERO).irradiance.x.is_finite());
    }

    #[test]
    fn a_sun_disk_gives_its_irradiance_to_a_surface_facing_it() {
        // E = integral of L cos over the disk, estimated from the light's own samples.
        for degrees in [0.53f32, 10.0, 60.0] {
            let sun = DirectionalLight {
                direction: Vec3::new(0.0, 0.6, 0.8),
                irradiance: Vec3::splat(3.0),
                cos_half_angle: (degrees.to_radians() / 2.0).cos(),
            };
            let l = Light::Directional(sun);
            let n = 256;
            let mut e = 0.0f64;
            for i in 0..n {
                for j in 0..n {
                    let u = [(i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32];
                    let s = l.sample_li(Vec3::ZERO, u).unwrap();
                    assert!(s.wi.dot(sun.direction) >= sun.cos_half_angle - 1e-5);
                    e += (s.irradiance.x * s.wi.dot(sun.direction)) as f64;
                }
            }
            let e = e / (n * n) as f64;
            assert!((e - 3.0).abs() < 3e-3, "{degrees} degrees: E = {e}");
        }
    }

    #[test]
    fn environment_directions_keep_the_fluence() {
        let sky = Light::Sky(UniformSky::new(Vec3::splat(0.5), None));
        for k in [1, 7, 64] {
            let dirs = sky.directions(k, 1);
            let fluence: f32 = dirs
                .iter()
                .map(|l| match l {
                    Light::Directional(d) => d.irradiance.x,
                    _ => unreachable!(),
                })
                .sum();
            assert!((fluence - 0.5 * 4.0 * PI).abs() < 1e-4, "{k}: {fluence}");
        }
        let sun = Light::Point(PointLight {
            position: Vec3::ZERO,
            intensity: Vec3::ONE,
        });
        assert_eq!(sun.directions(16, 16), vec![sun]);
        // A map of one bright texel among black ones: every direction finds it.
        let (w, h) = (64, 32);
        let mut rgb = vec![0.0f32; w * h * 3];
        rgb[(9 * w + 40) * 3..][..3].copy_from_slice(&[100.0; 3]);
        let map = Envmap::new(w, h, &rgb, 1.0, glam::Quat::from_rotation_x(0.5)).unwrap();
        let exact = 100.0 * envmap::texel_solid_angles(w, h)[9] as f32;
        for k in [1, 8, 64] {
            let dirs = Light::Envmap(Arc::new(map.clone())).directions(k, 1);
            assert_eq!(dirs.len(), k);
            let fluence: f32 = dirs
                .iter()
                .map(|l| match l {
                    Light::Directional(d) => d.irradiance.x,
                    _ => unreachable!(),
                })
                .sum();
            // One direction's weight is sin(theta) over its band's mean, within 4% of 1
            // for this band; more directions average it out.
            let tolerance = if k == 1 { 0.04 } else { 0.005 };
            assert!(
                (fluence / exact - 1.0).abs() < tolerance,
                "{k}: {fluence} vs {exact}"
            );
        }
    }
}
