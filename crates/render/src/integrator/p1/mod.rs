//! The paper's high-albedo method (Kajiya & Von Herzen 1984, §4; docs/THEORY.md §5):
//! multiply scattered light by first-order spherical harmonics (P1), in the equivalent
//! fluence/flux form, solved on a grid over the medium with the unscattered light of
//! pass 1 as its source.
//!
//! With sigma_a = (1 - w) sigma_t, sigma_t' = sigma_t (1 - w g), D = 1 / (3 sigma_t'),
//!
//! ```text
//! -div(D grad phi) + sigma_a phi = Q0 - div(Q1 / sigma_t')
//! Q0 = sigma_s sum_i E_i T_i(x),   Q1 = sigma_s g sum_i E_i T_i(x) omega_i
//! E  = (Q1 - grad(phi) / 3) / sigma_t'
//! ```
//!
//! (plus 4 pi sigma_a Le in Q0 for emitting media), phi the fluence of light scattered
//! at least once or emitted, E its flux, omega_i light i's travel direction, T_i the
//! pass-1 transmittance; Marshak's vacuum condition phi + 2 D n . grad(phi) = 0 on the
//! box faces. Rendering adds sigma_s (phi + 3 g E . w_out) / (4 pi) to the
//! single-scattering source of pass 2 ([`P1Solution::in_scattered`]; for anisotropic media
//! the moments and lobe of docs/THEORY.md §5.9).
//!
//! - Exact second order (`p1_exact_orders = 2`, the default): the light scattered once
//!   is carried by discrete-ordinates sweeps ([`once_scattered`], docs/THEORY.md §6) to
//!   (phi1, E1); P1 is then solved with Q0 = sigma_s phi1, Q1 = sigma_s g E1 and the
//!   rendered field is their sum. `p1_exact_orders = 1` is the paper's method as
//!   published; `p1_diffusion = false` renders the two exact orders alone.
//! - [`assembly`]: coefficients, sources and the finite-volume system, the sigma_t'
//!   floor `p1_sigma_floor / L` (L the box diagonal) that lets diffuse light cross empty
//!   space, and the flux limiters (D = lambda(R) / sigma_t', re-solved from the last
//!   solution [`LIMITER_PASSES`] times, warm-started).
//! - [`solvers`]: multigrid-preconditioned conjugate gradients (default, [`multigrid`]),
//!   Jacobi-preconditioned CG, or the paper's relaxation (red-black SOR).
//! - The perturbation series in beta = 1 - w (option, docs/THEORY.md §5.7):
//!   (K + beta B) phi = (1 - beta) S with K the conservative operator, phi = sum_k
//!   beta^k phi_k, K phi_0 = S, K phi_1 = -S - B phi_0, K phi_k = -B phi_(k-1); a growing
//!   term is an error.
//! - Forward-peaked phase functions ([`delta_scaling`], docs/THEORY.md §5.9): the
//!   medium is delta-Eddington scaled (sigma_t* = sigma_t (1 - w f), w*, p* = HG(g*) with
//!   f = chi_2), P1 and the swept second order solve the scaled medium, and the eye pass
//!   marches it, its light scattered once keeping the true phase function. Rendering
//!   then adds sigma_s* (phi + 3 g* E . w_out) / (4 pi).
//! - Colour: where the albedo is grey, nothing emits and every light has the same colour,
//!   the field is solved once and takes the lights' colour; otherwise once per RGB
//!   channel, with that channel's albedo, lights and emission.
//!
//! Every parallel loop writes disjoint cells and sums in a fixed order: the field does
//! not depend on the thread count. The measurements behind the defaults (floor, limiter,
//! orders, directions) are in docs/ACCURACY.md.
//!
//! Scene file: `[render] integrator = "p1"` and the `p1_*` keys (docs/SCENES.md).

pub(crate) mod ambient;
mod assembly;
mod delta_scaling;
mod eye_ray;
mod harmonics;
mod multigrid;
pub(crate) mod once_scattered;
mod operator;
mod solvers;

use self::assembly::Grid;
pub(crate) use self::delta_scaling::DirectSplit;
use self::delta_scaling::{transport_scene, DeltaScaling};
use self::eye_ray::P1Ray;
use self::harmonics::HIGHER;
use self::once_scattered::{once_scattered_field, OnceScattered};
use self::operator::dot;
use self::solvers::Solver;
use super::single_scatter::timed_light_pass;
use super::{RenderStats, SingleScatter};
use crate::light_grid::LightPass;
use crate::{Film, RenderError, RenderSettings, Scene};
use glam::{Vec3, Vec4};
use std::sync::atomic::AtomicBool;
use std::time::Instant;
use voltrace_core::{Bounds3, PhaseFunction, Rgb};
use voltrace_media::{GridMedium, Light, Medium};

/// The linear solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum P1Solver {
    /// Conjugate gradients, Jacobi-preconditioned.
    ConjugateGradient,
    /// Red-black successive over-relaxation (the paper's relaxation).
    Sor,
    /// Conjugate gradients preconditioned by one multigrid V-cycle (aggregation: 2^3
    /// cells per coarse cell, Galerkin coarse operators, red-black Gauss-Seidel).
    Multigrid,
}

