//! Pass 1 of the two-pass method (Kajiya & Von Herzen 1984, §3.2; docs/THEORY.md §4.1): for
//! each light i and each medium, a grid of the optical depth tau_i(x) from the grid's
//! nodes to the light, so that pass 2 finds the light reaching any point,
//! `I_i(x) = L_i(x) exp(-tau_i(x))`, by one trilinear lookup.
//!
//! Two ways to fill it (`[render] light_grid_method`):
//! - `"columns"` (default, directional lights): the grid is aligned with the light, its
//!   third axis along the light's travel direction, so every column of nodes lies on one
//!   light ray and tau is a running Simpson sum down the column: no interpolation between
//!   nodes, no numerical diffusion of shadow edges, O(N^3) work.
//! - `"march"` (point lights always, and every light when media overlap): the grid is
//!   the medium's own lattice and each node marches to the light on its own, O(N^4).
//!
//! Deviations from K&VH, both for accuracy:
//! - The grid stores optical depth, not the attenuated light; the light's unattenuated
//!   value (1/r^2 for point lights) is evaluated exactly at lookup. tau is smooth where
//!   I is not (near a point light), and interpolating tau is exact for homogeneous media.
//! - Nodes sit on cell corners (n + 1 per axis), so the grid interpolates up to the box
//!   faces instead of holding edge values in a half-cell shell; the columns grid is
//!   light-aligned rather than density-aligned.
//!
//! Resolution: `light_grid_scale` (cells per density voxel) or `light_grid_resolution`
//! (cells `[nx, ny, nz]` of the medium's box); the columns grid uses the same spacing,
//! measured along each of its axes. Unset, one cell per voxel as far as
//! `light_grid_budget` allows: the budget's nodes are shared by all grids of the pass,
//! and a grid that would hold more has its spacing widened, the same factor on every
//! axis (the pass records the coarsest factor, [`LightPass::coarsened`]); an explicit
//! resolution that does not fit is an error naming its key and the budget.

use crate::march::{optical_depth, Media};
use crate::settings::{LightGridMethod, LightGridSettings};
use crate::{RenderError, Scene};
use glam::{Affine3A, Mat3, Vec3};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use voltrace_core::{Bounds3, DensityGrid, Ray};
use voltrace_media::{AnalyticMedium, GridMedium, Light, Medium};

/// Optical depth stored at nodes that a surface hides from the light: exp(-40) ~ 4e-18,
/// a shadow, yet finite so interpolation across the shadow's edge stays smooth.
pub const OCCLUDED_TAU: f32 = 40.0;

/// Values on the nodes of a regular lattice spanning a box, corners included, with
/// trilinear interpolation (clamped to the box).
#[derive(Clone, Debug)]
pub(crate) struct NodeGrid {
    dims: [usize; 3],
    min: Vec3,
    spacing: Vec3,
    inv_spacing: Vec3,
    data: Vec<f32>,
}

impl NodeGrid {
    fn new(bounds: Bounds3, cells: [usize; 3]) -> Result<Self, RenderError> {
        let dims = cells.map(|c| c + 1);
        let len = voltrace_core::grid::check_dims(dims)?;
        let mut data = Vec::new();
        data.try_reserve_exact(len)
            .map_err(|_| voltrace_core::GridError::OutOfMemory {
                bytes: len as u64 * 4,
            })?;
        data.resize(len, 0.0);
        let spacing =
            bounds.extent() / Vec3::new(cells[0] as f32, cells[1] as f32, cells[2] as f32);
        Ok(Self {
            dims,
            min: bounds.min,
            spacing,
            inv_spacing: spacing.recip(),
            data,
        })
    }

    /// Node counts `[nx, ny, nz]`.
    #[cfg(test)]
    fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Position of node `(i, j, k)`.
    #[inline]
    pub fn node(&self, i: usize, j: usize, k: usize) -> Vec3 {
        self.min + self.spacing * Vec3::new(i as f32, j as f32, k as f32)
    }

    /// Value at node `(i, j, k)`.
    #[cfg(test)]
    fn value(&self, i: usize, j: usize, k: usize) -> f32 {
        self.data[(k * self.dims[1] + j) * self.dims[0] + i]
    }

    /// Trilinear value at `p`, clamped to the box.
    #[inline]
    pub fn sample(&self, p: Vec3) -> f32 {
        self.sample_nodes((p - self.min) * self.inv_spacing)
    }

    /// The map from the grid's space to node coordinates (nodes at integers).
    pub fn nodes_from_grid(&self) -> Affine3A {
        Affine3A::from_scale(self.inv_spacing) * Affine3A::from_translation(-self.min)
    }

