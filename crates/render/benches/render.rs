//! The two passes on a cloud the size of the benchmark's (128 x 128 x 64, generated
//! here so the bench needs no files): pass 1 (light grid, columns and march) and pass 2
//! (eye rays, 128 x 128, one sample per pixel), and the P1 solve on its default 64 x 64
//! x 32 grid with the exact second order and with the paper's method (diffusion from
//! the second order on). `voltrace bench` times the real benchmark scene end to end.

use criterion::{criterion_group, criterion_main, Criterion};
use glam::Vec3;
use voltrace_core::{Bounds3, DenseGrid, PhaseFunction};
use voltrace_gen::{cloud, CloudParams};
use voltrace_media::{Camera, DirectionalLight, GridMedium, Light, Medium, Projection};
use voltrace_render::{
    step_length, Integrator, LightGridMethod, LightGridSettings, LightPass, P1Options,
    RenderSettings, Scene, SingleScatter, P1,
};

fn bench_scene() -> Scene {
    let dims = [128, 128, 64];
    let data = cloud(&CloudParams {
        dims,
        seed: 1984,
        ..CloudParams::benchmark()
    })
    .unwrap();
    let grid = DenseGrid::new(
        dims,
        data,
        Bounds3::new(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.5)),
    )
    .unwrap();
    let m = GridMedium::new(
        grid.into(),
        64.0,
        Vec3::splat(0.9),
        PhaseFunction::Isotropic,
        None,
    )
    .unwrap();
    let camera = Camera::new(
        Vec3::new(0.5, -1.6, 0.25),
        Vec3::new(0.5, 0.5, 0.25),
        Vec3::Z,
        Projection::Perspective {
            fov_y: 40f32.to_radians(),
        },
        1.0,
    )
    .unwrap();
    let sun = Light::Directional(DirectionalLight {
        direction: Vec3::new(1.0, -0.5, 1.0).normalize(),
        irradiance: Vec3::splat(3.0),
        cos_half_angle: 1.0,
    });
    Scene {
        media: vec![Medium::Grid(m)],
        lights: vec![sun],
        camera,
        background: Vec3::ZERO,
        surfaces: Default::default(),
    }
}

fn passes(c: &mut Criterion) {
    let scene = bench_scene();
    let h = 0.5 / 128.0;
    let mut g = c.benchmark_group("single_scatter");
    g.sample_size(10);
    g.bench_function("light_pass_columns_128x128x64", |b| {
        b.iter(|| LightPass::build(&scene, &LightGridSettings::default(), h).unwrap())
    });
    let coarse = LightGridSettings {
        method: LightGridMethod::March,
        resolution: Some([32, 32, 16]),
        ..Default::default()
    };
    g.bench_function("light_pass_march_32x32x16", |b| {
        b.iter(|| LightPass::build(&scene, &coarse, h).unwrap())
    });
    let settings = RenderSettings {
        width: 128,
        height: 128,
        spp: 1,
        ..RenderSettings::default()
    };
    let pass =
        LightPass::build(&scene, &settings.light_grid, step_length(&scene, &settings)).unwrap();
    g.bench_function("eye_pass_128x128", |b| {
        b.iter(|| SingleScatter.eye_pass(&scene, &settings, &pass, &|_| {}))
    });
    let general = RenderSettings {
        fast_march: false,
        ..settings
    };
    g.bench_function("eye_pass_128x128_general_march", |b| {
        b.iter(|| SingleScatter.eye_pass(&scene, &general, &pass, &|_| {}))
    });
    g.bench_function("render_128x128_both_passes", |b| {
        b.iter(|| {
            Integrator::SingleScatter(SingleScatter)
                .render(&scene, &settings, &|_| {})
                .unwrap()
        })
    });
    g.finish();
}

fn p1_solve(c: &mut Criterion) {
    let scene = bench_scene();
    let pass = LightPass::build(&scene, &LightGridSettings::default(), 0.5 / 128.0).unwrap();
    let mut g = c.benchmark_group("p1");
    g.sample_size(10);
    g.bench_function("solve_64x64x32_exact_second_order", |b| {
        b.iter(|| P1::default().solve(&scene, &pass).unwrap())
    });
    let paper = P1::new(P1Options {
        exact_orders: 1,
        ..P1Options::default()
    })
    .unwrap();
    g.bench_function("solve_64x64x32_paper", |b| {
        b.iter(|| paper.solve(&scene, &pass).unwrap())
    });
    g.finish();
}

criterion_group!(benches, passes, p1_solve);
criterion_main!(benches);
