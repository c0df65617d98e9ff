//! A coarse grid of per-block maximum density, walked along a ray by a 3D DDA
//! (Amanatides & Woo 1987), as pbrt-v4's `DDAMajorantIterator` does. The eye-ray
//! marcher uses it to skip empty space; delta tracking will use it as the majorant.

use super::GridError;
use crate::math::{Bounds3, Ray};
use glam::Vec3;
use rayon::prelude::*;

/// Per-block maxima of a grid's trilinear field.
#[derive(Clone, Debug)]
pub struct MajorantGrid {
    dims: [usize; 3],
    max: Vec<f32>,
    bounds: Bounds3,
    cell: Vec3,
}

/// One stretch of a ray inside one majorant block.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MajorantSegment {
    /// Where the ray enters the block.
    pub t0: f32,
    /// Where it leaves.
    pub t1: f32,
    /// The largest density the trilinear field takes in the block.
    pub max: f32,
}

impl MajorantGrid {
    /// Builds block maxima over blocks of `block` voxels. Each block's maximum covers
    /// every voxel whose trilinear support reaches into it (one voxel of apron), so the
    /// field is bounded by it everywhere in the closed block, faces included. `data`
    /// of other than `nx * ny * nz` values is a [`GridError::LengthMismatch`], a
    /// `block` of 0 a [`GridError::MajorantBlock`].
    pub fn build(
        dims: [usize; 3],
        data: &[f32],
        block: usize,
        bounds: Bounds3,
    ) -> Result<Self, GridError> {
        Self::build_with_apron(dims, data, block, bounds, 1)
    }

    /// [`MajorantGrid::build`] for a field whose value at a point weights the samples up
    /// to `apron` voxels beyond its cell's lower corner (1 for trilinear, 2 for a cubic
    /// B-spline), each block's maximum taken over that many voxels around it.
    pub fn build_with_apron(
        dims: [usize; 3],
        data: &[f32],
        block: usize,
        bounds: Bounds3,
        apron: usize,
    ) -> Result<Self, GridError> {
        super::check_len(dims, data.len())?;
        if block == 0 {
            return Err(GridError::MajorantBlock { block });
        }
        let bdims = dims.map(|n| n.div_ceil(block));
        let mut max = vec![0.0f32; bdims[0] * bdims[1] * bdims[2]];
        let range = |b: usize, n: usize| {
            let lo = (b * block).saturating_sub(apron);
            let hi = ((b + 1) * block + apron - 1).min(n - 1);
            lo..=hi
        };
        // The maximum of a run of values: `v > m` rather than `f32::max` so that it
        // vectorises (NaNs are skipped either way).
        let run_max = |run: &[f32]| run.iter().fold(0.0f32, |m, &v| if v > m { v } else { m });
        // One plane of blocks per task (a maximum does not depend on the order): each
        // row of the slab's planes is read once, its maxima over the blocks' x ranges
        // taken into every block row whose y range holds it.
        max.par_chunks_mut(bdims[0] * bdims[1])
            .enumerate()
            .for_each(|(bz, plane)| {
                let mut row_max = vec![0.0f32; bdims[0]];
                for z in range(bz, dims[2]) {
                    for y in 0..dims[1] {
                        let by_lo = (y + 1).saturating_sub(apron + block).div_ceil(block);
                        let by_hi = ((y + apron) / block).min(bdims[1] - 1);
                        let row = &data[(z * dims[1] + y) * dims[0]..][..dims[0]];
                        for (bx, m) in row_max.iter_mut().enumerate() {
                            *m = run_max(&row[range(bx, dims[0])]);
                        }
                        for by in by_lo..=by_hi {
                            for (m, &r) in
                                plane[by * bdims[0]..][..bdims[0]].iter_mut().zip(&row_max)
                            {
                                if r > *m {
                                    *m = r;
                                }
                            }
                        }
                    }
                }
            });
        let voxel = bounds.extent() / Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32);
        Ok(Self {
            dims: bdims,
            max,
            bounds,
            cell: voxel * block as f32,
        })
    }

    /// Block counts `[bx, by, bz]`.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// The same blocks over `bounds`: the grid stretched per axis.
    pub(crate) fn rebound(&mut self, bounds: Bounds3) {
        self.cell *= bounds.extent() / self.bounds.extent();
        self.bounds = bounds;
    }

    /// The same blocks with every maximum times `factor` (>= 1): the majorant of the
    /// field multiplied by a factor of at most that.
    pub fn scaled(mut self, factor: f32) -> Self {
        for m in &mut self.max {
            *m *= factor;
        }
        self
    }

    /// Bytes held by the block maxima.
    pub fn memory_bytes(&self) -> usize {
        self.max.len() * 4
    }

    /// The maximum stored for block `(x, y, z)`.
    pub fn block_max(&self, x: usize, y: usize, z: usize) -> f32 {
        self.max[(z * self.dims[1] + y) * self.dims[0] + x]
    }

    /// The blocks `ray` (medium space) crosses between `t0` and `t1`, in order.
    pub fn segments(&self, ray: &Ray, t0: f32, t1: f32) -> MajorantIter<'_> {
        let inv_cell = self.cell.recip();
        let q = (ray.at(t0) - self.bounds.min) * inv_cell;
        let dq = ray.d * inv_cell;
        let mut cell = [0i64; 3];
        let mut step = [0i64; 3];
        let mut t_next = [f32::INFINITY; 3];
        let mut t_delta = [f32::INFINITY; 3];
        for a in 0..3 {
            let n = self.dims[a] as i64;
            cell[a] = (q[a].floor() as i64).clamp(0, n - 1);
            if dq[a] > 0.0 {
                step[a] = 1;
                t_delta[a] = 1.0 / dq[a];
                t_next[a] = t0 + ((cell[a] + 1) as f32 - q[a]) / dq[a];
            } else if dq[a] < 0.0 {
                step[a] = -1;
                t_delta[a] = -1.0 / dq[a];
                t_next[a] = t0 + (cell[a] as f32 - q[a]) / dq[a];
            }
        }
        MajorantIter {
            grid: self,
            cell,
            step,
            t_next,
            t_delta,
            t: t0,
            t_end: t1,
        }
    }
}

