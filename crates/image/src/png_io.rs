//! Tone-mapped PNG output.

use crate::{tonemap, ImageError, ToneMap};
use std::path::Path;

/// Writes `rgb` (linear, row-major, `width * height` pixels) as an 8-bit sRGB PNG;
/// another pixel count is an [`ImageError::BufferSize`].
pub fn write_png(
    path: &Path,
    width: usize,
    height: usize,
    rgb: &[[f32; 3]],
    exposure: f32,
    curve: ToneMap,
) -> Result<(), ImageError> {
    crate::check_len("write_png: rgb", rgb.len(), width, height, 1)?;
    let bytes: Vec<u8> = rgb
        .iter()
        .flat_map(|&c| tonemap(c, exposure, curve))
        .collect();
    write_rgb8("write_png: rgb", path, width, height, bytes)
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
    let size_error = |got| ImageError::BufferSize {
        what,
        expected: width * height * 3,
        got,
    };
    // Dimensions past u32 are refused as a size mismatch; `from_raw` checks the rest
    let (w, h) = (
        u32::try_from(width).map_err(|_| size_error(bytes.len()))?,
        u32::try_from(height).map_err(|_| size_error(bytes.len()))?,
    );
    let got = bytes.len();
    let img = image::RgbImage::from_raw(w, h, bytes).ok_or_else(|| size_error(got))?;
    voltrace_core::atomic::write_atomic(path, |w| {
        img.write_to(w, image::ImageFormat::Png)
            .map_err(std::io::Error::other)
    })
    .map_err(|e| ImageError::File {
        path: path.to_owned(),
        message: e.to_string(),
    })
}
