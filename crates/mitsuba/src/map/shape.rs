//! Shapes: `sphere`, `rectangle`, `disk` and `cube` as voltrace's analytic surfaces,
//! `obj` and `ply` as meshes (without normals in the file and without `face_normals`:
//! smooth normals computed as Mitsuba computes them); an `area` emitter inside one
//! makes it emissive (one-sided, toward its normal, as Mitsuba's). An `interior` medium
//! fills a cube, sphere or closed mesh (medium.rs: voltrace's `inside` region); a shape
//! that rays enter (null or glass, or holding its own medium) and names an `exterior`
//! medium is cut out of that medium (its `holes`), so media nest as Mitsuba's do.

use super::bsdf::{bsdf, Bsdf};
use super::medium::Bound;
use super::{aligned_box, f32x3, transform_desc, Mapper};
use crate::error::MitsubaError;
use crate::plugin::Plugin;
use crate::xml::Element;
use glam::{DMat3, DMat4, DVec3};
use voltrace_scene::desc::{MaterialDesc, SolidDesc, Spectrum, SurfaceDesc};

pub(crate) fn shape(p: &Plugin, m: &mut Mapper) -> Result<(), MitsubaError> {
    let kind = p.kind()?;
    let to_world = p.transform("to_world")?.unwrap_or(DMat4::IDENTITY);
    let at = p.prop_element("to_world").unwrap_or(p.el);
    if p.boolean("flip_normals")? == Some(true) {
        return Err(p.error("flip_normals is not supported yet"));
    }
    let mut exterior_box = None;
    let surface = match p.object("bsdf")? {
        Some(b) => bsdf(b)?,
        // Mitsuba's default BSDF
        None => Bsdf::Surface {
            material: MaterialDesc::Diffuse {
                albedo: Some(Spectrum::Scalar(0.5)),
                texture: None,
                one_sided: true,
            },
            two_sided: false,
        },
    };
    let emission = match p.object("emitter")? {
        None => None,
        Some(e) => {
            if e.kind()? != "area" {
                return Err(e.error("a shape holds an area emitter only"));
            }
            let c = e.rgb_or("radiance", [1.0; 3], true)?;
            e.finish()?;
            Some(Spectrum::Rgb(c))
        }
    };
    let exterior = p.object_named("exterior");
    let interior = p.object_named("interior");
    let opaque = matches!(
        &surface,
        Bsdf::Surface {
            material: MaterialDesc::Diffuse { .. }
                | MaterialDesc::Mirror { .. }
                | MaterialDesc::Conductor { .. }
                | MaterialDesc::Plastic { .. },
            ..
        }
    );
    if let Some(ext) = exterior {
        let known = m
            .interiors
            .iter()
            .find(|(el, _)| std::ptr::eq(*el, ext.el))
            .map(|(_, b)| *b);
        let Some(bounds) = known else {
            return Err(ext.used_at.error(
                "an exterior medium must be the interior of a shape of the scene (a cube, \
                 sphere or mesh holding it): voltrace's media are regions",
            ));
        };
        if !opaque || interior.is_some() {
            // Rays go into the shape: it is cut out of the medium around it.
            let solid = solid_of(kind, p, &to_world, at)?.ok_or_else(|| {
                ext.used_at.error(format!(
                    "an exterior medium around a {kind} that rays enter (a null or glass bsdf): \
                     only closed shapes (cube, sphere, obj, ply) can stand in a medium"
                ))
            })?;
            let missing = ext
                .used_at
                .error("the exterior medium is no shape's interior");
            m.holes.push((ext.el as *const Element, solid, missing));
        }
        exterior_box = bounds.map(|(lo, hi)| (lo, hi, ext.used_at));
    }
    if let Some(interior) = interior {
        if let Bsdf::Surface { material, .. } = &surface {
            if !matches!(material, MaterialDesc::Glass { .. }) {
                return Err(
                    p.error("a shape with an interior medium must have a null or dielectric bsdf")
                );
            }
        }
        if emission.is_some() {
            return Err(p.error("an emitting shape with an interior medium is not supported"));
        }
        let bound = if kind == "cube" {
            Bound::Cube(&to_world)
        } else {
            Bound::Shape(solid_of(kind, p, &to_world, at)?.ok_or_else(|| {
                interior.used_at.error(format!(
                    "a {kind} is not closed: a medium is bounded by a cube, sphere, obj or ply"
                ))
            })?)
        };
        super::medium::medium(interior, bound, at, m)?;
        m.uses_media = true;
    }
    let Bsdf::Surface { material, .. } = surface else {
        if emission.is_some() {
            return Err(p.error("an emitting shape with a null bsdf is not supported"));
        }
        // A null surface draws nothing: it bounds its medium (or nothing at all).
        return p.finish();
    };
    let textured = matches!(
        material,
        MaterialDesc::Diffuse {
            texture: Some(_),
            ..
        }
    );
    let normal_of = |local: DVec3| {
        let n = DMat3::from_mat4(to_world).inverse().transpose() * local;
        n.normalize()
    };
    let desc = match kind {
        "sphere" => {
            let (center, radius) = sphere_of(p, &to_world)?;
            let (s, rotation, _) = crate::transform::split_trs(&to_world)
                .ok_or_else(|| at.error("a sphere's to_world must scale uniformly"))?;
            // voltrace's sphere coordinates are about the world's +z.
            let turned = rotation.w.abs() < 1.0 - 1e-9 || s.min_element() < 0.0;
            if textured && turned {
                return Err(at.error(
                    "a textured sphere with a rotating or mirroring to_world is not supported yet \
                     (voltrace's sphere coordinates are about the world's +z)",
                ));
            }
            SurfaceDesc::Sphere {
                center: f32x3(center),
                radius: radius as f32,
                material,
                emission,
            }
        }
        "rectangle" | "disk" => {
            let c = to_world.transform_point3(DVec3::ZERO);
            let mut u = to_world.transform_vector3(DVec3::X);
            let mut v = to_world.transform_vector3(DVec3::Y);
            let n = normal_of(DVec3::Z);
            if u.cross(v).dot(n) < 0.0 {
                if textured {
                    return Err(at.error(
                        "a textured rectangle or disk with a mirroring to_world is not supported yet",
                    ));
                }
                std::mem::swap(&mut u, &mut v);
            }
            if kind == "rectangle" {
                SurfaceDesc::Rectangle {
                    center: f32x3(c),
                    u: f32x3(u),
                    v: f32x3(v),
                    material,
                    emission,
                    two_sided: false,
                }
            } else {
                let (lu, lv) = (u.length(), v.length());
                if (lu - lv).abs() > 1e-6 * lu || u.dot(v).abs() > 1e-6 * lu * lv {
                    return Err(at.error("a disk's to_world must keep it circular (no elliptical disks)"));
                }
                SurfaceDesc::Disk {
                    center: f32x3(c),
                    normal: f32x3(n),
                    radius: lu as f32,
                    material,
                    emission,
                    two_sided: false,
                }
            }
        }
        "cube" => {
            if emission.is_some() {
                return Err(p.error("an emitting cube is not supported yet (voltrace's box does not emit)"));
            }
            let (lo, hi) = aligned_box(&to_world, DVec3::NEG_ONE, DVec3::ONE)
                .ok_or_else(|| at.error("a cube surface must stay axis-aligned (rotated cubes are not supported yet)"))?;
            SurfaceDesc::Box {
                min: f32x3(lo),
                max: f32x3(hi),
                material,
            }
        }
        "obj" | "ply" => {
            let file = p
                .file("filename")?
                .ok_or_else(|| p.error(format!("{kind} needs <string name=\"filename\">")))?;
            // Mitsuba shades a mesh by the file's normals, or by vertex normals it
            // computes where the file has none, unless face_normals (flat); voltrace
            // the same (smooth_normals computes them as Mitsuba does).
            let face_normals = p.boolean("face_normals")?.unwrap_or(false);
            let has_normals = if kind == "obj" {
                std::fs::read_to_string(&file)
                    .map(|t| t.lines().any(|l| l.trim_start().starts_with("vn ")))
                    .unwrap_or(false)
            } else {
                ply_has_normals(&file)
            };
            if face_normals && has_normals {
                return Err(p.error(
                    "face_normals true on a mesh with normals: voltrace shades by the file's normals; \
                     remove them from the file or set face_normals false",
                ));
            }
            SurfaceDesc::Mesh {
                file: file.to_string_lossy().into_owned(),
                transform: Some(transform_desc(&to_world, at)?),
                material,
                emission,
                two_sided: false,
                smooth_normals: !face_normals && !has_normals,
            }
        }
        other => {
            return Err(p.error(format!(
                "shape \"{other}\" is not supported yet (supported: sphere, rectangle, disk, cube, obj, ply)"
            )))
        }
    };
    if let Some((lo, hi, at)) = exterior_box {
        // The shape must stand inside the medium's box, as it does inside Mitsuba's.
        let (a, b) = surface_bounds(&desc).ok_or_else(|| {
            at.error(format!(
                "an exterior medium around a {kind} is not supported yet"
            ))
        })?;
        let eps = 1e-4 * (hi - lo).max_element();
        if (a - lo).min_element() < -eps || (hi - b).min_element() < -eps {
            return Err(at.error(
                "the shape reaches outside the cube whose interior is its exterior medium",
            ));
        }
    }
    // A surface in or on a medium's box that does not name the medium as its exterior:
    // Mitsuba takes the rays that leave it to be outside the medium, voltrace inside.
    if exterior.is_none() {
        let own = p.object_named("interior").map(|i| i.el as *const Element);
        if let Some((a, b)) = surface_bounds(&desc) {
            for (el, bounds) in &m.interiors {
                let Some((lo, hi)) = bounds else { continue };
                if Some(*el) == own {
                    continue;
                }
                let eps = 1e-6 * (*hi - *lo).max_element();
                if (b - *lo).min_element() >= -eps && (*hi - a).min_element() >= -eps {
                    return Err(p.error(format!(
                        "the shape is in or touches the box of a medium (the interior of a \
                         shape, {}) without naming it as its exterior: Mitsuba would take the \
                         rays leaving the shape to be outside the medium, voltrace inside; give \
                         <ref name=\"exterior\" id=\"...\"/> (a shape inside), or move the \
                         shape off the box",
                        describe_at(*el, m)
                    )));
                }
            }
        }
    }
    m.origins
        .add(format!("surface[{}]", m.desc.surfaces.len()), p.el);
    m.desc.surfaces.push(desc);
    p.finish()
}

