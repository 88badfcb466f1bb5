//! Texture tables of a scene file (`texture = { type = ... }`) and the images they read.

use super::{Resolver, SceneError};
use crate::geometry::View;
use crate::texture::{Beyond, Rgb, RgbRaster, Texture};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Chart texels per output pixel along each axis, at the object's distance: enough that the
/// bilinear lookup adds no visible blur.
const CHART_TEXELS_PER_PX: f64 = 2.0;
const DEFAULT_NOISE_OCTAVES: u32 = 3;

#[derive(Debug, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub(super) enum RawTexture {
    Checker {
        size_m: f64,
        colors: Option<[[f64; 3]; 2]>,
    },
    Noise {
        scale_m: f64,
        seed: Option<u64>,
        octaves: Option<u32>,
        colors: Option<[[f64; 3]; 2]>,
    },
    Chart {
        kind: Option<String>,
        lines: Option<String>,
        seed: Option<u64>,
        distance_m: Option<f64>,
        labels: Option<bool>,
        ink: Option<[f64; 3]>,
        paper: Option<[f64; 3]>,
    },
    Image {
        path: String,
    },
}

impl Resolver<'_> {
    /// A texture and, for charts, its natural size in metres.
    pub(super) fn texture(
        &self,
        at: &dyn Fn(&str) -> String,
        t: RawTexture,
        size: Option<[f64; 2]>,
        z_m: f64,
        view: &View,
    ) -> Result<(Texture, Option<[f64; 2]>), SceneError> {
        let two = |f: &str, c: Option<[[f64; 3]; 2]>| -> Result<[Rgb; 2], SceneError> {
            let c = c.unwrap_or([[1.0; 3], [0.0; 3]]);
            Ok([self.color(&at(f), c[0])?, self.color(&at(f), c[1])?])
        };
        Ok(match t {
            RawTexture::Checker { size_m, colors } => (
                Texture::Checker {
                    size_m: self.positive(&at("texture.size_m"), size_m, "metres")?,
                    colors: two("texture.colors", colors)?,
                },
                None,
            ),
            RawTexture::Noise {
                scale_m,
                seed,
                octaves,
                colors,
            } => (
                Texture::Noise {
                    scale_m: self.positive(&at("texture.scale_m"), scale_m, "metres")?,
                    seed: seed.unwrap_or(0),
                    octaves: octaves.unwrap_or(DEFAULT_NOISE_OCTAVES).clamp(1, 12),
                    colors: two("texture.colors", colors)?,
                },
                None,
            ),
            RawTexture::Chart {
                kind,
                lines,
                seed,
                distance_m,
                labels,
                ink,
                paper,
            } => {
                let kind: chart::ChartKind =
                    kind.as_deref().unwrap_or("etdrs").parse().map_err(
                        |e: chart::ChartError| self.err(&at("texture.kind"), e.to_string()),
                    )?;
                let design_m = match distance_m {
                    Some(d) => self.positive(&at("texture.distance_m"), d, "metres")?,
                    None => z_m,
                };
                let lines = match lines {
                    Some(l) => Some(
                        chart::layout::parse_lines(&l)
                            .map_err(|e| self.err(&at("texture.lines"), e.to_string()))?,
                    ),
                    None => None,
                };
                // Texels a fraction of an output pixel at the object's distance.
                let texel_m = view.tan_per_px() * z_m / CHART_TEXELS_PER_PX;
                let arcmin_per_texel =
                    (texel_m / design_m).atan() * crate::geometry::ARCMIN_PER_RAD;
                let width_px = size.map(|s| (s[0] / texel_m).floor() as usize);
                let spec = chart::ChartSpec {
                    kind,
                    arcmin_per_px: arcmin_per_texel,
                    distance_m: design_m,
                    lines,
                    seed: seed.unwrap_or(0),
                    labels: labels.unwrap_or(true),
                    width_px,
                };
                let drawn =
                    chart::draw(&spec).map_err(|e| self.err(&at("texture"), e.to_string()))?;
                let ink = self.color(&at("texture.ink"), ink.unwrap_or([0.0; 3]))?;
                let paper = self.color(&at("texture.paper"), paper.unwrap_or([1.0; 3]))?;
                let mut data = Vec::with_capacity(drawn.luminance().len() * 3);
                for l in drawn.luminance() {
                    for k in 0..3 {
                        data.push(ink[k] + (paper[k] - ink[k]) * l);
                    }
                }
                let (cw, ch) = (
                    drawn.width() as f64 * texel_m,
                    drawn.height() as f64 * texel_m,
                );
                let extent = size.unwrap_or([cw, ch]);
                let raster = RgbRaster {
                    width: drawn.width(),
                    height: drawn.height(),
                    data,
                };
                (
                    Texture::Raster {
                        raster: Arc::new(raster),
                        origin_m: [0.5 * (extent[0] - cw), 0.5 * (extent[1] - ch)],
                        texel_m: [texel_m; 2],
                        beyond: Beyond::Color(paper),
                    },
                    Some([cw, ch]),
                )
            }
            RawTexture::Image { path } => {
                let full: PathBuf = self.base.join(&path);
                let raster = load_image(&full)
                    .map_err(|e| self.err(&at("texture.path"), format!("{path:?}: {e}")))?;
                let Some(s) = size else {
                    return Err(self.err(
                        &at("size_m"),
                        "missing: an image texture needs [width, height] in metres".into(),
                    ));
                };
                let texel = [s[0] / raster.width as f64, s[1] / raster.height as f64];
                (
                    Texture::Raster {
                        raster: Arc::new(raster),
                        origin_m: [0.0, 0.0],
                        texel_m: texel,
                        beyond: Beyond::Repeat,
                    },
                    None,
                )
            }
        })
    }
}

/// sRGB code value (0..1) to linear light (IEC 61966-2-1).
fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.040_45 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// An image file as linear RGB: 8- and 16-bit files are taken as sRGB-encoded, float files
/// (EXR) as linear already. Decoded with the limits of every image vsi reads
/// ([`vsi_io::image_file::MAX_PIXELS`] from the header, a capped allocation), so a small file
/// claiming a 20000 x 20000 texture fails before it is decoded.
fn load_image(path: &Path) -> Result<RgbRaster, String> {
    use vsi_io::image_file::{decode_dynamic, ImageFileError, MAX_PIXELS};
    // The caller names the file; the message says only what is wrong with it.
    let img = decode_dynamic(path).map_err(|e| match e {
        ImageFileError::TooLarge { width, height, .. } => {
            format!("image is {width} x {height}, more than the {MAX_PIXELS} pixels vsi accepts")
        }
        ImageFileError::Format { what, .. } => what,
        ImageFileError::Io { source, .. } => source.to_string(),
        other => other.to_string(),
    })?;
    let linear_already = matches!(
        img,
        image::DynamicImage::ImageRgb32F(_) | image::DynamicImage::ImageRgba32F(_)
    );
    let rgb = img.to_rgb32f();
    let (w, h) = rgb.dimensions();
    let mut data = rgb.into_raw();
    if !linear_already {
        data.iter_mut().for_each(|v| *v = srgb_to_linear(*v));
    }
    Ok(RgbRaster {
        width: w as usize,
        height: h as usize,
        data,
    })
}
