//! The deterministic ray march (Kajiya & Von Herzen 1984, §3.2: "sampling the density
//! along the ray"; docs/THEORY.md §4.2, §4.3), written once for every pass that
//! integrates along a ray by quadrature rather than by random sampling.
//!
//! A march covers the non-empty runs of the media along a ray ([`nonempty_runs`]: empty
//! majorant blocks are skipped, every medium's entry and exit is a run end). Each run
//! `[a, b]` is cut into `n = ceil((b - a) / h)` equal steps, and the media are sampled
//! at the `n + 1` step ends, the two run ends pulled inside by a thousandth of a step
//! ([`sample_t`]) so that they see the one-sided value at a box face. On each step:
//!
//! ```text
//! dtau = (sigma_t0 + sigma_t1) dt / 2                                (trapezoid rule)
//! dB   = T [J0 (1 - e^-dtau) + (J1 - J0) ((1 - e^-dtau) / dtau - e^-dtau)]
//! T   *= e^-dtau
//! ```
//!
//! the exact integral of `T sigma_t J` over the step for a source function `J` linear
//! between its ends ([`linear_source_step`]); where one end holds no medium, `J` is taken
//! from the other end. The march stops once `T` falls below a cutoff.
//!
//! What fills the samples is the caller's ([`MarchSamples`]): the eye rays of the
//! two-pass method (`integrator::single_scatter`, and its chunked specialisation
//! `integrator::fast_march`) fill the source function of scattered and emitted light,
//! the film's depth layer fills `J = t`; [`optical_depth`] sums the same trapezoid
//! rule over the same samples.

use glam::Vec3;
use voltrace_core::exp::linear_source_step;
use voltrace_core::{Ray, Rgb};
use voltrace_media::{Intervals, Medium};

/// Which media a query covers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Media {
    /// Every medium.
    All,
    /// Grid media only (analytic ones are handled in closed form by the caller).
    Grids,
}

impl Media {
    #[inline]
    pub(crate) fn covers(self, m: &Medium) -> bool {
        self == Media::All || matches!(m, Medium::Grid(_))
    }
}

/// Most samples one run is cut into: a bound on the work of a single ray, which
/// `single_scatter::check_step_length` keeps every ray under.
pub(crate) const MAX_STEPS_PER_RUN: f32 = 1e7;

/// Collects into `out` the sorted intervals of `[t0, t1]` where some medium may have
/// non-zero density along `ray` (world space). Every medium's entry and exit is an
/// interval end, so no interval holds a jump of sigma_t from a box face inside it.
pub(crate) fn nonempty_runs(
    media: &[Medium],
    which: Media,
    ray: &Ray,
    t0: f32,
    t1: f32,
    out: &mut Vec<(f32, f32)>,
) {
    out.clear();
    let mut covered = 0;
    let mut parts = Intervals::new();
    for medium in media.iter().filter(|m| which.covers(m)) {
        covered += 1;
        match medium {
            Medium::Grid(m) => {
                if m.kappa == 0.0 {
                    continue;
                }
                m.intervals(ray, t0, t1, &mut parts);
                let mray = m.to_medium_ray(ray);
                for &(a, b) in &parts {
                    // Runs are merged within one part only: a part's ends stay run ends.
                    let first = out.len();
                    for seg in m.density.majorant().segments(&mray, a, b) {
                        let (s, e) = (seg.t0.max(a), seg.t1.min(b));
                        if seg.max <= 0.0 || e <= s {
                            continue;
                        }
                        let len = out.len();
                        match out.last_mut() {
                            Some(last) if len > first && s <= last.1 => last.1 = last.1.max(e),
                            _ => out.push((s, e)),
                        }
                    }
                }
            }
            Medium::Analytic(m) => {
                if m.sigma0 > 0.0 {
                    m.intervals(ray, t0, t1, &mut parts);
                    out.extend(parts.iter().copied().filter(|&(a, b)| b > a));
                }
            }
        }
    }
    if covered > 1 && out.len() > 1 {
        // Split the union of all runs at every run end.
        let mut cuts: Vec<f32> = out.iter().flat_map(|&(a, b)| [a, b]).collect();
        cuts.sort_by(f32::total_cmp);
        cuts.dedup();
        let runs = std::mem::take(out);
        for w in cuts.windows(2) {
            let mid = 0.5 * (w[0] + w[1]);
            if w[1] > w[0] && runs.iter().any(|&(a, b)| a <= mid && mid <= b) {
                out.push((w[0], w[1]));
            }
        }
    }
}

