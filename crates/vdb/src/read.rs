//! Reading `.vdb` files: the archive header, grid descriptors, and a grid's tree
//! (root, two internal levels, leaves), following OpenVDB's `io::File`,
//! `Archive::readGrid`, `RootNode`/`InternalNode`/`LeafNode::readTopology` and
//! `readBuffers`, and `io::readCompressedValues`.

use crate::bytes::Reader;
use crate::codec::{self, CodecError, Inflater};
use crate::grid::{
    Tile, ValueType, VdbGrid, LEAF_VOXELS, TILE_DIM_LEAF, TILE_DIM_LOWER, TILE_DIM_ROOT,
};
use crate::source::{Source, Window, FIRST_WINDOW, LEAF_WINDOW};
use crate::topology::{check_tree, GridTopology, LeafTopology};
use crate::{MetaValue, Metadata, Transform, VdbError};
use std::path::{Path, PathBuf};

/// The magic number that opens every `.vdb` file (" BDV" then four zero bytes).
pub(crate) const MAGIC: [u8; 8] = [0x20, 0x42, 0x44, 0x56, 0, 0, 0, 0];
/// Oldest file format read: per-node compression metadata (OpenVDB 2.x and later).
pub const MIN_FILE_VERSION: u32 = 222;
/// Newest file format read (and the one written): OpenVDB 4 to 12.
pub const MAX_FILE_VERSION: u32 = 224;

/// Compression flags (OpenVDB `io::COMPRESS_*`).
pub(crate) const COMPRESS_ZIP: u32 = 0x1;
pub(crate) const COMPRESS_ACTIVE_MASK: u32 = 0x2;
pub(crate) const COMPRESS_BLOSC: u32 = 0x4;

/// Per-node metadata codes of `io::readCompressedValues`.
const NO_MASK_OR_INACTIVE_VALS: u8 = 0;
const NO_MASK_AND_ONE_INACTIVE_VAL: u8 = 2;
const MASK_AND_NO_INACTIVE_VALS: u8 = 3;
const MASK_AND_ONE_INACTIVE_VAL: u8 = 4;
const MASK_AND_TWO_INACTIVE_VALS: u8 = 5;
const NO_MASK_AND_ALL_VALS: u8 = 6;

/// OpenVDB separates a repeated grid name from its index with this byte.
const NAME_SUFFIX_SEP: char = '\u{1e}';

/// A grid's entry in the file: name, type and where its data lies.
#[derive(Clone, Debug, PartialEq)]
pub struct GridDescriptor {
    /// The grid's name (a `\x1e`-separated suffix of repeated names removed).
    pub name: String,
    /// The name as stored, suffix included.
    pub unique_name: String,
    /// OpenVDB's tree type, e.g. `Tree_float_5_4_3` (`_HalfFloat` appended when the
    /// values are stored as 16-bit halves).
    pub grid_type: String,
    /// For an instanced grid, the grid whose tree it shares (else empty).
    pub instance_parent: String,
    /// The grid's metadata.
    pub metadata: Metadata,
    grid_pos: u64,
    block_pos: u64,
    end_pos: u64,
    compression: u32,
}

/// An open `.vdb` file: its header and the descriptors of its grids. Trees are read
/// on demand by [`VdbFile::read_grid`], from where they lie in the file: the file is
/// never held in memory whole.
#[derive(Debug)]
pub struct VdbFile {
    path: PathBuf,
    source: Source,
    /// File format version (222 to 224).
    pub file_version: u32,
    /// Version (major, minor) of the library that wrote the file.
    pub library_version: (u32, u32),
    /// The file's UUID string.
    pub uuid: String,
    /// File-level metadata (`creator`, ...).
    pub metadata: Metadata,
    /// The grids, in file order.
    pub grids: Vec<GridDescriptor>,
}

