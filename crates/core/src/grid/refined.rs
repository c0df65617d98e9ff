//! A grid's density seen through a finer lookup than trilinear interpolation, for
//! detail below the voxel (docs/THEORY.md §2.2, "Finer lookups"):
//!
//! - **Tricubic reconstruction**: the interpolating cubic B-spline through the voxel
//!   values (Unser 1999, "Splines: a perfect fit for signal and image processing";
//!   Thévenaz, Blu & Unser 2000). The values are prefiltered once into B-spline
//!   coefficients c (the recursive filter of pole z = sqrt(3) - 2, mirror boundaries),
//!   and the field is `rho(u) = sum_ijk c_ijk B(u_x - i) B(u_y - j) B(u_z - k)` with `B`
//!   the cubic B-spline: smooth (C2) where trilinear shows its cells, equal to the
//!   voxel values at the cell centres, and exact for cubic polynomials away from the
//!   boundary. Negative overshoots (beside sharp edges) are cut at 0.
//! - **B-spline smoothing**: the same spline over the voxel values themselves, not
//!   prefiltered: smoother still and free of ringing, at the price of blurring.
//! - **Detail noise**: the density multiplied by `max(0, 1 + a n(p))`, with `n` a
//!   fractal sum of Perlin noise (fBm) of feature size `size`, held in [-1, 1], so
//!   edges break up into wisps below the grid's resolution.
//!
//! Both keep a true majorant, so delta tracking stays unbiased: B-spline weights are
//! non-negative and sum to 1, so the field is at most the largest coefficient of the
//! 4 x 4 x 4 it weights (the majorant's blocks take a two-voxel apron of
//! coefficients), and the noise factor is at most `1 + a` (the majorant is scaled by
//! it).

use super::majorant::MajorantGrid;
use super::{check_dims, try_zeroed, DensityGrid, GridError};
use crate::math::Bounds3;
use glam::Vec3;
use noise::{Fbm, MultiFractal, NoiseFn, Perlin};
use rayon::prelude::*;

/// How the density between voxel centres is reconstructed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Reconstruction {
    /// Trilinear between the 2 x 2 x 2 nearest centres (the paper's, and the default).
    #[default]
    Trilinear,
    /// The interpolating cubic B-spline over the 4 x 4 x 4 nearest centres.
    Tricubic,
    /// The approximating cubic B-spline of the voxel values themselves (no prefilter):
    /// smoother than [`Reconstruction::Tricubic`], never below 0 nor above the values
    /// it weights (no ringing beside sharp edges), but it does not pass through the
    /// voxel values (it blurs them by a kernel of variance 1/3 voxel^2 an axis).
    BSpline,
}

/// Procedural detail multiplying a density: `max(0, 1 + amplitude n(p / size))`, with
/// `n` an fBm of Perlin noise held in [-1, 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetailNoise {
    /// Strength `a`, in (0, 4]: at 1 the density ranges from 0 to twice its value.
    pub amplitude: f32,
    /// Feature size of the coarsest octave, medium units (> 0).
    pub size: f32,
    /// Octaves of the sum, 1 to 8, each of half the size and half the weight.
    pub octaves: u32,
    /// Seed of the noise.
    pub seed: u32,
}

impl DetailNoise {
    /// Checks the parameters; an error names the one that is wrong.
    pub fn new(amplitude: f32, size: f32, octaves: u32, seed: u32) -> Result<Self, GridError> {
        let bad = |name: &'static str, message: String| Err(GridError::Parameter { name, message });
        if !(amplitude > 0.0 && amplitude <= 4.0) {
            return bad("amplitude", format!("{amplitude}: must lie in (0, 4]"));
        }
        if !(size.is_finite() && size > 0.0) {
            return bad("size", format!("{size}: must be a finite length > 0"));
        }
        if !(1..=8).contains(&octaves) {
            return bad("octaves", format!("{octaves}: must lie in 1 to 8"));
        }
        Ok(Self {
            amplitude,
            size,
            octaves,
            seed,
        })
    }

