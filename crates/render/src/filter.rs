//! The pixel reconstruction filter: how a pixel weighs the radiance around it.
//!
//! A pixel's value is `∫ f(x) L(c + x) dx / ∫ f(x) dx` over the filter's support
//! around its centre `c`. For a filter of positive weights this is estimated by
//! sampling the sub-pixel offsets `x` from the normalised filter (filter importance
//! sampling, pbrt-v4's `FilterSampler`; the same expectation as Mitsuba's weighted
//! splatting), so that every sample has weight one and a pixel stays the mean of its
//! own samples: tiles and thread counts do not change it.
//!
//! - [`PixelFilter::Box`]: uniform over the pixel (the default).
//! - [`PixelFilter::Gaussian`]: `f(x, y) = g(x) g(y)`,
//!   `g(x) = max(0, exp(-x^2 / (2 sigma^2)) - exp(-r^2 / (2 sigma^2)))` on `|x| < r`, as
//!   Mitsuba 3's `gaussian` rfilter (sigma 0.5, radius 4 sigma) and pbrt-v4's.

/// A pixel reconstruction filter, validated by [`PixelFilter::gaussian`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum PixelFilter {
    /// Uniform over the pixel.
    #[default]
    Box,
    /// A truncated Gaussian of standard deviation `stddev` pixels, zero at and past
    /// `radius` pixels.
    Gaussian {
        /// Standard deviation, pixels.
        stddev: f32,
        /// Support half-width, pixels.
        radius: f32,
    },
}

/// Most pixels a filter may reach from the pixel centre.
pub const MAX_FILTER_RADIUS: f32 = 16.0;

impl PixelFilter {
    /// A Gaussian of standard deviation `stddev` pixels truncated at `radius` (default
    /// `4 stddev`, Mitsuba's); both finite and > 0, the radius at most
    /// [`MAX_FILTER_RADIUS`].
    pub fn gaussian(stddev: f32, radius: Option<f32>) -> Result<Self, String> {
        if !(stddev.is_finite() && stddev > 0.0) {
            return Err(format!("stddev {stddev}: must be finite and > 0 (pixels)"));
        }
        let radius = radius.unwrap_or(4.0 * stddev);
        if !(radius.is_finite() && radius > 0.0 && radius <= MAX_FILTER_RADIUS) {
            return Err(format!(
                "radius {radius}: must lie in (0, {MAX_FILTER_RADIUS}] pixels"
            ));
        }
        Ok(Self::Gaussian { stddev, radius })
    }

    /// The filter's weight at offset `x` from the pixel centre along one axis
    /// (unnormalised).
    pub fn weight_1d(&self, x: f32) -> f32 {
        match *self {
            PixelFilter::Box => {
                if x.abs() <= 0.5 {
                    1.0
                } else {
                    0.0
                }
            }
            PixelFilter::Gaussian { stddev, radius } => {
                let g = |x: f32| (-x * x / (2.0 * stddev * stddev)).exp();
                if x.abs() < radius {
                    (g(x) - g(radius)).max(0.0)
                } else {
                    0.0
                }
            }
        }
    }
}

/// Cells of the tabulated inverse CDF along one axis.
const TABLE_CELLS: usize = 1024;

/// Maps uniform sub-pixel samples in [0, 1)^2 to offsets from the pixel's corner
/// distributed as the filter (separably, per axis, so stratified samples stay
/// stratified).
#[derive(Clone, Debug)]
pub(crate) struct FilterSampler {
    /// The filter's half-width (0.5 for the box).
    radius: f32,
    /// The CDF of the weight along one axis at `TABLE_CELLS + 1` evenly spaced points of
    /// `[-radius, radius]` (empty for the box: the identity).
    cdf: Vec<f32>,
}

