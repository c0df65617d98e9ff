//! Image comparison: error metrics of a test image against a reference, and a
//! false-colour picture of where they differ.

use crate::ImageError;
use std::path::Path;

/// Error of an image against a reference (RGB, per channel pooled).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageErrors {
    /// Root mean square error.
    pub rmse: f64,
    /// RMSE divided by the reference's mean.
    pub relative_rmse: f64,
    /// Mean of |test - ref| / ref over values where ref exceeds 1% of its mean.
    pub mean_relative_error: f64,
    /// Mean of the test image.
    pub mean_test: f64,
    /// Mean of the reference.
    pub mean_reference: f64,
}

/// Compares interleaved RGB(A) buffers with `channels` values per pixel (RGB used).
/// Buffers of different lengths, or not whole pixels, are an
/// [`ImageError::BufferSize`]; fewer than 3 channels an [`ImageError::Channels`].
pub fn image_errors(
    test: &[f32],
    reference: &[f32],
    channels: usize,
) -> Result<ImageErrors, ImageError> {
    check_buffers("image_errors", test, reference, channels)?;
    let pix = |b: &[f32]| -> Vec<f64> {
        b.chunks(channels)
            .flat_map(|p| p[..3].iter().map(|&v| v as f64))
            .collect()
    };
    let (t, r) = (pix(test), pix(reference));
    let n = t.len() as f64;
    let mean_reference = r.iter().sum::<f64>() / n;
    let mean_test = t.iter().sum::<f64>() / n;
    let rmse = (t
        .iter()
        .zip(&r)
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f64>()
        / n)
        .sqrt();
    let floor = 0.01 * mean_reference;
    let (mut sum, mut count) = (0.0, 0usize);
    for (a, b) in t.iter().zip(&r) {
        if *b > floor {
            sum += (a - b).abs() / b;
            count += 1;
        }
    }
    Ok(ImageErrors {
        rmse,
        relative_rmse: if mean_reference > 0.0 {
            rmse / mean_reference
        } else {
            f64::NAN
        },
        mean_relative_error: if count > 0 {
            sum / count as f64
        } else {
            f64::NAN
        },
        mean_test,
        mean_reference,
    })
}

/// `Ok` when `test` and `reference` are the same number of whole pixels of `channels`
/// (at least 3) values; the error names `what`.
fn check_buffers(
    what: &'static str,
    test: &[f32],
    reference: &[f32],
    channels: usize,
) -> Result<(), ImageError> {
    if channels < 3 {
        return Err(ImageError::Channels { what, channels });
    }
    if test.len() != reference.len() {
        return Err(ImageError::BufferSize {
            what,
            expected: reference.len(),
            got: test.len(),
        });
    }
    if !test.len().is_multiple_of(channels) {
        return Err(ImageError::BufferSize {
            what,
            expected: test.len() - test.len() % channels,
            got: test.len(),
        });
    }
    Ok(())
}

/// Writes a false-colour PNG of the signed error (test - reference) per pixel, scaled so
/// that +-`scale` (in units of the reference's mean) saturate: blue where the test is
/// too dark, red where too bright, white where they agree. Buffers that do not hold
/// `width * height` pixels of `channels` (at least 3) values are an error, as for
/// [`image_errors`].
pub fn write_error_png(
    path: &Path,
    width: usize,
    height: usize,
    test: &[f32],
    reference: &[f32],
    channels: usize,
    scale: f64,
) -> Result<(), ImageError> {
    // Same-sized buffers of whole pixels, as many as the dimensions say
    check_buffers("write_error_png", test, reference, channels)?;
    crate::check_len("write_error_png: test", test.len(), width, height, channels)?;
    let mean = image_errors(test, reference, channels)?
        .mean_reference
        .max(1e-30);
    let bytes: Vec<u8> = test
        .chunks(channels)
        .zip(reference.chunks(channels))
        .flat_map(|(a, b)| {
            let lum = |p: &[f32]| (0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]) as f64;
            let e = ((lum(a) - lum(b)) / (mean * scale)).clamp(-1.0, 1.0);
            let fade = |x: f64| (255.0 * (1.0 - x.abs())).round() as u8;
            if e >= 0.0 {
                [255, fade(e), fade(e)]
            } else {
                [fade(e), fade(e), 255]
            }
        })
        .collect();
    crate::png_io::write_rgb8("write_error_png", path, width, height, bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_of_known_differences() {
        let reference = vec![1.0f32, 1.0, 1.0, 1.0, 3.0, 3.0, 3.0, 1.0];
        let same = image_errors(&reference, &reference, 4).unwrap();
        assert_eq!((same.rmse, same.mean_relative_error), (0.0, 0.0));
        // 10% too bright everywhere.
        let test: Vec<f32> = reference.iter().map(|v| v * 1.1).collect();
        let e = image_errors(&test, &reference, 4).unwrap();
        assert!((e.mean_relative_error - 0.1).abs() < 1e-6);
        let want_rmse = ((3.0 * 0.01 + 3.0 * 0.09) / 6.0f64).sqrt();
        assert!(
            (e.rmse - want_rmse).abs() < 1e-6 && (e.relative_rmse - want_rmse / 2.0).abs() < 1e-6
        );
    }

    #[test]
    fn wrong_buffers_are_errors() {
        let (four, eight) = ([1.0f32; 4], [1.0f32; 8]);
        let e = image_errors(&four, &eight, 4).unwrap_err();
        assert!(matches!(
            e,
            ImageError::BufferSize {
                expected: 8,
                got: 4,
                ..
            }
        ));
        assert_eq!(e.to_string(), "image_errors: 4 values, 8 expected");
        assert!(matches!(
            image_errors(&eight[..6], &eight[..6], 4),
            Err(ImageError::BufferSize { .. })
        ));
        assert!(matches!(
            image_errors(&eight, &eight, 2),
            Err(ImageError::Channels { channels: 2, .. })
        ));
        assert!(matches!(
            image_errors(&eight, &eight, 0),
            Err(ImageError::Channels { channels: 0, .. })
        ));
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("e.png");
        for (w, h, t, r) in [
            (1, 1, &eight[..], &eight[..]),
            (2, 1, &four[..], &eight[..]),
        ] {
            let e = write_error_png(&p, w, h, t, r, 4, 0.5).unwrap_err();
            assert!(matches!(e, ImageError::BufferSize { .. }), "{e}");
        }
        assert!(!p.exists());
        write_error_png(&p, 2, 1, &eight, &eight, 4, 0.5).unwrap();
    }
}
