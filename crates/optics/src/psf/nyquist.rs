//! The Fourier-optics PSF sampled at the intensity's Nyquist rate, with every output pixel
//! integrated exactly: the wave engine behind [`crate::psf::PsfEngine`].
//!
//! Why this is exact. The pupil function is `side = 2 half + 1` samples `dx` apart per axis.
//! Its far field, an `M`-point FFT, gives the intensity `I` at angles `delta = lambda / (M dx)`
//! apart over one period `L = M delta = lambda / dx`. As a function of angle, `I` is the
//! squared modulus of a trigonometric polynomial of `side` terms, so its spectrum (the OTF)
//! has `2 side - 1` harmonics of the period; with `M >= 2 side - 1` the `M` samples hold every
//! harmonic without aliasing and `I` is known at every angle, not only on the samples. The
//! mean of `I` over a pixel of width `s = q delta` is then each harmonic `c_m` multiplied by
//! the pixel's transfer function `sinc(m q / M)`. Sampling those means at the pixel centres
//! `j s` aliases the harmonics modulo `W' = M / q` (the period in output pixels): they are
//! folded into `W'` bins and one `W'`-point transform gives every pixel of the period. The
//! intensity is separable in this respect, so each axis is integrated in turn: first along
//! `y` for every FFT column, keeping only the window's rows, then along `x` for those rows.
//!
//! Sampling. The period `W'` (in output pixels) holds the window plus a pixel of guard on
//! each side, at least [`SLOPE_MARGIN`] times the full spread of the rays (which keeps the
//! pupil phase step under `pi / SLOPE_MARGIN` a sample), and at least
//! [`MIN_PUPIL_SAMPLES`] pupil samples; `dx = lambda / (W' s)`, and `q` is the fewest
//! samples a pixel that gives `M = q W' >= 2 side - 1`. Among periods up to an eighth longer,
//! the one whose `M` is the shortest even 7-smooth length is used. The fine-grid engine of
//! [`crate::psf::fourier`], which needs `1.5 x` the Nyquist rate and an odd `q` and sums its
//! samples pixel by pixel, is the reference this engine is tested against.
//!
//! Orientation and energy follow [`crate::psf::fourier`]: image offset `j` is FFT index
//! `-j q`, and a pixel's value is `q^2` times its mean, the units of a sum over its fine
//! samples, so that the light of the whole period is `M^2` times the light in the pupil.

use std::sync::Arc;

use rayon::prelude::*;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};

use crate::psf::fourier::{WaveOutput, MIN_PUPIL_SAMPLES, SLOPE_MARGIN};
use crate::psf::options::{ComputeError, Grid};
use crate::psf::pupil_field::PupilField;
use crate::psf::smooth::{length_for, next_smooth};
use crate::wavefront::Wavefront;

/// Longest period searched beyond the shortest allowed, as a fraction of it, for an FFT
/// length with small factors.
const PERIOD_SEARCH: f64 = 0.125;
/// FFT columns handled together, so that gathering them from the row transforms reads whole
/// cache lines.
const COLUMN_BLOCK: usize = 8;

/// Where the samples lie for one wavelength, pupil and output grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NyquistLayout {
    /// The period in output pixels, `W'`.
    pub period_px: usize,
    /// Intensity samples per output pixel and axis.
    pub q: usize,
    /// FFT length, `q W'`.
    pub n: usize,
    /// Pupil sample spacing (mm).
    pub dx_mm: f64,
    /// Pupil samples run from `-half` to `half` on each axis.
    pub half: usize,
}

