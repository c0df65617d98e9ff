//! Mitsuba's binary `.vol` grid format (Mitsuba 0.6 and 3): `VOL`, version 3, encoding
//! 1 (float32), resolution x, y, z, channel count, bounding box (6 float32), then the
//! values little-endian with x fastest and channels interleaved.

use super::{check_dims, read_values, write_f32_le, GridError};
use crate::math::Bounds3;
use glam::Vec3;
use std::io::{Read, Write};
use std::path::Path;

/// A single-channel grid read from a `.vol` file.
#[derive(Debug)]
pub struct VolGrid {
    /// `[nx, ny, nz]`.
    pub dims: [usize; 3],
    /// Values, x fastest.
    pub data: Vec<f32>,
    /// The box the file declares.
    pub bounds: Bounds3,
}

/// Reads a one-channel float32 `.vol` file.
pub fn read(path: &Path) -> Result<VolGrid, GridError> {
    let io = |source| GridError::Io {
        path: path.to_owned(),
        source,
    };
    let bad = |message: String| GridError::Format {
        path: path.to_owned(),
        message,
    };
    let file = crate::input::open_regular_file(path).map_err(io)?;
    let file_len = file.metadata().map_err(io)?.len();
    let mut r = std::io::BufReader::new(file);
    let mut head = [0u8; 48];
    r.read_exact(&mut head).map_err(|_| {
        bad(format!(
            "truncated: a .vol header is 48 bytes, the file has {file_len}"
        ))
    })?;
    if &head[..3] != b"VOL" {
        return Err(bad("not a .vol file (missing the VOL magic string)".into()));
    }
    if head[3] != 3 {
        return Err(bad(format!(
            "unsupported .vol version {} (expected 3)",
            head[3]
        )));
    }
    let int = |i: usize| i32::from_le_bytes(head[i..i + 4].try_into().unwrap());
    let float = |i: usize| f32::from_le_bytes(head[i..i + 4].try_into().unwrap());
    let encoding = int(4);
    if encoding != 1 {
        return Err(bad(format!(
            "encoding {encoding} is not supported (only 1, float32)"
        )));
    }
    let res = [int(8), int(12), int(16)];
    if res.iter().any(|&n| n <= 0) {
        return Err(bad(format!("resolution {res:?} must be positive")));
    }
    let channels = int(20);
    if channels != 1 {
        return Err(bad(format!(
            "{channels} channels: a density grid needs exactly 1"
        )));
    }
    let bounds = Bounds3::new(
        Vec3::new(float(24), float(28), float(32)),
        Vec3::new(float(36), float(40), float(44)),
    );
    let dims = res.map(|n| n as usize);
    let n = check_dims(dims).map_err(|e| bad(e.to_string()))?;
    let expected = 48 + 4 * n as u64;
    if file_len != expected {
        return Err(bad(format!(
            "{}: resolution {dims:?} needs {expected} bytes, the file has {file_len}",
            if file_len < expected {
                "truncated"
            } else {
                "wrong size"
            }
        )));
    }
    let data =
        read_values(&mut r, n, 4, |c| f32::from_le_bytes(c.try_into().unwrap())).map_err(io)?;
    Ok(VolGrid { dims, data, bounds })
}

/// Writes a one-channel float32 `.vol` file, atomically; `data` of other than
/// `nx * ny * nz` values is a [`GridError::LengthMismatch`].
pub fn write(
    path: &Path,
    dims: [usize; 3],
    data: &[f32],
    bounds: Bounds3,
) -> Result<(), GridError> {
    super::check_len(dims, data.len())?;
    crate::atomic::write_atomic(path, |w| {
        w.write_all(b"VOL\x03")?;
        w.write_all(&1i32.to_le_bytes())?;
        for n in dims {
            w.write_all(&(n as i32).to_le_bytes())?;
        }
        w.write_all(&1i32.to_le_bytes())?;
        for v in bounds
            .min
            .to_array()
            .into_iter()
            .chain(bounds.max.to_array())
        {
            w.write_all(&v.to_le_bytes())?;
        }
        write_f32_le(w, data)
    })
    .map_err(|source| GridError::Io {
        path: path.to_owned(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_truncation() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("g.vol");
        let data: Vec<f32> = (0..30).map(|i| i as f32).collect();
        let b = Bounds3::new(Vec3::new(-1.0, 0.0, 2.0), Vec3::new(1.0, 3.0, 2.5));
        write(&p, [2, 3, 5], &data, b).unwrap();
        let g = read(&p).unwrap();
        assert_eq!((g.dims, g.data, g.bounds), ([2, 3, 5], data, b));
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..60]).unwrap();
        let e = read(&p).unwrap_err().to_string();
        assert!(e.contains("truncated") && e.contains("g.vol"), "{e}");
        // A wrong value count is an error, and nothing is written
        let w = dir.path().join("w.vol");
        let e = write(&w, [2, 3, 5], &[0.0; 29], b).unwrap_err();
        assert!(
            matches!(
                e,
                GridError::LengthMismatch {
                    expected: 30,
                    got: 29,
                    ..
                }
            ),
            "{e}"
        );
        assert!(!w.exists());
    }
}
