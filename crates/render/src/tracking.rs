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

use crate::march::{analytic_optical_depth, Media};
use crate::Scene;
use glam::Vec3;
use rand::Rng as _;
use voltrace_core::{rng::Rng, Ray};
use voltrace_media::{Intervals, Medium};

/// Most tentative collisions one walk takes before it gives up: a bound on the work of
/// a single ray, a few milliseconds. A walk takes about one step per unit of the
/// majorant's optical depth, so it reaches the cap only through an optical depth of
/// 2.6e5 or more (in a majorant so dense that each step advances the ray by one
/// floating-point ulp, sooner); its light is then taken as zero (delta tracking: the
/// path is absorbed; ratio tracking: the transmittance is 0) and the render counts it
/// ([`Truncated`]).
pub const MAX_MAJORANT_STEPS: u32 = 1 << 18;

/// A walk stopped at [`MAX_MAJORANT_STEPS`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Truncated;

/// A real collision: where, and in which medium.
pub(crate) struct Collision {
    /// Distance along the ray.
    pub(crate) t: f32,
    /// Index of the medium in the scene.
    pub(crate) medium: usize,
}

/// A piece of the majorant along a ray: `sigma_maj` over `[t0, t1]`, bounding the
/// extinction of the media in `media`, those that may be non-zero there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Piece {
    pub(crate) t0: f32,
    pub(crate) t1: f32,
    pub(crate) sigma_maj: f32,
    pub(crate) media: MediaSet,
}

/// A set of the scene's media by index. Media past the 63rd share bit 63 (a scene of
/// more media evaluates those with their region tests).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub(crate) struct MediaSet(u64);

impl MediaSet {
    fn one(i: usize) -> Self {
        Self(1 << i.min(63))
    }

    /// Whether medium `i` may be in the set.
    #[inline]
    pub(crate) fn has(self, i: usize) -> bool {
        self.0 & (1 << i.min(63)) != 0
    }

    /// Whether medium `i`'s membership says it covers the piece, so that its
    /// extinction there needs no region test (indices past 63 share a bit).
    #[inline]
    pub(crate) fn covers(self, i: usize) -> bool {
        i < 63 && self.has(i)
    }
}

/// Collects into `out` the majorant along `ray` over `[t0, t1]` as pieces: each grid
/// medium's block maxima times kappa, each analytic medium's own bound, over the
/// intervals where each medium exists (its box and region), summed where media
/// overlap, with the set of media covering each. Pieces where it is zero are left out.
pub(crate) fn majorant_segments(
    media: &[Medium],
    which: Media,
    ray: &Ray,
    t0: f32,
    t1: f32,
    out: &mut Vec<Piece>,
) {
    out.clear();
    let mut covered = 0;
    let mut parts = Intervals::new();
    for (i, medium) in media.iter().enumerate().filter(|(_, m)| which.covers(m)) {
        covered += 1;
        let set = MediaSet::one(i);
        let piece = |t0: f32, t1: f32, sigma_maj: f32| Piece {
            t0,
            t1,
            sigma_maj,
            media: set,
        };
        match medium {
            Medium::Grid(m) => {
                m.intervals(ray, t0, t1, &mut parts);
                let mray = m.to_medium_ray(ray);
                for &(a, b) in &parts {
                    out.extend(
                        m.density
                            .majorant()
                            .segments(&mray, a, b)
                            .filter(|s| s.max > 0.0 && m.kappa > 0.0)
                            .map(|s| piece(s.t0.max(a), s.t1.min(b), s.max * m.kappa))
                            .filter(|p| p.t1 > p.t0),
                    );
                }
            }
            Medium::Analytic(m) => {
                m.majorant_pieces(ray, t0, t1, &mut |a, b, s| out.push(piece(a, b, s)));
            }
        }
    }
    if covered > 1 && out.len() > 1 {
        // Split at every piece end; sum the pieces covering each part.
        let mut cuts: Vec<f32> = out.iter().flat_map(|p| [p.t0, p.t1]).collect();
        cuts.sort_by(f32::total_cmp);
        cuts.dedup();
        let pieces = std::mem::take(out);
        for w in cuts.windows(2) {
            let mid = 0.5 * (w[0] + w[1]);
            let (mut sum, mut set) = (0.0f32, MediaSet::default());
            for p in pieces.iter().filter(|p| p.t0 <= mid && mid <= p.t1) {
                sum += p.sigma_maj;
                set.0 |= p.media.0;
            }
            if sum > 0.0 && w[1] > w[0] {
                out.push(Piece {
                    t0: w[0],
                    t1: w[1],
                    sigma_maj: sum,
                    media: set,
                });
            }
        }
    }
}

