//! Writing outputs safely: each file is written to a temporary file in its destination folder
//! and renamed over the destination only when complete, so a failed run leaves no partial file
//! and an existing file untouched.

use std::io::Write;
use std::path::{Path, PathBuf};

use tempfile::NamedTempFile;

use super::extension;
use super::openexr::encode_exr;
use super::pfm::encode_pfm;
use crate::{Error, Result};

/// The formats outputs are written in, chosen by the destination's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputFormat {
    /// float32 single-channel OpenEXR, channel `Y` (`.exr`).
    Exr,
    /// Little-endian single-channel PFM (`.pfm`).
    Pfm,
    /// 8-bit grey PNG of a `[0, 1]` map (`.png`): for the occlusion probability.
    Png8,
}

impl OutputFormat {
    /// The format `path`'s extension asks for, if it is one of `allowed`.
    pub fn from_path(path: &Path, allowed: &[OutputFormat]) -> std::result::Result<Self, String> {
        let ext = extension(path);
        let found = match ext.as_str() {
            "exr" => Some(Self::Exr),
            "pfm" => Some(Self::Pfm),
            "png" => Some(Self::Png8),
            _ => None,
        };
        found.filter(|f| allowed.contains(f)).ok_or_else(|| {
            let names: Vec<&str> = allowed.iter().map(|f| f.extension()).collect();
            format!(
                "{}: unsupported output extension {:?}; use {}",
                path.display(),
                if ext.is_empty() {
                    "(none)".to_string()
                } else {
                    format!(".{ext}")
                },
                names.join(" or ")
            )
        })
    }

    /// `.exr`, `.pfm` or `.png`.
    pub fn extension(self) -> &'static str {
        match self {
            Self::Exr => ".exr",
            Self::Pfm => ".pfm",
            Self::Png8 => ".png",
        }
    }

    /// Encodes a `width×height` single-channel map in this format.
    pub fn encode(
        self,
        width: usize,
        height: usize,
        values: &[f32],
    ) -> std::result::Result<Vec<u8>, String> {
        match self {
            Self::Exr => encode_exr(width, height, values),
            Self::Pfm => Ok(encode_pfm(width, height, values)),
            Self::Png8 => {
                // Probabilities to 0…255; NaN (which the network never produces) becomes 0.
                let codes: Vec<u8> = values
                    .iter()
                    .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
                    .collect();
                encode_png(width, height, image::ExtendedColorType::L8, &codes)
            }
        }
    }
}

/// Encodes 8-bit pixels (`L8` or `Rgb8`) as PNG.
pub(crate) fn encode_png(
    width: usize,
    height: usize,
    color: image::ExtendedColorType,
    pixels: &[u8],
) -> std::result::Result<Vec<u8>, String> {
    use image::ImageEncoder;
    let mut out = Vec::new();
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    // Previews are photographs of noise-like maps: the best compression halves them.
    PngEncoder::new_with_quality(&mut out, CompressionType::Best, FilterType::Adaptive)
        .write_image(pixels, width as u32, height as u32, color)
        .map_err(|e| format!("cannot encode PNG: {e}"))?;
    Ok(out)
}

/// A complete file waiting in its destination folder to be renamed into place.
#[derive(Debug)]
pub struct PendingWrite {
    path: PathBuf,
    temp: NamedTempFile,
}

/// Writes `bytes` to a temporary file beside `path`; nothing at `path` changes yet. Dropping the
/// result deletes the temporary file.
pub fn stage(path: &Path, bytes: &[u8]) -> Result<PendingWrite> {
    let io_error = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".dgor-").suffix(".tmp");
    // NamedTempFile defaults to mode 0600; outputs should get the usual 0666 & !umask.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut temp = builder.tempfile_in(folder).map_err(io_error)?;
    temp.write_all(bytes).map_err(io_error)?;
    temp.as_file().sync_all().map_err(io_error)?;
    Ok(PendingWrite {
        path: path.to_path_buf(),
        temp,
    })
}

impl PendingWrite {
    /// The destination.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Renames the temporary file over the destination.
    pub fn commit(self) -> Result<()> {
        let path = self.path;
        self.temp.persist(&path).map_err(|e| Error::Io {
            path,
            source: e.error,
        })?;
        Ok(())
    }
}

/// Writes a whole file atomically: [`stage`], then [`PendingWrite::commit`].
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    stage(path, bytes)?.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_come_from_the_extension() {
        let all = [OutputFormat::Exr, OutputFormat::Pfm, OutputFormat::Png8];
        assert_eq!(
            OutputFormat::from_path(Path::new("a/b.EXR"), &all),
            Ok(OutputFormat::Exr)
        );
        assert_eq!(
            OutputFormat::from_path(Path::new("b.pfm"), &all),
            Ok(OutputFormat::Pfm)
        );
        let err = OutputFormat::from_path(Path::new("b.png"), &all[..2]).unwrap_err();
        assert!(err.contains(".exr or .pfm"), "{err}");
        assert!(OutputFormat::from_path(Path::new("b"), &all)
            .unwrap_err()
            .contains("(none)"));
    }

    #[test]
    fn staged_files_appear_only_on_commit_and_vanish_when_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.bin");
        std::fs::write(&path, b"old").unwrap();
        let pending = stage(&path, b"new").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        drop(pending);
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            1,
            "temp file left behind"
        );
        write_atomic(&path, b"new").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
    }

    #[test]
    fn a_missing_folder_is_an_error_naming_the_file() {
        let err = write_atomic(Path::new("/nonexistent-dir-dgor/x.exr"), b"x").unwrap_err();
        assert!(
            err.to_string().contains("/nonexistent-dir-dgor/x.exr"),
            "{err}"
        );
    }
}
