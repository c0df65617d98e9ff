//! Motion blur of moving media (`crate::motion`): a glowing box moving at a steady
//! velocity while the shutter is open streaks over its speed times the shutter, in
//! every integrator; a camera that moves with it sees it sharp.

use glam::Vec3;
use voltrace_core::{Bounds3, DenseGrid, PhaseFunction};
use voltrace_media::{Camera, GridMedium, Medium, Projection};
use voltrace_render::{Film, Integrator, PathTracer, RenderSettings, Scene, SingleScatter, P1};

/// Image columns: 200 across 1 scene unit of x.
const COLUMNS: usize = 200;
/// The box's width along x, and where it starts at frame 0.
const WIDTH: f32 = 0.1;
const START: f32 = 0.1;
/// Its optical depth across (an opaque glow: radiance Le (1 - e^-20)).
const KAPPA: f32 = 200.0;

/// A purely absorbing, glowing box of side [`WIDTH`] at x = [`START`], moving at
/// `velocity` per frame, seen by an orthographic camera along +y whose image spans
/// x in [0, 1] (`camera_x` its centre at frame 0, `camera_velocity` how far it moves
/// per frame), with the shutter open over `shutter` frames.
fn scene(velocity: Vec3, camera_velocity: Vec3, shutter: [f32; 2]) -> Scene {
    let b = Bounds3::new(
        Vec3::new(START, 0.0, 0.0),
        Vec3::new(START + WIDTH, WIDTH, WIDTH),
    );
    let glow = GridMedium::new(
        DenseGrid::constant(1.0, b).unwrap().into(),
        KAPPA,
        Vec3::ZERO,
        PhaseFunction::Isotropic,
        None,
    )
    .unwrap()
    .with_emission(Vec3::new(1.0, 0.5, 0.25), None)
    .unwrap()
    .with_velocity(velocity)
    .unwrap();
    let camera_at = |t: f32| {
        let eye = Vec3::new(0.5, -1.0, 0.5 * WIDTH) + camera_velocity * t;
        Camera::new(
            eye,
            eye + Vec3::Y,
            Vec3::Z,
            Projection::Orthographic { height: 0.02 },
            COLUMNS as f32 / 4.0,
        )
        .unwrap()
    };
    let poses: Vec<Camera> = (0..5)
        .map(|k| camera_at(shutter[0] + (shutter[1] - shutter[0]) * k as f32 / 4.0))
        .collect();
    Scene {
        media: vec![Medium::Grid(glow)],
        lights: vec![],
        camera: camera_at(0.0)
            .with_motion(&poses)
            .with_shutter(shutter[0], shutter[1]),
        background: Vec3::ZERO,
        surfaces: Default::default(),
    }
}

fn settings(spp: usize) -> RenderSettings {
    RenderSettings {
        width: COLUMNS,
        height: 4,
        spp,
        ..Default::default()
    }
}

/// The red radiance of each column (x of its centre, mean over the rows).
fn profile(f: &Film) -> Vec<(f32, f32)> {
    (0..f.width)
        .map(|x| {
            let sum: f32 = (0..f.height).map(|y| f.pixel(x, y).x).sum();
            ((x as f32 + 0.5) / f.width as f32, sum / f.height as f32)
        })
        .collect()
}

/// The profile's integral over x, its centroid and its standard deviation.
fn moments(p: &[(f32, f32)]) -> (f32, f32, f32) {
    let dx = 1.0 / p.len() as f32;
    let total: f32 = p.iter().map(|&(_, v)| v).sum();
    let mean = p.iter().map(|&(x, v)| x * v).sum::<f32>() / total;
    let var = p.iter().map(|&(x, v)| (x - mean).powi(2) * v).sum::<f32>() / total;
    (total * dx, mean, var.sqrt())
}

fn integrators() -> [Integrator; 3] {
    [
        Integrator::SingleScatter(SingleScatter),
        Integrator::P1(P1::default()),
        Integrator::Path(PathTracer::default()),
    ]
}

