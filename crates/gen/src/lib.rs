//! # voltrace-gen
//!
//! Density generators (paper §5).
//!
//! # Overview
//! - [`fractal_noise`]: Gaussian 1/f^beta noise by 3D FFT spectral synthesis (after
//!   Voss), zero mean and unit variance, deterministic per seed.
//! - [`CloudParams`] and [`cloud`]: that noise shaped into a cloud by an envelope, a
//!   threshold and a gain.
//! - [`cloud_tiled`]: the same cloud shaped from octaves of B-spline noise synthesised
//!   tile by tile, only its non-empty bricks kept, for grids too large for one FFT.
//! - [`fft3`]: the 3D FFT (rustfft along each axis) they are built on.
//! - [`particles`]: Reeves particle systems (emitters, forces, curl-noise turbulence)
//!   splatted into density and temperature grids.
//!
//! # Example
//! ```
//! use voltrace_gen::{cloud, CloudParams};
//! let params = CloudParams { dims: [16, 16, 16], ..CloudParams::default() };
//! let a = cloud(&params)?;
//! let b = cloud(&params)?;
//! assert_eq!(a, b); // same seed, same grid
//! assert!(a.iter().all(|&d| (0.0..=1.0).contains(&d)));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

pub mod fft3;
mod noise;
pub mod particles;
mod terrain;
mod tiled_noise;

pub use noise::{
    cloud, fractal_noise, radial_power_spectrum, spectral_slope, CloudParams, Envelope, GenError,
};
pub use terrain::{terrain, TerrainParams, MAX_TERRAIN_SIZE};
pub use tiled_noise::{cloud_tiled, cloud_tiled_dense, BrickValues, TiledCloud, BRICK};
