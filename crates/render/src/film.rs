//! The film: linear RGB radiance and alpha (1 - transmittance) per pixel, the variance
//! of `path`'s pixel means, and optional named layers (written as OpenEXR layers) that
//! [`add_layers`](crate::add_layers) computes after the render.

use voltrace_core::Rgb;

/// A rendered image, row-major from the top-left.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Linear RGB radiance.
    pub rgb: Vec<Rgb>,
    /// 1 - transmittance of the media along the pixel's rays (pixel mean).
    pub alpha: Vec<f32>,
    /// Variance of each pixel's mean radiance (Monte Carlo integrators), so that
    /// `sqrt(variance)` is the pixel's standard error.
    pub variance: Option<Vec<Rgb>>,
    /// Optional channels, `(OpenEXR channel name, one value per pixel)`, in the order
    /// added (see [`add_layers`](crate::add_layers)).
    pub layers: Vec<(String, Vec<f32>)>,
}

impl Film {
    /// The radiance at pixel `(x, y)`.
    pub fn pixel(&self, x: usize, y: usize) -> Rgb {
        self.rgb[y * self.width + x]
    }

    /// RGBA as interleaved f32, row-major.
    pub fn to_rgba(&self) -> Vec<f32> {
        self.rgb
            .iter()
            .zip(&self.alpha)
            .flat_map(|(c, a)| [c.x, c.y, c.z, *a])
            .collect()
    }

    /// The values of channel `name` of [`layers`](Self::layers), if present.
    pub fn layer(&self, name: &str) -> Option<&[f32]> {
        self.layers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }
}
