//! The messages between the page and the server, validated once, at parse: a typed
//! serde enum (unknown fields and types refused), a size limit, and range checks on
//! every value, each with an error that names the field.
//!
//! Client to server, one JSON text message each: `{"id": 7, "op": {"type": "camera",
//! "position": [..], "look_at": [..]}}`. Server to client: JSON text ([`Reply`]) and
//! binary frames ([`frame_message`]): a little-endian u32 header length, the header
//! JSON ([`FrameInfo`]), then the PNG.

use serde::{Deserialize, Serialize};

/// The longest client message accepted, in bytes; longer ones get an error reply.
pub const MAX_MESSAGE_BYTES: usize = 8 * 1024;

/// The most samples per pixel the viewer renders.
pub const MAX_SPP: usize = 4096;

/// A client message: an operation and the id the replies to it carry.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Request {
    /// Chosen by the client; echoed in the frames and replies of this request.
    #[serde(default)]
    pub id: u64,
    /// What to do.
    pub op: Op,
}

/// What a client may ask for.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Op {
    /// The camera: eye position, point looked at, and (perspective) field of view.
    Camera {
        /// Eye position.
        position: [f32; 3],
        /// Point looked at.
        look_at: [f32; 3],
        /// Vertical field of view in degrees.
        fov: Option<f32>,
    },
    /// The sun: light `light` (a directional or `sun_sky` light) by azimuth and
    /// elevation (degrees; azimuth from +x toward +y, elevation above the xy plane).
    Sun {
        /// Index of the `[[light]]`.
        light: usize,
        /// Degrees from +x toward +y.
        azimuth: f32,
        /// Degrees above the horizon, in [-90, 90].
        elevation: f32,
        /// Irradiance (directional lights).
        irradiance: Option<f32>,
        /// Colour multiplier (directional lights).
        color: Option<[f32; 3]>,
    },
    /// A sky: light `light` (a `sky` or `sun_sky` light).
    Sky {
        /// Index of the `[[light]]`.
        light: usize,
        /// Radiance (`sky`).
        radiance: Option<f32>,
        /// Colour multiplier (`sky`).
        color: Option<[f32; 3]>,
        /// Turbidity (`sun_sky`), in [1.7, 10].
        turbidity: Option<f32>,
    },
    /// Medium `medium`'s density scale, albedo and Henyey-Greenstein asymmetry.
    Medium {
        /// Index of the `[[medium]]`.
        medium: usize,
        /// Density scale (extinction per unit density), >= 0.
        kappa: Option<f32>,
        /// Scattering albedo, in [0, 1].
        albedo: Option<f32>,
        /// Henyey-Greenstein g, in (-1, 1) (0 is isotropic).
        g: Option<f32>,
    },
    /// The integrator and, optionally, its samples per pixel.
    Integrator {
        /// `single_scatter`, `path` or `p1`.
        name: IntegratorName,
        /// Samples per pixel, 1 to [`MAX_SPP`].
        spp: Option<usize>,
    },
    /// The display transform.
    Display {
        /// Exposure in stops, in [-20, 20].
        exposure: Option<f32>,
        /// The tone curve.
        tonemap: Option<ToneName>,
    },
    /// The animation frame shown.
    Frame {
        /// Frame number.
        frame: usize,
    },
    /// Writes the scene as `NAME.toml` and the image as `NAME.png` and `NAME.exr`
    /// beside the scene file.
    Save {
        /// Letters, digits, `_` and `-`, 1 to 64 of them, not starting with `-`.
        name: String,
    },
}

/// The integrators by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorName {
    /// Two-pass single scattering.
    SingleScatter,
    /// Path tracing.
    Path,
    /// P1 diffusion.
    P1,
}

impl IntegratorName {
    /// The scene file's name of it.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::SingleScatter => "single_scatter",
            Self::Path => "path",
            Self::P1 => "p1",
        }
    }
}

/// The tone curves by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ToneName {
    /// AgX.
    Agx,
    /// AgX with Blender's Punchy look.
    AgxPunchy,
    /// ACES filmic.
    Filmic,
    /// Clip at 1.
    Linear,
}

impl ToneName {
    /// The scene file's name of it.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Agx => "agx",
            Self::AgxPunchy => "agx_punchy",
            Self::Filmic => "filmic",
            Self::Linear => "linear",
        }
    }
}

/// A client message that is not accepted.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ProtocolError {
    /// Over [`MAX_MESSAGE_BYTES`].
    #[error("message of {0} bytes: at most {MAX_MESSAGE_BYTES} are accepted")]
    TooLong(usize),
    /// Not JSON, or not one of the messages.
    #[error("malformed message: {0}")]
    Malformed(String),
    /// A value out of its range.
    #[error("{field}: {message}")]
    Range {
        /// The field, as `op.name`.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A binary message (the client sends text only).
    #[error("binary messages are not accepted: send JSON text")]
    Binary,
}

/// Parses and validates one client message.
pub fn parse(text: &str) -> Result<Request, ProtocolError> {
    if text.len() > MAX_MESSAGE_BYTES {
        return Err(ProtocolError::TooLong(text.len()));
    }
    let r: Request =
        serde_json::from_str(text).map_err(|e| ProtocolError::Malformed(e.to_string()))?;
    r.op.validate()?;
    Ok(r)
}

