//! Media inside a shape: `homogeneous` (sigma_t times `scale`, albedo) as voltrace's
//! analytic medium over the cube's box (or a sphere's or mesh's, inside the shape),
//! `heterogeneous` with a `gridvolume` (.vol) or
//! `constvolume` sigma_t (times `scale`, voltrace's kappa) over the volume's box, its
//! albedo a constant or a one-channel (grey) or three-channel (RGB, trilinear per
//! channel) grid over the same box; phase functions `isotropic`, `hg` (the same g:
//! positive forward) and `rayleigh`. A sigma_t grid of three channels is an error:
//! voltrace's extinction is grey.
//!
//! Mitsuba's heterogeneous medium exists where the shape's interior and the sigma_t
//! volume's box overlap (its bounding box is the volume's: `[0, 1]^3` under the
//! volume's `to_world`, or the .vol file's own box with `use_grid_bbox`); voltrace's
//! fills the volume's box, cut by the shape (an `inside` region) where the box reaches
//! out of it.

use super::{aligned_box, transform_desc, Mapper};
use crate::error::MitsubaError;
use crate::plugin::{Colour, Plugin};
use crate::xml::Element;
use glam::{DMat4, DVec3};
use voltrace_scene::desc::{
    BoundsDesc, DensityDesc, FileDensity, Layout, MediumDesc, PhaseDesc, SolidDesc, Spectrum,
};

/// What bounds a medium: a cube (placed by its `to_world`), or another closed shape.
pub(crate) enum Bound<'a> {
    /// A cube's `to_world`.
    Cube(&'a DMat4),
    /// A sphere or a mesh.
    Shape(SolidDesc),
}

/// Maps the medium `p`, the interior of a shape bounded by `bound` (placed at
/// `cube_at`), and records which medium it became.
pub(crate) fn medium(
    p: &Plugin,
    bound: Bound<'_>,
    cube_at: &Element,
    m: &mut Mapper,
) -> Result<(), MitsubaError> {
    let kind = p.kind()?;
    let scale = p.float_or("scale", 1.0)?;
    p.boolean("sample_emitters")?;
    p.boolean("has_spectral_extinction")?;
    let phase = match p.object("phase")? {
        None => PhaseDesc::Isotropic,
        Some(ph) => phase(ph)?,
    };
    let desc = match kind {
        "homogeneous" => {
            let sigma_t = grey(p, "sigma_t", p.rgb_or("sigma_t", [1.0; 3], false)?)?;
            let albedo = p.rgb_or("albedo", [0.75; 3], false)?;
            let kappa = (sigma_t * scale) as f32;
            let mut d = match &bound {
                Bound::Cube(cube) => {
                    placed(cube, DVec3::NEG_ONE, DVec3::ONE, cube_at, kappa, None)?
                }
                Bound::Shape(solid) => {
                    // Homogeneous over the shape's bounding box, inside the shape.
                    let mut d = placed(
                        &DMat4::IDENTITY,
                        DVec3::NEG_ONE,
                        DVec3::ONE,
                        cube_at,
                        kappa,
                        None,
                    )?;
                    d.bounds = None;
                    d.inside = Some(solid.clone());
                    d
                }
            };
            d.albedo = Spectrum::Rgb(albedo);
            d.phase = phase;
            d
        }
        "heterogeneous" => {
            let sigma = volume(p, "sigma_t")?;
            let (lo, hi, g) = (sigma.lo, sigma.hi, sigma.to_world);
            // Mitsuba's medium exists where the volume's box and the shape overlap: a
            // volume reaching outside its cube is cut by the cube.
            let inside = match &bound {
                Bound::Shape(solid) => Some(solid.clone()),
                Bound::Cube(cube) => {
                    let inv = cube.inverse();
                    let outside = (0..8).any(|i| {
                        let c = DVec3::new(
                            if i & 1 == 0 { lo.x } else { hi.x },
                            if i & 2 == 0 { lo.y } else { hi.y },
                            if i & 4 == 0 { lo.z } else { hi.z },
                        );
                        inv.transform_point3(g.transform_point3(c))
                            .abs()
                            .max_element()
                            > 1.0 + 1e-4
                    });
                    outside.then(|| cube_solid(cube, cube_at)).transpose()?
                }
            };
            let (value, file) = match &sigma.source {
                Source::Constant(v) => (*v, None),
                Source::File(f) => (1.0, Some(f.clone())),
                Source::RgbConstant(_) => unreachable!("volume() rejects an RGB sigma_t"),
            };
            let mut d = placed(&g, lo, hi, &sigma.at, (value * scale) as f32, file)?;
            d.inside = inside;
            d.phase = phase;
            match p.colour("albedo", false)? {
                None => d.albedo = Spectrum::Scalar(0.75),
                Some(Colour::Rgb(c)) => d.albedo = Spectrum::Rgb(c),
                Some(Colour::Texture(_)) => {
                    let a = volume(p, "albedo")?;
                    match a.source {
                        Source::Constant(v) => d.albedo = Spectrum::Scalar(v as f32),
                        Source::RgbConstant(c) => d.albedo = Spectrum::Rgb(c),
                        Source::File(f) => {
                            if a.to_world != g || a.lo != lo || a.hi != hi {
                                return Err(a.at.error(
                                    "an albedo grid must fill the same box as sigma_t (the same \
                                     to_world, and use_grid_bbox with the same box)",
                                ));
                            }
                            d.albedo = Spectrum::Scalar(1.0);
                            d.albedo_grid = Some(DensityDesc::Vol(FileDensity {
                                file: f,
                                layout: Layout::Auto,
                            }));
                        }
                    }
                }
            }
            d
        }
        other => {
            return Err(p.error(format!(
                "medium \"{other}\" is not supported (supported: homogeneous, heterogeneous)"
            )))
        }
    };
    m.origins
        .add(format!("medium[{}]", m.desc.media.len()), p.el);
    m.media_of
        .push((p.el as *const Element, m.desc.media.len()));
    m.desc.media.push(desc);
    p.finish()
}

