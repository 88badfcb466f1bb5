//! Convolution of a whole picture with one wide kernel, the picture dark beyond its edges.
//!
//! Straylight reaches across the whole frame, so its kernel is as large as the picture; a
//! "valid"-mode convolution ([`crate::convolve`]) would need fields three pictures wide. Here
//! the picture is zero-padded to `n >= w + rx` by `m >= h + ry` and the kernel wrapped around
//! the origin: a circular convolution of that size equals the linear one on the picture,
//! because nothing the kernel reaches wraps back onto it. Transforms are `f64`: the far
//! straylight is 10^-8 of a source's light per pixel, below the rounding of an `f32`
//! transform of the frame.

use std::sync::Arc;

use rayon::prelude::*;
use realfft::num_complex::Complex64;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};

/// Smallest length `>= n` with no prime factor above 5, which the FFT handles fastest.
fn smooth_len(n: usize) -> usize {
    let mut m = n.max(1);
    loop {
        let mut r = m;
        for p in [2, 3, 5] {
            while r.is_multiple_of(p) {
                r /= p;
            }
        }
        if r == 1 {
            return m;
        }
        m += 1;
    }
}

/// A kernel of `(2 rx + 1) x (2 ry + 1)` row-major samples centred on `(rx, ry)`, in image
/// orientation (the picture of a point).
pub(crate) struct WideKernel<'a> {
    pub rx: usize,
    pub ry: usize,
    pub data: &'a [f64],
}

struct Plan {
    n: usize,
    m: usize,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    fwd: Arc<dyn Fft<f64>>,
    inv: Arc<dyn Fft<f64>>,
}

impl Plan {
    fn new(n: usize, m: usize) -> Plan {
        let mut real = RealFftPlanner::<f64>::new();
        let mut complex = FftPlanner::<f64>::new();
        Plan {
            n,
            m,
            r2c: real.plan_fft_forward(n),
            c2r: real.plan_fft_inverse(n),
            fwd: complex.plan_fft_forward(m),
            inv: complex.plan_fft_inverse(m),
        }
    }

    fn cols(&self) -> usize {
        self.n / 2 + 1
    }

    /// The spectrum of an `n x m` real array given by `row(y, buf)` (which fills one padded
    /// row), stored column by column (`cols x m`).
    fn forward(&self, row: impl Fn(usize, &mut [f64]) + Sync) -> Vec<Complex64> {
        let (c, m) = (self.cols(), self.m);
        let mut rows = vec![Complex64::default(); m * c];
        rows.par_chunks_mut(c).enumerate().for_each_init(
            || (vec![0.0; self.n], self.r2c.make_scratch_vec()),
            |(buf, scratch), (y, out)| {
                row(y, buf);
                self.r2c
                    .process_with_scratch(buf, out, scratch)
                    .expect("buffer lengths match the plan");
            },
        );
        let mut spec = transpose(&rows, m, c);
        spec.par_chunks_mut(m).for_each_init(
            || vec![Complex64::default(); self.fwd.get_inplace_scratch_len()],
            |scratch, col| self.fwd.process_with_scratch(col, scratch),
        );
        spec
    }

    /// The `w x h` top-left corner of the real array whose column-stored spectrum is `spec`
    /// (unnormalised transforms: scaled by `1 / (n m)`).
    fn inverse(&self, mut spec: Vec<Complex64>, w: usize, h: usize) -> Vec<f64> {
        let (c, m) = (self.cols(), self.m);
        spec.par_chunks_mut(m).for_each_init(
            || vec![Complex64::default(); self.inv.get_inplace_scratch_len()],
            |scratch, col| self.inv.process_with_scratch(col, scratch),
        );
        let rows = transpose(&spec, c, m);
        let scale = 1.0 / (self.n * m) as f64;
        let mut out = vec![0.0; w * h];
        out.par_chunks_mut(w).enumerate().for_each_init(
            || {
                (
                    vec![Complex64::default(); c],
                    vec![0.0; self.n],
                    self.c2r.make_scratch_vec(),
                )
            },
            |(line, buf, scratch), (y, out)| {
                line.copy_from_slice(&rows[y * c..][..c]);
                crate::fft::clear_real_ends(line, self.n);
                self.c2r
                    .process_with_scratch(line, buf, scratch)
                    .expect("buffer lengths match the plan");
                for (o, v) in out.iter_mut().zip(buf.iter()) {
                    *o = v * scale;
                }
            },
        );
        out
    }
}

