//! From [`SceneDesc`] to the runtime scene: validation with located errors, density
//! loading and generation.

use crate::desc::{DensityDesc, LightDesc, MediumDesc, SceneDesc, Spectrum};
use crate::error::{SceneError, Source};
use glam::{Affine3A, DAffine3, DMat3, DVec3, Quat, Vec3};
use std::path::Path;
use voltrace_core::grid::{npy, vol};
use voltrace_core::grid::{SparseGrid, SparseGridBuilder};
use voltrace_core::{Bounds3, DenseGrid, DensityGrid, GridError, PhaseFunction};
use voltrace_gen::{CloudParams, Envelope};
use voltrace_media::{
    AnalyticMedium, Camera, DirectionalLight, GridMedium, Light, Medium, PointLight, Profile,
    Projection,
};
use voltrace_render::{
    FluxLimiter, Integrator, LightGridMethod, LightGridSettings, P1Solver, PathTracer, RenderError,
    RenderSettings, Scene, SingleScatter, P1,
};
use voltrace_vdb::{IndexBounds, VdbError, VdbFile};

/// The PNG display curve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ToneCurve {
    /// Clip at 1.
    Clamp,
    /// ACES filmic fit.
    Filmic,
}

/// `[output]` settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputSettings {
    /// Exposure, stops.
    pub exposure: f32,
    /// Display curve.
    pub tonemap: ToneCurve,
}

/// A built scene, ready to render.
#[derive(Debug)]
pub struct LoadedScene {
    /// What to render.
    pub scene: Scene,
    /// How to render it.
    pub settings: RenderSettings,
    /// With which method.
    pub integrator: Integrator,
    /// How to display it.
    pub output: OutputSettings,
    /// The camera's animation, when the scene has keyframes.
    pub camera_path: Option<crate::animation::CameraPath>,
}

pub(crate) fn vec3(v: [f32; 3]) -> Vec3 {
    Vec3::from_array(v)
}

pub(crate) fn finite(src: &Source, key: &str, v: &[f32]) -> Result<(), SceneError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(src.error(key, format!("{v:?}: values must be finite")))
    }
}

/// Validates `desc` and builds the scene; relative paths are taken from `base`.
pub fn build(desc: &SceneDesc, src: &Source, base: &Path) -> Result<LoadedScene, SceneError> {
    let settings = render_settings(desc, src)?;
    let r = &desc.render;
    let max_depth = match r.max_depth {
        -1 => None,
        d if d >= 1 => {
            voltrace_core::limits::DEPTH
                .check(d as u64)
                .map_err(|m| src.error("render.max_depth", m))?;
            Some(d.min(u32::MAX as i64) as u32)
        }
        d => {
            return Err(src.error(
                "render.max_depth",
                format!("{d}: must be -1 (unlimited) or at least 1"),
            ))
        }
    };
    let integrator = match r.integrator.as_str() {
        "single_scatter" => Integrator::SingleScatter(SingleScatter),
        "path" => Integrator::Path(PathTracer {
            max_depth,
            rr_depth: r.rr_depth,
        }),
        "p1" => p1_integrator(r, src)?,
        other => {
            return Err(src.error(
                "render.integrator",
                format!(
                "unknown integrator \"{other}\"; available: \"single_scatter\", \"path\", \"p1\""
            ),
            ))
        }
    };
    let output = OutputSettings {
        exposure: {
            finite(src, "output.exposure", &[desc.output.exposure])?;
            desc.output.exposure
        },
        tonemap: match desc.output.tonemap.as_str() {
            "filmic" => ToneCurve::Filmic,
            "clamp" => ToneCurve::Clamp,
            other => {
                return Err(src.error(
                    "output.tonemap",
                    format!("\"{other}\": expected \"filmic\" or \"clamp\""),
                ))
            }
        },
    };
    let aspect = settings.width as f32 / settings.height as f32;
    let camera = camera(desc, src, aspect)?;
    let camera_path = crate::animation::camera_path(&desc.camera, &camera, src, aspect)?;
    let background = vec3(desc.background.color);
    if !(background.is_finite() && background.cmpge(Vec3::ZERO).all()) {
        return Err(src.error(
            "background.color",
            format!("{background:?}: must be finite and >= 0"),
        ));
    }
    let lights = desc
        .lights
        .iter()
        .enumerate()
        .map(|(i, l)| light(l, src, &format!("light[{i}]")))
        .collect::<Result<_, _>>()?;
    let media = desc
        .media
        .iter()
        .enumerate()
        .map(|(i, m)| medium(m, src, &format!("medium[{i}]"), base))
        .collect::<Result<_, _>>()?;
    Ok(LoadedScene {
        scene: Scene {
            media,
            lights,
            camera,
            background,
            surfaces: crate::surfaces::surfaces(desc, src, base)?,
        },
        settings,
        integrator,
        output,
        camera_path,
    })
}

