//! `density = { type = ..., ... }` as a grid: NumPy and `.vol` files, constants,
//! noise clouds, particle frames (and OpenVDB files, in [`super::vdb`]), over the box
//! the table fills; and a medium's `albedo_grid`, which may also be RGB (a 3-channel
//! `.vol`, an `.npy` of shape `(nz, ny, nx, 3)`).

use super::vdb::{vdb_density, VdbPlacement};
use crate::checks::{self, non_negative, vec3};
use crate::desc::{BoundsDesc, DensityDesc, EnvelopeDesc, Layout, NoiseDesc, ParticleField};
use crate::error::{SceneError, Source};
use glam::{Affine3A, Vec3};
use std::io::Read;
use std::path::Path;
use voltrace_core::grid::{check_dims, npy, try_zeroed, vol, SparseGrid};
use voltrace_core::{Bounds3, DenseGrid, DensityGrid, GridError};
use voltrace_gen::{CloudParams, Envelope, GenError};
use voltrace_media::AlbedoGrid;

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

/// The box `fill` names, checked (given by the key `bounds_key`); `None`: a medium's
/// density without `bounds`, which fills its file's or the default box.
fn explicit_box(fill: Fill, src: &Source, bounds_key: &str) -> Result<Option<Bounds3>, SceneError> {
    let bounds = match fill {
        Fill::Medium(b) => b,
        Fill::Side(b, _) => Some(b),
    };
    bounds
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
        .transpose()
}

/// The default box of a grid of `dims`: longest side 1, voxels cubic, corner at the
/// origin.
fn default_box(dims: [usize; 3]) -> Bounds3 {
    let n = Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32);
    Bounds3::new(Vec3::ZERO, n / n.max_element())
}

/// `dense` stored as `layout` asks: bricks for `"sparse"` (a grid read whole is dense
/// by default).
fn with_layout(
    dense: DenseGrid,
    layout: Layout,
    src: &Source,
    at: &str,
) -> Result<DensityGrid, SceneError> {
    Ok(match layout {
        Layout::Sparse => SparseGrid::from_dense(&dense)
            .map_err(|e| src.error(at, e.to_string()))?
            .into(),
        Layout::Auto | Layout::Dense => dense.into(),
    })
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
    let explicit = explicit_box(fill, src, bounds_key)?;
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
    Ok(GridSource {
        grid: with_layout(dense, layout, src, at)?,
        medium_from_grid: None,
        vdb: None,
    })
}

/// The grid of a medium's `albedo_grid` table `d` at `at` (`medium[0].albedo_grid`):
/// [`density`]'s, one channel, except that a `.vol` file of three channels or an
/// `.npy` array of shape `(nz, ny, nx, 3)` is an RGB albedo grid, each channel its own
/// grid over the same box (trilinear per channel). Other channel counts are errors at
/// `{at}.file`.
pub(crate) fn albedo_density(
    d: &DensityDesc,
    fill: Fill,
    src: &Source,
    at: &str,
    bounds_key: &str,
    base: &Path,
) -> Result<AlbedoGrid, SceneError> {
    let grey = || density(d, fill, src, at, bounds_key, base).map(|g| g.grid.into());
    let (f, path) = match d {
        DensityDesc::Vol(f) | DensityDesc::Npy(f) => (f, base.join(&f.file)),
        _ => return grey(),
    };
    let read = match d {
        DensityDesc::Vol(_) => vol_rgb(&path),
        _ => npy_rgb(&path),
    };
    let file_key = format!("{at}.file");
    let Some(rgb) = read.map_err(|e| src.error(&file_key, e.to_string()))? else {
        return grey();
    };
    let b = explicit_box(fill, src, bounds_key)?
        .or(rgb.bounds)
        .unwrap_or_else(|| default_box(rgb.dims));
    let mut channels = Vec::with_capacity(3);
    for (data, name) in rgb.channels.into_iter().zip(["red", "green", "blue"]) {
        let dense = DenseGrid::new(rgb.dims, data, b).map_err(|e| {
            src.error(
                &file_key,
                format!("{}: the {name} channel: {e}", path.display()),
            )
        })?;
        channels.push(with_layout(dense, f.layout, src, at)?);
    }
    let channels: [DensityGrid; 3] = channels.try_into().expect("three channels");
    AlbedoGrid::rgb(channels).map_err(|e| src.error(&file_key, e.to_string()))
}

