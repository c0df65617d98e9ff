//! Piecewise-constant distributions on [0, 1) and [0, 1)^2, sampled by inverting their
//! cumulative distribution (pbrt-v4 `PiecewiseConstant1D` / `2D`): importance sampling
//! of environment maps (docs/THEORY.md §11).

use rayon::prelude::*;

/// A piecewise-constant density on [0, 1) with `n` equal pieces.
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution1D {
    /// The non-negative piece values (not normalised).
    func: Vec<f32>,
    /// cdf[i] = integral over [0, i / n) normalised; cdf[n] = 1.
    cdf: Vec<f32>,
    /// Integral of `func` over [0, 1).
    integral: f32,
}

impl Distribution1D {
    /// The distribution proportional to `func` (values clamped at 0, NaN as 0). An
    /// all-zero `func` is sampled uniformly, with `integral` 0. `func` must not be
    /// empty.
    pub fn new(func: &[f32]) -> Self {
        assert!(!func.is_empty(), "a distribution needs at least one piece");
        let n = func.len();
        let func: Vec<f32> = func
            .iter()
            .map(|&f| if f > 0.0 && f.is_finite() { f } else { 0.0 })
            .collect();
        // Sum in f64: maps of millions of texels would lose the small ones in f32.
        let sum: f64 = func.iter().map(|&f| f as f64).sum();
        let integral = (sum / n as f64) as f32;
        let mut cdf = Vec::with_capacity(n + 1);
        cdf.push(0.0f32);
        if sum > 0.0 {
            let inv = 1.0 / sum;
            let mut partial = 0.0f64;
            cdf.extend(func.iter().map(|&f| {
                partial += f as f64;
                (partial * inv) as f32
            }));
        } else {
            cdf.extend((1..=n).map(|i| i as f32 / n as f32));
        }
        cdf[n] = 1.0;
        Self {
            func,
            cdf,
            integral,
        }
    }

    /// Number of pieces.
    pub fn len(&self) -> usize {
        self.func.len()
    }

    /// Whether there are no pieces (never: `new` refuses that).
    pub fn is_empty(&self) -> bool {
        self.func.is_empty()
    }

    /// Integral of the function over [0, 1).
    pub fn integral(&self) -> f32 {
        self.integral
    }

    /// The sample x in [0, 1) for `u` in [0, 1), its density and its piece.
    #[inline]
    pub fn sample(&self, u: f32) -> (f32, f32, usize) {
        let n = self.func.len();
        // The last piece whose cdf start is <= u (pieces of zero width are skipped).
        let i = self.cdf[1..n].partition_point(|&c| c <= u);
        let (c0, c1) = (self.cdf[i], self.cdf[i + 1]);
        let du = if c1 > c0 { (u - c0) / (c1 - c0) } else { 0.5 };
        let x = ((i as f32 + du.clamp(0.0, 1.0)) / n as f32).min(1.0 - f32::EPSILON);
        (x, self.pdf_piece(i), i)
    }

    /// The density of piece `i`.
    #[inline]
    pub fn pdf_piece(&self, i: usize) -> f32 {
        if self.integral > 0.0 {
            self.func[i] / self.integral
        } else {
            1.0
        }
    }

    /// The density at `x` in [0, 1).
    #[inline]
    pub fn pdf(&self, x: f32) -> f32 {
        let n = self.func.len();
        self.pdf_piece(((x * n as f32) as usize).min(n - 1))
    }
}