impl VdbFile {
    /// Opens `path` and reads its header and grid descriptors.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, VdbError> {
        let path = path.as_ref();
        let source = voltrace_core::input::check_regular_file(path)
            .and_then(|()| std::fs::File::open(path))
            .and_then(|file| {
                Ok(Source::File {
                    len: file.metadata()?.len(),
                    file,
                })
            })
            .map_err(|source| VdbError::Io {
                path: path.to_owned(),
                source,
            })?;
        Self::from_source(source, path.to_owned())
    }

    /// Parses a file already in memory; `path` names it in errors.
    pub fn from_bytes(data: Vec<u8>, path: impl Into<PathBuf>) -> Result<Self, VdbError> {
        Self::from_source(Source::Bytes(data), path.into())
    }

    fn from_source(source: Source, path: PathBuf) -> Result<Self, VdbError> {
        let header = read_header(&source, &path)?;
        Ok(Self {
            path,
            source,
            file_version: header.0,
            library_version: header.1,
            uuid: header.2,
            metadata: header.3,
            grids: header.4,
        })
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The grids' names, in file order.
    pub fn grid_names(&self) -> Vec<&str> {
        self.grids.iter().map(|g| g.name.as_str()).collect()
    }

    fn descriptor(&self, name: &str) -> Result<&GridDescriptor, VdbError> {
        self.grids
            .iter()
            .find(|g| g.unique_name == name)
            .or_else(|| self.grids.iter().find(|g| g.name == name))
            .ok_or_else(|| VdbError::UnknownGrid {
                path: self.path.clone(),
                name: name.to_owned(),
                available: self.grids.iter().map(|g| g.name.clone()).collect(),
            })
    }

    /// Reads the grid named `name` (leaves, tiles, transform, metadata).
    pub fn read_grid(&self, name: &str) -> Result<VdbGrid, VdbError> {
        self.read_topology(name)?.into_grid()
    }

    /// Reads the tree of the grid named `name` (tiles, leaves' origins and masks,
    /// transform, metadata), its values left to decode leaf by leaf
    /// ([`GridTopology::decoder`]).
    pub fn read_topology(&self, name: &str) -> Result<GridTopology<'_>, VdbError> {
        let gd = self.descriptor(name)?;
        // An instance shares the tree of its parent; its own data is the transform
        let tree_gd = if gd.instance_parent.is_empty() {
            gd
        } else {
            let parent = self.descriptor(&gd.instance_parent)?;
            if !parent.instance_parent.is_empty() {
                return Err(VdbError::Unsupported {
                    path: self.path.clone(),
                    message: format!(
                        "grid \"{}\" is an instance of an instance (\"{}\")",
                        gd.name, parent.name
                    ),
                });
            }
            parent
        };
        read_topology(&self.source, &self.path, gd, tree_gd)
    }

    /// Reads the first grid (for files holding one).
    pub fn read_first_grid(&self) -> Result<VdbGrid, VdbError> {
        match self.grids.first() {
            Some(g) => self.read_grid(&g.unique_name.clone()),
            None => Err(VdbError::UnknownGrid {
                path: self.path.clone(),
                name: String::new(),
                available: Vec::new(),
            }),
        }
    }
}

/// Reads the grid `name` of the file at `path`.
pub fn read(path: impl AsRef<Path>, name: &str) -> Result<VdbGrid, VdbError> {
    VdbFile::open(path)?.read_grid(name)
}

type Header = (u32, (u32, u32), String, Metadata, Vec<GridDescriptor>);

