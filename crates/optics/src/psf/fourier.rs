//! The fine-grid Fourier-optics PSF: `|FFT(A exp(i 2 pi W_eff / lambda))|^2` sampled finely
//! and summed pixel by pixel. It is the slow, obvious reference (and the benchmarks'
//! baseline) for the engine vsi renders with, [`crate::psf::nyquist`], which integrates each
//! pixel exactly from samples at the Nyquist rate; this one approximates the integral by the
//! midpoint rule on `q x q` samples a pixel, which converges to it as `q` grows.
//!
//! Sampling: an FFT of length `N` over pupil samples `dx` apart gives far-field samples
//! `delta = lambda / (N dx)` apart. vsi picks the fine spacing first, as an odd fraction
//! `delta = s / q` of the output pixel `s`, at most the intensity Nyquist step
//! `lambda / (2 p)` divided by [`NYQUIST_OVERSAMPLE`], then sets `dx = lambda / (N delta)`,
//! so the fine grid tiles every output pixel with exactly `q x q` samples centred on it, and
//! each output pixel is the box sum of its samples (the integral over its area).
//!
//! Grid growth: the FFT length is the smallest 7-smooth `N` that (a) holds the output window
//! plus one output pixel of guard each side, (b) keeps the period `N delta` at least
//! [`SLOPE_MARGIN`] times the full spread `2 max |grad W_eff|` of the rays, which is the
//! same as keeping the pupil phase step under `pi / SLOPE_MARGIN` a sample, and (c) puts at
//! least [`MIN_PUPIL_SAMPLES`] samples across the pupil. When that `N` exceeds the caller's
//! limit the engine refuses ([`ComputeError::Undersampled`]) instead of aliasing, and after
//! sampling it checks the actual phase step and refuses above `pi`.
//!
//! Orientation: with the kernel `exp(-i 2 pi x.theta / lambda)` (the forward FFT) the PSF in
//! ANSI angles `theta` is the perceived appearance of a point; image column offset `j` is
//! `theta_x = -j s` and row offset `i` is `theta_y = -i s` (`docs/optics.md` section 2).
//!
//! Cost: only the pupil's rows are transformed along x, and only the window's columns along
//! y; one plan (from a shared [`FftPlanner`]) serves every depth of a stack.

use std::sync::Arc;

use rayon::prelude::*;
use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};

use crate::psf::options::{ComputeError, Grid};
use crate::psf::pupil_field::PupilField;
use crate::psf::smooth::length_for;
pub use crate::psf::smooth::next_smooth;
use crate::psf::Psf;
use crate::wavefront::Wavefront;

/// Largest FFT length the `auto` method still computes with Fourier optics; beyond it
/// `auto` falls back to geometric rays (a 2048^2 complex grid is 64 MiB).
pub const AUTO_MAX_FFT: usize = 2048;
/// Largest FFT length the `wave` method accepts before refusing (256 MiB of grid).
pub const MAX_FFT: usize = 4096;
/// The fine far-field step is at most the intensity Nyquist step divided by this.
pub const NYQUIST_OVERSAMPLE: f64 = 1.5;
/// The FFT period covers this many times the full angular spread of the rays.
pub const SLOPE_MARGIN: f64 = 1.25;
/// Fewest pupil samples across the diameter.
pub const MIN_PUPIL_SAMPLES: f64 = 64.0;
/// Radii and angles of the polar probe grid for the largest wavefront slope.
const SLOPE_PROBE_RADII: usize = 32;
const SLOPE_PROBE_ANGLES: usize = 96;

/// Where the Fourier samples lie for one wavelength, pupil and output grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layout {
    /// FFT length.
    pub n: usize,
    /// Fine samples per output pixel and axis (odd).
    pub q: usize,
    /// Fine far-field step (mrad).
    pub fine_mrad: f64,
    /// Pupil sample spacing (mm).
    pub dx_mm: f64,
    /// Pupil samples run from `-half` to `half` on each axis.
    pub half: usize,
}

