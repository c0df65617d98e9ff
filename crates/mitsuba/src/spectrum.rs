//! `<rgb>` and `<spectrum>` values as RGB, as Mitsuba's RGB variants read them: a
//! single number is grey; `wavelength:value` pairs are integrated against the CIE 1931
//! colour matching functions over 360-830 nm (the values linearly interpolated, zero
//! outside the listed range), divided by the integral of y-bar and taken to linear
//! sRGB, clamped to [0, 1] except for emitters. voltrace's CMFs are the analytic fit of
//! Wyman et al. 2013 where Mitsuba tabulates them: colours agree to about 1%.

use crate::error::MitsubaError;
use crate::transform::numbers;
use crate::xml::Element;
use voltrace_core::blackbody::{cie_xyz, xyz_to_linear_srgb};

/// The colour of an `<rgb value="r, g, b">` (or one grey number).
pub fn rgb(e: &Element) -> Result<[f32; 3], MitsubaError> {
    let v = e.required("value")?;
    match numbers(e, v)?[..] {
        [g] => Ok([g as f32; 3]),
        [r, g, b] => Ok([r as f32, g as f32, b as f32]),
        _ => Err(e.error(format!("value=\"{v}\": expected three numbers r, g, b"))),
    }
}

/// The colour of a `<spectrum>`: one number (grey) or `wavelength:value` pairs;
/// `emitter` leaves it unclamped.
pub fn spectrum(e: &Element, emitter: bool) -> Result<[f32; 3], MitsubaError> {
    if e.attr("filename").is_some() {
        return Err(e.error("spectrum files are not supported yet: give value=\"...\""));
    }
    let v = e.required("value")?;
    if !v.contains(':') {
        return match numbers(e, v)?[..] {
            [g] => Ok([g as f32; 3]),
            _ => Err(e.error(format!(
                "value=\"{v}\": expected one number or wavelength:value pairs"
            ))),
        };
    }
    if emitter {
        return Err(e.error(
            "wavelength:value spectra of emitters are not supported yet (Mitsuba's RGB \
             variants weigh them by the D65 illuminant): give an <rgb>",
        ));
    }
    let mut pairs = Vec::new();
    for item in v.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let parsed = item.split_once(':').and_then(|(l, x)| {
            Some((l.trim().parse::<f64>().ok()?, x.trim().parse::<f64>().ok()?))
        });
        match parsed {
            Some((l, x)) if l.is_finite() && x.is_finite() => pairs.push((l, x)),
            _ => return Err(e.error(format!("\"{item}\" is not wavelength:value"))),
        }
    }
    if pairs.len() < 2 || pairs.windows(2).any(|w| w[1].0 <= w[0].0) {
        return Err(e.error("wavelength:value pairs need two or more wavelengths, increasing"));
    }
    Ok(list_to_srgb(&pairs, !emitter))
}

/// Linear sRGB of the piecewise-linear spectrum `pairs` (nm, value).
fn list_to_srgb(pairs: &[(f64, f64)], bounded: bool) -> [f32; 3] {
    let (mut xyz, mut y_integral) = ([0.0f64; 3], 0.0);
    let steps = 1000;
    for i in 0..steps {
        let nm = 360.0 + (830.0 - 360.0) * i as f64 / (steps - 1) as f64;
        let cmf = cie_xyz(nm);
        y_integral += cmf[1];
        let (first, last) = (pairs[0], pairs[pairs.len() - 1]);
        if nm < first.0 || nm > last.0 {
            continue;
        }
        let k = pairs
            .partition_point(|p| p.0 <= nm)
            .clamp(1, pairs.len() - 1);
        let (a, b) = (pairs[k - 1], pairs[k]);
        let t = (nm - a.0) / (b.0 - a.0);
        let value = a.1 + t * (b.1 - a.1);
        for c in 0..3 {
            xyz[c] += value * cmf[c];
        }
    }
    let c = xyz_to_linear_srgb(xyz.map(|v| v / y_integral));
    let c = if bounded {
        c.clamp(glam::Vec3::ZERO, glam::Vec3::ONE)
    } else {
        c
    };
    c.to_array()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flat_spectrum_is_equal_energy_white_and_clamped() {
        // Equal-energy white E in linear sRGB is about (1.20, 0.95, 0.91): Y = 1.
        let c = list_to_srgb(&[(300.0, 0.5), (900.0, 0.5)], false);
        let y = 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
        assert!((y - 0.5).abs() < 0.01, "{c:?}");
        assert!(c[0] > c[1] && c[1] > c[2], "{c:?}");
        let c = list_to_srgb(&[(300.0, 1.0), (900.0, 1.0)], true);
        assert_eq!(c[0], 1.0);
        // A red spectrum is red
        let c = list_to_srgb(
            &[(400.0, 0.0), (580.0, 0.0), (600.0, 1.0), (700.0, 1.0)],
            true,
        );
        assert!(c[0] > 0.5 && c[1] < 0.2 && c[2] < 0.05, "{c:?}");
    }
}
