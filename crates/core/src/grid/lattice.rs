//! The lattice both grid layouts share: cell-centred samples in a box, and the one
//! piece of arithmetic that turns a point into a trilinear cell and its weights. Both
//! layouts call [`Lattice::locate_lattice`], so they sample bit for bit alike.

use super::GridError;
use crate::math::Bounds3;
use glam::Vec3;

/// Cell-centred lattice constants of a grid, precomputed once.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Lattice {
    /// Samples along x, y, z.
    pub dims: [usize; 3],
    /// The box the samples fill.
    pub bounds: Bounds3,
    /// Voxel edge lengths.
    pub voxel: Vec3,
    /// `1 / voxel`.
    inv_voxel: Vec3,
    /// `u = p * inv_voxel + offset` is the lattice coordinate (cell centres at integers).
    offset: Vec3,
    /// The box in lattice coordinates: `[-0.5, n - 0.5]`.
    u_max: Vec3,
    /// The largest lattice coordinate, `n - 1`.
    last: Vec3,
    /// The largest lower corner index, `max(n - 2, 0)`.
    corner_max: [u32; 3],
}

impl Lattice {
    /// The lattice of `dims` samples over `bounds`; the box must be finite with a
    /// positive size. `dims` must be non-zero (checked by the callers).
    pub fn new(dims: [usize; 3], bounds: Bounds3) -> Result<Self, GridError> {
        let size = bounds.extent();
        if !(size.cmpgt(Vec3::ZERO).all() && size.is_finite() && bounds.min.is_finite()) {
            return Err(GridError::BadBounds {
                min: bounds.min,
                max: bounds.max,
            });
        }
        let n = Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32);
        let voxel = size / n;
        let inv_voxel = voxel.recip();
        Ok(Self {
            dims,
            bounds,
            voxel,
            inv_voxel,
            offset: -bounds.min * inv_voxel - Vec3::splat(0.5),
            u_max: n - Vec3::splat(0.5),
            last: n - Vec3::ONE,
            corner_max: dims.map(|n| n.saturating_sub(2) as u32),
        })
    }

    /// The map from medium space to lattice coordinates (cell centres at integers):
    /// `u = p * scale + offset`, returned as `(scale, offset)`.
    pub fn lattice_from_medium(&self) -> (Vec3, Vec3) {
        (self.inv_voxel, self.offset)
    }

    /// The lower corner `(ix, iy, iz)` of the 2x2x2 samples around `u` (lattice
    /// coordinates, see [`Lattice::lattice_from_medium`]) and the trilinear weights
    /// toward the upper ones, or `None` outside the box (and for NaN `u`). In the half-voxel shell the weights hold the edge samples; on one-voxel
    /// axes the corner is 0 and the upper neighbour is the sample itself.
    #[inline(always)]
    pub fn locate_lattice(&self, u: Vec3) -> Option<([u32; 3], Vec3)> {
        // Outside the box (comparisons with NaN are false, so NaN is outside too).
        if !(u.cmpge(Vec3::splat(-0.5)).all() && u.cmple(self.u_max).all()) {
            return None;
        }
        let u = u.clamp(Vec3::ZERO, self.last);
        let ix = (u.x as u32).min(self.corner_max[0]);
        let iy = (u.y as u32).min(self.corner_max[1]);
        let iz = (u.z as u32).min(self.corner_max[2]);
        let f = u - Vec3::new(ix as f32, iy as f32, iz as f32);
        Some(([ix, iy, iz], f))
    }

    /// [`Lattice::locate_lattice`] for `N` points given as coordinate arrays, in a form
    /// whose arithmetic vectorizes: per point the lower corner, the weights and whether
    /// it lies in the box (outside points get a valid corner, to be masked by the caller).
    /// The same corners and weights bit for bit.
    #[inline(always)]
    pub fn locate_lattice_chunk<const N: usize>(
        &self,
        u: [&[f32; N]; 3],
    ) -> ([[u32; N]; 3], [[f32; N]; 3], [bool; N]) {
        let mut corner = [[0u32; N]; 3];
        let mut weight = [[0.0f32; N]; 3];
        let mut inside = [true; N];
        let (u_max, last) = (self.u_max.to_array(), self.last.to_array());
        for a in 0..3 {
            for i in 0..N {
                let x = u[a][i];
                inside[i] &= x >= -0.5 && x <= u_max[a];
                // max then min, as glam's clamp: NaN becomes 0.
                let c = x.max(0.0).min(last[a]);
                // SAFETY: to_int_unchecked needs a finite value that fits i32 after
                // truncation. c is not NaN (max(0.0) maps NaN to 0) and lies in
                // [min(0, n - 1), n - 1] with n >= 0 the axis's sample count, so it is
                // finite and at least -1; the second min keeps it below 2^31 also where
                // n - 1 rounds up to 2^31 in f32 (an axis of 2^31 voxels).
                let ic = unsafe { c.min(I32_BELOW_2_31).to_int_unchecked::<i32>() }
                    .min(self.corner_max[a] as i32);
                corner[a][i] = ic as u32;
                weight[a][i] = c - ic as f32;
            }
        }
        (corner, weight, inside)
    }

    /// The centre of voxel `(x, y, z)`.
    pub fn voxel_center(&self, x: usize, y: usize, z: usize) -> Vec3 {
        self.bounds.min + self.voxel * (Vec3::new(x as f32, y as f32, z as f32) + Vec3::splat(0.5))
    }
}

