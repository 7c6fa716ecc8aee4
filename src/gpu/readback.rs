//! Reading results back: copy → staging buffer → `map_async` → `poll` → copy out → unmap.

use crate::{Error, Result};

/// Waits for the queue, maps `staging` and returns its first `len` values as f32.
pub fn read_f32(device: &wgpu::Device, staging: &wgpu::Buffer, len: usize) -> Result<Vec<f32>> {
    read(device, staging, len)
}

/// Waits for the queue, maps `staging` and returns its first `len` values of type `T`; every
/// failure (a lost device, a failed map) is an [`Error::Gpu`].
pub fn read<T: bytemuck::Pod>(
    device: &wgpu::Device,
    staging: &wgpu::Buffer,
    len: usize,
) -> Result<Vec<T>> {
    let bytes = (len * std::mem::size_of::<T>()) as u64;
    let slice = staging.slice(..bytes);
    let (sender, receiver) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        // The receiver outlives the poll below; a failed send only means it gave up.
        let _ = sender.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| Error::Gpu {
            context: "waiting for the frame".into(),
            message: e.to_string(),
        })?;
    let mapped = receiver.recv().map_err(|_| Error::Gpu {
        context: "reading back".into(),
        message: "the map callback never ran (device lost?)".into(),
    })?;
    mapped.map_err(|e| Error::Gpu {
        context: "mapping the staging buffer".into(),
        message: e.to_string(),
    })?;
    let values = {
        let view = slice.get_mapped_range().map_err(|e| Error::Gpu {
            context: "reading the staging buffer".into(),
            message: e.to_string(),
        })?;
        let mut values = vec![T::zeroed(); len];
        bytemuck::cast_slice_mut::<T, u8>(&mut values).copy_from_slice(&view);
        values
    };
    staging.unmap();
    Ok(values)
}
