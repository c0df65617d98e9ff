//! `voltrace render`.

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::cell::Cell;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use voltrace_render::{Film, Prepared, RenderStats};
use voltrace_scene::job::{show_frame, Overrides, Tile};
use voltrace_scene::LoadedScene;

/// Render a scene file.
#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// The scene file (TOML, see docs/SCENES.md; or Mitsuba 3 XML, .xml, see
    /// docs/MITSUBA.md).
    pub scene: PathBuf,
    /// A Mitsuba scene's parameter: `-D spp=64` overrides `<default name="spp">`.
    #[arg(short = 'D', value_name = "NAME=VALUE", value_parser = voltrace_mitsuba::parse_define)]
    pub define: Vec<(String, String)>,
    /// Output image: writes OUT with extension .png (tone-mapped) and .exr (linear RGBA).
    #[arg(short, long, default_value = "out.png")]
    pub output: PathBuf,
    /// Override render.width.
    #[arg(long)]
    pub width: Option<usize>,
    /// Override render.height.
    #[arg(long)]
    pub height: Option<usize>,
    /// Override render.spp (samples per pixel). Without it, an --integrator other than
    /// the scene's takes its own default: 4 for single_scatter and p1, 64 for path.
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
    /// Fast settings for a first look, for what the flags above leave: half the width
    /// and height (a quarter of the pixels), a quarter of the samples for path and one
    /// for single_scatter and p1, light grids at half resolution, twice the march step.
    #[arg(long)]
    pub preview: bool,
    /// Denoise a path render with Intel Open Image Denoise, guided by albedo and normal
    /// layers; the EXR keeps the noisy image as noisy.RGB. Needs voltrace built with
    /// `--features denoise` (docs/GUIDE.md, "Denoising").
    #[arg(long)]
    pub denoise: bool,
    /// Skip the PNG.
    #[arg(long)]
    pub no_png: bool,
    /// Skip the EXR.
    #[arg(long)]
    pub no_exr: bool,
    /// No progress bar or summary.
    #[arg(short, long)]
    pub quiet: bool,
    /// Render frames A..B (or A..=B, or one frame N) of the camera animation to
    /// OUT_NNNN.png / .exr; frames whose files exist are skipped (a rerun resumes).
    #[arg(long)]
    pub frames: Option<String>,
    /// With --frames: render frames even where their files exist.
    #[arg(long)]
    pub force: bool,
    /// Render only tile I of N horizontal bands (`--tile 2/8`, I from 0); the output is
    /// that band, bit-identical to the same rows of the whole image.
    #[arg(long, conflicts_with = "window")]
    pub tile: Option<String>,
    /// Render only the pixels x0,y0,x1,y1 (x1, y1 excluded) of the image.
    #[arg(long, value_delimiter = ',')]
    pub window: Option<Vec<usize>>,
    /// Extra EXR layers, comma-separated: depth (channel Z: expected distance to the
    /// first collision or surface), transmittance (transmittance.Y), scattering
    /// (single.RGB and multiple.RGB; path and p1 render a second time). See
    /// docs/SCENES.md, "EXR layers".
    #[arg(long, value_delimiter = ',')]
    pub layers: Vec<String>,
    #[command(flatten)]
    pub png: crate::image_flags::PngFlags,
    #[command(flatten)]
    pub exr: crate::image_flags::ExrFlags,
}

/// Checks that the format flags given have their file to act on.
fn check_format_flags(a: &RenderArgs) -> Result<()> {
    let p = &a.png;
    let png_flag = [
        (p.exposure.is_some(), "--exposure"),
        (p.tonemap.is_some(), "--tonemap"),
        (p.no_dither, "--no-dither"),
        (p.png_alpha, "--png-alpha"),
        (p.png_bits.is_some(), "--png-bits"),
    ]
    .into_iter()
    .find_map(|(given, name)| given.then_some(name));
    if let (true, Some(flag)) = (a.no_png, png_flag) {
        anyhow::bail!("{flag} applies to the PNG: it needs the PNG (drop --no-png)");
    }
    let exr_flag = [
        (a.exr.exr_half, "--exr-half"),
        (a.exr.exr_compression.is_some(), "--exr-compression"),
    ]
    .into_iter()
    .find_map(|(given, name)| given.then_some(name));
    if let (true, Some(flag)) = (a.no_exr, exr_flag) {
        anyhow::bail!("{flag} applies to the EXR: it needs the EXR (drop --no-exr)");
    }
    Ok(())
}

