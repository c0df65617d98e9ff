//! Particle files (TOML): a particle system for
//! [`voltrace_gen::particles`], parsed with unknown keys rejected and validated into a
//! [`ParticleSystem`], every mistake reported as `file:line: key: what is wrong`.
//! `docs/PARTICLES.md` documents every key with its unit and default.
//!
//! ```toml
//! seed = 7
//! dt = 0.041666667          # seconds per frame
//! substeps = 2
//! frames = 48
//! ambient_temperature = 300 # K
//!
//! [grid]
//! bounds = { min = [-1.0, -1.0, 0.0], max = [1.0, 1.0, 3.0] }
//! dims = [64, 64, 96]
//!
//! [[emitter]]
//! type = "disk"
//! center = [0.0, 0.0, 0.05]
//! radius = 0.3
//! rate = 3000
//! lifetime = [1.0, 1.5]
//! size = 0.06
//! temperature = [1500, 1900]
//! mass = 2e-5
//!
//! [forces]
//! buoyancy = 4.0
//! drag = 2.0
//! turbulence = { amplitude = 0.6, scale = 0.4, speed = 1.0 }
//! ```

use crate::desc::BoundsDesc;
use crate::error::{SceneError, Source};
use serde::Deserialize;
use std::path::Path;
use voltrace_core::{Bounds3, Vec3};
use voltrace_gen::particles::{
    CurlNoise, Emitter, EmitterShape, Forces, ParticleSystem, Splat, SplatGrid, VelocitySpread,
    DEFAULT_MAX_PARTICLES,
};
use voltrace_gen::GenError;

/// A whole particle file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleFileDesc {
    /// Random seed. Default 0.
    #[serde(default)]
    pub seed: u64,
    /// Seconds per frame. Default 1/24.
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Substeps per frame. Default 1.
    #[serde(default = "default_substeps")]
    pub substeps: u32,
    /// Frames to write by default. Default 48.
    #[serde(default = "default_frames")]
    pub frames: usize,
    /// Air temperature, K. Default 300.
    #[serde(default = "default_ambient")]
    pub ambient_temperature: f32,
    /// Most live particles. Default 10 million.
    pub max_particles: Option<u64>,
    /// `[grid]`: where particles are splatted.
    pub grid: ParticleGridDesc,
    /// `[[emitter]]`, one or more.
    #[serde(default, rename = "emitter")]
    pub emitters: Vec<EmitterDesc>,
    /// `[forces]`.
    #[serde(default)]
    pub forces: ForcesDesc,
}

fn default_dt() -> f64 {
    1.0 / 24.0
}
fn default_substeps() -> u32 {
    1
}
fn default_frames() -> usize {
    48
}
fn default_ambient() -> f32 {
    300.0
}

/// `[grid]`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleGridDesc {
    /// The box, scene units.
    pub bounds: BoundsDesc,
    /// Voxels `[nx, ny, nz]`.
    pub dims: [usize; 3],
}

/// A number or a `[min, max]` pair (uniform between them).
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(untagged)]
pub enum RangeDesc {
    /// One value.
    Scalar(f32),
    /// `[min, max]`.
    Pair([f32; 2]),
}

impl RangeDesc {
    fn pair(self) -> [f32; 2] {
        match self {
            RangeDesc::Scalar(v) => [v, v],
            RangeDesc::Pair(p) => p,
        }
    }
}

/// A number (all axes) or `[x, y, z]`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(untagged)]
pub enum Vec3Desc {
    /// The same on every axis.
    Scalar(f32),
    /// Per axis.
    Vector([f32; 3]),
}

