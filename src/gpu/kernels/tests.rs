//! Every assembled shader variant validates with naga, every uniform struct matches its Rust mirror, and
//! the constants the host and a shader share agree (moved here from tests/shaders.rs, so that
//! the kernels can stay private to the engine).

use std::mem::{offset_of, size_of};

use super::direct::ConvParams;
use super::fill_fit::FillFitParams;
use super::fuse::FuseParams;
use super::pack::PackParams;
use super::position::PositionParams;
use super::reduce::ReduceParams;
use super::resample::ResampleParams;
use super::storage::{Halves, StorageWords};
use super::winograd::WinogradParams;
use super::{families, source, Family, LayoutKind, PARAMS_BINDING_SIZE};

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

/// A family row's module on 32-bit storage words, with its label.
fn module(family: &Family) -> (String, naga::Module) {
    let label = family.label(StorageWords::F32, Halves::NONE);
    let module = parse(&label, &family.source(StorageWords::F32, Halves::NONE));
    (label, module)
}

#[test]
fn every_assembled_variant_validates() {
    let mut labels = Vec::new();
    for (label, src) in source::all() {
        let module = parse(&label, &src);
        assert!(
            !module.entry_points.is_empty(),
            "{label} has no entry point"
        );
        assert!(!src.contains("\n#"), "{label} kept a directive");
        labels.push(label);
    }
    // Each row and word size is its own module, with its own label.
    let count = labels.len();
    labels.sort();
    labels.dedup();
    assert_eq!(labels.len(), count, "two variants share a label");
    let subsets = |h: Halves| 1usize << [h.input, h.output, h.extra].iter().filter(|&&b| b).count();
    let expected: usize = families()
        .map(|f| f.word_sizes().len() * subsets(f.halves))
        .sum();
    assert_eq!(count, expected);
}

#[test]
fn each_f16_define_puts_its_binding_in_half_precision() {
    let cases = [
        (
            Halves::INPUT,
            "binding(2) var<storage, read> input: array<vec2<u32>>",
        ),
        (
            Halves::OUTPUT,
            "binding(3) var<storage, read_write> output: array<vec2<u32>>",
        ),
        (
            Halves {
                extra: true,
                ..Halves::NONE
            },
            "binding(4) var<storage, read> extra: array<vec2<u32>>",
        ),
    ];
    for family in families().filter(|f| !f.halves.is_none() && !f.cooperative) {
        for &words in family.word_sizes() {
            for (halves, declaration) in cases.iter().filter(|(h, _)| h.within(family.halves)) {
                let f16 = family.source(words, *halves);
                let f32 = family.source(words, Halves::NONE);
                let label = family.label(words, *halves);
                assert!(f16.contains(declaration), "{label}: no `{declaration}`");
                assert!(!f32.contains(declaration), "{}", family.file);
            }
        }
    }
}

#[test]
fn every_entry_point_of_the_table_exists_in_its_variants() {
    for family in families() {
        for &words in family.word_sizes() {
            let label = family.label(words, Halves::NONE);
            let module = parse(&label, &family.source(words, Halves::NONE));
            for entry in family.entry_points {
                assert!(
                    module.entry_points.iter().any(|e| e.name == entry.name),
                    "{label} has no entry point {} ({:?})",
                    entry.name,
                    entry.kernel
                );
            }
        }
    }
}

