//! Tracking: the free-flight sampling of the path tracer against a majorant (docs/THEORY.md
//! §7). The media's extinction is bounded by a piecewise-constant majorant along the
//! ray (each grid medium's block maxima times kappa, walked by 3D DDA as in pbrt-v4, and
//! each analytic medium's own bound); tentative collisions are exponential steps of
//! rate sigma_maj in each piece ([`walk_majorant`], pbrt-v4's `SampleT_maj`), which
//!
//! - delta tracking (Woodcock et al. 1965) accepts with probability sigma_t / sigma_maj
//!   to find the next real collision, and
//! - ratio tracking (Novák et al. 2014) weights by 1 - sigma_t / sigma_maj for an
//!   unbiased transmittance estimate.

use crate::march::{analytic_optical_depth, grid_sigma_t, Media};
use crate::Scene;
use glam::Vec3;
use rand::Rng as _;
use voltrace_core::{rng::Rng, Ray};
use voltrace_media::Medium;

/// A real collision: where, and in which medium.
pub(crate) struct Collision {
    /// Distance along the ray.
    pub(crate) t: f32,
    /// Index of the medium in the scene.
    pub(crate) medium: usize,
}

/// Collects into `out` the majorant along `ray` over `[t0, t1]` as pieces
/// `(t_start, t_end, sigma_maj)`: each grid medium's block maxima times kappa, each
/// analytic medium's own bound, summed where media overlap. Pieces where it is zero
/// are left out.
pub(crate) fn majorant_segments(
    media: &[Medium],
    which: Media,
    ray: &Ray,
    t0: f32,
    t1: f32,
    out: &mut Vec<(f32, f32, f32)>,
) {
    out.clear();
    let mut covered = 0;
    for medium in media.iter().filter(|m| which.covers(m)) {
        covered += 1;
        match medium {
            Medium::Grid(m) => {
                let Some((a, b)) = m.interval(ray, t0, t1) else {
                    continue;
                };
                let mray = m.to_medium_ray(ray);
                out.extend(
                    m.density
                        .majorant()
                        .segments(&mray, a, b)
                        .filter(|s| s.max > 0.0 && m.kappa > 0.0 && s.t1 > s.t0)
                        .map(|s| (s.t0, s.t1, s.max * m.kappa)),
                );
            }
            Medium::Analytic(m) => m.majorant_pieces(ray, t0, t1, out),
        }
    }
    if covered > 1 && out.len() > 1 {
        // Split at every piece end and sum the pieces covering each part.
        let mut cuts: Vec<f32> = out.iter().flat_map(|&(a, b, _)| [a, b]).collect();
        cuts.sort_by(f32::total_cmp);
        cuts.dedup();
        let pieces = std::mem::take(out);
        for w in cuts.windows(2) {
            let mid = 0.5 * (w[0] + w[1]);
            let sum: f32 = pieces
                .iter()
                .filter(|&&(a, b, _)| a <= mid && mid <= b)
                .map(|p| p.2)
                .sum();
            if sum > 0.0 && w[1] > w[0] {
                out.push((w[0], w[1], sum));
            }
        }
    }
}

/// Walks the tentative collisions of `ray` over `[0, t_max]` against the media's
/// piecewise-constant majorant (exponential steps of rate sigma_maj in each piece),
/// calling `visit(t, p, sigma_maj, rng)` at each until it returns `false`. Shared by
/// delta and ratio tracking, as pbrt-v4's `SampleT_maj`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn walk_majorant(
    scene: &Scene,
    which: Media,
    ray: &Ray,
    t_max: f32,
    rng: &mut Rng,
    segments: &mut Vec<(f32, f32, f32)>,
    mut visit: impl FnMut(f32, Vec3, f32, &mut Rng) -> bool,
) {
    majorant_segments(&scene.media, which, ray, 0.0, t_max, segments);
    for &(a, b, sigma_maj) in segments.iter() {
        let mut t = a;
        loop {
            t -= (1.0 - rng.gen::<f32>()).ln() / sigma_maj;
            if t >= b {
                break;
            }
            if !visit(t, ray.at(t), sigma_maj, rng) {
                return;
            }
        }
    }
}

/// Delta tracking: samples the distance to the next real collision along `ray` before
/// `t_max`, and the medium it happens in (chosen in proportion to its sigma_t).
pub(crate) fn delta_track(
    scene: &Scene,
    ray: &Ray,
    t_max: f32,
    rng: &mut Rng,
    segments: &mut Vec<(f32, f32, f32)>,
    density_lookups: &mut u64,
) -> Option<Collision> {
    let mut hit = None;
    walk_majorant(
        scene,
        Media::All,
        ray,
        t_max,
        rng,
        segments,
        |t, p, sigma_maj, rng| {
            // Real collision if u falls under the cumulative extinction of the media.
            let u = rng.gen::<f32>() * sigma_maj;
            let mut acc = 0.0;
            for (i, medium) in scene.media.iter().enumerate() {
                acc += medium.sigma_t(p);
                *density_lookups += 1;
                if u < acc {
                    hit = Some(Collision { t, medium: i });
                    return false;
                }
            }
            true
        },
    );
    hit
}

/// Ratio tracking: an unbiased transmittance estimate along `ray` over `[0, t_max]`,
/// with Russian roulette once it falls below 0.05. Analytic media enter exactly, as the
/// factor exp(-tau) they start it at; the walk covers the grid media.
pub(crate) fn ratio_track(
    scene: &Scene,
    ray: &Ray,
    t_max: f32,
    rng: &mut Rng,
    segments: &mut Vec<(f32, f32, f32)>,
    density_lookups: &mut u64,
) -> f32 {
    let mut tr = (-analytic_optical_depth(&scene.media, ray, 0.0, t_max)).exp();
    walk_majorant(
        scene,
        Media::Grids,
        ray,
        t_max,
        rng,
        segments,
        |_, p, sigma_maj, rng| {
            let sigma_t = grid_sigma_t(&scene.media, p);
            *density_lookups += scene.media.len() as u64;
            tr *= (1.0 - sigma_t / sigma_maj).max(0.0);
            if tr < 0.05 {
                if rng.gen::<f32>() < 0.75 {
                    tr = 0.0;
                    return false;
                }
                tr /= 0.25;
            }
            true
        },
    );
    tr
}
