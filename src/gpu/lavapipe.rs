//! lavapipe (Mesa's CPU Vulkan driver) settings that a process must choose before it creates its
//! first Vulkan instance: the driver reads them once, when it loads.

/// The variable llvmpipe (lavapipe's code generator) reads for its vector width in bits: 256 is
/// Mesa's default on AVX2 CPUs, 512 uses AVX-512 and makes the subgroup 16 lanes wide.
pub const VECTOR_WIDTH_ENV: &str = "LP_NATIVE_VECTOR_WIDTH";

/// Whether to ask for 512-bit vectors: only when the user has not chosen a width (an empty value
/// counts as not chosen) and the CPU has AVX-512F.
pub fn wants_wide_vectors(user_value: Option<&str>, cpu_has_avx512f: bool) -> bool {
    cpu_has_avx512f && user_value.is_none_or(|v| v.trim().is_empty())
}

/// True when this CPU has AVX-512F.
pub fn cpu_has_avx512f() -> bool {
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    {
        std::arch::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
    {
        false
    }
}

/// Lets lavapipe use AVX-512 where the CPU has it: sets `LP_NATIVE_VECTOR_WIDTH=512` unless the
/// variable is already set, and returns whether it did.
///
/// Call it at the start of `main`, before any Vulkan instance exists (Mesa reads the variable
/// once, when the driver loads) and before other threads start (it changes the process
/// environment). It changes nothing for GPU drivers. The `dgor-gpu` CLI and the Python binding
/// call it; an embedder that wants the same calls it before creating its own `wgpu::Instance`.
/// Every kernel is correct at 8- and 16-lane subgroups (the test suite runs at both widths); set
/// `LP_NATIVE_VECTOR_WIDTH=256` to keep the narrower code.
pub fn prefer_avx512() -> bool {
    let user = std::env::var(VECTOR_WIDTH_ENV).ok();
    if wants_wide_vectors(user.as_deref(), cpu_has_avx512f()) {
        std::env::set_var(VECTOR_WIDTH_ENV, "512");
        true
    } else {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_an_avx512_cpu_without_a_chosen_width_gets_512_bits() {
        assert!(wants_wide_vectors(None, true));
        assert!(wants_wide_vectors(Some(""), true));
        assert!(!wants_wide_vectors(Some("256"), true));
        assert!(!wants_wide_vectors(Some("512"), true));
        assert!(!wants_wide_vectors(None, false));
        assert!(!wants_wide_vectors(Some(""), false));
    }
}
