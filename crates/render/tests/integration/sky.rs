//! Skies and environment maps in every integrator (docs/THEORY.md §11): white
//! furnaces, exp(-tau) through an absorber, single scattering of a slab under a
//! uniform sky against its closed form, and an environment map of one bright texel
//! against the directional light of the same irradiance. Path tolerances are 4
//! standard errors from the film's own variance (fixed seeds: a run always passes or
//! always fails); the two-pass and P1 tolerances are the quadrature errors measured
//! (docs/ACCURACY.md, "Sky and area lights").

use crate::common::{blob_camera, blob_medium_with};
use glam::{Quat, Vec3};
use std::f64::consts::PI;
use std::sync::Arc;
use voltrace_core::{Bounds3, DenseGrid, PhaseFunction};
use voltrace_media::{
    Camera, DirectionalLight, Envmap, GridMedium, Light, Medium, Projection, UniformSky,
};
use voltrace_render::{
    Film, Integrator, LightGridMethod, LightGridSettings, PathTracer, RenderSettings, Scene,
    SingleScatter, P1,
};

fn sky(l: f32) -> Light {
    Light::Sky(UniformSky::new(Vec3::splat(l), None))
}

fn scene(media: Vec<Medium>, lights: Vec<Light>, camera: Camera) -> Scene {
    Scene {
        media,
        lights,
        camera,
        background: Vec3::ZERO,
        surfaces: Default::default(),
    }
}

fn blob_settings(size: usize, spp: usize, sky_directions: usize) -> RenderSettings {
    RenderSettings {
        light_grid: LightGridSettings {
            sky_directions,
            ..LightGridSettings::default()
        },
        ..RenderSettings {
            width: size,
            height: size,
            spp,
            seed: 3,
            ..RenderSettings::default()
        }
    }
}

fn settings(size: usize, spp: usize, sky_directions: usize) -> RenderSettings {
    RenderSettings {
        // A homogeneous slab's optical depth is linear: a coarse light grid, each node
        // marching to the light, is exact.
        light_grid: LightGridSettings {
            sky_directions,
            method: LightGridMethod::March,
            resolution: Some([16, 16, 4]),
            ..LightGridSettings::default()
        },
        width: size,
        height: size,
        spp,
        seed: 3,
        ..RenderSettings::default()
    }
}

fn render(i: &Integrator, scene: &Scene, s: &RenderSettings) -> Film {
    i.render(scene, s, &|_| {}).unwrap()
}

fn path(max_depth: Option<u32>) -> Integrator {
    Integrator::Path(PathTracer {
        max_depth,
        ..PathTracer::default()
    })
}

/// Image mean of channel 0 and its standard error (from the per-pixel variances).
fn mean_se(f: &Film) -> (f64, f64) {
    let n = f.rgb.len() as f64;
    let mean = f.rgb.iter().map(|c| c.x as f64).sum::<f64>() / n;
    let var: f64 = f
        .variance
        .as_ref()
        .map_or(0.0, |v| v.iter().map(|c| c.x as f64).sum::<f64>());
    (mean, (var / (n * n)).sqrt())
}

/// A homogeneous slab [-w, w]^2 x [-depth, 0] of extinction 1.
fn slab(depth: f32, albedo: f32, phase: PhaseFunction) -> Medium {
    let g = DenseGrid::constant(
        1.0,
        Bounds3::new(Vec3::new(-40.0, -40.0, -depth), Vec3::new(40.0, 40.0, 0.0)),
    )
    .unwrap();
    Medium::Grid(GridMedium::new(g.into(), 1.0, Vec3::splat(albedo), phase, None).unwrap())
}

/// An orthographic camera looking straight down at the slab's top.
fn looking_down() -> Camera {
    Camera::new(
        Vec3::new(0.0, 0.0, 2.0),
        Vec3::ZERO,
        Vec3::Y,
        Projection::Orthographic { height: 0.5 },
        1.0,
    )
    .unwrap()
}

