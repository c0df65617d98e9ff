//! The path tracer against radiative-transfer theory, with tolerances from its own
//! standard error (4 sigma: a correct estimator fails about once in 16 000 runs; the
//! seeds are fixed, so a run either always passes or always fails).

use crate::common;
use common::mean_and_se;

use glam::Vec3;
use voltrace_core::{Bounds3, DenseGrid, PhaseFunction};
use voltrace_media::{Camera, DirectionalLight, GridMedium, Light, Medium, Projection};
use voltrace_render::reference::HFunction;
use voltrace_render::{Integrator, PathTracer, RenderSettings, Scene, SingleScatter};

fn path(max_depth: Option<u32>) -> Integrator {
    Integrator::Path(PathTracer {
        max_depth,
        rr_depth: 5,
        ..PathTracer::default()
    })
}

fn sun(mu0: f32) -> Light {
    Light::Directional(DirectionalLight {
        direction: Vec3::new((1.0 - mu0 * mu0).sqrt(), 0.0, mu0),
        irradiance: Vec3::ONE,
        cos_half_angle: 1.0,
    })
}

fn slab(depth: f32, albedo: f32) -> Medium {
    let g = DenseGrid::constant(
        1.0,
        Bounds3::new(Vec3::new(-60.0, -60.0, -depth), Vec3::new(60.0, 60.0, 0.0)),
    )
    .unwrap();
    Medium::Grid(
        GridMedium::new(
            g.into(),
            1.0,
            Vec3::splat(albedo),
            PhaseFunction::Isotropic,
            None,
        )
        .unwrap(),
    )
}

/// An orthographic view down onto the slab's top at view cosine `mu`.
fn looking_down(mu: f32) -> Camera {
    let d = Vec3::new(0.0, (1.0 - mu * mu).sqrt(), -mu);
    Camera::new(
        Vec3::new(0.0, 0.0, 0.0) - d * 2.0,
        Vec3::ZERO,
        Vec3::Y,
        Projection::Orthographic { height: 0.5 },
        1.0,
    )
    .unwrap()
}

#[test]
fn thick_slab_reflection_matches_chandrasekhar() {
    // L / E = (w / 4 pi) mu0 / (mu + mu0) H(mu) H(mu0) for a semi-infinite isotropic medium.
    let (w, mu, mu0) = (0.9f32, 0.8f32, 0.6f32);
    let scene = Scene {
        media: vec![slab(60.0, w)],
        lights: vec![sun(mu0)],
        camera: looking_down(mu),
        background: Vec3::ZERO,
        surfaces: Default::default(),
    };
    let settings = RenderSettings {
        width: 8,
        height: 8,
        spp: 1024,
        seed: 3,
        ..Default::default()
    };
    let film = path(None).render(&scene, &settings, &|_| {}).unwrap();
    let (got, se) = mean_and_se(&film);
    let want = HFunction::new(w as f64).reflected_radiance(mu as f64, mu0 as f64);
    eprintln!("thick slab: path {got:.5} +- {se:.5}, Chandrasekhar {want:.5}");
    assert!(
        (got - want).abs() < 4.0 * se,
        "path {got} +- {se}, Chandrasekhar {want}"
    );
    assert!(se < 0.01 * want, "the test resolves 1%: se {se}");
}

#[test]
fn white_furnace_albedo_one_conserves_energy() {
    // A conservative medium under a uniform white sky is invisible: every pixel = 1.
    let scene = Scene {
        media: vec![slab(3.0, 1.0)],
        lights: vec![Light::Sky(voltrace_media::UniformSky::new(Vec3::ONE, None))],
        camera: looking_down(0.7),
        background: Vec3::ZERO,
        surfaces: Default::default(),
    };
    let settings = RenderSettings {
        width: 8,
        height: 8,
        spp: 256,
        seed: 4,
        ..Default::default()
    };
    let film = path(None).render(&scene, &settings, &|_| {}).unwrap();
    let (got, se) = mean_and_se(&film);
    assert!(
        (got - 1.0).abs() < 4.0 * se.max(1e-6),
        "furnace {got} +- {se}"
    );
}

