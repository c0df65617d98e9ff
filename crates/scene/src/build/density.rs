//! `density = { type = ..., ... }` as a grid: NumPy and `.vol` files, constants,
//! noise clouds, particle frames (and OpenVDB files, in [`super::vdb`]), over the box
//! the table fills.

use super::vdb::{vdb_density, VdbPlacement};
use crate::checks::{self, non_negative, vec3};
use crate::desc::{BoundsDesc, DensityDesc, EnvelopeDesc, Layout, NoiseDesc, ParticleField};
use crate::error::{SceneError, Source};
use glam::{Affine3A, Vec3};
use std::path::Path;
use voltrace_core::grid::{npy, vol, SparseGrid};
use voltrace_core::{Bounds3, DenseGrid, DensityGrid, GridError};
use voltrace_gen::{CloudParams, Envelope, GenError};

/// A grid made from a `density` table.
pub(crate) struct GridSource {
    /// The values, over a box in the grid's own space.
    pub grid: DensityGrid,
    /// The rigid or affine part of an OpenVDB grid's placement that its box does not
    /// already hold; it comes before the medium's `transform`.
    pub medium_from_grid: Option<Affine3A>,
    /// An OpenVDB grid's voxels and transform.
    pub vdb: Option<VdbPlacement>,
}

/// Which box a `density` table fills.
#[derive(Clone, Copy)]
pub(crate) enum Fill<'a> {
    /// A medium's density: its `bounds` key, if given.
    Medium(Option<&'a BoundsDesc>),
    /// A side grid (albedo, emission, temperature): the density's box, and the
    /// density's placement when it came from an OpenVDB file.
    Side(&'a BoundsDesc, Option<&'a VdbPlacement>),
}

/// The grid of the density table `d` at `at` (`medium[0].density`), filling the box
/// `fill` says (given by the key `bounds_key`); files are read from `base`.
pub(crate) fn density(
    d: &DensityDesc,
    fill: Fill,
    src: &Source,
    at: &str,
    bounds_key: &str,
    base: &Path,
) -> Result<GridSource, SceneError> {
    let bounds = match fill {
        Fill::Medium(b) => b,
        Fill::Side(b, _) => Some(b),
    };
    let explicit = bounds
        .map(|b| {
            let (min, max) = (vec3(b.min), vec3(b.max));
            checks::position(src, bounds_key, &b.min)?;
            checks::position(src, bounds_key, &b.max)?;
            if max.cmpgt(min).all() && (max - min).min_element() >= checks::MIN_SIZE {
                Ok(Bounds3::new(min, max))
            } else {
                Err(src.error(
                    bounds_key,
                    format!(
                        "min {:?} max {:?}: need max > min on every axis, by at least {:e}",
                        b.min,
                        b.max,
                        checks::MIN_SIZE
                    ),
                ))
            }
        })
        .transpose()?;
    // Default box: longest side 1, voxels cubic, corner at the origin
    let default_box = |dims: [usize; 3]| {
        let n = Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32);
        Bounds3::new(Vec3::ZERO, n / n.max_element())
    };
    let grid_err = |key: &str, e: GridError| src.error(key, e.to_string());
    let file_key = format!("{at}.file");
    let (dense, layout) = match d {
        DensityDesc::Vdb { file, grid, layout } => {
            return vdb_density(
                &base.join(file),
                grid.as_deref(),
                *layout,
                fill,
                src,
                at,
                bounds_key,
            );
        }
        DensityDesc::Npy(f) => {
            let g = npy::read(&base.join(&f.file)).map_err(|e| grid_err(&file_key, e))?;
            let b = explicit.unwrap_or_else(|| default_box(g.dims));
            let grid = DenseGrid::new(g.dims, g.data, b).map_err(|e| grid_err(&file_key, e))?;
            (grid, f.layout)
        }
        DensityDesc::Vol(f) => {
            let g = vol::read(&base.join(&f.file)).map_err(|e| grid_err(&file_key, e))?;
            let grid = DenseGrid::new(g.dims, g.data, explicit.unwrap_or(g.bounds))
                .map_err(|e| grid_err(&file_key, e))?;
            (grid, f.layout)
        }
        DensityDesc::Particles {
            file,
            frame,
            field,
            layout,
        } => {
            let splat = particle_frame(&base.join(file), *frame).map_err(|e| match e {
                ParticleLoad::File(e) => e,
                ParticleLoad::Frame(e) => src.error(&format!("{at}.frame"), e),
            })?;
            let grid = match field {
                ParticleField::Density => splat.density,
                ParticleField::Temperature => splat.temperature,
            };
            if explicit.is_some_and(|b| b != grid.bounds()) {
                return Err(src.error(
                    bounds_key,
                    format!(
                        "a particle grid fills the [grid] box of its particle file ({:?} to {:?}), not this box",
                        grid.bounds().min.to_array(),
                        grid.bounds().max.to_array()
                    ),
                ));
            }
            (grid, *layout)
        }
        DensityDesc::Constant { value, layout } => {
            let v = non_negative(src, &format!("{at}.value"), *value)?;
            let b = explicit.unwrap_or(Bounds3::new(Vec3::ZERO, Vec3::ONE));
            (
                DenseGrid::constant(v, b).map_err(|e| grid_err(at, e))?,
                *layout,
            )
        }
        DensityDesc::Noise(n) => {
            let params = cloud_params(n);
            let data = voltrace_gen::cloud(&params).map_err(|e| match e {
                GenError::Param { key, message } => src.error(&format!("{at}.{key}"), message),
                GenError::Grid(g) => src.error(&format!("{at}.dims"), g.to_string()),
                other => src.error(at, other.to_string()),
            })?;
            let b = explicit.unwrap_or_else(|| default_box(params.dims));
            let grid = DenseGrid::new(params.dims, data, b).map_err(|e| grid_err(at, e))?;
            (grid, n.layout)
        }
        DensityDesc::Homogeneous | DensityDesc::HeightFog { .. } => {
            return Err(src.error(
                &format!("{at}.type"),
                format!(
                    "\"{}\" is an analytic medium, not a grid: only a medium's density can be",
                    d.type_name()
                ),
            ))
        }
    };
    // Bricks for the asking (a grid read whole is dense by default)
    let grid = match layout {
        Layout::Sparse => SparseGrid::from_dense(&dense)
            .map_err(|e| grid_err(at, e))?
            .into(),
        Layout::Auto | Layout::Dense => dense.into(),
    };
    Ok(GridSource {
        grid,
        medium_from_grid: None,
        vdb: None,
    })
}

