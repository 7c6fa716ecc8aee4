//! Where frames come from: the built-in scene, or folders of left images, disparities and depths.

use std::path::{Path, PathBuf};

use crate::scene::{synthetic_frame, CpuFrame};

/// Where frames come from.
pub enum Source {
    /// The built-in animated scene.
    Synthetic { width: usize, height: usize },
    /// The user's folders, paired by file stem: (left, disparity, depth).
    Folders {
        width: usize,
        height: usize,
        files: Vec<(PathBuf, PathBuf, PathBuf)>,
    },
}

impl Source {
    pub fn size(&self) -> (usize, usize) {
        match self {
            Source::Synthetic { width, height } | Source::Folders { width, height, .. } => {
                (*width, *height)
            }
        }
    }

    /// Fills `frame` with frame `index` (sequences loop).
    pub fn frame(&self, index: usize, frame: &mut CpuFrame) -> Result<(), String> {
        match self {
            Source::Synthetic { width, height } => {
                synthetic_frame(*width, *height, index, frame);
                Ok(())
            }
            Source::Folders {
                files,
                width,
                height,
            } => {
                let (l, d, z) = &files[index % files.len()];
                let limits = dgor_gpu::io::Limits::default();
                let left = dgor_gpu::io::left::read_left(l, &limits).map_err(|e| e.to_string())?;
                let options = dgor_gpu::io::map::MapOptions {
                    limits,
                    ..Default::default()
                };
                let disparity =
                    dgor_gpu::io::map::read_map(d, &options).map_err(|e| e.to_string())?;
                let depth = dgor_gpu::io::map::read_map(z, &options).map_err(|e| e.to_string())?;
                for (what, w, h) in [
                    ("left", left.width, left.height),
                    ("disparity", disparity.width, disparity.height),
                    ("depth", depth.width, depth.height),
                ] {
                    if (w, h) != (*width, *height) {
                        return Err(format!(
                            "{what} of frame {index} is {w}×{h}, the sequence is {width}×{height}"
                        ));
                    }
                }
                frame.rgba.clear();
                frame.rgba.extend(
                    left.rgb
                        .chunks_exact(3)
                        .flat_map(|p| [p[0], p[1], p[2], 1.0])
                        .map(|v| (v * 255.0).round() as u8),
                );
                frame.disparity = disparity.values;
                frame.depth = depth.values;
                Ok(())
            }
        }
    }

    pub fn len(&self) -> Option<usize> {
        match self {
            Source::Synthetic { .. } => None,
            Source::Folders { files, .. } => Some(files.len()),
        }
    }
}

/// Frame files in a folder, by stem.
fn files_by_stem(dir: &Path) -> Result<Vec<(String, PathBuf)>, String> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))? {
        let path = entry.map_err(|e| e.to_string())?.path();
        if let Some(stem) = path.file_stem().and_then(|s| s.to_str()) {
            if path.is_file() {
                out.push((stem.to_string(), path.clone()));
            }
        }
    }
    out.sort();
    Ok(out)
}

/// The frames of three folders that have a file of the same stem in each.
pub fn folder_source(left: &Path, disp: &Path, depth: &Path) -> Result<Source, String> {
    let disp_files = files_by_stem(disp)?;
    let depth_files = files_by_stem(depth)?;
    let find = |list: &[(String, PathBuf)], stem: &str| {
        list.iter().find(|(s, _)| s == stem).map(|(_, p)| p.clone())
    };
    let files: Vec<_> = files_by_stem(left)?
        .into_iter()
        .filter_map(|(stem, l)| Some((l, find(&disp_files, &stem)?, find(&depth_files, &stem)?)))
        .collect();
    let Some((first, _, _)) = files.first() else {
        return Err("no frame has a left image, a disparity and a depth with the same stem".into());
    };
    let image =
        dgor_gpu::io::left::read_left(first, &Default::default()).map_err(|e| e.to_string())?;
    Ok(Source::Folders {
        width: image.width,
        height: image.height,
        files,
    })
}
