//! Linear HDR OpenEXR output (RGBA float32, alpha = 1 - transmittance).

use crate::ImageError;
use exr::prelude::*;
use std::path::Path;

/// Writes interleaved RGBA (`width * height * 4` floats, row-major) as an OpenEXR file;
/// another length is an [`ImageError::BufferSize`].
pub fn write_exr(
    path: &Path,
    width: usize,
    height: usize,
    rgba: &[f32],
) -> std::result::Result<(), ImageError> {
    crate::check_len("write_exr: rgba", rgba.len(), width, height, 4)?;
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
/// `variance.B`: the variance of each pixel's mean) as one OpenEXR file, atomically;
/// a variance buffer of other than `width * height * 3` values is an
/// [`ImageError::BufferSize`].
pub fn write_exr_with_variance(
    path: &Path,
    width: usize,
    height: usize,
    rgba: &[f32],
    variance_rgb: &[f32],
) -> std::result::Result<(), ImageError> {
    crate::check_len(
        "write_exr_with_variance: variance_rgb",
        variance_rgb.len(),
        width,
        height,
        3,
    )?;
    let plane =
        |c: usize| -> Vec<f32> { variance_rgb.iter().skip(c).step_by(3).copied().collect() };
    let (r, g, b) = (plane(0), plane(1), plane(2));
    write_exr_layers(
        path,
        width,
        height,
        rgba,
        &[("variance.R", &r), ("variance.G", &g), ("variance.B", &b)],
    )
}

/// Writes RGBA and any number of extra f32 channels (`(name, one value per pixel,
/// row-major)`, named `layer.channel` after OpenEXR's convention, e.g. `Z`,
/// `single.R`, `transmittance.Y`) as one OpenEXR file (one part, zip-compressed,
/// lossless), atomically. Channel names must be distinct and not `R`, `G`, `B` or
/// `A`; an error names the offending channel.
pub fn write_exr_layers(
    path: &Path,
    width: usize,
    height: usize,
    rgba: &[f32],
    channels: &[(&str, &[f32])],
) -> std::result::Result<(), ImageError> {
    let err = |message: String| ImageError::File {
        path: path.to_owned(),
        message,
    };
    if Some(rgba.len()) != width.checked_mul(height).and_then(|n| n.checked_mul(4)) {
        return Err(err(format!(
            "{} RGBA values for {width} x {height} pixels",
            rgba.len()
        )));
    }
    let mut names: Vec<&str> = vec!["R", "G", "B", "A"];
    for (name, values) in channels {
        if name.is_empty() || names.contains(name) {
            return Err(err(format!("channel \"{name}\": empty or given twice")));
        }
        if Some(values.len()) != width.checked_mul(height) {
            return Err(err(format!(
                "channel \"{name}\": {} values for {width} x {height} pixels",
                values.len()
            )));
        }
        names.push(name);
    }
    let plane = |c: usize| -> Vec<f32> { rgba.iter().skip(c).step_by(4).copied().collect() };
    let mut list: Vec<AnyChannel<FlatSamples>> = ["R", "G", "B", "A"]
        .iter()
        .enumerate()
        .map(|(c, n)| AnyChannel::new(*n, FlatSamples::F32(plane(c))))
        .collect();
    for (name, values) in channels {
        list.push(AnyChannel::new(*name, FlatSamples::F32(values.to_vec())));
    }
    let layer = Layer::new(
        (width, height),
        LayerAttributes::default(),
        Encoding::FAST_LOSSLESS,
        AnyChannels::sort(list.into()),
    );
    let image = Image::from_layer(layer);
    voltrace_core::atomic::write_atomic(path, |w| {
        image.write().to_buffered(w).map_err(std::io::Error::other)
    })
    .map_err(|e| err(e.to_string()))
}

/// The names of the channels of an OpenEXR file's first layer, sorted.
pub fn read_exr_channel_names(path: &Path) -> std::result::Result<Vec<String>, ImageError> {
    let image = read_all_flat_layers_from_file(path).map_err(|e| ImageError::File {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    Ok(image
        .layer_data
        .first()
        .map(|l| {
            l.channel_data
                .list
                .iter()
                .map(|c| c.name.to_string())
                .collect()
        })
        .unwrap_or_default())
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
    fn extra_layers_round_trip_and_bad_channels_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("l.exr");
        let rgba: Vec<f32> = (0..3 * 2 * 4).map(|i| i as f32 * 0.5).collect();
        let z = [1.5, f32::INFINITY, 2.0, 0.25, 1e-3, 7.0];
        let single = [0.1f32, 0.2, 0.3, 0.4, 0.5, 0.6];
        write_exr_layers(&p, 3, 2, &rgba, &[("Z", &z), ("single.R", &single)]).unwrap();
        assert_eq!(read_exr_rgba(&p).unwrap().2, rgba);
        assert_eq!(read_exr_channel(&p, "Z").unwrap(), (3, 2, z.to_vec()));
        assert_eq!(read_exr_channel(&p, "single.R").unwrap().2, single.to_vec());
        assert_eq!(
            read_exr_channel_names(&p).unwrap(),
            ["A", "B", "G", "R", "Z", "single.R"]
        );
        let bad = |c: &[(&str, &[f32])]| {
            write_exr_layers(&dir.path().join("bad.exr"), 3, 2, &rgba, c)
                .unwrap_err()
                .to_string()
        };
        assert!(bad(&[("Z", &z[..5])]).contains("channel \"Z\": 5 values for 3 x 2 pixels"));
        assert!(bad(&[("A", &z)]).contains("channel \"A\": empty or given twice"));
        assert!(bad(&[("Z", &z), ("Z", &z)]).contains("given twice"));
        assert!(!dir.path().join("bad.exr").exists());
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

    #[test]
    fn wrong_buffer_lengths_are_errors_not_panics() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("w.exr");
        let e = write_exr(&p, 3, 2, &[0.0; 23]).unwrap_err();
        assert!(matches!(
            e,
            ImageError::BufferSize {
                expected: 24,
                got: 23,
                ..
            }
        ));
        assert_eq!(e.to_string(), "write_exr: rgba: 23 values, 24 expected");
        // A width * height that overflows fits no buffer
        assert!(write_exr(&p, usize::MAX, 2, &[0.0; 8]).is_err());
        let e = write_exr_with_variance(&p, 2, 2, &[0.0; 16], &[0.0; 11]).unwrap_err();
        assert!(
            matches!(e, ImageError::BufferSize { expected: 12, .. }),
            "{e}"
        );
        let e = write_exr_with_variance(&p, 2, 2, &[0.0; 15], &[0.0; 12]).unwrap_err();
        assert!(
            e.to_string().contains("15 RGBA values for 2 x 2 pixels"),
            "{e}"
        );
        let e = write_exr_layers(&p, usize::MAX, 2, &[0.0; 8], &[]).unwrap_err();
        assert!(e.to_string().contains("RGBA values"), "{e}");
        assert!(!p.exists());
        let png = dir.path().join("w.png");
        let e =
            crate::write_png(&png, 2, 2, &[[0.0; 3]; 3], 0.0, crate::ToneMap::Clamp).unwrap_err();
        assert_eq!(e.to_string(), "write_png: rgb: 3 values, 4 expected");
        assert!(!png.exists());
    }
}
