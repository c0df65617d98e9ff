//! Density grids: a scalar field sampled on a lattice of cell centres inside a box,
//! trilinear between them, held at the edge samples in the half-voxel shell between the
//! outermost centres and the box faces, and zero outside the box.
//!
//! [`DensityGrid`] is the interface integrators use. It is an enum, not a trait object,
//! over two layouts that sample alike: [`DenseGrid`] (every voxel stored) and
//! [`SparseGrid`] (8³ bricks where there is something, memory proportional to the
//! stored bricks; see [`sparse`]). Each carries its own [`MajorantGrid`] of block
//! maxima for empty-space skipping and delta tracking.

mod dense;
mod lattice;
mod majorant;
pub mod npy;
pub mod refined;
pub mod sparse;
pub mod vol;

pub use dense::DenseGrid;
pub use lattice::trilinear_chunk;
pub use majorant::{MajorantGrid, MajorantSegment};
pub use refined::{DetailNoise, Reconstruction, RefinedGrid};
pub use sparse::{SparseGrid, SparseGridBuilder};

use crate::math::Bounds3;
use glam::Vec3;
use lattice::Lattice;
use std::path::PathBuf;

/// The most voxels one grid may hold unless raised with the environment variable
/// `VOLTRACE_MAX_VOXELS`: 2^31 voxels, 8 GiB of f32.
pub const DEFAULT_MAX_VOXELS: u64 = crate::limits::VOXELS.default;

/// The voxel limit in force (see [`DEFAULT_MAX_VOXELS`]); an error if
/// `VOLTRACE_MAX_VOXELS` is set to something other than a number.
pub fn max_voxels() -> Result<u64, crate::LimitError> {
    crate::limits::VOXELS.get()
}

/// Checks `dims` against the voxel limit before anything is allocated.
pub fn check_dims(dims: [usize; 3]) -> Result<usize, GridError> {
    let voxels = check_voxel_count(dims)?;
    crate::limits::check_memory(
        || format!("a grid of {dims:?} voxels"),
        crate::limits::bytes_of(voxels, 4),
    )?;
    Ok(voxels as usize)
}

/// Checks that `dims` has no zero side and holds no more voxels than the voxel limit,
/// memory aside (for work that visits every voxel of a box it does not hold); the count.
pub fn check_voxel_count(dims: [usize; 3]) -> Result<u64, GridError> {
    if dims.contains(&0) {
        return Err(GridError::ZeroSize { dims });
    }
    let voxels = dims
        .iter()
        .try_fold(1u64, |acc, &n| acc.checked_mul(n as u64))
        .unwrap_or(u64::MAX);
    let limit = max_voxels()?;
    if voxels > limit {
        return Err(GridError::TooLarge {
            dims,
            voxels,
            limit,
        });
    }
    Ok(voxels)
}

/// `Ok` when `len` values fill a grid of `dims`, else [`GridError::LengthMismatch`] (a
/// product that overflows fits no buffer). Shared by the file writers.
pub(crate) fn check_len(dims: [usize; 3], len: usize) -> Result<(), GridError> {
    let expected = dims
        .iter()
        .try_fold(1usize, |acc, &n| acc.checked_mul(n))
        .unwrap_or(usize::MAX);
    if len == expected {
        Ok(())
    } else {
        Err(GridError::LengthMismatch {
            dims,
            expected,
            got: len,
        })
    }
}

/// A buffer of `len` zeros, or an error instead of an abort when the memory is not
/// there. The zeros come from the allocator's zeroed pages (`alloc_zeroed`), so a large
/// buffer is not written before its first use, and its pages are first touched by
/// whichever threads fill it.
pub fn try_zeroed(len: usize) -> Result<Vec<f32>, GridError> {
    let oom = || GridError::OutOfMemory {
        bytes: len as u64 * 4,
    };
    if len == 0 {
        return Ok(Vec::new());
    }
    let layout = std::alloc::Layout::array::<f32>(len).map_err(|_| oom())?;
    // SAFETY: the layout's size is not zero; a non-null pointer from `alloc_zeroed`
    // with this layout is `len` f32 zeros (0.0 is all zero bits), allocated by the
    // global allocator with the alignment and capacity `Vec` frees it with.
    let ptr = unsafe { std::alloc::alloc_zeroed(layout) }.cast::<f32>();
    if ptr.is_null() {
        return Err(oom());
    }
    Ok(unsafe { Vec::from_raw_parts(ptr, len, len) })
}

