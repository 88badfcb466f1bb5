//! Visual image-quality metrics: the visual Strehl ratio computed in the frequency domain
//! (VSOTF), in the spatial domain (VSX), and neural sharpness (NS), after Thibos, Hong,
//! Bradley & Applegate, "Accuracy and precision of objective refraction from wavefront
//! aberrations", J Vis 2004 4(4):9.
//!
//! Definitions (`f` spatial frequency, `x` visual angle, both 2-D):
//! - `VSOTF = integral CSF_N(f) Re OTF(f) df / integral CSF_N(f) OTF_DL(f) df`, the OTF
//!   normalised to 1 at `f = 0`;
//! - `VSX = integral PSF(x) N(x - x_peak) dx / integral PSF_DL(x) N(x) dx`, with `N` the
//!   neural weighting function, the inverse Fourier transform of `CSF_N`, centred on the
//!   PSF's peak (as Thibos et al. do; the diffraction-limited PSF peaks at the origin);
//! - `NS = integral PSF(x) g(x - x_peak) dx / integral PSF_DL(x) g(x) dx`, `g` a circular
//!   Gaussian of standard deviation [`NS_SIGMA_ARCMIN`], centred the same way;
//! - the Strehl ratio, the PSF's peak over the diffraction-limited peak, comes along.
//!
//! `PSF_DL` and `OTF_DL` are those of the aberration-free eye with the same pupil (and
//! Stiles-Crawford apodization), at the same wavelength, on the same samples, so the
//! aberration-free eye scores exactly 1 on every metric. Both PSFs carry the same energy.
//!
//! The neural CSF: Thibos et al. used the interferometric (neural) contrast sensitivity of
//! Campbell & Green 1965, which vsi does not have in tabulated form. As a **stand-in** this
//! module uses the analytic achromatic CSF of Mannos & Sakrison (IEEE Trans Inf Theory 1974,
//! 20:525), `A(f) = 2.6 (0.0192 + 0.114 f) exp(-(0.114 f)^1.1)` with `f` in cycles per degree,
//! set to zero above [`NEURAL_CUTOFF_CPD`] (the foveal neural limit). It is an
//! overall (optical and neural) CSF of a typical observer, not a neural one, so the metrics'
//! absolute values differ from the published ones; their ranking of refractions is what the
//! objective refraction uses.
//!
//! Sampling: the metrics never use a caller's PSF grid; they sample the pupil function
//! themselves, finely enough that the pupil phase steps less than `pi / SLOPE_MARGIN` between
//! samples (which also makes the PSF's period hold all of its light, see
//! [`crate::psf::fourier`]), with at least `MIN_PUPIL_SAMPLES` across the pupil, and pad the
//! FFT to at least twice the sampled pupil, so that the PSF is sampled at or finer than the
//! intensity Nyquist step `lambda / (2 p)` and its DFT is the pupil's autocorrelation without
//! wrap-around: the OTF exactly. By the discrete Parseval theorem, `sum_k CSF_k Re OTF_k`
//! equals `sum_j PSF_j N_j` with `N` the inverse DFT of the sampled CSF, so every metric is a
//! dot product of the PSF with a kernel computed once, and one FFT a focus. Tilt is removed
//! (it only moves the image; VSOTF, centred at the origin, would otherwise penalise it).
//! The work is bounded: an FFT longer than [`MAX_METRIC_FFT`] is refused.

use std::sync::Arc;

use rayon::prelude::*;
use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};

use crate::psf::fourier::{max_slope_mrad, MIN_PUPIL_SAMPLES, SLOPE_MARGIN};
use crate::psf::options::Resolved;
use crate::psf::pupil_field::coverage;
use crate::psf::smooth::next_smooth;
use crate::wavefront::Wavefront;

