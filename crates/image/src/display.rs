//! Display images: linear radiance (and alpha) to 8- or 16-bit sRGB pixels, by the
//! exposure and the tone curve, with a deterministic dither for 8 bits.
//!
//! The dither adds, before rounding down, a value in [0, 1) of one 8-bit step that is
//! a hash of the pixel's position in the whole image and the channel: bands in smooth
//! gradients (fog, sky) become fine noise of at most one step, the mean is kept, exact
//! levels (0, 255) stay exact, and the bytes do not depend on threads or tiles.

use crate::tonemap::{srgb_encode, tone_curve};
use crate::{Exposure, ImageError, ToneMap};

/// Bits per PNG channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum BitDepth {
    /// 8 bits (dithered unless asked not to be).
    #[default]
    Eight,
    /// 16 bits (no dither: the steps are below what a display shows).
    Sixteen,
}

/// How linear radiance becomes display pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DisplayOptions {
    /// The exposure (fixed or automatic).
    pub exposure: Exposure,
    /// The tone curve.
    pub curve: ToneMap,
    /// Dither 8-bit output.
    pub dither: bool,
    /// Add an alpha channel (straight, not premultiplied).
    pub alpha: bool,
    /// Bits per channel.
    pub depth: BitDepth,
    /// The position of the first pixel in the whole image (a window's or tile's
    /// corner), so that the dither of a crop is that of the whole image.
    pub origin: [usize; 2],
}

impl Default for DisplayOptions {
    fn default() -> Self {
        Self {
            exposure: Exposure::default(),
            curve: ToneMap::default(),
            dither: true,
            alpha: false,
            depth: BitDepth::Eight,
            origin: [0, 0],
        }
    }
}

/// The samples of a display image, interleaved, row-major.
#[derive(Clone, Debug, PartialEq)]
pub enum DisplayPixels {
    /// 8-bit samples.
    U8(Vec<u8>),
    /// 16-bit samples.
    U16(Vec<u16>),
}

/// A display-referred image: sRGB-encoded samples, RGB or RGBA (straight alpha).
#[derive(Clone, Debug, PartialEq)]
pub struct DisplayImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// 3 (RGB) or 4 (RGBA).
    pub channels: usize,
    /// The samples.
    pub pixels: DisplayPixels,
    /// The exposure applied, in stops (the automatic one resolved).
    pub stops: f32,
}

/// Alpha below which a pixel's straight colour is black (dividing by it would only
/// amplify noise).
const MIN_ALPHA: f32 = 1e-6;

/// A hash of 32 bits (Wellons' lowbias32), well mixed in every bit.
fn hash32(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^ (x >> 16)
}

