//! Pass 2's eye-ray march (Kajiya & Von Herzen 1984, §3.2; docs/THEORY.md §4.4) specialised for
//! the scene most renders are: one grid medium without emission or an albedo grid, lit
//! only by directional lights through their light grids, no surface shadowing the
//! light grid. It evaluates the same integral with the same quadrature as the general
//! march in [`super::single_scatter`]:
//!
//! ```text
//! B = integral T(t) sigma_s(t) sum_i p(cos theta_i) E_i exp(-tau_i(t)) dt
//! ```
//!
//! What it does differently, for speed:
//! - The ray is carried into the density's lattice coordinates (and each light grid's
//!   node coordinates) once, so a sample is a multiply-add and the trilinear reads.
//! - Samples are taken [`CHUNK`] at a time: the lookups of a chunk overlap in the
//!   pipeline and the exponentials run as vector loops ([`voltrace_core::exp`]).
//!
//! The phase value toward each light is constant along a ray and folded into the
//! light's weight. With a P1 solution (the `p1` integrator) its multiply scattered
//! term is added to the source as in the general march.

use super::p1::{DirectSplit, P1Solution};
use super::single_scatter::directional_phase;
use crate::light_grid::{LightGrid, LightPass, NodeGrid};
use crate::march::{march, MarchSamples, Samples};
use crate::Scene;
use glam::{Affine3A, Vec3};
use voltrace_core::exp::exp_neg;
use voltrace_core::{DensityGrid, Ray, Rgb};
use voltrace_media::{DirectionalLight, GridMedium, Light, Medium};

/// A directional light as the fast march sees it.
struct FastLight<'a> {
    /// Node coordinates of the light grid from world points.
    nodes_from_world: Affine3A,
    tau: &'a NodeGrid,
    /// The directional light.
    light: DirectionalLight,
}

/// The march of one eligible scene; see the [module docs](self).
pub(crate) struct FastMarch<'a> {
    medium: &'a GridMedium,
    /// Density lattice coordinates from world points.
    lattice_from_world: Affine3A,
    lights: Vec<FastLight<'a>>,
    /// The multiply scattered light of a P1 solve, added to the source (docs/THEORY.md §5.8).
    p1: Option<&'a P1Solution>,
    /// Whether albedo and every light are grey, so one colour channel is marched.
    grey: bool,
}

/// A light's weight along one ray and its node coordinates `q0 + t dq`.
#[derive(Clone, Copy)]
struct RayLight {
    q0: Vec3,
    dq: Vec3,
    /// albedo E p (times P1's weight of the unscattered light, delta_scaling.rs).
    weight: Rgb,
    /// albedo E p*: P1's weight of the light scattered into the forward peak.
    smooth: Rgb,
}

/// Samples taken at once along a ray.
const CHUNK: usize = 16;

/// At most this many lights take the fast march (their per-ray state stays on the stack).
const MAX_FAST_LIGHTS: usize = 8;

impl<'a> FastMarch<'a> {
    /// The fast march for `scene`, or `None` where it does not apply (several media, an
    /// analytic medium, emission, an albedo grid, point lights, surfaces clipping a
    /// light grid, more than [`MAX_FAST_LIGHTS`] lights).
    pub(crate) fn new(
        scene: &'a Scene,
        pass: &'a LightPass,
        p1: Option<&'a P1Solution>,
    ) -> Option<Self> {
        let [Medium::Grid(medium)] = &scene.media[..] else {
            return None;
        };
        if medium.emits() || medium.albedo_grid.is_some() || scene.lights.len() > MAX_FAST_LIGHTS {
            return None;
        }
        let (scale, offset) = medium.density.lattice_from_medium();
        let lattice_from_world = Affine3A::from_translation(offset)
            * Affine3A::from_scale(scale)
            * *medium.medium_from_world();
        let lights = scene
            .lights
            .iter()
            .zip(&pass.grids[0])
            .map(|(light, grid)| match light {
                Light::Directional(d) if grid.column_shadow.is_none() => Some(FastLight {
                    nodes_from_world: nodes_from_world(grid, medium),
                    tau: &grid.tau,
                    light: *d,
                }),
                _ => None,
            })
            .collect::<Option<Vec<_>>>()?;
        let is_grey = |v: Rgb| v.x == v.y && v.y == v.z;
        let grey = is_grey(medium.albedo) && lights.iter().all(|l| is_grey(l.light.irradiance));
        Some(Self {
            medium,
            lattice_from_world,
            lights,
            p1,
            grey,
        })
    }

    /// In-scattered radiance along `ray` over the non-empty `runs` of its medium, and
    /// the transmittance; `h` is the step, marching stops once the transmittance falls
    /// below `min_transmittance`. Returns the density and light-grid lookups made.
    pub(crate) fn march(
        &self,
        ray: &Ray,
        runs: &[(f32, f32)],
        h: f32,
        min_transmittance: f32,
    ) -> (Rgb, f32, u64, u64) {
        if self.grey {
            self.march_channels::<1>(ray, runs, h, min_transmittance)
        } else {
            self.march_channels::<3>(ray, runs, h, min_transmittance)
        }
    }

