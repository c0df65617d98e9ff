//! # voltrace (Python)
//!
//! The native half of the `voltrace` Python package (PyO3 + numpy); the Python half,
//! `python/voltrace/__init__.py`, documents the API. Scenes come from a file, from
//! TOML text, or from a dict that mirrors the TOML (converted to TOML text here and
//! built by `voltrace_scene::load_str`, so every check and every error message is
//! the scene file's own). Densities may be numpy arrays: each becomes a placeholder
//! table while the scene is built (so the medium's checks see its box and its
//! maximum), and then the medium's grid: the array's values are copied once into the
//! grid, which owns its memory (read in place when the array is C-ordered float32, else
//! converted by `numpy.ascontiguousarray` first). Images come back as float32 arrays of
//! shape `(height, width, 4)` that own the renderer's buffer (no copy).

use numpy::{IntoPyArray, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::path::{Path, PathBuf};
use voltrace_core::grid::SparseGrid;
use voltrace_core::{DenseGrid, DensityGrid};
use voltrace_media::Medium;
use voltrace_scene::edit::EditableScene;
use voltrace_scene::job::{Overrides, RenderJob, RenderOverrides, Tile};

/// The name errors give a scene built from a dict.
const DICT_FILE: &str = "<dict>";

/// Keys of a `[[medium]]` table that take a density (and so a numpy array).
const GRID_KEYS: [&str; 4] = [
    "density",
    "albedo_grid",
    "emission_grid",
    "temperature_grid",
];

/// A built scene: media, lights, camera, render settings and integrator. `set`
/// changes some of its parameters in place for the next render.
#[pyclass(module = "voltrace")]
struct Scene {
    /// The built scene and the animation frame it was loaded for (camera keyframes and
    /// `{frame}` applied, the seed keyed by the frame), as `voltrace render --frames N`.
    job: RenderJob,
    /// The scene's text with what `set` changed, from which `set` builds it again
    /// (`None` for a Mitsuba scene, whose parameters `load_mitsuba` takes).
    source: Option<EditableScene>,
    /// Whether numpy arrays stand for some of its grids (a dict's): its media cannot be
    /// built again from the text.
    arrays: bool,
    /// Pass 1 of the last render (light grids, P1's solution): reused while the
    /// integrator, light grid settings and step stay, until `set` changes a medium or a
    /// light.
    prepared: std::sync::Mutex<Option<std::sync::Arc<voltrace_render::Prepared>>>,
}

impl Scene {
    fn new(source: Option<EditableScene>, job: RenderJob, arrays: bool) -> Self {
        Scene {
            job,
            source,
            arrays,
            prepared: std::sync::Mutex::new(None),
        }
    }

    /// Forgets the prepared pass 1 (a medium or a light changed).
    fn lights_changed(&self) {
        *self.prepared.lock().unwrap_or_else(|e| e.into_inner()) = None;
    }

    /// `medium[index].kappa` (finite, >= 0) or `.albedo` (one number or three, in
    /// [0, 1]) of a grid medium, checked, set in the text and in the built scene.
    fn set_in_place(
        &mut self,
        key: &str,
        index: usize,
        field: &str,
        value: &Bound<'_, PyAny>,
        toml: toml_edit::Value,
    ) -> PyResult<()> {
        let bad = |what: &str| PyValueError::new_err(format!("{key}: {value}: {what}"));
        let (kappa, albedo) = if field == "kappa" {
            let k: f32 = value.extract().map_err(|_| bad("must be a number"))?;
            if !(k.is_finite() && k >= 0.0) {
                return Err(bad("must be finite and >= 0"));
            }
            (Some(k), None)
        } else {
            let a = match value.extract::<f32>() {
                Ok(x) => [x; 3],
                Err(_) => value
                    .extract::<[f32; 3]>()
                    .map_err(|_| bad("must be a number or a list of three numbers"))?,
            };
            if !a.iter().all(|x| (0.0..=1.0).contains(x)) {
                return Err(bad("must lie in [0, 1]"));
            }
            (None, Some(a))
        };
        self.grid_medium(key, index)?;
        self.source
            .as_mut()
            .ok_or_else(|| no_text(key))?
            .record(key, toml)
            .map_err(value_error)?;
        let m = self.grid_medium(key, index)?;
        if let Some(k) = kappa {
            m.kappa = k;
        }
        if let Some(a) = albedo {
            m.albedo = a.into();
        }
        Ok(())
    }

    /// The medium `medium[index]` of a `set` key, as a grid medium.
    fn grid_medium(
        &mut self,
        key: &str,
        index: usize,
    ) -> PyResult<&mut voltrace_media::GridMedium> {
        let n = self.job.loaded.scene.media.len();
        match self.job.loaded.scene.media.get_mut(index) {
            Some(Medium::Grid(m)) => Ok(m),
            Some(_) => Err(PyValueError::new_err(format!(
                "{key}: medium[{index}] is not a grid medium; change it in the dict or file and load it again"
            ))),
            None => Err(PyValueError::new_err(format!(
                "{key}: the scene has {n} media (medium[0] to medium[{}])",
                n.saturating_sub(1)
            ))),
        }
    }
}

#[pymethods]
impl Scene {
    /// Image width in pixels (`render.width`).
    #[getter]
    fn width(&self) -> usize {
        self.job.loaded.settings.width
    }

    /// Image height in pixels (`render.height`).
    #[getter]
    fn height(&self) -> usize {
        self.job.loaded.settings.height
    }

    /// Samples per pixel (`render.spp`).
    #[getter]
    fn spp(&self) -> usize {
        self.job.loaded.settings.spp
    }

    /// The scene's integrator: `"single_scatter"`, `"path"` or `"p1"`.
    #[getter]
    fn integrator(&self) -> &'static str {
        self.job.loaded.integrator.name()
    }

    /// `output.exposure`, as the PNG writer uses it: stops (a float), or the text
    /// `"auto"` / `"auto+STOPS"` for an automatic exposure.
    #[getter]
    fn exposure(&self, py: Python<'_>) -> PyResult<PyObject> {
        let e = self.job.loaded.output.exposure;
        Ok(if e.auto {
            e.to_string().into_pyobject(py)?.into_any().unbind()
        } else {
            e.stops.into_pyobject(py)?.into_any().unbind()
        })
    }

    /// `output.tonemap`: `"agx"`, `"agx_punchy"`, `"filmic"` or `"linear"`.
    #[getter]
    fn tonemap(&self) -> &'static str {
        self.job.loaded.output.tonemap.name()
    }

    /// `output.dither`: 8-bit PNGs dithered.
    #[getter]
    fn dither(&self) -> bool {
        self.job.loaded.output.dither
    }

    /// `output.alpha`: PNGs with an alpha channel.
    #[getter]
    fn alpha(&self) -> bool {
        self.job.loaded.output.alpha
    }

    /// `output.png_bits`: 8 or 16 bits a PNG channel.
    #[getter]
    fn png_bits(&self) -> u32 {
        match self.job.loaded.output.png_depth {
            voltrace_image::BitDepth::Eight => 8,
            voltrace_image::BitDepth::Sixteen => 16,
        }
    }

    /// `output.exr_half`: colour channels written as 16-bit floats.
    #[getter]
    fn exr_half(&self) -> bool {
        self.job.loaded.output.exr_half
    }

    /// `output.exr_compression`: `"zip"`, `"piz"`, `"rle"` or `"none"`.
    #[getter]
    fn exr_compression(&self) -> &'static str {
        self.job.loaded.output.exr_compression.name()
    }

    /// The animation frame the scene was loaded for, or `None`.
    #[getter]
    fn frame(&self) -> Option<usize> {
        self.job.frame
    }

    /// The first and last keyframe of the camera animation, or `None` for a still
    /// camera.
    #[getter]
    fn keyframes(&self) -> Option<(f32, f32)> {
        self.job.loaded.camera_path.as_ref().map(|p| p.frames())
    }

    /// Each medium's density layout (`"dense"` or `"sparse"`; `None` for analytic
    /// media).
    #[getter]
    fn layouts(&self) -> Vec<Option<&'static str>> {
        self.job
            .loaded
            .scene
            .media
            .iter()
            .map(|m| m.as_grid().map(|g| g.density.layout()))
            .collect()
    }

    /// Sets one key of the scene, as the file or dict writes it (`"camera.position"`,
    /// `"light[0].elevation"`, `"render.spp"`, `"medium[0].density.octaves"`), for the
    /// renders that follow; the value is checked as loading checks it, and a rejected
    /// one changes nothing. Any key may change. What is built again depends on the key:
    /// - `camera.*`, `render.*`, `output.*`: the camera and settings; pass 1 (the light
    ///   grids, P1's solution) is kept unless the integrator, `render.step` or the
    ///   light grid settings changed;
    /// - `light[i].*`, `surface[i].*`, `background.*`: lights and surfaces, pass 1 again;
    /// - a grid medium's `medium[i].kappa` and `medium[i].albedo`: changed in place
    ///   (no density read again), pass 1 again;
    /// - any other `medium[i].*`: the medium is built again (its file read again). A
    ///   dict whose media hold numpy arrays takes only the two in-place keys.
    ///
    /// `to_toml()` gives the scene's text with the values set.
    fn set(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let arrays = self.arrays;
        let error = |e: voltrace_scene::job::JobError| {
            if arrays {
                dict_error(e)
            } else {
                value_error(e)
            }
        };
        let toml = to_toml(value, key)?
            .ok_or_else(|| PyValueError::new_err(format!("{key}: None: give a value")))?;
        let toml = edit_value(&toml);
        // A grid medium's kappa and albedo change in place: no density read again
        if let Some((index, field)) = medium_key(key) {
            if matches!(field, "kappa" | "albedo") {
                if let Some(Medium::Grid(_)) = self.job.loaded.scene.media.get(index) {
                    self.set_in_place(key, index, field, value, toml)?;
                    self.lights_changed();
                    return Ok(());
                }
            }
            if self.arrays {
                self.grid_medium(key, index)?;
                return Err(PyValueError::new_err(format!(
                    "{DICT_FILE}: {key}: a scene whose media hold numpy arrays changes only \
                     medium[i].kappa and medium[i].albedo in place; change the dict and \
                     load it again"
                )));
            }
        }
        let source = self.source.as_mut().ok_or_else(|| no_text(key))?;
        let change = source.set(&mut self.job, key, toml).map_err(error)?;
        if change != voltrace_scene::edit::Change::View {
            self.lights_changed();
        }
        Ok(())
    }

    /// The scene's TOML text with the values `set` changed: the file's comments and
    /// layout kept; `voltrace render` of it gives this scene's image.
    fn to_toml(&self) -> PyResult<String> {
        Ok(self.source.as_ref().ok_or_else(|| no_text("to_toml"))?.text())
    }

    /// The scene rendered with its own settings, tone-mapped as its PNG: Jupyter shows
    /// a `Scene` inline with this.
    fn _repr_png_(&self, py: Python<'_>) -> PyResult<PyObject> {
        let film = render_film(py, self, &RenderOverrides::default(), None, None)?;
        let options = self.job.loaded.output.display_options();
        let scene = &self.job.loaded.scene;
        let rgb: Vec<[f32; 3]> = film
            .rgb
            .iter()
            .zip(&film.alpha)
            .map(|(c, a)| match options.alpha {
                true => scene.without_backdrop(*c, *a).to_array(),
                false => c.to_array(),
            })
            .collect();
        let png = voltrace_image::encode_display(
            film.width,
            film.height,
            &rgb,
            Some(&film.alpha),
            &options,
        )
        .and_then(|image| voltrace_image::encode_png(&image))
        .map_err(image_error)?;
        Ok(pyo3::types::PyBytes::new(py, &png).into_any().unbind())
    }

    fn __repr__(&self) -> String {
        format!(
            "Scene({} x {}, {} spp, integrator {:?}, {} media, {} lights{})",
            self.job.loaded.settings.width,
            self.job.loaded.settings.height,
            self.job.loaded.settings.spp,
            self.job.loaded.integrator.name(),
            self.job.loaded.scene.media.len(),
            self.job.loaded.scene.lights.len(),
            self.job
                .frame
                .map_or(String::new(), |f| format!(", frame {f}"))
        )
    }
}

