//! Optional film layers (written as OpenEXR layers), computed after a render for any
//! integrator (docs/THEORY.md §4.5):
//!
//! - `"depth"`: channel `Z`, the expected distance along the pixel's centre ray to the
//!   first interaction, a collision in a medium (scattering or absorption, with
//!   probability density sigma_t T(t)) or the first surface, given that there is one;
//!   `+inf` where the ray meets nothing (probability below 1e-4). It is the eye march
//!   ([`crate::march`]) with the source function J = t, at the render's step (analytic
//!   media exactly), so it is noise-free: `integral T sigma_t t dt` over the media,
//!   plus the surface's distance times the transmittance to it.
//! - `"transmittance"`: channel `transmittance.Y`, 1 - alpha.
//! - `"scattering"`: `single.R/G/B`, the image without multiply scattered light
//!   (background, emission, surfaces and light scattered once), and `multiple.R/G/B`,
//!   the rest: RGB = single + multiple. `single_scatter` renders single scattering
//!   only (multiple is 0); `path` renders the scene again with `max_depth = 1` (the
//!   same random streams, so each sample's first-bounce part is the same and the
//!   split is exact per sample); `p1` renders it again with `single_scatter` (the
//!   diffusion term is `multiple`).
//! - `"albedo"` and `"normal"`: `albedo.R/G/B` and `normal.X/Y/Z`, the guides of a
//!   denoiser (Intel Open Image Denoise): along the pixel's centre ray, the medium's
//!   single-scattering albedo and its density's surface normal (the unit vector down
//!   the extinction's gradient, -grad sigma_t / |grad sigma_t|), each averaged with the
//!   first-collision density sigma_t T(t), plus the first surface's (diffuse albedo,
//!   reflectance or tint; shading normal toward the ray) times the transmittance to
//!   it, the normal then made a unit vector (zero where the ray meets nothing).
//!   Noise-free, marched as `"depth"`.

use crate::integrator::step_length;
use crate::march::{analytic_optical_depth, march, nonempty_runs, MarchSamples, Media, Samples};
use crate::{Film, Integrator, PathTracer, RenderError, RenderSettings, Scene, SingleScatter};
use rayon::prelude::*;
use voltrace_core::{Ray, Rgb};
use voltrace_media::Medium;

/// The layer names [`add_layers`] knows.
pub const LAYER_NAMES: [&str; 5] = ["depth", "transmittance", "scattering", "albedo", "normal"];

/// The closed set of layers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Layer {
    Depth,
    Transmittance,
    Scattering,
    Albedo,
    Normal,
}

impl Layer {
    /// The layer of a name in [`LAYER_NAMES`]; an unknown name is an error listing them.
    fn from_name(name: &str) -> Result<Self, RenderError> {
        match name {
            "depth" => Ok(Layer::Depth),
            "transmittance" => Ok(Layer::Transmittance),
            "scattering" => Ok(Layer::Scattering),
            "albedo" => Ok(Layer::Albedo),
            "normal" => Ok(Layer::Normal),
            bad => Err(RenderError::Settings {
                key: "layers",
                message: format!(
                    "\"{bad}\": expected {}",
                    LAYER_NAMES.map(|n| format!("\"{n}\"")).join(", ")
                ),
            }),
        }
    }
}

