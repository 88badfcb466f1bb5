//! Colour images in and out, as linear light, with the picture's angular size when the file
//! records it.
//!
//! Reading: PNG (8/16-bit), JPEG, TIFF and other integer formats are taken as sRGB-encoded and
//! decoded to linear light; OpenEXR and float TIFF are linear already. `.npy` arrays
//! (`H x W x 3`, or `H x W` for grey) of `float32` or `float64` are linear; arrays of `uint8`
//! or `uint16` hold sRGB code values and are decoded exactly as an 8- or 16-bit PNG of the
//! same codes is (so an array saved from an 8-bit photo means what the photo means, not linear
//! 0..255). Other element types (`int16`, `uint32`, ...) are refused with the file and the type
//! named: their full scale is unknown, so any reading of them would be a guess. An alpha
//! channel is dropped. Images above [`MAX_PIXELS`] are refused before decoding.
//!
//! The angular size ([`DecodedImage::angular`]) is taken, first match wins, from:
//! 1. `vsi:arcmin_per_px` ([`ARCMIN_PER_PX_KEY`]), written by vsi: a PNG `tEXt` chunk (before
//!    the image data) or an EXR header attribute (`double`, `float` or text), giving
//!    [`AngularSize::ArcminPerPx`]. A value that is not a positive number is an error, since
//!    the file claims to know the angle and is wrong;
//! 2. EXIF `FocalLengthIn35mmFilm` (a JPEG `APP1` segment, a PNG `eXIf` chunk, or a TIFF
//!    file's own directories), when it is above zero, giving [`AngularSize::Focal35mm`]
//!    (see [`crate::exif`]). Malformed EXIF is ignored. A bare `FocalLength` is not used: the
//!    sensor size it would need is unknown;
//! 3. otherwise `None`, and the caller must be told the angle. `.npy` arrays carry no
//!    metadata, so they always give `None`.
//!
//! Writing: PNG is sRGB-encoded 8- or 16-bit with `tEXt` chunks (and an sRGB chunk), after
//! [`ImageMeta::display`] has brought linear light into the display's range (clip at 1 by
//! default; [`crate::tonemap`]); EXR (written with the `exr` crate, RGB `f32`) and NPY are
//! linear `f32`, untouched by the display map. The arcmin per pixel in
//! [`ImageMeta`] goes into a PNG `tEXt` chunk as shortest round-trip decimal text, or an EXR
//! `double` attribute, so that reading it back gives the same `f64`; NPY has no room for it.
//! Other text goes to PNG only. Every write goes through a temporary file.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use raster::{srgb_to_linear, AngularSize};
use rayon::prelude::*;

use crate::atomic::{write_bytes_atomic, WriteError};
use crate::image_meta::{check_arcmin, read_angular};
use crate::jpeg_end::jpeg_truncated;
use crate::npy::{encode_npy_f32, npy_header, parse_npy, NpyDtype, NPY_HEADER_PREFIX};
use crate::tonemap::DisplayMap;

pub use crate::png_write::encode_png;
pub(crate) use crate::png_write::{png_encoder, png_text, srgb_samples};

pub use crate::image_meta::ARCMIN_PER_PX_KEY;

/// Largest image accepted, in pixels (a 64-megapixel frame; 4K UHD is 8.3).
pub const MAX_PIXELS: u64 = 8192 * 8192;

/// Decoder allocation cap in bytes: a `MAX_PIXELS` RGBA f32 image.
const MAX_DECODE_BYTES: u64 = MAX_PIXELS * 16;

/// An image that cannot be read or written.
#[derive(Debug, thiserror::Error)]
pub enum ImageFileError {
    /// The file could not be opened.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The file is not an image vsi can read.
    #[error("{}: {what}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// The image has more pixels than [`MAX_PIXELS`].
    #[error("{}: image is {width} x {height}, more than the {MAX_PIXELS} pixels vsi accepts", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Width in pixels.
        width: u64,
        /// Height in pixels.
        height: u64,
    },
    /// A `vsi:arcmin_per_px` value, read or to be written, that is not a positive finite
    /// number.
    #[error("{}: {ARCMIN_PER_PX_KEY} = {value} is not a positive number of arcmin per pixel", path.display())]
    BadArcmin {
        /// The file.
        path: PathBuf,
        /// The value as found (or given).
        value: String,
    },
    /// Writing failed.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// How the file stored its values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Encoding {
    /// sRGB-encoded integers, decoded to linear here.
    Srgb,
    /// Linear floats.
    Linear,
}

