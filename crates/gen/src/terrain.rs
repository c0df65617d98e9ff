//! Fractal terrain by spectral synthesis (fBm; Voss 1985, after Mandelbrot): white
//! Gaussian noise on a square `n` x `n` lattice, transformed, filtered so that its power
//! spectrum falls as |k|^-beta with beta = 2 H + 2 for the Hurst exponent H, and
//! transformed back. This is [`fractal_noise`] on a `[n, n, 1]` grid: with one sample
//! along z every wave vector has kz = 0, so the filter is exactly the 2D |k|^(-beta/2).
//! H near 1 gives smooth rolling hills, H near 0 a rough, jagged surface (fractal
//! dimension D = 3 - H). The surface is periodic (it tiles).
//!
//! Shaping, in order, with `u` in [0, 1] the noise rescaled to its range:
//! - `falloff` t in [0, 1] (optional): `u' = w(r) ((1 - t/2) u + t/2)`,
//!   `w(r) = 1 - t smoothstep(0, 1, r)`, where r is the distance from the box centre in
//!   units of the half-extent along each axis (r = 1 at the midpoints of the edges).
//!   The noise is carried on a dome, so t = 1 gives a single massif that falls to zero
//!   at the inscribed ellipse; small t only lowers the edges.
//! - the result is rescaled to `[0, height]` (lowest sample 0, highest `height`);
//! - `sea_level` (optional, scene units in `[0, height]`): heights below it are set to it.
//!
//! Parameters ([`TerrainParams`]), also the `voltrace terrain` flags:
//! `size` (samples per side, 2..=8193, default 257), `extent` (`[x0, y0, x1, y1]`, the
//! world box the samples span, corners included; default `[-1, -1, 1, 1]`), `height`
//! (peak height in scene units, default 0.6), `roughness` (H in (0, 1), default 0.8),
//! `seed` (default 0), `sea_level`, `falloff` (both off by default).
//!
//! Heights are row-major, `[j * size + i]` at `(x0 + i dx, y0 + j dy)`, as
//! `voltrace_geometry::TriangleMesh::height_field` takes them.

use crate::noise::{fractal_noise, GenError};

/// The most samples per side [`terrain`] accepts.
pub const MAX_TERRAIN_SIZE: usize = 8193;

/// The peak memory of [`terrain`] per sample, heights and the spectrum they are filtered
/// in (measured: 424 MB for 2049 x 2049 samples, 101 bytes each), checked against the
/// memory budget before anything is allocated.
pub const TERRAIN_BYTES_PER_SAMPLE: u64 = 112;

/// Parameters of a fractal terrain; see the [module docs](self).
#[derive(Clone, Debug, PartialEq)]
pub struct TerrainParams {
    /// Samples per side, in `2..=8193`. Default 257.
    pub size: usize,
    /// World box `[x0, y0, x1, y1]` the lattice spans (corner samples on its corners).
    /// Used for the falloff's aspect and by mesh conversion. Default `[-1, -1, 1, 1]`.
    pub extent: [f32; 4],
    /// Peak height in scene units, > 0: heights are rescaled to `[0, height]`.
    /// Default 0.6.
    pub height: f32,
    /// Hurst exponent H in (0, 1); the power spectrum falls as |k|^-(2 H + 2).
    /// Default 0.8.
    pub roughness: f32,
    /// Random seed.
    pub seed: u64,
    /// Heights below this (scene units, in `[0, height]`) are set to it. Default none.
    pub sea_level: Option<f32>,
    /// Radial falloff strength in `[0, 1]`: lowers the edges, 1 makes one massif in the
    /// middle. Default none.
    pub falloff: Option<f32>,
}

impl Default for TerrainParams {
    fn default() -> Self {
        Self {
            size: 257,
            extent: [-1.0, -1.0, 1.0, 1.0],
            height: 0.6,
            roughness: 0.8,
            seed: 0,
            sea_level: None,
            falloff: None,
        }
    }
}

impl TerrainParams {
    /// The spectral exponent beta = 2 H + 2 of the height power spectrum.
    pub fn beta(&self) -> f32 {
        2.0 * self.roughness + 2.0
    }

