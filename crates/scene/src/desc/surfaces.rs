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
    /// `"mesh"`: the triangles of an OBJ or PLY file.
    Mesh {
        /// OBJ or PLY file (by its extension, `.obj` or `.ply`), relative to the scene
        /// file.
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
        /// `smooth_normals = true`: shade by smooth vertex normals computed from the
        /// placed positions as Mitsuba 3 computes them where a mesh file has no
        /// normals (each vertex averages its triangles' normals weighted by their
        /// angles there), the file's normals ignored. Default false: the file's
        /// normals where it has them, flat shading where it has none.
        #[serde(default)]
        smooth_normals: bool,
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
        /// An albedo that varies over the surface, instead of `albedo` (spheres,
        /// rectangles and meshes, which have surface coordinates).
        texture: Option<TextureDesc>,
        /// Black seen from behind its shading normal, as Mitsuba's BSDFs are unless
        /// wrapped in `twosided`. Default false: both sides shade alike.
        #[serde(default)]
        one_sided: bool,
    },
    /// `"mirror"`.
    Mirror {
        /// Reflectance in [0, 1]. Default 1.
        albedo: Option<Spectrum>,
        /// A reflectance that varies over the surface, instead of `albedo`.
        texture: Option<TextureDesc>,
        /// Black seen from behind its shading normal, as Mitsuba's BSDFs are unless
        /// wrapped in `twosided`. Default false: both sides shade alike.
        #[serde(default)]
        one_sided: bool,
    },
    /// `"conductor"`: a metal's Fresnel reflectance from its complex index of
    /// refraction, smooth or rough.
    Conductor {
        /// A named conductor (`"Au"`, `"Cu"`, `"Ag"`, `"Al"`, ...: the list of
        /// `voltrace_geometry::CONDUCTORS`), instead of `eta` and `k`. Default `"Cu"`
        /// when neither is given.
        name: Option<String>,
        /// Real part of the index per channel, >= 0.
        eta: Option<Spectrum>,
        /// Extinction coefficient per channel, >= 0.
        k: Option<Spectrum>,
        /// A tint of the reflection in [0, 1]. Default 1.
        albedo: Option<Spectrum>,
        /// A tint that varies over the surface, instead of `albedo`.
        texture: Option<TextureDesc>,
        /// Microfacet roughness alpha; absent: a smooth mirror-like surface.
        alpha: Option<f32>,
        /// The microfacet distribution. Default `"ggx"`.
        distribution: Option<DistributionDesc>,
        /// Black seen from behind its shading normal, as Mitsuba's BSDFs are unless
        /// wrapped in `twosided`. Default false: both sides shade alike.
        #[serde(default)]
        one_sided: bool,
    },
    /// `"glass"`: a dielectric interface, smooth or rough.
    Glass {
        /// Index of refraction in [1, 4]. Default 1.5.
        ior: Option<f32>,
        /// Transmission colour in [0, 1]. Default 1.
        tint: Option<Spectrum>,
        /// Microfacet roughness alpha; absent: smooth.
        alpha: Option<f32>,
        /// The microfacet distribution. Default `"ggx"`.
        distribution: Option<DistributionDesc>,
    },
    /// `"thin_glass"`: a pane of dielectric with no thickness (undeflected
    /// transmission, both faces' reflections summed).
    ThinGlass {
        /// Index of refraction in [1, 4]. Default 1.5.
        ior: Option<f32>,
        /// Transmission colour in [0, 1]. Default 1.
        tint: Option<Spectrum>,
    },
    /// `"plastic"`: a diffuse base under a dielectric coating, smooth or rough.
    Plastic {
        /// The base's albedo in [0, 1]. Default 0.5.
        albedo: Option<Spectrum>,
        /// A base albedo that varies over the surface, instead of `albedo`.
        texture: Option<TextureDesc>,
        /// A tint of the coating's reflection in [0, 1]. Default 1.
        specular: Option<Spectrum>,
        /// The coating's index of refraction in (1, 4]. Default 1.49 (polypropylene).
        ior: Option<f32>,
        /// Microfacet roughness alpha of the coating; absent: smooth.
        alpha: Option<f32>,
        /// The microfacet distribution. Default `"ggx"`.
        distribution: Option<DistributionDesc>,
        /// Whether the bounces under the coating deepen the colour. Default false.
        nonlinear: Option<bool>,
        /// Black seen from behind its shading normal, as Mitsuba's BSDFs are unless
        /// wrapped in `twosided`. Default false: both sides shade alike.
        #[serde(default)]
        one_sided: bool,
    },
}

