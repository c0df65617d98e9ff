//! BSDFs as voltrace materials: `diffuse` (voltrace's Lambertian, which is two-sided;
//! `twosided` around it and the other opaque ones), `conductor` and `roughconductor`
//! (a mirror for material `none`, else voltrace's conductor with eta and k, given or
//! named), `dielectric` and `roughdielectric` (glass, the ratio of the two indices,
//! named ones from Mitsuba's table), `thindielectric` (voltrace's thin glass, the same
//! ratio), `plastic` and `roughplastic` (voltrace's plastic), and `null` (no surface:
//! the shape only bounds a medium).

use crate::error::MitsubaError;
use crate::plugin::{Colour, Plugin};
use voltrace_scene::desc::{DistributionDesc, MaterialDesc, Spectrum, TextureDesc};

/// What a BSDF becomes.
pub(crate) enum Bsdf {
    /// A surface of this material; `two_sided` when the BSDF was wrapped in `twosided`
    /// (or is two-sided by nature).
    Surface {
        /// The material.
        material: MaterialDesc,
        /// Whether Mitsuba shades both sides alike.
        two_sided: bool,
    },
    /// `null`: no surface.
    Null,
}

/// The colour `name` of a BSDF (`default` where absent), or the texture giving it.
fn colour_or_texture(
    p: &Plugin,
    name: &str,
    default: [f32; 3],
) -> Result<(Option<Spectrum>, Option<TextureDesc>), MitsubaError> {
    Ok(match p.colour(name, false)? {
        None => (Some(Spectrum::Rgb(default)), None),
        Some(Colour::Rgb(c)) => (Some(Spectrum::Rgb(c)), None),
        Some(Colour::Texture(t)) => (None, Some(super::texture::texture(t)?)),
    })
}

pub(crate) fn bsdf(p: &Plugin) -> Result<Bsdf, MitsubaError> {
    let kind = p.kind()?;
    let out = match kind {
        "diffuse" => {
            let (albedo, texture) = colour_or_texture(p, "reflectance", [0.5; 3])?;
            Bsdf::Surface {
                material: MaterialDesc::Diffuse {
                    albedo,
                    texture,
                    one_sided: true,
                },
                two_sided: false,
            }
        }
        "twosided" => {
            let mut inner = p.objects("bsdf");
            let (Some(b), None) = (inner.next(), inner.next()) else {
                return Err(p.error("twosided takes one nested <bsdf> (the same on both sides)"));
            };
            match bsdf(b)? {
                Bsdf::Surface {
                    material:
                        material @ (MaterialDesc::Diffuse { .. }
                        | MaterialDesc::Mirror { .. }
                        | MaterialDesc::Conductor { .. }
                        | MaterialDesc::Plastic { .. }),
                    ..
                } => Bsdf::Surface {
                    material,
                    two_sided: true,
                },
                _ => {
                    return Err(b.error(
                        "twosided is supported around diffuse, conductor, roughconductor, \
                         plastic and roughplastic (opaque BSDFs)",
                    ))
                }
            }
        }
        "null" => Bsdf::Null,
        "conductor" | "roughconductor" => {
            let material = p.string("material")?.unwrap_or("none");
            let (specular, texture) = colour_or_texture(p, "specular_reflectance", [1.0; 3])?;
            let explicit = p.prop_element("eta").is_some() || p.prop_element("k").is_some();
            if explicit && material != "none" {
                return Err(p.error("give either (eta, k) or a material, not both (as Mitsuba)"));
            }
            let alpha = roughness(p, kind == "roughconductor")?;
            let material = if explicit || (material == "none" && alpha.is_some()) {
                // Mitsuba's eta 0 and k 1 without them: everything reflects.
                let eta = p.rgb_or("eta", [0.0; 3], true)?;
                let k = p.rgb_or("k", [1.0; 3], true)?;
                MaterialDesc::Conductor {
                    name: None,
                    eta: Some(Spectrum::Rgb(eta)),
                    k: Some(Spectrum::Rgb(k)),
                    albedo: specular,
                    texture,
                    alpha: alpha.map(|a| a.0),
                    distribution: alpha.map(|a| a.1),
                    one_sided: true,
                }
            } else if material == "none" {
                MaterialDesc::Mirror {
                    albedo: specular,
                    texture,
                    one_sided: true,
                }
            } else {
                if voltrace_geometry::named_conductor(material).is_none() {
                    let names: Vec<&str> =
                        voltrace_geometry::CONDUCTORS.iter().map(|c| c.0).collect();
                    return Err(p.prop_element("material").unwrap_or(p.el).error(format!(
                        "\"{material}\" is not one of Mitsuba's conductors ({})",
                        names.join(", ")
                    )));
                }
                MaterialDesc::Conductor {
                    name: Some(material.to_owned()),
                    eta: None,
                    k: None,
                    albedo: specular,
                    texture,
                    alpha: alpha.map(|a| a.0),
                    distribution: alpha.map(|a| a.1),
                    one_sided: true,
                }
            };
            Bsdf::Surface {
                material,
                two_sided: false,
            }
        }
        "dielectric" | "thindielectric" | "roughdielectric" => {
            let int = ior(p, "int_ior", 1.5046)?;
            let ext = ior(p, "ext_ior", 1.000277)?;
            for name in ["specular_reflectance", "specular_transmittance"] {
                if p.rgb_or(name, [1.0; 3], false)? != [1.0; 3] {
                    return Err(p.prop_element(name).unwrap_or(p.el).error(format!(
                        "{name} other than 1 is not supported by voltrace's glass"
                    )));
                }
            }
            let ior = Some((int / ext) as f32);
            let alpha = roughness(p, kind == "roughdielectric")?;
            Bsdf::Surface {
                material: if kind == "thindielectric" {
                    MaterialDesc::ThinGlass { ior, tint: None }
                } else {
                    MaterialDesc::Glass {
                        ior,
                        tint: None,
                        alpha: alpha.map(|a| a.0),
                        distribution: alpha.map(|a| a.1),
                    }
                },
                two_sided: true,
            }
        }
        "plastic" | "roughplastic" => {
            let int = ior(p, "int_ior", 1.49)?;
            let ext = ior(p, "ext_ior", 1.000277)?;
            let alpha = roughness(p, kind == "roughplastic")?;
            let (albedo, texture) = colour_or_texture(p, "diffuse_reflectance", [0.5; 3])?;
            Bsdf::Surface {
                material: MaterialDesc::Plastic {
                    albedo,
                    texture,
                    specular: Some(Spectrum::Rgb(p.rgb_or(
                        "specular_reflectance",
                        [1.0; 3],
                        false,
                    )?)),
                    ior: Some((int / ext) as f32),
                    alpha: alpha.map(|a| a.0),
                    distribution: alpha.map(|a| a.1),
                    nonlinear: p.boolean("nonlinear")?,
                    one_sided: true,
                },
                two_sided: false,
            }
        }
        other => {
            return Err(p.error(format!(
                "bsdf \"{other}\" is not supported yet (supported: diffuse, conductor, \
                 roughconductor, dielectric, roughdielectric, thindielectric, plastic, \
                 roughplastic, twosided around the opaque ones, null)"
            )))
        }
    };
    p.finish()?;
    // Mitsuba's opaque BSDFs shade their front only, unless wrapped in twosided.
    Ok(match out {
        Bsdf::Surface {
            material,
            two_sided,
        } => Bsdf::Surface {
            material: material.with_one_sided(!two_sided),
            two_sided,
        },
        Bsdf::Null => Bsdf::Null,
    })
}

