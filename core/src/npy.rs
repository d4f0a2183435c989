//! A strict reader of the `.npy` arrays that hold depth images.
//!
//! Only what a depth image needs is accepted: a 2-D array (height, width) of float32, float64 or
//! uint16, either byte order, C or Fortran order. The header is parsed by hand so that every
//! problem gets its own message (bad magic, unsupported version, wrong dtype, 1-D or 3-D shape,
//! truncated body, trailing bytes), and the shape it claims is checked against the file length
//! and [`crate::io::MAX_IMAGE_PIXELS`] before anything is allocated for the pixels.

use crate::io::check_image_size;

/// Largest accepted header (numpy itself writes well under 1 kB).
pub const MAX_NPY_HEADER_BYTES: usize = 65_536;

/// Element type of a depth array.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Dtype {
    /// float32.
    F32,
    /// float64.
    F64,
    /// uint16 (integer units; needs a depth scale).
    U16,
}

impl Dtype {
    fn size(self) -> usize {
        match self {
            Dtype::F32 => 4,
            Dtype::F64 => 8,
            Dtype::U16 => 2,
        }
    }

    /// True for the float types, whose values are metres unless a scale says otherwise.
    pub(crate) fn is_float(self) -> bool {
        !matches!(self, Dtype::U16)
    }
}

/// A parsed header.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Header {
    pub dtype: Dtype,
    pub big_endian: bool,
    pub fortran_order: bool,
    /// (height, width).
    pub shape: (u32, u32),
    /// Offset of the first data byte.
    pub data_offset: usize,
}

/// A value of the header dictionary.
#[derive(Debug, PartialEq)]
enum Value {
    Str(String),
    Bool(bool),
    Tuple(Vec<u64>),
}

/// A cursor over the header text.
struct Lexer<'a> {
    s: &'a [u8],
    i: usize,
}

impl<'a> Lexer<'a> {
    fn ws(&mut self) {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }

    fn peek(&mut self) -> Option<u8> {
        self.ws();
        self.s.get(self.i).copied()
    }

    fn eat(&mut self, c: u8) -> bool {
        if self.peek() == Some(c) {
            self.i += 1;
            true
        } else {
            false
        }
    }

    fn expect(&mut self, c: u8) -> Result<(), String> {
        if self.eat(c) {
            Ok(())
        } else {
            Err(format!(
                "header: expected `{}` at byte {}",
                c as char, self.i
            ))
        }
    }

    fn string(&mut self) -> Result<String, String> {
        let q = match self.peek() {
            Some(q @ (b'\'' | b'"')) => q,
            _ => {
                return Err(format!(
                    "header: expected a quoted string at byte {}",
                    self.i
                ));
            }
        };
        self.i += 1;
        let start = self.i;
        while self.i < self.s.len() && self.s[self.i] != q {
            if self.s[self.i] == b'\\' {
                return Err("header: escapes in strings are not supported".into());
            }
            self.i += 1;
        }
        if self.i >= self.s.len() {
            return Err("header: unterminated string".into());
        }
        let out = String::from_utf8_lossy(&self.s[start..self.i]).into_owned();
        self.i += 1;
        Ok(out)
    }

    fn word(&mut self) -> &'a [u8] {
        self.ws();
        let start = self.i;
        while self.i < self.s.len() && self.s[self.i].is_ascii_alphanumeric() {
            self.i += 1;
        }
        &self.s[start..self.i]
    }

    fn value(&mut self) -> Result<Value, String> {
        match self.peek() {
            Some(b'\'' | b'"') => Ok(Value::Str(self.string()?)),
            Some(b'(') => {
                self.i += 1;
                let mut dims = Vec::new();
                loop {
                    if self.eat(b')') {
                        break;
                    }
                    let w = self.word();
                    if w.is_empty() || !w.iter().all(u8::is_ascii_digit) {
                        return Err(format!(
                            "header: shape entry {:?} is not a non-negative integer",
                            String::from_utf8_lossy(w)
                        ));
                    }
                    let n: u64 = std::str::from_utf8(w)
                        .ok()
                        .and_then(|t| t.parse().ok())
                        .ok_or_else(|| "header: shape entry overflows".to_string())?;
                    if dims.len() >= 32 {
                        return Err("header: shape has more than 32 dimensions".into());
                    }
                    dims.push(n);
                    if !self.eat(b',') {
                        self.expect(b')')?;
                        break;
                    }
                }
                Ok(Value::Tuple(dims))
            }
            _ => match self.word() {
                b"True" => Ok(Value::Bool(true)),
                b"False" => Ok(Value::Bool(false)),
                w => Err(format!(
                    "header: unexpected value {:?}",
                    String::from_utf8_lossy(w)
                )),
            },
        }
    }
}

