//! `[render]` and `[output]`: image and march settings, the integrator, the display
//! transform.

use super::p1::p1_integrator;
use crate::checks::finite;
use crate::desc::{FilterDesc, OutputDesc, RenderDesc};
use crate::error::{SceneError, Source};
use crate::job::IntegratorKind;
use voltrace_image::{BitDepth, DisplayOptions, Exposure, ExrCompression, ExrOptions, ToneMap};
use voltrace_render::{
    Integrator, LightGridSettings, PathTracer, PixelFilter, RenderError, RenderSettings,
    SingleScatter,
};

/// `[output]` settings: the PNG's display transform and how the files are written.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputSettings {
    /// Exposure: stops, or automatic plus stops.
    pub exposure: Exposure,
    /// Display curve.
    pub tonemap: ToneMap,
    /// Dither 8-bit PNGs.
    pub dither: bool,
    /// An alpha channel in the PNG.
    pub alpha: bool,
    /// Bits per PNG channel.
    pub png_depth: BitDepth,
    /// Half-float colour channels in the EXR.
    pub exr_half: bool,
    /// The EXR's compression.
    pub exr_compression: ExrCompression,
}

impl OutputSettings {
    /// The PNG's display options (the whole image from its corner).
    pub fn display_options(&self) -> DisplayOptions {
        DisplayOptions {
            exposure: self.exposure,
            curve: self.tonemap,
            dither: self.dither,
            alpha: self.alpha,
            depth: self.png_depth,
            origin: [0, 0],
        }
    }

    /// The EXR's options (the whole image from its corner).
    pub fn exr_options(&self) -> ExrOptions {
        ExrOptions {
            half: self.exr_half,
            compression: self.exr_compression,
            ..ExrOptions::default()
        }
    }
}

impl Default for OutputSettings {
    /// A scene file's defaults (`[output]` left out).
    fn default() -> Self {
        let desc = OutputDesc::default();
        Self {
            exposure: desc.exposure,
            tonemap: desc.tonemap.into(),
            dither: desc.dither,
            alpha: desc.alpha,
            png_depth: BitDepth::Eight,
            exr_half: desc.exr_half,
            exr_compression: desc.exr_compression,
        }
    }
}

/// The image, sampling and march settings of `[render]`.
pub(crate) fn render_settings(r: &RenderDesc, src: &Source) -> Result<RenderSettings, SceneError> {
    let filter = match r.filter {
        FilterDesc::Box => PixelFilter::Box,
        FilterDesc::Gaussian { stddev, radius } => {
            PixelFilter::gaussian(stddev, radius).map_err(|m| src.error("render.filter", m))?
        }
    };
    let settings = RenderSettings {
        width: r.width,
        height: r.height,
        spp: r.spp,
        seed: r.seed,
        step: r.step,
        step_length: r.step_length,
        min_transmittance: r.min_transmittance,
        light_grid: LightGridSettings {
            method: r.light_grid_method,
            scale: r.light_grid_scale,
            resolution: r.light_grid_resolution,
            budget: r.light_grid_budget,
            sky_directions: r.sky_directions,
            area_light_points: r.area_light_points,
            ..LightGridSettings::default()
        },
        specular_depth: r.specular_depth,
        window: None,
        fast_march: true,
        filter,
    };
    settings.validate().map_err(|e| match e {
        RenderError::Settings { key, message } => src.error(key, message),
        other => src.error("render", other.to_string()),
    })?;
    Ok(settings)
}