/// The largest f32 below 2^31: every f32 in [0, it] converts to an i32.
const I32_BELOW_2_31: f32 = 2_147_483_520.0;

/// Trilinear interpolation of the 2x2x2 samples `c[z][y][x]` with weights `f`, in the
/// order both layouts use (x, then y, then z).
#[inline]
pub(crate) fn trilinear(c: [[[f32; 2]; 2]; 2], f: Vec3) -> f32 {
    let c00 = lerp(c[0][0][0], c[0][0][1], f.x);
    let c10 = lerp(c[0][1][0], c[0][1][1], f.x);
    let c01 = lerp(c[1][0][0], c[1][0][1], f.x);
    let c11 = lerp(c[1][1][0], c[1][1][1], f.x);
    lerp(lerp(c00, c10, f.y), lerp(c01, c11, f.y), f.z)
}

#[inline]
fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a + (b - a) * t
}

/// Trilinear interpolation at `N` points at once, the arithmetic in vectorizable loops,
/// into `out`: `base(i)` is the index in `data` of point i's lower corner, `offsets`
/// lead from it to the eight corners in the order x, y, xy, z, zx, zy, zyx after the
/// corner itself (the last the largest), `f` holds the weights per axis; points not
/// `inside` get 0. The same values bit for bit as [`trilinear`] of each point's
/// corners. Panics if a neighbourhood leaves `data` or an offset exceeds `offsets[7]`.
#[inline(always)]
pub fn trilinear_chunk<const N: usize>(
    data: &[f32],
    base: impl Fn(usize) -> usize,
    offsets: [usize; 8],
    f: &[[f32; N]; 3],
    inside: &[bool; N],
    out: &mut [f32; N],
) {
    // The unchecked reads below rely on offsets[7] being the largest offset
    assert!(offsets.iter().all(|&o| o <= offsets[7]));
    // Corner-major (c[corner][point]), so that the interpolation below vectorizes over
    // the points; the gather writes it across.
    let mut c = [[0.0f32; N]; 8];
    #[allow(clippy::needless_range_loop)]
    for i in 0..N {
        let b = base(i);
        let d = &data[b..=b + offsets[7]];
        for (k, &offset) in offsets.iter().enumerate() {
            // SAFETY: every offset is at most offsets[7] (the assert above), the last
            // index of `d` (checked once by the slice above).
            c[k][i] = unsafe { *d.get_unchecked(offset) };
        }
    }
    for i in 0..N {
        let c00 = lerp(c[0][i], c[1][i], f[0][i]);
        let c10 = lerp(c[2][i], c[3][i], f[0][i]);
        let c01 = lerp(c[4][i], c[5][i], f[0][i]);
        let c11 = lerp(c[6][i], c[7][i], f[0][i]);
        let value = lerp(lerp(c00, c10, f[1][i]), lerp(c01, c11, f[1][i]), f[2][i]);
        out[i] = if inside[i] { value } else { 0.0 };
    }
}