/// Exact optical depth of the analytic media along `ray` over `[t0, t1]`.
#[inline]
pub(crate) fn analytic_optical_depth(media: &[Medium], ray: &Ray, t0: f32, t1: f32) -> f32 {
    media
        .iter()
        .filter_map(Medium::as_analytic)
        .map(|m| m.tau(ray, t0, t1))
        .sum()
}

/// Total extinction of the grid media at a world point.
#[inline]
pub(crate) fn grid_sigma_t(media: &[Medium], p: Vec3) -> f32 {
    media
        .iter()
        .filter_map(Medium::as_grid)
        .map(|m| m.sigma_t(p))
        .sum()
}

/// A run `[a, b]` cut into steps no longer than `h`: their number `n` (at least one, at
/// most [`MAX_STEPS_PER_RUN`]) and length.
#[inline]
fn subdivide(a: f32, b: f32, h: f32) -> (usize, f32) {
    let n = ((b - a) / h).ceil().clamp(1.0, MAX_STEPS_PER_RUN) as usize;
    (n, (b - a) / n as f32)
}

/// The `k`-th of `n + 1` sample positions on `[a, b]`; the two ends are pulled inside by
/// a thousandth of a step so that they see the one-sided value at a box face.
#[inline]
fn sample_t(a: f32, b: f32, n: usize, k: usize) -> f32 {
    let dt = (b - a) / n as f32;
    if k == 0 {
        a + 1e-3 * dt
    } else if k == n {
        b - 1e-3 * dt
    } else {
        a + dt * k as f32
    }
}

/// Consecutive sample positions of one run, as [`walk`] hands them out.
pub(crate) struct SampleChunk<'a> {
    /// The positions (ray parameter t).
    pub(crate) ts: &'a [f32],
    /// The run's start and step length.
    pub(crate) a: f32,
    pub(crate) dt: f32,
    /// Index in the run of the first position (0: the chunk opens the run).
    pub(crate) k0: usize,
}

/// The sample positions of a march over `runs`, `per_chunk` (at most `N`) at a time:
/// each run `[a, b]` is cut into `ceil((b - a) / step(a, b))` steps (at least one) and
/// its step ends are handed to `visit` in order, until it returns `false`.
#[inline(always)]
pub(crate) fn walk<const N: usize>(
    runs: &[(f32, f32)],
    per_chunk: usize,
    mut step: impl FnMut(f32, f32) -> f32,
    mut visit: impl FnMut(SampleChunk) -> bool,
) {
    let per_chunk = per_chunk.clamp(1, N);
    let mut ts = [0.0f32; N];
    for &(a, b) in runs {
        let (n, dt) = subdivide(a, b, step(a, b));
        let mut k0 = 0;
        while k0 <= n {
            let count = (n + 1 - k0).min(per_chunk);
            for (i, t) in ts[..count].iter_mut().enumerate() {
                *t = sample_t(a, b, n, k0 + i);
            }
            let chunk = SampleChunk {
                ts: &ts[..count],
                a,
                dt,
                k0,
            };
            if !visit(chunk) {
                return;
            }
            k0 += count;
        }
    }
}

/// The values a march samples, `SLOTS - 1` positions at a time: slot 0 holds the
/// sample before the chunk (the left end of the chunk's first step), slots `1..` the
/// chunk's own.
pub(crate) struct Samples<const SLOTS: usize, const C: usize> {
    /// Extinction integrated by the trapezoid rule.
    pub(crate) sigma_t: [f32; SLOTS],
    /// With [`MarchSamples::EXACT_TAU`]: the total extinction, also of the media whose
    /// optical depth is exact, which says where medium is.
    pub(crate) sigma_total: [f32; SLOTS],
    /// The source function J, per colour channel.
    pub(crate) j: [[f32; SLOTS]; C],
}

