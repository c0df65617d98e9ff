//! Writing `.vdb` files: file format 224 (what OpenVDB 4 to 12 write), float (or
//! double) trees of configuration 5_4_3, leaf and node values raw or zlib-compressed,
//! every value stored (no mask compression), the simplest exact transform map.

use crate::bytes::Writer;
use crate::grid::{ValueType, VdbGrid, TILE_DIM_LEAF, TILE_DIM_LOWER, TILE_DIM_ROOT};
use crate::read::{COMPRESS_ZIP, MAGIC, MAX_FILE_VERSION};
use crate::{MetaValue, VdbError};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::io::{Seek, SeekFrom, Write};
use std::path::Path;

/// How the writer stores node and leaf values.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum WriteCompression {
    /// Raw little-endian float32.
    None,
    /// zlib (OpenVDB's `COMPRESS_ZIP`), falling back to raw per chunk when that is
    /// smaller. The default.
    #[default]
    Zip,
}

/// Writer settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WriteOptions {
    /// How values are stored. Default zlib.
    pub compression: WriteCompression,
    /// The tree's value type: `Float` (`Tree_float_5_4_3`, the default) or `Double`
    /// (`Tree_double_5_4_3`, the f32 values widened exactly).
    pub value_type: ValueType,
}

impl Default for WriteOptions {
    fn default() -> Self {
        Self {
            compression: WriteCompression::Zip,
            value_type: ValueType::Float,
        }
    }
}

/// `io::writeCompressedValues` metadata: every value follows.
const NO_MASK_AND_ALL_VALS: u8 = 6;

/// Slots of a lower internal node: a leaf (its index in the grid) or a tile.
#[derive(Default)]
struct Lower {
    leaves: BTreeMap<usize, usize>,
    tiles: BTreeMap<usize, (f32, bool)>,
}

/// Slots of an upper internal node.
#[derive(Default)]
struct Upper {
    children: BTreeMap<usize, ([i32; 3], Lower)>,
    tiles: BTreeMap<usize, (f32, bool)>,
}

/// A root table entry.
enum Entry {
    Tile(f32, bool),
    Child(Box<Upper>),
}

impl Upper {
    /// The lower node holding `p`, made if absent.
    fn lower(&mut self, p: [i32; 3]) -> &mut Lower {
        let origin = p.map(|v| v & !(TILE_DIM_LOWER as i32 - 1));
        &mut self
            .children
            .entry(slot(p, 5, 7))
            .or_insert_with(|| (origin, Lower::default()))
            .1
    }
}

/// The upper node holding `p`, made if absent (`None` inside a root tile).
fn upper(root: &mut BTreeMap<[i32; 3], Entry>, p: [i32; 3]) -> Option<&mut Upper> {
    let key = p.map(|v| v & !(TILE_DIM_ROOT as i32 - 1));
    match root
        .entry(key)
        .or_insert_with(|| Entry::Child(Box::default()))
    {
        Entry::Child(u) => Some(u),
        Entry::Tile(..) => None,
    }
}

/// Offset of `p` inside a node of `log2` children of `child_log2` voxels each.
fn slot(p: [i32; 3], log2: u32, child_log2: u32) -> usize {
    let mask = (1i32 << (log2 + child_log2)) - 1;
    let c = p.map(|v| ((v & mask) >> child_log2) as usize);
    (c[0] << (2 * log2)) | (c[1] << log2) | c[2]
}

/// Writes `grids` to `path` atomically (a temporary file renamed into place), as a
/// `.vdb` file that OpenVDB reads. Names must be distinct and non-empty; values,
/// background and transform finite, the transform invertible. Leaves are encoded in
/// parallel and streamed to the file: memory beyond the grids is a batch of leaves.
pub fn write(
    path: impl AsRef<Path>,
    grids: &[VdbGrid],
    options: &WriteOptions,
) -> Result<(), VdbError> {
    let path = path.as_ref();
    check(path, grids)?;
    voltrace_core::atomic::write_atomic(path, |f| encode(grids, options, f)).map_err(|source| {
        VdbError::Io {
            path: path.to_owned(),
            source,
        }
    })
}

