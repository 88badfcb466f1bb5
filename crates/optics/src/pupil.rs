//! Zernike coefficients for another pupil size, exactly.
//!
//! Over a concentric smaller pupil (ratio `e = r_new / r_old < 1`) the wavefront is a
//! polynomial of the same degree, so it has an exact Zernike expansion of the same order
//! (Schwiegerling 2002, JOSA A 19:1937; Dai 2006, JOSA A 23:539). We use the closed form of
//! Janssen & Dirksen (2006, J. Eur. Opt. Soc. 1:06004) for the radial polynomials,
//!
//! `R_n'^m(e rho) = sum_{n = m, m+2, .. n'} [R_n'^n(e) - R_n'^{n+2}(e)] R_n^m(rho)`,
//!
//! which with unit-RMS normalisation `N_n = sqrt(2(n+1)/(1+delta_m0))` gives
//! `c'(n, m) = sum_{n' >= n} c(n', m) sqrt((n'+1)/(n+1)) [R_n'^n(e) - R_n'^{n+2}(e)]`.
//! Terms of different `m` (and cosine / sine) never mix. The radial values `R_n'^k(e)` come
//! from the same recurrence as the Zernike evaluator, evaluated at `(e, 0)`.
//!
//! For `e > 1` the same formula continues the polynomial beyond the measured pupil: that is
//! extrapolation, refused unless asked for.

use crate::wavefront::{Wavefront, WavefrontError};
use crate::zernike::{term_count, Evaluator, Mode};

/// A pupil change that cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PupilError {
    /// The new diameter is not a positive finite number.
    #[error("pupil diameter must be a positive finite number of mm, got {0}")]
    BadPupil(f64),
    /// The new pupil is larger than the measured one and extrapolation was not allowed.
    #[error(
        "a {to_mm} mm pupil is larger than the measured {from_mm} mm: the aberrations outside \
         the measured pupil are unknown (allow extrapolation to continue the polynomial)"
    )]
    Extrapolation {
        /// Measured pupil diameter in mm.
        from_mm: f64,
        /// Requested pupil diameter in mm.
        to_mm: f64,
    },
    /// The rescaled wavefront is not valid (cannot happen for a valid input).
    #[error(transparent)]
    Wavefront(#[from] WavefrontError),
}

/// Whether a larger pupil than the measured one may be computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Extrapolation {
    /// Refuse a larger pupil (the default).
    #[default]
    Refuse,
    /// Continue the polynomial beyond the measured pupil (the caller should warn).
    Allow,
}

/// The same wavefront described over a concentric pupil of `pupil_diameter_mm`: identical
/// `W(x, y)` in mm coordinates inside the new pupil, with coefficients of the same order.
/// Smaller pupils are exact; a larger one needs [`Extrapolation::Allow`].
pub fn rescale(
    wavefront: &Wavefront,
    pupil_diameter_mm: f64,
    extrapolation: Extrapolation,
) -> Result<Wavefront, PupilError> {
    if !(pupil_diameter_mm.is_finite() && pupil_diameter_mm > 0.0) {
        return Err(PupilError::BadPupil(pupil_diameter_mm));
    }
    let from_mm = wavefront.pupil_diameter_mm();
    if pupil_diameter_mm > from_mm && extrapolation == Extrapolation::Refuse {
        return Err(PupilError::Extrapolation {
            from_mm,
            to_mm: pupil_diameter_mm,
        });
    }
    let e = pupil_diameter_mm / from_mm;
    let old = wavefront.coefficients_um();
    let radial = radial_table(e, wavefront.max_order());
    // c'(n, m) draws only on c(n', m) with n' >= n, whose ANSI index is larger, so a term
    // beyond the stored ones stays zero and the length is kept.
    let mut new = vec![0.0; old.len()];
    for (j, out) in new.iter_mut().enumerate() {
        let mode = Mode::from_ansi(j).expect("index checked by Wavefront");
        let n = mode.n;
        let mut sum = 0.0;
        let mut n_src = n;
        while let Some(&c) = Mode::new(n_src, mode.m)
            .ok()
            .map(|m| m.ansi())
            .and_then(|k| old.get(k))
        {
            let weight = ((n_src + 1) as f64 / (n + 1) as f64).sqrt()
                * (radial(n_src, n) - radial(n_src, n + 2));
            sum += c * weight;
            n_src += 2;
        }
        *out = sum;
    }
    Ok(Wavefront::new(
        new,
        pupil_diameter_mm,
        wavefront.wavelength_nm(),
    )?)
}