/// Whether the vertex element of the PLY file's header has `nx`, `ny` and `nz` (as
/// Mitsuba's reader asks). A file that cannot be read or has no header says no: the
/// scene's loader reports what is wrong with it.
fn ply_has_normals(path: &std::path::Path) -> bool {
    use std::io::{BufRead, BufReader, Read};
    let Ok(f) = std::fs::File::open(path) else {
        return false;
    };
    let (mut vertex, mut found) = (false, 0);
    // The header is text lines up to end_header; a few KiB in practice.
    for line in BufReader::new(f).take(1 << 20).split(b'\n') {
        let Ok(line) = line else { return false };
        let line = String::from_utf8_lossy(&line);
        let words: Vec<&str> = line.split_whitespace().collect();
        match words[..] {
            ["end_header"] => break,
            ["element", name, ..] => vertex = name == "vertex",
            ["property", _, name] if vertex && matches!(name, "nx" | "ny" | "nz") => found += 1,
            _ => {}
        }
    }
    found == 3
}

/// Where the medium element of `m.interiors` is, for messages.
fn describe_at(el: *const Element, m: &Mapper) -> String {
    m.interior_at
        .iter()
        .find(|(e, _)| std::ptr::eq(*e, el))
        .map_or_else(|| "a medium".to_owned(), |(_, d)| d.clone())
}