/// What [`write`] requires of the grids.
fn check(path: &Path, grids: &[VdbGrid]) -> Result<(), VdbError> {
    let invalid = |g: &VdbGrid, message: String| VdbError::InvalidGrid {
        path: path.to_owned(),
        grid: g.name.clone(),
        message,
    };
    for (i, g) in grids.iter().enumerate() {
        if g.name.is_empty() || g.name.contains('\u{1e}') {
            return Err(invalid(g, "names must be non-empty, without \\x1e".into()));
        }
        if grids[..i].iter().any(|o| o.name == g.name) {
            return Err(invalid(g, "two grids of that name".into()));
        }
        let m = &g.transform.world_from_index;
        if !(m.matrix3.is_finite() && m.translation.is_finite()) || m.matrix3.determinant() == 0.0 {
            return Err(invalid(
                g,
                format!("transform {m:?} is singular or not finite"),
            ));
        }
        let finite = g.background.is_finite()
            && g.leaves
                .par_iter()
                .all(|l| l.values.iter().all(|v| v.is_finite()))
            && g.tiles.iter().all(|t| t.value.is_finite());
        if !finite {
            return Err(invalid(
                g,
                "background, voxel and tile values must be finite".into(),
            ));
        }
    }
    Ok(())
}

/// Leaves encoded together, in parallel, before they are written in order.
const LEAF_BATCH: usize = 4096;

/// The file's bytes, written to `f` as they are made; the grid offsets in each
/// descriptor are filled in once its leaves are out.
fn encode<W: Write + Seek>(
    grids: &[VdbGrid],
    options: &WriteOptions,
    f: &mut W,
) -> std::io::Result<()> {
    let mut w = Writer::default();
    // Moves what `w` holds to the file; returns the file position after it
    let mut flushed = 0u64;
    let mut flush = |w: &mut Writer, f: &mut W| -> std::io::Result<u64> {
        f.write_all(&w.buf)?;
        flushed += w.buf.len() as u64;
        w.buf.clear();
        Ok(flushed)
    };

    // Archive header: magic, versions, grid offsets present, UUID, file metadata
    w.buf.extend_from_slice(&MAGIC);
    w.u32(MAX_FILE_VERSION);
    w.u32(10);
    w.u32(0);
    w.u8(1);
    w.buf.extend_from_slice(uuid(grids).as_bytes());
    let mut file_meta = crate::Metadata::default();
    file_meta.set(
        "creator",
        MetaValue::String(format!("voltrace-vdb {}", env!("CARGO_PKG_VERSION"))),
    );
    file_meta.write(&mut w);
    w.u32(grids.len() as u32);

    let flags = match options.compression {
        WriteCompression::None => 0,
        WriteCompression::Zip => COMPRESS_ZIP,
    };
    let out = Out {
        flags,
        double: options.value_type == ValueType::Double,
    };
    for g in grids {
        // Descriptor: name, type, instance parent, then offsets filled in below
        w.string(&g.name);
        w.string(if out.double {
            "Tree_double_5_4_3"
        } else {
            "Tree_float_5_4_3"
        });
        w.string("");
        let offsets_at = flush(&mut w, f)?;
        (0..3).for_each(|_| w.i64(0));
        let grid_pos = flush(&mut w, f)?;
        w.u32(flags);
        grid_metadata(g, out.double).write(&mut w);
        g.transform.write(&mut w);
        let order = write_topology(g, out, &mut w);
        let block_pos = flush(&mut w, f)?;
        let mut end_pos = block_pos;
        for batch in order.chunks(LEAF_BATCH) {
            let encoded: Vec<Vec<u8>> = batch
                .par_iter()
                .map(|&li| {
                    let leaf = &g.leaves[li];
                    let mut lw = Writer::default();
                    lw.mask(&leaf.value_mask);
                    out.values(&mut lw, &leaf.values);
                    lw.buf
                })
                .collect();
            for bytes in encoded {
                w.buf = bytes;
                end_pos = flush(&mut w, f)?;
            }
        }
        f.seek(SeekFrom::Start(offsets_at))?;
        for v in [grid_pos, block_pos, end_pos] {
            f.write_all(&(v as i64).to_le_bytes())?;
        }
        f.seek(SeekFrom::Start(end_pos))?;
    }
    flush(&mut w, f)?;
    Ok(())
}