/// Extinction at `p`, a point of a majorant piece covered by `set`, of the media in
/// `set` that `which` takes: those the piece covers without their region tests.
#[inline]
fn sigma_t_in(media: &[Medium], which: Media, set: MediaSet, p: Vec3) -> f32 {
    media
        .iter()
        .enumerate()
        .filter(|(i, m)| set.has(*i) && which.covers(m))
        .map(|(i, m)| piece_sigma_t(set, i, m, p))
        .sum()
}

/// Medium `i`'s extinction at `p`, a point of a piece covered by `set` (which holds
/// `i`): without its region test where the piece is known to be its own.
#[inline]
fn piece_sigma_t(set: MediaSet, i: usize, m: &Medium, p: Vec3) -> f32 {
    if set.covers(i) {
        m.sigma_t_inside(p)
    } else {
        m.sigma_t(p)
    }
}

/// Walks the tentative collisions of `ray` over `[0, t_max]` against the media's
/// piecewise-constant majorant (exponential steps of rate sigma_maj in each piece),
/// calling `visit(t, p, piece, rng)` at each until it returns `false`. Shared by
/// delta and ratio tracking, as pbrt-v4's `SampleT_maj`. Each step advances `t` by at
/// least one ulp (in a majorant so dense that the exponential step is below it, `t`
/// would stand still); after [`MAX_MAJORANT_STEPS`] the walk stops with [`Truncated`].
#[allow(clippy::too_many_arguments)]
pub(crate) fn walk_majorant(
    scene: &Scene,
    which: Media,
    ray: &Ray,
    t_max: f32,
    rng: &mut Rng,
    segments: &mut Vec<Piece>,
    mut visit: impl FnMut(f32, Vec3, &Piece, &mut Rng) -> bool,
) -> Result<(), Truncated> {
    majorant_segments(&scene.media, which, ray, 0.0, t_max, segments);
    let mut steps = 0u32;
    for piece in segments.iter() {
        let mut t = piece.t0;
        loop {
            let next = t - (1.0 - rng.gen::<f32>()).ln() / piece.sigma_maj;
            t = if next > t { next } else { t.next_up() };
            if t >= piece.t1 {
                break;
            }
            steps += 1;
            if steps > MAX_MAJORANT_STEPS {
                return Err(Truncated);
            }
            if !visit(t, ray.at(t), piece, rng) {
                return Ok(());
            }
        }
    }
    Ok(())
}

/// Delta tracking: samples the distance to the next real collision along `ray` before
/// `t_max`, and the medium it happens in (chosen in proportion to its sigma_t); `None`
/// if the ray passes `t_max`.
pub(crate) fn delta_track(
    scene: &Scene,
    ray: &Ray,
    t_max: f32,
    rng: &mut Rng,
    segments: &mut Vec<Piece>,
    density_lookups: &mut u64,
) -> Result<Option<Collision>, Truncated> {
    let mut hit = None;
    walk_majorant(
        scene,
        Media::All,
        ray,
        t_max,
        rng,
        segments,
        |t, p, piece, rng| {
            // Real collision if u falls under the cumulative extinction of the media.
            let u = rng.gen::<f32>() * piece.sigma_maj;
            let mut acc = 0.0;
            for (i, medium) in scene.media.iter().enumerate() {
                if !piece.media.has(i) {
                    continue;
                }
                acc += piece_sigma_t(piece.media, i, medium, p);
                *density_lookups += 1;
                if u < acc {
                    hit = Some(Collision { t, medium: i });
                    return false;
                }
            }
            true
        },
    )?;
    Ok(hit)
}

