//! An eye: a measured wavefront with the facts that identify it.

use crate::straylight::Straylight;
use crate::wavefront::Wavefront;

/// Which eye a measurement is of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Side {
    /// Right eye (oculus dexter).
    OD,
    /// Left eye (oculus sinister).
    OS,
}

/// One eye's optics as vsi uses them.
#[derive(Debug, Clone, PartialEq)]
pub struct Eye {
    /// Short name (a preset's name, or the file's `name` field).
    pub name: String,
    /// Where the numbers come from (a citation, an instrument, a file).
    pub source: Option<String>,
    /// Right or left eye, when known.
    pub side: Option<Side>,
    /// The wave aberration over the measured pupil.
    pub wavefront: Wavefront,
    /// The eye's measured wide-angle scatter, when known (a clinical straylight value, or a
    /// preset's value from the literature); the simulator uses it unless told otherwise.
    pub straylight: Option<Straylight>,
}
