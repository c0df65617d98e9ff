//! The fluence and flux of light scattered exactly once (or emitted and not yet
//! scattered), on the P1 grid: the second scattering order of the high-albedo method
//! computed without the diffusion approximation (Kajiya & Von Herzen 1984, §4;
//! docs/THEORY.md §6, and §4.3 for the step along a ray).
//!
//! With j(x, w) = sigma_a Le + sigma_s sum_i E_i T_i(x) p(omega_i . w) the radiance that
//! the unscattered light of pass 1 (and emission) puts into direction w per unit length,
//! L1 solves the transfer equation with that source and no scattering,
//!
//! ```text
//! w . grad L1(x, w) = -sigma_t L1 + j(x, w),   L1 = 0 entering the box
//! phi1(x) = integral_4pi L1(x, w) dw,          E1(x) = integral_4pi L1(x, w) w dw
//! ```
//!
//! by discrete ordinates: `directions` directions in antipodal pairs (a spherical
//! Fibonacci set, turned off the grid's axes), equal weights 4 pi / n. Each direction is
//! one sweep of the grid from its upstream faces, a plane of cells at a time across the
//! axis that w crosses fastest, by short characteristics: each cell centre looks back
//! along -w to the plane of centres before it, where L1, sigma_t and j are interpolated
//! bilinearly, and integrates the step with sigma_t the mean of both ends and the source
//! function j / sigma_t linear between them (`linear_source_step`). Interpolation
//! spreads a beam sideways by up to a cell a step (numerical diffusion, harmless for a
//! fluence); a finite set of directions can leave faint streaks behind small bright
//! sources (ray effects); docs/ACCURACY.md measures the convergence in directions. No
//! light enters the box (Marshak's condition).
//!
//! The sweeps run along rows of contiguous memory: directions that cross x fastest sweep
//! a transposed copy of the grid. They run in parallel in fixed batches and each cell
//! sums them in the directions' order, so the field does not depend on the thread count.
//!
//! P1 then carries the orders from the third on, with sigma_s phi1 and sigma_s g E1 as
//! its sources, and the rendered diffuse field is the sum of both.

use super::assembly::Grid;
use super::harmonics::{higher_harmonics, scattered_higher, HIGHER};
use super::{cell_weights, sample_cell_centred, P1Options, DEFAULT_GRID_SCALE};
use crate::light_grid::LightPass;
use crate::{RenderError, Scene};
use glam::{Quat, Vec3, Vec4};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use voltrace_core::exp::{linear_source_step, one_minus_exp_neg};
use voltrace_core::PhaseFunction;
use voltrace_media::GridMedium;

/// Points along each axis of a P1 cell over which its medium and sources are averaged,
/// at most. On the 512^3 noise cloud with 101^3 cells (5 voxels each) 4 instead of 2
/// changes the image's 8 x 8 block means by 0.1%, for 8 times the lookups
/// (docs/PERFORMANCE.md).
const MAX_POINTS_PER_AXIS: usize = 2;

/// Directions swept at once (in parallel).
const SWEEP_BATCH: usize = 8;

/// Turns the Fibonacci set off the axes (none of its points then lies on a cell's
/// diagonal or face normal, where ray effects would line up with the grid).
const ORDINATE_ROTATION: Quat =
    Quat::from_xyzw(0.185_690_86, 0.309_484_8, 0.432_278_3, 0.826_361_6);

/// Below this sigma_t a cell's source function j / sigma_t is taken as 0 (j is 0 there).
const SIGMA_TINY: f32 = 1e-30;

/// The medium and the once-scattering source on the P1 grid, constant per cell.
pub(super) struct OnceScatteringSource {
    /// Cells `[nx, ny, nz]`, x fastest.
    dims: [usize; 3],
    /// Cell size along each axis (medium space).
    cell: Vec3,
    /// The grid in its own order (x fastest), for directions crossing y or z fastest.
    natural: Layout,
    /// The grid transposed (y fastest, then z, then x), for directions crossing x fastest.
    transposed: Layout,
    /// The phase function of the directional sources.
    phase: PhaseFunction,
}

