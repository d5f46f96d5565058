//! A reader for NumPy `.npy` arrays: little-endian `<f8` (f64) and `<i8` (i64) data, any
//! number of dimensions (the datasets read here use 1-D and 2-D), C order *and* Fortran
//! (column-major) order, header format versions 1, 2 and 3.
//!
//! The data always comes back in **row-major (C) order**, whatever the file's order: element
//! `(i, j)` of a 2-D array of shape `(rows, cols)` is at `i * cols + j`.
//!
//! A malformed or truncated file is an [`IoError::Npy`] naming the file and what is wrong (bad
//! magic, unsupported version or dtype, unparsable header, data shorter or longer than the
//! shape needs); nothing panics on bad input.
//!
//! ```
//! use infraloc_io::npy::{NpyArray, parse_npy};
//! // A 2 x 3 float64 array written by numpy in Fortran order (np.asfortranarray).
//! let header = "{'descr': '<f8', 'fortran_order': True, 'shape': (2, 3), }";
//! let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
//! bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
//! bytes.extend_from_slice(header.as_bytes());
//! // Column-major storage of [[1, 2, 3], [4, 5, 6]].
//! for v in [1.0f64, 4.0, 2.0, 5.0, 3.0, 6.0] {
//!     bytes.extend_from_slice(&v.to_le_bytes());
//! }
//! let a: NpyArray = parse_npy(&bytes, "example.npy").unwrap();
//! assert_eq!(a.shape, vec![2, 3]);
//! assert_eq!(a.as_f64().unwrap(), &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]); // row-major
//! assert_eq!(a.row_f64(1).unwrap(), &[4.0, 5.0, 6.0]);
//! ```

use std::path::Path;

use crate::error::IoError;

/// The magic string every `.npy` file starts with.
pub const MAGIC: &[u8; 6] = b"\x93NUMPY";

/// The element type of an array.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NpyDtype {
    /// Little-endian IEEE 754 double (`<f8`).
    F64,
    /// Little-endian signed 64-bit integer (`<i8`).
    I64,
}

impl NpyDtype {
    /// The numpy `descr` string.
    pub fn descr(&self) -> &'static str {
        match self {
            NpyDtype::F64 => "<f8",
            NpyDtype::I64 => "<i8",
        }
    }
}

/// The elements of an array, row-major.
#[derive(Debug, Clone, PartialEq)]
pub enum NpyData {
    /// `<f8` elements.
    F64(Vec<f64>),
    /// `<i8` elements.
    I64(Vec<i64>),
}

/// A whole array: its shape and its elements in row-major order.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    /// The shape (`[]` for a 0-d scalar array, `[n]` for 1-D, `[rows, cols]` for 2-D, ...).
    pub shape: Vec<usize>,
    /// The elements, row-major (C order), `shape.iter().product()` of them.
    pub data: NpyData,
}

impl NpyArray {
    /// The element type.
    pub fn dtype(&self) -> NpyDtype {
        match self.data {
            NpyData::F64(_) => NpyDtype::F64,
            NpyData::I64(_) => NpyDtype::I64,
        }
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        match &self.data {
            NpyData::F64(v) => v.len(),
            NpyData::I64(v) => v.len(),
        }
    }

    /// Whether the array holds no element.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The `f64` elements (row-major), if the dtype is `<f8`.
    pub fn as_f64(&self) -> Option<&[f64]> {
        match &self.data {
            NpyData::F64(v) => Some(v),
            NpyData::I64(_) => None,
        }
    }

    /// The `i64` elements (row-major), if the dtype is `<i8`.
    pub fn as_i64(&self) -> Option<&[i64]> {
        match &self.data {
            NpyData::I64(v) => Some(v),
            NpyData::F64(_) => None,
        }
    }

    /// Row `i` of a 2-D `<f8` array (`None` for another dtype, another rank, or `i` out of
    /// range).
    pub fn row_f64(&self, i: usize) -> Option<&[f64]> {
        let [rows, cols] = self.shape[..] else { return None };
        if i >= rows {
            return None;
        }
        self.as_f64().map(|v| &v[i * cols..(i + 1) * cols])
    }
}

