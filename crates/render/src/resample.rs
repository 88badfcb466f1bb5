//! A layer's fields over a region of the frame, and the resampling between the frame and a
//! coarse grid for reduced-resolution convolution.
//!
//! Conventions: fields are planar `f32`, row-major over their region; outside the region a
//! field is zero, and outside the frame the frame's edge is replicated (the scene extended
//! beyond the frame). A coarse cell `m` covers frame pixels `[m f, m f + f)` along each axis;
//! box reduction averages them, and upsampling interpolates bilinearly between cell centres.

use rayon::prelude::*;

use crate::fill::bilinear_taps;
use crate::layers::Rect;

/// Premultiplied colour (3) and opacity (1) of a layer over a region of the frame; zero
/// outside it. Sampling outside the frame replicates the frame's edge.
pub(crate) struct LayerFields {
    pub(crate) region: Rect,
    pub(crate) fields: Vec<Vec<f32>>,
    pub(crate) frame: (usize, usize),
}

impl LayerFields {
    /// For each of `n` output positions from `start` (in blocks of `f` frame pixels), the
    /// region-relative indices of its `f` frame pixels along one axis (frame edge replicated;
    /// `None` outside the region).
    fn taps(
        start: isize,
        n: usize,
        f: usize,
        frame: usize,
        r0: usize,
        r1: usize,
    ) -> Vec<Option<usize>> {
        let mut out = Vec::with_capacity(n * f);
        for i in 0..n as isize {
            for d in 0..f as isize {
                let p = ((start + i) * f as isize + d).clamp(0, frame as isize - 1) as usize;
                out.push((r0..r1).contains(&p).then(|| p - r0));
            }
        }
        out
    }

    /// The fields over `[x0, x0 + w) x [y0, y0 + h)` (frame coordinates, may lie outside),
    /// each pixel the mean of a `f x f` block of frame pixels (`f = 1`: plain sampling); for
    /// `f > 1` coordinates are in units of blocks.
    pub(crate) fn extract(
        &self,
        x0: isize,
        y0: isize,
        w: usize,
        h: usize,
        f: usize,
    ) -> Vec<Vec<f32>> {
        let r = &self.region;
        let xt = Self::taps(x0, w, f, self.frame.0, r.x0, r.x1);
        let yt = Self::taps(y0, h, f, self.frame.1, r.y0, r.y1);
        let norm = 1.0 / (f * f) as f32;
        let rw = r.width();
        (0..self.fields.len())
            .map(|fi| {
                let src = &self.fields[fi];
                let mut out = vec![0.0f32; w * h];
                out.par_chunks_mut(w).enumerate().for_each(|(oy, line)| {
                    for ty in yt[oy * f..][..f].iter().flatten() {
                        let row = &src[ty * rw..][..rw];
                        for (v, tx) in line.iter_mut().zip(xt.chunks(f)) {
                            for t in tx.iter().flatten() {
                                *v += row[*t];
                            }
                        }
                    }
                    if f > 1 {
                        line.iter_mut().for_each(|v| *v *= norm);
                    }
                });
                out
            })
            .collect()
    }
}

/// Bilinear upsampling of a coarse field (`cw x ch` cells, cell `(0, 0)` at coarse
/// coordinates `(cx0, cy0)`, each `f` frame pixels wide) onto the frame region `out`.
pub(crate) fn upsample(
    s: &[f32],
    cw: usize,
    ch: usize,
    cx0: isize,
    cy0: isize,
    f: usize,
    out: Rect,
) -> Vec<f32> {
    let ff = f as f32;
    let xt: Vec<(usize, usize, f32)> = (out.x0..out.x1)
        .map(|x| bilinear_taps((x as f32 + 0.5) / ff - 0.5 - cx0 as f32, cw))
        .collect();
    let mut o = vec![0.0f32; out.width() * out.height()];
    o.par_chunks_mut(out.width())
        .enumerate()
        .for_each(|(ry, line)| {
            let y = out.y0 + ry;
            let (y0, y1, fy) = bilinear_taps((y as f32 + 0.5) / ff - 0.5 - cy0 as f32, ch);
            let (r0, r1) = (&s[y0 * cw..][..cw], &s[y1 * cw..][..cw]);
            for (v, &(x0, x1, fx)) in line.iter_mut().zip(&xt) {
                let top = r0[x0] + fx * (r0[x1] - r0[x0]);
                let bot = r1[x0] + fx * (r1[x1] - r1[x0]);
                *v = top + fy * (bot - top);
            }
        });
    o
}
