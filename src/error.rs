//! The crate's one error type: every fallible public function returns [`Result`].

use std::path::PathBuf;

/// Everything that can go wrong in dgor-gpu, from a bad checkpoint to a lost device.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
    /// A file's contents break its format: corrupt, truncated, unsupported or too large.
    #[error("{}: {reason}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// The bytes are not a safetensors file at all.
    #[error("not a valid safetensors checkpoint: {0}")]
    Checkpoint(String),
    /// A tensor the model needs is absent.
    #[error("checkpoint is missing tensor `{name}`")]
    MissingTensor {
        /// The state_dict key.
        name: String,
    },
    /// A tensor has the wrong shape.
    #[error("tensor `{name}` has shape {got:?}, expected {expected:?}")]
    ShapeMismatch {
        /// The state_dict key.
        name: String,
        /// The shape docs/MODEL.md requires.
        expected: Vec<usize>,
        /// The shape in the file.
        got: Vec<usize>,
    },
    /// A tensor is stored in a dtype we do not convert.
    #[error("tensor `{name}` has dtype {dtype}, expected F32, F16 or BF16")]
    UnsupportedDtype {
        /// The state_dict key.
        name: String,
        /// The dtype in the file.
        dtype: String,
    },
    /// A tensor holds NaN or infinite values, or a BatchNorm variance is negative.
    #[error("tensor `{name}` is invalid: {reason}")]
    InvalidTensor {
        /// The state_dict key.
        name: String,
        /// Why.
        reason: String,
    },
    /// A `dgornet.*` metadata entry does not parse or has an unsupported value.
    #[error("checkpoint metadata `{key}` is invalid: {reason}")]
    Metadata {
        /// The metadata key.
        key: String,
        /// Why.
        reason: String,
    },
    /// The caller's inputs are inconsistent (sizes, lengths).
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// A map has no valid pixel, so it cannot be normalised (docs/MODEL.md §2).
    #[error("{what} has no valid pixel (all are NaN, infinite or <= 0)")]
    NoValidPixels {
        /// Which map.
        what: &'static str,
    },
    /// The device cannot run this frame or option: a limit (binding size, texture size,
    /// workgroups per dimension) is too small, or a required feature (subgroups) is missing.
    #[error("the device cannot run this: {0}")]
    DeviceLimit(String),
    /// No suitable GPU adapter was found.
    #[error("no usable Vulkan adapter: {0}")]
    NoAdapter(String),
    /// The device refused or lost the work: validation, out of memory, device loss.
    #[error("GPU error during {context}: {message}")]
    Gpu {
        /// What we were doing.
        context: String,
        /// What wgpu said.
        message: String,
    },
}

/// `Result` with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
