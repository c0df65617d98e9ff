//! Analytic scenes: the two-pass renderer against closed forms of single scattering in a
//! homogeneous slab (sun above, eye above, below and inside), step convergence, and
//! determinism across thread counts.

use crate::common;

use glam::Vec3;
use voltrace_core::{Bounds3, DenseGrid, PhaseFunction};
use voltrace_media::{Camera, DirectionalLight, GridMedium, Light, Medium, Projection};
use voltrace_render::{Film, Integrator, RenderSettings, Scene, SingleScatter};

const SIGMA_T: f32 = 1.0; // slab thickness 1: tau = 1
const ALBEDO: f32 = 0.8;
const E_SUN: f32 = 2.0;
const MU0: f32 = 0.6;
const HALF_WIDTH: f32 = 3.0;

fn slab(phase: PhaseFunction) -> Medium {
    let g = DenseGrid::constant(
        1.0,
        Bounds3::new(
            Vec3::new(-HALF_WIDTH, -HALF_WIDTH, 0.0),
            Vec3::new(HALF_WIDTH, HALF_WIDTH, 1.0),
        ),
    )
    .unwrap();
    Medium::Grid(GridMedium::new(g.into(), SIGMA_T, Vec3::splat(ALBEDO), phase, None).unwrap())
}

fn sun() -> Light {
    let s0 = (1.0 - MU0 * MU0).sqrt();
    Light::Directional(DirectionalLight {
        direction: Vec3::new(s0, 0.0, MU0),
        irradiance: Vec3::splat(E_SUN),
        cos_half_angle: 1.0,
    })
}

/// A tiny orthographic view along `dir` (unit), centred where it crosses z = `z_look`.
fn ortho_scene(phase: PhaseFunction, eye: Vec3, dir: Vec3) -> Scene {
    let camera = Camera::new(
        eye,
        eye + dir,
        Vec3::Y,
        Projection::Orthographic { height: 0.05 },
        1.0,
    )
    .unwrap();
    Scene {
        media: vec![slab(phase)],
        lights: vec![sun()],
        camera,
        background: Vec3::ZERO,
        surfaces: Default::default(),
    }
}

fn render(scene: &Scene, step: f32) -> Film {
    let settings = RenderSettings {
        width: 4,
        height: 4,
        spp: 1,
        step,
        min_transmittance: 0.0,
        ..Default::default()
    };
    Integrator::SingleScatter(SingleScatter)
        .render(scene, &settings, &|_| {})
        .unwrap()
}

fn mean_red(f: &Film) -> f32 {
    f.rgb.iter().map(|c| c.x).sum::<f32>() / f.rgb.len() as f32
}

/// View direction with cosine `mu` to the vertical, in the y-z plane; `up` picks
/// whether the eye looks upward (+z) or downward.
fn view(mu: f32, up: bool) -> Vec3 {
    let s = (1.0 - mu * mu).sqrt();
    Vec3::new(0.0, s, if up { mu } else { -mu })
}

fn check(name: &str, got: f32, want: f32) {
    let rel = (got - want).abs() / want;
    assert!(
        rel < 5e-3,
        "{name}: rendered {got}, closed form {want}, relative error {rel:.2e}"
    );
}

fn phases() -> [PhaseFunction; 3] {
    [
        PhaseFunction::Isotropic,
        PhaseFunction::Rayleigh,
        PhaseFunction::HenyeyGreenstein { g: 0.6 },
    ]
}

#[test]
fn slab_seen_from_above_matches_closed_form() {
    let mu = 0.8;
    let tau = SIGMA_T;
    for phase in phases() {
        let d = view(mu, false);
        let scene = ortho_scene(phase.clone(), Vec3::new(0.0, 0.0, 1.5) - d * 0.1, d);
        let p = phase.eval(
            -d,
            match sun() {
                Light::Directional(l) => l.direction,
                _ => unreachable!(),
            },
        );
        // L = E w p mu0/(mu0 + mu) (1 - exp(-tau (1/mu0 + 1/mu)))
        let want =
            E_SUN * ALBEDO * p * MU0 / (MU0 + mu) * (1.0 - (-tau * (1.0 / MU0 + 1.0 / mu)).exp());
        check(
            &format!("{phase:?} from above"),
            mean_red(&render(&scene, 0.5)),
            want,
        );
    }
}

