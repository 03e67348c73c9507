//! `Scene`: a loaded scene, rendered whole or tile by tile with the GIL released.
//!
//! A scene remembers the text it was loaded from and its path, and pickles to those (so Dask ships
//! the description, and a worker rebuilds it with meshes resolved relative to the same path).

use crate::config;
use crate::error::{scene_error, value_error};
use crate::image;
use crate::partial::PyPartial;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::path::PathBuf;
use std::sync::Mutex;
use whitted_cli::partial;
use whitted_core::{RenderConfig, TileRect};
use whitted_scene::LoadedScene;

/// A scene ready to render.
#[pyclass(module = "whitted._whitted", name = "Scene", frozen)]
pub(crate) struct PyScene {
    loaded: LoadedScene,
    source: String,
    path: PathBuf,
}

impl PyScene {
    fn from_source(py: Python<'_>, source: String, path: PathBuf) -> PyResult<PyScene> {
        let loaded = py
            .detach(|| whitted_scene::load_str(&source, &path))
            .map_err(|e| scene_error(py, &e))?;
        Ok(PyScene {
            loaded,
            source,
            path,
        })
    }
}

/// A Python value as TOML, for `from_dict`; `at` names the key in errors.
fn to_toml(v: &Bound<'_, PyAny>, at: &str) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        Ok(toml::Value::Boolean(v.extract()?))
    } else if v.is_instance_of::<PyInt>() {
        Ok(toml::Value::Integer(v.extract()?))
    } else if v.is_instance_of::<PyFloat>() {
        Ok(toml::Value::Float(v.extract()?))
    } else if v.is_instance_of::<PyString>() {
        Ok(toml::Value::String(v.extract()?))
    } else if let Ok(d) = v.extract::<Bound<'_, PyDict>>() {
        let mut t = toml::map::Map::new();
        for (k, item) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| PyTypeError::new_err(format!("{at}: keys must be strings")))?;
            let sub = if at.is_empty() {
                k.clone()
            } else {
                format!("{at}.{k}")
            };
            t.insert(k, to_toml(&item, &sub)?);
        }
        Ok(toml::Value::Table(t))
    } else if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = v.extract()?;
        let vals = items
            .iter()
            .enumerate()
            .map(|(i, item)| to_toml(item, &format!("{at}[{i}]")))
            .collect::<PyResult<Vec<_>>>()?;
        Ok(toml::Value::Array(vals))
    } else {
        Err(PyTypeError::new_err(format!(
            "{at}: a scene holds tables, lists, strings, numbers and booleans; got {}",
            v.get_type().name()?
        )))
    }
}

/// A tile of `cfg`'s image: not empty, and inside it.
fn check_rect(r: &TileRect, cfg: &RenderConfig) -> PyResult<()> {
    if r.x0 >= r.x1 || r.y0 >= r.y1 || r.x1 > cfg.width || r.y1 > cfg.height {
        return Err(value_error(format!(
            "tile ({}, {}, {}, {}) is empty or outside the {}x{} image",
            r.x0, r.y0, r.x1, r.y1, cfg.width, cfg.height
        )));
    }
    Ok(())
}

fn rect_from(t: (u32, u32, u32, u32)) -> TileRect {
    TileRect {
        x0: t.0,
        y0: t.1,
        x1: t.2,
        y1: t.3,
    }
}

#[pymethods]
impl PyScene {
    /// Loads the scene file at `path` (meshes are found relative to it).
    #[staticmethod]
    fn from_file(py: Python<'_>, path: PathBuf) -> PyResult<PyScene> {
        let loaded = py
            .detach(|| whitted_scene::load_file(&path))
            .map_err(|e| scene_error(py, &e))?;
        let source = std::fs::read_to_string(&path).map_err(|e| {
            pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", path.display()))
        })?;
        Ok(PyScene {
            loaded,
            source,
            path,
        })
    }

    /// Loads a scene from TOML text; `path` names it in errors and anchors relative mesh paths.
    #[staticmethod]
    #[pyo3(signature = (source, path=None))]
    fn from_toml(py: Python<'_>, source: String, path: Option<PathBuf>) -> PyResult<PyScene> {
        PyScene::from_source(
            py,
            source,
            path.unwrap_or_else(|| PathBuf::from("<string>")),
        )
    }

    /// Loads a scene from a dict shaped like the TOML format; errors point into the TOML text it
    /// becomes (`.source`).
    #[staticmethod]
    #[pyo3(signature = (desc, path=None))]
    fn from_dict(
        py: Python<'_>,
        desc: &Bound<'_, PyDict>,
        path: Option<PathBuf>,
    ) -> PyResult<PyScene> {
        let value = to_toml(desc.as_any(), "")?;
        let source = toml::to_string(&value).map_err(|e| value_error(e.to_string()))?;
        PyScene::from_source(py, source, path.unwrap_or_else(|| PathBuf::from("<dict>")))
    }

    /// The text the scene was loaded from.
    #[getter]
    fn source(&self) -> &str {
        &self.source
    }