    /// Checks every parameter, naming the first bad one.
    pub fn validate(&self) -> Result<(), GenError> {
        let bad = |key: &'static str, message: String| Err(GenError::Param { key, message });
        if !(2..=MAX_TERRAIN_SIZE).contains(&self.size) {
            return bad(
                "size",
                format!("{}: must lie in 2..={MAX_TERRAIN_SIZE}", self.size),
            );
        }
        let [x0, y0, x1, y1] = self.extent;
        if !self.extent.iter().all(|v| v.is_finite()) {
            return bad("extent", format!("{:?}: must be finite", self.extent));
        }
        if !(x1 > x0 && y1 > y0) {
            return bad(
                "extent",
                format!("{:?}: needs x1 > x0 and y1 > y0", self.extent),
            );
        }
        if !(self.height.is_finite() && self.height > 0.0) {
            return bad("height", format!("{}: must be finite and > 0", self.height));
        }
        if !(self.roughness > 0.0 && self.roughness < 1.0) {
            return bad(
                "roughness",
                format!(
                    "{}: must lie in (0, 1) (the Hurst exponent)",
                    self.roughness
                ),
            );
        }
        if let Some(s) = self.sea_level {
            if !(s.is_finite() && (0.0..=self.height).contains(&s)) {
                return bad(
                    "sea_level",
                    format!("{s}: must lie in [0, height = {}]", self.height),
                );
            }
        }
        if let Some(t) = self.falloff {
            if !(0.0..=1.0).contains(&t) {
                return bad("falloff", format!("{t}: must lie in [0, 1]"));
            }
        }
        Ok(())
    }
}

/// Terrain heights in `[0, height]`, row-major `[j * size + i]` (x fastest); see the
/// [module docs](self). The same parameters give the same heights on any thread count.
pub fn terrain(params: &TerrainParams) -> Result<Vec<f32>, GenError> {
    params.validate()?;
    let n = params.size;
    voltrace_core::limits::check_memory(
        || format!("a terrain of {n} x {n} samples at {TERRAIN_BYTES_PER_SAMPLE} bytes each"),
        voltrace_core::limits::bytes_of((n * n) as u64, TERRAIN_BYTES_PER_SAMPLE),
    )
    .map_err(voltrace_core::GridError::from)?;
    let mut h = fractal_noise([n, n, 1], params.beta(), params.seed)?;

    // Rescale the noise to [0, 1]
    rescale(&mut h, 1.0);

    // Carry the noise on a radial dome
    if let Some(t) = params.falloff.filter(|&t| t > 0.0) {
        let [x0, y0, x1, y1] = params.extent;
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let (hx, hy) = (0.5 * (x1 - x0), 0.5 * (y1 - y0));
        let step = 1.0 / (n - 1) as f32;
        for (j, row) in h.chunks_mut(n).enumerate() {
            let y = y0 + (y1 - y0) * j as f32 * step;
            for (i, v) in row.iter_mut().enumerate() {
                let x = x0 + (x1 - x0) * i as f32 * step;
                let r = (((x - cx) / hx).powi(2) + ((y - cy) / hy).powi(2)).sqrt();
                let s = r.min(1.0);
                let w = 1.0 - t * s * s * (3.0 - 2.0 * s);
                *v = w * ((1.0 - 0.5 * t) * *v + 0.5 * t);
            }
        }
    }

    // Scale to [0, height], then flood below the sea level
    rescale(&mut h, params.height);
    if let Some(s) = params.sea_level {
        for v in &mut h {
            *v = v.max(s);
        }
    }
    Ok(h)
}

/// Maps `v` affinely onto `[0, top]` (all zero if constant).
fn rescale(v: &mut [f32], top: f32) {
    let (lo, hi) = v
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        });
    let scale = if hi > lo { top / (hi - lo) } else { 0.0 };
    for x in v {
        *x = ((*x - lo) * scale).clamp(0.0, top);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_sea_level_and_falloff() {
        let p = TerrainParams {
            size: 65,
            seed: 4,
            ..TerrainParams::default()
        };
        let h = terrain(&p).unwrap();
        assert_eq!(h.len(), 65 * 65);
        let (lo, hi) = h
            .iter()
            .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        assert_eq!((lo, hi), (0.0, 0.6));

        let sea = terrain(&TerrainParams {
            sea_level: Some(0.3),
            ..p.clone()
        })
        .unwrap();
        assert!(sea.iter().all(|&v| v >= 0.3));
        assert!(sea.iter().zip(&h).all(|(&s, &v)| s == v.max(0.3)));

        // A full falloff: one massif, zero beyond the inscribed circle.
        let m = terrain(&TerrainParams {
            falloff: Some(1.0),
            ..p.clone()
        })
        .unwrap();
        assert_eq!(m[0], 0.0);
        assert_eq!(m[64], 0.0);
        assert_eq!(m[32 * 65], 0.0);
        assert!(m[32 * 65 + 32] >= 0.3, "centre {}", m[32 * 65 + 32]);
    }
}
