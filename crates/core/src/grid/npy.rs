//! numpy `.npy` arrays: read 3D arrays of index `[z][y][x]` in C or Fortran order, of
//! dtype bool, any signed or unsigned integer width (1, 2, 4, 8 bytes), float16, float32
//! or float64, either byte order, converted to f32; write float32. Format: numpy's
//! `NEP 1` (versions 1.0, 2.0, 3.0).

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
    let dtype = Dtype::parse(descr).ok_or_else(|| {
        bad(format!(
            "dtype '{descr}' is not supported: densities must be bool, integers, float16, \
             float32 or float64 (convert with array.astype(numpy.float32))"
        ))
    })?;
    let item = dtype.size;
    let fortran = dict_value(&header, "fortran_order")
        .ok_or_else(|| bad("header has no 'fortran_order'".into()))?;
    let fortran = match fortran.trim() {
        "True" => true,
        "False" => false,
        other => {
            return Err(bad(format!(
                "fortran_order {other:?}: expected True or False"
            )))
        }
    };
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
    let data = match (dtype.kind, dtype.size, dtype.big_endian) {
        // float32 as numpy writes it on every common machine: no per-value dispatch
        (Kind::Float, 4, false) => read_values(&mut r, n, 4, |c| {
            f32::from_le_bytes([c[0], c[1], c[2], c[3]])
        }),
        _ => read_values(&mut r, n, item, |c| dtype.decode(c)),
    }
    .map_err(io)?;
    // Fortran order stores the first index (z) fastest: transpose to x fastest
    let data = if fortran {
        from_fortran_order(dims, &data).map_err(io)?
    } else {
        data
    };
    Ok(NpyGrid { dims, data })
}

/// The kind of a numpy dtype: what its bytes hold.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Bool,
    Signed,
    Unsigned,
    Float,
}

/// A numpy dtype the reader converts to f32: kind, bytes per value and byte order.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Dtype {
    kind: Kind,
    size: usize,
    big_endian: bool,
}

impl Dtype {
    /// Parses a `descr` string (`'<f4'`, `'|u1'`, `'>i2'`, `'|b1'`, ...); `None` for
    /// the kinds and sizes that are not numbers (complex, strings, objects, datetimes).
    fn parse(descr: &str) -> Option<Dtype> {
        let (big_endian, rest) = match descr.as_bytes().first()? {
            b'>' => (true, &descr[1..]),
            b'<' | b'|' => (false, &descr[1..]),
            b'=' => (cfg!(target_endian = "big"), &descr[1..]),
            _ => (cfg!(target_endian = "big"), descr),
        };
        let mut chars = rest.chars();
        let kind = match chars.next()? {
            'b' => Kind::Bool,
            'i' => Kind::Signed,
            'u' => Kind::Unsigned,
            'f' => Kind::Float,
            _ => return None,
        };
        let size: usize = chars.as_str().parse().ok()?;
        let valid = match kind {
            Kind::Bool => size == 1,
            Kind::Signed | Kind::Unsigned => matches!(size, 1 | 2 | 4 | 8),
            Kind::Float => matches!(size, 2 | 4 | 8),
        };
        valid.then_some(Dtype {
            kind,
            size,
            big_endian,
        })
    }

    /// One value's `size` bytes as f32 (integers above 2^24 round to the nearest f32).
    fn decode(&self, c: &[u8]) -> f32 {
        // The bytes in little-endian order, zero-padded to eight
        let mut b = [0u8; 8];
        b[..self.size].copy_from_slice(c);
        if self.big_endian {
            b[..self.size].reverse();
        }
        let bits = u64::from_le_bytes(b);
        match (self.kind, self.size) {
            (Kind::Bool, _) => (bits != 0) as u8 as f32,
            (Kind::Unsigned, _) => bits as f32,
            (Kind::Signed, n) => {
                // Sign-extend from n bytes
                let shift = 64 - 8 * n as u32;
                (((bits << shift) as i64) >> shift) as f32
            }
            (Kind::Float, 2) => half::f16::from_bits(bits as u16).to_f32(),
            (Kind::Float, 4) => f32::from_bits(bits as u32),
            (Kind::Float, _) => f64::from_bits(bits) as f32,
        }
    }
}

/// Values of numpy shape `(nz, ny, nx)` in Fortran order (z fastest) reordered x fastest.
fn from_fortran_order(dims: [usize; 3], data: &[f32]) -> std::io::Result<Vec<f32>> {
    let [nx, ny, nz] = dims;
    let mut out = super::try_zeroed(data.len()).map_err(std::io::Error::other)?;
    for (i, v) in data.iter().enumerate() {
        let (z, y, x) = (i % nz, (i / nz) % ny, i / (nz * ny));
        out[(z * ny + y) * nx + x] = *v;
    }
    Ok(out)
}

