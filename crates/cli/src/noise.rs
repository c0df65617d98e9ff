//! `voltrace noise`.

use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use voltrace_core::grid::{npy, vol};
use voltrace_core::{Affine3A, Bounds3, DenseGrid, Vec3};
use voltrace_gen::{CloudParams, Envelope};
use voltrace_vdb::{VdbGrid, WriteOptions};

/// Generate a 1/f noise cloud (see docs/SCENES.md, density type "noise"). The defaults
/// make a cumulus-like blob clear of the box's faces.
#[derive(clap::Args, Debug)]
pub struct NoiseArgs {
    /// Resolution nx,ny,nz.
    #[arg(long, value_delimiter = ',', default_value = "64,64,32")]
    pub dims: Vec<usize>,
    /// Spectral exponent: power ~ |k|^-beta, in [0, 8]; larger is smoother.
    #[arg(long, default_value_t = 3.4)]
    pub beta: f32,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Envelope: ellipsoid or none.
    #[arg(long, default_value = "ellipsoid")]
    pub envelope: String,
    /// Envelope radii (fractions of the half-extent) x,y,z.
    #[arg(long, value_delimiter = ',', default_value = "0.85,0.7,0.75")]
    pub envelope_radii: Vec<f32>,
    /// Envelope weight.
    #[arg(long, default_value_t = 2.4)]
    pub envelope_weight: f32,
    /// Noise weight.
    #[arg(long, default_value_t = 0.5)]
    pub noise_weight: f32,
    /// Threshold subtracted before clamping at 0.
    #[arg(long, default_value_t = 0.9)]
    pub threshold: f32,
    /// Final gain (the peak, unless --no-normalize).
    #[arg(long, default_value_t = 1.0)]
    pub gain: f32,
    /// Keep raw values instead of dividing by the maximum.
    #[arg(long)]
    pub no_normalize: bool,
    /// Fade to zero over this fraction of the half-extent at the box faces, in [0, 1].
    #[arg(long, default_value_t = 0.15)]
    pub edge_fade: f32,
    /// How the noise is made: `fft`, one spectral synthesis over the whole box (about 16
    /// bytes a voxel while it runs), or `tiled`, octaves of B-spline noise made tile by
    /// tile with only the non-empty 8^3 bricks kept (memory follows the cloud: for
    /// 1024^3 and larger boxes). The two give different clouds of the same spectrum.
    #[arg(long, default_value = "fft", value_parser = ["fft", "tiled"])]
    pub synthesis: String,
    /// Output file: .npy (numpy, index `[z][y][x]`), .vol (Mitsuba) or .vdb (OpenVDB
    /// fog volume, grid "density": zero voxels left out, the same box in the world).
    #[arg(short, long)]
    pub output: PathBuf,
}