/// Adds the layers `names` (of [`LAYER_NAMES`]) to `film`, which `integrator` rendered
/// from `scene` with `settings`; layers already present are replaced. An unknown name
/// is an error listing the known ones, and nothing is added.
///
/// - `"depth"`: channel `Z`, the expected distance along the pixel's centre ray to the
///   first collision in a medium or the first surface, given one (`+inf` otherwise),
///   marched without noise at the render's step for any integrator.
/// - `"transmittance"`: channel `transmittance.Y`, 1 - alpha.
/// - `"scattering"`: `single.R/G/B`, the image without multiply scattered light, and
///   `multiple.R/G/B`, the rest; `path` and `p1` render the scene a second time
///   (`max_depth = 1` on the same random streams, or `single_scatter`).
/// - `"albedo"`, `"normal"`: `albedo.R/G/B` and `normal.X/Y/Z`, a denoiser's guides
///   ([`guides`]).
pub fn add_layers(
    film: &mut Film,
    names: &[&str],
    integrator: &Integrator,
    scene: &Scene,
    settings: &RenderSettings,
) -> Result<(), RenderError> {
    let layers = names
        .iter()
        .map(|n| Layer::from_name(n))
        .collect::<Result<Vec<_>, _>>()?;
    let n = film.width * film.height;
    let add = |film: &mut Film, name: &str, values: Vec<f32>| {
        debug_assert_eq!(values.len(), n);
        film.layers.retain(|(k, _)| k != name);
        film.layers.push((name.to_owned(), values));
    };
    for layer in layers {
        match layer {
            Layer::Depth => add(film, "Z", first_event_depth(scene, settings)),
            Layer::Transmittance => {
                let t = film.alpha.iter().map(|a| 1.0 - a).collect();
                add(film, "transmittance.Y", t);
            }
            Layer::Albedo | Layer::Normal => {
                let (albedo, normal) = guides(scene, settings);
                let (values, names) = if layer == Layer::Albedo {
                    (albedo, ["albedo.R", "albedo.G", "albedo.B"])
                } else {
                    (normal, ["normal.X", "normal.Y", "normal.Z"])
                };
                for (c, name) in names.iter().enumerate() {
                    add(film, name, values.iter().map(|v| v[c]).collect());
                }
            }
            Layer::Scattering => {
                let single = single_scattering(film, integrator, scene, settings)?;
                for c in 0..3 {
                    let ch = ["R", "G", "B"][c];
                    add(
                        film,
                        &format!("single.{ch}"),
                        single.iter().map(|v| v[c]).collect(),
                    );
                    let multiple = film.rgb.iter().zip(&single).map(|(t, s)| t[c] - s[c]);
                    add(film, &format!("multiple.{ch}"), multiple.collect());
                }
            }
        }
    }
    Ok(())
}

/// The image without multiply scattered light: `film` itself where the integrator
/// renders single scattering only, else the scene rendered again that way.
fn single_scattering(
    film: &Film,
    integrator: &Integrator,
    scene: &Scene,
    settings: &RenderSettings,
) -> Result<Vec<Rgb>, RenderError> {
    Ok(match integrator {
        Integrator::SingleScatter(_) => film.rgb.clone(),
        Integrator::Path(p) if p.max_depth == Some(1) => film.rgb.clone(),
        Integrator::Path(p) => {
            let once = Integrator::Path(PathTracer {
                max_depth: Some(1),
                ..*p
            });
            once.render(scene, settings, &|_| {})?.rgb
        }
        Integrator::P1(_) => {
            Integrator::SingleScatter(SingleScatter)
                .render(scene, settings, &|_| {})?
                .rgb
        }
    })
}

/// Probability of meeting something below which a pixel's depth is `+inf`.
const MIN_HIT_PROBABILITY: f64 = 1e-4;

/// Transmittance below which the depth march stops.
const DEPTH_CUTOFF: f32 = 1e-7;

/// The depth march's samples: J = t, the grid media's extinction sampled and the
/// analytic media's optical depth exact over each step, as in the eye march.
struct DistanceSamples<'a> {
    media: &'a [Medium],
    ray: &'a Ray,
    analytic: bool,
}

impl MarchSamples<2, 1> for DistanceSamples<'_> {
    const EXACT_TAU: bool = true;

    #[inline]
    fn fill(&mut self, ts: &[f32], out: &mut Samples<2, 1>) {
        for (i, &t) in ts.iter().enumerate() {
            let p = self.ray.at(t);
            let (mut grid, mut total) = (0.0f32, 0.0f32);
            for m in self.media {
                let sigma_t = m.sigma_t(p);
                if m.as_grid().is_some() {
                    grid += sigma_t;
                }
                total += sigma_t;
            }
            out.sigma_t[i + 1] = grid;
            out.sigma_total[i + 1] = total;
            out.j[0][i + 1] = t;
        }
    }

    #[inline]
    fn exact_tau(&mut self, t0: f32, t1: f32) -> f32 {
        if self.analytic {
            analytic_optical_depth(self.media, self.ray, t0, t1)
        } else {
            0.0
        }
    }
}

/// The centre ray of pixel `[x, y]` of an image of `[w, h]` pixels, the first surface
/// it meets, and in `runs` the stretches of media before that surface.
fn centre_ray(
    scene: &Scene,
    [x, y]: [usize; 2],
    [w, h]: [f32; 2],
    runs: &mut Vec<(f32, f32)>,
) -> (Ray, Option<voltrace_geometry::SurfaceHit>) {
    let ray = scene.camera.ray((x as f32 + 0.5) / w, (y as f32 + 0.5) / h);
    let surface = scene.surfaces.geometry.intersect(&ray, f32::INFINITY);
    let t_end = surface.map_or(f32::INFINITY, |s| s.t);
    nonempty_runs(&scene.media, Media::All, &ray, 0.0, t_end, runs);
    (ray, surface)
}