impl Layout {
    /// The layout for `grid`, a pupil of `pupil_mm`, `lambda_nm`, and rays spreading up to
    /// `max_slope_mrad` from the axis.
    pub fn new(grid: &Grid, pupil_mm: f64, lambda_nm: f64, max_slope_mrad: f64) -> Layout {
        let s = grid.mrad_per_px();
        // lambda / p in mrad: nm / mm = 1e-6 rad.
        let lambda_over_p = lambda_nm / pupil_mm * 1e-3;
        let fine_max = 0.5 * lambda_over_p / NYQUIST_OVERSAMPLE;
        let mut q = length_for(s / fine_max).max(1);
        if q.is_multiple_of(2) {
            q += 1;
        }
        let fine = s / q as f64;
        // Saturating: a wild wavelength or pupil asks for a length beyond every limit, which
        // the caller refuses; it must not wrap to a small one.
        let for_window = (grid.size + 2).saturating_mul(q);
        let for_slope = length_for(2.0 * SLOPE_MARGIN * max_slope_mrad / fine);
        let for_pupil = length_for(MIN_PUPIL_SAMPLES * lambda_over_p / fine);
        // No 7-smooth usize that large: usize::MAX stands for "beyond every limit".
        let n = next_smooth(for_window.max(for_slope).max(for_pupil)).unwrap_or(usize::MAX);
        // dx = lambda / (N delta): nm / mrad = 1e-6 m = 1e-3 mm.
        let dx_mm = lambda_nm * 1e-3 / (n as f64 * fine);
        let half = (0.5 * pupil_mm / dx_mm + 0.5).ceil() as usize;
        Layout {
            n,
            q,
            fine_mrad: fine,
            dx_mm,
            half,
        }
    }
}

/// The largest `|grad W - V x|` (mrad) over the pupil for any of the vergences `v_d`,
/// probed on a polar grid that includes the rim.
pub fn max_slope_mrad(w: &Wavefront, v_d: &[f64]) -> f64 {
    let radius = w.pupil_radius_mm();
    let poly = crate::psf::poly::CartesianPoly::fit(w);
    let mut ev = w.evaluator();
    let mut max: f64 = 0.0;
    for i in 0..=SLOPE_PROBE_RADII {
        let r = radius * i as f64 / SLOPE_PROBE_RADII as f64;
        for k in 0..SLOPE_PROBE_ANGLES {
            let t = 2.0 * std::f64::consts::PI * k as f64 / SLOPE_PROBE_ANGLES as f64;
            let (x, y) = (r * t.cos(), r * t.sin());
            let (_, gx, gy) = match &poly {
                Some(p) => p.value_and_gradient(x, y),
                None => ev.value_and_gradient(x, y),
            };
            for &v in v_d {
                max = max.max((gx - v * x).hypot(gy - v * y));
            }
        }
    }
    max
}

/// One Fourier PSF and the figures only the fine grid can give.
#[derive(Debug, Clone, PartialEq)]
pub struct WaveOutput {
    /// The PSF on the output grid.
    pub psf: Psf,
    /// Peak of the PSF over the peak of the diffraction-limited PSF of the same pupil, the
    /// peak found on the fine grid and refined by direct transforms (`None` when not asked).
    pub strehl: Option<f64>,
    /// Centre intensity over the diffraction-limited centre intensity,
    /// `|sum A e^(i phi)|^2 / (sum A)^2`.
    pub strehl_center: f64,
    /// Largest pupil phase step between neighbouring samples (rad).
    pub max_phase_step_rad: f64,
}

/// The fine-grid engine of one wavefront at one wavelength on one output grid: pupil samples
/// and FFT plan made once, reused for every vergence.
pub struct FourierEngine {
    layout: Layout,
    grid: Grid,
    fft: Arc<dyn Fft<f64>>,
    pupil: PupilField,
}

impl std::fmt::Debug for FourierEngine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FourierEngine")
            .field("layout", &self.layout)
            .field("grid", &self.grid)
            .finish()
    }
}