/// A range error of `op.field`.
fn range(op: &str, field: &str, message: impl Into<String>) -> ProtocolError {
    ProtocolError::Range {
        field: format!("{op}.{field}"),
        message: message.into(),
    }
}

/// Checks `v` lies in `[lo, hi]` (NaN does not).
fn within(op: &str, field: &str, v: f32, lo: f32, hi: f32) -> Result<(), ProtocolError> {
    if v >= lo && v <= hi {
        Ok(())
    } else {
        Err(range(op, field, format!("{v}: must lie in [{lo}, {hi}]")))
    }
}

/// Checks every component of a position: finite and at most 1e6 from the origin.
fn point(op: &str, field: &str, p: [f32; 3]) -> Result<(), ProtocolError> {
    if p.iter().all(|v| v.is_finite() && v.abs() <= 1e6) {
        Ok(())
    } else {
        Err(range(
            op,
            field,
            format!("{p:?}: each component must be finite, within [-1e6, 1e6]"),
        ))
    }
}

/// Checks a colour: each component in [0, 1000].
fn colour(op: &str, c: Option<[f32; 3]>) -> Result<(), ProtocolError> {
    for v in c.into_iter().flatten() {
        within(op, "color", v, 0.0, 1000.0)?;
    }
    Ok(())
}

impl Op {
    /// Range checks of every value.
    fn validate(&self) -> Result<(), ProtocolError> {
        match self {
            Op::Camera {
                position,
                look_at,
                fov,
            } => {
                point("camera", "position", *position)?;
                point("camera", "look_at", *look_at)?;
                let d = glam::Vec3::from(*position) - glam::Vec3::from(*look_at);
                if d.length() < 1e-5 {
                    return Err(range(
                        "camera",
                        "look_at",
                        "must differ from position (by 1e-5 or more)",
                    ));
                }
                if let Some(f) = fov {
                    within("camera", "fov", *f, 0.1, 179.0)?;
                }
            }
            Op::Sun {
                azimuth,
                elevation,
                irradiance,
                color,
                ..
            } => {
                within("sun", "azimuth", *azimuth, -720.0, 720.0)?;
                within("sun", "elevation", *elevation, -90.0, 90.0)?;
                if let Some(e) = irradiance {
                    within("sun", "irradiance", *e, 0.0, 1e6)?;
                }
                colour("sun", *color)?;
            }
            Op::Sky {
                radiance,
                color,
                turbidity,
                ..
            } => {
                if let Some(r) = radiance {
                    within("sky", "radiance", *r, 0.0, 1e6)?;
                }
                if let Some(t) = turbidity {
                    within("sky", "turbidity", *t, 1.7, 10.0)?;
                }
                colour("sky", *color)?;
            }
            Op::Medium {
                kappa, albedo, g, ..
            } => {
                if let Some(k) = kappa {
                    within("medium", "kappa", *k, 0.0, 1e6)?;
                }
                if let Some(a) = albedo {
                    within("medium", "albedo", *a, 0.0, 1.0)?;
                }
                if let Some(g) = g {
                    within("medium", "g", *g, -0.99, 0.99)?;
                }
            }
            Op::Integrator { spp, .. } => {
                if let Some(n) = spp {
                    if !(1..=MAX_SPP).contains(n) {
                        return Err(range(
                            "integrator",
                            "spp",
                            format!("{n}: must lie in 1..={MAX_SPP}"),
                        ));
                    }
                }
            }
            Op::Display { exposure, .. } => {
                if let Some(e) = exposure {
                    within("display", "exposure", *e, -20.0, 20.0)?;
                }
            }
            Op::Frame { frame } => {
                if *frame > 1_000_000 {
                    return Err(range("frame", "frame", format!("{frame}: at most 1000000")));
                }
            }
            Op::Save { name } => check_save_name(name).map_err(|m| range("save", "name", m))?,
        }
        Ok(())
    }

    /// Whether this op changes what is rendered (a save does not).
    pub fn changes_image(&self) -> bool {
        !matches!(self, Op::Save { .. })
    }
}

/// Checks a save name: 1 to 64 ASCII letters, digits, `_` or `-`, not starting with
/// `-` (no path, no extension: the files go beside the scene).
pub fn check_save_name(name: &str) -> Result<(), String> {
    let ok = (1..=64).contains(&name.len())
        && !name.starts_with('-')
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
    if ok {
        Ok(())
    } else {
        Err(format!(
            "{:?}: must be 1 to 64 letters, digits, '_' or '-' (not starting with '-'); \
             files go beside the scene",
            name.chars().take(80).collect::<String>()
        ))
    }
}

/// A JSON text message from the server.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Reply {
    /// The scene's controls and their values (sent first, and after a frame change
    /// moves the camera).
    State(Box<crate::state::ViewState>),
    /// A request failed; the connection stays open.
    Error {
        /// The request's id (0 when it did not parse).
        id: u64,
        /// What is wrong.
        message: String,
    },
    /// A save finished.
    Saved {
        /// The request's id.
        id: u64,
        /// The files written.
        files: Vec<String>,
        /// The command line that renders the saved scene to the same image.
        command: String,
    },
}

