//! The GPU engine: device selection, kernels, per-size plans, readback and the [`Refiner`].
//!
//! The submodules are private; what a host needs is re-exported here (and at the crate root),
//! and what tests of the internals need is in [`crate::low_level`].

mod device;
mod gpu_frame;
pub(crate) mod kernels;
pub mod lavapipe;
pub(crate) mod plan;
mod precision;
pub(crate) mod readback;
mod refiner;
mod resources;
pub(crate) mod selection;
pub(crate) mod subgroups;
mod upload;
mod weights;

pub use device::{
    cooperative_matrix_requestable, cooperative_matrix_unavailable, cooperative_tile,
    cooperative_tile_edges, create_device, list_adapters, pick_adapter, AdapterSelection,
    GpuContext, ADAPTER_ENV, COOPERATIVE_MATRIX_FEATURES, OPTIONAL_FEATURES,
};
pub use gpu_frame::{GpuFrame, GpuMap, OutputTexture, RefinedTextures, LEFT_FORMATS};
pub use kernels::storage::StorageWords;
pub use plan::{BandOptions, ConvAlgorithm, PlanSummary};
pub use precision::Precision;
pub use refiner::{Refiner, RefinerOptions, Resolution};
pub use subgroups::{Measured, Subgroups, Unsupported, BROADCAST_LANES};
