//! Display transform: linear radiance to 8-bit sRGB.

/// The curve applied after exposure.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ToneMap {
    /// Clip at 1.
    Clamp,
    /// The ACES filmic fit of Narkowicz (2015): soft shoulder, keeps highlights.
    Filmic,
}

/// One pixel: scale by 2^exposure, apply the curve, encode with the sRGB OETF.
pub fn tonemap(rgb: [f32; 3], exposure: f32, curve: ToneMap) -> [u8; 3] {
    let k = exposure.exp2();
    rgb.map(|c| {
        let x = (c * k).max(0.0);
        let y = match curve {
            ToneMap::Clamp => x.min(1.0),
            ToneMap::Filmic => {
                ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0)
            }
        };
        let s = if y <= 0.003_130_8 {
            12.92 * y
        } else {
            1.055 * y.powf(1.0 / 2.4) - 0.055
        };
        (s * 255.0 + 0.5).clamp(0.0, 255.0) as u8
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_midpoints_and_nan_safety() {
        assert_eq!(tonemap([0.22; 3], 0.0, ToneMap::Clamp)[0], 129); // sRGB 0.5074
        assert_eq!(tonemap([0.5; 3], 1.0, ToneMap::Clamp)[0], 255);
        assert_eq!(
            tonemap([f32::NAN, -1.0, 1e9], 0.0, ToneMap::Filmic),
            [0, 0, 255]
        );
    }
}
