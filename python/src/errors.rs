//! Library errors as Python exceptions: bad input is a `ValueError` carrying the library's
//! message (the one the CLI prints after the flag's name), a file that cannot be read an
//! `OSError`.

use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::PyErr;

/// A `ValueError` with `e`'s message.
pub fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// An eye file's error: `OSError` when the file cannot be read, `ValueError` otherwise.
pub fn eye_file_error(e: vsi_io::EyeFileError) -> PyErr {
    match e {
        vsi_io::EyeFileError::Read { .. } | vsi_io::EyeFileError::NotFound { .. } => {
            PyOSError::new_err(e.to_string())
        }
        other => value_error(other),
    }
}
