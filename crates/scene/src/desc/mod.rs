//! The scene file as plain data (serde), one struct per TOML table, one file per part
//! of the scene (this file holds the whole and the shared value types). Every struct
//! rejects unknown keys. A table whose `type` key picks among shapes of table (a
//! density source) is an enum with one variant per type, read by
//! [`voltrace_toml::by_type()`], so each type's keys are its variant's fields and a key
//! of another type is an unknown key; named choices (solvers, limiters, tone curves,
//! layouts) are unit enums. `docs/SCENES.md` documents each key with units and
//! defaults.

mod camera;
mod density;
mod lights;
mod media;
mod render;
mod surfaces;

pub use camera::{CameraDesc, CameraType, KeyframeDesc, ShutterDesc};
pub use density::{DensityDesc, EnvelopeDesc, FileDensity, Layout, NoiseDesc, ParticleField};
pub use lights::LightDesc;
pub use media::{DetailDesc, InterpolationDesc, MediumDesc, PhaseDesc, SolidDesc};
pub use render::{FilterDesc, OutputDesc, RenderDesc, ToneCurve};
pub use surfaces::{
    DistributionDesc, MaterialDesc, SurfaceDesc, TerrainDesc, TextureDesc, TextureFilterDesc,
    WrapDesc,
};

use serde::Deserialize;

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

/// `[background]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BackgroundDesc {
    /// Constant radiance, RGB, of the rays that leave the scene.
    pub color: [f32; 3],
    /// Whether the background lights the scene, as a uniform sky (the default), or is
    /// only seen by camera rays (false).
    pub illuminates: bool,
}

impl Default for BackgroundDesc {
    fn default() -> Self {
        Self {
            color: [0.0; 3],
            illuminates: true,
        }
    }
}

/// A scalar or an RGB triple.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Spectrum {
    /// Grey.
    Scalar(f32),
    /// RGB.
    Rgb([f32; 3]),
}

impl<'de> Deserialize<'de> for Spectrum {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = Spectrum;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or three numbers [r, g, b]")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Spectrum, E> {
                Ok(Spectrum::Scalar(v as f32))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Spectrum, E> {
                Ok(Spectrum::Scalar(v as f32))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Spectrum, E> {
                Ok(Spectrum::Scalar(v as f32))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<Spectrum, A::Error> {
                let mut rgb = Vec::with_capacity(3);
                while let Some(v) = seq.next_element::<f32>()? {
                    rgb.push(v);
                }
                <[f32; 3]>::try_from(rgb.as_slice())
                    .map(Spectrum::Rgb)
                    .map_err(|_| {
                        serde::de::Error::custom(format!(
                            "{} values: expected a number or three numbers [r, g, b]",
                            rgb.len()
                        ))
                    })
            }
        }
        d.deserialize_any(Visitor)
    }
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

pub(crate) fn one() -> f32 {
    1.0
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn desc(text: &str) -> SceneDesc {
        crate::parse(text, Path::new("s.toml")).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn typed_tables_read_into_their_variants() {
        let d = desc(
            "[render]\np1_solver = \"sor\"\n[output]\ntonemap = \"clamp\"\n\
             [camera]\ntype = \"orthographic\"\nheight = 2\n\
             [[light]]\ntype = \"point\"\nposition = [1, 2, 3]\n\
             [[medium]]\nphase = { type = \"hg\" }\n\
             density = { type = \"particles\", file = \"p.toml\", field = \"temperature\" }\n\
             [[surface]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nmaterial = { type = \"glass\" }\n",
        );
        assert_eq!(d.render.p1_solver, voltrace_render::P1Solver::Sor);
        assert_eq!(d.output.tonemap, ToneCurve::Linear);
        assert_eq!(d.camera.kind, CameraType::Orthographic);
        assert_eq!(
            d.lights[0],
            LightDesc::Point {
                position: [1.0, 2.0, 3.0],
                intensity: 1.0,
                color: Spectrum::Scalar(1.0),
                temperature: None
            }
        );
        assert_eq!(d.media[0].phase, PhaseDesc::Hg { g: 0.8 });
        assert_eq!(
            d.media[0].density,
            DensityDesc::Particles {
                file: "p.toml".into(),
                frame: 0,
                field: ParticleField::Temperature,
                layout: Layout::Auto
            }
        );
        assert_eq!(
            d.surfaces[0].material(),
            &MaterialDesc::Glass {
                ior: None,
                tint: None,
                alpha: None,
                distribution: None
            }
        );
    }

    #[test]
    fn defaults_are_the_documented_ones() {
        let d = desc("[camera]\nposition = [0, -1, 0]\nlook_at = [0, 0, 0]\n[[medium]]\ndensity = { type = \"constant\" }\n");
        assert_eq!(d.render.integrator, "single_scatter");
        assert_eq!(d.render.p1_solver, voltrace_render::P1Solver::Multigrid);
        assert_eq!(d.render.p1_flux_limiter, voltrace_render::FluxLimiter::Sum);
        assert_eq!(
            d.render.light_grid_method,
            voltrace_render::LightGridMethod::Columns
        );
        assert_eq!(d.output.tonemap, ToneCurve::Agx);
        assert_eq!(d.camera.kind, CameraType::Perspective);
        let m = &d.media[0];
        assert_eq!(
            (m.kappa, m.albedo, m.phase.clone()),
            (1.0, Spectrum::Scalar(0.9), PhaseDesc::Isotropic)
        );
        assert_eq!(
            m.density,
            DensityDesc::Constant {
                value: 1.0,
                layout: Layout::Auto
            }
        );
    }
}
