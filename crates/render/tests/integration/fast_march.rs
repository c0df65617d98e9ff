//! The two-pass renderer's specialised eye-ray march against its general march: the
//! same integral by the same quadrature, so the images must agree to rounding, for a
//! dense and a sparse density, a placed (rotated, scaled, moved) medium, an
//! anisotropic phase function, coloured lights, two lights at once, a camera inside
//! the medium, an optically thin medium (also against its closed form) and the P1
//! term; and scenes it does not cover must take the general march.

use crate::common;

use glam::{Affine3A, Quat, Vec3};
use voltrace_core::grid::SparseGrid;
use voltrace_core::{DenseGrid, DensityGrid, PhaseFunction};
use voltrace_media::{DirectionalLight, GridMedium, Light, Medium, PointLight};
use voltrace_render::{Film, Integrator, RenderSettings, RenderStats, Scene, SingleScatter, P1};

fn sun(direction: Vec3, irradiance: Vec3) -> Light {
    Light::Directional(DirectionalLight {
        direction: direction.normalize(),
        irradiance,
        cos_half_angle: 1.0,
    })
}

fn scene(medium: Medium, lights: Vec<Light>) -> Scene {
    Scene {
        media: vec![medium],
        lights,
        camera: common::blob_camera(),
        background: Vec3::ZERO,
        surfaces: Default::default(),
    }
}

/// The blob of `common`, on a sparse layout if asked, placed by `world_from_medium`.
fn blob(sparse: bool, world_from_medium: Option<Affine3A>) -> Medium {
    let Medium::Grid(m) = common::blob_medium() else {
        unreachable!()
    };
    let density = match (&*m.density, sparse) {
        (DensityGrid::Dense(d), true) => SparseGrid::from_dense(d).unwrap().into(),
        (d, _) => d.clone(),
    };
    let placed = GridMedium::new(density, m.kappa, m.albedo, m.phase, world_from_medium).unwrap();
    Medium::Grid(placed)
}

/// A homogeneous isotropic box: density `rho`, kappa 2, albedo 0.8.
fn homogeneous_box(bounds: voltrace_core::Bounds3, rho: f32) -> Medium {
    let density = DenseGrid::constant(rho, bounds).unwrap();
    Medium::Grid(
        GridMedium::new(
            density.into(),
            2.0,
            Vec3::splat(0.8),
            PhaseFunction::Isotropic,
            None,
        )
        .unwrap(),
    )
}

fn render(scene: &Scene, fast_march: bool) -> (Film, RenderStats) {
    let settings = RenderSettings {
        width: 48,
        height: 48,
        spp: 1,
        step: 0.5,
        fast_march,
        ..Default::default()
    };
    Integrator::SingleScatter(SingleScatter)
        .render_with_stats(scene, &settings, &|_| {})
        .unwrap()
}

/// Largest per-channel difference over the image, relative to its brightest channel.
fn largest_difference(a: &Film, b: &Film) -> f32 {
    let peak = b.rgb.iter().map(|c| c.max_element()).fold(0.0, f32::max);
    assert!(peak > 0.0, "the reference image is black");
    let worst = a
        .rgb
        .iter()
        .zip(&b.rgb)
        .map(|(x, y)| (*x - *y).abs().max_element())
        .fold(0.0, f32::max);
    worst / peak
}

/// Renders `scene` both ways, checks which march each took, and returns the largest
/// relative difference.
fn fast_against_general(scene: &Scene) -> f32 {
    let (fast, fast_stats) = render(scene, true);
    let (general, general_stats) = render(scene, false);
    assert!(
        fast_stats.fast_march,
        "the scene should take the fast march"
    );
    assert!(!general_stats.fast_march);
    assert_eq!(
        fast_stats.density_lookups > 0,
        general_stats.density_lookups > 0
    );
    largest_difference(&fast, &general)
}

/// Rounding differs (the fast march carries the ray in lattice coordinates, takes
/// samples in chunks); 2e-5 of the peak bounds it.
const TOLERANCE: f32 = 2e-5;

