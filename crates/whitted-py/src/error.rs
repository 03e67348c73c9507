//! The one place where whitted's errors become Python exceptions.
//!
//! `SceneError` (a `ValueError`) carries `.path`, `.line`, `.column` (`None` when the error is
//! about a whole file) and `.message`; its text is the `file:line:column: message` diagnostic with
//! the offending line and a caret, as the command line prints it. Bad render settings are plain
//! `ValueError`s, naming the setting.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use whitted_scene::LoadError;

pyo3::create_exception!(
    whitted._whitted,
    SceneError,
    PyValueError,
    "A scene that cannot be loaded: `.path`, `.line`, `.column` and `.message` say where and why."
);

/// `e` as a `SceneError` with its location attributes set.
pub(crate) fn scene_error(py: Python<'_>, e: &LoadError) -> PyErr {
    let err = SceneError::new_err(e.to_string());
    let value = err.value(py);
    let set = || -> PyResult<()> {
        value.setattr("path", e.path.to_string_lossy().into_owned())?;
        value.setattr("line", e.line())?;
        value.setattr("column", e.column())?;
        value.setattr("message", e.message.clone())?;
        Ok(())
    };
    match set() {
        Ok(()) => err,
        Err(other) => other,
    }
}

/// A bad setting or argument.
pub(crate) fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}