pub fn run(a: NoiseArgs) -> Result<()> {
    let [nx, ny, nz] = a.dims[..] else {
        bail!("--dims needs three numbers nx,ny,nz, got {:?}", a.dims)
    };
    let dims = [nx, ny, nz];
    let radii = match a.envelope_radii[..] {
        [x, y, z] => [x, y, z],
        ref other => bail!("--envelope-radii needs three numbers x,y,z, got {other:?}"),
    };
    let params = CloudParams {
        dims,
        beta: a.beta,
        seed: a.seed,
        envelope: match a.envelope.as_str() {
            "ellipsoid" => Envelope::Ellipsoid,
            "none" => Envelope::None,
            other => bail!("--envelope {other}: expected ellipsoid or none"),
        },
        envelope_radii: radii,
        envelope_weight: a.envelope_weight,
        noise_weight: a.noise_weight,
        threshold: a.threshold,
        gain: a.gain,
        normalize: !a.no_normalize,
        edge_fade: a.edge_fade,
    };
    use voltrace_core::limits::{bytes_of, check_memory};
    crate::output::check_file("-o", &a.output, &["npy", "vol", "vdb"], &[], &[])?;
    let ext = crate::output::extension(&a.output);
    let ext = ext.as_str();
    crate::output::clean_stale(&crate::output::folder_of(&a.output), |n| {
        Some(n) == a.output.file_name().and_then(|f| f.to_str())
    });
    let voxels = (nx as u64)
        .checked_mul(ny as u64)
        .and_then(|v| v.checked_mul(nz as u64))
        .unwrap_or(u64::MAX);
    voltrace_core::limits::VOXELS
        .check(voxels)
        .map_err(|e| anyhow::anyhow!("--dims {nx},{ny},{nz}: {e}"))?;
    // The box a scene gives these grids by default: longest side 1, at the origin
    let n = Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32);
    let bounds = Bounds3::new(Vec3::ZERO, n / n.max_element());
    let tiled = a.synthesis == "tiled";
    let made = if tiled && ext == "vdb" {
        let (vdb, nonzero) = tiled_vdb(&params, bounds)?;
        Made::Leaves(Box::new(vdb), nonzero)
    } else {
        // FFT: the grid and the complex field beside it; tiled: the bricks, then the
        // dense grid they fill
        let per_voxel = if tiled { 8 } else { 16 };
        check_memory(
            || {
                format!(
                    "--dims {nx},{ny},{nz}: {voxels} voxels at {per_voxel} bytes each{}",
                    if tiled {
                        ""
                    } else {
                        " (--synthesis tiled -o x.vdb holds only the cloud's bricks)"
                    }
                )
            },
            bytes_of(voxels, per_voxel),
        )?;
        Made::Dense(
            if tiled {
                voltrace_gen::cloud_tiled_dense(&params)
            } else {
                voltrace_gen::cloud(&params)
            }
            .context("noise generation failed")?,
        )
    };
    let nonzero = match &made {
        Made::Leaves(_, n) => *n,
        Made::Dense(d) => d.iter().filter(|&&v| v > 0.0).count() as u64,
    };
    let mut staged = crate::output::Staged::new();
    staged.write(&a.output, |t| {
        match (made, ext) {
            (Made::Dense(d), "npy") => npy::write(t, dims, &d)?,
            (Made::Dense(d), "vol") => vol::write(t, dims, &d, bounds)?,
            (Made::Dense(d), _) => {
                let grid = DenseGrid::new(dims, d, bounds)?;
                let vdb = VdbGrid::from_dense_grid("density", &grid, Affine3A::IDENTITY)?;
                voltrace_vdb::write(t, &[vdb], &WriteOptions::default())?
            }
            (Made::Leaves(vdb, _), _) => voltrace_vdb::write(t, &[*vdb], &WriteOptions::default())?,
        }
        Ok(())
    })?;
    staged.commit()?;
    eprintln!(
        "{}: {:?} voxels, {:.1}% non-zero",
        a.output.display(),
        dims,
        100.0 * nonzero as f64 / voxels as f64
    );
    Ok(())
}

/// A cloud as made: a dense grid (x fastest), or a VDB grid's leaves and the count of
/// its non-zero voxels.
enum Made {
    Dense(Vec<f32>),
    Leaves(Box<VdbGrid>, u64),
}

/// The tiled cloud of `params` as an OpenVDB fog volume over `bounds`, built brick by
/// brick into leaves (no dense grid); with its non-zero voxel count.
fn tiled_vdb(params: &CloudParams, bounds: Bounds3) -> Result<(VdbGrid, u64)> {
    use voltrace_gen::BRICK;
    use voltrace_vdb::Leaf;
    // The leaves twice: the tiles' lists, and the one list they are moved into
    let (budget, _) = voltrace_core::limits::memory_budget()?;
    let max_leaves = (budget / (2 * std::mem::size_of::<Leaf>() as u64)) as usize;
    let cloud = voltrace_gen::cloud_tiled(params, max_leaves, |origin, values| {
        let mut leaf = Leaf::new(origin.map(|v| v as i32), 0.0);
        for z in 0..BRICK {
            for y in 0..BRICK {
                for x in 0..BRICK {
                    let v = values[(z * BRICK + y) * BRICK + x];
                    if v > 0.0 {
                        let n = Leaf::offset(x, y, z);
                        leaf.values[n] = v;
                        leaf.set_active(n, true);
                    }
                }
            }
        }
        leaf
    })
    .context("noise generation failed")?;
    let scale = cloud.scale;
    let mut leaves = cloud.bricks;
    use rayon::prelude::*;
    leaves
        .par_iter_mut()
        .for_each(|l| l.values.iter_mut().for_each(|v| *v *= scale));
    let vdb = VdbGrid::fog_volume_from_leaves("density", leaves, params.dims, bounds)?;
    Ok((vdb, cloud.nonzero))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        noise: NoiseArgs,
    }

    #[test]
    fn flag_defaults_are_the_library_defaults() {
        let a = Cli::parse_from(["noise", "-o", "x.npy"]).noise;
        let d = CloudParams::default();
        assert_eq!(a.dims, d.dims);
        assert_eq!(a.beta, d.beta);
        assert_eq!(a.seed, d.seed);
        assert_eq!(a.envelope, "ellipsoid");
        assert_eq!(d.envelope, Envelope::Ellipsoid);
        assert_eq!(a.envelope_radii, d.envelope_radii);
        assert_eq!(a.envelope_weight, d.envelope_weight);
        assert_eq!(a.noise_weight, d.noise_weight);
        assert_eq!(a.threshold, d.threshold);
        assert_eq!(a.gain, d.gain);
        assert_eq!(!a.no_normalize, d.normalize);
        assert_eq!(a.edge_fade, d.edge_fade);
    }
}
