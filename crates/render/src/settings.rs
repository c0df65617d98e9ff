//! Render settings: image size, sampling, and the error controls of the two passes.

use crate::{PixelFilter, RenderError};

/// How pass 1 finds the optical depth toward each light.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LightGridMethod {
    /// A light-aligned grid for the sun whose columns follow light rays: tau is a
    /// running sum down each column. O(N^3), no numerical diffusion. Point lights and
    /// scenes with several media use `March`.
    Columns,
    /// An independent ray march from every node to the light. O(N^4); its error is the
    /// march step's.
    March,
}

/// Pass-1 light grid controls.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightGridSettings {
    /// Propagation method.
    pub method: LightGridMethod,
    /// Cells per axis relative to the density's voxels, as set (`None`: automatic, one
    /// per voxel as far as [`budget`](Self::budget) allows).
    pub scale: Option<f32>,
    /// Explicit cell counts `[nx, ny, nz]`, overriding `scale`.
    pub resolution: Option<[usize; 3]>,
    /// At least this many cells along each axis (so a one-voxel homogeneous box still
    /// gets a useful light grid).
    pub min_cells: usize,
    /// Directional lights that stand for each sky or environment map
    /// (`Light::directions`), 1..=1024. Default 8.
    pub sky_directions: usize,
    /// Point lights that stand for each area light ([`voltrace_media::AreaLight::patches`]),
    /// 1..=1024. Default 16.
    pub area_light_points: usize,
    /// Nodes all light grids of a render may hold together (4 bytes each; pass 1's
    /// time grows with them): the automatic resolution is lowered to fit, and an
    /// explicit one that does not fit is an error. Default [`DEFAULT_LIGHT_GRID_BUDGET`].
    pub budget: usize,
}

/// The default [`LightGridSettings::budget`]: 2^27 nodes (512 MiB, about 5 s of pass 1
/// on two cores).
pub const DEFAULT_LIGHT_GRID_BUDGET: usize = 1 << 27;

impl Default for LightGridSettings {
    fn default() -> Self {
        Self {
            method: LightGridMethod::Columns,
            scale: None,
            resolution: None,
            min_cells: 16,
            sky_directions: DEFAULT_SKY_DIRECTIONS,
            area_light_points: DEFAULT_AREA_LIGHT_POINTS,
            budget: DEFAULT_LIGHT_GRID_BUDGET,
        }
    }
}

/// Settings shared by every integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// Image width in pixels.
    pub width: usize,
    /// Image height in pixels.
    pub height: usize,
    /// Samples per pixel (stratified, N-rooks); 1 samples the pixel centre.
    pub spp: usize,
    /// Seed of every random stream.
    pub seed: u64,
    /// Ray-march step, in voxels of the medium's finest axis (axes with fewer than
    /// 16 voxels count as that many, so a one-voxel homogeneous box is
    /// still marched finely); the error falls as step^2.
    pub step: f32,
    /// An explicit step in scene units, overriding `step`.
    pub step_length: Option<f32>,
    /// A ray stops once its transmittance falls below this.
    pub min_transmittance: f32,
    /// Pass-1 controls.
    pub light_grid: LightGridSettings,
    /// Most mirror and glass bounces along a path (Whitted recursion depth).
    pub specular_depth: u32,
    /// Render only the pixels `[x0, x1) x [y0, y1)` of the image (a tile); the film is
    /// that window. Every pixel's value is the same as in the whole image.
    pub window: Option<[usize; 4]>,
    /// Lets the two-pass renderer take its specialised eye-ray march where the scene
    /// allows (one grid medium, directional lights; see `integrator::fast_march`). The
    /// image is the same within rounding; off, every ray takes the general march (for
    /// tests and benchmarks that compare the two).
    pub fast_march: bool,
    /// The pixel reconstruction filter (box by default).
    pub filter: PixelFilter,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            width: 512,
            height: 512,
            spp: 4,
            seed: 0,
            step: 0.5,
            step_length: None,
            min_transmittance: 1e-4,
            light_grid: LightGridSettings::default(),
            specular_depth: 8,
            window: None,
            fast_march: true,
            filter: PixelFilter::Box,
        }
    }
}

/// Axes of fewer voxels than this count as this many when the step is set in voxels.
/// The default [`LightGridSettings::sky_directions`] (docs/ACCURACY.md, "Sky and area lights").
pub const DEFAULT_SKY_DIRECTIONS: usize = 8;

/// The default [`LightGridSettings::area_light_points`].
pub const DEFAULT_AREA_LIGHT_POINTS: usize = 16;

