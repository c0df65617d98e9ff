//! Fresnel reflectance of smooth interfaces (pbrt-v4 §9.3, §9.5): a dielectric's for
//! unpolarised light, a conductor's from its complex index eta + i k, and the
//! hemispherical average of a dielectric's (the "diffuse Fresnel reflectance" that a
//! coating's underside returns to the layer beneath, as in Mitsuba's `plastic`).

use glam::Vec3;
use voltrace_core::quadrature::integrate;
use voltrace_core::Rgb;

/// Unpolarised Fresnel reflectance of a dielectric interface, for light meeting it at
/// cosine `cos_i` (> 0) from the side of index `eta_i` toward index `eta_t`.
pub fn fresnel_dielectric(cos_i: f32, eta_i: f32, eta_t: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin_t = eta_i / eta_t * (1.0 - cos_i * cos_i).max(0.0).sqrt();
    if sin_t >= 1.0 {
        return 1.0; // total internal reflection
    }
    let cos_t = (1.0 - sin_t * sin_t).max(0.0).sqrt();
    let r_par = (eta_t * cos_i - eta_i * cos_t) / (eta_t * cos_i + eta_i * cos_t);
    let r_perp = (eta_i * cos_i - eta_t * cos_t) / (eta_i * cos_i + eta_t * cos_t);
    0.5 * (r_par * r_par + r_perp * r_perp)
}

/// Unpolarised Fresnel reflectance of a conductor of complex index `eta + i k` (relative
/// to the outside), per channel, at cosine `cos_i` (> 0). eta = 0, k = 1 reflects
/// everything (Mitsuba's `material = "none"`).
pub fn fresnel_conductor(cos_i: f32, eta: Rgb, k: Rgb) -> Rgb {
    let c = cos_i.clamp(0.0, 1.0);
    Vec3::new(
        conductor_channel(c, eta.x, k.x),
        conductor_channel(c, eta.y, k.y),
        conductor_channel(c, eta.z, k.z),
    )
}

/// One channel of [`fresnel_conductor`]: |r_s|^2 and |r_p|^2 of the complex Fresnel
/// equations, written with a^2 + b^2 = |eta^2 - sin^2|, the squared modulus of the
/// complex cosine of refraction times eta.
fn conductor_channel(cos_i: f32, eta: f32, k: f32) -> f32 {
    let (cos2, sin2) = (cos_i * cos_i, 1.0 - cos_i * cos_i);
    let t = eta * eta - k * k - sin2;
    let a2_plus_b2 = (t * t + 4.0 * eta * eta * k * k).max(0.0).sqrt();
    let a = (0.5 * (a2_plus_b2 + t)).max(0.0).sqrt();
    let (t1, t2) = (a2_plus_b2 + cos2, 2.0 * cos_i * a);
    let r_s = if t1 + t2 > 0.0 {
        (t1 - t2) / (t1 + t2)
    } else {
        1.0
    };
    let (t3, t4) = (a2_plus_b2 * cos2 + sin2 * sin2, t2 * sin2);
    let r_p = if t3 + t4 > 0.0 {
        r_s * (t3 - t4) / (t3 + t4)
    } else {
        r_s
    };
    (0.5 * (r_s + r_p)).clamp(0.0, 1.0)
}

/// The cosine-weighted hemispherical average 2 int_0^1 F(mu) mu dmu of
/// [`fresnel_dielectric`] for light arriving from index `eta_i` toward `eta_t` (total
/// internal reflection included), by Gauss-Legendre quadrature on 64 nodes in each of
/// the two pieces that the critical angle splits [0, 1] into.
pub fn fresnel_diffuse_reflectance(eta_i: f32, eta_t: f32) -> f32 {
    let f = |mu: f64| fresnel_dielectric(mu as f32, eta_i, eta_t) as f64 * mu;
    // Below the critical cosine everything is reflected: F = 1 exactly.
    let critical = if eta_i > eta_t {
        (1.0 - (eta_t as f64 / eta_i as f64).powi(2)).sqrt()
    } else {
        0.0
    };
    let total = critical * critical / 2.0 + integrate(f, critical, 1.0);
    (2.0 * total) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dielectric_at_normal_incidence_and_total_internal_reflection() {
        // ((n - 1) / (n + 1))^2 = 0.04 for n = 1.5.
        assert!((fresnel_dielectric(1.0, 1.0, 1.5) - 0.04).abs() < 1e-6);
        assert!((fresnel_dielectric(1.0, 1.5, 1.0) - 0.04).abs() < 1e-6);
        // Beyond the critical angle asin(1/1.5) = 41.8 degrees from inside: all reflected.
        let cos = 45f32.to_radians().cos();
        assert_eq!(fresnel_dielectric(cos, 1.5, 1.0), 1.0);
        // Grazing: all reflected.
        assert!(fresnel_dielectric(1e-4, 1.0, 1.5) > 0.99);
    }

    #[test]
    fn conductor_matches_closed_forms() {
        // Normal incidence: ((eta - 1)^2 + k^2) / ((eta + 1)^2 + k^2).
        let (eta, k) = (Vec3::new(0.2, 0.9, 1.1), Vec3::new(3.9, 2.5, 2.1));
        let r = fresnel_conductor(1.0, eta, k);
        let want = ((eta - 1.0) * (eta - 1.0) + k * k) / ((eta + 1.0) * (eta + 1.0) + k * k);
        assert!((r - want).abs().max_element() < 1e-6, "{r} vs {want}");
        // k = 0 is a dielectric of index eta, at every angle.
        for c in [0.05f32, 0.3, 0.7, 1.0] {
            let r = fresnel_conductor(c, Vec3::splat(1.5), Vec3::ZERO).x;
            assert!(
                (r - fresnel_dielectric(c, 1.0, 1.5)).abs() < 1e-5,
                "{c}: {r}"
            );
        }
        // eta = 0, k = 1: a perfect mirror; grazing: everything reflects.
        for c in [0.01f32, 0.5, 1.0] {
            assert!((fresnel_conductor(c, Vec3::ZERO, Vec3::ONE).x - 1.0).abs() < 1e-6);
        }
        assert!(fresnel_conductor(1e-4, eta, k).min_element() > 0.99);
    }

    #[test]
    fn diffuse_reflectance_matches_published_values() {
        // From outside, n = 1.5: 0.0918 (the hemispherical mean of F, e.g. d'Eon &
        // Irving 2011, table 1: 0.092); from inside: 1 - (1 - 0.0918) / 1.5^2 = 0.5963
        // (the two are tied by the reciprocity of the interface).
        let outside = fresnel_diffuse_reflectance(1.0, 1.5);
        let inside = fresnel_diffuse_reflectance(1.5, 1.0);
        assert!((outside - 0.0918).abs() < 5e-4, "{outside}");
        assert!(
            (inside - (1.0 - (1.0 - outside) / 2.25)).abs() < 1e-5,
            "{inside}"
        );
        // Index matched: nothing reflects.
        assert!(fresnel_diffuse_reflectance(1.0, 1.0).abs() < 1e-7);
    }
}
