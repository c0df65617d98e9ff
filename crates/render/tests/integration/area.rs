//! Area lights (docs/THEORY.md §11.4): the irradiance that a sphere and a rectangle
//! give a diffuse plane against their closed forms, in `path` and in the two-pass
//! method, and the path tracer's multiple importance sampling: light sampling alone,
//! the path's own directions alone and their power-heuristic combination have equal
//! means, and the combination has the least variance, on a small bright light and on a
//! large dim one. A spot light's cone and edge on the floor; a sphere and a point light
//! inside an absorbing medium. Path tolerances are standard errors from the film's own
//! variance.

use glam::Vec3;
use std::f64::consts::PI;
use std::sync::Arc;
use voltrace_geometry::{GeometryBuilder, Material, TriangleMesh};
use voltrace_media::{AreaLight, Camera, Light, Projection};
use voltrace_render::{
    Film, Integrator, LightStrategy, PathTracer, RenderSettings, Scene, SingleScatter, Surfaces,
};

const ALBEDO: f32 = 0.5;

/// A diffuse floor z = 0 and the emitter `light` on surface 1 (a sphere or
/// triangles), seen by an orthographic camera looking down at a small patch around
/// (x, 0, 0) from height `eye`.
fn floor_scene(light: AreaLight, x: f32, eye: f32, view: f32) -> Scene {
    let mut b = GeometryBuilder::default();
    b.plane(Vec3::ZERO, Vec3::Z, 0).unwrap();
    match &light.shape {
        voltrace_media::AreaShape::Sphere { center, radius } => {
            b.sphere(*center, *radius, 1).unwrap()
        }
        voltrace_media::AreaShape::Triangles { triangles, .. } => {
            let mesh = TriangleMesh {
                texcoords: Vec::new(),
                positions: triangles.iter().flatten().copied().collect(),
                normals: Vec::new(),
                indices: (0..3 * triangles.len() as u32).collect(),
            };
            b.mesh(&mesh, &glam::Affine3A::IDENTITY, 1).unwrap();
        }
    }
    let black = Material::Diffuse { albedo: Vec3::ZERO };
    Scene {
        media: vec![],
        lights: vec![Light::Area(Arc::new(light))],
        camera: Camera::new(
            Vec3::new(x, 0.0, eye),
            Vec3::new(x, 0.0, 0.0),
            Vec3::Y,
            Projection::Orthographic { height: view },
            1.0,
        )
        .unwrap(),
        background: Vec3::ZERO,
        surfaces: Surfaces {
            geometry: b.build(),
            materials: vec![
                Material::Diffuse {
                    albedo: Vec3::splat(ALBEDO),
                },
                black,
            ],
            ..Default::default()
        },
    }
}

fn settings(size: usize, spp: usize) -> RenderSettings {
    RenderSettings {
        width: size,
        height: size,
        spp,
        seed: 7,
        ..RenderSettings::default()
    }
}

fn path(strategy: LightStrategy) -> Integrator {
    Integrator::Path(PathTracer {
        max_depth: Some(1),
        strategy,
        ..PathTracer::default()
    })
}

/// Image mean of channel 0, its standard error, and the mean per-pixel variance of
/// the pixel means.
fn stats(f: &Film) -> (f64, f64, f64) {
    let n = f.rgb.len() as f64;
    let mean = f.rgb.iter().map(|c| c.x as f64).sum::<f64>() / n;
    let var: f64 = f
        .variance
        .as_ref()
        .unwrap()
        .iter()
        .map(|v| v.x as f64)
        .sum::<f64>();
    (mean, (var / (n * n)).sqrt(), var / n)
}