fn read_header(src: &Source, path: &Path) -> Result<Header, VdbError> {
    let (version, library, uuid, metadata, count, mut pos) =
        src.parse_at(path, 0, "the header", FIRST_WINDOW, |r| {
            let magic = r.array::<8>("the magic number")?;
            if magic != MAGIC {
                return Err(VdbError::Corrupt {
                    path: r.path(),
                    offset: 0,
                    message: format!("not an OpenVDB file (magic bytes {magic:02x?})"),
                });
            }
            let version = r.u32("the file version")?;
            if !(MIN_FILE_VERSION..=MAX_FILE_VERSION).contains(&version) {
                return Err(r.unsupported(format!(
                    "file format version {version} (supported: {MIN_FILE_VERSION} to {MAX_FILE_VERSION})"
                )));
            }
            let library = (r.u32("the library version")?, r.u32("the library version")?);
            let has_offsets = r.u8("the grid offsets flag")?;
            if has_offsets != 1 {
                return Err(
                    r.unsupported("a file without grid offsets (a stream, not a file)".into())
                );
            }
            let uuid = String::from_utf8_lossy(r.bytes(36, "the file UUID")?).into_owned();
            let metadata = Metadata::read(r, "the file metadata")?;
            let count = r.u32("the grid count")? as usize;
            if count > r.remaining() / 24 {
                return Err(r.corrupt(format!("{count} grids cannot fit in the file")));
            }
            Ok((version, library, uuid, metadata, count, r.pos()))
        })?;
    let mut grids = Vec::with_capacity(count);
    for g in 0..count {
        let what = format!("grid descriptor {g}");
        let (unique_name, grid_type, instance_parent, [grid_pos, block_pos, end_pos]) =
            src.parse_at(path, pos, &what, FIRST_WINDOW, |r| {
                let unique_name = r.string(&what)?;
                let grid_type = r.string(&what)?;
                let instance_parent = r.string(&what)?;
                let [grid_pos, block_pos, end_pos] = [0; 3].map(|_| r.i64(&what));
                let [grid_pos, block_pos, end_pos] = [grid_pos?, block_pos?, end_pos?];
                let here = r.pos() as i64;
                let len = r.len() as i64;
                // An instance has no blocks of its own (block offset 0)
                let blocks_ok = !instance_parent.is_empty()
                    || (grid_pos <= block_pos && block_pos <= end_pos);
                if !(here <= grid_pos && grid_pos <= end_pos && end_pos <= len && blocks_ok) {
                    return Err(r.corrupt(format!(
                        "{what} (\"{unique_name}\"): offsets {grid_pos}, {block_pos}, {end_pos} are out of order or past the end ({len} bytes)"
                    )));
                }
                Ok((unique_name, grid_type, instance_parent, [grid_pos, block_pos, end_pos].map(|v| v as u64)))
            })?;
        // The grid's compression flags and metadata open its data
        let (compression, metadata) = src.parse_at(path, grid_pos, &what, FIRST_WINDOW, |r| {
            let compression = r.u32(&format!("{what}: compression flags"))?;
            let metadata = Metadata::read(r, &format!("the metadata of grid \"{unique_name}\""))?;
            Ok((compression, metadata))
        })?;
        let name = unique_name
            .split(NAME_SUFFIX_SEP)
            .next()
            .unwrap_or("")
            .to_owned();
        grids.push(GridDescriptor {
            name,
            unique_name,
            grid_type,
            instance_parent,
            metadata,
            grid_pos,
            block_pos,
            end_pos,
            compression,
        });
        pos = end_pos;
    }
    Ok((version, library, uuid, metadata, grids))
}

/// How values are stored: type width and half precision.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Codec {
    value_type: ValueType,
    half: bool,
    compression: u32,
    background: f32,
}

impl Codec {
    /// Bytes of one full-width value (background, tiles, inactive values).
    fn width(&self) -> usize {
        match self.value_type {
            ValueType::Float => 4,
            ValueType::Double => 8,
        }
    }

    fn value(&self, r: &mut Reader, what: &str) -> Result<f32, VdbError> {
        Ok(match self.value_type {
            ValueType::Float => r.f32(what)?,
            ValueType::Double => r.f64(what)? as f32,
        })
    }
}

fn parse_grid_type(path: &Path, gd: &GridDescriptor) -> Result<(ValueType, bool), VdbError> {
    let half_meta = matches!(
        gd.metadata.get("is_saved_as_half_float"),
        Some(MetaValue::Bool(true))
    );
    let (base, half_suffix) = match gd.grid_type.strip_suffix("_HalfFloat") {
        Some(b) => (b, true),
        None => (gd.grid_type.as_str(), false),
    };
    let value_type = match base {
        "Tree_float_5_4_3" => ValueType::Float,
        "Tree_double_5_4_3" => ValueType::Double,
        other => {
            return Err(VdbError::Unsupported {
                path: path.to_owned(),
                message: format!(
                    "grid \"{}\" has tree type {other}: only scalar float and double trees of configuration 5_4_3 are read",
                    gd.name
                ),
            })
        }
    };
    Ok((value_type, half_meta || half_suffix))
}

