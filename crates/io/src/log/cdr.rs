//! A small OMG CDR (XCDR1, "plain CDR") writer and reader, as ROS 2 uses for message payloads.
//!
//! A payload starts with a 4-byte encapsulation header (`00 01 00 00` for little-endian CDR,
//! `00 00 00 00` for big-endian), then the fields in declaration order:
//!
//! - primitives are aligned to their own size (1, 2, 4 or 8 bytes), measured from the first
//!   byte *after* the encapsulation header, padding with zero bytes;
//! - a `string` is a `uint32` length that counts the terminating NUL, the UTF-8 bytes, then
//!   the NUL (so `""` is `01 00 00 00 00`);
//! - a sequence (`T[]`) is a `uint32` element count followed by the elements; a fixed array
//!   (`T[N]`) is the `N` elements alone;
//! - nested messages add no alignment or padding of their own.
//!
//! The writer always writes little-endian; the reader reads both byte orders. Every read is
//! bounds-checked and returns a [`CdrError`] (never panics) naming the field and the byte
//! offset in the payload, counted from the start of the encapsulation header.
//!
//! ```
//! use infraloc_io::log::cdr::{CdrReader, CdrWriter};
//!
//! let mut w = CdrWriter::new();
//! w.u8(7);
//! w.f64(1.5); // aligned to 8: 7 bytes of padding after the u8
//! w.string("ab").unwrap();
//! let bytes = w.into_bytes();
//! assert_eq!(bytes.len(), 4 + 1 + 7 + 8 + 4 + 3);
//!
//! let mut r = CdrReader::new(&bytes).unwrap();
//! assert_eq!(r.u8("a").unwrap(), 7);
//! assert_eq!(r.f64("b").unwrap(), 1.5);
//! assert_eq!(r.string("c").unwrap(), "ab");
//! r.finish().unwrap();
//! ```

use std::fmt;

/// The encapsulation header of a little-endian plain-CDR payload (`CDR_LE`).
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
/// The encapsulation header of a big-endian plain-CDR payload (`CDR_BE`).
pub const CDR_BE_HEADER: [u8; 4] = [0x00, 0x00, 0x00, 0x00];
/// Length of the encapsulation header, bytes.
pub const HEADER_LEN: usize = 4;

/// A malformed CDR payload, or a value that cannot be encoded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CdrError {
    /// Byte offset in the payload (counted from the start of the encapsulation header) where
    /// the problem was found.
    pub offset: usize,
    /// What went wrong, naming the field.
    pub message: String,
    /// The problem is a NaN or infinite value where a finite number is required (the message
    /// is otherwise well formed): a sensor reader drops such a frame and counts it instead of
    /// failing.
    pub non_finite: bool,
}

impl fmt::Display for CdrError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "CDR payload byte {}: {}", self.offset, self.message)
    }
}

impl std::error::Error for CdrError {}

impl CdrError {
    /// Places the error inside element `index` of the sequence or array `prefix`: the field
    /// `x` becomes `prefix[index].x`. Lets decoders name fields precisely without formatting
    /// names on the success path.
    pub fn within(mut self, prefix: &str, index: usize) -> Self {
        self.message = match self.message.strip_prefix("field `") {
            Some(rest) => format!("field `{prefix}[{index}].{rest}"),
            None => format!("in `{prefix}[{index}]`: {}", self.message),
        };
        self
    }
}

/// Calls `$m!` with the table of the aligned primitives: method name, Rust type, size (= alignment)
/// in bytes, and the IDL type named in the docs. The writer and the reader expand it.
macro_rules! aligned_primitives {
    ($m:ident) => {
        $m! {
            u16: u16, 2, "a `uint16`";
            i16: i16, 2, "an `int16`";
            u32: u32, 4, "a `uint32`";
            i32: i32, 4, "an `int32`";
            u64: u64, 8, "a `uint64`";
            i64: i64, 8, "an `int64`";
            f32: f32, 4, "a `float32`";
            f64: f64, 8, "a `float64`";
        }
    };
}

/// `CdrWriter`'s method per aligned primitive: pad to its size, then its little-endian bytes.
macro_rules! write_prims {
    ($($name:ident: $t:ty, $n:literal, $idl:literal;)*) => {
        $(
            #[doc = concat!("Writes ", $idl, ", ", stringify!($n), "-byte aligned.")]
            pub fn $name(&mut self, v: $t) {
                self.align($n);
                self.buf.extend_from_slice(&v.to_le_bytes());
            }
        )*
    };
}