/// The three channels of an RGB albedo file, x fastest, and the box a `.vol` declares.
struct RgbFile {
    dims: [usize; 3],
    channels: [Vec<f32>; 3],
    bounds: Option<Bounds3>,
}

/// A regular file, buffered, and its length; `None` where it cannot be opened (the
/// one-channel readers then report why).
fn open_with_length(path: &Path) -> Option<(std::io::BufReader<std::fs::File>, u64)> {
    let file = voltrace_core::input::open_regular_file(path).ok()?;
    let len = file.metadata().ok()?.len();
    Some((std::io::BufReader::new(file), len))
}

/// A `.vol` file of three float32 channels (Mitsuba's layout: the channels of a voxel
/// together, `data[((z * ny + y) * nx + x) * 3 + c]`); `None` for one channel, or a
/// file whose header [`vol::read`] will find fault with; other channel counts are
/// errors.
fn vol_rgb(path: &Path) -> Result<Option<RgbFile>, GridError> {
    let bad = |message: String| GridError::Format {
        path: path.to_owned(),
        message,
    };
    let Some((mut r, file_len)) = open_with_length(path) else {
        return Ok(None);
    };
    let mut head = [0u8; 48];
    if r.read_exact(&mut head).is_err() || &head[..4] != b"VOL\x03" {
        return Ok(None);
    }
    let int = |i: usize| i32::from_le_bytes(head[i..i + 4].try_into().unwrap());
    let float = |i: usize| f32::from_le_bytes(head[i..i + 4].try_into().unwrap());
    let (encoding, channels) = (int(4), int(20));
    if encoding != 1 || channels == 1 {
        return Ok(None);
    }
    if channels != 3 {
        return Err(bad(format!(
            "{channels} channels: an albedo grid has 1 (grey) or 3 (RGB)"
        )));
    }
    let res = [int(8), int(12), int(16)];
    if res.iter().any(|&n| n <= 0) {
        return Err(bad(format!("resolution {res:?} must be positive")));
    }
    let dims = res.map(|n| n as usize);
    let n = rgb_voxels(dims).map_err(|e| bad(e.to_string()))?;
    let expected = 48 + 12 * n as u64;
    if file_len != expected {
        return Err(bad(format!(
            "{}: resolution {dims:?} of 3 channels needs {expected} bytes, the file has {file_len}",
            if file_len < expected {
                "truncated"
            } else {
                "wrong size"
            }
        )));
    }
    let channels = read_interleaved(&mut r, n, 4, |c| {
        f32::from_le_bytes([c[0], c[1], c[2], c[3]])
    })
    .map_err(|source| GridError::Io {
        path: path.to_owned(),
        source,
    })?;
    let bounds = Bounds3::new(
        Vec3::new(float(24), float(28), float(32)),
        Vec3::new(float(36), float(40), float(44)),
    );
    Ok(Some(RgbFile {
        dims,
        channels,
        bounds: Some(bounds),
    }))
}

