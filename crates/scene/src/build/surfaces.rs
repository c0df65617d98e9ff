//! `[[surface]]` tables into [`Surfaces`]: shapes (sphere, plane, box, OBJ mesh,
//! generated terrain), one material each, gathered into one BVH.

use super::transform::transform;
use crate::checks::{colour, finite, vec3};
use crate::desc::{MaterialDesc, SceneDesc, SurfaceDesc};
use crate::error::{SceneError, Source};
use glam::{Affine3A, Vec3};
use std::path::Path;
use voltrace_geometry::{GeometryBuilder, Material, TriangleMesh};
use voltrace_render::Surfaces;

/// Builds every `[[surface]]` of the scene.
pub(crate) fn surfaces(
    desc: &SceneDesc,
    src: &Source,
    base: &Path,
) -> Result<Surfaces, SceneError> {
    let mut builder = GeometryBuilder::default();
    let mut materials = Vec::with_capacity(desc.surfaces.len());
    for (i, s) in desc.surfaces.iter().enumerate() {
        let at = format!("surface[{i}]");
        materials.push(material(&s.material, src, &format!("{at}.material"))?);
        shape(s, src, &at, base, i as u32, &mut builder)?;
    }
    Ok(Surfaces {
        geometry: builder.build(),
        materials,
    })
}

fn material(m: &MaterialDesc, src: &Source, at: &str) -> Result<Material, SceneError> {
    let unit = |key: &str, v: Vec3| -> Result<Vec3, SceneError> {
        if v.cmple(Vec3::ONE).all() {
            Ok(v)
        } else {
            Err(src.error(key, format!("{v:?}: each channel must lie in [0, 1]")))
        }
    };
    let albedo_key = format!("{at}.albedo");
    let not_for = |key: &str, present: bool| -> Result<(), SceneError> {
        if present {
            Err(src.error(
                &format!("{at}.{key}"),
                format!("does not apply to material type \"{}\"", m.kind),
            ))
        } else {
            Ok(())
        }
    };
    match m.kind.as_str() {
        "diffuse" | "mirror" => {
            not_for("ior", m.ior.is_some())?;
            not_for("tint", m.tint.is_some())?;
            let default = if m.kind == "diffuse" { 0.8 } else { 1.0 };
            let a = match m.albedo {
                Some(a) => unit(&albedo_key, colour(src, &albedo_key, a)?)?,
                None => Vec3::splat(default),
            };
            Ok(if m.kind == "diffuse" {
                Material::Diffuse { albedo: a }
            } else {
                Material::Mirror { reflectance: a }
            })
        }
        "glass" => {
            not_for("albedo", m.albedo.is_some())?;
            let ior = m.ior.unwrap_or(1.5);
            if !(ior.is_finite() && (1.0..=4.0).contains(&ior)) {
                return Err(src.error(&format!("{at}.ior"), format!("{ior}: must lie in [1, 4]")));
            }
            let key = format!("{at}.tint");
            let tint = match m.tint {
                Some(t) => unit(&key, colour(src, &key, t)?)?,
                None => Vec3::ONE,
            };
            Ok(Material::Glass { ior, tint })
        }
        other => Err(src.error(
            &format!("{at}.type"),
            format!("\"{other}\": expected \"diffuse\", \"mirror\" or \"glass\""),
        )),
    }
}

