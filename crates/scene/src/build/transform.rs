//! `transform = { scale, rotate, translate }`: a placement in the world.

use crate::checks::{position, vec3, MIN_SIZE};
use crate::desc::TransformDesc;
use crate::error::{SceneError, Source};
use glam::{Affine3A, Quat, Vec3};

/// The transform at `key`: scale, then rotate, then translate.
pub(crate) fn transform(
    t: &TransformDesc,
    src: &Source,
    key: &str,
) -> Result<Affine3A, SceneError> {
    let scale = match t.scale {
        None => Vec3::ONE,
        Some(s) => vec3(s.rgb()),
    };
    let range = MIN_SIZE..=1.0 / MIN_SIZE;
    if !scale.to_array().iter().all(|s| range.contains(&s.abs())) {
        return Err(src.error(
            &format!("{key}.scale"),
            format!(
                "{:?}: each factor's magnitude must lie in [{:e}, {:e}]",
                scale.to_array(),
                range.start(),
                range.end()
            ),
        ));
    }
    let rotation = match t.rotate {
        None => Quat::IDENTITY,
        Some(r) => {
            let axis = vec3(r.axis).normalize_or_zero();
            if axis == Vec3::ZERO || !r.degrees.is_finite() {
                return Err(src.error(
                    &format!("{key}.rotate"),
                    "axis must be non-zero and degrees finite",
                ));
            }
            Quat::from_axis_angle(axis, r.degrees.to_radians())
        }
    };
    let translate = vec3(t.translate.unwrap_or([0.0; 3]));
    position(src, &format!("{key}.translate"), &translate.to_array())?;
    Ok(Affine3A::from_scale_rotation_translation(
        scale, rotation, translate,
    ))
}

/// A transform whose axes stay orthogonal, `t = rigid * scale` (rotation or reflection,
/// and translation, after a per-axis scale): the two parts, when the scale is not 1.
/// A medium's box takes the scale and its transform stays rigid, which integrators
/// that work in medium space (p1) need. `None` for a shear or no scale.
pub(crate) fn split_scale(t: &Affine3A) -> Option<(Affine3A, Vec3)> {
    let m = t.matrix3;
    let cols = [
        Vec3::from(m.x_axis),
        Vec3::from(m.y_axis),
        Vec3::from(m.z_axis),
    ];
    let s = Vec3::from_array(cols.map(|c| c.length()));
    let orthogonal =
        (0..3).all(|i| (0..3).all(|j| i == j || cols[i].dot(cols[j]).abs() <= 1e-6 * s[i] * s[j]));
    if !orthogonal || s.min_element() <= 0.0 || (s - Vec3::ONE).abs().max_element() <= 1e-6 {
        return None;
    }
    let rotation = glam::Mat3::from_cols(cols[0] / s.x, cols[1] / s.y, cols[2] / s.z);
    Some((
        Affine3A::from_mat3_translation(rotation, t.translation.into()),
        s,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::tests::{desc_of, source};

    fn transform_of(t: &str) -> Result<Affine3A, String> {
        let text = format!(
            "{}\n[[medium]]\ndensity = {{ type = \"constant\" }}\ntransform = {t}\n",
            crate::build::tests::MINIMAL
        );
        let desc = desc_of(&text);
        let t = desc.media[0].transform.as_ref().unwrap();
        transform(t, &source(&text), "medium[0].transform").map_err(|e| e.to_string())
    }

    #[test]
    fn scale_then_rotate_then_translate() {
        let m = transform_of(
            "{ scale = 2.0, rotate = { axis = [0, 0, 1], degrees = 90 }, translate = [10, 0, 0] }",
        )
        .unwrap();
        // (x, y, z) -> (10 - 2y, 2x, 2z)
        let p = m.transform_point3(Vec3::new(1.0, 1.0, 1.0));
        assert!((p - Vec3::new(8.0, 2.0, 2.0)).length() < 1e-5, "{p}");
        assert_eq!(transform_of("{}").unwrap(), Affine3A::IDENTITY);
    }

    #[test]
    fn an_orthogonal_transform_splits_into_a_rigid_part_after_a_scale() {
        let t = transform_of("{ scale = [2, 3, 0.5], rotate = { axis = [0, 0, 1], degrees = 90 }, translate = [10, 0, 0] }")
            .unwrap();
        let (rigid, s) = split_scale(&t).unwrap();
        assert!((s - Vec3::new(2.0, 3.0, 0.5)).length() < 1e-6, "{s}");
        assert!((rigid.matrix3.determinant() - 1.0).abs() < 1e-6);
        let p = Vec3::new(0.3, -0.7, 1.1);
        let back = rigid.transform_point3(p * s);
        assert!((back - t.transform_point3(p)).length() < 1e-5, "{back}");
        assert_eq!(
            split_scale(&transform_of("{ translate = [1, 2, 3] }").unwrap()),
            None
        );
    }

    #[test]
    fn bad_parts_name_their_key() {
        let e = transform_of("{ scale = [1, 0, 1] }").unwrap_err();
        assert!(
            e.contains(":7: medium[0].transform.scale: [1.0, 0.0, 1.0]: each factor's magnitude must lie in [1e-9, 1e9]"),
            "{e}"
        );
        let e = transform_of("{ rotate = { axis = [0, 0, 0], degrees = 3 } }").unwrap_err();
        assert!(
            e.contains("medium[0].transform.rotate: axis must be non-zero"),
            "{e}"
        );
        let e = transform_of("{ translate = [1, nan, 0] }").unwrap_err();
        assert!(
            e.contains("medium[0].transform.translate: ") && e.contains("finite"),
            "{e}"
        );
    }
}
