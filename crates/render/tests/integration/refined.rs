//! Refined density lookups (tricubic, detail noise) seen by every integrator: the
//! path tracer's transmittance through them is unbiased (their majorants bound them),
//! and single scattering marches the same field.

use crate::common::mean_and_se;
use glam::Vec3;
use voltrace_core::grid::{DetailNoise, Reconstruction};
use voltrace_core::{Bounds3, DenseGrid, DensityGrid, PhaseFunction, Ray};
use voltrace_media::{Camera, GridMedium, Medium, Projection};
use voltrace_render::{Integrator, PathTracer, RenderSettings, Scene, SingleScatter};

/// An absorbing ball with a hard edge (where the cubic overshoots) seen through
/// `reconstruction` and strong detail noise (the field reaches 2.5 times the voxels').
fn medium(reconstruction: Reconstruction) -> Medium {
    let bounds = Bounds3::new(Vec3::ZERO, Vec3::ONE);
    let ball = |p: Vec3| if (p - 0.5).length() < 0.35 { 1.0 } else { 0.2 };
    let grid: DensityGrid = DenseGrid::from_fn([20, 20, 20], bounds, ball)
        .unwrap()
        .into();
    let detail = DetailNoise::new(1.5, 0.08, 4, 3).unwrap();
    let grid = grid.refined(reconstruction, Some(detail)).unwrap();
    let m = GridMedium::new(grid, 1.2, Vec3::ZERO, PhaseFunction::Isotropic, None).unwrap();
    Medium::Grid(m)
}

/// A ray through the ball, off its centre, and an orthographic camera whose pixels all
/// lie within 1e-5 of it.
fn ray() -> Ray {
    Ray::new(Vec3::new(0.43, -1.0, 0.58), Vec3::Y)
}

fn scene(m: Medium) -> Scene {
    let r = ray();
    Scene {
        media: vec![m],
        lights: vec![],
        camera: Camera::new(
            r.o,
            r.o + r.d,
            Vec3::Z,
            Projection::Orthographic { height: 1e-5 },
            1.0,
        )
        .unwrap(),
        background: Vec3::ONE,
        surfaces: Default::default(),
    }
}

/// exp(-integral of sigma_t) along the ray through the unit box, by the midpoint rule
/// (2e5 steps: the noise's finest octave, 0.01 long, gets 2000).
fn transmittance(m: &Medium) -> f64 {
    let (r, n) = (ray(), 200_000);
    let (t0, t1) = (1.0f32, 2.0f32);
    let h = (t1 - t0) / n as f32;
    let tau: f64 = (0..n)
        .map(|i| m.sigma_t(r.at(t0 + (i as f32 + 0.5) * h)) as f64 * h as f64)
        .sum();
    (-tau).exp()
}

/// Delta tracking samples collisions against the majorant; were the refined field
/// above it anywhere, transmittance would come out high. 65 536 walks resolve 1%.
#[test]
fn path_transmittance_through_refined_lookups_is_unbiased() {
    for reconstruction in [Reconstruction::Trilinear, Reconstruction::Tricubic] {
        let m = medium(reconstruction);
        let want = transmittance(&m);
        let settings = RenderSettings {
            width: 4,
            height: 4,
            spp: 4096,
            seed: 8,
            ..Default::default()
        };
        let film = Integrator::Path(PathTracer::default())
            .render(&scene(m), &settings, &|_| {})
            .unwrap();
        let (got, se) = mean_and_se(&film);
        eprintln!("{reconstruction:?}: path {got:.5} +- {se:.5}, quadrature {want:.5}");
        assert!(
            (got - want).abs() < 4.0 * se,
            "{reconstruction:?}: path {got} +- {se}, quadrature {want}"
        );
        assert!(se < 0.01 * want, "the test resolves 1%: se {se}");
    }
}

/// The two-pass march sees the refined field too: its transmittance (no light, a
/// white background) matches the quadrature to the march's step error.
#[test]
fn single_scattering_marches_the_refined_field() {
    let m = medium(Reconstruction::Tricubic);
    let want = transmittance(&m);
    let settings = RenderSettings {
        width: 1,
        height: 1,
        spp: 1,
        step_length: Some(1e-3),
        ..Default::default()
    };
    let film = Integrator::SingleScatter(SingleScatter)
        .render(&scene(m), &settings, &|_| {})
        .unwrap();
    let got = film.rgb[0].x as f64;
    eprintln!("single_scatter {got:.5}, quadrature {want:.5}");
    // A 1e-3 step against detail 0.01 across: within 0.5%
    assert!(
        (got - want).abs() < 5e-3 * want,
        "single_scatter {got}, quadrature {want}"
    );
}
