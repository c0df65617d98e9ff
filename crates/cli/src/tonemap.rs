//! `voltrace tonemap`: a linear OpenEXR (a render's, or any RGBA one) to a PNG, with
//! the display transform of `render` (exposure, curve, dither, alpha, bit depth).

use anyhow::{Context, Result};
use std::path::PathBuf;
use voltrace_scene::OutputSettings;

/// Tone-map an OpenEXR file to a PNG.
#[derive(clap::Args, Debug)]
pub struct TonemapArgs {
    /// The linear OpenEXR file (RGBA; A is used with --png-alpha).
    pub input: PathBuf,
    /// The PNG to write.
    #[arg(short, long)]
    pub output: PathBuf,
    /// A scene file whose [output] keys (exposure, tonemap, ...) are the defaults.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    #[command(flatten)]
    pub png: crate::image_flags::PngFlags,
    /// Print nothing but errors and warnings.
    #[arg(short, long)]
    pub quiet: bool,
}

pub fn run(a: TonemapArgs) -> Result<()> {
    crate::output::check_file("-o", &a.output, &["png"], &[], &[&a.input])?;
    // The scene's [output] keys, then the flags over them
    let mut output = match &a.scene {
        Some(scene) => crate::render::load_scene(scene, |_| {})?.output,
        None => OutputSettings::default(),
    };
    a.png.apply(&mut output);
    let (width, height, rgba) = voltrace_image::read_exr_rgba(&a.input)
        .with_context(|| format!("{}: cannot read as OpenEXR", a.input.display()))?;
    let windows = voltrace_image::read_exr_windows(&a.input)?;
    // The dither follows the pixels' place in the whole image (a crop's data window)
    let origin = [
        (windows.data[0] - windows.display[0]).max(0) as usize,
        (windows.data[1] - windows.display[1]).max(0) as usize,
    ];
    let rgb: Vec<[f32; 3]> = rgba.chunks_exact(4).map(|p| [p[0], p[1], p[2]]).collect();
    let alpha: Vec<f32> = rgba.chunks_exact(4).map(|p| p[3]).collect();
    let options = voltrace_image::DisplayOptions {
        origin,
        ..output.display_options()
    };
    let mut staged = crate::output::Staged::new();
    let mut stops = 0.0;
    staged.write(&a.output, |t| {
        stops = voltrace_image::write_png_with(t, width, height, &rgb, Some(&alpha), &options)?;
        Ok(())
    })?;
    staged.commit()?;
    if !rgb.iter().any(|c| c[0].max(c[1]).max(c[2]) > 0.0) {
        eprintln!(
            "warning: {} is black: every pixel is 0 (or not a number)",
            a.input.display()
        );
    }
    if !a.quiet {
        eprintln!(
            "{} ({width}x{height}): exposure {} ({stops:+.2} stops), {} -> {}",
            a.input.display(),
            output.exposure,
            output.tonemap,
            a.output.display()
        );
    }
    Ok(())
}
