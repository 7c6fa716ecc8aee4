//! Adapter selection and device creation, for hosts that do not bring their own device.
//!
//! Libraries embedding dgor-gpu pass their own `Device` to [`crate::Refiner::new`]; this module
//! serves the CLI, the tests and the benches.

use crate::{Error, Result};

/// The optional features the engine uses where the device has them: timestamps for per-layer
/// timing, subgroups for the tiled and Winograd kernels ([`crate::ConvAlgorithm`]), 64-bit
/// integers for the storage accesses that are faster on lavapipe ([`crate::StorageWords`]). A
/// host creating its own device passes `adapter.features() & OPTIONAL_FEATURES` (or more) to
/// `request_device`; without them the engine still runs, on slower kernels.
pub const OPTIONAL_FEATURES: wgpu::Features = wgpu::Features::TIMESTAMP_QUERY
    .union(wgpu::Features::SUBGROUP)
    .union(wgpu::Features::SHADER_INT64);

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

/// Creates a device on the selected adapter with the adapter's own limits.
pub fn create_device(selection: &AdapterSelection) -> Result<GpuContext> {
    let adapters = list_adapters();
    let index = pick_adapter(&adapters, selection)?;
    let adapter = &adapters[index];
    let info = adapter.get_info();
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("dgor.device"),
        required_features: adapter.features() & OPTIONAL_FEATURES,
        // wgpu's defaults cap storage bindings at 128 MiB; ask for what the adapter can do.
        required_limits: adapter.limits(),
        ..Default::default()
    }))
    .map_err(|e| Error::NoAdapter(format!("{}: {e}", info.name)))?;
    Ok(GpuContext {
        device,
        queue,
        info,
    })
}
