//! File formats for vsi: eye files, images, depth maps and PSF arrays, and how linear light is
//! shown on an 8- or 16-bit display ([`tonemap`]).
//!
//! Every reader names the file, the field and the value it refuses; every writer writes to a
//! temporary file and renames it, so a failure never leaves a half-written output.

#![warn(missing_docs)]

pub mod atomic;
pub mod depth_file;
pub mod depth_write;
pub mod exif;
pub mod eye_csv;
pub mod eye_file;
pub mod image_file;
mod image_meta;
mod jpeg_end;
pub mod npy;
mod pfm;
mod png_write;
pub mod psf_file;
pub mod slopes;
mod suggest;
pub mod tonemap;
pub mod video;
mod zernike_terms;

pub use atomic::{write_atomic, write_bytes_atomic, WriteError};
pub use eye_file::{resolve_eye, resolve_eye_with, EyeFileError};
pub use png_write::encode_png;
pub use zernike_terms::{ansi_from_ordered, parse_ordering};
