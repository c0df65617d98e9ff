//! Decoders for the compressed chunks inside a `.vdb` file: Blosc (version 1 frames
//! with LZ4 or zlib inside, byte shuffle), zlib, and an LZ4 block decoder. Pure Rust
//! and bounds-checked: corrupt input is an error, never a panic or an oversized
//! allocation (every output size is checked against what the caller expects first).

use std::io::Write;

/// Why a chunk could not be decoded.
#[derive(Debug)]
pub(crate) enum CodecError {
    /// The chunk is malformed.
    Corrupt(String),
    /// The chunk is valid but uses something this crate does not decode.
    Unsupported(String),
}

use CodecError::{Corrupt, Unsupported};

/// Blosc header flags (c-blosc 1.x `blosc.h`).
const BLOSC_DOSHUFFLE: u8 = 0x1;
const BLOSC_MEMCPYED: u8 = 0x2;
const BLOSC_DOBITSHUFFLE: u8 = 0x4;
const BLOSC_DONT_SPLIT: u8 = 0x10;
/// Blosc's header length (`BLOSC_MAX_OVERHEAD`).
const BLOSC_HEADER: usize = 16;
/// Splitting rule constants of c-blosc's `blosc_d`.
const MAX_SPLITS: usize = 16;
const MIN_BUFFERSIZE: usize = 128;

/// Decodes a Blosc 1 frame that must hold exactly `expected` bytes.
pub(crate) fn blosc_decompress(src: &[u8], expected: usize) -> Result<Vec<u8>, CodecError> {
    if src.len() < BLOSC_HEADER {
        return Err(Corrupt(format!(
            "Blosc chunk of {} bytes is shorter than its 16-byte header",
            src.len()
        )));
    }
    let word = |at: usize| u32::from_le_bytes([src[at], src[at + 1], src[at + 2], src[at + 3]]);
    let (flags, typesize) = (src[2], src[3] as usize);
    let (nbytes, blocksize, cbytes) = (word(4) as usize, word(8) as usize, word(12) as usize);
    if nbytes != expected {
        return Err(Corrupt(format!(
            "Blosc chunk holds {nbytes} bytes, expected {expected}"
        )));
    }
    if cbytes > src.len() {
        return Err(Corrupt(format!(
            "Blosc chunk claims {cbytes} compressed bytes, only {} present",
            src.len()
        )));
    }
    if flags & BLOSC_DOBITSHUFFLE != 0 {
        return Err(Unsupported(
            "Blosc bit-shuffled chunks (OpenVDB writes byte shuffle)".into(),
        ));
    }
    if flags & BLOSC_MEMCPYED != 0 {
        return src
            .get(BLOSC_HEADER..BLOSC_HEADER + nbytes)
            .map(<[u8]>::to_vec)
            .ok_or_else(|| Corrupt("uncompressed Blosc chunk is truncated".into()));
    }
    if nbytes == 0 {
        return Ok(Vec::new());
    }
    if blocksize == 0 || typesize == 0 {
        return Err(Corrupt(format!(
            "Blosc header has block size {blocksize}, type size {typesize}"
        )));
    }
    let codec = flags >> 5;
    let nblocks = nbytes.div_ceil(blocksize);
    let leftover = nbytes % blocksize;
    let bstarts = src
        .get(BLOSC_HEADER..BLOSC_HEADER + 4 * nblocks)
        .ok_or_else(|| Corrupt(format!("Blosc chunk too short for {nblocks} block offsets")))?;
    let shuffle = flags & BLOSC_DOSHUFFLE != 0 && typesize > 1;
    let mut out = vec![0u8; nbytes];
    let mut tmp = vec![0u8; blocksize.min(nbytes)];
    for b in 0..nblocks {
        let last_partial = b == nblocks - 1 && leftover > 0;
        let bsize = if last_partial { leftover } else { blocksize };
        let at = b * 4;
        let mut pos = u32::from_le_bytes([
            bstarts[at],
            bstarts[at + 1],
            bstarts[at + 2],
            bstarts[at + 3],
        ]) as usize;
        // Split into one stream per byte of the type, as c-blosc's blosc_d decides
        let nsplits = if flags & BLOSC_DONT_SPLIT == 0
            && typesize <= MAX_SPLITS
            && bsize / typesize >= MIN_BUFFERSIZE
            && !last_partial
        {
            typesize
        } else {
            1
        };
        if bsize % nsplits != 0 {
            return Err(Corrupt(format!(
                "Blosc block of {bsize} bytes does not split into {nsplits} streams"
            )));
        }
        let neblock = bsize / nsplits;
        let block = &mut tmp[..bsize];
        for s in 0..nsplits {
            let len = src
                .get(pos..pos + 4)
                .map(|w| i32::from_le_bytes([w[0], w[1], w[2], w[3]]))
                .ok_or_else(|| Corrupt(format!("Blosc block {b} runs past the chunk")))?;
            pos += 4;
            let len = usize::try_from(len)
                .map_err(|_| Corrupt(format!("Blosc stream of negative size {len}")))?;
            let stream = src
                .get(pos..pos + len)
                .ok_or_else(|| Corrupt(format!("Blosc block {b} runs past the chunk")))?;
            pos += len;
            let dst = &mut block[s * neblock..(s + 1) * neblock];
            // A stream as long as its output was stored, not compressed
            if len == neblock {
                dst.copy_from_slice(stream);
                continue;
            }
            let n = match codec {
                1 => lz4_decompress(stream, dst)?,
                3 => zlib_into(stream, dst)?,
                0 => {
                    return Err(Unsupported(
                        "Blosc codec BloscLZ (OpenVDB writes LZ4)".into(),
                    ))
                }
                2 => return Err(Unsupported("Blosc codec Snappy".into())),
                4 => return Err(Unsupported("Blosc codec Zstd".into())),
                c => return Err(Corrupt(format!("unknown Blosc codec {c}"))),
            };
            if n != neblock {
                return Err(Corrupt(format!(
                    "Blosc stream decoded to {n} bytes, expected {neblock}"
                )));
            }
        }
        // Undo the byte shuffle: byte j of element i was stored at j * count + i
        let dst = &mut out[b * blocksize..b * blocksize + bsize];
        if shuffle {
            let count = bsize / typesize;
            for i in 0..count {
                for j in 0..typesize {
                    dst[i * typesize + j] = block[j * count + i];
                }
            }
            let tail = count * typesize;
            dst[tail..].copy_from_slice(&block[tail..]);
        } else {
            dst.copy_from_slice(block);
        }
    }
    Ok(out)
}

