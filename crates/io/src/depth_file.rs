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
    check_npy_header, check_size, decode_dynamic, decode_dynamic_bytes,
    format_err as image_format_err, read_after_header, ImageFileError, MAX_PIXELS,
};
use crate::npy::{decode_npy, NpyArray, NPY_HEADER_PREFIX};
use crate::pfm::{check_pfm_prefix, PFM_HEADER_PREFIX};
pub use crate::pfm::{decode_pfm, encode_pfm, Pfm, PfmError};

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
    // Both are read whole only once their header's size has passed the checks.
    let raw = match DepthFormat::of_path(path) {
        DepthFormat::Pfm => {
            let bytes = read_after_header(path, PFM_HEADER_PREFIX, |prefix, len| {
                check_pfm_prefix(prefix, len).map_err(|e| pfm_err(path, e))
            })?;
            pfm_raw(path, &bytes)?
        }
        DepthFormat::Npy => {
            let bytes = read_after_header(path, NPY_HEADER_PREFIX, |prefix, len| {
                check_npy_header(path, prefix, len, depth_array_size)
            })?;
            npy_raw(path, &bytes)?
        }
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

/// Width and height of a depth array: `(H, W)` or `(H, W, 1)`.
fn depth_array_size(shape: &[usize]) -> Result<(usize, usize), String> {
    match shape {
        [h, w] | [h, w, 1] => Ok((*w, *h)),
        s => Err(format!("depth array has shape {s:?}, expected (H, W)")),
    }
}

/// A PFM error with the file named; a size refused is worded as every other image's is.
fn pfm_err(path: &Path, e: PfmError) -> ImageFileError {
    match e {
        PfmError::Empty { width, height } | PfmError::TooLarge { width, height } => {
            match check_size(path, width as u64, height as u64) {
                Err(sized) => sized,
                Ok(()) => image_format_err(path, e.to_string()),
            }
        }
        e => image_format_err(path, e.to_string()),
    }
}

fn npy_raw(path: &Path, bytes: &[u8]) -> Result<Raw, DepthFileError> {
    let arr: NpyArray = decode_npy(bytes).map_err(|what| format_err(path, what))?;
    let (width, height) = depth_array_size(&arr.shape).map_err(|what| format_err(path, what))?;
    check_size(path, width as u64, height as u64)?;
    Ok(Raw {
        width,
        height,
        values: arr.data,
        integer: arr.integer,
    })
}

fn pfm_raw(path: &Path, bytes: &[u8]) -> Result<Raw, DepthFileError> {
    let pfm = decode_pfm(bytes).map_err(|e| pfm_err(path, e))?;
    Ok(Raw {
        width: pfm.width,
        height: pfm.height,
        values: pfm.values.par_iter().map(|&v| f64::from(v)).collect(),
        integer: false,
    })
}

#[cfg(test)]
#[path = "depth_file_tests.rs"]
mod tests;
