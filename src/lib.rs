//! dgor-gpu refines stereo-laparoscopy disparity with DGORNet, in WGSL compute shaders on wgpu.
//!
//! A stereo network's coarse disparity is wrong where one camera cannot see what the other sees
//! (occlusions, tool edges, image borders). DGORNet predicts a per-pixel weight `M` on the stereo
//! value and a scale/shift (`K`, `B`) that aligns a monocular depth map, then fuses them:
//! `d̂ = K·d + B`, `ŝ = M·s + (1 − M)·d̂`. `docs/MODEL.md` defines every detail; this crate runs it
//! on any Vulkan device — a datacentre GPU, a laptop GPU, or Mesa's lavapipe on a plain CPU.
//!
//! # Refining frames in CPU memory
//!
//! ```no_run
//! use dgor_gpu::{create_device, AdapterSelection, DepthKind, Frame, Refiner, RefinerOptions, Weights};
//!
//! # fn main() -> dgor_gpu::Result<()> {
//! let weights = Weights::from_bytes(dgor_gpu::default_weights::DEFAULT_WEIGHTS)?;
//! let gpu = create_device(&AdapterSelection::Auto)?;
//! let mut refiner = Refiner::new(&gpu.device, &gpu.queue, &weights, RefinerOptions::default())?;
//! let (width, height) = (320, 256);
//! let rgb = vec![0.5f32; width * height * 3]; // interleaved RGB in [0, 1]
//! let disparity = vec![20.0f32; width * height]; // pixels; NaN/≤0 = invalid
//! let depth = vec![80.0f32; width * height]; // up to scale and shift
//! let frame = Frame { width, height, rgb: &rgb, disparity: &disparity, depth: &depth, depth_kind: DepthKind::Depth };
//! let refined = refiner.refine(&frame)?;
//! println!("occlusion at (0,0): {}", refined.occlusion[0]);
//! # Ok(())
//! # }
//! ```
//!
//! # Embedding
//!
//! The library never creates a device of its own unless asked to ([`create_device`] is a
//! convenience for tools). A host hands [`Refiner::new`] its own `wgpu::Device` and
//! `wgpu::Queue`, and everything the Refiner allocates lives on that device:
//!
//! - **The device.** Request it with `adapter.features() & dgor_gpu::OPTIONAL_FEATURES` among
//!   its features: subgroups for the tiled and Winograd kernels, 64-bit integers for lavapipe's
//!   cheaper storage accesses, timestamps for per-layer timing. Without them the engine runs, on
//!   slower kernels. The subgroup kernels also need every subgroup to have at least 8 lanes: the
//!   Refiner probes that once when it is created ([`Refiner::subgroups`]) and falls back to the
//!   direct kernels where it does not hold. Request `required_limits: adapter.limits()` (or at
//!   least its `max_storage_buffer_binding_size`, `max_buffer_size` and
//!   `max_texture_dimension_2d`): wgpu's defaults cap a storage binding at 128 MiB, which makes
//!   large frames run in more, smaller bands, and the weight texture needs 2-D textures of a few
//!   thousand rows. Build against [`wgpu`] as re-exported here, so the types match; it is
//!   compiled with the Vulkan, Metal and DX12 backends (not GL).
//! - **Half precision and tensor cores.** [`Precision::F16`] ([`RefinerOptions::precision`];
//!   tolerance in docs/MODEL.md §8.1) keeps the OPM's activations in f16 and needs no extra
//!   feature. Its cooperative-matrix kernels ([`ConvAlgorithm::Cooperative`], which `Auto` picks
//!   for f16 on a GPU that has them) need [`COOPERATIVE_MATRIX_FEATURES`], whose
//!   `EXPERIMENTAL_COOPERATIVE_MATRIX` is experimental in wgpu 30: a host opts in by requesting it
//!   with `experimental_features: unsafe { wgpu::ExperimentalFeatures::enabled() }` in its
//!   `DeviceDescriptor`, where [`gpu::cooperative_matrix_requestable`] holds
//!   ([`gpu::cooperative_matrix_unavailable`] says why it may not), and passes the tile edge
//!   [`gpu::cooperative_tile`] reads from its adapter as [`RefinerOptions::cooperative_tile`]
//!   (a Refiner sees the device, not the adapter's shapes). [`create_device`] does both.
//! - **The frame.** [`GpuFrame`] takes the left image as an `Rgba8Unorm` texture view and each
//!   map as an `R32Float` texture view or an f32 storage buffer ([`GpuMap`]), where the host
//!   already has them. [`Refiner::encode`] records the whole refinement into the host's command
//!   encoder and returns [`RefinedTextures`]: `R32Float` textures the host's render pass can
//!   sample once it submits. There is no submit, no map and no readback, and nothing is
//!   allocated after the first frame of a size. [`Refiner::refine`] is the same for frames in
//!   CPU memory, with upload and readback.
//! - **The host's CPU cost** per frame is `encode` plus `CommandEncoder::finish`: tens of
//!   microseconds at 640×512 on lavapipe (docs/PERFORMANCE.md; `cargo bench --bench refine --
//!   encode/` measures it on yours).
//! - **Memory.** The plan for a size is built on its first frame, in row bands sized from the
//!   device's storage-binding limit, so no binding exceeds what the adapter allows.
//!   [`BandOptions`] in [`RefinerOptions`] caps the Winograd scratch for a host short of memory;
//!   [`Refiner::prepare`] builds a size's plan ahead of its first frame and reports what it
//!   holds ([`PlanSummary`]).
//! - **lavapipe.** A host that may run on Mesa's lavapipe calls
//!   [`lavapipe::isolate_shader_cache`] at the start of `main`, before it creates its
//!   `wgpu::Instance`: Mesa's shader cache does not tell llvmpipe's vector widths apart. With a
//!   cold cache, creating the first Refiner and its first frame compile every pipeline (tens of
//!   seconds on lavapipe, against a few with a warm one); do both before the first frame is due
//!   ([`Refiner::new`], then [`Refiner::prepare`]).
//! - **Errors** are one [`Error`] enum: a bad frame is [`Error::InvalidInput`], an adapter that
//!   cannot hold the plan [`Error::DeviceLimit`], a failure the device reports [`Error::Gpu`].
//!
//! ## In a real-time viewer
//!
//! A viewer owns its device and has its frames on the GPU already. The Refiner borrows the
//! device, reads the caller's textures (or storage buffers) where they are, and records its work
//! into the caller's command encoder: no submit, no map, and after the first frame of a size no
//! allocation. The results are `R32Float` textures the render pass can read
//! (see [`GpuFrame`] and [`RefinedTextures`] for the formats and usages required).
//!
//! ```no_run
//! use dgor_gpu::wgpu; // the wgpu dgor-gpu is built against
//! use dgor_gpu::{DepthKind, GpuFrame, GpuMap, Refiner, RefinerOptions, Weights};
//!
//! fn draw_frame(
//!     device: &wgpu::Device,
//!     queue: &wgpu::Queue,
//!     refiner: &mut Refiner,
//!     left: &wgpu::TextureView,      // Rgba8Unorm, TEXTURE_BINDING
//!     disparity: &wgpu::TextureView, // R32Float, TEXTURE_BINDING
//!     depth: &wgpu::TextureView,     // R32Float, TEXTURE_BINDING
//!     (width, height): (u32, u32),
//! ) -> dgor_gpu::Result<()> {
//!     let mut encoder = device.create_command_encoder(&Default::default());
//!     let frame = GpuFrame {
//!         width,
//!         height,
//!         left,
//!         disparity: GpuMap::Texture(disparity),
//!         depth: GpuMap::Texture(depth),
//!         depth_kind: DepthKind::Depth,
//!     };
//!     let refined = refiner.encode(&mut encoder, &frame)?;
//!     let _refined_disparity: &wgpu::TextureView = &refined.disparity.view;
//!     let _occlusion: &wgpu::TextureView = &refined.occlusion.view;
//!     // … record the render pass that samples them into the same encoder …
//!     queue.submit([encoder.finish()]);
//!     Ok(())
//! }
//!
//! # fn main() -> dgor_gpu::Result<()> {
//! # let (device, queue): (wgpu::Device, wgpu::Queue) = unimplemented!();
//! let weights = Weights::from_bytes(dgor_gpu::default_weights::DEFAULT_WEIGHTS)?;
//! let mut refiner = Refiner::new(&device, &queue, &weights, RefinerOptions::default())?;
//! # let views: [wgpu::TextureView; 3] = unimplemented!();
//! draw_frame(&device, &queue, &mut refiner, &views[0], &views[1], &views[2], (640, 512))?;
//! # Ok(())
//! # }
//! ```
//!
//! # Where things are
//!
//! [`weights`] loads and validates PyTorch checkpoints; [`cpu`] is the reference forward pass
//! the GPU engine is tested against; [`gpu`] is the engine; [`io`] reads and writes the file
//! formats of the field; [`metrics`] computes EPE, Bad3 and depth RMSE; [`pointcloud`] writes
//! PLY. ARCHITECTURE.md explains the data flow.
//!