/// How the diffusion coefficient is limited where the field changes fast.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FluxLimiter {
    /// Plain P1: D = 1 / (3 sigma_t').
    None,
    /// Levermore & Pomraning (1981): D = lambda(R) / sigma_t', lambda(R) = (2 + R) /
    /// (6 + 3R + R^2), R = |grad phi| / (sigma_t' phi); keeps |flux| <= phi, so thin
    /// edges do not glow (as used for clouds by Koerner et al. 2014).
    LevermorePomraning,
    /// The "sum" limiter lambda(R) = 1 / (3 + R) (Wilson's; Larsen's family
    /// (3^n + R^n)^(-1/n) at n = 1), the default: the same limits as
    /// Levermore-Pomraning, smaller D at intermediate R (chosen by measurement,
    /// docs/ACCURACY.md).
    Sum,
}

/// P1 grid cells per density voxel by default.
const DEFAULT_GRID_SCALE: f32 = 0.5;

/// The default [`P1Options::budget`]: 2^18 cells (63^3), about a second of solve on
/// two cores. The multiply scattered light is smooth: on the 512^3 noise cloud, p1 on
/// 63^3, 80^3 and 160^3 cells is 12.7%, 12.8% and 12.8% from a path reference on 8 x 8
/// block means, for 1.1, 1.8 and 13.5 s of solve (docs/PERFORMANCE.md).
pub const P1_CELL_BUDGET: usize = 1 << 18;

/// Memory per P1 cell, bytes: the fields, sources, operator and multigrid levels, and
/// the swept orders' moments (measured, docs/PERFORMANCE.md).
pub const P1_BYTES_PER_CELL: u64 = 300;

/// Re-solves with the limited coefficients after the plain solve.
const LIMITER_PASSES: usize = 4;

/// Relative residual of the solves before the last limiter pass: they only set the
/// lagged coefficients (docs/PERFORMANCE.md). The last pass uses `tolerance`.
const LIMITER_TOLERANCE: f64 = 1e-2;

/// Fewest cells the automatic P1 grid of a sparse density is capped at (64^3).
const SPARSE_P1_CELLS_FLOOR: usize = 1 << 18;

/// The options of [`P1`], as the scene's `p1_*` keys set them; [`P1::new`] checks them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct P1Options {
    /// Linear solver.
    pub solver: P1Solver,
    /// Stop when the residual norm falls below this fraction of the source's.
    pub tolerance: f64,
    /// Give up (with an error) after this many iterations.
    pub max_iterations: usize,
    /// P1 grid cells per density voxel along each axis (at least 16 per axis), as set
    /// (`None`: 0.5 as far as [`budget`](Self::budget) allows).
    pub grid_scale: Option<f32>,
    /// Explicit P1 grid cells `[nx, ny, nz]`, overriding `grid_scale`.
    pub resolution: Option<[usize; 3]>,
    /// Cells the P1 grid may hold (about [`P1_BYTES_PER_CELL`] bytes each, and the
    /// solve's time grows with them): the automatic grid is coarsened to fit, and an
    /// explicit one that does not fit is an error. Default [`P1_CELL_BUDGET`].
    pub budget: usize,
    /// Flux limiter.
    pub flux_limiter: FluxLimiter,
    /// Solve by the paper's perturbation series in beta = 1 - albedo, to this order,
    /// instead of directly (`None`).
    pub series_order: Option<usize>,
    /// Floor of sigma_t', in units of 1 / (box diagonal): how freely diffuse light
    /// crosses empty space (see the module docs). Default 3.
    pub sigma_floor: f32,
    /// Scattering orders computed without the diffusion approximation: 1, the paper's
    /// method (P1 carries every order from the second on), or 2, the second order too, by
    /// discrete-ordinates sweeps on the P1 grid (docs/THEORY.md §6; P1 carries the
    /// third on).
    pub exact_orders: usize,
    /// Directions of the second order's discrete-ordinates sweeps (`exact_orders = 2`).
    pub directions: usize,
    /// Whether P1 carries the orders after the exact ones (default). Without it the
    /// result is the sum of the exact orders alone: a check against `path` with
    /// `max_depth = exact_orders`, and a measure of what diffusion adds.
    pub diffusion: bool,
    /// Whether a forward-peaked phase function is delta-Eddington scaled (default;
    /// [`P1::transport_scene`]). Without it P1 transports the phase function itself: with
    /// `diffusion = false` a check of the exact orders against `path`.
    pub delta_scaling: bool,
}

impl Default for P1Options {
    fn default() -> Self {
        Self {
            solver: P1Solver::Multigrid,
            tolerance: 1e-5,
            max_iterations: 5000,
            grid_scale: None,
            resolution: None,
            budget: P1_CELL_BUDGET,
            flux_limiter: FluxLimiter::Sum,
            series_order: None,
            sigma_floor: 3.0,
            exact_orders: 2,
            directions: 64,
            diffusion: true,
            delta_scaling: true,
        }
    }
}

