//! What a simulation is asked for, and the optics it resolves to before any picture is seen.
//!
//! Defaults: the eye's measured pupil; the eye relaxed (accommodation 0 D relative to its
//! measured state); colour, one PSF per display primary ([`RGB_WAVELENGTHS_NM`]) each with the
//! chromatic focus shift of the chromatic eye from the measurement wavelength; the automatic
//! PSF method; depth planes `1 arcmin / pupil` apart in diopters; reduced-resolution layers
//! where they change a sharp edge by at most 1 %; occluding edges matted.

use optics::correction::Correction;
use optics::psf::chromatic::{refraction_shift_d, RGB_WAVELENGTHS_NM};
use optics::psf::options::{Resolved, DEFAULT_RAYS, MAX_VERGENCE_D};
use optics::psf::{ComputeError, Method, PsfOptions, WaveEngine};
use optics::refraction::{PowerVector, RefractionMethod, SpheroCylinder};
use optics::straylight::Straylight;
use optics::Eye;

use super::SimulateError;
use crate::accommodation;

/// Wavelength of a one-channel render when none is asked for (nm): the peak of photopic
/// sensitivity, where the eye's refraction is usually quoted.
pub const MONO_WAVELENGTH_NM: f64 = 555.0;
/// Wavelength at which a fixating eye is taken to focus (nm): the peak of photopic
/// sensitivity, so an eye measured in blue light still focuses the green it sees best.
pub const FOCUS_WAVELENGTH_NM: f64 = 555.0;
/// Age assumed for the amplitude of accommodation when a fixation distance is given without
/// an age (years): 12.5 D by Hofstetter's average, a young adult's.
pub const DEFAULT_AGE_YEARS: f64 = 20.0;
/// Oldest age accepted (years).
pub const MAX_AGE_YEARS: f64 = 120.0;
/// Closest depth plane spacing accepted (diopters): finer would only multiply the work.
pub const MIN_SPACING_D: f64 = 1e-3;
/// Widest depth plane spacing accepted (diopters).
pub const MAX_SPACING_D: f64 = 10.0;
/// Most depth planes one render may use (each costs a PSF per channel and a layer). The seed
/// spacing at a 6 mm pupil gives 2063 planes from infinity to 1 cm.
pub const MAX_PLANES: usize = 2100;

/// How the eye accommodates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Accommodation {
    /// Relaxed: the state in which the eye was measured (0 D).
    Relaxed,
    /// This many diopters more than the measured state.
    Diopters(f64),
    /// Fixating an object `distance_m` away (infinite allowed) at an age (years; `None`:
    /// [`DEFAULT_AGE_YEARS`]): `A = clamp(1 / distance + M, 0, amplitude(age))`, with `M` the
    /// spherical equivalent at [`FOCUS_WAVELENGTH_NM`] over the pupil used.
    Fixate {
        /// Distance of the fixated object (m).
        distance_m: f64,
        /// Age (years).
        age_years: Option<f64>,
    },
}

/// Which wavelengths the picture is rendered at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Spectrum {
    /// One PSF per display primary (red, green, blue at [`RGB_WAVELENGTHS_NM`]).
    Rgb,
    /// One PSF for all three channels at this wavelength (nm).
    Mono(f64),
}

impl Accommodation {
    /// The accommodation a front end's settings ask for: an accommodation in diopters wins;
    /// without it a fixation distance or an age fixates (infinity when only the age is
    /// given: a hyperope accommodates what that age allows); with none of them, relaxed.
    pub fn from_settings(
        accommodation_d: Option<f64>,
        fixate_m: Option<f64>,
        age_years: Option<f64>,
    ) -> Accommodation {
        match (accommodation_d, fixate_m, age_years) {
            (Some(a), _, _) => Accommodation::Diopters(a),
            (None, None, None) => Accommodation::Relaxed,
            (None, x, age_years) => Accommodation::Fixate {
                distance_m: x.unwrap_or(f64::INFINITY),
                age_years,
            },
        }
    }
}

