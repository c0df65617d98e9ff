//! `voltrace render`.

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::time::Instant;
use voltrace_image::ToneMap;
use voltrace_render::{Film, RenderStats};
use voltrace_scene::{LoadedScene, ToneCurve};

/// Render a scene file.
#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// The scene file (TOML; see docs/SCENES.md).
    pub scene: PathBuf,
    /// Output image: writes OUT with extension .png (tone-mapped) and .exr (linear RGBA).
    #[arg(short, long, default_value = "out.png")]
    pub output: PathBuf,
    /// Override render.width.
    #[arg(long)]
    pub width: Option<usize>,
    /// Override render.height.
    #[arg(long)]
    pub height: Option<usize>,
    /// Override render.spp (samples per pixel).
    #[arg(long)]
    pub spp: Option<usize>,
    /// Override render.seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override render.step (voxels).
    #[arg(long)]
    pub step: Option<f32>,
    /// Override render.integrator: single_scatter, path or p1.
    #[arg(long)]
    pub integrator: Option<String>,
    /// Override render.max_depth (path: scattering events, -1 unlimited).
    #[arg(long, allow_hyphen_values = true)]
    pub max_depth: Option<i64>,
    /// Skip the PNG.
    #[arg(long)]
    pub no_png: bool,
    /// Skip the EXR.
    #[arg(long)]
    pub no_exr: bool,
    /// No progress bar or summary.
    #[arg(short, long)]
    pub quiet: bool,
}

pub fn run(a: RenderArgs) -> Result<()> {
    let png = a.output.with_extension("png");
    let exr = a.output.with_extension("exr");
    let loaded = load_scene(&a.scene, |d| {
        if let Some(v) = a.width {
            d.render.width = v;
        }
        if let Some(v) = a.height {
            d.render.height = v;
        }
        if let Some(v) = a.spp {
            d.render.spp = v;
        }
        if let Some(v) = a.seed {
            d.render.seed = v;
        }
        if let Some(v) = a.step {
            d.render.step = v;
        }
        if let Some(v) = &a.integrator {
            d.render.integrator = v.clone();
        }
        if let Some(v) = a.max_depth {
            d.render.max_depth = v;
        }
    })?;
    let (film, stats, seconds) = render(&loaded, a.quiet)?;
    if !a.no_png {
        write_png(&png, &film, &loaded)?;
    }
    if !a.no_exr {
        write_exr(&exr, &film)?;
    }
    if !a.quiet {
        let outputs: Vec<String> = [
            (!a.no_png).then(|| png.display().to_string()),
            (!a.no_exr).then(|| exr.display().to_string()),
        ]
        .into_iter()
        .flatten()
        .collect();
        eprintln!(
            "{} {}x{} at {} spp in {:.2} s (light pass {:.2} s, eye pass {:.2} s) -> {}",
            loaded.integrator.name(),
            film.width,
            film.height,
            loaded.settings.spp,
            seconds,
            stats.light_pass_seconds,
            stats.eye_pass_seconds,
            outputs.join(", ")
        );
        if let Some((iterations, residual)) = stats.solver {
            eprintln!(
                "p1 solve {:.2} s: {iterations} iterations, relative residual {residual:.2e}",
                stats.solve_seconds
            );
        }
    }
    Ok(())
}

/// Loads a scene file, applying command-line overrides.
pub fn load_scene(
    path: &Path,
    tweak: impl FnOnce(&mut voltrace_scene::SceneDesc),
) -> Result<LoadedScene> {
    Ok(voltrace_scene::load_with(path, tweak)?)
}

/// Renders with a progress bar (hidden when stderr is not a terminal or `quiet`).
pub fn render(loaded: &LoadedScene, quiet: bool) -> Result<(Film, RenderStats, f64)> {
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(loaded.settings.height as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} rendering [{bar:40}] {pos}/{len} rows {elapsed} (eta {eta})",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    let start = Instant::now();
    let result = loaded
        .integrator
        .render_with_stats(&loaded.scene, &loaded.settings, &|rows| {
            bar.set_position(rows as u64)
        })
        .context("rendering failed");
    bar.finish_and_clear();
    let (film, stats) = result?;
    Ok((film, stats, start.elapsed().as_secs_f64()))
}

/// The linear EXR: RGBA, plus the variance layer when the integrator estimated one.
pub fn write_exr(path: &Path, film: &Film) -> Result<()> {
    match &film.variance {
        Some(v) => {
            let var: Vec<f32> = v.iter().flat_map(|c| c.to_array()).collect();
            voltrace_image::write_exr_with_variance(
                path,
                film.width,
                film.height,
                &film.to_rgba(),
                &var,
            )?
        }
        None => voltrace_image::write_exr(path, film.width, film.height, &film.to_rgba())?,
    }
    Ok(())
}

fn write_png(path: &Path, film: &Film, loaded: &LoadedScene) -> Result<()> {
    let rgb: Vec<[f32; 3]> = film.rgb.iter().map(|c| c.to_array()).collect();
    let curve = match loaded.output.tonemap {
        ToneCurve::Clamp => ToneMap::Clamp,
        ToneCurve::Filmic => ToneMap::Filmic,
    };
    voltrace_image::write_png(
        path,
        film.width,
        film.height,
        &rgb,
        loaded.output.exposure,
        curve,
    )?;
    Ok(())
}
