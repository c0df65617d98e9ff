//! Random scenes, every integrator: no pixel may be NaN, infinite or negative, alpha
//! stays in [0, 1], and a conservative medium never outshines the light it is given
//! (eye inside or outside, lights inside, extreme densities, albedo 0 and 1, grazing
//! views along box faces, empty grids).

use crate::common;

use glam::Vec3;
use rand::Rng as _;
use voltrace_core::{rng, Bounds3, DenseGrid, PhaseFunction};
use voltrace_media::{Camera, DirectionalLight, GridMedium, Light, Medium, PointLight, Projection};
use voltrace_render::{
    Integrator, P1Options, PathTracer, RenderSettings, Scene, SingleScatter, P1,
};

fn random_scene(r: &mut rng::Rng) -> Scene {
    let dims = [r.gen_range(1..10), r.gen_range(1..10), r.gen_range(1..10)];
    let lo = Vec3::new(
        r.gen_range(-1.0..0.0),
        r.gen_range(-1.0..0.0),
        r.gen_range(-1.0..0.0),
    );
    let bounds = Bounds3::new(
        lo,
        lo + Vec3::new(
            r.gen_range(0.1..2.0),
            r.gen_range(0.1..2.0),
            r.gen_range(0.1..2.0),
        ),
    );
    let empty = r.gen_bool(0.1);
    let values: Vec<f32> = (0..dims[0] * dims[1] * dims[2])
        .map(|_| {
            if empty {
                0.0
            } else {
                r.gen_range(0.0..1.0f32).powi(3)
            }
        })
        .collect();
    let grid = DenseGrid::new(dims, values, bounds).unwrap();
    let kappa = 10f32.powf(r.gen_range(-8.0..6.0));
    let albedo = match r.gen_range(0..3) {
        0 => Vec3::ZERO,
        1 => Vec3::ONE,
        _ => Vec3::new(r.gen(), r.gen(), r.gen()),
    };
    let phase = match r.gen_range(0..3) {
        0 => PhaseFunction::Isotropic,
        1 => PhaseFunction::Rayleigh,
        _ => PhaseFunction::HenyeyGreenstein {
            g: r.gen_range(-0.99..0.99),
        },
    };
    let medium = GridMedium::new(grid.into(), kappa, albedo, phase, None).unwrap();
    // The eye inside the box, outside, or on a face looking along it.
    let c = bounds.center();
    let (eye, target) = match r.gen_range(0..3) {
        0 => (
            c,
            c + Vec3::new(r.gen_range(-1.0..1.0), 1.0, r.gen_range(-1.0..1.0)),
        ),
        1 => (c + Vec3::new(0.3, -3.0, 0.2), c),
        _ => (
            Vec3::new(bounds.min.x, bounds.min.y - 1.0, c.z),
            Vec3::new(bounds.min.x, bounds.max.y, c.z),
        ),
    };
    let camera = Camera::new(
        eye,
        target,
        Vec3::Z,
        Projection::Perspective { fov_y: 1.0 },
        1.0,
    )
    .unwrap();
    let mut lights = vec![Light::Directional(DirectionalLight {
        direction: Vec3::new(
            r.gen_range(-1.0..1.0),
            r.gen_range(-1.0..1.0),
            r.gen_range(0.1..1.0),
        )
        .normalize(),
        irradiance: Vec3::splat(1.0),
        cos_half_angle: 1.0,
    })];
    if r.gen_bool(0.5) {
        // A point light inside the medium, possibly on a grid node.
        lights.push(Light::Point(PointLight {
            position: c,
            intensity: Vec3::splat(0.1),
        }));
    }
    Scene {
        media: vec![Medium::Grid(medium)],
        lights,
        camera,
        background: Vec3::splat(r.gen_range(0.0..1.0)),
        surfaces: Default::default(),
    }
}

