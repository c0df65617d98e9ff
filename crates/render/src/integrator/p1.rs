//! The paper's high-albedo method (Kajiya & Von Herzen 1984, §4; METHOD.md §4): multiply
//! scattered light by first-order spherical harmonics (P1), in the equivalent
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
//! (plus 4 pi sigma_a Le in Q0 for emitting media), phi is the fluence of light
//! scattered at least once or emitted, E its flux, omega_i light i's
//! travel direction, T_i the pass-1 transmittance. Boundary: Marshak's vacuum condition
//! phi + 2 D n . grad(phi) = 0 (no diffuse light enters the box). Rendering adds
//! sigma_s (phi + 3 g E . w_out) / (4 pi) to the single-scattering source of pass 2.
//!
//! Exact second order (`p1_exact_orders = 2`, the default): the light scattered once
//! (and emission) is first carried without the diffusion approximation, by
//! discrete-ordinates sweeps on the P1 grid (`once_scattered.rs`), to its fluence phi1
//! and flux E1; P1 is then solved with Q0 = sigma_s phi1, Q1 = sigma_s g E1 (orders
//! three and up), and the rendered field is phi1 + phi, E1 + E. Diffusion then carries
//! light that has already spread through the cloud, where it is most nearly isotropic,
//! instead of the strongly directional once-scattered light near the lit surface. On
//! the benchmark cloud (albedo 0.99) this takes the error from 11.9% to 7.2% relative
//! RMSE, and on the thick slab from -4.5% to -1.2%, for 0.12 s more (docs/ACCURACY.md).
//! `p1_exact_orders = 1` is the paper's method as published; `p1_diffusion = false`
//! drops the diffusion term and renders the two exact orders alone (tested against
//! `path` with `max_depth = 2`).
//!
//! Discretisation: cell-centred finite volumes (7-point), harmonic means of D on faces,
//! the Marshak condition through a half-cell boundary conductance 2D / (h + 4D). The
//! system is symmetric positive definite; it is solved by conjugate gradients
//! preconditioned by a multigrid V-cycle (default; `multigrid.rs`, smoothing in f32 while
//! CG keeps f64), by Jacobi-preconditioned CG, or, as the paper did, by relaxation
//! (red-black SOR), to a relative residual tolerance. Every parallel loop writes disjoint
//! cells and sums in a fixed order: the field does not depend on the thread count.
//!
//! Colour: the P1 field is solved once, for the mean of the albedo's and each light's RGB
//! channels; the single-scattered term keeps full colour.
//!
//! Zero density: P1 is ill-posed where sigma_t -> 0 (D -> infinity). sigma_t' is floored
//! at `p1_sigma_floor / L` (L the box diagonal, default 3 / L), so empty space conducts
//! diffuse light freely across
//! gaps (where it re-enters the cloud, as it would) and out to the box faces, where the
//! Marshak condition lets it leave; nothing scatters there (sigma_s = 0). Treating empty
//! cells as vacuum with Marshak faces instead was tried and measured worse on the
//! benchmark cloud (90% relative RMSE against 38%): its pores leak light that in truth
//! crosses them. The floor is a free parameter of this treatment and matters on porous
//! clouds: on the benchmark cloud against a converged reference, 2 / L, 3 / L, 4.5 / L,
//! 6 / L give 32%, 24%, 14%, 16% relative RMSE with the Levermore-Pomraning limiter and
//! 18%, 12%, 18%, 33% with the sum limiter (the paper's method, `p1_exact_orders = 1`);
//! with the exact second order 2 / L, 3 / L, 4.5 / L give 9.2%, 7.2%, 13.4%
//! (docs/ACCURACY.md). 3 / L is kept as the default. Letting the limiter alone bound D
//! in empty cells (free streaming, no floor on sigma) was measured worse (33%): empty
//! space then drains light at |F| = phi.
//!
//! Flux limiting (default): plain P1 lets light diffuse faster than it can travel where
//! the field changes within a mean free path (thin, porous parts of a cloud). The
//! Levermore-Pomraning limiter (Levermore & Pomraning 1981; for clouds, Koerner et al.
//! 2014) sets D = lambda(R) / sigma_t' from the last solution and solves again, four
//! times, warm-started; all but the last solve stop at a relative residual of 1e-2 (they
//! only set the lagged coefficients). Measured on the benchmark cloud against a
//! converged reference: relative RMSE 24% against plain P1's 37% (docs/ACCURACY.md).
//! The sum limiter 1 / (3 + R) (default) limits harder at intermediate R: 12% there,
//! 13% on a second cloud (LP 28%), -4.5% on the thick slab (LP -6.2%), all with the
//! paper's method; with the exact second order 7.2%, 9.3%, -1.2% (LP 15.5%, 15.6%,
//! -3.6%). It is a measured choice among published limiters, and sensitive to the
//! floor (docs/ACCURACY.md).
//!
//! Perturbation series (option, METHOD.md §4): with beta = 1 - w the system is
//! (K + beta B) phi = (1 - beta) S, K the conservative (w = 1) operator, B = sigma_t;
//! phi = sum_k beta^k phi_k with K phi_0 = S, K phi_1 = -S - B phi_0, K phi_k = -B phi_(k-1).
//! D is kept at the true albedo (it enters only through sigma_t' = sigma_t (1 - w g)).
//! The series converges when beta times the squared optical size is small; a growing
//! term is reported as an error.
//!
//! Parameters (`[render]`): `integrator = "p1"`, `p1_solver = "mg" | "cg" | "sor"`,
//! `p1_series_order` (none: solve directly),
//! `p1_flux_limiter = "levermore_pomraning" | "sum" | "none"`,
//! `p1_tolerance` (default 1e-5), `p1_max_iterations` (default 5000), `p1_grid_scale`
//! (cells per density voxel, default 0.5), `p1_exact_orders = 1 | 2` (default 2),
//! `p1_directions` (sweeps of the second order, default 64), `p1_diffusion` (default
//! true).

