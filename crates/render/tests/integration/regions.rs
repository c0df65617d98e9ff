//! Media that fill a region of their box (voltrace_media::Region): a ball of absorber
//! before a uniform sky against exp(-sigma chord) per pixel, nested media and a hole
//! under a white furnace, and the fast integrators' refusal. Path tolerances are 4.5
//! standard errors from the film's own variance (fixed seeds).

use glam::Vec3;
use voltrace_core::{Bounds3, DenseGrid, PhaseFunction};
use voltrace_media::{
    AnalyticMedium, Camera, GridMedium, Light, Medium, Profile, Projection, Region, Solid,
    UniformSky,
};
use voltrace_render::{Integrator, PathTracer, RenderError, RenderSettings, Scene, SingleScatter};

/// An orthographic camera looking down the z axis at the origin, 2.4 across.
fn looking_down() -> Camera {
    Camera::new(
        Vec3::new(0.0, 0.0, 3.0),
        Vec3::ZERO,
        Vec3::Y,
        Projection::Orthographic { height: 2.4 },
        1.0,
    )
    .unwrap()
}

fn scene(media: Vec<Medium>, sky: f32) -> Scene {
    Scene {
        media,
        lights: vec![Light::Sky(UniformSky::new(Vec3::splat(sky), None))],
        camera: looking_down(),
        background: Vec3::ZERO,
        surfaces: Default::default(),
    }
}

fn path() -> Integrator {
    Integrator::Path(PathTracer::default())
}

fn settings(size: usize, spp: usize) -> RenderSettings {
    RenderSettings {
        width: size,
        height: size,
        spp,
        seed: 11,
        ..Default::default()
    }
}

fn ball(r: f32) -> Solid {
    Solid::sphere(Vec3::ZERO, r).unwrap()
}

/// A constant grid of sigma_t `sigma` and albedo `albedo` over [-1.5, 1.5]^3.
fn grid_box(sigma: f32, albedo: f32) -> GridMedium {
    let cube = Bounds3::new(Vec3::splat(-1.5), Vec3::splat(1.5));
    let g = DenseGrid::constant(1.0, cube).unwrap();
    GridMedium::new(
        g.into(),
        sigma,
        Vec3::splat(albedo),
        PhaseFunction::Isotropic,
        None,
    )
    .unwrap()
}

#[test]
fn an_absorbing_ball_passes_exp_minus_sigma_chord_per_pixel() {
    // Pixel (i, j) sees the sky through the chord 2 sqrt(1 - x^2 - y^2) of the unit
    // ball: its value is the pixel's mean of L exp(-sigma chord), here by 32 x 32
    // points a pixel. Grid and analytic media alike.
    let (size, sigma, l) = (12usize, 1.5f32, 0.8f64);
    let grid = grid_box(sigma, 0.0)
        .with_region(Region::new(Some(ball(1.0)), vec![]))
        .unwrap();
    let analytic = AnalyticMedium::new(
        Bounds3::new(Vec3::splat(-1.0), Vec3::splat(1.0)),
        sigma,
        Profile::Constant,
        Vec3::ZERO,
        PhaseFunction::Isotropic,
    )
    .unwrap()
    .with_region(Region::new(Some(ball(1.0)), vec![]));
    let pixel = 2.4 / size as f64;
    let expected = |i: usize, j: usize| {
        let n = 32;
        let mut sum = 0.0;
        for a in 0..n {
            for b in 0..n {
                let x = -1.2 + (i as f64 + (a as f64 + 0.5) / n as f64) * pixel;
                let y = -1.2 + (j as f64 + (b as f64 + 0.5) / n as f64) * pixel;
                let chord = 2.0 * (1.0 - x * x - y * y).max(0.0).sqrt();
                sum += l * (-(sigma as f64) * chord).exp();
            }
        }
        sum / (n * n) as f64
    };
    for medium in [Medium::Grid(grid), Medium::Analytic(analytic)] {
        let film = path()
            .render(
                &scene(vec![medium], l as f32),
                &settings(size, 256),
                &|_| {},
            )
            .unwrap();
        let var = film.variance.as_ref().unwrap();
        // The image is symmetric about both axes: the expectation's orientation does
        // not matter, only that pixel (i, j) is its own mirror's.
        let (mut worst, mut total, mut want_total) = (0.0f64, 0.0, 0.0);
        for j in 0..size {
            for i in 0..size {
                let got = film.rgb[j * size + i].x as f64;
                let want = expected(i, j);
                let se = (var[j * size + i].x as f64).sqrt().max(1e-6);
                worst = worst.max((got - want).abs() / se);
                total += got;
                want_total += want;
            }
        }
        println!("ball: worst pixel {worst:.2} standard errors, mean {total} vs {want_total}");
        assert!(
            worst < 4.5,
            "a pixel differs from exp(-sigma chord) by {worst:.2} se"
        );
        // The corners see the sky unattenuated, the centre through a chord of 2.
        assert!((film.rgb[0].x as f64 - l).abs() < 1e-6);
        assert!(film.rgb[(size / 2) * size + size / 2].x < 0.1);
    }
}

#[test]
fn nested_conservative_media_and_a_hole_stay_invisible_in_the_furnace() {
    // Albedo 1 everywhere under a uniform sky: radiance L in every pixel, whatever
    // the media's shapes, provided a path's extinction and its majorant agree.
    // Outer: a ball of radius 1.3 with a hole of radius 0.6; in the hole, a denser
    // ball of radius 0.6 (nested); and grid fog around the outer ball, its hole.
    let l = 0.5f32;
    let outer = grid_box(3.0, 1.0)
        .with_region(Region::new(Some(ball(1.3)), vec![ball(0.6)]))
        .unwrap();
    let inner = AnalyticMedium::new(
        Bounds3::new(Vec3::splat(-0.6), Vec3::splat(0.6)),
        12.0,
        Profile::Constant,
        Vec3::ONE,
        PhaseFunction::HenyeyGreenstein { g: 0.6 },
    )
    .unwrap()
    .with_region(Region::new(Some(ball(0.6)), vec![]));
    let fog = grid_box(0.7, 1.0)
        .with_region(Region::new(None, vec![ball(1.3)]))
        .unwrap();
    let media = vec![
        Medium::Grid(outer),
        Medium::Analytic(inner),
        Medium::Grid(fog),
    ];
    let film = path()
        .render(&scene(media, l), &settings(10, 128), &|_| {})
        .unwrap();
    let var = film.variance.as_ref().unwrap();
    for (c, v) in film.rgb.iter().zip(var) {
        assert!(
            (c.x - l).abs() < 4.5 * v.x.sqrt() + 1e-4,
            "pixel {c} +- {v}: not the furnace's {l}"
        );
    }
}

#[test]
fn the_fast_integrators_refuse_a_medium_in_a_shape() {
    let m = grid_box(1.0, 0.9)
        .with_region(Region::new(Some(ball(1.0)), vec![]))
        .unwrap();
    let s = scene(vec![Medium::Grid(m)], 1.0);
    let e = Integrator::SingleScatter(SingleScatter)
        .render(&s, &settings(4, 1), &|_| {})
        .unwrap_err();
    assert!(
        matches!(
            e,
            RenderError::Settings {
                key: "render.integrator",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("medium[0]"), "{e}");
}