/// The cloud of a noise table: its keys, else the defaults of [`CloudParams`].
fn cloud_params(n: &NoiseDesc) -> CloudParams {
    let d = CloudParams::default();
    CloudParams {
        dims: n.dims.unwrap_or(d.dims),
        beta: n.beta.unwrap_or(d.beta),
        seed: n.seed.unwrap_or(d.seed),
        envelope: match n.envelope {
            None | Some(EnvelopeDesc::Ellipsoid) => Envelope::Ellipsoid,
            Some(EnvelopeDesc::None) => Envelope::None,
        },
        envelope_radii: n.envelope_radii.unwrap_or(d.envelope_radii),
        envelope_weight: n.envelope_weight.unwrap_or(d.envelope_weight),
        noise_weight: n.noise_weight.unwrap_or(d.noise_weight),
        threshold: n.threshold.unwrap_or(d.threshold),
        gain: n.gain.unwrap_or(d.gain),
        normalize: n.normalize.unwrap_or(d.normalize),
        edge_fade: n.edge_fade.unwrap_or(d.edge_fade),
    }
}

/// Why a particle density could not be made.
enum ParticleLoad {
    /// The particle file is bad (its own located error).
    File(SceneError),
    /// The simulation or splat failed.
    Frame(String),
}

thread_local! {
    /// The last particle frame splatted on this thread: a medium's density and its
    /// temperature grid name the same frame, which is simulated once.
    static LAST_SPLAT: std::cell::RefCell<Option<(std::path::PathBuf, usize, voltrace_gen::particles::Splat)>> =
        const { std::cell::RefCell::new(None) };
}

