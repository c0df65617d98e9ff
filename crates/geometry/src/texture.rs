//! Textures of surface colours (pbrt-v4 §10.4; Mitsuba's `checkerboard` and `bitmap`
//! with the same conventions): a value per surface point looked up by its (u, v)
//! coordinates ([`crate::SurfaceHit::uv`]) after an affine `to_uv` map. A checkerboard
//! alternates two colours over unit squares cut in halves; a bitmap is a grid of
//! texels whose centres lie at ((i + 0.5) / width, (j + 0.5) / height), row 0 at
//! v = 0 (the top of the image), read nearest or bilinearly, and repeated, mirrored or
//! clamped outside [0, 1]^2.

use glam::{Affine2, Vec2};
use std::sync::Arc;
use voltrace_core::Rgb;

/// How a bitmap is read between texel centres.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TextureFilter {
    /// The texel the point falls in.
    Nearest,
    /// The bilinear mix of the four nearest texel centres.
    Bilinear,
}

/// How a bitmap continues outside [0, 1]^2.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum WrapMode {
    /// Tiled.
    Repeat,
    /// Tiled, every other tile mirrored.
    Mirror,
    /// The edge texels extended.
    Clamp,
}

/// A grid of texels (row by row, row 0 at v = 0).
#[derive(Clone, Debug, PartialEq)]
pub struct Bitmap {
    width: usize,
    height: usize,
    texels: Vec<Rgb>,
    /// Between texel centres.
    pub filter: TextureFilter,
    /// Outside [0, 1]^2.
    pub wrap: WrapMode,
}

impl Bitmap {
    /// A bitmap of `width x height` texels, or an error saying why the size does not
    /// match or a texel is not finite.
    pub fn new(
        width: usize,
        height: usize,
        texels: Vec<Rgb>,
        filter: TextureFilter,
        wrap: WrapMode,
    ) -> Result<Self, String> {
        if width == 0 || height == 0 || texels.len() != width.saturating_mul(height) {
            return Err(format!("{} texels for {width} x {height}", texels.len()));
        }
        if let Some(t) = texels.iter().find(|t| !t.is_finite()) {
            return Err(format!("texel {t} is not finite"));
        }
        Ok(Self {
            width,
            height,
            texels,
            filter,
            wrap,
        })
    }

    /// Width and height in texels.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// The largest channel of any texel.
    pub fn max_channel(&self) -> f32 {
        self.texels
            .iter()
            .map(|t| t.max_element())
            .fold(0.0, f32::max)
    }

    /// Texel (i, j) after the wrap mode takes it into the grid.
    fn texel(&self, i: i64, j: i64) -> Rgb {
        let wrap = |k: i64, n: usize| -> usize {
            let n = n as i64;
            (match self.wrap {
                WrapMode::Repeat => k.rem_euclid(n),
                WrapMode::Clamp => k.clamp(0, n - 1),
                WrapMode::Mirror => {
                    let k = k.rem_euclid(2 * n);
                    if k >= n {
                        2 * n - 1 - k
                    } else {
                        k
                    }
                }
            }) as usize
        };
        self.texels[wrap(j, self.height) * self.width + wrap(i, self.width)]
    }

    /// The value at `uv`.
    fn eval(&self, uv: Vec2) -> Rgb {
        let res = Vec2::new(self.width as f32, self.height as f32);
        match self.filter {
            TextureFilter::Nearest => {
                let p = (uv * res).floor();
                self.texel(p.x as i64, p.y as i64)
            }
            TextureFilter::Bilinear => {
                let x = uv * res - 0.5;
                let p = x.floor();
                let w = x - p;
                let (i, j) = (p.x as i64, p.y as i64);
                let top = self.texel(i, j) * (1.0 - w.x) + self.texel(i + 1, j) * w.x;
                let bottom = self.texel(i, j + 1) * (1.0 - w.x) + self.texel(i + 1, j + 1) * w.x;
                top * (1.0 - w.y) + bottom * w.y
            }
        }
    }
}

/// What a texture holds.
#[derive(Clone, Debug, PartialEq)]
pub enum TextureKind {
    /// `colors[0]` where the fractional parts of u and v lie on the same side of 1/2,
    /// `colors[1]` elsewhere.
    Checkerboard {
        /// The two colours.
        colors: [Rgb; 2],
    },
    /// A grid of texels, shared between the surfaces that use it.
    Bitmap(Arc<Bitmap>),
}

/// A texture and the map from surface coordinates to its own.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// What it holds.
    pub kind: TextureKind,
    /// Surface (u, v) to texture coordinates.
    pub to_uv: Affine2,
}