/// The once-scattered light per cell, x fastest.
#[derive(Clone, Debug, Default)]
pub(super) struct OnceScattered {
    /// (phi1, E1).
    pub field: Vec<Vec4>,
    /// The moments of degrees 2 and 3; empty for an isotropic phase function.
    pub higher: Vec<[f32; HIGHER]>,
    /// With more than one exact order, (phi, E) of the last: diffusion's source.
    pub last: Option<Vec<Vec4>>,
}

impl OnceScattered {
    /// (phi, E) of the last exact order.
    pub fn last(&self) -> &[Vec4] {
        self.last.as_deref().unwrap_or(&self.field)
    }
}

/// One light's unscattered light as a source for an anisotropic phase function.
pub(super) struct DirectionalSource {
    /// Per cell: the light's travel direction (medium space, unit).
    pub travel: Vec<Vec3>,
    /// Per cell: sigma_s E_i T_i, weighted by p(travel . w) for light leaving along w.
    pub scattered: Vec<f32>,
}

/// The per-cell inputs in one memory order.
struct Layout {
    /// The grid axis of each layout axis (layout axis 0 is the fastest in memory).
    axes: [usize; 3],
    /// Cells along each layout axis.
    dims: [usize; 3],
    /// Extinction per cell.
    sigma_t: Vec<f32>,
    /// The isotropic part of j per cell: emission, and for an isotropic phase function
    /// the scattered light of every light (sigma_s E_i T_i / (4 pi)).
    isotropic: Vec<f32>,
    /// For other phase functions, each light's scattered light.
    directional: Vec<DirectionalSource>,
    /// Light scattered once more, for the sweep of the next order.
    scattered: Option<ScatteredSource>,
}

/// The light of the order before scattered once more, as the source of the next order's
/// sweep: per cell sigma_s and the earlier order's moments to degree 3.
#[derive(Clone, Debug, Default)]
pub(super) struct ScatteredSource {
    /// sigma_s per cell.
    pub sigma_s: Vec<f32>,
    /// The earlier order's (phi, E) per cell.
    pub field: Vec<Vec4>,
    /// Its moments of degrees 2 and 3 per cell.
    pub higher: Vec<[f32; HIGHER]>,
}

impl Layout {
    /// The layout with grid axis `axes[0]` fastest, from arrays in x-fastest order.
    fn new(
        axes: [usize; 3],
        dims: [usize; 3],
        sigma_t: &[f32],
        isotropic: &[f32],
        directional: &[DirectionalSource],
        scattered: Option<&ScatteredSource>,
    ) -> Self {
        let layout_dims = axes.map(|a| dims[a]);
        let strides = [1, dims[0], dims[0] * dims[1]];
        // The grid index of each layout index.
        let source: Vec<usize> = (0..sigma_t.len())
            .map(|l| {
                let at = [
                    l % layout_dims[0],
                    (l / layout_dims[0]) % layout_dims[1],
                    l / (layout_dims[0] * layout_dims[1]),
                ];
                (0..3).map(|k| at[k] * strides[axes[k]]).sum()
            })
            .collect();
        let gather_f32 = |v: &[f32]| source.iter().map(|&c| v[c]).collect::<Vec<f32>>();
        Self {
            axes,
            dims: layout_dims,
            sigma_t: gather_f32(sigma_t),
            isotropic: gather_f32(isotropic),
            directional: directional
                .iter()
                .map(|d| DirectionalSource {
                    travel: source.iter().map(|&c| d.travel[c]).collect(),
                    scattered: gather_f32(&d.scattered),
                })
                .collect(),
            scattered: scattered.map(|s| ScatteredSource {
                sigma_s: gather_f32(&s.sigma_s),
                field: source.iter().map(|&c| s.field[c]).collect(),
                higher: source.iter().map(|&c| s.higher[c]).collect(),
            }),
        }
    }

    /// Layout index to grid index, `dims` the grid's.
    fn grid_index(&self, l: usize, dims: [usize; 3]) -> usize {
        let at = [
            l % self.dims[0],
            (l / self.dims[0]) % self.dims[1],
            l / (self.dims[0] * self.dims[1]),
        ];
        let strides = [1, dims[0], dims[0] * dims[1]];
        (0..3).map(|k| at[k] * strides[self.axes[k]]).sum()
    }