#[test]
fn white_furnace_renders_the_sky_in_every_pixel() {
    // Albedo 1 under a uniform sky of radiance L: radiance L everywhere, whatever the
    // density and the phase function.
    for phase in [
        PhaseFunction::Isotropic,
        PhaseFunction::HenyeyGreenstein { g: 0.8 },
    ] {
        let Medium::Grid(mut m) = blob_medium_with(phase.clone()) else {
            unreachable!()
        };
        m.albedo = Vec3::ONE;
        let s = scene(vec![Medium::Grid(m)], vec![sky(0.5)], blob_camera());
        let film = render(&path(None), &s, &blob_settings(16, 64, 8));
        let (mean, se) = mean_se(&film);
        assert!((mean - 0.5).abs() < 4.0 * se, "{phase:?}: {mean} +- {se}");
        let var = film.variance.as_ref().unwrap();
        for (c, v) in film.rgb.iter().zip(var) {
            assert!(
                (c.x - 0.5).abs() < 5.0 * v.x.sqrt() + 1e-4,
                "{phase:?}: pixel {c} +- {v}"
            );
        }
        let p1 = render(&Integrator::P1(P1::default()), &s, &blob_settings(16, 1, 8));
        let worst = p1
            .rgb
            .iter()
            .map(|c| (c.x - 0.5).abs() / 0.5)
            .fold(0.0f32, f32::max);
        println!(
            "{phase:?}: path {mean:.5} +- {se:.5}, p1 worst pixel {:.2}%",
            100.0 * worst
        );
        // P1 takes a uniform sky as ambient light (docs/THEORY.md §11.2): exact here
        // but for f32 rounding (as 8 directional lights it was 3.3% and 7.2% off).
        assert!(worst < 0.01, "{phase:?}: p1 off the furnace by {worst}");
    }
}

#[test]
fn p1_under_a_uniform_sky_loses_what_an_absorbing_medium_absorbs() {
    // Albedo 0.8 under a uniform sky: the medium is darker than the sky by the light
    // it absorbs, which P1 carries as the deficit field of a medium emitting the sky's
    // radiance (p1/ambient.rs). Without the deficit the blob would render the sky.
    let Medium::Grid(mut m) = blob_medium_with(PhaseFunction::HenyeyGreenstein { g: 0.6 }) else {
        unreachable!()
    };
    m.albedo = Vec3::splat(0.8);
    let s = scene(vec![Medium::Grid(m)], vec![sky(0.5)], blob_camera());
    let reference = render(&path(None), &s, &blob_settings(16, 256, 8));
    let p1 = render(&Integrator::P1(P1::default()), &s, &blob_settings(16, 1, 8));
    // Over the pixels the blob covers well (alpha > 0.5): the mean darkening below the
    // sky, 0.5 - L, in path (with its standard error) and P1.
    let (mut sum_path, mut sum_p1, mut var, mut n) = (0.0f64, 0.0f64, 0.0f64, 0usize);
    let variance = reference.variance.as_ref().unwrap();
    for (((c, v), a), q) in reference
        .rgb
        .iter()
        .zip(variance)
        .zip(&reference.alpha)
        .zip(&p1.rgb)
    {
        if *a > 0.5 {
            sum_path += 0.5 - c.x as f64;
            sum_p1 += 0.5 - q.x as f64;
            var += v.x as f64;
            n += 1;
        }
    }
    let (dark_path, dark_p1) = (sum_path / n as f64, sum_p1 / n as f64);
    let se = var.sqrt() / n as f64;
    println!("darkening: path {dark_path:.5} +- {se:.5}, p1 {dark_p1:.5} ({n} pixels)");
    assert!(
        n > 30 && dark_path > 20.0 * se,
        "{n} pixels, {dark_path} +- {se}"
    );
    // Measured 0.5%; the tolerance allows P1's error of the multiply scattered light
    // (3 to 5% on block means, docs/ACCURACY.md) plus 4 standard errors of path.
    assert!(
        (dark_p1 - dark_path).abs() < 0.05 * dark_path + 4.0 * se,
        "darkening: p1 {dark_p1} vs path {dark_path} +- {se}"
    );
}

#[test]
fn an_absorber_under_the_sky_shows_the_sky_times_exp_minus_tau() {
    let tau = 1.5f32;
    let s = scene(
        vec![slab(tau, 0.0, PhaseFunction::Isotropic)],
        vec![sky(0.7)],
        looking_down(),
    );
    let want = 0.7 * (-tau as f64).exp();
    for i in [
        Integrator::SingleScatter(SingleScatter),
        Integrator::P1(P1::default()),
    ] {
        let f = render(&i, &s, &settings(4, 1, 8));
        for c in &f.rgb {
            assert!(
                ((c.x as f64 - want) / want).abs() < 1e-3,
                "{}: {c} vs {want}",
                i.name()
            );
        }
    }
    let (mean, se) = mean_se(&render(&path(None), &s, &settings(8, 256, 8)));
    assert!(
        (mean - want).abs() < 4.0 * se,
        "path {mean} +- {se} vs {want}"
    );
}

