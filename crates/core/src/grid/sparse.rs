//! A sparse grid: 8³ bricks of voxels where there is something, one shared brick of
//! the background value everywhere else (the layout of an OpenVDB leaf level, Museth
//! 2013, flattened into two levels as in NanoVDB's leaf access).
//!
//! - **Memory**: a brick table of one `u32` per 8³ cell of the box (4 bytes per 512
//!   voxels), 2 KiB per stored brick, and the majorant's block maxima (another 4 bytes
//!   per 512 voxels). Bricks that hold a single value (all background, or a constant
//!   tile) are stored once per value. A 1024³ box costs 16 MiB before any brick.
//! - **Sampling**: the same lattice, trilinear rule, half-voxel shell and zero outside
//!   the box as [`DenseGrid`], through the same arithmetic, so a
//!   sparse and a dense grid of the same values sample bit for bit alike. A lookup
//!   whose 2x2x2 neighbourhood lies in one brick (7/8 per axis) reads it with one table
//!   lookup; one that straddles bricks reads each corner through the table.
//! - **Empty space**: block maxima over the same 8³ blocks (and one-voxel apron) as the
//!   dense grid's [`MajorantGrid`], computed from the stored bricks only; the DDA skips
//!   blocks whose maximum is zero.
//!
//! Bricks may be offset from the lattice by `shift` voxels per axis (0..8), so that
//! bricks fall on the 8-aligned leaves of an OpenVDB grid whose box starts anywhere.
//!
//! ```
//! use voltrace_core::grid::{SparseGrid, SparseGridBuilder};
//! use voltrace_core::{Bounds3, Vec3};
//! let bounds = Bounds3::new(Vec3::ZERO, Vec3::splat(512.0));
//! let mut b = SparseGridBuilder::new([512, 512, 512], bounds, 0.0, [0, 0, 0])?;
//! b.set([100, 200, 300], 2.0)?;
//! let g: SparseGrid = b.build()?;
//! assert_eq!(g.brick_count(), 1);
//! assert_eq!(g.sample(Vec3::new(100.5, 200.5, 300.5)), 2.0);
//! // Brick table and majorant grid (1 MiB each) and two bricks; a dense copy: 512 MiB
//! assert!(g.memory_bytes() < 3 << 20);
//! # Ok::<(), voltrace_core::GridError>(())
//! ```

use super::dense::MAJORANT_BLOCK;
use super::lattice::{trilinear, Lattice};
use super::majorant::MajorantBuilder;
use super::{check_dims, max_voxels, try_zeroed, DenseGrid, GridError, MajorantGrid};
use crate::math::Bounds3;
use glam::Vec3;
use rayon::prelude::*;
use std::collections::HashMap;

/// Voxels along a brick edge.
pub const BRICK_DIM: usize = 8;
/// Voxels in a brick.
pub const BRICK_VOXELS: usize = BRICK_DIM * BRICK_DIM * BRICK_DIM;

/// Most brick-table entries (8³ cells of the box): 2^28, 1 GiB of table, a box of
/// 2^37 voxels (5120³).
pub const MAX_BRICK_CELLS: u64 = 1 << 28;

/// The index of voxel `(x, y, z)` (each in `0..8`) inside a brick: x fastest.
#[inline]
pub fn brick_offset(x: usize, y: usize, z: usize) -> usize {
    (z * BRICK_DIM + y) * BRICK_DIM + x
}

/// A sparse brick grid over a box; see the [module docs](self).
#[derive(Clone)]
pub struct SparseGrid {
    lattice: Lattice,
    /// Lattice voxel `x` lies at brick coordinate `x + shift` (per axis).
    shift: [u32; 3],
    /// Brick cells along each axis.
    bdims: [usize; 3],
    /// Per brick cell, the index of its brick in `bricks` (brick 0: the background).
    table: Vec<u32>,
    /// The bricks, x fastest; brick 0 holds the background.
    bricks: Vec<[f32; BRICK_VOXELS]>,
    /// Whether the upper neighbour along x, y, z is another voxel (0 on one-voxel axes).
    delta: [u32; 3],
    background: f32,
    max_value: f32,
    /// Bricks holding more than one value.
    varying: usize,
    majorant: MajorantGrid,
}

impl std::fmt::Debug for SparseGrid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SparseGrid")
            .field("dims", &self.lattice.dims)
            .field("bounds", &self.lattice.bounds)
            .field("bricks", &self.brick_count())
            .field("background", &self.background)
            .field("max_value", &self.max_value)
            .field("memory_bytes", &self.memory_bytes())
            .finish_non_exhaustive()
    }
}

/// Brick cells along each axis for `dims` voxels shifted by `shift`.
fn brick_dims(dims: [usize; 3], shift: [u32; 3]) -> [usize; 3] {
    [0, 1, 2].map(|a| (dims[a] + shift[a] as usize).div_ceil(BRICK_DIM))
}

impl SparseGrid {
    /// The lattice and majorant, which [`DensityGrid::with_bounds`](super::DensityGrid::with_bounds) re-places.
    pub(super) fn parts_mut(&mut self) -> (&mut Lattice, &mut MajorantGrid) {
        (&mut self.lattice, &mut self.majorant)
    }

    /// Resolution `[nx, ny, nz]`.
    pub fn dims(&self) -> [usize; 3] {
        self.lattice.dims
    }

    /// The box (medium space).
    pub fn bounds(&self) -> Bounds3 {
        self.lattice.bounds
    }

    /// Voxel edge lengths.
    pub fn voxel_size(&self) -> Vec3 {
        self.lattice.voxel
    }

    /// Largest value.
    pub fn max_value(&self) -> f32 {
        self.max_value
    }

    /// The value of voxels in no stored brick.
    pub fn background(&self) -> f32 {
        self.background
    }

    /// Block maxima.
    pub fn majorant(&self) -> &MajorantGrid {
        &self.majorant
    }

