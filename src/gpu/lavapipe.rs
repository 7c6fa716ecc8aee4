//! lavapipe (Mesa's CPU Vulkan driver) settings that a process must choose before it creates its
//! first Vulkan instance: the driver reads them once, when it loads.
//!
//! **The vector width.** llvmpipe (lavapipe's code generator) reads `LP_NATIVE_VECTOR_WIDTH`:
//! 256 bits (8-lane subgroups) is its default, also on AVX-512 CPUs; 512 makes subgroups 16 lanes
//! wide. dgor-gpu leaves the default alone. naga writes `subgroupBroadcast` as a SPIR-V shuffle,
//! which Mesa 25.0's llvmpipe compiles to one `vpermd` at 8 lanes but to a loop over the lanes at
//! 16, and the subgroup kernels broadcast their weights: a 640×512 frame took 2.7 s at 256 bits
//! and 15.0 s at 512 on an AVX-512 Xeon (docs/PERFORMANCE.md, "The shader cache and the vector
//! width"). Every kernel is still correct at 16 lanes (scripts/test.sh runs the variants there).
//!
//! **The shader cache.** Mesa keys its on-disk shader cache on the shader, the LLVM build and the
//! CPU, but not on `LP_NATIVE_VECTOR_WIDTH`: a shader compiled at one width is reused at the
//! other, so one run at 512 bits made later runs at 256 as slow as 512 (and the reverse made a
//! "512-bit" run test 8-lane code). [`isolate_shader_cache`] gives each width its own cache.

use std::path::{Path, PathBuf};

/// The variable llvmpipe reads for its vector width in bits.
pub const VECTOR_WIDTH_ENV: &str = "LP_NATIVE_VECTOR_WIDTH";
/// The variable Mesa reads for the directory of its on-disk shader cache.
pub const SHADER_CACHE_DIR_ENV: &str = "MESA_SHADER_CACHE_DIR";
/// The variable that turns Mesa's on-disk shader cache off.
pub const SHADER_CACHE_DISABLE_ENV: &str = "MESA_SHADER_CACHE_DISABLE";

/// The shader cache directory for llvmpipe's vector width `width` (the value of
/// `LP_NATIVE_VECTOR_WIDTH`; unset or empty is Mesa's default width):
/// `<cache_home>/dgor-gpu/mesa-shader-cache-<width>`, with `default` for the default and only
/// the digits of anything else, so that no value names another directory.
pub fn shader_cache_dir(cache_home: &Path, width: Option<&str>) -> PathBuf {
    let digits: String = width
        .unwrap_or("")
        .chars()
        .filter(char::is_ascii_digit)
        .collect();
    let name = if digits.is_empty() {
        "default".to_string()
    } else {
        format!("lp{digits}")
    };
    cache_home
        .join("dgor-gpu")
        .join(format!("mesa-shader-cache-{name}"))
}

/// The directory [`isolate_shader_cache`] would set, given a lookup of the process environment:
/// `None` when the user chose a cache directory (an empty value counts as not chosen), turned the
/// cache off, or there is no cache home (`XDG_CACHE_HOME` when absolute, else `$HOME/.cache`).
pub fn cache_dir_to_set(var: impl Fn(&str) -> Option<String>) -> Option<PathBuf> {
    let chosen = |name: &str| var(name).is_some_and(|v| !v.trim().is_empty());
    if chosen(SHADER_CACHE_DIR_ENV) {
        return None;
    }
    if var(SHADER_CACHE_DISABLE_ENV).is_some_and(|v| {
        let v = v.trim().to_ascii_lowercase();
        !(v.is_empty() || v == "0" || v == "false" || v == "no")
    }) {
        return None;
    }
    let cache_home = var("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .filter(|p| p.is_absolute())
        .or_else(|| {
            var("HOME")
                .filter(|h| !h.trim().is_empty())
                .map(|h| Path::new(&h).join(".cache"))
        })?;
    Some(shader_cache_dir(
        &cache_home,
        var(VECTOR_WIDTH_ENV).as_deref(),
    ))
}

/// Gives this process's Mesa shader cache a directory of its own per llvmpipe vector width (see
/// the module documentation), unless the user chose a directory or turned the cache off. Sets
/// `MESA_SHADER_CACHE_DIR` and returns the directory it set; Mesa creates it on first use.
///
/// Call it at the start of `main`, before any Vulkan instance exists (Mesa reads the variable
/// when the driver loads) and before other threads start (it changes the process environment).
/// The `dgor-gpu` CLI and the Python binding call it; an embedder that runs on lavapipe calls it
/// before creating its own `wgpu::Instance`. On a GPU driver of Mesa (radv, anv) it moves that
/// driver's cache for this process too, which costs one cold start.
pub fn isolate_shader_cache() -> Option<PathBuf> {
    let dir = cache_dir_to_set(|name| std::env::var(name).ok())?;
    std::env::set_var(SHADER_CACHE_DIR_ENV, &dir);
    Some(dir)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn lookup(vars: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let map: HashMap<String, String> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |name| map.get(name).cloned()
    }

    #[test]
    fn each_vector_width_gets_its_own_cache_directory() {
        let home = Path::new("/home/u/.cache");
        let default = shader_cache_dir(home, None);
        assert_eq!(
            default,
            Path::new("/home/u/.cache/dgor-gpu/mesa-shader-cache-default")
        );
        assert_eq!(shader_cache_dir(home, Some(" ")), default);
        assert_eq!(
            shader_cache_dir(home, Some("512")),
            Path::new("/home/u/.cache/dgor-gpu/mesa-shader-cache-lp512")
        );
        assert_ne!(
            shader_cache_dir(home, Some("256")),
            shader_cache_dir(home, Some("512"))
        );
        // Only digits reach the name: no value points outside the cache home.
        assert_eq!(
            shader_cache_dir(home, Some("../../etc/512")),
            shader_cache_dir(home, Some("512"))
        );
    }

    #[test]
    fn the_users_cache_choice_wins() {
        let set = |vars: &[(&str, &str)]| cache_dir_to_set(lookup(vars));
        assert_eq!(
            set(&[("HOME", "/home/u")]),
            Some(PathBuf::from(
                "/home/u/.cache/dgor-gpu/mesa-shader-cache-default"
            ))
        );
        assert_eq!(
            set(&[
                ("HOME", "/home/u"),
                ("XDG_CACHE_HOME", "/c"),
                (VECTOR_WIDTH_ENV, "512")
            ]),
            Some(PathBuf::from("/c/dgor-gpu/mesa-shader-cache-lp512"))
        );
        // A relative XDG_CACHE_HOME is ignored, as the XDG specification says.
        assert_eq!(
            set(&[("HOME", "/home/u"), ("XDG_CACHE_HOME", "rel")]),
            Some(PathBuf::from(
                "/home/u/.cache/dgor-gpu/mesa-shader-cache-default"
            ))
        );
        assert_eq!(
            set(&[("HOME", "/home/u"), (SHADER_CACHE_DIR_ENV, "/mine")]),
            None
        );
        assert!(set(&[("HOME", "/home/u"), (SHADER_CACHE_DIR_ENV, "")]).is_some());
        assert_eq!(
            set(&[("HOME", "/home/u"), (SHADER_CACHE_DISABLE_ENV, "true")]),
            None
        );
        assert!(set(&[("HOME", "/home/u"), (SHADER_CACHE_DISABLE_ENV, "false")]).is_some());
        assert_eq!(set(&[]), None);
    }
}
