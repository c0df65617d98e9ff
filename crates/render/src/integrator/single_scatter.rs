//! The low-albedo two-pass renderer (Kajiya & Von Herzen 1984, §3.2; docs/THEORY.md §4).
//!
//! Pass 1 ([`LightPass`]) stores, per light and medium, the optical depth toward the
//! light. Pass 2 marches each eye ray between lambda1 = max(0, d1) and lambda2 =
//! min(d_global, d2) and evaluates
//!
//! ```text
//! B = integral T(t) sigma_s(t) sum_i p(cos theta_i) E_i(t) exp(-tau_i(t)) dt + T(lambda2) B_behind
//! ```
//!
//! Integration (the paper used Romberg): on each step of length h the extinction is
//! integrated by the trapezoid rule and the source function J = sigma_s S / sigma_t is
//! taken linear between the step's ends; the step's contribution
//! `T0 [J0 (1 - e^-a) + (J1 - J0) ((1 - e^-a)/a - e^-a)]`, a = dtau, is then exact. The
//! scheme is second order in h, stays stable in optically thick steps, and its error
//! is set by `render.step` (in voxels). Empty majorant blocks are skipped and rays stop
//! once T < `render.min_transmittance`.
//!
//! Scene file: `[render] integrator = "single_scatter"` (the default).

use super::fast_march::FastMarch;
use super::forward_peak::ForwardPeak;
use super::p1::{DirectSplit, P1Solution};
use super::RenderStats;
use crate::light_grid::LightPass;
use crate::march::{
    analytic_optical_depth, march, nonempty_runs, optical_depth, MarchSamples, Media, Samples,
    MAX_STEPS_PER_RUN,
};
use crate::pixels::render_pixels;
use crate::settings::MIN_STEP_CELLS;
use crate::{Film, RenderError, RenderSettings, Scene};
use glam::Vec3;
use std::sync::atomic::AtomicBool;
use std::time::Instant;
use voltrace_core::{PhaseFunction, Ray, Rgb};
use voltrace_media::{DirectionalLight, Light, Medium};

/// The two-pass single-scattering integrator.
#[derive(Clone, Copy, Debug, Default)]
pub struct SingleScatter;

/// Per-row counters.
#[derive(Default)]
struct Counts {
    density: u64,
    light: u64,
}

impl std::ops::AddAssign for Counts {
    fn add_assign(&mut self, o: Self) {
        self.density += o.density;
        self.light += o.light;
    }
}

/// Per-row scratch buffers.
#[derive(Default)]
struct Scratch {
    runs: Vec<(f32, f32)>,
    phase: Vec<[f32; 2]>,
}

impl SingleScatter {
    pub(crate) fn render(
        &self,
        scene: &Scene,
        settings: &RenderSettings,
        progress: &(dyn Fn(usize) + Sync),
        cancel: &AtomicBool,
    ) -> Result<(Film, RenderStats), RenderError> {
        let (pass, light_pass_seconds) = timed_light_pass(scene, settings, cancel)?;
        let (film, stats) = self.eye_pass_with(
            scene,
            settings,
            &pass,
            None,
            progress,
            cancel,
            &mut |_, _| {},
        );
        Ok((
            film,
            RenderStats {
                light_pass_seconds,
                light_grid_coarsened: pass.coarsened,
                ..stats
            },
        ))
    }

    /// Pass 2 alone, with light grids from [`LightPass::build`] (step
    /// [`step_length`]). Settings are assumed valid.
    pub fn eye_pass(
        &self,
        scene: &Scene,
        settings: &RenderSettings,
        pass: &LightPass,
        progress: &(dyn Fn(usize) + Sync),
    ) -> (Film, RenderStats) {
        self.eye_pass_with(
            scene,
            settings,
            pass,
            None,
            progress,
            &AtomicBool::new(false),
            &mut |_, _| {},
        )
    }

