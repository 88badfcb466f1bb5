//! A layer's fields over a region of the frame, sampled onto the convolution's input grid
//! (full resolution, or box-reduced for reduced-resolution convolution).
//!
//! Conventions: fields are planar `f32`, row-major over their region; outside the region a
//! field is zero, and outside the frame the frame's edge is replicated (the scene extended
//! beyond the frame). A coarse cell `m` covers frame pixels `[m f, m f + f)` along each axis,
//! and box reduction averages them (the way back is [`crate::kernel::upsample`]).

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

    /// The sampling of the fields over `[x0, x0 + w) x [y0, y0 + h)` (frame coordinates, may
    /// lie outside), each pixel the mean of a `f x f` block of frame pixels (`f = 1`: plain
    /// sampling); for `f > 1` coordinates are in units of blocks.
    pub(crate) fn sampler(
        &self,
        x0: isize,
        y0: isize,
        w: usize,
        h: usize,
        f: usize,
    ) -> Sampler<'_> {
        let r = &self.region;
        Sampler {
            fields: self,
            xt: Self::taps(x0, w, f, self.frame.0, r.x0, r.x1),
            yt: Self::taps(y0, h, f, self.frame.1, r.y0, r.y1),
            w,
            f,
        }
    }
}

/// A layer's fields sampled onto a convolution's input grid, row by row: the convolution
/// transforms each row as it comes, so the whole input is never held.
pub(crate) struct Sampler<'a> {
    fields: &'a LayerFields,
    xt: Vec<Option<usize>>,
    yt: Vec<Option<usize>>,
    w: usize,
    f: usize,
}

impl Sampler<'_> {
    /// Writes row `oy` of field `fi` (`w` values) into `line`; `scratch` is a buffer the call
    /// may resize (a block's rows summed, for `f > 1`).
    pub(crate) fn row(&self, fi: usize, oy: usize, line: &mut [f32], scratch: &mut Vec<f32>) {
        let (src, rw, f) = (&self.fields.fields[fi], self.fields.region.width(), self.f);
        let line = &mut line[..self.w];
        if f == 1 {
            match self.yt[oy] {
                Some(ty) => {
                    let row = &src[ty * rw..][..rw];
                    for (v, tx) in line.iter_mut().zip(&self.xt) {
                        *v = tx.map_or(0.0, |t| row[t]);
                    }
                }
                None => line.fill(0.0),
            }
            return;
        }
        let norm = 1.0 / (f * f) as f32;
        // The block's rows summed first, then its columns.
        scratch.clear();
        scratch.resize(rw, 0.0);
        for ty in self.yt[oy * f..][..f].iter().flatten() {
            let row = &src[ty * rw..][..rw];
            scratch.iter_mut().zip(row).for_each(|(a, b)| *a += b);
        }
        for (v, tx) in line.iter_mut().zip(self.xt.chunks(f)) {
            let sum: f32 = tx.iter().flatten().map(|&t| scratch[t]).sum();
            *v = sum * norm;
        }
    }
}
