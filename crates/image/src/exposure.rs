//! Exposure: a fixed number of stops, or automatic (the image's key brought to mid
//! grey) plus a compensation in stops.

use crate::tonemap::luminance;
use std::fmt;
use std::str::FromStr;

/// Scene mid grey: automatic exposure brings the image's key (log-average luminance)
/// here.
pub const MID_GREY: f32 = 0.18;

/// The widest automatic exposure, in stops either way.
const MAX_AUTO_STOPS: f32 = 24.0;

/// Pixels darker than this fraction of the brightest one (about 16 stops below) are
/// left out of the key: a black background would pull it to zero.
const KEY_FLOOR: f32 = 1.0 / 65536.0;

/// The exposure of a display transform: `stops` (EV), added to the automatic exposure
/// when `auto`. Parses from `"1.5"`, `"auto"`, `"auto+1"` or `"auto-0.5"`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Exposure {
    /// Stops, or the compensation on top of the automatic exposure.
    pub stops: f32,
    /// Whether the image's key is brought to mid grey first.
    pub auto: bool,
}

impl Exposure {
    /// A fixed exposure of `stops`.
    pub fn fixed(stops: f32) -> Self {
        Self { stops, auto: false }
    }

    /// The stops to scale `rgb` (linear) by: [`auto_exposure`] plus the compensation
    /// when automatic, else the fixed stops.
    pub fn stops_for(&self, rgb: &[[f32; 3]]) -> f32 {
        if self.auto {
            auto_exposure(rgb) + self.stops
        } else {
            self.stops
        }
    }
}

impl fmt::Display for Exposure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.auto, self.stops) {
            (false, s) => write!(f, "{s}"),
            (true, 0.0) => f.write_str("auto"),
            (true, s) => write!(f, "auto{s:+}"),
        }
    }
}

/// An exposure that does not parse; the message says what is expected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("exposure \"{0}\": expected stops (e.g. 1.5 or -0.5), auto, or auto+STOPS (e.g. auto-1)")]
pub struct BadExposure(pub String);

impl FromStr for Exposure {
    type Err = BadExposure;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || BadExposure(s.to_owned());
        let text = s.trim();
        let (auto, rest) = match text.strip_prefix("auto") {
            Some(rest) => (true, rest),
            None => (false, text),
        };
        let stops = if auto && rest.is_empty() {
            0.0
        } else {
            // After `auto` the compensation carries its sign
            if auto && !rest.starts_with(['+', '-']) {
                return Err(bad());
            }
            rest.parse::<f32>().map_err(|_| bad())?
        };
        if !stops.is_finite() {
            return Err(bad());
        }
        Ok(Self { stops, auto })
    }
}

/// The stops that bring the key of `rgb` (linear) to [`MID_GREY`]: the key is the
/// geometric mean of the luminance over the pixels within 16 stops of the brightest
/// (NaN, infinite and black pixels left out). An image with no such pixel gets 0; the
/// result is within +-24 stops.
pub fn auto_exposure(rgb: &[[f32; 3]]) -> f32 {
    let lum = |c: &[f32; 3]| {
        let y = luminance(*c);
        if y.is_finite() && y > 0.0 {
            y
        } else {
            0.0
        }
    };
    let max = rgb.iter().map(lum).fold(0.0f32, f32::max);
    if max <= 0.0 {
        return 0.0;
    }
    let floor = max * KEY_FLOOR;
    // Summed in f64 in pixel order: the same value whatever the threads
    let (mut sum, mut n) = (0.0f64, 0u64);
    for y in rgb.iter().map(lum).filter(|&y| y >= floor) {
        sum += f64::from(y).log2();
        n += 1;
    }
    let key_log2 = (sum / n as f64) as f32;
    (MID_GREY.log2() - key_log2).clamp(-MAX_AUTO_STOPS, MAX_AUTO_STOPS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exposures_parse_and_print() {
        let p = |s: &str| s.parse::<Exposure>();
        assert_eq!(p("1.5"), Ok(Exposure::fixed(1.5)));
        assert_eq!(p("-0.5"), Ok(Exposure::fixed(-0.5)));
        assert_eq!(
            p("auto"),
            Ok(Exposure {
                stops: 0.0,
                auto: true
            })
        );
        assert_eq!(
            p("auto+1"),
            Ok(Exposure {
                stops: 1.0,
                auto: true
            })
        );
        assert_eq!(
            p("auto-0.5"),
            Ok(Exposure {
                stops: -0.5,
                auto: true
            })
        );
        for bad in ["", "auto1", "autox", "nan", "inf", "1 stop", "auto+"] {
            assert!(p(bad).is_err(), "{bad}");
        }
        for s in ["1.5", "auto", "auto+1", "auto-0.5"] {
            assert_eq!(p(s).unwrap().to_string(), s);
        }
        assert!(p("x").unwrap_err().to_string().contains("auto+STOPS"));
    }

    #[test]
    fn auto_exposure_brings_the_key_to_mid_grey_and_ignores_black() {
        // A uniform grey image: the key is that grey
        let grey = vec![[0.045f32; 3]; 16];
        assert!((auto_exposure(&grey) - 2.0).abs() < 1e-4);
        // Black background pixels (and NaN) do not count; the key of 0.09 and 0.36 is 0.18
        let mut img = vec![[0.0f32; 3]; 100];
        img[3] = [0.09; 3];
        img[7] = [0.36; 3];
        img[8] = [f32::NAN; 3];
        assert!(auto_exposure(&img).abs() < 1e-4, "{}", auto_exposure(&img));
        // Scaling the image by 2^k moves the exposure by -k: exposed, the same image
        let bright: Vec<[f32; 3]> = img.iter().map(|c| c.map(|v| v * 8.0)).collect();
        assert!((auto_exposure(&bright) + 3.0).abs() < 1e-4);
        assert_eq!(auto_exposure(&[[0.0; 3]; 4]), 0.0);
        assert_eq!(auto_exposure(&[]), 0.0);
        assert_eq!(auto_exposure(&[[1e-30; 3]]), MAX_AUTO_STOPS);
        let e = Exposure {
            stops: -1.0,
            auto: true,
        };
        assert!((e.stops_for(&grey) - 1.0).abs() < 1e-4);
        assert_eq!(Exposure::fixed(0.5).stops_for(&grey), 0.5);
    }
}
