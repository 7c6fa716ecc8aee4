// The storage of the subgroup convolution families: bindings 1–4 and their accessors in the
// word size the module is assembled for, then the weight texture (binding 5). The host defines
// STORAGE_U64 for 64-bit words (src/gpu/kernels/storage.rs `StorageWords`); without it the
// words are vec4<f32>. INPUT_F16, OUTPUT_F16 and EXTRA_F16 put that activation binding in half
// precision instead (shaders/storage_f16.wgsl; `Halves` on the host), whatever the word size of
// the others.

// Two vec4 side by side in a buffer: the unit of the paired accessors.
struct VecPair {
    a: vec4<f32>,
    b: vec4<f32>,
}

#import storage_f16
#ifdef STORAGE_U64
#import storage_u64
#else
#import storage_f32
#endif
#import weight_texels
