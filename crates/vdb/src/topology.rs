//! A grid's tree as read from a file before its values: the tiles, and each leaf's
//! origin and active mask, with where its value buffer lies. Values are decoded leaf by
//! leaf ([`LeafDecoder`]), in parallel and straight into whatever the caller fills (a
//! dense block, bricks), with no copy of the whole tree in between.

use crate::grid::{IndexBounds, Leaf, Tile, ValueType, VdbGrid, LEAF_DIM, LEAF_VOXELS};
use crate::read::{decode_leaf, Codec, Scratch};
use crate::source::{Source, Window};
use crate::{Metadata, Transform, VdbError};
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::Path;

/// A leaf's place in the tree: its origin, active mask and value buffer.
#[derive(Clone, Debug, PartialEq)]
pub struct LeafTopology {
    /// Index coordinate of voxel (0, 0, 0), a multiple of 8 on every axis.
    pub origin: [i32; 3],
    /// Bit `n` of word `n / 64` set: voxel `n` (`Leaf::offset` order) is active.
    pub value_mask: [u64; 8],
    /// Offset of the leaf's value buffer in the file.
    pub(crate) start: u64,
    /// Bytes of the value buffer.
    pub(crate) len: usize,
}

impl LeafTopology {
    /// Number of active voxels.
    pub fn active_count(&self) -> u32 {
        self.value_mask.iter().map(|w| w.count_ones()).sum()
    }

    /// The box of its active voxels, or `None` for a leaf with none.
    pub fn active_bounds(&self) -> Option<IndexBounds> {
        if self.active_count() == 0 {
            return None;
        }
        let (mut lo, mut hi) = ([usize::MAX; 3], [0usize; 3]);
        for (w, &word) in self.value_mask.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let n = w * 64 + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let c = [n >> 6, (n >> 3) & 7, n & 7];
                for a in 0..3 {
                    lo[a] = lo[a].min(c[a]);
                    hi[a] = hi[a].max(c[a]);
                }
            }
        }
        Some(IndexBounds {
            min: [0, 1, 2].map(|a| self.origin[a] + lo[a] as i32),
            max: [0, 1, 2].map(|a| self.origin[a] + hi[a] as i32),
        })
    }
}

/// A float grid's tree, values not yet decoded; from
/// [`VdbFile::read_topology`](crate::VdbFile::read_topology).
#[derive(Debug)]
pub struct GridTopology<'a> {
    /// The grid's name.
    pub name: String,
    /// Index to world.
    pub transform: Transform,
    /// The grid's metadata.
    pub metadata: Metadata,
    pub(crate) value_type: ValueType,
    pub(crate) saved_as_half: bool,
    pub(crate) compression: u32,
    pub(crate) background: f32,
    pub(crate) leaves: Vec<LeafTopology>,
    pub(crate) tiles: Vec<Tile>,
    pub(crate) source: &'a Source,
    pub(crate) path: &'a Path,
    pub(crate) codec: Codec,
}

