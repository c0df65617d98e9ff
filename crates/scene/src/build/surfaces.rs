//! `[[surface]]` tables into [`Surfaces`]: shapes (sphere, plane, box, OBJ mesh,
//! generated terrain), one material each, gathered into one BVH.

use super::textures::{texture, BitmapCache};
use super::transform::transform;
use crate::checks::{colour, finite, vec3};
use crate::desc::{DistributionDesc, MaterialDesc, SceneDesc, Spectrum, SurfaceDesc};
use crate::error::{SceneError, Source};
use glam::{Affine3A, Vec2, Vec3};
use std::path::Path;
use std::sync::Arc;
use voltrace_geometry::{
    named_conductor, GeometryBuilder, Material, Microfacet, MicrofacetKind, Plastic, TriangleMesh,
    CONDUCTORS,
};
use voltrace_media::{AreaLight, Light};
use voltrace_render::Surfaces;

/// The peak memory of a terrain surface per height sample: heights, mesh and BVH
/// (measured: 1.97 GB for a render of 2049 x 2049 samples, 470 bytes each).
const TERRAIN_MESH_BYTES_PER_SAMPLE: u64 = 480;

/// Builds every `[[surface]]` of the scene.
/// Builds every `[[surface]]` of the scene, and the area lights of those that emit.
pub(crate) fn surfaces(
    desc: &SceneDesc,
    src: &Source,
    base: &Path,
) -> Result<(Surfaces, Vec<Light>), SceneError> {
    let mut builder = GeometryBuilder::default();
    let mut materials = Vec::with_capacity(desc.surfaces.len());
    let mut textures = Vec::with_capacity(desc.surfaces.len());
    let mut one_sided = Vec::with_capacity(desc.surfaces.len());
    let mut bitmaps = BitmapCache::default();
    let mut lights = Vec::new();
    for (i, s) in desc.surfaces.iter().enumerate() {
        let at = format!("surface[{i}]");
        materials.push(material(s.material(), src, &format!("{at}.material"))?);
        one_sided.push(s.material().one_sided());
        textures.push(match s.material().texture() {
            Some((t, albedo)) => {
                let key = format!("{at}.material.texture");
                if albedo.is_some() {
                    return Err(src.error(&key, "give either an albedo or a texture, not both"));
                }
                if !matches!(
                    s,
                    SurfaceDesc::Sphere { .. } | SurfaceDesc::Rectangle { .. } | SurfaceDesc::Mesh { .. }
                ) {
                    return Err(src.error(
                        &key,
                        "a texture needs surface coordinates: spheres, rectangles and meshes have them",
                    ));
                }
                Some(texture(t, src, &key, base, &mut bitmaps)?)
            }
            None => None,
        });
        let triangles = shape(s, src, &at, base, i as u32, &mut builder)?;
        if let Some(light) = area_light(s, src, &at, i as u32, triangles)? {
            lights.push(Light::Area(Arc::new(light)));
        }
    }
    Ok((
        Surfaces {
            geometry: builder.build(),
            materials,
            textures,
            one_sided,
        },
        lights,
    ))
}

/// The area light of surface `s` if it emits; `triangles` are its shape's (none for a
/// sphere).
fn area_light(
    s: &SurfaceDesc,
    src: &Source,
    at: &str,
    surface: u32,
    triangles: Vec<[Vec3; 3]>,
) -> Result<Option<AreaLight>, SceneError> {
    let (emission, two_sided) = match *s {
        SurfaceDesc::Sphere { emission, .. } => (emission, false),
        SurfaceDesc::Rectangle {
            emission,
            two_sided,
            ..
        }
        | SurfaceDesc::Disk {
            emission,
            two_sided,
            ..
        }
        | SurfaceDesc::Mesh {
            emission,
            two_sided,
            ..
        } => (emission, two_sided),
        _ => (None, false),
    };
    let Some(emission) = emission else {
        return Ok(None);
    };
    let radiance = colour(src, &format!("{at}.emission"), emission)?;
    if radiance == Vec3::ZERO {
        return Ok(None);
    }
    if let SurfaceDesc::Sphere { center, radius, .. } = *s {
        return Ok(Some(AreaLight::sphere(
            vec3(center),
            radius,
            radiance,
            surface,
        )));
    }
    AreaLight::triangles(triangles, radiance, two_sided, surface)
        .map(Some)
        .ok_or_else(|| {
            src.error(
                &format!("{at}.emission"),
                "the surface has no area to emit from",
            )
        })
}

