//! The same image at 1, 2 and 8 threads, bit for bit (radiance, alpha and variance),
//! on the code paths that `robustness.rs` (one grid medium, each integrator's
//! defaults) does not reach: analytic fog around a grid cloud, overlapping and
//! transformed grid media with albedo and emission grids (light grids by marching),
//! progressive passes of unequal size (20 spp over 16 passes), a bounded path depth,
//! and the P1 solver variants (red-black SOR, no flux limiter, the perturbation series).

use crate::common;

use glam::{Affine3A, Vec3};
use voltrace_core::{Bounds3, DenseGrid, PhaseFunction};
use voltrace_media::{
    AnalyticMedium, Camera, DirectionalLight, GridMedium, Light, Medium, PointLight, Profile,
    Projection,
};
use voltrace_render::{
    Film, FluxLimiter, Integrator, LightGridMethod, LightGridSettings, P1Options, P1Solver,
    PathTracer, RenderSettings, Scene, SingleScatter, P1,
};

/// Every f32 of a film as bits, in the order rgb, alpha, variance, with its name.
fn bits(f: &Film) -> Vec<(&'static str, usize, u32)> {
    let rgb = f.rgb.iter().enumerate().flat_map(|(i, c)| {
        c.to_array()
            .into_iter()
            .map(move |v| ("rgb", i, v.to_bits()))
    });
    let alpha = f
        .alpha
        .iter()
        .enumerate()
        .map(|(i, a)| ("alpha", i, a.to_bits()));
    let var = f.variance.iter().flatten().enumerate().flat_map(|(i, c)| {
        c.to_array()
            .into_iter()
            .map(move |v| ("variance", i, v.to_bits()))
    });
    rgb.chain(alpha).chain(var).collect()
}

fn render_in_pool(threads: usize, i: &Integrator, scene: &Scene, s: &RenderSettings) -> Film {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| i.render(scene, s, &|_| {}).unwrap())
}

/// Renders at 1, 2 and 8 threads and asserts bit-identical films that hold some light.
fn assert_deterministic(what: &str, i: &Integrator, scene: &Scene, s: &RenderSettings) {
    let one = render_in_pool(1, i, scene, s);
    assert!(
        one.rgb.iter().any(|c| c.max_element() > 0.0) && one.alpha.iter().any(|&a| a > 0.0),
        "{what} {}: a test that can tell (the image is black)",
        i.name()
    );
    assert_eq!(
        one.variance.is_some(),
        matches!(i, Integrator::Path(_)),
        "{what} {}: variance only from the path tracer",
        i.name()
    );
    let want = bits(&one);
    for threads in [2, 8] {
        let got = bits(&render_in_pool(threads, i, scene, s));
        assert_eq!(want.len(), got.len());
        if let Some((w, g)) = want.iter().zip(&got).find(|(w, g)| w != g) {
            panic!(
                "{what} {}: {} threads differ from 1 at {} of pixel {}: {} vs {}",
                i.name(),
                threads,
                w.0,
                w.1,
                f32::from_bits(g.2),
                f32::from_bits(w.2)
            );
        }
    }
}

fn sun(dir: Vec3, e: f32) -> Light {
    Light::Directional(DirectionalLight {
        direction: dir.normalize(),
        irradiance: Vec3::new(e, 0.9 * e, 0.8 * e),
        cos_half_angle: 1.0,
    })
}

/// The blob cloud inside exponential height fog, lit by a sun and a point light in the
/// fog; the eye is inside the fog too.
fn fog_and_cloud() -> Scene {
    let fog = AnalyticMedium::new(
        Bounds3::new(Vec3::new(-2.0, -3.0, 0.0), Vec3::new(3.0, 3.0, 2.0)),
        0.4,
        Profile::Exponential {
            base: 0.0,
            scale_height: 0.6,
        },
        Vec3::new(0.9, 0.8, 0.7),
        PhaseFunction::HenyeyGreenstein { g: -0.3 },
    )
    .unwrap();
    let lamp = Light::Point(PointLight {
        position: Vec3::new(0.2, -0.8, 0.3),
        intensity: Vec3::splat(0.3),
    });
    Scene {
        media: vec![Medium::Analytic(fog), common::blob_medium()],
        lights: vec![sun(Vec3::new(0.4, -0.3, 0.8), 1.5), lamp],
        camera: Camera::new(
            Vec3::new(0.5, -1.5, 0.5),
            Vec3::splat(0.5),
            Vec3::Z,
            Projection::Perspective { fov_y: 0.9 },
            1.25,
        )
        .unwrap(),
        background: Vec3::new(0.02, 0.03, 0.05),
        surfaces: Default::default(),
    }
}