/// The P1 integrator: pass 1, the P1 solve for the multiply scattered light, then
/// pass 2 with both terms. Its options are checked once, by [`P1::new`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct P1 {
    options: P1Options,
}

impl P1 {
    /// The integrator with `options`, or the error naming the first option out of its
    /// range (by its scene key, `render.p1_*`).
    pub fn new(options: P1Options) -> Result<Self, RenderError> {
        let o = &options;
        let bad = |key: &'static str, message: String| Err(RenderError::Settings { key, message });
        if !(o.tolerance > 0.0 && o.tolerance < 1.0) {
            return bad(
                "render.p1_tolerance",
                format!("{}: must lie in (0, 1)", o.tolerance),
            );
        }
        if !(1..=1_000_000).contains(&o.max_iterations) {
            return bad(
                "render.p1_max_iterations",
                format!("{}: must lie in 1..=1000000", o.max_iterations),
            );
        }
        if let Some(scale) = o.grid_scale {
            if !(scale > 0.0 && scale <= 4.0) {
                return bad(
                    "render.p1_grid_scale",
                    format!("{scale}: must lie in (0, 4]"),
                );
            }
        }
        if !(1 << 12..=1 << 30).contains(&o.budget) {
            return bad(
                "render.p1_budget",
                format!("{} cells: must lie in 2^12..=2^30", o.budget),
            );
        }
        if let Some(order) = o.series_order {
            if !(1..=200).contains(&order) {
                return bad(
                    "render.p1_series_order",
                    format!("{order}: must lie in 1..=200"),
                );
            }
        }
        if !(o.sigma_floor.is_finite() && o.sigma_floor > 0.0 && o.sigma_floor <= 1e4) {
            return bad(
                "render.p1_sigma_floor",
                format!("{}: must lie in (0, 10000]", o.sigma_floor),
            );
        }
        if !(1..=3).contains(&o.exact_orders) {
            return bad(
                "render.p1_exact_orders",
                format!("{}: must be 1, 2 or 3", o.exact_orders),
            );
        }
        if !(4..=4096).contains(&o.directions) {
            return bad(
                "render.p1_directions",
                format!("{}: must lie in 4..=4096", o.directions),
            );
        }
        if !o.diffusion && o.exact_orders < 2 {
            return bad(
                "render.p1_diffusion",
                "false needs p1_exact_orders = 2 or 3 (there would be nothing to render)".into(),
            );
        }
        if let Some(res) = o.resolution {
            if res.iter().any(|n| !(2..=2048).contains(n)) {
                return bad(
                    "render.p1_resolution",
                    format!("{res:?}: each must lie in 2..=2048"),
                );
            }
        }
        Ok(Self { options })
    }

    /// The P1 grid's cells for medium `m`: `p1_resolution`, else `p1_grid_scale` cells
    /// per voxel, else the default scale coarsened (the same factor on every axis) to
    /// `p1_budget` cells. An explicit grid over the budget or the memory budget is an
    /// error naming its key.
    pub fn dims(&self, m: &GridMedium) -> Result<[usize; 3], RenderError> {
        let o = &self.options;
        let (dims, key) = match (o.resolution, o.grid_scale) {
            (Some(r), _) => (r, Some("render.p1_resolution")),
            (None, Some(s)) => (automatic_dims(s, m), Some("render.p1_grid_scale")),
            (None, None) => {
                let dims = automatic_dims(DEFAULT_GRID_SCALE, m);
                (crate::light_grid::capped_cells(dims, o.budget, 16), None)
            }
        };
        let cells = dims.iter().map(|&n| n as u64).product::<u64>();
        let bad = |key: &'static str, message: String| RenderError::Settings { key, message };
        if let Some(key) = key {
            if cells > o.budget as u64 {
                return Err(bad(
                    key,
                    format!(
                        "a P1 grid of {dims:?} holds {cells} cells, over render.p1_budget \
                         ({} cells); lower {}, or raise the budget",
                        o.budget,
                        key.trim_start_matches("render.")
                    ),
                ));
            }
        }
        voltrace_core::limits::check_memory(
            || {
                format!(
                    "the P1 grid of {dims:?} cells ({})",
                    key.unwrap_or("render.p1_budget")
                )
            },
            voltrace_core::limits::bytes_of(cells, P1_BYTES_PER_CELL),
        )
        .map_err(|e| bad(key.unwrap_or("render.p1_budget"), e.to_string()))?;
        Ok(dims)
    }

    /// The automatic P1 grid for `m` before [`P1Options::budget`] coarsened it, where
    /// it did (`None` with an explicit grid, or one that fits).
    pub fn coarsened_from(&self, m: &GridMedium) -> Option<[usize; 3]> {
        let o = &self.options;
        if o.resolution.is_some() || o.grid_scale.is_some() {
            return None;
        }
        let dims = automatic_dims(DEFAULT_GRID_SCALE, m);
        (crate::light_grid::capped_cells(dims, o.budget, 16) != dims).then_some(dims)
    }

    /// The options.
    pub fn options(&self) -> &P1Options {
        &self.options
    }

