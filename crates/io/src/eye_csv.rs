//! CSV eye files: coefficient tables whose pupil and wavelength the caller gives.
//!
//! Three layouts, told apart by the header (the first row, when any of its cells is not a
//! number; column order is free):
//!
//! | header | rows | meaning |
//! |---|---|---|
//! | `j,c_um` (or `j,c`, `j,c_waves`) | `4,0.335` | single index `j` in the chosen ordering |
//! | `n,m,c_um` (or `n,m,c`, `n,m,c_waves`) | `3,-1,0.12` | radial order `n`, signed azimuthal frequency `m` |
//! | `n,m,magnitude_um,axis_deg` (or `magnitude`, `magnitude_waves`, `axis`) | `3,1,0.2,75` | ISO 24157 magnitude/axis: `n`, `\|m\|`, magnitude, axis in degrees |
//!
//! Without a header, two columns are `j,c` and three are `n,m,c`; a magnitude/axis table
//! needs its header. The ordering ([`CsvEyeParams::ordering`]) decides what `j` means and,
//! for `n,m` tables, whose polynomials `(n, m)` names (Fringe and Malacara differ from ANSI in
//! normalisation and angle; see [`optics::ordering`]). Magnitude/axis pairs are ISO 24157
//! (ANSI) terms: `c(n, |m|) = a cos(|m| axis)`, `c(n, -|m|) = a sin(|m| axis)`, and for
//! `m = 0` the magnitude is the signed coefficient.
//!
//! Coefficients are in micrometres unless the header (`c_waves`) or the caller says waves
//! (at the given wavelength). Cells are separated by commas, or by semicolons when the first
//! line has one (then a decimal comma, `0,335`, is read as `0.335`); `#` starts a comment
//! line; a UTF-8 byte-order mark is skipped. Every bad row is refused with the file, line,
//! column and value. The work is bounded: at most [`MAX_CSV_BYTES`] bytes, [`MAX_CSV_ROWS`]
//! data rows and radial order [`MAX_CSV_RADIAL_ORDER`].

use std::path::Path;

use optics::limits::{check_measured, Quantity};
use optics::zernike::Ordering;
use optics::{Eye, Wavefront};

use crate::eye_file::{default_name, EyeFileError};
use crate::zernike_terms::{collect, Units};

mod layout;

use layout::Layout;

/// Largest CSV eye file read (bytes): a full table to order 20 is a few kilobytes.
pub const MAX_CSV_BYTES: u64 = 1 << 20;
/// Most data rows read: order 20 has 231 terms, so this leaves room for generous tables.
pub const MAX_CSV_ROWS: usize = 1000;
/// Highest radial order a CSV eye file may hold; aberrometers report up to order 10 or so.
pub const MAX_CSV_RADIAL_ORDER: u32 = 20;

/// What a CSV eye file does not say about itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CsvEyeParams {
    /// Pupil diameter in mm over which the coefficients hold.
    pub pupil_diameter_mm: f64,
    /// Wavelength in nm (also converts coefficients given in waves).
    pub wavelength_nm: f64,
    /// Index ordering of a `j` column, and the polynomial convention of an `n,m` table.
    pub ordering: Ordering,
    /// Units of the coefficients when the header does not say; `None` means micrometres.
    pub units: Option<Units>,
}

impl CsvEyeParams {
    /// ANSI ordering, units from the header or micrometres.
    pub fn new(pupil_diameter_mm: f64, wavelength_nm: f64) -> CsvEyeParams {
        CsvEyeParams {
            pupil_diameter_mm,
            wavelength_nm,
            ordering: Ordering::Ansi,
            units: None,
        }
    }
}

/// Reads a CSV eye file (see the module documentation for its layouts).
pub fn read_eye_csv(path: &Path, params: CsvEyeParams) -> Result<Eye, EyeFileError> {
    let read_err = |source| EyeFileError::Read {
        path: path.to_path_buf(),
        source,
    };
    let size = std::fs::metadata(path).map_err(read_err)?.len();
    if size > MAX_CSV_BYTES {
        return Err(EyeFileError::TooLarge {
            path: path.to_path_buf(),
            what: format!("{size} bytes is more than the {MAX_CSV_BYTES} a CSV eye file may hold"),
        });
    }
    let text = std::fs::read_to_string(path).map_err(read_err)?;
    parse_eye_csv(crate::slopes::strip_bom(&text), path, params)
}

/// Cell separator of a CSV eye file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Separator {
    Comma,
    /// Semicolons, as spreadsheets write CSV where the decimal mark is a comma.
    Semicolon,
}

