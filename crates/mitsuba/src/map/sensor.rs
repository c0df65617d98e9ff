//! `<sensor type="perspective">` or `"thinlens"` with its `<film type="hdrfilm">` and
//! `<sampler>`: voltrace's perspective camera (with its thin lens), image size, samples
//! per pixel and seed.

use super::{f32x3, Mapper};
use crate::error::MitsubaError;
use crate::plugin::Plugin;
use glam::{DMat4, DVec3};
use voltrace_scene::desc::FilterDesc;

pub(crate) fn sensor(p: &Plugin, m: &mut Mapper) -> Result<(), MitsubaError> {
    let kind = p.kind()?;
    if !matches!(kind, "perspective" | "thinlens") {
        return Err(p.error(format!(
            "sensor \"{kind}\" is not supported (supported: perspective, thinlens)"
        )));
    }
    let film = p.object("film")?;
    let (width, height, filter) = match film {
        Some(f) => film_of(f)?,
        None => {
            return Err(p.error(
                "the sensor has no <film>: give <film type=\"hdrfilm\"> with width and height",
            ))
        }
    };
    m.desc.render.width = width;
    m.desc.render.height = height;
    m.desc.render.filter = filter;
    match p.object("sampler")? {
        Some(s) => sampler(s, m)?,
        None => m.desc.render.spp = 4,
    }
    let aspect = width as f64 / height as f64;
    let Some(fov) = p.float("fov")? else {
        return Err(p.error(
            "give the field of view as <float name=\"fov\"> (focal_length is not supported)",
        ));
    };
    let axis = p.string("fov_axis")?.unwrap_or("x");
    // tan of half the vertical field of view
    let t = (fov.to_radians() / 2.0).tan();
    let tan_y = match axis {
        "x" => t / aspect,
        "y" => t,
        "diagonal" => t / (1.0 + aspect * aspect).sqrt(),
        "smaller" if width < height => t / aspect,
        "smaller" => t,
        "larger" if width > height => t / aspect,
        "larger" => t,
        other => {
            let e = p.prop_element("fov_axis").unwrap_or(p.el);
            return Err(e.error(format!(
                "fov_axis \"{other}\": expected x, y, diagonal, smaller or larger"
            )));
        }
    };
    // Clip planes are accepted and not applied (docs/MITSUBA.md): voltrace does not clip.
    let mut far_clip = 1e4;
    for clip in ["near_clip", "far_clip"] {
        if let Some(v) = p.float(clip)? {
            if v <= 0.0 {
                return Err(p
                    .prop_element(clip)
                    .unwrap_or(p.el)
                    .error(format!("{clip} must be > 0")));
            }
            if clip == "far_clip" {
                far_clip = v;
            }
        }
    }
    if kind == "thinlens" {
        // The lens radius and the plane in focus, at its distance along the view (as
        // voltrace's); Mitsuba focuses at the far clip plane without focus_distance.
        let Some(radius) = p.float("aperture_radius")? else {
            return Err(p.error("a thinlens sensor needs <float name=\"aperture_radius\">"));
        };
        let focus = p.float("focus_distance")?.unwrap_or(far_clip);
        for (name, v, ok) in [
            (
                "aperture_radius",
                radius,
                radius >= 0.0 && radius.is_finite(),
            ),
            ("focus_distance", focus, focus > 0.0 && focus.is_finite()),
        ] {
            if !ok {
                let e = p.prop_element(name).unwrap_or(p.el);
                let want = if name == "aperture_radius" {
                    ">= 0"
                } else {
                    "> 0"
                };
                return Err(e.error(format!("{name} {v}: must be finite and {want}")));
            }
        }
        m.desc.camera.aperture = Some(radius as f32);
        m.desc.camera.focus_distance = Some(focus as f32);
    }
    let to_world = p.transform("to_world")?.unwrap_or(DMat4::IDENTITY);
    let at = p.prop_element("to_world").unwrap_or(p.el);
    let pos = to_world.transform_point3(DVec3::ZERO);
    let dir = to_world.transform_vector3(DVec3::Z);
    let up = to_world.transform_vector3(DVec3::Y);
    let left = to_world.transform_vector3(DVec3::X);
    let orthonormal = [dir, up, left]
        .iter()
        .all(|v| (v.length() - 1.0).abs() < 1e-4)
        && dir.dot(up).abs() < 1e-4
        && dir.dot(left).abs() < 1e-4
        && up.dot(left).abs() < 1e-4;
    if !orthonormal {
        return Err(at.error(
            "the sensor's to_world must be a rotation and translation (no scale or shear)",
        ));
    }
    if up.cross(dir).dot(left) < 0.0 {
        return Err(
            at.error("the sensor's to_world mirrors the image, which voltrace's camera does not")
        );
    }
    m.desc.camera.position = Some(f32x3(pos));
    m.desc.camera.look_at = Some(f32x3(pos + dir));
    m.desc.camera.up = f32x3(up);
    m.desc.camera.fov = Some((2.0 * tan_y.atan()).to_degrees() as f32);
    m.origins.add("camera", p.el);
    p.finish()
}