/// Decodes one LZ4 block (the raw block format, no frame) into `dst`; returns the
/// number of bytes written.
pub(crate) fn lz4_decompress(src: &[u8], dst: &mut [u8]) -> Result<usize, CodecError> {
    let bad = |m: &str| Corrupt(format!("LZ4 block: {m}"));
    let (mut s, mut d) = (0usize, 0usize);
    // Lengths of 15 continue in bytes of 255 until a smaller byte.
    let extend = |s: &mut usize, mut n: usize| -> Result<usize, CodecError> {
        loop {
            let b = *src.get(*s).ok_or_else(|| bad("length runs past the end"))?;
            *s += 1;
            n += b as usize;
            if b != 255 {
                return Ok(n);
            }
        }
    };
    loop {
        let token = *src.get(s).ok_or_else(|| bad("missing token"))?;
        s += 1;
        let mut lit = (token >> 4) as usize;
        if lit == 15 {
            lit = extend(&mut s, lit)?;
        }
        let literal = src
            .get(s..s + lit)
            .ok_or_else(|| bad("literals run past the end"))?;
        dst.get_mut(d..d + lit)
            .ok_or_else(|| bad("output overflows"))?
            .copy_from_slice(literal);
        s += lit;
        d += lit;
        // The last sequence has literals only
        if s == src.len() {
            return Ok(d);
        }
        let off = src
            .get(s..s + 2)
            .map(|o| u16::from_le_bytes([o[0], o[1]]) as usize)
            .ok_or_else(|| bad("offset runs past the end"))?;
        s += 2;
        if off == 0 || off > d {
            return Err(bad(&format!("match offset {off} at output byte {d}")));
        }
        let mut len = (token & 15) as usize;
        if len == 15 {
            len = extend(&mut s, len)?;
        }
        len += 4;
        if d + len > dst.len() {
            return Err(bad("output overflows"));
        }
        // Matches may overlap their own output: copy forwards byte by byte
        for i in 0..len {
            dst[d + i] = dst[d + i - off];
        }
        d += len;
    }
}

