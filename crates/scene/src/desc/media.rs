//! `[[medium]]`: extinction, albedo, phase function, emission, and where the density
//! comes from.

use super::{one, BoundsDesc, DensityDesc, Spectrum, TransformDesc};
use serde::Deserialize;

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
    /// Optional per-voxel albedo factor in [0, 1], any density source, over the same box;
    /// RGB (trilinear per channel) from a 3-channel `.vol` or an `.npy` of shape
    /// `(nz, ny, nx, 3)`.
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
    /// The density between voxel centres: `"trilinear"` (default), `"tricubic"` or
    /// `"bspline"`.
    #[serde(default)]
    pub interpolation: InterpolationDesc,
    /// Procedural detail multiplying the density.
    pub detail: Option<DetailDesc>,
    /// Scene units per frame the medium moves (a grid medium; motion blur over
    /// `camera.shutter`, and its place in each frame of an animation).
    pub velocity: Option<[f32; 3]>,
    /// The closed shape the medium fills inside its box (a Mitsuba shape's `interior`);
    /// none: the whole box. A homogeneous or height fog medium without `bounds` fills
    /// the shape's bounding box.
    pub inside: Option<SolidDesc>,
    /// Closed shapes cut out of the medium (nested media, glass or empty shapes in it).
    #[serde(default)]
    pub holes: Vec<SolidDesc>,
}

/// A closed shape: `{ type = "sphere", center, radius }`, `{ type = "box", min, max,
/// transform }` or `{ type = "mesh", file, transform }` (a closed OBJ or PLY mesh, its
/// outside by its triangles' winding).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum SolidDesc {
    /// A ball.
    Sphere {
        /// Centre.
        center: [f32; 3],
        /// Radius (> 0).
        radius: f32,
    },
    /// A box `[min, max]`, then placed by `transform` (turned or scaled boxes).
    Box {
        /// Lower corner.
        min: [f32; 3],
        /// Upper corner.
        max: [f32; 3],
        /// Placement after the box.
        transform: Option<TransformDesc>,
    },
    /// A closed triangle mesh from an OBJ or PLY file (relative to the scene file).
    Mesh {
        /// The file.
        file: String,
        /// Placement.
        transform: Option<TransformDesc>,
    },
}

/// `interpolation = "trilinear" | "tricubic" | "bspline"`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InterpolationDesc {
    /// Trilinear between the 2 x 2 x 2 nearest voxel centres.
    #[default]
    Trilinear,
    /// The interpolating cubic B-spline over the 4 x 4 x 4 nearest.
    Tricubic,
    /// The approximating cubic B-spline of the voxel values (smoothing, no ringing).
    Bspline,
}

/// `detail = { amplitude = 0.5, size = 0.02, octaves = 4, seed = 0 }`: the density
/// times `max(0, 1 + amplitude n)`, `n` an fBm of Perlin noise in [-1, 1].
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetailDesc {
    /// Strength, in (0, 4].
    pub amplitude: f32,
    /// Feature size of the coarsest octave, scene units (> 0).
    pub size: f32,
    /// Octaves, 1 to 8. Default 4.
    #[serde(default = "four")]
    pub octaves: u32,
    /// Seed. Default 0.
    #[serde(default)]
    pub seed: u32,
}

fn four() -> u32 {
    4
}

fn albedo() -> Spectrum {
    Spectrum::Scalar(0.9)
}

/// `phase = { type = ..., ... }`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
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
    /// `"two_lobe_hg"`: w HG(g1) + (1 - w) HG(g2).
    TwoLobeHg {
        /// Asymmetry of the first lobe, in (-1, 1).
        g1: f32,
        /// Asymmetry of the second lobe, in (-1, 1).
        g2: f32,
        /// Weight of the first lobe, in [0, 1].
        w: f32,
    },
    /// `"mie"`: the approximate Mie function of Jendersie & d'Eon 2023 for water droplets.
    Mie {
        /// Droplet diameter in micrometres, in [5, 50].
        diameter: f32,
    },
    /// `"tabulated"`: p(cos theta) read from a text file of `cos_theta value` lines.
    Tabulated {
        /// The table file, relative to the scene file.
        file: String,
    },
}
voltrace_toml::impl_by_type!(PhaseDesc);

fn forward() -> f32 {
    0.8
}