    /// The scene P1 transports light in: `scene` with its grid medium delta-scaled
    /// (docs/THEORY.md §5.9), or `scene` itself where that changes nothing. Its light pass
    /// feeds [`P1::solve`], and its eye pass renders the solution.
    pub fn transport_scene<'a>(&self, scene: &'a Scene) -> std::borrow::Cow<'a, Scene> {
        let [Medium::Grid(m)] = &scene.media[..] else {
            return std::borrow::Cow::Borrowed(scene);
        };
        transport_scene(scene, self.scaling(m))
    }

    /// The scene whose light pass [`P1::solve`] takes: `scene` (from
    /// [`P1::transport_scene`]) without a uniform sky that P1 takes as ambient light
    /// (docs/THEORY.md §11.2).
    pub fn lit_scene<'a>(&self, scene: &'a Scene) -> std::borrow::Cow<'a, Scene> {
        ambient::without_uniform_sky(scene)
    }

    /// The delta-Eddington split of `m` (none without `delta_scaling`).
    fn scaling(&self, m: &GridMedium) -> DeltaScaling {
        if self.options.delta_scaling {
            DeltaScaling::of(m)
        } else {
            DeltaScaling::none(m)
        }
    }

    /// Pass 1, the P1 solve for multiple scattering, then pass 2 with both terms.
    pub(crate) fn render(
        &self,
        scene: &Scene,
        settings: &RenderSettings,
        progress: &(dyn Fn(usize) + Sync),
        cancel: &AtomicBool,
    ) -> Result<(Film, RenderStats), RenderError> {
        let transport = self.transport_scene(scene);
        let scene = transport.as_ref();
        let (pass, light_pass_seconds) =
            timed_light_pass(&self.lit_scene(scene), settings, cancel)?;
        let start = Instant::now();
        let solution = self.solve_interruptible(scene, &pass, cancel)?;
        let solve_seconds = start.elapsed().as_secs_f64();
        let (film, stats) = SingleScatter.eye_pass_with(
            scene,
            settings,
            &pass,
            Some(&solution),
            progress,
            cancel,
            &mut |_, _| {},
        );
        let solver = Some((solution.iterations, solution.residual));
        Ok((
            film,
            RenderStats {
                light_pass_seconds,
                light_grid_coarsened: pass.coarsened,
                p1_dims: Some(solution.dims),
                solve_seconds,
                solver,
                ..stats
            },
        ))
    }

    /// Builds and solves the P1 system for `scene`'s (single) medium. `scene` is the one
    /// P1 transports light in ([`P1::transport_scene`] of the scene to render: the same
    /// scene unless its phase function has a forward peak) and `pass` its light pass,
    /// built from [`P1::lit_scene`]; skies and environment maps light it as
    /// `pass.sky_directions` directional lights each, a uniform sky over the whole
    /// sphere (in a scene without surfaces) as ambient light (docs/THEORY.md §11.2).
    pub fn solve(&self, scene: &Scene, pass: &LightPass) -> Result<P1Solution, RenderError> {
        self.solve_interruptible(scene, pass, &AtomicBool::new(false))
    }

    /// As [`P1::solve`], stopping between solver iterations once `cancel` is set
    /// ([`RenderError::Interrupted`]).
    pub fn solve_interruptible(
        &self,
        scene: &Scene,
        pass: &LightPass,
        cancel: &AtomicBool,
    ) -> Result<P1Solution, RenderError> {
        let ambient = ambient::uniform_sky(scene);
        // Lit as the light pass was: skies and environment maps as directional lights.
        let lit = self.lit_scene(scene);
        let scene = &*lit.with_directions(pass.sky_directions, pass.area_light_points);
        let o = &self.options;
        let bad = |message: &str| RenderError::Settings {
            key: "render.integrator",
            message: message.into(),
        };
        if pass.grids.len() != scene.media.len()
            || pass.grids.iter().any(|g| g.len() != scene.lights.len())
        {
            return Err(bad(
                "the light pass was built for another scene (build it from P1::lit_scene)",
            ));
        }
        let [Medium::Grid(m)] = &scene.media[..] else {
            return Err(bad("p1 renders scenes with exactly one medium"));
        };
        if (m.world_from_medium().matrix3.determinant().abs() - 1.0).abs() > 1e-4 {
            return Err(bad(
                "p1 needs a medium transform whose axes stay orthogonal (a scale, rotation \
                 and translation, which scene files always give); this one shears",
            ));
        }
        if m.albedo_grid.is_some() && o.series_order.is_some() {
            return Err(RenderError::Settings {
                key: "render.p1_series_order",
                message:
                    "the perturbation series needs one albedo for the whole medium (no albedo_grid)"
                        .into(),
            });
        }
        let dims = self.dims(m)?;
        voltrace_core::grid::check_dims(dims)?;
        let grid = Grid::new(dims, m.density.bounds());
        let scaling = self.scaling(m);
        let colour = Colour::of(scene, m);
        let mut fields = Vec::with_capacity(3);
        let (mut iterations, mut residual) = (0, 0.0f64);
        for channel in colour.channels() {
            let (field, it, res) =
                self.solve_channel(&grid, scene, pass, m, scaling, channel, cancel)?;
            fields.push(field);
            iterations += it;
            residual = residual.max(res);
        }
        let fields = ChannelFields::new(colour, fields)?;
        // The uniform sky's deficit: the medium emitting its radiance, lit by nothing.
        let ambient = match ambient {
            None => None,
            Some(radiance) => {
                let deficit = match ambient::deficit_medium(m, radiance) {
                    None => None,
                    Some(emitting) => {
                        let dark = Scene {
                            media: vec![Medium::Grid(emitting.clone())],
                            lights: Vec::new(),
                            ..scene.clone()
                        };
                        let dark_pass = LightPass {
                            grids: vec![Vec::new()],
                            density_lookups: 0,
                            ..*pass
                        };
                        let colour = Colour::of_emission(&emitting, radiance);
                        let mut fields = Vec::with_capacity(3);
                        for channel in colour.channels() {
                            let (field, it, res) = self.solve_channel(
                                &grid, &dark, &dark_pass, &emitting, scaling, channel, cancel,
                            )?;
                            fields.push(field);
                            iterations += it;
                            residual = residual.max(res);
                        }
                        Some(ChannelFields::new(colour, fields)?)
                    }
                };
                Some(Ambient { radiance, deficit })
            }
        };
        Ok(P1Solution {
            dims,
            bounds: grid.bounds,
            inv_cell: grid.cell.recip(),
            fields,
            ambient,
            g_star: scaling.g_star,
            direct: scaling.direct_split(m),
            iterations,
            residual,
        })
    }

    /// The field of one colour channel: `channel` weighs the RGB of the albedo, the
    /// lights and emission (a unit vector, or the mean). Returns the solver's
    /// iterations and last relative residual.
    #[allow(clippy::too_many_arguments)]
    fn solve_channel(
        &self,
        grid: &Grid,
        scene: &Scene,
        pass: &LightPass,
        m: &GridMedium,
        scaling: DeltaScaling,
        channel: Vec3,
        cancel: &AtomicBool,
    ) -> Result<(ChannelField, usize, f64), RenderError> {
        let o = &self.options;
        let g = scaling.g_star as f64;
        let sigma_floor = o.sigma_floor as f64 / grid.bounds.extent().length() as f64;
        let first_scattered = o.exact_orders == 1;
        let mut cells = assembly::cell_data(
            grid,
            scene,
            pass,
            m,
            assembly::CellOptions {
                g,
                channel,
                sigma_floor,
                first_scattered,
            },
        );
        // The second order by discrete-ordinates sweeps: (phi1, E1) of the once-scattered
        // light, whose scattering becomes P1's source.
        let once_scattered = (o.exact_orders >= 2).then(|| {
            let phase = scaling.transport_phase(m);
            once_scattered_field(o, scene, pass, m, &phase, channel, grid, cancel)
        });
        let once_scattered = once_scattered.transpose()?;
        // The once-scattered light's own angular moments, where p* is anisotropic.
        let split = |once: OnceScattered| {
            if once.higher.is_empty() {
                (Vec::new(), Vec::new())
            } else {
                (once.field, once.higher)
            }
        };
        if !o.diffusion {
            // The exact orders alone (P1::new: they are two).
            let once = once_scattered.unwrap_or_default();
            let total = once.field.clone();
            let (once, higher) = split(once);
            return Ok((
                ChannelField {
                    total,
                    once,
                    higher,
                },
                0,
                0.0,
            ));
        }
        if let Some(once) = &once_scattered {
            assembly::second_order_sources(&mut cells, once.last(), g);
        }
        // The channel's albedo (per cell with an albedo grid).
        let w = m.albedo.dot(channel) as f64;
        let (phi, d_coef, iterations, residual) = self.diffuse(grid, &cells, w, cancel)?;
        let total = assembly::flux_field(
            grid,
            &cells,
            &phi,
            &d_coef,
            once_scattered.as_ref().map(|f| &f.field[..]),
        );
        let (once, higher) = once_scattered.map(split).unwrap_or_default();
        Ok((
            ChannelField {
                total,
                once,
                higher,
            },
            iterations,
            residual,
        ))
    }

    /// The fluence phi of the diffusion system and its diffusion coefficients: plain P1,
    /// D = 1 / (3 sigma_t'), then with the flux limiter D re-evaluated from the last
    /// solution and the system solved again (lagged coefficients). Returns the solver's
    /// total iterations and last relative residual.
    fn diffuse(
        &self,
        grid: &Grid,
        cells: &[assembly::CellData],
        w: f64,
        cancel: &AtomicBool,
    ) -> Result<(Vec<f64>, Vec<f64>, usize, f64), RenderError> {
        let o = &self.options;
        let solver = Solver {
            kind: o.solver,
            max_iterations: o.max_iterations,
            cancel,
        };
        let mut d_coef = assembly::plain_diffusion(cells);
        let passes = match o.flux_limiter {
            FluxLimiter::None => 1,
            FluxLimiter::LevermorePomraning | FluxLimiter::Sum => 1 + LIMITER_PASSES,
        };
        let mut phi = Vec::new();
        let (mut iterations, mut residual) = (0usize, 0.0f64);
        for pass in 0..passes {
            if pass > 0 {
                d_coef = assembly::limited_diffusion(grid, cells, &phi, o.flux_limiter);
            }
            // Intermediate passes only set the limiter's coefficients.
            let tol = if pass + 1 == passes {
                o.tolerance
            } else {
                LIMITER_TOLERANCE.max(o.tolerance)
            };
            let (x, it, res) = match o.series_order {
                None => {
                    let (op, rhs) = assembly::assemble(grid, cells, &d_coef, true);
                    solver.solve_checked(&op, &rhs, (pass > 0).then_some(&phi[..]), tol)?
                }
                Some(order) => self.series(&solver, grid, cells, &d_coef, w, order)?,
            };
            iterations += it;
            residual = res;
            phi = x;
        }
        Ok((phi, d_coef, iterations, residual))
    }

    /// The paper's perturbation series in beta = 1 - w (§4) to `order`: conservative
    /// solves K phi_k, each forced by the order before.
    fn series(
        &self,
        solver: &Solver,
        grid: &Grid,
        cells: &[assembly::CellData],
        d_coef: &[f64],
        w: f64,
        order: usize,
    ) -> Result<(Vec<f64>, usize, f64), RenderError> {
        let tolerance = self.options.tolerance;
        let (k_op, rhs) = assembly::assemble(grid, cells, d_coef, false);
        let beta = 1.0 - w;
        // The source per unit albedo, S = rhs / w: then (K + beta B) phi = (1 - beta) S.
        let source: Vec<f64> = rhs.iter().map(|r| r / w.max(1e-12)).collect();
        let b_diag = assembly::absorption_per_beta(grid, cells, beta);
        let (mut term, mut it_sum, mut res_max) =
            solver.solve_checked(&k_op, &source, None, tolerance)?;
        let mut sum = term.clone();
        let mut last_norm = dot(&term, &term).sqrt();
        let mut scale = 1.0;
        for k in 1..=order {
            // K phi_k = -B phi_(k-1) (and -S at first order).
            let forcing: Vec<f64> = (0..grid.n)
                .map(|c| -b_diag[c] * term[c] - if k == 1 { source[c] } else { 0.0 })
                .collect();
            let (x, it, res) = solver.solve_checked(&k_op, &forcing, None, tolerance)?;
            it_sum += it;
            res_max = res_max.max(res);
            scale *= beta;
            let norm = scale * dot(&x, &x).sqrt();
            if k >= 2 && norm > last_norm {
                return Err(RenderError::Settings {
                    key: "render.p1_series_order",
                    message: format!(
                        "the perturbation series in 1 - albedo diverges (order {k} grew from {last_norm:.3e} \
                         to {norm:.3e}): the medium is too thick for albedo {w}; solve directly"
                    ),
                });
            }
            last_norm = norm;
            sum.iter_mut().zip(&x).for_each(|(s, x)| *s += scale * x);
            term = x;
        }
        Ok((sum, it_sum, res_max))
    }
}