/// `hdrfilm`: the size and the reconstruction filter, `box` or `gaussian` (Mitsuba's
/// default: stddev 0.5, radius 4 stddev), which voltrace's film samples
/// (docs/SCENES.md, `render.filter`).
fn film_of(f: &Plugin) -> Result<(usize, usize, FilterDesc), MitsubaError> {
    let kind = f.kind()?;
    if kind != "hdrfilm" {
        return Err(f.error(format!(
            "film \"{kind}\" is not supported (supported: hdrfilm)"
        )));
    }
    let size = |name: &str, default: i64| -> Result<usize, MitsubaError> {
        let v = f.integer(name)?.unwrap_or(default);
        usize::try_from(v).ok().filter(|v| *v > 0).ok_or_else(|| {
            f.prop_element(name)
                .unwrap_or(f.el)
                .error(format!("{name} must be > 0"))
        })
    };
    let (w, h) = (size("width", 768)?, size("height", 576)?);
    // Formats of the file Mitsuba would write: they do not change the image.
    f.string("file_format")?;
    f.string("pixel_format")?;
    f.string("component_format")?;
    let filter = match f.object("rfilter")? {
        Some(r) if r.kind()? == "box" => {
            r.finish()?;
            FilterDesc::Box
        }
        Some(r) if r.kind()? == "gaussian" => {
            let stddev = r.float("stddev")?.unwrap_or(0.5) as f32;
            // voltrace's filters reach at most 16 pixels (4 stddev here).
            if !(stddev.is_finite() && stddev > 0.0 && stddev <= 4.0) {
                let e = r.prop_element("stddev").unwrap_or(r.el);
                return Err(e.error(format!("stddev {stddev}: must lie in (0, 4] pixels")));
            }
            r.finish()?;
            FilterDesc::Gaussian {
                stddev,
                radius: None,
            }
        }
        Some(r) => {
            return Err(r.error(format!(
                "rfilter \"{}\" is not supported (supported: box, gaussian)",
                r.kind()?
            )))
        }
        None => FilterDesc::Gaussian {
            stddev: 0.5,
            radius: None,
        },
    };
    f.finish()?;
    Ok((w, h, filter))
}

/// `independent` and `stratified` (and `multijitter`): voltrace's stratified samples.
fn sampler(s: &Plugin, m: &mut Mapper) -> Result<(), MitsubaError> {
    let kind = s.kind()?;
    if !matches!(kind, "independent" | "stratified" | "multijitter") {
        return Err(s.error(format!(
            "sampler \"{kind}\" is not supported (supported: independent, stratified, multijitter)"
        )));
    }
    let n = s.integer("sample_count")?.unwrap_or(4);
    m.desc.render.spp = usize::try_from(n).ok().filter(|n| *n > 0).ok_or_else(|| {
        s.prop_element("sample_count")
            .unwrap_or(s.el)
            .error("sample_count must be > 0")
    })?;
    if let Some(seed) = s.integer("seed")? {
        m.desc.render.seed = seed as u64;
    }
    if kind != "independent" {
        s.boolean("jitter")?;
    }
    m.origins.add("render", s.el);
    s.finish()
}