impl NyquistLayout {
    /// The layout for `grid`, a pupil of `pupil_mm`, `lambda_nm`, and rays spreading up to
    /// `max_slope_mrad` from the axis. A wild input gives `n = usize::MAX`, beyond every
    /// limit.
    pub fn new(grid: &Grid, pupil_mm: f64, lambda_nm: f64, max_slope_mrad: f64) -> NyquistLayout {
        let s = grid.mrad_per_px();
        // lambda / p in mrad: nm / mm = 1e-6 rad.
        let lambda_over_p = lambda_nm / pupil_mm * 1e-3;
        let for_window = grid.size.saturating_add(2);
        let for_slope = length_for(2.0 * SLOPE_MARGIN * max_slope_mrad / s);
        let for_pupil = length_for(MIN_PUPIL_SAMPLES * lambda_over_p / s);
        let shortest = for_window.max(for_slope).max(for_pupil);
        let at = |period: usize| {
            // dx = lambda / (W' s): nm / mrad = 1e-6 m = 1e-3 mm.
            let dx_mm = lambda_nm * 1e-3 / (period as f64 * s);
            let half = length_for(0.5 * pupil_mm / dx_mm + 0.5);
            let side = half.saturating_mul(2).saturating_add(1);
            let q = side
                .saturating_mul(2)
                .saturating_sub(1)
                .div_ceil(period)
                .max(1);
            NyquistLayout {
                period_px: period,
                q,
                n: q.saturating_mul(period),
                dx_mm,
                half,
            }
        };
        let wild = NyquistLayout {
            period_px: usize::MAX,
            q: 1,
            n: usize::MAX,
            dx_mm: 0.0,
            half: 0,
        };
        // A period no 32-bit FFT could reach stands for "beyond every limit".
        if shortest > u32::MAX as usize || !(lambda_over_p.is_finite() && lambda_over_p > 0.0) {
            return wild;
        }
        let first = at(shortest);
        if first.n > u32::MAX as usize {
            return wild;
        }
        let longest = shortest + length_for(PERIOD_SEARCH * shortest as f64);
        (shortest..=longest)
            .map(at)
            .filter(|l| l.n % 2 == 0 && next_smooth(l.n) == Some(l.n))
            .min_by_key(|l| l.n)
            .unwrap_or(first)
    }

    /// Pupil samples per side.
    pub fn side(&self) -> usize {
        2 * self.half + 1
    }
}

/// The pixel integral along one axis: from `n` real samples of a band-limited periodic line
/// (in FFT order) to the mean over each pixel of the window, times `q`.
struct AxisIntegral {
    n: usize,
    period: usize,
    size: usize,
    /// Harmonics `0 .. band` can be non-zero (`band = side`, at most `n / 2 + 1`).
    band: usize,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    /// `sinc(m / W')` for `m < band`.
    transfer: Vec<f64>,
}

/// Buffers for [`AxisIntegral::apply`], one set per thread.
struct AxisScratch {
    spectrum: Vec<Complex64>,
    r2c: Vec<Complex64>,
    folded: Vec<Complex64>,
    half: Vec<Complex64>,
    line: Vec<f64>,
    c2r: Vec<Complex64>,
}

impl AxisIntegral {
    fn new(layout: &NyquistLayout, size: usize, planner: &mut RealFftPlanner<f64>) -> Self {
        let n = layout.n;
        let period = layout.period_px;
        let band = layout.side().min(n / 2 + 1);
        let transfer = (0..band)
            .map(|m| {
                let x = std::f64::consts::PI * m as f64 / period as f64;
                if m == 0 {
                    1.0
                } else {
                    x.sin() / x
                }
            })
            .collect();
        AxisIntegral {
            n,
            period,
            size,
            band,
            r2c: planner.plan_fft_forward(n),
            c2r: planner.plan_fft_inverse(period),
            transfer,
        }
    }

    fn scratch(&self) -> AxisScratch {
        AxisScratch {
            spectrum: self.r2c.make_output_vec(),
            r2c: self.r2c.make_scratch_vec(),
            folded: vec![Complex64::new(0.0, 0.0); self.period],
            half: self.c2r.make_input_vec(),
            line: self.c2r.make_output_vec(),
            c2r: self.c2r.make_scratch_vec(),
        }
    }

