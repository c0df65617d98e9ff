//! The scene file as plain data (serde), one struct per TOML table. Every struct
//! rejects unknown keys. A table whose `type` key picks among shapes of table (a
//! density source) is an enum with one variant per type, read by
//! [`voltrace_toml::by_type`], so each type's keys are its variant's fields and a key
//! of another type is an unknown key; named choices (solvers, limiters, tone curves,
//! layouts) are unit enums. `docs/SCENES.md` documents each key with units and
//! defaults.

use serde::Deserialize;
use voltrace_render::{FluxLimiter, LightGridMethod, P1Solver};

/// A whole scene file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDesc {
    /// `[render]`: image and integrator settings.
    #[serde(default)]
    pub render: RenderDesc,
    /// `[output]`: display transform of the PNG.
    #[serde(default)]
    pub output: OutputDesc,
    /// `[camera]`.
    pub camera: CameraDesc,
    /// `[background]`.
    #[serde(default)]
    pub background: BackgroundDesc,
    /// `[[light]]`, any number.
    #[serde(default, rename = "light")]
    pub lights: Vec<LightDesc>,
    /// `[[medium]]`, any number.
    #[serde(default, rename = "medium")]
    pub media: Vec<MediumDesc>,
    /// `[[surface]]`, any number.
    #[serde(default, rename = "surface")]
    pub surfaces: Vec<SurfaceDesc>,
}

/// `[[surface]]`: a shape (its `type` and keys) and its material.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(remote = "Self", rename_all = "snake_case", deny_unknown_fields)]
pub enum SurfaceDesc {
    /// `"sphere"`.
    Sphere {
        /// Centre.
        center: [f32; 3],
        /// Radius. Default 1.
        #[serde(default = "one")]
        radius: f32,
        /// The material.
        #[serde(default)]
        material: MaterialDesc,
    },
    /// `"plane"`: infinite.
    Plane {
        /// A point on the plane.
        point: [f32; 3],
        /// Normal.
        normal: [f32; 3],
        /// The material.
        #[serde(default)]
        material: MaterialDesc,
    },
    /// `"box"`: axis-aligned.
    Box {
        /// Lower corner.
        min: [f32; 3],
        /// Upper corner.
        max: [f32; 3],
        /// The material.
        #[serde(default)]
        material: MaterialDesc,
    },
    /// `"mesh"`: the triangles of an OBJ file.
    Mesh {
        /// OBJ file, relative to the scene file.
        file: String,
        /// Placement.
        transform: Option<TransformDesc>,
        /// The material.
        #[serde(default)]
        material: MaterialDesc,
    },
    /// `"terrain"`: a generated height field.
    Terrain(TerrainDesc),
}
voltrace_toml::impl_by_type!(SurfaceDesc);

impl SurfaceDesc {
    /// The surface's material.
    pub fn material(&self) -> &MaterialDesc {
        match self {
            Self::Sphere { material, .. }
            | Self::Plane { material, .. }
            | Self::Box { material, .. }
            | Self::Mesh { material, .. } => material,
            Self::Terrain(t) => &t.material,
        }
    }
}

/// `type = "terrain"`: voltrace-gen's terrain; each key defaults to
/// `TerrainParams::default()`'s.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TerrainDesc {
    /// Samples per side.
    pub size: Option<usize>,
    /// `[x0, y0, x1, y1]`.
    pub extent: Option<[f32; 4]>,
    /// Peak height, scene units.
    pub height: Option<f32>,
    /// Hurst exponent in (0, 1).
    pub roughness: Option<f32>,
    /// Seed.
    pub seed: Option<u64>,
    /// Heights below are raised to it.
    pub sea_level: Option<f32>,
    /// Radial falloff toward the edges.
    pub falloff: Option<f32>,
    /// Height of the terrain's base plane. Default 0.
    pub base: Option<f32>,
    /// The material.
    #[serde(default)]
    pub material: MaterialDesc,
}

/// `material = { type = ..., ... }`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(remote = "Self", rename_all = "snake_case", deny_unknown_fields)]
pub enum MaterialDesc {
    /// `"diffuse"` (Lambertian).
    Diffuse {
        /// Albedo in [0, 1]. Default 0.8.
        albedo: Option<Spectrum>,
    },
    /// `"mirror"`.
    Mirror {
        /// Reflectance in [0, 1]. Default 1.
        albedo: Option<Spectrum>,
    },
    /// `"glass"`: a dielectric interface.
    Glass {
        /// Index of refraction in [1, 4]. Default 1.5.
        ior: Option<f32>,
        /// Transmission colour in [0, 1]. Default 1.
        tint: Option<Spectrum>,
    },
}
voltrace_toml::impl_by_type!(MaterialDesc);

