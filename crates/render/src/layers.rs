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

use crate::integrator::step_length;
use crate::march::{analytic_optical_depth, march, nonempty_runs, MarchSamples, Media, Samples};
use crate::{Film, Integrator, PathTracer, RenderError, RenderSettings, Scene, SingleScatter};
use rayon::prelude::*;
use voltrace_core::{Ray, Rgb};
use voltrace_media::Medium;

/// The layer names [`add_layers`] knows.
pub const LAYER_NAMES: [&str; 3] = ["depth", "transmittance", "scattering"];

/// The closed set of layers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Layer {
    Depth,
    Transmittance,
    Scattering,
}

impl Layer {
    /// The layer of a name in [`LAYER_NAMES`]; an unknown name is an error listing them.
    fn from_name(name: &str) -> Result<Self, RenderError> {
        match name {
            "depth" => Ok(Layer::Depth),
            "transmittance" => Ok(Layer::Transmittance),
            "scattering" => Ok(Layer::Scattering),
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
                let x = x0 + i;
                let ray = scene.camera.ray((x as f32 + 0.5) / w, (y as f32 + 0.5) / h);
                let surface = scene.surfaces.geometry.intersect(&ray, f32::INFINITY);
                let t_end = surface.map_or(f32::INFINITY, |s| s.t);
                nonempty_runs(&scene.media, Media::All, &ray, 0.0, t_end, &mut runs);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_layer_names_the_known_ones() {
        let e = Layer::from_name("normals").unwrap_err().to_string();
        assert_eq!(
            e,
            "layers: \"normals\": expected \"depth\", \"transmittance\", \"scattering\""
        );
        for name in LAYER_NAMES {
            assert!(Layer::from_name(name).is_ok());
        }
    }
}