    /// [`FastMarch::march`] carrying `C` colour channels: 1 where albedo and lights are
    /// grey (the radiance is then the same in R, G and B), else 3.
    #[inline(always)]
    fn march_channels<const C: usize>(
        &self,
        ray: &Ray,
        runs: &[(f32, f32)],
        h: f32,
        min_transmittance: f32,
    ) -> (Rgb, f32, u64, u64) {
        let m = self.medium;
        let wo = -ray.d;
        // P1's weights of the light scattered once (delta_scaling.rs).
        let direct = self.p1.map_or(DirectSplit::IDENTITY, |s| s.direct);
        let mut lights = [RayLight {
            q0: Vec3::ZERO,
            dq: Vec3::ZERO,
            weight: Vec3::ZERO,
            smooth: Vec3::ZERO,
        }; MAX_FAST_LIGHTS];
        for (state, light) in lights.iter_mut().zip(&self.lights) {
            let [phase, smooth] = directional_phase(&m.phase, &light.light, wo, &direct, None);
            *state = RayLight {
                q0: light.nodes_from_world.transform_point3(ray.o),
                dq: light.nodes_from_world.transform_vector3(ray.d),
                weight: m.albedo * light.light.irradiance * phase,
                smooth: m.albedo * light.light.irradiance * smooth,
            };
        }
        let lights = &lights[..self.lights.len()];
        let u0 = self.lattice_from_world.transform_point3(ray.o);
        let du = self.lattice_from_world.transform_vector3(ray.d);
        let step = |_: f32, _: f32| h;
        // The march with `density` filling a chunk's densities (one copy per layout).
        macro_rules! march_with {
            ($density:expr) => {{
                let mut samples =
                    Counted::new(self.separate_lookups::<C>($density, u0, du, lights, ray));
                let marched = march(runs, step, min_transmittance, &mut samples);
                (marched, samples.density_lookups, samples.light_lookups)
            }};
        }
        let (marched, density_lookups, light_lookups) = match &*m.density {
            DensityGrid::Dense(g) => march_with!(
                |u: [&[f32; CHUNK]; 3], out: &mut [f32; CHUNK]| g.sample_lattice_chunk(u, out)
            ),
            DensityGrid::Sparse(g) => march_with!(
                |u: [&[f32; CHUNK]; 3], out: &mut [f32; CHUNK]| g.sample_lattice_chunk(u, out)
            ),
            g => march_with!(|u: [&[f32; CHUNK]; 3], out: &mut [f32; CHUNK]| {
                for (i, out) in out.iter_mut().enumerate() {
                    *out = g.sample_lattice(Vec3::new(u[0][i], u[1][i], u[2][i]));
                }
            }),
        };
        (marched.rgb(), marched.tr, density_lookups, light_lookups)
    }