/// Two overlapping grid media, one rotated and translated with an albedo grid, the
/// other emitting through an emission grid.
fn overlapping_grids() -> Scene {
    let unit = Bounds3::new(Vec3::ZERO, Vec3::ONE);
    let a = DenseGrid::from_fn([12, 10, 9], unit, |p| {
        (1.0 - 2.0 * (p - Vec3::splat(0.5)).length()).max(0.0)
    })
    .unwrap();
    let albedo = DenseGrid::from_fn([5, 5, 5], unit, |p| 0.5 + 0.5 * p.x).unwrap();
    let a = GridMedium::new(
        a.into(),
        8.0,
        Vec3::splat(0.95),
        PhaseFunction::Rayleigh,
        Some(
            Affine3A::from_translation(Vec3::new(0.3, 0.2, 0.1))
                * Affine3A::from_axis_angle(Vec3::new(1.0, 1.0, 0.0).normalize(), 0.5),
        ),
    )
    .unwrap()
    .with_albedo_grid(albedo.into())
    .unwrap();
    let b = DenseGrid::from_fn([8, 8, 8], unit, |p| {
        0.5 + 0.5 * (6.0 * p.x).sin() * (5.0 * p.y).cos()
    })
    .unwrap();
    let glow = DenseGrid::from_fn([6, 6, 6], unit, |p| p.z).unwrap();
    let b = GridMedium::new(
        b.into(),
        3.0,
        Vec3::splat(0.6),
        PhaseFunction::HenyeyGreenstein { g: 0.7 },
        None,
    )
    .unwrap()
    .with_emission(Vec3::new(0.3, 0.1, 0.0), Some(glow.into()))
    .unwrap();
    Scene {
        media: vec![Medium::Grid(a), Medium::Grid(b)],
        lights: vec![
            sun(Vec3::new(-0.5, -0.2, 0.7), 2.0),
            Light::Point(PointLight {
                position: Vec3::new(0.5, 0.5, 0.5),
                intensity: Vec3::splat(0.1),
            }),
        ],
        camera: Camera::new(
            Vec3::new(0.6, -1.8, 0.9),
            Vec3::new(0.6, 0.5, 0.5),
            Vec3::Z,
            Projection::Orthographic { height: 1.6 },
            1.25,
        )
        .unwrap(),
        background: Vec3::ZERO,
        surfaces: Default::default(),
    }
}

fn settings(spp: usize) -> RenderSettings {
    RenderSettings {
        width: 10,
        height: 8,
        spp,
        seed: 3,
        ..Default::default()
    }
}

#[test]
fn analytic_fog_with_a_grid_cloud_is_deterministic() {
    let scene = fog_and_cloud();
    let s = RenderSettings {
        light_grid: LightGridSettings {
            scale: Some(0.25),
            ..Default::default()
        },
        ..settings(20)
    };
    assert_deterministic(
        "fog and cloud",
        &Integrator::SingleScatter(SingleScatter),
        &scene,
        &s,
    );
    for path in [
        PathTracer::default(),
        PathTracer {
            max_depth: Some(2),
            rr_depth: 1,
            ..PathTracer::default()
        },
    ] {
        assert_deterministic("fog and cloud", &Integrator::Path(path), &scene, &s);
    }
}

#[test]
fn overlapping_transformed_grids_are_deterministic() {
    let scene = overlapping_grids();
    for method in [LightGridMethod::Columns, LightGridMethod::March] {
        let s = RenderSettings {
            min_transmittance: 0.0,
            light_grid: LightGridSettings {
                method,
                ..Default::default()
            },
            ..settings(5)
        };
        assert_deterministic(
            "overlapping grids",
            &Integrator::SingleScatter(SingleScatter),
            &scene,
            &s,
        );
    }
    assert_deterministic(
        "overlapping grids",
        &Integrator::Path(PathTracer::default()),
        &scene,
        &settings(20),
    );
}

#[test]
fn p1_solver_variants_are_deterministic() {
    let scene = Scene {
        media: vec![common::blob_medium()],
        lights: vec![
            sun(Vec3::new(0.3, -0.5, 0.8), 1.0),
            Light::Point(PointLight {
                position: Vec3::new(0.5, 0.4, 0.5),
                intensity: Vec3::splat(0.2),
            }),
        ],
        camera: common::blob_camera(),
        background: Vec3::splat(0.1),
        surfaces: Default::default(),
    };
    for p1 in [
        P1::new(P1Options {
            solver: P1Solver::Sor,
            ..P1Options::default()
        })
        .unwrap(),
        P1::new(P1Options {
            flux_limiter: FluxLimiter::None,
            ..P1Options::default()
        })
        .unwrap(),
        P1::new(P1Options {
            series_order: Some(6),
            flux_limiter: FluxLimiter::None,
            ..P1Options::default()
        })
        .unwrap(),
        P1::new(P1Options {
            resolution: Some([40, 36, 34]),
            tolerance: 1e-7,
            ..P1Options::default()
        })
        .unwrap(),
    ] {
        let what = format!(
            "{:?} {:?} {:?}",
            p1.options().solver,
            p1.options().flux_limiter,
            p1.options().series_order
        );
        assert_deterministic(&what, &Integrator::P1(p1), &scene, &settings(4));
    }
}
