//! Edits of the scene file's text (toml_edit): each control writes its value at its
//! key, keeping the file's comments, layout and the decoration around the old value,
//! so that the saved scene is the original with only the changed values.

use crate::protocol::Op;
use toml_edit::{DocumentMut, Item, TableLike, Value};

/// An edit that does not apply to this scene.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum EditError {
    /// No `[[light]]` / `[[medium]]` at that index, or not of the kind the control needs.
    #[error("{0}")]
    NoSuch(String),
}

/// A number as TOML writes it: the shortest decimal of the f32 (0.3, not
/// 0.30000001192092896).
pub fn num(x: f32) -> Value {
    let shortest: f64 = x.to_string().parse().unwrap_or(x as f64);
    Value::from(shortest)
}

/// Three numbers.
pub fn triple(v: [f32; 3]) -> Value {
    Value::Array(v.iter().map(|&x| num(x)).collect())
}

/// Sets `key` of `table` to `v`, keeping the old value's decoration (a comment after
/// it, its spacing); a new key goes at the end.
pub fn set(table: &mut dyn TableLike, key: &str, mut v: Value) {
    if let Some(old) = table.get(key).and_then(Item::as_value) {
        if same(old, &v) {
            // The same value: the file's spelling of it stays (`0` stays `0`)
            return;
        }
        *v.decor_mut() = old.decor().clone();
    }
    table.insert(key, Item::Value(v));
}

/// Whether two values are equal as numbers, strings, booleans or arrays of them.
fn same(a: &Value, b: &Value) -> bool {
    let number = |v: &Value| match v {
        Value::Float(f) => Some(*f.value()),
        Value::Integer(i) => Some(*i.value() as f64),
        _ => None,
    };
    match (a, b) {
        (Value::String(x), Value::String(y)) => x.value() == y.value(),
        (Value::Boolean(x), Value::Boolean(y)) => x.value() == y.value(),
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y.iter()).all(|(p, q)| same(p, q))
        }
        _ => matches!((number(a), number(b)), (Some(x), Some(y)) if x == y),
    }
}

/// The table `[name]`, made when missing.
fn table<'a>(doc: &'a mut DocumentMut, name: &str) -> &'a mut dyn TableLike {
    let item = doc
        .as_table_mut()
        .entry(name)
        .or_insert_with(|| Item::Table(toml_edit::Table::new()));
    item.as_table_like_mut()
        .expect("a scene's top-level section is a table (the scene parsed)")
}

/// Entry `index` of the array `name` (`[[light]]` tables or an inline array of tables).
fn entry<'a>(
    doc: &'a mut DocumentMut,
    name: &str,
    index: usize,
) -> Result<&'a mut dyn TableLike, EditError> {
    let missing = || EditError::NoSuch(format!("the scene has no {name}[{index}]"));
    let item = doc.as_table_mut().get_mut(name).ok_or_else(missing)?;
    if item.is_array_of_tables() {
        return item
            .as_array_of_tables_mut()
            .and_then(|tables| tables.get_mut(index))
            .map(|t| t as &mut dyn TableLike)
            .ok_or_else(missing);
    }
    item.as_array_mut()
        .and_then(|a| a.get_mut(index))
        .and_then(Value::as_inline_table_mut)
        .map(|t| t as &mut dyn TableLike)
        .ok_or_else(missing)
}

/// The `type` of a table, if a string.
fn kind(t: &dyn TableLike) -> Option<&str> {
    t.get("type").and_then(Item::as_str)
}

/// The unit vector toward azimuth `az` and elevation `el` (degrees; z up).
pub fn direction(az: f32, el: f32) -> [f32; 3] {
    let (a, e) = (az.to_radians(), el.to_radians());
    let r = |x: f32| (x * 1e6).round() / 1e6;
    [r(e.cos() * a.cos()), r(e.cos() * a.sin()), r(e.sin())]
}

/// Azimuth and elevation (degrees) of a direction.
pub fn angles(d: [f32; 3]) -> (f32, f32) {
    let v = glam::Vec3::from(d).normalize_or_zero();
    (
        v.y.atan2(v.x).to_degrees(),
        v.z.clamp(-1.0, 1.0).asin().to_degrees(),
    )
}