/// The grid's metadata with the statistics OpenVDB's writer adds recomputed and
/// file-specific entries dropped.
fn grid_metadata(g: &VdbGrid, double: bool) -> crate::Metadata {
    let mut m = g.metadata.clone();
    for key in [
        "file_bbox_min",
        "file_bbox_max",
        "file_voxel_count",
        "file_mem_bytes",
        "file_compression",
        "is_saved_as_half_float",
    ] {
        m.remove(key);
    }
    // Internal types ("__delayedload": leaf sizes of the file read) describe another file
    m.0.retain(|(k, v)| !v.type_name().starts_with("__") && k != "file_delayed_load");
    // OpenVDB takes a grid's name from this entry
    m.set("name", MetaValue::String(g.name.clone()));
    if let Some(b) = g.active_bounds() {
        m.set("file_bbox_min", MetaValue::Vec3i(b.min));
        m.set("file_bbox_max", MetaValue::Vec3i(b.max));
    }
    m.set(
        "file_voxel_count",
        MetaValue::Int64(g.active_voxel_count().min(i64::MAX as u64) as i64),
    );
    m.set("is_saved_as_half_float", MetaValue::Bool(false));
    m.set(
        "value_type",
        MetaValue::String(if double { "double" } else { "float" }.into()),
    );
    m
}

/// Writes the tree's topology; returns the leaves in the order their buffers follow.
fn write_topology(g: &VdbGrid, out: Out, w: &mut Writer) -> Vec<usize> {
    // Sort leaves and tiles into root entries, upper and lower nodes
    let mut root: BTreeMap<[i32; 3], Entry> = BTreeMap::new();
    for t in g.tiles.iter().filter(|t| t.dim == TILE_DIM_ROOT) {
        root.insert(t.origin, Entry::Tile(t.value, t.active));
    }
    for t in g.tiles.iter().filter(|t| t.dim == TILE_DIM_LOWER) {
        if let Some(u) = upper(&mut root, t.origin) {
            u.tiles.insert(slot(t.origin, 5, 7), (t.value, t.active));
        }
    }
    for t in g.tiles.iter().filter(|t| t.dim == TILE_DIM_LEAF) {
        if let Some(l) = upper(&mut root, t.origin).map(|u| u.lower(t.origin)) {
            l.tiles.insert(slot(t.origin, 4, 3), (t.value, t.active));
        }
    }
    for (li, leaf) in g.leaves.iter().enumerate() {
        if let Some(l) = upper(&mut root, leaf.origin).map(|u| u.lower(leaf.origin)) {
            l.leaves.insert(slot(leaf.origin, 4, 3), li);
        }
    }

    // Buffer count, background, tiles, then children
    w.i32(1);
    out.value(w, g.background);
    let n_tiles = root
        .values()
        .filter(|e| matches!(e, Entry::Tile(..)))
        .count();
    w.u32(n_tiles as u32);
    w.u32((root.len() - n_tiles) as u32);
    for (origin, e) in &root {
        if let Entry::Tile(v, active) = e {
            w.coord(*origin);
            out.value(w, *v);
            w.u8(u8::from(*active));
        }
    }
    let mut order = Vec::with_capacity(g.leaves.len());
    let bg = g.background;
    for (origin, e) in &root {
        let Entry::Child(u) = e else { continue };
        w.coord(*origin);
        let n = 1 << 15;
        let (mut cm, mut vm, mut vals) = (vec![0u64; n / 64], vec![0u64; n / 64], vec![bg; n]);
        for &s in u.children.keys() {
            cm[s >> 6] |= 1 << (s & 63);
            vals[s] = 0.0;
        }
        for (&s, &(v, active)) in &u.tiles {
            vals[s] = v;
            if active {
                vm[s >> 6] |= 1 << (s & 63);
            }
        }
        w.mask(&cm);
        w.mask(&vm);
        out.values(w, &vals);
        for (_, lower) in u.children.values() {
            let n = 1 << 12;
            let (mut cm, mut vm, mut vals) = (vec![0u64; n / 64], vec![0u64; n / 64], vec![bg; n]);
            for &s in lower.leaves.keys() {
                cm[s >> 6] |= 1 << (s & 63);
                vals[s] = 0.0;
            }
            for (&s, &(v, active)) in &lower.tiles {
                vals[s] = v;
                if active {
                    vm[s >> 6] |= 1 << (s & 63);
                }
            }
            w.mask(&cm);
            w.mask(&vm);
            out.values(w, &vals);
            for &li in lower.leaves.values() {
                w.mask(&g.leaves[li].value_mask);
                order.push(li);
            }
        }
    }
    order
}

