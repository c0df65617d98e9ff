//! Display transform: linear scene radiance to display values in [0, 1], then 8-bit sRGB.
//!
//! Three curves ([`ToneMap`]):
//!
//! - `Linear`: no curve, each channel clipped at 1 (Blender's "Standard").
//! - `Filmic`: the ACES filmic fit of Narkowicz (2015, "ACES Filmic Tone Mapping
//!   Curve", knarkowicz.wordpress.com) with its 0.6 pre-exposure, so that it matches
//!   the ACES reference rendering (scene 0.18 to display 0.14). It is applied to the
//!   luminance, and the colour scaled with it, so that hue is kept; where a channel
//!   would pass 1 the colour is blended toward the grey of the same luminance (the
//!   highlight desaturates to white, keeping hue and luminance) instead of clipping.
//! - `Agx`: AgX as in Blender 4 ("AgX Base", Troy Sobotka's AgX), by the minimal
//!   approximation of Wrensch (2023, "Minimal AgX Implementation", iolite-engine.com
//!   blog): the AgX inset matrix, a log2 encoding over [-12.47, 4.03] EV around 0.18,
//!   a 6th-order polynomial fit of the AgX base contrast sigmoid, the inverse (outset)
//!   matrix, and the 2.2 display decoding. Bright saturated colours go to white
//!   smoothly, per channel after the inset. `AgxPunchy` adds Blender's "Punchy" look
//!   (power 1.35 and saturation 1.4 on the display-encoded values): deeper
//!   midtones and colour, for skies and saturated light.

use crate::agx::{agx, Look};
use std::fmt;
use std::str::FromStr;

/// The curve applied after exposure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ToneMap {
    /// No curve: each channel clipped at 1 (`"linear"`, also called `"clamp"`).
    Linear,
    /// The ACES filmic fit (Narkowicz 2015) with its 0.6 pre-exposure, on luminance,
    /// keeping hue (`"filmic"`).
    Filmic,
    /// AgX base contrast as in Blender 4 (Wrensch's polynomial fit) (`"agx"`).
    #[default]
    Agx,
    /// AgX with Blender's "Punchy" look (`"agx_punchy"`).
    AgxPunchy,
}

/// The names [`ToneMap`] parses from (`clamp` is `linear`'s older name).
pub const TONEMAP_NAMES: [&str; 4] = ["linear", "filmic", "agx", "agx_punchy"];

impl ToneMap {
    /// The curve's name, as parsed.
    pub fn name(self) -> &'static str {
        match self {
            ToneMap::Linear => "linear",
            ToneMap::Filmic => "filmic",
            ToneMap::Agx => "agx",
            ToneMap::AgxPunchy => "agx_punchy",
        }
    }
}

impl fmt::Display for ToneMap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown tone map name; the message lists the known ones.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown tone map \"{0}\": expected linear, filmic, agx or agx_punchy (clamp is linear)")]
pub struct UnknownToneMap(pub String);

impl FromStr for ToneMap {
    type Err = UnknownToneMap;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "linear" | "clamp" => Ok(ToneMap::Linear),
            "filmic" => Ok(ToneMap::Filmic),
            "agx" => Ok(ToneMap::Agx),
            "agx_punchy" | "agx-punchy" => Ok(ToneMap::AgxPunchy),
            _ => Err(UnknownToneMap(s.to_owned())),
        }
    }
}

/// Rec. 709 / sRGB luminance weights.
pub const LUMINANCE: [f32; 3] = [0.2126, 0.7152, 0.0722];

/// The luminance of linear Rec. 709 RGB.
pub fn luminance(rgb: [f32; 3]) -> f32 {
    LUMINANCE[0] * rgb[0] + LUMINANCE[1] * rgb[1] + LUMINANCE[2] * rgb[2]
}

/// Narkowicz's ACES fit, with its 0.6 pre-exposure, of one value (>= 0), in [0, 1].
pub fn aces_filmic(x: f32) -> f32 {
    let x = 0.6 * x;
    ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0)
}