/// Inflates a zlib stream into `dst`; returns the bytes written (an error if the
/// stream holds more than `dst` takes).
fn zlib_into(src: &[u8], dst: &mut [u8]) -> Result<usize, CodecError> {
    Inflater::new().inflate_into(src, dst)?;
    Ok(dst.len())
}

/// Inflates a zlib stream that must hold exactly `expected` bytes.
#[cfg(test)]
fn zlib_decompress(src: &[u8], expected: usize) -> Result<Vec<u8>, CodecError> {
    let mut out = vec![0; expected];
    Inflater::new().inflate_into(src, &mut out)?;
    Ok(out)
}

/// A zlib inflater kept between chunks (its state and window allocated once), for
/// the many small streams of a grid's leaf buffers.
pub(crate) struct Inflater(flate2::Decompress);

impl Inflater {
    pub(crate) fn new() -> Self {
        Self(flate2::Decompress::new(true))
    }

    /// Inflates the zlib stream `src`, which must hold exactly `dst.len()` bytes,
    /// into `dst`.
    pub(crate) fn inflate_into(&mut self, src: &[u8], dst: &mut [u8]) -> Result<(), CodecError> {
        use flate2::{FlushDecompress, Status};
        let expected = dst.len();
        self.0.reset(true);
        let status = self
            .0
            .decompress(src, dst, FlushDecompress::Finish)
            .map_err(|e| Corrupt(format!("zlib chunk: {e}")))?;
        let written = self.0.total_out() as usize;
        match status {
            Status::StreamEnd if written == expected => Ok(()),
            // The output is full and the stream goes on
            _ if written == expected => {
                let mut more = [0u8; 1];
                let consumed = self.0.total_in() as usize;
                let tail = src.get(consumed..).unwrap_or(&[]);
                match self.0.decompress(tail, &mut more, FlushDecompress::Finish) {
                    Ok(Status::StreamEnd) if self.0.total_out() as usize == expected => Ok(()),
                    Ok(_) if self.0.total_out() as usize > expected => Err(Corrupt(format!(
                        "zlib chunk holds more than {expected} bytes, expected {expected}"
                    ))),
                    Ok(_) => Err(Corrupt(format!(
                        "zlib chunk: truncated after {expected} bytes"
                    ))),
                    Err(e) => Err(Corrupt(format!("zlib chunk: {e}"))),
                }
            }
            _ => Err(Corrupt(format!(
                "zlib chunk holds {written} bytes, expected {expected}"
            ))),
        }
    }
}

