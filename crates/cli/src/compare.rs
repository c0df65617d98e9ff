//! `voltrace compare`.

use anyhow::{bail, Context, Result};
use std::io::Read;
use std::path::{Path, PathBuf};

/// Compare two EXR renders.
#[derive(clap::Args, Debug)]
pub struct CompareArgs {
    /// The image to judge.
    pub test: PathBuf,
    /// The reference (for example a converged `path` render).
    pub reference: PathBuf,
    /// Write a false-colour error image here (PNG): red too bright, blue too dark.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Error (in units of the reference's mean radiance) at which the colours saturate.
    #[arg(long, default_value_t = 0.5)]
    pub scale: f64,
}

/// Reads an OpenEXR file's RGBA, first checking it is one (its magic number), so that
/// a PNG or anything else is named as such.
fn read_exr(path: &Path) -> Result<(usize, usize, Vec<f32>)> {
    let mut magic = [0u8; 4];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut magic))
        .with_context(|| format!("{}: cannot read", path.display()))?;
    if magic != [0x76, 0x2f, 0x31, 0x01] {
        bail!(
            "{} is not an OpenEXR file (compare reads the .exr a render writes)",
            path.display()
        );
    }
    Ok(voltrace_image::read_exr_rgba(path)?)
}

pub fn run(a: CompareArgs) -> Result<()> {
    if !(a.scale.is_finite() && a.scale > 0.0) {
        bail!("--scale {}: must be a positive number", a.scale);
    }
    if let Some(out) = &a.output {
        crate::output::check_file("-o", out, &["png"], &[], &[&a.test, &a.reference])?;
    }
    let (wt, ht, test) = read_exr(&a.test)?;
    let (wr, hr, reference) = read_exr(&a.reference)?;
    if (wt, ht) != (wr, hr) {
        bail!(
            "{} is {wt}x{ht} but {} is {wr}x{hr}",
            a.test.display(),
            a.reference.display()
        );
    }
    let e = voltrace_image::image_errors(&test, &reference, 4)?;
    println!(
        "test       {}  (mean {:.6e})",
        a.test.display(),
        e.mean_test
    );
    println!(
        "reference  {}  (mean {:.6e})",
        a.reference.display(),
        e.mean_reference
    );
    println!("RMSE                 {:.6e}", e.rmse);
    println!(
        "relative RMSE        {:.4} ({:.2}%)",
        e.relative_rmse,
        100.0 * e.relative_rmse
    );
    println!(
        "mean relative error  {:.4} ({:.2}%)",
        e.mean_relative_error,
        100.0 * e.mean_relative_error
    );
    if let Some(out) = a.output {
        let mut staged = crate::output::Staged::new();
        staged.write(&out, |t| {
            Ok(voltrace_image::write_error_png(
                t, wt, ht, &test, &reference, 4, a.scale,
            )?)
        })?;
        staged.commit()?;
        println!("error image          {}", out.display());
    }
    Ok(())
}