/// Simulates frame `frame` of the particle file at `file` and splats it.
fn particle_frame(
    file: &Path,
    frame: usize,
) -> Result<voltrace_gen::particles::Splat, ParticleLoad> {
    let hit = LAST_SPLAT.with(|c| {
        c.borrow()
            .as_ref()
            .filter(|(f, n, _)| f == file && *n == frame)
            .map(|(_, _, s)| s.clone())
    });
    if let Some(s) = hit {
        return Ok(s);
    }
    let system = crate::particles::load_particles(file).map_err(ParticleLoad::File)?;
    if frame >= system.frames {
        return Err(ParticleLoad::Frame(format!(
            "frame {frame}: the particle file {} has frames 0..{}",
            file.display(),
            system.frames
        )));
    }
    let splat = crate::particles::simulate_frame(&system, frame)
        .map_err(|e| ParticleLoad::Frame(e.to_string()))?;
    LAST_SPLAT.with(|c| *c.borrow_mut() = Some((file.to_owned(), frame, splat.clone())));
    Ok(splat)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::tests::{desc_of, source, MINIMAL};

    /// The density of a medium whose table holds `table`, read from `base`.
    fn density_in(table: &str, base: &Path) -> Result<GridSource, String> {
        let text = format!("{MINIMAL}[[medium]]\n{table}\n");
        let desc = desc_of(&text);
        let m = &desc.media[0];
        density(
            &m.density,
            Fill::Medium(m.bounds.as_ref()),
            &source(&text),
            "medium[0].density",
            "medium[0].bounds",
            base,
        )
        .map_err(|e| e.to_string())
    }

    fn density_of(table: &str) -> Result<GridSource, String> {
        density_in(table, Path::new("."))
    }

    #[test]
    fn constant_and_noise_grids_fill_their_box() {
        let g = density_of("density = { type = \"constant\", value = 2 }\nbounds = { min = [0, 0, 0], max = [2, 1, 1] }").unwrap().grid;
        assert_eq!(
            g.bounds(),
            Bounds3::new(Vec3::ZERO, Vec3::new(2.0, 1.0, 1.0))
        );
        assert_eq!(g.sample(Vec3::new(1.0, 0.5, 0.5)), 2.0);
        assert!(matches!(g, DensityGrid::Dense(_)));
        let g = density_of(
            "density = { type = \"noise\", dims = [8, 4, 4], seed = 3, layout = \"sparse\" }",
        )
        .unwrap()
        .grid;
        assert_eq!(g.dims(), [8, 4, 4]);
        assert_eq!(
            g.bounds(),
            Bounds3::new(Vec3::ZERO, Vec3::new(1.0, 0.5, 0.5))
        );
        assert!(matches!(g, DensityGrid::Sparse(_)));
    }

    #[test]
    fn npy_files_are_read_from_the_base_folder() {
        let dir = tempfile::tempdir().unwrap();
        npy::write(&dir.path().join("d.npy"), [2, 2, 1], &[1.0, 2.0, 3.0, 4.0]).unwrap();
        let g = density_in("density = { type = \"npy\", file = \"d.npy\" }", dir.path())
            .unwrap()
            .grid;
        assert_eq!(g.dims(), [2, 2, 1]);
        let e = density_in(
            "density = { type = \"npy\", file = \"none.npy\" }",
            dir.path(),
        )
        .err()
        .unwrap();
        assert!(e.starts_with("s.toml:5: medium[0].density.file: "), "{e}");
    }

    #[test]
    fn mistakes_name_their_key_and_line() {
        for (table, want) in [
            ("density = { type = \"constant\", value = -1 }", "s.toml:5: medium[0].density.value: -1: must be finite and >= 0"),
            ("density = { type = \"constant\" }\nbounds = { min = [0, 0, 0], max = [1, 0, 1] }", "s.toml:6: medium[0].bounds: min [0.0, 0.0, 0.0] max [1.0, 0.0, 1.0]: need max > min"),
            ("density = { type = \"noise\", dims = [4, 4, 4], gain = -1 }", "s.toml:5: medium[0].density.gain: "),
            ("density = { type = \"homogeneous\" }", "s.toml:5: medium[0].density.type: \"homogeneous\" is an analytic medium"),
        ] {
            let e = density_of(table).err().unwrap();
            assert!(e.starts_with(want), "{table}:\n{e}\nshould start with\n{want}");
        }
    }

    #[test]
    fn keys_of_other_types_and_missing_keys_are_parse_errors() {
        for (table, want) in [
            ("density = { type = \"constant\", value = 1.0, beta = 2 }", "s.toml:5: medium[0].density.beta: unknown field `beta`, expected `value` or `layout`"),
            ("density = { type = \"npy\" }", "s.toml:5: medium[0].density: missing field `file`"),
            ("density = { type = \"cloud\" }", "s.toml:5: medium[0].density.type: unknown variant `cloud`, expected one of `npy`, `vol`, `vdb`, `noise`, `constant`, `particles`, `homogeneous`, `height_fog`"),
            ("density = { type = \"noise\", envelope = \"box\" }", "s.toml:5: medium[0].density.envelope: unknown variant `box`, expected `ellipsoid` or `none`"),
            ("density = { type = \"particles\", file = \"p.toml\", field = \"smoke\" }", "s.toml:5: medium[0].density.field: unknown variant `smoke`, expected `density` or `temperature`"),
            ("density = { type = \"homogeneous\", base = 1 }", "s.toml:5: medium[0].density.base: unknown field `base`, there are no fields"),
            ("[medium.density]\ntype = \"vol\"\nfile = \"a.vol\"\nlayout = \"bricks\"", "s.toml:8: medium[0].density.layout: unknown variant `bricks`, expected one of `auto`, `dense`, `sparse`"),
            ("density = { type = \"noise\", dims = [4, \"a\", 4] }", "s.toml:5: medium[0].density.dims[1]: invalid type: string \"a\""),
        ] {
            let text = format!("{MINIMAL}[[medium]]\n{table}\n");
            let e = crate::parse(&text, "s.toml".as_ref()).unwrap_err().to_string();
            assert!(e.starts_with(want), "{table}:\n{e}\nshould start with\n{want}");
        }
    }
}
