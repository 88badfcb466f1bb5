//! A layer's fields, ready to blur: its visible pixels and their colour, the split pixels of
//! occluding edges, the hidden part filled (pull-push colour, opacity within the fill radius,
//! the next plane's share continued), cut to the rows that carry opacity and split into the
//! shares blurred by this plane's PSF and by the next one's (steps 1 and 2 of [`super`], and the
//! split of step 3).

use super::Context;
use crate::fill::{dilate, fill_nearest, pull_push};
use crate::layers::{Rect, Role};
use crate::resample::LayerFields;

/// The rows of a layer's region that carry opacity: `rows` of `width` pixels from column
/// `x0`, in arrays `stride` wide.
struct Cut {
    stride: usize,
    x0: usize,
    width: usize,
    rows: std::ops::Range<usize>,
}

impl Cut {
    /// One field to blur over the cut: premultiplied `colour` (opacity itself for `None`)
    /// times `share(t)` of its near fraction `t`, in one pass. The products are those of
    /// premultiplying, cutting and splitting in turn, in the same order: the same bits.
    fn share(
        &self,
        colour: Option<&[f32]>,
        alpha: &[f32],
        near_t: &[f32],
        share: impl Fn(f32) -> f32,
    ) -> Vec<f32> {
        let w = self.width;
        let mut out = Vec::with_capacity(w * self.rows.len());
        for y in self.rows.clone() {
            let at = y * self.stride + self.x0;
            let (a, t) = (&alpha[at..][..w], &near_t[at..][..w]);
            match colour {
                Some(c) => out.extend(
                    c[at..][..w]
                        .iter()
                        .zip(a)
                        .zip(t)
                        .map(|((v, a), &t)| v * a * share(t)),
                ),
                None => out.extend(a.iter().zip(t).map(|(a, &t)| a * share(t))),
            }
        }
        out
    }
}
impl Context<'_> {
    /// The layer's colour and opacity over its working region, hidden part filled.
    pub(super) fn layer_fields(&self, k: usize) -> LayerFields {
        let (w, h) = (self.image.width(), self.image.height());
        let vis_box = self.boxes[k].expect("only non-empty layers are blurred");
        let fr = self.fill_radius[k];
        let region = if self.crop {
            vis_box.grown_clipped(fr, w, h)
        } else {
            Rect {
                x0: 0,
                x1: w,
                y0: 0,
                y1: h,
            }
        };
        let (rw, rh) = (region.width(), region.height());
        let mut alpha = vec![0.0f32; rw * rh];
        let mut known = vec![0.0f32; rw * rh];
        let mut near_t = vec![0.0f32; rw * rh];
        let mut hidden = vec![false; rw * rh];
        let mut colour: [Vec<f32>; 3] = std::array::from_fn(|_| vec![0.0f32; rw * rh]);
        for ry in 0..rh {
            for rx in 0..rw {
                let (i, j) = ((region.y0 + ry) * w + region.x0 + rx, ry * rw + rx);
                match self.assign.role(i, k) {
                    Role::Visible(t) => {
                        alpha[j] = 1.0;
                        near_t[j] = t;
                        known[j] = 1.0;
                        for (c, col) in colour.iter_mut().enumerate() {
                            col[j] = self.image.channel(c)[i];
                        }
                    }
                    Role::Hidden => hidden[j] = true,
                    Role::Empty => {}
                }
            }
        }
        let inside = |i: usize| {
            let (x, y) = (i % w, i / w);
            ((region.x0..region.x1).contains(&x) && (region.y0..region.y1).contains(&y))
                .then(|| (y - region.y0) * rw + x - region.x0)
        };
        for p in self.edges.far(k) {
            if let Some(j) = inside(p.place.index) {
                for (col, v) in colour.iter_mut().zip(p.colour) {
                    col[j] = v;
                }
            }
        }
        for p in self.edges.near(k) {
            if let Some(j) = inside(p.place.index) {
                (alpha[j], near_t[j], known[j]) = (p.alpha, p.place.near_t, 1.0);
                for (col, v) in colour.iter_mut().zip(p.colour) {
                    col[j] = v;
                }
            }
        }
        // A hidden pixel is filled only in the occluding zone; where no hidden pixel is in it
        // (a band of a continuous surface) the fill would have no opacity, so it is skipped.
        let in_zone = |j: usize| {
            let at = (region.y0 + j / rw) * w + region.x0 + j % rw;
            self.occludes.as_ref().is_none_or(|o| o[at])
        };
        let occluded = |j: usize| hidden[j] && in_zone(j);
        if fr > 0 && (0..rw * rh).any(occluded) {
            // The hidden part continues the visible one in colour (pull-push) and in its share
            // of the next plane's PSF (the nearest visible pixel's), so that the blur does not
            // change where the layer's visible pixels end.
            let [c0, c1, c2] = &mut colour;
            pull_push(rw, rh, &mut [c0, c1, c2], &known);
            let visible: Vec<bool> = known.iter().map(|&v| v > 0.0).collect();
            // Where the hidden surface is this layer's own continuation (a slope running on
            // under nearer layers), its depth gives the share directly; allow up to one plane
            // beyond the nearest visible pixel's share, so a distant occluder does not count.
            // (A layer blurred by its own plane's PSF alone has no share to fill.)
            if self.uses_next[k] {
                let mut nearest_t = near_t.clone();
                fill_nearest(rw, rh, &mut nearest_t, &visible);
                let (dk, dn) = (self.diopters[k], self.diopters[k + 1]);
                for j in 0..rw * rh {
                    if hidden[j] {
                        let (ry, rx) = (j / rw, j % rw);
                        let d = self.depth[(region.y0 + ry) * w + region.x0 + rx] as f64;
                        let own = ((d - dk) / (dn - dk)) as f32;
                        near_t[j] = own.clamp(nearest_t[j], nearest_t[j] + 1.0);
                    }
                }
            }
            let near = dilate(rw, rh, &visible, fr);
            for j in 0..rw * rh {
                if hidden[j] && near[j] && in_zone(j) {
                    // Opaque behind an occluder; nothing under a continuous surface's nearer
                    // layers, whose light adds to this one's.
                    alpha[j] = 1.0;
                }
            }
        }
        // Shrink to the pixels that carry opacity (the fill reaches only the hidden side).
        let (mut sx0, mut sx1, mut sy0, mut sy1) = (rw, 0, rh, 0);
        for (j, &a) in alpha.iter().enumerate() {
            if a > 0.0 {
                let (y, x) = (j / rw, j % rw);
                (sx0, sx1, sy0, sy1) = (sx0.min(x), sx1.max(x + 1), sy0.min(y), sy1.max(y + 1));
            }
        }
        if !self.crop || sx0 >= sx1 {
            (sx0, sx1, sy0, sy1) = (0, rw, 0, rh);
        }
        let shrunk = Rect {
            x0: region.x0 + sx0,
            x1: region.x0 + sx1,
            y0: region.y0 + sy0,
            y1: region.y0 + sy1,
        };
        let sw = shrunk.width();
        // Premultiplied colour and opacity over the shrunk rows, split into the part blurred
        // with this plane's PSF, (1 - t), and the part blurred with the next nearer plane's,
        // t: each field in one pass over its rows (the products are those of premultiplying,
        // cutting and splitting in turn, in the same order, so the same bits).
        let cut = Cut {
            stride: rw,
            x0: sx0,
            width: sw,
            rows: sy0..sy1,
        };
        let sources: [Option<&[f32]>; 4] = [
            Some(&colour[0][..]),
            Some(&colour[1][..]),
            Some(&colour[2][..]),
            None,
        ];
        let fields: Vec<Vec<f32>> = if self.uses_next[k] {
            let far = sources.map(|c| cut.share(c, &alpha, &near_t, |t| 1.0 - t));
            let near = sources.map(|c| cut.share(c, &alpha, &near_t, |t| t));
            far.into_iter().chain(near).collect()
        } else {
            sources
                .map(|c| cut.share(c, &alpha, &near_t, |_| 1.0))
                .into()
        };
        LayerFields {
            region: shrunk,
            fields,
            frame: (w, h),
        }
    }
}
