//! Linear HDR OpenEXR output (RGBA float32, alpha = 1 - transmittance).

use crate::ImageError;
use exr::prelude::*;
use std::path::Path;

/// Writes interleaved RGBA (`width * height * 4` floats, row-major) as an OpenEXR file.
pub fn write_exr(
    path: &Path,
    width: usize,
    height: usize,
    rgba: &[f32],
) -> std::result::Result<(), ImageError> {
    assert_eq!(rgba.len(), width * height * 4, "write_exr: value count");
    let channels = SpecificChannels::rgba(|Vec2(x, y): Vec2<usize>| {
        let i = (y * width + x) * 4;
        (rgba[i], rgba[i + 1], rgba[i + 2], rgba[i + 3])
    });
    let image = Image::from_channels((width, height), channels);
    voltrace_core::atomic::write_atomic(path, |w| {
        image.write().to_buffered(w).map_err(std::io::Error::other)
    })
    .map_err(|e| ImageError::File {
        path: path.to_owned(),
        message: e.to_string(),
    })
}

/// Reads the RGBA channels of an OpenEXR file: (width, height, interleaved RGBA).
pub fn read_exr_rgba(path: &Path) -> std::result::Result<(usize, usize, Vec<f32>), ImageError> {
    let image = read_first_rgba_layer_from_file(
        path,
        |resolution, _| {
            (
                resolution.width(),
                vec![0f32; resolution.width() * resolution.height() * 4],
            )
        },
        |(width, data), Vec2(x, y), (r, g, b, a): (f32, f32, f32, f32)| {
            let i = (y * *width + x) * 4;
            data[i..i + 4].copy_from_slice(&[r, g, b, a]);
        },
    )
    .map_err(|e| ImageError::File {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    let size = image.layer_data.size;
    Ok((
        size.width(),
        size.height(),
        image.layer_data.channel_data.pixels.1,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exr_round_trip_keeps_linear_values() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.exr");
        let rgba: Vec<f32> = (0..3 * 2 * 4).map(|i| i as f32 * 0.25 + 1e-3).collect();
        write_exr(&p, 3, 2, &rgba).unwrap();
        let (w, h, back) = read_exr_rgba(&p).unwrap();
        assert_eq!((w, h), (3, 2));
        assert_eq!(back, rgba);
    }

    #[test]
    fn png_is_written_and_unwritable_path_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.png");
        crate::write_png(&p, 2, 1, &[[0.0; 3], [1.0; 3]], 0.0, crate::ToneMap::Filmic).unwrap();
        assert!(std::fs::metadata(&p).unwrap().len() > 0);
        let bad = dir.path().join("no/such/dir/a.png");
        let e = crate::write_png(&bad, 1, 1, &[[0.0; 3]], 0.0, crate::ToneMap::Clamp).unwrap_err();
        assert!(e.to_string().contains("a.png"));
    }
}