/// The automatic P1 grid: `grid_scale` cells per density voxel (at least 16 per axis);
/// for a sparse density, capped so that the solve's arrays (about ten f64 values a
/// cell) stay in proportion to the stored voxels, at most one cell per 8 stored values.
fn automatic_dims(grid_scale: f32, m: &GridMedium) -> [usize; 3] {
    let dims = m
        .density
        .dims()
        .map(|n| ((n as f32 * grid_scale).round() as usize).max(16));
    if m.density.layout() != "sparse" {
        return dims;
    }
    let budget = (m.density.memory_bytes() / 32).max(SPARSE_P1_CELLS_FLOOR);
    crate::light_grid::capped_cells(dims, budget, 16)
}

/// How the colour channels are solved.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Colour {
    /// Once, for the channels' mean: grey albedo (and a grey albedo grid, if any), no
    /// emission and every light of this colour (relative to its channels' mean).
    Shared(Vec3),
    /// Once per RGB channel.
    PerChannel,
}

impl Colour {
    fn of(scene: &Scene, m: &GridMedium) -> Self {
        let grey = |c: Vec3| c.x == c.y && c.y == c.z;
        let colours: Vec<Vec3> = scene
            .lights
            .iter()
            .map(|light| match light {
                Light::Directional(d) => d.irradiance,
                Light::Point(p) => p.intensity,
                Light::Spot(s) => s.intensity,
                Light::Patch(p) => p.intensity,
                // Environments and area lights reach P1 as directional and point lights
                // (`Scene::with_directions`).
                Light::Sky(_) | Light::Envmap(_) | Light::Area(_) => Vec3::ZERO,
            })
            .filter(|c| *c != Vec3::ZERO)
            .map(|c| c / c.dot(Vec3::splat(1.0 / 3.0)))
            .collect();
        let shared = colours.first().copied().unwrap_or(Vec3::ONE);
        if grey(m.albedo)
            && m.albedo_grid.as_ref().is_none_or(|g| g.channels() == 1)
            && !m.emits()
            && colours
                .iter()
                .all(|c| (*c - shared).abs().max_element() < 1e-6)
        {
            Colour::Shared(shared)
        } else {
            Colour::PerChannel
        }
    }

