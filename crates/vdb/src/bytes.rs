//! A bounds-checked little-endian reader over the bytes of a whole file, and the
//! matching writer helpers. Every read that would run past the end is a
//! [`VdbError::Truncated`] naming what was being read; nothing here can panic.

use crate::VdbError;
use std::path::{Path, PathBuf};

/// A cursor over a file's bytes.
#[derive(Clone)]
pub(crate) struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
    path: &'a Path,
}

impl<'a> Reader<'a> {
    pub fn new(data: &'a [u8], path: &'a Path) -> Self {
        Self { data, pos: 0, path }
    }

    pub fn path(&self) -> PathBuf {
        self.path.to_owned()
    }

    pub fn pos(&self) -> u64 {
        self.pos as u64
    }

    pub fn len(&self) -> u64 {
        self.data.len() as u64
    }

    pub fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }

    /// Moves to an absolute offset (from a grid descriptor), checking it lies in the file.
    pub fn seek(&mut self, offset: u64, what: &str) -> Result<(), VdbError> {
        if offset > self.data.len() as u64 {
            return Err(self.corrupt(format!(
                "{what} offset {offset} lies past the end of the file ({} bytes)",
                self.data.len()
            )));
        }
        self.pos = offset as usize;
        Ok(())
    }

    /// The next `n` bytes.
    pub fn bytes(&mut self, n: usize, what: &str) -> Result<&'a [u8], VdbError> {
        if n > self.remaining() {
            return Err(VdbError::Truncated {
                path: self.path(),
                offset: self.pos as u64,
                len: self.data.len() as u64,
                what: what.to_owned(),
            });
        }
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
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
                offset: start as u64,
                len: self.data.len() as u64,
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
            offset: self.pos as u64,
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
