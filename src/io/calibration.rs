//! OpenCV's disparity-to-depth matrix `Q` (from `cv2.stereoRectify`) as calibration files hold
//! it: a `cv2.FileStorage` YAML or XML file, or 16 bare numbers.
//!
//! FileStorage writes a matrix as a node tagged `!!opencv-matrix` (YAML) or
//! `type_id="opencv-matrix"` (XML) with `rows`, `cols`, `dt` and `data`:
//!
//! ```text
//! %YAML:1.0                              <?xml version="1.0"?>
//! ---                                    <opencv_storage>
//! Q: !!opencv-matrix                     <Q type_id="opencv-matrix">
//!    rows: 4                               <rows>4</rows><cols>4</cols><dt>d</dt>
//!    cols: 4                               <data>1. 0. 0. -3.19e+02 ...</data></Q>
//!    dt: d                               </opencv_storage>
//!    data: [ 1., 0., 0., -3.19e+02, ... ]
//! ```
//!
//! This subset is read by hand (a few dozen lines) rather than with a YAML or XML crate: the
//! files come from one writer whose layout is fixed, other nodes (scalars, strings, sequences)
//! are skipped unparsed, and a general parser would add a dependency to every binding for it.
//! The node named `Q` is taken, or else the only 4×4 matrix; compressed `.yml.gz` files are
//! not read.

use std::path::Path;

use super::{format_error, read_bytes};
use crate::pointcloud::Reprojection;
use crate::Result;

/// Reads a Q matrix file (FileStorage YAML or XML, or 16 numbers); rows of the matrix.
pub fn read_q_matrix(path: &Path) -> Result<[[f64; 4]; 4]> {
    let bytes = read_bytes(path)?;
    decode_q_matrix(&bytes).map_err(format_error(path))
}

/// Decodes a Q matrix: an OpenCV FileStorage YAML or XML text (the node `Q`, or the only 4×4
/// matrix), or 16 numbers separated by whitespace, commas, semicolons or brackets, row-major.
/// Every entry must be finite.
pub fn decode_q_matrix(bytes: &[u8]) -> std::result::Result<[[f64; 4]; 4], String> {
    if bytes.is_empty() {
        return Err("file is empty".into());
    }
    let text = std::str::from_utf8(bytes).map_err(|_| {
        "not a text file (a Q matrix is 16 numbers or an OpenCV FileStorage YAML/XML file)"
            .to_string()
    })?;
    let text = text.trim_start_matches('\u{feff}').trim_start();
    let q = if text.starts_with("%YAML") || text.contains("!!opencv-matrix") {
        choose("YAML", yaml_matrices(text)?)?
    } else if text.starts_with('<') {
        choose("XML", xml_matrices(text)?)?
    } else {
        match Reprojection::parse_q(text) {
            Some(Reprojection::Q(q)) => q,
            _ => {
                return Err(
                    "expected 16 numbers (a 4×4 Q matrix, row-major) or an OpenCV \
                            FileStorage YAML/XML file with a 4×4 matrix"
                        .into(),
                )
            }
        }
    };
    if let Some((r, c)) = (0..16)
        .map(|i| (i / 4, i % 4))
        .find(|&(r, c)| !q[r][c].is_finite())
    {
        return Err(format!(
            "Q[{r}][{c}] is {}; every entry must be finite",
            q[r][c]
        ));
    }
    Ok(q)
}

/// One `opencv-matrix` node.
#[derive(Debug, Default)]
struct MatrixNode {
    name: String,
    rows: Option<usize>,
    cols: Option<usize>,
    dt: Option<String>,
    data: Vec<f64>,
}

impl MatrixNode {
    fn size(&self) -> String {
        match (self.rows, self.cols) {
            (Some(r), Some(c)) => format!("{r}×{c}"),
            _ => "of unknown size".into(),
        }
    }

    fn is_4x4(&self) -> bool {
        self.rows == Some(4) && self.cols == Some(4)
    }

