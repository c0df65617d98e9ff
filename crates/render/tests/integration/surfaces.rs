//! Volumes among surfaces, against closed forms and symmetric scenes, in the two-pass
//! renderer and the path tracer: a medium's shadow on the ground, a surface's shadow
//! in the light grid, a mirror's image, a plane clipping a medium, and a glass slab.

use crate::common;

use glam::{Affine3A, Vec3};
use voltrace_core::{Bounds3, DenseGrid, PhaseFunction};
use voltrace_geometry::{GeometryBuilder, Material};
use voltrace_media::{Camera, DirectionalLight, GridMedium, Light, Medium, Projection};
use voltrace_render::{
    Film, Integrator, LightGridMethod, LightPass, PathTracer, RenderSettings, Scene, SingleScatter,
    Surfaces,
};

fn boxed(sigma: f32, albedo: f32, min: Vec3, max: Vec3) -> Medium {
    let g = DenseGrid::constant(1.0, Bounds3::new(min, max)).unwrap();
    Medium::Grid(
        GridMedium::new(
            g.into(),
            sigma,
            Vec3::splat(albedo),
            PhaseFunction::Isotropic,
            None,
        )
        .unwrap(),
    )
}

fn sun(dir: Vec3, e: f32) -> Light {
    Light::Directional(DirectionalLight {
        direction: dir.normalize(),
        irradiance: Vec3::splat(e),
        cos_half_angle: 1.0,
    })
}

/// A one-pixel orthographic camera.
fn pencil(eye: Vec3, look_at: Vec3) -> Camera {
    Camera::new(
        eye,
        look_at,
        Vec3::Z,
        Projection::Orthographic { height: 1e-4 },
        1.0,
    )
    .unwrap()
}

fn settings(size: usize, spp: usize) -> RenderSettings {
    RenderSettings {
        width: size,
        height: size,
        spp,
        step: 0.25,
        min_transmittance: 0.0,
        ..Default::default()
    }
}

fn render(scene: &Scene, integrator: &Integrator, s: &RenderSettings) -> Film {
    integrator.render(scene, s, &|_| {}).unwrap()
}

fn path(max_depth: Option<u32>) -> Integrator {
    Integrator::Path(PathTracer {
        max_depth,
        rr_depth: 1000,
        ..PathTracer::default()
    })
}

/// Mean red radiance and its standard error.
fn mean_red(f: &Film) -> (f64, f64) {
    let n = f.rgb.len() as f64;
    let mean = f.rgb.iter().map(|c| c.x as f64).sum::<f64>() / n;
    let se = f.variance.as_ref().map_or(0.0, |v| {
        v.iter().map(|c| c.x as f64).sum::<f64>().sqrt() / n
    });
    (mean, se)
}

fn surfaces(build: impl FnOnce(&mut GeometryBuilder), materials: Vec<Material>) -> Surfaces {
    let mut b = GeometryBuilder::default();
    build(&mut b);
    Surfaces {
        geometry: b.build(),
        materials,
        ..Default::default()
    }
}

const WHITE: Material = Material::Diffuse { albedo: Vec3::ONE };

#[test]
fn a_medium_shadows_the_ground_by_exp_minus_tau() {
    // A purely absorbing box (tau 1 vertically) over a white floor, the sun overhead with
    // irradiance pi: the floor's radiance is exp(-tau) under the box and 1 beside it.
    let scene = |look_at: Vec3| Scene {
        media: vec![boxed(
            2.0,
            0.0,
            Vec3::new(-0.5, -0.5, 1.0),
            Vec3::new(0.5, 0.5, 1.5),
        )],
        lights: vec![sun(Vec3::Z, std::f32::consts::PI)],
        camera: pencil(Vec3::new(look_at.x, -3.0, 0.5), look_at),
        background: Vec3::ZERO,
        surfaces: surfaces(|b| b.plane(Vec3::ZERO, Vec3::Z, 0).unwrap(), vec![WHITE]),
    };
    let under = scene(Vec3::new(0.1, 0.2, 0.0));
    let beside = scene(Vec3::new(1.5, 0.2, 0.0));
    let ss = Integrator::SingleScatter(SingleScatter);
    let want_under = (-1.0f64).exp();
    let (got, _) = mean_red(&render(&under, &ss, &settings(1, 1)));
    assert!(
        (got - want_under).abs() < 1e-3,
        "two-pass under the box: {got}, exp(-1) = {want_under}"
    );
    let (got, _) = mean_red(&render(&beside, &ss, &settings(1, 1)));
    assert!((got - 1.0).abs() < 1e-4, "two-pass beside the box: {got}");
    // The path tracer's shadow ray: ratio tracking, exact in expectation.
    let (got, se) = mean_red(&render(&under, &path(None), &settings(1, 2000)));
    assert!(
        (got - want_under).abs() < 4.0 * se + 1e-4,
        "path under the box: {got} +- {se}"
    );
    let (got, _) = mean_red(&render(&beside, &path(None), &settings(1, 64)));
    assert!((got - 1.0).abs() < 1e-4, "path beside the box: {got}");
}