/// Sides of the polygon that stands for a disk.
const DISK_SIDES: usize = 64;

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
    // An index of refraction in `range` at `key`, else `default`
    let ior = |v: Option<f32>, default: f32, above_one: bool| -> Result<f32, SceneError> {
        let ior = v.unwrap_or(default);
        let ok = ior.is_finite() && ior <= 4.0 && if above_one { ior > 1.0 } else { ior >= 1.0 };
        if ok {
            Ok(ior)
        } else {
            let range = if above_one { "(1, 4]" } else { "[1, 4]" };
            Err(src.error(&format!("{at}.ior"), format!("{ior}: must lie in {range}")))
        }
    };
    // The microfacet distribution of `alpha`, if any
    let rough = |alpha: Option<f32>,
                 d: Option<DistributionDesc>|
     -> Result<Option<Microfacet>, SceneError> {
        let kind = match d.unwrap_or(DistributionDesc::Ggx) {
            DistributionDesc::Beckmann => MicrofacetKind::Beckmann,
            DistributionDesc::Ggx => MicrofacetKind::Ggx,
        };
        alpha
            .map(|a| Microfacet::new(kind, a))
            .transpose()
            .map_err(|e| src.error(&format!("{at}.alpha"), e))
    };
    match m {
        MaterialDesc::Diffuse { albedo, .. } => Ok(Material::Diffuse {
            albedo: unit("albedo", *albedo, 0.8)?,
        }),
        MaterialDesc::Mirror { albedo, .. } => Ok(Material::Mirror {
            reflectance: unit("albedo", *albedo, 1.0)?,
        }),
        MaterialDesc::Glass {
            ior: i,
            tint,
            alpha,
            distribution,
        } => {
            let (ior, tint) = (ior(*i, 1.5, false)?, unit("tint", *tint, 1.0)?);
            Ok(match rough(*alpha, *distribution)? {
                None => Material::Glass { ior, tint },
                Some(microfacet) => Material::RoughGlass {
                    ior,
                    tint,
                    microfacet,
                },
            })
        }
        MaterialDesc::ThinGlass { ior: i, tint } => Ok(Material::ThinGlass {
            ior: ior(*i, 1.5, false)?,
            tint: unit("tint", *tint, 1.0)?,
        }),
        MaterialDesc::Conductor {
            name,
            eta,
            k,
            albedo,
            alpha,
            distribution,
            ..
        } => {
            let (eta, k) = match (name, eta, k) {
                (Some(name), None, None) => named_conductor(name).ok_or_else(|| {
                    let names: Vec<&str> = CONDUCTORS.iter().map(|c| c.0).collect();
                    src.error(
                        &format!("{at}.name"),
                        format!(
                            "\"{name}\" is not a named conductor (one of {})",
                            names.join(", ")
                        ),
                    )
                })?,
                (None, None, None) => named_conductor("Cu").expect("copper is in the table"),
                (None, Some(eta), Some(k)) => (
                    colour(src, &format!("{at}.eta"), *eta)?,
                    colour(src, &format!("{at}.k"), *k)?,
                ),
                _ => {
                    return Err(
                        src.error(at, "give either a conductor's `name` or both `eta` and `k`")
                    )
                }
            };
            let specular = unit("albedo", *albedo, 1.0)?;
            Ok(match rough(*alpha, *distribution)? {
                None => Material::Conductor { eta, k, specular },
                Some(microfacet) => Material::RoughConductor {
                    eta,
                    k,
                    specular,
                    microfacet,
                },
            })
        }
        MaterialDesc::Plastic {
            albedo,
            specular,
            ior: i,
            alpha,
            distribution,
            nonlinear,
            ..
        } => Ok(Material::Plastic(Plastic::new(
            unit("albedo", *albedo, 0.5)?,
            unit("specular", *specular, 1.0)?,
            ior(*i, 1.49, true)?,
            rough(*alpha, *distribution)?,
            nonlinear.unwrap_or(false),
        ))),
    }
}

