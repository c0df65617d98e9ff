//! `voltrace`: the command line. A thin layer: flags, then the libraries.
//!
//! ```text
//! voltrace render scenes/demo.toml -o cloud.png     # cloud.png (tone-mapped) + cloud.exr (linear RGBA)
//! voltrace noise --dims 128,128,64 --beta 3 --seed 7 -o cloud.npy
//! voltrace bench                                    # the benchmark scene: time, rays/s, lookups/s
//! voltrace compare test.exr reference.exr -o err.png # error metrics and a false-colour error image
//! voltrace particles scenes/particles/campfire.toml -o out/   # density_NNNN.npy + temperature_NNNN.npy
//! voltrace terrain --size 257 --roughness 0.8 --seed 1 --falloff 0.7 -o mountain.obj  # or .npy heights
//! voltrace simulate scenes/cumulus/paper.toml -o cumulus/   # ql_NNNN.npy frames; reruns resume
//! voltrace roofline                                 # lookups/s and memory bandwidth of this machine
//! voltrace animate 'out/anim/f_*.png' -o cloud.gif   # frames to an animated GIF (or .mp4 with ffmpeg)
//! voltrace tonemap cloud.exr -o cloud.png --exposure 1 --tonemap filmic  # re-tone-map an EXR
//! voltrace view scenes/demo.toml                     # a live viewer in the browser (prints its URL)
//! ```

mod animate;
mod bench;
mod compare;
mod denoise;
mod frames;
mod image_flags;
mod noise;
mod output;
mod particles;
mod render;
mod roofline;
mod simulate;
mod terrain;
mod tonemap;
mod view;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Ray tracing volume densities (after Kajiya & Von Herzen 1984).
#[derive(Parser, Debug)]
#[command(name = "voltrace", version, about)]
struct Cli {
    /// Worker threads (default: all cores), at most 4 x the cores and at most 1024. The
    /// files a command writes do not depend on it, only the time it takes.
    #[arg(long, global = true)]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Render a scene file to a PNG and a linear OpenEXR.
    Render(render::RenderArgs),
    /// Generate a 1/f noise cloud density grid (.npy, .vol or .vdb).
    Noise(noise::NoiseArgs),
    /// Render the benchmark scene and report time, rays/s and density lookups/s.
    Bench(bench::BenchArgs),
    /// Compare a render with a reference: RMSE, relative RMSE, mean relative error.
    Compare(compare::CompareArgs),
    /// Simulate a particle system and write density and temperature grids (.npy or .vdb) per frame.
    Particles(particles::ParticlesArgs),
    /// Generate a fractal terrain (fBm height field) as an OBJ mesh or .npy heights.
    Terrain(terrain::TerrainArgs),
    /// Measure the machine's rates for the renderers' work: trilinear lookups/s (random
    /// and along rays, one thread and all) and memory bandwidth (copy, triad).
    Roofline(roofline::RooflineArgs),
    /// Simulate cumulus convection (paper §5.1) and write its cloud water as .npy frames.
    Simulate(simulate::SimulateArgs),
    /// Make an animated GIF (or an MP4, with ffmpeg on PATH) of numbered PNG frames.
    Animate(animate::AnimateArgs),
    /// Tone-map a linear OpenEXR to a PNG (exposure, curve, dither, alpha, 16-bit).
    Tonemap(tonemap::TonemapArgs),
    /// Serve a live viewer of a scene on a local web page (look development).
    View(view::ViewArgs),
}

/// A run stopped by SIGINT / SIGTERM after writing what it had: exit status 130.
#[derive(Debug)]
pub struct Interrupted(pub String);

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Interrupted {}

/// The most worker threads `--threads` may ask for: 4 x the cores, at most 1024.
pub fn max_threads() -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    cores.saturating_mul(4).clamp(1, 1024)
}

/// Checks every `VOLTRACE_MAX_*` variable (the limits and the memory budget) parses,
/// so that a malformed one is one clear error at the start, whatever the command.
fn check_limit_variables() -> Result<(), voltrace_core::limits::LimitError> {
    use voltrace_core::limits::{self as l};
    for limit in [
        l::VOXELS,
        l::PIXELS,
        l::SPP,
        l::DEPTH,
        l::SPECULAR_DEPTH,
        l::PARTICLES,
    ] {
        limit.get()?;
    }
    l::memory_budget()?;
    Ok(())
}

/// An error and its causes, `: `-separated, leaving out a cause whose text is already
/// there (errors that print their source as well as returning it said things twice,
/// e.g. `File exists (os error 17): File exists (os error 17)`).
fn message(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.contains(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(e) = check_limit_variables() {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    if let Some(n) = cli.threads {
        if n == 0 {
            eprintln!("error: --threads must be at least 1");
            return ExitCode::from(2);
        }
        let max = max_threads();
        if n > max {
            eprintln!(
                "error: --threads {n}: at most {max} (4 x the {} cores of this machine, and never more than 1024)",
                std::thread::available_parallelism().map_or(1, |n| n.get())
            );
            return ExitCode::from(2);
        }
        if let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
        {
            eprintln!("error: cannot start {n} threads: {e}");
            return ExitCode::FAILURE;
        }
    }
    let result = match cli.command {
        Command::Render(a) => render::run(a),
        Command::Noise(a) => noise::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Compare(a) => compare::run(a),
        Command::Particles(a) => particles::run(a),
        Command::Terrain(a) => terrain::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Roofline(a) => roofline::run(a),
        Command::Animate(a) => animate::run(a),
        Command::Tonemap(a) => tonemap::run(a),
        Command::View(a) => view::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => match e.downcast_ref::<Interrupted>() {
            Some(i) => {
                eprintln!("{i}");
                ExitCode::from(130)
            }
            None => {
                eprintln!("error: {}", message(&e));
                ExitCode::FAILURE
            }
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An error that prints its source and also returns it.
    #[derive(Debug)]
    struct Wrapper(std::io::Error);

    impl std::fmt::Display for Wrapper {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "out: {}", self.0)
        }
    }

    impl std::error::Error for Wrapper {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            Some(&self.0)
        }
    }

    /// Defaults of list flags show as they are typed (`64,64,32`), not space-separated.
    #[test]
    fn help_shows_list_defaults_as_typed() {
        use clap::CommandFactory;
        let mut cli = Cli::command();
        cli.build();
        for sub in cli.get_subcommands() {
            for arg in sub.get_arguments() {
                let defaults: Vec<_> = arg.get_default_values().iter().collect();
                let delimited = arg.get_value_delimiter().is_some();
                assert!(
                    !(delimited && defaults.len() > 1),
                    "{} --{}: {} default values, shown space-separated",
                    sub.get_name(),
                    arg.get_id(),
                    defaults.len()
                );
            }
        }
    }

    #[test]
    fn a_cause_already_printed_is_not_printed_again() {
        let io = std::io::Error::from(std::io::ErrorKind::AlreadyExists);
        let text = io.to_string();
        let e = anyhow::Error::new(Wrapper(io)).context("simulate");
        assert_eq!(message(&e), format!("simulate: out: {text}"));
        assert_eq!(format!("{e:#}").matches(&text).count(), 2);
    }
}