/// The text after `'key':` in a numpy header dict, up to the next top-level comma.
pub fn dict_value<'a>(header: &'a str, key: &str) -> Option<&'a str> {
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
        wrong[at + 1] = b'c';
        let w = dir.path().join("w.npy");
        std::fs::write(&w, wrong).unwrap();
        let e = read(&w).unwrap_err().to_string();
        assert!(e.contains("'<c4' is not supported"), "{e}");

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

    /// A hand-made v1.0 file of the given header fields and raw data.
    fn npy_bytes(descr: &str, fortran: bool, shape: (usize, usize, usize), data: &[u8]) -> Vec<u8> {
        let f = if fortran { "True" } else { "False" };
        let mut header = format!(
            "{{'descr': '{descr}', 'fortran_order': {f}, 'shape': ({}, {}, {}), }}",
            shape.0, shape.1, shape.2
        );
        let total = 10 + header.len() + 1;
        header.push_str(&" ".repeat((64 - total % 64) % 64));
        header.push('\n');
        let mut bytes = MAGIC.to_vec();
        bytes.extend([1, 0]);
        bytes.extend((header.len() as u16).to_le_bytes());
        bytes.extend(header.as_bytes());
        bytes.extend(data);
        bytes
    }

    fn read_bytes(bytes: Vec<u8>) -> Result<NpyGrid, GridError> {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.npy");
        std::fs::write(&p, bytes).unwrap();
        read(&p)
    }

    #[test]
    fn reads_every_integer_width_bool_and_float16_in_both_byte_orders() {
        // The values 0, 1, 2, 3 (and -1 for signed kinds) as each dtype
        let values: [i64; 4] = [0, 1, 3, 200];
        for (kind, sizes) in [("u", &[1, 2, 4, 8][..]), ("i", &[1, 2, 4, 8][..])] {
            for &size in sizes {
                for big in [false, true] {
                    let mut data = Vec::new();
                    for v in values.iter().copied().chain([-1]) {
                        let v = if kind == "u" && v < 0 { 7 } else { v };
                        let le = v.to_le_bytes();
                        let mut b = le[..size].to_vec();
                        if big {
                            b.reverse();
                        }
                        data.extend(b);
                    }
                    let descr = format!("{}{kind}{size}", if big { '>' } else { '<' });
                    let g = read_bytes(npy_bytes(&descr, false, (1, 1, 5), &data)).unwrap();
                    // i1 holds 200 as -56
                    let v200 = if kind == "i" && size == 1 {
                        -56.0
                    } else {
                        200.0
                    };
                    let last = if kind == "u" { 7.0 } else { -1.0 };
                    assert_eq!(g.data, vec![0.0, 1.0, 3.0, v200, last], "{descr}");
                }
            }
        }
        // bool: any non-zero byte is true
        let g = read_bytes(npy_bytes("|b1", false, (1, 1, 3), &[0, 1, 2])).unwrap();
        assert_eq!(g.data, vec![0.0, 1.0, 1.0]);
        // float16: 1.0 is 0x3c00, -2.5 is 0xc100, 65504 is 0x7bff, 2^-24 is 0x0001
        let halves: [u16; 4] = [0x3c00, 0xc100, 0x7bff, 0x0001];
        let expect = vec![1.0, -2.5, 65504.0, 2f32.powi(-24)];
        let le: Vec<u8> = halves.iter().flat_map(|h| h.to_le_bytes()).collect();
        let be: Vec<u8> = halves.iter().flat_map(|h| h.to_be_bytes()).collect();
        assert_eq!(
            read_bytes(npy_bytes("<f2", false, (1, 1, 4), &le))
                .unwrap()
                .data,
            expect
        );
        assert_eq!(
            read_bytes(npy_bytes(">f2", false, (1, 1, 4), &be))
                .unwrap()
                .data,
            expect
        );
        // Sizes that are not numbers of that kind are refused
        for descr in ["<f16", "|b2", "<u3", "<c8", "|S4", "|O", "<M8"] {
            let e = read_bytes(npy_bytes(descr, false, (1, 1, 1), &[0; 16]))
                .unwrap_err()
                .to_string();
            assert!(e.contains("is not supported"), "{descr}: {e}");
        }
    }

    #[test]
    fn fortran_order_is_transposed_to_index_z_y_x() {
        // Shape (nz, ny, nx) = (2, 3, 4); value = 100 z + 10 y + x, stored z fastest
        let (nz, ny, nx) = (2, 3, 4);
        let mut data = Vec::new();
        for x in 0..nx {
            for y in 0..ny {
                for z in 0..nz {
                    data.extend(((100 * z + 10 * y + x) as f32).to_le_bytes());
                }
            }
        }
        let g = read_bytes(npy_bytes("<f4", true, (nz, ny, nx), &data)).unwrap();
        assert_eq!(g.dims, [nx, ny, nz]);
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    let v = g.data[(z * ny + y) * nx + x];
                    assert_eq!(v, (100 * z + 10 * y + x) as f32, "at {x},{y},{z}");
                }
            }
        }
        // A malformed fortran_order is an error, not C order
        let mut bytes = npy_bytes("<f4", false, (1, 1, 1), &[0; 4]);
        let at = bytes.windows(5).position(|w| w == b"False").unwrap();
        bytes[at..at + 5].copy_from_slice(b"Maybe");
        let e = read_bytes(bytes).unwrap_err().to_string();
        assert!(e.contains("fortran_order"), "{e}");
    }

    #[test]
    fn reads_float64_big_endian_header() {
        // A hand-made v1.0 file of two big-endian doubles, shape (1, 1, 2).
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.npy");
        let data: Vec<u8> = [1.5f64, 0.25]
            .iter()
            .flat_map(|v| v.to_be_bytes())
            .collect();
        let bytes = npy_bytes(">f8", false, (1, 1, 2), &data);
        std::fs::write(&p, bytes).unwrap();
        let g = read(&p).unwrap();
        assert_eq!(g.dims, [2, 1, 1]);
        assert_eq!(g.data, vec![1.5, 0.25]);
    }
}