/// An `.npy` array of shape `(nz, ny, nx, 3)`, float32 or float64 in C order (the
/// channels of a voxel together); `None` for a 3D array, or a file whose header
/// [`npy::read`] will find fault with; other shapes are errors.
fn npy_rgb(path: &Path) -> Result<Option<RgbFile>, GridError> {
    let bad = |message: String| GridError::Format {
        path: path.to_owned(),
        message,
    };
    let Some((mut r, file_len)) = open_with_length(path) else {
        return Ok(None);
    };
    let mut pre = [0u8; 8];
    if r.read_exact(&mut pre).is_err() || &pre[..6] != b"\x93NUMPY" {
        return Ok(None);
    }
    let header_len = match pre[6] {
        1 => {
            let mut b = [0u8; 2];
            r.read_exact(&mut b)
                .ok()
                .map(|_| u16::from_le_bytes(b) as u64)
        }
        2 | 3 => {
            let mut b = [0u8; 4];
            r.read_exact(&mut b)
                .ok()
                .map(|_| u32::from_le_bytes(b) as u64)
        }
        _ => None,
    };
    let Some(header_len) = header_len.filter(|&n| n <= 1 << 20) else {
        return Ok(None);
    };
    let data_start = 8 + if pre[6] == 1 { 2 } else { 4 } + header_len;
    let mut header = vec![0u8; header_len as usize];
    if r.read_exact(&mut header).is_err() {
        return Ok(None);
    }
    let header = String::from_utf8_lossy(&header);
    let Some(shape) = npy::dict_value(&header, "shape").and_then(|s| {
        s.trim()
            .trim_start_matches('(')
            .split(')')
            .next()?
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(|s| s.parse::<usize>().ok())
            .collect::<Option<Vec<_>>>()
    }) else {
        return Ok(None);
    };
    if shape.len() == 3 {
        return Ok(None);
    }
    if shape.len() != 4 || shape[3] != 3 {
        return Err(bad(format!(
            "array has shape {shape:?}: an albedo grid is (nz, ny, nx), or (nz, ny, nx, 3) for RGB"
        )));
    }
    let descr = npy::dict_value(&header, "descr").unwrap_or("");
    let descr = descr.trim().trim_matches(|c| c == '\'' || c == '"');
    let decode: fn(&[u8]) -> f32 = match descr {
        "<f4" => |c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]),
        ">f4" => |c| f32::from_be_bytes([c[0], c[1], c[2], c[3]]),
        "<f8" => |c| f64::from_le_bytes(c.try_into().unwrap()) as f32,
        ">f8" => |c| f64::from_be_bytes(c.try_into().unwrap()) as f32,
        _ => {
            return Err(bad(format!(
                "dtype '{descr}': an RGB albedo array must be float32 or float64 \
                 (convert with array.astype(numpy.float32))"
            )))
        }
    };
    let item = if descr.ends_with('4') { 4 } else { 8 };
    if npy::dict_value(&header, "fortran_order").map(str::trim) != Some("False") {
        return Err(bad(
            "an RGB albedo array must be in C order, the channels of a voxel together \
             (convert with numpy.ascontiguousarray(array))"
                .into(),
        ));
    }
    let dims = [shape[2], shape[1], shape[0]];
    let n = rgb_voxels(dims).map_err(|e| bad(e.to_string()))?;
    let expected = data_start + 3 * n as u64 * item as u64;
    if file_len != expected {
        return Err(bad(format!(
            "{}: shape {shape:?} needs {} bytes of data, the file holds {}",
            if file_len < expected {
                "truncated"
            } else {
                "wrong size"
            },
            expected - data_start,
            file_len.saturating_sub(data_start)
        )));
    }
    let channels = read_interleaved(&mut r, n, item, decode).map_err(|source| GridError::Io {
        path: path.to_owned(),
        source,
    })?;
    Ok(Some(RgbFile {
        dims,
        channels,
        bounds: None,
    }))
}

/// The voxels of three channels of `dims`, checked against the voxel limit and, for
/// all three, the memory budget.
fn rgb_voxels(dims: [usize; 3]) -> Result<usize, GridError> {
    let n = check_dims(dims)?;
    voltrace_core::limits::check_memory(
        || format!("an RGB albedo grid of {dims:?} voxels"),
        voltrace_core::limits::bytes_of(n as u64, 12),
    )?;
    Ok(n)
}

