//! The sampled pupil function that both Fourier engines transform.
//!
//! Samples lie on a square grid `dx` apart, centred on the pupil, `(2 half + 1)^2` of them,
//! row = y. A sample cut by the pupil edge carries the area of the square inside the disk
//! (found by sub-sampling), so the sampled aperture has the disk's area and centroid. The
//! complex pupil function at vergence `V` is `A exp(i k (W - V r^2 / 2))` with `k = 2 pi /
//! lambda`; `exp(i k W)` is the same for every vergence and the defocus factor separates into
//! a row factor and a column factor, so a new vergence costs two complex products a sample.
//!
//! `W` is sampled by rows through the wavefront's monomial form ([`CartesianPoly`]): each row
//! is a polynomial in `x` whose coefficients are found once, then Horner's scheme costs one
//! multiply-add per order a sample. Orders above [`crate::psf::poly::MAX_POLY_ORDER`] use the
//! Zernike evaluator.

use rayon::prelude::*;
use rustfft::num_complex::Complex64;

use crate::psf::chromatic::stiles_crawford_amplitude;
use crate::psf::fourier::WaveOutput;
use crate::psf::options::{ComputeError, Grid};
use crate::psf::poly::CartesianPoly;
use crate::psf::Psf;
use crate::wavefront::Wavefront;

/// Halvings of the step when refining the intensity peak by direct transforms.
const PEAK_REFINE_ROUNDS: usize = 6;
/// Sub-samples per side used for the area of pupil samples cut by the pupil edge.
const EDGE_SUPERSAMPLE: usize = 8;

/// Fraction of the square sample of side `dx` centred on `(x, y)` inside radius `r`.
pub(crate) fn coverage(x: f64, y: f64, dx: f64, r: f64) -> f64 {
    // Squared distances: this runs for every sample of every engine.
    let rc2 = x * x + y * y;
    let reach = dx * std::f64::consts::FRAC_1_SQRT_2;
    if r > reach && rc2 <= (r - reach) * (r - reach) {
        return 1.0;
    }
    if rc2 >= (r + reach) * (r + reach) {
        return 0.0;
    }
    let k = EDGE_SUPERSAMPLE;
    let mut inside = 0;
    for a in 0..k {
        for b in 0..k {
            let sx = x + dx * ((a as f64 + 0.5) / k as f64 - 0.5);
            let sy = y + dx * ((b as f64 + 0.5) / k as f64 - 0.5);
            if sx * sx + sy * sy <= r * r {
                inside += 1;
            }
        }
    }
    inside as f64 / (k * k) as f64
}

/// One wavefront's pupil function sampled for one wavelength and spacing.
#[derive(Debug, Clone)]
pub(crate) struct PupilField {
    /// Samples run from `-half` to `half` on each axis.
    pub half: usize,
    /// Sample spacing (mm).
    pub dx_mm: f64,
    /// `2 pi / lambda` (1/um).
    k_per_um: f64,
    /// Amplitude (0 outside the pupil).
    amp: Vec<f64>,
    /// `W` (um) where `amp > 0`.
    w_um: Vec<f64>,
    /// `A exp(i k W)`.
    base: Vec<Complex64>,
    /// Sum of the amplitudes: the diffraction-limited centre field.
    pub amp_sum: f64,
    /// Light through the continuous pupil, in sample units (see [`PupilField::new`]).
    pub amp2_sum: f64,
}

impl PupilField {
    /// `w` sampled over a disk of `aperture_mm` at `lambda_nm`, Stiles-Crawford `rho`
    /// (`mm^-2`, 0 = off), samples `dx_mm` apart from `-half` to `half`.
    pub fn new(
        w: &Wavefront,
        aperture_mm: f64,
        lambda_nm: f64,
        rho: f64,
        half: usize,
        dx_mm: f64,
    ) -> PupilField {
        let side = 2 * half + 1;
        let radius = 0.5 * aperture_mm;
        let k_per_um = 2.0 * std::f64::consts::PI / (lambda_nm * 1e-3);
        let poly = CartesianPoly::fit(w);
        let coord = |i: usize| (i as f64 - half as f64) * dx_mm;
        let mut amp = vec![0.0; side * side];
        let mut w_um = vec![0.0; side * side];
        let mut amp2 = vec![0.0; side];
        amp.par_chunks_mut(side)
            .zip(w_um.par_chunks_mut(side))
            .zip(amp2.par_iter_mut())
            .enumerate()
            .for_each_init(
                || w.evaluator(),
                |ev, (iy, ((a_row, w_row), a2))| {
                    let y = coord(iy);
                    let row = poly.as_ref().map(|p| p.row(y));
                    for ix in 0..side {
                        let x = coord(ix);
                        let cov = coverage(x, y, dx_mm, radius);
                        if cov > 0.0 {
                            let sc = stiles_crawford_amplitude(rho, x * x + y * y);
                            a_row[ix] = cov * sc;
                            // The light through the continuous pupil is sum(coverage x SC^2);
                            // the sampled field carries sum(amp^2), less by what the hard
                            // edge diffracts beyond the FFT period. Normalising by the former
                            // counts that light as outside the window.
                            *a2 += cov * sc * sc;
                            w_row[ix] = match &row {
                                Some(r) => r.value(x),
                                None => ev.value_um(x, y),
                            };
                        }
                    }
                },
            );
        // A sincos per sample: in parallel, as the samples above (on one thread it was a
        // tenth of the PSF phase, with the other core idle).
        let base = amp
            .par_iter()
            .zip(&w_um)
            .map(|(&a, &wv)| {
                if a > 0.0 {
                    Complex64::from_polar(a, k_per_um * wv)
                } else {
                    Complex64::new(0.0, 0.0)
                }
            })
            .collect();
        PupilField {
            half,
            dx_mm,
            k_per_um,
            amp_sum: amp.iter().sum(),
            amp2_sum: amp2.iter().sum(),
            amp,
            w_um,
            base,
        }
    }

