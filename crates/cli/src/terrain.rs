//! `voltrace terrain`: a fractal height field ([`voltrace_gen::terrain`]) written as a
//! Wavefront OBJ mesh (`v`, `vn`, `f v//vn` records, z up, two triangles per cell) or as
//! a float32 `.npy` of the heights. The `.npy` has numpy shape `(1, n, n)`, index
//! `[0][j][i]` (the writer's 3D layout with one z slice), so `np.load(f)[0]` is the
//! `n` x `n` height array with x along the last axis.

use anyhow::{bail, Context, Result};
use std::io::Write;
use std::path::PathBuf;
use voltrace_core::atomic::write_atomic;
use voltrace_core::grid::npy;
use voltrace_gen::TerrainParams;
use voltrace_geometry::TriangleMesh;

/// Generate a fractal terrain (fBm by spectral synthesis) as an OBJ mesh or .npy heights.
#[derive(clap::Args, Debug)]
pub struct TerrainArgs {
    /// Samples per side (2 to 8193).
    #[arg(long, default_value_t = 257)]
    pub size: usize,
    /// World box x0,y0,x1,y1 the samples span.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        default_value = "-1,-1,1,1"
    )]
    pub extent: Vec<f32>,
    /// Peak height in scene units (heights span [0, height]).
    #[arg(long, default_value_t = 0.6)]
    pub height: f32,
    /// Hurst exponent H in (0, 1): near 1 smooth, near 0 rough (spectrum |k|^-(2H+2)).
    #[arg(long, default_value_t = 0.8)]
    pub roughness: f32,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Radial falloff strength in [0, 1]: lowers the edges; 1 makes a single massif.
    #[arg(long)]
    pub falloff: Option<f32>,
    /// Heights below this (scene units) are raised to it: a flat sea.
    #[arg(long)]
    pub sea_level: Option<f32>,
    /// Output file: .obj (mesh) or .npy (heights, numpy shape (1, n, n)).
    #[arg(short, long)]
    pub output: PathBuf,
}

pub fn run(a: TerrainArgs) -> Result<()> {
    let [x0, y0, x1, y1] = a.extent[..] else {
        bail!(
            "--extent needs four numbers x0,y0,x1,y1, got {:?}",
            a.extent
        )
    };
    let params = TerrainParams {
        size: a.size,
        extent: [x0, y0, x1, y1],
        height: a.height,
        roughness: a.roughness,
        seed: a.seed,
        sea_level: a.sea_level,
        falloff: a.falloff,
    };
    crate::output::check_file("-o", &a.output, &["obj", "npy"], &[], &[])?;
    let ext = crate::output::extension(&a.output);
    crate::output::clean_stale(&crate::output::folder_of(&a.output), |n| {
        Some(n) == a.output.file_name().and_then(|f| f.to_str())
    });
    let heights = voltrace_gen::terrain(&params).map_err(|e| match e {
        voltrace_gen::GenError::Param { key, message } => anyhow::anyhow!("--{key}: {message}"),
        e => anyhow::anyhow!("--size {}: {e}", params.size),
    })?;
    let n = params.size;
    let what = if ext == "npy" {
        let mut staged = crate::output::Staged::new();
        staged.write(&a.output, |t| Ok(npy::write(t, [n, n, 1], &heights)?))?;
        staged.commit()?;
        format!("{n} x {n} heights")
    } else {
        let mesh = TriangleMesh::height_field(&heights, n, n, [x0, y0], [x1, y1])
            .context("cannot mesh the height field")?;
        let mut staged = crate::output::Staged::new();
        staged.write(&a.output, |t| write_obj(t, &mesh, &params))?;
        staged.commit()?;
        format!(
            "{} vertices, {} triangles",
            mesh.positions.len(),
            mesh.triangles()
        )
    };
    eprintln!(
        "{}: {what}, heights in [0, {}]",
        a.output.display(),
        params.height
    );
    Ok(())
}

/// Writes `mesh` (positions, normals, triangles) as OBJ, atomically.
fn write_obj(path: &std::path::Path, mesh: &TriangleMesh, p: &TerrainParams) -> Result<()> {
    write_atomic(path, |w| {
        writeln!(
            w,
            "# voltrace terrain: size {}, extent {:?}, height {}, roughness {}, seed {}, falloff {:?}, sea_level {:?}",
            p.size, p.extent, p.height, p.roughness, p.seed, p.falloff, p.sea_level
        )?;
        // Shortest round-trip float formatting: the file holds the f32 values exactly
        for v in &mesh.positions {
            writeln!(w, "v {} {} {}", v.x, v.y, v.z)?;
        }
        for n in &mesh.normals {
            writeln!(w, "vn {} {} {}", n.x, n.y, n.z)?;
        }
        for t in mesh.indices.chunks_exact(3) {
            let [a, b, c] = [t[0] + 1, t[1] + 1, t[2] + 1];
            writeln!(w, "f {a}//{a} {b}//{b} {c}//{c}")?;
        }
        Ok(())
    })
    .with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: TerrainArgs,
    }

    #[test]
    fn flag_defaults_are_the_library_defaults() {
        let a = Cli::parse_from(["terrain", "-o", "t.obj"]).args;
        let d = TerrainParams::default();
        assert_eq!(a.size, d.size);
        assert_eq!(a.extent, d.extent.to_vec());
        assert_eq!(a.height, d.height);
        assert_eq!(a.roughness, d.roughness);
        assert_eq!(a.seed, d.seed);
        assert_eq!((a.falloff, a.sea_level), (d.falloff, d.sea_level));
        // Negative extents parse without `=`.
        let a = Cli::parse_from(["terrain", "--extent", "-2,-1,2,1", "-o", "t.obj"]).args;
        assert_eq!(a.extent, vec![-2.0, -1.0, 2.0, 1.0]);
    }
}
