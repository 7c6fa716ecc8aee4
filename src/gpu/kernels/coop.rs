//! The cooperative-matrix 3×3 convolution (shaders/conv3x3_coop.wgsl), the OPM blocks' kernel
//! under `ConvAlgorithm::Cooperative`: its family rows at tile edges 8 and 16, which layers and
//! devices it runs on, its weight packing and its workgroup count. tests/coop_conv.rs checks one
//! layer against f64, tests/precision_f16.rs whole plans.

use half::f16;

use super::storage::Halves;
use super::{EntryPoint, Family, Kernel, LayoutKind};
use crate::model::{LayerKind, LayerSpec};
use crate::weights::FoldedLayer;

/// The entry point.
pub const ENTRY_POINT: &str = "conv3x3_coop";

/// The widest input the shader's workgroup copy holds (`MAX_CIN` in the shader).
pub const MAX_CIN: u32 = 128;

/// The tile edges the shader is written for.
pub const TILE_EDGES: [u32; 2] = [8, 16];

/// The shader's tensors are always f16 (it declares them so itself); the row says so, and a plan
/// dispatches it only with these bindings in f16.
const HALVES: Halves = Halves::INPUT_OUTPUT;

/// conv3x3_coop.wgsl at tile edge 8.
pub const EDGE_8: Family = Family {
    file: "conv3x3_coop.wgsl",
    defines: &[],
    storage: false,
    halves: HALVES,
    needs_subgroups: true,
    cooperative: true,
    entry_points: &[EntryPoint {
        kernel: Kernel::Conv3x3Coop8,
        name: ENTRY_POINT,
        layout: LayoutKind::Layer,
    }],
};

/// conv3x3_coop.wgsl with `TILE_16`: tile edge 16.
pub const EDGE_16: Family = Family {
    file: "conv3x3_coop.wgsl",
    defines: &["TILE_16"],
    storage: false,
    halves: HALVES,
    needs_subgroups: true,
    cooperative: true,
    entry_points: &[EntryPoint {
        kernel: Kernel::Conv3x3Coop16,
        name: ENTRY_POINT,
        layout: LayoutKind::Layer,
    }],
};

/// Both tile edges.
pub const FAMILIES: &[Family] = &[EDGE_8, EDGE_16];

/// The kernel at tile edge `edge` (8 or 16).
pub fn kernel(edge: u32) -> Kernel {
    match edge {
        16 => Kernel::Conv3x3Coop16,
        _ => Kernel::Conv3x3Coop8,
    }
}

/// The shader at tile edge `edge` (8 or 16; `None` otherwise), assembled with the defines of its
/// family row.
pub fn source(edge: u32) -> Option<String> {
    let family = match edge {
        8 => EDGE_8,
        16 => EDGE_16,
        _ => return None,
    };
    Some(family.source(super::storage::StorageWords::F32, HALVES))
}

/// The shader runs `layer` at tile edge `edge`: a stride-1 3×3 layer whose `cin` and `cout` are
/// multiples of the edge, `cin ≤ MAX_CIN`.
pub fn eligible(layer: &LayerSpec, edge: u32) -> bool {
    let edge = edge as usize;
    layer.kind == (LayerKind::Conv3x3 { stride: 1 })
        && edge > 0
        && layer.cin % edge == 0
        && layer.cout % edge == 0
        && layer.cin <= MAX_CIN as usize
}

/// Workgroups computing `rows` output rows of a `width`-wide layer at edge `edge`:
/// `(⌈width / E⌉, rows, 1)`, each E pixels × every output channel (one copy of its input rows
/// serves all `cout / E` tiles).
pub fn workgroups(width: usize, rows: usize, edge: u32) -> [u32; 3] {
    [width.div_ceil(edge as usize) as u32, rows as u32, 1]
}

