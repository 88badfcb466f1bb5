//! The eye's squared modulation transfer, from its sampled PSF, at any frequency.
//!
//! The PSF (pixel-integrated, as `optics::psf` computes it) is zero-padded to a power of two
//! `M` and transformed; `|OTF|^2` is divided by the pixel box's squared transfer
//! `sinc^2(kx / M) sinc^2(ky / M)` and looked up by bilinear interpolation. Only the modulus
//! is kept: the ideal observer knows the blurred templates, so the phase of the OTF (which
//! moves and reverses contrast) changes none of its decisions (module docs of the crate).

use optics::Psf;
use realfft::RealFftPlanner;
use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;

use crate::letters::{signed, sinc};

/// `|OTF|^2` of one PSF on a half-plane frequency grid.
#[derive(Debug, Clone)]
pub(crate) struct Mtf2 {
    /// Transform length.
    m: usize,
    /// Frequency step of the grid (c/deg).
    step_cpd: f64,
    /// `m` rows of `m / 2 + 1` values.
    data: Vec<f64>,
}

impl Mtf2 {
    /// The squared MTF of `psf`.
    pub(crate) fn new(psf: &Psf) -> Mtf2 {
        let s = psf.size();
        let m = s.next_power_of_two();
        let half = m / 2 + 1;
        let r2c = RealFftPlanner::<f64>::new().plan_fft_forward(m);
        let col_fft = FftPlanner::<f64>::new().plan_fft_forward(m);
        let mut rows = vec![Complex64::new(0.0, 0.0); m * half];
        let mut row_in = vec![0.0; m];
        for r in 0..s {
            row_in[..s].copy_from_slice(&psf.data()[r * s..(r + 1) * s]);
            row_in[s..].iter_mut().for_each(|v| *v = 0.0);
            r2c.process(&mut row_in, &mut rows[r * half..(r + 1) * half])
                .expect("buffer lengths match the plan");
        }
        let mut data = vec![0.0; m * half];
        let mut col = vec![Complex64::new(0.0, 0.0); m];
        for c in 0..half {
            for r in 0..m {
                col[r] = rows[r * half + c];
            }
            col_fft.process(&mut col);
            let bx = sinc(c as f64 / m as f64);
            for (r, v) in col.iter().enumerate() {
                let b = bx * sinc(signed(r, m) / m as f64);
                data[r * half + c] = v.norm_sqr() / (b * b);
            }
        }
        let deg_per_px = psf.arcmin_per_px() / 60.0;
        Mtf2 {
            m,
            step_cpd: 1.0 / (m as f64 * deg_per_px),
            data,
        }
    }

    /// Highest frequency on the grid per axis (c/deg): the PSF's Nyquist frequency.
    pub(crate) fn nyquist_cpd(&self) -> f64 {
        0.5 * self.m as f64 * self.step_cpd
    }

    /// `|OTF(fx, fy)|^2` (c/deg), 0 beyond the grid.
    pub(crate) fn at(&self, fx_cpd: f64, fy_cpd: f64) -> f64 {
        let (mut u, mut v) = (fx_cpd / self.step_cpd, fy_cpd / self.step_cpd);
        if u < 0.0 {
            u = -u;
            v = -v;
        }
        let h = (self.m / 2) as f64;
        if u > h || v.abs() > h {
            return 0.0;
        }
        let half = self.m / 2 + 1;
        let (x0, y0) = (u.floor(), v.floor());
        let (tx, ty) = (u - x0, v - y0);
        let x0 = x0 as usize;
        let x1 = (x0 + 1).min(self.m / 2);
        let row = |y: f64| (y.rem_euclid(self.m as f64)) as usize * half;
        let (r0, r1) = (row(y0), row(y0 + 1.0));
        let a = self.data[r0 + x0] * (1.0 - tx) + self.data[r0 + x1] * tx;
        let b = self.data[r1 + x0] * (1.0 - tx) + self.data[r1 + x1] * tx;
        a * (1.0 - ty) + b * ty
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pixel_integrated_gaussian_gives_its_own_transfer() {
        // A Gaussian of sigma 1 arcmin, each 0.25 arcmin pixel integrated by a fine midpoint
        // sum: the corrected MTF^2 is exp(-(2 pi sigma f)^2) of the continuous Gaussian.
        let (size, px, sigma) = (511usize, 0.25, 1.0);
        let sub = 64;
        let axis: Vec<f64> = (0..size)
            .map(|i| {
                let x0 = (i as f64 - (size / 2) as f64 - 0.5) * px;
                (0..sub)
                    .map(|k| {
                        let x = x0 + (k as f64 + 0.5) * px / sub as f64;
                        (-0.5 * (x / sigma) * (x / sigma)).exp()
                    })
                    .sum::<f64>()
            })
            .collect();
        let data: Vec<f64> = (0..size * size)
            .map(|i| axis[i / size] * axis[i % size])
            .collect();
        let m = Mtf2::new(&Psf::from_samples(size, px, data, 0.0).unwrap());
        let sigma_deg = sigma / 60.0;
        for &(fx, fy) in &[
            (0.0, 0.0),
            (10.0, 0.0),
            (-7.0, 12.0),
            (20.0, 20.0),
            (40.0, 0.0),
        ] {
            let f2 = fx * fx + fy * fy;
            let expect = (-4.0 * std::f64::consts::PI.powi(2) * sigma_deg * sigma_deg * f2).exp();
            let got = m.at(fx, fy);
            assert!(
                (got - expect).abs() < 2e-3 * expect.max(1e-3),
                "{fx},{fy}: {got} vs {expect}"
            );
        }
        assert_eq!(m.at(0.0, 200.0), 0.0);
        assert!((m.nyquist_cpd() - 120.0).abs() < 1e-9);
    }
}
