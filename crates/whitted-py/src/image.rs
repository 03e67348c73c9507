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
use whitted_core::{Image, RayStats, Rgb};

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
    let color = rgb(Rgb::into_flat(image.color))?.into_pyarray(py);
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
        aovs.set_item("albedo", rgb(Rgb::into_flat(a))?.into_pyarray(py))?;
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

/// Raises `MemoryError` ("`what` needs about … of memory but … are available") when `need`
/// bytes do not fit in the memory this process may still take.
#[pyfunction]
pub(crate) fn check_memory(need: u64, what: &str) -> PyResult<()> {
    whitted_cli::flags::check_memory_bytes(need, what)
        .map_err(pyo3::exceptions::PyMemoryError::new_err)
}

/// [`to_py`]'s three values back into an image of `cfg`'s size and output variables: what
/// `whitted render --dask` gets from the cluster (`whitted.distributed.render_developed`).
/// Every array must have the shape and type `to_py` gives it.
pub(crate) fn from_py(
    cfg: &whitted_core::RenderConfig,
    developed: &Bound<'_, PyAny>,
) -> PyResult<(Image, RayStats)> {
    use numpy::{Element, PyReadonlyArrayDyn};
    let (color, aovs, stats): (Bound<'_, PyAny>, Bound<'_, PyDict>, Bound<'_, PyDict>) =
        developed.extract()?;
    let (h, w) = (cfg.height as usize, cfg.width as usize);
    // The values of an array of shape (H, W) or (H, W, channels), in order.
    fn values<T: Element + Copy>(
        a: &Bound<'_, PyAny>,
        name: &str,
        shape: &[usize],
    ) -> PyResult<Vec<T>> {
        let a: PyReadonlyArrayDyn<'_, T> = a.extract().map_err(|_| {
            value_error(format!(
                "the developed `{name}` is not an array of the expected type"
            ))
        })?;
        if a.shape() != shape {
            return Err(value_error(format!(
                "the developed `{name}` has shape {:?}; expected {shape:?}",
                a.shape()
            )));
        }
        Ok(a.as_array().iter().copied().collect())
    }
    let triples =
        |v: Vec<f32>| -> Vec<[f32; 3]> { v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect() };
    let aov = |name: &str| -> PyResult<Bound<'_, PyAny>> {
        aovs.get_item(name)?
            .ok_or_else(|| value_error(format!("the developed image lacks `{name}`")))
    };
    let a = cfg.aovs;
    let image = Image {
        width: cfg.width,
        height: cfg.height,
        color: triples(values(&color, "color", &[h, w, 3])?)
            .into_iter()
            .map(|[r, g, b]| whitted_core::Rgb::new(r, g, b))
            .collect(),
        depth: a
            .depth
            .then(|| values(&aov("depth")?, "depth", &[h, w]))
            .transpose()?,
        normal: a
            .normal
            .then(|| values(&aov("normal")?, "normal", &[h, w, 3]))
            .transpose()?
            .map(|v| {
                triples(v)
                    .into_iter()
                    .map(whitted_core::Vec3::from_array)
                    .collect()
            }),
        albedo: a
            .albedo
            .then(|| values(&aov("albedo")?, "albedo", &[h, w, 3]))
            .transpose()?
            .map(|v| {
                triples(v)
                    .into_iter()
                    .map(|[r, g, b]| whitted_core::Rgb::new(r, g, b))
                    .collect()
            }),
        rays: a
            .rays
            .then(|| values(&aov("rays")?, "rays", &[h, w]))
            .transpose()?,
        samples: a
            .samples
            .then(|| values(&aov("samples")?, "samples", &[h, w]))
            .transpose()?,
        ao: a
            .ao
            .then(|| values(&aov("ao")?, "ao", &[h, w]))
            .transpose()?,
    };
    let count = |kind: &str| -> PyResult<u64> {
        Ok(match stats.get_item(kind)? {
            Some(v) => v.extract()?,
            None => 0,
        })
    };
    let stats = RayStats {
        camera: count("camera")?,
        shadow: count("shadow")?,
        reflection: count("reflection")?,
        refraction: count("refraction")?,
    };
    Ok((image, stats))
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
    map_values(py, img, whitted_cli::image_io::srgb8)
}

/// 8-bit sRGB `codes` (an (H, W, 3) uint8 array) as linear values, float32: through the same
/// 256-entry table of the exact curve as 8-bit textures, so that `to_srgb8` gives the codes back.
#[pyfunction]
pub(crate) fn from_srgb8<'py>(
    py: Python<'py>,
    codes: PyReadonlyArray3<'py, u8>,
) -> PyResult<Bound<'py, PyAny>> {
    let table = whitted_core::texture::image::srgb8_table();
    map_values(py, codes, |c| table[c as usize])
}

/// A new array of `a`'s shape holding `f` of each of its values, computed with the GIL released.
fn map_values<'py, T: numpy::Element + Copy + Sync, U: numpy::Element + Send>(
    py: Python<'py>,
    a: PyReadonlyArray3<'py, T>,
    f: impl Fn(T) -> U + Sync,
) -> PyResult<Bound<'py, PyAny>> {
    let shape = a.shape().to_vec();
    let data = a.as_slice().map_err(|e| value_error(e.to_string()))?;
    let out: Vec<U> = py.detach(|| data.iter().map(|&v| f(v)).collect());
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
