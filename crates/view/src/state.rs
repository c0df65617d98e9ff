//! The controls the page shows and their current values, read from the scene's
//! description: which lights are suns or skies, the media, the integrator, the
//! display, the camera and the animation's frames.

use serde::{Deserialize, Serialize};
use voltrace_scene::desc::{LightDesc, MediumDesc, PhaseDesc, Spectrum};
use voltrace_scene::SceneDesc;

/// The camera the page orbits.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct CameraState {
    /// Eye position.
    pub position: [f32; 3],
    /// Point looked at (the orbit's centre).
    pub look_at: [f32; 3],
    /// Up direction.
    pub up: [f32; 3],
    /// Vertical field of view in degrees (perspective cameras).
    pub fov: Option<f32>,
}

/// A light the sun controls move (directional or `sun_sky`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SunState {
    /// Index of the `[[light]]`.
    pub light: usize,
    /// `directional` or `sun_sky`.
    pub kind: String,
    /// Degrees from +x toward +y.
    pub azimuth: f32,
    /// Degrees above the horizon.
    pub elevation: f32,
    /// Irradiance (directional).
    pub irradiance: Option<f32>,
    /// Colour multiplier (directional).
    pub color: Option<[f32; 3]>,
}

/// A sky light (`sky` or `sun_sky`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SkyState {
    /// Index of the `[[light]]`.
    pub light: usize,
    /// `sky` or `sun_sky`.
    pub kind: String,
    /// Radiance (`sky`).
    pub radiance: Option<f32>,
    /// Colour (`sky`).
    pub color: Option<[f32; 3]>,
    /// Turbidity (`sun_sky`).
    pub turbidity: Option<f32>,
}

/// A medium's controls.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct MediumState {
    /// Index of the `[[medium]]`.
    pub medium: usize,
    /// Density scale.
    pub kappa: f32,
    /// Albedo (the mean of an RGB one).
    pub albedo: f32,
    /// Henyey-Greenstein g (0 for isotropic; other phases show 0 until set).
    pub g: f32,
    /// The phase function's type.
    pub phase: String,
}

/// Everything the page needs to draw its controls.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ViewState {
    /// The scene file's name.
    pub scene: String,
    /// Image width of full frames.
    pub width: usize,
    /// Image height of full frames.
    pub height: usize,
    /// `single_scatter`, `path` or `p1`.
    pub integrator: String,
    /// Samples per pixel.
    pub spp: usize,
    /// The camera.
    pub camera: CameraState,
    /// Sun controls, one per directional or sun_sky light.
    pub suns: Vec<SunState>,
    /// Sky controls, one per sky or sun_sky light.
    pub skies: Vec<SkyState>,
    /// Media controls.
    pub media: Vec<MediumState>,
    /// Exposure in stops (the compensation, when automatic).
    pub exposure: f32,
    /// Whether the exposure is automatic (a fixed one replaces it once changed).
    pub exposure_auto: bool,
    /// `agx`, `agx_punchy`, `filmic` or `linear`.
    pub tonemap: String,
    /// The animation's frame range `[first, last]`, when it has keyframes or
    /// `{frame}` in its text.
    pub frames: Option<[usize; 2]>,
    /// The frame shown, if one was chosen.
    pub frame: Option<usize>,
}

/// The mean of a spectrum.
fn mean(s: &Spectrum) -> f32 {
    match s {
        Spectrum::Scalar(x) => *x,
        Spectrum::Rgb(c) => (c[0] + c[1] + c[2]) / 3.0,
    }
}

/// A spectrum as RGB.
fn rgb(s: &Spectrum) -> [f32; 3] {
    match s {
        Spectrum::Scalar(x) => [*x; 3],
        Spectrum::Rgb(c) => *c,
    }
}

/// A medium's controls.
fn medium_state(i: usize, m: &MediumDesc) -> MediumState {
    let (g, phase) = match &m.phase {
        PhaseDesc::Isotropic => (0.0, "isotropic"),
        PhaseDesc::Hg { g } => (*g, "hg"),
        PhaseDesc::Rayleigh => (0.0, "rayleigh"),
        PhaseDesc::TwoLobeHg { .. } => (0.0, "two_lobe_hg"),
        PhaseDesc::Mie { .. } => (0.0, "mie"),
        PhaseDesc::Tabulated { .. } => (0.0, "tabulated"),
    };
    MediumState {
        medium: i,
        kappa: m.kappa,
        albedo: mean(&m.albedo),
        g,
        phase: phase.into(),
    }
}

impl ViewState {
    /// The controls of `desc` (the scene as edited); `camera` is the camera shown
    /// (the frame's, for an animation), `frames` the animation's range.
    pub fn of(
        scene: &str,
        desc: &SceneDesc,
        camera: CameraState,
        frames: Option<[usize; 2]>,
        frame: Option<usize>,
    ) -> Self {
        let mut suns = Vec::new();
        let mut skies = Vec::new();
        for (i, l) in desc.lights.iter().enumerate() {
            match l {
                LightDesc::Directional {
                    direction,
                    irradiance,
                    color,
                    ..
                } => {
                    let (azimuth, elevation) = crate::edit::angles(*direction);
                    suns.push(SunState {
                        light: i,
                        kind: "directional".into(),
                        azimuth,
                        elevation,
                        irradiance: Some(*irradiance),
                        color: Some(rgb(color)),
                    });
                }
                LightDesc::SunSky {
                    direction,
                    turbidity,
                    ..
                } => {
                    let (azimuth, elevation) = crate::edit::angles(*direction);
                    suns.push(SunState {
                        light: i,
                        kind: "sun_sky".into(),
                        azimuth,
                        elevation,
                        irradiance: None,
                        color: None,
                    });
                    skies.push(SkyState {
                        light: i,
                        kind: "sun_sky".into(),
                        radiance: None,
                        color: None,
                        turbidity: Some(*turbidity),
                    });
                }
                LightDesc::Sky {
                    radiance, color, ..
                } => skies.push(SkyState {
                    light: i,
                    kind: "sky".into(),
                    radiance: Some(*radiance),
                    color: Some(rgb(color)),
                    turbidity: None,
                }),
                _ => {}
            }
        }
        let tonemap = match desc.output.tonemap {
            voltrace_scene::ToneCurve::Agx => "agx",
            voltrace_scene::ToneCurve::AgxPunchy => "agx_punchy",
            voltrace_scene::ToneCurve::Filmic => "filmic",
            voltrace_scene::ToneCurve::Linear => "linear",
        };
        ViewState {
            scene: scene.into(),
            width: desc.render.width,
            height: desc.render.height,
            integrator: desc.render.integrator.clone(),
            spp: desc.render.spp,
            camera,
            suns,
            skies,
            media: desc
                .media
                .iter()
                .enumerate()
                .map(|(i, m)| medium_state(i, m))
                .collect(),
            exposure: desc.output.exposure.stops,
            exposure_auto: desc.output.exposure.auto,
            tonemap: tonemap.into(),
            frames,
            frame,
        }
    }
}
