//! Volumetric path tracing: an unbiased Monte Carlo solution of the transfer equation
//! (docs/THEORY.md §2, §7) with all orders of scattering, the reference that measures the paper's
//! approximations (§3.2 single scattering, §4 high albedo).
//!
//! - Free flights by delta tracking (Woodcock et al. 1965) against the piecewise-constant
//!   majorant of the media's block maxima, walked by 3D DDA as in pbrt-v4.
//! - At every scattering event, next-event estimation to every light, with the
//!   transmittance of the shadow ray by ratio tracking (Novák et al. 2014), Russian
//!   roulette on small transmittance.
//! - New directions by sampling the phase function (weight p / pdf = 1); absorption is a
//!   weight (throughput *= albedo, RGB), so grey extinction needs no spectral tracking.
//! - Russian roulette on the throughput after `rr_depth` scattering events, as pbrt-v4:
//!   survive with probability `q = min(1, max_channel(beta))`, the survivor's
//!   `beta /= q`. `beta` starts at 1 and only albedos and BSDF weights (<= 1) multiply
//!   it, so no weight ever exceeds 1 and every next-event term is at most
//!   `E p_max` (transmittance <= 1): a path's estimate is at most its events times that,
//!   at any albedo (the old survival `min(max(beta), 0.95)` raised the weight by
//!   albedo / 0.95 per event above albedo 0.95: kurtosis 1e4-1e6, estimates 3-12
//!   standard errors low on thick slabs, docs/ACCURACY.md). A path whose largest
//!   channel is still 1 (conservative media, white surfaces) is never rouletted: it
//!   ends by escaping or at `max_depth`; "unlimited" depth is [`UNLIMITED_DEPTH`]
//!   events, a guard for conservative media of 1e3 and more mean free paths, where an
//!   unbiased path with weights <= 1 would need ~tau^2 events to escape. Below albedo
//!   0.9995 roulette ends a path before it with probability above 1 - e^-32 (albedo^n),
//!   so the guard leaves such media unbiased in f32.
//! - Emission (j_e = sigma_a Le) by the collision estimator: at every real collision the
//!   path adds throughput * (1 - albedo) * Le.
//! - Rays that escape add the background; directional and point lights are deltas and
//!   are reached by next-event estimation only.
//!
//! Parameters (`[render]`): `integrator = "path"`, `spp`, `max_depth` (scattering events;
//! 1 = single scattering, -1 = unlimited, default -1), `rr_depth` (default 5). The film
//! carries the variance of every pixel's mean, written as EXR layers.

use super::RenderStats;
use crate::pixels::render_pixels;
use crate::tracking::{delta_track, ratio_track};
use crate::{Film, RenderSettings, Scene};
use glam::Vec3;
use rand::Rng as _;
use std::f32::consts::PI;
use std::sync::atomic::AtomicBool;
use std::time::Instant;
use voltrace_core::{rng::Rng, PhaseFunction, Ray, Rgb};
use voltrace_geometry::{BsdfSample, Material};
use voltrace_media::{Light, LightSample};

/// The most scattering events of a path when `max_depth` is unlimited (`None`): 65 536,
/// 20 ms of a path's time; at albedo 0.999 the longest of 1e6 paths on a thick slab had
/// 1.1e4 events.
pub const UNLIMITED_DEPTH: u32 = 1 << 16;

/// The path tracer's parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathTracer {
    /// Most scattering events per path (`None`: unlimited, in practice
    /// 65 536 events).
    pub max_depth: Option<u32>,
    /// Russian roulette on the throughput starts after this many scattering events.
    pub rr_depth: u32,
    /// Light-lobe splitting in forward-scattering media (`PathTracer::lobe_sample`):
    /// the expected number, in [0, 4], of extra next-event flights per medium event,
    /// each in a direction drawn from a Henyey-Greenstein lobe around a light's
    /// direction, combined with the path's own next vertex by multiple importance
    /// sampling; 0 turns it off. Unbiased at any value.
    pub lobe_split: f32,
    /// The probability, in [0, 1), of drawing the path's own next direction from the
    /// light lobe rather than the phase function (one-sample mixture importance
    /// sampling, weight p / ((1 - a) p + a q)); 0 (the default)
    /// turns it off. Unbiased at any value below 1.
    pub lobe_mix: f32,
    /// How lights that rays can also reach (skies, environment maps, area lights) are
    /// estimated: both strategies weighed by the power heuristic (the default), or one
    /// alone (for tests and measurements of the weighting).
    pub strategy: LightStrategy,
}

/// The estimators of the light from skies, environment maps and area lights.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LightStrategy {
    /// Light sampling and the path's own directions, by multiple importance sampling.
    #[default]
    Mis,
    /// Light sampling alone (environment maps drawn from their plain distribution).
    LightOnly,
    /// The path's own directions alone.
    PathOnly,
}

impl Default for PathTracer {
    fn default() -> Self {
        Self {
            max_depth: None,
            rr_depth: 5,
            lobe_split: DEFAULT_LOBE_SPLIT,
            lobe_mix: DEFAULT_LOBE_MIX,
            strategy: LightStrategy::Mis,
        }
    }
}

/// The default [`PathTracer::lobe_split`] (docs/PERFORMANCE.md, "Path tracing
/// forward-scattering clouds").
pub const DEFAULT_LOBE_SPLIT: f32 = 1.0;

/// The default [`PathTracer::lobe_mix`].
/// 0: off. The mixture's weights p / m compound over a path's events (up to
/// 1 / (1 - a) each, and the bounded roulette only ever lowers weights below 1), which
/// gives the estimate a heavy tail: on the HG 0.85 slab of the tests, split + a = 0.1
/// had a per-path kurtosis of 1.7e3 and 4e4 in two runs (split alone 146-256, largest
/// estimate 37 and 125 against 8.5-14), its variance 1.6x and 0.9x below plain NEE's
/// against the split's 2.6x (docs/PERFORMANCE.md).
pub const DEFAULT_LOBE_MIX: f32 = 0.0;

/// The density of the light lobe HG(g) at direction `w` from `p`: the mean over the
/// lights of HG(g; w . w_L).
#[inline]
fn lobe_pdf(scene: &Scene, g: f32, p: Vec3, w: Vec3) -> f32 {
    let lobe = PhaseFunction::HenyeyGreenstein { g };
    let (sum, n) = lobe_lights(scene).fold((0.0f32, 0usize), |(sum, n), l| {
        (sum + lobe.eval(-l.sample(p).wi, w), n + 1)
    });
    sum / n as f32
}

