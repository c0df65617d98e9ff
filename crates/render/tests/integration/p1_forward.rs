//! P1 and path on forward-scattering media (docs/THEORY.md §5.9, docs/ACCURACY.md
//! "Forward-scattering slabs"): Henyey-Greenstein g = 0.85 slabs against the
//! adding-doubling solution of the plane-parallel problem, and the colour of the
//! multiply scattered light.

use glam::Vec3;
use voltrace_core::{Bounds3, DenseGrid, PhaseFunction};
use voltrace_media::{Camera, DirectionalLight, GridMedium, Light, Medium, Projection};
use voltrace_render::reference::Slab;
use voltrace_render::{
    Film, Integrator, LightGridSettings, P1Options, PathTracer, RenderSettings, Scene,
    SingleScatter, P1,
};

/// cos theta of the sun: 30 degrees from the zenith.
const MU0: f32 = 0.866_025_4;

/// Which face of the slab the camera looks at, straight on (mu = 1).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Face {
    /// From above: the reflected radiance.
    Top,
    /// From below: the transmitted (diffuse) radiance.
    Bottom,
}

/// A homogeneous slab of optical depth `tau` (sigma_t = 1, z from -tau to 0), wide
/// enough to be infinite at its centre, lit by a sun of irradiance 1 at MU0 and seen
/// along the normal by an orthographic camera.
fn slab(tau: f32, albedo: f32, phase: PhaseFunction, face: Face, sun: Vec3) -> Scene {
    let half = if tau < 2.0 { 30.0 } else { 60.0 };
    let g = DenseGrid::constant(
        1.0,
        Bounds3::new(Vec3::new(-half, -half, -tau), Vec3::new(half, half, 0.0)),
    )
    .unwrap();
    let m = GridMedium::new(g.into(), 1.0, Vec3::splat(albedo), phase, None).unwrap();
    let (eye, look) = match face {
        Face::Top => (Vec3::new(0.0, 0.0, 2.0), Vec3::ZERO),
        Face::Bottom => (Vec3::new(0.0, 0.0, -tau - 2.0), Vec3::new(0.0, 0.0, 100.0)),
    };
    let camera = Camera::new(
        eye,
        look,
        Vec3::Y,
        Projection::Orthographic { height: 0.5 },
        1.0,
    )
    .unwrap();
    Scene {
        media: vec![Medium::Grid(m)],
        lights: vec![Light::Directional(DirectionalLight {
            direction: Vec3::new((1.0 - MU0 * MU0).sqrt(), 0.0, MU0),
            irradiance: sun,
            cos_half_angle: 1.0,
        })],
        camera,
        background: Vec3::ZERO,
        surfaces: Default::default(),
    }
}

fn settings(tau: f32, pixels: usize, spp: usize) -> RenderSettings {
    RenderSettings {
        width: pixels,
        height: pixels,
        spp,
        light_grid: LightGridSettings {
            resolution: Some([24, 24, if tau < 2.0 { 16 } else { 64 }]),
            ..Default::default()
        },
        ..Default::default()
    }
}

fn p1(exact_orders: usize) -> Integrator {
    Integrator::P1(
        P1::new(P1Options {
            resolution: Some([24, 24, 64]),
            exact_orders,
            ..P1Options::default()
        })
        .unwrap(),
    )
}

/// The red channel's mean over the film, and its standard error (path).
fn mean(f: &Film) -> (f64, f64) {
    let n = f.rgb.len() as f64;
    let m = f.rgb.iter().map(|c| c.x as f64).sum::<f64>() / n;
    let se = f.variance.as_ref().map_or(0.0, |v| {
        v.iter().map(|c| c.x as f64).sum::<f64>().sqrt() / n
    });
    (m, se)
}

/// The adding-doubling radiance straight out of the face, per unit irradiance.
fn adding_doubling(tau: f32, albedo: f32, face: Face) -> f64 {
    let s = Slab::henyey_greenstein(tau as f64, albedo as f64, 0.85).solve(MU0 as f64, 32);
    match face {
        Face::Top => s.reflected_radiance(1.0, 0.0),
        Face::Bottom => s.transmitted_radiance(1.0, 0.0),
    }
}

/// p1's relative error on the g = 0.85 slabs, each case against its bound: the
/// method's measured error (docs/ACCURACY.md, "Forward-scattering slabs") with a
/// margin of two points. p1 is deterministic: the bounds guard the approximation.
fn p1_slabs_within(exact_orders: usize, cases: &[(f32, f32, Face, f64)]) {
    let hg = PhaseFunction::HenyeyGreenstein { g: 0.85 };
    let mut report = String::new();
    let mut failed = false;
    for &(tau, albedo, face, bound) in cases {
        let scene = slab(tau, albedo, hg.clone(), face, Vec3::ONE);
        let film = p1(exact_orders)
            .render(&scene, &settings(tau, 4, 1), &|_| {})
            .unwrap();
        let (got, _) = mean(&film);
        let want = adding_doubling(tau, albedo, face);
        let err = got / want - 1.0;
        report += &format!(
            "tau {tau} w {albedo} {face:?}: p1 {got:.5} AD {want:.5} ({:+.1}%)\n",
            100.0 * err
        );
        failed |= err.is_nan() || err.abs() >= bound;
        if face == Face::Top && tau >= 4.0 {
            // The multiply scattered light is there: single scattering alone is a tenth.
            let ss = Integrator::SingleScatter(SingleScatter)
                .render(&scene, &settings(tau, 4, 1), &|_| {})
                .unwrap();
            failed |= mean(&ss).0 >= 0.2 * got;
        }
    }
    assert!(!failed, "{report}");
}