/// Adds the shape of surface `s` (number `surface`, at `at`) to `b`; returns the
/// triangles of a rectangle, disk or mesh that emits (for its area light).
fn shape(
    s: &SurfaceDesc,
    src: &Source,
    at: &str,
    base: &Path,
    surface: u32,
    b: &mut GeometryBuilder,
) -> Result<Vec<[Vec3; 3]>, SceneError> {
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
                .map_err(|e| invalid("radius", e))?;
            Ok(Vec::new())
        }
        SurfaceDesc::Rectangle { center, u, v, .. } => {
            let (c, u, v) = (point(*center, "center")?, point(*u, "u")?, point(*v, "v")?);
            if u.cross(v).length_squared() == 0.0 {
                return Err(src.error(
                    &format!("{at}.v"),
                    "u and v must span a rectangle (non-zero, not parallel)",
                ));
            }
            let corners = [c - u - v, c + u - v, c + u + v, c - u + v];
            let triangles = vec![
                [corners[0], corners[1], corners[2]],
                [corners[0], corners[2], corners[3]],
            ];
            // (u, v) from the corner c - u - v along u and v, as Mitsuba's rectangle.
            let uv = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
            let mesh = TriangleMesh {
                positions: corners.to_vec(),
                normals: Vec::new(),
                texcoords: uv.to_vec(),
                indices: vec![0, 1, 2, 0, 2, 3],
            };
            b.mesh(&mesh, &Affine3A::IDENTITY, surface)
                .map_err(|e| invalid("u", e))?;
            Ok(triangles)
        }
        SurfaceDesc::Disk {
            center,
            normal,
            radius,
            ..
        } => {
            let c = point(*center, "center")?;
            let n = point(*normal, "normal")?.normalize_or_zero();
            if n == Vec3::ZERO {
                return Err(src.error(&format!("{at}.normal"), "must not be zero"));
            }
            if !(radius.is_finite() && *radius > 0.0) {
                return Err(src.error(&format!("{at}.radius"), format!("{radius}: must be > 0")));
            }
            let (e1, e2) = n.any_orthonormal_pair();
            let rim = |k: usize| {
                let a = 2.0 * std::f32::consts::PI * k as f32 / DISK_SIDES as f32;
                c + (e1 * a.cos() + e2 * a.sin()) * *radius
            };
            let triangles: Vec<[Vec3; 3]> =
                (0..DISK_SIDES).map(|k| [c, rim(k), rim(k + 1)]).collect();
            add_triangles(b, &triangles, surface).map_err(|e| invalid("radius", e))?;
            Ok(triangles)
        }
        SurfaceDesc::Plane {
            point: p, normal, ..
        } => {
            let p = point(*p, "point")?;
            let normal = point(*normal, "normal")?;
            b.plane(p, normal, surface)
                .map_err(|e| invalid("normal", e))?;
            Ok(Vec::new())
        }
        SurfaceDesc::Box { min, max, .. } => {
            let (min, max) = (point(*min, "min")?, point(*max, "max")?);
            b.cuboid(min, max, surface).map_err(|e| invalid("max", e))?;
            Ok(Vec::new())
        }
        SurfaceDesc::Mesh {
            file,
            transform: t,
            emission,
            smooth_normals,
            ..
        } => {
            let mut mesh = TriangleMesh::load_mesh(&base.join(file))
                .map_err(|e| src.error(&format!("{at}.file"), e.to_string()))?;
            let mut place = t
                .as_ref()
                .map(|t| transform(t, src, &format!("{at}.transform")))
                .transpose()?
                .unwrap_or(Affine3A::IDENTITY);
            if *smooth_normals {
                // Mitsuba computes them on the placed positions (a non-uniform scale
                // changes the angles that weight them): place the mesh first.
                for p in &mut mesh.positions {
                    *p = place.transform_point3(*p);
                }
                place = Affine3A::IDENTITY;
                mesh.compute_smooth_normals();
            }
            b.mesh(&mesh, &place, surface)
                .map_err(|e| invalid("file", e))?;
            if emission.is_none() {
                return Ok(Vec::new());
            }
            Ok(mesh
                .indices
                .chunks_exact(3)
                .map(|t| [0, 1, 2].map(|k| place.transform_point3(mesh.positions[t[k] as usize])))
                .collect())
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
            let samples = (params.size * params.size) as u64;
            voltrace_core::limits::check_memory(
                || {
                    format!(
                        "a terrain of {0} x {0} samples with its mesh and BVH at \
                         {TERRAIN_MESH_BYTES_PER_SAMPLE} bytes a sample",
                        params.size
                    )
                },
                voltrace_core::limits::bytes_of(samples, TERRAIN_MESH_BYTES_PER_SAMPLE),
            )
            .map_err(|e| src.error(&format!("{at}.size"), e.to_string()))?;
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
            .map_err(|e| invalid("size", e))?;
            Ok(Vec::new())
        }
    }
}