/// The filmic curve on luminance, keeping hue: RGB scaled by curve(Y) / Y, and, where
/// a channel would pass 1, blended toward the grey of the same luminance just enough
/// to fit.
fn filmic(rgb: [f32; 3]) -> [f32; 3] {
    let y = luminance(rgb);
    if y <= 0.0 {
        return [0.0; 3];
    }
    let mapped = aces_filmic(y);
    let c = rgb.map(|v| v * (mapped / y));
    let max = c[0].max(c[1]).max(c[2]);
    if max <= 1.0 {
        return c;
    }
    // Mix with grey (mapped, mapped, mapped): the chroma shrinks, hue and Y are kept
    let s = (1.0 - mapped) / (max - mapped);
    c.map(|v| (mapped + (v - mapped) * s).clamp(0.0, 1.0))
}

/// One pixel's display values in [0, 1] (linear light, before the sRGB encoding) of
/// linear radiance `rgb` already scaled by the exposure; NaN and negative values are 0.
pub fn tone_curve(rgb: [f32; 3], curve: ToneMap) -> [f32; 3] {
    // NaN fails `> 0` and becomes 0, as do negative values; infinity is capped where
    // the curves' squares stay finite
    let rgb = rgb.map(|v| if v > 0.0 { v.min(1e18) } else { 0.0 });
    match curve {
        ToneMap::Linear => rgb.map(|v| v.min(1.0)),
        ToneMap::Filmic => filmic(rgb),
        ToneMap::Agx => agx(rgb, Look::Base),
        ToneMap::AgxPunchy => agx(rgb, Look::Punchy),
    }
}

/// The sRGB transfer function (IEC 61966-2-1) of a display value in [0, 1].
pub fn srgb_encode(y: f32) -> f32 {
    if y <= 0.003_130_8 {
        12.92 * y
    } else {
        1.055 * y.powf(1.0 / 2.4) - 0.055
    }
}

/// The inverse of [`srgb_encode`].
pub fn srgb_decode(s: f32) -> f32 {
    if s <= 0.040_45 {
        s / 12.92
    } else {
        ((s + 0.055) / 1.055).powf(2.4)
    }
}

