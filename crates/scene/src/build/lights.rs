//! `[[light]]`: directional, point, spot, sky, environment map and sun_sky lights.

use crate::checks::{colour, finite, non_negative, position as position_check, vec3};
use crate::desc::{LightDesc, Spectrum};
use crate::error::{SceneError, Source};
use glam::{Quat, Vec3};
use std::path::Path;
use std::sync::Arc;
use voltrace_media::{
    DirectionalLight, Envmap, Light, PointLight, SpotLight, SunSky, UniformSky, MAX_STRENGTH,
};

/// The lights of the table `l` at `at` (`light[2]`): one, or two for `sun_sky` (the
/// sky as an environment map and the sun). Relative files are taken from `base`.
pub(crate) fn light(
    l: &LightDesc,
    src: &Source,
    at: &str,
    base: &Path,
) -> Result<Vec<Light>, SceneError> {
    let key = |k: &str| format!("{at}.{k}");
    match *l {
        LightDesc::Directional {
            direction,
            irradiance,
            color,
            temperature,
            angle,
        } => {
            let color = light_colour(src, at, color, temperature)?;
            let direction = unit(src, &key("direction"), direction)?;
            let e = non_negative(src, &key("irradiance"), irradiance)?;
            if !(angle.is_finite() && (0.0..180.0).contains(&angle)) {
                return Err(src.error(
                    &key("angle"),
                    format!("{angle}: must be in [0, 180) degrees"),
                ));
            }
            Ok(vec![Light::Directional(DirectionalLight {
                direction,
                irradiance: strength(src, &key("irradiance"), color * e)?,
                cos_half_angle: (angle.to_radians() / 2.0).cos(),
            })])
        }
        LightDesc::Point {
            position,
            intensity,
            color,
            temperature,
        } => {
            let color = light_colour(src, at, color, temperature)?;
            position_check(src, &key("position"), &position)?;
            let i = non_negative(src, &key("intensity"), intensity)?;
            Ok(vec![Light::Point(PointLight {
                position: vec3(position),
                intensity: strength(src, &key("intensity"), color * i)?,
            })])
        }
        LightDesc::Spot {
            position,
            to,
            intensity,
            color,
            temperature,
            angle,
            falloff,
        } => {
            let color = light_colour(src, at, color, temperature)?;
            position_check(src, &key("position"), &position)?;
            position_check(src, &key("to"), &to)?;
            let axis = (vec3(to) - vec3(position)).normalize_or_zero();
            if axis == Vec3::ZERO {
                return Err(src.error(&key("to"), "must differ from position"));
            }
            let i = non_negative(src, &key("intensity"), intensity)?;
            if !(angle.is_finite() && angle > 0.0 && angle <= 180.0) {
                return Err(src.error(
                    &key("angle"),
                    format!("{angle}: must be in (0, 180] degrees"),
                ));
            }
            if !(falloff.is_finite() && (0.0..=angle).contains(&falloff)) {
                return Err(src.error(
                    &key("falloff"),
                    format!("{falloff}: must be in [0, angle = {angle}] degrees"),
                ));
            }
            Ok(vec![Light::Spot(SpotLight {
                position: vec3(position),
                intensity: strength(src, &key("intensity"), color * i)?,
                axis,
                cos_edge: angle.to_radians().cos(),
                cos_falloff_start: (angle - falloff).to_radians().cos(),
            })])
        }
        LightDesc::Sky {
            radiance,
            color,
            temperature,
            upper_hemisphere,
            up,
        } => {
            let color = light_colour(src, at, color, temperature)?;
            let l = non_negative(src, &key("radiance"), radiance)?;
            let up = unit(src, &key("up"), up)?;
            Ok(vec![Light::Sky(UniformSky::new(
                strength(src, &key("radiance"), color * l)?,
                upper_hemisphere.then_some(up),
            ))])
        }
        LightDesc::Envmap {
            ref file,
            scale,
            up,
            rotation,
        } => {
            let up = unit(src, &key("up"), up)?;
            finite(src, &key("rotation"), &[rotation])?;
            let to_world =
                Quat::from_rotation_arc(Vec3::Y, up) * Quat::from_rotation_y(rotation.to_radians());
            let path = base.join(file);
            let (w, h, rgb) = read_image(&path).map_err(|e| src.error(&key("file"), e))?;
            let map = Envmap::new(w, h, &rgb, scale, to_world).map_err(|e| {
                let k = if matches!(e, voltrace_media::EnvmapError::BadScale(_)) {
                    "scale"
                } else {
                    "file"
                };
                src.error(&key(k), format!("{}: {e}", path.display()))
            })?;
            Ok(vec![Light::Envmap(Arc::new(map))])
        }
        LightDesc::SunSky {
            direction,
            turbidity,
            ground_albedo,
            scale,
            up,
        } => {
            let direction = unit(src, &key("direction"), direction)?;
            let up = unit(src, &key("up"), up)?;
            let model =
                SunSky::new(direction, up, turbidity, ground_albedo, scale).map_err(|e| {
                    use voltrace_media::SunSkyError as E;
                    let k = match e {
                        E::Turbidity(_) => "turbidity",
                        E::GroundAlbedo(_) => "ground_albedo",
                        E::SunBelowHorizon(_) => "direction",
                        E::Scale(_) => "scale",
                    };
                    src.error(&key(k), e)
                })?;
            let (sky, sun) = model.lights();
            Ok(vec![Light::Envmap(Arc::new(sky)), Light::Directional(sun)])
        }
    }
}

