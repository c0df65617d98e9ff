//! A dense grid: every voxel stored, x fastest (numpy C order of shape `(nz, ny, nx)`).

use super::{check_dims, try_zeroed, GridError, MajorantGrid};
use crate::math::Bounds3;
use glam::Vec3;

/// Voxels per majorant block edge.
const MAJORANT_BLOCK: usize = 8;

/// A dense scalar grid over a box; see the [module docs](super) for the sampling rule.
#[derive(Clone)]
pub struct DenseGrid {
    dims: [usize; 3],
    data: Vec<f32>,
    bounds: Bounds3,
    voxel: Vec3,
    inv_voxel: Vec3,
    max_value: f32,
    majorant: MajorantGrid,
}

impl std::fmt::Debug for DenseGrid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DenseGrid")
            .field("dims", &self.dims)
            .field("bounds", &self.bounds)
            .field("max_value", &self.max_value)
            .finish_non_exhaustive()
    }
}

impl DenseGrid {
    /// A grid from values in x-fastest order. Rejects wrong lengths, NaN, infinities and
    /// negative values, naming the first bad voxel.
    pub fn new(dims: [usize; 3], data: Vec<f32>, bounds: Bounds3) -> Result<Self, GridError> {
        let expected = check_dims(dims)?;
        if data.len() != expected {
            return Err(GridError::LengthMismatch { dims, expected, got: data.len() });
        }
        let size = bounds.extent();
        if !(size.cmpgt(Vec3::ZERO).all() && size.is_finite() && bounds.min.is_finite()) {
            return Err(GridError::BadBounds { min: bounds.min, max: bounds.max });
        }
        let mut max_value = 0.0f32;
        for (i, &value) in data.iter().enumerate() {
            if !(value >= 0.0) || !value.is_finite() {
                let (x, y, z) = (i % dims[0], (i / dims[0]) % dims[1], i / (dims[0] * dims[1]));
                return Err(if value.is_finite() {
                    GridError::Negative { x, y, z, value }
                } else {
                    GridError::NonFinite { x, y, z, value }
                });
            }
            max_value = max_value.max(value);
        }
        let voxel = size / Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32);
        let majorant = MajorantGrid::build(dims, &data, MAJORANT_BLOCK, bounds);
        Ok(Self { dims, data, bounds, voxel, inv_voxel: voxel.recip(), max_value, majorant })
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
        self.dims
    }

    /// The box (medium space).
    pub fn bounds(&self) -> Bounds3 {
        self.bounds
    }

    /// Voxel edge lengths.
    pub fn voxel_size(&self) -> Vec3 {
        self.voxel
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

    /// The value stored at voxel `(x, y, z)`.
    #[inline]
    pub fn value(&self, x: usize, y: usize, z: usize) -> f32 {
        self.data[(z * self.dims[1] + y) * self.dims[0] + x]
    }

    /// The centre of voxel `(x, y, z)`.
    pub fn voxel_center(&self, x: usize, y: usize, z: usize) -> Vec3 {
        self.bounds.min + self.voxel * (Vec3::new(x as f32, y as f32, z as f32) + Vec3::splat(0.5))
    }

    /// Trilinear sample at `p` (medium space): between cell centres, held at the edge
    /// samples in the half-voxel shell, zero outside the box.
    #[inline]
    pub fn sample(&self, p: Vec3) -> f32 {
        if !self.bounds.contains(p) {
            return 0.0;
        }
        let u = (p - self.bounds.min) * self.inv_voxel - Vec3::splat(0.5);
        let (ix, fx) = axis(u.x, self.dims[0]);
        let (iy, fy) = axis(u.y, self.dims[1]);
        let (iz, fz) = axis(u.z, self.dims[2]);
        let nx = self.dims[0];
        let sx = usize::from(ix + 1 < nx);
        let sy = if iy + 1 < self.dims[1] { nx } else { 0 };
        let sz = if iz + 1 < self.dims[2] { nx * self.dims[1] } else { 0 };
        let base = (iz * self.dims[1] + iy) * nx + ix;
        let d = &self.data;
        // SAFETY-free indexing: base + sx + sy + sz is inside by construction of axis().
        let c00 = lerp(d[base], d[base + sx], fx);
        let c10 = lerp(d[base + sy], d[base + sy + sx], fx);
        let c01 = lerp(d[base + sz], d[base + sz + sx], fx);
        let c11 = lerp(d[base + sz + sy], d[base + sz + sy + sx], fx);
        lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz)
    }
}

/// Lower lattice index and fraction along one axis, clamped to the lattice.
#[inline]
fn axis(u: f32, n: usize) -> (usize, f32) {
    let max = (n - 1) as f32;
    let u = u.clamp(0.0, max);
    let i = (u as usize).min(n.saturating_sub(2));
    (i, u - i as f32)
}

#[inline]
fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a + (b - a) * t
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
        let g = DenseGrid::from_fn([7, 5, 9], Bounds3::new(Vec3::ZERO, Vec3::new(1.0, 2.0, 0.5)), |p| {
            f(p) + 2.0
        })
        .unwrap();
        // Anywhere between the outermost cell centres the sample equals the field.
        let mut rng = 12345u64;
        for _ in 0..1000 {
            let mut r = || {
                rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (rng >> 40) as f32 / (1u64 << 24) as f32
            };
            let v = g.voxel_size();
            let lo = v * 0.5;
            let hi = Vec3::new(1.0, 2.0, 0.5) - v * 0.5;
            let p = lo + (hi - lo) * Vec3::new(r(), r(), r());
            let got = g.sample(p);
            let want = f(p) + 2.0;
            assert!((got - want).abs() < 2e-6 * want.abs().max(1.0), "{got} vs {want} at {p}");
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
        assert!(matches!(e, GridError::LengthMismatch { expected: 8, got: 7, .. }));
        let e = DenseGrid::new([0, 2, 2], vec![], unit()).unwrap_err();
        assert!(matches!(e, GridError::ZeroSize { .. }));
        let e = DenseGrid::from_fn([1 << 20, 1 << 20, 1 << 20], unit(), |_| 0.0).unwrap_err();
        assert!(matches!(e, GridError::TooLarge { .. }), "{e}");
        assert!(e.to_string().contains("VOLTRACE_MAX_VOXELS"));
    }
}