    /// The colour of the uniform sky's deficit (`emitting` emits `radiance` alone):
    /// once, in the sky's colour, where the albedo is grey.
    fn of_emission(emitting: &GridMedium, radiance: Rgb) -> Self {
        let a = emitting.albedo;
        if emitting.albedo_grid.is_none() && a.x == a.y && a.y == a.z {
            Colour::Shared(radiance / radiance.dot(Vec3::splat(1.0 / 3.0)))
        } else {
            Colour::PerChannel
        }
    }

    /// The weights of the RGB channels in each solve.
    fn channels(&self) -> Vec<Vec3> {
        match self {
            Colour::Shared(_) => vec![Vec3::splat(1.0 / 3.0)],
            Colour::PerChannel => vec![Vec3::X, Vec3::Y, Vec3::Z],
        }
    }
}

/// One colour channel's solved field, per cell (x fastest).
#[derive(Clone, Debug, Default)]
struct ChannelField {
    /// (phi, E) of all the light scattered at least once.
    total: Vec<Vec4>,
    /// (phi1, E1) of the once-scattered light alone, where p* is anisotropic (else
    /// empty).
    once: Vec<Vec4>,
    /// The once-scattered light's moments of degrees 2 and 3 (same cells as `once`).
    higher: Vec<[f32; HIGHER]>,
}

