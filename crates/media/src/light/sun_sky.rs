//! A physical clear sky and its sun: Preetham, Shirley & Smits 1999, "A Practical
//! Analytic Model for Daylight" (docs/THEORY.md §11.3).
//!
//! - Sky: the Perez et al. distribution F(theta, gamma) = (1 + A e^(B / cos theta)) (1 + C
//!   e^(D gamma) + E cos^2 gamma) of luminance Y and chromaticities x, y, each scaled to
//!   Preetham's zenith values; coefficients linear in the turbidity T (their Appendix
//!   A.2). Below the horizon the ground reflects diffusely: radiance ground_albedo
//!   (E_sky + E_sun) / pi, from the sky's and the sun's irradiance on the ground.
//! - Sun: the extraterrestrial spectrum (a 5778 K blackbody of the solar constant,
//!   1361 W/m^2) through Rayleigh scattering, 0.008735 lambda^-4.08, and aerosols,
//!   beta lambda^-1.3 with beta = 0.04608 T - 0.04586, over the relative air mass of
//!   Kasten (1966) (their Appendix A.2; ozone, water vapour and mixed-gas absorption are
//!   left out), integrated against the CIE 1931 matching functions. A disk of 0.533
//!   degrees.
//! - Units: the sky's luminance in kcd/m^2 and the sun's illuminance in klux, both times
//!   `scale`, so that sun and sky keep the model's ratio.

use super::envmap::{latlong_local, texel_centre, texel_solid_angles, Envmap};
use super::DirectionalLight;
use glam::{Quat, Vec3};
use std::f64::consts::PI;
use voltrace_core::blackbody::{cie_xyz, planck, xyz_to_linear_srgb};

/// Why a sun and sky cannot be made.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SunSkyError {
    /// Turbidity outside the model's range.
    #[error("turbidity {0}: the model holds for 1.7 to 10")]
    Turbidity(f32),
    /// Ground albedo outside [0, 1].
    #[error("ground_albedo {0}: must be in [0, 1]")]
    GroundAlbedo(f32),
    /// The sun below the horizon.
    #[error("the sun is {0:.2} degrees below the horizon: the model needs it above")]
    SunBelowHorizon(f32),
    /// A scale that is negative or not finite.
    #[error("scale {0}: must be finite and >= 0")]
    Scale(f32),
}

/// Preetham's sun and sky.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SunSky {
    /// Unit direction toward the sun (world).
    pub sun_direction: Vec3,
    /// Unit zenith direction (world).
    pub up: Vec3,
    /// Atmospheric turbidity, 1.7 (very clear) to 10 (hazy).
    pub turbidity: f32,
    /// Albedo of the ground below the horizon.
    pub ground_albedo: f32,
    /// Radiance per kcd/m^2 (and irradiance per klux).
    pub scale: f32,
}

/// Angular radius of the sun (0.2665 degrees).
pub const SUN_HALF_ANGLE: f32 = 0.004_652;

/// Rows of the tabulated sky (its lat-long map is twice as wide).
const SKY_ROWS: usize = 256;

impl SunSky {
    /// Checks the parameters; `sun_direction` and `up` must be unit vectors.
    pub fn new(
        sun_direction: Vec3,
        up: Vec3,
        turbidity: f32,
        ground_albedo: f32,
        scale: f32,
    ) -> Result<Self, SunSkyError> {
        if !(1.7..=10.0).contains(&turbidity) {
            return Err(SunSkyError::Turbidity(turbidity));
        }
        if !(0.0..=1.0).contains(&ground_albedo) {
            return Err(SunSkyError::GroundAlbedo(ground_albedo));
        }
        if !(scale.is_finite() && scale >= 0.0) {
            return Err(SunSkyError::Scale(scale));
        }
        let elevation = sun_direction.dot(up).clamp(-1.0, 1.0).asin().to_degrees();
        if elevation < 0.0 {
            return Err(SunSkyError::SunBelowHorizon(-elevation));
        }
        Ok(Self {
            sun_direction,
            up,
            turbidity,
            ground_albedo,
            scale,
        })
    }

    /// Zenith angle of the sun (radians).
    fn theta_s(&self) -> f64 {
        (self.sun_direction.dot(self.up).clamp(-1.0, 1.0) as f64).acos()
    }

    /// Sky radiance (linear sRGB, before `scale`) toward the unit direction `d`
    /// above the horizon.
    pub fn sky_radiance(&self, d: Vec3) -> Vec3 {
        let t = self.turbidity as f64;
        let theta_s = self.theta_s();
        let cos_theta = (d.dot(self.up) as f64).max(1e-3);
        let gamma = (d.dot(self.sun_direction).clamp(-1.0, 1.0) as f64).acos();
        let perez = |c: [f64; 5], theta_cos: f64, gamma: f64| {
            (1.0 + c[0] * (c[1] / theta_cos).exp())
                * (1.0 + c[2] * (c[3] * gamma).exp() + c[4] * gamma.cos().powi(2))
        };
        let coeffs = perez_coefficients(t);
        let zenith = zenith_values(t, theta_s);
        let mut yxy = [0.0; 3];
        for c in 0..3 {
            yxy[c] =
                zenith[c] * perez(coeffs[c], cos_theta, gamma) / perez(coeffs[c], 1.0, theta_s);
        }
        let [big_y, x, y] = yxy;
        let xyz = [x * big_y / y, big_y, (1.0 - x - y) * big_y / y];
        xyz_to_linear_srgb(xyz).max(Vec3::ZERO)
    }