/// The `"depth"` layer: per pixel of the film's window, the expected distance along
/// the pixel-centre ray to the first collision in a medium or the first surface,
/// given one occurs (`+inf` otherwise).
fn first_event_depth(scene: &Scene, settings: &RenderSettings) -> Vec<f32> {
    let [x0, y0, x1, y1] = settings.pixel_window();
    let (w, h) = (settings.width as f32, settings.height as f32);
    let step = step_length(scene, settings);
    let analytic = scene.media.iter().any(|m| m.as_analytic().is_some());
    let mut out = vec![0.0f32; (x1 - x0) * (y1 - y0)];
    out.par_chunks_mut((x1 - x0).max(1))
        .enumerate()
        .for_each(|(row, values)| {
            let y = y0 + row;
            let mut runs = Vec::new();
            for (i, value) in values.iter_mut().enumerate() {
                let (ray, surface) = centre_ray(scene, [x0 + i, y], [w, h], &mut runs);
                let mut samples = DistanceSamples {
                    media: &scene.media,
                    ray: &ray,
                    analytic,
                };
                let marched = march(&runs, |_, _| step, DEPTH_CUTOFF, &mut samples);
                let (tr, mut mean) = (marched.tr as f64, marched.l[0] as f64);
                let hit = match surface {
                    Some(s) => {
                        mean += tr * s.t as f64;
                        1.0
                    }
                    None => 1.0 - tr,
                };
                *value = if hit > MIN_HIT_PROBABILITY {
                    (mean / hit) as f32
                } else {
                    f32::INFINITY
                };
            }
        });
    out
}

/// The guide march's samples: J = (albedo RGB, unit normal XYZ) of the media at t,
/// each medium's weighted by its extinction.
struct GuideSamples<'a> {
    media: &'a [Medium],
    ray: &'a Ray,
    analytic: bool,
    /// The central-difference step of the gradient, scene units.
    h: f32,
}

impl GuideSamples<'_> {
    /// Albedo and unit normal (-grad sigma_t, zero where flat) at `p`, extinction-weighted
    /// over the media there, and the extinction.
    fn at(&self, p: voltrace_core::Vec3) -> ([f32; 6], f32, f32) {
        use voltrace_core::Vec3;
        let (mut j, mut grid, mut total) = ([0.0f32; 6], 0.0f32, 0.0f32);
        let mut grad = Vec3::ZERO;
        for m in self.media {
            let sigma_t = m.sigma_t(p);
            if sigma_t > 0.0 {
                let a = m.albedo_at(p);
                for c in 0..3 {
                    j[c] += sigma_t * a[c];
                }
            }
            // Central differences along each axis
            let d = |e: Vec3| m.sigma_t(p + e * self.h) - m.sigma_t(p - e * self.h);
            grad += Vec3::new(d(Vec3::X), d(Vec3::Y), d(Vec3::Z));
            if m.as_grid().is_some() {
                grid += sigma_t;
            }
            total += sigma_t;
        }
        if total > 0.0 {
            for v in &mut j[..3] {
                *v /= total;
            }
        }
        let n = -grad.normalize_or_zero();
        j[3..].copy_from_slice(&n.to_array());
        (j, grid, total)
    }
}

impl MarchSamples<2, 6> for GuideSamples<'_> {
    const EXACT_TAU: bool = true;

    #[inline]
    fn fill(&mut self, ts: &[f32], out: &mut Samples<2, 6>) {
        for (i, &t) in ts.iter().enumerate() {
            let (j, grid, total) = self.at(self.ray.at(t));
            out.sigma_t[i + 1] = grid;
            out.sigma_total[i + 1] = total;
            for (c, v) in j.iter().enumerate() {
                out.j[c][i + 1] = *v;
            }
        }
    }

    #[inline]
    fn exact_tau(&mut self, t0: f32, t1: f32) -> f32 {
        if self.analytic {
            analytic_optical_depth(self.media, self.ray, t0, t1)
        } else {
            0.0
        }
    }
}