fn p1_integrator(r: &crate::desc::RenderDesc, src: &Source) -> Result<Integrator, SceneError> {
    let solver = match r.p1_solver.as_str() {
        "cg" => P1Solver::ConjugateGradient,
        "sor" => P1Solver::Sor,
        "mg" => P1Solver::Multigrid,
        other => {
            return Err(src.error(
                "render.p1_solver",
                format!("\"{other}\": expected \"cg\", \"mg\" or \"sor\""),
            ))
        }
    };
    if !(r.p1_tolerance > 0.0 && r.p1_tolerance < 1.0) {
        return Err(src.error(
            "render.p1_tolerance",
            format!("{}: must lie in (0, 1)", r.p1_tolerance),
        ));
    }
    if !(1..=1_000_000).contains(&r.p1_max_iterations) {
        return Err(src.error(
            "render.p1_max_iterations",
            format!("{}: must lie in 1..=1000000", r.p1_max_iterations),
        ));
    }
    if !(r.p1_grid_scale > 0.0 && r.p1_grid_scale <= 4.0) {
        return Err(src.error(
            "render.p1_grid_scale",
            format!("{}: must lie in (0, 4]", r.p1_grid_scale),
        ));
    }
    let flux_limiter = match r.p1_flux_limiter.as_str() {
        "none" => FluxLimiter::None,
        "levermore_pomraning" => FluxLimiter::LevermorePomraning,
        "sum" => FluxLimiter::Sum,
        other => {
            return Err(src.error(
                "render.p1_flux_limiter",
                format!("\"{other}\": expected \"none\", \"levermore_pomraning\" or \"sum\""),
            ))
        }
    };
    if let Some(order) = r.p1_series_order {
        if !(1..=200).contains(&order) {
            return Err(src.error(
                "render.p1_series_order",
                format!("{order}: must lie in 1..=200"),
            ));
        }
    }
    if !(r.p1_sigma_floor.is_finite() && r.p1_sigma_floor > 0.0 && r.p1_sigma_floor <= 1e4) {
        return Err(src.error(
            "render.p1_sigma_floor",
            format!("{}: must lie in (0, 10000]", r.p1_sigma_floor),
        ));
    }
    if !(1..=2).contains(&r.p1_exact_orders) {
        return Err(src.error(
            "render.p1_exact_orders",
            format!("{}: must be 1 or 2", r.p1_exact_orders),
        ));
    }
    if !(4..=4096).contains(&r.p1_directions) {
        return Err(src.error(
            "render.p1_directions",
            format!("{}: must lie in 4..=4096", r.p1_directions),
        ));
    }
    if !r.p1_diffusion && r.p1_exact_orders < 2 {
        return Err(src.error(
            "render.p1_diffusion",
            "false needs p1_exact_orders = 2 (there would be nothing to render)",
        ));
    }
    Ok(Integrator::P1(P1 {
        sigma_floor: r.p1_sigma_floor,
        exact_orders: r.p1_exact_orders,
        directions: r.p1_directions,
        diffusion: r.p1_diffusion,
        flux_limiter,
        series_order: r.p1_series_order,
        solver,
        tolerance: r.p1_tolerance,
        max_iterations: r.p1_max_iterations,
        grid_scale: r.p1_grid_scale,
        resolution: match r.p1_resolution {
            Some(res) if res.iter().any(|n| !(2..=2048).contains(n)) => {
                return Err(src.error(
                    "render.p1_resolution",
                    format!("{res:?}: each must lie in 2..=2048"),
                ))
            }
            other => other,
        },
    }))
}

fn render_settings(desc: &SceneDesc, src: &Source) -> Result<RenderSettings, SceneError> {
    let r = &desc.render;
    let method = match r.light_grid_method.as_str() {
        "columns" => LightGridMethod::Columns,
        "march" => LightGridMethod::March,
        other => {
            return Err(src.error(
                "render.light_grid_method",
                format!("\"{other}\": expected \"columns\" or \"march\""),
            ))
        }
    };
    let settings = RenderSettings {
        width: r.width,
        height: r.height,
        spp: r.spp,
        seed: r.seed,
        step: r.step,
        step_length: r.step_length,
        min_transmittance: r.min_transmittance,
        light_grid: LightGridSettings {
            method,
            scale: r.light_grid_scale,
            resolution: r.light_grid_resolution,
            ..LightGridSettings::default()
        },
        specular_depth: r.specular_depth,
        window: None,
        fast_march: true,
    };
    settings.validate().map_err(|e| match e {
        RenderError::Settings { key, message } => src.error(key, message),
        other => src.error("render", other.to_string()),
    })?;
    Ok(settings)
}

fn camera(desc: &SceneDesc, src: &Source, aspect: f32) -> Result<Camera, SceneError> {
    let c = &desc.camera;
    let first = c.keyframes.first();
    let position = c
        .position
        .or(first.map(|k| k.position))
        .ok_or_else(|| src.error("camera", "missing field `position` (or give keyframes)"))?;
    let look_at = c
        .look_at
        .or(first.map(|k| k.look_at))
        .ok_or_else(|| src.error("camera", "missing field `look_at` (or give keyframes)"))?;
    finite(src, "camera.position", &position)?;
    finite(src, "camera.look_at", &look_at)?;
    finite(src, "camera.up", &c.up)?;
    let projection = match c.kind.as_str() {
        "perspective" => {
            if c.height.is_some() {
                return Err(src.error(
                    "camera.height",
                    "applies to orthographic cameras only; use fov",
                ));
            }
            Projection::Perspective {
                fov_y: c.fov.unwrap_or(40.0).to_radians(),
            }
        }
        "orthographic" => {
            if c.fov.is_some() {
                return Err(src.error(
                    "camera.fov",
                    "applies to perspective cameras only; use height",
                ));
            }
            let Some(height) = c.height else {
                return Err(src.error(
                    "camera",
                    "an orthographic camera needs height (scene units)",
                ));
            };
            Projection::Orthographic { height }
        }
        other => {
            return Err(src.error(
                "camera.type",
                format!("\"{other}\": expected \"perspective\" or \"orthographic\""),
            ))
        }
    };
    Camera::new(
        vec3(position),
        vec3(look_at),
        vec3(c.up),
        projection,
        aspect,
    )
    .map_err(|e| {
        let key = match e {
            voltrace_media::CameraError::Fov(_) => "camera.fov",
            voltrace_media::CameraError::Height(_) => "camera.height",
            voltrace_media::CameraError::UpParallel => "camera.up",
            _ => "camera.look_at",
        };
        src.error(key, e.to_string())
    })
}

