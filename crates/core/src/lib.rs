//! # voltrace-core
//!
//! The foundations every other voltrace crate stands on.
//!
//! # Overview
//! - [`math`]: [`Ray`], [`Bounds3`] and the affine transforms between world and medium
//!   space (glam underneath).
//! - [`grid`]: [`DensityGrid`], the one interface integrators see for gridded
//!   densities, dense ([`DenseGrid`]) or sparse ([`grid::SparseGrid`]: 8³ bricks, memory
//!   in proportion to the active voxels, the same lookups bit for bit), its
//!   [`MajorantGrid`] for empty-space skipping and delta tracking, and the `.npy` and
//!   Mitsuba `.vol` readers and writers.
//! - [`phase`]: the closed set of phase functions ([`PhaseFunction`]: isotropic, Rayleigh,
//!   Henyey-Greenstein, two-lobe HG, approximate Mie, tabulated) with `eval`, `sample`,
//!   `pdf`, `mean_cosine` and `legendre_moments`; [`PhaseError`] refuses an out-of-range
//!   asymmetry parameter, and each other constructor has its own typed error.
//! - [`limits`]: the stated limits on one run's size and the memory budget;
//!   [`LimitError`] names the limit refused and the environment variable that raises it.
//! - [`input`]: input files must be regular files (a directory or FIFO is an error, not
//!   a hang).
//! - [`distribution`]: piecewise-constant 1D and 2D distributions sampled by inverse CDF
//!   (environment-map importance sampling).
//! - [`blackbody`]: Planck's law, the CIE 1931 matching functions and linear sRGB.
//! - [`rng`]: deterministic per-pixel random streams.
//! - [`stats`]: a chi-square goodness-of-fit test for samplers on the sphere.
//!
//! # Example
//! ```
//! use voltrace_core::{Bounds3, DenseGrid, Vec3};
//! let bounds = Bounds3::new(Vec3::ZERO, Vec3::ONE);
//! let grid = DenseGrid::from_fn([4, 4, 4], bounds, |p| p.x).unwrap();
//! // Trilinear interpolation reproduces a linear field between the cell centres.
//! assert!((grid.sample(Vec3::new(0.4, 0.5, 0.5)) - 0.4).abs() < 1e-6);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

pub mod atomic;
pub mod blackbody;
pub mod distribution;
pub mod exp;
pub mod grid;
pub mod input;
pub mod limits;
pub mod math;
pub mod phase;
pub mod quadrature;
pub mod rng;
pub mod stats;

pub use glam::{Affine3A, Mat3, Vec3};
pub use grid::{DenseGrid, DensityGrid, GridError, MajorantGrid, MajorantSegment};
pub use limits::LimitError;
pub use math::{Bounds3, Ray};
pub use phase::{PhaseError, PhaseFunction, PhaseSample};

/// Colour as linear RGB; also used for spectral quantities sampled at three wavelengths.
pub type Rgb = Vec3;
