//! Far-to-near "over" compositing of blurred layers in premultiplied alpha.
//!
//! Each colour channel has its own coverage, because with per-channel (RGB) PSFs a layer's
//! coverage is blurred differently in each channel. Layers are added farthest first:
//! `C <- C_layer + (1 - a_layer) C` and `a <- a_layer + (1 - a_layer) a`. [`Accumulator::finish`]
//! divides colour by coverage, so light is conserved where blurred coverage dips below 1.

use rayon::prelude::*;

use crate::layers::Rect;
use raster::LinearImage;

/// Coverage below which a pixel is treated as uncovered (left black) when normalising.
pub const MIN_COVERAGE: f32 = 1e-6;

/// The composite so far: premultiplied colour and coverage per channel.
#[derive(Debug, Clone)]
pub struct Accumulator {
    width: usize,
    height: usize,
    colour: [Vec<f32>; 3],
    coverage: [Vec<f32>; 3],
    /// Rows no layer has reached yet, still as allocated.
    fresh: Vec<bool>,
}

impl Accumulator {
    /// An empty (transparent black) composite.
    pub fn new(width: usize, height: usize) -> Accumulator {
        Accumulator {
            width,
            height,
            colour: std::array::from_fn(|_| vec![0.0; width * height]),
            coverage: std::array::from_fn(|_| vec![0.0; width * height]),
            fresh: vec![true; height],
        }
    }

    /// Puts a layer over the composite inside `region` (within the frame): `colour[c]` is
    /// premultiplied, `coverage[c]` its opacity, both `region.width() x region.height()`.
    #[cfg(test)]
    pub fn over(&mut self, region: Rect, colour: [&[f32]; 3], coverage: [&[f32]; 3]) {
        self.over_where(region, colour, coverage, None)
    }

    /// [`Accumulator::over`] where the layer hides what is behind it only where `occludes`
    /// (full-frame; `None`: everywhere) is true: elsewhere the layer's light adds to the
    /// composite's (a continuous surface, whose layers do not hide each other).
    pub fn over_where(
        &mut self,
        region: Rect,
        colour: [&[f32]; 3],
        coverage: [&[f32]; 3],
        occludes: Option<&[bool]>,
    ) {
        let (rw, w) = (region.width(), self.width);
        let fresh = &self.fresh[region.y0..region.y1];
        for c in 0..3 {
            let rows_c = self.colour[c][region.y0 * w..region.y1 * w].par_chunks_mut(w);
            let rows_a = self.coverage[c][region.y0 * w..region.y1 * w].par_chunks_mut(w);
            rows_c.zip(rows_a).enumerate().for_each(|(ry, (dc, da))| {
                if fresh[ry] {
                    // Zeros written before the blend reads them: a read of a fresh page maps
                    // the shared zero page, and the write after it then flushes the TLB of
                    // every core (an interrupt per page, a fifth of a depth render). Row by
                    // row, as layers arrive, so the composite is not resident up front.
                    dc.fill(0.0);
                    da.fill(0.0);
                }
                let src_c = &colour[c][ry * rw..][..rw];
                let src_a = &coverage[c][ry * rw..][..rw];
                let dc = &mut dc[region.x0..region.x1];
                let da = &mut da[region.x0..region.x1];
                let occ = occludes.map(|o| &o[(region.y0 + ry) * w + region.x0..][..rw]);
                for x in 0..rw {
                    let keep = if occ.is_none_or(|o| o[x]) {
                        1.0 - src_a[x]
                    } else {
                        1.0
                    };
                    dc[x] = src_c[x] + keep * dc[x];
                    da[x] = src_a[x] + keep * da[x];
                }
            });
        }
        self.fresh[region.y0..region.y1].fill(false);
    }

    /// Coverage of channel `c` (1 where the layers cover the pixel fully).
    pub fn coverage(&self, c: usize) -> &[f32] {
        &self.coverage[c]
    }

    /// The composite divided by its coverage, as an image with the given sampling.
    pub fn finish(&self, arcmin_per_px: f64) -> LinearImage {
        let channels = std::array::from_fn(|c| {
            self.colour[c]
                .par_iter()
                .zip(&self.coverage[c])
                .map(|(&v, &a)| if a > MIN_COVERAGE { v / a } else { 0.0 })
                .collect()
        });
        LinearImage::new(self.width, self.height, arcmin_per_px, channels)
            .expect("accumulator sizes are consistent")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn over_then_normalise() {
        let mut acc = Accumulator::new(2, 1);
        let all = Rect {
            x0: 0,
            x1: 2,
            y0: 0,
            y1: 1,
        };
        let far = [1.0f32, 1.0];
        let far_a = [1.0f32, 0.5];
        acc.over(all, [&far, &far, &far], [&far_a, &far_a, &far_a]);
        let near = [0.25f32, 0.0]; // premultiplied: colour 0.5 at alpha 0.5
        let near_a = [0.5f32, 0.0];
        acc.over(all, [&near, &near, &near], [&near_a, &near_a, &near_a]);
        assert_eq!(acc.coverage(0), &[1.0, 0.5]);
        let img = acc.finish(1.0);
        assert!((img.channel(0)[0] - 0.75).abs() < 1e-6);
        assert!((img.channel(0)[1] - 2.0).abs() < 1e-6);
    }
}