/// The error of `set` and `to_toml` on a Mitsuba scene, which has no TOML text.
fn no_text(what: &str) -> PyErr {
    PyValueError::new_err(format!(
        "{what}: a Mitsuba scene has no TOML text to change; give its parameters to \
         load_mitsuba (its <default> names)"
    ))
}

/// `medium[i].field` as (i, field).
fn medium_key(key: &str) -> Option<(usize, &str)> {
    let (i, field) = key.strip_prefix("medium[")?.split_once("].")?;
    Some((i.parse().ok()?, field))
}

/// A TOML value as `toml_edit` writes it (tables inline).
fn edit_value(v: &toml::Value) -> toml_edit::Value {
    match v {
        toml::Value::String(s) => s.as_str().into(),
        toml::Value::Integer(i) => (*i).into(),
        toml::Value::Float(f) => (*f).into(),
        toml::Value::Boolean(b) => (*b).into(),
        toml::Value::Datetime(d) => d.to_string().as_str().into(),
        toml::Value::Array(a) => a
            .iter()
            .map(edit_value)
            .collect::<toml_edit::Array>()
            .into(),
        toml::Value::Table(t) => t
            .iter()
            .map(|(k, v)| (k.as_str(), edit_value(v)))
            .collect::<toml_edit::InlineTable>()
            .into(),
    }
}

