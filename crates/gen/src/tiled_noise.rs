//! 1/f noise synthesised tile by tile, for grids too large for one FFT (docs/THEORY.md
//! §8.1). The noise is a sum of octaves of cubic B-spline value noise:
//!
//! ```text
//! n(x) = sum_l a_l V_l(x),   V_l(x) = sum_i xi_l(i) B((x - o_l) / s_l - i),   a_l = s_l^((beta - 3) / 2)
//! ```
//!
//! with lattice spacing `s_l = 2^l` voxels from 1 up to the grid's longest side, `B` the
//! tensor cubic B-spline, `xi_l(i)` uniform in [-1, 1] hashed from the seed, the octave
//! and the lattice point, and `o_l` a hashed offset per octave. Octave `l` carries power
//! `a_l^2 s_l^3 |B^(k s_l)|^2 = s_l^beta |B^(k s_l)|^2`, a low-pass of width `1 / s_l`,
//! so the sum's power spectrum falls as `|k|^(-beta)` between `1 / s_max` and the
//! voxel frequency, as the FFT synthesis's does (with a log-periodic ripple). Any voxel
//! is a function of its coordinates alone: tiles are synthesised independently, in
//! parallel, and the result does not depend on the thread count.
//!
//! The noise is shifted and scaled to zero mean and unit variance over the box, the
//! moments estimated on a lattice of [`MOMENT_SAMPLES`]^3 voxels spread over it, then
//! shaped as [`crate::cloud`] shapes the FFT noise. Only the 8^3 bricks with a non-zero
//! voxel are kept: memory follows the cloud, not the box. A tile of 32^3 voxels costs
//! about 60 multiply-adds a voxel over the 12 octaves of a 2048^3 box.

use crate::noise::{CloudParams, GenError};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Voxels along each side of a brick, the unit kept or left out.
pub const BRICK: usize = 8;
/// Voxels along each side of a synthesis tile.
const TILE: usize = 32;
/// Lattice points per axis of the moment estimate.
pub const MOMENT_SAMPLES: usize = 64;

/// A brick of the tiled cloud: its first voxel and its `BRICK^3` values, x fastest
/// (`values[(z * BRICK + y) * BRICK + x]`), before [`TiledCloud::scale`].
pub type BrickValues = [f32; BRICK * BRICK * BRICK];

/// The non-empty bricks of a tiled cloud, in tile order then brick order (z, y, x
/// slowest to fastest); multiply their values by `scale` for the cloud's densities.
#[derive(Debug)]
pub struct TiledCloud<T> {
    /// The caller's bricks, made by its `brick` function.
    pub bricks: Vec<T>,
    /// The factor that gives the densities: `gain / max` with `normalize`, else `gain`.
    pub scale: f32,
    /// The largest value before `scale`.
    pub max: f32,
    /// Non-zero voxels.
    pub nonzero: u64,
}

/// The octaves of the noise: spacing, offset and amplitude of each.
#[derive(Clone, Debug)]
struct Octaves {
    seed: u64,
    /// `(s_l, o_l, a_l)`.
    levels: Vec<(f32, f32, f32)>,
    mean: f32,
    inv_std: f32,
}

