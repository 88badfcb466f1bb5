//! Writing colour images and depth maps for `vsi chart` and `vsi scene`, always atomically.
//!
//! PNG holds 8-bit sRGB-encoded colour from linear-light floats; depth goes to OpenEXR as one
//! 32-bit float channel `Z` in metres along the line of sight (infinity allowed).

use anyhow::{Context, Result};
use image::ImageEncoder as _;
use std::path::Path;

/// Linear light (0..1) to an 8-bit sRGB code value (IEC 61966-2-1).
pub fn srgb_u8(linear: f32) -> u8 {
    let v = linear.clamp(0.0, 1.0);
    let e = if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (e * 255.0 + 0.5) as u8
}

/// Writes `channels`-interleaved linear-light floats (1 = gray, 3 = RGB) as an sRGB PNG.
pub fn write_png(
    path: &Path,
    width: usize,
    height: usize,
    channels: usize,
    linear: &[f32],
) -> Result<()> {
    let bytes: Vec<u8> = linear.iter().map(|v| srgb_u8(*v)).collect();
    let color = match channels {
        1 => image::ExtendedColorType::L8,
        3 => image::ExtendedColorType::Rgb8,
        n => anyhow::bail!("cannot write {n}-channel PNG"),
    };
    vsi_io::write_atomic(path, |w| {
        image::codecs::png::PngEncoder::new(w)
            .write_image(&bytes, width as u32, height as u32, color)
            .map_err(std::io::Error::other)
    })
    .with_context(|| format!("writing {}", path.display()))
    .map_err(|e| anyhow::Error::new(crate::exit::Failure(format!("{e:#}"))))
}

/// Writes a depth map in metres as a one-channel (`Z`) float OpenEXR file.
pub fn write_depth_exr(path: &Path, width: usize, height: usize, depth_m: &[f32]) -> Result<()> {
    use exr::prelude::*;
    let channel = AnyChannel::new("Z", FlatSamples::F32(depth_m.to_vec()));
    let layer = Layer::new(
        (width, height),
        LayerAttributes::named("depth"),
        Encoding::FAST_LOSSLESS,
        AnyChannels::sort(SmallVec::from_vec(vec![channel])),
    );
    let image = Image::from_layer(layer);
    vsi_io::write_atomic(path, |w| {
        image.write().to_buffered(w).map_err(std::io::Error::other)
    })
    .with_context(|| format!("writing {}", path.display()))
    .map_err(|e| anyhow::Error::new(crate::exit::Failure(format!("{e:#}"))))
}