use super::once_scattered::{DirectionalSource, OnceScatteringSource};
use crate::light_grid::LightPass;
use crate::{RenderError, Scene};
use glam::{Vec3, Vec4};
use rayon::prelude::*;
use voltrace_core::{Bounds3, PhaseFunction};
use voltrace_media::{GridMedium, Medium};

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
    /// Levermore-Pomraning, smaller D at intermediate R. Chosen by measurement on the
    /// benchmark cloud and confirmed on a second cloud and the thick slab
    /// (docs/ACCURACY.md).
    Sum,
}

/// P1 grid cells per density voxel by default.
const DEFAULT_GRID_SCALE: f32 = 0.5;

/// Re-solves with the limited coefficients after the plain solve.
const LIMITER_PASSES: usize = 4;

/// Relative residual of the solves before the last limiter pass: they only set the
/// lagged coefficients (on the benchmark cloud, 1e-2 against 1e-5 changes the image by
/// 0.01% relative RMSE; docs/PERFORMANCE.md). The last pass uses `tolerance`.
const LIMITER_TOLERANCE: f64 = 1e-2;

/// The largest R the limiter sees: D never falls below lambda(100) ~ 1/100 of sigma_t'^-1.
const LIMITER_MAX_R: f64 = 100.0;

/// The Levermore-Pomraning limiter lambda(R); 1/3 at R = 0, ~1/R for large R.
fn levermore_pomraning(r: f64) -> f64 {
    (2.0 + r) / (6.0 + 3.0 * r + r * r)
}

/// The sum limiter lambda(R) = 1 / (3 + R); 1/3 at R = 0, ~1/R for large R.
fn sum_limiter(r: f64) -> f64 {
    1.0 / (3.0 + r)
}

/// P1 parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct P1 {
    /// Linear solver.
    pub solver: P1Solver,
    /// Stop when the residual norm falls below this fraction of the source's.
    pub tolerance: f64,
    /// Give up (with an error) after this many iterations.
    pub max_iterations: usize,
    /// P1 grid cells per density voxel along each axis (at least 16 per axis).
    pub grid_scale: f32,
    /// Explicit P1 grid cells `[nx, ny, nz]`, overriding `grid_scale`.
    pub resolution: Option<[usize; 3]>,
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
    /// discrete-ordinates sweeps on the P1 grid (`once_scattered.rs`; P1 carries the
    /// third on).
    pub exact_orders: usize,
    /// Directions of the second order's discrete-ordinates sweeps (`exact_orders = 2`).
    pub directions: usize,
    /// Whether P1 carries the orders after the exact ones (default). Without it the
    /// result is the sum of the exact orders alone: a check against `path` with
    /// `max_depth = exact_orders`, and a measure of what diffusion adds.
    pub diffusion: bool,
}

impl Default for P1 {
    fn default() -> Self {
        Self {
            solver: P1Solver::Multigrid,
            tolerance: 1e-5,
            max_iterations: 5000,
            grid_scale: DEFAULT_GRID_SCALE,
            resolution: None,
            flux_limiter: FluxLimiter::Sum,
            series_order: None,
            sigma_floor: 3.0,
            exact_orders: 2,
            directions: 64,
            diffusion: true,
        }
    }
}

/// The solved diffuse field over one medium's box.
#[derive(Clone, Debug)]
pub struct P1Solution {
    dims: [usize; 3],
    bounds: Bounds3,
    inv_cell: Vec3,
    /// Per cell: (phi, E.x, E.y, E.z), x fastest.
    field: Vec<Vec4>,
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