/// The lights a light lobe can aim at: those with one direction from each point (not
/// the sky, an environment map or an area light).
#[inline]
fn lobe_lights(scene: &Scene) -> impl Iterator<Item = &Light> + Clone {
    scene.lights.iter().filter(|l| !l.is_reachable())
}

/// A direction from the light lobe at `p`: a light of [`lobe_lights`] picked by `pick`
/// in [0, 1) (uniformly), then HG(g) about its direction (density [`lobe_pdf`]); `None`
/// without such a light.
#[inline]
fn sample_lobe(scene: &Scene, g: f32, p: Vec3, pick: f32, u: [f32; 2]) -> Option<Vec3> {
    let n = lobe_lights(scene).count();
    let k = ((pick * n as f32) as usize).min(n.checked_sub(1)?);
    let light = lobe_lights(scene).nth(k)?;
    // HG's sample scatters the reverse of its wo: the direction is centred on w_L.
    let lobe = PhaseFunction::HenyeyGreenstein { g };
    lobe.sample(-light.sample(p).wi, u).map(|s| s.wi)
}

/// The power-heuristic weight of a light sample of density `pdf_light` against the
/// path's own direction sampling of density `pdf_path` (Veach 1997): 1 for a light only
/// light sampling reaches (a delta, the sun's disk).
#[inline]
fn light_weight(strategy: LightStrategy, light: &Light, pdf_light: f32, pdf_path: f32) -> f32 {
    if !light.is_reachable() {
        return 1.0;
    }
    match strategy {
        LightStrategy::Mis => power_heuristic(pdf_light, pdf_path),
        LightStrategy::LightOnly => 1.0,
        LightStrategy::PathOnly => 0.0,
    }
}

/// The weight of light that a path's own direction of density `pdf_path` reaches,
/// against light sampling of density `pdf_light` ([`light_weight`]'s complement).
#[inline]
fn path_weight(strategy: LightStrategy, pdf_path: f32, pdf_light: f32) -> f32 {
    match strategy {
        LightStrategy::Mis => power_heuristic(pdf_path, pdf_light),
        LightStrategy::LightOnly => 0.0,
        LightStrategy::PathOnly => 1.0,
    }
}

/// A light sample for `strategy` (light sampling alone draws an environment map from
/// its plain distribution, which covers every direction it lights).
#[inline]
fn sample_light(
    strategy: LightStrategy,
    light: &Light,
    p: Vec3,
    u: [f32; 2],
) -> Option<LightSample> {
    match (strategy, light) {
        (LightStrategy::LightOnly, Light::Envmap(map)) => map.sample_uncompensated(u),
        _ => light.sample_li(p, u),
    }
}

/// The power heuristic's weight of a strategy of density `a` against one of density
/// `b`: a^2 / (a^2 + b^2).
#[inline]
fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 {
        a2 / (a2 + b2)
    } else {
        0.0
    }
}

/// The environment seen by a ray that leaves the scene along `d`, each light weighted
/// against its own light sampling when the direction came from a scattering event of
/// density `pdf` (power heuristic); in full after the camera or a delta bounce.
#[inline]
fn escaped_environment(strategy: LightStrategy, scene: &Scene, d: Vec3, pdf: Option<f32>) -> Rgb {
    scene
        .lights
        .iter()
        .filter(|l| l.is_environment())
        .map(|l| {
            let le = l.escaped_radiance(d);
            match pdf {
                None => le,
                Some(pdf) => le * path_weight(strategy, pdf, l.pdf_li(d)),
            }
        })
        .sum()
}

/// Light-lobe sampling applies where the phase function's mean cosine is at least this
/// (below it the next-event phase factor is too flat to pay).
const LIGHT_LOBE_MIN_G: f32 = 0.5;

/// The least probability that a medium event's shadow ray toward an environment is
/// traced (Russian roulette by its phase value; its weight is at most the inverse).
const MIN_SHADOW_SURVIVAL: f32 = 0.05;

/// Per-row scratch.
#[derive(Default)]
struct Scratch {
    segments: Vec<crate::tracking::Piece>,
}

/// Per-row counters.
#[derive(Default)]
struct Counts {
    density: u64,
    /// Scattering events (media and diffuse surfaces).
    events: u64,
    /// Shadow rays traced by ratio tracking, and their density lookups (part of
    /// `density`).
    shadow_rays: u64,
    shadow_density: u64,
    /// Light-lobe flights that reached a real collision.
    lobe_flights: u64,
    /// Walks stopped at `tracking::MAX_MAJORANT_STEPS`.
    truncated: u64,
    /// Paths stopped at [`UNLIMITED_DEPTH`] events with no `max_depth` set.
    depth_capped: u64,
}

impl std::ops::AddAssign for Counts {
    fn add_assign(&mut self, o: Self) {
        self.density += o.density;
        self.events += o.events;
        self.shadow_rays += o.shadow_rays;
        self.shadow_density += o.shadow_density;
        self.lobe_flights += o.lobe_flights;
        self.truncated += o.truncated;
        self.depth_capped += o.depth_capped;
    }
}

impl PathTracer {
    /// Renders `scene`, calling `on_pass` with the image of the samples done after
    /// each pass but the last (see [`Integrator::render_prepared_progressive`]).
    pub(crate) fn render(
        &self,
        scene: &Scene,
        settings: &RenderSettings,
        progress: &(dyn Fn(usize) + Sync),
        cancel: &AtomicBool,
        on_pass: &mut dyn FnMut(&Film, usize),
    ) -> (Film, RenderStats) {
        let start = Instant::now();
        let (film, counts, done) = render_pixels(
            &scene.camera,
            settings,
            true,
            progress,
            cancel,
            on_pass,
            |ray, rng, s: &mut Scratch, c| self.li(scene, settings.specular_depth, ray, rng, s, c),
        );
        let stats = RenderStats {
            rays: (settings.pixels() * settings.spp) as u64,
            density_lookups: counts.density,
            scattering_events: counts.events,
            shadow_rays: counts.shadow_rays,
            shadow_density_lookups: counts.shadow_density,
            truncated_walks: counts.truncated,
            depth_capped_paths: counts.depth_capped,
            eye_pass_seconds: start.elapsed().as_secs_f64(),
            samples_done: done.samples,
            interrupted: done.interrupted,
            ..RenderStats::default()
        };
        (film, stats)
    }