/// What a binary frame message says about its image.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct FrameInfo {
    /// The id of the last request applied.
    pub id: u64,
    /// `coarse` (reduced size), `full` (the first pass of samples at full size), or
    /// `refine` (the same render with more of its samples done).
    pub stage: String,
    /// Image width.
    pub width: usize,
    /// Image height.
    pub height: usize,
    /// Samples per pixel of this image.
    pub spp: usize,
    /// Samples per pixel the refinement goes to.
    pub target_spp: usize,
    /// Path: the estimated relative RMS error of the image (from the pixels' variance).
    pub rel_error: Option<f32>,
    /// Milliseconds from the request's arrival to this frame being sent.
    pub ms: f64,
    /// Milliseconds this stage rendered.
    pub render_ms: f64,
    /// Milliseconds applying the changes (editing the text, building the scene).
    pub apply_ms: f64,
    /// What was kept from the previous render (e.g. "light pass").
    pub reused: Vec<String>,
    /// What was computed again, with milliseconds (e.g. "light pass 64 ms").
    pub rebuilt: Vec<String>,
    /// Whether this is the last frame for these settings.
    pub done: bool,
}

/// A binary frame message: header length (u32, little-endian), header JSON, PNG.
pub fn frame_message(info: &FrameInfo, png: &[u8]) -> Vec<u8> {
    let header = serde_json::to_vec(info).expect("a frame header serialises");
    let mut out = Vec::with_capacity(4 + header.len() + png.len());
    out.extend_from_slice(&(header.len() as u32).to_le_bytes());
    out.extend_from_slice(&header);
    out.extend_from_slice(png);
    out
}

/// Splits a binary frame message into its header and PNG (for clients and tests).
pub fn split_frame(bytes: &[u8]) -> Option<(FrameInfo, &[u8])> {
    let n = u32::from_le_bytes(bytes.get(..4)?.try_into().ok()?) as usize;
    let header = bytes.get(4..4 + n)?;
    let info = serde_json::from_slice(header).ok()?;
    Some((info, &bytes[4 + n..]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_camera_message_parses() {
        let r = parse(r#"{"id": 3, "op": {"type": "camera", "position": [0, -2, 0.5], "look_at": [0.5, 0.5, 0.25]}}"#)
            .unwrap();
        assert_eq!(r.id, 3);
        assert!(matches!(r.op, Op::Camera { fov: None, .. }));
    }

    #[test]
    fn bad_messages_name_what_is_wrong() {
        let e = parse(r#"{"op": {"type": "medium", "medium": 0, "albedo": 1.5}}"#).unwrap_err();
        assert_eq!(e.to_string(), "medium.albedo: 1.5: must lie in [0, 1]");
        let e = parse(r#"{"op": {"type": "camera", "position": [1, 1, 1], "look_at": [1, 1, 1]}}"#)
            .unwrap_err();
        assert!(
            e.to_string().starts_with("camera.look_at: must differ"),
            "{e}"
        );
        let e = parse(r#"{"op": {"type": "explode"}}"#).unwrap_err();
        assert!(matches!(e, ProtocolError::Malformed(_)), "{e}");
        let e = parse(r#"{"op": {"type": "display", "exposure": 1, "path": "/etc"}}"#).unwrap_err();
        assert!(e.to_string().contains("unknown field `path`"), "{e}");
        assert!(matches!(
            parse("not json"),
            Err(ProtocolError::Malformed(_))
        ));
        let long = format!(
            "{{\"op\": {{\"type\": \"save\", \"name\": \"{}\"}}}}",
            "a".repeat(9000)
        );
        assert_eq!(parse(&long), Err(ProtocolError::TooLong(long.len())));
        let e = parse(r#"{"op": {"type": "integrator", "name": "path", "spp": 0}}"#).unwrap_err();
        assert!(e.to_string().starts_with("integrator.spp: 0"), "{e}");
    }

    #[test]
    fn save_names_are_plain_names() {
        for good in ["look", "look_2", "a-b", "X9"] {
            assert!(check_save_name(good).is_ok(), "{good}");
        }
        for bad in [
            "",
            "../x",
            "a/b",
            "a.toml",
            "-rf",
            "a b",
            "..",
            &"x".repeat(65),
            "é",
        ] {
            assert!(check_save_name(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn frame_messages_split_back() {
        let info = FrameInfo {
            id: 1,
            stage: "full".into(),
            width: 2,
            height: 1,
            spp: 1,
            target_spp: 1,
            rel_error: None,
            ms: 1.5,
            render_ms: 1.0,
            apply_ms: 0.5,
            reused: vec!["light pass".into()],
            rebuilt: vec![],
            done: true,
        };
        let m = frame_message(&info, b"PNG");
        let (back, png) = split_frame(&m).unwrap();
        assert_eq!((back, png), (info, &b"PNG"[..]));
        assert!(split_frame(&[1, 0]).is_none());
    }
}