#[test]
fn slab_seen_from_below_matches_closed_form() {
    let tau = SIGMA_T;
    for (phase, mu) in phases().into_iter().zip([0.9f32, 0.75, 0.6]) {
        let d = view(mu, true);
        let scene = ortho_scene(phase.clone(), Vec3::new(0.0, 0.0, -0.5), d);
        let l = match sun() {
            Light::Directional(l) => l.direction,
            _ => unreachable!(),
        };
        let p = phase.eval(-d, l);
        // L = E w p mu0/(mu - mu0) (exp(-tau/mu) - exp(-tau/mu0)); tau/mu0 e^(-tau/mu0) at mu = mu0.
        let want = if (mu - MU0).abs() < 1e-6 {
            E_SUN * ALBEDO * p * tau / MU0 * (-tau / MU0).exp()
        } else {
            E_SUN * ALBEDO * p * MU0 / (mu - MU0) * ((-tau / mu).exp() - (-tau / MU0).exp())
        };
        check(
            &format!("{phase:?} from below, mu {mu}"),
            mean_red(&render(&scene, 0.5)),
            want,
        );
    }
}

#[test]
fn slab_seen_from_inside_matches_closed_form() {
    let z_eye = 0.4; // depth below the top face
    let eye = Vec3::new(0.0, 0.0, 1.0 - z_eye);
    let l = match sun() {
        Light::Directional(l) => l.direction,
        _ => unreachable!(),
    };
    for phase in phases() {
        // Looking up: the stretch between the eye and the top face.
        let mu = 0.7;
        let d = view(mu, true);
        let p = phase.eval(-d, l);
        let want = E_SUN * ALBEDO * p * MU0 / (mu - MU0)
            * ((-SIGMA_T * z_eye / mu).exp() - (-SIGMA_T * z_eye / MU0).exp());
        check(
            &format!("{phase:?} inside, looking up"),
            mean_red(&render(&ortho_scene(phase.clone(), eye, d), 0.5)),
            want,
        );
        // Looking down: from the eye to the bottom face.
        let mu = 0.8;
        let d = view(mu, false);
        let p = phase.eval(-d, l);
        let rest = 1.0 - z_eye;
        let want = E_SUN * ALBEDO * p * MU0 / (MU0 + mu)
            * (-SIGMA_T * z_eye / MU0).exp()
            * (1.0 - (-SIGMA_T * rest * (1.0 / MU0 + 1.0 / mu)).exp());
        check(
            &format!("{phase:?} inside, looking down"),
            mean_red(&render(&ortho_scene(phase, eye, d), 0.5)),
            want,
        );
    }
}

#[test]
fn transmittance_through_slab_is_exp_minus_tau() {
    // alpha = 1 - T; straight down through the slab at mu = 0.8: T = exp(-tau / mu).
    let d = view(0.8, false);
    let scene = ortho_scene(PhaseFunction::Isotropic, Vec3::new(0.0, 0.0, 1.5), d);
    let f = render(&scene, 0.5);
    let t = 1.0 - f.alpha.iter().sum::<f32>() / f.alpha.len() as f32;
    let want = (-SIGMA_T / 0.8f32).exp();
    assert!(
        ((t - want) / want).abs() < 1e-4,
        "T = {t}, exp(-tau/mu) = {want}"
    );
}

/// A smooth heterogeneous blob seen from the side, for convergence and determinism.
fn blob_scene() -> Scene {
    Scene {
        media: vec![common::blob_medium()],
        lights: vec![sun()],
        camera: common::blob_camera(),
        background: Vec3::new(0.1, 0.2, 0.3),
        surfaces: Default::default(),
    }
}