    /// [`NodeGrid::sample_nodes`] at `N` points given as coordinate arrays `u` (x, y,
    /// z), into `out`: the same values bit for bit, with the arithmetic in vectorizable
    /// loops (only the reads stay scalar).
    #[inline(always)]
    pub fn sample_nodes_chunk<const N: usize>(&self, u: [&[f32; N]; 3], out: &mut [f32; N]) {
        let mut corner = [[0usize; N]; 3];
        let mut f = [[0.0f32; N]; 3];
        for a in 0..3 {
            let last = (self.dims[a] - 1) as f32;
            for i in 0..N {
                // NaN maps to the corner (max/min drop NaN), never out of bounds.
                let c = u[a][i].max(0.0).min(last);
                // SAFETY: to_int_unchecked needs a finite value that fits i32 after
                // truncation. c is not NaN (max(0.0) maps NaN to 0), at least 0 and at
                // most `last`, the node count (cells + 1 >= 1) less one; the second min
                // (the largest f32 below 2^31) keeps it within i32 for any count.
                let ic = unsafe { c.min(2_147_483_520.0).to_int_unchecked::<i32>() }
                    .min(self.dims[a] as i32 - 2);
                corner[a][i] = ic as usize;
                f[a][i] = c - ic as f32;
            }
        }
        let nx = self.dims[0];
        let nxy = nx * self.dims[1];
        let base = |i: usize| (corner[2][i] * self.dims[1] + corner[1][i]) * nx + corner[0][i];
        let offsets = [0, 1, nx, nx + 1, nxy, nxy + 1, nxy + nx, nxy + nx + 1];
        // Node lookups clamp to the box: every point counts.
        voltrace_core::grid::trilinear_chunk(&self.data, base, offsets, &f, &[true; N], out);
    }

    /// [`NodeGrid::sample`] at a point in node coordinates (see
    /// [`NodeGrid::nodes_from_grid`]).
    #[inline(always)]
    pub fn sample_nodes(&self, u: Vec3) -> f32 {
        let last = Vec3::new(
            (self.dims[0] - 1) as f32,
            (self.dims[1] - 1) as f32,
            (self.dims[2] - 1) as f32,
        );
        // NaN maps to the corner (max/min drop NaN), never out of bounds.
        let u = u.max(Vec3::ZERO).min(last);
        let i = (u.x as usize).min(self.dims[0] - 2);
        let j = (u.y as usize).min(self.dims[1] - 2);
        let k = (u.z as usize).min(self.dims[2] - 2);
        let f = u - Vec3::new(i as f32, j as f32, k as f32);
        let nx = self.dims[0];
        let nxy = nx * self.dims[1];
        let b = (k * self.dims[1] + j) * nx + i;
        // One bounds check for the 2x2x2 neighbourhood.
        let d = &self.data[b..=b + nxy + nx + 1];
        let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
        let c00 = lerp(d[0], d[1], f.x);
        let c10 = lerp(d[nx], d[nx + 1], f.x);
        let c01 = lerp(d[nxy], d[nxy + 1], f.x);
        let c11 = lerp(d[nxy + nx], d[nxy + nx + 1], f.x);
        lerp(lerp(c00, c10, f.y), lerp(c01, c11, f.y), f.z)
    }
}

/// The optical depth toward one light over one medium's box.
#[derive(Clone, Debug)]
pub struct LightGrid {
    /// tau at each node, in the grid's own space.
    pub(crate) tau: NodeGrid,
    /// Maps medium-space points into the grid's space (`None`: the same space).
    pub(crate) grid_from_medium: Option<Affine3A>,
    /// Light-aligned grids with surfaces: per column `(j, k)`, the distance along the
    /// column (grid x, from the grid's start) beyond which a surface hides the light.
    /// Interpolated across columns, it clips the light exactly at a plane and within a
    /// cell at a silhouette, without blurring tau along the column.
    pub(crate) column_shadow: Option<Vec<f32>>,
}

impl LightGrid {
    /// Nodes the grid holds.
    pub fn nodes(&self) -> usize {
        self.tau.data.len()
    }

    /// Optical depth toward the light at a medium-space point.
    #[inline]
    pub fn tau_at(&self, p_medium: Vec3) -> f32 {
        let q = match &self.grid_from_medium {
            None => p_medium,
            Some(t) => t.transform_point3(p_medium),
        };
        let tau = self.tau.sample(q);
        match &self.column_shadow {
            Some(shadow) if q.x - self.tau.min.x > self.column_shadow_at(shadow, q) => {
                tau + OCCLUDED_TAU
            }
            _ => tau,
        }
    }

    /// Optical depth of the media alone toward the light, ignoring surfaces (for callers
    /// that trace their own shadow ray against the surfaces).
    #[inline]
    pub fn media_tau_at(&self, p_medium: Vec3) -> f32 {
        match &self.grid_from_medium {
            None => self.tau.sample(p_medium),
            Some(t) => self.tau.sample(t.transform_point3(p_medium)),
        }
    }

    /// Bilinear interpolation of the column shadow distances at grid point `q`.
    #[inline]
    fn column_shadow_at(&self, shadow: &[f32], q: Vec3) -> f32 {
        let g = &self.tau;
        let (ny, nz) = (g.dims[1], g.dims[2]);
        let u = ((q.y - g.min.y) * g.inv_spacing.y).clamp(0.0, (ny - 1) as f32);
        let v = ((q.z - g.min.z) * g.inv_spacing.z).clamp(0.0, (nz - 1) as f32);
        let (j, k) = ((u as usize).min(ny - 2), (v as usize).min(nz - 2));
        let (fu, fv) = (u - j as f32, v - k as f32);
        let at = |j: usize, k: usize| shadow[k * ny + j];
        let a = at(j, k) + (at(j + 1, k) - at(j, k)) * fu;
        let b = at(j, k + 1) + (at(j + 1, k + 1) - at(j, k + 1)) * fu;
        a + (b - a) * fv
    }

    /// Transmittance toward the light at a medium-space point.
    #[inline]
    pub fn transmittance(&self, p_medium: Vec3) -> f32 {
        (-self.tau_at(p_medium)).exp()
    }
}

