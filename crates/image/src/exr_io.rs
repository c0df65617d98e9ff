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

/// Writes RGBA plus a `variance` layer (channels `variance.R`, `variance.G`,
/// `variance.B`: the variance of each pixel's mean) as one OpenEXR file, atomically.
pub fn write_exr_with_variance(
    path: &Path,
    width: usize,
    height: usize,
    rgba: &[f32],
    variance_rgb: &[f32],
) -> std::result::Result<(), ImageError> {
    assert_eq!(
        rgba.len(),
        width * height * 4,
        "write_exr_with_variance: value count"
    );
    assert_eq!(
        variance_rgb.len(),
        width * height * 3,
        "write_exr_with_variance: variance count"
    );
    let plane = |src: &[f32], stride: usize, c: usize| -> Vec<f32> {
        src.iter().skip(c).step_by(stride).copied().collect()
    };
    let channels: Vec<AnyChannel<FlatSamples>> = vec![
        AnyChannel::new("R", FlatSamples::F32(plane(rgba, 4, 0))),
        AnyChannel::new("G", FlatSamples::F32(plane(rgba, 4, 1))),
        AnyChannel::new("B", FlatSamples::F32(plane(rgba, 4, 2))),
        AnyChannel::new("A", FlatSamples::F32(plane(rgba, 4, 3))),
        AnyChannel::new("variance.R", FlatSamples::F32(plane(variance_rgb, 3, 0))),
        AnyChannel::new("variance.G", FlatSamples::F32(plane(variance_rgb, 3, 1))),
        AnyChannel::new("variance.B", FlatSamples::F32(plane(variance_rgb, 3, 2))),
    ];
    let layer = Layer::new(
        (width, height),
        LayerAttributes::default(),
        Encoding::FAST_LOSSLESS,
        AnyChannels::sort(channels.into()),
    );
    let image = Image::from_layer(layer);
    voltrace_core::atomic::write_atomic(path, |w| {
        image.write().to_buffered(w).map_err(std::io::Error::other)
    })
    .map_err(|e| ImageError::File {
        path: path.to_owned(),
        message: e.to_string(),
    })
}

/// Reads a named f32 channel of an OpenEXR file's first layer: (width, height, values).
pub fn read_exr_channel(
    path: &Path,
    name: &str,
) -> std::result::Result<(usize, usize, Vec<f32>), ImageError> {
    let err = |message: String| ImageError::File {
        path: path.to_owned(),
        message,
    };
    let image = read_all_flat_layers_from_file(path).map_err(|e| err(e.to_string()))?;
    let layer = image
        .layer_data
        .first()
        .ok_or_else(|| err("no layers".into()))?;
    let channel = layer
        .channel_data
        .list
        .iter()
        .find(|c| c.name == *name)
        .ok_or_else(|| err(format!("no channel named {name}")))?;
    let values: Vec<f32> = channel.sample_data.values_as_f32().collect();
    Ok((layer.size.width(), layer.size.height(), values))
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
    fn variance_layer_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("v.exr");
        let rgba: Vec<f32> = (0..2 * 2 * 4).map(|i| i as f32).collect();
        let var: Vec<f32> = (0..2 * 2 * 3).map(|i| 0.5 * i as f32).collect();
        write_exr_with_variance(&p, 2, 2, &rgba, &var).unwrap();
        let (_, _, back) = read_exr_rgba(&p).unwrap();
        assert_eq!(back, rgba);
        let (w, h, g) = read_exr_channel(&p, "variance.G").unwrap();
        assert_eq!((w, h), (2, 2));
        assert_eq!(g, vec![0.5, 2.0, 3.5, 5.0]);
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