    /// The path it was loaded from (or `<string>` / `<dict>`).
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// The scene's own render settings (its `[render]` table), as keyword arguments.
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        config::to_dict(py, &self.loaded.config)
    }

    /// Material names, in the scene's order.
    #[getter]
    fn material_names(&self) -> Vec<String> {
        self.loaded.material_names.clone()
    }

    /// The validated settings: the scene's, with `settings` applied over them.
    #[pyo3(signature = (settings=None))]
    fn config<'py>(
        &self,
        py: Python<'py>,
        settings: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        config::to_dict(py, &config::apply(&self.loaded.config, settings)?)
    }

    /// Renders the whole image with the GIL released: `(color, aovs, ray_counts)`, color an
    /// (H, W, 3) float32 array of linear radiance. `progress(done, total)` is called with pixel
    /// counts as tiles finish (from the render threads, holding the GIL only for the call).
    #[pyo3(signature = (settings=None, progress=None))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        settings: Option<&Bound<'py, PyDict>>,
        progress: Option<Py<PyAny>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        let cfg = config::apply(&self.loaded.config, settings)?;
        // A size the machine cannot hold is refused here, as `whitted render` refuses it, rather
        // than ended by the system's out-of-memory killer along with the Python process.
        whitted_cli::flags::check_memory(&cfg).map_err(pyo3::exceptions::PyMemoryError::new_err)?;
        let failure: Mutex<Option<PyErr>> = Mutex::new(None);
        let out = py.detach(|| {
            whitted_core::render(&self.loaded.scene, &cfg, &|done, total| {
                if let Some(cb) = &progress {
                    Python::attach(|py| {
                        if let Err(e) = cb.call1(py, (done, total)) {
                            let mut f = failure.lock().unwrap_or_else(|p| p.into_inner());
                            f.get_or_insert(e);
                        }
                    });
                }
            })
        });
        if let Some(e) = failure.into_inner().unwrap_or_else(|p| p.into_inner()) {
            return Err(e);
        }
        image::to_py(py, out.image, out.stats)
    }

    /// The ray tree of pixel (`x`, `y`) under `settings`, as the JSON text of `whitted tree
    /// --json` (recorded with the GIL released).
    #[pyo3(signature = (x, y, settings=None))]
    fn trace_pixel_json(
        &self,
        py: Python<'_>,
        x: u32,
        y: u32,
        settings: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<String> {
        let cfg = config::apply(&self.loaded.config, settings)?;
        let name = self.path.display().to_string();
        py.detach(|| {
            whitted_cli::tree_json(
                &self.loaded.scene,
                &cfg,
                &self.loaded.material_names,
                &name,
                x,
                y,
            )
        })
        .map_err(value_error)
    }

    /// The tiles of the image under `settings` (their `tile_size`), as `(x0, y0, x1, y1)`.
    #[pyo3(signature = (settings=None))]
    fn tiles(&self, settings: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(u32, u32, u32, u32)>> {
        let cfg = config::apply(&self.loaded.config, settings)?;
        Ok(whitted_core::tiles(&cfg)
            .iter()
            .map(|r| (r.x0, r.y0, r.x1, r.y1))
            .collect())
    }

    /// The bytes of the finished image under `settings`: its colour and output variables.
    #[pyo3(signature = (settings=None))]
    fn image_memory(&self, settings: Option<&Bound<'_, PyDict>>) -> PyResult<u64> {
        Ok(config::apply(&self.loaded.config, settings)?.image_memory())
    }

    /// The pixels outside tile `rect` whose samples reach into it through the filter, as up to
    /// four rectangles: rendered with it, they let `Partial.develop_region` finish the tile alone.
    #[pyo3(signature = (rect, settings=None))]
    fn halo(
        &self,
        rect: (u32, u32, u32, u32),
        settings: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Vec<(u32, u32, u32, u32)>> {
        let cfg = config::apply(&self.loaded.config, settings)?;
        let rect = rect_from(rect);
        check_rect(&rect, &cfg)?;
        Ok(whitted_core::halo(&cfg, rect)
            .iter()
            .map(|r| (r.x0, r.y0, r.x1, r.y1))
            .collect())
    }

    /// Renders the tiles `rects` (all of them when `None`) with the GIL released, on
    /// `settings["threads"]` threads, into a `Partial`.
    #[pyo3(signature = (settings=None, rects=None))]
    fn render_tiles(
        &self,
        py: Python<'_>,
        settings: Option<&Bound<'_, PyDict>>,
        rects: Option<Vec<(u32, u32, u32, u32)>>,
    ) -> PyResult<PyPartial> {
        let cfg = config::apply(&self.loaded.config, settings)?;
        let rects: Vec<TileRect> = match rects {
            Some(r) => r.into_iter().map(rect_from).collect(),
            None => whitted_core::tiles(&cfg),
        };
        for r in &rects {
            check_rect(r, &cfg)?;
        }
        let mut p = partial::Partial::new(&cfg, partial::fingerprint(&self.source, &cfg));
        p.tiles = py.detach(|| partial::render_tiles(&self.loaded.scene, &cfg, &rects, &|_, _| {}));
        Ok(PyPartial { inner: p })
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let ctor = py.get_type::<PyScene>().getattr("from_toml")?;
        let me = slf.get();
        let args = (me.source.clone(), me.path.clone()).into_pyobject(py)?;
        PyTuple::new(py, [ctor.into_any(), args.into_any()])
    }

    fn __repr__(&self) -> String {
        let s = self.loaded.scene.stats();
        format!(
            "Scene({:?}, {}x{}, {} analytic shapes, {} triangles, {} lights)",
            self.path.display().to_string(),
            self.loaded.config.width,
            self.loaded.config.height,
            s.analytic_shapes,
            s.triangles,
            s.lights
        )
    }
}