/// `[[emitter]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmitterDesc {
    /// `"point"`, `"sphere"` or `"disk"`.
    #[serde(rename = "type")]
    pub kind: String,
    /// Centre (the point itself for `"point"`) at t = 0.
    pub center: [f32; 3],
    /// Radius (sphere, disk).
    pub radius: Option<f32>,
    /// Normal (disk). Default +z.
    pub normal: Option<[f32; 3]>,
    /// Particles per second.
    pub rate: f64,
    /// Start of emission, seconds. Default 0.
    #[serde(default)]
    pub start: f64,
    /// End of emission, seconds. Default never.
    pub stop: Option<f64>,
    /// Velocity of the emitter itself. Default still.
    pub motion: Option<[f32; 3]>,
    /// Fraction of `motion` given to the particles. Default 0.
    pub inherit_velocity: Option<f32>,
    /// Mean initial velocity. Default zero.
    pub velocity: Option<[f32; 3]>,
    /// `{ type = "cone", angle = ... }` or `{ type = "gaussian", sigma = ... }`.
    pub velocity_spread: Option<SpreadDesc>,
    /// Lifetime, seconds, or `[min, max]`.
    pub lifetime: RangeDesc,
    /// Kernel radius at birth, scene units.
    pub size: f32,
    /// Growth of the kernel radius, scene units per second. Default 0.
    pub size_growth: Option<f32>,
    /// Initial temperature, K, or `[min, max]`. Default the ambient temperature.
    pub temperature: Option<RangeDesc>,
    /// Cooling rate toward ambient, 1/s. Default 0.
    pub cooling: Option<f32>,
    /// Mass per particle (density x volume).
    pub mass: Option<f32>,
    /// Instead of `mass`: the peak density of one particle at birth.
    pub density: Option<f32>,
    /// Fraction of the mass lost linearly over the lifetime, in [0, 1]. Default 0.
    pub fade: Option<f32>,
}

/// `velocity_spread = { ... }`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpreadDesc {
    /// `"none"`, `"cone"` or `"gaussian"`.
    #[serde(rename = "type")]
    pub kind: String,
    /// Cone half-angle, degrees.
    pub angle: Option<f32>,
    /// Gaussian standard deviation per axis, scene units per second.
    pub sigma: Option<Vec3Desc>,
}

/// `[forces]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ForcesDesc {
    /// Uniform acceleration, scene units / s^2. Default zero.
    pub gravity: Option<[f32; 3]>,
    /// Upward acceleration at twice the ambient temperature, scene units / s^2. Default 0.
    pub buoyancy: Option<f32>,
    /// Drag rate toward the air velocity, 1/s. Default 0.
    pub drag: Option<f32>,
    /// Air velocity, scene units / s. Default zero.
    pub wind: Option<[f32; 3]>,
    /// Curl-noise turbulence of the air.
    pub turbulence: Option<TurbulenceDesc>,
    /// Height of an inelastic ground plane.
    pub ground: Option<f32>,
}

/// `turbulence = { ... }`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurbulenceDesc {
    /// RMS speed, scene units / s.
    pub amplitude: f32,
    /// Swirl size, scene units.
    pub scale: f32,
    /// Seed. Default the file's seed.
    pub seed: Option<u64>,
    /// Evolution rate, 1/s. Default 0 (frozen).
    pub speed: Option<f32>,
}

/// The integral of the poly6 kernel over its ball, in units of `h^3`: `64 pi / 315`.
const POLY6_VOLUME: f64 = 64.0 * std::f64::consts::PI / 315.0;

/// Reads and validates the particle file at `path`.
pub fn load_particles(path: &Path) -> Result<ParticleSystem, SceneError> {
    let text = crate::read_text(path, "particle file")?;
    parse_particles(&text, path)
}

/// Parses and validates particle-file text; `file` names it in error messages.
pub fn parse_particles(text: &str, file: &Path) -> Result<ParticleSystem, SceneError> {
    let desc: ParticleFileDesc = crate::parse_toml(text, file)?;
    build_particles(&desc, &Source { file, text })
}

/// Simulates `system` to `frame` (time `frame * dt`) and splats it: the density and
/// temperature grids with their statistics.
pub fn simulate_frame(system: &ParticleSystem, frame: usize) -> Result<Splat, GenError> {
    system.splat_frame(frame)
}

/// A [`GenError`] as a located error under the table `at` (empty for the top level).
fn located(src: &Source, at: &str, e: GenError) -> SceneError {
    match e {
        GenError::Param { key, message } if at.is_empty() => src.error(key, message),
        GenError::Param { key, message } => src.error(&format!("{at}.{key}"), message),
        other => src.error(if at.is_empty() { "grid" } else { at }, other.to_string()),
    }
}

