//! `[[surface]]`: shapes and their materials.

use super::{one, Spectrum, TransformDesc};
use serde::Deserialize;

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
        /// Emitted radiance (an area light), outward.
        emission: Option<Spectrum>,
    },
    /// `"rectangle"`: the parallelogram center +- u +- v, facing u x v.
    Rectangle {
        /// Centre.
        center: [f32; 3],
        /// Half of one edge.
        u: [f32; 3],
        /// Half of the other edge.
        v: [f32; 3],
        /// The material.
        #[serde(default)]
        material: MaterialDesc,
        /// Emitted radiance (an area light), toward u x v.
        emission: Option<Spectrum>,
        /// Whether both sides emit. Default false.
        #[serde(default)]
        two_sided: bool,
    },
    /// `"disk"`: facing its normal (a 64-sided polygon).
    Disk {
        /// Centre.
        center: [f32; 3],
        /// Normal.
        normal: [f32; 3],
        /// Radius. Default 1.
        #[serde(default = "one")]
        radius: f32,
        /// The material.
        #[serde(default)]
        material: MaterialDesc,
        /// Emitted radiance (an area light), toward the normal.
        emission: Option<Spectrum>,
        /// Whether both sides emit. Default false.
        #[serde(default)]
        two_sided: bool,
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
        /// Emitted radiance (an area light), toward each triangle's winding normal.
        emission: Option<Spectrum>,
        /// Whether both sides emit. Default false.
        #[serde(default)]
        two_sided: bool,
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
            | Self::Rectangle { material, .. }
            | Self::Disk { material, .. }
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
    /// `"thin_glass"`: a pane of dielectric with no thickness (undeflected
    /// transmission, both faces' reflections summed).
    ThinGlass {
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