    /// The 16 entries, checked against `rows`, `cols` and `dt`.
    fn q(&self) -> std::result::Result<[[f64; 4]; 4], String> {
        let name = &self.name;
        let (Some(rows), Some(cols)) = (self.rows, self.cols) else {
            return Err(format!("matrix {name} lacks rows or cols"));
        };
        if (rows, cols) != (4, 4) {
            return Err(format!("matrix {name} is {rows}×{cols}; Q must be 4×4"));
        }
        // `dt` is a type letter (d, f, i, …), with a channel count before it for multi-channel
        // matrices ("3d").
        if let Some(dt) = &self.dt {
            let channels = dt.trim_end_matches(|c: char| c.is_ascii_alphabetic());
            if !(channels.is_empty() || channels == "1") {
                return Err(format!(
                    "matrix {name} has {channels} channels (dt: {dt}); Q has one"
                ));
            }
        }
        if self.data.len() != 16 {
            return Err(format!(
                "matrix {name} is 4×4 but its data holds {} numbers",
                self.data.len()
            ));
        }
        let mut q = [[0.0; 4]; 4];
        for (i, v) in self.data.iter().enumerate() {
            q[i / 4][i % 4] = *v;
        }
        Ok(q)
    }
}

/// The node named `Q`, or else the only 4×4 matrix.
fn choose(format: &str, nodes: Vec<MatrixNode>) -> std::result::Result<[[f64; 4]; 4], String> {
    if let Some(q) = nodes.iter().find(|n| n.name == "Q") {
        return q.q();
    }
    let square: Vec<&MatrixNode> = nodes.iter().filter(|n| n.is_4x4()).collect();
    match square.as_slice() {
        [only] => only.q(),
        [] => Err(format!(
            "no matrix named Q and no 4×4 matrix in this OpenCV {format} file (it has: {})",
            if nodes.is_empty() {
                "no opencv-matrix node".into()
            } else {
                nodes
                    .iter()
                    .map(|n| format!("{} {}", n.name, n.size()))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        )),
        several => Err(format!(
            "no matrix named Q, and {} 4×4 matrices in this OpenCV {format} file ({}); name \
             the disparity-to-depth one Q",
            several.len(),
            several
                .iter()
                .map(|n| n.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        )),
    }
}

/// A number as FileStorage writes it (`1.`, `-3.1e+02`, `.Nan`, `-.Inf`).
fn number(token: &str) -> std::result::Result<f64, String> {
    let lower = token.to_ascii_lowercase();
    let special = match lower.as_str() {
        ".nan" => Some(f64::NAN),
        ".inf" | "+.inf" => Some(f64::INFINITY),
        "-.inf" => Some(f64::NEG_INFINITY),
        _ => None,
    };
    special.map(Ok).unwrap_or_else(|| {
        token
            .parse()
            .map_err(|_| format!("{token:?} is not a number"))
    })
}

fn numbers(text: &str, name: &str) -> std::result::Result<Vec<f64>, String> {
    text.split(|c: char| c.is_whitespace() || c == ',')
        .filter(|t| !t.is_empty())
        .map(|t| number(t).map_err(|e| format!("matrix {name}: {e}")))
        .collect()
}

fn size(value: &str, what: &str, name: &str) -> std::result::Result<usize, String> {
    value
        .trim()
        .parse()
        .map_err(|_| format!("matrix {name}: {what} {:?} is not a count", value.trim()))
}

/// The `!!opencv-matrix` nodes of a FileStorage YAML text: a `name: !!opencv-matrix` line, then
/// the more indented `rows:`, `cols:`, `dt:` and `data: [ … ]` (which may span lines).
fn yaml_matrices(text: &str) -> std::result::Result<Vec<MatrixNode>, String> {
    let lines: Vec<&str> = text.lines().collect();
    let indent = |line: &str| line.len() - line.trim_start().len();
    let mut nodes = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i];
        i += 1;
        let Some(tag_at) = line.find("!!opencv-matrix") else {
            continue;
        };
        let head = line[..tag_at].trim().trim_start_matches("- ");
        let name = head
            .strip_suffix(':')
            .unwrap_or(head)
            .trim()
            .trim_matches(['"', '\''])
            .to_string();
        let mut node = MatrixNode {
            name: if name.is_empty() {
                "(unnamed)".into()
            } else {
                name
            },
            ..MatrixNode::default()
        };
        let base = indent(line);
        while i < lines.len() && (lines[i].trim().is_empty() || indent(lines[i]) > base) {
            let field = lines[i].trim();
            i += 1;
            let Some((key, value)) = field.split_once(':') else {
                continue;
            };
            let name = node.name.clone();
            match key.trim() {
                "rows" => node.rows = Some(size(value, "rows", &name)?),
                "cols" => node.cols = Some(size(value, "cols", &name)?),
                "dt" => node.dt = Some(value.trim().to_string()),
                "data" => {
                    let mut flow = value.trim().to_string();
                    let Some(open) = flow.strip_prefix('[').map(str::to_string) else {
                        return Err(format!("matrix {name}: data is not a [ … ] list"));
                    };
                    flow = open;
                    while !flow.contains(']') {
                        let Some(next) = lines.get(i) else {
                            return Err(format!("matrix {name}: data's ']' is missing"));
                        };
                        flow.push(' ');
                        flow.push_str(next);
                        i += 1;
                    }
                    let (inside, _) = flow.split_once(']').expect("checked above");
                    node.data = numbers(inside, &name)?;
                }
                _ => {}
            }
        }
        nodes.push(node);
    }
    Ok(nodes)
}