    /// The largest factor the noise multiplies a density by.
    pub fn max_factor(&self) -> f32 {
        1.0 + self.amplitude
    }
}

/// The noise field of a [`DetailNoise`], ready to evaluate.
#[derive(Clone, Debug)]
struct DetailField {
    params: DetailNoise,
    fbm: Fbm<Perlin>,
    inv_size: f64,
}

impl DetailField {
    fn new(params: DetailNoise) -> Self {
        let fbm = Fbm::<Perlin>::new(params.seed)
            .set_octaves(params.octaves as usize)
            .set_frequency(1.0)
            .set_lacunarity(2.0)
            .set_persistence(0.5);
        Self {
            params,
            fbm,
            inv_size: 1.0 / params.size as f64,
        }
    }

    /// The factor at `p` (medium space), in `[max(0, 1 - a), 1 + a]`.
    #[inline]
    fn factor(&self, p: Vec3) -> f32 {
        let q = p.as_dvec3() * self.inv_size;
        let n = (self.fbm.get([q.x, q.y, q.z]) as f32).clamp(-1.0, 1.0);
        (1.0 + self.params.amplitude * n).max(0.0)
    }
}

/// The B-spline coefficients of a grid's values: the same lattice, one per voxel.
#[derive(Clone, Debug)]
struct Coefficients {
    dims: [usize; 3],
    data: Vec<f32>,
    /// Prefiltered (the spline passes through the voxel values), or the values.
    interpolating: bool,
}

/// Headroom of a tricubic majorant over its largest coefficient, for the rounding of
/// the 64 weighted terms.
const ROUNDING: f32 = 1.0 + 1e-5;

/// The pole of the cubic B-spline's interpolation filter.
const POLE: f64 = -0.267_949_192_431_122_7; // sqrt(3) - 2

impl Coefficients {
    /// Prefilters `value(x, y, z)` along x, then y, then z (separable), lines in
    /// parallel; checked against the voxel limit and the memory budget first.
    fn new(
        dims: [usize; 3],
        value: impl Fn(usize, usize, usize) -> f32 + Sync,
        interpolating: bool,
    ) -> Result<Self, GridError> {
        let n = check_dims(dims)?;
        let mut data = try_zeroed(n)?;
        let [nx, ny, _] = dims;
        data.par_chunks_mut(nx * ny)
            .enumerate()
            .for_each(|(z, plane)| {
                for y in 0..ny {
                    for x in 0..nx {
                        plane[y * nx + x] = value(x, y, z);
                    }
                }
            });
        if interpolating {
            for axis in 0..3 {
                prefilter_axis(&mut data, dims, axis);
            }
        }
        Ok(Self {
            dims,
            data,
            interpolating,
        })
    }

    #[inline(always)]
    fn at(&self, x: usize, y: usize, z: usize) -> f32 {
        self.data[(z * self.dims[1] + y) * self.dims[0] + x]
    }

    /// The spline at lattice coordinate `u` (cell centres at integers), clamped to
    /// `[0, n - 1]` as trilinear lookups are (the half-voxel shell holds the edge).
    #[inline]
    fn eval(&self, u: Vec3) -> f32 {
        let mut idx = [[0usize; 4]; 3];
        let mut w = [[0.0f32; 4]; 3];
        for a in 0..3 {
            let n = self.dims[a];
            let c = u[a].clamp(0.0, (n - 1) as f32);
            let i = c.floor();
            let t = c - i;
            let i = i as i64;
            for (k, slot) in idx[a].iter_mut().enumerate() {
                *slot = mirror(i - 1 + k as i64, n);
            }
            w[a] = bspline_weights(t);
        }
        let mut sum = 0.0f32;
        for (kz, &z) in idx[2].iter().enumerate() {
            let mut sy = 0.0f32;
            for (ky, &y) in idx[1].iter().enumerate() {
                let mut sx = 0.0f32;
                for (kx, &x) in idx[0].iter().enumerate() {
                    sx += w[0][kx] * self.at(x, y, z);
                }
                sy += w[1][ky] * sx;
            }
            sum += w[2][kz] * sy;
        }
        sum
    }
}

