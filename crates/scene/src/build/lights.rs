//! `[[light]]`: directional and point lights.

use crate::checks::{colour, finite, non_negative, vec3};
use crate::desc::LightDesc;
use crate::error::{SceneError, Source};
use glam::Vec3;
use voltrace_media::{DirectionalLight, Light, PointLight};

/// The light `l`, whose table is at `at` (`light[2]`).
pub(crate) fn light(l: &LightDesc, src: &Source, at: &str) -> Result<Light, SceneError> {
    match *l {
        LightDesc::Directional {
            direction,
            irradiance,
            color,
        } => {
            let color = colour(src, &format!("{at}.color"), color)?;
            finite(src, &format!("{at}.direction"), &direction)?;
            let direction = vec3(direction).normalize_or_zero();
            if direction == Vec3::ZERO {
                return Err(src.error(&format!("{at}.direction"), "must not be zero"));
            }
            let e = non_negative(src, &format!("{at}.irradiance"), irradiance)?;
            Ok(Light::Directional(DirectionalLight {
                direction,
                irradiance: color * e,
            }))
        }
        LightDesc::Point {
            position,
            intensity,
            color,
        } => {
            let color = colour(src, &format!("{at}.color"), color)?;
            finite(src, &format!("{at}.position"), &position)?;
            let i = non_negative(src, &format!("{at}.intensity"), intensity)?;
            Ok(Light::Point(PointLight {
                position: vec3(position),
                intensity: color * i,
            }))
        }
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
    fn wrong_keys_are_parse_errors_at_their_line() {
        for (table, want) in [
            ("type = \"directional\"\ndirection = [0, 0, 1]\nintensity = 2", "s.toml:7: light[0].intensity: unknown field `intensity`, expected one of `direction`, `irradiance`, `color`"),
            ("type = \"point\"", "s.toml:4: light[0]: missing field `position`"),
            ("type = \"spot\"", "s.toml:5: light[0].type: unknown variant `spot`, expected `directional` or `point`"),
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