#[test]
fn random_scenes_render_finite_non_negative_images() {
    let mut r = rng::stream(2026, &[]);
    let settings = RenderSettings {
        width: 6,
        height: 6,
        spp: 2,
        ..Default::default()
    };
    for case in 0..40 {
        let scene = random_scene(&mut r);
        for integrator in [
            Integrator::SingleScatter(SingleScatter),
            Integrator::Path(PathTracer::default()),
            Integrator::P1(
                P1::new(P1Options {
                    max_iterations: 20_000,
                    ..P1Options::default()
                })
                .unwrap(),
            ),
        ] {
            let film = match integrator.render(&scene, &settings, &|_| {}) {
                Ok(f) => f,
                // P1 may refuse a scene (e.g. albedo grid with the series): that is an
                // error message, not a bad image; nothing else may fail.
                Err(e) => panic!("case {case} {}: {e}", integrator.name()),
            };
            for (px, a) in film.rgb.iter().zip(&film.alpha) {
                assert!(
                    px.is_finite() && px.cmpge(Vec3::ZERO).all(),
                    "case {case} {}: pixel {px}",
                    integrator.name()
                );
                assert!(
                    (0.0..=1.0).contains(a),
                    "case {case} {}: alpha {a}",
                    integrator.name()
                );
            }
        }
    }
}

#[test]
fn conservative_medium_never_outshines_the_furnace() {
    // Albedo 1 under a white sky of radiance 1 and no lights: every estimate is <= 1
    // (up to Monte Carlo noise for path) and the two-pass renderer gives at most 1.
    let mut r = rng::stream(7, &[]);
    for _ in 0..10 {
        let mut scene = random_scene(&mut r);
        scene.lights.clear();
        scene.background = Vec3::ONE;
        let Medium::Grid(m) = &mut scene.media[0] else {
            panic!("a grid medium")
        };
        m.albedo = Vec3::ONE;
        let settings = RenderSettings {
            width: 4,
            height: 4,
            spp: 64,
            ..Default::default()
        };
        let ss = Integrator::SingleScatter(SingleScatter)
            .render(&scene, &settings, &|_| {})
            .unwrap();
        assert!(ss.rgb.iter().all(|c| c.max_element() <= 1.0 + 1e-5));
        let path = Integrator::Path(PathTracer::default())
            .render(&scene, &settings, &|_| {})
            .unwrap();
        let mean = path.rgb.iter().map(|c| c.x as f64).sum::<f64>() / 16.0;
        let se = path
            .variance
            .unwrap()
            .iter()
            .map(|v| v.x as f64)
            .sum::<f64>()
            .sqrt()
            / 16.0;
        assert!(mean <= 1.0 + 4.0 * se + 1e-6, "furnace mean {mean} +- {se}");
    }
}

#[test]
fn every_integrator_gives_the_same_image_at_1_2_and_8_threads() {
    let sun = Light::Directional(DirectionalLight {
        direction: Vec3::new(0.3, -0.5, 0.8).normalize(),
        irradiance: Vec3::ONE,
        cos_half_angle: 1.0,
    });
    let lamp = Light::Point(PointLight {
        position: Vec3::new(0.5, 0.5, 0.6),
        intensity: Vec3::splat(0.2),
    });
    let scene = Scene {
        media: vec![common::blob_medium()],
        lights: vec![sun, lamp],
        camera: common::blob_camera(),
        background: Vec3::splat(0.1),
        surfaces: Default::default(),
    };
    let settings = RenderSettings {
        width: 12,
        height: 10,
        spp: 4,
        seed: 9,
        ..Default::default()
    };
    for integrator in [
        Integrator::SingleScatter(SingleScatter),
        Integrator::Path(PathTracer::default()),
        Integrator::P1(P1::default()),
    ] {
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| integrator.render(&scene, &settings, &|_| {}).unwrap())
        };
        let one = run(1);
        assert!(
            one == run(2) && one == run(8),
            "{} differs across thread counts",
            integrator.name()
        );
    }
    // A different seed changes the sub-pixel jitter, so equality above is not vacuous.
    let a = Integrator::Path(PathTracer::default())
        .render(&scene, &settings, &|_| {})
        .unwrap();
    let b = Integrator::Path(PathTracer::default())
        .render(
            &scene,
            &RenderSettings {
                seed: 10,
                ..settings
            },
            &|_| {},
        )
        .unwrap();
    assert!(a != b);
}