    /// One path's radiance estimate along `ray`, and whether the camera ray escaped the
    /// media and surfaces unscattered (1) or not (0): an unbiased estimate of its
    /// transmittance (alpha = 1 - it).
    fn li(
        &self,
        scene: &Scene,
        specular_depth: u32,
        camera_ray: &Ray,
        rng: &mut Rng,
        s: &mut Scratch,
        c: &mut Counts,
    ) -> (Rgb, f32) {
        let geometry = &scene.surfaces.geometry;
        let max_depth = self.max_depth.unwrap_or(UNLIMITED_DEPTH);
        // With a sky, a map or an area light, the path goes on one flight past its
        // last event to find the light its own direction reaches (the other half of
        // the light-sampling MIS); without one it ends there.
        let environment = scene.has_reachable_lights();
        let mut ray = *camera_ray;
        let mut beta = Vec3::ONE;
        let mut l = Vec3::ZERO;
        // Scattering events (media and diffuse surfaces), and mirror / glass bounces.
        let mut depth = 0u32;
        let mut specular = 0u32;
        let mut escaped_first = 0.0;
        let sh0 = c.shadow_density;
        let mut lobe_w = 1.0f32;
        // The density of the current ray's direction at its last event (`None`: a
        // camera ray or a delta bounce, which light sampling cannot reach).
        let mut last_pdf: Option<f32> = None;
        // Where that event was: a thin glass pane passed on the way is no event (its
        // transmission is null, as for shadow rays), so an area light's density is
        // taken from there.
        let mut last_vertex = ray.o;
        loop {
            let surface = geometry.intersect(&ray, f32::INFINITY);
            let t_max = surface.map_or(f32::INFINITY, |h| h.t);
            let wo = -ray.d;
            let Ok(flight) = delta_track(scene, &ray, t_max, rng, &mut s.segments, &mut c.density)
            else {
                c.truncated += 1;
                break;
            };
            let (p, phase_or_surface) = match flight {
                Some(hit) => (ray.at(hit.t), Ok(hit.medium)),
                None => match surface {
                    None => {
                        if depth == 0 {
                            if specular == 0 {
                                escaped_first = 1.0;
                            }
                            l += beta * scene.background;
                        }
                        l += beta * escaped_environment(self.strategy, scene, ray.d, last_pdf);
                        break;
                    }
                    Some(h) => {
                        // An emissive surface: its radiance, weighed against light
                        // sampling from the last event.
                        if let Some(area) = scene.area_light(h.surface) {
                            let le = area.radiance_toward(h.n, wo);
                            let w = match last_pdf {
                                None => 1.0,
                                Some(pdf) => {
                                    let pl = area.pdf(last_vertex, h.p, h.n);
                                    path_weight(self.strategy, pdf, pl)
                                }
                            };
                            l += beta * le * w;
                        }
                        (h.p, Err(h))
                    }
                },
            };
            if depth >= max_depth {
                break;
            }
            match phase_or_surface {
                Ok(mi) => {
                    let m = &scene.media[mi];
                    let albedo = m.albedo_at(p);
                    if m.emits() {
                        // Collision estimator of emission: the absorbed fraction emits Le.
                        l += beta * (Vec3::ONE - albedo) * m.le_at(p);
                    }
                    beta *= albedo;
                    depth += 1;
                    c.events += 1;
                    let lobe = self.lobe(m.phase(), scene);
                    // Next-event estimation to every light: the delta lights' term
                    // MIS-weighted against the previous vertex's light-lobe sample
                    // (`lobe_w`, 1 if none), the environment's against this vertex's
                    // own direction.
                    let nee = self.nee_medium(scene, lobe, m.phase(), p, wo, rng, s, c);
                    l += beta * nee * lobe_w;
                    let last = depth >= max_depth;
                    if last && !environment {
                        break;
                    }
                    if let (Some(lobe), true, false) = (lobe, self.lobe_split > 0.0, last) {
                        l += beta * self.lobe_sample(scene, lobe, m.phase(), p, wo, rng, s, c);
                    }
                    if !self.roulette(depth, &mut beta, rng) {
                        break;
                    }
                    let Some((wi, weight, w, pdf)) =
                        self.sample_direction(scene, lobe, m.phase(), p, wo, rng)
                    else {
                        break;
                    };
                    beta *= weight;
                    lobe_w = w;
                    last_pdf = Some(pdf);
                    ray = Ray::new(p, wi);
                    last_vertex = p;
                }
                Err(hit) => {
                    let Some(material) = scene.surfaces.material_at(&hit) else {
                        break;
                    };
                    // The back of a one-sided surface reflects nothing.
                    if scene.surfaces.seen_from_behind(&hit, wo) {
                        break;
                    }
                    // Thin glass: transmitted (with probability 1 - R') the path goes on
                    // undeflected as if the pane were not there, keeping its last
                    // event's density and weights, the estimator light sampling's
                    // shadow rays use; reflected, it is a mirror bounce.
                    if let Material::ThinGlass { .. } = *material {
                        let t = material.thin_transmission(ray.d, hit.shading_n);
                        let pt = 1.0
                            - material.specular_lobes(wo, hit.shading_n)[0]
                                .map_or(0.0, |r| r.weight.x);
                        if rng.gen::<f32>() < pt {
                            beta *= t / pt;
                            ray = Ray::new(p, ray.d);
                            // The light-lobe flights stop at surfaces: the next medium
                            // vertex's next-event term is not weighted against them.
                            lobe_w = 1.0;
                            continue;
                        }
                    }
                    // A surface's next-event term is not split: the next medium
                    // vertex after it is not weighted either.
                    lobe_w = 1.0;
                    let n = hit.shading_n;
                    if material.is_specular() {
                        // Mirror and glass: follow the sampled lobe; not a scattering event.
                        specular += 1;
                        if specular > specular_depth {
                            break;
                        }
                    } else {
                        depth += 1;
                        c.events += 1;
                        for light in &scene.lights {
                            let Some(ls) =
                                sample_light(self.strategy, light, p, [rng.gen(), rng.gen()])
                            else {
                                continue;
                            };
                            // As Mitsuba 3 and pbrt-v4, by the shading normal alone: a
                            // direction below the geometric surface is not refused.
                            let f = material.eval_cos(wo, ls.wi, n);
                            if f == Vec3::ZERO {
                                continue;
                            }
                            let shadow = Ray::new(p, ls.wi);
                            let through = scene.surfaces.transmittance(&shadow, ls.distance);
                            if through == Vec3::ZERO {
                                continue;
                            }
                            let tr = ratio_track(
                                scene,
                                &shadow,
                                ls.distance,
                                rng,
                                &mut s.segments,
                                &mut c.density,
                            )
                            .unwrap_or_else(|_| {
                                c.truncated += 1;
                                0.0
                            });
                            let w = light_weight(
                                self.strategy,
                                light,
                                ls.pdf,
                                material.pdf(wo, ls.wi, n),
                            );
                            l += beta * f * through * ls.irradiance * (tr * w);
                        }
                        let last = depth >= max_depth;
                        if (last && !environment) || !self.roulette(depth, &mut beta, rng) {
                            break;
                        }
                    }
                    let bs = match *material {
                        // The transmission was taken above: here the pane reflects.
                        Material::ThinGlass { .. } => {
                            material.specular_lobes(wo, n)[0].map(|r| BsdfSample {
                                weight: Vec3::ONE,
                                ..r
                            })
                        }
                        _ => material.sample(wo, n, [rng.gen(), rng.gen(), rng.gen()]),
                    };
                    let Some(bs) = bs else {
                        break;
                    };
                    beta *= bs.weight;
                    last_pdf = (!bs.specular).then(|| material.pdf(wo, bs.wi, n));
                    ray = Ray::new(p, bs.wi);
                    last_vertex = p;
                }
            }
        }
        if self.max_depth.is_none() && depth >= max_depth {
            c.depth_capped += 1;
        }
        c.density += c.shadow_density - sh0;
        (l, escaped_first)
    }