/// Reads a grid's transform and topology: tiles, and each leaf's origin, active mask
/// and where its buffer lies (headers checked, data skipped). Values are decoded
/// later, leaf by leaf, by [`GridTopology::decoder`].
pub(crate) fn read_topology<'a>(
    src: &'a Source,
    path: &'a Path,
    gd: &GridDescriptor,
    tree_gd: &GridDescriptor,
) -> Result<GridTopology<'a>, VdbError> {
    let (value_type, half) = parse_grid_type(path, tree_gd)?;
    let compression = tree_gd.compression;
    if compression & !(COMPRESS_ZIP | COMPRESS_ACTIVE_MASK | COMPRESS_BLOSC) != 0 {
        return Err(VdbError::Unsupported {
            path: path.to_owned(),
            message: format!("grid \"{}\": compression flags {compression:#x}", gd.name),
        });
    }
    // This grid's transform follows its compression flags and metadata; an instance
    // shares the tree that follows its parent's
    let transform_and_end = |r: &mut Reader| {
        r.u32("compression flags")?;
        Metadata::read(r, "grid metadata")?;
        let transform = Transform::read(r)?;
        Ok((transform, r.pos()))
    };
    let (transform, mut tree_pos) = src.parse_at(
        path,
        gd.grid_pos,
        "grid data",
        FIRST_WINDOW,
        transform_and_end,
    )?;
    if !gd.instance_parent.is_empty() {
        tree_pos = src
            .parse_at(
                path,
                tree_gd.grid_pos,
                "grid data",
                FIRST_WINDOW,
                transform_and_end,
            )?
            .1;
    }

    // Topology: buffer count, root background, tiles and children
    let mut codec = Codec {
        value_type,
        half,
        compression,
        background: 0.0,
    };
    let (mut leaves, tiles) = src.parse_at(path, tree_pos, "the tree", FIRST_WINDOW, |r| {
        read_tree(r, &mut codec)
    })?;
    // Where each leaf's buffer lies (its header read, its data skipped), a window of
    // buffers at a time
    let mut scratch = Scratch::default();
    let mut next = 0;
    let mut pos = tree_gd.block_pos;
    while next < leaves.len() {
        (next, pos) = src.parse_at(path, pos, "the grid's leaf buffers", LEAF_WINDOW, |r| {
            let mut k = next;
            while k < leaves.len() {
                let start = r.pos();
                match read_leaf_buffer(r, &codec, &mut leaves[k], &mut scratch) {
                    Ok(()) => k += 1,
                    // The window ends inside this buffer: the next window starts here
                    Err(VdbError::Truncated { .. }) if k > next && r.window_end() < r.len() => {
                        return Ok((k, start));
                    }
                    Err(e) => return Err(e),
                }
            }
            Ok((k, r.pos()))
        })?;
    }
    if pos > tree_gd.end_pos {
        return Err(VdbError::Corrupt {
            path: path.to_owned(),
            offset: pos,
            message: format!(
                "grid \"{}\" runs past its end offset {}",
                gd.name, tree_gd.end_pos
            ),
        });
    }
    check_tree(leaves.iter().map(|l| l.origin), &tiles).map_err(|message| VdbError::Corrupt {
        path: path.to_owned(),
        offset: tree_gd.grid_pos,
        message: format!("grid \"{}\": {message}", gd.name),
    })?;
    Ok(GridTopology {
        name: gd.name.clone(),
        transform,
        metadata: gd.metadata.clone(),
        value_type,
        saved_as_half: half,
        compression,
        background: codec.background,
        leaves,
        tiles,
        source: src,
        path,
        codec,
    })
}

