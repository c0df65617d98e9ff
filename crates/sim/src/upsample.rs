//! Wavelet-turbulence style upsampling of a cloud-water frame (after Kim, Thürey,
//! James & Gross 2008, "Wavelet Turbulence for Fluid Simulation", SIGGRAPH): the
//! cell-centred `q_l` of a frame resampled on a grid `factor` (2 or 4) times finer,
//! with detail at the scales the coarse grid cannot hold, driven by the energy of the
//! resolved flow.
//!
//! What it computes, for a fine cell centred at `x`:
//! 1. The grid-scale turbulent speed `s(x) = sqrt(2 e_t)`: `e_t = |U - box(U)|^2 / 2`
//!    per coarse cell, `U` the wind at the cell centres and `box` its 3 x 3 x 3 mean,
//!    so `e_t` is the kinetic energy of the coarse flow's highest band (Kim et al. §5
//!    take the energy of the coarse velocity's finest wavelet band); a uniform wind
//!    or a still one has none. `s` is interpolated trilinearly to `x`.
//! 2. A displacement `d(x) = tau s(x) sum_i 2^(-5/6 i) n_i(x)` for the octaves
//!    `i = 1 ..= log2(factor)` above the coarse Nyquist wavenumber `pi / h`: `n_i` is a
//!    divergence-free (spectral curl) noise of unit RMS per component whose
//!    wavenumbers lie in `(2^(i-1), 2^i] pi / h`, the band-limited role wavelet noise
//!    plays in Kim et al. §4, and `2^(-5/6 i)` their Kolmogorov amplitude per octave
//!    (`sqrt` of the spectral density `E(k) ~ k^(-5/3)`, their eq. 11). `tau` (s) is the
//!    time the unresolved eddies have had to move the water; `|d|` is capped at half
//!    a coarse cell (an eddy below the grid moves water at most about its own size).
//!    Kim et al. advect texture coordinates through time; this looks `q_l` up once,
//!    through the displaced position, the stateless form of the same idea.
//! 3. `g(x) = c(x - d(x))`: `c` the trilinear interpolant (walls hold the outermost
//!    samples, periodic sides wrap) of the coarse `q_l` pre-filtered so that,
//!    undisplaced, the mean of each coarse cell's `factor^3` fine cells is its `q_l`
//!    exactly (per axis the block mean of the trilinear interpolant is the stencil
//!    `[1/8, 3/4, 1/8]` for any even factor; [`prefilter`] inverts it, the way
//!    B-spline interpolation pre-filters). Plain trilinear interpolation would blur
//!    the resolved scales (a quarter of a 4-cell wave's amplitude lost in the block
//!    means). The pre-filter rings by up to 17% of a jump (the inverse stencil's
//!    ratio `3 - 2 sqrt 2`), so `g` dips below 0 just outside a cloud's edge: in each
//!    block that has negative values they become 0 and its positive values are scaled
//!    down to the block's sum (blocks without, the cloud's inside, are untouched), so
//!    `q_fine >= 0` and the block sums are kept.
//! 4. Every value is multiplied by one factor so the fine field's total is exactly
//!    `factor^3` times the coarse total (the same mean; the factor is
//!    [`Upsampled::renormalised`]: 1 without detail, within 1% of 1 with it on a
//!    simulated cloud, since a divergence-free displacement nearly keeps volume).
//!
//! The noise is one periodic tile of [`TILE`]^3 samples per octave, built from seeded
//! white noise with rustfft and looked up periodically, so results are the same for
//! any thread count and the same for every frame of a run with one seed (temporally
//! coherent, but not advected with the flow as in Kim et al.). With no turbulent
//! energy (or `tau = 0`) the result is [`interpolate`]: the pre-filtered trilinear
//! interpolation alone.

use crate::error::SimError;
use crate::field::{min_layers, velocity_at, Domain, Field, MIN_LEN};
use rand::Rng as _;
use rayon::prelude::*;
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

/// Edge of the periodic noise tile, samples (one fine cell apart at the finest octave).
pub const TILE: usize = 64;

