//! Depth maps in: OpenEXR, PFM, NPY (floats) and 16-bit greyscale PNG (integers), to diopters.
//!
//! Each stored value `v` is multiplied by the scale, then read in its unit: metres
//! (`D = 1/v`), millimetres (`D = 1000/v`) or diopters (`D = v`). Infinite distance is allowed
//! in float formats (`D = 0`). Holes, which stereo and depth sensors leave, are 0 in integer
//! formats and NaN in float ones: an error that says how many, unless filling is asked for,
//! which gives each hole the depth of a nearest valid pixel. A negative value, or a zero
//! distance in a float format, is an error naming its pixel (row from the top, column from the
//! left). OpenEXR files give their `Z` channel (or `depth`, `Y`, `R`, or their only one); colour
//! PFM files give their first channel.

use std::path::{Path, PathBuf};

use raster::DepthMap;
use rayon::prelude::*;

use crate::image_file::{
    check_size, decode_dynamic, decode_dynamic_bytes, ImageFileError, MAX_PIXELS,
};
use crate::npy::{decode_npy, NpyArray};

/// The unit of stored depth values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum DepthUnit {
    /// Distance in metres.
    Meters,
    /// Distance in millimetres.
    Millimeters,
    /// Dioptric distance, 1/m.
    Diopters,
}

impl std::str::FromStr for DepthUnit {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "m" => Ok(DepthUnit::Meters),
            "mm" => Ok(DepthUnit::Millimeters),
            "diopters" | "D" => Ok(DepthUnit::Diopters),
            _ => Err(format!("depth unit must be m, mm or diopters, got {s:?}")),
        }
    }
}

/// How to read a depth file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthOptions {
    /// Unit of the stored values (after scaling).
    pub unit: DepthUnit,
    /// Factor applied to every stored value first.
    pub scale: f64,
    /// Fill holes from the nearest valid depths instead of refusing them.
    pub fill_holes: bool,
    /// The size the map must have (width, height), checked before its values: a map of
    /// another picture is named as such, not as one full of bad values.
    pub expected_size: Option<(usize, usize)>,
}

impl Default for DepthOptions {
    /// Metres, unscaled, holes refused.
    fn default() -> DepthOptions {
        DepthOptions {
            unit: DepthUnit::Meters,
            scale: 1.0,
            fill_holes: false,
            expected_size: None,
        }
    }
}

/// A depth file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum DepthFileError {
    /// Reading or decoding failed.
    #[error(transparent)]
    File(#[from] ImageFileError),
    /// A value that is not a valid depth.
    #[error("{}: depth at row {row}, column {col} is {value}: {why}", path.display())]
    BadValue {
        /// The file.
        path: PathBuf,
        /// Row from the top.
        row: usize,
        /// Column from the left.
        col: usize,
        /// The stored value.
        value: f64,
        /// Why it is refused.
        why: &'static str,
    },
    /// Holes and no filling asked for.
    #[error("{}: {count} pixels have no depth (0 in integer formats, NaN in float ones), the first at row {row}, column {col}; use --fill-holes to fill them from the nearest valid depths", path.display())]
    Holes {
        /// The file.
        path: PathBuf,
        /// How many.
        count: usize,
        /// Row of the first.
        row: usize,
        /// Column of the first.
        col: usize,
    },
    /// A map of another size than its picture.
    #[error("{}: depth map is {} x {}, the picture is {} x {}", path.display(), got.0, got.1, expected.0, expected.1)]
    WrongSize {
        /// The file.
        path: PathBuf,
        /// Its size (width, height).
        got: (usize, usize),
        /// The picture's.
        expected: (usize, usize),
    },
    /// Every pixel is a hole.
    #[error("{}: no pixel has a depth", path.display())]
    AllHoles {
        /// The file.
        path: PathBuf,
    },
    /// A scale that is not positive and finite.
    #[error("depth scale must be positive and finite, got {0}")]
    BadScale(f64),
}

/// A depth map read from a file.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthRead {
    /// The map in diopters.
    pub depth: DepthMap,
    /// Holes filled (0 unless filling was asked for).
    pub holes_filled: usize,
}