/// Writes `op` into the scene text. `frame_camera` is not used here: the frame is
/// view state (see [`crate::session`]). A save edits nothing.
pub fn apply(doc: &mut DocumentMut, op: &Op, scene_spp: &ScenePrior) -> Result<(), EditError> {
    match op {
        Op::Camera {
            position,
            look_at,
            fov,
        } => {
            let c = table(doc, "camera");
            set(c, "position", triple(*position));
            set(c, "look_at", triple(*look_at));
            if let Some(f) = fov {
                set(c, "fov", num(*f));
            }
        }
        Op::Sun {
            light,
            azimuth,
            elevation,
            irradiance,
            color,
        } => {
            let t = entry(doc, "light", *light)?;
            match kind(t) {
                Some("directional") => {
                    if let Some(e) = irradiance {
                        set(t, "irradiance", num(*e));
                    }
                    if let Some(c) = color {
                        set(t, "color", triple(*c));
                    }
                }
                Some("sun_sky") => {}
                other => {
                    return Err(EditError::NoSuch(format!(
                        "light[{light}] is {other:?}: the sun control moves directional and sun_sky lights"
                    )))
                }
            }
            set(t, "direction", triple(direction(*azimuth, *elevation)));
        }
        Op::Sky {
            light,
            radiance,
            color,
            turbidity,
        } => {
            let t = entry(doc, "light", *light)?;
            match kind(t) {
                Some("sky") => {
                    if let Some(r) = radiance {
                        set(t, "radiance", num(*r));
                    }
                    if let Some(c) = color {
                        set(t, "color", triple(*c));
                    }
                }
                Some("sun_sky") => {
                    if let Some(x) = turbidity {
                        set(t, "turbidity", num(*x));
                    }
                }
                other => {
                    return Err(EditError::NoSuch(format!(
                    "light[{light}] is {other:?}: the sky controls change sky and sun_sky lights"
                )))
                }
            }
        }
        Op::Medium {
            medium,
            kappa,
            albedo,
            g,
        } => {
            let t = entry(doc, "medium", *medium)?;
            if let Some(k) = kappa {
                set(t, "kappa", num(*k));
            }
            if let Some(a) = albedo {
                set(t, "albedo", num(*a));
            }
            if let Some(g) = g {
                set_phase_g(t, *g);
            }
        }
        Op::Integrator { name, spp } => {
            let r = table(doc, "render");
            set(r, "integrator", Value::from(name.as_str()));
            // The scene's own count for its own integrator, else that kind's default
            let n = spp.unwrap_or_else(|| scene_spp.spp_for(name.as_str()));
            set(r, "spp", Value::from(n as i64));
        }
        Op::Display { exposure, tonemap } => {
            let o = table(doc, "output");
            if let Some(e) = exposure {
                // An automatic exposure stays automatic: the value is its compensation
                let auto = o
                    .get("exposure")
                    .and_then(Item::as_str)
                    .is_some_and(|v| v.trim().starts_with("auto"));
                let v = if auto {
                    let stops = num(*e).to_string();
                    let stops = stops.trim();
                    Value::from(if *e >= 0.0 {
                        format!("auto+{stops}")
                    } else {
                        format!("auto{stops}")
                    })
                } else {
                    num(*e)
                };
                set(o, "exposure", v);
            }
            if let Some(t) = tonemap {
                set(o, "tonemap", Value::from(t.as_str()));
            }
        }
        Op::Frame { .. } | Op::Save { .. } => {}
    }
    Ok(())
}

/// The phase function of a medium table as Henyey-Greenstein `g`: sets `g` of an `hg`
/// phase in place; any other becomes `{ type = "hg", g = .. }` (an isotropic one only
/// when g is not 0).
fn set_phase_g(t: &mut dyn TableLike, g: f32) {
    if let Some(p) = t.get_mut("phase").and_then(Item::as_table_like_mut) {
        match kind(p) {
            Some("hg") => {
                set(p, "g", num(g));
                return;
            }
            Some("isotropic") if g == 0.0 => return,
            _ => {}
        }
    } else if g == 0.0 && t.get("phase").is_none() {
        // No phase: isotropic already
        return;
    }
    let mut inline = toml_edit::InlineTable::new();
    inline.insert("type", Value::from("hg"));
    inline.insert("g", num(g));
    set(t, "phase", Value::InlineTable(inline));
}

/// What the scene file said before any edit, for edits that restore it.
#[derive(Clone, Debug)]
pub struct ScenePrior {
    /// `render.integrator` of the file.
    pub integrator: String,
    /// `render.spp` of the file.
    pub spp: usize,
}