/// Adds flat triangles to `b` as a mesh of surface `surface`.
fn add_triangles(
    b: &mut GeometryBuilder,
    triangles: &[[Vec3; 3]],
    surface: u32,
) -> Result<(), voltrace_geometry::GeometryError> {
    let mesh = TriangleMesh {
        texcoords: Vec::new(),
        positions: triangles.iter().flatten().copied().collect(),
        normals: Vec::new(),
        indices: (0..3 * triangles.len() as u32).collect(),
    };
    b.mesh(&mesh, &Affine3A::IDENTITY, surface)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::tests::{desc_of, source, MINIMAL};

    fn surfaces_of(tables: &str) -> Result<Surfaces, String> {
        lit_surfaces_of(tables).map(|(s, _)| s)
    }

    fn lit_surfaces_of(tables: &str) -> Result<(Surfaces, Vec<Light>), String> {
        let text = format!("{MINIMAL}{tables}\n");
        surfaces(&desc_of(&text), &source(&text), Path::new(".")).map_err(|e| e.to_string())
    }

    #[test]
    fn emissive_surfaces_are_area_lights() {
        let (s, lights) = lit_surfaces_of(
            "[[surface]]\ntype = \"rectangle\"\ncenter = [0, 0, 2]\nu = [0.5, 0, 0]\nv = [0, 0.25, 0]\nemission = 4\n\
             [[surface]]\ntype = \"sphere\"\ncenter = [1, 0, 0]\nradius = 0.1\nemission = [1, 2, 3]\n\
             [[surface]]\ntype = \"disk\"\ncenter = [0, 0, 0]\nnormal = [0, 0, -1]\nradius = 0.5\nemission = 1\ntwo_sided = true\n\
             [[surface]]\ntype = \"sphere\"\ncenter = [3, 0, 0]",
        )
        .unwrap();
        assert_eq!((s.materials.len(), lights.len()), (4, 3));
        let area = |i: usize| match &lights[i] {
            Light::Area(a) => a.clone(),
            other => panic!("{other:?}"),
        };
        assert!((area(0).area() - 0.5).abs() < 1e-6 && area(0).radiance == Vec3::splat(4.0));
        assert_eq!(
            (area(1).surface, area(1).radiance),
            (1, Vec3::new(1.0, 2.0, 3.0))
        );
        // The 64-gon's area, a little under pi r^2.
        let polygon = 32.0 * (2.0 * std::f32::consts::PI / 64.0).sin() * 0.25;
        assert!((area(2).area() - polygon).abs() < 1e-5 && area(2).two_sided);
        // The rectangle faces u x v = +z: a ray down onto it meets surface 0.
        let hit = s
            .geometry
            .intersect(
                &voltrace_core::Ray::new(Vec3::new(0.1, 0.1, 3.0), Vec3::NEG_Z),
                10.0,
            )
            .unwrap();
        assert_eq!(hit.surface, 0);
        assert!((hit.n - Vec3::Z).length() < 1e-6);
    }

    #[test]
    fn bad_emission_names_its_key() {
        let e =
            lit_surfaces_of("[[surface]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nemission = -1")
                .unwrap_err();
        assert!(e.starts_with("s.toml:7: surface[0].emission: "), "{e}");
        let e = lit_surfaces_of("[[surface]]\ntype = \"rectangle\"\ncenter = [0, 0, 0]\nu = [1, 0, 0]\nv = [2, 0, 0]\nemission = 1").unwrap_err();
        assert_eq!(
            e,
            "s.toml:8: surface[0].v: u and v must span a rectangle (non-zero, not parallel)"
        );
        let text = format!("{MINIMAL}[[surface]]\ntype = \"box\"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\nemission = 1\n");
        let e = crate::parse(&text, "s.toml".as_ref())
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("s.toml:8: surface[0].emission: unknown field `emission`"),
            "{e}"
        );
        let e = lit_surfaces_of(
            "[[surface]]\ntype = \"disk\"\ncenter = [0, 0, 0]\nnormal = [0, 0, 1]\nradius = 0",
        )
        .unwrap_err();
        assert!(
            e.starts_with("s.toml:8: surface[0].radius: 0: must be > 0"),
            "{e}"
        );
    }

    #[test]
    fn thin_glass_builds_and_checks_its_index() {
        let s = surfaces_of(
            "[[surface]]\ntype = \"rectangle\"\ncenter = [0, 0, 0]\nu = [1, 0, 0]\nv = [0, 1, 0]\n\
             material = { type = \"thin_glass\", ior = 1.33, tint = [1, 0.9, 0.8] }",
        )
        .unwrap();
        assert_eq!(
            s.materials,
            [Material::ThinGlass {
                ior: 1.33,
                tint: Vec3::new(1.0, 0.9, 0.8)
            }]
        );
        let e = surfaces_of(
            "[[surface]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nmaterial = { type = \"thin_glass\", ior = 0.5 }",
        )
        .unwrap_err();
        assert!(
            e.contains("surface[0].material.ior: 0.5: must lie in [1, 4]"),
            "{e}"
        );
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
    fn conductors_plastics_and_rough_glass_build_and_check_their_keys() {
        let sphere = |m: &str| {
            format!("[[surface]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nmaterial = {m}\n")
        };
        let s = surfaces_of(&[
            sphere("{ type = \"conductor\", name = \"Au\" }"),
            sphere("{ type = \"conductor\", eta = [0.2, 0.9, 1.1], k = 3, alpha = 0.2, distribution = \"beckmann\" }"),
            sphere("{ type = \"plastic\", albedo = [0.1, 0.2, 0.3], alpha = 0.1 }"),
            sphere("{ type = \"glass\", ior = 1.33, alpha = 0.3 }"),
            sphere("{ type = \"conductor\" }"),
        ]
        .concat())
        .unwrap();
        let (au_eta, au_k) = voltrace_geometry::named_conductor("Au").unwrap();
        assert_eq!(
            s.materials[0],
            Material::Conductor {
                eta: au_eta,
                k: au_k,
                specular: Vec3::ONE
            }
        );
        let Material::RoughConductor {
            eta, k, microfacet, ..
        } = s.materials[1]
        else {
            panic!("{:?}", s.materials[1]);
        };
        assert_eq!((eta, k), (Vec3::new(0.2, 0.9, 1.1), Vec3::splat(3.0)));
        assert_eq!(
            (microfacet.kind, microfacet.alpha),
            (MicrofacetKind::Beckmann, 0.2)
        );
        let Material::Plastic(p) = s.materials[2] else {
            panic!("{:?}", s.materials[2]);
        };
        assert_eq!(
            (p.ior, p.microfacet.map(|m| m.kind)),
            (1.49, Some(MicrofacetKind::Ggx))
        );
        assert!(matches!(s.materials[3], Material::RoughGlass { ior, .. } if ior == 1.33));
        // Copper when nothing names the metal.
        let (cu_eta, _) = voltrace_geometry::named_conductor("Cu").unwrap();
        assert!(matches!(s.materials[4], Material::Conductor { eta, .. } if eta == cu_eta));
        for (m, want) in [
            ("{ type = \"conductor\", name = \"Unobtainium\" }", "surface[0].material.name: \"Unobtainium\" is not a named conductor (one of a-C, Ag, Al,"),
            ("{ type = \"conductor\", name = \"Au\", eta = 1 }", "surface[0].material: give either a conductor's `name` or both `eta` and `k`"),
            ("{ type = \"conductor\", eta = -1, k = 1 }", "surface[0].material.eta: "),
            ("{ type = \"plastic\", ior = 1 }", "surface[0].material.ior: 1: must lie in (1, 4]"),
            ("{ type = \"glass\", alpha = 0 }", "surface[0].material.alpha: 0: alpha must lie in [0.0001, 2]"),
            ("{ type = \"plastic\", albedo = 1.5 }", "surface[0].material.albedo: "),
        ] {
            let e = surfaces_of(&sphere(m)).unwrap_err();
            assert!(e.contains(want), "{m}: {e}");
        }
        let text = format!(
            "{MINIMAL}{}",
            sphere("{ type = \"glass\", alpha = 0.1, distribution = \"phong\" }")
        );
        let e = crate::parse(&text, "s.toml".as_ref())
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown variant `phong`"), "{e}");
    }

    #[test]
    fn textures_build_where_surfaces_have_coordinates() {
        let dir = tempfile::tempdir().unwrap();
        // A 2 x 1 PNG: sRGB 188 (linear 0.5) and 255.
        let png = dir.path().join("t.png");
        image::RgbImage::from_raw(2, 1, vec![188, 188, 188, 255, 0, 0])
            .unwrap()
            .save(&png)
            .unwrap();
        let base = dir.path();
        let build = |tables: &str| -> Result<Surfaces, String> {
            let text = format!("{MINIMAL}{tables}\n");
            surfaces(&desc_of(&text), &source(&text), base)
                .map(|(s, _)| s)
                .map_err(|e| e.to_string())
        };
        let s = build(
            "[[surface]]\ntype = \"rectangle\"\ncenter = [0, 0, 0]\nu = [1, 0, 0]\nv = [0, 1, 0]\n\
             material = { type = \"diffuse\", texture = { type = \"bitmap\", file = \"t.png\", filter = \"nearest\" } }\n\
             [[surface]]\ntype = \"sphere\"\ncenter = [0, 0, 5]\n\
             material = { type = \"diffuse\", texture = { type = \"checkerboard\", to_uv = [[2, 0, 0], [0, 2, 0]] } }",
        )
        .unwrap();
        // The rectangle's corner c - u - v is (0, 0): (0.25, 0.5) is the first texel,
        // decoded from sRGB; (0.75, 0.5) the second, red.
        let down = |x: f32, y: f32| voltrace_core::Ray::new(Vec3::new(x, y, 1.0), Vec3::NEG_Z);
        let hit = s.geometry.intersect(&down(-0.5, 0.0), 10.0).unwrap();
        let albedo = |hit| match *s.material_at(&hit).unwrap() {
            Material::Diffuse { albedo } => albedo,
            ref m => panic!("{m:?}"),
        };
        assert!(
            (albedo(hit) - Vec3::splat(0.5029)).abs().max_element() < 1e-3,
            "{}",
            albedo(hit)
        );
        let hit = s.geometry.intersect(&down(0.5, 0.0), 10.0).unwrap();
        assert_eq!(albedo(hit), Vec3::X);
        // The sphere's checkerboard: Mitsuba's default colours 0.4 and 0.2.
        // At (1, 0, 5): (u, v) = (0, 1/2), scaled to (0, 1): colour 0.
        let ray = voltrace_core::Ray::new(Vec3::new(3.0, 0.0, 5.0), Vec3::NEG_X);
        let hit = s.geometry.intersect(&ray, 10.0).unwrap();
        assert_eq!(albedo(hit), Vec3::splat(0.4));
        for (tables, want) in [
            (
                "[[surface]]\ntype = \"box\"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\nmaterial = { type = \"diffuse\", texture = { type = \"checkerboard\" } }",
                "surface[0].material.texture: a texture needs surface coordinates",
            ),
            (
                "[[surface]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nmaterial = { type = \"diffuse\", albedo = 0.5, texture = { type = \"checkerboard\" } }",
                "surface[0].material.texture: give either an albedo or a texture, not both",
            ),
            (
                "[[surface]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nmaterial = { type = \"diffuse\", texture = { type = \"bitmap\", file = \"none.png\" } }",
                "surface[0].material.texture.file: ",
            ),
            (
                "[[surface]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nmaterial = { type = \"diffuse\", texture = { type = \"checkerboard\", color0 = 2 } }",
                "surface[0].material.texture.color0: ",
            ),
        ] {
            let e = build(tables).unwrap_err();
            assert!(e.contains(want), "{e}");
        }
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
            ("type = \"sphere\"\ncenter = [0, 0, 0]\nmin = [0, 0, 0]", "s.toml:7: surface[0].min: unknown field `min`, expected one of `center`, `radius`, `material`, `emission`"),
            ("type = \"cone\"", "s.toml:5: surface[0].type: unknown variant `cone`, expected one of `sphere`, `rectangle`, `disk`, `plane`, `box`, `mesh`, `terrain`"),
            ("type = \"box\"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\nmaterial = { type = \"diffuse\", ior = 2 }", "s.toml:8: surface[0].material.ior: unknown field `ior`, expected one of `albedo`, `texture`, `one_sided`"),
            ("type = \"mesh\"", "s.toml:4: surface[0]: missing field `file`"),
        ] {
            let text = format!("{MINIMAL}[[surface]]\n{table}\n");
            let e = crate::parse(&text, "s.toml".as_ref()).unwrap_err().to_string();
            assert_eq!(e, want, "{table}");
        }
    }
}
