//! A picture and its depth at a coarser sampling, for previews: each block of `factor x
//! factor` pixels becomes one pixel of the same angular size as the block.
//!
//! Colour is the block's mean (linear light, so the light of a small lamp is kept). Depth is
//! the block's nearest surface: a mean of diopters across an occluding edge would invent a
//! surface at a distance that neither side has. Blocks at the right and bottom edges that
//! the picture only partly covers are averaged over the pixels they hold.

use crate::{DepthMap, ImageError, LinearImage};
use ImageError::SizeMismatch;

/// `image` and `depth` shrunk by `factor` (1 gives copies).
pub fn shrink(
    image: &LinearImage,
    depth: &DepthMap,
    factor: usize,
) -> Result<(LinearImage, DepthMap), ImageError> {
    let (w, h) = (image.width(), image.height());
    if (depth.width(), depth.height()) != (w, h) {
        return Err(SizeMismatch {
            what: "depth map",
            expected: (w, h),
            got: (depth.width(), depth.height()),
        });
    }
    let f = factor.max(1);
    let (sw, sh) = (w.div_ceil(f), h.div_ceil(f));
    let mut channels: [Vec<f32>; 3] = std::array::from_fn(|_| vec![0.0; sw * sh]);
    let mut near = vec![0.0f32; sw * sh];
    for by in 0..sh {
        for bx in 0..sw {
            let rows = by * f..((by + 1) * f).min(h);
            let cols = bx * f..((bx + 1) * f).min(w);
            let n = (rows.len() * cols.len()) as f64;
            let o = by * sw + bx;
            for (c, out) in channels.iter_mut().enumerate() {
                let src = image.channel(c);
                let sum: f64 = rows
                    .clone()
                    .flat_map(|r| src[r * w + cols.start..r * w + cols.end].iter())
                    .map(|&v| v as f64)
                    .sum();
                out[o] = (sum / n) as f32;
            }
            near[o] = rows
                .clone()
                .flat_map(|r| depth.diopters()[r * w + cols.start..r * w + cols.end].iter())
                .fold(0.0f32, |a, &d| a.max(d));
        }
    }
    let image = LinearImage::new(sw, sh, image.arcmin_per_px() * f as f64, channels)?;
    Ok((image, DepthMap::from_diopters(sw, sh, near)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_block_keeps_its_light_and_its_nearest_surface() {
        // 5 x 3: one bright pixel at (0, 1); a near surface (2 D) in the last column.
        let (w, h) = (5, 3);
        let mut grey = vec![0.0f32; w * h];
        grey[1] = 4.0;
        let d: Vec<f32> = (0..w * h)
            .map(|i| if i % w == 4 { 2.0 } else { 0.5 })
            .collect();
        let image = LinearImage::new(w, h, 1.5, [grey.clone(), grey.clone(), grey]).unwrap();
        let depth = DepthMap::from_diopters(w, h, d).unwrap();
        let (s, sd) = shrink(&image, &depth, 2).unwrap();
        assert_eq!((s.width(), s.height()), (3, 2));
        assert_eq!(s.arcmin_per_px(), 3.0);
        assert_eq!(s.channel(0)[0], 1.0, "4 spread over the 2 x 2 block");
        assert_eq!(sd.diopters(), &[0.5, 0.5, 2.0, 0.5, 0.5, 2.0]);
        // The partial corner block (column 4, row 2) is its one pixel.
        assert_eq!(s.channel(1)[5], 0.0);
    }
}