    /// Writes the window's `size` pixel values for the line `samples` (destroyed) into `out`;
    /// `out[r]` is image offset `r - size / 2`.
    fn apply(&self, samples: &mut [f64], s: &mut AxisScratch, out: &mut [f64]) {
        self.r2c
            .process_with_scratch(samples, &mut s.spectrum, &mut s.r2c)
            .expect("buffer lengths from the plan");
        let w = self.period;
        let band = self.band;
        // The harmonics times the pixel's transfer function, in place.
        for (v, t) in s.spectrum[..band].iter_mut().zip(&self.transfer) {
            *v *= *t;
        }
        // Harmonic m lands in bin m mod W'; its conjugate -m in bin -m mod W' (m = 0 once,
        // and the Nyquist harmonic m = n / 2 of an even length is its own conjugate).
        s.folded.fill(Complex64::new(0.0, 0.0));
        for chunk in s.spectrum[..band].chunks(w) {
            for (f, v) in s.folded.iter_mut().zip(chunk) {
                *f += *v;
            }
        }
        let conj_end = if 2 * (band - 1) == self.n {
            band - 1
        } else {
            band
        };
        // Bins of -m for m = 1, 2, ...: W' - 1, W' - 2, ..., 0, then W' - 1 again.
        for chunk in s.spectrum[1..conj_end].chunks(w) {
            for (f, v) in s.folded.iter_mut().rev().zip(chunk) {
                *f += v.conj();
            }
        }
        // The pixel means are the forward W'-point transform of the folded harmonics, real
        // by their symmetry: the inverse real transform of their conjugates.
        for (h, f) in s.half.iter_mut().zip(&s.folded) {
            *h = f.conj();
        }
        s.half[0].im = 0.0;
        if w.is_multiple_of(2) {
            s.half[w / 2].im = 0.0;
        }
        self.c2r
            .process_with_scratch(&mut s.half, &mut s.line, &mut s.c2r)
            .expect("buffer lengths from the plan, real ends");
        // 1 / M for the harmonics, times q for the units of a sum of q samples.
        let scale = 1.0 / w as f64;
        // Offsets -size/2 .. -1 are the period's last bins, 0 .. size/2 its first.
        let h = self.size / 2;
        let (neg, pos) = out.split_at_mut(h);
        for (o, v) in neg.iter_mut().zip(&s.line[w - h..]) {
            *o = v * scale;
        }
        for (o, v) in pos.iter_mut().zip(&s.line[..=h]) {
            *o = v * scale;
        }
    }
}

/// The wave engine of one wavefront at one wavelength on one output grid: pupil samples and
/// plans made once, reused for every vergence.
pub struct NyquistEngine {
    layout: NyquistLayout,
    grid: Grid,
    pupil: PupilField,
    fft: Arc<dyn Fft<f64>>,
    axis: AxisIntegral,
}

impl std::fmt::Debug for NyquistEngine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NyquistEngine")
            .field("layout", &self.layout)
            .field("grid", &self.grid)
            .finish()
    }
}

impl NyquistEngine {
    /// An engine for `w` (the pupil it is defined on) at `lambda_nm`, Stiles-Crawford `rho`
    /// (`mm^-2`, 0 = off), able to compute every vergence in `v_d` without aliasing, with an
    /// FFT no longer than `limit`.
    pub fn new(
        w: &Wavefront,
        lambda_nm: f64,
        rho: f64,
        grid: Grid,
        v_d: &[f64],
        limit: usize,
    ) -> Result<NyquistEngine, ComputeError> {
        let layout = NyquistLayout::new(
            &grid,
            w.pupil_diameter_mm(),
            lambda_nm,
            crate::psf::fourier::max_slope_mrad(w, v_d),
        );
        if layout.n > limit {
            return Err(ComputeError::Undersampled {
                needed: layout.n,
                limit,
            });
        }
        Ok(Self::with_layout(
            w,
            w.pupil_diameter_mm(),
            lambda_nm,
            rho,
            grid,
            layout,
        ))
    }

    /// An engine on a given layout whose pupil is a disk of `aperture_mm` over which `w` is
    /// evaluated as given.
    pub(crate) fn with_layout(
        w: &Wavefront,
        aperture_mm: f64,
        lambda_nm: f64,
        rho: f64,
        grid: Grid,
        layout: NyquistLayout,
    ) -> NyquistEngine {
        let pupil = PupilField::new(w, aperture_mm, lambda_nm, rho, layout.half, layout.dx_mm);
        let fft = FftPlanner::new().plan_fft_forward(layout.n);
        let axis = AxisIntegral::new(&layout, grid.size, &mut RealFftPlanner::new());
        NyquistEngine {
            layout,
            grid,
            pupil,
            fft,
            axis,
        }
    }