/// The closed shape of a cube placed by `to_world`.
pub(crate) fn cube_solid(to_world: &DMat4, at: &Element) -> Result<SolidDesc, MitsubaError> {
    Ok(SolidDesc::Box {
        min: [-1.0; 3],
        max: [1.0; 3],
        transform: Some(transform_desc(to_world, at)?),
    })
}

/// A medium of extinction `kappa` over the local box `[lo, hi]` placed by `to_world`:
/// the world box itself where it stays axis-aligned, else the local box and a transform.
/// `file`: a .vol density; none: constant density 1.
fn placed(
    to_world: &DMat4,
    lo: DVec3,
    hi: DVec3,
    at: &Element,
    kappa: f32,
    file: Option<String>,
) -> Result<MediumDesc, MitsubaError> {
    let (bounds, transform) = match aligned_box(to_world, lo, hi) {
        // An axis flip would mirror the grid: such a box keeps its transform.
        Some((a, b))
            if to_world
                .transform_point3(lo)
                .cmple(to_world.transform_point3(hi))
                .all() =>
        {
            (
                BoundsDesc {
                    min: a.as_vec3().to_array(),
                    max: b.as_vec3().to_array(),
                },
                None,
            )
        }
        _ => (
            BoundsDesc {
                min: lo.as_vec3().to_array(),
                max: hi.as_vec3().to_array(),
            },
            Some(transform_desc(to_world, at)?),
        ),
    };
    let density = match (&file, &transform) {
        (Some(f), _) => DensityDesc::Vol(FileDensity {
            file: f.clone(),
            layout: Layout::Auto,
        }),
        (None, None) => DensityDesc::Homogeneous,
        (None, Some(_)) => DensityDesc::Constant {
            value: 1.0,
            layout: Layout::Auto,
        },
    };
    Ok(MediumDesc {
        kappa,
        albedo: Spectrum::Scalar(0.75),
        phase: PhaseDesc::Isotropic,
        density,
        albedo_grid: None,
        emission: None,
        emission_grid: None,
        temperature_grid: None,
        blackbody_scale: None,
        bounds: Some(bounds),
        transform,
        interpolation: Default::default(),
        detail: None,
        velocity: None,
        inside: None,
        holes: Vec::new(),
    })
}

/// A grey colour's value; RGB extinction is an error.
fn grey(p: &Plugin, name: &str, c: [f32; 3]) -> Result<f64, MitsubaError> {
    if c[0] != c[1] || c[1] != c[2] {
        return Err(p.prop_element(name).unwrap_or(p.el).error(format!(
            "{name} {c:?}: voltrace's extinction is the same in every channel (give one value)"
        )));
    }
    Ok(c[0] as f64)
}

enum Source {
    Constant(f64),
    RgbConstant([f32; 3]),
    File(String),
}

struct Volume {
    source: Source,
    /// A gridvolume's channel count, where its file's header can be read (else the
    /// build reports the file).
    channels: Option<i32>,
    to_world: DMat4,
    lo: DVec3,
    hi: DVec3,
    at: Element,
}