/// The cubic B-spline's weights for the samples at offsets -1, 0, 1, 2 from a point a
/// fraction `t` past sample 0: non-negative, summing to 1.
#[inline(always)]
fn bspline_weights(t: f32) -> [f32; 4] {
    let s = 1.0 - t;
    let t2 = t * t;
    [
        s * s * s / 6.0,
        (3.0 * t2 * t - 6.0 * t2 + 4.0) / 6.0,
        (-3.0 * t2 * t + 3.0 * t2 + 3.0 * t + 1.0) / 6.0,
        t2 * t / 6.0,
    ]
}

/// Index `i` reflected into `[0, n)` about the end samples (whole-sample symmetry:
/// -1 is 1, n is n - 2), the extension the prefilter assumes.
#[inline(always)]
fn mirror(i: i64, n: usize) -> usize {
    if n == 1 {
        return 0;
    }
    let period = 2 * (n as i64 - 1);
    let m = i.rem_euclid(period);
    (if m >= n as i64 { period - m } else { m }) as usize
}

/// Lines filtered at once along y and z: the batch's f64 copies (4096 lines of n
/// samples) bound the memory the filter adds beside the grid.
const LINES_PER_BATCH: usize = 4096;

/// Replaces the samples along `axis` by their B-spline coefficients, line by line in
/// parallel: x lines in place, y and z lines gathered in batches and written back.
fn prefilter_axis(data: &mut [f32], dims: [usize; 3], axis: usize) {
    let n = dims[axis];
    if n < 2 {
        return;
    }
    let filtered = |line: &mut dyn Iterator<Item = f32>| {
        let mut c: Vec<f64> = line.map(f64::from).collect();
        prefilter_line(&mut c);
        c
    };
    if axis == 0 {
        data.par_chunks_mut(n).for_each(|line| {
            let c = filtered(&mut line.iter().copied());
            for (v, c) in line.iter_mut().zip(c) {
                *v = c as f32;
            }
        });
        return;
    }
    // The data as blocks of n layers of `inner` values; line i of a block holds
    // value i of each layer.
    let inner = if axis == 1 {
        dims[0]
    } else {
        dims[0] * dims[1]
    };
    for block in data.chunks_mut(n * inner) {
        for first in (0..inner).step_by(LINES_PER_BATCH) {
            let last = (first + LINES_PER_BATCH).min(inner);
            let lines: Vec<Vec<f64>> = (first..last)
                .into_par_iter()
                .map(|i| filtered(&mut (0..n).map(|k| block[i + k * inner])))
                .collect();
            for (i, c) in (first..last).zip(&lines) {
                for (k, v) in c.iter().enumerate() {
                    block[i + k * inner] = *v as f32;
                }
            }
        }
    }
}

/// The cubic B-spline coefficients of one line of at least 2 samples, in place
/// (Unser's causal and anti-causal recursions with mirror boundaries).
fn prefilter_line(c: &mut [f64]) {
    let n = c.len();
    let z = POLE;
    let gain = (1.0 - z) * (1.0 - 1.0 / z);
    for v in c.iter_mut() {
        *v *= gain;
    }
    // Causal initial value: sum of z^k c[k] over the mirrored line (truncated where
    // z^k is below f64's precision; exact over one period otherwise).
    let horizon = ((f64::EPSILON.ln() / z.abs().ln()).ceil() as usize).max(1);
    c[0] = if horizon < n {
        let mut zk = z;
        let mut sum = c[0];
        for v in c.iter().take(horizon).skip(1) {
            sum += zk * v;
            zk *= z;
        }
        sum
    } else {
        let zn = z.powi(n as i32 - 1);
        let iz = 1.0 / z;
        let mut z1 = z;
        let mut z2 = zn * zn * iz;
        let mut sum = c[0] + zn * c[n - 1];
        for v in c.iter().take(n - 1).skip(1) {
            sum += (z1 + z2) * v;
            z1 *= z;
            z2 *= iz;
        }
        sum / (1.0 - zn * zn)
    };
    for k in 1..n {
        c[k] += z * c[k - 1];
    }
    c[n - 1] = (z / (z * z - 1.0)) * (c[n - 1] + z * c[n - 2]);
    for k in (0..n - 1).rev() {
        c[k] = z * (c[k + 1] - c[k]);
    }
}

