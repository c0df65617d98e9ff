//! numpy `.npy` arrays: read float32/float64 (either byte order) 3D arrays in C order,
//! index `[z][y][x]`; write float32. Format: numpy's `NEP 1` (versions 1.0, 2.0, 3.0).

use super::{check_dims, read_values, write_f32_le, GridError};
use std::io::{Read, Write};
use std::path::Path;

/// A 3D array read from a `.npy` file.
#[derive(Debug)]
pub struct NpyGrid {
    /// `[nx, ny, nz]`: the numpy shape `(nz, ny, nx)` reversed.
    pub dims: [usize; 3],
    /// Values, x fastest.
    pub data: Vec<f32>,
}

const MAGIC: &[u8] = b"\x93NUMPY";

/// Reads a 3D float array. Every failure names the file and what is wrong.
pub fn read(path: &Path) -> Result<NpyGrid, GridError> {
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

    let mut pre = [0u8; 8];
    r.read_exact(&mut pre)
        .map_err(|_| bad("not a .npy file (shorter than its magic string)".into()))?;
    if &pre[..6] != MAGIC {
        return Err(bad(
            "not a .npy file (missing the \\x93NUMPY magic string)".into()
        ));
    }
    let major = pre[6];
    let header_len = match major {
        1 => {
            let mut b = [0u8; 2];
            r.read_exact(&mut b)
                .map_err(|_| bad("truncated header".into()))?;
            u16::from_le_bytes(b) as u64
        }
        2 | 3 => {
            let mut b = [0u8; 4];
            r.read_exact(&mut b)
                .map_err(|_| bad("truncated header".into()))?;
            u32::from_le_bytes(b) as u64
        }
        v => return Err(bad(format!("unsupported .npy version {v}.{}", pre[7]))),
    };
    let data_start = 8 + if major == 1 { 2 } else { 4 } + header_len;
    if header_len > 1 << 20 || data_start > file_len {
        return Err(bad("truncated header".into()));
    }
    let mut header = vec![0u8; header_len as usize];
    r.read_exact(&mut header)
        .map_err(|_| bad("truncated header".into()))?;
    let header = String::from_utf8_lossy(&header);

    let descr = dict_value(&header, "descr").ok_or_else(|| bad("header has no 'descr'".into()))?;
    let descr = descr.trim().trim_matches(|c| c == '\'' || c == '"');
    let (item, big_endian) = match descr {
        "<f4" | "=f4" | "f4" => (4, false),
        ">f4" => (4, true),
        "<f8" | "=f8" | "f8" => (8, false),
        ">f8" => (8, true),
        other => {
            return Err(bad(format!(
                "dtype '{other}' is not supported: densities must be float32 or float64 \
                 (convert with array.astype(numpy.float32))"
            )))
        }
    };
    let fortran = dict_value(&header, "fortran_order")
        .ok_or_else(|| bad("header has no 'fortran_order'".into()))?;
    if fortran.trim().starts_with("True") {
        return Err(bad(
            "array is in Fortran order; save it in C order (numpy.ascontiguousarray) with index [z][y][x]".into(),
        ));
    }
    let shape = dict_value(&header, "shape").ok_or_else(|| bad("header has no 'shape'".into()))?;
    let shape: Vec<usize> = shape
        .trim()
        .trim_start_matches('(')
        .split(')')
        .next()
        .unwrap_or("")
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad(format!("cannot read shape {shape:?}")))?;
    if shape.len() != 3 {
        return Err(bad(format!(
            "array has shape {shape:?}: a density grid needs 3 dimensions (nz, ny, nx)"
        )));
    }
    let dims = [shape[2], shape[1], shape[0]];
    let n = check_dims(dims).map_err(|e| bad(e.to_string()))?;
    let expected = data_start + n as u64 * item as u64;
    if file_len < expected {
        return Err(bad(format!(
            "truncated: shape {shape:?} needs {} bytes of data, the file holds {}",
            n as u64 * item as u64,
            file_len - data_start
        )));
    }
    if file_len > expected {
        return Err(bad(format!(
            "{} bytes after the data of shape {shape:?}: not one array",
            file_len - expected
        )));
    }

    // Stream the values in, converting to f32.
    let data = read_values(&mut r, n, item, |c| match (item, big_endian) {
        (4, false) => f32::from_le_bytes(c.try_into().unwrap()),
        (4, true) => f32::from_be_bytes(c.try_into().unwrap()),
        (_, false) => f64::from_le_bytes(c.try_into().unwrap()) as f32,
        (_, true) => f64::from_be_bytes(c.try_into().unwrap()) as f32,
    })
    .map_err(io)?;
    Ok(NpyGrid { dims, data })
}

