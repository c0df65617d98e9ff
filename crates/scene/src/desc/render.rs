//! `[render]` and `[output]`: image, sampling and integrator settings, and the display
//! transform.

use serde::Deserialize;
use voltrace_image::{Exposure, ExrCompression, ToneMap};
use voltrace_render::{FluxLimiter, LightGridMethod, P1Solver};

/// `[render]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderDesc {
    /// Integrator name.
    pub integrator: String,
    /// Image width, pixels.
    pub width: usize,
    /// Image height, pixels.
    pub height: usize,
    /// Samples per pixel.
    pub spp: usize,
    /// Random seed.
    pub seed: u64,
    /// March step in voxels.
    pub step: f32,
    /// March step in scene units (overrides `step`).
    pub step_length: Option<f32>,
    /// Rays stop below this transmittance.
    pub min_transmittance: f32,
    /// How the light grid is filled.
    #[serde(with = "LightGridMethodName")]
    pub light_grid_method: LightGridMethod,
    /// Light grid cells per density voxel (unset: one per voxel as far as
    /// `light_grid_budget` allows).
    pub light_grid_scale: Option<f32>,
    /// Nodes all light grids may hold together.
    pub light_grid_budget: usize,
    /// Explicit light grid cells.
    pub light_grid_resolution: Option<[usize; 3]>,
    /// Two-pass and P1: directional lights standing for each sky or environment map.
    pub sky_directions: usize,
    /// Two-pass and P1: point lights standing for each area light.
    pub area_light_points: usize,
    /// Path tracer: most scattering events (-1 unlimited).
    pub max_depth: i64,
    /// Path tracer: Russian roulette starts after this many scattering events.
    pub rr_depth: u32,
    /// Path tracer: light-lobe split flights per medium event, in [0, 1].
    pub path_lobe_split: f32,
    /// Path tracer: probability of the light lobe for the path's own direction, in [0, 1).
    pub path_lobe_mix: f32,
    /// P1: the linear solver.
    #[serde(with = "P1SolverName")]
    pub p1_solver: P1Solver,
    /// P1: relative residual tolerance.
    pub p1_tolerance: f64,
    /// P1: iteration limit.
    pub p1_max_iterations: usize,
    /// P1: cells per density voxel (unset: 0.5 as far as `p1_budget` allows).
    pub p1_grid_scale: Option<f32>,
    /// P1: most cells of the automatic grid.
    pub p1_budget: usize,
    /// P1: explicit cells.
    pub p1_resolution: Option<[usize; 3]>,
    /// P1: the flux limiter.
    #[serde(with = "FluxLimiterName")]
    pub p1_flux_limiter: FluxLimiter,
    /// P1: solve by the perturbation series in 1 - albedo to this order.
    pub p1_series_order: Option<usize>,
    /// P1: floor of sigma_t' in units of 1 / box diagonal.
    pub p1_sigma_floor: f32,
    /// P1: scattering orders computed without the diffusion approximation (1 or 2).
    pub p1_exact_orders: usize,
    /// P1: directions of the second order's sweeps.
    pub p1_directions: usize,
    /// P1: whether diffusion carries the orders after the exact ones.
    pub p1_diffusion: bool,
    /// P1: whether a forward-peaked phase function is delta-Eddington scaled.
    pub p1_delta_scaling: bool,
    /// Most mirror and glass bounces along a path.
    pub specular_depth: u32,
    /// The pixel reconstruction filter.
    pub filter: FilterDesc,
}

/// `filter = { type = "box" }` or `{ type = "gaussian", stddev = 0.5, radius = 2.0 }`
/// (pixels; the radius 4 stddev by default, as Mitsuba's).
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum FilterDesc {
    /// Uniform over the pixel.
    #[default]
    Box,
    /// A truncated Gaussian.
    Gaussian {
        /// Standard deviation, pixels. Default 0.5.
        #[serde(default = "half")]
        stddev: f32,
        /// Support half-width, pixels. Default 4 stddev.
        radius: Option<f32>,
    },
}

fn half() -> f32 {
    0.5
}