impl Spectrum {
    /// The spectrum a front end's settings ask for: one channel at `wavelength_nm` when
    /// given, at [`MONO_WAVELENGTH_NM`] when `mono`, colour otherwise.
    pub fn from_settings(mono: bool, wavelength_nm: Option<f64>) -> Spectrum {
        match (mono, wavelength_nm) {
            (_, Some(l)) => Spectrum::Mono(l),
            (true, None) => Spectrum::Mono(MONO_WAVELENGTH_NM),
            (false, None) => Spectrum::Rgb,
        }
    }
}

/// What a simulation is asked for. `Default` gives the documented defaults (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct SimulateOptions {
    /// Pupil diameter (mm); `None`: the measured pupil. Smaller is rescaled exactly; larger
    /// is refused.
    pub pupil_mm: Option<f64>,
    /// How the eye accommodates.
    pub accommodation: Accommodation,
    /// Colour or one wavelength.
    pub spectrum: Spectrum,
    /// PSF method.
    pub method: Method,
    /// Rays per PSF for the geometric method.
    pub rays: usize,
    /// Depth plane spacing (diopters); `None`: `1 arcmin / pupil`.
    pub spacing_d: Option<f64>,
    /// Every layer at full resolution.
    pub exact: bool,
    /// Split the pixels of occluding edges between their two surfaces.
    pub edge_matting: bool,
    /// Keep the wavefront's tilt (it only shifts the picture).
    pub keep_tilt: bool,
    /// The Fourier engine of the wave method: the default Nyquist engine, or the slow
    /// fine-grid reference that benchmarks and tests compare it with.
    pub wave_engine: WaveEngine,
    /// The eye's wide-angle scatter.
    pub straylight: StraylightChoice,
    /// Add the starburst streaks of the lens's structure ([`optics::starburst`]).
    pub starburst: bool,
    /// How the eye is corrected, applied over the pupil used before the accommodation rule
    /// (a corrected myope fixates like an emmetrope; a reading addition focuses near).
    pub correction: Correction,
}

/// Which straylight a simulation adds ([`optics::straylight`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum StraylightChoice {
    /// The eye's own ([`Eye::straylight`]), none if it has none.
    #[default]
    Eye,
    /// None.
    Off,
    /// This model.
    Model(Straylight),
}

impl Default for SimulateOptions {
    fn default() -> SimulateOptions {
        SimulateOptions {
            pupil_mm: None,
            accommodation: Accommodation::Relaxed,
            spectrum: Spectrum::Rgb,
            method: Method::Auto,
            rays: DEFAULT_RAYS,
            spacing_d: None,
            exact: false,
            edge_matting: true,
            keep_tilt: false,
            wave_engine: WaveEngine::Nyquist,
            straylight: StraylightChoice::Eye,
            starburst: false,
            correction: Correction::None,
        }
    }
}

/// One wavelength channel of the resolved optics.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelOptics {
    /// Wavelength (nm).
    pub wavelength_nm: f64,
    /// Refraction change from the measurement wavelength (diopters, negative = more myopic):
    /// the chromatic eye's focus shift, added to every plane's vergence.
    pub focus_shift_d: f64,
}

/// The optics a simulator resolved: every default filled in and every value checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Optics {
    /// The eye's name.
    pub eye: String,
    /// Pupil used (mm).
    pub pupil_mm: f64,
    /// Pupil over which the eye was measured (mm).
    pub measured_pupil_mm: f64,
    /// Wavelength of the measurement (nm).
    pub measured_wavelength_nm: f64,
    /// Accommodation used (diopters, relative to the measured state).
    pub accommodation_d: f64,
    /// Where the accommodation came from, in words.
    pub accommodation_from: String,
    /// The channels: three (R, G, B) in colour, one otherwise.
    pub channels: Vec<ChannelOptics>,
    /// Depth plane spacing (diopters).
    pub spacing_d: f64,
    /// PSF method asked for.
    pub method: Method,
    /// Rays per geometric PSF.
    pub rays: usize,
    /// Every layer at full resolution.
    pub exact: bool,
    /// Occluding edges matted.
    pub edge_matting: bool,
    /// The straylight added, if any.
    pub straylight: Option<Straylight>,
    /// The fraction of light the straylight takes from the wavefront PSF's core (0 without).
    pub scattered_fraction: f64,
    /// Starburst streaks added.
    pub starburst: bool,
    /// The correction applied, and its power at the cornea.
    pub correction: AppliedCorrection,
}

