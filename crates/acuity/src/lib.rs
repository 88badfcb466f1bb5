//! Predicted letter acuity from an eye's wavefront: a computational observer reading the ten
//! Sloan letters of the ETDRS chart, in the manner of Watson & Ahumada (J Vis 2008 8(4):17).
//!
//! # The model
//!
//! 1. **Letters.** The Sloan letters C D H K N O R S V Z (`chart::Sloan`), a letter of logMAR
//!    `L` being `5 * 10^L` arcmin tall with strokes a fifth of that, dark on a white field at
//!    Weber contrast `c` ([`AcuityOptions::contrast`]; 1 = black ink). Drawn by exact area
//!    coverage at pixels of at most 0.25 arcmin (coarser only above 32 arcmin, where a
//!    letter keeps 128 pixels), all ten at the same place.
//! 2. **Optics.** The eye's object-space PSF (`optics::psf`, wave optics where affordable) at
//!    one wavelength ([`AcuityOptions::wavelength_nm`], 555 nm by default), tilt removed (a
//!    fixating eye centres the letter), over the pupil asked for, computed once on a grid of
//!    0.25 arcmin pixels wide enough to hold it. The eye accommodates as a fixating subject
//!    does (`docs/optics.md` section 6): `A = clamp(1/d + M, 0, amplitude(age))`, `M` its
//!    spherical equivalent over that pupil at that wavelength, amplitude Hofstetter's average
//!    `18.5 - 0.30 age` D; [`AcuityOptions::defocus_d`] adds defocus after that (through
//!    focus at fixed accommodation).
//! 3. **Neural filter.** The retinal image is filtered by the neural contrast sensitivity of
//!    Mannos & Sakrison (1974), `2.6 (0.0192 + 0.114 f) exp(-(0.114 f)^1.1)`, 0 above 60 c/deg.
//! 4. **Noise.** White Gaussian noise of spectral density [`NOISE_PSD_DEG2`] (contrast^2
//!    deg^2) is added: the model's one free constant, calibrated once (below).
//! 5. **Decision.** The ideal observer for equal priors and white Gaussian noise picks
//!    `argmax_i (x . t_i - |t_i|^2 / 2)` over the ten noise-free filtered templates `t_i`.
//!    Its decisions depend on the images only through the Gram matrix `t_i . t_j / N0`,
//!    computed exactly from the letters' spectra by Parseval's theorem; the proportion
//!    correct is then a Monte Carlo over [`AcuityOptions::trials`] trials (each letter equally
//!    often) whose noise comes from a seeded SplitMix64 and Box-Muller generator, the same
//!    draws at every letter size (common random numbers), so a seed gives one answer and the
//!    psychometric function is smooth.
//! 6. **Threshold.** The letter size at which the proportion correct reaches
//!    [`AcuityOptions::criterion`] (default 0.5: the size at which half the letters are named,
//!    which is what a by-letter ETDRS score estimates; chance is 0.1), found on logMAR
//!    between [`MIN_LOGMAR`] and [`MAX_LOGMAR`]: a sweep at [`SWEEP_STEP_LOGMAR`], then
//!    bisection of the bracketing step and linear interpolation, to better than 0.01 logMAR.
//!
//! # Calibration
//!
//! [`NOISE_PSD_DEG2`] was set once so that the `normal` preset's higher-order aberrations
//! alone (its c3..c5 zeroed), at a 4 mm pupil, 555 nm and 6 m, read logMAR -0.10: young
//! normal eyes' best-corrected acuity is about -0.1 to -0.15 (Elliott, Yang & Whitaker,
//! Optom Vis Sci 1995 72:186). Everything else the crate reports is a prediction.
//!
//! # Conventions and limits
//!
//! Because the observer knows the blurred templates, only the modulus of the optical transfer
//! matters: a phase reversal that would confuse a human reader with sharp templates does not
//! confuse it. One wavelength, no cone sampling, no fixational eye movements or accommodation
//! fluctuations, no crowding (one letter, no flankers). Every amount of work is bounded:
//! [`MAX_TRIALS`], the logMAR range, a PSF window of at most 1023 pixels and fixed-size
//! letter spectra (computed once per process for at most five resolutions).

