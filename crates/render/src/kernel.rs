//! PSFs made into convolution kernels at the image's sampling, and the reduced-resolution rule.
//!
//! Resampling treats each PSF sample as the light falling on its pixel's square and shares it
//! among the target pixels by area overlap, keeping the centre on the centre; the result sums
//! to 1. Trimming drops a border that holds less than [`TRIM_ENERGY`] of the light.

use rayon::prelude::*;

use crate::convolve::Kernel;
use crate::fill::bilinear_taps;
use crate::layers::Rect;

/// Fraction of a PSF's light that trimming may drop from its border (renormalised after).
pub const TRIM_ENERGY: f64 = 1e-6;

/// Largest factor by which a layer may be reduced before convolution.
pub const MAX_REDUCE: usize = 8;

/// 1-D area-overlap weights: target pixel `j` (offset `j - tr` from the centre, `scale`
/// source pixels wide) receives `m[j][i]` of source pixel `i` (offset `i - sr`).
fn overlap_matrix(src_size: usize, scale: f64) -> (usize, Vec<Vec<f64>>) {
    let sr = src_size / 2;
    let half = (sr as f64 + 0.5) / scale;
    let tr = (half - 0.5).ceil().max(0.0) as usize;
    let n = 2 * tr + 1;
    let mut m = vec![vec![0.0; src_size]; n];
    for (j, row) in m.iter_mut().enumerate() {
        let t0 = (j as f64 - tr as f64 - 0.5) * scale;
        let t1 = t0 + scale;
        for (i, w) in row.iter_mut().enumerate() {
            let s0 = i as f64 - sr as f64 - 0.5;
            *w = (t1.min(s0 + 1.0) - t0.max(s0)).max(0.0);
        }
    }
    (tr, m)
}

/// Resamples a centred square of samples (side `size`, odd) to pixels `scale` times as wide,
/// conserving each sample's light. Returns the new radius and samples.
pub fn rescale(data: &[f64], size: usize, scale: f64) -> (usize, Vec<f64>) {
    let (tr, m) = overlap_matrix(size, scale);
    let n = 2 * tr + 1;
    // Rows first (n x size), then columns (n x n).
    let mut rows = vec![0.0; n * size];
    for (j, mj) in m.iter().enumerate() {
        for (i, &w) in mj.iter().enumerate() {
            if w != 0.0 {
                for c in 0..size {
                    rows[j * size + c] += w * data[i * size + c];
                }
            }
        }
    }
    let mut out = vec![0.0; n * n];
    for r in 0..n {
        for (j, mj) in m.iter().enumerate() {
            out[r * n + j] = mj
                .iter()
                .zip(&rows[r * size..][..size])
                .map(|(w, v)| w * v)
                .sum();
        }
    }
    (tr, out)
}

/// The smallest centred window holding all but [`TRIM_ENERGY`] of the light, renormalised.
pub fn trim(radius: usize, data: &[f64]) -> (usize, Vec<f64>) {
    let s = 2 * radius + 1;
    let total: f64 = data.iter().sum();
    // The light of each square ring (Chebyshev distance from the centre), in one pass: each
    // ring's samples are still added in row-major order, so the sums are those of a pass per
    // ring, at the cost of one pass in all instead of one per ring (which made trimming the
    // 365 px kernels of a 4000 x 3000 keratoconic render 4 % of its time).
    let mut rings = vec![0.0; radius + 1];
    for (r, row) in data.chunks(s).enumerate() {
        for (c, v) in row.iter().enumerate() {
            rings[r.abs_diff(radius).max(c.abs_diff(radius))] += v;
        }
    }
    // Light outside the window of radius q, from the outside in.
    let mut keep = radius;
    let mut outside = 0.0;
    for q in (0..radius).rev() {
        let ring = rings[q + 1];
        if outside + ring > TRIM_ENERGY * total {
            break;
        }
        outside += ring;
        keep = q;
    }
    let n = 2 * keep + 1;
    let off = radius - keep;
    let mut out = Vec::with_capacity(n * n);
    for r in 0..n {
        out.extend_from_slice(&data[(r + off) * s + off..][..n]);
    }
    let sum: f64 = out.iter().sum();
    if sum > 0.0 {
        out.iter_mut().for_each(|v| *v /= sum);
    }
    (keep, out)
}