/// `a` (`rows x cols`, row-major) transposed.
fn transpose(a: &[Complex64], rows: usize, cols: usize) -> Vec<Complex64> {
    let mut t = vec![Complex64::default(); a.len()];
    t.par_chunks_mut(rows).enumerate().for_each(|(j, col)| {
        for (i, v) in col.iter_mut().enumerate() {
            *v = a[i * cols + j];
        }
    });
    t
}

/// Each of `fields` (`w x h`, row-major, dark beyond the picture) convolved with `kernel`,
/// at the picture's pixels.
pub(crate) fn convolve(
    (w, h): (usize, usize),
    fields: &[&[f64]],
    kernel: &WideKernel,
) -> Vec<Vec<f64>> {
    let (rx, ry) = (kernel.rx, kernel.ry);
    let plan = Plan::new(smooth_len(w + rx), smooth_len(h + ry));
    let (n, m) = (plan.n, plan.m);
    let kw = 2 * rx + 1;
    let kernel_spec = plan.forward(|y, buf| {
        buf.fill(0.0);
        // Slot y holds the kernel rows dy = y (mod m). Where the kernel is taller than the
        // padded array two rows share a slot; for any one output pixel only one of them
        // meets the picture, so their sum is right.
        for dy in -(ry as isize)..=ry as isize {
            if dy.rem_euclid(m as isize) as usize != y {
                continue;
            }
            let krow = &kernel.data[(dy + ry as isize) as usize * kw..][..kw];
            for (i, &v) in krow.iter().enumerate() {
                let dx = i as isize - rx as isize;
                buf[dx.rem_euclid(n as isize) as usize] += v;
            }
        }
    });
    fields
        .iter()
        .map(|field| {
            let mut spec = plan.forward(|y, buf| {
                buf.fill(0.0);
                if y < h {
                    buf[..w].copy_from_slice(&field[y * w..][..w]);
                }
            });
            spec.par_iter_mut()
                .zip(kernel_spec.par_iter())
                .for_each(|(a, b)| *a *= b);
            plan.inverse(spec, w, h)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The convolution by its definition, dark beyond the picture.
    fn direct((w, h): (usize, usize), field: &[f64], k: &WideKernel) -> Vec<f64> {
        let (rx, ry) = (k.rx as isize, k.ry as isize);
        let kw = 2 * k.rx + 1;
        let mut out = vec![0.0; w * h];
        for y in 0..h as isize {
            for x in 0..w as isize {
                let mut acc = 0.0;
                for dy in -ry..=ry {
                    for dx in -rx..=rx {
                        let (sx, sy) = (x - dx, y - dy);
                        if (0..w as isize).contains(&sx) && (0..h as isize).contains(&sy) {
                            acc += k.data[((dy + ry) as usize) * kw + (dx + rx) as usize]
                                * field[sy as usize * w + sx as usize];
                        }
                    }
                }
                out[y as usize * w + x as usize] = acc;
            }
        }
        out
    }

    #[test]
    fn equals_the_direct_sum_for_kernels_wider_than_the_picture() {
        let (w, h) = (13, 7);
        let field: Vec<f64> = (0..w * h).map(|i| ((i * 37) % 11) as f64).collect();
        for (rx, ry) in [(0, 0), (2, 1), (12, 6), (15, 9)] {
            let data: Vec<f64> = (0..(2 * rx + 1) * (2 * ry + 1))
                .map(|i| 1.0 + ((i * 13) % 7) as f64)
                .collect();
            let k = WideKernel {
                rx,
                ry,
                data: &data,
            };
            let fast = convolve((w, h), &[&field], &k).remove(0);
            let slow = direct((w, h), &field, &k);
            for (a, b) in fast.iter().zip(&slow) {
                assert!(
                    (a - b).abs() < 1e-9 * b.abs().max(1.0),
                    "r {rx},{ry}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn smooth_lengths_have_only_small_factors() {
        assert_eq!(smooth_len(1), 1);
        assert_eq!(smooth_len(7), 8);
        assert_eq!(smooth_len(1279), 1280);
        assert_eq!(smooth_len(1601), 1620);
    }
}