#![warn(missing_docs)]

mod letters;
mod mtf;
mod observer;
mod rng;

use optics::psf::{ComputeError, Grid, MethodUsed, PsfEngine, PsfOptions};
use optics::refraction::{PowerVector, RefractionMethod};
use optics::Eye;

use crate::letters::bank_for;
use crate::mtf::Mtf2;
use crate::observer::Trials;
use optics::psf::visual::{neural_csf, NEURAL_CUTOFF_CPD};

/// The noise's spectral density (contrast^2 deg^2): the model's one calibrated constant (see
/// the crate documentation's calibration section; `examples/calibrate.rs` recomputes it).
pub const NOISE_PSD_DEG2: f64 = 3.11e-5;
/// Smallest letter size searched (logMAR).
pub const MIN_LOGMAR: f64 = -0.5;
/// Largest letter size searched (logMAR): 250 arcmin letters, 20/1000.
pub const MAX_LOGMAR: f64 = 1.7;
/// Step of the first sweep over letter sizes (logMAR).
pub const SWEEP_STEP_LOGMAR: f64 = 0.2;
/// Bisections of the bracketing sweep step: 0.2 / 2^5 = 0.006 logMAR before interpolation.
const BISECTIONS: usize = 5;
/// Letter height of logMAR 0 (arcmin): five strokes of 1 arcmin.
pub const LETTER_ARCMIN_AT_LOGMAR_0: f64 = 5.0;
/// Default wavelength (nm): the peak of photopic sensitivity.
pub const DEFAULT_WAVELENGTH_NM: f64 = 555.0;
/// Default viewing distance (m): the ETDRS chart's 6 m is 4 m in the original, 6 m here
/// (20 ft) as for Snellen charts; at either the fixation rule leaves an emmetrope in focus.
pub const DEFAULT_DISTANCE_M: f64 = 6.0;
/// Default age (years): a young adult, amplitude 12.5 D.
pub const DEFAULT_AGE_YEARS: f64 = 20.0;
/// Default proportion correct at threshold (see the crate documentation).
pub const DEFAULT_CRITERION: f64 = 0.5;
/// Default number of Monte Carlo trials: the proportion correct then has a standard error
/// under 0.005, a few thousandths of logMAR on the psychometric function's slope.
pub const DEFAULT_TRIALS: usize = 10_000;
/// Fewest trials accepted (ten per letter).
pub const MIN_TRIALS: usize = 100;
/// Most trials accepted: each costs about a hundred multiplications per letter size.
pub const MAX_TRIALS: usize = 200_000;
/// Proportion correct by guessing among the ten letters.
pub const CHANCE: f64 = 0.1;
/// Largest added defocus accepted (diopters, either sign).
pub const MAX_DEFOCUS_D: f64 = 20.0;
/// Closest viewing distance accepted (m).
pub const MIN_DISTANCE_M: f64 = 0.05;
/// Oldest age accepted (years).
pub const MAX_AGE_YEARS: f64 = 120.0;
/// Hofstetter's average amplitude of accommodation: `18.5 - 0.30 age` D (intercept, D).
const AMPLITUDE_AT_BIRTH_D: f64 = 18.5;
/// Hofstetter's average amplitude's loss a year (D).
const AMPLITUDE_LOSS_D_PER_YEAR: f64 = 0.30;
/// PSF grids tried in turn, (side in pixels, arcmin per pixel), until one holds all but
/// [`MAX_ENERGY_OUTSIDE`] of the light: 128 arcmin, 256 arcmin, then 512 arcmin at 0.5 arcmin
/// pixels (still the neural filter's 60 c/deg Nyquist rate).
const PSF_GRIDS: [(usize, f64); 3] = [(511, 0.25), (1023, 0.25), (1023, 0.5)];
/// Largest fraction of the PSF's light allowed outside its window.
pub const MAX_ENERGY_OUTSIDE: f64 = 0.02;