/// Frequency above which the neural CSF is taken as zero (cycles/degree): the foveal neural
/// limit set by the cone spacing.
pub const NEURAL_CUTOFF_CPD: f64 = 60.0;
/// Mannos & Sakrison's CSF: overall gain.
const MS_GAIN: f64 = 2.6;
/// Mannos & Sakrison's CSF: the constant of the linear factor.
const MS_OFFSET: f64 = 0.0192;
/// Mannos & Sakrison's CSF: frequency scale (per cycle/degree).
const MS_SCALE_PER_CPD: f64 = 0.114;
/// Mannos & Sakrison's CSF: exponent of the exponential fall-off.
const MS_EXPONENT: f64 = 1.1;
/// Standard deviation of the neural-sharpness Gaussian (arcmin). This implementation's
/// choice: about the size of a foveal receptive-field centre.
pub const NS_SIGMA_ARCMIN: f64 = 1.0;
/// Longest FFT the metrics compute with (a 2048^2 PSF is 32 MiB a grid); steeper wavefronts
/// are refused.
pub const MAX_METRIC_FFT: usize = 2048;
/// Most focus positions one call evaluates.
pub const MAX_FOCUS_POSITIONS: usize = 401;
/// The FFT covers at least this many times the sampled pupil: the autocorrelation (the OTF)
/// is twice as wide as the pupil, so this keeps it from wrapping.
const PAD: f64 = 2.0;
/// Local maxima of the sampled PSF from which the Strehl ratio's peak is refined: the true
/// peak of an aberrated PSF may lie nearer the second brightest sample than the first.
const STREHL_CANDIDATES: usize = 3;
/// Halvings of the step when refining the intensity peak for the Strehl ratio.
const PEAK_REFINE_ROUNDS: usize = 5;
/// Degrees in a radian.
const DEG_PER_RAD: f64 = 180.0 / std::f64::consts::PI;

/// The neural contrast sensitivity at `f_cpd` cycles/degree: Mannos & Sakrison's analytic CSF,
/// the stand-in for the interferometric neural CSF (module docs), zero above
/// [`NEURAL_CUTOFF_CPD`] and for a non-finite frequency. Even in `f`; peak about 0.98 near
/// 8 c/deg.
pub fn neural_csf(f_cpd: f64) -> f64 {
    let f = f_cpd.abs();
    if !f.is_finite() || f > NEURAL_CUTOFF_CPD {
        return 0.0;
    }
    let s = MS_SCALE_PER_CPD * f;
    MS_GAIN * (MS_OFFSET + s) * (-s.powf(MS_EXPONENT)).exp()
}

/// The metrics of one PSF, each relative to the aberration-free eye (1 = diffraction
/// limited).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct VisualMetrics {
    /// Peak over the diffraction-limited peak (the peak refined between samples).
    pub strehl: f64,
    /// Visual Strehl ratio computed from the OTF.
    pub vsotf: f64,
    /// Visual Strehl ratio computed from the PSF, the neural weighting centred on the peak.
    pub vsx: f64,
    /// Neural sharpness.
    pub ns: f64,
}

/// Metrics that cannot be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VisualError {
    /// The wavefront is too steep for the largest FFT.
    #[error("visual metrics need an FFT of {needed} x {needed} for slopes of {slope_mrad:.1} mrad (limit {limit})")]
    Undersampled {
        /// FFT length needed (saturates for wild inputs).
        needed: usize,
        /// The largest allowed.
        limit: usize,
        /// The largest wavefront slope to sample (mrad).
        slope_mrad: f64,
    },
    /// More focus positions than [`MAX_FOCUS_POSITIONS`], or none.
    #[error("{0} focus positions: give 1 to {MAX_FOCUS_POSITIONS}")]
    FocusCount(usize),
    /// A vergence or wavelength that is not a finite positive number where one is needed.
    #[error("{field} = {value} is not allowed here")]
    BadValue {
        /// What the number is.
        field: &'static str,
        /// Its value.
        value: f64,
    },
}

/// Sampling factors above the defaults (tests vary them to show the metrics do not depend on
/// the samples).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Sampling {
    /// Pupil samples per the default number.
    pub pupil: f64,
    /// FFT padding per the default.
    pub pad: f64,
}

impl Default for Sampling {
    fn default() -> Self {
        Sampling {
            pupil: 1.0,
            pad: 1.0,
        }
    }
}

/// A quadratic wavefront term added for one evaluation, `xx x^2 + yy y^2 + xy x y` (um, with
/// x, y in mm, so the coefficients are in diopters): a lens or a vergence.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Quadratic {
    pub xx: f64,
    pub yy: f64,
    pub xy: f64,
}

impl Quadratic {
    /// `W_eff = W - V r^2 / 2` plus a correcting lens of power vector `(m, j0, j45)`, whose
    /// removal adds `M r^2 / 2 + J0 (x^2 - y^2) / 2 + J45 x y` (the inverse of
    /// [`crate::refraction::PowerVector::to_zernike_um`], piston dropped).
    pub fn lens_and_vergence(m_d: f64, j0_d: f64, j45_d: f64, vergence_d: f64) -> Quadratic {
        Quadratic {
            xx: 0.5 * (m_d + j0_d - vergence_d),
            yy: 0.5 * (m_d - j0_d - vergence_d),
            xy: j45_d,
        }
    }
}

