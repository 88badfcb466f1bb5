//! One eye becoming another: the wavefront of a before/after animation (an eye before
//! refractive surgery passing into the same eye after it).
//!
//! Two measurements are only comparable over one pupil and at one wavelength, so they are
//! reconciled first: both are rescaled exactly ([`crate::pupil::rescale`]) to the smaller of
//! the two measured pupils (the wavefront outside a pupil is unknown), and the second is
//! moved to the first's measurement wavelength by the chromatic eye's focus shift between the
//! two wavelengths, carried as a change of the defocus coefficient `c(2,0)`. The coefficients
//! then pass linearly from one set to the other, ANSI term by ANSI term; a term one of the
//! eyes lacks is zero there. A linear path in coefficients is a linear path in the wavefront
//! itself at every point of the pupil, and so in its RMS-squared terms, in its refraction
//! (which is linear in `c(2,m)`) and in every slope.

use crate::psf::chromatic::refraction_shift_d;
use crate::pupil::{rescale, Extrapolation, PupilError};
use crate::refraction::PowerVector;
use crate::wavefront::{Wavefront, WavefrontError};
use crate::zernike::Mode;

/// Two wavefronts that cannot be reconciled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MorphError {
    /// A rescaling failed.
    #[error(transparent)]
    Pupil(#[from] PupilError),
    /// A reconciled wavefront is not valid (a coefficient out of range).
    #[error(transparent)]
    Wavefront(#[from] WavefrontError),
    /// The position along the path is outside 0 to 1.
    #[error("morph position must be in 0 to 1, got {0}")]
    Position(f64),
}

/// Two wavefronts over one pupil, at one wavelength, with coefficient lists of one length.
#[derive(Debug, Clone, PartialEq)]
pub struct Morph {
    from: Wavefront,
    to: Wavefront,
}

/// `c` with `extra` added to term (n, m), lengthening the list as needed.
fn add_term(c: &mut Vec<f64>, n: u32, m: i32, extra: f64) {
    let j = Mode::new(n, m).expect("a valid second-order mode").ansi();
    if c.len() <= j {
        c.resize(j + 1, 0.0);
    }
    c[j] += extra;
}

impl Morph {
    /// Reconciles `from` and `to` (module docs).
    pub fn new(from: &Wavefront, to: &Wavefront) -> Result<Morph, MorphError> {
        let pupil_mm = from.pupil_diameter_mm().min(to.pupil_diameter_mm());
        let a = rescale(from, pupil_mm, Extrapolation::Refuse)?;
        let b = rescale(to, pupil_mm, Extrapolation::Refuse)?;
        let lambda = a.wavelength_nm();
        let mut cb = b.coefficients_um().to_vec();
        // The eye at the first's wavelength is refracted by this much more than at the
        // second's (negative = more myopic).
        let shift_d = refraction_shift_d(lambda, b.wavelength_nm());
        if shift_d != 0.0 {
            let (_, c20, _) = PowerVector {
                m_d: shift_d,
                j0_d: 0.0,
                j45_d: 0.0,
            }
            .to_zernike_um(0.5 * pupil_mm);
            add_term(&mut cb, 2, 0, c20);
        }
        let mut ca = a.coefficients_um().to_vec();
        let len = ca.len().max(cb.len());
        ca.resize(len, 0.0);
        cb.resize(len, 0.0);
        Ok(Morph {
            from: Wavefront::new(ca, pupil_mm, lambda)?,
            to: Wavefront::new(cb, pupil_mm, lambda)?,
        })
    }

    /// The reconciled first wavefront.
    pub fn start(&self) -> &Wavefront {
        &self.from
    }

    /// The reconciled second wavefront.
    pub fn end(&self) -> &Wavefront {
        &self.to
    }

    /// The wavefront a fraction `t` (0 to 1) of the way from the first to the second.
    pub fn at(&self, t: f64) -> Result<Wavefront, MorphError> {
        if !(0.0..=1.0).contains(&t) {
            return Err(MorphError::Position(t));
        }
        let c = self
            .from
            .coefficients_um()
            .iter()
            .zip(self.to.coefficients_um())
            .map(|(a, b)| a + t * (b - a))
            .collect();
        Ok(Wavefront::new(
            c,
            self.from.pupil_diameter_mm(),
            self.from.wavelength_nm(),
        )?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::refraction::RefractionMethod;

    fn wavefront(c: &[(u32, i32, f64)], pupil_mm: f64, nm: f64) -> Wavefront {
        let mut v = Vec::new();
        for &(n, m, x) in c {
            add_term(&mut v, n, m, x);
        }
        Wavefront::new(v, pupil_mm, nm).unwrap()
    }

    #[test]
    fn the_ends_are_the_reconciled_eyes_and_the_middle_is_halfway() {
        let a = wavefront(&[(2, 0, 1.0), (3, 1, 0.2)], 6.0, 555.0);
        let b = wavefront(&[(2, 0, -0.5), (4, 0, 0.1)], 6.0, 555.0);
        let m = Morph::new(&a, &b).unwrap();
        assert_eq!(
            m.at(0.0).unwrap().coefficient_of(Mode::new(3, 1).unwrap()),
            0.2
        );
        let mid = m.at(0.5).unwrap();
        assert!((mid.coefficient_of(Mode::new(2, 0).unwrap()) - 0.25).abs() < 1e-12);
        assert!((mid.coefficient_of(Mode::new(4, 0).unwrap()) - 0.05).abs() < 1e-12);
        // The wavefront at every point is the mean of the two.
        let (x, y) = (1.1, -0.7);
        let w = 0.5 * (m.start().value_um(x, y) + m.end().value_um(x, y));
        assert!((mid.value_um(x, y) - w).abs() < 1e-12);
        assert!(m.at(1.5).is_err());
    }

    #[test]
    fn pupils_are_reconciled_to_the_smaller_exactly() {
        let a = wavefront(&[(2, 0, 1.0), (4, 0, 0.3)], 7.0, 555.0);
        let b = wavefront(&[(2, 2, 0.4)], 5.0, 555.0);
        let m = Morph::new(&a, &b).unwrap();
        assert_eq!(m.start().pupil_diameter_mm(), 5.0);
        // The first eye's wavefront is unchanged inside the smaller pupil.
        let (x, y) = (1.2, 0.9);
        assert!((m.start().value_um(x, y) - a.value_um(x, y)).abs() < 1e-9);
    }

    #[test]
    fn wavelengths_are_reconciled_by_the_chromatic_focus_shift() {
        // The same eye measured at 840 nm and at 555 nm differs by the chromatic eye's
        // refraction between them; reconciled, the second's refraction moves by that shift.
        let a = wavefront(&[(2, 0, 0.0)], 6.0, 555.0);
        let b = wavefront(&[(2, 0, 0.0)], 6.0, 840.0);
        let m = Morph::new(&a, &b).unwrap();
        let rx = |w: &Wavefront| PowerVector::from_wavefront(w, RefractionMethod::Zernike).m_d;
        let shift = refraction_shift_d(555.0, 840.0);
        assert!(
            shift < -0.5,
            "555 nm is focused in front of 840 nm: {shift}"
        );
        assert!((rx(m.end()) - rx(&b) - shift).abs() < 1e-9);
        assert_eq!(m.end().wavelength_nm(), 555.0);
    }
}