/// Ratio tracking: an unbiased transmittance estimate along `ray` over `[0, t_max]`,
/// with Russian roulette once it falls below 0.05. Analytic media enter exactly, as the
/// factor exp(-tau) they start it at; the walk covers the grid media. A truncated walk
/// is a transmittance of 0 to the caller, which counts it.
pub(crate) fn ratio_track(
    scene: &Scene,
    ray: &Ray,
    t_max: f32,
    rng: &mut Rng,
    segments: &mut Vec<Piece>,
    density_lookups: &mut u64,
) -> Result<f32, Truncated> {
    let mut tr = (-analytic_optical_depth(&scene.media, ray, 0.0, t_max)).exp();
    walk_majorant(
        scene,
        Media::Grids,
        ray,
        t_max,
        rng,
        segments,
        |_, p, piece, rng| {
            let sigma_t = sigma_t_in(&scene.media, Media::Grids, piece.media, p);
            *density_lookups += u64::from(piece.media.0.count_ones());
            tr *= (1.0 - sigma_t / piece.sigma_maj).max(0.0);
            if tr < 0.05 {
                if rng.gen::<f32>() < 0.75 {
                    tr = 0.0;
                    return false;
                }
                tr /= 0.25;
            }
            true
        },
    )?;
    Ok(tr)
}

#[cfg(test)]
mod tests {
    use super::*;
    use voltrace_core::{Bounds3, DenseGrid, PhaseFunction};
    use voltrace_media::GridMedium;

    /// A 1 x 1 x 2 grid over the unit cube: density 1 in the lower voxel, 0 in the
    /// upper, so the majorant (one block) is `kappa` everywhere while the density is 0
    /// above the upper voxel's centre.
    fn half_empty(kappa: f32) -> Scene {
        let g = DenseGrid::new(
            [1, 1, 2],
            vec![1.0, 0.0],
            Bounds3::new(Vec3::ZERO, Vec3::ONE),
        )
        .unwrap();
        let m =
            GridMedium::new(g.into(), kappa, Vec3::ONE, PhaseFunction::Isotropic, None).unwrap();
        crate::scene::test_scene::of_media(vec![Medium::Grid(m)])
    }

    /// Across the empty upper part, along x.
    fn empty_ray() -> Ray {
        Ray::new(Vec3::new(-0.5, 0.5, 0.9), Vec3::X)
    }

    #[test]
    fn an_empty_region_under_a_loose_majorant_is_crossed_exactly() {
        let scene = half_empty(10.0);
        let (mut rng, mut seg, mut lookups) = (voltrace_core::rng::stream(1, &[]), vec![], 0);
        for _ in 0..100 {
            let tr = ratio_track(&scene, &empty_ray(), 2.0, &mut rng, &mut seg, &mut lookups);
            assert_eq!(tr, Ok(1.0));
            let hit = delta_track(&scene, &empty_ray(), 2.0, &mut rng, &mut seg, &mut lookups);
            assert!(matches!(hit, Ok(None)));
        }
    }

    /// With sigma_maj = 1e12 an exponential step (1e-12) is below the ulp of t, which
    /// stood still: the walk never ended. Now it advances an ulp a step and stops at
    /// the cap, the light taken as zero.
    #[test]
    fn a_majorant_finer_than_an_ulp_ends_at_the_step_cap() {
        let scene = half_empty(1e12);
        let (mut rng, mut seg, mut lookups) = (voltrace_core::rng::stream(1, &[]), vec![], 0);
        let tr = ratio_track(&scene, &empty_ray(), 2.0, &mut rng, &mut seg, &mut lookups);
        assert_eq!(tr, Err(Truncated));
        assert_eq!(lookups, MAX_MAJORANT_STEPS as u64);
        let hit = delta_track(&scene, &empty_ray(), 2.0, &mut rng, &mut seg, &mut lookups);
        assert!(matches!(hit, Err(Truncated)));
        // Where the density is real, the first steps end the walk as before.
        let dense = Ray::new(Vec3::new(-0.5, 0.5, 0.1), Vec3::X);
        lookups = 0;
        let tr = ratio_track(&scene, &dense, 2.0, &mut rng, &mut seg, &mut lookups);
        assert_eq!(tr, Ok(0.0));
        assert!(lookups < 100, "{lookups} lookups");
    }

