//! Starbursts added to a rendered picture ([`optics::starburst`] for the model).
//!
//! The streaks are the far field of the lens's suture and fibres and of the pupil margin's
//! irregularity, the same at every depth: one convolution of the rendered picture (each
//! channel with the kernel at its wavelength, so the streaks fringe in colour), added to it
//! with the render scaled by `1 - fraction`. Convolving the render, not the sharp scene, blurs
//! the streaks by each point's own PSF, as the eye does (the structure's far field and the
//! wavefront's combine as a convolution): a myope's defocused lamp shows its streaks from
//! the whole blur disc, not from a sharp point inside it.

use optics::starburst::{starburst_psf, StarburstError, StarburstPsf, MAX_FFT, MIN_FINE_PER_PX};

use crate::wide_fft::{convolve, WideKernel};
use crate::LinearImage;

/// How far the streaks are followed from a source (arcmin): the model's streaks fade within
/// about two degrees at 555 nm, three in the red.
pub const STARBURST_RADIUS_ARCMIN: f64 = 180.0;
/// The seed of the lens structure: one fixed eye, so that every picture and every frame of a
/// clip shows the same streaks.
pub const STARBURST_SEED: u64 = 3;
/// Halvings of the radius tried when the FFT a radius needs is beyond the model's cap.
const RADIUS_TRIES: usize = 8;

/// Kernels kept for the whole process: a kernel depends only on the pupil, wavelength,
/// sampling and reach, so the simulators of an animation's frames (one per frame) share it.
const KEPT_KERNELS: usize = 12;
type KernelKey = [u64; 4];
static KERNELS: std::sync::Mutex<Vec<(KernelKey, StarburstPsf)>> =
    std::sync::Mutex::new(Vec::new());

/// [`kernel`], from the process's cache or computed (and kept).
pub(crate) fn cached_kernel(
    pupil_mm: f64,
    wavelength_nm: f64,
    arcmin_per_px: f64,
    picture_radius_arcmin: f64,
) -> Result<StarburstPsf, StarburstError> {
    let key = [
        pupil_mm,
        wavelength_nm,
        arcmin_per_px,
        picture_radius_arcmin,
    ]
    .map(f64::to_bits);
    let lock = || KERNELS.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, k)) = lock().iter().find(|(k, _)| *k == key) {
        return Ok(k.clone());
    }
    let k = kernel(
        pupil_mm,
        wavelength_nm,
        arcmin_per_px,
        picture_radius_arcmin,
    )?;
    let mut kept = lock();
    if kept.len() >= KEPT_KERNELS {
        kept.remove(0);
    }
    kept.push((key, k.clone()));
    Ok(k)
}

/// The kernel of one wavelength on `arcmin_per_px` pixels, the radius halved until its FFT
/// fits, and never wider than the picture needs.
pub(crate) fn kernel(
    pupil_mm: f64,
    wavelength_nm: f64,
    arcmin_per_px: f64,
    picture_radius_arcmin: f64,
) -> Result<StarburstPsf, StarburstError> {
    // The FFT is at least MIN_FINE_PER_PX samples a pixel across the window: start within it.
    let fits = MAX_FFT as f64 / (2.0 * MIN_FINE_PER_PX) * arcmin_per_px;
    let mut radius = STARBURST_RADIUS_ARCMIN
        .min(picture_radius_arcmin)
        .min(fits)
        .max(2.0 * arcmin_per_px);
    let mut last = None;
    for _ in 0..RADIUS_TRIES {
        match starburst_psf(
            pupil_mm,
            wavelength_nm,
            arcmin_per_px,
            radius,
            STARBURST_SEED,
        ) {
            Err(e @ StarburstError::TooLarge { .. }) => {
                last = Some(e);
                radius *= 0.5;
            }
            other => return other,
        }
    }
    Err(last.expect("at least one try"))
}

/// `seen` (a render) with the streaks of `kernels` (one per channel, or one for all three)
/// added.
pub(crate) fn add_starburst(seen: &mut LinearImage, kernels: &[StarburstPsf]) {
    let (w, h) = (seen.width(), seen.height());
    for c in 0..3 {
        let k = &kernels[c.min(kernels.len() - 1)];
        let r = k.size / 2;
        let field: Vec<f64> = seen.channel(c).iter().map(|&v| v as f64).collect();
        let spread = convolve(
            (w, h),
            &[&field],
            &WideKernel {
                rx: r,
                ry: r,
                data: &k.values,
            },
        )
        .remove(0);
        let keep = (1.0 - k.fraction) as f32;
        for (o, s) in seen.channel_mut(c).iter_mut().zip(&spread) {
            // Light is never negative; the transform's rounding can be.
            *o = *o * keep + s.max(0.0) as f32;
        }
    }
}
