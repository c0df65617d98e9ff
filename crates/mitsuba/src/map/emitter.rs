//! Emitters: `constant` (voltrace's uniform sky), `envmap` (its lat-long map: the same
//! frame, local +y up), `directional` (the sun: voltrace's direction points toward the
//! light, Mitsuba's along the light), `point` and `spot`. Both renderers
//! interpolate an environment map bilinearly between the same texel centres
//! (u = (x + 1/2) / W, v = y / (H - 1)), wrapping in u (docs/MITSUBA.md). Units are the
//! same: radiance, irradiance and intensity. `area` emitters belong to shapes (shape.rs).

use super::{f32x3, Mapper};
use crate::error::MitsubaError;
use crate::plugin::Plugin;
use glam::{DMat4, DQuat, DVec3};
use voltrace_scene::desc::{LightDesc, Spectrum};

pub(crate) fn emitter(p: &Plugin, m: &mut Mapper, _i: usize) -> Result<(), MitsubaError> {
    let kind = p.kind()?;
    let to_world = p.transform("to_world")?.unwrap_or(DMat4::IDENTITY);
    let at = p.prop_element("to_world").unwrap_or(p.el);
    let light = match kind {
        "constant" => LightDesc::Sky {
            radiance: 1.0,
            color: Spectrum::Rgb(p.rgb_or("radiance", [1.0; 3], true)?),
            temperature: None,
            upper_hemisphere: false,
            up: [0.0, 0.0, 1.0],
        },
        "envmap" => {
            let file = p
                .file("filename")?
                .ok_or_else(|| p.error("envmap needs <string name=\"filename\">"))?;
            let scale = p.float_or("scale", 1.0)?;
            let (s, q, _) = crate::transform::split_trs(&to_world)
                .filter(|(s, _, _)| (*s - DVec3::ONE).abs().max_element() < 1e-6)
                .ok_or_else(|| at.error("an envmap's to_world must be a rotation"))?;
            let _ = s;
            let up = q * DVec3::Y;
            // voltrace: to_world = arc(Y -> up) * rotation about Y by `rotation`.
            let rest = DQuat::from_rotation_arc(DVec3::Y, up).inverse() * q;
            let angle = 2.0 * rest.y.atan2(rest.w);
            if (DQuat::from_rotation_y(angle).dot(rest).abs() - 1.0).abs() > 1e-6 {
                return Err(at.error("internal: the envmap rotation did not split"));
            }
            LightDesc::Envmap {
                file: file.to_string_lossy().into_owned(),
                scale: scale as f32,
                up: f32x3(up),
                rotation: angle.to_degrees() as f32,
            }
        }
        "directional" => {
            let d = match p.vector("direction")? {
                Some(d) => d,
                None => to_world.transform_vector3(DVec3::Z),
            };
            let d = d.try_normalize().ok_or_else(|| p.error("the direction is zero"))?;
            LightDesc::Directional {
                direction: f32x3(-d),
                irradiance: 1.0,
                color: Spectrum::Rgb(p.rgb_or("irradiance", [1.0; 3], true)?),
                temperature: None,
                angle: 0.0,
            }
        }
        "point" => {
            let pos = match p.vector("position")? {
                Some(v) => v,
                None => to_world.transform_point3(DVec3::ZERO),
            };
            LightDesc::Point {
                position: f32x3(pos),
                intensity: 1.0,
                color: Spectrum::Rgb(p.rgb_or("intensity", [1.0; 3], true)?),
                temperature: None,
            }
        }
        "spot" => {
            let cutoff = p.float_or("cutoff_angle", 20.0)?;
            let beam = p.float_or("beam_width", cutoff * 0.75)?;
            if beam < cutoff {
                return Err(p.error(format!(
                    "a spot whose beam_width ({beam}) is less than cutoff_angle ({cutoff}): \
                     Mitsuba's falloff is linear in angle, voltrace's a smoothstep in cosine; \
                     only a hard edge (beam_width = cutoff_angle) is the same light"
                )));
            }
            let pos = to_world.transform_point3(DVec3::ZERO);
            let dir = to_world.transform_vector3(DVec3::Z);
            LightDesc::Spot {
                position: f32x3(pos),
                to: f32x3(pos + dir),
                intensity: 1.0,
                color: Spectrum::Rgb(p.rgb_or("intensity", [1.0; 3], true)?),
                temperature: None,
                angle: cutoff as f32,
                falloff: 0.0,
            }
        }
        "area" => return Err(p.error("an area emitter belongs inside a <shape>")),
        other => {
            return Err(p.error(format!(
                "emitter \"{other}\" is not supported (supported: constant, envmap, directional, point, spot, and area in a shape)"
            )))
        }
    };
    m.origins
        .add(format!("light[{}]", m.desc.lights.len()), p.el);
    m.desc.lights.push(light);
    p.finish()
}