/// How values go out: compression flags and width.
#[derive(Clone, Copy)]
struct Out {
    flags: u32,
    double: bool,
}

impl Out {
    /// One value at full width (background, root tiles).
    fn value(&self, w: &mut Writer, v: f32) {
        if self.double {
            w.f64(v as f64);
        } else {
            w.f32(v);
        }
    }

    /// `io::writeCompressedValues` with every value stored.
    fn values(&self, w: &mut Writer, values: &[f32]) {
        w.u8(NO_MASK_AND_ALL_VALS);
        let raw: Vec<u8> = if self.double {
            values
                .iter()
                .flat_map(|&v| (v as f64).to_le_bytes())
                .collect()
        } else {
            values.iter().flat_map(|v| v.to_le_bytes()).collect()
        };
        if self.flags & COMPRESS_ZIP == 0 {
            w.buf.extend_from_slice(&raw);
            return;
        }
        // zipToStream: the compressed size then the bytes, or minus the raw size then raw
        let z = crate::codec::zlib_compress(&raw);
        if !z.is_empty() && z.len() < raw.len() {
            w.i64(z.len() as i64);
            w.buf.extend_from_slice(&z);
        } else {
            w.i64(-(raw.len() as i64));
            w.buf.extend_from_slice(&raw);
        }
    }
}

/// A deterministic version-4-style UUID from the grids' names and contents, so the
/// same grids give the same file.
fn uuid(grids: &[VdbGrid]) -> String {
    // FNV-1a, 128-bit, over the names and a 64-bit digest of each leaf (made in parallel)
    let mut h: u128 = 0x6c62272e07bb014262b821756295c58d;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= b as u128;
            h = h.wrapping_mul(0x0000000001000000000000000000013B);
        }
    };
    for g in grids {
        eat(g.name.as_bytes());
        let digests: Vec<u64> = g.leaves.par_iter().map(leaf_digest).collect();
        digests.iter().for_each(|d| eat(&d.to_le_bytes()));
    }
    let hex = format!("{h:032x}");
    format!(
        "{}-{}-4{}-8{}-{}",
        &hex[0..8],
        &hex[8..12],
        &hex[13..16],
        &hex[17..20],
        &hex[20..32]
    )
}

/// A 64-bit digest of a leaf's origin and values (splitmix64's finaliser, chained).
fn leaf_digest(l: &crate::Leaf) -> u64 {
    let mix = |mut z: u64| {
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let mut d = l
        .origin
        .iter()
        .fold(0x9e37_79b9_7f4a_7c15u64, |d, &v| mix(d ^ v as u32 as u64));
    for pair in l.values.chunks_exact(2) {
        d = mix(d ^ ((pair[0].to_bits() as u64) << 32 | pair[1].to_bits() as u64));
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slots_match_openvdb_offsets() {
        // InternalNode<_, 4>::coordToOffset: ((x & 127) >> 3) << 8 | ((y & 127) >> 3) << 4 | (z & 127) >> 3
        assert_eq!(slot([8, 0, 0], 4, 3), 256);
        assert_eq!(slot([0, 8, 0], 4, 3), 16);
        assert_eq!(slot([0, 0, 8], 4, 3), 1);
        assert_eq!(slot([-8, -8, -8], 4, 3), 4095);
        assert_eq!(slot([128, 0, 0], 5, 7), 1024);
        assert_eq!(slot([0, 0, -128], 5, 7), 31);
        assert_eq!(uuid(&[]).len(), 36);
    }
}
