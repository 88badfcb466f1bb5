//! `import vsi`: eyes, their PSFs and the simulator for Python, numpy in and out.
//!
//! A thin front end, like the `vsi` binary: it turns Python arguments into the libraries'
//! types (units in the names, as everywhere in vsi: `pupil_mm`, `accommodation_D`,
//! `arcmin_per_px`), calls [`render::Simulator`] and the optics crate, and turns their errors
//! into `ValueError` with the libraries' own messages. No work is done here that the
//! libraries do not do for the CLI, so a render equals `vsi render`'s and a PSF `vsi psf`'s.
//!
//! Long computations (PSFs, renders) release the GIL: threads of one interpreter render in
//! parallel, and one `Simulator` may be shared between them (its PSF cache is locked inside).

#![warn(missing_docs)]

use pyo3::prelude::*;

mod arrays;
mod errors;
mod eye;
mod simulator;

/// The names of the built-in eyes, for `Eye.preset`.
#[pyfunction]
fn presets() -> Vec<&'static str> {
    optics::presets::preset_names().collect()
}

/// The module.
#[pymodule]
fn vsi(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<eye::PyEye>()?;
    m.add_class::<simulator::PySimulator>()?;
    m.add_function(wrap_pyfunction!(presets, m)?)?;
    Ok(())
}