/// A piecewise-constant density on [0, 1)^2 of `width` x `height` cells: a marginal
/// distribution of rows and a conditional distribution within each row.
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution2D {
    rows: Vec<Distribution1D>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// The distribution proportional to `func` (row-major, `width` values a row).
    pub fn new(func: &[f32], width: usize, height: usize) -> Self {
        assert!(width > 0 && height > 0 && func.len() == width * height);
        Self::from_rows(
            func.par_chunks_exact(width)
                .map(Distribution1D::new)
                .collect(),
        )
    }

    /// The distribution whose rows (equal in height, top first) are `rows`: the
    /// marginal follows their integrals. `rows` must not be empty.
    pub fn from_rows(rows: Vec<Distribution1D>) -> Self {
        let marginal: Vec<f32> = rows.iter().map(Distribution1D::integral).collect();
        Self {
            marginal: Distribution1D::new(&marginal),
            rows,
        }
    }

    /// Integral of the function over [0, 1)^2.
    pub fn integral(&self) -> f32 {
        self.marginal.integral()
    }

    /// The point (x, y) for `u` in [0, 1)^2 and its density.
    #[inline]
    pub fn sample(&self, u: [f32; 2]) -> ([f32; 2], f32) {
        let (y, pdf_y, row) = self.marginal.sample(u[1]);
        let (x, pdf_x, _) = self.rows[row].sample(u[0]);
        ([x, y], pdf_x * pdf_y)
    }

    /// The density at (x, y) in [0, 1)^2.
    #[inline]
    pub fn pdf(&self, p: [f32; 2]) -> f32 {
        let h = self.rows.len();
        let row = ((p[1] * h as f32) as usize).min(h - 1);
        self.marginal.pdf_piece(row) * self.rows[row].pdf(p[0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_d_samples_follow_the_function_and_invert_the_cdf() {
        let d = Distribution1D::new(&[1.0, 0.0, 3.0, 4.0]);
        assert!((d.integral() - 2.0).abs() < 1e-6);
        // Quantiles: a quarter of the mass in [0, .25), none in [.25, .5).
        let (x, pdf, i) = d.sample(0.0625);
        assert_eq!(i, 0);
        assert!((x - 0.125).abs() < 1e-6 && (pdf - 0.5).abs() < 1e-6);
        let (x, _, i) = d.sample(0.125);
        assert_eq!(i, 2, "the empty piece is never sampled");
        assert!((x - 0.5).abs() < 1e-6);
        assert_eq!(d.pdf(0.3), 0.0);
        // The density integrates to 1 and matches the histogram of samples.
        let n = 40_000;
        let mut counts = [0usize; 4];
        for k in 0..n {
            let (x, pdf, i) = d.sample((k as f32 + 0.5) / n as f32);
            counts[i] += 1;
            assert!((pdf - d.pdf(x)).abs() < 1e-6);
        }
        for (i, &c) in counts.iter().enumerate() {
            let want = d.pdf_piece(i) / 4.0;
            assert!((c as f32 / n as f32 - want).abs() < 1e-3, "{i}: {c}");
        }
    }

    #[test]
    fn zero_and_bad_values_sample_uniformly_or_are_dropped() {
        let d = Distribution1D::new(&[0.0, 0.0]);
        assert_eq!((d.integral(), d.pdf(0.7)), (0.0, 1.0));
        assert!((d.sample(0.75).0 - 0.75).abs() < 1e-6);
        let d = Distribution1D::new(&[f32::NAN, -1.0, 2.0]);
        assert_eq!(d.sample(0.0).2, 2);
    }

    #[test]
    fn two_d_density_matches_its_samples() {
        let (w, h) = (8, 4);
        let f: Vec<f32> = (0..w * h).map(|i| ((i * 7) % 5) as f32).collect();
        let d = Distribution2D::new(&f, w, h);
        let total: f32 = f.iter().sum::<f32>() / (w * h) as f32;
        assert!((d.integral() - total).abs() < 1e-5);
        let mut counts = vec![0usize; w * h];
        let m = 256;
        for a in 0..m {
            for b in 0..m {
                let u = [(a as f32 + 0.5) / m as f32, (b as f32 + 0.5) / m as f32];
                let (p, pdf) = d.sample(u);
                assert!((pdf - d.pdf(p)).abs() < 1e-4 * pdf.max(1.0));
                let (i, j) = ((p[0] * w as f32) as usize, (p[1] * h as f32) as usize);
                counts[j * w + i] += 1;
            }
        }
        for (k, &c) in counts.iter().enumerate() {
            let want = f[k] / total / (w * h) as f32;
            let got = c as f32 / (m * m) as f32;
            assert!((got - want).abs() < 2e-3, "cell {k}: {got} vs {want}");
        }
    }
}