impl FilterSampler {
    pub(crate) fn new(filter: &PixelFilter) -> Self {
        match *filter {
            PixelFilter::Box => Self {
                radius: 0.5,
                cdf: Vec::new(),
            },
            PixelFilter::Gaussian { radius, .. } => {
                let dx = 2.0 * radius as f64 / TABLE_CELLS as f64;
                let mut cdf = Vec::with_capacity(TABLE_CELLS + 1);
                let mut sum = 0.0f64;
                cdf.push(0.0);
                for i in 0..TABLE_CELLS {
                    // The midpoint rule over each cell.
                    let x = -radius as f64 + (i as f64 + 0.5) * dx;
                    sum += filter.weight_1d(x as f32) as f64 * dx;
                    cdf.push(sum);
                }
                let cdf = cdf.iter().map(|c| (c / sum) as f32).collect();
                Self { radius, cdf }
            }
        }
    }

    /// The sub-pixel offset, from the pixel's corner, of a uniform sample `u` in
    /// [0, 1) along one axis: `u` itself for the box, else the filter's quantile
    /// shifted by half a pixel (linear between the table's points).
    #[inline]
    pub(crate) fn offset(&self, u: f32) -> f32 {
        if self.cdf.is_empty() {
            return u;
        }
        // The cell holding u: cdf[i] <= u < cdf[i + 1].
        let i = self.cdf.partition_point(|&c| c <= u).clamp(1, TABLE_CELLS) - 1;
        let (a, b) = (self.cdf[i], self.cdf[i + 1]);
        let t = if b > a { (u - a) / (b - a) } else { 0.5 };
        let x = -self.radius + 2.0 * self.radius * (i as f32 + t) / TABLE_CELLS as f32;
        0.5 + x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The box leaves samples where they are; the Gaussian's offsets have the filter's
    /// mean (the pixel centre) and variance (a numerical integral of the weight), stay
    /// inside its support, and rise with u.
    #[test]
    fn offsets_follow_the_filter() {
        let b = FilterSampler::new(&PixelFilter::Box);
        assert_eq!(b.offset(0.3), 0.3);
        for (stddev, radius) in [(0.5, None), (0.3, Some(0.6)), (1.0, Some(2.5))] {
            let f = PixelFilter::gaussian(stddev, radius).unwrap();
            let s = FilterSampler::new(&f);
            let r = radius.unwrap_or(4.0 * stddev) as f64;
            // The filter's own moments, by a fine midpoint rule.
            let (mut w0, mut w2) = (0.0f64, 0.0f64);
            let n = 200_000;
            for i in 0..n {
                let x = -r + (i as f64 + 0.5) * 2.0 * r / n as f64;
                let w = f.weight_1d(x as f32) as f64;
                w0 += w;
                w2 += w * x * x;
            }
            let want_var = w2 / w0;
            // Stratified u: the offsets' mean and variance.
            let m = 100_000;
            let xs: Vec<f64> = (0..m)
                .map(|k| s.offset((k as f32 + 0.5) / m as f32) as f64 - 0.5)
                .collect();
            let mean = xs.iter().sum::<f64>() / m as f64;
            let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / m as f64;
            assert!(mean.abs() < 1e-4, "stddev {stddev}: mean {mean}");
            assert!(
                (var / want_var - 1.0).abs() < 2e-3,
                "stddev {stddev}: variance {var} vs the filter's {want_var}"
            );
            assert!(xs.iter().all(|x| x.abs() <= r + 1e-5));
            assert!(xs.windows(2).all(|w| w[1] >= w[0]));
        }
    }

    #[test]
    fn gaussian_parameters_are_checked() {
        assert_eq!(
            PixelFilter::gaussian(0.5, None),
            Ok(PixelFilter::Gaussian {
                stddev: 0.5,
                radius: 2.0
            })
        );
        assert!(PixelFilter::gaussian(0.0, None)
            .unwrap_err()
            .starts_with("stddev 0"));
        assert!(PixelFilter::gaussian(f32::NAN, None).is_err());
        assert!(PixelFilter::gaussian(0.5, Some(0.0))
            .unwrap_err()
            .starts_with("radius 0"));
        assert!(PixelFilter::gaussian(5.0, None)
            .unwrap_err()
            .starts_with("radius 20"));
    }
}