/// A rough BSDF's `alpha` (default 0.1) and `distribution` (default beckmann), as
/// Mitsuba reads them; `None` for a smooth one. `sample_visible` changes only the
/// noise (voltrace draws GGX's visible normals, and Beckmann's by D cos theta).
fn roughness(p: &Plugin, rough: bool) -> Result<Option<(f32, DistributionDesc)>, MitsubaError> {
    if !rough {
        return Ok(None);
    }
    let distribution = match p.string("distribution")?.unwrap_or("beckmann") {
        "beckmann" => DistributionDesc::Beckmann,
        "ggx" => DistributionDesc::Ggx,
        other => {
            return Err(p
                .prop_element("distribution")
                .unwrap_or(p.el)
                .error(format!(
                    "distribution \"{other}\": Mitsuba's are beckmann and ggx"
                )))
        }
    };
    let (u, v) = (p.float("alpha_u")?, p.float("alpha_v")?);
    let alpha = match (u, v) {
        (None, None) => p.float_or("alpha", 0.1)?,
        (Some(u), Some(v)) if u == v && p.prop_element("alpha").is_none() => u,
        _ => {
            return Err(p
                .prop_element("alpha_u")
                .or(p.prop_element("alpha_v"))
                .unwrap_or(p.el)
                .error("anisotropic roughness (alpha_u != alpha_v) is not supported yet"))
        }
    };
    p.boolean("sample_visible")?;
    Ok(Some((alpha as f32, distribution)))
}

/// An index of refraction: a number or a name from Mitsuba's table.
fn ior(p: &Plugin, name: &str, default: f64) -> Result<f64, MitsubaError> {
    if let Some(el) = p.prop_element(name) {
        if el.tag == "string" {
            let v = p.string(name)?.unwrap_or_default();
            return named_ior(v).ok_or_else(|| {
                el.error(format!(
                    "\"{v}\" is not one of Mitsuba's named indices of refraction"
                ))
            });
        }
    }
    p.float_or(name, default)
}

/// Mitsuba's table of named indices of refraction.
fn named_ior(name: &str) -> Option<f64> {
    Some(match name {
        "vacuum" => 1.0,
        "helium" => 1.000036,
        "hydrogen" => 1.000132,
        "air" => 1.000277,
        "carbon dioxide" => 1.00045,
        "water" => 1.3330,
        "acetone" => 1.36,
        "ethanol" => 1.361,
        "carbon tetrachloride" => 1.461,
        "glycerol" => 1.4729,
        "benzene" => 1.501,
        "silicone oil" => 1.52045,
        "bromine" => 1.661,
        "water ice" => 1.31,
        "fused quartz" => 1.458,
        "pyrex" => 1.470,
        "acrylic glass" => 1.49,
        "polypropylene" => 1.49,
        "bk7" => 1.5046,
        "sodium chloride" => 1.544,
        "amber" => 1.55,
        "pet" => 1.5750,
        "diamond" => 2.419,
        _ => return None,
    })
}