/// An RGB pixel from the first three of `p`.
fn glam_rgb(p: &[f32]) -> voltrace_core::Rgb {
    voltrace_core::Rgb::new(p[0], p[1], p[2])
}

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A scene error of a dict, in the dict's words: dicts and lists, not TOML's tables
/// and arrays.
fn dict_error(e: impl std::fmt::Display) -> PyErr {
    let text = e
        .to_string()
        .replace("a table with a `type` key", "a dict with a \"type\" key")
        .replace("expected a table", "expected a dict")
        .replace("invalid type: table", "invalid type: dict")
        .replace("expected an array", "expected a list")
        .replace("invalid type: array", "invalid type: list");
    PyValueError::new_err(text)
}

/// Loads a scene file; relative paths inside it are taken from its folder. With
/// `frame`, frame `frame` of its animation (`{frame}` substituted in the text, the
/// camera keyframes, the frame's seed), as `voltrace render --frames N`; the other
/// keywords are the command line's overrides, applied before the scene is built.
#[pyfunction]
#[pyo3(signature = (path, frame=None, width=None, height=None, spp=None, seed=None, step=None, integrator=None, max_depth=None))]
#[allow(clippy::too_many_arguments)]
fn load_file(
    py: Python<'_>,
    path: PathBuf,
    frame: Option<usize>,
    width: Option<usize>,
    height: Option<usize>,
    spp: Option<usize>,
    seed: Option<u64>,
    step: Option<f32>,
    integrator: Option<String>,
    max_depth: Option<i64>,
) -> PyResult<Scene> {
    let o = Overrides {
        width,
        height,
        spp,
        seed,
        step,
        integrator,
        max_depth,
        preview: false,
    };
    let (source, job) = py
        .allow_threads(|| EditableScene::load(&path, frame, o))
        .map_err(value_error)?;
    Ok(Scene::new(Some(source), job, false))
}

/// Loads a Mitsuba 3 XML scene (docs/MITSUBA.md); each keyword argument sets one of its
/// parameters, as `voltrace render scene.xml -D name=value` (`spp=64` overrides
/// `<default name="spp">`; booleans are written `true` / `false`).
#[pyfunction]
#[pyo3(signature = (path, **params))]
fn load_mitsuba(
    py: Python<'_>,
    path: PathBuf,
    params: Option<&Bound<'_, PyDict>>,
) -> PyResult<Scene> {
    let mut defines = Vec::new();
    for (k, v) in params.into_iter().flat_map(|d| d.iter()) {
        let value = match v.extract::<bool>() {
            Ok(b) if v.is_instance_of::<pyo3::types::PyBool>() => b.to_string(),
            _ => v.str()?.to_string(),
        };
        defines.push((k.extract::<String>()?, value));
    }
    let loaded = py
        .allow_threads(|| voltrace_mitsuba::load_with(&path, &defines, |_| {}))
        .map_err(value_error)?;
    let job = RenderJob::at_frame(loaded, None, &path).map_err(value_error)?;
    Ok(Scene::new(None, job, false))
}

/// Builds a scene from TOML text; `name` names it in errors, relative paths are taken
/// from `base`; `frame` as for `load_file`.
#[pyfunction]
#[pyo3(signature = (text, base = PathBuf::from("."), name = "<string>".to_owned(), frame = None))]
fn load_toml(text: &str, base: PathBuf, name: String, frame: Option<usize>) -> PyResult<Scene> {
    let (source, job) =
        EditableScene::from_text(text, Path::new(&name), &base, frame, Overrides::default())
            .map_err(value_error)?;
    Ok(Scene::new(Some(source), job, false))
}

/// A numpy density waiting for its medium.
struct ArraySlot<'py> {
    medium: usize,
    key: &'static str,
    dims: [usize; 3],
    values: SlotValues<'py>,
}

/// What a slot's grid is made from.
enum SlotValues<'py> {
    /// A dense grid's voxels, converted to f32 (x fastest).
    Dense(Vec<f32>),
    /// The array itself, read in place into the bricks of a sparse grid.
    Sparse(Bound<'py, PyAny>),
}

/// Calls `f` with the voxels of the numpy array `a` (shape `(nz, ny, nx)`, any memory
/// order) as f32 by `(x, y, z)`, read in place for numpy's integer, float32/64 and
/// bool dtypes; others (float16, ...) are converted to float32 by numpy first.
fn with_voxels<R>(
    a: &Bound<'_, PyAny>,
    f: impl FnOnce(&(dyn Fn(usize, usize, usize) -> f32 + Sync)) -> R,
) -> PyResult<R> {
    macro_rules! in_place {
        ($($t:ty),*) => {$(
            if let Ok(r) = a.extract::<numpy::PyReadonlyArray3<'_, $t>>() {
                let v = r.as_array();
                return Ok(f(&|x, y, z| v[[z, y, x]] as f32));
            }
        )*};
    }
    in_place!(f32, f64, u8, u16, u32, u64, i8, i16, i32, i64);
    if let Ok(r) = a.extract::<numpy::PyReadonlyArray3<'_, bool>>() {
        let v = r.as_array();
        return Ok(f(&|x, y, z| u8::from(v[[z, y, x]]) as f32));
    }
    let np = a.py().import("numpy")?;
    let c = np.call_method1("asarray", (a, np.getattr("float32")?))?;
    let r: numpy::PyReadonlyArray3<'_, f32> = c.extract()?;
    let v = r.as_array();
    Ok(f(&|x, y, z| v[[z, y, x]]))
}

/// A Python value as TOML (`None` is `Ok(None)`: the key is left out).
fn to_toml(v: &Bound<'_, PyAny>, at: &str) -> PyResult<Option<toml::Value>> {
    if v.is_none() {
        return Ok(None);
    }
    if v.is_instance_of::<PyBool>() {
        return Ok(Some(toml::Value::Boolean(v.extract()?)));
    }
    if v.is_instance_of::<PyInt>() {
        let i: i64 = v
            .extract()
            .map_err(|_| PyValueError::new_err(format!("{at}: {v} does not fit in 64 bits")))?;
        return Ok(Some(toml::Value::Integer(i)));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(Some(toml::Value::Float(v.extract()?)));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(Some(toml::Value::String(v.extract()?)));
    }
    if let Ok(d) = v.downcast::<PyDict>() {
        let mut entries = Vec::with_capacity(d.len());
        for (k, item) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| PyValueError::new_err(format!("{at}: keys must be strings")))?;
            entries.push((k, item));
        }
        // The tag first, then the dict's order: a typed table is read in place when its
        // `type` leads, so its errors name their own key and line.
        entries.sort_by_key(|(k, _)| k != "type");
        let mut t = toml::Table::new();
        for (k, item) in entries {
            if let Some(x) = to_toml(&item, &format!("{at}.{k}"))? {
                t.insert(k, x);
            }
        }
        return Ok(Some(toml::Value::Table(t)));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut a = Vec::new();
        for (i, item) in v.try_iter()?.enumerate() {
            match to_toml(&item?, &format!("{at}[{i}]"))? {
                Some(x) => a.push(x),
                None => return Err(PyValueError::new_err(format!("{at}[{i}]: None in a list"))),
            }
        }
        return Ok(Some(toml::Value::Array(a)));
    }
    if v.hasattr("shape")? && v.hasattr("dtype")? {
        let shape: Vec<usize> = v.getattr("shape")?.extract()?;
        if shape.is_empty() {
            // A numpy scalar
            let x: f64 = v.extract()?;
            return Ok(Some(toml::Value::Float(x)));
        }
        return Err(PyValueError::new_err(format!(
            "{at}: an array is allowed only as a medium's density, albedo_grid, \
             emission_grid or temperature_grid"
        )));
    }
    // Other numbers (numpy scalars and the like)
    if let Ok(x) = v.extract::<f64>() {
        return Ok(Some(toml::Value::Float(x)));
    }
    Err(PyValueError::new_err(format!(
        "{at}: {} is not a TOML value (use dicts, lists, strings, numbers, booleans)",
        v.get_type().name()?
    )))
}

