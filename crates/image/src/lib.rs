//! # voltrace-image
//!
//! Writing rendered images: a tone-mapped 8-bit sRGB PNG for looking at, and a linear
//! HDR OpenEXR (RGBA, float32, alpha = 1 - transmittance) for compositing. Both are
//! written atomically: to a temporary file, then renamed into place.
//!
//! # Overview
//! - [`ToneMap`] and [`tonemap`]: exposure, then a filmic curve or a clamp, then the sRGB
//!   transfer function.
//! - [`write_png`], [`write_exr`], [`write_exr_layers`] (extra channels: depth,
//!   scattering parts, variance), [`read_exr_rgba`], [`read_exr_channel`], and
//!   [`read_hdr_rgb`] (Radiance .hdr, for environment maps).
//! - [`image_errors`] and [`write_error_png`]: comparing a render with a reference.
//!
//! # Example
//! ```
//! use voltrace_image::{tonemap, ToneMap};
//! assert_eq!(tonemap([0.0; 3], 0.0, ToneMap::Clamp), [0, 0, 0]);
//! assert_eq!(tonemap([1.0; 3], 0.0, ToneMap::Clamp), [255, 255, 255]);
//! ```
#![deny(missing_docs)]

mod compare;
mod exr_io;
mod hdr_io;
mod png_io;
mod tonemap;

pub use compare::{image_errors, write_error_png, ImageErrors};
pub use exr_io::{
    read_exr_channel, read_exr_channel_names, read_exr_rgba, write_exr, write_exr_layers,
    write_exr_with_variance,
};
pub use hdr_io::read_hdr_rgb;
pub use png_io::write_png;
pub use tonemap::{tonemap, ToneMap};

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
}