/// A well-mixed 64-bit hash (splitmix64's finaliser).
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Uniform in [-1, 1): the lattice value of octave `level` at `i`.
fn lattice_value(seed: u64, level: usize, i: [i64; 3]) -> f32 {
    let mut h = mix(seed ^ (level as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
    for c in i {
        h = mix(h ^ (c as u64).wrapping_mul(0xd1b5_4a32_d192_ed03));
    }
    (h >> 40) as f32 * (2.0 / (1u64 << 24) as f32) - 1.0
}

/// The cubic B-spline weights of the four lattice points about fraction `t` in [0, 1).
fn bspline(t: f32) -> [f32; 4] {
    let t2 = t * t;
    let t3 = t2 * t;
    let u = 1.0 - t;
    [
        u * u * u / 6.0,
        (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0,
        (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0,
        t3 / 6.0,
    ]
}

/// Lattice base and weights along one axis: voxel `x` of octave spacing `s`, offset `o`.
fn axis(x: usize, s: f32, o: f32) -> (i64, [f32; 4]) {
    let u = (x as f32 + 0.5 - o) / s;
    let f = u.floor();
    (f as i64 - 1, bspline(u - f))
}

impl Octaves {
    fn new(dims: [usize; 3], beta: f32, seed: u64) -> Self {
        let longest = dims.iter().copied().max().unwrap_or(1).max(1);
        let mut levels = Vec::new();
        let mut l = 0usize;
        loop {
            let s = (1u64 << l) as f32;
            let o = s * (mix(seed ^ 0x5851_f42d_4c95_7f2d ^ l as u64) >> 40) as f32
                / (1u64 << 24) as f32;
            levels.push((s, o, s.powf((beta - 3.0) / 2.0)));
            if s >= longest as f32 {
                break;
            }
            l += 1;
        }
        let mut o = Self {
            seed,
            levels,
            mean: 0.0,
            inv_std: 1.0,
        };
        o.estimate_moments(dims);
        o
    }

    /// The raw noise at one voxel (the reference the tiles must reproduce).
    fn raw_at(&self, v: [usize; 3]) -> f32 {
        let mut sum = 0.0f32;
        for (l, &(s, o, a)) in self.levels.iter().enumerate() {
            let ax = v.map(|c| axis(c, s, o));
            let mut acc = 0.0f32;
            for (k, wz) in ax[2].1.iter().enumerate() {
                for (j, wy) in ax[1].1.iter().enumerate() {
                    for (i, wx) in ax[0].1.iter().enumerate() {
                        let p = [ax[0].0 + i as i64, ax[1].0 + j as i64, ax[2].0 + k as i64];
                        acc += wx * wy * wz * lattice_value(self.seed, l, p);
                    }
                }
            }
            sum += a * acc;
        }
        sum
    }

    /// Mean and standard deviation over a lattice of voxels spread over the box.
    fn estimate_moments(&mut self, dims: [usize; 3]) {
        let pick = |a: usize, i: usize| {
            let n = MOMENT_SAMPLES.min(dims[a]);
            (i < n).then(|| ((2 * i + 1) * dims[a]) / (2 * n))
        };
        let axes = [0, 1, 2].map(|a| {
            (0..MOMENT_SAMPLES)
                .filter_map(|i| pick(a, i))
                .collect::<Vec<_>>()
        });
        let mut samples = Vec::new();
        for &z in &axes[2] {
            for &y in &axes[1] {
                samples.extend(axes[0].iter().map(|&x| [x, y, z]));
            }
        }
        let (sum, sum2) = samples
            .par_iter()
            .map(|&v| {
                let n = self.raw_at(v) as f64;
                (n, n * n)
            })
            .reduce(|| (0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
        let n = samples.len() as f64;
        let mean = sum / n;
        let var = (sum2 / n - mean * mean).max(0.0);
        self.mean = mean as f32;
        self.inv_std = if var > 0.0 {
            (1.0 / var.sqrt()) as f32
        } else {
            0.0
        };
    }

    /// Adds the raw noise of the box `lo .. lo + n` (x fastest) to `out`.
    fn add_tile(&self, lo: [usize; 3], n: [usize; 3], out: &mut [f32], scratch: &mut Scratch) {
        for (l, &(s, o, a)) in self.levels.iter().enumerate() {
            let axes: [Vec<(i64, [f32; 4])>; 3] =
                [0, 1, 2].map(|d| (0..n[d]).map(|i| axis(lo[d] + i, s, o)).collect());
            let base = [0, 1, 2].map(|d| axes[d][0].0);
            let count = [0, 1, 2].map(|d| (axes[d][n[d] - 1].0 - base[d]) as usize + 4);
            // The lattice values the tile needs
            let c = &mut scratch.lattice;
            c.clear();
            for k in 0..count[2] {
                for j in 0..count[1] {
                    for i in 0..count[0] {
                        let p = [base[0] + i as i64, base[1] + j as i64, base[2] + k as i64];
                        c.push(lattice_value(self.seed, l, p));
                    }
                }
            }
            // Along x: (count z, count y, n x)
            let ax = &mut scratch.along_x;
            ax.clear();
            ax.resize(count[2] * count[1] * n[0], 0.0);
            for (row, dst) in ax.chunks_exact_mut(n[0]).enumerate() {
                let src = &c[row * count[0]..(row + 1) * count[0]];
                for (x, d) in dst.iter_mut().enumerate() {
                    let (b, w) = axes[0][x];
                    let i = (b - base[0]) as usize;
                    *d = w[0] * src[i] + w[1] * src[i + 1] + w[2] * src[i + 2] + w[3] * src[i + 3];
                }
            }
            // Along y: (count z, n y, n x)
            let ay = &mut scratch.along_y;
            ay.clear();
            ay.resize(count[2] * n[1] * n[0], 0.0);
            for k in 0..count[2] {
                for y in 0..n[1] {
                    let (b, w) = axes[1][y];
                    let j = (b - base[1]) as usize;
                    let dst = &mut ay[(k * n[1] + y) * n[0]..(k * n[1] + y + 1) * n[0]];
                    for (t, wt) in w.iter().enumerate() {
                        let src = &ax[(k * count[1] + j + t) * n[0]..][..n[0]];
                        dst.iter_mut().zip(src).for_each(|(d, s)| *d += wt * s);
                    }
                }
            }
            // Along z, scaled by the octave's amplitude, into the tile
            for z in 0..n[2] {
                let (b, w) = axes[2][z];
                let k = (b - base[2]) as usize;
                let plane = n[1] * n[0];
                let dst = &mut out[z * plane..(z + 1) * plane];
                for (t, wt) in w.iter().enumerate() {
                    let src = &ay[(k + t) * plane..][..plane];
                    let wa = a * wt;
                    dst.iter_mut().zip(src).for_each(|(d, s)| *d += wa * s);
                }
            }
        }
    }
}

/// Buffers a thread reuses from tile to tile.
#[derive(Default)]
struct Scratch {
    lattice: Vec<f32>,
    along_x: Vec<f32>,
    along_y: Vec<f32>,
    tile: Vec<f32>,
}

/// The cloud of `p` synthesised tile by tile (see the module docs): each non-empty
/// brick, its first voxel and values before scaling, handed to `brick`, whose results
/// are returned in a deterministic order with the scale to apply. More than
/// `max_bricks` non-empty bricks is an error (on `dims`), raised as soon as it is seen.
pub fn cloud_tiled<T: Send>(
    p: &CloudParams,
    max_bricks: usize,
    brick: impl Fn([usize; 3], &BrickValues) -> T + Sync,
) -> Result<TiledCloud<T>, GenError> {
    p.validate()?;
    voltrace_core::grid::check_voxel_count(p.dims)?;
    if !(p.beta.is_finite() && (0.0..=8.0).contains(&p.beta)) {
        return Err(GenError::Param {
            key: "beta",
            message: format!("{}: must lie in [0, 8]", p.beta),
        });
    }
    let octaves = Octaves::new(p.dims, p.beta, p.seed);
    let tiles = p.dims.map(|d| d.div_ceil(TILE));
    let kept_so_far = AtomicUsize::new(0);
    let per_tile: Option<Vec<(Vec<T>, f32, u64)>> = (0..tiles[0] * tiles[1] * tiles[2])
        .into_par_iter()
        .map_init(Scratch::default, |scratch, t| {
            if kept_so_far.load(Ordering::Relaxed) > max_bricks {
                return None;
            }
            let ti = [
                t % tiles[0],
                (t / tiles[0]) % tiles[1],
                t / (tiles[0] * tiles[1]),
            ];
            let lo = ti.map(|i| i * TILE);
            let n = [0, 1, 2].map(|a| TILE.min(p.dims[a] - lo[a]));
            let mut tile = std::mem::take(&mut scratch.tile);
            tile.clear();
            tile.resize(n[0] * n[1] * n[2], 0.0);
            octaves.add_tile(lo, n, &mut tile, scratch);
            let (mut max, mut nonzero) = (0.0f32, 0u64);
            let mut kept = Vec::new();
            let bricks = n.map(|v| v.div_ceil(BRICK));
            let mut values = [0.0f32; BRICK * BRICK * BRICK];
            for bz in 0..bricks[2] {
                for by in 0..bricks[1] {
                    for bx in 0..bricks[0] {
                        let b0 = [bx * BRICK, by * BRICK, bz * BRICK];
                        let mut any = false;
                        values.fill(0.0);
                        for z in b0[2]..(b0[2] + BRICK).min(n[2]) {
                            for y in b0[1]..(b0[1] + BRICK).min(n[1]) {
                                for x in b0[0]..(b0[0] + BRICK).min(n[0]) {
                                    let raw = tile[(z * n[1] + y) * n[0] + x];
                                    let unit = (raw - octaves.mean) * octaves.inv_std;
                                    let v = [lo[0] + x, lo[1] + y, lo[2] + z];
                                    let d = p.shape(v, unit);
                                    if d > 0.0 {
                                        any = true;
                                        nonzero += 1;
                                        max = max.max(d);
                                    }
                                    values[((z - b0[2]) * BRICK + y - b0[1]) * BRICK + x - b0[0]] =
                                        d;
                                }
                            }
                        }
                        if any {
                            kept.push(brick(
                                [lo[0] + b0[0], lo[1] + b0[1], lo[2] + b0[2]],
                                &values,
                            ));
                        }
                    }
                }
            }
            scratch.tile = tile;
            kept_so_far.fetch_add(kept.len(), Ordering::Relaxed);
            Some((kept, max, nonzero))
        })
        .collect();
    let too_many = || GenError::Param {
        key: "dims",
        message: format!(
            "{:?}: the cloud holds more than {max_bricks} non-empty {BRICK}^3 bricks, the most \
             the memory budget allows",
            p.dims
        ),
    };
    let per_tile = per_tile.ok_or_else(too_many)?;
    if per_tile.iter().map(|t| t.0.len()).sum::<usize>() > max_bricks {
        return Err(too_many());
    }
    let max = per_tile.iter().map(|t| t.1).fold(0.0f32, f32::max);
    let nonzero = per_tile.iter().map(|t| t.2).sum();
    let total = per_tile.iter().map(|t| t.0.len()).sum();
    let mut bricks = Vec::new();
    bricks
        .try_reserve_exact(total)
        .map_err(|_| voltrace_core::GridError::OutOfMemory {
            bytes: (total * std::mem::size_of::<T>()) as u64,
        })?;
    for (kept, ..) in per_tile {
        bricks.extend(kept);
    }
    Ok(TiledCloud {
        bricks,
        scale: p.scale(max),
        max,
        nonzero,
    })
}

/// The cloud of `p` synthesised tile by tile, as a dense grid (x fastest), for
/// comparisons and small grids.
pub fn cloud_tiled_dense(p: &CloudParams) -> Result<Vec<f32>, GenError> {
    let c = cloud_tiled(p, usize::MAX, |origin, values| (origin, *values))?;
    let [nx, ny, nz] = p.dims;
    let mut out = vec![0.0f32; nx * ny * nz];
    for (o, values) in &c.bricks {
        for z in 0..BRICK.min(nz - o[2]) {
            for y in 0..BRICK.min(ny - o[1]) {
                for x in 0..BRICK.min(nx - o[0]) {
                    out[((o[2] + z) * ny + o[1] + y) * nx + o[0] + x] =
                        values[(z * BRICK + y) * BRICK + x] * c.scale;
                }
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::noise::Envelope;

    fn raw_noise(dims: [usize; 3], beta: f32, seed: u64) -> Vec<f32> {
        // Noise alone: no envelope, no threshold, no clamp (shifted to stay positive)
        let p = CloudParams {
            dims,
            beta,
            seed,
            envelope: Envelope::None,
            noise_weight: 1.0,
            threshold: -100.0,
            normalize: false,
            edge_fade: 0.0,
            ..CloudParams::default()
        };
        cloud_tiled_dense(&p)
            .unwrap()
            .into_iter()
            .map(|v| v - 100.0)
            .collect()
    }

    #[test]
    fn tiles_reproduce_the_pointwise_sum() {
        let o = Octaves::new([40, 37, 9], 3.4, 5);
        let (lo, n) = ([32, 0, 0], [8, 37, 9]);
        let mut tile = vec![0.0; n[0] * n[1] * n[2]];
        o.add_tile(lo, n, &mut tile, &mut Scratch::default());
        for (z, y, x) in [(0, 0, 0), (8, 36, 7), (4, 17, 3), (1, 31, 5)] {
            let want = o.raw_at([lo[0] + x, lo[1] + y, lo[2] + z]);
            let got = tile[(z * n[1] + y) * n[0] + x];
            assert!(
                (got - want).abs() < 1e-5 * (1.0 + want.abs()),
                "{got} {want}"
            );
        }
    }

    #[test]
    fn zero_mean_unit_variance_and_deterministic() {
        let a = raw_noise([64, 48, 40], 3.0, 1);
        let b = raw_noise([64, 48, 40], 3.0, 1);
        let c = raw_noise([64, 48, 40], 3.0, 2);
        assert_eq!(a, b);
        assert_ne!(a, c);
        let n = a.len() as f64;
        let mean = a.iter().map(|&v| v as f64).sum::<f64>() / n;
        let var = a.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n;
        // The moments come from 64^3 of the 122,880 voxels (all of x, 48 of y, 40 of z
        // here): the whole box's agree to float rounding
        assert!(
            mean.abs() < 1e-4 && (var - 1.0).abs() < 1e-3,
            "{mean} {var}"
        );
        // Across thread counts
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        assert_eq!(pool.install(|| raw_noise([64, 48, 40], 3.0, 1)), a);
    }

    #[test]
    fn measured_spectral_slope_matches_beta() {
        let dims = [64, 64, 64];
        for beta in [2.0f32, 3.0, 4.0] {
            let n = raw_noise(dims, beta, 7);
            let s = crate::spectral_slope(&n, dims, 2.0 / 64.0, 0.25).unwrap().0;
            // -2.22, -3.12, -3.93 for seed 7: the B-spline's roll-off steepens the top
            // of the band a little
            assert!((s + beta as f64).abs() < 0.25, "beta {beta}: slope {s}");
        }
    }

    #[test]
    fn cloud_keeps_only_non_empty_bricks() {
        let p = CloudParams {
            dims: [64, 64, 32],
            ..CloudParams::default()
        };
        let c = cloud_tiled(&p, usize::MAX, |o, v| (o, *v)).unwrap();
        // A budget below the cloud's bricks is an error naming dims
        let e = cloud_tiled(&p, c.bricks.len() - 1, |o, _| o).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("dims: [64, 64, 32]: the cloud holds more than"),
            "{e}"
        );
        let d = cloud_tiled_dense(&p).unwrap();
        let filled = d.iter().filter(|&&v| v > 0.0).count();
        assert_eq!(filled as u64, c.nonzero);
        assert!(c.bricks.iter().all(|(_, v)| v.iter().any(|&x| x > 0.0)));
        assert!(c.bricks.len() < 64 * 64 * 32 / 512);
        let max = d.iter().copied().fold(0.0f32, f32::max);
        assert!((max - 1.0).abs() < 1e-6);
        // A blob clear of the faces, as the FFT cloud of the same recipe
        let frac = filled as f64 / d.len() as f64;
        assert!(frac > 0.05 && frac < 0.35, "filled fraction {frac}");
        assert_eq!(d[0], 0.0);
    }
}