/// A correction as a simulator applied it.
#[derive(Debug, Clone, PartialEq)]
pub struct AppliedCorrection {
    /// The correction asked for (the lens as prescribed, for [`Correction::Lens`]).
    pub correction: Correction,
    /// Its power at the cornea over the pupil used, minus-cylinder form (zero when none).
    pub at_cornea: SpheroCylinder,
    /// Wavelength at which the eye was refracted (nm): [`FOCUS_WAVELENGTH_NM`].
    pub refracted_at_nm: f64,
}

/// The options checked against an eye: the public [`Optics`] and what the PSF engines need.
pub(crate) struct Resolution {
    pub optics: Optics,
    /// The eye the PSFs are computed for: the given eye over the pupil used, corrected.
    pub eye: Eye,
    pub psf_options: PsfOptions,
    pub channels: Vec<Resolved>,
}

fn setting(field: &'static str, value: f64, expected: &str) -> SimulateError {
    SimulateError::Setting {
        field,
        value,
        expected: expected.to_string(),
    }
}

/// A PSF option error in the simulator's words (the eye named where it matters).
fn from_compute(eye: &Eye, e: ComputeError) -> SimulateError {
    match e {
        ComputeError::OutOfRange {
            field,
            value,
            range,
        } => SimulateError::Setting {
            field,
            value,
            expected: format!("must be in {range}"),
        },
        ComputeError::PupilTooLarge {
            requested_mm,
            measured_mm,
        } => SimulateError::PupilTooLarge {
            eye: eye.name.clone(),
            requested_mm,
            measured_mm,
        },
        other => SimulateError::Psf(other),
    }
}

impl SimulateOptions {
    /// Checks every option against `eye` and fills in the defaults.
    pub(crate) fn resolve(&self, eye: &Eye) -> Result<Resolution, SimulateError> {
        let wavelengths: Vec<f64> = match self.spectrum {
            Spectrum::Rgb => RGB_WAVELENGTHS_NM.to_vec(),
            Spectrum::Mono(l) => vec![l],
        };
        let mut psf_options = PsfOptions {
            method: self.method,
            pupil_mm: self.pupil_mm,
            keep_tilt: self.keep_tilt,
            rays: self.rays,
            wavelength_nm: Some(wavelengths[0]),
            wave_engine: self.wave_engine,
            ..PsfOptions::default()
        };
        // Pupil, wavelength and rays first: the correction and the fixating eye's refraction
        // need the pupil. The eye is rescaled to it, then corrected there (a smaller pupil has
        // another best sphero-cylinder), and everything after sees the corrected eye at its
        // own pupil.
        let rescaled = psf_options.resolve(eye).map_err(|e| from_compute(eye, e))?;
        let pupil_mm = rescaled.wavefront.pupil_diameter_mm();
        let corrected = self
            .correction
            .apply(&rescaled.wavefront, FOCUS_WAVELENGTH_NM)?;
        let correction = AppliedCorrection {
            correction: self.correction,
            at_cornea: corrected.at_cornea.to_sphero_cylinder(),
            refracted_at_nm: FOCUS_WAVELENGTH_NM,
        };
        let measured_pupil_mm = eye.wavefront.pupil_diameter_mm();
        let eye = &Eye {
            wavefront: corrected.wavefront,
            ..eye.clone()
        };
        psf_options.pupil_mm = None;
        let relaxed = psf_options.resolve(eye).map_err(|e| from_compute(eye, e))?;
        let (accommodation_d, accommodation_from) = self.accommodation_d(eye, &relaxed)?;
        psf_options.accommodation_diopters = accommodation_d;
        let spacing_d = match self.spacing_d {
            None => crate::default_spacing_d(pupil_mm),
            Some(s) if s.is_finite() && (MIN_SPACING_D..=MAX_SPACING_D).contains(&s) => s,
            Some(s) => {
                return Err(setting(
                    "spacing_D",
                    s,
                    &format!("must be between {MIN_SPACING_D} and {MAX_SPACING_D} diopters"),
                ))
            }
        };
        let straylight = match self.straylight {
            StraylightChoice::Eye => eye.straylight,
            StraylightChoice::Off => None,
            StraylightChoice::Model(s) => Some(s),
        };
        let measured = eye.wavefront.wavelength_nm();
        let channels: Vec<Resolved> = wavelengths
            .iter()
            .map(|&l| {
                PsfOptions {
                    wavelength_nm: Some(l),
                    ..psf_options.clone()
                }
                .resolve(eye)
                .map_err(|e| from_compute(eye, e))
            })
            .collect::<Result<_, _>>()?;
        let optics = Optics {
            eye: eye.name.clone(),
            pupil_mm,
            measured_pupil_mm,
            measured_wavelength_nm: measured,
            accommodation_d,
            accommodation_from,
            channels: channels
                .iter()
                .map(|r| ChannelOptics {
                    wavelength_nm: r.wavelength_nm,
                    focus_shift_d: r.chromatic_shift_d,
                })
                .collect(),
            spacing_d,
            method: self.method,
            rays: self.rays,
            exact: self.exact,
            edge_matting: self.edge_matting,
            straylight,
            scattered_fraction: straylight.map_or(0.0, |s| s.scattered_fraction()),
            starburst: self.starburst,
            correction,
        };
        Ok(Resolution {
            optics,
            eye: eye.clone(),
            psf_options,
            channels,
        })
    }

