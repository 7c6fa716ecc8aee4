//! Adapter selection and device creation, for hosts that do not bring their own device.
//!
//! Libraries embedding dgor-gpu pass their own `Device` to [`crate::Refiner::new`]; this module
//! serves the CLI, the tests and the benches.
//!
//! # The wgpu features the engine uses
//!
//! - [`OPTIONAL_FEATURES`]: timestamps, subgroups and 64-bit integers, each used where the device
//!   has it (the engine runs without any of them, on slower kernels).
//! - [`COOPERATIVE_MATRIX_FEATURES`]: `SHADER_F16` and `EXPERIMENTAL_COOPERATIVE_MATRIX`, for
//!   the half-precision kernels on cooperative matrices (tensor cores). The second is
//!   experimental in wgpu 30: a host opts in by requesting it together with
//!   `experimental_features: unsafe { wgpu::ExperimentalFeatures::enabled() }` in its
//!   `DeviceDescriptor` (the `unsafe` is the host's promise to accept wgpu's unfinished
//!   validation of it: wgpu checks no shader against the shapes the adapter lists). Where a
//!   host leaves it out, nothing else changes; it should request it only where
//!   [`cooperative_matrix_requestable`] says so, since on some drivers wgpu offers the feature
//!   and then panics when it is requested.
//!
//! [`create_device`] requests all of these where the adapter offers them, the experimental
//! feature only where [`cooperative_matrix_requestable`] holds, and retries without it if the
//! request fails all the same.

use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::{Error, Result};

/// The optional features the engine uses where the device has them: timestamps for per-layer
/// timing, subgroups for the tiled and Winograd kernels ([`crate::ConvAlgorithm`]), 64-bit
/// integers for the storage accesses that are faster on lavapipe ([`crate::StorageWords`]). A
/// host creating its own device passes `adapter.features() & OPTIONAL_FEATURES` (or more) to
/// `request_device`; without them the engine still runs, on slower kernels.
pub const OPTIONAL_FEATURES: wgpu::Features = wgpu::Features::TIMESTAMP_QUERY
    .union(wgpu::Features::SUBGROUP)
    .union(wgpu::Features::SHADER_INT64);

/// The features the cooperative-matrix kernels need: f16 in shaders (activations and weights)
/// and cooperative matrices (the products, summed in f32). `EXPERIMENTAL_COOPERATIVE_MATRIX`
/// needs `experimental_features: unsafe { wgpu::ExperimentalFeatures::enabled() }` in the
/// `DeviceDescriptor` (module docs).
pub const COOPERATIVE_MATRIX_FEATURES: wgpu::Features =
    wgpu::Features::SHADER_F16.union(wgpu::Features::EXPERIMENTAL_COOPERATIVE_MATRIX);

/// The square tile edges `E` for which the adapter lists an `E×E×E` cooperative matrix with f16
/// `A` and `B` and f32 `C` and result (the shape the engine's kernels use), ascending; empty
/// where the adapter does not offer `EXPERIMENTAL_COOPERATIVE_MATRIX`. wgpu lists only
/// subgroup-scope shapes with edges 8 or 16.
pub fn cooperative_tile_edges(adapter: &wgpu::Adapter) -> Vec<u32> {
    if !adapter
        .features()
        .contains(wgpu::Features::EXPERIMENTAL_COOPERATIVE_MATRIX)
    {
        return Vec::new();
    }
    let mut edges: Vec<u32> = adapter
        .cooperative_matrix_properties()
        .iter()
        .filter(|p| {
            p.m_size == p.n_size
                && p.n_size == p.k_size
                && p.ab_type == wgpu::wgt::CooperativeScalarType::F16
                && p.cr_type == wgpu::wgt::CooperativeScalarType::F32
        })
        .map(|p| p.m_size)
        .collect();
    edges.sort_unstable();
    edges.dedup();
    edges
}

/// Why [`create_device`] leaves cooperative matrices off on this adapter, or `None` where it
/// requests them: the adapter must offer them and `SHADER_F16`, list a shape the engine uses
/// ([`cooperative_tile_edges`]), and have subgroups at least as wide as that shape's edge (a
/// subgroup-scope matrix is spread over the lanes of one subgroup). wgpu derives the feature
/// from the shape list alone, while a Vulkan driver may also clear `cooperativeMatrix` in its
/// features: lavapipe does at 128-bit vectors (4-lane subgroups) and still lists 8×8×8, and
/// requesting the feature there panics inside wgpu, which [`create_device`] also catches.
pub fn cooperative_matrix_unavailable(adapter: &wgpu::Adapter) -> Option<String> {
    let features = adapter.features();
    if !features.contains(wgpu::Features::EXPERIMENTAL_COOPERATIVE_MATRIX) {
        return Some("the adapter offers no cooperative matrices".into());
    }
    if !features.contains(wgpu::Features::SHADER_F16) {
        return Some("the adapter offers no SHADER_F16".into());
    }
    let Some(&edge) = cooperative_tile_edges(adapter).first() else {
        return Some("it lists no square f16·f16→f32 shape".into());
    };
    let lanes = adapter.get_info().subgroup_max_size;
    if lanes < edge {
        return Some(format!(
            "its {lanes}-lane subgroups are narrower than {edge}×{edge} matrices"
        ));
    }
    None
}

/// The largest tile edge the cooperative-matrix kernels run at on `adapter`
/// (`kernels::coop::runnable_edges` of the shapes it lists), for
/// [`crate::RefinerOptions::cooperative_tile`]; `None` where they cannot run.
pub fn cooperative_tile(adapter: &wgpu::Adapter) -> Option<u32> {
    if !cooperative_matrix_requestable(adapter) {
        return None;
    }
    let edges =
        super::kernels::coop::runnable_edges(&adapter.get_info(), &cooperative_tile_edges(adapter));
    edges.ok()?.last().copied()
}

