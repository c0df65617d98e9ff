//! The resolutions the renderer chooses itself follow their budgets
//! (`render.light_grid_budget`, `render.p1_budget`): the automatic light grids and P1
//! grid are coarsened to fit, an explicit resolution that does not fit is an error
//! naming its key and the budget, and large or thin grids render with the defaults in
//! every integrator. A `step_length` far below the voxel is refused.

use glam::Vec3;
use voltrace_core::grid::SparseGridBuilder;
use voltrace_core::{Bounds3, DenseGrid, DensityGrid, PhaseFunction};
use voltrace_media::{Camera, DirectionalLight, GridMedium, Light, Medium, PointLight, Projection};
use voltrace_render::{
    Integrator, LightGridSettings, LightPass, P1Options, PathTracer, RenderError, RenderSettings,
    Scene, SingleScatter, DEFAULT_LIGHT_GRID_BUDGET, P1, P1_CELL_BUDGET,
};

fn sun() -> Light {
    Light::Directional(DirectionalLight {
        direction: Vec3::new(0.6, -0.3, 0.74).normalize(),
        irradiance: Vec3::ONE,
        cos_half_angle: 1.0,
    })
}

/// `density` in a scene with a sun, seen from the side by a camera framing `bounds`.
fn scene(density: DensityGrid, lights: Vec<Light>) -> Scene {
    let b = density.bounds();
    let (c, r) = (b.center(), b.extent().length());
    let m = GridMedium::new(
        density,
        4.0 / r,
        Vec3::splat(0.9),
        PhaseFunction::Isotropic,
        None,
    )
    .unwrap();
    Scene {
        media: vec![Medium::Grid(m)],
        lights,
        camera: Camera::new(
            c - Vec3::Y * 2.0 * r,
            c,
            Vec3::Z,
            Projection::Perspective { fov_y: 0.6 },
            1.0,
        )
        .unwrap(),
        background: Vec3::ZERO,
        surfaces: Default::default(),
    }
}

fn dense_cube(n: usize) -> DensityGrid {
    let b = Bounds3::new(Vec3::ZERO, Vec3::splat(1.0));
    DenseGrid::from_fn([n, n, n], b, |p| (1.0 - 2.0 * (p - 0.5).length()).max(0.0))
        .unwrap()
        .into()
}

fn settings(size: usize) -> RenderSettings {
    RenderSettings {
        width: size,
        height: size,
        spp: 1,
        ..RenderSettings::default()
    }
}

/// Renders `scene` with `integrator` and the default settings but the image size.
fn renders(integrator: &Integrator, scene: &Scene, label: &str) {
    let film = integrator
        .render(scene, &settings(8), &|_| {})
        .unwrap_or_else(|e| panic!("{label}: {}: {e}", integrator.name()));
    assert!(
        film.rgb.iter().all(|c| c.is_finite()) && film.rgb.iter().any(|c| c.x > 0.0),
        "{label}: {} rendered nothing",
        integrator.name()
    );
}

fn every_integrator() -> [Integrator; 3] {
    [
        Integrator::SingleScatter(SingleScatter),
        Integrator::P1(P1::default()),
        Integrator::Path(PathTracer::default()),
    ]
}

#[test]
fn automatic_light_grids_share_the_budget_and_explicit_ones_over_it_are_errors() {
    let point = Light::Point(PointLight {
        position: Vec3::new(0.5, -1.0, 1.5),
        intensity: Vec3::ONE,
    });
    let s = scene(dense_cube(96), vec![sun(), point]);
    let budget = 1 << 18;
    let lg = LightGridSettings {
        budget,
        ..LightGridSettings::default()
    };
    let pass = LightPass::build(&s, &lg, 0.01).unwrap();
    // One voxel a cell would be 97^3 = 912 673 nodes for the point light's grid and
    // more for the sun's light-aligned one: both coarsened to their half of the budget.
    for g in &pass.grids[0] {
        assert!(g.nodes() <= budget / 2, "{} nodes", g.nodes());
        assert!(
            g.nodes() >= budget / 4,
            "coarsened too far: {} nodes",
            g.nodes()
        );
    }
    assert!(pass.coarsened > 1.9, "{}", pass.coarsened);
    // The default budget leaves this grid as it is.
    let pass = LightPass::build(&s, &LightGridSettings::default(), 0.01).unwrap();
    assert_eq!(pass.coarsened, 1.0);
    assert_eq!(pass.grids[0][1].nodes(), 97 * 97 * 97);
    // Explicit resolutions that do not fit name their key and the budget.
    for (lg, key) in [
        (
            LightGridSettings {
                scale: Some(1.0),
                ..lg
            },
            "render.light_grid_scale",
        ),
        (
            LightGridSettings {
                resolution: Some([96, 96, 96]),
                ..lg
            },
            "render.light_grid_resolution",
        ),
    ] {
        match LightPass::build(&s, &lg, 0.01) {
            Err(RenderError::Settings { key: k, message }) => {
                assert_eq!(k, key);
                assert!(message.contains("render.light_grid_budget"), "{message}");
            }
            other => panic!("{key}: {:?}", other.map(|p| p.coarsened)),
        }
    }
}