    /// Bricks stored with more than one value (the background brick and shared
    /// constant bricks not counted).
    pub fn brick_count(&self) -> usize {
        self.varying
    }

    /// Bytes held: brick table, bricks and majorant grid.
    pub fn memory_bytes(&self) -> usize {
        self.table.len() * 4 + self.bricks.len() * BRICK_VOXELS * 4 + self.majorant.memory_bytes()
    }

    /// The brick offset of the lattice, per axis (see the [module docs](self)).
    pub fn shift(&self) -> [u32; 3] {
        self.shift
    }

    /// The value of voxel `(x, y, z)` of the lattice.
    #[inline]
    pub fn value(&self, x: usize, y: usize, z: usize) -> f32 {
        let s = self.shift;
        self.fetch(x as u32 + s[0], y as u32 + s[1], z as u32 + s[2])
    }

    /// The centre of voxel `(x, y, z)`.
    pub fn voxel_center(&self, x: usize, y: usize, z: usize) -> Vec3 {
        self.lattice.voxel_center(x, y, z)
    }

    /// The value at brick coordinates `(gx, gy, gz)` (lattice plus shift).
    #[inline]
    fn fetch(&self, gx: u32, gy: u32, gz: u32) -> f32 {
        let cell = ((gz as usize >> 3) * self.bdims[1] + (gy as usize >> 3)) * self.bdims[0]
            + (gx as usize >> 3);
        self.bricks[self.table[cell] as usize]
            [brick_offset(gx as usize & 7, gy as usize & 7, gz as usize & 7)]
    }

    /// Trilinear sample at `p` (medium space), exactly as [`DenseGrid::sample`] on the
    /// same values: between cell centres, held at the edge samples in the half-voxel
    /// shell, zero outside the box (and for NaN `p`).
    #[inline]
    pub fn sample(&self, p: Vec3) -> f32 {
        let (scale, offset) = self.lattice.lattice_from_medium();
        self.sample_lattice(p * scale + offset)
    }

    /// The map from medium space to lattice coordinates, `u = p * scale + offset`, as
    /// `(scale, offset)`.
    pub fn lattice_from_medium(&self) -> (Vec3, Vec3) {
        self.lattice.lattice_from_medium()
    }

    /// [`SparseGrid::sample`] at a point in lattice coordinates (cell centres at
    /// integers).
    #[inline(always)]
    pub fn sample_lattice(&self, u: Vec3) -> f32 {
        let Some((corner, f)) = self.lattice.locate_lattice(u) else {
            return 0.0;
        };
        trilinear(self.neighbourhood(corner), f)
    }

    /// [`SparseGrid::sample_lattice`] at `N` points given as coordinate arrays `u`
    /// (x, y, z), into `out`: the same values bit for bit, the locating arithmetic in
    /// vectorizable loops.
    #[inline(always)]
    pub fn sample_lattice_chunk<const N: usize>(&self, u: [&[f32; N]; 3], out: &mut [f32; N]) {
        let (corner, f, inside) = self.lattice.locate_lattice_chunk(u);
        for (i, out) in out.iter_mut().enumerate() {
            let c = self.neighbourhood([corner[0][i], corner[1][i], corner[2][i]]);
            let value = trilinear(c, Vec3::new(f[0][i], f[1][i], f[2][i]));
            *out = if inside[i] { value } else { 0.0 };
        }
    }

    /// The 2x2x2 values about lattice corner `(ix, iy, iz)` (as located in the box).
    #[inline(always)]
    fn neighbourhood(&self, [ix, iy, iz]: [u32; 3]) -> [[[f32; 2]; 2]; 2] {
        let [dx, dy, dz] = self.delta;
        let (gx, gy, gz) = (ix + self.shift[0], iy + self.shift[1], iz + self.shift[2]);
        let (lx, ly, lz) = (gx & 7, gy & 7, gz & 7);
        if lx + dx < 8 && ly + dy < 8 && lz + dz < 8 {
            // The neighbourhood lies in one brick: one table lookup
            let cell = ((gz as usize >> 3) * self.bdims[1] + (gy as usize >> 3)) * self.bdims[0]
                + (gx as usize >> 3);
            let brick = &self.bricks[self.table[cell] as usize];
            let base = brick_offset(lx as usize, ly as usize, lz as usize);
            let (sx, sy, sz) = (dx as usize, dy as usize * 8, dz as usize * 64);
            let d = &brick[base..=base + sx + sy + sz];
            [
                [[d[0], d[sx]], [d[sy], d[sy + sx]]],
                [[d[sz], d[sz + sx]], [d[sz + sy], d[sz + sy + sx]]],
            ]
        } else {
            // It straddles bricks: each corner through the table
            let (x1, y1, z1) = (gx + dx, gy + dy, gz + dz);
            [
                [
                    [self.fetch(gx, gy, gz), self.fetch(x1, gy, gz)],
                    [self.fetch(gx, y1, gz), self.fetch(x1, y1, gz)],
                ],
                [
                    [self.fetch(gx, gy, z1), self.fetch(x1, gy, z1)],
                    [self.fetch(gx, y1, z1), self.fetch(x1, y1, z1)],
                ],
            ]
        }
    }

    /// The same values in bricks: bricks of `dense` that are all zero are not stored.
    pub fn from_dense(dense: &DenseGrid) -> Result<Self, GridError> {
        let [nx, ny, _] = dense.dims();
        let data = dense.data();
        Self::from_voxels(dense.dims(), dense.bounds(), |x, y, z| {
            data[(z * ny + y) * nx + x]
        })
    }