impl Default for MaterialDesc {
    fn default() -> Self {
        Self::Diffuse { albedo: None }
    }
}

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
    /// Light grid cells per density voxel.
    pub light_grid_scale: f32,
    /// Explicit light grid cells.
    pub light_grid_resolution: Option<[usize; 3]>,
    /// Path tracer: most scattering events (-1 unlimited).
    pub max_depth: i64,
    /// Path tracer: Russian roulette starts after this many scattering events.
    pub rr_depth: u32,
    /// P1: the linear solver.
    #[serde(with = "P1SolverName")]
    pub p1_solver: P1Solver,
    /// P1: relative residual tolerance.
    pub p1_tolerance: f64,
    /// P1: iteration limit.
    pub p1_max_iterations: usize,
    /// P1: cells per density voxel.
    pub p1_grid_scale: f32,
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
    /// Most mirror and glass bounces along a path.
    pub specular_depth: u32,
}

impl Default for RenderDesc {
    fn default() -> Self {
        let s = voltrace_render::RenderSettings::default();
        let p1 = voltrace_render::P1::default();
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
            light_grid_resolution: None,
            max_depth: -1,
            rr_depth: 5,
            p1_solver: P1Solver::Multigrid,
            p1_tolerance: 1e-5,
            p1_max_iterations: 5000,
            p1_grid_scale: 0.5,
            p1_resolution: None,
            p1_flux_limiter: FluxLimiter::Sum,
            p1_series_order: None,
            p1_sigma_floor: p1.sigma_floor,
            p1_exact_orders: p1.exact_orders,
            p1_directions: p1.directions,
            p1_diffusion: p1.diffusion,
            specular_depth: s.specular_depth,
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

/// The PNG display curve (`tonemap = "filmic" | "clamp"`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ToneCurve {
    /// Clip at 1.
    Clamp,
    /// ACES filmic fit.
    Filmic,
}

/// `[output]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputDesc {
    /// Exposure in stops.
    pub exposure: f32,
    /// The display curve.
    pub tonemap: ToneCurve,
}

impl Default for OutputDesc {
    fn default() -> Self {
        Self {
            exposure: 0.0,
            tonemap: ToneCurve::Filmic,
        }
    }
}

/// `[camera]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    /// The projection.
    #[serde(default, rename = "type")]
    pub kind: CameraType,
    /// Eye position (default: the first keyframe's).
    pub position: Option<[f32; 3]>,
    /// Point looked at (default: the first keyframe's).
    pub look_at: Option<[f32; 3]>,
    /// Up direction.
    #[serde(default = "z_up")]
    pub up: [f32; 3],
    /// Vertical field of view, degrees (perspective).
    pub fov: Option<f32>,
    /// View height, scene units (orthographic).
    pub height: Option<f32>,
    /// Camera keyframes of an animation (`voltrace render --frames`).
    #[serde(default)]
    pub keyframes: Vec<KeyframeDesc>,
}

/// `keyframes = [{ frame = 0, position = [..], look_at = [..], fov = 40 }, ...]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyframeDesc {
    /// Frame number (may be fractional); increasing along the list.
    pub frame: f32,
    /// Eye position.
    pub position: [f32; 3],
    /// Point looked at.
    pub look_at: [f32; 3],
    /// Vertical field of view, degrees (perspective; default the camera's fov).
    pub fov: Option<f32>,
}

/// `[camera] type = "perspective" | "orthographic"`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraType {
    /// A pinhole camera with a vertical field of view (`fov`).
    #[default]
    Perspective,
    /// Parallel rays over a view `height`.
    Orthographic,
}

fn z_up() -> [f32; 3] {
    [0.0, 0.0, 1.0]
}

/// `[background]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BackgroundDesc {
    /// Constant radiance, RGB.
    pub color: [f32; 3],
}

/// A scalar or an RGB triple.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Spectrum {
    /// Grey.
    Scalar(f32),
    /// RGB.
    Rgb([f32; 3]),
}

