//! Where a `.vdb` file's bytes come from: read from the file where they lie (positioned
//! reads, no copy of the whole file in memory), or a buffer already in memory. Parsers
//! run on a [`Reader`] over a window of the file that grows until they no longer run
//! past its end.

use crate::bytes::Reader;
use crate::VdbError;
use std::fs::File;
use std::os::unix::fs::FileExt;
use std::path::Path;

/// The bytes a [`Source::parse_at`] window starts with.
#[cfg(not(test))]
pub(crate) const FIRST_WINDOW: usize = 1 << 16;
/// The window of leaf buffers read at once while the tree is read.
#[cfg(not(test))]
pub(crate) const LEAF_WINDOW: usize = 8 << 20;
/// The window of leaf buffers a decoder reads at once: threads decode runs of leaves
/// that lie together, and a window read past a run's end is wasted.
#[cfg(not(test))]
const DECODE_WINDOW: usize = 256 << 10;
// Small enough that the tests' files take many windows, and outgrow the first
#[cfg(test)]
pub(crate) const FIRST_WINDOW: usize = 16;
#[cfg(test)]
pub(crate) const LEAF_WINDOW: usize = 3000;
#[cfg(test)]
const DECODE_WINDOW: usize = 2000;

/// A file's bytes.
#[derive(Debug)]
pub(crate) enum Source {
    /// An open file and its length.
    File { file: File, len: u64 },
    /// The whole file in memory.
    Bytes(Vec<u8>),
}

impl Source {
    /// The file's length.
    pub fn len(&self) -> u64 {
        match self {
            Source::File { len, .. } => *len,
            Source::Bytes(b) => b.len() as u64,
        }
    }

    /// Runs `parse` on a reader at `offset` (`what` names it if it lies past the end).
    /// From a file, the reader's window holds `first` bytes (at most the rest of the
    /// file) and is made four times larger for as long as `parse` runs past it and the
    /// file goes on.
    pub fn parse_at<T>(
        &self,
        path: &Path,
        offset: u64,
        what: &str,
        first: usize,
        mut parse: impl FnMut(&mut Reader) -> Result<T, VdbError>,
    ) -> Result<T, VdbError> {
        match self {
            Source::Bytes(data) => {
                let mut r = Reader::new(data, path);
                r.seek(offset, what)?;
                parse(&mut r)
            }
            Source::File { len, .. } => {
                let len = *len;
                let mut want = first as u64;
                let mut buf = Vec::new();
                loop {
                    let n = want.min(len.saturating_sub(offset));
                    self.read_into(path, offset, n as usize, &mut buf)?;
                    let mut r = Reader::window(&buf, offset.min(len), len, path);
                    r.seek(offset, what)?;
                    match parse(&mut r) {
                        Err(VdbError::Truncated { .. }) if offset + n < len => {
                            want = want.saturating_mul(4)
                        }
                        done => return done,
                    }
                }
            }
        }
    }

    /// Reads `n` bytes at `offset` into `buf` (a file source only; they must lie in it).
    pub fn read_into(
        &self,
        path: &Path,
        offset: u64,
        n: usize,
        buf: &mut Vec<u8>,
    ) -> Result<(), VdbError> {
        if let Source::File { file, .. } = self {
            buf.clear();
            buf.try_reserve_exact(n).map_err(|_| VdbError::Io {
                path: path.to_owned(),
                source: std::io::Error::from(std::io::ErrorKind::OutOfMemory),
            })?;
            buf.resize(n, 0);
            file.read_exact_at(buf, offset)
                .map_err(|source| VdbError::Io {
                    path: path.to_owned(),
                    source,
                })?;
        }
        Ok(())
    }
}

/// Bytes of a file source kept from one read to the next: `bytes` are the file's from
/// `start`.
#[derive(Default)]
pub(crate) struct Window {
    start: u64,
    bytes: Vec<u8>,
}