fn blob_scene() -> Scene {
    let lamp = Light::Point(voltrace_media::PointLight {
        position: Vec3::new(0.9, 0.2, 0.8),
        intensity: Vec3::splat(0.3),
    });
    Scene {
        media: vec![common::blob_medium()],
        lights: vec![sun(0.7), lamp],
        camera: common::blob_camera(),
        background: Vec3::ZERO,
        surfaces: Default::default(),
    }
}

#[test]
fn one_bounce_equals_the_two_pass_renderer() {
    let scene = blob_scene();
    let settings = RenderSettings {
        width: 12,
        height: 12,
        spp: 1024,
        seed: 5,
        ..Default::default()
    };
    let mc = path(Some(1)).render(&scene, &settings, &|_| {}).unwrap();
    let two_pass = Integrator::SingleScatter(SingleScatter)
        .render(
            &scene,
            &RenderSettings {
                spp: 64,
                step: 0.25,
                min_transmittance: 0.0,
                ..settings
            },
            &|_| {},
        )
        .unwrap();
    let (got, se) = mean_and_se(&mc);
    let want = two_pass.rgb.iter().map(|c| c.x as f64).sum::<f64>() / two_pass.rgb.len() as f64;
    // 4 standard errors, plus the two-pass method's own discretisation error (below 1e-3
    // relative at this step: see analytic.rs).
    eprintln!("one bounce: path {got:.5} +- {se:.5}, two-pass {want:.5}");
    assert!(
        (got - want).abs() < 4.0 * se + 1e-3 * want,
        "path (1 bounce) {got} +- {se}, two-pass {want}"
    );
    // All orders add light.
    let all = path(None).render(&scene, &settings, &|_| {}).unwrap();
    assert!(mean_and_se(&all).0 > got + 4.0 * se);
}

#[test]
fn per_voxel_albedo_is_used_by_every_integrator() {
    // Albedo 1 times a grid of 0.5 renders exactly like albedo 0.5.
    let base = blob_scene();
    let Medium::Grid(m) = &base.media[0] else {
        panic!("a grid medium")
    };
    let half = DenseGrid::constant(0.5, m.density.bounds()).unwrap();
    let mut one = m.clone();
    one.albedo = Vec3::ONE;
    let gridded = one.clone().with_albedo_grid(half.into()).unwrap();
    let mut plain = m.clone();
    plain.albedo = Vec3::splat(0.5);
    let with = |m: &GridMedium| Scene {
        media: vec![Medium::Grid(m.clone())],
        ..base.clone()
    };
    let settings = RenderSettings {
        width: 8,
        height: 8,
        spp: 4,
        ..Default::default()
    };
    // P1 does not delta-scale a medium with an albedo grid (docs/THEORY.md §5.9): both
    // are rendered unscaled here.
    let p1 = voltrace_render::P1::new(voltrace_render::P1Options {
        delta_scaling: false,
        ..Default::default()
    })
    .unwrap();
    for integrator in [
        path(None),
        Integrator::SingleScatter(SingleScatter),
        Integrator::P1(p1),
    ] {
        let a = integrator
            .render(&with(&gridded), &settings, &|_| {})
            .unwrap();
        let b = integrator
            .render(&with(&plain), &settings, &|_| {})
            .unwrap();
        assert!(a == b, "{}", integrator.name());
    }
    // A grid that is 0 on one side darkens only that side.
    let split = DenseGrid::from_fn([8, 1, 1], m.density.bounds(), |p| {
        if p.x < 0.5 {
            0.0
        } else {
            1.0
        }
    })
    .unwrap();
    let lit = with(&one.clone().with_albedo_grid(split.into()).unwrap());
    let f = Integrator::SingleScatter(SingleScatter)
        .render(
            &lit,
            &RenderSettings {
                width: 16,
                height: 16,
                spp: 1,
                ..Default::default()
            },
            &|_| {},
        )
        .unwrap();
    let (left, right) = (f.pixel(3, 8).x, f.pixel(12, 8).x);
    assert!(left < 0.2 * right, "left {left} right {right}");
}
