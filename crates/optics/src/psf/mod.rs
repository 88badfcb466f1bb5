//! Point spread functions in object space.
//!
//! Conventions: a [`Psf`] is square with an odd side, centred on pixel `(size/2, size/2)`,
//! sums to 1 and is stored row-major in image orientation: the perceived appearance of a
//! point source as the subject sees it (row 0 at the top, columns to the subject's right;
//! `docs/optics.md` section 2).
//!
//! Computing PSFs: [`PsfEngine`] (a depth stack, one or three channels) or the one-shot
//! [`compute_psf`], [`compute_rgb`], [`compute_stack`], with [`PsfOptions`] and a [`Grid`].
//! Methods: [`geometric`] rays and [`fourier`] optics; [`metrics`] gives encircled energy and
//! the MTF, [`visual`] the visual Strehl ratios and neural sharpness; [`chromatic`] holds the chromatic eye and Stiles-Crawford apodization. Smaller
//! pupils than measured are rescaled exactly by [`crate::pupil::rescale`].

pub mod chromatic;
pub mod fourier;
pub mod geometric;
pub mod metrics;
pub mod nyquist;
pub mod options;
pub mod poly;
mod pupil_field;
pub mod smooth;
pub mod stack;
pub mod visual;

pub use options::{ComputeError, Grid, Method, MethodUsed, PsfOptions, WaveEngine};
pub use stack::{
    compute_psf, compute_rgb, compute_stack, default_spacing_d, depth_planes, ComputedPsf,
    PsfEngine,
};

/// A sampled, normalised object-space PSF that knows its angular sampling.
#[derive(Debug, Clone, PartialEq)]
pub struct Psf {
    size: usize,
    arcmin_per_px: f64,
    data: Vec<f64>,
    energy_outside_window: f64,
}

/// A PSF that cannot be built from the given samples.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PsfError {
    /// Side length even or zero.
    #[error("PSF size must be odd and positive, got {0}")]
    EvenSize(usize),
    /// Sample count is not size x size.
    #[error("PSF of size {size} needs {} samples, got {got}", size * size)]
    SampleCount {
        /// Window side (pixels).
        size: usize,
        /// Samples given.
        got: usize,
    },
    /// Angular sampling not finite or not positive.
    #[error("arcmin per pixel must be positive and finite, got {0}")]
    BadSampling(f64),
    /// Samples negative, not finite, or summing to zero.
    #[error("PSF samples must be finite, non-negative and not all zero")]
    BadSamples,
}

impl Psf {
    /// A PSF from `size x size` row-major samples in image orientation, normalised here to sum
    /// to 1. `energy_outside_window` is the fraction of the light (0..1) that fell outside the
    /// window before normalisation.
    pub fn from_samples(
        size: usize,
        arcmin_per_px: f64,
        mut data: Vec<f64>,
        energy_outside_window: f64,
    ) -> Result<Psf, PsfError> {
        if size == 0 || size.is_multiple_of(2) {
            return Err(PsfError::EvenSize(size));
        }
        if data.len() != size * size {
            return Err(PsfError::SampleCount {
                size,
                got: data.len(),
            });
        }
        if !(arcmin_per_px.is_finite() && arcmin_per_px > 0.0) {
            return Err(PsfError::BadSampling(arcmin_per_px));
        }
        if data.iter().any(|v| !v.is_finite() || *v < 0.0) {
            return Err(PsfError::BadSamples);
        }
        let sum: f64 = data.iter().sum();
        if sum <= 0.0 {
            return Err(PsfError::BadSamples);
        }
        data.iter_mut().for_each(|v| *v /= sum);
        Ok(Psf {
            size,
            arcmin_per_px,
            data,
            energy_outside_window: energy_outside_window.clamp(0.0, 1.0),
        })
    }

    /// The identity kernel: all light in the centre pixel.
    pub fn delta(size: usize, arcmin_per_px: f64) -> Result<Psf, PsfError> {
        let mut data = vec![0.0; size * size];
        if let Some(c) = data.get_mut((size / 2) * size + size / 2) {
            *c = 1.0;
        }
        Psf::from_samples(size, arcmin_per_px, data, 0.0)
    }

    /// Side length in pixels (odd).
    pub fn size(&self) -> usize {
        self.size
    }

    /// Index of the centre row and column, `size / 2`.
    pub fn center(&self) -> usize {
        self.size / 2
    }

    /// Angular size of one pixel in arcmin.
    pub fn arcmin_per_px(&self) -> f64 {
        self.arcmin_per_px
    }

    /// Row-major samples in image orientation, summing to 1.
    pub fn data(&self) -> &[f64] {
        &self.data
    }

    /// Sample at `(row, col)`.
    pub fn at(&self, row: usize, col: usize) -> f64 {
        self.data[row * self.size + col]
    }

    /// Fraction of the light that fell outside the window before normalisation.
    pub fn energy_outside_window(&self) -> f64 {
        self.energy_outside_window
    }
}