/// Every light grid of a scene: `grids[medium][light]`.
#[derive(Clone, Debug)]
pub struct LightPass {
    /// Indexed by medium, then light.
    pub grids: Vec<Vec<LightGrid>>,
    /// Density lookups made.
    pub density_lookups: u64,
    /// The directional lights that stand for each sky or environment map.
    pub sky_directions: usize,
    /// The point lights that stand for each area light.
    pub area_light_points: usize,
    /// The largest factor by which the automatic resolution's spacing was widened to
    /// fit `light_grid_budget` (1: none).
    pub coarsened: f32,
}

impl LightPass {
    /// Runs pass 1. `h` is the march step in scene units (as for eye rays).
    /// Skies and environment maps are lit as `settings.sky_directions` directional
    /// lights each ([`Scene::with_directions`]), one grid per direction.
    pub fn build(scene: &Scene, settings: &LightGridSettings, h: f32) -> Result<Self, RenderError> {
        Self::build_interruptible(scene, settings, h, &AtomicBool::new(false))
    }

    /// As [`LightPass::build`], stopping once `cancel` is set (checked between the
    /// columns or nodes of each grid) with [`RenderError::Interrupted`].
    pub fn build_interruptible(
        scene: &Scene,
        settings: &LightGridSettings,
        h: f32,
        cancel: &AtomicBool,
    ) -> Result<Self, RenderError> {
        let scene = &*scene.with_directions(settings.sky_directions, settings.area_light_points);
        let mut grids = Vec::with_capacity(scene.media.len());
        let mut lookups = 0u64;
        // Each grid's share of the budget.
        let share = NodeBudget {
            nodes: settings.budget / (scene.media.len() * scene.lights.len()).max(1),
            total: settings.budget,
        };
        let mut coarsened = 1.0f32;
        for medium in &scene.media {
            let mut per_light = Vec::with_capacity(scene.lights.len());
            for light in &scene.lights {
                let (grid, n) = match medium {
                    Medium::Grid(m) => {
                        let (grid, n, f) = build_one(scene, m, light, settings, share, h, cancel)?;
                        coarsened = coarsened.max(f);
                        (grid, n)
                    }
                    Medium::Analytic(m) => build_analytic(scene, m, light, settings, h, cancel)?,
                };
                interrupted(cancel)?;
                lookups += n;
                per_light.push(grid);
            }
            grids.push(per_light);
        }
        Ok(Self {
            grids,
            density_lookups: lookups,
            sky_directions: settings.sky_directions,
            area_light_points: settings.area_light_points,
            coarsened,
        })
    }
}

/// Fewest nodes the automatic resolution of a sparse density's light grid is capped
/// at (2^22 nodes, 16 MiB).
pub const SPARSE_LIGHT_NODES_FLOOR: usize = 1 << 22;

/// Cell counts of a medium's light grid over its box: `light_grid_resolution`, else
/// `light_grid_scale` cells per voxel. For a sparse density the automatic resolution
/// is lowered, the same factor on every axis, until the grid holds no more nodes than
/// the density stores values (at least [`SPARSE_LIGHT_NODES_FLOOR`]), so that memory
/// stays in proportion to the active voxels: a 1024^3 box with 2% of it active gets a
/// light grid of about 290^3 nodes, not 1025^3.
fn light_cells(m: &GridMedium, s: &LightGridSettings) -> [usize; 3] {
    s.resolution.unwrap_or_else(|| {
        let cells = m.density.dims().map(|n| {
            ((n as f32 * s.scale.unwrap_or(1.0)).round() as usize)
                .max(s.min_cells)
                .max(1)
        });
        if m.density.layout() != "sparse" {
            return cells;
        }
        let budget = (m.density.memory_bytes() / 4).max(SPARSE_LIGHT_NODES_FLOOR);
        capped_cells(cells, budget, s.min_cells)
    })
}

/// `cells` scaled down by one factor on every axis (never below `min_cells`, nor above
/// the original count) so that the nodes, `(cx + 1)(cy + 1)(cz + 1)`, number at most
/// about `budget`. Also caps the P1 grid of sparse densities.
pub(crate) fn capped_cells(cells: [usize; 3], budget: usize, min_cells: usize) -> [usize; 3] {
    let nodes = |c: [usize; 3]| c.iter().map(|&n| (n + 1) as f64).product::<f64>();
    if nodes(cells) <= budget as f64 {
        return cells;
    }
    let f = (budget as f64 / nodes(cells)).cbrt();
    cells.map(|n| {
        ((n as f64 * f).floor() as usize)
            .max(min_cells.min(n))
            .max(1)
    })
}

/// One light grid's share of `light_grid_budget`, and the whole budget.
#[derive(Clone, Copy, Debug)]
struct NodeBudget {
    nodes: usize,
    total: usize,
}

