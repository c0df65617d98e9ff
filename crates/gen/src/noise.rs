//! 1/f noise by 3D FFT (Voss 1985, as used in Kajiya & Von Herzen 1984 §5; docs/THEORY.md
//! §8.1): white Gaussian noise, transformed, filtered by |k|^(-beta/2) so the power
//! spectrum falls as |k|^(-beta), transformed back. Frequencies are per sample along
//! each axis (numpy's `fftfreq`), so anisotropic grids like the paper's 128 x 128 x 16
//! keep isotropic structure per voxel. The spectral exponent beta sets the roughness:
//! larger beta, smoother cloud (fractal dimension D = (11 - beta) / 2 for 3D fBm).
//!
//! Shaping into a cloud ([`cloud`]), with p in [-1, 1]^3 across the grid:
//! `d = gain * max(0, envelope_weight * env(p) + noise_weight * n(p) - threshold)`,
//! `env = max(0, 1 - |p / envelope_radii|)` for the ellipsoid envelope; with
//! `normalize` the result is divided by its maximum first (so `gain` is the peak).
//! `edge_fade` > 0 multiplies by a smoothstep that falls to zero over that fraction of
//! the half-extent at every box face, so noise alone cannot reach the faces and leave a
//! boxy silhouette. The defaults make a cumulus-like blob that leaves the box's faces and
//! corners empty (the demo's recipe); [`CloudParams::benchmark`] is the recipe of the
//! benchmark cloud, which fills the box to its faces.
//!
//! Scene file, or `voltrace noise` flags of the same names (the defaults):
//! ```toml
//! density = { type = "noise", dims = [64, 64, 32], beta = 3.4, seed = 0,
//!             envelope = "ellipsoid", envelope_radii = [0.85, 0.7, 0.75],
//!             envelope_weight = 2.4, noise_weight = 0.5, threshold = 0.9,
//!             gain = 1.0, normalize = true, edge_fade = 0.15 }
//! ```

use crate::fft3::fft3;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use rustfft::{num_complex::Complex32, FftDirection};
use voltrace_core::grid::check_dims;

/// Generator errors.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GenError {
    /// A parameter out of range.
    #[error("{key}: {message}")]
    Param {
        /// The parameter's name.
        key: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The grid cannot be made.
    #[error(transparent)]
    Grid(#[from] voltrace_core::GridError),
}

/// The large-scale shape the noise is carved from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Envelope {
    /// No envelope: the noise alone, thresholded.
    None,
    /// A soft ellipsoid filling the grid, falling linearly to zero at its radii.
    Ellipsoid,
}

/// Parameters of a noise cloud.
#[derive(Clone, Debug, PartialEq)]
pub struct CloudParams {
    /// Grid resolution `[nx, ny, nz]`.
    pub dims: [usize; 3],
    /// Spectral exponent: power ~ |k|^-beta. Default 3.4.
    pub beta: f32,
    /// Random seed.
    pub seed: u64,
    /// Envelope shape. Default ellipsoid.
    pub envelope: Envelope,
    /// Ellipsoid radii in units of the half-extent. Default [0.85, 0.7, 0.75].
    pub envelope_radii: [f32; 3],
    /// Weight of the envelope. Default 2.4.
    pub envelope_weight: f32,
    /// Weight of the unit-variance noise. Default 0.5.
    pub noise_weight: f32,
    /// Subtracted before clamping at zero. Default 0.9.
    pub threshold: f32,
    /// Final scale. Default 1.
    pub gain: f32,
    /// Divide by the maximum before `gain`. Default true.
    pub normalize: bool,
    /// Fade to zero over this fraction of the half-extent at the box faces, in [0, 1].
    /// Default 0.15.
    pub edge_fade: f32,
}

impl Default for CloudParams {
    /// A cloud-like blob clear of the box's faces (the demo's recipe).
    fn default() -> Self {
        Self {
            dims: [64, 64, 32],
            beta: 3.4,
            seed: 0,
            envelope: Envelope::Ellipsoid,
            envelope_radii: [0.85, 0.7, 0.75],
            envelope_weight: 2.4,
            noise_weight: 0.5,
            threshold: 0.9,
            gain: 1.0,
            normalize: true,
            edge_fade: 0.15,
        }
    }
}

impl CloudParams {
    /// The recipe of the benchmark cloud (`../shared/bench/make_bench_cloud.py`): a wide
    /// ellipsoid and noise that reach the box's faces (no fade), beta 3.
    pub fn benchmark() -> Self {
        Self {
            beta: 3.0,
            envelope_radii: [1.0, 1.0, 1.0 / 1.3],
            envelope_weight: 1.6,
            noise_weight: 0.35,
            threshold: 0.35,
            edge_fade: 0.0,
            ..Self::default()
        }
    }
}