impl Texture {
    /// The value at surface coordinates `uv`.
    pub fn eval(&self, uv: Vec2) -> Rgb {
        let uv = self.to_uv.transform_point2(uv);
        match &self.kind {
            TextureKind::Checkerboard { colors } => {
                let f = uv - uv.floor();
                if (f.x > 0.5) == (f.y > 0.5) {
                    colors[0]
                } else {
                    colors[1]
                }
            }
            TextureKind::Bitmap(b) => b.eval(uv),
        }
    }

    /// The largest channel the texture takes anywhere.
    pub fn max_channel(&self) -> f32 {
        match &self.kind {
            TextureKind::Checkerboard { colors } => colors[0].max(colors[1]).max_element(),
            TextureKind::Bitmap(b) => b.max_channel(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn bitmap(filter: TextureFilter, wrap: WrapMode) -> Bitmap {
        // 2 x 2: red, green / blue, white.
        let texels = vec![Vec3::X, Vec3::Y, Vec3::Z, Vec3::ONE];
        Bitmap::new(2, 2, texels, filter, wrap).unwrap()
    }

    #[test]
    fn a_checkerboard_alternates_by_halves() {
        let t = Texture {
            kind: TextureKind::Checkerboard {
                colors: [Vec3::ONE, Vec3::ZERO],
            },
            to_uv: Affine2::from_scale(Vec2::splat(4.0)),
        };
        // (0.1, 0.1) -> (0.4, 0.4): both halves low, colour 0.
        assert_eq!(t.eval(Vec2::new(0.1, 0.1)), Vec3::ONE);
        // (0.2, 0.1) -> (0.8, 0.4): colour 1; and one square further, colour 0 again.
        assert_eq!(t.eval(Vec2::new(0.2, 0.1)), Vec3::ZERO);
        assert_eq!(t.eval(Vec2::new(0.2, 0.2)), Vec3::ONE);
        assert_eq!(t.eval(Vec2::new(-0.05, 0.1)), Vec3::ZERO);
    }

    #[test]
    fn bitmaps_filter_and_wrap() {
        let b = bitmap(TextureFilter::Nearest, WrapMode::Repeat);
        // Row 0 at the top (v small): red at u < 1/2, green beyond.
        assert_eq!(b.eval(Vec2::new(0.2, 0.2)), Vec3::X);
        assert_eq!(b.eval(Vec2::new(0.7, 0.2)), Vec3::Y);
        assert_eq!(b.eval(Vec2::new(0.2, 0.8)), Vec3::Z);
        assert_eq!(b.eval(Vec2::new(1.2, -0.2)), Vec3::Z, "repeat");
        // Bilinear: at a texel centre its own value; midway, the mean of two.
        let b = bitmap(TextureFilter::Bilinear, WrapMode::Clamp);
        assert!((b.eval(Vec2::new(0.25, 0.25)) - Vec3::X).length() < 1e-6);
        assert!((b.eval(Vec2::new(0.5, 0.25)) - Vec3::new(0.5, 0.5, 0.0)).length() < 1e-6);
        // The centre of the four: their mean.
        assert!((b.eval(Vec2::new(0.5, 0.5)) - Vec3::splat(0.5)).length() < 1e-6);
        // Clamped beyond the edge centres: the edge texel.
        assert!((b.eval(Vec2::new(0.05, 0.25)) - Vec3::X).length() < 1e-6);
        // Repeat wraps the bilinear neighbour across the seam: u = 0 mixes the
        // first column with the last.
        let b = bitmap(TextureFilter::Bilinear, WrapMode::Repeat);
        assert!((b.eval(Vec2::new(0.0, 0.25)) - Vec3::new(0.5, 0.5, 0.0)).length() < 1e-6);
        // Mirror: the tile beyond u = 1 runs backward.
        let b = bitmap(TextureFilter::Nearest, WrapMode::Mirror);
        assert_eq!(b.eval(Vec2::new(1.2, 0.2)), Vec3::Y);
        assert_eq!(b.eval(Vec2::new(1.7, 0.2)), Vec3::X);
        assert!(Bitmap::new(
            2,
            2,
            vec![Vec3::ONE; 3],
            TextureFilter::Nearest,
            WrapMode::Clamp
        )
        .is_err());
        assert!(Bitmap::new(
            1,
            1,
            vec![Vec3::NAN],
            TextureFilter::Nearest,
            WrapMode::Clamp
        )
        .is_err());
    }
}