/// The integrator `[render] integrator` names, with its own keys.
pub(crate) fn integrator(r: &RenderDesc, src: &Source) -> Result<Integrator, SceneError> {
    let max_depth = match r.max_depth {
        -1 => None,
        d if d >= 1 => {
            voltrace_core::limits::DEPTH
                .check(d as u64)
                .map_err(|m| src.error("render.max_depth", m))?;
            Some(d.min(u32::MAX as i64) as u32)
        }
        d => {
            return Err(src.error(
                "render.max_depth",
                format!("{d}: must be -1 (unlimited) or at least 1"),
            ))
        }
    };
    if !(0.0..=4.0).contains(&r.path_lobe_split) {
        return Err(src.error(
            "render.path_lobe_split",
            format!("{}: must be in [0, 4]", r.path_lobe_split),
        ));
    }
    if !(0.0..1.0).contains(&r.path_lobe_mix) {
        return Err(src.error(
            "render.path_lobe_mix",
            format!("{}: must be in [0, 1)", r.path_lobe_mix),
        ));
    }
    // A name, not an enum: command-line and Python overrides set it after parsing
    let Ok(kind) = r.integrator.parse::<IntegratorKind>() else {
        let names = IntegratorKind::ALL.map(|k| format!("\"{}\"", k.name()));
        return Err(src.error(
            "render.integrator",
            format!(
                "unknown integrator \"{}\"; available: {}",
                r.integrator,
                names.join(", ")
            ),
        ));
    };
    Ok(match kind {
        IntegratorKind::SingleScatter => Integrator::SingleScatter(SingleScatter),
        IntegratorKind::Path => Integrator::Path(PathTracer {
            max_depth,
            rr_depth: r.rr_depth,
            lobe_split: r.path_lobe_split,
            lobe_mix: r.path_lobe_mix,
            ..PathTracer::default()
        }),
        IntegratorKind::P1 => p1_integrator(r, src)?,
    })
}

