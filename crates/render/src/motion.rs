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
        let s = &mut self.stats;
        let t = stats;
        s.rays += t.rays;
        s.density_lookups += t.density_lookups;
        s.scattering_events += t.scattering_events;
        s.shadow_rays += t.shadow_rays;
        s.shadow_density_lookups += t.shadow_density_lookups;
        s.truncated_walks += t.truncated_walks;
        s.depth_capped_paths += t.depth_capped_paths;
        s.light_lookups += t.light_lookups;
        s.light_pass_seconds += t.light_pass_seconds;
        s.eye_pass_seconds += t.eye_pass_seconds;
        s.solve_seconds += t.solve_seconds;
        s.light_grid_coarsened = s.light_grid_coarsened.max(t.light_grid_coarsened);
        s.p1_dims = t.p1_dims.or(s.p1_dims);
        s.solver = t.solver.or(s.solver);
        s.fast_march |= t.fast_march;
        s.samples_done += t.samples_done;
        s.interrupted |= t.interrupted;
        let total = self.samples + samples;
        if total == 0 {
            return;
        }
        // Running weighted means: the old frame has `self.samples`, the slice `samples`.
        let (wa, wb) = (
            self.samples as f32 / total as f32,
            samples as f32 / total as f32,
        );
        self.samples = total;
        let Some(acc) = &mut self.film else {
            self.film = Some(film);
            return;
        };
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

    /// The frame's film and counters (`None` if no slice was added).
    pub(crate) fn finish(self) -> Option<(Film, RenderStats)> {
        self.film.map(|f| (f, self.stats))
    }
}
