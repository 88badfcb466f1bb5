//! Correcting an eye: its best sphero-cylinder removed, or spectacles and contact lenses.
//!
//! Conventions are those of [`crate::refraction`]: a [`PowerVector`] is the refraction that
//! corrects the eye, and [`PowerVector::to_zernike_um`] gives the second-order coefficients of
//! the eye it corrects. A lens of corneal-plane power `P` in front of an eye of wavefront `W`
//! therefore leaves `W - Z(P)`: the lens's power adds to the eye's, the eye's sphero-cylinder
//! is cancelled, its higher-order aberrations stay (`docs/correction.md`).
//!
//! - [`Correction::SphCyl`] removes the eye's objective refraction over the pupil used, taken
//!   at the wavelength the eye is refracted at (the caller's, 555 nm in vsi): the eye's
//!   refraction at that wavelength is its refraction at the measurement wavelength plus the
//!   chromatic-eye shift ([`crate::psf::chromatic::refraction_shift_d`]), so that a pure sphero-cylindrical eye measured
//!   at any wavelength is exactly emmetropic at the refraction wavelength afterwards.
//! - [`Correction::Lens`] applies a prescription worn `vertex_mm` in front of the cornea (12 mm
//!   for spectacles, 0 for contact lenses). A thin lens of power `F` at distance `d` (m) acts
//!   at the cornea as `F / (1 - d F)`; a sphero-cylinder is converted per principal meridian
//!   and put back together. A reading addition adds to the sphere at the lens plane.

use crate::objective::{objective_refraction, ObjectiveMethod};
use crate::refraction::{PowerVector, SpheroCylinder};
use crate::wavefront::{Wavefront, WavefrontError};
use crate::zernike::Mode;

/// Largest |sphere| and |cylinder| of a worn prescription accepted (diopters): beyond 30 D no
/// spectacle or contact lens is made.
pub const MAX_LENS_D: f64 = 30.0;
/// Axes accepted (degrees); 180 is the same meridian as 0.
pub const AXIS_RANGE_DEG: (f64, f64) = (0.0, 180.0);
/// Vertex distances accepted (mm): 0 for a contact lens to 25 mm, beyond any spectacle frame.
pub const VERTEX_RANGE_MM: (f64, f64) = (0.0, 25.0);
/// Usual vertex distance of spectacles (mm), the distance at which a refraction is quoted.
pub const SPECTACLE_VERTEX_MM: f64 = 12.0;
/// Reading additions accepted (diopters): 0 to the 4 D of the strongest bifocal segments.
pub const ADD_RANGE_D: (f64, f64) = (0.0, 4.0);
/// Metres per millimetre, for the vertex distance in the effective-power formula.
const M_PER_MM: f64 = 1e-3;

const DEFOCUS: Mode = Mode { n: 2, m: 0 };
const ASTIG_0: Mode = Mode { n: 2, m: 2 };
const ASTIG_45: Mode = Mode { n: 2, m: -2 };

/// A correction that cannot be applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CorrectionError {
    /// A lens parameter outside its range (the field, the value and the range).
    #[error("{field} = {value} is out of range ({range})")]
    OutOfRange {
        /// The parameter: `sphere_D`, `cylinder_D`, `axis_deg`, `vertex_mm` or `add_D`.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The range it must be in, in words.
        range: String,
    },
    /// The objective refraction could not be computed.
    #[error(transparent)]
    Refraction(#[from] crate::objective::ObjectiveError),
    /// The corrected wavefront is not a wavefront (a coefficient out of range).
    #[error(transparent)]
    Wavefront(#[from] WavefrontError),
}

/// Spectacles or contact lenses as prescribed, checked ([`Lens::new`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lens {
    rx: SpheroCylinder,
    vertex_mm: f64,
    add_d: f64,
}

/// How an eye is corrected.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Correction {
    /// Uncorrected: the eye as measured.
    #[default]
    None,
    /// The eye's objective sphero-cylindrical refraction removed ([`objective_sphcyl`]).
    SphCyl,
    /// These lenses worn.
    Lens(Lens),
}

/// A correction as applied to one wavefront.
#[derive(Debug, Clone, PartialEq)]
pub struct Corrected {
    /// The wavefront with the correction (same pupil and wavelength label as the input).
    pub wavefront: Wavefront,
    /// The correction's power at the cornea (zero for [`Correction::None`]).
    pub at_cornea: PowerVector,
}

fn out_of_range(field: &'static str, value: f64, range: String) -> CorrectionError {
    CorrectionError::OutOfRange {
        field,
        value,
        range,
    }
}

fn check(field: &'static str, value: f64, lo: f64, hi: f64) -> Result<f64, CorrectionError> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(value)
    } else {
        Err(out_of_range(field, value, format!("[{lo}, {hi}]")))
    }
}

/// The effective power at the cornea (D) of a thin lens of `power_d` worn `vertex_mm` in
/// front of it: `F / (1 - d F)` with `d` in metres.
pub fn effective_power_d(power_d: f64, vertex_mm: f64) -> f64 {
    power_d / (1.0 - vertex_mm * M_PER_MM * power_d)
}

