//! From the plugins of a Mitsuba scene to voltrace's scene description
//! ([`SceneDesc`]), one file per class of plugin. Each part of the description
//! remembers the element it came from ([`Origins`]), so that an error found while the
//! scene is built names that element and its line.

mod bsdf;
mod emitter;
mod medium;
mod sensor;
mod shape;
mod texture;

use crate::error::{At, MitsubaError};
use crate::plugin::{Ids, Plugin};
use crate::xml::{Document, Element};
use glam::{DMat4, DVec3};
use voltrace_scene::desc::{
    BackgroundDesc, CameraDesc, CameraType, MaterialDesc, OutputDesc, RenderDesc, RotateDesc,
    SceneDesc, SolidDesc, Spectrum, ToneCurve, TransformDesc,
};

/// Which element each part of the description came from: `(key prefix, where,
/// element)`, e.g. `("medium[0]", line 12, "<medium type=\"heterogeneous\">")`.
#[derive(Debug, Default)]
pub struct Origins(Vec<(String, At, String)>);

impl Origins {
    fn add(&mut self, key: impl Into<String>, e: &Element) {
        self.0.push((key.into(), e.at.clone(), e.describe()));
    }

    /// The element a scene key (`medium[0].density.file`) came from: the longest
    /// recorded prefix.
    pub fn find(&self, key: &str) -> Option<(&At, &str)> {
        self.0
            .iter()
            .filter(|(k, _, _)| {
                key == k
                    || key
                        .strip_prefix(k.as_str())
                        .is_some_and(|rest| rest.starts_with('.') || rest.starts_with('['))
            })
            .max_by_key(|(k, _, _)| k.len())
            .map(|(_, at, e)| (at, e.as_str()))
    }
}

/// The scene description of a read document, and where its parts came from.
pub fn scene(doc: &Document) -> Result<(SceneDesc, Origins), MitsubaError> {
    let ids = Ids::new(doc)?;
    let root = Plugin::new(&doc.root, &doc.root, None, &ids, 0)?;
    let mut m = Mapper {
        desc: SceneDesc {
            render: RenderDesc {
                integrator: "path".into(),
                // Mitsuba's depth is unlimited by default (and always, where the scene
                // has mirrors or glass): voltrace's most mirror and glass bounces.
                specular_depth: voltrace_core::limits::SPECULAR_DEPTH.default as u32,
                ..RenderDesc::default()
            },
            // Mitsuba's films are linear: the PNG is the image clipped, no tone curve.
            output: OutputDesc {
                tonemap: ToneCurve::Linear,
                ..OutputDesc::default()
            },
            camera: CameraDesc {
                kind: CameraType::Perspective,
                position: None,
                look_at: None,
                up: [0.0, 0.0, 1.0],
                fov: None,
                height: None,
                aperture: None,
                focus_distance: None,
                shutter: None,
                keyframes: Vec::new(),
            },
            background: BackgroundDesc {
                color: [0.0; 3],
                illuminates: true,
            },
            lights: Vec::new(),
            media: Vec::new(),
            surfaces: Vec::new(),
        },
        origins: Origins::default(),
        uses_media: false,
        interiors: Vec::new(),
        interior_at: Vec::new(),
        media_of: Vec::new(),
        holes: Vec::new(),
    };
    // Declarations (an object with an id, used by <ref>) are mapped where used.
    for c in doc.root.children.iter() {
        let declaration = matches!(
            c.tag.as_str(),
            "bsdf" | "medium" | "texture" | "phase" | "volume"
        ) && c.attr("id").is_some();
        if !declaration
            && !matches!(
                c.tag.as_str(),
                "integrator" | "sensor" | "emitter" | "shape"
            )
        {
            return Err(c.error(
                "a scene holds integrator, sensor, emitter and shape elements, and bsdf, \
                 medium, texture, phase and volume elements with an id (for <ref>)",
            ));
        }
    }
    let integrator = root.object("integrator")?;
    let sensor = root
        .object("sensor")?
        .ok_or_else(|| doc.root.error("the scene has no <sensor>"))?;
    sensor::sensor(sensor, &mut m)?;
    for (i, e) in root.objects("emitter").enumerate() {
        emitter::emitter(e, &mut m, i)?;
    }
    // The media inside shapes, with the shape's world box where it is known (an
    // axis-aligned cube, a sphere): a shape inside one may name it as its exterior.
    for s in root.objects("shape") {
        if let Some(interior) = s.object_named("interior") {
            let to_world = s.transform("to_world")?.unwrap_or(DMat4::IDENTITY);
            let b = match s.kind()? {
                "cube" => aligned_box(&to_world, DVec3::NEG_ONE, DVec3::ONE),
                "sphere" => shape::sphere_of(s, &to_world)
                    .ok()
                    .map(|(c, r)| (c - DVec3::splat(r), c + DVec3::splat(r))),
                _ => None,
            };
            m.interiors.push((interior.el as *const Element, b));
            m.interior_at.push((
                interior.el as *const Element,
                format!("{} at line {}", interior.el.describe(), interior.el.at.line),
            ));
        }
    }
    for s in root.objects("shape") {
        shape::shape(s, &mut m)?;
    }
    // Each hole into every medium its exterior element became.
    for (el, solid, missing) in std::mem::take(&mut m.holes) {
        let mut found = false;
        for &(medium_el, i) in &m.media_of {
            if std::ptr::eq(medium_el, el) {
                m.desc.media[i].holes.push(solid.clone());
                found = true;
            }
        }
        if !found {
            return Err(missing);
        }
    }
    for c in ["bsdf", "medium", "texture", "phase", "volume"] {
        root.objects(c).for_each(drop);
    }
    match integrator {
        Some(i) => integrator_of(i, &mut m)?,
        None => {
            // Mitsuba's default integrator is `path`, which does not see media.
            if m.uses_media {
                return Err(doc.root.error(
                    "the scene has media but no <integrator>: Mitsuba's default (path) \
                     ignores media; give <integrator type=\"volpath\"/>",
                ));
            }
        }
    }
    root.finish()?;
    Ok((m.desc, m.origins))
}

