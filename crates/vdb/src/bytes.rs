//! A bounds-checked little-endian reader over a file's bytes (or a window of them), and the
//! matching writer helpers. Every read that would run past the end is a
//! [`VdbError::Truncated`] naming what was being read; nothing here can panic.

use crate::VdbError;
use std::path::{Path, PathBuf};

/// A cursor over a window of a file's bytes: `data` holds the file's bytes from offset
/// `base` on; positions and lengths are the file's. A read past the window is a
/// [`VdbError::Truncated`] as a read past the file is (the window's owner grows it and
/// parses again, see `Source::parse_at`).
#[derive(Clone)]
pub(crate) struct Reader<'a> {
    data: &'a [u8],
    base: u64,
    file_len: u64,
    pos: u64,
    path: &'a Path,
}

impl<'a> Reader<'a> {
    /// A reader over a whole file held in memory.
    pub fn new(data: &'a [u8], path: &'a Path) -> Self {
        Self::window(data, 0, data.len() as u64, path)
    }

    /// A reader over the bytes of a `file_len`-byte file from offset `base`, at `base`.
    pub fn window(data: &'a [u8], base: u64, file_len: u64, path: &'a Path) -> Self {
        Self {
            data,
            base,
            file_len,
            pos: base,
            path,
        }
    }

    pub fn path(&self) -> PathBuf {
        self.path.to_owned()
    }

    pub fn pos(&self) -> u64 {
        self.pos
    }

    /// The file's length.
    pub fn len(&self) -> u64 {
        self.file_len
    }

    /// Where the window ends: the file's length once it holds the rest of the file.
    pub fn window_end(&self) -> u64 {
        self.base + self.data.len() as u64
    }

    /// Bytes of the file after the current position.
    pub fn remaining(&self) -> usize {
        usize::try_from(self.file_len.saturating_sub(self.pos)).unwrap_or(usize::MAX)
    }

    /// Moves to an absolute offset (from a grid descriptor), checking it lies in the file.
    pub fn seek(&mut self, offset: u64, what: &str) -> Result<(), VdbError> {
        if offset > self.file_len {
            return Err(self.corrupt(format!(
                "{what} offset {offset} lies past the end of the file ({} bytes)",
                self.file_len
            )));
        }
        self.pos = offset;
        Ok(())
    }

    /// The next `n` bytes.
    pub fn bytes(&mut self, n: usize, what: &str) -> Result<&'a [u8], VdbError> {
        let truncated = || VdbError::Truncated {
            path: self.path(),
            offset: self.pos,
            len: self.file_len,
            what: what.to_owned(),
        };
        if n > self.remaining() || self.pos < self.base {
            return Err(truncated());
        }
        let at = (self.pos - self.base) as usize;
        if n > self.data.len().saturating_sub(at) {
            return Err(truncated());
        }
        let s = &self.data[at..at + n];
        self.pos += n as u64;
        Ok(s)
    }

    pub fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], VdbError> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.bytes(N, what)?);
        Ok(a)
    }

    pub fn u8(&mut self, what: &str) -> Result<u8, VdbError> {
        Ok(self.array::<1>(what)?[0])
    }

    pub fn u32(&mut self, what: &str) -> Result<u32, VdbError> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }

    pub fn i32(&mut self, what: &str) -> Result<i32, VdbError> {
        Ok(i32::from_le_bytes(self.array(what)?))
    }

    pub fn i64(&mut self, what: &str) -> Result<i64, VdbError> {
        Ok(i64::from_le_bytes(self.array(what)?))
    }

    pub fn f32(&mut self, what: &str) -> Result<f32, VdbError> {
        Ok(f32::from_le_bytes(self.array(what)?))
    }

    pub fn f64(&mut self, what: &str) -> Result<f64, VdbError> {
        Ok(f64::from_le_bytes(self.array(what)?))
    }

    pub fn coord(&mut self, what: &str) -> Result<[i32; 3], VdbError> {
        Ok([self.i32(what)?, self.i32(what)?, self.i32(what)?])
    }

    /// A length-prefixed (u32) string; invalid UTF-8 is replaced, not an error.
    pub fn string(&mut self, what: &str) -> Result<String, VdbError> {
        Ok(String::from_utf8_lossy(self.string_bytes(what)?).into_owned())
    }

    /// The bytes of a length-prefixed (u32) string or metadata value.
    pub fn string_bytes(&mut self, what: &str) -> Result<&'a [u8], VdbError> {
        let start = self.pos;
        let n = self.u32(what)? as usize;
        if n > self.remaining() {
            self.pos = start;
            return Err(VdbError::Truncated {
                path: self.path(),
                offset: start,
                len: self.file_len,
                what: format!("{what} (a {n}-byte string)"),
            });
        }
        self.bytes(n, what)
    }

    /// A node mask of `words` u64s.
    pub fn mask(&mut self, words: usize, what: &str) -> Result<Vec<u64>, VdbError> {
        let b = self.bytes(words * 8, what)?;
        Ok(b.chunks_exact(8)
            .map(|c| u64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
            .collect())
    }

    /// A [`VdbError::Corrupt`] at the current position.
    pub fn corrupt(&self, message: String) -> VdbError {
        VdbError::Corrupt {
            path: self.path(),
            offset: self.pos,
            message,
        }
    }

    /// A [`VdbError::Unsupported`].
    pub fn unsupported(&self, message: String) -> VdbError {
        VdbError::Unsupported {
            path: self.path(),
            message,
        }
    }
}

/// Little-endian output into a growing buffer.
#[derive(Default)]
pub(crate) struct Writer {
    pub buf: Vec<u8>,
}

impl Writer {
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    pub fn u32(&mut self, v: u32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn i32(&mut self, v: i32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn i64(&mut self, v: i64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f32(&mut self, v: f32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f64(&mut self, v: f64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn coord(&mut self, c: [i32; 3]) {
        c.iter().for_each(|&v| self.i32(v));
    }
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.buf.extend_from_slice(s.as_bytes());
    }
    pub fn mask(&mut self, words: &[u64]) {
        words
            .iter()
            .for_each(|w| self.buf.extend_from_slice(&w.to_le_bytes()));
    }
}