impl Lens {
    /// A prescription `rx` (either cylinder sign) worn `vertex_mm` in front of the cornea, with
    /// a reading addition `add_d`; refuses |sphere| or |cylinder| above [`MAX_LENS_D`], an axis
    /// outside [`AXIS_RANGE_DEG`], a vertex outside [`VERTEX_RANGE_MM`] and an addition
    /// outside [`ADD_RANGE_D`].
    pub fn new(rx: SpheroCylinder, vertex_mm: f64, add_d: f64) -> Result<Lens, CorrectionError> {
        check("sphere_D", rx.sphere_d, -MAX_LENS_D, MAX_LENS_D)?;
        check("cylinder_D", rx.cylinder_d, -MAX_LENS_D, MAX_LENS_D)?;
        check("axis_deg", rx.axis_deg, AXIS_RANGE_DEG.0, AXIS_RANGE_DEG.1)?;
        check("vertex_mm", vertex_mm, VERTEX_RANGE_MM.0, VERTEX_RANGE_MM.1)?;
        check("add_D", add_d, ADD_RANGE_D.0, ADD_RANGE_D.1)?;
        Ok(Lens {
            rx,
            vertex_mm,
            add_d,
        })
    }

    /// The prescription as given (at the lens plane, without the addition).
    pub fn rx(&self) -> SpheroCylinder {
        self.rx
    }

    /// Vertex distance (mm).
    pub fn vertex_mm(&self) -> f64 {
        self.vertex_mm
    }

    /// Reading addition (D).
    pub fn add_d(&self) -> f64 {
        self.add_d
    }

    /// The lens's power at the cornea, minus-cylinder form: the addition joins the sphere at
    /// the lens plane, then each principal meridian (`S` along the axis, `S + C` across it)
    /// is carried to the cornea by [`effective_power_d`].
    pub fn at_cornea(&self) -> SpheroCylinder {
        let along = self.rx.sphere_d + self.add_d;
        let across = along + self.rx.cylinder_d;
        let along_c = effective_power_d(along, self.vertex_mm);
        let across_c = effective_power_d(across, self.vertex_mm);
        SpheroCylinder {
            sphere_d: along_c,
            cylinder_d: across_c - along_c,
            axis_deg: self.rx.axis_deg,
        }
        .to_minus_cylinder()
    }
}

/// The eye's objective sphero-cylindrical refraction over the wavefront's own pupil, refracted
/// at `refract_at_nm`: the correction that maximises the visual Strehl ratio (VSOTF,
/// [`crate::objective`]). Thibos, Hong, Bradley & Applegate (J Vis 2004) found the metric
/// refractions closer to the subjective one than the minimum-RMS refraction in eyes with
/// higher-order aberrations, where the least-squares sphere is pulled by coma and spherical
/// aberration; for a pure sphero-cylindrical eye every method gives the same.
pub fn objective_sphcyl(
    wavefront: &Wavefront,
    refract_at_nm: f64,
) -> Result<PowerVector, CorrectionError> {
    Ok(objective_refraction(wavefront, refract_at_nm, ObjectiveMethod::Vsotf)?.power)
}

/// `wavefront - Z(at_cornea)`: the second-order terms of the lens taken off the eye's.
fn subtract_lens(
    wavefront: &Wavefront,
    at_cornea: PowerVector,
) -> Result<Wavefront, WavefrontError> {
    let (c2m2, c20, c22) = at_cornea.to_zernike_um(wavefront.pupil_radius_mm());
    let mut w = wavefront.clone();
    for (mode, lens_um) in [(ASTIG_45, c2m2), (DEFOCUS, c20), (ASTIG_0, c22)] {
        w = w.with_coefficient(mode.ansi(), w.coefficient_of(mode) - lens_um)?;
    }
    Ok(w)
}

impl Correction {
    /// The method's name as the command line spells it: `none`, `sphcyl` or `rx`.
    pub fn name(&self) -> &'static str {
        match self {
            Correction::None => "none",
            Correction::SphCyl => "sphcyl",
            Correction::Lens(_) => "rx",
        }
    }

    /// The correction applied to `wavefront` (the eye over the pupil used: rescale first,
    /// then correct, since a smaller pupil changes the best sphero-cylinder), the eye being
    /// refracted at `refract_at_nm` (a [`Correction::SphCyl`] leaves a pure sphero-cylindrical
    /// eye emmetropic at that wavelength; lenses do not depend on it).
    pub fn apply(
        &self,
        wavefront: &Wavefront,
        refract_at_nm: f64,
    ) -> Result<Corrected, CorrectionError> {
        let at_cornea = match self {
            Correction::None => {
                return Ok(Corrected {
                    wavefront: wavefront.clone(),
                    at_cornea: PowerVector {
                        m_d: 0.0,
                        j0_d: 0.0,
                        j45_d: 0.0,
                    },
                })
            }
            Correction::SphCyl => objective_sphcyl(wavefront, refract_at_nm)?,
            Correction::Lens(lens) => PowerVector::from_sphero_cylinder(lens.at_cornea()),
        };
        Ok(Corrected {
            wavefront: subtract_lens(wavefront, at_cornea)?,
            at_cornea,
        })
    }
}

#[cfg(test)]
#[path = "correction_tests.rs"]
mod tests;
