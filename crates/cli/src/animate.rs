//! `voltrace animate`: a numbered frame sequence (PNG) to an animated GIF, or to an MP4
//! through ffmpeg when it is on PATH.
//!
//! ```text
//! voltrace render scenes/cumulus/render_anim.toml --frames 0..41 -o out/anim/f.png
//! voltrace animate 'out/anim/f_*.png' -o cumulus.gif --fps 8 --width 320
//! ```
//!
//! The frames are the files matching the pattern (`*`, `?` and `[...]` in the file
//! name, as the `glob` crate reads them; or several files or patterns), in natural
//! order (`f_2` before `f_10`). The GIF is
//! written with the `image` crate's encoder (a palette of 256 colours per frame by
//! NeuQuant), looping forever; MP4 (H.264, yuv420p) needs `ffmpeg` and is never made
//! without it. The output is written to a temporary name (`.NAME.<pid>.<random>.tmp`)
//! and renamed into place; Ctrl-C stops between frames and removes it, and a later run
//! removes those a killed run left. The frames' memory is checked against the budget
//! (`VOLTRACE_MAX_MEMORY`) before the first is read.

use anyhow::{bail, Context, Result};
use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Frame, RgbaImage};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// Set by the first SIGINT / SIGTERM: the run stops between frames, writing nothing.
static CANCEL: AtomicBool = AtomicBool::new(false);

/// Bytes a frame pixel may take while it is read, scaled and encoded (an estimate:
/// RGBA 8-bit source and result, the scaler's float rows, the encoder's copies).
const BYTES_PER_FRAME_PIXEL: u64 = 32;

/// The largest GIF side (the format's 16-bit sizes).
const MAX_GIF_SIDE: u64 = 65_535;

/// Make an animated GIF (or an MP4, with ffmpeg) of a frame sequence.
#[derive(clap::Args, Debug)]
pub struct AnimateArgs {
    /// Frames: PNG files or patterns with `*`, `?` or `[...]` in the file name (quote
    /// them), e.g. 'out/anim/f_*.png'; in natural order of their names.
    #[arg(required = true)]
    pub frames: Vec<String>,
    /// Output: .gif, or .mp4 (needs ffmpeg on PATH).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Frames per second.
    #[arg(long, default_value_t = 10.0)]
    pub fps: f64,
    /// Scale every frame to this width in pixels (keeping the aspect ratio).
    #[arg(long)]
    pub width: Option<u32>,
    /// GIF colour quantisation speed, 1 (best, slowest) to 30.
    #[arg(long, default_value_t = 10)]
    pub quality: i32,
}

pub fn run(a: AnimateArgs) -> Result<()> {
    if !(a.fps > 0.0 && a.fps <= 100.0) {
        bail!("--fps {}: must be in (0, 100]", a.fps);
    }
    if !(1..=30).contains(&a.quality) {
        bail!("--quality {}: must be 1 to 30", a.quality);
    }
    if a.width == Some(0) {
        bail!("--width 0: must be at least 1 pixel");
    }
    let files = expand(&a.frames)?;
    let ext = a
        .output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if !crate::output::names_a_folder(&a.output) {
        if let Some(dir) = a.output.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| {
                format!(
                    "-o {}: cannot create the folder {}",
                    a.output.display(),
                    dir.display()
                )
            })?;
        }
    }
    let inputs: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
    crate::output::check_file("-o", &a.output, &["gif", "mp4"], &[], &inputs)?;
    check_memory(&files, a.width, ext.as_deref() == Some("gif"))?;
    crate::output::clean_stale(&crate::output::folder_of(&a.output), |n| {
        Some(n) == a.output.file_name().and_then(|f| f.to_str())
    });
    let _ = ctrlc::set_handler(|| {
        if CANCEL.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\ninterrupt: stopping (interrupt again to quit at once)");
    });
    match ext.as_deref() {
        Some("gif") => {
            let (n, [w, h]) = write_gif(&files, &a.output, a.fps, a.width, a.quality)?;
            eprintln!(
                "{}: {n} frames of {w} x {h} at {} fps",
                a.output.display(),
                a.fps
            );
        }
        Some("mp4") => {
            write_mp4(&files, &a.output, a.fps, a.width)?;
            eprintln!(
                "{}: {} frames at {} fps",
                a.output.display(),
                files.len(),
                a.fps
            );
        }
        _ => bail!(
            "-o {}: the output must end in .gif or .mp4",
            a.output.display()
        ),
    }
    Ok(())
}