    /// Samples per side.
    pub fn side(&self) -> usize {
        2 * self.half + 1
    }

    /// The pupil function at defocus vergence `v_d` (diopters), row = y, and its largest
    /// phase step between neighbouring samples inside the pupil (rad).
    pub fn field(&self, v_d: f64) -> (Vec<Complex64>, f64) {
        let side = self.side();
        let dx = self.dx_mm;
        let coord = |i: usize| (i as f64 - self.half as f64) * dx;
        // W_eff in um: r^2 in mm^2 times diopters is 1e-3 mm = 1 um.
        let defocus: Vec<Complex64> = (0..side)
            .map(|i| Complex64::from_polar(1.0, -0.5 * self.k_per_um * v_d * coord(i).powi(2)))
            .collect();
        let mut field = vec![Complex64::new(0.0, 0.0); side * side];
        field
            .par_chunks_mut(side)
            .enumerate()
            .for_each(|(iy, row)| {
                let base = &self.base[iy * side..(iy + 1) * side];
                let cy = defocus[iy];
                for ((f, b), cx) in row.iter_mut().zip(base).zip(&defocus) {
                    *f = b * cy * cx;
                }
            });
        (field, self.max_phase_step(v_d))
    }

    /// The largest `|phase(i + 1) - phase(i)|` between neighbours inside the pupil, with
    /// `phase = k (W - V r^2 / 2)`.
    fn max_phase_step(&self, v_d: f64) -> f64 {
        let side = self.side();
        let dx = self.dx_mm;
        let coord = |i: usize| (i as f64 - self.half as f64) * dx;
        // Along either axis the change of r^2 between samples i and i + 1 is
        // (x_{i+1}^2 - x_i^2), whichever row or column they share.
        let dr2: Vec<f64> = (0..side)
            .map(|i| coord(i + 1).powi(2) - coord(i).powi(2))
            .collect();
        let step_um = (0..side)
            .into_par_iter()
            .map(|iy| {
                let mut step: f64 = 0.0;
                for ix in 0..side {
                    let i = iy * side + ix;
                    if self.amp[i] == 0.0 {
                        continue;
                    }
                    if ix + 1 < side && self.amp[i + 1] > 0.0 {
                        let d = self.w_um[i + 1] - self.w_um[i] - 0.5 * v_d * dr2[ix];
                        step = step.max(d.abs());
                    }
                    if iy + 1 < side && self.amp[i + side] > 0.0 {
                        let d = self.w_um[i + side] - self.w_um[i] - 0.5 * v_d * dr2[iy];
                        step = step.max(d.abs());
                    }
                }
                step
            })
            .reduce(|| 0.0, f64::max);
        self.k_per_um * step_um
    }

    /// The field's transform at continuous frequency `(kx, ky)` in units of an `n`-point
    /// FFT's index, with the FFT's placement (sample `i` at position `i - half`).
    pub fn direct(&self, field: &[Complex64], n: usize, kx: f64, ky: f64) -> Complex64 {
        let side = self.side();
        let h = self.half as f64;
        let w = -2.0 * std::f64::consts::PI / n as f64;
        let ex: Vec<Complex64> = (0..side)
            .map(|ix| Complex64::from_polar(1.0, w * (ix as f64 - h) * kx))
            .collect();
        (0..side)
            .map(|iy| {
                let row = &field[iy * side..(iy + 1) * side];
                let s: Complex64 = row.iter().zip(&ex).map(|(f, e)| f * e).sum();
                s * Complex64::from_polar(1.0, w * (iy as f64 - h) * ky)
            })
            .sum()
    }

    /// [`PupilField::field`], refused when a phase step exceeds pi: the samples would alias.
    pub fn checked_field(&self, v_d: f64) -> Result<(Vec<Complex64>, f64), ComputeError> {
        let (field, step) = self.field(v_d);
        if step > std::f64::consts::PI {
            return Err(ComputeError::PhaseAliasing { step_rad: step });
        }
        Ok((field, step))
    }