#[test]
fn eye_pass_converges_at_second_order_in_the_step() {
    let scene = blob_scene();
    let reference = render_sized(&scene, 1.0 / 64.0);
    let err = |step: f32| {
        let f = render_sized(&scene, step);
        f.rgb
            .iter()
            .zip(&reference.rgb)
            .map(|(a, b)| (*a - *b).abs().max_element())
            .fold(0.0f32, f32::max)
    };
    let (e1, e2, e4) = (err(1.0), err(0.5), err(0.25));
    eprintln!("max error: step 1 {e1:.3e}, 0.5 {e2:.3e}, 0.25 {e4:.3e}");
    // Second order: halving the step divides the error by about 4 (at least 3 here).
    assert!(e2 < e1 / 3.0 && e4 < e2 / 3.0, "{e1} {e2} {e4}");
    assert!(
        e2 < 2e-3
            * reference
                .rgb
                .iter()
                .map(|c| c.max_element())
                .fold(0.0, f32::max)
    );
}

fn render_sized(scene: &Scene, step: f32) -> Film {
    let settings = RenderSettings {
        width: 24,
        height: 24,
        spp: 1,
        step,
        min_transmittance: 0.0,
        ..Default::default()
    };
    Integrator::SingleScatter(SingleScatter)
        .render(scene, &settings, &|_| {})
        .unwrap()
}

#[test]
fn point_light_inside_homogeneous_medium_matches_quadrature() {
    // A point light inside a homogeneous box; rays pass 0.3 from it. Reference: the
    // exact integrand (1/r^2 and exp(-sigma r) toward the light) by a fine f64 rule.
    let (sigma, albedo, intensity) = (0.5f64, 0.7f64, 1.0f64);
    let g = DenseGrid::constant(1.0, Bounds3::new(Vec3::splat(-2.0), Vec3::splat(2.0))).unwrap();
    let m = GridMedium::new(
        g.into(),
        sigma as f32,
        Vec3::splat(albedo as f32),
        PhaseFunction::Isotropic,
        None,
    )
    .unwrap();
    let light_pos = Vec3::new(0.0, 0.0, 0.3);
    let lamp = Light::Point(voltrace_media::PointLight {
        position: light_pos,
        intensity: Vec3::splat(intensity as f32),
    });
    let camera = Camera::new(
        Vec3::new(0.0, -1.5, 0.0),
        Vec3::ZERO,
        Vec3::Z,
        Projection::Orthographic { height: 0.02 },
        1.0,
    )
    .unwrap();
    let scene = Scene {
        media: vec![Medium::Grid(m)],
        lights: vec![lamp],
        camera,
        background: Vec3::ZERO,
        surfaces: Default::default(),
    };
    let settings = RenderSettings {
        width: 4,
        height: 4,
        spp: 1,
        step_length: Some(0.01),
        min_transmittance: 0.0,
        light_grid: voltrace_render::LightGridSettings {
            resolution: Some([32, 32, 32]),
            ..Default::default()
        },
        ..Default::default()
    };
    let film = Integrator::SingleScatter(SingleScatter)
        .render(&scene, &settings, &|_| {})
        .unwrap();
    let mut want = 0.0f64;
    for y in 0..4 {
        for x in 0..4 {
            let ray = scene
                .camera
                .ray((x as f32 + 0.5) / 4.0, (y as f32 + 0.5) / 4.0);
            // The eye is inside the box: integrate from 0 to the exit at y = 2.
            let t_exit = (2.0 - ray.o.y as f64) / ray.d.y as f64;
            let n = 200_000;
            let dt = t_exit / n as f64;
            let mut sum = 0.0;
            for k in 0..=n {
                let t = k as f64 * dt;
                let p = ray.o.as_dvec3() + ray.d.as_dvec3() * t;
                let r = (light_pos.as_dvec3() - p).length();
                let f = (-sigma * t).exp() * sigma * albedo / (4.0 * std::f64::consts::PI)
                    * intensity
                    / (r * r)
                    * (-sigma * r).exp();
                sum += if k == 0 || k == n { 0.5 * f } else { f };
            }
            want += sum * dt / 16.0;
        }
    }
    eprintln!("point light: rendered {} want {}", mean_red(&film), want);
    check(
        "point light inside the medium",
        mean_red(&film),
        want as f32,
    );
}
