//! # voltrace-render
//!
//! Integrators: they turn a [`Scene`] into a [`Film`].
//!
//! # Overview
//! - [`Scene`]: media, lights, a camera and a background.
//! - [`RenderSettings`]: image size, samples per pixel, seed, step control.
//! - [`LightPass`] (pass 1 of the paper's §3.2): per light and medium, a [`LightGrid`]
//!   of optical depth toward the light.
//! - [`Integrator`]: the closed set of rendering methods: [`SingleScatter`] (the
//!   paper's two-pass low-albedo method, §3.2), [`P1`] (its high-albedo method, §4)
//!   and [`PathTracer`] (the unbiased reference).
//! - The deterministic ray march (`march.rs`) is written once: the eye rays of pass 2,
//!   their chunked fast path, [`optical_depth`] and the depth layer fill it; delta and
//!   ratio tracking (`tracking.rs`) serve the path tracer.
//! - [`add_layers`]: optional EXR layers (depth, transmittance, single/multiple split).
//!
//! # Example
//! ```
//! use voltrace_core::{Bounds3, DenseGrid, PhaseFunction, Vec3};
//! use voltrace_media::{Camera, DirectionalLight, GridMedium, Light, Medium, Projection};
//! use voltrace_render::{Integrator, RenderSettings, Scene, SingleScatter};
//! let grid = DenseGrid::constant(1.0, Bounds3::new(Vec3::ZERO, Vec3::ONE))?;
//! let medium = GridMedium::new(grid.into(), 2.0, Vec3::splat(0.9), PhaseFunction::Isotropic, None)?;
//! let camera = Camera::new(Vec3::new(0.5, -2.0, 0.5), Vec3::splat(0.5), Vec3::Z,
//!     Projection::Perspective { fov_y: 0.7 }, 1.0)?;
//! let sun = Light::Directional(DirectionalLight { direction: Vec3::Z, irradiance: Vec3::ONE, cos_half_angle: 1.0 });
//! let scene = Scene { media: vec![Medium::Grid(medium)], lights: vec![sun], camera, background: Vec3::ZERO,
//!     surfaces: Default::default() };
//! let settings = RenderSettings { width: 16, height: 16, ..RenderSettings::default() };
//! let film = Integrator::SingleScatter(SingleScatter).render(&scene, &settings, &|_| {})?;
//! assert!(film.alpha[8 * 16 + 8] > 0.8); // the box is opaque-ish at the centre
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

mod film;
mod filter;
mod integrator;
mod layers;
mod light_grid;
mod march;
mod motion;
mod pixels;
pub mod reference;
mod scene;
mod settings;
mod surfaces;
mod tracking;

pub use film::Film;
pub use filter::{PixelFilter, MAX_FILTER_RADIUS};
pub use integrator::{
    check_step_length, step_length, FluxLimiter, Integrator, LightStrategy, P1Options, P1Solution,
    P1Solver, PathTracer, Prepared, RenderStats, SingleScatter, P1, P1_BYTES_PER_CELL,
    P1_CELL_BUDGET, UNLIMITED_DEPTH,
};
pub use layers::{add_layers, guides, LAYER_NAMES};
pub use light_grid::{LightGrid, LightPass};
pub use march::{optical_depth, Media};
pub use motion::SHUTTER_SLICES;
pub use scene::Scene;
pub use settings::{LightGridMethod, LightGridSettings, RenderSettings, DEFAULT_LIGHT_GRID_BUDGET};
pub use surfaces::Surfaces;
pub use tracking::MAX_MAJORANT_STEPS;

/// Errors from rendering.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// Settings out of range.
    #[error("{key}: {message}")]
    Settings {
        /// The setting, as named in the scene file.
        key: &'static str,
        /// What is wrong.
        message: String,
    },
    /// A grid could not be allocated.
    #[error(transparent)]
    Grid(#[from] voltrace_core::GridError),
    /// Stopped on request (Ctrl-C) before anything was rendered.
    #[error("interrupted during {0}: nothing rendered")]
    Interrupted(&'static str),
}
