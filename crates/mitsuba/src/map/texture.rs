//! Textures as voltrace textures: `checkerboard` (`color0`, `color1`) and `bitmap`
//! (`filename`, `filter_type`, `wrap_mode`, `raw`), each with `to_uv`, the 2D affine
//! part of its transform (x and y rows, translation included, as Mitsuba takes it).

use crate::error::MitsubaError;
use crate::plugin::Plugin;
use voltrace_scene::desc::{Spectrum, TextureDesc, TextureFilterDesc, WrapDesc};

/// The texture of `p`.
pub(crate) fn texture(p: &Plugin) -> Result<TextureDesc, MitsubaError> {
    let to_uv = match p.transform("to_uv")? {
        None => None,
        Some(m) => {
            let at = p.prop_element("to_uv").unwrap_or(p.el);
            // Row r of the 4x4 matrix: (x_axis[r], y_axis[r], z_axis[r], w_axis[r]).
            let row = |r: usize| [m.x_axis[r], m.y_axis[r], m.w_axis[r]].map(|v| v as f32);
            if m.z_axis.x != 0.0 || m.z_axis.y != 0.0 {
                return Err(at.error("to_uv mixes in the third coordinate: give a 2D map"));
            }
            Some([row(0), row(1)])
        }
    };
    let out = match p.kind()? {
        "checkerboard" => TextureDesc::Checkerboard {
            color0: Some(Spectrum::Rgb(p.rgb_or("color0", [0.4; 3], false)?)),
            color1: Some(Spectrum::Rgb(p.rgb_or("color1", [0.2; 3], false)?)),
            to_uv,
        },
        "bitmap" => {
            let file = p
                .file("filename")?
                .ok_or_else(|| p.error("bitmap needs <string name=\"filename\">"))?;
            let filter = match p.string("filter_type")?.unwrap_or("bilinear") {
                "bilinear" => TextureFilterDesc::Bilinear,
                "nearest" => TextureFilterDesc::Nearest,
                other => {
                    return Err(p
                        .prop_element("filter_type")
                        .unwrap_or(p.el)
                        .error(format!("filter_type \"{other}\": bilinear or nearest")))
                }
            };
            let wrap = match p.string("wrap_mode")?.unwrap_or("repeat") {
                "repeat" => WrapDesc::Repeat,
                "mirror" => WrapDesc::Mirror,
                "clamp" => WrapDesc::Clamp,
                other => {
                    return Err(p
                        .prop_element("wrap_mode")
                        .unwrap_or(p.el)
                        .error(format!("wrap_mode \"{other}\": repeat, mirror or clamp")))
                }
            };
            TextureDesc::Bitmap {
                file: file.to_string_lossy().into_owned(),
                filter: Some(filter),
                wrap: Some(wrap),
                raw: p.boolean("raw")?,
                to_uv,
            }
        }
        other => {
            return Err(p.error(format!(
                "texture \"{other}\" is not supported yet (supported: checkerboard, bitmap)"
            )))
        }
    };
    p.finish()?;
    Ok(out)
}