impl FourierEngine {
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
        planner: &mut FftPlanner<f64>,
    ) -> Result<FourierEngine, ComputeError> {
        let layout = Layout::new(
            &grid,
            w.pupil_diameter_mm(),
            lambda_nm,
            max_slope_mrad(w, v_d),
        );
        if layout.n > limit {
            return Err(ComputeError::Undersampled {
                needed: layout.n,
                limit,
            });
        }
        let aperture = w.pupil_diameter_mm();
        Ok(Self::with_layout(
            w, aperture, lambda_nm, rho, grid, layout, planner,
        ))
    }

    /// An engine on a given layout whose pupil is a disk of `aperture_mm` over which `w` is
    /// evaluated as given (tests use a smaller aperture than `w`'s own pupil).
    pub(crate) fn with_layout(
        w: &Wavefront,
        aperture_mm: f64,
        lambda_nm: f64,
        rho: f64,
        grid: Grid,
        layout: Layout,
        planner: &mut FftPlanner<f64>,
    ) -> FourierEngine {
        FourierEngine {
            fft: planner.plan_fft_forward(layout.n),
            pupil: PupilField::new(w, aperture_mm, lambda_nm, rho, layout.half, layout.dx_mm),
            layout,
            grid,
        }
    }

    /// The sampling chosen.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// The pupil field `A exp(i 2 pi (W - V r^2 / 2) / lambda)` and its largest phase step.
    #[cfg(test)]
    fn field(&self, v_d: f64) -> (Vec<Complex64>, f64) {
        self.pupil.field(v_d)
    }

    /// `|F|^2` at FFT frequency indices `kys x kxs` (row-major, rows = `kys`).
    fn intensity(&self, field: &[Complex64], kxs: &[usize], kys: &[usize]) -> Vec<f64> {
        let n = self.layout.n;
        let side = 2 * self.layout.half + 1;
        let h = self.layout.half;
        let mut rows = vec![Complex64::new(0.0, 0.0); side * n];
        let fft = &self.fft;
        rows.par_chunks_mut(n).enumerate().for_each_init(
            || vec![Complex64::new(0.0, 0.0); fft.get_inplace_scratch_len()],
            |scratch, (iy, row)| {
                for ix in 0..side {
                    row[(ix + n - h) % n] = field[iy * side + ix];
                }
                fft.process_with_scratch(row, scratch);
            },
        );
        let columns: Vec<Vec<f64>> = kxs
            .par_iter()
            .map_init(
                || {
                    (
                        vec![Complex64::new(0.0, 0.0); n],
                        vec![Complex64::new(0.0, 0.0); fft.get_inplace_scratch_len()],
                    )
                },
                |(buf, scratch), &kx| {
                    buf.iter_mut().for_each(|b| *b = Complex64::new(0.0, 0.0));
                    for iy in 0..side {
                        buf[(iy + n - h) % n] = rows[iy * n + kx];
                    }
                    fft.process_with_scratch(buf, scratch);
                    kys.iter().map(|&ky| buf[ky].norm_sqr()).collect()
                },
            )
            .collect();
        let mut out = vec![0.0; kxs.len() * kys.len()];
        for (c, col) in columns.iter().enumerate() {
            for (r, v) in col.iter().enumerate() {
                out[r * kxs.len() + c] = *v;
            }
        }
        out
    }

    /// The field's transform at continuous frequency `(kx, ky)` (in FFT index units).
    #[cfg(test)]
    fn direct(&self, field: &[Complex64], kx: f64, ky: f64) -> Complex64 {
        self.pupil.direct(field, self.layout.n, kx, ky)
    }

    /// The PSF at defocus vergence `v_d` (diopters); with `strehl`, also the resolved peak.
    pub fn compute(&self, v_d: f64, strehl: bool) -> Result<WaveOutput, ComputeError> {
        let (field, step) = self.pupil.checked_field(v_d)?;
        let n = self.layout.n;
        let q = self.layout.q;
        let size = self.grid.size;
        let fine = size * q;
        let big_h = fine / 2;
        // Fine offset f (image direction) is at frequency index -f mod N.
        let ks: Vec<usize> = (0..fine).map(|i| (n + big_h - i) % n).collect();
        let fine_i = self.intensity(&field, &ks, &ks);
        let mut data = vec![0.0; size * size];
        for (fr, row) in fine_i.chunks(fine).enumerate() {
            let out_row = &mut data[(fr / q) * size..(fr / q + 1) * size];
            for (fc, v) in row.iter().enumerate() {
                out_row[fc / q] += v;
            }
        }
        let peak = strehl.then(|| {
            let (imax, _) =
                fine_i
                    .iter()
                    .enumerate()
                    .fold((0, f64::MIN), |b, (i, &v)| if v > b.1 { (i, v) } else { b });
            let (gr, gc) = (imax / fine, imax % fine);
            let k = (big_h as f64 - gc as f64, big_h as f64 - gr as f64);
            (k, fine_i[imax])
        });
        self.pupil.output(&field, n, self.grid, data, peak, step)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn engine(w: &Wavefront, grid: Grid, planner: &mut FftPlanner<f64>) -> FourierEngine {
        FourierEngine::new(w, w.wavelength_nm(), 0.0, grid, &[0.0], MAX_FFT, planner).unwrap()
    }

    #[test]
    fn layout_of_a_wild_wavelength_or_slope_exceeds_every_limit_at_once() {
        // A wavelength of 1e300 nm or slopes of 1e300 mrad: the length saturates instead of
        // wrapping, and the limit check refuses it.
        let grid = Grid::new(31, 0.5).unwrap();
        assert!(Layout::new(&grid, 6.0, 1e300, 0.0).n > MAX_FFT);
        assert!(Layout::new(&grid, 6.0, 550.0, 1e300).n > MAX_FFT);
        assert!(Layout::new(&grid, 6.0, 550.0, f64::INFINITY).n > MAX_FFT);
        assert!(Layout::new(&grid, 1e-300, 550.0, 0.0).n > MAX_FFT);
        assert!(Layout::new(&grid, 6.0, 1e-300, 0.0).n > MAX_FFT);
    }

    #[test]
    fn parseval_holds_for_the_fft_path() {
        let w = Wavefront::new(vec![0.0, 0.0, 0.0, 0.05, 0.2, 0.0, 0.0, 0.08], 3.0, 550.0).unwrap();
        let mut planner = FftPlanner::new();
        let e = engine(&w, Grid::new(15, 0.5).unwrap(), &mut planner);
        let (field, _) = e.field(0.3);
        let all: Vec<usize> = (0..e.layout.n).collect();
        let full: f64 = e.intensity(&field, &all, &all).iter().sum();
        let pupil: f64 = field.iter().map(|f| f.norm_sqr()).sum();
        let n2 = (e.layout.n * e.layout.n) as f64;
        assert!(
            (full / (n2 * pupil) - 1.0).abs() < 1e-10,
            "{}",
            full / (n2 * pupil)
        );
    }

    #[test]
    fn fft_samples_equal_the_direct_transform() {
        let w = Wavefront::new(
            vec![0.0, 0.03, -0.02, 0.05, 0.1, 0.0, 0.0, 0.08, 0.04],
            2.0,
            550.0,
        )
        .unwrap();
        let mut planner = FftPlanner::new();
        let e = engine(&w, Grid::new(9, 0.5).unwrap(), &mut planner);
        let (field, _) = e.field(0.0);
        let n = e.layout.n;
        let kxs = [0, 3, n - 5];
        let kys = [1, n - 2];
        let fast = e.intensity(&field, &kxs, &kys);
        for (r, &ky) in kys.iter().enumerate() {
            for (c, &kx) in kxs.iter().enumerate() {
                let signed = |k: usize| {
                    if k > n / 2 {
                        k as f64 - n as f64
                    } else {
                        k as f64
                    }
                };
                let slow = e.direct(&field, signed(kx), signed(ky)).norm_sqr();
                let v = fast[r * kxs.len() + c];
                assert!((v - slow).abs() <= 1e-9 * slow.max(1.0), "{v} vs {slow}");
            }
        }
    }

    #[test]
    fn layout_tiles_pixels_exactly_and_grows_with_slope() {
        let grid = Grid::new(255, 0.5).unwrap();
        let a = Layout::new(&grid, 5.0, 470.0, 0.0);
        assert_eq!(a.q % 2, 1);
        assert!((a.fine_mrad * a.q as f64 - grid.mrad_per_px()).abs() < 1e-15);
        assert!(a.fine_mrad <= 0.5 * 470.0 / 5.0 * 1e-3 / NYQUIST_OVERSAMPLE);
        let b = Layout::new(&grid, 5.0, 470.0, 60.0);
        assert!(b.n > a.n);
        // The period covers the ray spread with margin.
        assert!(b.n as f64 * b.fine_mrad >= 2.0 * SLOPE_MARGIN * 60.0);
    }

    #[test]
    fn rescaled_pupil_psf_equals_the_psf_on_the_smaller_disk() {
        // The same eye on a 4 mm pupil: by exact rescaling of its 6 mm coefficients, and by
        // evaluating the 6 mm polynomial directly on a 4 mm aperture.
        let c: Vec<f64> = (0..15).map(|j| 0.04 * ((j * 5 % 7) as f64 - 3.0)).collect();
        let big = Wavefront::new(c, 6.0, 550.0).unwrap().without_tilt();
        let small = crate::pupil::rescale(&big, 4.0, crate::pupil::Extrapolation::Refuse).unwrap();
        let grid = Grid::new(31, 0.5).unwrap();
        let layout = Layout::new(&grid, 4.0, 550.0, max_slope_mrad(&small, &[0.0]));
        let mut planner = FftPlanner::new();
        let a = FourierEngine::with_layout(&small, 4.0, 550.0, 0.0, grid, layout, &mut planner);
        let b = FourierEngine::with_layout(&big, 4.0, 550.0, 0.0, grid, layout, &mut planner);
        let (pa, pb) = (
            a.compute(0.4, false).unwrap(),
            b.compute(0.4, false).unwrap(),
        );
        let diff = pa
            .psf
            .data()
            .iter()
            .zip(pb.psf.data())
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-10, "{diff}");
        assert!((pa.strehl_center - pb.strehl_center).abs() < 1e-10);
    }

    #[test]
    fn a_steep_wavefront_is_refused_not_aliased() {
        let mut c = vec![0.0; 5];
        c[4] = 200.0;
        let w = Wavefront::new(c, 8.0, 550.0).unwrap();
        let mut planner = FftPlanner::new();
        let r = FourierEngine::new(
            &w,
            550.0,
            0.0,
            Grid::new(101, 1.0).unwrap(),
            &[0.0],
            1024,
            &mut planner,
        );
        assert!(matches!(r, Err(ComputeError::Undersampled { .. })));
    }
}
