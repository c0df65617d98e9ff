//! The pixel loop every integrator shares: rows in parallel, stratified sub-pixel
//! samples (spread over the pixel filter, `crate::filter`), and per-pixel mean,
//! variance of the mean, and alpha.
//!
//! Samples are taken in passes (progressive rendering): pass by pass every pixel gets
//! its next share of `spp`, so that an interrupted render still holds a whole image of
//! the samples done. Each sample draws from its own random stream keyed by (seed, x, y,
//! sample index), and the sub-pixel strata from one keyed by (seed, x, y): the image
//! depends neither on the thread count nor on how the samples are split into passes.
//! A camera with a lens or motion takes its lens point (2 numbers) and shutter time (1)
//! from the start of the sample's stream; a pinhole still camera draws nothing, so its
//! images are those of a camera without these features.

use crate::{Film, RenderSettings};
use glam::{Vec2, Vec3};
use rand::Rng as _;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use voltrace_core::{rng, Ray, Rgb};
use voltrace_media::Camera;

/// Most passes a render is split into.
const MAX_PASSES: usize = 16;

/// Key of the sub-pixel strata stream (sample streams use the sample index).
const STRATA_KEY: u64 = u64::MAX;

/// What the pixel loop finished.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Completion {
    /// Samples every pixel received (fewer than `spp` when interrupted).
    pub samples: usize,
    /// Whether the render stopped early at the caller's request.
    pub interrupted: bool,
}

/// Per-pixel running sums over the samples done.
#[derive(Clone, Copy, Default)]
struct Sums {
    l: [f64; 3],
    l2: [f64; 3],
    a: f64,
}

/// Renders every pixel with `sample(ray, rng, scratch, counts) -> (radiance,
/// transmittance)`. `S` is per-row scratch space, `C` per-row counters summed at the
/// end. With `variance`, the film also holds the variance of each pixel's mean. Once
/// `cancel` becomes true, rows not yet started are skipped and a row in progress drops
/// the pass it was in (checked between pixels); the film then holds, in each row, the
/// mean of the whole passes that row received (none: zero radiance, alpha 0).
/// `on_pass` is called after each pass but the last, unless interrupted, with the image
/// of the samples done and their number: the image a render of that many samples gives
/// only when they are all of `spp`, since the sub-pixel strata are spread over `spp`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn render_pixels<S: Default, C: Default + Send + std::ops::AddAssign>(
    camera: &Camera,
    settings: &RenderSettings,
    variance: bool,
    progress: &(dyn Fn(usize) + Sync),
    cancel: &AtomicBool,
    on_pass: &mut dyn FnMut(&Film, usize),
    sample: impl Fn(&Ray, &mut rng::Rng, &mut S, &mut C) -> (Rgb, f32) + Sync,
) -> (Film, C, Completion) {
    // The image is w x h; the film is the window [x0, x1) x [y0, y1) of it.
    let (w, h, spp) = (settings.width, settings.height, settings.spp);
    let [x0, y0, x1, y1] = settings.pixel_window();
    let (fw, fh) = (x1 - x0, y1 - y0);
    let passes = spp.min(MAX_PASSES);
    let mut sums = vec![Sums::default(); fw * fh];
    let mut row_samples = vec![0usize; fh];
    let row_passes_done = AtomicUsize::new(0);
    let mut total = C::default();
    let filter = crate::filter::FilterSampler::new(&settings.filter);
    for pass in 0..passes {
        // Samples [k0, k1) of every pixel.
        let (k0, k1) = (spp * pass / passes, spp * (pass + 1) / passes);
        let counts = sums
            .par_chunks_mut(fw)
            .zip(row_samples.par_iter_mut())
            .enumerate()
            .map(|(row_index, (row, done))| {
                let y = y0 + row_index;
                let mut counts = C::default();
                if cancel.load(Ordering::Relaxed) {
                    return counts;
                }
                let mut scratch = S::default();
                // An interrupt inside the row puts it back as it was before this pass:
                // every pixel of a row has the same samples.
                let before = row.to_vec();
                let mut cut = false;
                for (column, px) in row.iter_mut().enumerate() {
                    if cancel.load(Ordering::Relaxed) {
                        cut = true;
                        break;
                    }
                    let x = x0 + column;
                    let key =
                        rng::stream(settings.seed, &[x as u64, y as u64, STRATA_KEY]).gen::<u32>();
                    for k in k0..k1 {
                        let mut rng = rng::stream(settings.seed, &[x as u64, y as u64, k as u64]);
                        let (du, dv) = film_sample(k, spp, key, &mut rng);
                        let (du, dv) = (filter.offset(du), filter.offset(dv));
                        let (u, v) = ((x as f32 + du) / w as f32, (y as f32 + dv) / h as f32);
                        let ray = if camera.is_pinhole() {
                            camera.ray(u, v)
                        } else {
                            // The lens point and the shutter time, drawn first from the
                            // sample's stream, each only where the camera uses it.
                            let lens = if camera.lens().radius() > 0.0 {
                                Vec2::new(rng.gen(), rng.gen())
                            } else {
                                Vec2::splat(0.5)
                            };
                            let time = if camera.moves() { rng.gen() } else { 0.5 };
                            camera.ray_at(u, v, lens, time)
                        };
                        let (l, t) = sample(&ray, &mut rng, &mut scratch, &mut counts);
                        for c in 0..3 {
                            px.l[c] += l[c] as f64;
                            px.l2[c] += (l[c] as f64) * (l[c] as f64);
                        }
                        px.a += 1.0 - t as f64;
                    }
                }
                if cut {
                    row.copy_from_slice(&before);
                    return counts;
                }
                *done = k1;
                progress((row_passes_done.fetch_add(1, Ordering::Relaxed) + 1) / passes);
                counts
            })
            .reduce(C::default, |mut a, b| {
                a += b;
                a
            });
        total += counts;
        if cancel.load(Ordering::Relaxed) {
            break;
        }
        if pass + 1 < passes {
            on_pass(&film_of(&sums, &row_samples, fw, variance), k1);
        }
    }
    let samples = row_samples.iter().copied().min().unwrap_or(0);
    let completion = Completion {
        samples,
        interrupted: samples < spp,
    };
    (
        film_of(&sums, &row_samples, fw, variance),
        total,
        completion,
    )
}

