//! `whitted.Image`: a render's pixels (linear RGB), its ray counts and how long it took.

use crate::convert::{array_image, image_array};
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use std::path::PathBuf;
use std::sync::OnceLock;
use whitted::io::{ImageFormat, WriteError, write_image};
use whitted::render::RayStats;
use whitted::sampling::Image as Film;

/// A rendered image.
///
/// ``array`` is its pixels as a numpy ``float32`` array of shape (height, width, 3), linear
/// RGB, row 0 at the top (the values the CLI writes to ``.pfm`` and ``.exr``). ``save``
/// writes ``.png``, ``.ppm`` (8-bit sRGB) or ``.exr``, ``.pfm`` (32-bit float, linear), and
/// in Jupyter the image shows itself (``_repr_png_``, sRGB).
#[pyclass(module = "whitted", name = "Image", frozen)]
pub struct PyImage {
    film: Film,
    stats: RayStats,
    elapsed: f64,
    /// The one array `array` hands out, made on first use; `save` writes what it holds.
    array: OnceLock<Py<PyAny>>,
}

impl PyImage {
    pub fn new(film: Film, stats: RayStats, elapsed: f64) -> Self {
        PyImage {
            film,
            stats,
            elapsed,
            array: OnceLock::new(),
        }
    }

    /// The pixels as they are now: the array's, if it was handed out (and maybe changed).
    fn current(&self, py: Python<'_>) -> PyResult<std::borrow::Cow<'_, Film>> {
        match self.array.get() {
            Some(a) => Ok(std::borrow::Cow::Owned(array_image(a.bind(py))?)),
            None => Ok(std::borrow::Cow::Borrowed(&self.film)),
        }
    }
}

/// Ray counts as a dict (the CLI's summary line and `whitted explain`'s `stats`).
pub fn stats_dict<'py>(
    py: Python<'py>,
    s: &RayStats,
    elapsed: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("primary", s.primary)?;
    d.set_item("shadow", s.shadow)?;
    d.set_item("reflected", s.reflected)?;
    d.set_item("refracted", s.refracted)?;
    d.set_item("total", s.total_rays())?;
    d.set_item("primitive_tests", s.traversal.primitive_tests)?;
    d.set_item("node_tests", s.traversal.nodes)?;
    if let Some(t) = elapsed {
        d.set_item("seconds", t)?;
    }
    Ok(d)
}

pub fn write_error(e: WriteError) -> PyErr {
    match e {
        WriteError::UnknownFormat(_) | WriteError::Encode { .. } | WriteError::SameFile { .. } => {
            PyValueError::new_err(e.to_string())
        }
        WriteError::Io { .. } => PyOSError::new_err(e.to_string()),
    }
}

#[pymethods]
impl PyImage {
    /// Width in pixels.
    #[getter]
    fn width(&self) -> u32 {
        self.film.width
    }

    /// Height in pixels.
    #[getter]
    fn height(&self) -> u32 {
        self.film.height
    }

    /// The pixels: a numpy float32 array of shape (height, width, 3), linear RGB, row 0 at
    /// the top. The same array every time; changes to it are what ``save`` writes.
    #[getter]
    fn array(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        if let Some(a) = self.array.get() {
            return Ok(a.clone_ref(py));
        }
        let a = image_array(py, &self.film)?.unbind();
        Ok(self.array.get_or_init(|| a).clone_ref(py))
    }

    /// The render's ray counts: primary, shadow, reflected, refracted, total,
    /// primitive_tests, node_tests, and seconds (the render's own time, as the CLI reports it).
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        stats_dict(py, &self.stats, Some(self.elapsed))
    }

    /// Writes the image; the format follows the extension: .png, .ppm (8-bit sRGB,
    /// clamped) or .exr, .pfm (32-bit float, linear). The file is replaced atomically.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        ImageFormat::from_path(&path).map_err(write_error)?;
        let film = self.current(py)?;
        py.detach(|| write_image(&path, &film)).map_err(write_error)
    }

    /// The image as PNG bytes (8-bit sRGB), which Jupyter shows inline.
    fn _repr_png_<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let film = self.current(py)?;
        let png = whitted::io::image_out::encode(&film, ImageFormat::Png).map_err(write_error)?;
        Ok(PyBytes::new(py, &png))
    }

    fn __repr__(&self) -> String {
        format!(
            "<whitted.Image {}x{}, {} rays in {:.3} s>",
            self.film.width,
            self.film.height,
            self.stats.total_rays(),
            self.elapsed
        )
    }
}