    /// A grid of `dims` voxels over `bounds` whose voxel `(x, y, z)` is
    /// `voxel(x, y, z)`, read once each, in parallel by slabs of bricks along z:
    /// bricks that are all zero are not stored, and no dense copy is made (a numpy
    /// array, any dtype and order, becomes bricks directly).
    pub fn from_voxels(
        dims: [usize; 3],
        bounds: Bounds3,
        voxel: impl Fn(usize, usize, usize) -> f32 + Sync,
    ) -> Result<Self, GridError> {
        use rayon::prelude::*;
        let mut b = SparseGridBuilder::new(dims, bounds, 0.0, [0; 3])?;
        let bd = b.brick_dims();
        // One slab of bricks: the bricks of row (by, bz) that hold something
        let slab = |bz: usize| -> Vec<([usize; 3], Box<[f32; BRICK_VOXELS]>)> {
            let mut out = Vec::new();
            let (z0, z1) = (bz * 8, (bz * 8 + 8).min(dims[2]));
            for by in 0..bd[1] {
                let (y0, y1) = (by * 8, (by * 8 + 8).min(dims[1]));
                for bx in 0..bd[0] {
                    let (x0, x1) = (bx * 8, (bx * 8 + 8).min(dims[0]));
                    let mut brick = Box::new([0.0f32; BRICK_VOXELS]);
                    let mut any = false;
                    for z in z0..z1 {
                        for y in y0..y1 {
                            for x in x0..x1 {
                                let v = voxel(x, y, z);
                                any |= v != 0.0;
                                brick[brick_offset(x - x0, y - y0, z - z0)] = v;
                            }
                        }
                    }
                    if any {
                        out.push(([bx, by, bz], brick));
                    }
                }
            }
            out
        };
        // Slabs in parallel, a few at a time, so that only the stored bricks are held
        let batch = rayon::current_num_threads().max(1) * 2;
        for first in (0..bd[2]).step_by(batch) {
            let slabs: Vec<_> = (first..(first + batch).min(bd[2]))
                .into_par_iter()
                .map(slab)
                .collect();
            for (cell, brick) in slabs.into_iter().flatten() {
                *b.brick_mut(cell)? = *brick;
            }
        }
        b.build()
    }

    /// A dense copy (for tests and small grids); the voxel limit applies.
    pub fn to_dense(&self) -> Result<DenseGrid, GridError> {
        let d = self.dims();
        let mut data = try_zeroed(check_dims(d)?)?;
        for z in 0..d[2] {
            for y in 0..d[1] {
                for x in 0..d[0] {
                    data[(z * d[1] + y) * d[0] + x] = self.value(x, y, z);
                }
            }
        }
        DenseGrid::new(d, data, self.bounds())
    }
}

/// One brick's check and summary for [`SparseGridBuilder::build`].
struct BrickSummary {
    /// Its first voxel (z, y, x order) that is negative or not finite.
    bad: Option<([usize; 3], f32)>,
    /// The maximum of its voxels in the lattice.
    max: f32,
    /// Whether all its voxels hold one value.
    uniform: bool,
    /// The first majorant block its voxels raise, and how many along each axis.
    blocks_lo: [usize; 3],
    blocks_n: [usize; 3],
    /// The maxima it gives those blocks (x fastest, 3 per axis).
    block_max: [f32; 27],
}

// A brick's voxels raise at most three majorant blocks along an axis
const _: () = assert!(MAJORANT_BLOCK >= BRICK_DIM);

/// Sets the voxels of `brick` outside the lattice ranges `r` to the background,
/// checks the others and gathers their maxima per majorant block.
fn summarise(
    brick: &mut [f32; BRICK_VOXELS],
    r: [(usize, usize); 3],
    shift: [u32; 3],
    background: f32,
    majorant: &MajorantBuilder,
) -> BrickSummary {
    // Lattice coordinate of the brick's voxel 0 along each axis (may be "negative")
    let origin = [0, 1, 2].map(|a| (r[a].0 + shift[a] as usize) / BRICK_DIM * BRICK_DIM);
    let blocks_lo = [0, 1, 2].map(|a| *majorant.blocks_of(r[a].0, a).start());
    let blocks_n = [0, 1, 2].map(|a| majorant.blocks_of(r[a].1, a).end() - blocks_lo[a] + 1);
    let mut sum = BrickSummary {
        bad: None,
        max: 0.0,
        uniform: false,
        blocks_lo,
        blocks_n,
        block_max: [0.0; 27],
    };
    // Per axis and plane of the brick: whether it lies in the lattice ranges, and the
    // class of the blocks it raises (planes of one class raise the same blocks)
    let mut inside = [[false; BRICK_DIM]; 3];
    let mut class = [[0usize; BRICK_DIM]; 3];
    let mut class_blocks = [[(0usize, 0usize); BRICK_DIM]; 3];
    let mut classes = [0usize; 3];
    for a in 0..3 {
        for l in 0..BRICK_DIM {
            let p = (origin[a] + l).wrapping_sub(shift[a] as usize);
            inside[a][l] = p >= r[a].0 && p <= r[a].1;
            if !inside[a][l] {
                continue;
            }
            let b = majorant.blocks_of(p, a);
            let b = (b.start() - blocks_lo[a], b.end() - blocks_lo[a]);
            class[a][l] = match class_blocks[a][..classes[a]].iter().position(|c| *c == b) {
                Some(c) => c,
                None => {
                    class_blocks[a][classes[a]] = b;
                    classes[a] += 1;
                    classes[a] - 1
                }
            };
        }
    }
    // The largest value above the background of each class of voxels
    let mut class_max = [background; BRICK_VOXELS];
    for lz in 0..BRICK_DIM {
        for ly in 0..BRICK_DIM {
            for lx in 0..BRICK_DIM {
                let n = brick_offset(lx, ly, lz);
                if !(inside[0][lx] && inside[1][ly] && inside[2][lz]) {
                    brick[n] = background;
                    continue;
                }
                let value = brick[n];
                if !(value.is_finite() && value >= 0.0) {
                    let l = [lx, ly, lz];
                    let p = [0, 1, 2].map(|a| (origin[a] + l[a]).wrapping_sub(shift[a] as usize));
                    sum.bad.get_or_insert((p, value));
                    continue;
                }
                if value > sum.max {
                    sum.max = value;
                }
                let k = (class[2][lz] * BRICK_DIM + class[1][ly]) * BRICK_DIM + class[0][lx];
                if value > class_max[k] {
                    class_max[k] = value;
                }
            }
        }
    }
    for cz in 0..classes[2] {
        for cy in 0..classes[1] {
            for cx in 0..classes[0] {
                let value = class_max[(cz * BRICK_DIM + cy) * BRICK_DIM + cx];
                if value <= background {
                    continue;
                }
                let [bx, by, bz] = [0, 1, 2].map(|a| class_blocks[a][[cx, cy, cz][a]]);
                for z in bz.0..=bz.1 {
                    for y in by.0..=by.1 {
                        for x in bx.0..=bx.1 {
                            let m = &mut sum.block_max[(z * 3 + y) * 3 + x];
                            *m = m.max(value);
                        }
                    }
                }
            }
        }
    }
    let first = brick[0].to_bits();
    sum.uniform = brick.iter().all(|v| v.to_bits() == first);
    sum
}