/// Applies the display and file format flags over the scene's `[output]`.
fn apply_output_flags(a: &RenderArgs, loaded: &mut LoadedScene) {
    a.png.apply(&mut loaded.output);
    a.exr.apply(&mut loaded.output);
}

/// Checks `--layers` before anything is rendered.
fn check_layers(a: &RenderArgs) -> Result<()> {
    let known = voltrace_render::LAYER_NAMES;
    if let Some(bad) = a.layers.iter().find(|l| !known.contains(&l.as_str())) {
        anyhow::bail!("--layers {bad}: expected some of {}", known.join(", "));
    }
    if !a.layers.is_empty() && a.no_exr {
        anyhow::bail!("--layers adds EXR layers: it needs the EXR (drop --no-exr)");
    }
    Ok(())
}

/// Adds the `--layers` to a finished film.
fn add_layers(a: &RenderArgs, film: &mut Film, loaded: &LoadedScene) -> Result<()> {
    if a.layers.is_empty() {
        return Ok(());
    }
    let names: Vec<&str> = a.layers.iter().map(String::as_str).collect();
    voltrace_render::add_layers(
        film,
        &names,
        &loaded.integrator,
        &loaded.scene,
        &loaded.settings,
    )
    .context("computing the EXR layers failed")
}

/// The pixel window of `--tile I/N` or `--window x0,y0,x1,y1` for a `width` x `height`
/// image.
fn window(a: &RenderArgs, width: usize, height: usize) -> Result<Option<[usize; 4]>> {
    if let Some(t) = &a.tile {
        let bad = || {
            anyhow::anyhow!(
                "--tile {t}: expected I/N with 0 <= I < N <= the image height ({height})"
            )
        };
        let tile: Tile = t.parse().map_err(|_| bad())?;
        return Ok(Some(tile.pixels(width, height).map_err(|_| bad())?));
    }
    match a.window.as_deref() {
        None => Ok(None),
        Some(&[x0, y0, x1, y1]) => Ok(Some([x0, y0, x1, y1])),
        Some(other) => anyhow::bail!("--window needs four numbers x0,y0,x1,y1, got {other:?}"),
    }
}

/// The command-line overrides of scene keys.
fn overrides(a: &RenderArgs) -> Overrides {
    Overrides {
        width: a.width,
        height: a.height,
        spp: a.spp,
        seed: a.seed,
        step: a.step,
        integrator: a.integrator.clone(),
        max_depth: a.max_depth,
        preview: a.preview,
    }
}

/// The outputs of a render to `out`: the PNG and the EXR (unless skipped).
fn outputs(a: &RenderArgs, out: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    if !a.no_png {
        v.push(out.with_extension("png"));
    }
    if !a.no_exr {
        v.push(out.with_extension("exr"));
    }
    v
}

/// Checks `-o` and the flags that choose the outputs before anything is rendered.
fn check_outputs(a: &RenderArgs) -> Result<()> {
    if a.no_png && a.no_exr {
        anyhow::bail!("--no-png with --no-exr: nothing would be written (drop one of them)");
    }
    crate::output::check_file(
        "-o",
        &a.output,
        &["png", "exr", ""],
        &outputs(a, &a.output),
        &[&a.scene],
    )
}

/// Removes stale temporary files of dead runs writing `files` (by name).
fn clean_stale(files: &[PathBuf]) {
    let Some(first) = files.first() else { return };
    let names: Vec<String> = files
        .iter()
        .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    crate::output::clean_stale(&crate::output::folder_of(first), |n| {
        names.iter().any(|m| m == n)
    });
}