    /// Pass 2, adding the multiply-scattered light of a P1 solution when given; stops
    /// early (keeping the samples done) once `cancel` is set. `on_pass` gets the image
    /// of the samples done after each pass but the last.
    #[allow(clippy::too_many_arguments)]
    pub fn eye_pass_with(
        &self,
        scene: &Scene,
        settings: &RenderSettings,
        pass: &LightPass,
        p1: Option<&P1Solution>,
        progress: &(dyn Fn(usize) + Sync),
        cancel: &AtomicBool,
        on_pass: &mut dyn FnMut(&Film, usize),
    ) -> (Film, RenderStats) {
        let start = Instant::now();
        // P1 lights the medium without a uniform sky it takes as ambient light.
        let base = match p1 {
            Some(s) if s.has_ambient() => super::p1::ambient::without_uniform_sky(scene),
            _ => std::borrow::Cow::Borrowed(scene),
        };
        let lit = base.with_directions(
            settings.light_grid.sky_directions,
            settings.light_grid.area_light_points,
        );
        let eye = EyeRays::new(&lit, scene, pass, p1, settings);
        let (film, counts, done) = render_pixels(
            &scene.camera,
            settings,
            false,
            progress,
            cancel,
            on_pass,
            |ray, _rng, scratch: &mut Scratch, c: &mut Counts| eye.li(ray, 0, scratch, c),
        );
        let stats = RenderStats {
            rays: (settings.pixels() * settings.spp) as u64,
            density_lookups: counts.density + pass.density_lookups,
            light_lookups: counts.light,
            eye_pass_seconds: start.elapsed().as_secs_f64(),
            samples_done: done.samples,
            interrupted: done.interrupted,
            fast_march: eye.fast.is_some(),
            ..RenderStats::default()
        };
        (film, stats)
    }
}

/// The phase factors of a directional light seen along `wo`: the phase function (times
/// P1's weight of the light scattered once) and P1's smooth phase p*, each seen through
/// the light's disk where it is wide ([`DirectionalLight::phase_spread`]: the
/// directions that stand for a sky).
#[inline]
pub(super) fn directional_phase(
    phase: &PhaseFunction,
    d: &DirectionalLight,
    wo: Vec3,
    direct: &DirectSplit,
    peak: Option<&ForwardPeak>,
) -> [f32; 2] {
    match (d.phase_spread(), peak) {
        // P1's delta-scaled medium: a sky's directions scatter with p* alone; its
        // forward peak passes through (the sky behind is seen with T*).
        (Some(_), _) if direct.decay > 0.0 => {
            let p_star = direct.smooth_phase(wo, d.direction);
            [p_star, p_star]
        }
        (None, _) => [
            phase.eval(wo, d.direction) * direct.weight,
            direct.smooth_phase(wo, d.direction),
        ],
        (Some(_), Some(peak)) => [peak.smooth_phase(wo, d.direction), 0.0],
        (Some(spread), _) => [
            phase.spread(spread).eval(wo, d.direction) * direct.weight,
            direct.spread(spread).smooth_phase(wo, d.direction),
        ],
    }
}

/// Everything pass 2 needs, shared by every pixel.
struct EyeRays<'a> {
    /// The scene as lit: skies and environment maps as directional lights.
    scene: &'a Scene,
    /// The scene as given, whose environment rays that leave it see.
    seen: &'a Scene,
    pass: &'a LightPass,
    p1: Option<&'a P1Solution>,
    settings: &'a RenderSettings,
    /// The march step inside each medium.
    steps: Vec<f32>,
    /// The step of shadow-ray marches (the finest of all media).
    h: f32,
    /// Whether one grid medium holds all grid extinction, so its light grid (read at
    /// the shadow ray's entry into its box) gives any point's optical depth.
    single_grid: Option<usize>,
    /// The specialised march, where the scene allows it.
    fast: Option<FastMarch<'a>>,
    /// The forward peak's light from behind (under a sky).
    peak: Option<ForwardPeak>,
}

impl<'a> EyeRays<'a> {
    fn new(
        scene: &'a Scene,
        seen: &'a Scene,
        pass: &'a LightPass,
        p1: Option<&'a P1Solution>,
        settings: &'a RenderSettings,
    ) -> Self {
        let direct = p1.map_or(DirectSplit::IDENTITY, |s| s.direct);
        let k = settings.light_grid.sky_directions;
        let peak = match (p1, direct.decay > 0.0) {
            // P1 under a sky: the forward peak is the scaled medium's transmission.
            (Some(s), true) => ForwardPeak::of(scene, seen, Some(direct.decay), k, s.has_ambient()),
            (None, _) => ForwardPeak::of(scene, seen, None, k, false),
            (Some(_), false) => None,
        };
        let grids: Vec<usize> = (0..scene.media.len())
            .filter(|&i| scene.media[i].as_grid().is_some())
            .collect();
        Self {
            scene,
            seen,
            pass,
            p1,
            settings,
            steps: scene
                .media
                .iter()
                .map(|m| medium_step(m, settings))
                .collect(),
            h: step_length(scene, settings),
            single_grid: (grids.len() == 1).then(|| grids[0]),
            fast: if settings.fast_march && peak.is_none() {
                FastMarch::new(scene, pass, p1)
            } else {
                None
            },
            peak,
        }
    }