fn shape(
    s: &SurfaceDesc,
    src: &Source,
    at: &str,
    base: &Path,
    surface: u32,
    b: &mut GeometryBuilder,
) -> Result<(), SceneError> {
    // Keys of other shape types are mistakes, not silently ignored.
    let used: &[&str] = match s.kind.as_str() {
        "sphere" => &["center", "radius"],
        "plane" => &["point", "normal"],
        "box" => &["min", "max"],
        "mesh" => &["file", "transform"],
        "terrain" => &[
            "size",
            "extent",
            "height",
            "roughness",
            "seed",
            "sea_level",
            "falloff",
            "base",
        ],
        other => {
            return Err(src.error(
                &format!("{at}.type"),
                format!(
                    "\"{other}\": expected \"sphere\", \"plane\", \"box\", \"mesh\" or \"terrain\""
                ),
            ))
        }
    };
    let present = [
        ("center", s.center.is_some()),
        ("radius", s.radius.is_some()),
        ("point", s.point.is_some()),
        ("normal", s.normal.is_some()),
        ("min", s.min.is_some()),
        ("max", s.max.is_some()),
        ("file", s.file.is_some()),
        ("transform", s.transform.is_some()),
        ("size", s.size.is_some()),
        ("extent", s.extent.is_some()),
        ("height", s.height.is_some()),
        ("roughness", s.roughness.is_some()),
        ("seed", s.seed.is_some()),
        ("sea_level", s.sea_level.is_some()),
        ("falloff", s.falloff.is_some()),
        ("base", s.base.is_some()),
    ];
    if let Some((key, _)) = present.iter().find(|(k, p)| *p && !used.contains(k)) {
        return Err(src.error(
            &format!("{at}.{key}"),
            format!("does not apply to surface type \"{}\"", s.kind),
        ));
    }
    let need = |v: Option<[f32; 3]>, key: &str| -> Result<Vec3, SceneError> {
        let v =
            v.ok_or_else(|| src.error(at, format!("surface type \"{}\" needs {key}", s.kind)))?;
        finite(src, &format!("{at}.{key}"), &v)?;
        Ok(vec3(v))
    };
    let invalid = |key: &str, e: voltrace_geometry::GeometryError| {
        src.error(&format!("{at}.{key}"), e.to_string())
    };
    match s.kind.as_str() {
        "sphere" => {
            let center = need(s.center, "center")?;
            let radius = s.radius.unwrap_or(1.0);
            b.sphere(center, radius, surface)
                .map_err(|e| invalid("radius", e))
        }
        "plane" => {
            let point = need(s.point, "point")?;
            let normal = need(s.normal, "normal")?;
            b.plane(point, normal, surface)
                .map_err(|e| invalid("normal", e))
        }
        "box" => {
            let (min, max) = (need(s.min, "min")?, need(s.max, "max")?);
            b.cuboid(min, max, surface).map_err(|e| invalid("max", e))
        }
        "mesh" => {
            let Some(file) = &s.file else {
                return Err(src.error(at, "surface type \"mesh\" needs file (an OBJ file)"));
            };
            let mesh = TriangleMesh::load_obj(&base.join(file))
                .map_err(|e| src.error(&format!("{at}.file"), e.to_string()))?;
            let place = s
                .transform
                .as_ref()
                .map(|t| transform(t, src, &format!("{at}.transform")))
                .transpose()?
                .unwrap_or(Affine3A::IDENTITY);
            b.mesh(&mesh, &place, surface)
                .map_err(|e| invalid("file", e))
        }
        _ => {
            let d = voltrace_gen::TerrainParams::default();
            let params = voltrace_gen::TerrainParams {
                size: s.size.unwrap_or(d.size),
                extent: s.extent.unwrap_or(d.extent),
                height: s.height.unwrap_or(d.height),
                roughness: s.roughness.unwrap_or(d.roughness),
                seed: s.seed.unwrap_or(d.seed),
                sea_level: s.sea_level.or(d.sea_level),
                falloff: s.falloff.or(d.falloff),
            };
            let heights = voltrace_gen::terrain(&params).map_err(|e| match e {
                voltrace_gen::GenError::Param { key, message } => {
                    src.error(&format!("{at}.{key}"), message)
                }
                other => src.error(at, other.to_string()),
            })?;
            let z0 = s.base.unwrap_or(0.0);
            finite(src, &format!("{at}.base"), &[z0])?;
            let n = params.size;
            let e = params.extent;
            let mesh = TriangleMesh::height_field(&heights, n, n, [e[0], e[1]], [e[2], e[3]])
                .map_err(|m| src.error(at, m))?;
            b.mesh(
                &mesh,
                &Affine3A::from_translation(Vec3::new(0.0, 0.0, z0)),
                surface,
            )
            .map_err(|e| invalid("size", e))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::tests::{desc_of, source, MINIMAL};

    fn surfaces_of(tables: &str) -> Result<Surfaces, String> {
        let text = format!("{MINIMAL}{tables}\n");
        surfaces(&desc_of(&text), &source(&text), Path::new(".")).map_err(|e| e.to_string())
    }

    #[test]
    fn shapes_and_materials_build() {
        let s = surfaces_of(
            "[[surface]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 2\n\
             [[surface]]\ntype = \"box\"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\nmaterial = { type = \"glass\", ior = 1.33 }\n\
             [[surface]]\ntype = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 0, 1]\nmaterial = { type = \"mirror\" }",
        )
        .unwrap();
        assert_eq!(
            s.materials,
            [
                Material::Diffuse {
                    albedo: Vec3::splat(0.8)
                },
                Material::Glass {
                    ior: 1.33,
                    tint: Vec3::ONE
                },
                Material::Mirror {
                    reflectance: Vec3::ONE
                },
            ]
        );
    }

    #[test]
    fn mistakes_name_their_key_and_line() {
        for (table, want) in [
            ("type = \"sphere\"", "s.toml:4: surface[0]: surface type \"sphere\" needs center"),
            ("type = \"sphere\"\ncenter = [0, 0, 0]\nmin = [0, 0, 0]", "s.toml:7: surface[0].min: does not apply to surface type \"sphere\""),
            ("type = \"cone\"", "s.toml:5: surface[0].type: \"cone\": expected"),
            ("type = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 0, 1]\nmaterial = { type = \"mirror\", albedo = 2 }", "s.toml:8: surface[0].material.albedo: "),
            ("type = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 0, 1]\nmaterial = { type = \"diffuse\", ior = 2 }", "s.toml:8: surface[0].material.ior: does not apply to material type \"diffuse\""),
            ("type = \"mesh\"", "s.toml:4: surface[0]: surface type \"mesh\" needs file"),
        ] {
            let e = surfaces_of(&format!("[[surface]]\n{table}")).err().unwrap();
            assert!(e.starts_with(want), "{table}:\n{e}\nshould start with\n{want}");
        }
    }
}
