//! Eye optics for vsi: Zernike wavefronts, eyes, point spread functions.
//!
//! This crate has no image dependencies; it speaks in physical units (mm, um, nm, diopters,
//! arcmin) and leaves pixels and files to `vsi-render` and `vsi-io`.

#![warn(missing_docs)]

pub mod correction;
pub mod eye;
pub mod fit;
pub mod limits;
pub mod morph;
pub mod objective;
pub mod ordering;
pub mod presets;
pub mod psf;
pub mod pupil;
pub mod pupil_light;
pub mod refraction;
pub mod starburst;
pub mod straylight;
pub mod wavefront;
pub mod zernike;

pub use eye::{Eye, Side};
pub use psf::Psf;
pub use wavefront::Wavefront;