/// The display transform of `[output]`.
pub(crate) fn output_settings(o: &OutputDesc, src: &Source) -> Result<OutputSettings, SceneError> {
    finite(src, "output.exposure", &[o.exposure.stops])?;
    let png_depth = match o.png_bits {
        8 => BitDepth::Eight,
        16 => BitDepth::Sixteen,
        n => return Err(src.error("output.png_bits", format!("{n}: expected 8 or 16"))),
    };
    Ok(OutputSettings {
        exposure: o.exposure,
        tonemap: o.tonemap.into(),
        dither: o.dither,
        alpha: o.alpha,
        png_depth,
        exr_half: o.exr_half,
        exr_compression: o.exr_compression,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::tests::{desc_of, source, MINIMAL};
    use voltrace_render::LightGridMethod;

    /// The scene text with `render` as its `[render]` table.
    fn text(render: &str) -> String {
        format!("{MINIMAL}[render]\n{render}\n")
    }

    fn settings_of(render: &str) -> Result<RenderSettings, String> {
        let t = text(render);
        render_settings(&desc_of(&t).render, &source(&t)).map_err(|e| e.to_string())
    }

    fn integrator_of(render: &str) -> Result<Integrator, String> {
        let t = text(render);
        integrator(&desc_of(&t).render, &source(&t)).map_err(|e| e.to_string())
    }

    #[test]
    fn settings_take_the_scene_values() {
        let s =
            settings_of("width = 16\nheight = 8\nspp = 3\nlight_grid_method = \"march\"").unwrap();
        assert_eq!((s.width, s.height, s.spp), (16, 8, 3));
        assert_eq!(s.light_grid.method, LightGridMethod::March);
        assert_eq!(
            settings_of("").unwrap().light_grid.method,
            LightGridMethod::Columns
        );
    }

    #[test]
    fn bad_settings_name_their_key_and_line() {
        let e = settings_of("width = 0").unwrap_err();
        assert!(e.starts_with("s.toml:5: render.width: 0 pixels"), "{e}");
        let t = text("light_grid_method = \"rays\"");
        let e = crate::parse(&t, "s.toml".as_ref()).unwrap_err().to_string();
        assert_eq!(
            e,
            "s.toml:5: render.light_grid_method: unknown variant `rays`, expected `columns` or `march`"
        );
    }

    #[test]
    fn integrators_by_name() {
        assert_eq!(integrator_of("").unwrap().name(), "single_scatter");
        let Integrator::Path(p) =
            integrator_of("integrator = \"path\"\nmax_depth = 4\nrr_depth = 2").unwrap()
        else {
            panic!("a path tracer")
        };
        assert_eq!((p.max_depth, p.rr_depth), (Some(4), 2));
        let Integrator::Path(p) = integrator_of("integrator = \"path\"").unwrap() else {
            panic!("a path tracer")
        };
        assert_eq!(p.max_depth, None);
        assert_eq!(integrator_of("integrator = \"p1\"").unwrap().name(), "p1");
    }

    #[test]
    fn bad_integrator_keys_name_their_key_and_line() {
        let e = integrator_of("integrator = \"p2\"").unwrap_err();
        assert!(
            e.starts_with("s.toml:5: render.integrator: unknown integrator \"p2\""),
            "{e}"
        );
        let e = integrator_of("integrator = \"path\"\nmax_depth = 0").unwrap_err();
        assert_eq!(
            e,
            "s.toml:6: render.max_depth: 0: must be -1 (unlimited) or at least 1"
        );
        let e = integrator_of("integrator = \"path\"\npath_lobe_split = 4.5").unwrap_err();
        assert_eq!(
            e,
            "s.toml:6: render.path_lobe_split: 4.5: must be in [0, 4]"
        );
        let e = integrator_of("integrator = \"path\"\npath_lobe_mix = 1").unwrap_err();
        assert_eq!(e, "s.toml:6: render.path_lobe_mix: 1: must be in [0, 1)");
        let e = integrator_of("integrator = \"path\"\npath_lobe_mix = nan").unwrap_err();
        assert!(e.starts_with("s.toml:6: render.path_lobe_mix: NaN"), "{e}");
        let Integrator::Path(p) =
            integrator_of("integrator = \"path\"\npath_lobe_split = 0\npath_lobe_mix = 0.25")
                .unwrap()
        else {
            panic!("a path tracer")
        };
        assert_eq!((p.lobe_split, p.lobe_mix), (0.0, 0.25));
    }

    #[test]
    fn output_settings_and_tone_curves() {
        let t = format!("{MINIMAL}[output]\nexposure = 1.5\ntonemap = \"clamp\"\n");
        let o = output_settings(&desc_of(&t).output, &source(&t)).unwrap();
        assert_eq!(
            (o.exposure, o.tonemap),
            (Exposure::fixed(1.5), ToneMap::Linear)
        );
        assert_eq!(
            o,
            OutputSettings {
                exposure: Exposure::fixed(1.5),
                tonemap: ToneMap::Linear,
                ..OutputSettings::default()
            }
        );
        for (name, curve) in [
            ("linear", ToneMap::Linear),
            ("filmic", ToneMap::Filmic),
            ("agx", ToneMap::Agx),
            ("agx_punchy", ToneMap::AgxPunchy),
        ] {
            let t = format!("{MINIMAL}[output]\ntonemap = \"{name}\"\nexposure = -2\n");
            let o = output_settings(&desc_of(&t).output, &source(&t)).unwrap();
            assert_eq!((o.tonemap, o.exposure), (curve, Exposure::fixed(-2.0)));
        }
        let t = format!(
            "{MINIMAL}[output]\nexposure = \"auto-0.5\"\ndither = false\nalpha = true\n\
             png_bits = 16\nexr_half = true\nexr_compression = \"piz\"\n"
        );
        let o = output_settings(&desc_of(&t).output, &source(&t)).unwrap();
        assert_eq!(
            o.exposure,
            Exposure {
                stops: -0.5,
                auto: true
            }
        );
        assert!(!o.dither && o.alpha && o.exr_half);
        assert_eq!(
            (o.png_depth, o.exr_compression),
            (BitDepth::Sixteen, ExrCompression::Piz)
        );
        assert_eq!(o.display_options().depth, BitDepth::Sixteen);
        assert_eq!(o.exr_options().compression, ExrCompression::Piz);
        let t = format!("{MINIMAL}[output]\ntonemap = \"aces\"\n");
        let e = crate::parse(&t, "s.toml".as_ref()).unwrap_err().to_string();
        assert_eq!(
            e,
            "s.toml:5: output.tonemap: unknown variant `aces`, expected one of `clamp`, `linear`, `filmic`, `agx`, `agx_punchy`"
        );
        let t = format!("{MINIMAL}[output]\nexposure = \"bright\"\n");
        let e = crate::parse(&t, "s.toml".as_ref()).unwrap_err().to_string();
        assert!(
            e.starts_with("s.toml:5: output.exposure: exposure \"bright\": expected stops"),
            "{e}"
        );
        let t = format!("{MINIMAL}[output]\npng_bits = 12\n");
        let e = output_settings(&desc_of(&t).output, &source(&t))
            .unwrap_err()
            .to_string();
        assert_eq!(e, "s.toml:5: output.png_bits: 12: expected 8 or 16");
        let t = format!("{MINIMAL}[output]\nexr_compression = \"b44\"\n");
        let e = crate::parse(&t, "s.toml".as_ref()).unwrap_err().to_string();
        assert!(
            e.contains("output.exr_compression: unknown variant `b44`"),
            "{e}"
        );
        let t = format!("{MINIMAL}[output]\nexposure = nan\n");
        let e = output_settings(&desc_of(&t).output, &source(&t))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("s.toml:5: output.exposure: "), "{e}");
    }
}