/// Block maxima gathered voxel by voxel, for layouts that visit only the voxels they
/// store (the sparse grid): the same blocks and one-voxel apron as
/// [`MajorantGrid::build`], so both give the same grid for the same values.
pub(crate) struct MajorantBuilder {
    dims: [usize; 3],
    bdims: [usize; 3],
    block: usize,
    max: Vec<f32>,
}

impl MajorantBuilder {
    /// Blocks of `block` voxels over a `dims` lattice, every block starting at `floor`
    /// (the value of the voxels that are not visited).
    pub fn new(dims: [usize; 3], block: usize, floor: f32) -> Self {
        let bdims = dims.map(|n| n.div_ceil(block));
        Self {
            dims,
            bdims,
            block,
            max: vec![floor; bdims[0] * bdims[1] * bdims[2]],
        }
    }

    /// The blocks along axis `a` that a voxel at coordinate `p` raises: its own and,
    /// on a block face, the neighbour across it (whose trilinear field it reaches).
    #[inline]
    pub fn blocks_of(&self, p: usize, a: usize) -> std::ops::RangeInclusive<usize> {
        let b = self.block;
        let q = p / b;
        let r = p % b;
        let lo = if r == 0 && q > 0 { q - 1 } else { q };
        let hi = if r == b - 1 && q + 1 < self.bdims[a] {
            q + 1
        } else {
            q
        };
        lo..=hi
    }

    /// Raises block `(x, y, z)` to at least `v`.
    pub fn raise(&mut self, block: [usize; 3], v: f32) {
        let m = &mut self.max[(block[2] * self.bdims[1] + block[1]) * self.bdims[0] + block[0]];
        *m = m.max(v);
    }

    /// Every voxel of the inclusive box `lo..=hi` (inside the lattice) holds `v`: as
    /// [`add`](Self::add) on each of them, at the cost of one update per block.
    pub fn add_box(&mut self, lo: [usize; 3], hi: [usize; 3], v: f32) {
        let b = self.block;
        let range = |a: usize| {
            let (q0, q1) = (lo[a] / b, hi[a] / b);
            let first = if lo[a].is_multiple_of(b) && q0 > 0 {
                q0 - 1
            } else {
                q0
            };
            let last = if hi[a] % b == b - 1 && q1 + 1 < self.bdims[a] {
                q1 + 1
            } else {
                q1
            };
            first..=last
        };
        let (rx, ry, rz) = (range(0), range(1), range(2));
        for z in rz {
            for y in ry.clone() {
                let row = (z * self.bdims[1] + y) * self.bdims[0];
                for x in rx.clone() {
                    let m = &mut self.max[row + x];
                    *m = m.max(v);
                }
            }
        }
    }

    /// The majorant grid over `bounds`.
    pub fn finish(self, bounds: Bounds3) -> MajorantGrid {
        let d = self.dims;
        let voxel = bounds.extent() / Vec3::new(d[0] as f32, d[1] as f32, d[2] as f32);
        MajorantGrid {
            dims: self.bdims,
            max: self.max,
            bounds,
            cell: voxel * self.block as f32,
        }
    }
}

/// Iterator over [`MajorantSegment`]s; see [`MajorantGrid::segments`].
#[derive(Debug)]
pub struct MajorantIter<'a> {
    grid: &'a MajorantGrid,
    cell: [i64; 3],
    step: [i64; 3],
    t_next: [f32; 3],
    t_delta: [f32; 3],
    t: f32,
    t_end: f32,
}

