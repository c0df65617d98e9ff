//! The validators every part of a scene shares: finite numbers, non-negative values,
//! colours. A leaf: it uses nothing of the crate but its error and description types.

use crate::desc::Spectrum;
use crate::error::{SceneError, Source};
use glam::Vec3;

/// A scene file's `[x, y, z]` as a vector.
pub(crate) fn vec3(v: [f32; 3]) -> Vec3 {
    Vec3::from_array(v)
}

/// Every value of `v` (the value of `key`) is finite.
pub(crate) fn finite(src: &Source, key: &str, v: &[f32]) -> Result<(), SceneError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(src.error(key, format!("{v:?}: values must be finite")))
    }
}

/// The largest coordinate of a position in the scene: beyond it an f32 position keeps
/// fewer than 1e-5 scene units of precision, and ray distances square to overflow.
pub(crate) const MAX_COORDINATE: f32 = 1e12;

/// The smallest side of a medium's box and the smallest factor of a scale: below it the
/// voxels' inverse sizes overflow.
pub(crate) const MIN_SIZE: f32 = 1e-9;

/// Every value of `v` (a position, the value of `key`) is finite and at most
/// [`MAX_COORDINATE`] in magnitude.
pub(crate) fn position(src: &Source, key: &str, v: &[f32]) -> Result<(), SceneError> {
    finite(src, key, v)?;
    if v.iter().all(|x| x.abs() <= MAX_COORDINATE) {
        Ok(())
    } else {
        Err(src.error(
            key,
            format!(
                "{v:?}: farther than {MAX_COORDINATE:e} from the origin, where 32-bit \
                 coordinates lose their precision"
            ),
        ))
    }
}

/// `v` (the value of `key`) is finite and >= 0.
pub(crate) fn non_negative(src: &Source, key: &str, v: f32) -> Result<f32, SceneError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(src.error(key, format!("{v}: must be finite and >= 0")))
    }
}

/// A colour (the value of `key`): every channel finite and >= 0.
pub(crate) fn colour(src: &Source, key: &str, s: Spectrum) -> Result<Vec3, SceneError> {
    let c = vec3(s.rgb());
    if c.is_finite() && c.cmpge(Vec3::ZERO).all() {
        Ok(c)
    } else {
        Err(src.error(key, format!("{c:?}: must be finite and >= 0")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    const TEXT: &str = "[medium]\nkappa = -1\ncolor = [1, -1, 0]\n";

    fn src() -> Source<'static> {
        Source {
            file: Path::new("s.toml"),
            text: TEXT,
        }
    }

    #[test]
    fn good_values_pass() {
        let s = src();
        assert!(finite(&s, "medium.kappa", &[1.0, -2.0]).is_ok());
        assert_eq!(non_negative(&s, "medium.kappa", 0.0).unwrap(), 0.0);
        assert_eq!(
            colour(&s, "medium.color", Spectrum::Scalar(0.5)).unwrap(),
            Vec3::splat(0.5)
        );
        assert_eq!(vec3([1.0, 2.0, 3.0]), Vec3::new(1.0, 2.0, 3.0));
    }

    #[test]
    fn bad_values_are_located_at_their_key() {
        let s = src();
        assert_eq!(
            finite(&s, "medium.kappa", &[f32::NAN])
                .unwrap_err()
                .to_string(),
            "s.toml:2: medium.kappa: [NaN]: values must be finite"
        );
        assert_eq!(
            non_negative(&s, "medium.kappa", -1.0)
                .unwrap_err()
                .to_string(),
            "s.toml:2: medium.kappa: -1: must be finite and >= 0"
        );
        assert!(non_negative(&s, "medium.kappa", f32::INFINITY).is_err());
        assert_eq!(
            colour(&s, "medium.color", Spectrum::Rgb([1.0, -1.0, 0.0]))
                .unwrap_err()
                .to_string(),
            "s.toml:3: medium.color: Vec3(1.0, -1.0, 0.0): must be finite and >= 0"
        );
    }
}