    /// Radiance arriving along `ray` (unit direction) and its transmittance through the
    /// media: the media up to the nearest surface (lambda2 = min(d_global, d2), paper
    /// §3.2), then the surface's shading or the background. The transmittance is 0 for
    /// camera rays that end on a surface (alpha 1).
    fn li(&self, ray: &Ray, depth: u32, s: &mut Scratch, counts: &mut Counts) -> (Rgb, f32) {
        let hit = self.scene.surfaces.geometry.intersect(ray, f32::INFINITY);
        let t_max = hit.map_or(f32::INFINITY, |h| h.t);
        let (l, tr) = self.march(ray, t_max, s, counts);
        let through = self.peak.as_ref().map_or(Vec3::splat(tr), |p| p.behind(tr));
        match hit {
            None => {
                let peak = self.peak.as_ref().map_or(Vec3::ZERO, |p| {
                    p.sky_behind(tr, ray.d, || self.seen.environment_radiance(ray.d))
                });
                (l + tr * self.seen.seen_radiance(ray.d) + peak, tr)
            }
            Some(h) => {
                let behind = if tr > 0.0 {
                    self.shade(&h, -ray.d, depth, s, counts)
                } else {
                    Vec3::ZERO
                };
                (l + through * behind, 0.0)
            }
        }
    }

    /// Light leaving a surface point toward `wo`: direct light through the non-delta
    /// lobes (diffuse, rough, a plastic's base; shadowed by surfaces and attenuated by
    /// the media), Whitted recursion along delta lobes (mirrors, glass, a smooth
    /// coating) up to `render.specular_depth`.
    fn shade(
        &self,
        hit: &voltrace_geometry::SurfaceHit,
        wo: Vec3,
        depth: u32,
        s: &mut Scratch,
        counts: &mut Counts,
    ) -> Rgb {
        let scene = self.scene;
        // An area light's own radiance (it is a point light set in `scene`).
        let emitted = self
            .seen
            .area_light(hit.surface)
            .map_or(Vec3::ZERO, |a| a.radiance_toward(hit.n, wo));
        let Some(material) = scene.surfaces.material_at(hit) else {
            return emitted;
        };
        if scene.surfaces.seen_from_behind(hit, wo) {
            return emitted;
        }
        let n = hit.shading_n;
        let mut l = emitted;
        // Delta lobes (mirrors, glass, a smooth coating): followed, by Whitted recursion.
        if depth < self.settings.specular_depth {
            for lobe in material.specular_lobes(wo, n).into_iter().flatten() {
                if lobe.weight.max_element() > 0.0 {
                    let (li, _) = self.li(&Ray::new(hit.p, lobe.wi), depth + 1, s, counts);
                    l += lobe.weight * li;
                }
            }
        }
        if material.is_specular() {
            return l;
        }
        // The other lobes: direct light only.
        for (li, light) in scene.lights.iter().enumerate() {
            let ls = light.sample(hit.p);
            // By the shading normal alone, as the path tracer (and Mitsuba 3).
            let f = material.eval_cos(wo, ls.wi, n);
            if f == Vec3::ZERO {
                continue;
            }
            let shadow = Ray::new(hit.p, ls.wi);
            let through = scene.surfaces.transmittance(&shadow, ls.distance);
            if through == Vec3::ZERO {
                continue;
            }
            let tau = self.tau_to_light(&shadow, ls.distance, li, counts);
            l += f * through * ls.irradiance * (-tau).exp();
        }
        l
    }

    /// Optical depth of every medium along a shadow ray toward light `li`: from the light
    /// grid where one grid medium holds all grid extinction (read where the ray enters
    /// its box, which lies on the same ray to the light), analytic media exactly, and a
    /// march otherwise.
    fn tau_to_light(&self, ray: &Ray, distance: f32, li: usize, counts: &mut Counts) -> f32 {
        let scene = self.scene;
        let analytic = analytic_optical_depth(&scene.media, ray, 0.0, distance);
        let Some(mi) = self.single_grid else {
            return analytic
                + optical_depth(&scene.media, Media::Grids, ray, 0.0, distance, self.h);
        };
        let Medium::Grid(m) = &scene.media[mi] else {
            return analytic;
        };
        let Some((t_in, _)) = m.interval(ray, 0.0, distance) else {
            return analytic;
        };
        counts.light += 1;
        analytic + self.pass.grids[mi][li].media_tau_at(m.to_medium(ray.at(t_in)))
    }

