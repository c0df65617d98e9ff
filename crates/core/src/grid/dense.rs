//! A dense grid: every voxel stored, x fastest (numpy C order of shape `(nz, ny, nx)`).

use super::lattice::{trilinear, trilinear_chunk, Lattice};
use super::{check_dims, try_zeroed, GridError, MajorantGrid};
use crate::math::Bounds3;
use glam::Vec3;
use rayon::prelude::*;

/// Voxels per majorant block edge.
pub(crate) const MAJORANT_BLOCK: usize = 8;

/// A dense scalar grid over a box; see the [module docs](super) for the sampling rule.
#[derive(Clone)]
pub struct DenseGrid {
    data: Vec<f32>,
    lattice: Lattice,
    /// Index steps to the upper neighbour along x, y, z (0 on one-voxel axes).
    step: [usize; 3],
    max_value: f32,
    majorant: MajorantGrid,
}

impl std::fmt::Debug for DenseGrid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DenseGrid")
            .field("dims", &self.lattice.dims)
            .field("bounds", &self.lattice.bounds)
            .field("max_value", &self.max_value)
            .finish_non_exhaustive()
    }
}

impl DenseGrid {
    /// The lattice and majorant, which [`DensityGrid::with_bounds`](super::DensityGrid::with_bounds) re-places.
    pub(super) fn parts_mut(&mut self) -> (&mut Lattice, &mut MajorantGrid) {
        (&mut self.lattice, &mut self.majorant)
    }

    /// A grid from values in x-fastest order. Rejects wrong lengths, NaN, infinities and
    /// negative values, naming the first bad voxel.
    pub fn new(dims: [usize; 3], data: Vec<f32>, bounds: Bounds3) -> Result<Self, GridError> {
        let expected = check_dims(dims)?;
        if data.len() != expected {
            return Err(GridError::LengthMismatch {
                dims,
                expected,
                got: data.len(),
            });
        }
        let lattice = Lattice::new(dims, bounds)?;
        // One pass, a chunk of voxels a task: each chunk's maximum and whether it holds
        // a bad value; then the first bad voxel in order, or the maximum (exact in any
        // order).
        const CHUNK: usize = 1 << 16;
        let bad = |v: &f32| !v.is_finite() || *v < 0.0;
        // Written to vectorise: no short circuit, `v > m` for the maximum, and a value
        // is good when 0 <= v <= f32::MAX (false for NaN and the infinities).
        let chunks: Vec<(f32, bool)> = data
            .par_chunks(CHUNK)
            .map(|chunk| {
                let (m, good) = chunk.iter().fold((0.0f32, true), |(m, g), &v| {
                    (if v > m { v } else { m }, g & (0.0..=f32::MAX).contains(&v))
                });
                (m, !good)
            })
            .collect();
        if let Some(c) = chunks.iter().position(|&(_, b)| b) {
            let i = c * CHUNK + data[c * CHUNK..].iter().position(bad).unwrap_or(0);
            let value = data[i];
            let (x, y, z) = (
                i % dims[0],
                (i / dims[0]) % dims[1],
                i / (dims[0] * dims[1]),
            );
            return Err(if value.is_finite() {
                GridError::Negative { x, y, z, value }
            } else {
                GridError::NonFinite { x, y, z, value }
            });
        }
        let max_value = chunks.iter().fold(0.0f32, |m, &(c, _)| m.max(c));
        let majorant = MajorantGrid::build(dims, &data, MAJORANT_BLOCK, bounds)?;
        let step = [
            usize::from(dims[0] > 1),
            if dims[1] > 1 { dims[0] } else { 0 },
            if dims[2] > 1 { dims[0] * dims[1] } else { 0 },
        ];
        Ok(Self {
            data,
            lattice,
            step,
            max_value,
            majorant,
        })
    }