impl Spectrum {
    /// As RGB.
    pub fn rgb(self) -> [f32; 3] {
        match self {
            Spectrum::Scalar(v) => [v; 3],
            Spectrum::Rgb(c) => c,
        }
    }
}

/// `[[light]]`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(remote = "Self", rename_all = "snake_case", deny_unknown_fields)]
pub enum LightDesc {
    /// `"directional"`: a distant light such as the sun.
    Directional {
        /// Toward the light.
        direction: [f32; 3],
        /// Irradiance facing the light. Default 1.
        #[serde(default = "one")]
        irradiance: f32,
        /// Colour multiplier. Default white.
        #[serde(default = "white")]
        color: Spectrum,
    },
    /// `"point"`.
    Point {
        /// Position.
        position: [f32; 3],
        /// Radiant intensity. Default 1.
        #[serde(default = "one")]
        intensity: f32,
        /// Colour multiplier. Default white.
        #[serde(default = "white")]
        color: Spectrum,
    },
}
voltrace_toml::impl_by_type!(LightDesc);

fn white() -> Spectrum {
    Spectrum::Scalar(1.0)
}

/// `[[medium]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MediumDesc {
    /// Extinction per unit density, inverse scene units. Default 1.
    #[serde(default = "one")]
    pub kappa: f32,
    /// Single-scattering albedo, scalar or RGB. Default 0.9.
    #[serde(default = "albedo")]
    pub albedo: Spectrum,
    /// Phase function. Default isotropic.
    #[serde(default)]
    pub phase: PhaseDesc,
    /// Where the density comes from.
    pub density: DensityDesc,
    /// Optional per-voxel albedo factor in [0, 1], any density source, over the same box.
    pub albedo_grid: Option<DensityDesc>,
    /// Emitted radiance Le (scalar or RGB): the medium emits sigma_a Le. Default 0.
    pub emission: Option<Spectrum>,
    /// Optional per-voxel factor (>= 0) multiplying `emission`, any density source.
    pub emission_grid: Option<DensityDesc>,
    /// Optional temperature grid (kelvin): blackbody emission, replacing `emission`.
    pub temperature_grid: Option<DensityDesc>,
    /// Radiance per W / (sr m^2) of blackbody radiance. Default 1e-3.
    pub blackbody_scale: Option<f32>,
    /// The box the grid fills (medium space). Default: the file's (.vol) or the unit cube.
    pub bounds: Option<BoundsDesc>,
    /// Placement in the world.
    pub transform: Option<TransformDesc>,
}

fn one() -> f32 {
    1.0
}
fn albedo() -> Spectrum {
    Spectrum::Scalar(0.9)
}

/// `phase = { type = ..., ... }`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(remote = "Self", rename_all = "snake_case", deny_unknown_fields)]
pub enum PhaseDesc {
    /// `"isotropic"`.
    #[default]
    Isotropic,
    /// `"rayleigh"`.
    Rayleigh,
    /// `"hg"`: Henyey-Greenstein.
    Hg {
        /// Asymmetry in (-1, 1). Default 0.8.
        #[serde(default = "forward")]
        g: f32,
    },
}
voltrace_toml::impl_by_type!(PhaseDesc);

fn forward() -> f32 {
    0.8
}

/// `density = { type = ..., ... }`: where a density (or a medium's side grid) comes
/// from. The `type` key names the variant, the other keys are the variant's own; keys
/// of another type are unknown keys.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(remote = "Self", rename_all = "snake_case", deny_unknown_fields)]
pub enum DensityDesc {
    /// `"npy"`: a NumPy array of float32 over the medium's `bounds` (default: longest
    /// side 1, cubic voxels, corner at the origin).
    Npy(FileDensity),
    /// `"vol"`: a Mitsuba `.vol` grid over its own box (or `bounds`).
    Vol(FileDensity),
    /// `"vdb"`: a float grid of an OpenVDB file, placed by the file's transform.
    Vdb {
        /// The file, relative to the scene file.
        file: String,
        /// The grid's name in the file. Default `"density"`, else the first float grid.
        grid: Option<String>,
        /// How the grid is stored.
        #[serde(default)]
        layout: Layout,
    },
    /// `"noise"`: a procedural cloud (voltrace-gen).
    Noise(NoiseDesc),
    /// `"constant"`: one value over the box.
    Constant {
        /// The density. Default 1.
        #[serde(default = "one")]
        value: f32,
        /// How the grid is stored.
        #[serde(default)]
        layout: Layout,
    },
    /// `"particles"`: a frame of a particle file, simulated and splatted.
    Particles {
        /// The particle file, relative to the scene file.
        file: String,
        /// Frame of the particle system to splat. Default 0.
        #[serde(default)]
        frame: usize,
        /// Which splatted field. Default the density.
        #[serde(default)]
        field: ParticleField,
        /// How the grid is stored.
        #[serde(default)]
        layout: Layout,
    },
    /// `"homogeneous"`: sigma_t = kappa over the medium's `bounds` (analytic, no grid).
    Homogeneous,
    /// `"height_fog"`: sigma_t = kappa exp(-(z - base) / H) over the medium's `bounds`
    /// (analytic, no grid).
    HeightFog {
        /// e-folding height H of the extinction, scene units.
        scale_height: f32,
        /// Height at which sigma_t = kappa. Default: the box's floor.
        base: Option<f32>,
    },
}