/// A density grid seen through [`Reconstruction::Tricubic`] and/or [`DetailNoise`].
#[derive(Clone, Debug)]
pub struct RefinedGrid {
    /// The grid whose voxels are refined (dense or sparse).
    base: DensityGrid,
    coefficients: Option<Coefficients>,
    detail: Option<DetailField>,
    majorant: MajorantGrid,
    max_value: f32,
}

impl RefinedGrid {
    /// `base` refined by `reconstruction` and `detail`. `base` is a dense or sparse grid
    /// (a refined one is refined from its own base).
    pub fn new(
        base: DensityGrid,
        reconstruction: Reconstruction,
        detail: Option<DetailNoise>,
    ) -> Result<Self, GridError> {
        let base = match base {
            DensityGrid::Refined(r) => r.base,
            b => b,
        };
        let dims = base.dims();
        let block = super::dense::MAJORANT_BLOCK;
        let (coefficients, majorant, max_value) = match reconstruction {
            Reconstruction::Trilinear => (None, base.majorant().clone(), base.max_value()),
            Reconstruction::Tricubic | Reconstruction::BSpline => {
                let c = Coefficients::new(
                    dims,
                    |x, y, z| base.value(x, y, z),
                    reconstruction == Reconstruction::Tricubic,
                )?;
                // A negative coefficient only lowers the field, which is cut at 0.
                // The weights sum to 1 within f32 rounding: 1e-5 covers it.
                let m = MajorantGrid::build_with_apron(dims, &c.data, block, base.bounds(), 2)?
                    .scaled(ROUNDING);
                let max = c.data.par_iter().cloned().reduce(|| 0.0, f32::max) * ROUNDING;
                (Some(c), m, max)
            }
        };
        let (majorant, max_value) = match &detail {
            Some(d) => (majorant.scaled(d.max_factor()), max_value * d.max_factor()),
            None => (majorant, max_value),
        };
        Ok(Self {
            base,
            coefficients,
            detail: detail.map(DetailField::new),
            majorant,
            max_value,
        })
    }

    /// The grid refined.
    pub fn base(&self) -> &DensityGrid {
        &self.base
    }

    /// The reconstruction between voxel centres.
    pub fn reconstruction(&self) -> Reconstruction {
        match &self.coefficients {
            Some(c) if c.interpolating => Reconstruction::Tricubic,
            Some(_) => Reconstruction::BSpline,
            None => Reconstruction::Trilinear,
        }
    }

    /// The detail noise, if any.
    pub fn detail(&self) -> Option<DetailNoise> {
        self.detail.as_ref().map(|d| d.params)
    }

    /// The density at lattice coordinate `u` (cell centres at integers, see
    /// [`DensityGrid::lattice_from_medium`]); zero outside the box.
    #[inline]
    pub fn sample_lattice(&self, u: Vec3) -> f32 {
        let n = self.base.dims();
        let u_max = Vec3::new(n[0] as f32, n[1] as f32, n[2] as f32) - 0.5;
        if !(u.cmpge(Vec3::splat(-0.5)).all() && u.cmple(u_max).all()) {
            return 0.0;
        }
        let rho = match &self.coefficients {
            Some(c) => c.eval(u).max(0.0),
            None => self.base.sample_lattice(u),
        };
        match &self.detail {
            Some(d) if rho > 0.0 => {
                let (scale, offset) = self.base.lattice_from_medium();
                rho * d.factor((u - offset) / scale)
            }
            _ => rho,
        }
    }