/// A decoded colour image: planar linear-light R G B, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodedImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Linear R, G, B planes.
    pub channels: [Vec<f32>; 3],
    /// How the file stored the values.
    pub encoding: Encoding,
    /// The picture's angular size, when the file records it (see the module documentation
    /// for where it comes from).
    pub angular: Option<AngularSize>,
}

/// What is recorded in an image file besides the pixels, and how a PNG shows them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ImageMeta {
    /// The angle one pixel subtends, arcmin, so that a later read knows the picture's size
    /// without being told ([`ARCMIN_PER_PX_KEY`]).
    pub arcmin_per_px: Option<f64>,
    /// PNG `tEXt` chunks (keyword, text); not written to EXR or NPY.
    pub text: Vec<(String, String)>,
    /// How a PNG maps linear light to its 0..1 range before sRGB encoding, recorded in its
    /// text when not the default ([`DisplayMap::png_text`]). EXR and NPY ignore it: they
    /// stay linear.
    pub display: DisplayMap,
}

pub(crate) fn format_err(path: &Path, what: impl Into<String>) -> ImageFileError {
    ImageFileError::Format {
        path: path.to_path_buf(),
        what: what.into(),
    }
}

/// Reads a file whole once `check(prefix, file_len)` passes on its first `prefix_len` bytes:
/// formats whose header gives the size (NPY, PFM) refuse a file that claims gigabytes, or is
/// gigabytes, before they read it.
pub(crate) fn read_after_header(
    path: &Path,
    prefix_len: usize,
    check: impl FnOnce(&[u8], u64) -> Result<(), ImageFileError>,
) -> Result<Vec<u8>, ImageFileError> {
    use std::io::Read;
    let io = |source| ImageFileError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let len = file.metadata().map_err(io)?.len();
    let mut bytes = Vec::new();
    (&mut file)
        .take(prefix_len as u64)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    check(&bytes, len)?;
    // The check bounds the length, so this is what the header asked for and no more.
    bytes.reserve_exact((len as usize).saturating_sub(bytes.len()));
    file.read_to_end(&mut bytes).map_err(io)?;
    Ok(bytes)
}

/// The `.npy` check of [`read_after_header`]: the header, the array's layout (`size_of`
/// gives `(width, height)` or says what is wrong with the shape), the picture's size against
/// [`MAX_PIXELS`], then the file's length.
pub(crate) fn check_npy_header(
    path: &Path,
    prefix: &[u8],
    len: u64,
    size_of: impl Fn(&[usize]) -> Result<(usize, usize), String>,
) -> Result<(), ImageFileError> {
    let header = npy_header(prefix).map_err(|what| format_err(path, what))?;
    let (w, h) = size_of(header.shape()).map_err(|what| format_err(path, what))?;
    check_size(path, w as u64, h as u64)?;
    header
        .check_file_len(len)
        .map_err(|what| format_err(path, what))
}

/// Width and height of an image array: `(H, W)` or `(H, W, 3)`.
fn image_array_size(shape: &[usize]) -> Result<(usize, usize), String> {
    match shape {
        [h, w] | [h, w, 3] => Ok((*w, *h)),
        s => Err(format!(
            "image array has shape {s:?}, expected (H, W, 3) or (H, W)"
        )),
    }
}

fn is_npy(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("npy"))
}

/// Checks the pixel count before any decoding. The product is checked: a header of
/// 4294967296 x 4294967296 would wrap to 0 and pass.
pub(crate) fn check_size(path: &Path, width: u64, height: u64) -> Result<(), ImageFileError> {
    if width == 0 || height == 0 {
        return Err(format_err(
            path,
            format!("image is empty ({width} x {height})"),
        ));
    }
    // Checked: header sizes come from the file, and 2^32 x 2^32 would wrap to 0 and pass.
    if width.checked_mul(height).is_none_or(|n| n > MAX_PIXELS) {
        return Err(ImageFileError::TooLarge {
            path: path.to_path_buf(),
            width,
            height,
        });
    }
    Ok(())
}

