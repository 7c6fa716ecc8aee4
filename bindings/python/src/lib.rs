//! The native part of the `dgor_gpu` Python package: the Refiner, the adapters and the map
//! readers and writers of `dgor_gpu::io`, over numpy arrays.
//!
//! The Python package (`python/dgor_gpu/__init__.py`) re-exports everything defined here; its
//! type stubs (`__init__.pyi`) are the documented API.

mod arrays;
mod errors;
mod maps;
mod refiner;

use pyo3::prelude::*;

/// The adapters wgpu finds, the one a plain `Refiner()` would pick first.
///
/// Each entry is `"name (backend, device type)"`. `DGOR_ADAPTER` steers the choice as in the CLI.
#[pyfunction]
fn devices() -> Vec<String> {
    use dgor_gpu::gpu::{list_adapters, pick_adapter};
    let adapters = list_adapters();
    let describe = |adapter: &dgor_gpu::wgpu::Adapter| {
        let info = adapter.get_info();
        format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type)
    };
    let mut names: Vec<String> = adapters.iter().map(describe).collect();
    if let Ok(chosen) = pick_adapter(&adapters, &Default::default()) {
        let first = names.remove(chosen);
        names.insert(0, first);
    }
    names
}

#[pymodule]
fn _native(module: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = module.py();
    // On import, before this process's first Vulkan instance (Mesa reads it when the driver
    // loads): a shader cache per llvmpipe vector width; `MESA_SHADER_CACHE_DIR` set by the user
    // wins.
    dgor_gpu::lavapipe::isolate_shader_cache();
    module.add("DeviceError", py.get_type::<errors::DeviceError>())?;
    module.add("__version__", env!("CARGO_PKG_VERSION"))?;
    module.add_function(wrap_pyfunction!(devices, module)?)?;
    module.add_function(wrap_pyfunction!(maps::read_map, module)?)?;
    module.add_function(wrap_pyfunction!(maps::read_left, module)?)?;
    module.add_function(wrap_pyfunction!(maps::read_q_matrix, module)?)?;
    module.add_function(wrap_pyfunction!(maps::write_map, module)?)?;
    module.add_class::<refiner::Refiner>()?;
    module.add_class::<refiner::Refined>()?;
    Ok(())
}
