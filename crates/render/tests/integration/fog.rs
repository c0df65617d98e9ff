//! Analytic media and overlapping media against closed forms, in the two-pass renderer
//! and the path tracer: height-fog transmittance along a slanted ray, two overlapping
//! media equal to one with the summed coefficients, and a grid cloud's shadow in fog.

use glam::Vec3;
use voltrace_core::{Bounds3, DenseGrid, PhaseFunction};
use voltrace_media::{
    AnalyticMedium, Camera, DirectionalLight, GridMedium, Light, Medium, Profile, Projection,
};
use voltrace_render::{Film, Integrator, PathTracer, RenderSettings, Scene, SingleScatter};

/// A one-pixel orthographic camera: every sample is (almost) the same ray.
fn pencil(eye: Vec3, dir: Vec3) -> Camera {
    let up = if dir.cross(Vec3::Z).length() > 1e-3 {
        Vec3::Z
    } else {
        Vec3::Y
    };
    Camera::new(
        eye,
        eye + dir,
        up,
        Projection::Orthographic { height: 1e-4 },
        1.0,
    )
    .unwrap()
}

fn render(scene: &Scene, integrator: Integrator, size: usize, spp: usize) -> Film {
    let settings = RenderSettings {
        width: size,
        height: size,
        spp,
        step: 0.25,
        min_transmittance: 0.0,
        ..Default::default()
    };
    integrator.render(scene, &settings, &|_| {}).unwrap()
}

fn path(max_depth: Option<u32>) -> Integrator {
    Integrator::Path(PathTracer {
        max_depth,
        rr_depth: 1000,
        ..PathTracer::default()
    })
}

/// Mean red radiance over the film and its standard error (zero without variance).
fn mean_red(f: &Film) -> (f64, f64) {
    let n = f.rgb.len() as f64;
    let mean = f.rgb.iter().map(|c| c.x as f64).sum::<f64>() / n;
    let se = f.variance.as_ref().map_or(0.0, |v| {
        v.iter().map(|c| c.x as f64).sum::<f64>().sqrt() / n
    });
    (mean, se)
}

const FOG_SIGMA0: f32 = 0.5;
const FOG_H: f32 = 1.3;

fn height_fog(albedo: f32) -> AnalyticMedium {
    AnalyticMedium::new(
        Bounds3::new(Vec3::new(-10.0, -10.0, 0.0), Vec3::new(10.0, 10.0, 5.0)),
        FOG_SIGMA0,
        Profile::Exponential {
            base: 0.0,
            scale_height: FOG_H,
        },
        Vec3::splat(albedo),
        PhaseFunction::Isotropic,
    )
    .unwrap()
}

#[test]
fn height_fog_transmittance_is_the_closed_form_in_every_integrator() {
    // A slanted ray entering the box's x = -10 face at z = 4 and leaving through its
    // floor: with no light and a background of 1, the pixel is exp(-tau).
    let dir = Vec3::new(1.0, 0.1, -0.25).normalize();
    let eye = Vec3::new(-10.0, 0.0, 4.0) - 2.0 * dir;
    let entry_t = (-10.0 - eye.x) / dir.x;
    let exit_t = (0.0 - eye.z) / dir.z;
    // tau = sigma0 H / (-d_z) (exp(-z_exit / H) - exp(-z_entry / H)) along the ray.
    let (z_in, z_out) = (
        (eye.z + entry_t * dir.z) as f64,
        (eye.z + exit_t * dir.z) as f64,
    );
    let h = FOG_H as f64;
    let tau = FOG_SIGMA0 as f64 * h / (-dir.z as f64) * ((-z_out / h).exp() - (-z_in / h).exp());
    let want = (-tau).exp();
    assert!(tau > 1.0 && tau < 4.0, "tau = {tau}: a test that can tell");
    let scene = Scene {
        media: vec![Medium::Analytic(height_fog(0.0))],
        lights: vec![],
        camera: pencil(eye, dir),
        background: Vec3::ONE,
        surfaces: Default::default(),
    };
    let ss = render(&scene, Integrator::SingleScatter(SingleScatter), 1, 1);
    let (got, _) = mean_red(&ss);
    assert!(
        ((got - want) / want).abs() < 1e-4,
        "two-pass: T = {got}, closed form {want}"
    );
    assert!(((1.0 - ss.alpha[0] as f64) - want).abs() < 1e-4 * want);
    let pt = render(&scene, path(None), 1, 40_000);
    let (got, se) = mean_red(&pt);
    assert!(
        (got - want).abs() < 4.0 * se + 1e-4,
        "path: T = {got} +- {se}, closed form {want}"
    );
}

fn sun_from(dir: Vec3, e: f32) -> Light {
    Light::Directional(DirectionalLight {
        direction: dir.normalize(),
        irradiance: Vec3::splat(e),
        cos_half_angle: 1.0,
    })
}