fn describe_shape(dims: &[u64]) -> String {
    let inner: Vec<String> = dims.iter().map(u64::to_string).collect();
    if dims.len() == 1 {
        format!("({},)", inner[0])
    } else {
        format!("({})", inner.join(", "))
    }
}

/// Parses the magic, version and header dictionary of a `.npy` file.
pub(crate) fn parse_header(bytes: &[u8]) -> Result<Header, String> {
    const MAGIC: &[u8] = b"\x93NUMPY";
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err("not a .npy file (no \\x93NUMPY magic)".into());
    }
    if bytes.len() < 10 {
        return Err(format!(
            "truncated .npy: {} bytes, not even a header length",
            bytes.len()
        ));
    }
    let (major, minor) = (bytes[6], bytes[7]);
    let (len, start) = match major {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 => {
            if bytes.len() < 12 {
                return Err("truncated .npy header length".into());
            }
            let n = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
            (n as usize, 12)
        }
        _ => {
            return Err(format!(
                ".npy format version {major}.{minor} is not supported"
            ));
        }
    };
    if len > MAX_NPY_HEADER_BYTES {
        return Err(format!(
            ".npy header of {len} bytes is larger than the {MAX_NPY_HEADER_BYTES} accepted"
        ));
    }
    let end = start + len;
    if bytes.len() < end {
        return Err(format!(
            "truncated .npy: the header claims {len} bytes, the file has {}",
            bytes.len() - start
        ));
    }
    let mut lx = Lexer {
        s: &bytes[start..end],
        i: 0,
    };
    lx.expect(b'{')?;
    let (mut descr, mut fortran, mut shape) = (None, None, None);
    loop {
        if lx.eat(b'}') {
            break;
        }
        let key = lx.string()?;
        lx.expect(b':')?;
        let v = lx.value()?;
        let slot_taken = match (key.as_str(), v) {
            ("descr", Value::Str(s)) => descr.replace(s).is_some(),
            ("fortran_order", Value::Bool(b)) => fortran.replace(b).is_some(),
            ("shape", Value::Tuple(t)) => shape.replace(t).is_some(),
            ("descr" | "fortran_order" | "shape", v) => {
                return Err(format!("header: `{key}` has the wrong type ({v:?})"));
            }
            _ => return Err(format!("header: unknown key `{key}`")),
        };
        if slot_taken {
            return Err(format!("header: `{key}` appears twice"));
        }
        if !lx.eat(b',') {
            lx.expect(b'}')?;
            break;
        }
    }
    let descr = descr.ok_or("header has no `descr` (dtype)")?;
    let fortran_order = fortran.ok_or("header has no `fortran_order`")?;
    let dims = shape.ok_or("header has no `shape`")?;
    let (big_endian, kind) = match descr.as_bytes().first() {
        Some(b'<') => (false, &descr[1..]),
        Some(b'>') => (true, &descr[1..]),
        Some(b'=') => (cfg!(target_endian = "big"), &descr[1..]),
        Some(b'|') => (false, &descr[1..]),
        _ => (false, descr.as_str()),
    };
    let dtype = match kind {
        "f4" => Dtype::F32,
        "f8" => Dtype::F64,
        "u2" => Dtype::U16,
        _ => {
            return Err(format!(
                "dtype {descr:?} is not a depth type (float32 '<f4', float64 '<f8' or uint16 '<u2')"
            ));
        }
    };
    if dims.len() != 2 {
        return Err(format!(
            "shape {} is {}-D: a depth array is 2-D (height, width)",
            describe_shape(&dims),
            dims.len()
        ));
    }
    check_image_size(dims[1], dims[0], "depth array")?;
    let need = dims[0] * dims[1] * dtype.size() as u64;
    let body = (bytes.len() - end) as u64;
    let what = format!(
        "{}x{} {}",
        dims[1],
        dims[0],
        match dtype {
            Dtype::F32 => "float32",
            Dtype::F64 => "float64",
            Dtype::U16 => "uint16",
        }
    );
    if body < need {
        return Err(format!(
            "truncated .npy: a {what} array needs {need} data bytes, the file has {body}"
        ));
    }
    if body > need {
        return Err(format!(
            "{} trailing bytes after the {need} data bytes of a {what} array",
            body - need
        ));
    }
    Ok(Header {
        dtype,
        big_endian,
        fortran_order,
        shape: (dims[0] as u32, dims[1] as u32),
        data_offset: end,
    })
}

