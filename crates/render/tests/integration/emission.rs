//! Emission (paper §2, j_e = sigma_a Le) in every integrator against closed forms.

use glam::Vec3;
use voltrace_core::{Bounds3, DenseGrid, PhaseFunction};
use voltrace_media::{Camera, GridMedium, Medium, Projection};
use voltrace_render::{Film, Integrator, PathTracer, RenderSettings, Scene, SingleScatter, P1};

/// A slab of optical thickness `tau` (z in [-1, 0]) with albedo `w` and emission `le`,
/// seen from above at view cosine `mu`; no lights, black background.
fn slab(tau: f32, w: f32, le: Vec3, mu: f32) -> Scene {
    let g = DenseGrid::constant(
        1.0,
        Bounds3::new(Vec3::new(-20.0, -20.0, -1.0), Vec3::new(20.0, 20.0, 0.0)),
    )
    .unwrap();
    let m = GridMedium::new(
        g.into(),
        tau,
        Vec3::splat(w),
        PhaseFunction::Isotropic,
        None,
    )
    .unwrap()
    .with_emission(le, None)
    .unwrap();
    let d = Vec3::new(0.0, (1.0 - mu * mu).sqrt(), -mu);
    let camera = Camera::new(
        -d * 2.0,
        Vec3::ZERO,
        Vec3::Y,
        Projection::Orthographic { height: 0.2 },
        1.0,
    )
    .unwrap();
    Scene {
        media: vec![Medium::Grid(m)],
        lights: vec![],
        camera,
        background: Vec3::ZERO,
        surfaces: Default::default(),
    }
}

fn mean(f: &Film) -> Vec3 {
    f.rgb.iter().copied().sum::<Vec3>() / f.rgb.len() as f32
}

#[test]
fn pure_emitter_absorber_slab_gives_le_times_one_minus_exp_tau_in_every_integrator() {
    let (tau, mu) = (1.5f32, 0.8f32);
    let le = Vec3::new(2.0, 1.0, 0.5);
    let scene = slab(tau, 0.0, le, mu);
    let want = le * (1.0 - (-tau / mu).exp());
    let settings = RenderSettings {
        width: 4,
        height: 4,
        spp: 1,
        ..Default::default()
    };
    for integrator in [
        Integrator::SingleScatter(SingleScatter),
        Integrator::P1(P1::default()),
    ] {
        let got = mean(&integrator.render(&scene, &settings, &|_| {}).unwrap());
        assert!(
            ((got - want) / want).abs().max_element() < 1e-3,
            "{}: {got} vs {want}",
            integrator.name()
        );
    }
    let film = Integrator::Path(PathTracer::default())
        .render(
            &scene,
            &RenderSettings {
                spp: 4096,
                ..settings
            },
            &|_| {},
        )
        .unwrap();
    let got = mean(&film);
    let se = film
        .variance
        .unwrap()
        .iter()
        .copied()
        .sum::<Vec3>()
        .powf(0.5)
        / 16.0;
    assert!(
        ((got - want).abs() - 4.0 * se).max_element() < 0.0,
        "path: {got} +- {se} vs {want}"
    );
}

#[test]
fn a_scattering_emitter_glows_more_with_multiple_scattering() {
    // Albedo 0.5: single scattering sees only the direct emission (no lights), while
    // path and p1 also see emitted light scattered toward the eye.
    let scene = slab(3.0, 0.5, Vec3::ONE, 0.8);
    let settings = RenderSettings {
        width: 4,
        height: 4,
        spp: 1,
        ..Default::default()
    };
    let ss = mean(
        &Integrator::SingleScatter(SingleScatter)
            .render(&scene, &settings, &|_| {})
            .unwrap(),
    )
    .x;
    let p1 = mean(
        &Integrator::P1(P1::default())
            .render(&scene, &settings, &|_| {})
            .unwrap(),
    )
    .x;
    let path_film = Integrator::Path(PathTracer::default())
        .render(
            &scene,
            &RenderSettings {
                spp: 2048,
                ..settings
            },
            &|_| {},
        )
        .unwrap();
    let path = mean(&path_film).x;
    // Direct emission alone: (1 - w) Le (1 - exp(-tau / mu)).
    let direct = 0.5 * (1.0 - (-3.0f32 / 0.8).exp());
    assert!(
        (ss - direct).abs() < 1e-3 * direct,
        "single scatter {ss} vs {direct}"
    );
    assert!(
        path > 1.2 * direct && p1 > 1.2 * direct,
        "path {path}, p1 {p1}, direct {direct}"
    );
    eprintln!("emitting slab: single {ss:.4}, p1 {p1:.4}, path {path:.4}");
    // P1 tracks the reference here within its approximation error.
    assert!(((p1 - path) / path).abs() < 0.1, "p1 {p1} vs path {path}");
}

#[test]
fn blackbody_slab_glows_with_plancks_colour() {
    let (tau, mu, t, scale) = (2.0f32, 0.8f32, 2000.0f32, 1e-3f32);
    let mut scene = slab(tau, 0.0, Vec3::ZERO, mu);
    let Medium::Grid(m) = &mut scene.media[0] else {
        panic!("a grid medium")
    };
    let temperature = DenseGrid::constant(t, m.density.bounds()).unwrap();
    *m = m
        .clone()
        .with_temperature(temperature.into(), scale)
        .unwrap();
    let want =
        scale * voltrace_core::blackbody::blackbody_rgb(t as f64) * (1.0 - (-tau / mu).exp());
    let settings = RenderSettings {
        width: 4,
        height: 4,
        spp: 1,
        ..Default::default()
    };
    let got = mean(
        &Integrator::SingleScatter(SingleScatter)
            .render(&scene, &settings, &|_| {})
            .unwrap(),
    );
    assert!(
        ((got - want).abs() - 1e-3 * want.max_element()).max_element() < 0.0,
        "{got} vs {want}"
    );
    assert!(got.x > got.y && got.y > got.z, "2000 K glows orange: {got}");
}