    /// A constant grid of sigma_t 2 over [-2, 2]^3 inside a unit sphere, and analytic
    /// fog of sigma_t 2 over the same box with a hole of that sphere: along a ray
    /// through the centre the transmittance is exp(-2 x 2) in the first, exp(-2 x 2)
    /// in the second (4 of box less 2 of chord).
    #[test]
    fn media_in_and_around_a_sphere_have_the_chords_transmittance() {
        use voltrace_media::{AnalyticMedium, Profile, Region, Solid};
        let cube = Bounds3::new(Vec3::splat(-2.0), Vec3::splat(2.0));
        let ball = || Solid::sphere(Vec3::ZERO, 1.0).unwrap();
        let grid = DenseGrid::constant(1.0, cube).unwrap();
        let inside = GridMedium::new(grid.into(), 2.0, Vec3::ONE, PhaseFunction::Isotropic, None)
            .unwrap()
            .with_region(Region::new(Some(ball()), vec![]))
            .unwrap();
        let around = AnalyticMedium::new(
            cube,
            2.0,
            Profile::Constant,
            Vec3::ONE,
            PhaseFunction::Isotropic,
        )
        .unwrap()
        .with_region(Region::new(None, vec![ball()]));
        let ray = Ray::new(Vec3::new(-3.0, 0.0, 0.0), Vec3::X);
        let want = (-4.0f64).exp();
        let (mut rng, mut seg, mut lookups) = (voltrace_core::rng::stream(3, &[]), vec![], 0);
        // Analytic media enter ratio tracking in closed form: exact.
        let fog = crate::scene::test_scene::of_media(vec![Medium::Analytic(around)]);
        let tr = ratio_track(&fog, &ray, 10.0, &mut rng, &mut seg, &mut lookups).unwrap();
        assert!((tr as f64 - want).abs() < 1e-6, "{tr}");
        // The grid medium by ratio and delta tracking: means of n estimates, within 4.5
        // standard errors (the ratio estimator's variance bounded by its second moment,
        // at most the mean; delta tracking's by p (1 - p)).
        let ball_scene = crate::scene::test_scene::of_media(vec![Medium::Grid(inside)]);
        let n = 20_000;
        let (mut ratio, mut passed) = (0.0f64, 0usize);
        for _ in 0..n {
            ratio += ratio_track(&ball_scene, &ray, 10.0, &mut rng, &mut seg, &mut lookups).unwrap()
                as f64;
            let hit =
                delta_track(&ball_scene, &ray, 10.0, &mut rng, &mut seg, &mut lookups).unwrap();
            match hit {
                None => passed += 1,
                // Collisions only where the sphere is.
                Some(c) => assert!((c.t - 3.0).abs() <= 1.0 + 1e-5, "collision at {}", c.t),
            }
        }
        let sigma = (want / n as f64).sqrt();
        for (what, got) in [
            ("ratio", ratio / n as f64),
            ("delta", passed as f64 / n as f64),
        ] {
            assert!(
                (got - want).abs() < 4.5 * sigma,
                "{what} tracking: {got} vs {want}"
            );
        }
        // The majorant covers the chord alone.
        majorant_segments(&ball_scene.media, Media::All, &ray, 0.0, 10.0, &mut seg);
        let covered: f32 = seg.iter().map(|s| s.t1 - s.t0).sum();
        assert!((covered - 2.0).abs() < 1e-4, "{seg:?}");
    }
}