/// `CdrReader`'s method per aligned primitive: skip the padding, then read it in the payload's
/// byte order.
macro_rules! read_prims {
    ($($name:ident: $t:ty, $n:literal, $idl:literal;)*) => {
        $(
            #[doc = concat!("Reads ", $idl, " (", stringify!($n), "-byte aligned).")]
            pub fn $name(&mut self, field: &str) -> Result<$t, CdrError> {
                self.align($n, field)?;
                let b: [u8; $n] = self
                    .take($n, field)?
                    .try_into()
                    .map_err(|_| self.err(field, "internal length error"))?;
                Ok(if self.big_endian { <$t>::from_be_bytes(b) } else { <$t>::from_le_bytes(b) })
            }
        )*
    };
}

/// Writes a little-endian plain-CDR payload, encapsulation header included.
#[derive(Debug, Clone)]
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl CdrWriter {
    /// A new payload holding only the `CDR_LE` encapsulation header.
    pub fn new() -> Self {
        Self::with_buffer(Vec::with_capacity(256))
    }

    /// A new payload that reuses `buf`'s allocation (its contents are discarded).
    pub fn with_buffer(mut buf: Vec<u8>) -> Self {
        buf.clear();
        buf.extend_from_slice(&CDR_LE_HEADER);
        CdrWriter { buf }
    }

    /// The bytes written so far, header included.
    pub fn as_bytes(&self) -> &[u8] {
        &self.buf
    }

    /// The finished payload, header included.
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }

    /// Pads with zero bytes to a multiple of `n` bytes after the header.
    fn align(&mut self, n: usize) {
        let pos = self.buf.len() - HEADER_LEN;
        let pad = (n - pos % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    /// Writes a `uint8` (or `byte` / `char`).
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    /// Writes an `int8`.
    pub fn i8(&mut self, v: i8) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// Writes a `bool` (one byte, 0 or 1).
    pub fn bool(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }
    aligned_primitives!(write_prims);
    /// Writes a fixed-size `float64[N]` array (no length prefix).
    pub fn f64_array(&mut self, v: &[f64]) {
        for &x in v {
            self.f64(x);
        }
    }
    /// Writes a `string`: `uint32` length including the NUL, the bytes, the NUL.
    ///
    /// Fails if the string contains a NUL byte or is longer than `u32::MAX - 1` bytes.
    pub fn string(&mut self, s: &str) -> Result<(), CdrError> {
        if s.as_bytes().contains(&0) {
            return Err(CdrError {
                offset: self.buf.len(),
                message: format!("string {s:?} contains a NUL byte"),
                non_finite: false,
            });
        }
        let len = u32::try_from(s.len() + 1).map_err(|_| CdrError {
            offset: self.buf.len(),
            message: format!("string of {} bytes is too long for CDR", s.len()),
            non_finite: false,
        })?;
        self.u32(len);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
        Ok(())
    }
    /// Writes the `uint32` element count of a sequence; the caller then writes the elements.
    pub fn seq_len(&mut self, n: usize) -> Result<(), CdrError> {
        let n = u32::try_from(n).map_err(|_| CdrError {
            offset: self.buf.len(),
            message: format!("sequence of {n} elements is too long for CDR"),
            non_finite: false,
        })?;
        self.u32(n);
        Ok(())
    }
}

/// Reads a plain-CDR payload (either byte order), bounds-checked.
#[derive(Debug, Clone)]
pub struct CdrReader<'a> {
    data: &'a [u8],
    pos: usize,
    big_endian: bool,
}

impl<'a> CdrReader<'a> {
    /// A reader over a whole payload, encapsulation header included. Fails unless the header is
    /// `CDR_LE` or `CDR_BE` (XCDR2 and parameter-list encodings are not supported).
    pub fn new(payload: &'a [u8]) -> Result<Self, CdrError> {
        if payload.len() < HEADER_LEN {
            return Err(CdrError {
                offset: 0,
                message: format!(
                    "payload of {} bytes is shorter than the 4-byte encapsulation header",
                    payload.len()
                ),
                non_finite: false,
            });
        }
        let big_endian = match [payload[0], payload[1]] {
            [0x00, 0x01] => false,
            [0x00, 0x00] => true,
            other => {
                return Err(CdrError {
                    offset: 0,
                    message: format!(
                        "unsupported encapsulation {:02x} {:02x} (only plain CDR, 00 00 / 00 01)",
                        other[0], other[1]
                    ),
                    non_finite: false,
                });
            }
        };
        Ok(CdrReader { data: payload, pos: HEADER_LEN, big_endian })
    }

    /// Current byte offset, counted from the start of the encapsulation header.
    pub fn position(&self) -> usize {
        self.pos
    }