/// Deflates `data` into a zlib stream (what OpenVDB's `zipToStream` writes).
pub(crate) fn zlib_compress(data: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    // Writing into a Vec cannot fail
    let _ = e.write_all(data);
    e.finish().unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lz4_literals_and_overlapping_matches() {
        // "abc" then a match of 9 at offset 3 -> "abcabcabcabc", then literal "Z".
        let block = [0x35, b'a', b'b', b'c', 3, 0, 0x10, b'Z'];
        let mut out = [0u8; 13];
        assert_eq!(lz4_decompress(&block, &mut out).unwrap(), 13);
        assert_eq!(&out, b"abcabcabcabcZ");
        // Offsets before the start, truncation and overflow are errors.
        assert!(lz4_decompress(&[0x10, b'a', 5, 0], &mut out).is_err());
        assert!(lz4_decompress(&[0xf0], &mut out).is_err());
        assert!(
            lz4_decompress(&[0x35, b'a', b'b', b'c', 3, 0, 0x10, b'Z'], &mut [0u8; 5]).is_err()
        );
    }

    #[test]
    fn blosc_memcpyed_and_shuffled_frames() {
        // A memcpyed frame.
        let mut f = vec![2, 1, BLOSC_MEMCPYED, 4, 8, 0, 0, 0, 8, 0, 0, 0, 24, 0, 0, 0];
        f.extend_from_slice(&[1, 2, 3, 4, 5, 6, 7, 8]);
        assert_eq!(
            blosc_decompress(&f, 8).unwrap(),
            vec![1, 2, 3, 4, 5, 6, 7, 8]
        );
        assert!(blosc_decompress(&f, 12).is_err());
        // A shuffled, single-stream frame stored verbatim (stream length == block size).
        let mut f = vec![2, 1, BLOSC_DOSHUFFLE | BLOSC_DONT_SPLIT | (1 << 5), 4];
        f.extend_from_slice(&8u32.to_le_bytes()); // nbytes
        f.extend_from_slice(&8u32.to_le_bytes()); // blocksize
        f.extend_from_slice(&32u32.to_le_bytes()); // cbytes
        f.extend_from_slice(&20u32.to_le_bytes()); // bstarts[0]
        f.extend_from_slice(&8i32.to_le_bytes());
        f.extend_from_slice(&[1, 5, 2, 6, 3, 7, 4, 8]);
        assert_eq!(
            blosc_decompress(&f, 8).unwrap(),
            vec![1, 2, 3, 4, 5, 6, 7, 8]
        );
        for cut in 0..f.len() {
            assert!(blosc_decompress(&f[..cut], 8).is_err(), "cut {cut}");
        }
    }

    #[test]
    fn blosc_split_streams_with_zlib_inside() {
        // 128 floats, byte-shuffled, split into 4 streams (no DONT_SPLIT flag: the
        // rule of c-blosc before the flag), each stream zlib-compressed.
        let values: Vec<f32> = (0..128).map(|i| (i / 8) as f32 * 0.5).collect();
        let raw: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let shuffled: Vec<u8> = (0..4)
            .flat_map(|j| (0..128).map(move |i| (i, j)))
            .map(|(i, j)| raw[i * 4 + j])
            .collect();
        let mut body = Vec::new();
        for s in shuffled.chunks(128) {
            let z = zlib_compress(s);
            body.extend_from_slice(&(z.len() as i32).to_le_bytes());
            body.extend_from_slice(&z);
        }
        let mut f = vec![2, 1, BLOSC_DOSHUFFLE | (3 << 5), 4];
        f.extend_from_slice(&512u32.to_le_bytes());
        f.extend_from_slice(&512u32.to_le_bytes());
        f.extend_from_slice(&((20 + body.len()) as u32).to_le_bytes());
        f.extend_from_slice(&20u32.to_le_bytes());
        f.extend_from_slice(&body);
        assert_eq!(blosc_decompress(&f, 512).unwrap(), raw);
        // Codecs not decoded are named.
        let mut zstd = f.clone();
        zstd[2] = BLOSC_DOSHUFFLE | (4 << 5);
        assert!(matches!(blosc_decompress(&zstd, 512), Err(Unsupported(m)) if m.contains("Zstd")));
    }

    #[test]
    fn zlib_round_trip_and_size_check() {
        let data: Vec<u8> = (0..1000u32).map(|i| (i % 7) as u8).collect();
        let z = zlib_compress(&data);
        assert_eq!(zlib_decompress(&z, 1000).unwrap(), data);
        assert!(zlib_decompress(&z, 999).is_err());
        assert!(zlib_decompress(&z, 1001).is_err());
        assert!(zlib_decompress(&z[..z.len() / 2], 1000).is_err());
        // One inflater for many streams, exact sizes or not
        let mut inflater = Inflater::new();
        let other: Vec<u8> = (0..300u32).map(|i| (i * 31 % 251) as u8).collect();
        let zo = zlib_compress(&other);
        for _ in 0..3 {
            let mut out = vec![0; 1000];
            inflater.inflate_into(&z, &mut out).unwrap();
            assert_eq!(out, data);
            assert!(inflater.inflate_into(&z, &mut out[..999]).is_err());
            let mut out = vec![0; 300];
            inflater.inflate_into(&zo, &mut out).unwrap();
            assert_eq!(out, other);
            assert!(inflater
                .inflate_into(&zo[..zo.len() - 3], &mut out)
                .is_err());
        }
    }
}