    /// The sun's irradiance on a surface facing it (linear sRGB, klux, before
    /// `scale`).
    pub fn sun_irradiance(&self) -> Vec3 {
        let t = self.turbidity as f64;
        let theta_s = self.theta_s();
        let air_mass =
            1.0 / (theta_s.cos() + 0.15 * (93.885 - theta_s.to_degrees()).max(1e-3).powf(-1.253));
        let beta = 0.046_083_658_220_5 * t - 0.045_860_259_285_22;
        // The blackbody's irradiance at the Earth, scaled to the solar constant.
        const T_SUN: f64 = 5778.0;
        let total: f64 = (200..4000)
            .map(|nm| planck(nm as f64 * 1e-9, T_SUN) * 1e-9)
            .sum();
        let to_earth = 1361.0 / total;
        let mut xyz = [0.0f64; 3];
        for nm in 360..=830 {
            let um = nm as f64 * 1e-3;
            let rayleigh = 0.008_735 * um.powf(-4.08);
            let aerosol = beta * um.powf(-1.3);
            let e = planck(nm as f64 * 1e-9, T_SUN)
                * 1e-9
                * to_earth
                * (-(rayleigh + aerosol) * air_mass).exp();
            let cmf = cie_xyz(nm as f64);
            for c in 0..3 {
                // 683 lm/W, in klux.
                xyz[c] += e * cmf[c] * 0.683;
            }
        }
        xyz_to_linear_srgb(xyz).max(Vec3::ZERO)
    }

    /// The sky as an environment map and the sun as a directional light of 0.533
    /// degrees, both times `scale`.
    pub fn lights(&self) -> (Envmap, DirectionalLight) {
        let to_world = Quat::from_rotation_arc(Vec3::Y, self.up);
        let (w, h) = (2 * SKY_ROWS, SKY_ROWS);
        let sun = self.sun_irradiance();
        // The sky above the horizon at the map's texel centres, and its irradiance on the
        // ground (each texel standing for its solid angle in the bilinear map).
        let mut rgb = vec![0.0f32; w * h * 3];
        let mut e_sky = Vec3::ZERO;
        let omega = texel_solid_angles(w, h);
        for y in 0..h {
            for x in 0..w {
                let d = to_world * latlong_local(texel_centre(x, y, w, h)).0;
                if d.dot(self.up) <= 0.0 {
                    continue;
                }
                let l = self.sky_radiance(d);
                rgb[(y * w + x) * 3..][..3].copy_from_slice(&l.to_array());
                e_sky += l * d.dot(self.up) * omega[y] as f32;
            }
        }
        let cos_s = self.sun_direction.dot(self.up).max(0.0);
        let ground = (e_sky + sun * cos_s) * (self.ground_albedo / std::f32::consts::PI);
        for y in 0..h {
            for x in 0..w {
                if (to_world * latlong_local(texel_centre(x, y, w, h)).0).dot(self.up) <= 0.0 {
                    rgb[(y * w + x) * 3..][..3].copy_from_slice(&ground.to_array());
                }
            }
        }
        let map = Envmap::new(w, h, &rgb, self.scale, to_world)
            .expect("the tabulated sky is 2:1, finite and non-negative");
        let sun = DirectionalLight {
            direction: self.sun_direction,
            irradiance: sun * self.scale,
            cos_half_angle: SUN_HALF_ANGLE.cos(),
        };
        (map, sun)
    }
}

/// Perez coefficients A..E for Y, x and y at turbidity `t` (Preetham et al., A.2).
fn perez_coefficients(t: f64) -> [[f64; 5]; 3] {
    [
        [
            0.1787 * t - 1.4630,
            -0.3554 * t + 0.4275,
            -0.0227 * t + 5.3251,
            0.1206 * t - 2.5771,
            -0.0670 * t + 0.3703,
        ],
        [
            -0.0193 * t - 0.2592,
            -0.0665 * t + 0.0008,
            -0.0004 * t + 0.2125,
            -0.0641 * t - 0.8989,
            -0.0033 * t + 0.0452,
        ],
        [
            -0.0167 * t - 0.2608,
            -0.0950 * t + 0.0092,
            -0.0079 * t + 0.2102,
            -0.0441 * t - 1.6537,
            -0.0109 * t + 0.0529,
        ],
    ]
}

