//! numpy arrays in: the left image and the maps, checked and copied into the row-major `f32`
//! layout of [`dgor_gpu::Frame`], whatever their strides; and `f32` maps out.

use numpy::{Element, PyArray1, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

/// An array's shape and values in row-major (C) order, copied whatever its strides.
struct Values<T> {
    shape: Vec<usize>,
    values: Vec<T>,
}

/// The array as `T`, or `None` when it is not an array of that dtype.
fn values_of<T: Element + Copy>(array: &Bound<'_, PyAny>) -> Option<Values<T>> {
    let readonly = array.extract::<PyReadonlyArrayDyn<'_, T>>().ok()?;
    let view = readonly.as_array();
    let values = match view.as_slice() {
        Some(contiguous) => contiguous.to_vec(),
        // Fortran order, slices, negative strides: `iter` walks the logical (row-major) order.
        None => view.iter().copied().collect(),
    };
    Some(Values {
        shape: readonly.shape().to_vec(),
        values,
    })
}

/// "a float64 array of shape (3, 4)" or "a list", for error messages.
fn describe(object: &Bound<'_, PyAny>) -> String {
    match object.cast::<numpy::PyUntypedArray>() {
        Ok(array) => format!(
            "a {} array of shape {:?}",
            array
                .dtype()
                .str()
                .map(|s| s.to_string())
                .unwrap_or_else(|_| "?".into()),
            array.shape()
        ),
        Err(_) => format!(
            "a {}",
            object
                .get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_else(|_| "?".into())
        ),
    }
}

fn require_array(name: &str, object: &Bound<'_, PyAny>) -> PyResult<()> {
    if object.cast::<numpy::PyUntypedArray>().is_ok() {
        Ok(())
    } else {
        Err(PyTypeError::new_err(format!(
            "{name} must be a numpy array, got {}",
            describe(object)
        )))
    }
}

/// A `height × width` frame's left image as interleaved RGB in `[0, 1]` (docs/MODEL.md §1).
pub struct LeftImage {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<f32>,
}

/// `left`: `uint8` (÷ 255), `uint16` (÷ 65535) or `float32` already in `[0, 1]`, shaped
/// `[H, W, 3]`, `[H, W, 4]` (alpha dropped) or `[H, W]` (grey, replicated).
pub fn left_image(object: &Bound<'_, PyAny>) -> PyResult<LeftImage> {
    require_array("left", object)?;
    let (shape, rgb_values) = if let Some(v) = values_of::<u8>(object) {
        (v.shape, scaled(&v.values, 255.0))
    } else if let Some(v) = values_of::<u16>(object) {
        (v.shape, scaled(&v.values, 65535.0))
    } else if let Some(v) = values_of::<f32>(object) {
        if let Some(bad) = v.values.iter().find(|x| !(0.0..=1.0).contains(*x)) {
            return Err(PyValueError::new_err(format!(
                "left is float32 with a value {bad} outside [0, 1]; float images must be scaled \
                 to [0, 1] (8-bit codes ÷ 255, 16-bit ÷ 65535)"
            )));
        }
        (v.shape, v.values)
    } else {
        return Err(PyValueError::new_err(format!(
            "left must be uint8, uint16 or float32, got {}",
            describe(object)
        )));
    };
    let (height, width, channels) = match shape[..] {
        [h, w] => (h, w, 1),
        [h, w, c @ (3 | 4)] => (h, w, c),
        _ => {
            return Err(PyValueError::new_err(format!(
                "left must be shaped [H, W, 3], [H, W, 4] or [H, W], got {}",
                describe(object)
            )))
        }
    };
    let rgb = match channels {
        1 => rgb_values.iter().flat_map(|&g| [g, g, g]).collect(),
        3 => rgb_values,
        _ => rgb_values
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect(),
    };
    Ok(LeftImage { width, height, rgb })
}

fn scaled<T: Copy + Into<f32>>(codes: &[T], max: f32) -> Vec<f32> {
    codes.iter().map(|&c| c.into() / max).collect()
}

/// A `height × width` map as `f32`: `float32` as is, `float64` rounded.
pub struct MapValues {
    pub width: usize,
    pub height: usize,
    pub values: Vec<f32>,
}

/// `name` (for messages): a 2-D `float32` or `float64` array.
pub fn map_values(name: &str, object: &Bound<'_, PyAny>) -> PyResult<MapValues> {
    require_array(name, object)?;
    let values = if let Some(v) = values_of::<f32>(object) {
        v
    } else if let Some(v) = values_of::<f64>(object) {
        Values {
            shape: v.shape,
            values: v.values.iter().map(|&x| x as f32).collect(),
        }
    } else {
        return Err(PyValueError::new_err(format!(
            "{name} must be float32 or float64, got {}",
            describe(object)
        )));
    };
    match values.shape[..] {
        [height, width] => Ok(MapValues {
            width,
            height,
            values: values.values,
        }),
        _ => Err(PyValueError::new_err(format!(
            "{name} must be 2-D [H, W], got {}",
            describe(object)
        ))),
    }
}

/// A new `float32` numpy array `[height, width]` holding `values`.
pub fn map_array<'py>(
    py: Python<'py>,
    height: usize,
    width: usize,
    values: Vec<f32>,
) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_vec(py, values)
        .reshape([height, width])?
        .into_any())
}