/// The refinement factors supported.
pub const FACTORS: [usize; 2] = [2, 4];

/// The peak memory of upsampling per fine cell, bytes: the fine field (f64) and its
/// float32 copy written to disk (the noise tiles, [`tile_bytes`], come on top).
pub const UPSAMPLE_BYTES_PER_FINE_CELL: u64 = 12;

/// The coarse work fields of upsampling per coarse cell, bytes: the wind at the
/// centres, the turbulent speed and the pre-filter's three fields (f64 each).
pub const UPSAMPLE_BYTES_PER_CELL: u64 = 7 * 8;

/// The noise tiles' memory for `factor`, bytes: one tile of three f64 components per
/// octave, and the complex work arrays of building one.
pub fn tile_bytes(factor: usize) -> u64 {
    let cells = (TILE * TILE * TILE) as u64;
    let octaves = factor.max(1).ilog2() as u64;
    octaves * cells * 24 + cells * 48
}

/// How to upsample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpsampleParams {
    /// Refinement per axis: 2 or 4.
    pub factor: usize,
    /// `tau`, s: how long the unresolved eddies act (the displacement is `tau` times
    /// their speed); 0 gives plain interpolation.
    pub time: f64,
    /// Seed of the noise tiles.
    pub seed: u64,
}

/// An upsampled frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Upsampled {
    /// `q_l` on the fine grid (cell centres, `factor` times the coarse cells per
    /// axis, cell edge `h / factor`).
    pub field: Field,
    /// The factor every value was multiplied by to keep the total water.
    pub renormalised: f64,
    /// Largest displacement of a lookup, m.
    pub max_displacement: f64,
    /// Largest grid-scale turbulent speed `sqrt(2 e_t)` of the coarse flow, m/s.
    pub max_turbulent_speed: f64,
}