voltrace_toml::impl_by_type!(DensityDesc);

impl DensityDesc {
    /// The `type` name, for messages.
    pub fn type_name(&self) -> &'static str {
        match self {
            Self::Npy(_) => "npy",
            Self::Vol(_) => "vol",
            Self::Vdb { .. } => "vdb",
            Self::Noise(_) => "noise",
            Self::Constant { .. } => "constant",
            Self::Particles { .. } => "particles",
            Self::Homogeneous => "homogeneous",
            Self::HeightFog { .. } => "height_fog",
        }
    }
}

/// A density read from a file (`npy`, `vol`).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileDensity {
    /// The file, relative to the scene file.
    pub file: String,
    /// How the grid is stored.
    #[serde(default)]
    pub layout: Layout,
}

/// `type = "noise"`: the parameters of voltrace-gen's cloud; each defaults to
/// `CloudParams::default()`'s.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseDesc {
    /// Resolution.
    pub dims: Option<[usize; 3]>,
    /// Spectral exponent.
    pub beta: Option<f32>,
    /// Seed.
    pub seed: Option<u64>,
    /// The large-scale shape.
    pub envelope: Option<EnvelopeDesc>,
    /// Envelope radii.
    pub envelope_radii: Option<[f32; 3]>,
    /// Envelope weight.
    pub envelope_weight: Option<f32>,
    /// Noise weight.
    pub noise_weight: Option<f32>,
    /// Threshold.
    pub threshold: Option<f32>,
    /// Gain.
    pub gain: Option<f32>,
    /// Normalise to the maximum.
    pub normalize: Option<bool>,
    /// Fade at the box faces.
    pub edge_fade: Option<f32>,
    /// How the grid is stored.
    #[serde(default)]
    pub layout: Layout,
}

/// `envelope = "ellipsoid" | "none"` of a noise density.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EnvelopeDesc {
    /// A soft ellipsoid filling the grid.
    Ellipsoid,
    /// The noise alone.
    None,
}

/// `field = "density" | "temperature"` of a particle density.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ParticleField {
    /// The splatted density.
    #[default]
    Density,
    /// The splatted temperature, kelvin.
    Temperature,
}

/// How a grid is stored (`layout = "auto" | "dense" | "sparse"`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Layout {
    /// OpenVDB grids: sparse when large and mostly empty; other sources: dense.
    #[default]
    Auto,
    /// Every voxel stored.
    Dense,
    /// 8³ bricks where there is something.
    Sparse,
}

/// `bounds = { min = [...], max = [...] }`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundsDesc {
    /// Lower corner.
    pub min: [f32; 3],
    /// Upper corner.
    pub max: [f32; 3],
}

/// `transform = { translate = ..., rotate = ..., scale = ... }`, applied as
/// scale, then rotate, then translate.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TransformDesc {
    /// Offset.
    pub translate: Option<[f32; 3]>,
    /// Rotation about an axis.
    pub rotate: Option<RotateDesc>,
    /// Scale, uniform or per axis.
    pub scale: Option<Spectrum>,
}

/// `rotate = { axis = [...], degrees = ... }`.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotateDesc {
    /// Rotation axis.
    pub axis: [f32; 3],
    /// Angle, degrees, counter-clockwise about the axis.
    pub degrees: f32,
}