/// The tree above the leaf buffers: the root's background, tiles and children, and
/// below them the internal nodes and each leaf's origin and topology mask (in the order
/// their buffers follow).
fn read_tree(
    r: &mut Reader,
    codec: &mut Codec,
) -> Result<(Vec<LeafTopology>, Vec<Tile>), VdbError> {
    let _buffer_count = r.i32("the tree's buffer count")?;
    codec.background = codec.value(r, "the background value")?;
    let n_tiles = r.u32("the root's tile count")? as usize;
    let n_children = r.u32("the root's child count")? as usize;
    let tile_bytes = 12 + codec.width() + 1;
    if n_tiles > r.remaining() / tile_bytes {
        return Err(r.corrupt(format!("{n_tiles} root tiles cannot fit in the file")));
    }
    // A child takes at least its origin and two 4 KiB masks
    if n_children > r.remaining() / (12 + 8192) {
        return Err(r.corrupt(format!("{n_children} root children cannot fit in the file")));
    }
    let mut tiles = Vec::new();
    for _ in 0..n_tiles {
        let origin = r.coord("a root tile")?;
        let value = codec.value(r, "a root tile")?;
        let active = r.u8("a root tile")? != 0;
        if origin
            .iter()
            .any(|v| v.rem_euclid(TILE_DIM_ROOT as i32) != 0)
        {
            return Err(r.corrupt(format!(
                "root tile origin {origin:?} is not a multiple of 4096"
            )));
        }
        if active || value != codec.background {
            tiles.push(Tile {
                origin,
                dim: TILE_DIM_ROOT,
                value,
                active,
            });
        }
    }
    let mut children: Vec<([i32; 3], Vec<LeafTopology>)> = Vec::with_capacity(n_children);
    let mut scratch = Scratch::default();
    for _ in 0..n_children {
        let origin = r.coord("a root child's origin")?;
        if origin
            .iter()
            .any(|v| v.rem_euclid(TILE_DIM_ROOT as i32) != 0)
        {
            return Err(r.corrupt(format!(
                "root child origin {origin:?} is not a multiple of 4096"
            )));
        }
        let mut leaves = Vec::new();
        read_internal(r, codec, origin, 5, &mut leaves, &mut tiles, &mut scratch)?;
        children.push((origin, leaves));
    }
    // Buffers follow in the root's (sorted) order of children
    children.sort_by_key(|c| c.0);
    if let Some(w) = children.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(r.corrupt(format!("two root children at {:?}", w[0].0)));
    }
    Ok((children.into_iter().flat_map(|c| c.1).collect(), tiles))
}

/// A leaf's buffer: its value mask, then its values (checked, skipped); notes where it
/// lies.
fn read_leaf_buffer(
    r: &mut Reader,
    codec: &Codec,
    leaf: &mut LeafTopology,
    scratch: &mut Scratch,
) -> Result<(), VdbError> {
    let mask = r.mask(8, "a leaf's value mask")?;
    leaf.value_mask.copy_from_slice(&mask);
    leaf.start = r.pos();
    read_values(r, codec, &leaf.value_mask, "a leaf buffer", None, scratch)?;
    leaf.len = (r.pos() - leaf.start) as usize;
    Ok(())
}

/// Decodes the values of `leaf` (its buffer found by [`read_topology`]) into `out`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn decode_leaf(
    src: &Source,
    path: &Path,
    codec: &Codec,
    leaf: &LeafTopology,
    out: &mut [f32; LEAF_VOXELS],
    scratch: &mut Scratch,
    window: &mut Window,
) -> Result<(), VdbError> {
    let mut r = window.reader(src, path, leaf.start, leaf.len)?;
    read_values(
        &mut r,
        codec,
        &leaf.value_mask,
        "a leaf buffer",
        Some(out),
        scratch,
    )
}