/// The most [`LightGridSettings::sky_directions`] and
/// [`LightGridSettings::area_light_points`].
pub const MAX_SKY_DIRECTIONS: usize = 1024;

pub(crate) const MIN_STEP_CELLS: usize = 16;

/// Largest image side accepted.
pub(crate) const MAX_IMAGE_SIDE: usize = 32_768;

impl RenderSettings {
    /// The pixels rendered, `[x0, y0, x1, y1)`: the window, or the whole image.
    pub fn pixel_window(&self) -> [usize; 4] {
        self.window.unwrap_or([0, 0, self.width, self.height])
    }

    /// Number of pixels rendered.
    pub fn pixels(&self) -> usize {
        let [x0, y0, x1, y1] = self.pixel_window();
        (x1 - x0) * (y1 - y0)
    }

    /// Checks every field, naming the scene-file key of the first bad one.
    pub fn validate(&self) -> Result<(), RenderError> {
        let bad = |key, message: String| Err(RenderError::Settings { key, message });
        for (key, v) in [("render.width", self.width), ("render.height", self.height)] {
            if v == 0 || v > MAX_IMAGE_SIDE {
                return bad(key, format!("{v} pixels: must lie in 1..={MAX_IMAGE_SIDE}"));
            }
        }
        if let Err(m) = voltrace_core::limits::PIXELS.check((self.width * self.height) as u64) {
            return bad(
                "render.width",
                format!("{} x {}: {m}", self.width, self.height),
            );
        }
        for (key, k) in [
            ("render.sky_directions", self.light_grid.sky_directions),
            (
                "render.area_light_points",
                self.light_grid.area_light_points,
            ),
        ] {
            if !(1..=MAX_SKY_DIRECTIONS).contains(&k) {
                return bad(key, format!("{k}: must lie in 1..={MAX_SKY_DIRECTIONS}"));
            }
        }
        if self.spp == 0 {
            return bad("render.spp", "0: must be at least 1".into());
        }
        if let Err(m) = voltrace_core::limits::SPP.check(self.spp as u64) {
            return bad("render.spp", m.to_string());
        }
        if !(self.step.is_finite() && self.step >= 1e-3 && self.step <= 16.0) {
            return bad(
                "render.step",
                format!("{}: must lie in [0.001, 16] voxels", self.step),
            );
        }
        if let Some(h) = self.step_length {
            if !(h.is_finite() && h > 0.0) {
                return bad("render.step_length", format!("{h}: must be > 0"));
            }
        }
        if !(self.min_transmittance >= 0.0 && self.min_transmittance < 1.0) {
            return bad(
                "render.min_transmittance",
                format!("{}: must lie in [0, 1)", self.min_transmittance),
            );
        }
        if let Some([x0, y0, x1, y1]) = self.window {
            if !(x0 < x1 && y0 < y1 && x1 <= self.width && y1 <= self.height) {
                return bad(
                    "render.window",
                    format!(
                        "[{x0}, {y0}, {x1}, {y1}]: need x0 < x1 <= width ({}) and y0 < y1 <= height ({})",
                        self.width, self.height
                    ),
                );
            }
        }
        if let PixelFilter::Gaussian { stddev, radius } = self.filter {
            if let Err(m) = PixelFilter::gaussian(stddev, Some(radius)) {
                return bad("render.filter", m);
            }
        }
        if let Err(m) = voltrace_core::limits::SPECULAR_DEPTH.check(self.specular_depth as u64) {
            return bad("render.specular_depth", m.to_string());
        }
        let lg = &self.light_grid;
        if let Some(scale) = lg.scale {
            if !(scale.is_finite() && scale > 0.0 && scale <= 8.0) {
                return bad(
                    "render.light_grid_scale",
                    format!("{scale}: must lie in (0, 8]"),
                );
            }
        }
        if !(1 << 10..=1 << 34).contains(&lg.budget) {
            return bad(
                "render.light_grid_budget",
                format!("{} nodes: must lie in 2^10..=2^34", lg.budget),
            );
        }
        voltrace_core::limits::check_memory(
            || {
                format!(
                    "render.light_grid_budget ({} nodes of light grids)",
                    lg.budget
                )
            },
            voltrace_core::limits::bytes_of(lg.budget as u64, 4),
        )
        .map_err(|e| RenderError::Settings {
            key: "render.light_grid_budget",
            message: e.to_string(),
        })?;
        if let Some(r) = lg.resolution {
            if r.iter().any(|&n| n == 0 || n > 4096) {
                return bad(
                    "render.light_grid_resolution",
                    format!("{r:?}: each must lie in 1..=4096"),
                );
            }
        }
        Ok(())
    }
}