/// Natural order: runs of digits compare as numbers.
fn natural_key(s: &str) -> Vec<(u8, u128, String)> {
    let mut key = Vec::new();
    let mut chars = s.chars().peekable();
    while let Some(&c) = chars.peek() {
        let mut run = String::new();
        let digit = c.is_ascii_digit();
        while let Some(&c) = chars.peek() {
            if c.is_ascii_digit() != digit {
                break;
            }
            run.push(c);
            chars.next();
        }
        if digit {
            key.push((0, run.parse().unwrap_or(u128::MAX), run));
        } else {
            key.push((1, 0, run));
        }
    }
    key
}

/// The files named by `args`: plain paths as given, patterns expanded in natural
/// order.
fn expand(args: &[String]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for arg in args {
        let path = Path::new(arg);
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if !name.contains(['*', '?', '[']) {
            if !path.is_file() {
                bail!("{arg}: no such file");
            }
            out.push(path.to_path_buf());
            continue;
        }
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let pattern = glob::Pattern::new(name).with_context(|| format!("{arg}: not a pattern"))?;
        let mut found: Vec<PathBuf> = std::fs::read_dir(&dir)
            .with_context(|| format!("{arg}: cannot read the folder {}", dir.display()))?
            .filter_map(|e| e.ok())
            .filter(|e| pattern.matches(&e.file_name().to_string_lossy()) && e.path().is_file())
            .map(|e| e.path())
            .collect();
        if found.is_empty() {
            bail!("{arg}: no file matches");
        }
        found.sort_by_cached_key(|p| natural_key(&p.to_string_lossy()));
        out.extend(found);
    }
    Ok(out)
}

/// The size of frame `path` (from its header) and of the frame made of it at `width`.
fn frame_sizes(path: &Path, width: Option<u32>) -> Result<([u64; 2], [u64; 2])> {
    let (w, h) = image::image_dimensions(path)
        .with_context(|| format!("{}: cannot read the frame", path.display()))?;
    let (w, h) = (w as u64, h as u64);
    let out = match width {
        Some(tw) if tw as u64 != w => {
            let tw = tw as u64;
            let th = ((h as f64 * tw as f64 / w.max(1) as f64).round() as u64).max(1);
            [tw, th]
        }
        _ => [w, h],
    };
    Ok(([w, h], out))
}

/// Checks, from the frames' headers, that reading, scaling and encoding one frame fits
/// the memory budget, and (for GIF) that the frames fit the format.
fn check_memory(files: &[PathBuf], width: Option<u32>, gif: bool) -> Result<()> {
    use voltrace_core::limits::{bytes_of, check_memory};
    for f in files {
        let ([w, h], [tw, th]) = frame_sizes(f, width)?;
        let pixels = w.saturating_mul(h).saturating_add(tw.saturating_mul(th));
        check_memory(
            || {
                format!(
                    "{} ({w} x {h} pixels{}): a frame at {BYTES_PER_FRAME_PIXEL} bytes a pixel",
                    f.display(),
                    if [w, h] != [tw, th] {
                        format!(", --width {tw}: {tw} x {th}")
                    } else {
                        String::new()
                    }
                )
            },
            bytes_of(pixels, BYTES_PER_FRAME_PIXEL),
        )?;
        if gif && (tw > MAX_GIF_SIDE || th > MAX_GIF_SIDE) {
            bail!(
                "{}: frames of {tw} x {th} pixels do not fit a GIF (at most {MAX_GIF_SIDE} a side); lower --width",
                f.display()
            );
        }
    }
    Ok(())
}

/// An interrupt, as the error that stops the run.
fn interrupted(out: &Path) -> anyhow::Error {
    crate::Interrupted(format!("interrupted: {} not written", out.display())).into()
}

