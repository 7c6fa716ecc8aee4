//! `dgor-gpu devices`: the adapters, their limits, and which one a selection would pick.

use dgor_gpu::gpu::AdapterSelection;
use dgor_gpu::gpu::{list_adapters, pick_adapter, ADAPTER_ENV};

use crate::args::DevicesArgs;
use crate::common::Failure;

fn bytes(n: u64) -> String {
    const KIB: u64 = 1024;
    match n {
        n if n >= KIB * KIB * KIB && n % (KIB * KIB * KIB / 4) == 0 => {
            format!("{} GiB", n as f64 / (KIB * KIB * KIB) as f64)
        }
        n if n >= KIB * KIB => format!("{:.0} MiB", n as f64 / (KIB * KIB) as f64),
        n if n >= KIB => format!("{:.0} KiB", n as f64 / KIB as f64),
        n => format!("{n} B"),
    }
}

pub fn devices(args: &DevicesArgs) -> Result<(), Failure> {
    let adapters = list_adapters();
    let selection = args
        .adapter
        .as_deref()
        .map(AdapterSelection::parse)
        .unwrap_or_default();
    let picked = pick_adapter(&adapters, &selection);
    for (i, adapter) in adapters.iter().enumerate() {
        let info = adapter.get_info();
        let l = adapter.limits();
        let mark = if picked.as_ref().ok() == Some(&i) {
            "*"
        } else {
            " "
        };
        println!("{mark} [{i}] {}", info.name);
        println!(
            "      backend {:?}, type {:?}, driver {} {}",
            info.backend, info.device_type, info.driver, info.driver_info
        );
        println!(
            "      max storage binding {}, max buffer {}, {} storage buffers per stage",
            bytes(l.max_storage_buffer_binding_size),
            bytes(l.max_buffer_size),
            l.max_storage_buffers_per_shader_stage
        );
        println!(
            "      workgroup size ≤ {}×{}×{} ({} invocations), {} workgroups per dimension, {} workgroup memory",
            l.max_compute_workgroup_size_x,
            l.max_compute_workgroup_size_y,
            l.max_compute_workgroup_size_z,
            l.max_compute_invocations_per_workgroup,
            l.max_compute_workgroups_per_dimension,
            bytes(l.max_compute_workgroup_storage_size as u64)
        );
    }
    let index = picked?;
    let why = match (&args.adapter, std::env::var(ADAPTER_ENV)) {
        (Some(a), _) => format!("--adapter {a}"),
        (None, Ok(v)) if !v.trim().is_empty() => format!("{ADAPTER_ENV}={v}"),
        _ => "the best by type: discrete, integrated, virtual, other, CPU".into(),
    };
    println!(
        "would pick [{index}] {} ({why})",
        adapters[index].get_info().name
    );
    Ok(())
}
