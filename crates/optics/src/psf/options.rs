//! What a PSF computation is asked for, with its documented defaults, checked before any work.
//!
//! Units: diopters for object distance and accommodation (`1/m`; 0 is infinity, negative is
//! "beyond infinity"), mm for the pupil, nm for the wavelength, arcmin per pixel for the
//! output grid, `mm^-2` for the Stiles-Crawford coefficient.

use crate::eye::Eye;
use crate::psf::chromatic;
use crate::pupil::{self, Extrapolation};
use crate::wavefront::Wavefront;

/// Largest PSF side accepted (pixels). A geometric splat keeps one `u64` grid per worker, so
/// 1023 x 1023 (8 MiB) is the ceiling that stays cheap on a small machine.
pub const MAX_SIZE: usize = 1023;
/// Largest pupil diameter accepted (mm): no human pupil exceeds it.
pub const MAX_PUPIL_MM: f64 = crate::limits::MEASURED_PUPIL_RANGE_MM.1;
/// Smallest pupil diameter accepted (mm). Smaller pupils are no eye's, and their default
/// plane spacing (1 arcmin / pupil) and diffraction spread run to absurd values that would
/// fail later in other words (a 1e-9 mm pupil asked for planes at 3e8 D).
pub const MIN_PUPIL_MM: f64 = crate::limits::MEASURED_PUPIL_RANGE_MM.0;
/// Visible range of wavelengths accepted (nm), the range the chromatic-eye formula covers.
pub const WAVELENGTH_RANGE_NM: (f64, f64) = (380.0, 780.0);
/// Largest output pixel accepted (arcmin): one degree per pixel is no longer a PSF.
pub const MAX_ARCMIN_PER_PX: f64 = 60.0;
/// Largest |vergence| accepted for object distance and accommodation (diopters): 1 cm.
pub const MAX_VERGENCE_D: f64 = 100.0;
/// Largest Stiles-Crawford coefficient accepted (`mm^-2`); measured values are 0.04..0.06.
pub const MAX_STILES_CRAWFORD: f64 = 1.0;
/// Stiles-Crawford coefficient used when apodization is switched on without a value
/// (`mm^-2`, intensity weight `10^(-rho r^2)`; `docs/optics.md` section 6).
pub const DEFAULT_STILES_CRAWFORD: f64 = 0.05;
/// Default number of geometric rays (pupil samples): 2^21, about 2 million.
pub const DEFAULT_RAYS: usize = 1 << 21;
/// Most geometric rays accepted: the slope table costs 16 bytes a ray (512 MiB at the limit).
pub const MAX_RAYS: usize = 1 << 25;
/// Relative slack when comparing a requested pupil with the measured one, so that a pupil
/// typed to the measured value's printed precision is not called an extrapolation.
const PUPIL_SLACK: f64 = 1e-9;

/// How a PSF is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Fourier optics (diffraction); refuses when the needed grid is too large.
    Wave,
    /// Geometric ray histogram (no diffraction); right for strong aberrations.
    Geometric,
    /// Fourier while its grid stays affordable, geometric beyond (see
    /// [`crate::psf::fourier::AUTO_MAX_FFT`]).
    #[default]
    Auto,
}

/// Which Fourier engine computes wave PSFs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WaveEngine {
    /// Samples at the intensity's Nyquist rate, each pixel integrated exactly
    /// ([`crate::psf::nyquist`]).
    #[default]
    Nyquist,
    /// The fine-grid midpoint sums of [`crate::psf::fourier`]: the slow reference that tests
    /// and benchmarks compare the Nyquist engine with.
    FineGrid,
}

/// The method a computation actually used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MethodUsed {
    /// Fourier optics.
    Wave,
    /// Geometric rays.
    Geometric,
}

impl std::fmt::Display for MethodUsed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            MethodUsed::Wave => "wave",
            MethodUsed::Geometric => "geometric",
        })
    }
}

/// The output sampling: an odd square of `size` pixels of `arcmin_per_px` each.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Side in pixels (odd, at most [`MAX_SIZE`]).
    pub size: usize,
    /// Angular size of one pixel (arcmin).
    pub arcmin_per_px: f64,
}