#[test]
fn overlapping_media_equal_one_medium_with_summed_coefficients() {
    // A grid box (sigma 1.5) and an analytic box (sigma 0.5) filling the same region,
    // against one grid with sigma_t 2 and the sigma_s-weighted albedo.
    let bounds = Bounds3::new(Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, 1.0, 1.0));
    let phase = PhaseFunction::HenyeyGreenstein { g: 0.3 };
    let grid = |sigma: f32, albedo: Vec3| {
        let g = DenseGrid::constant(1.0, bounds).unwrap();
        Medium::Grid(GridMedium::new(g.into(), sigma, albedo, phase.clone(), None).unwrap())
    };
    let (a1, a2) = (Vec3::new(0.95, 0.6, 0.3), Vec3::splat(0.4));
    let fog = Medium::Analytic(
        AnalyticMedium::new(bounds, 0.5, Profile::Constant, a2, phase.clone()).unwrap(),
    );
    let summed_albedo = (1.5 * a1 + 0.5 * a2) / 2.0;
    let camera = Camera::new(
        Vec3::new(0.3, -4.0, 1.6),
        Vec3::new(0.0, 0.0, 0.5),
        Vec3::Z,
        Projection::Perspective { fov_y: 0.35 },
        1.0,
    )
    .unwrap();
    let lights = vec![sun_from(Vec3::new(0.4, -0.3, 1.0), 3.0)];
    let pair = Scene {
        media: vec![grid(1.5, a1), fog],
        lights: lights.clone(),
        camera,
        background: Vec3::splat(0.1),
        surfaces: Default::default(),
    };
    let single = Scene {
        media: vec![grid(2.0, summed_albedo)],
        lights,
        camera,
        background: Vec3::splat(0.1),
        surfaces: Default::default(),
    };
    let ss = Integrator::SingleScatter(SingleScatter);
    let (a, _) = mean_red(&render(&pair, ss.clone(), 8, 1));
    let (b, _) = mean_red(&render(&single, ss, 8, 1));
    assert!(
        ((a - b) / b).abs() < 2e-3,
        "two-pass: overlap {a}, summed {b}"
    );
    let (a, sa) = mean_red(&render(&pair, path(None), 8, 256));
    let (b, sb) = mean_red(&render(&single, path(None), 8, 256));
    let se = (sa * sa + sb * sb).sqrt();
    assert!(
        (a - b).abs() < 4.0 * se,
        "path: overlap {a}, summed {b}, se {se}"
    );
    assert!(se < 0.02 * b, "noise {se} too large to tell ({b})");
}

#[test]
fn a_grid_cloud_shadows_analytic_fog() {
    // Fog (sigma 0.3, albedo 1, isotropic) in [-2, 2]^2 x [0, 1]; an opaque-ish grid
    // slab (tau 2) over |x|, |y| < 0.5 at z in [1.2, 1.4]; the sun straight overhead.
    // A pencil ray along +y at x = 0, z = 0.5 sees single scattering
    //   L = E p sigma e^(-sigma 0.5) [ int_0^1.5 + e^-2 int_1.5^2.5 + int_2.5^4 ] e^(-sigma s) ds.
    let sigma = 0.3f32;
    let fog = AnalyticMedium::new(
        Bounds3::new(Vec3::new(-2.0, -2.0, 0.0), Vec3::new(2.0, 2.0, 1.0)),
        sigma,
        Profile::Constant,
        Vec3::ONE,
        PhaseFunction::Isotropic,
    )
    .unwrap();
    let slab = DenseGrid::constant(
        1.0,
        Bounds3::new(Vec3::new(-0.5, -0.5, 1.2), Vec3::new(0.5, 0.5, 1.4)),
    )
    .unwrap();
    let slab =
        GridMedium::new(slab.into(), 10.0, Vec3::ONE, PhaseFunction::Isotropic, None).unwrap();
    let e = 2.0f64;
    let scene = Scene {
        media: vec![Medium::Analytic(fog), Medium::Grid(slab)],
        lights: vec![sun_from(Vec3::Z, e as f32)],
        camera: pencil(Vec3::new(0.0, -3.0, 0.5), Vec3::Y),
        background: Vec3::ZERO,
        surfaces: Default::default(),
    };
    let s = sigma as f64;
    let seg = |a: f64, b: f64| ((-s * a).exp() - (-s * b).exp()) / s;
    let p = 1.0 / (4.0 * std::f64::consts::PI);
    let want = e
        * p
        * s
        * (-s * 0.5).exp()
        * (seg(0.0, 1.5) + (-2.0f64).exp() * seg(1.5, 2.5) + seg(2.5, 4.0));
    let unshadowed = e * p * s * (-s * 0.5).exp() * seg(0.0, 4.0);
    assert!(unshadowed / want > 1.2, "the shadow must matter");
    // The light grid over the fog resolves the shadow's edges to a cell: the error
    // falls with the cell size.
    let two_pass = |scale: f32| {
        let mut settings = RenderSettings {
            width: 1,
            height: 1,
            spp: 1,
            step: 0.25,
            min_transmittance: 0.0,
            ..Default::default()
        };
        settings.light_grid.scale = Some(scale);
        let film = Integrator::SingleScatter(SingleScatter)
            .render(&scene, &settings, &|_| {})
            .unwrap();
        (film.rgb[0].x as f64 - want) / want
    };
    let (coarse, fine) = (two_pass(1.0), two_pass(4.0));
    eprintln!("two-pass relative error: {coarse:.2e} (scale 1), {fine:.2e} (scale 4)");
    assert!(coarse.abs() < 0.015, "two-pass: error {coarse}");
    assert!(
        fine.abs() < 0.4 * coarse.abs() && fine.abs() < 0.005,
        "two-pass: error {fine} at 4x the light grid (1x: {coarse})"
    );
    let (got, se) = mean_red(&render(&scene, path(Some(1)), 1, 20_000));
    assert!(
        (got - want).abs() < 4.0 * se + 1e-3 * want,
        "path: {got} +- {se}, closed form {want}"
    );
}