/// Stored values before units: row-major, with whether the format is integer.
struct Raw {
    width: usize,
    height: usize,
    values: Vec<f64>,
    integer: bool,
}

fn format_err(path: &Path, what: impl Into<String>) -> DepthFileError {
    DepthFileError::File(ImageFileError::Format {
        path: path.to_path_buf(),
        what: what.into(),
    })
}

/// How a depth file's bytes are laid out; [`read_depth`] tells it from the extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DepthFormat {
    /// Portable float map (`.pfm`).
    Pfm,
    /// OpenEXR (`.exr`).
    Exr,
    /// NumPy array (`.npy`).
    Npy,
    /// Any other image, its decoder chosen by content (16-bit PNG, float TIFF, ...).
    Image,
}

impl DepthFormat {
    /// The format of a file by its extension, case-insensitive; unknown ones are images.
    pub fn of_path(path: &Path) -> DepthFormat {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        match ext.as_str() {
            "pfm" => DepthFormat::Pfm,
            "exr" => DepthFormat::Exr,
            "npy" => DepthFormat::Npy,
            _ => DepthFormat::Image,
        }
    }
}

fn check_scale(opts: &DepthOptions) -> Result<(), DepthFileError> {
    if opts.scale.is_finite() && opts.scale > 0.0 {
        Ok(())
    } else {
        Err(DepthFileError::BadScale(opts.scale))
    }
}