/// What a prediction is asked for. `Default` gives the documented defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct AcuityOptions {
    /// Pupil diameter (mm); `None`: the eye's measured pupil. Larger than measured is refused.
    pub pupil_mm: Option<f64>,
    /// Wavelength of the (monochromatic) light (nm), default [`DEFAULT_WAVELENGTH_NM`].
    pub wavelength_nm: f64,
    /// Viewing distance (m, `f64::INFINITY` allowed), default [`DEFAULT_DISTANCE_M`]: the object
    /// vergence `1/d` that the eye accommodates for.
    pub distance_m: f64,
    /// Age (years) for the amplitude of accommodation, default [`DEFAULT_AGE_YEARS`].
    pub age_years: f64,
    /// Defocus added after accommodation (diopters, in the sense of a refractive error:
    /// negative is myopic blur, as if the eye were that much more myopic, positive hyperopic).
    pub defocus_d: f64,
    /// Weber contrast of the letters, in `(0, 1]`; 1 = black letters on white.
    pub contrast: f64,
    /// Proportion correct at threshold, in `(CHANCE, 1)`.
    pub criterion: f64,
    /// Seed of the observer's noise.
    pub seed: u64,
    /// Monte Carlo trials per letter size, in `[MIN_TRIALS, MAX_TRIALS]`.
    pub trials: usize,
    /// The noise's spectral density (contrast^2 deg^2), default [`NOISE_PSD_DEG2`]; change it
    /// only to recalibrate the model.
    pub noise_psd_deg2: f64,
}

impl Default for AcuityOptions {
    fn default() -> Self {
        AcuityOptions {
            pupil_mm: None,
            wavelength_nm: DEFAULT_WAVELENGTH_NM,
            distance_m: DEFAULT_DISTANCE_M,
            age_years: DEFAULT_AGE_YEARS,
            defocus_d: 0.0,
            contrast: 1.0,
            criterion: DEFAULT_CRITERION,
            seed: 1,
            trials: DEFAULT_TRIALS,
            noise_psd_deg2: NOISE_PSD_DEG2,
        }
    }
}

/// Which end of the searched range the threshold lies beyond.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RangeLimit {
    /// Even [`MIN_LOGMAR`] letters reach the criterion: acuity is at least that good.
    BetterThanMin,
    /// Not even [`MAX_LOGMAR`] letters reach it: acuity is worse than that.
    WorseThanMax,
}

/// One point of the psychometric function.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PsychometricSample {
    /// Letter size (logMAR).
    pub logmar: f64,
    /// Proportion of trials named correctly.
    pub proportion_correct: f64,
}

/// The PSF a prediction used.
#[derive(Debug, Clone, PartialEq)]
pub struct PsfFigures {
    /// Wave optics or geometric rays.
    pub method: MethodUsed,
    /// Window side (pixels).
    pub size: usize,
    /// Pixel (arcmin).
    pub arcmin_per_px: f64,
    /// Pupil diameter used (mm).
    pub pupil_mm: f64,
    /// Wavelength (nm).
    pub wavelength_nm: f64,
    /// Object vergence including the added defocus (diopters).
    pub object_d: f64,
    /// Accommodation by the fixation rule (diopters).
    pub accommodation_d: f64,
    /// Defocus vergence left on the retina, `D - A + chromatic shift` (diopters).
    pub vergence_d: f64,
    /// RMS of the effective wavefront (um), defocus included, tilt excluded.
    pub rms_um: f64,
    /// Centre intensity over the diffraction-limited centre.
    pub strehl_center: f64,
    /// Fraction of the light outside the window.
    pub energy_outside_window: f64,
}

