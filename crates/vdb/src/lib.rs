//! # voltrace-vdb
//!
//! Reading and writing OpenVDB `.vdb` files (Museth 2013, "VDB: High-resolution
//! sparse volumes with dynamic topology"), the format Houdini, Blender and most
//! simulation tools export volumes in. Pure Rust, no OpenVDB or C Blosc underneath;
//! the supported subset is listed in `docs/VDB.md`.
//!
//! # Overview
//! - [`VdbFile`]: an opened file, its header, metadata and [`GridDescriptor`]s;
//!   [`VdbFile::read_grid`] reads one grid by name (an unknown name is an error listing
//!   the names present). [`read()`] does both at once.
//! - [`VdbGrid`]: the grid's [`Leaf`]s (8³ bricks: origin, active mask, 512 values)
//!   and [`Tile`]s, its background, [`Transform`] (index to world, a [`glam`] affine)
//!   and [`Metadata`]; [`VdbGrid::active_voxel_count`], [`VdbGrid::active_bounds`],
//!   [`VdbGrid::value`], and dense conversion: [`VdbGrid::to_dense`] (an f32 block over
//!   the active box, x fastest) or [`VdbGrid::to_dense_grid`] (a
//!   [`voltrace_core::DenseGrid`] in index space plus its `world_from_index`).
//! - [`write()`]: float grids ([`VdbGrid::from_dense`], [`VdbGrid::from_leaves`],
//!   [`VdbGrid::from_dense_grid`]) to a file OpenVDB reads, raw or zlib, float or
//!   double ([`WriteOptions`]).
//! - [`VdbError`]: every failure names the file and what is wrong; malformed input is
//!   an error, never a panic.
//!
//! Index space: voxel `(i, j, k)` is centred on the index point `(i, j, k)`, so a
//! voxel spans `[i - 1/2, i + 1/2]`; `transform` maps index points to world.
//!
//! # Example
//! ```
//! use voltrace_vdb::{Transform, VdbFile, VdbGrid, WriteOptions};
//! let dir = tempfile::tempdir()?;
//! let path = dir.path().join("puff.vdb");
//! // A 4 x 3 x 2 block with two non-zero voxels, 0.5 units per voxel.
//! let mut data = vec![0.0f32; 24];
//! data[5] = 1.0;
//! data[23] = 0.25;
//! let g = VdbGrid::from_dense("density", [10, 0, -3], [4, 3, 2], &data, 0.0,
//!                             Transform::uniform_scale(0.5))?;
//! voltrace_vdb::write(&path, &[g], &WriteOptions::default())?;
//!
//! let file = VdbFile::open(&path)?;
//! assert_eq!(file.grid_names(), ["density"]);
//! let g = file.read_grid("density")?;
//! assert_eq!(g.active_voxel_count(), 2);
//! assert_eq!(g.value([11, 1, -3]), 1.0);
//! let b = g.active_bounds().unwrap();
//! assert_eq!((b.min, b.max), ([11, 1, -3], [13, 2, -2]));
//! assert!(file.read_grid("smoke").unwrap_err().to_string().contains("\"density\""));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

mod bytes;
mod codec;
mod error;
mod grid;
mod metadata;
mod read;
mod source;
mod topology;
mod transform;
mod write;

pub use error::VdbError;
pub use grid::{
    DenseVoxels, IndexBounds, Leaf, Tile, ValueType, VdbGrid, LEAF_DIM, LEAF_VOXELS, TILE_DIM_LEAF,
    TILE_DIM_LOWER, TILE_DIM_ROOT,
};
pub use metadata::{MetaValue, Metadata};
pub use read::{read, GridDescriptor, VdbFile, MAX_FILE_VERSION, MIN_FILE_VERSION};
pub use topology::{GridTopology, LeafDecoder, LeafTopology};
pub use transform::Transform;
pub use write::{write, WriteCompression, WriteOptions};
