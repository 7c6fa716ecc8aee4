//! Every WGSL file validates with naga, and every uniform struct matches its Rust mirror.

use std::mem::{offset_of, size_of};

use dgor_gpu::gpu::kernels::source;
use dgor_gpu::gpu::params::{
    ConvParams, FuseParams, PackParams, PositionParams, ReduceParams, ResampleParams,
    WinogradParams,
};

fn parse(name: &str, src: &str) -> naga::Module {
    let module = naga::front::wgsl::parse_str(src)
        .unwrap_or_else(|e| panic!("{name} does not parse:\n{}", e.emit_to_string(src)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{name} does not validate: {e:?}"));
    module
}

#[test]
fn all_shaders_validate() {
    for (name, src) in source::ALL {
        let module = parse(name, src);
        assert!(!module.entry_points.is_empty(), "{name} has no entry point");
    }
}

/// (member name, Rust offset) pairs, plus the Rust size.
fn check_layout(file: &str, src: &str, struct_name: &str, size: usize, members: &[(&str, usize)]) {
    let module = parse(file, src);
    let (_, ty) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(struct_name))
        .unwrap_or_else(|| panic!("{file} has no struct {struct_name}"));
    let naga::TypeInner::Struct {
        members: wgsl,
        span,
    } = &ty.inner
    else {
        panic!("{struct_name} in {file} is not a struct");
    };
    assert_eq!(
        *span as usize, size,
        "{file}: {struct_name} is {span} bytes in WGSL, {size} in Rust"
    );
    let wgsl: Vec<(String, usize)> = wgsl
        .iter()
        .map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize))
        .collect();
    let rust: Vec<(String, usize)> = members.iter().map(|(n, o)| (n.to_string(), *o)).collect();
    assert_eq!(
        wgsl, rust,
        "{file}: {struct_name} members (name, offset) differ"
    );
}

/// Rust pads with one `[u32; 3]`; WGSL spells it as three scalars `_pad0.._pad2`.
fn expand_pad(mut members: Vec<(&'static str, usize)>, name: &str) -> Vec<(&'static str, usize)> {
    let pad = members
        .iter()
        .position(|(n, _)| *n == name)
        .expect("padding member");
    let base = members[pad].1;
    members.splice(
        pad..=pad,
        [("_pad0", base), ("_pad1", base + 4), ("_pad2", base + 8)],
    );
    members
}

macro_rules! layout {
    ($ty:ty; $($field:ident),* $(,)?) => {
        (size_of::<$ty>(), vec![$((stringify!($field), offset_of!($ty, $field))),*])
    };
}

#[test]
fn uniform_structs_match_rust() {
    let (size, members) = layout!(ConvParams; in_width, in_height, in_row0, cin_groups, out_width,
        out_rows, out_row0, cout_groups, out_buf_row0, stride, leaky, weight_offset, bias_offset,
        pos_per_axis, pos_cols_offset, skip);
    check_layout(
        "conv3x3.wgsl",
        source::CONV3X3,
        "ConvParams",
        size,
        &members,
    );
    check_layout(
        "deconv4x4.wgsl",
        source::DECONV4X4,
        "ConvParams",
        size,
        &members,
    );
    check_layout(
        "conv3x3_tiled.wgsl",
        source::CONV3X3_TILED,
        "ConvParams",
        size,
        &members,
    );

    let (size, members) = layout!(WinogradParams; in_width, in_height, in_row0, cin_groups,
        out_width, out_rows, out_row0, cout_groups, out_buf_row0, leaky, weight_offset, bias_offset,
        tiles_x, tiles_padded, in_row_end, tile_count);
    check_layout(
        "conv3x3_winograd.wgsl",
        source::CONV3X3_WINOGRAD,
        "WinogradParams",
        size,
        &members,
    );

    let (size, members) = layout!(ResampleParams; width, height, canvas_width, half_width,
        half_height, half_canvas_width, half_canvas_height, _pad);
    check_layout(
        "resample.wgsl",
        source::RESAMPLE,
        "ResampleParams",
        size,
        &members,
    );

    let (size, members) = layout!(ReduceParams; pixel_count, depth_is_inverse,
        pixels_per_workgroup, partial_count, width, _pad);
    let members = expand_pad(members, "_pad");
    check_layout(
        "reduce.wgsl",
        source::REDUCE,
        "ReduceParams",
        size,
        &members,
    );

    let (size, members) = layout!(PackParams; width, height, canvas_width, canvas_height,
        depth_is_inverse, _pad, mean, std_dev);
    let members = expand_pad(members, "_pad");
    check_layout("pack.wgsl", source::PACK, "PackParams", size, &members);

    let (size, members) = layout!(PositionParams; canvas_height, canvas_width, per_axis, _pad);
    check_layout(
        "position.wgsl",
        source::POSITION,
        "PositionParams",
        size,
        &members,
    );

    let (size, members) = layout!(FuseParams; width, height, canvas_width, _pad);
    check_layout("fuse.wgsl", source::FUSE, "FuseParams", size, &members);

    // Every struct fits the binding size the bind groups use.
    for s in [
        size_of::<ConvParams>(),
        size_of::<WinogradParams>(),
        size_of::<PackParams>(),
        size_of::<ResampleParams>(),
    ] {
        assert!(s as u64 <= dgor_gpu::gpu::kernels::PARAMS_BINDING_SIZE);
    }
}

#[cfg(feature = "profiling")]
#[test]
fn the_fma_peak_kernel_validates_and_matches_its_params() {
    use dgor_gpu::bench::{FmaParams, FMA_PEAK_SOURCE};
    let (size, members) = layout!(FmaParams; iterations, _pad);
    let members = expand_pad(members, "_pad");
    check_layout(
        "fma_peak.wgsl",
        FMA_PEAK_SOURCE,
        "FmaParams",
        size,
        &members,
    );
}