/// The world box of a sphere, rectangle, disk or box surface.
fn surface_bounds(d: &SurfaceDesc) -> Option<(DVec3, DVec3)> {
    let v = |a: &[f32; 3]| glam::Vec3::from(*a).as_dvec3();
    match d {
        SurfaceDesc::Sphere { center, radius, .. } | SurfaceDesc::Disk { center, radius, .. } => {
            let (c, r) = (v(center), *radius as f64);
            Some((c - r, c + r))
        }
        SurfaceDesc::Rectangle {
            center, u, v: w, ..
        } => {
            let (c, ext) = (v(center), v(u).abs() + v(w).abs());
            Some((c - ext, c + ext))
        }
        SurfaceDesc::Box { min, max, .. } => Some((v(min), v(max))),
        _ => None,
    }
}

/// A sphere's world centre and radius; its `to_world` must scale uniformly.
pub(crate) fn sphere_of(p: &Plugin, to_world: &DMat4) -> Result<(DVec3, f64), MitsubaError> {
    let at = p.prop_element("to_world").unwrap_or(p.el);
    let c = p.vector("center")?.unwrap_or(DVec3::ZERO);
    let r = p.float_or("radius", 1.0)?;
    let (s, _, _) = crate::transform::split_trs(to_world)
        .filter(|(s, _, _)| {
            (s.abs().max_element() - s.abs().min_element()) < 1e-6 * s.abs().max_element()
        })
        .ok_or_else(|| at.error("a sphere's to_world must scale uniformly"))?;
    Ok((to_world.transform_point3(c), r * s.x.abs()))
}

/// The closed shape of a `kind` shape placed by `to_world`: a sphere, a cube, an OBJ or
/// PLY mesh; `None` for the open ones (rectangle, disk).
fn solid_of(
    kind: &str,
    p: &Plugin,
    to_world: &DMat4,
    at: &Element,
) -> Result<Option<SolidDesc>, MitsubaError> {
    Ok(match kind {
        "sphere" => {
            let (c, r) = sphere_of(p, to_world)?;
            Some(SolidDesc::Sphere {
                center: f32x3(c),
                radius: r as f32,
            })
        }
        "cube" => Some(super::medium::cube_solid(to_world, at)?),
        "obj" | "ply" => {
            let file = p
                .file("filename")?
                .ok_or_else(|| p.error(format!("{kind} needs <string name=\"filename\">")))?;
            Some(SolidDesc::Mesh {
                file: file.to_string_lossy().into_owned(),
                transform: Some(transform_desc(to_world, at)?),
            })
        }
        _ => None,
    })
}