impl Separator {
    fn of_line(line: &str) -> Separator {
        if line.contains(';') {
            Separator::Semicolon
        } else {
            Separator::Comma
        }
    }

    fn char(self) -> char {
        match self {
            Separator::Comma => ',',
            Separator::Semicolon => ';',
        }
    }
}

/// The cells of one line, trimmed and without surrounding double quotes.
fn cells(line: &str, sep: Separator) -> Vec<String> {
    line.split(sep.char())
        .map(|c| c.trim().trim_matches('"').trim().to_string())
        .collect()
}

/// `cells` without the empty cells past `columns` that a spreadsheet's trailing separators
/// leave.
fn without_trailing_empty(mut cells: Vec<String>, columns: usize) -> Vec<String> {
    while cells.len() > columns && cells.last().is_some_and(|c| c.is_empty()) {
        cells.pop();
    }
    cells
}

/// A number cell; with semicolon separators a comma is the decimal mark.
pub(crate) fn number(cell: &str, sep: Separator) -> Option<f64> {
    let text = if sep == Separator::Semicolon && !cell.contains('.') {
        cell.replacen(',', ".", 1)
    } else {
        cell.to_string()
    };
    text.parse::<f64>().ok()
}

/// [`read_eye_csv`] on text already read (without its byte-order mark).
pub fn parse_eye_csv(text: &str, path: &Path, params: CsvEyeParams) -> Result<Eye, EyeFileError> {
    let text = crate::slopes::strip_bom(text);
    let csv_err = |line: usize, column: &str, problem: String| EyeFileError::Csv {
        path: path.to_path_buf(),
        line,
        column: column.to_string(),
        problem,
    };
    // The caller's pupil and wavelength, checked before any row, with their ranges.
    for (field, what, value) in [
        (
            "pupil_diameter_mm",
            Quantity::PupilMm,
            params.pupil_diameter_mm,
        ),
        (
            "wavelength_nm",
            Quantity::WavelengthNm,
            params.wavelength_nm,
        ),
    ] {
        check_measured(what, value).map_err(|problem| EyeFileError::Field {
            path: path.to_path_buf(),
            field: field.into(),
            problem,
        })?;
    }
    let mut lines = text.lines().enumerate().filter_map(|(i, raw)| {
        let line = raw.trim();
        (!line.is_empty() && !line.starts_with('#')).then_some((i + 1, line))
    });
    let Some((first_line, first)) = lines.next() else {
        return Err(EyeFileError::EmptyCsv {
            path: path.to_path_buf(),
        });
    };
    let sep = Separator::of_line(first);
    let first_cells = without_trailing_empty(cells(first, sep), 1);
    let is_header = first_cells.iter().any(|c| number(c, sep).is_none());
    let layout = if is_header {
        Layout::from_header(&first_cells, params)
    } else {
        Layout::headerless(first_cells.len(), params)
    }
    .map_err(|(column, problem)| csv_err(first_line, &column, problem))?;
    let units = layout.units().unwrap_or(Units::Micrometres);
    let data = (!is_header)
        .then_some((first_line, first))
        .into_iter()
        .chain(lines);
    let mut terms = Vec::new();
    // The line of each term, to name it when a later row repeats it.
    let mut term_lines = Vec::new();
    for (row, (line, text)) in data.enumerate() {
        if row >= MAX_CSV_ROWS {
            return Err(csv_err(
                line,
                "(row)",
                format!(
                    "more than {MAX_CSV_ROWS} data rows; a CSV eye file holds at most that many"
                ),
            ));
        }
        let row_cells = without_trailing_empty(cells(text, sep), layout.columns());
        let row_terms = layout
            .row(&row_cells, sep, units, params, line)
            .map_err(|(column, problem)| csv_err(line, &column, problem))?;
        term_lines.extend(std::iter::repeat_n(line, row_terms.len()));
        terms.extend(row_terms);
    }
    if terms.is_empty() {
        return Err(EyeFileError::EmptyCsv {
            path: path.to_path_buf(),
        });
    }
    let coefficients = collect(&terms)
        .map_err(|(k, problem)| csv_err(term_lines[k], layout.key_column(), problem))?;
    let wavefront = Wavefront::new(coefficients, params.pupil_diameter_mm, params.wavelength_nm)
        .map_err(|e| EyeFileError::Field {
            path: path.to_path_buf(),
            field: "pupil/wavelength".into(),
            problem: e.to_string(),
        })?;
    Ok(Eye {
        name: default_name(path),
        source: Some(path.display().to_string()),
        side: None,
        wavefront,
        straylight: None,
    })
}

#[cfg(test)]
mod tests;
