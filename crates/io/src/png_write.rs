//! PNG encoding, shared by pictures, animated PNG and PNG frame sequences: sRGB samples made
//! through the display map ([`crate::tonemap`]), the encoder every vsi PNG is written with,
//! and the text chunks that record the picture's settings.

use rayon::prelude::*;

use crate::image_file::{ImageMeta, PngDepth, ARCMIN_PER_PX_KEY};
use crate::tonemap::DisplayMap;

/// First code point beyond Latin-1 (ISO 8859-1), the character set of PNG `tEXt` chunks.
const LATIN1_END: u32 = 0x100;

/// PNG compression of every picture vsi writes. The default (zlib level 6) spent about 1 s of
/// one core on a 1080p render, as long as reading and writing everything else together; the
/// `fdeflate` encoder this selects runs many times faster for files a few tens of percent
/// larger, which the user pays for once on disk and never in waiting.
pub(crate) const PNG_COMPRESSION: png::Compression = png::Compression::Fast;

/// The interleaved sRGB samples of a PNG's image data (big-endian at 16 bits), row-major,
/// each value mapped to the display by `display` first. Rows are converted in parallel: the
/// transfer function's `powf` is most of the cost.
pub(crate) fn srgb_samples(
    width: usize,
    channels: &[Vec<f32>; 3],
    depth: PngDepth,
    display: &DisplayMap,
) -> Vec<u8> {
    let curve = display.curve();
    let bytes_per_sample = match depth {
        PngDepth::Eight => 1,
        PngDepth::Sixteen => 2,
    };
    let row_bytes = 3 * width * bytes_per_sample;
    let n = channels[0].len();
    let mut data = vec![0u8; 3 * n * bytes_per_sample];
    data.par_chunks_mut(row_bytes)
        .enumerate()
        .for_each(|(row, out)| {
            let start = row * width;
            let px = out.chunks_exact_mut(3 * bytes_per_sample);
            for (i, px) in (start..start + width).zip(px) {
                for (c, sample) in px.chunks_exact_mut(bytes_per_sample).enumerate() {
                    let e = curve.srgb(channels[c][i]);
                    match depth {
                        PngDepth::Eight => sample[0] = (e * u8::MAX as f32).round() as u8,
                        PngDepth::Sixteen => sample
                            .copy_from_slice(&((e * u16::MAX as f32).round() as u16).to_be_bytes()),
                    }
                }
            }
        });
    data
}

/// A PNG encoder set up as every vsi PNG is: RGB, sRGB chunk, `depth`, fast compression, and
/// the text chunks (keyword, text). The APNG writer adds its animation to it.
pub(crate) fn png_encoder<W: std::io::Write>(
    out: W,
    width: usize,
    height: usize,
    depth: PngDepth,
    text: &[(String, String)],
) -> Result<png::Encoder<'static, W>, String> {
    let mut enc = png::Encoder::new(out, width as u32, height as u32);
    enc.set_compression(PNG_COMPRESSION);
    enc.set_color(png::ColorType::Rgb);
    enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    enc.set_depth(match depth {
        PngDepth::Eight => png::BitDepth::Eight,
        PngDepth::Sixteen => png::BitDepth::Sixteen,
    });
    for (k, v) in text {
        // tEXt holds Latin-1 only; a name, label or path beyond it goes in an
        // international (UTF-8) iTXt chunk, which every PNG reader understands.
        let latin1 = v.chars().all(|c| (c as u32) < LATIN1_END);
        if latin1 {
            enc.add_text_chunk(k.clone(), v.clone())
        } else {
            enc.add_itxt_chunk(k.clone(), v.clone())
        }
        .map_err(|e| e.to_string())?;
    }
    Ok(enc)
}

/// The text chunks a PNG of `meta` holds: its text, the arcmin per pixel under
/// [`ARCMIN_PER_PX_KEY`], and the display map unless it is the default. The fields win over
/// chunks of the same keywords in `text`, so a file never holds two answers.
pub(crate) fn png_text(meta: &ImageMeta) -> Vec<(String, String)> {
    let display = meta.display.png_text();
    let mut text: Vec<(String, String)> = meta
        .text
        .iter()
        .filter(|(k, _)| meta.arcmin_per_px.is_none() || k != ARCMIN_PER_PX_KEY)
        .filter(|(k, _)| !display.iter().any(|(d, _)| d == k))
        .cloned()
        .collect();
    if let Some(a) = meta.arcmin_per_px {
        // `Display` for f64 is the shortest text that parses back to the same value.
        text.push((ARCMIN_PER_PX_KEY.to_string(), a.to_string()));
    }
    text.extend(display);
    text
}

/// Encodes planar linear RGB as an sRGB PNG with the given text chunks (keyword, text), each
/// value mapped to the display by `display` first.
pub fn encode_png(
    width: usize,
    height: usize,
    channels: &[Vec<f32>; 3],
    depth: PngDepth,
    display: &DisplayMap,
    text: &[(String, String)],
) -> Result<Vec<u8>, String> {
    let mut bytes = Vec::new();
    {
        let enc = png_encoder(&mut bytes, width, height, depth, text)?;
        let mut writer = enc.write_header().map_err(|e| e.to_string())?;
        let data = srgb_samples(width, channels, depth, display);
        writer.write_image_data(&data).map_err(|e| e.to_string())?;
        writer.finish().map_err(|e| e.to_string())?;
    }
    Ok(bytes)
}