/// The pupil sampled once, the FFT planned once, the kernels and the diffraction-limited
/// reference computed once; [`MetricEngine::evaluate`] then costs one FFT.
pub(crate) struct MetricEngine {
    n: usize,
    half: usize,
    dx_mm: f64,
    k_per_um: f64,
    /// `A exp(i k W)`, row = y, `(2 half + 1)^2` samples.
    base: Vec<Complex64>,
    amp_sum: f64,
    fft: Arc<dyn Fft<f64>>,
    /// Kernels indexed `[kx * n + ky]` by FFT index (origin at 0).
    neural: Vec<f64>,
    gauss: Vec<f64>,
    /// The aberration-free eye's `(sum PSF N, sum PSF g)`.
    reference: (f64, f64),
}

/// `k` as a signed FFT index.
fn signed(k: usize, n: usize) -> f64 {
    if k > n / 2 {
        k as f64 - n as f64
    } else {
        k as f64
    }
}

impl MetricEngine {
    /// The engine for `w` (tilt is removed here) at `lambda_nm` with Stiles-Crawford `rho`
    /// (`mm^-2`, 0 = off), sampled for wavefront slopes up to `slope_mrad`.
    pub fn new(
        w: &Wavefront,
        lambda_nm: f64,
        rho: f64,
        slope_mrad: f64,
        sampling: Sampling,
    ) -> Result<MetricEngine, VisualError> {
        if !(lambda_nm.is_finite() && lambda_nm > 0.0) {
            return Err(VisualError::BadValue {
                field: "wavelength_nm",
                value: lambda_nm,
            });
        }
        let pupil_mm = w.pupil_diameter_mm();
        let lambda_um = lambda_nm * 1e-3;
        // Phase step 2 pi slope dx / lambda at most pi / SLOPE_MARGIN.
        let for_slope = lambda_um / (2.0 * SLOPE_MARGIN * slope_mrad.max(0.0));
        let dx_mm = for_slope.min(pupil_mm / MIN_PUPIL_SAMPLES) / sampling.pupil;
        let refuse = |needed: usize| VisualError::Undersampled {
            needed,
            limit: MAX_METRIC_FFT,
            slope_mrad,
        };
        let half_f = (0.5 * pupil_mm / dx_mm + 0.5).ceil();
        if !(half_f.is_finite() && half_f < MAX_METRIC_FFT as f64) {
            return Err(refuse(usize::MAX));
        }
        let half = half_f as usize;
        let side = 2 * half + 1;
        let want = (PAD * sampling.pad * side as f64).ceil() as usize;
        let n = next_smooth(want).unwrap_or(usize::MAX);
        if n > MAX_METRIC_FFT {
            return Err(refuse(n));
        }
        let w = w.without_tilt();
        let k_per_um = 2.0 * std::f64::consts::PI / lambda_um;
        let radius = 0.5 * pupil_mm;
        let coord = |i: usize| (i as f64 - half as f64) * dx_mm;
        let mut base = vec![Complex64::new(0.0, 0.0); side * side];
        base.par_chunks_mut(side).enumerate().for_each_init(
            || w.evaluator(),
            |ev, (iy, row)| {
                let y = coord(iy);
                for (ix, b) in row.iter_mut().enumerate() {
                    let x = coord(ix);
                    let cov = coverage(x, y, dx_mm, radius);
                    if cov > 0.0 {
                        let a = cov
                            * crate::psf::chromatic::stiles_crawford_amplitude(rho, x * x + y * y);
                        *b = Complex64::from_polar(a, k_per_um * ev.value_um(x, y));
                    }
                }
            },
        );
        let amp_sum = base.iter().map(|b| b.norm()).sum();
        let fft = FftPlanner::new().plan_fft_forward(n);
        // Far-field step delta = lambda / (n dx) rad; the DFT's frequency step is 1 / (n
        // delta) = dx / lambda cycles/rad.
        let delta_rad = lambda_um * 1e-3 / (n as f64 * dx_mm);
        let df_cpd = 1.0 / (n as f64 * delta_rad * DEG_PER_RAD);
        let delta_arcmin = delta_rad * DEG_PER_RAD * 60.0;
        let mut neural: Vec<Complex64> = (0..n * n)
            .map(|i| {
                let f = signed(i / n, n).hypot(signed(i % n, n)) * df_cpd;
                Complex64::new(neural_csf(f), 0.0)
            })
            .collect();
        fft2_in_place(&fft, &mut neural, n);
        let neural: Vec<f64> = neural.iter().map(|c| c.re).collect();
        let two_s2 = 2.0 * NS_SIGMA_ARCMIN * NS_SIGMA_ARCMIN;
        let gauss = (0..n * n)
            .map(|i| {
                let (a, b) = (signed(i / n, n), signed(i % n, n));
                (-(a * a + b * b) * delta_arcmin * delta_arcmin / two_s2).exp()
            })
            .collect();
        let mut engine = MetricEngine {
            n,
            half,
            dx_mm,
            k_per_um,
            base,
            amp_sum,
            fft,
            neural,
            gauss,
            reference: (1.0, 1.0),
        };
        // The aberration-free eye: the amplitudes without the phase.
        let flat: Vec<Complex64> = engine
            .base
            .iter()
            .map(|b| Complex64::new(b.norm(), 0.0))
            .collect();
        // It peaks at the origin by symmetry.
        let psf = engine.psf(&flat, Quadratic::default());
        engine.reference = (
            engine.weighted(&psf, &engine.neural, (0, 0)),
            engine.weighted(&psf, &engine.gauss, (0, 0)),
        );
        Ok(engine)
    }