#[test]
fn the_storage_define_chooses_the_word_size() {
    for family in families().filter(|f| f.storage) {
        let f32 = family.source(StorageWords::F32, Halves::NONE);
        let u64 = family.source(StorageWords::U64, Halves::NONE);
        assert!(
            f32.contains("array<vec4<f32>>") && !f32.contains("array<vec2<u64>>"),
            "{}",
            family.file
        );
        assert!(u64.contains("array<vec2<u64>>"), "{}", family.file);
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

/// `check_layout` on a family row's module.
fn check_family(family: &Family, struct_name: &str, size: usize, members: &[(&str, usize)]) {
    let label = family.label(StorageWords::F32, Halves::NONE);
    let source = family.source(StorageWords::F32, Halves::NONE);
    check_layout(&label, &source, struct_name, size, members);
}

/// Rust pads with one `[u32; count]`; WGSL spells it as scalars `_pad0`, `_pad1`, ….
fn expand_pad(
    mut members: Vec<(&'static str, usize)>,
    name: &str,
    count: usize,
) -> Vec<(&'static str, usize)> {
    let pad = members
        .iter()
        .position(|(n, _)| *n == name)
        .expect("padding member");
    let base = members[pad].1;
    let names = ["_pad0", "_pad1", "_pad2"];
    members.splice(pad..=pad, (0..count).map(|i| (names[i], base + 4 * i)));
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
    let conv = [
        super::direct::FAMILIES,
        &[super::deconv::FAMILY],
        super::tiled::FAMILIES,
        super::deconv_tiled::FAMILIES,
    ];
    for family in conv.iter().flat_map(|rows| rows.iter()) {
        check_family(family, "ConvParams", size, &members);
    }

    let (size, members) = layout!(WinogradParams; in_width, in_height, in_row0, in_row_end,
        cin_groups, out_width, out_rows, out_row0, tile_count, cout_groups, out_buf_row0, tiles_x,
        leaky, weight_offset, bias_offset, tiles_padded);
    for family in super::winograd::FAMILIES {
        check_family(family, "WinogradParams", size, &members);
    }

    let (size, members) = layout!(ResampleParams; width, height, canvas_width, half_width,
        half_height, half_canvas_width, half_canvas_height, _pad);
    check_family(&super::resample::FAMILY, "ResampleParams", size, &members);

    let (size, members) = layout!(ReduceParams; pixel_count, depth_is_inverse,
        pixels_per_workgroup, partial_count, width, _pad);
    let members = expand_pad(members, "_pad", 3);
    check_family(&super::reduce::FAMILY, "ReduceParams", size, &members);

    let (size, members) = layout!(PackParams; width, height, canvas_width, row_end,
        depth_is_inverse, row0, _pad, mean, std_dev);
    let members = expand_pad(members, "_pad", 2);
    check_family(&super::pack::FAMILY, "PackParams", size, &members);

    let (size, members) = layout!(PositionParams; canvas_height, canvas_width, per_axis, _pad);
    check_family(&super::position::FAMILY, "PositionParams", size, &members);

    let (size, members) = layout!(FillFitParams; width, rows, canvas_width,
        pixels_per_workgroup, partial_offset, partial_count, pixel_count, half_width,
        half_height, half_canvas_width, _pad);
    let members = expand_pad(members, "_pad", 2);
    check_family(&super::fill_fit::FAMILY, "FillFitParams", size, &members);

    let (size, members) = layout!(FuseParams; width, row_end, canvas_width, row0);
    check_family(&super::fuse::FAMILY, "FuseParams", size, &members);

    // Every struct fits the binding size the bind groups use.
    for s in [
        size_of::<ConvParams>(),
        size_of::<WinogradParams>(),
        size_of::<PackParams>(),
        size_of::<ResampleParams>(),
    ] {
        assert!(s as u64 <= PARAMS_BINDING_SIZE);
    }
}

/// The value of the WGSL constant `name` in `module` (a scalar literal).
fn constant(module: &naga::Module, file: &str, name: &str) -> f64 {
    let (_, c) = module
        .constants
        .iter()
        .find(|(_, c)| c.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("{file} has no constant {name}"));
    match module.global_expressions[c.init] {
        naga::Expression::Literal(naga::Literal::U32(v)) => v as f64,
        naga::Expression::Literal(naga::Literal::I32(v)) => v as f64,
        naga::Expression::Literal(naga::Literal::F32(v)) => v as f64,
        ref other => panic!("{file}: {name} is not a scalar literal: {other:?}"),
    }
}

#[test]
fn constants_shared_with_the_host_agree() {
    let (label, gemm) = module(&super::winograd::GEMM);
    for (name, host) in [
        ("GEMM_TILES", super::winograd::GEMM_TILES),
        ("TILE", super::winograd::TILE),
        ("XI_COUNT", super::winograd::XI_COUNT),
        (
            "WEIGHT_TEXELS_PER_ROW",
            crate::gpu::weights::WEIGHT_TEXELS_PER_ROW,
        ),
    ] {
        let shader = constant(&gemm, &label, name);
        assert_eq!(shader, host as f64, "{name} in {label}");
    }
    let (label, head) = module(&super::tiled::HEAD);
    let shader = constant(&head, &label, "HEAD_WEIGHTS_PER_GROUP");
    assert_eq!(shader, super::tiled::HEAD_WEIGHTS_PER_GROUP as f64);
    let (_, reduce) = module(&super::reduce::FAMILY);
    for (name, host) in [
        ("ALIGN_CAUCHY_WIDTH", crate::preprocess::ALIGN_CAUCHY_WIDTH),
        ("ALIGN_SIGMA_FLOOR", crate::preprocess::ALIGN_SIGMA_FLOOR),
        (
            "ALIGN_MIN_PIXELS",
            crate::preprocess::ALIGN_MIN_PIXELS as f64,
        ),
        ("ALIGN_MIN_VARIANCE", crate::preprocess::ALIGN_MIN_VARIANCE),
    ] {
        let wgsl = constant(&reduce, "reduce.wgsl", name);
        assert!(
            (wgsl - host).abs() <= 1e-6 * host.abs(),
            "{name}: {wgsl} in reduce.wgsl, {host} on the host"
        );
    }
    let (_, fill) = module(&super::fill_fit::FAMILY);
    for (name, host) in [
        (
            "FILL_DENSE_FRACTION",
            crate::preprocess::FILL_DENSE_FRACTION,
        ),
        ("FILL_TRUST", crate::preprocess::FILL_TRUST),
        (
            "ALIGN_MIN_PIXELS",
            crate::preprocess::ALIGN_MIN_PIXELS as f64,
        ),
    ] {
        let wgsl = constant(&fill, "fill_fit.wgsl", name);
        assert!(
            (wgsl - host).abs() <= 1e-6 * host.abs(),
            "{name}: {wgsl} in fill_fit.wgsl, {host} on the host"
        );
    }
    for (label, src) in source::all() {
        let module = parse(&label, &src);
        let slope = constant(&module, &label, "LEAKY_SLOPE");
        assert_eq!(
            slope,
            crate::model::LEAKY_SLOPE as f64,
            "{label}: LeakyReLU slope"
        );
    }
}

#[cfg(feature = "profiling")]
#[test]
fn the_fma_peak_kernel_validates_and_matches_its_params() {
    use crate::bench::{FmaParams, FMA_PEAK_SOURCE};
    let (size, members) = layout!(FmaParams; iterations, _pad);
    let members = expand_pad(members, "_pad", 3);
    check_layout(
        "fma_peak.wgsl",
        FMA_PEAK_SOURCE,
        "FmaParams",
        size,
        &members,
    );
}

#[test]
fn every_layout_kind_indexes_its_own_pipeline_layout() {
    // Kernels::new indexes the shared pipeline layouts by `kind as usize`.
    for (i, kind) in LayoutKind::ALL.iter().enumerate() {
        assert_eq!(*kind as usize, i, "{kind:?}");
    }
    for family in families() {
        for entry in family.entry_points {
            assert!(LayoutKind::ALL.contains(&entry.layout), "{}", entry.name);
        }
    }
}