/// What a march samples: the caller's extinction and source function.
pub(crate) trait MarchSamples<const SLOTS: usize, const C: usize> {
    /// Whether some media's optical depth over a step is added exactly
    /// ([`Self::exact_tau`]) rather than sampled.
    const EXACT_TAU: bool = false;

    /// Writes extinction and source function at the positions `ts` into slots
    /// `1..=ts.len()` of `out` (and [`Samples::sigma_total`] with
    /// [`Self::EXACT_TAU`]).
    fn fill(&mut self, ts: &[f32], out: &mut Samples<SLOTS, C>);

    /// Told before each chunk's fill: the transmittance marched so far, and whether the
    /// chunk opens a run (its first sample then ends no step).
    #[inline(always)]
    fn begin_chunk(&mut self, _transmittance: f32, _run_start: bool) {}

    /// The exactly integrated optical depth over `[t0, t1]`.
    #[inline(always)]
    fn exact_tau(&mut self, _t0: f32, _t1: f32) -> f32 {
        0.0
    }
}

/// Radiance and transmittance of a march (see the [module docs](self)).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Marched<const C: usize> {
    /// Integral of T sigma_t J, per channel.
    pub(crate) l: [f32; C],
    /// Transmittance over the steps marched.
    pub(crate) tr: f32,
}

impl<const C: usize> Marched<C> {
    /// The radiance as RGB; a single channel stands for all three.
    #[inline(always)]
    pub(crate) fn rgb(&self) -> Rgb {
        Vec3::from_array(std::array::from_fn(|c| self.l[c.min(C - 1)]))
    }
}

/// The march: over `runs`, with step `step(a, b)` on run `[a, b]`, samples from
/// `samples` `SLOTS - 1` at a time, each step by the trapezoid rule for extinction and
/// [`linear_source_step`] for the source; stops once the transmittance falls below
/// `min_transmittance`.
#[inline(always)]
pub(crate) fn march<const SLOTS: usize, const C: usize, S: MarchSamples<SLOTS, C>>(
    runs: &[(f32, f32)],
    step: impl FnMut(f32, f32) -> f32,
    min_transmittance: f32,
    samples: &mut S,
) -> Marched<C> {
    let mut v = Samples {
        sigma_t: [0.0; SLOTS],
        sigma_total: [0.0; SLOTS],
        j: [[0.0; SLOTS]; C],
    };
    let mut tr = 1.0f32;
    let mut l = [0.0f32; C];
    walk::<SLOTS>(runs, SLOTS - 1, step, |chunk| {
        let count = chunk.ts.len();
        samples.begin_chunk(tr, chunk.k0 == 0);
        samples.fill(chunk.ts, &mut v);
        // Step i runs from slot i - 1 to slot i; a run's first sample ends no step.
        let first = if chunk.k0 == 0 { 2 } else { 1 };
        let dt = chunk.dt;
        let mut absorbed = [0.0f32; SLOTS];
        let mut slope = [0.0f32; SLOTS];
        let mut e = [1.0f32; SLOTS];
        if S::EXACT_TAU {
            for i in 1..SLOTS {
                let mut dtau = trapezoid(v.sigma_t[i - 1], v.sigma_t[i], dt);
                if (first..=count).contains(&i) {
                    // Step i runs from sample k0 + i - 2 to k0 + i - 1.
                    let t0 = chunk.a + dt * (chunk.k0 + i - 2) as f32;
                    dtau += samples.exact_tau(t0, t0 + dt);
                }
                (absorbed[i], slope[i], e[i]) = linear_source_step(dtau);
            }
        } else {
            // This loop vectorizes; the accumulation after it is serial.
            for i in 1..SLOTS {
                let dtau = trapezoid(v.sigma_t[i - 1], v.sigma_t[i], dt);
                (absorbed[i], slope[i], e[i]) = linear_source_step(dtau);
            }
        }
        let present = if S::EXACT_TAU {
            &v.sigma_total
        } else {
            &v.sigma_t
        };
        for i in first..=count {
            // A step with medium (1 - e^-dtau > 0 exactly where dtau > 0; a thin step's
            // e rounds to 1 in f32, its in-scattering does not vanish).
            if absorbed[i] > 0.0 {
                for (c, l) in l.iter_mut().enumerate() {
                    let (j0, j1) = (v.j[c][i - 1], v.j[c][i]);
                    let ja = if present[i - 1] > 0.0 { j0 } else { j1 };
                    let jb = if present[i] > 0.0 { j1 } else { j0 };
                    *l += tr * (ja * absorbed[i] + (jb - ja) * slope[i]);
                }
                tr *= e[i];
                if tr < min_transmittance {
                    return false;
                }
            }
        }
        v.sigma_t[0] = v.sigma_t[count];
        v.sigma_total[0] = v.sigma_total[count];
        for c in &mut v.j {
            c[0] = c[count];
        }
        true
    });
    Marched { l, tr }
}

