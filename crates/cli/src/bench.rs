//! `voltrace bench`: the benchmark scene of shared/bench/BENCH_SCENE.md, timed.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// Render the benchmark scene and report its speed.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// The benchmark scene file [default: scenes/bench/bench_ss.toml, in the current
    /// folder or else in the repository voltrace was built from].
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Image side in pixels.
    #[arg(long, default_value_t = 512)]
    pub size: usize,
    /// Image height, if not square.
    #[arg(long)]
    pub height: Option<usize>,
    /// Samples per pixel.
    #[arg(long, default_value_t = 1)]
    pub spp: usize,
    /// Timed repetitions (after one warm-up).
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    /// Also write the last image here (.png and .exr).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Also render with this finer step (voxels) and report the error against it.
    #[arg(long)]
    pub reference_step: Option<f32>,
    /// Override render.step (voxels).
    #[arg(long)]
    pub step: Option<f32>,
    /// Take the general eye-ray march even where the specialised one applies (to
    /// measure what the specialised march gains).
    #[arg(long)]
    pub general_march: bool,
}

/// The benchmark scene relative to the repository root.
const DEFAULT_SCENE: &str = "scenes/bench/bench_ss.toml";

/// The scene `--scene` names, or the default one: in the current folder if there, else
/// in the repository this binary was built from. A missing file is an error naming it.
fn scene_path(scene: Option<&Path>) -> Result<PathBuf> {
    if let Some(p) = scene {
        if !p.is_file() {
            anyhow::bail!("--scene {}: no such scene file", p.display());
        }
        return Ok(p.to_owned());
    }
    let here = PathBuf::from(DEFAULT_SCENE);
    if here.is_file() {
        return Ok(here);
    }
    // crates/cli/../../ is the repository root at build time
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let built = repo.join(DEFAULT_SCENE);
    if built.is_file() {
        return Ok(built);
    }
    anyhow::bail!(
        "the benchmark scene {DEFAULT_SCENE} is neither in the current folder nor at {} \
         (the repository voltrace was built from); give its path with --scene",
        built.display()
    )
}

pub fn run(a: BenchArgs) -> Result<()> {
    let scene = scene_path(a.scene.as_deref())?;
    let load_start = std::time::Instant::now();
    let mut loaded = crate::render::load_scene(&scene, |d| {
        d.render.width = a.size;
        d.render.height = a.height.unwrap_or(a.size);
        d.render.spp = a.spp;
        if let Some(step) = a.step {
            d.render.step = step;
        }
    })
    .with_context(|| {
        format!(
            "loading the benchmark scene {} (its density, a data file outside the \
             repository, comes from ../shared/bench/make_bench_cloud.py)",
            scene.display()
        )
    })?;
    loaded.settings.fast_march = !a.general_march;
    let load_seconds = load_start.elapsed().as_secs_f64();
    let threads = rayon::current_num_threads();
    println!(
        "voltrace bench: {} at {}x{}, {} spp, {} threads, step {} voxels{}",
        scene.display(),
        loaded.settings.width,
        loaded.settings.height,
        a.spp,
        threads,
        loaded.settings.step,
        if a.general_march {
            ", general march"
        } else {
            ""
        }
    );
    println!(
        "scene load {load_seconds:.3} s (files, generators, {} surface primitives in the BVH)",
        loaded.scene.surfaces.geometry.primitives()
    );
    println!(
        "{:>4} {:>10} {:>10} {:>10} {:>12} {:>16}",
        "run", "light s", "eye s", "total s", "Mrays/s", "Mlookups/s"
    );
    let _ = crate::render::render_complete(&loaded, true)?; // warm-up
    let mut totals = Vec::new();
    let mut last = None;
    for run in 1..=a.repeat.max(1) {
        let (film, s, total) = crate::render::render_complete(&loaded, true)?;
        println!(
            "{:>4} {:>10.3} {:>10.3} {:>10.3} {:>12.2} {:>16.1}",
            run,
            s.light_pass_seconds,
            s.eye_pass_seconds,
            total,
            s.rays as f64 / total / 1e6,
            (s.density_lookups + s.light_lookups) as f64 / total / 1e6
        );
        totals.push(total);
        last = Some((film, s));
    }
    totals.sort_by(f64::total_cmp);
    let (film, s) = last.expect("at least one run");
    println!(
        "best {:.3} s, median {:.3} s; per frame: {} rays, {} density lookups, {} light-grid lookups",
        totals[0],
        totals[totals.len() / 2],
        s.rays,
        s.density_lookups,
        s.light_lookups
    );
    if let Some(step) = a.reference_step {
        let mut reference = crate::render::load_scene(&scene, |d| {
            d.render.width = a.size;
            d.render.height = a.height.unwrap_or(a.size);
            d.render.spp = a.spp;
            d.render.step = step;
        })?;
        reference.settings.min_transmittance = 0.0;
        // The general march: the reference does not share the fast march's shortcuts.
        reference.settings.fast_march = false;
        let (r, _, seconds) = crate::render::render_complete(&reference, true)?;
        let (mut se, mut sum, mut max_abs) = (0.0f64, 0.0f64, 0.0f64);
        for (a, b) in film.rgb.iter().zip(&r.rgb) {
            let d = (*a - *b).abs().max_element() as f64;
            se += d * d;
            sum += b.max_element() as f64;
            max_abs = max_abs.max(d);
        }
        let n = film.rgb.len() as f64;
        println!(
            "against step {step} voxels ({seconds:.2} s): relative RMSE {:.2e}, max abs error {:.2e} (mean radiance {:.3e})",
            (se / n).sqrt() / (sum / n),
            max_abs,
            sum / n
        );
    }
    if let Some(out) = a.output {
        let rgb: Vec<[f32; 3]> = film.rgb.iter().map(|c| c.to_array()).collect();
        voltrace_image::write_png_with(
            &out.with_extension("png"),
            film.width,
            film.height,
            &rgb,
            Some(&film.alpha),
            &loaded.output.display_options(),
        )?;
        voltrace_image::write_exr(
            &out.with_extension("exr"),
            film.width,
            film.height,
            &film.to_rgba(),
        )?;
    }
    Ok(())
}