    fn side(&self) -> usize {
        2 * self.half + 1
    }

    /// `|FFT(field exp(i k q))|^2` indexed `[kx * n + ky]`.
    fn psf(&self, field: &[Complex64], q: Quadratic) -> Vec<f64> {
        let (n, side, h) = (self.n, self.side(), self.half);
        let coord = |i: usize| (i as f64 - h as f64) * self.dx_mm;
        let fft = &self.fft;
        let mut rows = vec![Complex64::new(0.0, 0.0); side * n];
        rows.par_chunks_mut(n).enumerate().for_each_init(
            || vec![Complex64::new(0.0, 0.0); fft.get_inplace_scratch_len()],
            |scratch, (iy, row)| {
                let y = coord(iy);
                let src = &field[iy * side..(iy + 1) * side];
                for (ix, f) in src.iter().enumerate() {
                    if *f != Complex64::new(0.0, 0.0) {
                        let x = coord(ix);
                        let phase = self.k_per_um * (q.xx * x * x + q.yy * y * y + q.xy * x * y);
                        row[(ix + n - h) % n] = f * Complex64::from_polar(1.0, phase);
                    }
                }
                fft.process_with_scratch(row, scratch);
            },
        );
        let mut psf = vec![0.0; n * n];
        psf.par_chunks_mut(n).enumerate().for_each_init(
            || {
                (
                    vec![Complex64::new(0.0, 0.0); n],
                    vec![Complex64::new(0.0, 0.0); fft.get_inplace_scratch_len()],
                )
            },
            |(buf, scratch), (kx, out)| {
                buf.iter_mut().for_each(|b| *b = Complex64::new(0.0, 0.0));
                for iy in 0..side {
                    buf[(iy + n - h) % n] = rows[iy * n + kx];
                }
                fft.process_with_scratch(buf, scratch);
                for (o, b) in out.iter_mut().zip(buf.iter()) {
                    *o = b.norm_sqr();
                }
            },
        );
        psf
    }

    /// `sum_j psf_j kernel_{j - peak}` (circular).
    fn weighted(&self, psf: &[f64], kernel: &[f64], peak: (usize, usize)) -> f64 {
        let n = self.n;
        let (px, py) = peak;
        psf.par_chunks(n)
            .enumerate()
            .map(|(kx, col)| {
                let kcol = &kernel[((kx + n - px) % n) * n..][..n];
                // ky - py wraps: split the column at py.
                let (a, b) = col.split_at(py);
                let tail: f64 = b.iter().zip(&kcol[..n - py]).map(|(p, k)| p * k).sum();
                let head: f64 = a.iter().zip(&kcol[n - py..]).map(|(p, k)| p * k).sum();
                tail + head
            })
            .sum()
    }

