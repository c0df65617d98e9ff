//! Linear HDR OpenEXR output (RGBA float32, alpha = 1 - transmittance).

use crate::ImageError;
use exr::prelude::*;
use std::path::Path;

/// The compression of an OpenEXR file's pixels (all lossless).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ExrCompression {
    /// No compression (`"none"`).
    None,
    /// Run-length encoding (`"rle"`): fast, weak.
    Rle,
    /// Deflate over 16 scan lines (`"zip"`): OpenEXR's usual default.
    #[default]
    Zip,
    /// Wavelet (`"piz"`): best on noisy renders.
    Piz,
}

/// The names [`ExrCompression`] parses from.
pub const EXR_COMPRESSION_NAMES: [&str; 4] = ["zip", "piz", "rle", "none"];

impl ExrCompression {
    /// The compression's name, as parsed.
    pub fn name(self) -> &'static str {
        match self {
            ExrCompression::None => "none",
            ExrCompression::Rle => "rle",
            ExrCompression::Zip => "zip",
            ExrCompression::Piz => "piz",
        }
    }

    /// The `exr` crate's compression.
    fn to_exr(self) -> Compression {
        match self {
            ExrCompression::None => Compression::Uncompressed,
            ExrCompression::Rle => Compression::RLE,
            ExrCompression::Zip => Compression::ZIP16,
            ExrCompression::Piz => Compression::PIZ,
        }
    }
}

impl std::str::FromStr for ExrCompression {
    type Err = String;

    /// Parses `zip`, `piz`, `rle` or `none`; the error lists them.
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "none" | "uncompressed" => Ok(ExrCompression::None),
            "rle" => Ok(ExrCompression::Rle),
            "zip" => Ok(ExrCompression::Zip),
            "piz" => Ok(ExrCompression::Piz),
            _ => Err(format!(
                "unknown EXR compression \"{s}\": expected {}",
                EXR_COMPRESSION_NAMES.join(", ")
            )),
        }
    }
}

/// How an OpenEXR file is written: where its pixels lie in the whole image, the
/// sample type and the compression.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct ExrOptions {
    /// The data window's top-left corner in the display window (a crop's or tile's
    /// position in the whole image).
    pub position: [usize; 2],
    /// The display window's size (the whole image); `None`: the data's own size.
    pub display: Option<[usize; 2]>,
    /// Colour channels as 16-bit floats (`Z` and `variance.*` stay 32-bit: depth and
    /// statistics need the range and precision).
    pub half: bool,
    /// The compression.
    pub compression: ExrCompression,
}

/// The data and display windows of an OpenEXR file's first layer, each
/// `[x0, y0, x1, y1]` with x1, y1 excluded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ExrWindows {
    /// The pixels the file holds.
    pub data: [i64; 4],
    /// The whole image they belong to.
    pub display: [i64; 4],
}

/// Writes interleaved RGBA (`width * height * 4` floats, row-major) as an OpenEXR file;
/// another length is an [`ImageError::BufferSize`].
pub fn write_exr(
    path: &Path,
    width: usize,
    height: usize,
    rgba: &[f32],
) -> std::result::Result<(), ImageError> {
    crate::check_len("write_exr: rgba", rgba.len(), width, height, 4)?;
    write_exr_with(path, width, height, rgba, &[], &ExrOptions::default())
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
    write_exr_with(path, width, height, rgba, channels, &ExrOptions::default())
}