    /// Fluence and flux (phi, E) at a medium-space point: trilinear between cell
    /// centres, held at the edges.
    #[inline]
    pub fn sample(&self, p: Vec3) -> Vec4 {
        sample_cell_centred(&self.field, self.dims, self.bounds.min, self.inv_cell, p)
    }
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
    let [nx, ny, nz] = dims;
    let last = Vec3::new((nx - 1) as f32, (ny - 1) as f32, (nz - 1) as f32);
    let u = ((p - min) * inv_cell - Vec3::splat(0.5))
        .max(Vec3::ZERO)
        .min(last);
    let i = (u.x as usize).min(nx.saturating_sub(2));
    let j = (u.y as usize).min(ny.saturating_sub(2));
    let k = (u.z as usize).min(nz.saturating_sub(2));
    let f = u - Vec3::new(i as f32, j as f32, k as f32);
    let (sx, sy, sz) = (
        usize::from(nx > 1),
        if ny > 1 { nx } else { 0 },
        if nz > 1 { nx * ny } else { 0 },
    );
    let b = (k * ny + j) * nx + i;
    let d = &field[b..=b + sx + sy + sz];
    let c00 = d[0].lerp(d[sx], f.x);
    let c10 = d[sy].lerp(d[sy + sx], f.x);
    let c01 = d[sz].lerp(d[sz + sx], f.x);
    let c11 = d[sz + sy].lerp(d[sz + sy + sx], f.x);
    c00.lerp(c10, f.y).lerp(c01.lerp(c11, f.y), f.z)
}

/// The 7-point operator: diagonal and the conductances to the +x, +y, +z neighbours.
pub(super) struct Operator {
    pub(super) dims: [usize; 3],
    pub(super) diag: Vec<f64>,
    pub(super) cx: Vec<f64>,
    pub(super) cy: Vec<f64>,
    pub(super) cz: Vec<f64>,
}

impl Operator {
    /// y = A x, row by row over slices (no per-cell branches), in parallel over z-slabs.
    pub(super) fn apply(&self, x: &[f64], y: &mut [f64]) {
        let [nx, ny, nz] = self.dims;
        let slab = nx * ny;
        assert!(x.len() == slab * nz && y.len() == x.len() && self.diag.len() == x.len());
        y.par_chunks_mut(slab).enumerate().for_each(|(k, ys)| {
            for j in 0..ny {
                let b = k * slab + j * nx;
                let out = &mut ys[j * nx..(j + 1) * nx];
                let xr = &x[b..b + nx];
                let (d, cx) = (&self.diag[b..b + nx], &self.cx[b..b + nx]);
                for i in 0..nx {
                    out[i] = d[i] * xr[i];
                }
                for i in 0..nx - 1 {
                    out[i] -= cx[i] * xr[i + 1];
                    out[i + 1] -= cx[i] * xr[i];
                }
                let mut couple = |c: &[f64], xn: &[f64]| {
                    for i in 0..nx {
                        out[i] -= c[i] * xn[i];
                    }
                };
                if j + 1 < ny {
                    couple(&self.cy[b..b + nx], &x[b + nx..b + 2 * nx]);
                }
                if j > 0 {
                    couple(&self.cy[b - nx..b], &x[b - nx..b]);
                }
                if k + 1 < nz {
                    couple(&self.cz[b..b + nx], &x[b + slab..b + slab + nx]);
                }
                if k > 0 {
                    couple(
                        &self.cz[b - slab..b - slab + nx],
                        &x[b - slab..b - slab + nx],
                    );
                }
            }
        });
    }
}

/// A dot product whose summation order does not depend on the thread count.
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let partial: Vec<f64> = a
        .par_chunks(4096)
        .zip(b.par_chunks(4096))
        .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum())
        .collect();
    partial.iter().sum()
}

/// Fewest cells the automatic P1 grid of a sparse density is capped at (64^3).
pub const SPARSE_P1_CELLS_FLOOR: usize = 1 << 18;

