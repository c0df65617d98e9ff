//! # voltrace-media
//!
//! What a scene is made of, apart from the integrator: participating media, lights and
//! cameras. Each is a closed set (an enum) so that hot loops dispatch with `match`.
//!
//! # Overview
//! - [`Medium`] ([`GridMedium`]): a [`DensityGrid`](voltrace_core::DensityGrid) times
//!   `kappa` (extinction per unit density), an albedo and a phase function, placed in
//!   the world by an optional affine transform, with an optional per-voxel
//!   [`AlbedoGrid`] (grey or RGB); [`AnalyticMedium`]: homogeneous and
//!   exponential height fog with exact transmittance, no grid. Either may fill only a
//!   [`Region`] of its box: the inside of a sphere, a placed cube or a closed mesh
//!   ([`Solid`]), less holes.
//! - [`Light`]: [`DirectionalLight`] (the sun, a delta or a disk), [`PointLight`] (1/r^2,
//!   may sit inside the density), [`SpotLight`], a [`UniformSky`], an [`Envmap`]
//!   (importance-sampled lat-long image) and Preetham's [`SunSky`].
//! - [`Camera`]: perspective pinhole or orthographic.
//!
//! # Example
//! ```
//! use voltrace_core::{Bounds3, DenseGrid, PhaseFunction, Vec3};
//! use voltrace_media::GridMedium;
//! let grid = DenseGrid::constant(1.0, Bounds3::new(Vec3::ZERO, Vec3::ONE))?;
//! let fog = GridMedium::new(grid.into(), 2.0, Vec3::splat(0.8), PhaseFunction::Isotropic, None)?;
//! assert_eq!(fog.sigma_t(Vec3::splat(0.5)), 2.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

mod albedo;
mod analytic;
mod camera;
mod light;
mod medium;
mod region;

pub use albedo::AlbedoGrid;
pub use analytic::{AnalyticMedium, Profile};
pub use camera::{Camera, CameraError, Projection, ThinLens, MOTION_KNOTS};
pub use light::{
    AreaLight, AreaShape, DirectionalLight, Envmap, EnvmapError, Light, LightSample, PatchLight,
    PointLight, SpotLight, SunSky, SunSkyError, UniformSky,
};
pub use medium::{GridMedium, Medium, MediumError, Temperature, MAX_STRENGTH};
pub use region::{Intervals, Region, Solid, SolidMesh};
