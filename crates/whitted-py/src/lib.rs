//! `whitted._whitted`, the native module of the `whitted` Python package.
//!
//! Only this crate knows PyO3. It is kept thin: each file exposes one concept and converts at the
//! boundary, and the work is done by `whitted-core` (rendering), `whitted-scene` (loading) and
//! `whitted-cli` (image files, partial renders, the command line itself). The Python package
//! (`python/whitted/`) wraps these in the documented API.

mod cli;
mod config;
mod error;
mod image;
mod partial;
mod scene;

use pyo3::prelude::*;

#[pymodule]
fn _whitted(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("SceneError", m.py().get_type::<error::SceneError>())?;
    m.add_class::<scene::PyScene>()?;
    m.add_class::<partial::PyPartial>()?;
    m.add_function(wrap_pyfunction!(image::save, m)?)?;
    m.add_function(wrap_pyfunction!(image::read, m)?)?;
    m.add_function(wrap_pyfunction!(image::to_srgb8, m)?)?;
    m.add_function(wrap_pyfunction!(image::from_srgb8, m)?)?;
    m.add_function(wrap_pyfunction!(image::png_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(image::check_memory, m)?)?;
    m.add_function(wrap_pyfunction!(cli::main, m)?)?;
    Ok(())
}