fn npy_err(path: &Path, message: impl Into<String>) -> IoError {
    IoError::Npy { path: path.to_path_buf(), message: message.into() }
}

/// Reads a `.npy` file (the extension does not matter: comma2k19 ships them without one).
///
/// Errors: [`IoError::Io`] when the file cannot be read, [`IoError::Npy`] when it is not a
/// well-formed `.npy` array of a supported dtype.
pub fn read_npy(path: impl AsRef<Path>) -> Result<NpyArray, IoError> {
    let path = path.as_ref();
    let bytes =
        std::fs::read(path).map_err(|source| IoError::Io { path: path.to_path_buf(), source })?;
    parse_npy(&bytes, path)
}

/// Reads a `.npy` file that must hold `<f8` data, returning its shape and its elements in
/// row-major order.
pub fn read_npy_f64(path: impl AsRef<Path>) -> Result<(Vec<usize>, Vec<f64>), IoError> {
    let path = path.as_ref();
    let a = read_npy(path)?;
    match a.data {
        NpyData::F64(v) => Ok((a.shape, v)),
        NpyData::I64(_) => Err(npy_err(path, "expected dtype '<f8', found '<i8'")),
    }
}

/// Parses the bytes of a `.npy` file; `path` only names the source in errors.
pub fn parse_npy(bytes: &[u8], path: impl AsRef<Path>) -> Result<NpyArray, IoError> {
    let path = path.as_ref();
    let (header, data) = split_header(bytes, path)?;
    let h = parse_header(header)
        .map_err(|m| npy_err(path, format!("header {:?}: {m}", header.trim_end())))?;
    let dtype = match h.descr.as_str() {
        "<f8" => NpyDtype::F64,
        "<i8" => NpyDtype::I64,
        other => {
            let hint =
                if other.starts_with('>') { " (big-endian data is not supported)" } else { "" };
            return Err(npy_err(
                path,
                format!("unsupported dtype {other:?}{hint}: only '<f8' and '<i8' are read"),
            ));
        }
    };
    let n = h
        .shape
        .iter()
        .try_fold(1usize, |acc, &d| acc.checked_mul(d))
        .ok_or_else(|| npy_err(path, format!("shape {:?} has too many elements", h.shape)))?;
    let need = n
        .checked_mul(8)
        .ok_or_else(|| npy_err(path, format!("shape {:?} has too many elements", h.shape)))?;
    if data.len() < need {
        return Err(npy_err(
            path,
            format!(
                "data truncated: shape {:?} of {} needs {need} bytes, the file has {}",
                h.shape,
                dtype.descr(),
                data.len()
            ),
        ));
    }
    if data.len() > need {
        return Err(npy_err(
            path,
            format!(
                "{} bytes after the data (shape {:?} of {} needs {need})",
                data.len() - need,
                h.shape,
                dtype.descr()
            ),
        ));
    }
    let words = data.chunks_exact(8).map(|c| {
        let mut b = [0u8; 8];
        b.copy_from_slice(c);
        b
    });
    let data = match dtype {
        NpyDtype::F64 => {
            let v: Vec<f64> = words.map(f64::from_le_bytes).collect();
            NpyData::F64(if h.fortran_order { fortran_to_c(&v, &h.shape) } else { v })
        }
        NpyDtype::I64 => {
            let v: Vec<i64> = words.map(i64::from_le_bytes).collect();
            NpyData::I64(if h.fortran_order { fortran_to_c(&v, &h.shape) } else { v })
        }
    };
    Ok(NpyArray { shape: h.shape, data })
}