    /// The sampling chosen.
    pub fn layout(&self) -> NyquistLayout {
        self.layout
    }

    /// The PSF at defocus vergence `v_d` (diopters); with `strehl`, also the resolved peak.
    pub fn compute(&self, v_d: f64, strehl: bool) -> Result<WaveOutput, ComputeError> {
        let (field, step) = self.pupil.checked_field(v_d)?;
        let n = self.layout.n;
        let side = self.layout.side();
        let h = self.layout.half;
        let size = self.grid.size;
        let zero = Complex64::new(0.0, 0.0);
        // Along x: one transform per pupil row.
        let mut rows = vec![zero; side * n];
        let fft = &self.fft;
        rows.par_chunks_mut(n).enumerate().for_each_init(
            || vec![zero; fft.get_inplace_scratch_len()],
            |scratch, (iy, row)| {
                for ix in 0..side {
                    row[(ix + n - h) % n] = field[iy * side + ix];
                }
                fft.process_with_scratch(row, scratch);
            },
        );
        // Along y per FFT column: the intensity, then its integral over each window row.
        // `by_column[kx * size + r]` is column kx integrated over output row r.
        let mut by_column = vec![0.0; n * size];
        let peaks: Vec<(f64, usize, usize)> =
            by_column
                .par_chunks_mut(size * COLUMN_BLOCK)
                .enumerate()
                .map_init(
                    || {
                        (
                            vec![vec![zero; n]; COLUMN_BLOCK],
                            vec![zero; fft.get_inplace_scratch_len()],
                            vec![0.0; n],
                            self.axis.scratch(),
                        )
                    },
                    |(cols, scratch, line, axis), (b, out)| {
                        let kx0 = b * COLUMN_BLOCK;
                        let count = out.len() / size;
                        for c in cols.iter_mut().take(count) {
                            c.iter_mut().for_each(|v| *v = zero);
                        }
                        for iy in 0..side {
                            let src = &rows[iy * n + kx0..iy * n + kx0 + count];
                            let at = (iy + n - h) % n;
                            for (c, v) in cols.iter_mut().zip(src) {
                                c[at] = *v;
                            }
                        }
                        let mut peak = (f64::MIN, 0, 0);
                        for (i, c) in cols.iter_mut().take(count).enumerate() {
                            fft.process_with_scratch(c, scratch);
                            for (l, v) in line.iter_mut().zip(c.iter()) {
                                *l = v.norm_sqr();
                            }
                            if strehl {
                                let (ky, &v) = line
                                    .iter()
                                    .enumerate()
                                    .fold((0, &f64::MIN), |a, b| if b.1 > a.1 { b } else { a });
                                if v > peak.0 {
                                    peak = (v, kx0 + i, ky);
                                }
                            }
                            self.axis
                                .apply(line, axis, &mut out[i * size..(i + 1) * size]);
                        }
                        peak
                    },
                )
                .collect();
        drop(rows);
        // Along x for each window row.
        let mut data = vec![0.0; size * size];
        data.par_chunks_mut(size).enumerate().for_each_init(
            || (vec![0.0; n], self.axis.scratch()),
            |(line, axis), (r, out)| {
                for (kx, l) in line.iter_mut().enumerate() {
                    *l = by_column[kx * size + r];
                }
                self.axis.apply(line, axis, out);
            },
        );
        // Exact integrals of a non-negative intensity; rounding may leave -1e-20.
        data.iter_mut().for_each(|v| *v = v.max(0.0));
        let peak = strehl.then(|| {
            let (best, kx, ky) =
                peaks
                    .iter()
                    .copied()
                    .fold((f64::MIN, 0, 0), |a, b| if b.0 > a.0 { b } else { a });
            let signed = |k: usize| {
                if k > n / 2 {
                    k as f64 - n as f64
                } else {
                    k as f64
                }
            };
            ((signed(kx), signed(ky)), best)
        });
        self.pupil.output(&field, n, self.grid, data, peak, step)
    }
}

#[cfg(test)]
#[path = "nyquist_tests.rs"]
mod tests;
