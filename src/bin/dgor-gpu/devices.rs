//! `dgor-gpu devices`: the adapters, their limits and features (cooperative-matrix shapes among
//! them), and which one a selection would pick.

use dgor_gpu::gpu::{
    cooperative_matrix_requestable, cooperative_matrix_unavailable, cooperative_tile,
    cooperative_tile_edges, list_adapters, pick_adapter, AdapterSelection, ADAPTER_ENV,
};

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

/// The optional features the engine uses (or will), by name, that `adapter` offers.
fn feature_names(features: wgpu::Features) -> Vec<&'static str> {
    [
        (wgpu::Features::SUBGROUP, "SUBGROUP"),
        (wgpu::Features::SHADER_F16, "SHADER_F16"),
        (wgpu::Features::SHADER_INT64, "SHADER_INT64"),
        (wgpu::Features::TIMESTAMP_QUERY, "TIMESTAMP_QUERY"),
        (
            wgpu::Features::EXPERIMENTAL_COOPERATIVE_MATRIX,
            "EXPERIMENTAL_COOPERATIVE_MATRIX",
        ),
    ]
    .into_iter()
    .filter(|(f, _)| features.contains(*f))
    .map(|(_, name)| name)
    .collect()
}

/// A cooperative-matrix component type as WGSL names it.
fn scalar(t: wgpu::wgt::CooperativeScalarType) -> String {
    format!("{t:?}").to_lowercase()
}

/// A cooperative-matrix shape as `M×N×K A·B→C`, e.g. `16×16×16 f16·f16→f32` (wgpu requires
/// A = B and C = result, and lists subgroup-scope shapes only).
fn coop_shape(p: &wgpu::wgt::CooperativeMatrixProperties) -> String {
    format!(
        "{}×{}×{} {}·{}→{}",
        p.m_size,
        p.n_size,
        p.k_size,
        scalar(p.ab_type),
        scalar(p.ab_type),
        scalar(p.cr_type)
    )
}

/// The cooperative-matrix shapes the adapter offers (none without the feature).
fn coop_shapes(adapter: &wgpu::Adapter) -> Vec<wgpu::wgt::CooperativeMatrixProperties> {
    if !adapter
        .features()
        .contains(wgpu::Features::EXPERIMENTAL_COOPERATIVE_MATRIX)
    {
        return Vec::new();
    }
    adapter.cooperative_matrix_properties()
}

fn coop_shape_json(p: &wgpu::wgt::CooperativeMatrixProperties) -> serde_json::Value {
    serde_json::json!({
        "shape": coop_shape(p),
        "m": p.m_size,
        "n": p.n_size,
        "k": p.k_size,
        "a": scalar(p.ab_type),
        "b": scalar(p.ab_type),
        "c": scalar(p.cr_type),
        "result": scalar(p.cr_type),
        "scope": "subgroup",
        "saturating_accumulation": p.saturating_accumulation,
    })
}

/// Whether the CLI's device gets cooperative matrices on this adapter, and why not.
fn coop_request(adapter: &wgpu::Adapter) -> String {
    match cooperative_matrix_unavailable(adapter) {
        None => format!(
            "requested (tile edges {:?} listed; the f16 kernels run {})",
            cooperative_tile_edges(adapter),
            cooperative_tile(adapter).map_or("none".to_string(), |e| format!("{e}×{e}"))
        ),
        Some(why) => format!("not requested: {why}"),
    }
}

fn adapter_json(index: usize, adapter: &wgpu::Adapter, picked: bool) -> serde_json::Value {
    let info = adapter.get_info();
    let l = adapter.limits();
    serde_json::json!({
        "index": index,
        "name": info.name,
        "picked": picked,
        "backend": format!("{:?}", info.backend),
        "device_type": format!("{:?}", info.device_type),
        "driver": info.driver,
        "driver_info": info.driver_info,
        "subgroup_min_size": info.subgroup_min_size,
        "subgroup_max_size": info.subgroup_max_size,
        "features": feature_names(adapter.features()),
        "shader_f16": adapter.features().contains(wgpu::Features::SHADER_F16),
        "cooperative_matrix_shapes": coop_shapes(adapter).iter().map(coop_shape).collect::<Vec<_>>(),
        "cooperative_matrices": coop_shapes(adapter).iter().map(coop_shape_json).collect::<Vec<_>>(),
        "cooperative_matrix_tile_edges": cooperative_tile_edges(adapter),
        "cooperative_matrix_requested": cooperative_matrix_requestable(adapter),
        "cooperative_tile": cooperative_tile(adapter),
        "cooperative_matrix_unavailable": cooperative_matrix_unavailable(adapter),
        "max_storage_buffer_binding_size": l.max_storage_buffer_binding_size,
        "max_buffer_size": l.max_buffer_size,
    })
}

pub fn devices(args: &DevicesArgs) -> Result<(), Failure> {
    let adapters = list_adapters();
    let selection = args
        .adapter
        .as_deref()
        .map(AdapterSelection::parse)
        .unwrap_or_default();
    let picked = pick_adapter(&adapters, &selection);
    if args.json {
        let list: Vec<_> = adapters
            .iter()
            .enumerate()
            .map(|(i, a)| adapter_json(i, a, picked.as_ref().ok() == Some(&i)))
            .collect();
        let text = serde_json::to_string_pretty(&list).expect("JSON of plain values");
        println!("{text}");
        return picked.map(|_| ()).map_err(Failure::from);
    }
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
            "      subgroups {}–{} lanes; features: {}",
            info.subgroup_min_size,
            info.subgroup_max_size,
            feature_names(adapter.features()).join(" "),
        );
        let shapes: Vec<_> = coop_shapes(adapter).iter().map(coop_shape).collect();
        println!(
            "      shader f16: {}; cooperative matrices (subgroup scope): {}; {}",
            if adapter.features().contains(wgpu::Features::SHADER_F16) {
                "offered"
            } else {
                "not offered"
            },
            if shapes.is_empty() {
                "none".to_string()
            } else {
                shapes.join(", ")
            },
            coop_request(adapter)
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
