// The storage of the subgroup convolution families: bindings 1–4 and their accessors in the
// word size the module is assembled for, then the weight texture (binding 5). The host defines
// STORAGE_U64 for 64-bit words (src/gpu/kernels/storage.rs `StorageWords`); without it the
// words are vec4<f32>. Another layout (f16, say) would be one more define and prelude here.
#ifdef STORAGE_U64
#import storage_u64
#else
#import storage_f32
#endif
#import weight_texels
