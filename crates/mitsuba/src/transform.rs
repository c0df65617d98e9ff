//! `<transform>`: `translate`, `scale`, `rotate`, `matrix` and `lookat`, each applied
//! after the ones before it (left-multiplied), as in Mitsuba; and the split of an
//! affine matrix into voltrace's scale, rotation and translation.

use crate::error::MitsubaError;
use crate::xml::Element;
use glam::{DMat3, DMat4, DQuat, DVec3, DVec4};

/// The numbers of a comma- or space-separated list.
pub fn numbers(e: &Element, text: &str) -> Result<Vec<f64>, MitsubaError> {
    text.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| e.error(format!("\"{s}\" is not a finite number")))
        })
        .collect()
}

/// `x`, `y`, `z` attributes (missing ones `fill`; with no fill, required) or
/// `value="x, y, z"`.
pub fn xyz(e: &Element, fill: Option<f64>) -> Result<DVec3, MitsubaError> {
    if let Some(v) = e.attr("value") {
        let n = numbers(e, v)?;
        return match n[..] {
            [x, y, z] => Ok(DVec3::new(x, y, z)),
            _ => Err(e.error(format!("value=\"{v}\": expected three numbers"))),
        };
    }
    let mut out = [0.0; 3];
    for (i, k) in ["x", "y", "z"].into_iter().enumerate() {
        out[i] = match (e.attr(k), fill) {
            (Some(s), _) => *numbers(e, s)?
                .first()
                .ok_or_else(|| e.error(format!("{k}=\"{s}\" is not a number")))?,
            (None, Some(f)) => f,
            (None, None) => {
                return Err(e.error(format!("missing attribute `{k}` (or value=\"x, y, z\")")))
            }
        };
    }
    Ok(DVec3::from_array(out))
}

fn point_attr(e: &Element, name: &str) -> Result<DVec3, MitsubaError> {
    let v = e.required(name)?;
    match numbers(e, v)?[..] {
        [x, y, z] => Ok(DVec3::new(x, y, z)),
        _ => Err(e.error(format!("{name}=\"{v}\": expected three numbers"))),
    }
}

/// The matrix of a `<transform>` element.
pub fn parse(t: &Element) -> Result<DMat4, MitsubaError> {
    let mut m = DMat4::IDENTITY;
    for op in &t.children {
        let step = match op.tag.as_str() {
            "translate" => DMat4::from_translation(xyz(op, Some(0.0))?),
            "scale" => {
                let s = match op.attr("value") {
                    Some(v) => match numbers(op, v)?[..] {
                        [s] => DVec3::splat(s),
                        [x, y, z] => DVec3::new(x, y, z),
                        _ => {
                            return Err(
                                op.error(format!("value=\"{v}\": expected one or three numbers"))
                            )
                        }
                    },
                    None => xyz(op, Some(1.0))?,
                };
                DMat4::from_scale(s)
            }
            "rotate" => {
                let axis = xyz(op, Some(0.0))?;
                let angle = numbers(op, op.required("angle")?)?;
                let [angle] = angle[..] else {
                    return Err(op.error("angle: expected one number (degrees)"));
                };
                if axis.length() == 0.0 {
                    return Err(op.error("the rotation axis is zero"));
                }
                DMat4::from_axis_angle(axis.normalize(), angle.to_radians())
            }
            "matrix" => {
                let v = op.required("value")?;
                match numbers(op, v)?[..] {
                    ref n if n.len() == 16 => {
                        DMat4::from_cols_array(n.try_into().unwrap()).transpose()
                    }
                    ref n if n.len() == 9 => {
                        DMat4::from_mat3(DMat3::from_cols_array(n.try_into().unwrap()).transpose())
                    }
                    ref n => {
                        return Err(op.error(format!(
                            "value has {} numbers: expected 16 (or 9), row by row",
                            n.len()
                        )))
                    }
                }
            }
            "lookat" => {
                let origin = point_attr(op, "origin")?;
                let target = point_attr(op, "target")?;
                let up = match op.attr("up") {
                    Some(_) => point_attr(op, "up")?,
                    None => DVec3::Y,
                };
                look_at(origin, target, up).ok_or_else(|| {
                    op.error("origin and target coincide, or up is parallel to the view direction")
                })?
            }
            other => {
                return Err(op.error(format!(
                "<{other}> is not a transform operation (translate, scale, rotate, matrix, lookat)"
            )))
            }
        };
        m = step * m;
    }
    Ok(m)
}