/// Gaussian noise with power spectrum ~ |k|^-beta, zero mean, unit variance, x fastest.
pub fn fractal_noise(dims: [usize; 3], beta: f32, seed: u64) -> Result<Vec<f32>, GenError> {
    let n = check_dims(dims)?;
    if !(beta.is_finite() && (0.0..=8.0).contains(&beta)) {
        return Err(GenError::Param {
            key: "beta",
            message: format!("{beta}: must lie in [0, 8]"),
        });
    }
    let mut buf = Vec::new();
    buf.try_reserve_exact(n)
        .map_err(|_| voltrace_core::GridError::OutOfMemory {
            bytes: n as u64 * 8,
        })?;
    // White noise, one stream per z slab so generation is parallel and deterministic.
    let [nx, ny, nz] = dims;
    buf.resize(n, Complex32::default());
    buf.par_chunks_mut(nx * ny)
        .enumerate()
        .for_each(|(z, slab)| {
            let mut rng = voltrace_core::rng::Rng::seed_from_u64(
                seed.wrapping_mul(0x9e37_79b9_7f4a_7c15)
                    ^ (z as u64).wrapping_mul(0xd1b5_4a32_d192_ed03),
            );
            for v in slab {
                *v = Complex32::new(StandardNormal.sample(&mut rng), 0.0);
            }
        });
    fft3(&mut buf, dims, FftDirection::Forward)?;
    // Filter by |k|^(-beta/2); remove the mean.
    let freq = |i: usize, n: usize| {
        let i = i as f32;
        let n_f = n as f32;
        if i <= n_f / 2.0 {
            i / n_f
        } else {
            (i - n_f) / n_f
        }
    };
    buf.par_chunks_mut(nx).enumerate().for_each(|(row, line)| {
        let (y, z) = (row % ny, row / ny);
        let (ky, kz) = (freq(y, ny), freq(z, nz));
        for (x, v) in line.iter_mut().enumerate() {
            let kx = freq(x, nx);
            let k2 = kx * kx + ky * ky + kz * kz;
            *v *= if k2 > 0.0 { k2.powf(-beta / 4.0) } else { 0.0 };
        }
    });
    fft3(&mut buf, dims, FftDirection::Inverse)?;
    let mut out: Vec<f32> = buf.into_iter().map(|c| c.re).collect();
    let mean = out.iter().map(|&v| v as f64).sum::<f64>() / n as f64;
    let var = out.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n as f64;
    let inv_std = if var > 0.0 { 1.0 / var.sqrt() } else { 0.0 };
    for v in &mut out {
        *v = ((*v as f64 - mean) * inv_std) as f32;
    }
    Ok(out)
}

