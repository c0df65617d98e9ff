//! The P1 (diffusion) integrator: solvers agree, it reports convergence, it adds light to
//! single scattering, plain P1 matches the closed-form diffusion solution of a slab, the
//! swept second order matches path tracing at two bounces, and in the diffusive regime
//! (a thick slab at albedo 0.99) it lands within its known approximation error of the
//! path-traced reference.

use crate::common;

use glam::Vec3;
use voltrace_core::{Bounds3, DenseGrid, PhaseFunction};
use voltrace_media::{Camera, DirectionalLight, GridMedium, Light, Medium, Projection};
use voltrace_render::{
    Film, FluxLimiter, Integrator, LightGridSettings, LightPass, P1Options, P1Solver, PathTracer,
    RenderError, RenderSettings, Scene, SingleScatter, P1,
};

fn slab_scene(albedo: f32) -> Scene {
    let g = DenseGrid::constant(
        1.0,
        Bounds3::new(Vec3::new(-40.0, -40.0, -40.0), Vec3::new(40.0, 40.0, 0.0)),
    )
    .unwrap();
    let m = GridMedium::new(
        g.into(),
        1.0,
        Vec3::splat(albedo),
        PhaseFunction::Isotropic,
        None,
    )
    .unwrap();
    let d = Vec3::new(0.0, 0.6, -0.8);
    let camera = Camera::new(
        -d * 2.0,
        Vec3::ZERO,
        Vec3::Y,
        Projection::Orthographic { height: 0.5 },
        1.0,
    )
    .unwrap();
    let sun = Light::Directional(DirectionalLight {
        direction: Vec3::new(0.8, 0.0, 0.6),
        irradiance: Vec3::ONE,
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

fn settings() -> RenderSettings {
    RenderSettings {
        width: 8,
        height: 8,
        spp: 1,
        light_grid: LightGridSettings {
            resolution: Some([24, 24, 64]),
            ..Default::default()
        },
        ..Default::default()
    }
}

fn p1(solver: P1Solver) -> P1 {
    P1::new(P1Options {
        solver,
        resolution: Some([24, 24, 64]),
        ..P1Options::default()
    })
    .unwrap()
}

fn mean(f: &Film) -> f64 {
    f.rgb.iter().map(|c| c.x as f64).sum::<f64>() / f.rgb.len() as f64
}

#[test]
fn thick_slab_at_albedo_099_is_within_three_percent_of_the_reference() {
    let scene = slab_scene(0.99);
    let (film, stats) = Integrator::P1(p1(P1Solver::ConjugateGradient))
        .render_with_stats(&scene, &settings(), &|_| {})
        .unwrap();
    let (iterations, residual) = stats.solver.unwrap();
    assert!(
        residual <= 1e-5 && iterations > 1,
        "{iterations} iterations, residual {residual}"
    );
    let reference = Integrator::Path(PathTracer::default())
        .render(
            &scene,
            &RenderSettings {
                spp: 2048,
                seed: 2,
                ..settings()
            },
            &|_| {},
        )
        .unwrap();
    let (got, want) = (mean(&film), mean(&reference));
    let se = (reference
        .variance
        .unwrap()
        .iter()
        .map(|v| v.x as f64)
        .sum::<f64>())
    .sqrt()
        / 64.0;
    // Diffusion theory is an approximation (docs/ACCURACY.md): with the second order
    // exact, measured 0.4% low here (0.1481 against 0.1486 +- 0.0008); the paper's
    // method, diffusion from the second order on, 4.5% low.
    assert!(se < 0.01 * want, "reference resolved to 1%: {se}");
    assert!(
        (got - want).abs() < 4.0 * se + 0.03 * want,
        "p1 {got}, path {want} +- {se}"
    );
    let paper = Integrator::P1(
        P1::new(P1Options {
            exact_orders: 1,
            ..*p1(P1Solver::ConjugateGradient).options()
        })
        .unwrap(),
    )
    .render(&scene, &settings(), &|_| {})
    .unwrap();
    let paper = mean(&paper);
    assert!(
        ((paper - want) / want).abs() < 0.10 && (paper - want).abs() > (got - want).abs(),
        "paper's method {paper}, exact second order {got}, path {want} +- {se}"
    );
    // And single scattering alone misses most of it.
    let ss = Integrator::SingleScatter(SingleScatter)
        .render(&scene, &settings(), &|_| {})
        .unwrap();
    assert!(
        mean(&ss) < 0.5 * want,
        "single scattering {} vs {want}",
        mean(&ss)
    );
}

#[test]
fn conjugate_gradient_and_sor_find_the_same_field() {
    let scene = slab_scene(0.9);
    let cg = Integrator::P1(
        P1::new(P1Options {
            tolerance: 1e-8,
            ..*p1(P1Solver::ConjugateGradient).options()
        })
        .unwrap(),
    )
    .render(&scene, &settings(), &|_| {})
    .unwrap();
    let sor = Integrator::P1(
        P1::new(P1Options {
            tolerance: 1e-8,
            max_iterations: 20_000,
            ..*p1(P1Solver::Sor).options()
        })
        .unwrap(),
    )
    .render(&scene, &settings(), &|_| {})
    .unwrap();
    let (a, b) = (mean(&cg), mean(&sor));
    assert!(((a - b) / a).abs() < 1e-4, "cg {a} sor {b}");
}

#[test]
fn p1_adds_light_to_single_scattering_and_reports_non_convergence() {
    let scene = slab_scene(0.9);
    let ss = Integrator::SingleScatter(SingleScatter)
        .render(&scene, &settings(), &|_| {})
        .unwrap();
    let ms = Integrator::P1(p1(P1Solver::ConjugateGradient))
        .render(&scene, &settings(), &|_| {})
        .unwrap();
    for (a, b) in ms.rgb.iter().zip(&ss.rgb) {
        assert!(a.x >= b.x && a.x.is_finite());
    }
    let e = Integrator::P1(
        P1::new(P1Options {
            max_iterations: 3,
            ..*p1(P1Solver::ConjugateGradient).options()
        })
        .unwrap(),
    )
    .render(&scene, &settings(), &|_| {})
    .unwrap_err();
    assert!(
        matches!(
            e,
            RenderError::Settings {
                key: "render.p1_max_iterations",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("stopped after 3 iterations"), "{e}");
}

#[test]
fn perturbation_series_sums_to_the_direct_solve() {
    // A box three mean free paths across: the series in beta = 1 - w converges.
    let g = DenseGrid::constant(1.0, Bounds3::new(Vec3::ZERO, Vec3::splat(3.0))).unwrap();
    let m = GridMedium::new(
        g.into(),
        1.0,
        Vec3::splat(0.9),
        PhaseFunction::HenyeyGreenstein { g: 0.3 },
        None,
    )
    .unwrap();
    let camera = Camera::new(
        Vec3::new(1.5, -4.0, 1.5),
        Vec3::splat(1.5),
        Vec3::Z,
        Projection::Perspective { fov_y: 0.8 },
        1.0,
    )
    .unwrap();
    let sun = Light::Directional(DirectionalLight {
        direction: Vec3::new(0.3, -0.4, 0.87).normalize(),
        irradiance: Vec3::ONE,
        cos_half_angle: 1.0,
    });
    let scene = Scene {
        media: vec![Medium::Grid(m)],
        lights: vec![sun],
        camera,
        background: Vec3::ZERO,
        surfaces: Default::default(),
    };
    let s = RenderSettings {
        width: 8,
        height: 8,
        spp: 1,
        ..Default::default()
    };
    let base = P1::new(P1Options {
        tolerance: 1e-9,
        resolution: Some([16, 16, 16]),
        flux_limiter: FluxLimiter::None,
        ..P1Options::default()
    })
    .unwrap();
    let direct = Integrator::P1(base).render(&scene, &s, &|_| {}).unwrap();
    let series = Integrator::P1(
        P1::new(P1Options {
            series_order: Some(40),
            ..*base.options()
        })
        .unwrap(),
    )
    .render(&scene, &s, &|_| {})
    .unwrap();
    let low = Integrator::P1(
        P1::new(P1Options {
            series_order: Some(1),
            ..*base.options()
        })
        .unwrap(),
    )
    .render(&scene, &s, &|_| {})
    .unwrap();
    let (a, b, c) = (mean(&direct), mean(&series), mean(&low));
    assert!(((a - b) / a).abs() < 1e-4, "direct {a}, series {b}");
    assert!(
        ((a - c) / a).abs() > 10.0 * ((a - b) / a).abs(),
        "order 1 ({c}) is further off than order 40 ({b})"
    );
    // A thick slab at albedo 0.9: the series diverges and says so.
    let e = Integrator::P1(
        P1::new(P1Options {
            series_order: Some(30),
            ..*p1(P1Solver::ConjugateGradient).options()
        })
        .unwrap(),
    )
    .render(&slab_scene(0.9), &settings(), &|_| {})
    .unwrap_err();
    assert!(e.to_string().contains("diverges"), "{e}");
}

#[test]
fn p1_on_a_porous_forward_scattering_cloud_is_within_its_documented_error() {
    // A shaped noise cloud with empty pores and g = 0.3 (the demo's medium, smaller):
    // where phi vanishes the limiter must not decouple cells (it once gave 1e28), and
    // the default is as accurate as on the benchmark cloud.
    let dims = [48, 48, 24];
    let params = voltrace_gen::CloudParams {
        dims,
        beta: 3.4,
        seed: 7,
        envelope_radii: [0.85, 0.7, 0.75],
        envelope_weight: 2.4,
        noise_weight: 0.5,
        threshold: 0.9,
        edge_fade: 0.15,
        ..Default::default()
    };
    let grid = DenseGrid::new(
        dims,
        voltrace_gen::cloud(&params).unwrap(),
        Bounds3::new(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.5)),
    )
    .unwrap();
    let m = GridMedium::new(
        grid.into(),
        48.0,
        Vec3::splat(0.95),
        PhaseFunction::HenyeyGreenstein { g: 0.3 },
        None,
    )
    .unwrap();
    let camera = Camera::new(
        Vec3::new(0.5, -1.25, 0.36),
        Vec3::new(0.5, 0.5, 0.2),
        Vec3::Z,
        Projection::Perspective { fov_y: 0.6 },
        1.0,
    )
    .unwrap();
    let sun = Light::Directional(DirectionalLight {
        direction: Vec3::new(-0.6, -0.45, 0.65).normalize(),
        irradiance: Vec3::splat(14.0),
        cos_half_angle: 1.0,
    });
    let scene = Scene {
        media: vec![Medium::Grid(m)],
        lights: vec![sun],
        camera,
        background: Vec3::ZERO,
        surfaces: Default::default(),
    };
    let s = RenderSettings {
        width: 32,
        height: 18,
        spp: 1,
        ..Default::default()
    };
    let path = Integrator::Path(PathTracer::default())
        .render(&scene, &RenderSettings { spp: 512, ..s }, &|_| {})
        .unwrap();
    let max = |f: &Film| f.rgb.iter().map(|c| c.max_element()).fold(0.0f32, f32::max);
    let variance = path.variance.as_ref().unwrap();
    let n = path.rgb.len() as f64;
    // The reference's standard error: of its mean, and as a relative RMSE over pixels.
    let mean_se = variance.iter().map(|v| v.x as f64).sum::<f64>().sqrt() / n;
    let ref_square: f64 = path.rgb.iter().map(|c| (c.x as f64).powi(2)).sum();
    let noise = (variance.iter().map(|v| v.x as f64).sum::<f64>() / ref_square).sqrt();
    // P1's own error: the relative RMSE against the reference, less the reference's noise.
    let error = |p1: &Film| {
        let se: f64 = p1
            .rgb
            .iter()
            .zip(&path.rgb)
            .map(|(a, b)| ((a.x - b.x) as f64).powi(2))
            .sum();
        (se / ref_square - noise * noise).max(0.0).sqrt()
    };
    // Measured against 512 spp (noise 5.5%): the sum limiter (the default) 2.1% low in
    // the mean and 7.6% relative RMSE, as on the benchmark cloud (docs/ACCURACY.md: 7.2%,
    // within the 10% target); Levermore-Pomraning 6.8% low and 9.8%.
    for (flux_limiter, mean_bias, rmse) in [
        (FluxLimiter::Sum, 0.03, 0.10),
        (FluxLimiter::LevermorePomraning, 0.08, 0.15),
    ] {
        let p1 = Integrator::P1(
            P1::new(P1Options {
                flux_limiter,
                ..P1Options::default()
            })
            .unwrap(),
        )
        .render(&scene, &s, &|_| {})
        .unwrap();
        // The brightest pixel is lit directly (measured: p1 within 0.1% of path there);
        // a limiter that decouples cells overshoots by orders of magnitude.
        assert!(
            max(&p1) < 1.05 * max(&path),
            "{flux_limiter:?}: p1 max {} vs path max {}",
            max(&p1),
            max(&path)
        );
        let (a, b) = (mean(&p1), mean(&path));
        assert!(
            (a - b).abs() < mean_bias * b + 4.0 * mean_se,
            "{flux_limiter:?}: p1 mean {a} vs path {b} +- {mean_se}"
        );
        let e = error(&p1);
        assert!(
            e < rmse,
            "{flux_limiter:?}: relative RMSE {e} beyond the reference's noise {noise}"
        );
    }
}

/// A slab 4 mean free paths thick (sigma_t = 1, albedo 0.9, isotropic), 24 x 24 wide,
/// lit from straight above (irradiance 1): far from the side faces the field is the 1D
/// diffusion solution -D phi'' + sigma_a phi = sigma_s exp(z - Z), D = 1/3, with
/// Marshak's phi -+ 2 D phi' = 0 at z = 0 and z = Z. Measured: 5e-4 of the peak for
/// phi and E_z on 64 cells (the tolerances below are 0.3% and 0.5%; Marshak's 2D taken
/// as 4D, or a missing half-cell, moves the faces' phi by several percent).
fn slab_1d_scene() -> Scene {
    let g = DenseGrid::constant(
        1.0,
        Bounds3::new(Vec3::new(-12.0, -12.0, 0.0), Vec3::new(12.0, 12.0, 4.0)),
    )
    .unwrap();
    let m = GridMedium::new(
        g.into(),
        1.0,
        Vec3::splat(0.9),
        PhaseFunction::Isotropic,
        None,
    )
    .unwrap();
    let camera = Camera::new(
        Vec3::new(0.0, 0.0, 10.0),
        Vec3::ZERO,
        Vec3::Y,
        Projection::Orthographic { height: 1.0 },
        1.0,
    )
    .unwrap();
    Scene {
        media: vec![Medium::Grid(m)],
        lights: vec![Light::Directional(DirectionalLight {
            direction: Vec3::Z,
            irradiance: Vec3::ONE,
            cos_half_angle: 1.0,
        })],
        camera,
        background: Vec3::ZERO,
        surfaces: Default::default(),
    }
}

#[test]
fn plain_p1_matches_the_closed_form_diffusion_solution_of_a_slab() {
    let scene = slab_1d_scene();
    let pass = LightPass::build(
        &scene,
        &LightGridSettings {
            resolution: Some([8, 8, 128]),
            ..Default::default()
        },
        0.02,
    )
    .unwrap();
    let (zmax, sigma_a, sigma_s, d) = (4.0f64, 0.1f64, 0.9f64, 1.0f64 / 3.0);
    let l = (d / sigma_a).sqrt();
    // phi = A e^(z - Z) + B e^(z / L) + C e^(-z / L).
    let a = sigma_s / (sigma_a - d);
    // Marshak at z = 0 (phi - 2 D phi' = 0) and z = Z (phi + 2 D phi' = 0).
    let (m11, m12, r1) = (
        1.0 - 2.0 * d / l,
        1.0 + 2.0 * d / l,
        -a * (-zmax).exp() * (1.0 - 2.0 * d),
    );
    let (m21, m22, r2) = (
        (zmax / l).exp() * (1.0 + 2.0 * d / l),
        (-zmax / l).exp() * (1.0 - 2.0 * d / l),
        -a * (1.0 + 2.0 * d),
    );
    let det = m11 * m22 - m12 * m21;
    let (b, c) = ((r1 * m22 - m12 * r2) / det, (m11 * r2 - m21 * r1) / det);
    let phi = |z: f64| a * (z - zmax).exp() + b * (z / l).exp() + c * (-z / l).exp();
    let flux =
        |z: f64| -d * (a * (z - zmax).exp() + b / l * (z / l).exp() - c / l * (-z / l).exp());
    for solver in [P1Solver::Multigrid, P1Solver::ConjugateGradient] {
        let sol = P1::new(P1Options {
            solver,
            tolerance: 1e-9,
            resolution: Some([24, 24, 64]),
            flux_limiter: FluxLimiter::None,
            // All orders by diffusion, as the closed form has them.
            exact_orders: 1,
            ..P1Options::default()
        })
        .unwrap()
        .solve(&scene, &pass)
        .unwrap();
        let phi_max = (0..64)
            .map(|k| phi((k as f64 + 0.5) / 16.0))
            .fold(0.0, f64::max);
        let flux_max = (0..64)
            .map(|k| flux((k as f64 + 0.5) / 16.0).abs())
            .fold(0.0, f64::max);
        let (mut worst_phi, mut worst_flux) = (0.0f64, 0.0f64);
        for k in 0..64 {
            let z = (k as f64 + 0.5) / 16.0;
            let f = sol.sample(Vec3::new(0.0, 0.0, z as f32))[0];
            worst_phi = worst_phi.max((f.x as f64 - phi(z)).abs() / phi_max);
            if (1..63).contains(&k) {
                worst_flux = worst_flux.max((f.w as f64 - flux(z)).abs() / flux_max);
            }
            let (want, got) = (phi(z), f.x as f64);
            assert!(
                (got - want).abs() < 0.003 * phi_max,
                "{solver:?}: phi({z}) = {got}, closed form {want}"
            );
            // Central differences away from the faces.
            if (1..63).contains(&k) {
                let (want, got) = (flux(z), f.w as f64);
                assert!(
                    (got - want).abs() < 0.005 * flux_max,
                    "{solver:?}: E_z({z}) = {got}, closed form {want}"
                );
            }
        }
        eprintln!(
            "{solver:?}: worst |phi - closed form| {worst_phi:.2e} of max phi, \
             |E_z - closed form| {worst_flux:.2e} of max |E_z|"
        );
    }
}

#[test]
fn p1_field_does_not_depend_on_the_thread_count() {
    let dims = [32, 32, 16];
    let params = voltrace_gen::CloudParams {
        dims,
        seed: 3,
        threshold: 0.9,
        ..Default::default()
    };
    let grid = DenseGrid::new(
        dims,
        voltrace_gen::cloud(&params).unwrap(),
        Bounds3::new(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.5)),
    )
    .unwrap();
    let mut scene = slab_1d_scene();
    scene.media = vec![Medium::Grid(
        GridMedium::new(
            grid.into(),
            64.0,
            Vec3::splat(0.99),
            PhaseFunction::Isotropic,
            None,
        )
        .unwrap(),
    )];
    scene.lights = vec![Light::Directional(DirectionalLight {
        direction: Vec3::new(1.0, -0.5, 1.0).normalize(),
        irradiance: Vec3::splat(3.0),
        cos_half_angle: 1.0,
    })];
    let pass = LightPass::build(&scene, &LightGridSettings::default(), 0.01).unwrap();
    let solve = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let sol = pool.install(|| {
            P1::new(P1Options {
                resolution: Some([32, 32, 16]),
                ..P1Options::default()
            })
            .unwrap()
            .solve(&scene, &pass)
            .unwrap()
        });
        let values: Vec<[f32; 4]> = (0..2000)
            .map(|i| {
                let t = i as f32 * 0.618;
                let p = Vec3::new(t.fract(), (t * 1.7).fract(), 0.5 * (t * 2.3).fract());
                sol.sample(p)[0].to_array()
            })
            .collect();
        (values, sol.iterations)
    };
    let one = solve(1);
    assert!(one.1 > 1);
    for threads in [2, 3] {
        assert!(solve(threads) == one, "{threads} threads differ from one");
    }
}

#[test]
fn sparse_densities_get_a_p1_grid_in_proportion_to_their_bricks() {
    use voltrace_core::grid::SparseGridBuilder;
    // A 512^3 box with 8 active bricks: p1_grid_scale 0.5 would give 256^3 cells (134 MB
    // a field); the automatic grid is capped at the floor of 2^18 cells instead.
    let bounds = Bounds3::new(Vec3::ZERO, Vec3::ONE);
    let mut b = SparseGridBuilder::new([512, 512, 512], bounds, 0.0, [0; 3]).unwrap();
    for i in 0..8 {
        b.fill([28 + i, 32, 32], 1.0).unwrap();
    }
    let m = GridMedium::new(
        b.build().unwrap().into(),
        200.0,
        Vec3::splat(0.99),
        PhaseFunction::Isotropic,
        None,
    )
    .unwrap();
    let mut scene = slab_scene(0.99);
    scene.media = vec![Medium::Grid(m)];
    let pass = LightPass::build(
        &scene,
        &LightGridSettings {
            resolution: Some([32, 32, 32]),
            ..Default::default()
        },
        0.01,
    )
    .unwrap();
    let sol = P1::default().solve(&scene, &pass).unwrap();
    let [nx, ny, nz] = sol.dims();
    let nodes = (nx + 1) * (ny + 1) * (nz + 1);
    assert!(
        nodes <= 64 * 64 * 64 && nx == ny && ny == nz && nx >= 56,
        "{:?}",
        sol.dims()
    );
    assert!(sol.residual <= 1e-5, "solved: residual {}", sol.residual);
    // An explicit resolution is honoured
    let explicit = P1::new(P1Options {
        resolution: Some([20, 24, 28]),
        ..P1Options::default()
    })
    .unwrap();
    assert_eq!(explicit.solve(&scene, &pass).unwrap().dims(), [20, 24, 28]);
}

/// The blob of the path tracer's tests with a chosen phase function, lit by a sun and
/// a lamp beside it.
fn blob_scene(phase: PhaseFunction) -> Scene {
    Scene {
        media: vec![common::blob_medium_with(phase)],
        lights: vec![
            Light::Directional(DirectionalLight {
                direction: Vec3::new(0.714, 0.0, 0.7),
                irradiance: Vec3::ONE,
                cos_half_angle: 1.0,
            }),
            Light::Point(voltrace_media::PointLight {
                position: Vec3::new(0.9, 0.2, 0.8),
                intensity: Vec3::splat(0.3),
            }),
        ],
        camera: common::blob_camera(),
        background: Vec3::ZERO,
        surfaces: Default::default(),
    }
}

/// Orders 1 and 2 from the sweeps (no diffusion), path tracing to 1 and to 2 bounces,
/// and path's standard error at 2, as image means.
fn two_orders(scene: &Scene) -> (f64, f64, f64, f64) {
    let settings = RenderSettings {
        width: 12,
        height: 12,
        spp: 64,
        step: 0.25,
        min_transmittance: 0.0,
        ..Default::default()
    };
    let swept = Integrator::P1(
        P1::new(P1Options {
            diffusion: false,
            // The phase function itself: the orders are then those of path.
            delta_scaling: false,
            ..P1Options::default()
        })
        .unwrap(),
    )
    .render(scene, &settings, &|_| {})
    .unwrap();
    let path = |depth: u32| {
        Integrator::Path(PathTracer {
            max_depth: Some(depth),
            ..PathTracer::default()
        })
        .render(
            scene,
            &RenderSettings {
                spp: 8192,
                seed: 3,
                ..settings
            },
            &|_| {},
        )
        .unwrap()
    };
    let (two, one) = (path(2), path(1));
    let se = two
        .variance
        .as_ref()
        .unwrap()
        .iter()
        .map(|v| v.x as f64)
        .sum::<f64>()
        .sqrt()
        / 144.0;
    (mean(&swept), mean(&one), mean(&two), se)
}

#[test]
fn the_swept_second_order_matches_path_tracing_at_two_bounces() {
    // Isotropic scattering: the sweeps' second order is exact but for discretisation
    // (measured: 0.01992 against 0.01994 +- 0.00005, 0.4% of the second order).
    let (swept, one, two, se) = two_orders(&blob_scene(PhaseFunction::Isotropic));
    let second = two - one;
    eprintln!("isotropic: swept {swept:.5}, path 1 bounce {one:.5}, 2 bounces {two:.5} +- {se:.5}");
    assert!(
        second > 0.2 * two,
        "the second order matters here: {second} of {two}"
    );
    assert!(se < 0.02 * second, "reference resolved: {se}");
    assert!(
        (swept - two).abs() < 4.0 * se + 0.03 * second,
        "orders 1 + 2: swept {swept}, path {two} +- {se} (second order {second})"
    );
    // Forward scattering (and the lamp's light arriving from a different direction in
    // every cell), without delta scaling: the last scattering toward the eye sees L1
    // through its moments to degree 3.
    let (swept, one, two, se) = two_orders(&blob_scene(PhaseFunction::HenyeyGreenstein { g: 0.4 }));
    let second = two - one;
    eprintln!("g = 0.4: swept {swept:.5}, path 1 bounce {one:.5}, 2 bounces {two:.5} +- {se:.5}");
    // Measured 0.5% of the second order (0.01324 against 0.01322 +- 0.00004).
    assert!(
        (swept - two).abs() < 4.0 * se + 0.03 * second,
        "orders 1 + 2, g = 0.4: swept {swept}, path {two} +- {se} (second order {second})"
    );
}

#[test]
fn a_cancelled_solve_stops_at_once_with_an_error_saying_so() {
    let scene = slab_scene(0.99);
    let pass = LightPass::build(&scene, &LightGridSettings::default(), 0.05).unwrap();
    let cancel = std::sync::atomic::AtomicBool::new(true);
    // The default sweeps the exact second order first, and stops there; with the first
    // order alone exact, the diffusion solve comes first.
    let sweeps_only_first = P1::new(P1Options {
        exact_orders: 1,
        ..P1Options::default()
    })
    .unwrap();
    for (p1, stage) in [
        (P1::default(), "the P1 sweeps"),
        (sweeps_only_first, "the P1 solve"),
    ] {
        match p1.solve_interruptible(&scene, &pass, &cancel) {
            Err(e @ RenderError::Interrupted(_)) => {
                assert_eq!(
                    e.to_string(),
                    format!("interrupted during {stage}: nothing rendered")
                )
            }
            other => panic!("{:?}", other.map(|s| s.iterations)),
        }
    }
    let never = std::sync::atomic::AtomicBool::new(false);
    assert!(P1::default()
        .solve_interruptible(&scene, &pass, &never)
        .is_ok());
}