#![warn(missing_docs)]

#[cfg(feature = "profiling")]
pub mod bench;
pub mod cpu;
pub mod default_weights;
mod error;
mod frame;
pub mod gpu;
#[cfg(feature = "io")]
pub mod io;
pub mod metrics;
pub mod model;
pub mod pointcloud;
pub mod preprocess;
pub mod weights;

pub use error::{Error, Result};
pub use frame::{DepthKind, Frame, Refined, Size};
pub use gpu::lavapipe;
pub use gpu::{
    create_device, AdapterSelection, BandOptions, ConvAlgorithm, GpuContext, GpuFrame, GpuMap,
    OutputTexture, PlanSummary, Precision, RefinedTextures, Refiner, RefinerOptions, Resolution,
    StorageWords, COOPERATIVE_MATRIX_FEATURES, OPTIONAL_FEATURES,
};
pub use model::{DepthAlignment, FillAlignment, ModelConfig};
pub use weights::Weights;

/// Engine internals that tests and tools may inspect; not part of the stable surface.
///
/// Plans, kernels, packing and band layouts are private to the engine. This module exposes the
/// few facts about them that tests check against: whether the device runs the subgroup kernels,
/// the Winograd scratch bound of the memory model, and the readback helper; and the shader
/// preprocessor, for tools that compile a copy of a shader file as the engine would.
pub mod low_level {
    /// Assembles a WGSL source's `#import`s (from the embedded shaders/) and the `#ifdef`
    /// branches its defines select (ARCHITECTURE.md "Layout", shaders/*.wgsl).
    pub use crate::gpu::kernels::compose::{compose_source, ComposeError};
    /// True when the device can run the tiled and Winograd kernels (subgroups of ≥ 8 lanes,
    /// reported and measured).
    pub use crate::gpu::kernels::supports_tiled;
    /// Upper bound on each Winograd scratch buffer (ARCHITECTURE.md "Bands").
    pub use crate::gpu::plan::WINOGRAD_SCRATCH_BYTES;
    /// Waits for the queue and reads a staging buffer back as f32.
    pub use crate::gpu::readback::read_f32;
    /// The subgroup facts the kernel choice uses, and why the subgroup kernels cannot run.
    pub use crate::gpu::{Measured, Subgroups, Unsupported, BROADCAST_LANES};
    /// The cooperative-matrix 3×3 convolution (shaders/conv3x3_coop.wgsl): its source at tile
    /// edge 8 or 16, weight packing, workgroup count and the edges a device runs.
    pub mod coop {
        pub use crate::gpu::kernels::coop::{
            pack_halves, runnable_edges, source, workgroups, ENTRY_POINT, MAX_CIN, TILE_EDGES,
        };
        /// The uniform struct it reads (shaders/common.wgsl's `ConvParams`).
        pub use crate::gpu::kernels::direct::ConvParams;
    }
}

/// The wgpu this crate is built against, so hosts can match its version.
pub use wgpu;
