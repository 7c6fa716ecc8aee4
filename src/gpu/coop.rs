//! The cooperative-matrix 3×3 convolution (shaders/conv3x3_coop.wgsl): its source at each tile
//! edge, its uniform struct, its weight packing and its workgroup count. A prototype for the
//! half-precision path, not yet part of any plan; tests/coop_conv.rs runs it.

use half::f16;

use super::kernels::compose::compose_source;

/// The shader as written (tile edge 8, or 16 with the define `TILE_16`).
const SOURCE: &str = include_str!("../../shaders/conv3x3_coop.wgsl");

/// The entry point.
pub const ENTRY_POINT: &str = "conv3x3_coop";

/// The widest input the shader's workgroup copy holds (`MAX_CIN` in the shader).
pub const MAX_CIN: u32 = 128;

/// The tile edges the shader is written for.
pub const TILE_EDGES: [u32; 2] = [8, 16];

/// The shader at tile edge `edge` (8 or 16; `None` otherwise), assembled by the shader
/// preprocessor with `TILE_16` defined for 16.
pub fn source(edge: u32) -> Option<String> {
    let defines: &[&str] = match edge {
        8 => &[],
        16 => &["TILE_16"],
        _ => return None,
    };
    let source = compose_source("conv3x3_coop", SOURCE, defines)
        .unwrap_or_else(|e| panic!("shaders/conv3x3_coop.wgsl: {e}"));
    Some(source)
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

/// The shader's uniform. Keep in sync with `Conv3x3CoopParams` in shaders/conv3x3_coop.wgsl
/// (checked by the naga test below).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Conv3x3CoopParams {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Input channels: a multiple of the tile edge, at most [`MAX_CIN`].
    pub cin: u32,
    /// Output channels: a multiple of the tile edge.
    pub cout: u32,
}

impl Conv3x3CoopParams {
    /// Whether the shader at tile edge `edge` can run this layer (`cin`, `cout` multiples of the
    /// edge, `cin ≤ MAX_CIN`, a non-empty image).
    pub fn fits(&self, edge: u32) -> bool {
        self.width > 0
            && self.height > 0
            && self.cin > 0
            && self.cout > 0
            && self.cin % edge == 0
            && self.cout % edge == 0
            && self.cin <= MAX_CIN
    }

    /// Workgroups of one dispatch: `(⌈width / E⌉, height, cout / E)`.
    pub fn workgroups(&self, edge: u32) -> [u32; 3] {
        [self.width.div_ceil(edge), self.height, self.cout / edge]
    }
}

/// PyTorch's `[cout][cin][3][3]` weights as the shader reads them, `[3·dy + dx][ci][co]` in f16.
pub fn pack_weights(weights: &[f32], cin: usize, cout: usize) -> Vec<f16> {
    assert_eq!(
        weights.len(),
        cout * cin * 9,
        "weights are [cout][cin][3][3]"
    );
    let mut packed = vec![f16::ZERO; weights.len()];
    for co in 0..cout {
        for ci in 0..cin {
            for tap in 0..9 {
                packed[(tap * cin + ci) * cout + co] =
                    f16::from_f32(weights[(co * cin + ci) * 9 + tap]);
            }
        }
    }
    packed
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
    fn params_and_constants_match_the_shader() {
        let module = validate(8);
        let (_, ty) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some("Conv3x3CoopParams"))
            .expect("the shader declares Conv3x3CoopParams");
        let naga::TypeInner::Struct { ref members, span } = ty.inner else {
            panic!("Conv3x3CoopParams is not a struct");
        };
        assert_eq!(span as usize, std::mem::size_of::<Conv3x3CoopParams>());
        let names: Vec<_> = members.iter().filter_map(|m| m.name.as_deref()).collect();
        assert_eq!(names, ["width", "height", "cin", "cout"]);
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
        assert_eq!(
            constant("LEAKY_SLOPE"),
            naga::Expression::Literal(naga::Literal::F32(crate::model::LEAKY_SLOPE))
        );
    }

    #[test]
    fn weights_are_packed_tap_major() {
        let (cin, cout) = (2, 3);
        let weights: Vec<f32> = (0..cout * cin * 9).map(|i| i as f32).collect();
        let packed = pack_weights(&weights, cin, cout);
        // Output channel 2, input channel 1, tap (1, 2) = 5.
        assert_eq!(
            packed[(5 * cin + 1) * cout + 2].to_f32(),
            ((2 * cin + 1) * 9 + 5) as f32
        );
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
        let p = Conv3x3CoopParams {
            width: 21,
            height: 13,
            cin: 64,
            cout: 16,
        };
        assert!(p.fits(8) && p.fits(16));
        assert_eq!(p.workgroups(8), [3, 13, 2]);
        assert_eq!(p.workgroups(16), [2, 13, 1]);
        assert!(!Conv3x3CoopParams { cin: 24, ..p }.fits(16));
        assert!(!Conv3x3CoopParams { cin: 256, ..p }.fits(8));
    }
}