#[test]
fn dense_density_one_coloured_light() {
    let s = scene(
        blob(false, None),
        vec![sun(Vec3::new(1.0, -0.5, 1.0), Vec3::new(3.0, 2.0, 1.0))],
    );
    let d = fast_against_general(&s);
    assert!(d < TOLERANCE, "largest difference {d:e} of the peak");
}

#[test]
fn sparse_density_placed_medium_two_lights() {
    let place = Affine3A::from_scale_rotation_translation(
        Vec3::new(0.8, 1.1, 0.9),
        Quat::from_rotation_z(0.4) * Quat::from_rotation_x(-0.3),
        Vec3::new(0.1, -0.05, 0.08),
    );
    let s = scene(
        blob(true, Some(place)),
        vec![
            sun(Vec3::new(1.0, -0.5, 1.0), Vec3::splat(2.0)),
            sun(Vec3::new(-0.7, -0.2, 0.3), Vec3::new(0.2, 0.4, 1.5)),
        ],
    );
    let d = fast_against_general(&s);
    assert!(d < TOLERANCE, "largest difference {d:e} of the peak");
}

#[test]
fn isotropic_homogeneous_box_seen_from_inside() {
    // The camera (at (0.5, -1.5, 0.5)) is inside the box.
    let bounds = voltrace_core::Bounds3::new(Vec3::splat(-2.0), Vec3::splat(2.0));
    let s = scene(homogeneous_box(bounds, 0.5), vec![sun(Vec3::Z, Vec3::ONE)]);
    let d = fast_against_general(&s);
    assert!(d < TOLERANCE, "largest difference {d:e} of the peak");
}

#[test]
fn optically_thin_steps_still_scatter() {
    // sigma_t = 2e-8 per unit: each step's transmittance rounds to 1 in f32, yet its
    // in-scattering, sigma_s E p h per step, must still be added.
    let bounds = voltrace_core::Bounds3::new(Vec3::ZERO, Vec3::ONE);
    let s = scene(homogeneous_box(bounds, 1e-8), vec![sun(Vec3::Z, Vec3::ONE)]);
    let d = fast_against_general(&s);
    assert!(d < TOLERANCE, "largest difference {d:e} of the peak");
    // The thin limit: L = sigma_s E p(theta) times the path length in the box, 1 along
    // the central ray (the camera looks along +y through the cube's centre).
    let (film, _) = render(&s, true);
    let centre = film.rgb[24 * 48 + 24].x;
    let want = 2e-8 * 0.8 / (4.0 * std::f32::consts::PI);
    assert!(
        (centre / want - 1.0).abs() < 0.01,
        "{centre:e} against {want:e}"
    );
}

#[test]
fn p1_adds_the_same_multiple_scattering_in_both_marches() {
    let s = scene(
        blob(false, None),
        vec![sun(Vec3::new(1.0, -0.5, 1.0), Vec3::splat(3.0))],
    );
    let p1 = Integrator::P1(P1::default());
    let settings = |fast_march| RenderSettings {
        width: 32,
        height: 32,
        spp: 1,
        fast_march,
        ..Default::default()
    };
    let (fast, fast_stats) = p1.render_with_stats(&s, &settings(true), &|_| {}).unwrap();
    let (general, general_stats) = p1.render_with_stats(&s, &settings(false), &|_| {}).unwrap();
    assert!(fast_stats.fast_march && !general_stats.fast_march);
    let alpha = fast
        .alpha
        .iter()
        .zip(&general.alpha)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    assert!(alpha < 1e-5, "alpha differs by {alpha:e}");
    let d = largest_difference(&fast, &general);
    assert!(d < TOLERANCE, "largest difference {d:e} of the peak");
}

#[test]
fn point_lights_and_emission_take_the_general_march() {
    let point = Light::Point(PointLight {
        position: Vec3::new(0.5, 0.5, 1.5),
        intensity: Vec3::ONE,
    });
    let (_, stats) = render(&scene(blob(false, None), vec![point]), true);
    assert!(!stats.fast_march);
    let Medium::Grid(m) = blob(false, None) else {
        unreachable!()
    };
    let glowing = m.with_emission(Vec3::ONE, None).unwrap();
    let s = scene(Medium::Grid(glowing), vec![sun(Vec3::Z, Vec3::ONE)]);
    assert!(!render(&s, true).1.fast_march);
}
