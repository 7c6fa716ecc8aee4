//! The checked-in header is what cbindgen makes of src/ today: regenerated in memory with
//! cbindgen.toml and compared byte for byte.

use std::path::Path;

#[test]
fn checked_in_header_is_current() {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(crate_dir.join("cbindgen.toml"))
        .expect("bindings/c/cbindgen.toml parses");
    let bindings = cbindgen::Builder::new()
        .with_config(config)
        .with_src(crate_dir.join("src/lib.rs"))
        .generate()
        .expect("cbindgen generates the header from bindings/c/src");
    let mut generated = Vec::new();
    bindings.write(&mut generated);

    let header_path = crate_dir.join("include/dgor_gpu.h");
    if std::env::var("DGOR_UPDATE_HEADER").is_ok_and(|v| v == "1") {
        std::fs::write(&header_path, &generated).expect("write include/dgor_gpu.h");
        eprintln!("wrote {}", header_path.display());
        return;
    }
    let checked_in = std::fs::read(&header_path).unwrap_or_default();
    if checked_in != generated {
        let first_difference = checked_in
            .split(|&b| b == b'\n')
            .zip(generated.split(|&b| b == b'\n'))
            .position(|(a, b)| a != b)
            .map_or_else(
                || "one is a prefix of the other".to_string(),
                |line| format!("first difference at line {}", line + 1),
            );
        panic!(
            "bindings/c/include/dgor_gpu.h is out of date with bindings/c/src ({first_difference}; \
             {} bytes checked in, {} generated). Regenerate it with\n  \
             DGOR_UPDATE_HEADER=1 cargo test -p dgor-gpu-c --test header\nand commit it.",
            checked_in.len(),
            generated.len()
        );
    }
}