/// Opens an image with the decoder chosen from its content, size-checked against
/// [`MAX_PIXELS`] from its header and decoded under an allocation cap, so that a small file
/// claiming a huge picture fails before it is decoded. Every image vsi reads goes through
/// here (pictures, depth maps, scene textures).
pub fn decode_dynamic(path: &Path) -> Result<image::DynamicImage, ImageFileError> {
    decode_with(path, || {
        image::ImageReader::open(path)?.with_guessed_format()
    })
}

/// [`decode_dynamic`] on a file's bytes already in memory; `path` names it in errors.
pub(crate) fn decode_dynamic_bytes(
    path: &Path,
    bytes: &[u8],
) -> Result<image::DynamicImage, ImageFileError> {
    decode_with(path, || {
        image::ImageReader::new(Cursor::new(bytes)).with_guessed_format()
    })
}

/// Decodes what `open` gives, opened twice: once for the size, checked before any pixel is
/// decoded, and once for the pixels (a JPEG once more before them, to refuse a truncated
/// file, which its decoder would fill with grey: see the `jpeg_end` module).
fn decode_with<R: std::io::BufRead + std::io::Seek>(
    path: &Path,
    open: impl Fn() -> std::io::Result<image::ImageReader<R>>,
) -> Result<image::DynamicImage, ImageFileError> {
    let open = || {
        open().map_err(|source| ImageFileError::Io {
            path: path.to_path_buf(),
            source,
        })
    };
    let (w, h) = open()?.into_dimensions().map_err(|e| match e {
        // A header so large that the decoder's own allocation cap refuses it before it says
        // the size (a PNG of 4294967295 x 4294967295): "Memory limit exceeded" alone.
        image::ImageError::Limits(_) => format_err(
            path,
            format!("its header asks for a picture too large to open ({e}); vsi accepts at most {MAX_PIXELS} pixels"),
        ),
        e => format_err(path, e.to_string()),
    })?;
    check_size(path, w as u64, h as u64)?;
    let mut reader = open()?;
    if reader.format() == Some(image::ImageFormat::Jpeg) {
        let mut bytes = Vec::new();
        open()?
            .into_inner()
            .read_to_end(&mut bytes)
            .map_err(|source| ImageFileError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        if let Some(where_) = jpeg_truncated(&bytes) {
            return Err(format_err(
                path,
                format!("the JPEG {where_} before its end-of-image marker: the file is truncated"),
            ));
        }
    }
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(MAX_DECODE_BYTES);
    reader.limits(limits);
    let decode_err = |e: image::ImageError| format_err(path, e.to_string());
    // A phone stores its photo as the sensor saw it and says in EXIF how to turn it upright;
    // the picture (and a depth map beside it) is the upright one.
    let mut decoder = reader.into_decoder().map_err(decode_err)?;
    let orientation = image::ImageDecoder::orientation(&mut decoder)
        .unwrap_or(image::metadata::Orientation::NoTransforms);
    let mut img = image::DynamicImage::from_decoder(decoder).map_err(decode_err)?;
    img.apply_orientation(orientation);
    Ok(img)
}

/// Reads a colour image as linear light (see the module documentation for the formats).
pub fn read_image(path: &Path) -> Result<DecodedImage, ImageFileError> {
    if is_npy(path) {
        return read_npy_image(path);
    }
    let img = decode_dynamic(path)?;
    let (width, height) = (img.width() as usize, img.height() as usize);
    let n = width * height;
    let (channels, encoding) = planes_of(&img, n);
    if encoding == Encoding::Linear {
        // Integer codes decode through a table of finite, non-negative values; only floats
        // can hold a value that is not a colour.
        let bad = (0..n)
            .into_par_iter()
            .find_first(|&i| channels.iter().any(|ch| !is_colour(ch[i] as f64)));
        if let Some(i) = bad {
            let v = channels
                .iter()
                .map(|ch| ch[i])
                .find(|v| !is_colour(*v as f64));
            return Err(bad_colour(path, i, width, v.expect("a bad channel")));
        }
    }
    Ok(DecodedImage {
        width,
        height,
        channels,
        encoding,
        angular: read_angular(path)?,
    })
}

/// The shape and storage order of an image array: `(height, width)` grey or
/// `(height, width, 3)` colour, C order (last index fastest) or Fortran order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ArrayLayout {
    /// Rows.
    pub height: usize,
    /// Columns.
    pub width: usize,
    /// 1 (grey, given to all three channels) or 3.
    pub channels: usize,
    /// First index fastest.
    pub fortran: bool,
}