    /// The source j(x, w) per cell for light leaving along `w` (grid coordinates).
    fn source_along(&self, w: Vec3, phase: &PhaseFunction) -> Vec<f32> {
        let mut j = self.isotropic.clone();
        for d in &self.directional {
            j.par_iter_mut()
                .zip(&d.travel)
                .zip(&d.scattered)
                .for_each(|((j, travel), s)| *j += phase.eval_cos(travel.dot(w)) * s);
        }
        if let Some(s) = &self.scattered {
            // sigma_s times the earlier order's radiance scattered into w by HG(g).
            let g = phase.mean_cosine();
            j.par_iter_mut()
                .zip(&s.sigma_s)
                .zip(s.field.par_iter().zip(&s.higher))
                .for_each(|((j, sigma_s), (f, higher))| {
                    let first = (f.x + 3.0 * g * Vec3::new(f.y, f.z, f.w).dot(w))
                        / (4.0 * std::f32::consts::PI);
                    *j += sigma_s * (first + scattered_higher(higher, g, w)).max(0.0);
                });
        }
        j
    }
}

impl OnceScatteringSource {
    /// From per-cell sigma_t, the isotropic source j_iso and, per light, its travel
    /// direction per cell and sigma_s E_i T_i (to be weighted by `phase`), all x fastest.
    pub fn new(
        dims: [usize; 3],
        cell: Vec3,
        sigma_t: Vec<f32>,
        isotropic: Vec<f32>,
        directional: Vec<DirectionalSource>,
        phase: PhaseFunction,
    ) -> Self {
        let transposed = Layout::new([1, 2, 0], dims, &sigma_t, &isotropic, &directional, None);
        Self {
            dims,
            cell,
            natural: Layout {
                axes: [0, 1, 2],
                dims,
                sigma_t,
                isotropic,
                directional,
                scattered: None,
            },
            transposed,
            phase,
        }
    }

    /// The sweeps of the next order: the same medium, its source the light of the
    /// order before, `scattered`.
    fn next_order(&self, scattered: ScatteredSource) -> Self {
        let n = &self.natural;
        let zeros = vec![0.0f32; n.sigma_t.len()];
        let transposed = Layout::new(
            [1, 2, 0],
            self.dims,
            &n.sigma_t,
            &zeros,
            &[],
            Some(&scattered),
        );
        Self {
            dims: self.dims,
            cell: self.cell,
            natural: Layout {
                axes: [0, 1, 2],
                dims: self.dims,
                sigma_t: n.sigma_t.clone(),
                isotropic: zeros,
                directional: Vec::new(),
                scattered: Some(scattered),
            },
            transposed,
            phase: self.phase.clone(),
        }
    }