pub(crate) fn colour(src: &Source, key: &str, s: Spectrum) -> Result<Vec3, SceneError> {
    let c = vec3(s.rgb());
    if c.is_finite() && c.cmpge(Vec3::ZERO).all() {
        Ok(c)
    } else {
        Err(src.error(key, format!("{c:?}: must be finite and >= 0")))
    }
}

fn non_negative(src: &Source, key: &str, v: f32) -> Result<f32, SceneError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(src.error(key, format!("{v}: must be finite and >= 0")))
    }
}

fn light(l: &LightDesc, src: &Source, at: &str) -> Result<Light, SceneError> {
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

fn medium(m: &MediumDesc, src: &Source, at: &str, base: &Path) -> Result<Medium, SceneError> {
    let kappa = non_negative(src, &format!("{at}.kappa"), m.kappa)?;
    let albedo = vec3(m.albedo.rgb());
    if !(albedo.cmpge(Vec3::ZERO).all() && albedo.cmple(Vec3::ONE).all()) {
        return Err(src.error(
            &format!("{at}.albedo"),
            format!("{:?}: each channel must lie in [0, 1]", m.albedo.rgb()),
        ));
    }
    let phase = match (m.phase.kind.as_str(), m.phase.g) {
        ("isotropic", None) => PhaseFunction::Isotropic,
        ("rayleigh", None) => PhaseFunction::Rayleigh,
        ("hg", g) => PhaseFunction::henyey_greenstein(g.unwrap_or(0.8))
            .map_err(|e| src.error(&format!("{at}.phase.g"), e))?,
        ("isotropic" | "rayleigh", Some(_)) => {
            return Err(src.error(&format!("{at}.phase.g"), "applies to type = \"hg\" only"))
        }
        (other, _) => {
            return Err(src.error(
                &format!("{at}.phase.type"),
                format!("\"{other}\": expected \"isotropic\", \"rayleigh\" or \"hg\""),
            ))
        }
    };
    if matches!(m.density.kind.as_str(), "homogeneous" | "height_fog") {
        return analytic(m, src, at, kappa, albedo, phase).map(Medium::Analytic);
    }
    let GridSource {
        grid,
        medium_from_grid,
        vdb,
    } = density(
        &m.density,
        Fill::Medium(m.bounds.as_ref()),
        src,
        &format!("{at}.density"),
        &format!("{at}.bounds"),
        base,
    )?;
    let transform = m
        .transform
        .as_ref()
        .map(|t| transform(t, src, &format!("{at}.transform")))
        .transpose()?;
    // An OpenVDB grid is placed by its file's transform first, then the medium's.
    let transform = match (transform, medium_from_grid) {
        (t, None) => t,
        (None, Some(g)) => Some(g),
        (Some(t), Some(g)) => Some(t * g),
    };
    // Per-voxel albedo and emission grids fill the density's box.
    let b = grid.bounds();
    let box_desc = crate::desc::BoundsDesc {
        min: b.min.to_array(),
        max: b.max.to_array(),
    };
    let side_grid = |d: &Option<DensityDesc>,
                     name: &str|
     -> Result<Option<(DensityGrid, String)>, SceneError> {
        let Some(d) = d else { return Ok(None) };
        let key = format!("{at}.{name}");
        let fill = Fill::Side(&box_desc, vdb.as_ref());
        Ok(Some((
            density(d, fill, src, &key, &format!("{at}.bounds"), base)?.grid,
            key,
        )))
    };
    let albedo_grid = side_grid(&m.albedo_grid, "albedo_grid")?;
    let emission_grid = side_grid(&m.emission_grid, "emission_grid")?.map(|(g, _)| g);
    let temperature = side_grid(&m.temperature_grid, "temperature_grid")?;
    if temperature.is_some() && (m.emission.is_some() || emission_grid.is_some()) {
        return Err(src.error(
            &format!("{at}.temperature_grid"),
            "replaces emission and emission_grid: give one or the other",
        ));
    }
    if m.blackbody_scale.is_some() && temperature.is_none() {
        return Err(src.error(
            &format!("{at}.blackbody_scale"),
            "applies with a temperature_grid only",
        ));
    }
    let mut medium = GridMedium::new(grid, kappa, albedo, phase, transform)
        .map_err(|e| src.error(at, e.to_string()))?;
    if let Some((g, key)) = albedo_grid {
        medium = medium
            .with_albedo_grid(g)
            .map_err(|e| src.error(&key, e.to_string()))?;
    }
    if m.emission.is_some() || emission_grid.is_some() {
        let key = format!("{at}.emission");
        let le = colour(src, &key, m.emission.unwrap_or(Spectrum::Scalar(1.0)))?;
        medium = medium
            .with_emission(le, emission_grid)
            .map_err(|e| src.error(&key, e.to_string()))?;
    }
    if let Some((t, key)) = temperature {
        medium = medium
            .with_temperature(t, m.blackbody_scale.unwrap_or(1e-3))
            .map_err(|e| src.error(&key, e.to_string()))?;
    }
    Ok(Medium::Grid(medium))
}

/// A homogeneous or height-fog medium: no grid, `kappa` is sigma0, `bounds` its box.
fn analytic(
    m: &MediumDesc,
    src: &Source,
    at: &str,
    kappa: f32,
    albedo: Vec3,
    phase: PhaseFunction,
) -> Result<AnalyticMedium, SceneError> {
    let d = &m.density;
    let kind = d.kind.as_str();
    let grid_only = [
        ("albedo_grid", m.albedo_grid.is_some()),
        ("emission_grid", m.emission_grid.is_some()),
        ("temperature_grid", m.temperature_grid.is_some()),
        ("blackbody_scale", m.blackbody_scale.is_some()),
        ("transform", m.transform.is_some()),
    ];
    if let Some((key, _)) = grid_only.iter().find(|(_, p)| *p) {
        return Err(src.error(
            &format!("{at}.{key}"),
            format!("does not apply to an analytic medium (density type \"{kind}\")"),
        ));
    }
    let present = [
        ("file", d.file.is_some()),
        ("value", d.value.is_some()),
        ("dims", d.dims.is_some()),
        ("beta", d.beta.is_some()),
        ("seed", d.seed.is_some()),
        ("envelope", d.envelope.is_some()),
        ("noise_weight", d.noise_weight.is_some()),
        ("threshold", d.threshold.is_some()),
        ("gain", d.gain.is_some()),
        ("edge_fade", d.edge_fade.is_some()),
        ("envelope_radii", d.envelope_radii.is_some()),
        ("envelope_weight", d.envelope_weight.is_some()),
        ("normalize", d.normalize.is_some()),
        ("frame", d.frame.is_some()),
        ("field", d.field.is_some()),
        ("grid", d.grid.is_some()),
        ("layout", d.layout.is_some()),
        (
            "scale_height",
            kind == "homogeneous" && d.scale_height.is_some(),
        ),
        ("base", kind == "homogeneous" && d.base.is_some()),
    ];
    if let Some((key, _)) = present.iter().find(|(_, p)| *p) {
        return Err(src.error(
            &format!("{at}.density.{key}"),
            format!("does not apply to density type \"{kind}\""),
        ));
    }
    let Some(b) = m.bounds else {
        return Err(src.error(
            &format!("{at}.bounds"),
            format!("density type \"{kind}\" needs bounds = {{ min = [..], max = [..] }}: the box it fills"),
        ));
    };
    let bounds = Bounds3::new(vec3(b.min), vec3(b.max));
    let profile = if kind == "homogeneous" {
        Profile::Constant
    } else {
        let Some(scale_height) = d.scale_height else {
            return Err(src.error(
                &format!("{at}.density"),
                "height_fog needs scale_height (scene units)",
            ));
        };
        Profile::Exponential {
            base: d.base.unwrap_or(b.min[2]),
            scale_height,
        }
    };
    let key = match profile {
        Profile::Constant => format!("{at}.bounds"),
        Profile::Exponential { .. } => format!("{at}.density"),
    };
    let mut medium = AnalyticMedium::new(bounds, kappa, profile, albedo, phase).map_err(|e| {
        let key = if matches!(e, voltrace_media::MediumError::Bounds(..)) {
            format!("{at}.bounds")
        } else {
            key.clone()
        };
        src.error(&key, e.to_string())
    })?;
    if let Some(e) = m.emission {
        let key = format!("{at}.emission");
        let le = colour(src, &key, e)?;
        medium = medium
            .with_emission(le)
            .map_err(|e| src.error(&key, e.to_string()))?;
    }
    Ok(medium)
}

/// A grid made from a `density` table.
struct GridSource {
    /// The values, over a box in the grid's own space.
    grid: DensityGrid,
    /// The rigid or affine part of an OpenVDB grid's placement that its box does not
    /// already hold; it comes before the medium's `transform`.
    medium_from_grid: Option<Affine3A>,
    /// An OpenVDB grid's voxels and transform.
    vdb: Option<VdbPlacement>,
}

/// An OpenVDB grid's voxels and placement, which its side grids must share.
#[derive(Clone, Debug)]
struct VdbPlacement {
    /// The voxels the grid holds: the active box grown by one voxel of background.
    voxels: IndexBounds,
    /// Index to medium space (the file's "world").
    world_from_index: DAffine3,
    /// `"file" grid "name"`, for messages.
    name: String,
}

/// The box of index `voxels` and the map from it to medium space, for an OpenVDB
/// grid with transform `world_from_index`. Voxel centres must land where the file
/// puts them. When the map's axes are orthogonal (every map but a sheared affine),
/// the box is scaled by the voxel size and only a rotation (or a reflection) is left
/// over, or nothing at all for scale-translate maps, whose box is then directly in
/// medium space (integrators that refuse scaling transforms, such as `p1`, accept
/// those). A sheared map stays whole, with the box in index space.
fn vdb_box(voxels: &IndexBounds, world_from_index: &DAffine3) -> (Bounds3, Option<Affine3A>) {
    let lo = DVec3::from(voxels.min.map(|v| v as f64)) - 0.5;
    let hi = DVec3::from(voxels.max.map(|v| v as f64)) + 0.5;
    let m = &world_from_index.matrix3;
    let cols = [m.x_axis, m.y_axis, m.z_axis];
    let s = cols.map(|c| c.length());
    let orthogonal =
        (0..3).all(|i| (0..3).all(|j| i == j || cols[i].dot(cols[j]).abs() <= 1e-9 * s[i] * s[j]));
    let f32_affine = |m: DMat3, t: DVec3| {
        Affine3A::from_cols(
            m.x_axis.as_vec3().into(),
            m.y_axis.as_vec3().into(),
            m.z_axis.as_vec3().into(),
            t.as_vec3().into(),
        )
    };
    if !orthogonal
        || s.iter()
            .any(|v| v.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater))
    {
        let b = Bounds3::new(lo.as_vec3(), hi.as_vec3());
        return (b, Some(f32_affine(*m, world_from_index.translation)));
    }
    let scale = DVec3::from(s);
    let rotation = DMat3::from_cols(cols[0] / s[0], cols[1] / s[1], cols[2] / s[2]);
    if rotation.abs_diff_eq(DMat3::IDENTITY, 1e-12) {
        // Scale and translate: the box itself lies in medium space
        let t = world_from_index.translation;
        let b = Bounds3::new((lo * scale + t).as_vec3(), (hi * scale + t).as_vec3());
        return (b, None);
    }
    let b = Bounds3::new((lo * scale).as_vec3(), (hi * scale).as_vec3());
    (b, Some(f32_affine(rotation, world_from_index.translation)))
}