/// Upsamples the cell-centred `q_l` on `domain`, with the wind `u`, `v`, `w` on its
/// faces, by `params.factor` (module docs). An error names `output.upsample` for a
/// factor other than 2 or 4 and `output.upsample_time` for a negative or non-finite
/// time, or for a fine grid past the voxel limit or the memory budget
/// (`voltrace_core::limits`); fields that do not fit `domain` are a
/// [`SimError::StateShape`].
pub fn upsample(
    domain: &Domain,
    u: &Field,
    v: &Field,
    w: &Field,
    q_l: &Field,
    params: &UpsampleParams,
) -> Result<Upsampled, SimError> {
    let bad = |key: &str, message: String| SimError::Config {
        file: None,
        line: None,
        key: Some(key.to_owned()),
        message,
    };
    let factor = params.factor;
    if !FACTORS.contains(&factor) {
        return Err(bad("output.upsample", format!("{factor}: must be 2 or 4")));
    }
    if !(params.time.is_finite() && params.time >= 0.0) {
        return Err(bad(
            "output.upsample_time",
            format!("{}: must be a number >= 0 (s)", params.time),
        ));
    }
    for (name, f, face) in [
        ("u", u, Some(0)),
        ("v", v, Some(1)),
        ("w", w, Some(2)),
        ("q_l", q_l, None),
    ] {
        let expected = domain.dims(face);
        if f.dims != expected || f.data.len() != expected.iter().product::<usize>() {
            return Err(SimError::StateShape {
                field: name,
                dims: f.dims,
                expected,
            });
        }
    }

    // The fine grid fits the voxel limit and the memory budget
    let fine = domain.n.map(|n| n.saturating_mul(factor));
    let fine_cells = voltrace_core::grid::check_dims(fine)
        .map_err(|e| bad("output.upsample", e.to_string()))? as u64;
    let bytes = voltrace_core::limits::bytes_of(fine_cells, UPSAMPLE_BYTES_PER_FINE_CELL)
        .saturating_add(voltrace_core::limits::bytes_of(
            domain.cells() as u64,
            UPSAMPLE_BYTES_PER_CELL,
        ))
        .saturating_add(tile_bytes(factor));
    voltrace_core::limits::check_memory(
        || format!("{fine_cells} upsampled cells at {UPSAMPLE_BYTES_PER_FINE_CELL} bytes"),
        bytes,
    )
    .map_err(|e| bad("output.upsample", e.to_string()))?;

    // Grid-scale turbulent speed per coarse cell
    let speed = turbulent_speed(domain, u, v, w);
    let max_turbulent_speed = speed.max_abs();

    // One noise tile per octave above the coarse Nyquist wavenumber
    let octaves = factor.ilog2() as usize;
    let active = params.time > 0.0 && max_turbulent_speed > 0.0;
    let tiles: Vec<Vec<[f64; 3]>> = if active {
        (1..=octaves)
            .map(|i| curl_noise_tile(params.seed, i as u64))
            .collect()
    } else {
        Vec::new()
    };

    // The fine field: the pre-filtered q_l looked up through the displaced positions
    let coefficients = prefilter(domain, q_l);
    let h = domain.h;
    let h_fine = h / factor as f64;
    let cap = 0.5 * h;
    let slab = fine[0] * fine[1];
    let mut data = vec![0.0; slab * fine[2]];
    // One coarse layer (`factor` fine layers) a task, so its blocks can be fixed
    let layer_max: Vec<f64> = data
        .par_chunks_mut(slab * factor)
        .with_min_len(min_layers(slab * factor))
        .enumerate()
        .map(|(kc, layers)| {
            let mut max_d = 0.0f64;
            for (l, layer) in layers.chunks_mut(slab).enumerate() {
                let kk = kc * factor + l;
                for jj in 0..fine[1] {
                    for ii in 0..fine[0] {
                        let x = [
                            (ii as f64 + 0.5) * h_fine,
                            (jj as f64 + 0.5) * h_fine,
                            (kk as f64 + 0.5) * h_fine,
                        ];
                        let mut d = [0.0; 3];
                        if active {
                            let s = speed.sample(domain, x);
                            if s > 0.0 {
                                // Octave i's tile: one sample per 2^(octaves - i) fine cells
                                for (o, tile) in tiles.iter().enumerate() {
                                    let i = o + 1;
                                    let spacing = h_fine * (1usize << (octaves - i)) as f64;
                                    let n = sample_tile(tile, x.map(|c| c / spacing));
                                    let a = params.time * s * (-5.0 / 6.0 * i as f64).exp2();
                                    for c in 0..3 {
                                        d[c] += a * n[c];
                                    }
                                }
                                let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                                if len > cap {
                                    d = d.map(|c| c * cap / len);
                                }
                                max_d = max_d.max(len.min(cap));
                            }
                        }
                        layer[jj * fine[0] + ii] =
                            coefficients.sample(domain, [x[0] - d[0], x[1] - d[1], x[2] - d[2]]);
                    }
                }
            }
            clip_negatives_by_block(layers, fine, factor);
            max_d
        })
        .collect();
    let max_displacement = layer_max.into_iter().fold(0.0, f64::max);

    // Keep the total water: factor^3 fine cells per coarse cell
    let mut field = Field {
        dims: fine,
        face: None,
        data,
    };
    let target = q_l.sum() * (factor * factor * factor) as f64;
    let total = field.sum();
    let renormalised = if total > 0.0 { target / total } else { 1.0 };
    if renormalised != 1.0 {
        field
            .data
            .par_iter_mut()
            .with_min_len(MIN_LEN)
            .for_each(|q| *q *= renormalised);
    }
    Ok(Upsampled {
        field,
        renormalised,
        max_displacement,
        max_turbulent_speed,
    })
}

