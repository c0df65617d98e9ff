//! # voltrace-image
//!
//! Writing rendered images: a tone-mapped sRGB PNG (8-bit dithered or 16-bit, RGB or
//! RGBA) for looking at, and a linear HDR OpenEXR (RGBA, float32 or half, alpha =
//! 1 - transmittance, with its data and display windows) for compositing. Both are
//! written atomically: to a temporary file, then renamed into place.
//!
//! # Overview
//! - [`ToneMap`] (linear, filmic, AgX), [`tone_curve`] and [`tonemap`]: exposure, then
//!   the curve, then the sRGB transfer function; [`Exposure`] and [`auto_exposure`].
//! - [`encode_display`] ([`DisplayOptions`]: exposure, curve, dither, alpha, bit
//!   depth) and [`write_png_with`]; [`write_png`] for the common case.
//! - [`write_exr`], [`write_exr_layers`] (extra channels: depth, scattering parts,
//!   variance), [`write_exr_with`] ([`ExrOptions`]: windows, half, compression),
//!   [`read_exr_rgba`], [`read_exr_channel`], [`read_exr_windows`], and
//!   [`read_hdr_rgb`] (Radiance .hdr, for environment maps).
//! - [`image_errors`] and [`write_error_png`]: comparing a render with a reference.
//!
//! # Example
//! ```
//! use voltrace_image::{tonemap, ToneMap};
//! assert_eq!(tonemap([0.0; 3], 0.0, ToneMap::Linear), [0, 0, 0]);
//! assert_eq!(tonemap([1.0; 3], 0.0, ToneMap::Linear), [255, 255, 255]);
//! assert_eq!(tonemap([0.18; 3], 0.0, ToneMap::Filmic), [105, 105, 105]);
//! ```
#![deny(missing_docs)]

mod agx;
mod compare;
mod display;
mod exposure;
mod exr_io;
mod hdr_io;
mod png_io;
mod tonemap;

pub use compare::{image_errors, write_error_png, ImageErrors};
pub use display::{encode_display, BitDepth, DisplayImage, DisplayOptions, DisplayPixels};
pub use exposure::{auto_exposure, BadExposure, Exposure, MID_GREY};
pub use exr_io::{
    read_exr_channel, read_exr_channel_names, read_exr_rgba, read_exr_windows, write_exr,
    write_exr_layers, write_exr_with, write_exr_with_variance, ExrCompression, ExrOptions,
    ExrWindows, EXR_COMPRESSION_NAMES,
};
pub use hdr_io::read_hdr_rgb;
pub use png_io::{encode_png, write_display_png, write_png, write_png_with};
pub use tonemap::{
    aces_filmic, luminance, srgb_decode, srgb_encode, tone_curve, tonemap, ToneMap, UnknownToneMap,
    TONEMAP_NAMES,
};

use std::path::PathBuf;

/// `Ok` when `buffer` holds `per_pixel` values for each of `width * height` pixels,
/// else [`ImageError::BufferSize`] naming it `what`.
pub(crate) fn check_len(
    what: &'static str,
    got: usize,
    width: usize,
    height: usize,
    per_pixel: usize,
) -> Result<(), ImageError> {
    // A product that overflows fits no buffer
    let expected = width
        .checked_mul(height)
        .and_then(|n| n.checked_mul(per_pixel))
        .unwrap_or(usize::MAX);
    if got == expected {
        Ok(())
    } else {
        Err(ImageError::BufferSize {
            what,
            expected,
            got,
        })
    }
}

/// Errors writing or reading images.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ImageError {
    /// A buffer whose length does not fit the image's dimensions (or the other buffer
    /// it is compared with); nothing is written.
    #[error("{what}: {got} values, {expected} expected")]
    BufferSize {
        /// Which buffer (the function and argument).
        what: &'static str,
        /// The length the dimensions need.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// Fewer than three (RGB) values per pixel, where RGB is read.
    #[error("{what}: {channels} values per pixel, at least 3 (RGB) expected")]
    Channels {
        /// Which function.
        what: &'static str,
        /// The values per pixel given.
        channels: usize,
    },
    /// An I/O or encoder failure on a file.
    #[error("{}: {message}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// An encoder failure in memory.
    #[error("encoding {what}: {message}")]
    Encode {
        /// The format.
        what: &'static str,
        /// What went wrong.
        message: String,
    },
}