/// The dither offset in [0, 1) of channel `c` of pixel `(x, y)` of the whole image.
fn dither_offset(x: usize, y: usize, c: usize) -> f32 {
    let h = hash32((x as u32).wrapping_mul(0x9e37_79b9) ^ hash32((y as u32) ^ ((c as u32) << 30)));
    (h >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// An encoded value in [0, 1] as 8 bits: rounded, or with `dither` (an offset in
/// [0, 1)) rounded down.
fn quantize8(v: f32, dither: Option<f32>) -> u8 {
    let scaled = v.clamp(0.0, 1.0) * 255.0;
    match dither {
        // A value on a level (within rounding of the encoding) stays on it
        Some(_) if (scaled - scaled.round()).abs() < 1e-3 => scaled.round() as u8,
        Some(u) => (scaled + u).floor().min(255.0) as u8,
        None => (scaled + 0.5) as u8,
    }
}

/// Encodes `rgb` (linear, row-major, `width * height` pixels) and, with
/// `options.alpha`, `alpha` (one value per pixel; opaque when `None`) as a display
/// image. With alpha, the colour (premultiplied, as rendered) is divided by alpha
/// before the exposure and the curve: PNG stores straight colour, which viewers blend
/// over what is behind. The automatic exposure is that of the premultiplied image. A
/// buffer of another length is an [`ImageError::BufferSize`].
pub fn encode_display(
    width: usize,
    height: usize,
    rgb: &[[f32; 3]],
    alpha: Option<&[f32]>,
    options: &DisplayOptions,
) -> Result<DisplayImage, ImageError> {
    crate::check_len("encode_display: rgb", rgb.len(), width, height, 1)?;
    if let Some(a) = alpha {
        crate::check_len("encode_display: alpha", a.len(), width, height, 1)?;
    }
    let stops = options.exposure.stops_for(rgb);
    let k = stops.exp2();
    let channels = if options.alpha { 4 } else { 3 };
    let [ox, oy] = options.origin;
    // The encoded values of each pixel, in [0, 1], then each sample quantized
    let encoded = rgb.iter().enumerate().map(|(i, c)| {
        // Alpha in [0, 1] (NaN 0); straight colour where it is asked for
        let a = alpha.map_or(1.0, |a| if a[i] > 0.0 { a[i].min(1.0) } else { 0.0 });
        let colour = if !options.alpha {
            *c
        } else if a > MIN_ALPHA {
            c.map(|v| v / a)
        } else {
            [0.0; 3]
        };
        let s = tone_curve(colour.map(|v| v * k), options.curve).map(srgb_encode);
        (i, [s[0], s[1], s[2], a])
    });
    let pixels = match options.depth {
        BitDepth::Eight => {
            let mut out = Vec::with_capacity(rgb.len() * channels);
            for (i, v) in encoded {
                let (x, y) = (ox + i % width.max(1), oy + i / width.max(1));
                for (c, &s) in v[..channels].iter().enumerate() {
                    let d = options.dither.then(|| dither_offset(x, y, c));
                    out.push(quantize8(s, d));
                }
            }
            DisplayPixels::U8(out)
        }
        BitDepth::Sixteen => DisplayPixels::U16(
            encoded
                .flat_map(|(_, v)| {
                    v.into_iter()
                        .take(channels)
                        .map(|s| (s.clamp(0.0, 1.0) * 65535.0 + 0.5) as u16)
                })
                .collect(),
        ),
    };
    Ok(DisplayImage {
        width,
        height,
        channels,
        pixels,
        stops,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eight(img: &DisplayImage) -> &[u8] {
        match &img.pixels {
            DisplayPixels::U8(v) => v,
            DisplayPixels::U16(_) => panic!("16-bit"),
        }
    }

    /// A slow horizontal ramp of linear values, `w` pixels wide, `h` high.
    fn ramp(w: usize, h: usize, from: f32, to: f32) -> Vec<[f32; 3]> {
        (0..w * h)
            .map(|i| [from + (to - from) * (i % w) as f32 / (w - 1) as f32; 3])
            .collect()
    }

    #[test]
    fn dither_keeps_the_mean_and_exact_levels() {
        let linear = ToneMap::Linear;
        let opts = DisplayOptions {
            curve: linear,
            ..DisplayOptions::default()
        };
        // A flat field between two 8-bit levels: dithered, its mean is its value
        let v = 0.3f32;
        let flat = vec![[v; 3]; 64 * 64];
        let img = encode_display(64, 64, &flat, None, &opts).unwrap();
        let bytes = eight(&img);
        let mean = bytes.iter().map(|&b| b as f64).sum::<f64>() / bytes.len() as f64;
        let want = srgb_encode(v) as f64 * 255.0;
        assert!((mean - want).abs() < 0.02, "{mean} vs {want}");
        let levels: std::collections::BTreeSet<u8> = bytes.iter().copied().collect();
        assert_eq!(levels.len(), 2, "{levels:?}");
        // Without dither the field is one level; black and white stay exact dithered
        let plain = DisplayOptions {
            dither: false,
            ..opts
        };
        let img = encode_display(64, 64, &flat, None, &plain).unwrap();
        assert!(eight(&img).iter().all(|&b| b == eight(&img)[0]));
        for (value, byte) in [(0.0, 0u8), (1.0, 255)] {
            let img = encode_display(8, 8, &[[value; 3]; 64], None, &opts).unwrap();
            assert!(eight(&img).iter().all(|&b| b == byte));
        }
    }

    #[test]
    fn dither_breaks_bands_into_noise() {
        // A fog-like ramp over 3 levels in 300 pixels: undithered, 3 flat bands whose
        // steps are off the ramp by up to half a level; dithered, the local mean (over
        // 10 columns of 64 rows) follows the ramp
        let (w, h) = (300, 64);
        let lo = crate::tonemap::srgb_decode(100.0 / 255.0);
        let hi = crate::tonemap::srgb_decode(103.0 / 255.0);
        let img = ramp(w, h, lo, hi);
        let want: Vec<f64> = (0..w)
            .map(|x| f64::from(srgb_encode(img[x][0])) * 255.0)
            .collect();
        let worst = |bytes: &[u8]| {
            let mut worst = 0.0f64;
            for block in 0..w / 10 {
                let xs = block * 10..block * 10 + 10;
                let mean = xs
                    .clone()
                    .flat_map(|x| (0..h).map(move |y| f64::from(bytes[(y * w + x) * 3])))
                    .sum::<f64>()
                    / (10 * h) as f64;
                let target = xs.map(|x| want[x]).sum::<f64>() / 10.0;
                worst = worst.max((mean - target).abs());
            }
            worst
        };
        let opts = DisplayOptions {
            curve: ToneMap::Linear,
            ..DisplayOptions::default()
        };
        let dithered = encode_display(w, h, &img, None, &opts).unwrap();
        let plain = DisplayOptions {
            dither: false,
            ..opts
        };
        let banded = encode_display(w, h, &img, None, &plain).unwrap();
        let (d, b) = (worst(eight(&dithered)), worst(eight(&banded)));
        assert!(d < 0.12 && b > 0.4, "dithered {d}, banded {b}");
    }

    #[test]
    fn a_crop_dithers_as_the_whole_image() {
        let (w, h) = (20, 10);
        let img = ramp(w, h, 0.01, 0.2);
        let opts = DisplayOptions::default();
        let whole = encode_display(w, h, &img, None, &opts).unwrap();
        // The window x 5..15, y 3..8
        let crop: Vec<[f32; 3]> = (3..8)
            .flat_map(|y| (5..15).map(move |x| (x, y)))
            .map(|(x, y)| img[y * w + x])
            .collect();
        let part = encode_display(
            10,
            5,
            &crop,
            None,
            &DisplayOptions {
                origin: [5, 3],
                ..opts
            },
        )
        .unwrap();
        for y in 0..5 {
            for x in 0..10 {
                let a = &eight(&part)[(y * 10 + x) * 3..][..3];
                let b = &eight(&whole)[((y + 3) * w + x + 5) * 3..][..3];
                assert_eq!(a, b, "{x},{y}");
            }
        }
    }

    #[test]
    fn alpha_is_straight_and_sixteen_bits_are_finer() {
        let opts = DisplayOptions {
            curve: ToneMap::Linear,
            alpha: true,
            dither: false,
            ..DisplayOptions::default()
        };
        // Premultiplied 0.25 at alpha 0.5 is straight 0.5
        let rgb = [[0.25f32; 3], [0.0; 3], [0.5; 3]];
        let alpha = [0.5f32, 0.0, 1.0];
        let img = encode_display(3, 1, &rgb, Some(&alpha), &opts).unwrap();
        assert_eq!(img.channels, 4);
        let b = eight(&img);
        let straight = (srgb_encode(0.5) * 255.0 + 0.5) as u8;
        assert_eq!(&b[..4], &[straight, straight, straight, 128]);
        assert_eq!(&b[4..8], &[0, 0, 0, 0]);
        assert_eq!(&b[8..], &[straight, straight, straight, 255]);
        let sixteen = DisplayOptions {
            depth: BitDepth::Sixteen,
            alpha: false,
            ..opts
        };
        let img = encode_display(3, 1, &rgb, None, &sixteen).unwrap();
        let DisplayPixels::U16(v) = &img.pixels else {
            panic!("8-bit")
        };
        assert_eq!(v.len(), 9);
        let want = srgb_encode(0.5) * 65535.0;
        assert!((v[6] as f32 - want).abs() <= 0.5, "{} vs {want}", v[6]);
        let e = encode_display(2, 2, &rgb, None, &opts).unwrap_err();
        assert_eq!(e.to_string(), "encode_display: rgb: 3 values, 4 expected");
        let e = encode_display(3, 1, &rgb, Some(&[1.0]), &opts).unwrap_err();
        assert!(e.to_string().contains("alpha"));
    }

    #[test]
    fn automatic_exposure_is_reported() {
        let opts = DisplayOptions {
            exposure: Exposure {
                stops: 0.0,
                auto: true,
            },
            ..DisplayOptions::default()
        };
        let img = encode_display(2, 1, &[[0.045; 3]; 2], None, &opts).unwrap();
        assert!((img.stops - 2.0).abs() < 1e-4);
    }
}
