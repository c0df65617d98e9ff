//! A scalar VDB grid in memory: its leaves (8³ voxel bricks with an active mask), its
//! tiles (constant regions of 8³, 128³ or 4096³ voxels), background value and
//! transform; lookups, statistics and conversion to dense arrays.

use crate::{MetaValue, Metadata, Transform, VdbError};
use glam::{Affine3A, Vec3};
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::PathBuf;
use voltrace_core::grid::check_dims;
use voltrace_core::{Bounds3, DenseGrid};

/// Voxels along a leaf edge.
pub const LEAF_DIM: i32 = 8;
/// Voxels in a leaf.
pub const LEAF_VOXELS: usize = 512;
/// Voxels along the edge of a tile of the lower internal node (a leaf-sized tile).
pub const TILE_DIM_LEAF: u32 = 8;
/// Voxels along the edge of a tile of the upper internal node (16³ leaves).
pub const TILE_DIM_LOWER: u32 = 128;
/// Voxels along the edge of a root tile (32³ × 16³ leaves).
pub const TILE_DIM_ROOT: u32 = 4096;

/// The value type a grid's tree holds in the file. Values are always handed out as
/// f32 (doubles are rounded).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ValueType {
    /// `float` (`Tree_float_5_4_3`).
    Float,
    /// `double` (`Tree_double_5_4_3`).
    Double,
}

/// An inclusive box of index coordinates (OpenVDB's `CoordBBox`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IndexBounds {
    /// Lowest voxel.
    pub min: [i32; 3],
    /// Highest voxel (inclusive).
    pub max: [i32; 3],
}

impl IndexBounds {
    /// Voxels along each axis, `max - min + 1`.
    pub fn dims(&self) -> [usize; 3] {
        [0, 1, 2].map(|a| (self.max[a] as i64 - self.min[a] as i64 + 1).max(0) as usize)
    }

    pub(crate) fn union(self, o: IndexBounds) -> IndexBounds {
        IndexBounds {
            min: [0, 1, 2].map(|a| self.min[a].min(o.min[a])),
            max: [0, 1, 2].map(|a| self.max[a].max(o.max[a])),
        }
    }

    /// The voxels in both boxes, or `None` if they do not meet.
    pub fn intersect(&self, o: &IndexBounds) -> Option<IndexBounds> {
        let b = IndexBounds {
            min: [0, 1, 2].map(|a| self.min[a].max(o.min[a])),
            max: [0, 1, 2].map(|a| self.max[a].min(o.max[a])),
        };
        (0..3).all(|a| b.min[a] <= b.max[a]).then_some(b)
    }
}

/// An 8³ brick of voxels. Voxel `(x, y, z)` relative to `origin` is at offset
/// `n = (x << 6) | (y << 3) | z` (OpenVDB's order: z fastest).
#[derive(Clone, Debug, PartialEq)]
pub struct Leaf {
    /// Index coordinate of voxel (0, 0, 0), a multiple of 8 on every axis.
    pub origin: [i32; 3],
    /// Bit `n` of word `n / 64` set: voxel `n` is active.
    pub value_mask: [u64; 8],
    /// Every voxel's value, active or not.
    pub values: [f32; LEAF_VOXELS],
}

impl Leaf {
    /// A leaf of inactive `background` voxels.
    pub fn new(origin: [i32; 3], background: f32) -> Self {
        Self {
            origin,
            value_mask: [0; 8],
            values: [background; LEAF_VOXELS],
        }
    }

    /// The offset of local voxel `(x, y, z)`, each in `0..8`.
    pub fn offset(x: usize, y: usize, z: usize) -> usize {
        (x << 6) | (y << 3) | z
    }

    /// The index coordinate of voxel `n`.
    pub fn coord(&self, n: usize) -> [i32; 3] {
        let o = self.origin;
        [
            o[0] + (n >> 6) as i32,
            o[1] + ((n >> 3) & 7) as i32,
            o[2] + (n & 7) as i32,
        ]
    }

    /// Whether voxel `n` is active.
    pub fn is_active(&self, n: usize) -> bool {
        self.value_mask[n >> 6] >> (n & 63) & 1 == 1
    }