impl Default for RenderDesc {
    fn default() -> Self {
        let s = voltrace_render::RenderSettings::default();
        let p1 = voltrace_render::P1Options::default();
        Self {
            integrator: "single_scatter".into(),
            width: s.width,
            height: s.height,
            spp: s.spp,
            seed: s.seed,
            step: s.step,
            step_length: None,
            min_transmittance: s.min_transmittance,
            light_grid_method: LightGridMethod::Columns,
            light_grid_scale: s.light_grid.scale,
            light_grid_budget: s.light_grid.budget,
            light_grid_resolution: None,
            sky_directions: s.light_grid.sky_directions,
            area_light_points: s.light_grid.area_light_points,
            max_depth: -1,
            rr_depth: 5,
            path_lobe_split: voltrace_render::PathTracer::default().lobe_split,
            path_lobe_mix: voltrace_render::PathTracer::default().lobe_mix,
            p1_solver: P1Solver::Multigrid,
            p1_tolerance: 1e-5,
            p1_max_iterations: 5000,
            p1_grid_scale: None,
            p1_budget: voltrace_render::P1Options::default().budget,
            p1_resolution: None,
            p1_flux_limiter: FluxLimiter::Sum,
            p1_series_order: None,
            p1_sigma_floor: p1.sigma_floor,
            p1_exact_orders: p1.exact_orders,
            p1_directions: p1.directions,
            p1_diffusion: p1.diffusion,
            p1_delta_scaling: p1.delta_scaling,
            specular_depth: s.specular_depth,
            filter: FilterDesc::Box,
        }
    }
}

/// `light_grid_method = "columns" | "march"`.
#[derive(Deserialize)]
#[serde(remote = "LightGridMethod", rename_all = "snake_case")]
enum LightGridMethodName {
    Columns,
    March,
}

/// `p1_solver = "cg" | "mg" | "sor"`.
#[derive(Deserialize)]
#[serde(remote = "P1Solver")]
enum P1SolverName {
    #[serde(rename = "cg")]
    ConjugateGradient,
    #[serde(rename = "mg")]
    Multigrid,
    #[serde(rename = "sor")]
    Sor,
}

/// `p1_flux_limiter = "none" | "levermore_pomraning" | "sum"`.
#[derive(Deserialize)]
#[serde(remote = "FluxLimiter", rename_all = "snake_case")]
enum FluxLimiterName {
    None,
    LevermorePomraning,
    Sum,
}

/// The PNG display curve (`tonemap = "agx" | "agx_punchy" | "filmic" | "linear"`;
/// `"clamp"` is `"linear"`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ToneCurve {
    /// No curve: clip at 1.
    #[serde(alias = "clamp")]
    Linear,
    /// ACES filmic fit with its pre-exposure, on luminance (hue kept).
    Filmic,
    /// AgX base contrast (Blender 4).
    Agx,
    /// AgX with Blender's "Punchy" look.
    AgxPunchy,
}

impl From<ToneCurve> for ToneMap {
    fn from(c: ToneCurve) -> Self {
        match c {
            ToneCurve::Linear => ToneMap::Linear,
            ToneCurve::Filmic => ToneMap::Filmic,
            ToneCurve::Agx => ToneMap::Agx,
            ToneCurve::AgxPunchy => ToneMap::AgxPunchy,
        }
    }
}

/// `exr_compression = "zip" | "piz" | "rle" | "none"`.
#[derive(Deserialize)]
#[serde(remote = "ExrCompression", rename_all = "snake_case")]
enum ExrCompressionName {
    None,
    Rle,
    Zip,
    Piz,
}

/// `exposure = 1.5` (stops), `"auto"` or `"auto+STOPS"` (the image's key brought to
/// mid grey, then STOPS more).
fn exposure<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Exposure, D::Error> {
    struct Visitor;
    impl serde::de::Visitor<'_> for Visitor {
        type Value = Exposure;

        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("stops (a number), \"auto\" or \"auto+STOPS\"")
        }

        fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Exposure, E> {
            Ok(Exposure::fixed(v as f32))
        }

        fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Exposure, E> {
            Ok(Exposure::fixed(v as f32))
        }

        fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Exposure, E> {
            v.parse().map_err(E::custom)
        }
    }
    d.deserialize_any(Visitor)
}

/// `[output]`: the display transform of the PNG and how the files are written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputDesc {
    /// Exposure in stops, or automatic.
    #[serde(deserialize_with = "exposure")]
    pub exposure: Exposure,
    /// The display curve.
    pub tonemap: ToneCurve,
    /// Dither 8-bit PNGs.
    pub dither: bool,
    /// An alpha channel in the PNG (1 - transmittance of the media).
    pub alpha: bool,
    /// Bits per PNG channel: 8 or 16.
    pub png_bits: u32,
    /// Half-float colour channels in the EXR.
    pub exr_half: bool,
    /// The EXR's compression.
    #[serde(with = "ExrCompressionName")]
    pub exr_compression: ExrCompression,
}

impl Default for OutputDesc {
    fn default() -> Self {
        Self {
            exposure: Exposure::default(),
            tonemap: ToneCurve::Agx,
            dither: true,
            alpha: false,
            png_bits: 8,
            exr_half: false,
            exr_compression: ExrCompression::Zip,
        }
    }
}
