//! The flags of the display transform and the file formats (`--exposure`,
//! `--tonemap`, `--no-dither`, `--png-alpha`, `--png-bits`; `--exr-half`,
//! `--exr-compression`), shared by `render` and `tonemap`. Each overrides its
//! `[output]` key of the scene.

use voltrace_image::{BitDepth, Exposure, ExrCompression, ToneMap};
use voltrace_scene::OutputSettings;

/// The PNG's display transform and format.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct PngFlags {
    /// Exposure in stops (EV): a number, `auto` (the image's log-average luminance to
    /// mid grey 0.18) or `auto+EV` / `auto-EV`. Overrides output.exposure. The EXR is
    /// always linear and unscaled.
    #[arg(long, allow_hyphen_values = true, value_name = "EV|auto")]
    pub exposure: Option<Exposure>,
    /// The PNG's tone curve: agx (Blender 4's AgX), agx_punchy (AgX with Blender's
    /// Punchy look), filmic (ACES fit, hue kept) or linear (clip at 1; `clamp` is the
    /// same). Overrides output.tonemap.
    #[arg(long, value_name = "CURVE")]
    pub tonemap: Option<ToneMap>,
    /// Round 8-bit PNGs without dither (bands in smooth gradients).
    #[arg(long)]
    pub no_dither: bool,
    /// Add an alpha channel to the PNG: 1 - transmittance of the media along the
    /// camera rays (straight colour; a constant backdrop is taken out).
    #[arg(long)]
    pub png_alpha: bool,
    /// Bits per PNG channel: 8 (dithered) or 16.
    #[arg(long, value_name = "8|16", value_parser = png_bits)]
    pub png_bits: Option<BitDepth>,
}

/// The EXR's format.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ExrFlags {
    /// Write the EXR's colour channels as half floats (Z and variance stay 32-bit).
    #[arg(long)]
    pub exr_half: bool,
    /// The EXR's compression: zip (the default), piz, rle or none.
    #[arg(long, value_name = "zip|piz|rle|none")]
    pub exr_compression: Option<ExrCompression>,
}

/// Parses `--png-bits`.
fn png_bits(s: &str) -> Result<BitDepth, String> {
    match s {
        "8" => Ok(BitDepth::Eight),
        "16" => Ok(BitDepth::Sixteen),
        _ => Err(format!("{s}: expected 8 or 16")),
    }
}

impl PngFlags {
    /// Writes the flags given over `o`.
    pub fn apply(&self, o: &mut OutputSettings) {
        if let Some(e) = self.exposure {
            o.exposure = e;
        }
        if let Some(t) = self.tonemap {
            o.tonemap = t;
        }
        if self.no_dither {
            o.dither = false;
        }
        if self.png_alpha {
            o.alpha = true;
        }
        if let Some(d) = self.png_bits {
            o.png_depth = d;
        }
    }
}

impl ExrFlags {
    /// Writes the flags given over `o`.
    pub fn apply(&self, o: &mut OutputSettings) {
        if self.exr_half {
            o.exr_half = true;
        }
        if let Some(c) = self.exr_compression {
            o.exr_compression = c;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_override_the_scene_and_absent_ones_keep_it() {
        let scene = OutputSettings {
            exposure: Exposure::fixed(1.0),
            tonemap: ToneMap::Filmic,
            alpha: true,
            ..OutputSettings::default()
        };
        let mut o = scene;
        PngFlags::default().apply(&mut o);
        ExrFlags::default().apply(&mut o);
        assert_eq!(o, scene);
        let flags = PngFlags {
            exposure: Some("auto-1".parse().unwrap()),
            tonemap: Some(ToneMap::Linear),
            no_dither: true,
            png_alpha: false,
            png_bits: Some(BitDepth::Sixteen),
        };
        flags.apply(&mut o);
        ExrFlags {
            exr_half: true,
            exr_compression: Some(ExrCompression::Rle),
        }
        .apply(&mut o);
        assert_eq!(
            o.exposure,
            Exposure {
                stops: -1.0,
                auto: true
            }
        );
        assert_eq!(
            (o.tonemap, o.dither, o.alpha),
            (ToneMap::Linear, false, true)
        );
        assert_eq!(o.png_depth, BitDepth::Sixteen);
        assert!(o.exr_half && o.exr_compression == ExrCompression::Rle);
        assert!(png_bits("12").unwrap_err().contains("expected 8 or 16"));
    }
}