/// The linear R, G, B planes of an image array whose element `i` (in storage order) is
/// `get(i)`, read as a `.npy` image is: integer arrays (`code_max` the largest code, 255 or
/// 65535) are sRGB code values decoded by the tables PNG uses, float arrays linear light,
/// each value checked to be finite and not negative. `path` names the array in errors.
pub fn planes_of_array(
    path: &Path,
    layout: ArrayLayout,
    code_max: Option<u32>,
    get: impl Fn(usize) -> f64 + Sync,
) -> Result<([Vec<f32>; 3], Encoding), ImageFileError> {
    let ArrayLayout {
        height,
        width,
        channels: nc,
        fortran,
    } = layout;
    if nc != 1 && nc != 3 {
        return Err(format_err(
            path,
            format!("image array has {nc} channels, expected 3 (or a grey (H, W) array)"),
        ));
    }
    check_size(path, width as u64, height as u64)?;
    let n = width * height;
    // Where channel `c` of pixel `p` is stored; a grey array gives its one value to all three.
    let at = |p: usize, c: usize| {
        let c = c.min(nc - 1);
        if fortran {
            // First index fastest: row, then column, then channel.
            p / width + (p % width) * height + c * n
        } else {
            p * nc + c
        }
    };
    // Integer arrays are sRGB code values, decoded by the tables PNG uses so that the same
    // codes give the same light; the dtype bounds the codes, so the look-up cannot miss.
    let (lut, encoding) = match code_max {
        Some(max) => (Some(srgb_decode_table(max)), Encoding::Srgb),
        None => (None, Encoding::Linear),
    };
    if lut.is_none() {
        // Checked on the stored value: a float64 beyond f32's range is refused, not made
        // infinite.
        let bad = (0..n)
            .into_par_iter()
            .find_first(|&p| (0..3).any(|c| !is_colour(get(at(p, c)))));
        if let Some(p) = bad {
            let v = (0..3).map(|c| get(at(p, c))).find(|v| !is_colour(*v));
            return Err(bad_colour(path, p, width, v.expect("a bad channel")));
        }
    }
    let channels: [Vec<f32>; 3] = std::array::from_fn(|c| {
        let mut plane = Vec::with_capacity(n);
        (0..n)
            .into_par_iter()
            .map(|p| {
                let v = get(at(p, c));
                match &lut {
                    Some(lut) => lut[v as usize],
                    None => v as f32,
                }
            })
            .collect_into_vec(&mut plane);
        plane
    });
    Ok((channels, encoding))
}

/// Whether a linear value is a colour: finite and not negative.
fn is_colour(v: f64) -> bool {
    v.is_finite() && v >= 0.0
}

fn bad_colour(path: &Path, i: usize, width: usize, v: impl std::fmt::Display) -> ImageFileError {
    format_err(
        path,
        format!(
            "pixel at row {}, column {} has value {v}: colours must be finite and not negative",
            i / width,
            i % width
        ),
    )
}