#[test]
fn the_automatic_p1_grid_fits_its_budget_and_an_explicit_one_over_it_is_an_error() {
    let s = scene(dense_cube(96), vec![sun()]);
    let Medium::Grid(m) = &s.media[0] else {
        unreachable!()
    };
    // p1_grid_scale 0.5 would be 48^3 = 110 592 cells.
    assert_eq!(P1::default().dims(m).unwrap(), [48, 48, 48]);
    let small = P1Options {
        budget: 1 << 15,
        ..P1Options::default()
    };
    let dims = P1::new(small).unwrap().dims(m).unwrap();
    let cells: usize = dims.iter().product();
    assert!((1 << 13..=1 << 15).contains(&cells), "{dims:?}");
    // The summary's "coarsened from": the grid before the budget, only where it acted.
    assert_eq!(
        P1::new(small).unwrap().coarsened_from(m),
        Some([48, 48, 48])
    );
    assert_eq!(P1::default().coarsened_from(m), None);
    for (options, key) in [
        (
            P1Options {
                grid_scale: Some(0.5),
                ..small
            },
            "render.p1_grid_scale",
        ),
        (
            P1Options {
                resolution: Some([40, 40, 40]),
                ..small
            },
            "render.p1_resolution",
        ),
    ] {
        match P1::new(options).unwrap().dims(m) {
            Err(RenderError::Settings { key: k, message }) => {
                assert_eq!(k, key);
                assert!(message.contains("render.p1_budget"), "{message}");
            }
            other => panic!("{key}: {other:?}"),
        }
    }
}

#[test]
fn a_512_cubed_sparse_grid_renders_with_the_defaults_in_every_integrator() {
    // A 512^3 index box with a small active region (8 x 8 x 8 bricks of 8^3 voxels).
    let bounds = Bounds3::new(Vec3::ZERO, Vec3::ONE);
    let mut b = SparseGridBuilder::new([512, 512, 512], bounds, 0.0, [0; 3]).unwrap();
    for i in 0..8 {
        for j in 0..8 {
            for k in 0..8 {
                b.fill([28 + i, 28 + j, 28 + k], 1.0).unwrap();
            }
        }
    }
    let mut s = scene(b.build().unwrap().into(), vec![sun()]);
    // Framing the active region, 0.125 across about the centre.
    s.camera = Camera::new(
        Vec3::new(0.5, -0.5, 0.5),
        Vec3::splat(0.5),
        Vec3::Z,
        Projection::Perspective { fov_y: 0.15 },
        1.0,
    )
    .unwrap();
    if let Medium::Grid(m) = &mut s.media[0] {
        m.kappa = 40.0;
    }
    let pass = LightPass::build(&s, &LightGridSettings::default(), 0.01).unwrap();
    assert!(pass.grids[0][0].nodes() <= DEFAULT_LIGHT_GRID_BUDGET);
    let Medium::Grid(m) = &s.media[0] else {
        unreachable!()
    };
    let cells: usize = P1::default().dims(m).unwrap().iter().product();
    assert!(cells <= P1_CELL_BUDGET, "{cells}");
    for i in every_integrator() {
        renders(&i, &s, "512^3 sparse");
    }
}

#[test]
fn a_thin_grid_renders_with_the_defaults_in_every_integrator() {
    // 1 x 5000 x 1 voxels (a needle): the light-aligned grid at the finest spacing
    // would hold about 10^13 nodes.
    let b = Bounds3::new(Vec3::ZERO, Vec3::new(0.02, 100.0, 0.02));
    let g = DenseGrid::from_fn([1, 5000, 1], b, |p| 0.5 + 0.5 * (p.y * 0.3).sin()).unwrap();
    let mut s = scene(g.into(), vec![sun()]);
    // Look at the needle from the side, across its length.
    s.camera = Camera::new(
        Vec3::new(3.0, 50.0, 0.01),
        Vec3::new(0.01, 50.0, 0.01),
        Vec3::Z,
        Projection::Orthographic { height: 0.1 },
        1.0,
    )
    .unwrap();
    let Medium::Grid(m) = &mut s.media[0] else {
        unreachable!()
    };
    m.kappa = 100.0;
    let pass = LightPass::build(&s, &LightGridSettings::default(), 0.001).unwrap();
    assert!(pass.coarsened > 1.0, "{}", pass.coarsened);
    for i in every_integrator() {
        renders(&i, &s, "1 x 5000 x 1");
    }
}

#[test]
fn a_step_length_far_below_the_voxel_is_an_error_naming_it() {
    // 1e-12 would march 10^10 steps a voxel (a hang); a thousandth of a voxel is the
    // bound `render.step` has.
    let s = scene(dense_cube(16), vec![sun()]);
    for integrator in [
        Integrator::SingleScatter(SingleScatter),
        Integrator::P1(P1::default()),
    ] {
        let tiny = RenderSettings {
            step_length: Some(1e-12),
            ..settings(4)
        };
        match integrator.render(&s, &tiny, &|_| {}) {
            Err(RenderError::Settings { key, message }) => {
                assert_eq!(key, "render.step_length", "{message}");
                assert!(
                    message.starts_with("1e-12: below a thousandth"),
                    "{message}"
                );
            }
            other => panic!("{}: {:?}", integrator.name(), other.map(|f| f.width)),
        }
        // A thousandth of the voxel (1/16) renders.
        let fine = RenderSettings {
            step_length: Some(0.25 / 16.0),
            ..settings(4)
        };
        assert!(integrator.render(&s, &fine, &|_| {}).is_ok());
    }
    // A rod 1e4 long at a thousandth of its voxel: 1.6e8 steps along it, more than a
    // ray may take (the march would cut them coarser than asked).
    let rod = DenseGrid::constant(1.0, Bounds3::new(Vec3::ZERO, Vec3::new(1e4, 1.0, 1.0))).unwrap();
    let s = scene(rod.into(), vec![sun()]);
    let finest = RenderSettings {
        step: 0.001,
        ..settings(4)
    };
    match Integrator::SingleScatter(SingleScatter).render(&s, &finest, &|_| {}) {
        Err(RenderError::Settings { key, message }) => {
            assert_eq!(key, "render.step", "{message}");
            assert!(
                message.contains("more than the 1e7 a ray may take"),
                "{message}"
            );
        }
        other => panic!("{:?}", other.map(|f| f.width)),
    }
}
