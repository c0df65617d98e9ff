//! A piecewise-bilinear density on [0, 1)^2, periodic in x, sampled exactly: the
//! importance sampling of a bilinearly interpolated environment map
//! ([`super::Envmap`]).
//!
//! The nodes lie on a grid of `nx` x (`ny` + 1): node (i, j) at (i / nx, j / ny), column
//! `nx` being column 0 again (periodic in x). Within band j (y in [j / ny, (j + 1) / ny])
//! the function is a constant `scale[j]` times the bilinear interpolation of the
//! band's four nodes of each cell: bilinear in each cell, continuous in x, and in y
//! continuous but for the steps of `scale` between bands. A point is drawn as pbrt-v4's
//! `PiecewiseLinear2D` / `SampleBilinear` do, each step inverted in closed form: y from
//! the marginal, which is linear within each band (the x-integrals of its two node
//! rows), then x from the conditional at that y, which is piecewise linear in x: the
//! mix of the band's two node rows, whose cumulative sums are the same mix of theirs.

use super::ONE_MINUS_EPSILON;
use rayon::prelude::*;

/// A piecewise-bilinear density on [0, 1)^2, periodic in x (see the module).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Bilinear2D {
    /// Cells across (node columns; node column `nx` is column 0).
    nx: usize,
    /// Bands down (node rows - 1).
    ny: usize,
    /// Node values (>= 0), `ny + 1` rows of `nx`.
    nodes: Vec<f32>,
    /// Each node row's cumulative sums over its cells, normalised: `nx + 1` values a
    /// row from 0 to 1 (uniform for a row of zeros).
    row_cdf: Vec<f32>,
    /// Each node row's sum of nodes (`nx` times the row's integral over x).
    row_sum: Vec<f32>,
    /// Each band's constant factor.
    scale: Vec<f32>,
    /// The bands' cumulative masses, normalised: `ny + 1` values from 0 to 1.
    band_cdf: Vec<f32>,
    /// Integral of the function over [0, 1)^2.
    integral: f32,
}

/// A sample x in [0, 1] of the density on [0, 1] linear from `a` at 0 to `b` at 1
/// (both >= 0) for `u` in [0, 1], inverting its cumulative in closed form (pbrt-v4's
/// `SampleLinear`, in the form without cancellation).
#[inline]
pub(crate) fn sample_linear(u: f32, a: f32, b: f32) -> f32 {
    if a + b <= 0.0 {
        return u;
    }
    if u <= 0.0 && a <= 0.0 {
        return 0.0;
    }
    let x = u * (a + b) / (a + (a * a + u * (b * b - a * a)).max(0.0).sqrt());
    x.clamp(0.0, 1.0)
}