/// Splits a file into its header text and its data bytes.
fn split_header<'a>(bytes: &'a [u8], path: &Path) -> Result<(&'a str, &'a [u8]), IoError> {
    if bytes.len() < 8 {
        return Err(npy_err(
            path,
            format!("truncated: {} bytes, shorter than the 8-byte preamble", bytes.len()),
        ));
    }
    if &bytes[..6] != MAGIC {
        return Err(npy_err(path, "not a .npy file (the magic string \\x93NUMPY is missing)"));
    }
    let (major, minor) = (bytes[6], bytes[7]);
    let (len, start) = match major {
        1 => {
            if bytes.len() < 10 {
                return Err(npy_err(path, "truncated in the header length"));
            }
            (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10)
        }
        2 | 3 => {
            if bytes.len() < 12 {
                return Err(npy_err(path, "truncated in the header length"));
            }
            let l = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
            (l as usize, 12)
        }
        _ => {
            return Err(npy_err(
                path,
                format!("unsupported format version {major}.{minor} (1.x, 2.x and 3.x are read)"),
            ));
        }
    };
    let end = start + len;
    if bytes.len() < end {
        return Err(npy_err(
            path,
            format!(
                "header truncated: it declares {len} bytes, the file ends {} bytes in",
                bytes.len() - start
            ),
        ));
    }
    // Versions 1 and 2 are latin-1 (in practice ASCII), version 3 UTF-8.
    let header = std::str::from_utf8(&bytes[start..end])
        .map_err(|_| npy_err(path, "the header is not ASCII / UTF-8 text"))?;
    Ok((header, &bytes[end..]))
}

/// The three keys of a `.npy` header.
#[derive(Debug, Clone, PartialEq)]
struct Header {
    descr: String,
    fortran_order: bool,
    shape: Vec<usize>,
}

/// A value of the Python-literal subset used in `.npy` headers.
#[derive(Debug, Clone, PartialEq)]
enum Lit {
    Str(String),
    Bool(bool),
    Tuple(Vec<usize>),
}

/// A cursor over the header text.
struct Cursor<'a> {
    s: &'a [u8],
    i: usize,
}

impl Cursor<'_> {
    fn skip_ws(&mut self) {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }
    fn peek(&mut self) -> Option<u8> {
        self.skip_ws();
        self.s.get(self.i).copied()
    }
    fn expect(&mut self, c: u8) -> Result<(), String> {
        match self.peek() {
            Some(x) if x == c => {
                self.i += 1;
                Ok(())
            }
            Some(x) => {
                Err(format!("expected '{}' at {}, found '{}'", c as char, self.i, x as char))
            }
            None => Err(format!("expected '{}', found the end of the header", c as char)),
        }
    }
    fn string(&mut self) -> Result<String, String> {
        let q = self.peek().ok_or("expected a string, found the end")?;
        if q != b'\'' && q != b'"' {
            return Err(format!("expected a quoted string at {}", self.i));
        }
        self.i += 1;
        let start = self.i;
        while self.i < self.s.len() && self.s[self.i] != q {
            self.i += 1;
        }
        if self.i >= self.s.len() {
            return Err("unterminated string".into());
        }
        let out = String::from_utf8_lossy(&self.s[start..self.i]).into_owned();
        self.i += 1;
        Ok(out)
    }
    fn word(&mut self) -> &[u8] {
        self.skip_ws();
        let start = self.i;
        while self.i < self.s.len() && (self.s[self.i].is_ascii_alphanumeric()) {
            self.i += 1;
        }
        &self.s[start..self.i]
    }
    fn value(&mut self) -> Result<Lit, String> {
        match self.peek() {
            Some(b'\'' | b'"') => self.string().map(Lit::Str),
            Some(b'(') => {
                self.i += 1;
                let mut dims = Vec::new();
                loop {
                    match self.peek() {
                        Some(b')') => {
                            self.i += 1;
                            return Ok(Lit::Tuple(dims));
                        }
                        Some(b',') if !dims.is_empty() => self.i += 1,
                        Some(c) if c.is_ascii_digit() => {
                            let w = self.word();
                            let txt = std::str::from_utf8(w).unwrap_or("");
                            let d = txt
                                .trim_end_matches('L')
                                .parse::<usize>()
                                .map_err(|_| format!("bad dimension {txt:?} in the shape"))?;
                            dims.push(d);
                        }
                        Some(c) => {
                            return Err(format!("unexpected '{}' in the shape tuple", c as char));
                        }
                        None => return Err("unterminated shape tuple".into()),
                    }
                }
            }
            Some(_) => match self.word() {
                b"True" => Ok(Lit::Bool(true)),
                b"False" => Ok(Lit::Bool(false)),
                w => Err(format!("unexpected value {:?}", String::from_utf8_lossy(w))),
            },
            None => Err("expected a value, found the end".into()),
        }
    }
}