/// How a grid is stored (`layout`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Layout {
    /// OpenVDB grids: sparse when large and mostly empty (see [`AUTO_SPARSE_VOXELS`]);
    /// other sources: dense.
    Auto,
    /// Every voxel stored.
    Dense,
    /// 8³ bricks where there is something.
    Sparse,
}

/// With `layout = "auto"`, an OpenVDB grid is stored sparse when its box holds more
/// than this many voxels (a 64 MiB dense copy) and its leaves and tiles cover less
/// than half of the box, or when a dense copy would exceed the voxel limit.
const AUTO_SPARSE_VOXELS: u64 = 1 << 24;

/// Which box a `density` table fills.
#[derive(Clone, Copy)]
enum Fill<'a> {
    /// A medium's density: its `bounds` key, if given.
    Medium(Option<&'a crate::desc::BoundsDesc>),
    /// A side grid (albedo, emission, temperature): the density's box, and the
    /// density's placement when it came from an OpenVDB file.
    Side(&'a crate::desc::BoundsDesc, Option<&'a VdbPlacement>),
}

fn density(
    d: &DensityDesc,
    fill: Fill,
    src: &Source,
    at: &str,
    bounds_key: &str,
    base: &Path,
) -> Result<GridSource, SceneError> {
    let bounds = match fill {
        Fill::Medium(b) => b,
        Fill::Side(b, _) => Some(b),
    };
    // Keys that belong to other density types are mistakes, not silently ignored.
    let used: &[&str] = match d.kind.as_str() {
        "npy" | "vol" => &["file", "layout"],
        "vdb" => &["file", "grid", "layout"],
        "constant" => &["value", "layout"],
        "particles" => &["file", "frame", "field", "layout"],
        "noise" => &[
            "dims",
            "beta",
            "seed",
            "envelope",
            "envelope_radii",
            "envelope_weight",
            "noise_weight",
            "threshold",
            "gain",
            "normalize",
            "edge_fade",
            "layout",
        ],
        other => {
            return Err(src.error(
                &format!("{at}.type"),
                format!("\"{other}\": expected \"npy\", \"vol\", \"vdb\", \"noise\", \"constant\", \"particles\", \"homogeneous\" or \"height_fog\""),
            ))
        }
    };
    let present = [
        ("file", d.file.is_some()),
        ("value", d.value.is_some()),
        ("dims", d.dims.is_some()),
        ("beta", d.beta.is_some()),
        ("seed", d.seed.is_some()),
        ("envelope", d.envelope.is_some()),
        ("envelope_radii", d.envelope_radii.is_some()),
        ("envelope_weight", d.envelope_weight.is_some()),
        ("noise_weight", d.noise_weight.is_some()),
        ("threshold", d.threshold.is_some()),
        ("gain", d.gain.is_some()),
        ("normalize", d.normalize.is_some()),
        ("edge_fade", d.edge_fade.is_some()),
        ("scale_height", d.scale_height.is_some()),
        ("base", d.base.is_some()),
        ("frame", d.frame.is_some()),
        ("field", d.field.is_some()),
        ("grid", d.grid.is_some()),
        ("layout", d.layout.is_some()),
    ];
    if let Some((key, _)) = present.iter().find(|(k, p)| *p && !used.contains(k)) {
        return Err(src.error(
            &format!("{at}.{key}"),
            format!("does not apply to density type \"{}\"", d.kind),
        ));
    }
    let explicit = bounds
        .map(|b| {
            let (min, max) = (vec3(b.min), vec3(b.max));
            if min.is_finite() && max.is_finite() && max.cmpgt(min).all() {
                Ok(Bounds3::new(min, max))
            } else {
                Err(src.error(
                    bounds_key,
                    format!(
                        "min {:?} max {:?}: need max > min on every axis",
                        b.min, b.max
                    ),
                ))
            }
        })
        .transpose()?;
    // Default box: longest side 1, voxels cubic, corner at the origin.
    let default_box = |dims: [usize; 3]| {
        let n = Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32);
        Bounds3::new(Vec3::ZERO, n / n.max_element())
    };
    let grid_err = |key: &str, e: voltrace_core::GridError| src.error(key, e.to_string());
    let file_key = format!("{at}.file");
    let path = |f: &Option<String>| -> Result<std::path::PathBuf, SceneError> {
        match f {
            Some(f) => Ok(base.join(f)),
            None => Err(src.error(at, format!("density type \"{}\" needs file", d.kind))),
        }
    };
    let layout = match d.layout.as_deref() {
        None | Some("auto") => Layout::Auto,
        Some("dense") => Layout::Dense,
        Some("sparse") => Layout::Sparse,
        Some(other) => {
            return Err(src.error(
                &format!("{at}.layout"),
                format!("\"{other}\": expected \"auto\", \"dense\" or \"sparse\""),
            ))
        }
    };
    let dense = match d.kind.as_str() {
        "vdb" => {
            let file = path(&d.file)?;
            return vdb_density(&file, d.grid.as_deref(), layout, fill, src, at, bounds_key);
        }
        "npy" => {
            let g = npy::read(&path(&d.file)?).map_err(|e| grid_err(&file_key, e))?;
            let b = explicit.unwrap_or_else(|| default_box(g.dims));
            DenseGrid::new(g.dims, g.data, b).map_err(|e| grid_err(&file_key, e))
        }
        "vol" => {
            let g = vol::read(&path(&d.file)?).map_err(|e| grid_err(&file_key, e))?;
            DenseGrid::new(g.dims, g.data, explicit.unwrap_or(g.bounds))
                .map_err(|e| grid_err(&file_key, e))
        }
        "particles" => {
            let field = d.field.as_deref().unwrap_or("density");
            if !matches!(field, "density" | "temperature") {
                return Err(src.error(
                    &format!("{at}.field"),
                    format!("\"{field}\": expected \"density\" or \"temperature\""),
                ));
            }
            let file = path(&d.file)?;
            let frame = d.frame.unwrap_or(0);
            let splat = particle_frame(&file, frame).map_err(|e| match e {
                ParticleLoad::File(e) => e,
                ParticleLoad::Frame(e) => src.error(&format!("{at}.frame"), e),
            })?;
            let grid = match field {
                "density" => splat.density,
                _ => splat.temperature,
            };
            match explicit {
                Some(b) if b != grid.bounds() => Err(src.error(
                    bounds_key,
                    format!(
                        "a particle grid fills the [grid] box of its particle file ({:?} to {:?}), not this box",
                        grid.bounds().min.to_array(),
                        grid.bounds().max.to_array()
                    ),
                )),
                _ => Ok(grid),
            }
        }
        "constant" => {
            let v = non_negative(src, &format!("{at}.value"), d.value.unwrap_or(1.0))?;
            let b = explicit.unwrap_or(Bounds3::new(Vec3::ZERO, Vec3::ONE));
            DenseGrid::constant(v, b).map_err(|e| grid_err(at, e))
        }
        _ => {
            let defaults = CloudParams::default();
            let envelope = match d.envelope.as_deref() {
                None | Some("ellipsoid") => Envelope::Ellipsoid,
                Some("none") => Envelope::None,
                Some(other) => {
                    return Err(src.error(
                        &format!("{at}.envelope"),
                        format!("\"{other}\": expected \"ellipsoid\" or \"none\""),
                    ))
                }
            };
            let params = CloudParams {
                dims: d.dims.unwrap_or(defaults.dims),
                beta: d.beta.unwrap_or(defaults.beta),
                seed: d.seed.unwrap_or(defaults.seed),
                envelope,
                envelope_radii: d.envelope_radii.unwrap_or(defaults.envelope_radii),
                envelope_weight: d.envelope_weight.unwrap_or(defaults.envelope_weight),
                noise_weight: d.noise_weight.unwrap_or(defaults.noise_weight),
                threshold: d.threshold.unwrap_or(defaults.threshold),
                gain: d.gain.unwrap_or(defaults.gain),
                normalize: d.normalize.unwrap_or(defaults.normalize),
                edge_fade: d.edge_fade.unwrap_or(defaults.edge_fade),
            };
            let data = voltrace_gen::cloud(&params).map_err(|e| match e {
                voltrace_gen::GenError::Param { key, message } => {
                    src.error(&format!("{at}.{key}"), message)
                }
                voltrace_gen::GenError::Grid(g) => src.error(&format!("{at}.dims"), g.to_string()),
                other => src.error(at, other.to_string()),
            })?;
            let b = explicit.unwrap_or_else(|| default_box(params.dims));
            DenseGrid::new(params.dims, data, b).map_err(|e| grid_err(at, e))
        }
    }?;
    // Bricks for the asking (a grid read whole is dense by default)
    let grid = match layout {
        Layout::Sparse => SparseGrid::from_dense(&dense)
            .map_err(|e| grid_err(at, e))?
            .into(),
        Layout::Auto | Layout::Dense => dense.into(),
    };
    Ok(GridSource {
        grid,
        medium_from_grid: None,
        vdb: None,
    })
}

