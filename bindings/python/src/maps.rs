//! `read_map`, `read_left`, `read_q_matrix` and `write_map`: the CLI's readers and atomic
//! writers, for Python.

use std::path::PathBuf;

use dgor_gpu::io::{self, Limits, MapOptions, OutputFormat};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::arrays::{map_array, map_values};
use crate::errors::to_py;

/// Reads a single-channel map (disparity, depth) as `float32 [H, W]`, as the CLI does.
///
/// The format comes from the content. PNG maps store `value × png_scale` as integers (KITTI
/// disparity: 256) and need `png_scale`.
#[pyfunction]
#[pyo3(signature = (path, png_scale = None))]
pub fn read_map(
    py: Python<'_>,
    path: PathBuf,
    png_scale: Option<f32>,
) -> PyResult<Bound<'_, PyAny>> {
    let options = MapOptions {
        png_scale,
        limits: Limits::default(),
    };
    let map = py.detach(|| io::read_map(&path, &options)).map_err(to_py)?;
    map_array(py, map.height, map.width, map.values)
}

/// Reads a left image (PNG, JPEG or TIFF; 8 or 16 bit; grey, RGB or RGBA) as `float32
/// [H, W, 3]` in `[0, 1]`, exactly as the CLI feeds it to the network.
#[pyfunction]
pub fn read_left(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyAny>> {
    let image = py
        .detach(|| io::read_left(&path, &Limits::default()))
        .map_err(to_py)?;
    Ok(PyArray1::from_vec(py, image.rgb)
        .reshape([image.height, image.width, 3])?
        .into_any())
}

/// Reads OpenCV's 4×4 reprojection matrix `Q` as `float64 [4, 4]`, from what
/// `cv2.FileStorage(path, cv2.FILE_STORAGE_WRITE).write("Q", Q)` saves (YAML or XML) or from 16
/// bare numbers, as `dgor-gpu refine --q-matrix` does.
#[pyfunction]
pub fn read_q_matrix(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyAny>> {
    let q = py.detach(|| io::read_q_matrix(&path)).map_err(to_py)?;
    let values: Vec<f64> = q.iter().flatten().copied().collect();
    Ok(PyArray1::from_vec(py, values).reshape([4, 4])?.into_any())
}

/// Writes a `float32`/`float64 [H, W]` map as OpenEXR (`.exr`, 32-bit float) or PFM (`.pfm`),
/// through a temporary file renamed into place: a crash never leaves half a file, and an
/// existing file is replaced whole.
#[pyfunction]
pub fn write_map(py: Python<'_>, path: PathBuf, array: &Bound<'_, PyAny>) -> PyResult<()> {
    let map = map_values("array", array)?;
    let format = OutputFormat::from_path(&path, &[OutputFormat::Exr, OutputFormat::Pfm])
        .map_err(|reason| PyValueError::new_err(format!("{}: {reason}", path.display())))?;
    py.detach(|| {
        let bytes = format
            .encode(map.width, map.height, &map.values)
            .map_err(|reason| dgor_gpu::Error::Format {
                path: path.clone(),
                reason,
            })?;
        io::write_atomic(&path, &bytes)
    })
    .map_err(to_py)
}
