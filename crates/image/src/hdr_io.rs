//! Reading Radiance RGBE (.hdr) images, for environment maps.

use crate::ImageError;
use std::path::Path;

/// Reads a Radiance .hdr image: (width, height, interleaved RGB, top row first).
pub fn read_hdr_rgb(path: &Path) -> Result<(usize, usize, Vec<f32>), ImageError> {
    let err = |message: String| ImageError::File {
        path: path.to_owned(),
        message,
    };
    let reader = image::ImageReader::open(path)
        .map_err(|e| err(e.to_string()))?
        .with_guessed_format()
        .map_err(|e| err(e.to_string()))?;
    let image = reader.decode().map_err(|e| err(e.to_string()))?;
    let rgb = image.to_rgb32f();
    Ok((rgb.width() as usize, rgb.height() as usize, rgb.into_raw()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_written_hdr_reads_back() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sky.hdr");
        let pixels: Vec<image::Rgb<f32>> =
            (0..8).map(|i| image::Rgb([i as f32, 0.5, 2.0])).collect();
        let file = std::fs::File::create(&path).unwrap();
        image::codecs::hdr::HdrEncoder::new(file)
            .encode(&pixels, 4, 2)
            .unwrap();
        let (w, h, rgb) = read_hdr_rgb(&path).unwrap();
        assert_eq!((w, h, rgb.len()), (4, 2, 24));
        // RGBE keeps 8 bits of mantissa.
        assert!((rgb[3 * 5] - 5.0).abs() < 0.05 && (rgb[3 * 5 + 2] - 2.0).abs() < 0.02);
        assert!(read_hdr_rgb(&dir.path().join("none.hdr")).is_err());
    }
}