/// `n` voxels of three interleaved values of `item` bytes each from `r`, decoded
/// with `decode`, as three channels.
fn read_interleaved(
    r: &mut impl Read,
    n: usize,
    item: usize,
    decode: impl Fn(&[u8]) -> f32,
) -> std::io::Result<[Vec<f32>; 3]> {
    let zeros = || try_zeroed(n).map_err(std::io::Error::other);
    let mut out = [zeros()?, zeros()?, zeros()?];
    let voxel = 3 * item;
    let mut buf = vec![0u8; (1 << 16) / voxel * voxel];
    let mut filled = 0usize;
    while filled < n {
        let count = ((n - filled) * voxel).min(buf.len());
        r.read_exact(&mut buf[..count])?;
        for (k, v) in buf[..count].chunks_exact(voxel).enumerate() {
            for (c, channel) in out.iter_mut().enumerate() {
                channel[filled + k] = decode(&v[c * item..(c + 1) * item]);
            }
        }
        filled += count / voxel;
    }
    Ok(out)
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

    /// A float32 `.vol` of `channels` values per voxel over the unit cube, the value of
    /// channel `c` at voxel `(x, y, z)` `f(x, y, z, c)`, channel fastest.
    fn write_vol(
        path: &Path,
        dims: [usize; 3],
        channels: usize,
        f: impl Fn(usize, usize, usize, usize) -> f32,
    ) {
        let mut bytes = b"VOL\x03".to_vec();
        for v in [1, dims[0], dims[1], dims[2], channels] {
            bytes.extend((v as i32).to_le_bytes());
        }
        for v in [0.0f32, 0.0, 0.0, 1.0, 1.0, 1.0] {
            bytes.extend(v.to_le_bytes());
        }
        for z in 0..dims[2] {
            for y in 0..dims[1] {
                for x in 0..dims[0] {
                    for c in 0..channels {
                        bytes.extend(f(x, y, z, c).to_le_bytes());
                    }
                }
            }
        }
        std::fs::write(path, bytes).unwrap();
    }

    /// An `.npy` of `shape` and dtype `descr` holding `bytes`.
    fn write_npy(path: &Path, descr: &str, shape: &[usize], bytes: &[u8]) {
        let dims: Vec<String> = shape.iter().map(|n| n.to_string()).collect();
        let mut header = format!(
            "{{'descr': '{descr}', 'fortran_order': False, 'shape': ({}), }}",
            dims.join(", ")
        );
        while (10 + header.len() + 1) % 64 != 0 {
            header.push(' ');
        }
        header.push('\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend((header.len() as u16).to_le_bytes());
        out.extend(header.as_bytes());
        out.extend(bytes);
        std::fs::write(path, out).unwrap();
    }

    /// The albedo grid of `albedo_grid = {table}` beside a constant density over the
    /// unit cube, files read from `base`.
    fn albedo_in(table: &str, base: &Path) -> Result<AlbedoGrid, String> {
        let text = format!(
            "{MINIMAL}[[medium]]\ndensity = {{ type = \"constant\" }}\nalbedo_grid = {table}\n"
        );
        let desc = desc_of(&text);
        let m = &desc.media[0];
        let unit = BoundsDesc {
            min: [0.0; 3],
            max: [1.0; 3],
        };
        albedo_density(
            m.albedo_grid.as_ref().unwrap(),
            Fill::Side(&unit, None),
            &source(&text),
            "medium[0].albedo_grid",
            "medium[0].bounds",
            base,
        )
        .map_err(|e| e.to_string())
    }

    /// Channel `c` of voxel `(x, y, z)` of the test files: each channel its own
    /// pattern, so that a channel or an axis out of place is seen.
    fn rgb_value(x: usize, y: usize, z: usize, c: usize) -> f32 {
        [0.1, 0.4, 0.7][c] + 0.01 * (x + 3 * y + 7 * z) as f32 * [1.0, -1.0, 0.5][c]
    }

    #[test]
    fn a_three_channel_vol_is_an_rgb_albedo_grid_channel_fastest() {
        let dir = tempfile::tempdir().unwrap();
        let dims = [4, 3, 2];
        write_vol(&dir.path().join("a.vol"), dims, 3, rgb_value);
        let g = albedo_in("{ type = \"vol\", file = \"a.vol\" }", dir.path()).unwrap();
        assert_eq!((g.channels(), g.dims(), g.layout()), (3, dims, "dense"));
        for (x, y, z, c) in
            (0..24).flat_map(|i| (0..3).map(move |c| (i % 4, (i / 4) % 3, i / 12, c)))
        {
            assert_eq!(
                g.channel(c).value(x, y, z),
                rgb_value(x, y, z, c),
                "({x}, {y}, {z}) channel {c}"
            );
        }
        // Over the density's box, whatever the file's; bricks for the asking
        assert_eq!(g.bounds(), Bounds3::new(Vec3::ZERO, Vec3::ONE));
        let g = albedo_in(
            "{ type = \"vol\", file = \"a.vol\", layout = \"sparse\" }",
            dir.path(),
        )
        .unwrap();
        assert_eq!((g.channels(), g.layout()), (3, "sparse"));
        assert_eq!(g.channel(2).value(3, 2, 1), rgb_value(3, 2, 1, 2));
        // One channel: a grey grid, as before
        write_vol(&dir.path().join("g.vol"), dims, 1, |x, _, _, _| {
            0.1 * x as f32
        });
        let g = albedo_in("{ type = \"vol\", file = \"g.vol\" }", dir.path()).unwrap();
        assert_eq!((g.channels(), g.channel(0).value(3, 0, 0)), (1, 0.3));
    }

    #[test]
    fn an_npy_of_shape_nz_ny_nx_3_is_an_rgb_albedo_grid() {
        let dir = tempfile::tempdir().unwrap();
        // numpy shape (nz, ny, nx, 3) = (2, 3, 4, 3), C order: the channel fastest
        let (mut f4, mut f8) = (Vec::new(), Vec::new());
        for z in 0..2 {
            for y in 0..3 {
                for x in 0..4 {
                    for c in 0..3 {
                        f4.extend(rgb_value(x, y, z, c).to_le_bytes());
                        f8.extend((rgb_value(x, y, z, c) as f64).to_be_bytes());
                    }
                }
            }
        }
        write_npy(&dir.path().join("a.npy"), "<f4", &[2, 3, 4, 3], &f4);
        write_npy(&dir.path().join("b.npy"), ">f8", &[2, 3, 4, 3], &f8);
        for file in ["a.npy", "b.npy"] {
            let g = albedo_in(
                &format!("{{ type = \"npy\", file = \"{file}\" }}"),
                dir.path(),
            )
            .unwrap();
            assert_eq!((g.channels(), g.dims()), (3, [4, 3, 2]), "{file}");
            for (x, y, z, c) in [
                (0, 0, 0, 0),
                (3, 0, 0, 1),
                (1, 2, 0, 2),
                (2, 1, 1, 0),
                (3, 2, 1, 2),
            ] {
                assert_eq!(
                    g.channel(c).value(x, y, z),
                    rgb_value(x, y, z, c),
                    "{file}: ({x}, {y}, {z}) channel {c}"
                );
            }
        }
        // A 3D array: grey
        npy::write(&dir.path().join("g.npy"), [2, 2, 1], &[0.1, 0.2, 0.3, 0.4]).unwrap();
        let g = albedo_in("{ type = \"npy\", file = \"g.npy\" }", dir.path()).unwrap();
        assert_eq!(g.channels(), 1);
    }

    #[test]
    fn wrong_channel_counts_name_the_key_and_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        write_vol(&d.join("two.vol"), [2, 2, 2], 2, |_, _, _, _| 0.5);
        write_vol(&d.join("rgb.vol"), [2, 2, 2], 3, |_, _, _, _| 0.5);
        let bytes = std::fs::read(d.join("rgb.vol")).unwrap();
        std::fs::write(d.join("short.vol"), &bytes[..bytes.len() - 4]).unwrap();
        write_vol(&d.join("negative.vol"), [2, 2, 2], 3, |x, _, _, c| {
            if c == 1 && x == 1 {
                -1.0
            } else {
                0.5
            }
        });
        write_npy(&d.join("two.npy"), "<f4", &[2, 2, 2, 2], &[0u8; 64]);
        write_npy(&d.join("ints.npy"), "<i4", &[2, 2, 2, 3], &[0u8; 96]);
        let at = |file: &str| {
            format!(
                "s.toml:6: medium[0].albedo_grid.file: {}: ",
                d.join(file).display()
            )
        };
        for (table, want) in [
            ("{ type = \"vol\", file = \"two.vol\" }", format!("{}2 channels: an albedo grid has 1 (grey) or 3 (RGB)", at("two.vol"))),
            ("{ type = \"vol\", file = \"short.vol\" }", format!("{}truncated: resolution [2, 2, 2] of 3 channels needs 144 bytes, the file has 140", at("short.vol"))),
            ("{ type = \"vol\", file = \"negative.vol\" }", format!("{}the green channel: density at voxel (x=1, y=0, z=0) is -1", at("negative.vol"))),
            ("{ type = \"npy\", file = \"two.npy\" }", format!("{}array has shape [2, 2, 2, 2]: an albedo grid is (nz, ny, nx), or (nz, ny, nx, 3) for RGB", at("two.npy"))),
            ("{ type = \"npy\", file = \"ints.npy\" }", format!("{}dtype '<i4': an RGB albedo array must be float32 or float64", at("ints.npy"))),
        ] {
            let e = albedo_in(table, d).unwrap_err();
            assert!(e.starts_with(&want), "{table}:\n{e}\nshould start with\n{want}");
        }
        // A missing file: the reader's own error, as for any grid
        let e = albedo_in("{ type = \"vol\", file = \"none.vol\" }", d).unwrap_err();
        assert!(
            e.starts_with("s.toml:6: medium[0].albedo_grid.file: ") && e.contains("none.vol"),
            "{e}"
        );
        // Three channels are an albedo grid's only: a density of them is an error
        let e = density_in("density = { type = \"vol\", file = \"rgb.vol\" }", d)
            .err()
            .unwrap();
        assert!(
            e.starts_with("s.toml:5: medium[0].density.file: ")
                && e.contains("rgb.vol: 3 channels: a density grid needs exactly 1"),
            "{e}"
        );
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