    /// The accommodation (diopters) and where it came from.
    fn accommodation_d(
        &self,
        eye: &Eye,
        relaxed: &Resolved,
    ) -> Result<(f64, String), SimulateError> {
        let limit = format!("must be a number of diopters within +-{MAX_VERGENCE_D}");
        match self.accommodation {
            Accommodation::Relaxed => Ok((0.0, "relaxed (the measured state)".into())),
            Accommodation::Diopters(a) => {
                if a.is_finite() && a.abs() <= MAX_VERGENCE_D {
                    Ok((a, "given".into()))
                } else {
                    Err(setting("accommodation_D", a, &limit))
                }
            }
            Accommodation::Fixate {
                distance_m,
                age_years,
            } => {
                if distance_m.is_nan() || distance_m < 1.0 / MAX_VERGENCE_D {
                    return Err(setting(
                        "fixate_m",
                        distance_m,
                        &format!("must be at least {} m (or inf)", 1.0 / MAX_VERGENCE_D),
                    ));
                }
                let age = age_years.unwrap_or(DEFAULT_AGE_YEARS);
                if !(age.is_finite() && (0.0..=MAX_AGE_YEARS).contains(&age)) {
                    return Err(setting(
                        "age",
                        age,
                        &format!("must be between 0 and {MAX_AGE_YEARS} years"),
                    ));
                }
                let m_measured =
                    PowerVector::from_wavefront(&relaxed.wavefront, RefractionMethod::Zernike).m_d;
                let m = m_measured
                    + refraction_shift_d(FOCUS_WAVELENGTH_NM, eye.wavefront.wavelength_nm());
                let a = accommodation::for_fixation(distance_m, m, age);
                let age_text = match age_years {
                    Some(y) => format!("age {y}"),
                    None => format!("age not given, {DEFAULT_AGE_YEARS} assumed"),
                };
                Ok((
                    a,
                    format!(
                        "fixating {distance_m} m, {age_text} (amplitude {:.2} D; M = {m:.2} D at {FOCUS_WAVELENGTH_NM} nm)",
                        accommodation::amplitude_d(age)
                    ),
                ))
            }
        }
    }
}