impl ScenePrior {
    /// The samples per pixel for `integrator`: the file's for its own integrator, else
    /// that integrator's default (as `voltrace render --integrator` takes).
    pub fn spp_for(&self, integrator: &str) -> usize {
        if integrator == self.integrator {
            return self.spp;
        }
        integrator
            .parse::<voltrace_scene::job::IntegratorKind>()
            .map_or(self.spp, |k| k.default_spp())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::{IntegratorName, ToneName};

    const TEXT: &str = "# a scene\n[render]\nspp = 1 # one\n\n[camera]\nposition = [0, -2, 0]  # eye\nlook_at = [0, 0, 0]\n\n\
        [[light]]\ntype = \"directional\" # the sun\ndirection = [1, 0, 1]\n\n\
        [[medium]]\nkappa = 4.0 # dense\nphase = { type = \"isotropic\" }\ndensity = { type = \"constant\" }\n";

    fn prior() -> ScenePrior {
        ScenePrior {
            integrator: "single_scatter".into(),
            spp: 1,
        }
    }

    #[test]
    fn edits_keep_comments_and_layout() {
        let mut doc: DocumentMut = TEXT.parse().unwrap();
        let op = Op::Medium {
            medium: 0,
            kappa: Some(8.5),
            albedo: None,
            g: Some(0.3),
        };
        apply(&mut doc, &op, &prior()).unwrap();
        let op = Op::Camera {
            position: [0.1, -2.0, 0.0],
            look_at: [0.0; 3],
            fov: None,
        };
        apply(&mut doc, &op, &prior()).unwrap();
        let text = doc.to_string();
        assert!(text.contains("kappa = 8.5 # dense\n"), "{text}");
        assert!(
            text.contains("phase = { type = \"hg\", g = 0.3 }"),
            "{text}"
        );
        assert!(
            text.contains("position = [0.1, -2.0, 0.0]  # eye\n"),
            "{text}"
        );
        assert!(
            text.starts_with("# a scene\n[render]\nspp = 1 # one\n"),
            "{text}"
        );
        // Every other line is as it was
        let changed = TEXT
            .lines()
            .zip(text.lines())
            .filter(|(a, b)| a != b)
            .count();
        assert_eq!(changed, 3, "{text}");
    }

    #[test]
    fn the_sun_and_the_integrator_and_the_display() {
        let mut doc: DocumentMut = TEXT.parse().unwrap();
        let sun = Op::Sun {
            light: 0,
            azimuth: 90.0,
            elevation: 0.0,
            irradiance: Some(2.0),
            color: Some([1.0, 0.5, 0.25]),
        };
        apply(&mut doc, &sun, &prior()).unwrap();
        let path = Op::Integrator {
            name: IntegratorName::Path,
            spp: None,
        };
        apply(&mut doc, &path, &prior()).unwrap();
        let disp = Op::Display {
            exposure: Some(-1.5),
            tonemap: Some(ToneName::Filmic),
        };
        apply(&mut doc, &disp, &prior()).unwrap();
        let desc = voltrace_scene::parse(&doc.to_string(), "s.toml".as_ref()).unwrap();
        assert_eq!(desc.render.integrator, "path");
        assert_eq!(desc.render.spp, 64);
        assert_eq!(desc.output.exposure, voltrace_image::Exposure::fixed(-1.5));
        match &desc.lights[0] {
            voltrace_scene::desc::LightDesc::Directional {
                direction,
                irradiance,
                ..
            } => {
                assert_eq!(*direction, [0.0, 1.0, 0.0]);
                assert_eq!(*irradiance, 2.0);
            }
            other => panic!("{other:?}"),
        }
        // Back to the file's integrator: the file's spp
        let ss = Op::Integrator {
            name: IntegratorName::SingleScatter,
            spp: None,
        };
        apply(&mut doc, &ss, &prior()).unwrap();
        assert!(doc.to_string().contains("spp = 1 # one\n"));
        // A sky control on a directional light is an error, and edits nothing
        let before = doc.to_string();
        let sky = Op::Sky {
            light: 0,
            radiance: Some(1.0),
            color: None,
            turbidity: None,
        };
        assert!(apply(&mut doc, &sky, &prior()).is_err());
        let missing = Op::Medium {
            medium: 3,
            kappa: Some(1.0),
            albedo: None,
            g: None,
        };
        assert_eq!(
            apply(&mut doc, &missing, &prior()),
            Err(EditError::NoSuch("the scene has no medium[3]".into()))
        );
        assert_eq!(doc.to_string(), before);
    }

    #[test]
    fn an_automatic_exposure_stays_automatic() {
        let text =
            "[camera]\nposition = [0, -2, 0]\nlook_at = [0, 0, 0]\n[output]\nexposure = \"auto\"\n";
        let mut doc: DocumentMut = text.parse().unwrap();
        for (e, want) in [(0.5, "auto+0.5"), (-1.25, "auto-1.25")] {
            let op = Op::Display {
                exposure: Some(e),
                tonemap: None,
            };
            apply(&mut doc, &op, &prior()).unwrap();
            assert_eq!(doc["output"]["exposure"].as_str(), Some(want));
            let desc = voltrace_scene::parse(&doc.to_string(), "s.toml".as_ref()).unwrap();
            assert_eq!(
                desc.output.exposure,
                voltrace_image::Exposure {
                    stops: e,
                    auto: true
                }
            );
        }
    }

    #[test]
    fn angles_and_directions_agree() {
        let d = direction(30.0, 45.0);
        let (az, el) = angles(d);
        assert!(
            (az - 30.0).abs() < 1e-3 && (el - 45.0).abs() < 1e-3,
            "{az} {el}"
        );
    }
}