impl P1 {
    /// Builds and solves the P1 system for `scene`'s (single) medium.
    pub fn solve(&self, scene: &Scene, pass: &LightPass) -> Result<P1Solution, RenderError> {
        let bad = |message: String| RenderError::Settings {
            key: "render.integrator",
            message,
        };
        let [Medium::Grid(m)] = &scene.media[..] else {
            return Err(bad("p1 renders scenes with exactly one medium".into()));
        };
        if (m.world_from_medium().matrix3.determinant().abs() - 1.0).abs() > 1e-4 {
            return Err(bad(
                "p1 does not support medium transforms that scale yet".into()
            ));
        }
        let dims = self.resolution.unwrap_or_else(|| {
            let dims = m
                .density
                .dims()
                .map(|n| ((n as f32 * self.grid_scale).round() as usize).max(16));
            if m.density.layout() != "sparse" {
                return dims;
            }
            // A sparse density: the solve's arrays (about ten f64 values a cell) stay in
            // proportion to the stored voxels, at most one cell per 8 stored values.
            let budget = (m.density.memory_bytes() / 32).max(SPARSE_P1_CELLS_FLOOR);
            crate::light_grid::capped_cells(dims, budget, 16)
        });
        let n = voltrace_core::grid::check_dims(dims)?;
        let bounds = m.density.bounds();
        let cell = bounds.extent() / Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32);
        let h = [cell.x as f64, cell.y as f64, cell.z as f64];
        let (nx, ny) = (dims[0], dims[1]);
        let g = m.phase.mean_cosine() as f64;
        // The RGB-mean albedo (per cell with an albedo grid).
        let w = m.albedo.dot(Vec3::splat(1.0 / 3.0)) as f64;
        if m.albedo_grid.is_some() && self.series_order.is_some() {
            return Err(RenderError::Settings {
                key: "render.p1_series_order",
                message:
                    "the perturbation series needs one albedo for the whole medium (no albedo_grid)"
                        .into(),
            });
        }
        let sigma_floor = self.sigma_floor as f64 / bounds.extent().length() as f64;
        let centre = |c: usize| {
            let (i, j, k) = (c % nx, (c / nx) % ny, c / (nx * ny));
            bounds.min + cell * (Vec3::new(i as f32, j as f32, k as f32) + Vec3::splat(0.5))
        };

        // Per-cell coefficients and sources.
        struct CellData {
            sigma_s: f64,
            sigma_a: f64,
            sigma_tp: f64,
            q0: f64,
            q1: Vec3,
        }
        let cells: Vec<CellData> = (0..n)
            .into_par_iter()
            .map(|c| {
                let p = centre(c);
                let sigma_t = (m.kappa * m.density.sample(p)) as f64;
                let w = m.albedo_at(p).dot(Vec3::splat(1.0 / 3.0)) as f64;
                let sigma_s = w * sigma_t;
                let pw = m.world_from_medium().transform_point3(p);
                let (mut q0, mut q1) = (0.0f64, Vec3::ZERO);
                // With the second order exact, its sweeps set the sources instead (below).
                let first_scattered = self.exact_orders == 1;
                if first_scattered && m.emits() {
                    // Isotropic emission j_e = sigma_a Le feeds the fluence with 4 pi j_e.
                    let le = m.le_at(p).dot(Vec3::splat(1.0 / 3.0)) as f64;
                    q0 += 4.0 * std::f64::consts::PI * (1.0 - w) * sigma_t * le;
                }
                let lights = if first_scattered {
                    &scene.lights[..]
                } else {
                    &[]
                };
                for (li, light) in lights.iter().enumerate() {
                    let ls = light.sample(pw);
                    let e = ls.irradiance.dot(Vec3::splat(1.0 / 3.0))
                        * pass.grids[0][li].transmittance(p);
                    q0 += sigma_s * e as f64;
                    // Travel direction in medium space (unit).
                    let travel = m
                        .medium_from_world()
                        .transform_vector3(-ls.wi)
                        .normalize_or_zero();
                    q1 += travel * (sigma_s * g) as f32 * e;
                }
                CellData {
                    sigma_s,
                    sigma_a: (1.0 - w) * sigma_t,
                    sigma_tp: (sigma_t * (1.0 - w * g)).max(sigma_floor),
                    q0,
                    q1,
                }
            })
            .collect();
        // The second order by discrete-ordinates sweeps: (phi1, E1) of the once-scattered
        // light, whose scattering becomes P1's source.
        let once_scattered = match self.exact_orders {
            1 => None,
            2 => Some(self.once_scattered(scene, pass, m, dims, cell)),
            k => {
                return Err(RenderError::Settings {
                    key: "render.p1_exact_orders",
                    message: format!("{k}: must be 1 or 2"),
                })
            }
        };
        if !self.diffusion {
            return match once_scattered {
                Some(field) => Ok(P1Solution {
                    dims,
                    bounds,
                    inv_cell: cell.recip(),
                    field,
                    iterations: 0,
                    residual: 0.0,
                }),
                None => Err(RenderError::Settings {
                    key: "render.p1_diffusion",
                    message: "false needs p1_exact_orders = 2 (there is nothing else to render)"
                        .into(),
                }),
            };
        }
        let mut cells = cells;
        if let Some(field1) = &once_scattered {
            cells.par_iter_mut().zip(field1).for_each(|(cd, f)| {
                let sigma_s = cd.sigma_s;
                cd.q0 = sigma_s * f.x as f64;
                cd.q1 = Vec3::new(f.y, f.z, f.w) * (sigma_s * g) as f32;
            });
        }
        let area = [h[1] * h[2], h[0] * h[2], h[0] * h[1]];
        let volume = h[0] * h[1] * h[2];
        let strides = [1, nx, nx * ny];
        // The finite-volume system for given diffusion coefficients, gathered per cell
        // (each face's conductance computed by both its cells, identically), in parallel.
        let assemble = |d_coef: &[f64], absorption: bool| {
            // Marshak's condition on a box face: conductance 2D / (h + 4D) per unit area.
            let marshak = |c: usize, a: usize| area[a] * 2.0 * d_coef[c] / (h[a] + 4.0 * d_coef[c]);
            // Interior face between c and its upper neighbour along a: harmonic mean of D.
            let face = |c: usize, a: usize| {
                let (d0, d1) = (d_coef[c], d_coef[c + strides[a]]);
                area[a] * 2.0 * d0 * d1 / (d0 + d1) / h[a]
            };
            let q1s = |c: usize, a: usize| cells[c].q1[a] as f64 / cells[c].sigma_tp;
            let rows: Vec<[f64; 5]> = (0..n)
                .into_par_iter()
                .map(|c| {
                    let idx = [c % nx, (c / nx) % ny, c / (nx * ny)];
                    let mut diag = if absorption {
                        cells[c].sigma_a * volume
                    } else {
                        0.0
                    };
                    let mut rhs = cells[c].q0 * volume;
                    let mut up = [0.0f64; 3];
                    for a in 0..3 {
                        let q1c = q1s(c, a);
                        if idx[a] + 1 < dims[a] {
                            up[a] = face(c, a);
                            diag += up[a];
                            // -div(Q1 / sigma_t'): the face value leaves c.
                            rhs -= area[a] * 0.5 * (q1c + q1s(c + strides[a], a));
                        } else {
                            diag += marshak(c, a);
                            rhs -= area[a] * q1c;
                        }
                        if idx[a] > 0 {
                            let lo = c - strides[a];
                            diag += face(lo, a);
                            rhs += area[a] * 0.5 * (q1s(lo, a) + q1c);
                        } else {
                            diag += marshak(c, a);
                            rhs += area[a] * q1c;
                        }
                    }
                    [diag, up[0], up[1], up[2], rhs]
                })
                .collect();
            let col = |k: usize| -> Vec<f64> { rows.par_iter().map(|r| r[k]).collect() };
            (
                Operator {
                    dims,
                    diag: col(0),
                    cx: col(1),
                    cy: col(2),
                    cz: col(3),
                },
                col(4),
            )
        };
        // Central-difference gradient of phi at a cell (one-sided at the box faces).
        let gradient = |phi: &[f64], c: usize| {
            let idx = [c % nx, (c / nx) % ny, c / (nx * ny)];
            let mut grad = [0.0f64; 3];
            for a in 0..3 {
                let lo = if idx[a] > 0 {
                    phi[c - strides[a]]
                } else {
                    phi[c]
                };
                let hi = if idx[a] + 1 < dims[a] {
                    phi[c + strides[a]]
                } else {
                    phi[c]
                };
                let span =
                    (usize::from(idx[a] > 0) + usize::from(idx[a] + 1 < dims[a])).max(1) as f64;
                grad[a] = (hi - lo) / (span * h[a]);
            }
            grad
        };