/// Validates a particle file's description into a [`ParticleSystem`].
pub fn build_particles(
    desc: &ParticleFileDesc,
    src: &Source,
) -> Result<ParticleSystem, SceneError> {
    // Top-level settings and the grid first: the emitters' defaults depend on them
    let bounds = desc.grid.bounds;
    let mut system = ParticleSystem::new(SplatGrid {
        bounds: Bounds3::new(Vec3::from_array(bounds.min), Vec3::from_array(bounds.max)),
        dims: desc.grid.dims,
    });
    system.seed = desc.seed;
    system.dt = desc.dt;
    system.substeps = desc.substeps;
    system.frames = desc.frames;
    system.ambient_temperature = desc.ambient_temperature;
    system.max_particles = desc.max_particles.unwrap_or(DEFAULT_MAX_PARTICLES);
    system
        .grid
        .validate()
        .map_err(|e| located(src, "grid", e))?;
    system.validate().map_err(|e| located(src, "", e))?;

    // Emitters
    if desc.emitters.is_empty() {
        return Err(src.error(
            "emitter",
            "the file has no [[emitter]] table: a particle system needs at least one",
        ));
    }
    for (i, e) in desc.emitters.iter().enumerate() {
        let at = format!("emitter[{i}]");
        let emitter = emitter(e, &at, desc.ambient_temperature, src)?;
        emitter.validate().map_err(|err| located(src, &at, err))?;
        system.emitters.push(emitter);
    }

    // Forces
    let f = &desc.forces;
    system.forces = Forces {
        gravity: Vec3::from_array(f.gravity.unwrap_or_default()),
        buoyancy: f.buoyancy.unwrap_or(0.0),
        drag: f.drag.unwrap_or(0.0),
        wind: Vec3::from_array(f.wind.unwrap_or_default()),
        turbulence: f.turbulence.map(|t| CurlNoise {
            amplitude: t.amplitude,
            scale: t.scale,
            seed: t.seed.unwrap_or(desc.seed),
            speed: t.speed.unwrap_or(0.0),
        }),
        ground: f.ground,
    };
    system
        .forces
        .validate()
        .map_err(|e| located(src, "forces", e))?;

    // The particle limit: at max_particles if the file sets it, else at the emitter
    // that contributes most
    system.validate().map_err(|e| match e {
        GenError::Param { key, message }
            if key == "max_particles" && desc.max_particles.is_none() =>
        {
            let h = system.substep_length();
            let worst = (0..system.emitters.len())
                .max_by_key(|&i| system.emitters[i].max_live(h))
                .unwrap_or(0);
            // A substep longer than the lifetime is the frame's length at fault.
            if h > system.emitters[worst].lifetime[1] as f64 {
                src.error(
                    "dt",
                    format!(
                        "a substep of dt / substeps = {h:e} s, longer than emitter[{worst}]'s \
                         lifetime, sets the count: {message}"
                    ),
                )
            } else {
                src.error(&format!("emitter[{worst}].rate"), message)
            }
        }
        other => located(src, "", other),
    })?;
    Ok(system)
}