/// True where [`create_device`] requests [`COOPERATIVE_MATRIX_FEATURES`] on this adapter
/// ([`cooperative_matrix_unavailable`] says why not).
pub fn cooperative_matrix_requestable(adapter: &wgpu::Adapter) -> bool {
    cooperative_matrix_unavailable(adapter).is_none()
}

/// Environment variable that overrides adapter selection: a name substring or an index.
pub const ADAPTER_ENV: &str = "DGOR_ADAPTER";

/// How to pick an adapter.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum AdapterSelection {
    /// `DGOR_ADAPTER` if set, else the best by type: discrete, integrated, virtual, CPU.
    #[default]
    Auto,
    /// The first adapter whose name contains this (case-insensitive).
    Name(String),
    /// The adapter at this position in [`list_adapters`].
    Index(usize),
}

impl AdapterSelection {
    /// Parses a user string: all digits is an index, anything else a name substring.
    pub fn parse(text: &str) -> Self {
        match text.trim().parse::<usize>() {
            Ok(i) => Self::Index(i),
            Err(_) => Self::Name(text.trim().to_string()),
        }
    }
}

/// A created device with what it was created from.
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter's description.
    pub info: wgpu::AdapterInfo,
    /// The cooperative-matrix tile edge for [`crate::RefinerOptions::cooperative_tile`]
    /// ([`cooperative_tile`]), where the device was created with cooperative matrices.
    pub cooperative_tile: Option<u32>,
}

fn instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env())
}

/// All Vulkan adapters, in the order indices refer to.
pub fn list_adapters() -> Vec<wgpu::Adapter> {
    pollster::block_on(instance().enumerate_adapters(wgpu::Backends::VULKAN))
}

fn type_rank(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// The position in `adapters` that `selection` picks, or an error saying what exists.
pub fn pick_adapter(adapters: &[wgpu::Adapter], selection: &AdapterSelection) -> Result<usize> {
    if adapters.is_empty() {
        return Err(Error::NoAdapter(
            "no Vulkan adapter found; install a Vulkan driver".into(),
        ));
    }
    let selection = match selection {
        AdapterSelection::Auto => match std::env::var(ADAPTER_ENV) {
            Ok(v) if !v.trim().is_empty() => AdapterSelection::parse(&v),
            _ => AdapterSelection::Auto,
        },
        other => other.clone(),
    };
    let names = || {
        adapters
            .iter()
            .enumerate()
            .map(|(i, a)| format!("{i}: {}", a.get_info().name))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match selection {
        AdapterSelection::Auto => Ok((0..adapters.len())
            .min_by_key(|&i| type_rank(adapters[i].get_info().device_type))
            .expect("non-empty")),
        AdapterSelection::Index(i) if i < adapters.len() => Ok(i),
        AdapterSelection::Index(i) => Err(Error::NoAdapter(format!(
            "adapter index {i} does not exist (adapters: {})",
            names()
        ))),
        AdapterSelection::Name(n) => adapters
            .iter()
            .position(|a| a.get_info().name.to_lowercase().contains(&n.to_lowercase()))
            .ok_or_else(|| {
                Error::NoAdapter(format!(
                    "no adapter name contains {n:?} (adapters: {})",
                    names()
                ))
            }),
    }
}

/// Creates a device on the selected adapter with the adapter's own limits, the
/// [`OPTIONAL_FEATURES`] and `SHADER_F16` it offers, and the experimental cooperative matrices
/// where [`cooperative_matrix_requestable`] holds (module docs). A request with cooperative
/// matrices that fails, by error or by a panic inside wgpu, is retried without them.
pub fn create_device(selection: &AdapterSelection) -> Result<GpuContext> {
    let adapters = list_adapters();
    let index = pick_adapter(&adapters, selection)?;
    let adapter = &adapters[index];
    let info = adapter.get_info();
    let base = adapter.features() & (OPTIONAL_FEATURES | wgpu::Features::SHADER_F16);
    let request = |features: wgpu::Features| {
        let experimental = features.intersects(wgpu::Features::all_experimental_mask());
        let descriptor = wgpu::DeviceDescriptor {
            label: Some("dgor.device"),
            required_features: features,
            // wgpu's defaults cap storage bindings at 128 MiB; ask for what the adapter can do.
            required_limits: adapter.limits(),
            experimental_features: if experimental {
                // SAFETY: wgpu asks the caller to accept that its experimental features are
                // not fully validated. Only the cooperative-matrix kernels use the feature, and
                // they are written for the shapes `cooperative_tile_edges` lists.
                unsafe { wgpu::ExperimentalFeatures::enabled() }
            } else {
                wgpu::ExperimentalFeatures::disabled()
            },
            ..Default::default()
        };
        pollster::block_on(adapter.request_device(&descriptor))
    };
    let mut created = None;
    if cooperative_matrix_requestable(adapter) {
        // wgpu panics (a usage error in wgpu-hal) where the driver turns the feature down;
        // nothing has been created then, so the plain request below is still sound.
        if let Ok(Ok(device)) = catch_unwind(AssertUnwindSafe(|| {
            request(base | COOPERATIVE_MATRIX_FEATURES)
        })) {
            created = Some(device);
        }
    }
    let cooperative = created.is_some();
    let (device, queue) = match created {
        Some(device) => device,
        None => request(base).map_err(|e| Error::NoAdapter(format!("{}: {e}", info.name)))?,
    };
    Ok(GpuContext {
        device,
        queue,
        info,
        cooperative_tile: cooperative.then(|| cooperative_tile(adapter)).flatten(),
    })
}