        // Plain P1: D = 1 / (3 sigma_t'). With the flux limiter, D is re-evaluated from
        // the last solution and the system solved again (lagged coefficients).
        let mut d_coef: Vec<f64> = cells.iter().map(|c| 1.0 / (3.0 * c.sigma_tp)).collect();
        let passes = match self.flux_limiter {
            FluxLimiter::None => 1,
            FluxLimiter::LevermorePomraning | FluxLimiter::Sum => 1 + LIMITER_PASSES,
        };
        let mut phi = Vec::new();
        let (mut iterations, mut residual) = (0usize, 0.0f64);
        for pass in 0..passes {
            if pass > 0 {
                // R = |grad phi| / (sigma_t' phi), with phi floored at a millionth of its
                // peak and R capped, so that cells where phi vanishes keep a finite D and
                // never decouple from their neighbours.
                let phi_floor = 1e-6 * phi.iter().copied().fold(0.0f64, f64::max).max(1e-300);
                d_coef = (0..n)
                    .into_par_iter()
                    .map(|c| {
                        let g = gradient(&phi, c);
                        let grad = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
                        let r =
                            (grad / (cells[c].sigma_tp * phi[c].max(phi_floor))).min(LIMITER_MAX_R);
                        let lambda = match self.flux_limiter {
                            FluxLimiter::Sum => sum_limiter(r),
                            _ => levermore_pomraning(r),
                        };
                        lambda / cells[c].sigma_tp
                    })
                    .collect();
            }
            // Intermediate passes only set the limiter's coefficients.
            let tol = if pass + 1 == passes {
                self.tolerance
            } else {
                LIMITER_TOLERANCE.max(self.tolerance)
            };
            let (x, it, res) = match self.series_order {
                None => {
                    let (op, rhs) = assemble(&d_coef, true);
                    self.solve_checked(&op, &rhs, (pass > 0).then_some(&phi[..]), tol)?
                }
                Some(order) => {
                    // The paper's perturbation series in beta = 1 - w (§4): conservative
                    // solves K phi_k, each forced by the order before.
                    let (k_op, rhs) = assemble(&d_coef, false);
                    let beta = 1.0 - w;
                    // The source per unit albedo, S = rhs / w: then (K + beta B) phi = (1 - beta) S.
                    let source: Vec<f64> = rhs.iter().map(|r| r / w.max(1e-12)).collect();
                    let b_diag: Vec<f64> = cells
                        .iter()
                        .map(|c| c.sigma_a / beta.max(1e-300) * volume)
                        .collect();
                    let (mut term, mut it_sum, mut res_max) = {
                        let (x, it, res) =
                            self.solve_checked(&k_op, &source, None, self.tolerance)?;
                        (x, it, res)
                    };
                    let mut sum = term.clone();
                    let mut last_norm = dot(&term, &term).sqrt();
                    let mut scale = 1.0;
                    for k in 1..=order {
                        // K phi_k = -B phi_(k-1) (and -S at first order).
                        let forcing: Vec<f64> = (0..n)
                            .map(|c| -b_diag[c] * term[c] - if k == 1 { source[c] } else { 0.0 })
                            .collect();
                        let (x, it, res) =
                            self.solve_checked(&k_op, &forcing, None, self.tolerance)?;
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
                    (sum, it_sum, res_max)
                }
            };
            iterations += it;
            residual = res;
            phi = x;
        }
        // Flux E = Q1 / sigma_t' - D grad(phi) (for plain P1, (Q1 - grad(phi) / 3) / sigma_t').
        let field: Vec<Vec4> = (0..n)
            .into_par_iter()
            .map(|c| {
                let grad = gradient(&phi, c);
                let cd = &cells[c];
                let e = |a: usize| (cd.q1[a] as f64 / cd.sigma_tp - d_coef[c] * grad[a]) as f32;
                let once = once_scattered.as_ref().map_or(Vec4::ZERO, |f| f[c]);
                Vec4::new(phi[c].max(0.0) as f32, e(0), e(1), e(2)) + once
            })
            .collect();
        Ok(P1Solution {
            dims,
            bounds,
            inv_cell: cell.recip(),
            field,
            iterations,
            residual,
        })
    }

