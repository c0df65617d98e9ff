//! `[[medium]]`: a grid medium (a density source, optional albedo (grey or RGB),
//! emission and temperature grids, a placement) or an analytic one (homogeneous,
//! height fog).

use super::density::{albedo_density, density, Fill, GridSource};
use super::transform::{split_scale, transform};
use crate::checks::{colour, finite, non_negative, vec3};
use crate::desc::{
    BoundsDesc, DensityDesc, InterpolationDesc, MediumDesc, PhaseDesc, SolidDesc, Spectrum,
    TransformDesc,
};
use crate::error::{SceneError, Source};
use glam::{Affine3A, Vec3};
use std::path::Path;
use voltrace_core::grid::{DetailNoise, Reconstruction};
use voltrace_core::phase::TwoLobeError;
use voltrace_core::{Bounds3, DensityGrid, GridError, PhaseFunction};
use voltrace_geometry::TriangleMesh;
use voltrace_media::{AnalyticMedium, GridMedium, Medium, MediumError, Profile, Region, Solid};

/// The medium `m`, whose table is at `at` (`medium[1]`); files are read from `base`.
pub(crate) fn medium(
    m: &MediumDesc,
    src: &Source,
    at: &str,
    base: &Path,
) -> Result<Medium, SceneError> {
    let kappa = non_negative(src, &format!("{at}.kappa"), m.kappa)?;
    let albedo = vec3(m.albedo.rgb());
    if !(albedo.cmpge(Vec3::ZERO).all() && albedo.cmple(Vec3::ONE).all()) {
        return Err(src.error(
            &format!("{at}.albedo"),
            format!("{:?}: each channel must lie in [0, 1]", m.albedo.rgb()),
        ));
    }
    let phase = phase(&m.phase, src, &format!("{at}.phase"), base)?;
    if matches!(
        m.density,
        DensityDesc::Homogeneous | DensityDesc::HeightFog { .. }
    ) {
        if m.velocity.is_some() {
            return Err(src.error(
                &format!("{at}.velocity"),
                "applies to grid media only (a homogeneous or height fog medium fills its box for all time)",
            ));
        }
        let medium = analytic(m, src, at, kappa, albedo, phase, &region(m, src, at, base)?)?;
        return Ok(Medium::Analytic(medium));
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
    // An OpenVDB grid is placed by its file's transform first, then the medium's
    let transform = match (transform, medium_from_grid) {
        (t, None) => t,
        (None, Some(g)) => Some(g),
        (Some(t), Some(g)) => Some(t * g),
    };
    // A scale with orthogonal axes goes into the box, the transform stays rigid
    let (grid, transform) = match transform.as_ref().and_then(split_scale) {
        Some((rigid, s)) => {
            let b = grid.bounds();
            let scaled = grid
                .with_bounds(Bounds3::new(b.min * s, b.max * s))
                .map_err(|e| src.error(&format!("{at}.transform"), e.to_string()))?;
            (scaled, Some(rigid))
        }
        None => (grid, transform),
    };
    let grid = refine(grid, m, src, at)?;
    // Per-voxel albedo and emission grids fill the density's box
    let b = grid.bounds();
    let box_desc = BoundsDesc {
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
    let albedo_grid = m
        .albedo_grid
        .as_ref()
        .map(|d| {
            let key = format!("{at}.albedo_grid");
            let fill = Fill::Side(&box_desc, vdb.as_ref());
            albedo_density(d, fill, src, &key, &format!("{at}.bounds"), base).map(|g| (g, key))
        })
        .transpose()?;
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
    if let Some(v) = m.velocity {
        let key = format!("{at}.velocity");
        finite(src, &key, &v)?;
        medium = medium
            .with_velocity(vec3(v))
            .map_err(|e| src.error(&key, e.to_string()))?;
    }
    if let Some(r) = region(m, src, at, base)? {
        medium = medium
            .with_region(r)
            .map_err(|e| src.error(&format!("{at}.inside"), e.to_string()))?;
    }
    Ok(Medium::Grid(medium))
}

/// The region of `inside` and `holes`, if either is given.
fn region(
    m: &MediumDesc,
    src: &Source,
    at: &str,
    base: &Path,
) -> Result<Option<Region>, SceneError> {
    if m.inside.is_none() && m.holes.is_empty() {
        return Ok(None);
    }
    let inside = m
        .inside
        .as_ref()
        .map(|s| solid(s, src, &format!("{at}.inside"), base))
        .transpose()?;
    let holes = m
        .holes
        .iter()
        .enumerate()
        .map(|(i, h)| solid(h, src, &format!("{at}.holes[{i}]"), base))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Some(Region::new(inside, holes)))
}

/// The closed shape `s` at `at`; a mesh file is read from `base`.
fn solid(s: &SolidDesc, src: &Source, at: &str, base: &Path) -> Result<Solid, SceneError> {
    let place = |t: &Option<TransformDesc>| -> Result<Affine3A, SceneError> {
        t.as_ref()
            .map(|t| transform(t, src, &format!("{at}.transform")))
            .transpose()
            .map(|t| t.unwrap_or(Affine3A::IDENTITY))
    };
    match s {
        SolidDesc::Sphere { center, radius } => {
            finite(src, &format!("{at}.center"), center)?;
            Solid::sphere(vec3(*center), *radius)
                .map_err(|e| src.error(&format!("{at}.radius"), e.to_string()))
        }
        SolidDesc::Box {
            min,
            max,
            transform: t,
        } => {
            let (lo, hi) = (vec3(*min), vec3(*max));
            if !(lo.is_finite() && hi.is_finite() && hi.cmpgt(lo).all()) {
                return Err(src.error(
                    &format!("{at}.max"),
                    format!("{max:?}: must be finite and above min {min:?} on every axis"),
                ));
            }
            let unit = Affine3A::from_scale_rotation_translation(
                0.5 * (hi - lo),
                glam::Quat::IDENTITY,
                0.5 * (hi + lo),
            );
            Solid::cube(place(t)? * unit).map_err(|e| src.error(at, e.to_string()))
        }
        SolidDesc::Mesh { file, transform: t } => {
            let mesh = TriangleMesh::load_mesh(&base.join(file))
                .map_err(|e| src.error(&format!("{at}.file"), e.to_string()))?;
            Solid::mesh(&mesh, &place(t)?)
                .map_err(|e| src.error(&format!("{at}.file"), e.to_string()))
        }
    }
}

/// The density seen through the medium's `interpolation` and `detail`.
fn refine(
    grid: DensityGrid,
    m: &MediumDesc,
    src: &Source,
    at: &str,
) -> Result<DensityGrid, SceneError> {
    let reconstruction = match m.interpolation {
        InterpolationDesc::Trilinear => Reconstruction::Trilinear,
        InterpolationDesc::Tricubic => Reconstruction::Tricubic,
        InterpolationDesc::Bspline => Reconstruction::BSpline,
    };
    let detail = m
        .detail
        .map(|d| {
            DetailNoise::new(d.amplitude, d.size, d.octaves, d.seed).map_err(|e| match e {
                GridError::Parameter { name, .. } => {
                    src.error(&format!("{at}.detail.{name}"), e.to_string())
                }
                e => src.error(&format!("{at}.detail"), e.to_string()),
            })
        })
        .transpose()?;
    grid.refined(reconstruction, detail)
        .map_err(|e| src.error(&format!("{at}.interpolation"), e.to_string()))
}

/// The phase function of `phase = { type, ... }` at `at`; a table file is read from
/// `base`. Errors name the key at fault (`{at}.g1`, `{at}.diameter`, `{at}.file`, ...);
/// a bad table's message names the table file and its line.
fn phase(p: &PhaseDesc, src: &Source, at: &str, base: &Path) -> Result<PhaseFunction, SceneError> {
    match p {
        PhaseDesc::Isotropic => Ok(PhaseFunction::Isotropic),
        PhaseDesc::Rayleigh => Ok(PhaseFunction::Rayleigh),
        PhaseDesc::Hg { g } => {
            PhaseFunction::henyey_greenstein(*g).map_err(|e| src.error(&format!("{at}.g"), e))
        }
        PhaseDesc::TwoLobeHg { g1, g2, w } => {
            PhaseFunction::two_lobe_hg(*g1, *g2, *w).map_err(|e| {
                let (key, what) = match e {
                    TwoLobeError::G1(e) => ("g1", e.to_string()),
                    TwoLobeError::G2(e) => ("g2", e.to_string()),
                    TwoLobeError::Weight { .. } => ("w", e.to_string()),
                };
                src.error(&format!("{at}.{key}"), what)
            })
        }
        PhaseDesc::Mie { diameter } => PhaseFunction::mie_approx(*diameter)
            .map_err(|e| src.error(&format!("{at}.diameter"), e)),
        PhaseDesc::Tabulated { file } => PhaseFunction::tabulated_from_file(base.join(file))
            .map_err(|e| src.error(&format!("{at}.file"), e)),
    }
}

/// A homogeneous or height-fog medium: no grid, `kappa` is sigma0, `bounds` its box.
fn analytic(
    m: &MediumDesc,
    src: &Source,
    at: &str,
    kappa: f32,
    albedo: Vec3,
    phase: PhaseFunction,
    region: &Option<Region>,
) -> Result<AnalyticMedium, SceneError> {
    let kind = m.density.type_name();
    let grid_only = [
        ("albedo_grid", m.albedo_grid.is_some()),
        ("emission_grid", m.emission_grid.is_some()),
        ("temperature_grid", m.temperature_grid.is_some()),
        ("blackbody_scale", m.blackbody_scale.is_some()),
        ("transform", m.transform.is_some()),
        (
            "interpolation",
            m.interpolation != InterpolationDesc::Trilinear,
        ),
        ("detail", m.detail.is_some()),
    ];
    if let Some((key, _)) = grid_only.iter().find(|(_, p)| *p) {
        return Err(src.error(
            &format!("{at}.{key}"),
            format!("does not apply to an analytic medium (density type \"{kind}\")"),
        ));
    }
    let inside_box = region
        .as_ref()
        .and_then(|r| r.inside.as_ref())
        .map(|s| s.bounds());
    let b = match (m.bounds, inside_box) {
        (Some(b), _) => b,
        (None, Some(b)) => BoundsDesc {
            min: b.min.to_array(),
            max: b.max.to_array(),
        },
        (None, None) => {
            return Err(src.error(
                &format!("{at}.bounds"),
                format!(
                "density type \"{kind}\" needs bounds = {{ min = [..], max = [..] }} (the box it \
                     fills) or inside = {{ ... }} (a shape)"
            ),
            ))
        }
    };
    let bounds = Bounds3::new(vec3(b.min), vec3(b.max));
    let profile = match m.density {
        DensityDesc::HeightFog { scale_height, base } => Profile::Exponential {
            base: base.unwrap_or(b.min[2]),
            scale_height,
        },
        _ => Profile::Constant,
    };
    let key = match profile {
        Profile::Constant => format!("{at}.bounds"),
        Profile::Exponential { .. } => format!("{at}.density"),
    };
    let mut medium = AnalyticMedium::new(bounds, kappa, profile, albedo, phase).map_err(|e| {
        let key = if matches!(e, MediumError::Bounds(..)) {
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
    if let Some(r) = region {
        medium = medium.with_region(r.clone());
    }
    Ok(medium)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::tests::{desc_of, source, MINIMAL};

    fn medium_of(table: &str) -> Result<Medium, String> {
        medium_in(table, Path::new("."))
    }

    /// [`medium_of`], files read from `base`.
    fn medium_in(table: &str, base: &Path) -> Result<Medium, String> {
        let text = format!("{MINIMAL}[[medium]]\n{table}\n");
        let desc = desc_of(&text);
        medium(&desc.media[0], &source(&text), "medium[0]", base).map_err(|e| e.to_string())
    }

    /// An RGB albedo grid from a 3-channel .vol fills the density's box (not the
    /// file's unit cube) and multiplies the albedo channel by channel.
    #[test]
    fn a_three_channel_vol_albedo_grid_is_rgb() {
        let dir = tempfile::tempdir().unwrap();
        // 2 x 1 x 1 voxels: red rises along x, green falls, blue stays
        let values = [0.2f32, 0.9, 0.5, 0.8, 0.1, 0.5];
        let mut bytes = b"VOL\x03".to_vec();
        for v in [1i32, 2, 1, 1, 3] {
            bytes.extend(v.to_le_bytes());
        }
        for v in [0.0f32, 0.0, 0.0, 1.0, 1.0, 1.0].into_iter().chain(values) {
            bytes.extend(v.to_le_bytes());
        }
        std::fs::write(dir.path().join("a.vol"), &bytes).unwrap();
        let table = "albedo = [1, 0.5, 1]\ndensity = { type = \"constant\" }\nbounds = { min = [0, 0, 0], max = [2, 1, 1] }\nalbedo_grid = { type = \"vol\", file = \"a.vol\" }";
        let m = medium_in(table, dir.path()).unwrap();
        let g = m.as_grid().unwrap();
        let a = g.albedo_grid.as_ref().unwrap();
        assert_eq!((a.channels(), a.bounds()), (3, g.density.bounds()));
        // At the voxel centres (x = 0.5 and 1.5) and halfway between them
        let at = |x: f32| m.albedo_at(Vec3::new(x, 0.5, 0.5));
        for (x, want) in [
            (0.5, Vec3::new(0.2, 0.5 * 0.9, 0.5)),
            (1.5, Vec3::new(0.8, 0.5 * 0.1, 0.5)),
            (1.0, Vec3::new(0.5, 0.5 * 0.5, 0.5)),
        ] {
            assert!((at(x) - want).abs().max_element() < 1e-6, "{x}: {}", at(x));
        }
        // A channel above 1 is an error at the key
        bytes[48 + 4 * 5..].copy_from_slice(&1.5f32.to_le_bytes());
        std::fs::write(dir.path().join("a.vol"), &bytes).unwrap();
        let e = medium_in(table, dir.path()).unwrap_err();
        assert!(
            e.starts_with("s.toml:8: medium[0].albedo_grid: the albedo grid reaches 1.5"),
            "{e}"
        );
    }

    /// `inside` and `holes`: a region of spheres, boxes and meshes; a homogeneous medium
    /// without bounds fills its shape's box; bad shapes are errors at their keys.
    #[test]
    fn inside_and_holes_make_a_region() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("tet.obj"),
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
        )
        .unwrap();
        let table = "density = { type = \"homogeneous\" }\n\
                     inside = { type = \"sphere\", center = [1, 2, 3], radius = 0.5 }\n\
                     holes = [{ type = \"box\", min = [-1, -1, -1], max = [1, 1, 1], transform = { scale = 0.1, translate = [1, 2, 3] } },\n\
                     { type = \"mesh\", file = \"tet.obj\", transform = { scale = 0.2, translate = [1, 2, 3.2] } }]";
        let m = medium_in(table, dir.path()).unwrap();
        let a = m.as_analytic().unwrap();
        assert_eq!(
            a.bounds,
            Bounds3::new(Vec3::new(0.5, 1.5, 2.5), Vec3::new(1.5, 2.5, 3.5))
        );
        let c = Vec3::new(1.0, 2.0, 3.0);
        // In the ball, not in the box hole, not in the tetrahedron hole.
        assert!(m.sigma_t(c + Vec3::new(0.3, 0.0, 0.0)) > 0.0);
        assert_eq!(m.sigma_t(c), 0.0);
        assert_eq!(m.sigma_t(c + Vec3::new(0.02, 0.02, 0.25)), 0.0);
        assert_eq!(m.sigma_t(c + Vec3::new(0.45, 0.3, 0.0)), 0.0);
        for (table, want) in [
            (
                "density = { type = \"homogeneous\" }\ninside = { type = \"sphere\", center = [0, 0, 0], radius = -1 }",
                "s.toml:6: medium[0].inside.radius: the medium's region: a sphere needs",
            ),
            (
                "density = { type = \"constant\" }\nholes = [{ type = \"mesh\", file = \"none.obj\" }]",
                "s.toml:6: medium[0].holes[0].file: ",
            ),
            (
                "density = { type = \"constant\" }\ninside = { type = \"box\", min = [0, 0, 0], max = [1, 0, 1] }",
                "s.toml:6: medium[0].inside.max: [1.0, 0.0, 1.0]: must be finite and above min",
            ),
            (
                "density = { type = \"constant\" }\ninside = { type = \"sphere\", center = [0, 0, 0], radius = 1 }\nvelocity = [1, 0, 0]",
                "s.toml:6: medium[0].inside: the medium's region: a moving medium",
            ),
        ] {
            let e = medium_in(table, dir.path()).unwrap_err();
            assert!(e.starts_with(want), "{e}\nwant {want}");
        }
    }

    /// The phase function of a constant grid medium with `phase = {table}`, files
    /// read from `base`.
    fn phase_of(table: &str, base: &Path) -> Result<PhaseFunction, String> {
        let text =
            format!("{MINIMAL}[[medium]]\nphase = {table}\ndensity = {{ type = \"constant\" }}\n");
        let desc = desc_of(&text);
        let m =
            medium(&desc.media[0], &source(&text), "medium[0]", base).map_err(|e| e.to_string())?;
        let Medium::Grid(g) = m else {
            panic!("a grid medium")
        };
        Ok(g.phase)
    }

    /// Every integrator that takes an albedo grid takes an RGB one, through the same
    /// lookup: albedo 1 times a one-voxel RGB grid renders exactly as that RGB albedo.
    #[test]
    fn every_integrator_renders_an_rgb_albedo_grid_as_that_albedo() {
        let dir = tempfile::tempdir().unwrap();
        let mut bytes = b"VOL\x03".to_vec();
        for v in [1i32, 1, 1, 1, 3] {
            bytes.extend(v.to_le_bytes());
        }
        for v in [0.0f32, 0.0, 0.0, 1.0, 1.0, 1.0, 0.5, 0.8, 0.3] {
            bytes.extend(v.to_le_bytes());
        }
        std::fs::write(dir.path().join("a.vol"), &bytes).unwrap();
        let render = |integrator: &str, albedo: &str| {
            let text = format!(
                "{MINIMAL}[render]\nwidth = 8\nheight = 8\nspp = 2\nintegrator = \"{integrator}\"\n\
                 [[light]]\ntype = \"point\"\nposition = [1.5, -1, 1.5]\nintensity = 4\n\
                 [[medium]]\nkappa = 6\ndensity = {{ type = \"noise\", dims = [8, 8, 8], seed = 3 }}\n{albedo}\n"
            );
            let loaded = crate::build::build(&desc_of(&text), &source(&text), dir.path())
                .unwrap_or_else(|e| panic!("{e}"));
            let film = loaded
                .integrator
                .render(&loaded.scene, &loaded.settings, &|_| {})
                .unwrap();
            film.rgb
        };
        for integrator in ["path", "single_scatter", "p1"] {
            let gridded = render(
                integrator,
                "albedo = 1\nalbedo_grid = { type = \"vol\", file = \"a.vol\" }",
            );
            let plain = render(integrator, "albedo = [0.5, 0.8, 0.3]");
            assert!(gridded == plain, "{integrator}");
            // Not the grey albedo of any one channel
            let grey = render(integrator, "albedo = 0.5");
            assert!(gridded != grey, "{integrator}");
        }
    }

    #[test]
    fn cloud_phase_functions_build() {
        let here = Path::new(".");
        assert_eq!(
            phase_of(
                "{ type = \"two_lobe_hg\", g1 = 0.9, g2 = -0.3, w = 0.8 }",
                here
            ),
            Ok(PhaseFunction::two_lobe_hg(0.9, -0.3, 0.8).unwrap())
        );
        assert_eq!(
            phase_of("{ type = \"mie\", diameter = 20.0 }", here),
            Ok(PhaseFunction::mie_approx(20.0).unwrap())
        );
        // The table file is found relative to the scene's directory.
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("phase.txt"), "-1 1\n0 2\n1 4\n").unwrap();
        assert_eq!(
            phase_of("{ type = \"tabulated\", file = \"phase.txt\" }", dir.path()),
            Ok(PhaseFunction::tabulated(&[-1.0, 0.0, 1.0], &[1.0, 2.0, 4.0]).unwrap())
        );
    }

    #[test]
    fn grid_media_take_kappa_albedo_phase_and_side_grids() {
        let m = medium_of("kappa = 3\nalbedo = [0.5, 0.6, 0.7]\nphase = { type = \"hg\", g = 0.3 }\ndensity = { type = \"constant\", value = 2 }\nemission = 0.5").unwrap();
        let Medium::Grid(g) = &m else {
            panic!("a grid medium")
        };
        assert_eq!((g.kappa, g.albedo), (3.0, Vec3::new(0.5, 0.6, 0.7)));
        assert_eq!(g.phase, PhaseFunction::henyey_greenstein(0.3).unwrap());
        assert_eq!(m.sigma_t(Vec3::splat(0.5)), 6.0);
        assert_eq!(g.emission, Vec3::splat(0.5));
        let m = medium_of(
            "density = { type = \"constant\" }\nalbedo_grid = { type = \"constant\", value = 0.5 }",
        )
        .unwrap();
        let Medium::Grid(g) = &m else {
            panic!("a grid medium")
        };
        assert!(g.albedo_grid.is_some());
    }

    /// A scaled transform goes into the box: the medium is the same in the world, its
    /// transform is rigid (p1 renders it) and its side grids fill the scaled box.
    #[test]
    fn a_scaled_transform_stretches_the_box_and_leaves_a_rigid_transform() {
        let density = "density = { type = \"noise\", dims = [8, 6, 4], seed = 2 }\nalbedo_grid = { type = \"constant\", value = 0.5 }";
        let plain = medium_of(density).unwrap();
        let scaled = medium_of(&format!(
            "{density}\ntransform = {{ scale = [2, 3, 0.5], rotate = {{ axis = [0, 0, 1], degrees = 90 }}, translate = [1, 0, 0] }}"
        ))
        .unwrap();
        let (Medium::Grid(p), Medium::Grid(s)) = (&plain, &scaled) else {
            panic!("grid media")
        };
        assert!((s.world_from_medium().matrix3.determinant() - 1.0).abs() < 1e-5);
        let (pb, sb) = (p.density.bounds(), s.density.bounds());
        assert!((sb.extent() - pb.extent() * Vec3::new(2.0, 3.0, 0.5)).length() < 1e-5);
        assert_eq!(s.albedo_grid.as_ref().unwrap().bounds(), sb);
        // The same density at the same world point.
        let rotate = glam::Quat::from_rotation_z(90f32.to_radians());
        let mut dense = 0;
        for k in 0..125 {
            let at = Vec3::new((k % 5) as f32, ((k / 5) % 5) as f32, (k / 25) as f32);
            let q = pb.min + pb.extent() * (at + Vec3::splat(0.5)) / 5.0;
            let world = rotate * (q * Vec3::new(2.0, 3.0, 0.5)) + Vec3::X;
            let (a, b) = (plain.sigma_t(q), scaled.sigma_t(world));
            assert!((a - b).abs() <= 1e-4 * a.max(1.0), "{q}: {a} against {b}");
            dense += usize::from(a > 0.0);
        }
        assert!(dense > 10, "{dense} of 125 points in the medium");
    }

    #[test]
    fn analytic_media_fill_their_bounds() {
        let b = "bounds = { min = [0, 0, 0], max = [1, 1, 2] }";
        let m = medium_of(&format!(
            "kappa = 2\ndensity = {{ type = \"homogeneous\" }}\n{b}"
        ))
        .unwrap();
        assert_eq!(m.sigma_t(Vec3::new(0.5, 0.5, 1.5)), 2.0);
        let m = medium_of(&format!(
            "density = {{ type = \"height_fog\", scale_height = 0.5, base = 1 }}\n{b}"
        ))
        .unwrap();
        let Medium::Analytic(a) = &m else {
            panic!("an analytic medium")
        };
        assert_eq!(
            a.profile,
            Profile::Exponential {
                base: 1.0,
                scale_height: 0.5
            }
        );
    }

    #[test]
    fn wrong_phase_keys_are_parse_errors_at_their_line() {
        for (phase, want) in [
            ("{ type = \"rayleigh\", g = 0.2 }", "s.toml:5: medium[0].phase.g: unknown field `g`, there are no fields"),
            ("{ type = \"cornette_shanks\" }", "s.toml:5: medium[0].phase.type: unknown variant `cornette_shanks`, expected one of `isotropic`, `rayleigh`, `hg`, `two_lobe_hg`, `mie`, `tabulated`"),
            ("{ type = \"mie\" }", "s.toml:5: medium[0].phase: missing field `diameter`"),
            ("{ type = \"tabulated\", file = 3 }", "s.toml:5: medium[0].phase.file: invalid type: integer `3`, expected a string"),
        ] {
            let text = format!("{MINIMAL}[[medium]]\nphase = {phase}\ndensity = {{ type = \"constant\" }}\n");
            let e = crate::parse(&text, "s.toml".as_ref()).unwrap_err().to_string();
            assert_eq!(e, want, "{phase}");
        }
    }

    /// `interpolation` and `detail` refine the medium's density grid: its majorant
    /// rises by the noise's largest factor.
    #[test]
    fn interpolation_and_detail_refine_the_grid() {
        let m = medium_of(
            "interpolation = \"bspline\"\ndetail = { amplitude = 0.5, size = 0.1 }\n\
             density = { type = \"constant\", value = 2 }",
        )
        .unwrap();
        let Medium::Grid(g) = m else {
            panic!("a grid medium")
        };
        let DensityGrid::Refined(r) = &*g.density else {
            panic!("a refined grid")
        };
        assert_eq!(r.reconstruction(), Reconstruction::BSpline);
        assert_eq!(r.detail().map(|d| (d.amplitude, d.octaves)), Some((0.5, 4)));
        assert!((r.max_value() - 3.0).abs() < 1e-4, "{}", r.max_value());
        let plain = medium_of("density = { type = \"constant\", value = 2 }").unwrap();
        let Medium::Grid(p) = plain else {
            panic!("a grid medium")
        };
        assert!(!matches!(&*p.density, DensityGrid::Refined(_)));
        for (line, want) in [
            ("interpolation = \"cubic\"", "s.toml:5: medium[0].interpolation: unknown variant `cubic`, expected one of `trilinear`, `tricubic`, `bspline`"),
            ("detail = { amplitude = 1 }", "s.toml:5: medium[0].detail: missing field `size`"),
        ] {
            let text = format!("{MINIMAL}[[medium]]\n{line}\ndensity = {{ type = \"constant\" }}\n");
            let e = crate::parse(&text, "s.toml".as_ref()).unwrap_err().to_string();
            assert_eq!(e, want, "{line}");
        }
    }

    #[test]
    fn mistakes_name_their_key_and_line() {
        let d = "density = { type = \"constant\" }";
        for (table, want) in [
            (format!("kappa = -1\n{d}"), "s.toml:5: medium[0].kappa: -1: must be finite and >= 0"),
            (format!("albedo = 1.5\n{d}"), "s.toml:5: medium[0].albedo: [1.5, 1.5, 1.5]: each channel must lie in [0, 1]"),
            (format!("phase = {{ type = \"hg\", g = 1 }}\n{d}"), "s.toml:5: medium[0].phase.g: "),
            (format!("{d}\nblackbody_scale = 1"), "s.toml:6: medium[0].blackbody_scale: applies with a temperature_grid only"),
            (format!("{d}\ntemperature_grid = {{ type = \"constant\", value = 1000 }}\nemission = 1"), "s.toml:6: medium[0].temperature_grid: replaces emission"),
            ("density = { type = \"homogeneous\" }".into(), "s.toml:4: medium[0].bounds: density type \"homogeneous\" needs bounds"),
            ("density = { type = \"homogeneous\" }\nbounds = { min = [0, 0, 0], max = [1, 1, 1] }\nalbedo_grid = { type = \"constant\" }".into(), "s.toml:7: medium[0].albedo_grid: does not apply to an analytic medium (density type \"homogeneous\")"),
            ("kappa = 3e38\ndensity = { type = \"constant\", value = 2 }".into(), "s.toml:4: medium[0]: kappa x the density's maximum reaches inf: above 1e15"),
            (format!("{d}\nemission = 3e38"), "s.toml:6: medium[0].emission: emission x the emission grid's maximum reaches 3e38: above 1e15"),
            (format!("{d}\ntemperature_grid = {{ type = \"constant\", value = 3e38 }}"), "s.toml:6: medium[0].temperature_grid: blackbody_scale x the radiance at the temperature grid's maximum reaches inf: above 1e15"),
            ("density = { type = \"height_fog\", scale_height = -1 }\nbounds = { min = [0, 0, 0], max = [1, 1, 1] }".into(), "s.toml:5: medium[0].density: scale_height = -1: must be finite and > 0"),
            (format!("{d}\ndetail = {{ amplitude = 0, size = 0.1 }}"), "s.toml:6: medium[0].detail.amplitude: amplitude = 0: must lie in (0, 4]"),
            (format!("{d}\ndetail = {{ amplitude = 1, size = -2 }}"), "s.toml:6: medium[0].detail.size: size = -2: must be a finite length > 0"),
            (format!("{d}\ndetail = {{ amplitude = 1, size = 0.1, octaves = 12 }}"), "s.toml:6: medium[0].detail.octaves: octaves = 12: must lie in 1 to 8"),
            ("density = { type = \"homogeneous\" }\nbounds = { min = [0, 0, 0], max = [1, 1, 1] }\ninterpolation = \"bspline\"".into(), "s.toml:7: medium[0].interpolation: does not apply to an analytic medium"),
        ] {
            let e = medium_of(&table).unwrap_err();
            assert!(e.starts_with(want), "{table}:\n{e}\nshould start with\n{want}");
        }
    }
}
