//! Portable float maps (PFM): the grey or colour float image format of many depth and
//! stereo tools. Decoding checks the header's size before it allocates anything.

use crate::image_file::MAX_PIXELS;

/// PFM magic for one channel (grey).
const PFM_GREY: &str = "Pf";
/// PFM magic for three channels (colour).
const PFM_COLOUR: &str = "PF";
/// Bytes in one PFM sample (`f32`).
const PFM_SAMPLE_BYTES: usize = 4;

/// A decoded portable float map: its first channel, rows from the top.
#[derive(Debug, Clone, PartialEq)]
pub struct Pfm {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Channels stored: 1 (`Pf`) or 3 (`PF`).
    pub channels: usize,
    /// The first channel, row-major from the top row.
    pub values: Vec<f32>,
}

/// Bytes that are not a PFM file vsi can use.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PfmError {
    /// The file does not start with `Pf` or `PF`.
    #[error("not a PFM file (expected {PFM_GREY} or {PFM_COLOUR})")]
    NotPfm,
    /// The header stops before a field.
    #[error("PFM header ends before {0}")]
    HeaderEnds(&'static str),
    /// A header field that is not a number.
    #[error("PFM {what} {text:?} is not a number")]
    NotANumber {
        /// `width`, `height` or `scale`.
        what: &'static str,
        /// The field as found.
        text: String,
    },
    /// A scale that gives no byte order: NaN, infinite or zero (only its sign is used).
    #[error("PFM scale {0:?} must be a finite non-zero number (its sign gives the byte order)")]
    BadScale(String),
    /// A width or height of 0.
    #[error("image is empty ({width} x {height})")]
    Empty {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
    },
    /// More pixels than [`MAX_PIXELS`].
    #[error("image is {width} x {height}, more than the {MAX_PIXELS} pixels vsi accepts")]
    TooLarge {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
    },
    /// Fewer data bytes than the header asks for.
    #[error("PFM data is {have} bytes, needs {need}")]
    Truncated {
        /// Bytes after the header.
        have: usize,
        /// Bytes the header's size needs.
        need: usize,
    },
}

/// Bytes of a file that hold any real PFM header: a magic, two sizes and a scale take a few
/// dozen; a header longer than this is refused as ending too soon.
pub const PFM_HEADER_PREFIX: usize = 4096;

/// A checked PFM header.
struct Header {
    width: usize,
    height: usize,
    channels: usize,
    little: bool,
    /// Where the samples start.
    data_start: usize,
    /// Bytes of samples the size needs.
    data_len: usize,
}

/// Parses and checks the header at the start of `bytes` (the samples need not follow).
fn parse_header(bytes: &[u8]) -> Result<Header, PfmError> {
    let mut pos = 0;
    let token = |pos: &mut usize| -> Option<String> {
        while *pos < bytes.len() && bytes[*pos].is_ascii_whitespace() {
            *pos += 1;
        }
        let start = *pos;
        while *pos < bytes.len() && !bytes[*pos].is_ascii_whitespace() {
            *pos += 1;
        }
        (start < *pos).then(|| String::from_utf8_lossy(&bytes[start..*pos]).into_owned())
    };
    let channels = match token(&mut pos).as_deref() {
        Some(PFM_GREY) => 1,
        Some(PFM_COLOUR) => 3,
        _ => return Err(PfmError::NotPfm),
    };
    let mut field = |what| token(&mut pos).ok_or(PfmError::HeaderEnds(what));
    let (ws, hs, ss) = (field("width")?, field("height")?, field("scale")?);
    let number_err = |what, text: &str| PfmError::NotANumber {
        what,
        text: text.to_string(),
    };
    let width: usize = ws.parse().map_err(|_| number_err("width", &ws))?;
    let height: usize = hs.parse().map_err(|_| number_err("height", &hs))?;
    let scale: f64 = ss.parse().map_err(|_| number_err("scale", &ss))?;
    // "nan" and "inf" parse as floats, and a zero has no sign.
    if !(scale.is_finite() && scale != 0.0) {
        return Err(PfmError::BadScale(ss));
    }
    if width == 0 || height == 0 {
        return Err(PfmError::Empty { width, height });
    }
    // Checked: the header may claim any size, and the product must not wrap.
    let pixels = width
        .checked_mul(height)
        .filter(|&n| n as u64 <= MAX_PIXELS)
        .ok_or(PfmError::TooLarge { width, height })?;
    Ok(Header {
        width,
        height,
        channels,
        little: scale < 0.0,
        // After the single whitespace character that ends the header.
        data_start: pos + 1,
        data_len: pixels * channels * PFM_SAMPLE_BYTES,
    })
}

/// Checks the header at the start of a PFM file of `file_len` bytes (`prefix`: at least
/// [`PFM_HEADER_PREFIX`] of its bytes, or all of them), and that the file holds the samples
/// the header asks for, so that a reader can refuse it before reading it.
pub fn check_pfm_prefix(prefix: &[u8], file_len: u64) -> Result<(), PfmError> {
    let h = parse_header(prefix)?;
    let have = file_len.saturating_sub(h.data_start as u64);
    if have < h.data_len as u64 {
        return Err(PfmError::Truncated {
            have: have as usize,
            need: h.data_len,
        });
    }
    Ok(())
}

/// Decodes a portable float map: `Pf` (grey) or `PF` (colour), width and height, a scale
/// whose sign gives the byte order (negative: little-endian), one whitespace character, then
/// rows from the bottom up. The size is checked against [`MAX_PIXELS`] before any allocation.
pub fn decode_pfm(bytes: &[u8]) -> Result<Pfm, PfmError> {
    let Header {
        width,
        height,
        channels,
        little,
        data_start,
        data_len,
    } = parse_header(bytes)?;
    let data = data_start
        .checked_add(data_len)
        .and_then(|end| bytes.get(data_start..end))
        .ok_or(PfmError::Truncated {
            have: bytes.len().saturating_sub(data_start),
            need: data_len,
        })?;
    let mut values = vec![0.0; width * height];
    for (i, chunk) in data.chunks_exact(PFM_SAMPLE_BYTES * channels).enumerate() {
        let b = [chunk[0], chunk[1], chunk[2], chunk[3]];
        let v = if little {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        };
        let (row_from_bottom, col) = (i / width, i % width);
        values[(height - 1 - row_from_bottom) * width + col] = v;
    }
    Ok(Pfm {
        width,
        height,
        channels,
        values,
    })
}

/// Encodes a grey PFM (little-endian, rows bottom up): for tests and for scripts.
pub fn encode_pfm(width: usize, height: usize, values: &[f32]) -> Vec<u8> {
    let mut out = format!("Pf\n{width} {height}\n-1.0\n").into_bytes();
    for row in (0..height).rev() {
        for v in &values[row * width..][..width] {
            out.extend(v.to_le_bytes());
        }
    }
    out
}