#[test]
fn p1_on_hg_slabs_is_within_its_documented_error_of_adding_doubling() {
    use Face::{Bottom, Top};
    // Measured: -14.0, -8.6, -27.5, -4.3, +3.3, +6.8 % (top); -3.3, -2.6, -20.5, -17.9,
    // +10.0, +7.5 % (bottom).
    p1_slabs_within(
        2,
        &[
            (1.0, 0.99, Top, 0.16),
            (1.0, 0.9, Top, 0.11),
            (4.0, 0.99, Top, 0.30),
            (4.0, 0.9, Top, 0.07),
            (16.0, 0.99, Top, 0.06),
            (16.0, 0.9, Top, 0.09),
            (1.0, 0.99, Bottom, 0.06),
            (1.0, 0.9, Bottom, 0.05),
            (4.0, 0.99, Bottom, 0.23),
            (4.0, 0.9, Bottom, 0.20),
            (16.0, 0.99, Bottom, 0.12),
            (16.0, 0.9, Bottom, 0.10),
        ],
    );
}

#[test]
fn p1_with_three_exact_orders_on_thin_hg_slabs() {
    use Face::{Bottom, Top};
    // Measured: +1.5, +3.7, -14.2 % (top); -2.5, -2.0 % (bottom).
    p1_slabs_within(
        3,
        &[
            (1.0, 0.99, Top, 0.04),
            (1.0, 0.9, Top, 0.06),
            (4.0, 0.99, Top, 0.17),
            (1.0, 0.99, Bottom, 0.05),
            (1.0, 0.9, Bottom, 0.04),
        ],
    );
}

#[test]
fn path_on_hg_slabs_agrees_with_adding_doubling() {
    let hg = PhaseFunction::HenyeyGreenstein { g: 0.85 };
    let mut report = String::new();
    let mut failed = false;
    // The reflected radiance of the thin slab is small: more paths for it.
    for (tau, albedo, face, pixels) in [
        (1.0, 0.9, Face::Top, 8),
        (1.0, 0.9, Face::Bottom, 4),
        (4.0, 0.99, Face::Top, 4),
        (4.0, 0.99, Face::Bottom, 4),
    ] {
        let scene = slab(tau, albedo, hg.clone(), face, Vec3::ONE);
        let film = Integrator::Path(PathTracer::default())
            .render(&scene, &settings(tau, pixels, 2048), &|_| {})
            .unwrap();
        let (got, se) = mean(&film);
        let want = adding_doubling(tau, albedo, face);
        report +=
            &format!("tau {tau} w {albedo} {face:?}: path {got:.5} +- {se:.5}, AD {want:.5}\n");
        // Within 3 standard errors, and resolved to 5% (so that the test can fail).
        failed |= !((got - want).abs() < 3.0 * se && se < 0.05 * want);
    }
    assert!(!failed, "{report}");
}

#[test]
fn p1_keeps_the_colour_of_an_orange_sun() {
    // Grey albedo: one solve, and every term takes the sun's colour.
    let orange = Vec3::new(1.0, 0.3, 0.1);
    let hg = PhaseFunction::HenyeyGreenstein { g: 0.85 };
    let film = p1(2)
        .render(
            &slab(4.0, 0.99, hg, Face::Top, orange),
            &settings(4.0, 4, 1),
            &|_| {},
        )
        .unwrap();
    for c in &film.rgb {
        let ratio = *c / c.x;
        assert!(
            (ratio - orange).abs().max_element() < 1e-5,
            "{c} is not the colour {orange}"
        );
    }
}

#[test]
fn p1_solves_each_channel_of_a_coloured_albedo() {
    // Isotropic: nothing is scaled, so channel c of a coloured-albedo render is the grey
    // render at albedo w_c (each solved on its own).
    let albedo = Vec3::new(0.99, 0.9, 0.6);
    let coloured = |albedo: Vec3| {
        let mut scene = slab(4.0, 0.5, PhaseFunction::Isotropic, Face::Top, Vec3::ONE);
        if let Medium::Grid(m) = &mut scene.media[0] {
            m.albedo = albedo;
        }
        p1(2).render(&scene, &settings(4.0, 4, 1), &|_| {}).unwrap()
    };
    let film = coloured(albedo);
    for c in 0..3 {
        let grey = coloured(Vec3::splat(albedo[c]));
        for (a, b) in film.rgb.iter().zip(&grey.rgb) {
            assert!(
                (a[c] / b[c] - 1.0).abs() < 1e-5,
                "channel {c}: {} against the grey render's {}",
                a[c],
                b[c]
            );
        }
    }
}
