//! Coloured point clouds from a refined disparity: reprojection and binary PLY output.
//!
//! 3D reconstruction is what surgeons use depth for. A pixel `(x, y)` with disparity `d` is
//! reprojected either with a rectified pinhole pair (`Z = f·B/d`, `X = (x − cx)·Z/f`,
//! `Y = (y − cy)·Z/f`) or with OpenCV's 4×4 `Q` matrix from `stereoRectify`
//! (`[X Y Z W]ᵀ = Q·[x y d 1]ᵀ`, point `= (X, Y, Z)/W`). Units are those of the baseline (or of
//! `Q`), typically millimetres.

use std::io::Write;

/// How disparities become 3D points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reprojection {
    /// A rectified pinhole pair.
    Pinhole {
        /// Focal length in pixels.
        focal_px: f64,
        /// Baseline (its unit is the cloud's unit).
        baseline: f64,
        /// Principal point column.
        cx: f64,
        /// Principal point row.
        cy: f64,
    },
    /// OpenCV's disparity-to-depth matrix, row-major.
    Q([[f64; 4]; 4]),
}

impl Reprojection {
    /// The 3D point of pixel `(x, y)` at disparity `d`, or None when it has no finite point.
    pub fn point(&self, x: f64, y: f64, d: f64) -> Option<[f64; 3]> {
        if !d.is_finite() || d <= 0.0 {
            return None;
        }
        let p = match *self {
            Reprojection::Pinhole {
                focal_px,
                baseline,
                cx,
                cy,
            } => {
                let z = focal_px * baseline / d;
                [(x - cx) * z / focal_px, (y - cy) * z / focal_px, z]
            }
            Reprojection::Q(q) => {
                let v = [x, y, d, 1.0];
                let row = |r: usize| (0..4).map(|c| q[r][c] * v[c]).sum::<f64>();
                let w = row(3);
                if w == 0.0 {
                    return None;
                }
                [row(0) / w, row(1) / w, row(2) / w]
            }
        };
        p.iter().all(|c| c.is_finite()).then_some(p)
    }

    /// Parses a Q matrix written as 16 numbers (whitespace, comma or bracket separated).
    pub fn parse_q(text: &str) -> Option<Self> {
        let values: Vec<f64> = text
            .split(|c: char| c.is_whitespace() || matches!(c, ',' | ';' | '[' | ']'))
            .filter(|s| !s.is_empty())
            .map(str::parse)
            .collect::<Result<_, _>>()
            .ok()?;
        if values.len() != 16 {
            return None;
        }
        let mut q = [[0.0; 4]; 4];
        for (i, v) in values.into_iter().enumerate() {
            q[i / 4][i % 4] = v;
        }
        Some(Reprojection::Q(q))
    }
}

/// Writes a binary little-endian PLY of every pixel with a finite point; returns the count.
///
/// `rgb` is interleaved `[0,1]` RGB of the left image, `disparity` the refined disparity, both
/// row-major `width×height`.
pub fn write_ply(
    out: &mut impl Write,
    width: usize,
    height: usize,
    rgb: &[f32],
    disparity: &[f32],
    reprojection: &Reprojection,
) -> std::io::Result<usize> {
    let mut points = Vec::new();
    for y in 0..height {
        for x in 0..width {
            let i = y * width + x;
            if let Some(p) = reprojection.point(x as f64, y as f64, disparity[i] as f64) {
                let c = |k: usize| (rgb[i * 3 + k].clamp(0.0, 1.0) * 255.0).round() as u8;
                points.push((p, [c(0), c(1), c(2)]));
            }
        }
    }
    write!(
        out,
        "ply\nformat binary_little_endian 1.0\ncomment dgor-gpu refined disparity\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n",
        points.len()
    )?;
    let mut record = [0u8; 15];
    for (p, c) in &points {
        for (k, v) in p.iter().enumerate() {
            record[k * 4..k * 4 + 4].copy_from_slice(&(*v as f32).to_le_bytes());
        }
        record[12..].copy_from_slice(c);
        out.write_all(&record)?;
    }
    Ok(points.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pinhole_and_q_agree() {
        let (f, b, cx, cy) = (1035.0, 4.4, 640.0, 512.0);
        let pinhole = Reprojection::Pinhole {
            focal_px: f,
            baseline: b,
            cx,
            cy,
        };
        // OpenCV's Q for a rectified pair with equal principal points: Tx = −b.
        let q = Reprojection::parse_q(&format!(
            "1 0 0 {} 0 1 0 {} 0 0 0 {f} 0 0 {} 0",
            -cx,
            -cy,
            1.0 / b
        ))
        .unwrap();
        let a = pinhole.point(700.0, 300.0, 50.0).unwrap();
        let b2 = q.point(700.0, 300.0, 50.0).unwrap();
        for k in 0..3 {
            assert!((a[k] - b2[k]).abs() < 1e-9, "{a:?} vs {b2:?}");
        }
        // Z = f·B/d = 1035 · 4.4 / 50.
        assert!((a[2] - 91.08).abs() < 1e-9);
        assert_eq!(pinhole.point(1.0, 1.0, 0.0), None);
        assert_eq!(pinhole.point(1.0, 1.0, f64::NAN), None);
    }

    #[test]
    fn ply_has_header_and_one_record_per_valid_pixel() {
        let rgb = vec![0.5; 2 * 2 * 3];
        let disparity = [10.0, f32::NAN, 20.0, 0.0];
        let r = Reprojection::Pinhole {
            focal_px: 100.0,
            baseline: 5.0,
            cx: 0.0,
            cy: 0.0,
        };
        let mut bytes = Vec::new();
        assert_eq!(
            write_ply(&mut bytes, 2, 2, &rgb, &disparity, &r).unwrap(),
            2
        );
        let header_end = bytes
            .windows(11)
            .position(|w| w == b"end_header\n")
            .unwrap()
            + 11;
        let header = std::str::from_utf8(&bytes[..header_end]).unwrap();
        assert!(header.contains("element vertex 2"));
        assert_eq!(bytes.len() - header_end, 2 * 15);
        // First point: pixel (0,0), Z = 100·5/10 = 50.
        let z = f32::from_le_bytes(bytes[header_end + 8..header_end + 12].try_into().unwrap());
        assert_eq!(z, 50.0);
    }

    #[test]
    fn malformed_q_is_rejected() {
        assert_eq!(Reprojection::parse_q("1 2 3"), None);
        assert_eq!(
            Reprojection::parse_q("a b c d e f g h i j k l m n o p"),
            None
        );
    }
}