    /// Radiance emitted and in-scattered by the media along `ray` over `[0, t_max]`, and
    /// their transmittance.
    fn march(
        &self,
        ray: &Ray,
        t_max: f32,
        scratch: &mut Scratch,
        counts: &mut Counts,
    ) -> (Rgb, f32) {
        let (scene, pass, p1, settings, steps) = (
            self.scene,
            self.pass,
            self.p1,
            self.settings,
            &self.steps[..],
        );
        let (runs, phase) = (&mut scratch.runs, &mut scratch.phase);
        nonempty_runs(&scene.media, Media::All, ray, 0.0, t_max, runs);
        if let Some(fast) = &self.fast {
            let (l, tr, density, light) =
                fast.march(ray, runs, steps[0], settings.min_transmittance);
            counts.density += density;
            counts.light += light;
            return (l, self.true_transmittance(tr));
        }
        if runs.is_empty() {
            return (Vec3::ZERO, 1.0);
        }
        let wo = -ray.d;
        // The phase function toward each directional light is constant along the ray
        // (with P1's weight of the light scattered once, delta_scaling.rs).
        let direct = self.p1.map_or(DirectSplit::IDENTITY, |s| s.direct);
        phase.clear();
        for medium in &scene.media {
            phase.extend(scene.lights.iter().map(|light| match light {
                Light::Directional(d) => {
                    directional_phase(medium.phase(), d, wo, &direct, self.peak.as_ref())
                }
                _ => [f32::NAN; 2],
            }));
        }
        let mut samples = EyeSamples {
            scene,
            pass,
            p1,
            ray,
            wo,
            phase: &phase[..],
            analytic: scene.media.iter().any(|m| m.as_analytic().is_some()),
            tau_eye: 0.0,
            run_start: true,
            t_before: 0.0,
            counts,
        };
        // The finest step of the media present on a run.
        let step = |a: f32, b: f32| {
            let mid = ray.at(0.5 * (a + b));
            let h = scene
                .media
                .iter()
                .zip(steps)
                .filter(|(m, _)| m.world_bounds().contains(mid))
                .map(|(_, &h)| h)
                .fold(f32::INFINITY, f32::min);
            if h.is_finite() {
                h
            } else {
                steps.iter().copied().fold(f32::INFINITY, f32::min)
            }
        };
        let marched = march::<2, 3, _>(runs, step, settings.min_transmittance, &mut samples);
        (marched.rgb(), self.true_transmittance(marched.tr))
    }

    /// The transmittance of the media from the one marched: P1's scaled medium
    /// (delta_scaling.rs) has a lower extinction than the true one, whose transmittance
    /// the background, surfaces and alpha see.
    #[inline]
    fn true_transmittance(&self, tr: f32) -> f32 {
        match self.p1 {
            Some(s) if s.direct.decay != 0.0 => tr.powf(1.0 + s.direct.decay),
            _ => tr,
        }
    }
}

/// The general eye march's samples, one at a time: [`source`] at each position; the
/// analytic media's optical depth over each step exactly.
struct EyeSamples<'a, 'c> {
    scene: &'a Scene,
    pass: &'a LightPass,
    p1: Option<&'a P1Solution>,
    ray: &'a Ray,
    wo: Vec3,
    phase: &'a [[f32; 2]],
    analytic: bool,
    /// The eye's optical depth marched before the chunk (P1's split of the light
    /// scattered once, delta_scaling.rs; 0 without it).
    tau_eye: f32,
    /// Whether the chunk opens a run, and the position of the sample before it.
    run_start: bool,
    t_before: f32,
    counts: &'c mut Counts,
}

impl MarchSamples<2, 3> for EyeSamples<'_, '_> {
    const EXACT_TAU: bool = true;

    #[inline(always)]
    fn fill(&mut self, ts: &[f32], out: &mut Samples<2, 3>) {
        for (i, &t) in ts.iter().enumerate() {
            // The eye's optical depth to this sample: the march's, and this step's
            // trapezoid (completed in `source`).
            let eye = EyeDepth {
                before: self.tau_eye,
                sigma_before: out.sigma_t[i],
                dt: if i == 0 && self.run_start {
                    0.0
                } else {
                    t - if i == 0 { self.t_before } else { ts[i - 1] }
                },
            };
            self.t_before = t;
            let (sigma_grid, sigma_t, j) = source(
                self.scene,
                self.pass,
                self.p1,
                self.ray.at(t),
                EyeSide {
                    wo: self.wo,
                    phase: self.phase,
                    depth: eye,
                },
                self.counts,
            );
            out.sigma_t[i + 1] = sigma_grid;
            out.sigma_total[i + 1] = sigma_t;
            for c in 0..3 {
                out.j[c][i + 1] = j[c];
            }
        }
    }