/// Zenith luminance (kcd/m^2) and chromaticities x, y (Preetham et al., A.2).
fn zenith_values(t: f64, theta_s: f64) -> [f64; 3] {
    let chi = (4.0 / 9.0 - t / 120.0) * (PI - 2.0 * theta_s);
    let big_y = (4.0453 * t - 4.9710) * chi.tan() - 0.2155 * t + 2.4192;
    let th = [theta_s.powi(3), theta_s.powi(2), theta_s, 1.0];
    let poly = |m: [[f64; 4]; 3]| {
        let row = |r: [f64; 4]| r.iter().zip(th).map(|(a, b)| a * b).sum::<f64>();
        t * t * row(m[0]) + t * row(m[1]) + row(m[2])
    };
    let x = poly([
        [0.00166, -0.00375, 0.00209, 0.0],
        [-0.02903, 0.06377, -0.03202, 0.00394],
        [0.11693, -0.21196, 0.06052, 0.25886],
    ]);
    let y = poly([
        [0.00275, -0.00610, 0.00317, 0.0],
        [-0.04214, 0.08970, -0.04153, 0.00516],
        [0.15346, -0.26756, 0.06670, 0.26688],
    ]);
    [big_y.max(0.0), x, y]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sky(elevation: f32, t: f32) -> SunSky {
        let e = elevation.to_radians();
        SunSky::new(Vec3::new(e.cos(), 0.0, e.sin()), Vec3::Z, t, 0.3, 1.0).unwrap()
    }

    #[test]
    fn preetham_zenith_and_sun_match_published_magnitudes() {
        // Preetham et al. A.2 at T = 3, sun 60 degrees up (theta_s = 30 degrees), by
        // hand: chi = (4/9 - 3/120)(pi - pi/3) = 0.8785, Y_z = 7.165 tan(chi) - 0.6465
        // + 2.4192 = 10.40 kcd/m^2; x_z = 9 (3.04e-4) + 3 (4.94e-4) + 0.24921 = 0.2534.
        // A blue sky: both chromaticities below D65's (0.3127, 0.3290).
        let s = sky(60.0, 3.0);
        let z = zenith_values(3.0, s.theta_s());
        assert!(
            (z[0] - 10.40).abs() < 0.02 && (z[1] - 0.2534).abs() < 1e-3,
            "{z:?}"
        );
        assert!(z[1] < 0.3127 && z[2] < 0.3290 && z[2] > 0.2, "{z:?}");
        // The model reproduces its zenith value at the zenith.
        let l = s.sky_radiance(Vec3::Z);
        let y = 0.2126 * l.x + 0.7152 * l.y + 0.0722 * l.z;
        assert!((y as f64 - z[0]).abs() < 0.02 * z[0], "{l}");
        // A high sun through a clear sky: about 90-110 klux of direct-beam illuminance,
        // near white; at 3 degrees it is far dimmer and red.
        let e = s.sun_irradiance();
        let y = 0.2126 * e.x + 0.7152 * e.y + 0.0722 * e.z;
        assert!((80.0..115.0).contains(&y), "{e}");
        let low = sky(3.0, 3.0).sun_irradiance();
        assert!(
            low.x > 2.0 * low.z && low.length() < 0.5 * e.length(),
            "{low}"
        );
    }

    #[test]
    fn the_sky_is_brighter_toward_the_sun_and_black_maps_nothing() {
        let s = sky(30.0, 3.0);
        let near = s.sky_radiance(Vec3::new(0.9, 0.0, 0.45).normalize());
        let away = s.sky_radiance(Vec3::new(-0.9, 0.0, 0.45).normalize());
        assert!(near.y > 2.0 * away.y, "{near} {away}");
        let (map, sun) = s.lights();
        assert!((sun.direction - s.sun_direction).length() < 1e-6);
        // Below the horizon: the ground reflects albedo / pi of the irradiance on it,
        // the sun's plus the sky's (here from the map's own importance samples).
        let n = 256;
        let mut e_sky = Vec3::ZERO;
        for i in 0..n * n {
            let u = [
                ((i % n) as f32 + 0.5) / n as f32,
                ((i / n) as f32 + 0.5) / n as f32,
            ];
            let l = map.sample_uncompensated(u).unwrap();
            e_sky += l.irradiance * l.wi.z.max(0.0);
        }
        let e_sky = e_sky / (n * n) as f32;
        let want = (e_sky + sun.irradiance * 0.5) * (0.3 / std::f32::consts::PI);
        let ground = map.radiance(Vec3::new(0.3, 0.0, -0.9).normalize());
        assert!(
            ((ground - want) / want).abs().max_element() < 0.02,
            "{ground} vs {want}"
        );
    }

    #[test]
    fn bad_parameters_are_refused() {
        let below = Vec3::new(1.0, 0.0, -0.1).normalize();
        assert!(matches!(
            SunSky::new(below, Vec3::Z, 3.0, 0.3, 1.0),
            Err(SunSkyError::SunBelowHorizon(_))
        ));
        assert_eq!(
            SunSky::new(Vec3::Z, Vec3::Z, 12.0, 0.3, 1.0),
            Err(SunSkyError::Turbidity(12.0))
        );
        assert_eq!(
            SunSky::new(Vec3::Z, Vec3::Z, 3.0, 1.5, 1.0),
            Err(SunSkyError::GroundAlbedo(1.5))
        );
    }
}
