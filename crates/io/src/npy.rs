//! NumPy `.npy` arrays, for scripts that drive vsi from Python.
//!
//! Reading accepts format versions 1, 2 and 3, element types `f4`, `f8`, `u1` and `u2` in
//! either byte order, and both C and Fortran order; the array comes back as `f64` in C
//! (row-major) order with its shape and stored element type. Other element types are refused
//! with the type named. Writing produces version 1.0 little-endian `f4` or `f8`
//! in C order, the layout `numpy.load` reads with no copy.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::atomic::{write_bytes_atomic, WriteError};

const MAGIC: &[u8] = b"\x93NUMPY";
/// Largest header accepted; real headers are well under 1 KiB.
const MAX_HEADER_BYTES: usize = 64 * 1024;
/// Largest element count accepted on read (a 16k x 16k RGB image), so that a corrupt or
/// hostile shape cannot ask for an absurd allocation.
pub const MAX_ELEMENTS: usize = 16384 * 16384 * 3;
/// Headers are padded so that the data starts on this boundary, as NumPy does.
const HEADER_ALIGN: usize = 64;

/// A `.npy` file that cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum NpyError {
    /// The file could not be opened or read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The file's content is not a valid array vsi can use.
    #[error("{}: {what}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
}

/// An array read from a `.npy` file: values in C order and the shape.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    /// Dimensions, outermost first (`[rows, cols]` or `[rows, cols, channels]`).
    pub shape: Vec<usize>,
    /// Values in C (row-major) order.
    pub data: Vec<f64>,
    /// Whether the stored elements are integers (`uint8`, `uint16`), not floats: the same as
    /// `dtype.is_integer()`, kept for the readers that only need this.
    pub integer: bool,
    /// The stored element type, for readers that interpret the codes (8-bit and 16-bit
    /// images are sRGB code values with different full scales).
    pub dtype: NpyDtype,
}

/// The element types vsi reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NpyDtype {
    /// `float32`.
    F4,
    /// `float64`.
    F8,
    /// `uint8`.
    U1,
    /// `uint16`.
    U2,
}

impl NpyDtype {
    /// Whether the type holds integers.
    pub fn is_integer(self) -> bool {
        matches!(self, NpyDtype::U1 | NpyDtype::U2)
    }

    /// The NumPy name of the type (`float32`, `uint8`, ...).
    pub fn name(self) -> &'static str {
        descr_name(self)
    }

    fn size(self) -> usize {
        match self {
            NpyDtype::F4 => 4,
            NpyDtype::F8 => 8,
            NpyDtype::U1 => 1,
            NpyDtype::U2 => 2,
        }
    }
}

/// Reads a `.npy` file.
pub fn read_npy(path: &Path) -> Result<NpyArray, NpyError> {
    let bytes = std::fs::read(path).map_err(|source| NpyError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    decode_npy(&bytes).map_err(|what| NpyError::Format {
        path: path.to_path_buf(),
        what,
    })
}

/// A `.npy` file's checked header and its data bytes, not yet decoded: for readers that turn
/// the elements straight into their own type, without the `f64` copy of the whole array that
/// [`decode_npy`] makes (a 12-megapixel `float32` image would pass through 288 MB of it).
#[derive(Debug, Clone)]
pub struct NpyView<'a> {
    /// Dimensions, outermost first.
    pub shape: Vec<usize>,
    /// The stored element type.
    pub dtype: NpyDtype,
    /// Whether the elements are stored first index fastest (see [`NpyView::get`]).
    pub fortran: bool,
    big_endian: bool,
    body: &'a [u8],
}

impl NpyView<'_> {
    /// Element `i` in storage order: C order (last index fastest) unless [`NpyView::fortran`].
    /// `i` must be below the shape's product, which the data was checked to hold.
    pub fn get(&self, i: usize) -> f64 {
        let size = self.dtype.size();
        decode_element(&self.body[i * size..][..size], self.dtype, self.big_endian)
    }
}

/// A `.npy` header, checked: what the data must be.
struct Header {
    shape: Vec<usize>,
    dtype: NpyDtype,
    fortran: bool,
    big_endian: bool,
    /// Where the data starts.
    data_start: usize,
    /// Bytes of data the shape needs.
    data_len: usize,
}

/// Bytes of a file that are enough to hold any header [`parse_npy`] accepts: the magic,
/// the version, the longest length field and [`MAX_HEADER_BYTES`] of header text.
pub const NPY_HEADER_PREFIX: usize = MAGIC.len() + 6 + MAX_HEADER_BYTES;