    #[inline(always)]
    fn begin_chunk(&mut self, transmittance: f32, run_start: bool) {
        if self.p1.is_some_and(|s| s.direct.decay != 0.0) {
            self.tau_eye = -transmittance.max(f32::MIN_POSITIVE).ln();
            self.run_start = run_start;
        }
    }

    #[inline(always)]
    fn exact_tau(&mut self, t0: f32, t1: f32) -> f32 {
        if self.analytic {
            analytic_optical_depth(&self.scene.media, self.ray, t0, t1)
        } else {
            0.0
        }
    }
}

/// What the sample's source depends on along the eye ray: the direction to the eye,
/// the phase function's values toward the directional lights, and the eye's optical
/// depth.
#[derive(Clone, Copy)]
struct EyeSide<'a> {
    wo: Vec3,
    phase: &'a [[f32; 2]],
    depth: EyeDepth,
}

/// The eye's optical depth to a sample, in parts: the march's before the step, and the
/// step's extinction before it and length (its trapezoid ends at the sample's).
#[derive(Clone, Copy)]
struct EyeDepth {
    before: f32,
    sigma_before: f32,
    dt: f32,
}

/// Pass 1 at the march step of `settings`, and the seconds it took.
pub(super) fn timed_light_pass(
    scene: &Scene,
    settings: &RenderSettings,
    cancel: &AtomicBool,
) -> Result<(LightPass, f64), RenderError> {
    let start = Instant::now();
    let h = step_length(scene, settings);
    let pass = LightPass::build_interruptible(scene, &settings.light_grid, h, cancel)?;
    Ok((pass, start.elapsed().as_secs_f64()))
}

/// The finest march step in scene units over all media (`render.step_length`, else
/// `render.step` voxels of a grid or feature lengths of an analytic medium): the step
/// of pass 1's marches.
pub fn step_length(scene: &Scene, settings: &RenderSettings) -> f32 {
    scene
        .media
        .iter()
        .map(|m| medium_step(m, settings))
        .fold(f32::INFINITY, f32::min)
}

/// `render.step_length` against the media: at least a thousandth of each medium's
/// voxel (or feature length), the bound `render.step` has, so that no march takes more
/// than about a thousand steps a voxel.
pub fn check_step_length(scene: &Scene, settings: &RenderSettings) -> Result<(), RenderError> {
    let Some(h) = settings.step_length else {
        return check_steps_per_ray(scene, settings);
    };
    let finest = scene
        .media
        .iter()
        .map(|m| match m {
            Medium::Grid(g) => g.voxel_length(MIN_STEP_CELLS),
            Medium::Analytic(a) => a.feature_length(),
        })
        .fold(f32::INFINITY, f32::min);
    if finest.is_finite() && h < 1e-3 * finest {
        return Err(RenderError::Settings {
            key: "render.step_length",
            message: format!(
                "{h:e}: below a thousandth of the finest voxel ({finest}); use render.step (voxels) or a longer step_length"
            ),
        });
    }
    check_steps_per_ray(scene, settings)
}

/// The march's steps per ray stay under [`MAX_STEPS_PER_RUN`]: the longest box diagonal
/// over the finest step must not exceed it (a longer run would be cut into coarser
/// steps than asked).
fn check_steps_per_ray(scene: &Scene, settings: &RenderSettings) -> Result<(), RenderError> {
    let longest = scene
        .media
        .iter()
        .map(|m| m.world_bounds().extent().length())
        .fold(0.0f32, f32::max);
    let finest = scene
        .media
        .iter()
        .map(|m| medium_step(m, settings))
        .fold(f32::INFINITY, f32::min);
    let steps = longest / finest;
    if steps > MAX_STEPS_PER_RUN {
        let (key, value) = match settings.step_length {
            Some(h) => ("render.step_length", format!("{h:e}")),
            None => ("render.step", format!("{}", settings.step)),
        };
        return Err(RenderError::Settings {
            key,
            message: format!(
                "{value}: a ray across the media ({longest} long) would take {steps:.2e} steps \
                 of {finest:e}, more than the {MAX_STEPS_PER_RUN:e} a ray may take; use a longer step"
            ),
        });
    }
    Ok(())
}

