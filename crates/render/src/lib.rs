//! Vision-simulated rendering: depth layers, their blur by depth PSFs, compositing.
//!
//! The caller supplies a linear-light image ([`LinearImage`], which knows its arcmin per
//! pixel), a depth map in diopters ([`DepthMap`]) and one PSF (or three, R G B) per depth
//! plane ([`DepthPlane`]); [`render`] splits the image into layers linear in diopters, fills
//! each layer's hidden part, blurs it with its plane's PSF and composites far to near. Plane
//! positions come from [`plan_planes`] (the seed's constant dioptric spacing,
//! [`default_spacing_d`]). See each module's documentation for its conventions.

pub mod accommodation;
pub mod composite;
pub mod convolve;
pub mod fill;
pub mod image;
pub mod kernel;
pub mod label;
pub mod layers;
pub mod matte;
pub mod pipeline;
mod resample;
#[cfg(test)]
mod test_support;

pub use convolve::{Convolver, Kernel, Method};
pub use image::{linear_to_srgb, srgb_to_linear, DepthMap, LinearImage};
pub use layers::{default_spacing_d, plan_planes, Rect};
pub use pipeline::{render, DepthPlane, LayerStats, PlanePsf, RenderSettings, Rendered};

/// Inputs the renderer refuses.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RenderError {
    /// An image or depth map without pixels.
    #[error("image is empty ({width} x {height})")]
    EmptyImage {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
    },
    /// A channel whose length is not width x height.
    #[error("channel must hold {expected} values")]
    ChannelLength {
        /// Values expected.
        expected: usize,
    },
    /// Angular sampling not positive and finite.
    #[error("arcmin per pixel must be positive and finite, got {0}")]
    BadSampling(f64),
    /// A depth that is negative or not finite (row, column from the top left).
    #[error("depth at row {row}, column {col} is {value} D: must be finite and not negative")]
    BadDepth {
        /// Row from the top.
        row: usize,
        /// Column from the left.
        col: usize,
        /// The value in diopters.
        value: f64,
    },
    /// Two inputs that must be the same size are not.
    #[error("{what} is {} x {}, expected {} x {}", got.0, got.1, expected.0, expected.1)]
    SizeMismatch {
        /// Which input.
        what: &'static str,
        /// Expected (width, height).
        expected: (usize, usize),
        /// Found (width, height).
        got: (usize, usize),
    },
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
