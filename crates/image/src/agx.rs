//! AgX (Troy Sobotka; Blender 4's "AgX Base" view transform) by the minimal
//! approximation of Benjamin Wrensch (2023, "Minimal AgX Implementation",
//! iolite-engine.com/blog_posts/minimal_agx_implementation): the inset matrix, a log2
//! encoding of [-12.47393, 4.026069] EV (mid grey 0.18 at 0.606), the sixth-order
//! polynomial fit of the AgX base contrast sigmoid (mean squared error 3.7e-6), the
//! outset matrix (the inset's inverse) and the sRGB-2.2 display decoding. The
//! "Punchy" look (Blender's AgX Punchy) applies an ASC CDL power of 1.35 and a
//! saturation of 1.4 to the sigmoid's display-encoded output, as Wrensch's `agxLook`.

/// The AgX inset matrix (rows: output channel), Rec. 709 primaries.
const INSET: [[f32; 3]; 3] = [
    [0.842_479_06, 0.078_433_6, 0.079_223_745],
    [0.042_328_242, 0.878_468_6, 0.079_166_13],
    [0.042_375_655, 0.078_433_6, 0.879_143],
];

/// The outset matrix: the inverse of [`INSET`] (rows: output channel).
const OUTSET: [[f32; 3]; 3] = [
    [1.196_879, -0.098_020_88, -0.099_029_74],
    [-0.052_896_85, 1.151_903_1, -0.098_961_18],
    [-0.052_971_635, -0.098_043_45, 1.151_073_7],
];

/// The log2 exposure range that the sigmoid spans (EV relative to 1).
const MIN_EV: f32 = -12.473_93;
/// See [`MIN_EV`].
const MAX_EV: f32 = 4.026_069;

/// `m` times `v`.
fn mul(m: &[[f32; 3]; 3], v: [f32; 3]) -> [f32; 3] {
    m.map(|row| row[0] * v[0] + row[1] * v[1] + row[2] * v[2])
}

/// The polynomial fit of the AgX base contrast curve on [0, 1] (display-encoded out).
fn contrast(x: f32) -> f32 {
    let x2 = x * x;
    let x4 = x2 * x2;
    15.5 * x4 * x2 - 40.14 * x4 * x + 31.96 * x4 - 6.868 * x2 * x + 0.4298 * x2 + 0.1191 * x
        - 0.00232
}

/// The look applied to the sigmoid's output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Look {
    /// None (AgX Base).
    Base,
    /// Power 1.35, saturation 1.4 (AgX Punchy).
    Punchy,
}

/// The punchy look's ASC CDL power (slope 1, offset 0).
const PUNCHY_POWER: f32 = 1.35;
/// The punchy look's saturation about the Rec. 709 luma of the encoded values.
const PUNCHY_SATURATION: f32 = 1.4;

/// AgX of linear Rec. 709 RGB (>= 0, finite) with `look`: display values in [0, 1],
/// linear light.
pub(crate) fn agx(rgb: [f32; 3], look: Look) -> [f32; 3] {
    let inset = mul(&INSET, rgb);
    // Log2 encoding of each channel over the curve's range, then the sigmoid
    let mut encoded = inset.map(|v| {
        let ev = if v > 0.0 { v.log2() } else { MIN_EV };
        contrast((ev.clamp(MIN_EV, MAX_EV) - MIN_EV) / (MAX_EV - MIN_EV))
    });
    if look == Look::Punchy {
        let powered = encoded.map(|v| v.max(0.0).powf(PUNCHY_POWER));
        let luma = crate::tonemap::luminance(powered);
        encoded = powered.map(|v| luma + PUNCHY_SATURATION * (v - luma));
    }
    // Back to Rec. 709, then the 2.2 display decoding to linear light
    mul(&OUTSET, encoded).map(|v| v.clamp(0.0, 1.0).powf(2.2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outset_inverts_inset() {
        let v = [0.3, 0.6, 0.1];
        let back = mul(&OUTSET, mul(&INSET, v));
        for c in 0..3 {
            assert!((back[c] - v[c]).abs() < 1e-5, "{back:?}");
        }
    }

    #[test]
    fn the_sigmoid_rises_from_0_to_1() {
        // The fit is close to 0 and 1 at the ends (black is clamped to 0)
        assert!(contrast(0.0).abs() < 0.003 && (contrast(1.0) - 1.0).abs() < 0.002);
        let mut last = contrast(0.0);
        for i in 1..=1000 {
            let y = contrast(i as f32 / 1000.0);
            assert!(y > last, "at {i}");
            last = y;
        }
        assert_eq!(agx([0.0; 3], Look::Base), [0.0; 3]);
        assert_eq!(agx([0.0; 3], Look::Punchy), [0.0; 3]);
    }
}
