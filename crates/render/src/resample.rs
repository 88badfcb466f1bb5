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
        let xt = Self::taps(x0, w, f, self.frame.0, r.x0, r.x1);
        Sampler {
            fields: self,
            runs: if f == 1 { Run::of(&xt) } else { Vec::new() },
            xt,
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
    /// `xt` as runs, for `f = 1`.
    runs: Vec<Run>,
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
                    let mut at = 0;
                    for run in &self.runs {
                        let out = &mut line[at..at + run.len];
                        match run.from {
                            Source::Zero => out.fill(0.0),
                            Source::Along(t) => out.copy_from_slice(&row[t..t + run.len]),
                            Source::Edge(t) => out.fill(row[t]),
                        }
                        at += run.len;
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

/// Where a run of output pixels takes its values along a row.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Source {
    /// Outside the region: zero.
    Zero,
    /// Region pixels `t, t + 1, ...`.
    Along(usize),
    /// Region pixel `t` repeated (the frame's edge, replicated).
    Edge(usize),
}

/// A run of output pixels sampled alike: a row's taps are zeros, then pixels along the region,
/// then copies of the frame's edge, so a row is a few copies and fills, not a tap a pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Run {
    len: usize,
    from: Source,
}

impl Run {
    /// The taps `xt` (region-relative index of each output pixel, `None` outside) as runs.
    fn of(xt: &[Option<usize>]) -> Vec<Run> {
        let mut runs: Vec<Run> = Vec::new();
        for &tap in xt {
            if let Some(last) = runs.last_mut() {
                let grows = match (last.from, tap) {
                    (Source::Zero, None) => true,
                    (Source::Along(t), Some(u)) if u == t + last.len => true,
                    // A one-pixel run followed by the same pixel is the frame's edge repeated.
                    (Source::Along(t), Some(u)) if last.len == 1 && u == t => {
                        last.from = Source::Edge(t);
                        true
                    }
                    (Source::Edge(t), Some(u)) => u == t,
                    _ => false,
                };
                if grows {
                    last.len += 1;
                    continue;
                }
            }
            runs.push(Run {
                len: 1,
                from: tap.map_or(Source::Zero, Source::Along),
            });
        }
        runs
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The taps any run list stands for, one per output pixel.
    fn expand(runs: &[Run]) -> Vec<Option<usize>> {
        runs.iter()
            .flat_map(|r| {
                (0..r.len).map(move |i| match r.from {
                    Source::Zero => None,
                    Source::Along(t) => Some(t + i),
                    Source::Edge(t) => Some(t),
                })
            })
            .collect()
    }

    #[test]
    fn runs_stand_for_every_tap() {
        // Frame 10 px, region [2, 7): windows inside, overhanging either edge, and wider
        // than the frame.
        for (start, n) in [(3isize, 3usize), (-4, 8), (5, 9), (-6, 22), (0, 1), (9, 4)] {
            let xt = LayerFields::taps(start, n, 1, 10, 2, 7);
            let runs = Run::of(&xt);
            assert_eq!(expand(&runs), xt, "start {start}, n {n}: {runs:?}");
        }
        // Regions at one edge of the frame, windows overhanging that edge.
        for (start, n, r0, r1) in [(-5isize, 12usize, 0usize, 4usize), (4, 12, 6, 10)] {
            let xt = LayerFields::taps(start, n, 1, 10, r0, r1);
            assert_eq!(
                expand(&Run::of(&xt)),
                xt,
                "start {start}, region {r0}..{r1}"
            );
        }
        // A region at the frame's edges: the replicated edge pixels are runs of one value.
        let xt = LayerFields::taps(-3, 16, 1, 10, 0, 10);
        let runs = Run::of(&xt);
        assert_eq!(expand(&runs), xt);
        assert_eq!(runs.len(), 3, "{runs:?}");
    }
}