    /// The density at `p` (medium space); zero outside the box.
    #[inline]
    pub fn sample(&self, p: Vec3) -> f32 {
        let (scale, offset) = self.base.lattice_from_medium();
        self.sample_lattice(p * scale + offset)
    }

    /// Per-block maxima bounding [`RefinedGrid::sample`] everywhere.
    pub fn majorant(&self) -> &MajorantGrid {
        &self.majorant
    }

    /// An upper bound of the density anywhere (the largest coefficient times the
    /// noise's largest factor).
    pub fn max_value(&self) -> f32 {
        self.max_value
    }

    /// Bytes held: the base grid, the coefficients and the majorant.
    pub fn memory_bytes(&self) -> usize {
        self.base.memory_bytes()
            + self.coefficients.as_ref().map_or(0, |c| c.data.len() * 4)
            + self.majorant.memory_bytes()
    }

    /// The same refinement over the box `bounds` (see [`DensityGrid::with_bounds`]).
    pub(super) fn with_bounds(mut self, bounds: Bounds3) -> Result<Self, GridError> {
        self.base = self.base.with_bounds(bounds)?;
        self.majorant.rebound(bounds);
        Ok(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{DenseGrid, SparseGrid};
    use crate::rng;
    use rand::Rng as _;

    fn unit() -> Bounds3 {
        Bounds3::new(Vec3::ZERO, Vec3::ONE)
    }

    /// A cubic in each coordinate with mixed terms, positive on the unit box.
    fn cubic(p: Vec3) -> f32 {
        let (x, y, z) = (p.x, p.y, p.z);
        2.0 + x * x * x - 0.5 * y * y * z + 0.8 * x * y * z + 0.3 * z * z * z - 0.2 * y
    }

    #[test]
    fn the_prefilter_interpolates_the_voxel_values() {
        let g: DensityGrid =
            DenseGrid::from_fn([9, 7, 5], unit(), |p| (7.0 * p.x).sin() + p.y * p.z + 1.5)
                .unwrap()
                .into();
        let r = RefinedGrid::new(g.clone(), Reconstruction::Tricubic, None).unwrap();
        for (x, y, z) in [(0, 0, 0), (4, 3, 2), (8, 6, 4), (1, 5, 3)] {
            let c =
                g.bounds().min + g.voxel_size() * (Vec3::new(x as f32, y as f32, z as f32) + 0.5);
            let (a, b) = (r.sample(c), g.value(x, y, z));
            assert!(
                (a - b).abs() < 2e-5,
                "voxel ({x}, {y}, {z}): {a} against {b}"
            );
        }
    }

    /// A cubic polynomial is reproduced exactly away from the boundary: the mirror
    /// extension there is not the cubic, and its error decays by |z| = 0.268 a voxel
    /// (at 8 voxels, 3e-5 of the boundary's misfit), so points 8 voxels in are compared.
    /// Trilinear is shown off by its second derivative (about h^2 / 8 f'').
    #[test]
    fn tricubic_reproduces_a_cubic_exactly_and_trilinear_does_not() {
        let n = 32;
        let g: DensityGrid = DenseGrid::from_fn([n, n, n], unit(), cubic).unwrap().into();
        let r = RefinedGrid::new(g.clone(), Reconstruction::Tricubic, None).unwrap();
        let mut rng = rng::stream(3, &[1]);
        let (mut cubic_err, mut linear_err) = (0.0f32, 0.0f32);
        for _ in 0..2000 {
            let lo = 8.0 / n as f32;
            let p = Vec3::new(rng.gen(), rng.gen(), rng.gen()) * (1.0 - 2.0 * lo) + lo;
            cubic_err = cubic_err.max((r.sample(p) - cubic(p)).abs());
            linear_err = linear_err.max((g.sample(p) - cubic(p)).abs());
        }
        // f32 arithmetic on values near 2-3: a few ulps
        assert!(cubic_err < 2e-5, "tricubic: {cubic_err}");
        assert!(linear_err > 1e-4, "trilinear: {linear_err}");
    }

    /// The approximating B-spline passes linear fields through unchanged and keeps
    /// within the range of the values it weights (here a 0/3 ball: within [0, 3]).
    #[test]
    fn bspline_smoothing_keeps_linear_fields_and_the_value_range() {
        let linear = |p: Vec3| 1.0 + p.x - 0.5 * p.y + 0.25 * p.z;
        let g: DensityGrid = DenseGrid::from_fn([16, 16, 16], unit(), linear)
            .unwrap()
            .into();
        let r = RefinedGrid::new(g, Reconstruction::BSpline, None).unwrap();
        assert_eq!(r.reconstruction(), Reconstruction::BSpline);
        let ball = |p: Vec3| if (p - 0.5).length() < 0.3 { 3.0 } else { 0.0 };
        let b: DensityGrid = DenseGrid::from_fn([16, 16, 16], unit(), ball)
            .unwrap()
            .into();
        let rb = RefinedGrid::new(b, Reconstruction::BSpline, None).unwrap();
        let mut rng = rng::stream(2, &[8]);
        for _ in 0..2000 {
            // Two voxels in from the faces: the spline there weights no mirrored value
            let p = Vec3::new(rng.gen(), rng.gen(), rng.gen()) * (12.0 / 16.0) + 2.0 / 16.0;
            assert!((r.sample(p) - linear(p)).abs() < 1e-5, "at {p}");
            let v = rb.sample(p);
            assert!((0.0..=3.0 * (1.0 + 1e-6)).contains(&v), "at {p}: {v}");
        }
    }

    /// The majorant bounds the refined field at every point tried, also beside a sharp
    /// edge (a ball with a hard surface, where the cubic rings and coefficients go
    /// negative), with and without noise.
    #[test]
    fn the_majorant_bounds_the_refined_field() {
        let ball = |p: Vec3| if (p - 0.5).length() < 0.3 { 3.0 } else { 0.0 };
        let dense = DenseGrid::from_fn([24, 20, 16], unit(), ball).unwrap();
        let sparse = SparseGrid::from_dense(&dense).unwrap();
        let detail = DetailNoise::new(1.5, 0.05, 5, 7).unwrap();
        for base in [DensityGrid::from(dense), DensityGrid::from(sparse)] {
            for (recon, detail) in [
                (Reconstruction::Tricubic, None),
                (Reconstruction::BSpline, None),
                (Reconstruction::Tricubic, Some(detail)),
                (Reconstruction::Trilinear, Some(detail)),
            ] {
                let r = RefinedGrid::new(base.clone(), recon, detail).unwrap();
                let m = r.majorant();
                let md = m.dims();
                let mut rng = rng::stream(5, &[2]);
                let mut below = 0usize;
                for _ in 0..40_000 {
                    let p = Vec3::new(rng.gen(), rng.gen(), rng.gen());
                    // Blocks of 8 voxels from the box's lower corner
                    let b = (p / (base.voxel_size() * 8.0)).as_uvec3();
                    let (bx, by, bz) = (
                        (b.x as usize).min(md[0] - 1),
                        (b.y as usize).min(md[1] - 1),
                        (b.z as usize).min(md[2] - 1),
                    );
                    let v = r.sample(p);
                    assert!(v >= 0.0);
                    assert!(
                        v <= m.block_max(bx, by, bz),
                        "{recon:?} {detail:?} at {p}: {v}"
                    );
                    assert!(v <= r.max_value());
                    below += usize::from(v > 0.0 && v < 3.0);
                }
                // Something was refined: values between the ball's 0 and 3
                assert!(below > 100, "{recon:?} {detail:?}: {below}");
            }
        }
    }

    /// Where a cell's farthest sample has the largest coefficient (here coefficients
    /// 1 up to voxel 8 and 10 from voxel 9, the voxel values made from them), the
    /// field in block 0's last half voxel is `1 + 9 w3` over the coefficients of the
    /// trilinear one-voxel apron: the majorant needs the two-voxel apron.
    #[test]
    fn the_tricubic_majorant_reaches_two_voxels_out() {
        let n = 16;
        let c = |k: i64| if mirror(k, n) <= 8 { 1.0f32 } else { 10.0 };
        let data: Vec<f32> = (0..n as i64)
            .map(|k| (c(k - 1) + 4.0 * c(k) + c(k + 1)) / 6.0)
            .collect();
        let g: DensityGrid = DenseGrid::new([n, 1, 1], data, unit()).unwrap().into();
        let r = RefinedGrid::new(g, Reconstruction::Tricubic, None).unwrap();
        let m = r.majorant();
        let cell = 8.0 / n as f32;
        let mut rng = rng::stream(4, &[6]);
        let mut over_one = 0;
        for _ in 0..20_000 {
            let p = Vec3::new(rng.gen(), rng.gen(), rng.gen());
            let bx = ((p.x / cell) as usize).min(1);
            let v = r.sample(p);
            assert!(
                v <= m.block_max(bx, 0, 0),
                "at {p}: {v} over {}",
                m.block_max(bx, 0, 0)
            );
            over_one += usize::from(bx == 0 && v > 1.001);
        }
        assert!(over_one > 100, "{over_one}");
    }

    /// The noise changes the density by its factor's range and keeps its mean: over a
    /// constant density the factor's mean is 1 within its sampling error.
    #[test]
    fn detail_noise_modulates_around_the_density() {
        let g: DensityGrid = DenseGrid::constant(2.0, unit()).unwrap().into();
        let d = DetailNoise::new(0.8, 0.1, 4, 1).unwrap();
        let r = RefinedGrid::new(g, Reconstruction::Trilinear, Some(d)).unwrap();
        let mut rng = rng::stream(9, &[3]);
        let n = 20_000;
        let (mut sum, mut lo, mut hi) = (0.0f64, f32::MAX, 0.0f32);
        for _ in 0..n {
            let v = r.sample(Vec3::new(rng.gen(), rng.gen(), rng.gen()));
            sum += v as f64;
            lo = lo.min(v);
            hi = hi.max(v);
        }
        let mean = sum / n as f64;
        // Perlin fBm has mean 0; its samples are correlated over 0.1, so the unit box
        // holds about 1000 independent features: sd of the mean about 2 x 0.8 x 0.3 /
        // sqrt(1000) = 0.015
        assert!((mean - 2.0).abs() < 0.06, "mean {mean}");
        assert!(
            lo < 1.6 && hi > 2.4 && lo >= 0.4 && hi <= 3.6,
            "range {lo} to {hi}"
        );
    }

    #[test]
    fn bad_detail_parameters_are_named() {
        let e = |r: Result<DetailNoise, GridError>| r.unwrap_err().to_string();
        assert!(e(DetailNoise::new(0.0, 0.1, 4, 0)).starts_with("amplitude = 0"));
        assert!(e(DetailNoise::new(0.5, -1.0, 4, 0)).starts_with("size = -1"));
        assert!(e(DetailNoise::new(0.5, 0.1, 9, 0)).starts_with("octaves = 9"));
        assert!(e(DetailNoise::new(f32::NAN, 0.1, 4, 0)).starts_with("amplitude = NaN"));
    }

    #[test]
    fn mirror_reflects_about_the_end_samples() {
        let got: Vec<usize> = (-3..8).map(|i| mirror(i, 4)).collect();
        assert_eq!(got, vec![3, 2, 1, 0, 1, 2, 3, 2, 1, 0, 1]);
        assert_eq!(mirror(-5, 1), 0);
    }
}
