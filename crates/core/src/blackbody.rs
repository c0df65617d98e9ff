//! Blackbody emission (paper §2 flames): Planck's law, integrated against the CIE 1931
//! colour matching functions (the analytic multi-lobe fit of Wyman, Sloan & Shirley
//! 2013, "Simple Analytic Approximations to the CIE XYZ Color Matching Functions") and
//! converted to linear sRGB (Rec. 709 primaries, D65).

use glam::Vec3;

/// Planck's constant (J s).
pub const H: f64 = 6.626_070_15e-34;
/// Speed of light (m / s).
pub const C: f64 = 299_792_458.0;
/// Boltzmann's constant (J / K).
pub const K_B: f64 = 1.380_649e-23;

/// Spectral radiance of a blackbody, W / (sr m^2 m), at wavelength `lambda` (m) and
/// temperature `t` (K).
pub fn planck(lambda: f64, t: f64) -> f64 {
    if t <= 0.0 || lambda <= 0.0 {
        return 0.0;
    }
    let x = H * C / (lambda * K_B * t);
    if x > 700.0 {
        return 0.0;
    }
    2.0 * H * C * C / lambda.powi(5) / x.exp_m1()
}

/// A piecewise Gaussian lobe of the CMF fit: width `s1` below the mean, `s2` above (nm).
fn lobe(l: f64, mu: f64, s1: f64, s2: f64) -> f64 {
    let s = if l < mu { s1 } else { s2 };
    (-0.5 * ((l - mu) / s).powi(2)).exp()
}

/// CIE 1931 2-degree colour matching functions at `nm` nanometres (analytic fit).
pub fn cie_xyz(nm: f64) -> [f64; 3] {
    let x = 1.056 * lobe(nm, 599.8, 37.9, 31.0) + 0.362 * lobe(nm, 442.0, 16.0, 26.7)
        - 0.065 * lobe(nm, 501.1, 20.4, 26.2);
    let y = 0.821 * lobe(nm, 568.8, 46.9, 40.5) + 0.286 * lobe(nm, 530.9, 16.3, 31.1);
    let z = 1.217 * lobe(nm, 437.0, 11.8, 36.0) + 0.681 * lobe(nm, 459.0, 26.0, 13.8);
    [x, y, z]
}

/// CIE XYZ to linear sRGB.
pub fn xyz_to_linear_srgb(xyz: [f64; 3]) -> Vec3 {
    let [x, y, z] = xyz;
    Vec3::new(
        (3.240_454_2 * x - 1.537_138_5 * y - 0.498_531_4 * z) as f32,
        (-0.969_266_0 * x + 1.876_010_8 * y + 0.041_556_0 * z) as f32,
        (0.055_643_4 * x - 0.204_025_9 * y + 1.057_225_2 * z) as f32,
    )
}

/// CIE XYZ of a blackbody at `t` kelvin: the integral of Planck's law against the CMFs
/// over 360-830 nm (1 nm steps), in W / (sr m^2), with Y the luminance-weighted radiance
/// (not scaled by 683 lm / W).
pub fn blackbody_xyz(t: f64) -> [f64; 3] {
    let mut xyz = [0.0; 3];
    for nm in 360..=830 {
        let b = planck(nm as f64 * 1e-9, t) * 1e-9; // per nm
        let cmf = cie_xyz(nm as f64);
        for c in 0..3 {
            xyz[c] += b * cmf[c];
        }
    }
    xyz
}

/// Linear sRGB radiance of a blackbody at `t` kelvin (W / (sr m^2) through the CMFs);
/// negative channels (out of gamut, below about 1900 K in blue) are clamped to zero.
pub fn blackbody_rgb(t: f64) -> Vec3 {
    xyz_to_linear_srgb(blackbody_xyz(t)).max(Vec3::ZERO)
}

/// A table of [`blackbody_rgb`] from 0 to `t_max` kelvin, linearly interpolated: what
/// media with a temperature grid evaluate per sample.
#[derive(Clone, Debug)]
pub struct BlackbodyTable {
    step: f32,
    rgb: Vec<Vec3>,
}

impl BlackbodyTable {
    /// A table with `n` entries up to `t_max` kelvin.
    pub fn new(t_max: f32, n: usize) -> Self {
        let step = t_max / (n - 1) as f32;
        let rgb = (0..n)
            .map(|i| blackbody_rgb((i as f32 * step) as f64))
            .collect();
        Self { step, rgb }
    }

    /// Radiance at temperature `t` (clamped to the table).
    #[inline]
    pub fn rgb(&self, t: f32) -> Vec3 {
        let u = (t / self.step).clamp(0.0, (self.rgb.len() - 1) as f32);
        let i = (u as usize).min(self.rgb.len() - 2);
        self.rgb[i].lerp(self.rgb[i + 1], u - i as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wien_displacement_law() {
        // The peak wavelength times T is Wien's constant b = 2.897771955e-3 m K.
        for t in [1500.0, 3000.0, 5800.0] {
            let (mut best, mut arg) = (0.0, 0.0);
            for i in 1..200_000 {
                let l = i as f64 * 1e-10; // 0.1 nm steps up to 20 um
                let b = planck(l, t);
                if b > best {
                    best = b;
                    arg = l;
                }
            }
            let b_wien = arg * t;
            assert!(
                (b_wien / 2.897_771_955e-3 - 1.0).abs() < 1e-3,
                "T {t}: lambda_max T = {b_wien}"
            );
        }
    }

    #[test]
    fn stefan_boltzmann_total() {
        // pi times the integral of B over wavelength is sigma T^4.
        let sigma = 5.670_374_419e-8;
        for t in [1000.0f64, 6000.0] {
            // Integrate in log wavelength from 10 nm to 1 mm.
            let (a, b) = (1e-8f64.ln(), 1e-3f64.ln());
            let n = 200_000;
            let dx = (b - a) / n as f64;
            let total: f64 = (0..n)
                .map(|i| {
                    let l = (a + (i as f64 + 0.5) * dx).exp();
                    planck(l, t) * l * dx
                })
                .sum();
            let want = sigma * t.powi(4) / std::f64::consts::PI;
            assert!(
                (total / want - 1.0).abs() < 1e-4,
                "T {t}: {total} vs {want}"
            );
        }
    }

    #[test]
    fn hot_bodies_are_white_and_cool_ones_red() {
        let c = blackbody_rgb(6500.0);
        let n = c / c.max_element();
        assert!(n.min_element() > 0.85, "6500 K normalised: {n}");
        // The chromaticity of 6500 K lies on the Planckian locus near (0.3135, 0.3236).
        let xyz = blackbody_xyz(6500.0);
        let s = xyz[0] + xyz[1] + xyz[2];
        let (x, y) = (xyz[0] / s, xyz[1] / s);
        assert!(
            (x - 0.3135).abs() < 0.004 && (y - 0.3236).abs() < 0.004,
            "xy ({x}, {y})"
        );
        let warm = blackbody_rgb(1500.0);
        assert!(
            warm.x > warm.y && warm.y > warm.z,
            "1500 K is red-orange: {warm}"
        );
        let table = BlackbodyTable::new(10_000.0, 1001);
        let mid = table.rgb(6500.0);
        assert!(((mid - c) / c.max_element()).abs().max_element() < 1e-3);
    }
}