/// `v` (a light's value times its colour, at `key`) if every channel is at most
/// [`MAX_STRENGTH`]: beyond it a pixel's sums overflow f32.
fn strength(src: &Source, key: &str, v: Vec3) -> Result<Vec3, SceneError> {
    if v.is_finite() && v.max_element() <= MAX_STRENGTH {
        Ok(v)
    } else {
        Err(src.error(
            key,
            format!(
                "times the colour reaches {:e}: must be at most {MAX_STRENGTH:e}, beyond which a pixel's sums overflow",
                v.max_element()
            ),
        ))
    }
}

/// `color` times the blackbody colour of `temperature` kelvin (luminance 1) if given.
fn light_colour(
    src: &Source,
    at: &str,
    color: Spectrum,
    temperature: Option<f32>,
) -> Result<Vec3, SceneError> {
    let color = colour(src, &format!("{at}.color"), color)?;
    let Some(t) = temperature else {
        return Ok(color);
    };
    if !(t.is_finite() && (1000.0..=40_000.0).contains(&t)) {
        return Err(src.error(
            &format!("{at}.temperature"),
            format!("{t}: must be in [1000, 40000] kelvin"),
        ));
    }
    Ok(color * temperature_colour(t))
}

/// Linear sRGB of a blackbody at `t` kelvin, scaled to luminance 1.
pub(crate) fn temperature_colour(t: f32) -> Vec3 {
    let c = voltrace_core::blackbody::blackbody_rgb(t as f64);
    c / (0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z)
}

/// The unit vector along `v` (finite, non-zero) at `key`.
fn unit(src: &Source, key: &str, v: [f32; 3]) -> Result<Vec3, SceneError> {
    finite(src, key, &v)?;
    let u = vec3(v).normalize_or_zero();
    if u == Vec3::ZERO {
        return Err(src.error(key, "must not be zero"));
    }
    Ok(u)
}