impl CloudParams {
    /// Checks every parameter but `dims` and `beta` (checked by the synthesis).
    pub(crate) fn validate(&self) -> Result<(), GenError> {
        let checks: [(&'static str, f32); 5] = [
            ("envelope_weight", self.envelope_weight),
            ("noise_weight", self.noise_weight),
            ("threshold", self.threshold),
            ("gain", self.gain),
            (
                "envelope_radii",
                self.envelope_radii
                    .iter()
                    .copied()
                    .fold(f32::INFINITY, f32::min),
            ),
        ];
        for (key, v) in checks {
            if !v.is_finite() {
                return Err(GenError::Param {
                    key,
                    message: format!("{v}: must be finite"),
                });
            }
        }
        if !(0.0..=1.0).contains(&self.edge_fade) {
            return Err(GenError::Param {
                key: "edge_fade",
                message: format!("{}: must lie in [0, 1]", self.edge_fade),
            });
        }
        if self.gain < 0.0 {
            return Err(GenError::Param {
                key: "gain",
                message: format!("{}: must be >= 0", self.gain),
            });
        }
        if self.envelope_radii.iter().any(|&r| r <= 0.0) {
            return Err(GenError::Param {
                key: "envelope_radii",
                message: format!("{:?}: must be > 0", self.envelope_radii),
            });
        }
        Ok(())
    }

    /// The density of voxel `(x, y, z)` before `gain` and `normalize`, from its
    /// unit-variance noise value `n`: envelope, threshold, clamp and edge fade.
    pub(crate) fn shape(&self, [x, y, z]: [usize; 3], n: f32) -> f32 {
        let [nx, ny, nz] = self.dims;
        let coord = |i: usize, n: usize| {
            if n > 1 {
                -1.0 + 2.0 * i as f32 / (n - 1) as f32
            } else {
                0.0
            }
        };
        let q = [coord(x, nx), coord(y, ny), coord(z, nz)];
        let r = self.envelope_radii;
        let env = match self.envelope {
            Envelope::None => 0.0,
            Envelope::Ellipsoid => {
                let e = [q[0] / r[0], q[1] / r[1], q[2] / r[2]];
                (1.0 - (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt()).max(0.0)
            }
        };
        let mut d = (self.envelope_weight * env + self.noise_weight * n - self.threshold).max(0.0);
        if self.edge_fade > 0.0 {
            let margin = q.iter().map(|c| 1.0 - c.abs()).fold(1.0f32, f32::min);
            let t = (margin / self.edge_fade).clamp(0.0, 1.0);
            d *= t * t * (3.0 - 2.0 * t);
        }
        d
    }

    /// The factor that takes [`CloudParams::shape`]'s values, whose maximum is `max`,
    /// to the cloud's: `gain / max` with `normalize`, else `gain`.
    pub(crate) fn scale(&self, max: f32) -> f32 {
        if self.normalize && max > 0.0 {
            self.gain / max
        } else {
            self.gain
        }
    }
}

/// A cloud density in [0, gain], x fastest: 1/f noise shaped by the envelope, threshold,
/// gain and edge fade of [`CloudParams`].
pub fn cloud(p: &CloudParams) -> Result<Vec<f32>, GenError> {
    p.validate()?;
    let mut out = fractal_noise(p.dims, p.beta, p.seed)?;
    let [nx, ny, _] = p.dims;
    out.par_chunks_mut(nx).enumerate().for_each(|(row, line)| {
        let (y, z) = (row % ny, row / ny);
        for (x, v) in line.iter_mut().enumerate() {
            *v = p.shape([x, y, z], *v);
        }
    });
    let max = out.iter().copied().fold(0.0f32, f32::max);
    let scale = p.scale(max);
    out.par_iter_mut().for_each(|v| *v *= scale);
    Ok(out)
}

/// Radially averaged power spectrum of `data` in logarithmic |k| bins (cycles per
/// sample): pairs (mean |k|, mean power) for the non-empty bins. `data` must hold the
/// `nx * ny * nz` values of `dims` ([`GenError::Grid`] otherwise) and `bins` be at
/// least 1 ([`GenError::Param`]).
pub fn radial_power_spectrum(
    data: &[f32],
    dims: [usize; 3],
    bins: usize,
) -> Result<Vec<(f64, f64)>, GenError> {
    if bins == 0 {
        return Err(GenError::Param {
            key: "bins",
            message: "0: must be at least 1".into(),
        });
    }
    let mut c: Vec<Complex32> = data.iter().map(|&v| Complex32::new(v, 0.0)).collect();
    fft3(&mut c, dims, FftDirection::Forward)?;
    let [nx, ny, nz] = dims;
    let freq = |i: usize, n: usize| {
        let (i, n) = (i as f64, n as f64);
        if i <= n / 2.0 {
            i / n
        } else {
            (i - n) / n
        }
    };
    let (lo, hi) = (
        (1.0f64 / nx.max(ny).max(nz) as f64).ln(),
        (0.5f64 * 3f64.sqrt()).ln(),
    );
    let mut acc = vec![(0.0f64, 0.0f64, 0usize); bins];
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let k = (freq(x, nx).powi(2) + freq(y, ny).powi(2) + freq(z, nz).powi(2)).sqrt();
                if k == 0.0 {
                    continue;
                }
                let b = (((k.ln() - lo) / (hi - lo)) * bins as f64)
                    .floor()
                    .clamp(0.0, bins as f64 - 1.0) as usize;
                let p = c[(z * ny + y) * nx + x].norm_sqr() as f64;
                acc[b].0 += k;
                acc[b].1 += p;
                acc[b].2 += 1;
            }
        }
    }
    Ok(acc
        .into_iter()
        .filter(|a| a.2 > 0)
        .map(|(k, p, n)| (k / n as f64, p / n as f64))
        .collect())
}