/// Decodes the data of a checked header into row-major f64 values (not yet scaled).
pub(crate) fn read_values(bytes: &[u8], h: &Header) -> Vec<f64> {
    let (rows, cols) = (h.shape.0 as usize, h.shape.1 as usize);
    let data = &bytes[h.data_offset..];
    let n = rows * cols;
    let be = h.big_endian;
    let at = |i: usize| -> f64 {
        match h.dtype {
            Dtype::F32 => {
                let b: [u8; 4] = data[4 * i..4 * i + 4].try_into().unwrap_or([0; 4]);
                (if be {
                    f32::from_be_bytes(b)
                } else {
                    f32::from_le_bytes(b)
                }) as f64
            }
            Dtype::F64 => {
                let b: [u8; 8] = data[8 * i..8 * i + 8].try_into().unwrap_or([0; 8]);
                if be {
                    f64::from_be_bytes(b)
                } else {
                    f64::from_le_bytes(b)
                }
            }
            Dtype::U16 => {
                let b: [u8; 2] = data[2 * i..2 * i + 2].try_into().unwrap_or([0; 2]);
                (if be {
                    u16::from_be_bytes(b)
                } else {
                    u16::from_le_bytes(b)
                }) as f64
            }
        }
    };
    let mut out = Vec::with_capacity(n);
    for r in 0..rows {
        for c in 0..cols {
            // Element (r, c) is at r * cols + c in C order, c * rows + r in Fortran order.
            let i = if h.fortran_order {
                c * rows + r
            } else {
                r * cols + c
            };
            out.push(at(i));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn npy(header: &str, body: &[u8]) -> Vec<u8> {
        let mut v = b"\x93NUMPY\x01\x00".to_vec();
        v.extend_from_slice(&(header.len() as u16).to_le_bytes());
        v.extend_from_slice(header.as_bytes());
        v.extend_from_slice(body);
        v
    }

    #[test]
    fn each_problem_has_its_own_message() {
        let h = |shape: &str, d: &str| {
            format!("{{'descr': '{d}', 'fortran_order': False, 'shape': {shape}, }}")
        };
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (b"PK\x03\x04".to_vec(), "magic"),
            (
                npy(&h("(2, 3)", "<f4"), &[0; 20]),
                "truncated .npy: a 3x2 float32",
            ),
            (npy(&h("(2, 3)", "<f4"), &[0; 28]), "4 trailing bytes"),
            (npy(&h("(6,)", "<f4"), &[0; 24]), "shape (6,) is 1-D"),
            (npy(&h("(1, 2, 3)", "<f4"), &[0; 24]), "is 3-D"),
            (npy(&h("(2, 3)", "<i8"), &[0; 48]), "dtype \"<i8\""),
            (
                npy(&h("(100000, 100000)", "<f4"), &[0; 64]),
                "each side must be at most",
            ),
            (
                npy("{'descr': '<f4', 'shape': (1, 1)}", &[0; 4]),
                "fortran_order",
            ),
            (
                npy("{'descr': '<f4', 'fortran_order': Maybe}", &[]),
                "unexpected value",
            ),
        ];
        for (bytes, want) in cases {
            let e = parse_header(&bytes).unwrap_err();
            assert!(e.contains(want), "{e:?} lacks {want:?}");
        }
    }

    #[test]
    fn fortran_and_big_endian_are_read() {
        let body: Vec<u8> = [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0]
            .iter()
            .flat_map(|x| x.to_be_bytes())
            .collect();
        let b = npy(
            "{'descr': '>f4', 'fortran_order': True, 'shape': (2, 3), }",
            &body,
        );
        let h = parse_header(&b).unwrap();
        assert_eq!(h.shape, (2, 3));
        // Fortran order: column-major, so row 0 is 1, 3, 5.
        assert_eq!(read_values(&b, &h), vec![1.0, 3.0, 5.0, 2.0, 4.0, 6.0]);
    }
}