/// A numpy array's values (shape `(nz, ny, nx)`, any dtype and memory order) as an
/// owned f32 grid `[nx, ny, nz]`, x fastest, in one copy.
fn array_grid(v: &Bound<'_, PyAny>, at: &str) -> PyResult<([usize; 3], Vec<f32>)> {
    let dims = array_dims(v, at)?;
    if let Ok(a) = v.extract::<PyReadonlyArrayDyn<'_, f32>>() {
        // C order, x fastest: the grid's own layout, copied whole
        if a.is_c_contiguous() {
            return Ok((dims, a.as_slice().map_err(value_error)?.to_vec()));
        }
    }
    // Other dtypes and orders: converted voxel by voxel into the grid's own buffer
    use rayon::prelude::*;
    let [nx, ny, nz] = dims;
    let mut data = vec![0.0f32; nx * ny * nz];
    with_voxels(v, |voxel| {
        data.par_chunks_mut(nx * ny)
            .enumerate()
            .for_each(|(z, slab)| {
                for y in 0..ny {
                    for x in 0..nx {
                        slab[y * nx + x] = voxel(x, y, z);
                    }
                }
            })
    })?;
    Ok((dims, data))
}

/// The grid dims `[nx, ny, nz]` of a numpy array of shape `(nz, ny, nx)`, checked.
fn array_dims(v: &Bound<'_, PyAny>, at: &str) -> PyResult<[usize; 3]> {
    let shape: Vec<usize> = v.getattr("shape")?.extract()?;
    let [nz, ny, nx] = shape[..] else {
        return Err(PyValueError::new_err(format!(
            "{DICT_FILE}: {at}: an array of shape {shape:?}: a density needs 3 dimensions (nz, ny, nx)"
        )));
    };
    if nx == 0 || ny == 0 || nz == 0 {
        return Err(PyValueError::new_err(format!(
            "{DICT_FILE}: {at}: an array of shape {shape:?} has no voxels"
        )));
    }
    Ok([nx, ny, nz])
}

fn is_array(v: &Bound<'_, PyAny>) -> PyResult<bool> {
    Ok(!v.is_instance_of::<PyDict>() && v.hasattr("shape")? && v.hasattr("dtype")?)
}

/// The TOML of a `[[medium]]` dict, its numpy densities taken out as slots.
fn medium_to_toml<'py>(
    m: &Bound<'py, PyDict>,
    index: usize,
    slots: &mut Vec<ArraySlot<'py>>,
) -> PyResult<toml::Table> {
    let at = format!("medium[{index}]");
    let mut t = match to_toml_without(m, &at, &GRID_KEYS)? {
        toml::Value::Table(t) => t,
        _ => unreachable!("a dict is a table"),
    };
    for key in GRID_KEYS {
        let Some(v) = m.get_item(key)? else { continue };
        // `density = array`, or `density = { type = "array", data = array, layout = ... }`
        let (array, layout) = if is_array(&v)? {
            (Some(v.clone()), None)
        } else if let Ok(d) = v.downcast::<PyDict>() {
            let ty: Option<String> = d.get_item("type")?.map(|t| t.extract()).transpose()?;
            if ty.as_deref() == Some("array") {
                for k in d.keys() {
                    let k: String = k.extract()?;
                    if !matches!(k.as_str(), "type" | "data" | "layout") {
                        return Err(PyValueError::new_err(format!(
                            "{DICT_FILE}: {at}.{key}.{k}: does not apply to density type \"array\" (keys: data, layout)"
                        )));
                    }
                }
                let data = d.get_item("data")?.ok_or_else(|| {
                    PyValueError::new_err(format!(
                        "{DICT_FILE}: {at}.{key}: density type \"array\" needs data (a numpy array)"
                    ))
                })?;
                let layout: Option<String> =
                    d.get_item("layout")?.map(|l| l.extract()).transpose()?;
                (Some(data), layout)
            } else {
                (None, None)
            }
        } else {
            (None, None)
        };
        let Some(array) = array else {
            if let Some(x) = to_toml(&v, &format!("{at}.{key}"))? {
                t.insert(key.to_owned(), x);
            }
            continue;
        };
        let sparse = layout.as_deref() == Some("sparse");
        let (dims, values, max) = if sparse {
            // Bricks straight from the array: no dense copy
            let dims = array_dims(&array, &format!("{at}.{key}"))?;
            let max = with_voxels(&array, |v| {
                let mut max = 0.0f32;
                for z in 0..dims[2] {
                    for y in 0..dims[1] {
                        for x in 0..dims[0] {
                            max = max.max(v(x, y, z));
                        }
                    }
                }
                max
            })?;
            (dims, SlotValues::Sparse(array), max)
        } else {
            let (dims, data) = array_grid(&array, &format!("{at}.{key}"))?;
            let max = data.iter().copied().fold(0.0f32, f32::max);
            (dims, SlotValues::Dense(data), max)
        };
        // A placeholder with the array's maximum, so the medium's checks (an albedo
        // grid above 1, the blackbody table's range) see what the array holds
        let mut p = toml::Table::new();
        p.insert("type".into(), "constant".into());
        p.insert("value".into(), toml::Value::Float(max as f64));
        if let Some(l) = &layout {
            p.insert("layout".into(), toml::Value::String(l.clone()));
        }
        t.insert(key.to_owned(), toml::Value::Table(p));
        if key == "density" && !t.contains_key("bounds") {
            // The box of an .npy density: longest side 1, voxels cubic, at the origin
            let n = dims.iter().copied().max().unwrap_or(1) as f64;
            let mut b = toml::Table::new();
            b.insert("min".into(), toml::Value::Array(vec![0.0.into(); 3]));
            b.insert(
                "max".into(),
                toml::Value::Array(dims.iter().map(|&d| (d as f64 / n).into()).collect()),
            );
            t.insert("bounds".into(), toml::Value::Table(b));
        }
        slots.push(ArraySlot {
            medium: index,
            key,
            dims,
            values,
        });
    }
    Ok(t)
}