/// Reads grid `name` of the OpenVDB file `file` (default: `"density"`, else the
/// first float grid) as a density over its active voxels grown by one voxel of
/// background, in index space, so that trilinear sampling falls to the background
/// across the outer voxels as OpenVDB's `BoxSampler` does. A side grid is read over
/// the density's voxels instead, and must share its transform.
fn vdb_density(
    file: &Path,
    name: Option<&str>,
    layout: Layout,
    fill: Fill,
    src: &Source,
    at: &str,
    bounds_key: &str,
) -> Result<GridSource, SceneError> {
    let file_key = format!("{at}.file");
    let grid_key = format!("{at}.grid");
    let like = match fill {
        Fill::Medium(Some(_)) => {
            return Err(src.error(
                bounds_key,
                "an OpenVDB grid fills its own voxels, placed by the file's transform: \
                 move it with transform, not bounds",
            ))
        }
        Fill::Medium(None) => None,
        Fill::Side(_, Some(p)) => Some(p),
        Fill::Side(_, None) => {
            return Err(src.error(
                &format!("{at}.type"),
                "an OpenVDB side grid is read on the voxels of the medium's density, \
                 which must come from an OpenVDB file too (density type \"vdb\")",
            ))
        }
    };
    // Open the file and pick the grid
    let vdb_err = |e: VdbError| match e {
        VdbError::UnknownGrid { .. } => src.error(&grid_key, e.to_string()),
        e => src.error(&file_key, e.to_string()),
    };
    let f = VdbFile::open(file).map_err(vdb_err)?;
    let name = match name {
        Some(n) => n.to_owned(),
        None => default_vdb_grid(&f).ok_or_else(|| {
            let list: Vec<String> = f
                .grids
                .iter()
                .map(|g| format!("\"{}\" ({})", g.name, g.grid_type))
                .collect();
            src.error(
                &file_key,
                format!(
                    "{}: no float grid to use as a density (grids present: {})",
                    file.display(),
                    if list.is_empty() {
                        "none".into()
                    } else {
                        list.join(", ")
                    }
                ),
            )
        })?,
    };
    let g = f.read_grid(&name).map_err(vdb_err)?;
    let what = format!("{}: grid \"{}\"", file.display(), g.name);
    let bad = |m: String| src.error(&file_key, format!("{what}: {m}"));
    if g.class() == Some("level set") {
        return Err(bad(
            "is a level set (signed distances), not a density; convert it \
             to a fog volume first (Houdini: VDB Convert; OpenVDB: sdfToFogVolume)"
                .into(),
        ));
    }
    // The voxels to hold, and the placement
    let voxels = match like {
        None => {
            if g.background() != 0.0 {
                return Err(bad(format!(
                    "has background {}: a density's background must be 0 (the density \
                     is zero outside the grid)",
                    g.background()
                )));
            }
            let Some(b) = g.active_bounds() else {
                return Err(bad("has no active voxels".into()));
            };
            let grow = |v: i32, by: i32| v.checked_add(by);
            match (0..3)
                .map(|a| Some((grow(b.min[a], -1)?, grow(b.max[a], 1)?)))
                .collect::<Option<Vec<_>>>()
            {
                Some(r) => IndexBounds {
                    min: [r[0].0, r[1].0, r[2].0],
                    max: [r[0].1, r[1].1, r[2].1],
                },
                None => {
                    return Err(bad(format!(
                        "active box {b:?} is at the end of index space"
                    )))
                }
            }
        }
        Some(p) => {
            let (a, b) = (&p.world_from_index, &g.transform.world_from_index);
            let scale = a
                .matrix3
                .to_cols_array()
                .iter()
                .fold(0.0f64, |m, v| m.max(v.abs()));
            if !a.abs_diff_eq(*b, 1e-6 * scale.max(1e-30)) {
                return Err(bad(format!(
                    "its transform differs from that of the density ({}): a side grid is \
                     read on the density's voxels, so both must share one index space",
                    p.name
                )));
            }
            p.voxels
        }
    };
    // Every value in the box must be a density: finite and >= 0
    let check = |ijk: [i32; 3], v: f32| -> Result<(), SceneError> {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(bad(format!(
                "voxel {ijk:?} is {v}: values must be finite and >= 0"
            )))
        }
    };
    let inside = |p: [i32; 3]| (0..3).all(|a| p[a] >= voxels.min[a] && p[a] <= voxels.max[a]);
    for l in g.leaves() {
        for (n, &v) in l.values.iter().enumerate() {
            let ijk = l.coord(n);
            if inside(ijk) {
                check(ijk, v)?;
            }
        }
    }
    for t in g.tiles() {
        let hi = t.origin.map(|o| o.saturating_add(t.dim as i32 - 1));
        if (0..3).all(|a| t.origin[a] <= voxels.max[a] && hi[a] >= voxels.min[a]) {
            check(t.origin, t.value)?;
        }
    }
    if !(g.background().is_finite() && g.background() >= 0.0) {
        return Err(bad(format!(
            "has background {}: values must be finite and >= 0",
            g.background()
        )));
    }
    // A side grid fills the density's box; a density gets its box from the voxels
    let (bounds, medium_from_grid) = match fill {
        Fill::Side(b, _) => (Bounds3::new(vec3(b.min), vec3(b.max)), None),
        Fill::Medium(_) => vdb_box(&voxels, &g.transform.world_from_index),
    };
    // Dense, or bricks on the file's leaves
    let box_voxels = voxels
        .dims()
        .iter()
        .fold(1u64, |a, &n| a.saturating_mul(n as u64));
    let sparse = match layout {
        Layout::Dense => false,
        Layout::Sparse => true,
        Layout::Auto => {
            box_voxels > voltrace_core::grid::max_voxels()
                || (box_voxels > AUTO_SPARSE_VOXELS && 2 * stored_voxels(&g, &voxels) < box_voxels)
        }
    };
    let grid: DensityGrid = if sparse {
        vdb_sparse(&g, &voxels, bounds)
            .map_err(|e| src.error(&file_key, format!("{what}: {e}")))?
            .into()
    } else {
        let d = g.to_dense_in(voxels).map_err(|e| {
            let hint = match e {
                VdbError::Dense {
                    source: GridError::TooLarge { .. } | GridError::OutOfMemory { .. },
                    ..
                } => "; layout = \"sparse\" stores only the bricks present",
                _ => "",
            };
            src.error(&file_key, format!("{e}{hint}"))
        })?;
        DenseGrid::new(d.dims, d.data, bounds)
            .map_err(|e| src.error(&file_key, format!("{what}: {e}")))?
            .into()
    };
    Ok(GridSource {
        grid,
        medium_from_grid,
        vdb: Some(VdbPlacement {
            voxels,
            world_from_index: g.transform.world_from_index,
            name: what,
        }),
    })
}

