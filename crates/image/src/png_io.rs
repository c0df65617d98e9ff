//! Tone-mapped PNG output: 8-bit (dithered) or 16-bit sRGB, RGB or RGBA.

use crate::{
    encode_display, DisplayImage, DisplayOptions, DisplayPixels, Exposure, ImageError, ToneMap,
};
use std::io::Write;
use std::path::Path;

/// Writes `rgb` (linear, row-major, `width * height` pixels) as an 8-bit sRGB PNG,
/// exposed by `exposure` stops, through `curve`, dithered; another pixel count is an
/// [`ImageError::BufferSize`]. [`write_png_with`] takes alpha and the other options.
pub fn write_png(
    path: &Path,
    width: usize,
    height: usize,
    rgb: &[[f32; 3]],
    exposure: f32,
    curve: ToneMap,
) -> Result<(), ImageError> {
    crate::check_len("write_png: rgb", rgb.len(), width, height, 1)?;
    let options = DisplayOptions {
        exposure: Exposure::fixed(exposure),
        curve,
        ..DisplayOptions::default()
    };
    write_png_with(path, width, height, rgb, None, &options).map(|_| ())
}

/// Writes `rgb` (linear) and, with `options.alpha`, `alpha` as a PNG by
/// [`encode_display`]; returns the exposure applied, in stops.
pub fn write_png_with(
    path: &Path,
    width: usize,
    height: usize,
    rgb: &[[f32; 3]],
    alpha: Option<&[f32]>,
    options: &DisplayOptions,
) -> Result<f32, ImageError> {
    let image = encode_display(width, height, rgb, alpha, options)?;
    write_display_png(path, &image)?;
    Ok(image.stops)
}

/// Writes a display image as a PNG (8 or 16 bits, RGB or RGBA), atomically.
pub fn write_display_png(path: &Path, image: &DisplayImage) -> Result<(), ImageError> {
    let bytes = encode_png(image)?;
    voltrace_core::atomic::write_atomic(path, |w| w.write_all(&bytes)).map_err(|e| {
        ImageError::File {
            path: path.to_owned(),
            message: e.to_string(),
        }
    })
}

/// A display image as the bytes of a PNG file (for Jupyter, a web page).
pub fn encode_png(image: &DisplayImage) -> Result<Vec<u8>, ImageError> {
    let what = "encode_png: pixels";
    let (width, height, channels) = (image.width, image.height, image.channels);
    let got = match &image.pixels {
        DisplayPixels::U8(v) => v.len(),
        DisplayPixels::U16(v) => v.len(),
    };
    crate::check_len(what, got, width, height, channels)?;
    let size_error = || ImageError::BufferSize {
        what,
        expected: width * height * channels,
        got,
    };
    // Dimensions past u32 are refused as a size mismatch; `from_raw` checks the rest
    let (w, h) = (
        u32::try_from(width).map_err(|_| size_error())?,
        u32::try_from(height).map_err(|_| size_error())?,
    );
    let dynamic: image::DynamicImage = match (&image.pixels, channels) {
        (DisplayPixels::U8(v), 3) => image::RgbImage::from_raw(w, h, v.clone())
            .ok_or_else(size_error)?
            .into(),
        (DisplayPixels::U8(v), 4) => image::RgbaImage::from_raw(w, h, v.clone())
            .ok_or_else(size_error)?
            .into(),
        (DisplayPixels::U16(v), 3) => {
            image::ImageBuffer::<image::Rgb<u16>, _>::from_raw(w, h, v.clone())
                .ok_or_else(size_error)?
                .into()
        }
        (DisplayPixels::U16(v), 4) => {
            image::ImageBuffer::<image::Rgba<u16>, _>::from_raw(w, h, v.clone())
                .ok_or_else(size_error)?
                .into()
        }
        (_, c) => return Err(ImageError::Channels { what, channels: c }),
    };
    let mut bytes = std::io::Cursor::new(Vec::new());
    dynamic
        .write_to(&mut bytes, image::ImageFormat::Png)
        .map_err(|e| ImageError::Encode {
            what: "PNG",
            message: e.to_string(),
        })?;
    Ok(bytes.into_inner())
}

/// Writes 8-bit RGB bytes (row-major) as a PNG, atomically; `what` names the caller in
/// the error if the byte count does not fit the dimensions.
pub(crate) fn write_rgb8(
    what: &'static str,
    path: &Path,
    width: usize,
    height: usize,
    bytes: Vec<u8>,
) -> Result<(), ImageError> {
    crate::check_len(what, bytes.len(), width, height, 3)?;
    write_display_png(
        path,
        &DisplayImage {
            width,
            height,
            channels: 3,
            pixels: DisplayPixels::U8(bytes),
            stops: 0.0,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::BitDepth;

    #[test]
    fn rgba_and_16_bit_pngs_read_back() {
        let dir = tempfile::tempdir().unwrap();
        let rgb = [[0.0f32; 3], [0.2; 3], [1.0, 0.5, 0.0], [4.0; 3]];
        let alpha = [0.0f32, 0.5, 1.0, 1.0];
        let p = dir.path().join("a.png");
        let o = DisplayOptions {
            alpha: true,
            ..DisplayOptions::default()
        };
        write_png_with(&p, 2, 2, &rgb, Some(&alpha), &o).unwrap();
        let back = image::open(&p).unwrap();
        assert_eq!(back.color(), image::ColorType::Rgba8);
        assert_eq!(back.to_rgba8().get_pixel(0, 0).0, [0, 0, 0, 0]);
        assert_eq!(back.to_rgba8().get_pixel(1, 0).0[3], 128);
        let p16 = dir.path().join("b.png");
        let o = DisplayOptions {
            depth: BitDepth::Sixteen,
            ..DisplayOptions::default()
        };
        write_png_with(&p16, 2, 2, &rgb, None, &o).unwrap();
        let back = image::open(&p16).unwrap();
        assert_eq!(back.color(), image::ColorType::Rgb16);
        assert!(back.to_rgb16().get_pixel(1, 1).0[0] > 60000);
    }
}