/// A predicted acuity.
#[derive(Debug, Clone, PartialEq)]
pub struct Acuity {
    /// Threshold letter size (logMAR); the range's end when [`Acuity::limit`] is set.
    pub logmar: f64,
    /// Minimum angle of resolution (arcmin), `10^logMAR`.
    pub mar_arcmin: f64,
    /// Set when the threshold lies outside the searched range.
    pub limit: Option<RangeLimit>,
    /// Proportion correct at threshold.
    pub criterion: f64,
    /// Every letter size evaluated, smallest first.
    pub psychometric: Vec<PsychometricSample>,
    /// The PSF used.
    pub psf: PsfFigures,
}

/// A prediction that cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AcuityError {
    /// An option outside its range (its name, its value and what it must be).
    #[error("{name} = {value} is out of range: {expected}")]
    Option {
        /// The option.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        expected: String,
    },
    /// The PSF could not be computed.
    #[error(transparent)]
    Psf(#[from] ComputeError),
    /// The PSF is wider than the largest window.
    #[error("the PSF spreads {outside:.1} % of its light beyond a {window_arcmin} arcmin window: blur too large to predict acuity")]
    PsfTooWide {
        /// Percentage of the light outside.
        outside: f64,
        /// The largest window's side (arcmin).
        window_arcmin: f64,
    },
}

fn check(name: &'static str, value: f64, ok: bool, expected: &str) -> Result<(), AcuityError> {
    if ok && !value.is_nan() {
        Ok(())
    } else {
        Err(AcuityError::Option {
            name,
            value,
            expected: expected.to_string(),
        })
    }
}

impl AcuityOptions {
    fn validate(&self) -> Result<(), AcuityError> {
        let o = self;
        check(
            "distance_m",
            o.distance_m,
            o.distance_m >= MIN_DISTANCE_M,
            &format!("at least {MIN_DISTANCE_M} m (or infinite)"),
        )?;
        check(
            "age_years",
            o.age_years,
            (0.0..=MAX_AGE_YEARS).contains(&o.age_years),
            &format!("between 0 and {MAX_AGE_YEARS}"),
        )?;
        check(
            "defocus_d",
            o.defocus_d,
            o.defocus_d.abs() <= MAX_DEFOCUS_D,
            &format!("between -{MAX_DEFOCUS_D} and {MAX_DEFOCUS_D} D"),
        )?;
        check(
            "contrast",
            o.contrast,
            o.contrast > 0.0 && o.contrast <= 1.0,
            "in (0, 1]",
        )?;
        check(
            "criterion",
            o.criterion,
            o.criterion > CHANCE && o.criterion < 1.0,
            &format!("between chance ({CHANCE}) and 1, exclusive"),
        )?;
        check(
            "trials",
            o.trials as f64,
            (MIN_TRIALS..=MAX_TRIALS).contains(&o.trials),
            &format!("between {MIN_TRIALS} and {MAX_TRIALS}"),
        )?;
        check(
            "noise_psd_deg2",
            o.noise_psd_deg2,
            o.noise_psd_deg2.is_finite() && o.noise_psd_deg2 > 0.0,
            "positive and finite",
        )
    }
}

/// The calibration eye: the `normal` preset (Thibos et al. 2002 population mean, 6 mm)
/// rescaled to [`CALIBRATION_PUPIL_MM`] with its second-order terms then set to 0, so that
/// only its higher-order aberrations over that pupil remain.
pub fn calibration_eye() -> Eye {
    let normal = optics::presets::preset("normal")
        .expect("the normal preset exists")
        .eye();
    higher_order_only(&normal, CALIBRATION_PUPIL_MM)
        .expect("4 mm is inside the normal preset's 6 mm")
}

/// Pupil of the calibration (mm).
pub const CALIBRATION_PUPIL_MM: f64 = 4.0;