/// The film of the sums so far: each pixel's mean over its row's samples, with the
/// variance of that mean when `variance` is asked for.
fn film_of(sums: &[Sums], row_samples: &[usize], fw: usize, variance: bool) -> Film {
    let fh = row_samples.len();
    let mut rgb = vec![Vec3::ZERO; fw * fh];
    let mut alpha = vec![0.0f32; fw * fh];
    // The variance is always estimated (it is cheap) and kept only when asked for.
    let mut var = vec![Vec3::ZERO; fw * fh];
    for (i, px) in sums.iter().enumerate() {
        let n = row_samples[i / fw] as f64;
        if n == 0.0 {
            continue;
        }
        let mean = px.l.map(|s| s / n);
        rgb[i] = Vec3::new(mean[0] as f32, mean[1] as f32, mean[2] as f32);
        alpha[i] = (px.a / n) as f32;
        // Unbiased sample variance over n, divided by n: the mean's variance.
        let v = |c: usize| {
            if n > 1.0 {
                ((px.l2[c] - n * mean[c] * mean[c]).max(0.0) / (n - 1.0) / n) as f32
            } else {
                0.0
            }
        };
        var[i] = Vec3::new(v(0), v(1), v(2));
    }
    Film {
        width: fw,
        height: fh,
        rgb,
        alpha,
        variance: variance.then_some(var),
        layers: Vec::new(),
    }
}

/// Sample `k` of a pixel's `spp`: the centre for one sample, otherwise N-rooks
/// stratified (each of spp rows and columns holds one jittered sample): column k, row
/// pi(k) of a permutation of the rows keyed by `key`, jittered by two draws from the
/// sample's own stream `rng`. Any sample is found without the others.
fn film_sample(k: usize, spp: usize, key: u32, rng: &mut rng::Rng) -> (f32, f32) {
    if spp == 1 {
        return (0.5, 0.5);
    }
    let n = spp as f32;
    let row = permutation_element(k as u32, spp as u32, key);
    (
        (k as f32 + rng.gen::<f32>()) / n,
        (row as f32 + rng.gen::<f32>()) / n,
    )
}

