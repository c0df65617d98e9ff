//! BSDFs as voltrace materials: `diffuse` (voltrace's Lambertian, which is two-sided;
//! `twosided` around it), `conductor` with material `none` (a mirror), `dielectric`
//! (glass, the ratio of the two indices, named ones from Mitsuba's table),
//! `thindielectric` (voltrace's thin glass, the same ratio), and `null`
//! (no surface: the shape only bounds a medium).

use crate::error::MitsubaError;
use crate::plugin::Plugin;
use voltrace_scene::desc::{MaterialDesc, Spectrum};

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

pub(crate) fn bsdf(p: &Plugin) -> Result<Bsdf, MitsubaError> {
    let kind = p.kind()?;
    let out = match kind {
        "diffuse" => Bsdf::Surface {
            material: MaterialDesc::Diffuse {
                albedo: Some(Spectrum::Rgb(p.rgb_or("reflectance", [0.5; 3], false)?)),
            },
            two_sided: false,
        },
        "twosided" => {
            let mut inner = p.objects("bsdf");
            let (Some(b), None) = (inner.next(), inner.next()) else {
                return Err(p.error("twosided takes one nested <bsdf> (the same on both sides)"));
            };
            match bsdf(b)? {
                Bsdf::Surface {
                    material: material @ MaterialDesc::Diffuse { .. },
                    ..
                } => Bsdf::Surface {
                    material,
                    two_sided: true,
                },
                _ => return Err(b.error("twosided is supported around diffuse only")),
            }
        }
        "null" => Bsdf::Null,
        "conductor" => {
            let material = p.string("material")?.unwrap_or("none");
            if material != "none" {
                return Err(p.error(format!(
                    "conductor material \"{material}\": only \"none\" (a perfect mirror) is supported"
                )));
            }
            Bsdf::Surface {
                material: MaterialDesc::Mirror {
                    albedo: Some(Spectrum::Rgb(p.rgb_or(
                        "specular_reflectance",
                        [1.0; 3],
                        false,
                    )?)),
                },
                two_sided: true,
            }
        }
        "dielectric" | "thindielectric" => {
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
            Bsdf::Surface {
                material: if kind == "dielectric" {
                    MaterialDesc::Glass { ior, tint: None }
                } else {
                    MaterialDesc::ThinGlass { ior, tint: None }
                },
                two_sided: true,
            }
        }
        other => {
            return Err(p.error(format!(
                "bsdf \"{other}\" is not supported yet (supported: diffuse, twosided around \
                 diffuse, conductor with material none, dielectric, thindielectric, null)"
            )))
        }
    };
    p.finish()?;
    Ok(out)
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
