//! How `dgor_gpu::Error` reaches Python: bad inputs and bad files as `ValueError` or `OSError`,
//! everything the device refuses as `dgor_gpu.DeviceError`.

use dgor_gpu::Error;
use pyo3::create_exception;
use pyo3::exceptions::{
    PyFileNotFoundError, PyIsADirectoryError, PyOSError, PyPermissionError, PyRuntimeError,
    PyValueError,
};
use pyo3::PyErr;

create_exception!(
    _native,
    DeviceError,
    PyRuntimeError,
    "The GPU adapter cannot run the work: none found, a device limit, or the device refused or lost it."
);

/// Converts an engine error into the Python exception a caller would expect.
pub fn to_py(error: Error) -> PyErr {
    let message = error.to_string();
    match error {
        Error::Io { source, .. } => match source.kind() {
            std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(message),
            std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(message),
            std::io::ErrorKind::IsADirectory => PyIsADirectoryError::new_err(message),
            _ => PyOSError::new_err(message),
        },
        Error::InvalidInput(_)
        | Error::NoValidPixels { .. }
        | Error::Format { .. }
        | Error::Checkpoint(_)
        | Error::MissingTensor { .. }
        | Error::ShapeMismatch { .. }
        | Error::UnsupportedDtype { .. }
        | Error::InvalidTensor { .. }
        | Error::Metadata { .. } => PyValueError::new_err(message),
        Error::DeviceLimit(_) | Error::NoAdapter(_) | Error::Gpu { .. } => {
            DeviceError::new_err(message)
        }
        // A variant added later: still a RuntimeError, as DeviceError is.
        _ => PyRuntimeError::new_err(message),
    }
}