    /// Fills a chunk's extinction and source function by a density lookup per sample
    /// and, where there is medium, a light-grid lookup per light; returns the lookups.
    #[inline(always)]
    fn separate_lookups<'s, const C: usize>(
        &'s self,
        density: impl Fn([&[f32; CHUNK]; 3], &mut [f32; CHUNK]) + 's,
        u0: Vec3,
        du: Vec3,
        lights: &'s [RayLight],
        ray: &Ray,
    ) -> impl FnMut(&[f32], ChunkStart, &mut Samples<SLOTS, C>) -> (u64, u64) + 's {
        let m = self.medium;
        let kappa = m.kappa;
        let direct = self.p1.map_or(DirectSplit::IDENTITY, |s| s.direct);
        let decay = direct.decay;
        // The ray in medium space, for the P1 field.
        let mut medium_ray = self.p1.map(|sol| {
            let medium_from_world = m.medium_from_world();
            let o = medium_from_world.transform_point3(ray.o);
            let d = medium_from_world.transform_vector3(ray.d);
            (o, d, sol.ray((-d).normalize_or_zero()))
        });
        // The position of the last sample filled (for the eye's optical depth).
        let mut last_t = 0.0f32;
        move |ts, start, out| {
            let Samples { sigma_t, j, .. } = out;
            // The chunk's positions; lanes past the last sample repeat it.
            let mut t_lanes = [ts[ts.len() - 1]; CHUNK];
            t_lanes[..ts.len()].copy_from_slice(ts);
            let along = |o: Vec3, d: Vec3| -> [[f32; CHUNK]; 3] {
                let (o, d) = (o.to_array(), d.to_array());
                std::array::from_fn(|a| std::array::from_fn(|i| o[a] + d[a] * t_lanes[i]))
            };
            let u = along(u0, du);
            let mut rho = [0.0f32; CHUNK];
            density([&u[0], &u[1], &u[2]], &mut rho);
            for (s, rho) in sigma_t[1..].iter_mut().zip(rho) {
                *s = kappa * rho;
            }
            for c in j.iter_mut() {
                c[1..].fill(0.0);
            }
            // The eye's optical depth at each sample (P1's split of the light scattered
            // once, delta_scaling.rs): the march's so far, plus its trapezoid steps.
            let mut tau_eye = [0.0f32; CHUNK];
            if decay != 0.0 {
                let mut tau = -start.transmittance.max(f32::MIN_POSITIVE).ln();
                for (i, &t) in ts.iter().enumerate() {
                    if i > 0 || !start.run_start {
                        let before = if i == 0 { last_t } else { ts[i - 1] };
                        tau += 0.5 * (sigma_t[i] + sigma_t[i + 1]) * (t - before);
                    }
                    tau_eye[i] = tau;
                }
                last_t = ts[ts.len() - 1];
            }
            let lit = sigma_t[1..=ts.len()].iter().filter(|&&s| s > 0.0).count() as u64;
            let mut light_lookups = 0u64;
            if lit > 0 {
                for (ray_light, light) in lights.iter().zip(&self.lights) {
                    // Every lane is looked up (branch-free); J is kept only where there
                    // is medium, and the lookups counted are those.
                    light_lookups += lit;
                    let q = along(ray_light.q0, ray_light.dq);
                    let mut tau = [0.0f32; CHUNK];
                    light
                        .tau
                        .sample_nodes_chunk([&q[0], &q[1], &q[2]], &mut tau);
                    let w: [f32; C] = channels(ray_light.weight);
                    if decay == 0.0 {
                        for i in 0..CHUNK {
                            let transmittance = if sigma_t[i + 1] > 0.0 {
                                exp_neg(tau[i])
                            } else {
                                0.0
                            };
                            for c in 0..C {
                                j[c][i + 1] += w[c] * transmittance;
                            }
                        }
                    } else {
                        // The unscattered light and the light scattered into the
                        // forward peak (DirectSplit).
                        let smooth: [f32; C] = channels(ray_light.smooth);
                        for i in 0..CHUNK {
                            let (scaled, unscattered) = if sigma_t[i + 1] > 0.0 {
                                let scaled = exp_neg(tau[i]);
                                let fraction = direct.unscattered_fraction(tau[i], tau_eye[i]);
                                (scaled, scaled * fraction)
                            } else {
                                (0.0, 0.0)
                            };
                            for c in 0..C {
                                j[c][i + 1] +=
                                    w[c] * unscattered + smooth[c] * (scaled - unscattered);
                            }
                        }
                    }
                }
            }
            if let Some((o, d, p1_ray)) = &mut medium_ray {
                let albedo: [f32; C] = channels(m.albedo);
                for (i, &t) in ts.iter().enumerate() {
                    if sigma_t[i + 1] > 0.0 {
                        let ms: [f32; C] = channels(p1_ray.in_scattered(*o + *d * t));
                        for c in 0..C {
                            j[c][i + 1] += albedo[c] * ms[c];
                        }
                    }
                }
            }
            (ts.len() as u64, light_lookups)
        }
    }
}

/// The march's sample slots: a chunk's samples and the one before it.
const SLOTS: usize = CHUNK + 1;

/// A chunk's fill and the lookups it reports, as the march's samples.
struct Counted<F> {
    fill: F,
    start: ChunkStart,
    density_lookups: u64,
    light_lookups: u64,
}

/// Where a chunk starts: the transmittance marched before it, and whether it opens a
/// run.
#[derive(Clone, Copy)]
struct ChunkStart {
    transmittance: f32,
    run_start: bool,
}

impl<F> Counted<F> {
    #[inline(always)]
    fn new(fill: F) -> Self {
        Self {
            fill,
            start: ChunkStart {
                transmittance: 1.0,
                run_start: true,
            },
            density_lookups: 0,
            light_lookups: 0,
        }
    }
}

impl<const C: usize, F> MarchSamples<SLOTS, C> for Counted<F>
where
    F: FnMut(&[f32], ChunkStart, &mut Samples<SLOTS, C>) -> (u64, u64),
{
    #[inline(always)]
    fn fill(&mut self, ts: &[f32], out: &mut Samples<SLOTS, C>) {
        let (density, light) = (self.fill)(ts, self.start, out);
        self.density_lookups += density;
        self.light_lookups += light;
    }

    #[inline(always)]
    fn begin_chunk(&mut self, transmittance: f32, run_start: bool) {
        self.start = ChunkStart {
            transmittance,
            run_start,
        };
    }
}

/// The first `C` channels of a colour.
#[inline(always)]
fn channels<const C: usize>(v: Rgb) -> [f32; C] {
    std::array::from_fn(|c| v[c])
}

/// Node coordinates of `grid` from world points.
fn nodes_from_world(grid: &LightGrid, medium: &GridMedium) -> Affine3A {
    grid.tau.nodes_from_grid()
        * grid.grid_from_medium.unwrap_or(Affine3A::IDENTITY)
        * *medium.medium_from_world()
}
