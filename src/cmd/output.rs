//! Writing colour images and depth maps for `vsi chart`, `vsi scene` and `vsi demo`, always
//! atomically.
//!
//! Colour goes through `vsi_io::image_file` (sRGB PNG through a display map, or linear EXR/NPY
//! by extension); depth
//! goes by extension to a float OpenEXR, PFM or NPY file in metres along the line of sight
//! (infinity allowed), or a 16-bit PNG in millimetres, which `vsi render --depth` reads.

use anyhow::{Context, Result};
use std::path::Path;
use vsi_io::image_file::OutputKind;
use vsi_io::tonemap::DisplayMap;

fn failure(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow::Error::new(crate::exit::Failure(e.to_string()))
}

/// The kind of image `path` names by its extension, or the bad-input error that says which
/// extensions there are.
pub fn image_kind(path: &Path) -> Result<OutputKind> {
    OutputKind::from_path(path)
        .with_context(|| format!("{}: output must end in .png, .exr or .npy", path.display()))
}

/// Writes planar linear RGB (by extension: sRGB PNG mapped by `display`, linear EXR or NPY),
/// recording the picture's `arcmin_per_px` in PNG and EXR files so `vsi render` needs no
/// angular flag.
pub fn write_rgb(
    path: &Path,
    width: usize,
    height: usize,
    channels: &[Vec<f32>; 3],
    arcmin_per_px: f64,
    display: DisplayMap,
) -> Result<()> {
    image_kind(path)?;
    let meta = vsi_io::image_file::ImageMeta {
        arcmin_per_px: Some(arcmin_per_px),
        text: Vec::new(),
        display,
    };
    vsi_io::image_file::write_image_with(
        path,
        width,
        height,
        channels,
        vsi_io::image_file::PngDepth::Eight,
        &meta,
    )
    .map_err(failure)
}

/// Writes interleaved linear RGB.
pub fn write_interleaved(
    path: &Path,
    width: usize,
    height: usize,
    rgb: &[f32],
    arcmin_per_px: f64,
    display: DisplayMap,
) -> Result<()> {
    let channels = [0, 1, 2].map(|c| rgb.iter().skip(c).step_by(3).copied().collect());
    write_rgb(path, width, height, &channels, arcmin_per_px, display)
}

/// Writes one linear gray channel as RGB.
pub fn write_gray(
    path: &Path,
    width: usize,
    height: usize,
    gray: &[f32],
    arcmin_per_px: f64,
    display: DisplayMap,
) -> Result<()> {
    let channels = [gray.to_vec(), gray.to_vec(), gray.to_vec()];
    write_rgb(path, width, height, &channels, arcmin_per_px, display)
}

/// Writes a depth map in metres by extension (`vsi_io::depth_write`: EXR `Z` channel, PFM,
/// NPY, or 16-bit PNG in millimetres), which `vsi render --depth` reads back.
pub fn write_depth(path: &Path, width: usize, height: usize, depth_m: &[f32]) -> Result<()> {
    use vsi_io::depth_write::{write_depth, DepthWriteError};
    match write_depth(path, width, height, depth_m) {
        Ok(()) => Ok(()),
        Err(e @ (DepthWriteError::Write(_) | DepthWriteError::Encode { .. })) => Err(failure(e)),
        Err(e) => Err(e.into()),
    }
}

/// Commits a transaction of outputs (`vsi_io::atomic`): a failed rename is a failed write.
pub fn commit(tx: vsi_io::atomic::Transaction) -> Result<()> {
    tx.commit().map_err(failure)
}

/// `dir/name` with `-suffix` before the extension: `out.png` -> `out-reference.png`.
pub fn sibling(path: &Path, suffix: &str) -> std::path::PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    path.with_file_name(format!("{stem}-{suffix}{ext}"))
}