impl NodeBudget {
    /// Fits a grid of `nodes(f)` nodes at spacing factor `f` (1: as asked) for `m`
    /// to the share: `Ok(1)` when it fits, the widening factor when the resolution is
    /// automatic (which also holds at most [`AUTO_NODES_PER_VOXEL`] nodes per stored
    /// density value, one for a sparse density, at least [`SPARSE_LIGHT_NODES_FLOOR`]),
    /// else an error naming the key that set it.
    fn fit(
        &self,
        m: &GridMedium,
        s: &LightGridSettings,
        nodes: impl Fn(f32) -> f64,
    ) -> Result<f32, RenderError> {
        let asked = nodes(1.0);
        let automatic = s.resolution.is_none() && s.scale.is_none();
        // A sparse density's grid holds no more nodes than it stores values, light-aligned
        // grids included (the memory stays in proportion to the active voxels).
        let stored = m.density.memory_bytes() / 4;
        let per_voxel = if m.density.layout() == "sparse" {
            1
        } else {
            AUTO_NODES_PER_VOXEL
        };
        let cap = if automatic {
            self.nodes
                .min((stored * per_voxel).max(SPARSE_LIGHT_NODES_FLOOR))
        } else {
            self.nodes
        };
        if asked <= cap as f64 {
            return Ok(1.0);
        }
        let key = match (s.resolution, s.scale) {
            (Some(_), _) => Some("render.light_grid_resolution"),
            (None, Some(_)) => Some("render.light_grid_scale"),
            (None, None) => None,
        };
        if let Some(key) = key {
            return Err(RenderError::Settings {
                key,
                message: format!(
                    "a light grid would hold {asked:.0} nodes, over its share ({}) of \
                     render.light_grid_budget ({} nodes); lower {}, or raise the budget",
                    self.nodes,
                    self.total,
                    key.trim_start_matches("render.")
                ),
            });
        }
        // Widen until it fits (the node count falls about as f^-3).
        let mut f = (asked / cap as f64).cbrt() as f32;
        while nodes(f) > cap as f64 {
            f *= 1.05;
        }
        Ok(f)
    }
}

/// The automatic light grid holds at most this many nodes per value the density
/// stores (a light-aligned grid over a box holds up to about 5 times the box's).
const AUTO_NODES_PER_VOXEL: usize = 8;

/// The light grid of `m` for `light`, and the widening factor of its spacing that
/// fitted it to `budget` (1: none).
fn build_one(
    scene: &Scene,
    m: &GridMedium,
    light: &Light,
    s: &LightGridSettings,
    budget: NodeBudget,
    h: f32,
    cancel: &AtomicBool,
) -> Result<(LightGrid, u64, f32), RenderError> {
    let cells = light_cells(m, s);
    let bounds = m.density.bounds();
    let spacing = bounds.extent() / Vec3::new(cells[0] as f32, cells[1] as f32, cells[2] as f32);
    let grid_media = scene.media.iter().filter_map(Medium::as_grid).count();
    match (s.method, light) {
        (LightGridMethod::Columns, Light::Directional(l)) if grid_media == 1 => {
            let frame = ColumnFrame::new(m, l.direction, spacing);
            let f = budget.fit(m, s, |f| frame.nodes(f))?;
            let (grid, n) = columns(scene, m, &frame, f, h, cancel)?;
            Ok((grid, n, f))
        }
        _ => {
            let at = |f: f32| cells.map(|c| ((c as f32 / f).ceil() as usize).max(1));
            let f = budget.fit(m, s, |f| {
                at(f).iter().map(|&c| (c + 1) as f64).product::<f64>()
            })?;
            let mut tau = NodeGrid::new(bounds, at(f))?;
            let n = march_nodes(scene, m.world_from_medium(), light, h, &mut tau, cancel);
            Ok((
                LightGrid {
                    tau,
                    grid_from_medium: None,
                    column_shadow: None,
                },
                n,
                f,
            ))
        }
    }
}

/// The light grid of an analytic medium: over its box, the optical depth toward the
/// light through the grid media only (the shadows they cast into it); its own and
/// every other analytic medium's depth is added exactly at lookup; nodes hidden from
/// the light by a surface hold [`OCCLUDED_TAU`]. With neither grid media nor surfaces
/// in the scene the grid is a single zero cell.
fn build_analytic(
    scene: &Scene,
    m: &AnalyticMedium,
    light: &Light,
    s: &LightGridSettings,
    h: f32,
    cancel: &AtomicBool,
) -> Result<(LightGrid, u64), RenderError> {
    let casters = scene.media.iter().any(|m| m.as_grid().is_some()) || !scene.surfaces.is_empty();
    let cells = if casters {
        s.resolution.unwrap_or_else(|| {
            // The grid spacing the feature length, counted along the box.
            let ext = m.bounds.extent();
            let cell = ext.max_element() / (128.0 * s.scale.unwrap_or(1.0)).max(1.0);
            [ext.x, ext.y, ext.z].map(|e| ((e / cell).ceil() as usize).max(s.min_cells.min(4)))
        })
    } else {
        [1, 1, 1]
    };
    let mut tau = NodeGrid::new(m.bounds, cells)?;
    let n = if cells == [1, 1, 1] {
        0
    } else {
        march_nodes(scene, &Affine3A::IDENTITY, light, h, &mut tau, cancel)
    };
    Ok((
        LightGrid {
            tau,
            grid_from_medium: None,
            column_shadow: None,
        },
        n,
    ))
}