/// `OUT.partial.EXT` for `OUT.EXT`: where an interrupted render goes when a complete
/// image is there already.
fn partial_path(path: &Path) -> PathBuf {
    let ext = crate::output::extension(path);
    path.with_extension(format!("partial.{ext}"))
}

/// Writes the film to `files` (`.png` and/or `.exr`): each to a temporary file first,
/// then all renamed into place together. Returns the PNG's exposure in stops, if one
/// was written.
fn write_outputs(files: &[PathBuf], film: &Film, loaded: &LoadedScene) -> Result<Option<f32>> {
    let mut staged = crate::output::Staged::new();
    let stops = Cell::new(None);
    for f in files {
        if crate::output::extension(f) == "png" {
            staged.write(f, |t| {
                stops.set(Some(loaded.write_png(t, film)?));
                Ok(())
            })?;
        } else {
            staged.write(f, |t| Ok(loaded.write_exr(t, film)?))?;
        }
    }
    staged.commit()?;
    Ok(stops.get())
}

/// Warnings about a finished image that is probably not what was meant: black (no
/// light reaches the camera) or without any medium in view.
fn image_warnings(film: &Film, loaded: &LoadedScene) -> Vec<String> {
    let mut out = Vec::new();
    if !film.rgb.iter().any(|c| c.max_element() > 0.0) {
        out.push(
            "the image is black: no light reaches the camera (are there lights, do they \
             reach the media, is the medium's albedo or emission 0?)"
                .to_string(),
        );
    }
    if !loaded.scene.media.is_empty() && !film.alpha.iter().any(|a| *a > 0.0) {
        out.push(
            "the camera sees no medium: every pixel's transmittance is 1 (check \
             camera.position, look_at and fov against the media's bounds)"
                .to_string(),
        );
    }
    let scene = &loaded.scene;
    if loaded.output.alpha && scene.constant_backdrop().is_none() {
        out.push(
            "PNG alpha covers the media only: the sky or environment and the surfaces \
             stay in the colour, and a surface seen without a medium in front is \
             transparent"
                .to_string(),
        );
    }
    out
}

/// Prints [`image_warnings`] to stderr.
fn warn_about(film: &Film, loaded: &LoadedScene) {
    for w in image_warnings(film, loaded) {
        eprintln!("warning: {w}");
    }
}