/// Irradiance under the corner of a parallel a x b rectangle at height h.
fn corner_irradiance(a: f64, b: f64, h: f64) -> f64 {
    let (x, y) = (a / h, b / h);
    let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    PI * 0.5 * (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / PI
}

/// A rectangle 2 hx x 2 hy centred at (0, 0, h), facing down.
fn rectangle(hx: f32, hy: f32, h: f32, radiance: f32) -> AreaLight {
    let c = [
        Vec3::new(-hx, -hy, h),
        Vec3::new(hx, -hy, h),
        Vec3::new(hx, hy, h),
        Vec3::new(-hx, hy, h),
    ];
    AreaLight::triangles(
        vec![[c[0], c[2], c[1]], [c[0], c[3], c[2]]],
        Vec3::splat(radiance),
        false,
        1,
    )
    .unwrap()
}

#[test]
fn a_rectangle_and_a_sphere_light_the_floor_as_their_closed_forms() {
    // Under the rectangle's centre: E = L pi F, F from four corner form factors.
    let (hx, hy, h, l) = (0.6f32, 0.3f32, 0.8f32, 2.0f32);
    let e_rect = l as f64 * PI * 4.0 * corner_irradiance(hx as f64, hy as f64, h as f64) / PI;
    let rect = floor_scene(rectangle(hx, hy, h, l), 0.0, 0.4, 0.004);
    // At horizontal distance x from below a sphere of radius R at height d, wholly
    // above the horizon: E = pi L R^2 cos(theta) / D^2 = pi L R^2 d / D^3.
    let (r, d, x) = (0.2f32, 1.0f32, 0.7f32);
    let big_d = ((x * x + d * d) as f64).sqrt();
    let e_sphere = PI * (l * r * r * d) as f64 / big_d.powi(3);
    let sphere = floor_scene(
        AreaLight::sphere(Vec3::new(0.0, 0.0, d), r, Vec3::splat(l), 1),
        x,
        0.5,
        0.004,
    );
    for (name, scene, e) in [("rectangle", &rect, e_rect), ("sphere", &sphere, e_sphere)] {
        // The two-pass method: 16 point lights on the emitter (a midpoint rule of its
        // area, stratified).
        floor_matches(name, scene, ALBEDO as f64 / PI * e, 1e-3, 0.02);
    }
}

/// The floor's mean radiance in `scene` against `want`: path within 4 standard errors
/// plus `path_rel` of it, the two-pass method within `two_pass_rel`.
fn floor_matches(name: &str, scene: &Scene, want: f64, path_rel: f64, two_pass_rel: f64) {
    let (mean, se, _) = stats(
        &path(LightStrategy::Mis)
            .render(scene, &settings(4, 1024), &|_| {})
            .unwrap(),
    );
    println!("{name}: path {mean:.5} +- {se:.5} vs {want:.5}");
    assert!(
        (mean - want).abs() < 4.0 * se + path_rel * want,
        "{name}: path {mean} +- {se} vs {want}"
    );
    let f = Integrator::SingleScatter(SingleScatter)
        .render(scene, &settings(4, 1), &|_| {})
        .unwrap();
    let got = f.rgb.iter().map(|c| c.x as f64).sum::<f64>() / f.rgb.len() as f64;
    let err = (got - want) / want;
    println!("{name}: single_scatter {got:.5} ({:+.2}%)", 100.0 * err);
    assert!(err.abs() < two_pass_rel, "{name}: two-pass {got} vs {want}");
}

#[test]
fn mis_beats_either_strategy_alone_with_the_same_mean() {
    // A small bright sphere (light sampling wins: MIS matches it) and a large dim
    // rectangle that spans much of the floor's sky (neither strategy alone is good).
    let small = floor_scene(
        AreaLight::sphere(Vec3::new(0.0, 0.0, 1.0), 0.03, Vec3::splat(400.0), 1),
        0.3,
        0.5,
        0.2,
    );
    let large = floor_scene(rectangle(1.0, 1.0, 0.4, 0.5), 0.9, 0.2, 0.2);
    for (name, scene) in [("small bright", &small), ("large dim", &large)] {
        let s = settings(16, 64);
        let run = |st| stats(&path(st).render(scene, &s, &|_| {}).unwrap());
        let (mis, light, own) = (
            run(LightStrategy::Mis),
            run(LightStrategy::LightOnly),
            run(LightStrategy::PathOnly),
        );
        println!(
            "{name}: mis {:.5} var {:.3e}; light {:.5} var {:.3e}; path {:.5} var {:.3e}",
            mis.0, mis.2, light.0, light.2, own.0, own.2
        );
        for (other, label) in [(light, "light"), (own, "path")] {
            let se = (mis.1 * mis.1 + other.1 * other.1).sqrt();
            assert!(
                (mis.0 - other.0).abs() < 3.0 * se,
                "{name}: mis {} vs {label} {} +- {se}",
                mis.0,
                other.0
            );
            // Where one strategy is nearly perfect, MIS gives it almost all the weight.
            assert!(
                mis.2 <= 1.001 * other.2,
                "{name}: mis variance {} vs {label} {}",
                mis.2,
                other.2
            );
        }
    }
}

#[test]
fn a_spot_lights_its_cone_and_falls_off_at_its_edge() {
    // A spot 1 above the floor, pointing down: half-angle 30 degrees, falloff over the
    // last 5. At angle theta from the axis the floor gets I cos^3(theta) / h^2 times
    // the falloff (1 inside 25 degrees, smoothstep in the cosine to 0 at 30).
    let spot = voltrace_media::SpotLight {
        position: Vec3::new(0.0, 0.0, 1.0),
        intensity: Vec3::splat(2.0),
        axis: Vec3::NEG_Z,
        cos_edge: 30f32.to_radians().cos(),
        cos_falloff_start: 25f32.to_radians().cos(),
    };
    let mut b = GeometryBuilder::default();
    b.plane(Vec3::ZERO, Vec3::Z, 0).unwrap();
    let geometry = b.build();
    for degrees in [0.0f32, 20.0, 27.5, 31.0] {
        let t = degrees.to_radians();
        let x = t.tan();
        let scene = Scene {
            media: vec![],
            lights: vec![Light::Spot(spot)],
            camera: Camera::new(
                Vec3::new(x, 0.0, 0.5),
                Vec3::new(x, 0.0, 0.0),
                Vec3::Y,
                Projection::Orthographic { height: 1e-3 },
                1.0,
            )
            .unwrap(),
            background: Vec3::ZERO,
            surfaces: Surfaces {
                geometry: geometry.clone(),
                materials: vec![Material::Diffuse {
                    albedo: Vec3::splat(ALBEDO),
                }],
                ..Default::default()
            },
        };
        let c = t.cos();
        let (ce, cs) = (spot.cos_edge, spot.cos_falloff_start);
        let falloff = if c >= cs {
            1.0
        } else if c <= ce {
            0.0
        } else {
            let s = (c - ce) / (cs - ce);
            s * s * (3.0 - 2.0 * s)
        };
        let want = (ALBEDO / std::f32::consts::PI * 2.0 * c * c * c * falloff) as f64;
        for i in [
            path(LightStrategy::Mis),
            Integrator::SingleScatter(SingleScatter),
        ] {
            let f = i.render(&scene, &settings(2, 1), &|_| {}).unwrap();
            let got = f.rgb.iter().map(|c| c.x as f64).sum::<f64>() / f.rgb.len() as f64;
            assert!(
                (got - want).abs() <= 2e-3 * want.max(1e-3),
                "{} at {degrees} degrees: {got} vs {want}",
                i.name()
            );
        }
    }
}

#[test]
fn lights_inside_an_absorbing_medium_light_the_floor_through_it() {
    // A sphere light and a point light inside a homogeneous absorber (albedo 0,
    // sigma_t 0.5) that fills [-3, 3]^2 x [0, 2] over the floor, the camera inside it
    // too: E = I cos / D^2 exp(-sigma_t D) for the point, seen through
    // exp(-sigma_t eye). The sphere is small (R / D = 0.04): E = pi L R^2 cos / D^2
    // exp(-sigma_t (D - 2R/3)), its light crossing D - R sqrt(1 - rho^2) of the medium
    // at impact parameter rho R, 2R/3 less on average over its disk (to about 0.1%).
    let sigma_t = 0.5f32;
    let absorber = {
        let bounds =
            voltrace_core::Bounds3::new(Vec3::new(-3.0, -3.0, 0.0), Vec3::new(3.0, 3.0, 2.0));
        let g = voltrace_core::DenseGrid::constant(1.0, bounds).unwrap();
        voltrace_media::Medium::Grid(
            voltrace_media::GridMedium::new(
                g.into(),
                sigma_t,
                Vec3::ZERO,
                voltrace_core::PhaseFunction::Isotropic,
                None,
            )
            .unwrap(),
        )
    };
    let (r, d, x, l, eye) = (0.05f32, 1.0f32, 0.7f32, 400.0f32, 0.5f32);
    let big_d = ((x * x + d * d) as f64).sqrt();
    let attenuation = (-(sigma_t as f64) * (big_d + eye as f64)).exp();
    let mut sphere = floor_scene(
        AreaLight::sphere(Vec3::new(0.0, 0.0, d), r, Vec3::splat(l), 1),
        x,
        eye,
        0.004,
    );
    sphere.media = vec![absorber.clone()];
    let nearer = (sigma_t as f64 * 2.0 * r as f64 / 3.0).exp();
    let e_sphere = PI * (l * r * r * d) as f64 / big_d.powi(3) * attenuation * nearer;
    let intensity = PI as f32 * l * r * r;
    let mut point = floor_scene(
        AreaLight::sphere(Vec3::new(0.0, 0.0, d), r, Vec3::splat(l), 1),
        x,
        eye,
        0.004,
    );
    point.media = vec![absorber];
    point.lights = vec![Light::Point(voltrace_media::PointLight {
        position: Vec3::new(0.0, 0.0, d),
        intensity: Vec3::splat(intensity),
    })];
    // The point light sits inside the (black) sphere; the sphere does not emit here.
    point.surfaces.geometry = {
        let mut b = GeometryBuilder::default();
        b.plane(Vec3::ZERO, Vec3::Z, 0).unwrap();
        b.build()
    };
    let e_point = intensity as f64 * d as f64 / big_d.powi(3) * attenuation;
    for (name, scene, e) in [
        ("sphere in a medium", &sphere, e_sphere),
        ("point in a medium", &point, e_point),
    ] {
        floor_matches(name, scene, ALBEDO as f64 / PI * e, 2e-3, 0.01);
    }
}