    /// Bytes left to read.
    pub fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }

    fn err(&self, field: &str, what: &str) -> CdrError {
        CdrError {
            offset: self.pos,
            message: format!("field `{field}`: {what}"),
            non_finite: false,
        }
    }

    fn too_short(&self, field: &str, need: usize) -> CdrError {
        self.err(
            field,
            &format!(
                "payload too short: need {need} more bytes, {} left of {}",
                self.remaining(),
                self.data.len()
            ),
        )
    }

    fn align(&mut self, n: usize, field: &str) -> Result<(), CdrError> {
        let rel = self.pos - HEADER_LEN;
        let pad = (n - rel % n) % n;
        if self.remaining() < pad {
            return Err(self.too_short(field, pad));
        }
        self.pos += pad;
        Ok(())
    }

    fn take(&mut self, n: usize, field: &str) -> Result<&'a [u8], CdrError> {
        if self.remaining() < n {
            return Err(self.too_short(field, n));
        }
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    /// Reads a `uint8`.
    pub fn u8(&mut self, field: &str) -> Result<u8, CdrError> {
        Ok(self.take(1, field)?[0])
    }
    /// Reads an `int8`.
    pub fn i8(&mut self, field: &str) -> Result<i8, CdrError> {
        Ok(self.take(1, field)?[0] as i8)
    }
    /// Reads a `bool`; any byte other than 0 or 1 is an error.
    pub fn bool(&mut self, field: &str) -> Result<bool, CdrError> {
        match self.take(1, field)?[0] {
            0 => Ok(false),
            1 => Ok(true),
            b => {
                self.pos -= 1;
                Err(self.err(field, &format!("invalid bool byte {b:#04x}")))
            }
        }
    }
    aligned_primitives!(read_prims);

    /// Reads `N` finite f64s in order, each checked as [`Self::finite_f64`] under its field name.
    pub fn finite_f64s<const N: usize>(&mut self, fields: [&str; N]) -> Result<[f64; N], CdrError> {
        let mut out = [0.0; N];
        for (v, field) in out.iter_mut().zip(fields) {
            *v = self.finite_f64(field)?;
        }
        Ok(out)
    }

    /// Reads a `float64` that must be finite (not NaN or infinite).
    pub fn finite_f64(&mut self, field: &str) -> Result<f64, CdrError> {
        let at = self.pos;
        let v = self.f64(field)?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(CdrError {
                offset: at,
                message: format!("field `{field}`: {v} where a finite number is required"),
                non_finite: true,
            })
        }
    }

    /// Reads a fixed-size `float64[N]` array.
    pub fn f64_array<const N: usize>(&mut self, field: &str) -> Result<[f64; N], CdrError> {
        let mut out = [0.0; N];
        for x in &mut out {
            *x = self.f64(field)?;
        }
        Ok(out)
    }

    /// Reads a `string` (UTF-8, NUL-terminated, length including the NUL). A length of 0,
    /// which some writers use for the empty string, is accepted.
    pub fn string(&mut self, field: &str) -> Result<String, CdrError> {
        let len = self.u32(field)? as usize;
        if len == 0 {
            return Ok(String::new());
        }
        let start = self.pos;
        let bytes = self.take(len, field).inspect_err(|_| self.pos = start)?;
        let (body, nul) = bytes.split_at(len - 1);
        if nul != [0] {
            self.pos = start;
            return Err(self.err(field, "string is not NUL-terminated"));
        }
        match std::str::from_utf8(body) {
            Ok(s) => Ok(s.to_owned()),
            Err(e) => {
                self.pos = start;
                Err(self.err(field, &format!("string is not UTF-8: {e}")))
            }
        }
    }

    /// Reads a sequence's `uint32` element count. `min_element_size` (bytes, at least 1) guards
    /// against corrupt counts: a count whose elements cannot fit in the bytes left is an error,
    /// so callers may safely pre-allocate `count` elements.
    pub fn seq_len(&mut self, field: &str, min_element_size: usize) -> Result<usize, CdrError> {
        let at = self.pos;
        let n = self.u32(field)? as usize;
        let min = n.saturating_mul(min_element_size.max(1));
        if min > self.remaining() {
            return Err(CdrError {
                offset: at,
                message: format!(
                    "field `{field}`: sequence of {n} elements needs at least {min} bytes, only {} left",
                    self.remaining()
                ),
                non_finite: false,
            });
        }
        Ok(n)
    }

    /// Ends reading: at most 3 bytes of trailing padding may remain (writers pad payloads to a
    /// multiple of 4); anything more means the payload does not match the schema.
    pub fn finish(self) -> Result<(), CdrError> {
        if self.remaining() > 3 {
            return Err(CdrError {
                offset: self.pos,
                message: format!(
                    "{} unread bytes after the last field: the payload does not match the schema",
                    self.remaining()
                ),
                non_finite: false,
            });
        }
        Ok(())
    }
}
