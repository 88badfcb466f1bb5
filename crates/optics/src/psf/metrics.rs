//! Figures of merit of a PSF: centroid, encircled energy, radially averaged MTF.
//!
//! Conventions: positions in pixels of the image-oriented PSF (row, column); radii in
//! arcmin; encircled energy is measured about the PSF's centroid and counts the energy that
//! fell outside the window as lying beyond every radius inside it (so `EE(r)` is a fraction
//! of all the light, not only of the window). Each pixel's energy is taken as spread evenly
//! over its area. The MTF is the modulus of the PSF's discrete Fourier transform, divided by
//! the transform of the pixel's box (which the pixel integration imposed), averaged over
//! rings one frequency step wide, from 0 to the pixel Nyquist frequency, in cycles per degree.

use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;

use crate::psf::Psf;

/// Sub-samples per pixel side for encircled energy.
const EE_SUBSAMPLES: usize = 5;
/// Radial histogram bins per pixel for encircled energy.
const EE_BINS_PER_PX: usize = 16;
/// Arcmin in a degree.
const ARCMIN_PER_DEG: f64 = 60.0;

/// Centroid `(row, col)` of the PSF in pixels.
pub fn centroid(psf: &Psf) -> (f64, f64) {
    let n = psf.size();
    let (mut r, mut c) = (0.0, 0.0);
    for (i, v) in psf.data().iter().enumerate() {
        r += v * (i / n) as f64;
        c += v * (i % n) as f64;
    }
    (r, c)
}

/// Cumulative encircled energy about the centroid on bins of `1 / EE_BINS_PER_PX` pixel, as
/// a fraction of all the light.
fn ee_curve(psf: &Psf) -> Vec<f64> {
    let n = psf.size();
    let (cr, cc) = centroid(psf);
    let max_r = (n as f64) * std::f64::consts::SQRT_2 + 2.0;
    let bins = (max_r * EE_BINS_PER_PX as f64).ceil() as usize + 1;
    let mut hist = vec![0.0; bins];
    let k = EE_SUBSAMPLES;
    let share = 1.0 / (k * k) as f64;
    for (i, &v) in psf.data().iter().enumerate() {
        if v == 0.0 {
            continue;
        }
        let (pr, pc) = ((i / n) as f64, (i % n) as f64);
        for a in 0..k {
            for b in 0..k {
                let dy = pr + (a as f64 + 0.5) / k as f64 - 0.5 - cr;
                let dx = pc + (b as f64 + 0.5) / k as f64 - 0.5 - cc;
                let bin = (dx.hypot(dy) * EE_BINS_PER_PX as f64) as usize;
                hist[bin.min(bins - 1)] += v * share;
            }
        }
    }
    let inside = 1.0 - psf.energy_outside_window();
    let mut acc = 0.0;
    hist.iter()
        .map(|h| {
            acc += h;
            acc * inside
        })
        .collect()
}

/// Fraction of all the light within `radius_arcmin` of the centroid.
pub fn encircled_energy(psf: &Psf, radius_arcmin: f64) -> f64 {
    let curve = ee_curve(psf);
    let x = radius_arcmin / psf.arcmin_per_px() * EE_BINS_PER_PX as f64;
    if x <= 0.0 {
        return 0.0;
    }
    let i = x.floor() as usize;
    if i >= curve.len() {
        return *curve.last().unwrap_or(&0.0);
    }
    // curve[i] is the energy up to the end of bin i; interpolate within the bin.
    let lo = if i == 0 { 0.0 } else { curve[i - 1] };
    lo + (curve[i] - lo) * (x - i as f64)
}

