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
use voltrace_scene::job::{Overrides, RenderJob, RenderOverrides, Tile};
use voltrace_scene::LoadedScene;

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
    /// Pass 1 of the last `single_scatter` render and what it was built for (the light
    /// grid settings and march step): reused until `set` changes a medium or a light.
    light_pass: std::sync::Mutex<Option<(String, std::sync::Arc<voltrace_render::LightPass>)>>,
}

impl Scene {
    fn new(job: RenderJob) -> Self {
        Scene {
            job,
            light_pass: std::sync::Mutex::new(None),
        }
    }

    /// Forgets the cached light pass (a medium or a light changed).
    fn lights_changed(&self) {
        *self.light_pass.lock().unwrap_or_else(|e| e.into_inner()) = None;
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

/// The keys `Scene.set` takes, as its error message lists them.
const SETTABLE: &str = "render.width, render.height, render.spp, render.seed, \
    output.exposure, output.tonemap, medium[i].kappa, medium[i].albedo";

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

    /// `output.tonemap`: `"agx"`, `"filmic"` or `"linear"`.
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

    /// Sets one parameter in place, for the renders that follow, without building the
    /// scene again; `key` is written as in error messages. What may change:
    /// `render.width`, `render.height`, `render.spp`, `render.seed` (integers),
    /// `output.exposure` (stops), `output.tonemap` (`"clamp"` or `"filmic"`), and a
    /// grid medium's `medium[i].kappa` (>= 0) and `medium[i].albedo` (a number or
    /// three, in [0, 1]). Changing a medium drops the light grids `single_scatter`
    /// keeps between renders; the others keep them. Anything else (the camera,
    /// lights, densities): change the dict or file and load it again.
    fn set(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let bad = |what: &str| PyValueError::new_err(format!("{key}: {value}: {what}"));
        let count = || -> PyResult<usize> {
            value
                .extract()
                .map_err(|_| bad("must be a whole number >= 0"))
        };
        match key {
            "render.width" => self.job.loaded.settings.width = count()?,
            "render.height" => self.job.loaded.settings.height = count()?,
            "render.spp" => self.job.loaded.settings.spp = count()?,
            "render.seed" => {
                self.job.loaded.settings.seed = value
                    .extract()
                    .map_err(|_| bad("must be a whole number >= 0"))?
            }
            "output.exposure" => {
                self.job.loaded.output.exposure =
                    exposure_arg(value).map_err(|e| bad(&e.to_string()))?;
            }
            "output.tonemap" => {
                let t: String = value.extract().map_err(|_| bad("must be a string"))?;
                self.job.loaded.output.tonemap = t.parse().map_err(|e| bad(&format!("{e}")))?;
            }
            _ => {
                // medium[i].kappa and medium[i].albedo
                let parsed = key
                    .strip_prefix("medium[")
                    .and_then(|r| r.split_once("]."))
                    .and_then(|(i, field)| Some((i.parse::<usize>().ok()?, field)));
                let Some((index, field)) = parsed else {
                    return Err(PyValueError::new_err(format!(
                        "{key}: not a key set takes (these are: {SETTABLE})"
                    )));
                };
                match field {
                    "kappa" => {
                        let k: f32 = value.extract().map_err(|_| bad("must be a number"))?;
                        if !(k.is_finite() && k >= 0.0) {
                            return Err(bad("must be finite and >= 0"));
                        }
                        self.grid_medium(key, index)?.kappa = k;
                    }
                    "albedo" => {
                        let a = match value.extract::<f32>() {
                            Ok(x) => [x; 3],
                            Err(_) => value
                                .extract::<[f32; 3]>()
                                .map_err(|_| bad("must be a number or a list of three numbers"))?,
                        };
                        if !a.iter().all(|x| (0.0..=1.0).contains(x)) {
                            return Err(bad("must lie in [0, 1]"));
                        }
                        self.grid_medium(key, index)?.albedo = a.into();
                    }
                    _ => {
                        return Err(PyValueError::new_err(format!(
                            "{key}: not a key set takes (these are: {SETTABLE})"
                        )))
                    }
                }
                self.lights_changed();
            }
        }
        Ok(())
    }

    /// The scene rendered with its own settings, tone-mapped as its PNG: Jupyter shows
    /// a `Scene` inline with this.
    fn _repr_png_(&self, py: Python<'_>) -> PyResult<PyObject> {
        let film = render_film(py, self, &RenderOverrides::default(), None, None)?;
        let rgb: Vec<[f32; 3]> = film.rgb.iter().map(|c| c.to_array()).collect();
        let options = self.job.loaded.output.display_options();
        // The PNG writer writes files: a private temporary one, read back
        static COUNT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let path =
            std::env::temp_dir().join(format!("voltrace-repr-{}-{n}.png", std::process::id()));
        let written =
            voltrace_image::write_png_with(&path, film.width, film.height, &rgb, Some(&film.alpha), &options)
                .map_err(image_error)
                .and_then(|_| {
                    std::fs::read(&path).map_err(|e| PyRuntimeError::new_err(e.to_string()))
                });
        let _ = std::fs::remove_file(&path);
        Ok(pyo3::types::PyBytes::new(py, &written?).into_any().unbind())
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
    let job = py
        .allow_threads(|| RenderJob::load(&path, frame, &o))
        .map_err(value_error)?;
    Ok(Scene::new(job))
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
    at_frame(loaded, None, &path)
}

/// A scene built from a frame's text, at that frame (camera and seed), as
/// `voltrace render --frames N`; `name` names it in errors.
fn at_frame(loaded: LoadedScene, frame: Option<usize>, name: &Path) -> PyResult<Scene> {
    let job = RenderJob::at_frame(loaded, frame, name).map_err(value_error)?;
    Ok(Scene::new(job))
}

/// Builds a scene from TOML text; `name` names it in errors, relative paths are taken
/// from `base`; `frame` as for `load_file`.
#[pyfunction]
#[pyo3(signature = (text, base = PathBuf::from("."), name = "<string>".to_owned(), frame = None))]
fn load_toml(text: &str, base: PathBuf, name: String, frame: Option<usize>) -> PyResult<Scene> {
    let text = match frame {
        Some(n) => voltrace_scene::substitute_frame(text, n),
        None => text.to_owned(),
    };
    let loaded = voltrace_scene::load_str(&text, Path::new(&name), &base).map_err(value_error)?;
    at_frame(loaded, frame, Path::new(&name))
}

/// A numpy density waiting for its medium.
struct ArraySlot {
    medium: usize,
    key: &'static str,
    dims: [usize; 3],
    data: Vec<f32>,
    sparse: bool,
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

/// A numpy array's values as an owned f32 grid `[nx, ny, nz]` (numpy shape
/// `(nz, ny, nx)`, C order, as `.npy` densities).
fn array_grid(v: &Bound<'_, PyAny>, at: &str) -> PyResult<([usize; 3], Vec<f32>)> {
    let np = v.py().import("numpy")?;
    let a = np.call_method1("ascontiguousarray", (v, np.getattr("float32")?))?;
    let a: PyReadonlyArrayDyn<'_, f32> = a.extract()?;
    let shape = a.shape().to_vec();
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
    let data = a.as_slice().map_err(value_error)?.to_vec();
    Ok(([nx, ny, nz], data))
}

fn is_array(v: &Bound<'_, PyAny>) -> PyResult<bool> {
    Ok(!v.is_instance_of::<PyDict>() && v.hasattr("shape")? && v.hasattr("dtype")?)
}

/// The TOML of a `[[medium]]` dict, its numpy densities taken out as slots.
fn medium_to_toml(
    m: &Bound<'_, PyDict>,
    index: usize,
    slots: &mut Vec<ArraySlot>,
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
        let (dims, data) = array_grid(&array, &format!("{at}.{key}"))?;
        let max = data.iter().copied().fold(0.0f32, f32::max);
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
            data,
            sparse: layout.as_deref() == Some("sparse"),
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
fn dict_to_toml(d: &Bound<'_, PyDict>) -> PyResult<(String, Vec<ArraySlot>)> {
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
    let text = match frame {
        Some(n) => voltrace_scene::substitute_frame(&text, n),
        None => text,
    };
    let mut loaded =
        voltrace_scene::load_str(&text, Path::new(DICT_FILE), &base).map_err(dict_error)?;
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
        let dense = DenseGrid::new(s.dims, s.data, bounds)
            .map_err(|e| PyValueError::new_err(format!("{at}: {e}")))?;
        let grid: DensityGrid = if s.sparse {
            SparseGrid::from_dense(&dense)
                .map_err(|e| PyValueError::new_err(format!("{at}: {e}")))?
                .into()
        } else {
            dense.into()
        };
        match s.key {
            "density" => m.density = std::sync::Arc::new(grid),
            "albedo_grid" => m.albedo_grid = Some(grid),
            "emission_grid" => m.emission_grid = Some(grid),
            _ => match m.temperature.as_mut() {
                Some(t) => t.grid = grid,
                None => unreachable!("a temperature_grid makes a temperature"),
            },
        }
    }
    at_frame(loaded, frame, Path::new(DICT_FILE))
}

/// Renders `scene` with `o` and the `layers` (checked names), without the GIL. A
/// `single_scatter` render without layers reuses the scene's light pass (pass 1) when
/// it was built for the same light grid settings and step, and keeps it for the next.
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
        if matches!(method, voltrace_render::Integrator::SingleScatter(_)) && layers.is_empty() {
            // Pass 1 from the cache, or built and cached
            settings.validate()?;
            voltrace_render::check_step_length(&loaded.scene, &settings)?;
            let step = voltrace_render::step_length(&loaded.scene, &settings);
            let key = format!("{:?} {}", settings.light_grid, step.to_bits());
            let cached = {
                let c = scene.light_pass.lock().unwrap_or_else(|e| e.into_inner());
                c.as_ref()
                    .filter(|(k, _)| *k == key)
                    .map(|(_, p)| p.clone())
            };
            let pass = match cached {
                Some(p) => p,
                None => {
                    let p = std::sync::Arc::new(voltrace_render::LightPass::build(
                        &loaded.scene,
                        &settings.light_grid,
                        step,
                    )?);
                    *scene.light_pass.lock().unwrap_or_else(|e| e.into_inner()) =
                        Some((key, p.clone()));
                    p
                }
            };
            let (film, _) =
                voltrace_render::SingleScatter.eye_pass(&loaded.scene, &settings, &pass, &|_| {});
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
fn pixels_of(rgba: &Bound<'_, PyAny>) -> PyResult<Pixels> {
    let channels = match rgba.getattr("shape")?.extract::<Vec<usize>>()?.get(2) {
        Some(3) => 3,
        _ => 4,
    };
    let (h, w, values) = image_values(rgba, channels, "rgba")?;
    let rgb = values
        .chunks_exact(channels)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    let alpha = values
        .chunks_exact(channels)
        .map(|p| if channels == 4 { p[3] } else { 1.0 })
        .collect();
    Ok((h, w, rgb, alpha))
}

/// Writes the RGB of `rgba` (float32 `(height, width, 4)` or `(height, width, 3)`,
/// linear) as a dithered 8-bit sRGB PNG, atomically, tone-mapped as the command line
/// does: with `scene`'s `[output]` (without a scene, a scene file's defaults:
/// exposure 0, agx), or `exposure` (stops, `"auto"` or `"auto+STOPS"`) and `tonemap`
/// (`"agx"`, `"filmic"` or `"linear"`) given here.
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
    let (h, w, rgb, alpha) = pixels_of(rgba)?;
    py.allow_threads(|| voltrace_image::write_png_with(&path, w, h, &rgb, Some(&alpha), &options))
        .map_err(image_error)?;
    Ok(())
}

/// Tone-maps `rgba` (float32 `(height, width, 4)` or `(height, width, 3)`, linear) to
/// display pixels as the PNG writer does, and returns them: uint8 `(height, width, 3)`
/// (dithered unless `dither=False`), with `alpha=True` `(height, width, 4)` (straight
/// alpha from `rgba`'s), with `bits=16` uint16. `exposure` is stops, `"auto"` or
/// `"auto+STOPS"`; `curve` is `"agx"`, `"filmic"` or `"linear"`; both default to
/// `scene`'s `[output]` (without a scene: 0 and agx).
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
    let (h, w, rgb, a) = pixels_of(rgba)?;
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
        n => Err(PyValueError::new_err(format!("bits: {n}: expected 8 or 16"))),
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