/// The solved field, per colour channel.
#[derive(Clone, Debug)]
enum ChannelFields {
    /// One field for the channels' mean, and the colour that gives each channel.
    Shared { field: ChannelField, colour: Vec3 },
    /// One field per RGB channel.
    PerChannel([ChannelField; 3]),
}

impl ChannelFields {
    /// The fields solved for `colour`'s channels, in order.
    fn new(colour: Colour, mut fields: Vec<ChannelField>) -> Result<Self, RenderError> {
        Ok(match colour {
            Colour::Shared(colour) => ChannelFields::Shared {
                field: fields.pop().unwrap_or_default(),
                colour,
            },
            Colour::PerChannel => {
                let [r, g, b]: [ChannelField; 3] =
                    fields.try_into().map_err(|_| RenderError::Settings {
                        key: "render.integrator",
                        message: "p1 solved the wrong number of channels".into(),
                    })?;
                ChannelFields::PerChannel([r, g, b])
            }
        })
    }

    /// Per RGB channel, `at` of each channel's field.
    #[inline]
    fn each4(&self, at: impl Fn(&ChannelField) -> Vec4) -> [Vec4; 3] {
        match self {
            ChannelFields::Shared { field, colour } => {
                let f = at(field);
                [f * colour.x, f * colour.y, f * colour.z]
            }
            ChannelFields::PerChannel(fields) => fields.each_ref().map(at),
        }
    }
}

/// A uniform sky taken as ambient light ([`ambient`]): its radiance, and the field of
/// the medium emitting it (the deficit; `None` where the medium absorbs nothing).
#[derive(Clone, Debug)]
struct Ambient {
    radiance: Rgb,
    deficit: Option<ChannelFields>,
}

/// The solved diffuse field over one medium's box.
#[derive(Clone, Debug)]
pub struct P1Solution {
    dims: [usize; 3],
    bounds: Bounds3,
    inv_cell: Vec3,
    /// Per cell: (phi, E.x, E.y, E.z), x fastest.
    fields: ChannelFields,
    /// The uniform sky taken as ambient light, if any.
    ambient: Option<Ambient>,
    /// The mean cosine the field is scattered toward the eye with (g* of the scaled
    /// medium, or the phase function's g).
    g_star: f32,
    /// How the eye pass weighs the light scattered once.
    pub(crate) direct: DirectSplit,
    /// Iterations the solver took.
    pub iterations: usize,
    /// Final relative residual.
    pub residual: f64,
}

impl P1Solution {
    /// The P1 grid's cells `[nx, ny, nz]`.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Fluence and flux (phi, E) at a medium-space point, per RGB channel: trilinear
    /// between cell centres, held at the edges.
    /// With a uniform sky taken as ambient, its fluence `4 pi L_u` less the deficit's
    /// field is added.
    #[inline]
    pub fn sample(&self, p: Vec3) -> [Vec4; 3] {
        let at = |field: &ChannelField| {
            sample_cell_centred(&field.total, self.dims, self.bounds.min, self.inv_cell, p)
        };
        let mut f = self.fields.each4(at);
        if let Some(a) = &self.ambient {
            let deficit = a.deficit.as_ref().map(|d| d.each4(at));
            for c in 0..3 {
                f[c].x += 4.0 * std::f32::consts::PI * a.radiance[c];
                if let Some(d) = &deficit {
                    f[c] -= d[c];
                }
            }
        }
        f
    }

    /// Whether a uniform sky is taken as ambient light: the eye pass then lights the
    /// medium with [`P1::lit_scene`], without that sky.
    pub(crate) fn has_ambient(&self) -> bool {
        self.ambient.is_some()
    }

