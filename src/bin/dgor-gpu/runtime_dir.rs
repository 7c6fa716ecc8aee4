//! A private `XDG_RUNTIME_DIR` for headless runs, so the Vulkan loader's window-system probe does
//! not print "XDG_RUNTIME_DIR is invalid or not set in the environment" on every command.
//!
//! When the variable is unset, or is not an existing directory owned by this user, it is pointed
//! at `<temp dir>/dgor-gpu-runtime-<uid>`, created once with mode 0700 and reused. A directory of
//! that name that is a symbolic link, belongs to someone else or is open to others is not used;
//! the variable is then left alone (the loader's message is harmless). Nothing else reads the
//! directory: the loader only looks for a display socket there and finds none.

/// Sets `XDG_RUNTIME_DIR` to the private directory when needed. Call it first in `main`, before
/// any thread or wgpu instance exists.
#[cfg(unix)]
pub fn ensure_runtime_dir() {
    use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
    use std::path::Path;

    // SAFETY: geteuid has no preconditions and cannot fail.
    let uid = unsafe { libc::geteuid() };
    let owned_dir =
        |path: &Path| std::fs::metadata(path).is_ok_and(|m| m.is_dir() && m.uid() == uid);
    if std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|dir| owned_dir(Path::new(&dir))) {
        return;
    }
    let dir = std::env::temp_dir().join(format!("dgor-gpu-runtime-{uid}"));
    let _ = std::fs::DirBuilder::new().mode(0o700).create(&dir);
    // Checked without following links, after creation, whoever created it.
    let private = std::fs::symlink_metadata(&dir).is_ok_and(|m| {
        m.file_type().is_dir() && m.uid() == uid && m.permissions().mode() & 0o077 == 0
    });
    if private {
        std::env::set_var("XDG_RUNTIME_DIR", &dir);
    }
}

/// Elsewhere there is no such variable to set.
#[cfg(not(unix))]
pub fn ensure_runtime_dir() {}