/// The PSF as a kernel at `arcmin_per_px`, resampled by area when the PSF was sampled
/// otherwise, trimmed and summing to 1.
pub fn kernel_for(psf: &optics::Psf, arcmin_per_px: f64) -> Kernel {
    let scale = arcmin_per_px / psf.arcmin_per_px();
    let (r, data) = if (scale - 1.0).abs() < 1e-9 {
        (psf.center(), psf.data().to_vec())
    } else {
        rescale(psf.data(), psf.size(), scale)
    };
    let (r, data) = trim(r, &data);
    Kernel::new(r, data.iter().map(|&v| v as f32).collect())
}

/// The kernel for a layer reduced by `factor` (coarse pixels `factor` fine pixels wide).
pub fn coarse_kernel(k: &Kernel, factor: usize) -> Kernel {
    let data: Vec<f64> = k.data().iter().map(|&v| v as f64).collect();
    let (r, out) = rescale(&data, k.size(), factor as f64);
    Kernel::new(r, out.iter().map(|&v| v as f32).collect())
}

/// The 1-D blur that reduction by `f` adds: the coarse cell's box average convolved with the
/// bilinear upsampling's triangle.
fn reduction_blur(f: usize) -> Vec<f64> {
    let fl = f as f64;
    let boxf: Vec<f64> = if !f.is_multiple_of(2) {
        vec![1.0 / fl; f]
    } else {
        let mut b = vec![1.0 / fl; f + 1];
        b[0] = 0.5 / fl;
        b[f] = 0.5 / fl;
        b
    };
    let tri: Vec<f64> = (1..2 * f)
        .map(|i| (fl - (i as f64 - fl).abs()) / (fl * fl))
        .collect();
    let mut g = vec![0.0; boxf.len() + tri.len() - 1];
    for (i, a) in boxf.iter().enumerate() {
        for (j, b) in tri.iter().enumerate() {
            g[i + j] += a * b;
        }
    }
    g
}

/// Largest change in a sharp edge's blurred profile (its edge spread function, horizontal or
/// vertical) when the kernel is applied through reduction by `f`: 0 means no change, 1 the
/// full contrast of the edge.
pub fn reduction_error(k: &Kernel, f: usize) -> f64 {
    if f <= 1 {
        return 0.0;
    }
    let s = k.size();
    let g = reduction_blur(f);
    let mut worst: f64 = 0.0;
    for axis in 0..2 {
        let lsf: Vec<f64> = (0..s)
            .map(|i| {
                (0..s)
                    .map(|j| {
                        let (r, c) = if axis == 0 { (j, i) } else { (i, j) };
                        k.data()[r * s + c] as f64
                    })
                    .sum()
            })
            .collect();
        let gr = g.len() / 2;
        let n = s + g.len() - 1;
        let mut smooth = vec![0.0; n];
        for (i, a) in lsf.iter().enumerate() {
            for (j, b) in g.iter().enumerate() {
                smooth[i + j] += a * b;
            }
        }
        let (mut e0, mut e1) = (0.0, 0.0);
        for x in 0..n {
            e0 += if x >= gr && x - gr < s {
                lsf[x - gr]
            } else {
                0.0
            };
            e1 += smooth[x];
            worst = worst.max((e0 - e1).abs());
        }
    }
    worst
}