/// The RGB texels of an OpenEXR or Radiance .hdr image: (width, height, RGB).
pub(super) fn read_image(path: &Path) -> Result<(usize, usize, Vec<f32>), String> {
    if !path.exists() {
        return Err(format!("{}: no such file", path.display()));
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("exr") => {
            let (w, h, rgba) = voltrace_image::read_exr_rgba(path).map_err(|e| e.to_string())?;
            let rgb = rgba
                .chunks_exact(4)
                .flat_map(|c| [c[0], c[1], c[2]])
                .collect();
            Ok((w, h, rgb))
        }
        Some("hdr") => voltrace_image::read_hdr_rgb(path).map_err(|e| e.to_string()),
        _ => Err(format!(
            "{}: an environment map must be .exr or .hdr",
            path.display()
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::tests::{desc_of, source, MINIMAL};

    fn light_of(table: &str) -> Result<Light, String> {
        let text = format!("{MINIMAL}[[light]]\n{table}\n");
        let desc = desc_of(&text);
        light(&desc.lights[0], &source(&text), "light[0]", Path::new("."))
            .map(|mut l| l.remove(0))
            .map_err(|e| e.to_string())
    }

    #[test]
    fn directional_and_point_lights_build() {
        let l = light_of(
            "type = \"directional\"\ndirection = [0, 0, 2]\nirradiance = 3\ncolor = [1, 0.5, 0]",
        )
        .unwrap();
        assert_eq!(
            l,
            Light::Directional(DirectionalLight {
                direction: Vec3::Z,
                irradiance: Vec3::new(3.0, 1.5, 0.0),
                cos_half_angle: 1.0
            })
        );
        let l = light_of("type = \"point\"\nposition = [1, 2, 3]").unwrap();
        assert_eq!(
            l,
            Light::Point(PointLight {
                position: Vec3::new(1.0, 2.0, 3.0),
                intensity: Vec3::ONE
            })
        );
    }

    #[test]
    fn lights_too_strong_for_the_film_are_errors() {
        for (table, want) in [
            (
                "type = \"directional\"\ndirection = [0, 0, 1]\nirradiance = 3e38\ncolor = 3e38",
                "light[0].irradiance: times the colour reaches inf: must be at most 1e15",
            ),
            (
                "type = \"sky\"\nradiance = 1e20",
                "light[0].radiance: times the colour reaches 1e20: must be at most 1e15",
            ),
            (
                "type = \"point\"\nposition = [0, 0, 1]\nintensity = 1e16",
                "light[0].intensity: times the colour reaches 1e16: must be at most 1e15",
            ),
        ] {
            let e = light_of(table).unwrap_err();
            assert!(e.contains(want), "{table}:\n{e}");
        }
        assert!(
            light_of("type = \"directional\"\ndirection = [0, 0, 1]\nirradiance = 1e15").is_ok()
        );
    }

    #[test]
    fn wrong_keys_are_parse_errors_at_their_line() {
        for (table, want) in [
            ("type = \"directional\"\ndirection = [0, 0, 1]\nintensity = 2", "s.toml:7: light[0].intensity: unknown field `intensity`, expected one of `direction`, `irradiance`, `color`, `temperature`, `angle`"),
            ("type = \"point\"", "s.toml:4: light[0]: missing field `position`"),
            ("type = \"spot\"\nposition = [0, 0, 1]", "s.toml:4: light[0]: missing field `to`"),
            ("type = \"area\"", "s.toml:5: light[0].type: unknown variant `area`, expected one of `directional`, `point`, `spot`, `sky`, `envmap`, `sun_sky`"),
            ("type = \"envmap\"", "s.toml:4: light[0]: missing field `file`"),
        ] {
            let text = format!("{MINIMAL}[[light]]\n{table}\n");
            let e = crate::parse(&text, "s.toml".as_ref()).unwrap_err().to_string();
            assert_eq!(e, want, "{table}");
        }
    }

    #[test]
    fn mistakes_name_their_key_and_line() {
        let e = light_of("type = \"directional\"\ndirection = [0, 0, 0]").unwrap_err();
        assert_eq!(e, "s.toml:6: light[0].direction: must not be zero");
        let e = light_of("type = \"point\"\nposition = [0, 0, 0]\nintensity = -1").unwrap_err();
        assert!(e.starts_with("s.toml:7: light[0].intensity: -1"), "{e}");
        let e = light_of("type = \"point\"\nposition = [0, 0, 0]\ncolor = -1").unwrap_err();
        assert!(e.starts_with("s.toml:7: light[0].color: "), "{e}");
    }
}