/// The `"albedo"` and `"normal"` layers, per pixel of the film's window: along the
/// pixel-centre ray, the media's albedo and density normal averaged with the
/// first-collision density, plus the first surface's albedo and shading normal
/// (facing the ray) times the transmittance to it, the normal made a unit vector; zero
/// where the ray meets nothing.
pub fn guides(scene: &Scene, settings: &RenderSettings) -> (Vec<Rgb>, Vec<Rgb>) {
    let [x0, y0, x1, y1] = settings.pixel_window();
    let (w, h) = (settings.width as f32, settings.height as f32);
    let step = step_length(scene, settings);
    let analytic = scene.media.iter().any(|m| m.as_analytic().is_some());
    let n = (x1 - x0) * (y1 - y0);
    let mut albedo = vec![Rgb::ZERO; n];
    let mut normal = vec![Rgb::ZERO; n];
    albedo
        .par_chunks_mut((x1 - x0).max(1))
        .zip(normal.par_chunks_mut((x1 - x0).max(1)))
        .enumerate()
        .for_each(|(row, (albedos, normals))| {
            let y = y0 + row;
            let mut runs = Vec::new();
            for (i, (a, nrm)) in albedos.iter_mut().zip(normals.iter_mut()).enumerate() {
                let (ray, surface) = centre_ray(scene, [x0 + i, y], [w, h], &mut runs);
                let mut samples = GuideSamples {
                    media: &scene.media,
                    ray: &ray,
                    analytic,
                    h: 0.5 * step,
                };
                let marched = march(&runs, |_, _| step, DEPTH_CUTOFF, &mut samples);
                let l = marched.l;
                *a = Rgb::new(l[0], l[1], l[2]);
                *nrm = Rgb::new(l[3], l[4], l[5]);
                // The surface behind, seen through the media
                if let Some(s) = surface {
                    let colour = scene
                        .surfaces
                        .material_at(&s)
                        .map_or(Rgb::ONE, |m| m.colour());
                    let facing = if s.shading_n.dot(ray.d) > 0.0 {
                        -s.shading_n
                    } else {
                        s.shading_n
                    };
                    *a += marched.tr * colour;
                    *nrm += marched.tr * facing;
                }
                // A direction: the average's unit vector
                *nrm = nrm.normalize_or_zero();
            }
        });
    (albedo, normal)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_layer_names_the_known_ones() {
        let e = Layer::from_name("normals").unwrap_err().to_string();
        assert_eq!(
            e,
            "layers: \"normals\": expected \"depth\", \"transmittance\", \"scattering\", \
             \"albedo\", \"normal\""
        );
        for name in LAYER_NAMES {
            assert!(Layer::from_name(name).is_ok());
        }
    }

    /// A thick cube of constant density seen face-on: the albedo guide is the medium's
    /// albedo where the ray meets it and 0 beside it; the normal guide points back at
    /// the camera from the front face.
    #[test]
    fn guides_of_a_cube_are_its_albedo_and_front_normal() {
        use voltrace_core::{Bounds3, DenseGrid, PhaseFunction, Vec3};
        use voltrace_media::{Camera, GridMedium, Projection};
        let grid =
            DenseGrid::from_fn([8, 8, 8], Bounds3::new(Vec3::ZERO, Vec3::ONE), |_| 1.0).unwrap();
        let albedo = Vec3::new(0.8, 0.5, 0.2);
        let medium =
            GridMedium::new(grid.into(), 40.0, albedo, PhaseFunction::Isotropic, None).unwrap();
        let scene = Scene {
            media: vec![Medium::Grid(medium)],
            lights: Vec::new(),
            camera: Camera::new(
                Vec3::new(0.5, -3.0, 0.5),
                Vec3::splat(0.5),
                Vec3::Z,
                Projection::Orthographic { height: 2.0 },
                1.0,
            )
            .unwrap(),
            background: Rgb::ZERO,
            surfaces: Default::default(),
        };
        let settings = RenderSettings {
            width: 8,
            height: 8,
            ..RenderSettings::default()
        };
        let (a, n) = guides(&scene, &settings);
        // Pixel (4, 4) looks at the cube's centre; (0, 0) past its corner
        let centre = 4 * 8 + 4;
        assert!(
            (a[centre] - albedo).abs().max_element() < 1e-3,
            "{:?}",
            a[centre]
        );
        assert!((n[centre] - Vec3::NEG_Y).length() < 1e-2, "{:?}", n[centre]);
        assert_eq!((a[0], n[0]), (Rgb::ZERO, Rgb::ZERO));
    }
}
