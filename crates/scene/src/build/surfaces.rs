//! `[[surface]]` tables into [`Surfaces`]: shapes (sphere, plane, box, OBJ mesh,
//! generated terrain), one material each, gathered into one BVH.

use super::transform::transform;
use crate::checks::{colour, finite, vec3};
use crate::desc::{MaterialDesc, SceneDesc, Spectrum, SurfaceDesc};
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
        materials.push(material(s.material(), src, &format!("{at}.material"))?);
        shape(s, src, &at, base, i as u32, &mut builder)?;
    }
    Ok(Surfaces {
        geometry: builder.build(),
        materials,
    })
}

/// The material `m` at `at` (`surface[0].material`).
fn material(m: &MaterialDesc, src: &Source, at: &str) -> Result<Material, SceneError> {
    // A colour in [0, 1] at `key`, else `default`
    let unit = |key: &str, c: Option<Spectrum>, default: f32| -> Result<Vec3, SceneError> {
        let key = format!("{at}.{key}");
        let Some(c) = c else {
            return Ok(Vec3::splat(default));
        };
        let v = colour(src, &key, c)?;
        if v.cmple(Vec3::ONE).all() {
            Ok(v)
        } else {
            Err(src.error(&key, format!("{v:?}: each channel must lie in [0, 1]")))
        }
    };
    match *m {
        MaterialDesc::Diffuse { albedo } => Ok(Material::Diffuse {
            albedo: unit("albedo", albedo, 0.8)?,
        }),
        MaterialDesc::Mirror { albedo } => Ok(Material::Mirror {
            reflectance: unit("albedo", albedo, 1.0)?,
        }),
        MaterialDesc::Glass { ior, tint } => {
            let ior = ior.unwrap_or(1.5);
            if !(ior.is_finite() && (1.0..=4.0).contains(&ior)) {
                return Err(src.error(&format!("{at}.ior"), format!("{ior}: must lie in [1, 4]")));
            }
            Ok(Material::Glass {
                ior,
                tint: unit("tint", tint, 1.0)?,
            })
        }
    }
}

/// Adds the shape of surface `s` (number `surface`, at `at`) to `b`.
fn shape(
    s: &SurfaceDesc,
    src: &Source,
    at: &str,
    base: &Path,
    surface: u32,
    b: &mut GeometryBuilder,
) -> Result<(), SceneError> {
    let point = |v: [f32; 3], key: &str| -> Result<Vec3, SceneError> {
        finite(src, &format!("{at}.{key}"), &v)?;
        Ok(vec3(v))
    };
    let invalid = |key: &str, e: voltrace_geometry::GeometryError| {
        src.error(&format!("{at}.{key}"), e.to_string())
    };
    match s {
        SurfaceDesc::Sphere { center, radius, .. } => {
            let center = point(*center, "center")?;
            b.sphere(center, *radius, surface)
                .map_err(|e| invalid("radius", e))
        }
        SurfaceDesc::Plane {
            point: p, normal, ..
        } => {
            let p = point(*p, "point")?;
            let normal = point(*normal, "normal")?;
            b.plane(p, normal, surface)
                .map_err(|e| invalid("normal", e))
        }
        SurfaceDesc::Box { min, max, .. } => {
            let (min, max) = (point(*min, "min")?, point(*max, "max")?);
            b.cuboid(min, max, surface).map_err(|e| invalid("max", e))
        }
        SurfaceDesc::Mesh {
            file, transform: t, ..
        } => {
            let mesh = TriangleMesh::load_obj(&base.join(file))
                .map_err(|e| src.error(&format!("{at}.file"), e.to_string()))?;
            let place = t
                .as_ref()
                .map(|t| transform(t, src, &format!("{at}.transform")))
                .transpose()?
                .unwrap_or(Affine3A::IDENTITY);
            b.mesh(&mesh, &place, surface)
                .map_err(|e| invalid("file", e))
        }
        SurfaceDesc::Terrain(t) => {
            let d = voltrace_gen::TerrainParams::default();
            let params = voltrace_gen::TerrainParams {
                size: t.size.unwrap_or(d.size),
                extent: t.extent.unwrap_or(d.extent),
                height: t.height.unwrap_or(d.height),
                roughness: t.roughness.unwrap_or(d.roughness),
                seed: t.seed.unwrap_or(d.seed),
                sea_level: t.sea_level.or(d.sea_level),
                falloff: t.falloff.or(d.falloff),
            };
            let heights = voltrace_gen::terrain(&params).map_err(|e| match e {
                voltrace_gen::GenError::Param { key, message } => {
                    src.error(&format!("{at}.{key}"), message)
                }
                other => src.error(at, other.to_string()),
            })?;
            let z0 = t.base.unwrap_or(0.0);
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
            ("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = -1", "s.toml:7: surface[0].radius: "),
            ("type = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 0, 1]\nmaterial = { type = \"mirror\", albedo = 2 }", "s.toml:8: surface[0].material.albedo: Vec3(2.0, 2.0, 2.0): each channel must lie in [0, 1]"),
            ("type = \"box\"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\nmaterial = { type = \"glass\", ior = 0.5 }", "s.toml:8: surface[0].material.ior: 0.5: must lie in [1, 4]"),
            ("type = \"mesh\"\nfile = \"none.obj\"", "s.toml:6: surface[0].file: "),
            ("type = \"terrain\"\nroughness = 1.5", "s.toml:6: surface[0].roughness: "),
        ] {
            let e = surfaces_of(&format!("[[surface]]\n{table}")).err().unwrap();
            assert!(e.starts_with(want), "{table}:\n{e}\nshould start with\n{want}");
        }
    }

    #[test]
    fn wrong_keys_are_parse_errors_at_their_line() {
        for (table, want) in [
            ("type = \"sphere\"", "s.toml:4: surface[0]: missing field `center`"),
            ("type = \"sphere\"\ncenter = [0, 0, 0]\nmin = [0, 0, 0]", "s.toml:7: surface[0].min: unknown field `min`, expected one of `center`, `radius`, `material`"),
            ("type = \"cone\"", "s.toml:5: surface[0].type: unknown variant `cone`, expected one of `sphere`, `plane`, `box`, `mesh`, `terrain`"),
            ("type = \"box\"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\nmaterial = { type = \"diffuse\", ior = 2 }", "s.toml:8: surface[0].material.ior: unknown field `ior`, expected `albedo`"),
            ("type = \"mesh\"", "s.toml:4: surface[0]: missing field `file`"),
        ] {
            let text = format!("{MINIMAL}[[surface]]\n{table}\n");
            let e = crate::parse(&text, "s.toml".as_ref()).unwrap_err().to_string();
            assert_eq!(e, want, "{table}");
        }
    }
}
