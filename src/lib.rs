//! dgor-gpu refines stereo-laparoscopy disparity with DGORNet, in WGSL compute shaders on wgpu.

pub mod cpu;
pub mod error;
pub mod frame;
pub mod model;
pub mod pointcloud;
pub mod preprocess;
pub mod weights;

pub use error::{Error, Result};
pub use frame::{DepthKind, Frame, Refined};
pub use model::ModelConfig;
pub use weights::Weights;
pub mod gpu;
pub use gpu::{BandOptions, ConvAlgorithm, Refiner, RefinerOptions};
pub mod default_weights;
pub mod io;
pub mod metrics;