/// `to_toml` of a dict, leaving out `skip`.
fn to_toml_without(d: &Bound<'_, PyDict>, at: &str, skip: &[&str]) -> PyResult<toml::Value> {
    let mut t = toml::Table::new();
    for (k, item) in d.iter() {
        let k: String = k
            .extract()
            .map_err(|_| PyValueError::new_err(format!("{at}: keys must be strings")))?;
        if skip.contains(&k.as_str()) {
            continue;
        }
        if let Some(x) = to_toml(&item, &format!("{at}.{k}"))? {
            t.insert(k, x);
        }
    }
    Ok(toml::Value::Table(t))
}

/// The scene dict as TOML text, and its numpy densities.
fn dict_to_toml<'py>(d: &Bound<'py, PyDict>) -> PyResult<(String, Vec<ArraySlot<'py>>)> {
    let mut slots = Vec::new();
    let mut top = match to_toml_without(d, "scene", &["medium"])? {
        toml::Value::Table(t) => t,
        _ => unreachable!("a dict is a table"),
    };
    if let Some(media) = d.get_item("medium")? {
        let mut list = Vec::new();
        for (i, m) in media.try_iter()?.enumerate() {
            let m = m?;
            let m = m.downcast::<PyDict>().map_err(|_| {
                PyValueError::new_err(format!("{DICT_FILE}: medium[{i}]: must be a dict"))
            })?;
            list.push(toml::Value::Table(medium_to_toml(m, i, &mut slots)?));
        }
        top.insert("medium".into(), toml::Value::Array(list));
    }
    let text = toml::to_string(&top).map_err(value_error)?;
    Ok((text, slots))
}

/// Builds a scene from a dict that mirrors the TOML file (`{"render": {...},
/// "camera": {...}, "light": [...], "medium": [...]}`); numpy arrays may stand for
/// densities. Relative paths are taken from `base`.
#[pyfunction]
#[pyo3(signature = (scene, base = PathBuf::from("."), frame = None))]
fn load_dict(scene: &Bound<'_, PyDict>, base: PathBuf, frame: Option<usize>) -> PyResult<Scene> {
    let (text, slots) = dict_to_toml(scene)?;
    let (source, mut job) = EditableScene::from_text(
        &text,
        Path::new(DICT_FILE),
        &base,
        frame,
        Overrides::default(),
    )
    .map_err(dict_error)?;
    let arrays = !slots.is_empty();
    let loaded = &mut job.loaded;
    // The arrays replace their placeholders; densities first (side grids fill their box)
    let mut slots = slots;
    slots.sort_by_key(|s| (s.medium, s.key != "density"));
    for s in slots {
        let at = format!("{DICT_FILE}: medium[{}].{}", s.medium, s.key);
        let Some(Medium::Grid(m)) = loaded.scene.media.get_mut(s.medium) else {
            return Err(PyValueError::new_err(format!(
                "{at}: an array needs a grid medium"
            )));
        };
        let bounds = m.density.bounds();
        let bad = |e: voltrace_core::GridError| PyValueError::new_err(format!("{at}: {e}"));
        let grid: DensityGrid = match s.values {
            SlotValues::Dense(data) => DenseGrid::new(s.dims, data, bounds).map_err(bad)?.into(),
            SlotValues::Sparse(array) => {
                with_voxels(&array, |v| SparseGrid::from_voxels(s.dims, bounds, v))?
                    .map_err(bad)?
                    .into()
            }
        };
        match s.key {
            "density" => m.density = std::sync::Arc::new(grid),
            "albedo_grid" => m.albedo_grid = Some(grid.into()),
            "emission_grid" => m.emission_grid = Some(grid),
            _ => match m.temperature.as_mut() {
                Some(t) => t.grid = grid,
                None => unreachable!("a temperature_grid makes a temperature"),
            },
        }
    }
    Ok(Scene::new(Some(source), job, arrays))
}

/// Renders `scene` with `o` and the `layers` (checked names), without the GIL. A
/// render without layers reuses the scene's pass 1 (light grids, P1's solution) when
/// it was prepared for the same integrator, light grid settings and step, and keeps
/// it for the next.
fn render_film(
    py: Python<'_>,
    scene: &Scene,
    o: &RenderOverrides,
    layers: Option<&[String]>,
    pool: Option<&rayon::ThreadPool>,
) -> PyResult<voltrace_render::Film> {
    let loaded = &scene.job.loaded;
    let (method, settings) = scene.job.settings(o).map_err(value_error)?;
    let error = |e: voltrace_render::RenderError| match e {
        voltrace_render::RenderError::Settings { .. } => value_error(e),
        e => PyRuntimeError::new_err(e.to_string()),
    };
    let layers: Vec<&str> = layers.unwrap_or(&[]).iter().map(String::as_str).collect();
    let work = || -> Result<voltrace_render::Film, voltrace_render::RenderError> {
        if layers.is_empty() {
            // Pass 1 from the cache, or prepared and cached
            let never = std::sync::atomic::AtomicBool::new(false);
            let cached = {
                let c = scene.prepared.lock().unwrap_or_else(|e| e.into_inner());
                c.as_ref()
                    .filter(|p| method.fits(p, &loaded.scene, &settings))
                    .cloned()
            };
            let prepared = match cached {
                Some(p) => p,
                None => {
                    let p =
                        std::sync::Arc::new(method.prepare(&loaded.scene, &settings, &never)?);
                    *scene.prepared.lock().unwrap_or_else(|e| e.into_inner()) = Some(p.clone());
                    p
                }
            };
            let (film, _) =
                method.render_prepared(&prepared, &loaded.scene, &settings, &|_| {}, &never)?;
            return Ok(film);
        }
        let mut film = method.render(&loaded.scene, &settings, &|_| {})?;
        if !layers.is_empty() {
            voltrace_render::add_layers(&mut film, &layers, &method, &loaded.scene, &settings)?;
        }
        Ok(film)
    };
    py.allow_threads(|| match pool {
        Some(p) => p.install(work),
        None => work(),
    })
    .map_err(error)
}