/// Everything about a PSF except the eye and the output grid.
///
/// Defaults: automatic method, object at infinity (`0 D`), no accommodation, the eye's own
/// pupil and wavelength, tilt removed, no Stiles-Crawford apodization, [`DEFAULT_RAYS`] rays.
#[derive(Debug, Clone, PartialEq)]
pub struct PsfOptions {
    /// Fourier, geometric, or automatic.
    pub method: Method,
    /// Object vergence `D` (diopters, `1/m`): 0 = infinity, 2.5 = 40 cm.
    pub object_diopters: f64,
    /// Accommodation `A` (diopters) relative to the eye's state when it was measured.
    pub accommodation_diopters: f64,
    /// Pupil diameter (mm); `None` = the measured pupil. Smaller pupils are rescaled
    /// exactly; larger ones are refused (extrapolation).
    pub pupil_mm: Option<f64>,
    /// Wavelength (nm); `None` = the measurement wavelength. Another wavelength adds the
    /// chromatic-eye defocus relative to the measurement wavelength.
    pub wavelength_nm: Option<f64>,
    /// Keep tilt (ANSI j = 1, 2), which only shifts the image; removed by default because a
    /// fixating eye re-centres it.
    pub keep_tilt: bool,
    /// Stiles-Crawford coefficient rho (`mm^-2`, intensity weight `10^(-rho r^2)`); `None`
    /// for a uniform pupil.
    pub stiles_crawford: Option<f64>,
    /// Number of geometric rays (pupil samples); ignored by the Fourier method.
    pub rays: usize,
    /// The Fourier engine used by the wave method.
    pub wave_engine: WaveEngine,
}

impl Default for PsfOptions {
    fn default() -> Self {
        PsfOptions {
            method: Method::Auto,
            object_diopters: 0.0,
            accommodation_diopters: 0.0,
            pupil_mm: None,
            wavelength_nm: None,
            keep_tilt: false,
            stiles_crawford: None,
            rays: DEFAULT_RAYS,
            wave_engine: WaveEngine::Nyquist,
        }
    }
}