/// Table entries at or above this hold a constant (a tile), not a brick.
const CONSTANT_TAG: u32 = 1 << 31;

/// Builds a [`SparseGrid`] brick by brick: bricks are allocated (filled with the
/// background) when first written, constant bricks ([`fill`](Self::fill), OpenVDB
/// tiles) cost nothing until built, and [`build`](Self::build) checks, deduplicates
/// and summarises them.
#[derive(Debug)]
pub struct SparseGridBuilder {
    lattice: Lattice,
    shift: [u32; 3],
    bdims: [usize; 3],
    background: f32,
    /// Per brick cell: 0 (background), the index of its brick in `bricks`, or
    /// `CONSTANT_TAG | k` for the constant `constants[k]`.
    table: Vec<u32>,
    /// Brick 0 is the background; the others belong to the cells in `cell_of`.
    bricks: Vec<[f32; BRICK_VOXELS]>,
    cell_of: Vec<u32>,
    constants: Vec<f32>,
}

impl SparseGridBuilder {
    /// A grid of `dims` voxels over `bounds`, all `background` (finite, >= 0), whose
    /// voxel `x` lies at brick coordinate `x + shift` (each shift in 0..8). Checks the
    /// brick table against [`MAX_BRICK_CELLS`] before allocating it.
    pub fn new(
        dims: [usize; 3],
        bounds: Bounds3,
        background: f32,
        shift: [u32; 3],
    ) -> Result<Self, GridError> {
        if dims.contains(&0) {
            return Err(GridError::ZeroSize { dims });
        }
        if !(background.is_finite() && background >= 0.0) {
            return Err(GridError::Format {
                path: Default::default(),
                message: format!("background {background}: must be finite and >= 0"),
            });
        }
        let shift = shift.map(|s| s % BRICK_DIM as u32);
        let lattice = Lattice::new(dims, bounds)?;
        let bdims = brick_dims(dims, shift);
        let cells = bdims
            .iter()
            .fold(1u64, |acc, &n| acc.saturating_mul(n as u64));
        if dims.iter().any(|&n| n > u32::MAX as usize / 2) || cells > MAX_BRICK_CELLS {
            return Err(GridError::TooLarge {
                dims,
                voxels: dims
                    .iter()
                    .fold(1u64, |acc, &n| acc.saturating_mul(n as u64)),
                limit: MAX_BRICK_CELLS * BRICK_VOXELS as u64,
            });
        }
        let mut table = Vec::new();
        table
            .try_reserve_exact(cells as usize)
            .map_err(|_| GridError::OutOfMemory { bytes: cells * 4 })?;
        table.resize(cells as usize, 0);
        Ok(Self {
            lattice,
            shift,
            bdims,
            background,
            table,
            bricks: vec![[background; BRICK_VOXELS]],
            cell_of: vec![u32::MAX],
            constants: Vec::new(),
        })
    }

    /// Brick cells along x, y, z.
    pub fn brick_dims(&self) -> [usize; 3] {
        self.bdims
    }

    fn cell(&self, b: [usize; 3]) -> Result<usize, GridError> {
        if (0..3).any(|a| b[a] >= self.bdims[a]) {
            return Err(GridError::Format {
                path: Default::default(),
                message: format!("brick {b:?} outside the brick grid {:?}", self.bdims),
            });
        }
        Ok((b[2] * self.bdims[1] + b[1]) * self.bdims[0] + b[0])
    }

    /// The brick at brick cell `b` (x fastest, see [`brick_offset`]), allocated on
    /// first use and filled with the background (or the cell's constant). Voxels of
    /// the brick outside the lattice are ignored. Counts stored voxels against the
    /// voxel limit (`VOLTRACE_MAX_VOXELS`).
    pub fn brick_mut(&mut self, b: [usize; 3]) -> Result<&mut [f32; BRICK_VOXELS], GridError> {
        let cell = self.cell(b)?;
        let slot = self.table[cell];
        if slot == 0 || slot >= CONSTANT_TAG {
            let stored = self.bricks.len() as u64 * BRICK_VOXELS as u64;
            let limit = max_voxels()?;
            if stored > limit || self.bricks.len() as u64 >= CONSTANT_TAG as u64 - 1 {
                return Err(GridError::TooLarge {
                    dims: self.lattice.dims,
                    voxels: stored,
                    limit,
                });
            }
            let fill = if slot == 0 {
                self.background
            } else {
                self.constants[(slot - CONSTANT_TAG) as usize]
            };
            self.bricks
                .try_reserve(1)
                .and_then(|_| self.cell_of.try_reserve(1))
                .map_err(|_| GridError::OutOfMemory { bytes: stored * 4 })?;
            self.bricks.push([fill; BRICK_VOXELS]);
            self.cell_of.push(cell as u32);
            self.table[cell] = (self.bricks.len() - 1) as u32;
        }
        Ok(&mut self.bricks[self.table[cell] as usize])
    }