/// The last index k in [0, n) with `f(k) <= target`, `f` non-decreasing and f(0) <= target
/// (binary search; zero-width pieces before a positive one are passed over).
#[inline]
fn last_at_most(n: usize, target: f32, f: impl Fn(usize) -> f32) -> usize {
    let (mut lo, mut hi) = (0usize, n);
    // Invariant: f(lo) <= target (or lo = 0), and every k >= hi has f(k) > target.
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if f(mid) <= target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

impl Bilinear2D {
    /// The density proportional to the function of `nodes` (`ny + 1` rows of `nx`,
    /// row-major; values below 0 or not finite count as 0) and of the bands' factors
    /// `scale` (`ny` values >= 0). An all-zero function has integral 0 and no samples.
    pub(crate) fn new(nx: usize, ny: usize, nodes: Vec<f32>, scale: Vec<f32>) -> Self {
        assert!(nx > 0 && ny > 0 && nodes.len() == nx * (ny + 1) && scale.len() == ny);
        let clean = |f: f32| if f > 0.0 && f.is_finite() { f } else { 0.0 };
        let nodes: Vec<f32> = nodes.into_par_iter().map(clean).collect();
        let scale: Vec<f32> = scale.into_iter().map(clean).collect();
        // Each row's cells, periodic: cell k runs from node k to node (k + 1) % nx, of
        // mass (n_k + n_k+1) / 2 / nx; the row's total is its sum of nodes / nx.
        let (row_cdf, row_sum): (Vec<Vec<f32>>, Vec<f32>) = nodes
            .par_chunks_exact(nx)
            .map(|row| {
                let sum: f64 = row.iter().map(|&f| f as f64).sum();
                let mut cdf = Vec::with_capacity(nx + 1);
                cdf.push(0.0f32);
                if sum > 0.0 {
                    let mut partial = 0.0f64;
                    for k in 0..nx {
                        partial += 0.5 * (row[k] as f64 + row[(k + 1) % nx] as f64);
                        cdf.push((partial / sum) as f32);
                    }
                } else {
                    cdf.extend((1..=nx).map(|k| k as f32 / nx as f32));
                }
                cdf[nx] = 1.0;
                (cdf, sum as f32)
            })
            .unzip();
        let row_cdf = row_cdf.concat();
        // Band j's mass: scale_j (R_j + R_j+1) / 2 / ny, R the rows' integrals over x.
        let mass: Vec<f64> = (0..ny)
            .map(|j| {
                scale[j] as f64 * 0.5 * (row_sum[j] as f64 + row_sum[j + 1] as f64)
                    / (nx * ny) as f64
            })
            .collect();
        let total: f64 = mass.iter().sum();
        let mut band_cdf = Vec::with_capacity(ny + 1);
        band_cdf.push(0.0f32);
        let mut partial = 0.0f64;
        for &m in &mass {
            partial += m;
            band_cdf.push(if total > 0.0 {
                (partial / total) as f32
            } else {
                0.0
            });
        }
        band_cdf[ny] = 1.0;
        Self {
            nx,
            ny,
            nodes,
            row_cdf,
            row_sum,
            scale,
            band_cdf,
            integral: total as f32,
        }
    }

    /// Integral of the function over [0, 1)^2.
    pub(crate) fn integral(&self) -> f32 {
        self.integral
    }

    #[inline]
    fn node(&self, i: usize, j: usize) -> f32 {
        self.nodes[j * self.nx + if i == self.nx { 0 } else { i }]
    }

    #[inline]
    fn cdf(&self, k: usize, j: usize) -> f32 {
        self.row_cdf[j * (self.nx + 1) + k]
    }

    /// The function's value in band `j` at y-weight `t`, cell `k` at x-weight `s`.
    #[inline]
    fn value(&self, k: usize, s: f32, j: usize, t: f32) -> f32 {
        let lerp = |a: f32, b: f32, w: f32| a + w * (b - a);
        let top = lerp(self.node(k, j), self.node(k + 1, j), s);
        let bottom = lerp(self.node(k, j + 1), self.node(k + 1, j + 1), s);
        self.scale[j] * lerp(top, bottom, t)
    }

    /// The point (x, y) in [0, 1)^2 for `u` in [0, 1)^2 and its density; `None` when
    /// the function is zero (or at a point of zero density, of measure zero).
    #[inline]
    pub(crate) fn sample(&self, u: [f32; 2]) -> Option<([f32; 2], f32)> {
        if self.integral <= 0.0 {
            return None;
        }
        let (nx, ny) = (self.nx, self.ny);
        // The band, then y within it from the linear marginal.
        let j = last_at_most(ny, u[1], |j| self.band_cdf[j]);
        let (c0, c1) = (self.band_cdf[j], self.band_cdf[j + 1]);
        let du = if c1 > c0 {
            (u[1] - c0) / (c1 - c0)
        } else {
            0.5
        };
        let t = sample_linear(du.clamp(0.0, 1.0), self.row_sum[j], self.row_sum[j + 1]);
        let y = ((j as f32 + t) / ny as f32).min(ONE_MINUS_EPSILON);
        // The conditional in x: the rows mixed (1 - t, t), by their sums.
        let (wa, wb) = ((1.0 - t) * self.row_sum[j], t * self.row_sum[j + 1]);
        let total = wa + wb;
        if total <= 0.0 {
            return None;
        }
        let (wa, wb) = (wa / total, wb / total);
        let q = |k: usize| wa * self.cdf(k, j) + wb * self.cdf(k, j + 1);
        let k = last_at_most(nx, u[0], q);
        let (q0, q1) = (q(k), q(k + 1));
        let du = if q1 > q0 {
            (u[0] - q0) / (q1 - q0)
        } else {
            0.5
        };
        let mix = |i: usize| (1.0 - t) * self.node(i, j) + t * self.node(i, j + 1);
        let (a, b) = (mix(k), mix(k + 1));
        let s = sample_linear(du.clamp(0.0, 1.0), a, b);
        let x = ((k as f32 + s) / nx as f32).min(ONE_MINUS_EPSILON);
        let pdf = self.scale[j] * (a + s * (b - a)) / self.integral;
        (pdf > 0.0).then_some(([x, y], pdf))
    }

    /// The density at (x, y) in [0, 1)^2 (0 where the function is zero everywhere).
    #[inline]
    pub(crate) fn pdf(&self, p: [f32; 2]) -> f32 {
        if self.integral <= 0.0 {
            return 0.0;
        }
        let (nx, ny) = (self.nx, self.ny);
        let x = p[0].clamp(0.0, 1.0) * nx as f32;
        let y = p[1].clamp(0.0, 1.0) * ny as f32;
        let k = (x as usize).min(nx - 1);
        let j = (y as usize).min(ny - 1);
        self.value(k, x - k as f32, j, y - j as f32) / self.integral
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example() -> Bilinear2D {
        let (nx, ny) = (6, 4);
        let nodes: Vec<f32> = (0..nx * (ny + 1))
            .map(|i| [0.0, 3.0, 1.0, 0.2, 5.0, 0.0, 2.0][i % 7])
            .collect();
        Bilinear2D::new(nx, ny, nodes, vec![0.5, 1.0, 2.0, 0.0])
    }

    #[test]
    fn linear_samples_invert_the_cumulative() {
        for (a, b) in [(1.0f32, 1.0f32), (0.0, 2.0), (3.0, 0.0), (0.5, 4.0)] {
            for k in 0..=20 {
                let u = k as f32 / 20.0;
                let x = sample_linear(u, a, b);
                // The cumulative (a x + (b - a) x^2 / 2) / ((a + b) / 2) at x is u.
                let c = (a * x + 0.5 * (b - a) * x * x) / (0.5 * (a + b));
                assert!((c - u).abs() < 1e-5, "{a} {b} {u}: {x} {c}");
            }
        }
    }

    #[test]
    fn the_density_integrates_to_one_and_is_the_samplers() {
        let d = example();
        let n = 600;
        let mut sum = 0.0f64;
        for a in 0..n {
            for b in 0..n {
                sum += d.pdf([(a as f32 + 0.5) / n as f32, (b as f32 + 0.5) / n as f32]) as f64;
            }
        }
        assert!(
            (sum / (n * n) as f64 - 1.0).abs() < 1e-4,
            "{}",
            sum / (n * n) as f64
        );
        // Histogram of stratified samples over 24 x 16 bins against the density's
        // integral over each bin (midpoint rule inside), and each sample's density.
        let (bx, by, m) = (24, 16, 512);
        let mut counts = vec![0u32; bx * by];
        for a in 0..m {
            for b in 0..m {
                let u = [(a as f32 + 0.5) / m as f32, (b as f32 + 0.5) / m as f32];
                let (p, pdf) = d.sample(u).expect("a positive density");
                assert!(
                    (pdf - d.pdf(p)).abs() <= 1e-4 * pdf,
                    "{p:?}: {pdf} vs {}",
                    d.pdf(p)
                );
                let (i, j) = ((p[0] * bx as f32) as usize, (p[1] * by as f32) as usize);
                counts[j * bx + i] += 1;
            }
        }
        let q = 16;
        for j in 0..by {
            for i in 0..bx {
                let mut want = 0.0f64;
                for a in 0..q {
                    for b in 0..q {
                        let x = (i as f32 + (a as f32 + 0.5) / q as f32) / bx as f32;
                        let y = (j as f32 + (b as f32 + 0.5) / q as f32) / by as f32;
                        want += d.pdf([x, y]) as f64;
                    }
                }
                let want = want / (q * q * bx * by) as f64;
                let got = counts[j * bx + i] as f64 / (m * m) as f64;
                assert!((got - want).abs() < 5e-4, "bin ({i}, {j}): {got} vs {want}");
            }
        }
        // The last band has no mass: never sampled.
        assert_eq!(d.pdf([0.3, 0.9]), 0.0);
    }

    #[test]
    fn zero_functions_have_no_samples() {
        let d = Bilinear2D::new(2, 1, vec![0.0, -1.0, f32::NAN, 0.0], vec![1.0]);
        assert_eq!(
            (d.integral(), d.sample([0.3, 0.4]), d.pdf([0.5, 0.5])),
            (0.0, None, 0.0)
        );
    }
}