    /// The once-scattered light's (phi1, E1) per P1 cell. sigma_t and the sources are
    /// averaged over about one point per density voxel in each cell (up to 4^3): they
    /// set the transmittance along the sweeps.
    fn once_scattered(
        &self,
        scene: &Scene,
        pass: &LightPass,
        m: &GridMedium,
        p1_dims: [usize; 3],
        p1_cell: Vec3,
    ) -> Vec<Vec4> {
        let bounds = m.density.bounds();
        // A P1 grid finer than the default scale (p1_grid_scale above 0.5) gets its second
        // order swept at the default scale and interpolated: the field is smooth on that
        // scale (on the benchmark cloud at full resolution, 7.9% relative RMSE against
        // 8.3% swept at full resolution, in a third of the time). An explicit
        // p1_resolution is swept as given.
        let dims = match self.resolution {
            None if self.grid_scale > DEFAULT_GRID_SCALE => {
                let density_dims = m.density.dims();
                [0, 1, 2].map(|a| {
                    let default = (density_dims[a] as f32 * DEFAULT_GRID_SCALE).round() as usize;
                    p1_dims[a].min(default.max(16))
                })
            }
            _ => p1_dims,
        };
        let cell = bounds.extent() / Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32);
        let [nx, ny, nz] = dims;
        let n = nx * ny * nz;
        let voxel = m.density.voxel_size();
        let points = [0, 1, 2].map(|a| ((cell[a] / voxel[a]).round() as usize).clamp(1, 4));
        let samples = points[0] * points[1] * points[2];
        let isotropic_phase = matches!(m.phase, PhaseFunction::Isotropic);
        let lights = scene.lights.len();
        struct CellSource {
            sigma_t: f32,
            isotropic: f32,
            /// Per light: sigma_s E_i T_i and its travel direction (medium space).
            scattered: Vec<(f32, Vec3)>,
        }
        let per_cell: Vec<CellSource> = (0..n)
            .into_par_iter()
            .map(|c| {
                let (i, j, k) = (c % nx, (c / nx) % ny, c / (nx * ny));
                let corner = bounds.min + cell * Vec3::new(i as f32, j as f32, k as f32);
                let (mut sigma_t_sum, mut iso_sum) = (0.0f32, 0.0f32);
                let mut scattered = vec![(0.0f32, Vec3::ZERO); lights];
                for sub in 0..samples {
                    let at = [
                        sub % points[0],
                        (sub / points[0]) % points[1],
                        sub / (points[0] * points[1]),
                    ];
                    let offset = Vec3::from_array(
                        [0, 1, 2].map(|a| (at[a] as f32 + 0.5) / points[a] as f32),
                    );
                    let p = corner + cell * offset;
                    let sigma_t = m.kappa * m.density.sample(p);
                    sigma_t_sum += sigma_t;
                    if sigma_t <= 0.0 {
                        continue;
                    }
                    let w = m.albedo_at(p).dot(Vec3::splat(1.0 / 3.0));
                    if m.emits() {
                        iso_sum += (1.0 - w) * sigma_t * m.le_at(p).dot(Vec3::splat(1.0 / 3.0));
                    }
                    let pw = m.world_from_medium().transform_point3(p);
                    for (li, light) in scene.lights.iter().enumerate() {
                        let ls = light.sample(pw);
                        let e = ls.irradiance.dot(Vec3::splat(1.0 / 3.0))
                            * pass.grids[0][li].transmittance(p);
                        scattered[li].0 += w * sigma_t * e;
                        scattered[li].1 += m.medium_from_world().transform_vector3(-ls.wi);
                    }
                }
                let inv = 1.0 / samples as f32;
                let mut isotropic = iso_sum * inv;
                for s in &mut scattered {
                    s.0 *= inv;
                    s.1 = s.1.normalize_or_zero();
                }
                if isotropic_phase {
                    isotropic +=
                        scattered.iter().map(|s| s.0).sum::<f32>() / (4.0 * std::f32::consts::PI);
                }
                CellSource {
                    sigma_t: sigma_t_sum * inv,
                    isotropic,
                    scattered,
                }
            })
            .collect();
        let directional = if isotropic_phase {
            Vec::new()
        } else {
            (0..lights)
                .map(|li| DirectionalSource {
                    travel: per_cell.iter().map(|c| c.scattered[li].1).collect(),
                    scattered: per_cell.iter().map(|c| c.scattered[li].0).collect(),
                })
                .collect()
        };
        let field = OnceScatteringSource::new(
            dims,
            cell,
            per_cell.iter().map(|c| c.sigma_t).collect(),
            per_cell.iter().map(|c| c.isotropic).collect(),
            directional,
            m.phase,
        )
        .field(self.directions);
        if dims == p1_dims {
            return field;
        }
        let [px, py, pz] = p1_dims;
        let inv_cell = cell.recip();
        (0..px * py * pz)
            .into_par_iter()
            .map(|c| {
                let at = Vec3::new(
                    (c % px) as f32,
                    ((c / px) % py) as f32,
                    (c / (px * py)) as f32,
                );
                let p = bounds.min + p1_cell * (at + Vec3::splat(0.5));
                sample_cell_centred(&field, dims, bounds.min, inv_cell, p)
            })
            .collect()
    }

    /// Solves `a x = b` with the configured solver; an error if it does not converge.
    fn solve_checked(
        &self,
        a: &Operator,
        b: &[f64],
        x0: Option<&[f64]>,
        tolerance: f64,
    ) -> Result<(Vec<f64>, usize, f64), RenderError> {
        let (x, it, residual) = match self.solver {
            P1Solver::ConjugateGradient => self.conjugate_gradient(a, b, x0, tolerance),
            P1Solver::Sor => self.sor(a, b, x0, tolerance),
            P1Solver::Multigrid => {
                let mg = super::multigrid::Hierarchy::<f32>::new(a);
                self.preconditioned_cg(a, b, x0, tolerance, |r, z| mg.v_cycle(r, z))
            }
        };
        if residual.is_nan() || residual > tolerance {
            return Err(RenderError::Settings {
                key: "render.p1_max_iterations",
                message: format!(
                    "the P1 solver stopped after {it} iterations at relative residual {residual:.3e} \
                     (tolerance {tolerance:.1e}); raise p1_max_iterations or p1_tolerance",
                ),
            });
        }
        Ok((x, it, residual))
    }

    fn conjugate_gradient(
        &self,
        a: &Operator,
        b: &[f64],
        x0: Option<&[f64]>,
        tolerance: f64,
    ) -> (Vec<f64>, usize, f64) {
        let inv_diag: Vec<f64> = a.diag.iter().map(|d| 1.0 / d).collect();
        self.preconditioned_cg(a, b, x0, tolerance, |r, z| {
            z.par_iter_mut()
                .zip(r)
                .zip(&inv_diag)
                .for_each(|((z, r), d)| *z = r * d)
        })
    }

    /// Conjugate gradients with the symmetric preconditioner `precondition(r, z)`,
    /// z ~ A^-1 r, from `x0` (the previous flux-limiter pass) when given.
    fn preconditioned_cg(
        &self,
        a: &Operator,
        b: &[f64],
        x0: Option<&[f64]>,
        tolerance: f64,
        precondition: impl Fn(&[f64], &mut [f64]),
    ) -> (Vec<f64>, usize, f64) {
        let n = b.len();
        let b_norm = dot(b, b).sqrt().max(1e-300);
        let (mut x, mut r) = match x0 {
            Some(x0) => {
                let mut ax = vec![0.0; n];
                a.apply(x0, &mut ax);
                (
                    x0.to_vec(),
                    b.iter()
                        .zip(&ax)
                        .map(|(b, ax)| b - ax)
                        .collect::<Vec<f64>>(),
                )
            }
            None => (vec![0.0; n], b.to_vec()),
        };
        if dot(&r, &r).sqrt() / b_norm <= tolerance {
            let residual = dot(&r, &r).sqrt() / b_norm;
            return (x, 0, residual);
        }
        let mut z = vec![0.0; n];
        precondition(&r, &mut z);
        let mut p = z.clone();
        let mut ap = vec![0.0; n];
        let mut rz = dot(&r, &z);
        let mut residual = 1.0;
        for it in 1..=self.max_iterations {
            a.apply(&p, &mut ap);
            let alpha = rz / dot(&p, &ap);
            // x += alpha p, r -= alpha A p and |r|^2 in one pass (fixed chunks: the sum
            // does not depend on the thread count).
            let rr: f64 = x
                .par_chunks_mut(4096)
                .zip(r.par_chunks_mut(4096))
                .zip(p.par_chunks(4096).zip(ap.par_chunks(4096)))
                .map(|((x, r), (p, ap))| {
                    let mut s = 0.0;
                    for i in 0..x.len() {
                        x[i] += alpha * p[i];
                        r[i] -= alpha * ap[i];
                        s += r[i] * r[i];
                    }
                    s
                })
                .collect::<Vec<f64>>()
                .iter()
                .sum();
            residual = rr.sqrt() / b_norm;
            if residual <= tolerance {
                return (x, it, residual);
            }
            precondition(&r, &mut z);
            let rz_new = dot(&r, &z);
            let beta = rz_new / rz;
            rz = rz_new;
            p.par_iter_mut()
                .zip(&z)
                .for_each(|(p, z)| *p = z + beta * *p);
        }
        (x, self.max_iterations, residual)
    }

    fn sor(
        &self,
        a: &Operator,
        b: &[f64],
        x0: Option<&[f64]>,
        tolerance: f64,
    ) -> (Vec<f64>, usize, f64) {
        let [nx, ny, nz] = a.dims;
        let n = b.len();
        let omega = 1.9;
        let b_norm = dot(b, b).sqrt().max(1e-300);
        let mut x = x0.map_or_else(|| vec![0.0f64; n], <[f64]>::to_vec);
        let mut ax = vec![0.0f64; n];
        let mut residual = 1.0;
        for it in 1..=self.max_iterations {
            // Red then black cells: each half updates from the other's values only.
            for colour in 0..2 {
                for k in 0..nz {
                    for j in 0..ny {
                        for i in ((j + k + colour) % 2..nx).step_by(2) {
                            let c = (k * ny + j) * nx + i;
                            let mut s = b[c];
                            if i + 1 < nx {
                                s += a.cx[c] * x[c + 1];
                            }
                            if i > 0 {
                                s += a.cx[c - 1] * x[c - 1];
                            }
                            if j + 1 < ny {
                                s += a.cy[c] * x[c + nx];
                            }
                            if j > 0 {
                                s += a.cy[c - nx] * x[c - nx];
                            }
                            if k + 1 < nz {
                                s += a.cz[c] * x[c + nx * ny];
                            }
                            if k > 0 {
                                s += a.cz[c - nx * ny] * x[c - nx * ny];
                            }
                            x[c] += omega * (s / a.diag[c] - x[c]);
                        }
                    }
                }
            }
            if it % 10 == 0 || it == self.max_iterations {
                a.apply(&x, &mut ax);
                let r: f64 = ax.iter().zip(b).map(|(p, q)| (p - q) * (p - q)).sum();
                residual = r.sqrt() / b_norm;
                if residual <= tolerance {
                    return (x, it, residual);
                }
            }
        }
        (x, self.max_iterations, residual)
    }
}

/// The multiply-scattered source term sigma_s (phi + 3 g E . wo) / (4 pi) per unit
/// sigma_s, at a medium-space point, `wo_medium` toward the eye (unit, medium space).
#[inline]
pub(crate) fn multiple_scattering(
    sol: &P1Solution,
    m: &GridMedium,
    p_medium: Vec3,
    wo_medium: Vec3,
) -> f32 {
    let f = sol.sample(p_medium);
    let g = m.phase.mean_cosine();
    ((f.x + 3.0 * g * Vec3::new(f.y, f.z, f.w).dot(wo_medium)) / (4.0 * std::f32::consts::PI))
        .max(0.0)
}
