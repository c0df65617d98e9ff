//! Tone-mapped PNG output.

use crate::{tonemap, ImageError, ToneMap};
use std::path::Path;

/// Writes `rgb` (linear, row-major, `width * height` pixels) as an 8-bit sRGB PNG.
pub fn write_png(
    path: &Path,
    width: usize,
    height: usize,
    rgb: &[[f32; 3]],
    exposure: f32,
    curve: ToneMap,
) -> Result<(), ImageError> {
    assert_eq!(rgb.len(), width * height, "write_png: pixel count");
    let bytes: Vec<u8> = rgb
        .iter()
        .flat_map(|&c| tonemap(c, exposure, curve))
        .collect();
    write_rgb8(path, width, height, bytes)
}

/// Writes 8-bit RGB bytes (row-major) as a PNG, atomically.
pub(crate) fn write_rgb8(
    path: &Path,
    width: usize,
    height: usize,
    bytes: Vec<u8>,
) -> Result<(), ImageError> {
    let img = image::RgbImage::from_raw(width as u32, height as u32, bytes)
        .expect("buffer size matches the dimensions");
    voltrace_core::atomic::write_atomic(path, |w| {
        img.write_to(w, image::ImageFormat::Png)
            .map_err(std::io::Error::other)
    })
    .map_err(|e| ImageError::File {
        path: path.to_owned(),
        message: e.to_string(),
    })
}