    /// (phi1, E1) per cell, x fastest, from `directions` sweeps (rounded up to even),
    /// and for an anisotropic phase function the moments of degrees 2 and 3
    /// ([`harmonics`](super::harmonics)). Stops between batches of sweeps once `cancel`
    /// is set, with [`RenderError::Interrupted`].
    pub fn field(
        &self,
        directions: usize,
        cancel: &AtomicBool,
    ) -> Result<OnceScattered, RenderError> {
        let ordinates: Vec<Vec3> = symmetric_ordinates(directions)
            .into_iter()
            .map(|w| ORDINATE_ROTATION * w)
            .collect();
        let weight = 4.0 * std::f32::consts::PI / ordinates.len() as f32;
        let layouts = [&self.natural, &self.transposed];
        // Which layout sweeps each direction: the transposed one where w crosses x fastest.
        let layout_of = |w: Vec3| {
            let crossing = w.abs() / self.cell;
            usize::from(crossing.x >= crossing.y && crossing.x >= crossing.z)
        };
        let isotropic = self.natural.directional.is_empty() && self.natural.scattered.is_none();
        let mut fields = [Vec::new(), Vec::new()];
        let mut highers: [Vec<[f32; HIGHER]>; 2] = [Vec::new(), Vec::new()];
        for (k, layout) in layouts.iter().enumerate() {
            let mine: Vec<Vec3> = ordinates
                .iter()
                .copied()
                .filter(|&w| layout_of(w) == k)
                .collect();
            let mut field = vec![Vec4::ZERO; layout.sigma_t.len()];
            let mut higher = if isotropic {
                Vec::new()
            } else {
                vec![[0.0f32; HIGHER]; layout.sigma_t.len()]
            };
            for batch in mine.chunks(SWEEP_BATCH) {
                if cancel.load(Ordering::Relaxed) {
                    return Err(RenderError::Interrupted("the P1 sweeps"));
                }
                let radiances: Vec<Vec<f32>> = batch
                    .par_iter()
                    .map(|&w| {
                        let j = if isotropic {
                            None
                        } else {
                            Some(layout.source_along(w, &self.phase))
                        };
                        self.sweep(layout, w, j.as_deref().unwrap_or(&layout.isotropic))
                    })
                    .collect();
                let terms: Vec<Vec4> = batch
                    .iter()
                    .map(|w| Vec4::new(1.0, w.x, w.y, w.z) * weight)
                    .collect();
                // Each cell sums the batch in the directions' order.
                field
                    .par_chunks_mut(4096)
                    .enumerate()
                    .for_each(|(chunk, out)| {
                        let start = chunk * 4096;
                        for (term, radiance) in terms.iter().zip(&radiances) {
                            let r = &radiance[start..start + out.len()];
                            for (f, &l) in out.iter_mut().zip(r) {
                                *f += *term * l;
                            }
                        }
                    });
                if !isotropic {
                    let harmonics: Vec<[f32; HIGHER]> = batch
                        .iter()
                        .map(|&w| higher_harmonics(w).map(|y| y * weight))
                        .collect();
                    higher
                        .par_chunks_mut(4096)
                        .enumerate()
                        .for_each(|(chunk, out)| {
                            let start = chunk * 4096;
                            for (y, radiance) in harmonics.iter().zip(&radiances) {
                                let r = &radiance[start..start + out.len()];
                                for (m, &l) in out.iter_mut().zip(r) {
                                    for (m, y) in m.iter_mut().zip(y) {
                                        *m += y * l;
                                    }
                                }
                            }
                        });
                }
            }
            fields[k] = field;
            highers[k] = higher;
        }
        // Into grid order: the natural layout's field plus the transposed one's.
        let [mut natural, transposed] = fields;
        let mut to_grid = vec![0usize; transposed.len()];
        for (l, t) in to_grid.iter_mut().enumerate() {
            *t = self.transposed.grid_index(l, self.dims);
        }
        let mut gathered = vec![Vec4::ZERO; natural.len()];
        for (l, &c) in to_grid.iter().enumerate() {
            gathered[c] = transposed[l];
        }
        natural
            .par_iter_mut()
            .zip(&gathered)
            .for_each(|(n, t)| *n += *t);
        let [mut higher, higher_transposed] = highers;
        if !isotropic {
            for (l, &c) in to_grid.iter().enumerate() {
                for (m, t) in higher[c].iter_mut().zip(&higher_transposed[l]) {
                    *m += t;
                }
            }
        }
        Ok(OnceScattered {
            field: natural,
            higher,
            last: None,
        })
    }

