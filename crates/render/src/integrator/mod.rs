//! Integrators: the closed set of rendering methods. Each is a plain struct; the enum
//! forwards with `match`. They share [`Scene`] and
//! [`RenderSettings`] and return a [`Film`].

mod fast_march;
mod forward_peak;
mod p1;
mod path;
mod prepared;
mod single_scatter;

pub use p1::{FluxLimiter, P1Options, P1Solution, P1Solver, P1, P1_BYTES_PER_CELL, P1_CELL_BUDGET};
pub use path::{LightStrategy, PathTracer, UNLIMITED_DEPTH};
pub use prepared::Prepared;
pub use single_scatter::{check_step_length, step_length, SingleScatter};

use crate::{Film, RenderError, RenderSettings, Scene};
use std::sync::atomic::AtomicBool;

/// Counters from one render, for the `bench` command and the performance notes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RenderStats {
    /// Camera rays traced.
    pub rays: u64,
    /// Trilinear density lookups (pass 1 and pass 2).
    pub density_lookups: u64,
    /// Path: scattering events (media and diffuse surfaces) over all paths.
    pub scattering_events: u64,
    /// Path: shadow rays traced (next-event estimation).
    pub shadow_rays: u64,
    /// Path: the shadow rays' density lookups (part of `density_lookups`).
    pub shadow_density_lookups: u64,
    /// Path: free flights and shadow rays whose majorant walk stopped at its step cap
    /// (an optical depth in the millions; their light is taken as zero).
    pub truncated_walks: u64,
    /// Path: paths stopped at the event cap ([`crate::UNLIMITED_DEPTH`]
    /// scattering events) with no `max_depth` set.
    pub depth_capped_paths: u64,
    /// Trilinear light-grid lookups (pass 2).
    pub light_lookups: u64,
    /// Seconds in pass 1 (light grids).
    pub light_pass_seconds: f64,
    /// Pass 1: the factor by which the automatic light grids' spacing was widened to
    /// fit `render.light_grid_budget` (1: not at all; 0: no light pass).
    pub light_grid_coarsened: f32,
    /// P1: the grid's cells.
    pub p1_dims: Option<[usize; 3]>,
    /// Seconds in pass 2 (eye rays).
    pub eye_pass_seconds: f64,
    /// P1: seconds building and solving the diffusion system.
    pub solve_seconds: f64,
    /// P1: solver iterations and final relative residual.
    pub solver: Option<(usize, f64)>,
    /// Samples every pixel received (`spp` unless interrupted).
    pub samples_done: usize,
    /// Whether the render was interrupted (the film holds the samples done).
    pub interrupted: bool,
    /// Whether the two-pass renderer's eye rays took the specialised march
    /// (`integrator::fast_march`) rather than the general one.
    pub fast_march: bool,
}

impl std::ops::AddAssign for RenderStats {
    /// The counters and timings of two renders of the same image added (its parts, as
    /// the slices of a shutter); the grid and solver figures kept from either.
    fn add_assign(&mut self, t: Self) {
        self.rays += t.rays;
        self.density_lookups += t.density_lookups;
        self.scattering_events += t.scattering_events;
        self.shadow_rays += t.shadow_rays;
        self.shadow_density_lookups += t.shadow_density_lookups;
        self.truncated_walks += t.truncated_walks;
        self.depth_capped_paths += t.depth_capped_paths;
        self.light_lookups += t.light_lookups;
        self.light_pass_seconds += t.light_pass_seconds;
        self.light_grid_coarsened = self.light_grid_coarsened.max(t.light_grid_coarsened);
        self.p1_dims = t.p1_dims.or(self.p1_dims);
        self.eye_pass_seconds += t.eye_pass_seconds;
        self.solve_seconds += t.solve_seconds;
        self.solver = t.solver.or(self.solver);
        self.samples_done += t.samples_done;
        self.interrupted |= t.interrupted;
        self.fast_march |= t.fast_march;
    }
}

/// The closed set of integrators.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub enum Integrator {
    /// The paper's low-albedo two-pass method (§3.2).
    SingleScatter(SingleScatter),
    /// Unbiased volumetric path tracing of all scattering orders: the reference.
    Path(PathTracer),
    /// The paper's high-albedo method (§4): pass 1, a P1 diffusion solve, pass 2.
    P1(P1),
}