/// The optical depth of a step of length `dt` between extinctions `s0` and `s1`.
#[inline(always)]
fn trapezoid(s0: f32, s1: f32, dt: f32) -> f32 {
    0.5 * (s0 + s1) * dt
}

/// Optical depth tau = integral of sigma_t along `ray` over `[t0, t1]`: the grid
/// media by the composite trapezoid rule over the march's samples (the same runs,
/// subdivision and positions), with steps no longer than `h` (world units, error
/// O(h^2)), the analytic media exactly (`Media::All`) or not at all (`Media::Grids`).
pub fn optical_depth(media: &[Medium], which: Media, ray: &Ray, t0: f32, t1: f32, h: f32) -> f32 {
    let mut runs = Vec::new();
    nonempty_runs(media, Media::Grids, ray, t0, t1, &mut runs);
    let mut tau = match which {
        Media::All => analytic_optical_depth(media, ray, t0, t1) as f64,
        Media::Grids => 0.0f64,
    };
    // The march's samples of each run (one at a time: nothing else is computed there).
    for (a, b) in runs {
        let (n, dt) = subdivide(a, b, h);
        let at = |k| grid_sigma_t(media, ray.at(sample_t(a, b, n, k))) as f64;
        let mut sum = 0.5 * (at(0) + at(n));
        for k in 1..n {
            sum += at(k);
        }
        tau += sum * dt as f64;
    }
    tau as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use voltrace_core::{Bounds3, DenseGrid, PhaseFunction};
    use voltrace_media::GridMedium;

    fn boxed(sigma: f32, min: Vec3, max: Vec3) -> Medium {
        let g = DenseGrid::constant(1.0, Bounds3::new(min, max)).unwrap();
        Medium::Grid(
            GridMedium::new(g.into(), sigma, Vec3::ONE, PhaseFunction::Isotropic, None).unwrap(),
        )
    }

    #[test]
    fn transmittance_of_homogeneous_box_is_exp_minus_sigma_d() {
        let media = [boxed(3.0, Vec3::ZERO, Vec3::ONE)];
        let dir = Vec3::new(0.3, 0.2, 1.0).normalize();
        let ray = Ray::new(Vec3::new(0.2, 0.3, -1.0), dir);
        let (a, b) = media[0]
            .world_bounds()
            .intersect(&ray, 0.0, f32::INFINITY)
            .unwrap();
        let tau = optical_depth(&media, Media::All, &ray, 0.0, 10.0, 0.01);
        let want = (-3.0 * (b - a)).exp();
        let got = (-tau).exp();
        assert!(
            ((got - want) / want).abs() < 1e-4,
            "T = {got}, exp(-sigma d) = {want}"
        );
    }

    #[test]
    fn overlapping_media_add() {
        let a = boxed(1.0, Vec3::ZERO, Vec3::ONE);
        let b = boxed(2.0, Vec3::new(0.5, 0.0, 0.0), Vec3::new(1.5, 1.0, 1.0));
        let ray = Ray::new(Vec3::new(-1.0, 0.5, 0.5), Vec3::X);
        // 0.5 of sigma 1, 0.5 of sigma 3, 0.5 of sigma 2.
        let tau = optical_depth(&[a, b], Media::All, &ray, 0.0, 10.0, 0.01);
        assert!((tau - 3.0).abs() < 1e-4, "{tau}");
    }

    /// A constant medium over [0, len] and a constant source J.
    struct Uniform {
        sigma_t: f32,
        j: f32,
        len: f32,
    }

    impl<const SLOTS: usize> MarchSamples<SLOTS, 1> for Uniform {
        fn fill(&mut self, ts: &[f32], out: &mut Samples<SLOTS, 1>) {
            for (i, &t) in ts.iter().enumerate() {
                let inside = (0.0..=self.len).contains(&t);
                out.sigma_t[i + 1] = if inside { self.sigma_t } else { 0.0 };
                out.j[0][i + 1] = self.j;
            }
        }
    }

    /// A constant source in a homogeneous run gives J (1 - e^-tau), however the run is
    /// chunked; the march stops at the cutoff.
    #[test]
    fn uniform_source_gives_j_times_one_minus_transmittance() {
        let runs = [(0.0f32, 2.0f32)];
        let mut u = Uniform {
            sigma_t: 1.5,
            j: 0.7,
            len: 2.0,
        };
        let want_tr = (-3.0f64).exp();
        for m in [
            march::<2, 1, _>(&runs, |_, _| 0.01, 0.0, &mut u),
            march::<17, 1, _>(&runs, |_, _| 0.01, 0.0, &mut u),
        ] {
            let tr = m.tr as f64;
            assert!(((tr - want_tr) / want_tr).abs() < 1e-4, "T = {tr}");
            let want_l = 0.7 * (1.0 - tr);
            assert!((m.l[0] as f64 - want_l).abs() < 1e-5, "{:?}", m.l);
        }
        let stopped = march::<17, 1, _>(&runs, |_, _| 0.01, 0.5, &mut u);
        assert!(stopped.tr < 0.5 && stopped.tr > 0.5 * (-0.015f32).exp());
    }

    /// Chunked and one-at-a-time marches take the same steps in the same order: the
    /// results agree to the bit.
    #[test]
    fn chunking_does_not_change_the_result() {
        struct Wavy;
        impl<const SLOTS: usize> MarchSamples<SLOTS, 3> for Wavy {
            fn fill(&mut self, ts: &[f32], out: &mut Samples<SLOTS, 3>) {
                for (i, &t) in ts.iter().enumerate() {
                    out.sigma_t[i + 1] = (3.0 * t).sin().max(0.0) * 2.0;
                    for c in 0..3 {
                        out.j[c][i + 1] = 1.0 + t * c as f32;
                    }
                }
            }
        }
        let runs = [(0.1f32, 1.3f32), (2.0, 4.7)];
        let one = march::<2, 3, _>(&runs, |a, b| (b - a) / 37.0, 1e-3, &mut Wavy);
        let chunked = march::<17, 3, _>(&runs, |a, b| (b - a) / 37.0, 1e-3, &mut Wavy);
        assert_eq!(one.l, chunked.l);
        assert_eq!(one.tr, chunked.tr);
    }

    /// A step's exact optical depth adds to the sampled one: an exact-only medium of
    /// rate 2 over [0, 1] transmits e^-2.
    #[test]
    fn exact_optical_depth_enters_every_step() {
        struct Exact;
        impl<const SLOTS: usize> MarchSamples<SLOTS, 1> for Exact {
            const EXACT_TAU: bool = true;
            fn fill(&mut self, ts: &[f32], out: &mut Samples<SLOTS, 1>) {
                for i in 0..ts.len() {
                    out.sigma_t[i + 1] = 0.0;
                    out.sigma_total[i + 1] = 2.0;
                    out.j[0][i + 1] = 1.0;
                }
            }
            fn exact_tau(&mut self, t0: f32, t1: f32) -> f32 {
                2.0 * (t1 - t0)
            }
        }
        let m = march::<2, 1, _>(&[(0.0, 1.0)], |_, _| 0.1, 0.0, &mut Exact);
        assert!((m.tr - (-2.0f32).exp()).abs() < 1e-6, "{}", m.tr);
        assert!((m.l[0] - (1.0 - (-2.0f32).exp())).abs() < 1e-6, "{:?}", m.l);
    }
}
