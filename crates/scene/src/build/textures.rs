//! `texture = { ... }` tables into [`Texture`]s: checkerboards, and bitmaps read from
//! PNG or JPEG (sRGB-decoded unless `raw`), OpenEXR or Radiance .hdr files, each file read once
//! however many surfaces use it.

use crate::checks::colour;
use crate::desc::{Spectrum, TextureDesc, TextureFilterDesc, WrapDesc};
use crate::error::{SceneError, Source};
use glam::{Affine2, Mat2, Vec2, Vec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use voltrace_geometry::{Bitmap, Texture, TextureFilter, TextureKind, WrapMode};

/// The bitmaps already read, by file and how they are read.
pub(super) type BitmapCache = HashMap<(PathBuf, bool, TextureFilter, WrapMode), Arc<Bitmap>>;

/// The texture of `t` at `at` (`surface[0].material.texture`), its files relative to
/// `base`; every value must lie in [0, 1] (a reflectance).
pub(super) fn texture(
    t: &TextureDesc,
    src: &Source,
    at: &str,
    base: &Path,
    cache: &mut BitmapCache,
) -> Result<Texture, SceneError> {
    let to_uv = |m: Option<[[f32; 3]; 2]>| -> Result<Affine2, SceneError> {
        let Some([r0, r1]) = m else {
            return Ok(Affine2::IDENTITY);
        };
        let a = Affine2::from_mat2_translation(
            Mat2::from_cols(Vec2::new(r0[0], r1[0]), Vec2::new(r0[1], r1[1])),
            Vec2::new(r0[2], r1[2]),
        );
        if a.is_finite() {
            Ok(a)
        } else {
            Err(src.error(&format!("{at}.to_uv"), "must be finite"))
        }
    };
    let unit = |key: &str, c: Option<Spectrum>, default: f32| -> Result<Vec3, SceneError> {
        let key = format!("{at}.{key}");
        let v = c.map_or(Ok(Vec3::splat(default)), |c| colour(src, &key, c))?;
        if v.cmple(Vec3::ONE).all() {
            Ok(v)
        } else {
            Err(src.error(&key, format!("{v:?}: each channel must lie in [0, 1]")))
        }
    };
    match t {
        TextureDesc::Checkerboard {
            color0,
            color1,
            to_uv: m,
        } => Ok(Texture {
            kind: TextureKind::Checkerboard {
                colors: [unit("color0", *color0, 0.4)?, unit("color1", *color1, 0.2)?],
            },
            to_uv: to_uv(*m)?,
        }),
        TextureDesc::Bitmap {
            file,
            filter,
            wrap,
            raw,
            to_uv: m,
        } => {
            let path = base.join(file);
            let filter = match filter.unwrap_or(TextureFilterDesc::Bilinear) {
                TextureFilterDesc::Bilinear => TextureFilter::Bilinear,
                TextureFilterDesc::Nearest => TextureFilter::Nearest,
            };
            let wrap = match wrap.unwrap_or(WrapDesc::Repeat) {
                WrapDesc::Repeat => WrapMode::Repeat,
                WrapDesc::Mirror => WrapMode::Mirror,
                WrapDesc::Clamp => WrapMode::Clamp,
            };
            let raw = raw.unwrap_or(false);
            let key = (path.clone(), raw, filter, wrap);
            let bitmap = match cache.get(&key) {
                Some(b) => b.clone(),
                None => {
                    let fail = |e: String| src.error(&format!("{at}.file"), e);
                    let (w, h, rgb) = read_bitmap(&path, raw).map_err(fail)?;
                    let texels = rgb.chunks_exact(3).map(Vec3::from_slice).collect();
                    let b = Bitmap::new(w, h, texels, filter, wrap)
                        .map_err(|e| fail(format!("{}: {e}", path.display())))?;
                    if b.max_channel() > 1.0 {
                        return Err(fail(format!(
                            "{}: texel values up to {}: a reflectance texture must lie in [0, 1]",
                            path.display(),
                            b.max_channel()
                        )));
                    }
                    let b = Arc::new(b);
                    cache.insert(key, b.clone());
                    b
                }
            };
            Ok(Texture {
                kind: TextureKind::Bitmap(bitmap),
                to_uv: to_uv(*m)?,
            })
        }
    }
}

/// The linear RGB texels of a PNG or JPEG (decoded from sRGB unless `raw`), OpenEXR or
/// .hdr image: (width, height, RGB row by row from the top).
fn read_bitmap(path: &Path, raw: bool) -> Result<(usize, usize, Vec<f32>), String> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("exr" | "hdr") => super::lights::read_image(path),
        Some("png" | "jpg" | "jpeg") => {
            let image = image::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
            let rgb = image.to_rgb32f();
            let (w, h) = (rgb.width() as usize, rgb.height() as usize);
            let mut v = rgb.into_raw();
            if !raw {
                v.iter_mut().for_each(|c| *c = srgb_to_linear(*c));
            }
            Ok((w, h, v))
        }
        _ => Err(format!(
            "{}: a bitmap texture must be .png, .jpg, .exr or .hdr",
            path.display()
        )),
    }
}

/// The sRGB transfer function undone.
fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}