/// Every node independently: march from the node to the light through all grid media
/// (analytic media are added exactly at lookup); nodes a surface hides from the light
/// hold [`OCCLUDED_TAU`]. Once `cancel` is set the nodes left are skipped (the caller
/// checks it after each grid).
fn march_nodes(
    scene: &Scene,
    world_from_grid: &Affine3A,
    light: &Light,
    h: f32,
    grid: &mut NodeGrid,
    cancel: &AtomicBool,
) -> u64 {
    let [nx, ny, _] = grid.dims;
    let g = &*grid;
    let values: Vec<(f32, u64)> = (0..g.data.len())
        .into_par_iter()
        .map(|idx| {
            if cancel.load(Ordering::Relaxed) {
                return (0.0, 0);
            }
            let (i, j, k) = (idx % nx, (idx / nx) % ny, idx / (nx * ny));
            let p = world_from_grid.transform_point3(g.node(i, j, k));
            let ls = light.sample(p);
            let ray = Ray::new(p, ls.wi);
            // Thin glass panes pass light: their (grey) transmission as optical depth.
            let through = scene.surfaces.transmittance(&ray, ls.distance);
            if through == Vec3::ZERO {
                return (OCCLUDED_TAU, 0);
            }
            let panes = -(through.element_sum() / 3.0).ln();
            let t1 = ls.distance.min(far_distance(scene, &ray));
            let tau = panes + optical_depth(&scene.media, Media::Grids, &ray, 0.0, t1, h);
            (tau, (t1 / h).ceil() as u64)
        })
        .collect();
    grid.data = values.iter().map(|v| v.0).collect();
    values.iter().map(|v| v.1).sum()
}

/// [`RenderError::Interrupted`] once `cancel` is set.
fn interrupted(cancel: &AtomicBool) -> Result<(), RenderError> {
    if cancel.load(Ordering::Relaxed) {
        Err(RenderError::Interrupted("the light pass"))
    } else {
        Ok(())
    }
}

/// The farthest distance along `ray` at which any grid medium could lie.
fn far_distance(scene: &Scene, ray: &Ray) -> f32 {
    scene
        .media
        .iter()
        .filter_map(Medium::as_grid)
        .filter_map(|m| m.world_bounds().intersect(ray, 0.0, f32::INFINITY))
        .map(|(_, b)| b)
        .fold(0.0, f32::max)
}

/// For each column of a light-aligned grid, the distance along it (grid x from the
/// grid's start) beyond which a surface hides the light: the first surface met going
/// down the column, minus "the whole box" where a surface lies between the column's
/// start and the light, plus "the whole box" where none does.
fn column_shadows(
    scene: &Scene,
    m: &GridMedium,
    tau: &NodeGrid,
    medium_from_grid: &Affine3A,
    dir_world: Vec3,
    world_per_unit: f32,
) -> Vec<f32> {
    let geometry = &scene.surfaces.geometry;
    let (ny, nz) = (tau.dims[1], tau.dims[2]);
    let length = tau.spacing.x * (tau.dims[0] - 1) as f32;
    // Beyond the box either way, yet finite so that interpolation makes a soft edge.
    let (never, always) = (2.0 * length + tau.spacing.x, -length - tau.spacing.x);
    (0..ny * nz)
        .into_par_iter()
        .map(|row| {
            let (j, k) = (row % ny, row / ny);
            let start = tau.min + tau.spacing * Vec3::new(0.0, j as f32, k as f32);
            let top = m
                .world_from_medium()
                .transform_point3(medium_from_grid.transform_point3(start));
            if geometry.occluded(&Ray::new(top, dir_world), f32::INFINITY) {
                always
            } else {
                geometry
                    .intersect(&Ray::new(top, -dir_world), f32::INFINITY)
                    .map_or(never, |hit| (hit.t / world_per_unit).min(never))
            }
        })
        .collect()
}

/// A light-aligned grid for a directional light, in medium space: its x axis runs
/// along the light's travel direction (so each row of nodes, contiguous in memory, is
/// one column along a light ray) and y, z across it. The spacing along each axis is the
/// medium lattice spacing seen in that direction; tau is a running Simpson sum down
/// each row, integrated only where the row is inside the box.
/// Fills one column of a light-aligned grid: `out[i]` is the optical depth from the
/// column's start to node `i` (spacing `dx` along the light, medium units), the
/// extinction `sigma(s)` integrated by Simpson's rule in `sub` intervals per node
/// spacing over the part `[s_in, s_out]` inside the box. Ends at a box face are pulled
/// just inside, so they see the one-sided value there; the value at a node shared by
/// two intervals is looked up once. Intervals that meet none of `runs` (sorted,
/// disjoint: where the density may be non-zero) hold zero density and are not
/// sampled: the sums are those of sampling them. Returns the lookups made.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn column(
    out: &mut [f32],
    dx: f32,
    sub: usize,
    s_in: f32,
    s_out: f32,
    world_per_unit: f32,
    runs: &[(f32, f32)],
    sigma: impl Fn(f32) -> f32,
) -> u64 {
    let mut acc = 0.0f64;
    let mut count = 0u64;
    // sigma at the previous interval's end, where the next one starts.
    let mut carried: Option<(f32, f32)> = None;
    // The first run that does not end before the interval.
    let mut run = 0;
    for (i, v) in out.iter_mut().enumerate().skip(1) {
        let a = ((i - 1) as f32 * dx).max(s_in);
        let b = (i as f32 * dx).min(s_out);
        while run < runs.len() && runs[run].1 < a {
            run += 1;
        }
        let empty = runs.get(run).is_none_or(|&(start, _)| start > b);
        if b > a && empty {
            carried = None;
        } else if b > a {
            let ds = (b - a) / sub as f32;
            let eps = 1e-3 * ds;
            let start = match carried {
                Some((at, value)) if at == a => value,
                _ => {
                    count += 1;
                    sigma(if a == s_in { a + eps } else { a })
                }
            };
            let end = sigma(if b == s_out { b - eps } else { b });
            let mut sum = (start + end) as f64;
            for q in 1..sub {
                let w = if q % 2 == 1 { 4.0 } else { 2.0 };
                sum += w * sigma(a + ds * q as f32) as f64;
            }
            count += sub as u64;
            carried = Some((b, end));
            acc += sum * (ds * world_per_unit) as f64 / 3.0;
        }
        *v = acc as f32;
    }
    count
}