/// Mitsuba's `look_at`: columns left = up x dir, up' = dir x left, dir, origin.
pub fn look_at(origin: DVec3, target: DVec3, up: DVec3) -> Option<DMat4> {
    let dir = (target - origin).try_normalize()?;
    let left = up.cross(dir).try_normalize()?;
    let new_up = dir.cross(left);
    Some(DMat4::from_cols(
        left.extend(0.0),
        new_up.extend(0.0),
        dir.extend(0.0),
        origin.extend(1.0),
    ))
}

/// An affine matrix as voltrace's scale, then rotation, then translation, where it is
/// one (the columns of its 3x3 part orthogonal; a reflection goes into a negative
/// scale): `(scale, rotation, translation)`. `None` for a shear or projection.
pub fn split_trs(m: &DMat4) -> Option<(DVec3, DQuat, DVec3)> {
    if m.row(3) != DVec4::new(0.0, 0.0, 0.0, 1.0) {
        return None;
    }
    let cols = [
        m.x_axis.truncate(),
        m.y_axis.truncate(),
        m.z_axis.truncate(),
    ];
    let mut s = DVec3::new(cols[0].length(), cols[1].length(), cols[2].length());
    if s.min_element() <= 0.0 {
        return None;
    }
    let tol = 1e-6;
    for (a, b) in [(0, 1), (1, 2), (0, 2)] {
        if cols[a].dot(cols[b]).abs() > tol * s[a] * s[b] {
            return None;
        }
    }
    let mut r = DMat3::from_cols(cols[0] / s.x, cols[1] / s.y, cols[2] / s.z);
    if r.determinant() < 0.0 {
        s.x = -s.x;
        r.x_axis = -r.x_axis;
    }
    Some((s, DQuat::from_mat3(&r).normalize(), m.w_axis.truncate()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::At;
    use std::path::PathBuf;
    use std::sync::Arc;

    fn el(tag: &str, attrs: &[(&str, &str)], children: Vec<Element>) -> Element {
        Element {
            tag: tag.into(),
            attrs: attrs
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
            children,
            at: At {
                file: Arc::new(PathBuf::from("t.xml")),
                line: 1,
            },
            dir: Arc::new(PathBuf::from(".")),
        }
    }

    #[test]
    fn operations_apply_in_order() {
        // scale by 2, then rotate 90 degrees about z, then translate x by 1
        let t = el(
            "transform",
            &[("name", "to_world")],
            vec![
                el("scale", &[("value", "2")], vec![]),
                el("rotate", &[("z", "1"), ("angle", "90")], vec![]),
                el("translate", &[("x", "1")], vec![]),
            ],
        );
        let m = parse(&t).unwrap();
        let p = m.transform_point3(DVec3::new(1.0, 0.0, 0.0));
        assert!((p - DVec3::new(1.0, 2.0, 0.0)).length() < 1e-12, "{p}");
        let (s, q, tr) = split_trs(&m).unwrap();
        assert!((s - DVec3::splat(2.0)).length() < 1e-12);
        assert!((q * DVec3::X - DVec3::Y).length() < 1e-12);
        assert_eq!(tr, DVec3::new(1.0, 0.0, 0.0));
        // A row-major matrix: the last column is the translation
        let t = el(
            "transform",
            &[],
            vec![el(
                "matrix",
                &[("value", "1 0 0 5 0 1 0 6 0 0 1 7 0 0 0 1")],
                vec![],
            )],
        );
        assert_eq!(parse(&t).unwrap().w_axis, DVec4::new(5.0, 6.0, 7.0, 1.0));
        // A shear does not split
        let t = el(
            "transform",
            &[],
            vec![el(
                "matrix",
                &[("value", "1 1 0 0 0 1 0 0 0 0 1 0 0 0 0 1")],
                vec![],
            )],
        );
        assert!(split_trs(&parse(&t).unwrap()).is_none());
    }

    #[test]
    fn lookat_is_mitsubas_frame() {
        let m = look_at(DVec3::ZERO, DVec3::new(0.0, 1.0, 0.0), DVec3::Z).unwrap();
        // Local +z looks at the target, +y is up, +x is left (up x dir).
        assert!((m.transform_vector3(DVec3::Z) - DVec3::Y).length() < 1e-12);
        assert!((m.transform_vector3(DVec3::Y) - DVec3::Z).length() < 1e-12);
        assert!((m.transform_vector3(DVec3::X) - DVec3::NEG_X).length() < 1e-12);
        let bad = el("transform", &[], vec![el("shear", &[], vec![])]);
        let e = parse(&bad).unwrap_err().to_string();
        assert_eq!(e, "t.xml:1: <shear>: <shear> is not a transform operation (translate, scale, rotate, matrix, lookat)");
    }
}