/// The least-squares slope of log power against log |k| over the bins of
/// [`radial_power_spectrum`] (24 of them) with mean |k| in `[k_lo, k_hi]`, and how many
/// bins that is; fewer than 2 bins is a [`GenError::Param`] on `k_lo`.
pub fn spectral_slope(
    data: &[f32],
    dims: [usize; 3],
    k_lo: f64,
    k_hi: f64,
) -> Result<(f64, usize), GenError> {
    let pts: Vec<(f64, f64)> = radial_power_spectrum(data, dims, 24)?
        .into_iter()
        .filter(|(k, _)| *k >= k_lo && *k <= k_hi)
        .map(|(k, p)| (k.ln(), p.ln()))
        .collect();
    if pts.len() < 2 {
        return Err(GenError::Param {
            key: "k_lo",
            message: format!(
                "[{k_lo}, {k_hi}] holds {} spectrum bins, fewer than 2",
                pts.len()
            ),
        });
    }
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    Ok((sxy / sxx, pts.len()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measured_spectral_slope_matches_beta() {
        let dims = [64, 64, 64];
        for beta in [2.0f32, 3.0, 4.0] {
            let n = fractal_noise(dims, beta, 7).unwrap();
            // Fit inside the sphere |k| <= 1/2 where every direction is sampled.
            let s = spectral_slope(&n, dims, 2.0 / 64.0, 0.45).unwrap().0;
            assert!(
                (s + beta as f64).abs() < 0.1,
                "beta {beta}: measured slope {s}"
            );
        }
    }

    #[test]
    fn zero_mean_unit_variance_and_deterministic() {
        let a = fractal_noise([16, 8, 4], 3.0, 1).unwrap();
        let b = fractal_noise([16, 8, 4], 3.0, 1).unwrap();
        let c = fractal_noise([16, 8, 4], 3.0, 2).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        let mean = a.iter().sum::<f32>() / a.len() as f32;
        let var = a.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / a.len() as f32;
        assert!(
            mean.abs() < 1e-5 && (var - 1.0).abs() < 1e-4,
            "{mean} {var}"
        );
    }

    #[test]
    fn cloud_is_shaped_and_bounded() {
        let p = CloudParams {
            dims: [32, 32, 16],
            seed: 3,
            ..CloudParams::benchmark()
        };
        let d = cloud(&p).unwrap();
        let max = d.iter().copied().fold(0.0f32, f32::max);
        assert!((max - 1.0).abs() < 1e-6);
        // The corners lie outside the envelope and are empty; some of the centre is not.
        assert_eq!(d[0], 0.0);
        let centre = d[(8 * 32 + 16) * 32 + 16];
        assert!(centre > 0.0);
        let filled = d.iter().filter(|&&v| v > 0.0).count() as f32 / d.len() as f32;
        assert!(filled > 0.05 && filled < 0.6, "filled fraction {filled}");
    }

    #[test]
    fn default_cloud_is_a_blob_clear_of_the_box() {
        let p = CloudParams::default();
        let [nx, ny, nz] = p.dims;
        let d = cloud(&p).unwrap();
        let at = |x: usize, y: usize, z: usize| d[(z * ny + y) * nx + x];
        // Every face of the box is empty
        let mut face_sum = 0.0;
        for z in 0..nz {
            for y in 0..ny {
                face_sum += at(0, y, z) + at(nx - 1, y, z);
            }
            for x in 0..nx {
                face_sum += at(x, 0, z) + at(x, ny - 1, z);
            }
        }
        for y in 0..ny {
            for x in 0..nx {
                face_sum += at(x, y, 0) + at(x, y, nz - 1);
            }
        }
        assert_eq!(face_sum, 0.0);
        // The centre is dense and the blob fills well under the box
        assert!(at(nx / 2, ny / 2, nz / 2) > 0.3);
        let filled = d.iter().filter(|&&v| v > 0.0).count() as f32 / d.len() as f32;
        assert!(filled > 0.05 && filled < 0.35, "filled fraction {filled}");
        // The benchmark's recipe, in contrast, reaches the faces
        let b = cloud(&CloudParams::benchmark()).unwrap();
        let bx = |x: usize, y: usize, z: usize| b[(z * ny + y) * nx + x];
        assert!((0..nz).any(|z| (0..ny).any(|y| bx(0, y, z) > 0.0)));
    }

    #[test]
    fn edge_fade_empties_the_faces() {
        let p = CloudParams {
            dims: [24, 24, 24],
            seed: 5,
            envelope_weight: 0.0,
            threshold: 0.0,
            edge_fade: 0.2,
            ..CloudParams::default()
        };
        let d = cloud(&p).unwrap();
        let face = |x: usize, y: usize, z: usize| d[(z * 24 + y) * 24 + x];
        for a in 0..24 {
            for b in 0..24 {
                assert_eq!(
                    face(0, a, b) + face(23, a, b) + face(a, 0, b) + face(a, b, 23),
                    0.0
                );
            }
        }
        assert!(d.iter().any(|&v| v > 0.0));
    }

    #[test]
    fn bad_parameters_are_errors() {
        assert!(fractal_noise([0, 4, 4], 3.0, 0).is_err());
        assert!(fractal_noise([4, 4, 4], f32::NAN, 0).is_err());
        let p = CloudParams {
            gain: -1.0,
            dims: [4, 4, 4],
            ..CloudParams::default()
        };
        assert!(matches!(
            cloud(&p),
            Err(GenError::Param { key: "gain", .. })
        ));
    }
}