/// The frame of a light-aligned grid: its axes (the light's travel direction, then
/// two across), the medium's box in it, and the spacing along each axis.
struct ColumnFrame {
    dir_world: Vec3,
    along_light: Vec3,
    grid_from_medium: Affine3A,
    box_in_grid: Bounds3,
    spacing: Vec3,
}

impl ColumnFrame {
    fn new(m: &GridMedium, dir_world: Vec3, spacing: Vec3) -> Self {
        let toward_light = m.medium_from_world().transform_vector3(dir_world);
        let along_light = -toward_light.normalize();
        let (e1, e2) = along_light.any_orthonormal_pair();
        // grid_from_medium: rows are the grid axes (travel direction, then across).
        let grid_from_medium =
            Affine3A::from_mat3(Mat3::from_cols(along_light, e1, e2).transpose());
        let along = |e: Vec3| 1.0 / (e / spacing).length();
        Self {
            dir_world,
            along_light,
            grid_from_medium,
            box_in_grid: m.density.bounds().transformed(&grid_from_medium),
            spacing: Vec3::new(along(along_light), along(e1), along(e2)),
        }
    }

    /// Cells along each axis at `f` times the spacing.
    fn cells(&self, f: f32) -> [usize; 3] {
        let ext = self.box_in_grid.extent();
        [0, 1, 2].map(|a| ((ext[a] / (self.spacing[a] * f)).ceil() as usize).max(1))
    }

    /// Nodes at `f` times the spacing.
    fn nodes(&self, f: f32) -> f64 {
        self.cells(f).iter().map(|&c| (c + 1) as f64).product()
    }
}