/// Parses the header at the start of `bytes` (the data need not follow).
fn parse_header(bytes: &[u8]) -> Result<Header, String> {
    if bytes.len() < MAGIC.len() + 4 || &bytes[..MAGIC.len()] != MAGIC {
        return Err("not a .npy file (missing the \\x93NUMPY magic)".into());
    }
    let major = bytes[6];
    let (header_len, header_start) = match major {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 => {
            if bytes.len() < 12 {
                return Err("truncated header".into());
            }
            let n = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize;
            (n, 12)
        }
        v => return Err(format!("unsupported .npy format version {v}")),
    };
    if header_len > MAX_HEADER_BYTES || header_start + header_len > bytes.len() {
        return Err(format!("header length {header_len} is invalid"));
    }
    let header = std::str::from_utf8(&bytes[header_start..header_start + header_len])
        .map_err(|_| "header is not text".to_string())?;
    let (dtype, big_endian) = parse_descr(header)?;
    let fortran = parse_fortran(header)?;
    let shape = parse_shape(header)?;
    let count = shape
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .filter(|&n| n <= MAX_ELEMENTS)
        .ok_or_else(|| format!("shape {shape:?} exceeds the limit of {MAX_ELEMENTS} elements"))?;
    Ok(Header {
        data_len: count * dtype.size(),
        shape,
        dtype,
        fortran,
        big_endian,
        data_start: header_start + header_len,
    })
}

impl Header {
    /// The error for a file whose data is `have` bytes, unless that is what the shape needs.
    fn check_data_len(&self, have: u64) -> Result<(), String> {
        if have == self.data_len as u64 {
            return Ok(());
        }
        Err(format!(
            "shape {:?} of {} needs {} data bytes, file has {have}",
            self.shape,
            descr_name(self.dtype),
            self.data_len,
        ))
    }
}

/// The header of a `.npy` file read from its first bytes `prefix` (at least
/// [`NPY_HEADER_PREFIX`] of them, or the whole file): its shape, and a check of the file's
/// length against it. A reader refuses a file by its shape and length before it reads the
/// data (a header may claim gigabytes, and a file may hold them).
pub fn npy_header(prefix: &[u8]) -> Result<NpyHeader, String> {
    parse_header(prefix).map(NpyHeader)
}

/// A checked `.npy` header ([`npy_header`]).
pub struct NpyHeader(Header);

impl NpyHeader {
    /// Dimensions, outermost first.
    pub fn shape(&self) -> &[usize] {
        &self.0.shape
    }

    /// The error for a file of `file_len` bytes, unless that is the header's size with the
    /// data its shape needs.
    pub fn check_file_len(&self, file_len: u64) -> Result<(), String> {
        self.0
            .check_data_len(file_len.saturating_sub(self.0.data_start as u64))
    }
}

/// Checks the header of a `.npy` file and that its data is the size the header says.
pub fn parse_npy(bytes: &[u8]) -> Result<NpyView<'_>, String> {
    let header = parse_header(bytes)?;
    let body = &bytes[header.data_start..];
    header.check_data_len(body.len() as u64)?;
    Ok(NpyView {
        shape: header.shape,
        dtype: header.dtype,
        fortran: header.fortran,
        big_endian: header.big_endian,
        body,
    })
}

/// Decodes the bytes of a `.npy` file; the error says what is wrong with them.
pub fn decode_npy(bytes: &[u8]) -> Result<NpyArray, String> {
    let view = parse_npy(bytes)?;
    let size = view.dtype.size();
    // Element by element is most of the time of reading a large array; the elements are
    // independent.
    let mut data: Vec<f64> = view
        .body
        .par_chunks_exact(size)
        .map(|c| decode_element(c, view.dtype, view.big_endian))
        .collect();
    if view.fortran && view.shape.len() > 1 {
        data = fortran_to_c(&data, &view.shape);
    }
    Ok(NpyArray {
        shape: view.shape,
        data,
        integer: view.dtype.is_integer(),
        dtype: view.dtype,
    })
}

fn descr_name(e: NpyDtype) -> &'static str {
    match e {
        NpyDtype::F4 => "float32",
        NpyDtype::F8 => "float64",
        NpyDtype::U1 => "uint8",
        NpyDtype::U2 => "uint16",
    }
}

fn decode_element(c: &[u8], e: NpyDtype, big: bool) -> f64 {
    match (e, big) {
        (NpyDtype::F4, false) => f32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64,
        (NpyDtype::F4, true) => f32::from_be_bytes([c[0], c[1], c[2], c[3]]) as f64,
        (NpyDtype::F8, false) => f64::from_le_bytes(c.try_into().expect("8-byte chunk")),
        (NpyDtype::F8, true) => f64::from_be_bytes(c.try_into().expect("8-byte chunk")),
        (NpyDtype::U1, _) => c[0] as f64,
        (NpyDtype::U2, false) => u16::from_le_bytes([c[0], c[1]]) as f64,
        (NpyDtype::U2, true) => u16::from_be_bytes([c[0], c[1]]) as f64,
    }
}

