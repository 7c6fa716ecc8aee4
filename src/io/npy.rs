//! numpy `.npy` maps: float32 or float64, shaped `(H, W)` or `(H, W, 1)`, either byte order,
//! C or Fortran order, format versions 1.0, 2.0 and 3.0.
//!
//! Written here rather than taken from a crate: the format is a magic string, a little-endian
//! header length, a Python dict literal (`{'descr': '<f4', 'fortran_order': False, 'shape':
//! (6, 8), }`) and the raw array. Owning the few lines lets the reader check the shape against
//! [`Limits`] and the data length before it allocates, refuse other dtypes by name, and never
//! panic on hostile headers. Bytes after the array are ignored, as `np.load` ignores them (a
//! file written by several `np.save` calls holds several arrays; the first is read).

use super::Limits;

/// The magic string every `.npy` file starts with.
const MAGIC: &[u8] = b"\x93NUMPY";

/// Nesting depth of the header literal at most (numpy writes 2: the dict and the shape tuple;
/// structured dtypes a few more).
const MAX_DEPTH: usize = 16;

/// A decoded `.npy` map, row-major from the top row.
#[derive(Clone, Debug, PartialEq)]
pub struct NpyMap {
    /// Columns (the second axis).
    pub width: usize,
    /// Rows (the first axis).
    pub height: usize,
    /// The values; float64 rounded to the nearest f32.
    pub values: Vec<f32>,
}

/// True when `bytes` start with the `.npy` magic string.
pub fn looks_like_npy(bytes: &[u8]) -> bool {
    bytes.starts_with(MAGIC)
}

/// Decodes a `.npy` file holding one float32 or float64 map.
pub fn decode_npy(bytes: &[u8], limits: &Limits) -> Result<NpyMap, String> {
    if bytes.is_empty() {
        return Err("file is empty".into());
    }
    if !looks_like_npy(bytes) {
        return Err("not a .npy file (no \\x93NUMPY magic)".into());
    }
    let (major, minor) = match bytes.get(6..8) {
        Some(&[major, minor]) => (major, minor),
        _ => return Err("truncated .npy file: no format version".into()),
    };
    // Version 1 stores the header length in 2 bytes, versions 2 and 3 in 4.
    let length_bytes = match (major, minor) {
        (1, 0) => 2,
        (2, 0) | (3, 0) => 4,
        _ => {
            return Err(format!(
                ".npy format version {major}.{minor} is not supported (1.0, 2.0 and 3.0 are)"
            ))
        }
    };
    let start = 8 + length_bytes;
    let length = bytes
        .get(8..start)
        .ok_or("truncated .npy file: no header length")?
        .iter()
        .rev()
        .fold(0usize, |n, &b| (n << 8) | usize::from(b));
    let header = bytes
        .get(start..start.saturating_add(length))
        .ok_or_else(|| format!("truncated .npy file: the header of {length} bytes is cut off"))?;
    let header = Header::parse(header)?;
    let dtype = Dtype::parse(&header.descr)?;

    let (height, width) = match header.shape.as_slice() {
        [h, w] | [h, w, 1] => (*h, *w),
        other => {
            return Err(format!(
                "a .npy map must be 2-D, shaped (H, W) or (H, W, 1); this one is shaped {}",
                shape_text(other)
            ))
        }
    };
    limits.check(width, height)?;
    let (width, height) = (width as usize, height as usize);
    let data = &bytes[start + length..];
    let expected = width * height * dtype.size;
    if data.len() < expected {
        return Err(format!(
            "truncated .npy file: a {height}×{width} {} array needs {expected} bytes of data, \
             found {}",
            dtype.name,
            data.len()
        ));
    }
    let stored: Vec<f32> = data[..expected]
        .chunks_exact(dtype.size)
        .map(|b| dtype.read(b))
        .collect();
    let values = if header.fortran_order && width > 1 && height > 1 {
        // Column-major: element (r, c) is stored at c·H + r.
        let mut values = vec![0.0f32; width * height];
        for (c, column) in stored.chunks_exact(height).enumerate() {
            for (r, &v) in column.iter().enumerate() {
                values[r * width + c] = v;
            }
        }
        values
    } else {
        stored
    };
    Ok(NpyMap {
        width,
        height,
        values,
    })
}

