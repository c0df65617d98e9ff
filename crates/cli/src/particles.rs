//! `voltrace particles`: simulate a particle file and write each frame's density and
//! temperature grids as `.npy` files, or as one OpenVDB file per frame.

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use voltrace_core::grid::npy;
use voltrace_core::Affine3A;
use voltrace_gen::particles::SplatStats;
use voltrace_vdb::{VdbGrid, WriteOptions};

/// Simulate a particle system (see docs/PARTICLES.md) and write its frames.
#[derive(clap::Args, Debug)]
pub struct ParticlesArgs {
    /// Particle file (TOML).
    pub file: PathBuf,
    /// Output folder (created if missing): density_NNNN.npy (mass per unit volume) and
    /// temperature_NNNN.npy (K) per frame, numpy index `[z][y][x]`; with `--format vdb`,
    /// frame_NNNN.vdb holding the grids "density" and "temperature".
    #[arg(short, long)]
    pub output: PathBuf,
    /// File format: npy (two files per frame) or vdb (one OpenVDB file per frame, for
    /// Houdini and Blender; the grids keep the particle file's box in the world, the
    /// temperature's background is the ambient temperature).
    #[arg(long, default_value = "npy", value_parser = ["npy", "vdb"])]
    pub format: String,
    /// Frames to write: A..B (B excluded), A..=B, or N. Frame n is the state at
    /// n * dt. Default: 0..frames of the file.
    #[arg(long)]
    pub frames: Option<String>,
    /// No progress bar or summary.
    #[arg(short, long)]
    pub quiet: bool,
    /// Write frames even where their files exist (by default they are kept, so an
    /// interrupted run resumes: the simulation is deterministic).
    #[arg(long)]
    pub force: bool,
}

/// One written frame, for the summary.
struct FrameSummary {
    frame: usize,
    time: f64,
    live: usize,
    stats: SplatStats,
}

/// Set by the first SIGINT / SIGTERM: the run stops after the frame in progress is
/// written.
static CANCEL: AtomicBool = AtomicBool::new(false);

/// Whether `name` is one of the frame files this command writes.
fn is_frame_file(name: &str) -> bool {
    ["density_", "temperature_", "frame_"]
        .iter()
        .any(|p| name.starts_with(p))
        && (name.ends_with(".npy") || name.ends_with(".vdb"))
}

pub fn run(a: ParticlesArgs) -> Result<()> {
    crate::output::check_folder("-o", &a.output, &[&a.file])?;
    let system = voltrace_scene::particles::load_particles(&a.file)?;
    let frames = match &a.frames {
        Some(s) => crate::frames::frame_range("--frames", s)?,
        None => 0..system.frames,
    };
    std::fs::create_dir_all(&a.output)
        .with_context(|| format!("-o {}: cannot create the output folder", a.output.display()))?;
    crate::output::clean_stale(&a.output, is_frame_file);
    let _ = ctrlc::set_handler(|| {
        if CANCEL.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\ninterrupt: finishing the frame in progress (interrupt again to quit at once)");
    });

    let bar = if a.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(frames.end as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} simulating [{bar:40}] frame {pos}/{len} {elapsed} (eta {eta})",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    let start = Instant::now();
    let mut sim = system
        .simulation()
        .with_context(|| format!("{}", a.file.display()))?;
    let mut written = Vec::new();
    let mut interrupted = None;
    for frame in 0..frames.end {
        if CANCEL.load(Ordering::SeqCst) {
            interrupted = Some(frame);
            break;
        }
        sim.advance_to(frame)?;
        bar.set_position(frame as u64);
        if frame < frames.start {
            continue;
        }
        let paths: Vec<PathBuf> = if a.format == "vdb" {
            vec![a.output.join(format!("frame_{frame:04}.vdb"))]
        } else {
            ["density", "temperature"]
                .iter()
                .map(|name| a.output.join(format!("{name}_{frame:04}.npy")))
                .collect()
        };
        if !a.force && paths.iter().all(|p| p.exists()) {
            continue;
        }
        // Splat and write both grids, each file atomically
        let splat = system.splat(sim.particles())?;
        let dims = splat.density.dims();
        if a.format == "vdb" {
            let density = VdbGrid::from_dense_grid("density", &splat.density, Affine3A::IDENTITY)?;
            // Empty voxels hold the ambient temperature: it is the grid's background
            let mut temperature = VdbGrid::from_dense(
                "temperature",
                [0, 0, 0],
                dims,
                splat.temperature.data(),
                system.ambient_temperature,
                density.transform.clone(),
            )?;
            temperature.metadata = density.metadata.clone();
            let mut staged = crate::output::Staged::new();
            staged.write(&paths[0], |t| {
                Ok(voltrace_vdb::write(
                    t,
                    &[density, temperature],
                    &WriteOptions::default(),
                )?)
            })?;
            staged.commit()?;
        } else {
            // Both grids to temporary files, then both renamed: never a mismatched pair
            let mut staged = crate::output::Staged::new();
            for (path, grid) in paths.iter().zip([&splat.density, &splat.temperature]) {
                staged.write(path, |t| Ok(npy::write(t, dims, grid.data())?))?;
            }
            staged.commit()?;
        }
        written.push(FrameSummary {
            frame,
            time: sim.time(),
            live: sim.particles().len(),
            stats: splat.stats,
        });
    }
    bar.finish_and_clear();

    if !a.quiet {
        eprintln!(" frame   time (s)   particles   in grid   dropped   mass in grid");
        for s in &written {
            eprintln!(
                "{:>6} {:>10.4} {:>11} {:>9} {:>9} {:>14.6e}",
                s.frame, s.time, s.live, s.stats.splatted, s.stats.dropped, s.stats.mass
            );
        }
        eprintln!(
            "{} frames of {:?} voxels -> {} in {:.2} s ({} particles born)",
            written.len(),
            system.grid.dims,
            a.output.display(),
            start.elapsed().as_secs_f64(),
            sim.emitted()
        );
    }
    if let Some(frame) = interrupted {
        return Err(crate::Interrupted(format!(
            "interrupted before frame {frame}: {} frames written to {} (frames before {frame} are whole); run again to resume",
            written.len(),
            a.output.display()
        ))
        .into());
    }
    Ok(())
}