/// Parses the header dictionary, e.g. `{'descr': '<f8', 'fortran_order': False, 'shape': (3,), }`.
fn parse_header(text: &str) -> Result<Header, String> {
    let mut c = Cursor { s: text.as_bytes(), i: 0 };
    c.expect(b'{')?;
    let (mut descr, mut fortran, mut shape) = (None, None, None);
    loop {
        match c.peek() {
            Some(b'}') => {
                c.i += 1;
                break;
            }
            Some(b',') => {
                c.i += 1;
                continue;
            }
            None => return Err("unterminated dictionary".into()),
            _ => {}
        }
        let key = c.string()?;
        c.expect(b':')?;
        let v = c.value()?;
        match (key.as_str(), v) {
            ("descr", Lit::Str(s)) => descr = Some(s),
            ("fortran_order", Lit::Bool(b)) => fortran = Some(b),
            ("shape", Lit::Tuple(t)) => shape = Some(t),
            ("descr" | "fortran_order" | "shape", v) => {
                return Err(format!("key '{key}' has a value of the wrong type: {v:?}"));
            }
            (other, _) => return Err(format!("unknown key '{other}'")),
        }
    }
    if c.peek().is_some() {
        return Err("text after the dictionary".into());
    }
    Ok(Header {
        descr: descr.ok_or("key 'descr' is missing")?,
        fortran_order: fortran.ok_or("key 'fortran_order' is missing")?,
        shape: shape.ok_or("key 'shape' is missing")?,
    })
}

