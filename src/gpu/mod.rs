//! The GPU engine: device selection, kernels, per-size plans, readback and the [`Refiner`].

pub mod device;
pub mod gpu_frame;
pub mod kernels;
pub mod plan;
pub mod readback;
pub mod refiner;
pub mod resources;
pub mod upload;
pub mod weights;

pub use device::{create_device, AdapterSelection, GpuContext};
pub use gpu_frame::{GpuFrame, GpuMap, RefinedTextures};
pub use plan::{BandOptions, ConvAlgorithm};
pub use refiner::{Refiner, RefinerOptions};
