//! Vision-simulated rendering: what an eye sees of a picture with depth.
//!
//! One call does it: [`Simulator::new`] takes an eye and [`SimulateOptions`] (pupil,
//! accommodation or fixation, colour or one wavelength, PSF method, plane spacing), checks
//! them and resolves the optics; [`Simulator::render`] takes a linear-light [`LinearImage`]
//! (which knows its arcmin per pixel) and a [`DepthMap`] in diopters and returns the
//! [`Simulation`]. Depth planes are spaced evenly in diopters ([`plan_planes`],
//! [`default_spacing_d`]); each plane's PSF is computed on the picture's sampling and kept, so
//! further pictures with the same sampling reuse it. The layers are split linearly in
//! diopters, matted at occluding edges, filled behind nearer surfaces, blurred and composited
//! far to near ([`pipeline`]; [`render()`] is that machinery on PSFs of your own).
//!
//! ```
//! use render::{simulator::Silent, DepthMap, LinearImage, SimulateOptions, Simulator};
//!
//! let eye = optics::presets::preset("keratoconus").unwrap().eye();
//! let simulator = Simulator::new(&eye, &SimulateOptions::default())?;
//! // A 64 x 48 picture at 2 arcmin per pixel: a white square on grey, on a wall 2 m away.
//! let (w, h) = (64, 48);
//! let grey: Vec<f32> = (0..w * h)
//!     .map(|i| if (20..44).contains(&(i % w)) && (12..36).contains(&(i / w)) { 1.0 } else { 0.2 })
//!     .collect();
//! let image = LinearImage::new(w, h, 2.0, [grey.clone(), grey.clone(), grey])?;
//! let depth = DepthMap::uniform(w, h, 0.5)?;
//! let seen = simulator.render(&image, &depth, &Silent)?;
//! assert_eq!((seen.image.width(), seen.image.height()), (w, h));
//! assert_eq!(seen.planes_d, vec![0.5]);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

pub mod accommodation;
pub mod adapting;
mod composite;
mod convolve;
mod fft;
mod fill;
mod kernel;
pub mod label;
mod layers;
mod matte;
mod occlusion;
pub mod pipeline;
mod resample;
pub mod simulator;
mod starburst;
mod straylight;
#[cfg(test)]
mod test_support;
mod wide_fft;

pub use convolve::Method;
pub use layers::{default_spacing_d, plan_planes, Rect};
pub use pipeline::{render, DepthPlane, LayerStats, PlanePsf, RenderSettings, Rendered};
pub use raster::{linear_to_srgb, srgb_to_linear, DepthMap, ImageError, LinearImage};
pub use simulator::{
    Accommodation, AppliedCorrection, Phase, Progress, SimulateError, SimulateOptions, Simulation,
    Simulator, Spectrum, StraylightChoice,
};

/// Inputs the renderer refuses.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RenderError {
    /// An image or depth map that cannot be used.
    #[error(transparent)]
    Image(#[from] raster::ImageError),
    /// A render setting out of its range.
    #[error("render setting {name} is {value}: {expected}")]
    BadSetting {
        /// The field of [`RenderSettings`].
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// The caller asked the render to stop.
    #[error("cancelled")]
    Cancelled,
    /// No depth planes given.
    #[error("no depth planes to render")]
    NoPlanes,
    /// Planes not in strictly increasing dioptric distance, or not finite.
    #[error("depth plane {index} at {diopters} D is not after the previous plane (planes must be sorted far to near)")]
    PlanesNotSorted {
        /// Index of the offending plane.
        index: usize,
        /// Its dioptric distance.
        diopters: f64,
    },
}