fn io_err(path: &Path, source: std::io::Error) -> DepthFileError {
    DepthFileError::File(ImageFileError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Reads a depth map and converts it to diopters.
pub fn read_depth(path: &Path, opts: &DepthOptions) -> Result<DepthRead, DepthFileError> {
    check_scale(opts)?;
    // EXR and other images are decoded from the file, so that a large one is not held in
    // memory twice; PFM and NPY are read whole, as their decoders need.
    let read = || std::fs::read(path).map_err(|e| io_err(path, e));
    let raw = match DepthFormat::of_path(path) {
        DepthFormat::Pfm => pfm_raw(path, &read()?)?,
        DepthFormat::Npy => npy_raw(path, &read()?)?,
        DepthFormat::Exr => exr_raw(path, || std::fs::File::open(path))?,
        DepthFormat::Image => image_raw(path, decode_dynamic(path)?)?,
    };
    to_diopters(path, raw, opts)
}

/// [`read_depth`] on a file's bytes already in memory, in `format`; `path` only names the
/// source in errors (it is not read).
pub fn decode_depth(
    bytes: &[u8],
    format: DepthFormat,
    path: &Path,
    opts: &DepthOptions,
) -> Result<DepthRead, DepthFileError> {
    check_scale(opts)?;
    let raw = match format {
        DepthFormat::Pfm => pfm_raw(path, bytes)?,
        DepthFormat::Npy => npy_raw(path, bytes)?,
        DepthFormat::Exr => exr_raw(path, || Ok(std::io::Cursor::new(bytes)))?,
        DepthFormat::Image => image_raw(path, decode_dynamic_bytes(path, bytes)?)?,
    };
    to_diopters(path, raw, opts)
}

/// A depth map from `values` (row-major, `width x height`, in `opts`' unit and scale),
/// checked and converted as a depth file's values are: `integer` values take 0 as a hole,
/// floats NaN. `path` names the values in errors (an array is not a file: its name).
pub fn depth_from_values(
    path: &Path,
    width: usize,
    height: usize,
    values: Vec<f64>,
    integer: bool,
    opts: &DepthOptions,
) -> Result<DepthRead, DepthFileError> {
    check_scale(opts)?;
    if values.len() != width * height {
        return Err(format_err(
            path,
            format!("{} depth values for a {width} x {height} map", values.len()),
        ));
    }
    let raw = Raw {
        width,
        height,
        values,
        integer,
    };
    to_diopters(path, raw, opts)
}

fn to_diopters(path: &Path, raw: Raw, opts: &DepthOptions) -> Result<DepthRead, DepthFileError> {
    if let Some(expected) = opts.expected_size.filter(|&e| e != (raw.width, raw.height)) {
        return Err(DepthFileError::WrongSize {
            path: path.to_path_buf(),
            got: (raw.width, raw.height),
            expected,
        });
    }
    let n = raw.values.len();
    let mut diopters = vec![0.0f32; n];
    let mut valid = vec![false; n];
    // Pieces convert in parallel; the first bad value in row-major order is the one named,
    // as a pixel-by-pixel pass would name it.
    let first_bad = diopters
        .par_chunks_mut(CHUNK_PX)
        .zip(valid.par_chunks_mut(CHUNK_PX))
        .zip(raw.values.par_chunks(CHUNK_PX))
        .enumerate()
        .find_map_first(|(k, ((d, ok), values))| {
            for (j, &v) in values.iter().enumerate() {
                match diopters_of(v, raw.integer, opts) {
                    Ok(Some(x)) => (d[j], ok[j]) = (x, true),
                    Ok(None) => {}
                    Err(why) => return Some((k * CHUNK_PX + j, v, why)),
                }
            }
            None
        });
    if let Some((i, value, why)) = first_bad {
        return Err(DepthFileError::BadValue {
            path: path.to_path_buf(),
            row: i / raw.width,
            col: i % raw.width,
            value,
            why,
        });
    }
    let holes = valid.par_iter().filter(|v| !**v).count();
    if holes > 0 && !opts.fill_holes {
        let first = valid.iter().position(|v| !*v).expect("holes > 0");
        return Err(DepthFileError::Holes {
            path: path.to_path_buf(),
            count: holes,
            row: first / raw.width,
            col: first % raw.width,
        });
    }
    if holes > 0 {
        raster::fill_nearest(raw.width, raw.height, &mut diopters, &valid).ok_or_else(|| {
            DepthFileError::AllHoles {
                path: path.to_path_buf(),
            }
        })?;
    }
    let depth = DepthMap::from_diopters(raw.width, raw.height, diopters)
        .map_err(|e| format_err(path, e.to_string()))?;
    Ok(DepthRead {
        depth,
        holes_filled: holes,
    })
}

/// Pixels in one parallel piece of the conversion to diopters: enough that handing pieces
/// out costs nothing next to converting them.
const CHUNK_PX: usize = 1 << 14;

/// One stored value in diopters: `None` for a hole, or why the value is refused.
fn diopters_of(v: f64, integer: bool, opts: &DepthOptions) -> Result<Option<f32>, &'static str> {
    let hole = if integer { v == 0.0 } else { v.is_nan() };
    if hole {
        return Ok(None);
    }
    if v < 0.0 {
        return Err("depth must not be negative");
    }
    let s = v * opts.scale;
    let d = match opts.unit {
        DepthUnit::Diopters if s.is_infinite() => {
            return Err("infinite diopters is a point at the eye")
        }
        DepthUnit::Diopters => s,
        _ if s == 0.0 => return Err("a distance of 0 is at the eye"),
        DepthUnit::Meters => 1.0 / s,
        DepthUnit::Millimeters => 1000.0 / s,
    };
    if !d.is_finite() || d as f32 == f32::INFINITY {
        return Err("distance too small to represent in diopters");
    }
    Ok(Some(d as f32))
}

fn image_raw(path: &Path, img: image::DynamicImage) -> Result<Raw, DepthFileError> {
    let (width, height) = (img.width() as usize, img.height() as usize);
    let (values, integer) = match &img {
        image::DynamicImage::ImageLuma16(b) => (b.par_iter().map(|&v| v as f64).collect(), true),
        image::DynamicImage::ImageLumaA16(b) => {
            (b.par_chunks_exact(2).map(|px| px[0] as f64).collect(), true)
        }
        image::DynamicImage::ImageRgb32F(_) | image::DynamicImage::ImageRgba32F(_) => (
            img.to_rgb32f().pixels().map(|p| p.0[0] as f64).collect(),
            false,
        ),
        other => {
            return Err(format_err(
                path,
                format!(
                    "a depth image must be 16-bit greyscale (PNG) or float (EXR), got {:?}",
                    other.color()
                ),
            ))
        }
    };
    Ok(Raw {
        width,
        height,
        values,
        integer,
    })
}

/// Channels tried, in order, for the depth of an OpenEXR file (`vsi scene` and `vsi chart`
/// write `Z`); a file with one channel gives that channel.
const EXR_DEPTH_CHANNELS: [&str; 5] = ["Z", "depth", "Y", "R", "distance"];

/// Most bytes of samples an OpenEXR layer may decode to: the largest image with four `f32`
/// channels, the same cap other images are decoded under.
const MAX_EXR_LAYER_BYTES: u64 = MAX_PIXELS * 16;

/// OpenEXR files are read pedantically (see [`exr_raw`]).
const EXR_PEDANTIC: bool = true;

/// The depth channel of an OpenEXR file; `open` gives the file from its start, and is called
/// twice: the headers are checked against the size limits before any pixel is decoded.
fn exr_raw<R: std::io::Read + std::io::Seek>(
    path: &Path,
    open: impl Fn() -> std::io::Result<R>,
) -> Result<Raw, DepthFileError> {
    let exr_err = |e: exr::error::Error| format_err(path, format!("cannot read OpenEXR: {e}"));
    let buffered = || {
        open()
            .map(std::io::BufReader::new)
            .map_err(|e| io_err(path, e))
    };
    // Pedantic: the lax reader passes a chunk of a resolution level the header does not have
    // on to the decoder, which then fails an assertion (a panic) in the exr crate.
    let meta =
        exr::meta::MetaData::read_from_buffered(buffered()?, EXR_PEDANTIC).map_err(exr_err)?;
    for header in meta.headers.iter() {
        let (w, h) = (header.layer_size.width(), header.layer_size.height());
        check_size(path, w as u64, h as u64)?;
        let bytes = (w as u64 * h as u64).checked_mul(header.channels.bytes_per_pixel as u64);
        if bytes.is_none_or(|b| b > MAX_EXR_LAYER_BYTES) {
            return Err(format_err(
                path,
                format!(
                    "OpenEXR layer of {w} x {h} with {} channels is more than the {MAX_EXR_LAYER_BYTES} bytes vsi decodes",
                    header.channels.list.len()
                ),
            ));
        }
    }
    use exr::prelude::traits::*;
    let img = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .pedantic()
        .from_buffered(buffered()?)
        .map_err(exr_err)?;
    let layer = &img.layer_data;
    let (width, height) = (layer.size.width(), layer.size.height());
    check_size(path, width as u64, height as u64)?;
    let list = &layer.channel_data.list;
    let chosen = EXR_DEPTH_CHANNELS
        .iter()
        .find_map(|n| list.iter().find(|c| c.name.to_string() == *n))
        .or(if list.len() == 1 { list.first() } else { None })
        .ok_or_else(|| {
            let names: Vec<String> = list.iter().map(|c| c.name.to_string()).collect();
            format_err(
                path,
                format!("no depth channel (Z, depth, Y or R) among {names:?}"),
            )
        })?;
    Ok(Raw {
        width,
        height,
        values: chosen.sample_data.values_as_f32().map(f64::from).collect(),
        integer: false,
    })
}

fn npy_raw(path: &Path, bytes: &[u8]) -> Result<Raw, DepthFileError> {
    let arr: NpyArray = decode_npy(bytes).map_err(|what| format_err(path, what))?;
    let (height, width) = match arr.shape.as_slice() {
        [h, w] | [h, w, 1] => (*h, *w),
        s => {
            return Err(format_err(
                path,
                format!("depth array has shape {s:?}, expected (H, W)"),
            ))
        }
    };
    check_size(path, width as u64, height as u64)?;
    Ok(Raw {
        width,
        height,
        values: arr.data,
        integer: arr.integer,
    })
}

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

/// Decodes a portable float map: `Pf` (grey) or `PF` (colour), width and height, a scale
/// whose sign gives the byte order (negative: little-endian), one whitespace character, then
/// rows from the bottom up. The size is checked against [`MAX_PIXELS`] before any allocation.
pub fn decode_pfm(bytes: &[u8]) -> Result<Pfm, PfmError> {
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
    pos += 1; // the single whitespace character that ends the header
    let need = pixels * channels * PFM_SAMPLE_BYTES;
    let data = pos
        .checked_add(need)
        .and_then(|end| bytes.get(pos..end))
        .ok_or(PfmError::Truncated {
            have: bytes.len().saturating_sub(pos),
            need,
        })?;
    let little = scale < 0.0;
    let mut values = vec![0.0; pixels];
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

fn pfm_raw(path: &Path, bytes: &[u8]) -> Result<Raw, DepthFileError> {
    let pfm = decode_pfm(bytes).map_err(|e| match e {
        // The same errors, with the file named, as every other image's size gives.
        PfmError::Empty { width, height } | PfmError::TooLarge { width, height } => {
            match check_size(path, width as u64, height as u64) {
                Err(sized) => DepthFileError::File(sized),
                Ok(()) => format_err(path, e.to_string()),
            }
        }
        e => format_err(path, e.to_string()),
    })?;
    Ok(Raw {
        width: pfm.width,
        height: pfm.height,
        values: pfm.values.par_iter().map(|&v| f64::from(v)).collect(),
        integer: false,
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

#[cfg(test)]
mod tests {
    use super::*;

    fn opts(unit: DepthUnit) -> DepthOptions {
        DepthOptions {
            unit,
            scale: 1.0,
            fill_holes: false,
            expected_size: None,
        }
    }

    #[test]
    fn pfm_rows_run_bottom_up_and_metres_become_diopters() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.pfm");
        // Top row 0.5 m and infinity, bottom row 2 m and 4 m.
        let vals = [0.5, f32::INFINITY, 2.0, 4.0];
        std::fs::write(&p, encode_pfm(2, 2, &vals)).unwrap();
        let d = read_depth(&p, &opts(DepthUnit::Meters)).unwrap().depth;
        assert_eq!(d.diopters(), &[2.0, 0.0, 0.5, 0.25]);
    }

    #[test]
    fn pfm_with_a_nan_scale_says_so() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.pfm");
        for scale in ["nan", "inf", "0"] {
            let mut bytes = format!("Pf\n1 1\n{scale}\n").into_bytes();
            bytes.extend_from_slice(&[0; 4]);
            std::fs::write(&p, bytes).unwrap();
            let msg = read_depth(&p, &opts(DepthUnit::Meters))
                .unwrap_err()
                .to_string();
            assert!(msg.contains(&format!("PFM scale \"{scale}\"")), "{msg}");
        }
    }

    #[test]
    fn pfm_header_of_4294967296_squared_does_not_wrap_to_0() {
        // 2^32 x 2^32 = 2^64 wrapped to 0 and passed the pixel limit.
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.pfm");
        std::fs::write(&p, b"Pf\n4294967296 4294967296\n-1\n\0\0\0\0").unwrap();
        let msg = read_depth(&p, &opts(DepthUnit::Meters))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("more than the 67108864 pixels"), "{msg}");
    }

    #[test]
    fn png16_millimetres_with_scale_and_holes() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.png");
        let buf = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(3, 1, vec![500u16, 0, 1000])
            .unwrap();
        buf.save(&p).unwrap();
        let err = read_depth(&p, &opts(DepthUnit::Millimeters)).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("1 pixels") && msg.contains("column 1"),
            "{msg}"
        );
        let o = DepthOptions {
            unit: DepthUnit::Millimeters,
            scale: 2.0,
            fill_holes: true,
            expected_size: None,
        };
        let r = read_depth(&p, &o).unwrap();
        assert_eq!(r.holes_filled, 1);
        assert_eq!(r.depth.diopters()[0], 1.0); // 500 * 2 mm = 1 m
        assert!(r.depth.diopters()[1] == 1.0 || r.depth.diopters()[1] == 0.5);
    }

    #[test]
    fn negative_depth_names_its_pixel() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.npy");
        crate::npy::write_npy_f32(&p, &[2, 2], &[1.0, 1.0, 1.0, -3.0]).unwrap();
        let msg = read_depth(&p, &opts(DepthUnit::Meters))
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("row 1, column 1") && msg.contains("-3"),
            "{msg}"
        );
    }

    #[test]
    fn a_z_channel_exr_is_read_in_metres() {
        use exr::prelude::*;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.exr");
        let z = AnyChannel::new("Z", FlatSamples::F32(vec![2.0, f32::INFINITY, 0.5, 4.0]));
        let layer = Layer::new(
            (2, 2),
            LayerAttributes::named("depth"),
            Encoding::FAST_LOSSLESS,
            AnyChannels::sort(SmallVec::from_vec(vec![z])),
        );
        Image::from_layer(layer).write().to_file(&p).unwrap();
        let d = read_depth(&p, &opts(DepthUnit::Meters)).unwrap().depth;
        assert_eq!(d.diopters(), &[0.5, 0.0, 2.0, 0.25]);
    }

    /// Regression: a 0 in an integer `.npy` depth was "a distance of 0", not a hole.
    #[test]
    fn zero_in_a_uint16_npy_is_a_hole() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.npy");
        let header = "{'descr': '<u2', 'fortran_order': False, 'shape': (1, 3), }";
        let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
        let pad = 64 - (10 + header.len() + 1) % 64;
        let len = (header.len() + pad + 1) as u16;
        bytes.extend(len.to_le_bytes());
        bytes.extend(header.as_bytes());
        bytes.extend(std::iter::repeat_n(b' ', pad));
        bytes.push(b'\n');
        for v in [2000u16, 0, 500] {
            bytes.extend(v.to_le_bytes());
        }
        std::fs::write(&p, bytes).unwrap();
        let msg = read_depth(&p, &opts(DepthUnit::Millimeters))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("1 pixels have no depth"), "{msg}");
        let filled = DepthOptions {
            fill_holes: true,
            ..opts(DepthUnit::Millimeters)
        };
        let d = read_depth(&p, &filled).unwrap();
        assert_eq!(d.holes_filled, 1);
    }

    /// Regression (issue 10): a PFM header of 2^32 x 2^32 pixels overflowed the pixel count
    /// (a panic with overflow checks, a product of 0 that passed the limit without).
    #[test]
    fn pfm_of_2_32_by_2_32_pixels_is_too_large_not_wrapped() {
        let huge = b"Pf\n4294967296 4294967296\n-1.0\n";
        assert!(matches!(decode_pfm(huge), Err(PfmError::TooLarge { .. })));
        let msg = decode_depth(
            huge,
            DepthFormat::Pfm,
            Path::new("d.pfm"),
            &opts(DepthUnit::Meters),
        )
        .unwrap_err()
        .to_string();
        assert!(msg.contains("more than the"), "{msg}");
    }

    /// Regression (issue 10, found by the `depth_exr` fuzz target): a tiled EXR with a chunk
    /// of a resolution level its header does not have panicked in the exr crate's decoder.
    #[test]
    fn exr_chunk_of_a_level_the_header_lacks_is_an_error() {
        let bytes = include_bytes!("../testdata/exr_chunk_of_a_level_the_header_lacks.exr");
        let msg = decode_depth(
            bytes,
            DepthFormat::Exr,
            Path::new("d.exr"),
            &opts(DepthUnit::Meters),
        )
        .unwrap_err()
        .to_string();
        assert!(msg.contains("cannot read OpenEXR"), "{msg}");
    }

    #[test]
    fn decoding_bytes_gives_what_reading_the_file_gives() {
        let dir = tempfile::tempdir().unwrap();
        let vals = [0.5, f32::INFINITY, 2.0, 4.0];
        for name in ["d.pfm", "d.npy", "d.exr", "d.png"] {
            let p = dir.path().join(name);
            crate::depth_write::write_depth(&p, 2, 2, &vals).unwrap_or_else(|_| {
                // A 16-bit PNG cannot hold infinity: write it finite.
                crate::depth_write::write_depth(&p, 2, 2, &[0.5, 8.0, 2.0, 4.0]).unwrap()
            });
            let o = opts(DepthUnit::Meters);
            let from_file = read_depth(&p, &o).unwrap();
            let bytes = std::fs::read(&p).unwrap();
            let from_bytes = decode_depth(&bytes, DepthFormat::of_path(&p), &p, &o).unwrap();
            assert_eq!(from_file, from_bytes, "{name}");
        }
    }

    #[test]
    fn an_8_bit_depth_png_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d8.png");
        image::GrayImage::from_raw(2, 1, vec![1, 2])
            .unwrap()
            .save(&p)
            .unwrap();
        let msg = read_depth(&p, &opts(DepthUnit::Meters))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("16-bit"), "{msg}");
    }
}