/// As [`write_exr_layers`], written as `options` say: the data window at
/// `options.position` in a display window of `options.display`, half floats, and the
/// compression. A data window that does not fit in the display window is an error.
pub fn write_exr_with(
    path: &Path,
    width: usize,
    height: usize,
    rgba: &[f32],
    channels: &[(&str, &[f32])],
    options: &ExrOptions,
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
    // The data window inside the display window, in the i32 coordinates of the format
    let [px, py] = options.position;
    let [dw, dh] = options.display.unwrap_or([px + width, py + height]);
    let fits = px.checked_add(width).is_some_and(|x1| x1 <= dw)
        && py.checked_add(height).is_some_and(|y1| y1 <= dh)
        && i32::try_from(dw).is_ok()
        && i32::try_from(dh).is_ok();
    if !fits {
        return Err(err(format!(
            "the data window {width} x {height} at ({px}, {py}) does not fit in the display window {dw} x {dh}"
        )));
    }
    // Half floats for colour channels; depth and variance keep 32 bits
    let samples = |name: &str, values: Vec<f32>| {
        let keep_f32 = name == "Z" || name.starts_with("variance.");
        if options.half && !keep_f32 {
            FlatSamples::F16(values.into_iter().map(f16::from_f32).collect())
        } else {
            FlatSamples::F32(values)
        }
    };
    let plane = |c: usize| -> Vec<f32> { rgba.iter().skip(c).step_by(4).copied().collect() };
    let mut list: Vec<AnyChannel<FlatSamples>> = ["R", "G", "B", "A"]
        .iter()
        .enumerate()
        .map(|(c, n)| AnyChannel::new(*n, samples(n, plane(c))))
        .collect();
    for (name, values) in channels {
        list.push(AnyChannel::new(*name, samples(name, values.to_vec())));
    }
    let encoding = Encoding {
        compression: options.compression.to_exr(),
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    let attributes = LayerAttributes::default().with_position(Vec2(px as i32, py as i32));
    let layer = Layer::new(
        (width, height),
        attributes,
        encoding,
        AnyChannels::sort(list.into()),
    );
    let display = IntegerBounds::new(Vec2(0, 0), Vec2(dw, dh));
    let image = Image::new(ImageAttributes::new(display), layer);
    voltrace_core::atomic::write_atomic(path, |w| {
        image.write().to_buffered(w).map_err(std::io::Error::other)
    })
    .map_err(|e| err(e.to_string()))
}

/// The data and display windows of an OpenEXR file's first layer.
pub fn read_exr_windows(path: &Path) -> std::result::Result<ExrWindows, ImageError> {
    let err = |message: String| ImageError::File {
        path: path.to_owned(),
        message,
    };
    let meta = exr::meta::MetaData::read_from_file(path, false).map_err(|e| err(e.to_string()))?;
    let header = meta
        .headers
        .first()
        .ok_or_else(|| err("no layers".into()))?;
    let corners = |b: IntegerBounds| {
        let (x, y) = (i64::from(b.position.x()), i64::from(b.position.y()));
        [x, y, x + b.size.width() as i64, y + b.size.height() as i64]
    };
    Ok(ExrWindows {
        data: corners(IntegerBounds::new(
            header.own_attributes.layer_position,
            header.layer_size,
        )),
        display: corners(header.shared_attributes.display_window),
    })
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

    /// The exr crate compresses blocks in parallel: the file must not depend on the
    /// threads (a frame stitched from tiles by `voltrace.distributed` and the command
    /// line's own are the same bytes), in any compression.
    #[test]
    fn exr_bytes_do_not_depend_on_the_thread_count() {
        let dir = tempfile::tempdir().unwrap();
        let (w, h) = (67, 93);
        let rgba: Vec<f32> = (0..w * h * 4)
            .map(|i| ((i * 7919) % 1000) as f32 * 1e-3)
            .collect();
        let z: Vec<f32> = (0..w * h).map(|i| i as f32).collect();
        for name in EXR_COMPRESSION_NAMES {
            let options = ExrOptions {
                compression: name.parse().unwrap(),
                ..ExrOptions::default()
            };
            let bytes: Vec<Vec<u8>> = [1, 3]
                .iter()
                .map(|&threads| {
                    let p = dir.path().join(format!("{name}_{threads}.exr"));
                    rayon::ThreadPoolBuilder::new()
                        .num_threads(threads)
                        .build()
                        .unwrap()
                        .install(|| write_exr_with(&p, w, h, &rgba, &[("Z", &z)], &options))
                        .unwrap();
                    std::fs::read(&p).unwrap()
                })
                .collect();
            assert!(
                bytes[0] == bytes[1],
                "{name}: the bytes differ between 1 and 3 threads"
            );
        }
    }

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
    fn windows_half_and_compression_are_written() {
        let dir = tempfile::tempdir().unwrap();
        let rgba: Vec<f32> = (0..3 * 2 * 4).map(|i| i as f32 * 0.25 + 0.5).collect();
        let z = [1.0f32 / 3.0; 6];
        for compression in [
            ExrCompression::None,
            ExrCompression::Rle,
            ExrCompression::Zip,
            ExrCompression::Piz,
        ] {
            let p = dir.path().join(format!("{}.exr", compression.name()));
            let options = ExrOptions {
                position: [5, 7],
                display: Some([20, 10]),
                half: true,
                compression,
            };
            write_exr_with(&p, 3, 2, &rgba, &[("Z", &z)], &options).unwrap();
            let w = read_exr_windows(&p).unwrap();
            assert_eq!(w.data, [5, 7, 8, 9]);
            assert_eq!(w.display, [0, 0, 20, 10]);
            // Quarter steps below 6 are exact in half floats; Z keeps 32 bits
            let (width, height, back) = read_exr_rgba(&p).unwrap();
            assert_eq!((width, height, back), (3, 2, rgba.clone()));
            assert_eq!(read_exr_channel(&p, "Z").unwrap().2, z.to_vec());
            let meta = exr::meta::MetaData::read_from_file(&p, false).unwrap();
            let h = &meta.headers[0];
            assert_eq!(h.compression, compression.to_exr());
            let types: Vec<SampleType> = h.channels.list.iter().map(|c| c.sample_type).collect();
            // A B G R Z, sorted
            assert_eq!(types[..4], [SampleType::F16; 4]);
            assert_eq!(types[4], SampleType::F32);
        }
        // A third in half floats is not a third
        let p = dir.path().join("h.exr");
        let third = vec![1.0f32 / 3.0; 4];
        let half = ExrOptions {
            half: true,
            ..ExrOptions::default()
        };
        write_exr_with(&p, 1, 1, &third, &[], &half).unwrap();
        let back = read_exr_rgba(&p).unwrap().2;
        assert!(back[0] != third[0] && (back[0] - third[0]).abs() < 1e-3);
        // The default: the data window is the display window, at 0, 0, 32-bit, zip
        write_exr(&p, 3, 2, &rgba).unwrap();
        let w = read_exr_windows(&p).unwrap();
        assert_eq!((w.data, w.display), ([0, 0, 3, 2], [0, 0, 3, 2]));
        let too_big = ExrOptions {
            position: [18, 0],
            display: Some([20, 10]),
            ..ExrOptions::default()
        };
        let e = write_exr_with(&p, 3, 2, &rgba, &[], &too_big).unwrap_err();
        assert!(
            e.to_string()
                .contains("does not fit in the display window 20 x 10"),
            "{e}"
        );
        assert_eq!("PIZ".parse(), Ok(ExrCompression::Piz));
        let e = "b44".parse::<ExrCompression>().unwrap_err();
        assert_eq!(
            e,
            "unknown EXR compression \"b44\": expected zip, piz, rle, none"
        );
    }

    #[test]
    fn png_is_written_and_unwritable_path_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.png");
        crate::write_png(&p, 2, 1, &[[0.0; 3], [1.0; 3]], 0.0, crate::ToneMap::Filmic).unwrap();
        assert!(std::fs::metadata(&p).unwrap().len() > 0);
        let bad = dir.path().join("no/such/dir/a.png");
        let e = crate::write_png(&bad, 1, 1, &[[0.0; 3]], 0.0, crate::ToneMap::Linear).unwrap_err();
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
            crate::write_png(&png, 2, 2, &[[0.0; 3]; 3], 0.0, crate::ToneMap::Linear).unwrap_err();
        assert_eq!(e.to_string(), "write_png: rgb: 3 values, 4 expected");
        assert!(!png.exists());
    }
}