#[test]
fn an_opaque_sphere_darkens_the_light_grid_in_its_shadow_only() {
    for method in [LightGridMethod::Columns, LightGridMethod::March] {
        let scene = Scene {
            media: vec![boxed(1.0, 0.9, Vec3::ZERO, Vec3::ONE)],
            lights: vec![sun(Vec3::Z, 1.0)],
            camera: common::blob_camera(),
            background: Vec3::ZERO,
            surfaces: surfaces(
                |b| b.sphere(Vec3::new(0.5, 0.5, 2.0), 0.2, 0).unwrap(),
                vec![WHITE],
            ),
        };
        let mut s = RenderSettings::default().light_grid;
        s.method = method;
        let pass = LightPass::build(&scene, &s, 0.01).unwrap();
        let grid = &pass.grids[0][0];
        let shadowed = grid.transmittance(Vec3::new(0.5, 0.5, 0.5));
        assert!(shadowed < 1e-6, "{method:?}: T = {shadowed} in the shadow");
        for p in [Vec3::new(0.1, 0.1, 0.5), Vec3::new(0.9, 0.3, 0.25)] {
            let t = grid.transmittance(p);
            let want = (-(1.0 - p.z)).exp();
            assert!(
                (t - want).abs() < 1e-3,
                "{method:?}: T = {t} at {p}, exp(-tau) = {want}"
            );
        }
    }
}

#[test]
fn a_mirror_shows_the_mirrored_scene() {
    // A mirror in the plane y = 2 (facing -y) and a camera looking at it sideways: the
    // same camera without the mirror, looking at the scene reflected through y = 2
    // (medium and light), sees the same image (the virtual image behind the mirror).
    let Medium::Grid(blob) = common::blob_medium() else {
        panic!("a grid medium")
    };
    let flip = Affine3A::from_translation(Vec3::new(0.0, 4.0, 0.0))
        * Affine3A::from_scale(Vec3::new(1.0, -1.0, 1.0));
    let mirrored_blob = GridMedium::new(
        (*blob.density).clone(),
        blob.kappa,
        blob.albedo,
        blob.phase.clone(),
        Some(flip),
    )
    .unwrap();
    let light_dir = Vec3::new(0.4, -0.5, 0.75);
    let camera = |eye: Vec3| {
        Camera::new(
            eye,
            Vec3::new(1.75, 2.0, 0.5),
            Vec3::Z,
            Projection::Perspective { fov_y: 0.25 },
            1.0,
        )
        .unwrap()
    };
    let mirror = Material::Mirror {
        reflectance: Vec3::ONE,
    };
    let with_mirror = Scene {
        media: vec![Medium::Grid(blob)],
        lights: vec![sun(light_dir, 2.0)],
        camera: camera(Vec3::new(3.0, 0.5, 0.5)),
        background: Vec3::splat(0.05),
        surfaces: surfaces(
            |b| b.plane(Vec3::new(0.0, 2.0, 0.0), -Vec3::Y, 0).unwrap(),
            vec![mirror],
        ),
    };
    let mirrored = Scene {
        media: vec![Medium::Grid(mirrored_blob)],
        lights: vec![sun(light_dir * Vec3::new(1.0, -1.0, 1.0), 2.0)],
        camera: camera(Vec3::new(3.0, 0.5, 0.5)),
        background: Vec3::splat(0.05),
        surfaces: Surfaces::default(),
    };
    let s = settings(16, 1);
    let ss = Integrator::SingleScatter(SingleScatter);
    let a = render(&with_mirror, &ss, &s);
    let b = render(&mirrored, &ss, &s);
    let (mut diff, mut total) = (0.0f64, 0.0f64);
    for y in 0..16 {
        for x in 0..16 {
            diff += (a.pixel(x, y).x - b.pixel(x, y).x).abs() as f64;
            total += b.pixel(x, y).x as f64;
        }
    }
    let covered = b.alpha.iter().filter(|&&a| a > 0.3).count();
    assert!(covered > 20, "the medium must be in view: {covered} pixels");
    assert!(
        diff / total < 5e-3,
        "mirror image differs by {:.2e} (relative)",
        diff / total
    );
    // The path tracer sees the same through the mirror, within its noise.
    let s = settings(8, 64);
    let (a, sa) = mean_red(&render(&with_mirror, &path(None), &s));
    let (b, sb) = mean_red(&render(&mirrored, &path(None), &s));
    let se = (sa * sa + sb * sb).sqrt();
    assert!((a - b).abs() < 4.0 * se, "path: {a} vs {b} +- {se}");
}