/// Makes the `factor`^3 blocks of one coarse layer of the fine field (`layers`, of
/// `fine` dims) non-negative with the block's sum kept: in a block with negative
/// values those become 0 and the positive ones are scaled down to the block's sum (0
/// for a block whose sum is not positive). Blocks without negative values, the
/// cloud's inside, are left as they are.
fn clip_negatives_by_block(layers: &mut [f64], fine: [usize; 3], factor: usize) {
    let [nx, ny, _] = fine;
    for jc in 0..ny / factor {
        for ic in 0..nx / factor {
            let block = |l: usize, b: usize| {
                let (jj, ii) = (jc * factor + b / factor, ic * factor + b % factor);
                (l * ny + jj) * nx + ii
            };
            let cells = factor * factor;
            let (mut sum, mut positive) = (0.0, 0.0);
            for l in 0..factor {
                for b in 0..cells {
                    let q = layers[block(l, b)];
                    sum += q;
                    positive += q.max(0.0);
                }
            }
            if positive == sum {
                continue;
            }
            let scale = if sum > 0.0 { sum / positive } else { 0.0 };
            for l in 0..factor {
                for b in 0..cells {
                    let q = &mut layers[block(l, b)];
                    *q = q.max(0.0) * scale;
                }
            }
        }
    }
}

/// The pre-filtered trilinear interpolation of `q_l` on `domain`, `factor` (2 or 4)
/// times finer, kept `>= 0` and renormalised to the same total: [`upsample`] without
/// detail.
pub fn interpolate(domain: &Domain, q_l: &Field, factor: usize) -> Result<Field, SimError> {
    let still: [Field; 3] = std::array::from_fn(|a| Field::zeros(domain, Some(a)));
    let params = UpsampleParams {
        factor,
        time: 0.0,
        seed: 0,
    };
    Ok(upsample(domain, &still[0], &still[1], &still[2], q_l, &params)?.field)
}

/// The coefficients `c` whose trilinear interpolant has block means `q_l` at any even
/// factor: per axis `q = c + (c_left - 2 c + c_right) / 8` solved for `c` (walls hold
/// the outermost cell as a neighbour, periodic sides wrap) by [`PREFILTER_SWEEPS`]
/// Jacobi sweeps (each shrinks the error at least 3 times), one axis after another.
pub fn prefilter(domain: &Domain, q_l: &Field) -> Field {
    let n = domain.n;
    let mut c = q_l.clone();
    for axis in 0..3 {
        let stride = [1, n[0], n[0] * n[1]][axis];
        let len = n[axis];
        let periodic = domain.periodic_axis(axis);
        let rhs = c.clone();
        let mut next = c.clone();
        for _ in 0..PREFILTER_SWEEPS {
            let last = &c;
            next.fill_fn(|i, j, k| {
                let at = [i, j, k][axis];
                let idx = last.idx(i, j, k);
                let (left, right) = match (at, periodic) {
                    (0, true) => (idx + (len - 1) * stride, idx + stride),
                    (0, false) => (idx, idx + stride),
                    (a, true) if a + 1 == len => (idx - stride, idx - (len - 1) * stride),
                    (a, false) if a + 1 == len => (idx - stride, idx),
                    _ => (idx - stride, idx + stride),
                };
                (rhs.data[idx] - (last.data[left] + last.data[right]) / 8.0) * (4.0 / 3.0)
            });
            std::mem::swap(&mut c, &mut next);
        }
    }
    c
}

/// Jacobi sweeps of [`prefilter`] per axis: the error falls at least `3^-40`.
pub const PREFILTER_SWEEPS: usize = 40;

/// `sqrt(2 e_t)` per coarse cell: the speed of the wind at the centres relative to its
/// 3 x 3 x 3 mean (walls hold the outermost cells, periodic sides wrap), m/s.
fn turbulent_speed(domain: &Domain, u: &Field, v: &Field, w: &Field) -> Field {
    let centred: [Field; 3] = std::array::from_fn(|c| {
        Field::from_fn(domain, None, |i, j, k| {
            let p = [i, j, k].map(|c| (c as f64 + 0.5) * domain.h);
            velocity_at(domain, u, v, w, p)[c]
        })
    });
    let n = domain.n;
    let neighbour = |i: usize, d: isize, a: usize| -> usize {
        let m = n[a] as isize;
        let t = i as isize + d;
        if domain.periodic_axis(a) {
            t.rem_euclid(m) as usize
        } else {
            t.clamp(0, m - 1) as usize
        }
    };
    Field::from_fn(domain, None, |i, j, k| {
        let mut e2 = 0.0;
        for f in &centred {
            let mut mean = 0.0;
            for dk in -1..=1 {
                let kk = neighbour(k, dk, 2);
                for dj in -1..=1 {
                    let jj = neighbour(j, dj, 1);
                    for di in -1..=1 {
                        mean += f.get(neighbour(i, di, 0), jj, kk);
                    }
                }
            }
            let r = f.get(i, j, k) - mean / 27.0;
            e2 += r * r;
        }
        e2.sqrt()
    })
}

