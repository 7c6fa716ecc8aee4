// The packed weights again, as the texels of a read-only rgba32float storage texture (binding
// 5): texel i is weight vec4 i of binding 1, row-major, WEIGHT_TEXELS_PER_ROW texels per row
// (src/gpu/weights.rs). On lavapipe (Mesa 25.0) a texel read is a branch-free gather, where a
// storage-buffer read is a bounds-checked sequence per lane and component; the Winograd GEMMs
// took 0.85–0.91 of their time reading their weights this way (docs/PERFORMANCE.md, "Weights as
// texels").
// Imported by shaders/storage.wgsl, after the storage bindings.

@group(0) @binding(5) var weight_texels: texture_storage_2d<rgba32float, read>;

// Texels per row of the weight texture (`gpu::weights::WEIGHT_TEXELS_PER_ROW`, checked by the
// kernel tests).
const WEIGHT_TEXELS_PER_ROW: u32 = 4096u;

// Weight vec4 `i`, the same value `load_weight(i)` reads from binding 1.
fn load_weight_texel(i: u32) -> vec4<f32> {
    return textureLoad(weight_texels, vec2<u32>(i % WEIGHT_TEXELS_PER_ROW, i / WEIGHT_TEXELS_PER_ROW));
}