/// `texture = { type = ..., ... }`: a colour over a surface, by its (u, v).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(remote = "Self", rename_all = "snake_case", deny_unknown_fields)]
pub enum TextureDesc {
    /// `"checkerboard"`: `color0` where the fractional parts of u and v lie on the same
    /// side of 1/2, `color1` elsewhere (Mitsuba's).
    Checkerboard {
        /// In [0, 1]. Default 0.4.
        color0: Option<Spectrum>,
        /// In [0, 1]. Default 0.2.
        color1: Option<Spectrum>,
        /// Surface (u, v) to texture coordinates: two rows `[a, b, c]`, `[d, e, f]`
        /// (u' = a u + b v + c, v' = d u + e v + f). Default the identity.
        to_uv: Option<[[f32; 3]; 2]>,
    },
    /// `"bitmap"`: an image (PNG, 8 or 16 bits, sRGB-decoded unless `raw`; EXR or
    /// .hdr, linear), row 0 at v = 0 (the image's top).
    Bitmap {
        /// The image, relative to the scene file.
        file: String,
        /// `"bilinear"` (default) or `"nearest"`.
        filter: Option<TextureFilterDesc>,
        /// `"repeat"` (default), `"mirror"` or `"clamp"`.
        wrap: Option<WrapDesc>,
        /// Take a PNG's values as they are stored (no sRGB decoding). Default false.
        raw: Option<bool>,
        /// As the checkerboard's.
        to_uv: Option<[[f32; 3]; 2]>,
    },
}
voltrace_toml::impl_by_type!(TextureDesc);

/// `filter = "bilinear" | "nearest"`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TextureFilterDesc {
    /// The mix of the four nearest texel centres.
    Bilinear,
    /// The texel the point falls in.
    Nearest,
}

/// `wrap = "repeat" | "mirror" | "clamp"`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WrapDesc {
    /// Tiled.
    Repeat,
    /// Tiled, every other tile mirrored.
    Mirror,
    /// The edge texels extended.
    Clamp,
}

/// `distribution = "ggx" | "beckmann"`: a rough material's microfacet normals.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DistributionDesc {
    /// Beckmann (Mitsuba's default).
    Beckmann,
    /// GGX / Trowbridge-Reitz (pbrt-v4's), longer-tailed highlights.
    Ggx,
}

voltrace_toml::impl_by_type!(MaterialDesc);

impl MaterialDesc {
    /// The texture of an opaque material's colour (a diffuse or plastic base's albedo,
    /// a mirror's or conductor's tint), and the colour it replaces.
    pub fn texture(&self) -> Option<(&TextureDesc, &Option<Spectrum>)> {
        match self {
            Self::Diffuse {
                texture, albedo, ..
            }
            | Self::Mirror {
                texture, albedo, ..
            }
            | Self::Conductor {
                texture, albedo, ..
            }
            | Self::Plastic {
                texture, albedo, ..
            } => texture.as_ref().map(|t| (t, albedo)),
            Self::Glass { .. } | Self::ThinGlass { .. } => None,
        }
    }

    /// Whether it is black seen from behind (`one_sided` of an opaque material).
    pub fn one_sided(&self) -> bool {
        match self {
            Self::Diffuse { one_sided, .. }
            | Self::Mirror { one_sided, .. }
            | Self::Conductor { one_sided, .. }
            | Self::Plastic { one_sided, .. } => *one_sided,
            Self::Glass { .. } | Self::ThinGlass { .. } => false,
        }
    }

    /// The same material, one-sided or not (opaque materials; glass is unchanged).
    pub fn with_one_sided(mut self, value: bool) -> Self {
        match &mut self {
            Self::Diffuse { one_sided, .. }
            | Self::Mirror { one_sided, .. }
            | Self::Conductor { one_sided, .. }
            | Self::Plastic { one_sided, .. } => *one_sided = value,
            Self::Glass { .. } | Self::ThinGlass { .. } => {}
        }
        self
    }
}

impl Default for MaterialDesc {
    fn default() -> Self {
        Self::Diffuse {
            albedo: None,
            texture: None,
            one_sided: false,
        }
    }
}
