//! `dgor_gpu.Refiner`: a device, the compiled kernels and the weights, refining numpy frames
//! with the GIL released.

use std::path::PathBuf;
use std::str::FromStr;
use std::sync::Mutex;

use dgor_gpu::{create_device, AdapterSelection, DepthKind, Frame, GpuContext, RefinerOptions};
use dgor_gpu::{Precision, Resolution, Weights};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use crate::arrays::{left_image, map_array, map_values, MapValues};
use crate::errors::to_py;

/// The engine and the device it owns. The device outlives every use: the Refiner holds it.
struct Engine {
    refiner: dgor_gpu::Refiner,
    context: GpuContext,
}

/// Refines stereo disparity with DGORNet on one GPU adapter (lavapipe on a plain CPU).
///
/// Creating it picks the adapter and compiles the kernels (seconds on lavapipe); the first frame
/// of each size plans its buffers, later frames of that size reuse them. Calls from several
/// threads are served one at a time; the GIL is released while the GPU works.
#[pyclass(module = "dgor_gpu", name = "Refiner")]
pub struct Refiner {
    engine: Mutex<Engine>,
    adapter: String,
    /// What the Refiner runs, read without waiting for a refine in progress.
    precision: Precision,
    fallback: Option<String>,
}

/// The refined maps of one frame, each `float32 [H, W]`.
#[pyclass(module = "dgor_gpu", name = "Refined", frozen)]
pub struct Refined {
    /// Refined disparity in pixels.
    #[pyo3(get)]
    disparity: Py<PyAny>,
    /// "Stereo not trusted", `1 − W`: the share of the result not taken from the stereo (1 where
    /// the coarse disparity was invalid); high at occlusions, not a calibrated probability.
    #[pyo3(get)]
    occlusion: Py<PyAny>,
    /// Refined inverse depth, in disparity units.
    #[pyo3(get)]
    inverse_depth: Py<PyAny>,
}

#[pymethods]
impl Refined {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let shape = self.disparity.bind(py).getattr("shape")?;
        Ok(format!("Refined(shape={})", shape.repr()?))
    }
}

/// Parses the `precision` argument: "f32" or "f16" (case and surrounding blanks ignored, as for
/// `resolution`).
fn parse_precision(text: &str) -> PyResult<Precision> {
    match text.trim().to_ascii_lowercase().as_str() {
        "f32" => Ok(Precision::F32),
        "f16" => Ok(Precision::F16),
        _ => Err(PyValueError::new_err(format!(
            "precision must be \"f32\" or \"f16\", got {text:?}"
        ))),
    }
}

fn same_size(name: &str, map: &MapValues, width: usize, height: usize) -> PyResult<()> {
    if (map.height, map.width) == (height, width) {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!(
            "{name} is {}×{} (H×W) but left is {height}×{width}",
            map.height, map.width
        )))
    }
}

#[pymethods]
impl Refiner {
    /// `weights`: a safetensors checkpoint (None: the built-in weights). `adapter`: a name
    /// substring or an index from `devices()` (None: `DGOR_ADAPTER`, else the best adapter).
    /// `resolution`: "full" or "half" (the network at half resolution, about 4× faster).
    /// `precision`: "f32" or "f16" (the OPM's activations and weights in f16; where the device
    /// or the weights cannot run it, f32 runs and `precision_fallback` says why).
    #[new]
    #[pyo3(signature = (weights = None, adapter = None, resolution = "full", precision = "f32"))]
    fn new(
        py: Python<'_>,
        weights: Option<PathBuf>,
        adapter: Option<String>,
        resolution: &str,
        precision: &str,
    ) -> PyResult<Self> {
        let resolution = Resolution::from_str(resolution)
            .map_err(|e| PyValueError::new_err(format!("resolution: {e}")))?;
        let precision = parse_precision(precision)?;
        let selection = adapter
            .as_deref()
            .map(AdapterSelection::parse)
            .unwrap_or_default();
        let engine = py
            .detach(|| {
                let weights = match &weights {
                    Some(path) => Weights::from_file(path)?,
                    None => Weights::from_bytes(dgor_gpu::default_weights::DEFAULT_WEIGHTS)?,
                };
                let context = create_device(&selection)?;
                let options = RefinerOptions {
                    resolution,
                    precision,
                    cooperative_tile: context.cooperative_tile,
                    ..RefinerOptions::default()
                };
                let refiner =
                    dgor_gpu::Refiner::new(&context.device, &context.queue, &weights, options)?;
                Ok(Engine { refiner, context })
            })
            .map_err(to_py)?;
        let adapter = engine.context.info.name.clone();
        let precision = engine.refiner.precision();
        let fallback = engine.refiner.precision_fallback().map(str::to_string);
        Ok(Self {
            engine: Mutex::new(engine),
            adapter,
            precision,
            fallback,
        })
    }

    /// The adapter this Refiner runs on.
    #[getter]
    fn adapter(&self) -> &str {
        &self.adapter
    }

    /// The precision the network runs: "f32" or "f16" (f32 where "f16" was asked for and
    /// cannot run here).
    #[getter]
    fn precision(&self) -> String {
        self.precision.to_string()
    }

    /// Why f32 runs although "f16" was asked for, in one line; None where the Refiner runs the
    /// precision it was given.
    #[getter]
    fn precision_fallback(&self) -> Option<&str> {
        self.fallback.as_deref()
    }

    /// Refines one frame.
    ///
    /// `left`: uint8, uint16 or float32 in [0, 1], shaped [H, W, 3], [H, W, 4] or [H, W].
    /// `disparity`, `depth`: float32 or float64 [H, W]; NaN, ±inf and values ≤ 0 are invalid.
    /// `depth_kind`: "depth" (depth up to scale and shift) or "inverse" (inverse depth).
    #[pyo3(signature = (left, disparity, depth, depth_kind = "depth"))]
    fn refine(
        &self,
        py: Python<'_>,
        left: &Bound<'_, PyAny>,
        disparity: &Bound<'_, PyAny>,
        depth: &Bound<'_, PyAny>,
        depth_kind: &str,
    ) -> PyResult<Refined> {
        let depth_kind = DepthKind::from_str(depth_kind).map_err(|_| {
            PyValueError::new_err(format!(
                "depth_kind must be \"depth\" or \"inverse\", got {depth_kind:?}"
            ))
        })?;
        let left = left_image(left)?;
        let disparity = map_values("disparity", disparity)?;
        let depth = map_values("depth", depth)?;
        same_size("disparity", &disparity, left.width, left.height)?;
        same_size("depth", &depth, left.width, left.height)?;
        let refined = py
            .detach(|| {
                let mut engine = self
                    .engine
                    .lock()
                    .map_err(|_| "a previous refine panicked; create a new Refiner")?;
                let frame = Frame {
                    width: left.width,
                    height: left.height,
                    rgb: &left.rgb,
                    disparity: &disparity.values,
                    depth: &depth.values,
                    depth_kind,
                };
                Ok(engine.refiner.refine(&frame))
            })
            .map_err(|poisoned: &str| PyRuntimeError::new_err(poisoned))?
            .map_err(to_py)?;
        let (h, w) = (refined.height, refined.width);
        Ok(Refined {
            disparity: map_array(py, h, w, refined.refined_disparity)?.unbind(),
            occlusion: map_array(py, h, w, refined.occlusion)?.unbind(),
            inverse_depth: map_array(py, h, w, refined.refined_inverse_depth)?.unbind(),
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Refiner(adapter={:?}, precision={:?})",
            self.adapter,
            self.precision.to_string()
        )
    }
}