pub fn run(a: RenderArgs) -> Result<()> {
    check_layers(&a)?;
    check_format_flags(&a)?;
    if a.denoise && !cfg!(feature = "denoise") {
        crate::denoise::check("path")?;
    }
    if !a.define.is_empty() && !voltrace_mitsuba::is_mitsuba(&a.scene) {
        anyhow::bail!("-D sets parameters of Mitsuba scenes (.xml) only");
    }
    if let Some(range) = &a.frames {
        if voltrace_mitsuba::is_mitsuba(&a.scene) {
            anyhow::bail!("--frames animates TOML scenes only, not Mitsuba scenes (.xml)");
        }
        let range = crate::frames::frame_range("--frames", range)?;
        return animate(&a, range);
    }
    check_outputs(&a)?;
    let files = outputs(&a, &a.output);
    let partials: Vec<PathBuf> = files.iter().map(|f| partial_path(f)).collect();
    clean_stale(&[files.clone(), partials.clone()].concat());
    let o = overrides(&a);
    let mut loaded = load_scene_with(&a.scene, &a.define, |d| o.apply(d))?;
    apply_output_flags(&a, &mut loaded);
    loaded.settings.window = window(&a, loaded.settings.width, loaded.settings.height)?;
    if a.denoise {
        crate::denoise::check(loaded.integrator.name())?;
    }
    let (mut film, stats, seconds) = render(&loaded, a.quiet)?;
    if !stats.interrupted {
        if a.denoise {
            crate::denoise::denoise(&mut film, &loaded.scene, &loaded.settings)?;
        }
        add_layers(&a, &mut film, &loaded)?;
        warn_about(&film, &loaded);
    }
    // An interrupted render never replaces a complete image: beside one, it is written
    // as OUT.partial.png / .exr.
    let beside = stats.interrupted && files.iter().any(|f| f.exists());
    let written = if beside { &partials } else { &files };
    let stops = write_outputs(written, &film, &loaded)?;
    if stats.interrupted {
        let names: Vec<String> = written.iter().map(|f| f.display().to_string()).collect();
        return Err(crate::Interrupted(format!(
            "interrupted: wrote the {} of {} samples per pixel done{} to {}{}",
            stats.samples_done,
            loaded.settings.spp,
            if stats.samples_done == 0 {
                " (rows not reached are black, alpha 0)"
            } else {
                ""
            },
            names.join(", "),
            if beside {
                " (beside the existing image, which is kept)"
            } else {
                ""
            }
        ))
        .into());
    }
    warn_capped_work(&stats);
    if !a.quiet {
        let outputs: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
        // Path: the mean scattering events per camera path, in the summary line, and the
        // shadow rays' density lookups on a second line.
        let events = (stats.rays > 0 && loaded.integrator.name() == "path").then(|| {
            format!(
                ", {:.1} scattering events per path",
                stats.scattering_events as f64 / stats.rays as f64
            )
        });
        eprintln!(
            "{} {}x{} at {} spp in {:.2} s (light pass {:.2} s, eye pass {:.2} s{}) -> {}",
            loaded.integrator.name(),
            film.width,
            film.height,
            loaded.settings.spp,
            seconds,
            stats.light_pass_seconds,
            stats.eye_pass_seconds,
            events.as_deref().unwrap_or(""),
            outputs.join(", ")
        );
        if let Some(s) = stops.filter(|_| loaded.output.exposure.auto) {
            eprintln!("exposure {}: {s:+.2} stops", loaded.output.exposure);
        }
        if events.is_some() && stats.shadow_rays > 0 {
            eprintln!(
                "path: {:.1} density lookups per shadow ray ({:.0}% of {:.3e} lookups)",
                stats.shadow_density_lookups as f64 / stats.shadow_rays as f64,
                100.0 * stats.shadow_density_lookups as f64 / stats.density_lookups.max(1) as f64,
                stats.density_lookups as f64,
            );
        }
        for (i, m) in loaded.scene.media.iter().enumerate() {
            if let Some(g) = m.as_grid() {
                let d = &g.density;
                let [x, y, z] = d.dims();
                let bricks = match &**d {
                    voltrace_core::DensityGrid::Sparse(s) => {
                        format!(", {} bricks", s.brick_count())
                    }
                    _ => String::new(),
                };
                eprintln!(
                    "medium {i}: {} density of {x} x {y} x {z} voxels{bricks}, {:.1} MB held \
                     (majorant included)",
                    d.layout(),
                    d.memory_bytes() as f64 / 1e6
                );
            }
        }
        if stats.light_grid_coarsened > 1.0 {
            let sparse = loaded
                .scene
                .media
                .iter()
                .any(|m| m.as_grid().is_some_and(|g| g.density.layout() == "sparse"));
            eprintln!(
                "light grids: spacing widened {:.2}x from one cell per voxel to fit \
                 render.light_grid_budget ({} nodes) and {} per stored voxel",
                stats.light_grid_coarsened,
                loaded.settings.light_grid.budget,
                if sparse { "1 node (sparse)" } else { "8 nodes" }
            );
        }
        if let Some((iterations, residual)) = stats.solver {
            let dims = stats.p1_dims.map_or(String::new(), |[x, y, z]| {
                format!(" on {x} x {y} x {z} cells")
            });
            eprintln!(
                "p1 solve {:.2} s{dims}: {iterations} iterations, relative residual {residual:.2e}",
                stats.solve_seconds
            );
            let medium = loaded.scene.media.first().and_then(|m| m.as_grid());
            if let (voltrace_render::Integrator::P1(p1), Some(m)) = (&loaded.integrator, medium) {
                if let Some([x, y, z]) = p1.coarsened_from(m) {
                    eprintln!(
                        "p1 grid: coarsened from {x} x {y} x {z} cells (0.5 a voxel) to fit \
                         render.p1_budget ({} cells)",
                        p1.options().budget
                    );
                }
            }
        }
    }
    Ok(())
}