/// The `type_id="opencv-matrix"` elements of a FileStorage XML text, with their `rows`, `cols`,
/// `dt` and `data` children.
fn xml_matrices(text: &str) -> std::result::Result<Vec<MatrixNode>, String> {
    let mut nodes = Vec::new();
    let mut pos = 0;
    while let Some(open) = text[pos..].find('<').map(|o| pos + o) {
        if text[open..].starts_with("<!--") {
            pos = text[open..]
                .find("-->")
                .map(|e| open + e + 3)
                .ok_or("an XML comment is not closed")?;
            continue;
        }
        let close = text[open..]
            .find('>')
            .map(|e| open + e)
            .ok_or("an XML tag is not closed")?;
        let tag = &text[open + 1..close];
        pos = close + 1;
        if tag.starts_with(['?', '!', '/']) || tag.ends_with('/') {
            continue;
        }
        let matrix = ["type_id=\"opencv-matrix\"", "type_id='opencv-matrix'"]
            .iter()
            .any(|attribute| tag.contains(attribute));
        if !matrix {
            continue;
        }
        let name = tag.split_whitespace().next().unwrap_or("").to_string();
        let end = format!("</{name}>");
        let body_end = text[pos..]
            .find(&end)
            .map(|e| pos + e)
            .ok_or_else(|| format!("matrix {name}: no closing {end}"))?;
        let body = &text[pos..body_end];
        pos = body_end + end.len();
        let child = |key: &str| -> Option<&str> {
            let (open, close) = (format!("<{key}>"), format!("</{key}>"));
            let start = body.find(&open)? + open.len();
            let length = body[start..].find(&close)?;
            Some(&body[start..start + length])
        };
        nodes.push(MatrixNode {
            rows: child("rows").map(|v| size(v, "rows", &name)).transpose()?,
            cols: child("cols").map(|v| size(v, "cols", &name)).transpose()?,
            dt: child("dt").map(|v| v.trim().to_string()),
            data: child("data")
                .map(|v| numbers(v, &name))
                .transpose()?
                .unwrap_or_default(),
            name,
        });
    }
    Ok(nodes)
}

#[cfg(test)]
mod tests {
    use super::*;

    const Q: [[f64; 4]; 4] = [
        [1.0, 0.0, 0.0, -319.5],
        [0.0, 1.0, 0.0, -239.5],
        [0.0, 0.0, 0.0, 500.0],
        [0.0, 0.0, -0.25, 0.0],
    ];

    /// As OpenCV 4 writes it, with another matrix and a scalar around it.
    const YAML: &str = "%YAML:1.0\n---\nK1: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   \
        data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]\nQ: !!opencv-matrix\n   rows: 4\n   \
        cols: 4\n   dt: d\n   data: [ 1., 0., 0., -3.1950000000000000e+02, 0., 1., 0.,\n       \
        -2.3950000000000000e+02, 0., 0., 0., 5.0000000000000000e+02, 0., 0.,\n       \
        -2.5000000000000000e-01, 0. ]\nname: x\n";