/// Radiance scattered once toward the zenith by an isotropic slab of optical depth
/// `tau` and albedo `w` under a uniform sky L over the whole sphere (plane-parallel):
/// (w L / 4 pi) int_0^tau e^-t 2 pi int_0^1 (e^(-t / mu) + e^(-(tau - t) / mu)) dmu dt.
fn slab_single_scattering(tau: f64, w: f64, l: f64) -> f64 {
    let n = 2000;
    let mut sum = 0.0;
    for i in 0..n {
        let t = (i as f64 + 0.5) / n as f64 * tau;
        let mut inner = 0.0;
        for j in 0..n {
            let mu = (j as f64 + 0.5) / n as f64;
            inner += (-t / mu).exp() + (-(tau - t) / mu).exp();
        }
        sum += (-t).exp() * 2.0 * PI * inner / n as f64;
    }
    w * l / (4.0 * PI) * sum * tau / n as f64
}

#[test]
fn single_scattering_of_a_slab_under_the_sky_matches_its_closed_form() {
    let (tau, w, l) = (1.0f32, 0.8f32, 1.0f32);
    let want = slab_single_scattering(tau as f64, w as f64, l as f64);
    let s = scene(
        vec![slab(tau, w, PhaseFunction::Isotropic)],
        vec![sky(l)],
        looking_down(),
    );
    // The sky seen through the slab adds l e^-tau.
    let want = want + (l as f64) * (-tau as f64).exp();
    let (mean, se) = mean_se(&render(&path(Some(1)), &s, &settings(8, 512, 8)));
    assert!(
        (mean - want).abs() < 4.0 * se,
        "path {mean} +- {se} vs {want}"
    );
    // The two-pass method's K directions, a midpoint rule of the sphere: +0.21% at 8
    // and +0.04% at 64, measured.
    for (k, tolerance) in [(8, 0.01), (64, 0.002)] {
        let f = render(
            &Integrator::SingleScatter(SingleScatter),
            &s,
            &settings(4, 1, k),
        );
        let got = f.rgb.iter().map(|c| c.x as f64).sum::<f64>() / f.rgb.len() as f64;
        let err = (got - want) / want;
        println!(
            "single_scatter, {k} sky directions: {got:.5} vs {want:.5} ({:+.2}%)",
            100.0 * err
        );
        assert!(err.abs() < tolerance, "{k} directions: {got} vs {want}");
    }
}

#[test]
fn an_envmap_of_one_bright_texel_equals_the_directional_light() {
    let (w, h) = (512, 256);
    let (tx, ty) = (300usize, 70usize);
    let mut rgb = vec![0.0f32; w * h * 3];
    let radiance = 2000.0f32;
    rgb[(ty * w + tx) * 3..][..3].copy_from_slice(&[radiance; 3]);
    let map = Envmap::new(w, h, &rgb, 1.0, Quat::from_rotation_arc(Vec3::Y, Vec3::Z)).unwrap();
    let (dir, _) = map.direction([(tx as f32 + 0.5) / w as f32, (ty as f32 + 0.5) / h as f32]);
    let theta = |j: usize| std::f32::consts::PI * j as f32 / h as f32;
    let omega = 2.0 * std::f32::consts::PI / w as f32 * (theta(ty).cos() - theta(ty + 1).cos());
    let sun = Light::Directional(DirectionalLight {
        direction: dir,
        irradiance: Vec3::splat(radiance * omega),
        cos_half_angle: 1.0,
    });
    let env = scene(
        vec![blob_medium_with(PhaseFunction::HenyeyGreenstein { g: 0.4 })],
        vec![Light::Envmap(Arc::new(map))],
        blob_camera(),
    );
    let directional = Scene {
        lights: vec![sun],
        ..env.clone()
    };
    let s = blob_settings(16, 64, 8);
    let (a, se_a) = mean_se(&render(&path(None), &env, &s));
    let (b, se_b) = mean_se(&render(&path(None), &directional, &s));
    let se = (se_a * se_a + se_b * se_b).sqrt();
    assert!(
        (a - b).abs() < 4.0 * se,
        "path: envmap {a} vs sun {b} +- {se}"
    );
    let two_pass = Integrator::SingleScatter(SingleScatter);
    let (a, _) = mean_se(&render(&two_pass, &env, &blob_settings(16, 1, 8)));
    let (b, _) = mean_se(&render(&two_pass, &directional, &blob_settings(16, 1, 8)));
    // The texel's 0.7 degrees against a delta direction.
    assert!(
        ((a - b) / b).abs() < 5e-3,
        "two-pass: envmap {a} vs sun {b}"
    );
}
