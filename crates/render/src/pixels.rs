//! The pixel loop every integrator shares: rows in parallel, one random stream per pixel
//! keyed by (seed, x, y) so the image does not depend on threads, stratified sub-pixel
//! samples, and per-pixel mean, variance of the mean, and alpha.

use crate::{Film, RenderSettings};
use glam::Vec3;
use rand::Rng as _;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use voltrace_core::{rng, Ray, Rgb};
use voltrace_media::Camera;

/// Renders every pixel with `sample(ray, rng, scratch, counts) -> (radiance,
/// transmittance)`. `S` is per-row scratch space, `C` per-row counters summed at the
/// end. With `variance`, the film also holds the variance of each pixel's mean.
pub(crate) fn render_pixels<S: Default, C: Default + Send + std::ops::AddAssign>(
    camera: &Camera,
    settings: &RenderSettings,
    variance: bool,
    progress: &(dyn Fn(usize) + Sync),
    sample: impl Fn(&Ray, &mut rng::Rng, &mut S, &mut C) -> (Rgb, f32) + Sync,
) -> (Film, C) {
    let (w, h, spp) = (settings.width, settings.height, settings.spp);
    let mut rgb = vec![Vec3::ZERO; w * h];
    let mut alpha = vec![0.0f32; w * h];
    // The variance is always estimated (it is cheap) and kept only when asked for.
    let mut var = vec![Vec3::ZERO; w * h];
    let rows_done = AtomicUsize::new(0);
    let counts = rgb
        .par_chunks_mut(w)
        .zip(alpha.par_chunks_mut(w))
        .zip(var.par_chunks_mut(w))
        .enumerate()
        .map(|(y, ((row_rgb, row_alpha), row_var))| {
            let mut scratch = S::default();
            let mut counts = C::default();
            let mut offsets = Vec::with_capacity(spp);
            for x in 0..w {
                let mut rng = rng::stream(settings.seed, &[x as u64, y as u64]);
                film_samples(spp, &mut rng, &mut offsets);
                let (mut sum, mut sum_sq, mut sum_a) = ([0f64; 3], [0f64; 3], 0f64);
                for &(du, dv) in &offsets {
                    let ray = camera.ray((x as f32 + du) / w as f32, (y as f32 + dv) / h as f32);
                    let (l, t) = sample(&ray, &mut rng, &mut scratch, &mut counts);
                    for c in 0..3 {
                        sum[c] += l[c] as f64;
                        sum_sq[c] += (l[c] as f64) * (l[c] as f64);
                    }
                    sum_a += 1.0 - t as f64;
                }
                let n = spp as f64;
                let mean = sum.map(|s| s / n);
                row_rgb[x] = Vec3::new(mean[0] as f32, mean[1] as f32, mean[2] as f32);
                row_alpha[x] = (sum_a / n) as f32;
                // Unbiased sample variance over n, divided by n: the mean's variance.
                let v = |c: usize| {
                    if spp > 1 {
                        ((sum_sq[c] - n * mean[c] * mean[c]).max(0.0) / (n - 1.0) / n) as f32
                    } else {
                        0.0
                    }
                };
                row_var[x] = Vec3::new(v(0), v(1), v(2));
            }
            progress(rows_done.fetch_add(1, Ordering::Relaxed) + 1);
            counts
        })
        .reduce(C::default, |mut a, b| {
            a += b;
            a
        });
    let variance = variance.then_some(var);
    (
        Film {
            width: w,
            height: h,
            rgb,
            alpha,
            variance,
        },
        counts,
    )
}

/// Sub-pixel offsets for one pixel: the centre for one sample, otherwise N-rooks
/// stratified (each of spp rows and columns holds one jittered sample).
fn film_samples(spp: usize, rng: &mut rng::Rng, out: &mut Vec<(f32, f32)>) {
    out.clear();
    if spp == 1 {
        out.push((0.5, 0.5));
        return;
    }
    let n = spp as f32;
    out.extend((0..spp).map(|k| ((k as f32 + rng.gen::<f32>()) / n, k as f32)));
    // Shuffle the row strata (Fisher-Yates), then jitter inside them.
    for i in (1..spp).rev() {
        let j = rng.gen_range(0..=i);
        let (a, b) = (out[i].1, out[j].1);
        out[i].1 = b;
        out[j].1 = a;
    }
    for s in out.iter_mut() {
        s.1 = (s.1 + rng.gen::<f32>()) / n;
    }
}
