//! Gives the shared library a SONAME on Linux, so programs linked against it record
//! `libdgor_gpu_c.so` (found through their rpath) rather than the path it was linked from.

fn main() {
    // Only this file decides the flags (by default any file of the package reruns it).
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,libdgor_gpu_c.so");
    }
}