/// The text after `'key':` in the header dictionary.
fn value_after<'h>(header: &'h str, key: &str) -> Result<&'h str, String> {
    let k = format!("'{key}'");
    let at = header
        .find(&k)
        .ok_or_else(|| format!("header has no {k} field"))?;
    let rest = header[at + k.len()..].trim_start();
    rest.strip_prefix(':')
        .map(str::trim_start)
        .ok_or_else(|| format!("header field {k} is malformed"))
}

fn parse_descr(header: &str) -> Result<(NpyDtype, bool), String> {
    let v = value_after(header, "descr")?;
    let quote = v.chars().next().filter(|c| *c == '\'' || *c == '"');
    let q = quote.ok_or("header field 'descr' is not a string")?;
    let end = v[1..]
        .find(q)
        .ok_or("header field 'descr' is unterminated")?;
    let d = &v[1..1 + end];
    // Split after the first character, not the first byte: a hostile `descr` may start with
    // a multi-byte character, and splitting inside it would panic.
    let mut chars = d.chars();
    let order = chars.next();
    let code = chars.as_str();
    let big = match order {
        Some('<' | '|' | '=') => false,
        Some('>') => true,
        _ => return Err(format!("element type '{d}' is not supported")),
    };
    let e = match code {
        "f4" => NpyDtype::F4,
        "f8" => NpyDtype::F8,
        "u1" => NpyDtype::U1,
        "u2" => NpyDtype::U2,
        _ => {
            return Err(format!(
                "element type '{d}' is not supported (use float32, float64, uint8 or uint16)"
            ))
        }
    };
    Ok((e, big))
}

fn parse_fortran(header: &str) -> Result<bool, String> {
    let v = value_after(header, "fortran_order")?;
    if v.starts_with("True") {
        Ok(true)
    } else if v.starts_with("False") {
        Ok(false)
    } else {
        Err("header field 'fortran_order' is not True or False".into())
    }
}

fn parse_shape(header: &str) -> Result<Vec<usize>, String> {
    let v = value_after(header, "shape")?;
    let inner = v
        .strip_prefix('(')
        .and_then(|s| s.split(')').next())
        .ok_or("header field 'shape' is not a tuple")?;
    inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.trim_end_matches('L')
                .parse::<usize>()
                .map_err(|_| format!("shape entry '{s}' is not a whole number"))
        })
        .collect()
}

/// Reorders Fortran-order (first index fastest) data into C order.
fn fortran_to_c(data: &[f64], shape: &[usize]) -> Vec<f64> {
    let nd = shape.len();
    // Strides of the Fortran layout.
    let mut fstride = vec![1usize; nd];
    for k in 1..nd {
        fstride[k] = fstride[k - 1] * shape[k - 1];
    }
    let mut out = Vec::with_capacity(data.len());
    let mut idx = vec![0usize; nd];
    for _ in 0..data.len() {
        let off: usize = idx.iter().zip(&fstride).map(|(i, s)| i * s).sum();
        out.push(data[off]);
        // Advance the C-order multi-index (last index fastest).
        for k in (0..nd).rev() {
            idx[k] += 1;
            if idx[k] < shape[k] {
                break;
            }
            idx[k] = 0;
        }
    }
    out
}

