//! The `whitted` command line, run from Python: the console script calls [`main`] with `sys.argv`.
//!
//! `render_hook`, if given, renders in place of the local renderer (the `--dask` path):
//! it is called as `render_hook(scene, settings)` with a `Scene` and the command line's validated
//! settings, and must return a complete `Partial`, which is developed and written here exactly as a
//! local render would be.

use crate::config;
use crate::partial::PyPartial;
use pyo3::prelude::*;
use std::path::Path;
use whitted_core::{Image, RayStats, RenderConfig};

/// Runs the command line `argv` (program name first) and returns its exit code.
#[pyfunction]
#[pyo3(signature = (argv, render_hook=None))]
pub(crate) fn main(py: Python<'_>, argv: Vec<String>, render_hook: Option<Py<PyAny>>) -> u8 {
    let Some(hook) = render_hook else {
        return py.detach(|| whitted_cli::run(argv));
    };
    let render = |scene: &Path, cfg: &RenderConfig| -> Result<(Image, RayStats), String> {
        Python::attach(|py| {
            let result = (|| -> PyResult<Result<(Image, RayStats), String>> {
                let whitted = py.import("whitted")?;
                let scene = whitted.getattr("load")?.call1((scene,))?;
                let settings = config::to_dict(py, cfg)?;
                let partial = hook.call1(py, (scene, settings))?;
                let partial = partial.bind(py).extract::<PyRef<'_, PyPartial>>()?;
                // Developed where it lies, with the GIL held, rather than from a copy with it
                // released: a copy of every tile had made the image's tiles take twice their
                // memory, with the film on top.
                Ok(partial.inner.develop())
            })();
            result.map_err(|e| e.to_string())?
        })
    };
    py.detach(|| whitted_cli::run_with(argv, Some(&render)))
}