    /// Marks voxel `n` active or inactive.
    pub fn set_active(&mut self, n: usize, on: bool) {
        let bit = 1u64 << (n & 63);
        if on {
            self.value_mask[n >> 6] |= bit;
        } else {
            self.value_mask[n >> 6] &= !bit;
        }
    }

    /// Number of active voxels.
    pub fn active_count(&self) -> u32 {
        self.value_mask.iter().map(|w| w.count_ones()).sum()
    }

    /// The active voxels: `(offset, value)`.
    pub fn active(&self) -> impl Iterator<Item = (usize, f32)> + '_ {
        (0..LEAF_VOXELS)
            .filter(|&n| self.is_active(n))
            .map(|n| (n, self.values[n]))
    }

    fn bounds(&self) -> IndexBounds {
        let o = self.origin;
        IndexBounds {
            min: o,
            max: o.map(|v| v + LEAF_DIM - 1),
        }
    }
}

/// A constant cube of `dim`³ voxels held above the leaves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tile {
    /// Index coordinate of its lowest voxel, a multiple of `dim`.
    pub origin: [i32; 3],
    /// Voxels along an edge: 8, 128 or 4096.
    pub dim: u32,
    /// The value of every voxel in it.
    pub value: f32,
    /// Whether its voxels are active.
    pub active: bool,
}

impl Tile {
    /// The voxels it covers (clamped at the end of index space).
    pub fn bounds(&self) -> IndexBounds {
        IndexBounds {
            min: self.origin,
            max: self
                .origin
                .map(|v| (v as i64 + self.dim as i64 - 1).min(i32::MAX as i64) as i32),
        }
    }
}

/// A dense block of voxel values over an index box, x fastest:
/// `data[(z * ny + y) * nx + x]` is voxel `min + (x, y, z)`.
#[derive(Clone, Debug, PartialEq)]
pub struct DenseVoxels {
    /// The index box covered.
    pub bounds: IndexBounds,
    /// `bounds.dims()`.
    pub dims: [usize; 3],
    /// The values, x fastest.
    pub data: Vec<f32>,
}

/// A float grid: sparse leaves and tiles over a background, with a transform.
///
/// Read one with [`VdbFile::read_grid`](crate::VdbFile::read_grid); make one to
/// write with [`VdbGrid::from_leaves`], [`VdbGrid::from_dense`] or
/// [`VdbGrid::from_dense_grid`].
#[derive(Clone, Debug)]
pub struct VdbGrid {
    /// The grid's name.
    pub name: String,
    /// Index to world.
    pub transform: Transform,
    /// The grid's metadata (`class`, `file_bbox_min`, ... as stored). The writer
    /// recomputes the `file_*` statistics.
    pub metadata: Metadata,
    pub(crate) value_type: ValueType,
    pub(crate) saved_as_half: bool,
    pub(crate) compression: u32,
    pub(crate) background: f32,
    pub(crate) leaves: Vec<Leaf>,
    pub(crate) tiles: Vec<Tile>,
    pub(crate) source: PathBuf,
    leaf_at: HashMap<[i32; 3], usize>,
    tile_at: HashMap<(u32, [i32; 3]), usize>,
}