/// Reads an internal node's topology (log2 dimension `log2`: 5 or 4) and, below it,
/// its children; leaves get their topology masks and background values.
fn read_internal(
    r: &mut Reader,
    codec: &Codec,
    origin: [i32; 3],
    log2: u32,
    leaves: &mut Vec<LeafTopology>,
    tiles: &mut Vec<Tile>,
    scratch: &mut Scratch,
) -> Result<(), VdbError> {
    let size = 1usize << (3 * log2);
    let words = size / 64;
    let what = if log2 == 5 {
        "an upper internal node"
    } else {
        "a lower internal node"
    };
    let child_mask = r.mask(words, what)?;
    let value_mask = r.mask(words, what)?;
    let mut values = vec![0.0f32; size];
    read_values(r, codec, &value_mask, what, Some(&mut values), scratch)?;
    // Children cover 2^child_log2 voxels: 128 under the upper node, 8 under the lower
    let child_log2 = if log2 == 5 { 7 } else { 3 };
    let dim = 1u32 << log2;
    let child_origin = |n: usize| {
        let (x, y, z) = (
            n >> (2 * log2),
            (n >> log2) & (dim as usize - 1),
            n & (dim as usize - 1),
        );
        [
            origin[0] + ((x as i32) << child_log2),
            origin[1] + ((y as i32) << child_log2),
            origin[2] + ((z as i32) << child_log2),
        ]
    };
    let bit = |m: &[u64], n: usize| m[n >> 6] >> (n & 63) & 1 == 1;
    for (n, &value) in values.iter().enumerate() {
        if bit(&child_mask, n) {
            if log2 == 5 {
                read_internal(r, codec, child_origin(n), 4, leaves, tiles, scratch)?;
            } else {
                let mut leaf = LeafTopology {
                    origin: child_origin(n),
                    value_mask: [0; 8],
                    start: 0,
                    len: 0,
                };
                let mask = r.mask(8, "a leaf's topology")?;
                leaf.value_mask.copy_from_slice(&mask);
                leaves.push(leaf);
            }
        } else {
            let active = bit(&value_mask, n);
            if active || value != codec.background {
                tiles.push(Tile {
                    origin: child_origin(n),
                    dim: if log2 == 5 {
                        TILE_DIM_LOWER
                    } else {
                        TILE_DIM_LEAF
                    },
                    value,
                    active,
                });
            }
        }
    }
    Ok(())
}

/// Reusable buffers for decoding value buffers: the inflated bytes, the stored
/// values, and the inflater.
pub(crate) struct Scratch {
    bytes: Vec<u8>,
    values: Vec<f32>,
    inflater: Inflater,
}

impl Default for Scratch {
    fn default() -> Self {
        Self {
            bytes: Vec::new(),
            values: Vec::new(),
            inflater: Inflater::new(),
        }
    }
}

/// A node's value buffer of `value_mask.len() * 64` values (OpenVDB's
/// `readCompressedValues`): only the active ones may be stored (mask compression),
/// the others rebuilt from the background, one or two stored inactive values and a
/// selection mask. With `out` given the values are decoded into it; without, the
/// header is checked and the data skipped.
fn read_values(
    r: &mut Reader,
    codec: &Codec,
    value_mask: &[u64],
    what: &str,
    out: Option<&mut [f32]>,
    scratch: &mut Scratch,
) -> Result<(), VdbError> {
    let count = value_mask.len() * 64;
    let start = r.pos();
    let meta = r.u8(what)?;
    if meta > NO_MASK_AND_ALL_VALS {
        return Err(r.corrupt(format!("{what}: unknown compression metadata {meta}")));
    }
    let bg = codec.background;
    let mut inactive0 = if meta == NO_MASK_OR_INACTIVE_VALS {
        bg
    } else {
        -bg
    };
    let mut inactive1 = bg;
    if matches!(
        meta,
        NO_MASK_AND_ONE_INACTIVE_VAL | MASK_AND_ONE_INACTIVE_VAL | MASK_AND_TWO_INACTIVE_VALS
    ) {
        inactive0 = codec.value(r, what)?;
        if meta == MASK_AND_TWO_INACTIVE_VALS {
            inactive1 = codec.value(r, what)?;
        }
    }
    let words = value_mask.len();
    let selection = if matches!(
        meta,
        MASK_AND_NO_INACTIVE_VALS | MASK_AND_ONE_INACTIVE_VAL | MASK_AND_TWO_INACTIVE_VALS
    ) {
        Some(r.mask(words, what)?)
    } else {
        None
    };
    let mask_compressed = codec.compression & COMPRESS_ACTIVE_MASK != 0;
    let stored = if mask_compressed && meta != NO_MASK_AND_ALL_VALS {
        value_mask.iter().map(|w| w.count_ones() as usize).sum()
    } else {
        count
    };
    let width = if codec.half { 2 } else { codec.width() };
    // OpenVDB's HalfReader reads nothing at all for zero values (not even a size)
    let bytes: &[u8] = if codec.half && stored == 0 {
        &[]
    } else {
        match read_data(
            r,
            codec.compression,
            stored * width,
            what,
            start,
            out.is_some(),
            scratch,
        )? {
            Some(Chunk::File(b)) => b,
            Some(Chunk::Scratch) => &scratch.bytes,
            None => return Ok(()),
        }
    };
    let Some(out) = out else {
        return Ok(());
    };
    let vals: &mut [f32] = if stored == count {
        &mut out[..count]
    } else {
        scratch.values.clear();
        scratch.values.resize(stored, 0.0);
        &mut scratch.values
    };
    match (codec.half, codec.value_type) {
        (true, _) => {
            for (v, b) in vals.iter_mut().zip(bytes.chunks_exact(2)) {
                *v = half::f16::from_le_bytes([b[0], b[1]]).to_f32();
            }
        }
        (false, ValueType::Float) => {
            for (v, b) in vals.iter_mut().zip(bytes.chunks_exact(4)) {
                *v = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
            }
        }
        (false, ValueType::Double) => {
            for (v, b) in vals.iter_mut().zip(bytes.chunks_exact(8)) {
                *v = f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]) as f32;
            }
        }
    }
    if stored == count {
        return Ok(());
    }
    // Put the active values back in place and rebuild the inactive ones
    let bit = |m: &[u64], n: usize| m[n >> 6] >> (n & 63) & 1 == 1;
    let mut next = scratch.values.iter();
    for (n, o) in out[..count].iter_mut().enumerate() {
        *o = if bit(value_mask, n) {
            next.next().copied().unwrap_or(bg)
        } else if selection.as_deref().is_some_and(|s| bit(s, n)) {
            inactive1
        } else {
            inactive0
        };
    }
    Ok(())
}