fn shape_text(shape: &[u64]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(u64::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The element type of a map: float32 or float64 in a given byte order.
struct Dtype {
    size: usize,
    little_endian: bool,
    name: &'static str,
}

impl Dtype {
    /// Accepts `<f4`, `>f4`, `<f8` and `>f8`; names anything else in the refusal.
    fn parse(descr: &Descr) -> Result<Self, String> {
        let text = match descr {
            Descr::Simple(text) => text.as_str(),
            Descr::Structured => {
                return Err(
                    "a .npy map must be float32 or float64; this one has a structured \
                            (record) dtype"
                        .into(),
                )
            }
        };
        let (little_endian, name, size) = match text {
            "<f4" => (true, "float32", 4),
            ">f4" => (false, "float32", 4),
            "<f8" => (true, "float64", 8),
            ">f8" => (false, "float64", 8),
            other => {
                return Err(format!(
                    "a .npy map must be float32 or float64; this one is '{other}' ({})",
                    dtype_name(other)
                ))
            }
        };
        Ok(Self {
            size,
            little_endian,
            name,
        })
    }

    fn read(&self, b: &[u8]) -> f32 {
        match (self.size, self.little_endian) {
            (4, true) => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            (4, false) => f32::from_be_bytes([b[0], b[1], b[2], b[3]]),
            (_, true) => {
                f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]) as f32
            }
            (_, false) => {
                f64::from_be_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]) as f32
            }
        }
    }
}

/// numpy's name for a dtype string such as `<i4` (int32) or `|b1` (bool).
fn dtype_name(descr: &str) -> String {
    let body = descr.trim_start_matches(['<', '>', '|', '=']);
    let kind = body.chars().next().unwrap_or(' ');
    let size: Option<usize> = body.get(1..).and_then(|s| s.parse().ok());
    let bits = size.map(|s| s * 8);
    let sized = |prefix: &str| match bits {
        Some(bits) => format!("{prefix}{bits}"),
        None => prefix.to_string(),
    };
    match kind {
        'b' => "bool".into(),
        'i' => sized("int"),
        'u' => sized("uint"),
        'f' => sized("float"),
        'c' => sized("complex"),
        'm' => "timedelta64".into(),
        'M' => "datetime64".into(),
        'O' => "object".into(),
        'S' | 'a' => "bytes".into(),
        'U' => "str".into(),
        'V' => "void".into(),
        _ => "an unknown dtype".into(),
    }
}

/// What the reader needs from the header dict.
struct Header {
    descr: Descr,
    fortran_order: bool,
    shape: Vec<u64>,
}

enum Descr {
    Simple(String),
    Structured,
}

impl Header {
    fn parse(text: &[u8]) -> Result<Self, String> {
        let bad = |why: &str| format!("corrupt .npy header: {why}");
        let mut parser = Literal { text, pos: 0 };
        let Value::Dict(entries) = parser.value(0).map_err(|e| bad(&e))? else {
            return Err(bad("it is not a dict"));
        };
        parser.skip_space();
        if parser.pos != text.len() {
            return Err(bad("text after the dict"));
        }
        let find = |key: &str| {
            entries
                .iter()
                .find(|(k, _)| k == key)
                .map(|(_, v)| v)
                .ok_or_else(|| bad(&format!("no '{key}' entry")))
        };
        let descr = match find("descr")? {
            Value::Str(s) => Descr::Simple(s.clone()),
            Value::Sequence(_) => Descr::Structured,
            _ => return Err(bad("'descr' is neither a string nor a list")),
        };
        let fortran_order = match find("fortran_order")? {
            Value::Bool(b) => *b,
            _ => return Err(bad("'fortran_order' is not True or False")),
        };
        let shape = match find("shape")? {
            Value::Sequence(items) => items
                .iter()
                .map(|v| match v {
                    Value::Int(n) => Ok(*n),
                    _ => Err(bad("'shape' holds something other than integers")),
                })
                .collect::<Result<Vec<u64>, String>>()?,
            _ => return Err(bad("'shape' is not a tuple")),
        };
        Ok(Self {
            descr,
            fortran_order,
            shape,
        })
    }
}

/// The subset of Python literals a `.npy` header uses.
enum Value {
    Str(String),
    Bool(bool),
    Int(u64),
    None,
    /// A tuple or a list.
    Sequence(Vec<Value>),
    Dict(Vec<(String, Value)>),
}

/// A recursive-descent parser over the header bytes.
struct Literal<'a> {
    text: &'a [u8],
    pos: usize,
}