    /// What both engines report of `field` (transformed with an `n`-point FFT, phase step
    /// `step`) once its intensity is integrated over the output `grid` into `data`: the PSF
    /// with the light outside its window (by Parseval, against the field's whole energy),
    /// the Strehl ratio at the centre, and with `peak` (the sampled intensity peak's frequency
    /// and value) the resolved peak's Strehl ratio. A window that holds no light is refused.
    pub fn output(
        &self,
        field: &[Complex64],
        n: usize,
        grid: Grid,
        data: Vec<f64>,
        peak: Option<((f64, f64), f64)>,
        step: f64,
    ) -> Result<WaveOutput, ComputeError> {
        let total = (n * n) as f64 * self.amp2_sum;
        let inside: f64 = data.iter().sum::<f64>().min(total);
        if inside <= 0.0 {
            return Err(ComputeError::EmptyWindow { size: grid.size });
        }
        let dl_peak = self.amp_sum * self.amp_sum;
        let centre: Complex64 = field.iter().sum();
        Ok(WaveOutput {
            psf: Psf::from_samples(grid.size, grid.arcmin_per_px, data, 1.0 - inside / total)?,
            strehl: peak.map(|(k, best)| self.refine_peak(field, n, k, best) / dl_peak),
            strehl_center: centre.norm_sqr() / dl_peak,
            max_phase_step_rad: step,
        })
    }

    /// The intensity peak near frequency `k` (FFT index units of an `n`-point FFT, value
    /// `best` there), found by direct transforms on a grid halved [`PEAK_REFINE_ROUNDS`]
    /// times from half an index.
    pub fn refine_peak(&self, field: &[Complex64], n: usize, k: (f64, f64), best: f64) -> f64 {
        climb_to_peak(k, best, PEAK_REFINE_ROUNDS, |kx, ky| {
            self.direct(field, n, kx, ky).norm_sqr()
        })
    }
}

/// The largest `value` found by a pattern search from `k` (where it is `best`): each of
/// `rounds` rounds tries the eight neighbours at the current step, moves to the best, and
/// halves the step, starting from half an index.
pub(crate) fn climb_to_peak(
    mut k: (f64, f64),
    mut best: f64,
    rounds: usize,
    mut value: impl FnMut(f64, f64) -> f64,
) -> f64 {
    let mut step = 0.5;
    for _ in 0..rounds {
        let mut next = k;
        for dy in -1..=1 {
            for dx in -1..=1 {
                if (dx, dy) == (0, 0) {
                    continue;
                }
                let t = (k.0 + step * dx as f64, k.1 + step * dy as f64);
                let v = value(t.0, t.1);
                if v > best {
                    best = v;
                    next = t;
                }
            }
        }
        k = next;
        step *= 0.5;
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_field_is_a_exp_i_k_w_eff_and_its_step_is_the_largest_neighbour_difference() {
        let c: Vec<f64> = (0..28)
            .map(|j| 0.05 * ((j * 5 % 11) as f64 - 5.0))
            .collect();
        let w = Wavefront::new(c, 5.0, 550.0).unwrap();
        let p = PupilField::new(&w, 5.0, 600.0, 0.05, 20, 0.13);
        let v = 1.7;
        let (field, step) = p.field(v);
        let k = 2.0 * std::f64::consts::PI / 0.6;
        let side = p.side();
        let mut ev = w.evaluator();
        let mut slow_step: f64 = 0.0;
        let phase = |ev: &mut crate::wavefront::WavefrontEvaluator, ix: usize, iy: usize| {
            let (x, y) = ((ix as f64 - 20.0) * 0.13, (iy as f64 - 20.0) * 0.13);
            k * (ev.value_um(x, y) - 0.5 * v * (x * x + y * y))
        };
        for iy in 0..side {
            for ix in 0..side {
                let i = iy * side + ix;
                if p.amp[i] == 0.0 {
                    assert_eq!(field[i], Complex64::new(0.0, 0.0));
                    continue;
                }
                let want = Complex64::from_polar(p.amp[i], phase(&mut ev, ix, iy));
                assert!((field[i] - want).norm() < 1e-9, "{ix},{iy}");
                if ix + 1 < side && p.amp[i + 1] > 0.0 {
                    let d = phase(&mut ev, ix + 1, iy) - phase(&mut ev, ix, iy);
                    slow_step = slow_step.max(d.abs());
                }
                if iy + 1 < side && p.amp[i + side] > 0.0 {
                    let d = phase(&mut ev, ix, iy + 1) - phase(&mut ev, ix, iy);
                    slow_step = slow_step.max(d.abs());
                }
            }
        }
        assert!(
            (step - slow_step).abs() < 1e-9 * slow_step,
            "{step} vs {slow_step}"
        );
    }

    #[test]
    fn edge_samples_carry_the_disk_area() {
        let w = Wavefront::flat(6.0, 550.0).unwrap();
        let p = PupilField::new(&w, 6.0, 550.0, 0.0, 60, 0.051);
        let area = p.amp_sum * 0.051 * 0.051;
        let disk = std::f64::consts::PI * 9.0;
        assert!((area / disk - 1.0).abs() < 2e-3, "{area} vs {disk}");
    }
}
