//! Motion blur of moving media: a medium with a velocity (scene units per frame) moves
//! while the camera's shutter is open, and the pixel is the average of the radiance
//! over the shutter interval, as a film exposed for that time records it.
//!
//! The shutter is cut into [`SHUTTER_SLICES`] equal slices (fewer samples per pixel:
//! one slice per sample). Each slice is rendered as a still scene by any integrator:
//! the media and the camera where they are at one time drawn uniformly within the
//! slice (stratified sampling of time, so the average over seeds is the time
//! integral; a camera that follows a medium sees it sharp), with its share of the
//! samples per pixel. The image is the samples' mean: each slice's film weighted by its
//! samples.

use crate::integrator::RenderStats;
use crate::{Film, RenderSettings, Scene};
use glam::Vec3;
use rand::Rng as _;
use voltrace_core::rng::stream;
use voltrace_media::Medium;

/// The slices of the shutter a frame with moving media is rendered in (at most one a
/// sample per pixel).
pub const SHUTTER_SLICES: usize = 16;

/// One slice of the shutter: the still scene and its settings.
pub(crate) struct Slice {
    pub(crate) scene: Scene,
    pub(crate) settings: RenderSettings,
}

/// Whether `scene` has media that move while its shutter is open.
pub(crate) fn media_move(scene: &Scene) -> bool {
    let [open, close] = scene.camera.shutter();
    close > open && scene.media.iter().any(|m| m.velocity() != Vec3::ZERO)
}

/// How many slices `scene`'s shutter is rendered in (`None` when no medium moves over
/// it): [`SHUTTER_SLICES`], or `spp` when that is fewer.
pub(crate) fn slice_count(scene: &Scene, settings: &RenderSettings) -> Option<usize> {
    media_move(scene).then(|| SHUTTER_SLICES.min(settings.spp.max(1)))
}

/// Slice `k` of `n` of `scene`'s shutter: it covers the fraction `[k / n, (k + 1) / n]`
/// of the shutter and takes `spp / n` of the samples (the first `spp % n` one more);
/// its media and camera stand still where they are at a time drawn uniformly in the
/// slice, its seed is its own stream. Built one at a time: it holds a copy of the scene's
/// surfaces.
pub(crate) fn slice(scene: &Scene, settings: &RenderSettings, k: usize, n: usize) -> Slice {
    let mut rng = stream(settings.seed, &[k as u64, 0x5107_7e12]);
    // The time, as a fraction of the shutter and in frames from the frame's own.
    let u = (k as f32 + rng.gen::<f32>()) / n as f32;
    let [open, close] = scene.camera.shutter();
    let t = open + (close - open) * u;
    let media = scene
        .media
        .iter()
        .map(|m| match m {
            Medium::Grid(g) if g.velocity() != Vec3::ZERO => {
                let g = g.clone().at_time(g.time() + t);
                Medium::Grid(g.with_velocity(Vec3::ZERO).expect("zero is finite"))
            }
            other => other.clone(),
        })
        .collect();
    let mut slice_settings = *settings;
    slice_settings.spp = settings.spp / n + usize::from(k < settings.spp % n);
    slice_settings.seed = rand::RngCore::next_u64(&mut rng);
    Slice {
        scene: Scene {
            media,
            lights: scene.lights.clone(),
            camera: scene.camera.during(u, u),
            background: scene.background,
            surfaces: scene.surfaces.clone(),
        },
        settings: slice_settings,
    }
}

/// Accumulates the slices' films into the frame's: their samples' mean and its
/// variance, and the counters summed.
#[derive(Default)]
pub(crate) struct Exposure {
    film: Option<Film>,
    samples: usize,
    stats: RenderStats,
}

impl Exposure {
    /// Adds a slice's film of `samples` samples per pixel.
    pub(crate) fn add(&mut self, film: Film, stats: RenderStats, samples: usize) {
        self.stats += stats;
        let Some(acc) = &mut self.film else {
            self.film = Some(film);
            self.samples = samples;
            return;
        };
        let total = self.samples + samples;
        if samples == 0 {
            return;
        }
        // Running weighted means: the old frame has `self.samples`, the slice `samples`.
        let (wa, wb) = (
            self.samples as f32 / total as f32,
            samples as f32 / total as f32,
        );
        self.samples = total;
        for (a, b) in acc.rgb.iter_mut().zip(&film.rgb) {
            *a = *a * wa + *b * wb;
        }
        for (a, b) in acc.alpha.iter_mut().zip(&film.alpha) {
            *a = *a * wa + *b * wb;
        }
        acc.variance = match (acc.variance.take(), &film.variance) {
            (Some(mut va), Some(vb)) => {
                for (a, b) in va.iter_mut().zip(vb) {
                    *a = *a * (wa * wa) + *b * (wb * wb);
                }
                Some(va)
            }
            _ => None,
        };
    }

    /// The frame's film and counters (`None` if no slice was added); `interrupted`:
    /// the render stopped before the last slice.
    pub(crate) fn finish(mut self, interrupted: bool) -> Option<(Film, RenderStats)> {
        self.stats.interrupted |= interrupted;
        self.film.map(|f| (f, self.stats))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn film(value: f32, variance: f32) -> Film {
        Film {
            width: 1,
            height: 1,
            rgb: vec![Vec3::splat(value)],
            alpha: vec![value],
            variance: Some(vec![Vec3::splat(variance)]),
            layers: Vec::new(),
        }
    }

    /// Slices of 1 and 3 samples: the mean of the 4 samples, the variance of that mean
    /// from the slices' (w_a^2 var_a + w_b^2 var_b), the counters summed.
    #[test]
    fn slices_combine_into_the_mean_of_their_samples() {
        let stats = |n| RenderStats {
            rays: 10,
            samples_done: n,
            ..Default::default()
        };
        let mut e = Exposure::default();
        e.add(film(1.0, 0.4), stats(1), 1);
        e.add(film(3.0, 0.8), stats(3), 3);
        let (f, s) = e.finish(false).unwrap();
        assert!((f.rgb[0].x - 2.5).abs() < 1e-6 && (f.alpha[0] - 2.5).abs() < 1e-6);
        let want = 0.25f32.powi(2) * 0.4 + 0.75f32.powi(2) * 0.8;
        assert!((f.variance.unwrap()[0].x - want).abs() < 1e-6);
        assert_eq!((s.rays, s.samples_done, s.interrupted), (20, 4, false));
        // A first slice stopped before any sample still gives a film; a stop is kept.
        let mut e = Exposure::default();
        e.add(film(0.0, 0.0), stats(0), 0);
        e.add(film(2.0, 0.1), stats(2), 2);
        let (f, s) = e.finish(true).unwrap();
        assert!((f.rgb[0].x - 2.0).abs() < 1e-6 && s.interrupted);
    }
}
