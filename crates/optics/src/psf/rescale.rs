//! Exact rescaling of a wavefront to a smaller pupil by projection.
//!
//! On a smaller disk (radius `R' < R`) a wavefront of radial order `n` is still a polynomial
//! of degree `n`, so it is exactly a Zernike series of order `n` over the new pupil. Its
//! coefficients are the inner products `c'_j = (1/pi) int W(R' u) Z_j(u) dA(u)` over the unit
//! disk (the basis is orthonormal with weight `1/pi`). The integrand is a polynomial, so a
//! product rule that is exact to its degree gives the coefficients exactly up to rounding:
//! Gauss-Legendre in the radius (with the `rho` area weight) and the trapezoid rule in the
//! angle.

use crate::wavefront::{Wavefront, WavefrontError};
use crate::zernike::Evaluator;

/// Gauss-Legendre nodes and weights on `[-1, 1]` (Newton iteration on `P_n`).
pub(crate) fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            loop {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                let dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-15 {
                    return (x, 2.0 / ((1.0 - x * x) * dp * dp));
                }
            }
        })
        .collect()
}

/// The same eye's wavefront over a smaller pupil of diameter `pupil_mm` (mm), exactly, with
/// the same number of terms and the same wavelength.
pub fn to_smaller_pupil(w: &Wavefront, pupil_mm: f64) -> Result<Wavefront, WavefrontError> {
    let count = w.coefficients_um().len();
    let new_r = 0.5 * pupil_mm;
    if count == 0 {
        return Wavefront::flat(pupil_mm, w.wavelength_nm());
    }
    let order = w.max_order() as usize;
    // Products Z_j Z_k of order <= n: radial integrand degree <= 2n + 1, angular <= 2n.
    let radial = gauss_legendre(order + 2);
    let n_theta = 2 * order + 4;
    let mut basis = Evaluator::new(count).expect("count checked in Wavefront::new");
    let mut old = w.evaluator();
    let mut z = vec![0.0; count];
    let mut c = vec![0.0; count];
    for &(t, wt) in &radial {
        let rho = 0.5 * (t + 1.0);
        // dA = rho drho dtheta; d rho = dt / 2; the basis weight is 1 / pi.
        let w_r =
            0.5 * wt * rho * 2.0 * std::f64::consts::PI / n_theta as f64 / std::f64::consts::PI;
        for k in 0..n_theta {
            let th = 2.0 * std::f64::consts::PI * k as f64 / n_theta as f64;
            let (ux, uy) = (rho * th.cos(), rho * th.sin());
            basis.values(ux, uy, &mut z);
            let value = old.value_um(new_r * ux, new_r * uy);
            for (cj, zj) in c.iter_mut().zip(&z) {
                *cj += w_r * value * zj;
            }
        }
    }
    Wavefront::new(c, pupil_mm, w.wavelength_nm())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spherical_and_defocus_follow_the_closed_form() {
        // c'(4,0) = e^4 c(4,0); c'(2,0) = e^2 (c(2,0) - sqrt(15)(1 - e^2) c(4,0)).
        let w = Wavefront::new(
            vec![
                0.0, 0.0, 0.0, 0.0, 0.7, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.25,
            ],
            6.0,
            550.0,
        )
        .unwrap();
        let s = to_smaller_pupil(&w, 4.0).unwrap();
        let e: f64 = 4.0 / 6.0;
        assert!((s.coefficient_um(12) - e.powi(4) * 0.25).abs() < 1e-13);
        let want = e * e * (0.7 - 15f64.sqrt() * (1.0 - e * e) * 0.25);
        assert!((s.coefficient_um(4) - want).abs() < 1e-13);
    }

    #[test]
    fn rescaled_wavefront_agrees_pointwise() {
        let c: Vec<f64> = (0..28)
            .map(|j| 0.1 * ((j * 7 % 11) as f64 - 5.0) / 5.0)
            .collect();
        let w = Wavefront::new(c, 6.0, 550.0).unwrap();
        let s = to_smaller_pupil(&w, 3.5).unwrap();
        for &(x, y) in &[(0.0, 0.0), (1.0, -0.5), (-1.7, 0.2), (0.3, 1.74)] {
            let a = w.value_um(x, y);
            let b = s.value_um(x, y);
            assert!((a - b).abs() < 1e-12, "({x},{y}): {a} vs {b}");
        }
    }
}