/// `eye` over a pupil of `pupil_mm` (at most the measured one) with its second-order terms
/// c3..c5 set to 0 there: the eye with its minimum-RMS sphero-cylinder over that pupil
/// corrected, its higher-order aberrations left.
pub fn higher_order_only(eye: &Eye, pupil_mm: f64) -> Result<Eye, AcuityError> {
    let measured = eye.wavefront.pupil_diameter_mm();
    if !(pupil_mm > 0.0 && pupil_mm <= measured) {
        return Err(AcuityError::Option {
            name: "pupil_mm",
            value: pupil_mm,
            expected: format!("positive and at most the measured {measured} mm"),
        });
    }
    let mut wavefront = if pupil_mm < measured {
        optics::pupil::rescale(
            &eye.wavefront,
            pupil_mm,
            optics::pupil::Extrapolation::Refuse,
        )
        .map_err(ComputeError::from)?
    } else {
        eye.wavefront.clone()
    };
    for j in SECOND_ORDER_J {
        wavefront = wavefront
            .with_coefficient(j, 0.0)
            .map_err(ComputeError::from)?;
    }
    Ok(Eye {
        name: format!("{}, higher orders only", eye.name),
        wavefront,
        ..eye.clone()
    })
}

/// ANSI indices of the second-order Zernike terms (astigmatism, defocus, astigmatism).
pub const SECOND_ORDER_J: [usize; 3] = [3, 4, 5];

/// Hofstetter's average amplitude of accommodation at `age_years` (diopters, not below 0).
pub fn amplitude_d(age_years: f64) -> f64 {
    (AMPLITUDE_AT_BIRTH_D - AMPLITUDE_LOSS_D_PER_YEAR * age_years).max(0.0)
}

/// The predicted letter acuity of `eye` (crate documentation for the model).
pub fn predict(eye: &Eye, options: &AcuityOptions) -> Result<Acuity, AcuityError> {
    options.validate()?;
    let object_d = if options.distance_m.is_infinite() {
        0.0
    } else {
        1.0 / options.distance_m
    };
    let base = PsfOptions {
        pupil_mm: options.pupil_mm,
        wavelength_nm: Some(options.wavelength_nm),
        ..PsfOptions::default()
    };
    let resolved = base.resolve(eye)?;
    let m_d = PowerVector::from_wavefront(&resolved.wavefront, RefractionMethod::Zernike).m_d
        + resolved.chromatic_shift_d;
    let accommodation_d = (object_d + m_d).clamp(0.0, amplitude_d(options.age_years));
    let psf_opts = PsfOptions {
        object_diopters: object_d + options.defocus_d,
        accommodation_diopters: accommodation_d,
        ..base
    };
    let computed = psf_on_a_wide_enough_grid(eye, &psf_opts)?;
    let mtf = Mtf2::new(&computed.psf);
    let cutoff_cpd = NEURAL_CUTOFF_CPD.min(mtf.nyquist_cpd());
    let trials = Trials::new(options.seed, options.trials);
    let pc = |logmar: f64| {
        let letter_arcmin = LETTER_ARCMIN_AT_LOGMAR_0 * 10f64.powf(logmar);
        let (bank, pixel_arcmin) = bank_for(letter_arcmin);
        let g = observer::gram(
            bank,
            pixel_arcmin,
            cutoff_cpd,
            options.contrast,
            options.noise_psd_deg2,
            |fx, fy| {
                let a = neural_csf(fx.hypot(fy));
                mtf.at(fx, fy) * a * a
            },
        );
        trials.proportion_correct(&g)
    };
    let (logmar, limit, psychometric) = threshold(pc, options.criterion);
    let psf = &computed.psf;
    Ok(Acuity {
        logmar,
        mar_arcmin: 10f64.powf(logmar),
        limit,
        criterion: options.criterion,
        psychometric,
        psf: PsfFigures {
            method: computed.method,
            size: psf.size(),
            arcmin_per_px: psf.arcmin_per_px(),
            pupil_mm: computed.pupil_mm,
            wavelength_nm: computed.wavelength_nm,
            object_d: computed.object_diopters,
            accommodation_d: computed.accommodation_diopters,
            vergence_d: computed.vergence_d,
            rms_um: computed.rms_um,
            strehl_center: computed.strehl_center,
            energy_outside_window: psf.energy_outside_window(),
        },
    })
}

