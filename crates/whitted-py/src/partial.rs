//! `Partial`: some film tiles of one render, to be merged by adding their sums and developed.
//!
//! This wraps `whitted_cli::partial::Partial`, the same type `whitted render --tile I/N` writes, so
//! the Python (Dask) path and the batch-farm path merge identically. It pickles to its `.wtile`
//! bytes.

use crate::error::value_error;
use crate::image;
use numpy::ndarray::{Array2, Array3};
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyTuple};
use whitted_cli::partial;

/// Rendered tiles of one image: `merge` them, then `develop` the image.
#[pyclass(module = "whitted._whitted", name = "Partial", frozen)]
pub(crate) struct PyPartial {
    pub(crate) inner: partial::Partial,
}

#[pymethods]
impl PyPartial {
    /// Parses the `.wtile` format (what `to_bytes` and `whitted render --tile` write).
    #[staticmethod]
    fn from_bytes(py: Python<'_>, data: &[u8]) -> PyResult<PyPartial> {
        let inner = py
            .detach(|| partial::Partial::from_bytes(data))
            .map_err(value_error)?;
        Ok(PyPartial { inner })
    }

    /// The `.wtile` bytes.
    fn to_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let bytes = py.detach(|| self.inner.to_bytes());
        PyBytes::new(py, &bytes)
    }

    /// A partial holding both `self`'s and `other`'s tiles (parts of one render only).
    fn merge(&self, py: Python<'_>, other: &PyPartial) -> PyResult<PyPartial> {
        let mut inner = self.inner.clone();
        py.detach(|| inner.merge(other.inner.clone()))
            .map_err(value_error)?;
        Ok(PyPartial { inner })
    }

    /// One partial holding the tiles of all `parts` (of one render), copied once.
    #[staticmethod]
    fn merge_all(py: Python<'_>, parts: Vec<PyRef<'_, PyPartial>>) -> PyResult<PyPartial> {
        let inners: Vec<partial::Partial> = parts.iter().map(|p| p.inner.clone()).collect();
        let inner = py
            .detach(|| partial::Partial::merge_all(inners))
            .map_err(value_error)?;
        Ok(PyPartial { inner })
    }

    /// Image width and height.
    #[getter]
    fn size(&self) -> (u32, u32) {
        (self.inner.width, self.inner.height)
    }

    /// The tiles' pixel rectangles `(x0, y0, x1, y1)`, in the order they were merged.
    #[getter]
    fn rects(&self) -> Vec<(u32, u32, u32, u32)> {
        self.inner
            .tiles
            .iter()
            .map(|t| (t.rect.x0, t.rect.y0, t.rect.x1, t.rect.y1))
            .collect()
    }

    /// The full-image sums (Σw·L as (H, W, 3), Σw as (H, W)) of a complete set of tiles, as
    /// float64: the film's 64-bit fixed-point sums divided by `FIXED_POINT_ONE` (2³²), which is
    /// exact for every sum below 2²¹.
    fn sums<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let (ws, w_sum) = py
            .detach(|| {
                self.inner.full_film().map(|full| {
                    let one = whitted_core::film::FIXED_POINT_ONE;
                    let ws: Vec<f64> = full
                        .weighted_sum
                        .iter()
                        .flatten()
                        .map(|&v| v as f64 / one)
                        .collect();
                    let w_sum: Vec<f64> = full.weight_sum.iter().map(|&v| v as f64 / one).collect();
                    (ws, w_sum)
                })
            })
            .map_err(value_error)?;
        let (h, w) = (self.inner.height as usize, self.inner.width as usize);
        let a = Array3::from_shape_vec((h, w, 3), ws).map_err(|e| value_error(e.to_string()))?;
        let b = Array2::from_shape_vec((h, w), w_sum).map_err(|e| value_error(e.to_string()))?;
        Ok((a.into_pyarray(py).into_any(), b.into_pyarray(py).into_any()))
    }

    /// The developed image: `(color, aovs, ray_counts)`; every pixel must be covered once.
    fn develop<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        let (img, stats) = py.detach(|| self.inner.develop()).map_err(value_error)?;
        image::to_py(py, img, stats)
    }

    /// The pixels of `rect = (x0, y0, x1, y1)` alone, as `develop` gives them for the whole
    /// image: `(color, aovs, ray_counts)` of the region's size. The partial must hold every tile
    /// whose sums reach into the region (for a tile, itself and its `Scene.halo` rendered apart), and each
    /// pixel of it exactly once; the ray counts are those of the tiles inside the region.
    fn develop_region<'py>(
        &self,
        py: Python<'py>,
        rect: (u32, u32, u32, u32),
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        let (x0, y0, x1, y1) = rect;
        let rect = whitted_core::TileRect { x0, y0, x1, y1 };
        let (img, stats) = py
            .detach(|| self.inner.develop_region(rect))
            .map_err(value_error)?;
        image::to_py(py, img, stats)
    }

    /// The bytes the tiles hold (their sums and output variables), so that Dask's memory
    /// accounting, which asks `sys.getsizeof`, sees what a partial weighs.
    fn __sizeof__(&self) -> usize {
        std::mem::size_of::<Self>() + self.inner.heap_bytes()
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let ctor = py.get_type::<PyPartial>().getattr("from_bytes")?;
        let bytes = slf.get().to_bytes(py);
        PyTuple::new(py, [ctor.into_any(), PyTuple::new(py, [bytes])?.into_any()])
    }

    fn __repr__(&self) -> String {
        format!(
            "Partial({}x{}, {} tiles)",
            self.inner.width,
            self.inner.height,
            self.inner.tiles.len()
        )
    }
}