#[test]
fn a_plane_through_a_medium_clips_it() {
    // A black floor at z = 0.5 through a box [0, 1]^3, seen from above: the image is
    // that of the box cut at z = 0.5 (the half below is hidden), in both integrators.
    let black = Material::Diffuse { albedo: Vec3::ZERO };
    let camera = Camera::new(
        Vec3::new(0.5, 0.5, 3.0),
        Vec3::new(0.5, 0.5, 0.0),
        Vec3::Y,
        Projection::Orthographic { height: 0.6 },
        1.0,
    )
    .unwrap();
    let light = sun(Vec3::new(0.3, 0.2, 1.0), 2.0);
    let cut = Scene {
        media: vec![boxed(3.0, 0.9, Vec3::ZERO, Vec3::ONE)],
        lights: vec![light.clone()],
        camera,
        background: Vec3::ZERO,
        surfaces: surfaces(
            |b| b.plane(Vec3::new(0.0, 0.0, 0.5), Vec3::Z, 0).unwrap(),
            vec![black],
        ),
    };
    let clipped = Scene {
        media: vec![boxed(3.0, 0.9, Vec3::new(0.0, 0.0, 0.5), Vec3::ONE)],
        lights: vec![light],
        camera,
        background: Vec3::ZERO,
        surfaces: Surfaces::default(),
    };
    let ss = Integrator::SingleScatter(SingleScatter);
    let (a, _) = mean_red(&render(&cut, &ss, &settings(6, 1)));
    let (b, _) = mean_red(&render(&clipped, &ss, &settings(6, 1)));
    assert!(b > 0.05, "{b}");
    assert!(((a - b) / b).abs() < 2e-3, "two-pass: cut {a}, clipped {b}");
    let (a, sa) = mean_red(&render(&cut, &path(None), &settings(6, 256)));
    let (b, sb) = mean_red(&render(&clipped, &path(None), &settings(6, 256)));
    let se = (sa * sa + sb * sb).sqrt();
    assert!(
        (a - b).abs() < 4.0 * se,
        "path: cut {a}, clipped {b} +- {se}"
    );
}

#[test]
fn a_glass_slab_transmits_by_fresnel_at_both_faces() {
    // A slab of glass (n = 1.5, 0.2 thick) between the camera and a lit medium, at
    // normal incidence: each face transmits 1 - F, F = 0.04, and the light bouncing
    // between the faces adds the series sum F^2k: (1 - F)^2 / (1 - F^2) in all.
    let medium = boxed(2.0, 0.9, Vec3::ZERO, Vec3::ONE);
    let light = sun(Vec3::new(0.3, 0.3, 1.0), 2.0);
    let camera = pencil(Vec3::new(0.5, -3.0, 0.5), Vec3::new(0.5, 0.5, 0.5));
    let glass = Material::Glass {
        ior: 1.5,
        tint: Vec3::ONE,
    };
    let with_glass = Scene {
        media: vec![medium.clone()],
        lights: vec![light],
        camera,
        background: Vec3::ZERO,
        surfaces: surfaces(
            |b| {
                b.cuboid(Vec3::new(-1.0, -1.6, -1.0), Vec3::new(2.0, -1.4, 2.0), 0)
                    .unwrap()
            },
            vec![glass],
        ),
    };
    let direct = Scene {
        surfaces: Surfaces::default(),
        ..with_glass.clone()
    };
    let f = 0.04f64;
    let want = (1.0 - f) * (1.0 - f) / (1.0 - f * f);
    let ss = Integrator::SingleScatter(SingleScatter);
    let (a, _) = mean_red(&render(&with_glass, &ss, &settings(1, 1)));
    let (b, _) = mean_red(&render(&direct, &ss, &settings(1, 1)));
    assert!(
        (a / b - want).abs() < 1e-3,
        "two-pass: ratio {}, want {want}",
        a / b
    );
    let (a, sa) = mean_red(&render(&with_glass, &path(None), &settings(1, 4000)));
    let (b, sb) = mean_red(&render(&direct, &path(None), &settings(1, 4000)));
    let se = ((sa / b).powi(2) + (a * sb / (b * b)).powi(2)).sqrt();
    assert!(
        (a / b - want).abs() < 4.0 * se + 1e-3,
        "path: ratio {} +- {se}, want {want}",
        a / b
    );
}