/// Where a chunk's bytes lie: in the file (stored raw) or in the scratch buffer.
enum Chunk<'a> {
    File(&'a [u8]),
    Scratch,
}

/// `io::readData`: `n` bytes, Blosc- or zlib-compressed behind an i64 size (negative:
/// stored raw), or raw. Without `decode`, only moves past them (and returns `None`).
fn read_data<'a>(
    r: &mut Reader<'a>,
    compression: u32,
    n: usize,
    what: &str,
    start: u64,
    decode: bool,
    scratch: &mut Scratch,
) -> Result<Option<Chunk<'a>>, VdbError> {
    let uncompressed = |r: &mut Reader<'a>| -> Result<Option<Chunk<'a>>, VdbError> {
        let b = r.bytes(n, what)?;
        Ok(decode.then_some(Chunk::File(b)))
    };
    if compression & (COMPRESS_BLOSC | COMPRESS_ZIP) == 0 {
        return uncompressed(r);
    }
    let size = r.i64(what)?;
    if size <= 0 {
        let raw = size.unsigned_abs();
        if raw != n as u64 {
            return Err(r.corrupt(format!(
                "{what}: an uncompressed chunk of {raw} bytes where {n} were expected"
            )));
        }
        return uncompressed(r);
    }
    if size as u64 > r.remaining() as u64 {
        return Err(VdbError::Truncated {
            path: r.path(),
            offset: start,
            len: r.len(),
            what: format!("{what} (a {size}-byte compressed chunk)"),
        });
    }
    let chunk = r.bytes(size as usize, what)?;
    if !decode {
        return Ok(None);
    }
    let decoded = if compression & COMPRESS_BLOSC != 0 {
        codec::blosc_decompress(chunk, n).map(|v| scratch.bytes = v)
    } else {
        scratch.bytes.clear();
        scratch.bytes.resize(n, 0);
        scratch.inflater.inflate_into(chunk, &mut scratch.bytes)
    };
    decoded.map_err(|e| match e {
        CodecError::Corrupt(m) => VdbError::Corrupt {
            path: r.path(),
            offset: start,
            message: format!("{what}: {m}"),
        },
        CodecError::Unsupported(m) => r.unsupported(format!("{what}: {m}")),
    })?;
    Ok(Some(Chunk::Scratch))
}
