//! A layer's fields over a region of the frame, sampled onto the convolution's input grid
//! (full resolution, or box-reduced for reduced-resolution convolution).
//!
//! Conventions: fields are planar `f32`, row-major over their region; outside the region a
//! field is zero, and outside the frame the frame's edge is replicated (the scene extended
//! beyond the frame). A coarse cell `m` covers frame pixels `[m f, m f + f)` along each axis,
//! and box reduction averages them (the way back is [`crate::kernel::upsample`]).

use rayon::prelude::*;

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
    /// `f > 1` coordinates are in units of blocks. Only the fields marked in `wanted` are
    /// sampled; the others are left empty.
    pub(crate) fn extract(
        &self,
        x0: isize,
        y0: isize,
        w: usize,
        h: usize,
        f: usize,
        wanted: &[bool],
    ) -> Vec<Vec<f32>> {
        let r = &self.region;
        let xt = Self::taps(x0, w, f, self.frame.0, r.x0, r.x1);
        let yt = Self::taps(y0, h, f, self.frame.1, r.y0, r.y1);
        let norm = 1.0 / (f * f) as f32;
        let rw = r.width();
        (0..self.fields.len())
            .map(|fi| {
                if !wanted[fi] {
                    return Vec::new();
                }
                let src = &self.fields[fi];
                // Every pixel is written (not added to), so fresh pages need no zeroing pass.
                let mut out = vec![0.0f32; w * h];
                if f == 1 {
                    out.par_chunks_mut(w).zip(&yt).for_each(|(line, ty)| {
                        if let Some(ty) = ty {
                            let row = &src[ty * rw..][..rw];
                            for (v, tx) in line.iter_mut().zip(&xt) {
                                *v = tx.map_or(0.0, |t| row[t]);
                            }
                        }
                    });
                    return out;
                }
                out.par_chunks_mut(w).enumerate().for_each_init(
                    || vec![0.0f32; rw],
                    |rows, (oy, line)| {
                        // The block's rows summed first, then its columns.
                        rows.fill(0.0);
                        for ty in yt[oy * f..][..f].iter().flatten() {
                            let row = &src[ty * rw..][..rw];
                            rows.iter_mut().zip(row).for_each(|(a, b)| *a += b);
                        }
                        for (v, tx) in line.iter_mut().zip(xt.chunks(f)) {
                            let sum: f32 = tx.iter().flatten().map(|&t| rows[t]).sum();
                            *v = sum * norm;
                        }
                    },
                );
                out
            })
            .collect()
    }
}