    /// `sum_j psf_j kernel_{j - x}` at the fractional index `x = peak + frac` (`frac` in
    /// `[-1/2, 1/2]^2`): the 3 x 3 integer shifts about `peak` interpolated by quadratic
    /// Lagrange polynomials. The weighted sum is the PSF convolved with a kernel whose
    /// spectrum stops at [`NEURAL_CUTOFF_CPD`] (or, for the Gaussian, is negligible beyond
    /// it), sampled at least twice that fast, so the interpolation is smooth.
    fn weighted_at(
        &self,
        psf: &[f64],
        kernel: &[f64],
        peak: (usize, usize),
        frac: (f64, f64),
    ) -> f64 {
        let n = self.n;
        let lagrange = |t: f64| [0.5 * t * (t - 1.0), 1.0 - t * t, 0.5 * t * (t + 1.0)];
        let (wx, wy) = (lagrange(frac.0), lagrange(frac.1));
        let mut total = 0.0;
        for (a, wa) in wx.iter().enumerate() {
            for (b, wb) in wy.iter().enumerate() {
                let w = wa * wb;
                if w != 0.0 {
                    let at = ((peak.0 + n + a - 1) % n, (peak.1 + n + b - 1) % n);
                    total += w * self.weighted(psf, kernel, at);
                }
            }
        }
        total
    }

    /// The metrics with the quadratic term `q` added to the wavefront; the Strehl ratio (a
    /// peak refined by direct transforms) only when `strehl` is asked, else NaN.
    pub fn evaluate(&self, q: Quadratic, strehl: bool) -> VisualMetrics {
        let psf = self.psf(&self.base, q);
        let peak = argmax(&psf);
        let frac = subsample_peak(&psf, self.n, peak);
        let vsotf = self.weighted(&psf, &self.neural, (0, 0)) / self.reference.0;
        let vsx = self.weighted_at(&psf, &self.neural, peak, frac) / self.reference.0;
        let ns = self.weighted_at(&psf, &self.gauss, peak, frac) / self.reference.1;
        let strehl = if strehl {
            let n = self.n;
            let field = self.field(q);
            let best = brightest_maxima(&psf, n, STREHL_CANDIDATES)
                .into_iter()
                .map(|(kx, ky)| {
                    let k = (signed(kx, n), signed(ky, n));
                    self.refine_peak(&field, k, psf[kx * n + ky])
                })
                .fold(0.0, f64::max);
            best / (self.amp_sum * self.amp_sum)
        } else {
            f64::NAN
        };
        VisualMetrics {
            strehl,
            vsotf,
            vsx,
            ns,
        }
    }

    /// The pupil samples with `q` added, row = y.
    fn field(&self, q: Quadratic) -> Vec<Complex64> {
        let side = self.side();
        let h = self.half as f64;
        let coord = |i: usize| (i as f64 - h) * self.dx_mm;
        (0..side * side)
            .map(|i| {
                let (x, y) = (coord(i % side), coord(i / side));
                let phase = self.k_per_um * (q.xx * x * x + q.yy * y * y + q.xy * x * y);
                self.base[i] * Complex64::from_polar(1.0, phase)
            })
            .collect()
    }

    /// The intensity peak of `field` near FFT index `k` (value `best` there), by direct
    /// transforms on a grid halved [`PEAK_REFINE_ROUNDS`] times from half an index.
    fn refine_peak(&self, field: &[Complex64], k: (f64, f64), best: f64) -> f64 {
        let side = self.side();
        let h = self.half as f64;
        let w = -2.0 * std::f64::consts::PI / self.n as f64;
        let direct = |kx: f64, ky: f64| -> f64 {
            let ex: Vec<Complex64> = (0..side)
                .map(|ix| Complex64::from_polar(1.0, w * (ix as f64 - h) * kx))
                .collect();
            (0..side)
                .into_par_iter()
                .map(|iy| {
                    let row = &field[iy * side..(iy + 1) * side];
                    let s: Complex64 = row.iter().zip(&ex).map(|(f, e)| f * e).sum();
                    s * Complex64::from_polar(1.0, w * (iy as f64 - h) * ky)
                })
                .sum::<Complex64>()
                .norm_sqr()
        };
        super::pupil_field::climb_to_peak(k, best, PEAK_REFINE_ROUNDS, direct)
    }
}

/// Index `(kx, ky)` of the largest sample of a `[kx * n + ky]` grid.
fn argmax(psf: &[f64]) -> (usize, usize) {
    let n = (psf.len() as f64).sqrt().round() as usize;
    let (i, _) = psf
        .iter()
        .enumerate()
        .fold((0, f64::MIN), |b, (i, &v)| if v > b.1 { (i, v) } else { b });
    (i / n, i % n)
}