/// The march step in scene units inside one medium: `render.step_length`, else
/// `render.step` voxels of a grid (axes of fewer than [`MIN_STEP_CELLS`] voxels counted
/// as that many) or `render.step` feature lengths of an analytic medium. Where media
/// overlap, eye rays take the finest step among them.
pub(crate) fn medium_step(m: &Medium, settings: &RenderSettings) -> f32 {
    settings.step_length.unwrap_or_else(|| {
        settings.step
            * match m {
                Medium::Grid(g) => g.voxel_length(MIN_STEP_CELLS),
                Medium::Analytic(a) => a.feature_length(),
            }
    })
}

/// The grid media's extinction, the total extinction and the source function
/// J = sigma_s S / sigma_t at `p`, where S is the single-scattered light
/// `sum_i p(theta_i) E_i exp(-tau_i)`; `wo` points to the eye.
/// `phase[medium * lights + light]` holds the phase value of each directional light.
#[inline]
fn source(
    scene: &Scene,
    pass: &LightPass,
    p1: Option<&P1Solution>,
    p: Vec3,
    eye_side: EyeSide,
    counts: &mut Counts,
) -> (f32, f32, Rgb) {
    let EyeSide {
        wo,
        phase,
        depth: eye,
    } = eye_side;
    let n_lights = scene.lights.len();
    let direct = p1.map_or(DirectSplit::IDENTITY, |s| s.direct);
    let mut sigma_grid = 0.0f32;
    let mut sigma_t = 0.0f32;
    let mut eta = Vec3::ZERO;
    for (mi, medium) in scene.media.iter().enumerate() {
        // Extinction, and the point in the space of the medium's light grids.
        let (st, pm) = match medium {
            Medium::Grid(m) => {
                let pm = m.to_medium(p);
                counts.density += 1;
                (m.kappa * m.density.sample(pm), pm)
            }
            Medium::Analytic(m) => (m.sigma_t(p), p),
        };
        if st <= 0.0 {
            continue;
        }
        let mut s = Vec3::ZERO;
        let grids = &pass.grids[mi];
        for (li, light) in scene.lights.iter().enumerate() {
            let (irradiance, p_light, tau_analytic) = match light {
                Light::Directional(d) => (
                    d.irradiance,
                    phase[mi * n_lights + li],
                    to_light_analytic(scene, p, d.direction, f32::INFINITY),
                ),
                _ => {
                    let ls = light.sample(p);
                    (
                        ls.irradiance,
                        [
                            medium.phase().eval(wo, ls.wi) * direct.weight,
                            direct.smooth_phase(wo, ls.wi),
                        ],
                        to_light_analytic(scene, p, ls.wi, ls.distance),
                    )
                }
            };
            let tau = grids[li].tau_at(pm) + tau_analytic;
            let tau_eye = eye.before + 0.5 * (eye.sigma_before + st) * eye.dt;
            s += irradiance * direct.source(p_light[0], p_light[1], tau, tau_eye);
            counts.light += 1;
        }
        if let (Some(sol), Medium::Grid(m)) = (p1, medium) {
            // Multiply scattered light (docs/THEORY.md §5.8).
            let wo_m = m
                .medium_from_world()
                .transform_vector3(wo)
                .normalize_or_zero();
            s += sol.in_scattered(pm, wo_m);
        }
        if medium.as_grid().is_some() {
            sigma_grid += st;
        }
        sigma_t += st;
        let (albedo, le) = match medium {
            Medium::Grid(m) => (m.albedo_at(pm), m.emits().then(|| m.le_at(pm))),
            Medium::Analytic(m) => (m.albedo, medium.emits().then_some(m.emission)),
        };
        eta += st * albedo * s;
        if let Some(le) = le {
            // Emission j_e = sigma_a Le (paper §2).
            eta += st * (Vec3::ONE - albedo) * le;
        }
    }
    if sigma_t > 0.0 {
        (sigma_grid, sigma_t, eta / sigma_t)
    } else {
        (0.0, 0.0, Vec3::ZERO)
    }
}

/// Exact optical depth of the analytic media from `p` toward a light along `wi`, up to
/// `distance`.
#[inline]
fn to_light_analytic(scene: &Scene, p: Vec3, wi: Vec3, distance: f32) -> f32 {
    if scene.media.iter().all(|m| m.as_analytic().is_none()) {
        return 0.0;
    }
    analytic_optical_depth(&scene.media, &Ray::new(p, wi), 0.0, distance)
}