    /// Next-event estimation from a medium point `p` (`wo` toward the previous vertex)
    /// to every light: the sum of L p(wo, w_L) T / pdf, T by ratio tracking, each
    /// environment's term weighted against the density of the path's own direction
    /// (power heuristic, [`light_weight`]).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn nee_medium(
        &self,
        scene: &Scene,
        lobe: Option<f32>,
        phase: &PhaseFunction,
        p: Vec3,
        wo: Vec3,
        rng: &mut Rng,
        s: &mut Scratch,
        c: &mut Counts,
    ) -> Rgb {
        let mut l = Vec3::ZERO;
        for light in &scene.lights {
            let Some(ls) = sample_light(self.strategy, light, p, [rng.gen(), rng.gen()]) else {
                continue;
            };
            let phase_value = phase.eval(wo, ls.wi);
            if phase_value <= 0.0 {
                continue;
            }
            // An environment's shadow ray survives with probability of its phase
            // value relative to isotropic scattering: the rest of a forward peak's
            // directions carry little light.
            let survival = if light.is_environment() {
                (phase_value * 4.0 * PI).clamp(MIN_SHADOW_SURVIVAL, 1.0)
            } else {
                1.0
            };
            if survival < 1.0 && rng.gen::<f32>() >= survival {
                continue;
            }
            let shadow = Ray::new(p, ls.wi);
            let through = scene.surfaces.transmittance(&shadow, ls.distance);
            if through == Vec3::ZERO {
                continue;
            }
            c.shadow_rays += 1;
            let tr = ratio_track(
                scene,
                &shadow,
                ls.distance,
                rng,
                &mut s.segments,
                &mut c.shadow_density,
            )
            .unwrap_or_else(|_| {
                c.truncated += 1;
                0.0
            });
            let w = if light.is_reachable() {
                light_weight(
                    self.strategy,
                    light,
                    ls.pdf,
                    self.direction_pdf(scene, lobe, phase, p, wo, ls.wi),
                )
            } else {
                1.0
            };
            l += through * ls.irradiance * (phase_value * tr * w / survival);
        }
        l
    }

    /// The light lobe of a medium event: HG(g) with the phase function's mean cosine g,
    /// where the light lobe applies (`lobe_split` or `lobe_mix` > 0,
    /// g >= [`LIGHT_LOBE_MIN_G`], lights in the scene).
    #[inline]
    fn lobe(&self, phase: &PhaseFunction, scene: &Scene) -> Option<f32> {
        let g = phase.mean_cosine();
        (self.lobe_split + self.lobe_mix > 0.0
            && g >= LIGHT_LOBE_MIN_G
            && lobe_lights(scene).next().is_some())
        .then_some(g.min(0.99))
    }

    /// The light-lobe split: extra estimates of the next vertex's next-event term,
    /// s = `lobe_split` in expectation (floor(s), and one more with probability
    /// frac(s)). Each: a direction w from the light lobe q (HG(g)
    /// centred on a light's direction, a light picked uniformly; q is the mean over
    /// the lights), a free flight along it by delta tracking, and at its real collision
    /// x' the next-event estimate N(x') times albedo(x'), weighted
    /// p(wo, w) / (m(w) + s q(w)), m the density of the path's own direction
    /// ([`Self::sample_direction`]). The path's own next vertex weights its next-event
    /// term by m / (m + s q) on top of its throughput p / m (`lobe_w` in `li`): the
    /// balance heuristic of two strategies, one sample of m and s of q in expectation
    /// (Veach 1997), both giving p N / (m + s q), so the sum is unbiased. A flight that
    /// reaches a surface or escapes adds nothing (the next-event term of a surface
    /// vertex is not split).
    ///
    /// For a sun the lobe is the next vertex's phase factor p(w . w_L): the rare paths
    /// that turn toward the sun near the lit side (the HG peak, 6.5 sr^-1 at g = 0.85,
    /// 80 x isotropic) carried most of the variance; the split draws those directions
    /// at every event without touching the path's throughput.
    #[allow(clippy::too_many_arguments)]
    fn lobe_sample(
        &self,
        scene: &Scene,
        g: f32,
        phase: &PhaseFunction,
        p: Vec3,
        wo: Vec3,
        rng: &mut Rng,
        s: &mut Scratch,
        c: &mut Counts,
    ) -> Rgb {
        // floor(s) flights, and one more with probability frac(s): s in expectation.
        let split = self.lobe_split;
        let flights = split.floor() as u32 + u32::from(rng.gen::<f32>() < split.fract());
        let mut l = Vec3::ZERO;
        for _ in 0..flights {
            l += self.lobe_flight(scene, g, phase, p, wo, rng, s, c);
        }
        l
    }

    /// One flight of the light-lobe split ([`Self::lobe_sample`]).
    #[allow(clippy::too_many_arguments)]
    fn lobe_flight(
        &self,
        scene: &Scene,
        g: f32,
        phase: &PhaseFunction,
        p: Vec3,
        wo: Vec3,
        rng: &mut Rng,
        s: &mut Scratch,
        c: &mut Counts,
    ) -> Rgb {
        let pick = rng.gen::<f32>();
        let Some(w) = sample_lobe(scene, g, p, pick, [rng.gen(), rng.gen()]) else {
            return Vec3::ZERO;
        };
        let pp = phase.eval(wo, w);
        if pp <= 0.0 {
            return Vec3::ZERO;
        }
        let q = lobe_pdf(scene, g, p, w);
        let mix = (1.0 - self.lobe_mix) * pp + self.lobe_mix * q;
        let weight = pp / (mix + self.lobe_split * q);
        let ray = Ray::new(p, w);
        let t_max = scene
            .surfaces
            .geometry
            .intersect(&ray, f32::INFINITY)
            .map_or(f32::INFINITY, |h| h.t);
        let hit = match delta_track(scene, &ray, t_max, rng, &mut s.segments, &mut c.density) {
            Ok(Some(hit)) => hit,
            Ok(None) => return Vec3::ZERO,
            Err(_) => {
                c.truncated += 1;
                return Vec3::ZERO;
            }
        };
        c.lobe_flights += 1;
        let x = ray.at(hit.t);
        let m = &scene.media[hit.medium];
        let lobe = self.lobe(m.phase(), scene);
        m.albedo_at(x) * self.nee_medium(scene, lobe, m.phase(), x, -w, rng, s, c) * weight
    }

    /// The path's next direction from a medium event: from the phase function, or (with
    /// probability a = `lobe_mix`, where the light lobe applies) from the light lobe;
    /// its weight p / m with m = (1 - a) p + a q the mixture's density (at most
    /// 1 / (1 - a)); the MIS weight of the next vertex's next-event term against
    /// the light-lobe split, m / (m + s q); and m.
    #[inline]
    fn sample_direction(
        &self,
        scene: &Scene,
        lobe: Option<f32>,
        phase: &PhaseFunction,
        p: Vec3,
        wo: Vec3,
        rng: &mut Rng,
    ) -> Option<(Vec3, f32, f32, f32)> {
        let Some(g) = lobe else {
            return phase
                .sample(wo, [rng.gen(), rng.gen()])
                .map(|s| (s.wi, 1.0, 1.0, phase.pdf(wo, s.wi)));
        };
        let pick: f32 = rng.gen();
        let wi = if pick < self.lobe_mix {
            sample_lobe(scene, g, p, pick / self.lobe_mix, [rng.gen(), rng.gen()])?
        } else {
            phase.sample(wo, [rng.gen(), rng.gen()])?.wi
        };
        let pp = phase.eval(wo, wi);
        let q = lobe_pdf(scene, g, p, wi);
        let m = (1.0 - self.lobe_mix) * pp + self.lobe_mix * q;
        let a = self.lobe_split;
        (pp > 0.0 && m > 0.0).then(|| (wi, pp / m, m / (m + a * q), m))
    }

    /// The density with which [`Self::sample_direction`] picks `wi`.
    #[inline]
    fn direction_pdf(
        &self,
        scene: &Scene,
        lobe: Option<f32>,
        phase: &PhaseFunction,
        p: Vec3,
        wo: Vec3,
        wi: Vec3,
    ) -> f32 {
        let pp = phase.pdf(wo, wi);
        match lobe {
            Some(g) if self.lobe_mix > 0.0 => {
                (1.0 - self.lobe_mix) * pp + self.lobe_mix * lobe_pdf(scene, g, p, wi)
            }
            _ => pp,
        }
    }

    /// Russian roulette on the throughput after `rr_depth` scattering events, pbrt-v4
    /// style: the path survives with probability `q = min(1, max_channel(beta))` and the
    /// survivor's `beta /= q`, so its largest channel becomes 1 and no weight ever rises
    /// above the path's starting throughput (1: `beta` starts at 1 on the camera ray, so
    /// it is already relative to it). `false` ends the path. A path whose `beta` is still
    /// at least 1 in some channel is never ended here (nothing to gain: it could only
    /// be continued with a raised weight); it ends by escaping or at `max_depth`.
    #[inline]
    fn roulette(&self, depth: u32, beta: &mut Rgb, rng: &mut Rng) -> bool {
        if depth < self.rr_depth {
            return true;
        }
        let q = beta.max_element();
        if q >= 1.0 {
            return true;
        }
        if q <= 0.0 || q.is_nan() || rng.gen::<f32>() >= q {
            return false;
        }
        *beta /= q;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use voltrace_core::{Bounds3, DenseGrid, PhaseFunction};
    use voltrace_media::{GridMedium, Medium};

    fn slab_scene(tau: f32, albedo: f32, half_width: f32) -> Scene {
        let g = DenseGrid::constant(
            1.0,
            Bounds3::new(
                Vec3::new(-half_width, -half_width, -tau),
                Vec3::new(half_width, half_width, 0.0),
            ),
        )
        .unwrap();
        let m = GridMedium::new(
            g.into(),
            1.0,
            Vec3::splat(albedo),
            PhaseFunction::Isotropic,
            None,
        )
        .unwrap();
        crate::scene::test_scene::of_media(vec![Medium::Grid(m)])
    }

    /// Analog photon transport with the integrator's own free-flight and phase
    /// sampling: launch `n` photons into the slab's top face at incidence `mu0` and
    /// count the fractions leaving through the top (R) and the bottom (T).
    fn reflect_transmit(scene: &Scene, mu0: f32, n: usize) -> (f64, f64) {
        let Medium::Grid(m) = &scene.media[0] else {
            panic!("a grid medium")
        };
        let w = m.albedo.x;
        let d0 = Vec3::new((1.0 - mu0 * mu0).sqrt(), 0.0, -mu0);
        let mut rng = voltrace_core::rng::stream(5, &[]);
        let (mut s, mut c) = (Scratch::default(), Counts::default());
        let (mut up, mut down) = (0usize, 0usize);
        for _ in 0..n {
            let mut ray = Ray::new(Vec3::new(0.0, 0.0, 1e-4), d0);
            loop {
                let Some(hit) = delta_track(
                    scene,
                    &ray,
                    f32::INFINITY,
                    &mut rng,
                    &mut s.segments,
                    &mut c.density,
                )
                .expect("a thin slab's walk is short") else {
                    if ray.d.z > 0.0 {
                        up += 1
                    } else {
                        down += 1
                    }
                    break;
                };
                if rng.gen::<f32>() >= w {
                    break; // absorbed
                }
                let p = ray.at(hit.t);
                let ps = m.phase.sample(-ray.d, [rng.gen(), rng.gen()]).unwrap();
                ray = Ray::new(p, ps.wi);
            }
        }
        (up as f64 / n as f64, down as f64 / n as f64)
    }

    /// Per-path statistics of the radiance seen straight down (mu = 1) from a slab under
    /// a sun at incidence `mu0` with irradiance 1: `n` estimates by `li` itself.
    #[derive(Debug)]
    struct PathStats {
        mean: f64,
        se: f64,
        kurtosis: f64,
        max: f64,
        events_per_path: f64,
        max_events: u64,
        /// max over paths of l / (events E p_max): at most 1 with weights <= 1.
        max_ratio_to_bound: f64,
        /// Fraction of paths that add nothing.
        zeros: f64,
        seconds: f64,
    }

    fn sun_slab(tau: f32, albedo: f32, mu0: f32) -> Scene {
        let mut scene = slab_scene(tau, albedo, 1e4);
        scene.lights = vec![voltrace_media::Light::Directional(
            voltrace_media::DirectionalLight {
                direction: Vec3::new((1.0 - mu0 * mu0).sqrt(), 0.0, mu0),
                irradiance: Vec3::ONE,
                cos_half_angle: 1.0,
            },
        )];
        scene
    }

    fn path_stats(pt: &PathTracer, scene: &Scene, n: usize, seed: u64) -> PathStats {
        let p_max = 1.0 / (4.0 * std::f64::consts::PI);
        let ray = Ray::new(Vec3::new(0.0, 0.0, 1.0), -Vec3::Z);
        let mut s = Scratch::default();
        let (mut sum, mut sum2, mut max, mut events, mut max_events, mut ratio) =
            (0.0f64, 0.0f64, 0.0f64, 0u64, 0u64, 0.0f64);
        let mut ls = Vec::with_capacity(n);
        let start = Instant::now();
        for i in 0..n {
            let mut rng = voltrace_core::rng::stream(seed, &[i as u64]);
            let mut c = Counts::default();
            let (l, _) = pt.li(scene, 0, &ray, &mut rng, &mut s, &mut c);
            let l = l.x as f64;
            sum += l;
            sum2 += l * l;
            max = max.max(l);
            events += c.events;
            max_events = max_events.max(c.events);
            if c.events > 0 {
                ratio = f64::max(ratio, l / (c.events as f64 * p_max));
            }
            ls.push(l);
        }
        let seconds = start.elapsed().as_secs_f64();
        let nf = n as f64;
        let mean = sum / nf;
        let var = (sum2 - nf * mean * mean).max(0.0) / (nf - 1.0);
        let m2 = ls.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / nf;
        let m4 = ls.iter().map(|l| (l - mean).powi(4)).sum::<f64>() / nf;
        PathStats {
            mean,
            se: (var / nf).sqrt(),
            kurtosis: m4 / (m2 * m2),
            max,
            events_per_path: events as f64 / nf,
            max_events,
            max_ratio_to_bound: ratio,
            zeros: ls.iter().filter(|&&l| l == 0.0).count() as f64 / nf,
            seconds,
        }
    }

    #[test]
    #[ignore]
    fn measure_high_albedo() {
        let n: usize = std::env::var("N")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(100_000);
        let mu0 = 0.6f32;
        let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f32>().ok());
        let cases = match (env("W"), env("TAU")) {
            (Some(w), Some(tau)) => vec![(w, tau)],
            _ => vec![(0.99f32, 100.0f32), (0.999, 300.0)],
        };
        let pt = PathTracer {
            rr_depth: env("RR").map_or(5, |r| r as u32),
            ..PathTracer::default()
        };
        for (w, tau) in cases {
            let scene = sun_slab(tau, w, mu0);
            let want =
                crate::reference::HFunction::new(w as f64).reflected_radiance(1.0, mu0 as f64);
            for seed in [1u64, 2, 3] {
                let st = path_stats(&pt, &scene, n, seed);
                eprintln!(
                    "w {w} tau {tau} seed {seed}: mean {:.5} se {:.5} want {want:.5} bias {:.2} se, kurtosis {:.3e}, max/mean {:.1}, events/path {:.1} (max {}), l/(events E p_max) max {:.3}, zeros {:.3}, {:.2} us/path",
                    st.mean, st.se, (st.mean - want) / st.se, st.kurtosis, st.max / st.mean, st.events_per_path, st.max_events, st.max_ratio_to_bound, st.zeros, st.seconds * 1e6 / n as f64
                );
            }
        }
    }

    /// The thick slabs of the high-albedo tests: semi-infinite for their albedo (depth
    /// 100 mean free paths at 0.99 and 300 at 0.999, 17 and 16 diffusion lengths
    /// 1 / sqrt(3 (1 - w))), sun at mu0 = 0.6.
    const HIGH_ALBEDO: [(f32, f32); 2] = [(0.99, 100.0), (0.999, 300.0)];
    const MU0: f32 = 0.6;

    #[test]
    fn high_albedo_path_estimates_are_bounded_with_a_light_tail() {
        // With weights <= 1 (survivors' beta has max channel 1, and beta *= w before the
        // next-event estimate), ratio-tracked transmittance <= 1 and the isotropic phase
        // 1 / (4 pi), every next-event term is at most w E / (4 pi): a path's estimate is
        // at most events x w E / (4 pi) (1e-5: f32 rounding of the sum).
        //
        // The estimate is then w E / (4 pi) times a count of visits near the lit face,
        // whose tail is geometric: an exponential has kurtosis 9 (measured: 8.7 to 9.1 at
        // 1e5 to 1e6 paths); 20 leaves room for the sample kurtosis' noise (sd < 1 here).
        // If the nonzero estimates (a fraction 1 - f, f = 0.21 to 0.25 zeros) were
        // exponential with their own mean as scale, max / mean > 30 would have
        // probability n (1 - f) exp(-30 (1 - f)) < 1e-5 at n = 20 000 (measured 10 to 14).
        // The old roulette (survival min(max(beta), 0.95)) gave l / (events w E / (4 pi))
        // up to 1.7 to 4, kurtosis 700 to 3000 and max / mean 94 to 234 at this n.
        let n = 20_000;
        for (w, tau) in HIGH_ALBEDO {
            let st = path_stats(&PathTracer::default(), &sun_slab(tau, w, MU0), n, 11);
            eprintln!("albedo {w}: {st:?}");
            assert!(
                st.max_ratio_to_bound <= w as f64 * (1.0 + 1e-5),
                "albedo {w}: a path's estimate is {} x events E p_max, above w",
                st.max_ratio_to_bound
            );
            assert!(st.kurtosis < 20.0, "albedo {w}: kurtosis {}", st.kurtosis);
            assert!(
                st.max < 30.0 * st.mean,
                "albedo {w}: max / mean {}",
                st.max / st.mean
            );
            assert!(st.mean.is_finite() && st.mean > 0.0);
        }
    }

    #[test]
    fn high_albedo_reflection_matches_chandrasekhar() {
        // Straight down (mu = 1) under the sun at mu0: L = E R(1, mu0), within 3 standard
        // errors of the estimator's own variance (a correct estimator fails 0.27% of
        // seeds; the seeds are fixed). The old roulette came out 3.3 to 6 standard errors
        // low at albedo 0.999 (2e4 paths).
        let n = 60_000;
        for (w, tau) in HIGH_ALBEDO {
            let st = path_stats(&PathTracer::default(), &sun_slab(tau, w, MU0), n, 12);
            let want =
                crate::reference::HFunction::new(w as f64).reflected_radiance(1.0, MU0 as f64);
            eprintln!(
                "albedo {w}: path {:.5} +- {:.5}, Chandrasekhar {want:.5} ({:.2} se)",
                st.mean,
                st.se,
                (st.mean - want) / st.se
            );
            assert!(
                (st.mean - want).abs() < 3.0 * st.se,
                "albedo {w}: path {} +- {}, Chandrasekhar {want}",
                st.mean,
                st.se
            );
            assert!(st.se < 0.005 * want, "the test resolves 0.5%: se {}", st.se);
        }
    }

    #[test]
    fn high_albedo_variance_layer_matches_seed_to_seed_differences() {
        // Two renders with different seeds: z = (mean_A - mean_B) / sqrt(var_A + var_B)
        // per pixel has sd 1 if the variance layer is right. The sd of n_px z-scores has
        // standard error sqrt((k - 1) / (4 n_px)) (k: their kurtosis, 3 if Gaussian),
        // 0.05 at 196 pixels; the tolerance is 4 of them. At finite spp a skewed
        // estimate's pixel mean and variance are correlated, which lowers sd(z): 256 spp
        // keeps that small (measured 0.98 on 16 x 16 at 256 spp, 0.93-0.95 at 128).
        let settings = |seed| RenderSettings {
            width: 14,
            height: 14,
            spp: 256,
            seed,
            ..Default::default()
        };
        let cancel = AtomicBool::new(false);
        for (w, tau) in HIGH_ALBEDO {
            let scene = sun_slab(tau, w, MU0);
            let pt = PathTracer::default();
            let (a, _) = pt.render(&scene, &settings(21), &|_| {}, &cancel, &mut |_, _| {});
            let (b, _) = pt.render(&scene, &settings(22), &|_| {}, &cancel, &mut |_, _| {});
            let (va, vb) = (a.variance.unwrap(), b.variance.unwrap());
            let z: Vec<f64> = (0..a.rgb.len())
                .map(|i| (a.rgb[i].x - b.rgb[i].x) as f64 / ((va[i].x + vb[i].x) as f64).sqrt())
                .collect();
            let n = z.len() as f64;
            let m = z.iter().sum::<f64>() / n;
            let m2 = z.iter().map(|z| (z - m).powi(2)).sum::<f64>() / n;
            let m4 = z.iter().map(|z| (z - m).powi(4)).sum::<f64>() / n;
            let sd = (m2 * n / (n - 1.0)).sqrt();
            let se = ((m4 / (m2 * m2) - 1.0) / (4.0 * n)).sqrt();
            eprintln!(
                "albedo {w}: sd(z) {sd:.3} +- {se:.3}, kurtosis of z {:.2}",
                m4 / (m2 * m2)
            );
            assert!(
                (sd - 1.0).abs() < 4.0 * se,
                "albedo {w}: seed-to-seed z-scores have sd {sd} +- {se}"
            );
        }
    }

    #[test]
    fn max_depth_caps_high_albedo_paths() {
        // At albedo 0.999 the bounded roulette lets paths run thousands of events
        // (measured up to 1.1e4 in 1e6 paths); `max_depth` still ends them.
        let pt = PathTracer {
            max_depth: Some(40),
            rr_depth: 5,
            ..PathTracer::default()
        };
        let scene = sun_slab(300.0, 0.999, MU0);
        let ray = Ray::new(Vec3::new(0.0, 0.0, 1.0), -Vec3::Z);
        let mut s = Scratch::default();
        let mut longest = 0;
        for i in 0..2000u64 {
            let mut rng = voltrace_core::rng::stream(13, &[i]);
            let mut c = Counts::default();
            let (l, _) = pt.li(&scene, 0, &ray, &mut rng, &mut s, &mut c);
            assert!(c.events <= 40 && l.is_finite(), "{} events, {l}", c.events);
            longest = longest.max(c.events);
        }
        // Some paths reach the cap (the survival probability to 40 events is about 0.2).
        assert_eq!(longest, 40);
    }

    /// A forward-scattering (HG g) slab under a sun at mu0.
    fn hg_sun_slab(tau: f32, albedo: f32, g: f32, mu0: f32) -> Scene {
        let mut scene = sun_slab(tau, albedo, mu0);
        let Medium::Grid(m) = &mut scene.media[0] else {
            panic!("a grid medium")
        };
        m.phase = PhaseFunction::HenyeyGreenstein { g };
        scene
    }

    const NO_LOBE: PathTracer = PathTracer {
        max_depth: None,
        rr_depth: 5,
        lobe_split: 0.0,
        lobe_mix: 0.0,
        strategy: LightStrategy::Mis,
    };

    #[test]
    fn mixture_direction_weights_are_unbiased() {
        // E[w] = 1 and E[w wi] = -g wo for the mixture of the phase function and the
        // light lobe (weight p / m): the mean of the phase function's own directions.
        let scene = hg_sun_slab(1.0, 0.99, 0.85, 0.6);
        let pt = PathTracer {
            lobe_mix: 0.3,
            ..PathTracer::default()
        };
        let phase = PhaseFunction::HenyeyGreenstein { g: 0.85 };
        let lobe = pt.lobe(&phase, &scene);
        assert_eq!(lobe, Some(0.85));
        // wo at 100 degrees from the sun: the lobe and the phase function barely overlap.
        let wo = Vec3::new(-0.98, 0.0, 0.17).normalize();
        let mut rng = voltrace_core::rng::stream(3, &[]);
        let n = 400_000;
        let (mut sw, mut sw2, mut sv, mut sv2) = (0.0f64, 0.0f64, Vec3::ZERO.as_dvec3(), 0.0f64);
        let mut from_lobe = 0;
        for _ in 0..n {
            let (wi, w, mis, _) = pt
                .sample_direction(&scene, lobe, &phase, Vec3::ZERO, wo, &mut rng)
                .unwrap();
            assert!(w > 0.0 && w <= 1.0 / 0.7 + 1e-4 && (0.0..=1.0).contains(&mis));
            let w = w as f64;
            sw += w;
            sw2 += w * w;
            sv += wi.as_dvec3() * w;
            sv2 += w * w;
            if wi.dot(Vec3::new(0.8, 0.0, 0.6)) > 0.9 {
                from_lobe += 1;
            }
        }
        let nf = n as f64;
        let mean_w = sw / nf;
        let se_w = ((sw2 / nf - mean_w * mean_w) / nf).sqrt();
        assert!((mean_w - 1.0).abs() < 4.0 * se_w, "E[w] {mean_w} +- {se_w}");
        let want = -0.85 * wo.as_dvec3();
        // |wi| = 1: each component's variance is at most E[w^2].
        let se_v = (sv2 / nf / nf).sqrt();
        let got = sv / nf;
        assert!(
            (got - want).abs().max_element() < 4.0 * se_v,
            "E[w wi] {got} want {want} (se {se_v})"
        );
        // The lobe is drawn: about 30% of the directions lie within 26 degrees of the sun.
        assert!(
            from_lobe as f64 > 0.15 * nf,
            "{from_lobe} of {n} near the sun"
        );
    }

    #[test]
    fn light_lobe_is_unbiased_and_lowers_the_variance() {
        // Reflection of a forward-scattering slab (HG 0.85, albedo 0.99, 8 mean free
        // paths) seen straight down under a sun at mu0 = 0.6 (scattering angle 127
        // degrees, as the bench cloud's front view): the light-lobe split (the default)
        // and split + mixture against plain next-event estimation, the same expectation
        // within 4 combined standard errors.
        let scene = hg_sun_slab(8.0, 0.99, 0.85, 0.6);
        let n = 200_000;
        let plain = path_stats(&NO_LOBE, &scene, n, 31);
        let split = path_stats(&PathTracer::default(), &scene, n, 33);
        let both = path_stats(
            &PathTracer {
                lobe_mix: 0.1,
                ..PathTracer::default()
            },
            &scene,
            n,
            32,
        );
        for (name, st) in [("split", &split), ("split + mixture", &both)] {
            let z = (st.mean - plain.mean) / (st.se.powi(2) + plain.se.powi(2)).sqrt();
            eprintln!(
                "{name}: {:.5} +- {:.5}, plain {:.5} +- {:.5} ({z:.2} se); variance ratio {:.2}, kurtosis {:.0}, max {:.1}",
                st.mean,
                st.se,
                plain.mean,
                plain.se,
                (plain.se / st.se).powi(2),
                st.kurtosis,
                st.max,
            );
            assert!(z.abs() < 4.0, "{name}: {z} standard errors from plain NEE");
        }
        assert!(plain.se < 0.02 * plain.mean, "resolves 2%: {plain:?}");
        // The split's variance per path is 2.6 x lower (measured, these seeds; 2.8 at
        // 4e4 paths); 1.5 leaves room for the heavy-tailed variance estimate
        // (kurtosis ~250). Its tail is no heavier than plain NEE's.
        assert!(
            split.se < plain.se / 1.5_f64.sqrt(),
            "{split:?} vs {plain:?}"
        );
        assert!(split.max <= plain.max * 1.5, "{split:?} vs {plain:?}");
    }

    #[test]
    fn conservative_slab_reflects_plus_transmits_everything() {
        let n = 40_000;
        let (r, t) = reflect_transmit(&slab_scene(1.0, 1.0, 1e4), 0.6, n);
        // Every photon leaves through one face: R + T = 1 up to photons lost sideways.
        assert!((r + t - 1.0).abs() < 1e-9, "R {r} + T {t}");
        // And the split is not trivial: unscattered transmission alone is exp(-1/0.6).
        assert!(t > (-1.0f64 / 0.6).exp() + 0.1 && r > 0.1, "R {r} T {t}");
    }

    #[test]
    fn semi_infinite_plane_albedo_matches_h_function() {
        // A slab 60 mean free paths deep is semi-infinite for albedo 0.9.
        let (w, mu0, n) = (0.9f32, 0.6f32, 200_000);
        let (r, t) = reflect_transmit(&slab_scene(60.0, w, 1e4), mu0, n);
        let want = crate::reference::HFunction::new(w as f64).plane_albedo(mu0 as f64);
        // Binomial standard error of the reflected fraction.
        let se = (want * (1.0 - want) / n as f64).sqrt();
        assert!(
            (r - want).abs() < 4.0 * se,
            "R {r}, 1 - sqrt(1-w) H(mu0) = {want}, se {se}"
        );
        assert!(t < 1e-6);
    }
}