/// The tile edges the shader can run at on a device of `info` whose adapter lists `listed`
/// ([`crate::gpu::cooperative_tile_edges`]), ascending, or why none. A workgroup is one subgroup,
/// so the subgroup size must be fixed. lavapipe (Mesa 26) lists only 8×8×8 but runs 16×16 as
/// well (tests/coop_conv.rs checks both), and only at its default 8-lane subgroups: at 16 lanes
/// (`LP_NATIVE_VECTOR_WIDTH=512`) every cooperative-matrix pipeline crashes inside the driver.
pub fn runnable_edges(info: &wgpu::AdapterInfo, listed: &[u32]) -> Result<Vec<u32>, String> {
    if info.subgroup_min_size != info.subgroup_max_size {
        return Err(format!(
            "subgroups of {}–{} lanes; a workgroup is one subgroup of a known size",
            info.subgroup_min_size, info.subgroup_max_size
        ));
    }
    let lavapipe = info.device_type == wgpu::DeviceType::Cpu
        && info.driver.to_lowercase().contains("llvmpipe");
    if lavapipe && info.subgroup_max_size != 8 {
        return Err(format!(
            "lavapipe's cooperative-matrix pipelines crash at {}-lane subgroups (only 8 works)",
            info.subgroup_max_size
        ));
    }
    let edges: Vec<u32> = TILE_EDGES
        .into_iter()
        .filter(|edge| listed.contains(edge) || (lavapipe && !listed.is_empty()))
        .collect();
    if edges.is_empty() {
        return Err(format!(
            "no tile edge of {TILE_EDGES:?} is listed (listed: {listed:?})"
        ));
    }
    Ok(edges)
}

/// PyTorch's `[cout][cin][3][3]` weights and the `cout` biases as the shader reads them:
/// `[3·dy + dx][ci][co]` in f16, then each bias as a high f16 and the f16 of the remainder.
pub fn pack_halves(weights: &[f32], bias: &[f32], cin: usize, cout: usize) -> Vec<f16> {
    assert_eq!(
        weights.len(),
        cout * cin * 9,
        "weights are [cout][cin][3][3]"
    );
    assert_eq!(bias.len(), cout, "one bias per output channel");
    let mut packed = vec![f16::ZERO; weights.len()];
    for co in 0..cout {
        for ci in 0..cin {
            for tap in 0..9 {
                packed[(tap * cin + ci) * cout + co] =
                    f16::from_f32(weights[(co * cin + ci) * 9 + tap]);
            }
        }
    }
    for &b in bias {
        let high = f16::from_f32(b);
        packed.push(high);
        packed.push(f16::from_f32(b - high.to_f32()));
    }
    packed
}