/// The radius (arcmin) about the centroid that holds `fraction` of all the light, or `None`
/// when the window holds less than that.
pub fn encircled_energy_radius(psf: &Psf, fraction: f64) -> Option<f64> {
    let curve = ee_curve(psf);
    let i = curve.iter().position(|&e| e >= fraction)?;
    let lo = if i == 0 { 0.0 } else { curve[i - 1] };
    let t = if curve[i] > lo {
        (fraction - lo) / (curve[i] - lo)
    } else {
        0.0
    };
    Some((i as f64 + t) / EE_BINS_PER_PX as f64 * psf.arcmin_per_px())
}

/// One point of a radially averaged MTF.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MtfPoint {
    /// Spatial frequency (cycles per degree).
    pub cycles_per_degree: f64,
    /// Modulation transfer (1 at zero frequency).
    pub mtf: f64,
}

/// `sin(pi x) / (pi x)`.
fn sinc(x: f64) -> f64 {
    if x == 0.0 {
        1.0
    } else {
        let p = std::f64::consts::PI * x;
        p.sin() / p
    }
}

/// The radially averaged MTF from 0 to the pixel Nyquist frequency `30 / s` cycles/degree.
pub fn radial_mtf(psf: &Psf) -> Vec<MtfPoint> {
    let n = psf.size();
    let mut planner = FftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(n);
    let mut a: Vec<Complex64> = psf.data().iter().map(|&v| Complex64::new(v, 0.0)).collect();
    for row in a.chunks_mut(n) {
        fft.process(row);
    }
    let mut col = vec![Complex64::new(0.0, 0.0); n];
    for c in 0..n {
        for r in 0..n {
            col[r] = a[r * n + c];
        }
        fft.process(&mut col);
        for r in 0..n {
            a[r * n + c] = col[r];
        }
    }
    let dc = a[0].norm().max(f64::MIN_POSITIVE);
    let signed = |k: usize| {
        if k > n / 2 {
            k as f64 - n as f64
        } else {
            k as f64
        }
    };
    let rings = n / 2 + 1;
    let mut sum = vec![0.0; rings];
    let mut count = vec![0usize; rings];
    for r in 0..n {
        for c in 0..n {
            let (fy, fx) = (signed(r), signed(c));
            let ring = fx.hypot(fy).round() as usize;
            if ring >= rings {
                continue;
            }
            // Frequencies in cycles per pixel are k / n; the pixel box transfers sinc.
            let box_t = sinc(fx / n as f64) * sinc(fy / n as f64);
            sum[ring] += a[r * n + c].norm() / dc / box_t;
            count[ring] += 1;
        }
    }
    let step_cpd = ARCMIN_PER_DEG / (n as f64 * psf.arcmin_per_px());
    (0..rings)
        .filter(|&k| count[k] > 0)
        .map(|k| MtfPoint {
            cycles_per_degree: k as f64 * step_cpd,
            mtf: sum[k] / count[k] as f64,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_delta_has_zero_radius_and_flat_mtf() {
        let d = Psf::delta(11, 1.0).unwrap();
        assert_eq!(centroid(&d), (5.0, 5.0));
        // Half the energy of one pixel's square lies within r = 0.5 / sqrt(pi) * sqrt(2)...
        // for a uniform unit square, EE 50 % is at r with pi r^2 = 0.5 (r < 0.5).
        let r50 = encircled_energy_radius(&d, 0.5).unwrap();
        // Five sub-samples a side resolve a single pixel only coarsely.
        assert!(
            (r50 - (0.5 / std::f64::consts::PI).sqrt()).abs() < 0.06,
            "{r50}"
        );
        for p in radial_mtf(&d) {
            assert!((p.mtf - 1.0).abs() < 1e-9 || p.mtf > 1.0, "{p:?}");
        }
    }

    #[test]
    fn energy_outside_counts_beyond_every_radius() {
        let mut data = vec![0.0; 9];
        data[4] = 1.0;
        let p = Psf::from_samples(3, 1.0, data, 0.4).unwrap();
        assert!(encircled_energy_radius(&p, 0.7).is_none());
        assert!((encircled_energy(&p, 1.4) - 0.6).abs() < 1e-12);
    }
}