/// One `[[emitter]]` table as an [`Emitter`] (checked for the keys that do not apply
/// to its type; the values are checked by [`Emitter::validate`]).
fn emitter(e: &EmitterDesc, at: &str, ambient: f32, src: &Source) -> Result<Emitter, SceneError> {
    let key = |k: &str| format!("{at}.{k}");
    let center = Vec3::from_array(e.center);
    let radius = || {
        e.radius.ok_or_else(|| {
            src.error(
                at,
                format!("a {} emitter needs radius (scene units)", e.kind),
            )
        })
    };
    let shape = match e.kind.as_str() {
        "point" => {
            if e.radius.is_some() {
                return Err(src.error(
                    &key("radius"),
                    "applies to type = \"sphere\" or \"disk\" only",
                ));
            }
            EmitterShape::Point { center }
        }
        "sphere" => EmitterShape::Sphere {
            center,
            radius: radius()?,
        },
        "disk" => EmitterShape::Disk {
            center,
            normal: Vec3::from_array(e.normal.unwrap_or([0.0, 0.0, 1.0])),
            radius: radius()?,
        },
        other => {
            return Err(src.error(
                &key("type"),
                format!(
                    "unknown emitter type \"{other}\": expected \"point\", \"sphere\" or \"disk\""
                ),
            ))
        }
    };
    if e.normal.is_some() && e.kind != "disk" {
        return Err(src.error(&key("normal"), "applies to type = \"disk\" only"));
    }

    // Velocity spread
    let velocity_spread = match &e.velocity_spread {
        None => VelocitySpread::None,
        Some(s) => {
            let spread = key("velocity_spread");
            match (s.kind.as_str(), s.angle, s.sigma) {
                ("none", None, None) => VelocitySpread::None,
                ("cone", Some(angle), None) => VelocitySpread::Cone { angle },
                ("gaussian", None, Some(sigma)) => VelocitySpread::Gaussian {
                    sigma: match sigma {
                        Vec3Desc::Scalar(v) => Vec3::splat(v),
                        Vec3Desc::Vector(v) => Vec3::from_array(v),
                    },
                },
                ("none" | "cone" | "gaussian", _, _) => {
                    let (needs, other) = match s.kind.as_str() {
                        "cone" => ("angle (degrees)", "sigma"),
                        "gaussian" => ("sigma (scene units / s)", "angle"),
                        _ => ("no parameters", "angle or sigma"),
                    };
                    return Err(src.error(
                        &spread,
                        format!("type = \"{}\" takes {needs}, not {other}", s.kind),
                    ));
                }
                (other, _, _) => {
                    return Err(src.error(
                        &format!("{spread}.type"),
                        format!(
                        "unknown spread \"{other}\": expected \"none\", \"cone\" or \"gaussian\""
                    ),
                    ))
                }
            }
        }
    };

    // Mass, given directly or as the peak density of one particle at birth
    let mass = match (e.mass, e.density) {
        (Some(m), None) => m,
        (None, Some(d)) => {
            if !(d.is_finite() && d >= 0.0) {
                return Err(src.error(&key("density"), format!("{d}: must be finite and >= 0")));
            }
            if !(e.size.is_finite() && e.size > 0.0) {
                return Err(src.error(
                    &key("density"),
                    format!("needs size > 0 (size = {}); give mass instead", e.size),
                ));
            }
            (d as f64 * POLY6_VOLUME * (e.size as f64).powi(3)) as f32
        }
        (Some(_), Some(_)) => {
            return Err(src.error(&key("density"), "give mass or density, not both"));
        }
        (None, None) => {
            return Err(src.error(
                at,
                "needs mass (per particle, density x volume) or density (peak density of one \
                 particle at birth)",
            ));
        }
    };

    Ok(Emitter {
        shape,
        rate: e.rate,
        start: e.start,
        stop: e.stop.unwrap_or(f64::INFINITY),
        motion: Vec3::from_array(e.motion.unwrap_or_default()),
        inherit_velocity: e.inherit_velocity.unwrap_or(0.0),
        velocity: Vec3::from_array(e.velocity.unwrap_or_default()),
        velocity_spread,
        lifetime: e.lifetime.pair(),
        size: e.size,
        size_growth: e.size_growth.unwrap_or(0.0),
        temperature: e.temperature.map_or([ambient; 2], RangeDesc::pair),
        cooling: e.cooling.unwrap_or(0.0),
        mass,
        fade: e.fade.unwrap_or(0.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
seed = 3
dt = 0.05
substeps = 2
frames = 10

[grid]
bounds = { min = [-1.0, -1.0, 0.0], max = [1.0, 1.0, 2.0] }
dims = [16, 16, 16]

[[emitter]]
type = "disk"
center = [0.0, 0.0, 0.1]
radius = 0.3
rate = 400
lifetime = [0.5, 1.0]
velocity = [0.0, 0.0, 0.5]
velocity_spread = { type = "cone", angle = 20 }
size = 0.1
size_growth = 0.1
temperature = [1500, 1800]
cooling = 1.0
mass = 1e-3
fade = 1.0

[[emitter]]
type = "sphere"
center = [-0.5, 0.0, 0.3]
radius = 0.1
rate = 100
motion = [1.0, 0.0, 0.0]
lifetime = 2
velocity_spread = { type = "gaussian", sigma = 0.2 }
size = 0.08
density = 0.5

[forces]
gravity = [0.0, 0.0, -1.0]
buoyancy = 3.0
drag = 2.0
turbulence = { amplitude = 0.5, scale = 0.3, speed = 1.0 }
ground = 0.0
"#;

    fn parse(text: &str) -> Result<ParticleSystem, SceneError> {
        parse_particles(text, Path::new("fire.toml"))
    }

    fn err(text: &str) -> String {
        match parse(text) {
            Ok(_) => panic!("should fail:\n{text}"),
            Err(e) => e.to_string(),
        }
    }

    /// `GOOD` with the first line holding `from` replaced by `to`.
    fn edit(from: &str, to: &str) -> String {
        assert!(GOOD.contains(from), "{from}");
        GOOD.replacen(from, to, 1)
    }

    fn assert_starts(got: &str, want: &str) {
        assert!(
            got.starts_with(want),
            "error\n  {got}\nshould start with\n  {want}"
        );
    }

    #[test]
    fn good_file_builds_and_simulates() {
        let s = parse(GOOD).unwrap();
        assert_eq!(
            (s.emitters.len(), s.frames, s.substeps, s.seed),
            (2, 10, 2, 3)
        );
        assert_eq!(s.emitters[1].temperature, [300.0; 2], "ambient by default");
        // density = 0.5 at size 0.08: mass = 0.5 * 64 pi / 315 * 0.08^3.
        let m = 0.5 * POLY6_VOLUME * 0.08f64.powi(3);
        assert!((s.emitters[1].mass as f64 / m - 1.0).abs() < 1e-6);
        assert_eq!(s.forces.turbulence.as_ref().unwrap().seed, 3);
        let frame = simulate_frame(&s, 6).unwrap();
        assert!(frame.stats.splatted > 100 && frame.density.max_value() > 0.0);
        assert!(frame.temperature.max_value() > 1000.0);
    }

    #[test]
    fn unknown_key_names_file_line_and_key() {
        let e = err(&edit("fade = 1.0", "fade = 1.0\ncolour = 3"));
        assert_starts(
            &e,
            "fire.toml:25: emitter[0].colour: unknown field `colour`",
        );
        let e = err(&edit("ground = 0.0", "groun = 0.0"));
        assert_starts(&e, "fire.toml:42: forces.groun: unknown field");
    }

    #[test]
    fn negative_temperature_is_located() {
        let e = err(&edit(
            "temperature = [1500, 1800]",
            "temperature = [-10, 1800]",
        ));
        assert_starts(
            &e,
            "fire.toml:21: emitter[0].temperature: [-10, 1800]: needs 0 <= min",
        );
        let e = err(&edit(
            "frames = 10",
            "frames = 10\nambient_temperature = -3",
        ));
        assert_starts(
            &e,
            "fire.toml:6: ambient_temperature: -3: must be finite and > 0",
        );
    }

    #[test]
    fn negative_mass_and_density_are_located() {
        let e = err(&edit("mass = 1e-3", "mass = -1e-3"));
        assert_starts(
            &e,
            "fire.toml:23: emitter[0].mass: -0.001: must be finite and >= 0",
        );
        let e = err(&edit("density = 0.5", "density = -0.5"));
        assert_starts(
            &e,
            "fire.toml:35: emitter[1].density: -0.5: must be finite and >= 0",
        );
        let e = err(&edit("density = 0.5", "density = 0.5\nmass = 1.0"));
        assert_starts(
            &e,
            "fire.toml:35: emitter[1].density: give mass or density, not both",
        );
        let e = err(&edit("mass = 1e-3\n", ""));
        assert_starts(&e, "fire.toml:11: emitter[0]: needs mass");
    }

    #[test]
    fn too_many_particles_names_the_limit_and_the_key() {
        // Without max_particles in the file: at the emitter that makes the most.
        let e = err(&edit("rate = 100", "rate = 1e8"));
        assert_starts(
            &e,
            "fire.toml:30: emitter[1].rate: the emitters can hold up to",
        );
        assert!(
            e.contains("max_particles = 10000000") && e.contains("raise max_particles"),
            "{e}"
        );
        // With it: at max_particles.
        let e = err(&edit("frames = 10", "frames = 10\nmax_particles = 500"));
        assert_starts(
            &e,
            "fire.toml:6: max_particles: the emitters can hold up to 615 live",
        );
        let e = err(&edit(
            "frames = 10",
            "frames = 10\nmax_particles = 1000000000",
        ));
        assert_starts(
            &e,
            "fire.toml:6: max_particles: 1000000000: must lie in [1, 100000000]",
        );
        // Raising the limit is enough.
        parse(&edit("frames = 10", "frames = 10\nmax_particles = 615")).unwrap();
    }

    #[test]
    fn other_bad_values_are_located() {
        for (from, to, want) in [
            ("dt = 0.05", "dt = 0", "fire.toml:3: dt: 0: must be finite and > 0"),
            ("dt = 0.05", "dt = 1e30", "fire.toml:3: dt: a substep of dt / substeps = 5e29 s, longer than emitter[1]'s lifetime, sets the count: the emitters can hold up to"),
            ("dt = 0.05", "dt = nan", "fire.toml:3: dt: NaN: must be finite"),
            ("substeps = 2", "substeps = 0", "fire.toml:4: substeps: 0: must lie in [1, 10000]"),
            ("substeps = 2", "substeps = -1", "fire.toml:4: substeps: invalid value"),
            ("dims = [16, 16, 16]", "dims = [0, 16, 16]", "fire.toml:9: grid.dims: grid dimensions [0, 16, 16] have a zero side"),
            ("dims = [16, 16, 16]", "dims = [100000, 100000, 100000]", "fire.toml:9: grid.dims: grid dimensions [100000, 100000, 100000] (1000000000000000 voxels) exceed"),
            ("max = [1.0, 1.0, 2.0]", "max = [1.0, -1.0, 2.0]", "fire.toml:8: grid.bounds: min"),
            ("rate = 400", "rate = -400", "fire.toml:15: emitter[0].rate: -400: must be finite and >= 0"),

            ("size = 0.1", "size = -0.1", "fire.toml:19: emitter[0].size: -0.1: must be finite and >= 0"),
            ("lifetime = 2", "lifetime = 0", "fire.toml:32: emitter[1].lifetime"),
            ("angle = 20", "angle = 200", "fire.toml:18: emitter[0].velocity_spread.angle: 200: the half-angle"),
            ("type = \"cone\"", "type = \"gaussian\"", "fire.toml:18: emitter[0].velocity_spread: type = \"gaussian\" takes sigma"),
            ("type = \"sphere\"", "type = \"cube\"", "fire.toml:27: emitter[1].type: unknown emitter type \"cube\""),
            ("type = \"sphere\"", "type = \"point\"", "fire.toml:29: emitter[1].radius: applies to type"),
            ("drag = 2.0", "drag = -2.0", "fire.toml:40: forces.drag: -2: must be finite and >= 0"),
            ("drag = 2.0", "drag = 0.0", "fire.toml:41: forces.turbulence: has no effect with drag = 0"),
            ("scale = 0.3", "scale = 0.0", "fire.toml:41: forces.turbulence.scale: 0: must be finite and > 0"),
            ("fade = 1.0", "fade = 1.5", "fire.toml:24: emitter[0].fade: 1.5: must lie in [0, 1]"),
        ] {
            let e = err(&edit(from, to));
            assert_starts(&e, want);
        }
    }

    #[test]
    fn missing_file_and_no_emitter() {
        let e = load_particles(Path::new("/nonexistent/p.toml")).unwrap_err();
        assert_starts(
            &e.to_string(),
            "/nonexistent/p.toml: cannot read particle file",
        );
        let text = "[grid]\nbounds = { min = [0, 0, 0], max = [1, 1, 1] }\ndims = [4, 4, 4]\n";
        assert_starts(
            &err(text),
            "fire.toml: emitter: the file has no [[emitter]]",
        );
    }

    #[test]
    fn example_files_load_and_stay_small() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/particles");
        for name in ["campfire.toml", "dust.toml"] {
            let s = load_particles(&dir.join(name)).unwrap();
            assert!(
                s.max_live_particles() < 20_000,
                "{name}: {}",
                s.max_live_particles()
            );
            let [nx, ny, nz] = s.grid.dims;
            assert!(nx * ny * nz <= 64 * 64 * 96, "{name}");
        }
    }
}