/// The text after `'key':` in a numpy header dict, up to the next top-level comma.
fn dict_value<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let start = header
        .find(&format!("'{key}'"))
        .or_else(|| header.find(&format!("\"{key}\"")))?;
    let rest = &header[start + key.len() + 2..];
    let rest = rest.trim_start().strip_prefix(':')?;
    let mut depth = 0i32;
    for (i, c) in rest.char_indices() {
        match c {
            '(' => depth += 1,
            ')' => depth -= 1,
            ',' | '}' if depth == 0 => return Some(&rest[..i]),
            _ => {}
        }
    }
    Some(rest)
}

/// Writes a float32 `.npy` of numpy shape `(nz, ny, nx)`, atomically; `data` of other
/// than `nx * ny * nz` values is a [`GridError::LengthMismatch`].
pub fn write(path: &Path, dims: [usize; 3], data: &[f32]) -> Result<(), GridError> {
    super::check_len(dims, data.len())?;
    let mut header = format!(
        "{{'descr': '<f4', 'fortran_order': False, 'shape': ({}, {}, {}), }}",
        dims[2], dims[1], dims[0]
    );
    // Pad so the data starts on a 64-byte boundary; the header ends with a newline.
    let total = MAGIC.len() + 2 + 2 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    crate::atomic::write_atomic(path, |w| {
        w.write_all(MAGIC)?;
        w.write_all(&[1, 0])?;
        w.write_all(&(header.len() as u16).to_le_bytes())?;
        w.write_all(header.as_bytes())?;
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
    fn round_trip_and_errors() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("g.npy");
        let data: Vec<f32> = (0..24).map(|i| i as f32 * 0.5).collect();
        write(&p, [4, 3, 2], &data).unwrap();
        let g = read(&p).unwrap();
        assert_eq!(g.dims, [4, 3, 2]);
        assert_eq!(g.data, data);

        // A wrong value count is an error, and nothing is written
        let w = dir.path().join("w.npy");
        let e = write(&w, [4, 3, 2], &data[..23]).unwrap_err();
        assert!(
            matches!(
                e,
                GridError::LengthMismatch {
                    expected: 24,
                    got: 23,
                    ..
                }
            ),
            "{e}"
        );
        assert!(write(&w, [usize::MAX, 2, 1], &data).is_err());
        assert!(!w.exists());

        // Truncated: cut the last value.
        let bytes = std::fs::read(&p).unwrap();
        let t = dir.path().join("t.npy");
        std::fs::write(&t, &bytes[..bytes.len() - 3]).unwrap();
        let e = read(&t).unwrap_err().to_string();
        assert!(e.contains("t.npy") && e.contains("truncated"), "{e}");

        // Wrong dtype.
        let mut wrong = bytes.clone();
        let at = wrong.windows(3).position(|w| w == b"<f4").unwrap();
        wrong[at + 1] = b'i';
        let w = dir.path().join("w.npy");
        std::fs::write(&w, wrong).unwrap();
        let e = read(&w).unwrap_err().to_string();
        assert!(e.contains("'<i4' is not supported"), "{e}");

        // Not npy at all, and missing.
        let x = dir.path().join("x.npy");
        std::fs::write(&x, b"hello world").unwrap();
        assert!(read(&x)
            .unwrap_err()
            .to_string()
            .contains("not a .npy file"));
        let e = read(&dir.path().join("missing.npy"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing.npy"), "{e}");
    }

    #[test]
    fn reads_float64_big_endian_header() {
        // A hand-made v1.0 file of two big-endian doubles, shape (1, 1, 2).
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.npy");
        let mut header =
            "{'descr': '>f8', 'fortran_order': False, 'shape': (1, 1, 2), }".to_string();
        let total = 10 + header.len() + 1;
        header.push_str(&" ".repeat((64 - total % 64) % 64));
        header.push('\n');
        let mut bytes = MAGIC.to_vec();
        bytes.extend([1, 0]);
        bytes.extend((header.len() as u16).to_le_bytes());
        bytes.extend(header.as_bytes());
        bytes.extend(1.5f64.to_be_bytes());
        bytes.extend(0.25f64.to_be_bytes());
        std::fs::write(&p, bytes).unwrap();
        let g = read(&p).unwrap();
        assert_eq!(g.dims, [2, 1, 1]);
        assert_eq!(g.data, vec![1.5, 0.25]);
    }
}