pub(crate) fn header_bytes(descr: &str, shape: &[usize]) -> Vec<u8> {
    let dims = match shape {
        [one] => format!("{one},"),
        _ => shape
            .iter()
            .map(|d| d.to_string())
            .collect::<Vec<_>>()
            .join(", "),
    };
    let mut dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': ({dims}), }}");
    // Magic (6) + version (2) + length (2) + dict + padding + '\n' is a multiple of 64.
    let unpadded = MAGIC.len() + 4 + dict.len() + 1;
    let pad = (HEADER_ALIGN - unpadded % HEADER_ALIGN) % HEADER_ALIGN;
    dict.push_str(&" ".repeat(pad));
    dict.push('\n');
    let mut out = Vec::with_capacity(MAGIC.len() + 4 + dict.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

/// Encodes `data` (C order, `shape.iter().product()` values) as a little-endian float64 array.
pub fn encode_npy_f64(shape: &[usize], data: &[f64]) -> Vec<u8> {
    assert_eq!(
        shape.iter().product::<usize>(),
        data.len(),
        "shape mismatch"
    );
    let mut out = header_bytes("<f8", shape);
    out.reserve(data.len() * 8);
    data.iter()
        .for_each(|v| out.extend_from_slice(&v.to_le_bytes()));
    out
}

/// Encodes `data` (C order) as a little-endian float32 array.
pub fn encode_npy_f32(shape: &[usize], data: &[f32]) -> Vec<u8> {
    assert_eq!(
        shape.iter().product::<usize>(),
        data.len(),
        "shape mismatch"
    );
    let mut out = header_bytes("<f4", shape);
    out.reserve(data.len() * 4);
    data.iter()
        .for_each(|v| out.extend_from_slice(&v.to_le_bytes()));
    out
}

/// Writes a float64 `.npy` file atomically.
pub fn write_npy_f64(path: &Path, shape: &[usize], data: &[f64]) -> Result<(), WriteError> {
    write_bytes_atomic(path, &encode_npy_f64(shape, data))
}

/// Writes a float32 `.npy` file atomically.
pub fn write_npy_f32(path: &Path, shape: &[usize], data: &[f32]) -> Result<(), WriteError> {
    write_bytes_atomic(path, &encode_npy_f32(shape, data))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_f64_and_f32() {
        let data: Vec<f64> = (0..24).map(|i| i as f64 * 0.25 - 3.0).collect();
        let a = decode_npy(&encode_npy_f64(&[2, 4, 3], &data)).unwrap();
        assert_eq!(a.shape, vec![2, 4, 3]);
        assert_eq!(a.data, data);
        let f: Vec<f32> = data.iter().map(|&v| v as f32).collect();
        let b = decode_npy(&encode_npy_f32(&[6, 4], &f)).unwrap();
        assert_eq!(b.shape, vec![6, 4]);
        assert_eq!(b.data, data);
    }

    #[test]
    fn header_is_aligned_and_readable_by_numpy_rules() {
        let bytes = encode_npy_f64(&[3], &[1.0, 2.0, 3.0]);
        let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + len) % HEADER_ALIGN, 0);
        let header = std::str::from_utf8(&bytes[10..10 + len]).unwrap();
        assert!(header.contains("'shape': (3,)"));
        assert!(header.ends_with('\n'));
    }

    /// A file as `numpy.save(np.asfortranarray(a.astype('>f4')))` writes it, by hand.
    #[test]
    fn reads_big_endian_fortran_order() {
        let header = "{'descr': '>f4', 'fortran_order': True, 'shape': (2, 3), }";
        let mut bytes = Vec::new();
        bytes.extend_from_slice(MAGIC);
        bytes.extend_from_slice(&[1, 0]);
        bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
        bytes.extend_from_slice(header.as_bytes());
        // C-order array [[1,2,3],[4,5,6]] stored column by column.
        for v in [1.0f32, 4.0, 2.0, 5.0, 3.0, 6.0] {
            bytes.extend_from_slice(&v.to_be_bytes());
        }
        let a = decode_npy(&bytes).unwrap();
        assert_eq!(a.shape, vec![2, 3]);
        assert_eq!(a.data, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    }

    #[test]
    fn bad_files_say_what_is_wrong() {
        assert!(decode_npy(b"PK\x03\x04 not npy")
            .unwrap_err()
            .contains("magic"));
        let mut short = encode_npy_f64(&[4], &[1.0, 2.0, 3.0, 4.0]);
        short.truncate(short.len() - 8);
        assert!(decode_npy(&short)
            .unwrap_err()
            .contains("needs 32 data bytes"));
        let header = "{'descr': '<c16', 'fortran_order': False, 'shape': (1,), }";
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&[1, 0]);
        bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
        bytes.extend_from_slice(header.as_bytes());
        assert!(decode_npy(&bytes).unwrap_err().contains("not supported"));
        let header = "{'descr': '<f8', 'fortran_order': False, 'shape': (100000, 100000, 3), }";
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&[1, 0]);
        bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
        bytes.extend_from_slice(header.as_bytes());
        assert!(decode_npy(&bytes)
            .unwrap_err()
            .contains("exceeds the limit"));
    }

    /// Regression (issue 10): a `descr` starting with a multi-byte character panicked in
    /// `split_at(1)`.
    #[test]
    fn npy_descr_starting_with_a_multibyte_character_is_an_error() {
        let header = "{'descr': '\u{e9}f8', 'fortran_order': False, 'shape': (1,), }";
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&[1, 0]);
        bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
        bytes.extend_from_slice(header.as_bytes());
        bytes.extend_from_slice(&1.0f64.to_le_bytes());
        let e = decode_npy(&bytes).unwrap_err();
        assert!(e.contains("not supported"), "{e}");
    }

    #[test]
    fn read_npy_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("depth.npy");
        std::fs::write(&p, b"garbage").unwrap();
        let e = read_npy(&p).unwrap_err().to_string();
        assert!(e.contains("depth.npy"), "{e}");
    }
}