    const XML: &str = "<?xml version=\"1.0\"?>\n<opencv_storage>\n<!-- a <comment> -->\n\
        <K1 type_id=\"opencv-matrix\">\n  <rows>3</rows>\n  <cols>3</cols>\n  <dt>d</dt>\n  \
        <data>\n    1. 0. 0. 0. 1. 0. 0. 0. 1.</data></K1>\n<Q type_id=\"opencv-matrix\">\n  \
        <rows>4</rows>\n  <cols>4</cols>\n  <dt>f</dt>\n  <data>\n    1. 0. 0. -319.5 0. 1. \
        0. -239.5 0. 0. 0.\n    500. 0. 0. -0.25 0.</data></Q>\n</opencv_storage>\n";

    #[test]
    fn yaml_xml_and_bare_numbers_give_the_same_q() {
        assert_eq!(decode_q_matrix(YAML.as_bytes()).unwrap(), Q);
        assert_eq!(decode_q_matrix(XML.as_bytes()).unwrap(), Q);
        let bare = "1 0 0 -319.5\n0 1 0 -239.5\n0 0 0 500\n0 0 -0.25 0\n";
        assert_eq!(decode_q_matrix(bare.as_bytes()).unwrap(), Q);
    }

    #[test]
    fn without_q_the_only_4x4_matrix_is_taken() {
        let yaml = YAML.replace("Q: !!", "disparity_to_depth: !!");
        assert_eq!(decode_q_matrix(yaml.as_bytes()).unwrap(), Q);
        let xml = XML.replace("<Q ", "<Qm ").replace("</Q>", "</Qm>");
        assert_eq!(decode_q_matrix(xml.as_bytes()).unwrap(), Q);
        // K1, R and, again without the header, K2 and P.
        let body = YAML.strip_prefix("%YAML:1.0\n---\n").unwrap();
        let two = format!(
            "{}{}",
            YAML.replace("Q: !!", "R: !!"),
            body.replace("Q: !!", "P: !!").replace("K1", "K2")
        );
        let err = decode_q_matrix(two.as_bytes()).unwrap_err();
        assert!(
            err.contains("2 4×4 matrices in this OpenCV YAML file (R, P)"),
            "{err}"
        );
    }

    #[test]
    fn wrong_or_missing_matrices_are_named() {
        let cases = [
            (
                YAML.replace("Q: !!", "Z: !!").replace("rows: 4", "rows: 3"),
                "has: K1 3×3, Z 3×4",
            ),
            (YAML.replace("rows: 4", "rows: 3"), "Q is 3×4"),
            (
                YAML.replace(
                    "dt: d\n   data: [ 1., 0., 0., -3",
                    "dt: 2d\n   data: [ 1., 0., 0., -3",
                ),
                "2 channels",
            ),
            (
                YAML.replace("-2.5000000000000000e-01, ", ""),
                "holds 15 numbers",
            ),
            (
                YAML.replace("-2.5000000000000000e-01", ".Nan"),
                "Q[3][2] is NaN",
            ),
            (
                YAML.replace("-2.5000000000000000e-01", "x"),
                "\"x\" is not a number",
            ),
            (YAML.replace(" 0. ]", " 0."), "']' is missing"),
            (XML.replace("</Q>", ""), "no closing </Q>"),
            (
                XML.replace("<rows>4</rows>", "<rows>four</rows>"),
                "rows \"four\"",
            ),
            (
                "%YAML:1.0\n---\na: 1\n".to_string(),
                "no opencv-matrix node",
            ),
            ("1 2 3".to_string(), "expected 16 numbers"),
            (String::new(), "empty"),
        ];
        for (text, needle) in cases {
            let err = decode_q_matrix(text.as_bytes())
                .expect_err(needle)
                .to_string();
            assert!(err.contains(needle), "{needle}: {err}");
        }
        assert!(decode_q_matrix(b"\xff\xfe1 2")
            .unwrap_err()
            .contains("not a text file"));
    }
}
