//! # voltrace-sim
//!
//! The cumulus-convection model of Kajiya & Von Herzen (1984, section 5.1; the
//! equations in docs/THEORY.md §8.3) as a physical simulation evolving in time, whose
//! cloud water `q_l` becomes the density frames voltrace renders. `docs/CUMULUS.md`
//! gives the equations as implemented, units, parameters, presets and what was
//! checked.
//!
//! # Overview
//! - [`SimConfig`]: a set-up (TOML, unknown keys rejected, errors
//!   `file:line: key: what is wrong`): grid, time step, a convectively unstable humid
//!   atmosphere, the base heat source `Q` (uniform, hot spot or seeded random), the
//!   constants, the numerics and the output intervals.
//! - [`Simulation`]: the [`State`] on a MAC grid ([`Field`]s: wind on faces, theta, q
//!   and the pressure potential at centres, SI units) and [`Simulation::step`]:
//!   advection ([`advect`]: semi-Lagrangian by default, MacCormack on it (less
//!   numerical diffusion), the paper's upwind forward differencing with its CFL limit
//!   checked), base heating, condensation heating
//!   ([`saturation_adjust`]), buoyancy, friction and the pressure projection
//!   ([`Projection`]: multigrid- or Jacobi-preconditioned CG to a stated tolerance).
//!   It reports [`StepStats`]. Results are bit-identical for any thread count.
//! - [`run()`]: steps a set-up into a folder of `ql_NNNN.npy` (and `.vdb`) frames
//!   with atomic [`checkpoint`]s, resuming where a killed run stopped.
//! - [`upsample()`]: a frame 2 or 4 times finer per axis with wavelet-turbulence
//!   detail (Kim et al. 2008) driven by the resolved flow's grid-scale energy, written
//!   by [`run()`] as `ql_fine_NNNN.npy` with `output.upsample`.
//! - [`SimError`]: every failure, typed.
//!
//! # Example
//! ```
//! use voltrace_sim::{SimConfig, Simulation};
//! let mut cfg = SimConfig::new([8, 8, 8], 100.0);
//! cfg.atmosphere.theta = vec![[0.0, 300.0], [800.0, 299.0]]; // unstable
//! cfg.heat_source.rate = 0.01;                                // K/s at the ground
//! let mut sim = Simulation::new(&cfg)?;
//! let stats = sim.step()?;
//! assert!(stats.projection.converged && stats.projection.residual <= 1e-6);
//! // q_s(z) = A exp(-a z): 0.02 at the bottom, 0.002 at the top
//! assert!((sim.saturation().q_s(800.0) - 0.002).abs() < 1e-15);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

pub mod advect;
pub mod atmosphere;
pub mod checkpoint;
mod config;
mod error;
mod field;
mod pressure;
mod run;
mod sim;
pub mod upsample;
pub mod vorticity;

pub use atmosphere::{cloud_water, HeatPattern, Profile, Saturation};
pub use config::{
    Advection, AtmosphereConfig, GridConfig, HeatSourceConfig, HeatSourceKind, Lateral,
    NumericsConfig, OutputConfig, PhysicsConfig, PressureSolver, SimConfig, TimeConfig,
};
pub use error::SimError;
pub use field::{velocity_at, Domain, Field};
pub use pressure::{divergence, Projection, ProjectionStats};
pub use run::{
    fine_frame_path, frame_path, run, write_frame, Event, Resume, RunOptions, RunSummary,
    CHECKPOINT_FILE,
};
pub use sim::{
    saturation_adjust, Adjustment, Budget, Simulation, State, StepStats, CLOUD_THRESHOLD,
};
pub use upsample::{interpolate, prefilter, upsample, UpsampleParams, Upsampled};
