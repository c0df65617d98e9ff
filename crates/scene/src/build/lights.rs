//! `[[light]]`: directional and point lights.

use crate::checks::{colour, finite, non_negative, vec3};
use crate::desc::LightDesc;
use crate::error::{SceneError, Source};
use glam::Vec3;
use voltrace_media::{DirectionalLight, Light, PointLight};

/// The light `l`, whose table is at `at` (`light[2]`).
pub(crate) fn light(l: &LightDesc, src: &Source, at: &str) -> Result<Light, SceneError> {
    let color = colour(src, &format!("{at}.color"), l.color)?;
    let only = |present: bool, key: &str, kind: &str| {
        if present {
            Err(src.error(
                &format!("{at}.{key}"),
                format!("does not apply to a {kind} light"),
            ))
        } else {
            Ok(())
        }
    };
    match l.kind.as_str() {
        "directional" => {
            only(l.position.is_some(), "position", "directional")?;
            only(
                l.intensity.is_some(),
                "intensity",
                "directional (use irradiance)",
            )?;
            let Some(d) = l.direction else {
                return Err(src.error(at, "a directional light needs direction (toward the light)"));
            };
            finite(src, &format!("{at}.direction"), &d)?;
            let direction = vec3(d).normalize_or_zero();
            if direction == Vec3::ZERO {
                return Err(src.error(&format!("{at}.direction"), "must not be zero"));
            }
            let e = non_negative(
                src,
                &format!("{at}.irradiance"),
                l.irradiance.unwrap_or(1.0),
            )?;
            Ok(Light::Directional(DirectionalLight {
                direction,
                irradiance: color * e,
            }))
        }
        "point" => {
            only(l.direction.is_some(), "direction", "point")?;
            only(
                l.irradiance.is_some(),
                "irradiance",
                "point (use intensity)",
            )?;
            let Some(p) = l.position else {
                return Err(src.error(at, "a point light needs position"));
            };
            finite(src, &format!("{at}.position"), &p)?;
            let i = non_negative(src, &format!("{at}.intensity"), l.intensity.unwrap_or(1.0))?;
            Ok(Light::Point(PointLight {
                position: vec3(p),
                intensity: color * i,
            }))
        }
        other => Err(src.error(
            &format!("{at}.type"),
            format!("\"{other}\": expected \"directional\" or \"point\""),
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
        light(&desc.lights[0], &source(&text), "light[0]").map_err(|e| e.to_string())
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
                irradiance: Vec3::new(3.0, 1.5, 0.0)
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
    fn mistakes_name_their_key_and_line() {
        let e = light_of("type = \"directional\"\ndirection = [0, 0, 0]").unwrap_err();
        assert_eq!(e, "s.toml:6: light[0].direction: must not be zero");
        let e =
            light_of("type = \"directional\"\ndirection = [0, 0, 1]\nintensity = 2").unwrap_err();
        assert!(
            e.starts_with("s.toml:7: light[0].intensity: does not apply to a directional"),
            "{e}"
        );
        let e = light_of("type = \"point\"").unwrap_err();
        assert_eq!(e, "s.toml:4: light[0]: a point light needs position");
        let e = light_of("type = \"point\"\nposition = [0, 0, 0]\nintensity = -1").unwrap_err();
        assert!(e.starts_with("s.toml:7: light[0].intensity: -1"), "{e}");
        let e = light_of("type = \"spot\"").unwrap_err();
        assert!(
            e.starts_with("s.toml:5: light[0].type: \"spot\": expected"),
            "{e}"
        );
        let e = light_of("type = \"point\"\nposition = [0, 0, 0]\ncolor = -1").unwrap_err();
        assert!(e.starts_with("s.toml:7: light[0].color: "), "{e}");
    }
}