/// One pixel: scale by 2^exposure, apply the curve, encode with the sRGB OETF, round to
/// 8 bits (no dither; [`crate::encode_display`] dithers whole images).
pub fn tonemap(rgb: [f32; 3], exposure: f32, curve: ToneMap) -> [u8; 3] {
    let k = exposure.exp2();
    tone_curve(rgb.map(|c| c * k), curve).map(|y| (srgb_encode(y) * 255.0 + 0.5) as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The curves, for loops.
    const CURVES: [ToneMap; 4] = [
        ToneMap::Linear,
        ToneMap::Filmic,
        ToneMap::Agx,
        ToneMap::AgxPunchy,
    ];

    /// The hue angle of linear RGB, in degrees (opponent axes of the chroma plane).
    fn hue(c: [f32; 3]) -> f32 {
        let a = c[0] - 0.5 * (c[1] + c[2]);
        let b = 0.866_025_4 * (c[1] - c[2]);
        b.atan2(a).to_degrees()
    }

    #[test]
    fn srgb_midpoints_and_nan_safety() {
        assert_eq!(tonemap([0.22; 3], 0.0, ToneMap::Linear)[0], 129); // sRGB 0.5074
        assert_eq!(tonemap([0.5; 3], 1.0, ToneMap::Linear)[0], 255);
        for curve in CURVES {
            assert_eq!(
                tonemap([f32::NAN, -1.0, 0.0], 0.0, curve),
                [0; 3],
                "{curve}"
            );
            let white = tonemap([f32::INFINITY; 3], 0.0, curve);
            assert!(white.iter().all(|&v| v >= 254), "{curve}: {white:?}");
            let blue = tonemap([f32::NAN, -1.0, 1e9], 0.0, curve);
            assert!(blue[2] >= 254, "{curve}: {blue:?}");
        }
        assert!((srgb_decode(srgb_encode(0.3)) - 0.3).abs() < 1e-6);
    }

    #[test]
    fn curves_fixed_points() {
        for curve in CURVES {
            // Black stays black, and a very bright grey reaches white
            assert_eq!(tone_curve([0.0; 3], curve), [0.0; 3], "{curve}");
            let white = tone_curve([1e4; 3], curve);
            assert!(
                white.iter().all(|&v| v > 0.99 && v <= 1.0),
                "{curve}: {white:?}"
            );
        }
        // Linear is the identity below 1
        assert_eq!(
            tone_curve([0.25, 0.5, 1.0], ToneMap::Linear),
            [0.25, 0.5, 1.0]
        );
        assert_eq!(tone_curve([2.0; 3], ToneMap::Linear), [1.0; 3]);
        // The ACES reference maps scene mid grey 0.18 to about 0.14 (the fit without
        // its 0.6 pre-exposure gave 0.27, a stop brighter)
        let g = tone_curve([0.18; 3], ToneMap::Filmic)[0];
        assert!((g - 0.140).abs() < 0.003, "{g}");
        // AgX maps mid grey to about 0.18 display-linear (Blender 4: sRGB 0.46)
        let g = tone_curve([0.18; 3], ToneMap::Agx)[0];
        assert!((0.15..0.22).contains(&g), "{g}");
        // Greys stay grey (the rows of AgX's published matrices sum to 1 within 1.4e-4)
        for curve in CURVES {
            let c = tone_curve([0.7; 3], curve);
            assert!(
                (c[0] - c[1]).abs() < 1e-3 && (c[1] - c[2]).abs() < 1e-3,
                "{c:?}"
            );
        }
    }

    #[test]
    fn the_punchy_look_deepens_midtones_and_colour() {
        // Mid grey: the display-encoded 0.5 of AgX base raised to 1.35 (0.39)
        let base = tone_curve([0.18; 3], ToneMap::Agx)[0];
        let punchy = tone_curve([0.18; 3], ToneMap::AgxPunchy)[0];
        let encoded = base.powf(1.0 / 2.2);
        assert!(
            (punchy.powf(1.0 / 2.2) - encoded.powf(1.35)).abs() < 1e-3,
            "{base} {punchy}"
        );
        // A sky blue: more chroma, about the same hue
        let chroma = |c: [f32; 3]| {
            let y = luminance(c);
            c.iter().map(|v| (v - y).abs()).sum::<f32>() / y
        };
        let sky = [0.1, 0.2, 0.5];
        let (b, p) = (
            tone_curve(sky, ToneMap::Agx),
            tone_curve(sky, ToneMap::AgxPunchy),
        );
        assert!(chroma(p) > 1.3 * chroma(b), "{b:?} {p:?}");
        assert!((hue(p) - hue(b)).abs() < 5.0, "{} {}", hue(b), hue(p));
    }

    #[test]
    fn curves_are_monotonic() {
        for curve in CURVES {
            for colour in [[1.0, 1.0, 1.0], [1.0, 0.4, 0.1], [0.1, 0.3, 1.0]] {
                let mut last = [0.0f32; 3];
                let mut last_y = 0.0;
                for i in 0..=400 {
                    // 2^-12 to 2^8 in steps of 1/20 stop
                    let k = (i as f32 / 20.0 - 12.0).exp2();
                    let c = tone_curve(colour.map(|v| v * k), curve);
                    let y = luminance(c);
                    // AgX near white: once one channel saturates, the outset
                    // matrix's negative terms lower luminance by up to 4e-5 as the
                    // others rise (a tenth of an 8-bit step)
                    // (the punchy look's saturation, there, by up to 2e-4: a
                    // twentieth of an 8-bit step at white)
                    let slack = match curve {
                        ToneMap::Agx => 1e-4,
                        ToneMap::AgxPunchy => 3e-4,
                        _ => 1e-6,
                    };
                    assert!(
                        y >= last_y - slack,
                        "{curve} {colour:?} at {k}: {y} < {last_y}"
                    );
                    if curve == ToneMap::Linear || colour == [1.0; 3] {
                        // Per channel too (filmic and AgX desaturate bright colours:
                        // a strong channel may then fall a little toward white)
                        for ch in 0..3 {
                            assert!(c[ch] >= last[ch] - 1e-5, "{curve} {colour:?} ch {ch}");
                        }
                    }
                    let max = c[0].max(c[1]).max(c[2]);
                    assert!(max <= 1.0 && c.iter().all(|&v| v >= 0.0));
                    last = c;
                    last_y = y;
                }
            }
        }
    }

    #[test]
    fn filmic_keeps_hue_where_per_channel_shifts_it() {
        for colour in [
            [1.0, 0.4, 0.1],
            [0.1, 0.3, 1.0],
            [0.2, 1.0, 0.3],
            [1.0, 0.1, 0.8],
        ] {
            let h = hue(colour);
            for k in [0.05f32, 0.5, 2.0, 8.0] {
                let c = tone_curve(colour.map(|v| v * k), ToneMap::Filmic);
                assert!(
                    (hue(c) - h).abs() < 0.05,
                    "{colour:?} x {k}: {} vs {h}",
                    hue(c)
                );
            }
            // Far past white, white
            let c = tone_curve(colour.map(|v| v * 1e3), ToneMap::Filmic);
            assert_eq!(c, [1.0; 3]);
        }
        // The fit applied per channel (the old curve) turns orange yellow
        let orange = [4.0, 1.6, 0.4];
        let per_channel = orange.map(aces_filmic);
        assert!((hue(per_channel) - hue(orange)).abs() > 5.0);
        // Bright highlights desaturate toward white, keeping luminance
        let hot = tone_curve([40.0, 4.0, 0.4], ToneMap::Filmic);
        let y = aces_filmic(luminance([40.0, 4.0, 0.4]));
        assert!((luminance(hot) - y).abs() < 1e-4 && hot[0] <= 1.0 && hot[2] > 0.2);
    }

    #[test]
    fn exposure_round_trips() {
        // One stop up on half the radiance is the same pixel
        for curve in CURVES {
            for v in [0.01f32, 0.1, 0.3, 1.0, 5.0] {
                let c = [v, 0.5 * v, 0.25 * v];
                let half = c.map(|x| 0.5 * x);
                assert_eq!(tonemap(half, 1.0, curve), tonemap(c, 0.0, curve));
                assert_eq!(
                    tonemap(c.map(|x| 8.0 * x), -3.0, curve),
                    tonemap(c, 0.0, curve)
                );
            }
        }
        // Linear undoes: decoding the sRGB byte and removing the exposure gives the value
        let v = 0.05f32;
        let byte = tonemap([v; 3], 2.0, ToneMap::Linear)[0];
        let back = srgb_decode(byte as f32 / 255.0) / 4.0;
        assert!((back - v).abs() < 0.002, "{back}");
    }

    #[test]
    fn names_parse_and_print() {
        for curve in CURVES {
            assert_eq!(curve.name().parse::<ToneMap>(), Ok(curve));
            assert_eq!(curve.to_string(), curve.name());
        }
        assert_eq!("clamp".parse::<ToneMap>(), Ok(ToneMap::Linear));
        assert_eq!("AgX".parse::<ToneMap>(), Ok(ToneMap::Agx));
        assert!("aces".parse::<ToneMap>().is_err(), "as in scene files");
        let e = "reinhard".parse::<ToneMap>().unwrap_err().to_string();
        assert_eq!(
            e,
            "unknown tone map \"reinhard\": expected linear, filmic, agx or agx_punchy (clamp is linear)"
        );
    }
}