/// Reads `n` values of `item` bytes each from `r`, decoding each with `decode`, into a
/// buffer allocated without aborting. Shared by the file readers.
pub(crate) fn read_values(
    r: &mut impl std::io::Read,
    n: usize,
    item: usize,
    decode: impl Fn(&[u8]) -> f32,
) -> Result<Vec<f32>, std::io::Error> {
    let mut data = try_zeroed(n).map_err(std::io::Error::other)?;
    let mut buf = vec![0u8; (1 << 16) / item * item];
    let mut filled = 0usize;
    while filled < n {
        let count = ((n - filled) * item).min(buf.len());
        r.read_exact(&mut buf[..count])?;
        for (chunk, out) in buf[..count].chunks_exact(item).zip(&mut data[filled..]) {
            *out = decode(chunk);
        }
        filled += count / item;
    }
    Ok(data)
}

/// Writes values as little-endian f32. Shared by the file writers.
pub(crate) fn write_f32_le(w: &mut impl std::io::Write, data: &[f32]) -> std::io::Result<()> {
    for chunk in data.chunks(1 << 14) {
        let bytes: Vec<u8> = chunk.iter().flat_map(|v| v.to_le_bytes()).collect();
        w.write_all(&bytes)?;
    }
    Ok(())
}

/// What can go wrong building or reading a grid.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GridError {
    /// A limit or the memory budget refuses the grid, or its variable is malformed.
    #[error(transparent)]
    Limit(#[from] crate::LimitError),
    /// A dimension is zero.
    #[error("grid dimensions {dims:?} have a zero side")]
    ZeroSize {
        /// The requested dimensions `[nx, ny, nz]`.
        dims: [usize; 3],
    },
    /// More voxels than the limit.
    #[error(
        "grid dimensions {dims:?} ({voxels} voxels) exceed the limit of {limit} voxels; \
         raise it with the environment variable VOLTRACE_MAX_VOXELS if the machine has the memory"
    )]
    TooLarge {
        /// The requested dimensions.
        dims: [usize; 3],
        /// Their product.
        voxels: u64,
        /// The limit in force.
        limit: u64,
    },
    /// The allocator refused.
    #[error("out of memory allocating {bytes} bytes for a grid")]
    OutOfMemory {
        /// The size asked for.
        bytes: u64,
    },
    /// The value count does not match the dimensions.
    #[error("grid has {got} values but dimensions {dims:?} need {expected}")]
    LengthMismatch {
        /// The dimensions.
        dims: [usize; 3],
        /// Values needed.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// A majorant block size of zero voxels.
    #[error("majorant block size {block}: must be at least 1 voxel")]
    MajorantBlock {
        /// The block size asked for.
        block: usize,
    },
    /// A value is NaN or infinite.
    #[error("density at voxel (x={x}, y={y}, z={z}) is {value}: densities must be finite")]
    NonFinite {
        /// Voxel x index.
        x: usize,
        /// Voxel y index.
        y: usize,
        /// Voxel z index.
        z: usize,
        /// The value.
        value: f32,
    },
    /// A value is negative.
    #[error("density at voxel (x={x}, y={y}, z={z}) is {value}: densities must be >= 0")]
    Negative {
        /// Voxel x index.
        x: usize,
        /// Voxel y index.
        y: usize,
        /// Voxel z index.
        z: usize,
        /// The value.
        value: f32,
    },
    /// The box is empty or inverted or not finite.
    #[error("grid bounds min {min:?} max {max:?} are not a box with positive size")]
    BadBounds {
        /// Lower corner.
        min: Vec3,
        /// Upper corner.
        max: Vec3,
    },
    /// An I/O error on a file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A parameter of a grid's lookup is out of its range.
    #[error("{name} = {message}")]
    Parameter {
        /// The parameter.
        name: &'static str,
        /// Its value and what is wrong.
        message: String,
    },
    /// A file is not in the format expected.
    #[error("{}: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// A density field on a grid: the interface every integrator uses.
#[derive(Clone, Debug)]
pub enum DensityGrid {
    /// Every voxel stored.
    Dense(DenseGrid),
    /// 8³ bricks where there is something, one background brick elsewhere.
    Sparse(SparseGrid),
    /// A dense or sparse grid seen through a tricubic lookup and/or detail noise.
    Refined(Box<RefinedGrid>),
}

impl DensityGrid {
    /// Trilinear density at `p` (medium space); zero outside the box.
    #[inline]
    pub fn sample(&self, p: Vec3) -> f32 {
        match self {
            DensityGrid::Dense(g) => g.sample(p),
            DensityGrid::Sparse(g) => g.sample(p),
            DensityGrid::Refined(g) => g.sample(p),
        }
    }

    /// The density at lattice coordinate `u` (cell centres at integers; see
    /// [`DensityGrid::lattice_from_medium`]): [`DensityGrid::sample`] without the map.
    #[inline]
    pub fn sample_lattice(&self, u: Vec3) -> f32 {
        match self {
            DensityGrid::Dense(g) => g.sample_lattice(u),
            DensityGrid::Sparse(g) => g.sample_lattice(u),
            DensityGrid::Refined(g) => g.sample_lattice(u),
        }
    }

    /// The map from medium space to lattice coordinates, `u = p * scale + offset`, as
    /// `(scale, offset)`.
    pub fn lattice_from_medium(&self) -> (Vec3, Vec3) {
        match self {
            DensityGrid::Dense(g) => g.lattice_from_medium(),
            DensityGrid::Sparse(g) => g.lattice_from_medium(),
            DensityGrid::Refined(g) => g.base().lattice_from_medium(),
        }
    }

    /// This grid seen through `reconstruction` and `detail` (itself when trilinear
    /// without detail).
    pub fn refined(
        self,
        reconstruction: Reconstruction,
        detail: Option<DetailNoise>,
    ) -> Result<Self, GridError> {
        if reconstruction == Reconstruction::Trilinear && detail.is_none() {
            return Ok(match self {
                DensityGrid::Refined(r) => r.base().clone(),
                g => g,
            });
        }
        Ok(DensityGrid::Refined(Box::new(RefinedGrid::new(
            self,
            reconstruction,
            detail,
        )?)))
    }

    /// The same voxels over the box `bounds`: the grid stretched per axis (a scale
    /// folded into the medium space, so that its transform is rigid).
    pub fn with_bounds(mut self, bounds: Bounds3) -> Result<Self, GridError> {
        if let DensityGrid::Refined(g) = self {
            return Ok(DensityGrid::Refined(Box::new(g.with_bounds(bounds)?)));
        }
        let (lattice, majorant) = match &mut self {
            DensityGrid::Dense(g) => g.parts_mut(),
            DensityGrid::Sparse(g) => g.parts_mut(),
            DensityGrid::Refined(_) => unreachable!("refined grids return above"),
        };
        *lattice = Lattice::new(lattice.dims, bounds)?;
        majorant.rebound(bounds);
        Ok(self)
    }

    /// The box the grid fills (medium space).
    pub fn bounds(&self) -> Bounds3 {
        match self {
            DensityGrid::Dense(g) => g.bounds(),
            DensityGrid::Sparse(g) => g.bounds(),
            DensityGrid::Refined(g) => g.base().bounds(),
        }
    }

    /// Lattice resolution `[nx, ny, nz]`.
    pub fn dims(&self) -> [usize; 3] {
        match self {
            DensityGrid::Dense(g) => g.dims(),
            DensityGrid::Sparse(g) => g.dims(),
            DensityGrid::Refined(g) => g.base().dims(),
        }
    }

    /// Voxel edge lengths (medium space).
    pub fn voxel_size(&self) -> Vec3 {
        match self {
            DensityGrid::Dense(g) => g.voxel_size(),
            DensityGrid::Sparse(g) => g.voxel_size(),
            DensityGrid::Refined(g) => g.base().voxel_size(),
        }
    }

    /// The largest density anywhere.
    pub fn max_value(&self) -> f32 {
        match self {
            DensityGrid::Dense(g) => g.max_value(),
            DensityGrid::Sparse(g) => g.max_value(),
            DensityGrid::Refined(g) => g.max_value(),
        }
    }

    /// The coarse per-block maxima used to skip empty space and bound the density.
    pub fn majorant(&self) -> &MajorantGrid {
        match self {
            DensityGrid::Dense(g) => g.majorant(),
            DensityGrid::Sparse(g) => g.majorant(),
            DensityGrid::Refined(g) => g.majorant(),
        }
    }

    /// The value stored at voxel `(x, y, z)`.
    pub fn value(&self, x: usize, y: usize, z: usize) -> f32 {
        match self {
            DensityGrid::Dense(g) => g.value(x, y, z),
            DensityGrid::Sparse(g) => g.value(x, y, z),
            DensityGrid::Refined(g) => g.base().value(x, y, z),
        }
    }

    /// Bytes the grid holds (values, tables and majorant grid).
    pub fn memory_bytes(&self) -> usize {
        match self {
            DensityGrid::Dense(g) => g.memory_bytes(),
            DensityGrid::Sparse(g) => g.memory_bytes(),
            DensityGrid::Refined(g) => g.memory_bytes(),
        }
    }

    /// `"dense"` or `"sparse"` (of a refined grid, its base's).
    pub fn layout(&self) -> &'static str {
        match self {
            DensityGrid::Dense(_) => "dense",
            DensityGrid::Sparse(_) => "sparse",
            DensityGrid::Refined(g) => g.base().layout(),
        }
    }
}

impl From<DenseGrid> for DensityGrid {
    fn from(g: DenseGrid) -> Self {
        DensityGrid::Dense(g)
    }
}

impl From<SparseGrid> for DensityGrid {
    fn from(g: SparseGrid) -> Self {
        DensityGrid::Sparse(g)
    }
}