/// A periodic [`TILE`]^3 divergence-free noise: the spectral curl of three seeded
/// white noises kept to wavenumbers `(TILE / 4, TILE / 2]` (radially, in cycles per
/// tile: the octave below the tile's Nyquist), scaled to unit RMS per component.
/// Built in order on one thread (the same for any thread count).
fn curl_noise_tile(seed: u64, octave: u64) -> Vec<[f64; 3]> {
    const TAG: u64 = 0x7761_7665; // "wave"
    let t = TILE;
    let cells = t * t * t;
    // Fourier transform of each potential component's white noise
    let mut planner = FftPlanner::<f64>::new();
    let potential: Vec<Vec<Complex<f64>>> = (0..3u64)
        .map(|c| {
            let mut rng = voltrace_core::rng::stream(seed, &[TAG, octave, c]);
            let mut a: Vec<Complex<f64>> = (0..cells)
                .map(|_| Complex::new(2.0 * rng.gen::<f64>() - 1.0, 0.0))
                .collect();
            fft3(&mut planner, &mut a, t, false);
            a
        })
        .collect();
    // Band-pass and curl: D = i kappa x psi
    let wave = |m: usize| -> f64 {
        if m <= t / 2 {
            m as f64
        } else {
            m as f64 - t as f64
        }
    };
    let (lo, hi) = ((t / 4) as f64, (t / 2) as f64);
    let mut curl: [Vec<Complex<f64>>; 3] = std::array::from_fn(|_| vec![Complex::default(); cells]);
    for kz in 0..t {
        for ky in 0..t {
            for kx in 0..t {
                let kappa = [wave(kx), wave(ky), wave(kz)];
                let r = (kappa[0] * kappa[0] + kappa[1] * kappa[1] + kappa[2] * kappa[2]).sqrt();
                if r <= lo || r > hi {
                    continue;
                }
                let idx = (kz * t + ky) * t + kx;
                let p = [potential[0][idx], potential[1][idx], potential[2][idx]];
                let i = Complex::new(0.0, 1.0);
                curl[0][idx] = i * (p[2] * kappa[1] - p[1] * kappa[2]);
                curl[1][idx] = i * (p[0] * kappa[2] - p[2] * kappa[0]);
                curl[2][idx] = i * (p[1] * kappa[0] - p[0] * kappa[1]);
            }
        }
    }
    for a in &mut curl {
        fft3(&mut planner, a, t, true);
    }
    // Real parts (the band is symmetric, so the imaginary parts are round-off), unit RMS
    let mut tile: Vec<[f64; 3]> = (0..cells)
        .map(|idx| [curl[0][idx].re, curl[1][idx].re, curl[2][idx].re])
        .collect();
    let power: f64 = tile
        .iter()
        .map(|d| d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        .sum::<f64>()
        / (3 * cells) as f64;
    let scale = if power > 0.0 { 1.0 / power.sqrt() } else { 0.0 };
    for d in &mut tile {
        *d = d.map(|c| c * scale);
    }
    tile
}

/// In-place 3-D FFT of a cube of edge `t`, x fastest (`inverse`: unnormalised
/// inverse; the tile is rescaled to unit RMS afterwards).
fn fft3(planner: &mut FftPlanner<f64>, a: &mut [Complex<f64>], t: usize, inverse: bool) {
    let fft = if inverse {
        planner.plan_fft_inverse(t)
    } else {
        planner.plan_fft_forward(t)
    };
    // x: contiguous rows
    for row in a.chunks_mut(t) {
        fft.process(row);
    }
    // y and z: gather each line, transform, scatter
    let mut line = vec![Complex::default(); t];
    for stride in [t, t * t] {
        for base in 0..t * t {
            // The line's start: every index whose coordinate along this axis is 0
            let start = if stride == t {
                (base / t) * t * t + base % t
            } else {
                base
            };
            for (m, l) in line.iter_mut().enumerate() {
                *l = a[start + m * stride];
            }
            fft.process(&mut line);
            for (m, l) in line.iter().enumerate() {
                a[start + m * stride] = *l;
            }
        }
    }
}

/// The tile at `p` (tile samples), trilinear, periodic.
#[inline(always)]
fn sample_tile(tile: &[[f64; 3]], p: [f64; 3]) -> [f64; 3] {
    let t = TILE;
    let split = |s: f64| -> (usize, usize, f64) {
        let f = s.floor();
        let i0 = (f as i64).rem_euclid(t as i64) as usize;
        (i0, (i0 + 1) % t, s - f)
    };
    let (x0, x1, tx) = split(p[0]);
    let (y0, y1, ty) = split(p[1]);
    let (z0, z1, tz) = split(p[2]);
    let at = |i: usize, j: usize, k: usize| tile[(k * t + j) * t + i];
    let mut out = [0.0; 3];
    for (c, o) in out.iter_mut().enumerate() {
        let lerp = |a: f64, b: f64, s: f64| a + s * (b - a);
        let c00 = lerp(at(x0, y0, z0)[c], at(x1, y0, z0)[c], tx);
        let c10 = lerp(at(x0, y1, z0)[c], at(x1, y1, z0)[c], tx);
        let c01 = lerp(at(x0, y0, z1)[c], at(x1, y0, z1)[c], tx);
        let c11 = lerp(at(x0, y1, z1)[c], at(x1, y1, z1)[c], tx);
        *o = lerp(lerp(c00, c10, ty), lerp(c01, c11, ty), tz);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_noise_tile_is_divergence_free_and_band_limited() {
        let tile = curl_noise_tile(3, 1);
        let t = TILE;
        let mut planner = FftPlanner::<f64>::new();
        let spectra: Vec<Vec<Complex<f64>>> = (0..3)
            .map(|c| {
                let mut a: Vec<Complex<f64>> =
                    tile.iter().map(|d| Complex::new(d[c], 0.0)).collect();
                fft3(&mut planner, &mut a, t, false);
                a
            })
            .collect();
        let wave = |m: usize| {
            if m <= t / 2 {
                m as f64
            } else {
                m as f64 - t as f64
            }
        };
        // kappa . D^ = 0 (divergence-free) and no power outside (t/4, t/2]
        let (mut div2, mut power, mut outside) = (0.0, 0.0, 0.0);
        for kz in 0..t {
            for ky in 0..t {
                for kx in 0..t {
                    let idx = (kz * t + ky) * t + kx;
                    let kappa = [wave(kx), wave(ky), wave(kz)];
                    let r = (kappa[0].powi(2) + kappa[1].powi(2) + kappa[2].powi(2)).sqrt();
                    let d: Complex<f64> = (0..3).map(|c| spectra[c][idx] * kappa[c]).sum();
                    let p: f64 = (0..3).map(|c| spectra[c][idx].norm_sqr()).sum();
                    div2 += d.norm_sqr();
                    power += p * r * r;
                    if r <= (t / 4) as f64 || r > (t / 2) as f64 {
                        outside += p;
                    }
                }
            }
        }
        assert!(div2 < 1e-20 * power, "{div2} vs {power}");
        assert!(outside < 1e-20 * power, "{outside} vs {power}");
        let rms: f64 = tile.iter().map(|d| d[0] * d[0]).sum::<f64>() / (t * t * t) as f64;
        assert!((rms - 1.0).abs() < 0.05, "{rms}");
    }
}