/// Voxels the leaves and tiles of `g` store inside `voxels` (whole leaves).
fn stored_voxels(g: &voltrace_vdb::VdbGrid, voxels: &IndexBounds) -> u64 {
    let overlap = |lo: [i32; 3], dim: i64| -> u64 {
        (0..3)
            .map(|a| {
                let a0 = (lo[a] as i64).max(voxels.min[a] as i64);
                let a1 = (lo[a] as i64 + dim - 1).min(voxels.max[a] as i64);
                (a1 - a0 + 1).max(0) as u64
            })
            .product()
    };
    let leaves = g
        .leaves()
        .iter()
        .filter(|l| overlap(l.origin, 8) > 0)
        .count() as u64
        * 512;
    let tiles: u64 = g
        .tiles()
        .iter()
        .map(|t| overlap(t.origin, t.dim as i64))
        .sum();
    leaves.saturating_add(tiles)
}

/// The grid's values over `voxels` as 8³ bricks on its 8-aligned leaves (tiles as
/// constant bricks), over `bounds`.
fn vdb_sparse(
    g: &voltrace_vdb::VdbGrid,
    voxels: &IndexBounds,
    bounds: Bounds3,
) -> Result<SparseGrid, GridError> {
    use voltrace_core::grid::sparse::brick_offset;
    use voltrace_vdb::Leaf;
    let shift = voxels.min.map(|m| m.rem_euclid(8) as u32);
    let mut b = SparseGridBuilder::new(voxels.dims(), bounds, g.background(), shift)?;
    let bd = b.brick_dims();
    // Brick cell of index coordinate c along axis a: (c - floor8(min)) / 8
    let origin = voxels.min.map(|m| m as i64 - m.rem_euclid(8) as i64);
    let cell_of = |c: i64, a: usize| (c - origin[a]).div_euclid(8);
    for t in g.tiles() {
        let lo = [0, 1, 2].map(|a| cell_of(t.origin[a] as i64, a).max(0));
        let hi = [0, 1, 2]
            .map(|a| cell_of(t.origin[a] as i64 + t.dim as i64 - 1, a).min(bd[a] as i64 - 1));
        if (0..3).any(|a| lo[a] > hi[a]) {
            continue;
        }
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    b.fill([x as usize, y as usize, z as usize], t.value)?;
                }
            }
        }
    }
    for l in g.leaves() {
        let c = [0, 1, 2].map(|a| cell_of(l.origin[a] as i64, a));
        if (0..3).any(|a| c[a] < 0 || c[a] >= bd[a] as i64) {
            continue;
        }
        let brick = b.brick_mut(c.map(|v| v as usize))?;
        // OpenVDB leaves run z fastest, bricks x fastest
        for x in 0..8 {
            for y in 0..8 {
                for z in 0..8 {
                    brick[brick_offset(x, y, z)] = l.values[Leaf::offset(x, y, z)];
                }
            }
        }
    }
    b.build()
}