/// Reorders column-major (first index fastest) elements into row-major order.
fn fortran_to_c<T: Copy>(v: &[T], shape: &[usize]) -> Vec<T> {
    if shape.len() < 2 {
        return v.to_vec();
    }
    // Fortran strides: stride[0] = 1, stride[k] = stride[k-1] * shape[k-1].
    let mut fstride = vec![1usize; shape.len()];
    for k in 1..shape.len() {
        fstride[k] = fstride[k - 1] * shape[k - 1];
    }
    let mut idx = vec![0usize; shape.len()];
    let mut out = Vec::with_capacity(v.len());
    for _ in 0..v.len() {
        let off: usize = idx.iter().zip(&fstride).map(|(i, s)| i * s).sum();
        out.push(v[off]);
        // Advance the C-order multi-index (last index fastest).
        for k in (0..shape.len()).rev() {
            idx[k] += 1;
            if idx[k] < shape[k] {
                break;
            }
            idx[k] = 0;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A v1 (or v2) file from a header dictionary and raw data words.
    fn file(version: u8, header: &str, words: &[[u8; 8]]) -> Vec<u8> {
        let mut b = MAGIC.to_vec();
        b.push(version);
        b.push(0);
        // numpy pads the header with spaces and a newline to a multiple of 64 bytes.
        let pre = if version == 1 { 10 } else { 12 };
        let mut h = header.to_string();
        while !(pre + h.len() + 1).is_multiple_of(64) {
            h.push(' ');
        }
        h.push('\n');
        if version == 1 {
            b.extend_from_slice(&(h.len() as u16).to_le_bytes());
        } else {
            b.extend_from_slice(&(h.len() as u32).to_le_bytes());
        }
        b.extend_from_slice(h.as_bytes());
        for w in words {
            b.extend_from_slice(w);
        }
        b
    }

    fn f(v: &[f64]) -> Vec<[u8; 8]> {
        v.iter().map(|x| x.to_le_bytes()).collect()
    }

    fn ints(v: &[i64]) -> Vec<[u8; 8]> {
        v.iter().map(|x| x.to_le_bytes()).collect()
    }

    /// A v1 `<f8` file of `values` with `shape` (as numpy writes it, like `(2, 3)`), in Fortran
    /// order when `fortran`.
    fn f8_file(fortran: bool, shape: &str, values: &[f64]) -> Vec<u8> {
        let order = if fortran { "True" } else { "False" };
        file(
            1,
            &format!("{{'descr': '<f8', 'fortran_order': {order}, 'shape': {shape}, }}"),
            &f(values),
        )
    }

    fn msg(e: IoError) -> String {
        e.to_string()
    }

    #[test]
    fn c_order_2d_f64() {
        let b = f8_file(false, "(2, 3)", &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let a = parse_npy(&b, "c.npy").unwrap();
        assert_eq!(a.shape, vec![2, 3]);
        assert_eq!(a.dtype(), NpyDtype::F64);
        assert_eq!(a.as_f64().unwrap(), &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!(a.row_f64(0).unwrap(), &[1.0, 2.0, 3.0]);
        assert!(a.row_f64(2).is_none());
    }

    #[test]
    fn fortran_order_2d_f64_comes_back_row_major() {
        // [[1, 2, 3], [4, 5, 6]] stored column by column.
        let b = f8_file(true, "(2, 3)", &[1.0, 4.0, 2.0, 5.0, 3.0, 6.0]);
        let a = parse_npy(&b, "f.npy").unwrap();
        assert_eq!(a.as_f64().unwrap(), &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        // A tall (n, 3) array as the comma2k19 IMU files have.
        let n = 5;
        let col_major: Vec<f64> =
            (0..3).flat_map(|c| (0..n).map(move |r| (10 * r + c) as f64)).collect();
        let b = f8_file(true, &format!("({n}, 3)"), &col_major);
        let a = parse_npy(&b, "imu").unwrap();
        for r in 0..n {
            let want = [(10 * r) as f64, (10 * r + 1) as f64, (10 * r + 2) as f64];
            assert_eq!(a.row_f64(r).unwrap(), &want);
        }
    }

    #[test]
    fn fortran_order_3d_and_1d() {
        // shape (2, 2, 2): element (i, j, k) = 100 i + 10 j + k, stored i fastest.
        let mut col = Vec::new();
        for k in 0..2 {
            for j in 0..2 {
                for i in 0..2 {
                    col.push((100 * i + 10 * j + k) as i64);
                }
            }
        }
        let b =
            file(1, "{'descr': '<i8', 'fortran_order': True, 'shape': (2, 2, 2), }", &ints(&col));
        let a = parse_npy(&b, "3d").unwrap();
        assert_eq!(a.as_i64().unwrap(), &[0, 1, 10, 11, 100, 101, 110, 111]);
        let b = f8_file(true, "(3,)", &[1., 2., 3.]);
        assert_eq!(parse_npy(&b, "1d").unwrap().as_f64().unwrap(), &[1.0, 2.0, 3.0]);
    }

    #[test]
    fn i64_1d_version_2_and_key_order() {
        let b = file(
            2,
            "{'shape': (3,), 'fortran_order': False, 'descr': '<i8'}",
            &ints(&[-3, 0, i64::MAX]),
        );
        let a = parse_npy(&b, "i.npy").unwrap();
        assert_eq!(a.shape, vec![3]);
        assert_eq!(a.as_i64().unwrap(), &[-3, 0, i64::MAX]);
        assert!(a.as_f64().is_none());
    }

    #[test]
    fn scalar_and_empty_arrays() {
        let b = f8_file(false, "()", &[2.5]);
        let a = parse_npy(&b, "s").unwrap();
        assert!(a.shape.is_empty());
        assert_eq!(a.as_f64().unwrap(), &[2.5]);
        let b = file(1, "{'descr': '<f8', 'fortran_order': False, 'shape': (0, 3), }", &[]);
        let a = parse_npy(&b, "e").unwrap();
        assert!(a.is_empty() && a.shape == vec![0, 3]);
    }

    #[test]
    fn truncated_header_is_an_error_naming_the_file() {
        let b = f8_file(false, "(2,)", &[1., 2.]);
        let e = parse_npy(&b[..30], "cut.npy").unwrap_err();
        let m = msg(e);
        assert!(m.contains("cut.npy") && m.contains("header truncated"), "{m}");
        let m = msg(parse_npy(&b[..9], "cut.npy").unwrap_err());
        assert!(m.contains("cut.npy") && m.contains("truncated"), "{m}");
        let m = msg(parse_npy(&b[..4], "cut.npy").unwrap_err());
        assert!(m.contains("truncated"), "{m}");
    }

    #[test]
    fn truncated_or_overlong_data_is_an_error() {
        let b = f8_file(false, "(2, 2)", &[1.; 4]);
        let m = msg(parse_npy(&b[..b.len() - 3], "short").unwrap_err());
        assert!(
            m.contains("short") && m.contains("data truncated") && m.contains("32 bytes"),
            "{m}"
        );
        let mut long = b.clone();
        long.push(0);
        let m = msg(parse_npy(&long, "long").unwrap_err());
        assert!(m.contains("1 bytes after the data"), "{m}");
    }

    #[test]
    fn wrong_dtype_is_an_error() {
        for (d, hint) in [("<f4", "unsupported dtype"), (">f8", "big-endian"), ("|u1", "'<f8'")] {
            let h = format!("{{'descr': '{d}', 'fortran_order': False, 'shape': (1,), }}");
            let b = file(1, &h, &f(&[1.0]));
            let m = msg(parse_npy(&b, "d.npy").unwrap_err());
            assert!(m.contains("d.npy") && m.contains(hint), "{m}");
        }
        // read_npy_f64 refuses <i8.
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("ints");
        std::fs::write(
            &p,
            file(1, "{'descr': '<i8', 'fortran_order': False, 'shape': (1,), }", &ints(&[1])),
        )
        .unwrap();
        let m = msg(read_npy_f64(&p).unwrap_err());
        assert!(m.contains("ints") && m.contains("expected dtype '<f8'"), "{m}");
    }

    #[test]
    fn malformed_headers_are_errors() {
        let bad = [
            ("{'descr': '<f8', 'shape': (1,), }", "'fortran_order' is missing"),
            ("{'descr': '<f8', 'fortran_order': Maybe, 'shape': (1,), }", "unexpected value"),
            ("{'descr': '<f8', 'fortran_order': False, 'shape': (1, x), }", "shape"),
            ("{'descr': '<f8', 'fortran_order': False, 'shape': (1,), 'x': 'y'}", "unknown key"),
            ("['descr']", "expected '{'"),
            ("{'descr': '<f8', 'fortran_order': False, 'shape': '3'}", "wrong type"),
            ("{'descr: '<f8'}", "expected ':'"),
        ];
        for (h, want) in bad {
            let b = file(1, h, &f(&[1.0]));
            let m = msg(parse_npy(&b, "h.npy").unwrap_err());
            assert!(m.contains("h.npy") && m.contains(want), "{h}: {m}");
        }
        let mut b = f8_file(false, "(1,)", &[1.0]);
        b[0] = b'X';
        assert!(msg(parse_npy(&b, "m").unwrap_err()).contains("magic"));
        b[0] = 0x93;
        b[6] = 9;
        assert!(msg(parse_npy(&b, "v").unwrap_err()).contains("version 9.0"));
    }

    #[test]
    fn missing_file_is_an_io_error() {
        let e = read_npy("/nonexistent/infraloc/x.npy").unwrap_err();
        assert!(matches!(e, IoError::Io { .. }));
        assert_eq!(e.path().unwrap(), Path::new("/nonexistent/infraloc/x.npy"));
    }
}