/// Renders `scene` (see `voltrace.render`): RGBA float32 of shape (height, width, 4)
/// (the window's size with `window` or `tile`), and with `layers` also a dict of the
/// layers' channels, shape (height, width).
#[pyfunction]
#[pyo3(signature = (scene, integrator=None, spp=None, width=None, height=None, seed=None, max_depth=None, layers=None, window=None, tile=None, threads=None))]
#[allow(clippy::too_many_arguments)]
fn render<'py>(
    py: Python<'py>,
    scene: &Scene,
    integrator: Option<&str>,
    spp: Option<usize>,
    width: Option<usize>,
    height: Option<usize>,
    seed: Option<u64>,
    max_depth: Option<i64>,
    layers: Option<Vec<String>>,
    window: Option<(usize, usize, usize, usize)>,
    tile: Option<(usize, usize)>,
    threads: Option<usize>,
) -> PyResult<PyObject> {
    let pool = match threads {
        None => None,
        Some(0) => return Err(PyValueError::new_err("threads: 0: must be at least 1")),
        Some(n) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| PyRuntimeError::new_err(format!("threads: {e}")))?,
        ),
    };
    let overrides = RenderOverrides {
        integrator: integrator.map(str::to_owned),
        max_depth,
        spp,
        width,
        height,
        seed,
        window: window.map(|(x0, y0, x1, y1)| [x0, y0, x1, y1]),
        tile: tile.map(|(index, count)| Tile { index, count }),
    };
    if let Some(names) = &layers {
        let known = voltrace_render::LAYER_NAMES;
        if let Some(bad) = names.iter().find(|n| !known.contains(&n.as_str())) {
            return Err(PyValueError::new_err(format!(
                "layers: \"{bad}\": expected some of {}",
                known.join(", ")
            )));
        }
    }
    let film = render_film(py, scene, &overrides, layers.as_deref(), pool.as_ref())?;
    let (w, h) = (film.width, film.height);
    let image = film.to_rgba().into_pyarray(py).reshape([h, w, 4])?;
    let Some(_) = layers else {
        return Ok(image.into_any().unbind());
    };
    let out = PyDict::new(py);
    if let Some(v) = &film.variance {
        for (c, name) in ["variance.R", "variance.G", "variance.B"]
            .iter()
            .enumerate()
        {
            let plane: Vec<f32> = v.iter().map(|p| p[c]).collect();
            out.set_item(*name, plane.into_pyarray(py).reshape([h, w])?)?;
        }
    }
    for (name, values) in film.layers {
        out.set_item(name, values.into_pyarray(py).reshape([h, w])?)?;
    }
    Ok((image, out).into_pyobject(py)?.into_any().unbind())
}

/// An image array's size and values: float32 `(height, width, channels)`, C order
/// (a view where the array already is; else one copy).
fn image_values<'py>(
    v: &Bound<'py, PyAny>,
    channels: usize,
    at: &str,
) -> PyResult<(usize, usize, Vec<f32>)> {
    let np = v.py().import("numpy")?;
    let a = np.call_method1("ascontiguousarray", (v, np.getattr("float32")?))?;
    let a: PyReadonlyArrayDyn<'_, f32> = a.extract()?;
    let shape = a.shape().to_vec();
    let ok = match shape[..] {
        [h, w, c] => c == channels && h > 0 && w > 0,
        [h, w] => channels == 1 && h > 0 && w > 0,
        _ => false,
    };
    if !ok {
        let want = if channels == 1 {
            "(height, width)".to_owned()
        } else {
            format!("(height, width, {channels})")
        };
        return Err(PyValueError::new_err(format!(
            "{at}: an array of shape {shape:?}: expected {want}"
        )));
    }
    Ok((
        shape[0],
        shape[1],
        a.as_slice().map_err(value_error)?.to_vec(),
    ))
}

fn image_error(e: voltrace_image::ImageError) -> PyErr {
    pyo3::exceptions::PyOSError::new_err(e.to_string())
}

/// Writes `rgba` (float32 `(height, width, 4)`, linear) as OpenEXR, atomically (a
/// temporary file renamed into place), with the command line's writer; `channels`
/// (name -> `(height, width)`, e.g. the layers dict of `render`) become extra channels
/// in the given order.
#[pyfunction]
#[pyo3(signature = (path, rgba, channels=None, half=false, compression="zip"))]
fn write_exr(
    py: Python<'_>,
    path: PathBuf,
    rgba: &Bound<'_, PyAny>,
    channels: Option<&Bound<'_, PyDict>>,
    half: bool,
    compression: &str,
) -> PyResult<()> {
    let options = voltrace_image::ExrOptions {
        half,
        compression: compression
            .parse()
            .map_err(|e| PyValueError::new_err(format!("compression: {e}")))?,
        ..voltrace_image::ExrOptions::default()
    };
    let (h, w, values) = image_values(rgba, 4, "rgba")?;
    let mut extra: Vec<(String, Vec<f32>)> = Vec::new();
    if let Some(c) = channels {
        for (k, v) in c.iter() {
            let name: String = k
                .extract()
                .map_err(|_| PyValueError::new_err("channels: names must be strings"))?;
            let (ch, cw, plane) = image_values(&v, 1, &format!("channels[{name:?}]"))?;
            if (ch, cw) != (h, w) {
                return Err(PyValueError::new_err(format!(
                    "channels[{name:?}]: {ch} x {cw} pixels, the image has {h} x {w}"
                )));
            }
            extra.push((name, plane));
        }
    }
    py.allow_threads(|| {
        let c: Vec<(&str, &[f32])> = extra
            .iter()
            .map(|(n, v)| (n.as_str(), v.as_slice()))
            .collect();
        voltrace_image::write_exr_with(&path, w, h, &values, &c, &options)
    })
    .map_err(image_error)
}

/// An `exposure` argument: stops (a number) or `"auto"` / `"auto+STOPS"`.
fn exposure_arg(v: &Bound<'_, PyAny>) -> PyResult<voltrace_image::Exposure> {
    if let Ok(text) = v.extract::<String>() {
        return text
            .parse()
            .map_err(|e| PyValueError::new_err(format!("exposure: {e}")));
    }
    let stops: f32 = v.extract().map_err(|_| {
        PyValueError::new_err("exposure: expected stops (a number), \"auto\" or \"auto+STOPS\"")
    })?;
    if !stops.is_finite() {
        return Err(PyValueError::new_err(format!(
            "exposure: {stops}: must be finite"
        )));
    }
    Ok(voltrace_image::Exposure::fixed(stops))
}

/// The display options of a PNG: `scene`'s `[output]` (without a scene, a scene
/// file's defaults), then the keywords given.
fn display_options(
    scene: Option<&Scene>,
    exposure: Option<&Bound<'_, PyAny>>,
    curve: Option<&str>,
) -> PyResult<voltrace_image::DisplayOptions> {
    let mut o = scene.map_or_else(voltrace_scene::OutputSettings::default, |s| {
        s.job.loaded.output
    });
    if let Some(e) = exposure {
        o.exposure = exposure_arg(e)?;
    }
    if let Some(t) = curve {
        o.tonemap = t
            .parse()
            .map_err(|e| PyValueError::new_err(format!("tonemap: {e}")))?;
    }
    Ok(o.display_options())
}

/// `rgba`'s pixels as linear RGB and alpha (float32 `(height, width, 4)` or
/// `(height, width, 3)`, alpha 1): (height, width, rgb, alpha).
type Pixels = (usize, usize, Vec<[f32; 3]>, Vec<f32>);