impl Iterator for MajorantIter<'_> {
    type Item = MajorantSegment;

    fn next(&mut self) -> Option<MajorantSegment> {
        if self.t >= self.t_end {
            return None;
        }
        let d = self.grid.dims;
        if (0..3).any(|a| self.cell[a] < 0 || self.cell[a] >= d[a] as i64) {
            return None;
        }
        // Leave the block across the nearest face.
        let axis = if self.t_next[0] < self.t_next[1] {
            if self.t_next[0] < self.t_next[2] {
                0
            } else {
                2
            }
        } else if self.t_next[1] < self.t_next[2] {
            1
        } else {
            2
        };
        let t1 = self.t_next[axis].min(self.t_end);
        let max = self.grid.block_max(
            self.cell[0] as usize,
            self.cell[1] as usize,
            self.cell[2] as usize,
        );
        let seg = MajorantSegment {
            t0: self.t,
            t1,
            max,
        };
        self.t = t1;
        self.cell[axis] += self.step[axis];
        self.t_next[axis] += self.t_delta[axis];
        Some(seg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_tile_the_interval_and_bound_the_field() {
        let bounds = Bounds3::new(Vec3::ZERO, Vec3::ONE);
        let grid = crate::DenseGrid::from_fn([32, 32, 32], bounds, |p| {
            (1.0 - 4.0 * (p - Vec3::splat(0.5)).length()).max(0.0)
        })
        .unwrap();
        let ray = Ray::new(
            Vec3::new(-0.2, 0.1, 0.3),
            Vec3::new(1.0, 0.7, 0.2).normalize(),
        );
        let (t0, t1) = bounds.intersect(&ray, 0.0, f32::INFINITY).unwrap();
        let segs: Vec<_> = grid.majorant().segments(&ray, t0, t1).collect();
        assert!((segs[0].t0 - t0).abs() < 1e-6);
        assert!((segs.last().unwrap().t1 - t1).abs() < 1e-5);
        for w in segs.windows(2) {
            assert_eq!(w[0].t1, w[1].t0);
        }
        // The field never exceeds the block's maximum anywhere on the segment.
        for s in &segs {
            for k in 0..=20 {
                let t = s.t0 + (s.t1 - s.t0) * k as f32 / 20.0;
                assert!(grid.sample(ray.at(t)) <= s.max + 1e-6);
            }
        }
        assert!(
            segs.iter().any(|s| s.max == 0.0),
            "empty blocks exist to skip"
        );
    }

    #[test]
    fn block_maxima_are_the_maxima_over_each_block_and_its_apron() {
        // Brute force over every block's voxels and apron, on a box whose edges are
        // not block multiples, NaNs skipped
        let dims = [13, 7, 10];
        let mut s = 7u64;
        let data: Vec<f32> = (0..dims[0] * dims[1] * dims[2])
            .map(|i| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                if i % 97 == 5 {
                    f32::NAN
                } else {
                    (s >> 40) as f32 / (1u64 << 24) as f32
                }
            })
            .collect();
        let b = Bounds3::new(Vec3::ZERO, Vec3::ONE);
        for (block, apron) in [(1, 1), (2, 1), (3, 2), (4, 1), (8, 1), (8, 2), (16, 1)] {
            let g = MajorantGrid::build_with_apron(dims, &data, block, b, apron).unwrap();
            let bd = g.dims();
            for bz in 0..bd[2] {
                for by in 0..bd[1] {
                    for bx in 0..bd[0] {
                        let r = |b: usize, n: usize| {
                            (b * block).saturating_sub(apron)..((b + 1) * block + apron).min(n)
                        };
                        let mut m = 0.0f32;
                        for z in r(bz, dims[2]) {
                            for y in r(by, dims[1]) {
                                for x in r(bx, dims[0]) {
                                    m = m.max(data[(z * dims[1] + y) * dims[0] + x]);
                                }
                            }
                        }
                        assert_eq!(g.block_max(bx, by, bz), m, "block {block} apron {apron}");
                    }
                }
            }
        }
    }

    #[test]
    fn build_refuses_a_wrong_length_or_a_zero_block() {
        let b = Bounds3::new(Vec3::ZERO, Vec3::ONE);
        let e = MajorantGrid::build([2, 2, 2], &[1.0; 7], 1, b).unwrap_err();
        assert!(
            matches!(
                e,
                GridError::LengthMismatch {
                    expected: 8,
                    got: 7,
                    ..
                }
            ),
            "{e}"
        );
        let e = MajorantGrid::build([2, 2, 2], &[1.0; 8], 0, b).unwrap_err();
        assert!(matches!(e, GridError::MajorantBlock { block: 0 }), "{e}");
        assert_eq!(
            MajorantGrid::build([2, 2, 2], &[1.0; 8], 1, b)
                .unwrap()
                .dims(),
            [2, 2, 2]
        );
    }
}