/// The reduction factor for a kernel: the largest `f <= MAX_REDUCE` whose
/// [`reduction_error`] stays within `tolerance` and that leaves the coarse kernel at least
/// `min_coarse_px` pixels across the kernel's support. 1 (full resolution) when none does.
pub fn reduce_factor(k: &Kernel, tolerance: f64, min_coarse_px: usize) -> usize {
    let mut best = 1;
    for f in 2..=MAX_REDUCE {
        if k.size() < f * min_coarse_px {
            break;
        }
        if reduction_error(k, f) > tolerance {
            break;
        }
        best = f;
    }
    best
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
    o.par_chunks_mut(out.width()).enumerate().for_each_init(
        || vec![0.0f32; cw],
        |col, (ry, line)| {
            // Down first, on the coarse row, then across at each output pixel.
            let y = out.y0 + ry;
            let (y0, y1, fy) = bilinear_taps((y as f32 + 0.5) / ff - 0.5 - cy0 as f32, ch);
            let (r0, r1) = (&s[y0 * cw..][..cw], &s[y1 * cw..][..cw]);
            for ((c, a), b) in col.iter_mut().zip(r0).zip(r1) {
                *c = a + fy * (b - a);
            }
            for (v, &(x0, x1, fx)) in line.iter_mut().zip(&xt) {
                *v = col[x0] + fx * (col[x1] - col[x0]);
            }
        },
    );
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rescaling_conserves_light_and_the_centre() {
        let size = 9;
        let mut data = vec![0.0; size * size];
        data[4 * size + 4] = 0.5;
        data[4 * size + 5] = 0.5;
        let (r, out) = rescale(&data, size, 3.0);
        assert_eq!(r, 1); // 9 px of 1 -> exactly 3 px of 3
        let n = 2 * r + 1;
        let sum: f64 = out.iter().sum();
        assert!((sum - 1.0).abs() < 1e-12);
        // The source pixel at offset +1 lies inside the coarse centre pixel [-1.5, 1.5].
        assert!((out[r * n + r] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn half_scale_splits_light_evenly() {
        let (r, out) = rescale(&[1.0], 1, 0.5);
        assert_eq!(r, 1);
        // A 1-px square over 0.5-px pixels: the centre gets (0.5)^2, edges (0.25*0.5), ...
        assert!((out[4] - 0.25).abs() < 1e-12);
        assert!((out[1] - 0.125).abs() < 1e-12);
        assert!((out[0] - 0.0625).abs() < 1e-12);
    }

    /// Regression (trimming cost one pass over the kernel per ring): the one-pass ring sums
    /// give the window and the values of the obvious ring-by-ring search, bit for bit.
    #[test]
    fn one_pass_trimming_equals_the_ring_by_ring_search() {
        let radius: usize = 20;
        let s = 2 * radius + 1;
        // A kernel with a tail: exp(-d) with a ripple, all positive.
        let data: Vec<f64> = (0..s * s)
            .map(|i| {
                let (y, x) = (
                    (i / s) as f64 - radius as f64,
                    (i % s) as f64 - radius as f64,
                );
                let d = x.hypot(y);
                (-d).exp() * (1.5 + (0.7 * x + 0.3 * y).sin())
            })
            .collect();
        let total: f64 = data.iter().sum();
        let mut keep = radius;
        let mut outside = 0.0;
        for q in (0..radius).rev() {
            let ring: f64 = (0..s)
                .flat_map(|r| (0..s).map(move |c| (r, c)))
                .filter(|&(r, c)| r.abs_diff(radius).max(c.abs_diff(radius)) == q + 1)
                .map(|(r, c)| data[r * s + c])
                .sum();
            if outside + ring > TRIM_ENERGY * total {
                break;
            }
            outside += ring;
            keep = q;
        }
        let (r, out) = trim(radius, &data);
        assert!(r < radius, "the tail is trimmed: {r}");
        assert_eq!(r, keep);
        let off = radius - keep;
        let n = 2 * keep + 1;
        let kept: Vec<f64> = (0..n * n)
            .map(|i| data[(i / n + off) * s + off + i % n])
            .collect();
        let sum: f64 = kept.iter().sum();
        let want: Vec<f64> = kept.iter().map(|v| v / sum).collect();
        assert_eq!(out, want);
    }

    #[test]
    fn trimming_drops_an_empty_border() {
        let mut data = vec![0.0; 49];
        data[3 * 7 + 3] = 1.0;
        data[2 * 7 + 3] = 1.0;
        let (r, out) = trim(3, &data);
        assert_eq!(r, 1);
        assert!((out[4] - 0.5).abs() < 1e-12 && (out[1] - 0.5).abs() < 1e-12);
    }

    #[test]
    fn a_sharp_kernel_is_never_reduced_and_a_wide_smooth_one_is() {
        assert_eq!(reduce_factor(&Kernel::delta(), 0.01, 4), 1);
        let r = 30usize;
        let s = 2 * r + 1;
        let sigma = 8.0;
        let data: Vec<f32> = (0..s * s)
            .map(|i| {
                let (y, x) = ((i / s) as f64 - r as f64, (i % s) as f64 - r as f64);
                (-(x * x + y * y) / (2.0 * sigma * sigma)).exp() as f32
            })
            .collect();
        let sum: f32 = data.iter().sum();
        let k = Kernel::new(r, data.iter().map(|v| v / sum).collect());
        let f = reduce_factor(&k, 0.01, 4);
        assert!(f >= 2, "{f}");
        assert!(reduction_error(&k, f) <= 0.01);
    }
}