/// Up to `count` local maxima of a `[kx * n + ky]` grid (samples no smaller than their eight
/// neighbours), brightest first.
fn brightest_maxima(psf: &[f64], n: usize, count: usize) -> Vec<(usize, usize)> {
    let at = |kx: usize, ky: usize| psf[(kx % n) * n + ky % n];
    let mut maxima: Vec<(f64, (usize, usize))> = Vec::new();
    for kx in 0..n {
        for ky in 0..n {
            let v = at(kx, ky);
            let local = (0..3).all(|a| {
                (0..3).all(|b| (a, b) == (1, 1) || at(kx + n + a - 1, ky + n + b - 1) <= v)
            });
            if local {
                maxima.push((v, (kx, ky)));
            }
        }
    }
    maxima.sort_by(|a, b| b.0.total_cmp(&a.0));
    maxima.into_iter().take(count).map(|m| m.1).collect()
}

/// The peak's offset from the sample `peak` (in samples, each axis in `[-1/2, 1/2]`): the
/// vertex of the parabola through the logarithms of the sample and its two neighbours along
/// that axis (exact for a Gaussian peak).
fn subsample_peak(psf: &[f64], n: usize, peak: (usize, usize)) -> (f64, f64) {
    let at = |kx: usize, ky: usize| psf[(kx % n) * n + ky % n];
    let vertex = |m: f64, c: f64, p: f64| {
        let curvature = m - 2.0 * c + p;
        if curvature < 0.0 {
            (0.5 * (m - p) / curvature).clamp(-0.5, 0.5)
        } else {
            0.0
        }
    };
    // Through the logarithms: a peak is closer to a Gaussian than to a parabola.
    let ln = |v: f64| v.max(f64::MIN_POSITIVE).ln();
    let (x, y) = peak;
    let c = ln(at(x, y));
    (
        vertex(ln(at(x + n - 1, y)), c, ln(at(x + 1, y))),
        vertex(ln(at(x, y + n - 1)), c, ln(at(x, y + 1))),
    )
}

/// In-place 2-D forward FFT of an `n x n` grid (rows, then columns).
fn fft2_in_place(fft: &Arc<dyn Fft<f64>>, a: &mut [Complex64], n: usize) {
    a.par_chunks_mut(n).for_each(|row| fft.process(row));
    let mut t = vec![Complex64::new(0.0, 0.0); n * n];
    for r in 0..n {
        for c in 0..n {
            t[c * n + r] = a[r * n + c];
        }
    }
    t.par_chunks_mut(n).for_each(|col| fft.process(col));
    for r in 0..n {
        for c in 0..n {
            a[r * n + c] = t[c * n + r];
        }
    }
}

/// The metrics of the eye in `resolved` (its pupil, wavelength and apodization; tilt removed)
/// at each defocus vergence of `vergences_d` (diopters, as [`Resolved::vergence`] gives them:
/// the effective wavefront is `W - V r^2 / 2`), all on one sampling chosen for the steepest
/// of them. At most [`MAX_FOCUS_POSITIONS`] vergences.
pub fn visual_metrics(
    resolved: &Resolved,
    vergences_d: &[f64],
) -> Result<Vec<VisualMetrics>, VisualError> {
    visual_metrics_sampled(resolved, vergences_d, Sampling::default())
}

pub(crate) fn visual_metrics_sampled(
    resolved: &Resolved,
    vergences_d: &[f64],
    sampling: Sampling,
) -> Result<Vec<VisualMetrics>, VisualError> {
    if vergences_d.is_empty() || vergences_d.len() > MAX_FOCUS_POSITIONS {
        return Err(VisualError::FocusCount(vergences_d.len()));
    }
    if let Some(&v) = vergences_d.iter().find(|v| !v.is_finite()) {
        return Err(VisualError::BadValue {
            field: "vergence_D",
            value: v,
        });
    }
    let w = resolved.wavefront.without_tilt();
    let slope = max_slope_mrad(&w, vergences_d);
    let engine = MetricEngine::new(
        &w,
        resolved.wavelength_nm,
        resolved.stiles_crawford,
        slope,
        sampling,
    )?;
    Ok(vergences_d
        .iter()
        .map(|&v| engine.evaluate(Quadratic::lens_and_vergence(0.0, 0.0, 0.0, v), true))
        .collect())
}

#[cfg(test)]
#[path = "visual_tests.rs"]
mod tests;
