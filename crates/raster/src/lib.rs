//! Sampled pictures for vsi: linear-light images and depth maps that know their angular size.
//!
//! These are the types that the renderer works on and that the file readers produce, so they
//! live below both: `vsi-render` blurs them, `vsi-io` decodes and encodes them, and neither
//! depends on the other. [`angular`] turns what a user knows about a picture (its field of
//! view, a focal length, the display it is shown on) into arcmin per pixel, by one formula
//! for every command.

#![warn(missing_docs)]

pub mod angular;
mod fill;
mod image;
mod shrink;

pub use angular::{AngularError, AngularSize};
pub use fill::fill_nearest;
pub use image::{linear_to_srgb, srgb_to_linear, DepthMap, LinearImage};
pub use shrink::shrink;

/// A picture that cannot be built from the given values.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImageError {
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
}