/// Reads `rgba` (3 or 4 channels) as [`Pixels`].
/// With `backdrop_of` (a scene, for an image with alpha), the scene's constant backdrop
/// is taken out of the colour, as the command line's PNG with alpha does.
fn pixels_of(rgba: &Bound<'_, PyAny>, backdrop_of: Option<&Scene>) -> PyResult<Pixels> {
    let channels = match rgba.getattr("shape")?.extract::<Vec<usize>>()?.get(2) {
        Some(3) => 3,
        _ => 4,
    };
    let (h, w, values) = image_values(rgba, channels, "rgba")?;
    let alpha: Vec<f32> = values
        .chunks_exact(channels)
        .map(|p| if channels == 4 { p[3] } else { 1.0 })
        .collect();
    let rgb = values
        .chunks_exact(channels)
        .zip(&alpha)
        .map(|(p, a)| match backdrop_of {
            Some(s) => s
                .job
                .loaded
                .scene
                .without_backdrop(glam_rgb(p), *a)
                .to_array(),
            None => [p[0], p[1], p[2]],
        })
        .collect();
    Ok((h, w, rgb, alpha))
}

/// Writes the RGB of `rgba` (float32 `(height, width, 4)` or `(height, width, 3)`,
/// linear) as an sRGB PNG, atomically, tone-mapped as the command line does: with
/// `scene`'s `[output]` (without a scene, a scene file's defaults: exposure 0, agx,
/// dithered 8-bit RGB), or `exposure` (stops, `"auto"` or `"auto+STOPS"`), `tonemap`
/// (`"agx"`, `"agx_punchy"`, `"filmic"` or `"linear"`), `dither`, `alpha` (RGBA with straight alpha;
/// with `scene`, its constant backdrop taken out of the colour, as the command line
/// does) and `bits` (8 or 16) given here.
#[pyfunction]
#[pyo3(signature = (path, rgba, scene=None, exposure=None, tonemap=None, dither=None, alpha=None, bits=None))]
#[allow(clippy::too_many_arguments)]
fn write_png(
    py: Python<'_>,
    path: PathBuf,
    rgba: &Bound<'_, PyAny>,
    scene: Option<&Scene>,
    exposure: Option<&Bound<'_, PyAny>>,
    tonemap: Option<&str>,
    dither: Option<bool>,
    alpha: Option<bool>,
    bits: Option<u32>,
) -> PyResult<()> {
    let mut options = display_options(scene, exposure, tonemap)?;
    options.dither = dither.unwrap_or(options.dither);
    options.alpha = alpha.unwrap_or(options.alpha);
    if let Some(bits) = bits {
        options.depth = bit_depth(bits)?;
    }
    let (h, w, rgb, alpha) = pixels_of(rgba, scene.filter(|_| options.alpha))?;
    py.allow_threads(|| voltrace_image::write_png_with(&path, w, h, &rgb, Some(&alpha), &options))
        .map_err(image_error)?;
    Ok(())
}

/// Tone-maps `rgba` (float32 `(height, width, 4)` or `(height, width, 3)`, linear) to
/// display pixels as the PNG writer does, and returns them: uint8 `(height, width, 3)`
/// (dithered unless `dither=False`), with `alpha=True` `(height, width, 4)` (straight
/// alpha from `rgba`'s; with `scene`, its constant backdrop taken out of the colour),
/// with `bits=16` uint16. `exposure` is stops, `"auto"` or `"auto+STOPS"`; `curve` is
/// `"agx"`, `"agx_punchy"`, `"filmic"` or `"linear"`; both default to `scene`'s
/// `[output]` (without a scene: 0 and agx).
#[pyfunction]
#[pyo3(signature = (rgba, exposure=None, curve=None, scene=None, dither=true, alpha=false, bits=8))]
#[allow(clippy::too_many_arguments)]
fn tonemap<'py>(
    py: Python<'py>,
    rgba: &Bound<'py, PyAny>,
    exposure: Option<&Bound<'py, PyAny>>,
    curve: Option<&str>,
    scene: Option<&Scene>,
    dither: bool,
    alpha: bool,
    bits: u32,
) -> PyResult<PyObject> {
    let mut options = display_options(scene, exposure, curve)?;
    options.dither = dither;
    options.alpha = alpha;
    options.depth = bit_depth(bits)?;
    let (h, w, rgb, a) = pixels_of(rgba, scene.filter(|_| alpha))?;
    let image = py
        .allow_threads(|| voltrace_image::encode_display(w, h, &rgb, Some(&a), &options))
        .map_err(image_error)?;
    let c = image.channels;
    Ok(match image.pixels {
        voltrace_image::DisplayPixels::U8(v) => {
            v.into_pyarray(py).reshape([h, w, c])?.into_any().unbind()
        }
        voltrace_image::DisplayPixels::U16(v) => {
            v.into_pyarray(py).reshape([h, w, c])?.into_any().unbind()
        }
    })
}

/// A `bits` argument: 8 or 16.
fn bit_depth(bits: u32) -> PyResult<voltrace_image::BitDepth> {
    match bits {
        8 => Ok(voltrace_image::BitDepth::Eight),
        16 => Ok(voltrace_image::BitDepth::Sixteen),
        n => Err(PyValueError::new_err(format!(
            "bits: {n}: expected 8 or 16"
        ))),
    }
}

/// A cloud-water frame: `[nx, ny, nz]` and the values, x fastest.
type Frame = ([usize; 3], Vec<f32>);

/// Runs the cumulus-convection model (`voltrace simulate`, docs/CUMULUS.md) of a
/// set-up file or dict to `steps` steps and returns its cloud-water frames: a list of
/// float32 arrays of shape (nz, ny, nx), frame n at step n * frame_every (frame 0 the
/// initial state), the values `voltrace simulate` writes as ql_NNNN.npy.
#[pyfunction]
#[pyo3(signature = (setup, steps=None, frame_every=None))]
fn simulate<'py>(
    py: Python<'py>,
    setup: &Bound<'py, PyAny>,
    steps: Option<u64>,
    frame_every: Option<u64>,
) -> PyResult<Vec<PyObject>> {
    let sim_error = |e: voltrace_sim::SimError| match e {
        voltrace_sim::SimError::Config { .. } => value_error(e),
        e => PyRuntimeError::new_err(e.to_string()),
    };
    let mut cfg = if let Ok(d) = setup.downcast::<PyDict>() {
        let text = match to_toml(d, "setup")? {
            Some(t) => toml::to_string(&t).map_err(value_error)?,
            None => String::new(),
        };
        voltrace_sim::SimConfig::from_toml(&text, Path::new(DICT_FILE)).map_err(sim_error)?
    } else {
        let path: PathBuf = setup
            .extract()
            .map_err(|_| PyValueError::new_err("setup: expected a set-up file's path or a dict"))?;
        voltrace_sim::SimConfig::load(&path).map_err(sim_error)?
    };
    if let Some(k) = frame_every {
        if k == 0 {
            return Err(PyValueError::new_err("frame_every: 0: must be at least 1"));
        }
        cfg.output.frame_every = k;
    }
    let steps = steps.unwrap_or(cfg.time.steps);
    let frames = py
        .allow_threads(|| -> Result<Vec<Frame>, voltrace_sim::SimError> {
            let mut sim = voltrace_sim::Simulation::new(&cfg)?;
            let grab = |sim: &voltrace_sim::Simulation| {
                let q_l = sim.cloud_water();
                let data: Vec<f32> = q_l.data.iter().map(|&v| v as f32).collect();
                (q_l.dims, data)
            };
            let mut frames = vec![grab(&sim)];
            while sim.state().step < steps {
                let stats = sim.step()?;
                if stats.step % cfg.output.frame_every == 0 {
                    frames.push(grab(&sim));
                }
            }
            Ok(frames)
        })
        .map_err(sim_error)?;
    frames
        .into_iter()
        .map(|([nx, ny, nz], data)| {
            Ok(data
                .into_pyarray(py)
                .reshape([nz, ny, nx])?
                .into_any()
                .unbind())
        })
        .collect()
}