impl Integrator {
    /// Renders `scene`. `progress` is called with the number of image rows finished so
    /// far (from any thread).
    pub fn render(
        &self,
        scene: &Scene,
        settings: &RenderSettings,
        progress: &(dyn Fn(usize) + Sync),
    ) -> Result<Film, RenderError> {
        self.render_with_stats(scene, settings, progress)
            .map(|(film, _)| film)
    }

    /// As [`render`](Self::render), also returning counters and timings.
    pub fn render_with_stats(
        &self,
        scene: &Scene,
        settings: &RenderSettings,
        progress: &(dyn Fn(usize) + Sync),
    ) -> Result<(Film, RenderStats), RenderError> {
        self.render_interruptible(scene, settings, progress, &AtomicBool::new(false))
    }

    /// As [`render_with_stats`](Self::render_with_stats), stopping early once `cancel`
    /// is set (from any thread, e.g. a Ctrl-C handler): rows not yet started in the
    /// current pass are skipped, rows in progress stop at the next pixel and drop that
    /// pass, and the film holds the samples done, which
    /// [`RenderStats::samples_done`] and [`RenderStats::interrupted`] report. Samples
    /// run in up to 16 passes over the image, so a stopped progressive render is a
    /// whole, noisier image.
    pub fn render_interruptible(
        &self,
        scene: &Scene,
        settings: &RenderSettings,
        progress: &(dyn Fn(usize) + Sync),
        cancel: &AtomicBool,
    ) -> Result<(Film, RenderStats), RenderError> {
        settings.validate()?;
        self.check_scene(scene, settings)?;
        if let Some(n) = crate::motion::slice_count(scene, settings) {
            return self.render_shutter(scene, settings, n, progress, cancel);
        }
        match self {
            Integrator::SingleScatter(i) => i.render(scene, settings, progress, cancel),
            Integrator::Path(i) => Ok(i.render(scene, settings, progress, cancel, &mut |_, _| {})),
            Integrator::P1(p1) => p1.render(scene, settings, progress, cancel),
        }
    }

    /// Whether this integrator renders `scene`: the two-pass and P1 methods take media
    /// that fill their boxes (no region), and steps that keep each ray's work bounded.
    pub fn check_scene(&self, scene: &Scene, settings: &RenderSettings) -> Result<(), RenderError> {
        if matches!(self, Integrator::Path(_)) {
            return Ok(());
        }
        if let Some(i) = scene.media.iter().position(|m| m.region().is_some()) {
            return Err(RenderError::Settings {
                key: "render.integrator",
                message: format!(
                    "{}: medium[{i}] fills a region of its box (a shape's inside, or holes): \
                     single_scatter and p1 take media that fill their boxes; render it with path",
                    self.name()
                ),
            });
        }
        single_scatter::check_step_length(scene, settings)
    }

    /// A frame whose media move over the shutter: the `n` slices of
    /// [`crate::motion`], each a still render, averaged.
    fn render_shutter(
        &self,
        scene: &Scene,
        settings: &RenderSettings,
        n: usize,
        progress: &(dyn Fn(usize) + Sync),
        cancel: &AtomicBool,
    ) -> Result<(Film, RenderStats), RenderError> {
        let rows = {
            let [_, y0, _, y1] = settings.pixel_window();
            y1 - y0
        };
        let mut exposure = crate::motion::Exposure::default();
        for k in 0..n {
            let slice = crate::motion::slice(scene, settings, k, n);
            let slice_progress = |r: usize| progress((k * rows + r) / n);
            let (film, stats) = match self.render_interruptible(
                &slice.scene,
                &slice.settings,
                &slice_progress,
                cancel,
            ) {
                Ok(done) => done,
                // Stopped in a later slice's pass 1: the slices done are the image.
                Err(RenderError::Interrupted(_)) if k > 0 => {
                    return Ok(exposure.finish(true).expect("a slice was added"));
                }
                Err(e) => return Err(e),
            };
            let interrupted = stats.interrupted;
            exposure.add(film, stats, stats.samples_done);
            if interrupted {
                break;
            }
        }
        Ok(exposure.finish(false).expect("at least one slice"))
    }

    /// The name used in scene files.
    pub fn name(&self) -> &'static str {
        match self {
            Integrator::SingleScatter(_) => "single_scatter",
            Integrator::Path(_) => "path",
            Integrator::P1(_) => "p1",
        }
    }
}