impl GridTopology<'_> {
    /// The value of voxels not stored in a leaf or tile.
    pub fn background(&self) -> f32 {
        self.background
    }

    /// `class` metadata (`fog volume`, `level set`, ...), if any.
    pub fn class(&self) -> Option<&str> {
        self.metadata.get_str("class")
    }

    /// The leaves, in the file's order.
    pub fn leaves(&self) -> &[LeafTopology] {
        &self.leaves
    }

    /// The tiles above the leaves whose value differs from the background or that are
    /// active.
    pub fn tiles(&self) -> &[Tile] {
        &self.tiles
    }

    /// The box of active voxels (leaves' masks and active tiles), or `None`.
    pub fn active_bounds(&self) -> Option<IndexBounds> {
        let union = |a: Option<IndexBounds>, b: Option<IndexBounds>| match (a, b) {
            (Some(a), Some(b)) => Some(a.union(b)),
            (a, b) => a.or(b),
        };
        let leaves = self
            .leaves
            .par_iter()
            .map(LeafTopology::active_bounds)
            .reduce(|| None, union);
        self.tiles
            .iter()
            .filter(|t| t.active)
            .map(|t| Some(t.bounds()))
            .fold(leaves, union)
    }

    /// A decoder of leaf values, one per thread (it holds the buffers it reuses).
    pub fn decoder(&self) -> LeafDecoder<'_> {
        LeafDecoder {
            topology: self,
            scratch: Scratch::default(),
            window: Window::default(),
        }
    }

    /// Every leaf decoded, in parallel: the whole grid in memory.
    pub fn into_grid(self) -> Result<VdbGrid, VdbError> {
        // The first error in file order, whatever the threads
        let decoded: Vec<Result<Leaf, VdbError>> = self
            .leaves
            .par_iter()
            .enumerate()
            .map_init(
                || self.decoder(),
                |d, (i, l)| {
                    let mut leaf = Leaf::new(l.origin, self.background);
                    leaf.value_mask = l.value_mask;
                    d.decode(i, &mut leaf.values).map(|()| leaf)
                },
            )
            .collect();
        let leaves = decoded.into_iter().collect::<Result<Vec<_>, _>>()?;
        VdbGrid::build(
            self.name.clone(),
            self.transform,
            self.metadata,
            self.value_type,
            self.saved_as_half,
            self.compression,
            self.background,
            leaves,
            self.tiles,
            self.path.to_owned(),
        )
        .map_err(|message| VdbError::Corrupt {
            path: self.path.to_owned(),
            offset: 0,
            message: format!("grid \"{}\": {message}", self.name),
        })
    }
}

/// Decodes leaves of a [`GridTopology`] one at a time, reusing its buffers.
pub struct LeafDecoder<'t> {
    topology: &'t GridTopology<'t>,
    scratch: Scratch,
    window: Window,
}

impl LeafDecoder<'_> {
    /// The values of leaf `i` (of [`GridTopology::leaves`]), active or not, in
    /// [`Leaf::offset`] order (z fastest).
    pub fn decode(&mut self, i: usize, out: &mut [f32; LEAF_VOXELS]) -> Result<(), VdbError> {
        let t = self.topology;
        decode_leaf(
            t.source,
            t.path,
            &t.codec,
            &t.leaves[i],
            out,
            &mut self.scratch,
            &mut self.window,
        )
    }
}

/// Checks that leaves lie on distinct 8-aligned origins, tiles have sizes 8, 128 or
/// 4096 at aligned origins, and nothing overlaps.
pub(crate) fn check_tree(
    leaf_origins: impl Iterator<Item = [i32; 3]>,
    tiles: &[Tile],
) -> Result<(), String> {
    use crate::grid::{TILE_DIM_LEAF, TILE_DIM_LOWER, TILE_DIM_ROOT};
    let mut tile_at = HashMap::with_capacity(tiles.len());
    for t in tiles {
        if ![TILE_DIM_LEAF, TILE_DIM_LOWER, TILE_DIM_ROOT].contains(&t.dim)
            || t.origin.iter().any(|&v| v.rem_euclid(t.dim as i32) != 0)
        {
            return Err(format!(
                "tile at {:?} of size {}: sizes are 8, 128 or 4096 at aligned origins",
                t.origin, t.dim
            ));
        }
        if tile_at.insert((t.dim, t.origin), t).is_some() {
            return Err(format!("two tiles at {:?}", t.origin));
        }
    }
    let containing = |ijk: [i32; 3]| {
        [TILE_DIM_LEAF, TILE_DIM_LOWER, TILE_DIM_ROOT]
            .iter()
            .find_map(|&dim| tile_at.get(&(dim, ijk.map(|v| v & !(dim as i32 - 1)))))
    };
    let mut seen = std::collections::HashSet::new();
    for o in leaf_origins {
        if o.iter().any(|v| v % LEAF_DIM != 0) {
            return Err(format!("leaf origin {o:?} is not a multiple of 8"));
        }
        if !seen.insert(o) {
            return Err(format!("two leaves at {o:?}"));
        }
        if let Some(t) = containing(o) {
            return Err(format!(
                "leaf at {o:?} lies inside the tile at {:?}",
                t.origin
            ));
        }
    }
    for t in tiles {
        if let Some(o) = containing(t.origin).filter(|o| o.dim > t.dim) {
            return Err(format!(
                "tile at {:?} lies inside the tile at {:?}",
                t.origin, o.origin
            ));
        }
    }
    Ok(())
}