impl VdbGrid {
    /// A grid from leaves and tiles. Leaf origins must be multiples of 8 and distinct;
    /// tile sizes 8, 128 or 4096 with aligned origins; nothing may overlap.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn build(
        name: String,
        transform: Transform,
        metadata: Metadata,
        value_type: ValueType,
        saved_as_half: bool,
        compression: u32,
        background: f32,
        leaves: Vec<Leaf>,
        tiles: Vec<Tile>,
        source: PathBuf,
    ) -> Result<Self, String> {
        crate::topology::check_tree(leaves.iter().map(|l| l.origin), &tiles)?;
        let leaf_at = leaves
            .iter()
            .enumerate()
            .map(|(i, l)| (l.origin, i))
            .collect();
        let tile_at = tiles
            .iter()
            .enumerate()
            .map(|(i, t)| ((t.dim, t.origin), i))
            .collect();
        let grid = Self {
            name,
            transform,
            metadata,
            value_type,
            saved_as_half,
            compression,
            background,
            leaves,
            tiles,
            source,
            leaf_at,
            tile_at,
        };
        Ok(grid)
    }

    /// A grid to write, from leaves (inactive voxels should hold `background`) and
    /// tiles (`[]` for none); see [`Tile`] for the allowed sizes.
    pub fn from_leaves(
        name: &str,
        transform: Transform,
        background: f32,
        leaves: Vec<Leaf>,
        tiles: Vec<Tile>,
    ) -> Result<Self, VdbError> {
        Self::build(
            name.to_owned(),
            transform,
            Metadata::default(),
            ValueType::Float,
            false,
            0,
            background,
            leaves,
            tiles,
            PathBuf::new(),
        )
        .map_err(|message| VdbError::InvalidGrid {
            path: PathBuf::new(),
            grid: name.to_owned(),
            message,
        })
    }

    /// A grid to write from a dense block, x fastest (`data[(z * ny + y) * nx + x]` is
    /// index voxel `min + (x, y, z)`). Voxels that differ from `background` become
    /// active; leaves with no active voxel are left out.
    pub fn from_dense(
        name: &str,
        min: [i32; 3],
        dims: [usize; 3],
        data: &[f32],
        background: f32,
        transform: Transform,
    ) -> Result<Self, VdbError> {
        let invalid = |message: String| VdbError::InvalidGrid {
            path: PathBuf::new(),
            grid: name.to_owned(),
            message,
        };
        let n = dims.iter().product::<usize>();
        if data.len() != n {
            return Err(invalid(format!(
                "{} values for dims {dims:?} ({n} voxels)",
                data.len()
            )));
        }
        let hi = [0, 1, 2].map(|a| min[a] as i64 + dims[a] as i64 - 1);
        if hi.iter().any(|&h| h > i32::MAX as i64 - LEAF_DIM as i64) {
            return Err(invalid(format!(
                "dims {dims:?} from {min:?} overflow index space"
            )));
        }
        let mut leaves: Vec<Leaf> = Vec::new();
        let mut index: HashMap<[i32; 3], usize> = HashMap::new();
        for z in 0..dims[2] {
            for y in 0..dims[1] {
                for x in 0..dims[0] {
                    let v = data[(z * dims[1] + y) * dims[0] + x];
                    if v == background || (v.is_nan() && background.is_nan()) {
                        continue;
                    }
                    let p = [min[0] + x as i32, min[1] + y as i32, min[2] + z as i32];
                    let origin = p.map(|c| c & !(LEAF_DIM - 1));
                    let li = *index.entry(origin).or_insert_with(|| {
                        leaves.push(Leaf::new(origin, background));
                        leaves.len() - 1
                    });
                    let leaf = &mut leaves[li];
                    let off = Leaf::offset(
                        (p[0] - origin[0]) as usize,
                        (p[1] - origin[1]) as usize,
                        (p[2] - origin[2]) as usize,
                    );
                    leaf.values[off] = v;
                    leaf.set_active(off, true);
                }
            }
        }
        Self::from_leaves(name, transform, background, leaves, Vec::new())
    }

    /// A grid to write from one of voltrace's dense grids, placed in the world by
    /// `world_from_medium` (identity if the grid's box is already in world space).
    /// Voxel `(x, y, z)` becomes index `(x, y, z)`, so the transform is the grid's voxel
    /// scale and the centre of its first voxel, then `world_from_medium`. Zero is the
    /// background; non-zero voxels are active; the grid's `class` is `fog volume`.
    pub fn from_dense_grid(
        name: &str,
        grid: &DenseGrid,
        world_from_medium: Affine3A,
    ) -> Result<Self, VdbError> {
        let m = glam::DAffine3 {
            matrix3: glam::DMat3::from_cols(
                glam::DVec3::from(Vec3::from(world_from_medium.matrix3.x_axis)),
                glam::DVec3::from(Vec3::from(world_from_medium.matrix3.y_axis)),
                glam::DVec3::from(Vec3::from(world_from_medium.matrix3.z_axis)),
            ),
            translation: Vec3::from(world_from_medium.translation).as_dvec3(),
        } * voxel_box(grid.bounds(), grid.dims());
        let mut g = Self::from_dense(
            name,
            [0, 0, 0],
            grid.dims(),
            grid.data(),
            0.0,
            Transform::from_affine(m),
        )?;
        g.metadata
            .set("class", MetaValue::String("fog volume".into()));
        Ok(g)
    }

    /// A fog volume to write from leaves of index voxels `0 .. dims` (inactive voxels
    /// holding 0) over the world box `bounds`, placed as [`VdbGrid::from_dense_grid`]
    /// places a dense grid of that box: the same file, without the dense grid.
    pub fn fog_volume_from_leaves(
        name: &str,
        leaves: Vec<Leaf>,
        dims: [usize; 3],
        bounds: Bounds3,
    ) -> Result<Self, VdbError> {
        let transform = Transform::from_affine(voxel_box(bounds, dims));
        let mut g = Self::from_leaves(name, transform, 0.0, leaves, Vec::new())?;
        g.metadata
            .set("class", MetaValue::String("fog volume".into()));
        Ok(g)
    }

    /// The value of voxels not stored in a leaf or tile.
    pub fn background(&self) -> f32 {
        self.background
    }

    /// The value type of the tree in the file.
    pub fn value_type(&self) -> ValueType {
        self.value_type
    }

    /// Whether the file stored the values as 16-bit halves.
    pub fn saved_as_half(&self) -> bool {
        self.saved_as_half
    }

    /// The file's compression flags for this grid (OpenVDB's `COMPRESS_ZIP` 1,
    /// `COMPRESS_ACTIVE_MASK` 2, `COMPRESS_BLOSC` 4).
    pub fn compression(&self) -> u32 {
        self.compression
    }

    /// `class` metadata (`fog volume`, `level set`, ...), if any.
    pub fn class(&self) -> Option<&str> {
        self.metadata.get_str("class")
    }

    /// The leaves, in the file's order.
    pub fn leaves(&self) -> &[Leaf] {
        &self.leaves
    }

    /// The tiles above the leaves whose value differs from the background or that
    /// are active (inactive background tiles are not kept).
    pub fn tiles(&self) -> &[Tile] {
        &self.tiles
    }

    /// Number of active voxels: in leaves, and in active tiles.
    pub fn active_voxel_count(&self) -> u64 {
        let leaves: u64 = self.leaves.iter().map(|l| l.active_count() as u64).sum();
        let tiles: u64 = self
            .tiles
            .iter()
            .filter(|t| t.active)
            .map(|t| (t.dim as u64).pow(3))
            .sum();
        leaves + tiles
    }

    /// The box of active voxels (OpenVDB's `evalActiveVoxelBoundingBox`), or `None`
    /// for a grid with none.
    pub fn active_bounds(&self) -> Option<IndexBounds> {
        let union = |a: Option<IndexBounds>, b: Option<IndexBounds>| match (a, b) {
            (Some(a), Some(b)) => Some(a.union(b)),
            (a, b) => a.or(b),
        };
        let leaves = self
            .leaves
            .par_iter()
            .filter(|l| l.active_count() > 0)
            .map(|l| {
                let (mut lo, mut hi) = ([usize::MAX; 3], [0usize; 3]);
                for n in (0..LEAF_VOXELS).filter(|&n| l.is_active(n)) {
                    let c = [n >> 6, (n >> 3) & 7, n & 7];
                    for a in 0..3 {
                        lo[a] = lo[a].min(c[a]);
                        hi[a] = hi[a].max(c[a]);
                    }
                }
                Some(IndexBounds {
                    min: [0, 1, 2].map(|a| l.origin[a] + lo[a] as i32),
                    max: [0, 1, 2].map(|a| l.origin[a] + hi[a] as i32),
                })
            })
            .reduce(|| None, union);
        self.tiles
            .iter()
            .filter(|t| t.active)
            .map(|t| Some(t.bounds()))
            .fold(leaves, union)
    }

    fn tile_containing(&self, ijk: [i32; 3]) -> Option<&Tile> {
        [TILE_DIM_LEAF, TILE_DIM_LOWER, TILE_DIM_ROOT]
            .iter()
            .find_map(|&dim| {
                let origin = ijk.map(|v| v & !(dim as i32 - 1));
                self.tile_at.get(&(dim, origin)).map(|&i| &self.tiles[i])
            })
    }

    fn leaf_containing(&self, ijk: [i32; 3]) -> Option<(&Leaf, usize)> {
        let origin = ijk.map(|v| v & !(LEAF_DIM - 1));
        self.leaf_at.get(&origin).map(|&i| {
            let l = &self.leaves[i];
            let d = [0, 1, 2].map(|a| (ijk[a] - origin[a]) as usize);
            (l, Leaf::offset(d[0], d[1], d[2]))
        })
    }

    /// The value at index coordinate `ijk` (OpenVDB's `getValue`): a leaf's voxel, a
    /// tile's value, or the background.
    pub fn value(&self, ijk: [i32; 3]) -> f32 {
        if let Some((l, n)) = self.leaf_containing(ijk) {
            return l.values[n];
        }
        self.tile_containing(ijk)
            .map_or(self.background, |t| t.value)
    }

    /// Whether the voxel at `ijk` is active (OpenVDB's `isValueOn`).
    pub fn is_active(&self, ijk: [i32; 3]) -> bool {
        if let Some((l, n)) = self.leaf_containing(ijk) {
            return l.is_active(n);
        }
        self.tile_containing(ijk).is_some_and(|t| t.active)
    }

    /// Every active voxel in leaves, `(ijk, value)` (active tiles not expanded).
    pub fn active_leaf_voxels(&self) -> impl Iterator<Item = ([i32; 3], f32)> + '_ {
        self.leaves
            .iter()
            .flat_map(|l| l.active().map(move |(n, v)| (l.coord(n), v)))
    }

    /// The values over `bounds` (OpenVDB's `copyToDense`: active or not, background
    /// where nothing is stored). Errors if the box holds more voxels than voltrace's
    /// grid limit.
    pub fn to_dense_in(&self, bounds: IndexBounds) -> Result<DenseVoxels, VdbError> {
        let dims = bounds.dims();
        let n = check_dims(dims).map_err(|source| self.dense_error(source))?;
        let mut data = Vec::new();
        data.try_reserve_exact(n).map_err(|_| {
            self.dense_error(voltrace_core::GridError::OutOfMemory {
                bytes: n as u64 * 4,
            })
        })?;
        data.resize(n, self.background);
        // The tiles and the leaves that reach each plane z of the box.
        let mut tiles: Vec<Vec<usize>> = vec![Vec::new(); dims[2]];
        let mut leaves: Vec<Vec<usize>> = vec![Vec::new(); dims[2]];
        for (lists, boxes) in [
            (
                &mut tiles,
                self.tiles.iter().map(Tile::bounds).collect::<Vec<_>>(),
            ),
            (&mut leaves, self.leaves.iter().map(Leaf::bounds).collect()),
        ] {
            for (i, b) in boxes.iter().enumerate() {
                if let Some(b) = b.intersect(&bounds) {
                    for z in b.min[2]..=b.max[2] {
                        lists[(z - bounds.min[2]) as usize].push(i);
                    }
                }
            }
        }
        // Each plane filled by a task of its own, a row of x at a time: tiles first,
        // then leaves (they never overlap in a valid tree).
        data.par_chunks_mut(dims[0] * dims[1])
            .zip(tiles.into_par_iter().zip(leaves))
            .enumerate()
            .for_each(|(k, (plane, (tiles, leaves)))| {
                let z = bounds.min[2] + k as i32;
                let start = |b: &IndexBounds, y: i32| {
                    (y - bounds.min[1]) as usize * dims[0] + (b.min[0] - bounds.min[0]) as usize
                };
                for t in tiles.into_iter().map(|i| &self.tiles[i]) {
                    if let Some(b) = t.bounds().intersect(&bounds) {
                        for y in b.min[1]..=b.max[1] {
                            let row = start(&b, y);
                            plane[row..row + (b.max[0] - b.min[0] + 1) as usize].fill(t.value);
                        }
                    }
                }
                for l in leaves.into_iter().map(|i| &self.leaves[i]) {
                    if let Some(b) = l.bounds().intersect(&bounds) {
                        let dz = (z - l.origin[2]) as usize;
                        for y in b.min[1]..=b.max[1] {
                            let (row, dy) = (start(&b, y), (y - l.origin[1]) as usize);
                            for x in b.min[0]..=b.max[0] {
                                let dx = (x - l.origin[0]) as usize;
                                plane[row + (x - b.min[0]) as usize] =
                                    l.values[Leaf::offset(dx, dy, dz)];
                            }
                        }
                    }
                }
            });
        Ok(DenseVoxels { bounds, dims, data })
    }

    /// The values over the active bounding box; see [`VdbGrid::to_dense_in`].
    pub fn to_dense(&self) -> Result<DenseVoxels, VdbError> {
        let b = self.active_bounds().ok_or_else(|| {
            self.dense_error(voltrace_core::GridError::ZeroSize { dims: [0, 0, 0] })
        })?;
        self.to_dense_in(b)
    }

    /// The active bounding box as one of voltrace's dense grids, and its transform.
    ///
    /// The grid lives in index space: voxel `min + (x, y, z)` is the cell centred on
    /// index coordinate `min + (x, y, z)`, so its box is `[min - 0.5, max + 0.5]`;
    /// the returned `world_from_index` (f32) places it in the world, as a medium's
    /// `world_from_medium`. Errors for grids with no active voxel, more voxels than
    /// voltrace's limit, or negative or non-finite values (level sets).
    pub fn to_dense_grid(&self) -> Result<(DenseGrid, Affine3A), VdbError> {
        let d = self.to_dense()?;
        let lo = Vec3::from(d.bounds.min.map(|v| v as f32)) - Vec3::splat(0.5);
        let hi = Vec3::from(d.bounds.max.map(|v| v as f32)) + Vec3::splat(0.5);
        let grid = DenseGrid::new(d.dims, d.data, Bounds3::new(lo, hi))
            .map_err(|source| self.dense_error(source))?;
        Ok((grid, self.transform.world_from_index_f32()))
    }

    fn dense_error(&self, source: voltrace_core::GridError) -> VdbError {
        VdbError::Dense {
            path: self.source.clone(),
            grid: self.name.clone(),
            source,
        }
    }
}