/// Element `i` of a pseudo-random permutation of `0..n` chosen by `key` (Kensler 2013,
/// "Correlated Multi-Jittered Sampling": a keyed bijection of the next power of two,
/// cycle-walked into `0..n`).
fn permutation_element(mut i: u32, n: u32, key: u32) -> u32 {
    let mut w = n - 1;
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    loop {
        i ^= key;
        i = i.wrapping_mul(0xe170893d);
        i ^= key >> 16;
        i ^= (i & w) >> 4;
        i ^= key >> 8;
        i = i.wrapping_mul(0x0929eb3f);
        i ^= key >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | key >> 27);
        i = i.wrapping_mul(0x6935fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dcb303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e501cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860a3df);
        i &= w;
        i ^= i >> 5;
        if i < n {
            break;
        }
    }
    ((i as u64 + key as u64) % n as u64) as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn film_samples_are_n_rooks_and_found_one_by_one() {
        for spp in [2usize, 3, 16, 100, 256, 1000] {
            for key in [0u32, 1, 0xdead_beef, u32::MAX] {
                // The permutation is a bijection of 0..spp.
                let mut rows: Vec<u32> = (0..spp as u32)
                    .map(|i| permutation_element(i, spp as u32, key))
                    .collect();
                rows.sort_unstable();
                assert!(
                    rows.iter().copied().eq(0..spp as u32),
                    "spp {spp} key {key}"
                );
                // Sample k lies in column k and in row pi(k) (to rounding): with the
                // bijection, each column and each row stratum holds one sample.
                let n = spp as f32;
                let within = |x: f32, stratum: u32| {
                    let (lo, hi) = (stratum as f32 / n, (stratum + 1) as f32 / n);
                    x >= lo - 1e-6 && x <= hi + 1e-6 && (0.0..=1.0).contains(&x)
                };
                for k in 0..spp {
                    let mut rng = rng::stream(7, &[1, 2, k as u64]);
                    let (u, v) = film_sample(k, spp, key, &mut rng);
                    let row = permutation_element(k as u32, spp as u32, key);
                    assert!(
                        within(u, k as u32) && within(v, row),
                        "spp {spp} key {key} k {k}"
                    );
                }
            }
        }
        // Different keys, different permutations.
        let a: Vec<u32> = (0..64).map(|i| permutation_element(i, 64, 1)).collect();
        let b: Vec<u32> = (0..64).map(|i| permutation_element(i, 64, 2)).collect();
        assert_ne!(a, b);
    }

    /// An interrupt in the middle of a row stops that row within a pixel, and the film
    /// keeps only whole passes: here none, since the first pass is cut.
    #[test]
    fn an_interrupt_stops_a_row_within_a_pixel_and_drops_its_partial_pass() {
        let camera = crate::scene::test_scene::camera();
        let settings = RenderSettings {
            width: 256,
            height: 2,
            spp: 2,
            ..RenderSettings::default()
        };
        let cancel = AtomicBool::new(false);
        let calls = AtomicUsize::new(0);
        let (film, _, done) = render_pixels(
            &camera,
            &settings,
            true,
            &|_| {},
            &cancel,
            &mut |_, _| {},
            |_, _, _: &mut (), _: &mut u64| {
                if calls.fetch_add(1, Ordering::Relaxed) == 10 {
                    cancel.store(true, Ordering::Relaxed);
                }
                (Vec3::ONE, 0.0)
            },
        );
        let calls = calls.into_inner();
        // Each thread ends the pixel it is in: at most a pass's samples (1) per thread.
        assert!(
            calls <= 11 + rayon::current_num_threads(),
            "{calls} samples taken after the interrupt"
        );
        assert_eq!((done.samples, done.interrupted), (0, true));
        assert!(film.rgb.iter().all(|&c| c == Vec3::ZERO));
        assert!(film.alpha.iter().all(|&a| a == 0.0));
    }

    /// After each pass but the last the hook gets the mean of each pixel's first k
    /// samples (sample k draws from the stream keyed by (seed, x, y, k)), and the last
    /// pass's film is the whole render's.
    #[test]
    fn each_pass_shows_the_mean_of_the_samples_done() {
        let camera = crate::scene::test_scene::camera();
        let settings = RenderSettings {
            width: 5,
            height: 3,
            spp: 8,
            ..RenderSettings::default()
        };
        let draw = |_: &Ray, rng: &mut rng::Rng, _: &mut (), _: &mut u64| {
            (Rgb::splat(rng.gen::<f32>()), 0.0)
        };
        let mut seen = Vec::new();
        let never = AtomicBool::new(false);
        let (film, _, done) = render_pixels(
            &camera,
            &settings,
            true,
            &|_| {},
            &never,
            &mut |f, k| seen.push((k, f.clone())),
            draw,
        );
        assert_eq!(done.samples, 8);
        assert_eq!(
            seen.iter().map(|(k, _)| *k).collect::<Vec<_>>(),
            (1..8).collect::<Vec<_>>()
        );
        let mean = |x: usize, y: usize, k: usize| {
            let sum: f64 = (0..k)
                .map(|s| {
                    // The stream's first two draws place the sample in the pixel.
                    let mut r = rng::stream(settings.seed, &[x as u64, y as u64, s as u64]);
                    let _: (f32, f32) = (r.gen(), r.gen());
                    r.gen::<f32>() as f64
                })
                .sum();
            (sum / k as f64) as f32
        };
        for (k, f) in seen.iter().chain([(8, film.clone())].iter()) {
            for (y, x) in [(0, 0), (1, 3), (2, 4)] {
                assert_eq!(
                    f.pixel(x, y)[0],
                    mean(x, y, *k),
                    "pixel ({x}, {y}) at {k} samples"
                );
            }
            assert!(f.variance.as_ref().is_some_and(|v| *k == 1 || v[0].x > 0.0));
        }
        // The same render without a hook gives the same last film
        let (bare, _, _) = render_pixels(
            &camera,
            &settings,
            true,
            &|_| {},
            &never,
            &mut |_, _| {},
            draw,
        );
        assert_eq!(bare.rgb, film.rgb);
    }

    /// A camera with a lens and motion takes its lens and time samples from each
    /// sample's own stream: the image is the same on any number of threads, and each
    /// pixel's rays spread over the lens and the shutter.
    #[test]
    fn lens_and_time_samples_come_from_the_sample_streams() {
        use voltrace_media::{Projection, ThinLens};
        let at = |x: f32| {
            Camera::new(
                Vec3::new(x, 0.0, 0.0),
                Vec3::new(x, 2.0, 0.0),
                Vec3::Z,
                Projection::Perspective { fov_y: 0.5 },
                1.0,
            )
            .unwrap()
        };
        let camera = at(0.0)
            .with_lens(ThinLens::new(0.1, None).unwrap())
            .with_motion(&[at(-0.5), at(0.5)]);
        let settings = RenderSettings {
            width: 6,
            height: 5,
            spp: 4,
            ..RenderSettings::default()
        };
        // Each sample's value: where its ray leaves the lens and whether it draws on.
        let draw = |r: &Ray, rng: &mut rng::Rng, _: &mut (), _: &mut u64| {
            (Rgb::new(r.o.x, r.o.z, rng.gen::<f32>()), 0.0)
        };
        let render = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                render_pixels(
                    &camera,
                    &settings,
                    true,
                    &|_| {},
                    &AtomicBool::new(false),
                    &mut |_, _| {},
                    draw,
                )
                .0
            })
        };
        let one = render(1);
        assert_eq!(one.rgb, render(2).rgb);
        // Origins vary over the lens (z) and the shutter (x, 0.5 either side) in every
        // pixel: their variance is far from 0.
        assert!(one
            .variance
            .unwrap()
            .iter()
            .all(|v| v.x > 1e-4 && v.y > 1e-5));
    }
}