/// Frame `path` as RGBA, scaled to `width` if given; every frame must have the size
/// of the first (`size`, set by it).
fn load(path: &Path, width: Option<u32>, size: &mut Option<[u32; 2]>) -> Result<RgbaImage> {
    let img = image::open(path)
        .with_context(|| format!("{}: cannot read the frame", path.display()))?
        .to_rgba8();
    let (w, h) = img.dimensions();
    let img = match width {
        Some(tw) if tw != w => {
            let th = ((h as f64 * tw as f64 / w as f64).round() as u32).max(1);
            image::imageops::resize(&img, tw, th, image::imageops::FilterType::Triangle)
        }
        _ => img,
    };
    let dims = [img.width(), img.height()];
    match size {
        None => *size = Some(dims),
        Some(first) if *first != dims => bail!(
            "{}: {} x {} pixels, the first frame is {} x {}",
            path.display(),
            w,
            h,
            first[0],
            first[1]
        ),
        _ => {}
    }
    Ok(img)
}

/// Writes the frames as a looping GIF: (frames, [width, height]).
fn write_gif(
    files: &[PathBuf],
    out: &Path,
    fps: f64,
    width: Option<u32>,
    quality: i32,
) -> Result<(usize, [u32; 2])> {
    let mut size = None;
    let mut staged = crate::output::Staged::new();
    let mut stopped = false;
    staged.write(out, |tmp| {
        let file = std::fs::File::create(tmp)?;
        let mut enc = GifEncoder::new_with_speed(std::io::BufWriter::new(file), quality);
        enc.set_repeat(Repeat::Infinite)?;
        let delay = Delay::from_numer_denom_ms((1000.0 / fps).round().max(10.0) as u32, 1);
        for f in files {
            if CANCEL.load(Ordering::SeqCst) {
                stopped = true;
                return Ok(());
            }
            let img = load(f, width, &mut size)?;
            enc.encode_frame(Frame::from_parts(img, 0, 0, delay))
                .with_context(|| format!("{}: cannot encode the frame", f.display()))?;
        }
        Ok(())
    })?;
    if stopped || CANCEL.load(Ordering::SeqCst) {
        return Err(interrupted(out));
    }
    staged.commit()?;
    Ok((files.len(), size.unwrap_or([0, 0])))
}

/// `ffmpeg` on PATH, if any.
fn ffmpeg() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join("ffmpeg"))
        .find(|p| p.is_file())
}

/// Writes the frames as an H.264 MP4 through ffmpeg (frames copied, scaled, to a
/// temporary folder as a numbered sequence first).
fn write_mp4(files: &[PathBuf], out: &Path, fps: f64, width: Option<u32>) -> Result<()> {
    let Some(ffmpeg) = ffmpeg() else {
        bail!(
            "-o {}: writing MP4 needs ffmpeg, which is not on PATH (install it, or write a .gif)",
            out.display()
        );
    };
    let dir = std::env::temp_dir().join(format!("voltrace-animate-{}", std::process::id()));
    let mut staged = crate::output::Staged::new();
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let result = (|| -> Result<()> {
        let mut size = None;
        for (n, f) in files.iter().enumerate() {
            if CANCEL.load(Ordering::SeqCst) {
                return Err(interrupted(out));
            }
            let img = load(f, width, &mut size)?;
            let p = dir.join(format!("f_{n:06}.png"));
            img.save(&p)
                .with_context(|| format!("cannot write {}", p.display()))?;
        }
        staged.write(out, |tmp| {
            let status = std::process::Command::new(&ffmpeg)
                .args(["-loglevel", "error", "-nostdin", "-y", "-framerate"])
                .arg(format!("{fps}"))
                .arg("-i")
                .arg(dir.join("f_%06d.png"))
                .args([
                    "-vf",
                    "scale=trunc(iw/2)*2:trunc(ih/2)*2",
                    "-c:v",
                    "libx264",
                    "-pix_fmt",
                    "yuv420p",
                    "-f",
                    "mp4",
                ])
                .arg(tmp)
                .stdin(std::process::Stdio::null())
                .status()
                .with_context(|| format!("cannot run {}", ffmpeg.display()))?;
            if !status.success() {
                bail!("ffmpeg failed ({status})");
            }
            Ok(())
        })?;
        Ok(())
    })();
    let _ = std::fs::remove_dir_all(&dir);
    if CANCEL.load(Ordering::SeqCst) {
        return Err(interrupted(out));
    }
    result?;
    staged.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn natural_order_compares_digit_runs_as_numbers() {
        let mut v = vec!["f_10.png", "f_2.png", "f_1.png"];
        v.sort_by_cached_key(|s| natural_key(s));
        assert_eq!(v, ["f_1.png", "f_2.png", "f_10.png"]);
    }
}