/// Over a shutter of one frame, the box moving 0.4 per frame smears into a streak of
/// 0.4 + its width: a box convolved with the motion. Its integral over x is the
/// box's (every time sees the whole box), its centroid where the box is at mid-shutter,
/// and its spread that of the convolution, sqrt((w^2 + L^2) / 12), which gives back
/// the streak length L; the plateau holds the box's radiance times w / L.
#[test]
fn a_moving_glow_streaks_over_its_speed_times_the_shutter_in_every_integrator() {
    let (speed, shutter) = (0.4f32, [0.0f32, 1.0]);
    let le = 1.0 - (-KAPPA * WIDTH).exp();
    let moving = scene(Vec3::new(speed, 0.0, 0.0), Vec3::ZERO, shutter);
    for integrator in integrators() {
        let spp = if integrator.name() == "path" { 64 } else { 16 };
        let film = integrator.render(&moving, &settings(spp), &|_| {}).unwrap();
        let p = profile(&film);
        let (integral, centroid, spread) = moments(&p);
        let name = integrator.name();
        // Sampling noise of `path` (64 samples a pixel of an opaque glow) is below 0.5%.
        assert!(
            (integral - le * WIDTH).abs() < 0.01 * le * WIDTH,
            "{name}: integral {integral} vs {}",
            le * WIDTH
        );
        // Sixteen stratified times: the centroid within a slice's travel / sqrt(12 * 16).
        let mid = START + 0.5 * WIDTH + speed * 0.5 * (shutter[0] + shutter[1]);
        assert!(
            (centroid - mid).abs() < 0.01,
            "{name}: centroid {centroid} vs {mid}"
        );
        let streak = (12.0 * spread * spread - WIDTH * WIDTH).sqrt();
        let want = speed * (shutter[1] - shutter[0]);
        assert!(
            (streak - want).abs() < 0.03 * want,
            "{name}: streak {streak} vs speed x shutter {want}"
        );
        // Nothing beyond the streak's ends (half a column of slack).
        let (lo, hi) = (
            START - 0.5 / COLUMNS as f32,
            START + WIDTH + want + 0.5 / COLUMNS as f32,
        );
        for &(x, v) in &p {
            if x < lo || x > hi {
                assert!(v == 0.0, "{name}: {v} at x = {x}, outside [{lo}, {hi}]");
            }
        }
        // The plateau: covered a quarter of the time, within one slice in sixteen.
        let plateau: Vec<f32> = p
            .iter()
            .filter(|&&(x, _)| x > 0.25 && x < 0.45)
            .map(|&(_, v)| v / le)
            .collect();
        let mean = plateau.iter().sum::<f32>() / plateau.len() as f32;
        assert!((mean - 0.25).abs() < 0.02, "{name}: plateau {mean} vs 0.25");
    }
}

/// A camera moving with the box sees it as a still camera sees a still box: the same
/// place, width and brightness, nothing outside it; a still box under an open shutter
/// renders as with no shutter at all, bit for bit.
#[test]
fn a_camera_that_follows_the_glow_sees_it_sharp_and_a_still_glow_is_unblurred() {
    let v = Vec3::new(0.4, 0.0, 0.0);
    let still = scene(Vec3::ZERO, Vec3::ZERO, [0.0, 0.0]);
    let followed = scene(v, v, [0.0, 1.0]);
    for integrator in [
        Integrator::SingleScatter(SingleScatter),
        Integrator::Path(PathTracer::default()),
    ] {
        let name = integrator.name();
        let s = settings(16);
        let (i0, c0, s0) = moments(&profile(&integrator.render(&still, &s, &|_| {}).unwrap()));
        let seen = profile(&integrator.render(&followed, &s, &|_| {}).unwrap());
        let (i1, c1, s1) = moments(&seen);
        assert!(
            (i1 - i0).abs() < 0.01 * i0,
            "{name}: integral {i1} vs still {i0}"
        );
        assert!(
            (c1 - c0).abs() < 0.25 / COLUMNS as f32,
            "{name}: centroid {c1} vs {c0}"
        );
        assert!(
            (s1 - s0).abs() < 0.02 * s0,
            "{name}: spread {s1} vs still {s0}"
        );
        let (lo, hi) = (
            START - 1.0 / COLUMNS as f32,
            START + WIDTH + 1.0 / COLUMNS as f32,
        );
        for &(x, b) in &seen {
            assert!(b == 0.0 || (lo..=hi).contains(&x), "{name}: {b} at x = {x}");
        }
        let shuttered = scene(Vec3::ZERO, Vec3::ZERO, [0.0, 1.0]);
        assert_eq!(
            integrator.render(&shuttered, &s, &|_| {}).unwrap().rgb,
            integrator.render(&still, &s, &|_| {}).unwrap().rgb,
            "{name}"
        );
    }
}

/// Fewer samples than slices: one slice a sample, every sample still taken.
#[test]
fn a_shutter_with_few_samples_renders_them_all() {
    let moving = scene(Vec3::new(0.4, 0.0, 0.0), Vec3::ZERO, [0.0, 1.0]);
    let (film, stats) = Integrator::Path(PathTracer::default())
        .render_with_stats(&moving, &settings(3), &|_| {})
        .unwrap();
    assert_eq!(stats.samples_done, 3);
    let (integral, _, _) = moments(&profile(&film));
    assert!(integral > 0.0);
}