/// A layer's weights in the shader's layout ([`pack_halves`]), eight f16 to a vec4 of the packed
/// weights buffer (its bytes; the last vec4 zero-padded).
pub fn pack_weights(layer: &FoldedLayer) -> Vec<[f32; 4]> {
    let (cin, cout) = (layer.spec.cin, layer.spec.cout);
    let halves = pack_halves(&layer.weight, &layer.bias, cin, cout);
    halves
        .chunks(8)
        .map(|chunk| {
            let mut bits = [0u16; 8];
            for (b, h) in bits.iter_mut().zip(chunk) {
                *b = h.to_bits();
            }
            std::array::from_fn(|i| {
                f32::from_bits(u32::from(bits[2 * i]) | (u32::from(bits[2 * i + 1]) << 16))
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn validate(edge: u32) -> naga::Module {
        let src = source(edge).expect("a tile edge of the shader");
        let module = naga::front::wgsl::parse_str(&src)
            .unwrap_or_else(|e| panic!("edge {edge} does not parse:\n{}", e.emit_to_string(&src)));
        // The capabilities a device with `COOPERATIVE_MATRIX_FEATURES` gives its shaders.
        let caps = naga::valid::Capabilities::SHADER_FLOAT16
            | naga::valid::Capabilities::COOPERATIVE_MATRIX;
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), caps)
            .validate(&module)
            .unwrap_or_else(|e| panic!("edge {edge} does not validate: {e:?}"));
        module
    }

    #[test]
    fn both_tile_edges_validate_with_the_cooperative_capabilities() {
        for edge in TILE_EDGES {
            let module = validate(edge);
            assert!(module.entry_points.iter().any(|e| e.name == ENTRY_POINT));
            let tile = module
                .constants
                .iter()
                .find(|(_, c)| c.name.as_deref() == Some("TILE"))
                .map(|(_, c)| &module.global_expressions[c.init]);
            assert!(
                matches!(tile, Some(naga::Expression::Literal(naga::Literal::U32(e))) if *e == edge),
                "edge {edge}: TILE is {tile:?}"
            );
        }
        assert!(source(12).is_none());
    }

    #[test]
    fn without_the_capability_the_shader_is_refused() {
        let src = source(8).unwrap();
        let module = naga::front::wgsl::parse_str(&src).unwrap();
        let refused = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::SHADER_FLOAT16,
        )
        .validate(&module);
        assert!(refused.is_err(), "validated without COOPERATIVE_MATRIX");
    }

    #[test]
    fn constants_match_the_shader() {
        let module = validate(8);
        let constant = |name: &str| {
            let (_, c) = module
                .constants
                .iter()
                .find(|(_, c)| c.name.as_deref() == Some(name))
                .unwrap_or_else(|| panic!("no constant {name}"));
            module.global_expressions[c.init].clone()
        };
        assert_eq!(
            constant("MAX_CIN"),
            naga::Expression::Literal(naga::Literal::U32(MAX_CIN))
        );
        assert!(module
            .types
            .iter()
            .any(|(_, t)| t.name.as_deref() == Some("ConvParams")));
    }

    #[test]
    fn weights_are_packed_tap_major_then_the_bias_in_two_parts() {
        let (cin, cout) = (2, 3);
        let weights: Vec<f32> = (0..cout * cin * 9).map(|i| i as f32).collect();
        let bias = [0.1f32, -2.5, 1e-3];
        let packed = pack_halves(&weights, &bias, cin, cout);
        // Output channel 2, input channel 1, tap (1, 2) = 5.
        assert_eq!(
            packed[(5 * cin + 1) * cout + 2].to_f32(),
            ((2 * cin + 1) * 9 + 5) as f32
        );
        for (co, &b) in bias.iter().enumerate() {
            let at = 9 * cin * cout + 2 * co;
            let sum = packed[at].to_f32() + packed[at + 1].to_f32();
            // The remainder is an f16 too: 2⁻²² of |b|, or f16's subnormal step 2⁻²⁴ / 2.
            let bound = (b.abs() * 2f32.powi(-21)).max(2f32.powi(-25));
            assert!((sum - b).abs() <= bound, "{sum} vs {b}");
        }
    }

    #[test]
    fn the_packed_vec4s_hold_the_halves_in_order() {
        let spec = crate::model::opm_layers(&crate::model::ModelConfig::default())[1].clone();
        let layer = FoldedLayer::from_fn(spec, |i| (i % 7) as f32 - 3.0);
        let halves = pack_halves(&layer.weight, &layer.bias, layer.spec.cin, layer.spec.cout);
        let vec4s = pack_weights(&layer);
        assert_eq!(vec4s.len(), halves.len().div_ceil(8));
        let bytes: &[u8] = bytemuck::cast_slice(&vec4s);
        for (i, h) in halves.iter().enumerate() {
            assert_eq!(
                u16::from_le_bytes([bytes[2 * i], bytes[2 * i + 1]]),
                h.to_bits()
            );
        }
    }

    #[test]
    fn runnable_edges_follow_the_list_and_lavapipe() {
        let info = |driver: &str, device_type, lanes: (u32, u32)| wgpu::AdapterInfo {
            driver: driver.into(),
            device_type,
            subgroup_min_size: lanes.0,
            subgroup_max_size: lanes.1,
            ..wgpu::AdapterInfo::new(wgpu::DeviceType::Other, wgpu::Backend::Vulkan)
        };
        let gpu = info("NVIDIA", wgpu::DeviceType::DiscreteGpu, (32, 32));
        assert_eq!(runnable_edges(&gpu, &[16]), Ok(vec![16]));
        assert!(runnable_edges(&gpu, &[]).is_err());
        let amd = info("radv", wgpu::DeviceType::DiscreteGpu, (32, 64));
        assert!(runnable_edges(&amd, &[16]).is_err());
        let lavapipe = info("llvmpipe", wgpu::DeviceType::Cpu, (8, 8));
        assert_eq!(runnable_edges(&lavapipe, &[8]), Ok(vec![8, 16]));
        assert!(runnable_edges(&lavapipe, &[]).is_err());
        let wide = info("llvmpipe", wgpu::DeviceType::Cpu, (16, 16));
        assert!(runnable_edges(&wide, &[8]).is_err());
    }

    #[test]
    fn eligibility_and_workgroups() {
        let opm = crate::model::opm_layers(&crate::model::ModelConfig::default());
        // Blocks 1–5 at both edges; block 0 (13 channels in) and the head (1 out) at neither.
        for edge in TILE_EDGES {
            let runs: Vec<bool> = opm.iter().map(|l| eligible(l, edge)).collect();
            assert_eq!(
                runs,
                [false, true, true, true, true, true, false],
                "edge {edge}"
            );
        }
        assert!(!crate::model::drm_layers().iter().any(|l| eligible(l, 16)));
        assert_eq!(workgroups(21, 13, 8), [3, 13, 1]);
        assert_eq!(workgroups(21, 13, 16), [2, 13, 1]);
    }
}