/// The PSF on the first of [`PSF_GRIDS`] that holds it.
fn psf_on_a_wide_enough_grid(
    eye: &Eye,
    opts: &PsfOptions,
) -> Result<optics::psf::ComputedPsf, AcuityError> {
    let mut last = None;
    for &(size, arcmin) in &PSF_GRIDS {
        let grid = Grid::new(size, arcmin)?;
        let d = opts.object_diopters;
        let c = PsfEngine::new(eye, opts, grid, &[d])?.compute(0, d, false)?;
        if c.psf.energy_outside_window() <= MAX_ENERGY_OUTSIDE {
            return Ok(c);
        }
        last = Some((c.psf.energy_outside_window(), size as f64 * arcmin));
    }
    let (outside, window_arcmin) = last.expect("at least one grid");
    Err(AcuityError::PsfTooWide {
        outside: 100.0 * outside,
        window_arcmin,
    })
}

/// The logMAR at which `pc` reaches `criterion`: sweep, bisect, interpolate (crate docs).
fn threshold(
    pc: impl Fn(f64) -> f64,
    criterion: f64,
) -> (f64, Option<RangeLimit>, Vec<PsychometricSample>) {
    let mut samples = Vec::new();
    let mut eval = |logmar: f64| {
        let p = pc(logmar);
        samples.push(PsychometricSample {
            logmar,
            proportion_correct: p,
        });
        p
    };
    let steps = ((MAX_LOGMAR - MIN_LOGMAR) / SWEEP_STEP_LOGMAR).round() as usize;
    let mut below = None;
    let mut bracket = None;
    for i in 0..=steps {
        // Rounded to a millionth so that the sweep's sizes print as the decimals they are.
        let l = ((MIN_LOGMAR + i as f64 * SWEEP_STEP_LOGMAR) * 1e6).round() / 1e6;
        let p = eval(l);
        if p >= criterion {
            bracket = Some((below, (l, p)));
            break;
        }
        below = Some((l, p));
    }
    let result = match bracket {
        None => (MAX_LOGMAR, Some(RangeLimit::WorseThanMax)),
        Some((None, _)) => (MIN_LOGMAR, Some(RangeLimit::BetterThanMin)),
        Some((Some(mut lo), mut hi)) => {
            for _ in 0..BISECTIONS {
                let mid = 0.5 * (lo.0 + hi.0);
                let p = eval(mid);
                if p >= criterion {
                    hi = (mid, p);
                } else {
                    lo = (mid, p);
                }
            }
            let t = ((criterion - lo.1) / (hi.1 - lo.1)).clamp(0.0, 1.0);
            (lo.0 + t * (hi.0 - lo.0), None)
        }
    };
    samples.sort_by(|a, b| a.logmar.total_cmp(&b.logmar));
    (result.0, result.1, samples)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threshold_of_a_known_psychometric_function() {
        // A logistic from chance to 1 centred on 0.3 logMAR: PC = 0.55 there.
        let pc = |l: f64| CHANCE + (1.0 - CHANCE) / (1.0 + (-(l - 0.3) / 0.05).exp());
        let (l, limit, samples) = threshold(pc, 0.55);
        assert!(limit.is_none());
        assert!((l - 0.3).abs() < 0.002, "{l}");
        assert!(samples.windows(2).all(|w| w[0].logmar < w[1].logmar));
        let (l, limit, _) = threshold(|_| 1.0, 0.5);
        assert_eq!((l, limit), (MIN_LOGMAR, Some(RangeLimit::BetterThanMin)));
        let (l, limit, _) = threshold(|_| CHANCE, 0.5);
        assert_eq!((l, limit), (MAX_LOGMAR, Some(RangeLimit::WorseThanMax)));
    }

    #[test]
    fn hofstetter_amplitude() {
        assert!((amplitude_d(20.0) - 12.5).abs() < 1e-12);
        assert_eq!(amplitude_d(70.0), 0.0);
    }
}