/// A request that cannot be computed, or a computation that would be wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ComputeError {
    /// A numeric option outside its range (the field, the value and the range).
    #[error("{field} = {value} is out of range ({range})")]
    OutOfRange {
        /// The option.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The range it must be in.
        range: String,
    },
    /// Size even, zero or above [`MAX_SIZE`].
    #[error("size = {0} must be odd and between 1 and {MAX_SIZE}")]
    BadSize(usize),
    /// A pupil larger than the measured one.
    #[error("pupil {requested_mm} mm is larger than the measured {measured_mm} mm: extrapolating a wavefront beyond its measured pupil is refused")]
    PupilTooLarge {
        /// Pupil asked for (mm).
        requested_mm: f64,
        /// Pupil measured (mm).
        measured_mm: f64,
    },
    /// The Fourier grid the wavefront needs is larger than allowed.
    #[error("the wave method needs an FFT of {needed} x {needed} to sample this wavefront without aliasing (limit {limit}); use --method geometric or auto")]
    Undersampled {
        /// FFT length needed.
        needed: usize,
        /// The largest allowed.
        limit: usize,
    },
    /// The pupil phase was undersampled despite the grid choice (phase step in rad).
    #[error("pupil phase step {step_rad:.3} rad exceeds pi: the wave PSF would alias")]
    PhaseAliasing {
        /// Largest phase step between samples (rad).
        step_rad: f64,
    },
    /// No light reached the output window.
    #[error("no light fell inside the {size} x {size} window: enlarge it or its pixels")]
    EmptyWindow {
        /// Window side (pixels).
        size: usize,
    },
    /// An empty list of depths.
    #[error("a depth stack needs at least one depth")]
    NoDepths,
    /// The wavefront could not be rebuilt (rescaling or chromatic change).
    #[error(transparent)]
    Wavefront(#[from] crate::wavefront::WavefrontError),
    /// The pupil could not be rescaled.
    #[error(transparent)]
    Pupil(#[from] crate::pupil::PupilError),
    /// The samples did not make a PSF.
    #[error(transparent)]
    Samples(#[from] super::PsfError),
}

pub(crate) fn check_range(
    field: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    lo_open: bool,
) -> Result<f64, ComputeError> {
    let lo_ok = if lo_open { value > lo } else { value >= lo };
    if value.is_finite() && lo_ok && value <= hi {
        Ok(value)
    } else {
        let open = if lo_open { "(" } else { "[" };
        Err(ComputeError::OutOfRange {
            field,
            value,
            range: format!("{open}{lo}, {hi}]"),
        })
    }
}

impl Grid {
    /// The grid, checked: odd size up to [`MAX_SIZE`], pixel in `(0, MAX_ARCMIN_PER_PX]`.
    pub fn new(size: usize, arcmin_per_px: f64) -> Result<Grid, ComputeError> {
        if size == 0 || size.is_multiple_of(2) || size > MAX_SIZE {
            return Err(ComputeError::BadSize(size));
        }
        check_range("arcmin_per_px", arcmin_per_px, 0.0, MAX_ARCMIN_PER_PX, true)?;
        Ok(Grid {
            size,
            arcmin_per_px,
        })
    }

    /// Angular size of one pixel in mrad.
    pub fn mrad_per_px(&self) -> f64 {
        self.arcmin_per_px * MRAD_PER_ARCMIN
    }
}

/// Milliradians in one arcminute.
pub const MRAD_PER_ARCMIN: f64 = std::f64::consts::PI / (180.0 * 60.0) * 1e3;

/// The options checked against an eye and turned into what the engines need: the wavefront
/// on the pupil actually used (rescaled, tilt removed unless kept) and the vergence offsets.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    /// The wavefront over the pupil used, at the measurement's coefficients (no depth
    /// defocus, no chromatic defocus), tilt removed unless kept.
    pub wavefront: Wavefront,
    /// Wavelength used (nm).
    pub wavelength_nm: f64,
    /// Chromatic refraction change at this wavelength relative to the measurement
    /// wavelength (diopters, negative = more myopic).
    pub chromatic_shift_d: f64,
    /// Accommodation (diopters).
    pub accommodation_diopters: f64,
    /// Stiles-Crawford coefficient (`mm^-2`), 0 when off.
    pub stiles_crawford: f64,
    /// Requested method.
    pub method: Method,
    /// Geometric rays.
    pub rays: usize,
}

impl Resolved {
    /// The defocus vergence `V = D - A + dRx(lambda)` (diopters) of an object at `object_d`:
    /// the effective wavefront is `W - V r^2 / 2` and the rays land at `-grad W + x V`.
    pub fn vergence(&self, object_d: f64) -> f64 {
        object_d - self.accommodation_diopters + self.chromatic_shift_d
    }
}

impl PsfOptions {
    /// Checks every option against `eye` and resolves the defaults.
    pub fn resolve(&self, eye: &Eye) -> Result<Resolved, ComputeError> {
        let measured = &eye.wavefront;
        let (lo, hi) = WAVELENGTH_RANGE_NM;
        check_range(
            "object_D",
            self.object_diopters,
            -MAX_VERGENCE_D,
            MAX_VERGENCE_D,
            false,
        )?;
        check_range(
            "accommodation_D",
            self.accommodation_diopters,
            -MAX_VERGENCE_D,
            MAX_VERGENCE_D,
            false,
        )?;
        let wavelength_nm = match self.wavelength_nm {
            Some(l) => check_range("wavelength_nm", l, lo, hi, false)?,
            None => measured.wavelength_nm(),
        };
        let stiles_crawford = match self.stiles_crawford {
            Some(rho) => check_range("stiles_crawford", rho, 0.0, MAX_STILES_CRAWFORD, false)?,
            None => 0.0,
        };
        if self.rays == 0 || self.rays > MAX_RAYS {
            return Err(ComputeError::OutOfRange {
                field: "rays",
                value: self.rays as f64,
                range: format!("[1, {MAX_RAYS}]"),
            });
        }
        let measured_mm = measured.pupil_diameter_mm();
        let wavefront = match self.pupil_mm {
            Some(p) => {
                check_range("pupil_mm", p, MIN_PUPIL_MM, MAX_PUPIL_MM, false)?;
                if p > measured_mm * (1.0 + PUPIL_SLACK) {
                    return Err(ComputeError::PupilTooLarge {
                        requested_mm: p,
                        measured_mm,
                    });
                }
                if p < measured_mm * (1.0 - PUPIL_SLACK) {
                    pupil::rescale(measured, p, Extrapolation::Refuse)?
                } else {
                    measured.clone()
                }
            }
            None => {
                check_range("pupil_mm", measured_mm, 0.0, MAX_PUPIL_MM, true)?;
                measured.clone()
            }
        };
        let wavefront = if self.keep_tilt {
            wavefront
        } else {
            wavefront.without_tilt()
        };
        let chromatic_shift_d =
            chromatic::refraction_shift_d(wavelength_nm, measured.wavelength_nm());
        Ok(Resolved {
            wavefront,
            wavelength_nm,
            chromatic_shift_d,
            accommodation_diopters: self.accommodation_diopters,
            stiles_crawford,
            method: self.method,
            rays: self.rays,
        })
    }
}
