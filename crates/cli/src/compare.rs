//! `voltrace compare`.

use anyhow::{bail, Result};
use std::path::PathBuf;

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

pub fn run(a: CompareArgs) -> Result<()> {
    let (wt, ht, test) = voltrace_image::read_exr_rgba(&a.test)?;
    let (wr, hr, reference) = voltrace_image::read_exr_rgba(&a.reference)?;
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
        voltrace_image::write_error_png(&out, wt, ht, &test, &reference, 4, a.scale)?;
        println!("error image          {}", out.display());
    }
    Ok(())
}