/// Index to world for `dims` voxels over `bounds`: the voxel size, and the centre of the
/// first voxel.
fn voxel_box(bounds: Bounds3, dims: [usize; 3]) -> glam::DAffine3 {
    // In f32, as the dense grid's lattice has it
    let n = Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32);
    let voxel = (bounds.extent() / n).as_dvec3();
    glam::DAffine3 {
        matrix3: glam::DMat3::from_diagonal(voxel),
        translation: bounds.min.as_dvec3() + 0.5 * voxel,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_round_trip_lookup_bounds_and_tiles() {
        let dims = [11, 5, 3];
        let data: Vec<f32> = (0..165)
            .map(|i| if i % 4 == 0 { 0.0 } else { i as f32 })
            .collect();
        let g = VdbGrid::from_dense(
            "d",
            [-4, 2, 7],
            dims,
            &data,
            0.0,
            Transform::uniform_scale(1.0),
        )
        .unwrap();
        let active = data.iter().filter(|&&v| v != 0.0).count() as u64;
        assert_eq!(g.active_voxel_count(), active);
        assert_eq!(
            g.active_bounds().unwrap(),
            IndexBounds {
                min: [-4, 2, 7],
                max: [6, 6, 9]
            }
        );
        let d = g
            .to_dense_in(IndexBounds {
                min: [-4, 2, 7],
                max: [6, 6, 9],
            })
            .unwrap();
        assert_eq!(d.data, data);
        assert_eq!(g.value([-4 + 3, 2 + 1, 7 + 2]), data[(2 * 5 + 1) * 11 + 3]);
        assert_eq!(g.value([100, 100, 100]), 0.0);

        // A tile counts all its voxels; leaves may not sit inside tiles.
        let t = Tile {
            origin: [128, 0, 0],
            dim: 128,
            value: 2.0,
            active: true,
        };
        let g =
            VdbGrid::from_leaves("t", Transform::uniform_scale(1.0), 0.0, vec![], vec![t]).unwrap();
        assert_eq!(g.active_voxel_count(), 128u64.pow(3));
        assert_eq!(g.value([200, 5, 127]), 2.0);
        assert!(g.is_active([255, 127, 127]) && !g.is_active([256, 0, 0]));
        let inside = Leaf::new([136, 8, 8], 0.0);
        assert!(VdbGrid::from_leaves(
            "t",
            Transform::uniform_scale(1.0),
            0.0,
            vec![inside],
            vec![t]
        )
        .is_err());
        let odd = Leaf::new([3, 0, 0], 0.0);
        assert!(
            VdbGrid::from_leaves("t", Transform::uniform_scale(1.0), 0.0, vec![odd], vec![])
                .is_err()
        );
    }
}