impl Literal<'_> {
    fn skip_space(&mut self) {
        while self.text.get(self.pos).is_some_and(u8::is_ascii_whitespace) {
            self.pos += 1;
        }
    }

    fn peek(&mut self) -> Option<u8> {
        self.skip_space();
        self.text.get(self.pos).copied()
    }

    fn value(&mut self, depth: usize) -> Result<Value, String> {
        if depth > MAX_DEPTH {
            return Err("nested too deeply".into());
        }
        match self.peek().ok_or("it ends early")? {
            b'{' => self.dict(depth),
            b'(' => self.sequence(b')', depth),
            b'[' => self.sequence(b']', depth),
            b'\'' | b'"' => self.string().map(Value::Str),
            b'0'..=b'9' => self.int(),
            _ => self.word(),
        }
    }

    /// Items up to `close`, separated by commas, a trailing comma allowed.
    fn items<T>(
        &mut self,
        close: u8,
        mut item: impl FnMut(&mut Self) -> Result<T, String>,
    ) -> Result<Vec<T>, String> {
        self.pos += 1; // the opening bracket
        let mut items = Vec::new();
        loop {
            if self.peek() == Some(close) {
                self.pos += 1;
                return Ok(items);
            }
            items.push(item(self)?);
            match self.peek() {
                Some(b',') => self.pos += 1,
                Some(c) if c == close => {}
                _ => return Err(format!("expected ',' or '{}'", close as char)),
            }
        }
    }

    fn sequence(&mut self, close: u8, depth: usize) -> Result<Value, String> {
        self.items(close, |p| p.value(depth + 1))
            .map(Value::Sequence)
    }

    fn dict(&mut self, depth: usize) -> Result<Value, String> {
        self.items(b'}', |p| {
            if !matches!(p.peek(), Some(b'\'' | b'"')) {
                return Err("a dict key is not a string".into());
            }
            let key = p.string()?;
            if p.peek() != Some(b':') {
                return Err(format!("no ':' after the key '{key}'"));
            }
            p.pos += 1;
            Ok((key, p.value(depth + 1)?))
        })
        .map(Value::Dict)
    }

    /// A quoted string without escapes (numpy never writes any).
    fn string(&mut self) -> Result<String, String> {
        let quote = self.text[self.pos];
        let start = self.pos + 1;
        let length = self.text[start..]
            .iter()
            .position(|&c| c == quote || c == b'\\')
            .ok_or("a string is not closed")?;
        if self.text[start + length] == b'\\' {
            return Err("escapes in strings are not supported".into());
        }
        self.pos = start + length + 1;
        Ok(String::from_utf8_lossy(&self.text[start..start + length]).into_owned())
    }

    /// A non-negative integer; Python 2's numpy wrote a trailing `L`.
    fn int(&mut self) -> Result<Value, String> {
        let start = self.pos;
        while self.text.get(self.pos).is_some_and(u8::is_ascii_digit) {
            self.pos += 1;
        }
        let digits = std::str::from_utf8(&self.text[start..self.pos]).expect("ASCII digits");
        let n = digits
            .parse::<u64>()
            .map_err(|_| format!("the number {digits} is too large"))?;
        if self.text.get(self.pos) == Some(&b'L') {
            self.pos += 1;
        }
        Ok(Value::Int(n))
    }

    fn word(&mut self) -> Result<Value, String> {
        let rest = &self.text[self.pos..];
        for (word, value) in [
            (&b"True"[..], Value::Bool(true)),
            (b"False", Value::Bool(false)),
            (b"None", Value::None),
        ] {
            if rest.starts_with(word) {
                self.pos += word.len();
                return Ok(value);
            }
        }
        Err(format!(
            "unexpected {:?}",
            String::from_utf8_lossy(&rest[..rest.len().min(12)])
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `.npy` file as numpy writes it: the header padded with spaces to a multiple of 64.
    fn npy(version: u8, header: &str, data: &[u8]) -> Vec<u8> {
        let prefix = if version == 1 { 10 } else { 12 };
        let mut text = header.to_string();
        while (prefix + text.len() + 1) % 64 != 0 {
            text.push(' ');
        }
        text.push('\n');
        let mut out = MAGIC.to_vec();
        out.extend([version, 0]);
        if version == 1 {
            out.extend((text.len() as u16).to_le_bytes());
        } else {
            out.extend((text.len() as u32).to_le_bytes());
        }
        out.extend(text.as_bytes());
        out.extend(data);
        out
    }

    fn le_f32(values: &[f32]) -> Vec<u8> {
        values.iter().flat_map(|v| v.to_le_bytes()).collect()
    }

    #[test]
    fn c_and_fortran_order_give_the_same_map() {
        // The 2×3 map [[0, 1, 2], [3, 4, 5]].
        let c = npy(
            1,
            "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }",
            &le_f32(&[0.0, 1.0, 2.0, 3.0, 4.0, 5.0]),
        );
        let f = npy(
            1,
            "{'descr': '<f4', 'fortran_order': True, 'shape': (2, 3), }",
            &le_f32(&[0.0, 3.0, 1.0, 4.0, 2.0, 5.0]),
        );
        for bytes in [c, f] {
            let map = decode_npy(&bytes, &Limits::default()).unwrap();
            assert_eq!((map.width, map.height), (3, 2));
            assert_eq!(map.values, [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
        }
    }

    #[test]
    fn big_endian_float64_versions_2_and_3_and_a_trailing_axis() {
        let data: Vec<u8> = [1.5f64, -2.0]
            .iter()
            .flat_map(|v| v.to_be_bytes())
            .collect();
        for version in [2, 3] {
            let bytes = npy(
                version,
                "{'descr': '>f8', 'fortran_order': False, 'shape': (1, 2, 1), }",
                &data,
            );
            let map = decode_npy(&bytes, &Limits::default()).unwrap();
            assert_eq!((map.width, map.height, map.values), (2, 1, vec![1.5, -2.0]));
        }
        // Python 2's long integers, double quotes, keys in another order.
        let bytes = npy(
            1,
            "{\"shape\": (1L, 2L), \"fortran_order\": False, \"descr\": \">f8\"}",
            &data,
        );
        assert_eq!(
            decode_npy(&bytes, &Limits::default()).unwrap().values,
            [1.5, -2.0]
        );
    }

    #[test]
    fn other_dtypes_and_shapes_are_refused_by_name() {
        let limits = Limits::default();
        let cases = [
            (
                "{'descr': '<i4', 'fortran_order': False, 'shape': (2, 2), }",
                "'<i4' (int32)",
            ),
            (
                "{'descr': '|u1', 'fortran_order': False, 'shape': (2, 2), }",
                "uint8",
            ),
            (
                "{'descr': '<f2', 'fortran_order': False, 'shape': (2, 2), }",
                "float16",
            ),
            (
                "{'descr': '<c8', 'fortran_order': False, 'shape': (2, 2), }",
                "complex64",
            ),
            (
                "{'descr': [('a', '<f4')], 'fortran_order': False, 'shape': (2,), }",
                "structured",
            ),
            (
                "{'descr': '<f4', 'fortran_order': False, 'shape': (4,), }",
                "shaped (4,)",
            ),
            (
                "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 1, 2), }",
                "(2, 1, 2)",
            ),
            (
                "{'descr': '<f4', 'fortran_order': False, 'shape': (), }",
                "shaped ()",
            ),
            (
                "{'descr': '<f4', 'fortran_order': False, 'shape': (0, 2), }",
                "at least 1",
            ),
            (
                "{'descr': '<f4', 'fortran_order': False, 'shape': (100000, 100000), }",
                "larger than",
            ),
            (
                "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 2), }",
                "truncated",
            ),
            (
                "{'descr': '<f4', 'fortran_order': 0, 'shape': (2, 2), }",
                "fortran_order",
            ),
            ("{'descr': '<f4', 'shape': (2, 2), }", "no 'fortran_order'"),
            (
                "{'descr': '<f4', 'fortran_order': False, 'shape': (99999999999999999999, 2), }",
                "too large",
            ),
            ("[[[[[[[[[[[[[[[[[[[[[[", "nested"),
            (
                "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 2), } x",
                "after the dict",
            ),
            ("{'descr': '<f4", "not closed"),
        ];
        for (header, needle) in cases {
            let err = decode_npy(&npy(1, header, &[0; 8]), &limits).unwrap_err();
            assert!(err.contains(needle), "{header}: {err}");
        }
    }

    #[test]
    fn damaged_prefixes_are_errors() {
        let limits = Limits::default();
        let good = npy(
            1,
            "{'descr': '<f4', 'fortran_order': False, 'shape': (1, 1), }",
            &le_f32(&[7.0]),
        );
        assert_eq!(decode_npy(&good, &limits).unwrap().values, [7.0]);
        for cut in 0..good.len() - 4 {
            assert!(decode_npy(&good[..cut], &limits).is_err(), "cut at {cut}");
        }
        let mut version = good.clone();
        version[6] = 4;
        assert!(decode_npy(&version, &limits)
            .unwrap_err()
            .contains("version 4.0"));
        let mut long = good.clone();
        long[8] = 0xff;
        long[9] = 0xff;
        assert!(decode_npy(&long, &limits).unwrap_err().contains("cut off"));
    }
}