    /// The radiance L1(x, w) travelling along `w` at every cell centre of `layout`, whose
    /// fastest axis w does not cross fastest: a sweep from the upstream faces of the box,
    /// one plane of cells at a time, row by row.
    fn sweep(&self, layout: &Layout, w: Vec3, j: &[f32]) -> Vec<f32> {
        let dims = layout.dims;
        let sigma_t = &layout.sigma_t;
        let strides = [1, dims[0], dims[0] * dims[1]];
        let wl = Vec3::from_array(layout.axes.map(|k| w[k]));
        let cell = Vec3::from_array(layout.axes.map(|k| self.cell[k]));
        // The marching axis a (the most cells crossed per unit length; never the
        // layout's fastest, 0), rows along 0, and the third axis c.
        let (a, c) = if wl.z.abs() / cell.z >= wl.y.abs() / cell.y {
            (2, 1)
        } else {
            (1, 2)
        };
        let (nb, nc) = (dims[0], dims[c]);
        // One cell back along a: path length s, and the upstream point's offsets in
        // cells along the rows and along c (each within one cell).
        let s = cell[a] / wl[a].abs();
        let offset = |d: f32| {
            let o = (d.floor() as isize).clamp(-1, 0);
            (o, (d - o as f32).clamp(0.0, 1.0))
        };
        let (ob, fb) = offset(-s * wl.x / cell.x);
        let (oc, fc) = offset(-s * wl[c] / cell[c]);
        let weights = [
            (1.0 - fb) * (1.0 - fc),
            fb * (1.0 - fc),
            (1.0 - fb) * fc,
            fb * fc,
        ];
        let mut radiance = vec![0.0f32; sigma_t.len()];
        let planes: Vec<usize> = if wl[a] > 0.0 {
            (0..dims[a]).collect()
        } else {
            (0..dims[a]).rev().collect()
        };
        // The first plane: from the upstream face, half a cell away; nothing enters.
        for ic in 0..nc {
            let row = planes[0] * strides[a] + ic * strides[c];
            for i in row..row + nb {
                radiance[i] =
                    j[i] / sigma_t[i].max(SIGMA_TINY) * one_minus_exp_neg(0.5 * s * sigma_t[i]);
            }
        }
        // The two upstream rows, padded by one cell at each end: no light outside the
        // box, and there the medium of the nearest cell.
        let mut padded = [
            [vec![0.0f32; nb + 2], vec![0.0; nb + 2], vec![0.0; nb + 2]],
            [vec![0.0f32; nb + 2], vec![0.0; nb + 2], vec![0.0; nb + 2]],
        ];
        // Taps along the row start at ib + ob in the row, ib + ob + 1 in the padded one.
        let tap = (ob + 1) as usize;
        for pair in planes.windows(2) {
            let (up_plane, plane) = (pair[0] * strides[a], pair[1] * strides[a]);
            for ic in 0..nc {
                for (r, pad) in padded.iter_mut().enumerate() {
                    let row_c = ic as isize + oc + r as isize;
                    let inside = row_c >= 0 && row_c < nc as isize;
                    let row = up_plane + row_c.clamp(0, nc as isize - 1) as usize * strides[c];
                    let [light, sigma, source] = pad;
                    if inside {
                        light[1..=nb].copy_from_slice(&radiance[row..row + nb]);
                    } else {
                        light.fill(0.0);
                    }
                    sigma[1..=nb].copy_from_slice(&sigma_t[row..row + nb]);
                    source[1..=nb].copy_from_slice(&j[row..row + nb]);
                    for v in [&mut *sigma, &mut *source] {
                        v[0] = v[1];
                        v[nb + 1] = v[nb];
                    }
                }
                let row = plane + ic * strides[c];
                // Exactly the taps this row reads: ib and ib + 1 for ib in 0..nb.
                let [[l0, s0, j0], [l1, s1, j1]] = &padded;
                fn window(v: &[f32], tap: usize, nb: usize) -> &[f32] {
                    &v[tap..tap + nb + 1]
                }
                let out = &mut radiance[row..row + nb];
                let (sigma_row, j_row) = (&sigma_t[row..row + nb], &j[row..row + nb]);
                sweep_row(
                    out,
                    sigma_row,
                    j_row,
                    [
                        window(l0, tap, nb),
                        window(s0, tap, nb),
                        window(j0, tap, nb),
                    ],
                    [
                        window(l1, tap, nb),
                        window(s1, tap, nb),
                        window(j1, tap, nb),
                    ],
                    weights,
                    s,
                );
            }
        }
        radiance
    }
}

/// One row of a sweep: each centre's radiance from the bilinear upstream values of the
/// two upstream rows `up0`, `up1` ([light, sigma_t, j], each `out.len() + 1` long: taps
/// ib and ib + 1), over a step of length `s`.
#[inline]
fn sweep_row(
    out: &mut [f32],
    sigma_row: &[f32],
    j_row: &[f32],
    up0: [&[f32]; 3],
    up1: [&[f32]; 3],
    weights: [f32; 4],
    s: f32,
) {
    let nb = out.len();
    assert!(sigma_row.len() == nb && j_row.len() == nb);
    assert!(up0.iter().chain(&up1).all(|v| v.len() == nb + 1));
    let [l0, s0, j0] = up0;
    let [l1, s1, j1] = up1;
    let bilinear = |v0: &[f32], v1: &[f32], i: usize| {
        weights[0] * v0[i] + weights[1] * v0[i + 1] + weights[2] * v1[i] + weights[3] * v1[i + 1]
    };
    // In chunks, each in two simple loops the compiler vectorises: the upstream values,
    // then the step's weights.
    const CHUNK: usize = 16;
    let (mut l_up, mut tau, mut source_c, mut source_up) = (
        [0.0f32; CHUNK],
        [0.0f32; CHUNK],
        [0.0f32; CHUNK],
        [0.0f32; CHUNK],
    );
    for start in (0..nb).step_by(CHUNK) {
        let len = CHUNK.min(nb - start);
        for k in 0..len {
            let ib = start + k;
            l_up[k] = bilinear(l0, l1, ib);
            let sigma_up = bilinear(s0, s1, ib);
            let sigma_c = sigma_row[ib];
            source_c[k] = j_row[ib] / sigma_c.max(SIGMA_TINY);
            source_up[k] = bilinear(j0, j1, ib) / sigma_up.max(SIGMA_TINY);
            tau[k] = 0.5 * (sigma_c + sigma_up) * s;
        }
        // The source function runs linearly from this centre back upstream; an empty
        // step (sigma 0) passes l_up on unchanged.
        for k in 0..len {
            let (absorbed, slope, transmittance) = linear_source_step(tau[k]);
            out[start + k] = l_up[k] * transmittance
                + source_c[k] * absorbed
                + (source_up[k] - source_c[k]) * slope;
        }
    }
}