/// Says on stderr when the path tracer's work caps cut paths or rays short: the image
/// is then darker than the scene's true one there.
fn warn_capped_work(stats: &RenderStats) {
    if stats.truncated_walks > 0 {
        eprintln!(
            "warning: path: {} free flights or shadow rays stopped at {} majorant steps \
             (an optical depth of the majorant of 2.6e5 or more) and were taken as \
             absorbed; lower the medium's kappa",
            stats.truncated_walks,
            voltrace_render::MAX_MAJORANT_STEPS
        );
    }
    if stats.depth_capped_paths > 0 {
        eprintln!(
            "warning: path: {} paths stopped at {} scattering events; set render.max_depth \
             to choose the cap",
            stats.depth_capped_paths,
            voltrace_render::UNLIMITED_DEPTH
        );
    }
}

/// `OUT` with the frame number: `fly.png` -> `fly_0042.png`.
fn frame_path(out: &Path, frame: usize, ext: &str) -> PathBuf {
    let stem = out
        .file_stem()
        .map_or("frame".into(), |s| s.to_string_lossy().into_owned());
    out.with_file_name(format!("{stem}_{frame:04}.{ext}"))
}

/// Renders a frame range of the animation (camera keyframes, and `{frame}` in the scene
/// text: density sequences, particle frames), skipping frames already written. Each
/// frame's random streams are keyed by the frame too. An interrupt discards the frame
/// in progress (frames on disk are always whole), so a rerun resumes there.
fn animate(a: &RenderArgs, range: std::ops::Range<usize>) -> Result<()> {
    if a.no_png && a.no_exr {
        anyhow::bail!("--no-png with --no-exr: nothing would be written (drop one of them)");
    }
    let text = voltrace_core::input::read_text(&a.scene)
        .with_context(|| format!("{}: cannot read scene file", a.scene.display()))?;
    let per_frame = voltrace_scene::has_frame_placeholder(&text);
    let o = overrides(a);
    let load = |frame: usize| -> Result<LoadedScene> {
        Ok(voltrace_scene::load_frame_with(
            &a.scene,
            per_frame.then_some(frame),
            |d| o.apply(d),
        )?)
    };
    let mut loaded = load(range.start)?;
    apply_output_flags(a, &mut loaded);
    let tile = window(a, loaded.settings.width, loaded.settings.height)?;
    loaded.settings.window = tile;
    if a.denoise {
        crate::denoise::check(loaded.integrator.name())?;
    }
    // Frames of one text differ in their camera alone: pass 1 is built once
    let mut prepared: Option<Prepared> = None;
    if let Some(dir) = a.output.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !crate::output::names_a_folder(&a.output) {
            std::fs::create_dir_all(dir).with_context(|| {
                format!(
                    "-o {}: cannot create the output folder {}",
                    a.output.display(),
                    dir.display()
                )
            })?;
        }
    }
    crate::output::check_file("-o", &a.output, &["png", "exr", ""], &[], &[&a.scene])?;
    let stem = a
        .output
        .file_stem()
        .map_or("frame".into(), |s| s.to_string_lossy().into_owned());
    crate::output::clean_stale(&crate::output::folder_of(&a.output), |n| {
        n.starts_with(&format!("{stem}_")) && (n.ends_with(".png") || n.ends_with(".exr"))
    });
    let media_move = loaded
        .scene
        .media
        .iter()
        .any(|m| m.velocity() != voltrace_core::Vec3::ZERO);
    if loaded.camera_path.is_none() && !per_frame && !media_move && !a.quiet {
        eprintln!(
            "note: the scene has no camera keyframes, no {{frame}} and no moving medium: every frame is the same"
        );
    }
    let base_seed = loaded.settings.seed;
    let (mut done, mut skipped) = (0usize, 0usize);
    let start = Instant::now();
    for frame in range.clone() {
        let png = frame_path(&a.output, frame, "png");
        let exr = frame_path(&a.output, frame, "exr");
        let complete = (a.no_png || png.exists()) && (a.no_exr || exr.exists());
        if complete && !a.force {
            skipped += 1;
            continue;
        }
        if per_frame && frame != range.start {
            loaded = load(frame)?;
            apply_output_flags(a, &mut loaded);
            loaded.settings.window = tile;
        }
        show_frame(&mut loaded, &a.scene, frame, base_seed)?;
        let media_move = loaded
            .scene
            .media
            .iter()
            .any(|m| m.velocity() != voltrace_core::Vec3::ZERO);
        if media_move {
            // Media with a velocity stand elsewhere in each frame: pass 1 with them
            prepared = None;
        } else if !per_frame && prepared.is_none() && loaded.integrator.name() != "path" {
            prepared = Some(prepare(&loaded)?);
        }
        let (mut film, stats, seconds) = render_with(&loaded, a.quiet, prepared.as_ref())?;
        if stats.interrupted {
            return Err(crate::Interrupted(format!(
                "interrupted in frame {frame}: frames {}..{frame} are written; run again to resume",
                range.start
            ))
            .into());
        }
        if a.denoise {
            crate::denoise::denoise(&mut film, &loaded.scene, &loaded.settings)?;
        }
        add_layers(a, &mut film, &loaded)?;
        if done == 0 {
            warn_about(&film, &loaded);
        }
        let files: Vec<PathBuf> = [
            (!a.no_png).then(|| png.clone()),
            (!a.no_exr).then(|| exr.clone()),
        ]
        .into_iter()
        .flatten()
        .collect();
        write_outputs(&files, &film, &loaded)?;
        done += 1;
        if !a.quiet {
            eprintln!(
                "frame {frame} in {seconds:.2} s -> {}",
                png.with_extension("{png,exr}").display()
            );
        }
    }
    if !a.quiet {
        eprintln!(
            "{done} frames rendered, {skipped} already there, in {:.1} s",
            start.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

/// Loads a scene file, applying command-line overrides.
pub fn load_scene(
    path: &Path,
    tweak: impl FnOnce(&mut voltrace_scene::SceneDesc),
) -> Result<LoadedScene> {
    load_scene_with(path, &[], tweak)
}

/// As [`load_scene`], with a Mitsuba scene's `-D` parameters: a `.xml` file is read as
/// Mitsuba 3 XML (voltrace-mitsuba), anything else as TOML.
pub fn load_scene_with(
    path: &Path,
    defines: &[(String, String)],
    tweak: impl FnOnce(&mut voltrace_scene::SceneDesc),
) -> Result<LoadedScene> {
    if voltrace_mitsuba::is_mitsuba(path) {
        return Ok(voltrace_mitsuba::load_with(path, defines, tweak)?);
    }
    Ok(voltrace_scene::load_with(path, tweak)?)
}

/// Set by the first SIGINT / SIGTERM: the render stops and writes what it has.
static CANCEL: AtomicBool = AtomicBool::new(false);

/// Installs the Ctrl-C (SIGINT, SIGTERM) handler: the first signal asks the render to
/// stop after the rows in progress, a second one exits at once with status 130.
fn handle_interrupts() {
    let installed = ctrlc::set_handler(|| {
        if CANCEL.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!(
            "\ninterrupt: finishing the rows in progress and writing the samples done \
             (interrupt again to quit at once)"
        );
    });
    // Without a handler (already installed in this process) signals keep their
    // default action; the render itself is unaffected.
    let _ = installed;
}

/// Renders with a progress bar (hidden when stderr is not a terminal or `quiet`). A
/// first Ctrl-C stops it early with the samples done (`RenderStats::interrupted`).
pub fn render(loaded: &LoadedScene, quiet: bool) -> Result<(Film, RenderStats, f64)> {
    render_with(loaded, quiet, None)
}

/// Pass 1 of `loaded` (light grids, P1's solution), for frames that differ only in
/// their camera; Ctrl-C stops it.
fn prepare(loaded: &LoadedScene) -> Result<Prepared> {
    handle_interrupts();
    loaded
        .integrator
        .prepare(&loaded.scene, &loaded.settings, &CANCEL)
        .map_err(render_error)
}

/// A render's error: an interrupt before any pixel (the light pass, the P1 solve) has
/// nothing to write.
fn render_error(e: voltrace_render::RenderError) -> anyhow::Error {
    match e {
        e @ voltrace_render::RenderError::Interrupted(_) => {
            anyhow::Error::new(crate::Interrupted(e.to_string()))
        }
        e => anyhow::Error::new(e).context("rendering failed"),
    }
}

/// As [`render`], with pass 1 from [`prepare`] when given.
fn render_with(
    loaded: &LoadedScene,
    quiet: bool,
    prepared: Option<&Prepared>,
) -> Result<(Film, RenderStats, f64)> {
    check_render_memory(&loaded.settings, rayon::current_num_threads())?;
    handle_interrupts();
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        let [_, y0, _, y1] = loaded.settings.pixel_window();
        ProgressBar::new((y1 - y0) as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} rendering [{bar:40}] {pos}/{len} rows {elapsed} (eta {eta})",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    let start = Instant::now();
    let (scene, settings) = (&loaded.scene, &loaded.settings);
    let progress = |rows: usize| bar.set_position(rows as u64);
    let result = match prepared {
        Some(p) => loaded
            .integrator
            .render_prepared(p, scene, settings, &progress, &CANCEL),
        None => loaded
            .integrator
            .render_interruptible(scene, settings, &progress, &CANCEL),
    }
    .map_err(render_error);
    bar.finish_and_clear();
    let (film, stats) = result?;
    Ok((film, stats, start.elapsed().as_secs_f64()))
}

/// Bytes a rendered pixel takes, at most, while rendering and writing: the running
/// sums (56), the film (colour, alpha, variance: 32) and the output buffers (RGBA,
/// PNG, EXR planes: 40).
pub const BYTES_PER_PIXEL: u64 = 128;

/// Checks, before anything is allocated, that the film and the sample buffers a render
/// of `settings` on `threads` threads allocates fit the memory budget, with checked
/// arithmetic (a size that overflows fits no budget). Errors name the keys and flags.
pub fn check_render_memory(
    settings: &voltrace_render::RenderSettings,
    threads: usize,
) -> Result<()> {
    use voltrace_core::limits::{bytes_of, check_memory};
    let [x0, y0, x1, y1] = settings.pixel_window();
    let (w, h) = (x1.saturating_sub(x0) as u64, y1.saturating_sub(y0) as u64);
    let pixels = w.saturating_mul(h);
    check_memory(
        || {
            format!(
                "render.width x render.height (--width, --height): the film of {w} x {h} pixels at {BYTES_PER_PIXEL} bytes each"
            )
        },
        bytes_of(pixels, BYTES_PER_PIXEL),
    )?;
    let spp = settings.spp as u64;
    // Each thread holds the sub-pixel offsets of one pixel's samples (8 bytes each)
    check_memory(
        || {
            format!(
                "render.spp (--spp) {spp}: the sample offsets of {threads} threads at 8 bytes a sample"
            )
        },
        bytes_of(spp, 8).saturating_mul(threads.max(1) as u64),
    )?;
    // Sample indices (spp x passes) and the sample count (pixels x spp) must fit
    if spp.checked_mul(16).is_none() || pixels.checked_mul(spp).is_none() {
        anyhow::bail!(
            "render.spp (--spp) {spp}: {spp} samples per pixel x {pixels} pixels overflow a 64-bit count"
        );
    }
    Ok(())
}

/// As [`render`], an interrupt being an error (timings of part of a render mean
/// nothing).
pub fn render_complete(loaded: &LoadedScene, quiet: bool) -> Result<(Film, RenderStats, f64)> {
    let out = render(loaded, quiet)?;
    if out.1.interrupted {
        return Err(crate::Interrupted("interrupted".into()).into());
    }
    Ok(out)
}