impl Window {
    /// A reader at `offset` over at least the `n` bytes there: the bytes held if they
    /// cover them, else [`DECODE_WINDOW`] bytes (or `n`, or the rest of the file) read
    /// from `offset`. A memory source's reader spans the whole file.
    pub fn reader<'w>(
        &'w mut self,
        source: &'w Source,
        path: &'w Path,
        offset: u64,
        n: usize,
    ) -> Result<Reader<'w>, VdbError> {
        let len = source.len();
        let mut r = match source {
            Source::Bytes(data) => Reader::new(data, path),
            Source::File { .. } => {
                let end = offset.saturating_add(n as u64).min(len);
                let held = self.start + self.bytes.len() as u64;
                if offset < self.start || end > held || self.bytes.is_empty() {
                    let take = (DECODE_WINDOW.max(n) as u64).min(len.saturating_sub(offset));
                    source.read_into(path, offset, take as usize, &mut self.bytes)?;
                    self.start = offset;
                }
                Reader::window(&self.bytes, self.start, len, path)
            }
        };
        r.seek(offset, "a leaf buffer")?;
        Ok(r)
    }
}

#[cfg(test)]
mod tests {
    use crate::{Leaf, Tile, Transform, VdbFile, WriteCompression, WriteOptions};

    type Contents = Vec<(Vec<Leaf>, Vec<Tile>)>;

    /// Every leaf and tile of every grid, or the error, as read from `f`.
    fn contents(f: Result<VdbFile, crate::VdbError>) -> Result<Contents, String> {
        let f = f.map_err(|e| e.to_string())?;
        f.grids
            .iter()
            .map(|g| {
                let grid = f.read_grid(&g.unique_name).map_err(|e| e.to_string())?;
                Ok((grid.leaves().to_vec(), grid.tiles().to_vec()))
            })
            .collect()
    }

    #[test]
    fn a_file_read_in_windows_reads_as_the_whole_file_in_memory() {
        // Two grids of leaves that compress to different sizes, and a tile
        let leaves = |seed: u32| -> Vec<Leaf> {
            (0..300)
                .map(|i| {
                    let mut l = Leaf::new([(i % 10) * 8, (i / 10 % 10) * 8, (i / 100) * 8], 0.0);
                    for n in 0..(i as usize * 7 + seed as usize) % 512 {
                        l.values[n] =
                            (((n as u32).wrapping_mul(2654435761) ^ seed) % 1000) as f32 / 7.0;
                        l.set_active(n, true);
                    }
                    l
                })
                .collect()
        };
        let tile = Tile {
            origin: [128, 0, 0],
            dim: 128,
            value: 0.5,
            active: true,
        };
        let grids = [
            crate::VdbGrid::from_leaves(
                "density",
                Transform::uniform_scale(0.1),
                0.0,
                leaves(1),
                vec![tile],
            )
            .unwrap(),
            crate::VdbGrid::from_leaves(
                "temperature",
                Transform::uniform_scale(0.1),
                0.0,
                leaves(2),
                vec![],
            )
            .unwrap(),
        ];
        let dir = tempfile::tempdir().unwrap();
        for compression in [WriteCompression::Zip, WriteCompression::None] {
            let path = dir.path().join("two.vdb");
            let options = WriteOptions {
                compression,
                ..WriteOptions::default()
            };
            crate::write(&path, &grids, &options).unwrap();
            let bytes = std::fs::read(&path).unwrap();
            let whole = contents(VdbFile::from_bytes(bytes.clone(), &path)).unwrap();
            for (read, written) in whole.iter().zip(&grids) {
                // In the file's order, sorted by origin
                let mut sorted = written.leaves().to_vec();
                sorted.sort_by_key(|l| l.origin);
                assert!(
                    read.0 == sorted,
                    "the leaves read differ from those written"
                );
            }
            assert!(contents(VdbFile::open(&path)).unwrap() == whole);
            // Cut anywhere: the same error either way
            let cut_path = dir.path().join("cut.vdb");
            for cut in (0..bytes.len()).step_by(97) {
                std::fs::write(&cut_path, &bytes[..cut]).unwrap();
                let in_memory = contents(VdbFile::from_bytes(bytes[..cut].to_vec(), &cut_path));
                assert!(in_memory.is_err(), "{cut}");
                let from_file = contents(VdbFile::open(&cut_path));
                assert!(
                    from_file == in_memory,
                    "cut at {cut}: {from_file:?} / {in_memory:?}"
                );
            }
        }
    }
}
