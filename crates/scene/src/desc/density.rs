//! `density = { type = ..., ... }`: density sources, one variant per `type`.

use super::one;
use serde::Deserialize;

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