    /// A grid whose voxel values are `f` at the cell centres.
    pub fn from_fn(
        dims: [usize; 3],
        bounds: Bounds3,
        f: impl Fn(Vec3) -> f32,
    ) -> Result<Self, GridError> {
        let len = check_dims(dims)?;
        let mut data = try_zeroed(len)?;
        let voxel = bounds.extent() / Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32);
        for z in 0..dims[2] {
            for y in 0..dims[1] {
                for x in 0..dims[0] {
                    let p = bounds.min
                        + voxel * (Vec3::new(x as f32, y as f32, z as f32) + Vec3::splat(0.5));
                    data[(z * dims[1] + y) * dims[0] + x] = f(p);
                }
            }
        }
        Self::new(dims, data, bounds)
    }

    /// A grid of one voxel: a homogeneous box.
    pub fn constant(value: f32, bounds: Bounds3) -> Result<Self, GridError> {
        Self::new([1, 1, 1], vec![value], bounds)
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

    /// Values, x fastest.
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    /// Block maxima.
    pub fn majorant(&self) -> &MajorantGrid {
        &self.majorant
    }

    /// Bytes held: the values and the majorant grid.
    pub fn memory_bytes(&self) -> usize {
        self.data.len() * 4 + self.majorant.memory_bytes()
    }

    /// The value stored at voxel `(x, y, z)`.
    #[inline]
    pub fn value(&self, x: usize, y: usize, z: usize) -> f32 {
        let d = self.lattice.dims;
        self.data[(z * d[1] + y) * d[0] + x]
    }

    /// The centre of voxel `(x, y, z)`.
    pub fn voxel_center(&self, x: usize, y: usize, z: usize) -> Vec3 {
        self.lattice.voxel_center(x, y, z)
    }

    /// Trilinear sample at `p` (medium space): between cell centres, held at the edge
    /// samples in the half-voxel shell, zero outside the box (and for NaN `p`).
    #[inline]
    pub fn sample(&self, p: Vec3) -> f32 {
        let (scale, offset) = self.lattice.lattice_from_medium();
        self.sample_lattice(p * scale + offset)
    }

    /// The map from medium space to lattice coordinates, `u = p * scale + offset`, as
    /// `(scale, offset)`: a ray's samples can then be carried in lattice coordinates.
    pub fn lattice_from_medium(&self) -> (Vec3, Vec3) {
        self.lattice.lattice_from_medium()
    }

    /// [`DenseGrid::sample_lattice`] at `N` points given as coordinate arrays `u`
    /// (x, y, z), into `out`: the same values bit for bit, with the locating and
    /// interpolating arithmetic in vectorizable loops (only the reads stay scalar).
    #[inline(always)]
    pub fn sample_lattice_chunk<const N: usize>(&self, u: [&[f32; N]; 3], out: &mut [f32; N]) {
        let (corner, f, inside) = self.lattice.locate_lattice_chunk(u);
        let dims = self.lattice.dims;
        let [sx, sy, sz] = self.step;
        let base = |i: usize| {
            (corner[2][i] as usize * dims[1] + corner[1][i] as usize) * dims[0]
                + corner[0][i] as usize
        };
        let offsets = [0, sx, sy, sy + sx, sz, sz + sx, sz + sy, sz + sy + sx];
        trilinear_chunk(&self.data, base, offsets, &f, &inside, out);
    }

    /// [`DenseGrid::sample`] at a point in lattice coordinates (cell centres at
    /// integers; see [`DenseGrid::lattice_from_medium`]).
    #[inline(always)]
    pub fn sample_lattice(&self, u: Vec3) -> f32 {
        let Some(([ix, iy, iz], f)) = self.lattice.locate_lattice(u) else {
            return 0.0;
        };
        let dims = self.lattice.dims;
        let base = (iz as usize * dims[1] + iy as usize) * dims[0] + ix as usize;
        let [sx, sy, sz] = self.step;
        // One bounds check for the whole 2x2x2 neighbourhood: base + sx + sy + sz is the
        // last index it touches, at most len - 1 by the clamping in `locate`.
        let d = &self.data[base..=base + sx + sy + sz];
        trilinear(
            [
                [[d[0], d[sx]], [d[sy], d[sy + sx]]],
                [[d[sz], d[sz + sx]], [d[sz + sy], d[sz + sy + sx]]],
            ],
            f,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit() -> Bounds3 {
        Bounds3::new(Vec3::ZERO, Vec3::ONE)
    }

    #[test]
    fn trilinear_reproduces_linear_field_exactly() {
        let f = |p: Vec3| 0.3 + 2.0 * p.x - 0.5 * p.y + 1.25 * p.z;
        let g = DenseGrid::from_fn(
            [7, 5, 9],
            Bounds3::new(Vec3::ZERO, Vec3::new(1.0, 2.0, 0.5)),
            |p| f(p) + 2.0,
        )
        .unwrap();
        // Anywhere between the outermost cell centres the sample equals the field.
        let mut rng = 12345u64;
        for _ in 0..1000 {
            let mut r = || {
                rng = rng
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (rng >> 40) as f32 / (1u64 << 24) as f32
            };
            let v = g.voxel_size();
            let lo = v * 0.5;
            let hi = Vec3::new(1.0, 2.0, 0.5) - v * 0.5;
            let p = lo + (hi - lo) * Vec3::new(r(), r(), r());
            let got = g.sample(p);
            let want = f(p) + 2.0;
            assert!(
                (got - want).abs() < 2e-6 * want.abs().max(1.0),
                "{got} vs {want} at {p}"
            );
        }
    }

    #[test]
    fn chunked_samples_equal_single_samples_bit_for_bit() {
        let bounds = Bounds3::new(Vec3::new(-1.0, 0.0, 0.5), Vec3::new(1.0, 0.5, 1.0));
        let g = DenseGrid::from_fn([9, 5, 1], bounds, |p| (3.0 * p.x).sin().abs() + p.y).unwrap();
        let mut seed = 11u32;
        let mut r = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1u32 << 24) as f32
        };
        for _ in 0..200 {
            // Lattice coordinates over the box and a margin around it, NaN included.
            let mut u = [[0.0f32; 16]; 3];
            for (a, n) in [9.0f32, 5.0, 1.0].into_iter().enumerate() {
                for x in u[a].iter_mut() {
                    *x = -1.5 + (n + 2.0) * r();
                }
            }
            u[1][3] = f32::NAN;
            let mut out = [0.0f32; 16];
            g.sample_lattice_chunk([&u[0], &u[1], &u[2]], &mut out);
            for i in 0..16 {
                let p = Vec3::new(u[0][i], u[1][i], u[2][i]);
                assert_eq!(out[i].to_bits(), g.sample_lattice(p).to_bits(), "at {p}");
            }
        }
    }

    #[test]
    fn shell_holds_edge_values_and_outside_is_zero() {
        let g = DenseGrid::from_fn([4, 4, 4], unit(), |p| p.x).unwrap();
        // In the half-voxel shell (x < 0.125) the value is held at the first centre.
        assert!((g.sample(Vec3::new(0.05, 0.5, 0.5)) - 0.125).abs() < 1e-6);
        assert_eq!(g.sample(Vec3::new(-0.01, 0.5, 0.5)), 0.0);
        assert_eq!(g.sample(Vec3::new(0.5, 0.5, 1.01)), 0.0);
    }

    #[test]
    fn constant_grid_is_homogeneous_box() {
        let g = DenseGrid::constant(2.5, unit()).unwrap();
        assert_eq!(g.sample(Vec3::new(0.01, 0.99, 0.5)), 2.5);
        assert_eq!(g.sample(Vec3::new(1.5, 0.5, 0.5)), 0.0);
    }

    #[test]
    fn rejects_bad_values() {
        let e = DenseGrid::new([2, 1, 1], vec![1.0, f32::NAN], unit()).unwrap_err();
        assert!(matches!(e, GridError::NonFinite { x: 1, .. }), "{e}");
        let e = DenseGrid::new([1, 2, 1], vec![1.0, -0.5], unit()).unwrap_err();
        assert!(matches!(e, GridError::Negative { y: 1, .. }), "{e}");
        let e = DenseGrid::new([2, 2, 2], vec![1.0; 7], unit()).unwrap_err();
        assert!(matches!(
            e,
            GridError::LengthMismatch {
                expected: 8,
                got: 7,
                ..
            }
        ));
        let e = DenseGrid::new([0, 2, 2], vec![], unit()).unwrap_err();
        assert!(matches!(e, GridError::ZeroSize { .. }));
        let e = DenseGrid::from_fn([1 << 20, 1 << 20, 1 << 20], unit(), |_| 0.0).unwrap_err();
        assert!(matches!(e, GridError::TooLarge { .. }), "{e}");
        assert!(e.to_string().contains("VOLTRACE_MAX_VOXELS"));
    }
}