    /// Bricks for the brick cells `cells`, none of which may hold a brick yet,
    /// allocated at once (filled with the background, or the cell's constant, in
    /// parallel) and returned in the order of `cells`, to be filled in parallel.
    /// Counts them against the voxel limit (`VOLTRACE_MAX_VOXELS`).
    pub fn add_bricks(
        &mut self,
        cells: &[[usize; 3]],
    ) -> Result<&mut [[f32; BRICK_VOXELS]], GridError> {
        use rayon::prelude::*;
        let first = self.bricks.len();
        let total = first as u64 + cells.len() as u64;
        let limit = max_voxels()?;
        if total * BRICK_VOXELS as u64 > limit || total >= CONSTANT_TAG as u64 - 1 {
            return Err(GridError::TooLarge {
                dims: self.lattice.dims,
                voxels: total * BRICK_VOXELS as u64,
                limit,
            });
        }
        let oom = || GridError::OutOfMemory {
            bytes: total * BRICK_VOXELS as u64 * 4,
        };
        self.bricks
            .try_reserve_exact(cells.len())
            .map_err(|_| oom())?;
        self.cell_of
            .try_reserve_exact(cells.len())
            .map_err(|_| oom())?;
        // Checked first, so that an error leaves the builder as it was
        let mut found = Vec::new();
        found.try_reserve_exact(cells.len()).map_err(|_| oom())?;
        for &b in cells {
            let cell = self.cell(b)?;
            let slot = self.table[cell];
            if slot != 0 && slot < CONSTANT_TAG {
                return Err(GridError::Format {
                    path: Default::default(),
                    message: format!("brick {b:?} is stored already"),
                });
            }
            found.push((cell, slot));
        }
        let mut sorted: Vec<usize> = found.iter().map(|&(c, _)| c).collect();
        sorted.par_sort_unstable();
        if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
            return Err(GridError::Format {
                path: Default::default(),
                message: format!("brick cell {} is given twice", w[0]),
            });
        }
        drop(sorted);
        let mut fills = Vec::new();
        fills.try_reserve_exact(cells.len()).map_err(|_| oom())?;
        for (cell, slot) in found {
            fills.push(if slot == 0 {
                self.background
            } else {
                self.constants[(slot - CONSTANT_TAG) as usize]
            });
            self.table[cell] = self.cell_of.len() as u32;
            self.cell_of.push(cell as u32);
        }
        self.bricks
            .par_extend(fills.into_par_iter().map(|v| [v; BRICK_VOXELS]));
        Ok(&mut self.bricks[first..])
    }

    /// Makes every voxel of brick cell `b` hold `value` (an OpenVDB tile), without
    /// storing a brick.
    pub fn fill(&mut self, b: [usize; 3], value: f32) -> Result<(), GridError> {
        let cell = self.cell(b)?;
        let slot = self.table[cell];
        if slot != 0 && slot < CONSTANT_TAG {
            self.bricks[slot as usize].fill(value);
            return Ok(());
        }
        if self.constants.last().map(|c| c.to_bits()) != Some(value.to_bits()) {
            if self.constants.len() as u64 >= CONSTANT_TAG as u64 {
                return Err(GridError::OutOfMemory {
                    bytes: self.constants.len() as u64 * 4,
                });
            }
            self.constants.push(value);
        }
        self.table[cell] = CONSTANT_TAG | (self.constants.len() - 1) as u32;
        Ok(())
    }

    /// Sets voxel `(x, y, z)` of the lattice.
    pub fn set(&mut self, p: [usize; 3], v: f32) -> Result<(), GridError> {
        let d = self.lattice.dims;
        if (0..3).any(|a| p[a] >= d[a]) {
            return Err(GridError::Format {
                path: Default::default(),
                message: format!("voxel {p:?} outside the grid's dims {d:?}"),
            });
        }
        let g = [0, 1, 2].map(|a| p[a] + self.shift[a] as usize);
        let brick = self.brick_mut(g.map(|c| c / BRICK_DIM))?;
        brick[brick_offset(g[0] % 8, g[1] % 8, g[2] % 8)] = v;
        Ok(())
    }

    /// Checks every value (finite, >= 0, naming the first bad voxel), sets the
    /// voxels of bricks outside the lattice to the background, stores each
    /// single-valued brick once (compacting the bricks in place), and builds the
    /// majorant grid.
    pub fn build(self) -> Result<SparseGrid, GridError> {
        let Self {
            lattice,
            shift,
            bdims,
            background,
            mut table,
            mut bricks,
            cell_of,
            constants,
        } = self;
        let dims = lattice.dims;
        let mut majorant = MajorantBuilder::new(dims, MAJORANT_BLOCK, background);
        let mut max_value = 0.0f32;
        let bad = |p: [usize; 3], value: f32| {
            let [x, y, z] = p;
            if value.is_finite() {
                GridError::Negative { x, y, z, value }
            } else {
                GridError::NonFinite { x, y, z, value }
            }
        };
        // The lattice voxels of brick cell `cell`, as inclusive ranges
        let voxels_of = |cell: usize| -> [(usize, usize); 3] {
            let b = [
                cell % bdims[0],
                (cell / bdims[0]) % bdims[1],
                cell / (bdims[0] * bdims[1]),
            ];
            [0, 1, 2].map(|a| {
                let lo = (b[a] * BRICK_DIM).saturating_sub(shift[a] as usize);
                let hi = (b[a] * BRICK_DIM + BRICK_DIM - 1 - shift[a] as usize).min(dims[a] - 1);
                (lo, hi)
            })
        };
        // Constant bricks shared by value; brick 0 is the background
        let mut constant: HashMap<u32, u32> = HashMap::new();
        constant.insert(background.to_bits(), 0);
        let mut new_index = vec![0u32; bricks.len()];
        let mut write = 1;
        let mut varying = 0;
        // Bricks in batches: each brick of a batch checked and summarised in
        // parallel, then the batch merged in order (majorant, sharing, compaction)
        const BATCH: usize = 1 << 14;
        let mut start = 1;
        while start < bricks.len() {
            let end = (start + BATCH).min(bricks.len());
            let summaries: Vec<BrickSummary> = bricks[start..end]
                .par_iter_mut()
                .zip(&cell_of[start..end])
                .map(|(brick, &cell)| {
                    summarise(
                        brick,
                        voxels_of(cell as usize),
                        shift,
                        background,
                        &majorant,
                    )
                })
                .collect();
            for (i, sum) in (start..end).zip(summaries) {
                if let Some((p, value)) = sum.bad {
                    return Err(bad(p, value));
                }
                max_value = max_value.max(sum.max);
                for z in 0..sum.blocks_n[2] {
                    for y in 0..sum.blocks_n[1] {
                        for x in 0..sum.blocks_n[0] {
                            let m = sum.block_max[(z * 3 + y) * 3 + x];
                            if m > background {
                                let lo = sum.blocks_lo;
                                majorant.raise([lo[0] + x, lo[1] + y, lo[2] + z], m);
                            }
                        }
                    }
                }
                // Keep it (moved down), or share the kept brick of its one value
                let first = bricks[i][0].to_bits();
                new_index[i] = match (sum.uniform, constant.get(&first)) {
                    (true, Some(&k)) => k,
                    _ => {
                        if sum.uniform {
                            constant.insert(first, write as u32);
                        } else {
                            varying += 1;
                        }
                        bricks.swap(write, i);
                        write += 1;
                        (write - 1) as u32
                    }
                };
            }
            start = end;
        }
        bricks.truncate(write);
        // Constant cells: one brick per value, the maxima over their voxels
        let mut constant_index = vec![0u32; constants.len()];
        for (k, &value) in constants.iter().enumerate() {
            if !(value.is_finite() && value >= 0.0) {
                let cell = table
                    .iter()
                    .position(|&s| s == CONSTANT_TAG | k as u32)
                    .unwrap_or(0);
                return Err(bad(voxels_of(cell).map(|r| r.0), value));
            }
            constant_index[k] = *constant.entry(value.to_bits()).or_insert_with(|| {
                bricks.push([value; BRICK_VOXELS]);
                (bricks.len() - 1) as u32
            });
        }
        // Point the table at the kept bricks
        let mut any_background = false;
        for (cell, slot) in table.iter_mut().enumerate() {
            if *slot == 0 {
                any_background = true;
            } else if *slot >= CONSTANT_TAG {
                let value = constants[(*slot - CONSTANT_TAG) as usize];
                *slot = constant_index[(*slot - CONSTANT_TAG) as usize];
                max_value = max_value.max(value);
                if value > background {
                    let r = voxels_of(cell);
                    majorant.add_box([r[0].0, r[1].0, r[2].0], [r[0].1, r[1].1, r[2].1], value);
                }
            } else {
                *slot = new_index[*slot as usize];
            }
        }
        drop(new_index);
        drop(cell_of);
        bricks.shrink_to_fit();
        if any_background {
            max_value = max_value.max(background);
        }
        let delta = dims.map(|n| u32::from(n > 1));
        Ok(SparseGrid {
            majorant: majorant.finish(lattice.bounds),
            lattice,
            shift,
            bdims,
            table,
            bricks,
            delta,
            background,
            max_value,
            varying,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rng(seed: u64) -> impl FnMut() -> f32 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 40) as f32 / (1u64 << 24) as f32
        }
    }

    /// A field with empty and occupied bricks, edges that are not brick multiples.
    fn dense(dims: [usize; 3]) -> DenseGrid {
        let b = Bounds3::new(Vec3::new(-1.0, 0.5, 2.0), Vec3::new(2.0, 1.5, 4.5));
        DenseGrid::from_fn(dims, b, |p| {
            let c = Vec3::new(0.3, 1.0, 3.0);
            (0.6 - (p - c).length()).max(0.0) * (3.0 + (p.x * 9.0).sin())
        })
        .unwrap()
    }

    #[test]
    fn chunked_samples_equal_single_samples_bit_for_bit() {
        // Bricks shifted off the lattice, so lookups straddle bricks on every axis.
        let d = dense([21, 13, 18]);
        let bounds = d.bounds();
        let mut b = SparseGridBuilder::new(d.dims(), bounds, 0.0, [3, 5, 1]).unwrap();
        let [nx, ny, nz] = d.dims();
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    let v = d.data()[(z * ny + y) * nx + x];
                    if v != 0.0 {
                        b.set([x, y, z], v).unwrap();
                    }
                }
            }
        }
        let g = b.build().unwrap();
        assert!(g.brick_count() > 1);
        let mut r = rng(3);
        for _ in 0..300 {
            // Lattice coordinates over the box and a margin around it, NaN included.
            let mut u = [[0.0f32; 16]; 3];
            for (a, n) in [21.0f32, 13.0, 18.0].into_iter().enumerate() {
                for x in u[a].iter_mut() {
                    *x = -1.5 + (n + 2.0) * r();
                }
            }
            u[2][5] = f32::NAN;
            let mut out = [0.0f32; 16];
            g.sample_lattice_chunk([&u[0], &u[1], &u[2]], &mut out);
            for i in 0..16 {
                let p = Vec3::new(u[0][i], u[1][i], u[2][i]);
                assert_eq!(out[i].to_bits(), g.sample_lattice(p).to_bits(), "at {p}");
                assert_eq!(out[i].to_bits(), d.sample_lattice(p).to_bits(), "at {p}");
            }
        }
    }

    #[test]
    fn bricks_added_at_once_come_back_in_order_over_tiles_and_background() {
        let bounds = Bounds3::new(Vec3::ZERO, Vec3::splat(3.0));
        let mut b = SparseGridBuilder::new([24, 24, 24], bounds, 0.5, [0; 3]).unwrap();
        b.fill([2, 2, 2], 4.0).unwrap();
        let cells = [[1, 0, 0], [2, 2, 2], [0, 1, 2]];
        let bricks = b.add_bricks(&cells).unwrap();
        assert_eq!(bricks.len(), 3);
        // Filled with the background, or the tile's value under it
        assert!(bricks[0].iter().all(|&v| v == 0.5) && bricks[1].iter().all(|&v| v == 4.0));
        for (k, brick) in bricks.iter_mut().enumerate() {
            brick[brick_offset(1, 2, 3)] = k as f32 + 10.0;
        }
        assert!(
            b.add_bricks(&[[0, 0, 0], [0, 0, 0]]).is_err(),
            "a cell twice"
        );
        assert!(
            b.add_bricks(&[[1, 0, 0]]).is_err(),
            "a cell that has a brick"
        );
        assert!(
            b.add_bricks(&[[3, 0, 0]]).is_err(),
            "outside the brick grid"
        );
        let g = b.build().unwrap();
        for (k, c) in cells.iter().enumerate() {
            let v = g.value(c[0] * 8 + 1, c[1] * 8 + 2, c[2] * 8 + 3);
            assert_eq!(v, k as f32 + 10.0);
        }
        assert_eq!(g.value(17, 17, 17), 4.0);
        assert_eq!(g.value(0, 0, 0), 0.5);
    }

    #[test]
    fn voxels_from_a_function_are_read_once_and_only_occupied_bricks_stored() {
        // A 40 x 20 x 70 box (bricks cut at every edge) with two occupied corners
        let dims = [40, 20, 70];
        let bounds = Bounds3::new(Vec3::ZERO, Vec3::new(4.0, 2.0, 7.0));
        let value = |x: usize, y: usize, z: usize| {
            if (x < 3 && z < 5) || (x > 36 && y > 17 && z > 66) {
                (x + 2 * y + 3 * z) as f32
            } else {
                0.0
            }
        };
        let reads = std::sync::atomic::AtomicUsize::new(0);
        let g = SparseGrid::from_voxels(dims, bounds, |x, y, z| {
            reads.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            value(x, y, z)
        })
        .unwrap();
        assert_eq!(reads.into_inner(), 40 * 20 * 70);
        // The near corner's three bricks along y (x 0..8, z 0..8), the far corner's one
        assert_eq!(g.brick_count(), 3 + 1, "{g:?}");
        for (x, y, z) in [(0, 0, 0), (2, 19, 4), (3, 0, 0), (39, 19, 69), (20, 10, 30)] {
            assert_eq!(g.value(x, y, z), value(x, y, z), "{x} {y} {z}");
        }
    }

    #[test]
    fn samples_equal_the_dense_grid_bit_for_bit() {
        for dims in [[37, 21, 19], [8, 8, 8], [1, 9, 17], [3, 1, 1], [1, 1, 1]] {
            let d = if dims == [1, 1, 1] {
                DenseGrid::constant(2.5, Bounds3::new(Vec3::ZERO, Vec3::ONE)).unwrap()
            } else {
                dense(dims)
            };
            let s = SparseGrid::from_dense(&d).unwrap();
            let b = d.bounds();
            let mut r = rng(dims[0] as u64);
            let margin = b.extent() * 0.05;
            for _ in 0..20_000 {
                let p = b.min - margin + (b.extent() + 2.0 * margin) * Vec3::new(r(), r(), r());
                assert_eq!(
                    s.sample(p).to_bits(),
                    d.sample(p).to_bits(),
                    "{dims:?} at {p}"
                );
            }
            assert_eq!(s.sample(Vec3::NAN), 0.0);
            assert_eq!(s.max_value(), d.max_value());
            assert_eq!(s.to_dense().unwrap().data(), d.data());
        }
    }

    #[test]
    fn shifted_bricks_sample_alike_and_majorants_agree() {
        let d = dense([45, 30, 26]);
        for shift in [[0, 0, 0], [3, 7, 1], [7, 7, 7]] {
            let mut b = SparseGridBuilder::new(d.dims(), d.bounds(), 0.0, shift).unwrap();
            let n = d.dims();
            for z in 0..n[2] {
                for y in 0..n[1] {
                    for x in 0..n[0] {
                        let v = d.value(x, y, z);
                        if v != 0.0 {
                            b.set([x, y, z], v).unwrap();
                        }
                    }
                }
            }
            let s = b.build().unwrap();
            let mut r = rng(9);
            for _ in 0..20_000 {
                let p = d.bounds().min + d.bounds().extent() * Vec3::new(r(), r(), r());
                assert_eq!(
                    s.sample(p).to_bits(),
                    d.sample(p).to_bits(),
                    "{shift:?} at {p}"
                );
            }
            // Same blocks, same maxima: the DDA walks both alike
            let (ms, md) = (s.majorant(), d.majorant());
            assert_eq!(ms.dims(), md.dims());
            let bd = md.dims();
            for z in 0..bd[2] {
                for y in 0..bd[1] {
                    for x in 0..bd[0] {
                        assert_eq!(ms.block_max(x, y, z), md.block_max(x, y, z), "{shift:?}");
                    }
                }
            }
            assert!(
                (0..bd[2]).any(|z| ms.block_max(0, 0, z) == 0.0),
                "empty blocks exist"
            );
        }
    }

    #[test]
    fn memory_follows_the_stored_bricks_and_constants_are_shared() {
        let n = 256;
        let bounds = Bounds3::new(Vec3::ZERO, Vec3::ONE);
        let mut b = SparseGridBuilder::new([n, n, n], bounds, 0.0, [0; 3]).unwrap();
        // Ten bricks with a ramp, 100 bricks of a constant 3 (a tile), one of zeros
        for i in 0..10 {
            let brick = b.brick_mut([i, 2 * i, 3]).unwrap();
            for (k, v) in brick.iter_mut().enumerate() {
                *v = k as f32 / 512.0;
            }
        }
        for i in 0..100 {
            b.brick_mut([i % 10, 20 + i / 10, 7]).unwrap().fill(3.0);
        }
        b.brick_mut([31, 31, 31]).unwrap();
        let g = b.build().unwrap();
        assert_eq!(g.brick_count(), 10);
        // Table (32^3 cells), 12 bricks (background, the constant 3, ten ramps), majorant
        let want = 32 * 32 * 32 * 4 + 12 * 2048 + 32 * 32 * 32 * 4;
        assert_eq!(g.memory_bytes(), want);
        assert_eq!(g.max_value(), 3.0);
        let c = g.voxel_center(8 * 5 + 3, 8 * 25 + 1, 8 * 7 + 6);
        assert_eq!(g.sample(c), 3.0);
        let v = g.voxel_size();
        assert_eq!(g.sample(Vec3::new(0.5, 0.5, 0.5) + 0.1 * v), 0.0);
    }

    #[test]
    fn tiles_are_constant_cells_that_sample_like_their_dense_copy() {
        let bounds = Bounds3::new(Vec3::splat(-1.0), Vec3::new(2.0, 1.0, 1.5));
        let dims = [43, 29, 35];
        let mut b = SparseGridBuilder::new(dims, bounds, 0.0, [5, 2, 6]).unwrap();
        let bd = b.brick_dims();
        // Tiles of 2 and 0.5 along the box's edges and corners, a ramp brick over one
        for z in 0..bd[2] {
            for x in 0..bd[0] {
                b.fill([x, 0, z], if (x + z) % 3 == 0 { 2.0 } else { 0.5 })
                    .unwrap();
            }
        }
        b.fill([bd[0] - 1, bd[1] - 1, bd[2] - 1], 4.0).unwrap();
        let ramp = b.brick_mut([2, 0, 1]).unwrap();
        for (k, v) in ramp.iter_mut().enumerate() {
            *v = (k % 7) as f32;
        }
        b.fill([3, 2, 1], 1.0).unwrap();
        b.brick_mut([3, 2, 1]).unwrap()[0] = 9.0;
        let s = b.build().unwrap();
        assert_eq!(s.brick_count(), 2);
        assert_eq!(s.value(2 * 8 - 5 + 3, 0, 8 - 6), 5.0); // local (3, 2, 0): 19 % 7
        assert_eq!(s.value(3 * 8 - 5 + 1, 2 * 8 - 2 + 1, 8 - 6), 1.0);
        assert_eq!(s.value(3 * 8 - 5, 2 * 8 - 2, 8 - 6), 9.0);
        let d = s.to_dense().unwrap();
        let mut r = rng(3);
        for _ in 0..20_000 {
            let p = bounds.min + bounds.extent() * Vec3::new(r(), r(), r());
            assert_eq!(s.sample(p).to_bits(), d.sample(p).to_bits(), "at {p}");
        }
        let (ms, md) = (s.majorant(), d.majorant());
        let m = md.dims();
        for z in 0..m[2] {
            for y in 0..m[1] {
                for x in 0..m[0] {
                    assert_eq!(
                        ms.block_max(x, y, z),
                        md.block_max(x, y, z),
                        "block {x} {y} {z}"
                    );
                }
            }
        }
        assert_eq!(s.max_value(), 9.0);
    }

    #[test]
    fn backgrounds_fill_the_box_and_bad_values_are_named() {
        let bounds = Bounds3::new(Vec3::ZERO, Vec3::splat(20.0));
        let mut b = SparseGridBuilder::new([20, 20, 20], bounds, 300.0, [2, 0, 5]).unwrap();
        b.set([4, 4, 4], 1500.0).unwrap();
        let g = b.build().unwrap();
        assert_eq!(g.sample(Vec3::splat(15.0)), 300.0);
        assert_eq!(g.sample(Vec3::splat(4.5)), 1500.0);
        assert_eq!(g.sample(Vec3::splat(21.0)), 0.0, "zero outside the box");
        assert_eq!(g.max_value(), 1500.0);
        assert!(g.majorant().block_max(1, 1, 1) >= 300.0);

        let mut b = SparseGridBuilder::new([20, 20, 20], bounds, 0.0, [3, 3, 3]).unwrap();
        b.set([11, 2, 19], -1.0).unwrap();
        let e = b.build().unwrap_err();
        assert!(
            matches!(
                e,
                GridError::Negative {
                    x: 11,
                    y: 2,
                    z: 19,
                    ..
                }
            ),
            "{e}"
        );
        let mut b = SparseGridBuilder::new([20, 20, 20], bounds, 0.0, [0; 3]).unwrap();
        assert!(b.set([20, 0, 0], 1.0).is_err());
        assert!(b.brick_mut([3, 0, 0]).is_err());
        b.set([0, 0, 0], f32::NAN).unwrap();
        assert!(matches!(b.build(), Err(GridError::NonFinite { .. })));
        assert!(SparseGridBuilder::new([0, 2, 2], bounds, 0.0, [0; 3]).is_err());
        let e =
            SparseGridBuilder::new([1 << 24, 1 << 24, 1 << 24], bounds, 0.0, [0; 3]).unwrap_err();
        assert!(matches!(e, GridError::TooLarge { .. }), "{e}");
    }
}