    /// The multiply-scattered source per unit sigma_s per RGB channel at a medium-space
    /// point, `wo_medium` toward the eye (unit, medium space): the field's radiance
    /// scattered by p* = HG(g*) toward the eye ([`eye_ray`], docs/THEORY.md §5.9).
    /// Along an eye ray, [`P1Solution::ray`] evaluates the same for each sample.
    #[inline]
    pub fn in_scattered(&self, p_medium: Vec3, wo_medium: Vec3) -> Rgb {
        self.ray(wo_medium).in_scattered(p_medium)
    }

    /// [`P1Solution::in_scattered`] toward `wo_medium` at the samples of one eye ray.
    #[inline]
    pub(crate) fn ray(&self, wo_medium: Vec3) -> P1Ray<'_> {
        P1Ray::new(self, wo_medium)
    }
}

/// The light of fluence and flux `f` = (phi, E) taken as the Henyey-Greenstein lobe
/// `phi HG(|E| / phi)` about E, scattered toward `wo` by HG(`g`).
#[inline]
fn lobe(f: Vec4, g: f32, wo: Vec3) -> f32 {
    let (phi, flux) = (f.x, Vec3::new(f.y, f.z, f.w));
    if phi.is_nan() || phi <= 0.0 {
        return 0.0;
    }
    let e = flux.length();
    let mu = if e > 0.0 { flux.dot(wo) / e } else { 0.0 };
    let g = g * (e / phi).min(MAX_LOBE_G);
    phi * PhaseFunction::HenyeyGreenstein { g }.eval_cos(mu)
}

/// The largest mean cosine of the radiance lobe of a field (|E| <= phi for any
/// radiance; the solve can exceed it slightly).
const MAX_LOBE_G: f32 = 0.999;

/// The cell-centred field's lower corner cell at `p` (held at the edges), the index steps
/// to its neighbours along x, y, z (0 on one-cell axes) and the trilinear fractions: a
/// field over a box from `min`, cells of size `1 / inv_cell`.
#[inline]
fn corner_cell(dims: [usize; 3], min: Vec3, inv_cell: Vec3, p: Vec3) -> (usize, [usize; 3], Vec3) {
    let [nx, ny, nz] = dims;
    let last = Vec3::new((nx - 1) as f32, (ny - 1) as f32, (nz - 1) as f32);
    let u = ((p - min) * inv_cell - Vec3::splat(0.5))
        .max(Vec3::ZERO)
        .min(last);
    let i = (u.x as usize).min(nx.saturating_sub(2));
    let j = (u.y as usize).min(ny.saturating_sub(2));
    let k = (u.z as usize).min(nz.saturating_sub(2));
    let f = u - Vec3::new(i as f32, j as f32, k as f32);
    let steps = [
        usize::from(nx > 1),
        if ny > 1 { nx } else { 0 },
        if nz > 1 { nx * ny } else { 0 },
    ];
    ((k * ny + j) * nx + i, steps, f)
}

/// The trilinear weights of the eight cells about a lower corner (in the order
/// x fastest), `f` the fractions along x, y, z.
#[inline]
fn trilinear_weights(f: Vec3) -> [f32; 8] {
    let (gx, gy, gz) = (1.0 - f.x, 1.0 - f.y, 1.0 - f.z);
    [
        gx * gy * gz,
        f.x * gy * gz,
        gx * f.y * gz,
        f.x * f.y * gz,
        gx * gy * f.z,
        f.x * gy * f.z,
        gx * f.y * f.z,
        f.x * f.y * f.z,
    ]
}

/// The eight cells and trilinear weights of a cell-centred field at `p` (as
/// [`sample_cell_centred`] interpolates).
#[inline]
fn cell_weights(dims: [usize; 3], min: Vec3, inv_cell: Vec3, p: Vec3) -> ([usize; 8], [f32; 8]) {
    let (b, steps, f) = corner_cell(dims, min, inv_cell, p);
    (corner_cells(b, steps), trilinear_weights(f))
}

/// The eight cells about lower corner `b`, neighbours `steps` away along x, y, z (in
/// the order x fastest).
#[inline]
fn corner_cells(b: usize, [sx, sy, sz]: [usize; 3]) -> [usize; 8] {
    [
        b,
        b + sx,
        b + sy,
        b + sy + sx,
        b + sz,
        b + sz + sx,
        b + sz + sy,
        b + sz + sy + sx,
    ]
}

/// A field of cell-centred values over a box from `min`, cells of size `1 / inv_cell`:
/// trilinear between cell centres, held at the edges.
#[inline]
fn sample_cell_centred(
    field: &[Vec4],
    dims: [usize; 3],
    min: Vec3,
    inv_cell: Vec3,
    p: Vec3,
) -> Vec4 {
    let (b, [sx, sy, sz], f) = corner_cell(dims, min, inv_cell, p);
    let d = &field[b..=b + sx + sy + sz];
    let c00 = d[0].lerp(d[sx], f.x);
    let c10 = d[sy].lerp(d[sy + sx], f.x);
    let c01 = d[sz].lerp(d[sz + sx], f.x);
    let c11 = d[sz + sy].lerp(d[sz + sy + sx], f.x);
    c00.lerp(c10, f.y).lerp(c01.lerp(c11, f.y), f.z)
}