/// The volume `name` of a heterogeneous medium: `gridvolume`, `constvolume` or a
/// constant (a constvolume over the unit cube).
fn volume(p: &Plugin, name: &str) -> Result<Volume, MitsubaError> {
    let unit = (DVec3::ZERO, DVec3::ONE);
    let v = match p.colour(name, false)? {
        None if name == "sigma_t" => {
            return Ok(Volume {
                source: Source::Constant(1.0),
                channels: None,
                to_world: DMat4::IDENTITY,
                lo: unit.0,
                hi: unit.1,
                at: p.el.clone(),
            })
        }
        None => return Err(p.error(format!("missing {name}"))),
        Some(Colour::Rgb(c)) => {
            let at = p.prop_element(name).unwrap_or(p.el).clone();
            let source = if c[0] == c[1] && c[1] == c[2] {
                Source::Constant(c[0] as f64)
            } else {
                Source::RgbConstant(c)
            };
            return Ok(Volume {
                source,
                channels: None,
                to_world: DMat4::IDENTITY,
                lo: unit.0,
                hi: unit.1,
                at,
            });
        }
        Some(Colour::Texture(v)) => v,
    };
    if v.class() != "volume" {
        return Err(v.used_at.error(format!(
            "{name} of a heterogeneous medium must be a <volume>"
        )));
    }
    let to_world = v.transform("to_world")?.unwrap_or(DMat4::IDENTITY);
    let kind = v.kind()?;
    let out = match kind {
        "constvolume" => {
            let c = v.rgb_or("value", [1.0; 3], false)?;
            let source = if c[0] == c[1] && c[1] == c[2] {
                Source::Constant(c[0] as f64)
            } else {
                Source::RgbConstant(c)
            };
            Volume {
                source,
                channels: None,
                to_world,
                lo: unit.0,
                hi: unit.1,
                at: v.el.clone(),
            }
        }
        "gridvolume" => {
            let file = v.file("filename")?.ok_or_else(|| {
                v.error("gridvolume needs <string name=\"filename\"> (a .vol file)")
            })?;
            if let Some(f) = v.string("filter_type")? {
                if f != "trilinear" {
                    return Err(v.error(format!(
                        "filter_type \"{f}\": voltrace interpolates trilinearly only"
                    )));
                }
            }
            if let Some(w) = v.string("wrap_mode")? {
                if w != "clamp" {
                    return Err(v.error(format!("wrap_mode \"{w}\": only clamp is supported")));
                }
            }
            v.boolean("raw")?;
            let (lo, hi) = if v.boolean("use_grid_bbox")? == Some(true) {
                vol_box(&file).map_err(|e| v.error(e))?
            } else {
                unit
            };
            Volume {
                channels: vol_channels(&file),
                source: Source::File(file.to_string_lossy().into_owned()),
                to_world,
                lo,
                hi,
                at: v.el.clone(),
            }
        }
        other => {
            return Err(v.error(format!(
                "volume \"{other}\" is not supported (supported: gridvolume, constvolume)"
            )))
        }
    };
    v.finish()?;
    if name == "sigma_t" {
        if let Source::RgbConstant(c) = out.source {
            return Err(out.at.error(format!(
                "sigma_t {c:?}: voltrace's extinction is the same in every channel"
            )));
        }
        if let Some(c) = out.channels.filter(|&c| c != 1) {
            return Err(out.at.error(format!(
                "sigma_t: a {c}-channel .vol: voltrace's extinction is the same in every \
                 channel (give a one-channel grid)"
            )));
        }
    } else if let Some(c) = out.channels.filter(|&c| c != 1 && c != 3) {
        return Err(out.at.error(format!(
            "{name}: a {c}-channel .vol: an albedo grid has one channel (grey) or three (RGB)"
        )));
    }
    Ok(out)
}

/// The channel count a .vol file's header declares; `None` where the file or its
/// header cannot be read (voltrace's build then says why, naming the file).
fn vol_channels(path: &std::path::Path) -> Option<i32> {
    use std::io::Read;
    let mut head = [0u8; 24];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .ok()?;
    (&head[..3] == b"VOL").then(|| i32::from_le_bytes(head[20..24].try_into().unwrap()))
}

/// The box a .vol file's header declares.
fn vol_box(path: &std::path::Path) -> Result<(DVec3, DVec3), String> {
    use std::io::Read;
    let mut head = [0u8; 48];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .map_err(|e| format!("{}: cannot read the .vol header: {e}", path.display()))?;
    if &head[..3] != b"VOL" {
        return Err(format!("{}: not a .vol file", path.display()));
    }
    let f = |i: usize| f32::from_le_bytes(head[24 + 4 * i..28 + 4 * i].try_into().unwrap()) as f64;
    Ok((DVec3::new(f(0), f(1), f(2)), DVec3::new(f(3), f(4), f(5))))
}

fn phase(p: &Plugin) -> Result<PhaseDesc, MitsubaError> {
    let out = match p.kind()? {
        "isotropic" => PhaseDesc::Isotropic,
        "rayleigh" => PhaseDesc::Rayleigh,
        "hg" => PhaseDesc::Hg {
            g: p.float_or("g", 0.8)? as f32,
        },
        other => {
            return Err(p.error(format!(
                "phase \"{other}\" is not supported (supported: isotropic, hg, rayleigh)"
            )))
        }
    };
    p.finish()?;
    Ok(out)
}