/// The linear R, G, B planes of `img` (`n` pixels), and how its file stored them. The common
/// layouts are read from the decoder's buffer as they are, which saves a converted copy of
/// the whole picture; other ones go through the `image` crate's conversion.
fn planes_of(img: &image::DynamicImage, n: usize) -> ([Vec<f32>; 3], Encoding) {
    use image::DynamicImage as D;
    let lut8 = || srgb_decode_table(u8::MAX as u32);
    let lut16 = || srgb_decode_table(u16::MAX as u32);
    let srgb = Encoding::Srgb;
    match img {
        D::ImageRgb8(b) => (deinterleave(b, 3, false, n, code8(&lut8())), srgb),
        D::ImageRgba8(b) => (deinterleave(b, 4, false, n, code8(&lut8())), srgb),
        D::ImageLuma8(b) => (deinterleave(b, 1, true, n, code8(&lut8())), srgb),
        D::ImageLumaA8(b) => (deinterleave(b, 2, true, n, code8(&lut8())), srgb),
        D::ImageRgb16(b) => (deinterleave(b, 3, false, n, code16(&lut16())), srgb),
        D::ImageRgba16(b) => (deinterleave(b, 4, false, n, code16(&lut16())), srgb),
        D::ImageLuma16(b) => (deinterleave(b, 1, true, n, code16(&lut16())), srgb),
        D::ImageLumaA16(b) => (deinterleave(b, 2, true, n, code16(&lut16())), srgb),
        D::ImageRgb32F(b) => (deinterleave(b, 3, false, n, |v| v), Encoding::Linear),
        D::ImageRgba32F(b) => (deinterleave(b, 4, false, n, |v| v), Encoding::Linear),
        // Layouts the image crate may add: its own conversion, as before.
        other => {
            let b = other.to_rgb16();
            (deinterleave(&b, 3, false, n, code16(&lut16())), srgb)
        }
    }
}

fn code8(lut: &[f32]) -> impl Fn(u8) -> f32 + Sync + '_ {
    move |v| lut[v as usize]
}

fn code16(lut: &[f32]) -> impl Fn(u16) -> f32 + Sync + '_ {
    move |v| lut[v as usize]
}

/// Three planes from `n` pixels of `stride` interleaved samples: R, G, B from the first three,
/// or the first (grey) for all three; an alpha sample is dropped.
fn deinterleave<T: Copy + Sync>(
    samples: &[T],
    stride: usize,
    grey: bool,
    n: usize,
    f: impl Fn(T) -> f32 + Sync,
) -> [Vec<f32>; 3] {
    std::array::from_fn(|c| {
        let offset = if grey { 0 } else { c };
        let mut plane = Vec::with_capacity(n);
        samples[..n * stride]
            .par_chunks_exact(stride)
            .map(|px| f(px[offset]))
            .collect_into_vec(&mut plane);
        plane
    })
}

/// Linear light for every sRGB code value `0 ..= max_code`, so that decoding an integer image
/// is one table look-up per sample.
pub(crate) fn srgb_decode_table(max_code: u32) -> Vec<f32> {
    (0..=max_code)
        .map(|v| srgb_to_linear(v as f32 / max_code as f32))
        .collect()
}

fn read_npy_image(path: &Path) -> Result<DecodedImage, ImageFileError> {
    let bytes = read_after_header(path, NPY_HEADER_PREFIX, |prefix, len| {
        check_npy_header(path, prefix, len, image_array_size)
    })?;
    let arr = parse_npy(&bytes).map_err(|what| format_err(path, what))?;
    let (width, height) = image_array_size(&arr.shape).map_err(|what| format_err(path, what))?;
    let nc = if arr.shape.len() == 3 { 3 } else { 1 };
    let layout = ArrayLayout {
        height,
        width,
        channels: nc,
        fortran: arr.fortran,
    };
    let code_max = match arr.dtype {
        NpyDtype::U1 => Some(u8::MAX as u32),
        NpyDtype::U2 => Some(u16::MAX as u32),
        NpyDtype::F4 | NpyDtype::F8 => None,
    };
    let (channels, encoding) = planes_of_array(path, layout, code_max, |i| arr.get(i))?;
    Ok(DecodedImage {
        width,
        height,
        channels,
        encoding,
        angular: None,
    })
}

/// PNG sample depth.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PngDepth {
    /// 8 bits per channel.
    Eight,
    /// 16 bits per channel.
    Sixteen,
}

/// Output file kinds, from the extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputKind {
    /// sRGB PNG.
    Png,
    /// Linear OpenEXR.
    Exr,
    /// Linear NumPy array.
    Npy,
}

