//! Display images as PNG bytes in memory, for the socket.

use image::ImageEncoder as _;
use voltrace_image::{DisplayOptions, DisplayPixels};

/// The PNG (8-bit sRGB, fast compression) of linear `rgb` by `options`.
pub fn png_of(width: usize, height: usize, rgb: &[[f32; 3]], options: &DisplayOptions) -> Vec<u8> {
    let options = DisplayOptions {
        depth: voltrace_image::BitDepth::Eight,
        ..*options
    };
    let image = voltrace_image::encode_display(width, height, rgb, None, &options)
        .expect("a film's buffers have its size");
    let DisplayPixels::U8(pixels) = image.pixels else {
        unreachable!("8-bit display images hold bytes")
    };
    let colour = if image.channels == 4 {
        image::ExtendedColorType::Rgba8
    } else {
        image::ExtendedColorType::Rgb8
    };
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new_with_quality(
        &mut out,
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::Sub,
    )
    .write_image(&pixels, width as u32, height as u32, colour)
    .expect("encoding a PNG in memory cannot fail");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_png_decodes_to_its_pixels() {
        let rgb = vec![[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]];
        let options = DisplayOptions {
            curve: voltrace_image::ToneMap::Linear,
            dither: false,
            ..DisplayOptions::default()
        };
        let png = png_of(2, 1, &rgb, &options);
        let back = image::load_from_memory(&png).unwrap().to_rgb8();
        assert_eq!(back.as_raw(), &vec![0, 0, 0, 255, 255, 255]);
    }
}