fn columns(
    scene: &Scene,
    m: &GridMedium,
    frame: &ColumnFrame,
    f: f32,
    h: f32,
    cancel: &AtomicBool,
) -> Result<(LightGrid, u64), RenderError> {
    let (dir_world, along_light, grid_from_medium) =
        (frame.dir_world, frame.along_light, frame.grid_from_medium);
    let bounds = m.density.bounds();
    let mut tau = NodeGrid::new(frame.box_in_grid, frame.cells(f))?;
    // World length of one medium-space unit along the light: sigma_t is per world unit.
    let world_per_unit = m
        .world_from_medium()
        .transform_vector3(along_light)
        .length();
    let medium_from_grid = grid_from_medium.inverse();
    let nx = tau.dims[0];
    let dx = tau.spacing.x;
    // Simpson intervals per node spacing, so sub-steps are at most h (world units): the
    // fewest, rounded up to even.
    let sub = ((dx * world_per_unit / h).ceil() as usize)
        .max(2)
        .next_multiple_of(2);
    let kappa = m.kappa;
    let (min, spacing_grid, ny) = (tau.min, tau.spacing, tau.dims[1]);
    // Runs of the majorant's non-empty blocks are widened by this much (medium units)
    // against the rounding of their ends.
    let run_margin = 1e-4 * bounds.extent().length();
    let fill_row = |runs: &mut Vec<(f32, f32)>, row: usize, out: &mut [f32]| -> u64 {
        if cancel.load(Ordering::Relaxed) {
            return 0;
        }
        let (j, k) = (row % ny, row / ny);
        let start = min + spacing_grid * Vec3::new(0.0, j as f32, k as f32);
        let top = medium_from_grid.transform_point3(start);
        let ray = Ray::new(top, along_light);
        let Some((s_in, s_out)) = bounds.intersect(&ray, 0.0, f32::INFINITY) else {
            return 0;
        };
        runs.clear();
        for seg in m.density.majorant().segments(&ray, s_in, s_out) {
            if seg.max <= 0.0 {
                continue;
            }
            let (a, b) = (seg.t0 - run_margin, seg.t1 + run_margin);
            match runs.last_mut() {
                Some(last) if a <= last.1 => last.1 = last.1.max(b),
                _ => runs.push((a, b)),
            }
        }
        // The column over grid `g` (one copy per layout, each sampling without a
        // dispatch on the layout).
        macro_rules! column_of {
            ($g:expr) => {{
                let g = $g;
                let (scale, offset) = g.lattice_from_medium();
                let (u0, du) = (top * scale + offset, along_light * scale);
                column(out, dx, sub, s_in, s_out, world_per_unit, runs, |s| {
                    kappa * g.sample_lattice(u0 + du * s)
                })
            }};
        }
        match &*m.density {
            DensityGrid::Dense(g) => column_of!(g),
            DensityGrid::Sparse(g) => column_of!(g),
            g => column_of!(g),
        }
    };
    let lookups: u64 = tau
        .data
        .par_chunks_mut(nx)
        .enumerate()
        .map_init(Vec::new, |runs, (row, out)| fill_row(runs, row, out))
        .sum();
    interrupted(cancel)?;
    let column_shadow = (!scene.surfaces.is_empty())
        .then(|| column_shadows(scene, m, &tau, &medium_from_grid, dir_world, world_per_unit));
    Ok((
        LightGrid {
            tau,
            grid_from_medium: Some(grid_from_medium),
            column_shadow,
        },
        lookups,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::settings::LightGridSettings;

    #[test]
    fn a_column_skips_the_intervals_outside_its_runs_and_sums_the_same() {
        // Extinction only on [0.31, 0.47] and [0.83, 0.9]; the box is [0.05, 0.97].
        let sigma = |s: f32| {
            if (0.31..=0.47).contains(&s) || (0.83..=0.9).contains(&s) {
                3.0 + 10.0 * s
            } else {
                0.0
            }
        };
        let (dx, sub, s_in, s_out) = (0.04, 4, 0.05, 0.97);
        let mut every = vec![0.0f32; 26];
        let all = column(
            &mut every,
            dx,
            sub,
            s_in,
            s_out,
            1.5,
            &[(s_in, s_out)],
            sigma,
        );
        let mut skipping = vec![0.0f32; 26];
        let runs = [(0.3, 0.48), (0.82, 0.91)];
        let some = column(&mut skipping, dx, sub, s_in, s_out, 1.5, &runs, sigma);
        assert_eq!(every, skipping);
        assert!(every[25] > 0.5, "{every:?}");
        // The intervals outside the runs were not sampled.
        assert!(some < all / 2, "{some} lookups against {all}");
    }

    #[test]
    fn chunked_node_samples_equal_single_samples_bit_for_bit() {
        let bounds = Bounds3::new(Vec3::new(-1.0, 0.0, 0.5), Vec3::new(1.0, 0.5, 1.0));
        let mut g = NodeGrid::new(bounds, [7, 4, 3]).unwrap();
        for (i, v) in g.data.iter_mut().enumerate() {
            *v = ((i * 37) % 11) as f32 * 0.3;
        }
        let mut seed = 5u32;
        let mut r = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1u32 << 24) as f32
        };
        for _ in 0..200 {
            // Node coordinates over the grid and beyond it (clamped), NaN included.
            let mut u = [[0.0f32; 16]; 3];
            for (a, n) in [8.0f32, 5.0, 4.0].into_iter().enumerate() {
                for x in u[a].iter_mut() {
                    *x = -1.0 + (n + 2.0) * r();
                }
            }
            u[2][5] = f32::NAN;
            let mut out = [0.0f32; 16];
            g.sample_nodes_chunk([&u[0], &u[1], &u[2]], &mut out);
            for i in 0..16 {
                let p = Vec3::new(u[0][i], u[1][i], u[2][i]);
                assert_eq!(out[i].to_bits(), g.sample_nodes(p).to_bits(), "at {p}");
            }
        }
    }

    #[test]
    fn sparse_light_grids_stay_in_proportion_to_the_active_voxels() {
        use voltrace_core::grid::SparseGridBuilder;
        let bounds = Bounds3::new(Vec3::ZERO, Vec3::ONE);
        // 512^3 box, 8 active bricks of 512 voxels: the automatic resolution is capped
        let mut b = SparseGridBuilder::new([512, 512, 512], bounds, 0.0, [0; 3]).unwrap();
        for i in 0..8 {
            b.fill([i, 3, 5], 0.5).unwrap();
        }
        let sparse = GridMedium::new(
            b.build().unwrap().into(),
            1.0,
            Vec3::ONE,
            PhaseFunction::Isotropic,
            None,
        )
        .unwrap();
        let s = LightGridSettings::default();
        let cells = light_cells(&sparse, &s);
        let nodes: usize = cells.iter().map(|&n| n + 1).product();
        assert!(
            nodes <= SPARSE_LIGHT_NODES_FLOOR && nodes > SPARSE_LIGHT_NODES_FLOOR * 9 / 10,
            "{cells:?}: {nodes} nodes"
        );
        assert!(
            cells.iter().all(|&n| n == cells[0]),
            "one factor on every axis"
        );
        // An explicit resolution is honoured; dense grids keep their own resolution
        let explicit = LightGridSettings {
            resolution: Some([600, 600, 600]),
            ..s
        };
        assert_eq!(light_cells(&sparse, &explicit), [600, 600, 600]);
        let dense = homogeneous_box(1.0);
        assert_eq!(
            light_cells(&dense, &s),
            dense.density.dims().map(|n| n.max(16))
        );
        // The cap never raises a count nor drops below min_cells
        assert_eq!(capped_cells([10, 20, 30], 1 << 30, 16), [10, 20, 30]);
        let floor = capped_cells([4000, 4000, 20], 1000, 16);
        assert!(
            floor.iter().all(|&n| n >= 16) && floor[0] < 4000,
            "{floor:?}"
        );
        assert_eq!(
            capped_cells([8, 4000, 4000], 1000, 16)[0],
            8,
            "a thin axis keeps its cells"
        );
    }
    use voltrace_core::{DenseGrid, PhaseFunction};
    use voltrace_media::{Camera, DirectionalLight, PointLight, Projection};

    fn scene_with(medium: GridMedium, light: Light) -> Scene {
        let camera = Camera::new(
            Vec3::new(0.5, -2.0, 0.5),
            Vec3::splat(0.5),
            Vec3::Z,
            Projection::Perspective { fov_y: 0.6 },
            1.0,
        )
        .unwrap();
        Scene {
            media: vec![Medium::Grid(medium)],
            lights: vec![light],
            camera,
            background: Vec3::ZERO,
            surfaces: Default::default(),
        }
    }

    fn homogeneous_box(sigma: f32) -> GridMedium {
        let g =
            DenseGrid::constant(1.0, Bounds3::new(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.5))).unwrap();
        GridMedium::new(g.into(), sigma, Vec3::ONE, PhaseFunction::Isotropic, None).unwrap()
    }

    /// Exact tau from `p` (medium = world here) to the light through the box.
    fn exact_tau(m: &GridMedium, light: &Light, p: Vec3) -> f32 {
        let ls = light.sample(p);
        let (_, exit) = m
            .density
            .bounds()
            .intersect(&Ray::new(p, ls.wi), 0.0, f32::INFINITY)
            .unwrap();
        m.kappa * exit.min(ls.distance)
    }

    /// Largest |T - exp(-tau_exact)| (a) at the light grid's own nodes inside the box and
    /// (b) looked up at the nodes of a [cells, cells, cells/2] lattice of the box.
    fn node_errors(method: LightGridMethod, light: Light, cells: usize) -> (f32, f32) {
        let scene = scene_with(homogeneous_box(2.0), light.clone());
        let settings = LightGridSettings {
            method,
            resolution: Some([cells, cells, cells / 2]),
            ..Default::default()
        };
        let pass = LightPass::build(&scene, &settings, 0.01).unwrap();
        let grid = &pass.grids[0][0];
        let Medium::Grid(m) = &scene.media[0] else {
            panic!("a grid medium")
        };
        let inside = m.density.bounds();
        let medium_from_grid = grid
            .grid_from_medium
            .map(|t| t.inverse())
            .unwrap_or(Affine3A::IDENTITY);
        let nodes = |g: &NodeGrid| {
            let [nx, ny, nz] = g.dims();
            (0..nz).flat_map(move |k| (0..ny).flat_map(move |j| (0..nx).map(move |i| (i, j, k))))
        };
        let mut at_nodes = 0.0f32;
        for (i, j, k) in nodes(&grid.tau) {
            let p = medium_from_grid.transform_point3(grid.tau.node(i, j, k));
            if inside.contains(p) {
                let want = (-exact_tau(m, &light, p)).exp();
                at_nodes = at_nodes.max(((-grid.tau.value(i, j, k)).exp() - want).abs());
            }
        }
        let check = NodeGrid::new(inside, [cells, cells, cells / 2]).unwrap();
        let mut looked_up = 0.0f32;
        for (i, j, k) in nodes(&check) {
            let p = check.node(i, j, k);
            let want = (-exact_tau(m, &light, p)).exp();
            looked_up = looked_up.max((grid.transmittance(p) - want).abs());
        }
        (at_nodes, looked_up)
    }

    /// Both methods stop once cancelled, saying where; uncancelled they build.
    #[test]
    fn a_cancelled_light_pass_stops_with_an_error_saying_so() {
        let sun = Light::Directional(DirectionalLight {
            direction: Vec3::new(1.0, -0.5, 1.0).normalize(),
            irradiance: Vec3::ONE,
            cos_half_angle: 1.0,
        });
        let scene = scene_with(homogeneous_box(2.0), sun);
        for method in [LightGridMethod::Columns, LightGridMethod::March] {
            let settings = LightGridSettings {
                method,
                ..Default::default()
            };
            let cancel = AtomicBool::new(true);
            match LightPass::build_interruptible(&scene, &settings, 0.01, &cancel) {
                Err(e @ RenderError::Interrupted(_)) => assert_eq!(
                    e.to_string(),
                    "interrupted during the light pass: nothing rendered"
                ),
                other => panic!("{method:?}: {:?}", other.map(|p| p.grids.len())),
            }
            cancel.store(false, Ordering::Relaxed);
            assert!(LightPass::build_interruptible(&scene, &settings, 0.01, &cancel).is_ok());
        }
    }

    #[test]
    fn march_light_grid_matches_exp_minus_tau_per_node() {
        let sun = Light::Directional(DirectionalLight {
            direction: Vec3::new(1.0, -0.5, 1.0).normalize(),
            irradiance: Vec3::ONE,
            cos_half_angle: 1.0,
        });
        assert!(node_errors(LightGridMethod::March, sun, 16).0 < 1e-4);
        let lamp = Light::Point(PointLight {
            position: Vec3::new(0.3, 0.6, 0.2),
            intensity: Vec3::ONE,
        });
        assert!(node_errors(LightGridMethod::March, lamp, 16).0 < 1e-4);
    }

    #[test]
    fn columns_light_grid_matches_exp_minus_tau_and_converges() {
        let sun = Light::Directional(DirectionalLight {
            direction: Vec3::new(1.0, -0.5, 1.0).normalize(),
            irradiance: Vec3::ONE,
            cos_half_angle: 1.0,
        });
        // At its own nodes the columns grid is exact to the Simpson sum.
        let (at_nodes, coarse) = node_errors(LightGridMethod::Columns, sun.clone(), 16);
        assert!(at_nodes < 1e-4, "at nodes {at_nodes}");
        // Axis-aligned sun: columns follow the lattice, lookups are exact too.
        let overhead = Light::Directional(DirectionalLight {
            direction: Vec3::Z,
            irradiance: Vec3::ONE,
            cos_half_angle: 1.0,
        });
        let (_, e) = node_errors(LightGridMethod::Columns, overhead, 16);
        assert!(e < 1e-4, "overhead {e}");
        // Oblique sun: lookups between nodes err only across the kinks of tau at the
        // box faces (tau = 0 outside), by about one cell's change of tau, and that
        // error falls at first order with the spacing (measured: 0.098, 0.052, 0.035).
        let (_, fine) = node_errors(LightGridMethod::Columns, sun, 64);
        assert!(coarse < 0.12, "coarse {coarse}");
        assert!(fine < 0.45 * coarse, "coarse {coarse}, fine {fine}");
    }
}