/// What the mapping builds.
pub(crate) struct Mapper {
    pub desc: SceneDesc,
    pub origins: Origins,
    /// Whether a shape holds a medium.
    pub uses_media: bool,
    /// Each cube's interior medium element (for identity only) and the cube's world
    /// box, when axis-aligned.
    pub interiors: Vec<(*const Element, Option<(DVec3, DVec3)>)>,
    /// Each of those media described with its line, for messages.
    pub interior_at: Vec<(*const Element, String)>,
    /// Each mapped medium element and the index of the medium it became.
    pub media_of: Vec<(*const Element, usize)>,
    /// Shapes cut out of a medium (glass, empty or medium-filled shapes whose exterior
    /// it is), by the medium's element, with the error to give if no shape holds it.
    pub holes: Vec<(*const Element, SolidDesc, MitsubaError)>,
}

/// `volpath`, `volpathmis`, `path` (and `moment` around one of them): voltrace's path
/// tracer. Mitsuba's depth counts the camera vertex: its `max_depth` m is voltrace's
/// m - 1 scattering events.
fn integrator_of(p: &Plugin, m: &mut Mapper) -> Result<(), MitsubaError> {
    let kind = p.kind()?;
    match kind {
        "moment" => {
            let inner = p.object("integrator")?.ok_or_else(|| p.error("moment needs a nested <integrator>"))?;
            integrator_of(inner, m)?;
        }
        "volpath" | "volpathmis" | "path" => {
            if kind == "path" && m.uses_media {
                return Err(p.error(
                    "Mitsuba's path integrator ignores media, and the scene has some: \
                     use volpath (voltrace's path tracer always sees media)",
                ));
            }
            let max_depth = p.integer("max_depth")?.unwrap_or(-1);
            let specular = m.desc.surfaces.iter().any(|s| {
                matches!(
                    s.material(),
                    MaterialDesc::Mirror { .. }
                        | MaterialDesc::Conductor { alpha: None, .. }
                        | MaterialDesc::Glass { alpha: None, .. }
                        | MaterialDesc::ThinGlass { .. }
                )
            });
            if max_depth != -1 && specular {
                return Err(p.prop_element("max_depth").unwrap_or(p.el).error(format!(
                    "max_depth {max_depth} with mirror or glass surfaces: Mitsuba counts their \
                     bounces in max_depth, voltrace apart from the scattering events; only \
                     max_depth -1 (unlimited) is the same image"
                )));
            }
            m.desc.render.max_depth = match max_depth {
                -1 => -1,
                d if d >= 2 => d - 1,
                d => {
                    return Err(p.prop_element("max_depth").unwrap_or(p.el).error(format!(
                        "max_depth {d}: voltrace needs -1 (unlimited) or 2 and more (1 scattering event and more)"
                    )))
                }
            };
            let rr = p.integer("rr_depth")?.unwrap_or(5);
            if rr < 1 {
                return Err(p.prop_element("rr_depth").unwrap_or(p.el).error("rr_depth must be at least 1"));
            }
            m.desc.render.rr_depth = (rr - 1) as u32;
            if p.boolean("hide_emitters")? == Some(true) {
                return Err(p.error("hide_emitters = true is not supported: voltrace's camera rays see the emitters"));
            }
        }
        other => {
            return Err(p.error(format!(
                "integrator \"{other}\" is not supported (supported: volpath, volpathmis, path, moment)"
            )))
        }
    }
    m.origins.add("render", p.el);
    p.finish()
}

/// Voltrace's `transform = { scale, rotate, translate }` of an affine matrix, or an
/// error at `e` for a shear or projection.
pub(crate) fn transform_desc(mat: &DMat4, e: &Element) -> Result<TransformDesc, MitsubaError> {
    let (s, q, t) = crate::transform::split_trs(mat).ok_or_else(|| {
        e.error("to_world has a shear or projection: voltrace places objects by scale, rotation and translation")
    })?;
    let (axis, angle) = q.to_axis_angle();
    let rotate = (angle.abs() > 1e-12).then(|| RotateDesc {
        axis: axis.as_vec3().to_array(),
        degrees: angle.to_degrees() as f32,
    });
    Ok(TransformDesc {
        translate: (t != DVec3::ZERO).then(|| t.as_vec3().to_array()),
        rotate,
        scale: (s != DVec3::ONE).then(|| Spectrum::Rgb(s.as_vec3().to_array())),
    })
}

/// The world box of the local box `[lo, hi]` under `mat`, when `mat` keeps boxes
/// axis-aligned (a per-axis scale, axes possibly permuted or flipped, and a
/// translation).
pub(crate) fn aligned_box(mat: &DMat4, lo: DVec3, hi: DVec3) -> Option<(DVec3, DVec3)> {
    let m3 = glam::DMat3::from_mat4(*mat);
    for c in [m3.x_axis, m3.y_axis, m3.z_axis] {
        let big = c.abs().max_element();
        if c.abs()
            .to_array()
            .iter()
            .filter(|v| **v > 1e-9 * big)
            .count()
            != 1
        {
            return None;
        }
    }
    let a = mat.transform_point3(lo);
    let b = mat.transform_point3(hi);
    Some((a.min(b), a.max(b)))
}

fn f32x3(v: DVec3) -> [f32; 3] {
    v.as_vec3().to_array()
}