/// The grid a `vdb` density reads by default: `"density"`, else the first float grid.
fn default_vdb_grid(f: &VdbFile) -> Option<String> {
    let float = |t: &str| t.starts_with("Tree_float_") || t.starts_with("Tree_double_");
    f.grids
        .iter()
        .find(|g| g.name == "density" && float(&g.grid_type))
        .or_else(|| f.grids.iter().find(|g| float(&g.grid_type)))
        .map(|g| g.name.clone())
}

/// Why a particle density could not be made.
enum ParticleLoad {
    /// The particle file is bad (its own located error).
    File(SceneError),
    /// The simulation or splat failed.
    Frame(String),
}

thread_local! {
    /// The last particle frame splatted on this thread: a medium's density and its
    /// temperature grid name the same frame, which is simulated once.
    static LAST_SPLAT: std::cell::RefCell<Option<(std::path::PathBuf, usize, voltrace_gen::particles::Splat)>> =
        const { std::cell::RefCell::new(None) };
}

/// Simulates frame `frame` of the particle file at `file` and splats it.
fn particle_frame(
    file: &Path,
    frame: usize,
) -> Result<voltrace_gen::particles::Splat, ParticleLoad> {
    let hit = LAST_SPLAT.with(|c| {
        c.borrow()
            .as_ref()
            .filter(|(f, n, _)| f == file && *n == frame)
            .map(|(_, _, s)| s.clone())
    });
    if let Some(s) = hit {
        return Ok(s);
    }
    let system = crate::particles::load_particles(file).map_err(ParticleLoad::File)?;
    if frame >= system.frames {
        return Err(ParticleLoad::Frame(format!(
            "frame {frame}: the particle file {} has frames 0..{}",
            file.display(),
            system.frames
        )));
    }
    let splat = crate::particles::simulate_frame(&system, frame)
        .map_err(|e| ParticleLoad::Frame(e.to_string()))?;
    LAST_SPLAT.with(|c| *c.borrow_mut() = Some((file.to_owned(), frame, splat.clone())));
    Ok(splat)
}

/// `transform = { scale, rotate, translate }` at `key`, applied in that order.
pub(crate) fn transform(
    t: &crate::desc::TransformDesc,
    src: &Source,
    key: &str,
) -> Result<Affine3A, SceneError> {
    let scale = match t.scale {
        None => Vec3::ONE,
        Some(s) => vec3(s.rgb()),
    };
    if !(scale.is_finite() && scale.abs().cmpgt(Vec3::splat(1e-12)).all()) {
        return Err(src.error(
            &format!("{key}.scale"),
            format!("{scale:?}: must be finite and non-zero"),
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
    finite(src, &format!("{key}.translate"), &translate.to_array())?;
    Ok(Affine3A::from_scale_rotation_translation(
        scale, rotation, translate,
    ))
}
