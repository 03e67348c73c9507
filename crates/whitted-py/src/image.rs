//! Images between Rust and NumPy: developed renders out, arrays in for saving and encoding.
//!
//! Out: each buffer is built as one `Vec<f32>` (or `u32`) in row-major (H, W, C) order and moved
//! into NumPy (`IntoPyArray`), so the array's memory is the Rust allocation itself, freed by
//! NumPy. The colour is flattened from `Rgb` triples once on the Rust side; nothing is copied
//! across the boundary. In: arrays must be C-contiguous float32 (the Python layer converts).

use crate::error::value_error;
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use std::path::PathBuf;
use whitted_core::{Image, RayStats};

/// The developed colour as an (H, W, 3) float32 array, the AOVs as a dict of arrays, the ray
/// counts as a dict.
pub(crate) fn to_py<'py>(
    py: Python<'py>,
    image: Image,
    stats: RayStats,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>, Bound<'py, PyDict>)> {
    let (h, w) = (image.height as usize, image.width as usize);
    let shape_err = |e: numpy::ndarray::ShapeError| value_error(e.to_string());
    let rgb = |v: Vec<f32>| Array3::from_shape_vec((h, w, 3), v).map_err(shape_err);
    let gray = |v: Vec<f32>| Array2::from_shape_vec((h, w), v).map_err(shape_err);
    let color = rgb(image.color.iter().flat_map(|c| c.to_array()).collect())?.into_pyarray(py);
    let aovs = PyDict::new(py);
    if let Some(d) = image.depth {
        aovs.set_item("depth", gray(d)?.into_pyarray(py))?;
    }
    if let Some(n) = image.normal {
        aovs.set_item(
            "normal",
            rgb(n.iter().flat_map(|v| v.to_array()).collect())?.into_pyarray(py),
        )?;
    }
    if let Some(a) = image.albedo {
        aovs.set_item(
            "albedo",
            rgb(a.iter().flat_map(|c| c.to_array()).collect())?.into_pyarray(py),
        )?;
    }
    if let Some(r) = image.rays {
        aovs.set_item(
            "rays",
            Array2::from_shape_vec((h, w), r)
                .map_err(shape_err)?
                .into_pyarray(py),
        )?;
    }
    if let Some(n) = image.samples {
        aovs.set_item("samples", gray(n)?.into_pyarray(py))?;
    }
    if let Some(o) = image.ao {
        aovs.set_item("ao", gray(o)?.into_pyarray(py))?;
    }
    let s = PyDict::new(py);
    s.set_item("camera", stats.camera)?;
    s.set_item("shadow", stats.shadow)?;
    s.set_item("reflection", stats.reflection)?;
    s.set_item("refraction", stats.refraction)?;
    Ok((color.into_any(), aovs, s))
}

fn dims(img: &PyReadonlyArray3<'_, f32>) -> PyResult<(u32, u32)> {
    let shape = img.shape();
    if shape[2] != 3 || shape[0] == 0 || shape[1] == 0 {
        return Err(value_error(format!(
            "expected an image of shape (H, W, 3) with H, W > 0; got {shape:?}"
        )));
    }
    Ok((shape[1] as u32, shape[0] as u32))
}

/// Writes `img` (linear RGB, (H, W, 3) float32) to `path`: PNG (8-bit sRGB), EXR or PFM.
#[pyfunction]
#[pyo3(signature = (path, img, exr_float=false))]
pub(crate) fn save(
    py: Python<'_>,
    path: PathBuf,
    img: PyReadonlyArray3<'_, f32>,
    exr_float: bool,
) -> PyResult<()> {
    let (w, h) = dims(&img)?;
    let data = img.as_slice().map_err(|e| value_error(e.to_string()))?;
    py.detach(|| whitted_cli::image_io::save_rgb(&path, w, h, data, exr_float))
        .map_err(pyo3::exceptions::PyOSError::new_err)
}

/// Reads a PNG, EXR or PFM file as linear RGB, an (H, W, 3) float32 array.
#[pyfunction]
pub(crate) fn read(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyAny>> {
    let (w, h, data) = py
        .detach(|| whitted_cli::image_io::read_rgb(&path))
        .map_err(pyo3::exceptions::PyOSError::new_err)?;
    let arr = Array3::from_shape_vec((h as usize, w as usize, 3), data)
        .map_err(|e| value_error(e.to_string()))?;
    Ok(arr.into_pyarray(py).into_any())
}

/// The exact sRGB encoding of linear `img`, clamped and rounded: an (H, W, 3) uint8 array.
#[pyfunction]
pub(crate) fn to_srgb8<'py>(
    py: Python<'py>,
    img: PyReadonlyArray3<'py, f32>,
) -> PyResult<Bound<'py, PyAny>> {
    let shape = img.shape().to_vec();
    let data = img.as_slice().map_err(|e| value_error(e.to_string()))?;
    let out: Vec<u8> = py.detach(|| {
        data.iter()
            .map(|&v| whitted_cli::image_io::srgb8(v))
            .collect()
    });
    let arr = Array3::from_shape_vec((shape[0], shape[1], shape[2]), out)
        .map_err(|e| value_error(e.to_string()))?;
    Ok(arr.into_pyarray(py).into_any())
}

/// 8-bit sRGB `codes` (an (H, W, 3) uint8 array) as linear values, float32: through the same
/// 256-entry table of the exact curve as 8-bit textures, so that `to_srgb8` gives the codes back.
#[pyfunction]
pub(crate) fn from_srgb8<'py>(
    py: Python<'py>,
    codes: PyReadonlyArray3<'py, u8>,
) -> PyResult<Bound<'py, PyAny>> {
    let shape = codes.shape().to_vec();
    let data = codes.as_slice().map_err(|e| value_error(e.to_string()))?;
    let table = whitted_core::texture::image::srgb8_table();
    let out: Vec<f32> = py.detach(|| data.iter().map(|&c| table[c as usize]).collect());
    let arr = Array3::from_shape_vec((shape[0], shape[1], shape[2]), out)
        .map_err(|e| value_error(e.to_string()))?;
    Ok(arr.into_pyarray(py).into_any())
}

/// The PNG file (8-bit sRGB) of linear `img`, as bytes: what `save` writes to a .png.
#[pyfunction]
pub(crate) fn png_bytes<'py>(
    py: Python<'py>,
    img: PyReadonlyArray3<'py, f32>,
) -> PyResult<Bound<'py, PyBytes>> {
    let (w, h) = dims(&img)?;
    let data = img.as_slice().map_err(|e| value_error(e.to_string()))?;
    let bytes = py
        .detach(|| whitted_cli::image_io::png_bytes(w, h, data))
        .map_err(value_error)?;
    Ok(PyBytes::new(py, &bytes))
}