impl OutputKind {
    /// The kind for a path's extension (`.png`, `.exr`, `.npy`), or `None`.
    pub fn from_path(path: &Path) -> Option<OutputKind> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "png" => Some(OutputKind::Png),
            "exr" => Some(OutputKind::Exr),
            "npy" => Some(OutputKind::Npy),
            _ => None,
        }
    }
}

/// Writes planar linear RGB to `path` as PNG (sRGB, `depth`, text chunks), EXR or NPY (linear
/// f32), chosen by the extension. The same as [`write_image_with`] with no angular size and
/// the default display map (clip at 1).
pub fn write_image(
    path: &Path,
    width: usize,
    height: usize,
    channels: &[Vec<f32>; 3],
    depth: PngDepth,
    text: &[(String, String)],
) -> Result<(), ImageFileError> {
    let meta = ImageMeta {
        arcmin_per_px: None,
        text: text.to_vec(),
        display: DisplayMap::default(),
    };
    write_image_with(path, width, height, channels, depth, &meta)
}

/// Writes planar linear RGB to `path` as PNG, EXR or NPY (by the extension), recording what
/// `meta` holds where the format has room for it (see the module documentation).
pub fn write_image_with(
    path: &Path,
    width: usize,
    height: usize,
    channels: &[Vec<f32>; 3],
    depth: PngDepth,
    meta: &ImageMeta,
) -> Result<(), ImageFileError> {
    let bytes = encode_image(path, width, height, channels, depth, meta)?;
    write_bytes_atomic(path, &bytes)?;
    Ok(())
}

/// The bytes [`write_image_with`] writes to `path` (whose extension chooses the format), for a
/// caller that wants the encoding done, and timed, before it writes anything.
pub fn encode_image(
    path: &Path,
    width: usize,
    height: usize,
    channels: &[Vec<f32>; 3],
    depth: PngDepth,
    meta: &ImageMeta,
) -> Result<Vec<u8>, ImageFileError> {
    let kind = OutputKind::from_path(path)
        .ok_or_else(|| format_err(path, "output must end in .png, .exr or .npy"))?;
    if let Some(a) = meta.arcmin_per_px {
        // Refused before writing, so that a value no reader would accept never reaches a file.
        check_arcmin(path, a)?;
    }
    Ok(match kind {
        OutputKind::Png => encode_png(
            width,
            height,
            channels,
            depth,
            &meta.display,
            &png_text(meta),
        )
        .map_err(|e| format_err(path, e))?,
        OutputKind::Npy => {
            let mut interleaved = vec![0.0f32; 3 * width * height];
            interleaved
                .par_chunks_mut(3)
                .enumerate()
                .for_each(|(i, px)| px.copy_from_slice(&[0, 1, 2].map(|c| channels[c][i])));
            encode_npy_f32(&[height, width, 3], &interleaved)
        }
        OutputKind::Exr => encode_exr(width, height, channels, meta.arcmin_per_px)
            .map_err(|e| format_err(path, e.to_string()))?,
    })
}

/// Encodes planar linear RGB as a 32-bit float OpenEXR file, with the arcmin per pixel as a
/// `double` header attribute. Written with the `exr` crate because the `image` crate's
/// encoder has no way to add attributes; the compression is the one `image` uses.
fn encode_exr(
    width: usize,
    height: usize,
    channels: &[Vec<f32>; 3],
    arcmin_per_px: Option<f64>,
) -> Result<Vec<u8>, exr::error::Error> {
    use exr::prelude as x;
    use exr::prelude::WritableImage;
    let mut attributes = x::LayerAttributes::default();
    if let Some(a) = arcmin_per_px {
        attributes
            .other
            .insert(x::Text::from(ARCMIN_PER_PX_KEY), x::AttributeValue::F64(a));
    }
    let pixels = x::SpecificChannels::rgb(|p: x::Vec2<usize>| {
        let i = p.y() * width + p.x();
        (channels[0][i], channels[1][i], channels[2][i])
    });
    let layer = x::Layer::new((width, height), attributes, x::Encoding::default(), pixels);
    let mut out = Cursor::new(Vec::new());
    x::Image::from_layer(layer).write().to_buffered(&mut out)?;
    Ok(out.into_inner())
}

#[cfg(test)]
#[path = "image_file_tests.rs"]
mod tests;
