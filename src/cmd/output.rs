//! Writing colour images and depth maps for `vsi chart`, `vsi scene` and `vsi demo`, always
//! atomically.
//!
//! Colour goes through `vsi_io::image_file` (sRGB PNG, or linear EXR/NPY by extension); depth
//! goes to a float OpenEXR file in metres along the line of sight (infinity allowed), which
//! `vsi render --depth` reads directly.

use anyhow::Result;
use std::path::Path;

fn failure(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow::Error::new(crate::exit::Failure(e.to_string()))
}

/// Writes planar linear RGB (by extension: sRGB PNG, linear EXR or NPY).
pub fn write_rgb(path: &Path, width: usize, height: usize, channels: &[Vec<f32>; 3]) -> Result<()> {
    vsi_io::image_file::write_image(
        path,
        width,
        height,
        channels,
        vsi_io::image_file::PngDepth::Eight,
        &[],
    )
    .map_err(failure)
}

/// Writes interleaved linear RGB.
pub fn write_interleaved(path: &Path, width: usize, height: usize, rgb: &[f32]) -> Result<()> {
    let channels = [0, 1, 2].map(|c| rgb.iter().skip(c).step_by(3).copied().collect());
    write_rgb(path, width, height, &channels)
}

/// Writes one linear gray channel as RGB.
pub fn write_gray(path: &Path, width: usize, height: usize, gray: &[f32]) -> Result<()> {
    let channels = [gray.to_vec(), gray.to_vec(), gray.to_vec()];
    write_rgb(path, width, height, &channels)
}

/// Writes a depth map in metres as a float OpenEXR file, the depth in each of R, G and B (so
/// any EXR reader, `vsi render --depth` included, takes it; infinity stays infinity).
pub fn write_depth_exr(path: &Path, width: usize, height: usize, depth_m: &[f32]) -> Result<()> {
    let channels = [depth_m.to_vec(), depth_m.to_vec(), depth_m.to_vec()];
    vsi_io::image_file::write_image(
        path,
        width,
        height,
        &channels,
        vsi_io::image_file::PngDepth::Eight,
        &[],
    )
    .map_err(failure)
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