/// `R_n^k(e)` for `0 <= k`, `n <= max_order` (0 when `k > n` or `n - k` is odd), read off the
/// Zernike evaluator at `(e, 0)` where `Z_n^k = N R_n^k`.
fn radial_table(e: f64, max_order: u32) -> impl Fn(u32, u32) -> f64 {
    let count = term_count(max_order);
    let mut ev = Evaluator::new(count).expect("order checked by Wavefront");
    let mut z = vec![0.0; count];
    ev.values(e, 0.0, &mut z);
    move |n: u32, k: u32| -> f64 {
        if k > n || !(n - k).is_multiple_of(2) {
            return 0.0;
        }
        let mode = Mode { n, m: k as i32 };
        z[mode.ansi()] / mode.normalization()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::gauss_legendre;
    use std::f64::consts::PI;

    fn sample(count: usize) -> Wavefront {
        let c: Vec<f64> = (0..count)
            .map(|j| 0.2 * ((j as f64) * 1.37 + 0.4).sin())
            .collect();
        Wavefront::new(c, 6.0, 555.0).unwrap()
    }

    /// Slow reference: project the original W onto each Zernike term over the new disk,
    /// `c'_j = (1/pi) int W Z_j dA`, with a polar rule exact for the polynomial degree.
    fn projected(w: &Wavefront, new_d: f64) -> Vec<f64> {
        let count = w.coefficients_um().len();
        let order = w.max_order() as usize;
        let mut ev = Evaluator::new(count).unwrap();
        let mut z = vec![0.0; count];
        let r_new = new_d / 2.0;
        let n_theta = 4 * order + 4;
        let mut out = vec![0.0; count];
        for (t, wt) in gauss_legendre(order + 2) {
            let rho = 0.5 * (t + 1.0);
            for k in 0..n_theta {
                let th = 2.0 * PI * k as f64 / n_theta as f64;
                let (x, y) = (rho * th.cos(), rho * th.sin());
                let value = w.value_um(x * r_new, y * r_new);
                ev.values(x, y, &mut z);
                let weight = 0.5 * wt * rho * 2.0 * PI / n_theta as f64 / PI;
                for (o, zj) in out.iter_mut().zip(&z) {
                    *o += weight * value * zj;
                }
            }
        }
        out
    }

    #[test]
    fn matches_projection_on_the_smaller_disk() {
        let w = sample(term_count(8));
        for new_d in [5.0, 4.0, 2.5, 1.0] {
            let fast = rescale(&w, new_d, Extrapolation::Refuse).unwrap();
            let slow = projected(&w, new_d);
            for (j, (a, b)) in fast.coefficients_um().iter().zip(&slow).enumerate() {
                assert!((a - b).abs() < 1e-12, "d={new_d} j={j}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn the_wavefront_is_unchanged_inside_the_new_pupil() {
        let w = sample(term_count(10));
        let small = rescale(&w, 3.5, Extrapolation::Refuse).unwrap();
        for &(x, y) in &[(0.0, 0.0), (1.2, -0.7), (-1.7, 0.2), (0.3, 1.74)] {
            assert!((w.value_um(x, y) - small.value_um(x, y)).abs() < 1e-11);
        }
    }

    #[test]
    fn spherical_terms_follow_the_published_check() {
        // c'(4,0) = e^4 c(4,0); c'(2,0) = e^2 (c(2,0) - sqrt(15)(1 - e^2) c(4,0)) for W up to order 4.
        let mut c = vec![0.0; term_count(4)];
        c[4] = 0.7;
        c[12] = 0.3;
        let w = Wavefront::new(c, 6.0, 555.0).unwrap();
        let e: f64 = 4.0 / 6.0;
        let s = rescale(&w, 4.0, Extrapolation::Refuse).unwrap();
        assert!((s.coefficient_um(12) - e.powi(4) * 0.3).abs() < 1e-14);
        let c20 = e * e * (0.7 - 15f64.sqrt() * (1.0 - e * e) * 0.3);
        assert!((s.coefficient_um(4) - c20).abs() < 1e-14);
    }

    #[test]
    fn tilt_and_defocus_scale_with_the_pupil_as_powers_do() {
        // A fixed refraction over a smaller pupil: c(2,0) scales with r^2 (M unchanged).
        let mut c = vec![0.0; 6];
        c[4] = 2.0;
        c[1] = 0.5;
        let w = Wavefront::new(c, 6.0, 555.0).unwrap();
        let s = rescale(&w, 3.0, Extrapolation::Refuse).unwrap();
        assert!((s.coefficient_um(4) - 0.5).abs() < 1e-14);
        assert!((s.coefficient_um(1) - 0.25).abs() < 1e-14);
    }

    #[test]
    fn larger_pupils_are_refused_unless_allowed() {
        let w = sample(term_count(4));
        assert!(matches!(
            rescale(&w, 7.0, Extrapolation::Refuse),
            Err(PupilError::Extrapolation { .. })
        ));
        let big = rescale(&w, 7.0, Extrapolation::Allow).unwrap();
        // Continuing the polynomial: same W at the same mm point.
        assert!((big.value_um(2.0, 1.0) - w.value_um(2.0, 1.0)).abs() < 1e-11);
        // Going back down is exact.
        let back = rescale(&big, 6.0, Extrapolation::Refuse).unwrap();
        for (a, b) in back.coefficients_um().iter().zip(w.coefficients_um()) {
            assert!((a - b).abs() < 1e-12);
        }
        for bad in [0.0, -1.0, f64::NAN] {
            assert!(matches!(
                rescale(&w, bad, Extrapolation::Allow),
                Err(PupilError::BadPupil(_))
            ));
        }
    }

    proptest::proptest! {
        #[test]
        fn shrinking_in_two_steps_equals_one_step(
            seed in 0.0f64..10.0,
            d1 in 1.0f64..6.0,
            f in 0.2f64..1.0,
        ) {
            let c: Vec<f64> = (0..term_count(7)).map(|j| 0.3 * ((j as f64) * 1.1 + seed).sin()).collect();
            let w = Wavefront::new(c, 6.0, 555.0).unwrap();
            let d2 = d1 * f;
            let two = rescale(&rescale(&w, d1, Extrapolation::Refuse).unwrap(), d2, Extrapolation::Refuse).unwrap();
            let one = rescale(&w, d2, Extrapolation::Refuse).unwrap();
            for (a, b) in two.coefficients_um().iter().zip(one.coefficients_um()) {
                proptest::prop_assert!((a - b).abs() < 1e-12);
            }
        }
    }
}
