//! The `whitted` command line, run from Python: the console script calls [`main`] with `sys.argv`.
//!
//! `render_hook`, if given, renders in place of the local renderer (the `--dask` path):
//! it is called as `render_hook(scene, settings, progress)` with a `Scene`, the command line's
//! validated settings and a callable `progress(done, total)` that moves the progress bar, and must return the developed image as `Partial.develop` gives it, `(color, aovs,
//! ray_counts)` (`whitted.distributed.render_developed`), which is written here exactly as a
//! local render's image would be.

use crate::config;
use crate::image;
use pyo3::prelude::*;
use pyo3::types::{PyCFunction, PyTuple};
use std::path::Path;
use whitted_core::{Image, RayStats, RenderConfig};

/// Runs the command line `argv` (program name first) and returns its exit code.
#[pyfunction]
#[pyo3(signature = (argv, render_hook=None))]
pub(crate) fn main(py: Python<'_>, argv: Vec<String>, render_hook: Option<Py<PyAny>>) -> u8 {
    let Some(hook) = render_hook else {
        return py.detach(|| whitted_cli::run(argv));
    };
    let render = |scene: &Path,
                  cfg: &RenderConfig,
                  progress: whitted_cli::Progress|
     -> Result<(Image, RayStats), String> {
        Python::attach(|py| {
            let result = (|| -> PyResult<Result<(Image, RayStats), String>> {
                let whitted = py.import("whitted")?;
                let scene = whitted.getattr("load")?.call1((scene,))?;
                let settings = config::to_dict(py, cfg)?;
                // The bar's reporter, callable from Python as `progress(done, total)`.
                let progress = PyCFunction::new_closure(
                    py,
                    None,
                    None,
                    move |args: &Bound<'_, PyTuple>, _kwargs| -> PyResult<()> {
                        let (done, total): (u64, u64) = args.extract()?;
                        progress(done, total);
                        Ok(())
                    },
                )?;
                let developed = hook.call1(py, (scene, settings, progress))?;
                Ok(Ok(image::from_py(cfg, developed.bind(py))?))
            })();
            result.map_err(|e| e.to_string())?
        })
    };
    py.detach(|| whitted_cli::run_with(argv, Some(&render)))
}