/// A 1/f noise cloud (`density = { type = "noise" }`, `voltrace noise`): float32 of
/// numpy shape (nz, ny, nx). Parameters left as None take the scene key's defaults
/// (docs/SCENES.md): a cumulus-like blob clear of the box's faces.
#[pyfunction]
#[pyo3(signature = (dims=(64, 64, 32), beta=None, seed=0, envelope="ellipsoid", envelope_radii=None, envelope_weight=None, noise_weight=None, threshold=None, gain=None, normalize=true, edge_fade=None))]
#[allow(clippy::too_many_arguments)]
fn noise<'py>(
    py: Python<'py>,
    dims: (usize, usize, usize),
    beta: Option<f32>,
    seed: u64,
    envelope: &str,
    envelope_radii: Option<(f32, f32, f32)>,
    envelope_weight: Option<f32>,
    noise_weight: Option<f32>,
    threshold: Option<f32>,
    gain: Option<f32>,
    normalize: bool,
    edge_fade: Option<f32>,
) -> PyResult<PyObject> {
    let d = voltrace_gen::CloudParams::default();
    let params = voltrace_gen::CloudParams {
        dims: [dims.0, dims.1, dims.2],
        beta: beta.unwrap_or(d.beta),
        seed,
        envelope: match envelope {
            "ellipsoid" => voltrace_gen::Envelope::Ellipsoid,
            "none" => voltrace_gen::Envelope::None,
            other => {
                return Err(PyValueError::new_err(format!(
                    "envelope: \"{other}\": expected \"ellipsoid\" or \"none\""
                )))
            }
        },
        envelope_radii: envelope_radii.map_or(d.envelope_radii, |r| [r.0, r.1, r.2]),
        envelope_weight: envelope_weight.unwrap_or(d.envelope_weight),
        noise_weight: noise_weight.unwrap_or(d.noise_weight),
        threshold: threshold.unwrap_or(d.threshold),
        gain: gain.unwrap_or(d.gain),
        normalize,
        edge_fade: edge_fade.unwrap_or(d.edge_fade),
    };
    let data = py
        .allow_threads(|| voltrace_gen::cloud(&params))
        .map_err(value_error)?;
    Ok(data
        .into_pyarray(py)
        .reshape([dims.2, dims.1, dims.0])?
        .into_any()
        .unbind())
}

/// A fractal terrain's heights (`voltrace terrain`): float32 of shape (size, size),
/// `[row][column]` = `[y][x]` over `extent`.
#[pyfunction]
#[pyo3(signature = (size=257, extent=(-1.0, -1.0, 1.0, 1.0), height=0.6, roughness=0.8, seed=0, sea_level=None, falloff=None))]
#[allow(clippy::too_many_arguments)]
fn terrain<'py>(
    py: Python<'py>,
    size: usize,
    extent: (f32, f32, f32, f32),
    height: f32,
    roughness: f32,
    seed: u64,
    sea_level: Option<f32>,
    falloff: Option<f32>,
) -> PyResult<PyObject> {
    let params = voltrace_gen::TerrainParams {
        size,
        extent: [extent.0, extent.1, extent.2, extent.3],
        height,
        roughness,
        seed,
        sea_level,
        falloff,
    };
    let h = py
        .allow_threads(|| voltrace_gen::terrain(&params))
        .map_err(value_error)?;
    Ok(h.into_pyarray(py)
        .reshape([size, size])?
        .into_any()
        .unbind())
}

/// Frame `frame` of a particle-system file (docs/PARTICLES.md), simulated and splatted:
/// a dict with `density` and `temperature` (float32, shape (nz, ny, nx)), the grid's
/// `bounds` ((min), (max)) and the splat's `mass`.
#[pyfunction]
#[pyo3(signature = (file, frame=0))]
fn particles_frame<'py>(py: Python<'py>, file: PathBuf, frame: usize) -> PyResult<PyObject> {
    let system = voltrace_scene::particles::load_particles(&file).map_err(value_error)?;
    if frame >= system.frames {
        return Err(PyValueError::new_err(format!(
            "frame {frame}: the particle file {} has frames 0..{}",
            file.display(),
            system.frames
        )));
    }
    let splat = py
        .allow_threads(|| voltrace_scene::particles::simulate_frame(&system, frame))
        .map_err(value_error)?;
    let [nx, ny, nz] = splat.density.dims();
    let b = splat.density.bounds();
    let out = PyDict::new(py);
    let grid = |g: &DenseGrid| g.data().to_vec().into_pyarray(py).reshape([nz, ny, nx]);
    out.set_item("density", grid(&splat.density)?)?;
    out.set_item("temperature", grid(&splat.temperature)?)?;
    out.set_item("bounds", (b.min.to_array(), b.max.to_array()))?;
    out.set_item("mass", splat.stats.mass)?;
    Ok(out.into_any().unbind())
}

/// The native module `voltrace._voltrace`.
#[pymodule]
fn _voltrace(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scene>()?;
    m.add_function(wrap_pyfunction!(load_file, m)?)?;
    m.add_function(wrap_pyfunction!(load_toml, m)?)?;
    m.add_function(wrap_pyfunction!(load_dict, m)?)?;
    m.add_function(wrap_pyfunction!(load_mitsuba, m)?)?;
    m.add_function(wrap_pyfunction!(render, m)?)?;
    m.add_function(wrap_pyfunction!(noise, m)?)?;
    m.add_function(wrap_pyfunction!(terrain, m)?)?;
    m.add_function(wrap_pyfunction!(particles_frame, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(write_exr, m)?)?;
    m.add_function(wrap_pyfunction!(write_png, m)?)?;
    m.add_function(wrap_pyfunction!(tonemap, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