/// `n` (even) nearly evenly spread unit vectors in antipodal pairs: a spherical
/// Fibonacci lattice of n / 2 points and their opposites (so a uniform radiance has no
/// net flux, exactly).
fn symmetric_ordinates(n: usize) -> Vec<Vec3> {
    let half = fibonacci_sphere(n.div_ceil(2));
    half.iter()
        .copied()
        .chain(half.iter().map(|&w| -w))
        .collect()
}

/// `n` nearly evenly spread unit vectors (the spherical Fibonacci lattice).
fn fibonacci_sphere(n: usize) -> Vec<Vec3> {
    let golden_angle = std::f32::consts::PI * (3.0 - 5.0f32.sqrt());
    (0..n)
        .map(|k| {
            let z = 1.0 - (2 * k + 1) as f32 / n as f32;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden_angle * k as f32;
            Vec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect()
}

/// The once-scattered light's (phi1, E1) per P1 cell, for the colour `channel` (weights
/// of the RGB albedo, lights and emission) and the transport `phase` function. sigma_t and the sources are
/// averaged over points about a density voxel apart in each cell, at most
/// [`MAX_POINTS_PER_AXIS`] along each axis: they set the transmittance along the sweeps.
#[allow(clippy::too_many_arguments)]
pub(super) fn once_scattered_field(
    options: &P1Options,
    scene: &Scene,
    pass: &LightPass,
    m: &GridMedium,
    phase: &PhaseFunction,
    channel: Vec3,
    p1_grid: &Grid,
    cancel: &AtomicBool,
) -> Result<OnceScattered, RenderError> {
    let (p1_dims, p1_cell) = (p1_grid.dims, p1_grid.cell);
    let bounds = m.density.bounds();
    // A P1 grid finer than the default scale (p1_grid_scale above 0.5) gets its second
    // order swept at the default scale and interpolated: the field is smooth on that
    // scale (docs/ACCURACY.md). An explicit p1_resolution is swept as given.
    let dims = match options.resolution {
        None if options.grid_scale.is_some_and(|s| s > DEFAULT_GRID_SCALE) => {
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
    let points =
        [0, 1, 2].map(|a| ((cell[a] / voxel[a]).round() as usize).clamp(1, MAX_POINTS_PER_AXIS));
    let samples = points[0] * points[1] * points[2];
    let isotropic_phase = matches!(phase, PhaseFunction::Isotropic);
    let lights = scene.lights.len();
    struct CellSource {
        sigma_t: f32,
        sigma_s: f32,
        isotropic: f32,
        /// Per light: sigma_s E_i T_i and its travel direction (medium space).
        scattered: Vec<(f32, Vec3)>,
    }
    let per_cell: Vec<CellSource> = (0..n)
        .into_par_iter()
        .map(|c| {
            let (i, j, k) = (c % nx, (c / nx) % ny, c / (nx * ny));
            let corner = bounds.min + cell * Vec3::new(i as f32, j as f32, k as f32);
            let (mut sigma_t_sum, mut sigma_s_sum, mut iso_sum) = (0.0f32, 0.0f32, 0.0f32);
            let mut scattered = vec![(0.0f32, Vec3::ZERO); lights];
            for sub in 0..samples {
                let at = [
                    sub % points[0],
                    (sub / points[0]) % points[1],
                    sub / (points[0] * points[1]),
                ];
                let offset =
                    Vec3::from_array([0, 1, 2].map(|a| (at[a] as f32 + 0.5) / points[a] as f32));
                let p = corner + cell * offset;
                let sigma_t = m.kappa * m.density.sample(p);
                sigma_t_sum += sigma_t;
                if sigma_t <= 0.0 {
                    continue;
                }
                let w = m.albedo_at(p).dot(channel);
                sigma_s_sum += w * sigma_t;
                if m.emits() {
                    iso_sum += (1.0 - w) * sigma_t * m.le_at(p).dot(channel);
                }
                let pw = m.world_from_medium().transform_point3(p);
                for (li, light) in scene.lights.iter().enumerate() {
                    let ls = light.sample(pw);
                    let e = ls.irradiance.dot(channel) * pass.grids[0][li].transmittance(p);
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
                sigma_s: sigma_s_sum * inv,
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
    let source = OnceScatteringSource::new(
        dims,
        cell,
        per_cell.iter().map(|c| c.sigma_t).collect(),
        per_cell.iter().map(|c| c.isotropic).collect(),
        directional,
        phase.clone(),
    );
    let mut field = source.field(options.directions, cancel)?;
    if options.exact_orders >= 3 {
        // The third order: the once-scattered light scattered again, swept.
        let higher = if field.higher.is_empty() {
            vec![[0.0f32; HIGHER]; n]
        } else {
            field.higher.clone()
        };
        let twice = source
            .next_order(ScatteredSource {
                sigma_s: per_cell.iter().map(|c| c.sigma_s).collect(),
                field: field.field.clone(),
                higher,
            })
            .field(options.directions, cancel)?;
        field
            .field
            .iter_mut()
            .zip(&twice.field)
            .for_each(|(a, b)| *a += *b);
        if !field.higher.is_empty() {
            for (a, b) in field.higher.iter_mut().zip(&twice.higher) {
                a.iter_mut().zip(b).for_each(|(a, b)| *a += b);
            }
        }
        field.last = Some(twice.field);
    }
    if dims == p1_dims {
        return Ok(field);
    }
    let [px, py, pz] = p1_dims;
    let inv_cell = cell.recip();
    let centre = |c: usize| {
        let at = Vec3::new(
            (c % px) as f32,
            ((c / px) % py) as f32,
            (c / (px * py)) as f32,
        );
        bounds.min + p1_cell * (at + Vec3::splat(0.5))
    };
    let higher = if field.higher.is_empty() {
        Vec::new()
    } else {
        (0..px * py * pz)
            .into_par_iter()
            .map(|c| {
                let (index, weight) = cell_weights(dims, bounds.min, inv_cell, centre(c));
                let mut out = [0.0f32; HIGHER];
                for (&i, &w) in index.iter().zip(&weight) {
                    for (o, v) in out.iter_mut().zip(&field.higher[i]) {
                        *o += w * v;
                    }
                }
                out
            })
            .collect()
    };
    let resample = |f: &[Vec4]| -> Vec<Vec4> {
        (0..px * py * pz)
            .into_par_iter()
            .map(|c| sample_cell_centred(f, dims, bounds.min, inv_cell, centre(c)))
            .collect()
    };
    Ok(OnceScattered {
        field: resample(&field.field),
        higher,
        last: field.last.as_deref().map(resample),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    static NEVER: AtomicBool = AtomicBool::new(false);

    fn uniform(dims: [usize; 3], cell: f32, sigma_t: f32, j: f32) -> OnceScatteringSource {
        let n = dims.iter().product();
        OnceScatteringSource::new(
            dims,
            Vec3::splat(cell),
            vec![sigma_t; n],
            vec![j; n],
            Vec::new(),
            PhaseFunction::Isotropic,
        )
    }

    fn flux(f: Vec4) -> Vec3 {
        Vec3::new(f.y, f.z, f.w)
    }

    fn centre(n: usize) -> usize {
        (n / 2 * n + n / 2) * n + n / 2
    }

    #[test]
    fn deep_inside_a_uniform_medium_the_fluence_is_4_pi_j_over_sigma_t() {
        // Every direction sees an optical depth of at least 8 to the box: L = j / sigma_t.
        let (n, sigma_t, j) = (41, 8.0, 0.3);
        let field = uniform([n; 3], 0.05, sigma_t, j)
            .field(64, &NEVER)
            .unwrap()
            .field;
        let f = field[centre(n)];
        let expected = 4.0 * std::f32::consts::PI * j / sigma_t;
        assert!(
            (f.x / expected - 1.0).abs() < 2e-3,
            "{} against {expected}",
            f.x
        );
        // No net flux where the field is uniform.
        assert!(flux(f).length() < 1e-3 * f.x, "{f}");
    }

    #[test]
    fn an_optically_thin_box_gives_j_times_the_chord_integral() {
        // In a thin box (absorption neglected to first order) the fluence at the centre
        // of a cube of side 1 is j times the integral over directions of the distance to
        // the wall, 4 pi * 0.5 * mean(1 / max(|w_x|, |w_y|, |w_z|)).
        let n = 21;
        let field = uniform([n; 3], 1.0 / n as f32, 1e-4, 1.0)
            .field(1024, &NEVER)
            .unwrap()
            .field;
        let dirs = fibonacci_sphere(200_000);
        let mean: f64 = dirs
            .iter()
            .map(|d| 1.0 / d.abs().max_element() as f64)
            .sum::<f64>()
            / dirs.len() as f64;
        let expected = 4.0 * std::f64::consts::PI * 0.5 * mean;
        let got = field[centre(n)].x as f64;
        assert!(
            (got / expected - 1.0).abs() < 5e-3,
            "{got} against {expected}"
        );
    }

    #[test]
    fn an_anisotropic_source_gives_its_mean_cosine_as_flux() {
        // A uniform beam's scattered light in a thick uniform medium: L(w) = p(t . w) s /
        // sigma_t, so phi = s / sigma_t and E = g s / sigma_t t (the phase function
        // integrates to 1, its first moment is g).
        let (n, sigma_t, s, g) = (33, 8.0, 0.6, 0.5);
        let travel = Vec3::new(0.3, -0.5, 0.81).normalize();
        let cells = n * n * n;
        let source = OnceScatteringSource::new(
            [n; 3],
            Vec3::splat(0.05),
            vec![sigma_t; cells],
            vec![0.0; cells],
            vec![DirectionalSource {
                travel: vec![travel; cells],
                scattered: vec![s; cells],
            }],
            PhaseFunction::henyey_greenstein(g).unwrap(),
        );
        let f = source.field(512, &NEVER).unwrap().field[centre(n)];
        let phi = s / sigma_t;
        assert!((f.x / phi - 1.0).abs() < 3e-3, "phi {} against {phi}", f.x);
        let e = flux(f);
        assert!(
            (e - travel * g * phi).length() < 5e-3 * phi,
            "E {e} against {}",
            travel * g * phi
        );
    }

    #[test]
    fn the_flux_points_away_from_the_lit_half() {
        // A source only in the lower half of the box: above it the flux points up.
        let n = 32;
        let cells = n * n * n;
        let j: Vec<f32> = (0..cells)
            .map(|c| f32::from(u8::from(c < cells / 2)))
            .collect();
        let source = OnceScatteringSource::new(
            [n; 3],
            Vec3::splat(1.0 / n as f32),
            vec![0.5; cells],
            j,
            Vec::new(),
            PhaseFunction::Isotropic,
        );
        let field = source.field(128, &NEVER).unwrap().field;
        let e = flux(field[((3 * n / 4) * n + n / 2) * n + n / 2]);
        assert!(e.z > 0.9 * e.length() && e.z > 0.0, "{e}");
    }

    #[test]
    fn ordinates_are_unit_balanced_and_even() {
        let dirs = fibonacci_sphere(100);
        assert!(dirs.iter().all(|d| (d.length() - 1.0).abs() < 1e-5));
        let mean: Vec3 = dirs.iter().copied().sum::<Vec3>() / 100.0;
        assert!(mean.length() < 1e-2, "{mean}");
        let sym = symmetric_ordinates(63);
        assert_eq!(sym.len(), 64);
        assert!(sym.iter().copied().sum::<Vec3>().length() < 1e-5);
        assert!((ORDINATE_ROTATION.length() - 1.0).abs() < 1e-6);
    }
}
