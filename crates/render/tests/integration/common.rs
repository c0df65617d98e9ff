//! Fixtures shared by the integrator tests.

use glam::Vec3;
use voltrace_core::{Bounds3, DenseGrid, PhaseFunction};
use voltrace_media::{Camera, GridMedium, Medium, Projection};
use voltrace_render::Film;

/// A smooth heterogeneous blob in the unit cube: a Gaussian with a sinusoidal ripple,
/// sigma_t up to about 18, albedo 0.9, Henyey-Greenstein g = 0.4.
#[allow(dead_code)]
pub fn blob_medium() -> Medium {
    blob_medium_with(PhaseFunction::HenyeyGreenstein { g: 0.4 })
}

/// The blob with another phase function.
#[allow(dead_code)]
pub fn blob_medium_with(phase: PhaseFunction) -> Medium {
    let bounds = Bounds3::new(Vec3::ZERO, Vec3::ONE);
    let g = DenseGrid::from_fn([24, 24, 24], bounds, |p| {
        let r2 = (p - Vec3::splat(0.5)).length_squared();
        (-r2 / 0.04).exp() * (1.0 + 0.5 * (9.0 * p.x).sin() * (7.0 * p.z).cos())
    })
    .unwrap();
    Medium::Grid(GridMedium::new(g.into(), 12.0, Vec3::splat(0.9), phase, None).unwrap())
}

/// A camera looking at the blob from the side.
pub fn blob_camera() -> Camera {
    Camera::new(
        Vec3::new(0.5, -1.5, 0.5),
        Vec3::splat(0.5),
        Vec3::Z,
        Projection::Perspective { fov_y: 0.6 },
        1.0,
    )
    .unwrap()
}

/// Image mean of the red channel and its standard error (from per-pixel variances).
#[allow(dead_code)]
pub fn mean_and_se(f: &Film) -> (f64, f64) {
    let n = f.rgb.len() as f64;
    let mean = f.rgb.iter().map(|c| c.x as f64).sum::<f64>() / n;
    let var = f
        .variance
        .as_ref()
        .expect("path films carry variance")
        .iter()
        .map(|v| v.x as f64)
        .sum::<f64>()
        / (n * n);
    (mean, var.sqrt())
}
